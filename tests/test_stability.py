"""SAAC (Sec. 3.5): eq. (subgoal), the spin budget, stall detection, bounded recovery and the
verified stop check, by hand and as leaves in inline trees."""

import math

import numpy as np
import pytest

from consistnav_bt.algo import stability as st
from consistnav_bt.algo import states
from consistnav_bt.algo.executive import Pursuit
from consistnav_bt.algo.memory import CandidateMemory
from consistnav_bt.engine import blackboard
from consistnav_bt.stack.harness import EuclideanNav, Harness, Script
from consistnav_bt.tree import compile_text

OPEN = EuclideanNav(np.zeros(2), [], (-50, -50, 50, 50))


# -- eq. (subgoal) ------------------------------------------------------------------------

def test_subgoal_costs_by_hand():
    pts = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 0.0]])
    mu = np.zeros(2)
    # d(gamma, mu) = 1, 2, 3; point 0 visited (+lambda_v = 1.5), point 1 failed (+lambda_f = 4)
    cost = st.subgoal_costs(pts, mu, visited=[(1.0, 0.1)], failed=[(0.0, 2.0)], lambda_v=1.5,
                            lambda_f=4.0, region_radius=0.3)
    np.testing.assert_allclose(cost, [2.5, 6.0, 3.0])
    assert st.choose_subgoal(pts, mu, [(1.0, 0.1)], [(0.0, 2.0)], 1.5, 4.0, 0.3) == 0
    assert st.choose_subgoal(pts, mu, [(1.0, 0.1)], [(0.0, 2.0)], 2.5, 4.0, 0.3) == 2


def test_subgoal_agent_term_and_unreachable_points():
    pts = np.array([[1.0, 0.0], [-1.0, 0.0]])
    cost = st.subgoal_costs(pts, np.zeros(2), [], [], 1.0, 1.0, 0.3,
                            agent_d=np.array([4.0, np.inf]), w_agent=0.1)
    assert cost[0] == pytest.approx(1.4) and math.isinf(cost[1])
    assert st.choose_subgoal(pts[1:], np.zeros(2), [], [], 1, 1, 0.3, agent_d=np.array([np.inf])) == -1
    assert st.choose_subgoal(np.zeros((0, 2)), np.zeros(2), [], [], 1, 1, 0.3) == -1


def test_docking_point_on_the_ring_and_widening():
    d = st.docking_point(OPEN, np.array([3.0, 0.0]), 0.5, 0.85, [], [], 1.0, 2.0, 0.4)
    r = np.hypot(d[0] - 3.0, d[1])
    assert 0.5 - 1e-9 <= r <= 0.85 + 1e-9 and d[0] < 3.0
    # a 2.4 m wide object: no free point within 0.85 m of its centre, found on a wider ring
    nav = EuclideanNav(np.zeros(2), [(2.0, -1.2, 4.0, 1.2)], (-50, -50, 50, 50))
    d = st.docking_point(nav, np.array([3.0, 0.0]), 0.5, 0.85, [], [], 1.0, 2.0, 0.4)
    assert d is not None and nav.is_free(d)


def test_in_regions():
    m = st.in_regions(np.array([[0, 0], [1, 1]]), [(0.1, 0.0)], 0.2)
    assert list(m) == [True, False] and not st.in_regions(np.zeros((1, 2)), [], 1.0).any()


# -- anti-spin -----------------------------------------------------------------------------

def test_spin_step_counts_pure_turns_and_resets_on_translation():
    assert st.spin_step(0, 0.0, math.radians(30), 0.1) == 1
    assert st.spin_step(5, 0.05, math.radians(30), 0.1) == 6
    assert st.spin_step(5, 0.25, 0.0, 0.1) == 0
    assert st.spin_step(3, 0.0, 0.0, 0.1) == 3               # blocked FORWARD: unchanged


