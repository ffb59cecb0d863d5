"""The procedural ``apartment`` generator: ProcTHOR-like apartments, deterministic for a seed.

``generate(seed, **params)`` builds a :class:`~consistnav_bt.sim.spec.SceneSpec` in four
stages, each a small pure function of a seeded ``random.Random``:

1. **Floor plan** (:func:`split_rooms`): a rectangular interior of ``size_range`` metres a
   side is split recursively (binary space partition, always across the longer side, at
   35-65%) until it has ``n_rooms`` rooms no narrower than ``min_room_side``.
2. **Room types** (:func:`assign_types`): the largest room is the living room, the
   smallest the bathroom, the most elongated of the rest the hallway (from five rooms on),
   the others bedrooms and a kitchen.
3. **Doors** (:func:`place_doors`): a random spanning tree over the rooms that share a wall
   long enough for a door, grown from the living room, so every room is reachable; extra
   doors (not into bathrooms) with probability ``extra_door_rate`` make loops.
4. **Furniture** (:func:`furnish`): each room type has a recipe — a toilet in the bathroom,
   a bed in each bedroom, a sofa facing a TV in the living room, chairs around a table in
   the kitchen, plants in corners — plus look-alike distractors drawn with probability
   ``distractor_rate`` and optional furniture with probability ``furniture_density``.
   Floor objects keep ``clearance`` metres from each other (a table and its chairs are one
   group) and stay out of a keep-out zone in front of every door; sizes and colours are
   drawn per instance from :mod:`consistnav_bt.sim.objects`.

Last, the ground-truth grid checks the result: an object that cuts a room off, or a target
the agent could not get within 1 m of, is removed (this rarely triggers). The same seed and
params give the same scene, and so the same :meth:`SceneSpec.hash`, on every machine.
"""

from __future__ import annotations

import difflib
import math
import random
from dataclasses import dataclass

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.sim import objects as objlib
from consistnav_bt.sim.geometry import Box2D, BoxSet, points_boxes_distance
from consistnav_bt.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec, make_spec

#: The generator's parameters and their defaults (documented in docs/scenes.md).
DEFAULT_PARAMS: dict = {
    "n_rooms": 4,               # rooms to split the interior into (1-8)
    "size_range": [6.0, 9.0],   # metres, each side of the apartment drawn from this range
    "min_room_side": 2.2,       # metres, no room narrower than this
    "furniture_density": 0.5,   # 0-1, probability of each optional piece of furniture
    "distractor_rate": 0.5,     # 0-1, probability of each look-alike distractor
    "extra_door_rate": 0.25,    # 0-1, probability of a door beyond the spanning tree
    "door_width": 0.9,          # metres, clear opening
    "clearance": 0.45,          # metres kept free between floor objects (agent is 0.36 wide)
    "wall_height": 2.5,         # metres
    "wall_thickness": 0.1,      # metres
}

_TYPE_ORDER = ("living_room", "bedroom", "bathroom", "kitchen", "hallway", "bedroom", "bathroom", "bedroom")
_SNAP = 0.05


def _snap(v: float, step: float = _SNAP) -> float:
    return round(round(v / step) * step, 6)


#: ``param -> (low, high, integer)``: the inclusive range of each numeric param (one source
#: of truth for :func:`param_problems`, the suite checks and docs/scenes.md's table).
PARAM_RANGES: dict[str, tuple[float, float, bool]] = {
    "n_rooms": (1, 8, True),
    "min_room_side": (1.2, 6.0, False),
    "furniture_density": (0.0, 1.0, False),
    "distractor_rate": (0.0, 1.0, False),
    "extra_door_rate": (0.0, 1.0, False),
    "door_width": (0.45, 2.0, False),
    "clearance": (0.37, 2.0, False),
    "wall_height": (1.5, 5.0, False),
    "wall_thickness": (0.02, 0.5, False),
}

#: The range of each side of ``size_range`` (metres).
SIZE_RANGE_LIMITS = (2.0, 40.0)


