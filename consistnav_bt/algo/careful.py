"""The careful peer's track store: what a careful engineer adds to the baseline without the paper.

``trees/peers/careful.yaml`` is the non-executive baseline (:mod:`consistnav_bt.algo.baseline`)
with the safeguards an engineer who has been burnt by open-vocabulary detectors adds on
their own, and nothing of ConsistNav (no candidate memory with consistency scores, no
state machine, no failover routes, no guards):

fused tracks with a decaying confidence (:class:`TrackStore`)
    Detections of the target label are associated with the nearest track within
    ``radius`` (else they found a new one); the track's position is the score-weighted
    mean of its detections. Its confidence ``conf`` in [0, 1]:

    * decays every frame by ``decay`` (:func:`decay_confidence`), and by ``miss_decay``
      more when the track's position is *in view* this frame (inside the field of view,
      within ``view_range``, not hidden behind something nearer: :func:`in_view`) and no
      detection landed on it - an object you look at and do not see is probably not there;
    * is boosted by each frame's target detection, weighted by its ITM score
      (:func:`boost_confidence`: ``conf += (1 - conf) * score * min(1, itm / itm_threshold)``);
    * is cut by a detection of one of the target's *look-alike* labels on the track
      (:func:`conflict_confidence`: ``conf *= 1 - conflict_weight * score``) - a sofa that
      is now and then called "armchair" may be an armchair. Other labels (a table beside a
      chair) are no evidence either way (:func:`evidence_kind`).

    A detection without a world position (no depth fix: up close) counts for the committed
    goal when the goal is in view and the box spans its image column (:func:`place_on_goal`).
    Counts move at most once per track per frame (``hits``: frames labelled the target,
    ``conflicts``: frames labelled a look-alike), and the ITM score of each hit frame is
    averaged (``itm_mean``).
the goal (:func:`choose_goal`)
    The most confident track that is confident (``conf >= tau_conf``), seen in
    ``min_frames`` frames and not rejected. The committed goal is kept while its ``conf``
    stays above ``keep_conf`` and no other beats it by ``switch_margin`` (no dithering).
the stop rule (:func:`stop_rule`)
    STOP only when the agent is within the success distance of the goal's approach point,
    the goal track was labelled the target in at least ``n_frames`` frames and in more
    frames than a look-alike, its mean ITM is at least ``itm_threshold``, and it was
    re-detected as the target since the agent arrived.
re-detection on arrival (:func:`arrival_step`)
    The goal must be seen again as the target *on arrival*: once the agent is within
    ``arrive_radius`` of the approach point (the final approach, object near and ahead) or
    at it. At the approach point the agent turns to look at the track for up to ``look_steps``
    frames; if the stop rule does not hold by then, or the goal is given up meanwhile
    (:func:`settle_goal`: its confidence fell below ``keep_conf``, or another track beats it),
    the track is rejected for the rest of the episode (never a goal again; its detections
    keep fusing into it, so they found no new track) and the agent goes back to exploring.

Everything here is numpy and :mod:`consistnav_bt.task`; the leaves of
``behaviours/careful.py`` read the blackboard, call these and write back.

Example::

    >>> import numpy as np
    >>> store = TrackStore(CarefulConfig(radius=0.5, itm_threshold=0.2))
    >>> store.update(np.array([[1.0, 2.0]]), np.array([TARGET]), np.array([0.8]),
    ...              np.array([0.3]), t=0)
    >>> len(store), round(float(store.conf[0]), 3), int(store.hits[0])
    (1, 0.8, 1)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from consistnav_bt.task import lookalike_group

#: Evidence kinds of a detection for the target (:func:`evidence_kind`).
TARGET, CONFLICT, IGNORE = 1, -1, 0


@dataclass(frozen=True)
class CarefulConfig:
    """The track store's parameters (the YAML params of ``UpdateCarefulTracks``).

    radius: a detection within this of a track (m) is associated with it.
    decay: every track's confidence is multiplied by this each frame.
    miss_decay: ... and by this too on a frame its position is in view and nothing landed on it.
    conflict_weight: a look-alike detection multiplies conf by ``1 - conflict_weight * score``.
    itm_threshold: ITM at which a detection's boost is full (below it, proportionally less).
    min_score: detections scored below this are ignored.
    view_range: a track counts as in view only this close (m): farther, misses are normal.
    view_margin_deg: ... and this far inside the field of view's edge (border views are cut).
    occlusion_margin: depth this much nearer than the track (m) is something in front of it.
    """

    radius: float = 0.75
    decay: float = 0.99
    miss_decay: float = 0.85
    conflict_weight: float = 0.5
    itm_threshold: float = 0.2
    min_score: float = 0.1
    view_range: float = 2.5
    view_margin_deg: float = 8.0
    occlusion_margin: float = 0.6


# -- evidence ------------------------------------------------------------------------------

def evidence_kind(label: str, target: str) -> int:
    """:data:`TARGET` for the target label, :data:`CONFLICT` for another label of the
    target's look-alike group, :data:`IGNORE` for anything else.

    >>> evidence_kind("sofa", "sofa"), evidence_kind("armchair", "sofa"), evidence_kind("table", "sofa")
    (1, -1, 0)
    """
    if label == target:
        return TARGET
    return CONFLICT if label in lookalike_group(target) else IGNORE


def decay_confidence(conf, missed, decay: float, miss_decay: float) -> np.ndarray:
    """One frame of decay: ``conf * decay``, times ``miss_decay`` where ``missed``.

    >>> decay_confidence(np.array([1.0, 1.0]), np.array([False, True]), 0.9, 0.5).tolist()
    [0.9, 0.45]
    """
    conf = np.asarray(conf, dtype=np.float64)
    return conf * decay * np.where(np.asarray(missed, dtype=bool), miss_decay, 1.0)


def itm_weight(itm: float, itm_threshold: float) -> float:
    """How much a detection counts by its ITM score: ``min(1, itm / itm_threshold)``, in [0, 1]."""
    if itm_threshold <= 0.0:
        return 1.0
    return min(1.0, max(0.0, float(itm)) / itm_threshold)


def boost_confidence(conf: float, score: float, itm: float, itm_threshold: float) -> float:
    """A target detection's boost: ``conf + (1 - conf) * score * itm_weight`` (stays in [0, 1]).

    >>> round(boost_confidence(0.5, 0.8, 0.1, 0.2), 3)      # half-weight ITM: 0.5 + 0.5 * 0.4
    0.7
    """
    g = min(1.0, max(0.0, float(score))) * itm_weight(itm, itm_threshold)
    return float(conf) + (1.0 - float(conf)) * g


def conflict_confidence(conf: float, score: float, weight: float) -> float:
    """A look-alike detection's cut: ``conf * (1 - weight * score)``."""
    return float(conf) * (1.0 - weight * min(1.0, max(0.0, float(score))))