def test_spin_budget_from_poses():
    sb = st.SpinBudget()
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(4):
        sb.update(pose + [0, 0, k * math.radians(30)], 0.1)
    assert sb.b_spin == 3
    sb.update(np.array([0.25, 0.0, math.radians(90)]), 0.1)
    assert sb.b_spin == 0
    # wrap-around counts as a turn of 30 degrees, not 330
    sb2 = st.SpinBudget()
    sb2.update(np.array([0, 0, math.pi - 0.1]), 0.1)
    sb2.update(np.array([0, 0, -math.pi + 0.2]), 0.1)
    assert sb2.b_spin == 1


def test_suppress_turn_only_beyond_budget_and_only_turns():
    assert st.suppress_turn(6, "LEFT", 6) and st.suppress_turn(7, "RIGHT", 6)
    assert not st.suppress_turn(5, "LEFT", 6) and not st.suppress_turn(9, "FORWARD", 6)


def test_translation_escape_prefers_straight_ahead_with_margin():
    action, goal = st.translation_escape(np.array([0.0, 0.0, 0.0]), OPEN, 0.5)
    assert action == "FORWARD" and np.allclose(goal, [0.5, 0.0])
    nav = EuclideanNav(np.zeros(2), [(0.3, -5, 2.0, 5)], (-50, -50, 50, 50))   # wall ahead
    action, goal = st.translation_escape(np.array([0.0, 0.0, 0.0]), nav, 0.5)
    assert action in ("LEFT", "RIGHT") and np.hypot(*goal) == pytest.approx(0.5) and nav.is_free(goal)


def test_blank_look_is_a_frame_almost_without_valid_depth():
    from consistnav_bt.interfaces import CameraSpec
    cam = CameraSpec(width=32, height=24)                 # depth valid 0.5-5 m
    depth = np.full((24, 32), np.nan, np.float32)
    assert st.blank_look(depth, cam, 0.1)                 # nothing valid
    depth[:, :] = 0.3                                     # everything nearer than depth_min
    assert st.blank_look(depth, cam, 0.1)
    depth[:, 12:20] = 1.2                                 # a quarter of the frame valid beside a near part
    assert not st.blank_look(depth, cam, 0.1)
    depth[:, :] = 0.3
    depth[22:, :] = 1.5                                   # a twelfth of the rows valid
    assert not st.blank_look(depth, cam, 0.05) and st.blank_look(depth, cam, 0.1)
    depth[:, :] = 6.0                                     # beyond depth_max is not valid either
    assert st.blank_look(depth, cam, 0.1)


# -- stall ---------------------------------------------------------------------------------

def test_stall_tracker_counts_no_move_and_no_improvement():
    tr = st.StallTracker()
    pose = np.array([0.0, 0.0, 0.0])
    tr.update(pose, 3.0, 0.1, 0.1, 1, "APPROACH")
    for _ in range(5):
        nm, ni = tr.update(pose, 3.0, 0.1, 0.1, 1, "APPROACH")
    assert (nm, ni) == (5, 5)
    nm, ni = tr.update(pose + [0.25, 0, 0], 2.75, 0.1, 0.1, 1, "APPROACH")
    assert (nm, ni) == (0, 0)
    nm, ni = tr.update(pose, 2.7, 0.1, 0.1, 2, "APPROACH")       # new candidate: restart
    assert (nm, ni) == (0, 0)


def test_stalled_and_the_response_by_strength_and_proximity():
    assert st.stalled(12, 0, 12) and st.stalled(0, 12, 12) and not st.stalled(11, 11, 12)
    assert st.stall_response("APPROACH", 1.0, 1.2, strong=False, recovery_available=True) == "verify"
    assert st.stall_response("APPROACH", 3.0, 1.2, strong=True, recovery_available=True) == "recovery"
    assert st.stall_response("VERIFY", 1.0, 1.2, strong=True, recovery_available=True) == "recovery"
    assert st.stall_response("APPROACH", 3.0, 1.2, strong=True, recovery_available=False) == "failover"
    assert st.stall_response("SUSPECT", 3.0, 1.2, strong=False, recovery_available=True) == "failover"


