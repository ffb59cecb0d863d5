"""Small snapshots for the viewer's tests, made on the spot (no fixture files).

``lookalike``: ``trees/consistnav.yaml`` on the world-free harness, a bed that looks like a
sofa from afar and a true sofa behind: SEARCH, SUSPECT, APPROACH, VERIFY, a FAILOVER (the
look-alike is refuted), APPROACH again and the STOP, in about 75 ticks, well under a second.
``episode``: the same tree in a short real pybullet episode (scene 1, target toilet), whose
stack publishes an occupancy map and real camera frames.
"""

from __future__ import annotations

from pathlib import Path

from consistnav_bt.debug.reader import Snapshot, read_snapshot
from consistnav_bt.debug.recorder import SnapshotRecorder
from consistnav_bt.stack.harness import Harness, Script, ScriptedObject

ROOT = Path(__file__).resolve().parents[1]
TREE = ROOT / "trees" / "consistnav.yaml"


def lookalike_script(**changes) -> Script:
    kw = dict(target="sofa", seed=2, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.3, near_category="bed", near_range=2.0),
        ScriptedObject((-3.0, 2.0), "sofa", score=0.6, itm=0.3, p_detect=0.7)])
    kw.update(changes)
    return Script(**kw)


def record_harness(path: Path, script: Script | None = None, frames: bool = True,
                   max_steps: int | None = None) -> Snapshot:
    """Record ``trees/consistnav.yaml`` on the harness over ``script`` (the look-alike)."""
    from consistnav_bt.tree import compile_file

    compiled = compile_file(TREE)
    with SnapshotRecorder(path, compiled, meta={"episode": path.name.split(".")[0], "target": "sofa"},
                          post_tick=False, frames=frames) as rec:
        Harness(script or lookalike_script()).run(compiled, max_steps=max_steps, on_tick=rec.on_tick)
    return read_snapshot(path)


def record_episode(path: Path, steps: int = 30, seed: int = 1, target: str = "toilet",
                   on_tick=None) -> Snapshot:
    """Record ``steps`` ticks of a real pybullet episode at the frames level."""
    from consistnav_bt.engine.loop import run_episode
    from consistnav_bt.interfaces import CameraSpec
    from consistnav_bt.sim.generator import generate
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.stack.navigation import NavigationStack
    from consistnav_bt.tree import compile_file

    scene = generate(seed)
    world = PyBulletWorld(scene, CameraSpec(), seed=seed)
    try:
        stack = NavigationStack.for_world(world, seed=seed)
        compiled = compile_file(TREE)
        compiled.tree.setup()
        with SnapshotRecorder(path, compiled, meta={"episode": f"scene{seed}-{target}", "target": target},
                              post_tick=False, frames=True) as rec:
            def hook(step, store):
                rec.on_tick(step, store)
                if on_tick is not None:
                    on_tick(step, store)
            run_episode(compiled.tree, world, stack, target, max_steps=steps, on_tick=hook)
    finally:
        world.close()
    return read_snapshot(path)


def transitions(snapshot: Snapshot) -> list[tuple[int, str, str]]:
    """``(tick, from, to)`` of every state change."""
    out = []
    for prev, tick in zip(snapshot.ticks, snapshot.ticks[1:]):
        if tick.state != prev.state:
            out.append((tick.index, prev.state, tick.state))
    return out
