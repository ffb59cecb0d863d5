"""``consistnav-bt replay``: read a tick snapshot back.

::

    consistnav-bt replay FILE                      the run at a glance (states, actions, failures)
    consistnav-bt replay FILE --tick N             the tree with each node's status at tick N,
                                                   the executive state and the blackboard diff
    consistnav-bt replay FILE --when EXPR          the ticks where EXPR holds (see
                                                   consistnav_bt.debug.expressions)
    consistnav-bt replay FILE --sources            the tree files stored in the snapshot

A damaged file prints one warning line on stderr and replays up to its last whole tick.
Exit codes: 0 ok, 1 a file or expression that cannot be used, 2 usage.
"""

from __future__ import annotations

import argparse
import sys

from py_trees import console

from consistnav_bt.debug import replay
from consistnav_bt.debug.reader import read_snapshot


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` subcommand."""
    p = subparsers.add_parser(
        "replay", help="replay a tick snapshot: a tick's tree, state and diff, or the ticks matching --when",
        description="Replay a tick snapshot written by consistnav_bt.debug.recorder.SnapshotRecorder "
                    "(docs/snapshots.md).",
        epilog="examples: replay run.snap.jsonl.gz --tick 12 | --when 'state changed' | "
               "--when 'state == VERIFY and VerifiedStopGate == FAILURE' | --when '/act/action == STOP'")
    p.add_argument("file", metavar="FILE", help="a snapshot file (.snap.jsonl.gz)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--tick", type=int, metavar="N", help="show tick N (negative: from the end, -1 is the last)")
    what.add_argument("--when", metavar="EXPR", help="list the ticks where EXPR holds, e.g. 'state changed', "
                                                     "'state == VERIFY', 'NodeName == FAILURE', "
                                                     "'/act/action == STOP', '/exec/active changed'")
    what.add_argument("--sources", action="store_true", help="print the tree files stored in the snapshot")
    p.add_argument("--visited-only", action="store_true",
                   help="with --tick: fold the children of composites that did not run into '...'")
    p.add_argument("--full", action="store_true",
                   help="with --tick: print every key's value after the tick, not only the changes")
    p.add_argument("--ascii", action="store_true", help="draw with ascii symbols instead of unicode")
    p.set_defaults(func=run)


def _wants_ascii(args: argparse.Namespace) -> bool:
    if args.ascii:
        return True
    encoding = getattr(sys.stdout, "encoding", None) or "ascii"
    try:
        "\u2713\u2715".encode(encoding)
    except (LookupError, UnicodeEncodeError):
        return True
    return False


def run(args: argparse.Namespace) -> int:
    snapshot = read_snapshot(args.file, on_warning=lambda line: print(line, file=sys.stderr))
    if args.tick is not None:
        colour = console.has_colours and hasattr(sys.stdout, "isatty") and sys.stdout.isatty()
        out = replay.render_tick(snapshot, args.tick, visited_only=args.visited_only, full=args.full,
                                 unicode=not _wants_ascii(args), colour=colour)
    elif args.when is not None:
        out = replay.render_when(snapshot, args.when)
    elif args.sources:
        out = replay.render_sources(snapshot)
    else:
        out = replay.render_overview(snapshot)
    print(out)
    return 0
