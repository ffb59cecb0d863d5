"""State-graph analysis: edges from transitions and forced edges, and the state-graph errors."""

from __future__ import annotations

import textwrap

import pytest
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.engine.tree.display import graph_dot, graph_text
from consistnav_bt.engine.tree.graph import FORCED, TRANSITION
from consistnav_bt.tree import TreeError, compile_text, load_registry


class CommitGuard(Leaf):
    """Can send any committed state to FAILOVER."""

    FORCES = (("Q_commit", "FAILOVER"),)

    def update(self):
        return Status.SUCCESS


class ResetAnywhere(Leaf):
    """Can send the current state back to SEARCH (from "*")."""

    FORCES = (("*", "SEARCH"),)

    def update(self):
        return Status.SUCCESS


class Configurable(Leaf):
    """Forces an edge chosen by a param (forced_edges depends on params)."""

    PARAMS = {"to": Param(str, "FAILOVER", "target", choices=states.STATES)}

    @classmethod
    def forced_edges(cls, params):
        return [(states.Q_COMMIT, params["to"])]

    def update(self):
        return Status.SUCCESS


REG = load_registry(builtin=False, classes=[CommitGuard, ResetAnywhere, Configurable])

CHAIN = """\
version: 1
name: chain
root:
  selector:
    - state: {is: SEARCH, children: [{transition: SUSPECT}]}
    - state: {is: SUSPECT, children: [{transition: APPROACH}]}
    - state: {is: APPROACH, children: [{transition: VERIFY}]}
    - state: {is: VERIFY, children: [{transition: FINAL_APPROACH}]}
    - state: {is: FINAL_APPROACH, children: [{transition: SUCCESS}]}
    - state: {is: FAILOVER, children: [{transition: SEARCH}]}
    - state: {is: SUCCESS, children: [Success]}
"""


def compile_(text, **kw):
    return compile_text(textwrap.dedent(text), registry=REG, **kw)


def graph_errors(text):
    with pytest.raises(TreeError) as info:
        compile_(text)
    return [d for d in info.value.diagnostics if d.code == "state-graph"]


def test_transitions_inside_branches_are_edges_from_the_branch_state():
    ct = compile_(CHAIN + "    - CommitGuard\n")
    assert {("SEARCH", "SUSPECT"), ("SUSPECT", "APPROACH"), ("FAILOVER", "SEARCH")} <= ct.graph.edges
    assert ct.graph.kinds(("SEARCH", "SUSPECT")) == {TRANSITION}
    assert ct.graph.states_with_branches == set(states.STATES) and ct.graph.has_states


def test_forced_edges_of_a_leaf_are_added():
    ct = compile_(CHAIN + "    - CommitGuard\n")
    for s in states.Q_COMMIT:
        assert (s, "FAILOVER") in ct.graph.edges and ct.graph.kinds((s, "FAILOVER")) == {FORCED}


def test_forced_from_any_state_is_narrowed_to_the_enclosing_branch():
    text = CHAIN.replace("children: [{transition: APPROACH}]",
                         "children: [ResetAnywhere, {transition: APPROACH}]")
    ct = compile_(text + "    - CommitGuard\n")
    assert {e for e in ct.graph.edges if e[1] == "SEARCH"} == {("SUSPECT", "SEARCH"), ("FAILOVER", "SEARCH")}


def test_forced_edges_may_depend_on_params():
    ct = compile_(CHAIN + "    - Configurable: {to: SEARCH}\n", check_state_graph=False)
    assert ("VERIFY", "SEARCH") in ct.graph.edges and ("VERIFY", "FAILOVER") not in ct.graph.edges


def test_a_transition_outside_any_branch_is_an_edge_from_every_state():
    ct = compile_(CHAIN.replace("root:\n  selector:", "root:\n  selector:\n    - sequence: "
                                "[Failure, {transition: FAILOVER}]", 1))
    assert {(s, "FAILOVER") for s in states.STATES if s != "FAILOVER"} <= ct.graph.edges


def test_nested_branches_use_the_innermost_state():
    text = CHAIN.replace("children: [{transition: VERIFY}]",
                         "children: [{state: {is: VERIFY, children: [{transition: FAILOVER}]}}, "
                         "{transition: VERIFY}]")
    ct = compile_(text, check_state_graph=False)
    assert ("VERIFY", "FAILOVER") in ct.graph.edges and ("APPROACH", "FAILOVER") not in ct.graph.edges


def test_success_unreachable():
    text = CHAIN.replace("{transition: SUCCESS}", "{transition: FAILOVER}")
    found = graph_errors(text)
    assert any("SUCCESS is unreachable from SEARCH" in d.message for d in found)
    d = next(d for d in found if "SUCCESS is unreachable" in d.message)
    assert (d.line, d.col) == (5, 7)  # the first state: branch


def test_a_branch_nothing_reaches():
    text = CHAIN.replace("{is: SUSPECT, children: [{transition: APPROACH}]}",
                         "{is: SUSPECT, children: [{transition: APPROACH}, {transition: FAILOVER}]}")
    text = text.replace("{is: SEARCH, children: [{transition: SUSPECT}]}",
                        "{is: SEARCH, children: [{transition: APPROACH}]}")
    found = graph_errors(text)
    assert [(d.line, d.col) for d in found if "SUSPECT branch can never run" in d.message] == [(6, 7)]


def test_a_committed_state_with_no_way_out():
    found = graph_errors(CHAIN)  # no failover route at all from the committed states
    stuck = sorted(d.message.split()[2] for d in found if "no route to FAILOVER or SEARCH" in d.message)
    assert stuck == sorted(states.Q_COMMIT)
    line_of = {d.message.split()[2]: d.line for d in found}
    assert line_of["VERIFY"] == 8


def test_a_tree_without_state_branches_has_no_graph_and_no_graph_errors():
    ct = compile_("version: 1\nname: t\nroot: {sequence: [Success, {transition: SUSPECT}]}\n")
    assert not ct.graph.has_states
    assert "no state graph" in graph_text(ct.graph, "t")


def test_graph_errors_only_after_the_rest_is_clean():
    with pytest.raises(TreeError) as info:
        compile_(CHAIN + "    - Nope\n")
    assert [d.code for d in info.value.diagnostics] == ["unknown-node"]


def test_graph_text_and_dot_distinguish_transitions_and_forced_edges():
    ct = compile_(CHAIN + "    - CommitGuard\n")
    text = graph_text(ct.graph, ct.name)
    assert "SEARCH -> SUSPECT   [transition to SUSPECT]" in text
    assert "VERIFY -> FAILOVER   [forced by CommitGuard]" in text
    dot = graph_dot(ct.graph, ct.name)
    assert '"SEARCH" -> "SUSPECT" [label="to SUSPECT", style=solid' in dot
    assert '"VERIFY" -> "FAILOVER" [label="CommitGuard", style=dashed' in dot
    import pydot
    assert pydot.graph_from_dot_data(dot)  # valid dot
