"""Mapped controls and decorators behave alike in py_trees and in BT.CPP (behaviortreepy).

Each case is a tree of scripted leaves (``Placeholder`` with a ``sequence`` of statuses),
ticked in py_trees as compiled and in BT.CPP as ``consistnav-bt export`` writes it, with
stubs that return the same statuses (tests/btcpp_oracle.py). Both runtimes must call the
leaves in the same order and end each tick in the same status.

Where the tick granularity differs, the test says how and compares what still holds:

- ``retry`` / ``repeat``: BT.CPP's ``RetryUntilSuccessful`` and ``Repeat`` loop inside one
  tick, but BT.CPP 4.8.2 "returns the execution flow" (RUNNING) after an attempt that
  started and finished in the same tick, as py_trees' ``Retry`` and ``Repeat`` do after
  every attempt: measured here, their ticks are the same for such children. After an
  attempt that had been RUNNING, BT.CPP starts the next one in the same tick while py_trees
  returns RUNNING first: the leaves run in the same order and the outcome is the same, over
  more ticks in py_trees.
- ``timeout`` (and Nav2's ``RateController``) read a clock: compared only with a deadline
  long enough never to fire, where both pass the child's status through; the rest is
  tests/test_interop_controls.py with a fake clock.
"""

from __future__ import annotations

import btcpp_oracle as oracle
import py_trees
import pytest

from consistnav_bt.engine.tree.controls import Placeholder
from consistnav_bt.interop.btcpp_export import export_tree, tree_nodes
from consistnav_bt.tree import compile_text, load_registry

REGISTRY = load_registry(builtin=False, classes=[Placeholder])


class Calls(py_trees.visitors.VisitorBase):
    def __init__(self):
        super().__init__(full=False)
        self.log = []
        self.tick = 0

    def run(self, behaviour):
        if isinstance(behaviour, Placeholder):
            self.log.append((self.tick, behaviour.name, behaviour.status.name))


def leaf(name, *statuses, then="SUCCESS", kind="Action"):
    seq = ", ".join(statuses)
    return f"{{Placeholder: {{name: {name}, type: {kind[0]}Leaf, kind: {kind}, sequence: [{seq}], status: {then}}}}}"


def both(root: str, ticks: int):
    """``(py_trees calls, statuses), (BT.CPP calls, statuses)`` for a tree given as its root."""
    oracle.require()
    text = "version: 1\nname: t\nroot:\n  " + root.strip()
    ct = compile_text(text, registry=REGISTRY, check_state_graph=False)
    scripts = {n.name: list(n.p.sequence) + [n.p.status] * (4 * ticks)
               for n in tree_nodes(ct.root) if isinstance(n, Placeholder)}
    xml = export_tree(ct, REGISTRY).xml()
    calls = Calls()
    ct.tree.visitors.append(calls)
    ours = []
    for i in range(ticks):
        calls.tick = i
        ct.tree.tick()
        ours.append(ct.root.status.name)
    theirs = oracle.run(xml, ticks, scripts)
    return (calls.log, ours), theirs


