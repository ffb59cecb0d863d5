"""``consistnav-bt demo`` (what ``make demo`` runs): the executive against the baseline.

Runs the ``default`` suite (``scenes/suites/default.yaml``) with ``trees/consistnav.yaml``
and with the non-executive baseline ``trees/ablation/non_executive.yaml``, on the same
episodes and seeds, and prints SR, SPL and the six failure causes side by side. The two
run folders (and a report with the failure-cause chart) stay in ``--out``, so you can
``consistnav-bt render`` any episode afterwards.

Under the table it says how sure that table is (:func:`how_sure`): the SR and SPL
differences with their paired bootstrap 95% intervals and the exact McNemar p over the
demo's few episodes. Sixteen episodes give an interval tens of points wide, so the demo
shows what the executive does, not how much it gains; the measurement, on hundreds of
episodes, is in ``docs/results.md``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from consistnav_bt import paths
from consistnav_bt.trials import run_trial
from consistnav_bt.trials.analysis import paired
from consistnav_bt.trials.causes import CAUSES, LABELS
from consistnav_bt.trials.report import diff_cell, pct, write_report

#: ``(label, tree under trees/)`` in the order they are run and shown.
DEMO_TREES: tuple[tuple[str, str], ...] = (
    ("non_executive", "ablation/non_executive.yaml"),
    ("consistnav", "consistnav.yaml"),
)


def register(subparsers) -> None:
    """Add ``demo`` to the ``consistnav-bt`` parser."""
    p = subparsers.add_parser(
        "demo", help="run the default suite with consistnav and the non-executive baseline",
        description="Run the default suite with trees/consistnav.yaml and "
                    "trees/ablation/non_executive.yaml and print SR, SPL and the failure "
                    "causes side by side.")
    p.add_argument("--suite", default="default", help="suite (default: default)")
    p.add_argument("--out", metavar="DIR",
                   help="folder for the two runs (default: a new temporary folder)")
    p.add_argument("--workers", type=int, default=max(1, min(2, os.cpu_count() or 1)),
                   help="parallel episodes (default: 2, or 1 on a single core)")
    p.add_argument("--episodes", type=int, metavar="N", help="only the first N episodes")
    p.set_defaults(func=cmd_demo)


def side_by_side(summaries: list[tuple[str, dict]]) -> Table:
    """A rich table: one column per run, rows SR, SPL, then the six causes (percent)."""
    table = Table(title="Same episodes, same stack")
    table.add_column("")
    for label, _ in summaries:
        table.add_column(label, justify="right")
    table.add_row("episodes", *[str(s["episodes"]) for _, s in summaries])
    table.add_row("errors", *[str(s["errors"]) for _, s in summaries])
    table.add_row("SR (%)", *[pct(s["sr"]) for _, s in summaries])
    table.add_row("SPL (%)", *[pct(s["spl"]) for _, s in summaries])
    for cause in CAUSES:
        table.add_row(LABELS[cause] + " (%)",
                      *[pct(s["failure_causes"][cause]) for _, s in summaries])
    return table


def how_sure(a: list[dict], b: list[dict], label_a: str, label_b: str) -> str:
    """What the demo prints under its table: B - A in SR and SPL over the episodes both
    finished, each with its paired bootstrap 95% interval, McNemar's p, and where the
    measurement is. A pure function of the two runs' records."""
    p = paired(a, b)
    n = p["episodes"]
    if not n:
        return (f"{label_a} and {label_b} share no finished episode: nothing to compare. "
                f"The measurement is in docs/results.md.")
    return "\n".join([
        f"How sure, on these {n} episodes ({label_b} - {label_a}, paired bootstrap 95% "
        f"interval in brackets):",
        f"  SR  {diff_cell(p['sr_diff'], p['sr_ci'])} points (exact McNemar p = {p['p']:.3f}; "
        f"{p['only_b']} episode{'' if p['only_b'] == 1 else 's'} only {label_b} solved, "
        f"{p['only_a']} only {label_a})",
        f"  SPL {diff_cell(p['spl_diff'], p['spl_ci'])} points",
        f"An interval this wide is all {n} episodes can tell: the demo shows what the trees "
        f"do, not how much one gains. For the measurement (more episodes, paired intervals) "
        f"see docs/results.md.",
    ])


def cmd_demo(args) -> int:
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="consistnav-demo-"))
    console = Console()
    t0 = time.perf_counter()
    summaries, records = [], []
    for label, rel in DEMO_TREES:
        tree = paths.resolve("trees", rel)
        result = run_trial(tree, args.suite, out / label, workers=args.workers,
                           episodes=args.episodes, label=label)
        summaries.append((label, result.summary))
        records.append(result.records)
    write_report([out / label for label, _ in DEMO_TREES], out)
    console.print(side_by_side(summaries))
    (la, _), (lb, _) = DEMO_TREES
    console.print(how_sure(records[0], records[1], la, lb), markup=False, highlight=False,
                  soft_wrap=True)
    console.print(f"{time.perf_counter() - t0:.0f} s; runs, report.md and failure_causes.png "
                  f"in {out}")
    print(f"render an episode: consistnav-bt render {out / 'consistnav'} EPISODE_ID -o ep.gif",
          file=sys.stderr)
    return 0
