"""The Finite-State Executive Controller's guards (paper Sec. 3.4): conditions on the memory.

Each returns SUCCESS when its predicate of :mod:`consistnav_bt.algo.executive` holds and
FAILURE otherwise, so a guarded edge of the state machine is a sequence
``[Condition, (action,) transition: TO]`` under a selector of a ``state:`` branch::

    - state:
        is: APPROACH
        children:
          - selector:
              name: approach_edges
              children:
                - sequence: [ApproachToVerify, BeginVerification,
                             transition: {to: VERIFY, reason: verify_radius}]
                - Success
          - CandidateSubgoal: {kind: approach}

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

from py_trees.common import Status

from consistnav_bt.algo import executive as fsec
from consistnav_bt.leaves import ExecutiveLeaf, Leaf, Param, reachable_frontiers
from consistnav_bt.task import FORWARD_STEP_M

OK, NO = Status.SUCCESS, Status.FAILURE


class TopCandidateStrongOrPersistent(ExecutiveLeaf):
    """SEARCH -> SUSPECT guard: the top viable candidate is strong or persistent.

    SUCCESS if the viable candidate of highest pi (eq. viable_candidates) has
    ``c_hat >= tau_strong`` or ``m+ >= m_persist``. With ``tau_itm`` above 0 only
    candidates whose ITM history ``iota_bar`` is at least ``tau_itm`` (the verified gate's
    own ITM term) are ranked: the executive does not commit to a hypothesis whose
    image-text evidence already rules out the gate. Give ``SelectTopCandidate`` the same
    ``tau_itm`` so that it picks the candidate this guard judged.

    With ``dominance: false`` the ranking leaves out eq. (viable_candidates)' ``m+ > m-``
    term (:meth:`CandidateMemory.top_viable`): used by SEARCH once nothing is left to
    explore (``FrontiersExhausted``), for a target the detector mislabels from most of the
    sides it was seen from; the verified gate then judges it from where the agent looks.

    Usage in YAML::

        - sequence: [TopCandidateStrongOrPersistent: {tau_strong: 0.5, m_persist: 2, tau_itm: 0.12},
                     SelectTopCandidate: {tau_itm: 0.12}, transition: {to: SUSPECT, reason: strong_top}]
    """

    PARAMS = {
        "tau_strong": Param(float, 0.5, "a candidate with c_hat at least this is strong", range=(0.0, 1.0)),
        "m_persist": Param(int, 2, "a candidate seen in at least this many frames is persistent", range=(1, 1000)),
        "tau_itm": Param(float, 0.0, "rank only candidates whose ITM history is at least this (0: all)", range=(0.0, 1.0)),
        "dominance": Param(bool, True, "rank only candidates with m+ > m- (eq. viable_candidates); false: drop that one term"),
    }
    READS = ("/memory/pcm", "/obs/step")

    def update(self) -> Status:
        mem = self.memory()
        if mem is None:
            return NO
        i = mem.top_viable(self.read("/obs/step"), min_itm=self.p.tau_itm, dominance=self.p.dominance)
        if i < 0:
            return NO
        return OK if fsec.strong_or_persistent(mem.c_hat[i], mem.m_plus[i], self.p.tau_strong,
                                               self.p.m_persist) else NO


class FrontiersExhausted(ExecutiveLeaf):
    """SEARCH guard: nothing is left to explore - no frontier the planner can reach.

    Not in the paper. With no reachable frontier, SEARCH revisits where the target was seen
    (``RevisitSubgoal``) or wanders (``RecoverySubgoal``); a candidate the detector
    mislabels from most sides (its look-alike frames outnumber its target frames, so it is
    not viable) is never committed to, however high its ITM history, and the episode runs
    out its budget beside it (val's ``apartment-0121-e02``: a sofa with 12 target frames,
    14 look-alike frames and ITM history 0.33, the agent wandering within a metre of it for
    its last 150 steps). This guard opens SEARCH's exhausted-search edge, which commits to
    the best such hypothesis and lets VERIFY judge it.

    Usage in YAML::

        - sequence: [FrontiersExhausted,
                     TopCandidateStrongOrPersistent: {m_persist: 3, tau_itm: 0.12, dominance: false},
                     SelectTopCandidate: {tau_itm: 0.12, dominance: false},
                     transition: {to: SUSPECT, reason: search_exhausted}]
    """

    READS = ("/map/frontiers",)

    def update(self) -> Status:
        reachable = len(reachable_frontiers(self.read_or("/map/frontiers", [])))
        self.feedback_message = f"{reachable} reachable frontiers"
        return NO if reachable else OK


class ActiveReconfirmed(ExecutiveLeaf):
    """SUSPECT -> APPROACH guard (re-confirmation): a new target observation of i* since the
    current state was entered.

    Usage in YAML::

        - sequence: [ActiveReconfirmed, transition: {to: APPROACH, reason: reconfirmed}]
    """

    READS = ("/memory/pcm", "/exec/active", "/exec/entered_step")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        return OK if fsec.reconfirmed(int(mem.last_update[i]), self.read("/exec/entered_step")) else NO


class ActiveStableRank(ExecutiveLeaf):
    """SUSPECT -> APPROACH guard (stable rank): i* has been the top viable candidate for
    ``k_rank`` consecutive steps.

    Usage in YAML::

        - sequence: [ActiveStableRank: {k_rank: 4}, transition: {to: APPROACH, reason: stable_rank}]
    """

    PARAMS = {"k_rank": Param(int, 4, "consecutive steps at the top of the ranking", range=(1, 1000))}
    READS = ("/exec/pursuit",)

    def update(self) -> Status:
        return OK if fsec.stable_rank(self.pursuit().rank_hold, self.p.k_rank) else NO


class CandidateInvalidated(ExecutiveLeaf):
    """Q_commit -> FAILOVER guard: there is no active candidate, or it left the viable set
    (eq. viable_candidates) - its evidence no longer supports the commitment.

    Usage in YAML::

        - sequence: [CandidateInvalidated, transition: {to: FAILOVER, reason: invalidated}]
    """

    READS = ("/memory/pcm", "/exec/active", "/obs/step")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or i < 0:
            return OK
        return NO if mem.is_viable(i, self.read("/obs/step")) else OK


class ItmHistoryBelow(ExecutiveLeaf):
    """SUCCESS when there is no active candidate or its ITM history ``iota_bar`` is below
    ``tau_itm``: the image-text evidence is against it.

    A committed state gives a candidate up on invalidation only when this holds too
    (``[CandidateInvalidated, ItmHistoryBelow, ...]``): under a detector whose label errors
    persist per view, counts turn against a true target as soon as it is looked at from a
    side it is mislabelled from (on val, a bed called "armchair" from its docking point
    three frames running), while its ITM history still says it is the target; VERIFY then
    goes on to look from other sides, and the verify timeout fails it if none confirms it.

    Usage in YAML::

        - sequence: [CandidateInvalidated, ItmHistoryBelow: {tau_itm: 0.12},
                     MarkActiveFailed, transition: {to: FAILOVER, reason: refuted}]
    """

    PARAMS = {"tau_itm": Param(float, 0.12, "the ITM history below which the candidate is given up", range=(0.0, 1.0))}
    READS = ("/memory/pcm", "/exec/active")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return OK
        iota = float(mem.iota_bar[i])
        self.feedback_message = f"iota_bar {iota:.2f} vs tau_itm {self.p.tau_itm:.2f}"
        return OK if iota < self.p.tau_itm else NO


class StateTimeout(Leaf):
    """SUCCESS once the current state has been held for ``steps`` steps.

    Usage in YAML::

        - sequence: [StateTimeout: {steps: 40}, MarkActiveFailed,
                     transition: {to: FAILOVER, reason: verify_timeout}]
    """

    PARAMS = {"steps": Param(int, 40, "steps in the current state before the timeout fires", range=(1, 100000))}
    READS = ("/obs/step", "/exec/entered_step")

    def update(self) -> Status:
        return OK if fsec.timed_out(self.read("/obs/step"), self.read("/exec/entered_step"),
                                    self.p.steps) else NO


class ApproachToVerify(Leaf):
    """APPROACH -> VERIFY guard, eq. (approach_to_verify)::

        d(p_t, i*) <= r_v + I[k_app >= N_verify] r_extra

    ``d`` is the planner distance to i*'s docking point; ``k_app`` the steps since APPROACH
    was entered.

    Usage in YAML::

        - sequence: [ApproachToVerify: {r_v: 0.8, r_extra: 0.4, n_verify: 40},
                     BeginVerification, transition: {to: VERIFY, reason: verify_radius}]
    """

    PARAMS = {
        "r_v": Param(float, 0.8, "r_v: verification radius (m, planner distance to the docking point)", range=(0.0, 10.0)),
        "r_extra": Param(float, 0.4, "r_extra: radius added after n_verify steps of approach (m)", range=(0.0, 10.0)),
        "n_verify": Param(int, 40, "N_verify: steps of approach after which the radius widens", range=(0, 10000)),
    }
    READS = ("/exec/pursuit", "/obs/step", "/exec/entered_step")

    def update(self) -> Status:
        pursuit = self.read_or("/exec/pursuit", None)
        if pursuit is None:
            return NO
        k_app = self.read("/obs/step") - self.read("/exec/entered_step")
        return OK if fsec.approach_to_verify(pursuit.d_now, k_app, self.p.r_v, self.p.r_extra,
                                             self.p.n_verify) else NO


class ApproachProgressSaturated(ExecutiveLeaf):
    """APPROACH -> VERIFY guard: approach progress saturated (d_best has not improved by
    eps_d for ``patience`` steps).

    Usage in YAML::

        - sequence: [ApproachProgressSaturated: {patience: 20}, BeginVerification,
                     transition: {to: VERIFY, reason: progress_saturated}]
    """

    PARAMS = {"patience": Param(int, 20, "steps without d_best improving by eps_d", range=(1, 10000))}
    READS = ("/exec/pursuit",)

    def update(self) -> Status:
        return OK if fsec.progress_saturated(self.pursuit().since_improve, self.p.patience) else NO


class VerifiedGate(ExecutiveLeaf):
    """VERIFY -> FINAL_APPROACH guard, eq. (verified_gate)::

        h_t >= min_hits, d_best <= r_stop, kappa_t >= tau_conf, m+ >= M_obs, m+ > m-,
        eta_bar_t >= tau_itm

    over the verification window of i* (hits, max score, mean ITM since BeginVerification)
    and d_best, the best planner distance to its docking point. The failing terms of the
    last evaluation are kept in ``self.failing`` (shown by snapshots as feedback).

    Usage in YAML::

        - sequence: [VerifiedGate: {r_stop: 0.28, tau_conf: 0.3, m_obs: 3, tau_itm: 0.12},
                     RecordVerified, transition: {to: FINAL_APPROACH, reason: verified}]
    """

    PARAMS = {
        "r_stop": Param(float, 0.28, "r_stop: d_best must be at most this (m, planner distance to the docking point)", range=(0.0, 5.0)),
        "tau_conf": Param(float, 0.30, "tau_conf: minimum of the window's maximum detector score kappa", range=(0.0, 1.0)),
        "m_obs": Param(int, 3, "M_obs: minimum target frames m+ of the candidate", range=(1, 1000)),
        "tau_itm": Param(float, 0.12, "tau_itm: minimum mean ITM score of the window", range=(0.0, 1.0)),
        "min_hits": Param(int, 2, "h_t: minimum target hits in the verification window", range=(1, 1000)),
        "dominance": Param(str, "episode", "m+ > m- over the episode (the paper's), or over the "
                           "verification window of the current view (view: h > the window's look-alike frames)",
                           choices=("episode", "view")),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit")

    def __init__(self, name: str | None = None, **params):
        super().__init__(name=name, **params)
        self.failing: tuple[str, ...] = ()

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        h, kappa, eta = mem.window(i)
        gate = fsec.verified_gate(h, self.pursuit().d_best, kappa, mem.m_plus[i], mem.m_minus[i],
                                  eta, self.p.r_stop, self.p.tau_conf, self.p.m_obs,
                                  self.p.tau_itm, self.p.min_hits,
                                  mem.window_negatives(i) if self.p.dominance == "view" else None)
        self.failing = gate.failing
        self.feedback_message = "passed" if gate.passed else "failing: " + ", ".join(gate.failing)
        return OK if gate.passed else NO


class VerifyViewDone(ExecutiveLeaf):
    """VERIFY guard: the current verification view is over (:func:`executive.view_done`):
    the agent has held at the viewpoint facing i* for ``looks`` steps, or ``budget`` steps
    have passed since the view started.

    Tried after the gate and before the timeout: with a view left, ``NextVerifyView`` moves
    to another side of the candidate; without one, the candidate is failed.

    Usage in YAML::

        - sequence: [VerifyViewDone: {looks: 8, budget: 30}, NextVerifyView: {views: 3}]
        - sequence: [VerifyViewDone: {looks: 8, budget: 30}, MarkActiveFailed,
                     transition: {to: FAILOVER, reason: verify_timeout}]
    """

    PARAMS = {
        "looks": Param(int, 8, "steps held at a viewpoint, facing the candidate, before the view is over", range=(1, 10000)),
        "budget": Param(int, 30, "steps a view may take in all (reaching the viewpoint and looking)", range=(1, 100000)),
    }
    READS = ("/exec/pursuit", "/obs/step", "/exec/entered_step")

    def update(self) -> Status:
        pursuit, step = self.pursuit(), self.read("/obs/step")
        entered = self.read("/exec/entered_step")
        if pursuit.verify_entered != entered:          # the views of this VERIFY not begun yet
            looked, started = 0, entered
        else:
            looked, started = pursuit.looked, pursuit.view_started
        done = fsec.view_done(looked, self.p.looks, step - started, self.p.budget)
        self.feedback_message = f"view {pursuit.view}: {looked}/{self.p.looks} looks, {step - started}/{self.p.budget} steps"
        return OK if done else NO


class ViewBlocked(ExecutiveLeaf):
    """VERIFY guard: the current verification view is blocked (:func:`executive.view_blocked`):
    its last ``blank_looks`` looks in a row, facing i*, showed (almost) no valid depth
    (``/exec/pursuit.blank``, counted by ``FaceCandidateAtDock``) - a wall between the
    viewpoint and the candidate. No detector can see the candidate from there, so the view
    ends now rather than after ``looks`` steps: beside ``VerifyViewDone`` in both the
    next-view and the verify-timeout edges. ``blank_looks: 0`` turns it off.

    Usage in YAML::

        - sequence:
            - selector: [VerifyViewDone: {looks: 8, budget: 30}, ViewBlocked: {blank_looks: 2}]
            - NextVerifyView: {views: 3}
    """

    PARAMS = {
        "blank_looks": Param(int, 2, "blank looks in a row that end the view (0: never)", range=(0, 10000)),
    }
    READS = ("/exec/pursuit", "/exec/entered_step")

    def update(self) -> Status:
        pursuit = self.pursuit()
        if pursuit.verify_entered != self.read("/exec/entered_step"):   # this VERIFY's views not begun
            return NO
        blocked = fsec.view_blocked(pursuit.blank, self.p.blank_looks)
        self.feedback_message = f"view {pursuit.view}: {pursuit.blank} blank looks in a row"
        return OK if blocked else NO


class Docked(ExecutiveLeaf):
    """FINAL_APPROACH -> SUCCESS guard: the agent is within ``r_dock`` (planner distance) of
    i*'s docking point now.

    Usage in YAML::

        - sequence: [Docked: {r_dock: 0.28}, transition: {to: SUCCESS, reason: docked}]
    """

    PARAMS = {"r_dock": Param(float, 0.28, "distance to the docking point that counts as docked (m)", range=(0.0, 5.0))}
    READS = ("/exec/pursuit",)

    def update(self) -> Status:
        return OK if fsec.docked(self.pursuit().d_now, self.p.r_dock) else NO


class RecentlyVerifiedClose(ExecutiveLeaf):
    """Failover route 1 guard: i* passed the verified gate within ``recent_steps`` steps, is
    not frozen, and its docking point is within ``r_close`` (planner distance).

    Usage in YAML::

        - sequence: [RecentlyVerifiedClose: {recent_steps: 40, r_close: 1.5},
                     RefreshDockingPoint, BeginVerification,
                     transition: {to: VERIFY, reason: finish_docking}]
    """

    PARAMS = {
        "recent_steps": Param(int, 40, "the gate must have passed within this many steps", range=(0, 10000)),
        "r_close": Param(float, 1.5, "the docking point must be within this (m, planner distance)", range=(0.0, 20.0)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit", "/obs/step")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem) or mem.f[i]:
            return NO
        ok = fsec.recently_verified_close(int(mem.verified[i]), self.read("/obs/step"),
                                          self.p.recent_steps, self.pursuit().d_now, self.p.r_close)
        return OK if ok else NO


class FailoverBudgetLeft(Leaf):
    """SUCCESS while ``/exec/counters[counter]`` is below ``budget`` (the failover budget).

    ``switches`` counts candidate switches (route 2), ``dock_refreshes`` docking retries
    (route 1), ``failovers`` entries into FAILOVER.

    Usage in YAML::

        - sequence: [FailoverBudgetLeft: {counter: switches, budget: 3},
                     SwitchToBestUnfrozen, transition: {to: APPROACH, reason: switch_candidate}]
    """

    PARAMS = {
        "counter": Param(str, "switches", "the counter the budget applies to",
                         choices=("switches", "dock_refreshes", "failovers")),
        "budget": Param(int, 3, "the most the counter may reach", range=(0, 1000)),
    }
    READS = ("/exec/counters",)

    def update(self) -> Status:
        used = self.read("/exec/counters").get(self.p.counter, 0)
        return OK if fsec.failover_budget_left(used, self.p.budget) else NO


class HasActiveCandidate(Leaf):
    """SUCCESS if there is an active candidate (``/exec/active >= 0``).

    Usage in YAML::

        - selector: [sequence: [HasActiveCandidate, CandidateSubgoal], FrontierSubgoal]
    """

    READS = ("/exec/active",)

    def update(self) -> Status:
        return OK if self.read("/exec/active") >= 0 else NO


class LastResortDue(ExecutiveLeaf):
    """SUCCESS when the action budget has just the steps left to go back to the best
    hypothesis and stop there (not in the paper: docs/executive.md, "A third round").

    The best hypothesis is the candidate of highest ITM history among those with a docking
    point that the agent has been beside (within the memory's visit radius of the centre),
    seen as the target in ``m_obs`` frames and with ``iota_bar >= tau_itm``, failed ones
    included (:func:`~consistnav_bt.algo.executive.last_resort_choice`). It is due when the steps left are at most ``margin + turn_factor * d /
    0.25`` for the planner distance d to its docking point
    (:func:`~consistnav_bt.algo.executive.last_resort_due`). FAILURE when nothing qualifies
    or it is not due yet. It can fire again: a way back cut short (a stall sends FINAL_APPROACH
    to FAILOVER and on to SEARCH) is taken up again at once.

    Usage in YAML (SEARCH's first edge; ``SelectLastResort`` makes it active)::

        - sequence: [LastResortDue: {m_obs: 3, tau_itm: 0.12, turn_factor: 1.5, margin: 20},
                     SelectLastResort: {m_obs: 3, tau_itm: 0.12},
                     transition: {to: FINAL_APPROACH, reason: last_resort}]
    """

    PARAMS = {
        "m_obs": Param(int, 3, "target frames a candidate needs to be returned to", range=(1, 1000)),
        "tau_itm": Param(float, 0.12, "ITM history a candidate needs to be returned to", range=(0.0, 1.0)),
        "turn_factor": Param(float, 1.5, "steps per forward step on the way back (turns included)", range=(1.0, 10.0)),
        "margin": Param(int, 20, "steps kept on top for turning and docking", range=(0, 10000)),
    }
    READS = ("/memory/pcm", "/obs/step", "/episode/max_steps", "/map/nav", "/episode/stack")

    def update(self) -> Status:
        mem = self.memory()
        if mem is None:
            return NO
        i = fsec.last_resort_choice(mem, self.p.m_obs, self.p.tau_itm)
        if i < 0:
            return NO
        d = float(self.nav_query().distance(mem.dock_of(i)))
        left = int(self.read("/episode/max_steps")) - int(self.read("/obs/step"))
        self.feedback_message = f"candidate {i}: {left} steps left, {d:.1f} m back"
        return OK if fsec.last_resort_due(left, d, FORWARD_STEP_M, self.p.turn_factor,
                                          self.p.margin) else NO


class LastResortActive(Leaf):
    """SUCCESS while the active candidate is the one the last resort returned to.

    In FINAL_APPROACH, an edge of its own before the dock timeout: the way back from the
    last resort is longer than a docking run, and a timeout there would end the episode
    without a STOP after all.

    Usage in YAML::

        - LastResortActive    # FINAL_APPROACH: no dock timeout on the way back
    """

    READS = ("/exec/last_resort", "/exec/active")

    def update(self) -> Status:
        lr = self.read("/exec/last_resort")
        return OK if lr >= 0 and lr == self.read("/exec/active") else NO

