"""Scene specs: the data a pybullet apartment is built from, and the YAML loader.

A scene is rooms (axis-aligned rectangles whose edges are walls), optional extra wall
segments, doors (gaps cut into walls) and objects (a category, a footprint, a colour). The
procedural generator (:mod:`consistnav_bt.sim.generator`) and hand-written YAML files
(``scenes/specs/*.yaml``) produce the same :class:`SceneSpec`; ``docs/scenes.md``
documents the YAML format. A minimal file::

    version: 1
    name: studio
    rooms:
      - {name: main, type: living_room, rect: [0, 0, 5, 4]}
    objects:
      - {category: sofa, center: [2.5, 3.4], yaw: -90}

Coordinates are metres; a room's ``rect`` is ``[x0, y0, x1, y1]`` on the wall centre
lines; ``yaw`` in YAML is degrees (the direction the object's front faces, counter-
clockwise from +x) and radians in :class:`ObjectSpec`.

A scene fits in :data:`MAX_SCENE_SIDE` (50 m) a side: far beyond any apartment, and it
keeps the ground-truth grid (0.05 m cells) at most 1000 x 1000.

:func:`load_spec` (:mod:`consistnav_bt.sim.spec_loader`, re-exported here) checks
everything a user can get wrong and raises a :class:`SpecError` (an
:class:`~consistnav_bt.errors.InputError`) with every problem, one ``FILE:LINE:COL`` line
each, and the fix: overlapping walls or rooms, an object outside the apartment or inside a
wall, an unknown category, bad numbers, a scene too large.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from consistnav_bt.sim.geometry import Box2D, boxes_overlap_depth
from consistnav_bt.task import TARGET_CATEGORIES as TARGETS

ROOM_TYPES: tuple[str, ...] = ("living_room", "bedroom", "kitchen", "bathroom", "hallway")
DEFAULT_WALL_HEIGHT = 2.5
DEFAULT_WALL_THICKNESS = 0.1
DEFAULT_DOOR_WIDTH = 0.9
_TOL = 1e-6

#: The largest extent of a scene, metres a side (rooms, walls and bounds together).
MAX_SCENE_SIDE = 50.0


@dataclass(frozen=True)
class ObjectSpec:
    """One object instance.

    Attributes:
        instance_id: unique in the scene, >= 1 (the segmentation uses -1 for structure).
        category: one of :data:`~consistnav_bt.sim.objects.CATEGORIES`.
        center: footprint centre ``(x, y)``.
        size: ``(width, depth, height)``; depth runs along the facing direction.
        yaw: the direction the object's front faces, radians counter-clockwise from +x.
        color: main colour, RGB in [0, 1].
        room: name of the room it stands in (None outside any named room).
        z: base elevation (a picture hangs at about 1.15 m; everything else stands at 0).
    """

    instance_id: int
    category: str
    center: tuple[float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[float, float, float] = (0.5, 0.5, 0.5)
    room: str | None = None
    z: float = 0.0

    @property
    def is_target(self) -> bool:
        return self.category in TARGETS

    def footprint(self) -> Box2D:
        """The floor footprint as an oriented box (depth along yaw, width across)."""
        return Box2D(tuple(self.center), (self.size[1] / 2.0, self.size[0] / 2.0), self.yaw)

    def to_dict(self) -> dict:
        return {"id": self.instance_id, "category": self.category,
                "center": [round(v, 6) for v in self.center],
                "size": [round(v, 6) for v in self.size],
                "yaw": round(math.degrees(self.yaw), 6),
                "color": [round(v, 6) for v in self.color],
                **({"room": self.room} if self.room is not None else {}), "z": round(self.z, 6)}


@dataclass(frozen=True)
class RoomSpec:
    """A room: a rectangle ``(x0, y0, x1, y1)`` on the wall centre lines, and its type."""

    name: str
    type: str
    rect: tuple[float, float, float, float]

    def contains(self, x: float, y: float, tol: float = _TOL) -> bool:
        x0, y0, x1, y1 = self.rect
        return x0 - tol <= x <= x1 + tol and y0 - tol <= y <= y1 + tol

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.rect
        return (x1 - x0) * (y1 - y0)

    def to_dict(self) -> dict:
        return {"name": self.name, "type": self.type, "rect": [round(v, 6) for v in self.rect]}


@dataclass(frozen=True)
class WallSpec:
    """An axis-aligned wall: its centre line ``(x0, y0, x1, y1)`` and thickness."""

    x0: float
    y0: float
    x1: float
    y1: float
    thickness: float = DEFAULT_WALL_THICKNESS

    @property
    def horizontal(self) -> bool:
        return abs(self.y1 - self.y0) <= _TOL

    @property
    def length(self) -> float:
        return abs(self.x1 - self.x0) + abs(self.y1 - self.y0)

    def box(self) -> Box2D:
        """The wall's solid footprint; it extends half a thickness past each end so corners close."""
        cx, cy = (self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0
        along = self.length / 2.0 + self.thickness / 2.0
        if self.horizontal:
            return Box2D((cx, cy), (along, self.thickness / 2.0))
        return Box2D((cx, cy), (self.thickness / 2.0, along))

    def to_list(self) -> list[float]:
        return [round(v, 6) for v in (self.x0, self.y0, self.x1, self.y1)]


@dataclass(frozen=True)
class DoorSpec:
    """A doorway: a clear gap of ``width`` centred on ``at`` in the wall line through it."""

    at: tuple[float, float]
    width: float = DEFAULT_DOOR_WIDTH
    horizontal: bool = True  # the wall it cuts runs along x

    def to_dict(self) -> dict:
        return {"at": [round(v, 6) for v in self.at], "width": round(self.width, 6)}


@dataclass
class SceneSpec:
    """A whole scene. ``walls`` are the extra walls of the spec; :meth:`wall_segments` has all.

    ``seed`` and ``params`` are set for generated scenes (None / {} for hand-made ones);
    ``source`` is the file it was loaded from (not part of :meth:`hash`).
    """

    name: str
    rooms: list[RoomSpec] = field(default_factory=list)
    walls: list[WallSpec] = field(default_factory=list)
    doors: list[DoorSpec] = field(default_factory=list)
    objects: list[ObjectSpec] = field(default_factory=list)
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    wall_height: float = DEFAULT_WALL_HEIGHT
    wall_thickness: float = DEFAULT_WALL_THICKNESS
    start: tuple[float, float, float] | None = None
    seed: int | None = None
    generator: str | None = None
    params: dict = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self) -> None:
        self._segments: list[WallSpec] | None = None

    def wall_segments(self) -> list[WallSpec]:
        """Every wall after merging room edges with extra walls and cutting the doors."""
        if self._segments is None:
            self._segments = build_wall_segments(self.rooms, self.walls, self.doors, self.wall_thickness)
        return self._segments

    def wall_boxes(self) -> list[Box2D]:
        return [w.box() for w in self.wall_segments()]

    def boundary_boxes(self, pad: float = 1.0) -> list[Box2D]:
        """Four slabs just outside :attr:`bounds`, so nothing can leave the scene even without walls."""
        x0, y0, x1, y1 = self.bounds
        cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
        return [Box2D((cx, y0 - pad / 2), (hx + pad, pad / 2)), Box2D((cx, y1 + pad / 2), (hx + pad, pad / 2)),
                Box2D((x0 - pad / 2, cy), (pad / 2, hy + pad)), Box2D((x1 + pad / 2, cy), (pad / 2, hy + pad))]

    def obstacle_boxes(self) -> list[Box2D]:
        """Everything that blocks the agent: walls, object footprints, the scene boundary."""
        return self.wall_boxes() + [o.footprint() for o in self.objects] + self.boundary_boxes()

    def object(self, instance_id: int) -> ObjectSpec:
        for o in self.objects:
            if o.instance_id == instance_id:
                return o
        raise KeyError(instance_id)

    def room_at(self, x: float, y: float) -> RoomSpec | None:
        for r in self.rooms:
            if r.contains(x, y):
                return r
        return None

    def categories(self) -> list[str]:
        """The categories present, sorted."""
        return sorted({o.category for o in self.objects})

    def to_dict(self) -> dict:
        """A YAML/JSON-ready dict that :func:`spec_from_dict` (and the YAML loader) read back."""
        d: dict[str, Any] = {
            "version": 1, "name": self.name,
            "wall_height": self.wall_height, "wall_thickness": self.wall_thickness,
            "bounds": [round(v, 6) for v in self.bounds],
            "rooms": [r.to_dict() for r in self.rooms],
            "walls": [w.to_list() for w in self.walls],
            "doors": [dd.to_dict() for dd in self.doors],
            "objects": [o.to_dict() for o in self.objects],
        }
        if self.start is not None:
            d["start"] = [round(self.start[0], 6), round(self.start[1], 6), round(math.degrees(self.start[2]), 6)]
        if self.generator is not None:
            d["generator"] = {"name": self.generator, "seed": self.seed, "params": dict(self.params)}
        return d

    def hash(self) -> str:
        """A stable content hash (16 hex digits): same scene, same hash, on any machine."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


# --- geometry of the structure -------------------------------------------------------------

def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    out: list[list[float]] = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1] + _TOL:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def _subtract(intervals: list[tuple[float, float]], a: float, b: float) -> list[tuple[float, float]]:
    out = []
    for lo, hi in intervals:
        if hi <= a or lo >= b:
            out.append((lo, hi))
            continue
        if lo < a - _TOL:
            out.append((lo, a))
        if hi > b + _TOL:
            out.append((b, hi))
    return out


def _wall_lines(rooms, walls) -> dict[tuple[bool, float], list[tuple[float, float]]]:
    """Walls grouped by line: ``(horizontal, coordinate) -> merged intervals along the line``."""
    lines: dict[tuple[bool, float], list[tuple[float, float]]] = {}

    def add(h: bool, c: float, a: float, b: float) -> None:
        lines.setdefault((h, round(c, 6)), []).append((min(a, b), max(a, b)))

    for r in rooms:
        x0, y0, x1, y1 = r.rect
        add(True, y0, x0, x1)
        add(True, y1, x0, x1)
        add(False, x0, y0, y1)
        add(False, x1, y0, y1)
    for w in walls:
        if w.horizontal:
            add(True, w.y0, w.x0, w.x1)
        else:
            add(False, w.x0, w.y0, w.y1)
    return {k: _merge(v) for k, v in lines.items()}


def door_line(door_at: tuple[float, float], lines) -> tuple[bool, float] | None:
    """The wall line a door at ``door_at`` lies on, or None."""
    x, y = door_at
    for (h, c), ivs in sorted(lines.items()):
        along, across = (x, y) if h else (y, x)
        if abs(across - c) <= 1e-3 and any(a - _TOL <= along <= b + _TOL for a, b in ivs):
            return (h, c)
    return None


def build_wall_segments(rooms, walls, doors, thickness: float) -> list[WallSpec]:
    """Merge room edges and extra walls line by line, then cut each door's gap out.

    A wall box extends ``thickness / 2`` past its ends, so the cut is widened by the same
    amount on each side to leave a clear opening of exactly ``door.width``.
    """
    lines = _wall_lines(rooms, walls)
    for d in doors:
        key = door_line(d.at, lines)
        if key is None:
            continue
        along = d.at[0] if key[0] else d.at[1]
        half = d.width / 2.0 + thickness / 2.0
        lines[key] = _subtract(lines[key], along - half, along + half)
    out = []
    for (h, c), ivs in sorted(lines.items()):
        for a, b in ivs:
            if b - a <= _TOL:
                continue
            out.append(WallSpec(a, c, b, c, thickness) if h else WallSpec(c, a, c, b, thickness))
    return out


def compute_bounds(rooms, walls, thickness: float) -> tuple[float, float, float, float]:
    """The outer extent of the structure (wall faces included)."""
    xs, ys = [], []
    for r in rooms:
        xs += [r.rect[0], r.rect[2]]
        ys += [r.rect[1], r.rect[3]]
    for w in walls:
        xs += [w.x0, w.x1]
        ys += [w.y0, w.y1]
    if not xs:
        return (0.0, 0.0, 0.0, 0.0)
    t = thickness / 2.0
    return (min(xs) - t, min(ys) - t, max(xs) + t, max(ys) + t)


def object_inside(obj: ObjectSpec, rooms, bounds) -> bool:
    """True if every corner of the footprint is inside a room (or the bounds, without rooms)."""
    pts = list(obj.footprint().corners()) + [obj.center]
    if rooms:
        return all(any(r.contains(float(px), float(py), 1e-3) for r in rooms) for px, py in pts)
    x0, y0, x1, y1 = bounds
    return all(x0 - 1e-3 <= px <= x1 + 1e-3 and y0 - 1e-3 <= py <= y1 + 1e-3 for px, py in pts)


def object_wall_overlap(obj: ObjectSpec, wall_boxes: list[Box2D], tol: float = 0.01) -> int | None:
    """Index of a wall the object's footprint cuts into by more than ``tol``, or None."""
    fp = obj.footprint()
    for i, wb in enumerate(wall_boxes):
        if boxes_overlap_depth(fp, wb) > tol:
            return i
    return None


