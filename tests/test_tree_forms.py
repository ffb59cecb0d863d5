"""One test per node form of TREE_FORMAT.md, the tree inline in the test (BT.CPP style).

The engine is tested with py_trees' standard leaves and the small leaves below, never with the
project's own leaves (a registry built with ``builtin=False``).
"""

from __future__ import annotations

import textwrap

import py_trees
import pytest
from py_trees.common import Status

from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.engine.tree import builtins
from consistnav_bt.engine.tree.format import DECORATORS
from consistnav_bt.tree import compile_text, load_registry


class Probe(Leaf):
    """A test leaf with one param of each kind; SUCCESS."""

    PARAMS = {
        "gain": Param(float, 0.5, "a gain", range=(0.0, 1.0)),
        "count": Param(int, 3, "a count", range=(1, 10)),
        "mode": Param(str, "fast", "a mode", choices=("fast", "slow")),
        "flag": Param(bool, False, "a flag"),
        "weights": Param(list, [1.0, 2.0], "weights", item=float),
    }
    READS = ("/exec/state",)

    def update(self):
        return Status.SUCCESS


REG = load_registry(builtin=False, classes=[Probe])


def tree(text: str, **kw):
    """Compile an inline tree (single forms: no state-graph analysis, see test_tree_graph.py)."""
    kw.setdefault("check_state_graph", False)
    return compile_text(textwrap.dedent(text), registry=kw.pop("registry", REG), **kw)


def head(body: str) -> str:
    return "version: 1\nname: t\n" + textwrap.dedent(body)


def tick(ct, n: int = 1, step0: int = 0):
    for i in range(n):
        blackboard.storage()["/obs/step"] = step0 + i
        ct.tree.tick()
    return ct.root.status


@pytest.fixture(autouse=True)
def _fresh_blackboard():
    blackboard.reset()
    yield
    blackboard.reset()


# -- leaves -----------------------------------------------------------------------------------
def test_bare_string_leaf_has_defaults_and_its_type_as_name():
    ct = tree(head("root: Probe\n"))
    assert isinstance(ct.root, Probe)
    assert ct.root.name == "Probe"
    assert ct.root.p.gain == 0.5 and ct.root.p.mode == "fast" and ct.root.p.weights == [1.0, 2.0]
    assert ct.root.node_type == "Probe"


def test_mapping_leaf_takes_params_and_name():
    ct = tree(head("root:\n  Probe: {name: p1, gain: 0.25, count: 7, mode: slow, flag: true}\n"))
    assert ct.root.name == "p1"
    assert (ct.root.p.gain, ct.root.p.count, ct.root.p.mode, ct.root.p.flag) == (0.25, 7, "slow", True)


def test_mapping_leaf_null_value_means_defaults():
    ct = tree(head("root:\n  Probe:\n"))
    assert ct.root.p.count == 3


def test_int_where_float_declared_becomes_float():
    ct = tree(head("root: {Probe: {gain: 1}}\n"))
    assert ct.root.p.gain == 1.0 and isinstance(ct.root.p.gain, float)


def test_list_param():
    ct = tree(head("root: {Probe: {weights: [3, 4.5]}}\n"))
    assert ct.root.p.weights == [3.0, 4.5]


def test_leaf_metadata_records_where_it_is_written():
    ct = tree(head("root:\n  sequence:\n    - Success\n    - Probe: {gain: 0.1}\n"))
    child = ct.root.children[1]
    assert child.source == ("<inline>.yaml", 6, 7)
    assert child.params["gain"] == 0.1
    assert ct.root.source == ("<inline>.yaml", 4, 3) and ct.root.node_type == "sequence"


# -- composites -------------------------------------------------------------------------------
@pytest.mark.parametrize("kw, cls", [("sequence", py_trees.composites.Sequence),
                                     ("selector", py_trees.composites.Selector),
                                     ("parallel", py_trees.composites.Parallel)])
def test_composite_full_form(kw, cls):
    ct = tree(head(f"root:\n  {kw}:\n    name: c\n    children: [Success, Failure]\n"))
    assert type(ct.root) is cls and ct.root.name == "c"
    assert [type(c).__name__ for c in ct.root.children] == ["Success", "Failure"]


@pytest.mark.parametrize("kw", ["sequence", "selector", "parallel"])
def test_composite_list_shorthand(kw):
    ct = tree(head(f"root:\n  {kw}: [Success, Running]\n"))
    assert ct.root.name == kw.capitalize()
    assert [c.name for c in ct.root.children] == ["Success", "Running"]


