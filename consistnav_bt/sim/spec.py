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

:func:`load_spec` checks everything a user can get wrong and raises
:class:`~consistnav_bt.errors.InputError` with ``FILE:LINE:COL`` of the offending value
(the positions come from ``yaml.compose``) and the fix: overlapping walls or rooms, an
object outside the apartment or inside a wall, an unknown category, bad numbers.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from consistnav_bt.errors import InputError
from consistnav_bt.sim.geometry import Box2D, boxes_overlap_depth
from consistnav_bt.sim.objects import CATEGORIES, DEFAULT_ELEVATION, DEFAULT_SIZE, PALETTE, TARGETS
from consistnav_bt.sim.types import AGENT_RADIUS_M

ROOM_TYPES: tuple[str, ...] = ("living_room", "bedroom", "kitchen", "bathroom", "hallway")
DEFAULT_WALL_HEIGHT = 2.5
DEFAULT_WALL_THICKNESS = 0.1
DEFAULT_DOOR_WIDTH = 0.9
_TOL = 1e-6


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


# --- the YAML loader ---------------------------------------------------------------------

_TOP_KEYS = ("version", "name", "wall_height", "wall_thickness", "bounds", "rooms", "walls",
             "doors", "objects", "start", "generator")
_ROOM_KEYS = ("name", "type", "rect")
_DOOR_KEYS = ("at", "width")
_OBJECT_KEYS = ("id", "category", "center", "size", "yaw", "color", "room", "z")


class _Reader:
    """Reads a composed YAML node tree, raising positioned :class:`InputError` on bad values."""

    def __init__(self, file: str):
        self.file = file

    def fail(self, node, message: str, code: str) -> None:
        mark = node.start_mark if node is not None else None
        raise InputError(message, self.file, mark.line + 1 if mark else None,
                         mark.column + 1 if mark else None, code)

    def mapping(self, node, what: str, keys: tuple[str, ...]) -> dict[str, tuple[Any, Any]]:
        """``{key: (key_node, value_node)}``; unknown keys are an error that names the known ones."""
        if not isinstance(node, yaml.MappingNode):
            self.fail(node, f"{what} must be a mapping (key: value)", "bad-type")
        out = {}
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else None
            if key not in keys:
                hint = difflib.get_close_matches(str(key), keys, n=1)
                fix = f"did you mean '{hint[0]}'?" if hint else f"known keys: {', '.join(keys)}"
                self.fail(k, f"unknown key '{key}' in {what}; {fix}", "unknown-key")
            if key in out:
                self.fail(k, f"key '{key}' appears twice in {what}; keep one", "duplicate-key")
            out[key] = (k, v)
        return out

    def sequence(self, node, what: str) -> list:
        if not isinstance(node, yaml.SequenceNode):
            self.fail(node, f"{what} must be a list", "bad-type")
        return list(node.value)

    def number(self, node, what: str, minimum: float | None = None, positive: bool = False) -> float:
        tag = getattr(node, "tag", "")
        if not isinstance(node, yaml.ScalarNode) or tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float"):
            got = node.value if isinstance(node, yaml.ScalarNode) else type(node).__name__
            self.fail(node, f"{what} must be a number, got '{got}'", "bad-number")
        value = float(yaml.safe_load(node.value))
        if not math.isfinite(value):
            self.fail(node, f"{what} must be a finite number, got '{node.value}'", "bad-number")
        if positive and value <= 0:
            self.fail(node, f"{what} must be > 0, got {value:g}", "bad-number")
        if minimum is not None and value < minimum:
            self.fail(node, f"{what} must be >= {minimum:g}, got {value:g}", "bad-number")
        return value

    def numbers(self, node, what: str, n: int, **kw) -> tuple[float, ...]:
        items = self.sequence(node, what)
        if len(items) != n:
            self.fail(node, f"{what} must be a list of {n} numbers, got {len(items)}", "bad-number")
        return tuple(self.number(v, f"{what}[{i}]", **kw) for i, v in enumerate(items))

    def string(self, node, what: str) -> str:
        if not isinstance(node, yaml.ScalarNode) or node.tag != "tag:yaml.org,2002:str" or not node.value:
            self.fail(node, f"{what} must be a non-empty string", "bad-type")
        return node.value

    def integer(self, node, what: str, minimum: int = 1) -> int:
        if not isinstance(node, yaml.ScalarNode) or node.tag != "tag:yaml.org,2002:int":
            self.fail(node, f"{what} must be an integer", "bad-number")
        v = int(yaml.safe_load(node.value))
        if v < minimum:
            self.fail(node, f"{what} must be >= {minimum}, got {v}", "bad-number")
        return v


