"""The tree as BT.CPP instantiates it: node uids, ``WriteTreeToXML``, and status transitions.

BT.CPP gives every node of an instantiated tree a ``uid`` (1, 2, ... in creation order: depth
first, a SubTree's content right after the SubTree node) and keeps one ``Subtree`` record per
instance (the main tree first, then each SubTree as it is met). Groot2 identifies nodes by
these uids in both of its protocols, and reads the tree from the XML BT.CPP writes for it
(``WriteTreeToXML(tree, add_metadata=true, add_builtin_models=true)``): one
``<BehaviorTree ID _fullpath>`` per instance, each node with ``name`` and ``_uid`` then its
ports, and a ``<TreeNodesModel>`` of every registered model sorted by ID.
:class:`Instance` builds the same from an exported :class:`~consistnav_bt.interop.btcpp_export.XDoc`.

Statuses. A py_trees tick gives each node that ran the status it returned; BT.CPP's loggers
see *transitions*: a control or decorator becomes RUNNING before its children run, a parent
resets its children to IDLE when it completes (a decorator right after its child completes;
a reactive control every other child when one is RUNNING), the root is reset after a
completed tick, and a halted node goes IDLE children first. :class:`Transitions` replays
those rules over the py_trees statuses of each tick (leaves are modelled as BT.CPP's
``StatefulActionNode``, which is what a py_trees behaviour is: initialise / update /
terminate), so a ``.btlog`` or a Groot2 status reply shows what BT.CPP would have shown.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_export import XDoc, XNode
from consistnav_bt.interop.xmlwriter import Element, render

IDLE, RUNNING, SUCCESS, FAILURE, SKIPPED = 0, 1, 2, 3, 4
CODE = {"R": RUNNING, "S": SUCCESS, "F": FAILURE}
NAMES = {IDLE: "IDLE", RUNNING: "RUNNING", SUCCESS: "SUCCESS", FAILURE: "FAILURE", SKIPPED: "SKIPPED"}
_REACTIVE = ("ReactiveSequence", "ReactiveFallback")
_KEEPS_CHILD = ("RateController",)       # decorators that do not reset a child that completed


@dataclass
class RNode:
    """One instantiated node: its document node, uid, children and subtree instance."""

    x: XNode
    uid: int
    instance: int                       # index into Instance.subtrees
    children: list["RNode"] = field(default_factory=list)
    path: str = ""                      # a SubTree node's _fullpath

    @property
    def kind(self) -> str:
        return self.x.kind

    @property
    def tag(self) -> str:
        return self.x.tag


@dataclass
class SubtreeInstance:
    tree_id: str
    name: str                            # BT.CPP's instance_name ("" for the main tree)
    nodes: list[RNode] = field(default_factory=list)
    root: RNode | None = None

    @property
    def groot_name(self) -> str:
        """How Groot2 names its blackboard: the instance name, or the tree ID for the main tree."""
        return self.name or self.tree_id


class Instance:
    """An exported document instantiated the way BT.CPP does it (see the module docstring)."""

    def __init__(self, doc: XDoc):
        self.doc = doc
        self.subtrees: list[SubtreeInstance] = []
        self.nodes: list[RNode] = []        # by uid - 1
        self.root = self._instance(doc.main, doc.root, "", "")

    def _instance(self, tree_id: str, x: XNode, name: str, prefix: str) -> RNode:
        inst = SubtreeInstance(tree_id, name)
        index = len(self.subtrees)
        self.subtrees.append(inst)
        inst.root = self._node(x, index, prefix, name)
        return inst.root

    def _node(self, x: XNode, index: int, prefix: str, instance_name: str) -> RNode:
        r = RNode(x, len(self.nodes) + 1, index)
        self.nodes.append(r)
        self.subtrees[index].nodes.append(r)
        if x.tag == "SubTree":
            shown = x.name if x.name is not None else x.subtree
            r.path = prefix + shown + ("" if x.name is not None else f"::{r.uid}")
            sub_name = (instance_name + "/" if instance_name else "") + \
                (x.name if x.name is not None else f"{x.subtree}::{r.uid}")
            r.children = [self._instance(x.subtree, x.children[0], sub_name, sub_name + "/")]
        else:
            r.children = [self._node(c, index, prefix, instance_name) for c in x.children]
        return r

    # -- WriteTreeToXML ---------------------------------------------------------------------
    def models(self) -> dict[str, bm.Model]:
        """Every model BT.CPP's factory would hold: its built-ins and the document's."""
        return {**bm.builtins(), **self.doc.models}

    def xml(self) -> str:
        """The text of ``WriteTreeToXML(tree, true, true)`` for this tree."""
        models = self.models()
        root = Element("root", [("BTCPP_format", "4")])
        for inst in self.subtrees:
            root.children.append(Element("BehaviorTree", [("ID", inst.tree_id), ("_fullpath", inst.name)],
                                         [self._element(inst.root, models)]))
        root.children.append(Element("TreeNodesModel", [], [models[k].element() for k in sorted(models)]))
        return render(root)

    def _element(self, r: RNode, models) -> Element:
        x = r.x
        ports = [(k, v) for k, v in x.attrs if k[:1].isalpha()]
        conds = [(k, v) for k, v in x.attrs if k in _CONDITIONS]
        conds.sort(key=lambda kv: _CONDITIONS.index(kv[0]))
        if x.tag == "SubTree":
            return Element("SubTree", [("ID", x.subtree), ("_fullpath", r.path), ("_uid", str(r.uid))]
                           + ports + conds)
        model = models.get(x.tag)
        given = {k for k, _ in ports}
        if model is not None:  # ports not written take their defaults (BT.CPP fills them in)
            ports += [(p.name, p.default) for p in model.ports
                      if p.default is not None and p.name not in given and p.direction != "output"]
        name = x.name if x.name is not None else x.tag
        children = [] if x.tag == "SubTree" else [self._element(c, models) for c in r.children]
        return Element(x.tag, [("name", name), ("_uid", str(r.uid))] + ports + conds, children)

    # -- statuses ---------------------------------------------------------------------------
    def statuses(self, view) -> list[int | None]:
        """This tick's status of every node by uid - 1 (None: did not run), from ``view``."""
        return [CODE.get(r.x.status(view)) if r.x.status(view) else None for r in self.nodes]


