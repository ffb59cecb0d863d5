"""Benchmark: the cost of tick snapshots, as a fraction of the tick, and their size.

Run::

    .venv/bin/python -m benchmarks.bench_snapshots [--ticks 2000] [--block 50] [--steps 300]
        [--pairs 5] [--episode-steps 150] [--only synthetic|harness|episode] [--frames]

``--frames`` records the harness and episode arms at the frames level (format version 2's
``view``: camera frames, map deltas, every frontier and candidate,
:mod:`consistnav_bt.debug.frames`) and adds what each part of ``view`` weighs per tick.

Three configurations:

synthetic
    A tree shaped like the executive (about 40 nodes): observe, update maps, update a
    candidate memory of 200 candidates with numpy, a selector of seven state-gated branches
    (four nodes each, one branch runs per tick), plan, three guards, emit. Before every tick
    the "world" publishes fresh ``/obs/rgb`` (240x320x3 uint8), ``/obs/depth`` (240x320
    float32 with NaN holes) and ``/obs/seg`` frames, as :func:`consistnav_bt.engine.loop.run_episode`
    does; a tick costs about 1 ms. Two copies of the tree tick alternately on the same
    blackboard, in blocks of ``--block`` ticks: one bare, one recorded through ``on_tick`` (so
    each recorded block includes its share of gzip flushes). The overhead is the median over
    block pairs of ``recorded_time / bare_time - 1``; interleaving cancels drift in the
    machine's load.
harness
    The shipped ``trees/consistnav.yaml`` (121 nodes) compiled with
    :func:`consistnav_bt.tree.compile_file`, driven by the world-free harness over
    :func:`crowded_script` (about 190 candidates in memory; the agent pursues, verifies and
    fails over candidates all episode). The executive is one global blackboard, so the two
    arms cannot interleave tick by tick: ``--pairs`` pairs of identical episodes (``--steps``
    each, same actions, checked), bare and recorded, alternating which goes first. The
    overhead is the median over pairs of ``(recorded ticks + recording) / bare ticks - 1``
    (it includes the py_trees visitor and what the recorder's work costs the next tick in
    caches); "the recorder alone" is ``recording / recorded ticks``.
episode
    The same tree in a real pybullet episode (generated scene 1, target ``toilet``, 320x240
    frames): the tick includes perception, mapping and planning; paired like the harness.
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

import numpy as np
import py_trees
from py_trees.common import Status

from consistnav_bt.algo import states
from consistnav_bt.debug.recorder import SnapshotRecorder
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf

N_CANDIDATES = 200
SHIPPED_TREE = Path(__file__).resolve().parents[1] / "trees" / "consistnav.yaml"
H, W = 240, 320


class BenchMemory:
    """A stand-in for the candidate memory: arrays over candidates and a ``snapshot()`` table."""

    def __init__(self, n: int, rng: np.random.Generator):
        self.mu = rng.uniform(-5, 5, (n, 2))
        self.c_hat = rng.uniform(0, 1, n)
        self.s = np.zeros(n)
        self.m_plus = np.zeros(n, dtype=np.int64)
        self.m_minus = np.zeros(n, dtype=np.int64)
        self.pi = np.zeros(n)

    def snapshot(self, k: int = 5) -> dict:
        top = np.argsort(-self.pi, kind="stable")[:k]
        rows = [[int(i), round(float(self.mu[i, 0]), 3), round(float(self.mu[i, 1]), 3),
                 round(float(self.c_hat[i]), 3), round(float(self.s[i]), 3),
                 int(self.m_plus[i]), int(self.m_minus[i]), round(float(self.pi[i]), 3)] for i in top]
        return {"size": len(self.pi), "columns": ["id", "x", "y", "c_hat", "s", "m_plus", "m_minus", "pi"],
                "rows": rows}


class Observe(Leaf):
    """Projects depth to points and counts valid pixels (the perception-side numpy work)."""

    READS = ("/obs/depth", "/obs/seg", "/obs/pose")
    WRITES = ("/perception/detections", "/perception/valid_fraction")

    def update(self):
        depth = self.read("/obs/depth")
        seg = self.read("/obs/seg")
        valid = np.isfinite(depth)
        ids = np.unique(seg[::4, ::4])
        dets = [{"id": int(i), "score": round(0.3 + 0.05 * (int(i) % 10), 3)} for i in ids[ids >= 0][:6]]
        self.write("/perception/detections", dets)
        self.write("/perception/valid_fraction", float(valid.mean()))
        return Status.SUCCESS


class UpdateGrid(Leaf):
    """Projects the depth image into the world and marks an occupancy grid, in place."""

    READS = ("/obs/pose", "/obs/depth")
    WRITES = ("/map/occupancy", "/map/frontiers")

    def __init__(self, name=None):
        super().__init__(name)
        self.grid = np.zeros((200, 200), dtype=np.int8)
        v, u = np.mgrid[0:H:2, 0:W:2]
        f = (W / 2) / np.tan(np.radians(79 / 2))
        self.ray_x = ((u - (W - 1) / 2) / f).astype(np.float32).ravel()

    def update(self):
        x, y, theta = self.read("/obs/pose")
        depth = self.read("/obs/depth")[::2, ::2].ravel()
        ok = np.isfinite(depth)
        z, lateral = depth[ok], depth[ok] * self.ray_x[ok]
        c, s = np.cos(theta), np.sin(theta)
        wx, wy = x + c * z - s * lateral, y + s * z + c * lateral
        i = np.clip((100 + 10 * wx).astype(np.int64), 0, 199)
        j = np.clip((100 + 10 * wy).astype(np.int64), 0, 199)
        hits = np.bincount(i * 200 + j, minlength=200 * 200).reshape(200, 200)
        self.grid[hits > 3] = 1
        self.write("/map/occupancy", self.grid)
        self.write("/map/frontiers", [(int(a), int(b)) for a, b in zip(i[:12], j[:12])])
        return Status.SUCCESS


class UpdateCandidates(Leaf):
    """Updates 200 candidates' beliefs, scores and priorities with numpy; writes several keys."""

    READS = ("/perception/detections", "/obs/pose")
    WRITES = ("/memory/pcm", "/memory/scores", "/memory/priority", "/memory/top", "/exec/active")

    def __init__(self, name=None):
        super().__init__(name)
        self.rng = np.random.default_rng(0)
        self.mem = BenchMemory(N_CANDIDATES, self.rng)

    def update(self):
        m = self.mem
        pose = self.read("/obs/pose")
        y = self.rng.uniform(0, 1, N_CANDIDATES)
        m.mu += 0.3 * (self.rng.normal(0, 0.05, m.mu.shape))
        m.c_hat = np.minimum(1.0, m.c_hat + 0.2 * y - 0.12 * 0.2 * (1 - y))
        hit = y > 0.5
        m.m_plus += hit
        m.m_minus += ~hit
        d = np.hypot(m.mu[:, 0] - pose[0], m.mu[:, 1] - pose[1])
        m.s = np.clip(0.4 * m.c_hat + 0.3 * m.m_plus / (m.m_plus + m.m_minus + 1e-6)
                      + 0.2 * np.minimum(1, m.m_plus / 6), 0, 1)
        m.pi = m.s - 0.05 * d
        order = np.argsort(-m.pi)
        self.write("/memory/pcm", m)
        self.write("/memory/scores", m.s.copy())
        self.write("/memory/priority", m.pi.copy())
        self.write("/memory/top", [int(i) for i in order[:5]])
        self.write("/exec/active", int(order[0]) if m.s[order[0]] > 0.42 else -1)
        return Status.SUCCESS


