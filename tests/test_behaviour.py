"""Leaf and Param: declared params are checked, declared keys are the only keys a leaf touches."""

from __future__ import annotations

import py_trees
import pytest

from consistnav_bt.algo import states
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param, ParamError


class Counter(Leaf):
    """Counts ticks into /exec/counters; test leaf."""

    PARAMS = {
        "step": Param(int, 1, "increment", range=(1, 10)),
        "gain": Param(float, 0.5, "a float", range=(0.0, 1.0)),
        "mode": Param(str, "a", "a choice", choices=("a", "b")),
        "weights": Param(list, [1.0, 2.0], "a list of floats", item=float, range=(1, 4)),
    }
    READS = ("/obs/step",)
    WRITES = ("/exec/counters",)
    FORCES = (("Q_commit", states.FAILOVER),)

    def update(self):
        counters = self.read("/exec/counters")
        counters["ticks"] = counters.get("ticks", 0) + self.p.step
        self.write("/exec/counters", counters)
        return py_trees.common.Status.SUCCESS


class Sneaky(Leaf):
    READS = ("/obs/step",)

    def update(self):
        self.read("/exec/state")  # not declared
        return py_trees.common.Status.SUCCESS


class Forcer(Leaf):
    READS = blackboard.TRANSITION_KEYS_READ
    WRITES = blackboard.TRANSITION_KEYS_WRITE
    FORCES = (("*", states.FAILOVER),)

    def update(self):
        self.transition(states.FAILOVER, "test")
        return py_trees.common.Status.SUCCESS


@pytest.fixture(autouse=True)
def _fresh_blackboard():
    blackboard.reset()
    yield
    blackboard.reset()


def test_defaults_are_applied_and_converted():
    leaf = Counter()
    assert leaf.name == "Counter"
    assert leaf.p.step == 1 and leaf.p.gain == 0.5 and leaf.p.mode == "a"
    assert Counter(gain=1).p.gain == 1.0 and isinstance(Counter(gain=1).p.gain, float)


@pytest.mark.parametrize("params, code", [
    ({"step": 1.5}, "param-type"),
    ({"step": True}, "param-type"),
    ({"gain": "x"}, "param-type"),
    ({"step": 11}, "param-value"),
    ({"gain": -0.1}, "param-value"),
    ({"gain": float("nan")}, "param-value"),
    ({"mode": "c"}, "param-value"),
    ({"weights": []}, "param-value"),
    ({"weights": [1.0, "x"]}, "param-type"),
    ({"stepp": 1}, "unknown-param"),
])
def test_bad_params_are_rejected_with_their_code(params, code):
    with pytest.raises(ParamError) as info:
        Counter(**params)
    assert info.value.code == code


def test_declared_keys_work_and_undeclared_fail_with_the_leaf_name():
    tree = py_trees.composites.Sequence("s", memory=False, children=[Counter(name="c1"), Sneaky(name="sneak")])
    with pytest.raises(blackboard.BlackboardAccessError, match="leaf 'sneak' .Sneaky. cannot read '/exec/state'"):
        tree.tick_once()
    assert blackboard.storage()["/exec/counters"] == {"ticks": 1}


def test_reading_a_declared_key_not_yet_written_fails_clearly():
    blackboard.reset()
    del blackboard.storage()["/obs/step"]
    with pytest.raises(blackboard.BlackboardAccessError, match="cannot read '/obs/step'"):
        Counter(name="c").read("/obs/step")


def test_forced_edges_expand_state_sets():
    edges = Counter.forced_edges({})
    assert edges == [(states.Q_COMMIT, states.FAILOVER)]
    assert Forcer.forced_edges({})[0][0] == frozenset(states.STATES)


def test_transition_is_logged_once_and_sets_entered_step():
    blackboard.reset({"/obs/step": 7})
    leaf = Forcer(name="guard")
    leaf.update()
    leaf.update()
    store = blackboard.storage()
    assert store["/exec/state"] == states.FAILOVER
    assert store["/exec/entered_step"] == 7
    assert store["/exec/transitions"] == [
        {"step": 7, "from": states.SEARCH, "to": states.FAILOVER, "reason": "test", "node": "guard"}]


def test_keys_outside_the_namespaces_are_refused():
    with pytest.raises(ValueError, match="not under one of"):
        blackboard.define("/elsewhere/x", "int", "nope")
    assert blackboard.namespace_of("/memory/pcm") == "/memory"
    assert blackboard.namespace_of("/memory") is None


def test_nav_query_prefers_the_published_map_and_falls_back_to_the_stack():
    class Nav(Leaf):
        READS = ("/map/nav", "/episode/stack")

        def update(self):
            return py_trees.common.Status.SUCCESS

    class Stack:
        def nav(self):
            return "stack-nav"

    blackboard.reset({"/episode/stack": Stack()})
    leaf = Nav(name="n")
    assert leaf.nav_query() == "stack-nav"
    blackboard.storage()["/map/nav"] = "map-nav"
    assert leaf.nav_query() == "map-nav"