def make_spec(name: str, rooms, walls, doors, objects, wall_height=DEFAULT_WALL_HEIGHT,
              wall_thickness=DEFAULT_WALL_THICKNESS, bounds=None, start=None, seed=None,
              generator=None, params=None, source=None) -> SceneSpec:
    """Assemble a :class:`SceneSpec`, filling ``bounds`` from the structure and each object's room."""
    rooms = list(rooms)
    walls = list(walls)
    if bounds is None:
        bounds = compute_bounds(rooms, walls, wall_thickness)
    objs = []
    for o in objects:
        if o.room is None and rooms:
            r = next((r for r in rooms if r.contains(*o.center)), None)
            if r is not None:
                o = ObjectSpec(o.instance_id, o.category, o.center, o.size, o.yaw, o.color, r.name, o.z)
        objs.append(o)
    return SceneSpec(name=name, rooms=rooms, walls=walls, doors=list(doors), objects=objs,
                     bounds=tuple(float(v) for v in bounds), wall_height=float(wall_height),
                     wall_thickness=float(wall_thickness), start=start, seed=seed,
                     generator=generator, params=dict(params or {}), source=source)


# --- the YAML loader (its own module; re-exported here, where callers have always found it)

from consistnav_bt.sim.spec_loader import (SpecError, load_spec, parse_spec,  # noqa: E402
                                           spec_from_dict)

__all__ = ["MAX_SCENE_SIDE", "ROOM_TYPES", "DoorSpec", "ObjectSpec", "RoomSpec", "SceneSpec", "SpecError",
           "WallSpec", "build_wall_segments", "compute_bounds", "door_line", "load_spec", "make_spec",
           "object_inside", "object_wall_overlap", "parse_spec", "spec_from_dict"]
