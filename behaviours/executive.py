"""The ConsistNav executive's leaves: candidate memory, FSEC predicates, subgoals, failover.

Thin leaves over :mod:`consistnav_bt.algo.memory` (Sec. 3.3), :mod:`consistnav_bt.algo.executive`
(Sec. 3.4) and :mod:`consistnav_bt.algo.stability` (eq. subgoal). Conditions return SUCCESS when
their predicate holds and FAILURE otherwise, so a guarded edge of the state machine is a
sequence ``[Condition, (action,) transition: TO]`` under a selector of a ``state:`` branch::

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

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import executive as fsec
from consistnav_bt.algo import states
from consistnav_bt.engine.behaviour import Leaf, Param
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.memory import CandidateMemory, PCMConfig, observations
from consistnav_bt.task import STOP
from consistnav_bt.algo.stability import docking_point, escape_subgoal, turn_toward

OK, NO = Status.SUCCESS, Status.FAILURE


class _ExecutiveLeaf(Leaf):
    """Shared reads of the executive's leaves (not registered: ABSTRACT)."""

    ABSTRACT = True

    def memory(self) -> CandidateMemory | None:
        return self.read_or("/memory/pcm", None)

    def pursuit(self) -> Pursuit:
        p = self.read_or("/exec/pursuit", None)
        return p if p is not None else Pursuit()


# ======================================================================================
# Persistent Candidate Memory
# ======================================================================================

def _pcm_params() -> dict[str, Param]:
    d = PCMConfig()
    return {
        "merge_radius": Param(float, d.merge_radius, "r_m: an observation within this of a candidate (m) merges into it", range=(0.05, 5.0)),
        "smoothing": Param(float, d.smoothing, "lambda of eq. (position_update), EMA weight of a new observation", range=(0.0, 1.0)),
        "alpha": Param(float, d.alpha, "alpha of eq. (belief_update): confidence gain per target frame", range=(0.0, 1.0)),
        "beta": Param(float, d.beta, "beta of eq. (belief_update): negative evidence per verify failure", range=(0.0, 5.0)),
        "min_score": Param(float, d.min_score, "detections scored below this are ignored", range=(0.0, 1.0)),
        "w_c": Param(float, d.w_c, "w_c of eq. (consistency): weight of confidence c_hat", range=(0.0, 2.0)),
        "w_r": Param(float, d.w_r, "w_r of eq. (consistency): weight of the target ratio m+/(m+ + m-)", range=(0.0, 2.0)),
        "w_o": Param(float, d.w_o, "w_o of eq. (consistency): weight of repeated support min(1, m+/6)", range=(0.0, 2.0)),
        "w_iota": Param(float, d.w_iota, "w_iota of eq. (consistency): weight of the ITM history", range=(0.0, 2.0)),
        "w_f": Param(float, d.w_f, "w_f of eq. (consistency): weight of the failure penalty phi = min(1, n)", range=(0.0, 2.0)),
        "tau_c": Param(float, d.tau_c, "tau_c of eq. (viable_candidates): minimum confidence", range=(0.0, 1.0)),
        "tau_cons": Param(float, d.tau_cons, "tau_cons of eq. (viable_candidates): minimum consistency", range=(0.0, 1.0)),
        "p_conf": Param(float, d.p_conf, "priority pi: weight of confidence", range=(0.0, 2.0)),
        "p_cons": Param(float, d.p_cons, "priority pi: weight of consistency", range=(0.0, 2.0)),
        "p_support": Param(float, d.p_support, "priority pi: weight of repeated support min(1, m+/6)", range=(0.0, 2.0)),
        "p_itm": Param(float, d.p_itm, "priority pi: weight of the ITM history", range=(0.0, 2.0)),
        "p_neg": Param(float, d.p_neg, "priority pi: weight of negative evidence min(1, n)", range=(0.0, 2.0)),
        "lambda_stale": Param(float, d.lambda_stale, "priority pi: penalty of a candidate not updated for stale_steps", range=(0.0, 2.0)),
        "stale_steps": Param(int, d.stale_steps, "steps without a target observation after which a candidate is stale", range=(1, 10000)),
        "lambda_failed": Param(float, d.lambda_failed, "priority pi: penalty of a frozen (f = 1) candidate", range=(0.0, 2.0)),
        "lambda_visited": Param(float, d.lambda_visited, "priority pi: penalty of a visited candidate that gave no support since", range=(0.0, 2.0)),
        "visit_radius": Param(float, d.visit_radius, "the agent within this of a candidate's centre (m) visits it", range=(0.1, 5.0)),
        "visit_grace": Param(int, d.visit_grace, "steps a visit may precede the last target observation unpenalised", range=(0, 1000)),
        "cooldown": Param(int, d.cooldown, "u_i = t + cooldown when a candidate fails (steps)", range=(0, 10000)),
        "decay": Param(float, d.decay, "c_hat is multiplied by this when a candidate fails", range=(0.0, 1.0)),
        "max_failures": Param(int, d.max_failures, "after this many failures a candidate stays frozen", range=(1, 100)),
        "capacity": Param(int, 256, "initial capacity of the memory's arrays (they grow by doubling)", range=(1, 1_000_000)),
    }


