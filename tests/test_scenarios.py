"""Scenario tests through the harness (BT.CPP habit: one test per feature, shipped trees).

Each scenario is a scripted world; the assertions are on what the executive did: the
transitions it took (``/exec/transitions``), the actions it emitted, the guards' events.
"""

import itertools
import math

import pytest

from consistnav_bt.engine import blackboard
from consistnav_bt.stack.harness import Harness, Script, ScriptedObject
from consistnav_bt.tree import compile_file

SCAN = 12


@pytest.fixture(scope="module")
def trees():
    return {name: compile_file(path) for name, path in {
        "full": "trees/consistnav.yaml",
        "pcm_fsec": "trees/ablation/pcm_fsec.yaml",
        "pcm": "trees/ablation/pcm.yaml",
        "baseline": "trees/ablation/non_executive.yaml",
        "search_first": "trees/variants/consistnav_search_first.yaml",
        "antispin_first": "trees/variants/consistnav_antispin_first.yaml",
    }.items()}


def max_turn_run(actions, start=SCAN):
    runs = [len(list(g)) for k, g in itertools.groupby(actions[start:]) if k in ("LEFT", "RIGHT")]
    return max(runs, default=0)


def path(result):
    return [(t["from"], t["to"], t["reason"]) for t in result.transitions]


def events(guard=None):
    return [e for e in blackboard.storage().get("/guard/events", []) if guard in (None, e["guard"])]


def flicker_script(seed):
    return Script(target="chair", seed=seed, frontiers=[(8.0, 0.0), (-8.0, 0.0)],
                  objects=[ScriptedObject((3.0, 2.0), "chair", p_detect=0.35, noise=0.1,
                                          score=0.6, itm=0.3)])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_flickering_true_target_is_pursued_to_success(trees, seed):
    h = Harness(flicker_script(seed))
    r = h.run(trees["full"])
    assert r.stopped and r.final_state == "SUCCESS"
    assert [t[1] for t in path(r)] == ["SUSPECT", "APPROACH", "VERIFY", "FINAL_APPROACH", "SUCCESS"]
    # stopped beside the object, not inside it: at the docking ring (0.5-0.85 m) +- r_stop
    d = ((h.poses[-1][0] - 3.0) ** 2 + (h.poses[-1][1] - 2.0) ** 2) ** 0.5
    assert 0.2 <= d <= 1.15


def test_single_frame_false_positive_never_reaches_success(trees):
    script = Script(target="chair", seed=3, max_steps=200, frontiers=[(8.0, 0.0), (0.0, 8.0)],
                    detections={14: [("chair", (2.5, 1.0), 0.95, 0.6)]})
    for name in ("full", "pcm_fsec"):
        r = Harness(script).run(trees[name])
        assert not r.stopped and "SUCCESS" not in r.states, name
        assert "STOP" not in r.actions
        mem = blackboard.storage()["/memory/pcm"]
        assert len(mem) == 1 and mem.m_plus[0] == 1          # seen once, never more


def lookalike_script():
    # a bed labelled "sofa" from afar (recognised within 2 m), and a true sofa farther away
    return Script(target="sofa", seed=2, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.3, near_category="bed", near_range=2.0),
        ScriptedObject((-3.0, 2.0), "sofa", score=0.6, itm=0.3, p_detect=0.7)])


def test_lookalike_fails_verification_goes_to_failover_and_switches(trees):
    frozen = {}                                           # step -> the look-alike's flag f

    def on_tick(step, store):
        mem = store.get("/memory/pcm")
        if mem is not None and len(mem):
            frozen[step] = int(mem.f[0])

    r = Harness(lookalike_script()).run(trees["full"], on_tick=on_tick)
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "FAILOVER")
    assert p[i][0] == "VERIFY" and p[i][2] in ("refuted", "verify_timeout")
    assert p[i + 1] == ("FAILOVER", "APPROACH", "switch_candidate")
    assert r.final_state == "SUCCESS"
    mem = blackboard.storage()["/memory/pcm"]
    active = blackboard.storage()["/exec/active"]
    assert mem.fail_count[0] >= 1 and mem.n[0] > 0        # the look-alike failed ...
    failed_at = r.transitions[i]["step"]
    assert all(frozen[t] == 1 for t in frozen if failed_at <= t < mem.u[0])  # ... frozen till u
    assert mem.f[0] == 1 or r.steps >= mem.u[0]           # (after u it may recover, eq. memory)
    assert abs(mem.mu[active][0] + 3.0) < 0.5             # the agent docked at the true sofa