def param_problems(params: dict) -> list[tuple[str, str]]:
    """Every problem of a ``params`` mapping, as ``(param, message)``; ``[]`` when it is valid.

    Each param is checked on its own (an unknown name, a value out of its range), so a
    suite can report all of them at once, each at its own key.
    """
    out: list[tuple[str, str]] = []
    for key in params:
        if key not in DEFAULT_PARAMS:
            close = difflib.get_close_matches(str(key), list(DEFAULT_PARAMS), n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            out.append((key, f"unknown apartment generator param '{key}'; {hint}known params: "
                             f"{', '.join(DEFAULT_PARAMS)}"))
    for key, (lo, hi, integer) in PARAM_RANGES.items():
        if key not in params:
            continue
        v = params[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not float(v).is_integer()) \
                or not math.isfinite(v) or not lo <= v <= hi:
            kind = "an integer" if integer else "a number"
            out.append((key, f"apartment param '{key}' must be {kind} in [{lo}, {hi}], got {v!r}"))
    if "size_range" in params:
        sr = params["size_range"]
        lo, hi = SIZE_RANGE_LIMITS
        if not isinstance(sr, (list, tuple)) or len(sr) != 2 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in sr) \
                or not lo <= sr[0] <= sr[1] <= hi:
            out.append(("size_range", f"apartment param 'size_range' must be [min, max] metres with "
                                      f"{lo:g} <= min <= max <= {hi:g}, got {sr!r}"))
    return out


def check_params(params: dict) -> dict:
    """Defaults filled in and every value checked; raises :class:`InputError` on a bad one."""
    problems = param_problems(params)
    if problems:
        raise InputError(problems[0][1], code="bad-param")
    p = {**DEFAULT_PARAMS, **params}
    out = {key: int(p[key]) if integer else float(p[key]) for key, (_, _, integer) in PARAM_RANGES.items()}
    out["size_range"] = [float(p["size_range"][0]), float(p["size_range"][1])]
    return out


# --- 1. floor plan ---------------------------------------------------------------------------

def split_rooms(rng: random.Random, width: float, depth: float, n: int, min_side: float) -> list[tuple]:
    """Binary space partition of ``[0, width] x [0, depth]`` into up to ``n`` rectangles."""
    rects = [(0.0, 0.0, width, depth)]
    while len(rects) < n:
        order = sorted(range(len(rects)), key=lambda k: -(rects[k][2] - rects[k][0]) * (rects[k][3] - rects[k][1]))
        for k in order:
            x0, y0, x1, y1 = rects[k]
            along_x = (x1 - x0) >= (y1 - y0)
            lo, hi = (x0, x1) if along_x else (y0, y1)
            if hi - lo < 2 * min_side:
                continue
            cut = _snap(lo + (hi - lo) * rng.uniform(0.35, 0.65), 0.1)
            cut = min(max(cut, _snap(lo + min_side + 0.05, 0.1)), _snap(hi - min_side - 0.05, 0.1))
            a, b = ((x0, y0, cut, y1), (cut, y0, x1, y1)) if along_x else ((x0, y0, x1, cut), (x0, cut, x1, y1))
            rects[k:k + 1] = [a, b]
            break
        else:
            break
    return rects


# --- 2. room types ---------------------------------------------------------------------------

def assign_types(rects: list[tuple]) -> list[str]:
    """Room types by size and shape (see the module docstring), in ``rects`` order."""
    n = len(rects)
    types = list(_TYPE_ORDER[:n])
    area = [(r[2] - r[0]) * (r[3] - r[1]) for r in rects]
    aspect = [max(r[2] - r[0], r[3] - r[1]) / min(r[2] - r[0], r[3] - r[1]) for r in rects]
    out: list[str | None] = [None] * n
    left = sorted(range(n), key=lambda k: (-area[k], k))
    out[left.pop(0)] = types.pop(0)
    if "bathroom" in types:
        out[left.pop(-1)] = "bathroom"
        types.remove("bathroom")
    if "hallway" in types:
        k = max(left, key=lambda k: (aspect[k], -k))
        out[k] = "hallway"
        left.remove(k)
        types.remove("hallway")
    for k, t in zip(left, types):
        out[k] = t
    return out  # type: ignore[return-value]


def room_names(types: list[str]) -> list[str]:
    """``living_room``, ``bedroom``, ``bedroom_2``, ... in order."""
    seen: dict[str, int] = {}
    out = []
    for t in types:
        seen[t] = seen.get(t, 0) + 1
        out.append(t if seen[t] == 1 else f"{t}_{seen[t]}")
    return out


# --- 3. doors --------------------------------------------------------------------------------

