"""FSEC (Sec. 3.4): predicates by hand, the leaves in inline trees, the shipped trees' state
graphs, the leaves' declarations, and a deterministic proxy of the full tree's tick budget."""

import glob
import inspect
import math
from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from consistnav_bt.algo import executive as fsec
from consistnav_bt.algo import states
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.memory import CandidateMemory
from consistnav_bt.engine import blackboard
from consistnav_bt.engine.behaviour import Leaf
from consistnav_bt.stack.harness import Harness, Script, crowded_script
from consistnav_bt.tree import compile_file, compile_text, load_registry

SHIPPED = sorted(glob.glob("trees/consistnav.yaml") + glob.glob("trees/ablation/*.yaml")
                 + glob.glob("trees/variants/consistnav_*.yaml"))


# -- predicates ------------------------------------------------------------------------

def test_strong_or_persistent():
    assert fsec.strong_or_persistent(0.5, 1, 0.5, 2)
    assert fsec.strong_or_persistent(0.2, 2, 0.5, 2)
    assert not fsec.strong_or_persistent(0.49, 1, 0.5, 2)


def test_reconfirmed_and_stable_rank():
    assert fsec.reconfirmed(11, 10) and not fsec.reconfirmed(10, 10)
    assert fsec.stable_rank(4, 4) and not fsec.stable_rank(3, 4)


def test_approach_to_verify_by_hand():
    # d <= r_v + [k_app >= N_verify] r_extra
    assert not fsec.approach_to_verify(1.0, 39, 0.8, 0.4, 40)      # radius 0.8
    assert fsec.approach_to_verify(1.0, 40, 0.8, 0.4, 40)          # radius 1.2
    assert fsec.approach_to_verify(0.8, 0, 0.8, 0.4, 40)
    assert fsec.verify_radius(40, 0.8, 0.4, 40) == pytest.approx(1.2)
    assert not fsec.approach_to_verify(math.inf, 100, 0.8, 0.4, 40)


def test_progress_saturated_docked_timed_out():
    assert fsec.progress_saturated(20, 20) and not fsec.progress_saturated(19, 20)
    assert fsec.docked(0.28, 0.28) and not fsec.docked(0.29, 0.28)
    assert fsec.timed_out(50, 20, 30) and not fsec.timed_out(49, 20, 30)


GATE = dict(r_stop=0.28, tau_conf=0.30, m_obs=3, tau_itm=0.12)


def test_verified_gate_passes_only_with_every_term():
    assert fsec.verified_gate(2, 0.2, 0.5, 3, 1, 0.2, **GATE).passed
    cases = {"hits": (1, 0.2, 0.5, 3, 1, 0.2), "d_best": (2, 0.3, 0.5, 3, 1, 0.2),
             "kappa": (2, 0.2, 0.29, 3, 1, 0.2), "m_obs": (2, 0.2, 0.5, 2, 1, 0.2),
             "dominance": (2, 0.2, 0.5, 3, 3, 0.2), "itm": (2, 0.2, 0.5, 3, 1, 0.11)}
    for term, args in cases.items():
        g = fsec.verified_gate(*args, **GATE)
        assert not g and g.failing == (term,), term


def test_verified_gate_boundaries_are_inclusive():
    assert fsec.verified_gate(2, 0.28, 0.30, 3, 2, 0.12, **GATE).passed


def test_failover_predicates():
    assert fsec.recently_verified_close(90, 100, 40, 1.0, 1.5)
    assert not fsec.recently_verified_close(-1, 100, 40, 1.0, 1.5)
    assert not fsec.recently_verified_close(50, 100, 40, 1.0, 1.5)
    assert not fsec.recently_verified_close(90, 100, 40, 2.0, 1.5)
    assert fsec.failover_budget_left(2, 3) and not fsec.failover_budget_left(3, 3)
    assert all(fsec.can_return_to(s) for s in ("SEARCH", "APPROACH", "VERIFY"))
    assert not fsec.can_return_to("FINAL_APPROACH")


