"""Benchmark: the viewer page of a 500-tick episode, in Debian's headless Chromium.

Run::

    .venv/bin/python -m benchmarks.bench_viewer [--steps 500] [--loads 5] [--scrubs 300] [--keep FILE]

1. Records a real pybullet episode of ``trees/consistnav.yaml`` (121 nodes) at the frames
   level (camera frames, map deltas, every frontier and candidate), ``--steps`` ticks long:
   the target is a category the generated scene does not hold, so the agent explores for
   the whole budget (scenes and targets are tried in turn until one runs the full length).
2. Writes its page with ``consistnav-bt view``'s code and reports its size (target <= 5 MB).
3. Opens it ``--loads`` times from ``file://`` in a fresh Chromium tab and reads the first
   contentful paint (``performance.getEntriesByName('first-contentful-paint')``) and the
   time the page was ready (every tick appended, tick 0 drawn: ``viewerReadyMs``), both from
   the start of navigation (target: first paint < 2 s).
4. Scrubs: ``--scrubs`` calls of ``viewer.renderTick(n)`` at ticks drawn at random (a fixed
   seed), then the same number stepping one tick at a time, each timed in the page with
   ``performance.now()`` around the call and a forced layout
   (``document.body.getBoundingClientRect()``), so the figure includes style and layout, not
   only the script (target: < 50 ms a tick). Prints median, 95th percentile and maximum.

Needs Chromium (``apt-get install -y chromium``) and Playwright (``pip install -e '.[test]'``).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchmarks import chromium

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "trees" / "consistnav.yaml"


def absent_targets(scene) -> list[str]:
    """Categories the detector knows that ``scene`` holds no object of."""
    from consistnav_bt.task import CATEGORIES

    present = {o.category for o in scene.objects}
    return [c for c in CATEGORIES if c not in present]


def record_long_episode(path: Path, steps: int, seeds=range(1, 9)) -> dict:
    """Record the first (scene, absent target) episode that runs ``steps`` ticks; its facts."""
    from consistnav_bt.debug.recorder import SnapshotRecorder
    from consistnav_bt.engine.loop import run_episode
    from consistnav_bt.interfaces import CameraSpec
    from consistnav_bt.sim.generator import generate
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.stack.navigation import NavigationStack
    from consistnav_bt.tree import compile_file

    tried = []
    for seed in seeds:
        scene = generate(seed)
        for target in absent_targets(scene)[:2]:
            world = PyBulletWorld(scene, CameraSpec(), seed=seed)
            try:
                stack = NavigationStack.for_world(world, seed=seed)
                compiled = compile_file(TREE)
                compiled.tree.setup()
                t0 = time.perf_counter()
                with SnapshotRecorder(path, compiled, meta={"episode": f"scene{seed}-{target}", "target": target},
                                      post_tick=False, frames=True) as rec:
                    result = run_episode(compiled.tree, world, stack, target, max_steps=steps, on_tick=rec.on_tick)
                seconds = time.perf_counter() - t0
            finally:
                world.close()
            tried.append(f"scene {seed} {target}: {result.steps} steps")
            if result.steps >= steps:
                return {"seed": seed, "target": target, "ticks": rec.ticks, "seconds": seconds,
                        "nodes": len(list(compiled.tree.root.iterate())), "tried": tried}
    raise RuntimeError("no episode ran the full budget: " + "; ".join(tried))


SCRUB = """([count, mode]) => {
  let seed = 12345;
  const rand = () => (seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648;
  const n = viewer.ticks.length, out = [];
  let t = 0;
  for (let i = 0; i < count; i++) {
    t = mode === "random" ? Math.floor(rand() * n) : (t + 1) % n;
    const t0 = performance.now();
    viewer.renderTick(t);
    document.body.getBoundingClientRect();
    out.push(performance.now() - t0);
  }
  return out;
}"""


def _q(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def measure_page(page_path: Path, loads: int, scrubs: int) -> dict:
    from playwright.sync_api import sync_playwright

    paints, ready = [], []
    with sync_playwright() as pw:
        b = chromium.launch(pw)
        try:
            for _ in range(loads):
                page = b.new_page(viewport={"width": 1500, "height": 1000})
                page.goto(page_path.resolve().as_uri())
                page.wait_for_selector("body[data-ready='1']", timeout=30000)
                page.wait_for_function("performance.getEntriesByName('first-contentful-paint').length > 0")
                paints.append(page.evaluate("performance.getEntriesByName('first-contentful-paint')[0].startTime"))
                ready.append(page.evaluate("window.viewerReadyMs"))
                page.close()
            page = b.new_page(viewport={"width": 1500, "height": 1000})
            page.goto(page_path.resolve().as_uri())
            page.wait_for_selector("body[data-ready='1']", timeout=30000)
            ticks = page.evaluate("viewer.ticks.length")
            page.evaluate(SCRUB, [20, "random"])  # warm up the JIT and the map's keyframes
            rand = page.evaluate(SCRUB, [scrubs, "random"])
            step = page.evaluate(SCRUB, [scrubs, "step"])
            version = b.version
        finally:
            b.close()
    return {"paint_ms": paints, "ready_ms": ready, "random_ms": rand, "step_ms": step,
            "ticks": ticks, "chromium": version}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_viewer", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500, help="episode length in ticks")
    parser.add_argument("--loads", type=int, default=5, help="page loads timed")
    parser.add_argument("--scrubs", type=int, default=300, help="renderTick calls timed, each way")
    parser.add_argument("--keep", metavar="FILE", help="also keep the page here")
    args = parser.parse_args(argv)
    why = chromium.missing()
    if why:
        print(f"bench_viewer: cannot run: {why}", file=sys.stderr)
        return 1
    print(f"machine: nproc {os.cpu_count()}, python {platform.python_version()}, {platform.platform()}")
    from consistnav_bt.viewer.page import build_page

    with tempfile.TemporaryDirectory() as tmp:
        snap_path = Path(tmp) / "long.snap.jsonl.gz"
        ep = record_long_episode(snap_path, args.steps)
        t0 = time.perf_counter()
        text, snap = build_page(snap_path)
        build_s = time.perf_counter() - t0
        page_path = Path(args.keep) if args.keep else Path(tmp) / "long.html"
        page_path.write_text(text, encoding="utf-8")
        size = page_path.stat().st_size
        snap_size = snap_path.stat().st_size
        r = measure_page(page_path, args.loads, args.scrubs)
    mb = size / 1e6
    paint = statistics.median(r["paint_ms"])
    scrub_all = r["random_ms"] + r["step_ms"]
    worst = max(_q(r["random_ms"], 0.95), _q(r["step_ms"], 0.95))
    print(f"episode: scene {ep['seed']}, target {ep['target']} (absent), {ep['ticks']} ticks, "
          f"{ep['nodes']} nodes; recorded at the frames level in {ep['seconds']:.1f} s")
    print(f"snapshot: {snap_size / 1e6:.2f} MB ({snap_size / ep['ticks']:.0f} bytes per tick, gzip)")
    print(f"page: {mb:.2f} MB ({size / ep['ticks']:.0f} bytes per tick), built in {build_s:.2f} s  "
          f"(target <= 5 MB: {'ok' if mb <= 5 else 'MISSED'})")
    print(f"Chromium {r['chromium']}, {args.loads} loads from file://")
    print(f"  first contentful paint: median {paint:.0f} ms, max {max(r['paint_ms']):.0f} ms  "
          f"(target < 2000 ms: {'ok' if paint < 2000 else 'MISSED'})")
    print(f"  ready (every tick appended, tick 0 drawn): median {statistics.median(r['ready_ms']):.0f} ms")
    for name, key in (("random ticks", "random_ms"), ("one tick at a time", "step_ms")):
        v = r[key]
        print(f"  scrub, {name} ({len(v)}): median {statistics.median(v):.2f} ms, p95 {_q(v, 0.95):.2f} ms, "
              f"max {max(v):.2f} ms")
    print(f"  scrub target < 50 ms a tick (p95): {'ok' if worst < 50 else 'MISSED'} "
          f"(worst single call {max(scrub_all):.1f} ms)")
    return 0 if mb <= 5 and paint < 2000 and worst < 50 else 1


if __name__ == "__main__":
    sys.exit(main())
