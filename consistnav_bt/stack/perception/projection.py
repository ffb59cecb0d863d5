"""From pixels and depth to the world: back-projection and a detection's world position.

Conventions (shared with the pybullet camera, :class:`consistnav_bt.interfaces.CameraSpec`):
the camera sits ``camera.height_m`` above the floor at the agent's ``(x, y)``, level, looking
along the heading ``theta``. Pixel ``(u, v)`` (column, row; row 0 at the top) with linear
depth ``z`` (metres along the optical axis) is, in the agent frame,

``along = z``, ``right = (u - cx) / fx * z``, ``height = camera.height_m - (v - cy) / fy * z``

and in the world frame ``p = (x, y) + along * (cos theta, sin theta) + right * (sin theta,
-cos theta)``. Invalid depth is NaN (or non-finite, or outside ``[depth_min, depth_max]``)
and never produces a point.

A detection's position is the object's estimated *centre* (inside the furniture, as the
executive's candidate position mu is), estimated robustly from the visible surface: the
centre of the rectangle whose boundary best fits the visible points' horizontal footprint,
in the camera's horizontal frame; when only a front face is visible the rectangle is thin,
and its hidden depth is taken as the visible width capped at ``hidden_depth_cap`` (objects
are about as deep as they are wide, and rarely deeper than 0.9 m seen from the front), see
:func:`estimate_center`; the hidden depth is also capped by the gap to the surface right
behind the object (:func:`background_gap`), so a picture on a wall or a TV against it is
not pushed into the wall. Pixels on the floor (height below
``floor_eps``) and pixels far behind the median depth (a mask bleeding onto the wall behind)
are dropped first.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from consistnav_bt.interfaces import CameraSpec


def valid_depth(depth: np.ndarray, camera: CameraSpec) -> np.ndarray:
    """``bool[H, W]``: finite depth inside the camera's range."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth >= camera.depth_min) & (depth <= camera.depth_max)