def test_verify_view_predicates():
    # a view is over after `looks` looks or `budget` steps
    assert fsec.view_done(8, 8, 3, 30) and fsec.view_done(0, 8, 30, 30)
    assert not fsec.view_done(7, 8, 29, 30)
    # another view: one left, the docking point reached, ITM history at least tau_itm
    assert fsec.another_view(0, 3, 0.1, 0.28, 0.3, 0.12)
    assert not fsec.another_view(2, 3, 0.1, 0.28, 0.3, 0.12)          # the third was the last
    assert not fsec.another_view(0, 3, 0.5, 0.28, 0.3, 0.12)          # never at the dock
    assert not fsec.another_view(0, 3, 0.1, 0.28, 0.05, 0.12)         # ITM says no
    p = Pursuit()
    p.restart(3, 10)
    p.begin_views(12, 11, 0.5)
    assert (p.view, p.view_xy, p.bearings, p.verify_entered) == (0, None, [0.5], 11)
    p.looked = 8
    p.next_view(20, (1.0, 2.0), 2.1)
    assert (p.view, p.view_xy, p.view_started, p.looked, p.bearings) == (1, (1.0, 2.0), 20, 0, [0.5, 2.1])
    p.restart(4, 30)
    assert p.view == 0 and p.bearings == [] and p.verify_entered == -1


def test_view_blocked_after_blank_looks_and_the_count_restarts_per_view():
    assert fsec.view_blocked(2, 2) and fsec.view_blocked(3, 2)
    assert not fsec.view_blocked(1, 2)
    assert not fsec.view_blocked(5, 0)                               # 0: the check is off
    p = Pursuit()
    p.restart(1, 0)
    p.blank = 2
    p.next_view(5, (1.0, 0.0), 1.0)
    assert p.blank == 0                                              # a new viewpoint, a new count
    p.blank = 1
    p.begin_views(9, 8, 0.0)
    assert p.blank == 0


def test_pursuit_tracks_d_best_and_improvement_by_eps():
    p = Pursuit()
    p.restart(3, 10)
    assert p.observe(2.0, 0.1)
    assert not p.observe(1.95, 0.1) and p.d_best == 1.95 and p.since_improve == 1
    assert p.observe(1.85, 0.1) and p.since_improve == 0
    assert not p.observe(3.0, 0.1) and p.d_best == 1.85 and p.d_now == 3.0


# -- leaves in inline trees ----------------------------------------------------------------

def _memory_with_candidate(frames=4, score=0.8, itm=0.4):
    mem = CandidateMemory()
    for t in range(frames):
        mem.update(np.array([[2.0, 0.0]]), np.array([True]), np.array([score]), np.array([itm]), t)
    return mem


def _tick(text: str, store: dict):
    ct = compile_text(text, check_state_graph=False)
    ct.tree.setup()
    blackboard.reset(store)
    ct.tree.tick()
    return ct


def test_verified_gate_leaf_reads_window_and_pursuit():
    mem = _memory_with_candidate()
    mem.reset_window(0)
    for t in (4, 5):
        mem.update(np.array([[2.0, 0.0]]), np.array([True]), np.array([0.8]), np.array([0.4]), t)
    p = Pursuit(candidate=0, d_now=0.2, d_best=0.2)
    ct = _tick("version: 1\nname: t\nroot: {VerifiedGate: {m_obs: 3}}\n",
               {"/memory/pcm": mem, "/exec/active": 0, "/exec/pursuit": p})
    assert ct.root.status == Status.SUCCESS
    p.d_best = 0.5
    ct.tree.tick()
    assert ct.root.status == Status.FAILURE and ct.root.failing == ("d_best",)


def test_guarded_edge_as_written_in_yaml():
    mem = _memory_with_candidate(frames=3)
    text = """
version: 1
name: t
root:
  selector:
    - sequence: [{TopCandidateStrongOrPersistent: {tau_strong: 0.5}}, SelectTopCandidate,
                 {transition: {to: SUSPECT, reason: strong_top}}]
    - Success
"""
    _tick(text, {"/memory/pcm": mem, "/obs/step": 3})
    store = blackboard.storage()
    assert store["/exec/state"] == "SUSPECT" and store["/exec/active"] == 0
    assert store["/exec/transitions"][-1]["reason"] == "strong_top"


def test_no_candidate_no_commitment():
    text = "version: 1\nname: t\nroot: {selector: [sequence: [TopCandidateStrongOrPersistent, {transition: SUSPECT}], Success]}\n"
    _tick(text, {"/memory/pcm": CandidateMemory(), "/obs/step": 3})
    assert blackboard.storage()["/exec/state"] == "SEARCH"


