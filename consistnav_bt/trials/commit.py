"""Which commit of the code a run was made at, and the check that runs compared share one.

A table assembled from runs made at different commits compares different programs, and
nothing in the table says so. So every run stamps the commit it was made at into
``run.json`` (``commit``, and each resume's ``commit`` in ``resumes``), and the tables that
put runs side by side (``ablate``'s ``table2.md``, ``report``) refuse runs made at different
commits with one line, ``error[mixed-commits]``, naming the two runs, their commits and the
way out.

The stamp (:func:`code_commit`) is

- the checkout's ``HEAD`` commit (40 hex digits) when the package runs from a git checkout;
- with ``+dirty`` appended when the code differs from that commit: a tracked file under
  :data:`CODE_PATHS` (the package, the behaviours, the trees, the scenes and suites, the
  build files) has uncommitted changes, or a new file there is not yet committed (an
  untracked ``trees/peers/careful.yaml`` changes what ``ablate`` runs). Files git ignores
  (``__pycache__``) and changes elsewhere (``docs/``, ``tests/``) do not count;
- ``unknown`` outside a git checkout (an installed wheel), or when git cannot be run.

``+dirty`` runs compare only with runs of the same stamp; the run hash (``run_hash``, every
input's sha256) is what tells two dirty runs of one commit apart.

Beside the commit, a run records ``code`` (:func:`code_version`): a digest of the
:data:`CODE_PATHS` as committed (``git ls-tree HEAD`` of them), ``null`` when the checkout is
dirty or not a checkout. Two stamps are **the same code** when their commits are equal, or
when both carry a ``code`` and those are equal: a commit that touches only ``docs/`` or
``tests/`` moves ``HEAD`` but changes no episode, so a run resumed after it, or a table of
runs either side of it, is not refused (:func:`same_code`). Runs recorded before ``code``
existed compare by commit alone.
"""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.errors import InputError

#: The folders and files whose changes make a checkout ``+dirty`` (what decides an episode).
CODE_PATHS: tuple[str, ...] = ("consistnav_bt", "behaviours", "trees", "scenes",
                               "pyproject.toml", "setup.py")
UNKNOWN = "unknown"
DIRTY = "+dirty"


def _git(root: Path, *args: str) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True,
                              timeout=30, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError):
        return None


def code_commit(root: str | Path | None = None) -> str:
    """The commit stamp of the code in ``root`` (default: the checkout this package runs
    from); see the module docstring for its three forms."""
    root = paths.checkout_root() if root is None else Path(root)
    if root is None:
        return UNKNOWN
    top = _git(root, "rev-parse", "--show-toplevel")
    if top is None or top.returncode or Path(top.stdout.strip()).resolve() != Path(root).resolve():
        return UNKNOWN  # not a checkout of its own (a copy inside some other repository)
    head = _git(root, "rev-parse", "--verify", "HEAD")
    if head is None or head.returncode:
        return UNKNOWN  # a repository without a commit yet
    status = _git(root, "status", "--porcelain", "--untracked-files=normal", "--", *CODE_PATHS)
    dirty = status is None or status.returncode != 0 or bool(status.stdout.strip())
    return head.stdout.strip() + (DIRTY if dirty else "")


def code_version(root: str | Path | None = None) -> str | None:
    """A digest (16 hex digits) of the committed :data:`CODE_PATHS` in ``root`` (default: the
    checkout this package runs from): what decides an episode, without ``docs/`` or
    ``tests/``. ``None`` when the code is not a clean checkout's (``unknown`` or ``+dirty``
    stamps), which then compare by stamp alone."""
    root = paths.checkout_root() if root is None else Path(root)
    if root is None:
        return None
    stamp = code_commit(root)
    if stamp == UNKNOWN or stamp.endswith(DIRTY):
        return None
    tree = _git(root, "ls-tree", "HEAD", "--", *CODE_PATHS)
    if tree is None or tree.returncode:
        return None
    return hashlib.sha256(tree.stdout.encode()).hexdigest()[:16]


def stamp_of(run: dict) -> dict:
    """The start stamp of a run (``run.json`` as read): ``{"commit", "code"}``."""
    return {"commit": str(run.get("commit") or UNKNOWN), "code": run.get("code")}


def same_code(a: dict, b: dict) -> bool:
    """Whether two stamps (``{"commit", "code"}``) are the same code: equal commits, or equal
    ``code`` digests on both (module docstring)."""
    if a.get("commit") == b.get("commit"):
        return True
    return bool(a.get("code")) and a.get("code") == b.get("code")


def short(commit: str) -> str:
    """A stamp for messages: 12 hex digits and the ``+dirty`` mark (``unknown`` as is)."""
    if commit == UNKNOWN:
        return commit
    sha, mark = (commit[:-len(DIRTY)], DIRTY) if commit.endswith(DIRTY) else (commit, "")
    return sha[:12] + mark


def _checkout(commit: str) -> str:
    """What to ``git checkout`` for a stamp: its short commit without the ``+dirty`` mark."""
    return short(commit).removesuffix(DIRTY)


def run_stamps(run: dict) -> list[dict]:
    """The code versions of a run (``run.json`` as read), as stamps ``{"commit", "code"}``:
    the one it started at, then each resume's that is not the same code as any before
    (:func:`same_code`), in order. A run made before stamps existed is ``unknown``."""
    out = [stamp_of(run)]
    for entry in run.get("resumes") or ():
        c = entry.get("commit") if isinstance(entry, dict) else None
        if not c:
            continue
        stamp = {"commit": str(c), "code": entry.get("code")}
        if not any(same_code(stamp, seen) for seen in out):
            out.append(stamp)
    return out


def run_commits(run: dict) -> list[str]:
    """The commits of :func:`run_stamps`: the commit a run started at, then each resume's
    commit that holds different code, in order (a resume after a docs-only commit adds
    none)."""
    return [s["commit"] for s in run_stamps(run)]


def commit_of(run: dict) -> str:
    """One run's stamp as shown in a table: its commit, or ``A then B`` if resumed at B with
    other code."""
    return " then ".join(run_commits(run))


def check_one_commit(runs: list[tuple[str, dict]], fix: str) -> str:
    """The one commit every run of ``[(folder, run.json)]`` was made at; else raises
    ``error[mixed-commits]`` at the odd run's ``run.json``, naming it and the first run (or
    the run resumed at another commit) with their commits, and ``fix``: what to do, a
    template with ``{commit}`` (the first run's commit) and ``{odd}`` (the odd run)."""
    first: tuple[str, dict] | None = None
    for name, run in runs:
        where = str(Path(name) / "run.json")
        found = [s["commit"] for s in run_stamps(run)]
        if len(found) > 1:
            raise InputError(f"run {name} was made at two commits ({short(found[0])}, then "
                             f"resumed at {short(found[1])}); "
                             f"{fix.format(commit=_checkout(found[0]), odd=name)}", where,
                             code="mixed-commits")
        stamp = stamp_of(run)
        if first is None:
            first = (name, stamp)
        elif not same_code(stamp, first[1]):
            raise InputError(f"runs {first[0]} (commit {short(first[1]['commit'])}) and {name} "
                             f"(commit {short(stamp['commit'])}) were made at different commits; "
                             f"{fix.format(commit=_checkout(first[1]['commit']), odd=name)}",
                             where, code="mixed-commits")
    return first[1]["commit"] if first else UNKNOWN
