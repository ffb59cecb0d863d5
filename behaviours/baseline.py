"""Leaves of the non-executive baseline (``trees/ablation/non_executive.yaml``).

A VLFM/ApexNav-style detect-then-go loop over :mod:`consistnav_bt.algo.baseline`: fuse target
detections, head for the most confident object once it is confident and seen twice, stop
near it, explore frontiers otherwise. No state machine, no candidate memory.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo.baseline import ObjectMap
from consistnav_bt.leaves import Leaf, Param
from consistnav_bt.task import STOP

OK, NO = Status.SUCCESS, Status.FAILURE


class FuseTargetDetections(Leaf):
    """Fuse this step's target detections into the baseline's object map ``/memory/objects``.

    Usage in YAML::

        - FuseTargetDetections: {merge_radius: 0.75, min_score: 0.1}
    """

    PARAMS = {
        "merge_radius": Param(float, 0.75, "a detection within this of an object (m) fuses into it", range=(0.05, 5.0)),
        "min_score": Param(float, 0.1, "detections scored below this are ignored", range=(0.0, 1.0)),
    }
    READS = ("/perception/detections", "/episode/target", "/obs/step", "/memory/objects")
    WRITES = ("/memory/objects",)

    def update(self) -> Status:
        objects = self.read_or("/memory/objects", None)
        if objects is None:
            objects = ObjectMap(merge_radius=self.p.merge_radius)
            self.write("/memory/objects", objects)
        target, t = self.read("/episode/target"), self.read("/obs/step")
        for det in self.read_or("/perception/detections", ()) or ():
            if det.category == target and det.score >= self.p.min_score and det.position is not None:
                objects.add(det.position, float(det.score), t)
        return OK


class BaselineTargetSubgoal(Leaf):
    """Head for the most confident fused object once ``conf >= tau_conf`` and it was seen in
    ``min_frames`` frames: ``/plan/subgoal`` = the nearest navigable point beside it (kind
    ``approach``). FAILURE when no object qualifies (explore instead).

    Usage in YAML::

        - selector: [BaselineTargetSubgoal: {tau_conf: 0.5, min_frames: 2}, FrontierSubgoal]
    """

    PARAMS = {
        "tau_conf": Param(float, 0.5, "an object this confident (max detector score) is a goal", range=(0.0, 1.0)),
        "min_frames": Param(int, 2, "an object must be seen in at least this many frames", range=(1, 1000)),
        "dock_r_min": Param(float, 0.5, "the approach point lies at least this far from the object (m)", range=(0.0, 5.0)),
        "dock_r_max": Param(float, 0.85, "the approach point lies at most this far from the object (m), widened if none is free", range=(0.05, 5.0)),
    }
    READS = ("/memory/objects", "/map/nav", "/episode/stack")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        objects = self.read_or("/memory/objects", None)
        i = -1 if objects is None else objects.best(self.p.tau_conf, self.p.min_frames)
        if i < 0:
            return NO
        nav = self.nav_query()
        key = (i, round(float(objects.xy[i, 0]), 1), round(float(objects.xy[i, 1]), 1))
        goal = objects.docks.get(key)
        if goal is None or not np.isfinite(nav.distance(goal)):
            goal = None
            for factor in (1.0, 1.5, 2.0, 3.0):
                pts = np.asarray(nav.docking_points(objects.xy[i], self.p.dock_r_min,
                                                    self.p.dock_r_max * factor)).reshape(-1, 2)
                if len(pts):
                    goal = pts[0].copy()
                    break
            if goal is None:
                return NO
            objects.docks[key] = goal
        self.write("/plan/subgoal", goal)
        self.write("/plan/subgoal_kind", "approach")
        return OK


class BaselineStop(Leaf):
    """STOP when heading for an object and within ``r_stop`` (planner distance) of the point
    beside it; SUCCESS always (after PlanAction).

    Usage in YAML::

        - PlanAction
        - BaselineStop: {r_stop: 0.28}
    """

    PARAMS = {"r_stop": Param(float, 0.28, "stop within this planner distance of the approach point (m)", range=(0.0, 5.0))}
    READS = ("/plan/subgoal", "/plan/subgoal_kind", "/map/nav", "/episode/stack")
    WRITES = ("/plan/proposed_action",)

    def update(self) -> Status:
        goal = self.read_or("/plan/subgoal", None)
        if goal is not None and self.read_or("/plan/subgoal_kind", "none") == "approach":
            if self.nav_query().distance(np.asarray(goal)) <= self.p.r_stop:
                self.write("/plan/proposed_action", STOP)
        return OK
