"""Benchmark: one Persistent Candidate Memory update of 20 observations into N candidates.

Run::

    .venv/bin/python -m benchmarks.bench_memory [--sizes 1000 10000] [--repeats 200]

For each size N, a memory is filled with N candidates spread over a 200 m x 200 m area
(1 m apart at least, so none merge), then each repeat folds one step of 20 observations -
14 target detections (half near existing candidates, half founding new ones) and 6
non-target ones - including association, eqs. (position_update), (belief_update),
(consistency), the priority and the viable set's inputs. Reported: median and p90 per update.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np

from consistnav_bt.algo.memory import CandidateMemory


def filled(n: int, seed: int = 0) -> CandidateMemory:
    side = int(np.ceil(np.sqrt(n)))
    g = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2)[:n] * 2.0
    mem = CandidateMemory(capacity=n + 4096)
    rng = np.random.default_rng(seed)
    for k in range(0, n, 500):
        xy = g[k:k + 500]
        mem.update(xy, np.ones(len(xy), bool), rng.uniform(0.3, 0.9, len(xy)), np.full(len(xy), 0.3), 0)
    assert len(mem) == n
    return mem


def measure(n: int, repeats: int, seed: int = 0) -> dict:
    mem = filled(n, seed)
    rng = np.random.default_rng(seed + 1)
    times = []
    for t in range(1, repeats + 1):
        near = mem.mu[rng.integers(0, n, 7)] + rng.normal(0, 0.1, (7, 2))
        new = rng.uniform(-50, -10, (7, 2))
        neg = mem.mu[rng.integers(0, n, 6)] + rng.normal(0, 0.1, (6, 2))
        pos = np.vstack([near, new, neg])
        is_target = np.array([True] * 14 + [False] * 6)
        t0 = time.perf_counter()
        mem.update(pos, is_target, rng.uniform(0.2, 0.9, 20), rng.uniform(0.0, 0.6, 20), t)
        times.append(time.perf_counter() - t0)
    times.sort()
    return {"n": n, "median_ms": statistics.median(times) * 1e3,
            "p90_ms": times[int(0.9 * len(times))] * 1e3, "final_size": len(mem)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    print(f"machine: nproc={os.cpu_count()} python={platform.python_version()} numpy={np.__version__}")
    for n in args.sizes:
        r = measure(n, args.repeats)
        print(f"memory update, 20 observations into {r['n']:>6} candidates: "
              f"median {r['median_ms']:.3f} ms, p90 {r['p90_ms']:.3f} ms "
              f"(memory grew to {r['final_size']})")


if __name__ == "__main__":
    main()
