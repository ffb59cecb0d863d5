"""The controls Nav2 and BT.CPP trees need (consistnav_bt/engine/tree/controls.py), against their
documented semantics: scripted Placeholder leaves, one tree per feature, inline.

Each test ticks a tree and compares the leaves called (in order) and the root's status per
tick with what the BT.CPP / Nav2 documentation (and source, cited in the module) says.
"""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from consistnav_bt.engine.tree.controls import Placeholder, RateController
from consistnav_bt.tree import TreeError, compile_text, load_registry

REGISTRY = load_registry(builtin=False, classes=[Placeholder])


class Calls(py_trees.visitors.VisitorBase):
    """Every Placeholder a tick ran, with the status it returned, in the order they ran."""

    def __init__(self):
        super().__init__(full=False)
        self.log: list[tuple[str, str]] = []

    def run(self, behaviour):
        if isinstance(behaviour, Placeholder):
            self.log.append((behaviour.name, behaviour.status.name))


def run(root_yaml: str, ticks: int):
    """``[(root status, [(leaf, status), ...]) per tick]`` of a tree given as its root."""
    text = "version: 1\nname: t\nroot:\n" + "\n".join("  " + line for line in root_yaml.strip().splitlines())
    ct = compile_text(text, registry=REGISTRY, check_state_graph=False)
    calls = Calls()
    ct.tree.visitors.append(calls)
    out = []
    for _ in range(ticks):
        calls.log = []
        ct.tree.tick()
        out.append((ct.root.status.name, calls.log))
    return out


def leaf(name: str, *statuses: str, then: str = "SUCCESS") -> str:
    seq = ", ".join(statuses)
    return f"{{Placeholder: {{name: {name}, sequence: [{seq}], status: {then}}}}}"


def test_sequence_with_memory_resumes_at_the_child_that_failed():
    tree = f"sequence_with_memory: [{leaf('a', 'RUNNING')}, {leaf('b', 'RUNNING', 'FAILURE')}, {leaf('c')}]"
    assert run(tree, 6) == [
        ("RUNNING", [("a", "RUNNING")]),
        ("RUNNING", [("a", "SUCCESS"), ("b", "RUNNING")]),   # a finished after running: go on
        ("FAILURE", [("b", "FAILURE")]),
        ("RUNNING", [("b", "SUCCESS")]),                     # resumes at b: a is not ticked again;
        ("SUCCESS", [("c", "SUCCESS")]),                     # b succeeded at once: c next tick
        ("RUNNING", [("a", "SUCCESS")]),                     # starts over after its SUCCESS
    ]
    plain = f"sequence: {{memory: true, children: [{leaf('a')}, {leaf('b', 'FAILURE')}, {leaf('c')}]}}"
    assert run(plain, 2)[1][1][0] == ("a", "SUCCESS")        # a memory sequence starts over


def test_sequence_with_memory_yields_after_a_child_that_succeeded_at_once():
    tree = f"sequence_with_memory: [{leaf('a')}, {leaf('b')}, {leaf('c')}]"
    assert run(tree, 3) == [("RUNNING", [("a", "SUCCESS")]), ("RUNNING", [("b", "SUCCESS")]),
                            ("SUCCESS", [("c", "SUCCESS")])]


def test_pipeline_sequence_reticks_earlier_children_while_a_later_one_runs():
    tree = (f"pipeline_sequence: [{leaf('a', 'RUNNING', 'SUCCESS', 'RUNNING', 'RUNNING')}, "
            f"{leaf('b', 'RUNNING', 'RUNNING', 'SUCCESS')}, {leaf('c')}]")
    assert run(tree, 4) == [
        ("RUNNING", [("a", "RUNNING")]),
        ("RUNNING", [("a", "SUCCESS"), ("b", "RUNNING")]),
        ("RUNNING", [("a", "RUNNING"), ("b", "RUNNING")]),           # a RUNNING does not stop b
        ("SUCCESS", [("a", "RUNNING"), ("b", "SUCCESS"), ("c", "SUCCESS")]),
    ]


def test_pipeline_sequence_fails_on_any_failure_and_halts_the_others():
    tree = f"pipeline_sequence: [{leaf('a', 'SUCCESS', 'FAILURE')}, {leaf('b', 'RUNNING', 'RUNNING')}]"
    assert run(tree, 2) == [("RUNNING", [("a", "SUCCESS"), ("b", "RUNNING")]),
                            ("FAILURE", [("a", "FAILURE")])]


def test_recovery_runs_the_recovery_then_the_action_again_in_the_same_tick():
    tree = (f"recovery: {{number_of_retries: 2, children: [{leaf('act', 'FAILURE', 'FAILURE')}, "
            f"{leaf('fix')}]}}")
    assert run(tree, 1) == [("SUCCESS", [("act", "FAILURE"), ("fix", "SUCCESS"), ("act", "FAILURE"),
                                         ("fix", "SUCCESS"), ("act", "SUCCESS")])]


def test_recovery_fails_when_retries_are_used_up_or_the_recovery_fails():
    used_up = f"recovery: {{number_of_retries: 1, children: [{leaf('act', then='FAILURE')}, {leaf('fix')}]}}"
    assert run(used_up, 1) == [("FAILURE", [("act", "FAILURE"), ("fix", "SUCCESS"), ("act", "FAILURE")])]
    broken = (f"recovery: {{number_of_retries: 3, children: [{leaf('act', then='FAILURE')}, "
              f"{leaf('fix', then='FAILURE')}]}}")
    assert run(broken, 1) == [("FAILURE", [("act", "FAILURE"), ("fix", "FAILURE")])]


