"""``consistnav-bt export``: every shipped tree as BT.CPP v4 XML that BT.CPP itself accepts.

BT.CPP (behaviortreepy) loads each export with stubs registered from the export's own
``<TreeNodesModel>``, after our check of the custom nodes' ports against that model
(tests/btcpp_oracle.py), and ticks it. Mutated exports are refused by BT.CPP and by our
importer, at the line. Round trips: YAML -> XML -> YAML compiles to the same structure and
params; XML of BT.CPP built-ins -> YAML -> XML is accepted by BT.CPP again.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import btcpp_oracle as oracle
import py_trees
import pytest

from consistnav_bt import paths
from consistnav_bt.cli import main
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_export import export_tree, tree_nodes
from consistnav_bt.interop.btcpp_import import import_file
from consistnav_bt.tree import TreeError, compile_file, compile_text, load_registry

TREES = paths.builtin("trees")
ROOTS = sorted(p for p in TREES.rglob("*.yaml") if "subtrees" not in p.relative_to(TREES).parts)


@pytest.fixture(scope="module")
def registry():
    return load_registry()


def _id(p: Path) -> str:
    return str(p.relative_to(TREES))


def _export(path, registry, **kw) -> str:
    return export_tree(compile_file(path, registry=registry), registry, **kw).xml()


@pytest.mark.parametrize("path", ROOTS, ids=_id)
def test_every_shipped_tree_exports_and_bt_cpp_accepts_and_ticks_it(path, registry):
    oracle.require()
    xml = _export(path, registry)
    assert oracle.check_ports(xml) == []
    tree = oracle.load(xml, oracle.Stubs())
    for _ in range(3):
        assert tree.tick_exactly_once().name in ("SUCCESS", "FAILURE", "RUNNING")


@pytest.mark.parametrize("path", [TREES / "consistnav.yaml", TREES / "examples" / "state_machine.yaml"], ids=_id)
def test_inline_export_is_one_behavior_tree_that_bt_cpp_accepts(path, registry):
    oracle.require()
    xml = _export(path, registry, inline=True)
    root = ET.fromstring(xml)
    assert len(root.findall("BehaviorTree")) == 1 and not list(root.iter("SubTree"))
    oracle.load(xml, oracle.Stubs()).tick_exactly_once()
    split = ET.fromstring(_export(path, registry))
    assert len(split.findall("BehaviorTree")) > 1          # the same tree, one per subtree


def test_the_export_keeps_names_and_maps_states_and_transitions(registry):
    root = ET.fromstring(_export(TREES / "examples" / "state_machine.yaml", registry, inline=True))
    names = {e.get("name") for e in root.iter() if e.get("name")}
    ct = compile_file(TREES / "examples" / "state_machine.yaml", registry=registry)
    assert {n.name for n in tree_nodes(ct.root)} <= names
    gates = [e for e in root.iter("ReactiveSequence") if len(e) and e[0].tag == "InState"]
    assert {g[0].get("state") for g in gates} == {"SEARCH", "SUSPECT", "APPROACH", "VERIFY",
                                                  "FINAL_APPROACH", "FAILOVER", "SUCCESS"}
    transitions = list(root.iter("Transition"))
    assert transitions and all(t.get("to") for t in transitions)


def test_tree_nodes_model_lists_every_leaf_with_its_params_as_ports(registry):
    root = ET.fromstring(_export(TREES / "examples" / "hello.yaml", registry))
    models = {m.get("ID"): m for m in root.find("TreeNodesModel")}
    for name in registry.names():
        if name in bm.LEAVES or name == "Placeholder":
            continue
        lt = registry.get(name)
        m = models[name]
        ports = {p.get("name"): p for p in m}
        assert set(ports) == set(lt.params), name
        for pname, spec in lt.params.items():
            assert ports[pname].get("type") == bm.type_name(spec)
            if spec.default is not None:
                assert ports[pname].get("default") == bm.format_value(spec.default, spec)
            assert (ports[pname].text or "").startswith(spec.description)
    assert models["AntiSpin"].tag == "Action" and models["Docked"].tag == "Condition"


@pytest.mark.parametrize("module", ["btcpp_model", "xmlwriter", "xmlread", "msgpack", "tree_yaml"])
def test_the_examples_in_the_docstrings_hold(module):
    import doctest
    import importlib
    failed, tried = doctest.testmod(importlib.import_module(f"consistnav_bt.interop.{module}"))
    assert tried and not failed


def test_values_convert_both_ways_exactly():
    specs = [bm.Param(float, 0.0, ""), bm.Param(int, 0, ""), bm.Param(bool, False, ""),
             bm.Param(str, "", ""), bm.Param(list, [], "", item=float), bm.Param(list, [], "", item=str),
             bm.Param(object, None, "")]
    values = [[0.1, 1e-07, 5.0, -3.25], [0, -7, 123456], [True, False], ["", "a b", "$x", "json:no"],
              [[1.5, 2.0], []], [["a", "b"], ["a;b"]], [0, "text", [1, "x"], {"k": 1}, None, True]]
    for spec, vs in zip(specs, values):
        for v in vs:
            assert bm.parse_value(bm.format_value(v, spec), spec) == v, (spec.type, v)


# -- mutated exports: refused by BT.CPP and by our importer, at the line ------------------------
MUTATIONS = {
    "misspelled_builtin_port": ('num_attempts="3"', 'num_attemps="3"', "unknown-port"),
    "decorator_with_two_children": ('<AlwaysFailure name="Failure"/>',
                                    '<AlwaysFailure name="Failure"/><AlwaysSuccess/>', "bad-structure"),
    "non_numeric_count": ('num_attempts="3"', 'num_attempts="three"', "port-type"),
}


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_mutated_export_is_refused_by_bt_cpp_and_by_our_importer_at_the_line(case, registry, tmp_path):
    oracle.require()
    old, new, code = MUTATIONS[case]
    xml = _export(TREES / "examples" / "decorators.yaml", registry)
    assert xml.count(old) == 1
    bad = xml.replace(old, new)
    line = next(i for i, text in enumerate(bad.splitlines(), 1) if new.split("/>")[0] in text)
    if case == "decorator_with_two_children":
        line -= 1  # the decorator's own line
    with pytest.raises(Exception) as refused:
        oracle.load(bad, oracle.Stubs()).tick_exactly_once()
    assert type(refused.value).__name__ == "RuntimeError"
    (tmp_path / "bad.xml").write_text(bad)
    with pytest.raises(TreeError) as ours:
        import_file(tmp_path / "bad.xml", tmp_path / "t.yaml", registry)
    errors = [d for d in ours.value.diagnostics if d.is_error]
    assert [(d.code, d.line) for d in errors] == [(code, line)]


# -- round trips ------------------------------------------------------------------------------
def _signature(ct) -> list:
    out = []
    for n in tree_nodes(ct.root):
        composite = isinstance(n, py_trees.composites.Composite)
        policy = type(n.policy).__name__ if isinstance(n, py_trees.composites.Parallel) else None
        out.append((n.name, getattr(n, "node_type", None), type(n).__name__, len(n.children),
                    getattr(n, "params", None), n.memory if composite and hasattr(n, "memory") else None, policy))
    return out


def _write(result):
    for f, text in result.files.items():
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)


@pytest.mark.parametrize("path", ROOTS, ids=_id)
def test_yaml_to_xml_to_yaml_compiles_to_the_same_structure_and_params(path, registry, tmp_path):
    ct = compile_file(path, registry=registry)
    (tmp_path / "t.xml").write_text(export_tree(ct, registry).xml())
    result = import_file(tmp_path / "t.xml", tmp_path / "t.yaml", registry)
    assert result.warnings == []
    _write(result)
    back = compile_file(tmp_path / "t.yaml", registry=registry)
    assert _signature(back) == _signature(ct)
    assert back.graph.edges == ct.graph.edges


BUILTINS_ONLY = """<?xml version="1.0"?>
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="main">
      <ReactiveFallback>
        <AlwaysFailure/>
        <Inverter><AlwaysFailure name="no"/></Inverter>
      </ReactiveFallback>
      <RetryUntilSuccessful num_attempts="2"><ForceSuccess><AlwaysFailure/></ForceSuccess></RetryUntilSuccessful>
      <Repeat num_cycles="2"><AlwaysSuccess/></Repeat>
      <Timeout msec="1500"><KeepRunningUntilFailure><AlwaysFailure/></KeepRunningUntilFailure></Timeout>
      <RunOnce then_skip="false"><ForceFailure><AlwaysSuccess/></ForceFailure></RunOnce>
      <SequenceWithMemory><AlwaysSuccess/><SubTree ID="Leg"/></SequenceWithMemory>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Leg">
    <Fallback name="leg"><AlwaysFailure/><AlwaysSuccess/></Fallback>
  </BehaviorTree>
