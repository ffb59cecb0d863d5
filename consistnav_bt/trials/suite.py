"""Trial suites: the YAML file that says which scenes, how many episodes, which targets.

A suite (``scenes/suites/*.yaml``, DESIGN.md "Trials")::

    version: 1
    name: val
    description: development suite, 25 apartments x 4 episodes   # optional
    seed: 0                       # optional suite seed (default 0); --seed overrides it
    scenes:
      generator: apartment        # or files: [specs/studio.yaml, ...]
      seeds: [1, 2, 3, 4, 5]      # with generator: one scene per seed
      params: {}                  # generator params (docs/scenes.md)
    episodes_per_scene: 4
    targets: [chair, bed, plant, toilet, tv_monitor, sofa]   # optional filter
    perception: {}                # noise-model overrides (docs/scenes.md)
    protocol: {}                  # max_steps, success_distance, ... overrides

:func:`load_suite` checks the shape and the types, and reports the first problem as one
line, ``FILE:LINE:COL: error[bad-suite]: message``, pointing at the offending key or value.
The contents of ``params``, ``perception`` and ``protocol`` belong to the scenes module
(it checks them when it builds scenes); here only ``protocol.max_steps`` and
``protocol.success_distance`` are checked, because the runner and the metrics read them.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.sim.types import MAX_STEPS, SUCCESS_DISTANCE_M

#: The six target categories of the task (DESIGN.md, "The simulated task").
TARGET_CATEGORIES: tuple[str, ...] = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")

TOP_LEVEL_KEYS = ("version", "name", "description", "seed", "scenes", "episodes_per_scene",
                  "targets", "perception", "protocol")
SCENES_KEYS = ("generator", "seeds", "params", "files")
_NAME = re.compile(r"^[a-z][a-z0-9_\-]*$")


@dataclass(frozen=True)
class Suite:
    """A checked suite file.

    Attributes:
        name: the suite's name (``summary.json``'s ``suite``).
        path: the file it was read from.
        seed: the suite seed; every episode's seed derives from it and the episode id.
        scenes: the ``scenes:`` mapping as written (handed to the scenes module).
        episodes_per_scene: episodes sampled in each scene.
        targets: the target filter, or None for every category present.
        perception: noise-model overrides for the detector.
        protocol: task-protocol overrides (``max_steps``, ``success_distance``, ...).
        digest: sha256 of the file's bytes, so a resumed run can tell the suite changed.
    """

    name: str
    path: Path
    seed: int
    scenes: dict[str, Any]
    episodes_per_scene: int
    targets: tuple[str, ...] | None = None
    perception: dict[str, Any] = field(default_factory=dict)
    protocol: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    digest: str = ""

    @property
    def base_dir(self) -> Path:
        """Folder that relative scene ``files:`` are resolved against (the suite's own)."""
        return self.path.parent

    @property
    def max_steps(self) -> int:
        """The action budget, ``protocol.max_steps`` (default 500)."""
        return int(self.protocol.get("max_steps", MAX_STEPS))

    @property
    def success_distance(self) -> float:
        """The evaluator's success radius, ``protocol.success_distance`` (default 0.2 m)."""
        return float(self.protocol.get("success_distance", SUCCESS_DISTANCE_M))

    @property
    def scene_count(self) -> int:
        """Number of scenes the suite names (seeds with a generator, else files)."""
        if "generator" in self.scenes:
            return len(self.scenes.get("seeds", []))
        return len(self.scenes.get("files", []))

    @property
    def episode_count(self) -> int:
        """Episodes in the whole suite: scenes x episodes_per_scene."""
        return self.scene_count * self.episodes_per_scene


class _Positions:
    """Where each value of a YAML document sits: ``path tuple -> (line, col)``, 1-based."""

    def __init__(self, node: yaml.Node | None):
        self.marks: dict[tuple, tuple[int, int]] = {}
        if node is not None:
            self._walk(node, ())

    def _walk(self, node: yaml.Node, path: tuple) -> None:
        self.marks[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                key = key_node.value
                self.marks[path + (key, "<key>")] = (key_node.start_mark.line + 1,
                                                     key_node.start_mark.column + 1)
                self._walk(value_node, path + (key,))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                self._walk(item, path + (i,))

    def of(self, *path: Any) -> tuple[int | None, int | None]:
        """Position of the value at ``path``, or of its nearest enclosing value."""
        p = tuple(path)
        while p not in self.marks and p:
            p = p[:-1]
        return self.marks.get(p, (None, None))

    def key(self, *path: Any) -> tuple[int | None, int | None]:
        """Position of the key at ``path`` (falls back to the value's position)."""
        return self.marks.get(tuple(path) + ("<key>",), self.of(*path))


def _parse(text: str, file: str) -> tuple[Any, _Positions]:
    """YAML text -> (plain data, positions); a syntax error becomes a positioned InputError."""
    try:
        loader = yaml.SafeLoader(text)
        try:
            node = loader.get_single_node()
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (None, None)
        raise InputError(f"not valid YAML: {exc.problem or exc}", file, line, col,
                         code="bad-suite") from None
    except yaml.YAMLError as exc:
        raise InputError(f"not valid YAML: {exc}", file, code="bad-suite") from None
    return data, _Positions(node)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def suite_from_text(text: str, file: str | Path = "<suite>") -> Suite:
    """Check a suite's YAML text and return the :class:`Suite` (see the module docstring)."""
    file = str(file)
    data, pos = _parse(text, file)

    def fail(msg: str, *path: Any, key: bool = False) -> InputError:
        line, col = pos.key(*path) if key else pos.of(*path)
        return InputError(msg, file, line, col, code="bad-suite")

    if not isinstance(data, dict):
        raise fail("a suite is a mapping with version, name, scenes and episodes_per_scene")
    for k in data:
        if k not in TOP_LEVEL_KEYS:
            raise fail(f"unknown key '{k}'; a suite has {', '.join(TOP_LEVEL_KEYS)}", k, key=True)
    for k in ("version", "name", "scenes", "episodes_per_scene"):
        if k not in data:
            raise fail(f"missing required key '{k}'")
    if data["version"] != 1:
        raise fail(f"version must be 1, not {data['version']!r}", "version")
    name = data["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        raise fail(f"name must match [a-z][a-z0-9_-]*, not {name!r}", "name")
    description = data.get("description", "") or ""
    if not isinstance(description, str):
        raise fail("description must be a string", "description")
    seed = data.get("seed", 0)
    if not _is_int(seed) or seed < 0:
        raise fail(f"seed must be a non-negative integer, not {seed!r}", "seed")

    scenes = data["scenes"]
    if not isinstance(scenes, dict):
        raise fail("scenes must be a mapping with 'generator' and 'seeds', or 'files'", "scenes")
    for k in scenes:
        if k not in SCENES_KEYS:
            raise fail(f"unknown key '{k}' in scenes; expected {', '.join(SCENES_KEYS)}",
                       "scenes", k, key=True)
    if ("generator" in scenes) == ("files" in scenes):
        raise fail("scenes needs exactly one of 'generator' (with 'seeds') or 'files'", "scenes")
    if "generator" in scenes:
        if not isinstance(scenes["generator"], str) or not scenes["generator"]:
            raise fail("scenes.generator must be a generator name such as 'apartment'",
                       "scenes", "generator")
        seeds = scenes.get("seeds")
        if not isinstance(seeds, list) or not seeds:
            raise fail("scenes.seeds must be a non-empty list of integers", "scenes",
                       "seeds" if "seeds" in scenes else "generator")
        for i, s in enumerate(seeds):
            if not _is_int(s) or s < 0:
                raise fail(f"scene seed {s!r} is not a non-negative integer", "scenes", "seeds", i)
        for i, s in enumerate(seeds):
            if s in seeds[:i]:
                raise fail(f"scene seed {s} appears twice", "scenes", "seeds", i)
        params = scenes.get("params", {}) or {}
        if not isinstance(params, dict):
            raise fail("scenes.params must be a mapping", "scenes", "params")
    else:
        if "seeds" in scenes or "params" in scenes:
            k = "seeds" if "seeds" in scenes else "params"
            raise fail(f"scenes.{k} goes with 'generator', not with 'files'", "scenes", k, key=True)
        files = scenes["files"]
        if not isinstance(files, list) or not files:
            raise fail("scenes.files must be a non-empty list of scene spec paths", "scenes", "files")
        base = Path(file).parent
        for i, f in enumerate(files):
            if not isinstance(f, str):
                raise fail(f"scene file {f!r} is not a path", "scenes", "files", i)
            if not _scene_file(base, f).is_file():
                raise fail(f"scene file '{f}' not found (relative paths are resolved against "
                           f"the suite's folder, then scenes/)", "scenes", "files", i)

    eps = data["episodes_per_scene"]
    if not _is_int(eps) or eps < 1:
        raise fail(f"episodes_per_scene must be a positive integer, not {eps!r}",
                   "episodes_per_scene")

    targets = data.get("targets")
    if targets is not None:
        if not isinstance(targets, list) or not targets:
            raise fail("targets must be a non-empty list of categories", "targets")
        for i, t in enumerate(targets):
            if t not in TARGET_CATEGORIES:
                raise fail(f"unknown target category {t!r}; expected one of "
                           f"{', '.join(TARGET_CATEGORIES)}", "targets", i)
        targets = tuple(targets)

    mappings = {}
    for k in ("perception", "protocol"):
        v = data.get(k, {}) or {}
        if not isinstance(v, dict):
            raise fail(f"{k} must be a mapping", k)
        mappings[k] = v
    proto = mappings["protocol"]
    if "max_steps" in proto and (not _is_int(proto["max_steps"]) or proto["max_steps"] < 1):
        raise fail(f"protocol.max_steps must be a positive integer, not {proto['max_steps']!r}",
                   "protocol", "max_steps")
    if "success_distance" in proto and (not _is_number(proto["success_distance"])
                                        or proto["success_distance"] <= 0):
        raise fail("protocol.success_distance must be a positive number of metres",
                   "protocol", "success_distance")

    return Suite(name=name, path=Path(file), seed=seed, scenes=dict(scenes),
                 episodes_per_scene=eps, targets=targets, perception=mappings["perception"],
                 protocol=proto, description=description,
                 digest=hashlib.sha256(text.encode()).hexdigest())


def _scene_file(base: Path, relative: str) -> Path:
    p = base / relative
    return p if p.exists() else paths.resolve("scenes", relative)


#: Kept for callers of the old name; the lookup lives in :func:`consistnav_bt.paths.find_suite`.
resolve_suite_path = paths.find_suite


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file (a path, or a name under ``scenes/suites/``)."""
    p = resolve_suite_path(path)
    if not p.is_file():
        raise InputError(f"suite '{path}' not found (give a path, or a name in scenes/suites/ "
                         f"such as 'smoke')", str(path), code="bad-suite")
    return suite_from_text(p.read_text(encoding="utf-8"), p)
