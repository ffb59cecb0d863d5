"""The built-in node forms: composites, decorators, ``subtree``, ``state`` and ``transition``.

Each form is a lower-case keyword of the format, registered in the
:class:`~consistnav_bt.engine.tree.registry.Registry` beside the leaf types, so that the
:class:`~consistnav_bt.engine.tree.builder.Builder` builds any node with one lookup. A form
has the keyword, one line of description, what its bare keyword lacks (``sequence`` alone
"needs children"), and :meth:`Form.compile`, which checks the node's value and builds it:

==================  ==========================================================================
form                builds
==================  ==========================================================================
``sequence``        :class:`py_trees.composites.Sequence` (``memory``, default false: reactive)
``selector``        :class:`py_trees.composites.Selector` (``memory``); also checks that no two
                    ``state:`` children share a state (``duplicate-state``)
``parallel``        :class:`py_trees.composites.Parallel` (``policy``)
decorators          py_trees' decorators (:data:`~consistnav_bt.engine.tree.format.DECORATORS`)
``subtree``         the ``root`` of another file, with its params overridden
``state``           a gated sequence: runs its children only in that executive state
``transition``      a leaf that sets the executive state; always SUCCESS
==================  ==========================================================================

A project that adds a control node registers a :class:`Form` of its own the same way
(:meth:`~consistnav_bt.engine.tree.registry.Registry.add_form`).
"""

from __future__ import annotations

from typing import Any

import py_trees

from consistnav_bt.algo import states
from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree import builtins, controls
from consistnav_bt.engine.tree.builder import Builder, Built, Ctx
from consistnav_bt.engine.tree.diagnostics import did_you_mean
from consistnav_bt.engine.tree.format import (COMPOSITE_SETTINGS, DECORATORS, EXAMPLES,
                                              PARALLEL_POLICIES, DecoratorType)
from consistnav_bt.engine.tree.graph import TRANSITION, Branch, EdgeOrigin
from consistnav_bt.engine.tree.loader import BAD, Scope, kind_mismatch
from consistnav_bt.yaml_source import Map, Scalar, Seq, Value, describe


class Form:
    """A built-in node form (see the module docstring)."""

    keyword: str = ""
    description: str = ""

    def bare_message(self) -> str:
        """Why the keyword alone is no node, e.g. ``sequence needs children: ...``."""
        return f"{self.keyword} needs a value, e.g. {EXAMPLES[self.keyword]}"

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        """Check the node ``{key: value}`` and build it (None after reporting a problem)."""
        raise NotImplementedError

    def compile_bare(self, b: Builder, word: Scalar, scope: Scope, ctx: Ctx) -> None:
        """The keyword written alone, as if it were a leaf: always an error."""
        b.err(scope, word, "bad-structure", self.bare_message())
        return None


class CompositeForm(Form):
    """``sequence``, ``selector``, ``parallel``: ``kw: [A, B]`` or ``kw: {name:, ..., children: [...]}``."""

    def __init__(self, keyword: str, description: str):
        self.keyword, self.description = keyword, description
        self.default_name = keyword.capitalize()

    def bare_message(self) -> str:
        return f"{self.keyword} needs children: {self.keyword}: [A, B]"

    def make(self, b: Builder, name: str, nodes: list, values: dict[str, Any], scope: Scope,
             children_v: Seq) -> py_trees.behaviour.Behaviour | None:
        """The py_trees composite of this keyword over the built children."""
        if self.keyword == "parallel":
            return py_trees.composites.Parallel(name=name, policy=PARALLEL_POLICIES[values["policy"]](),
                                                children=nodes)
        if self.keyword == "selector":
            return py_trees.composites.Selector(name=name, memory=values["memory"], children=nodes)
        return py_trees.composites.Sequence(name=name, memory=values["memory"], children=nodes)

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        kw = self.keyword
        settings = COMPOSITE_SETTINGS[kw]
        default_name = self.default_name
        if isinstance(value, Seq):
            cfg, children_v = Map([], key.line, key.col), value
        elif isinstance(value, Map):
            cfg = value
            ok = b.unknown_keys(cfg, ("name", *settings, "children"), scope, kw)
            children_v = cfg.get("children")
            if children_v is None:
                b.err(scope, key, "missing-key", f"{kw} has no 'children'")
                return None
            if not ok:
                b.children(children_v, scope, ctx, kw, key)  # still report inside errors
                return None
        else:
            b.err(scope, value if value is not None else key, "bad-structure",
                      f"{kw} needs children: {kw}: [A, B] or {kw}: {{children: [A, B]}}; "
                      f"got {describe(value)}")
            return None
        ok = True
        name = b.name(cfg, scope, default_name)
        ok &= name is not BAD
        values: dict[str, Any] = {}
        for sname, spec in settings.items():
            sv = cfg.get(sname)
            values[sname] = spec.default if sv is None else b.loader.setting(sv, spec, f"{kw}.{sname}", scope)
            ok &= values[sname] is not BAD
        children = b.children(children_v, scope, ctx, kw, key)
        if children is None or not ok:
            return None
        if kw == "selector":
            _duplicate_states(b, children_v, children, scope)
        node = self.make(b, name, [c.node for c in children], values, scope, children_v)
        if node is None:
            return None
        b.mark(node, kw, scope, key)
        return Built(node)