def test_escape_subgoal_turns_away_from_the_stuck_heading():
    g = st.escape_subgoal(np.array([0.0, 0.0, 0.0]), OPEN, [], 1.0, 0.4)
    assert np.allclose(g, [-1.0, 0.0])
    g = st.escape_subgoal(np.array([0.0, 0.0, 0.0]), OPEN, [(-1.0, 0.0)], 1.0, 0.4)
    assert np.hypot(*g) == pytest.approx(1.0) and np.hypot(g[0] + 1.0, g[1]) > 0.4


def test_stop_outside_success_and_heading_reset():
    assert st.stop_outside_success("STOP", "VERIFY") and not st.stop_outside_success("STOP", "SUCCESS")
    assert not st.stop_outside_success("LEFT", "SEARCH")
    pose = np.array([0.0, 0.0, 0.0])
    assert st.turn_toward(pose, np.array([1.0, 1.0])) == "LEFT"
    assert st.turn_toward(pose, np.array([1.0, -1.0])) == "RIGHT"
    assert st.heading_error(pose, np.array([0.0, 1.0])) == pytest.approx(math.pi / 2)


# -- the guards as leaves ------------------------------------------------------------------

def _run_guard(text: str, store: dict, ticks: int = 1):
    ct = compile_text(f"version: 1\nname: t\nroot: {text}\n", check_state_graph=False)
    ct.tree.setup()
    blackboard.reset(store)
    for _ in range(ticks):
        ct.tree.tick()
    return blackboard.storage()


def test_verified_stop_intercepts_stop_outside_success():
    h = Harness(Script())
    h.reset()
    store = _run_guard("VerifiedStop", {"/plan/proposed_action": "STOP", "/obs/pose": np.zeros(3),
                                        "/episode/stack": h, "/plan/subgoal": np.array([2.0, 0.0])})
    assert store["/plan/proposed_action"] == "FORWARD"                   # replanned
    assert store["/guard/events"][0]["how"] == "recovery"
    store = _run_guard("VerifiedStop", {"/plan/proposed_action": "STOP", "/exec/state": "SUCCESS",
                                        "/obs/pose": np.zeros(3), "/episode/stack": h})
    assert store["/plan/proposed_action"] == "STOP" and "/guard/events" not in store


def test_verified_stop_heading_reset_towards_the_candidate():
    mem = CandidateMemory()
    mem.update(np.array([[0.0, 3.0]]), np.array([True]), np.array([0.8]), np.array([0.4]), 0)
    h = Harness(Script())
    h.reset()
    store = _run_guard("VerifiedStop", {"/plan/proposed_action": "STOP", "/exec/state": "VERIFY",
                                        "/exec/active": 0, "/memory/pcm": mem,
                                        "/obs/pose": np.zeros(3), "/episode/stack": h})
    assert store["/plan/proposed_action"] == "LEFT" and store["/guard/events"][0]["how"] == "heading_reset"


def test_stall_detector_sends_a_weak_far_candidate_to_failover():
    mem = CandidateMemory()
    for t in range(2):
        mem.update(np.array([[5.0, 0.0]]), np.array([True]), np.array([0.6]), np.array([0.3]), t)
    pursuit = Pursuit(candidate=0, d_now=4.5, d_best=4.5)
    store = _run_guard("{StallDetector: {k_s: 3}}",
                       {"/exec/state": "APPROACH", "/exec/active": 0, "/obs/pose": np.zeros(3),
                        "/exec/pursuit": pursuit, "/memory/pcm": mem, "/obs/step": 10}, ticks=4)
    assert store["/exec/state"] == "FAILOVER" and store["/exec/transitions"][-1]["reason"] == "stall"
    assert mem.f[0] == 1 and store["/exec/failed_regions"] == [(5.0, 0.0)]


