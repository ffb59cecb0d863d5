"""The registry: every leaf type a tree may name, with its params and blackboard keys.

A tree names a leaf by its type (``- Perceive``, ``- AntiSpin: {budget: 4}``); the registry
maps that name to a :class:`LeafType`: the params it declares (:class:`~consistnav_bt.engine.behaviour.Param`),
the blackboard keys it reads and writes, the state edges it can force, where it is defined
and how to build it.

Two kinds of leaves are registered:

- **py_trees' standard leaves** (:data:`STANDARD`), built in, their constructor arguments as
  params: ``Success``, ``Failure``, ``Running``, ``Dummy``, ``Periodic``, ``SuccessEveryN``,
  ``TickCounter``, ``SetBlackboardVariable``, ``UnsetBlackboardVariable``,
  ``CheckBlackboardVariableExists``, ``WaitForBlackboardVariable``,
  ``CheckBlackboardVariableValue``, ``WaitForBlackboardVariableValue``, ``BlackboardToStatus``.
- **project leaves**: :class:`~consistnav_bt.engine.behaviour.Leaf` subclasses in the ``.py`` files
  of a ``behaviours/`` folder: the built-in one (in the checkout or the installed wheel) and a
  user's own (``--home DIR`` or ``CONSISTNAV_HOME``), see :mod:`consistnav_bt.paths`.

Plugin discovery (:meth:`Registry.load_folder`): every ``*.py`` of the folder whose name does
not start with ``_`` is imported with :func:`importlib.util.spec_from_file_location` under a
private module name (``behaviours`` is never a top-level package: PyPI has one of that name).
Each :class:`Leaf` subclass *defined* in the module (not imported into it) is registered under
its class name, unless the name starts with ``_`` or the class sets ``ABSTRACT = True`` in its
own body. Problems are collected, not raised, in :attr:`Registry.problems`, each one line
naming the file: a module that fails to import (``behaviour-import``), a class whose
declarations are invalid (``behaviour-spec``), two leaves of one name (``duplicate-behaviour``;
the first one found stays registered). The compiler reports them with the tree's own errors.

>>> reg = Registry.standard()
>>> reg.get("Periodic").params["n"].type
<class 'int'>
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import operator
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import py_trees
from py_trees.common import ComparisonExpression, Status

from consistnav_bt import paths
from consistnav_bt.algo import states
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.engine.tree import controls
from consistnav_bt.engine.tree.diagnostics import Diagnostic
from consistnav_bt.paths import display_path  # noqa: F401 (re-exported: diagnostics use it)

#: Type names are CamelCase (composite and decorator keywords are lower-case).
TYPE_NAME = re.compile(r"^[A-Z][A-Za-z0-9]*$")

from consistnav_bt.engine.tree.format import PARAM_NAME  # noqa: E402,F401 (one definition)

#: The comparison operators of ``CheckBlackboardVariableValue`` and friends.
OPERATORS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq, "!=": operator.ne, "<": operator.lt,
    "<=": operator.le, ">": operator.gt, ">=": operator.ge,
}


@dataclass
class LeafType:
    """A registered leaf type.

    Attributes:
        name: the type name a tree writes.
        params: the declared params (name -> :class:`Param`).
        build: ``build(name, params) -> Behaviour``; ``params`` already checked and converted.
        description: one line (the docstring's first line).
        doc: the whole docstring.
        origin: where it is defined: a file path, or a module name for built-ins.
        line: the line of the class in ``origin`` (0 if unknown).
        cls: the class, for project leaves (None for py_trees' leaves).
        required: params without a usable default (``missing-key`` when absent).
        reads, writes: the absolute blackboard keys it declares.
    """

    name: str
    params: dict[str, Param]
    build: Callable[[str, dict[str, Any]], py_trees.behaviour.Behaviour]
    description: str = ""
    doc: str = ""
    origin: str = ""
    line: int = 0
    cls: type | None = None
    required: frozenset[str] = frozenset()
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()

    def compile(self, b: Any, key: Any, value: Any, scope: Any, ctx: Any) -> Any:
        """Build a node of this type (the builder's one lookup found it): ``Type: {params}``."""
        return b.leaf(self, key, value, scope, ctx)

    def compile_bare(self, b: Any, word: Any, scope: Any, ctx: Any) -> Any:
        """Build a node of this type written as a bare name: default params."""
        return b.leaf(self, word, None, scope, ctx)

    def forced_edges(self, params: dict[str, Any]) -> list[tuple[frozenset[str], str]]:
        """The state edges a node of this type can force (see :meth:`Leaf.forced_edges`)."""
        if self.cls is None:
            return []
        return list(self.cls.forced_edges(params))

    @property
    def where(self) -> str:
        return f"{self.origin}:{self.line}" if self.line else self.origin


@dataclass
class Registry:
    """Every kind of node a tree may name: the built-in forms (lower-case keywords:
    composites, decorators, ``subtree``, ``state``, ``transition``) and the leaf types
    (CamelCase), and the problems met while loading the leaves."""

    leaves: dict[str, LeafType] = field(default_factory=dict)
    problems: list[Diagnostic] = field(default_factory=list)
    folders: list[Path] = field(default_factory=list)
    forms: dict[str, Any] = field(default_factory=dict)

    # -- lookup ---------------------------------------------------------------------------
    def get(self, name: str) -> LeafType | None:
        """The leaf type ``name`` (None for a form's keyword or an unknown name)."""
        return self.leaves.get(name)

    def kind(self, name: str) -> Any:
        """What builds a node keyed ``name``: a form (:mod:`~consistnav_bt.engine.tree.forms`)
        or a :class:`LeafType`, both with ``compile(builder, key, value, scope, ctx)``; None
        if nothing of that name is registered."""
        form = self.forms.get(name)
        return form if form is not None else self.leaves.get(name)

    def keywords(self) -> list[str]:
        """The registered forms' keywords, in registration order."""
        return list(self.forms)

    def add_form(self, form: Any) -> None:
        """Register a built-in form under its keyword (lower-case, unlike leaf types)."""
        self.forms[form.keyword] = form

    def __contains__(self, name: str) -> bool:
        return name in self.leaves

    def names(self) -> list[str]:
        return sorted(self.leaves)

    # -- building -------------------------------------------------------------------------
    @classmethod
    def standard(cls) -> "Registry":
        """A registry with the built-in forms and py_trees' standard leaves (no behaviours folder)."""
        from consistnav_bt.engine.tree.forms import FORMS  # forms build on the builder

        reg = cls()
        for form in FORMS:
            reg.add_form(form)
        for leaf in STANDARD:
            reg.leaves[leaf.name] = leaf
        return reg

    def add(self, leaf: LeafType) -> bool:
        """Register a leaf type; a name already taken is a ``duplicate-behaviour`` problem."""
        other = self.leaves.get(leaf.name)
        if other is not None:
            self.problems.append(Diagnostic(
                leaf.origin if leaf.line else (leaf.origin or "<registry>"), leaf.line, 1,
                "duplicate-behaviour",
                f"two leaves named '{leaf.name}': {other.where} and {leaf.where}; rename one"))
            return False
        self.leaves[leaf.name] = leaf
        return True

    def add_leaf(self, cls: type, origin: str | None = None) -> bool:
        """Register a :class:`Leaf` subclass (after checking its declarations)."""
        file, line = origin or _class_file(cls), _class_line(cls)
        problems = check_leaf_class(cls)
        for message in problems:
            self.problems.append(Diagnostic(file, line, 1, "behaviour-spec",
                                            f"leaf '{cls.__name__}': {message}"))
        if problems:
            return False
        return self.add(leaf_type_of(cls, file, line))

    def load_folder(self, folder: str | os.PathLike) -> None:
        """Register the leaves of every ``*.py`` (not ``_*``) in ``folder``, in name order."""
        folder = Path(folder)
        if not folder.is_dir():
            return
        self.folders.append(folder)
        for path in sorted(folder.glob("*.py")):
            if path.name.startswith("_"):
                continue
            module = self._import(path)
            if module is None:
                continue
            for cls in leaf_classes(module):
                self.add_leaf(cls, origin=display_path(path))

    def _import(self, path: Path):
        try:
            return import_behaviour_module(path)
        except SyntaxError as exc:
            self.problems.append(Diagnostic(
                display_path(path), exc.lineno or 0, exc.offset or 1, "behaviour-import",
                f"cannot import: SyntaxError: {exc.msg}"))
        except BaseException as exc:  # noqa: BLE001 - a plugin may raise anything, even SystemExit
            if isinstance(exc, KeyboardInterrupt):
                raise
            line = _traceback_line(exc, path)
            message = " ".join(str(exc).split())
            self.problems.append(Diagnostic(
                display_path(path), line, 1 if line else 0, "behaviour-import",
                f"cannot import: {type(exc).__name__}: {message}"))
        return None


def load_registry(extra_dirs: Iterable[str | os.PathLike] | None = None, *,
                  builtin: bool = True, classes: Iterable[type] = ()) -> Registry:
    """The registry a tree is compiled against.

    Args:
        extra_dirs: more ``behaviours`` folders, searched after the built-in ones.
        builtin: also load the built-in folder(s) of :func:`consistnav_bt.paths.search_path`
            (the checkout's or wheel's ``behaviours/``, then the user's home), and the
            engine's ``Placeholder`` leaf. Tests of the engine itself pass ``False`` so that
            they depend on no project leaf.
        classes: more :class:`Leaf` subclasses to register directly (tests).
    """
    reg = Registry.standard()
    if builtin:  # the engine's stand-in leaf, Placeholder (consistnav_bt.engine.tree.controls)
        for cls in controls.LEAVES:
            reg.add(leaf_type_of(cls, controls.__name__, 0))
    folders: list[Path] = list(paths.search_path("behaviours")) if builtin else []
    folders += [Path(d) for d in (extra_dirs or ())]
    seen: set[Path] = set()
    for folder in folders:
        key = folder.resolve()
        if key in seen:
            continue
        seen.add(key)
        reg.load_folder(folder)
    for cls in classes:
        reg.add_leaf(cls)
    return reg


# -- project leaves ---------------------------------------------------------------------------
_modules: dict[Path, tuple[int, Any]] = {}


def import_behaviour_module(path: Path):
    """Import a behaviours file under a private, stable module name (cached by mtime)."""
    path = path.resolve()
    mtime = path.stat().st_mtime_ns
    cached = _modules.get(path)
    if cached is not None and cached[0] == mtime:
        return cached[1]
    digest = hashlib.sha1(str(path.parent).encode()).hexdigest()[:10]
    name = f"_consistnav_behaviours_{digest}_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"not a Python module: {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop(name, None)
        raise
    _modules[path] = (mtime, module)
    return module


def leaf_classes(module) -> list[type]:
    """The :class:`Leaf` subclasses defined in ``module`` that should be registered."""
    out = []
    for name, obj in vars(module).items():
        if (inspect.isclass(obj) and issubclass(obj, Leaf) and obj is not Leaf
                and obj.__module__ == module.__name__ and not name.startswith("_")
                and not obj.__dict__.get("ABSTRACT", False)):
            out.append(obj)
    return out


def check_leaf_class(cls: type) -> list[str]:
    """What is wrong with a leaf class's declarations (empty when it is fine)."""
    problems: list[str] = []
    if not TYPE_NAME.match(cls.__name__):
        problems.append("a leaf type name is CamelCase ([A-Z][A-Za-z0-9]*)")
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(getattr(cls, "__abstractmethods__", ()))) or "?"
        problems.append(f"it does not implement {missing}() (set ABSTRACT = True on a base class)")
    params = getattr(cls, "PARAMS", {})
    if not isinstance(params, dict):
        problems.append("PARAMS must be a dict of name -> Param")
        params = {}
    for pname, spec in params.items():
        if not isinstance(pname, str) or not PARAM_NAME.match(pname):
            problems.append(f"param name {pname!r} is not an identifier")
        elif pname == "name":
            problems.append("'name' is reserved (the node's name), it cannot be a param")
        if not isinstance(spec, Param):
            problems.append(f"param '{pname}' is not a Param")
            continue
        bad = spec.check(spec.default)
        if bad is not None:
            problems.append(f"the default of param '{pname}' is invalid: {bad[1]}")
    for attr in ("READS", "WRITES"):
        keys = getattr(cls, attr, ())
        if isinstance(keys, str) or not isinstance(keys, (tuple, list, set, frozenset)):
            problems.append(f"{attr} must be a tuple of blackboard keys")
            continue
        for key in keys:
            if not isinstance(key, str) or blackboard.namespace_of(key) is None:
                problems.append(f"{attr} key {key!r} is not under one of the blackboard "
                                f"namespaces {', '.join(blackboard.NAMESPACES)}")
    forces = getattr(cls, "FORCES", ())
    try:
        for src, dst in forces:
            if not _is_state_spec(src):
                problems.append(f"FORCES source {src!r} is not a state, '*', Q_commit or Q_return")
            if dst not in states.STATES:
                problems.append(f"FORCES target {dst!r} is not one of {', '.join(states.STATES)}")
    except (TypeError, ValueError):
        problems.append("FORCES must be a tuple of (from, to) pairs")
    return problems


def _is_state_spec(src: Any) -> bool:
    if isinstance(src, str):
        return src in states.STATES or src in states.STATE_SETS
    if isinstance(src, (tuple, list, set, frozenset)):
        return all(_is_state_spec(s) for s in src)
    return False


def leaf_type_of(cls: type, origin: str, line: int) -> LeafType:
    doc = inspect.cleandoc(cls.__doc__ or "")
    return LeafType(
        name=cls.__name__, params=dict(cls.PARAMS),
        build=lambda name, params, _cls=cls: _cls(name=name, **params),
        description=doc.splitlines()[0] if doc else "", doc=doc, origin=origin, line=line,
        cls=cls, reads=tuple(cls.READS), writes=tuple(cls.WRITES))


def _class_file(cls: type) -> str:
    try:
        return display_path(inspect.getsourcefile(cls) or cls.__module__)
    except (TypeError, OSError):
        return cls.__module__


_lines: dict[type, int] = {}


def _class_line(cls: type) -> int:
    """The line a class is defined at (memoised: :mod:`inspect` parses the whole module)."""
    if cls not in _lines:
        try:
            _lines[cls] = inspect.getsourcelines(cls)[1]
        except (TypeError, OSError, SyntaxError, IndexError):
            _lines[cls] = 0
    return _lines[cls]


def _traceback_line(exc: BaseException, path: Path) -> int:
    tb, line = exc.__traceback__, 0
    resolved = str(path.resolve())
    while tb is not None:
        if os.path.abspath(tb.tb_frame.f_code.co_filename) == resolved:
            line = tb.tb_lineno
        tb = tb.tb_next
    return line


# -- py_trees' standard leaves ---------------------------------------------------------------
_ANY = object  # a Param of type object accepts any YAML value


def _std(name: str, build: Callable, description: str,
         params: dict[str, Param] | None = None, required: Iterable[str] = ()) -> LeafType:
    cls = getattr(py_trees.behaviours, name)
    doc = inspect.cleandoc(cls.__doc__ or description)
    return LeafType(name=name, params=params or {}, build=build, description=description,
                    doc=doc, origin="py_trees.behaviours", required=frozenset(required))


def _variable(description: str = "the blackboard key (may be nested: key.attribute)") -> Param:
    return Param(str, None, description)


def _comparison(p: dict[str, Any]) -> ComparisonExpression:
    return ComparisonExpression(variable=p["variable_name"], value=p["value"],
                                operator=OPERATORS[p["operator"]])


_COMPARE_PARAMS = {
    "variable_name": _variable(),
    "operator": Param(str, "==", "how the key's value compares to value",
                      choices=tuple(OPERATORS)),
    "value": Param(_ANY, None, "the value to compare against"),
}

#: py_trees' standard leaves, their constructor arguments as params.
STANDARD: tuple[LeafType, ...] = (
    _std("Success", lambda n, p: py_trees.behaviours.Success(name=n), "always SUCCESS"),
    _std("Failure", lambda n, p: py_trees.behaviours.Failure(name=n), "always FAILURE"),
    _std("Running", lambda n, p: py_trees.behaviours.Running(name=n), "always RUNNING"),
    _std("Dummy", lambda n, p: py_trees.behaviours.Dummy(name=n), "a crash-test dummy (SUCCESS)"),
    _std("Periodic", lambda n, p: py_trees.behaviours.Periodic(name=n, n=p["n"]),
         "RUNNING for n ticks, then SUCCESS for n, then FAILURE for n, and again",
         {"n": Param(int, 1, "the period, in ticks", range=(1, None))}),
    _std("SuccessEveryN", lambda n, p: py_trees.behaviours.SuccessEveryN(name=n, n=p["n"]),
         "SUCCESS every n-th tick, FAILURE otherwise",
         {"n": Param(int, 2, "the period, in ticks", range=(1, None))}),
    _std("TickCounter",
         lambda n, p: py_trees.behaviours.TickCounter(
             name=n, duration=p["duration"], completion_status=Status[p["completion_status"]]),
         "RUNNING for duration ticks, then completion_status",
         {"duration": Param(int, 5, "ticks to stay RUNNING", range=(0, None)),
          "completion_status": Param(str, "SUCCESS", "the status once done",
                                     choices=("SUCCESS", "FAILURE", "RUNNING"))}),
    _std("SetBlackboardVariable",
         lambda n, p: py_trees.behaviours.SetBlackboardVariable(
             name=n, variable_name=p["variable_name"], variable_value=p["variable_value"],
             overwrite=p["overwrite"]),
         "write variable_value to a blackboard key; SUCCESS",
         {"variable_name": _variable(),
          "variable_value": Param(_ANY, None, "the value to write"),
          "overwrite": Param(bool, True, "replace a value already there")},
         required=("variable_name", "variable_value")),
    _std("UnsetBlackboardVariable",
         lambda n, p: py_trees.behaviours.UnsetBlackboardVariable(name=n, key=p["key"]),
         "remove a blackboard key; SUCCESS",
         {"key": Param(str, None, "the blackboard key")}, required=("key",)),
    _std("CheckBlackboardVariableExists",
         lambda n, p: py_trees.behaviours.CheckBlackboardVariableExists(
             name=n, variable_name=p["variable_name"]),
         "SUCCESS if the key exists, FAILURE otherwise",
         {"variable_name": _variable()}, required=("variable_name",)),
    _std("WaitForBlackboardVariable",
         lambda n, p: py_trees.behaviours.WaitForBlackboardVariable(
             name=n, variable_name=p["variable_name"]),
         "RUNNING until the key exists, then SUCCESS",
         {"variable_name": _variable()}, required=("variable_name",)),
    _std("CheckBlackboardVariableValue",
         lambda n, p: py_trees.behaviours.CheckBlackboardVariableValue(name=n, check=_comparison(p)),
         "SUCCESS if the key's value compares true to value, FAILURE otherwise",
         dict(_COMPARE_PARAMS), required=("variable_name", "value")),
    _std("WaitForBlackboardVariableValue",
         lambda n, p: py_trees.behaviours.WaitForBlackboardVariableValue(name=n, check=_comparison(p)),
         "RUNNING until the key's value compares true to value, then SUCCESS",
         dict(_COMPARE_PARAMS), required=("variable_name", "value")),
    _std("BlackboardToStatus",
         lambda n, p: py_trees.behaviours.BlackboardToStatus(name=n, variable_name=p["variable_name"]),
         "return the py_trees Status stored in the key",
         {"variable_name": _variable()}, required=("variable_name",)),
)