CASES = {
    "sequence_memory": f"sequence: {{memory: true, children: [{leaf('a')}, {leaf('b', 'RUNNING', 'RUNNING', 'FAILURE')}, {leaf('c')}]}}",
    "sequence_reactive": f"sequence: {{memory: false, children: [{leaf('a', kind='Condition')}, {leaf('b', 'RUNNING', 'RUNNING')}]}}",
    "selector_memory": f"selector: {{memory: true, children: [{leaf('a', then='FAILURE')}, {leaf('b', 'RUNNING', 'RUNNING', 'FAILURE')}, {leaf('c')}]}}",
    "selector_reactive": f"selector: {{memory: false, children: [{leaf('a', 'FAILURE', 'FAILURE', kind='Condition')}, {leaf('b', 'RUNNING', 'RUNNING')}]}}",
    "inverter": f"sequence: {{memory: true, children: [{{inverter: {leaf('a', 'RUNNING', 'SUCCESS', 'FAILURE')}}}, {leaf('b')}]}}",
    "force_success": f"selector: {{memory: true, children: [{{failure_is_success: {leaf('a', 'RUNNING', 'FAILURE')}}}, {leaf('b')}]}}",
    "force_failure": f"selector: {{memory: true, children: [{{success_is_failure: {leaf('a', 'RUNNING', 'SUCCESS')}}}, {leaf('b')}]}}",
    "keep_running_until_failure": f"success_is_running: {leaf('a', 'SUCCESS', 'RUNNING', 'SUCCESS', 'FAILURE')}",
    "run_once": f"sequence: {{memory: false, children: [{{one_shot: {leaf('a', 'RUNNING', 'SUCCESS', 'FAILURE')}}}, {leaf('b')}]}}",
    "sequence_with_memory": f"sequence_with_memory: [{leaf('a')}, {leaf('b', 'FAILURE', 'RUNNING')}, {leaf('c')}]",
    "parallel_success_on_all": f"parallel: {{policy: success_on_all, children: [{leaf('a', 'RUNNING')}, {leaf('b', 'RUNNING', 'RUNNING')}, {leaf('c', 'RUNNING', 'RUNNING', 'RUNNING')}]}}",
    "parallel_all_fails_midway": f"sequence: {{memory: false, children: [{{parallel: {{policy: success_on_all, children: [{leaf('a', 'RUNNING', 'RUNNING')}, {leaf('b', 'RUNNING', 'FAILURE')}, {leaf('c', 'RUNNING', 'RUNNING', 'RUNNING')}]}}}}, {leaf('d')}]}}",
    "parallel_success_on_one": f"parallel: {{policy: success_on_one, children: [{leaf('a', 'RUNNING', 'SUCCESS')}, {leaf('b', 'RUNNING', 'RUNNING')}]}}",
    "parallel_one_fails_and_one_succeeds": f"parallel: {{policy: success_on_one, children: [{leaf('a', 'RUNNING', 'SUCCESS')}, {leaf('b', 'RUNNING', 'FAILURE')}]}}",
    "retry_fresh_attempts": f"retry: {{num_failures: 3, child: {leaf('a', 'FAILURE', 'FAILURE')}}}",
    "retry_gives_up": f"retry: {{num_failures: 2, child: {leaf('a', then='FAILURE')}}}",
    "repeat_fresh_attempts": f"repeat: {{num_success: 3, child: {leaf('a')}}}",
    "repeat_stops_at_a_failure": f"repeat: {{num_success: 5, child: {leaf('a', 'SUCCESS', 'FAILURE')}}}",
    "sequence_with_memory_running": f"sequence_with_memory: [{leaf('a', 'RUNNING')}, {leaf('b', 'RUNNING', 'FAILURE')}, {leaf('c')}]",
    "timeout_never_fires": f"timeout: {{duration: 3600.0, child: {leaf('a', 'RUNNING', 'RUNNING', 'FAILURE')}}}",
    "nested": f"selector: {{memory: false, children: [{{sequence: {{memory: true, children: [{leaf('c', 'SUCCESS', 'FAILURE', kind='Condition')}, {{inverter: {leaf('a', 'RUNNING')}}}]}}}}, {leaf('b', 'RUNNING', 'SUCCESS')}]}}",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_leaves_same_order_same_status_tick_by_tick(case):
    ours, theirs = both(CASES[case], 6)
    assert ours[0] == theirs[0], "leaf calls differ"
    assert ours[1] == theirs[1], "root statuses differ"


def test_the_parallel_cases_do_what_py_trees_parallels_do():
    # not a tautology of the test above: the parallels end when py_trees says they end
    (_, all_ok), _ = both(CASES["parallel_success_on_all"], 4)
    assert all_ok == ["RUNNING", "RUNNING", "RUNNING", "SUCCESS"]   # when the slowest is done
    (calls, fails), _ = both(CASES["parallel_all_fails_midway"], 2)
    assert fails == ["RUNNING", "FAILURE"]
    assert [c for c in calls if c[0] == 1] == [(1, "a", "RUNNING"), (1, "b", "FAILURE"), (1, "c", "RUNNING")]
    (calls, one) , _ = both(CASES["parallel_one_fails_and_one_succeeds"], 2)
    assert one == ["RUNNING", "FAILURE"]                          # a failure wins over a success


def _flat(calls):
    return [(name, status) for _, name, status in calls]


def test_retry_after_a_running_attempt_bt_cpp_goes_on_in_the_same_tick():
    ours, theirs = both(f"retry: {{num_failures: 3, child: {leaf('a', 'RUNNING', 'FAILURE', 'RUNNING', 'FAILURE')}}}", 6)
    assert _flat(ours[0])[:5] == _flat(theirs[0])[:5] == [("a", "RUNNING"), ("a", "FAILURE"), ("a", "RUNNING"),
                                                          ("a", "FAILURE"), ("a", "SUCCESS")]
    assert ours[1][:5] == ["RUNNING", "RUNNING", "RUNNING", "RUNNING", "SUCCESS"]
    assert theirs[1][:3] == ["RUNNING", "RUNNING", "SUCCESS"]   # the retry follows the failure at once
    assert [t for t, _, _ in theirs[0][:5]] == [0, 1, 1, 2, 2]


def test_repeat_after_a_running_attempt_bt_cpp_goes_on_in_the_same_tick():
    ours, theirs = both(f"repeat: {{num_success: 2, child: {leaf('a', 'RUNNING', 'SUCCESS', 'RUNNING')}}}", 4)
    assert _flat(ours[0])[:4] == _flat(theirs[0])[:4] == [("a", "RUNNING"), ("a", "SUCCESS"), ("a", "RUNNING"),
                                                          ("a", "SUCCESS")]
    assert ours[1][:4] == ["RUNNING", "RUNNING", "RUNNING", "SUCCESS"]
    assert theirs[1][:3] == ["RUNNING", "RUNNING", "SUCCESS"]
