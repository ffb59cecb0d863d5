"""One test per error code of TREE_FORMAT.md: the code, the file, the line and the column.

Each tree is inline. ``at`` names the text the diagnostic must point at (its first
occurrence after ``after``, if given); the expected line and column are computed from the
text, so a case reads like the file a user would write.
"""

from __future__ import annotations

import textwrap

import pytest
from py_trees.common import Status

from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.engine.tree.diagnostics import CODES
from consistnav_bt.tree import Diagnostic, TreeError, compile_file, compile_text, load_registry


class AntiSpin(Leaf):
    """A test guard: params with a range and choices."""

    PARAMS = {"budget": Param(int, 4, "turns allowed", range=(0, 12)),
              "margin": Param(float, 0.1, "metres", range=(0.0, None)),
              "mode": Param(str, "reset", "what to do", choices=("reset", "recover"))}
    FORCES = (("Q_commit", "FAILOVER"),)

    def update(self):
        return Status.SUCCESS


class Exploding(Leaf):
    """A test leaf whose constructor fails."""

    def __init__(self, name=None, **params):
        raise RuntimeError("boom")

    def update(self):
        return Status.SUCCESS


REG = load_registry(builtin=False, classes=[AntiSpin, Exploding])

HEAD = "version: 1\nname: t\n"


def position(text: str, at: str, after: str | None = None) -> tuple[int, int]:
    start = text.index(after) if after else 0
    i = text.index(at, start)
    line = text.count("\n", 0, i) + 1
    col = i - (text.rfind("\n", 0, i) + 1) + 1
    return line, col


def errors(text: str, **kw) -> list[Diagnostic]:
    kw.setdefault("check_state_graph", False)
    with pytest.raises(TreeError) as info:
        compile_text(text, registry=kw.pop("registry", REG), **kw)
    return info.value.diagnostics


def expect(text: str, code: str, at: str, after: str | None = None, file: str = "<inline>.yaml",
           **kw) -> Diagnostic:
    """Compile ``text``; assert a diagnostic of ``code`` at ``at``; return it."""
    text = textwrap.dedent(text)
    found = errors(text, **kw)
    line, col = position(text, at, after)
    hits = [d for d in found if d.code == code and (d.file, d.line, d.col) == (file, line, col)]
    assert hits, f"no {code} at {file}:{line}:{col}; got:\n" + "\n".join(map(str, found))
    return hits[0]


# -- yaml-syntax, version, missing-key, unknown-key --------------------------------------------
def test_yaml_syntax_at_the_problem_mark():
    found = errors(HEAD + "root:\n  sequence: [Success\n  bad: x\n")
    assert [(x.code, x.file, x.line, x.col) for x in found] == [("yaml-syntax", "<inline>.yaml", 5, 6)]


def test_yaml_tab_indentation_is_a_syntax_error():
    found = errors(HEAD + "root:\n\tSuccess\n")
    assert found[0].code == "yaml-syntax" and found[0].line == 4


def test_version_missing():
    expect("name: t\nroot: Success\n", "version", at="name")


def test_version_not_one():
    expect("version: 2\nname: t\nroot: Success\n", "version", at="2")


def test_version_true_is_not_one():
    expect("version: true\nname: t\nroot: Success\n", "version", at="true")


def test_missing_name_and_root_reported_together():
    found = errors("version: 1\n")
    assert sorted(d.message for d in found if d.code == "missing-key") == [
        "the tree has no 'name'", "the tree has no 'root' node"]


@pytest.mark.parametrize("node, at", [
    ("state: {children: [Success]}", "state"),
    ("state: {is: SEARCH}", "state"),
    ("transition: {reason: x}", "transition"),
    ("subtree: {params: {}}", "subtree"),
    ("sequence: {name: s}", "sequence"),
    ("inverter: {name: i}", "inverter"),
    ("retry: Success", "retry"),
    ("UnsetBlackboardVariable: {}", "UnsetBlackboardVariable"),
])
def test_missing_node_key(node, at):
    expect(HEAD + f"root:\n  {node}\n", "missing-key", at=at, after="root:")


