"""Benchmark: tick cost of a compiled tree against the same tree built by hand in py_trees.

Run::

    .venv/bin/python -m benchmarks.bench_tick_overhead [--batches 31] [--episodes 20]

The tree is ``trees/examples/state_machine.yaml`` (seven state branches, a subtree included
six times with params, a nested selector: 46 nodes, standard leaves only, so it needs no
simulator). :func:`hand_built` writes the same tree with py_trees' constructors and the same
leaf classes, as a user would without the compiler; :func:`same_shape` checks the two are
node-for-node identical before anything is timed.

One batch = ``--episodes`` episodes of 30 ticks, each starting from
:func:`consistnav_bt.engine.blackboard.reset` (so every branch and transition runs). Batches of the
compiled and the hand-built tree alternate, in one process, and the figure is the median of
the per-pair ratios ``compiled / hand``: interleaving cancels drift in the machine's load.
The claim is "nothing of the compiler in the tick path", so the ratio must stay <= 1.05.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import py_trees
from py_trees.common import ParallelPolicy, Status  # noqa: F401 (documented imports)

from consistnav_bt import paths
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.tree.builtins import StateGate, Transition
from consistnav_bt.tree import compile_file, load_registry

TICKS_PER_EPISODE = 30
LIMIT = 1.05


def tree_path():
    return paths.builtin("trees") / "examples" / "state_machine.yaml"


def compiled():
    return compile_file(tree_path(), registry=load_registry(builtin=False)).root


def _wait_then(ticks: int, nxt: str):
    seq = py_trees.composites.Sequence(name="wait_then", memory=False)
    seq.add_children([
        py_trees.behaviours.TickCounter(name="TickCounter", duration=ticks, completion_status=Status.SUCCESS),
        Transition(name=f"to {nxt}", to=nxt, reason="waited")])
    return seq


def _branch(state: str, children):
    seq = py_trees.composites.Sequence(name=state, memory=False)
    seq.add_children([StateGate(name=f"in {state}?", state=state), *children])
    return seq


def hand_built(dwell: int = 2):
    """trees/examples/state_machine.yaml, written by hand."""
    confirmed = py_trees.composites.Sequence(name="confirmed", memory=False, children=[
        py_trees.behaviours.SuccessEveryN(name="SuccessEveryN", n=2),
        Transition(name="to FINAL_APPROACH", to="FINAL_APPROACH", reason="confirmed")])
    confirm_or_fail = py_trees.composites.Selector(name="confirm_or_fail", memory=False, children=[
        confirmed, Transition(name="to FAILOVER", to="FAILOVER", reason="not_confirmed")])
    dock_or_fail = py_trees.composites.Selector(name="dock_or_fail", memory=False, children=[
        _wait_then(dwell, "SUCCESS"), Transition(name="to FAILOVER", to="FAILOVER", reason="docking_failed")])
    return py_trees.composites.Selector(name="executive", memory=False, children=[
        _branch("SEARCH", [_wait_then(dwell, "SUSPECT")]),
        _branch("SUSPECT", [_wait_then(dwell, "APPROACH")]),
        _branch("APPROACH", [_wait_then(dwell, "VERIFY")]),
        _branch("VERIFY", [confirm_or_fail]),
        _branch("FINAL_APPROACH", [dock_or_fail]),
        _branch("FAILOVER", [Transition(name="to SEARCH", to="SEARCH", reason="failover")]),
        _branch("SUCCESS", [py_trees.behaviours.Success(name="Success")]),
    ])


def shape(node):
    return (type(node), node.name, getattr(node, "memory", None),
            tuple(shape(c) for c in node.children))


def same_shape(a, b) -> bool:
    return shape(a) == shape(b)


def run_batch(tree: py_trees.trees.BehaviourTree, episodes: int) -> float:
    store = blackboard.storage()
    t0 = time.perf_counter()
    for _ in range(episodes):
        blackboard.reset()
        for step in range(TICKS_PER_EPISODE):
            store["/obs/step"] = step
            tree.tick()
    return time.perf_counter() - t0


def measure(batches: int = 31, episodes: int = 20) -> dict:
    a, b = compiled(), hand_built()
    if not same_shape(a, b):
        raise AssertionError("the hand-built tree differs from the compiled one")
    ta, tb = py_trees.trees.BehaviourTree(a), py_trees.trees.BehaviourTree(b)
    run_batch(ta, 2), run_batch(tb, 2)  # warm up
    ratios, ca, cb = [], [], []
    for i in range(batches):
        if i % 2:  # alternate who goes first
            x, y = run_batch(ta, episodes), run_batch(tb, episodes)
        else:
            y, x = run_batch(tb, episodes), run_batch(ta, episodes)
        ca.append(x)
        cb.append(y)
        ratios.append(x / y)
    ticks = episodes * TICKS_PER_EPISODE
    return {"ratio": statistics.median(ratios), "compiled_us": statistics.median(ca) / ticks * 1e6,
            "hand_us": statistics.median(cb) / ticks * 1e6, "batches": batches, "ticks": ticks}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=31)
    ap.add_argument("--episodes", type=int, default=20)
    args = ap.parse_args(argv)
    r = measure(args.batches, args.episodes)
    print(f"machine: nproc={os.cpu_count()} python={platform.python_version()}")
    print(f"tree: {tree_path()} ({r['batches']} interleaved batch pairs of {r['ticks']} ticks)")
    print(f"compiled: {r['compiled_us']:.1f} us/tick   hand-built: {r['hand_us']:.1f} us/tick")
    print(f"ratio compiled/hand (median of pairs): {r['ratio']:.3f}  (limit {LIMIT})")
    return 0 if r["ratio"] <= LIMIT else 1


if __name__ == "__main__":
    raise SystemExit(main())
