"""The Finite-State Executive Controller's actions (paper Sec. 3.4): what an edge does to the executive's state.

Choose, verify, fail, switch and release the active candidate i*, refresh its docking
point and count failovers; each writes only the keys it declares and always SUCCESS
unless it says otherwise.

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import executive as fsec
from consistnav_bt.algo.stability import docking_point, view_point
from consistnav_bt.leaves import ExecutiveLeaf, Leaf, Param

OK, NO = Status.SUCCESS, Status.FAILURE


class SelectTopCandidate(ExecutiveLeaf):
    """Make the top viable candidate (highest pi) the active one, i*; FAILURE if none.

    With ``tau_itm`` above 0, the top among those whose ITM history is at least ``tau_itm``
    (as ``TopCandidateStrongOrPersistent`` with the same value ranks them); ``dominance``
    as there.

    Usage in YAML::

        - sequence: [TopCandidateStrongOrPersistent, SelectTopCandidate, transition: SUSPECT]
    """

    PARAMS = {"tau_itm": Param(float, 0.0, "only candidates whose ITM history is at least this (0: all)", range=(0.0, 1.0)),
              "dominance": Param(bool, True, "only candidates with m+ > m- (eq. viable_candidates); false: drop that one term")}
    READS = ("/memory/pcm", "/obs/step")
    WRITES = ("/exec/active",)

    def update(self) -> Status:
        mem = self.memory()
        i = -1 if mem is None else mem.top_viable(self.read("/obs/step"), min_itm=self.p.tau_itm,
                                                  dominance=self.p.dominance)
        self.write("/exec/active", int(i))
        return OK if i >= 0 else NO


class BeginVerification(ExecutiveLeaf):
    """Open a verification window on i*: h_t, kappa_t and eta_bar_t count from now.

    Usage in YAML::

        - sequence: [ApproachToVerify, BeginVerification, transition: VERIFY]
    """

    READS = ("/memory/pcm", "/exec/active")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        mem.reset_window(i)
        return OK


class NextVerifyView(ExecutiveLeaf):
    """VERIFY from several sides: move on to another viewpoint around i*.

    When the current view is over without the gate passing (``VerifyViewDone``), a view is
    left (fewer than ``views`` used), the docking point has been reached (``d_best <=
    r_stop``, the gate's distance term) and the candidate's ITM history ``iota_bar`` is at
    least ``tau_itm`` (the gate's ITM threshold; see :func:`executive.another_view`), choose
    the next viewpoint with
    :func:`stability.view_point`: a free, reachable point ``view_r_min..view_r_max`` from the
    candidate's centre mu whose bearing from mu differs by at least ``view_change_deg`` from
    every view so far (the docking point is view 0) - the nearest such point to the agent,
    and no farther than ``max_path`` by the planner (farther, the point is across a wall).
    VERIFY's subgoal becomes that point; there the agent holds and faces mu again
    (``FaceCandidateAtDock``) while the verification window keeps filling. A candidate
    confirmed from the new side passes the gate, and FINAL_APPROACH drives back to its
    docking point to stop. FAILURE when no view is left or no side is free, so the next
    edge (the verify timeout) fails the candidate. Counts ``/exec/counters["views"]``.

    The ring is farther out than the docking ring (0.5-0.85 m) on purpose: right beside a
    chair the depth camera (0.5 m minimum) does not see it at all.

    Usage in YAML::

        - sequence: [VerifyViewDone: {looks: 8, budget: 30},
                     NextVerifyView: {views: 3, view_change_deg: 90}]
    """

    PARAMS = {
        "views": Param(int, 3, "viewpoints VERIFY uses per commitment, the docking point included", range=(1, 36)),
        "view_change_deg": Param(float, 90.0, "the next viewpoint's bearing from the candidate differs from every earlier one by at least this (deg)", range=(0.0, 180.0)),
        "view_r_min": Param(float, 0.9, "viewpoints lie at least this far from the candidate's centre (m)", range=(0.0, 5.0)),
        "view_r_max": Param(float, 1.3, "viewpoints lie at most this far from the centre (m), widened if no side is free", range=(0.05, 10.0)),
        "r_stop": Param(float, 0.28, "the docking point counts as reached when d_best is at most this (m); the tree passes r_stop", range=(0.0, 5.0)),
        "tau_itm": Param(float, 0.12, "another view only for a candidate whose ITM history iota_bar is at least this; the tree passes tau_itm", range=(0.0, 1.0)),
        "lambda_f": Param(float, 2.0, "cost of a viewpoint in a failed region F_t (m)", range=(0.0, 100.0)),
        "max_path": Param(float, 3.0, "a viewpoint farther than this by the planner is behind a wall, not "
                          "another side (m); 3 m: the verify budget's steps less the looks, half of them "
                          "FORWARD at 0.25 m", range=(0.0, 100.0)),
        "fresh_window": Param(bool, False, "restart the verification window at each new viewpoint, so "
                              "the gate judges what this side shows (VerifiedGate dominance: view)"),
        "region_radius": Param(float, 0.4, "a point within this of a failed region's centre is in it (m)", range=(0.0, 5.0)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit", "/obs/step", "/map/nav",
             "/episode/stack", "/exec/failed_regions", "/exec/counters")
    WRITES = ("/exec/counters",)

    def update(self) -> Status:
        mem, i, pursuit = self.memory(), self.read("/exec/active"), self.pursuit()
        if mem is None or not 0 <= i < len(mem) or pursuit.candidate != i:
            return NO
        iota = float(mem.iota_bar[i])
        if not fsec.another_view(pursuit.view, self.p.views, pursuit.d_best, self.p.r_stop, iota,
                                 self.p.tau_itm):
            self.feedback_message = (f"no view left ({pursuit.view + 1} of {self.p.views} used, "
                                     f"d_best {pursuit.d_best:.2f} m, iota_bar {iota:.2f})")
            return NO
        found = view_point(self.nav_query(), mem.mu[i], self.p.view_r_min, self.p.view_r_max,
                           pursuit.bearings, math.radians(self.p.view_change_deg),
                           self.read("/exec/failed_regions"), self.p.lambda_f, self.p.region_radius,
                           max_path=self.p.max_path)
        if found is None:
            self.feedback_message = "no free side left"
            return NO
        xy, bearing = found
        pursuit.next_view(self.read("/obs/step"), xy, bearing)
        if self.p.fresh_window:
            mem.reset_window(i)
        counters = self.read("/exec/counters")
        counters["views"] = counters.get("views", 0) + 1
        self.write("/exec/counters", counters)
        self.feedback_message = f"view {pursuit.view}: ({xy[0]:.2f}, {xy[1]:.2f}), {math.degrees(bearing):.0f} deg from mu"
        return OK


class RecordVerified(ExecutiveLeaf):
    """Record in the memory that i* passed the verified gate now (failover route 1 reads it).

    Usage in YAML::

        - sequence: [VerifiedGate, RecordVerified, transition: FINAL_APPROACH]
    """

    READS = ("/memory/pcm", "/exec/active", "/obs/step")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        mem.mark_verified(i, self.read("/obs/step"))
        return OK


class DockWhereVerified(ExecutiveLeaf):
    """After the verified gate passed at a viewpoint other than the docking point, dock on
    the side the candidate was confirmed from.

    VERIFY's later viewpoints exist because the docking point did not confirm the candidate
    (:class:`NextVerifyView`): from there the detector saw it as a look-alike, or not at
    all. Driving back there to stop costs path and, for a TV against a wall, ends beside it
    where it is not in view (val's ``apartment-0106-e01`` and ``-0110-e01``: verified from
    the second or third view, STOP 0.4 m from the TV after a 15-19 step drive back, 0.5-0.6 m
    from its nearest view point). So the docking point becomes the point of the docking
    ring nearest the agent (eq. (subgoal) with ``w_agent`` weighting the agent's planner
    distance, and the side penalty for points on the far side of mu from the agent).
    Nothing changes when the gate passed at the docking point (view 0). Always SUCCESS.

    Usage in YAML::

        - sequence: [VerifiedGate, RecordVerified, DockWhereVerified, transition: FINAL_APPROACH]
    """

    PARAMS = {
        "dock_r_min": Param(float, 0.5, "docking points lie at least this far from the centre mu (m)", range=(0.0, 5.0)),
        "dock_r_max": Param(float, 0.85, "docking points lie at most this far from mu (m), widened if none is free", range=(0.05, 5.0)),
        "w_agent": Param(float, 1.0, "weight of the agent's planner distance to the docking point", range=(0.0, 100.0)),
        "lambda_side": Param(float, 2.0, "penalty of a point on the far side of mu from the agent (m)", range=(0.0, 100.0)),
        "lambda_v": Param(float, 1.0, "lambda_v of eq. (subgoal) (m)", range=(0.0, 100.0)),
        "lambda_f": Param(float, 2.0, "lambda_f of eq. (subgoal) (m)", range=(0.0, 100.0)),
        "region_radius": Param(float, 0.4, "a point within this of a region's centre is in it (m)", range=(0.0, 5.0)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit", "/obs/pose", "/map/nav", "/episode/stack",
             "/exec/visited", "/exec/failed_regions")

    def update(self) -> Status:
        mem, i, pursuit = self.memory(), self.read("/exec/active"), self.pursuit()
        if mem is None or not 0 <= i < len(mem) or pursuit.candidate != i or pursuit.view == 0:
            return OK
        mu = np.asarray(mem.mu[i], dtype=float)[:2]
        rel = np.asarray(self.read("/obs/pose"), dtype=float)[:2] - mu
        norm = float(np.hypot(*rel))
        dock = docking_point(self.nav_query(), mu, self.p.dock_r_min, self.p.dock_r_max,
                             self.read("/exec/visited"), self.read("/exec/failed_regions"),
                             self.p.lambda_v, self.p.lambda_f, self.p.region_radius, self.p.w_agent,
                             seen_dir=rel / norm if norm > 1e-6 else None, lambda_side=self.p.lambda_side)
        if dock is None:
            return OK
        mem.set_dock(i, dock)
        pursuit.d_best = pursuit.ref = math.inf
        pursuit.since_improve = 0
        self.feedback_message = f"docking point moved to ({dock[0]:.2f}, {dock[1]:.2f}), the side of view {pursuit.view}"
        return OK


class MarkActiveFailed(ExecutiveLeaf):
    """Verify-stage failure of i* (z_t = 1): raise n, the failure count and flag f, start the
    cooldown u, decay c_hat (and so s), and record its centre in the failed regions F_t.
    Always SUCCESS (a no-op without an active candidate).

    Usage in YAML::

        - sequence: [StateTimeout: {steps: 40}, MarkActiveFailed,
                     transition: {to: FAILOVER, reason: verify_timeout}]
    """

    READS = ("/memory/pcm", "/exec/active", "/obs/step", "/exec/failed_regions")
    WRITES = ("/exec/failed_regions",)

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is not None and 0 <= i < len(mem):
            region = mem.mark_failed(i, self.read("/obs/step"))
            failed = self.read("/exec/failed_regions")
            failed.append((float(region[0]), float(region[1])))
            self.write("/exec/failed_regions", failed)
        return OK


class SwitchToBestUnfrozen(ExecutiveLeaf):
    """Failover route 2: make the best viable (unfrozen) candidate other than i* active.

    FAILURE if there is none. Counts the switch in ``/exec/counters["switches"]`` and adds
    the abandoned docking point to the visited regions R_t.

    With ``tau_itm`` above 0, only candidates whose ITM history is at least ``tau_itm``: the
    switch goes straight to APPROACH, so it is held to SEARCH's entry rule.

    Usage in YAML::

        - sequence: [FailoverBudgetLeft: {budget: 3}, SwitchToBestUnfrozen: {tau_itm: 0.12},
                     transition: {to: APPROACH, reason: switch_candidate}]
    """

    PARAMS = {"tau_itm": Param(float, 0.0, "only candidates whose ITM history is at least this (0: all)", range=(0.0, 1.0))}
    READS = ("/memory/pcm", "/exec/active", "/obs/step", "/exec/counters", "/exec/visited")
    WRITES = ("/exec/active", "/exec/counters", "/exec/visited")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None:
            return NO
        j = mem.top_viable(self.read("/obs/step"), exclude=i, min_itm=self.p.tau_itm)
        if j < 0:
            return NO
        if 0 <= i < len(mem):
            dock = mem.dock_of(i)
            if dock is not None:
                visited = self.read("/exec/visited")
                visited.append((float(dock[0]), float(dock[1])))
                self.write("/exec/visited", visited)
        counters = self.read("/exec/counters")
        counters["switches"] = counters.get("switches", 0) + 1
        self.write("/exec/counters", counters)
        self.write("/exec/active", int(j))
        self.feedback_message = f"candidate {i} -> {j}"
        return OK


class RefreshDockingPoint(ExecutiveLeaf):
    """Failover route 1: give i* a new docking point (the old one joins the visited regions
    R_t, so eq. (subgoal) prefers another); counts ``/exec/counters["dock_refreshes"]``.

    Usage in YAML::

        - sequence: [RecentlyVerifiedClose, RefreshDockingPoint, BeginVerification,
                     transition: {to: VERIFY, reason: finish_docking}]
    """

    READS = ("/memory/pcm", "/exec/active", "/exec/counters", "/exec/visited")
    WRITES = ("/exec/counters", "/exec/visited")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        dock = mem.dock_of(i)
        if dock is not None:
            visited = self.read("/exec/visited")
            visited.append((float(dock[0]), float(dock[1])))
            self.write("/exec/visited", visited)
        mem.set_dock(i, None)          # TrackActiveCandidate chooses a new one next tick
        counters = self.read("/exec/counters")
        counters["dock_refreshes"] = counters.get("dock_refreshes", 0) + 1
        self.write("/exec/counters", counters)
        return OK


class ReleaseCandidate(ExecutiveLeaf):
    """Failover route 3 (return to frontier search): drop the commitment, ``/exec/active = -1``.

    Usage in YAML::

        - sequence: [ReleaseCandidate, transition: {to: SEARCH, reason: return_to_search}]
    """

    READS = ("/memory/pcm", "/exec/active", "/exec/visited")
    WRITES = ("/exec/active", "/exec/visited")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is not None and 0 <= i < len(mem):
            dock = mem.dock_of(i)
            if dock is not None:
                visited = self.read("/exec/visited")
                visited.append((float(dock[0]), float(dock[1])))
                self.write("/exec/visited", visited)
        self.write("/exec/active", -1)
        return OK


class SelectLastResort(ExecutiveLeaf):
    """Make the last resort's candidate (``LastResortDue``) active and remember it in
    ``/exec/last_resort``, so FINAL_APPROACH takes it to its docking point and SUCCESS
    stops there; FAILURE if none qualifies. Give it ``LastResortDue``'s ``m_obs`` and
    ``tau_itm``.

    Usage in YAML::

        - sequence: [LastResortDue, SelectLastResort: {m_obs: 3, tau_itm: 0.12},
                     transition: {to: FINAL_APPROACH, reason: last_resort}]
    """

    PARAMS = {
        "m_obs": Param(int, 3, "target frames a candidate needs to be returned to", range=(1, 1000)),
        "tau_itm": Param(float, 0.12, "ITM history a candidate needs to be returned to", range=(0.0, 1.0)),
    }
    READS = ("/memory/pcm", "/exec/active")
    WRITES = ("/exec/active", "/exec/last_resort")

    def update(self) -> Status:
        mem = self.memory()
        i = -1 if mem is None else fsec.last_resort_choice(mem, self.p.m_obs, self.p.tau_itm)
        if i < 0:
            return NO
        self.write("/exec/active", int(i))
        self.write("/exec/last_resort", int(i))
        self.feedback_message = f"back to candidate {i} (iota_bar {float(mem.iota_bar[i]):.2f})"
        return OK


class CountFailover(Leaf):
    """Count one entry into FAILOVER in ``/exec/counters["failovers"]``; always SUCCESS.

    Usage in YAML::

        - state: {is: FAILOVER, children: [CountFailover, subtree: failover]}
    """

    READS = ("/exec/counters",)
    WRITES = ("/exec/counters",)

    def update(self) -> Status:
        counters = self.read("/exec/counters")
        counters["failovers"] = counters.get("failovers", 0) + 1
        self.write("/exec/counters", counters)
        return OK
