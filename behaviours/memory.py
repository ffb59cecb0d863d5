"""The Persistent Candidate Memory's leaves (paper Sec. 3.3): fold detections in, track i*.

Thin leaves over :mod:`consistnav_bt.algo.memory`: ``UpdateCandidateMemory`` folds
the step's detections into the memory (association, eq. (position_update), eq.
(belief_update), eq. (consistency), the priority pi), ``TrackActiveCandidate`` keeps the
active candidate's docking point and pursuit distances (``/exec/pursuit``).

Every leaf reads and writes only the keys it declares (READS / WRITES).
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.memory import CandidateMemory, PCMConfig, observations
from consistnav_bt.algo.stability import bearing_from, docking_point, moved_view_point
from consistnav_bt.leaves import ExecutiveLeaf, Leaf, Param

OK, NO = Status.SUCCESS, Status.FAILURE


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
        pose = self.read("/obs/pose")
        mem.update(pos, tgt, sc, itm, t, observer_xy=None if pose is None else np.asarray(pose)[:2])
        mem.observe_agent(pose, t)
        return OK


class TrackActiveCandidate(ExecutiveLeaf):
    """Keep the active candidate's docking point and planner distances up to date.

    Each tick, for the active candidate i* (``/exec/active``): chooses its docking point by
    eq. (subgoal) over :meth:`NavQuery.docking_points` (plus ``lambda_side`` for a point on
    the far side of mu from where i* was seen: :func:`stability.side_penalty`) when it has none, when its centre
    moved more than ``dock_refresh`` since, or when the point became unreachable; then
    measures ``d_now`` (planner distance from the agent to the docking point), ``d_best``
    and the steps since d_best improved by ``eps_d``, and how long i* has been the top viable
    candidate (``rank_hold``), into ``/exec/pursuit``. In VERIFY it also keeps the
    verification views: a VERIFY just entered starts at view 0, the docking point (its
    bearing from mu recorded), and ``d_view`` is the planner distance to the current
    viewpoint (``NextVerifyView`` moves to the next one; a viewpoint that stops being free
    or reachable is moved to the nearest point within 0.5 m that is,
    :func:`stability.moved_view_point`). Always SUCCESS.

    Usage in YAML::

        - TrackActiveCandidate: {dock_r_min: 0.5, dock_r_max: 0.85, eps_d: 0.1, lambda_side: 2.0}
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
        "lambda_side": Param(float, 2.0, "penalty of a docking point on the far side of mu from where the candidate was seen (m; 0: off)", range=(0.0, 100.0)),
        "min_side_strength": Param(float, 0.3, "the side penalty applies when the seen-from direction is at least this consistent (0-1)", range=(0.0, 1.0)),
    }
    READS = ("/memory/pcm", "/exec/active", "/exec/pursuit", "/obs/step", "/map/nav",
             "/episode/stack", "/exec/visited", "/exec/failed_regions", "/exec/state",
             "/exec/entered_step")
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
            seen_dir, strength = mem.seen_from(active)
            dock = docking_point(nav, mem.mu[active], self.p.dock_r_min, self.p.dock_r_max,
                                 self.read("/exec/visited"), self.read("/exec/failed_regions"),
                                 self.p.lambda_v, self.p.lambda_f, self.p.region_radius,
                                 self.p.w_agent,
                                 seen_dir=seen_dir if strength >= self.p.min_side_strength else None,
                                 lambda_side=self.p.lambda_side)
            mem.set_dock(active, dock)
            pursuit.d_best = pursuit.ref = math.inf
            pursuit.since_improve = 0
            d_now = float(nav.distance(dock)) if dock is not None else math.inf
        pursuit.observe(d_now, self.p.eps_d)
        self._track_views(pursuit, mem, active, dock, nav, t)
        return OK

    def _track_views(self, pursuit: Pursuit, mem, active: int, dock, nav, t: int) -> None:
        if self.read_or("/exec/state", None) != states.VERIFY:
            pursuit.verify_entered = -1
            pursuit.d_view = pursuit.d_now
            return
        entered = self.read("/exec/entered_step")
        if pursuit.verify_entered != entered:
            pursuit.begin_views(t, entered, None if dock is None else bearing_from(mem.mu[active], dock))
        if pursuit.view_xy is None:
            pursuit.d_view = pursuit.d_now
            return
        pursuit.d_view = float(nav.distance(np.asarray(pursuit.view_xy)))
        if not math.isfinite(pursuit.d_view):
            moved = moved_view_point(nav, pursuit.view_xy)
            if moved is not None:
                pursuit.view_xy = (float(moved[0]), float(moved[1]))
                pursuit.d_view = float(nav.distance(moved))
