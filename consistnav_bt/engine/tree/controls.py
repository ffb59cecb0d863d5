"""Controls and decorators that Nav2 and BT.CPP trees need and py_trees lacks, and placeholders.

A tree names them like the py_trees composites and decorators, by lower-case keyword:

``sequence_with_memory: [A, B, C]``
    BT.CPP's ``SequenceWithMemory``: like ``sequence: {memory: true}``, except that after a
    child FAILS the next tick resumes *at that child* instead of starting over (only a
    SUCCESS of the whole sequence starts it over). And, as BT.CPP 4.8.2 does (it "returns
    the execution flow" so the sequence can be interrupted), a child that succeeds on the
    tick it started returns RUNNING for the sequence when children remain: the next child
    runs on the next tick.
``pipeline_sequence: [A, B, C]``
    Nav2's ``PipelineSequence``: every tick re-ticks the children from the first, as far as
    the one furthest along that is RUNNING; a child RUNNING before it does not stop the
    pipeline (so ``A`` keeps being ticked while ``B`` runs). FAILURE of any child halts
    them all and fails; SUCCESS once the last child succeeds.
``recovery: {number_of_retries: 2, children: [action, recovery]}``
    Nav2's ``RecoveryNode``, exactly two children: when the action fails and retries are
    left, the recovery runs; when the recovery succeeds the action is ticked again (in the
    same tick, as Nav2 does). SUCCESS when the action succeeds, FAILURE when it fails with no
    retry left or when the recovery fails.
``round_robin: {wrap_around: false, children: [A, B, C]}``
    Nav2's ``RoundRobin``: ticks one child at a time, starting where it stopped last time. A
    child's FAILURE moves on to the next child in the same tick; the first SUCCESS is the
    node's SUCCESS (and the next activation starts at the child after it); FAILURE when
    every child failed in a row (or, with ``wrap_around: false``, when the last child failed).
``rate_controller: {hz: 1.0, child: A}``
    Nav2's ``RateController``: ticks the child on its first tick, while it is RUNNING, and
    then again once ``1/hz`` seconds have passed since the start or its last SUCCESS;
    otherwise it returns RUNNING without ticking the child. It reads a clock
    (:data:`RateController.clock`, ``time.monotonic``), so what it does depends on time.
``placeholder_decorator: {type: GoalUpdater, ports: {...}, child: A}``
    a decorator that passes its child's status through unchanged: what a BT.CPP decorator
    that has no equivalent here (Nav2's ``GoalUpdater``, ``DistanceController``,
    ``SpeedController``, ``GoalUpdatedController``, ``PathLongerOnApproach``, ...) becomes
    when ``consistnav-bt import --placeholders`` reads it, keeping its type and ports so the
    tree can be drawn, ticked and exported back.

And one leaf, registered like py_trees' standard leaves:

``Placeholder: {status: FAILURE, sequence: [RUNNING, RUNNING], type: FollowPath}``
    returns the statuses of ``sequence`` on its first ticks (one per tick, counted over the
    node's life), then ``status`` on every tick after. ``type``, ``kind`` and ``ports`` record
    the BT.CPP node it stands for (an import under ``--placeholders``).

Each node's halting follows its BT.CPP/Nav2 original: py_trees' ``stop(INVALID)`` on a
RUNNING node is BT.CPP's ``halt()``, and on a finished one its ``resetStatus()``. The tests
(``tests/test_interop_controls.py``) drive each class with scripted leaves against the
documented semantics.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import py_trees
from py_trees.common import Status

from consistnav_bt.engine.behaviour import Leaf, Param, ParamError

_STATUSES = ("SUCCESS", "FAILURE", "RUNNING")


def _halt(children, first: int = 0) -> None:
    """BT.CPP's ``haltChildren(first)``: every child from ``first`` back to INVALID."""
    for child in children[first:]:
        if child.status != Status.INVALID:
            child.stop(Status.INVALID)


class SequenceWithMemory(py_trees.composites.Composite):
    """BT.CPP's ``SequenceWithMemory``: a memory sequence that resumes at a failed child.

    ``sequence: {memory: true}`` starts over from the first child after a FAILURE; this one
    does not: the children before the failed one have succeeded and are not ticked again
    until the whole sequence succeeds. A halt keeps the position too (as BT.CPP's does).
    A child that succeeds on its first tick yields RUNNING when children remain (BT.CPP
    4.8.2, measured in tests/test_interop_parity.py).
    """

    def __init__(self, name: str = "SequenceWithMemory", children=None):
        super().__init__(name, children)
        self.index = 0

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            _halt(self.children, self.index)
            self.initialise()
        while self.index < len(self.children):
            child = self.children[self.index]
            self.current_child = child
            fresh = child.status != Status.RUNNING   # BT.CPP: the child was IDLE
            yield from child.tick()
            if child.status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if child.status == Status.FAILURE:
                self.stop(Status.FAILURE)
                yield self
                return
            self.index += 1
            if fresh and self.index < len(self.children):
                self.status = Status.RUNNING
                yield self
                return
        self.index = 0
        self.stop(Status.SUCCESS)
        yield self


