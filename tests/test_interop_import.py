"""``consistnav-bt import``: BT.CPP v3/v4 and Nav2 XML into tree YAML.

The external corpus (../shared/corpus/btcpp: Nav2's navigator trees, BT.CPP's own test and
example trees) is read from beside the checkout; every file imports with --placeholders,
validates and ticks, or is refused at FILE:LINE, and for BT.CPP's own files we refuse
exactly the files BT.CPP (behaviortreepy) refuses. The other tests are small trees inline.
"""

from __future__ import annotations

import os
import tempfile
import textwrap
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import btcpp_oracle as oracle
import pytest

from consistnav_bt.cli import main
from consistnav_bt.engine import blackboard
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_files import read_leaf_map, read_models
from consistnav_bt.interop.btcpp_import import import_file
from consistnav_bt.interop.xmlread import XmlError, parse
from consistnav_bt.tree import TreeError, compile_file, load_registry

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "btcpp"
CORPUS_FILES = sorted(CORPUS.rglob("*.xml")) if CORPUS.is_dir() else []


@pytest.fixture(scope="module")
def registry():
    return load_registry()


def _corpus():
    if not CORPUS_FILES:
        warnings.warn(f"the BT.CPP/Nav2 corpus is not at {CORPUS}: the corpus tests are SKIPPED")
        pytest.skip(f"no corpus at {CORPUS} (../shared/corpus/btcpp beside the checkout)")


def _import(path, tmp_path, registry, **kw):
    result = import_file(path, tmp_path / "t.yaml", registry, **kw)
    for f, text in result.files.items():
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return result


def _xml(tmp_path, name, text) -> Path:
    p = tmp_path / name
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(textwrap.dedent(text).lstrip())
    return p


def _tick(path, registry, n=5):
    ct = compile_file(path, registry=registry)
    blackboard.reset()
    for _ in range(n):
        ct.tree.tick()
    return ct


# -- the corpus -------------------------------------------------------------------------------
def _ours(path, tmp_path, registry):
    try:
        _import(path, tmp_path, registry, placeholders=True)
    except TreeError as exc:
        return [d for d in exc.diagnostics if d.is_error]
    _tick(tmp_path / "t.yaml", registry)
    return []


def _leaf_names(path: Path, seen=None) -> tuple[set[str], set[str]]:
    """Leaf types a file (and its includes) names that BT.CPP has not built in, and its tree IDs."""
    seen = seen if seen is not None else set()
    if path.resolve() in seen or not path.is_file():
        return set(), set()
    seen.add(path.resolve())
    try:
        root = parse(path.read_text(encoding="utf-8-sig"), str(path))
    except XmlError:
        return set(), set()
    leaves, trees = set(), set()
    for c in root.children:
        if c.tag == "include":
            more, ids = _leaf_names(path.parent / c.attrs["path"], seen)
            leaves |= more
            trees |= ids
        if c.tag == "BehaviorTree":
            trees.add(c.attrs.get("ID"))
            todo = list(c.children)
            while todo:
                e = todo.pop()
                todo += e.children
                t = e.attrs.get("ID") if e.tag in ("Action", "Condition") else e.tag
                if not e.children and e.tag != "SubTree" and t not in bm.builtins():
                    leaves.add(t)
    return leaves, trees