def test_stall_detector_close_in_approach_means_verify():
    mem = CandidateMemory()
    mem.update(np.array([[1.5, 0.0]]), np.array([True]), np.array([0.8]), np.array([0.3]), 0)
    store = _run_guard("{StallDetector: {k_s: 3, close_radius: 1.2}}",
                       {"/exec/state": "APPROACH", "/exec/active": 0, "/obs/pose": np.zeros(3),
                        "/exec/pursuit": Pursuit(candidate=0, d_now=1.0, d_best=1.0),
                        "/memory/pcm": mem, "/obs/step": 10}, ticks=4)
    assert store["/exec/state"] == "VERIFY"


def test_bounded_recovery_escapes_within_budget_then_fails_over():
    mem = CandidateMemory()
    for t in range(4):
        mem.update(np.array([[5.0, 0.0]]), np.array([True]), np.array([0.9]), np.array([0.5]), t)
    h = Harness(Script(hidden=[(-5, -5, 5, 5)]))       # nothing can move: no escape succeeds
    h.reset()
    from consistnav_bt.algo.stability import RecoveryState
    rec = RecoveryState(requested="stall")
    store = _run_guard("{BoundedRecovery: {b_r: 5}}",
                       {"/exec/state": "APPROACH", "/exec/active": 0, "/obs/pose": np.zeros(3),
                        "/exec/pursuit": Pursuit(candidate=0, d_now=4.5, d_best=4.5),
                        "/memory/pcm": mem, "/obs/step": 10, "/guard/recovery": rec,
                        "/episode/stack": h}, ticks=7)
    assert rec.episodes and rec.episodes[0]["outcome"] == "exhausted" and rec.episodes[0]["steps"] == 5
    assert store["/exec/state"] == "FAILOVER" and mem.f[0] == 1
    assert mem.n[0] == pytest.approx(0.25 + 0.5)         # partial failure at start, then failure
    assert store["/exec/failed_regions"][0] == (0.0, 0.0)  # the stuck position


def test_anti_spin_leaf_turns_the_seventh_turn_into_forward():
    h = Harness(Script())
    h.reset()
    ct = compile_text("version: 1\nname: t\nroot: {AntiSpin: {b_spin: 6}}\n", check_state_graph=False)
    ct.tree.setup()
    blackboard.reset({"/episode/stack": h})
    store = blackboard.storage()
    out = []
    for k in range(7):
        store["/obs/pose"] = np.array([0.0, 0.0, k * math.radians(30)])
        store["/obs/step"] = k
        store["/plan/proposed_action"] = "LEFT"
        ct.tree.tick()
        out.append(store["/plan/proposed_action"])
    # six turns were executed (poses at 0, 30, ..., 180 degrees): the seventh is suppressed
    assert out[:6] == ["LEFT"] * 6 and out[6] == "FORWARD"
    assert store["/exec/state"] == states.SEARCH         # the guard never touches the state


def test_docking_point_stays_on_the_side_the_candidate_was_seen_from():
    # a TV against a wall (x 0.15-0.25), seen from the west; the agent has come round the
    # wall's end to the east side, where the ring round mu is free and nearer to it
    from consistnav_bt.algo.stability import docking_point, side_penalty
    from consistnav_bt.stack.harness import EuclideanNav

    nav = EuclideanNav(np.array([1.5, 0.0]), [(0.15, -3.0, 0.25, 3.0)], (-10.0, -10.0, 10.0, 10.0))
    mu = np.array([0.0, 0.0])
    east = docking_point(nav, mu, 0.5, 0.85, [], [], 1.0, 2.0, 0.4, w_agent=0.1)
    assert east[0] > 0.25                                   # eq. (subgoal) alone: behind the wall
    west = docking_point(nav, mu, 0.5, 0.85, [], [], 1.0, 2.0, 0.4, w_agent=0.1,
                         seen_dir=np.array([-1.0, 0.0]), lambda_side=2.0)
    assert west[0] < 0.0
    assert list(side_penalty(np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]]), mu,
                             np.array([-1.0, 0.0]), 2.0)) == [2.0, 0.0, 0.0]


