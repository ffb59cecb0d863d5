"""Exact 2D geometry of footprints: oriented boxes, and the distances the agent is checked with.

Everything that blocks the agent (a wall, a piece of furniture, the edge of the scene) is an
oriented rectangle in the floor plane, a :class:`Box2D`. The agent is a disc of radius
``r``; a FORWARD step sweeps that disc along a segment, so the move is legal exactly when
the *segment* stays farther than ``r`` from every box. :func:`segment_boxes_distance`
computes that distance exactly (no sampling along the segment, so no step can tunnel
through a thin wall whatever its angle), vectorised over all boxes of a scene.

The ground-truth grid (:mod:`consistnav_bt.sim.grid`) uses :func:`points_boxes_distance`
with the same radius, so a cell the grid calls free is a pose the world accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box2D:
    """An oriented rectangle: ``center`` (x, y), ``half`` extents along its own axes, ``yaw``.

    The box's own x axis points along ``(cos yaw, sin yaw)``.
    """

    center: tuple[float, float]
    half: tuple[float, float]
    yaw: float = 0.0

    def corners(self) -> np.ndarray:
        """The four corners ``(4, 2)``, counter-clockwise."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.half
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + np.asarray(self.center)

    def aabb(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds ``(x0, y0, x1, y1)``."""
        k = self.corners()
        return float(k[:, 0].min()), float(k[:, 1].min()), float(k[:, 0].max()), float(k[:, 1].max())


class BoxSet:
    """Many boxes packed in arrays, for vectorised distance queries."""

    def __init__(self, boxes: list[Box2D]):
        self.boxes = list(boxes)
        n = len(self.boxes)
        self.center = np.array([b.center for b in self.boxes], dtype=float).reshape(n, 2)
        self.half = np.array([b.half for b in self.boxes], dtype=float).reshape(n, 2)
        yaw = np.array([b.yaw for b in self.boxes], dtype=float)
        self.cos = np.cos(yaw)
        self.sin = np.sin(yaw)

    def __len__(self) -> int:
        return len(self.boxes)

    def to_local(self, xy: np.ndarray) -> np.ndarray:
        """Points ``(..., 2)`` in every box's frame: ``(M, ..., 2)``."""
        xy = np.asarray(xy, dtype=float)
        shape = (len(self),) + (1,) * (xy.ndim - 1)
        dx = xy[..., 0][None] - self.center[:, 0].reshape(shape)
        dy = xy[..., 1][None] - self.center[:, 1].reshape(shape)
        c = self.cos.reshape(shape)
        s = self.sin.reshape(shape)
        return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def _point_aabb_distance(local: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Distance from local points ``(M, ..., 2)`` to boxes ``[-h, h]``; 0 inside."""
    q = np.maximum(np.abs(local) - half, 0.0)
    return np.hypot(q[..., 0], q[..., 1])


def points_boxes_distance(xy: np.ndarray, boxes: BoxSet) -> np.ndarray:
    """Distance from each point ``(..., 2)`` to the nearest box (0 inside one); ``inf`` if none."""
    xy = np.asarray(xy, dtype=float)
    if len(boxes) == 0:
        return np.full(xy.shape[:-1], np.inf)
    local = boxes.to_local(xy)
    half = boxes.half.reshape((len(boxes),) + (1,) * (xy.ndim - 1) + (2,))
    return _point_aabb_distance(local, half).min(axis=0)


def _segments_hit_aabbs(p0: np.ndarray, p1: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Liang-Barsky: does local segment ``p0 -> p1`` (``(M, 2)`` each) touch box ``[-h, h]``?"""
    d = p1 - p0
    tmin = np.zeros(len(p0))
    tmax = np.ones(len(p0))
    hit = np.ones(len(p0), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in (0, 1):
            flat = np.abs(d[:, k]) < 1e-12
            hit &= ~(flat & (np.abs(p0[:, k]) > half[:, k]))
            t1 = (-half[:, k] - p0[:, k]) / d[:, k]
            t2 = (half[:, k] - p0[:, k]) / d[:, k]
            lo = np.where(flat, -np.inf, np.minimum(t1, t2))
            hi = np.where(flat, np.inf, np.maximum(t1, t2))
            tmin = np.maximum(tmin, lo)
            tmax = np.minimum(tmax, hi)
    return hit & (tmin <= tmax)


def _points_segments_distance(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``(M, K, 2)`` to segments ``a -> b`` (``(M, 2)`` each)."""
    ab = (b - a)[:, None, :]
    ap = pts - a[:, None, :]
    denom = np.maximum((ab * ab).sum(-1), 1e-18)
    t = np.clip((ap * ab).sum(-1) / denom, 0.0, 1.0)
    closest = a[:, None, :] + t[..., None] * ab
    return np.hypot(*(pts - closest).transpose(2, 0, 1))


def segment_boxes_distances(p0, p1, boxes: BoxSet) -> np.ndarray:
    """Exact distance from segment ``p0 -> p1`` to every box, ``(M,)``; 0 where they touch."""
    if len(boxes) == 0:
        return np.zeros(0)
    a = boxes.to_local(np.asarray(p0, dtype=float))
    b = boxes.to_local(np.asarray(p1, dtype=float))
    h = boxes.half
    hit = _segments_hit_aabbs(a, b, h)
    d_ends = np.minimum(_point_aabb_distance(a, h), _point_aabb_distance(b, h))
    signs = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    corners = signs[None, :, :] * h[:, None, :]
    d_corners = _points_segments_distance(corners, a, b).min(axis=1)
    return np.where(hit, 0.0, np.minimum(d_ends, d_corners))


def segment_boxes_distance(p0, p1, boxes: BoxSet) -> float:
    """Exact distance from segment ``p0 -> p1`` to the nearest box; ``inf`` if there are none."""
    if len(boxes) == 0:
        return math.inf
    return float(segment_boxes_distances(p0, p1, boxes).min())


def boxes_overlap_depth(a: Box2D, b: Box2D) -> float:
    """How deep two boxes interpenetrate (separating-axis theorem); <= 0 when apart."""
    ka, kb = a.corners(), b.corners()
    depth = math.inf
    for yaw in (a.yaw, a.yaw + math.pi / 2, b.yaw, b.yaw + math.pi / 2):
        axis = np.array([math.cos(yaw), math.sin(yaw)])
        pa, pb = ka @ axis, kb @ axis
        overlap = min(pa.max(), pb.max()) - max(pa.min(), pb.min())
        depth = min(depth, overlap)
    return float(depth)


def segments_blocked(p0: np.ndarray, p1: np.ndarray, boxes: BoxSet) -> np.ndarray:
    """For ``N`` segments ``p0[k] -> p1[k]`` (``(N, 2)`` each): does any box touch it? ``(N,)`` bool.

    The line-of-sight test of view points: vectorised over segments and boxes at once.
    """
    p0 = np.asarray(p0, dtype=float).reshape(-1, 2)
    p1 = np.asarray(p1, dtype=float).reshape(-1, 2)
    n, m = len(p0), len(boxes)
    if m == 0 or n == 0:
        return np.zeros(n, dtype=bool)
    a = boxes.to_local(p0).reshape(m * n, 2)
    b = boxes.to_local(p1).reshape(m * n, 2)
    half = np.repeat(boxes.half, n, axis=0)
    return _segments_hit_aabbs(a, b, half).reshape(m, n).any(axis=0)
