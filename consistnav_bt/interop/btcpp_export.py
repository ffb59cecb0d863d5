"""A compiled tree as a BehaviorTree.CPP v4 document (``consistnav-bt export --format btcpp``).

:func:`export_tree` walks the compiled py_trees tree (``node.node_type``, ``node.params``,
``node.subtree`` set by the compiler) and builds an :class:`XDoc`: one ``<BehaviorTree>``
per subtree (or one, with ``inline``), node names kept, and a ``<TreeNodesModel>`` with
every leaf type of the registry (its params as ports: BT.CPP type names, defaults,
descriptions) and the custom decorators and conditions the tree uses. BT.CPP's own controls
carry the structure, so any BT.CPP runtime that registers our leaves can load the file.

The mapping (``docs/interop.md`` has the table both ways):

- ``sequence`` memory true / false -> ``Sequence`` / ``ReactiveSequence``; ``selector`` ->
  ``Fallback`` / ``ReactiveFallback``;
- ``state: {is: S}`` -> ``ReactiveSequence`` led by an ``InState state="S"`` condition;
  ``transition`` -> a ``Transition`` action;
- ``inverter`` ``Inverter``, ``retry`` ``RetryUntilSuccessful``, ``repeat`` ``Repeat``,
  ``timeout`` ``Timeout`` (msec), ``failure_is_success`` ``ForceSuccess``,
  ``success_is_failure`` ``ForceFailure``, ``success_is_running`` ``KeepRunningUntilFailure``,
  ``one_shot`` (on_completion) ``RunOnce then_skip="false"``; the others are custom decorators;
- ``Success`` / ``Failure`` -> ``AlwaysSuccess`` / ``AlwaysFailure``; other leaves keep their
  type, their params become ports;
- ``parallel``: BT.CPP's ``Parallel`` returns as soon as a threshold is reached (it stops
  ticking the remaining children), py_trees' ticks every child and decides after. No
  built-in does that, so a parallel is written as BT.CPP controls that do (see
  :func:`_parallel`): the children wrapped so that their outcome is recorded in a
  blackboard flag without ending the ``Parallel``, and a last child that reads the flags
  once all children have been ticked. The same leaves run in the same order in both
  runtimes; the outer ``Sequence`` carries ``_parallel="success_on_all"`` so that
  ``consistnav-bt import`` reads it back as one ``parallel``.

Every XML node of the document keeps a ``status`` function: given a view of one tick's py_trees
statuses it returns the status BT.CPP would show for it, which is how snapshots become Groot2
logs (:mod:`consistnav_bt.interop.btlog`) and live statuses (:mod:`consistnav_bt.interop.groot2`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import py_trees
from py_trees.common import ParallelPolicy

from consistnav_bt.engine.tree import builtins as engine_leaves
from consistnav_bt.engine.tree.registry import Registry, display_path
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.xmlwriter import Element, comment, render

#: ``view(node) -> "S" | "F" | "R" | None`` for one tick; ``view.before(node)`` the tick before.
StatusFn = Callable[[Any], "str | None"]

_STANDARD_CONDITIONS = {"CheckBlackboardVariableExists", "CheckBlackboardVariableValue",
                        "BlackboardToStatus"}


@dataclass
class XNode:
    """A node of the BT.CPP document.

    ``tag`` is the element name (the node's registration ID), ``kind`` its model kind,
    ``attrs`` its ports and hidden (``_``-prefixed) attributes. A ``SubTree`` node has the
    included tree's root as its one child (``subtree`` is that tree's ID). ``node`` is the
    compiled py_trees node it stands for (None for the nodes an export adds).
    """

    tag: str
    kind: str
    name: str | None = None
    attrs: list[tuple[str, str]] = field(default_factory=list)
    children: list["XNode"] = field(default_factory=list)
    status: StatusFn = lambda view: None
    subtree: str | None = None
    node: Any = None

    def element(self) -> Element:
        """The element as the exported file writes it (a SubTree without its content)."""
        if self.tag == "SubTree":
            return Element("SubTree", [("ID", self.subtree or "")] + self.attrs)
        attrs = ([("name", self.name)] if self.name is not None else []) + self.attrs
        return Element(self.tag, attrs, [c.element() for c in self.children])


@dataclass
class XDoc:
    """A BT.CPP document: its trees (the main one first) and the models of its custom nodes."""

    main: str
    trees: dict[str, XNode]
    models: dict[str, bm.Model]
    source: str = ""

    @property
    def root(self) -> XNode:
        return self.trees[self.main]

    def xml(self) -> str:
        """The exported file's text (BTCPP_format 4)."""
        root = Element("root", [("BTCPP_format", "4"), ("main_tree_to_execute", self.main)])
        for tid, x in self.trees.items():
            root.children.append(Element("BehaviorTree", [("ID", tid)], [x.element()]))
        root.children.append(Element("TreeNodesModel", [],
                                     [self.models[k].element() for k in sorted(self.models)]))
        note = comment(f" exported by consistnav-bt from {self.source} " if self.source
                       else " exported by consistnav-bt ")
        return '<?xml version="1.0" encoding="UTF-8"?>\n' + render(note, root)