def shared_edges(rooms: list[RoomSpec], min_len: float) -> list[tuple[int, int, bool, float, float, float]]:
    """Pairs of rooms sharing a wall stretch of at least ``min_len``: ``(a, b, horizontal, c, lo, hi)``."""
    out = []
    for a in range(len(rooms)):
        for b in range(a + 1, len(rooms)):
            ra, rb = rooms[a].rect, rooms[b].rect
            for ca, cb in ((ra[2], rb[0]), (ra[0], rb[2])):
                if abs(ca - cb) < 1e-6:
                    lo, hi = max(ra[1], rb[1]), min(ra[3], rb[3])
                    if hi - lo >= min_len:
                        out.append((a, b, False, ca, lo, hi))
            for ca, cb in ((ra[3], rb[1]), (ra[1], rb[3])):
                if abs(ca - cb) < 1e-6:
                    lo, hi = max(ra[0], rb[0]), min(ra[2], rb[2])
                    if hi - lo >= min_len:
                        out.append((a, b, True, ca, lo, hi))
    return out


def place_doors(rng: random.Random, rooms: list[RoomSpec], door_width: float,
                extra_rate: float) -> list[DoorSpec] | None:
    """Doors on a random spanning tree from the living room plus extras; None if a room is isolated."""
    edges = shared_edges(rooms, door_width + 0.5)
    if not rooms:
        return []
    connected = {0}
    chosen = []
    while len(connected) < len(rooms):
        frontier = [e for e in edges if (e[0] in connected) != (e[1] in connected)]
        if not frontier:
            return None
        e = frontier[rng.randrange(len(frontier))]
        chosen.append(e)
        connected |= {e[0], e[1]}
    for e in edges:
        if e in chosen or "bathroom" in (rooms[e[0]].type, rooms[e[1]].type):
            continue
        if rng.random() < extra_rate:
            chosen.append(e)
    doors = []
    for _, _, horizontal, c, lo, hi in chosen:
        margin = door_width / 2 + 0.2
        along = _snap(rng.uniform(lo + margin, hi - margin))
        doors.append(DoorSpec((along, c) if horizontal else (c, along), door_width, horizontal))
    return doors


# --- 4. furniture ----------------------------------------------------------------------------

@dataclass
class _Placed:
    obj: ObjectSpec
    group: int
    essential: bool