def test_mark_active_failed_records_region_and_switch_picks_next():
    mem = _memory_with_candidate()
    for t in range(4):
        mem.update(np.array([[6.0, 0.0]]), np.array([True]), np.array([0.7]), np.array([0.4]), t)
    text = "version: 1\nname: t\nroot: {sequence: [MarkActiveFailed, SwitchToBestUnfrozen]}\n"
    _tick(text, {"/memory/pcm": mem, "/exec/active": 0, "/obs/step": 5})
    store = blackboard.storage()
    assert store["/exec/failed_regions"] == [(2.0, 0.0)]
    assert store["/exec/active"] == 1 and store["/exec/counters"]["switches"] == 1
    assert mem.f[0] == 1


def test_failover_budget_leaf():
    text = "version: 1\nname: t\nroot: {FailoverBudgetLeft: {counter: switches, budget: 2}}\n"
    ct = _tick(text, {"/exec/counters": {"switches": 1}})
    assert ct.root.status == Status.SUCCESS
    blackboard.storage()["/exec/counters"]["switches"] = 2
    ct.tree.tick()
    assert ct.root.status == Status.FAILURE


def test_track_active_candidate_chooses_docking_point_and_distances():
    mem = _memory_with_candidate()
    h = Harness(Script(start=(0.0, 0.0, 0.0)))
    h.reset()
    text = "version: 1\nname: t\nroot: {TrackActiveCandidate: {dock_r_min: 0.5, dock_r_max: 0.85}}\n"
    _tick(text, {"/memory/pcm": mem, "/exec/active": 0, "/obs/step": 4, "/episode/stack": h,
                 "/map/nav": h.nav()})
    dock = mem.dock_of(0)
    assert dock is not None and 0.5 - 1e-9 <= np.hypot(*(dock - mem.mu[0])) <= 0.85 + 1e-9
    p = blackboard.storage()["/exec/pursuit"]
    assert p.candidate == 0 and p.d_now == pytest.approx(np.hypot(*dock)) and p.d_best == p.d_now
    # the docking point is on the agent's side of the object (eq. subgoal's tie-break)
    assert dock[0] < mem.mu[0][0]


def test_a_verify_viewpoint_that_stops_being_free_is_moved_not_left_at_inf():
    # the map fills in round the viewpoint as the agent drives there: left where it was, its
    # distance was inf, the stall detector saw no progress and failed a true target (val's
    # apartment-0111-e00 at its third view)
    from consistnav_bt.stack.harness import EuclideanNav

    mem = _memory_with_candidate()
    bounds = (-10.0, -10.0, 10.0, 10.0)
    text = "version: 1\nname: t\nroot: {TrackActiveCandidate: {dock_r_min: 0.5, dock_r_max: 0.85}}\n"
    ct = _tick(text, {"/memory/pcm": mem, "/exec/active": 0, "/obs/step": 4, "/exec/state": "VERIFY",
                      "/exec/entered_step": 4, "/map/nav": EuclideanNav(np.zeros(2), [], bounds)})
    store = blackboard.storage()
    p = store["/exec/pursuit"]
    p.next_view(5, (2.0, 1.1), math.pi / 2)
    store["/map/nav"] = EuclideanNav(np.zeros(2), [(1.9, 1.0, 2.1, 1.2)], bounds)   # now an obstacle
    store["/obs/step"] = 6
    ct.tree.tick()
    assert p.view == 1 and p.view_xy != (2.0, 1.1)
    assert math.isfinite(p.d_view) and 0.0 < math.dist(p.view_xy, (2.0, 1.1)) <= 0.5 + 1e-9
    assert store["/map/nav"].is_free(np.asarray(p.view_xy))


