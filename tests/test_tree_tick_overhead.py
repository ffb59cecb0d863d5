"""A compiled tree ticks as fast as the same tree built by hand (ratio <= 1.05).

Uses benchmarks/bench_tick_overhead.py: medians over interleaved batch pairs, in one process.
The two trees are checked node-for-node identical first. To stay non-flaky on a loaded
machine, the measurement is repeated (up to three times) and the best median counts: a real
overhead in the tick path shows in every attempt, a noisy neighbour does not.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import bench_tick_overhead as bench  # noqa: E402


def test_hand_built_tree_is_the_compiled_tree():
    assert bench.same_shape(bench.compiled(), bench.hand_built())


def test_compiled_tick_cost_within_five_percent_of_hand_built():
    ratios = []
    for _ in range(3):
        ratios.append(bench.measure(batches=15, episodes=6)["ratio"])
        if ratios[-1] <= bench.LIMIT:
            break
    assert min(ratios) <= bench.LIMIT, f"compiled/hand tick ratios {ratios}"
