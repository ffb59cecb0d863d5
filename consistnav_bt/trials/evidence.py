"""What the failure-cause rules need, gathered tick by tick from the blackboard and the truth.

The :class:`EvidenceTracker` is an ``on_tick(step, store)`` hook of
:func:`consistnav_bt.engine.loop.run_episode`. At every tick it looks at

- ``/obs/seg`` (ground-truth segmentation): was a true target instance visible, i.e. did it
  cover at least ``visible_min_pixels`` pixels?
- ``/perception/detections``: did a target-category detection land on a true instance
  (``Detection.instance_id`` is kept for evaluation) or on something else? A detector that
  cannot know the instance (the learned one: ``instance_id`` -1 on every detection) is
  judged by the segmentation under its mask (:func:`instance_under`): the instance covering
  at least half of the mask's pixels, if any;
- what the executive pursued: in a committed state (Q_commit) with an active candidate
  ``/exec/active``, that candidate's position mu in ``/memory/pcm``; otherwise the
  ``/plan/subgoal`` while ``/plan/subgoal_kind`` is one of :data:`PURSUIT_KINDS` (approach,
  verify, dock; how a tree without the memory, like the non-executive baseline, shows a
  pursuit). The point is matched to the nearest object whose footprint lies within
  ``match_radius`` of it (mu is inside the object; a docking point sits beside it);
- ``/exec/state``: steps per executive state,

and at the end, :meth:`EvidenceTracker.finish` adds the object nearest to the final position
(within ``object_radius`` of its footprint) and the frontiers left. The result is the
record's ``evidence`` (field meanings in :mod:`consistnav_bt.trials.record`).

Objects are anything with ``instance_id``, ``category``, ``center`` (x, y), ``size``
(width, depth, height) and ``yaw``: the scene spec's objects.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any, Iterable

import numpy as np

from consistnav_bt.algo.states import Q_COMMIT

#: Subgoal kinds that mean "pursuing a candidate" (``/plan/subgoal_kind``).
PURSUIT_KINDS: frozenset[str] = frozenset({"approach", "verify", "dock"})


def footprint_distance(obj: Any, xy: np.ndarray) -> float:
    """Distance from ``xy`` to an object's footprint rectangle (0 inside it).

    The footprint spans ``depth`` along the object's facing direction ``yaw`` and
    ``width`` across it (the scene spec's object frame).
    """
    cx, cy = float(obj.center[0]), float(obj.center[1])
    width, depth = float(obj.size[0]), float(obj.size[1])
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    dx, dy = float(xy[0]) - cx, float(xy[1]) - cy
    u = c * dx + s * dy          # along the facing direction
    v = -s * dx + c * dy         # across it
    eu = max(abs(u) - depth / 2.0, 0.0)
    ev = max(abs(v) - width / 2.0, 0.0)
    return math.hypot(eu, ev)


def instance_under(det: Any, seg: np.ndarray | None, min_share: float = 0.5) -> int:
    """The true instance behind a detection: its ``instance_id`` when the detector set one,
    else the segmentation id covering at least ``min_share`` of the detection's mask (box-local
    or full-frame; the whole box without one); -1 when none does (a false positive)."""
    iid = int(getattr(det, "instance_id", -1))
    if iid >= 0 or seg is None:
        return iid
    x0, y0, x1, y1 = (int(v) for v in det.box)
    region = seg[max(y0, 0):max(y1, 0), max(x0, 0):max(x1, 0)]
    mask = getattr(det, "mask", None)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool)
        if mask.shape == seg.shape:
            mask = mask[max(y0, 0):max(y1, 0), max(x0, 0):max(x1, 0)]
        if mask.shape != region.shape:
            return -1
        region = region[mask]
    ids = np.asarray(region, dtype=np.int64).ravel()
    if ids.size == 0:
        return -1
    counts = np.bincount(np.clip(ids, -1, None) + 1)
    counts[0] = 0                                    # -1: no object there
    best = int(np.argmax(counts))
    return best - 1 if counts[best] >= min_share * ids.size else -1


def nearest_object(objects: Iterable[Any], xy: np.ndarray, radius: float) -> tuple[Any, float] | None:
    """The object whose footprint is nearest ``xy``, if within ``radius``; else None."""
    best, best_d = None, float("inf")
    for obj in objects:
        d = footprint_distance(obj, xy)
        if d < best_d:
            best, best_d = obj, d
    if best is None or best_d > radius:
        return None
    return best, best_d


class EvidenceTracker:
    """Collects an episode's evidence (see the module docstring).

    Args:
        objects: the scene's objects.
        target: the target category.
        target_ids: instance ids of the true target instances.
        visible_min_pixels: segmentation pixels a target instance must cover to count as
            visible in a frame (200 of 320x240 = 0.26% of the image: a chair at ~4 m).
        match_radius: how far a pursued subgoal may be from an object's footprint to count
            as pursuing that object (a docking point is 0.5-0.85 m from it).
        object_radius: how far the final position may be from an object's footprint for
            the stop to count as "on" it.
    """

    def __init__(self, objects: Iterable[Any], target: str, target_ids: Iterable[int],
                 visible_min_pixels: int = 200, match_radius: float = 1.0,
                 object_radius: float = 1.0):
        self.objects = list(objects)
        self.target = target
        self.target_ids = np.array(sorted(int(i) for i in target_ids), dtype=np.int64)
        self._target_set = set(int(i) for i in self.target_ids)
        self.visible_min_pixels = visible_min_pixels
        self.match_radius = match_radius
        self.object_radius = object_radius
        self.visible_frames = 0
        self.detected_frames = 0
        self.false_frames = 0
        self.committed_true_steps = 0
        self.committed_false_steps = 0
        self.abandoned_true = False
        self.state_steps: Counter = Counter()
        self.pursued: list[int | None] = []  # instance pursued at each step (-1: nothing known)
        self.true_rejections: list[dict] = []
        self._last: tuple[str | None, int] = (None, -1)   # the previous tick's state, active

    # -- per tick ------------------------------------------------------------------------
    def target_visible(self, seg: np.ndarray | None) -> bool:
        """A true target instance covers at least ``visible_min_pixels`` of ``seg``."""
        if seg is None or self.target_ids.size == 0:
            return False
        counts = np.bincount(np.clip(seg.ravel(), -1, None) + 1)
        ids = self.target_ids + 1
        ids = ids[ids < counts.size]
        return bool(ids.size) and int(counts[ids].max()) >= self.visible_min_pixels

    def pursued_point(self, store: dict) -> np.ndarray | None:
        """Where the executive's pursuit points this tick (see the module docstring)."""
        active = store.get("/exec/active", -1)
        pcm = store.get("/memory/pcm")
        if (store.get("/exec/state") in Q_COMMIT and active is not None and active >= 0
                and pcm is not None and active < len(pcm)):
            return np.asarray(pcm.mu[active], dtype=float)
        subgoal = store.get("/plan/subgoal")
        if store.get("/plan/subgoal_kind") in PURSUIT_KINDS and subgoal is not None:
            return np.asarray(subgoal, dtype=float)
        return None

    def pursued_instance(self, store: dict) -> int | None:
        """The instance id the executive pursues this tick, -1 for no object there, None if
        not pursuing."""
        point = self.pursued_point(store)
        if point is None:
            return None
        hit = nearest_object(self.objects, point, self.match_radius)
        return int(hit[0].instance_id) if hit else -1

    def on_tick(self, step: int, store: dict) -> None:
        """The :func:`~consistnav_bt.engine.loop.run_episode` hook."""
        seg = store.get("/obs/seg")
        if self.target_visible(seg):
            self.visible_frames += 1
        true_hit = false_hit = False
        for det in store.get("/perception/detections") or ():
            if getattr(det, "category", None) != self.target:
                continue
            if instance_under(det, seg) in self._target_set:
                true_hit = True
            else:
                false_hit = True
        self.detected_frames += true_hit
        self.false_frames += false_hit
        pursued = self.pursued_instance(store)
        if pursued is not None and pursued in self._target_set:
            self.committed_true_steps += 1
        else:
            if pursued is not None:
                self.committed_false_steps += 1
            if self.committed_true_steps:
                self.abandoned_true = True
        state = store.get("/exec/state")
        self._note_rejection(step, state, store)
        self.pursued.append(pursued)
        self.state_steps[str(state)] += 1
        active = store.get("/exec/active")
        self._last = (state, -1 if active is None else int(active))

    def _note_rejection(self, step: int, state: str | None, store: dict) -> None:
        """A committed state left for FAILOVER this tick while the step before pursued a
        true target: the executive gave up the target. Keeps the transition's reason and the
        candidate's evidence as the memory holds it now (``true_rejections``)."""
        before, active = self._last
        if not (before in Q_COMMIT and state == "FAILOVER" and self.pursued
                and self.pursued[-1] in self._target_set):
            return
        transitions = store.get("/exec/transitions") or []
        entry: dict[str, Any] = {"step": int(step), "from": before,
                                 "reason": transitions[-1].get("reason") if transitions else None}
        pcm = store.get("/memory/pcm")
        if pcm is not None and 0 <= active < len(pcm):
            row = pcm.row(active)
            entry.update({k: round(float(row[k]), 4) if isinstance(row[k], float) else row[k]
                          for k in ("m_plus", "m_minus", "c_hat", "iota_bar")})
        self.true_rejections.append(entry)

    # -- at the end ----------------------------------------------------------------------
    def stop_nearest(self, final_xy: np.ndarray) -> dict | None:
        """The object nearest the final position within ``object_radius``, as a dict."""
        hit = nearest_object(self.objects, final_xy, self.object_radius)
        if hit is None:
            return None
        obj, d = hit
        return {"instance_id": int(obj.instance_id), "category": str(obj.category),
                "distance": round(float(d), 4),
                "is_target": int(obj.instance_id) in self._target_set}

    def finish(self, final_xy: np.ndarray, frontiers_remaining: int | None) -> dict:
        """The record's ``evidence``."""
        return {
            "target_visible_frames": self.visible_frames,
            "target_detected_frames": self.detected_frames,
            "false_detection_frames": self.false_frames,
            "committed_true": self.committed_true_steps > 0,
            "committed_true_steps": self.committed_true_steps,
            "committed_false_steps": self.committed_false_steps,
            "abandoned_true": self.abandoned_true,
            "true_rejections": list(self.true_rejections),
            "stop_nearest": self.stop_nearest(final_xy),
            "frontiers_remaining": frontiers_remaining,
        }


def candidate_stats(pcm: Any, objects: Iterable[Any], target_ids: Iterable[int], active: int,
                    match_radius: float = 1.0) -> dict:
    """The record's ``candidates``: memory size, candidates on a true target instance (mu
    within ``match_radius`` of its footprint) and the rest, failed ones, the best
    confidence c_hat, and the active candidate id. Empty counts without a memory."""
    if pcm is None or len(pcm) == 0:
        return {"count": 0, "true_target": 0, "false": 0, "failed": 0,
                "max_confidence": None, "active": int(active if active is not None else -1)}
    objects = list(objects)
    targets = set(int(i) for i in target_ids)
    true = 0
    for xy in np.asarray(pcm.mu, dtype=float):
        hit = nearest_object(objects, xy, match_radius)
        true += bool(hit) and int(hit[0].instance_id) in targets
    n = len(pcm)
    return {"count": n, "true_target": int(true), "false": int(n - true),
            "failed": int(np.count_nonzero(np.asarray(pcm.f) > 0)),
            "max_confidence": round(float(np.max(pcm.c_hat)), 4),
            "active": int(active if active is not None else -1)}