def test_variant_with_return_to_search_first_sends_the_agent_to_search(trees):
    r = Harness(lookalike_script()).run(trees["search_first"])
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "FAILOVER")
    assert p[i + 1] == ("FAILOVER", "SEARCH", "return_to_search")
    assert ("FAILOVER", "APPROACH", "switch_candidate") not in p
    assert p[i + 2][:2] == ("SEARCH", "SUSPECT")          # re-commits through the chain
    assert r.final_state == "SUCCESS"


def spin_script():
    return Script(target="chair", frontiers=[(8.0, 0.0)], max_steps=80,
                  planner=lambda step, pose, goal: "LEFT")


def test_pure_turn_loop_is_broken_by_anti_spin(trees):
    r = Harness(spin_script()).run(trees["full"])
    assert max_turn_run(r.actions) == 6                    # B_spin
    assert len(events("AntiSpin")) >= 5
    r = Harness(spin_script()).run(trees["pcm_fsec"])      # no guards: it spins for ever
    assert max_turn_run(r.actions) == 80 - SCAN


def test_anti_spin_budget_is_a_param(trees):
    ct = compile_file("trees/consistnav.yaml", overrides={"b_spin": 3})
    assert max_turn_run(Harness(spin_script()).run(ct).actions) == 3


def blocked_script():
    return Script(target="chair", seed=1, max_steps=200, frontiers=[(-8.0, 0.0)],
                  objects=[ScriptedObject((4.0, 0.0), "chair", score=0.8, itm=0.4, detect_range=8)],
                  hidden=[(1.5, -10.0, 1.7, 10.0)])


def test_blocked_approach_triggers_stall_then_failover(trees):
    frozen = {}                                           # step -> the chair's flag f

    def on_tick(step, store):
        mem = store.get("/memory/pcm")
        if mem is not None and len(mem):
            frozen[step] = int(mem.f[0])

    h = Harness(blocked_script())
    r = h.run(trees["full"], on_tick=on_tick)
    stalls = events("StallDetector")
    assert stalls and stalls[0]["response"] == "recovery"           # a strong candidate: escape first
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "FAILOVER")
    assert p[i][:2] == ("APPROACH", "FAILOVER") and p[i][2] in ("stall", "recovery_exhausted")
    assert r.transitions[i]["step"] >= stalls[0]["step"]
    assert p[i + 1][1] == "SEARCH"                                   # no other candidate
    assert len(h.collisions) > 10 and not r.stopped
    mem = blackboard.storage()["/memory/pcm"]
    failed_at = r.transitions[i]["step"]
    assert mem.fail_count[0] == 1 and all(frozen[t] == 1 for t in frozen if failed_at <= t < mem.u[0])
    assert not mem.viable(r.steps)[0]                     # (revisited after u: seen, still not viable)


def stop_script():
    return Script(target="chair", frontiers=[(8.0, 0.0), (0.0, 8.0)], max_steps=80,
                  planner=lambda step, pose, goal: "STOP" if 20 <= step < 40 else None)


def test_stop_proposed_outside_success_is_intercepted(trees):
    r = Harness(stop_script()).run(trees["full"])
    assert not r.stopped and "STOP" not in r.actions and r.steps == 80
    intercepted = events("VerifiedStop")
    assert len(intercepted) == 20 and all(e["state"] == "SEARCH" for e in intercepted)
    r = Harness(stop_script()).run(trees["pcm_fsec"])      # no VerifiedStop: the episode ends
    assert r.stopped and r.steps == 21 and r.final_state == "SEARCH"


def test_variant_with_anti_spin_first_leaves_heading_resets_unbounded(trees):
    # the shipped order (AntiSpin last) bounds the heading-reset turns VerifiedStop substitutes
    assert max_turn_run(Harness(stop_script()).run(trees["full"]).actions) <= 6
    # the paper's listing order (AntiSpin first) does not: 20 turns in a row
    assert max_turn_run(Harness(stop_script()).run(trees["antispin_first"]).actions) >= 20


