"""Cost of one step of the navigation stack: render, perceive, map, plan; memory per episode.

A frontier-driven walk in a generated apartment (the 12-turn scan, then the stack's own
frontier choice and planner), at 320x240 and 640x480. Per step it times the world step
(render; pybullet TinyRenderer), ``perceive`` (simulated detector + projection),
``update_maps`` + ``frontiers()`` (occupancy, value map, frontiers with planner distances)
and ``plan_action`` (geodesic planner, cached field). Memory: tracemalloc peak over one episode
(stack and world, numpy buffers included), in a separate run so tracing does not slow
the timed one. Prints a markdown table.

    .venv/bin/python -m benchmarks.bench_step [--steps 150] [--seeds 1 2]
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.stack.navigation import NavigationStack
from consistnav_bt.task import LEFT


def walk(seed: int, camera: CameraSpec, steps: int, target: str = "bed", trace: bool = False) -> dict:
    world = PyBulletWorld(generate(seed), camera=camera)
    stack = NavigationStack.for_world(world, seed=seed)
    t = {"render": 0.0, "perceive": 0.0, "map": 0.0, "plan": 0.0}
    if trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    obs = world.reset()
    t["render"] += time.perf_counter() - t0
    goal = None
    for k in range(steps):
        t0 = time.perf_counter()
        dets = stack.perceive(obs, target)
        t1 = time.perf_counter()
        stack.update_maps(obs, dets, target)
        frontiers = [f for f in stack.frontiers() if np.isfinite(f.distance)]
        t2 = time.perf_counter()
        if k < 12:
            action = LEFT
        else:
            if goal is None or np.linalg.norm(goal - obs.pose[:2]) < 0.5:
                goal = max(frontiers, key=lambda f: f.value - 0.03 * f.distance).waypoint if frontiers else None
            action, path = stack.plan_action(goal) if goal is not None else (LEFT, None)
            if path is None:
                goal = None
        t3 = time.perf_counter()
        obs = world.step(action)
        t4 = time.perf_counter()
        t["perceive"] += t1 - t0
        t["map"] += t2 - t1
        t["plan"] += t3 - t2
        t["render"] += t4 - t3
    peak = 0
    if trace:
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
    explored = float(stack.occupancy.explored.sum() * stack.occupancy.resolution ** 2)
    world.close()
    per = {k: v / steps * 1e3 for k, v in t.items()}
    per["peak_mb"] = peak / 2 ** 20
    per["explored_m2"] = explored
    per["replans"] = stack.replans
    return per


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args(argv)
    print("| resolution | render ms | perceive ms | map ms | plan ms | stack ms | step / render | peak MB/episode | explored m2 | replans |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for w, h in ((320, 240), (640, 480)):
        runs = [walk(s, CameraSpec(width=w, height=h), args.steps) for s in args.seeds]
        m = {k: float(np.mean([r[k] for r in runs])) for k in runs[0]}
        m["peak_mb"] = walk(args.seeds[0], CameraSpec(width=w, height=h), args.steps, trace=True)["peak_mb"]
        stack = m["perceive"] + m["map"] + m["plan"]
        print(f"| {w}x{h} | {m['render']:.1f} | {m['perceive']:.1f} | {m['map']:.1f} | {m['plan']:.1f} | "
              f"{stack:.1f} | {(stack + m['render']) / m['render']:.2f} | {m['peak_mb']:.1f} | "
              f"{m['explored_m2']:.0f} | {m['replans']:.0f} |")


if __name__ == "__main__":
    main()
