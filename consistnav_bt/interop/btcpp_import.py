"""BT.CPP v3/v4 and Nav2 XML files as tree YAML (``consistnav-bt import FILE.xml -o tree.yaml``).

The file is read as BT.CPP reads it (:mod:`~consistnav_bt.interop.xmlread`: tinyxml2's stray
``&``), ``<include path>`` files with it (relative to the including file), and every
``<BehaviorTree>`` of every file is checked as BT.CPP's ``VerifyXML`` and node factory check
it: an unknown node name (``<inverter>``: names are case-sensitive), a decorator without
exactly one child, a control without children, a leaf with children, a port the node's
model does not have, a value its type cannot hold. What BT.CPP refuses is refused here, each
problem one line ``FILE:LINE:COL: error[CODE]: ...``, all of them at once. (BT.CPP's own
messages count lines in its re-printed copy of the file; ours are the lines of the file.)

The tree BT.CPP would run (``main_tree_to_execute``, or the only tree) becomes the output
file; every ``<BehaviorTree>`` it includes through ``<SubTree ID>`` becomes a subtree file in
``OUT_subtrees/`` (``tree.yaml`` -> ``tree_subtrees/<id>.yaml``). The mapping is the export's
read backwards (``docs/interop.md``), plus:

- ``SequenceWithMemory``, Nav2's ``PipelineSequence``, ``RecoveryNode``, ``RoundRobin`` and
  ``RateController`` -> the controls of :mod:`consistnav_bt.tree.controls`;
- a node this project has no equivalent for (``Parallel`` not written by our export,
  ``IfThenElse``, ``Switch3``, ``RunOnce then_skip="true"``, ``Delay``, scripts...) is
  ``no-equivalent``; with ``--placeholders`` the decorators among them (and Nav2's
  ``GoalUpdater``, ``DistanceController``, ``SpeedController``, ``GoalUpdatedController``,
  ``PathLongerOnApproach``, ``SingleTrigger``) become ``placeholder_decorator`` (status passed
  through), and leaves ``Placeholder`` leaves;
- a leaf type that is neither BT.CPP's nor ours is ``unknown-node``, unless ``--leaf-map``
  maps it to one of our leaves or ``--placeholders`` makes it a ``Placeholder`` (its ports kept);
- ``<SubTree ID="X" goal="{goal}" tries="3"/>``: the ports become the subtree's params
  (``subtree: {ref: x, params: {goal: goal, tries: 3}}``, with ``$tries`` where the subtree
  reads ``{tries}``). A ``{key}`` on a port of one of our leaves that takes a blackboard key
  (``variable_name``, ``key``) becomes that key's name; anywhere else BT.CPP's blackboard has
  no equivalent here, and each such port is listed as a ``warning[unsupported-port]`` with
  its place.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from consistnav_bt.behaviour import Param
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.xmlread import XElem, XmlError, parse
from consistnav_bt.tree.compiler import DECORATORS
from consistnav_bt.tree.diagnostics import Diagnostic, Diagnostics, TreeError, did_you_mean
from consistnav_bt.tree.registry import Registry, display_path
from consistnav_bt.tree.source import Map, Scalar, parse as parse_yaml

_EXPLICIT = ("Action", "Condition", "Control", "Decorator", "SubTree")
#: Nodes nested deeper than this are refused: each level is three levels of tree YAML, and
#: the tree reader stops at 100 (consistnav_bt.yaml_source.MAX_DEPTH).
MAX_TREE_DEPTH = 32
#: BT.CPP 3 names that version 4 renamed.
V3_ALIASES = {"SequenceStar": "SequenceWithMemory", "RetryUntilSuccesful": "RetryUntilSuccessful",
              "SubTreePlus": "SubTree"}
_PRE_POST = ("_failureIf", "_successIf", "_skipIf", "_while", "_onHalted", "_onFailure",
             "_onSuccess", "_post")
#: Our standard leaves' params that name a blackboard key.
KEY_PARAMS = ("variable_name", "key")
_SEQ = {"Sequence": ("sequence", True), "ReactiveSequence": ("sequence", False),
        "Fallback": ("selector", True), "ReactiveFallback": ("selector", False)}
_DECORATOR_KW = {v: k for k, v in bm.DECORATORS.items()}
_DEFAULT_NAMES = {"sequence": "Sequence", "selector": "Selector", "parallel": "Parallel",
                  "sequence_with_memory": "SequenceWithMemory", "pipeline_sequence": "PipelineSequence",
                  "recovery": "RecoveryNode", "round_robin": "RoundRobin"}


class Ref(str):
    """A reference to a tree param: written ``$name``."""


class FlowMap(dict):
    """A mapping written in flow style (a leaf's params)."""


@dataclass
class Doc:
    """One read XML file."""

    file: str
    path: Path
    root: XElem
    version: int
    trees: list[tuple[str, XElem]] = field(default_factory=list)


@dataclass
class _Include:
    """A ``subtree:`` node waiting for its params (known once every tree is read)."""

    node: dict
    target: str
    ports: dict[str, str]
    elem: XElem
    autoremap: bool
    parent: str


@dataclass
class ImportResult:
    """What an import produced: YAML text by output path (the main tree first) and warnings."""

    main: str
    files: dict[Path, str]
    warnings: list[Diagnostic]


def read_leaf_map(path: str | os.PathLike, registry: Registry) -> dict[str, dict]:
    """A ``--leaf-map`` file: ``BTCPP_TYPE: OurLeaf`` or ``BTCPP_TYPE: {leaf, params, ports}``."""
    shown = display_path(path)
    diags = Diagnostics()
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise TreeError([Diagnostic(shown, 0, 0, "leaf-map", f"cannot read the leaf map: "
                                                             f"{exc.strerror or exc}")]) from None
    doc = parse_yaml(text, shown, diags)
    out: dict[str, dict] = {}
    if diags.has_errors:
        raise TreeError(list(diags))
    if not isinstance(doc, Map):
        raise TreeError([Diagnostic(shown, 1, 1, "leaf-map", "a leaf map is a mapping of BT.CPP "
                                                             "node type -> our leaf type")])
    for k, v in doc.pairs:
        entry = {"leaf": None, "params": {}, "ports": {}, "at": (shown, k.line, k.col)}
        if isinstance(v, Scalar) and isinstance(v.value, str):
            entry["leaf"], at = v.value, v
        elif isinstance(v, Map) and isinstance(v.get("leaf"), Scalar):
            extra = [kk for kk, _ in v.pairs if kk.value not in ("leaf", "params", "ports")]
            for kk in extra:
                diags.add(shown, kk.line, kk.col, "leaf-map",
                          f"{k.value}: unknown key '{kk.value}'; an entry takes leaf, params, ports")
            at = v.get("leaf")
            entry["leaf"] = at.value
            for part in ("params", "ports"):
                sub = v.get(part)
                if isinstance(sub, Map):
                    entry[part] = {kk.value: vv.plain() for kk, vv in sub.pairs}
                elif sub is not None:
                    diags.add(shown, sub.line, sub.col, "leaf-map", f"{k.value}.{part} is a mapping")
        else:
            diags.add(shown, v.line if v is not None else k.line, v.col if v is not None else k.col,
                      "leaf-map", f"{k.value}: expected our leaf type, or {{leaf: Type, params: "
                                  f"{{...}}, ports: {{btcpp_port: our_param}}}}")
            continue
        lt = registry.get(entry["leaf"])
        if lt is None:
            diags.add(shown, at.line, at.col, "leaf-map", f"{k.value}: no leaf named "
                      f"'{entry['leaf']}'{did_you_mean(str(entry['leaf']), registry.names())}")
            continue
        for pname in list(entry["params"]) + [p for p in entry["ports"].values() if p is not None]:
            if pname not in lt.params:
                diags.add(shown, at.line, at.col, "leaf-map", f"{k.value}: {lt.name} has no param "
                          f"'{pname}'{did_you_mean(str(pname), lt.params)}")
        out[str(k.value)] = entry
    if diags.has_errors:
        raise TreeError(list(diags))
    return out


def read_models(path: str | os.PathLike) -> list[bm.Model]:
    """The node models of a ``--model`` XML file (a ``<TreeNodesModel>``, as Nav2 ships one)."""
    shown = display_path(path)
    try:
        root = parse(Path(path).read_text(encoding="utf-8-sig"), shown)
    except OSError as exc:
        raise TreeError([Diagnostic(shown, 0, 0, "file-not-found", f"cannot read the model file: "
                                                                   f"{exc.strerror or exc}")]) from None
    except XmlError as exc:
        raise TreeError([Diagnostic(exc.file, exc.line, exc.col, exc.code, exc.message)]) from None
    return [m for tnm in _iter(root, "TreeNodesModel") for m in _models_of(tnm)]


def _iter(e: XElem, tag: str):
    if e.tag == tag:
        yield e
    for c in e.children:
        yield from _iter(c, tag)


def _models_of(tnm: XElem) -> list[bm.Model]:
    out = []
    for m in tnm.children:
        if m.tag not in bm.KINDS or "ID" not in m.attrs:
            continue
        ports = []
        for p in m.children:
            direction = {"input_port": "input", "output_port": "output", "inout_port": "inout",
                         "bidirectional_port": "inout"}.get(p.tag)
            if direction and "name" in p.attrs:
                ports.append(bm.Port(p.attrs["name"], direction, p.attrs.get("type"), p.attrs.get("default")))
        out.append(bm.Model(m.attrs["ID"], m.tag, tuple(ports), origin=f"{m.file}:{m.line}"))
    return out


def snake(name: str) -> str:
    """A BT.CPP ID as one of our tree names (``NavigateToPose`` -> ``navigate_to_pose``)."""
    s = re.sub(r"(?<=[a-z0-9])(?=[A-Z])|(?<=[A-Z])(?=[A-Z][a-z])", "_", name).lower()
    s = re.sub(r"[^a-z0-9]+", "_", s).strip("_")
    return s if s and s[0].isalpha() else f"t_{s}" if s else "tree"


class Importer:
    """One import run: read, check and convert (see the module docstring)."""

    def __init__(self, registry: Registry, leaf_map: dict[str, dict] | None = None,
                 placeholders: bool = False, models: list[bm.Model] | None = None,
                 main: str | None = None):
        self.registry = registry
        self.leaf_map = leaf_map or {}
        self.placeholders = placeholders
        self.extra_models = models or []
        self.diags = Diagnostics()
        self.docs: list[Doc] = []
        self.loaded: dict[Path, Doc] = {}
        self.trees: dict[str, tuple[Doc, XElem]] = {}
        self.models = bm.ModelSet()
        self.includes: list[_Include] = []
        self.params: dict[str, dict[str, list]] = {}     # tree -> param -> [use specs]
        self.remapped: dict[str, set[str]] = {}            # tree -> port names some SubTree remaps
        self.autoremapped: set[str] = set()
        self.converted: dict[str, Any] = {}
        self.current = ""
        self.main = main
        self.depth = 0
        self.too_deep = False
        self.defaults: dict[str, dict[str, Any]] = {}

    # -- run ------------------------------------------------------------------------------------
    def run(self, path: str | os.PathLike, out: str | os.PathLike) -> ImportResult:
        first = self._load(Path(path), display_path(path), None, [])
        if first is None or self.diags.has_errors:
            raise TreeError(self._sorted())
        for m in self.extra_models:
            self.models.add(m)
        main = self._main(first)
        self._scan_subtrees()
        for tid, (doc, bt_elem) in self.trees.items():   # every tree: BT.CPP verifies them all
            self.current = tid
            self.params.setdefault(tid, {})
            self.converted[tid] = self._node(bt_elem.children[0], doc) if bt_elem.children else None
            for gate in _gates(self.converted[tid]):
                self._err(gate.elem, "bad-structure", "InState (the gate of an exported state: branch) "
                                                      "must be the first child of a ReactiveSequence")
        if self.diags.has_errors or main is None:
            raise TreeError(self._sorted())
        reach = self._reachable(main)
        self._finish_includes()
        if self.diags.has_errors:
            raise TreeError(self._sorted())
        files = self._files(main, reach, Path(out))
        return ImportResult(main, files, [d for d in self._sorted() if not d.is_error])

    def _sorted(self) -> list[Diagnostic]:
        return sorted(self.diags, key=lambda d: (d.file, d.line, d.col))

    def _err(self, e: XElem, code: str, message: str, attr: str | None = None, warning=False) -> None:
        line, col = e.where(attr)
        self.diags.add(e.file, line, col, code, message, "warning" if warning else "error")

    # -- files ------------------------------------------------------------------------------------
    def _load(self, path: Path, shown: str, at: XElem | None, chain: list[Path]) -> Doc | None:
        key = path.resolve()
        if key in chain:
            names = " -> ".join(display_path(p) for p in chain + [key])
            self._err(at, "include", f"files include each other: {names}", "path")
            return None
        if key in self.loaded:
            return self.loaded[key]
        try:
            text = path.read_bytes().decode("utf-8-sig")
        except FileNotFoundError:
            if at is None:
                self.diags.add(shown, 0, 0, "file-not-found", f"no such file: {path}")
            else:
                self._err(at, "include", f"<include path> names no file: {path}", "path")
            return None
        except (OSError, UnicodeDecodeError) as exc:
            where = (at.file, *at.where("path")) if at is not None else (shown, 0, 0)
            self.diags.add(*where, "file-not-found", f"cannot read {path}: "
                           f"{getattr(exc, 'strerror', None) or 'not UTF-8 text'}")
            return None
        try:
            root = parse(text, shown)
        except XmlError as exc:
            self.diags.add(exc.file, exc.line, exc.col, exc.code, exc.message)
            return None
        if root.tag != "root":
            self._err(root, "btcpp-structure", f"the XML must have a root element called <root>, "
                                               f"not <{root.tag}>")
            return None
        fmt = root.attrs.get("BTCPP_format")
        if fmt is None:
            self._err(root, "btcpp-format", "no BTCPP_format attribute on <root>: read as version 4, "
                                            "with version 3's names accepted; add BTCPP_format=\"4\"",
                      warning=True)
            version = 3
        elif fmt in ("3", "4"):
            version = int(fmt)
        else:
            self._err(root, "btcpp-format", f"BTCPP_format={fmt!r}: this reads versions 3 and 4",
                      "BTCPP_format")
            return None
        doc = Doc(shown, key, root, version)
        self.loaded[key] = doc
        self.docs.append(doc)
        for inc in [c for c in root.children if c.tag == "include"]:
            rel = inc.attrs.get("path")
            if rel is None:
                self._err(inc, "include", "<include> without a path attribute")
                continue
            if "ros_pkg" in inc.attrs:
                self._err(inc, "include", "<include ros_pkg> needs ROS (BT.CPP built without it "
                                          "refuses it too); give a path relative to this file", "ros_pkg")
                continue
            target = Path(rel) if Path(rel).is_absolute() else path.parent / rel
            self._load(target, display_path(target), inc, chain + [key])
        tnms = [c for c in root.children if c.tag == "TreeNodesModel"]
        if len(tnms) > 1:
            self._err(tnms[1], "btcpp-structure", "only one <TreeNodesModel> is allowed in a file")
        for tnm in tnms[:1]:
            for m in _models_of(tnm):
                self.models.add(m)
        bts = [c for c in root.children if c.tag == "BehaviorTree"]
        count = len(root.children)
        for i, bt_elem in enumerate(bts):
            tid = bt_elem.attrs.get("ID")
            if tid is None:
                if count > 1:
                    self._err(bt_elem, "btcpp-structure", "<BehaviorTree> needs an ID when the file "
                                                          "holds more than one element")
                    continue
                tid = f"BehaviorTree_{i}"
            if tid in self.trees:
                other = self.trees[tid][1]
                self._err(bt_elem, "btcpp-structure", f"a second <BehaviorTree ID=\"{tid}\"> (the first is "
                                                      f"at {other.file}:{other.line}); BT.CPP would keep "
                                                      f"only the last one read", "ID")
                continue
            if len(bt_elem.children) != 1:
                self._err(bt_elem, "btcpp-structure", f"<BehaviorTree ID=\"{tid}\"> must have exactly "
                                                      f"one child, not {len(bt_elem.children)}")
            doc.trees.append((tid, bt_elem))
            self.trees[tid] = (doc, bt_elem)
        return doc

    def _main(self, first: Doc) -> str | None:
        if self.main is not None:
            if self.main not in self.trees:
                self.diags.add("<command line>", 0, 0, "main-tree", f"--main {self.main}: no such "
                               f"<BehaviorTree>{did_you_mean(self.main, self.trees)} (trees: "
                               f"{', '.join(self.trees) or 'none'})")
                return None
            return self.main
        name = first.root.attrs.get("main_tree_to_execute")
        if name is not None:
            if name not in self.trees:
                self._err(first.root, "main-tree", f"main_tree_to_execute=\"{name}\" names no "
                          f"<BehaviorTree>{did_you_mean(name, self.trees)} (trees: "
                          f"{', '.join(self.trees) or 'none'})", "main_tree_to_execute")
                return None
            return name
        if len(self.trees) == 1:
            return next(iter(self.trees))
        if not self.trees:
            self._err(first.root, "main-tree", "no <BehaviorTree> in this file or its includes (a file "
                                               "of node models only? give it with --model)")
            return None
        self._err(first.root, "main-tree", f"{len(self.trees)} trees ({', '.join(self.trees) or 'none'}) "
                                           f"and no main_tree_to_execute on <root>: BT.CPP cannot tell "
                                           f"which to run; add main_tree_to_execute=\"ID\" (or pass --main ID)")
        return None

    def _scan_subtrees(self) -> None:
        for tid, (_doc, bt_elem) in self.trees.items():
            for e in _iter(bt_elem, "SubTree"):
                target = e.attrs.get("ID")
                if target is None:
                    continue
                names = {k for k in e.attrs if k[:1].isalpha() and k not in ("ID", "name")}
                self.remapped.setdefault(target, set()).update(names)
                if _truthy(e.attrs.get("_autoremap")) or _truthy(e.attrs.get("__shared_blackboard")):
                    self.autoremapped.add(target)
        for m in self.models.models.values():
            if m.kind == "SubTree":
                self.remapped.setdefault(m.id, set()).update(m.port_names)

    def _reachable(self, main: str) -> list[str]:
        out, todo = [], [main]
        while todo:
            t = todo.pop(0)
            if t in out:
                continue
            out.append(t)
            todo += [inc.target for inc in self.includes if inc.parent == t]
        return out

    # -- nodes ------------------------------------------------------------------------------------
    def _type(self, e: XElem, doc: Doc) -> str | None:
        if e.tag in _EXPLICIT:
            if "ID" not in e.attrs:
                self._err(e, "btcpp-structure", f"the tag <{e.tag}> must have the attribute [ID]")
                return None
            t = e.attrs["ID"]
        else:
            if "ID" in e.attrs:
                self._err(e, "btcpp-structure", f"attribute [ID] is not allowed in <{e.tag}>", "ID")
                return None
            t = e.tag
        if doc.version == 3:
            t = V3_ALIASES.get(t, t)
        return t

    def _node(self, e: XElem, doc: Doc) -> Any:
        self.depth += 1
        try:
            if self.depth > MAX_TREE_DEPTH:
                if not self.too_deep:
                    self._err(e, "xml-too-large", f"nodes nested deeper than {MAX_TREE_DEPTH} levels "
                                                  f"(the tree YAML would pass the tree reader's bound)")
                self.too_deep = True
                return None
            return self._node_of(e, doc)
        finally:
            self.depth -= 1

    def _node_of(self, e: XElem, doc: Doc) -> Any:
        if e.tag == "SubTree" or (e.tag == "SubTreePlus" and doc.version == 3):
            return self._subtree(e)
        t = self._type(e, doc)
        if t is None:
            return None
        if any(k in e.attrs for k in _PRE_POST) and not self._ours_parallel_child(e):
            attr = next(k for k in _PRE_POST if k in e.attrs)
            if self.placeholders:
                self._err(e, "unsupported-port", f"{attr} (a BT.CPP script condition) has no "
                                                 f"equivalent here and is dropped", attr, warning=True)
            else:
                self._err(e, "no-equivalent", f"{attr}: BT.CPP's scripted pre/post conditions have no "
                                              f"equivalent here (--placeholders drops them)", attr)
                return None
        if t == "Sequence" and e.attrs.get("_parallel") in ("success_on_all", "success_on_one"):
            parallel = self._parallel(e, doc)
            if parallel is not _NOT_OURS:
                return parallel
        builtin = bm.builtins().get(t)
        if builtin is not None:
            return self._builtin(e, t, builtin, doc)
        if t in bm.CUSTOM or t in bm.NAV2_CONTROLS:
            return self._ours(e, t, doc)
        if t in self.leaf_map:
            return self._mapped(e, t)
        lt = self.registry.get(t)
        if lt is not None and t != "Placeholder":
            return self._our_leaf(e, t, lt)
        return self._unknown(e, t, doc)

    def _name(self, e: XElem, t: str, default: str) -> dict:
        name = e.attrs.get("name", t)
        return {} if name == default else {"name": name}

    def _ports(self, e: XElem) -> dict[str, str]:
        return {k: v for k, v in e.attrs.items() if k[:1].isalpha() and k not in ("name", "ID")}

    def _check_ports(self, e: XElem, t: str, model: bm.Model, allowed_extra=()) -> bool:
        ok = True
        for k, v in self._ports(e).items():
            if k in allowed_extra:
                continue
            port = model.port(k)
            if port is None:
                names = model.port_names
                self._err(e, "unknown-port", f"{t} has no port '{k}'{did_you_mean(k, names)} "
                          f"(its ports: {', '.join(names) or 'none'})", k)
                ok = False
                continue
            why = bm.check_port_text(v, port.type)
            if why:
                self._err(e, "port-type", f"{t}.{k}: {why}", k)
                ok = False
        return ok

    def _children(self, e: XElem, doc: Doc, t: str, kind: str) -> list | None:
        n = len(e.children)
        if kind == "Decorator" and n != 1:
            self._err(e, "bad-structure", f"the decorator {t} must have exactly 1 child, not {n}")
            return None
        if kind == "Control" and n == 0:
            self._err(e, "bad-structure", f"the control {t} must have 1 or more children")
            return None
        if kind in ("Action", "Condition") and n:
            self._err(e, "bad-structure", f"{t} is a leaf ({kind}): it must not have any child")
            return None
        kids = [self._node(c, doc) for c in e.children]
        return None if any(k is None for k in kids) else kids

    def _setting(self, e: XElem, port: str, spec: Param, what: str) -> Any:
        """A decorator or control setting from a port: a literal, or ``$p`` for a tree param."""
        text = e.attrs[port]
        if bm.is_blackboard_ref(text):
            key = text[1:-1]
            if key in self._tree_params():
                self.params[self.current].setdefault(key, []).append(("param", spec, e, port))
                return Ref(key)
            self._err(e, "no-equivalent", f"{what}: {text} reads BT.CPP's blackboard at run time; "
                                          f"a setting here is a number (or a param of the subtree)", port)
            return None
        try:
            return spec.convert(bm.parse_value(text, spec))
        except ValueError as exc:
            self._err(e, "port-type", f"{what}: {exc}", port)
            return None

    def _tree_params(self) -> set[str]:
        return self.remapped.get(self.current, set()) if self.current else set()

    def _builtin(self, e: XElem, t: str, model: bm.Model, doc: Doc) -> Any:
        ok = self._check_ports(e, t, model)
        kind = model.kind
        kids = self._children(e, doc, t, kind)
        if kids is None or not ok:
            return None
        if t in _SEQ:
            kw, memory = _SEQ[t]
            if t == "ReactiveSequence" and kids and _is_gate(kids[0]):
                return self._state(e, kids)
            body = {**self._name(e, t, _DEFAULT_NAMES[kw]), "memory": memory, "children": kids}
            return {kw: body}
        if t == "SequenceWithMemory":
            return {"sequence_with_memory": {**self._name(e, t, "SequenceWithMemory"), "children": kids}}
        if t in ("AlwaysSuccess", "AlwaysFailure"):
            leaf = "Success" if t == "AlwaysSuccess" else "Failure"
            return _leaf(leaf, self._name(e, t, leaf))
        if t in _DECORATOR_KW or t == "RunOnce":
            return self._decorator(e, t, kids[0])
        return self._no_equivalent(e, t, kind, kids)

    def _decorator(self, e: XElem, t: str, child: Any) -> Any:
        settings: dict[str, Any] = {}
        if t == "RunOnce":
            skip = e.attrs.get("then_skip", "true")
            if bm.is_blackboard_ref(skip) or bm.parse_value(skip, Param(bool, True, "")):
                return self._no_equivalent(e, t, "Decorator", [child],
                                           why="RunOnce then_skip=\"true\" (its default) returns SKIPPED "
                                               "after the first run, a status py_trees does not have; "
                                               "then_skip=\"false\" is one_shot")
            kw = "one_shot"
        else:
            kw = _DECORATOR_KW[t]
            port = {"retry": "num_attempts", "repeat": "num_cycles", "timeout": "msec", "rate_controller": "hz"}.get(kw)
            if port is not None:
                if port not in e.attrs:
                    if kw == "rate_controller":
                        port = None
                    else:
                        self._err(e, "missing-port", f"{t} needs its port {port}")
                        return None
            if port is not None:
                spec = {"retry": Param(int, 1, "", range=(1, None)), "repeat": Param(int, 1, "", range=(-1, None)),
                        "timeout": Param(int, 0, "", range=(0, None)), "rate_controller": Param(float, 10.0, "")}[kw]
                value = self._setting(e, port, spec, f"{t}.{port}")
                if value is None:
                    return None
                if isinstance(value, Ref):
                    settings[{"retry": "num_failures", "repeat": "num_success", "timeout": "duration",
                              "rate_controller": "hz"}[kw]] = value
                elif kw == "retry" and value < 1:
                    return self._no_equivalent(e, t, "Decorator", [child], why="num_attempts=-1 (retry "
                                               "for ever) has no equivalent: retry counts its failures")
                elif kw == "repeat" and value == 0:
                    return self._no_equivalent(e, t, "Decorator", [child], why="num_cycles=0 never ticks "
                                               "its child; repeat needs a count >= 1 or -1")
                else:
                    settings[{"retry": "num_failures", "repeat": "num_success", "timeout": "duration",
                              "rate_controller": "hz"}[kw]] = value / 1000.0 if kw == "timeout" else value
        default = DECORATORS[kw].cls.__name__
        return {kw: {**self._name(e, t, default), **settings, "child": child}}

    def _state(self, e: XElem, kids: list) -> Any:
        gate = kids[0]["InState"]
        state = gate["state"]
        rest = kids[1:]
        if not rest:
            self._err(e, "bad-structure", "a state branch (ReactiveSequence led by InState) needs a "
                                          "child after its InState")
            return None
        return {"state": {"is": state, **self._name(e, "ReactiveSequence", state), "children": rest}}

    def _ours(self, e: XElem, t: str, doc: Doc) -> Any:
        """Our export's custom nodes, and Nav2's controls and RateController."""
        model = self.models.get(t) or bm.CUSTOM.get(t)
        kind = model.kind if model is not None else "Control"
        if model is not None and not self._check_ports(e, t, model):
            return None
        kids = self._children(e, doc, t, kind)
        if kids is None:
            return None
        if t == "InState":
            return _Gate({"InState": {"state": e.attrs.get("state", "SEARCH")}}, elem=e)
        if t == "Transition":
            to, reason = e.attrs.get("to"), e.attrs.get("reason", "transition")
            name = e.attrs.get("name", f"to {to}")
            body = {"to": to} if reason == "transition" else {"to": to, "reason": reason}
            if name != f"to {to}":
                body["name"] = name
            return {"transition": body if len(body) > 1 else to}
        if t in ("FailureIsRunning", "RunningIsFailure", "RunningIsSuccess", "RateController"):
            return self._decorator(e, t, kids[0])
        if t == "OneShotOnSuccess":
            return {"one_shot": {**self._name(e, t, "OneShot"), "policy": "on_successful_completion",
                                 "child": kids[0]}}
        kw = bm.NAV2_CONTROLS.get(t)
        if kw is None:
            return self._no_equivalent(e, t, "Control", kids)
        body = {**self._name(e, t, _DEFAULT_NAMES[kw])}
        if kw == "recovery":
            if len(kids) != 2:
                self._err(e, "bad-structure", f"RecoveryNode takes exactly 2 children, not {len(kids)}")
                return None
            if "number_of_retries" in e.attrs:
                v = self._setting(e, "number_of_retries", Param(int, 1, "", range=(0, None)), "RecoveryNode.number_of_retries")
                if v is None:
                    return None
                body["number_of_retries"] = v
        if kw == "round_robin" and "wrap_around" in e.attrs:
            v = self._setting(e, "wrap_around", Param(bool, False, ""), "RoundRobin.wrap_around")
            if v is None:
                return None
            body["wrap_around"] = v
        body["children"] = kids
        return {kw: body}

    def _no_equivalent(self, e: XElem, t: str, kind: str, kids: list, why: str = "") -> Any:
        why = why or f"BT.CPP's {t} has no equivalent in this project"
        if self.placeholders and kind == "Decorator":
            return self._placeholder_decorator(e, t, kids[0])
        if self.placeholders and kind in ("Action", "Condition"):
            return self._placeholder(e, t, kind)
        hint = " (--placeholders makes it a pass-through placeholder)" if kind == "Decorator" else \
            " (--placeholders makes it a Placeholder leaf)" if kind in ("Action", "Condition") else ""
        self._err(e, "no-equivalent", f"{why}{hint}")
        return None

    def _placeholder_decorator(self, e: XElem, t: str, child: Any) -> Any:
        ports = self._ports(e)
        self._unsupported(e, t, ports)
        body = {**self._name(e, t, "PlaceholderDecorator"), "type": t}
        if ports:
            body["ports"] = FlowMap(ports)
        body["child"] = child
        return {"placeholder_decorator": body}

    def _placeholder(self, e: XElem, t: str, kind: str) -> Any:
        ports = self._ports(e)
        self._unsupported(e, t, ports)
        params: dict[str, Any] = {"name": e.attrs.get("name", t), "type": t}
        if kind == "Condition":
            params["kind"] = "Condition"
        status = e.attrs.get("_status")
        if status in ("FAILURE", "RUNNING"):
            params["status"] = status
        if e.attrs.get("_sequence"):
            params["sequence"] = [s for s in e.attrs["_sequence"].split(";") if s]
        if ports:
            params["ports"] = dict(ports)
        return {"Placeholder": FlowMap(params)}

    def _unsupported(self, e: XElem, t: str, ports: dict[str, str]) -> None:
        for k, v in ports.items():
            if bm.is_blackboard_ref(v):
                self._err(e, "unsupported-port", f"{t}.{k}=\"{v}\": BT.CPP blackboard port kept as text "
                                                 f"(the placeholder does not read it)", k, warning=True)

    def _unknown(self, e: XElem, t: str, doc: Doc) -> Any:
        model = self.models.get(t)
        if t in self.trees and not e.children:
            other = self.trees[t][1]
            self._err(e, "unknown-node", f"<{t}/> names a <BehaviorTree> ({other.file}:{other.line}), "
                                         f"not a node; version 4 includes a tree as <SubTree ID=\"{t}\"/>")
            return None
        kind = model.kind if model is not None else ("Decorator" if t in bm.NAV2_DECORATORS
                                                      else "Action" if not e.children else None)
        if kind is None:
            pool = list(bm.builtins()) + list(bm.CUSTOM) + list(self.models.models) + self.registry.names()
            self._err(e, "unknown-node", f"BT.CPP knows no node '{t}' (names are case-sensitive)"
                                         f"{did_you_mean(t, pool)}")
            return None
        if model is not None and not self._check_ports(e, t, model):
            return None
        kids = self._children(e, doc, t, kind)
        if kids is None:
            return None
        if kind == "Control":
            return self._no_equivalent(e, t, kind, kids)
        if self.placeholders:
            if kind == "Decorator":
                return self._placeholder_decorator(e, t, kids[0])
            return self._placeholder(e, t, kind if kind in ("Action", "Condition") else "Action")
        hint = "; map it with --leaf-map MAP.yaml or import with --placeholders"
        self._err(e, "unknown-node", f"no leaf named '{t}' here{did_you_mean(t, self.registry.names())}"
                                     f"{hint}" if kind != "Decorator" else
                  f"Nav2's decorator {t} has no equivalent here (--placeholders makes it a "
                  f"pass-through placeholder)")
        return None

    def _our_leaf(self, e: XElem, t: str, lt) -> Any:
        kids = self._children(e, None, t, "Action")  # a leaf: refused if it has children
        if kids is None:
            return None
        params = FlowMap(self._name(e, t, t))
        ok = True
        for k, v in self._ports(e).items():
            spec = lt.params.get(k)
            if spec is None:
                self._err(e, "unknown-port", f"{t} has no param '{k}'{did_you_mean(k, lt.params)} "
                                             f"(it takes {', '.join(lt.params) or 'no params'})", k)
                ok = False
                continue
            value = self._value(e, t, k, v, spec, key_param=lt.cls is None and k in KEY_PARAMS)
            if value is _SKIP:
                continue
            if value is None:
                ok = False
                continue
            params[k] = value
        if not ok:
            return None
        return _leaf(t, params)

    def _mapped(self, e: XElem, t: str) -> Any:
        entry = self.leaf_map[t]
        lt = self.registry.get(entry["leaf"])
        model = self.models.get(t)
        if model is not None and not self._check_ports(e, t, model):
            return None
        kids = self._children(e, None, t, "Action")
        if kids is None:
            return None
        params = FlowMap({"name": e.attrs.get("name", t)})
        params.update(entry["params"])
        for k, v in self._ports(e).items():
            target = entry["ports"].get(k, k if k in lt.params else None)
            if target is None:
                if bm.is_blackboard_ref(v):
                    self._err(e, "unsupported-port", f"{t}.{k}=\"{v}\": no param of {lt.name} takes it "
                                                     f"(map it under ports: in the leaf map)", k, warning=True)
                continue
            value = self._value(e, t, k, v, lt.params[target],
                                key_param=lt.cls is None and target in KEY_PARAMS)
            if value is None:
                return None
            if value is not _SKIP:
                params[target] = value
        if params.get("name") == lt.name:
            params.pop("name")
        return _leaf(lt.name, params)

    def _value(self, e: XElem, t: str, port: str, text: str, spec: Param, key_param: bool) -> Any:
        if bm.is_blackboard_ref(text):
            key = text[1:-1]
            if key in self._tree_params():
                self.params[self.current].setdefault(key, []).append(("key" if key_param else "param", spec, e, port))
                return Ref(key)
            if key_param:
                return key
            self._err(e, "unsupported-port", f"{t}.{port}=\"{text}\": a BT.CPP blackboard port where "
                                             f"{t} takes a value; the param keeps its default", port, warning=True)
            return _SKIP
        try:
            return spec.convert(bm.parse_value(text, spec))
        except ValueError as exc:
            self._err(e, "port-type", f"{t}.{port}: {exc}", port)
            return None

    # -- parallel (as our export writes it) ------------------------------------------------------
    def _ours_parallel_child(self, e: XElem) -> bool:
        keys = {k for k in e.attrs if k in _PRE_POST}
        return keys <= {"_onFailure", "_onSuccess"} and all(
            re.fullmatch(r"par[0-9]+_(failed|succeeded):=true", e.attrs[k]) for k in keys)

    def _parallel(self, e: XElem, doc: Doc) -> Any:
        policy = e.attrs["_parallel"]
        if len(e.children) != 2 or e.children[1].tag != "Parallel" or e.children[0].tag != "Script":
            return _NOT_OURS
        chain = ("Inverter", "KeepRunningUntilFailure", "Inverter") if policy == "success_on_all" \
            else ("KeepRunningUntilFailure", "ForceSuccess")
        inner = []
        for w in e.children[1].children[:-1]:
            cur = w
            for tag in chain:
                if cur.tag != tag or len(cur.children) != 1:
                    return _NOT_OURS
                cur = cur.children[0]
            inner.append(cur)
        kids = [self._node(c, doc) for c in inner]
        if not kids:
            return _NOT_OURS
        if any(k is None for k in kids):
            return None  # reported where it is
        name = e.attrs.get("name", "Sequence")
        return {"parallel": {**({} if name == "Parallel" else {"name": name}),
                             **({} if policy == "success_on_all" else {"policy": policy}),
                             "children": kids}}

    # -- subtrees -------------------------------------------------------------------------------
    def _subtree(self, e: XElem) -> Any:
        target = e.attrs.get("ID")
        if e.children:
            self._err(e, "bad-structure", f"<SubTree ID=\"{target}\"> must not have any child")
            return None
        if target not in self.trees:
            self._err(e, "subtree-not-found", f"no <BehaviorTree ID=\"{target}\"> in this file or its "
                                              f"includes{did_you_mean(str(target), self.trees)}", "ID")
            return None
        if target == self.current:
            self._err(e, "subtree-cycle", f"<SubTree ID=\"{target}\"> inside tree {target} itself", "ID")
            return None
        node: dict = {"subtree": snake(target)}
        autoremap = _truthy(e.attrs.get("_autoremap")) or _truthy(e.attrs.get("__shared_blackboard"))
        self.includes.append(_Include(node, target, self._ports(e), e, autoremap, self.current))
        return node

    def _finish_includes(self) -> None:
        """Give each ``subtree:`` node its params, typed by how the subtree uses them, and
        refuse subtrees that include each other."""
        for inc in self.includes:
            if self._cycle(inc.target, inc.parent):
                self._err(inc.elem, "subtree-cycle", f"trees include each other: {inc.parent} -> "
                                                     f"{inc.target} -> ... -> {inc.parent}", "ID")
        if self.diags.has_errors:
            return
        for inc in self.includes:
            uses = self.params.get(inc.target, {})
            values = {}
            ports = dict(inc.ports)
            if inc.autoremap:
                for p in uses:
                    ports.setdefault(p, "{" + p + "}")
            for p, text in ports.items():
                if p not in uses:
                    continue  # the subtree does not read it (a placeholder's port, say)
                kind, spec, _e, _port = uses[p][0]
                value = self._include_value(inc, p, text, kind, spec)
                if value is _SKIP:
                    continue
                if value is None:
                    continue
                values[p] = value
                self.defaults.setdefault(inc.target, {}).setdefault(p, value)
            if values:
                inc.node["subtree"] = {"ref": snake(inc.target), "params": dict(values)}
        for tid, uses in self.params.items():
            for p, (kind, spec, _e, _port) in ((p, u[0]) for p, u in uses.items()):
                d = self.defaults.setdefault(tid, {})
                if p not in d or isinstance(d[p], Ref):
                    model = self.models.get(tid)
                    port = model.port(p) if model is not None else None
                    if port is not None and port.default is not None and not bm.is_blackboard_ref(port.default):
                        try:
                            d[p] = port.default if kind == "key" else spec.convert(bm.parse_value(port.default, spec))
                            continue
                        except ValueError:
                            pass
                    d[p] = p if kind == "key" else spec.default

    def _include_value(self, inc: _Include, p: str, text: str, kind: str, spec: Param) -> Any:
        if bm.is_blackboard_ref(text):
            key = text[1:-1]
            if key in self.remapped.get(inc.parent, set()) and inc.parent in self.params:
                self.params[inc.parent].setdefault(key, []).append((kind, spec, inc.elem, p))
                return Ref(key)
            if kind == "key":
                return key
            self._err(inc.elem, "unsupported-port", f"SubTree {inc.target}.{p}=\"{text}\": a BT.CPP "
                      f"blackboard value where the subtree takes a value; its param keeps its default",
                      p, warning=True)
            return _SKIP
        if kind == "key":
            return text
        try:
            return spec.convert(bm.parse_value(text, spec))
        except ValueError as exc:
            self._err(inc.elem, "port-type", f"SubTree {inc.target}.{p}: {exc}", p)
            return None

    def _cycle(self, start: str, goal: str) -> bool:
        seen, todo = set(), [start]
        while todo:
            t = todo.pop()
            if t == goal:
                return True
            if t in seen:
                continue
            seen.add(t)
            todo += [i.target for i in self.includes if i.parent == t]
        return False

    # -- output ---------------------------------------------------------------------------------
    def _files(self, main: str, reach: list[str], out: Path) -> dict[Path, str]:
        folder = out.parent / f"{out.stem}_subtrees"
        paths = {main: out}
        for tid in reach[1:]:
            paths[tid] = folder / f"{snake(tid)}.yaml"
        files = {}
        for tid in reach:
            doc, _e = self.trees[tid]
            subs = sorted({inc.target for inc in self.includes if inc.parent == tid})
            body: dict[str, Any] = {"version": 1, "name": snake(tid)}
            params = self.defaults.get(tid, {}) if tid != main else {}
            if params:
                body["params"] = FlowMap(params)
            if subs:
                body["subtrees"] = {snake(s): os.path.relpath(paths[s], paths[tid].parent) for s in subs}
            body["root"] = self.converted[tid]
            head = (f"# Imported by consistnav-bt from {doc.file} (<BehaviorTree ID=\"{tid}\">).\n"
                    f"#   consistnav-bt validate {paths[tid].name}\n")
            files[paths[tid]] = head + dump(body)
        return files


_SKIP = object()


def _truthy(text: str | None) -> bool:
    return text in ("1", "true", "True", "TRUE")


def _leaf(type_name: str, params: dict) -> Any:
    return type_name if not params else {type_name: FlowMap(params)}


_NOT_OURS = object()


class _Gate(dict):
    """An ``InState`` condition: it only has a meaning leading a ReactiveSequence (a state)."""

    def __init__(self, value: dict, elem: XElem):
        super().__init__(value)
        self.elem = elem


def _is_gate(node: Any) -> bool:
    return isinstance(node, _Gate)


def _gates(node: Any):
    """The ``InState`` nodes left where no state branch took them."""
    if isinstance(node, _Gate):
        yield node
    elif isinstance(node, dict):
        for v in node.values():
            yield from _gates(v)
    elif isinstance(node, list):
        for v in node:
            yield from _gates(v)


# -- YAML ------------------------------------------------------------------------------------------
class _Dumper(yaml.SafeDumper):
    pass


def _str(dumper, s: str):
    if isinstance(s, Ref):
        return dumper.represent_scalar("tag:yaml.org,2002:str", "$" + str(s))
    return dumper.represent_str("$" + s if s.startswith("$") else s)


_Dumper.add_representer(str, _str)
_Dumper.add_representer(Ref, _str)
_Dumper.add_representer(FlowMap, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.items(),
                                                                   flow_style=True))
_Dumper.add_representer(dict, lambda d, m: d.represent_mapping("tag:yaml.org,2002:map", m.items()))


def dump(doc: dict) -> str:
    """Tree YAML text: block style, leaf params in flow style, ``$`` escaped as ``$$``."""
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True, width=120)


def import_file(path: str | os.PathLike, out: str | os.PathLike, registry: Registry, *,
                leaf_map: dict | None = None, placeholders: bool = False,
                models: list[bm.Model] | None = None, main: str | None = None) -> ImportResult:
    """Import ``path``; raises :class:`~consistnav_bt.tree.diagnostics.TreeError` with every problem."""
    return Importer(registry, leaf_map, placeholders, models, main).run(path, out)
