"""The geodesic planner: fast-marching distances on the inflated occupancy grid.

**Grids.** The occupancy grid (0.05 m) is *inflated* by the agent's radius plus a small
clearance (a disc kernel, ``cv2.dilate``): a cell is blocked if an obstacle lies within
``agent_radius + clearance_m`` of its centre,
so the agent's centre may go wherever a cell is not blocked. The planning grid is that
inflated grid max-pooled by ``factor`` (default 2, i.e. 0.1 m cells): a planning cell is
blocked if any of its fine cells is. Unknown space is *not* blocked: the planner is
optimistic, as frontier exploration needs (it plans through what it has not seen and
replans when it sees a wall). Both grids are updated incrementally, only inside the windows
the occupancy map reports as changed (:meth:`GeodesicPlanner.mark_dirty`).

**Distances.** :meth:`GeodesicPlanner.field_from` solves the eikonal equation from one
source with scikit-fmm (``skfmm.distance`` on a masked array), on the window covering the
explored area, the source and any extra points, plus a margin of unknown space. Cells the
source cannot reach are ``inf``. Distances are clamped to at least the Euclidean distance
and are exactly Euclidean when the straight segment is free (line of sight), so in open
space geodesic == Euclidean and short distances near a goal are not quantised.

**Paths and replanning.** :meth:`GeodesicPlanner.plan` computes the field *from the goal*
and descends it from the start (each cell's steepest 8-neighbour, precomputed once per
field). The goal's field is cached and reused while (a) the goal stays in the same
planning cell, (b) the start lies inside the field and reaches the goal in it, and (c) every
cell of the re-extracted path is still free on the current grid; otherwise it is recomputed
(``replans`` counts how often). So a step that does not change the subgoal or the map
around the path costs one pointer walk, not a fast-marching solve.

:class:`GeodesicNav` is the :class:`~consistnav_bt.interfaces.NavQuery` the executive uses:
distances from the agent (one field per agent cell and map version, computed on first use).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import skfmm

from consistnav_bt.stack.mapping.occupancy import GridFrame, OccupancyMap, Window

_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


@dataclass
class DistanceField:
    """Geodesic distances (metres) from ``source`` over a window of the planning grid."""

    source: np.ndarray          # world (x, y) of the source (snapped onto a free cell)
    source_rc: tuple[int, int]  # planning-grid cell of the source
    window: Window              # planning-grid cells the field covers
    dist: np.ndarray            # float64[window], inf where unreachable or blocked
    version: int                # planner version it was computed at
    _next: np.ndarray | None = None

    def at_cells(self, rc: np.ndarray) -> np.ndarray:
        """Distances at planning cells ``rc (N, 2)``; inf outside the window."""
        rc = np.atleast_2d(rc)
        out = np.full(len(rc), np.inf)
        lr, lc = rc[:, 0] - self.window.r0, rc[:, 1] - self.window.c0
        ok = (lr >= 0) & (lr < self.dist.shape[0]) & (lc >= 0) & (lc < self.dist.shape[1])
        out[ok] = self.dist[lr[ok], lc[ok]]
        return out

    def steepest(self) -> np.ndarray:
        """``int32[window]``: flat index (in the window) of each cell's lowest 8-neighbour."""
        if self._next is None:
            h, w = self.dist.shape
            padded = np.pad(self.dist, 1, constant_values=np.inf)
            stack = np.stack([padded[1 + dr:1 + dr + h, 1 + dc:1 + dc + w] for dr, dc in _NEIGHBOURS])
            best = np.argmin(stack, axis=0)
            rr, cc = np.mgrid[0:h, 0:w]
            nr = np.clip(rr + _NEIGHBOURS[best, 0], 0, h - 1)
            nc = np.clip(cc + _NEIGHBOURS[best, 1], 0, w - 1)
            better = np.take_along_axis(stack, best[None], 0)[0] < self.dist
            self._next = np.where(better, nr * w + nc, rr * w + cc).astype(np.int32)
        return self._next

    def descend(self, start_rc: tuple[int, int], max_len: int = 100000) -> np.ndarray | None:
        """Planning cells (N, 2) from ``start_rc`` down to the source; None if unreachable."""
        lr, lc = start_rc[0] - self.window.r0, start_rc[1] - self.window.c0
        h, w = self.dist.shape
        if not (0 <= lr < h and 0 <= lc < w) or not math.isfinite(self.dist[lr, lc]):
            return None
        nxt = self.steepest().ravel()
        flat = self.dist.ravel()
        i = lr * w + lc
        cells = [i]
        for _ in range(max_len):
            j = int(nxt[i])
            if j == i or flat[j] >= flat[i]:
                break
            cells.append(j)
            i = j
        idx = np.asarray(cells)
        return np.stack([idx // w + self.window.r0, idx % w + self.window.c0], axis=1)


class GeodesicPlanner:
    """Inflated grids, distance fields and paths over one :class:`OccupancyMap` (module docstring).

    Args:
        occupancy: the map it plans on (its ``frame`` must be set before planning).
        agent_radius: metres (0.18 m, DESIGN.md).
        clearance_m: extra inflation beyond the radius (0.07 m): the discrete agent turns
            30 degrees and moves 0.25 m straight, so it strays a few centimetres from the
            path and would clip corners planned at exactly its radius.
        factor: planning cell = ``factor`` occupancy cells (2: 0.1 m).
        margin_m: unknown space added around the explored area in a field's window.
        snap_radius_m: a blocked source/goal/start is moved to the nearest free planning
            cell within this radius (a goal inside furniture, an agent hugging a wall).
    """

    def __init__(self, occupancy: OccupancyMap, agent_radius: float = 0.18, factor: int = 2,
                 margin_m: float = 1.5, snap_radius_m: float = 1.0, clearance_m: float = 0.07):
        if occupancy.shape[0] % factor or occupancy.shape[1] % factor:
            raise ValueError(f"occupancy grid {occupancy.shape} is not divisible by factor {factor}")
        self.occ = occupancy
        self.agent_radius = float(agent_radius)
        self.factor = int(factor)
        self.margin_m = float(margin_m)
        self.snap_radius_m = float(snap_radius_m)
        self.resolution = occupancy.resolution * self.factor
        self.clearance_m = float(clearance_m)
        k = (agent_radius + clearance_m) / occupancy.resolution
        n = int(math.ceil(k))
        yy, xx = np.mgrid[-n:n + 1, -n:n + 1]
        self.kernel = ((xx ** 2 + yy ** 2) <= k * k).astype(np.uint8)
        self.inflate_cells = n
        self.inflated = np.zeros(occupancy.shape, dtype=bool)
        self.blocked = np.zeros((occupancy.shape[0] // factor, occupancy.shape[1] // factor), dtype=bool)
        self._pending: Window | None = None
        self.version = 0
        self.replans = 0
        self._goal_field: DistanceField | None = None
        self._agent_field: DistanceField | None = None

    # -- grids ----------------------------------------------------------------------------
    @property
    def frame(self) -> GridFrame:
        """The planning grid's frame (same origin as the occupancy grid, coarser cells)."""
        f = self.occ.frame
        if f is None:
            raise RuntimeError("the occupancy map has no frame yet: update it with a first observation")
        if getattr(self, "_frame_origin", None) is not f:
            self._frame_origin = f
            self._frame = GridFrame(tuple(f.origin), self.resolution, self.blocked.shape)
        return self._frame

    def mark_dirty(self, window: Window | None) -> None:
        """Note that the occupancy map changed inside ``window`` (fine cells)."""
        if window is not None and not window.empty:
            self._pending = window.union(self._pending)

    def sync(self) -> None:
        """Bring the inflated and planning grids up to date with the pending changes."""
        if self._pending is None:
            return
        shape = self.occ.shape
        n, f = self.inflate_cells, self.factor
        out = self._pending.grow(n, shape)
        out = Window(out.r0 - out.r0 % f, min(shape[0], -(-out.r1 // f) * f),
                     out.c0 - out.c0 % f, min(shape[1], -(-out.c1 // f) * f))
        src = out.grow(n, shape)
        occ = self.occ.occupied_in(src).astype(np.uint8)
        dil = cv2.dilate(occ, self.kernel).astype(bool)
        inner = dil[out.r0 - src.r0:out.r1 - src.r0, out.c0 - src.c0:out.c1 - src.c0]
        self.inflated[out.slices] = inner
        h, w = inner.shape
        coarse = inner.reshape(h // f, f, w // f, f).any(axis=(1, 3))
        cw = Window(out.r0 // f, out.r1 // f, out.c0 // f, out.c1 // f)
        if not np.array_equal(self.blocked[cw.slices], coarse):
            self.blocked[cw.slices] = coarse
            self.version += 1
        self._pending = None

    def is_free_xy(self, xy: np.ndarray) -> np.ndarray:
        """Per point: the planning cell is not blocked (unknown counts as free)."""
        self.sync()
        rc = self.frame.to_cell(np.atleast_2d(xy))
        ok = self.frame.inside(rc)
        out = np.zeros(len(rc), dtype=bool)
        out[ok] = ~self.blocked[rc[ok, 0], rc[ok, 1]]
        return out

    def segment_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True if every planning cell the straight segment ``a -> b`` crosses is free."""
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(2, int(math.ceil(np.linalg.norm(b - a) / (self.resolution * 0.5))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        return bool(self.is_free_xy(a + t * (b - a)).all())

    def segments_free(self, a: np.ndarray, bs: np.ndarray) -> np.ndarray:
        """:meth:`segment_free` from ``a`` to each of ``bs (K, 2)`` at once (same samples)."""
        a, bs = np.asarray(a, float), np.atleast_2d(np.asarray(bs, float))
        n = np.maximum(2, np.ceil(np.linalg.norm(bs - a, axis=1) / (self.resolution * 0.5)).astype(int) + 1)
        m = int(n.max())
        t = np.arange(m)[None, :] / np.maximum(n - 1, 1)[:, None]           # (K, m), >1 past each end
        t = np.minimum(t, 1.0)
        pts = a + t[..., None] * (bs - a)[:, None, :]
        free = self.is_free_xy(pts.reshape(-1, 2)).reshape(len(bs), m)
        return free.all(axis=1)

    def snap(self, xy: np.ndarray) -> tuple[np.ndarray, tuple[int, int]] | None:
        """The nearest free planning cell to ``xy`` within ``snap_radius_m``: (world xy, cell)."""
        self.sync()
        frame = self.frame
        rc = frame.to_cell(np.asarray(xy, float))
        if frame.inside(rc) and not self.blocked[rc[0], rc[1]]:
            return np.asarray(xy, float), (int(rc[0]), int(rc[1]))
        r = int(math.ceil(self.snap_radius_m / self.resolution))
        win = Window(int(rc[0]) - r, int(rc[0]) + r + 1, int(rc[1]) - r, int(rc[1]) + r + 1)
        win = Window(max(0, win.r0), min(self.blocked.shape[0], win.r1), max(0, win.c0), min(self.blocked.shape[1], win.c1))
        if win.empty:
            return None
        free = np.argwhere(~self.blocked[win.slices]) + [win.r0, win.c0]
        if len(free) == 0:
            return None
        d2 = ((free - rc) ** 2).sum(axis=1)
        i = int(np.argmin(d2))
        if d2[i] > r * r:
            return None
        cell = (int(free[i, 0]), int(free[i, 1]))
        return frame.to_world(np.array(cell)), cell

    # -- fields ---------------------------------------------------------------------------
    def field_window(self, points: np.ndarray) -> Window:
        """Planning cells covering the explored area and ``points (N, 2)``, plus the margin."""
        frame = self.frame
        f = self.factor
        win = frame.window_of(points, pad_m=self.margin_m)
        ew = self.occ.explored_window
        if ew is not None:
            coarse = Window(ew.r0 // f, -(-ew.r1 // f), ew.c0 // f, -(-ew.c1 // f))
            win = win.union(coarse.grow(int(math.ceil(self.margin_m / self.resolution)), self.blocked.shape))
        return win

    def field_from(self, source_xy: np.ndarray, extra: np.ndarray | None = None) -> DistanceField | None:
        """Geodesic distance field from ``source_xy`` (snapped onto free space), or None."""
        self.sync()
        snapped = self.snap(source_xy)
        if snapped is None:
            return None
        src_xy, src_rc = snapped
        pts = np.atleast_2d(src_xy) if extra is None else np.vstack([src_xy, np.atleast_2d(extra)])
        win = self.field_window(pts)
        blocked = self.blocked[win.slices]
        phi = np.ones(blocked.shape)
        lr, lc = src_rc[0] - win.r0, src_rc[1] - win.c0
        phi[lr, lc] = -1.0
        try:
            d = skfmm.distance(np.ma.MaskedArray(phi, blocked), dx=self.resolution, order=1)
            dist = np.ma.filled(d, np.inf).astype(np.float64) + 0.5 * self.resolution
        except ValueError:  # no zero contour: the source is walled in on its cell
            dist = np.full(blocked.shape, np.inf)
        dist[blocked] = np.inf
        dist[lr, lc] = 0.0
        return DistanceField(src_xy, src_rc, win, dist, self.version)

    def distances(self, field: DistanceField | None, goals_xy: np.ndarray) -> np.ndarray:
        """Distances from ``field``'s source to ``goals_xy (K, 2)``: at least Euclidean,
        exactly Euclidean on a free straight segment, ``inf`` if blocked or unreachable."""
        goals = np.atleast_2d(np.asarray(goals_xy, dtype=float))
        if field is None or len(goals) == 0:
            return np.full(len(goals), np.inf)
        rc = self.frame.to_cell(goals)
        d = field.at_cells(rc)
        eu = np.linalg.norm(goals - field.source, axis=1)
        out = np.maximum(d, eu)
        near = np.flatnonzero(np.isfinite(d) & (eu < 3.0))
        if near.size:
            free = self.segments_free(field.source, goals[near])
            out[near[free]] = eu[near[free]]
        return out

    # -- paths ----------------------------------------------------------------------------
    def plan(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray | None:
        """A path ``(N, 2)`` from ``start_xy`` to ``goal_xy`` (world), or None if unreachable.

        The first point is the start, the last the (snapped) goal; the goal's field is
        reused across calls while it stays valid (module docstring).
        """
        self.sync()
        start = np.asarray(start_xy, float)
        snapped_goal = self.snap(goal_xy)
        snapped_start = self.snap(start)
        if snapped_goal is None or snapped_start is None:
            return None
        goal_xy_s, goal_rc = snapped_goal
        start_rc = snapped_start[1]
        if self.segment_free(start, goal_xy_s) and np.linalg.norm(goal_xy_s - start) < 3.0:
            return np.vstack([start, goal_xy_s])
        field = self._goal_field
        cells = None
        if field is not None and field.source_rc == goal_rc:
            cells = field.descend(start_rc)
            if cells is not None and self.blocked[cells[:, 0], cells[:, 1]].any():
                cells = None
        if cells is None:
            field = self.field_from(goal_xy_s, extra=start)
            self.replans += 1
            self._goal_field = field
            cells = None if field is None else field.descend(start_rc)
        if cells is None:
            return None
        pts = self.frame.to_world(cells)
        return np.vstack([start, pts[1:-1], goal_xy_s]) if len(pts) > 1 else np.vstack([start, goal_xy_s])

    def agent_field(self, agent_xy: np.ndarray, extra: np.ndarray | None = None) -> DistanceField | None:
        """The field from the agent, cached per agent cell and planner version.

        The cached field is reused if it also covers every point of ``extra`` (goals the
        caller will look up); otherwise it is recomputed on a window that includes them.
        """
        self.sync()
        rc = tuple(int(v) for v in self.frame.to_cell(np.asarray(agent_xy, float)))
        f = self._agent_field
        if f is not None and f.version == self.version and self._agent_rc == rc:
            if extra is None or self._covers(f, extra):
                return f
            extra = np.vstack([extra, self.frame.to_world(np.array([[f.window.r0, f.window.c0],
                                                                   [f.window.r1 - 1, f.window.c1 - 1]]))])
        self._agent_field = self.field_from(agent_xy, extra=extra)
        self._agent_rc = rc
        return self._agent_field

    def _covers(self, field: DistanceField, xy: np.ndarray) -> bool:
        rc = self.frame.to_cell(np.atleast_2d(xy))
        w = field.window
        return bool(np.all((rc[:, 0] >= w.r0) & (rc[:, 0] < w.r1) & (rc[:, 1] >= w.c0) & (rc[:, 1] < w.c1)))


class GeodesicNav:
    """:class:`~consistnav_bt.interfaces.NavQuery` over a :class:`GeodesicPlanner`, from the agent."""

    def __init__(self, planner: GeodesicPlanner, agent_xy: np.ndarray):
        self.planner = planner
        self._agent = np.asarray(agent_xy, dtype=float)[:2].copy()

    def agent_xy(self) -> np.ndarray:
        return self._agent.copy()

    def _field(self, goals: np.ndarray | None = None) -> DistanceField | None:
        return self.planner.agent_field(self._agent, extra=goals)

    def distance(self, goal_xy: np.ndarray) -> float:
        return float(self.distances(np.atleast_2d(goal_xy))[0])

    def distances(self, goals_xy: np.ndarray) -> np.ndarray:
        goals = np.atleast_2d(np.asarray(goals_xy, dtype=float))
        if len(goals) == 0:
            return np.zeros(0)
        inside = goals[self.planner.frame.inside(self.planner.frame.to_cell(goals))]
        return self.planner.distances(self._field(inside if len(inside) else None), goals)

    def reachable(self, goals_xy: np.ndarray) -> np.ndarray:
        """``bool[K]``: a planner path from the agent to each of ``goals_xy (K, 2)`` exists
        (the agent's distance field is finite there; no path is traced)."""
        goals = np.atleast_2d(np.asarray(goals_xy, dtype=float))
        if len(goals) == 0:
            return np.zeros(0, dtype=bool)
        frame = self.planner.frame
        rc = frame.to_cell(goals)
        inside = frame.inside(rc)
        field = self._field(goals[inside] if inside.any() else None)
        if field is None:
            return np.zeros(len(goals), dtype=bool)
        return np.isfinite(field.at_cells(rc))

    def is_free(self, xy: np.ndarray) -> bool:
        return bool(self.planner.is_free_xy(np.asarray(xy, float))[0])

    def docking_points(self, center_xy: np.ndarray, r_min: float, r_max: float,
                       n_angles: int = 24, n_radii: int = 3) -> np.ndarray:
        """Free, reachable points on rings ``r_min..r_max`` around ``center_xy``, nearest first."""
        c = np.asarray(center_xy, dtype=float)[:2]
        radii = np.linspace(r_min, r_max, n_radii) if r_max > r_min else np.array([r_min])
        ang = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
        pts = (c + radii[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)[None]).reshape(-1, 2)
        pts = pts[self.planner.is_free_xy(pts)]
        if len(pts) == 0:
            return np.zeros((0, 2))
        d = self.distances(pts)
        keep = np.isfinite(d)
        order = np.argsort(d[keep], kind="stable")
        return pts[keep][order]