class ControlForm(CompositeForm):
    """A BT.CPP / Nav2 control node (:mod:`~consistnav_bt.engine.tree.controls`): a composite
    form whose children count is checked (``recovery`` takes exactly two)."""

    def __init__(self, control: controls.ControlType):
        super().__init__(control.keyword, control.description)
        self.control = control
        self.default_name = control.cls.__name__

    def make(self, b: Builder, name: str, nodes: list, values: dict[str, Any], scope: Scope,
             children_v: Seq) -> py_trees.behaviour.Behaviour | None:
        problem = self.control.count_problem(len(nodes))
        if problem:
            b.err(scope, children_v, "bad-structure", problem)
            return None
        return self.control.build(name, nodes, values)


def _duplicate_states(b: Builder, children_v: Seq, children: list[Built], scope: Scope) -> None:
    """Two ``state:`` branches for one state under one selector: the second can never run."""
    seen: dict[str, int] = {}
    for item, built in zip(children_v.items, children):
        if built.state is None:
            continue
        if built.state in seen:
            b.err(scope, item, "duplicate-state",
                      f"a second state: branch for {built.state} under this selector "
                      f"(the first is at line {seen[built.state]}); the second can never run")
        else:
            seen[built.state] = item.line


class DecoratorForm(Form):
    """A py_trees decorator: ``kw: A`` or ``kw: {name:, settings..., child: A}``."""

    def __init__(self, decorator: DecoratorType):
        self.decorator = decorator
        self.keyword, self.description = decorator.keyword, decorator.description

    def bare_message(self) -> str:
        return f"{self.keyword} needs exactly one child: {self.keyword}: A"

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        d = self.decorator
        own = ("name", "child", *d.params)
        if isinstance(value, Map) and any(k in own for k in value.keys()):
            cfg = value
            ok = b.unknown_keys(cfg, own, scope, d.keyword)
            child_v = cfg.get("child")
            if child_v is None:
                b.err(scope, key, "missing-key", f"{d.keyword} has no 'child'")
                return None
        elif isinstance(value, Seq):
            b.err(scope, value, "bad-structure",
                      f"{d.keyword} is a decorator: exactly one child, not a list "
                      f"(wrap the children in a sequence)")
            return None
        elif value is None or (isinstance(value, Scalar) and value.value is None):
            b.err(scope, key, "bad-structure", f"{d.keyword} is a decorator: it needs exactly one child")
            return None
        else:
            cfg, child_v, ok = Map([], key.line, key.col), value, True
        name = b.name(cfg, scope, d.cls.__name__)
        ok &= name is not BAD
        settings: dict[str, Any] = {}
        for sname, spec in d.params.items():
            sv = cfg.get(sname)
            if sv is None:
                if sname in d.required:
                    example = f"{d.keyword}: {{{sname}: N, child: A}}"
                    b.err(scope, key, "missing-key", f"{d.keyword} needs '{sname}': {example}")
                    ok = False
                else:
                    settings[sname] = spec.default
                continue
            x = b.loader.setting(sv, spec, f"{d.keyword}.{sname}", scope)
            if x is BAD:
                ok = False
            elif d.keyword == "repeat" and x == 0:
                b.err(scope, sv, "param-value", "repeat.num_success: 0 would never run the "
                                                    "child; use a count >= 1, or -1 for ever")
                ok = False
            else:
                settings[sname] = x
        if isinstance(child_v, Seq):
            b.err(scope, child_v, "bad-structure",
                      f"{d.keyword} is a decorator: exactly one child, not a list "
                      f"(wrap the children in a sequence)")
            return None
        child = b.node(child_v, scope, ctx)
        if child is None or not ok:
            return None
        node = d.build(name, child.node, settings)
        b.mark(node, d.keyword, scope, key, settings or None)
        return Built(node)