def test_unknown_top_level_key_with_did_you_mean():
    d = expect(HEAD + "paramz: {}\nroot: Success\n", "unknown-key", at="paramz")
    assert "did you mean 'params'?" in d.message


def test_unknown_key_inside_a_node():
    d = expect(HEAD + "root:\n  sequence:\n    childrn: [Success]\n    memroy: true\n",
               "unknown-key", at="memroy")
    assert "did you mean 'memory'?" in d.message


# -- unknown-node, unknown-param, param-type, param-value ---------------------------------------
def test_unknown_node_with_did_you_mean_in_the_contract_form():
    text = HEAD + "root:\n  sequence:\n    - AntiSpn\n"
    d = expect(text, "unknown-node", at="AntiSpn")
    assert str(d) == ("<inline>.yaml:5:7: error[unknown-node]: no behaviour named 'AntiSpn'; "
                      "did you mean 'AntiSpin'?")


def test_unknown_node_as_mapping_key_and_misspelt_keyword():
    expect(HEAD + "root:\n  sequnce: [Success]\n", "unknown-node", at="sequnce")
    d = errors(HEAD + "root:\n  sequnce: [Success]\n")[0]
    assert "did you mean 'sequence'?" in d.message


def test_unknown_param_with_did_you_mean():
    d = expect(HEAD + "root:\n  AntiSpin: {budgt: 3}\n", "unknown-param", at="budgt")
    assert "did you mean 'budget'?" in d.message


@pytest.mark.parametrize("value, at", [("three", "three"), ("true", "true"), ("1.5", "1.5"),
                                       ("[1]", "[1]"), ("{a: 1}", "{a: 1}")])
def test_param_type(value, at):
    expect(HEAD + f"root:\n  AntiSpin: {{budget: {value}}}\n", "param-type", at=at, after="budget")


def test_param_type_of_a_node_setting():
    expect(HEAD + "root:\n  sequence: {memory: maybe, children: [Success]}\n", "param-type", at="maybe")


@pytest.mark.parametrize("params, at", [("budget: 13", "13"), ("budget: -1", "-1"),
                                        ("margin: -0.5", "-0.5"), ("mode: sideways", "sideways"),
                                        ("margin: .nan", ".nan")])
def test_param_value(params, at):
    expect(HEAD + f"root:\n  AntiSpin: {{{params}}}\n", "param-value", at=at)


def test_param_value_of_a_setting():
    expect(HEAD + "root:\n  parallel: {policy: success_on_some, children: [Success]}\n",
           "param-value", at="success_on_some")
    expect(HEAD + "root:\n  retry: {num_failures: 0, child: Success}\n", "param-value", at="0")


def test_param_error_through_a_ref_points_at_the_use_and_says_where_it_is_set():
    d = expect(HEAD + "params: {b: 99}\nroot:\n  AntiSpin: {budget: $b}\n", "param-value", at="$b")
    assert "from $b, set at <inline>.yaml:3" in d.message


# -- undefined-ref --------------------------------------------------------------------------------
def test_undefined_ref():
    d = expect(HEAD + "params: {budget: 3}\nroot:\n  AntiSpin: {budget: $budgte}\n",
               "undefined-ref", at="$budgte")
    assert "did you mean 'budget'?" in d.message


def test_malformed_ref():
    expect(HEAD + "root:\n  AntiSpin: {mode: $not-a-name}\n", "undefined-ref", at="$not-a-name")


def test_override_of_an_unknown_param_is_reported_against_the_command_line():
    found = errors(HEAD + "params: {tau_c: 0.1}\nroot: Success\n", overrides={"tau_d": 0.2})
    assert [(d.file, d.line, d.code) for d in found] == [("<command line>", 0, "undefined-ref")]
    assert str(found[0]).startswith("<command line>: error[undefined-ref]: --set tau_d=0.2")
    assert "did you mean 'tau_c'?" in found[0].message