def test_ablation_baselines_reach_a_plain_target(trees):
    for name in ("baseline", "pcm"):
        r = Harness(flicker_script(1)).run(trees[name])
        assert r.stopped and r.transitions == [], name


def test_baseline_is_fooled_by_a_lookalike_the_executive_rejects(trees):
    # the non-executive baseline stops at the look-alike if it never sees it up close as a
    # bed: a confident false positive seen twice is enough for it
    script = Script(target="sofa", seed=0, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.05)])
    h = Harness(script)
    r = h.run(trees["baseline"])
    assert r.stopped                                        # stops at it
    r = Harness(script).run(trees["full"])
    assert not r.stopped                                    # ITM never agrees: the gate holds


def dock_and_face_script(seed):
    # a chair seen only inside the field of view, and not every frame: the verification
    # window fills only while the agent looks at it
    return Script(target="chair", seed=seed, max_steps=250, frontiers=[(8.0, 0.0)],
                  objects=[ScriptedObject((3.0, 1.5), "chair", p_detect=0.5, score=0.6,
                                          itm=0.3, fov_only=True)])


@pytest.mark.parametrize("seed", [2, 4, 6])
def test_verify_at_the_docking_point_holds_position_and_faces_the_candidate(trees, seed):
    """VERIFY at the docking point: the agent stays where it docked (no 0.25 m shuttle with a
    half turn each way; at most AntiSpin's one step towards the candidate once the facing
    turns exceed B_spin), turns to face mu within a half turn and keeps it in view, and the
    gate, the docking check and STOP follow."""
    ticks = []                                           # (state, d_now, pose, mu) per tick

    def on_tick(step, store):
        mem, i, p = store.get("/memory/pcm"), store.get("/exec/active", -1), store.get("/exec/pursuit")
        mu = mem.mu[i].copy() if mem is not None and 0 <= i < len(mem) else None
        d = p.d_now if p is not None and p.candidate == i else math.inf
        ticks.append((store["/exec/state"], d, store["/obs/pose"].copy(), mu))

    for name in ("full", "pcm_fsec"):
        ticks.clear()
        r = Harness(dock_and_face_script(seed)).run(trees[name], on_tick=on_tick)
        assert r.final_state == "SUCCESS", name
        assert [t[1:] for t in path(r)][-3:] == [("VERIFY", "verify_radius"), ("FINAL_APPROACH", "verified"),
                                                 ("SUCCESS", "docked")], name
        v0 = next(k for k, t in enumerate(ticks) if t[0] == "VERIFY")
        k0 = next(k for k in range(v0, len(ticks)) if ticks[k][1] <= 0.28)   # at the docking point
        assert sum(t[0] == "VERIFY" for t in ticks[k0:]) >= 3, name   # ... with evidence still to gather
        hold = [k for k in range(k0, len(ticks)) if ticks[k][0] in ("VERIFY", "FINAL_APPROACH", "SUCCESS")]
        here = ticks[k0][2]
        for k in hold:   # no shuttling: it stays where it docked, or one step nearer the candidate
            moved = ticks[k][2][:2] - here[:2]       # (AntiSpin's step past B_spin facing turns)
            assert math.hypot(*moved) <= 0.05 or (
                math.hypot(*moved) <= 0.25 + 1e-6
                and math.hypot(*(ticks[k][2][:2] - ticks[k][3])) < math.hypot(*(here[:2] - ticks[k][3]))), (name, k)
        assert max_turn_run(r.actions[k0:], start=0) <= 6, name   # no half circles
        errs = [abs(math.degrees(_heading_error(ticks[k][2], ticks[k][3]))) for k in hold]
        first = next(j for j, e in enumerate(errs) if e <= 30.0)
        assert first <= 6, name                          # turns to face mu (<= a half turn) ...
        assert all(e <= HALF_HFOV_DEG for e in errs[first:]), name   # ... and keeps it in view
        assert r.actions[-1] == "STOP"


