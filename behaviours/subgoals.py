"""Subgoals (paper Sec. 3.5, eq. (subgoal)): where the planner drives in each state, and the STOP proposal.

Candidate-conditioned subgoals (i*'s docking point), the recovery subgoal, holding and
facing the candidate at the docking point in VERIFY, and ``StopOnSuccess``: STOP is
proposed in SUCCESS only (the guards intercept any other).

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.algo.stability import (blank_look, docking_point, escape_subgoal, facing,
                                          frontier_scores, keep_recovery_subgoal, turn_toward)
from consistnav_bt.engine import blackboard
from consistnav_bt.leaves import ExecutiveLeaf, FrontierLeaf, Leaf, Param, reachable_frontiers
from consistnav_bt.task import STOP

blackboard.define("/plan/wander", "dict | None", "RecoverySubgoal's held subgoal: xy, the step it "
                  "was chosen (since) and last written (step)")

#: Face turns in a row the same way before FaceCandidateAtDock lets the planner's action through.
MAX_FACE_TURNS = 6

OK, NO = Status.SUCCESS, Status.FAILURE


class CandidateSubgoal(ExecutiveLeaf):
    """The candidate-conditioned subgoal gamma_t* of eq. (subgoal): i*'s docking point.

    Writes ``/plan/subgoal`` (the docking point, or the centre mu until one is chosen) and
    ``/plan/subgoal_kind`` (``kind``). With ``kind: verify``, once VERIFY has moved on to
    another viewpoint (``NextVerifyView``), the subgoal is that viewpoint
    (``/exec/pursuit.view_xy``). FAILURE without an active candidate.

    Usage in YAML::

        - CandidateSubgoal: {kind: approach}
    """

    PARAMS = {"kind": Param(str, "approach", "the intent written to /plan/subgoal_kind",
                            choices=("approach", "verify", "dock"))}
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        goal = mem.dock_of(i)
        if self.p.kind == "verify":
            pursuit = self.pursuit()
            if pursuit.candidate == i and pursuit.view_xy is not None:
                goal = np.asarray(pursuit.view_xy, dtype=float)
        self.write("/plan/subgoal", goal if goal is not None else mem.mu[i].copy())
        self.write("/plan/subgoal_kind", self.p.kind)
        return OK


class RecoverySubgoal(Leaf):
    """A recovery subgoal: a free, reachable point ``radius`` away, away from the heading the
    agent was pursuing and from the failed regions F_t (the FAILOVER tick's subgoal, and
    SEARCH's when no frontier is left).

    The point is chosen once, when the leaf starts writing recovery subgoals (it did not
    write the previous step's), and then **held** (``/plan/wander``) until the agent is
    within ``reach_radius`` of it, it is no longer free or reachable, or ``hold_steps``
    steps have passed; then the next one is chosen from the pose of that moment. Chosen
    afresh every step, "away from the heading" is always straight behind the agent: it
    turns towards it, and the point behind moves with the turn, so the agent turns on the
    spot for the rest of the episode (LEFT, RIGHT, LEFT, ... when the heading error sits
    at 180 degrees: 350 steps of it on ``apartment-0112-e00`` of val before this was fixed).

    Usage in YAML::

        - RecoverySubgoal: {radius: 1.0, hold_steps: 30}
    """

    PARAMS = {
        "radius": Param(float, 1.0, "distance of the recovery subgoal from the agent (m)", range=(0.1, 10.0)),
        "region_radius": Param(float, 0.4, "radius of a failed region (m)", range=(0.0, 5.0)),
        "reach_radius": Param(float, 0.3, "the held subgoal is reached within this distance (m)", range=(0.0, 5.0)),
        "hold_steps": Param(int, 30, "steps a recovery subgoal is held at most before the next is chosen", range=(1, 10000)),
    }
    READS = ("/obs/pose", "/obs/step", "/map/nav", "/episode/stack", "/exec/failed_regions", "/plan/wander")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind", "/plan/wander")

    def update(self) -> Status:
        pose, step = self.read("/obs/pose"), self.read("/obs/step")
        nav = self.nav_query()
        held = self.read_or("/plan/wander", None)
        if held is not None and keep_recovery_subgoal(held, pose, step, nav, self.p.reach_radius,
                                                      self.p.hold_steps):
            goal = np.asarray(held["xy"], dtype=float)
            since = held["since"]
        else:
            goal = escape_subgoal(pose, nav, self.read("/exec/failed_regions"),
                                  self.p.radius, self.p.region_radius)
            since = step
        self.write("/plan/wander", None if goal is None else
                   {"xy": [float(goal[0]), float(goal[1])], "since": int(since), "step": int(step)})
        self.write("/plan/subgoal", goal if goal is not None else np.asarray(pose[:2], dtype=float))
        self.write("/plan/subgoal_kind", "recovery")
        return OK


class SearchFrontierSubgoal(FrontierLeaf):
    """SEARCH's frontier, somewhere new after a rejection: ``/plan/subgoal`` = the waypoint
    of the frontier of highest :func:`stability.frontier_scores`, kind ``frontier``.

    The stack's ``FrontierSubgoal`` score (value map minus ``distance_weight`` per metre of
    planner distance) minus ``lambda_r`` for a frontier within ``reject_radius`` of a failed
    region F_t (``/exec/failed_regions``: rejected candidates' centres and the places a
    recovery started), so after a candidate is rejected the next frontier is away from it
    (the value map is still high round a rejected look-alike). With F_t empty it chooses
    exactly as ``FrontierSubgoal``, whose keep-the-current-frontier rule it shares (keep
    while a frontier lies within ``keep_radius`` of it, the agent is farther than
    ``reach_radius`` and nothing beats it by ``hysteresis``). FAILURE when no frontier is
    reachable, after writing ``/plan/subgoal`` = None and kind ``none``.

    Usage in YAML::

        - selector: [SearchFrontierSubgoal: {lambda_r: 0.3, reject_radius: 2.0}, RecoverySubgoal]
    """

    PARAMS = {
        **FrontierLeaf.PARAMS,
        "lambda_r": Param(float, 0.3, "score penalty of a frontier near a failed region (value-map units; 0.3 = 10 m of detour)", range=(0.0, None)),
        "reject_radius": Param(float, 2.0, "metres: a frontier this close to a failed region is near it", range=(0.0, None)),
    }
    READS = (*FrontierLeaf.READS, "/exec/failed_regions")

    def update(self) -> Status:
        frontiers = reachable_frontiers(self.read_or("/map/frontiers", []))
        if not frontiers:
            return self.no_frontier()
        wps = np.array([f.waypoint for f in frontiers], dtype=float)
        score = frontier_scores([f.value for f in frontiers], [f.distance for f in frontiers], wps,
                                self.read_or("/exec/failed_regions", None), self.p.distance_weight,
                                self.p.lambda_r, self.p.reject_radius)
        return self.follow_frontier(wps, score)


class RevisitSubgoal(ExecutiveLeaf):
    """Go back to where the target was seen: the subgoal is the docking point of the
    candidate :meth:`CandidateMemory.revisit` picks (kind ``revisit``); FAILURE if none.

    In SEARCH after the frontiers are exhausted (between ``FrontierSubgoal`` and the
    aimless ``RecoverySubgoal``) this is what keeps a failover from forgetting: a candidate
    failed by a verification that could not see it, or one the detector labelled a
    look-alike as often as the target, gets new frames only if the agent looks again, so
    the agent returns to the best place target detections were seen (highest pi among the
    candidates seen in ``min_frames`` frames that may still come back: not failed for good,
    cooldown over) that it has not been near for ``after`` steps, and keeps going there
    until it has been near it (the candidate whose centre lies within ``keep_radius`` of the
    current revisit subgoal stays the goal while it is revisitable). New evidence there
    makes the candidate viable again and SEARCH re-commits to it through SUSPECT. (Until this was fixed the agent wandered
    1 m at a time once the frontiers were gone: 227-322 of the SEARCH steps of the four
    no-STOP episodes of val's first 20, e.g. ``apartment-0118-e00``, which never returned
    to the chair it had failed.)

    Usage in YAML::

        - selector: [SearchFrontierSubgoal, RevisitSubgoal: {after: 100}, RecoverySubgoal]
    """

    PARAMS = {
        "after": Param(int, 100, "a candidate the agent was near within this many steps is not revisited yet", range=(0, 100000)),
        "min_frames": Param(int, 2, "only candidates seen in at least this many target frames are revisited", range=(1, 1000)),
        "keep_radius": Param(float, 1.5, "the current revisit goal is kept while a revisitable candidate's centre lies within this of it (m)", range=(0.0, 10.0)),
        "dock_r_min": Param(float, 0.5, "the revisit point lies at least this far from the candidate's centre (m)", range=(0.0, 5.0)),
        "dock_r_max": Param(float, 0.85, "... and at most this (m), widened if none is free", range=(0.05, 5.0)),
        "lambda_v": Param(float, 1.0, "lambda_v of eq. (subgoal) for the revisit point (m)", range=(0.0, 100.0)),
        "lambda_f": Param(float, 2.0, "lambda_f of eq. (subgoal) for the revisit point (m)", range=(0.0, 100.0)),
        "region_radius": Param(float, 0.4, "a point within this of a region's centre is in it (m)", range=(0.0, 5.0)),
    }
    READS = ("/memory/pcm", "/obs/step", "/map/nav", "/episode/stack", "/exec/visited",
             "/exec/failed_regions", "/plan/subgoal", "/plan/subgoal_kind")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        mem = self.memory()
        if mem is None or len(mem) == 0:
            return NO
        ok = mem.revisitable(self.read("/obs/step"), self.p.after, self.p.min_frames)
        if not ok.any():
            return NO
        i = int(np.argmax(np.where(ok, mem.pi, -np.inf)))
        current = self.read_or("/plan/subgoal", None)
        if current is not None and self.read_or("/plan/subgoal_kind", None) == "revisit":
            near = np.where(ok, np.linalg.norm(mem.mu - np.asarray(current, dtype=float)[:2], axis=1), np.inf)
            if near.min() <= self.p.keep_radius:
                i = int(np.argmin(near))
        goal = mem.dock_of(i)
        if goal is None:
            goal = docking_point(self.nav_query(), mem.mu[i], self.p.dock_r_min, self.p.dock_r_max,
                                 self.read("/exec/visited"), self.read("/exec/failed_regions"),
                                 self.p.lambda_v, self.p.lambda_f, self.p.region_radius)
        if goal is None:
            return NO
        self.write("/plan/subgoal", np.asarray(goal, dtype=float))
        self.write("/plan/subgoal_kind", "revisit")
        self.feedback_message = f"revisit candidate {i} at ({goal[0]:.2f}, {goal[1]:.2f})"
        return OK


class HoldPosition(Leaf):
    """Subgoal = where the agent is (``kind: none``): nothing left to reach (SUCCESS).

    Usage in YAML::

        - state: {is: SUCCESS, children: [HoldPosition]}
    """

    READS = ("/obs/pose",)
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        self.write("/plan/subgoal", np.asarray(self.read("/obs/pose")[:2], dtype=float))
        self.write("/plan/subgoal_kind", "none")
        return OK


class FaceCandidateAtDock(ExecutiveLeaf):
    """At the verification viewpoint in VERIFY (and the docking point in FINAL_APPROACH):
    hold position and face i*.

    VERIFY is close-range verification (Sec. 3.4): once the agent is at i*'s docking point
    the evidence of eq. (verified_gate) - hits h_t, kappa_t, m+, ITM - has to come from the
    detector looking *at the candidate*. Driving on to the docking point itself does not
    help there: with 0.25 m steps the planner overshoots a point closer than a step, turns a
    half circle back (with the candidate out of view) and overshoots again, until the
    verify budget runs out. So, after PlanAction (like StopOnSuccess), when the state is
    VERIFY or FINAL_APPROACH and the planner distance ``d_now`` to i*'s docking point is at
    most ``r_hold``, the proposal is replaced by the turn towards i*'s centre mu (LEFT if mu
    is to the left of the heading, else RIGHT): the agent turns to face the candidate and
    then keeps its heading within one turn (30 degrees) of mu, alternating sides, so mu
    stays in the 79-degree field of view while the window fills, and its position - hence
    d_best <= r_stop and the Docked check of FINAL_APPROACH - does not change. It writes
    ``/plan/subgoal_kind = "face"``, which tells AntiSpin these turns are looking at the
    candidate, not spinning (they are bounded by VERIFY's ``looks`` per viewpoint instead).
    In VERIFY the place to hold is the current *viewpoint*: the docking point first, then
    the viewpoints ``NextVerifyView`` moves to (``/exec/pursuit.d_view``); each step held
    there in VERIFY with mu within ``facing_deg`` of the heading (in the camera's view: its
    half field of view is 39.5 degrees) counts one look (``/exec/pursuit.looked``), which
    ``VerifyViewDone`` compares with ``looks``; the turns that bring mu into view first do
    not count (at most a half turn). A look whose frame has valid depth on less than
    ``min_valid`` of its pixels is a *blank* look (:func:`stability.blank_look`: the camera
    against a wall between viewpoint and candidate); ``/exec/pursuit.blank`` counts them in
    a row, and ``ViewBlocked`` ends such a view early. Farther than ``r_hold``, in any other
    state, or with mu within 5 cm of the agent (no bearing to face) it changes nothing; and
    it never makes more than ``MAX_FACE_TURNS`` (6, a half turn) face turns in a row the
    same way: a candidate not faced after a half turn has no usable bearing, and the
    planner's action goes through (then AntiSpin bounds it as any turn). The count starts afresh at every hold: a step not
    held (driving to the next viewpoint) resets it, so the turns made at one viewpoint do not
    shorten the next one's. Always SUCCESS.

    Usage in YAML::

        - PlanAction
        - FaceCandidateAtDock: {r_hold: 0.28}
        - StopOnSuccess
        - subtree: guards
    """

    PARAMS = {
        "r_hold": Param(float, 0.28, "within this planner distance of the viewpoint (m) VERIFY (and FINAL_APPROACH, of the docking point) hold position and turn to face the candidate; the tree passes r_stop", range=(0.0, 5.0)),
        "facing_deg": Param(float, 30.0, "a step held with the candidate's centre within this of the heading (deg) counts as a look", range=(0.0, 180.0)),
        "min_valid": Param(float, 0.1, "a look whose frame has valid depth on less than this share of its pixels is blank (/exec/pursuit.blank)", range=(0.0, 1.0)),
    }
    READS = ("/exec/state", "/exec/active", "/exec/pursuit", "/memory/pcm", "/obs/pose", "/obs/depth",
             "/obs/camera")
    WRITES = ("/plan/proposed_action", "/plan/subgoal_kind")

    _face_run = 0
    _face_dir: str | None = None

    def update(self) -> Status:
        state = self.read("/exec/state")
        if state not in (states.VERIFY, states.FINAL_APPROACH):
            self._face_run, self._face_dir = 0, None
            return OK
        mem, i = self.memory(), self.read("/exec/active")
        pursuit = self.pursuit()
        verifying = state == states.VERIFY
        d = pursuit.d_view if verifying else pursuit.d_now
        if mem is None or not 0 <= i < len(mem) or pursuit.candidate != i or not d <= self.p.r_hold:
            self._face_run, self._face_dir = 0, None   # not holding: the next hold starts afresh
            return OK
        pose = self.read("/obs/pose")
        if math.hypot(mem.mu[i][0] - pose[0], mem.mu[i][1] - pose[1]) < 0.05:
            self._face_run, self._face_dir = 0, None
            return OK   # a centre under the agent has no bearing: nothing to face
        action = turn_toward(pose, mem.mu[i])
        run = self._face_run + 1 if action == self._face_dir else 1
        if run > MAX_FACE_TURNS:     # a half turn without facing it: the bearing is no use
            self._face_run, self._face_dir = 0, None
            return OK
        self._face_run, self._face_dir = run, action
        self.write("/plan/proposed_action", action)
        self.write("/plan/subgoal_kind", "face")
        if verifying and facing(pose, mem.mu[i], self.p.facing_deg):
            pursuit.looked += 1
            depth, camera = self.read_or("/obs/depth", None), self.read_or("/obs/camera", None)
            if depth is not None and camera is not None:
                blank = blank_look(depth, camera, self.p.min_valid)
                pursuit.blank = pursuit.blank + 1 if blank else 0
        self.feedback_message = (f"at viewpoint {pursuit.view if verifying else 'dock'} ({d:.2f} m): "
                                 f"{action} to face candidate {i}")
        return OK


class StopOnSuccess(Leaf):
    """In SUCCESS, propose STOP (after PlanAction, which never proposes it); SUCCESS always.

    The only leaf of the executive trees that proposes STOP: the state machine reaches
    SUCCESS only through the verified gate and the docking check, so STOP is only ever
    emitted behind eq. (verified_gate).

    Usage in YAML::

        - PlanAction
        - StopOnSuccess
        - subtree: guards
    """

    READS = ("/exec/state",)
    WRITES = ("/plan/proposed_action",)

    def update(self) -> Status:
        if self.read("/exec/state") == states.SUCCESS:
            self.write("/plan/proposed_action", STOP)
        return OK