@pytest.mark.parametrize("kw", ["sequence", "selector"])
def test_memory_defaults_to_false_and_can_be_set(kw):
    assert tree(head(f"root: {{{kw}: [Success]}}\n")).root.memory is False
    assert tree(head(f"root: {{{kw}: {{memory: true, children: [Success]}}}}\n")).root.memory is True


def test_parallel_policies():
    all_ = tree(head("root: {parallel: {policy: success_on_all, children: [Success, Running]}}\n"))
    one = tree(head("root: {parallel: {policy: success_on_one, children: [Success, Running]}}\n"))
    default = tree(head("root: {parallel: [Success, Running]}\n"))
    assert isinstance(all_.root.policy, py_trees.common.ParallelPolicy.SuccessOnAll)
    assert isinstance(one.root.policy, py_trees.common.ParallelPolicy.SuccessOnOne)
    assert isinstance(default.root.policy, py_trees.common.ParallelPolicy.SuccessOnAll)
    assert tick(all_) == Status.RUNNING and tick(one) == Status.SUCCESS


def test_reactive_sequence_reticks_from_the_first_child():
    ct = tree(head("root:\n  sequence: [Success, {TickCounter: {duration: 2}}]\n"))
    first = ct.root.children[0]
    tick(ct, 2)
    assert first.status == Status.SUCCESS  # re-ticked on the second tick (memory false)
    assert tick(ct) == Status.SUCCESS


# -- decorators -------------------------------------------------------------------------------
_SETTINGS = {"retry": "num_failures: 2", "repeat": "num_success: 2", "timeout": "duration: 1.5"}


@pytest.mark.parametrize("kw", sorted(DECORATORS))
def test_every_decorator_in_its_full_form(kw):
    extra = _SETTINGS.get(kw, "")
    body = f"{{{extra + ', ' if extra else ''}child: Success}}"
    ct = tree(head(f"root:\n  {kw}: {body}\n"))
    assert type(ct.root) is DECORATORS[kw].cls
    assert [type(c).__name__ for c in ct.root.children] == ["Success"]


@pytest.mark.parametrize("kw", sorted(k for k, d in DECORATORS.items() if not d.required))
def test_decorator_shorthand_takes_the_child_directly(kw):
    ct = tree(head(f"root:\n  {kw}:\n    sequence: [Success, Success]\n"))
    assert type(ct.root) is DECORATORS[kw].cls
    assert type(ct.root.decorated) is py_trees.composites.Sequence


def test_inverter_inverts():
    assert tick(tree(head("root: {inverter: Success}\n"))) == Status.FAILURE


def test_retry_passes_its_count():
    ct = tree(head("root: {retry: {name: r, num_failures: 3, child: Failure}}\n"))
    assert ct.root.num_failures == 3 and ct.root.name == "r"


def test_repeat_passes_its_count():
    assert tree(head("root: {repeat: {num_success: 4, child: Success}}\n")).root.num_success == 4


def test_timeout_duration_and_one_shot_policy():
    assert tree(head("root: {timeout: {duration: 2, child: Running}}\n")).root.duration == 2.0
    ct = tree(head("root: {one_shot: {policy: on_successful_completion, child: Success}}\n"))
    assert ct.root.policy == py_trees.common.OneShotPolicy.ON_SUCCESSFUL_COMPLETION


@pytest.mark.parametrize("kw, child, expected", [
    ("failure_is_success", "Failure", Status.SUCCESS), ("success_is_failure", "Success", Status.FAILURE),
    ("failure_is_running", "Failure", Status.RUNNING), ("running_is_failure", "Running", Status.FAILURE),
    ("running_is_success", "Running", Status.SUCCESS), ("success_is_running", "Success", Status.RUNNING),
])
def test_status_decorators_map_status(kw, child, expected):
    assert tick(tree(head(f"root: {{{kw}: {child}}}\n"))) == expected


# -- standard leaves --------------------------------------------------------------------------
def test_blackboard_leaves_with_their_constructor_args():
    ct = tree(head("""\
        root:
          sequence:
            - SetBlackboardVariable: {variable_name: /episode/id, variable_value: ep1}
            - CheckBlackboardVariableExists: {variable_name: /episode/id}
            - CheckBlackboardVariableValue: {variable_name: /episode/id, operator: "==", value: ep1}
            - CheckBlackboardVariableValue: {variable_name: /obs/step, operator: "<", value: 5}
            - WaitForBlackboardVariable: {variable_name: /episode/id}
            - WaitForBlackboardVariableValue: {variable_name: /episode/id, value: ep1}
            - UnsetBlackboardVariable: {key: /episode/id}
            - inverter: {CheckBlackboardVariableExists: {variable_name: /episode/id}}
        """))
    assert tick(ct) == Status.SUCCESS
    assert "/episode/id" not in blackboard.storage()