def test_memory_records_the_direction_a_candidate_was_seen_from():
    from consistnav_bt.algo.memory import CandidateMemory, PCMConfig

    mem = CandidateMemory(PCMConfig())
    for t, observer in enumerate(([-3.0, 0.0], [-2.0, 0.5], [-2.5, -0.5])):
        mem.update(np.array([[0.0, 0.0]]), np.array([True]), np.array([0.8]), np.array([0.3]), t,
                   observer_xy=np.array(observer))
    direction, strength = mem.seen_from(0)
    assert direction[0] < -0.9 and strength > 0.9
    mem.update(np.array([[0.0, 0.0]]), np.array([True]), np.array([0.8]), np.array([0.3]), 3)  # no observer
    assert mem.seen_from(0)[1] < 1.0                        # a frame without one dilutes it


def test_verify_viewpoint_is_never_behind_a_wall():
    # a sofa against a wall (x 0.35-0.45, open only at y > 4.5): its other side is the next
    # room, a 9 m drive; VERIFY looked from there for 60 steps before max_path (val's
    # apartment-0113-e03)
    from consistnav_bt.algo.stability import view_point
    from consistnav_bt.stack.mapping.occupancy import OccupancyMap, Window
    from consistnav_bt.stack.planning.geodesic import GeodesicNav, GeodesicPlanner

    occ = OccupancyMap(size_m=12.0)
    occ.ensure_frame(np.zeros(3))
    occ.explored[:] = True
    occ.explored_window = Window(0, occ.shape[0], 0, occ.shape[1])
    a, b = occ.frame.to_cell(np.array([0.35, -6.0])), occ.frame.to_cell(np.array([0.45, 4.5]))
    occ.evidence[a[0]:b[0] + 1, a[1]:b[1] + 1] = 5
    pl = GeodesicPlanner(occ)
    pl.mark_dirty(Window(0, occ.shape[0], 0, occ.shape[1]))
    nav = GeodesicNav(pl, np.array([-0.6, 0.0]))          # at the docking point, west of mu
    mu = np.array([0.1, 0.0])
    args = (nav, mu, 0.9, 1.3, [math.pi], math.radians(90.0), [], 2.0, 0.4)
    far = view_point(*args)
    assert far is not None and far[0][0] > 0.45 and nav.distance(far[0]) > 6.0   # the next room
    assert view_point(*args, max_path=3.0) is None       # no other side: the view is over


def test_keep_frontier_holds_the_current_frontier_until_reached_or_beaten():
    """keep_frontier: the current frontier is kept against a slightly better one, given up
    once reached, once gone, or once beaten by more than the hysteresis."""
    from consistnav_bt.algo.stability import keep_frontier

    wps, score = np.array([[0.0, 0.0], [4.0, 0.0]]), np.array([0.50, 0.52])
    far = np.array([2.0, 2.0])
    assert keep_frontier(wps, score, None, far, 0.75, 0.5, 0.05) == 1
    assert keep_frontier(wps, score, np.array([0.1, 0.0]), far, 0.75, 0.5, 0.05) == 0
    assert keep_frontier(wps, score, np.array([0.1, 0.0]), np.array([0.2, 0.0]), 0.75, 0.5, 0.05) == 1  # reached
    assert keep_frontier(wps, score, np.array([2.0, 0.0]), far, 0.75, 0.5, 0.05) == 1  # its frontier is gone
    assert keep_frontier(wps, np.array([0.50, 0.60]), np.array([0.1, 0.0]), far, 0.75, 0.5, 0.05) == 1  # beaten
