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
    camera: {renderer: tiny, width: 320, height: 240}   # optional; --renderer overrides

:func:`load_suite` reads the file through the bounded positioned reader
(:mod:`consistnav_bt.yaml_source`) and checks everything before anything runs: the shape
and the types, ``scenes.params`` against the generator's params
(:func:`~consistnav_bt.sim.generator.param_problems`), ``perception`` against the noise
model's knob table (:func:`~consistnav_bt.stack.perception.noise.knob_problems`) and
``protocol`` against the protocol table (:data:`~consistnav_bt.sim.episodes.PROTOCOL`),
``camera`` against :data:`CAMERA_KEYS` (a renderer of
:data:`~consistnav_bt.sim.egl.RENDERERS`, image sides in 16..2048).
Every independent problem is collected and all are raised together as one
:class:`SuiteError`, one line each, ``FILE:LINE:COL: error[bad-suite]: message``, pointing
at the offending key or value; a check on a value already reported is skipped.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from consistnav_bt import paths
from consistnav_bt.diagnostics import DiagnosticInputError, Diagnostics, did_you_mean
from consistnav_bt.sim.catalog import GENERATORS
from consistnav_bt.sim.egl import DEFAULT_RENDERER, RENDERERS
from consistnav_bt.sim.episodes import PROTOCOL, protocol_problems
from consistnav_bt.sim.generator import DEFAULT_PARAMS, param_problems
from consistnav_bt.stack.perception.noise import knob_problems
from consistnav_bt.task import MAX_STEPS, SUCCESS_DISTANCE_M, TARGET_CATEGORIES
from consistnav_bt.yaml_source import (SUITE_CODES, Map, Scalar, Seq, Value, describe, parse, quote,
                                       read_source)

TOP_LEVEL_KEYS = ("version", "name", "description", "seed", "scenes", "episodes_per_scene",
                  "targets", "perception", "protocol", "camera")
#: The ``camera:`` keys and their defaults (what a suite without ``camera:`` renders with).
DEFAULT_CAMERA: dict[str, Any] = {"renderer": DEFAULT_RENDERER, "width": 320, "height": 240}
CAMERA_KEYS = tuple(DEFAULT_CAMERA)
#: Image sides a suite may ask for (pixels), as ``scenes render --size``.
IMAGE_SIDE = (16, 2048)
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
        camera: the ``camera:`` mapping as written (``renderer``, ``width``, ``height``;
            :meth:`camera_settings` fills in the defaults).
        digest: sha256 of the file's bytes, so a resumed run can tell the suite changed.
        positions: ``(line, col)`` of each value (``path`` of keys and list indices) and each
            key (``path + ("<key>",)``), so a later check (the episode plan) can still point
            at the place in the file; see :meth:`where`.
    """

    name: str
    path: Path
    seed: int
    scenes: dict[str, Any]
    episodes_per_scene: int
    targets: tuple[str, ...] | None = None
    perception: dict[str, Any] = field(default_factory=dict)
    protocol: dict[str, Any] = field(default_factory=dict)
    camera: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    digest: str = ""
    positions: dict[tuple, tuple[int, int]] = field(default_factory=dict, compare=False, repr=False)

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

    def camera_settings(self, renderer: str | None = None) -> dict[str, Any]:
        """``{renderer, width, height}`` the episodes render with: the suite's ``camera:``
        over :data:`DEFAULT_CAMERA`, and ``renderer`` (``--renderer``) over both."""
        settings = {**DEFAULT_CAMERA, **self.camera}
        if renderer is not None:
            settings["renderer"] = renderer
        return settings

    def where(self, *path: Any, key: bool = False) -> tuple[int, int]:
        """``(line, col)`` of the value at ``path`` (of its key with ``key=True``), or of the
        nearest enclosing value written in the file; ``(0, 0)`` for a suite built in code."""
        if key and tuple(path) + ("<key>",) in self.positions:
            return self.positions[tuple(path) + ("<key>",)]
        p = tuple(path)
        while p not in self.positions and p:
            p = p[:-1]
        return self.positions.get(p, (0, 0))

    def error(self, message: str, *path: Any, key: bool = False) -> "SuiteError":
        """A :class:`SuiteError` (``bad-suite``) at ``path`` of this suite's file."""
        line, col = self.where(*path, key=key)
        diags = Diagnostics(SuiteError)
        diags.add(str(self.path), line, col, "bad-suite", message)
        return SuiteError(diags)


