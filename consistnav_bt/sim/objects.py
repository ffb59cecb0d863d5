"""The object categories and how each is built from pybullet primitives.

Every object is a box footprint on the floor (``size = (width, depth, height)``, facing
``yaw``) and, for rendering, a handful of coloured primitives (:class:`Part`) inside that
box, so that a chair has legs, a seat and a backrest, a bed has a mattress and a headboard,
a plant has a pot and foliage. The look-alike distractors are built on purpose from the
same recipes as the targets they imitate:

==============  ==============================================================
target          look-alike distractors
==============  ==============================================================
sofa            armchair (the sofa recipe at one-seat size), bench (padded slab)
bed             bench, sofa
tv_monitor      picture (a dark frame on the wall at screen height)
plant           decor_plant (a slender vase with small foliage)
chair           armchair
==============  ==============================================================

``cabinet`` and ``table`` are furniture that is never a target.

The object frame: x points to the object's front (along ``yaw``), y to its left, z up from
the object's base elevation ``z``; the footprint spans ``depth`` along x and ``width``
along y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from consistnav_bt.task import (CATEGORIES, DISTRACTORS,  # noqa: F401 (re-exported)
                                TARGET_CATEGORIES)

#: The categories are the task's (:mod:`consistnav_bt.task`); this module says how each is built.
TARGETS = TARGET_CATEGORIES

#: Default (width, depth, height) in metres, used when a spec leaves ``size`` out.
DEFAULT_SIZE: dict[str, tuple[float, float, float]] = {
    "chair": (0.48, 0.5, 0.9),
    "bed": (1.6, 2.0, 1.0),
    "plant": (0.5, 0.5, 1.0),
    "toilet": (0.42, 0.68, 0.78),
    "tv_monitor": (1.2, 0.4, 1.2),
    "sofa": (1.9, 0.9, 0.85),
    "armchair": (0.85, 0.85, 0.85),
    "bench": (1.3, 0.45, 0.48),
    "picture": (0.8, 0.04, 0.6),
    "decor_plant": (0.3, 0.3, 0.9),
    "cabinet": (0.9, 0.45, 1.2),
    "table": (1.2, 0.8, 0.75),
}

#: (min, max) of (width, depth, height) the generator draws from.
SIZE_RANGE: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "chair": ((0.42, 0.44, 0.8), (0.55, 0.56, 1.0)),
    "bed": ((1.4, 1.9, 0.85), (1.8, 2.1, 1.15)),
    "plant": ((0.4, 0.4, 0.7), (0.65, 0.65, 1.4)),
    "toilet": ((0.38, 0.62, 0.72), (0.45, 0.72, 0.82)),
    "tv_monitor": ((0.9, 0.35, 1.0), (1.5, 0.45, 1.35)),
    "sofa": ((1.6, 0.8, 0.75), (2.2, 0.95, 0.9)),
    "armchair": ((0.75, 0.75, 0.75), (0.95, 0.9, 0.9)),
    "bench": ((1.1, 0.4, 0.42), (1.6, 0.5, 0.5)),
    "picture": ((0.5, 0.04, 0.4), (1.1, 0.05, 0.8)),
    "decor_plant": ((0.25, 0.25, 0.7), (0.35, 0.35, 1.1)),
    "cabinet": ((0.6, 0.4, 0.8), (1.2, 0.5, 1.8)),
    "table": ((0.8, 0.7, 0.72), (1.6, 0.9, 0.78)),
}

#: Colour palettes (RGB in [0, 1]) the generator picks from; the first is the default.
PALETTE: dict[str, tuple[tuple[float, float, float], ...]] = {
    "chair": ((0.55, 0.35, 0.2), (0.2, 0.2, 0.22), (0.8, 0.75, 0.65), (0.3, 0.45, 0.6)),
    "bed": ((0.35, 0.45, 0.65), (0.7, 0.3, 0.3), (0.45, 0.6, 0.45), (0.6, 0.55, 0.5)),
    "plant": ((0.2, 0.55, 0.2), (0.25, 0.5, 0.15), (0.15, 0.45, 0.25)),
    "toilet": ((0.95, 0.95, 0.95), (0.9, 0.9, 0.85)),
    "tv_monitor": ((0.08, 0.08, 0.1), (0.15, 0.15, 0.15), (0.2, 0.2, 0.25)),
    "sofa": ((0.45, 0.25, 0.2), (0.3, 0.35, 0.5), (0.5, 0.5, 0.45), (0.25, 0.4, 0.3)),
    "armchair": ((0.5, 0.3, 0.22), (0.35, 0.35, 0.55), (0.55, 0.5, 0.4), (0.3, 0.45, 0.35)),
    "bench": ((0.55, 0.4, 0.3), (0.4, 0.3, 0.3), (0.45, 0.45, 0.55)),
    "picture": ((0.1, 0.1, 0.1), (0.4, 0.28, 0.15), (0.2, 0.2, 0.25)),
    "decor_plant": ((0.35, 0.55, 0.25), (0.3, 0.5, 0.3), (0.45, 0.55, 0.3)),
    "cabinet": ((0.6, 0.45, 0.3), (0.85, 0.85, 0.8), (0.35, 0.25, 0.2)),
    "table": ((0.6, 0.45, 0.3), (0.4, 0.3, 0.2), (0.85, 0.85, 0.85)),
}

#: Base elevation in metres for categories that do not stand on the floor.
DEFAULT_ELEVATION: dict[str, float] = {"picture": 1.15}


@dataclass(frozen=True)
class Part:
    """One primitive of an object, in the object frame.

    ``shape`` is ``box`` (``dims`` = full extents x, y, z), ``cylinder`` (``dims`` =
    (radius, length)) or ``sphere`` (``dims`` = (radius,)); ``pos`` is its centre.
    """

    shape: str
    pos: tuple[float, float, float]
    dims: tuple[float, ...]
    rgb: tuple[float, float, float]


def _shade(rgb, k: float) -> tuple[float, float, float]:
    """``rgb`` lightened (k > 1) or darkened (k < 1), clipped to [0, 1]."""
    return tuple(min(1.0, max(0.0, c * k)) for c in rgb)


def _box(x, y, z, dx, dy, dz, rgb) -> Part:
    return Part("box", (x, y, z), (dx, dy, dz), tuple(rgb))


def _chair(w, d, h, rgb):
    seat = min(0.47, 0.55 * h)
    leg = 0.04
    parts = [_box(sx * (d / 2 - leg), sy * (w / 2 - leg), (seat - 0.05) / 2, leg, leg, seat - 0.05,
                  _shade(rgb, 0.6)) for sx in (1, -1) for sy in (1, -1)]
    parts.append(_box(0, 0, seat - 0.03, d, w, 0.06, rgb))
    parts.append(_box(-d / 2 + 0.03, 0, (seat + h) / 2, 0.06, w, h - seat, _shade(rgb, 0.85)))
    return parts


def _sofa(w, d, h, rgb):
    arm, back = min(0.18, 0.2 * w), min(0.22, 0.3 * d)
    return [
        _box(0, 0, 0.15, d, w, 0.3, _shade(rgb, 0.7)),
        _box(back / 2, 0, 0.36, d - back, w - 2 * arm, 0.12, _shade(rgb, 1.15)),
        _box(-d / 2 + back / 2, 0, h / 2, back, w, h, rgb),
        _box(0, w / 2 - arm / 2, 0.31, d, arm, 0.62, _shade(rgb, 0.9)),
        _box(0, -w / 2 + arm / 2, 0.31, d, arm, 0.62, _shade(rgb, 0.9)),
    ]


def _bed(w, d, h, rgb):
    wood = (0.45, 0.32, 0.2)
    return [
        _box(0, 0, 0.15, d, w, 0.3, wood),
        _box(0.03, 0, 0.41, d - 0.1, w - 0.06, 0.22, (0.93, 0.93, 0.9)),
        _box(0.2, 0, 0.53, d * 0.62, w - 0.02, 0.04, rgb),
        _box(-d / 2 + 0.04, 0, h / 2, 0.08, w, h, _shade(wood, 0.8)),
        _box(-d / 2 + 0.3, w / 4, 0.56, 0.3, w * 0.4, 0.1, (0.98, 0.98, 0.98)),
        _box(-d / 2 + 0.3, -w / 4, 0.56, 0.3, w * 0.4, 0.1, (0.98, 0.98, 0.98)),
    ]


def _bench(w, d, h, rgb):
    wood = _shade(rgb, 0.6)
    return [
        _box(0, 0, h - 0.07, d, w, 0.06, wood),
        _box(0, 0, h - 0.02, d - 0.04, w - 0.06, 0.05, rgb),
        _box(0, w / 2 - 0.08, (h - 0.1) / 2, d * 0.9, 0.06, h - 0.1, wood),
        _box(0, -w / 2 + 0.08, (h - 0.1) / 2, d * 0.9, 0.06, h - 0.1, wood),
    ]


def _toilet(w, d, h, rgb):
    tank = 0.2
    bowl_r = w / 2
    return [
        _box(-d / 2 + tank / 2, 0, (0.4 + h) / 2, tank, w, h - 0.4, rgb),
        Part("cylinder", (0.06, 0, 0.19), (0.14, 0.38), tuple(rgb)),
        Part("cylinder", (d / 2 - bowl_r, 0, 0.37), (bowl_r, 0.06), _shade(rgb, 0.97)),
        _box(-d / 2 + tank + 0.05, 0, 0.37, 0.1, w * 0.8, 0.06, _shade(rgb, 0.97)),
    ]


def _tv(w, d, h, rgb):
    stand_h = 0.45
    screen_h = max(0.3, h - stand_h - 0.05)
    return [
        _box(0, 0, stand_h / 2, d, w, stand_h, (0.3, 0.22, 0.16)),
        _box(-0.05, 0, stand_h + 0.03, 0.12, 0.25, 0.06, (0.1, 0.1, 0.1)),
        _box(-0.05, 0, stand_h + 0.05 + screen_h / 2, 0.04, w * 0.95, screen_h, _shade(rgb, 1.0)),
        _box(-0.025, 0, stand_h + 0.05 + screen_h / 2, 0.01, w * 0.9, screen_h * 0.88, (0.02, 0.03, 0.06)),
    ]


def _picture(w, d, h, rgb):
    canvas = ((0.8, 0.6, 0.3), (0.3, 0.5, 0.7), (0.7, 0.3, 0.3), (0.15, 0.15, 0.2))
    k = int(round(sum(rgb) * 1000)) % len(canvas)  # the canvas follows the frame colour
    return [
        _box(0, 0, h / 2, d * 0.7, w, h, rgb),
        _box(d * 0.35, 0, h / 2, d * 0.3, w * 0.85, h * 0.82, canvas[k]),
    ]


def _plant(w, d, h, rgb):
    r = min(w, d) / 2
    pot_h = min(0.35, 0.35 * h)
    pot_r = 0.55 * r
    fol = r
    return [
        Part("cylinder", (0, 0, pot_h / 2), (pot_r, pot_h), (0.72, 0.38, 0.22)),
        Part("sphere", (0, 0, h - fol), (fol,), tuple(rgb)),
        Part("sphere", (0.3 * r, -0.25 * r, max(pot_h + 0.6 * fol, h - 1.6 * fol)), (0.7 * fol,), _shade(rgb, 0.8)),
        Part("sphere", (-0.3 * r, 0.3 * r, max(pot_h + 0.5 * fol, h - 1.5 * fol)), (0.65 * fol,), _shade(rgb, 1.2)),
    ]


def _decor_plant(w, d, h, rgb):
    r = min(w, d) / 2
    vase_h = 0.5 * h
    return [
        Part("cylinder", (0, 0, vase_h / 2), (0.45 * r, vase_h), (0.85, 0.85, 0.9)),
        Part("cylinder", (0, 0, vase_h + 0.15 * h), (0.02, 0.3 * h), (0.35, 0.3, 0.2)),
        Part("sphere", (0, 0, h - 0.6 * r), (0.6 * r,), tuple(rgb)),
        Part("sphere", (0.3 * r, 0.1 * r, h - 1.3 * r), (0.45 * r,), _shade(rgb, 0.85)),
    ]


def _cabinet(w, d, h, rgb):
    return [
        _box(0, 0, h / 2, d, w, h, rgb),
        _box(d / 2 + 0.003, 0, h / 2, 0.006, 0.015, h * 0.94, _shade(rgb, 0.55)),
        _box(d / 2 + 0.01, 0.05, h * 0.55, 0.02, 0.02, 0.12, (0.75, 0.75, 0.75)),
        _box(d / 2 + 0.01, -0.05, h * 0.55, 0.02, 0.02, 0.12, (0.75, 0.75, 0.75)),
    ]


def _table(w, d, h, rgb):
    leg = 0.05
    parts = [_box(0, 0, h - 0.02, d, w, 0.04, rgb)]
    parts += [_box(sx * (d / 2 - leg), sy * (w / 2 - leg), (h - 0.04) / 2, leg, leg, h - 0.04,
                   _shade(rgb, 0.75)) for sx in (1, -1) for sy in (1, -1)]
    return parts


_BUILDERS = {
    "chair": _chair, "sofa": _sofa, "armchair": _sofa, "bed": _bed, "bench": _bench,
    "toilet": _toilet, "tv_monitor": _tv, "picture": _picture, "plant": _plant,
    "decor_plant": _decor_plant, "cabinet": _cabinet, "table": _table,
}


def parts(category: str, size: tuple[float, float, float], rgb: tuple[float, float, float]) -> list[Part]:
    """The primitives that draw one object of ``category`` (see the module docstring)."""
    w, d, h = (float(v) for v in size)
    return _BUILDERS[category](w, d, h, tuple(float(c) for c in rgb))


def is_wall_mounted(category: str) -> bool:
    """True for objects that hang on a wall rather than stand on the floor."""
    return DEFAULT_ELEVATION.get(category, 0.0) > 0.0


def yaw_facing(dx: float, dy: float) -> float:
    """The yaw (radians) of an object whose front faces direction ``(dx, dy)``."""
    return math.atan2(dy, dx)
