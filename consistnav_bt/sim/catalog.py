"""Where scenes come from: spec files by name or path, and a suite's ``scenes:`` block.

A suite (DESIGN.md, "Trials") names its scenes one of two ways::

    scenes: {generator: apartment, seeds: [1, 2, 3], params: {n_rooms: 3}}
    scenes: {files: [specs/studio.yaml, specs/two_room.yaml]}

:func:`scenes_from_suite` turns that block into ``[(SceneSpec, seed_or_None), ...]`` for
the trial runner. The suite file itself is parsed by :mod:`consistnav_bt.trials.suite`.
"""

from __future__ import annotations

from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.spec import SceneSpec, load_spec

GENERATORS = ("apartment",)


def resolve_spec_path(name: str | Path, base_dir: str | Path | None = None) -> Path:
    """A spec file from a path, a path relative to ``base_dir`` (or its parent), or a built-in name.

    ``studio``, ``studio.yaml``, ``specs/studio.yaml`` and ``scenes/specs/studio.yaml`` all
    find the built-in ``scenes/specs/studio.yaml`` (and the same under ``--home``).
    """
    p = Path(name)
    candidates = [p]
    if base_dir is not None:
        base = Path(base_dir)
        candidates += [base / p, base.parent / p]
    if p.suffix == "":
        candidates += [Path(str(c) + ".yaml") for c in list(candidates)]
    for c in candidates:
        if c.is_file():
            return c
    if p.exists() and not p.is_dir():
        return p  # a device or a FIFO: the reader refuses it with a message that says so
    stem = p if p.suffix else Path(str(p) + ".yaml")
    for rel in (stem, Path("specs") / stem):
        found = paths.resolve("scenes", rel)
        if found.is_file():
            return found
    raise InputError(f"no scene spec '{name}'; give a path or a built-in name ({', '.join(builtin_specs()) or 'none'})",
                     str(name), code="no-file")


def builtin_specs() -> list[str]:
    """Names of the built-in (and ``--home``) scene specs."""
    names = set()
    for folder in paths.search_path("scenes"):
        names |= {p.stem for p in (folder / "specs").glob("*.yaml")}
    return sorted(names)


def parse_scene_ref(ref: str) -> tuple[SceneSpec, int | None]:
    """A command-line scene: ``apartment:SEED`` (generated) or a spec name/path."""
    if ref.startswith("apartment:"):
        seed = ref.split(":", 1)[1]
        try:
            return generate(int(seed)), int(seed)
        except ValueError:
            raise InputError(f"'{ref}': the seed after 'apartment:' must be an integer", code="bad-scene") from None
    return load_spec(resolve_spec_path(ref)), None


def scenes_from_suite(scenes: dict, base_dir: str | Path | None = None, file: str | None = None
                      ) -> list[tuple[SceneSpec, int | None]]:
    """The scenes a suite's ``scenes:`` block names, in order (see the module docstring)."""
    if not isinstance(scenes, dict):
        raise InputError("'scenes' must be a mapping with 'generator' + 'seeds' or 'files'", file, code="bad-suite")
    has_gen, has_files = "generator" in scenes, "files" in scenes
    if has_gen == has_files:
        raise InputError("'scenes' needs exactly one of 'generator' (with 'seeds') or 'files'", file,
                         code="bad-suite")
    if has_files:
        extra = sorted(set(scenes) - {"files"})
        if extra:
            raise InputError(f"unknown key '{extra[0]}' in scenes with 'files'", file, code="bad-suite")
        files = scenes["files"]
        if not isinstance(files, list) or not files or not all(isinstance(f, str) for f in files):
            raise InputError("'scenes.files' must be a non-empty list of spec paths", file, code="bad-suite")
        return [(load_spec(resolve_spec_path(f, base_dir)), None) for f in files]
    extra = sorted(set(scenes) - {"generator", "seeds", "params"})
    if extra:
        raise InputError(f"unknown key '{extra[0]}' in scenes; known: generator, seeds, params", file,
                         code="bad-suite")
    name = scenes["generator"]
    if name not in GENERATORS:
        raise InputError(f"unknown scene generator '{name}'; known: {', '.join(GENERATORS)}", file, code="bad-suite")
    seeds = scenes.get("seeds")
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and not isinstance(s, bool)
                                                           for s in seeds):
        raise InputError("'scenes.seeds' must be a non-empty list of integers", file, code="bad-suite")
    params = scenes.get("params") or {}
    if not isinstance(params, dict):
        raise InputError("'scenes.params' must be a mapping of generator params", file, code="bad-suite")
    out = []
    for s in seeds:
        try:
            out.append((generate(s, **params), s))
        except InputError as exc:
            raise InputError(exc.message, file, code=exc.code) from None
    return out
