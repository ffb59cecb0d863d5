"""Benchmark of the trial runner: throughput, worker scaling, Ray's overhead, time outside steps.

::

    .venv/bin/python -m benchmarks.bench_trials                 # synthetic CPU-bound episodes
    .venv/bin/python -m benchmarks.bench_trials --real --repeat 1   # the real stack, 16 episodes of default.yaml
    .venv/bin/python -m benchmarks.bench_trials --val           # issue 10: the first 40 val episodes
    .venv/bin/python -m benchmarks.bench_trials --val --episodes 2 --json -   # a quick check, JSON only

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

``--val`` is issue 10's matrix instead, in one run, on the first ``--episodes`` (default
40) episodes of ``scenes/suites/val.yaml`` with the real stack, one run per configuration:

- episodes per hour of ``trees/consistnav.yaml`` and ``trees/ablation/non_executive.yaml``
  at 1 and 2 workers (TinyRenderer, 320x240), and the 2 / 1 ratio of each;
- the full tree at 640x480 with 2 workers, TinyRenderer against EGL (one llvmpipe thread
  per worker: ``LP_NUM_THREADS=1`` unless set), and the EGL / TinyRenderer ratio; and at
  320x240 with EGL, 2 workers;
- how many episodes end differently between the two renderers (the same episodes, the
  same tree): ``success`` differs, or any of success, stop, steps and failure cause.

``--json FILE`` writes the results as JSON too; ``--json -`` prints only the JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import statistics
import tempfile
import time
from pathlib import Path

from consistnav_bt import paths
from consistnav_bt.trials.runner import run_trial
from consistnav_bt.trials.suite import load_suite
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


#: ``--val``'s runs, in order: (tree, renderer, width x height, workers).
VAL_RUNS = (
    ("consistnav.yaml", "tiny", (320, 240), 1),
    ("consistnav.yaml", "tiny", (320, 240), 2),
    ("ablation/non_executive.yaml", "tiny", (320, 240), 1),
    ("ablation/non_executive.yaml", "tiny", (320, 240), 2),
    ("consistnav.yaml", "tiny", (640, 480), 2),
    ("consistnav.yaml", "egl", (640, 480), 2),
    ("consistnav.yaml", "egl", (320, 240), 2),
)


def outcome(record: dict) -> tuple:
    """What "ends differently" compares: success, stop, steps and failure cause."""
    return (record.get("success"), record.get("stopped"), record.get("steps"),
            record.get("failure_cause"))


def outcome_differences(a: list[dict], b: list[dict]) -> dict:
    """Episodes of two runs of the same plan whose success differs, and whose outcome does."""
    rb = {r["episode_id"]: r for r in b}
    pairs = [(r, rb[r["episode_id"]]) for r in a if r["episode_id"] in rb]
    return {"episodes": len(pairs),
            "success_differs": sum(x.get("success") != y.get("success") for x, y in pairs),
            "outcome_differs": sum(outcome(x) != outcome(y) for x, y in pairs)}


def val_matrix(episodes: int, repeat: int, tmp: Path, quiet: bool) -> dict:
    """Issue 10's runs (:data:`VAL_RUNS`) on the first ``episodes`` of ``val``; see the
    module docstring. A renderer that cannot run here is reported, not fatal."""
    from consistnav_bt.sim import egl

    os.environ.setdefault(egl.THREADS_ENV, str(egl.DEFAULT_THREADS))  # workers inherit it
    base = load_suite("val")
    problem = egl.egl_problem()
    runs, records = [], {}
    for tree, renderer, (w, h), workers in VAL_RUNS:
        key = f"{Path(tree).stem} {renderer} {w}x{h} {workers}w"
        if renderer == "egl" and problem is not None:
            print(f"bench_trials: skipping {key}: renderer egl: {problem}", file=sys.stderr)
            continue
        suite = dataclasses.replace(base, camera={"renderer": renderer, "width": w, "height": h})
        seconds, recs = timed(paths.resolve("trees", tree), suite, tmp / key.replace(" ", "_"),
                              repeat, workers=workers, episodes=episodes)
        records[key] = recs
        ok = [r for r in recs if r.get("error") is None]
        runs.append({"tree": Path(tree).stem, "renderer": renderer, "size": f"{w}x{h}",
                     "workers": workers, "episodes": len(recs), "errors": len(recs) - len(ok),
                     "seconds": round(seconds, 1),
                     "episodes_per_hour": round(3600.0 * len(recs) / seconds, 1),
                     "sr": round(sum(bool(r["success"]) for r in ok) / max(len(ok), 1), 3),
                     "mean_steps": round(statistics.mean(r["steps"] for r in ok), 1) if ok else None})
        if not quiet:
            print(f"bench_trials: {key}: {len(recs)} episodes in {seconds:.0f} s", file=sys.stderr)

    def eph(tree, renderer, size, workers):
        return next((r["episodes_per_hour"] for r in runs if (r["tree"], r["renderer"], r["size"],
                     r["workers"]) == (tree, renderer, size, workers)), None)

    def ratio(a, b):
        return round(a / b, 3) if a and b else None

    scaling = {t: ratio(eph(t, "tiny", "320x240", 2), eph(t, "tiny", "320x240", 1))
               for t in ("consistnav", "non_executive")}
    renderers = {}
    for size in ("320x240", "640x480"):
        a = records.get(f"consistnav tiny {size} 2w")
        b = records.get(f"consistnav egl {size} 2w")
        renderers[size] = {"tiny_episodes_per_hour": eph("consistnav", "tiny", size, 2),
                           "egl_episodes_per_hour": eph("consistnav", "egl", size, 2),
                           "egl_vs_tiny": ratio(eph("consistnav", "egl", size, 2),
                                                eph("consistnav", "tiny", size, 2)),
                           **(outcome_differences(a, b) if a and b else {})}
    return {
        "mode": f"val matrix (first {episodes} episodes of val, real stack)",
        "episodes": episodes,
        "repeats": repeat,
        "threads": egl.threads(),
        "egl": problem or egl.cached_probe().gl_renderer,
        "runs": runs,
        "ratio_2_vs_1_workers": scaling,
        "renderers_2_workers": renderers,
        "load_average_1min_at_end": round(os.getloadavg()[0], 2),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }


def print_val(results: dict) -> None:
    """``--val``'s table."""
    print(f"{results['mode']}; {results['machine']}; load {results['load_average_1min_at_end']}; "
          f"egl: {results['egl']}, LP_NUM_THREADS={results['threads']}")
    print("| tree | renderer | size | workers | episodes | errors | seconds | episodes / hour | SR | mean steps |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in results["runs"]:
        print(f"| {r['tree']} | {r['renderer']} | {r['size']} | {r['workers']} | {r['episodes']} | "
              f"{r['errors']} | {r['seconds']} | {r['episodes_per_hour']} | {r['sr']} | {r['mean_steps']} |")
    for tree, ratio in results["ratio_2_vs_1_workers"].items():
        print(f"2 / 1 workers, {tree} (TinyRenderer, 320x240): {ratio}")
    for size, v in results["renderers_2_workers"].items():
        diff = (f"; outcome differs in {v['outcome_differs']} of {v['episodes']} episodes "
                f"(success in {v['success_differs']})") if "episodes" in v else ""
        print(f"{size}, 2 workers: egl / tiny episodes per hour {v['egl_vs_tiny']}{diff}")


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--real", action="store_true",
                    help="the real stack (trees/consistnav.yaml) on scenes/suites/default.yaml")
    ap.add_argument("--val", action="store_true",
                    help="issue 10's matrix on the first --episodes of val (module docstring)")
    ap.add_argument("--episodes", type=int, default=None,
                    help="with --real: episodes to run (default 16); with --val: the first N "
                         "episodes of val (default 40; 2 for a quick check)")
    ap.add_argument("--work", type=int, default=1500, help="synthetic CPU rounds per step")
    ap.add_argument("--repeat", type=int, default=None,
                    help="runs per configuration, fastest kept (default 3; 1 with --val)")
    ap.add_argument("--json", metavar="FILE",
                    help="also write the results as JSON (-: print only the JSON)")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="bench-trials-"))
    if args.val:
        results = val_matrix(args.episodes or 40, args.repeat or 1, tmp, quiet=args.json == "-")
        if args.json == "-":
            print(json.dumps(results))
            return results
        print_val(results)
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=2))
        return results
    args.episodes = args.episodes or 16
    args.repeat = args.repeat or 3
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
    if args.json == "-":
        print(json.dumps(results))
        return results
    for k, v in results.items():
        print(f"{k:36s} {v:.3f}" if isinstance(v, float) else f"{k:36s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
