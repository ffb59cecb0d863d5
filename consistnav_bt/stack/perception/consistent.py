"""View-consistent errors of the simulated detector: persistent labels, ITM offsets, FP anchors.

A real open-vocabulary detector does not fail afresh every frame: the same armchair seen
from the same side is "sofa" every time, a patterned rug fires from every view of it, and an
image-text matcher can prefer a look-alike to the target for a whole episode. This module
holds the pure pieces :class:`~consistnav_bt.stack.perception.simulated.SimulatedDetector`
uses to model that (the knobs are :class:`~consistnav_bt.stack.perception.noise.NoiseModel`'s
``correlation``, ``view_sectors``, ``distance_band_m``, ``itm_instance_noise`` and
``fp_anchor_*``):

counter-based randomness
    :func:`hash_uniform` and :func:`hash_normal` turn a key (the episode seed, a tag, and
    integers such as an instance id, a view sector and a distance band) into a number, the
    same every time the key is the same (splitmix64, the same on every platform and numpy
    version). A persistent draw is a function of its key, so nothing has to be stored and the
    order in which frames or instances are seen does not matter.
view keys
    :func:`view_key` is the (view sector, distance band) from which an instance is seen:
    the direction from the instance's centre to the camera in ``view_sectors`` equal
    sectors, and the horizontal distance in bands ``distance_band_m`` wide, both shifted by
    a per-instance phase so the boundaries of different instances do not line up.
anchors
    :func:`place_anchors` puts ``Poisson(fp_anchors_per_room)`` false-positive places in
    each room of a :class:`SceneLayout`: half on a wall (0.3-1.5 m up, facing into the
    room), half on the floor 0.3-0.9 m in front of a wall (facing into the room, give or
    take 30 degrees), never in a doorway nor on the floor under furniture. :func:`anchor_in_view` says whether the camera
    sees one: within ``fp_anchor_fov_deg`` of its facing direction, at most
    ``fp_anchor_range`` away, inside the image, and not hidden (the depth at its pixel is
    its own distance, within :data:`ANCHOR_DEPTH_TOL`).

>>> hash_uniform(7, TAG_LABEL, 3, 2, 1) == hash_uniform(7, TAG_LABEL, 3, 2, 1)
True
>>> hash_uniform(7, TAG_LABEL, 3, 2, 1) != hash_uniform(8, TAG_LABEL, 3, 2, 1)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Any, Mapping

import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.perception.projection import to_world
from consistnav_bt.task import lookalike_group

_MASK = (1 << 64) - 1
_NORMAL = NormalDist()

#: Tags that keep the persistent draws of different quantities independent.
TAG_LABEL, TAG_MIX, TAG_ITM, TAG_SECTOR_PHASE, TAG_BAND_PHASE = 1, 2, 3, 4, 5
TAG_PLACE, TAG_FIRE, TAG_ANCHOR_SCORE, TAG_ANCHOR_ITM = 6, 7, 8, 9

#: Metres: an anchor is hidden if the depth at its pixel differs from its distance by more.
ANCHOR_DEPTH_TOL = 0.25
#: Metres from a room's corner an anchor keeps; how far a wall anchor sits off the wall.
ANCHOR_CORNER_MARGIN = 0.3
ANCHOR_WALL_OFFSET = 0.01


def _splitmix64(x: int) -> int:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


def _hash(keys: tuple[int, ...]) -> int:
    h = 0
    for k in keys:
        h = _splitmix64(h ^ (int(k) & _MASK))
    return h


def hash_uniform(*keys: int) -> float:
    """A uniform number in ``[0, 1)`` that is a function of the integer ``keys``."""
    return (_hash(keys) >> 11) * 2.0 ** -53


def hash_normal(*keys: int) -> float:
    """A standard normal number that is a function of the integer ``keys`` (inverse CDF)."""
    return _NORMAL.inv_cdf(((_hash(keys) >> 11) + 0.5) * 2.0 ** -53)


def hash_poisson(lam: float, *keys: int) -> int:
    """A Poisson(``lam``) count that is a function of ``keys`` (inversion; capped at 100)."""
    u = hash_uniform(*keys)
    k, p = 0, math.exp(-lam)
    cdf = p
    while u >= cdf and k < 100:
        k += 1
        p *= lam / k
        cdf += p
    return k


# -- the scene the detector knows ---------------------------------------------------------

@dataclass(frozen=True)
class SceneLayout:
    """What the simulated detector knows of the scene besides the segmentation.

    ``centres`` ``{instance_id: (x, y)}`` (the view keys; an instance without one gets its
    centre estimated from the view), ``rooms`` ``(x0, y0, x1, y1)`` rectangles on the wall
    centre lines, ``doors`` ``(x, y, width, horizontal)`` and object ``footprints``
    ``(x, y, half_along, half_across, yaw)`` (where anchors go: not in a doorway, not on
    the floor under furniture), ``wall_thickness`` metres.
    """

    centres: Mapping[int, tuple[float, float]] = field(default_factory=dict)
    rooms: tuple[tuple[float, float, float, float], ...] = ()
    doors: tuple[tuple[float, float, float, bool], ...] = ()
    footprints: tuple[tuple[float, float, float, float, float], ...] = ()
    wall_thickness: float = 0.1

    @classmethod
    def of_world(cls, world: Any) -> "SceneLayout":
        """The layout of a world with ``instances`` (objects with ``center``) and an optional
        ``spec`` with ``rooms`` (``rect``), ``doors`` (``at``, ``width``, ``horizontal``) and
        ``wall_thickness`` (a :class:`~consistnav_bt.sim.world.PyBulletWorld`; read by
        attribute, so the stack does not import the simulator)."""
        objects = {int(i): o for i, o in getattr(world, "instances", {}).items() if hasattr(o, "center")}
        centres = {i: (float(o.center[0]), float(o.center[1])) for i, o in objects.items()}
        footprints = tuple((float(o.center[0]), float(o.center[1]), float(o.size[1]) / 2.0,
                            float(o.size[0]) / 2.0, float(o.yaw))
                           for o in objects.values() if hasattr(o, "size") and hasattr(o, "yaw"))
        spec = getattr(world, "spec", None)
        if spec is None:
            return cls(centres=centres, footprints=footprints)
        rooms = tuple(tuple(float(v) for v in r.rect) for r in getattr(spec, "rooms", ()))
        doors = tuple((float(d.at[0]), float(d.at[1]), float(d.width), bool(d.horizontal))
                      for d in getattr(spec, "doors", ()))
        return cls(centres=centres, rooms=rooms, doors=doors, footprints=footprints,
                   wall_thickness=float(getattr(spec, "wall_thickness", 0.1)))


# -- view keys ----------------------------------------------------------------------------

def view_key(camera_xy, centre_xy, sectors: int, band_m: float, seed: int, instance_id: int) -> tuple[int, int]:
    """``(sector, band)`` from which the instance at ``centre_xy`` is seen (module docstring)."""
    dx, dy = float(camera_xy[0]) - float(centre_xy[0]), float(camera_xy[1]) - float(centre_xy[1])
    turns = math.atan2(dy, dx) / (2.0 * math.pi) + hash_uniform(seed, TAG_SECTOR_PHASE, instance_id)
    sector = int(math.floor((turns % 1.0) * sectors)) % sectors
    band = int(math.floor(math.hypot(dx, dy) / band_m + hash_uniform(seed, TAG_BAND_PHASE, instance_id)))
    return sector, band


def centre_from_view(box: tuple[int, int, int, int], distance: float, pose, camera: CameraSpec) -> np.ndarray:
    """A world ``(x, y)`` for an instance with no known centre: ``distance`` along the ray
    through its box's centre column (a view-dependent estimate; prefer true centres)."""
    col = (box[0] + box[2] - 1) / 2.0
    right = (col - camera.cx) / camera.fx * distance
    return to_world(np.array([distance]), np.array([right]), np.asarray(pose, float))[0]