class _Furnisher:
    """Places objects room by room with clearances; see :func:`furnish`."""

    def __init__(self, rng: random.Random, rooms: list[RoomSpec], doors: list[DoorSpec], p: dict):
        self.rng, self.rooms, self.doors, self.p = rng, rooms, doors, p
        self.t = p["wall_thickness"]
        self.placed: list[_Placed] = []
        self.group = 0
        self.keepout = [self._door_zone(d) for d in doors]

    def _door_zone(self, d: DoorSpec) -> Box2D:
        half_along = d.width / 2 + 0.15
        half_across = 0.85
        return Box2D(d.at, (half_along, half_across) if d.horizontal else (half_across, half_along))

    def _draw(self, cat: str) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        lo, hi = objlib.SIZE_RANGE[cat]
        size = tuple(_snap(self.rng.uniform(a, b), 0.01) for a, b in zip(lo, hi))
        pal = objlib.PALETTE[cat]
        return size, pal[self.rng.randrange(len(pal))]

    def _interior(self, room: RoomSpec) -> tuple[float, float, float, float]:
        x0, y0, x1, y1 = room.rect
        g = self.t / 2 + 0.01
        return x0 + g, y0 + g, x1 - g, y1 - g

    def _fits(self, room: RoomSpec, obj: ObjectSpec, group: int | None) -> bool:
        fp = obj.footprint()
        bx0, by0, bx1, by1 = fp.aabb()
        ix0, iy0, ix1, iy1 = self._interior(room)
        tol = 0.006  # centres are snapped to 0.01 m; the interior keeps 0.01 m off the wall
        if bx0 < ix0 - tol or by0 < iy0 - tol or bx1 > ix1 + tol or by1 > iy1 + tol:
            return False
        if any(_aabb_overlap(fp.aabb(), z.aabb(), 0.0) for z in self.keepout):
            return False
        wall_mounted = objlib.is_wall_mounted(obj.category)
        if not wall_mounted:
            # each side either touches the wall or leaves a passage: no slot the agent cannot use
            for gap in (bx0 - ix0, by0 - iy0, ix1 - bx1, iy1 - by1):
                if 0.02 < gap < self.p["clearance"]:
                    return False
        for q in self.placed:
            if q.group == group and group is not None:
                if _aabb_overlap(fp.aabb(), q.obj.footprint().aabb(), -0.005):
                    return False
                continue
            other_wall = objlib.is_wall_mounted(q.obj.category)
            if wall_mounted != other_wall:
                low = q.obj if other_wall is False else obj
                high = obj if other_wall is False else q.obj
                if low.z + low.size[2] < high.z - 0.05:
                    continue  # a picture may hang above a sofa, not behind a TV
                gap = 0.05
            else:
                gap = 0.05 if wall_mounted else self.p["clearance"]
            if _aabb_overlap(fp.aabb(), q.obj.footprint().aabb(), gap):
                return False
        return True

    def _add(self, room: RoomSpec, cat: str, center, yaw: float, size, color, group: int | None = None,
             essential: bool = False) -> ObjectSpec | None:
        z = objlib.DEFAULT_ELEVATION.get(cat, 0.0)
        obj = ObjectSpec(0, cat, (_snap(center[0], 0.01), _snap(center[1], 0.01)), size, yaw, color, room.name, z)
        if not self._fits(room, obj, group):
            return None
        self.placed.append(_Placed(obj, self.group if group is None else group, essential))
        if group is None:
            self.group += 1
        return obj

    def against_wall(self, room: RoomSpec, cat: str, side: int | None = None, corner: bool = False,
                     essential: bool = False, tries: int = 30) -> ObjectSpec | None:
        """Back against one of the room's walls (0 south, 1 east, 2 north, 3 west), facing in."""
        size, color = self._draw(cat)
        w, d, _ = size
        ix0, iy0, ix1, iy1 = self._interior(room)
        for _ in range(tries):
            s = self.rng.randrange(4) if side is None else side
            normal = ((0, 1), (-1, 0), (0, -1), (1, 0))[s]
            yaw = math.atan2(normal[1], normal[0])
            if s in (0, 2):
                lo, hi = ix0 + w / 2, ix1 - w / 2
                y = iy0 + d / 2 if s == 0 else iy1 - d / 2
                if hi < lo:
                    continue
                x = self._along(lo, hi, corner)
            else:
                lo, hi = iy0 + w / 2, iy1 - w / 2
                x = ix1 - d / 2 if s == 1 else ix0 + d / 2
                if hi < lo:
                    continue
                y = self._along(lo, hi, corner)
            obj = self._add(room, cat, (x, y), yaw, size, color, essential=essential)
            if obj is not None:
                return obj
        return None

    def _along(self, lo: float, hi: float, corner: bool) -> float:
        """A position along a wall: flush into a corner, or far enough from both to pass."""
        c = self.p["clearance"]
        if corner or hi - lo < 2 * c or self.rng.random() < 0.4:
            return lo if self.rng.random() < 0.5 else hi
        return self.rng.uniform(lo + c, hi - c)

    def free_standing(self, room: RoomSpec, cat: str, margin: float = 0.8, essential: bool = False,
                      tries: int = 30):
        size, color = self._draw(cat)
        ix0, iy0, ix1, iy1 = self._interior(room)
        for _ in range(tries):
            yaw = self.rng.choice((0.0, math.pi / 2))
            w, d = size[0], size[1]
            ex, ey = (d / 2, w / 2) if yaw == 0.0 else (w / 2, d / 2)
            lo_x, hi_x = ix0 + ex + margin, ix1 - ex - margin
            lo_y, hi_y = iy0 + ey + margin, iy1 - ey - margin
            if hi_x < lo_x or hi_y < lo_y:
                continue
            obj = self._add(room, cat, (self.rng.uniform(lo_x, hi_x), self.rng.uniform(lo_y, hi_y)), yaw, size,
                            color, essential=essential)
            if obj is not None:
                return obj
        return None

    def table_with_chairs(self, room: RoomSpec, n_chairs: int, essential: bool = False) -> None:
        """A free-standing table and up to ``n_chairs`` chairs facing it (one group)."""
        table = self.free_standing(room, "table", margin=0.75, essential=essential)
        if table is None:
            return
        g = self.placed[-1].group
        w, d, _ = table.size
        c, s = math.cos(table.yaw), math.sin(table.yaw)
        size, color = self._draw("chair")
        # chair slots: along the table's two long sides (its +-y), then its ends (+-x)
        slots = [(0.0, 1.0, w), (0.0, -1.0, w), (1.0, 0.0, d), (-1.0, 0.0, d)]
        for ax, ay, _ in slots[:n_chairs]:
            off = (w / 2 if ay else d / 2) + 0.08 + size[1] / 2
            lx, ly = ax * off, ay * off
            cx, cy = table.center[0] + c * lx - s * ly, table.center[1] + s * lx + c * ly
            yaw = math.atan2(table.center[1] - cy, table.center[0] - cx)
            self._add(room, "chair", (cx, cy), yaw, size, color, group=g, essential=essential)
        if not any(q.group == g and q.obj.category == "chair" for q in self.placed):
            self.placed = [q for q in self.placed if q.group != g]  # a table without a chair: neither

    def maybe(self, p: float) -> bool:
        return self.rng.random() < p


