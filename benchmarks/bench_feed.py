"""Benchmark: what the tick feed (``trial --live``, ``--groot2``) costs an episode, per tick.

Run::

    .venv/bin/python -m benchmarks.bench_feed [--rounds 3] [--episode 0] [--frames]

The first ``smoke`` episode (``trees/consistnav.yaml``, the real pybullet stack, 120 steps)
runs in this process through :func:`consistnav_bt.trials.episode.default_episode_fn`, as a
trial's worker runs it, in four arms, alternating round by round:

``off``
    no snapshots, no feed: the episode's hooks are the evidence tracker and the trace;
``feed``
    no snapshots, a feed (``--live`` alone): the snapshot recorder runs for the sink, each
    tick line is encoded and queued, the client thread sends it;
``file``
    ``--snapshots all``: the recorder writes its file;
``file+feed``
    both: what the sink adds to a recorder that runs anyway.

The parent's end of the feed (:class:`~consistnav_bt.trials.feed.TickFeed`, with no
listener) runs in another process, as in a trial. Figures: the recorder's own CPU time per tick in the worker (``time.thread_time`` around
its ``on_tick`` and ``close``: change detection, summaries, the file, the sink's encoding
and sends; 0 with neither), the episode's ``timings.hooks``
(the ``on_tick`` hooks, recorder included; wall clock, so on a loaded machine it includes
the times the worker was preempted, e.g. by the parent woken to read) per tick, the
worker's CPU seconds per tick (``time.process_time`` around the whole episode: the tick,
the world, the hooks) and the parent's (the feed process's CPU time over the episode), the
tick (``timings.tick``) per tick for scale, medians over the rounds; the bytes a tick line
weighs (JSON, before the envelope), and how many ticks the feed received (all, or the run
is void).
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing as mp
import os
import platform
import statistics
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARMS = ("off", "feed", "file", "file+feed")


def _feed_process(conn) -> None:
    """The parent's end, in its own process: send the address; on "cpu" its CPU seconds so
    far; on "stop" the ticks it holds per episode."""
    import time

    from consistnav_bt.trials.feed import TickFeed

    with TickFeed() as feed:
        address = feed.begin_run("bench")
        conn.send(address)
        while conn.recv() == "cpu":
            conn.send(time.process_time())
        with feed.lock:
            conn.send({k: len(e.ticks or ()) for k, e in feed.episodes.items()})


#: CPU seconds of this thread spent in the recorder (its on_tick and close), per arm run.
RECORDER_CPU = [0.0]


def _timed_recorder() -> None:
    """Count the recorder's own CPU time (``time.thread_time``: this thread only, so the
    times the worker is preempted do not count)."""
    import time

    from consistnav_bt.debug.recorder import SnapshotRecorder

    def timed(f):
        def g(*a, **k):
            t0 = time.thread_time()
            try:
                return f(*a, **k)
            finally:
                RECORDER_CPU[0] += time.thread_time() - t0
        return g

    SnapshotRecorder.on_tick = timed(SnapshotRecorder.on_tick)
    SnapshotRecorder.close = timed(SnapshotRecorder.close)


def run_arm(arm: str, task, suite, out: Path, address, frames: bool, feed_cpu) -> dict:
    import time

    from consistnav_bt.trials.episode import default_episode_fn
    from consistnav_bt.trials.worker import EpisodeContext

    context = EpisodeContext(tree_path=str(ROOT / "trees" / "consistnav.yaml"), suite=suite,
                             out_dir=str(out), snapshots="all" if "file" in arm else "none",
                             options={"frames": True} if frames else {},
                             feed=address if "feed" in arm else None)
    cpu0, parent0 = time.process_time(), feed_cpu()
    RECORDER_CPU[0] = 0.0
    fields = default_episode_fn(task, context)
    cpu, parent = time.process_time() - cpu0, feed_cpu() - parent0
    steps = fields["steps"]
    return {"hooks_ms": 1000 * fields["timings"]["hooks"] / steps,
            "recorder_cpu_ms": 1000 * RECORDER_CPU[0] / steps,
            "tick_ms": 1000 * fields["timings"]["tick"] / steps, "steps": steps,
            "cpu_ms": 1000 * cpu / steps, "parent_cpu_ms": 1000 * parent / steps}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.bench_feed", description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episode", type=int, default=0, help="which smoke episode (plan order)")
    parser.add_argument("--frames", action="store_true", help="record at the frames level (--frames)")
    args = parser.parse_args(argv)

    from consistnav_bt.trials.episode import warm_up
    from consistnav_bt.trials.plan import plan_trial
    from consistnav_bt.trials.suite import load_suite
    from consistnav_bt.trials.worker import EpisodeContext

    suite = load_suite("smoke")
    task = plan_trial(suite)[args.episode]
    warm_up(EpisodeContext(tree_path=str(ROOT / "trees" / "consistnav.yaml")))
    _timed_recorder()
    ctx = mp.get_context("spawn")
    ours, theirs = ctx.Pipe()
    proc = ctx.Process(target=_feed_process, args=(theirs,), daemon=True)
    proc.start()
    address = ours.recv()

    def feed_cpu() -> float:
        ours.send("cpu")
        return ours.recv()
    results: dict[str, list[dict]] = {a: [] for a in ARMS}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for arm in (ARMS if r % 2 == 0 else ARMS[::-1]):
                run = dataclasses.replace(address, run=f"{arm}-{r}")   # one key per episode run
                results[arm].append(run_arm(arm, task, suite, Path(tmp) / f"{arm}-{r}", run, args.frames, feed_cpu))
        snap = next(Path(tmp).glob("file-0/snapshots/*.snap.jsonl.gz"))
        import gzip

        lines = gzip.open(snap).read().splitlines()[1:-1]
        line_bytes = statistics.mean(len(x) for x in lines)
    ours.send("stop")
    received = ours.recv()
    proc.join(timeout=10)
    steps = results["off"][0]["steps"]
    fed = 2 * args.rounds
    out = {
        "episode": f"{task.episode_id} ({steps} steps){', frames' if args.frames else ''}",
        **{f"recorder_cpu_ms_per_tick_{a}": statistics.median(x["recorder_cpu_ms"] for x in results[a]) for a in ARMS},
        **{f"hooks_ms_per_tick_{a}": statistics.median(x["hooks_ms"] for x in results[a]) for a in ARMS},
        **{f"tick_ms_per_tick_{a}": statistics.median(x["tick_ms"] for x in results[a]) for a in ARMS},
        **{f"worker_cpu_ms_per_tick_{a}": statistics.median(x["cpu_ms"] for x in results[a]) for a in ARMS},
        **{f"parent_cpu_ms_per_tick_{a}": statistics.median(x["parent_cpu_ms"] for x in results[a]) for a in ARMS},
        "sink_adds_cpu_ms_per_tick_to_a_recorder": statistics.median(x["recorder_cpu_ms"] for x in results["file+feed"])
                                                   - statistics.median(x["recorder_cpu_ms"] for x in results["file"]),
        "tick_line_bytes_mean": line_bytes,
        "ticks_received_by_the_feed": f"{sum(received.values())} of {fed * steps}",
        "load_average_1min_at_end": os.getloadavg()[0],
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }
    for k, v in out.items():
        print(f"{k:40s} {v:.3f}" if isinstance(v, float) else f"{k:40s} {v}")
    return out


if __name__ == "__main__":
    main()
