"""The loader: tree files to checked headers, params and scopes (the compiler's first phase).

As BehaviorTree.CPP separates loading a file from instantiating its nodes, the loader does
everything a tree *file* decides, before any node is built:

- read a file through the bounded reader (:func:`read_text`), parse it with positions, and
  check its header: ``version``, ``name``, ``description``, ``params``, ``subtrees`` and
  ``extends`` (a variant's base file, merged in: its params, subtrees and root);
- load subtree files when the builder first meets a ``subtree:`` node
  (:meth:`Loader.subtree_file`), keeping the include chain for cycle detection;
- make the *scope* a node sees (:meth:`Loader.scope`): its file's params, replaced by the
  including node's ``params:``, replaced by ``--set`` overrides of names the file defines;
  check the overrides (:meth:`Loader.check_overrides`);
- resolve a value in a scope (:meth:`Loader.resolve`: ``$name`` replaced, ``$$`` unescaped)
  and check a setting against its :class:`~consistnav_bt.engine.behaviour.Param`.

Every problem is a diagnostic at its place, collected in :attr:`Loader.diags`; a bad value
becomes :data:`BAD`, so its uses are not reported again.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from consistnav_bt.engine.behaviour import Param
from consistnav_bt.engine.tree.diagnostics import COMMAND_LINE, Diagnostics, did_you_mean
from consistnav_bt.engine.tree.format import PARAM_NAME, REF, TOP_KEYS, TREE_NAME, VERSION
from consistnav_bt.paths import display_path
from consistnav_bt.yaml_source import (TREE_CODES, Map, Scalar, Seq, Value, describe, parse,
                                       read_source)


class _Bad:
    def __repr__(self) -> str:
        return "<bad>"


#: A value that failed its check (already reported where it is written).
BAD: Any = _Bad()


def read_text(path: Path, shown: str, diags: Diagnostics, code: str, at=(0, 0)) -> str | None:
    """A tree file's text, through the bounded reader (:func:`~consistnav_bt.yaml_source.read_source`).

    A missing, unreadable or non-regular file is ``code``, reported at ``at`` (the including
    ``(file, line, col)``; ``(0, 0)`` for none); a file over 1 MB is ``yaml-too-large`` and
    one that is not UTF-8 ``yaml-syntax``, both in the file itself.
    """
    return read_source(path, shown, diags, code, at=at if at != (0, 0) else None,
                       codes=TREE_CODES, what="tree file")


@dataclass
class SourceFile:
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
class Scope:
    """The params a node sees: its file's, after includes and overrides."""

    file: SourceFile
    params: dict[str, Any]
    origin: dict[str, str]          # param -> where its value comes from (for messages)


