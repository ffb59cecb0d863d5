"""The ground-truth navigable grid and geodesic distances on it (episodes, SPL, evaluation).

:class:`NavGrid` rasterises a :class:`~consistnav_bt.sim.spec.SceneSpec` at 0.05 m. A cell
is *free* when the exact distance from its centre to every obstacle footprint (walls,
furniture, the scene edge) is more than the agent radius — the same test the world uses
to accept a pose, so every free cell is a pose the agent can stand on.

Geodesic distances come from the fast marching method (scikit-fmm, second order) on the
free cells: the zero level set is a small circle around the source, so in open space the
field equals the Euclidean distance up to a few millimetres, and around walls it is the
length of the shortest path that keeps the agent clear of them. Cells the source cannot
reach are ``inf``.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import skfmm
from scipy import ndimage

from consistnav_bt.sim.geometry import BoxSet
from consistnav_bt.task import AGENT_RADIUS_M

RESOLUTION_M = 0.05
_CLEARANCE_CAP_M = 2.0


def clearance_field(boxes: BoxSet, origin, shape, res: float, cap: float = _CLEARANCE_CAP_M) -> np.ndarray:
    """Exact distance from each cell centre to the nearest box, capped at ``cap``.

    Each box only updates the window of cells within ``cap`` of it, so the cost grows with
    the number of boxes times their size, not with the grid area times the box count.
    """
    h, w = shape
    ox, oy = origin
    xs = ox + (np.arange(w) + 0.5) * res
    ys = oy + (np.arange(h) + 0.5) * res
    out = np.full(shape, cap, dtype=np.float64)
    for k, box in enumerate(boxes.boxes):
        bx0, by0, bx1, by1 = box.aabb()
        j0 = max(0, int(math.floor((bx0 - cap - ox) / res)))
        j1 = min(w, int(math.ceil((bx1 + cap - ox) / res)) + 1)
        i0 = max(0, int(math.floor((by0 - cap - oy) / res)))
        i1 = min(h, int(math.ceil((by1 + cap - oy) / res)) + 1)
        if j0 >= j1 or i0 >= i1:
            continue
        dx = xs[j0:j1][None, :] - box.center[0]
        dy = ys[i0:i1][:, None] - box.center[1]
        c, s = boxes.cos[k], boxes.sin[k]
        lx = np.abs(c * dx + s * dy) - box.half[0]
        ly = np.abs(-s * dx + c * dy) - box.half[1]
        d = np.hypot(np.maximum(lx, 0.0), np.maximum(ly, 0.0))
        np.minimum(out[i0:i1, j0:j1], d, out=out[i0:i1, j0:j1])
    return out


class NavGrid:
    """Free cells of a scene for an agent of ``agent_radius``; row ``i`` is y, column ``j`` is x.

    Build with :meth:`from_spec`. ``free[i, j]`` is True where the agent fits; ``clearance``
    holds the exact obstacle distance of each cell centre (capped at 2 m).
    """

    def __init__(self, free: np.ndarray, clearance: np.ndarray, origin, res: float = RESOLUTION_M,
                 agent_radius: float = AGENT_RADIUS_M):
        self.free = free
        self.clearance = clearance
        self.origin = (float(origin[0]), float(origin[1]))
        self.res = float(res)
        self.agent_radius = float(agent_radius)
        self._fields: OrderedDict[tuple[int, int], np.ndarray] = OrderedDict()
        self._labels: np.ndarray | None = None

    @classmethod
    def from_spec(cls, spec, agent_radius: float = AGENT_RADIUS_M, res: float = RESOLUTION_M) -> "NavGrid":
        """Rasterise ``spec``: free where the cell centre is more than ``agent_radius`` from everything."""
        x0, y0, x1, y1 = spec.bounds
        shape = (max(1, int(math.ceil((y1 - y0) / res))), max(1, int(math.ceil((x1 - x0) / res))))
        clearance = clearance_field(BoxSet(spec.obstacle_boxes()), (x0, y0), shape, res)
        return cls(clearance > agent_radius, clearance, (x0, y0), res, agent_radius)

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

    # --- coordinates --------------------------------------------------------------------

    def cell(self, xy) -> tuple[int, int]:
        """The ``(i, j)`` cell containing ``xy`` (may be outside the grid)."""
        x, y = float(xy[0]), float(xy[1])
        return int(math.floor((y - self.origin[1]) / self.res)), int(math.floor((x - self.origin[0]) / self.res))

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Vectorised :meth:`cell` for ``(K, 2)`` points."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        i = np.floor((xy[:, 1] - self.origin[1]) / self.res).astype(int)
        j = np.floor((xy[:, 0] - self.origin[0]) / self.res).astype(int)
        return i, j

    def xy(self, i, j) -> np.ndarray:
        """Centre(s) of cell(s) ``(i, j)`` as ``(..., 2)``."""
        i, j = np.asarray(i), np.asarray(j)
        return np.stack([self.origin[0] + (j + 0.5) * self.res, self.origin[1] + (i + 0.5) * self.res], axis=-1)

    def inside(self, i: int, j: int) -> bool:
        return 0 <= i < self.shape[0] and 0 <= j < self.shape[1]

    def is_free(self, xy) -> bool:
        """True if the cell containing ``xy`` is free."""
        i, j = self.cell(xy)
        return self.inside(i, j) and bool(self.free[i, j])

    def free_xy(self) -> np.ndarray:
        """Centres of all free cells, ``(N, 2)``, in row-major order."""
        i, j = np.nonzero(self.free)
        return self.xy(i, j)

    def nearest_free(self, xy, max_dist: float = 1.0) -> np.ndarray | None:
        """The centre of the free cell nearest ``xy`` within ``max_dist``, or None."""
        i, j = self.cell(xy)
        if self.inside(i, j) and self.free[i, j]:
            return self.xy(i, j)
        r = int(math.ceil(max_dist / self.res))
        i0, i1 = max(0, i - r), min(self.shape[0], i + r + 1)
        j0, j1 = max(0, j - r), min(self.shape[1], j + r + 1)
        if i0 >= i1 or j0 >= j1:
            return None
        ii, jj = np.nonzero(self.free[i0:i1, j0:j1])
        if len(ii) == 0:
            return None
        pts = self.xy(ii + i0, jj + j0)
        d = np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])
        k = int(np.argmin(d))
        return pts[k] if d[k] <= max_dist else None

    # --- connectivity and distances -------------------------------------------------------

    def labels(self) -> np.ndarray:
        """Connected components of free cells (8-connected), 0 for blocked cells."""
        if self._labels is None:
            self._labels, _ = ndimage.label(self.free, structure=np.ones((3, 3), dtype=int))
        return self._labels

    def largest_component(self) -> np.ndarray:
        """Mask of the largest connected free region."""
        lab = self.labels()
        if lab.max() == 0:
            return np.zeros_like(self.free)
        counts = np.bincount(lab.ravel())
        counts[0] = 0
        return lab == int(np.argmax(counts))

    def geodesic_from(self, xy) -> np.ndarray:
        """Geodesic distance (m) from ``xy`` to every cell centre; ``inf`` where unreachable.

        ``xy`` is snapped to the nearest free cell within 0.5 m; if there is none, every
        cell is ``inf``. Fields are cached per source cell (the last 16).
        """
        src = self.nearest_free(xy, 0.5)
        if src is None:
            return np.full(self.shape, np.inf)
        key = self.cell(src)
        if key in self._fields:
            self._fields.move_to_end(key)
            return self._fields[key]
        field = self._fmm(np.asarray(xy, dtype=float) if self.is_free(xy) else src, key)
        self._fields[key] = field
        if len(self._fields) > 16:
            self._fields.popitem(last=False)
        return field

    def _fmm(self, source_xy: np.ndarray, key: tuple[int, int]) -> np.ndarray:
        lab = self.labels()
        comp = lab == lab[key]
        i0, j0 = np.nonzero(comp)
        # Work on the component's bounding box (plus a margin): FMM cost follows the area.
        a0, a1 = max(0, i0.min() - 2), min(self.shape[0], i0.max() + 3)
        b0, b1 = max(0, j0.min() - 2), min(self.shape[1], j0.max() + 3)
        sub = comp[a0:a1, b0:b1]
        ii, jj = np.mgrid[a0:a1, b0:b1]
        pts = self.xy(ii, jj)
        r0 = self.res
        phi = np.hypot(pts[..., 0] - source_xy[0], pts[..., 1] - source_xy[1]) - r0
        phi = np.ma.MaskedArray(phi, mask=~sub)
        d = skfmm.distance(phi, dx=self.res, order=2)
        d = np.ma.filled(d, np.inf) + r0
        out = np.full(self.shape, np.inf)
        block = out[a0:a1, b0:b1]
        block[sub] = np.maximum(d[sub], 0.0)
        # Near the source the level-set start is the exact Euclidean distance.
        near = sub & (phi.data < self.res)
        block[near] = np.hypot(pts[..., 0] - source_xy[0], pts[..., 1] - source_xy[1])[near]
        return out

    def distance(self, a, b) -> float:
        """Geodesic distance from ``a`` to ``b`` (m); ``inf`` if ``b`` is blocked or unreachable."""
        i, j = self.cell(b)
        if not self.inside(i, j):
            return math.inf
        return float(self.geodesic_from(a)[i, j])

    def path(self, a, b) -> np.ndarray | None:
        """The shortest path from ``a`` to ``b`` as cell centres ``(N, 2)`` (a first), or None."""
        field = self.geodesic_from(a)
        i, j = self.cell(b)
        if not self.inside(i, j) or not np.isfinite(field[i, j]):
            return None
        out = [(i, j)]
        h, w = self.shape
        for _ in range(h * w):
            best, nxt = field[i, j], None
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    ni, nj = i + di, j + dj
                    if (di or dj) and 0 <= ni < h and 0 <= nj < w and field[ni, nj] < best:
                        best, nxt = field[ni, nj], (ni, nj)
            if nxt is None:
                break
            i, j = nxt
            out.append(nxt)
        cells = np.array(out[::-1])
        return self.xy(cells[:, 0], cells[:, 1])


def unreachable_rooms(spec, grid: NavGrid, min_fraction: float = 0.5) -> list[str]:
    """Names of rooms whose free floor is mostly cut off from the largest free region.

    A room counts as reachable when at least ``min_fraction`` of its free cells belong to
    the largest connected free region (a corner pocket behind a chair does not disqualify
    it); a room with no free cell at all is unreachable.
    """
    main = grid.largest_component()
    bad = []
    for r in spec.rooms:
        x0, y0, x1, y1 = r.rect
        i0, j0 = grid.cell((x0, y0))
        i1, j1 = grid.cell((x1, y1))
        i0, j0 = max(i0, 0), max(j0, 0)
        free = grid.free[i0:i1 + 1, j0:j1 + 1]
        n = int(free.sum())
        if n == 0 or main[i0:i1 + 1, j0:j1 + 1][free].sum() < min_fraction * n:
            bad.append(r.name)
    return bad


def distance_to_cells(grid: NavGrid, targets: np.ndarray) -> np.ndarray:
    """Geodesic distance from every free cell to the nearest cell of the ``targets`` mask.

    Multi-source fast marching; accurate to about half a cell (the zero level set runs
    between a target cell and its neighbours). Used to pick episode starts quickly; the
    episode's own geodesic is then measured exactly with :meth:`NavGrid.geodesic_from`.
    """
    targets = targets & grid.free
    if not targets.any():
        return np.full(grid.shape, np.inf)
    phi = np.where(targets, -0.5, 0.5) * grid.res
    d = skfmm.distance(np.ma.MaskedArray(phi, mask=~grid.free), dx=grid.res, order=1)
    out = np.ma.filled(d, np.inf).astype(float) + grid.res / 2
    out[targets] = 0.0
    lab = grid.labels()
    reach = np.isin(lab, np.unique(lab[targets]))
    out[~reach | ~grid.free] = np.inf
    return out
