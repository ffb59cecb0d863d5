"""Rendered frames for the learned detector: training shards and evaluation frames.

The learned detector (:mod:`consistnav_bt.stack.perception.learned`) is trained on the
simulator's own frames, with labels from pybullet's segmentation. This module makes them.

Training frames (:func:`training_frames`) vary what a real camera varies:

- **pose and distance**: half the frames are taken along shortest paths between random
  free points of the apartment (heading along the path, jittered by about 25 degrees),
  half are aimed at a random object from a random free point 0.6-5 m away;
- **partial views**: an aimed frame turns up to the half field of view plus 10 degrees
  away from the object, so objects are often cut by the image border (and hidden behind
  nearer ones, as along any path);
- **light**: every frame draws a light direction (azimuth uniform, elevation 25-85 degrees)
  and its ambient, diffuse and specular strength (:func:`random_light`), where trials keep
  :class:`~consistnav_bt.sim.world.Light`'s defaults;
- **colours**: every scene is rendered in ``variants`` colourings: each object's colour is
  redrawn inside its category's palette (a random mix of two palette entries, times a
  brightness in [0.85, 1.15]; :func:`recolored`).

Evaluation frames (:func:`episode_frames`) are what a trial's camera sees, with the
trial's light and colours: along the shortest path of each episode from its start to the
target's nearest view point, a frame every other step looking along the path and, at the
end, frames turning towards the nearest target instance.

Both give :class:`Frame` s; :func:`labels` turns a frame's instance segmentation into the
per-pixel category map and per-instance boxes the detector learns from. Everything is
seeded: the same scene, seed and counts give the same frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Iterator

import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim import objects as objlib
from consistnav_bt.sim.grid import NavGrid
from consistnav_bt.sim.spec import SceneSpec
from consistnav_bt.sim.world import Light, PyBulletWorld, wrap_angle
from consistnav_bt.task import CATEGORIES

#: Category index in label maps: 0 is background (structure), ``k + 1`` is ``CATEGORIES[k]``.
CATEGORY_INDEX = {c: k + 1 for k, c in enumerate(CATEGORIES)}


@dataclass
class Frame:
    """One rendered frame and what is in it.

    Attributes:
        rgb: ``uint8[H, W, 3]``.
        depth: ``float32[H, W]`` (NaN invalid), or None when not kept (training shards).
        seg: ``int32[H, W]`` instance ids, -1 for structure.
        instances: ``{instance_id: category}`` of the scene.
        pose: the camera's ``(x, y, theta)``.
        scene: the scene's name.
    """

    rgb: np.ndarray
    depth: np.ndarray | None
    seg: np.ndarray
    instances: dict[int, str]
    pose: np.ndarray
    scene: str = ""


def random_light(rng: np.random.Generator) -> Light:
    """A light drawn around the trials' default (module docstring)."""
    az = rng.uniform(-math.pi, math.pi)
    el = math.radians(rng.uniform(25.0, 85.0))
    direction = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
    return Light(direction=tuple(round(v, 4) for v in direction),
                 ambient=round(float(rng.uniform(0.4, 0.8)), 4),
                 diffuse=round(float(rng.uniform(0.25, 0.65)), 4),
                 specular=round(float(rng.uniform(0.0, 0.15)), 4))


def recolored(spec: SceneSpec, rng: np.random.Generator) -> SceneSpec:
    """``spec`` with every object's colour redrawn inside its category's palette."""
    objects = []
    for o in spec.objects:
        pal = np.asarray(objlib.PALETTE[o.category], dtype=float)
        a, b = pal[rng.integers(len(pal))], pal[rng.integers(len(pal))]
        t = rng.uniform()
        rgb = np.clip((a * (1 - t) + b * t) * rng.uniform(0.85, 1.15), 0.0, 1.0)
        objects.append(replace(o, color=tuple(round(float(v), 4) for v in rgb)))
    return replace(spec, objects=objects)


