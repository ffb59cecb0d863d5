"""The semantic value map: VLFM's confidence-weighted fusion of ITM scores inside the view.

VLFM (Yokoyama et al., 2024) keeps two grids, a value ``V`` and a confidence ``C``. Each
frame yields one score ``v`` (the BLIP-2 cosine between the image and a prompt naming the
target; here the ITM-like score of the simulated detector, ``SimulatedDetector.last_frame_itm``),
and every cell the frame saw gets a confidence by its bearing from the optical axis,

``c = cos^2((phi / (hfov / 2)) * pi / 2)``  (1 on the axis, 0 at the edge of the view),

and is fused as

``V <- (C * V + c * v) / (C + c)``,   ``C <- (C^2 + c^2) / (C + c)``

so a cell seen head-on overrides what a glancing view said, and repeated views do not
inflate confidence beyond 1. Frontiers take the value of their waypoint cell: the frontier
whose surroundings looked most like the target is explored first.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from consistnav_bt.stack.mapping.occupancy import GridFrame, Window


class ValueMap:
    """Value and confidence grids, fused frame by frame (module docstring)."""

    def __init__(self, shape: tuple[int, int], hfov_deg: float):
        self.value = np.zeros(shape, dtype=np.float32)
        self.confidence = np.zeros(shape, dtype=np.float32)
        self.half_fov = math.radians(hfov_deg) / 2.0
        self.frame: GridFrame | None = None

    def update(self, frame: GridFrame, seen_polygon_rc: np.ndarray, pose: np.ndarray, score: float) -> Window | None:
        """Fuse ``score`` into the cells inside ``seen_polygon_rc`` (row/col vertices), seen from ``pose``."""
        self.frame = frame
        if len(seen_polygon_rc) < 3 or not math.isfinite(score):
            return None
        r0, c0 = seen_polygon_rc.min(axis=0)
        r1, c1 = seen_polygon_rc.max(axis=0) + 1
        win = Window(max(0, int(r0)), min(frame.shape[0], int(r1)), max(0, int(c0)), min(frame.shape[1], int(c1)))
        if win.empty:
            return None
        local = np.zeros((win.r1 - win.r0, win.c1 - win.c0), dtype=np.uint8)
        pts = (seen_polygon_rc - [win.r0, win.c0])[:, ::-1].astype(np.int32).reshape(-1, 1, 2)
        cv2.fillPoly(local, [pts], 1)
        seen = local.astype(bool)
        rows, cols = np.nonzero(seen)
        if rows.size == 0:
            return None
        # Bearing of each seen cell's centre from the optical axis (float32: a cell is 5 cm).
        res = np.float32(frame.resolution)
        gr, gc = rows + win.r0, cols + win.c0
        dx = (gc.astype(np.float32) + np.float32(0.5)) * res + np.float32(frame.origin[0] - pose[0])
        dy = (gr.astype(np.float32) + np.float32(0.5)) * res + np.float32(frame.origin[1] - pose[1])
        bearing = np.arctan2(dy, dx) - np.float32(pose[2])
        bearing = (bearing + np.float32(np.pi)) % np.float32(2 * np.pi) - np.float32(np.pi)
        c = np.cos(np.clip(np.abs(bearing) / np.float32(self.half_fov), 0.0, 1.0) * np.float32(np.pi / 2)) ** 2
        v_old, c_old = self.value[gr, gc], self.confidence[gr, gc]
        total = c_old + c
        with np.errstate(invalid="ignore", divide="ignore"):
            v_new = np.where(total > 0, (c_old * v_old + c * np.float32(score)) / total, v_old)
            c_new = np.where(total > 0, (c_old ** 2 + c ** 2) / total, c_old)
        self.value[gr, gc] = v_new
        self.confidence[gr, gc] = c_new
        return win

    def value_at(self, xy: np.ndarray) -> np.ndarray:
        """The value at world points ``xy (N, 2)`` (0 outside the grid or where never seen)."""
        xy = np.atleast_2d(xy)
        if self.frame is None:
            return np.zeros(len(xy))
        rc = self.frame.to_cell(xy)
        ok = self.frame.inside(rc)
        out = np.zeros(len(xy))
        out[ok] = self.value[rc[ok, 0], rc[ok, 1]]
        return out