@pytest.mark.parametrize("op, value, expected", [
    ("==", 3, Status.SUCCESS), ("!=", 3, Status.FAILURE), ("<", 4, Status.SUCCESS),
    ("<=", 3, Status.SUCCESS), (">", 3, Status.FAILURE), (">=", 4, Status.FAILURE)])
def test_comparison_operators(op, value, expected):
    blackboard.storage()["/exec/counters"] = 3
    ct = tree(head(f"root: {{CheckBlackboardVariableValue: {{variable_name: /exec/counters, "
                   f"operator: '{op}', value: {value}}}}}\n"))
    ct.tree.tick()
    assert ct.root.status == expected


def test_periodic_tickcounter_and_success_every_n():
    ct = tree(head("root: {TickCounter: {duration: 2, completion_status: FAILURE}}\n"))
    assert [tick(ct) for _ in range(3)] == [Status.RUNNING, Status.RUNNING, Status.FAILURE]
    assert tree(head("root: {Periodic: {n: 4}}\n")).root.period == 4
    assert tree(head("root: {SuccessEveryN: {n: 3}}\n")).root.every_n == 3


def test_blackboard_to_status():
    blackboard.storage()["/guard/status"] = Status.RUNNING
    assert tick(tree(head("root: {BlackboardToStatus: {variable_name: /guard/status}}\n"))) == Status.RUNNING


# -- state branches and transitions ----------------------------------------------------------
def test_state_branch_compiles_to_a_gated_reactive_sequence():
    ct = tree(head("""\
        root:
          selector:
            - state: {is: SEARCH, children: [Success]}
            - Running
        """))
    branch = ct.root.children[0]
    assert type(branch) is py_trees.composites.Sequence and branch.memory is False
    assert branch.name == "SEARCH" and branch.node_type == "state"
    gate, child = branch.children
    assert isinstance(gate, builtins.StateGate) and gate.state == "SEARCH"
    assert child.name == "Success"
    assert tick(ct) == Status.SUCCESS
    blackboard.storage()["/exec/state"] = "VERIFY"
    assert tick(ct) == Status.RUNNING  # the gate fails, the selector moves on


def test_state_branch_name_can_be_set():
    ct = tree(head("root: {state: {is: VERIFY, name: verifying, children: [Success]}}\n"))
    assert ct.root.name == "verifying"


def test_transition_short_form_sets_state_and_succeeds():
    ct = tree(head("root: {transition: SUSPECT}\n"))
    assert isinstance(ct.root, builtins.Transition)
    blackboard.storage()["/obs/step"] = 7
    ct.tree.tick()
    assert ct.root.status == Status.SUCCESS
    assert blackboard.storage()["/exec/state"] == "SUSPECT"
    assert blackboard.storage()["/exec/entered_step"] == 7
    log = blackboard.storage()["/exec/transitions"]
    assert log == [{"step": 7, "from": "SEARCH", "to": "SUSPECT", "reason": "transition",
                    "node": "to SUSPECT"}]


def test_transition_full_form_logs_its_reason():
    ct = tree(head("root: {transition: {to: APPROACH, reason: strong_top, name: go}}\n"))
    tick(ct)
    assert blackboard.storage()["/exec/transitions"][-1]["reason"] == "strong_top"
    assert blackboard.storage()["/exec/transitions"][-1]["node"] == "go"


def test_transition_to_current_state_still_succeeds():
    ct = tree(head("root: {transition: SEARCH}\n"))
    assert tick(ct) == Status.SUCCESS
    assert blackboard.storage()["/exec/transitions"] == []


# -- params -----------------------------------------------------------------------------------
def test_ref_gives_the_typed_value_in_flow_and_block_style():
    ct = tree(head("""\
        params: {g: 0.75, n: 4, m: slow, f: true, w: [5, 6]}
        root:
          sequence:
            - Probe: {gain: $g, count: $n, mode: $m, flag: $f, weights: $w}
            - Probe:
                gain: $g
                count: $n
        """))
    a, b = ct.root.children
    assert (a.p.gain, a.p.count, a.p.mode, a.p.flag, a.p.weights) == (0.75, 4, "slow", True, [5.0, 6.0])
    assert (b.p.gain, b.p.count) == (0.75, 4)
    assert ct.params == {"g": 0.75, "n": 4, "m": "slow", "f": True, "w": [5, 6]}


def test_double_dollar_is_a_literal_dollar_string():
    ct = tree(head("root: {SetBlackboardVariable: {variable_name: /episode/id, variable_value: $$cash}}\n"))
    tick(ct)
    assert blackboard.storage()["/episode/id"] == "$cash"


