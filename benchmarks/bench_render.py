"""Render and world-step cost of :class:`~consistnav_bt.sim.world.PyBulletWorld`.

Run: ``.venv/bin/python -m benchmarks.bench_render`` (``--steps N``, ``--seeds ...``).

Measures, on generated apartments (default params) and the studio spec:

- render time per frame (RGB + depth + segmentation) at 320x240 and 640x480, the agent
  turning in place so every frame is a fresh render;
- the FORWARD collision check alone (exact 2D swept-disc test), per call;
- world creation time and resident memory per world (RSS growth over 8 open worlds).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim.catalog import parse_scene_ref
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.task import LEFT


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def bench_render(spec, size, steps: int) -> float:
    with PyBulletWorld(spec, CameraSpec(width=size[0], height=size[1])) as w:
        w.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            w.step(LEFT)
        return (time.perf_counter() - t0) / steps * 1000


def bench_collision(spec, n: int = 2000) -> float:
    with PyBulletWorld(spec, CameraSpec(width=16, height=12)) as w:
        x, y, _ = w.default_start()
        t0 = time.perf_counter()
        for k in range(n):
            w.forward_blocked((x, y, k * 2 * math.pi / n))
        return (time.perf_counter() - t0) / n * 1e6


def bench_memory(spec, n: int = 8) -> tuple[float, float]:
    base = rss_mb()
    t0 = time.perf_counter()
    worlds = [PyBulletWorld(spec) for _ in range(n)]
    build = (time.perf_counter() - t0) / n * 1000
    for w in worlds:
        w.reset()
    per = (rss_mb() - base) / n
    for w in worlds:
        w.close()
    return per, build


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = ap.parse_args(argv)
    scenes = [("studio", parse_scene_ref("studio")[0])] + [(f"apartment-{s}", generate(s)) for s in args.seeds]
    print(f"machine: nproc {os.cpu_count()}, python {platform.python_version()}, {platform.machine()}, "
          f"date {time.strftime('%Y-%m-%d')}")
    print(f"{'scene':<14}{'objects':>8}{'320x240 ms':>12}{'640x480 ms':>12}{'FORWARD check us':>18}")
    r320, r640 = [], []
    for name, spec in scenes:
        a = bench_render(spec, (320, 240), args.steps)
        b = bench_render(spec, (640, 480), max(10, args.steps // 3))
        c = bench_collision(spec)
        r320.append(a)
        r640.append(b)
        print(f"{name:<14}{len(spec.objects):>8}{a:>12.1f}{b:>12.1f}{c:>18.1f}")
    print(f"median render: 320x240 {statistics.median(r320):.1f} ms, 640x480 {statistics.median(r640):.1f} ms")
    per, build = bench_memory(scenes[1][1])
    print(f"per world ({scenes[1][0]}): {per:.1f} MB resident, {build:.0f} ms to build")
    return 0


if __name__ == "__main__":
    sys.exit(main())
