"""The compiler: a YAML tree file (and its subtrees) to a plain ``py_trees.trees.BehaviourTree``.

:func:`compile_file` and :func:`compile_text` read a file in the format of TREE_FORMAT.md,
check it against the registry (:mod:`consistnav_bt.tree.registry`), and build the tree out
of py_trees' own composites and decorators and the registered leaves. Nothing of the compiler
stays in the tick path: the result is the tree a user would have built by hand. Each node
carries plain attributes for snapshots and replay, read at no cost while ticking:

``node.source``     ``(file, line, col)`` where the node is written
``node.node_type``  the leaf type (``"AntiSpin"``) or the keyword (``"sequence"``, ``"state"``, ...)
``node.params``     a leaf's resolved params (a dict)

Every problem of a run is collected as a :class:`~consistnav_bt.tree.diagnostics.Diagnostic`
at the place it is written, and all of them are raised together as one
:class:`~consistnav_bt.tree.diagnostics.TreeError`. The ``state-graph`` analysis runs once
the rest of the tree is free of errors (a half-built graph would give spurious findings).

Params and their precedence, weakest first, for each file: the file's ``params:``; the
``params:`` of the ``subtree:`` node including it (resolved in the including file's scope);
``--set`` overrides (``overrides=``) of a name the file defines. An override of a name that
no loaded file defines is ``undefined-ref``, reported against :data:`COMMAND_LINE`.

>>> ct = compile_text("version: 1\\nname: t\\nroot: {sequence: [Success, Success]}\\n")
>>> [c.name for c in ct.root.children]
['Success', 'Success']
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import OneShotPolicy, ParallelPolicy

from consistnav_bt import states
from consistnav_bt.behaviour import Param, ParamError
from consistnav_bt.tree import builtins, controls
from consistnav_bt.tree.diagnostics import COMMAND_LINE, Diagnostics, TreeError, did_you_mean
from consistnav_bt.tree.graph import Branch, EdgeOrigin, FORCED, TRANSITION, StateGraph, analyse
from consistnav_bt.tree.registry import PARAM_NAME, Registry, display_path, load_registry
from consistnav_bt.yaml_source import TREE_CODES, Map, Scalar, Seq, Value, describe, parse, read_source

#: The only format version.
VERSION = 1

#: Top-level keys of a tree file (``extends`` is this project's extension of TREE_FORMAT.md:
#: a variant names the tree it derives from and replaces only what differs).
TOP_KEYS = ("version", "name", "description", "extends", "params", "subtrees", "root")

#: A tree's name.
TREE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

#: A ``$name`` reference (the whole scalar).
REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")

#: Compiling stops adding nodes past this many (a guard against alias or subtree blow-ups).
MAX_NODES = 20000

#: py_trees' composites, then the BT.CPP/Nav2 controls of :mod:`consistnav_bt.tree.controls`.
COMPOSITES = ("sequence", "selector", "parallel", *controls.CONTROLS)
PARALLEL_POLICIES = {"success_on_all": ParallelPolicy.SuccessOnAll,
                     "success_on_one": ParallelPolicy.SuccessOnOne}
COMPOSITE_SETTINGS: dict[str, dict[str, Param]] = {
    "sequence": {"memory": Param(bool, False, "resume from the running child (true) or "
                                              "re-tick from the first child (false)")},
    "selector": {"memory": Param(bool, False, "resume from the running child (true) or "
                                              "re-tick from the first child (false)")},
    "parallel": {"policy": Param(str, "success_on_all", "SUCCESS when all children succeed, "
                                 "or when one does", choices=tuple(PARALLEL_POLICIES))},
    **{kw: c.params for kw, c in controls.CONTROLS.items()},
}


@dataclass(frozen=True)
class DecoratorType:
    """A decorator keyword: its py_trees class, its settings and which are required."""

    keyword: str
    cls: type
    description: str
    params: dict[str, Param] = field(default_factory=dict)
    required: frozenset[str] = frozenset()

    def build(self, name: str, child, settings: dict[str, Any]):
        kwargs = dict(settings)
        if self.keyword == "one_shot":
            kwargs["policy"] = ONE_SHOT_POLICIES[kwargs["policy"]]
        return self.cls(name=name, child=child, **kwargs)


ONE_SHOT_POLICIES = {"on_completion": OneShotPolicy.ON_COMPLETION,
                     "on_successful_completion": OneShotPolicy.ON_SUCCESSFUL_COMPLETION}

_D = py_trees.decorators
DECORATORS: dict[str, DecoratorType] = {d.keyword: d for d in (
    DecoratorType("inverter", _D.Inverter, "SUCCESS <-> FAILURE"),
    DecoratorType("retry", _D.Retry, "re-run the child after a FAILURE, up to num_failures times",
                  {"num_failures": Param(int, 1, "failures allowed before FAILURE", range=(1, None))},
                  frozenset({"num_failures"})),
    DecoratorType("repeat", _D.Repeat, "re-run the child after a SUCCESS until num_success successes",
                  {"num_success": Param(int, 1, "successes needed (-1: for ever)", range=(-1, None))},
                  frozenset({"num_success"})),
    DecoratorType("failure_is_success", _D.FailureIsSuccess, "FAILURE -> SUCCESS"),
    DecoratorType("success_is_failure", _D.SuccessIsFailure, "SUCCESS -> FAILURE"),
    DecoratorType("failure_is_running", _D.FailureIsRunning, "FAILURE -> RUNNING"),
    DecoratorType("running_is_failure", _D.RunningIsFailure, "RUNNING -> FAILURE"),
    DecoratorType("running_is_success", _D.RunningIsSuccess, "RUNNING -> SUCCESS"),
    DecoratorType("success_is_running", _D.SuccessIsRunning, "SUCCESS -> RUNNING"),
    DecoratorType("timeout", _D.Timeout, "FAILURE if the child runs longer than duration seconds",
                  {"duration": Param(float, 5.0, "seconds", range=(0.0, None))},
                  frozenset({"duration"})),
    DecoratorType("one_shot", _D.OneShot, "run the child to completion once, then keep its status",
                  {"policy": Param(str, "on_completion", "on_completion or on_successful_completion",
                                   choices=tuple(ONE_SHOT_POLICIES))}),
)}

DECORATORS.update({kw: DecoratorType(kw, cls, desc, params, required)
                   for kw, (cls, desc, params, required) in controls.DECORATORS.items()})

#: Every lower-case keyword of the format.
KEYWORDS = (*COMPOSITES, *DECORATORS, "subtree", "state", "transition")


@dataclass
class CompiledTree:
    """A compiled tree and what the compiler learnt about it.

    Attributes:
        tree: the :class:`py_trees.trees.BehaviourTree`.
        root: its root behaviour.
        graph: the :class:`~consistnav_bt.tree.graph.StateGraph`.
        sources: ``{path: text}`` of the root file and every subtree file.
        params: the root file's resolved params.
        name, description: from the root file.
        path: the root file as given.
        diagnostics: warnings (a compiled tree has no errors).
    """

    tree: py_trees.trees.BehaviourTree
    root: py_trees.behaviour.Behaviour
    graph: StateGraph
    sources: dict[str, str]
    params: dict[str, Any]
    name: str
    description: str
    path: str
    diagnostics: list = field(default_factory=list)


# -- entry points -----------------------------------------------------------------------------
def compile_file(path: str | os.PathLike, overrides: dict[str, Any] | None = None,
                 registry: Registry | None = None, *, check_state_graph: bool = True) -> CompiledTree:
    """Compile a tree file; raises :class:`TreeError` with every problem found.

    Args:
        path: the tree file (subtree paths are relative to it).
        overrides: ``--set`` values, ``{param: value}``.
        registry: the leaf types; default :func:`load_registry` ``()``.
        check_state_graph: run the ``state-graph`` analysis (tests of single node forms, and
            tools looking at a fragment of an executive, turn it off).
    """
    path_str = str(path)
    diags = Diagnostics()
    text = read_text(Path(path), path_str, diags, code="file-not-found")
    if text is None:
        raise TreeError(diags)
    return compile_text(text, path=path_str, base_dir=Path(path).parent, overrides=overrides,
                        registry=registry, check_state_graph=check_state_graph, _diags=diags)


def compile_text(text: str, path: str = "<inline>.yaml", base_dir: str | os.PathLike | None = None,
                 overrides: dict[str, Any] | None = None, registry: Registry | None = None,
                 *, check_state_graph: bool = True, _diags: Diagnostics | None = None) -> CompiledTree:
    """Compile a tree given as text (``path`` names it in diagnostics; subtrees are
    relative to ``base_dir``, default the working directory)."""
    registry = registry if registry is not None else load_registry()
    diags = _diags if _diags is not None else Diagnostics()
    compiler = _Compiler(registry, dict(overrides or {}), diags)
    compiler.check_state_graph = check_state_graph
    try:
        return compiler.run(text, str(path), Path(base_dir) if base_dir is not None else Path("."))
    except RecursionError:
        diags.add(str(path), 1, 1, "bad-structure", "the tree is nested too deeply to compile")
        raise TreeError(diags) from None


def read_text(path: Path, shown: str, diags: Diagnostics, code: str, at=(0, 0)) -> str | None:
    """A tree file's text, through the bounded reader (:func:`~consistnav_bt.yaml_source.read_source`).

    A missing, unreadable or non-regular file is ``code``, reported at ``at`` (the including
    ``(file, line, col)``; ``(0, 0)`` for none); a file over 1 MB is ``yaml-too-large`` and
    one that is not UTF-8 ``yaml-syntax``, both in the file itself.
    """
    return read_source(path, shown, diags, code, at=at if at != (0, 0) else None,
                       codes=TREE_CODES, what="tree file")


# -- files and scopes -------------------------------------------------------------------------
@dataclass
class _File:
    """One loaded tree file, its header checked."""

    shown: str                                   # the path as diagnostics print it
    key: Path                                    # resolved, for cycle detection
    base: Path                                   # the folder its subtree paths are relative to
    text: str
    ok: bool = False
    name: str = ""
    description: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    param_at: dict[str, Scalar] = field(default_factory=dict)
    param_origin: dict[str, str] = field(default_factory=dict)    # name -> FILE:LINE of its value
    subtrees: dict[str, Path | None] = field(default_factory=dict)   # None: file missing
    subtree_shown: dict[str, str] = field(default_factory=dict)
    root: Value | None = None
    root_shown: str = ""                         # the file the root is written in (a base's, with extends)


@dataclass
class _Scope:
    """The params a node sees: its file's, after includes and overrides."""

    file: _File
    params: dict[str, Any]
    origin: dict[str, str]          # param -> where its value comes from (for messages)