class SuiteError(DiagnosticInputError):
    """A suite file has errors: ``str(error)`` is every one, ``FILE:LINE:COL: error[bad-suite]: ...``.

    An :class:`~consistnav_bt.errors.InputError` (``file``, ``line``, ... are the first one's).
    """


def _positions(value: Value | None) -> dict[tuple, tuple[int, int]]:
    """``path -> (line, col)`` of every value and key (``path + ("<key>",)``) of a document."""
    out: dict[tuple, tuple[int, int]] = {}

    def walk(v: Value, path: tuple) -> None:
        out[path] = (v.line, v.col)
        if isinstance(v, Map):
            for k, item in v.pairs:
                out[path + (k.value, "<key>")] = (k.line, k.col)
                walk(item, path + (k.value,))
        elif isinstance(v, Seq):
            for i, item in enumerate(v.items):
                walk(item, path + (i,))

    if value is not None:
        walk(value, ())
    return out


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class _Checker:
    """Collects every problem of one suite document (``bad-suite``), each at its place."""

    def __init__(self, file: str, diags: Diagnostics):
        self.file = file
        self.diags = diags

    def err(self, at: Value | Scalar, message: str) -> None:
        self.diags.add(self.file, at.line, at.col, "bad-suite", message)

    @staticmethod
    def under(value: Value, path: tuple, key: bool = False) -> Value:
        """The value at ``path`` inside ``value`` (its key with ``key=True``), or the deepest
        enclosing one that exists."""
        for i, step in enumerate(path):
            if isinstance(value, Map) and step in value:
                if key and i == len(path) - 1:
                    return value.key(step)
                value = value.get(step)
            else:
                break
        return value

    def mapping(self, doc: Map, key: str) -> Map | None:
        """An optional mapping-valued key: the Map, None when absent or null, None + a problem
        when it is something else."""
        v = doc.get(key)
        if v is None or (isinstance(v, Scalar) and v.value is None):
            return None
        if not isinstance(v, Map):
            self.err(v, f"{key} must be a mapping, not {describe(v)}")
            return None
        return v