def associate(tracks_xy: np.ndarray, xy, radius: float) -> int:
    """The nearest track within ``radius`` of ``xy``, or -1.

    >>> associate(np.array([[0.0, 0.0], [2.0, 0.0]]), (1.8, 0.1), 0.5)
    1
    """
    pts = np.asarray(tracks_xy, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return -1
    d = np.linalg.norm(pts - np.asarray(xy, dtype=np.float64)[None, :2], axis=1)
    i = int(np.argmin(d))
    return i if d[i] <= radius else -1


# -- what the camera sees ------------------------------------------------------------------

@dataclass(frozen=True)
class View:
    """This frame's camera, for :func:`in_view`: the pose, the pinhole and the depth image.

    ``pose`` is ``(x, y, theta)``; ``hfov_rad``, ``fx``, ``fy``, ``cx``, ``cy``,
    ``height_m``, ``depth_min``, ``depth_max`` are those of
    :class:`consistnav_bt.interfaces.CameraSpec` (:meth:`of` copies them from any object
    that has them); ``depth`` is the linear depth image (NaN where invalid), or None.
    """

    pose: tuple[float, float, float]
    hfov_rad: float
    fx: float
    fy: float
    cx: float
    cy: float
    height_m: float
    depth_min: float
    depth_max: float
    depth: np.ndarray | None = None

    @classmethod
    def of(cls, camera: Any, pose, depth: np.ndarray | None = None) -> "View":
        """The view of ``camera`` (a CameraSpec) at ``pose`` with this frame's ``depth``."""
        p = np.asarray(pose, dtype=np.float64)
        return cls((float(p[0]), float(p[1]), float(p[2])), math.radians(camera.hfov_deg),
                   float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy),
                   float(camera.height_m), float(camera.depth_min), float(camera.depth_max), depth)