@dataclass
class _Ctx:
    """What the compiler knows about the place of the node it is compiling."""

    state: str | None = None        # the innermost enclosing state: branch


@dataclass
class _Built:
    """A compiled node; ``state`` is set when it is a state: branch (through subtrees too)."""

    node: py_trees.behaviour.Behaviour
    state: str | None = None


class _Compiler:
    def __init__(self, registry: Registry, overrides: dict[str, Any], diags: Diagnostics):
        self.registry = registry
        self.overrides = overrides
        self.diags = diags
        self.files: dict[Path, _File] = {}
        self.sources: dict[str, str] = {}
        self.stack: list[_File] = []
        self.graph = StateGraph()
        self.count = 0
        self.too_large = False
        self.check_state_graph = True

    # -- run ----------------------------------------------------------------------------------
    def run(self, text: str, shown: str, base: Path) -> CompiledTree:
        key = (base / Path(shown).name).resolve() if shown else base.resolve()
        root_file = self._load_text(text, shown, key, base)
        built = None
        scope = None
        if root_file.ok:
            scope = self._scope(root_file, {}, {})
            self.stack.append(root_file)
            built = self._node(root_file.root, scope, _Ctx())
            self.stack.pop()
        self._check_overrides(root_file)
        self.diags.extend(self.registry.problems)
        if self.check_state_graph and not self.diags.has_errors:
            for f in analyse(self.graph):
                self.diags.add(f.file, f.line, f.col, "state-graph", f.message)
        if self.diags.has_errors or built is None or scope is None:
            if not self.diags.has_errors:  # cannot happen, but never return a half tree
                self.diags.add(shown, 1, 1, "bad-structure", "the tree could not be built")
            raise TreeError(_in_file_order(self.diags))
        tree = py_trees.trees.BehaviourTree(root=built.node)
        return CompiledTree(tree=tree, root=built.node, graph=self.graph, sources=dict(self.sources),
                            params=dict(scope.params), name=root_file.name,
                            description=root_file.description, path=shown,
                            diagnostics=list(self.diags))

    # -- files --------------------------------------------------------------------------------
    def _load_text(self, text: str, shown: str, key: Path, base: Path) -> _File:
        f = _File(shown=shown, key=key, base=base, text=text)
        self.files[key] = f
        self.sources[shown] = text
        doc = parse(text, shown, self.diags)
        if doc is None:
            if text.strip() and self.diags.has_errors:
                return f
            self.diags.add(shown, 1, 1, "bad-structure",
                           "the file is empty; a tree file is a mapping with version, name and root")
            return f
        if not isinstance(doc, Map):
            self.diags.add(shown, doc.line, doc.col, "bad-structure",
                           f"a tree file is a mapping with version, name and root, not {describe(doc)}")
            return f
        self._header(f, doc)
        f.ok = f.root is not None  # compile the root even after header errors: report all
        return f

    def _header(self, f: _File, doc: Map) -> bool:
        ok = True
        add = self.diags.add
        for k, _ in doc.pairs:
            if k.value not in TOP_KEYS:
                add(f.shown, k.line, k.col, "unknown-key",
                    f"unknown top-level key '{k.value}'{did_you_mean(k.value, TOP_KEYS)}; "
                    f"a tree file has {', '.join(TOP_KEYS)}")
                ok = False
        version = doc.get("version")
        if version is None:
            add(f.shown, doc.line, doc.col, "version", "version missing; write 'version: 1' first")
            ok = False
        elif not (isinstance(version, Scalar) and type(version.value) is int and version.value == VERSION):
            add(f.shown, version.line, version.col, "version",
                f"unsupported version {describe(version)}; only version 1 is accepted")
            ok = False
        name = doc.get("name")
        if name is None:
            add(f.shown, doc.line, doc.col, "missing-key", "the tree has no 'name'")
            ok = False
        elif not (isinstance(name, Scalar) and isinstance(name.value, str)):
            add(f.shown, name.line, name.col, "param-type", f"name: expected a string, got {describe(name)}")
            ok = False
        elif not TREE_NAME.match(name.value):
            add(f.shown, name.line, name.col, "param-value",
                f"name {name.value!r} must match [a-z][a-z0-9_]* (lower-case, digits, _)")
            ok = False
        else:
            f.name = name.value
        desc = doc.get("description")
        if desc is not None:
            if isinstance(desc, Scalar) and isinstance(desc.value, str):
                f.description = desc.value
            elif not (isinstance(desc, Scalar) and desc.value is None):
                add(f.shown, desc.line, desc.col, "param-type",
                    f"description: expected a string, got {describe(desc)}")
                ok = False
        ok &= self._file_params(f, doc.get("params"))
        ok &= self._file_subtrees(f, doc.get("subtrees"))
        root = doc.get("root")
        f.root, f.root_shown = root, f.shown
        if doc.get("extends") is not None:
            return self._extends(f, doc) and ok
        if root is None:
            add(f.shown, doc.line, doc.col, "missing-key", "the tree has no 'root' node")
            ok = False
        return ok

    def _extends(self, f: _File, doc: Map) -> bool:
        """``extends: BASE``: the base file's params, subtrees and root, with this file's
        ``params:`` overriding the base's values and its ``subtrees:`` replacing the base's
        entries of the same names (its ``root:``, if any, replacing the base's root).

        A variant can only override what the base defines: a param or a subtree name the
        base does not have is an error at the variant's key (a typo would otherwise be
        silently ignored), so a variant is the base plus its documented differences.
        """
        v = doc.get("extends")
        if not (isinstance(v, Scalar) and isinstance(v.value, str) and v.value.strip()):
            self.diags.add(f.shown, v.line, v.col, "param-type",
                           f"extends: expected the path of a tree file, got {describe(v)}")
            return False
        target = f.base / v.value
        if not target.is_file():
            why = "is not a file" if target.exists() else "does not exist"
            self.diags.add(f.shown, v.line, v.col, "subtree-not-found",
                           f"extends: {v.value} {why} (paths are relative to this file's folder)")
            return False
        key = target.resolve()
        chain = [x.key for x in self.stack] + [f.key]
        if key in chain:
            names = [x.shown for x in self.stack] + [f.shown, v.value]
            self.diags.add(f.shown, v.line, v.col, "subtree-cycle",
                           f"trees extend each other: {' -> '.join(names)}")
            return False
        shown = _shown_join(f.shown, f.base, v.value, self.stack)
        if key in self.files:
            base = self.files[key]
        else:
            text = read_text(target, shown, self.diags, "subtree-not-found",
                             at=(f.shown, v.line, v.col))
            if text is None:
                return False
            self.stack.append(f)
            try:
                base = self._load_text(text, shown, key, target.parent)
            finally:
                self.stack.pop()
        if not base.ok:
            return False
        ok = True
        own_params, own_subtrees = dict(f.params), dict(f.subtrees)
        for name in own_params:
            if name not in base.params:
                k = f.param_at[name]
                self.diags.add(f.shown, k.line, k.col, "undefined-ref",
                               f"param '{name}' is not a param of {base.shown}, which this tree "
                               f"extends{did_you_mean(name, base.params)}; a variant overrides "
                               f"the base's params only")
                ok = False
        params_v = doc.get("subtrees")
        for name in own_subtrees:
            if name not in base.subtrees:
                k = params_v.key(name) if isinstance(params_v, Map) else v
                self.diags.add(f.shown, k.line, k.col, "subtree-not-found",
                               f"subtree '{name}' is not declared by {base.shown}, which this "
                               f"tree extends{did_you_mean(name, base.subtrees)}; a variant "
                               f"replaces the base's subtrees only")
                ok = False
        f.params = {**base.params, **own_params}
        f.param_at = {**base.param_at, **f.param_at}
        f.param_origin = {**base.param_origin, **f.param_origin}
        f.subtrees = {**base.subtrees, **own_subtrees}
        f.subtree_shown = {**base.subtree_shown, **f.subtree_shown}
        if f.root is None:
            f.root, f.root_shown = base.root, base.root_shown
        if not f.description:
            f.description = base.description
        return ok

    def _file_params(self, f: _File, value: Value | None) -> bool:
        if value is None or (isinstance(value, Scalar) and value.value is None):
            return True
        if not isinstance(value, Map):
            self.diags.add(f.shown, value.line, value.col, "bad-structure",
                           f"params is a mapping of name: value, not {describe(value)}")
            return False
        ok = True
        for k, v in value.pairs:
            if not PARAM_NAME.match(k.value):
                self.diags.add(f.shown, k.line, k.col, "bad-structure",
                               f"param name {k.value!r} is not a name ([A-Za-z_][A-Za-z0-9_]*)")
                ok = False
                continue
            literal = self._literal(f, v, f"param '{k.value}'")
            ok &= literal is not _BAD
            f.params[k.value] = literal  # a bad value stays _BAD: its uses are not errors again
            f.param_at[k.value] = k
            f.param_origin[k.value] = f"{f.shown}:{k.line}"
        return ok

    def _literal(self, f: _File, v: Value, what: str) -> Any:
        """A file param's value: a scalar or a list of scalars; ``$$x`` reads as ``$x``."""
        if isinstance(v, Map):
            self.diags.add(f.shown, v.line, v.col, "param-type",
                           f"{what}: a tree param is a scalar or a list, not a mapping")
            return _BAD
        if isinstance(v, Seq):
            out = []
            for item in v.items:
                if not isinstance(item, Scalar):
                    self.diags.add(f.shown, item.line, item.col, "param-type",
                                   f"{what}: a list param holds scalars, not {describe(item)}")
                    return _BAD
                x = self._literal(f, item, what)
                if x is _BAD:
                    return _BAD
                out.append(x)
            return out
        x = v.value
        if isinstance(x, str) and x.startswith("$"):
            if x.startswith("$$"):
                return x[1:]
            self.diags.add(f.shown, v.line, v.col, "bad-structure",
                           f"{what}: a param's value cannot be a reference ({x}); "
                           f"write $${x[1:]} for a literal string")
            return _BAD
        if not isinstance(x, (str, int, float, bool, type(None))):
            return str(x)  # dates and the like: as text
        return x

    def _file_subtrees(self, f: _File, value: Value | None) -> bool:
        if value is None or (isinstance(value, Scalar) and value.value is None):
            return True
        if not isinstance(value, Map):
            self.diags.add(f.shown, value.line, value.col, "bad-structure",
                           f"subtrees is a mapping of name: path, not {describe(value)}")
            return False
        ok = True
        for k, v in value.pairs:
            if not PARAM_NAME.match(k.value):
                self.diags.add(f.shown, k.line, k.col, "bad-structure",
                               f"subtree name {k.value!r} is not a name ([A-Za-z_][A-Za-z0-9_]*)")
                ok = False
                continue
            if not (isinstance(v, Scalar) and isinstance(v.value, str) and v.value.strip()):
                self.diags.add(f.shown, v.line, v.col, "param-type",
                               f"subtree '{k.value}': expected a file path, got {describe(v)}")
                ok = False
                continue
            target = f.base / v.value
            f.subtree_shown[k.value] = _shown_join(f.shown, f.base, v.value, self.stack)
            if not target.is_file():
                why = "is not a file" if target.exists() else "does not exist"
                self.diags.add(f.shown, v.line, v.col, "subtree-not-found",
                               f"subtree '{k.value}': {v.value} {why} (paths are relative to "
                               f"this file's folder)")
                f.subtrees[k.value] = None
                ok = False
                continue
            f.subtrees[k.value] = target
        return ok

    def _subtree_file(self, parent: _File, ref: str, at: Scalar) -> _File | None:
        target = parent.subtrees.get(ref)
        if target is None:
            return None
        key = target.resolve()
        if key in self.files:
            return self.files[key]
        shown = parent.subtree_shown[ref]
        text = read_text(target, shown, self.diags, "subtree-not-found",
                         at=(parent.shown, at.line, at.col))
        if text is None:
            return None
        return self._load_text(text, shown, key, target.parent)

    # -- scopes -------------------------------------------------------------------------------
    def _scope(self, f: _File, include: dict[str, Any], include_origin: dict[str, str]) -> _Scope:
        params = dict(f.params)
        origin = {k: f.param_origin[k] for k in params}
        params.update(include)
        origin.update(include_origin)
        for k, v in self.overrides.items():
            if k in f.params:
                params[k] = v
                origin[k] = "--set"
        return _Scope(f, params, origin)

    def _check_overrides(self, root: _File) -> None:
        for k, v in self.overrides.items():
            defined = [f for f in self.files.values() if k in f.params]
            if not defined:
                every = {p for f in self.files.values() for p in f.params}
                self.diags.add(COMMAND_LINE, 0, 0, "undefined-ref",
                               f"--set {k}={_show(v)}: no param named '{k}' in {root.shown} or its "
                               f"subtrees{did_you_mean(k, every)}")
                continue
            for f in defined:
                if f.params[k] is _BAD:
                    continue
                problem = _kind_mismatch(f.params[k], v)
                if problem:
                    self.diags.add(COMMAND_LINE, 0, 0, "param-type",
                                   f"--set {k}={_show(v)}: {problem} (param '{k}' of {f.shown} is "
                                   f"{_show(f.params[k])})")

    # -- values -------------------------------------------------------------------------------
    def _resolve(self, v: Value, scope: _Scope) -> Any:
        """The value of a node setting or leaf param: ``$name`` replaced, ``$$`` unescaped."""
        if isinstance(v, Seq):
            out = [self._resolve(item, scope) for item in v.items]
            return _BAD if any(x is _BAD for x in out) else out
        if isinstance(v, Map):
            out = {k.value: self._resolve(item, scope) for k, item in v.pairs}
            return _BAD if any(x is _BAD for x in out.values()) else out
        x = v.value
        if isinstance(x, str) and x.startswith("$"):
            if x.startswith("$$"):
                return x[1:]
            m = REF.match(x)
            if m is None:
                self._err(scope, v, "undefined-ref",
                          f"{x!r} is not a param reference ($ and a name); write $${x[1:]} for a "
                          f"literal string")
                return _BAD
            name = m.group(1)
            if name not in scope.params:
                self._err(scope, v, "undefined-ref",
                          f"no param '{name}' in scope of {scope.file.root_shown}"
                          f"{did_you_mean(name, scope.params)}")
                return _BAD
            return scope.params[name]  # may be _BAD: already reported where it is set
        if not isinstance(x, (str, int, float, bool, type(None))):
            return str(x)
        return x

    def _setting(self, v: Value, spec: Param, what: str, scope: _Scope) -> Any:
        """A checked and converted setting (composite memory, decorator counts, names...)."""
        x = self._resolve(v, scope)
        if x is _BAD:
            return _BAD
        problem = spec.check(x)
        if problem is not None:
            self._err(scope, v, problem[0], f"{what}: {problem[1]}{_via(v, scope)}")
            return _BAD
        return spec.convert(x)

    def _name(self, cfg: Map, scope: _Scope, default: str) -> Any:
        v = cfg.get("name")
        if v is None:
            return default
        x = self._resolve(v, scope)
        if x is _BAD:
            return _BAD
        if not isinstance(x, str) or not x.strip():
            self._err(scope, v, "param-type", f"name: expected a non-empty string, got {describe(v)}")
            return _BAD
        return x

    def _err(self, scope: _Scope, at: Value | Scalar, code: str, message: str) -> None:
        self.diags.add(scope.file.root_shown, at.line, at.col, code, message)

    def _unknown_keys(self, cfg: Map, allowed, scope: _Scope, what: str) -> bool:
        ok = True
        for k, _ in cfg.pairs:
            if k.value not in allowed:
                self._err(scope, k, "unknown-key",
                          f"{what} has no key '{k.value}'{did_you_mean(k.value, allowed)}; "
                          f"it takes {', '.join(allowed)}")
                ok = False
        return ok

    # -- nodes --------------------------------------------------------------------------------
    def _node(self, v: Value | None, scope: _Scope, ctx: _Ctx) -> _Built | None:
        if self.too_large:
            return None
        self.count += 1
        if self.count > MAX_NODES:
            self.too_large = True
            at = v if v is not None else Scalar(None, 1, 1)
            self._err(scope, at, "bad-structure",
                      f"the tree has more than {MAX_NODES} nodes (aliases or subtrees that multiply?)")
            return None
        if isinstance(v, Scalar):
            if isinstance(v.value, str):
                return self._bare(v, scope, ctx)
            self._err(scope, v, "bad-structure",
                      f"expected a node (a leaf type name or a mapping), got {describe(v)}")
            return None
        if isinstance(v, Seq):
            self._err(scope, v, "bad-structure",
                      "a list where a node is expected; put the list under a composite, "
                      "e.g. sequence: [A, B]")
            return None
        if v is None:
            return None
        if len(v) != 1:
            keys = ", ".join(v.keys()) or "none"
            hint = ""
            if any(k in KEYWORDS for k in v.keys()):
                hint = "; a node's settings go inside its keyword, e.g. sequence: {name: s, children: [...]}"
            self._err(scope, v, "bad-structure",
                      f"a node is a mapping with exactly one key, this one has {len(v)} ({keys}){hint}")
            return None
        key, value = v.pairs[0]
        kw = key.value
        if kw in COMPOSITES:
            return self._composite(kw, key, value, scope, ctx)
        if kw in DECORATORS:
            return self._decorator(DECORATORS[kw], key, value, scope, ctx)
        if kw == "subtree":
            return self._subtree(key, value, scope, ctx)
        if kw == "state":
            return self._state(key, value, scope, ctx)
        if kw == "transition":
            return self._transition(key, value, scope, ctx)
        return self._leaf(key, value, scope, ctx)

    def _bare(self, v: Scalar, scope: _Scope, ctx: _Ctx) -> _Built | None:
        word = v.value
        if word in COMPOSITES:
            self._err(scope, v, "bad-structure", f"{word} needs children: {word}: [A, B]")
            return None
        if word in DECORATORS:
            self._err(scope, v, "bad-structure", f"{word} needs exactly one child: {word}: A")
            return None
        if word in ("subtree", "state", "transition"):
            self._err(scope, v, "bad-structure", f"{word} needs a value, e.g. {_EXAMPLES[word]}")
            return None
        return self._leaf(v, None, scope, ctx)

    def _leaf(self, key: Scalar, value: Value | None, scope: _Scope, ctx: _Ctx) -> _Built | None:
        type_name = key.value
        lt = self.registry.get(type_name)
        if lt is None:
            pool = [*self.registry.names(), *KEYWORDS]
            self._err(scope, key, "unknown-node",
                      f"no behaviour named '{type_name}'{did_you_mean(type_name, pool)}")
            return None
        if value is None or (isinstance(value, Scalar) and value.value is None):
            cfg = Map([], key.line, key.col)
        elif isinstance(value, Map):
            cfg = value
        elif isinstance(value, Seq):
            self._err(scope, value, "bad-structure",
                      f"{type_name} is a leaf: it has no children; its value is a mapping of params")
            return None
        else:
            self._err(scope, value, "bad-structure",
                      f"the params of {type_name} are a mapping, e.g. {type_name}: {{param: value}}; "
                      f"got {describe(value)}")
            return None
        ok = True
        name = self._name(cfg, scope, type_name)
        ok &= name is not _BAD
        params: dict[str, Any] = {}
        for k, v in cfg.pairs:
            if k.value == "name":
                continue
            spec = lt.params.get(k.value)
            if spec is None:
                if k.value in ("children", "child"):
                    self._err(scope, k, "bad-structure", f"{type_name} is a leaf: it has no {k.value}")
                else:
                    declared = ", ".join(sorted(lt.params)) or "no params"
                    self._err(scope, k, "unknown-param",
                              f"{type_name} has no param '{k.value}'"
                              f"{did_you_mean(k.value, lt.params)} (it takes {declared})")
                ok = False
                continue
            x = self._setting(v, spec, f"{type_name}.{k.value}", scope)
            if x is _BAD:
                ok = False
                continue
            params[k.value] = x
        for pname in sorted(lt.required):
            if pname not in params and pname not in cfg:
                self._err(scope, key, "missing-key", f"{type_name} needs param '{pname}' "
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
            self._err(scope, at, exc.code if exc.code in ("param-type", "param-value", "unknown-param")
                      else "leaf-init", f"{type_name}: {exc}")
            return None
        except Exception as exc:  # noqa: BLE001 - a user's leaf may raise anything
            self._err(scope, key, "leaf-init",
                      f"{type_name}({_short_params(params)}) raised {type(exc).__name__}: "
                      f"{' '.join(str(exc).split())}")
            return None
        self._mark(node, type_name, scope, key, params)
        self._forced(lt, params, node.name, scope, key, ctx)
        return _Built(node)

    def _forced(self, lt, params, node_name, scope, key, ctx) -> None:
        try:
            edges = lt.forced_edges(params)
            edges = [(frozenset(states.expand(src)), dst) for src, dst in edges]
        except Exception as exc:  # noqa: BLE001
            self._err(scope, key, "leaf-init",
                      f"{lt.name}.forced_edges raised {type(exc).__name__}: {exc}")
            return
        for src, dst in edges:
            bad = sorted(s for s in (set(src) | {dst}) if s not in states.STATES)
            if bad:
                self._err(scope, key, "unknown-state",
                          f"{lt.name} declares a forced edge with unknown state(s) "
                          f"{', '.join(bad)}; states are {', '.join(states.STATES)}")
                continue
            if ctx.state is not None and src == frozenset(states.STATES):
                src = frozenset({ctx.state})
            self.graph.add_edges(src, dst, EdgeOrigin(FORCED, node_name, scope.file.root_shown,
                                                      key.line, key.col))

    def _mark(self, node, node_type: str, scope: _Scope, at: Scalar | Value,
              params: dict[str, Any] | None = None) -> None:
        node.source = (scope.file.root_shown, at.line, at.col)
        node.node_type = node_type
        if params is not None:
            node.params = params

    def _children(self, v: Value, scope: _Scope, ctx: _Ctx, what: str, at) -> list[_Built] | None:
        if not isinstance(v, Seq):
            self._err(scope, v, "bad-structure", f"the children of {what} are a list, not {describe(v)}")
            return None
        if not v.items:
            self._err(scope, v, "bad-structure", f"{what} has no children; give it at least one")
            return None
        built = [self._node(item, scope, ctx) for item in v.items]
        if any(b is None for b in built):
            return None
        return built  # type: ignore[return-value]

    def _composite(self, kw: str, key: Scalar, value: Value, scope: _Scope, ctx: _Ctx) -> _Built | None:
        settings = COMPOSITE_SETTINGS[kw]
        control = controls.CONTROLS.get(kw)
        default_name = control.cls.__name__ if control else kw.capitalize()
        if isinstance(value, Seq):
            cfg, children_v = Map([], key.line, key.col), value
        elif isinstance(value, Map):
            cfg = value
            ok = self._unknown_keys(cfg, ("name", *settings, "children"), scope, kw)
            children_v = cfg.get("children")
            if children_v is None:
                self._err(scope, key, "missing-key", f"{kw} has no 'children'")
                return None
            if not ok:
                self._children(children_v, scope, ctx, kw, key)  # still report inside errors
                return None
        else:
            self._err(scope, value if value is not None else key, "bad-structure",
                      f"{kw} needs children: {kw}: [A, B] or {kw}: {{children: [A, B]}}; "
                      f"got {describe(value)}")
            return None
        ok = True
        name = self._name(cfg, scope, default_name)
        ok &= name is not _BAD
        values: dict[str, Any] = {}
        for sname, spec in settings.items():
            sv = cfg.get(sname)
            values[sname] = spec.default if sv is None else self._setting(sv, spec, f"{kw}.{sname}", scope)
            ok &= values[sname] is not _BAD
        children = self._children(children_v, scope, ctx, kw, key)
        if children is None or not ok:
            return None
        if kw == "selector":
            self._duplicate_states(children_v, children, scope)
        nodes = [c.node for c in children]
        if control is not None:
            problem = control.count_problem(len(nodes))
            if problem:
                self._err(scope, children_v, "bad-structure", problem)
                return None
            node = control.build(name, nodes, values)
        elif kw == "parallel":
            node = py_trees.composites.Parallel(name=name, policy=PARALLEL_POLICIES[values["policy"]](),
                                                children=nodes)
        elif kw == "selector":
            node = py_trees.composites.Selector(name=name, memory=values["memory"], children=nodes)
        else:
            node = py_trees.composites.Sequence(name=name, memory=values["memory"], children=nodes)
        self._mark(node, kw, scope, key)
        return _Built(node)

    def _duplicate_states(self, children_v: Seq, children: list[_Built], scope: _Scope) -> None:
        seen: dict[str, int] = {}
        for item, built in zip(children_v.items, children):
            if built.state is None:
                continue
            if built.state in seen:
                self._err(scope, item, "duplicate-state",
                          f"a second state: branch for {built.state} under this selector "
                          f"(the first is at line {seen[built.state]}); the second can never run")
            else:
                seen[built.state] = item.line

    def _decorator(self, d: DecoratorType, key: Scalar, value: Value, scope: _Scope,
                   ctx: _Ctx) -> _Built | None:
        own = ("name", "child", *d.params)
        if isinstance(value, Map) and any(k in own for k in value.keys()):
            cfg = value
            ok = self._unknown_keys(cfg, own, scope, d.keyword)
            child_v = cfg.get("child")
            if child_v is None:
                self._err(scope, key, "missing-key", f"{d.keyword} has no 'child'")
                return None
        elif isinstance(value, Seq):
            self._err(scope, value, "bad-structure",
                      f"{d.keyword} is a decorator: exactly one child, not a list "
                      f"(wrap the children in a sequence)")
            return None
        elif value is None or (isinstance(value, Scalar) and value.value is None):
            self._err(scope, key, "bad-structure", f"{d.keyword} is a decorator: it needs exactly one child")
            return None
        else:
            cfg, child_v, ok = Map([], key.line, key.col), value, True
        name = self._name(cfg, scope, d.cls.__name__)
        ok &= name is not _BAD
        settings: dict[str, Any] = {}
        for sname, spec in d.params.items():
            sv = cfg.get(sname)
            if sv is None:
                if sname in d.required:
                    example = f"{d.keyword}: {{{sname}: N, child: A}}"
                    self._err(scope, key, "missing-key", f"{d.keyword} needs '{sname}': {example}")
                    ok = False
                else:
                    settings[sname] = spec.default
                continue
            x = self._setting(sv, spec, f"{d.keyword}.{sname}", scope)
            if x is _BAD:
                ok = False
            elif d.keyword == "repeat" and x == 0:
                self._err(scope, sv, "param-value", "repeat.num_success: 0 would never run the "
                                                    "child; use a count >= 1, or -1 for ever")
                ok = False
            else:
                settings[sname] = x
        if isinstance(child_v, Seq):
            self._err(scope, child_v, "bad-structure",
                      f"{d.keyword} is a decorator: exactly one child, not a list "
                      f"(wrap the children in a sequence)")
            return None
        child = self._node(child_v, scope, ctx)
        if child is None or not ok:
            return None
        node = d.build(name, child.node, settings)
        self._mark(node, d.keyword, scope, key, settings or None)
        return _Built(node)

    def _subtree(self, key: Scalar, value: Value, scope: _Scope, ctx: _Ctx) -> _Built | None:
        params_v: Value | None = None
        cfg: Map | None = None
        if isinstance(value, Scalar) and isinstance(value.value, str):
            ref_v = value
        elif isinstance(value, Map):
            cfg = value
            ok = self._unknown_keys(cfg, ("ref", "params", "name"), scope, "subtree")
            ref_v = cfg.get("ref")
            if ref_v is None:
                self._err(scope, key, "missing-key", "subtree has no 'ref' (the name under subtrees:)")
                return None
            if not ok:
                return None
            params_v = cfg.get("params")
        else:
            self._err(scope, value if value is not None else key, "bad-structure",
                      f"subtree takes a name, subtree: guards, or subtree: {{ref: guards, params: ...}}; "
                      f"got {describe(value)}")
            return None
        if not (isinstance(ref_v, Scalar) and isinstance(ref_v.value, str)):
            self._err(scope, ref_v, "param-type", f"subtree ref: expected a name, got {describe(ref_v)}")
            return None
        ref = ref_v.value
        f = scope.file
        if ref not in f.subtrees:
            declared = ", ".join(sorted(f.subtrees)) or "none"
            self._err(scope, ref_v, "subtree-not-found",
                      f"no subtree named '{ref}' under subtrees: of {f.shown}"
                      f"{did_you_mean(ref, f.subtrees)} (declared: {declared})")
            return None
        target = f.subtrees[ref]
        if target is None:
            return None  # its missing file is reported where it is declared
        key_path = target.resolve()
        chain = [x.key for x in self.stack]
        if key_path in chain:
            names = [x.shown for x in self.stack[chain.index(key_path):]] + [f.subtree_shown[ref]]
            self._err(scope, ref_v, "subtree-cycle",
                      f"subtrees include each other: {' -> '.join(names)}")
            return None
        sub = self._subtree_file(f, ref, ref_v)
        if sub is None or not sub.ok:
            return None
        include, include_origin, ok = {}, {}, True
        if params_v is not None and not (isinstance(params_v, Scalar) and params_v.value is None):
            if not isinstance(params_v, Map):
                self._err(scope, params_v, "bad-structure",
                          f"subtree params are a mapping of name: value, not {describe(params_v)}")
                return None
            for k, v in params_v.pairs:
                if k.value not in sub.params:
                    self._err(scope, k, "undefined-ref",
                              f"subtree '{ref}' ({sub.shown}) has no param '{k.value}'"
                              f"{did_you_mean(k.value, sub.params)}")
                    ok = False
                    continue
                x = self._resolve(v, scope)
                if x is _BAD:
                    ok = False
                    continue
                problem = None if sub.params[k.value] is _BAD else _kind_mismatch(sub.params[k.value], x)
                if problem:
                    self._err(scope, v, "param-type", f"subtree '{ref}' param '{k.value}': {problem}")
                    ok = False
                    continue
                include[k.value] = x
                include_origin[k.value] = f"{f.root_shown}:{k.line}"
        name = self._name(cfg, scope, "") if cfg is not None else ""
        if name is _BAD or not ok:
            return None
        sub_scope = self._scope(sub, include, include_origin)
        self.stack.append(sub)
        try:
            built = self._node(sub.root, sub_scope, ctx)
        finally:
            self.stack.pop()
        if built is None:
            return None
        if name:
            built.node.name = name
        built.node.subtree = ref
        return built

    def _state(self, key: Scalar, value: Value, scope: _Scope, ctx: _Ctx) -> _Built | None:
        if not isinstance(value, Map):
            self._err(scope, value if value is not None else key, "bad-structure",
                      f"state takes a mapping: state: {{is: SEARCH, children: [...]}}; got {describe(value)}")
            return None
        ok = self._unknown_keys(value, ("is", "name", "children"), scope, "state")
        is_v, children_v = value.get("is"), value.get("children")
        if is_v is None:
            self._err(scope, key, "missing-key", "state has no 'is' (the state it runs in)")
            ok = False
        if children_v is None:
            self._err(scope, key, "missing-key", "state has no 'children'")
            ok = False
        state = self._state_name(is_v, scope, "state is") if is_v is not None else _BAD
        ok &= state is not _BAD
        name = self._name(value, scope, state if isinstance(state, str) else "state")
        ok &= name is not _BAD
        if ok:
            self.graph.add_branch(Branch(state, scope.file.root_shown, key.line, key.col))
        inner = _Ctx(state=state if ok else ctx.state)
        children = self._children(children_v, scope, inner, f"state {state}", key) \
            if children_v is not None else None
        if children is None or not ok:
            return None
        node = builtins.state_branch(state, [c.node for c in children], name=name)
        self._mark(node, "state", scope, key)
        self._mark(node.children[0], "state", scope, key, {"state": state})
        return _Built(node, state=state)

    def _state_name(self, v: Value, scope: _Scope, what: str) -> Any:
        x = self._resolve(v, scope)
        if x is _BAD:
            return _BAD
        if not isinstance(x, str) or x not in states.STATES:
            shown = x if isinstance(x, str) else describe(v)
            self._err(scope, v, "unknown-state",
                      f"{what}: {shown!s} is not a state{did_you_mean(str(x), states.STATES)}; "
                      f"states are {', '.join(states.STATES)}")
            return _BAD
        return x

    def _transition(self, key: Scalar, value: Value, scope: _Scope, ctx: _Ctx) -> _Built | None:
        if isinstance(value, Scalar) and isinstance(value.value, str):
            cfg, to_v = Map([], key.line, key.col), value
            ok = True
        elif isinstance(value, Map):
            cfg = value
            ok = self._unknown_keys(cfg, ("to", "reason", "name"), scope, "transition")
            to_v = cfg.get("to")
            if to_v is None:
                self._err(scope, key, "missing-key", "transition has no 'to' (the state to enter)")
                return None
        else:
            self._err(scope, value if value is not None else key, "bad-structure",
                      f"transition takes a state, transition: SUSPECT, or "
                      f"transition: {{to: SUSPECT, reason: why}}; got {describe(value)}")
            return None
        to = self._state_name(to_v, scope, "transition to")
        ok &= to is not _BAD
        reason: Any = "transition"
        if cfg.get("reason") is not None:
            reason = self._setting(cfg.get("reason"), Param(str, "", ""), "transition reason", scope)
            ok &= reason is not _BAD
        name = self._name(cfg, scope, f"to {to}")
        ok &= name is not _BAD
        if not ok:
            return None
        node = builtins.Transition(name=name, to=to, reason=reason)
        self._mark(node, "transition", scope, key, {"to": to, "reason": reason})
        sources = frozenset({ctx.state}) if ctx.state else frozenset(states.STATES)
        self.graph.add_edges(sources, to, EdgeOrigin(TRANSITION, name, scope.file.root_shown, key.line, key.col))
        return _Built(node)


# -- small helpers ----------------------------------------------------------------------------
def _in_file_order(diags: Diagnostics) -> list:
    """Diagnostics grouped by file (in the order files were met), then by line and column."""
    order: dict[str, int] = {}
    for d in diags:
        order.setdefault(d.file, len(order))
    return sorted(diags, key=lambda d: (order[d.file], d.line, d.col))


class _Bad:
    def __repr__(self) -> str:
        return "<bad>"


_BAD: Any = _Bad()

_EXAMPLES = {"subtree": "subtree: guards", "state": "state: {is: SEARCH, children: [...]}",
             "transition": "transition: SUSPECT"}


def _via(v: Value, scope: _Scope) -> str:
    """`` (from $x, set at FILE:LINE)`` when a value came through a reference."""
    if isinstance(v, Scalar) and isinstance(v.value, str):
        m = REF.match(v.value)
        if m:
            return f" (from ${m.group(1)}, set at {scope.origin.get(m.group(1), '?')})"
    return ""


def _kind(x: Any) -> str:
    if isinstance(x, bool):
        return "bool"
    if isinstance(x, (int, float)):
        return "number"
    if x is None:
        return "null"
    if isinstance(x, list):
        return "list"
    return "str"


def _kind_mismatch(declared: Any, given: Any) -> str | None:
    """Why ``given`` cannot replace a param declared as ``declared`` (None when it can).

    Kinds are bool, number, str, list; a param declared null takes anything.
    """
    a, b = _kind(declared), _kind(given)
    if a == "null" or a == b:
        return None
    if a == "number" and b == "number":
        return None
    return f"expected {a} like the param's value, got {b} {_show(given)}"


def _show(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if x is None:
        return "null"
    return repr(x) if isinstance(x, str) else str(x)


def _short_params(params: dict[str, Any]) -> str:
    text = ", ".join(f"{k}={_show(v)}" for k, v in params.items())
    return text if len(text) < 120 else text[:117] + "..."


def _shown_join(parent_shown: str, base: Path, rel: str, stack) -> str:
    """How a subtree path prints: beside the including file's printed path when that path
    names a real folder (``trees/consistnav.yaml`` -> ``trees/subtrees/guards.yaml``), else
    relative to the working directory."""
    parent_dir = os.path.dirname(parent_shown) or "."
    try:
        same = not parent_shown.startswith("<") and Path(parent_dir).resolve() == base.resolve()
    except OSError:
        same = False
    if same:
        return os.path.normpath(os.path.join(parent_dir, rel))
    return display_path(base / rel)