def _hidden_copy(path: Path, stubs: set[str], work: Path) -> Path:
    """``path`` and the files it includes, copied under ``work`` with the stub leaves' ports
    hidden (``_port``): behaviortreepy's stubs cannot declare ports, so BT.CPP would refuse
    any attribute on them (see tests/btcpp_oracle.py)."""
    base = path.parent
    todo, done = [path], set()
    while todo:
        p = todo.pop()
        if p.resolve() in done or not p.is_file():
            continue
        done.add(p.resolve())
        text = p.read_text(encoding="utf-8-sig")
        try:
            root = ET.fromstring(text)
        except ET.ParseError:
            root = None
        target = work / os.path.relpath(p, base)
        target.parent.mkdir(parents=True, exist_ok=True)
        if root is None:
            target.write_text(text)
            continue
        for e in root.iter():
            t = e.get("ID") if e.tag in ("Action", "Condition") else e.tag
            if t in stubs and not len(e):
                for k in [k for k in e.attrib if k not in ("name", "ID") and not k.startswith("_")]:
                    e.set("_" + k, e.attrib.pop(k))
        for inc in root.iter("include"):
            todo.append(p.parent / inc.get("path", ""))
        target.write_text(ET.tostring(root, encoding="unicode"))
    return work / path.name


def _btcpp_accepts(path: Path, work: Path | None = None) -> bool:
    oracle.require()
    leaves, trees = _leaf_names(path)
    names = leaves - trees
    stubs = oracle.Stubs()
    f = oracle.bt.BehaviorTreeFactory()
    for name in sorted(names):
        f.register_simple_stateful_action(name, stubs.next, stubs.next)
    if names:
        path = _hidden_copy(path, names, Path(tempfile.mkdtemp()) if work is None else work)
    try:
        tree = f.create_tree_from_file(str(path))
        for _ in range(3):
            tree.tick_exactly_once()
    except RuntimeError:
        return False
    return True


@pytest.mark.parametrize("path", CORPUS_FILES, ids=lambda p: str(p.relative_to(CORPUS)))
def test_every_corpus_file_imports_validates_and_ticks_or_is_refused_at_file_line(path, tmp_path, registry):
    errors = _ours(path, tmp_path, registry)
    for d in errors:
        assert d.line > 0 and Path(d.file).name.endswith(".xml"), str(d)
    if "btcpp" in path.relative_to(CORPUS).parts[:1]:
        assert (not errors) == _btcpp_accepts(path), "\n".join(map(str, errors)) or "we accept it"


def test_the_corpus_refusals_are_the_expected_ones(tmp_path, registry):
    _corpus()
    refused = {}
    for i, path in enumerate(CORPUS_FILES):
        (tmp_path / str(i)).mkdir()
        errors = _ours(path, tmp_path / str(i), registry)
        if errors:
            refused[str(path.relative_to(CORPUS))] = sorted({d.code for d in errors})
    assert refused == {
        "btcpp/examples/test_files/log_test.xml": ["main-tree"],        # two trees, no main_tree_to_execute
        "btcpp/examples/test_files/subtree_test.xml": ["main-tree", "unknown-node"],  # <CheckStatus/> is a tree
        "nav2/nav2_tree_nodes.xml": ["main-tree"],                      # a node model, no tree
    }


def test_nav2_trees_import_with_nav2s_node_model_and_keep_their_structure(tmp_path, registry):
    _corpus()
    models = read_models(CORPUS / "nav2" / "nav2_tree_nodes.xml")
    path = CORPUS / "nav2" / "navigate_to_pose_w_replanning_and_recovery.xml"
    result = _import(path, tmp_path, registry, placeholders=True, models=models)
    text = result.files[tmp_path / "t.yaml"]
    for keyword in ("recovery:", "pipeline_sequence:", "rate_controller:", "round_robin:"):
        assert keyword in text
    assert "kind: Condition" in text                        # IsGoalNearby, from Nav2's model
    ct = _tick(tmp_path / "t.yaml", registry)
    assert ct.root.node_type == "recovery" and ct.root.number_of_retries == 6
    unsupported = [d for d in result.warnings if d.code == "unsupported-port"]
    assert unsupported and all(d.line > 0 and '="{' in d.message for d in unsupported)