def test_verified_from_a_later_view_docks_on_that_side():
    # verified from the north after the west docking point did not confirm it: the docking
    # point moves north (it used to stay west, where a TV against a wall is not in view)
    from consistnav_bt.stack.harness import EuclideanNav

    mem = _memory_with_candidate()
    mem.set_dock(0, np.array([1.3, 0.0]))
    nav = EuclideanNav(np.array([2.0, 1.2]), [], (-10.0, -10.0, 10.0, 10.0))
    p = Pursuit(candidate=0)
    text = "version: 1\nname: t\nroot: DockWhereVerified\n"
    store = {"/memory/pcm": mem, "/exec/active": 0, "/exec/pursuit": p, "/obs/pose": [2.0, 1.2, -1.57],
             "/map/nav": nav, "/exec/visited": [], "/exec/failed_regions": []}
    _tick(text, dict(store))
    assert list(mem.dock_of(0)) == [1.3, 0.0]              # view 0: the docking point confirmed it
    p.next_view(10, (2.0, 1.2), math.pi / 2)
    _tick(text, dict(store))
    dock = mem.dock_of(0)
    assert dock[1] > 0.4 and 0.5 - 1e-9 <= math.dist(dock, (2.0, 0.0)) <= 0.85 + 1e-9
    assert math.isinf(p.d_best)                             # progress is measured afresh


def test_stop_on_success_only_in_success():
    text = "version: 1\nname: t\nroot: StopOnSuccess\n"
    _tick(text, {"/plan/proposed_action": "FORWARD"})
    assert blackboard.storage()["/plan/proposed_action"] == "FORWARD"
    _tick(text, {"/plan/proposed_action": "FORWARD", "/exec/state": "SUCCESS"})
    assert blackboard.storage()["/plan/proposed_action"] == "STOP"


# -- the shipped trees ---------------------------------------------------------------------

@pytest.mark.parametrize("path", SHIPPED)
def test_shipped_trees_compile_without_state_graph_errors(path):
    ct = compile_file(path)
    if "non_executive" in path or path.endswith("pcm.yaml"):
        assert not ct.graph.has_states
    else:
        assert ct.graph.has_states


def test_full_tree_state_graph_is_the_papers():
    g = compile_file("trees/consistnav.yaml").graph
    chain = ["SEARCH", "SUSPECT", "APPROACH", "VERIFY", "FINAL_APPROACH", "SUCCESS"]
    for a, b in zip(chain, chain[1:]):
        assert (a, b) in g.edges
    for q in states.Q_COMMIT:
        assert (q, "FAILOVER") in g.edges
    assert g.successors("FAILOVER") <= states.Q_RETURN
    assert g.successors("FAILOVER") == states.Q_RETURN
    assert not g.successors("SUCCESS")
    assert "forced" in g.kinds(("APPROACH", "VERIFY"))           # the stall guard


def test_every_executive_leaf_is_documented():
    reg = load_registry()
    ours = [t for name, t in ((n, reg.get(n)) for n in reg.names())
            if t is not None and t.origin.endswith(".py") and Path(t.origin).parent.name == "behaviours"]
    assert len(ours) >= 40                       # every leaf of every behaviours/ file
    for t in ours:
        cls = t.cls if hasattr(t, "cls") else None
        doc = inspect.getdoc(cls) if cls is not None else t.doc
        assert "Usage in YAML" in doc, t.name
        for pname, spec in t.params.items():
            assert spec.description, (t.name, pname)
            if spec.type in (int, float):
                assert spec.range is not None, (t.name, pname)


def test_guards_declare_the_edges_they_force():
    reg = load_registry()
    stall = reg.get("StallDetector").forced_edges({})
    assert (frozenset({"APPROACH"}), "VERIFY") in stall
    assert (states.Q_COMMIT, "FAILOVER") in stall
    assert reg.get("BoundedRecovery").forced_edges({}) == [(states.Q_COMMIT, "FAILOVER")]
    assert reg.get("AntiSpin").forced_edges({}) == [] and reg.get("VerifiedStop").forced_edges({}) == []


# -- the tick budget (its proxy) ---------------------------------------------------------
# The 1 ms budget of one tick with 200 candidates is a benchmark
# (python -m benchmarks.bench_executive_tick); a test on a shared machine can only check
# what makes the tick cheap: the number of nodes a tick visits does not grow with the
# number of candidates (the memory's work is vectorised inside one leaf).

class _VisitCounter(py_trees.visitors.VisitorBase):
    """Counts the behaviours one tick visits (py_trees calls ``run`` on each)."""

    def __init__(self):
        super().__init__(full=False)
        self.ticks: list[int] = []

    def initialise(self):
        self.ticks.append(0)

    def run(self, behaviour):
        self.ticks[-1] += 1


