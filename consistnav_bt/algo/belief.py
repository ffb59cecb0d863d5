"""The Persistent Candidate Memory's equations (paper Sec. 3.3), as pure functions.

Each takes scalars or numpy arrays alike, so :class:`~consistnav_bt.algo.memory.CandidateMemory`
applies them to every candidate at once:

- eq. (position_update): :func:`position_update`, the EMA of a candidate's centre;
- eq. (belief_update): :func:`belief_update` (confidence, asymmetric) and
  :func:`negative_update` (negative evidence);
- eq. (consistency): :func:`consistency_score`, with :func:`failure_penalty` as phi;
- the confidence tiers (high 0.7-1.0, medium 0.4-0.7, low 0-0.4): :func:`confidence_tier`;
- what counts as an observation of a target hypothesis at all: :func:`observations` (the
  target's look-alike group only).

>>> float(belief_update(0.0, 1.0, 0.35)), round(float(belief_update(0.5, 0.0, 0.35)), 3)
(0.35, 0.458)
"""

from __future__ import annotations

import numpy as np

from consistnav_bt.task import lookalike_group

#: Confidence tiers of Sec. 3.3: low [0, 0.4), medium [0.4, 0.7), high [0.7, 1.0].
TIER_LOW, TIER_MEDIUM, TIER_HIGH = 0, 1, 2
TIER_NAMES = ("low", "medium", "high")
TIER_MEDIUM_AT = 0.4
TIER_HIGH_AT = 0.7

#: The factor of the paper's asymmetric decrement, ``0.12 alpha (1 - y)``.
NEGATIVE_RATE = 0.12


def position_update(mu: np.ndarray, mu_obs: np.ndarray, smoothing: float) -> np.ndarray:
    """Eq. (position_update): ``mu <- (1 - lambda) mu + lambda mu_obs``."""
    return (1.0 - smoothing) * mu + smoothing * mu_obs


def belief_update(c_hat, y, alpha: float):
    """Eq. (belief_update), confidence half: ``min(1, c_hat + alpha y - 0.12 alpha (1 - y))``.

    Also floored at 0 (the paper only writes the ceiling; a confidence is a fraction).
    """
    return np.minimum(np.maximum(c_hat + alpha * y - NEGATIVE_RATE * alpha * (1.0 - y), 0.0), 1.0)


def negative_update(n, z, beta: float):
    """Eq. (belief_update), negative-evidence half: ``n <- n + beta z``."""
    return n + beta * z


def failure_penalty(n):
    """phi_i of eq. (consistency): the failure-related penalty, ``min(1, n_i)``.

    ``n_i`` accumulates ``beta`` per verify-stage failure, so with ``beta = 0.5`` one failure
    gives phi = 0.5 and two saturate it.
    """
    return np.minimum(1.0, n)


def consistency_score(c_hat, m_plus, m_minus, iota_bar, phi, w_c: float, w_r: float,
                      w_o: float, w_iota: float, w_f: float, eps: float = 1e-6,
                      m_saturation: float = 6.0):
    """Eq. (consistency)::

        s = clip_[0,1]( w_c c_hat + w_r m+/(m+ + m- + eps) + w_o min(1, m+/6)
                        + w_iota iota_bar - w_f phi )
    """
    ratio = m_plus / (m_plus + m_minus + eps)
    support = np.minimum(1.0, m_plus / m_saturation)
    raw = w_c * c_hat + w_r * ratio + w_o * support + w_iota * iota_bar - w_f * phi
    return np.minimum(np.maximum(raw, 0.0), 1.0)


def confidence_tier(c_hat):
    """The confidence tier of Sec. 3.3: 0 low [0, 0.4), 1 medium [0.4, 0.7), 2 high [0.7, 1]."""
    c = np.asarray(c_hat)
    return (c >= TIER_MEDIUM_AT).astype(np.int8) + (c >= TIER_HIGH_AT).astype(np.int8)


def observations(detections, target: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """This step's evidence about ``target`` as the arrays :meth:`CandidateMemory.update` takes.

    Only the target's look-alike group (:func:`consistnav_bt.task.lookalike_group`) speaks
    about a target hypothesis: a target detection is evidence for the candidate it joins, a
    look-alike's (what the object may really be) against it; any other label (a table beside
    the chair) is dropped, and so are detections without a world ``position``. Returns
    ``(positions (K, 2), is_target (K,), scores (K,), itm (K,))``.

    >>> from consistnav_bt.interfaces import Detection
    >>> dets = [Detection("sofa", 0.8, (0, 0, 1, 1), position=np.array([1.0, 0.0])),
    ...         Detection("bed", 0.7, (0, 0, 1, 1), position=np.array([1.2, 0.0])),
    ...         Detection("table", 0.9, (0, 0, 1, 1), position=np.array([1.4, 0.0]))]
    >>> observations(dets, "sofa")[1].tolist()          # the table says nothing about a sofa
    [True, False]
    """
    group = lookalike_group(target)
    pos, tgt, sc, it = [], [], [], []
    for det in detections or ():
        p = det.position
        if p is None or det.category not in group:
            continue
        pos.append((float(p[0]), float(p[1])))
        tgt.append(det.category == target)
        sc.append(float(det.score))
        it.append(float(det.itm))
    if not pos:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool), np.zeros(0), np.zeros(0)
    return np.asarray(pos), np.asarray(tgt, dtype=bool), np.asarray(sc), np.asarray(it)
