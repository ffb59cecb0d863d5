"""Writing a command's output file: one checked place, one error style.

Every command that writes a file the user named (``schema -o``, ``show -o``, ``graph -o``,
``scenes render -o``, ...) goes through :func:`write_output` (or checks the place first
with :func:`check_output` when the output comes from another program, such as Graphviz's
``dot``). A path that cannot be written - a folder, a parent that cannot be created, a
read-only or virtual file system such as ``/proc`` - is one line, exit 1::

    /proc/x/s.json: error[bad-out]: the folder /proc/x does not exist; give -o a writable file path

The file is written to a temporary name beside it and renamed, so a reader (or a killed
run) never sees half a file.

A command that writes into a *folder* the user named (``trial --out``, ``report -o``)
checks it with :func:`check_output_dir`, which creates it (and its parents) first::

    /proc/x: error[bad-out]: cannot write to --out /proc/x (No such file or directory); give --out a writable folder
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from consistnav_bt.errors import InputError


def _fail(path: Path, why: str, option: str) -> InputError:
    return InputError(f"{why}; give {option} a writable file path", str(path), code="bad-out")


def check_output(path: str | os.PathLike, option: str = "-o") -> Path:
    """The output path; :class:`InputError` ``bad-out`` if it cannot be written (checked by
    creating and removing a scratch file beside it). Its folder must exist: a mistyped path
    is an error, not a new folder."""
    p = Path(path)
    if p.is_dir():
        raise _fail(p, f"{p} is a folder, not a file", option)
    parent = p.parent
    if not parent.exists():
        raise _fail(p, f"the folder {parent} does not exist", option)
    if not parent.is_dir():
        raise _fail(p, f"{parent} is not a folder", option)
    probe = parent / f".{p.name}.probe{os.getpid()}"
    try:
        with open(probe, "wb"):
            pass
    except OSError as exc:
        raise _fail(p, f"cannot write in {parent} ({exc.strerror or exc})", option) from None
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    return p


def write_output(path: str | os.PathLike, data: str | bytes, option: str = "-o") -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, then rename)."""
    p = check_output(path, option)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    tmp = p.with_name(f".{p.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(raw)
        os.replace(tmp, p)
    except OSError as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise _fail(p, f"cannot write {p} ({exc.strerror or exc})", option) from None
    return p


def check_output_dir(path: str | os.PathLike, option: str = "--out") -> Path:
    """The output folder, created with its parents; :class:`InputError` ``bad-out`` if it
    is a file, cannot be created, or cannot hold a file (checked with a scratch file)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(f"{option} {p} is a file, not a folder; give {option} a writable folder",
                         str(p), code="bad-out")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p, prefix=".probe-"):
            pass
    except OSError as exc:
        raise InputError(f"cannot write to {option} {p} ({exc.strerror or exc}); give {option} "
                         f"a writable folder", str(p), code="bad-out") from None
    return p