def in_view(xy, view: View, view_range: float, margin_deg: float, occlusion_margin: float) -> np.ndarray:
    """Bool ``(N,)``: which points ``xy (N, 2)`` the camera should see this frame.

    A point is in view when it lies in front of the camera (``along >= depth_min``), within
    ``view_range`` of it, at least ``margin_deg`` inside the horizontal field of view, and
    is not occluded. Occlusion is read from the depth image: in the point's image column
    (a band of 2% of the width), the rows between the horizon and the one that meets the
    floor at the point's depth look at the space above the object's footprint, where any
    surface nearer than ``along - occlusion_margin`` stands in front of it (floor nearer
    than the object shows only further down). The point is occluded when most valid depth
    pixels of that window are nearer; a window without valid depth (a harness, or
    everything out of range) does not occlude.
    """
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if not len(pts):
        return np.zeros(0, dtype=bool)
    x, y, th = view.pose
    dx, dy = pts[:, 0] - x, pts[:, 1] - y
    c, s = math.cos(th), math.sin(th)
    along = dx * c + dy * s
    right = dx * s - dy * c
    half = view.hfov_rad / 2.0 - math.radians(margin_deg)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = (along >= view.depth_min) & (np.hypot(dx, dy) <= view_range) \
            & (np.abs(np.arctan2(right, along)) <= half)
    depth = view.depth
    if depth is None or not ok.any():
        return ok
    depth = np.asarray(depth)
    h, w = depth.shape[:2]
    band = max(1, int(round(0.01 * w)))
    for k in np.nonzero(ok)[0]:
        u = int(round(view.cx + view.fx * right[k] / along[k]))
        v0 = int(math.floor(view.cy))
        v1 = int(math.ceil(view.cy + view.fy * view.height_m / along[k]))
        win = depth[max(0, v0):min(h, v1), max(0, u - band):min(w, u + band + 1)]
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(win) & (win >= view.depth_min) & (win <= view.depth_max)
            if valid.sum() and (win[valid] < along[k] - occlusion_margin).mean() > 0.5:
                ok[k] = False
    return ok


def image_column(xy, view: View) -> float:
    """The image column (pixels, may lie outside the image) where ``xy`` appears; NaN
    when it is not in front of the camera."""
    x, y, th = view.pose
    dx, dy = float(xy[0]) - x, float(xy[1]) - y
    along = dx * math.cos(th) + dy * math.sin(th)
    if along <= 1e-6:
        return math.nan
    return view.cx + view.fx * (dx * math.sin(th) - dy * math.cos(th)) / along


def place_on_goal(box, store: "TrackStore", view: View | None) -> np.ndarray | None:
    """Where an *unprojected* detection (no depth fix: up close, most of the object is
    nearer than the depth range) belongs: the committed goal's position when the goal is in
    view (:func:`in_view`) and the box's columns span the goal's image column, else None.
    So the arrival look, a step or two from the object, can re-detect it."""
    i = store.committed
    if view is None or i < 0 or box is None:
        return None
    cfg = store.config
    near = replace(view, depth_min=0.0)          # up close is exactly where this is for
    if not in_view(store.xy[i:i + 1], near, cfg.view_range, cfg.view_margin_deg, cfg.occlusion_margin)[0]:
        return None
    u = image_column(store.xy[i], view)
    return store.xy[i].copy() if box[0] <= u < box[2] else None


# -- the store -----------------------------------------------------------------------------