class UpdateCandidateMemory(Leaf):
    """Fold this step's detections into the Persistent Candidate Memory (Sec. 3.3).

    Creates ``/memory/pcm`` on the first tick of an episode, then each tick associates every
    projected detection with the nearest candidate within ``merge_radius`` (else a new one),
    applies eqs. (position_update), (belief_update), (consistency), recomputes the priority
    pi and records the agent's visits. Always SUCCESS.

    Usage in YAML::

        - UpdateCandidateMemory: {merge_radius: 0.75, smoothing: 0.3, alpha: 0.35,
                                  tau_c: 0.15, tau_cons: 0.42}
    """

    PARAMS = _pcm_params()
    READS = ("/perception/detections", "/episode/target", "/obs/step", "/obs/pose")
    WRITES = ("/memory/pcm",)

    def __init__(self, name: str | None = None, **params):
        super().__init__(name=name, **params)
        self.config = PCMConfig.from_params(vars(self.p))

    def update(self) -> Status:
        mem = self.read_or("/memory/pcm", None)
        if mem is None:
            mem = CandidateMemory(self.config, capacity=self.p.capacity)
            self.write("/memory/pcm", mem)
        t = self.read("/obs/step")
        pos, tgt, sc, itm = observations(self.read_or("/perception/detections", ()),
                                         self.read("/episode/target"))
        mem.update(pos, tgt, sc, itm, t)
        mem.observe_agent(self.read("/obs/pose"), t)
        return OK