def _aabb_overlap(a, b, gap: float) -> bool:
    """True if AABBs ``a`` and ``b`` come closer than ``gap`` (negative gap: must overlap by -gap)."""
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def furnish(rng: random.Random, rooms: list[RoomSpec], doors: list[DoorSpec], p: dict) -> list[_Placed]:
    """Furniture by room type (see the module docstring); returns placements in order."""
    f = _Furnisher(rng, rooms, doors, p)
    dens, dis = p["furniture_density"], p["distractor_rate"]
    studio = len(rooms) == 1
    has_kitchen = any(r.type == "kitchen" for r in rooms)
    for room in rooms:
        t = room.type
        if t == "living_room":
            sofa = f.against_wall(room, "sofa", essential=True)
            opposite = None
            if sofa is not None:  # the TV goes on the wall the sofa faces
                normals = ((0, 1), (-1, 0), (0, -1), (1, 0))
                facing = (round(math.cos(sofa.yaw)), round(math.sin(sofa.yaw)))
                opposite = (normals.index(facing) + 2) % 4
            if f.against_wall(room, "tv_monitor", side=opposite, essential=True, tries=15) is None:
                f.against_wall(room, "tv_monitor", essential=True)
            if studio:
                f.against_wall(room, "bed", essential=True)
            if studio or (not has_kitchen and f.maybe(0.5 + dens / 2)):
                f.table_with_chairs(room, 2 + int(dens * 2), essential=True)
            if f.maybe(0.4 + 0.6 * dens):
                f.against_wall(room, "plant", corner=True)
            if f.maybe(dis):
                f.against_wall(room, "armchair")
            if f.maybe(dis):
                f.against_wall(room, "picture")
            if f.maybe(dis * 0.7):
                f.against_wall(room, "decor_plant", corner=True)
            if f.maybe(dis * 0.5):
                f.against_wall(room, "bench")
            if f.maybe(dens * 0.5):
                f.against_wall(room, "cabinet")
        elif t == "bedroom":
            f.against_wall(room, "bed", essential=True)
            if f.maybe(dens):
                f.against_wall(room, "cabinet")
            if f.maybe(dens * 0.6):
                f.against_wall(room, "chair")
            if f.maybe(dens * 0.6):
                f.against_wall(room, "plant", corner=True)
            if f.maybe(dis):
                f.against_wall(room, "bench")
            if f.maybe(dis * 0.7):
                f.against_wall(room, "picture")
            if f.maybe(dis * 0.5):
                f.against_wall(room, "armchair")
        elif t == "kitchen":
            f.table_with_chairs(room, 2 + int(round(dens * 2)), essential=True)
            f.against_wall(room, "cabinet")
            if f.maybe(dens):
                f.against_wall(room, "cabinet")
            if f.maybe(dens * 0.5):
                f.against_wall(room, "plant", corner=True)
            if f.maybe(dis * 0.6):
                f.against_wall(room, "decor_plant", corner=True)
            if f.maybe(dis * 0.5):
                f.against_wall(room, "picture")
        elif t == "bathroom":
            f.against_wall(room, "toilet", essential=True)
            if f.maybe(dens * 0.5):
                f.against_wall(room, "cabinet")
            if f.maybe(dis * 0.6):
                f.against_wall(room, "decor_plant", corner=True)
            if f.maybe(dens * 0.3):
                f.against_wall(room, "plant", corner=True)
        elif t == "hallway":
            if f.maybe(dis):
                f.against_wall(room, "bench")
            if f.maybe(dens * 0.7):
                f.against_wall(room, "plant", corner=True)
            if f.maybe(dis * 0.7):
                f.against_wall(room, "picture")
            if f.maybe(dis * 0.5):
                f.against_wall(room, "decor_plant", corner=True)
            if f.maybe(dens * 0.5):
                f.against_wall(room, "cabinet")
    return f.placed