def export_tree(ct, registry: Registry, *, inline: bool = False) -> XDoc:
    """The BT.CPP document of compiled tree ``ct`` (a :class:`~consistnav_bt.tree.CompiledTree`)."""
    ex = _Exporter(registry, inline)
    root = ex.node(ct.root, top=True)
    trees = {ct.name: root, **ex.trees}
    models = {k: m for k, m in ex.models.items()}
    for name in registry.names():  # every leaf type, used or not: Groot2's palette
        lt = registry.get(name)
        if name not in bm.LEAVES and name not in models and name != "Placeholder":
            models[name] = bm.model_for_leaf(name, lt.params, leaf_kind(lt))
    return XDoc(main=ct.name, trees=trees, models=models, source=display_path(ct.path))


def leaf_kind(lt) -> str:
    """``Condition`` for a leaf that writes nothing (it only looks), else ``Action``."""
    if lt.cls is None:
        return "Condition" if lt.name in _STANDARD_CONDITIONS else "Action"
    return "Action" if tuple(lt.cls.WRITES) else "Condition"


# -- status functions ---------------------------------------------------------------------------
def _real(node) -> StatusFn:
    return lambda view, n=node: view(n)


def _invert(s):
    return {"S": "F", "F": "S"}.get(s, s)


def _keep_running(s):       # KeepRunningUntilFailure
    return "R" if s == "S" else s


def _force_success(s):
    return "S" if s in ("S", "F") else s