class PipelineSequence(py_trees.composites.Composite):
    """Nav2's ``PipelineSequence``: re-tick the earlier children while a later one runs."""

    def __init__(self, name: str = "PipelineSequence", children=None):
        super().__init__(name, children)
        self.last_running = 0

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        for i, child in enumerate(self.children):
            self.current_child = child
            yield from child.tick()
            if child.status == Status.FAILURE:
                self._finish(Status.FAILURE)
                yield self
                return
            if child.status == Status.RUNNING and i >= self.last_running:
                self.last_running = i
                self.status = Status.RUNNING
                yield self
                return
        self._finish(Status.SUCCESS)
        yield self

    def _finish(self, status: Status) -> None:
        _halt(self.children)
        self.last_running = 0
        self.stop(status)

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID:
            self.last_running = 0
        super().stop(new_status)


class RecoveryNode(py_trees.composites.Composite):
    """Nav2's ``RecoveryNode``: an action and its recovery, retried ``number_of_retries`` times."""

    def __init__(self, name: str = "RecoveryNode", children=None, number_of_retries: int = 1):
        super().__init__(name, children)
        self.number_of_retries = number_of_retries
        self.retries = 0
        self.index = 0

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        while self.index < len(self.children) and self.retries <= self.number_of_retries:
            child = self.children[self.index]
            self.current_child = child
            yield from child.tick()
            status = child.status
            if status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            if self.index == 0:
                if status == Status.SUCCESS:
                    self._finish(Status.SUCCESS)
                    yield self
                    return
                if self.retries < self.number_of_retries:
                    _halt(self.children, 0)  # halt the action, then tick the recovery
                    self.index = 1
                    continue
                self._finish(Status.FAILURE)
                yield self
                return
            if status == Status.SUCCESS:  # the recovery worked: try the action again
                _halt(self.children[1:])
                self.retries += 1
                self.index = 0
                continue
            self._finish(Status.FAILURE)
            yield self
            return
        self._finish(Status.FAILURE)
        yield self

    def _finish(self, status: Status) -> None:
        _halt(self.children)
        self.retries = 0
        self.index = 0
        self.stop(status)

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            self.retries = 0
            self.index = 0
        super().stop(new_status)


class RoundRobin(py_trees.composites.Composite):
    """Nav2's ``RoundRobin``: one child at a time, resuming after the last one that succeeded.

    With ``wrap_around: false`` (Nav2's default) a FAILURE of the last child ends the round
    with FAILURE instead of going back to the first child. (The Nav2 source this follows,
    navigation2 a3a97043, also returns FAILURE when the *last* child succeeds without
    wrap-around, because its end-of-list check precedes the status check; its documentation
    says SUCCESS, and so does this class.)
    """

    def __init__(self, name: str = "RoundRobin", children=None, wrap_around: bool = False):
        super().__init__(name, children)
        self.wrap_around = wrap_around
        self.index = 0
        self.failed = 0

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        n = len(self.children)
        while self.failed < n:
            child = self.children[self.index]
            self.current_child = child
            yield from child.tick()
            status = child.status
            if status == Status.RUNNING:
                self.status = Status.RUNNING
                yield self
                return
            self.index += 1
            if status == Status.SUCCESS:
                self.failed = 0
                if self.index == n:
                    self.index = 0
                _halt(self.children)
                self.stop(Status.SUCCESS)
                yield self
                return
            self.failed += 1
            if self.index == n:
                if not self.wrap_around:
                    break
                self.index = 0
        self.index, self.failed = 0, 0
        _halt(self.children)
        self.stop(Status.FAILURE)
        yield self

    def stop(self, new_status: Status = Status.INVALID) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING:
            self.index, self.failed = 0, 0
        super().stop(new_status)


class RateController(py_trees.decorators.Decorator):
    """Nav2's ``RateController``: tick the child at most ``hz`` times a second.

    The clock is :attr:`clock` (``time.monotonic`` unless a test sets another on the class or
    the instance), read in seconds.
    """

    clock: Callable[[], float] = staticmethod(time.monotonic)

    def __init__(self, name: str = "RateController", child=None, hz: float = 10.0):
        if not hz > 0:
            raise ParamError("param-value", "hz", f"{hz!r} is not above 0")
        super().__init__(name=name, child=child)
        self.hz = float(hz)
        self.period = 1.0 / self.hz
        self.started = 0.0
        self.first = True

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status == Status.INVALID:  # BT.CPP: not active (IDLE) -> a new iteration
            self.initialise()
            self.started = self.clock()
            self.first = True
        due = self.clock() - self.started >= self.period
        if self.first or self.decorated.status == Status.RUNNING or due:
            self.first = False
            yield from self.decorated.tick()
            status = self.decorated.status
            if status == Status.SUCCESS:
                self.started = self.clock()
        else:
            status = Status.RUNNING
        if status != Status.RUNNING:
            self.stop(status)
        self.status = status
        yield self

    def update(self) -> Status:  # not used: tick() decides
        return self.decorated.status


