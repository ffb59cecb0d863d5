"""ObjectNav episodes: a start pose, a target category, its view points, the shortest path.

Habitat ObjectNav conventions (DESIGN.md, "The simulated task"):

- **view points** of a target instance are the free cells of the ground-truth grid
  (:class:`~consistnav_bt.sim.grid.NavGrid`, agent radius inflated) whose centre lies
  within ``view_radius`` (1.0 m) of the instance's footprint *and* sees it: a 2D ray from
  the cell centre to the nearest point of the footprint, or to its centre, is not cut by
  a wall or by another object spanning the camera height (0.88 m; a low table or a sofa
  does not hide what is behind it, a cabinet or a wall does). An episode's view points
  are those of every instance of the target category.
- **geodesic** is the shortest-path length from the start to the nearest view point, on
  the grid (fast marching); SPL divides by it.
- **feasible** is False when the target has no view point or none is reachable from the
  start: such an episode is kept and flagged, not dropped, and not an error.
- **success** is STOP within ``success_distance`` (0.2 m) of a view point
  (:func:`evaluate_stop`; Euclidean distance to the nearest view-point cell centre).

Starts are drawn on the largest connected free region, at least ``min_start_distance``
(geodesic) from the nearest view point when the target is reachable, with a uniform
heading. If no start is that far, the farthest one is used, unless the suite's
``protocol:`` sets ``min_start_distance`` itself: then it is an error
(:class:`StartDistanceError`), not a silent fallback. Target categories cycle through
those present in the scene (after the ``targets`` filter) in a seeded order, so a scene's
episodes cover its categories evenly. A scene with none of the requested categories
yields no episodes.

A suite's ``protocol:`` keys, their defaults and ranges are :data:`PROTOCOL`.
"""

from __future__ import annotations

import difflib
import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance, segments_blocked
from consistnav_bt.sim.grid import NavGrid, distance_to_cells
from consistnav_bt.sim.spec import SceneSpec
from consistnav_bt.task import AGENT_RADIUS_M, CAMERA_HEIGHT_M, MAX_STEPS, SUCCESS_DISTANCE_M
from consistnav_bt.task import TARGET_CATEGORIES as TARGETS

#: The largest distance a protocol key may name (m): no scene is larger than this a side
#: (:data:`~consistnav_bt.sim.spec.MAX_SCENE_SIDE`).
MAX_DISTANCE_M = 50.0


@dataclass(frozen=True)
class ProtocolKey:
    """One key of a suite's ``protocol:``: its default, its range and who reads it.

    Attributes:
        name: the key.
        default: its value when the suite does not set it.
        low, high: the inclusive range; ``low_open`` makes ``low`` itself invalid (> low).
        integer: the value must be a whole number.
        reader: the module that reads it (``episodes``: this one; ``world``: the pybullet
            world, through the trial worker).
        meaning: one line for the docs and the messages.
    """

    name: str
    default: float
    low: float
    high: float
    integer: bool = False
    low_open: bool = False
    reader: str = "episodes"
    meaning: str = ""

    def problem(self, v) -> str | None:
        """What is wrong with ``v`` for this key, or None."""
        kind = "an integer" if self.integer else "a number"
        rng = f"{'(' if self.low_open else '['}{_num(self.low)}, {_num(self.high)}]"
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or (self.integer and not float(v).is_integer()):
            return f"protocol '{self.name}' must be {kind} in {rng}, got {v!r}"
        if v < self.low or (self.low_open and v == self.low) or v > self.high:
            return f"protocol '{self.name}' must be {kind} in {rng}, got {v!r} ({self.meaning})"
        return None