class TrackActiveCandidate(_ExecutiveLeaf):
    """Keep the active candidate's docking point and planner distances up to date.

    Each tick, for the active candidate i* (``/exec/active``): chooses its docking point by
    eq. (subgoal) over :meth:`NavQuery.docking_points` when it has none, when its centre
    moved more than ``dock_refresh`` since, or when the point became unreachable; then
    measures ``d_now`` (planner distance from the agent to the docking point), ``d_best``
    and the steps since d_best improved by ``eps_d``, and how long i* has been the top viable
    candidate (``rank_hold``), into ``/exec/pursuit``. Always SUCCESS.

    Usage in YAML::

        - TrackActiveCandidate: {dock_r_min: 0.5, dock_r_max: 0.85, eps_d: 0.1}
    """

    PARAMS = {
        "dock_r_min": Param(float, 0.5, "docking points lie at least this far from the centre mu (m)", range=(0.0, 5.0)),
        "dock_r_max": Param(float, 0.85, "docking points lie at most this far from mu (m), widened if none is free", range=(0.05, 5.0)),
        "dock_refresh": Param(float, 0.3, "choose a new docking point when mu moved more than this (m)", range=(0.0, 5.0)),
        "eps_d": Param(float, 0.1, "eps_d: d_best improves only by at least this margin (m)", range=(0.0, 2.0)),
        "lambda_v": Param(float, 1.0, "lambda_v of eq. (subgoal): penalty of a docking point in a visited region R_t (m)", range=(0.0, 100.0)),
        "lambda_f": Param(float, 2.0, "lambda_f of eq. (subgoal): penalty of a docking point in a failed region F_t (m)", range=(0.0, 100.0)),
        "region_radius": Param(float, 0.4, "a point within this of a region's centre is in the region (m)", range=(0.0, 5.0)),
        "w_agent": Param(float, 0.1, "tie-break of eq. (subgoal): weight of the agent's planner distance to gamma", range=(0.0, 10.0)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit", "/obs/step", "/map/nav",
             "/episode/stack", "/exec/visited", "/exec/failed_regions")
    WRITES = ("/exec/pursuit",)

    def update(self) -> Status:
        pursuit = self.read_or("/exec/pursuit", None)
        if pursuit is None:
            pursuit = Pursuit()
            self.write("/exec/pursuit", pursuit)
        t = self.read("/obs/step")
        active = self.read("/exec/active")
        if active != pursuit.candidate:
            pursuit.restart(active, t)
        mem = self.memory()
        if active < 0 or mem is None or active >= len(mem):
            return OK
        top = mem.top_viable(t)
        pursuit.rank_hold = pursuit.rank_hold + 1 if top == active else 0
        nav = self.nav_query()
        dock = mem.dock_of(active)
        d_now = math.inf
        if dock is not None:
            moved = float(np.hypot(*(mem.mu[active] - mem.dock_ref[active])))
            d_now = float(nav.distance(dock))
            if moved > self.p.dock_refresh or not math.isfinite(d_now):
                dock = None
        if dock is None:
            dock = docking_point(nav, mem.mu[active], self.p.dock_r_min, self.p.dock_r_max,
                                 self.read("/exec/visited"), self.read("/exec/failed_regions"),
                                 self.p.lambda_v, self.p.lambda_f, self.p.region_radius,
                                 self.p.w_agent)
            mem.set_dock(active, dock)
            pursuit.d_best = pursuit.ref = math.inf
            pursuit.since_improve = 0
            d_now = float(nav.distance(dock)) if dock is not None else math.inf
        pursuit.observe(d_now, self.p.eps_d)
        return OK


# ======================================================================================
# FSEC predicates (conditions)
# ======================================================================================

class TopCandidateStrongOrPersistent(_ExecutiveLeaf):
    """SEARCH -> SUSPECT guard: the top viable candidate is strong or persistent.

    SUCCESS if the viable candidate of highest pi (eq. viable_candidates) has
    ``c_hat >= tau_strong`` or ``m+ >= m_persist``.

    Usage in YAML::

        - sequence: [TopCandidateStrongOrPersistent: {tau_strong: 0.5, m_persist: 2},
                     SelectTopCandidate, transition: {to: SUSPECT, reason: strong_top}]
    """

    PARAMS = {
        "tau_strong": Param(float, 0.5, "a candidate with c_hat at least this is strong", range=(0.0, 1.0)),
        "m_persist": Param(int, 2, "a candidate seen in at least this many frames is persistent", range=(1, 1000)),
    }
    READS = ("/memory/pcm", "/obs/step")

    def update(self) -> Status:
        mem = self.memory()
        if mem is None:
            return NO
        i = mem.top_viable(self.read("/obs/step"))
        if i < 0:
            return NO
        return OK if fsec.strong_or_persistent(mem.c_hat[i], mem.m_plus[i], self.p.tau_strong,
                                               self.p.m_persist) else NO


class ActiveReconfirmed(_ExecutiveLeaf):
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


class ActiveStableRank(_ExecutiveLeaf):
    """SUSPECT -> APPROACH guard (stable rank): i* has been the top viable candidate for
    ``k_rank`` consecutive steps.

    Usage in YAML::

        - sequence: [ActiveStableRank: {k_rank: 4}, transition: {to: APPROACH, reason: stable_rank}]
    """

    PARAMS = {"k_rank": Param(int, 4, "consecutive steps at the top of the ranking", range=(1, 1000))}
    READS = ("/exec/pursuit",)

    def update(self) -> Status:
        return OK if fsec.stable_rank(self.pursuit().rank_hold, self.p.k_rank) else NO


class CandidateInvalidated(_ExecutiveLeaf):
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


class ApproachProgressSaturated(_ExecutiveLeaf):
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


class VerifiedGate(_ExecutiveLeaf):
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
                                  self.p.tau_itm, self.p.min_hits)
        self.failing = gate.failing
        self.feedback_message = "passed" if gate.passed else "failing: " + ", ".join(gate.failing)
        return OK if gate.passed else NO