_FLOATS = ("conf", "weight", "itm_sum")
_INTS = ("hits", "conflicts", "last_hit", "last_seen", "first_seen", "rejected")


class TrackStore:
    """The careful peer's fused tracks (module docstring), one numpy array per field.

    Fields (``len(store)`` rows): ``xy (N, 2)``, ``conf``, ``weight`` (sum of scores, for
    the position mean), ``itm_sum``, ``hits``, ``conflicts``, ``last_hit`` (step of the last
    target frame), ``last_seen`` (last frame with any evidence), ``first_seen``, ``rejected``
    (0/1). Track ids are row indices, stable for the episode. The committed goal
    (``committed``, -1 for none), its approach point (``dock``, chosen for the track
    position ``dock_ref``) and the arrival look (``look_track``, ``look_start``,
    ``look_frames``) live here too, so one blackboard key holds the peer's whole state.
    """

    def __init__(self, config: CarefulConfig | None = None):
        self.config = config or CarefulConfig()
        self.xy = np.zeros((0, 2))
        for name in _FLOATS:
            setattr(self, name, np.zeros(0))
        for name in _INTS:
            setattr(self, name, np.zeros(0, dtype=np.int64))
        self.committed = -1
        self.dock: np.ndarray | None = None
        self.dock_ref: np.ndarray | None = None
        self.look_track, self.look_start, self.look_frames, self.look_step = -1, -1, 0, -1
        #: Bumped by every method that changes the store (the snapshot recorder's cue).
        self.snapshot_revision = 0

    def __len__(self) -> int:
        return len(self.conf)

    @property
    def itm_mean(self) -> np.ndarray:
        """Mean ITM score over each track's target frames (0 before the first)."""
        return np.where(self.hits > 0, self.itm_sum / np.maximum(self.hits, 1), 0.0)

    def _add(self, xy: np.ndarray, t: int) -> int:
        self.xy = np.vstack([self.xy, xy[None, :]])
        for name in _FLOATS:
            setattr(self, name, np.append(getattr(self, name), 0.0))
        for name in _INTS:
            setattr(self, name, np.append(getattr(self, name), -1 if name.startswith(("last", "first")) else 0))
        self.first_seen[-1] = t
        return len(self) - 1

    def update(self, positions, kinds, scores, itm, t: int, view: View | None = None) -> None:
        """Fold one frame's detections in (module docstring, "fused tracks").

        ``positions (K, 2)``, ``kinds (K,)`` (:func:`evidence_kind` of each label),
        ``scores (K,)``, ``itm (K,)``; ``view`` (None: nothing counts as in view) decides
        which tracks were looked at. Order: every existing track decays by ``decay``; target
        detections, highest score first, fuse or found tracks (the first of a frame on a
        track counts: hit, ITM, boost; later ones only move it); look-alike detections cut
        the nearest track within ``radius`` once per frame; finally existing tracks that
        were in view and got no detection decay by ``miss_decay``.
        """
        cfg = self.config
        self.snapshot_revision += 1
        pos = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
        kinds = np.asarray(kinds, dtype=np.int64).reshape(-1)
        scores = np.asarray(scores, dtype=np.float64).reshape(-1)
        itm = np.asarray(itm, dtype=np.float64).reshape(-1)
        n0 = len(self)
        looked = in_view(self.xy, view, cfg.view_range, cfg.view_margin_deg, cfg.occlusion_margin) \
            if view is not None and n0 else np.zeros(n0, dtype=bool)
        self.conf = decay_confidence(self.conf, np.zeros(n0, dtype=bool), cfg.decay, 1.0)
        usable = scores >= cfg.min_score
        for k in sorted(np.nonzero(usable & (kinds == TARGET))[0], key=lambda k: -scores[k]):
            i = associate(self.xy, pos[k], cfg.radius)
            if i < 0:
                i = self._add(pos[k], t)
            w = self.weight[i]
            self.xy[i] = (self.xy[i] * w + pos[k] * scores[k]) / (w + scores[k]) if w + scores[k] > 0 else pos[k]
            self.weight[i] = w + scores[k]
            if self.last_hit[i] != t:
                self.hits[i] += 1
                self.itm_sum[i] += itm[k]
                self.conf[i] = boost_confidence(self.conf[i], scores[k], itm[k], cfg.itm_threshold)
                self.last_hit[i] = t
            self.last_seen[i] = t
        cut = set()
        for k in sorted(np.nonzero(usable & (kinds == CONFLICT))[0], key=lambda k: -scores[k]):
            i = associate(self.xy, pos[k], cfg.radius)
            if i < 0 or i in cut:
                continue
            cut.add(i)
            self.conflicts[i] += 1
            self.conf[i] = conflict_confidence(self.conf[i], scores[k], cfg.conflict_weight)
            self.last_seen[i] = t
        missed = np.zeros(len(self), dtype=bool)
        missed[:n0] = looked & (self.last_seen[:n0] != t)
        self.conf = decay_confidence(self.conf, missed, 1.0, cfg.miss_decay)

    def reject(self, i: int) -> None:
        """Reject track ``i`` for the episode: never a goal again; drop it if committed."""
        self.snapshot_revision += 1
        self.rejected[i] = 1
        if self.committed == i:
            self.commit(-1)

    def commit(self, i: int) -> None:
        """Make ``i`` the goal (-1: none); a new goal forgets the approach point and the look."""
        if i == self.committed:
            return
        self.snapshot_revision += 1
        self.committed = int(i)
        self.dock = self.dock_ref = None
        self.look_track, self.look_start, self.look_frames, self.look_step = -1, -1, 0, -1

    def set_dock(self, xy) -> None:
        """The committed goal's approach point (None: none), chosen for its current position."""
        self.snapshot_revision += 1
        self.dock = None if xy is None else np.asarray(xy, dtype=np.float64)[:2].copy()
        self.dock_ref = None if xy is None or self.committed < 0 else self.xy[self.committed].copy()

    def snapshot(self, k: int = 5) -> dict[str, Any]:
        """A small table for tick snapshots: the ``k`` most confident tracks and the goal."""
        cols = ["id", "x", "y", "conf", "hits", "conflicts", "itm", "rejected"]
        itm = self.itm_mean
        rows = [[int(i), round(float(self.xy[i, 0]), 3), round(float(self.xy[i, 1]), 3),
                 round(float(self.conf[i]), 3), int(self.hits[i]), int(self.conflicts[i]),
                 round(float(itm[i]), 3), int(self.rejected[i])]
                for i in np.argsort(-self.conf, kind="stable")[:k]]
        return {"size": len(self), "columns": cols, "rows": rows, "committed": self.committed,
                "look_frames": self.look_frames}

    def __repr__(self) -> str:
        return f"TrackStore({len(self)} tracks, committed {self.committed})"