def load_spec(path: str | Path) -> SceneSpec:
    """Load and check a scene spec YAML file; raises :class:`InputError` naming FILE:LINE:COL."""
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read scene spec: {exc.strerror or exc}", file, code="no-file") from None
    return parse_spec(text, file)


def parse_spec(text: str, file: str = "<string>") -> SceneSpec:
    """Parse a scene spec from YAML ``text`` (see :func:`load_spec`)."""
    try:
        root = yaml.compose(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise InputError(f"YAML syntax: {exc.problem or exc}", file, mark.line + 1 if mark else None,
                         mark.column + 1 if mark else None, "yaml") from None
    except yaml.YAMLError as exc:
        raise InputError(f"YAML syntax: {exc}", file, code="yaml") from None
    rd = _Reader(file)
    if root is None:
        raise InputError("the scene spec is empty; it needs at least 'name' and 'rooms' or 'walls'", file, 1, 1,
                         "empty-spec")
    top = rd.mapping(root, "the scene spec", _TOP_KEYS)
    if "version" in top and rd.integer(top["version"][1], "version") != 1:
        rd.fail(top["version"][1], "only scene spec version 1 exists; write 'version: 1'", "bad-version")
    name = rd.string(top["name"][1], "name") if "name" in top else Path(file).stem
    height = rd.number(top["wall_height"][1], "wall_height", positive=True) if "wall_height" in top \
        else DEFAULT_WALL_HEIGHT
    thick = rd.number(top["wall_thickness"][1], "wall_thickness", positive=True) if "wall_thickness" in top \
        else DEFAULT_WALL_THICKNESS

    rooms, room_nodes = _parse_rooms(rd, top.get("rooms", (None, None))[1])
    walls, wall_nodes = _parse_walls(rd, top.get("walls", (None, None))[1], thick)
    if not rooms and not walls:
        rd.fail(root, "a scene needs 'rooms' (rectangles) or 'walls' (segments); add one", "no-structure")
    _check_walls(rd, rooms, room_nodes, walls, wall_nodes)

    if "bounds" in top:
        bx = rd.numbers(top["bounds"][1], "bounds", 4)
        if bx[2] <= bx[0] or bx[3] <= bx[1]:
            rd.fail(top["bounds"][1], "bounds must be [x0, y0, x1, y1] with x1 > x0 and y1 > y0", "bad-rect")
        bounds = bx
    else:
        bounds = compute_bounds(rooms, walls, thick)

    lines = _wall_lines(rooms, walls)
    doors = _parse_doors(rd, top.get("doors", (None, None))[1], lines)
    spec_no_objects = make_spec(name, rooms, walls, doors, [], height, thick, bounds)
    wall_boxes = spec_no_objects.wall_boxes()
    objects = _parse_objects(rd, top.get("objects", (None, None))[1], rooms, bounds, wall_boxes)

    start = None
    if "start" in top:
        node = top["start"][1]
        x, y, th = rd.numbers(node, "start", 3)
        start = (x, y, math.radians(th))
    spec = make_spec(name, rooms, walls, doors, objects, height, thick, bounds, start=start, source=file)
    if start is not None:
        from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance

        clearance = float(points_boxes_distance(start[:2], BoxSet(spec.obstacle_boxes())))
        if clearance <= AGENT_RADIUS_M:
            rd.fail(top["start"][1], f"start ({start[0]:g}, {start[1]:g}) is {clearance:.2f} m from an obstacle; "
                                     f"the agent (radius {AGENT_RADIUS_M} m) needs a clear spot", "bad-start")
    return spec


def _parse_rooms(rd: _Reader, node):
    rooms, nodes = [], []
    if node is None:
        return rooms, nodes
    names: dict[str, Any] = {}
    for i, item in enumerate(rd.sequence(node, "rooms")):
        m = rd.mapping(item, f"rooms[{i}]", _ROOM_KEYS)
        if "rect" not in m:
            rd.fail(item, f"rooms[{i}] needs 'rect: [x0, y0, x1, y1]'", "missing-key")
        name = rd.string(m["name"][1], "room name") if "name" in m else f"room{i}"
        if name in names:
            rd.fail(m["name"][1], f"room name '{name}' is used twice; room names must be unique", "duplicate-room")
        names[name] = item
        rtype = rd.string(m["type"][1], "room type") if "type" in m else "living_room"
        if rtype not in ROOM_TYPES:
            hint = difflib.get_close_matches(rtype, ROOM_TYPES, n=1)
            rd.fail(m["type"][1], f"unknown room type '{rtype}'; "
                                  + (f"did you mean '{hint[0]}'?" if hint else f"use one of {', '.join(ROOM_TYPES)}"),
                    "unknown-room-type")
        rect = rd.numbers(m["rect"][1], "rect", 4)
        if rect[2] - rect[0] < 0.6 or rect[3] - rect[1] < 0.6:
            rd.fail(m["rect"][1], f"rect {list(rect)} must be [x0, y0, x1, y1] with x1 - x0 and y1 - y0 "
                                  f">= 0.6 m (the agent needs room to stand)", "bad-rect")
        room = RoomSpec(name, rtype, rect)
        for j, other in enumerate(rooms):
            ox = min(rect[2], other.rect[2]) - max(rect[0], other.rect[0])
            oy = min(rect[3], other.rect[3]) - max(rect[1], other.rect[1])
            if ox > _TOL and oy > _TOL:
                rd.fail(m["rect"][1], f"room '{name}' overlaps room '{other.name}' (line "
                                      f"{nodes[j].start_mark.line + 1}) by {ox:.2f} x {oy:.2f} m; "
                                      "rooms may share an edge but not floor", "overlapping-rooms")
        rooms.append(room)
        nodes.append(m["rect"][1])
    return rooms, nodes


def _parse_walls(rd: _Reader, node, thick: float):
    walls, nodes = [], []
    if node is None:
        return walls, nodes
    for i, item in enumerate(rd.sequence(node, "walls")):
        x0, y0, x1, y1 = rd.numbers(item, f"walls[{i}]", 4)
        if abs(x1 - x0) > _TOL and abs(y1 - y0) > _TOL:
            rd.fail(item, f"wall [{x0:g}, {y0:g}, {x1:g}, {y1:g}] is not axis-aligned; walls run along x "
                          "(y0 == y1) or along y (x0 == x1)", "bad-wall")
        if abs(x1 - x0) + abs(y1 - y0) <= _TOL:
            rd.fail(item, f"wall [{x0:g}, {y0:g}, {x1:g}, {y1:g}] has zero length", "bad-wall")
        if abs(y1 - y0) <= _TOL:
            w = WallSpec(min(x0, x1), y0, max(x0, x1), y0, thick)
        else:
            w = WallSpec(x0, min(y0, y1), x0, max(y0, y1), thick)
        walls.append(w)
        nodes.append(item)
    return walls, nodes


def _collinear_overlap(a: WallSpec, b: WallSpec) -> tuple[float, float] | None:
    """The stretch two walls share along one line (length > 0), or None."""
    if a.horizontal != b.horizontal:
        return None
    if a.horizontal and abs(a.y0 - b.y0) <= _TOL:
        lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
    elif not a.horizontal and abs(a.x0 - b.x0) <= _TOL:
        lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
    else:
        return None
    return (lo, hi) if hi - lo > _TOL else None


def _room_edges(room: RoomSpec) -> list[WallSpec]:
    x0, y0, x1, y1 = room.rect
    return [WallSpec(x0, y0, x1, y0), WallSpec(x0, y1, x1, y1), WallSpec(x0, y0, x0, y1), WallSpec(x1, y0, x1, y1)]


def _check_walls(rd: _Reader, rooms, room_nodes, walls, wall_nodes) -> None:
    """Overlapping walls: two extra walls on the same line sharing a stretch, or one on a room edge."""
    for i, w in enumerate(walls):
        axis = "y" if w.horizontal else "x"
        coord = w.y0 if w.horizontal else w.x0
        for j in range(i):
            ov = _collinear_overlap(w, walls[j])
            if ov:
                rd.fail(wall_nodes[i], f"wall overlaps the wall at line {wall_nodes[j].start_mark.line + 1} on "
                                       f"{axis} = {coord:g} from {ov[0]:g} to {ov[1]:g}; merge them into one "
                                       "segment or shorten one", "overlapping-walls")
        for r, rn in zip(rooms, room_nodes):
            for e in _room_edges(r):
                ov = _collinear_overlap(w, e)
                if ov:
                    rd.fail(wall_nodes[i], f"wall overlaps an edge of room '{r.name}' (line {rn.start_mark.line + 1}) "
                                           f"on {axis} = {coord:g} from {ov[0]:g} to {ov[1]:g}; room edges are "
                                           "walls already, remove or shorten this one", "overlapping-walls")


def _parse_doors(rd: _Reader, node, lines) -> list[DoorSpec]:
    doors: list[DoorSpec] = []
    if node is None:
        return doors
    for i, item in enumerate(rd.sequence(node, "doors")):
        m = rd.mapping(item, f"doors[{i}]", _DOOR_KEYS)
        if "at" not in m:
            rd.fail(item, f"doors[{i}] needs 'at: [x, y]', a point on a wall line", "missing-key")
        at = rd.numbers(m["at"][1], "door 'at'", 2)
        width = rd.number(m["width"][1], "door width", positive=True) if "width" in m else DEFAULT_DOOR_WIDTH
        key = door_line(at, lines)
        if key is None:
            rd.fail(m["at"][1], f"door at ({at[0]:g}, {at[1]:g}) is not on any wall; put 'at' on a room edge or "
                                "a wall segment", "door-off-wall")
        if width < 2 * AGENT_RADIUS_M + 0.05:
            rd.fail(m["width"][1], f"door width {width:g} m is too narrow for the agent (diameter "
                                   f"{2 * AGENT_RADIUS_M:g} m); use at least {2 * AGENT_RADIUS_M + 0.05:g}",
                    "bad-number")
        doors.append(DoorSpec(at, width, key[0]))
    return doors


def _parse_objects(rd: _Reader, node, rooms, bounds, wall_boxes) -> list[ObjectSpec]:
    objects: list[ObjectSpec] = []
    if node is None:
        return objects
    items = rd.sequence(node, "objects")
    maps = [rd.mapping(item, f"objects[{i}]", _OBJECT_KEYS) for i, item in enumerate(items)]
    used: dict[int, Any] = {}
    for m in maps:
        if "id" in m:
            iid = rd.integer(m["id"][1], "object id", minimum=1)
            if iid in used:
                rd.fail(m["id"][1], f"object id {iid} is used twice (line {used[iid].start_mark.line + 1}); "
                                    "ids must be unique", "duplicate-id")
            used[iid] = m["id"][1]
    next_id = 1
    room_names = {r.name for r in rooms}
    for i, (item, m) in enumerate(zip(items, maps)):
        if "category" not in m:
            rd.fail(item, f"objects[{i}] needs 'category' (one of {', '.join(CATEGORIES)})", "missing-key")
        cnode = m["category"][1]
        cat = rd.string(cnode, "category")
        if cat not in CATEGORIES:
            hint = difflib.get_close_matches(cat, CATEGORIES, n=1)
            rd.fail(cnode, f"unknown category '{cat}'; "
                           + (f"did you mean '{hint[0]}'? " if hint else "") + f"use one of {', '.join(CATEGORIES)}",
                    "unknown-category")
        if "center" not in m:
            rd.fail(item, f"objects[{i}] ({cat}) needs 'center: [x, y]'", "missing-key")
        center = rd.numbers(m["center"][1], "center", 2)
        size = rd.numbers(m["size"][1], "size", 3, positive=True) if "size" in m else DEFAULT_SIZE[cat]
        yaw = math.radians(rd.number(m["yaw"][1], "yaw")) if "yaw" in m else 0.0
        color = PALETTE[cat][0]
        if "color" in m:
            color = rd.numbers(m["color"][1], "color", 3, minimum=0.0)
            if max(color) > 1.0:
                rd.fail(m["color"][1], f"color {list(color)} must be RGB in [0, 1] (divide 0-255 values by 255)",
                        "bad-number")
        z = rd.number(m["z"][1], "z", minimum=0.0) if "z" in m else DEFAULT_ELEVATION.get(cat, 0.0)
        room = None
        if "room" in m:
            room = rd.string(m["room"][1], "room")
            if room not in room_names:
                rd.fail(m["room"][1], f"no room named '{room}'; rooms are: {', '.join(sorted(room_names)) or 'none'}",
                        "unknown-room")
        if "id" in m:
            iid = int(yaml.safe_load(m["id"][1].value))
        else:
            while next_id in used:
                next_id += 1
            iid = next_id
            used[iid] = item
        obj = ObjectSpec(iid, cat, center, size, yaw, tuple(color), room, z)
        if not object_inside(obj, rooms, bounds):
            rd.fail(m["center"][1], f"{cat} at ({center[0]:g}, {center[1]:g}) with size {size[0]:g} x {size[1]:g} m "
                                    "reaches outside the apartment; move it inside a room", "object-outside")
        k = object_wall_overlap(obj, wall_boxes)
        if k is not None:
            b = wall_boxes[k].aabb()
            rd.fail(m["center"][1], f"{cat} at ({center[0]:g}, {center[1]:g}) cuts into the wall spanning "
                                    f"x {b[0]:.2f}..{b[2]:.2f}, y {b[1]:.2f}..{b[3]:.2f}; move it clear of the wall",
                    "object-in-wall")
        objects.append(obj)
    return objects


def spec_from_dict(d: dict, source: str | None = None) -> SceneSpec:
    """Rebuild a spec from :meth:`SceneSpec.to_dict` (through the checking YAML path)."""
    spec = parse_spec(yaml.safe_dump({k: v for k, v in d.items() if k != "generator"}, sort_keys=False),
                      source or "<dict>")
    g = d.get("generator")
    if g:
        spec.generator, spec.seed, spec.params = g.get("name"), g.get("seed"), dict(g.get("params") or {})
    spec.source = source
    return spec
