"""Occupancy and explored grids from depth, updated incrementally, one frame at a time.

The grid is metric and world-aligned: cell ``(row, col)`` covers
``x in [ox + col*res, ox + (col+1)*res)``, ``y in [oy + row*res, ...)``, with ``res`` = 0.05 m
by default and the origin ``(ox, oy)`` chosen so that the grid, ``size_m`` on a side, is
centred on the first pose of the episode.

Each frame (``OccupancyMap.update``):

1. every valid depth pixel is back-projected (:mod:`consistnav_bt.stack.perception.projection`);
   pixels whose height lies in the **obstacle band** ``[band_min, band_max]`` are obstacle
   hits (the floor is below it; ceilings, lamps and wall tops above it are ignored);
2. per image column, the ray is *seen free* from the camera up to the nearest obstacle hit
   in that column, or up to the farthest valid pixel if it has none; the polygon of those
   per-column end points (plus the camera) is filled with ``cv2.fillPoly``: that is the
   area the frame saw, and it becomes **explored**;
3. evidence ``E`` (int16 per cell) goes up by ``hit`` at obstacle hits and down by
   ``miss`` inside the seen-free polygon, clipped to ``[e_min, e_max]``; a cell is
   **occupied** while ``E > 0``. Hits outweigh misses, so one frame can add an obstacle and
   several frames are needed to erase one (false obstacles from a bad frame fade).

Only the bounding box of the frame's footprint (at most ``2 * depth_max`` on a side) is
touched, so the cost of a step does not grow with the map; :attr:`OccupancyMap.version`
counts updates and :attr:`OccupancyMap.last_dirty` is the touched window, so the planner
can update its inflated grid there only. :meth:`mark_blocked` writes permanent obstacle
evidence (the collision memory of :mod:`consistnav_bt.stack.planning.actions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.perception.projection import pixel_rays, to_world, valid_depth


@dataclass(frozen=True)
class Window:
    """A rectangle of grid cells ``[r0, r1) x [c0, c1)``."""

    r0: int
    r1: int
    c0: int
    c1: int

    @property
    def slices(self) -> tuple[slice, slice]:
        return slice(self.r0, self.r1), slice(self.c0, self.c1)

    @property
    def empty(self) -> bool:
        return self.r1 <= self.r0 or self.c1 <= self.c0

    def grow(self, n: int, shape: tuple[int, int]) -> "Window":
        """This window grown by ``n`` cells on every side, clipped to ``shape``."""
        return Window(max(0, self.r0 - n), min(shape[0], self.r1 + n),
                      max(0, self.c0 - n), min(shape[1], self.c1 + n))

    def union(self, other: "Window | None") -> "Window":
        if other is None or other.empty:
            return self
        if self.empty:
            return other
        return Window(min(self.r0, other.r0), max(self.r1, other.r1),
                      min(self.c0, other.c0), max(self.c1, other.c1))


class GridFrame:
    """World <-> cell conversions of a metric grid (shared by every map of one stack)."""

    def __init__(self, origin: tuple[float, float], resolution: float, shape: tuple[int, int]):
        self.origin = np.asarray(origin, dtype=np.float64)
        self.resolution = float(resolution)
        self.shape = (int(shape[0]), int(shape[1]))

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """``int[..., 2]`` (row, col) of world points ``xy[..., 2]`` (not clipped)."""
        xy = np.asarray(xy, dtype=np.float64)
        rc = np.floor((xy[..., ::-1] - self.origin[::-1]) / self.resolution)
        return rc.astype(np.int64)

    def to_world(self, rc: np.ndarray) -> np.ndarray:
        """World ``(x, y)`` of the centres of cells ``rc[..., 2]`` (row, col)."""
        rc = np.asarray(rc, dtype=np.float64)
        return (rc[..., ::-1] + 0.5) * self.resolution + self.origin

    def inside(self, rc: np.ndarray) -> np.ndarray:
        rc = np.asarray(rc)
        return (rc[..., 0] >= 0) & (rc[..., 0] < self.shape[0]) & (rc[..., 1] >= 0) & (rc[..., 1] < self.shape[1])

    def window_of(self, xy: np.ndarray, pad_m: float = 0.0) -> Window:
        """The window of cells covering the points ``xy (N, 2)`` plus ``pad_m``."""
        pad = int(math.ceil(pad_m / self.resolution))
        rc = self.to_cell(np.atleast_2d(xy))
        w = Window(int(rc[:, 0].min()), int(rc[:, 0].max()) + 1, int(rc[:, 1].min()), int(rc[:, 1].max()) + 1)
        return w.grow(pad, self.shape)


class OccupancyMap:
    """Occupancy evidence and the explored grid (module docstring).

    Args:
        resolution: cell size in metres (0.05).
        size_m: side of the square grid in metres (40: any apartment fits when centred on the start).
        band_min, band_max: the obstacle height band in metres above the floor. 0.12 m
            clears floor noise and rugs; 1.7 m covers everything an agent of camera height
            0.88 m could hit, and ignores the tops of tall walls.
        hit, miss, e_min, e_max: evidence increments and clip bounds.
        column_stride, row_stride: subsample the image (1 = every pixel).
    """

    def __init__(self, resolution: float = 0.05, size_m: float = 40.0, band_min: float = 0.12,
                 band_max: float = 1.7, hit: int = 3, miss: int = 1, e_min: int = -4, e_max: int = 12,
                 column_stride: int = 1, row_stride: int = 1):
        self.resolution = float(resolution)
        self.size_m = float(size_m)
        n = int(round(size_m / resolution))
        self.shape = (n, n)
        self.band = (float(band_min), float(band_max))
        self.hit, self.miss, self.e_min, self.e_max = int(hit), int(miss), int(e_min), int(e_max)
        self.column_stride, self.row_stride = max(1, int(column_stride)), max(1, int(row_stride))
        self.evidence = np.zeros(self.shape, dtype=np.int16)
        self.explored = np.zeros(self.shape, dtype=bool)
        self.frame: GridFrame | None = None
        self.version = 0
        self.last_dirty: Window | None = None
        self.last_seen: np.ndarray = np.zeros((0, 2), dtype=np.int64)  # polygon vertices (row, col)
        self.explored_window: Window | None = None
        self.blocked = np.zeros(self.shape, dtype=bool)

    # -- geometry -------------------------------------------------------------------------
    def ensure_frame(self, pose: np.ndarray) -> GridFrame:
        """Fix the grid's origin so the grid is centred on ``pose`` (first call only)."""
        if self.frame is None:
            half = self.size_m / 2.0
            self.frame = GridFrame((float(pose[0]) - half, float(pose[1]) - half), self.resolution, self.shape)
        return self.frame

    @property
    def occupied(self) -> np.ndarray:
        """``bool[H, W]``: cells believed to hold an obstacle."""
        return (self.evidence > 0) | self.blocked

    def occupied_in(self, win: Window) -> np.ndarray:
        sl = win.slices
        return (self.evidence[sl] > 0) | self.blocked[sl]

    # -- the update -----------------------------------------------------------------------
    def update(self, depth: np.ndarray, pose: np.ndarray, camera: CameraSpec) -> Window | None:
        """Fold one depth frame taken at ``pose`` into the grids; the touched window or None."""
        frame = self.ensure_frame(pose)
        rs, cs = self.row_stride, self.column_stride
        d = np.asarray(depth, dtype=np.float32)[::rs, ::cs]
        valid = valid_depth(d, camera)
        self.version += 1
        if not valid.any():
            self.last_dirty = None
            self.last_seen = np.zeros((0, 2), dtype=np.int64)
            return None
        su, sv = pixel_rays(camera)
        su, sv = su[::cs], sv[::rs]
        dz = np.where(valid, d, np.nan).astype(np.float64)
        height = camera.height_m - sv[:, None] * dz
        with np.errstate(invalid="ignore"):
            in_band = valid & (height >= self.band[0]) & (height <= self.band[1])
        # Per column: nearest obstacle along the axis, else the farthest valid pixel.
        obstacle_along = np.where(in_band, dz, np.inf).min(axis=0)
        farthest = np.where(valid, dz, -np.inf).max(axis=0)
        free_along = np.where(np.isfinite(obstacle_along), obstacle_along, farthest)
        free_along = np.where(np.isfinite(free_along), free_along, 0.0)
        # The seen-free polygon in world coordinates, as cells.
        pts = to_world(free_along, su * free_along, pose)
        cam = np.asarray(pose[:2], dtype=np.float64)[None, :]
        poly_xy = np.concatenate([cam, pts, cam], axis=0)
        poly_rc = frame.to_cell(poly_xy)
        hits_xy = to_world(dz[in_band], (su[None, :] * dz)[in_band], pose)
        hits_rc = frame.to_cell(hits_xy)
        win = frame.window_of(np.concatenate([poly_xy, hits_xy], axis=0), pad_m=self.resolution)
        if win.empty:
            self.last_dirty = None
            return None
        local = np.zeros((win.r1 - win.r0, win.c1 - win.c0), dtype=np.uint8)
        poly_local = (poly_rc - [win.r0, win.c0])[:, ::-1].astype(np.int32)  # (x=col, y=row)
        cv2.fillPoly(local, [poly_local.reshape(-1, 1, 2)], 1)
        seen = local.astype(bool)
        ev = self.evidence[win.slices].astype(np.int32)
        ev[seen] -= self.miss
        hit_local = hits_rc[frame.inside(hits_rc)] - [win.r0, win.c0]  # the window covers every hit
        hit_mask = np.zeros_like(seen)
        hit_mask[hit_local[:, 0], hit_local[:, 1]] = True
        ev[hit_mask] += self.hit
        np.clip(ev, self.e_min, self.e_max, out=ev)
        self.evidence[win.slices] = ev.astype(np.int16)
        self.explored[win.slices] |= seen | hit_mask
        self.explored_window = win.union(self.explored_window)
        self.last_dirty = win
        self.last_seen = poly_rc
        return win

    def mark_blocked(self, xy: np.ndarray) -> Window | None:
        """Mark the cells under the world points ``xy (N, 2)`` as permanently occupied."""
        if self.frame is None:
            return None
        rc = self.frame.to_cell(np.atleast_2d(xy))
        rc = rc[self.frame.inside(rc)]
        if rc.size == 0:
            return None
        self.blocked[rc[:, 0], rc[:, 1]] = True
        self.explored[rc[:, 0], rc[:, 1]] = True
        self.version += 1
        win = Window(int(rc[:, 0].min()), int(rc[:, 0].max()) + 1, int(rc[:, 1].min()), int(rc[:, 1].max()) + 1)
        self.explored_window = win.union(self.explored_window)
        self.last_dirty = win.union(self.last_dirty)
        return win

    # -- queries --------------------------------------------------------------------------
    def state_at(self, xy: np.ndarray) -> np.ndarray:
        """Per point: -1 unknown, 0 free (explored, not occupied), 1 occupied (outside: -1)."""
        frame = self.frame
        xy = np.atleast_2d(xy)
        out = np.full(len(xy), -1, dtype=np.int8)
        if frame is None:
            return out
        rc = frame.to_cell(xy)
        ok = frame.inside(rc)
        r, c = rc[ok, 0], rc[ok, 1]
        occ = (self.evidence[r, c] > 0) | self.blocked[r, c]
        out[ok] = np.where(occ, 1, np.where(self.explored[r, c], 0, -1))
        return out