def test_a_misspelled_nav2_port_is_refused_with_nav2s_model(tmp_path, registry):
    _corpus()
    models = read_models(CORPUS / "nav2" / "nav2_tree_nodes.xml")
    bad = (CORPUS / "nav2" / "navigate_w_replanning_time.xml").read_text().replace('hz="1.0"', 'hertz="1.0"')
    p = _xml(tmp_path, "bad.xml", bad)
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry, placeholders=True, models=models)
    (d,) = [d for d in err.value.diagnostics if d.is_error]
    assert d.code == "unknown-port" and "'hertz'" in d.message and "its ports: hz" in d.message


# -- what BT.CPP refuses, we refuse -----------------------------------------------------------
def test_a_lowercase_builtin_is_refused_by_both_at_its_line(tmp_path, registry):
    oracle.require()
    p = _xml(tmp_path, "dock.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="Dock">
            <Sequence>
              <inverter>
                <AlwaysFailure/>
              </inverter>
            </Sequence>
          </BehaviorTree>
        </root>""")
    assert not _btcpp_accepts(p)
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry, placeholders=True)
    (d,) = err.value.diagnostics
    assert (d.code, d.line, d.col) == ("unknown-node", 4, 7) and "did you mean 'Inverter'" in d.message


def test_stray_ampersands_are_read_as_bt_cpp_reads_them(tmp_path, registry):
    oracle.require()
    p = _xml(tmp_path, "amp.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="Main">
            <Sequence name="ready & willing">
              <AlwaysSuccess name="a &amp; b &c; &#65;"/>
            </Sequence>
          </BehaviorTree>
        </root>""")
    assert _btcpp_accepts(p)
    _import(p, tmp_path, registry)
    ct = _tick(tmp_path / "t.yaml", registry, 1)
    assert ct.root.name == "ready & willing" and ct.root.children[0].name == "a & b &c; A"


def test_version_3_files_read_with_their_names(tmp_path, registry):
    p = _xml(tmp_path, "v3.xml", """
        <root BTCPP_format="3" main_tree_to_execute="Main">
          <BehaviorTree ID="Main">
            <SequenceStar>
              <Action ID="Open"/>
              <RetryUntilSuccesful num_attempts="2"><Condition ID="Ready"/></RetryUntilSuccesful>
            </SequenceStar>
          </BehaviorTree>
        </root>""")
    result = _import(p, tmp_path, registry, placeholders=True)
    ct = _tick(tmp_path / "t.yaml", registry, 1)
    assert ct.root.node_type == "sequence_with_memory"
    assert [c.node_type for c in ct.root.children] == ["Placeholder", "retry"]
    assert result.warnings == []


def test_a_missing_btcpp_format_is_one_warning_and_the_file_imports(tmp_path, registry):
    p = _xml(tmp_path, "old.xml", '<root><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    result = _import(p, tmp_path, registry)
    assert [(d.code, d.line) for d in result.warnings] == [("btcpp-format", 1)]


@pytest.mark.parametrize("case,text,code,line", [
    ("two_children", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Inverter>\n<AlwaysSuccess/><AlwaysSuccess/>'
                     '</Inverter></BehaviorTree></root>', "bad-structure", 2),
    ("empty_control", '<root BTCPP_format="4"><BehaviorTree ID="M">\n\n<Sequence/></BehaviorTree></root>',
     "bad-structure", 3),
    ("leaf_with_child", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<AlwaysSuccess><AlwaysFailure/>'
                        '</AlwaysSuccess></BehaviorTree></root>', "bad-structure", 2),
    ("unknown_port", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Sequence foo="1"><AlwaysSuccess/>'
                     '</Sequence></BehaviorTree></root>', "unknown-port", 2),
    ("bad_bool", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<RunOnce then_skip="yes"><AlwaysSuccess/>'
                 '</RunOnce></BehaviorTree></root>', "port-type", 2),
    ("negative_msec", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Timeout msec="-5"><AlwaysSuccess/>'
                      '</Timeout></BehaviorTree></root>', "port-type", 2),
    ("missing_subtree", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<SubTree ID="X"/></BehaviorTree></root>',
     "subtree-not-found", 2),
    ("no_main", '<root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree>'
                '<BehaviorTree ID="N"><AlwaysSuccess/></BehaviorTree></root>', "main-tree", 1),
    ("wrong_root", '<xml BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></xml>',
     "btcpp-structure", 1),
    ("id_on_a_compact_node", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Sequence ID="x"><AlwaysSuccess/>'
                             '</Sequence></BehaviorTree></root>', "btcpp-structure", 2),
    ("syntax", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Sequence><AlwaysSuccess></Sequence>'
               '</BehaviorTree></root>', "xml-syntax", 2),
])
def test_what_bt_cpp_refuses_is_refused_at_its_line(case, text, code, line, tmp_path, registry):
    oracle.require()
    p = _xml(tmp_path, f"{case}.xml", text)
    assert not _btcpp_accepts(p)
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry, placeholders=True)
    assert [(d.code, d.line) for d in err.value.diagnostics if d.is_error] == [(code, line)]


