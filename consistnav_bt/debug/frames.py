"""The frames level of a snapshot (format version 2): what the viewer page draws, tick by tick.

A v1-style snapshot stores the blackboard as *summaries*: a camera frame is its statistics,
a list longer than 8 is its head and tail, the candidate memory its top five rows, and the
occupancy map is an object the summary can only name. That is enough for ``replay``, not for
a picture. Recorded with ``SnapshotRecorder(..., frames=True)`` (``trial --snapshots all
--frames``), every tick line also carries a ``view`` object, built here by
:class:`ViewCapture` from the same blackboard the recorder reads::

    "view": {
      "frame": "/9j/4AAQ...",                      # the camera image, JPEG, base64
      "boxes": [[x0, y0, x1, y1, "chair", 0.81]],  # this tick's detections, in frame pixels
      "grid": {"origin": [x, y], "cell": 0.1, "shape": [rows, cols]},  # once, when the map appears
      "map": [r0, c0, rows, cols, "AAVVqq..."],    # the rectangle of map cells that changed
      "frontiers": [[x, y, size, value, distance]],                    # every frontier
      "candidates": {"size": n, "full": true, "columns": [...], "rows": [[...]]}  # every candidate
    }

Each part is present only at ticks where it changed (``frame`` and ``boxes`` whenever
``/obs/rgb`` holds a new image), so the state at tick N is folded from ticks 0..N like the
blackboard itself. Without ``frames=True`` nothing here runs and a tick costs what it cost
in version 1.

The camera frame
    ``/obs/rgb`` (H x W x 3, uint8, RGB) resized with :func:`cv2.resize` (area filter) to
    :data:`FRAME_WIDTH` pixels wide (the height keeps the aspect: 160 x 120 for the 320 x 240
    camera) and JPEG-encoded at :data:`JPEG_QUALITY`, then base64: a few kB a tick.
    ``boxes`` are ``/perception/detections``' pixel boxes scaled to that size.

The map
    ``/map/occupancy`` (an :class:`~consistnav_bt.stack.mapping.occupancy.OccupancyMap`) reduced
    to cells of :data:`MAP_CELL_M` metres (0.1 m: 2 x 2 cells of the 0.05 m grid), each one of
    :data:`UNKNOWN` (0), :data:`FREE` (1, explored and not occupied) or :data:`OCCUPIED` (2,
    any fine cell occupied). ``grid`` gives the reduced grid's world origin (the corner of
    cell (0, 0)), its cell size and shape; row ``r``, column ``c`` covers
    ``x in [ox + c*cell, ox + (c+1)*cell)``, ``y in [oy + r*cell, ...)``. ``map`` is the
    smallest rectangle holding every cell that changed this tick, its cells row-major, four
    to a byte (cell ``k`` in bits ``2*(k%4)``, low bits first), base64. Only the map's
    explored window is compared, so the cost follows the explored area, not the grid.

Frontiers and candidates
    ``frontiers``: every ``/map/frontiers`` entry as ``[x, y, size, value, distance]``
    (non-finite numbers as null). ``candidates``: the candidates of ``/memory/pcm`` as rows
    of :data:`CANDIDATE_COLUMNS` (``tier`` is the confidence tier's name; ``f`` the failure
    flag, ``u`` the step the cooldown ends, ``dock_x``/``dock_y`` the docking point or null;
    numbers rounded to 3 decimals): the whole table the first time (``"full": true``, with
    ``columns``), then only the rows that changed or are new, with the new ``size`` (the
    memory never removes a candidate, and ids are stable). Looked at only when the memory's
    ``snapshot_revision`` counter moved, as the recorder does; a few rows change a tick where
    the memory holds hundreds.

:func:`map_at`, :func:`candidates_at` and :func:`unpack_cells` read the map and the table
back (tests and tools); the viewer's JavaScript does the same in the page.
"""

from __future__ import annotations

import base64
import math
from typing import Any

import numpy as np

