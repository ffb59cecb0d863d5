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

**At the grid's resolution, not the camera's.** The depth is sampled on a sparser pixel
lattice chosen from the camera and the cell size (:func:`grid_strides`): columns as far
apart as keeps neighbouring rays within one cell of each other at the far end of the depth
range, rows as far apart as keeps their spacing within two cells there (rows only decide
which pixels are obstacles; a column's ray is what draws the seen-free polygon). Obstacle
hits are then binned per column on a half-cell depth grid, so each distinct (column, range)
is projected once however many rows hit it. At 320x240 that is every column and one row in
three; at 640x480 one column in three and one row in seven. The maps differ from the
full-resolution ones in a thin rim of cells at obstacle boundaries and at the far edge of
the range (``tests/test_mapping.py`` bounds it: at least 97% of the explored cells and 90%
of the occupied cells of a walk agree). All per-frame work runs in buffers allocated once
per camera, so a step allocates no array of the frame's size.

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
from consistnav_bt.stack.perception.projection import pixel_rays, to_world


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
        column_stride, row_stride: the pixel lattice the depth is read on (1 = every
            pixel); None (the default) chooses it from the camera with :func:`grid_strides`.
    """

    def __init__(self, resolution: float = 0.05, size_m: float = 40.0, band_min: float = 0.12,
                 band_max: float = 1.7, hit: int = 3, miss: int = 1, e_min: int = -4, e_max: int = 12,
                 column_stride: int | None = None, row_stride: int | None = None):
        self.resolution = float(resolution)
        self.size_m = float(size_m)
        n = int(round(size_m / resolution))
        self.shape = (n, n)
        self.band = (float(band_min), float(band_max))
        self.hit, self.miss, self.e_min, self.e_max = int(hit), int(miss), int(e_min), int(e_max)
        self.column_stride = None if column_stride is None else max(1, int(column_stride))
        self.row_stride = None if row_stride is None else max(1, int(row_stride))
        self._lattice: _Lattice | None = None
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
    def lattice(self, camera: CameraSpec) -> "_Lattice":
        """The pixel lattice and buffers for ``camera`` (made on first use, kept after)."""
        lat = self._lattice
        if lat is None or lat.camera != camera:
            auto_c, auto_r = grid_strides(camera, self.resolution)
            cs = self.column_stride or auto_c
            rs = self.row_stride or auto_r
            lat = self._lattice = _Lattice(camera, cs, rs, self.resolution)
        return lat

    def update(self, depth: np.ndarray, pose: np.ndarray, camera: CameraSpec) -> Window | None:
        """Fold one depth frame taken at ``pose`` into the grids; the touched window or None."""
        frame = self.ensure_frame(pose)
        lat = self.lattice(camera)
        self.version += 1
        if not lat.load(depth):
            self.last_dirty = None
            self.last_seen = np.zeros((0, 2), dtype=np.int64)
            return None
        free_along, hit_along, hit_right = lat.rays(camera, self.band)
        # The seen-free polygon in world coordinates, as cells.
        pts = to_world(free_along, lat.su * free_along, pose)
        cam = np.asarray(pose[:2], dtype=np.float64)[None, :]
        poly_xy = np.concatenate([cam, pts, cam], axis=0)
        poly_rc = frame.to_cell(poly_xy)
        hits_xy = to_world(hit_along, hit_right, pose)
        hits_rc = frame.to_cell(hits_xy)
        both = poly_rc if len(hits_rc) == 0 else np.concatenate([poly_rc, hits_rc], axis=0)
        win = Window(int(both[:, 0].min()), int(both[:, 0].max()) + 1,
                     int(both[:, 1].min()), int(both[:, 1].max()) + 1).grow(1, self.shape)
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


def grid_strides(camera: CameraSpec, resolution: float) -> tuple[int, int]:
    """``(column_stride, row_stride)`` that read ``camera``'s depth at the grid's resolution.

    Neighbouring sampled columns stay within one cell of each other at ``depth_max``
    (``stride * depth_max / fx <= resolution``) and sampled rows within two cells
    (``stride * depth_max / fy <= 2 * resolution``). 320x240 at 0.05 m: ``(1, 3)``;
    640x480: ``(3, 7)``.
    """
    far = float(camera.depth_max)
    cs = max(1, int(math.floor(resolution * camera.fx / far)))
    rs = max(1, int(math.floor(2.0 * resolution * camera.fy / far)))
    return cs, rs


class _Lattice:
    """The sampled pixels of one camera and the buffers one frame's mapping works in."""

    def __init__(self, camera: CameraSpec, column_stride: int, row_stride: int, resolution: float):
        self.camera = camera
        self.cs, self.rs = int(column_stride), int(row_stride)
        su, sv = pixel_rays(camera)
        self.su = su[::self.cs].astype(np.float64)
        self.sv = sv[::self.rs].astype(np.float32)
        shape = (len(self.sv), len(self.su))
        self.depth = np.empty(shape, dtype=np.float32)
        self.valid = np.empty(shape, dtype=bool)
        self.tmp = np.empty(shape, dtype=bool)
        self.work = np.empty(shape, dtype=np.float32)
        self.bin = 0.5 * float(resolution)
        self.nbins = int(math.ceil(camera.depth_max / self.bin)) + 2
        self.bins = np.zeros((shape[1], self.nbins), dtype=bool)
        self.binidx = np.empty(shape, dtype=np.int32)

    def load(self, depth: np.ndarray) -> bool:
        """Copy the sampled pixels of ``depth`` in; True if any is valid."""
        cam = self.camera
        np.copyto(self.depth, np.asarray(depth)[::self.rs, ::self.cs], casting="unsafe")
        d, valid, tmp = self.depth, self.valid, self.tmp
        with np.errstate(invalid="ignore"):
            np.isfinite(d, out=valid)
            np.greater_equal(d, cam.depth_min, out=tmp)
            valid &= tmp
            np.less_equal(d, cam.depth_max, out=tmp)
            valid &= tmp
        return bool(valid.any())

    def rays(self, camera: CameraSpec, band: tuple[float, float]):
        """Per sampled column the seen-free range, and the binned obstacle hits (along, right)."""
        d, valid, tmp, work = self.depth, self.valid, self.tmp, self.work
        # height = camera.height_m - sv * d, in the band, valid.
        np.multiply(self.sv[:, None], d, out=work)
        np.subtract(np.float32(camera.height_m), work, out=work)
        with np.errstate(invalid="ignore"):
            in_band = np.greater_equal(work, band[0], out=tmp)
            in_band &= valid
            in_band &= np.less_equal(work, band[1])
        # Per column: nearest obstacle along the axis, else the farthest valid pixel.
        work.fill(np.inf)
        np.copyto(work, d, where=in_band)
        obstacle_along = work.min(axis=0).astype(np.float64)
        work.fill(-np.inf)
        np.copyto(work, d, where=valid)
        farthest = work.max(axis=0).astype(np.float64)
        free_along = np.where(np.isfinite(obstacle_along), obstacle_along, farthest)
        free_along = np.where(np.isfinite(free_along), free_along, 0.0)
        # Obstacle hits binned on (column, half-cell of range): one point per bin.
        rows, cols = np.nonzero(in_band)
        if rows.size == 0:
            return free_along, np.zeros(0), np.zeros(0)
        zb = (d[rows, cols] / self.bin).astype(np.int32)
        bins = self.bins
        bins[cols, zb] = True
        bc, bz = np.nonzero(bins)
        bins[bc, bz] = False
        along = (bz.astype(np.float64) + 0.5) * self.bin
        return free_along, along, self.su[bc] * along