def pixel_rays(camera: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """Per-column lateral slope ``(u - cx) / fx`` (W,) and per-row vertical slope ``(v - cy) / fy`` (H,)."""
    u = (np.arange(camera.width) - camera.cx) / camera.fx
    v = (np.arange(camera.height) - camera.cy) / camera.fy
    return u, v


def camera_frame(depth: np.ndarray, camera: CameraSpec, rows: np.ndarray, cols: np.ndarray):
    """Agent-frame ``(along, right, height)`` of the pixels ``(rows, cols)`` with their depth."""
    su, sv = pixel_rays(camera)
    z = depth[rows, cols].astype(np.float64)
    return z, su[cols] * z, camera.height_m - sv[rows] * z


def to_world(along: np.ndarray, right: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """World ``(N, 2)`` of agent-frame ``along``/``right`` coordinates at ``pose``."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    return np.stack([x + along * c + right * s, y + along * s - right * c], axis=-1)


def footprint_rectangle(pts: np.ndarray, step_deg: float = 3.0):
    """The rectangle whose boundary best fits the horizontal points ``pts (N, 2)``.

    The visible surface of a box-like object lies on (at most two) faces of its footprint,
    i.e. on the footprint rectangle's boundary. For orientations ``0..90`` degrees in
    ``step_deg`` steps, the points are rotated, bounded by their axis-aligned box, and the
    mean distance of each point to the box's nearest edge is the cost; the best orientation
    gives ``(center (2,), axes (2, 2) rows, extents (2,))``. (A minimum-area rectangle would
    tie between the true footprint and a diagonal one for an L of two equal faces.)
    """
    ang = np.deg2rad(np.arange(0.0, 90.0, step_deg))
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    u = pts[None, :, 0] * c + pts[None, :, 1] * s
    v = -pts[None, :, 0] * s + pts[None, :, 1] * c
    u0, u1 = u.min(axis=1, keepdims=True), u.max(axis=1, keepdims=True)
    v0, v1 = v.min(axis=1, keepdims=True), v.max(axis=1, keepdims=True)
    edge = np.minimum(np.minimum(u - u0, u1 - u), np.minimum(v - v0, v1 - v))
    k = int(np.argmin(edge.mean(axis=1)))
    axes = np.array([[c[k, 0], s[k, 0]], [-s[k, 0], c[k, 0]]])
    mid = np.array([(u0[k, 0] + u1[k, 0]) / 2.0, (v0[k, 0] + v1[k, 0]) / 2.0])
    return mid @ axes, axes, np.array([u1[k, 0] - u0[k, 0], v1[k, 0] - v0[k, 0]])


def estimate_center(along: np.ndarray, right: np.ndarray,
                    hidden_depth_cap: float = 0.9) -> tuple[float, float] | None:
    """The object's centre ``(along, right)`` from its visible points (module docstring).

    The centre of :func:`footprint_rectangle`: two visible faces (an L) span the whole
    footprint, and a face's horizontal extent does not depend on how much of its height the
    image cuts off. When the rectangle is thin (only a front face or the front arc of a
    round object is visible: thinner than 0.65 of its length), its thin side is extended *away from the camera* to
    ``min(length, hidden_depth_cap)``.
    """
    if along.size < 3:
        return None
    pts = np.stack([along, right], axis=1).astype(np.float64)
    center, axes, extents = footprint_rectangle(pts)
    thin = int(np.argmin(extents))
    length = extents[1 - thin]
    if extents[thin] < 0.65 * length:
        depth = max(extents[thin], min(length, hidden_depth_cap))
        away = axes[thin] if axes[thin] @ center >= 0 else -axes[thin]
        center = center + away * (depth - extents[thin]) / 2.0
    return float(center[0]), float(center[1])


def project_mask(depth: np.ndarray, mask: np.ndarray, camera: CameraSpec, pose: np.ndarray,
                 min_points: int = 8, hidden_depth_cap: float = 0.9,
                 max_points: int = 1200, floor_eps: float = 0.05,
                 box: tuple[int, int, int, int] | None = None) -> tuple[np.ndarray, float] | None:
    """World ``(x, y)`` of the object under ``mask`` and its horizontal range from the camera.

    ``mask`` is either the frame's ``bool[H, W]`` or, with ``box = (x0, y0, x1, y1)``, the
    box's own ``bool[y1 - y0, x1 - x0]``; with a box only the box's pixels are read, so a
    detection costs what its box covers, not what the frame does.
    Only pixels with valid depth count; if fewer than ``min_points`` remain, None (the
    detection cannot be placed). At most about ``max_points`` pixels are used (an even
    lattice over the box), which keeps large masks at 640x480 cheap without changing the
    estimate noticeably (``tests/test_perception.py`` bounds the change).
    Pixels farther than 0.75 m behind the median depth are dropped first (a box or a
    segmentation edge often catches the wall behind an object), and so are floor pixels.
    """
    local, r0, c0 = _box_view(depth.shape, mask, box)
    if local is None:
        return None
    h, w = local.shape
    step = max(1, int(math.ceil(math.sqrt(local.sum() / max_points)))) if local.size > max_points else 1
    sub = local[::step, ::step] & valid_depth(depth[r0:r0 + h:step, c0:c0 + w:step], camera)
    rows, cols = np.nonzero(sub)
    if rows.size < min_points and step > 1:  # a thin object the lattice missed: read every pixel
        step = 1
        rows, cols = np.nonzero(local & valid_depth(depth[r0:r0 + h, c0:c0 + w], camera))
    if rows.size < min_points:
        return None
    rows, cols = rows * step + r0, cols * step + c0
    along, right, height = camera_frame(depth, camera, rows, cols)
    keep = (along <= np.median(along) + 0.75) & (height > floor_eps)
    if keep.sum() < 3:
        return None
    gap = background_gap(depth, local, camera, float(along[keep].min()), floor_eps, offset=(r0, c0))
    cap = min(hidden_depth_cap, gap)
    center = estimate_center(along[keep], right[keep], cap)
    if center is None:
        return None
    a, r = center
    xy = to_world(np.array([a]), np.array([r]), pose)[0]
    return xy, float(math.hypot(a, r))


def _box_view(shape: tuple[int, int], mask: np.ndarray, box) -> tuple[np.ndarray | None, int, int]:
    """The mask as ``(local mask, row offset, col offset)`` over its box (None if empty)."""
    h, w = shape
    if box is not None:
        x0, y0, x1, y1 = (int(v) for v in box)
        x0, y0, x1, y1 = max(0, x0), max(0, y0), min(w, x1), min(h, y1)
        if x1 <= x0 or y1 <= y0:
            return None, 0, 0
        if mask.shape == (h, w):
            return mask[y0:y1, x0:x1], y0, x0
        if mask.shape == (int(box[3]) - int(box[1]), int(box[2]) - int(box[0])):
            return mask[y0 - int(box[1]):y1 - int(box[1]), x0 - int(box[0]):x1 - int(box[0])], y0, x0
        return None, 0, 0
    if mask.shape != (h, w):
        return None, 0, 0
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return None, 0, 0
    r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    return mask[r0:r1, c0:c1], int(r0), int(c0)


def background_gap(depth: np.ndarray, mask: np.ndarray, camera: CameraSpec, near: float,
                   floor_eps: float = 0.05, ring_px: int = 4,
                   offset: tuple[int, int] = (0, 0)) -> float:
    """How far behind the object's near surface ``near`` the surface around its mask lies.

    The median along-axis depth of a ``ring_px`` ring of valid, non-floor pixels around
    the mask, minus ``near`` (inf if the ring has fewer than 10 such pixels). An object
    cannot extend behind the surface right behind it: a picture on a wall has a gap of a
    few centimetres, a TV against a wall its own depth, a chair in the open several metres.
    ``mask`` may be a crop of the frame whose top-left pixel is ``offset`` (row, col).
    """
    if not mask.any():
        return math.inf
    h, w = depth.shape
    mh, mw = mask.shape
    oy, ox = offset
    r0, r1 = max(0, oy - ring_px), min(h, oy + mh + ring_px)
    c0, c1 = max(0, ox - ring_px), min(w, ox + mw + ring_px)
    crop = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
    crop[oy - r0:oy - r0 + mh, ox - c0:ox - c0 + mw] = mask
    kernel = np.ones((2 * ring_px + 1, 2 * ring_px + 1), np.uint8)
    ring = cv2.dilate(crop, kernel).astype(bool) & ~crop.astype(bool)
    ring &= valid_depth(depth[r0:r1, c0:c1], camera)
    rr, cc = np.nonzero(ring)
    if rr.size < 10:
        return math.inf
    along, _, height = camera_frame(depth, camera, rr + r0, cc + c0)
    behind = along[(height > floor_eps) & (along > near)]
    if behind.size < 10:
        return math.inf
    return float(np.median(behind) - near)


def box_mask(shape: tuple[int, int], box: tuple[int, int, int, int]) -> np.ndarray:
    """``bool[H, W]`` that is True inside the ``(x0, y0, x1, y1)`` box (inclusive-exclusive)."""
    m = np.zeros(shape, dtype=bool)
    x0, y0, x1, y1 = box
    m[max(0, y0):max(0, y1), max(0, x0):max(0, x1)] = True
    return m