# -- the goal, the stop, the arrival -------------------------------------------------------

def choose_goal(conf, hits, rejected, committed: int, tau_conf: float, min_frames: int,
                keep_conf: float, switch_margin: float) -> int:
    """The goal track (module docstring, "the goal"), or -1.

    Eligible: not rejected, ``conf >= tau_conf`` and ``hits >= min_frames``; the best is
    the most confident. The ``committed`` track (if not rejected and ``conf >= keep_conf``)
    stays the goal unless the best beats it by more than ``switch_margin``.

    >>> choose_goal(np.array([0.9, 0.6]), np.array([3, 3]), np.array([0, 0]), 1, 0.5, 2, 0.25, 0.2)
    0
    >>> choose_goal(np.array([0.7, 0.6]), np.array([3, 3]), np.array([0, 0]), 1, 0.5, 2, 0.25, 0.2)
    1
    """
    conf = np.asarray(conf, dtype=np.float64)
    if not len(conf):
        return -1
    alive = np.asarray(rejected) == 0
    ok = alive & (conf >= tau_conf) & (np.asarray(hits) >= min_frames)
    best = int(np.argmax(np.where(ok, conf, -np.inf))) if ok.any() else -1
    if 0 <= committed < len(conf) and alive[committed] and conf[committed] >= keep_conf:
        if best < 0 or conf[best] <= conf[committed] + switch_margin:
            return committed
    return best