def visits_per_tick(n_candidates: int, steps: int = 150) -> tuple[list[int], int]:
    """Nodes visited by each tick after the initial scan, and the memory's final size."""
    ct = compile_file("trees/consistnav.yaml")
    counter = _VisitCounter()
    ct.tree.visitors.append(counter)
    Harness(crowded_script(n_candidates, 0)).run(ct.tree, max_steps=steps)
    return counter.ticks[13:], len(blackboard.storage()["/memory/pcm"])


def test_a_tick_visits_as_many_nodes_with_200_candidates_as_with_20():
    many, n_many = visits_per_tick(200)
    few, n_few = visits_per_tick(20)
    assert n_many >= 180 and n_few < 60
    # one state branch runs per tick: the busiest tick visits about a third of the tree's
    # 121 nodes, whatever the memory holds (a per-candidate node or loop would show here)
    assert 20 <= max(many) <= 45 and 20 <= max(few) <= 45
    assert abs(sum(many) / len(many) - sum(few) / len(few)) < 5


def test_verified_gate_view_dominance_uses_the_windows_look_alike_frames():
    # episode counts against the candidate (m+ 4 <= m- 6), this view's window for it (3 > 1)
    args = dict(h=3, d_best=0.1, kappa=0.8, m_plus=4, m_minus=6, eta_bar=0.3, r_stop=0.28,
                tau_conf=0.3, m_obs=3, tau_itm=0.12)
    assert fsec.verified_gate(**args).failing == ("dominance",)
    assert fsec.verified_gate(**args, window_minus=1).passed
    assert fsec.verified_gate(**args, window_minus=3).failing == ("dominance",)


def test_window_counts_look_alike_frames_and_restarts():
    mem = _memory_with_candidate()
    mem.reset_window(0)
    mem.update(np.array([[2.0, 0.0]]), np.array([False]), np.array([0.8]), np.array([0.3]), 10)
    mem.update(np.array([[2.0, 0.0]]), np.array([False]), np.array([0.8]), np.array([0.3]), 11)
    assert mem.window_negatives(0) == 2
    mem.reset_window(0)
    assert mem.window_negatives(0) == 0


def test_verified_gate_leaf_view_dominance_param():
    mem = _memory_with_candidate(frames=3)
    for t in range(4, 10):                             # look-alike frames before this view
        mem.update(np.array([[2.0, 0.0]]), np.array([False]), np.array([0.8]), np.array([0.3]), t)
    mem.reset_window(0)
    for t in (10, 11):                                 # m+ 5 <= m- 6; this view: 2 > 0
        mem.update(np.array([[2.0, 0.0]]), np.array([True]), np.array([0.8]), np.array([0.4]), t)
    store = {"/memory/pcm": mem, "/exec/active": 0, "/exec/pursuit": Pursuit(candidate=0, d_now=0.2, d_best=0.2)}
    ct = _tick("version: 1\nname: t\nroot: {VerifiedGate: {dominance: view}}\n", dict(store))
    assert ct.root.status == Status.SUCCESS
    ct = _tick("version: 1\nname: t\nroot: {VerifiedGate: {dominance: episode}}\n", dict(store))
    assert ct.root.status == Status.FAILURE and ct.root.failing == ("dominance",)


@pytest.mark.parametrize("iota, status", [(0.05, Status.SUCCESS), (0.3, Status.FAILURE)])
def test_itm_history_below(iota, status):
    mem = _memory_with_candidate()
    mem.iota_bar[0] = iota
    ct = _tick("version: 1\nname: t\nroot: {ItmHistoryBelow: {tau_itm: 0.12}}\n",
               {"/memory/pcm": mem, "/exec/active": 0})
    assert ct.root.status == status
    ct = _tick("version: 1\nname: t\nroot: ItmHistoryBelow\n", {"/memory/pcm": mem, "/exec/active": -1})
    assert ct.root.status == Status.SUCCESS                # no candidate: nothing speaks for one