def suite_from_text(text: str, file: str | Path = "<suite>") -> Suite:
    """Check a suite's YAML text and return the :class:`Suite` (see the module docstring).

    Raises :class:`SuiteError` with every independent problem of the file, each one line.
    """
    file = str(file)
    diags = Diagnostics(SuiteError)
    doc = parse(text, file, diags, codes=SUITE_CODES)
    if diags.has_errors:
        diags.raise_if_errors()
    c = _Checker(file, diags)
    if not isinstance(doc, Map):
        at = doc if doc is not None else Scalar(None, 1, 1)
        c.err(at, "a suite is a mapping with version, name, scenes and episodes_per_scene")
        diags.raise_if_errors()
    for k in doc.pairs:
        if k[0].value not in TOP_LEVEL_KEYS:
            c.err(k[0], f"unknown key '{k[0].value}'{did_you_mean(k[0].value, TOP_LEVEL_KEYS)} "
                        f"(a suite has {', '.join(TOP_LEVEL_KEYS)})")
    for k in ("version", "name", "scenes", "episodes_per_scene"):
        if k not in doc:
            c.err(doc, f"missing required key '{k}'")
    version = doc.get("version")
    if version is not None and not (isinstance(version, Scalar) and _is_int(version.value)
                                    and version.value == 1):
        c.err(version, f"version must be 1, not {_shown(version)}")
    name = doc.get("name")
    if name is not None and not (isinstance(name, Scalar) and isinstance(name.value, str)
                                 and _NAME.match(name.value)):
        c.err(name, f"name must match [a-z][a-z0-9_-]*, not {_shown(name)}")
    description = doc.get("description")
    if description is not None and not (isinstance(description, Scalar)
                                        and isinstance(description.value, (str, type(None)))):
        c.err(description, "description must be a string")
    seed = doc.get("seed")
    if seed is not None and not (isinstance(seed, Scalar) and _is_int(seed.value) and seed.value >= 0):
        c.err(seed, f"seed must be a non-negative integer, not {_shown(seed)}")
    if "scenes" in doc:
        _check_scenes(c, doc.get("scenes"), Path(file).parent)
    eps = doc.get("episodes_per_scene")
    if eps is not None and not (isinstance(eps, Scalar) and _is_int(eps.value) and eps.value >= 1):
        c.err(eps, f"episodes_per_scene must be a positive integer, not {_shown(eps)}")
    _check_targets(c, doc.get("targets"))
    perception = c.mapping(doc, "perception")
    if perception is not None:
        problems = knob_problems(perception.plain())
        for problem in problems:
            c.err(c.under(perception, problem.path, key=problem.at_key), problem.message)
        if not problems and perception.plain().get("detector") == "learned":
            message = learned_detector_problem()
            if message is not None:
                c.err(perception.get("detector"), message)
    protocol = c.mapping(doc, "protocol")
    if protocol is not None:
        for key, message in protocol_problems(protocol.plain()):
            c.err(protocol.key(key) if key not in PROTOCOL else protocol.get(key), message)
    camera = c.mapping(doc, "camera")
    if camera is not None:
        _check_camera(c, camera)
    if diags.has_errors:
        raise SuiteError(sorted(diags, key=lambda d: (d.line, d.col)))

    plain = doc.plain()
    targets = plain.get("targets")
    return Suite(name=plain["name"], path=Path(file), seed=plain.get("seed", 0) or 0,
                 scenes=dict(plain["scenes"]), episodes_per_scene=plain["episodes_per_scene"],
                 targets=tuple(targets) if targets is not None else None,
                 perception=plain.get("perception") or {}, protocol=plain.get("protocol") or {},
                 camera=plain.get("camera") or {},
                 description=plain.get("description") or "",
                 digest=hashlib.sha256(text.encode()).hexdigest(), positions=_positions(doc))


def learned_detector_problem() -> str | None:
    """Why ``perception: {detector: learned}`` cannot run here (no torch, or missing or
    corrupt shipped weights: checked by hash, without importing torch), or None."""
    import importlib.util

    from consistnav_bt.stack.perception.learned.weights import WeightsError, check_weights

    if importlib.util.find_spec("torch") is None:
        return ("perception.detector: learned needs torch; install it with "
                "pip install 'consistnav-bt[learned]'")
    try:
        check_weights()
    except WeightsError as exc:
        return f"perception.detector: learned: {exc.file}: {exc.message}"
    return None


def _shown(v: Value) -> str:
    """A value as a message quotes it: a scalar's repr (a string: at most one short line)."""
    if isinstance(v, Scalar):
        return quote(v.value) if isinstance(v.value, str) else repr(v.value)
    return describe(v)


def _check_scenes(c: _Checker, scenes: Value, base: Path) -> None:
    if not isinstance(scenes, Map):
        c.err(scenes, "scenes must be a mapping with 'generator' and 'seeds', or 'files'")
        return
    for k, _ in scenes.pairs:
        if k.value not in SCENES_KEYS:
            c.err(k, f"unknown key '{k.value}' in scenes{did_you_mean(k.value, SCENES_KEYS)} "
                     f"(expected {', '.join(SCENES_KEYS)})")
    if ("generator" in scenes) == ("files" in scenes):
        c.err(scenes, "scenes needs exactly one of 'generator' (with 'seeds') or 'files'")
        return
    if "generator" in scenes:
        _check_generator(c, scenes)
    else:
        _check_files(c, scenes, base)