class InState(Leaf):
    """SUCCESS while the executive state is ``state``."""

    READS = ("/exec/state",)

    def __init__(self, state: str):
        super().__init__(f"in {state}")
        self.state = state

    def update(self):
        return Status.SUCCESS if self.read("/exec/state") == self.state else Status.FAILURE


class StateWork(Leaf):
    """One state's work: distances to the top candidates, a counter, maybe a transition."""

    READS = ("/memory/priority", "/obs/step", "/exec/state")
    WRITES = ("/exec/counters", "/exec/state", "/exec/entered_step", "/exec/transitions")

    def __init__(self, state: str, nxt: str):
        super().__init__(f"{state.lower()} work")
        self.state, self.nxt = state, nxt

    def update(self):
        pi = self.read("/memory/priority")
        np.sort(pi)[-10:].sum()
        step = self.read("/obs/step")
        self.write("/exec/counters", {"k_app": step % 7, "failovers": step // 100})
        if step % 25 == 24:
            blackboard.record_transition(self.read, self.write, self.nxt, "bench", self.name)
        return Status.SUCCESS


class Plan(Leaf):
    """A small path to a subgoal; proposes an action."""

    READS = ("/obs/pose", "/memory/top")
    WRITES = ("/plan/subgoal", "/plan/path", "/plan/proposed_action")

    def update(self):
        pose = self.read("/obs/pose")
        goal = np.array([pose[0] + 1.0, pose[1] - 0.5])
        path = np.linspace(pose[:2], goal, 30)
        self.write("/plan/subgoal", goal)
        self.write("/plan/path", path)
        self.write("/plan/proposed_action", "FORWARD" if int(pose[2] * 10) % 3 else "LEFT")
        return Status.SUCCESS


class Guard(Leaf):
    """A stability guard: keeps a small counter under /guard."""

    READS = ("/plan/proposed_action",)
    WRITES = ("/guard/count",)

    def __init__(self, name: str):
        super().__init__(name)
        self.count = 0

    def update(self):
        self.count += self.read("/plan/proposed_action") == "LEFT"
        self.write("/guard/count", self.count % 5)
        return Status.SUCCESS


class Emit(Leaf):
    READS = ("/plan/proposed_action",)
    WRITES = ("/act/action",)

    def update(self):
        self.write("/act/action", self.read("/plan/proposed_action"))
        return Status.SUCCESS


CHAIN = {states.SEARCH: states.SUSPECT, states.SUSPECT: states.APPROACH, states.APPROACH: states.VERIFY,
         states.VERIFY: states.FINAL_APPROACH, states.FINAL_APPROACH: states.FAILOVER,
         states.FAILOVER: states.SEARCH, states.SUCCESS: states.SEARCH}


def build_tree() -> py_trees.trees.BehaviourTree:
    """The ~40-node benchmark tree (see the module docstring)."""
    branches = []
    for st in states.STATES:
        branches.append(py_trees.composites.Sequence(f"state {st}", memory=False, children=[
            InState(st), StateWork(st, CHAIN[st]),
            py_trees.behaviours.Success(f"{st.lower()} ok"),
        ]))
    executive = py_trees.composites.Selector("executive", memory=False, children=branches)
    guards = py_trees.composites.Sequence("guards", memory=False,
                                          children=[Guard("AntiSpin"), Guard("StallGuard"), Guard("Recovery")])
    root = py_trees.composites.Sequence("step", memory=False, children=[
        Observe(), UpdateGrid(), UpdateCandidates(), executive, Plan(), guards, Emit(),
    ])
    return py_trees.trees.BehaviourTree(root)


class BenchWorld:
    """Publishes a fresh observation before each tick, as the episode loop does."""

    def __init__(self, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.rgb = [rng.integers(0, 255, (H, W, 3), dtype=np.uint8) for _ in range(4)]
        depth = rng.uniform(0.5, 5.0, (H, W)).astype(np.float32)
        depth[rng.uniform(size=(H, W)) < 0.1] = np.nan
        self.depth = [np.roll(depth, k, axis=1) for k in range(4)]
        self.seg = [rng.integers(-1, 30, (H, W), dtype=np.int32) for _ in range(4)]
        self.step = 0

    def publish(self, store: dict) -> None:
        k = self.step % 4
        store["/obs/rgb"] = self.rgb[k].copy()
        store["/obs/depth"] = self.depth[k].copy()
        store["/obs/seg"] = self.seg[k].copy()
        store["/obs/pose"] = np.array([0.01 * self.step, 0.5, 0.1 * self.step])
        store["/obs/step"] = self.step
        store["/act/action"] = None
        self.step += 1


def measure(ticks: int = 2000, block: int = 50, path: str | os.PathLike | None = None) -> dict:
    """Interleaved bare and recorded blocks; returns the figures the benchmark reports."""
    blackboard.reset()
    store = blackboard.storage()
    bare, recorded = build_tree(), build_tree()
    for t in (bare, recorded):
        t.setup()
    world = BenchWorld()
    tmp = None
    if path is None:
        tmp = tempfile.TemporaryDirectory()
        path = Path(tmp.name) / "bench.snap.jsonl.gz"
    rec = SnapshotRecorder(path, recorded, meta={"benchmark": "bench_snapshots"}, post_tick=False)
    rec.attach()
    perf = time.perf_counter
    bare_blocks, rec_blocks = [], []
    for _ in range(max(1, ticks // block)):
        spent = 0.0
        for _ in range(block):
            world.publish(store)
            t0 = perf()
            bare.tick()
            spent += perf() - t0
        bare_blocks.append(spent)
        spent = 0.0
        for _ in range(block):
            world.publish(store)
            t0 = perf()
            recorded.tick()
            line = rec.record(world.step - 1)
            spent += perf() - t0
        rec_blocks.append(spent)
    rec.close()
    size = Path(path).stat().st_size
    n = rec.ticks
    ratios = [r / b - 1.0 for r, b in zip(rec_blocks, bare_blocks)]
    out = {
        "ticks_recorded": n,
        "nodes": len(list(recorded.root.iterate())),
        "tick_ms": 1000 * statistics.median(bare_blocks) / block,
        "recorded_tick_ms": 1000 * statistics.median(rec_blocks) / block,
        "overhead": statistics.median(ratios),
        "bytes_per_tick": size / max(1, n),
        "file_bytes": size,
    }
    if tmp is not None:
        tmp.cleanup()
    return out


def crowded_script(seed: int = 0, n: int = N_CANDIDATES):
    """The harness script of the tick benchmarks (:func:`consistnav_bt.stack.harness.crowded_script`)."""
    from consistnav_bt.stack.harness import crowded_script as script

    return script(n, seed)


def _episode(run, tree_path: str | os.PathLike, path: Path | None, frames: bool = False) -> dict:
    """One episode of a fresh compile of ``tree_path`` driven by ``run(compiled, on_tick)``.

    With ``path`` the episode is recorded there through ``on_tick``; the recorder's own time
    (``record`` per tick, the flushes it triggers, ``close``) is timed apart from the tree's
    ticks (``LoopResult.tick_seconds``, which includes the recorder's py_trees visitor).
    """
    from consistnav_bt.tree import compile_file

    compiled = compile_file(tree_path)
    perf = time.perf_counter
    hook = [0.0]
    rec = None
    on_tick = None
    if path is not None:
        rec = SnapshotRecorder(path, compiled, meta={"benchmark": "bench_snapshots"}, post_tick=False,
                               frames=frames)
        rec.attach()

        def on_tick(step: int, store: dict) -> None:
            t0 = perf()
            rec.on_tick(step, store)
            hook[0] += perf() - t0
    result = run(compiled, on_tick)
    out = {"steps": result.steps, "tick_s": result.tick_seconds, "actions": result.actions,
           "nodes": len(list(compiled.tree.root.iterate())),
           "candidates": len(blackboard.storage().get("/memory/pcm") or ())}
    if rec is not None:
        t0 = perf()
        rec.close()
        hook[0] += perf() - t0
        out["record_s"] = hook[0]
        out["file_bytes"] = Path(path).stat().st_size
        out["ticks_recorded"] = rec.ticks
    return out


def view_bytes(path: str | os.PathLike) -> dict:
    """Mean bytes per tick (uncompressed JSON) of each part of the ticks' ``view``, and of
    the rest of the tick lines."""
    import json

    from consistnav_bt.debug.reader import read_snapshot

    snap = read_snapshot(path)
    parts: dict[str, int] = {}
    rest = 0
    for tick in snap.ticks:
        line = tick.to_line()
        view = line.pop("view", None) or {}
        rest += len(json.dumps(line, separators=(",", ":")))
        for key, value in view.items():
            parts[key] = parts.get(key, 0) + len(json.dumps(value, separators=(",", ":")))
    n = max(1, len(snap.ticks))
    out = {k: v / n for k, v in sorted(parts.items())}
    out["(rest of the line)"] = rest / n
    return out


def _paired(run, tree_path, pairs: int, path: str | os.PathLike | None, frames: bool = False) -> dict:
    """``pairs`` bare and recorded episodes, alternating which goes first; the figures.

    Both episodes of a pair are the same run (same script or seed, same actions: checked).
    ``overhead`` is the median over pairs of ``(recorded tick + recording) / bare tick - 1``;
    ``direct`` the median of ``recording / recorded tick`` (what the recorder itself costs,
    without the visitor's share).
    """
    tmp = tempfile.TemporaryDirectory()
    target = Path(path) if path is not None else Path(tmp.name) / "episode.snap.jsonl.gz"
    ratios, direct, bare_ms, rec_ms, last = [], [], [], [], None
    for k in range(pairs):
        order = (False, True) if k % 2 == 0 else (True, False)
        got = {}
        for recorded in order:
            got[recorded] = _episode(run, tree_path, target if recorded else None, frames)
        b, r = got[False], got[True]
        if b["actions"] != r["actions"]:
            raise RuntimeError("the recorded episode took other actions than the bare one")
        ratios.append((r["tick_s"] + r["record_s"]) / b["tick_s"] - 1.0)
        direct.append(r["record_s"] / r["tick_s"])
        bare_ms.append(1000 * b["tick_s"] / b["steps"])
        rec_ms.append(1000 * (r["tick_s"] + r["record_s"]) / r["steps"])
        last = r
    parts = view_bytes(target) if frames else None
    tmp.cleanup()
    return {
        "frames": frames,
        "view_bytes": parts,
        "ticks_recorded": last["ticks_recorded"],
        "nodes": last["nodes"],
        "candidates": last["candidates"],
        "pairs": pairs,
        "tick_ms": statistics.median(bare_ms),
        "recorded_tick_ms": statistics.median(rec_ms),
        "overhead": statistics.median(ratios),
        "direct": statistics.median(direct),
        "bytes_per_tick": last["file_bytes"] / max(1, last["ticks_recorded"]),
        "file_bytes": last["file_bytes"],
    }


def measure_harness(steps: int = 300, pairs: int = 5, tree_path: str | os.PathLike = SHIPPED_TREE,
                    path: str | os.PathLike | None = None, frames: bool = False) -> dict:
    """The shipped executive (``trees/consistnav.yaml``) on the world-free harness, ~200 candidates.

    The tick is the real executive's: Perceive, UpdateMaps, UpdateCandidateMemory, the state
    branches, PlanAction, the guards, EmitAction, over :func:`crowded_script`'s world.
    """
    from consistnav_bt.stack.harness import Harness

    def run(compiled, on_tick):
        return Harness(crowded_script()).run(compiled, max_steps=steps, on_tick=on_tick)

    return _paired(run, tree_path, pairs, path, frames)


def measure_episode(steps: int = 150, pairs: int = 2, seed: int = 1, target: str = "toilet",
                    tree_path: str | os.PathLike = SHIPPED_TREE, path: str | os.PathLike | None = None,
                    frames: bool = False) -> dict:
    """The shipped executive in a real pybullet episode: the tick includes perception (the
    simulated detector and depth projection), mapping and planning; 320x240 frames."""
    from consistnav_bt.engine.loop import run_episode
    from consistnav_bt.interfaces import CameraSpec
    from consistnav_bt.sim.generator import generate
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.stack.navigation import NavigationStack

    scene = generate(seed)

    def run(compiled, on_tick):
        world = PyBulletWorld(scene, CameraSpec(), seed=seed)
        try:
            stack = NavigationStack.for_world(world, seed=seed)
            compiled.tree.setup()
            return run_episode(compiled.tree, world, stack, target, max_steps=steps, on_tick=on_tick)
        finally:
            world.close()

    return _paired(run, tree_path, pairs, path, frames)


def _report(title: str, r: dict) -> None:
    print(f"{title}: {r['nodes']} nodes, {r['ticks_recorded']} recorded ticks" +
          (f", {r['candidates']} candidates" if "candidates" in r else "") +
          (f", {r['pairs']} bare/recorded episode pairs" if "pairs" in r else ""))
    print(f"  tick (bare):      {r['tick_ms']:.3f} ms")
    print(f"  tick (recorded):  {r['recorded_tick_ms']:.3f} ms")
    extra = f"; the recorder alone {100 * r['direct']:.1f} %" if "direct" in r else ""
    print(f"  overhead:         {100 * r['overhead']:.1f} % of the tick (target <= 15 %){extra}")
    print(f"  size:             {r['bytes_per_tick']:.0f} bytes per tick (gzip level 1), {r['file_bytes']} bytes in all")
    if r.get("view_bytes"):
        print("  view per tick (JSON bytes before gzip): " +
              ", ".join(f"{k} {v:.0f}" for k, v in r["view_bytes"].items()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000, help="synthetic tree: recorded ticks (as many bare ones)")
    parser.add_argument("--block", type=int, default=50, help="synthetic tree: ticks per timed block")
    parser.add_argument("--steps", type=int, default=300, help="harness: steps per episode")
    parser.add_argument("--pairs", type=int, default=5, help="harness: bare/recorded episode pairs")
    parser.add_argument("--episode-steps", type=int, default=150, help="pybullet episode: steps (0: skip)")
    parser.add_argument("--only", choices=("synthetic", "harness", "episode"), help="run one configuration")
    parser.add_argument("--frames", action="store_true",
                        help="harness and episode: record at the frames level (camera frames, map, every candidate)")
    args = parser.parse_args(argv)
    print(f"machine: nproc {os.cpu_count()}, python {platform.python_version()}, {platform.platform()}")
    ok = True
    if args.only in (None, "synthetic"):
        r = measure(args.ticks, args.block)
        _report("synthetic executive-shaped tree (interleaved blocks of "
                f"{args.block} ticks)", r)
        ok &= r["overhead"] <= 0.15
    if args.only in (None, "harness"):
        r = measure_harness(args.steps, args.pairs, frames=args.frames)
        _report("trees/consistnav.yaml on the harness" + (" (frames level)" if args.frames else ""), r)
        ok &= r["overhead"] <= 0.15
    if args.only in (None, "episode") and args.episode_steps > 0:
        r = measure_episode(args.episode_steps, frames=args.frames)
        _report("trees/consistnav.yaml in a pybullet episode (perception, mapping, planning)"
                + (" (frames level)" if args.frames else ""), r)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
