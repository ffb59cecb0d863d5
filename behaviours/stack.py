"""The stack's leaves: perceive, map, choose a frontier, plan, emit, and the initial scan.

Thin over the :class:`~consistnav_bt.interfaces.NavStack` published at ``/episode/stack`` (the
pybullet :class:`~consistnav_bt.stack.navigation.NavigationStack`, or the world-free harness): each
leaf reads the blackboard, calls the stack, writes back. All logic lives in
``consistnav_bt`` (perception/, mapping/, planning/, navstack.py); this file only wires it.

A step of the full tree, in the order DESIGN.md gives (executive leaves elided)::

    - Perceive
    - UpdateMaps
    - ...                 # candidate memory, executive (writes /plan/subgoal)
    - PlanAction
    - ...                 # stability guards (may rewrite /plan/proposed_action)
    - EmitAction
"""

from __future__ import annotations

import numpy as np
import py_trees

from consistnav_bt.interfaces import Observation
from consistnav_bt.leaves import FrontierLeaf, Leaf, Param, reachable_frontiers
from consistnav_bt.task import ACTIONS, LEFT, RIGHT

_OBS = ("/obs/rgb", "/obs/depth", "/obs/seg", "/obs/pose", "/obs/step", "/obs/collided")
S = py_trees.common.Status


def _observation(leaf: Leaf) -> Observation:
    """The step's :class:`Observation`, rebuilt from the ``/obs/*`` keys."""
    return Observation(rgb=leaf.read("/obs/rgb"), depth=leaf.read("/obs/depth"),
                       seg=leaf.read("/obs/seg"), pose=np.asarray(leaf.read("/obs/pose"), float),
                       step=int(leaf.read("/obs/step")), collided=bool(leaf.read("/obs/collided")))


class Perceive(Leaf):
    """Run the stack's detector on this step's observation: ``/perception/detections``.

    Each detection carries its world ``position`` (the object's estimated centre) when
    depth allowed projecting it. Bad frames and detector exceptions give an empty list
    and are counted in the stack's ``stats``; always SUCCESS.

    Usage in YAML::

        - Perceive
    """

    READS = _OBS + ("/episode/stack", "/episode/target")
    WRITES = ("/perception/detections",)

    def update(self):
        stack = self.read("/episode/stack")
        self.write("/perception/detections", stack.perceive(_observation(self), self.read("/episode/target")))
        return S.SUCCESS


class UpdateMaps(Leaf):
    """Fold this step into the maps; publish ``/map/occupancy``, ``/map/value``, ``/map/nav``, ``/map/frontiers``.

    Occupancy/explored grids and the value map are updated incrementally from the depth
    and the frame's ITM-like score; ``/map/nav`` answers planner distances from the agent;
    ``/map/frontiers`` lists the frontiers with their values and planner distances (set
    ``frontiers: false`` in a tree that never explores, to skip computing them). Always SUCCESS.

    Usage in YAML::

        - UpdateMaps
        - UpdateMaps: {frontiers: false}
    """

    PARAMS = {"frontiers": Param(bool, True, "compute /map/frontiers this step (needs a distance field)")}
    READS = _OBS + ("/episode/stack", "/episode/target", "/perception/detections")
    WRITES = ("/map/occupancy", "/map/frontiers", "/map/value", "/map/nav")

    def update(self):
        stack = self.read("/episode/stack")
        dets = self.read_or("/perception/detections", [])
        stack.update_maps(_observation(self), dets, self.read("/episode/target"))
        self.write("/map/occupancy", getattr(stack, "occupancy", None))
        self.write("/map/value", getattr(stack, "values", None))
        self.write("/map/nav", stack.nav())
        self.write("/map/frontiers", stack.frontiers() if self.p.frontiers else [])
        return S.SUCCESS


