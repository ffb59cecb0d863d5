"""Persistent Candidate Memory (PCM), paper Sec. 3.3.

The memory turns noisy, scored, projected detections into a compact, ranked set of object
hypotheses. Each candidate is the tuple of eq. (candidate)::

    c_i = (mu_i, c_hat_i, n_i, m_plus_i, m_minus_i, s_i, iota_bar_i, f_i, u_i)

stored *one numpy array per field* (structure of arrays), so that scoring, ranking and the
viable set are a handful of vector operations whatever the number of candidates (the
arrays grow by doubling; 10,000 candidates cost a few hundred microseconds per step).
Besides the paper's fields the memory keeps, per candidate: the last-update step and the
step it was first seen, the confidence tier, the failure count, the docking point (a
navigable point beside the object, chosen by the executive), the last step the agent was
near it, the last step it passed the verified gate, and the verification window
(hits, maximum score and ITM sum since the executive last called :meth:`reset_window`).

How an observation counts (the paper leaves the encoding of ``y_t`` open):

* a **target observation** is a detection of the target category with ``score >=
  min_score``; its target consistency is ``y_t = score``. It is associated with the nearest
  candidate within the merge radius ``r_m`` (else it founds a new candidate), moves its
  centre by eq. (position_update), raises ``c_hat`` by eq. (belief_update), increments
  ``m_plus`` and folds its ITM score into ``iota_bar`` (running mean over target
  observations).
* a **non-target observation** is a detection of a *look-alike* of the target: a category
  of the target's group in :data:`consistnav_bt.task.LOOKALIKE_GROUPS` other than the target
  itself (a "bed" when the target is sofa), with ``score >= min_score``. If it lies within
  ``r_m`` of a candidate it counts against the nearest one: ``m_minus`` += 1 and eq.
  (belief_update) with ``y_t = 0`` (``c_hat -= 0.12 alpha``). It never moves a centre and
  never founds a candidate. Any other label says nothing about a target hypothesis - a
  table beside a chair is a table, not a vote against the chair - and is dropped by
  :func:`~consistnav_bt.algo.belief.observations` before the memory sees it.
* counts and belief move **at most once per candidate per step** (the highest-scored
  observation of the step wins; further ones of the same step only smooth the position),
  so ``m_plus`` counts frames, not boxes.
* ``z_t`` (verify-stage failure) enters through :meth:`CandidateMemory.mark_failed`
  (``z = 1``) and :meth:`CandidateMemory.penalize` (a partial failure, ``0 < z < 1``).

Example::

    >>> import numpy as np
    >>> mem = CandidateMemory(PCMConfig(merge_radius=0.5))
    >>> r = mem.update(np.array([[1.0, 2.0]]), np.array([True]), np.array([0.8]),
    ...                np.array([0.3]), t=0)
    >>> len(mem), int(r.assigned[0]), bool(r.created[0])
    (1, 0, True)
    >>> round(float(mem.c_hat[0]), 4)            # 0.35*0.8 - 0.12*0.35*0.2
    0.2716
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from consistnav_bt.algo.belief import (  # noqa: F401 (the equations, re-exported with the memory)
    NEGATIVE_RATE, TIER_HIGH, TIER_HIGH_AT, TIER_LOW, TIER_MEDIUM, TIER_MEDIUM_AT, TIER_NAMES,
    belief_update, confidence_tier, consistency_score, failure_penalty, negative_update,
    observations, position_update)

# --------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PCMConfig:
    """The memory's parameters (the YAML params of ``UpdateCandidateMemory``).

    Association and belief (eqs. position_update, belief_update):
        merge_radius: r_m, metres; an observation farther than this from every candidate
            founds a new one.
        smoothing: lambda of eq. (position_update); the paper uses 0.3.
        alpha: confidence gain of eq. (belief_update).
        beta: negative-evidence gain of eq. (belief_update), per verify-stage failure.
        min_score: detections scored below this are ignored.
    Consistency (eq. consistency): w_c, w_r, w_o, w_iota, w_f, eps, m_saturation (the 6).
    Viability (eq. viable_candidates): tau_c, tau_cons.
    Priority pi (Sec. 3.4, "ranked by pi"): p_conf, p_cons, p_support, p_itm weights of
        confidence, consistency, repeated support and ITM; p_neg weight of negative
        evidence; lambda_stale for candidates not updated in ``stale_steps`` steps;
        lambda_failed for frozen candidates; lambda_visited for candidates the agent went
        near (``visit_radius``) that gave no target support within ``visit_grace`` steps.
    Failure (Sec. 3.5, bounded recovery): cooldown steps before a failed candidate may
        recover; decay of c_hat on failure; after max_failures it stays frozen.
    """

    merge_radius: float = 0.75
    smoothing: float = 0.3
    alpha: float = 0.35
    beta: float = 0.5
    min_score: float = 0.1
    w_c: float = 0.35
    w_r: float = 0.25
    w_o: float = 0.20
    w_iota: float = 0.20
    w_f: float = 0.50
    eps: float = 1e-6
    m_saturation: float = 6.0
    tau_c: float = 0.15
    tau_cons: float = 0.42
    p_conf: float = 0.35
    p_cons: float = 0.35
    p_support: float = 0.15
    p_itm: float = 0.15
    p_neg: float = 0.20
    lambda_stale: float = 0.20
    stale_steps: int = 60
    lambda_failed: float = 0.50
    lambda_visited: float = 0.25
    visit_radius: float = 1.0
    visit_grace: int = 10
    cooldown: int = 40
    decay: float = 0.5
    max_failures: int = 2

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> "PCMConfig":
        """The config from a dict, ignoring keys that are not config fields."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in params.items() if k in names})

    def with_(self, **changes: Any) -> "PCMConfig":
        return replace(self, **changes)