def test_override_of_the_wrong_kind_is_param_type():
    found = errors(HEAD + "params: {tau_c: 0.1}\nroot: Success\n", overrides={"tau_c": "high"})
    assert [(d.file, d.code) for d in found] == [("<command line>", "param-type")]


def test_subtree_param_not_defined_by_the_subtree(tmp_path):
    (tmp_path / "g.yaml").write_text("version: 1\nname: g\nparams: {budget: 4}\nroot: Success\n")
    expect(HEAD + "subtrees: {g: g.yaml}\nroot:\n  subtree: {ref: g, params: {budjet: 2}}\n",
           "undefined-ref", at="budjet", base_dir=tmp_path)


# -- subtrees -------------------------------------------------------------------------------------
def test_subtree_not_declared():
    expect(HEAD + "root:\n  subtree: gaurds\n", "subtree-not-found", at="gaurds")


def test_subtree_name_misspelt_has_did_you_mean(tmp_path):
    (tmp_path / "g.yaml").write_text("version: 1\nname: g\nroot: Success\n")
    d = expect(HEAD + "subtrees: {guards: g.yaml}\nroot:\n  subtree: gaurds\n", "subtree-not-found",
               at="gaurds", base_dir=tmp_path)
    assert "did you mean 'guards'?" in d.message


def test_subtree_file_missing_reported_where_declared(tmp_path):
    expect(HEAD + "subtrees: {guards: nowhere.yaml}\nroot:\n  subtree: guards\n",
           "subtree-not-found", at="nowhere.yaml", base_dir=tmp_path)


def test_subtree_cycle(tmp_path):
    (tmp_path / "a.yaml").write_text("version: 1\nname: a\nsubtrees: {b: b.yaml}\nroot: {subtree: b}\n")
    (tmp_path / "b.yaml").write_text("version: 1\nname: b\nsubtrees: {a: a.yaml}\nroot:\n  subtree: a\n")
    with pytest.raises(TreeError) as info:
        compile_file(tmp_path / "a.yaml", registry=REG)
    d = info.value.diagnostics
    assert [(x.code, x.file, x.line, x.col) for x in d] == [
        ("subtree-cycle", str(tmp_path / "b.yaml"), 5, 12)]
    assert "a.yaml -> " in d[0].message and d[0].message.endswith("a.yaml")


def test_errors_inside_a_subtree_point_into_its_file(tmp_path):
    sub = tmp_path / "subtrees" / "guards.yaml"
    sub.parent.mkdir()
    sub.write_text("version: 1\nname: guards\nroot:\n  sequence:\n    - AntiSpn\n")
    main = tmp_path / "main.yaml"
    main.write_text(HEAD + "subtrees: {guards: subtrees/guards.yaml}\nroot: {subtree: guards}\n")
    with pytest.raises(TreeError) as info:
        compile_file(main, registry=REG)
    assert [(x.code, x.file, x.line, x.col) for x in info.value.diagnostics] == [
        ("unknown-node", str(sub), 5, 7)]


# -- bad-structure --------------------------------------------------------------------------------
@pytest.mark.parametrize("body, at", [
    ("root:\n  AntiSpin: {children: [Success]}\n", "children"),       # children on a leaf
    ("root:\n  AntiSpin: [Success]\n", "[Success]"),                    # a leaf with a list
    ("root:\n  inverter: [Success, Failure]\n", "[Success"),            # decorator, two children
    ("root:\n  retry: {num_failures: 2, child: [Success]}\n", "[Success]"),
    ("root:\n  inverter:\n", "inverter"),                               # decorator, no child
    ("root:\n  sequence: []\n", "[]"),                                  # empty composite
    ("root:\n  selector: {children: []}\n", "[]"),
    ("root:\n  - Success\n", "- Success"),                              # list where a node goes
    ("root:\n  sequence: [[Success]]\n", "[Success]"),
    ("root:\n  sequence: [{Success: null, Failure: null}]\n", "{Success"),   # several keys
    ("root:\n  sequence\n", "sequence"),                                # composite without children
    ("root: 42\n", "42"),
    ("root:\n  AntiSpin: {budget: 1, budget: 2}\n", "budget: 2"),        # duplicate key
])
def test_bad_structure(body, at):
    expect(HEAD + body, "bad-structure", at=at, after="root:")