#: The camera's half field of view (79 deg HFOV): within it the candidate is in view.
HALF_HFOV_DEG = 39.5


def _heading_error(pose, xy):
    a = math.atan2(xy[1] - pose[1], xy[0] - pose[0]) - pose[2]
    return (a + math.pi) % (2 * math.pi) - math.pi


# -- what counts as evidence about a candidate -----------------------------------------------

def table_beside_chair_script(seed):
    # a flickering chair with a table 0.5 m beside it that the detector labels "table" every
    # frame: the table's detections fall within r_m of the chair's candidate
    return Script(target="chair", seed=seed, max_steps=250, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((3.0, 1.5), "chair", p_detect=0.4, score=0.6, itm=0.3),
        ScriptedObject((3.5, 1.5), "table", p_detect=0.9, score=0.8, itm=0.05)])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_an_unrelated_label_beside_the_target_is_no_evidence_against_it(trees, seed):
    """Only the target's look-alike group (consistnav_bt.task.LOOKALIKE_GROUPS) speaks about
    a candidate: a table beside the chair is not a vote against the chair, so the chair's
    candidate stays viable, is verified and the agent stops at it."""
    r = Harness(table_beside_chair_script(seed)).run(trees["full"])
    mem = blackboard.storage()["/memory/pcm"]
    chair = int(((mem.mu - [3.0, 1.5]) ** 2).sum(axis=1).argmin())
    assert mem.m_minus[chair] == 0                      # the table's frames did not count
    assert r.stopped and r.final_state == "SUCCESS"


def test_a_lookalike_label_still_counts_against_the_candidate(trees):
    # a bed labelled "bed" (a look-alike of the target sofa) at the sofa's place: evidence
    # against the sofa hypothesis, as eq. (belief_update) with y = 0
    script = Script(target="sofa", seed=1, max_steps=60, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((3.0, 1.5), "sofa", p_detect=0.4, score=0.6, itm=0.3),
        ScriptedObject((3.3, 1.5), "bed", p_detect=0.9, score=0.8, itm=0.2)])
    Harness(script).run(trees["full"])
    mem = blackboard.storage()["/memory/pcm"]
    assert mem.m_minus.max() > 0


# -- VERIFY that can see the candidate, from several sides -----------------------------------

def unseen_at_dock_script(seed, **extra):
    # a chair that the detector does not see from nearer than 0.8 m (the depth camera's
    # minimum range hides a small object right beside the agent): from its docking point,
    # 0.5 m from the centre, it is invisible, and only inside the field of view beyond that
    obj = dict(p_detect=0.5, score=0.6, itm=0.3, fov_only=True, min_range=0.8)
    obj.update(extra)
    return Script(target="chair", seed=seed, max_steps=250, frontiers=[(8.0, 0.0)],
                  objects=[ScriptedObject((3.0, 1.5), "chair", **obj)])


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_verify_looks_from_another_side_when_the_docking_point_cannot_see(trees, seed):
    """VERIFY that can see the candidate: the face-the-candidate turns are never suppressed
    by AntiSpin, and a candidate not confirmed from the docking point is looked at from
    another viewpoint round it (views / looks / view_change_deg of the tree), where the gate
    passes; FINAL_APPROACH then drives back to the docking point and the agent stops."""
    views = []

    def on_tick(step, store):
        p = store.get("/exec/pursuit")
        if store["/exec/state"] == "VERIFY" and getattr(p, "view_xy", None) is not None:
            views.append((p.view, p.view_xy, list(p.bearings)))

    r = Harness(unseen_at_dock_script(seed)).run(trees["full"], on_tick=on_tick)
    assert [t[1:] for t in path(r)][-3:] == [("VERIFY", "verify_radius"), ("FINAL_APPROACH", "verified"),
                                             ("SUCCESS", "docked")]
    assert r.stopped and "verify_timeout" not in [t[2] for t in path(r)]
    assert not [e for e in events("AntiSpin") if e["event"] == "suppressed_face_turn"]
    assert views and blackboard.storage()["/exec/counters"]["views"] >= 1
    view, xy, bearings = views[-1]
    assert math.hypot(xy[0] - 3.0, xy[1] - 1.5) >= 0.8           # farther out than the dock ...
    seps = [abs((a - b + math.pi) % (2 * math.pi) - math.pi) for a, b in itertools.combinations(bearings, 2)]
    assert min(seps) >= math.radians(90) - 1e-6                  # ... and from another side