def _check_generator(c: _Checker, scenes: Map) -> None:
    gen = scenes.get("generator")
    if not (isinstance(gen, Scalar) and isinstance(gen.value, str) and gen.value):
        c.err(gen, "scenes.generator must be a generator name such as 'apartment'")
    elif gen.value not in GENERATORS:
        c.err(gen, f"unknown scene generator '{gen.value}'{did_you_mean(gen.value, GENERATORS)} "
                   f"(known: {', '.join(GENERATORS)})")
    seeds = scenes.get("seeds")
    if not isinstance(seeds, Seq) or not seeds.items:
        c.err(seeds if seeds is not None else gen, "scenes.seeds must be a non-empty list of integers")
    else:
        seen: dict[int, Scalar] = {}
        for s in seeds.items:
            if not (isinstance(s, Scalar) and _is_int(s.value) and s.value >= 0):
                c.err(s, f"scene seed {_shown(s)} is not a non-negative integer")
            elif s.value in seen:
                first = seen[s.value]
                c.err(s, f"scene seed {s.value} appears twice (first at {first.line}:{first.col})")
            else:
                seen[s.value] = s
    params = scenes.get("params")
    if params is None or (isinstance(params, Scalar) and params.value is None):
        return
    if not isinstance(params, Map):
        c.err(params, f"scenes.params must be a mapping of generator params, not {describe(params)}")
        return
    for key, message in param_problems(params.plain()):
        c.err(params.key(key) if key not in DEFAULT_PARAMS else params.get(key), message)


def _check_files(c: _Checker, scenes: Map, base: Path) -> None:
    for k in ("seeds", "params"):
        if k in scenes:
            c.err(scenes.key(k), f"scenes.{k} goes with 'generator', not with 'files'")
    files = scenes.get("files")
    if not isinstance(files, Seq) or not files.items:
        c.err(files, "scenes.files must be a non-empty list of scene spec paths")
        return
    for f in files.items:
        if not (isinstance(f, Scalar) and isinstance(f.value, str)):
            c.err(f, f"scene file {_shown(f)} is not a path")
        elif not _scene_file(base, f.value).is_file():
            c.err(f, f"scene file '{f.value}' not found (relative paths are resolved against "
                     f"the suite's folder, then scenes/)")


def _check_camera(c: _Checker, camera: Map) -> None:
    """``camera:``: known keys, ``renderer`` one of :data:`RENDERERS`, sides in :data:`IMAGE_SIDE`."""
    lo, hi = IMAGE_SIDE
    for k, v in camera.pairs:
        if k.value not in CAMERA_KEYS:
            c.err(k, f"unknown key '{k.value}' in camera{did_you_mean(str(k.value), CAMERA_KEYS)} "
                     f"(expected {', '.join(CAMERA_KEYS)})")
        elif k.value == "renderer":
            if not (isinstance(v, Scalar) and v.value in RENDERERS):
                c.err(v, f"camera.renderer must be one of {', '.join(RENDERERS)}, not {_shown(v)}"
                         f"{did_you_mean(str(getattr(v, 'value', '')), RENDERERS)}")
        elif not (isinstance(v, Scalar) and _is_int(v.value) and lo <= v.value <= hi):
            c.err(v, f"camera.{k.value} must be an integer number of pixels in [{lo}, {hi}], "
                     f"not {_shown(v)}")


def _check_targets(c: _Checker, targets: Value | None) -> None:
    if targets is None:
        return
    if not isinstance(targets, Seq) or not targets.items:
        c.err(targets, "targets must be a non-empty list of categories")
        return
    for t in targets.items:
        if not (isinstance(t, Scalar) and t.value in TARGET_CATEGORIES):
            c.err(t, f"unknown target category {_shown(t)}; expected one of "
                     f"{', '.join(TARGET_CATEGORIES)}")


def _scene_file(base: Path, relative: str) -> Path:
    p = base / relative
    return p if p.exists() else paths.resolve("scenes", relative)


#: Kept for callers of the old name; the lookup lives in :func:`consistnav_bt.paths.find_suite`.
resolve_suite_path = paths.find_suite


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file (a path, or a name under ``scenes/suites/``).

    The file goes through the bounded reader (:func:`~consistnav_bt.yaml_source.read_source`:
    regular files only, at most 1 MB); raises :class:`SuiteError` with every problem.
    """
    p = resolve_suite_path(path)
    diags = Diagnostics(SuiteError)
    if not p.exists():
        diags.add(str(path), 0, 0, "bad-suite", f"suite '{path}' not found (give a path, or a "
                                                f"name in scenes/suites/ such as 'smoke')")
        diags.raise_if_errors()
    text = read_source(p, str(p), diags, codes=SUITE_CODES, what="suite file")
    if text is None:
        diags.raise_if_errors()
    return suite_from_text(text, p)
