"""Hypothesis property tests of the executive over random observation streams."""


import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from consistnav_bt.algo.memory import CandidateMemory, PCMConfig
from consistnav_bt.engine import blackboard
from consistnav_bt.stack.harness import Harness, Script, ScriptedObject
from consistnav_bt.tree import compile_file

B_SPIN, B_R, FAILOVER_BUDGET, DOCK_RETRIES, SCAN = 6, 12, 3, 2, 12

unit = st.floats(0.0, 1.0, allow_nan=False)
obs_row = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.booleans(), unit, unit)
stream = st.lists(st.lists(obs_row, min_size=0, max_size=3), min_size=1, max_size=40)


@settings(max_examples=200, deadline=None)
@given(stream=stream, r_m=st.floats(0.2, 1.5))
def test_memory_stays_in_bounds_and_merges_only_within_r_m(stream, r_m):
    mem = CandidateMemory(PCMConfig(merge_radius=r_m, min_score=0.0))
    for t, rows in enumerate(stream):
        before = mem.mu.copy()
        pos = np.array([[r[0], r[1]] for r in rows], float).reshape(-1, 2)
        res = mem.update(pos, np.array([r[2] for r in rows], bool), np.array([r[3] for r in rows]),
                         np.array([r[4] for r in rows]), t)
        merged = (res.assigned >= 0) & ~res.created
        assert np.all(res.distance[merged] <= r_m + 1e-9)
        if len(rows) == 1 and res.created[0] and len(before):
            assert np.min(np.linalg.norm(before - pos[0], axis=1)) > r_m
        assert not np.any(res.created & ~np.array([r[2] for r in rows], bool))
        for field in (mem.c_hat, mem.s, mem.iota_bar):
            assert np.all((field >= 0.0) & (field <= 1.0))
        assert np.all(mem.m_plus >= 1)                 # every candidate was founded by a target
        assert len(mem) <= sum(len(r) for r in stream[: t + 1])


@st.composite
def worlds(draw):
    target = "sofa"
    objects = []
    for _ in range(draw(st.integers(0, 4))):
        objects.append(ScriptedObject(
            (draw(st.floats(-5, 5)), draw(st.floats(-5, 5))),
            draw(st.sampled_from([target, target, "bed"])),
            score=draw(st.floats(0.1, 1.0)), itm=draw(st.floats(0.0, 0.8)),
            p_detect=draw(st.floats(0.1, 1.0)), noise=draw(st.floats(0.0, 0.3)),
            near_category=draw(st.sampled_from([None, None, "bed"])),
            near_range=draw(st.floats(0.5, 2.5))))
    single = {draw(st.integers(0, 100)): [(target, (draw(st.floats(-5, 5)), draw(st.floats(-5, 5))),
                                           draw(st.floats(0.1, 1.0)), draw(st.floats(0.0, 0.8)))]
              for _ in range(draw(st.integers(0, 3)))}
    pattern = draw(st.lists(st.sampled_from([None] * 6 + ["LEFT", "RIGHT", "STOP", "FORWARD"]),
                            min_size=1, max_size=30))
    hidden = [(x, y, x + 0.3, y + draw(st.floats(0.3, 4.0)))
              for x, y in draw(st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), max_size=2))
              if not (x - 0.5 <= 0.0 <= x + 0.8 and y - 0.5 <= 0.0 <= y + 4.5)]
    return Script(target=target, objects=objects, detections=single, hidden=hidden,
                  frontiers=[(draw(st.floats(-8, 8)), draw(st.floats(-8, 8))) for _ in range(2)],
                  planner=lambda step, pose, goal: pattern[step % len(pattern)],
                  seed=draw(st.integers(0, 1000)), max_steps=140)


FULL = compile_file("trees/consistnav.yaml")


def spin_runs(steps):
    """Runs of same-direction pure turns from ``(action, subgoal_kind)`` per step: turns that
    face the candidate at a verification viewpoint (kind ``face``) are not spinning - they
    neither count nor break a run; returns ``(spin runs, face runs)``."""
    spin, face, run, frun, last = [], [], 0, 0, None
    for action, kind in steps:
        if action not in ("LEFT", "RIGHT"):
            run = frun = 0
            last = None
            continue
        if action != last:
            run = frun = 0
        last = action
        if kind == "face":
            frun += 1
            face.append(frun)
        else:
            run += 1
            spin.append(run)
    return spin, face


@settings(max_examples=int(__import__("os").environ.get("CONSISTNAV_PROP_EXAMPLES", 60)), deadline=None)
@given(script=worlds())
def test_executive_invariants_over_random_worlds(script):
    h = Harness(script)
    steps = []
    r = h.run(FULL, on_tick=lambda step, store: steps.append((store["/act/action"],
                                                              store.get("/plan/subgoal_kind"))))
    store = blackboard.storage()
    # STOP is emitted only in SUCCESS
    for action, state in zip(r.actions, r.states):
        assert action != "STOP" or state == "SUCCESS"
    assert not r.stopped or r.final_state == "SUCCESS"
    # no more than B_spin pure turns in a row once the guard is on (after the initial scan),
    # but for the turns facing the candidate at a viewpoint: at most a half turn in a row
    assert [a for a, _ in steps] == r.actions
    spin, face = spin_runs(steps[SCAN:])
    assert max(spin, default=0) <= B_SPIN
    assert max(face, default=0) <= 6
    # recovery and failover within their budgets
    rec = store.get("/guard/recovery")
    if rec is not None:
        assert all(e["steps"] <= B_R for e in rec.episodes)
        assert rec.used <= B_R
    counters = store["/exec/counters"]
    assert counters.get("switches", 0) <= FAILOVER_BUDGET
    assert counters.get("dock_refreshes", 0) <= DOCK_RETRIES
    # every transition taken is an edge of the tree's state graph
    for t in r.transitions:
        assert (t["from"], t["to"]) in FULL.graph.edges, t
    mem = store.get("/memory/pcm")
    if mem is not None and len(mem):
        assert np.all((mem.c_hat >= 0) & (mem.c_hat <= 1)) and np.all((mem.s >= 0) & (mem.s <= 1))
