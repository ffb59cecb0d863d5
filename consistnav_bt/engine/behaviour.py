"""The base of every project leaf: declared params, declared blackboard keys, forced edges.

A leaf is a :class:`py_trees.behaviour.Behaviour` that declares, as class attributes,
everything the compiler, the schema and the docs need to know about it:

``PARAMS``
    ``{name: Param(...)}``: the YAML params it accepts, each with a type, a default, a range
    or choices, and one line of description. The compiler checks a tree's values against
    them (``param-type``, ``param-value``, ``unknown-param``) and passes them to
    ``__init__`` as keyword arguments; the leaf reads them as ``self.p.<name>``.
``READS`` / ``WRITES``
    the absolute blackboard keys it reads and writes (see :mod:`consistnav_bt.engine.blackboard`).
    Its blackboard client registers exactly these, so an undeclared key fails at once.
``FORCES``
    the executive-state edges the leaf can force by itself, as ``(from, to)`` pairs; ``from``
    may be a state, ``"*"`` (any state; inside a ``state:`` branch, that branch's state) or a
    state-set name (``Q_commit``, ``Q_return``). The state-graph analysis adds these edges to
    the ones written as ``transition:`` nodes. Override :meth:`forced_edges` when the edges
    depend on params.

A minimal leaf, in a ``.py`` file of a ``behaviours/`` folder::

    from consistnav_bt.engine.behaviour import Leaf, Param
    import py_trees

    class TargetSeen(Leaf):
        \"\"\"SUCCESS when a detection of the target category scored at least ``min_score``.

        Usage in YAML::

            - TargetSeen: {min_score: 0.5}
        \"\"\"

        PARAMS = {"min_score": Param(float, 0.3, "lowest score that counts", range=(0.0, 1.0))}
        READS = ("/perception/detections", "/episode/target")

        def update(self):
            target = self.read("/episode/target")
            hits = [d for d in self.read("/perception/detections")
                    if d.category == target and d.score >= self.p.min_score]
            return py_trees.common.Status.SUCCESS if hits else py_trees.common.Status.FAILURE
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, ClassVar

import py_trees
from py_trees.common import Access

from consistnav_bt.algo import states
from consistnav_bt.engine import blackboard

_TYPE_NAMES = {float: "float", int: "int", bool: "bool", str: "str", list: "list"}


@dataclass(frozen=True)
class Param:
    """One declared leaf param.

    Args:
        type: ``float``, ``int``, ``bool``, ``str`` or ``list`` (a list of scalars).
        default: the value used when the tree does not set it (must itself be valid).
        description: one line, shown by ``consistnav-bt schema`` and the docs.
        range: ``(low, high)`` inclusive bounds for numbers (either may be None), or for the
            length of a list.
        choices: the allowed values, for strings (or numbers).
        item: the type of a list's items (``float``, ``int``, ``str``), if a list.
    """

    type: type
    default: Any
    description: str
    range: tuple[float | None, float | None] | None = None
    choices: tuple[Any, ...] | None = None
    item: type | None = None

    @property
    def type_name(self) -> str:
        return _TYPE_NAMES.get(self.type, getattr(self.type, "__name__", str(self.type)))

    def check(self, value: Any) -> tuple[str, str] | None:
        """Check a value against this param: None if valid, else ``(code, message)``.

        ``code`` is ``param-type`` (wrong type) or ``param-value`` (outside range or choices).
        An ``int`` is accepted where a ``float`` is declared; a ``bool`` is never a number.
        """
        if not _is_type(value, self.type):
            return "param-type", f"expected {self.type_name}, got {_describe(value)}"
        if self.type is list and self.item is not None:
            for i, v in enumerate(value):
                if not _is_type(v, self.item):
                    return "param-type", (f"item {i} of the list: expected "
                                          f"{_TYPE_NAMES.get(self.item, self.item)}, got {_describe(v)}")
        if self.type is float and not math.isfinite(float(value)):
            return "param-value", f"{value!r} is not a finite number"
        if self.choices is not None and value not in self.choices:
            allowed = ", ".join(repr(c) for c in self.choices)
            return "param-value", f"{value!r} is not one of {allowed}"
        if self.range is not None:
            lo, hi = self.range
            measured = len(value) if self.type is list else value
            what = "length " if self.type is list else ""
            if lo is not None and measured < lo:
                return "param-value", f"{what}{measured!r} is below the minimum {lo}"
            if hi is not None and measured > hi:
                return "param-value", f"{what}{measured!r} is above the maximum {hi}"
        return None

    def convert(self, value: Any) -> Any:
        """The value as the leaf receives it (ints declared float become floats)."""
        if self.type is float:
            return float(value)
        if self.type is list:
            return [float(v) if self.item is float else v for v in value]
        return value


def _is_type(value: Any, typ: type) -> bool:
    if typ is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if typ is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if typ is list:
        return isinstance(value, list)
    return isinstance(value, typ)


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"bool {value!r}".replace("True", "true").replace("False", "false")
    return f"{type(value).__name__} {value!r}"


class ParamError(ValueError):
    """A leaf was constructed with an invalid param (raised outside the compiler's checks)."""

    def __init__(self, code: str, param: str, message: str):
        super().__init__(f"{param}: {message}")
        self.code = code
        self.param = param


class Leaf(py_trees.behaviour.Behaviour):
    """Base class of every ConsistNav-BT leaf (see the module docstring)."""

    PARAMS: ClassVar[dict[str, Param]] = {}
    READS: ClassVar[tuple[str, ...]] = ()
    WRITES: ClassVar[tuple[str, ...]] = ()
    FORCES: ClassVar[tuple[tuple[str, str], ...]] = ()

    def __init__(self, name: str | None = None, **params: Any):
        super().__init__(name=name or type(self).__name__)
        self.p = SimpleNamespace(**self.resolve_params(params))
        self.bb = self.attach_blackboard_client(name=self.name)
        reads, writes = set(self.READS), set(self.WRITES)
        for key in sorted(reads | writes):
            access = Access.WRITE if key in writes else Access.READ
            self.bb.register_key(key=key, access=access)

    # -- params -------------------------------------------------------------------------
    @classmethod
    def resolve_params(cls, params: dict[str, Any]) -> dict[str, Any]:
        """Defaults overridden by ``params``, each checked; raises :class:`ParamError`."""
        out: dict[str, Any] = {}
        for key in params:
            if key not in cls.PARAMS:
                raise ParamError("unknown-param", key, f"{cls.__name__} has no param '{key}'")
        for key, spec in cls.PARAMS.items():
            value = params.get(key, spec.default)
            problem = spec.check(value)
            if problem is not None:
                raise ParamError(problem[0], key, problem[1])
            out[key] = spec.convert(value)
        return out

    @classmethod
    def forced_edges(cls, params: dict[str, Any]) -> list[tuple[frozenset[str], str]]:
        """The state edges this leaf can force, given its resolved params.

        Returns ``[(from_states, to), ...]``; ``from_states`` containing every state means
        "any state" (the analysis narrows it to the enclosing ``state:`` branch, if any).
        """
        return [(states.expand(src), dst) for src, dst in cls.FORCES]

    # -- blackboard ---------------------------------------------------------------------
    def read(self, key: str) -> Any:
        """Read a declared key; an undeclared or unwritten key raises BlackboardAccessError."""
        try:
            return self.bb.get(key)
        except (AttributeError, KeyError) as exc:
            raise blackboard.BlackboardAccessError(
                f"leaf '{self.name}' ({type(self).__name__}) cannot read '{key}': {exc}"
            ) from None

    def read_or(self, key: str, default: Any) -> Any:
        """Read a declared key, or ``default`` if it has not been written yet."""
        if not self.bb.is_registered(key):
            raise blackboard.BlackboardAccessError(
                f"leaf '{self.name}' ({type(self).__name__}) does not declare '{key}'")
        return blackboard.storage().get(key, default)

    def write(self, key: str, value: Any) -> None:
        """Write a declared key; an undeclared key raises BlackboardAccessError."""
        try:
            self.bb.set(key, value)
        except AttributeError as exc:
            raise blackboard.BlackboardAccessError(
                f"leaf '{self.name}' ({type(self).__name__}) cannot write '{key}': {exc}"
            ) from None

    def nav_query(self) -> Any:
        """The planner's :class:`~consistnav_bt.interfaces.NavQuery` for this step.

        ``/map/nav`` when the mapping leaf published it this episode, else the stack's own
        (``/episode/stack``); the leaf must declare both in READS.
        """
        nav = self.read_or("/map/nav", None)
        return nav if nav is not None else self.read("/episode/stack").nav()

    def transition(self, to: str, reason: str) -> bool:
        """Force the executive state to ``to`` (the leaf must declare it in FORCES).

        Needs ``/exec/state``, ``/exec/entered_step``, ``/exec/transitions`` in WRITES and
        ``/obs/step`` in READS. Returns True if the state changed.
        """
        return blackboard.record_transition(self.read, self.write, to, reason, self.name)