_CONDITIONS = ("_failureIf", "_successIf", "_skipIf", "_while",
               "_onHalted", "_onFailure", "_onSuccess", "_post")


class Transitions:
    """BT.CPP's status transitions, tick after tick, from the statuses py_trees returned.

    ``state[uid - 1]`` is each node's BT.CPP status after the last tick, ``idle_from`` the
    status a node had before it last went IDLE (Groot2 shows IDLE nodes by the status they
    came from: its codes 10 + status).
    """

    def __init__(self, instance: Instance):
        self.instance = instance
        n = len(instance.nodes)
        self.state = [IDLE] * n
        self.idle_from = [IDLE] * n
        self._now: list[int | None] = [None] * n
        self._out: list[tuple[int, int]] = []

    def tick(self, statuses: list[int | None]) -> list[tuple[int, int]]:
        """Feed one tick (status by uid - 1, None where the node did not run); returns the
        transitions ``[(uid, new_status), ...]`` in the order BT.CPP would log them."""
        self._now = statuses
        self._out = []
        root = self.instance.root
        self._visit(root)
        if self.state[root.uid - 1] in (SUCCESS, FAILURE):
            self._set(root, IDLE)
        for r in reversed(self.instance.nodes):  # halted by py_trees, never reset above
            if self.state[r.uid - 1] == RUNNING and self._now[r.uid - 1] is None:
                self._set(r, IDLE)
        return self._out

    def groot_codes(self) -> list[int]:
        """The status byte of each node (by uid - 1) in Groot2's status reply."""
        return [s if s != IDLE or self.idle_from[i] == IDLE else 10 + self.idle_from[i]
                for i, s in enumerate(self.state)]

    def _set(self, r: RNode, status: int) -> None:
        i = r.uid - 1
        if self.state[i] != status:
            if status == IDLE:
                self.idle_from[i] = self.state[i]
            self.state[i] = status
            self._out.append((r.uid, status))

    def _reset(self, r: RNode) -> None:
        """``haltChild``: a RUNNING node is halted (its children first), then set IDLE."""
        if self.state[r.uid - 1] == RUNNING:
            for c in r.children:
                self._reset(c)
        self._set(r, IDLE)

    def _visit(self, r: RNode) -> None:
        s = self._now[r.uid - 1]
        if s is None:
            return
        me = self.state[r.uid - 1]
        if r.kind in ("Control", "Decorator") and me != RUNNING:
            self._set(r, RUNNING)
        elif r.kind == "SubTree" and me == IDLE:
            self._set(r, RUNNING)
        ran = [c for c in r.children if self._now[c.uid - 1] is not None]
        for c in ran:
            self._visit(c)
            done = self._now[c.uid - 1] in (SUCCESS, FAILURE)
            if r.kind in ("Decorator", "SubTree") and done and r.tag not in _KEEPS_CHILD:
                self._reset(c)
            if r.tag == "RecoveryNode" and c is r.children[0] and self._now[c.uid - 1] == FAILURE \
                    and len(ran) > 1:
                self._reset(c)
        if r.kind == "Control":
            if s in (SUCCESS, FAILURE):
                first = 0
                if r.tag == "SequenceWithMemory" and s == FAILURE:
                    failed = [i for i, c in enumerate(r.children) if self._now[c.uid - 1] == FAILURE]
                    first = failed[-1] if failed else 0
                for c in r.children[first:]:
                    self._reset(c)
            elif s == RUNNING and r.tag in _REACTIVE:
                running = [c for c in ran if self._now[c.uid - 1] == RUNNING]
                for c in r.children:
                    if not running or c is not running[-1]:
                        self._reset(c)
        self._set(r, s)


def replay(instance: Instance, ticks: Iterable[list[int | None]]) -> Iterable[tuple[int, list[tuple[int, int]]]]:
    """``(tick index, transitions)`` for each tick's statuses."""
    t = Transitions(instance)
    for i, statuses in enumerate(ticks):
        yield i, t.tick(statuses)


class View:
    """One tick of py_trees statuses, as the document's status functions read them.

    ``now`` and ``before`` map a compiled node to its status character (``S``/``F``/``R``)
    for this tick and the previous one; a node absent (or ``.``/``I``) did not run.
    """

    def __init__(self, now: dict[Any, str], before: dict[Any, str] | None = None):
        self.now = now
        self.prev = before or {}

    def __call__(self, node) -> str | None:
        s = self.now.get(node)
        return s if s in ("S", "F", "R") else None

    def before(self, node) -> str | None:
        s = self.prev.get(node)
        return s if s in ("S", "F", "R") else None