class SubtreeForm(Form):
    """``subtree: NAME`` or ``subtree: {ref: NAME, params: {...}, name: ...}``."""

    keyword = "subtree"
    description = "the root of another tree file, with its own params overridden"

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        params_v: Value | None = None
        cfg: Map | None = None
        if isinstance(value, Scalar) and isinstance(value.value, str):
            ref_v = value
        elif isinstance(value, Map):
            cfg = value
            ok = b.unknown_keys(cfg, ("ref", "params", "name"), scope, "subtree")
            ref_v = cfg.get("ref")
            if ref_v is None:
                b.err(scope, key, "missing-key", "subtree has no 'ref' (the name under subtrees:)")
                return None
            if not ok:
                return None
            params_v = cfg.get("params")
        else:
            b.err(scope, value if value is not None else key, "bad-structure",
                      f"subtree takes a name, subtree: guards, or subtree: {{ref: guards, params: ...}}; "
                      f"got {describe(value)}")
            return None
        if not (isinstance(ref_v, Scalar) and isinstance(ref_v.value, str)):
            b.err(scope, ref_v, "param-type", f"subtree ref: expected a name, got {describe(ref_v)}")
            return None
        ref = ref_v.value
        f = scope.file
        if ref not in f.subtrees:
            declared = ", ".join(sorted(f.subtrees)) or "none"
            b.err(scope, ref_v, "subtree-not-found",
                      f"no subtree named '{ref}' under subtrees: of {f.shown}"
                      f"{did_you_mean(ref, f.subtrees)} (declared: {declared})")
            return None
        target = f.subtrees[ref]
        if target is None:
            return None  # its missing file is reported where it is declared
        key_path = target.resolve()
        chain = [x.key for x in b.loader.stack]
        if key_path in chain:
            names = [x.shown for x in b.loader.stack[chain.index(key_path):]] + [f.subtree_shown[ref]]
            b.err(scope, ref_v, "subtree-cycle",
                      f"subtrees include each other: {' -> '.join(names)}")
            return None
        sub = b.loader.subtree_file(f, ref, ref_v)
        if sub is None or not sub.ok:
            return None
        include, include_origin, ok = {}, {}, True
        if params_v is not None and not (isinstance(params_v, Scalar) and params_v.value is None):
            if not isinstance(params_v, Map):
                b.err(scope, params_v, "bad-structure",
                          f"subtree params are a mapping of name: value, not {describe(params_v)}")
                return None
            for k, v in params_v.pairs:
                if k.value not in sub.params:
                    b.err(scope, k, "undefined-ref",
                              f"subtree '{ref}' ({sub.shown}) has no param '{k.value}'"
                              f"{did_you_mean(k.value, sub.params)}")
                    ok = False
                    continue
                x = b.loader.resolve(v, scope)
                if x is BAD:
                    ok = False
                    continue
                problem = None if sub.params[k.value] is BAD else kind_mismatch(sub.params[k.value], x)
                if problem:
                    b.err(scope, v, "param-type", f"subtree '{ref}' param '{k.value}': {problem}")
                    ok = False
                    continue
                include[k.value] = x
                include_origin[k.value] = f"{f.root_shown}:{k.line}"
        name = b.name(cfg, scope, "") if cfg is not None else ""
        if name is BAD or not ok:
            return None
        sub_scope = b.loader.scope(sub, include, include_origin)
        b.loader.stack.append(sub)
        try:
            built = b.node(sub.root, sub_scope, ctx)
        finally:
            b.loader.stack.pop()
        if built is None:
            return None
        if name:
            built.node.name = name
        built.node.subtree = ref
        return built


