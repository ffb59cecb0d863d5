"""``consistnav-bt view``: a snapshot (or every snapshot of a run) as self-contained HTML pages.

::

    consistnav-bt view runs/x/snapshots/ep.snap.jsonl.gz -o ep.html     one episode's page
    consistnav-bt view runs/x -o runs/x/pages                            a page per snapshot + index.html
    consistnav-bt view ep.snap.jsonl.gz -o ep.html --when 'state == VERIFY'   matches become markers

A damaged snapshot still gives a page, for the ticks it holds, with a banner saying where it
stopped (and the reader's one warning line on stderr). A file that is not a snapshot, or of
an unknown format version, is one error line, exit 1; usage errors exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from consistnav_bt.outputs import check_output, write_output


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view", help="draw a tick snapshot (or a run's snapshots) as a self-contained HTML page",
        description="Write a snapshot as one HTML file (tree, timeline, blackboard, candidates, map, "
                    "camera; no network needed, opens from file://), or, for a run folder, a page "
                    "per snapshot and a sortable index.html (docs/viewer.md).",
        epilog="examples: view run/snapshots/ep.snap.jsonl.gz -o ep.html | view runs/smoke -o pages "
               "| view ep.snap.jsonl.gz -o ep.html --when 'state == FAILOVER'")
    p.add_argument("source", metavar="SNAPSHOT|RUN_DIR",
                   help="a snapshot file (.snap.jsonl.gz), or a trial folder holding snapshots/")
    p.add_argument("-o", "--out", required=True, metavar="FILE|DIR",
                   help="the page to write (for a snapshot), or the folder for the pages (for a run)")
    p.add_argument("--when", metavar="EXPR",
                   help="mark the ticks where EXPR holds (the replay language, docs/snapshots.md)")
    p.set_defaults(func=run)


def _warn(line: str) -> None:
    print(line, file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from consistnav_bt.viewer.index import build_run
    from consistnav_bt.viewer.page import build_page

    source = Path(args.source)
    if source.is_dir():
        entries = build_run(source, args.out, when=args.when, warn=_warn)
        pages = sum(1 for e in entries if e.page)
        print(f"wrote {Path(args.out) / 'index.html'} and {pages} episode page{'s' if pages != 1 else ''}",
              file=sys.stderr)
        return 0
    check_output(args.out)  # before the work: a bad -o fails fast
    text, snapshot = build_page(source, when=args.when, on_warning=_warn)
    out = write_output(args.out, text)
    print(f"wrote {out} ({len(snapshot.ticks)} ticks, {len(text) / 1e6:.2f} MB)", file=sys.stderr)
    return 0
