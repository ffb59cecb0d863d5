"""The learned detector's cost and accuracy: ms per frame, step / render, mAP50, memory.

Four measurements, each against its target (issue 12):

1. **detector + verifier ms per frame** at 320x240 on one core (``torch.set_num_threads(1)``):
   :meth:`LearnedDetector.detect` on the frames of the first 10 episodes of ``--suite``,
   three passes, the best pass's median and mean (the machine is shared), the detector
   network alone beside it, and the ratio to the same run's render. Target <= 8 ms.
2. **step / render**: a frontier walk (as ``bench_step``: the 12-turn scan, then the
   stack's own frontier choice and planner) with the learned detector in the stack; the
   whole step (render + perceive + maps + plan) over the TinyRenderer render alone.
   Target <= 2.2.
3. **mAP50 on unseen apartments** (``--suite``, default ``val``: apartments the detector
   never saw), with the look-alike confusions, beside the simulated detector on the same
   frames. Target >= 0.5, confusions present.
4. **resident memory of a worker** with the model loaded, after a walk: ``VmHWM`` (peak
   resident set) of a fresh process that imports the stack, loads the detector and runs
   ``--steps`` steps of a real episode. Target <= 500 MB.

    .venv/bin/python -m benchmarks.bench_perception [--episodes 40] [--steps 150] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np

from consistnav_bt.interfaces import CameraSpec, Observation
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.stack.navigation import NavigationStack
from consistnav_bt.task import LEFT


def frame_times(episodes, max_frames: int = 40, passes: int = 3) -> dict:
    """Per-frame ``detect`` times of the learned detector on one thread (ms).

    ``passes`` passes over the same frames; each pass's median is reported, and the best
    pass is the headline (the machine is shared: a pass that another process interrupted
    less is nearer the cost of the code).
    """
    import torch

    from consistnav_bt.sim.dataset import episode_frames
    from consistnav_bt.stack.perception.learned.detector import LearnedDetector

    det = LearnedDetector(threads=1)
    cam = CameraSpec()
    frames = [f for spec, ep, _ in episodes for f in episode_frames(spec, ep, max_frames=max_frames)]
    obs = [Observation(f.rgb, f.depth, f.seg, f.pose) for f in frames]
    for o in obs[:5]:  # warm-up: first calls allocate
        det.detect(o, cam, "bed")
    medians, means, nets = [], [], []
    for _ in range(passes):
        total = []
        for o in obs:
            t0 = time.perf_counter()
            det.detect(o, cam, "bed")
            total.append((time.perf_counter() - t0) * 1e3)
        medians.append(statistics.median(total))
        means.append(statistics.fmean(total))
    for o in obs:
        t0 = time.perf_counter()
        det._classify(o.rgb)
        nets.append((time.perf_counter() - t0) * 1e3)
    best = int(min(range(passes), key=lambda k: medians[k]))
    return {"frames": len(frames), "threads": torch.get_num_threads(), "passes": passes,
            "median_ms": medians[best], "mean_ms": means[best],
            "pass_medians_ms": [round(m, 2) for m in medians],
            "segnet_median_ms": statistics.median(nets)}


def walk(seed: int, steps: int, detector: str, target: str = "bed") -> dict:
    """``bench_step``'s frontier walk with ``detector``; ms per step by part."""
    world = PyBulletWorld(generate(seed), camera=CameraSpec())
    stack = NavigationStack.for_world(world, noise={"detector": detector}, seed=seed)
    t = {"render": 0.0, "perceive": 0.0, "map": 0.0, "plan": 0.0}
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
    world.close()
    per = {k: v / steps * 1e3 for k, v in t.items()}
    per["stack"] = per["perceive"] + per["map"] + per["plan"]
    per["step_over_render"] = (per["stack"] + per["render"]) / per["render"]
    return per


