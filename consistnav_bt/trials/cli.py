"""The trial commands: ``trial``, ``ablate``, ``report``, ``render`` (docs/trials.md).

::

    consistnav-bt trial --tree trees/consistnav.yaml --suite smoke --out runs/smoke
    consistnav-bt trial --tree consistnav.yaml --suite val --out runs/val --workers 2 --resume
    consistnav-bt ablate --suite val --out runs/ablation --workers 2
    consistnav-bt ablate --suite test --out runs/test --workers 2 --resume
    consistnav-bt trial --tree consistnav.yaml --suite val --out runs/val-egl --renderer egl
    consistnav-bt report runs/ablation/non_executive runs/ablation/consistnav -o runs/report
    consistnav-bt render runs/smoke apartment-0001-e00 -o ep.gif

Exit codes follow the dispatcher: 0 ok, 1 invalid input (one line, no traceback), 2 usage.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.errors import InputError
from consistnav_bt.trials import live
from consistnav_bt.trials import report as reporting
from consistnav_bt.trials import run_trial
from consistnav_bt.trials.backends import BACKENDS, DEFAULT_EPISODE_TIMEOUT
from consistnav_bt.trials.runner import SNAPSHOT_MODES
from consistnav_bt.trials.suite import RENDERERS


def parse_set(text: str):
    """``--set k=v``, the value read as a YAML scalar (the tree commands' parser)."""
    from consistnav_bt.engine.tree.cli import parse_set as tree_parse_set

    return tree_parse_set(text)


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _seconds(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return v


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--suite", required=True, metavar="S",
                   help="suite file, or a name in scenes/suites/ (smoke, val, default, test, large)")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder")
    p.add_argument("--episodes", type=_positive, metavar="N",
                   help="run only the first N episodes of the suite (scene-interleaved)")
    p.add_argument("--workers", type=_positive, default=1, metavar="W",
                   help="parallel episodes (local processes, or Ray CPUs); default 1")
    p.add_argument("--backend", choices=BACKENDS, default="local",
                   help="local process pool (default) or ray")
    p.add_argument("--address", metavar="A",
                   help="with --backend ray: join this cluster (auto, ray://host:10001)")
    p.add_argument("--seed", type=int, metavar="K", help="suite seed (default: the suite's seed:)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out: skip finished episodes (refused if the "
                        "run's inputs changed since it started)")
    p.add_argument("--force-resume", action="store_true",
                   help="resume even though tree files, leaf or package code, the suite or "
                        "the config changed since the run started (recorded in run.json)")
    p.add_argument("--episode-timeout", type=_seconds, default=DEFAULT_EPISODE_TIMEOUT,
                   metavar="SECONDS",
                   help="an episode running longer is stopped (its worker killed) and "
                        f"recorded as an episode-timeout error; default {DEFAULT_EPISODE_TIMEOUT:g}")
    p.add_argument("--snapshots", choices=SNAPSHOT_MODES, default="none",
                   help="tick snapshots into DIR/snapshots/ (consistnav-bt replay reads them)")
    p.add_argument("--frames", action="store_true",
                   help="with --snapshots or --live: also record camera frames, map changes and "
                        "every frontier and candidate, for `consistnav-bt view` (docs/viewer.md)")
    p.add_argument("--set", dest="overrides", action="append", type=parse_set, default=[],
                   metavar="K=V", help="override a tree param (repeatable)")
    p.add_argument("--renderer", choices=RENDERERS, default=None,
                   help="tiny (pybullet's TinyRenderer, the default) or egl (OpenGL through "
                        "EGL, Mesa's llvmpipe without a GPU; one thread per worker unless "
                        "LP_NUM_THREADS is set); over the suite's camera.renderer, part of "
                        "the run hash")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    live.add_options(p)


def register(subparsers) -> None:
    """Add ``trial``, ``ablate``, ``report`` and ``render`` to the ``consistnav-bt`` parser."""
    p = subparsers.add_parser(
        "trial", help="run a tree on a suite: DIR/episodes.jsonl and DIR/summary.json",
        description="Run a tree on every episode of a suite. Writes DIR/episodes.jsonl "
                    "(one line per finished episode) and DIR/summary.json.")
    p.add_argument("--tree", required=True, metavar="T", help="tree file (or a name under trees/)")
    _add_run_options(p)
    p.set_defaults(func=cmd_trial)

    p = subparsers.add_parser(
        "ablate", help="run the four ablation trees and the peers on the same episodes, at "
                       "one commit; Table 2 and the chart",
        description="Run non_executive, pcm, pcm_fsec, consistnav and every tree in "
                    "trees/peers/ on the same episodes, each into DIR/<variant>/, at one "
                    "commit, and write DIR/table2.md (stamped with the commit, with paired "
                    "95% intervals), DIR/table2.json and DIR/failure_causes.png.")
    _add_run_options(p)
    p.set_defaults(func=cmd_ablate)

    p = subparsers.add_parser(
        "report", help="compare run folders: tables, failure-cause chart, SR per category",
        description="Compare trial folders; writes report.md, report.json and "
                    "failure_causes.png into -o (default: the first folder).")
    p.add_argument("dirs", nargs="+", metavar="DIR")
    p.add_argument("-o", "--out", metavar="OUT", help="folder for the report files")
    p.add_argument("--allow-mixed-commits", action="store_true",
                   help="compare runs made at different commits (refused by default with "
                        "error[mixed-commits]); the report names each run's commit")
    p.set_defaults(func=cmd_report)

    p = subparsers.add_parser(
        "render", help="draw an episode top-down: trajectory, candidates, frontiers, states",
        description="Draw one episode of a run: .png (whole episode), .gif (animated), "
                    ".mp4 (needs imageio-ffmpeg).")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("episode_id", metavar="EPISODE_ID")
    p.add_argument("-o", "--out", required=True, metavar="FILE")
    p.add_argument("--fps", type=_positive, default=8)
    p.set_defaults(func=cmd_render)


def _tree_path(name: str) -> Path:
    p = paths.resolve("trees", name)
    if not p.is_file() and not p.suffix:
        p = paths.resolve("trees", name + ".yaml")
    if not p.is_file():
        raise InputError(f"tree '{name}' not found (give a path, or a file under trees/)",
                         name, code="bad-tree")
    return p


def _print_summary(summary: dict, out: Path) -> None:
    print(json.dumps(summary, indent=2))
    print(f"wrote {out / 'episodes.jsonl'} and {out / 'summary.json'}", file=sys.stderr)


def _frames_options(args) -> dict | None:
    """``--frames`` as the episode function's option; a usage error (exit 2) without
    ``--snapshots failures|all`` or ``--live``, which it needs."""
    if not getattr(args, "frames", False):
        return None
    if args.snapshots == "none" and getattr(args, "live", None) is None:
        print(f"consistnav-bt {args.command}: error: --frames needs --snapshots failures, "
              f"--snapshots all or --live (frames are recorded into the snapshots, or shown "
              f"live)", file=sys.stderr)
        raise SystemExit(2)
    return {"frames": True}


def _run(args, tree: Path, out: Path, label: str | None = None, feed=None) -> dict:
    """One trial; :func:`run_trial` compiles the tree before any worker starts."""
    options = _frames_options(args)
    result = run_trial(tree, args.suite, out, seed=args.seed, episodes=args.episodes,
                       workers=args.workers, backend=args.backend, address=args.address,
                       resume=args.resume, force_resume=args.force_resume,
                       episode_timeout=args.episode_timeout, snapshots=args.snapshots,
                       overrides=dict(args.overrides), progress=not args.no_progress,
                       label=label, options=options, feed=feed,
                       renderer=getattr(args, "renderer", None))
    return result.summary


def cmd_trial(args) -> int:
    out = Path(args.out)
    tree = _tree_path(args.tree)
    with live.watching(args, tree, f"consistnav-bt live: {args.tree} on {args.suite}") as feed:
        summary = _run(args, tree, out, feed=feed)
    _print_summary(summary, out)
    return 0


def cmd_ablate(args) -> int:
    from consistnav_bt.trials.ablate import ablation_variants, run_ablation, tree_file

    variants = ablation_variants()
    out = Path(args.out)
    title = f"consistnav-bt live: ablation on {args.suite}"
    with live.watching(args, tree_file(variants[0]), title) as feed:
        result = run_ablation(args.suite, out, variants=variants, resume=args.resume,
                              force_resume=args.force_resume, overrides=dict(args.overrides),
                              feed=feed, seed=args.seed, episodes=args.episodes,
                              workers=args.workers, backend=args.backend, address=args.address,
                              episode_timeout=args.episode_timeout, snapshots=args.snapshots,
                              progress=not args.no_progress, options=_frames_options(args))
    print(result["markdown"], end="")
    print(f"wrote {out / 'table2.md'}, {out / 'table2.json'} and {out / 'failure_causes.png'}",
          file=sys.stderr)
    return 0


def cmd_report(args) -> int:
    out = Path(args.out) if args.out else Path(args.dirs[0])
    result = reporting.write_report(args.dirs, out, allow_mixed_commits=args.allow_mixed_commits)
    print(result["markdown"], end="")
    print(f"wrote {out / 'report.md'}, {out / 'report.json'} and {out / 'failure_causes.png'}",
          file=sys.stderr)
    return 0


def cmd_render(args) -> int:
    from consistnav_bt.trials import load_run
    from consistnav_bt.trials.render import render_episode

    _, records = load_run(args.dir)
    record = next((r for r in records if r["episode_id"] == args.episode_id), None)
    if record is None:
        raise InputError(f"no episode '{args.episode_id}' in {args.dir}/episodes.jsonl",
                         str(args.dir), code="no-episode")
    if record.get("error"):
        raise InputError(f"episode '{args.episode_id}' ended in an error "
                         f"({record['error']['message']}); there is nothing to draw",
                         str(args.dir), code="no-trace")
    out = render_episode(args.dir, args.episode_id, args.out, fps=args.fps, record=record)
    print(f"wrote {out}", file=sys.stderr)
    return 0
