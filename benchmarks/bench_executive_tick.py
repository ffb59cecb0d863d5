"""Benchmark: one tick of the compiled ``trees/consistnav.yaml`` on the harness, 200 candidates.

Run::

    .venv/bin/python -m benchmarks.bench_executive_tick [--steps 300] [--runs 3] [--tree PATH]

The world-free harness scripts 200 objects seen once at step 0 (so the memory holds about
200 candidates), plus 10 weak flickering target look-alikes and 10 non-target objects that
keep the memory busy, and two far frontiers; the agent pursues candidates for the whole
run. Each tick of the tree (Perceive, UpdateMaps, UpdateCandidateMemory,
TrackActiveCandidate, the executive, PlanAction, StopOnSuccess, the four guards,
EmitAction; the harness's world step excluded) is timed; ticks of the 12-turn initial scan
are left out. Reported: the median and p90 of each run, and the best median (the figure
the 1 ms budget is checked against; a shared machine's preemption shows in p90).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections import Counter

import numpy as np

from consistnav_bt.engine import blackboard
from consistnav_bt.stack.harness import Harness, crowded_script
from consistnav_bt.tree import compile_file

#: The budget of one tick with about 200 candidates (issue: "at most 1 ms"). A benchmark
#: checks it (exit 1 when not met); tests only check deterministic proxies of it.
BUDGET_MS = 1.0


def harness(seed: int = 0) -> Harness:
    return Harness(crowded_script(200, seed))


def run(path: str, steps: int) -> dict:
    ct = compile_file(path)
    tree = ct.tree
    times: list[float] = []
    tick = tree.tick

    def timed(*a, **k):
        t0 = time.perf_counter()
        tick(*a, **k)
        times.append(time.perf_counter() - t0)

    tree.tick = timed
    result = harness().run(tree, max_steps=steps)
    ts = np.array(times[13:])
    return {"median_ms": float(np.median(ts)) * 1e3, "p90_ms": float(np.percentile(ts, 90)) * 1e3,
            "ticks": len(ts), "candidates": len(blackboard.storage()["/memory/pcm"]),
            "states": Counter(result.states)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tree", default="trees/consistnav.yaml")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    print(f"machine: nproc={os.cpu_count()} python={platform.python_version()}")
    medians = []
    for k in range(args.runs):
        r = run(args.tree, args.steps)
        medians.append(r["median_ms"])
        print(f"run {k + 1}: {r['ticks']} ticks, {r['candidates']} candidates: median "
              f"{r['median_ms']:.3f} ms, p90 {r['p90_ms']:.3f} ms; states {dict(r['states'])}")
    best = min(medians)
    verdict = "met" if best <= BUDGET_MS else "NOT met"
    print(f"one tick of {args.tree} with ~200 candidates: best median {best:.3f} ms "
          f"(budget {BUDGET_MS:g} ms: {verdict})")
    return 0 if best <= BUDGET_MS else 1


if __name__ == "__main__":
    raise SystemExit(main())