def labels(seg: np.ndarray, instances: dict[int, str]) -> tuple[np.ndarray, np.ndarray]:
    """``(category map uint8[H, W], boxes int32[K, 7])`` of a frame's instance segmentation.

    The map holds :data:`CATEGORY_INDEX` (0 background); each box row is
    ``(instance_id, category_index, x0, y0, x1, y1, area)`` (inclusive-exclusive), one per
    visible instance, in instance-id order.
    """
    lut = np.zeros(max(instances, default=0) + 2, dtype=np.uint8)
    for iid, cat in instances.items():
        lut[iid + 1] = CATEGORY_INDEX[cat]
    cat_map = lut[np.clip(seg.astype(np.int64) + 1, 0, len(lut) - 1)]
    rows = []
    for iid in np.unique(seg):
        if iid < 0 or int(iid) not in instances:
            continue
        ys, xs = np.nonzero(seg == iid)
        rows.append((int(iid), CATEGORY_INDEX[instances[int(iid)]], int(xs.min()), int(ys.min()),
                     int(xs.max()) + 1, int(ys.max()) + 1, int(ys.size)))
    return cat_map, np.asarray(rows, dtype=np.int32).reshape(-1, 7)


def _free_points(grid: NavGrid) -> np.ndarray:
    main = grid.largest_component()
    i, j = np.nonzero(main)
    return grid.xy(i, j)


def path_poses(grid: NavGrid, rng: np.random.Generator, free: np.ndarray, n: int,
               jitter_deg: float = 25.0, stride: int = 5) -> list[np.ndarray]:
    """``n`` poses along shortest paths between random free points (heading jittered)."""
    out: list[np.ndarray] = []
    for _ in range(4 * n + 8):
        if len(out) >= n:
            break
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        path = grid.path(a, b)
        if path is None or len(path) < 2 * stride:
            continue
        for k in range(0, len(path) - stride, stride):
            d = path[k + stride] - path[k]
            th = math.atan2(d[1], d[0]) + math.radians(rng.normal(0.0, jitter_deg))
            out.append(np.array([path[k][0], path[k][1], wrap_angle(th)]))
            if len(out) >= n:
                break
    return out


def aimed_poses(spec: SceneSpec, rng: np.random.Generator, free: np.ndarray, n: int,
                hfov_deg: float, min_m: float = 0.6, max_m: float = 5.0) -> list[np.ndarray]:
    """``n`` poses looking at (or past, for partial views) random objects from 0.6-5 m."""
    if not spec.objects or len(free) == 0:
        return []
    out: list[np.ndarray] = []
    centres = np.array([o.center for o in spec.objects], dtype=float)
    for _ in range(n):
        k = int(rng.integers(len(spec.objects)))
        d = np.hypot(free[:, 0] - centres[k, 0], free[:, 1] - centres[k, 1])
        ok = np.nonzero((d >= min_m) & (d <= max_m))[0]
        if len(ok) == 0:
            continue
        p = free[ok[rng.integers(len(ok))]]
        bearing = math.atan2(centres[k, 1] - p[1], centres[k, 0] - p[0])
        off = rng.uniform(-1.0, 1.0) * math.radians(hfov_deg / 2 + 10.0) if rng.uniform() < 0.4 \
            else rng.normal(0.0, math.radians(8.0))
        out.append(np.array([p[0], p[1], wrap_angle(bearing + off)]))
    return out


