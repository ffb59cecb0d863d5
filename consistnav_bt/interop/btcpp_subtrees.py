"""How a ``<SubTree>``'s ports become the params of our subtree files.

BT.CPP passes values into a subtree through its ports: ``<SubTree ID="Wait" ticks="3"
key="{target}"/>`` sets ``ticks`` in the subtree's blackboard to ``"3"`` and remaps its
``key`` to the parent's ``target``; inside, ``{ticks}`` and ``{key}`` read them. Our subtree
files take params instead, so:

- every port some ``<SubTree>`` remaps (or the subtree's ``<TreeNodesModel>`` entry declares)
  is a param of that tree; where the tree reads ``{p}``, it writes ``$p``;
- what each param is, is learnt from where the tree reads it (:meth:`SubtreeParams.use`):
  a typed param of a leaf or a setting (the text is converted: ``"3"`` -> ``3``), or a leaf
  param that names a blackboard key (the text is the key: ``{target}`` -> ``target``);
- each ``subtree:`` node gets its inclusion's values (:meth:`SubtreeParams.finish`), and the
  subtree file's ``params:`` the first inclusion's values (or the model's defaults) as
  defaults. A ``{key}`` passed where the subtree takes a value is listed as unsupported.

``_autoremap="true"`` passes every param on by its own name. Trees that include each other are
refused (``subtree-cycle``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree.diagnostics import Diagnostics
from consistnav_bt.interop import btcpp_model as bm
from consistnav_bt.interop.btcpp_files import _iter
from consistnav_bt.interop.tree_yaml import Ref, snake
from consistnav_bt.interop.xmlread import XElem

_SKIP = object()


def truthy(text: str | None) -> bool:
    """BT.CPP's true (``1``, ``true``, ``True``, ``TRUE``)."""
    return text in ("1", "true", "True", "TRUE")


@dataclass
class _Include:
    """A ``subtree:`` node waiting for its params (known once every tree is read)."""

    node: dict
    target: str
    ports: dict[str, str]
    elem: XElem
    autoremap: bool
    parent: str


class SubtreeParams:
    """The subtree params of one import (see the module docstring)."""

    def __init__(self, diags: Diagnostics, trees: dict, models: bm.ModelSet):
        self.diags = diags
        self.trees = trees
        self.models = models
        self.includes: list[_Include] = []
        self.uses: dict[str, dict[str, list]] = {}        # tree -> param -> [(kind, spec, elem, port)]
        self.remapped: dict[str, set[str]] = {}           # tree -> its params
        self.autoremapped: set[str] = set()
        self.defaults: dict[str, dict[str, Any]] = {}     # tree -> param -> default

    def _err(self, e: XElem, code: str, message: str, attr: str | None = None, warning=False) -> None:
        line, col = e.where(attr)
        self.diags.add(e.file, line, col, code, message, "warning" if warning else "error")

    def scan(self) -> None:
        """Note the ports every <SubTree> remaps, and the SubTree models' ports: each tree's params."""
        for tid, (_doc, bt_elem) in self.trees.items():
            for e in _iter(bt_elem, "SubTree"):
                target = e.attrs.get("ID")
                if target is None:
                    continue
                names = {k for k in e.attrs if k[:1].isalpha() and k not in ("ID", "name")}
                self.remapped.setdefault(target, set()).update(names)
                if truthy(e.attrs.get("_autoremap")) or truthy(e.attrs.get("__shared_blackboard")):
                    self.autoremapped.add(target)
        for m in self.models.models.values():
            if m.kind == "SubTree":
                self.remapped.setdefault(m.id, set()).update(m.port_names)

    def reachable(self, main: str) -> list[str]:
        """The trees ``main`` includes, directly or not, ``main`` first."""
        out, todo = [], [main]
        while todo:
            t = todo.pop(0)
            if t in out:
                continue
            out.append(t)
            todo += [inc.target for inc in self.includes if inc.parent == t]
        return out

    def params_of(self, tree: str) -> set[str]:
        return self.remapped.get(tree, set()) if tree else set()

    def use(self, tree: str, key: str, kind: str, spec: Param, elem: XElem, port: str) -> Ref:
        """Tree ``tree`` reads its param ``key`` into a ``spec`` (``kind``: param or key)."""
        self.uses.setdefault(tree, {}).setdefault(key, []).append((kind, spec, elem, port))
        return Ref(key)

    def include(self, node: dict, target: str, ports: dict[str, str], elem: XElem, autoremap: bool,
                parent: str) -> None:
        """A ``subtree:`` node (filled in by :meth:`finish`)."""
        self.includes.append(_Include(node, target, ports, elem, autoremap, parent))

    def subtrees_of(self, tree: str) -> list[str]:
        return sorted({inc.target for inc in self.includes if inc.parent == tree})

    def finish(self) -> None:
        """Give each ``subtree:`` node its params, typed by how the subtree uses them, and
        refuse subtrees that include each other."""
        for inc in self.includes:
            if self._cycle(inc.target, inc.parent):
                self._err(inc.elem, "subtree-cycle", f"trees include each other: {inc.parent} -> "
                                                     f"{inc.target} -> ... -> {inc.parent}", "ID")
        if self.diags.has_errors:
            return
        for inc in self.includes:
            uses = self.uses.get(inc.target, {})
            values = {}
            ports = dict(inc.ports)
            if inc.autoremap:
                for p in uses:
                    ports.setdefault(p, "{" + p + "}")
            for p, text in ports.items():
                if p not in uses:
                    continue  # the subtree does not read it (a placeholder's port, say)
                kind, spec, _e, _port = uses[p][0]
                value = self._value(inc, p, text, kind, spec)
                if value is _SKIP:
                    continue
                if value is None:
                    continue
                values[p] = value
                self.defaults.setdefault(inc.target, {}).setdefault(p, value)
            if values:
                inc.node["subtree"] = {"ref": snake(inc.target), "params": dict(values)}
        for tid, uses in self.uses.items():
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

    def _value(self, inc: _Include, p: str, text: str, kind: str, spec: Param) -> Any:
        if bm.is_blackboard_ref(text):
            key = text[1:-1]
            if key in self.remapped.get(inc.parent, set()) and inc.parent in self.uses:
                self.uses[inc.parent].setdefault(key, []).append((kind, spec, inc.elem, p))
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