# -- anchors ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Anchor:
    """A place that makes the detector hallucinate, stable for the episode.

    ``xyz`` its point (metres; z above the floor), ``facing`` the direction it faces
    (radians), ``on_wall`` wall or floor; ``label_u``, ``score_u``, ``itm_z`` its stable
    draws (:func:`anchor_label`, the score ``fp_score_min + (fp_score_max - fp_score_min) *
    score_u``, the ITM offset ``itm_instance_noise * itm_z``).
    """

    index: int
    room: int
    xyz: tuple[float, float, float]
    facing: float
    on_wall: bool
    label_u: float
    score_u: float
    itm_z: float


def _edges(rect, inset: float):
    """The four inner wall faces of a room: ``(start (x, y), unit along, inward normal angle, length, horizontal)``."""
    x0, y0, x1, y1 = rect
    return [((x0, y0 + inset), (1.0, 0.0), math.pi / 2, x1 - x0, True),
            ((x0, y1 - inset), (1.0, 0.0), -math.pi / 2, x1 - x0, True),
            ((x0 + inset, y0), (0.0, 1.0), 0.0, y1 - y0, False),
            ((x1 - inset, y0), (0.0, 1.0), math.pi, y1 - y0, False)]


def _in_doorway(x: float, y: float, horizontal: bool, doors, thickness: float) -> bool:
    for dx, dy, width, dh in doors:
        if dh != horizontal:
            continue
        across, along = (abs(dy - y), abs(dx - x)) if horizontal else (abs(dx - x), abs(dy - y))
        if across <= thickness + 0.05 and along <= width / 2.0 + ANCHOR_CORNER_MARGIN:
            return True
    return False