def test_face_candidate_counts_its_turns_afresh_at_every_viewpoint():
    # five LEFT face turns at one viewpoint, a step driving to the next (not holding), then
    # at the next viewpoint the candidate is to the left again: a whole half turn (6) of face
    # turns is allowed there. The count used to carry over the drive, so after one more turn
    # the planner's action went through and the agent drove off the viewpoint
    from behaviours.subgoals import MAX_FACE_TURNS

    mem = _memory_with_candidate()                          # candidate 0 at (2, 0)
    p = Pursuit(candidate=0, d_view=0.1)
    text = "version: 1\nname: t\nroot: {FaceCandidateAtDock: {r_hold: 0.28}}\n"
    store = {"/memory/pcm": mem, "/exec/active": 0, "/exec/pursuit": p, "/exec/state": "VERIFY",
             "/obs/pose": [0.0, 0.0, -math.pi / 2], "/plan/proposed_action": "FORWARD"}
    ct = _tick(text, store)                                 # facing south: mu is to the left
    bb = blackboard.storage()
    turns = [bb["/plan/proposed_action"]]
    for _ in range(4):
        bb["/plan/proposed_action"] = "FORWARD"
        ct.tree.tick()
        turns.append(bb["/plan/proposed_action"])
    assert turns == ["LEFT"] * 5
    p.d_view = 1.0                                          # driving to the next viewpoint
    bb["/plan/proposed_action"] = "FORWARD"
    ct.tree.tick()
    assert bb["/plan/proposed_action"] == "FORWARD"         # not holding: the planner drives
    p.d_view = 0.1                                          # there: mu to the left again
    turns = []
    for _ in range(MAX_FACE_TURNS):
        bb["/plan/proposed_action"] = "FORWARD"
        ct.tree.tick()
        turns.append(bb["/plan/proposed_action"])
    assert turns == ["LEFT"] * MAX_FACE_TURNS


# -- commitment needs ITM support ---------------------------------------------------------

def _two_candidates(itm_near=0.05, itm_far=0.3):
    """Candidate 0 at (2, 0), seen in 8 frames (top of pi) with ITM ``itm_near``; candidate 1
    at (-3, 0), seen in 3, ITM ``itm_far``."""
    mem = CandidateMemory()
    mem.update(np.array([[2.0, 0.0], [-3.0, 0.0]]), np.array([True, True]),
               np.array([0.9, 0.6]), np.array([itm_near, itm_far]), 0)
    for t in range(1, 8):
        xy, itm = ([[2.0, 0.0], [-3.0, 0.0]], [itm_near, itm_far]) if t < 3 else ([[2.0, 0.0]], [itm_near])
        mem.update(np.array(xy), np.ones(len(xy), bool), np.full(len(xy), 0.9), np.array(itm), t)
    return mem


def test_top_viable_skips_candidates_below_min_itm():
    mem = _two_candidates()
    assert mem.top_viable(5) == 0
    assert mem.top_viable(5, min_itm=0.12) == 1
    assert mem.top_viable(5, min_itm=0.5) == -1


def test_search_commits_only_to_a_candidate_with_itm_support():
    text = """
version: 1
name: t
root:
  selector:
    - sequence: [{TopCandidateStrongOrPersistent: {tau_itm: 0.12}}, {SelectTopCandidate: {tau_itm: 0.12}},
                 {transition: {to: SUSPECT, reason: strong_top}}]
    - Success
"""
    _tick(text, {"/memory/pcm": _two_candidates(), "/obs/step": 5})
    assert blackboard.storage()["/exec/state"] == "SUSPECT" and blackboard.storage()["/exec/active"] == 1
    _tick(text, {"/memory/pcm": _two_candidates(itm_far=0.1), "/obs/step": 5})
    assert blackboard.storage()["/exec/state"] == "SEARCH"        # neither has ITM support
    _tick(text.replace("tau_itm: 0.12", "tau_itm: 0.0"), {"/memory/pcm": _two_candidates(itm_far=0.1), "/obs/step": 5})
    assert blackboard.storage()["/exec/active"] == 0              # 0: the paper's rule, any


def test_failover_switch_only_to_a_candidate_with_itm_support():
    text = "version: 1\nname: t\nroot: {SwitchToBestUnfrozen: {tau_itm: 0.12}}\n"
    ct = _tick(text, {"/memory/pcm": _two_candidates(itm_far=0.1), "/exec/active": 1, "/obs/step": 5})
    assert ct.root.status == Status.FAILURE and blackboard.storage()["/exec/active"] == 1
    ct = _tick(text, {"/memory/pcm": _two_candidates(itm_near=0.3), "/exec/active": 1, "/obs/step": 5})
    assert ct.root.status == Status.SUCCESS and blackboard.storage()["/exec/active"] == 0


