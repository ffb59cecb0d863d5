"""A tiny exact pinhole renderer of boxes on a floor, for the stack's tests (no pybullet).

Each box is ``(instance_id, center (x, y), size (sx, sy, sz), yaw)`` standing on the floor;
``instance_id = -1`` is structure (walls). Depth is linear along the optical axis, NaN
outside the camera's range, like the pybullet world's.
"""

from __future__ import annotations

import math

import numpy as np

from consistnav_bt.interfaces import CameraSpec, Observation
from consistnav_bt.stack.perception.projection import pixel_rays


def render(boxes, pose, camera: CameraSpec = CameraSpec(), floor: bool = True):
    """``(depth float32[H, W], seg int32[H, W])`` of ``boxes`` seen from ``pose``."""
    su, sv = pixel_rays(camera)
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    # Ray direction per pixel with unit along-axis component, in world coordinates.
    right = np.array([s, -c])
    dx = c + su[None, :] * right[0] + 0 * sv[:, None]
    dy = s + su[None, :] * right[1] + 0 * sv[:, None]
    dz = -sv[:, None] + 0 * su[None, :]
    o = np.array([x, y, camera.height_m])
    depth = np.full(dx.shape, np.inf)
    seg = np.full(dx.shape, -1, dtype=np.int32)
    if floor:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dz < 0, -o[2] / dz, np.inf)
        depth = np.minimum(depth, t)
    for iid, center, size, yaw in boxes:
        cy, sy = math.cos(yaw), math.sin(yaw)
        px, py = o[0] - center[0], o[1] - center[1]
        lo = np.array([px * cy + py * sy, -px * sy + py * cy, o[2]])
        ldx, ldy = dx * cy + dy * sy, -dx * sy + dy * cy
        half = np.array([size[0] / 2, size[1] / 2])
        tmin = np.zeros(dx.shape)
        tmax = np.full(dx.shape, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            for k, d in ((0, ldx), (1, ldy)):
                t1 = (-half[k] - lo[k]) / d
                t2 = (half[k] - lo[k]) / d
                inside = np.abs(lo[k]) <= half[k]
                a = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
                b = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
                tmin, tmax = np.maximum(tmin, a), np.minimum(tmax, b)
            t1 = (0.0 - lo[2]) / dz
            t2 = (size[2] - lo[2]) / dz
            a = np.where(dz == 0, np.where(lo[2] <= size[2], -np.inf, np.inf), np.minimum(t1, t2))
            b = np.where(dz == 0, np.where(lo[2] <= size[2], np.inf, -np.inf), np.maximum(t1, t2))
        tmin, tmax = np.maximum(tmin, a), np.minimum(tmax, b)
        hit = (tmax >= tmin) & (tmin > 1e-6) & (tmin < depth)
        depth = np.where(hit, tmin, depth)
        seg = np.where(hit, iid, seg)
    depth = depth.astype(np.float32)
    out = (depth < camera.depth_min) | (depth > camera.depth_max) | ~np.isfinite(depth)
    depth[out] = np.nan
    return depth, seg


def observation(boxes, pose, camera: CameraSpec = CameraSpec(), step: int = 0, collided: bool = False):
    depth, seg = render(boxes, pose, camera)
    rgb = np.zeros(depth.shape + (3,), dtype=np.uint8)
    return Observation(rgb=rgb, depth=depth, seg=seg, pose=np.asarray(pose, float), step=step, collided=collided)


def room(width: float, height: float, thickness: float = 0.1, center=(0.0, 0.0), wall_h: float = 2.5):
    """Four walls (instance -1) around a ``width x height`` room."""
    cx, cy = center
    t = thickness
    return [
        (-1, (cx, cy + height / 2 + t / 2), (width + 2 * t, t, wall_h), 0.0),
        (-1, (cx, cy - height / 2 - t / 2), (width + 2 * t, t, wall_h), 0.0),
        (-1, (cx + width / 2 + t / 2, cy), (t, height, wall_h), 0.0),
        (-1, (cx - width / 2 - t / 2, cy), (t, height, wall_h), 0.0),
    ]
