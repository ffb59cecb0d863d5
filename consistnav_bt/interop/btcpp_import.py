"""BT.CPP v3/v4 and Nav2 XML files as tree YAML (``consistnav-bt import FILE.xml -o tree.yaml``).

The files are read as BT.CPP reads them (:mod:`~consistnav_bt.interop.btcpp_files`, with its
includes), and every ``<BehaviorTree>`` of every file is checked as BT.CPP's ``VerifyXML`` and
node factory check it: an unknown node name (``<inverter>``: names are case-sensitive), a
decorator without exactly one child, a control without children, a leaf with children, a
port the node's model does not have, a value its port's type cannot hold. What BT.CPP refuses
is refused here, one line ``FILE:LINE:COL: error[CODE]: ...`` per problem, all at once (BT.CPP's
own messages count lines in its re-printed copy of the file; ours are the file's).

The tree to run becomes the output file, each tree it includes a file in ``OUT_subtrees/``,
their ``<SubTree>`` ports subtree params (:mod:`~consistnav_bt.interop.btcpp_subtrees`). The
mapping is the export's read backwards, plus Nav2's controls; what has no equivalent is
``no-equivalent``, unknown leaves ``unknown-node``, both becoming placeholders with
``--placeholders`` where they can (docs/interop.md has the tables).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree.diagnostics import Diagnostic, Diagnostics, TreeError, did_you_mean
from consistnav_bt.engine.tree.format import DECORATORS
from consistnav_bt.engine.tree.registry import Registry
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_files import V3_ALIASES, Doc, Documents
from consistnav_bt.interop.btcpp_subtrees import SubtreeParams
from consistnav_bt.interop.btcpp_subtrees import truthy as _truthy
from consistnav_bt.interop.tree_yaml import FlowMap, Ref, dump, snake
from consistnav_bt.interop.xmlread import XElem

_EXPLICIT = ("Action", "Condition", "Control", "Decorator", "SubTree")
#: Nodes nested deeper than this are refused: each level is three levels of tree YAML, and
#: the tree reader stops at 100 (consistnav_bt.yaml_source.MAX_DEPTH).
MAX_TREE_DEPTH = 32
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


@dataclass
class ImportResult:
    """What an import produced: YAML text by output path (the main tree first) and warnings."""

    main: str
    files: dict[Path, str]
    warnings: list[Diagnostic]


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
        self.files = Documents(self.diags, main)
        self.trees = self.files.trees          # ID -> (document, <BehaviorTree>)
        self.models = self.files.models
        self.subs = SubtreeParams(self.diags, self.trees, self.models)
        self.converted: dict[str, Any] = {}
        self.current = ""
        self.depth = 0
        self.too_deep = False

    # -- run ------------------------------------------------------------------------------------
    def run(self, path: str | os.PathLike, out: str | os.PathLike) -> ImportResult:
        first = self.files.load(path)
        if first is None or self.diags.has_errors:
            raise TreeError(self._sorted())
        for m in self.extra_models:
            self.models.add(m)
        main = self.files.main(first)
        self.subs.scan()
        for tid, (doc, bt_elem) in self.trees.items():   # every tree: BT.CPP verifies them all
            self.current = tid
            self.subs.uses.setdefault(tid, {})
            self.converted[tid] = self._node(bt_elem.children[0], doc) if bt_elem.children else None
            for gate in _gates(self.converted[tid]):
                self._err(gate.elem, "bad-structure", "InState (the gate of an exported state: branch) "
                                                      "must be the first child of a ReactiveSequence")
        if self.diags.has_errors or main is None:
            raise TreeError(self._sorted())
        reach = self.subs.reachable(main)
        self.subs.finish()
        if self.diags.has_errors:
            raise TreeError(self._sorted())
        files = self._files(main, reach, Path(out))
        return ImportResult(main, files, [d for d in self._sorted() if not d.is_error])

    def _sorted(self) -> list[Diagnostic]:
        return sorted(self.diags, key=lambda d: (d.file, d.line, d.col))

    def _err(self, e: XElem, code: str, message: str, attr: str | None = None, warning=False) -> None:
        line, col = e.where(attr)
        self.diags.add(e.file, line, col, code, message, "warning" if warning else "error")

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
            if key in self.subs.params_of(self.current):
                return self.subs.use(self.current, key, "param", spec, e, port)
            self._err(e, "no-equivalent", f"{what}: {text} reads BT.CPP's blackboard at run time; "
                                          f"a setting here is a number (or a param of the subtree)", port)
            return None
        try:
            return spec.convert(bm.parse_value(text, spec))
        except ValueError as exc:
            self._err(e, "port-type", f"{what}: {exc}", port)
            return None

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
            if key in self.subs.params_of(self.current):
                return self.subs.use(self.current, key, "key" if key_param else "param", spec, e, port)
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
        self.subs.include(node, target, self._ports(e), e, autoremap, self.current)
        return node

    # -- output ---------------------------------------------------------------------------------
    def _files(self, main: str, reach: list[str], out: Path) -> dict[Path, str]:
        folder = out.parent / f"{out.stem}_subtrees"
        paths = {main: out}
        for tid in reach[1:]:
            paths[tid] = folder / f"{snake(tid)}.yaml"
        files = {}
        for tid in reach:
            doc, _e = self.trees[tid]
            subs = self.subs.subtrees_of(tid)
            body: dict[str, Any] = {"version": 1, "name": snake(tid)}
            params = self.subs.defaults.get(tid, {}) if tid != main else {}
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


def import_file(path: str | os.PathLike, out: str | os.PathLike, registry: Registry, *,
                leaf_map: dict | None = None, placeholders: bool = False,
                models: list[bm.Model] | None = None, main: str | None = None) -> ImportResult:
    """Import ``path``; raises :class:`~consistnav_bt.engine.tree.diagnostics.TreeError` with every problem."""
    return Importer(registry, leaf_map, placeholders, models, main).run(path, out)
