"""The builder: resolved tree documents to py_trees nodes and state-graph edges (phase two).

Given the :class:`~consistnav_bt.engine.tree.loader.Loader`'s files and scopes, the builder
walks a file's ``root`` and builds one py_trees node per tree node. Building a node is one
lookup: the node's key (``sequence``, ``retry``, ``state``, ``AntiSpin``) names a *kind* in
the :class:`~consistnav_bt.engine.tree.registry.Registry` - a built-in form
(:mod:`~consistnav_bt.engine.tree.forms`: composites, decorators, ``subtree``, ``state``,
``transition``) or a registered leaf type - and the kind builds it, calling back here for
its children, its params and its place in the state graph:

- :meth:`Builder.node` checks the node's shape (a name, or a mapping with one key) and
  dispatches; :meth:`Builder.leaf` checks a leaf's params against what it declares and
  builds it; :meth:`Builder.children` builds a list of children;
- :meth:`Builder.mark` sets ``node.source``, ``node.node_type`` and ``node.params``;
- the state graph (:class:`~consistnav_bt.engine.tree.graph.StateGraph`) gets a branch per
  ``state:``, an edge per ``transition:`` and the edges leaves declare they can force
  (:meth:`Builder.forced`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import py_trees

from consistnav_bt.algo import states
from consistnav_bt.engine.behaviour import ParamError
from consistnav_bt.engine.tree.diagnostics import did_you_mean
from consistnav_bt.engine.tree.format import MAX_NODES
from consistnav_bt.engine.tree.graph import FORCED, EdgeOrigin, StateGraph
from consistnav_bt.engine.tree.loader import BAD, Loader, Scope, show
from consistnav_bt.yaml_source import Map, Scalar, Seq, Value, describe

if TYPE_CHECKING:
    from consistnav_bt.engine.tree.registry import LeafType, Registry


@dataclass
class Ctx:
    """What the compiler knows about the place of the node it is compiling."""

    state: str | None = None        # the innermost enclosing state: branch


@dataclass
class Built:
    """A compiled node; ``state`` is set when it is a state: branch (through subtrees too)."""

    node: py_trees.behaviour.Behaviour
    state: str | None = None


class Builder:
    """Builds the nodes of one compile run (see the module docstring)."""

    def __init__(self, registry: "Registry", loader: Loader):
        self.registry = registry
        self.loader = loader
        self.graph = StateGraph()
        self.count = 0
        self.too_large = False

    def err(self, scope: Scope, at: Value | Scalar, code: str, message: str) -> None:
        self.loader.err(scope, at, code, message)

    def name(self, cfg: Map, scope: Scope, default: str) -> Any:
        v = cfg.get("name")
        if v is None:
            return default
        x = self.loader.resolve(v, scope)
        if x is BAD:
            return BAD
        if not isinstance(x, str) or not x.strip():
            self.err(scope, v, "param-type", f"name: expected a non-empty string, got {describe(v)}")
            return BAD
        return x

    def unknown_keys(self, cfg: Map, allowed, scope: Scope, what: str) -> bool:
        ok = True
        for k, _ in cfg.pairs:
            if k.value not in allowed:
                self.err(scope, k, "unknown-key",
                          f"{what} has no key '{k.value}'{did_you_mean(k.value, allowed)}; "
                          f"it takes {', '.join(allowed)}")
                ok = False
        return ok

    def node(self, v: Value | None, scope: Scope, ctx: Ctx) -> Built | None:
        if self.too_large:
            return None
        self.count += 1
        if self.count > MAX_NODES:
            self.too_large = True
            at = v if v is not None else Scalar(None, 1, 1)
            self.err(scope, at, "bad-structure",
                      f"the tree has more than {MAX_NODES} nodes (aliases or subtrees that multiply?)")
            return None
        if isinstance(v, Scalar):
            if isinstance(v.value, str):
                return self.bare(v, scope, ctx)
            self.err(scope, v, "bad-structure",
                      f"expected a node (a leaf type name or a mapping), got {describe(v)}")
            return None
        if isinstance(v, Seq):
            self.err(scope, v, "bad-structure",
                      "a list where a node is expected; put the list under a composite, "
                      "e.g. sequence: [A, B]")
            return None
        if v is None:
            return None
        if len(v) != 1:
            keys = ", ".join(v.keys()) or "none"
            hint = ""
            if any(k in self.registry.keywords() for k in v.keys()):
                hint = "; a node's settings go inside its keyword, e.g. sequence: {name: s, children: [...]}"
            self.err(scope, v, "bad-structure",
                      f"a node is a mapping with exactly one key, this one has {len(v)} ({keys}){hint}")
            return None
        key, value = v.pairs[0]
        kind = self.registry.kind(key.value)      # one lookup: a built-in form or a leaf type
        if kind is None:
            return self.unknown(key, scope)
        return kind.compile(self, key, value, scope, ctx)

    def bare(self, v: Scalar, scope: Scope, ctx: Ctx) -> Built | None:
        """A node written as a bare name: a leaf with default params (a form's keyword alone
        is an error: it needs children, a child or a value)."""
        kind = self.registry.kind(v.value)
        if kind is None:
            return self.unknown(v, scope)
        return kind.compile_bare(self, v, scope, ctx)

    def unknown(self, key: Scalar, scope: Scope) -> None:
        type_name = key.value
        pool = [*self.registry.names(), *self.registry.keywords()]
        self.err(scope, key, "unknown-node",
                 f"no behaviour named '{type_name}'{did_you_mean(type_name, pool)}")
        return None

    def leaf(self, lt: "LeafType", key: Scalar, value: Value | None, scope: Scope,
             ctx: Ctx) -> Built | None:
        """A leaf of type ``lt``: its params checked against what it declares, then built."""
        type_name = key.value
        if value is None or (isinstance(value, Scalar) and value.value is None):
            cfg = Map([], key.line, key.col)
        elif isinstance(value, Map):
            cfg = value
        elif isinstance(value, Seq):
            self.err(scope, value, "bad-structure",
                      f"{type_name} is a leaf: it has no children; its value is a mapping of params")
            return None
        else:
            self.err(scope, value, "bad-structure",
                      f"the params of {type_name} are a mapping, e.g. {type_name}: {{param: value}}; "
                      f"got {describe(value)}")
            return None
        ok = True
        name = self.name(cfg, scope, type_name)
        ok &= name is not BAD
        params: dict[str, Any] = {}
        for k, v in cfg.pairs:
            if k.value == "name":
                continue
            spec = lt.params.get(k.value)
            if spec is None:
                if k.value in ("children", "child"):
                    self.err(scope, k, "bad-structure", f"{type_name} is a leaf: it has no {k.value}")
                else:
                    declared = ", ".join(sorted(lt.params)) or "no params"
                    self.err(scope, k, "unknown-param",
                              f"{type_name} has no param '{k.value}'"
                              f"{did_you_mean(k.value, lt.params)} (it takes {declared})")
                ok = False
                continue
            x = self.loader.setting(v, spec, f"{type_name}.{k.value}", scope)
            if x is BAD:
                ok = False
                continue
            params[k.value] = x
        for pname in sorted(lt.required):
            if pname not in params and pname not in cfg:
                self.err(scope, key, "missing-key", f"{type_name} needs param '{pname}' "
                                                     f"({lt.params[pname].description})")
                ok = False
        if not ok:
            return None
        for pname, spec in lt.params.items():
            if pname not in params and pname not in lt.required:
                params[pname] = spec.convert(spec.default)
        try:
            node = lt.build(name, dict(params))
        except ParamError as exc:
            at = cfg.get(exc.param) or key
            self.err(scope, at, exc.code if exc.code in ("param-type", "param-value", "unknown-param")
                      else "leaf-init", f"{type_name}: {exc}")
            return None
        except Exception as exc:  # noqa: BLE001 - a user's leaf may raise anything
            self.err(scope, key, "leaf-init",
                      f"{type_name}({short_params(params)}) raised {type(exc).__name__}: "
                      f"{' '.join(str(exc).split())}")
            return None
        self.mark(node, type_name, scope, key, params)
        self.forced(lt, params, node.name, scope, key, ctx)
        return Built(node)

    def forced(self, lt, params, node_name, scope, key, ctx) -> None:
        try:
            edges = lt.forced_edges(params)
            edges = [(frozenset(states.expand(src)), dst) for src, dst in edges]
        except Exception as exc:  # noqa: BLE001
            self.err(scope, key, "leaf-init",
                      f"{lt.name}.forced_edges raised {type(exc).__name__}: {exc}")
            return
        for src, dst in edges:
            bad = sorted(s for s in (set(src) | {dst}) if s not in states.STATES)
            if bad:
                self.err(scope, key, "unknown-state",
                          f"{lt.name} declares a forced edge with unknown state(s) "
                          f"{', '.join(bad)}; states are {', '.join(states.STATES)}")
                continue
            if ctx.state is not None and src == frozenset(states.STATES):
                src = frozenset({ctx.state})
            self.graph.add_edges(src, dst, EdgeOrigin(FORCED, node_name, scope.file.root_shown,
                                                      key.line, key.col))

    def mark(self, node, node_type: str, scope: Scope, at: Scalar | Value,
              params: dict[str, Any] | None = None) -> None:
        node.source = (scope.file.root_shown, at.line, at.col)
        node.node_type = node_type
        if params is not None:
            node.params = params

    def children(self, v: Value, scope: Scope, ctx: Ctx, what: str, at) -> list[Built] | None:
        if not isinstance(v, Seq):
            self.err(scope, v, "bad-structure", f"the children of {what} are a list, not {describe(v)}")
            return None
        if not v.items:
            self.err(scope, v, "bad-structure", f"{what} has no children; give it at least one")
            return None
        built = [self.node(item, scope, ctx) for item in v.items]
        if any(b is None for b in built):
            return None
        return built  # type: ignore[return-value]

    def state_name(self, v: Value, scope: Scope, what: str) -> Any:
        x = self.loader.resolve(v, scope)
        if x is BAD:
            return BAD
        if not isinstance(x, str) or x not in states.STATES:
            shown = x if isinstance(x, str) else describe(v)
            self.err(scope, v, "unknown-state",
                      f"{what}: {shown!s} is not a state{did_you_mean(str(x), states.STATES)}; "
                      f"states are {', '.join(states.STATES)}")
            return BAD
        return x


def short_params(params: dict[str, Any]) -> str:
    text = ", ".join(f"{k}={show(v)}" for k, v in params.items())
    return text if len(text) < 120 else text[:117] + "..."


