"""Leaves of the careful peer (``trees/peers/careful.yaml``): the baseline plus what a careful
engineer adds without the paper.

Thin over :mod:`consistnav_bt.algo.careful`: ``UpdateCarefulTracks`` fuses detections into
tracks whose confidence decays (faster when a track is looked at and not seen) and is cut by
look-alike labels; ``CarefulGoalSubgoal`` heads for the most confident track; after
``PlanAction``, ``CarefulArrival`` looks at the goal on arrival and STOPs only when it is
re-detected and the stop rule holds (N target frames, the target label in the majority,
mean ITM over a threshold), else rejects it. No state machine, no candidate memory, no
guards: the structure is the baseline's.

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import careful
from consistnav_bt.leaves import Leaf, Param
from consistnav_bt.task import LEFT, RIGHT, STOP

OK, NO = Status.SUCCESS, Status.FAILURE


def _tracks_params() -> dict[str, Param]:
    d = careful.CarefulConfig()
    return {
        "radius": Param(float, d.radius, "a detection within this of a track (m) is associated with it", range=(0.05, 5.0)),
        "decay": Param(float, d.decay, "every track's confidence is multiplied by this each frame", range=(0.0, 1.0)),
        "miss_decay": Param(float, d.miss_decay, "extra factor on a frame the track is in view and not detected", range=(0.0, 1.0)),
        "conflict_weight": Param(float, d.conflict_weight, "a look-alike label multiplies conf by 1 - conflict_weight x score", range=(0.0, 1.0)),
        "itm_threshold": Param(float, d.itm_threshold, "ITM at which a target detection's boost is full (proportionally less below)", range=(0.0, 1.0)),
        "min_score": Param(float, d.min_score, "detections scored below this are ignored", range=(0.0, 1.0)),
        "view_range": Param(float, d.view_range, "a track farther than this (m) is not in view (misses there are normal)", range=(0.0, 20.0)),
        "view_margin_deg": Param(float, d.view_margin_deg, "a track is in view only this far inside the field of view (degrees)", range=(0.0, 90.0)),
        "occlusion_margin": Param(float, d.occlusion_margin, "depth this much nearer than the track (m) occludes it", range=(0.0, 5.0)),
    }


class UpdateCarefulTracks(Leaf):
    """Fuse this step's detections into the careful peer's tracks ``/memory/careful``.

    Creates the :class:`~consistnav_bt.algo.careful.TrackStore` on the first tick, then
    folds in the projected detections: target labels fuse into the nearest track within
    ``radius`` (else found one) and boost its confidence by score x ITM weight; labels of
    the target's look-alike group cut it; every track decays by ``decay`` per frame and by
    ``miss_decay`` more when it is in view (field of view, ``view_range``, not occluded in
    the depth image) and not detected. A detection without a world position (no depth fix,
    as up close) counts for the committed goal when the goal is in view and the box spans
    its image column (``place_on_goal``); otherwise it is dropped. Always SUCCESS.

    Usage in YAML::

        - UpdateCarefulTracks: {radius: 0.75, decay: 0.99, miss_decay: 0.85, itm_threshold: 0.2}
    """

    PARAMS = _tracks_params()
    READS = ("/perception/detections", "/episode/target", "/obs/step", "/obs/pose", "/obs/depth",
             "/obs/camera", "/memory/careful")
    WRITES = ("/memory/careful",)

    def __init__(self, name: str | None = None, **params):
        super().__init__(name=name, **params)
        self.config = careful.CarefulConfig(**vars(self.p))

    def update(self) -> Status:
        store = self.read_or("/memory/careful", None)
        if store is None:
            store = careful.TrackStore(self.config)
            self.write("/memory/careful", store)
        target = self.read("/episode/target")
        camera = self.read_or("/obs/camera", None)
        view = None if camera is None else careful.View.of(
            camera, self.read("/obs/pose"), self.read_or("/obs/depth", None))
        pos, kinds, scores, itm = [], [], [], []
        for det in self.read_or("/perception/detections", ()) or ():
            kind = careful.evidence_kind(det.category, target)
            xy = det.position if det.position is not None else careful.place_on_goal(det.box, store, view)
            if kind == careful.IGNORE or xy is None:
                continue
            pos.append((float(xy[0]), float(xy[1])))
            kinds.append(kind)
            scores.append(float(det.score))
            itm.append(float(det.itm))
        store.update(np.asarray(pos).reshape(-1, 2), np.asarray(kinds, dtype=np.int64),
                     np.asarray(scores), np.asarray(itm), int(self.read("/obs/step")), view)
        self.feedback_message = f"{len(store)} tracks, goal {store.committed}"
        return OK


class CarefulGoalSubgoal(Leaf):
    """Head for the most confident track: its approach point, or FAILURE (explore instead).

    Writes ``/plan/subgoal`` = the goal track's approach point (kind ``approach``) and
    ``/plan/goal_object`` = its id (-1 when FAILURE).

    The goal is the most confident track with ``conf >= tau_conf``, seen in ``min_frames``
    frames and not rejected; a committed goal is kept while ``conf >= keep_conf`` unless
    another beats it by ``switch_margin``; a goal given up while the agent looks at it at
    its approach point (CarefulArrival) is rejected. The approach point is the nearest free point
    ``dock_r_min``-``dock_r_max`` from the track (the baseline's rule, widened if none is
    free), chosen again when the track moved more than ``dock_refresh`` or the point became
    unreachable, never while looking at the goal on arrival.

    Usage in YAML::

        - selector: [CarefulGoalSubgoal: {tau_conf: 0.5, min_frames: 2}, FrontierSubgoal]
    """

    PARAMS = {
        "tau_conf": Param(float, 0.5, "a track this confident (fused confidence) may become the goal", range=(0.0, 1.0)),
        "min_frames": Param(int, 2, "a track must be labelled the target in at least this many frames to become the goal", range=(1, 1000)),
        "keep_conf": Param(float, 0.25, "the committed goal is kept while its confidence is at least this", range=(0.0, 1.0)),
        "switch_margin": Param(float, 0.2, "another track replaces the committed goal only when more confident by this", range=(0.0, 1.0)),
        "dock_r_min": Param(float, 0.5, "the approach point lies at least this far from the track (m)", range=(0.0, 5.0)),
        "dock_r_max": Param(float, 0.85, "the approach point lies at most this far from the track (m), widened if none is free", range=(0.05, 5.0)),
        "dock_refresh": Param(float, 0.3, "choose a new approach point when the track moved more than this (m)", range=(0.0, 5.0)),
    }
    READS = ("/memory/careful", "/map/nav", "/episode/stack")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind", "/plan/goal_object", "/memory/careful")

    def update(self) -> Status:
        store = self.read_or("/memory/careful", None)
        i = -1
        if store is not None:
            p = self.p
            i = careful.settle_goal(store, p.tau_conf, p.min_frames, p.keep_conf, p.switch_margin)
        if i < 0:
            self.write("/plan/goal_object", -1)
            return NO
        nav = self.nav_query()
        d = float(nav.distance(store.dock)) if store.dock is not None else math.inf
        if careful.needs_new_dock(store, d, self.p.dock_refresh):
            goal = None
            for factor in (1.0, 1.5, 2.0, 3.0):
                pts = np.asarray(nav.docking_points(store.xy[i], self.p.dock_r_min,
                                                    self.p.dock_r_max * factor)).reshape(-1, 2)
                if len(pts):
                    goal = pts[0]
                    break
            store.set_dock(goal)
        if store.dock is None:
            self.write("/plan/goal_object", -1)
            self.feedback_message = f"track {i}: no free approach point"
            return NO
        self.write("/plan/subgoal", store.dock.copy())
        self.write("/plan/subgoal_kind", "approach")
        self.write("/plan/goal_object", i)
        self.feedback_message = f"track {i} (conf {store.conf[i]:.2f}, {int(store.hits[i])} frames)"
        return OK


class CarefulArrival(Leaf):
    """At the goal: look at it, STOP once re-detected and the stop rule holds, else reject it.

    After PlanAction, whose proposal it replaces at the goal; SUCCESS always.

    Arrival starts when the agent comes within ``arrive_radius`` (planner distance) of the
    approach point of ``/plan/goal_object``; within ``r_stop`` each step is a look frame:
    STOP when the track was labelled the target in ``n_frames`` frames and in more frames
    than a look-alike, its mean ITM is at least ``itm_threshold``, and it was re-detected
    as the target since arrival started; otherwise the agent turns towards the track's
    centre (LEFT or RIGHT, so it stays in view; ``/plan/subgoal_kind`` ``face``). After
    ``look_steps`` look frames without a STOP the track is rejected for the episode and the
    next tick explores (or heads for the next track). Farther away it changes nothing.

    Usage in YAML::

        - PlanAction
        - CarefulArrival: {r_stop: 0.28, arrive_radius: 0.5, look_steps: 8, n_frames: 4,
                           itm_threshold: 0.2}
    """

    PARAMS = {
        "r_stop": Param(float, 0.28, "at the goal within this planner distance of its approach point (m)", range=(0.0, 5.0)),
        "arrive_radius": Param(float, 0.5, "arrival starts within this planner distance of the approach point (m): target frames from then on are re-detections", range=(0.0, 10.0)),
        "look_steps": Param(int, 8, "look frames at the goal before it is rejected", range=(1, 500)),
        "n_frames": Param(int, 4, "the goal must have been labelled the target in at least this many frames", range=(1, 1000)),
        "itm_threshold": Param(float, 0.2, "the goal's mean ITM over its target frames must be at least this", range=(0.0, 1.0)),
    }
    READS = ("/plan/subgoal", "/plan/subgoal_kind", "/plan/goal_object", "/memory/careful", "/map/nav",
             "/episode/stack", "/obs/pose", "/obs/step")
    WRITES = ("/plan/proposed_action", "/plan/subgoal_kind", "/memory/careful")

    def update(self) -> Status:
        store, i = self.read_or("/memory/careful", None), self.read_or("/plan/goal_object", -1)
        goal = self.read_or("/plan/subgoal", None)
        if (store is None or i < 0 or i != store.committed or goal is None
                or self.read_or("/plan/subgoal_kind", "none") != "approach"):
            return OK
        d = float(self.nav_query().distance(np.asarray(goal)))
        p = self.p
        decision = careful.arrival_step(store, int(self.read("/obs/step")), d, p.r_stop,
                                        p.arrive_radius, p.look_steps, p.n_frames, p.itm_threshold)
        if decision == careful.STOP_HERE:
            self.write("/plan/proposed_action", STOP)
        elif decision == careful.LOOK:
            pose = np.asarray(self.read("/obs/pose"), dtype=float)
            dx, dy = store.xy[i] - pose[:2]
            err = (math.atan2(dy, dx) - pose[2] + math.pi) % (2.0 * math.pi) - math.pi
            self.write("/plan/proposed_action", LEFT if err > 0 else RIGHT)
            self.write("/plan/subgoal_kind", "face")
        if decision != careful.GO:
            self.feedback_message = f"track {i}: {decision} (look frame {store.look_frames} of {p.look_steps})"
        return OK