def test_duplicate_top_level_key_is_bad_structure():
    expect(HEAD + "root: Success\nroot: Failure\n", "bad-structure", at="root: Failure")


def test_not_a_mapping_file():
    expect("- just\n- a list\n", "bad-structure", at="- just")


def test_empty_file():
    found = errors("")
    assert [(d.code, d.line, d.col) for d in found] == [("bad-structure", 1, 1)]


def test_file_param_that_is_a_ref_is_bad_structure():
    expect(HEAD + "params: {a: 1, b: $a}\nroot: Success\n", "bad-structure", at="$a")


# -- states ---------------------------------------------------------------------------------------
def test_unknown_state_in_a_branch():
    d = expect(HEAD + "root:\n  state: {is: SERACH, children: [Success]}\n", "unknown-state", at="SERACH")
    assert "did you mean 'SEARCH'?" in d.message


def test_unknown_state_in_a_transition():
    expect(HEAD + "root:\n  sequence:\n    - transition: {to: VERIFIED}\n", "unknown-state", at="VERIFIED")
    expect(HEAD + "root:\n  sequence:\n    - transition: Search\n", "unknown-state", at="Search")


def test_duplicate_state_under_one_selector():
    text = HEAD + textwrap.dedent("""\
        root:
          selector:
            - state: {is: SEARCH, children: [Success]}
            - state: {is: VERIFY, children: [Success]}
            - state: {is: SEARCH, children: [Failure]}
        """)
    d = expect(text, "duplicate-state", at="state: {is: SEARCH, children: [Failure]")
    assert "line 5" in d.message


def test_same_state_under_a_sequence_is_allowed():
    ct = compile_text(HEAD + "root:\n  sequence:\n    - state: {is: SEARCH, children: [Success]}\n"
                             "    - state: {is: SEARCH, children: [Success]}\n",
                      registry=REG, check_state_graph=False)
    assert len(ct.root.children) == 2


# -- leaf-init ------------------------------------------------------------------------------------
def test_a_leaf_constructor_error_is_a_diagnostic_not_a_traceback():
    d = expect(HEAD + "root:\n  sequence: [Success, Exploding]\n", "leaf-init", at="Exploding")
    assert "RuntimeError: boom" in d.message


# -- all at once ----------------------------------------------------------------------------------
def test_every_error_of_a_run_is_reported_in_file_order():
    text = HEAD + textwrap.dedent("""\
        root:
          sequence:
            - AntiSpn
            - AntiSpin: {budget: 40}
            - AntiSpin: {mood: calm}
            - transition: NOWHERE
        """)
    found = errors(text)
    assert [(d.code, d.line) for d in found] == [
        ("unknown-node", 5), ("param-value", 6), ("unknown-param", 7), ("unknown-state", 8)]


def test_every_code_has_a_description_and_the_contract_codes_exist():
    contract = {"yaml-syntax", "version", "missing-key", "unknown-key", "unknown-node",
                "unknown-param", "param-type", "param-value", "undefined-ref", "subtree-not-found",
                "subtree-cycle", "bad-structure", "unknown-state", "duplicate-state", "state-graph"}
    assert contract <= set(CODES)
    assert all(CODES.values())


def test_missing_root_file():
    with pytest.raises(TreeError) as info:
        compile_file("/nonexistent/tree.yaml", registry=REG)
    assert info.value.diagnostics[0].code == "file-not-found"
    assert str(info.value).startswith("/nonexistent/tree.yaml: error[file-not-found]")


def test_not_utf8(tmp_path):
    p = tmp_path / "bin.yaml"
    p.write_bytes(b"version: 1\nname: \xff\xfe\n")
    with pytest.raises(TreeError) as info:
        compile_file(p, registry=REG)
    d = info.value.diagnostics[0]
    assert (d.code, d.line, d.col) == ("yaml-syntax", 2, 7)