#: Every key a suite's ``protocol:`` may set (docs/scenes.md's table). One source of truth
#: for :func:`check_protocol`, the suite checks and the docs.
PROTOCOL: dict[str, ProtocolKey] = {k.name: k for k in (
    ProtocolKey("success_distance", SUCCESS_DISTANCE_M, 0.0, MAX_DISTANCE_M, low_open=True,
                meaning="m, STOP this close to a view point succeeds"),
    ProtocolKey("max_steps", MAX_STEPS, 1, 1_000_000, integer=True,
                meaning="step budget, copied into each episode"),
    ProtocolKey("view_radius", 1.0, 0.0, MAX_DISTANCE_M, low_open=True,
                meaning="m, view points lie this close to the footprint"),
    ProtocolKey("min_start_distance", 1.0, 0.0, MAX_DISTANCE_M,
                meaning="m, geodesic from the start to the nearest view point"),
    ProtocolKey("agent_radius", AGENT_RADIUS_M, 0.0, 1.0, low_open=True,
                meaning="m, inflation of the ground-truth grid"),
    ProtocolKey("odometry_noise", 0.0, 0.0, 1.0, reader="world",
                meaning="relative std of the dead-reckoned pose, 0 = exact"),
)}

#: Protocol keys this module reads, and their defaults (``odometry_noise`` is the world's).
DEFAULT_PROTOCOL: dict = {k.name: k.default for k in PROTOCOL.values() if k.reader == "episodes"}


def _num(x: float) -> str:
    """``1000000`` not ``1e+06``, ``0.2`` not ``0.20000``."""
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


class StartDistanceError(InputError):
    """A suite's ``protocol.min_start_distance`` that a scene cannot meet (``bad-protocol``)."""

    def __init__(self, message: str):
        super().__init__(message, code="bad-protocol")


