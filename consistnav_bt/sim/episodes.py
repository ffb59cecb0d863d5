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
heading. Target categories cycle through those present in the scene (after the
``targets`` filter) in a seeded order, so a scene's episodes cover its categories evenly.
A scene with none of the requested categories yields no episodes.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field

import numpy as np

from consistnav_bt.errors import InputError
from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance, segments_blocked
from consistnav_bt.sim.grid import NavGrid, distance_to_cells
from consistnav_bt.sim.objects import TARGETS
from consistnav_bt.sim.spec import SceneSpec
from consistnav_bt.sim.types import AGENT_RADIUS_M, CAMERA_HEIGHT_M, MAX_STEPS, SUCCESS_DISTANCE_M

#: Protocol keys this module reads (others, e.g. ``odometry_noise``, belong to the runner).
DEFAULT_PROTOCOL: dict = {
    "success_distance": SUCCESS_DISTANCE_M,   # m, STOP this close to a view point succeeds
    "max_steps": MAX_STEPS,                   # step budget, copied into each episode
    "view_radius": 1.0,                       # m, view points lie this close to the footprint
    "min_start_distance": 1.0,                # m, geodesic from start to the nearest view point
    "agent_radius": AGENT_RADIUS_M,           # m, inflation of the ground-truth grid
}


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
    """:data:`DEFAULT_PROTOCOL` with the overrides this module reads, checked."""
    p = dict(DEFAULT_PROTOCOL)
    for key in DEFAULT_PROTOCOL:
        if protocol and key in protocol:
            v = protocol[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise InputError(f"protocol '{key}' must be a non-negative number, got {v!r}", code="bad-protocol")
            p[key] = int(v) if key == "max_steps" else float(v)
    if p["agent_radius"] <= 0 or p["view_radius"] <= 0:
        raise InputError("protocol 'agent_radius' and 'view_radius' must be > 0", code="bad-protocol")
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
    """``n`` episodes in ``spec``, deterministic for ``(spec, seed)`` (see the module docstring)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"episodes per scene must be a non-negative integer, got {n!r}", code="bad-episodes")
    p = check_protocol(protocol)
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