def training_frames(spec: SceneSpec, n: int, seed: int, variants: int = 2,
                    camera: CameraSpec = CameraSpec()) -> Iterator[Frame]:
    """``n`` varied frames of ``spec`` (module docstring), ``variants`` colourings of it."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, spec.seed or 0]))
    grid = NavGrid.from_spec(spec)
    free = _free_points(grid)
    if len(free) == 0:
        return
    variants = max(1, min(int(variants), n))
    per = [n // variants + (1 if v < n % variants else 0) for v in range(variants)]
    for count in per:
        scene = recolored(spec, rng)
        poses = path_poses(grid, rng, free, count // 2) + \
            aimed_poses(scene, rng, free, count - count // 2, camera.hfov_deg)
        table = {o.instance_id: o.category for o in scene.objects}
        with PyBulletWorld(scene, camera) as world:
            for pose in poses:
                world.light = random_light(rng)
                rgb, _, seg = world.render(pose)
                yield Frame(rgb, None, seg, table, pose, spec.name)


def episode_frames(spec: SceneSpec, episode, grid: NavGrid | None = None, every: int = 2,
                   max_frames: int = 40, camera: CameraSpec = CameraSpec()) -> list[Frame]:
    """What a trial's camera sees on ``episode``'s shortest path (module docstring)."""
    grid = grid or NavGrid.from_spec(spec)
    start = np.asarray(episode.start, dtype=float)
    vps = np.asarray(episode.view_points, dtype=float).reshape(-1, 2)
    poses = [start.copy()]
    end = start[:2]
    if len(vps):
        field = grid.geodesic_from(start[:2])
        i, j = grid.cells(vps)
        ok = np.isfinite(field[i, j])
        if ok.any():
            end = vps[np.nonzero(ok)[0][int(np.argmin(field[i, j][ok]))]]
            path = grid.path(start[:2], end)
            if path is not None and len(path) > 1:
                step = max(1, int(round(0.25 * every / grid.res)))
                for k in range(step, len(path), step):
                    d = path[k] - path[k - step]
                    poses.append(np.array([path[k][0], path[k][1], math.atan2(d[1], d[0])]))
    targets = [spec.object(i) for i in episode.target_instances]
    if targets:
        c = min((np.asarray(o.center) for o in targets), key=lambda c: float(np.hypot(*(c - end))))
        bearing = math.atan2(c[1] - end[1], c[0] - end[0])
        poses += [np.array([end[0], end[1], wrap_angle(bearing + math.radians(a))]) for a in (-30, 0, 30)]
    if len(poses) > max_frames:
        keep = np.linspace(0, len(poses) - 1, max_frames).round().astype(int)
        poses = [poses[k] for k in keep]
    table = {o.instance_id: o.category for o in spec.objects}
    out = []
    with PyBulletWorld(spec, camera) as world:
        for pose in poses:
            rgb, depth, seg = world.render(pose)
            out.append(Frame(rgb, depth, seg, table, pose, spec.name))
    return out


def write_shard(path, frames: list[Frame]) -> int:
    """Save training frames as one compressed ``.npz`` (rgb, category map, boxes); the count."""
    rgb = np.stack([f.rgb for f in frames])
    cats, boxes = [], []
    for k, f in enumerate(frames):
        cat_map, b = labels(f.seg, f.instances)
        cats.append(cat_map)
        boxes.append(np.concatenate([np.full((len(b), 1), k, dtype=np.int32), b], axis=1))
    np.savez_compressed(path, rgb=rgb, cat=np.stack(cats),
                        boxes=np.concatenate(boxes) if boxes else np.zeros((0, 8), np.int32),
                        pose=np.stack([f.pose for f in frames]))
    return len(frames)


def render_dataset(scenes: list[tuple[str, SceneSpec]], out_dir, frames_per_scene: int,
                   seed: int, variants: int = 2,
                   progress: Callable[[int], None] | None = None) -> list[dict]:
    """Render every scene's training frames into ``out_dir/<label>.npz``; one row per shard."""
    from pathlib import Path

    out = Path(out_dir)
    rows = []
    for label, spec in scenes:
        frames = list(training_frames(spec, frames_per_scene, seed, variants))
        n = write_shard(out / f"{label}.npz", frames) if frames else 0
        rows.append({"shard": f"{label}.npz", "scene": label, "scene_hash": spec.hash(), "frames": n})
        if progress is not None:
            progress(n)
    return rows
