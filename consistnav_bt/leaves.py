"""Leaves, the public API: what a module of a ``behaviours/`` folder imports to write a leaf.

A leaf is a :class:`Leaf` subclass with ``PARAMS`` (:class:`Param` each), the blackboard keys
it ``READS`` and ``WRITES``, the state edges it ``FORCES``, and an ``update()`` returning a
:class:`Status` (``docs/behaviours.md``)::

    from consistnav_bt.leaves import Leaf, Param, Status

    class TargetSeen(Leaf):
        \"\"\"SUCCESS when a detection of the target scored at least ``min_score``.

        Usage in YAML::

            - TargetSeen: {min_score: 0.5}
        \"\"\"

        PARAMS = {"min_score": Param(float, 0.3, "lowest score that counts", range=(0.0, 1.0))}
        READS = ("/perception/detections", "/episode/target")

        def update(self):
            target = self.read("/episode/target")
            seen = any(d.category == target and d.score >= self.p.min_score
                       for d in self.read("/perception/detections"))
            return Status.SUCCESS if seen else Status.FAILURE

Also here, for leaves and their tests: :mod:`blackboard` (``reset``, ``storage``,
``NAMESPACES``, ``define``), :mod:`states` (the seven executive states, ``Q_COMMIT``,
``Q_RETURN``), the task's actions and the :class:`~consistnav_bt.interfaces.Detection` a
leaf reads at ``/perception/detections``, and :class:`ExecutiveLeaf`, the base of the
executive's own leaves (its shared reads of the memory and the pursuit), and
:class:`FrontierLeaf`, the base of the leaves that choose a frontier to explore.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.memory import CandidateMemory
from consistnav_bt.algo.stability import keep_frontier
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf, Param, ParamError
from consistnav_bt.interfaces import Detection
from consistnav_bt.task import ACTIONS, FORWARD, LEFT, RIGHT, STOP

__all__ = ["ACTIONS", "Detection", "ExecutiveLeaf", "FORWARD", "FrontierLeaf", "LEFT", "Leaf", "Param", "ParamError",
           "RIGHT", "STOP", "Status", "blackboard", "states"]


class ExecutiveLeaf(Leaf):
    """A base for the executive's leaves: the candidate memory and the pursuit of i*, read
    the same way everywhere (``ABSTRACT``: never registered itself).

    A subclass declares ``/memory/pcm`` and ``/exec/pursuit`` in ``READS`` when it calls
    :meth:`memory` or :meth:`pursuit`.
    """

    ABSTRACT = True

    def memory(self) -> CandidateMemory | None:
        """The Persistent Candidate Memory at ``/memory/pcm`` (None before the first update)."""
        return self.read_or("/memory/pcm", None)

    def pursuit(self) -> Pursuit:
        """The active candidate's pursuit at ``/exec/pursuit`` (a fresh one if none yet)."""
        p = self.read_or("/exec/pursuit", None)
        return p if p is not None else Pursuit()


def reachable_frontiers(frontiers) -> list:
    """The frontiers of ``/map/frontiers`` the planner can reach (finite distance); what the
    frontier leaves choose among and what ``FrontiersExhausted`` finds empty."""
    return [f for f in frontiers or [] if np.isfinite(f.distance)]


class FrontierLeaf(Leaf):
    """A base for the leaves that choose the frontier to explore (the stack's
    ``FrontierSubgoal``, SEARCH's ``SearchFrontierSubgoal``): their shared params and the
    keep-the-current-frontier rule (:func:`~consistnav_bt.algo.stability.keep_frontier`),
    so that a subclass only scores the reachable frontiers (``ABSTRACT``: never registered
    itself). A subclass extends ``PARAMS`` (``{**FrontierLeaf.PARAMS, ...}``) and ``READS``.
    """

    ABSTRACT = True
    PARAMS = {
        "distance_weight": Param(float, 0.03, "score penalty per metre of planner distance", range=(0.0, None)),
        "hysteresis": Param(float, 0.05, "score margin a new frontier needs to replace the current one", range=(0.0, None)),
        "reach_radius": Param(float, 0.5, "metres: the current frontier subgoal counts as reached", range=(0.0, None)),
        "keep_radius": Param(float, 0.75, "metres: a frontier this close to the current subgoal is the same frontier", range=(0.0, None)),
    }
    READS = ("/map/frontiers", "/obs/pose", "/plan/subgoal", "/plan/subgoal_kind")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def no_frontier(self) -> Status:
        """No reachable frontier: ``/plan/subgoal`` = None, kind ``none``; FAILURE."""
        self.write("/plan/subgoal", None)
        self.write("/plan/subgoal_kind", "none")
        self.feedback_message = "no reachable frontier"
        return Status.FAILURE

    def follow_frontier(self, waypoints, score) -> Status:
        """Write the frontier to pursue among ``waypoints`` scored ``score``: the current
        frontier subgoal while it holds, else the best-scored (``keep_frontier``); SUCCESS."""
        wps = np.asarray(waypoints, dtype=float)
        score = np.asarray(score, dtype=float)
        current = self.read_or("/plan/subgoal", None)
        if self.read_or("/plan/subgoal_kind", "none") != "frontier":
            current = None
        pose = np.asarray(self.read("/obs/pose"), float)
        best = keep_frontier(wps, score, current, pose[:2], self.p.keep_radius, self.p.reach_radius,
                             self.p.hysteresis)
        self.write("/plan/subgoal", wps[best].copy())
        self.write("/plan/subgoal_kind", "frontier")
        self.feedback_message = f"frontier {best} of {len(wps)}, score {score[best]:.3f}"
        return Status.SUCCESS
