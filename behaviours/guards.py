"""The four stability guards of Stability-Aware Action Control (paper Sec. 3.5).

They run after ``PlanAction``, in the order ``trees/subtrees/stability_guards.yaml`` lists
them, each reading the planner's ``/plan/proposed_action`` and possibly rewriting it (and
``/plan/subgoal``), or forcing the executive state (each declares in ``FORCES`` the edges it
can force, so the state-graph analysis sees them). All always return SUCCESS: a guard
corrects the step, it never aborts it. Every intervention is logged in ``/guard/events``.

============== ================================================ =========================
guard          rewrites                                         forces
============== ================================================ =========================
AntiSpin       a pure turn beyond the spin budget B_spin ->     -
               FORWARD towards a resampled subgoal >= margin
StallDetector  - (asks BoundedRecovery for an escape)           APPROACH -> VERIFY,
                                                                Q_commit -> FAILOVER
BoundedRecovery the action, while an escape runs (<= B_r steps) Q_commit -> FAILOVER
VerifiedStop   a STOP outside SUCCESS -> heading reset or        -
               replanned action
============== ================================================ =========================
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.stability import (TURNS, RecoveryState, SpinBudget, StallTracker,
                                          escape_subgoal, heading_error, log_event, stall_response,
                                          stalled, stop_outside_success, suppress_turn,
                                          translation_escape, turn_toward)
from consistnav_bt.engine.blackboard import TRANSITION_KEYS_READ, TRANSITION_KEYS_WRITE
from consistnav_bt.leaves import Leaf, Param
from consistnav_bt.task import ACTIONS, FORWARD, LEFT, STOP

OK = Status.SUCCESS


def _events(leaf: Leaf) -> list:
    events = leaf.read_or("/guard/events", None)
    if events is None:
        events = []
        leaf.write("/guard/events", events)
    return events


class AntiSpin(Leaf):
    """Anti-spin control: at most ``b_spin`` pure turns in a row (Sec. 3.5).

    The spin budget b_spin grows each step the pose turned (dtheta > 0) but moved less than
    ``delta_move``, and resets after a translation of at least ``delta_move``. Once
    ``b_spin >= b_spin`` (B_spin), a proposed LEFT/RIGHT is replaced: the guard resamples a
    subgoal at least ``margin`` away, straight ahead if that is free (the action becomes
    FORWARD and ``/plan/subgoal`` the resampled point), else in the free direction nearest
    the heading: the turn towards it replaces the proposed one (nothing ahead can be entered;
    the planner's turn, which may point the other way, would keep the agent turning on the
    spot: ``turned_to_free`` in ``/guard/events``). Before step
    ``start_step`` the budget is tracked but not enforced. (The initial 360-degree scan of
    ``trees/subtrees/initial_scan.yaml`` proposes its turns in a selector branch that skips
    PlanAction and the guards, so it needs no exemption.) Nor are the turns of
    FaceCandidateAtDock (``/plan/subgoal_kind == "face"``: at a verification viewpoint the
    agent turns to face the candidate and keep it in view, which is looking at it, not
    spinning): such a turn is never suppressed and does not count against the budget
    (``SpinBudget.exempt``); VERIFY bounds it instead, ``looks`` steps per viewpoint and
    ``views`` viewpoints. (Until this was fixed, past B_spin a face turn became a FORWARD,
    which against the candidate or a wall was blocked, so every later face turn became a
    blocked FORWARD too and the agent spent the verify budget facing one way:
    ``suppressed_face_turn`` on ``apartment-0102-e00`` and ``apartment-0118-e00`` of val.)

    Usage in YAML::

        - AntiSpin: {b_spin: 6, delta_move: 0.1, margin: 0.5}
    """

    PARAMS = {
        "b_spin": Param(int, 6, "B_spin: pure turns allowed in a row (6 x 30 deg = a half turn)", range=(1, 100)),
        "delta_move": Param(float, 0.1, "delta_move: a step moving less than this (m) is no translation", range=(0.0, 1.0)),
        "margin": Param(float, 0.5, "minimum translation margin of the resampled subgoal (m)", range=(0.25, 10.0)),
        "start_step": Param(int, 0, "the guard enforces the budget from this step on", range=(0, 100000)),
    }
    READS = ("/obs/pose", "/obs/step", "/map/nav", "/episode/stack", "/plan/proposed_action",
             "/plan/subgoal_kind", "/guard/spin", "/guard/events")
    WRITES = ("/guard/spin", "/plan/proposed_action", "/plan/subgoal", "/guard/events")

    def update(self) -> Status:
        spin = self.read_or("/guard/spin", None)
        if spin is None:
            spin = SpinBudget()
            self.write("/guard/spin", spin)
        pose = self.read("/obs/pose")
        b = spin.update(pose, self.p.delta_move)
        step = self.read("/obs/step")
        action = self.read("/plan/proposed_action")
        spin.exempt = action in TURNS and self.read_or("/plan/subgoal_kind", None) == "face"
        if step < self.p.start_step or spin.exempt or not suppress_turn(b, action, self.p.b_spin):
            return OK
        new_action, goal = translation_escape(pose, self.nav_query(), self.p.margin)
        if new_action is None:                     # nothing around is free: let the turn be
            return OK
        self.write("/plan/subgoal", goal)
        if new_action == FORWARD:
            self.write("/plan/proposed_action", FORWARD)
            spin.suppressed += 1
            log_event(_events(self), step, "AntiSpin", "suppressed_turn", b_spin=b, was=action)
            self.feedback_message = f"b_spin {b}: {action} -> FORWARD"
        elif new_action != action:                 # turn towards the free direction, not away
            self.write("/plan/proposed_action", new_action)
            log_event(_events(self), step, "AntiSpin", "turned_to_free", b_spin=b, was=action)
            self.feedback_message = f"b_spin {b}: {action} -> {new_action} (towards free space)"
        return OK


class StallDetector(Leaf):
    """Stall detection in committed states (Sec. 3.5).

    Counts the steps the agent moved less than ``delta_move`` and the steps the planner
    distance to the docking point has not fallen ``eps_d`` below its best; after ``k_s`` of
    either (K_s) it triggers, by candidate strength and proximity:

    * stalled in APPROACH within ``close_radius`` of the docking point -> VERIFY (verify from
      here; the verification window is opened);
    * a strong candidate (viable, ``c_hat >= tau_strong``) with fewer than
      ``max_recoveries`` recoveries -> asks BoundedRecovery for an escape;
    * otherwise -> the candidate is marked failed (n, f, decay, failed region) -> FAILOVER.

    In VERIFY the distance that must improve is the one to the current verification
    viewpoint (``/exec/pursuit.d_view``: the docking point, then the viewpoints VERIFY moves
    to; a new viewpoint restarts the count). At the viewpoint (``d_view <= r_stop``) in
    VERIFY, or the docking point in FINAL_APPROACH, standing still is expected and is not a
    stall; nor is anything while a recovery runs.

    Usage in YAML::

        - StallDetector: {k_s: 12, eps_d: 0.1, close_radius: 1.2}
    """

    PARAMS = {
        "k_s": Param(int, 12, "K_s: steps without progress that make a stall", range=(1, 10000)),
        "delta_move": Param(float, 0.1, "delta_move: a step moving less than this (m) makes no physical progress", range=(0.0, 1.0)),
        "eps_d": Param(float, 0.1, "eps_d: d_best must improve by this margin to count as progress (m)", range=(0.0, 5.0)),
        "close_radius": Param(float, 1.2, "a stall within this of the docking point in APPROACH triggers VERIFY (m)", range=(0.0, 20.0)),
        "tau_strong": Param(float, 0.5, "a viable candidate with c_hat at least this is strong (earns a recovery)", range=(0.0, 1.0)),
        "max_recoveries": Param(int, 2, "recoveries per candidate before a stall means failover", range=(0, 100)),
        "r_stop": Param(float, 0.28, "at the docking point (m) VERIFY and FINAL_APPROACH may stand still", range=(0.0, 5.0)),
    }
    READS = ("/obs/pose", "/obs/step", "/exec/state", "/exec/active", "/exec/pursuit",
             "/memory/pcm", "/guard/stall", "/guard/recovery", "/exec/failed_regions",
             "/guard/events") + TRANSITION_KEYS_READ
    WRITES = ("/guard/stall", "/guard/recovery", "/exec/failed_regions",
              "/guard/events") + TRANSITION_KEYS_WRITE
    FORCES = ((states.APPROACH, states.VERIFY), ("Q_commit", states.FAILOVER))

    def update(self) -> Status:
        tracker = self.read_or("/guard/stall", None)
        if tracker is None:
            tracker = StallTracker()
            self.write("/guard/stall", tracker)
        state = self.read("/exec/state")
        active = self.read("/exec/active")
        pose = self.read("/obs/pose")
        pursuit = self.read_or("/exec/pursuit", None) or Pursuit()
        rec = self.read_or("/guard/recovery", None)
        d_now = pursuit.d_now if pursuit.candidate == active else math.inf
        phase = state
        if state == states.VERIFY and pursuit.candidate == active:
            d_now, phase = pursuit.d_view, f"{state}/{pursuit.view}"
        if state not in states.Q_COMMIT or active < 0 or (rec is not None and rec.active):
            tracker.update(pose, d_now, self.p.delta_move, self.p.eps_d, -1, "")
            return OK
        no_move, no_improve = tracker.update(pose, d_now, self.p.delta_move, self.p.eps_d,
                                             active, phase)
        if state in (states.VERIFY, states.FINAL_APPROACH) and d_now <= self.p.r_stop:
            tracker.restart()
            return OK
        if not stalled(no_move, no_improve, self.p.k_s):
            return OK
        mem = self.read_or("/memory/pcm", None)
        step = self.read("/obs/step")
        strong = (mem is not None and mem.is_viable(active, step)
                  and mem.c_hat[active] >= self.p.tau_strong)
        if rec is None:
            rec = RecoveryState()
            self.write("/guard/recovery", rec)
        used = rec.count if rec.candidate == active else 0
        response = stall_response(state, d_now, self.p.close_radius, strong,
                                  used < self.p.max_recoveries)
        tracker.restart()
        tracker.triggers += 1
        log_event(_events(self), step, "StallDetector", "stall", response=response,
                  no_move=no_move, no_improve=no_improve, candidate=int(active))
        self.feedback_message = f"stall -> {response}"
        if response == "verify":
            if mem is not None:
                mem.reset_window(active)
            self.transition(states.VERIFY, "stall_close")
        elif response == "recovery":
            rec.requested = "stall"
        else:
            if mem is not None:
                region = mem.mark_failed(active, step)
                failed = self.read("/exec/failed_regions")
                failed.append((float(region[0]), float(region[1])))
                self.write("/exec/failed_regions", failed)
            self.transition(states.FAILOVER, "stall")
        return OK


class BoundedRecovery(Leaf):
    """Bounded recovery: a finite escape that updates memory (Sec. 3.5).

    When a guard has requested a recovery (``/guard/recovery.requested``) in a committed
    state, the escape starts: the active candidate takes a partial failure (``n += beta
    z_partial``, c_hat decays), the stuck position joins the failed regions F_t, and an escape
    subgoal ``escape_radius`` away (away from the stuck heading and from F_t) replaces the
    planner's subgoal; the action is replanned to it. The escape ends:

    * with progress (d_best improves by ``eps_d``) or on reaching the escape subgoal: the
      docking point is refreshed (the executive's subgoal takes over next step);
    * after ``b_r`` steps (B_r) without progress: the candidate is marked failed -> FAILOVER.

    Usage in YAML::

        - BoundedRecovery: {b_r: 12, escape_radius: 1.0}
    """

    PARAMS = {
        "b_r": Param(int, 12, "B_r: the escape budget in steps", range=(1, 10000)),
        "escape_radius": Param(float, 1.0, "distance of the escape subgoal from the agent (m)", range=(0.25, 10.0)),
        "eps_d": Param(float, 0.1, "eps_d: d_best improving by this counts as progress (m)", range=(0.0, 5.0)),
        "z_partial": Param(float, 0.5, "z of the partial failure a recovery start records (0..1)", range=(0.0, 1.0)),
        "region_radius": Param(float, 0.4, "radius of a failed region (m)", range=(0.0, 5.0)),
        "reach": Param(float, 0.3, "the escape subgoal counts as reached within this (m)", range=(0.05, 5.0)),
    }
    READS = ("/obs/pose", "/obs/step", "/exec/state", "/exec/active", "/exec/pursuit",
             "/memory/pcm", "/guard/recovery", "/map/nav", "/episode/stack",
             "/exec/failed_regions", "/exec/visited", "/guard/events") + TRANSITION_KEYS_READ
    WRITES = ("/guard/recovery", "/plan/proposed_action", "/plan/subgoal", "/plan/subgoal_kind",
              "/exec/failed_regions", "/exec/visited", "/guard/events") + TRANSITION_KEYS_WRITE
    FORCES = (("Q_commit", states.FAILOVER),)

    def update(self) -> Status:
        rec = self.read_or("/guard/recovery", None)
        if rec is None:
            rec = RecoveryState()
            self.write("/guard/recovery", rec)
        state, active = self.read("/exec/state"), self.read("/exec/active")
        step = self.read("/obs/step")
        if rec.active and (state not in states.Q_COMMIT or active != rec.candidate):
            rec.finish("cancelled", step)
        if not rec.active and not rec.requested:
            return OK
        mem = self.read_or("/memory/pcm", None)
        pursuit = self.read_or("/exec/pursuit", None) or Pursuit()
        pose = self.read("/obs/pose")
        if rec.requested:
            rec.requested = ""
            if rec.active or state not in states.Q_COMMIT or active < 0 or mem is None:
                return OK
            failed = self.read("/exec/failed_regions")
            failed.append((float(pose[0]), float(pose[1])))
            self.write("/exec/failed_regions", failed)
            mem.penalize(active, self.p.z_partial, step)
            goal = escape_subgoal(pose, self.nav_query(), failed, self.p.escape_radius,
                                  self.p.region_radius)
            rec.start(step, goal, active, pursuit.d_best)
            log_event(_events(self), step, "BoundedRecovery", "start", candidate=int(active),
                      count=rec.count)
            if goal is None:
                return self._exhausted(rec, mem, active, step)
        if pursuit.d_best < rec.start_best - self.p.eps_d:
            return self._end(rec, mem, active, step, "progress")
        goal = rec.subgoal
        if float(np.hypot(pose[0] - goal[0], pose[1] - goal[1])) <= self.p.reach:
            return self._end(rec, mem, active, step, "escaped")
        if rec.used >= self.p.b_r:
            return self._exhausted(rec, mem, active, step)
        rec.used += 1
        action, _ = self.read("/episode/stack").plan_action(goal)
        self.write("/plan/proposed_action", action)
        self.write("/plan/subgoal", goal)
        self.write("/plan/subgoal_kind", "recovery")
        self.feedback_message = f"escape {rec.used}/{self.p.b_r}"
        return OK

    def _end(self, rec: RecoveryState, mem, active: int, step: int, outcome: str) -> Status:
        if mem is not None and 0 <= active < len(mem):
            dock = mem.dock_of(active)
            if dock is not None:
                visited = self.read("/exec/visited")
                visited.append((float(dock[0]), float(dock[1])))
                self.write("/exec/visited", visited)
            mem.set_dock(active, None)
        rec.finish(outcome, step)
        log_event(_events(self), step, "BoundedRecovery", outcome, candidate=int(active))
        return OK

    def _exhausted(self, rec: RecoveryState, mem, active: int, step: int) -> Status:
        rec.finish("exhausted", step)
        if mem is not None and 0 <= active < len(mem):
            region = mem.mark_failed(active, step)
            failed = self.read("/exec/failed_regions")
            failed.append((float(region[0]), float(region[1])))
            self.write("/exec/failed_regions", failed)
        log_event(_events(self), step, "BoundedRecovery", "exhausted", candidate=int(active))
        self.transition(states.FAILOVER, "recovery_exhausted")
        return OK


class VerifiedStop(Leaf):
    """Verified stop check: STOP only in SUCCESS (Sec. 3.5).

    SUCCESS is entered only through eq. (verified_gate) and the docking check, so a STOP in
    SUCCESS is authorised. A STOP proposed in any other state is intercepted:

    * **heading reset** when there is an active candidate the agent does not face (more than
      ``heading_tolerance`` degrees off): turn towards its centre, to look again;
    * **recovery** otherwise: the action is replanned towards ``/plan/subgoal``; if the
      planner has nothing better than STOP either, a LEFT turn (a heading reset in place).

    Usage in YAML::

        - VerifiedStop: {heading_tolerance: 15.0}
    """

    PARAMS = {"heading_tolerance": Param(float, 15.0, "degrees off the candidate that call for a heading reset", range=(0.0, 180.0))}
    READS = ("/plan/proposed_action", "/plan/subgoal", "/exec/state", "/exec/active",
             "/memory/pcm", "/obs/pose", "/obs/step", "/episode/stack", "/guard/events")
    WRITES = ("/plan/proposed_action", "/guard/events")

    def update(self) -> Status:
        action = self.read("/plan/proposed_action")
        state = self.read("/exec/state")
        if not stop_outside_success(action, state):
            return OK
        pose = self.read("/obs/pose")
        active = self.read("/exec/active")
        mem = self.read_or("/memory/pcm", None)
        new, how = None, "recovery"
        if mem is not None and 0 <= active < len(mem):
            mu = mem.mu[active]
            if abs(math.degrees(heading_error(pose, mu))) > self.p.heading_tolerance:
                new, how = turn_toward(pose, mu), "heading_reset"
        if new is None:
            subgoal = self.read_or("/plan/subgoal", None)
            if subgoal is not None:
                new = self.read("/episode/stack").plan_action(np.asarray(subgoal))[0]
            if new not in ACTIONS or new == STOP:
                new, how = LEFT, "heading_reset"
        self.write("/plan/proposed_action", new)
        log_event(_events(self), self.read("/obs/step"), "VerifiedStop", "intercepted",
                  state=state, replaced_by=new, how=how)
        self.feedback_message = f"STOP in {state} -> {new} ({how})"
        return OK