#: Width of a recorded camera frame in pixels (the height keeps the camera's aspect).
FRAME_WIDTH = 160
#: JPEG quality of recorded frames (0-100).
JPEG_QUALITY = 70
#: Side of a recorded map cell in metres.
MAP_CELL_M = 0.1
#: Map cell values.
UNKNOWN, FREE, OCCUPIED = 0, 1, 2
#: Columns of ``view.candidates``.
CANDIDATE_COLUMNS = ("id", "x", "y", "c_hat", "s", "m_plus", "m_minus", "n", "iota_bar", "pi",
                     "tier", "f", "u", "fail_count", "dock_x", "dock_y")


def recording_info(frames: bool) -> dict[str, Any]:
    """The v2 header's ``recording`` object: what this file's ticks hold beyond v1."""
    if not frames:
        return {"frames": False}
    return {"frames": True, "frame_width": FRAME_WIDTH, "jpeg_quality": JPEG_QUALITY,
            "map_cell_m": MAP_CELL_M}


# -- the camera frame ----------------------------------------------------------------------

def encode_frame(rgb: Any, width: int = FRAME_WIDTH, quality: int = JPEG_QUALITY) -> tuple[str, int, int] | None:
    """``(base64 JPEG, width, height)`` of an RGB image downsampled to ``width``; None if
    ``rgb`` is not an H x W x 3 (or 4) uint8 image."""
    import cv2

    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] not in (3, 4) \
            or rgb.dtype != np.uint8 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
        return None
    h, w = rgb.shape[:2]
    fw = max(1, min(int(width), w))
    fh = max(1, int(round(h * fw / w)))
    small = cv2.resize(rgb[:, :, :3], (fw, fh), interpolation=cv2.INTER_AREA) if (fw, fh) != (w, h) else rgb[:, :, :3]
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(small[:, :, ::-1]),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        return None
    return base64.b64encode(buf.tobytes()).decode("ascii"), fw, fh


def detection_boxes(detections: Any, sx: float, sy: float) -> list[list[Any]]:
    """``[[x0, y0, x1, y1, category, score], ...]`` of detections, boxes scaled by ``sx, sy``."""
    out = []
    for det in detections or ():
        box = getattr(det, "box", None)
        if box is None or len(box) != 4:
            continue
        try:
            x0, y0, x1, y1 = (float(v) for v in box)
        except (TypeError, ValueError):
            continue
        score = getattr(det, "score", None)
        out.append([round(x0 * sx, 1), round(y0 * sy, 1), round(x1 * sx, 1), round(y1 * sy, 1),
                    str(getattr(det, "category", "")), _num(score)])
    return out


# -- frontiers and candidates ----------------------------------------------------------------

def _num(v: Any, digits: int = 3) -> float | int | None:
    """A JSON-safe rounded number (null for non-finite or non-numbers)."""
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(x):
        return None
    return round(x, digits)


def frontier_rows(frontiers: Any) -> list[list[Any]]:
    """Every frontier as ``[x, y, size, value, distance]``."""
    rows = []
    for f in frontiers or ():
        wp = getattr(f, "waypoint", None)
        if wp is None:
            if isinstance(f, (tuple, list)) and len(f) >= 2:
                wp = f
            else:
                continue
        try:
            x, y = float(wp[0]), float(wp[1])
        except (TypeError, ValueError, IndexError):
            continue
        size = getattr(f, "size", None)
        rows.append([_num(x), _num(y), int(size) if isinstance(size, (int, np.integer)) else _num(size),
                     _num(getattr(f, "value", None)), _num(getattr(f, "distance", None))])
    return rows


_NUMERIC = ("c_hat", "s", "m_plus", "m_minus", "n", "iota_bar", "pi", "f", "u", "fail_count")