class FrontierSubgoal(FrontierLeaf):
    """Choose the frontier to explore: ``/plan/subgoal`` = its waypoint, kind ``frontier``.

    Score of a reachable frontier (eq. in docs/stack.md): ``value - distance_weight *
    distance``, ``value`` from the VLFM-style value map, ``distance`` the planner distance.
    The current frontier subgoal is kept while a frontier still lies within
    ``keep_radius`` of it, the agent is farther than ``reach_radius`` from it, and no other
    frontier beats it by more than ``hysteresis`` (no dithering between two frontiers).
    SUCCESS with a subgoal; FAILURE when no frontier is reachable (frontier exhaustion),
    after writing ``/plan/subgoal`` = None and kind ``none``.

    Usage in YAML::

        - FrontierSubgoal
        - FrontierSubgoal: {distance_weight: 0.05, hysteresis: 0.1}
    """

    PARAMS = {
        **FrontierLeaf.PARAMS,
        "min_size": Param(int, 0, "ignore frontiers with fewer boundary cells (on top of the stack's own minimum)", range=(0, None)),
    }

    def update(self):
        frontiers = [f for f in reachable_frontiers(self.read_or("/map/frontiers", []))
                     if f.size >= self.p.min_size]
        if not frontiers:
            return self.no_frontier()
        score = np.array([f.value for f in frontiers]) - self.p.distance_weight * np.array([f.distance for f in frontiers])
        return self.follow_frontier([f.waypoint for f in frontiers], score)


class PlanAction(Leaf):
    """Plan to ``/plan/subgoal``: ``/plan/path`` and ``/plan/proposed_action`` (never STOP).

    Geodesic path on the inflated map, then turn if the heading error exceeds 15 degrees,
    else FORWARD. With no subgoal, or an unreachable one, the proposal is ``LEFT`` (turn in
    place to see more) and the path None. SUCCESS, or FAILURE in that case if
    ``fail_if_unreachable``.

    Usage in YAML::

        - PlanAction
        - PlanAction: {fail_if_unreachable: true}
    """

    PARAMS = {"fail_if_unreachable": Param(bool, False, "FAILURE (instead of SUCCESS with LEFT) when there is no path")}
    READS = ("/plan/subgoal", "/episode/stack")
    WRITES = ("/plan/path", "/plan/proposed_action")

    def update(self):
        goal = self.read_or("/plan/subgoal", None)
        stack = self.read("/episode/stack")
        action, path = stack.plan_action(np.asarray(goal, float)) if goal is not None else (LEFT, None)
        self.write("/plan/path", path)
        self.write("/plan/proposed_action", action)
        if path is None:
            self.feedback_message = "no subgoal" if goal is None else "subgoal unreachable"
            return S.FAILURE if self.p.fail_if_unreachable else S.SUCCESS
        self.feedback_message = f"{action}, path of {len(path)} points"
        return S.SUCCESS


class EmitAction(Leaf):
    """Emit the step's action: copy ``/plan/proposed_action`` to ``/act/action``.

    If nothing valid was proposed this step, emit ``default`` (a turn: the agent keeps
    looking rather than ending the episode). Always SUCCESS. The last leaf of every tree.

    Usage in YAML::

        - EmitAction
        - EmitAction: {default: RIGHT}
    """

    PARAMS = {"default": Param(str, LEFT, "action when none was proposed", choices=(LEFT, RIGHT))}
    READS = ("/plan/proposed_action",)
    WRITES = ("/act/action",)

    def update(self):
        proposed = self.read_or("/plan/proposed_action", None)
        action = proposed if proposed in ACTIONS else self.p.default
        self.write("/act/action", action)
        self.feedback_message = action if proposed in ACTIONS else f"{action} (nothing proposed)"
        return S.SUCCESS


class InitialScan(Leaf):
    """The 360-degree turn-in-place scan of VLFM and ApexNav at the start of an episode.

    For the first ``turns`` steps of the episode (``/obs/step < turns``) it proposes
    ``LEFT`` (``/plan/proposed_action``, path None) and returns
    SUCCESS: this step belongs to the scan. From then on it returns FAILURE without writing
    anything, so in a selector the next branch (the executive) takes over. 12 turns of 30
    degrees are one full turn. Perception and mapping run during the scan as on any step:
    put it after UpdateMaps and the candidate memory, before the executive. See
    ``trees/subtrees/initial_scan.yaml``.

    Usage in YAML::

        - selector:
            - InitialScan: {turns: 12}
            - subtree: executive
    """

    PARAMS = {"turns": Param(int, 12, "LEFT turns at the start of the episode (12 x 30 deg = 360 deg)", range=(0, 100))}
    READS = ("/obs/step",)
    WRITES = ("/plan/proposed_action", "/plan/path")

    def update(self):
        step = int(self.read("/obs/step"))
        if step >= self.p.turns:
            self.feedback_message = "scan done"
            return S.FAILURE
        self.write("/plan/proposed_action", LEFT)
        self.write("/plan/path", None)
        self.feedback_message = f"scan turn {step + 1} of {self.p.turns}"
        return S.SUCCESS
