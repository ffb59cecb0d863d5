"""A compiled tree is the tree a user would build by hand: same nodes, same ticks.

The cost claim ("nothing of the compiler in the tick path", compiled/hand-built tick time
<= 1.05) is a benchmark, ``python -m benchmarks.bench_tick_overhead``: timing has no place
in a test on a shared machine. What the test checks is what makes the claim true: the two
trees are node-for-node identical, and over whole episodes each tick visits the same nodes
in the same order and ends in the same statuses, so the only possible difference is the
objects' classes - which are the same too.
"""

from __future__ import annotations

import sys
from pathlib import Path

import py_trees

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import bench_tick_overhead as bench  # noqa: E402
from consistnav_bt.engine import blackboard  # noqa: E402


class _Trace(py_trees.visitors.VisitorBase):
    """Every (node class, name, status) a tick visits, tick by tick."""

    def __init__(self):
        super().__init__(full=False)
        self.ticks: list[list[tuple]] = []

    def initialise(self):
        self.ticks.append([])

    def run(self, behaviour):
        self.ticks[-1].append((type(behaviour).__name__, behaviour.name, behaviour.status.name))


def _trace(root, episodes: int = 3) -> list[list[tuple]]:
    tree = py_trees.trees.BehaviourTree(root)
    visitor = _Trace()
    tree.visitors.append(visitor)
    store = blackboard.storage()
    for _ in range(episodes):
        blackboard.reset()
        for step in range(bench.TICKS_PER_EPISODE):
            store["/obs/step"] = step
            tree.tick()
    return visitor.ticks


def test_hand_built_tree_is_the_compiled_tree():
    assert bench.same_shape(bench.compiled(), bench.hand_built())


def test_compiled_and_hand_built_trees_visit_the_same_nodes_every_tick():
    compiled, hand = _trace(bench.compiled()), _trace(bench.hand_built())
    assert len(compiled) == 3 * bench.TICKS_PER_EPISODE
    assert compiled == hand
    # the episodes really run the state machine: every branch is visited at some tick
    visited = {name for tick in compiled for _, name, _ in tick}
    assert {"SEARCH", "SUSPECT", "APPROACH", "VERIFY", "FINAL_APPROACH", "SUCCESS"} <= visited