def candidate_arrays(pcm: Any) -> tuple[np.ndarray, np.ndarray] | None:
    """``(numbers, tiers)`` of every candidate of a
    :class:`~consistnav_bt.algo.memory.CandidateMemory`: an ``n x 15`` float matrix of
    :data:`CANDIDATE_COLUMNS` but ``tier`` (rounded to 3 decimals; NaN for no docking point)
    and the tiers (0 low, 1 medium, 2 high). None for anything else."""
    try:
        n = len(pcm)
        mu = np.asarray(pcm.mu, dtype=float).reshape(-1, 2)[:n]
        fields = [np.asarray(getattr(pcm, name), dtype=float).reshape(-1)[:n] for name in _NUMERIC]
        dock = np.asarray(pcm.dock, dtype=float).reshape(-1, 2)[:n]
    except (AttributeError, TypeError, ValueError):
        return None
    from consistnav_bt.algo.memory import confidence_tier

    numbers = np.column_stack([np.arange(n, dtype=float), mu[:, 0], mu[:, 1], *fields, dock[:, 0], dock[:, 1]])
    tiers = np.asarray(confidence_tier(fields[0]), dtype=np.int64).reshape(-1)
    return np.round(numbers, 3), tiers


def candidate_rows(numbers: np.ndarray, tiers: np.ndarray, index: Any = None) -> list[list[Any]]:
    """Rows of :data:`CANDIDATE_COLUMNS` for the candidates ``index`` (default: all)."""
    from consistnav_bt.algo.memory import TIER_NAMES

    idx = np.arange(len(numbers)) if index is None else np.asarray(index, dtype=np.int64)
    rows = []
    for i, r in zip(idx.tolist(), numbers[idx].tolist()):
        rows.append([int(r[0]), r[1], r[2], r[3], r[4], int(r[5]), int(r[6]), r[7], r[8], r[9],
                     TIER_NAMES[int(tiers[i])], int(r[10]), int(r[11]), int(r[12]),
                     None if r[13] != r[13] else r[13], None if r[14] != r[14] else r[14]])
    return rows


def candidate_table(pcm: Any) -> dict[str, Any] | None:
    """Every candidate of a :class:`~consistnav_bt.algo.memory.CandidateMemory` as a table
    (:data:`CANDIDATE_COLUMNS`, rows by id); None for anything else."""
    got = candidate_arrays(pcm)
    if got is None:
        return None
    numbers, tiers = got
    return {"size": len(numbers), "columns": list(CANDIDATE_COLUMNS), "rows": candidate_rows(numbers, tiers)}


class CandidateRows:
    """The candidates part of ``view``: the whole table once (``"full": true``), then only the
    rows that changed or are new (candidates are never removed; ids are stable)."""

    def __init__(self) -> None:
        self._pcm: Any = None
        self._rev: Any = None
        self._numbers: np.ndarray | None = None
        self._tiers: np.ndarray | None = None

    def capture(self, pcm: Any, view: dict[str, Any]) -> None:
        rev = getattr(pcm, "snapshot_revision", None)
        if pcm is self._pcm and rev is not None and rev == self._rev:
            return
        got = candidate_arrays(pcm)
        if got is None:
            return
        numbers, tiers = got
        old, old_tiers = self._numbers, self._tiers
        full = pcm is not self._pcm or old is None or len(numbers) < len(old)
        self._pcm, self._rev, self._numbers, self._tiers = pcm, rev, numbers, tiers
        if full:
            view["candidates"] = {"size": len(numbers), "full": True, "columns": list(CANDIDATE_COLUMNS),
                                  "rows": candidate_rows(numbers, tiers)}
            return
        k = len(old)
        same = (numbers[:k] == old) | (np.isnan(numbers[:k]) & np.isnan(old))
        changed = np.flatnonzero(~same.all(axis=1) | (tiers[:k] != old_tiers))
        idx = np.concatenate([changed, np.arange(k, len(numbers))])
        if len(idx):
            view["candidates"] = {"size": len(numbers), "rows": candidate_rows(numbers, tiers, idx)}


def candidates_at(ticks: Any, index: int) -> dict[str, Any] | None:
    """The candidate table after tick ``index``, folded from the ticks' views (a full table,
    then the rows each tick changed), as :func:`candidate_table` makes it; None if none."""
    rows: dict[int, list] = {}
    table = None
    for tick in list(ticks)[: index + 1]:
        part = (getattr(tick, "view", None) or {}).get("candidates")
        if part is None:
            continue
        if part.get("full") or table is None:
            rows = {}
            table = {"size": 0, "columns": list(part.get("columns") or CANDIDATE_COLUMNS)}
        rows.update({r[0]: r for r in part["rows"]})
        table["size"] = part["size"]
    if table is None:
        return None
    table["rows"] = [rows[k] for k in sorted(rows)]
    return table