class StateForm(Form):
    """``state: {is: STATE, name: ..., children: [...]}``: runs its children only in STATE."""

    keyword = "state"
    description = "runs its children only while the executive state is the one named"

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        if not isinstance(value, Map):
            b.err(scope, value if value is not None else key, "bad-structure",
                      f"state takes a mapping: state: {{is: SEARCH, children: [...]}}; got {describe(value)}")
            return None
        ok = b.unknown_keys(value, ("is", "name", "children"), scope, "state")
        is_v, children_v = value.get("is"), value.get("children")
        if is_v is None:
            b.err(scope, key, "missing-key", "state has no 'is' (the state it runs in)")
            ok = False
        if children_v is None:
            b.err(scope, key, "missing-key", "state has no 'children'")
            ok = False
        state = b.state_name(is_v, scope, "state is") if is_v is not None else BAD
        ok &= state is not BAD
        name = b.name(value, scope, state if isinstance(state, str) else "state")
        ok &= name is not BAD
        if ok:
            b.graph.add_branch(Branch(state, scope.file.root_shown, key.line, key.col))
        inner = Ctx(state=state if ok else ctx.state)
        children = b.children(children_v, scope, inner, f"state {state}", key) \
            if children_v is not None else None
        if children is None or not ok:
            return None
        node = builtins.state_branch(state, [c.node for c in children], name=name)
        b.mark(node, "state", scope, key)
        b.mark(node.children[0], "state", scope, key, {"state": state})
        return Built(node, state=state)


class TransitionForm(Form):
    """``transition: STATE`` or ``transition: {to: STATE, reason: why, name: ...}``."""

    keyword = "transition"
    description = "sets the executive state; always SUCCESS"

    def compile(self, b: Builder, key: Scalar, value: Value, scope: Scope, ctx: Ctx) -> Built | None:
        if isinstance(value, Scalar) and isinstance(value.value, str):
            cfg, to_v = Map([], key.line, key.col), value
            ok = True
        elif isinstance(value, Map):
            cfg = value
            ok = b.unknown_keys(cfg, ("to", "reason", "name"), scope, "transition")
            to_v = cfg.get("to")
            if to_v is None:
                b.err(scope, key, "missing-key", "transition has no 'to' (the state to enter)")
                return None
        else:
            b.err(scope, value if value is not None else key, "bad-structure",
                      f"transition takes a state, transition: SUSPECT, or "
                      f"transition: {{to: SUSPECT, reason: why}}; got {describe(value)}")
            return None
        to = b.state_name(to_v, scope, "transition to")
        ok &= to is not BAD
        reason: Any = "transition"
        if cfg.get("reason") is not None:
            reason = b.loader.setting(cfg.get("reason"), Param(str, "", ""), "transition reason", scope)
            ok &= reason is not BAD
        name = b.name(cfg, scope, f"to {to}")
        ok &= name is not BAD
        if not ok:
            return None
        node = builtins.Transition(name=name, to=to, reason=reason)
        b.mark(node, "transition", scope, key, {"to": to, "reason": reason})
        sources = frozenset({ctx.state}) if ctx.state else frozenset(states.STATES)
        b.graph.add_edges(sources, to, EdgeOrigin(TRANSITION, name, scope.file.root_shown, key.line, key.col))
        return Built(node)


_COMPOSITE_DESCRIPTIONS = {
    "sequence": "run the children in order while they succeed",
    "selector": "run the children in order until one does not fail",
    "parallel": "tick every child each time",
}

#: Every built-in form, in the order the format lists them.
FORMS: tuple[Form, ...] = (
    *(CompositeForm(kw, _COMPOSITE_DESCRIPTIONS[kw]) for kw in _COMPOSITE_DESCRIPTIONS),
    *(ControlForm(c) for c in controls.CONTROLS.values()),
    *(DecoratorForm(d) for d in DECORATORS.values()),
    SubtreeForm(), StateForm(), TransitionForm(),
)