# --- the whole thing -------------------------------------------------------------------------

def _numbered(placed: list[_Placed]) -> list[ObjectSpec]:
    return [ObjectSpec(k + 1, q.obj.category, q.obj.center, q.obj.size, q.obj.yaw, q.obj.color, q.obj.room, q.obj.z)
            for k, q in enumerate(placed)]


def _target_reachable(obj: ObjectSpec, grid, main: np.ndarray, radius: float = 1.0) -> bool:
    """Some free cell of the main region lies within ``radius`` of the object's footprint."""
    bx0, by0, bx1, by1 = obj.footprint().aabb()
    i0, j0 = grid.cell((bx0 - radius, by0 - radius))
    i1, j1 = grid.cell((bx1 + radius, by1 + radius))
    i0, j0 = max(i0, 0), max(j0, 0)
    sub = main[i0:i1 + 1, j0:j1 + 1]
    ii, jj = np.nonzero(sub)
    if len(ii) == 0:
        return False
    d = points_boxes_distance(grid.xy(ii + i0, jj + j0), BoxSet([obj.footprint()]))
    return bool((d <= radius).any())


def generate(seed: int, **params) -> SceneSpec:
    """An apartment for ``seed`` (see the module docstring and ``DEFAULT_PARAMS``)."""
    from consistnav_bt.sim.grid import NavGrid, unreachable_rooms

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise InputError(f"apartment seed must be an integer, got {seed!r}", code="bad-param")
    p = check_params(params)
    rng = random.Random(f"apartment/{int(seed)}")
    for _attempt in range(50):
        lo, hi = p["size_range"]
        width, depth = _snap(rng.uniform(lo, hi), 0.1), _snap(rng.uniform(lo, hi), 0.1)
        need = p["n_rooms"] * (p["min_room_side"] + 0.3) ** 2 * 1.4
        if width * depth < need:
            k = math.sqrt(need / (width * depth))
            width, depth = _snap(width * k, 0.1), _snap(depth * k, 0.1)
        rects = split_rooms(rng, width, depth, p["n_rooms"], p["min_room_side"])
        types = assign_types(rects)
        order = sorted(range(len(rects)), key=lambda k: (types[k] != "living_room", k))
        rects = [rects[k] for k in order]
        types = [types[k] for k in order]
        rooms = [RoomSpec(n, t, tuple(round(v, 6) for v in r)) for n, t, r in zip(room_names(types), types, rects)]
        doors = place_doors(rng, rooms, p["door_width"], p["extra_door_rate"])
        if doors is not None:
            break
    else:  # pragma: no cover - min_room_side guarantees shared walls in practice
        raise InputError(f"apartment seed {seed}: could not connect the rooms with params {params}; "
                         "lower min_room_side or door_width", code="bad-param")
    placed = furnish(rng, rooms, doors, p)
    name = f"apartment-{int(seed)}"

    def build(pl):
        return make_spec(name, rooms, [], doors, _numbered(pl), p["wall_height"], p["wall_thickness"],
                         seed=int(seed), generator="apartment", params=p)

    # Drop pieces until every room is reachable (optional ones first, newest first) and
    # every target can be approached within 1 m; removing one can change the rest, so loop.
    while True:
        spec = build(placed)
        grid = NavGrid.from_spec(spec)
        if unreachable_rooms(spec, grid) and placed:
            optional = [i for i, q in enumerate(placed) if not q.essential]
            k = max(optional) if optional else len(placed) - 1
            placed = placed[:k] + placed[k + 1:]
            continue
        main = grid.largest_component()
        keep = [q for q, o in zip(placed, spec.objects) if not o.is_target or _target_reachable(o, grid, main)]
        if len(keep) == len(placed):
            return spec
        placed = keep