</root>
"""


def _structure(xml: str) -> list:
    root = ET.fromstring(xml)
    trees = {t.get("ID"): t[0] for t in root.findall("BehaviorTree")}

    def walk(e):
        if e.tag == "SubTree":
            return walk(trees[e.get("ID")])
        ports = sorted((k, v) for k, v in e.attrib.items() if k[:1].isalpha() and k not in ("name", "ID"))
        return (e.tag, e.get("name", e.tag), ports, [walk(c) for c in e])
    main = root.get("main_tree_to_execute")
    return walk(trees[main])


def test_xml_of_builtins_to_yaml_to_xml_is_accepted_by_bt_cpp_and_keeps_the_tree(registry, tmp_path):
    oracle.require()
    (tmp_path / "in.xml").write_text(BUILTINS_ONLY)
    result = import_file(tmp_path / "in.xml", tmp_path / "t.yaml", registry)
    _write(result)
    ct = compile_file(tmp_path / "t.yaml", registry=registry)
    again = export_tree(ct, registry).xml()
    assert _structure(again) == _structure(BUILTINS_ONLY)      # the same nodes, names and ports
    assert oracle.run(again, 4)[1] == oracle.run(BUILTINS_ONLY, 4)[1]


# -- the command --------------------------------------------------------------------------------
def test_export_command_writes_the_file_or_stdout(tmp_path, capsys):
    out = tmp_path / "c.xml"
    assert main(["export", "consistnav.yaml", "--format", "btcpp", "-o", str(out)]) == 0
    root = ET.fromstring(out.read_text())
    assert root.get("BTCPP_format") == "4" and root.get("main_tree_to_execute") == "consistnav"
    assert main(["export", "examples/hello.yaml"]) == 0
    assert capsys.readouterr().out.startswith('<?xml version="1.0" encoding="UTF-8"?>')


def test_export_command_takes_set_overrides(tmp_path):
    out = tmp_path / "c.xml"
    assert main(["export", "consistnav.yaml", "-o", str(out), "--set", "r_stop=0.31"]) == 0
    stops = [e.get("r_stop") for e in ET.fromstring(out.read_text()).iter() if e.get("r_stop")]
    assert stops and set(stops) == {"0.31"}


def test_export_command_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nroot: Sucess\n")
    assert main(["export", str(bad), "-o", str(tmp_path / "x.xml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{bad}:3:7: error[unknown-node]")


def test_compile_text_of_new_keywords_exports_to_nav2_ids(registry):
    ct = compile_text("version: 1\nname: t\nroot:\n  pipeline_sequence:\n"
                      "    - rate_controller: {hz: 0.5, child: Success}\n"
                      "    - recovery: {number_of_retries: 3, children: [Failure, Success]}\n"
                      "    - round_robin: {wrap_around: true, children: [Success]}\n", registry=registry)
    root = ET.fromstring(export_tree(ct, registry).xml())
    tree = root.find("BehaviorTree")[0]
    assert tree.tag == "PipelineSequence"
    assert [(c.tag, {k: v for k, v in c.attrib.items() if k != "name"}) for c in tree] == [
        ("RateController", {"hz": "0.5"}), ("RecoveryNode", {"number_of_retries": "3"}),
        ("RoundRobin", {"wrap_around": "true"})]
    models = {m.get("ID"): m.tag for m in root.find("TreeNodesModel")}
    assert models["PipelineSequence"] == "Control" and models["RateController"] == "Decorator"
