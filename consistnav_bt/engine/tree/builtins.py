"""The engine's own leaves: what ``state:`` and ``transition:`` nodes compile to.

A tree never names these classes; it writes the node forms and the compiler builds them:

``state: {is: SEARCH, children: [A, B]}``
    compiles to a reactive (memory-less) sequence whose first child is a :class:`StateGate`
    for SEARCH, then A and B. The gate is FAILURE whenever ``/exec/state`` is another state,
    so under a selector the next branch gets its turn::

        Sequence "SEARCH"
            StateGate "in SEARCH?"
            A
            B

``transition: {to: SUSPECT, reason: strong_top}``
    compiles to a :class:`Transition` leaf that sets ``/exec/state`` to SUSPECT through
    :func:`consistnav_bt.engine.blackboard.record_transition` (logging step, from, to, reason and the
    node's name in ``/exec/transitions``) and is always SUCCESS.

Both are ordinary :class:`~consistnav_bt.engine.behaviour.Leaf` subclasses, so a tree built by hand
in Python may use them too. Blackboard keys must exist: call
:func:`consistnav_bt.engine.blackboard.reset` before the first tick of an episode.
"""

from __future__ import annotations

import py_trees
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param


class StateGate(Leaf):
    """SUCCESS while the executive state is ``state``, FAILURE otherwise.

    The first child of every compiled ``state:`` branch.
    """

    ABSTRACT = True  # never registered from a folder: trees write ``state:`` instead
    PARAMS = {"state": Param(str, states.INITIAL, "the state this gate lets through",
                             choices=states.STATES)}
    READS = ("/exec/state",)

    def __init__(self, name: str | None = None, **params):
        super().__init__(name=name, **params)
        self.state = self.p.state

    def update(self) -> Status:
        return Status.SUCCESS if self.bb.get("/exec/state") == self.state else Status.FAILURE


class Transition(Leaf):
    """Set the executive state to ``to`` (logging ``reason``); always SUCCESS."""

    ABSTRACT = True  # trees write ``transition:`` instead
    PARAMS = {"to": Param(str, states.INITIAL, "the state to enter", choices=states.STATES),
              "reason": Param(str, "transition", "why, as logged in /exec/transitions")}
    READS = blackboard.TRANSITION_KEYS_READ
    WRITES = blackboard.TRANSITION_KEYS_WRITE

    def update(self) -> Status:
        self.transition(self.p.to, self.p.reason)
        return Status.SUCCESS


def state_branch(state: str, children: list[py_trees.behaviour.Behaviour],
                 name: str | None = None) -> py_trees.composites.Sequence:
    """The gated sequence a ``state:`` node compiles to."""
    seq = py_trees.composites.Sequence(name=name or state, memory=False)
    seq.add_children([StateGate(name=f"in {state}?", state=state), *children])
    return seq
