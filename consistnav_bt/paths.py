"""Where the content folders are: built-in ``behaviours/``, ``trees/``, ``scenes/``, and a user's.

The built-in folders sit at the top of a checkout; in an installed wheel they travel inside
the package as ``consistnav_bt/_content/<name>``. A user's own folder (``--home DIR`` or the
``CONSISTNAV_HOME`` environment variable) may hold ``behaviours/``, ``trees/`` and
``scenes/`` of its own, searched after the built-in ones.
"""

from __future__ import annotations

import os
from pathlib import Path

CONTENT = ("behaviours", "trees", "scenes")

_PACKAGE = Path(__file__).resolve().parent
_home_override: Path | None = None


def set_home(path: str | os.PathLike | None) -> None:
    """Set the user's home folder for this process (the ``--home`` option)."""
    global _home_override
    _home_override = Path(path).resolve() if path else None


def home() -> Path | None:
    """The user's content folder, from ``--home`` or ``CONSISTNAV_HOME``, or None."""
    if _home_override is not None:
        return _home_override
    env = os.environ.get("CONSISTNAV_HOME")
    return Path(env).resolve() if env else None


def checkout_root() -> Path | None:
    """The checkout this package runs from, if it runs from one (else None)."""
    root = _PACKAGE.parent
    if (root / "pyproject.toml").is_file() and (root / "behaviours").is_dir():
        return root
    return None


def builtin(name: str) -> Path:
    """The built-in folder ``name`` (one of :data:`CONTENT`), in the checkout or the wheel."""
    if name not in CONTENT:
        raise ValueError(f"unknown content folder {name!r}; expected one of {CONTENT}")
    root = checkout_root()
    if root is not None:
        return root / name
    return _PACKAGE / "_content" / name


def search_path(name: str) -> list[Path]:
    """The folders searched for ``name`` content: built-in first, then the user's."""
    out = [builtin(name)]
    h = home()
    if h is not None and (h / name).is_dir():
        out.append(h / name)
    return out


def resolve(name: str, relative: str | os.PathLike) -> Path:
    """A file given on the command line: as given if it exists, else under the content folders.

    ``resolve("trees", "consistnav.yaml")`` finds the built-in tree from any directory.
    """
    p = Path(relative)
    if p.exists() or p.is_absolute():
        return p
    for folder in reversed(search_path(name)):
        candidate = folder / p
        if candidate.exists():
            return candidate
        if p.parts and p.parts[0] == name and (folder / Path(*p.parts[1:])).exists():
            return folder / Path(*p.parts[1:])
    return p


def find_suite(name: str | os.PathLike) -> Path:
    """A suite named on the command line: as given, else under ``scenes/suites/`` or ``scenes/``.

    ``smoke``, ``smoke.yaml``, ``suites/smoke.yaml`` and a path all work; a name that is found
    nowhere comes back unchanged (the caller reports it).
    """
    p = Path(name)
    if p.is_file():
        return p
    candidates = [str(p)] if p.suffix else [str(p) + ".yaml", str(p)]
    for c in candidates:
        for rel in (Path("suites") / c, Path(c)):
            r = resolve("scenes", rel)
            if r.is_file():
                return r
    return p


def display_path(path: str | os.PathLike) -> str:
    """A path as diagnostics print it: relative to the working directory when inside it."""
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except (ValueError, OSError):
        return str(p)
