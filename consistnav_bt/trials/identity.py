"""What a run *is*: the inputs that decide its episodes, their digests, and the run hash.

A trial folder's records are only comparable if every episode in it ran the same thing.
``--resume`` must therefore refuse a folder whose run would now behave differently, and say
what changed. :func:`build` gathers what decides behaviour, ``run.json`` stores it (see
:mod:`~consistnav_bt.trials.store`), and :func:`changes` compares a stored identity with a
fresh one, one line per difference.

What decides an episode, and how it is recorded:

``tree``, ``suite``, ``seed``, ``overrides``, ``episode_fn``
    The run's *definition*: the tree's ``name:``, the suite's ``name:``, the suite seed,
    the ``--set`` values and the episode function. A resume with a different one is a
    different run; it is always refused (``--force-resume`` does not apply).
``inputs``
    ``{label: {"kind", "sha256"}}``, one entry per file whose content decides behaviour:

    - ``tree``: every tree file the compile read (:attr:`CompiledTree.sources
      <consistnav_bt.tree.CompiledTree>`: the top file and every subtree, hashed as read);
    - ``leaf``: every ``*.py`` of the behaviours folders the leaf registry loaded
      (built-in and ``--home``; ``_helpers.py`` included, leaves may import them), and the
      source file of any other leaf class the tree uses;
    - ``suite``: the suite file, and ``scene``: the scene spec files it names;
    - ``package``: every ``.py`` file of the ``consistnav_bt`` package.

    Why every ``.py`` of the package, rather than the modules a worker happened to import:
    an editable checkout keeps its version number while its code changes, so the code
    itself has to be hashed; which modules an episode imports depends on the episode
    (lazy imports in the stack, the recorder only with ``--snapshots``), so "the modules
    loaded in the parent after compiling and warming up" would miss some of them and
    accept a resume whose episodes run changed code. Hashing all of them (about 80 files,
    a few milliseconds) can refuse a resume after an edit that does not matter (a change to
    ``report.py``); the refusal names the file, and ``--force-resume`` is the way out.
    A false refusal costs a flag; a false acceptance silently mixes two programs' records.

    A label is the path relative to the checkout (``trees/subtrees/stability_guards.yaml``,
    ``consistnav_bt/stack/navigation.py``) or, in a wheel, to the package's content folder, so a
    resume from another working directory finds the same labels; files elsewhere (a
    ``--home``, a temporary folder) are labelled by their absolute path.
``params``
    The compiled tree's params after ``--set`` (``tree``) and every leaf's resolved params
    (``leaves``: ``{at, type, name, params}`` in tree order), so a change of a default in a
    leaf, or of a param a subtree passes down, shows as the params themselves.
``config``
    The settings of the stack around the tree: today ``perception`` (the suite's noise
    knobs) and ``protocol`` (the task protocol: budget, success radius, odometry noise),
    the episode function's ``options``, and ``runtime`` (Python and the versions of the
    package's dependencies). It is a mapping so that later settings join it by name: the
    runner passes ``config={"camera": {"renderer": "egl", "width": 320, "height": 240}}``
    to :func:`build` (the suite's ``camera:`` with ``--renderer`` over it), and a resume
    with another renderer is then refused with ``config.camera changed``.

``run_hash`` is the sha256 of all of the above but the paths as given (``tree_path``,
``suite_path``), in canonical JSON. Two runs with the same hash run the same episodes.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import inspect
import json
import platform
import re
from pathlib import Path
from typing import Any

from consistnav_bt import paths

#: The keys of an identity that make its hash (everything but the paths as given).
HASHED: tuple[str, ...] = ("tree", "suite", "seed", "overrides", "episode_fn", "config",
                           "params", "inputs")

#: The definition keys, and the option that sets each (a difference is never forceable).
DEFINITION: dict[str, str] = {"tree": "--tree", "suite": "--suite", "seed": "--seed",
                              "overrides": "--set", "episode_fn": "the same episode function"}

#: Input kinds, in the order :func:`changes` reports them.
KINDS: tuple[str, ...] = ("tree", "leaf", "suite", "scene", "package")

_PACKAGE = Path(__file__).resolve().parent.parent


# -- labels and digests -----------------------------------------------------------------------
def label(path: str | Path) -> str:
    """A file's stable name in ``run.json`` (see the module docstring)."""
    p = Path(path).resolve()
    roots = [r for r in (paths.checkout_root(), _PACKAGE / "_content", _PACKAGE.parent) if r]
    for root in roots:
        try:
            return p.relative_to(root.resolve()).as_posix()
        except ValueError:
            continue
    return p.as_posix()


def digest(data: bytes) -> str:
    """sha256 of ``data``, hex."""
    return hashlib.sha256(data).hexdigest()