_MEMORY = """
import resource, sys
import torch
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.stack.navigation import NavigationStack
world = PyBulletWorld(generate(1))
stack = NavigationStack.for_world(world, noise={"detector": "learned"})
obs = world.reset()
for k in range(int(sys.argv[1])):
    dets = stack.perceive(obs, "bed"); stack.update_maps(obs, dets, "bed")
    obs = world.step("LEFT" if k % 6 else "FORWARD")
status = dict(l.split(":", 1) for l in open("/proc/self/status") if ":" in l)
print(int(status["VmHWM"].split()[0]) // 1024, int(status["VmRSS"].split()[0]) // 1024)
"""


def worker_memory(steps: int) -> dict:
    """Peak and final resident MB of a fresh worker-like process (module docstring)."""
    out = subprocess.run([sys.executable, "-c", _MEMORY, str(steps)], capture_output=True, text=True,
                         timeout=600)
    if out.returncode != 0:
        raise SystemExit(f"bench_perception: the memory probe failed: {out.stderr.strip()[-300:]}")
    peak, rss = (int(v) for v in out.stdout.split())
    return {"peak_mb": peak, "rss_mb": rss}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="val")
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    import torch

    from consistnav_bt.trials.perception_eval import evaluate_suite, suite_episodes
    from consistnav_bt.trials.suite import load_suite

    torch.set_num_threads(1)
    suite = load_suite(args.suite)
    episodes = suite_episodes(suite, args.episodes)
    speed = frame_times(episodes[:10])
    steps = {d: [walk(s, args.steps, d) for s in args.seeds] for d in ("simulated", "learned")}
    step = {d: {k: float(np.mean([r[k] for r in runs])) for k in runs[0]} for d, runs in steps.items()}
    acc = {d: evaluate_suite(suite, args.episodes, d, None) for d in ("learned", "simulated")}
    mem = worker_memory(args.steps)
    speed["over_render"] = speed["median_ms"] / step["learned"]["render"]
    result = {"detect": speed, "step": step, "memory": mem,
              "accuracy": {d: {"mAP50": r["mAP50"], "frames": r["frames"], "confusions": r["confusions"],
                               "categories": {c: v["ap50"] for c, v in r["categories"].items()},
                               "itm_auc": r["itm"]["auc"], **({"verifier": r["verifier"]} if "verifier" in r else {})}
                           for d, r in acc.items()}}
    if args.json:
        print(json.dumps(result, sort_keys=True))
        return
    print(f"| measure | figure | target |\n| --- | --- | --- |")
    print(f"| detector + verifier, 320x240, 1 thread | median {speed['median_ms']:.2f} ms, mean "
          f"{speed['mean_ms']:.2f} ms (best of {speed['passes']} passes over {speed['frames']} frames; "
          f"pass medians {speed['pass_medians_ms']}; SegNet alone {speed['segnet_median_ms']:.2f} ms) | <= 8 ms |")
    s = step["learned"]
    print(f"| detector + verifier / TinyRenderer render, same run | {speed['median_ms'] / s['render']:.3f} "
          f"(so {speed['median_ms'] / s['render'] * 25:.1f} ms at an idle 25 ms render) | (load-independent) |")
    print(f"| step / render, learned detector | {s['step_over_render']:.2f} (render {s['render']:.1f} ms, "
          f"perceive {s['perceive']:.1f}, map {s['map']:.1f}, plan {s['plan']:.1f}) | <= 2.2 |")
    s = step["simulated"]
    print(f"| step / render, simulated detector | {s['step_over_render']:.2f} (render {s['render']:.1f} ms, "
          f"perceive {s['perceive']:.1f}) | (reference) |")
    for d, r in acc.items():
        print(f"| mAP50 on {args.suite}, first {args.episodes} episodes, {d} | {r['mAP50']:.3f} "
              f"({r['frames']} frames) | >= 0.5 (learned) |")
    print(f"| worker resident memory, model loaded, {args.steps} steps | peak {mem['peak_mb']} MB, "
          f"end {mem['rss_mb']} MB | <= 500 MB |")
    print()
    for group, table in acc["learned"]["confusions"].items():
        off = {f"{t}->{p}": n for t, row in table.items() for p, n in row.items() if p not in (t, "missed") and n}
        print(f"learned confusions in {group}: {off or 'none'}")


if __name__ == "__main__":
    main()