def test_verify_gives_up_after_its_views(trees):
    # a candidate that VERIFY never sees again (detected only until step 30): every view is
    # tried, then the candidate is failed - VERIFY is bounded by views x verify_budget steps
    r = Harness(unseen_at_dock_script(1, steps=(0, 30), fov_only=False)).run(trees["full"])
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "VERIFY")
    assert p[i + 1] == ("VERIFY", "FAILOVER", "verify_timeout")
    assert blackboard.storage()["/exec/counters"].get("views") == 2  # 3 views: the dock + 2
    assert r.transitions[i + 1]["step"] - r.transitions[i]["step"] <= 3 * 30


def test_a_verification_view_facing_a_wall_ends_after_its_blank_looks(trees):
    """VERIFY that can see the candidate: a viewpoint with a wall between it and the
    candidate (test2's apartment-3069-e00: the ring round a sofa reaches past a wall's end)
    shows the camera no valid depth where the candidate should be. After ``blank_looks`` (2)
    such looks in a row the view ends and VERIFY moves to its next viewpoint, instead of
    spending its 8 looks on the wall; with ``blank_looks: 0`` (the check off) it looks 8 times."""
    def run(tree):
        script = Script(target="chair", seed=1, max_steps=250, frontiers=[(8.0, 0.0)],
                        walls=[(3.05, 1.12, 3.35, 1.2)],     # 0.4 m in front of the second viewpoint
                        objects=[ScriptedObject((3.0, 1.5), "chair", p_detect=0.5, score=0.6, itm=0.3,
                                                min_range=0.8, steps=(0, 30))])
        looks = {}                                       # view -> (looks, blank looks) when it ended

        def on_tick(step, store):
            p = store.get("/exec/pursuit")
            if store["/exec/state"] == "VERIFY":
                looks[p.view] = (p.looked, p.blank)

        r = Harness(script).run(tree, on_tick=on_tick)
        return r, looks

    r, looks = run(trees["full"])
    assert looks[1] == (2, 2) and 2 in looks           # two blank looks, then the third view
    assert ("VERIFY", "FAILOVER", "verify_timeout") in path(r)
    _, looks_off = run(compile_file("trees/consistnav.yaml", {"blank_looks": 0}))
    assert looks_off[1][0] == 8 and looks_off[1][1] >= 2   # the same wall, looked at 8 times


def mislabelled_sofa_script():
    # a sofa the detector calls "bed" from afar (7 look-alike frames against 4 target frames
    # before the scan ends, so m+ > m- fails and it is not viable) and "sofa" within 1 m;
    # the one frontier is explored at once, so nothing is left to search
    return Script(target="sofa", seed=1, max_steps=300, frontiers=[(1.0, 0.0)],
                  detections={**{t: [("sofa", (3.0, 1.5), 0.8, 0.35)] for t in (1, 2, 3, 4)},
                              **{t: [("bed", (3.0, 1.5), 0.8, 0.35)] for t in range(5, 12)}},
                  objects=[ScriptedObject((3.0, 1.5), "bed", score=0.8, itm=0.35, p_detect=0.8,
                                          fov_only=True, near_category="sofa", near_range=1.0)])


def without_search_exhausted(tmp_path):
    """The shipped trees with SEARCH's exhausted-search edge cut out (the tree before it)."""
    import shutil
    shutil.copytree("trees", tmp_path / "trees")
    p = tmp_path / "trees" / "subtrees" / "executive.yaml"
    text = p.read_text()
    a = text.index("                  - sequence:            # not in the paper: nothing left to explore")
    b = text.index("                  - Success\n", a)
    p.write_text(text[:a] + text[b:])
    return compile_file(tmp_path / "trees" / "consistnav.yaml")