def test_refs_in_node_settings():
    ct = tree(head("""\
        params: {k: 2, s: VERIFY, mem: true}
        root:
          selector:
            memory: $mem
            children:
              - retry: {num_failures: $k, child: Failure}
              - state: {is: $s, children: [{transition: $s}]}
        """))
    assert ct.root.memory is True and ct.root.children[0].num_failures == 2
    assert ct.root.children[1].children[0].state == "VERIFY"


def test_overrides_replace_root_params():
    ct = tree(head("params: {g: 0.1}\nroot: {Probe: {gain: $g}}\n"), overrides={"g": 0.9})
    assert ct.root.p.gain == 0.9 and ct.params["g"] == 0.9


# -- subtrees ---------------------------------------------------------------------------------
def _files(tmp_path, **files):
    for name, text in files.items():
        p = tmp_path / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(textwrap.dedent(text))
    return tmp_path


SUB = """\
    version: 1
    name: sub
    params: {g: 0.2, n: 2}
    root:
      sequence:
        name: sub_root
        children:
          - Probe: {gain: $g, count: $n}
    """


def test_subtree_by_name(tmp_path):
    _files(tmp_path, **{"subs/sub.yaml": SUB})
    ct = tree(head("subtrees: {s: subs/sub.yaml}\nroot: {sequence: [Success, {subtree: s}]}\n"),
              base_dir=tmp_path)
    sub_root = ct.root.children[1]
    assert sub_root.name == "sub_root" and sub_root.subtree == "s"
    assert sub_root.children[0].p.gain == 0.2
    assert sub_root.children[0].source == (str(tmp_path / "subs/sub.yaml"), 8, 9)


def test_subtree_params_override_its_own(tmp_path):
    _files(tmp_path, **{"sub.yaml": SUB})
    ct = tree(head("""\
        params: {mine: 0.6}
        subtrees: {s: sub.yaml}
        root:
          sequence:
            - subtree: {ref: s, params: {g: $mine}, name: first}
            - subtree: {ref: s, params: {n: 9}}
        """), base_dir=tmp_path)
    first, second = ct.root.children
    assert first.name == "first"
    assert (first.children[0].p.gain, first.children[0].p.count) == (0.6, 2)
    assert (second.children[0].p.gain, second.children[0].p.count) == (0.2, 9)


def test_overrides_reach_subtrees_that_define_the_param(tmp_path):
    _files(tmp_path, **{"sub.yaml": SUB})
    ct = tree(head("params: {g: 0.1}\nsubtrees: {s: sub.yaml}\n"
                   "root: {sequence: [{Probe: {gain: $g}}, {subtree: s}]}\n"),
              base_dir=tmp_path, overrides={"g": 0.8, "n": 5})
    mine, sub = ct.root.children
    assert mine.p.gain == 0.8
    assert (sub.children[0].p.gain, sub.children[0].p.count) == (0.8, 5)


def test_nested_subtrees_resolve_paths_relative_to_each_file(tmp_path):
    _files(tmp_path, **{
        "a/mid.yaml": """\
            version: 1
            name: mid
            subtrees: {leaf: deeper/leaf.yaml}
            root: {subtree: leaf}
            """,
        "a/deeper/leaf.yaml": "version: 1\nname: leaf\nroot: Running\n",
    })
    ct = tree(head("subtrees: {m: a/mid.yaml}\nroot: {subtree: m}\n"), base_dir=tmp_path)
    assert type(ct.root).__name__ == "Running"
    assert len(ct.sources) == 3
    assert any(k.endswith("leaf.yaml") for k in ct.sources)


def test_compile_file_names_subtree_files_beside_the_root(tmp_path, monkeypatch):
    from consistnav_bt.tree import compile_file
    _files(tmp_path, **{"trees/main.yaml": head("subtrees: {s: subtrees/x.yaml}\nroot: {subtree: s}\n"),
                        "trees/subtrees/x.yaml": "version: 1\nname: x\nroot: Success\n"})
    monkeypatch.chdir(tmp_path)
    ct = compile_file("trees/main.yaml", registry=REG, check_state_graph=False)
    assert set(ct.sources) == {"trees/main.yaml", "trees/subtrees/x.yaml"}
    assert ct.root.source == ("trees/subtrees/x.yaml", 3, 7)
    assert ct.name == "t"


def test_description_and_name():
    ct = tree(head("description: what it is for\nroot: Success\n"))
    assert (ct.name, ct.description) == ("t", "what it is for")
    assert isinstance(ct.tree, py_trees.trees.BehaviourTree) and ct.tree.root is ct.root
