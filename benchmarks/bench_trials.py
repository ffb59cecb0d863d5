"""Benchmark of the trial runner: throughput, worker scaling, Ray's overhead, time outside steps.

::

    .venv/bin/python -m benchmarks.bench_trials                 # synthetic CPU-bound episodes
    .venv/bin/python -m benchmarks.bench_trials --real --repeat 1   # the real stack, 16 episodes of default.yaml

Measures

1. episodes per minute with the local pool at 1 and 2 workers, and their ratio (the target
   is at least 1.7 on a 2-core machine);
2. Ray (local, ``num_cpus=2``) against the local pool at 2 workers: ``ray.init``, the first
   run after it (cold workers) and a second, warm run;
3. the share of an episode's time spent outside its steps, ``1 - (tick + world) / total``
   from the records' timings (setup: compiling the tree, building the world and the stack;
   the hooks; the record), the target being at most 5%.

The synthetic episode (:mod:`consistnav_bt.trials.synthetic`) burns a fixed amount of CPU
per step, so it measures the runner and not the simulator; ``--real`` runs
:func:`consistnav_bt.trials.episode.default_episode_fn` with ``trees/consistnav.yaml`` on the
episodes of ``scenes/suites/default.yaml`` (``--episodes``, default all 16) instead.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.synthetic import synthetic_episode, synthetic_sampler

SYNTH_SUITE = """version: 1
name: bench
scenes: {generator: apartment, seeds: [1, 2, 3, 4, 5, 6, 7, 8]}
episodes_per_scene: 2
protocol: {max_steps: 120}
"""


def outside_share(records: list[dict]) -> float:
    """Median over episodes of ``1 - (tick + world) / total``."""
    shares = []
    for r in records:
        t = r["timings"]
        if t.get("total"):
            shares.append(1.0 - (t.get("tick", 0.0) + t.get("world", 0.0)) / t["total"])
    return statistics.median(shares) if shares else float("nan")


def timed(tree, suite, out, repeat: int = 1, **kw) -> tuple[float, list[dict]]:
    """The fastest of ``repeat`` runs (the machine is shared: the minimum filters out
    interference from other processes), with that run's records."""
    best = (float("inf"), [])
    for i in range(repeat):
        t0 = time.perf_counter()
        result = run_trial(tree, suite, Path(f"{out}-{i}"), progress=False, **kw)
        best = min(best, (time.perf_counter() - t0, result.records), key=lambda x: x[0])
    return best


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", action="store_true",
                    help="the real stack (trees/consistnav.yaml) on scenes/suites/default.yaml")
    ap.add_argument("--episodes", type=int, default=16, help="with --real: episodes to run")
    ap.add_argument("--work", type=int, default=1500, help="synthetic CPU rounds per step")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (fastest kept)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-trials-"))
    if args.real:
        tree = paths.resolve("trees", "consistnav.yaml")
        suite = "default"
        kw: dict = {"episodes": args.episodes}
    else:
        tree = tmp / "tree.yaml"
        tree.write_text("version: 1\nname: synthetic\nroot: Running\n")
        suite = tmp / "bench.yaml"
        suite.write_text(SYNTH_SUITE)
        kw = {"episode_fn": synthetic_episode, "sampler": synthetic_sampler,
              "options": {"work": args.work}}

    rep = args.repeat
    t1, rec1 = timed(tree, suite, tmp / "w1", rep, workers=1, **kw)
    t2, rec2 = timed(tree, suite, tmp / "w2", rep, workers=2, **kw)
    import ray

    t_init = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    init_s = time.perf_counter() - t_init
    try:
        tr_cold, _ = timed(tree, suite, tmp / "ray_cold", workers=2, backend="ray", **kw)
        tr, recr = timed(tree, suite, tmp / "ray", rep, workers=2, backend="ray", **kw)
    finally:
        ray.shutdown()
    n = len(rec1)
    results = {
        "mode": f"real ({args.episodes} episodes of default.yaml, trees/consistnav.yaml)" if args.real else
                f"synthetic CPU-bound, {n} episodes, work={args.work}",
        "episodes": n,
        "repeats": rep,
        "episodes_per_min_1_worker": 60.0 * n / t1,
        "episodes_per_min_2_workers": 60.0 * n / t2,
        "ratio_2_vs_1": t1 / t2,
        "local_2_workers_seconds": t2,
        "ray_init_seconds": init_s,
        "ray_first_run_seconds": tr_cold,
        "ray_warm_run_seconds": tr,
        "ray_overhead_warm_vs_local": (tr - t2) / t2,
        "ray_overhead_first_run_incl_init_vs_local": (tr_cold + init_s - t2) / t2,
        "ray_median_episode_seconds_warm": statistics.median(r["timings"]["total"] for r in recr),
        "outside_steps_share_median": outside_share(rec1),
        "outside_steps_share_overall": 1.0 - sum(r["timings"]["tick"] + r["timings"]["world"]
                                                 for r in rec1) / sum(r["timings"]["total"] for r in rec1),
        "load_average_1min_at_end": __import__("os").getloadavg()[0],
        "median_episode_seconds": statistics.median(r["timings"]["total"] for r in rec1),
        "machine": f"{platform.machine()}, {__import__('os').cpu_count()} cores, "
                   f"Python {platform.python_version()}",
    }
    for k, v in results.items():
        print(f"{k:36s} {v:.3f}" if isinstance(v, float) else f"{k:36s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
