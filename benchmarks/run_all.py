"""Run every benchmark in turn (``make bench``), each in its own process, and print its report.

Run::

    .venv/bin/python -m benchmarks.run_all [--only NAME ...] [--list]

Each benchmark is a module ``benchmarks.bench_<name>`` with its own options and its own
section in ``docs/benchmarks.md``; this runs them with their defaults, one at a time (they
measure time, so they must not share the 2 cores), and stops at nothing: a benchmark that
fails is reported and the next one runs. The whole set takes about 20-30 minutes here.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

#: In the order of the layers: engine, executive, world, stack, snapshots, trials.
BENCHMARKS = ("compile", "tick_overhead", "memory", "executive_tick", "render", "step", "perception",
              "snapshots", "viewer", "feed", "trials")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.run_all", description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, metavar="NAME",
                        help=f"run only these ({', '.join(BENCHMARKS)})")
    parser.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    args = parser.parse_args(argv)
    here = Path(__file__).resolve().parent
    missing = [b for b in BENCHMARKS if not (here / f"bench_{b}.py").is_file()]
    if missing:
        print(f"benchmarks/run_all.py: no module for {', '.join(missing)}", file=sys.stderr)
        return 1
    if args.list:
        print("\n".join(BENCHMARKS))
        return 0
    failed = []
    for name in args.only or BENCHMARKS:
        print(f"\n=== benchmarks.bench_{name} ===", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, "-m", f"benchmarks.bench_{name}"], cwd=here.parent)
        print(f"=== {name}: exit {rc}, {time.perf_counter() - t0:.0f} s ===", flush=True)
        if rc != 0:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