# -- the map ----------------------------------------------------------------------------------

def pack_cells(cells: np.ndarray) -> str:
    """Cells (values 0..3) row-major, four to a byte, low bits first, as base64."""
    flat = np.asarray(cells, dtype=np.uint8).reshape(-1)
    pad = (-len(flat)) % 4
    if pad:
        flat = np.concatenate([flat, np.zeros(pad, dtype=np.uint8)])
    q = flat.reshape(-1, 4)
    packed = q[:, 0] | (q[:, 1] << 2) | (q[:, 2] << 4) | (q[:, 3] << 6)
    return base64.b64encode(packed.astype(np.uint8).tobytes()).decode("ascii")


def unpack_cells(text: str, count: int) -> np.ndarray:
    """The inverse of :func:`pack_cells`: ``count`` cell values (uint8)."""
    raw = np.frombuffer(base64.b64decode(text), dtype=np.uint8)
    out = np.stack([raw & 3, (raw >> 2) & 3, (raw >> 4) & 3, (raw >> 6) & 3], axis=1).reshape(-1)
    return out[:count].copy()


def _any_blocks(a: np.ndarray, f: int) -> np.ndarray:
    """``a`` (bool) reduced by ``any`` over ``f x f`` blocks (padded with False to a multiple
    of ``f``): an OR of the ``f*f`` strided views, much faster than a reshaped ``any``."""
    h, w = a.shape
    ph, pw = (-h) % f, (-w) % f
    if ph or pw:
        a = np.pad(a, ((0, ph), (0, pw)))
    if f == 1:
        return a.copy()
    out = a[0::f, 0::f].copy()
    for i in range(f):
        for j in range(f):
            if i or j:
                out |= a[i::f, j::f]
    return out


def coarse_cells(occupancy: Any, factor: int, window: tuple[int, int, int, int]) -> np.ndarray:
    """The reduced cells (:data:`UNKNOWN`/:data:`FREE`/:data:`OCCUPIED`) of the fine-cell
    ``window`` ``(r0, r1, c0, c1)``, whose corners are multiples of ``factor``."""
    r0, r1, c0, c1 = window
    sl = (slice(r0, r1), slice(c0, c1))
    occ = occupancy.evidence[sl] > 0
    blocked = getattr(occupancy, "blocked", None)
    if blocked is not None:
        occ |= blocked[sl]
    out = _any_blocks(np.asarray(occupancy.explored[sl], dtype=bool), factor).view(np.uint8)
    out[_any_blocks(occ, factor)] = OCCUPIED
    return out