def test_recovery_waits_for_a_running_recovery_and_counts_afresh_next_time():
    tree = (f"recovery: {{number_of_retries: 1, children: [{leaf('act', 'FAILURE', 'SUCCESS', 'FAILURE')}, "
            f"{leaf('fix', 'RUNNING')}]}}")
    assert run(tree, 3) == [
        ("RUNNING", [("act", "FAILURE"), ("fix", "RUNNING")]),
        ("SUCCESS", [("fix", "SUCCESS"), ("act", "SUCCESS")]),
        ("SUCCESS", [("act", "FAILURE"), ("fix", "SUCCESS"), ("act", "SUCCESS")]),  # retries counted afresh
    ]


def test_recovery_takes_exactly_two_children():
    with pytest.raises(TreeError) as err:
        run(f"recovery: {{children: [{leaf('a')}]}}", 1)
    assert err.value.diagnostics[0].code == "bad-structure"
    assert "exactly 2 children" in err.value.diagnostics[0].message


def test_round_robin_resumes_after_the_child_that_succeeded():
    tree = f"round_robin: [{leaf('a', 'FAILURE')}, {leaf('b')}, {leaf('c', then='FAILURE')}]"
    assert run(tree, 3) == [
        ("SUCCESS", [("a", "FAILURE"), ("b", "SUCCESS")]),   # a failure moves on in the same tick
        ("FAILURE", [("c", "FAILURE")]),                      # the last child failed: no wrap-around
        ("SUCCESS", [("a", "SUCCESS")]),                      # a new round starts at the first child
    ]


def test_round_robin_with_wrap_around_goes_on_with_the_first_child():
    tree = (f"round_robin: {{wrap_around: true, children: [{leaf('a', 'FAILURE')}, {leaf('b')}, "
            f"{leaf('c', then='FAILURE')}]}}")
    assert run(tree, 2) == [("SUCCESS", [("a", "FAILURE"), ("b", "SUCCESS")]),
                            ("SUCCESS", [("c", "FAILURE"), ("a", "SUCCESS")])]
    every_one_fails = f"round_robin: {{wrap_around: true, children: [{leaf('a', then='FAILURE')}, {leaf('b', then='FAILURE')}]}}"
    assert run(every_one_fails, 1) == [("FAILURE", [("a", "FAILURE"), ("b", "FAILURE")])]


def test_round_robin_keeps_ticking_a_running_child():
    tree = f"round_robin: [{leaf('a', 'RUNNING', 'RUNNING')}, {leaf('b')}]"
    assert [calls for _, calls in run(tree, 3)] == [[("a", "RUNNING")], [("a", "RUNNING")], [("a", "SUCCESS")]]


class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_rate_controller_ticks_its_child_at_most_hz_times_a_second(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(RateController, "clock", staticmethod(clock))
    text = f"version: 1\nname: t\nroot:\n  rate_controller: {{hz: 2.0, child: {leaf('plan')}}}\n"
    ct = compile_text(text, registry=REGISTRY)
    calls = Calls()
    ct.tree.visitors.append(calls)
    seen = []
    for t in (0.0, 0.1, 0.4, 0.55, 0.7, 1.2):
        clock.now = t
        calls.log = []
        ct.tree.tick()
        seen.append((t, ct.root.status.name, len(calls.log)))
    assert seen == [(0.0, "SUCCESS", 1),      # the first tick ticks the child
                    (0.1, "RUNNING", 0), (0.4, "RUNNING", 0),
                    (0.55, "SUCCESS", 1),     # 1/hz after the last success
                    (0.7, "RUNNING", 0), (1.2, "SUCCESS", 1)]


def test_rate_controller_ticks_a_running_child_every_tick(monkeypatch):
    clock = FakeClock()
    monkeypatch.setattr(RateController, "clock", staticmethod(clock))
    text = f"version: 1\nname: t\nroot:\n  rate_controller: {{hz: 1.0, child: {leaf('plan', 'RUNNING', 'RUNNING')}}}\n"
    ct = compile_text(text, registry=REGISTRY)
    statuses = []
    for t in (0.0, 0.01, 0.02, 0.03):
        clock.now = t
        ct.tree.tick()
        statuses.append((ct.root.status.name, ct.root.decorated.status.name))
    assert statuses == [("RUNNING", "RUNNING"), ("RUNNING", "RUNNING"), ("SUCCESS", "SUCCESS"),
                        ("RUNNING", "SUCCESS")]   # then throttled: the child is not ticked


def test_placeholder_returns_its_sequence_then_its_status():
    assert [s for s, _ in run(leaf("x", "RUNNING", "FAILURE", then="SUCCESS"), 4)] == \
        ["RUNNING", "FAILURE", "SUCCESS", "SUCCESS"]


def test_placeholder_refuses_a_status_it_cannot_return():
    with pytest.raises(TreeError) as err:
        run("Placeholder: {sequence: [RUNNING, DONE]}", 1)
    d = err.value.diagnostics[0]
    assert d.code == "param-value" and "DONE" in d.message


def test_placeholder_decorator_passes_the_status_through():
    tree = ("placeholder_decorator: {type: GoalUpdater, ports: {input_goal: '{goal}'}, "
            f"child: {leaf('a', 'RUNNING', then='FAILURE')}}}")
    assert [s for s, _ in run(tree, 2)] == ["RUNNING", "FAILURE"]


def test_the_new_keywords_are_in_the_json_schema():
    from consistnav_bt.engine.tree.schema import build_schema
    forms = build_schema(REGISTRY)["$defs"]["node"]["anyOf"]
    keys = {k for f in forms for k in f.get("properties", {})}
    assert {"sequence_with_memory", "pipeline_sequence", "recovery", "round_robin", "rate_controller",
            "placeholder_decorator", "Placeholder"} <= keys