def file_digest(path: str | Path) -> str:
    """sha256 of a file's bytes (``missing`` if it cannot be read)."""
    try:
        return digest(Path(path).read_bytes())
    except OSError:
        return "missing"


def canonical(value: Any) -> Any:
    """``value`` as plain JSON that is the same in every process (a param may be an enum, a
    dataclass, a numpy value, or an object whose ``repr`` carries an address)."""
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"__type__": type(value).__name__, **canonical(dataclasses.asdict(value))}
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted((canonical(v) for v in value), key=repr)
    if isinstance(value, float):
        return value if value == value and abs(value) != float("inf") else repr(value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if hasattr(value, "tolist"):
        return canonical(value.tolist())
    return re.sub(r" at 0x[0-9a-fA-F]+", "", repr(value))


def canonical_json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


# -- the sections -----------------------------------------------------------------------------
def tree_inputs(compiled: Any) -> dict[str, dict]:
    """The tree files the compile read, hashed as read."""
    return {label(shown): {"kind": "tree", "sha256": digest(text.encode("utf-8"))}
            for shown, text in compiled.sources.items()}


def leaf_inputs(registry: Any, compiled: Any) -> dict[str, dict]:
    """The behaviours folders' ``*.py`` files, and the source of any other leaf used."""
    files: set[Path] = set()
    for folder in getattr(registry, "folders", []):
        files.update(p.resolve() for p in Path(folder).glob("*.py"))
    for node in compiled.root.iterate():
        leaf = registry.get(getattr(node, "node_type", "")) if hasattr(node, "node_type") else None
        cls = getattr(leaf, "cls", None)
        if cls is None:
            continue
        try:
            src = inspect.getsourcefile(cls)
        except (TypeError, OSError):
            src = None
        if src and not Path(src).resolve().is_relative_to(_PACKAGE):
            files.add(Path(src).resolve())
    return {label(p): {"kind": "leaf", "sha256": file_digest(p)} for p in sorted(files)}


def scene_files(suite: Any) -> list[Path]:
    """The scene spec files a suite names (``scenes.files``), resolved as the suite does:
    against the suite's folder, then under ``scenes/``."""
    out = []
    for rel in (suite.scenes or {}).get("files") or ():
        p = Path(suite.path).parent / str(rel)
        out.append(p if p.exists() else paths.resolve("scenes", str(rel)))
    return out


def suite_inputs(suite: Any) -> dict[str, dict]:
    """The suite file and its scene spec files."""
    out = {label(suite.path): {"kind": "suite", "sha256": file_digest(suite.path)}}
    for p in scene_files(suite):
        out.setdefault(label(p), {"kind": "scene", "sha256": file_digest(p)})
    return out


def package_files(root: Path = _PACKAGE) -> list[Path]:
    """Every ``.py`` file of the package under ``root`` (not ``_content/``, not caches)."""
    return sorted(p for p in root.rglob("*.py")
                  if "__pycache__" not in p.parts and "_content" not in p.relative_to(root).parts)


def package_inputs(root: Path = _PACKAGE) -> dict[str, dict]:
    """The package's own code (see the module docstring for why all of it)."""
    return {label(p): {"kind": "package", "sha256": file_digest(p)} for p in package_files(root)}


def params_section(compiled: Any) -> dict:
    """The tree's params after ``--set`` and every leaf's resolved params, in tree order."""
    leaves = []
    for node in compiled.root.iterate():
        params = getattr(node, "params", None)
        if not isinstance(params, dict) or not hasattr(node, "node_type"):
            continue
        src = getattr(node, "source", None)
        at = f"{label(src[0])}:{src[1]}:{src[2]}" if src else ""
        leaves.append({"at": at, "type": str(node.node_type), "name": str(node.name),
                       "params": canonical(params)})
    return {"tree": canonical(dict(compiled.params)), "leaves": leaves}


def runtime() -> dict:
    """Python's version and the installed versions of the package's dependencies."""
    from importlib import metadata

    packages: dict[str, str] = {}
    try:
        requires = metadata.requires("consistnav-bt") or []
    except metadata.PackageNotFoundError:
        requires = []
    for req in requires:
        if "extra ==" in req:
            continue
        name = re.split(r"[\s<>=!~;\[]", req, maxsplit=1)[0]
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = "missing"
    return {"python": platform.python_version(), "packages": dict(sorted(packages.items()))}


def config_section(suite: Any, options: dict | None = None, extra: dict | None = None) -> dict:
    """``config``: perception, protocol, options, runtime, and any ``extra`` settings."""
    protocol = dict(suite.protocol)
    protocol.setdefault("max_steps", suite.max_steps)
    protocol.setdefault("success_distance", suite.success_distance)
    config = {"perception": canonical(dict(suite.perception)),
              "protocol": canonical(dict(sorted(protocol.items()))),
              "options": canonical(dict(options or {})),
              "runtime": runtime()}
    for key, value in (extra or {}).items():
        if key in config:
            raise ValueError(f"config key {key!r} is reserved")
        config[str(key)] = canonical(value)
    return config


def function_name(fn: Any) -> str:
    """``module.qualname`` of a function."""
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def run_hash(identity: dict) -> str:
    """The run hash: sha256 of the :data:`HASHED` parts in canonical JSON."""
    return digest(canonical_json({k: identity.get(k) for k in HASHED}).encode("utf-8"))


def build(tree_path: str | Path, compiled: Any, registry: Any, suite: Any, seed: int,
          overrides: dict, episode_fn: Any, options: dict | None = None,
          config: dict | None = None) -> dict:
    """The identity of a run (``run.json`` without the store's bookkeeping)."""
    inputs: dict[str, dict] = {}
    for part in (tree_inputs(compiled), leaf_inputs(registry, compiled), suite_inputs(suite),
                 package_inputs()):
        for key, entry in part.items():
            inputs.setdefault(key, entry)
    identity = {
        "tree": compiled.name or Path(tree_path).stem,
        "tree_path": str(tree_path),
        "suite": suite.name,
        "suite_path": str(suite.path),
        "seed": int(seed),
        "overrides": canonical(dict(sorted(overrides.items()))),
        "episode_fn": function_name(episode_fn),
        "config": config_section(suite, options, config),
        "params": params_section(compiled),
        "inputs": dict(sorted(inputs.items(), key=lambda kv: (KINDS.index(kv[1]["kind"]), kv[0]))),
    }
    identity["run_hash"] = run_hash(identity)
    return identity


# -- comparing --------------------------------------------------------------------------------
def _short(value: Any, limit: int = 60) -> str:
    text = canonical_json(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def definition_changes(previous: dict, current: dict) -> list[tuple[str, str]]:
    """``[(key, option)]`` of the definition keys that differ (see :data:`DEFINITION`)."""
    return [(k, opt) for k, opt in DEFINITION.items() if previous.get(k) != current.get(k)]


def changes(previous: dict, current: dict) -> list[str]:
    """What differs in content between two identities, one short phrase each, most
    specific first: input files, then config, then params. Empty if nothing differs (the
    parts are compared, not only the hashes, so a hand-edited ``run.json`` is caught too)."""
    if not isinstance(previous.get("inputs"), dict):
        return ["the run was started by an older consistnav-bt that did not record its inputs"]
    out: list[str] = []
    old_in, new_in = previous["inputs"], current["inputs"]

    def kind_of(key: str) -> int:
        entry = new_in.get(key) or old_in.get(key) or {}
        return KINDS.index(entry.get("kind")) if entry.get("kind") in KINDS else len(KINDS)

    for key in sorted(set(old_in) | set(new_in), key=lambda k: (kind_of(k), k)):
        a, b = old_in.get(key), new_in.get(key)
        if a is None:
            out.append(f"{key} is read by the run now but was not when it started")
        elif b is None:
            out.append(f"{key} was read when the run started but is not any more")
        elif a.get("sha256") != b.get("sha256"):
            out.append(f"{key} changed since the run started")
    old_cfg, new_cfg = previous.get("config") or {}, current.get("config") or {}
    for key in sorted(set(old_cfg) | set(new_cfg)):
        if old_cfg.get(key) != new_cfg.get(key):
            out.append(f"config.{key} changed since the run started "
                       f"({_short(old_cfg.get(key))} -> {_short(new_cfg.get(key))})")
    out += _params_changes(previous.get("params") or {}, current.get("params") or {})
    if not out and previous.get("run_hash") != current.get("run_hash"):
        out.append("the run hash changed since the run started")
    return out


def _params_changes(old: dict, new: dict) -> list[str]:
    out = []
    a, b = old.get("tree") or {}, new.get("tree") or {}
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            out.append(f"tree param {k} changed since the run started "
                       f"({_short(a.get(k))} -> {_short(b.get(k))})")
    la, lb = old.get("leaves") or [], new.get("leaves") or []
    if len(la) != len(lb):
        out.append(f"the compiled tree has {len(lb)} parametrised nodes, not {len(la)} as when "
                   f"the run started")
        return out
    for x, y in zip(la, lb):
        if x != y:
            pa, pb = x.get("params") or {}, y.get("params") or {}
            keys = [k for k in sorted(set(pa) | set(pb)) if pa.get(k) != pb.get(k)]
            what = (f"{keys[0]}: {_short(pa.get(keys[0]))} -> {_short(pb.get(keys[0]))}"
                    if keys else f"{x.get('type')} -> {y.get('type')}")
            out.append(f"the params of leaf {y.get('name')} ({y.get('type')} at {y.get('at')}) "
                       f"changed since the run started ({what})")
    return out
