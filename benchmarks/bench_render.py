"""Render and world-step cost of :class:`~consistnav_bt.sim.world.PyBulletWorld`, both renderers.

Run: ``.venv/bin/python -m benchmarks.bench_render`` (``--steps N``, ``--seeds ...``,
``--threads N``, ``--json``).

Measures, on generated apartments (default params) and the studio spec:

- render time per frame (RGB + depth + segmentation) at 320x240 and 640x480 with each
  renderer: pybullet's TinyRenderer (one thread) and the EGL plugin (Mesa's llvmpipe with
  ``LP_NUM_THREADS`` threads: the user's value, else ``--threads``, default 1, the trial
  workers' default); the agent turns in place so every frame is a fresh render;
- the FORWARD collision check alone (exact 2D swept-disc test), per call;
- world creation time and resident memory per world (RSS growth over 8 open worlds).

``--json`` prints only ``{"tiny": {"320x240": MS, "640x480": MS}, "egl": {...} or null,
"threads": N}``: the median over the scenes, ``egl`` null where EGL cannot run (the table
form says why).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim import egl
from consistnav_bt.sim.catalog import parse_scene_ref
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.task import LEFT

SIZES = ((320, 240), (640, 480))


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def bench_render(spec, size, steps: int, renderer: str = "tiny") -> float:
    """Milliseconds per rendered frame (the world is built, and EGL's self-check frame
    drawn, before the clock starts)."""
    with PyBulletWorld(spec, CameraSpec(width=size[0], height=size[1]), renderer=renderer) as w:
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


def size_key(size) -> str:
    return f"{size[0]}x{size[1]}"


def measure(scenes, steps: int, renderers) -> dict:
    """``{renderer: {scene: {"320x240": ms, "640x480": ms}}}``; 640x480 gets a third of
    the steps (at least 10)."""
    out: dict = {}
    for renderer in renderers:
        out[renderer] = {}
        for name, spec in scenes:
            out[renderer][name] = {size_key(s): bench_render(spec, s, steps if s == SIZES[0] else
                                                             max(10, steps // 3), renderer)
                                   for s in SIZES}
    return out


def medians(per_scene: dict) -> dict:
    """Median over scenes of each size, rounded to 0.1 ms."""
    return {size_key(s): round(statistics.median(v[size_key(s)] for v in per_scene.values()), 1)
            for s in SIZES}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--threads", type=int, default=egl.DEFAULT_THREADS,
                    help=f"llvmpipe threads for EGL when {egl.THREADS_ENV} is not set (default 1)")
    ap.add_argument("--json", action="store_true", help="print only the JSON summary")
    args = ap.parse_args(argv)
    os.environ.setdefault(egl.THREADS_ENV, str(args.threads))  # before the first plugin loads
    threads = egl.threads()
    scenes = [("studio", parse_scene_ref("studio")[0])] + [(f"apartment-{s}", generate(s)) for s in args.seeds]
    problem = egl.egl_problem()
    renderers = ("tiny",) if problem else ("tiny", "egl")
    times = measure(scenes, args.steps, renderers)
    summary = {"tiny": medians(times["tiny"]), "egl": medians(times["egl"]) if "egl" in times else None,
               "threads": threads}
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"machine: nproc {os.cpu_count()}, python {platform.python_version()}, {platform.machine()}, "
          f"load {os.getloadavg()[0]:.1f}, date {time.strftime('%Y-%m-%d')}")
    print(f"renderers: tiny (TinyRenderer, 1 thread); egl ({egl.cached_probe().gl_renderer or 'EGL'}, "
          f"{egl.THREADS_ENV}={threads})" if not problem else f"renderers: tiny; egl not available: {problem}")
    cols = [f"{r} {size_key(s)} ms" for r in renderers for s in SIZES]
    print(f"{'scene':<14}{'objects':>8}" + "".join(f"{c:>18}" for c in cols) + f"{'FORWARD check us':>18}")
    for name, spec in scenes:
        cells = [times[r][name][size_key(s)] for r in renderers for s in SIZES]
        print(f"{name:<14}{len(spec.objects):>8}" + "".join(f"{c:>18.1f}" for c in cells)
              + f"{bench_collision(spec):>18.1f}")
    for r in renderers:
        m = summary[r]
        print(f"median render {r} ({'1 thread' if r == 'tiny' else f'{threads} thread(s)'}): "
              f"320x240 {m['320x240']:.1f} ms, 640x480 {m['640x480']:.1f} ms")
    if summary["egl"]:
        print("egl / tiny: " + ", ".join(f"{k} {summary['egl'][k] / summary['tiny'][k]:.2f}" for k in summary["tiny"]))
    per, build = bench_memory(scenes[1][1])
    print(f"per world ({scenes[1][0]}): {per:.1f} MB resident, {build:.0f} ms to build")
    return 0


if __name__ == "__main__":
    sys.exit(main())