class Docked(_ExecutiveLeaf):
    """FINAL_APPROACH -> SUCCESS guard: the agent is within ``r_dock`` (planner distance) of
    i*'s docking point now.

    Usage in YAML::

        - sequence: [Docked: {r_dock: 0.28}, transition: {to: SUCCESS, reason: docked}]
    """

    PARAMS = {"r_dock": Param(float, 0.28, "distance to the docking point that counts as docked (m)", range=(0.0, 5.0))}
    READS = ("/exec/pursuit",)

    def update(self) -> Status:
        return OK if fsec.docked(self.pursuit().d_now, self.p.r_dock) else NO


class RecentlyVerifiedClose(_ExecutiveLeaf):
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


# ======================================================================================
# Actions on the executive's state
# ======================================================================================

class SelectTopCandidate(_ExecutiveLeaf):
    """Make the top viable candidate (highest pi) the active one, i*; FAILURE if none.

    Usage in YAML::

        - sequence: [TopCandidateStrongOrPersistent, SelectTopCandidate, transition: SUSPECT]
    """

    READS = ("/memory/pcm", "/obs/step")
    WRITES = ("/exec/active",)

    def update(self) -> Status:
        mem = self.memory()
        i = -1 if mem is None else mem.top_viable(self.read("/obs/step"))
        self.write("/exec/active", int(i))
        return OK if i >= 0 else NO


class BeginVerification(_ExecutiveLeaf):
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


class RecordVerified(_ExecutiveLeaf):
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


class MarkActiveFailed(_ExecutiveLeaf):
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


class SwitchToBestUnfrozen(_ExecutiveLeaf):
    """Failover route 2: make the best viable (unfrozen) candidate other than i* active.

    FAILURE if there is none. Counts the switch in ``/exec/counters["switches"]`` and adds
    the abandoned docking point to the visited regions R_t.

    Usage in YAML::

        - sequence: [FailoverBudgetLeft: {budget: 3}, SwitchToBestUnfrozen,
                     transition: {to: APPROACH, reason: switch_candidate}]
    """

    READS = ("/memory/pcm", "/exec/active", "/obs/step", "/exec/counters", "/exec/visited")
    WRITES = ("/exec/active", "/exec/counters", "/exec/visited")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None:
            return NO
        j = mem.top_viable(self.read("/obs/step"), exclude=i)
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


class RefreshDockingPoint(_ExecutiveLeaf):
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


class ReleaseCandidate(_ExecutiveLeaf):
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


# ======================================================================================
# Subgoals
# ======================================================================================

class CandidateSubgoal(_ExecutiveLeaf):
    """The candidate-conditioned subgoal gamma_t* of eq. (subgoal): i*'s docking point.

    Writes ``/plan/subgoal`` (the docking point, or the centre mu until one is chosen) and
    ``/plan/subgoal_kind`` (``kind``). FAILURE without an active candidate.

    Usage in YAML::

        - CandidateSubgoal: {kind: approach}
    """

    PARAMS = {"kind": Param(str, "approach", "the intent written to /plan/subgoal_kind",
                            choices=("approach", "verify", "dock"))}
    READS = ("/memory/pcm", "/exec/active")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return NO
        dock = mem.dock_of(i)
        self.write("/plan/subgoal", dock if dock is not None else mem.mu[i].copy())
        self.write("/plan/subgoal_kind", self.p.kind)
        return OK