def stop_rule(hits: int, conflicts: int, itm_mean: float, within: bool, redetected: bool,
              n_frames: int, itm_threshold: float) -> bool:
    """STOP is allowed (module docstring, "the stop rule").

    >>> stop_rule(4, 1, 0.25, True, True, 4, 0.2), stop_rule(4, 4, 0.25, True, True, 4, 0.2)
    (True, False)
    """
    return bool(within and redetected and hits >= n_frames and hits > conflicts
                and itm_mean >= itm_threshold)


#: What :func:`arrival_step` decides: not at the goal yet, STOP, keep looking, or reject.
GO, STOP_HERE, LOOK, REJECT = "go", "stop", "look", "reject"


def arrival_step(store: TrackStore, t: int, distance: float, r_stop: float, arrive_radius: float,
                 look_steps: int, n_frames: int, itm_threshold: float) -> str:
    """Re-detection on arrival for the committed goal at step ``t`` (module docstring).

    ``distance``: the agent's planner distance to the goal's approach point. Arrival starts
    the first step it is within ``arrive_radius`` (``look_start = t``): from then on a
    target frame on the track is a *re-detection* - on the final approach, where the object
    is near and in front, or at the goal (the approach point of a large object may be too
    close for the depth camera to place anything). Each step within ``r_stop`` (the success
    distance) counts one look frame (once per step). :data:`STOP_HERE` when
    :func:`stop_rule` holds; :data:`REJECT` (and the track is rejected) after
    ``look_steps`` look frames without; :data:`LOOK` meanwhile; :data:`GO` when not at the
    goal (or no goal).
    """
    i = store.committed
    if i < 0 or not distance <= max(arrive_radius, r_stop):
        return GO
    if store.look_track != i:
        store.look_track, store.look_start, store.look_frames, store.look_step = i, t, 0, -1
        store.snapshot_revision += 1
    if not distance <= r_stop:
        return GO
    if store.look_step != t:
        store.look_frames += 1
        store.look_step = t
        store.snapshot_revision += 1
    redetected = int(store.last_hit[i]) >= store.look_start
    if stop_rule(int(store.hits[i]), int(store.conflicts[i]), float(store.itm_mean[i]), True,
                 redetected, n_frames, itm_threshold):
        return STOP_HERE
    if store.look_frames >= look_steps:
        store.reject(i)
        return REJECT
    return LOOK


def settle_goal(store: TrackStore, tau_conf: float, min_frames: int, keep_conf: float,
                switch_margin: float) -> int:
    """Choose the goal (:func:`choose_goal`) and commit to it; returns it (-1: none).

    A goal given up *while the agent looks at it at its approach point* (its confidence
    fell below ``keep_conf``, or another track now beats it - seen as a look-alike, or not
    seen, from up close) is rejected, not merely dropped: otherwise it could become the
    goal again as soon as it is seen as the target from afar. One given up on the way
    (before the first look frame) is only dropped: a few unlucky frames on the approach
    must not lose the target for the episode.
    """
    i = store.committed
    choice = choose_goal(store.conf, store.hits, store.rejected, i, tau_conf, min_frames,
                         keep_conf, switch_margin)
    if choice != i and i >= 0 and store.look_track == i and store.look_frames > 0:
        store.reject(i)
        choice = choose_goal(store.conf, store.hits, store.rejected, -1, tau_conf, min_frames,
                             keep_conf, switch_margin)
    store.commit(choice)
    return choice


def needs_new_dock(store: TrackStore, dock_distance: float, refresh: float) -> bool:
    """Choose a new approach point: none yet, unreachable (``dock_distance`` inf), or the
    goal moved more than ``refresh`` since it was chosen - but never during the look."""
    if store.committed < 0:
        return False
    if store.look_track == store.committed and store.look_frames > 0 and store.dock is not None:
        return False
    if store.dock is None or store.dock_ref is None or not math.isfinite(dock_distance):
        return True
    return float(np.hypot(*(store.xy[store.committed] - store.dock_ref))) > refresh