class Loader:
    """The files of one compile run, their headers and the scopes of their nodes."""

    def __init__(self, overrides: dict[str, Any], diags: Diagnostics):
        self.overrides = overrides
        self.diags = diags
        self.files: dict[Path, SourceFile] = {}
        self.sources: dict[str, str] = {}
        self.stack: list[SourceFile] = []      # the include chain while building

    def load_text(self, text: str, shown: str, key: Path, base: Path) -> SourceFile:
        f = SourceFile(shown=shown, key=key, base=base, text=text)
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

    def _header(self, f: SourceFile, doc: Map) -> bool:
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

    def _extends(self, f: SourceFile, doc: Map) -> bool:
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
        shown = shown_join(f.shown, f.base, v.value, self.stack)
        if key in self.files:
            base = self.files[key]
        else:
            text = read_text(target, shown, self.diags, "subtree-not-found",
                             at=(f.shown, v.line, v.col))
            if text is None:
                return False
            self.stack.append(f)
            try:
                base = self.load_text(text, shown, key, target.parent)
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

    def _file_params(self, f: SourceFile, value: Value | None) -> bool:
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
            ok &= literal is not BAD
            f.params[k.value] = literal  # a bad value stays BAD: its uses are not errors again
            f.param_at[k.value] = k
            f.param_origin[k.value] = f"{f.shown}:{k.line}"
        return ok

    def _literal(self, f: SourceFile, v: Value, what: str) -> Any:
        """A file param's value: a scalar or a list of scalars; ``$$x`` reads as ``$x``."""
        if isinstance(v, Map):
            self.diags.add(f.shown, v.line, v.col, "param-type",
                           f"{what}: a tree param is a scalar or a list, not a mapping")
            return BAD
        if isinstance(v, Seq):
            out = []
            for item in v.items:
                if not isinstance(item, Scalar):
                    self.diags.add(f.shown, item.line, item.col, "param-type",
                                   f"{what}: a list param holds scalars, not {describe(item)}")
                    return BAD
                x = self._literal(f, item, what)
                if x is BAD:
                    return BAD
                out.append(x)
            return out
        x = v.value
        if isinstance(x, str) and x.startswith("$"):
            if x.startswith("$$"):
                return x[1:]
            self.diags.add(f.shown, v.line, v.col, "bad-structure",
                           f"{what}: a param's value cannot be a reference ({x}); "
                           f"write $${x[1:]} for a literal string")
            return BAD
        if not isinstance(x, (str, int, float, bool, type(None))):
            return str(x)  # dates and the like: as text
        return x

    def _file_subtrees(self, f: SourceFile, value: Value | None) -> bool:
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
            f.subtree_shown[k.value] = shown_join(f.shown, f.base, v.value, self.stack)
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

    def subtree_file(self, parent: SourceFile, ref: str, at: Scalar) -> SourceFile | None:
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
        return self.load_text(text, shown, key, target.parent)

    def scope(self, f: SourceFile, include: dict[str, Any], include_origin: dict[str, str]) -> Scope:
        params = dict(f.params)
        origin = {k: f.param_origin[k] for k in params}
        params.update(include)
        origin.update(include_origin)
        for k, v in self.overrides.items():
            if k in f.params:
                params[k] = v
                origin[k] = "--set"
        return Scope(f, params, origin)

    def check_overrides(self, root: SourceFile) -> None:
        for k, v in self.overrides.items():
            defined = [f for f in self.files.values() if k in f.params]
            if not defined:
                every = {p for f in self.files.values() for p in f.params}
                self.diags.add(COMMAND_LINE, 0, 0, "undefined-ref",
                               f"--set {k}={show(v)}: no param named '{k}' in {root.shown} or its "
                               f"subtrees{did_you_mean(k, every)}")
                continue
            for f in defined:
                if f.params[k] is BAD:
                    continue
                problem = kind_mismatch(f.params[k], v)
                if problem:
                    self.diags.add(COMMAND_LINE, 0, 0, "param-type",
                                   f"--set {k}={show(v)}: {problem} (param '{k}' of {f.shown} is "
                                   f"{show(f.params[k])})")

    def resolve(self, v: Value, scope: Scope) -> Any:
        """The value of a node setting or leaf param: ``$name`` replaced, ``$$`` unescaped."""
        if isinstance(v, Seq):
            out = [self.resolve(item, scope) for item in v.items]
            return BAD if any(x is BAD for x in out) else out
        if isinstance(v, Map):
            out = {k.value: self.resolve(item, scope) for k, item in v.pairs}
            return BAD if any(x is BAD for x in out.values()) else out
        x = v.value
        if isinstance(x, str) and x.startswith("$"):
            if x.startswith("$$"):
                return x[1:]
            m = REF.match(x)
            if m is None:
                self.err(scope, v, "undefined-ref",
                          f"{x!r} is not a param reference ($ and a name); write $${x[1:]} for a "
                          f"literal string")
                return BAD
            name = m.group(1)
            if name not in scope.params:
                self.err(scope, v, "undefined-ref",
                          f"no param '{name}' in scope of {scope.file.root_shown}"
                          f"{did_you_mean(name, scope.params)}")
                return BAD
            return scope.params[name]  # may be BAD: already reported where it is set
        if not isinstance(x, (str, int, float, bool, type(None))):
            return str(x)
        return x

    def setting(self, v: Value, spec: Param, what: str, scope: Scope) -> Any:
        """A checked and converted setting (composite memory, decorator counts, names...)."""
        x = self.resolve(v, scope)
        if x is BAD:
            return BAD
        problem = spec.check(x)
        if problem is not None:
            self.err(scope, v, problem[0], f"{what}: {problem[1]}{via(v, scope)}")
            return BAD
        return spec.convert(x)

    def err(self, scope: Scope, at: Value | Scalar, code: str, message: str) -> None:
        self.diags.add(scope.file.root_shown, at.line, at.col, code, message)


def in_file_order(diags: Diagnostics) -> list:
    """Diagnostics grouped by file (in the order files were met), then by line and column."""
    order: dict[str, int] = {}
    for d in diags:
        order.setdefault(d.file, len(order))
    return sorted(diags, key=lambda d: (order[d.file], d.line, d.col))


def via(v: Value, scope: Scope) -> str:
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


def kind_mismatch(declared: Any, given: Any) -> str | None:
    """Why ``given`` cannot replace a param declared as ``declared`` (None when it can).

    Kinds are bool, number, str, list; a param declared null takes anything.
    """
    a, b = _kind(declared), _kind(given)
    if a == "null" or a == b:
        return None
    if a == "number" and b == "number":
        return None
    return f"expected {a} like the param's value, got {b} {show(given)}"


def show(x: Any) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if x is None:
        return "null"
    return repr(x) if isinstance(x, str) else str(x)


def shown_join(parent_shown: str, base: Path, rel: str, stack) -> str:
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
