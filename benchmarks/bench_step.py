"""Cost of one step of the navigation stack: render, perceive, map, plan; memory per episode.

A frontier-driven walk in a generated apartment (the 12-turn scan, then the stack's own
frontier choice and planner), at 320x240 and 640x480. Per step it times the world step
(render; pybullet TinyRenderer), ``perceive`` (simulated detector + projection),
``update_maps`` + ``frontiers()`` (occupancy, value map, frontiers with planner distances)
and ``plan_action`` (geodesic planner, cached field). Memory: tracemalloc peak over one episode
(stack and world, numpy buffers included), in a separate run so tracing does not slow
the timed one. Prints a markdown table, or with ``--json``

    {"320x240": {"render_ms": MS, "stack_ms": MS, "step_ms": MS, "perceive_ms": MS,
                 "map_ms": MS, "plan_ms": MS, "stack_over_render": R, "peak_mb": MB, ...},
     "640x480": {...}, "clock": "wall" | "cpu"}

``--clock cpu`` times with the process's CPU time instead of the wall clock: on a machine
shared with other work the wall clock counts the time the process waited for a core, and
the ratio of stack to render is what the speed issue bounds (<= 0.25).

    .venv/bin/python -m benchmarks.bench_step [--steps 150] [--seeds 1 2] [--json] [--clock cpu]
"""

from __future__ import annotations

import argparse
import json
import time
import tracemalloc

import numpy as np

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.stack.navigation import NavigationStack
from consistnav_bt.task import LEFT


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def walk(seed: int, camera: CameraSpec, steps: int, target: str = "bed", trace: bool = False,
         clock=time.perf_counter) -> dict:
    world = PyBulletWorld(generate(seed), camera=camera)
    stack = NavigationStack.for_world(world, seed=seed)
    t = {"render": 0.0, "perceive": 0.0, "map": 0.0, "plan": 0.0}
    if trace:
        tracemalloc.start()
    t0 = clock()
    obs = world.reset()
    t["render"] += clock() - t0
    goal = None
    for k in range(steps):
        t0 = clock()
        dets = stack.perceive(obs, target)
        t1 = clock()
        stack.update_maps(obs, dets, target)
        frontiers = [f for f in stack.frontiers() if np.isfinite(f.distance)]
        t2 = clock()
        if k < 12:
            action = LEFT
        else:
            if goal is None or np.linalg.norm(goal - obs.pose[:2]) < 0.5:
                goal = max(frontiers, key=lambda f: f.value - 0.03 * f.distance).waypoint if frontiers else None
            action, path = stack.plan_action(goal) if goal is not None else (LEFT, None)
            if path is None:
                goal = None
        t3 = clock()
        obs = world.step(action)
        t4 = clock()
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


def measure(width: int, height: int, steps: int, seeds: list[int], clock: str = "wall") -> dict:
    """Mean per-step milliseconds of each part over ``seeds``, and the memory of one episode."""
    camera = CameraSpec(width=width, height=height)
    runs = [walk(s, camera, steps, clock=CLOCKS[clock]) for s in seeds]
    m = {k: float(np.mean([r[k] for r in runs])) for k in runs[0]}
    m["peak_mb"] = walk(seeds[0], camera, steps, trace=True)["peak_mb"]
    stack = m["perceive"] + m["map"] + m["plan"]
    return {"render_ms": m["render"], "stack_ms": stack, "step_ms": stack + m["render"],
            "perceive_ms": m["perceive"], "map_ms": m["map"], "plan_ms": m["plan"],
            "stack_over_render": stack / m["render"], "step_over_render": (stack + m["render"]) / m["render"],
            "peak_mb": m["peak_mb"], "explored_m2": m["explored_m2"], "replans": m["replans"]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--json", action="store_true", help="print the figures as JSON instead of a table")
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                    help="wall clock (default) or the process's CPU time (on a shared machine)")
    args = ap.parse_args(argv)
    out = {f"{w}x{h}": measure(w, h, args.steps, args.seeds, args.clock) for w, h in ((320, 240), (640, 480))}
    if args.json:
        print(json.dumps({**out, "clock": args.clock}, indent=1))
        return
    print(f"clock: {args.clock}")
    print("| resolution | render ms | perceive ms | map ms | plan ms | stack ms | stack / render | step / render "
          "| peak MB/episode | explored m2 | replans |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for res, m in out.items():
        print(f"| {res} | {m['render_ms']:.1f} | {m['perceive_ms']:.1f} | {m['map_ms']:.1f} | {m['plan_ms']:.1f} | "
              f"{m['stack_ms']:.1f} | {m['stack_over_render']:.2f} | {m['step_over_render']:.2f} | "
              f"{m['peak_mb']:.1f} | {m['explored_m2']:.0f} | {m['replans']:.0f} |")


if __name__ == "__main__":
    main()
