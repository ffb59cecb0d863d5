"""``consistnav-bt ablate``: the Table 2 trees and the peers on the same episodes, at one commit.

What it runs (:func:`ablation_variants`):

- the paper's four Table 2 trees (:data:`~consistnav_bt.trials.report.ABLATION`: the
  non-executive baseline, + PCM, + FSEC, the full tree), and
- every **peer**: each ``trees/peers/*.yaml`` there is (:func:`peer_variants`), in the
  built-in ``trees/`` and in a ``--home``'s (a home file of the same name replaces the
  built-in one). A peer is what someone would build *without* the paper (a careful
  baseline), so its PCM / FSEC / SAAC marks read ``-``. Dropping a tree into
  ``trees/peers/`` is all it takes to add a row.

Each tree runs into ``DIR/<key>/`` (the file name without ``.yaml`` for a peer), one after
the other, on the same episodes and seeds; then ``DIR/table2.md``, ``DIR/table2.json`` and
``DIR/failure_causes.png`` (:func:`~consistnav_bt.trials.report.write_ablation`).

**One commit.** Every run stamps the commit of the code in its ``run.json``
(:mod:`~consistnav_bt.trials.commit`). Before anything runs, :func:`run_ablation` checks
that every run already in ``DIR`` was made at the commit of this checkout (so a ``--resume``
after a new commit stops at once, not after hours), and the table is refused if its runs'
commits differ anyway; both are ``error[mixed-commits]``. The commit is printed above the
table.

::

    from consistnav_bt.trials.ablate import run_ablation
    result = run_ablation("val", "runs/ablation", workers=2)      # resume=True to continue
    print(result["markdown"])
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.outputs import check_output_dir
from consistnav_bt.trials import commit as commits
from consistnav_bt.trials import report as reporting
from consistnav_bt.trials.lock import FolderLock
from consistnav_bt.trials.runner import compile_tree, run_trial
from consistnav_bt.trials.store import RUN_FILE, read_run_file
from consistnav_bt.trials.report import Variant

#: The folder under ``trees/`` whose ``*.yaml`` files are the peers.
PEERS_DIR = "peers"


def peer_variants() -> list[Variant]:
    """A :class:`~consistnav_bt.trials.report.Variant` per ``trees/peers/*.yaml`` found
    (built-in, then ``--home``, a later one of the same name replacing an earlier), sorted
    by name. A peer named like an ablation variant (``pcm.yaml``) would share its folder:
    it is refused, one line at the file."""
    found: dict[str, Path] = {}
    for folder in paths.search_path("trees"):
        for f in sorted((folder / PEERS_DIR).glob("*.yaml")):
            found[f.stem] = f
    reserved = {v.key for v in reporting.ABLATION}
    out = []
    for key, path in sorted(found.items()):
        if key in reserved:
            raise InputError(f"a peer tree may not be named like an ablation variant ({key}): "
                             f"both would run into DIR/{key}/; rename the file", str(path),
                             code="bad-tree")
        out.append(Variant(key, f"Peer: {key}", str(path), None, None, None))
    return out


def ablation_variants() -> list[Variant]:
    """What ``ablate`` runs, in table order: the four Table 2 trees, then the peers."""
    return list(reporting.ABLATION) + peer_variants()


def tree_file(variant: Variant) -> Path:
    """A variant's tree file: as given when absolute (a peer), else under ``trees/``."""
    p = Path(variant.tree)
    p = p if p.is_absolute() else paths.resolve("trees", variant.tree)
    if not p.is_file():
        raise InputError(f"tree '{variant.tree}' of variant {variant.key} not found (give a path, "
                         f"or a file under trees/)", variant.tree, code="bad-tree")
    return p


def check_commits(out: Path, variants: Sequence[Variant], commit: str,
                  code: str | None = None) -> None:
    """Every run already in ``out`` must have been made at ``commit`` (this checkout's), or
    at a commit with the same ``code`` (:func:`~consistnav_bt.trials.commit.same_code`: a
    docs-only commit in between is fine): else ``error[mixed-commits]`` at that run's
    ``run.json``, before anything runs."""
    for v in variants:
        run_file = out / v.key / RUN_FILE
        if not run_file.is_file():
            continue
        made = commits.run_stamps(read_run_file(run_file))
        here = {"commit": commit, "code": code}
        if not all(commits.same_code(s, here) for s in made):
            odd = next(s["commit"] for s in made if not commits.same_code(s, here))
            raise InputError(
                f"{out / v.key} was made at commit {commits.short(odd)}, this checkout is at "
                f"{commits.short(commit)}; an ablation table needs every run at one commit: "
                f"git checkout {commits.short(odd).removesuffix(commits.DIRTY)} and run ablate "
                f"--resume there, or start the ablation again into a new --out",
                str(run_file), code="mixed-commits")


def run_ablation(suite: Any, out: str | Path, *, variants: Sequence[Variant] | None = None,
                 resume: bool = False, force_resume: bool = False, overrides: dict | None = None,
                 feed: Any = None, **trial: Any) -> dict:
    """Run every variant (default :func:`ablation_variants`) on ``suite`` into ``out`` and
    write Table 2; returns :func:`~consistnav_bt.trials.report.write_ablation`'s result.

    ``resume`` / ``force_resume`` continue the variants already started (a variant not
    started yet starts fresh); ``trial`` goes to every :func:`run_trial` (``workers``,
    ``seed``, ``episodes``, ``episode_fn``, ...). Every tree is compiled before the first
    episode runs; a folder holding results is refused without ``resume``; runs in ``out``
    made at another commit are refused before anything runs (module docstring)."""
    out = Path(out)
    variants = ablation_variants() if variants is None else list(variants)
    overrides = dict(overrides or {})
    trees = [(v, tree_file(v)) for v in variants]
    for _, tree in trees:  # every tree must compile before the first episode runs
        compile_tree(tree, overrides)
    resume = resume or force_resume
    if out.is_dir() and any(p.name != ".lock" for p in out.iterdir()) and not resume:
        raise InputError(f"output folder {out} already holds results; use --resume to "
                         f"continue that ablation, or another --out", str(out), code="out-exists")
    check_output_dir(out, "--out")
    with FolderLock(out):
        check_commits(out, variants, commits.code_commit(), commits.code_version())
        runs = {}
        for variant, tree in trees:
            sub = out / variant.key
            started = (sub / RUN_FILE).is_file()
            run_trial(tree, suite, sub, resume=resume and started,
                      force_resume=force_resume and started, overrides=overrides,
                      label=variant.key, feed=feed, **trial)
            runs[variant.key] = reporting.load(sub, variant.label)
        name = next(iter(runs.values())).summary["suite"]
        return reporting.write_ablation(runs, name, out, variants)