class MapDeltas:
    """The map part of ``view``: the grid once, then the changed rectangle per tick."""

    def __init__(self, cell_m: float = MAP_CELL_M):
        self.cell_m = float(cell_m)
        self._map: Any = None
        self._version: Any = None
        self._factor = 1
        self._cells: np.ndarray | None = None

    def capture(self, occupancy: Any, view: dict[str, Any]) -> None:
        """Add ``grid`` and/or ``map`` to ``view`` when the map appeared or changed."""
        frame = getattr(occupancy, "frame", None)
        if frame is None or not hasattr(occupancy, "evidence") or not hasattr(occupancy, "explored"):
            return
        if occupancy is not self._map:
            res = float(frame.resolution)
            self._factor = f = max(1, int(round(self.cell_m / res)))
            h, w = occupancy.evidence.shape
            self._cells = np.zeros((-(-h // f), -(-w // f)), dtype=np.uint8)
            self._map, self._version = occupancy, None
            view["grid"] = {"origin": [round(float(frame.origin[0]), 4), round(float(frame.origin[1]), 4)],
                            "cell": round(res * f, 6), "shape": list(self._cells.shape)}
        version = getattr(occupancy, "version", None)
        if version is not None and version == self._version:
            return
        # one update since the last tick: it touched last_dirty only; else the explored window
        one = version is not None and self._version is not None and version == self._version + 1
        self._version = version
        win = getattr(occupancy, "last_dirty", None) if one else None
        if win is None:
            win = getattr(occupancy, "explored_window", None)
        h, w = occupancy.evidence.shape
        if win is None:
            return
        f = self._factor
        r0, c0 = (win.r0 // f) * f, (win.c0 // f) * f
        r1, c1 = min(h, -(-win.r1 // f) * f), min(w, -(-win.c1 // f) * f)
        if r1 <= r0 or c1 <= c0:
            return
        new = coarse_cells(occupancy, f, (r0, r1, c0, c1))
        R0, C0 = r0 // f, c0 // f
        old = self._cells[R0:R0 + new.shape[0], C0:C0 + new.shape[1]]
        diff = new != old
        if not diff.any():
            return
        rows = np.flatnonzero(diff.any(axis=1))
        cols = np.flatnonzero(diff.any(axis=0))
        a, b = int(rows[0]), int(rows[-1]) + 1
        c, d = int(cols[0]), int(cols[-1]) + 1
        old[a:b, c:d] = new[a:b, c:d]
        view["map"] = [R0 + a, C0 + c, b - a, d - c, pack_cells(new[a:b, c:d])]


class ViewCapture:
    """Builds each tick's ``view`` from the blackboard (see the module docstring).

    Call :meth:`capture` once per recorded tick with the blackboard storage; it returns the
    ``view`` dict, or None when nothing the page draws changed.
    """

    def __init__(self, frame_width: int = FRAME_WIDTH, quality: int = JPEG_QUALITY,
                 map_cell_m: float = MAP_CELL_M):
        self.frame_width = int(frame_width)
        self.quality = int(quality)
        self._rgb: Any = None
        self._maps = MapDeltas(map_cell_m)
        self._frontiers_obj: Any = None
        self._frontiers: list | None = None
        self._candidates = CandidateRows()

    def capture(self, store: dict[str, Any]) -> dict[str, Any] | None:
        view: dict[str, Any] = {}
        rgb = store.get("/obs/rgb")
        if rgb is not None and rgb is not self._rgb:
            self._rgb = rgb
            frame = encode_frame(rgb, self.frame_width, self.quality)
            if frame is not None:
                text, fw, fh = frame
                view["frame"] = text
                view["boxes"] = detection_boxes(store.get("/perception/detections"),
                                                fw / rgb.shape[1], fh / rgb.shape[0])
        occupancy = store.get("/map/occupancy")
        if occupancy is not None:
            self._maps.capture(occupancy, view)
        frontiers = store.get("/map/frontiers")
        if frontiers is not self._frontiers_obj or frontiers is None:
            self._frontiers_obj = frontiers
            rows = frontier_rows(frontiers)
            if rows != self._frontiers:
                self._frontiers = rows
                view["frontiers"] = rows
        pcm = store.get("/memory/pcm")
        if pcm is not None:
            self._candidates.capture(pcm, view)
        return view or None


# -- reading back -------------------------------------------------------------------------------

def apply_map(cells: np.ndarray, delta: list[Any]) -> None:
    """Write one ``view.map`` rectangle into ``cells`` (the reduced grid), in place."""
    r0, c0, h, w, text = delta
    cells[r0:r0 + h, c0:c0 + w] = unpack_cells(text, h * w).reshape(h, w)


def map_at(ticks: Any, index: int) -> tuple[dict[str, Any] | None, np.ndarray | None]:
    """``(grid, cells)`` of the map after tick ``index``, folded from the ticks' views
    (``ticks``: :class:`~consistnav_bt.debug.reader.Tick` s); ``(None, None)`` if no map."""
    grid, cells = None, None
    for tick in list(ticks)[: index + 1]:
        view = getattr(tick, "view", None) or {}
        if "grid" in view:
            grid = view["grid"]
            cells = np.zeros(tuple(grid["shape"]), dtype=np.uint8)
        if "map" in view and cells is not None:
            apply_map(cells, view["map"])
    return grid, cells
