"""The scene spec YAML loader: every problem of a spec file, each at its place, all at once.

:func:`load_spec` reads a spec file through the bounded positioned reader
(:mod:`consistnav_bt.yaml_source`: regular files only, at most 1 MB, aliases counted) and
:func:`parse_spec` checks what a user can get wrong, collecting every independent problem
as ``FILE:LINE:COL: error[CODE]: message`` with the fix, and raising them together as one
:class:`SpecError`: overlapping walls or rooms, an object outside the apartment or inside
a wall, an unknown category, bad numbers, a scene larger than
:data:`~consistnav_bt.sim.spec.MAX_SCENE_SIDE` (50 m) a side. A check that depends on a
value already reported is skipped (an object is not said to be outside a room whose
``rect`` is itself wrong). The format is in ``docs/scenes.md``.

>>> parse_spec("name: s\\nrooms:\\n  - {rect: [0, 0, 4, 3]}\\n", "s.yaml").rooms[0].rect
(0.0, 0.0, 4.0, 3.0)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

from consistnav_bt.diagnostics import DiagnosticInputError, Diagnostics, did_you_mean
from consistnav_bt.sim.objects import DEFAULT_ELEVATION, DEFAULT_SIZE, PALETTE
from consistnav_bt.sim.spec import (_TOL, DEFAULT_DOOR_WIDTH, DEFAULT_WALL_HEIGHT,
                                    DEFAULT_WALL_THICKNESS, MAX_SCENE_SIDE, ROOM_TYPES, DoorSpec,
                                    ObjectSpec, RoomSpec, SceneSpec, WallSpec, _wall_lines,
                                    compute_bounds, door_line, make_spec, object_inside,
                                    object_wall_overlap)
from consistnav_bt.task import AGENT_RADIUS_M, CATEGORIES
from consistnav_bt.yaml_source import (SPEC_CODES, Map, Scalar, Seq, Value, describe, parse, quote,
                                       read_source)

_TOP_KEYS = ("version", "name", "wall_height", "wall_thickness", "bounds", "rooms", "walls",
             "doors", "objects", "start", "generator")
_ROOM_KEYS = ("name", "type", "rect")
_DOOR_KEYS = ("at", "width")
_OBJECT_KEYS = ("id", "category", "center", "size", "yaw", "color", "room", "z")


class SpecError(DiagnosticInputError):
    """A scene spec has errors: ``str(error)`` is every one, one line each.

    An :class:`~consistnav_bt.errors.InputError`: ``file``, ``line``, ``col``, ``code`` and
    ``message`` are the first one's.
    """


def load_spec(path: str | Path) -> SceneSpec:
    """Load and check a scene spec YAML file; raises :class:`SpecError` naming FILE:LINE:COL."""
    file = str(path)
    diags = Diagnostics(SpecError)
    text = read_source(path, file, diags, codes=SPEC_CODES, what="scene spec")
    if text is None:
        diags.raise_if_errors()
    return parse_spec(text, file)


def parse_spec(text: str, file: str = "<string>") -> SceneSpec:
    """Parse a scene spec from YAML ``text`` (see :func:`load_spec`)."""
    diags = Diagnostics(SpecError)
    root = parse(text, file, diags, codes=SPEC_CODES)
    if diags.has_errors:
        diags.raise_if_errors()
    if root is None:
        diags.add(file, 1, 1, "empty-spec",
                  "the scene spec is empty; it needs at least 'name' and 'rooms' or 'walls'")
        diags.raise_if_errors()
    spec = _SpecReader(file, diags).read(root)
    if diags.has_errors:
        raise SpecError(sorted(diags, key=lambda d: (d.line, d.col)))
    assert spec is not None
    return spec


def spec_from_dict(d: dict, source: str | None = None) -> SceneSpec:
    """Rebuild a spec from :meth:`SceneSpec.to_dict` (through the checking YAML path)."""
    spec = parse_spec(yaml.safe_dump({k: v for k, v in d.items() if k != "generator"}, sort_keys=False),
                      source or "<dict>")
    g = d.get("generator")
    if g:
        spec.generator, spec.seed, spec.params = g.get("name"), g.get("seed"), dict(g.get("params") or {})
    spec.source = source
    return spec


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


class _SpecReader:
    """Checks one positioned spec document; each method returns None for a value it reported."""

    def __init__(self, file: str, diags: Diagnostics):
        self.file = file
        self.diags = diags

    # -- values ---------------------------------------------------------------------------
    def err(self, at: Value, message: str, code: str) -> None:
        self.diags.add(self.file, at.line, at.col, code, message)

    def mapping(self, v: Value, what: str, keys: tuple[str, ...]) -> dict[str, tuple[Scalar, Value]] | None:
        """``{key: (key, value)}`` of the known keys; an unknown key is reported (and left out)."""
        if not isinstance(v, Map):
            self.err(v, f"{what} must be a mapping (key: value), not {describe(v)}", "bad-type")
            return None
        out = {}
        for k, item in v.pairs:
            if k.value not in keys:
                fix = did_you_mean(k.value, keys) or f"; known keys: {', '.join(keys)}"
                self.err(k, f"unknown key {quote(k.value)} in {what}{fix}", "unknown-key")
                continue
            out[k.value] = (k, item)
        return out

    def sequence(self, v: Value, what: str) -> list[Value] | None:
        if not isinstance(v, Seq):
            self.err(v, f"{what} must be a list, not {describe(v)}", "bad-type")
            return None
        return list(v.items)

    def number(self, v: Value, what: str, minimum: float | None = None, positive: bool = False) -> float | None:
        x = v.value if isinstance(v, Scalar) else None
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            got = quote(x) if isinstance(v, Scalar) else describe(v)
            self.err(v, f"{what} must be a number, got {got}", "bad-number")
            return None
        value = float(x)
        if not math.isfinite(value):
            self.err(v, f"{what} must be a finite number, got '{x}'", "bad-number")
        elif positive and value <= 0:
            self.err(v, f"{what} must be > 0, got {value:g}", "bad-number")
        elif minimum is not None and value < minimum:
            self.err(v, f"{what} must be >= {minimum:g}, got {value:g}", "bad-number")
        else:
            return value
        return None

    def numbers(self, v: Value, what: str, n: int, **kw) -> tuple[float, ...] | None:
        items = self.sequence(v, what)
        if items is None:
            return None
        if len(items) != n:
            self.err(v, f"{what} must be a list of {n} numbers, got {len(items)}", "bad-number")
            return None
        out = [self.number(item, f"{what}[{i}]", **kw) for i, item in enumerate(items)]
        return None if any(x is None for x in out) else tuple(out)

    def string(self, v: Value, what: str) -> str | None:
        if not (isinstance(v, Scalar) and isinstance(v.value, str) and v.value):
            self.err(v, f"{what} must be a non-empty string", "bad-type")
            return None
        return v.value

    def integer(self, v: Value, what: str, minimum: int = 1) -> int | None:
        x = v.value if isinstance(v, Scalar) else None
        if isinstance(x, bool) or not isinstance(x, int):
            self.err(v, f"{what} must be an integer", "bad-number")
            return None
        if x < minimum:
            self.err(v, f"{what} must be >= {minimum}, got {x}", "bad-number")
            return None
        return x

    def side(self, v: Value, what: str, lo: float, hi: float) -> bool:
        """True if the extent ``hi - lo`` fits :data:`MAX_SCENE_SIDE`; else reported."""
        if hi - lo > MAX_SCENE_SIDE:
            self.err(v, f"{what} spans {hi - lo:g} m; a scene is at most {MAX_SCENE_SIDE:g} m a side "
                        f"(coordinates are metres)", "scene-too-large")
            return False
        return True

    # -- the document ---------------------------------------------------------------------
    def read(self, root: Value) -> SceneSpec | None:
        top = self.mapping(root, "the scene spec", _TOP_KEYS)
        if top is None:
            return None
        val = {k: v for k, (_, v) in top.items()}
        if "version" in val:
            version = self.integer(val["version"], "version")
            if version is not None and version != 1:
                self.err(val["version"], "only scene spec version 1 exists; write 'version: 1'", "bad-version")
        name = (self.string(val["name"], "name") if "name" in val else None) or Path(self.file).stem
        height = self._optional(val, "wall_height", DEFAULT_WALL_HEIGHT)
        thick = self._optional(val, "wall_thickness", DEFAULT_WALL_THICKNESS)

        rooms, room_at, rooms_ok, names = self._rooms(val.get("rooms"))
        walls, wall_at, walls_ok = self._walls(val.get("walls"), thick or DEFAULT_WALL_THICKNESS)
        if rooms_ok and walls_ok and not rooms and not walls:
            self.err(root, "a scene needs 'rooms' (rectangles) or 'walls' (segments); add one", "no-structure")
        self._check_walls(rooms, room_at, walls, wall_at)
        structure_ok = rooms_ok and walls_ok and thick is not None
        if structure_ok:
            self._check_extent(rooms, room_at, walls, wall_at)

        bounds, bounds_ok = None, True
        if "bounds" in val:
            bounds = self._bounds(val["bounds"])
            bounds_ok = bounds is not None
        if bounds is None:
            bounds = compute_bounds(rooms, walls, thick or DEFAULT_WALL_THICKNESS)

        lines = _wall_lines(rooms, walls)
        doors, doors_ok = self._doors(val.get("doors"), lines, structure_ok)
        wall_boxes = None
        if structure_ok and doors_ok:
            wall_boxes = make_spec(name, rooms, walls, doors, [], height or DEFAULT_WALL_HEIGHT,
                                   thick, bounds).wall_boxes()
        objects, objects_ok = self._objects(val.get("objects"), rooms, names, bounds,
                                            inside_ok=rooms_ok and (bounds_ok or bool(rooms)),
                                            wall_boxes=wall_boxes)
        start = None
        if "start" in val:
            xyt = self.numbers(val["start"], "start", 3)
            start = None if xyt is None else (xyt[0], xyt[1], math.radians(xyt[2]))
        if self.diags.has_errors:
            return None
        spec = make_spec(name, rooms, walls, doors, objects, height, thick, bounds, start=start, source=self.file)
        if start is not None:
            self._check_start(spec, start, val["start"])
        return None if self.diags.has_errors else spec

    def _optional(self, val: dict, key: str, default: float) -> float | None:
        return self.number(val[key], key, positive=True) if key in val else default

    def _bounds(self, v: Value) -> tuple[float, ...] | None:
        bx = self.numbers(v, "bounds", 4)
        if bx is None:
            return None
        if bx[2] <= bx[0] or bx[3] <= bx[1]:
            self.err(v, "bounds must be [x0, y0, x1, y1] with x1 > x0 and y1 > y0", "bad-rect")
            return None
        if not (self.side(v, "bounds", bx[0], bx[2]) and self.side(v, "bounds", bx[1], bx[3])):
            return None
        return bx

    def _check_start(self, spec: SceneSpec, start, at: Value) -> None:
        from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance

        clearance = float(points_boxes_distance(start[:2], BoxSet(spec.obstacle_boxes())))
        if clearance <= AGENT_RADIUS_M:
            self.err(at, f"start ({start[0]:g}, {start[1]:g}) is {clearance:.2f} m from an obstacle; "
                         f"the agent (radius {AGENT_RADIUS_M} m) needs a clear spot", "bad-start")

    # -- structure ------------------------------------------------------------------------
    def _rooms(self, v: Value | None):
        """``(valid rooms, their rect values, all valid?, every name written)``."""
        rooms: list[RoomSpec] = []
        at: list[Value] = []
        names: dict[str, Value] = {}
        if v is None:
            return rooms, at, True, names
        items = self.sequence(v, "rooms")
        if items is None:
            return rooms, at, False, names
        ok = True
        for i, item in enumerate(items):
            m = self.mapping(item, f"rooms[{i}]", _ROOM_KEYS)
            if m is None:
                ok = False
                continue
            name = f"room{i}"
            if "name" in m:
                name = self.string(m["name"][1], "room name") or name
                if name in names:
                    self.err(m["name"][1], f"room name '{name}' is used twice (line {names[name].line}); "
                                           "room names must be unique", "duplicate-room")
                names.setdefault(name, m["name"][1])
            rtype = "living_room"
            if "type" in m:
                rtype = self.string(m["type"][1], "room type") or rtype
                if rtype not in ROOM_TYPES:
                    hint = did_you_mean(rtype, ROOM_TYPES)
                    self.err(m["type"][1], f"unknown room type '{rtype}'"
                                           + (hint or f"; use one of {', '.join(ROOM_TYPES)}"), "unknown-room-type")
            if "rect" not in m:
                self.err(item, f"rooms[{i}] needs 'rect: [x0, y0, x1, y1]'", "missing-key")
                ok = False
                continue
            rect = self._rect(m["rect"][1])
            if rect is None:
                ok = False
                continue
            for j, other in enumerate(rooms):
                ox = min(rect[2], other.rect[2]) - max(rect[0], other.rect[0])
                oy = min(rect[3], other.rect[3]) - max(rect[1], other.rect[1])
                if ox > _TOL and oy > _TOL:
                    self.err(m["rect"][1], f"room '{name}' overlaps room '{other.name}' (line {at[j].line}) by "
                                           f"{ox:.2f} x {oy:.2f} m; rooms may share an edge but not floor",
                             "overlapping-rooms")
            rooms.append(RoomSpec(name, rtype, rect))
            at.append(m["rect"][1])
        return rooms, at, ok, names

    def _rect(self, v: Value) -> tuple[float, ...] | None:
        rect = self.numbers(v, "rect", 4)
        if rect is None:
            return None
        if rect[2] - rect[0] < 0.6 or rect[3] - rect[1] < 0.6:
            self.err(v, f"rect {list(rect)} must be [x0, y0, x1, y1] with x1 - x0 and y1 - y0 "
                        f">= 0.6 m (the agent needs room to stand)", "bad-rect")
            return None
        if not (self.side(v, "room rect", rect[0], rect[2]) and self.side(v, "room rect", rect[1], rect[3])):
            return None
        return rect

    def _walls(self, v: Value | None, thick: float):
        walls: list[WallSpec] = []
        at: list[Value] = []
        if v is None:
            return walls, at, True
        items = self.sequence(v, "walls")
        if items is None:
            return walls, at, False
        ok = True
        for i, item in enumerate(items):
            xy = self.numbers(item, f"walls[{i}]", 4)
            if xy is None:
                ok = False
                continue
            x0, y0, x1, y1 = xy
            shown = f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}]"
            if abs(x1 - x0) > _TOL and abs(y1 - y0) > _TOL:
                self.err(item, f"wall {shown} is not axis-aligned; walls run along x (y0 == y1) or along y "
                               "(x0 == x1)", "bad-wall")
            elif abs(x1 - x0) + abs(y1 - y0) <= _TOL:
                self.err(item, f"wall {shown} has zero length", "bad-wall")
            elif self.side(item, "wall", 0.0, abs(x1 - x0) + abs(y1 - y0)):
                walls.append(WallSpec(min(x0, x1), y0, max(x0, x1), y0, thick) if abs(y1 - y0) <= _TOL
                             else WallSpec(x0, min(y0, y1), x0, max(y0, y1), thick))
                at.append(item)
                continue
            ok = False
        return walls, at, ok

    def _check_walls(self, rooms, room_at, walls, wall_at) -> None:
        """Overlapping walls: two extra walls on one line sharing a stretch, or one on a room edge."""
        for i, w in enumerate(walls):
            axis = "y" if w.horizontal else "x"
            coord = w.y0 if w.horizontal else w.x0
            for j in range(i):
                ov = _collinear_overlap(w, walls[j])
                if ov:
                    self.err(wall_at[i], f"wall overlaps the wall at line {wall_at[j].line} on {axis} = {coord:g} "
                                         f"from {ov[0]:g} to {ov[1]:g}; merge them into one segment or shorten "
                                         "one", "overlapping-walls")
            for r, rv in zip(rooms, room_at):
                for e in _room_edges(r):
                    ov = _collinear_overlap(w, e)
                    if ov:
                        self.err(wall_at[i], f"wall overlaps an edge of room '{r.name}' (line {rv.line}) on "
                                             f"{axis} = {coord:g} from {ov[0]:g} to {ov[1]:g}; room edges are "
                                             "walls already, remove or shorten this one", "overlapping-walls")

    def _check_extent(self, rooms, room_at, walls, wall_at) -> None:
        """The whole structure within :data:`MAX_SCENE_SIDE` a side: reported at the first room
        or wall (in file order) that takes it beyond."""
        items = [((r.rect[0], r.rect[1], r.rect[2], r.rect[3]), v) for r, v in zip(rooms, room_at)]
        items += [((w.x0, w.y0, w.x1, w.y1), v) for w, v in zip(walls, wall_at)]
        items.sort(key=lambda item: (item[1].line, item[1].col))
        box = None
        for (x0, y0, x1, y1), v in items:
            box = (x0, y0, x1, y1) if box is None else (min(box[0], x0), min(box[1], y0),
                                                        max(box[2], x1), max(box[3], y1))
            w, h = box[2] - box[0], box[3] - box[1]
            if max(w, h) > MAX_SCENE_SIDE:
                self.err(v, f"with this, the scene spans {w:g} x {h:g} m; a scene is at most "
                            f"{MAX_SCENE_SIDE:g} m a side (coordinates are metres)", "scene-too-large")
                return

    def _doors(self, v: Value | None, lines, structure_ok: bool) -> tuple[list[DoorSpec], bool]:
        doors: list[DoorSpec] = []
        if v is None:
            return doors, True
        items = self.sequence(v, "doors")
        if items is None:
            return doors, False
        ok = True
        narrowest = 2 * AGENT_RADIUS_M + 0.05
        for i, item in enumerate(items):
            m = self.mapping(item, f"doors[{i}]", _DOOR_KEYS)
            if m is None:
                ok = False
                continue
            width = DEFAULT_DOOR_WIDTH
            if "width" in m:
                width = self.number(m["width"][1], "door width", positive=True)
                if width is not None and width < narrowest:
                    self.err(m["width"][1], f"door width {width:g} m is too narrow for the agent (diameter "
                                            f"{2 * AGENT_RADIUS_M:g} m); use at least {narrowest:g}", "bad-number")
                    width = None
            if "at" not in m:
                self.err(item, f"doors[{i}] needs 'at: [x, y]', a point on a wall line", "missing-key")
                ok = False
                continue
            at = self.numbers(m["at"][1], "door 'at'", 2)
            key = door_line(at, lines) if at is not None and structure_ok else None
            if at is not None and structure_ok and key is None:
                self.err(m["at"][1], f"door at ({at[0]:g}, {at[1]:g}) is not on any wall; put 'at' on a room "
                                     "edge or a wall segment", "door-off-wall")
            if at is None or width is None or key is None:
                ok = False
                continue
            doors.append(DoorSpec(at, width, key[0]))
        return doors, ok

    # -- objects --------------------------------------------------------------------------
    def _objects(self, v: Value | None, rooms, names, bounds, inside_ok: bool, wall_boxes):
        objects: list[ObjectSpec] = []
        if v is None:
            return objects, True
        items = self.sequence(v, "objects")
        if items is None:
            return objects, False
        maps = [self.mapping(item, f"objects[{i}]", _OBJECT_KEYS) for i, item in enumerate(items)]
        ids: dict[int, Value] = {}
        given: list[int | None] = []
        for m in maps:
            iid = None
            if m is not None and "id" in m:
                iid = self.integer(m["id"][1], "object id", minimum=1)
                if iid is not None and iid in ids:
                    self.err(m["id"][1], f"object id {iid} is used twice (line {ids[iid].line}); "
                                         "ids must be unique", "duplicate-id")
                elif iid is not None:
                    ids[iid] = m["id"][1]
            given.append(iid)
        ok = all(m is not None for m in maps)
        next_id = 1
        for i, (item, m) in enumerate(zip(items, maps)):
            if m is None:
                continue
            iid = given[i]
            if "id" not in m:
                while next_id in ids:
                    next_id += 1
                iid = next_id
                ids[iid] = item
            obj = self._object(i, item, m, iid, names)
            if obj is None:
                ok = False
                continue
            if not self._place(obj, m["center"][1], rooms, bounds, inside_ok, wall_boxes):
                ok = False
            objects.append(obj)
        return objects, ok

    def _object(self, i: int, item: Value, m: dict, iid: int | None, names) -> ObjectSpec | None:
        """One object's own fields (category, center, size, ...), each checked on its own."""
        cat = None
        if "category" not in m:
            self.err(item, f"objects[{i}] needs 'category' (one of {', '.join(CATEGORIES)})", "missing-key")
        else:
            cat = self.string(m["category"][1], "category")
            if cat is not None and cat not in CATEGORIES:
                hint = did_you_mean(cat, CATEGORIES)
                self.err(m["category"][1], f"unknown category '{cat}'{hint or ';'} use one of "
                                           f"{', '.join(CATEGORIES)}", "unknown-category")
                cat = None
        center = None
        if "center" not in m:
            self.err(item, f"objects[{i}]{f' ({cat})' if cat else ''} needs 'center: [x, y]'", "missing-key")
        else:
            center = self.numbers(m["center"][1], "center", 2)
        size = self.numbers(m["size"][1], "size", 3, positive=True) if "size" in m \
            else (DEFAULT_SIZE[cat] if cat else None)
        yaw = self.number(m["yaw"][1], "yaw") if "yaw" in m else 0.0
        color = PALETTE[cat][0] if cat else None
        if "color" in m:
            color = self.numbers(m["color"][1], "color", 3, minimum=0.0)
            if color is not None and max(color) > 1.0:
                self.err(m["color"][1], f"color {list(color)} must be RGB in [0, 1] (divide 0-255 values by 255)",
                         "bad-number")
                color = None
        z = self.number(m["z"][1], "z", minimum=0.0) if "z" in m else (DEFAULT_ELEVATION.get(cat, 0.0) if cat else 0.0)
        room = None
        if "room" in m:
            room = self.string(m["room"][1], "room")
            if room is not None and room not in names:
                self.err(m["room"][1], f"no room named '{room}'{did_you_mean(room, names)}; rooms are: "
                                       f"{', '.join(sorted(names)) or 'none'}", "unknown-room")
                room = False
        fields = (cat, center, size, yaw, color, z, iid)
        if any(f is None for f in fields) or room is False:
            return None
        return ObjectSpec(iid, cat, center, size, math.radians(yaw), tuple(color), room, z)

    def _place(self, obj: ObjectSpec, at: Value, rooms, bounds, inside_ok: bool, wall_boxes) -> bool:
        """The object inside the apartment and clear of the walls (when those are valid)."""
        c, s = obj.center, obj.size
        if inside_ok and not object_inside(obj, rooms, bounds):
            self.err(at, f"{obj.category} at ({c[0]:g}, {c[1]:g}) with size {s[0]:g} x {s[1]:g} m reaches "
                         "outside the apartment; move it inside a room", "object-outside")
            return False
        k = object_wall_overlap(obj, wall_boxes) if wall_boxes is not None else None
        if k is not None:
            b = wall_boxes[k].aabb()
            self.err(at, f"{obj.category} at ({c[0]:g}, {c[1]:g}) cuts into the wall spanning "
                         f"x {b[0]:.2f}..{b[2]:.2f}, y {b[1]:.2f}..{b[3]:.2f}; move it clear of the wall",
                     "object-in-wall")
            return False
        return True