def test_exhausted_search_commits_to_a_target_mislabelled_from_afar(trees, tmp_path):
    """Not in the paper: with no frontier left, SEARCH commits to the best candidate even
    though its look-alike frames outnumber its target frames (val's apartment-0121-e02: a
    sofa with 12 target frames against 14, ITM history 0.33, wandered beside for 150 steps).
    VERIFY judges it from where the agent looks; without the edge the agent never commits."""
    r = Harness(mislabelled_sofa_script()).run(trees["full"])
    assert path(r)[0] == ("SEARCH", "SUSPECT", "search_exhausted")
    assert path(r)[-2:] == [("VERIFY", "FINAL_APPROACH", "verified"), ("FINAL_APPROACH", "SUCCESS", "docked")]
    assert r.stopped and len(r.actions) < 100
    before = Harness(mislabelled_sofa_script()).run(without_search_exhausted(tmp_path))
    assert not before.stopped and before.transitions == []


@pytest.mark.parametrize("name", ["full", "pcm_fsec"])
@pytest.mark.parametrize("seed", [1, 2])
def test_last_resort_returns_to_the_failed_candidate_when_the_budget_runs_out(trees, name, seed):
    """Not in the paper: with every hypothesis failed and the budget nearly out, the
    executive goes back to the best one it docked at (highest ITM history) and stops there,
    instead of timing out (a timeout fails the episode whatever the agent was doing). Here
    VERIFY fails a chair it no longer sees; the frontier is explored; at the end of the
    budget the agent returns to the chair, which is the target."""
    r = Harness(unseen_at_dock_script(seed, steps=(0, 30), fov_only=False)).run(trees[name])
    p = path(r)
    assert ("VERIFY", "FAILOVER", "verify_timeout") in p
    assert p[-2:] == [("SEARCH", "FINAL_APPROACH", "last_resort"), ("FINAL_APPROACH", "SUCCESS", "docked")]
    assert r.stopped and r.final_state == "SUCCESS"
    start = next(t["step"] for t in r.transitions if t["reason"] == "last_resort")
    assert start >= 250 - 60                 # only when the budget runs low (250 steps here)


def test_a_candidate_the_itm_rejects_is_neither_pursued_nor_returned_to(trees):
    # the same chair with an ITM history below tau_itm (commit_itm): SEARCH never commits to
    # it, so no detour to it, and the last resort does not stop at it either
    r = Harness(unseen_at_dock_script(1, steps=(0, 30), fov_only=False, itm=0.08)).run(trees["full"])
    assert r.transitions == [] and not r.stopped


# -- a failover that does not forget where the target was seen --------------------------------

def seen_again_later_script(seed):
    # a chair seen only until step 20 (too early for VERIFY, which fails it) and again from
    # step 200 on, but only from within 2.5 m: by then the frontiers, far from it, are explored
    chair = dict(score=0.7, itm=0.3, p_detect=0.6)
    return Script(target="chair", seed=seed, max_steps=400, frontiers=[(6.0, -3.0), (-6.0, 0.0)],
                  objects=[ScriptedObject((3.0, 1.5), "chair", steps=(0, 20), **chair),
                           ScriptedObject((3.0, 1.5), "chair", steps=(200, 400), detect_range=2.5, **chair)])


@pytest.mark.parametrize("seed", [1, 4])
def test_search_without_frontiers_returns_to_where_the_target_was_seen(trees, seed):
    """After a failed candidate and the frontiers explored, SEARCH does not wander blind: it
    goes back to the best place target detections were seen (RevisitSubgoal, once the
    failed candidate's cooldown is over), where new frames revive the candidate, and the
    executive re-commits to it through SUSPECT and stops at it."""
    kinds = []
    r = Harness(seen_again_later_script(seed)).run(
        trees["full"], on_tick=lambda step, store: kinds.append(store.get("/plan/subgoal_kind")))
    p = path(r)
    assert ("VERIFY", "FAILOVER", "verify_timeout") in p and ("FAILOVER", "SEARCH", "return_to_search") in p
    assert "revisit" in kinds
    assert r.stopped and r.final_state == "SUCCESS"
    mem = blackboard.storage()["/memory/pcm"]
    assert mem.fail_count[blackboard.storage()["/exec/active"]] == 1    # the candidate it had failed