def test_greedy_pcm_selects_only_candidates_with_itm_support():
    text = "version: 1\nname: t\nroot: {GreedySelectCandidate: {tau_itm: 0.12}}\n"
    _tick(text, {"/memory/pcm": _two_candidates(), "/obs/step": 5})
    assert blackboard.storage()["/exec/active"] == 1
    _tick("version: 1\nname: t\nroot: GreedySelectCandidate\n", {"/memory/pcm": _two_candidates(), "/obs/step": 5})
    assert blackboard.storage()["/exec/active"] == 0


# -- the last resort ----------------------------------------------------------------------

def test_last_resort_predicates_by_hand():
    has_dock = np.array([True, True, False, True, True, True])
    visited = np.array([True, True, True, True, True, False])
    m_plus = np.array([5, 2, 9, 4, 3, 9])
    iota = np.array([0.30, 0.40, 0.50, 0.10, 0.35, 0.60])
    mask = fsec.last_resort_mask(has_dock, visited, m_plus, iota, m_obs=3, tau_itm=0.12)
    # out: 2 frames, no dock, ITM 0.10, never been beside it
    assert mask.tolist() == [True, False, False, False, True, False]
    assert fsec.best_last_resort(iota, mask) == 4                # the highest ITM history
    assert fsec.best_last_resort(iota, np.zeros(6, bool)) == -1
    assert fsec.return_steps(2.0, 0.25, 1.5, 20) == pytest.approx(32.0)   # 20 + 1.5 * 8
    assert fsec.last_resort_due(32, 2.0, 0.25, 1.5, 20)
    assert not fsec.last_resort_due(33, 2.0, 0.25, 1.5, 20)
    assert not fsec.last_resort_due(0, math.inf, 0.25, 1.5, 20)  # an unreachable point: never


LAST_RESORT = """
version: 1
name: t
root:
  selector:
    - sequence: [{LastResortDue: {m_obs: 3, tau_itm: 0.12, turn_factor: 1.5, margin: 20}},
                 {SelectLastResort: {m_obs: 3, tau_itm: 0.12}},
                 {transition: {to: FINAL_APPROACH, reason: last_resort}}]
    - Success
"""


def _last_resort_store(step):
    mem = _two_candidates(itm_near=0.35, itm_far=0.2)
    mem.set_dock(0, np.array([1.4, 0.0]))       # 1.4 m from the agent: 20 + 1.5 * 5.6 = 28.4 steps
    mem.set_dock(1, np.array([-2.4, 0.0]))
    mem.f[0] = 1                                # failed by VERIFY: still the best hypothesis
    mem.last_visit[:] = 100                     # the agent has been beside both
    h = Harness(Script(start=(0.0, 0.0, 0.0)))
    h.reset()
    return {"/memory/pcm": mem, "/obs/step": step, "/episode/max_steps": 300, "/episode/stack": h,
            "/map/nav": h.nav(), "/exec/active": -1}


def test_last_resort_returns_to_the_best_hypothesis_when_the_budget_runs_low():
    _tick(LAST_RESORT, _last_resort_store(step=270))             # 30 steps left: not yet
    assert blackboard.storage()["/exec/state"] == "SEARCH"
    _tick(LAST_RESORT, _last_resort_store(step=272))             # 28 steps left: due
    store = blackboard.storage()
    assert store["/exec/state"] == "FINAL_APPROACH" and store["/exec/transitions"][-1]["reason"] == "last_resort"
    assert store["/exec/active"] == 0 and store["/exec/last_resort"] == 0


def test_last_resort_active_holds_off_the_dock_timeout():
    text = """
version: 1
name: t
root:
  selector:
    - LastResortActive
    - sequence: [{StateTimeout: {steps: 20}}, {transition: {to: FAILOVER, reason: dock_timeout}}]
    - Success
"""
    for last_resort, state in ((0, "FINAL_APPROACH"), (-1, "FAILOVER")):
        _tick(text, {"/exec/state": "FINAL_APPROACH", "/exec/entered_step": 0, "/obs/step": 60,
                     "/exec/active": 0, "/exec/last_resort": last_resort})
        assert blackboard.storage()["/exec/state"] == state