class _Exporter:
    def __init__(self, registry: Registry, inline: bool):
        self.registry = registry
        self.inline = inline
        self.trees: dict[str, XNode] = {}
        self.rendered: dict[str, str] = {}      # subtree ID -> its rendered content
        self.models: dict[str, bm.Model] = {}
        self.parallels = 0

    def node(self, n, top: bool = False) -> XNode:
        ref = getattr(n, "subtree", None)
        if ref and not top and not self.inline:
            content = self.node(n, top=True)
            tid = self._tree_id(ref, content)
            return XNode("SubTree", "SubTree", attrs=[], children=[content],
                         status=content.status, subtree=tid)
        kw = getattr(n, "node_type", None) or type(n).__name__
        kids = list(n.children)
        if isinstance(n, engine_leaves.StateGate):
            return self._custom("InState", n, [("state", n.state)])
        if kw == "state":
            return self._control("ReactiveSequence", n, kids)
        if kw in ("sequence", "selector"):
            return self._control(bm.SEQUENCES[(kw, bool(n.memory))], n, kids)
        if kw == "parallel":
            return self._parallel(n, kids)
        if kw in bm.CONTROLS:
            attrs = {"recovery": lambda: [("number_of_retries", str(n.number_of_retries))],
                     "round_robin": lambda: [("wrap_around", bm.format_value(n.wrap_around))]
                     }.get(kw, lambda: [])()
            self._use(bm.CUSTOM.get(bm.CONTROLS[kw]))
            return self._control(bm.CONTROLS[kw], n, kids, attrs)
        if kw == "transition":
            return self._custom("Transition", n, [("to", n.p.to), ("reason", n.p.reason)])
        if kw in bm.DECORATORS or kw in ("one_shot", "placeholder_decorator"):
            return self._decorator(kw, n)
        return self._leaf(kw, n)

    def _tree_id(self, ref: str, content: XNode) -> str:
        text = render(content.element())
        tid, k = ref, 1
        while tid in self.rendered and self.rendered[tid] != text:
            k += 1
            tid = f"{ref}_{k}"
        if tid not in self.rendered:
            self.rendered[tid] = text
            self.trees[tid] = content
        return tid

    def _use(self, model: bm.Model | None) -> None:
        if model is not None:
            self.models.setdefault(model.id, model)

    def _control(self, tag, n, kids, attrs=None) -> XNode:
        return XNode(tag, "Control", n.name, list(attrs or []), [self.node(c) for c in kids],
                     _real(n), node=n)

    def _custom(self, tag, n, attrs) -> XNode:
        model = bm.CUSTOM[tag]
        self._use(model)
        return XNode(tag, model.kind, n.name, attrs, [], _real(n), node=n)

    def _decorator(self, kw: str, n) -> XNode:
        child = self.node(n.decorated)
        params = getattr(n, "params", None) or {}
        if kw == "one_shot":
            tag = bm.ONE_SHOT[params.get("policy", "on_completion")]
            attrs = [("then_skip", "false")] if tag == "RunOnce" else []
        elif kw == "placeholder_decorator":
            tag = n.type
            attrs = [(k, v if isinstance(v, str) else bm.format_value(v)) for k, v in n.ports.items()]
            self.models.setdefault(tag, bm.Model(tag, "Decorator", tuple(bm.Port(k) for k, _ in attrs)))
        else:
            tag = bm.DECORATORS[kw]
            attrs = {"retry": lambda: [("num_attempts", str(n.num_failures))],
                     "repeat": lambda: [("num_cycles", str(n.num_success))],
                     "timeout": lambda: [("msec", str(int(round(n.duration * 1000))))],
                     "rate_controller": lambda: [("hz", repr(n.hz))]}.get(kw, lambda: [])()
        if tag not in bm.builtins():
            self._use(bm.CUSTOM.get(tag) or bm.Model(tag, "Decorator"))
        return XNode(tag, "Decorator", n.name, attrs, [child], _real(n), node=n)

    def _leaf(self, type_name: str, n) -> XNode:
        lt = self.registry.get(type_name)
        params = getattr(n, "params", None) or {}
        if type_name in bm.LEAVES:
            return XNode(bm.LEAVES[type_name], "Action", n.name, [], [], _real(n), node=n)
        if type_name == "Placeholder" and params.get("type"):
            return self._placeholder(n, params)
        specs = lt.params if lt is not None else {}
        attrs = [(k, bm.format_value(v, specs.get(k))) for k, v in params.items() if v is not None]
        kind = leaf_kind(lt) if lt is not None else "Action"
        if type_name == "Placeholder":
            kind = params.get("kind", "Action")
        if lt is not None:
            self._use(bm.model_for_leaf(type_name, lt.params, kind))
        return XNode(type_name, kind, n.name, attrs, [], _real(n), node=n)

    def _placeholder(self, n, params) -> XNode:
        """A Placeholder that stands for BT.CPP node ``type``: that node again, with its ports
        and, hidden from BT.CPP, the status it was told to return."""
        tag, kind = params["type"], params.get("kind", "Action")
        ports = params.get("ports") or {}
        attrs = [(k, v if isinstance(v, str) else bm.format_value(v)) for k, v in ports.items()]
        if params.get("status", "SUCCESS") != "SUCCESS":
            attrs.append(("_status", params["status"]))
        if params.get("sequence"):
            attrs.append(("_sequence", ";".join(params["sequence"])))
        model = bm.Model(tag, kind, tuple(bm.Port(k) for k in ports))
        old = self.models.get(tag)
        self.models[tag] = model if old is None else bm.Model(
            tag, old.kind, old.ports + tuple(p for p in model.ports if p.name not in old.port_names))
        return XNode(tag, kind, n.name, attrs, [], _real(n), node=n)

    def _parallel(self, n, kids) -> XNode:
        """py_trees' parallel in BT.CPP's controls, same leaves in the same order.

        ``success_on_all`` (py_trees ticks every child that has not succeeded yet; FAILURE as
        soon as one fails, after ticking the rest; SUCCESS when all have)::

            Sequence _parallel="success_on_all"
              Script  code="parK_failed:=false"                  (on entry)
              Parallel success_count=N failure_count=1
                Inverter > KeepRunningUntilFailure > Inverter > child _onFailure="parK_failed:=true"
                ...                                               (a failure keeps it RUNNING)
                ReactiveSequence                                  (after every child: any failed?)
                  ScriptCondition code="parK_failed == false"
                  KeepRunningUntilFailure > AlwaysSuccess

        ``success_on_one`` (py_trees ticks every child every tick; FAILURE if one failed,
        else SUCCESS if one succeeded): each child as ``KeepRunningUntilFailure >
        ForceSuccess > child`` with ``_onFailure``/``_onSuccess`` flags, and a last child
        that fails on the failure flag, succeeds on the success flag, else runs;
        ``Parallel success_count=1 failure_count=1``.
        """
        self.parallels += 1
        k = self.parallels
        failed, succeeded = f"par{k}_failed", f"par{k}_succeeded"
        on_all = isinstance(n.policy, ParallelPolicy.SuccessOnAll)
        me = _real(n)
        wrapped: list[XNode] = []
        for c in kids:
            cx = self.node(c)
            cx.attrs.append(("_onFailure", f"{failed}:=true"))
            f = cx.status
            if on_all:
                inner = XNode("Inverter", "Decorator", "Inverter", [], [cx], lambda v, f=f: _invert(f(v)))
                keep = XNode("KeepRunningUntilFailure", "Decorator", "KeepRunningUntilFailure", [], [inner],
                             lambda v, f=f: _keep_running(_invert(f(v))))
                wrapped.append(XNode("Inverter", "Decorator", "Inverter", [], [keep],
                                     lambda v, f=f: _invert(_keep_running(_invert(f(v))))))
            else:
                cx.attrs.append(("_onSuccess", f"{succeeded}:=true"))
                force = XNode("ForceSuccess", "Decorator", "ForceSuccess", [], [cx],
                              lambda v, f=f: _force_success(f(v)))
                wrapped.append(XNode("KeepRunningUntilFailure", "Decorator", "KeepRunningUntilFailure",
                                     [], [force], lambda v, f=f: _keep_running(_force_success(f(v)))))
        if on_all:
            def seq_s(v):
                s = me(v)
                return None if s in (None, "S") else s
            runs = lambda v: "R" if seq_s(v) == "R" else None  # noqa: E731
            sentinel = XNode("ReactiveSequence", "Control", f"{n.name}: all ticked, none failed", [], [
                XNode("ScriptCondition", "Condition", "none failed?", [("code", f"{failed} == false")], [],
                      lambda v: None if seq_s(v) is None else ("F" if seq_s(v) == "F" else "S")),
                XNode("KeepRunningUntilFailure", "Decorator", "KeepRunningUntilFailure", [], [
                    XNode("AlwaysSuccess", "Action", "AlwaysSuccess", [], [],
                          lambda v: "S" if runs(v) else None)], runs)], seq_s)
            counts = [("success_count", str(len(kids))), ("failure_count", "1")]
            resets = f"{failed}:=false"
        else:
            def fb(v):
                s = me(v)
                return None if s in (None, "F") else s
            runs = lambda v: "R" if fb(v) == "R" else None  # noqa: E731
            sentinel = XNode("ReactiveSequence", "Control", f"{n.name}: all ticked, decide", [], [
                XNode("ScriptCondition", "Condition", "none failed?", [("code", f"{failed} == false")], [],
                      lambda v: None if me(v) is None else ("F" if me(v) == "F" else "S")),
                XNode("ReactiveFallback", "Control", "one succeeded?", [], [
                    XNode("ScriptCondition", "Condition", "one succeeded?",
                          [("code", f"{succeeded} == true")], [],
                          lambda v: None if fb(v) is None else ("S" if fb(v) == "S" else "F")),
                    XNode("KeepRunningUntilFailure", "Decorator", "KeepRunningUntilFailure", [], [
                        XNode("AlwaysSuccess", "Action", "AlwaysSuccess", [], [],
                              lambda v: "S" if runs(v) else None)], runs)], fb)], me)
            counts = [("success_count", "1"), ("failure_count", "1")]
            resets = f"{failed}:=false; {succeeded}:=false"
        policy = "success_on_all" if on_all else "success_on_one"
        entry = XNode("Script", "Action", f"{n.name}: reset", [("code", resets)], [],
                      lambda v: "S" if me(v) is not None and v.before(n) != "R" else None)
        par = XNode("Parallel", "Control", n.name, counts, wrapped + [sentinel], me, node=n)
        return XNode("Sequence", "Control", n.name, [("_parallel", policy)], [entry, par], me, node=n)


def tree_nodes(root: py_trees.behaviour.Behaviour) -> list:
    """The compiled tree's nodes in pre-order (a snapshot's node ids)."""
    out = [root]
    for c in root.children:
        out.extend(tree_nodes(c))
    return out