@dataclass
class UpdateResult:
    """What :meth:`CandidateMemory.update` did with each observation.

    Attributes:
        assigned: candidate index per observation, ``-1`` if a non-target observation found
            no candidate within ``r_m`` (or the observation was below ``min_score``).
        created: True where the observation founded a new candidate.
        distance: distance to the candidate it merged into (0 for a founding observation,
            ``inf`` when unassigned); every merge has ``distance <= r_m``.
    """

    assigned: np.ndarray
    created: np.ndarray
    distance: np.ndarray


_FLOAT_FIELDS = ("c_hat", "n", "m_plus", "m_minus", "s", "iota_bar", "pi",
                 "win_hits", "win_kappa", "win_itm_sum", "win_neg", "seen_x", "seen_y")
_INT_FIELDS = ("f", "u", "last_update", "first_seen", "fail_count", "last_visit", "verified",
               "neg_step")
_INT_INIT = {"f": 0, "u": 0, "last_update": -1, "first_seen": -1, "fail_count": 0,
             "last_visit": -1, "verified": -1, "neg_step": -1}
_VEC_FIELDS = ("mu", "dock", "dock_ref")


class CandidateMemory:
    """The Persistent Candidate Memory: one array per field of eq. (candidate).

    Candidate ids are array indices, stable for the whole episode (candidates are never
    removed: a refuted one is frozen by its failure flag and penalties). Arrays are sized to
    ``capacity`` and grow by doubling; only the first ``len(self)`` rows are live, and every
    public array attribute (``mu``, ``c_hat``, ...) is a view of the live rows.

    Args:
        config: :class:`PCMConfig`.
        capacity: initial capacity (grows as needed, up to any size).
    """

    def __init__(self, config: PCMConfig | None = None, capacity: int = 64):
        self.config = config or PCMConfig()
        #: Snapshot counter (additive, for the tick-snapshot recorder; nothing here reads it):
        #: every public method that mutates the memory increments it, so a recorder that saw
        #: the same value last tick knows ``snapshot()`` would return the same table and
        #: skips calling it. Writes through the array views (``mem.c_hat[i] = ...``) bypass it.
        self.snapshot_revision = 0
        self._n = 0
        self._cap = 0
        self._data: dict[str, np.ndarray] = {}
        self._grow(max(1, int(capacity)))

    # -- storage ------------------------------------------------------------------------
    def _grow(self, min_capacity: int) -> None:
        cap = max(self._cap, 1)
        while cap < min_capacity:
            cap *= 2
        if cap == self._cap:
            return
        new: dict[str, np.ndarray] = {}
        for name in _FLOAT_FIELDS:
            new[name] = np.zeros(cap, dtype=np.float64)
        for name in _INT_FIELDS:
            new[name] = np.full(cap, _INT_INIT[name], dtype=np.int64)
        for name in _VEC_FIELDS:
            new[name] = np.full((cap, 2), np.nan if name != "mu" else 0.0, dtype=np.float64)
        for name, old in self._data.items():
            new[name][: self._n] = old[: self._n]
        self._data = new
        self._cap = cap

    @property
    def capacity(self) -> int:
        return self._cap

    def __len__(self) -> int:
        return self._n

    def __getattr__(self, name: str) -> np.ndarray:
        data = self.__dict__.get("_data")
        if data is not None and name in data:
            return data[name][: self.__dict__["_n"]]
        raise AttributeError(name)

    def _add(self, xy: np.ndarray, t: int) -> int:
        if self._n >= self._cap:
            self._grow(self._n + 1)
        i = self._n
        self._n += 1
        d = self._data
        for name in _FLOAT_FIELDS:
            d[name][i] = 0.0
        for name in _INT_FIELDS:
            d[name][i] = _INT_INIT[name]
        d["mu"][i] = xy
        d["dock"][i] = np.nan
        d["dock_ref"][i] = np.nan
        d["first_seen"][i] = t
        return i

    # -- the update ---------------------------------------------------------------------
    def update(self, positions: np.ndarray, is_target: np.ndarray, scores: np.ndarray,
               itm: np.ndarray, t: int, observer_xy: np.ndarray | None = None) -> UpdateResult:
        """Fold one step's projected observations into the memory.

        Association (Sec. 3.3): each observation goes to the nearest candidate when that is
        within ``r_m``, else (target observations only) founds a new candidate. Target
        observations are processed first, highest score first, then non-target ones (see the
        module docstring for how each counts). Finally :meth:`refresh` rescores everything.

        Args:
            positions: ``(K, 2)`` world positions of the observed object centres.
            is_target: ``(K,)`` bool, the detection's category is the target.
            scores: ``(K,)`` detector scores; ``y_t = score`` for target observations.
            itm: ``(K,)`` ITM scores.
            t: the step.
            observer_xy: where the camera was (the agent's ``(x, y)``); each target
                observation adds the unit vector from the object towards it to the
                candidate's seen-from direction (:meth:`seen_from`).
        """
        self.snapshot_revision += 1  # snapshot counter: see __init__
        cfg = self.config
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        K = positions.shape[0]
        is_target = np.asarray(is_target, dtype=bool).reshape(K)
        scores = np.asarray(scores, dtype=np.float64).reshape(K)
        itm = np.asarray(itm, dtype=np.float64).reshape(K)
        assigned = np.full(K, -1, dtype=np.int64)
        created = np.zeros(K, dtype=bool)
        distance = np.full(K, np.inf)
        if K == 0:
            self.refresh(t)
            return UpdateResult(assigned, created, distance)

        usable = scores >= cfg.min_score
        order = np.lexsort((-scores, ~is_target))       # targets first, by score desc
        order = order[usable[order]]
        n0 = self._n
        r2 = cfg.merge_radius * cfg.merge_radius
        if n0:
            mu0 = self._data["mu"][:n0]
            diff = positions[:, None, :] - mu0[None, :, :]
            D2 = np.einsum("knd,knd->kn", diff, diff)
        else:
            D2 = np.zeros((K, 0))
        touched: list[int] = []           # existing candidates whose centre moved this step
        d = self._data
        for k in order:
            p = positions[k]
            best, best_d2 = -1, np.inf
            if n0:
                row = D2[k]
                if touched:
                    row = row.copy()
                    tj = np.asarray(touched)
                    dd = d["mu"][tj] - p
                    row[tj] = np.einsum("nd,nd->n", dd, dd)
                j = int(np.argmin(row))
                best, best_d2 = j, float(row[j])
            if self._n > n0:                                   # founded this step
                dd = d["mu"][n0:self._n] - p
                nd2 = np.einsum("nd,nd->n", dd, dd)
                j = int(np.argmin(nd2))
                if nd2[j] < best_d2:
                    best, best_d2 = n0 + j, float(nd2[j])
            if best >= 0 and best_d2 <= r2:
                i = best
                distance[k] = float(np.sqrt(best_d2))
            elif is_target[k]:
                i = self._add(p, t)
                d = self._data
                created[k] = True
                distance[k] = 0.0
            else:
                continue
            assigned[k] = i
            first_this_step = d["last_update"][i] != t
            if is_target[k]:
                if not created[k]:
                    d["mu"][i] = position_update(d["mu"][i], p, cfg.smoothing)
                    if i < n0 and i not in touched:
                        touched.append(i)
                if first_this_step:
                    self._fold_target(i, float(scores[k]), float(itm[k]), t)
                    if observer_xy is not None:
                        v = np.asarray(observer_xy, dtype=np.float64)[:2] - p
                        norm = float(np.hypot(v[0], v[1]))
                        if norm > 1e-6:
                            d["seen_x"][i] += v[0] / norm
                            d["seen_y"][i] += v[1] / norm
            elif d["neg_step"][i] != t:
                self._fold_non_target(i, t)
        self.refresh(t)
        return UpdateResult(assigned, created, distance)

    def _fold_target(self, i: int, y: float, itm: float, t: int) -> None:
        cfg, d = self.config, self._data
        a = cfg.alpha
        c = float(d["c_hat"][i]) + a * y - NEGATIVE_RATE * a * (1.0 - y)     # eq. (belief_update)
        d["c_hat"][i] = 0.0 if c < 0.0 else (1.0 if c > 1.0 else c)
        m = float(d["m_plus"][i])
        d["iota_bar"][i] = (float(d["iota_bar"][i]) * m + itm) / (m + 1.0)
        d["m_plus"][i] = m + 1.0
        d["last_update"][i] = t
        d["win_hits"][i] += 1.0
        if y > d["win_kappa"][i]:
            d["win_kappa"][i] = y
        d["win_itm_sum"][i] += itm

    def _fold_non_target(self, i: int, t: int) -> None:
        cfg, d = self.config, self._data
        c = float(d["c_hat"][i]) - NEGATIVE_RATE * cfg.alpha            # eq. (belief_update), y = 0
        d["c_hat"][i] = 0.0 if c < 0.0 else c
        d["m_minus"][i] += 1.0
        d["win_neg"][i] += 1.0
        d["neg_step"][i] = t

    # -- scoring ------------------------------------------------------------------------
    def refresh(self, t: int) -> None:
        """Recompute consistency s (eq. consistency), the recovery of expired failures, and pi.

        A frozen candidate (f = 1) recovers (f <- 0) once its cooldown has passed, it has
        new target support since, and it has failed fewer than ``max_failures`` times.
        """
        n = self._n
        if n == 0:
            return
        self.snapshot_revision += 1  # snapshot counter: see __init__
        cfg, d = self.config, self._data
        f = d["f"][:n]
        back = (f == 1) & (t >= d["u"][:n]) & (d["fail_count"][:n] < cfg.max_failures) \
            & (d["last_update"][:n] >= d["u"][:n])
        if back.any():
            f[back] = 0
        d["s"][:n] = consistency_score(
            d["c_hat"][:n], d["m_plus"][:n], d["m_minus"][:n], d["iota_bar"][:n],
            failure_penalty(d["n"][:n]), cfg.w_c, cfg.w_r, cfg.w_o, cfg.w_iota, cfg.w_f,
            cfg.eps, cfg.m_saturation)
        d["pi"][:n] = self.priority(t)

    def priority(self, t: int) -> np.ndarray:
        """The ranking score pi of Sec. 3.4 for every candidate::

            pi = p_conf c_hat + p_cons s + p_support min(1, m+/6) + p_itm iota_bar
                 - p_neg min(1, n)
                 - lambda_stale [t - last_update > stale_steps]
                 - lambda_failed [f = 1]
                 - lambda_visited [visited, and no target support since the visit]
        """
        n, cfg, d = self._n, self.config, self._data
        c_hat, s = d["c_hat"][:n], d["s"][:n]
        support = np.minimum(1.0, d["m_plus"][:n] / cfg.m_saturation)
        last = d["last_update"][:n]
        visit = d["last_visit"][:n]
        pi = (cfg.p_conf * c_hat + cfg.p_cons * s + cfg.p_support * support
              + cfg.p_itm * d["iota_bar"][:n] - cfg.p_neg * np.minimum(1.0, d["n"][:n]))
        pi = pi - cfg.lambda_stale * ((t - last) > cfg.stale_steps)
        pi = pi - cfg.lambda_failed * (d["f"][:n] == 1)
        pi = pi - cfg.lambda_visited * ((visit >= 0) & (last + cfg.visit_grace < visit))
        return pi

    def observe_agent(self, agent_xy: np.ndarray, t: int) -> None:
        """Record that the agent is at ``agent_xy`` now (for the visited penalty of pi)."""
        n = self._n
        if n == 0:
            return
        dd = self._data["mu"][:n] - np.asarray(agent_xy, dtype=np.float64)[:2]
        near = np.einsum("nd,nd->n", dd, dd) <= self.config.visit_radius ** 2
        if near.any():
            self.snapshot_revision += 1  # snapshot counter: see __init__
            self._data["last_visit"][:n][near] = t

    def tiers(self) -> np.ndarray:
        """The confidence tier of every candidate (0 low, 1 medium, 2 high)."""
        return confidence_tier(self.c_hat)

    def viable(self, t: int, dominance: bool = True) -> np.ndarray:
        """Eq. (viable_candidates), as a bool mask::

            V_t = {i : f_i = 0, t >= u_i, m+_i > m-_i, c_hat_i >= tau_c, s_i >= tau_cons}

        ``dominance=False`` leaves out ``m+_i > m-_i`` (SEARCH's exhausted-search edge)."""
        n, cfg, d = self._n, self.config, self._data
        mask = ((d["f"][:n] == 0) & (t >= d["u"][:n])
                & (d["c_hat"][:n] >= cfg.tau_c) & (d["s"][:n] >= cfg.tau_cons))
        return mask & (d["m_plus"][:n] > d["m_minus"][:n]) if dominance else mask

    def is_viable(self, i: int, t: int) -> bool:
        """Eq. (viable_candidates) for one candidate (cheap: no full mask)."""
        if not 0 <= i < self._n:
            return False
        cfg, d = self.config, self._data
        return bool(d["f"][i] == 0 and t >= d["u"][i] and d["m_plus"][i] > d["m_minus"][i]
                    and d["c_hat"][i] >= cfg.tau_c and d["s"][i] >= cfg.tau_cons)

    def top_viable(self, t: int, exclude: int | None = None, min_itm: float = 0.0,
                   dominance: bool = True) -> int:
        """The viable candidate of highest pi (ties: lowest id), or -1; ``exclude`` skips one,
        ``min_itm`` those whose ITM history is below it; ``dominance`` as in :meth:`viable`."""
        mask = self.viable(t, dominance=dominance)
        if exclude is not None and 0 <= exclude < self._n:
            mask[exclude] = False
        if min_itm > 0.0:
            mask &= self._data["iota_bar"][: self._n] >= min_itm
        if not mask.any():
            return -1
        pi = np.where(mask, self._data["pi"][: self._n], -np.inf)
        return int(np.argmax(pi))

    def ranked(self, t: int, k: int | None = None, viable_only: bool = True) -> np.ndarray:
        """Candidate ids by decreasing pi (viable ones only, by default); the first ``k``."""
        if self._n == 0:
            return np.zeros(0, dtype=np.int64)
        pi = self._data["pi"][: self._n]
        ids = np.flatnonzero(self.viable(t)) if viable_only else np.arange(self._n)
        order = ids[np.argsort(-pi[ids], kind="stable")]
        return order if k is None else order[:k]

    def revisitable(self, t: int, after: int, min_frames: int = 2) -> np.ndarray:
        """Bool mask: where the target was seen and is worth looking at again.

        The memory *is* the list of places the target was seen. A candidate is worth a
        revisit if seen in ``min_frames`` frames (no one-frame hallucination), able to come
        back (failed fewer than ``max_failures`` times, ``t >= u``) and not near the agent
        (``visit_radius``) for ``after`` steps: a frozen or non-viable candidate comes back
        only on new frames, which need the agent to look."""
        n, cfg, d = self._n, self.config, self._data
        visit = d["last_visit"][:n]
        return ((d["m_plus"][:n] >= min_frames) & (d["fail_count"][:n] < cfg.max_failures)
                & (t >= d["u"][:n]) & ((visit < 0) | (t - visit > after)))

    def revisit(self, t: int, after: int, min_frames: int = 2, exclude: int | None = None) -> int:
        """The :meth:`revisitable` candidate of highest pi (``exclude`` skips one), or -1."""
        if self._n == 0:
            return -1
        ok = self.revisitable(t, after, min_frames)
        if exclude is not None and 0 <= exclude < self._n:
            ok[exclude] = False
        if not ok.any():
            return -1
        return int(np.argmax(np.where(ok, self._data["pi"][: self._n], -np.inf)))

    # -- failure and recovery (Sec. 3.5) -------------------------------------------------
    def penalize(self, i: int, z: float, t: int) -> None:
        """A partial pursuit failure: ``n += beta z``, ``c_hat *= 1 - z (1 - decay)``.

        Used when recovery starts (the pursuit stalled but the hypothesis is not refuted).
        """
        self.snapshot_revision += 1  # snapshot counter: see __init__
        cfg, d = self.config, self._data
        d["n"][i] = negative_update(d["n"][i], z, cfg.beta)
        d["c_hat"][i] *= 1.0 - z * (1.0 - cfg.decay)
        self.refresh(t)

    def mark_failed(self, i: int, t: int) -> np.ndarray:
        """Verify-stage failure of candidate ``i`` (``z_t = 1``); returns its failed region.

        Raises ``n`` by beta (eq. belief_update), increments the failure count, sets the
        failure flag ``f = 1`` and the cooldown ``u = t + cooldown``, decays ``c_hat`` by
        ``decay``; consistency falls through phi = min(1, n) (eq. consistency). The caller
        records the returned centre in the failed regions F_t.
        """
        self.snapshot_revision += 1  # snapshot counter: see __init__
        cfg, d = self.config, self._data
        d["n"][i] = negative_update(d["n"][i], 1.0, cfg.beta)
        d["fail_count"][i] += 1
        d["f"][i] = 1
        d["u"][i] = t + cfg.cooldown
        d["c_hat"][i] *= cfg.decay
        self.refresh(t)
        return d["mu"][i].copy()

    def mark_verified(self, i: int, t: int) -> None:
        """Record that ``i`` passed the verified gate at step ``t`` (failover route 1 reads it)."""
        self.snapshot_revision += 1  # snapshot counter: see __init__
        self._data["verified"][i] = t

    # -- verification window -------------------------------------------------------------
    def reset_window(self, i: int) -> None:
        """Start a verification window for ``i``: h, kappa, the ITM sum and the look-alike
        frames restart at 0."""
        self.snapshot_revision += 1  # snapshot counter: see __init__
        d = self._data
        d["win_hits"][i] = 0.0
        d["win_kappa"][i] = 0.0
        d["win_itm_sum"][i] = 0.0
        d["win_neg"][i] = 0.0

    def seen_from(self, i: int) -> tuple[np.ndarray, float]:
        """The direction ``i`` was seen from as the target: the mean of the unit vectors from
        the object to the camera over its target observations, as ``(unit vector,
        strength)``; strength is the mean vector's length, 1 when every view came from one
        direction, near 0 when from all round (or never recorded)."""
        d = self._data
        v = np.array([float(d["seen_x"][i]), float(d["seen_y"][i])])
        m = max(float(d["m_plus"][i]), 1.0)
        norm = float(np.hypot(v[0], v[1]))
        return (v / norm if norm > 1e-9 else np.zeros(2)), min(1.0, norm / m)

    def window_negatives(self, i: int) -> int:
        """Look-alike frames of ``i`` since its verification window started (the m- of the
        window: the view-wise dominance of the verified gate compares it with h)."""
        return int(self._data["win_neg"][i])

    def window(self, i: int) -> tuple[int, float, float]:
        """``(h_t, kappa_t, eta_bar_t)`` of eq. (verified_gate) since the window started.

        h: target hits (frames); kappa: maximum detector score; eta_bar: mean ITM score.
        """
        d = self._data
        h = float(d["win_hits"][i])
        eta = float(d["win_itm_sum"][i]) / h if h > 0 else 0.0
        return int(h), float(d["win_kappa"][i]), eta

    def set_dock(self, i: int, xy: np.ndarray | None) -> None:
        """Set (or clear, with None) the docking point of ``i``; remembers the centre it was for."""
        self.snapshot_revision += 1  # snapshot counter: see __init__
        d = self._data
        if xy is None:
            d["dock"][i] = np.nan
            d["dock_ref"][i] = np.nan
        else:
            d["dock"][i] = xy
            d["dock_ref"][i] = d["mu"][i]

    def dock_of(self, i: int) -> np.ndarray | None:
        """The docking point of ``i``, or None if none was chosen."""
        xy = self._data["dock"][i]
        return None if np.isnan(xy[0]) else xy.copy()

    # -- inspection ----------------------------------------------------------------------
    def row(self, i: int) -> dict[str, Any]:
        """All fields of candidate ``i`` as plain Python values."""
        d = self._data
        out: dict[str, Any] = {"id": int(i)}
        out["mu"] = [float(v) for v in d["mu"][i]]
        for name in _FLOAT_FIELDS:
            out[name] = float(d[name][i])
        for name in _INT_FIELDS:
            out[name] = int(d[name][i])
        dock = self.dock_of(i)
        out["dock"] = None if dock is None else [float(v) for v in dock]
        out["tier"] = TIER_NAMES[int(confidence_tier(d["c_hat"][i]))]
        return out

    def snapshot(self, k: int = 5) -> dict[str, Any]:
        """A small table for tick snapshots: the ``k`` rows of highest pi, a few fields each.

        Returns ``{"size": N, "columns": [...], "rows": [[...], ...]}`` with rounded floats.
        The recorder calls it on most ticks: one argsort finds the rows, and their fields
        are read with ``ndarray.item`` (Python scalars, no per-field array temporaries); the
        tier is :func:`confidence_tier`'s comparison on that float.
        """
        cols = ["id", "x", "y", "c_hat", "s", "m_plus", "m_minus", "n", "iota_bar", "pi",
                "tier", "f", "u"]
        n = self._n
        if n == 0:
            return {"size": 0, "columns": cols, "rows": []}
        d = self._data
        pi = d["pi"]
        mu, c_hat, s, m_plus, m_minus, neg, iota, p, f, u = (
            d["mu"].item, d["c_hat"].item, d["s"].item, d["m_plus"].item, d["m_minus"].item, d["n"].item,
            d["iota_bar"].item, pi.item, d["f"].item, d["u"].item)
        medium, high, names = TIER_MEDIUM_AT, TIER_HIGH_AT, TIER_NAMES
        rows = []
        for i in np.argsort(-pi[:n], kind="stable")[:k].tolist():
            c = c_hat(i)
            rows.append([i, round(mu(i, 0), 3), round(mu(i, 1), 3), round(c, 3), round(s(i), 3),
                         int(m_plus(i)), int(m_minus(i)), round(neg(i), 3), round(iota(i), 3),
                         round(p(i), 3), names[(c >= medium) + (c >= high)], f(i), u(i)])
        return {"size": n, "columns": cols, "rows": rows}

    def __repr__(self) -> str:
        return f"CandidateMemory({self._n} candidates, capacity {self._cap})"