def test_includes_are_relative_to_the_including_file_and_cycles_are_refused(tmp_path, registry):
    _xml(tmp_path, "lib/leg.xml", '<root BTCPP_format="4"><BehaviorTree ID="Leg"><AlwaysSuccess/>'
                                  '</BehaviorTree></root>')
    main_ = _xml(tmp_path, "main.xml", '<root BTCPP_format="4" main_tree_to_execute="M">\n'
                                       '<include path="lib/leg.xml"/>\n<BehaviorTree ID="M"><Sequence>'
                                       '<SubTree ID="Leg"/><SubTree ID="Leg"/></Sequence></BehaviorTree></root>')
    result = _import(main_, tmp_path, registry)
    assert sorted(p.name for p in result.files) == ["leg.yaml", "t.yaml"]
    assert len(_tick(tmp_path / "t.yaml", registry, 1).root.children) == 2
    cyc = _xml(tmp_path, "cycle.xml", '<root BTCPP_format="4">\n  <include path="cycle.xml"/>\n'
                                      '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    with pytest.raises(TreeError) as err:
        _import(cyc, tmp_path, registry)
    assert [(d.code, d.line, d.col) for d in err.value.diagnostics] == [("include", 2, 12)]
    missing = _xml(tmp_path, "missing.xml", '<root BTCPP_format="4">\n<include path="nope.xml"/>\n'
                                            '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    with pytest.raises(TreeError) as err:
        _import(missing, tmp_path, registry)
    assert [(d.code, d.line) for d in err.value.diagnostics] == [("include", 2)]


def test_subtree_ports_become_subtree_params(tmp_path, registry):
    p = _xml(tmp_path, "remap.xml", """
        <root BTCPP_format="4" main_tree_to_execute="Main">
          <BehaviorTree ID="Main">
            <Sequence>
              <SubTree ID="Wait" ticks="3" key="{target}"/>
              <SubTree ID="Wait" ticks="5" key="{other}"/>
            </Sequence>
          </BehaviorTree>
          <BehaviorTree ID="Wait">
            <Sequence>
              <TickCounter duration="{ticks}"/>
              <CheckBlackboardVariableExists variable_name="{key}"/>
            </Sequence>
          </BehaviorTree>
        </root>""")
    result = _import(p, tmp_path, registry)
    assert result.warnings == []
    sub = result.files[tmp_path / "t_subtrees" / "wait.yaml"]
    assert "params: {ticks: 3, key: target}" in sub and "duration: $ticks" in sub
    ct = compile_file(tmp_path / "t.yaml", registry=registry)
    got = [(c.children[0].params["duration"], c.children[1].params["variable_name"]) for c in ct.root.children]
    assert got == [(3, "target"), (5, "other")]


def test_a_blackboard_port_where_our_leaf_takes_a_value_is_listed_as_unsupported(tmp_path, registry):
    p = _xml(tmp_path, "bb.xml", '<root BTCPP_format="4"><BehaviorTree ID="M">\n'
                                 '  <TickCounter duration="{n}"/></BehaviorTree></root>')
    result = _import(p, tmp_path, registry)
    assert [(d.code, d.line, d.col) for d in result.warnings] == [("unsupported-port", 2, 16)]
    assert compile_file(tmp_path / "t.yaml", registry=registry).root.params["duration"] == 5  # its default


def test_unknown_leaves_are_listed_each_at_its_line_unless_mapped_or_placeholders(tmp_path, registry):
    p = _xml(tmp_path, "nav.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="Nav">
            <Sequence>
              <ComputePath goal="{goal}"/>
              <FollowPath speed="0.5"/>
              <ComputePath goal="{goal}"/>
            </Sequence>
          </BehaviorTree>
        </root>""")
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry)
    assert [(d.code, d.line) for d in err.value.diagnostics if d.is_error] == \
        [("unknown-node", 4), ("unknown-node", 5), ("unknown-node", 6)]
    leaf_map = _xml(tmp_path, "map.yaml", """
        ComputePath: {leaf: CheckBlackboardVariableExists, ports: {goal: variable_name}}
        FollowPath: {leaf: TickCounter, params: {duration: 2}}
        """)
    result = _import(p, tmp_path, registry, leaf_map=read_leaf_map(leaf_map, registry))
    ct = compile_file(tmp_path / "t.yaml", registry=registry)
    assert [(c.node_type, c.name) for c in ct.root.children] == [
        ("CheckBlackboardVariableExists", "ComputePath"), ("TickCounter", "FollowPath"),
        ("CheckBlackboardVariableExists", "ComputePath")]
    assert ct.root.children[0].params["variable_name"] == "goal"
    assert ct.root.children[1].params["duration"] == 2
    assert result.warnings == []


def test_leaf_map_mistakes_are_one_line_each_at_their_place(tmp_path, registry):
    bad = _xml(tmp_path, "map.yaml", """
        ComputePath: CheckBlackboardVariableExist
        FollowPath: {leaf: TickCounter, params: {duraton: 2}}
        """)
    with pytest.raises(TreeError) as err:
        read_leaf_map(bad, registry)
    assert [(d.code, d.line) for d in err.value.diagnostics] == [("leaf-map", 1), ("leaf-map", 2)]
    assert "did you mean 'CheckBlackboardVariableExists'" in err.value.diagnostics[0].message


def test_nav2_decorators_and_other_no_equivalents(tmp_path, registry):
    p = _xml(tmp_path, "deco.xml", """
        <root BTCPP_format="4">
          <BehaviorTree ID="M">
            <Sequence>
              <GoalUpdater input_goal="{goal}" output_goal="{g2}"><AlwaysSuccess/></GoalUpdater>
              <Delay delay_msec="10"><AlwaysSuccess/></Delay>
              <Script code="x:=1"/>
            </Sequence>
          </BehaviorTree>
        </root>""")
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry)
    assert [(d.code, d.line) for d in err.value.diagnostics if d.is_error] == \
        [("unknown-node", 4), ("no-equivalent", 5), ("no-equivalent", 6)]
    _import(p, tmp_path, registry, placeholders=True)
    ct = _tick(tmp_path / "t.yaml", registry, 1)
    assert [c.node_type for c in ct.root.children] == ["placeholder_decorator", "placeholder_decorator", "Placeholder"]
    assert ct.root.children[0].type == "GoalUpdater" and ct.root.children[0].ports == {
        "input_goal": "{goal}", "output_goal": "{g2}"}


def test_a_bt_cpp_parallel_not_written_by_our_export_has_no_equivalent(tmp_path, registry):
    p = _xml(tmp_path, "par.xml", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Parallel success_count="1" '
                                  'failure_count="1"><AlwaysSuccess/></Parallel></BehaviorTree></root>')
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry, placeholders=True)
    assert [(d.code, d.line) for d in err.value.diagnostics] == [("no-equivalent", 2)]


# -- the command --------------------------------------------------------------------------------
def test_import_command_writes_the_files_and_says_so(tmp_path, capsys):
    p = _xml(tmp_path, "in.xml", '<root BTCPP_format="4" main_tree_to_execute="M"><BehaviorTree ID="M">'
                                 '<Sequence><SubTree ID="S"/><Waypoint x="{x}"/></Sequence></BehaviorTree>'
                                 '<BehaviorTree ID="S"><AlwaysSuccess/></BehaviorTree></root>')
    out = tmp_path / "m.yaml"
    assert main(["import", str(p), "-o", str(out), "--placeholders"]) == 0
    io = capsys.readouterr()
    assert "tree M -> " in io.out and "1 subtree file(s)" in io.out
    assert io.err.count("warning[unsupported-port]") == 1
    assert (tmp_path / "m_subtrees" / "s.yaml").is_file()
    assert main(["validate", str(out)]) == 0


def test_import_command_refusals_are_one_line_each_and_exit_1(tmp_path, capsys):
    p = _xml(tmp_path, "in.xml", '<root BTCPP_format="4"><BehaviorTree ID="M">\n<Sequence>\n<Foo/>\n<Bar/>'
                                 '</Sequence></BehaviorTree></root>')
    assert main(["import", str(p), "-o", str(tmp_path / "m.yaml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert [line.split(": error[")[0] for line in err] == [f"{p}:3:1", f"{p}:4:1"]
    assert not (tmp_path / "m.yaml").exists()


def test_import_command_main_option_picks_the_tree(tmp_path):
    p = _xml(tmp_path, "two.xml", '<root BTCPP_format="4"><BehaviorTree ID="A"><AlwaysSuccess/></BehaviorTree>'
                                  '<BehaviorTree ID="B"><AlwaysFailure/></BehaviorTree></root>')
    assert main(["import", str(p), "-o", str(tmp_path / "b.yaml"), "--main", "B"]) == 0
    assert compile_file(tmp_path / "b.yaml").root.node_type == "Failure"


BAD = ROOT / "tests" / "data" / "bad_inputs" / "interop"
#: bad inputs BT.CPP is not asked about: it recurses without end on a file that includes
#: itself; it runs a Parallel (our no-equivalent) and a leaf its stub stands for.
NOT_ASKED = {"include_cycle.xml", "parallel_thresholds.xml", "unknown_leaf.xml",
             "nested_too_deep.xml"}   # our bound, not BT.CPP's


@pytest.mark.parametrize("name", sorted(p.name for p in BAD.glob("*.xml") if p.name not in NOT_ASKED))
def test_the_bad_input_corpus_is_refused_by_bt_cpp_too(name):
    assert not _btcpp_accepts(BAD / name)


def test_a_doctype_is_skipped_as_tinyxml2_skips_it_so_no_entity_expands(tmp_path, registry):
    p = _xml(tmp_path, "bomb.xml", """
        <?xml version="1.0"?>
        <!DOCTYPE lolz [
          <!ENTITY lol "lol">
          <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
        ]>
        <root BTCPP_format="4"><BehaviorTree ID="M"><AlwaysSuccess name="&lol2;"/></BehaviorTree></root>""")
    _import(p, tmp_path, registry)
    assert compile_file(tmp_path / "t.yaml", registry=registry).root.name == "&lol2;"


def test_deep_nesting_is_one_line_at_the_place(tmp_path, registry):
    deep = '<root BTCPP_format="4"><BehaviorTree ID="M">' + "<Inverter>\n" * 300 + "<AlwaysSuccess/>" + \
        "</Inverter>" * 300 + "</BehaviorTree></root>"
    p = _xml(tmp_path, "deep.xml", deep)
    with pytest.raises(TreeError) as err:
        _import(p, tmp_path, registry)
    assert [(d.code, d.line) for d in err.value.diagnostics] == [("xml-too-large", 255)]  # the 257th element