class PlaceholderDecorator(py_trees.decorators.Decorator):
    """Pass the child's status through: a stand-in for a BT.CPP decorator of type ``type``."""

    def __init__(self, name: str = "PlaceholderDecorator", child=None, type: str = "Placeholder",
                 ports: dict[str, Any] | None = None):
        super().__init__(name=name, child=child)
        self.type = type
        self.ports = dict(ports or {})

    def update(self) -> Status:
        return self.decorated.status


class Placeholder(Leaf):
    """Return the statuses of ``sequence`` on the first ticks, then ``status``: a stand-in leaf.

    What ``consistnav-bt import --placeholders`` puts where a BT.CPP tree names a leaf that has
    no equivalent here (a Nav2 action such as ``FollowPath``), so the tree's structure can be
    validated, drawn and ticked. It also scripts tests: a leaf that runs twice and succeeds.

    Usage in YAML::

        - Placeholder: {name: follow_path, type: FollowPath, sequence: [RUNNING, RUNNING], status: SUCCESS}
    """

    PARAMS = {
        "status": Param(str, "SUCCESS", "the status returned once sequence is used up",
                        choices=_STATUSES),
        "sequence": Param(list, [], "statuses returned on the first ticks, one per tick "
                                    "(SUCCESS, FAILURE or RUNNING)", item=str),
        "type": Param(str, "", "the BT.CPP node type this stands for (kept for export)"),
        "kind": Param(str, "Action", "Action or Condition, as in BT.CPP's node model",
                      choices=("Action", "Condition")),
        "ports": Param(object, None, "the BT.CPP node's ports (attribute -> text), kept for export"),
    }

    def __init__(self, name: str | None = None, **params: Any):
        super().__init__(name=name, **params)
        bad = [s for s in self.p.sequence if s not in _STATUSES]
        if bad:
            raise ParamError("param-value", "sequence",
                             f"{bad[0]!r} is not one of {', '.join(_STATUSES)}")
        ports = self.p.ports
        if ports is not None and not isinstance(ports, dict):
            raise ParamError("param-type", "ports", "expected a mapping of port name to text")
        self.ticks = 0

    def update(self) -> Status:
        i, self.ticks = self.ticks, self.ticks + 1
        return Status[self.p.sequence[i] if i < len(self.p.sequence) else self.p.status]


# -- what the compiler registers --------------------------------------------------------------
@dataclass(frozen=True)
class ControlType:
    """A composite keyword added by this module: its settings, child count and builder."""

    keyword: str
    cls: type
    description: str
    params: dict[str, Param] = field(default_factory=dict)
    children: tuple[int, int | None] = (1, None)     # (min, max) number of children

    def build(self, name: str, children: list, settings: dict[str, Any]):
        return self.cls(name=name, children=children, **settings)

    def count_problem(self, n: int) -> str | None:
        """Why ``n`` children do not fit, or None."""
        lo, hi = self.children
        if hi is not None and lo == hi and n != lo:
            return f"{self.keyword} takes exactly {lo} children, got {n}"
        if n < lo:
            return f"{self.keyword} takes at least {lo} children, got {n}"
        if hi is not None and n > hi:
            return f"{self.keyword} takes at most {hi} children, got {n}"
        return None


CONTROLS: dict[str, ControlType] = {c.keyword: c for c in (
    ControlType("sequence_with_memory", SequenceWithMemory,
                "BT.CPP SequenceWithMemory: a memory sequence that resumes at a failed child"),
    ControlType("pipeline_sequence", PipelineSequence,
                "Nav2 PipelineSequence: re-ticks earlier children while a later one runs"),
    ControlType("recovery", RecoveryNode,
                "Nav2 RecoveryNode: [action, recovery]; the recovery runs after a failure, "
                "then the action again, up to number_of_retries times",
                {"number_of_retries": Param(int, 1, "recoveries allowed before FAILURE",
                                            range=(0, None))}, children=(2, 2)),
    ControlType("round_robin", RoundRobin,
                "Nav2 RoundRobin: one child per activation, in turn, until one succeeds",
                {"wrap_around": Param(bool, False, "after the last child fails, go on with the "
                                                   "first (true) or fail (false)")}),
)}

#: Decorator keywords added by this module: ``keyword -> (class, description, params, required)``.
DECORATORS: dict[str, tuple[type, str, dict[str, Param], frozenset[str]]] = {
    "rate_controller": (RateController, "Nav2 RateController: tick the child at most hz times a second",
                        {"hz": Param(float, 10.0, "ticks of the child per second",
                                     range=(1e-9, None))}, frozenset()),
    "placeholder_decorator": (PlaceholderDecorator, "pass the child's status through (a BT.CPP "
                              "decorator with no equivalent here)",
                              {"type": Param(str, "Placeholder", "the BT.CPP decorator type it stands for"),
                               "ports": Param(object, None, "the BT.CPP node's ports, kept for export")},
                              frozenset()),
}

#: Leaf classes registered with py_trees' standard leaves.
LEAVES: tuple[type, ...] = (Placeholder,)