class RecoverySubgoal(Leaf):
    """A recovery subgoal: a free, reachable point ``radius`` away, away from the heading the
    agent was pursuing and from the failed regions F_t (the FAILOVER tick's subgoal).

    Usage in YAML::

        - RecoverySubgoal: {radius: 1.0}
    """

    PARAMS = {
        "radius": Param(float, 1.0, "distance of the recovery subgoal from the agent (m)", range=(0.1, 10.0)),
        "region_radius": Param(float, 0.4, "radius of a failed region (m)", range=(0.0, 5.0)),
    }
    READS = ("/obs/pose", "/map/nav", "/episode/stack", "/exec/failed_regions")
    WRITES = ("/plan/subgoal", "/plan/subgoal_kind")

    def update(self) -> Status:
        pose = self.read("/obs/pose")
        goal = escape_subgoal(pose, self.nav_query(), self.read("/exec/failed_regions"),
                              self.p.radius, self.p.region_radius)
        self.write("/plan/subgoal", goal if goal is not None else np.asarray(pose[:2], dtype=float))
        self.write("/plan/subgoal_kind", "recovery")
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


class FaceCandidateAtDock(_ExecutiveLeaf):
    """At the docking point in VERIFY (and FINAL_APPROACH): hold position and face i*.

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
    candidate, not spinning. Farther than ``r_hold`` (or in any other state) it changes
    nothing. Always SUCCESS.

    Usage in YAML::

        - PlanAction
        - FaceCandidateAtDock: {r_hold: 0.28}
        - StopOnSuccess
        - subtree: guards
    """

    PARAMS = {"r_hold": Param(float, 0.28, "within this planner distance of the docking point (m) VERIFY and FINAL_APPROACH hold position and turn to face the candidate; the tree passes r_stop", range=(0.0, 5.0))}
    READS = ("/exec/state", "/exec/active", "/exec/pursuit", "/memory/pcm", "/obs/pose")
    WRITES = ("/plan/proposed_action", "/plan/subgoal_kind")

    def update(self) -> Status:
        if self.read("/exec/state") not in (states.VERIFY, states.FINAL_APPROACH):
            return OK
        mem, i = self.memory(), self.read("/exec/active")
        pursuit = self.pursuit()
        if (mem is None or not 0 <= i < len(mem) or pursuit.candidate != i
                or not pursuit.d_now <= self.p.r_hold):
            return OK
        action = turn_toward(self.read("/obs/pose"), mem.mu[i])
        self.write("/plan/proposed_action", action)
        self.write("/plan/subgoal_kind", "face")
        self.feedback_message = f"at the docking point (d_now {pursuit.d_now:.2f} m): {action} to face candidate {i}"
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


# ======================================================================================
# The greedy PCM ablation (Table 2, "+PCM"): ranked candidates, no FSEC states
# ======================================================================================

class GreedySelectCandidate(_ExecutiveLeaf):
    """The "+PCM" ablation: each tick, the top viable candidate by pi becomes i* (or -1).

    No commitment: the choice can change every tick. Always SUCCESS.

    Usage in YAML::

        - GreedySelectCandidate
    """

    READS = ("/memory/pcm", "/obs/step")
    WRITES = ("/exec/active",)

    def update(self) -> Status:
        mem = self.memory()
        self.write("/exec/active", -1 if mem is None else int(mem.top_viable(self.read("/obs/step"))))
        return OK


class GreedyStop(_ExecutiveLeaf):
    """The "+PCM" ablation's stop rule: STOP when docked at i* (d_now <= r_stop) and i* has
    ``c_hat >= tau_conf`` and ``m+ >= m_obs`` - no verification window, no state machine.

    Usage in YAML::

        - PlanAction
        - GreedyStop: {r_stop: 0.28, tau_conf: 0.3, m_obs: 2}
    """

    PARAMS = {
        "r_stop": Param(float, 0.28, "stop within this planner distance of the docking point (m)", range=(0.0, 5.0)),
        "tau_conf": Param(float, 0.30, "minimum confidence c_hat of the candidate", range=(0.0, 1.0)),
        "m_obs": Param(int, 2, "minimum target frames m+ of the candidate", range=(1, 1000)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit")
    WRITES = ("/plan/proposed_action",)

    def update(self) -> Status:
        mem, i = self.memory(), self.read("/exec/active")
        if mem is None or not 0 <= i < len(mem):
            return OK
        if (self.pursuit().candidate == i and self.pursuit().d_now <= self.p.r_stop
                and mem.c_hat[i] >= self.p.tau_conf and mem.m_plus[i] >= self.p.m_obs):
            self.write("/plan/proposed_action", STOP)
        return OK