def protocol_problems(protocol: dict | None) -> list[tuple[str, str]]:
    """Every problem of a ``protocol:`` mapping, as ``(key, message)``; ``[]`` when valid.

    An unknown key is a problem too (with a did-you-mean), so a typo is not silently ignored.
    """
    out: list[tuple[str, str]] = []
    for key, v in (protocol or {}).items():
        spec = PROTOCOL.get(key)
        if spec is None:
            close = difflib.get_close_matches(str(key), list(PROTOCOL), n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            out.append((key, f"unknown protocol key '{key}'; {hint}known keys: {', '.join(PROTOCOL)}"))
            continue
        problem = spec.problem(v)
        if problem is not None:
            out.append((key, problem))
    return out


@dataclass
class EpisodeSpec:
    """One episode (see the module docstring).

    ``start`` is ``(x, y, theta)``; ``view_points`` is ``float[K, 2]``; ``geodesic`` is
    ``inf`` when infeasible; ``target_instances`` are the instance ids of the target
    category (ground truth, for evaluation only).
    """

    episode_id: str
    scene: str
    scene_seed: int | None
    target: str
    start: tuple[float, float, float]
    view_points: np.ndarray
    geodesic: float
    feasible: bool
    target_instances: list[int] = field(default_factory=list)
    success_distance: float = SUCCESS_DISTANCE_M
    max_steps: int = MAX_STEPS
    scene_hash: str = ""

    def to_dict(self) -> dict:
        """JSON-ready (``geodesic`` null when infinite)."""
        return {"episode_id": self.episode_id, "scene": self.scene, "scene_seed": self.scene_seed,
                "target": self.target, "start": [round(float(v), 6) for v in self.start],
                "view_points": np.round(np.asarray(self.view_points, dtype=float), 4).tolist(),
                "geodesic": float(self.geodesic) if math.isfinite(self.geodesic) else None,
                "feasible": bool(self.feasible), "target_instances": [int(i) for i in self.target_instances],
                "success_distance": self.success_distance, "max_steps": self.max_steps,
                "scene_hash": self.scene_hash}

    @classmethod
    def from_dict(cls, d: dict) -> "EpisodeSpec":
        g = d.get("geodesic")
        return cls(episode_id=d["episode_id"], scene=d["scene"], scene_seed=d.get("scene_seed"),
                   target=d["target"], start=tuple(float(v) for v in d["start"]),
                   view_points=np.asarray(d.get("view_points") or [], dtype=float).reshape(-1, 2),
                   geodesic=math.inf if g is None else float(g), feasible=bool(d["feasible"]),
                   target_instances=[int(i) for i in d.get("target_instances", [])],
                   success_distance=float(d.get("success_distance", SUCCESS_DISTANCE_M)),
                   max_steps=int(d.get("max_steps", MAX_STEPS)), scene_hash=d.get("scene_hash", ""))


def check_protocol(protocol: dict | None) -> dict:
    """:data:`DEFAULT_PROTOCOL` with the overrides this module reads, checked.

    Keys of :data:`PROTOCOL` read elsewhere (``odometry_noise``) are checked and left out;
    other keys are left to the caller (a suite reports them, see :func:`protocol_problems`).
    """
    p = dict(DEFAULT_PROTOCOL)
    known = {k: v for k, v in (protocol or {}).items() if k in PROTOCOL}
    problems = protocol_problems(known)
    if problems:
        raise InputError(problems[0][1], code="bad-protocol")
    for key in DEFAULT_PROTOCOL:
        if key in known:
            p[key] = int(known[key]) if key == "max_steps" else float(known[key])
    return p


def los_blockers(spec: SceneSpec, exclude: set[int]) -> BoxSet:
    """Walls and the objects that span the camera height, except those in ``exclude``."""
    boxes = spec.wall_boxes()
    for o in spec.objects:
        if o.instance_id in exclude:
            continue
        if o.z < CAMERA_HEIGHT_M < o.z + o.size[2]:
            boxes.append(o.footprint())
    return BoxSet(boxes)


def view_points(spec: SceneSpec, grid: NavGrid, instance_id: int, radius: float = 1.0) -> np.ndarray:
    """Free cell centres ``(K, 2)`` within ``radius`` of the instance's footprint that see it."""
    obj = spec.object(instance_id)
    fp = obj.footprint()
    bx0, by0, bx1, by1 = fp.aabb()
    i0, j0 = grid.cell((bx0 - radius, by0 - radius))
    i1, j1 = grid.cell((bx1 + radius, by1 + radius))
    i0, j0 = max(i0, 0), max(j0, 0)
    i1, j1 = min(i1, grid.shape[0] - 1), min(j1, grid.shape[1] - 1)
    ii, jj = np.nonzero(grid.free[i0:i1 + 1, j0:j1 + 1])
    if len(ii) == 0:
        return np.zeros((0, 2))
    pts = grid.xy(ii + i0, jj + j0)
    one = BoxSet([fp])
    near = points_boxes_distance(pts, one) <= radius
    pts = pts[near]
    if len(pts) == 0:
        return np.zeros((0, 2))
    # The nearest footprint point, pulled 3 cm into the footprint so a wall it touches does not count.
    local = one.to_local(pts)[0]
    clamped = np.clip(local, -np.asarray(fp.half), np.asarray(fp.half))
    inward = np.clip(clamped, -np.maximum(np.asarray(fp.half) - 0.03, 0), np.maximum(np.asarray(fp.half) - 0.03, 0))
    c, s = one.cos[0], one.sin[0]
    nearest = np.stack([fp.center[0] + c * inward[:, 0] - s * inward[:, 1],
                        fp.center[1] + s * inward[:, 0] + c * inward[:, 1]], axis=-1)
    blockers = los_blockers(spec, {instance_id})
    seen = ~segments_blocked(pts, nearest, blockers)
    centre = np.broadcast_to(np.asarray(fp.center, dtype=float), pts.shape)
    seen |= ~segments_blocked(pts, centre, blockers)
    return pts[seen]


def target_view_points(spec: SceneSpec, grid: NavGrid, category: str, radius: float = 1.0
                       ) -> tuple[list[int], np.ndarray]:
    """Instance ids of ``category`` and the union of their view points."""
    ids = [o.instance_id for o in spec.objects if o.category == category]
    vps = [view_points(spec, grid, i, radius) for i in ids]
    return ids, (np.concatenate(vps) if vps else np.zeros((0, 2)))


def make_episode(spec: SceneSpec, grid: NavGrid, target: str, start, episode_id: str,
                 protocol: dict | None = None, vp: tuple[list[int], np.ndarray] | None = None) -> EpisodeSpec:
    """The episode for a given ``start`` and ``target`` (view points, geodesic, feasibility)."""
    p = check_protocol(protocol)
    ids, pts = vp if vp is not None else target_view_points(spec, grid, target, p["view_radius"])
    geo = math.inf
    if len(pts):
        field_ = grid.geodesic_from(start[:2])
        i, j = grid.cells(pts)
        geo = float(field_[i, j].min())
    return EpisodeSpec(episode_id=episode_id, scene=spec.name, scene_seed=spec.seed, target=target,
                       start=tuple(float(v) for v in start), view_points=pts, geodesic=geo,
                       feasible=bool(len(pts) and math.isfinite(geo)), target_instances=ids,
                       success_distance=p["success_distance"], max_steps=int(p["max_steps"]),
                       scene_hash=spec.hash())


def sample_episodes(spec: SceneSpec, n: int, seed: int, targets=None, protocol: dict | None = None
                    ) -> list[EpisodeSpec]:
    """``n`` episodes in ``spec``, deterministic for ``(spec, seed)`` (see the module docstring).

    When no start of the largest free region is ``min_start_distance`` from a reachable
    target's view points, the farthest start is used; but when ``protocol`` *sets*
    ``min_start_distance``, that is a :class:`StartDistanceError` (the suite asked for a
    distance the scene cannot give, and silently ignoring it would change the task).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"episodes per scene must be a non-negative integer, got {n!r}", code="bad-episodes")
    p = check_protocol(protocol)
    strict = bool(protocol) and "min_start_distance" in protocol
    wanted = list(TARGETS) if targets is None else list(targets)
    unknown = [t for t in wanted if t not in TARGETS]
    if unknown:
        raise InputError(f"unknown target category '{unknown[0]}'; targets are {', '.join(TARGETS)}",
                         code="unknown-category")
    present = [t for t in TARGETS if t in wanted and any(o.category == t for o in spec.objects)]
    if not present or n == 0:
        return []
    scene_key = zlib.crc32(spec.hash().encode())
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, scene_key]))
    grid = NavGrid.from_spec(spec, p["agent_radius"])
    main = grid.largest_component()
    cand_i, cand_j = np.nonzero(main)
    if len(cand_i) == 0:
        raise InputError(f"scene '{spec.name}' has no free space for the agent", spec.source, code="no-free-space")
    order = list(rng.permutation(len(present)))
    cache: dict[str, tuple[list[int], np.ndarray, np.ndarray]] = {}
    episodes = []
    for k in range(n):
        target = present[order[k % len(present)]]
        if target not in cache:
            ids, pts = target_view_points(spec, grid, target, p["view_radius"])
            mask = np.zeros(grid.shape, dtype=bool)
            if len(pts):
                mask[grid.cells(pts)] = True
            cache[target] = (ids, pts, distance_to_cells(grid, mask))
        ids, pts, to_vp = cache[target]
        d = to_vp[cand_i, cand_j]
        ok = np.nonzero(np.isfinite(d) & (d >= p["min_start_distance"]))[0]
        if len(ok) == 0:
            ok = np.nonzero(np.isfinite(d))[0]
            if strict and len(ok):
                raise StartDistanceError(
                    f"protocol 'min_start_distance' {p['min_start_distance']:g} m cannot be met in scene "
                    f"'{spec.name}': the farthest start is {float(d[ok].max()):.2f} m (geodesic) from a "
                    f"view point of '{target}'; lower it, or leave it out for the default "
                    f"{DEFAULT_PROTOCOL['min_start_distance']:g} m (which falls back to the farthest start)")
        pick = int(ok[rng.integers(len(ok))]) if len(ok) else int(rng.integers(len(cand_i)))
        xy = grid.xy(cand_i[pick], cand_j[pick])
        theta = float(rng.uniform(-math.pi, math.pi))
        eid = f"{spec.name}/s{int(seed)}/e{k:03d}"
        episodes.append(make_episode(spec, grid, target, (float(xy[0]), float(xy[1]), theta), eid, p,
                                     vp=(ids, pts)))
    return episodes


def evaluate_stop(episode: EpisodeSpec, position_xy, success_distance: float = SUCCESS_DISTANCE_M
                  ) -> tuple[bool, float]:
    """``(success, distance to the nearest view point)`` for a STOP at ``position_xy``."""
    vp = np.asarray(episode.view_points, dtype=float).reshape(-1, 2)
    if len(vp) == 0:
        return False, math.inf
    xy = np.asarray(position_xy, dtype=float).reshape(2)
    d = float(np.hypot(vp[:, 0] - xy[0], vp[:, 1] - xy[1]).min())
    return bool(d <= success_distance), d