# -- a SEARCH after rejection that goes somewhere new -----------------------------------------

def rejected_then_elsewhere_script(seed):
    # a bed labelled "sofa" from afar (recognised within 2 m) with a frontier 1.6 m beside it,
    # and the true sofa behind a farther frontier, seen only from within 2.5 m
    # (the look-alike's ITM is the target's, so VERIFY looks from its other sides before it
    # fails it: a verify timeout, not a refutation on counts)
    return Script(target="sofa", seed=seed, max_steps=160, frontiers=[(4.0, 1.5), (-5.0, 0.0)], objects=[
        ScriptedObject((2.5, 0.5), "sofa", score=0.8, itm=0.3, near_category="bed", near_range=2.0),
        ScriptedObject((-6.0, 1.0), "sofa", score=0.7, itm=0.3, detect_range=2.5)])


@pytest.mark.parametrize("seed", [1, 2])
def test_search_after_a_rejection_prefers_a_frontier_away_from_it(trees, seed):
    """After the look-alike is refuted, the next frontier is not the one beside it (eq.
    (subgoal)'s failed-region penalty on frontiers, lambda_r within reject_radius of F_t),
    though that one is nearer: the agent goes somewhere new and finds the sofa sooner."""
    log = []
    r = Harness(rejected_then_elsewhere_script(seed)).run(
        trees["full"], on_tick=lambda step, store: log.append(
            (store["/exec/state"], store.get("/plan/subgoal_kind"), store.get("/plan/subgoal"))))
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "FAILOVER")
    assert p[i][0] == "VERIFY" and p[i][2] in ("refuted", "verify_timeout")
    failed_at = r.transitions[i]["step"]
    goal = next(g for s, kind, g in log[failed_at:] if s == "SEARCH" and kind == "frontier")
    assert math.hypot(goal[0] + 5.0, goal[1]) < 0.1                  # the far frontier first
    assert r.stopped and r.final_state == "SUCCESS"


def test_verify_takes_another_view_only_when_the_itm_history_supports_the_candidate(trees):
    # the same chair hidden from its docking point, but with a wall's image-text score (0.05,
    # below tau_itm): looking again from other sides would only pile up hallucinations there
    # (commit_itm 0: the shipped tree does not commit to such a candidate at all)
    r = Harness(unseen_at_dock_script(1, itm=0.05)).run(compile_file("trees/consistnav.yaml", {"commit_itm": 0.0}))
    p = path(r)
    i = next(k for k, e in enumerate(p) if e[1] == "VERIFY")
    assert p[i + 1] == ("VERIFY", "FAILOVER", "verify_timeout")
    assert "views" not in blackboard.storage()["/exec/counters"]


def travelled(poses):
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(poses, poses[1:]))


def no_frontier_script():
    # everything reachable is explored and nothing was seen: SEARCH's last fallback,
    # RecoverySubgoal, is all that drives the agent
    return Script(target="chair", frontiers=[], max_steps=120)


@pytest.mark.parametrize("name", ["full", "pcm", "baseline"])
def test_recovery_subgoal_is_held_so_the_agent_moves(trees, name):
    # chosen afresh each step, "away from the heading" is always behind the agent, which then
    # turns on the spot for ever (350 steps on apartment-0112-e00 of val)
    h = Harness(no_frontier_script())
    r = h.run(trees[name])
    assert travelled(h.poses) >= 5.0, name                # 108 steps after the scan
    assert max_turn_run(r.actions) <= 6, name


def dither_script():
    # a wall right ahead of the start heading and a planner that dithers LEFT, RIGHT, ...
    return Script(target="chair", frontiers=[(8.0, 0.0)], max_steps=60,
                  walls=[(0.3, -3.0, 0.6, 3.0)],
                  planner=lambda step, pose, goal: "LEFT" if step % 2 else "RIGHT")


def test_anti_spin_turns_towards_free_space_when_ahead_is_blocked(trees):
    # past B_spin the guard's escape is a turn (nothing ahead is free); passing the planner's
    # turn instead kept the agent dithering on the spot
    h = Harness(dither_script())
    r = h.run(trees["full"])
    assert travelled(h.poses) >= 1.0                      # 0 before: 48 steps on the spot
    assert any(e["event"] == "turned_to_free" for e in events("AntiSpin"))
    assert "FORWARD" in r.actions[SCAN:]


