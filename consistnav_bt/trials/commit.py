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
"""

from __future__ import annotations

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


def short(commit: str) -> str:
    """A stamp for messages: 12 hex digits and the ``+dirty`` mark (``unknown`` as is)."""
    if commit == UNKNOWN:
        return commit
    sha, mark = (commit[:-len(DIRTY)], DIRTY) if commit.endswith(DIRTY) else (commit, "")
    return sha[:12] + mark


def _checkout(commit: str) -> str:
    """What to ``git checkout`` for a stamp: its short commit without the ``+dirty`` mark."""
    return short(commit).removesuffix(DIRTY)


def run_commits(run: dict) -> list[str]:
    """The stamps of a run (``run.json`` as read): the commit it started at, then each
    different one a resume was made at, in order. A run made before stamps existed is
    ``unknown``."""
    out = [str(run.get("commit") or UNKNOWN)]
    for entry in run.get("resumes") or ():
        c = entry.get("commit") if isinstance(entry, dict) else None
        if c and c not in out:
            out.append(str(c))
    return out


def commit_of(run: dict) -> str:
    """One run's stamp as shown in a table: its commit, or ``A then B`` if resumed at B."""
    return " then ".join(run_commits(run))


def check_one_commit(runs: list[tuple[str, dict]], fix: str) -> str:
    """The one commit every run of ``[(folder, run.json)]`` was made at; else raises
    ``error[mixed-commits]`` at the odd run's ``run.json``, naming it and the first run (or
    the run resumed at another commit) with their commits, and ``fix``: what to do, a
    template with ``{commit}`` (the first run's commit) and ``{odd}`` (the odd run)."""
    first: tuple[str, str] | None = None
    for name, run in runs:
        where = str(Path(name) / "run.json")
        found = run_commits(run)
        if len(found) > 1:
            raise InputError(f"run {name} was made at two commits ({short(found[0])}, then "
                             f"resumed at {short(found[1])}); "
                             f"{fix.format(commit=_checkout(found[0]), odd=name)}", where,
                             code="mixed-commits")
        if first is None:
            first = (name, found[0])
        elif found[0] != first[1]:
            raise InputError(f"runs {first[0]} (commit {short(first[1])}) and {name} (commit "
                             f"{short(found[0])}) were made at different commits; "
                             f"{fix.format(commit=_checkout(first[1]), odd=name)}",
                             where, code="mixed-commits")
    return first[1] if first else UNKNOWN