def _under_furniture(x: float, y: float, footprints, margin: float = 0.1) -> bool:
    for cx, cy, along, across, yaw in footprints:
        dx, dy = x - cx, y - cy
        a, b = dx * math.cos(yaw) + dy * math.sin(yaw), -dx * math.sin(yaw) + dy * math.cos(yaw)
        if abs(a) <= along + margin and abs(b) <= across + margin:
            return True
    return False


def place_anchors(layout: SceneLayout, per_room: float, seed: int, attempts: int = 8) -> tuple[Anchor, ...]:
    """The episode's anchors: ``Poisson(per_room)`` per room of ``layout`` (module docstring).

    Every draw is a :func:`hash_uniform` of ``(seed, TAG_PLACE, room, anchor, attempt,
    field)``, so the anchors are a function of the seed and the layout. A spot in a doorway,
    or on the floor within 0.1 m of an object's footprint, is drawn again (up to
    ``attempts`` times, then the anchor is dropped).
    """
    if per_room <= 0:
        return ()
    out: list[Anchor] = []
    inset = layout.wall_thickness / 2.0 + ANCHOR_WALL_OFFSET
    for r, rect in enumerate(layout.rooms):
        edges = [e for e in _edges(rect, inset) if e[3] > 2 * ANCHOR_CORNER_MARGIN]
        if not edges:
            continue
        weights = np.array([e[3] - 2 * ANCHOR_CORNER_MARGIN for e in edges])
        cum = np.cumsum(weights) / weights.sum()
        for a in range(hash_poisson(per_room, seed, TAG_PLACE, r)):
            for attempt in range(attempts):
                u = [hash_uniform(seed, TAG_PLACE, r, a, attempt, k) for k in range(5)]
                (sx, sy), (ax, ay), normal, length, horizontal = edges[min(int(np.searchsorted(cum, u[0], "right")),
                                                                          len(edges) - 1)]
                t = ANCHOR_CORNER_MARGIN + u[1] * (length - 2 * ANCHOR_CORNER_MARGIN)
                x, y = sx + ax * t, sy + ay * t
                if _in_doorway(x, y, horizontal, layout.doors, layout.wall_thickness):
                    continue
                on_wall = u[2] < 0.5
                if on_wall:
                    z, facing = 0.3 + 1.2 * u[3], normal
                else:
                    off = 0.3 + 0.6 * u[3]
                    x, y, z = x + off * math.cos(normal), y + off * math.sin(normal), 0.0
                    facing = normal + math.radians(30.0) * (2.0 * u[4] - 1.0)
                    if _under_furniture(x, y, layout.footprints):
                        continue
                out.append(Anchor(len(out), r, (x, y, z), facing, on_wall,
                                  hash_uniform(seed, TAG_PLACE, r, a, -1, 0),
                                  hash_uniform(seed, TAG_PLACE, r, a, -1, 1),
                                  hash_normal(seed, TAG_PLACE, r, a, -1, 2)))
                break
    return tuple(out)


def anchor_label(anchor: Anchor, target: str) -> str:
    """The anchor's stable label for ``target``: the target itself for half of the anchors,
    one of its look-alikes for the other half (the target if it has none)."""
    others = sorted(lookalike_group(target) - {target})
    if not others or anchor.label_u < 0.5:
        return target
    return others[min(int((anchor.label_u - 0.5) * 2 * len(others)), len(others) - 1)]


def anchor_in_view(anchor: Anchor, pose, depth: np.ndarray, camera: CameraSpec, fov_deg: float,
                   max_range: float) -> tuple[int, int, float] | None:
    """``(row, col, along)`` of the anchor's pixel if the camera at ``pose`` sees it from a
    direction it fires from, else None (module docstring)."""
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    ax, ay, az = anchor.xyz
    dx, dy = x - ax, y - ay
    if math.hypot(dx, dy) > max_range:
        return None
    off = abs((math.atan2(dy, dx) - anchor.facing + math.pi) % (2.0 * math.pi) - math.pi)
    if math.degrees(off) > fov_deg / 2.0:
        return None
    along = -dx * math.cos(th) - dy * math.sin(th)
    if along <= 1e-6:
        return None
    right = -dx * math.sin(th) + dy * math.cos(th)
    col = int(round(camera.cx + camera.fx * right / along))
    row = int(round(camera.cy + camera.fy * (camera.height_m - az) / along))
    h, w = depth.shape
    if not (0 <= row < h and 0 <= col < w):
        return None
    seen = float(depth[row, col])
    if not math.isfinite(seen) or abs(seen - along) > ANCHOR_DEPTH_TOL:
        return None
    return row, col, along


def anchor_box(row: int, col: int, along: float, size_m: float, camera: CameraSpec) -> tuple[int, int, int, int]:
    """The ``(x0, y0, x1, y1)`` image box of a ``size_m`` square centred at ``(row, col)``,
    ``along`` metres away, clipped to the image (at least 2 px a side)."""
    half = max(1, int(round(size_m / 2.0 * camera.fx / along)))
    return (max(0, col - half), max(0, row - half), min(camera.width, col + half), min(camera.height, row + half))