def mislabelled_at_dock_script(seed):
    # a true sofa that the detector calls "bed" from within 0.75 m - from its docking point
    # (0.5-0.85 m) - and "sofa" from farther (up to 1.6 m: few target frames before the
    # docking point), the viewpoints of VERIFY's other views (0.9-1.3 m) included; its ITM is
    # a target's throughout
    return Script(target="sofa", seed=seed, max_steps=250, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((3.0, 1.0), "sofa", score=0.8, itm=0.3, near_category="bed", near_range=0.75,
                       detect_range=1.6, p_detect=0.8)])


@pytest.mark.parametrize("seed", [2, 3])
def test_target_mislabelled_from_its_docking_point_is_confirmed_from_another_side(trees, seed):
    # on counts alone (m+ <= m- after a few "bed" frames at the docking point) VERIFY used to
    # refute the candidate at once; with its ITM history for it, VERIFY looks from another
    # side, and the gate judges what that side shows (dominance: view)
    r = Harness(mislabelled_at_dock_script(seed)).run(trees["full"])
    p = path(r)
    assert ("VERIFY", "FAILOVER", "refuted") not in p
    assert ("VERIFY", "FINAL_APPROACH", "verified") in p
    assert r.stopped and r.final_state == "SUCCESS"



def test_each_verification_view_starts_its_own_window(trees):
    # fresh_window: the gate judges what the new side shows, not the frames of the last one.
    # A sofa called "bed" from within 1 m: the docking point fills the window with look-alike
    # frames, the gate fails there (dominance: view) and VERIFY moves on to other viewpoints
    windows = []                                  # (step, view, h, look-alike frames)

    def on_tick(step, store):
        p, mem, a = store.get("/exec/pursuit"), store.get("/memory/pcm"), store.get("/exec/active")
        if store["/exec/state"] == "VERIFY" and p is not None and a is not None and a >= 0:
            windows.append((step, p.view, p.view_started, mem.window(a)[0], mem.window_negatives(a)))

    script = Script(target="sofa", seed=1, max_steps=250, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((3.0, 1.0), "sofa", score=0.8, itm=0.3, near_category="bed", near_range=1.0)])
    Harness(script).run(trees["full"], on_tick=on_tick)
    changes = [k for k in range(1, len(windows))
               if windows[k][1] > windows[k - 1][1] and windows[k][0] == windows[k][2]]
    assert changes
    assert any(windows[k - 1][3] + windows[k - 1][4] > 0 for k in changes)   # frames before ...
    assert all(windows[k][3:] == (0, 0) for k in changes)                   # ... none after


def labelled_lookalike_on_the_way_script(seed):
    # a true TV called "tv_monitor" from 2.15-2.6 m (two frames: SUSPECT), "picture" from
    # 1.0-2.15 m (the band the agent crosses in SUSPECT) and "tv_monitor" again within 1.0 m;
    # its ITM a target's throughout
    return Script(target="tv_monitor", seed=seed, max_steps=250, frontiers=[(8.0, 0.0)], objects=[
        ScriptedObject((4.0, 1.0), "tv_monitor", score=0.8, itm=0.3, near_category="picture",
                       near_range=2.15, detect_range=2.6, min_range=1.0),
        ScriptedObject((4.0, 1.0), "tv_monitor", score=0.8, itm=0.3, detect_range=1.0)])


@pytest.mark.parametrize("seed", [1, 2])
def test_suspect_keeps_a_candidate_mislabelled_on_the_way_while_its_itm_is_for_it(trees, seed):
    # SUSPECT used to give the candidate up as soon as the look-alike frames of one distance
    # band tied its target frames (val's apartment-0116-e00: twice, then 446 steps of SEARCH);
    # like the committed states, it now does so only with the ITM history against it too
    r = Harness(labelled_lookalike_on_the_way_script(seed)).run(trees["full"])
    p = path(r)
    assert ("SUSPECT", "FAILOVER", "invalidated") not in p
    assert r.stopped and r.final_state == "SUCCESS"
