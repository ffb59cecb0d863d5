"""Persistent Candidate Memory (Sec. 3.3): each equation against values computed by hand."""

import numpy as np
import pytest

from consistnav_bt.algo.memory import (CandidateMemory, PCMConfig, belief_update, confidence_tier,
                                       consistency_score, failure_penalty, negative_update,
                                       observations, position_update)
from consistnav_bt.interfaces import Detection

W = dict(w_c=0.35, w_r=0.25, w_o=0.20, w_iota=0.20, w_f=0.50)


def obs(mem, t, *rows):
    """rows: (x, y, is_target, score, itm)"""
    a = np.array([[r[0], r[1]] for r in rows], float)
    return mem.update(a, np.array([r[2] for r in rows]), np.array([r[3] for r in rows], float),
                      np.array([r[4] for r in rows], float), t)


# -- eq. (position_update) ---------------------------------------------------------------

def test_position_update_is_the_ema_with_lambda():
    np.testing.assert_allclose(position_update(np.array([0.0, 0.0]), np.array([1.0, 2.0]), 0.3), [0.3, 0.6])
    np.testing.assert_allclose(position_update(np.array([1.0, 1.0]), np.array([2.0, 3.0]), 0.3), [1.3, 1.6])


# -- eq. (belief_update) -----------------------------------------------------------------

def test_belief_update_target_raises_by_alpha_y():
    assert belief_update(0.2, 1.0, 0.35) == pytest.approx(0.55)
    assert belief_update(0.2, 0.5, 0.35) == pytest.approx(0.2 + 0.175 - 0.12 * 0.35 * 0.5)


def test_belief_update_non_target_lowers_by_0_12_alpha():
    assert belief_update(0.2, 0.0, 0.35) == pytest.approx(0.158)


def test_belief_update_is_capped_at_one_and_floored_at_zero():
    assert belief_update(0.9, 1.0, 0.35) == 1.0
    assert belief_update(0.01, 0.0, 0.35) == 0.0


def test_negative_evidence_grows_by_beta_z():
    assert negative_update(0.0, 1.0, 0.5) == 0.5
    assert negative_update(0.5, 0.5, 0.5) == 0.75
    assert failure_penalty(np.array([0.5, 1.5]))[1] == 1.0


# -- eq. (consistency) -------------------------------------------------------------------

def test_consistency_by_hand():
    # 0.35*0.5 + 0.25*3/4 + 0.2*min(1, 3/6) + 0.2*0.4 - 0.5*0 = 0.5425
    s = consistency_score(0.5, 3.0, 1.0, 0.4, 0.0, **W)
    assert s == pytest.approx(0.5425, abs=1e-6)
    assert consistency_score(0.5, 3.0, 1.0, 0.4, 0.5, **W) == pytest.approx(0.2925, abs=1e-6)


def test_consistency_is_clipped_to_unit_interval():
    assert consistency_score(0.0, 0.0, 0.0, 0.0, 1.0, **W) == 0.0
    assert consistency_score(1.0, 12.0, 0.0, 1.0, 0.0, w_c=1, w_r=1, w_o=1, w_iota=1, w_f=0) == 1.0


def test_consistency_support_saturates_at_six_frames():
    a = consistency_score(0.0, 6.0, 0.0, 0.0, 0.0, w_c=0, w_r=0, w_o=1.0, w_iota=0, w_f=0)
    b = consistency_score(0.0, 60.0, 0.0, 0.0, 0.0, w_c=0, w_r=0, w_o=1.0, w_iota=0, w_f=0)
    assert a == b == 1.0


# -- tiers -------------------------------------------------------------------------------

def test_confidence_tiers_low_medium_high():
    assert list(confidence_tier(np.array([0.0, 0.39, 0.4, 0.69, 0.7, 1.0]))) == [0, 0, 1, 1, 2, 2]


# -- association and the update ----------------------------------------------------------

def test_first_target_observation_founds_a_candidate_with_hand_values():
    mem = CandidateMemory()
    r = obs(mem, 0, (1.0, 2.0, True, 0.8, 0.3))
    assert len(mem) == 1 and r.created[0] and r.assigned[0] == 0
    assert mem.c_hat[0] == pytest.approx(0.35 * 0.8 - 0.12 * 0.35 * 0.2)          # 0.2716
    assert mem.m_plus[0] == 1 and mem.iota_bar[0] == pytest.approx(0.3)
    # s = 0.35*0.2716 + 0.25*1 + 0.2/6 + 0.2*0.3
    assert mem.s[0] == pytest.approx(0.35 * 0.2716 + 0.25 + 0.2 / 6 + 0.06, abs=1e-6)
    assert mem.first_seen[0] == 0 and mem.last_update[0] == 0


def test_merge_smooths_position_raises_belief_and_averages_itm():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 2.0, True, 0.8, 0.3))
    r = obs(mem, 1, (1.5, 2.0, True, 0.6, 0.5))
    assert not r.created[0] and r.assigned[0] == 0 and r.distance[0] == pytest.approx(0.5)
    np.testing.assert_allclose(mem.mu[0], [1.15, 2.0])
    assert mem.c_hat[0] == pytest.approx(0.2716 + 0.35 * 0.6 - 0.042 * 0.4)        # 0.4648
    assert mem.iota_bar[0] == pytest.approx(0.4) and mem.m_plus[0] == 2
    assert mem.tiers()[0] == 1                                                     # medium


def test_non_target_observation_counts_against_the_nearest_candidate():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 2.0, True, 0.8, 0.3))
    c0 = float(mem.c_hat[0])
    r = obs(mem, 1, (1.2, 2.1, False, 0.7, 0.1))
    assert r.assigned[0] == 0 and mem.m_minus[0] == 1
    assert mem.c_hat[0] == pytest.approx(c0 - 0.12 * 0.35)
    np.testing.assert_allclose(mem.mu[0], [1.0, 2.0])                              # not moved


def test_non_target_far_from_every_candidate_is_dropped():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 2.0, True, 0.8, 0.3))
    r = obs(mem, 1, (-5.0, -5.0, False, 0.9, 0.1))
    assert r.assigned[0] == -1 and len(mem) == 1 and mem.m_minus[0] == 0


def test_observation_beyond_merge_radius_founds_a_new_candidate():
    mem = CandidateMemory(PCMConfig(merge_radius=0.5))
    obs(mem, 0, (0.0, 0.0, True, 0.8, 0.3))
    r = obs(mem, 1, (0.51, 0.0, True, 0.8, 0.3))
    assert r.created[0] and len(mem) == 2
    r = obs(mem, 2, (0.0, 0.49, True, 0.8, 0.3))
    assert r.assigned[0] == 0 and not r.created[0]


def test_nearest_candidate_wins():
    mem = CandidateMemory(PCMConfig(merge_radius=1.0))
    obs(mem, 0, (0.0, 0.0, True, 0.8, 0.3), (1.5, 0.0, True, 0.8, 0.3))
    r = obs(mem, 1, (1.0, 0.0, True, 0.8, 0.3))
    assert r.assigned[0] == 1


def test_counts_move_once_per_candidate_per_step():
    mem = CandidateMemory()
    r = obs(mem, 0, (0.0, 0.0, True, 0.5, 0.2), (0.1, 0.0, True, 0.9, 0.6))
    assert len(mem) == 1 and mem.m_plus[0] == 1
    # the highest score is folded first: it founded the candidate, the other only smooths
    assert mem.c_hat[0] == pytest.approx(0.35 * 0.9 - 0.042 * 0.1)
    assert r.created.sum() == 1


def test_below_min_score_is_ignored():
    mem = CandidateMemory(PCMConfig(min_score=0.3))
    r = obs(mem, 0, (0.0, 0.0, True, 0.2, 0.2))
    assert len(mem) == 0 and r.assigned[0] == -1


def test_capacity_grows_past_ten_thousand():
    mem = CandidateMemory(capacity=8)
    rng = np.random.default_rng(0)
    for t in range(101):
        xy = np.stack([np.arange(100) * 2.0, np.full(100, t * 2.0)], axis=1)
        mem.update(xy, np.ones(100, bool), rng.uniform(0.3, 0.9, 100), np.full(100, 0.3), t)
    assert len(mem) == 10100 and mem.capacity >= 10100
    assert mem.mu.shape == (10100, 2) and mem.c_hat.shape == (10100,)
    # ids follow founding order (highest score first within a step); positions are kept
    got = {(float(x), float(y)) for x, y in mem.mu}
    assert (100.0, 2.0) in got and (198.0, 200.0) in got and len(got) == 10100


# -- priority, viability, failure ----------------------------------------------------------

def test_priority_by_hand_and_its_stale_penalty():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 2.0, True, 0.8, 0.3))
    c, s = 0.2716, float(mem.s[0])
    expected = 0.35 * c + 0.35 * s + 0.15 / 6 + 0.15 * 0.3
    assert mem.pi[0] == pytest.approx(expected, abs=1e-9)
    assert mem.priority(60)[0] == pytest.approx(expected)
    assert mem.priority(61)[0] == pytest.approx(expected - 0.2)


def test_visited_without_support_is_penalised():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 0.0, True, 0.8, 0.3))
    base = float(mem.priority(5)[0])
    mem.observe_agent(np.array([1.5, 0.0, 0.0]), 5)            # visit within grace: no penalty
    assert mem.priority(5)[0] == pytest.approx(base)
    mem.observe_agent(np.array([1.5, 0.0, 0.0]), 20)           # visited, nothing seen since
    assert mem.priority(20)[0] == pytest.approx(base - 0.25)


def test_viable_set_checks_each_condition():
    mem = CandidateMemory()
    for k in range(5):
        obs(mem, 0, (10.0 * k, 0.0, True, 0.8, 0.5))
    for t in (1, 2):
        obs(mem, t, *[(10.0 * k, 0.0, True, 0.8, 0.5) for k in range(5)])
    assert mem.viable(3).all()
    d = mem._data
    d["f"][0] = 1                       # failed
    d["u"][1] = 10                      # cooling down until step 10
    d["m_minus"][2] = 3                 # m- >= m+
    d["c_hat"][3] = 0.1                 # below tau_c
    d["s"][4] = 0.41                    # below tau_cons (set after refresh)
    assert list(mem.viable(3)) == [False, False, False, False, False]
    assert mem.viable(10)[1]            # cooldown over
    assert not mem.is_viable(4, 3) and mem.is_viable(1, 10)


def test_mark_failed_raises_n_freezes_and_decays():
    mem = CandidateMemory()
    for t in range(3):
        obs(mem, t, (1.0, 1.0, True, 0.8, 0.5))
    c, s = float(mem.c_hat[0]), float(mem.s[0])
    region = mem.mark_failed(0, 3)
    np.testing.assert_allclose(region, [1.0, 1.0])
    assert mem.n[0] == 0.5 and mem.fail_count[0] == 1 and mem.f[0] == 1 and mem.u[0] == 43
    assert mem.c_hat[0] == pytest.approx(0.5 * c)
    assert mem.s[0] == pytest.approx(s - 0.35 * 0.5 * c - 0.5 * 0.5, abs=1e-6)
    assert not mem.viable(3)[0] and mem.top_viable(3) == -1


def test_failed_candidate_recovers_after_cooldown_with_new_support_until_max_failures():
    mem = CandidateMemory(PCMConfig(cooldown=5, max_failures=2))
    for t in range(4):
        obs(mem, t, (1.0, 1.0, True, 0.9, 0.6))
    mem.mark_failed(0, 4)
    obs(mem, 6, (1.0, 1.0, True, 0.9, 0.6))            # before u = 9: stays frozen
    assert mem.f[0] == 1
    obs(mem, 9, (1.0, 1.0, True, 0.9, 0.6))            # after the cooldown, new support
    assert mem.f[0] == 0
    mem.mark_failed(0, 10)
    obs(mem, 20, (1.0, 1.0, True, 0.9, 0.6))
    assert mem.f[0] == 1                                # two failures: frozen for good


def test_revisit_picks_where_the_target_was_seen_that_may_still_come_back():
    mem = CandidateMemory(PCMConfig(cooldown=5, max_failures=2))
    rows = ((1.0, 1.0, True, 0.9, 0.5), (5.0, 5.0, True, 0.5, 0.2), (-5.0, 0.0, True, 0.4, 0.1))
    obs(mem, 0, *rows)
    assert mem.revisit(1, after=50) == -1                # seen once each: hallucinations, maybe
    obs(mem, 1, *rows)
    assert list(np.argsort(-mem.pi)) == [0, 1, 2]
    assert mem.revisit(2, after=50) == 0                 # highest pi, never visited
    mem.mark_failed(0, 2)                                # 0 cools down until u = 7
    assert mem.revisit(3, after=50, exclude=1) == 2
    mem.observe_agent(np.array([5.0, 4.8]), 4)           # the agent went to 1 and 2
    mem.observe_agent(np.array([-5.0, 0.2]), 5)
    assert mem.revisit(6, after=50) == -1                # 0 still cooling down
    assert mem.revisit(7, after=50) == 0                 # then it may come back (ranked by pi,
    assert mem.revisit(56, after=50) == 1                # below the unfailed ones)
    mem.mark_failed(0, 60)                               # failed for good (max_failures)
    assert mem.revisit(200, after=50, exclude=1) == 2
    assert mem.revisitable(200, after=50).tolist() == [False, True, True]
    assert CandidateMemory().revisit(0, after=50) == -1


def test_penalize_is_a_partial_failure():
    mem = CandidateMemory()
    obs(mem, 0, (1.0, 1.0, True, 0.8, 0.5))
    c = float(mem.c_hat[0])
    mem.penalize(0, 0.5, 1)
    assert mem.n[0] == 0.25 and mem.f[0] == 0
    assert mem.c_hat[0] == pytest.approx(c * 0.75)


def test_top_viable_ranked_and_exclude():
    mem = CandidateMemory()
    obs(mem, 0, (5.0, 0.0, True, 0.8, 0.3), (0.0, 0.0, True, 0.9, 0.6))
    # founded highest score first: (0, 0) is candidate 0
    np.testing.assert_allclose(mem.mu[0], [0.0, 0.0])
    assert mem.top_viable(0) == 0 and mem.top_viable(0, exclude=0) == 1
    assert list(mem.ranked(0)) == [0, 1]
    obs(mem, 1, (9.0, 0.0, True, 0.6, 0.3))        # one frame at 0.6: s < tau_cons
    assert 2 not in mem.ranked(1) and 2 in mem.ranked(1, viable_only=False)


def test_top_viable_without_the_dominance_term_ranks_a_mislabelled_candidate():
    mem = CandidateMemory()
    for t in range(4):
        obs(mem, t, (0.0, 0.0, True, 0.9, 0.4))
    d = mem._data
    d["m_minus"][0] = 6                            # look-alike frames outnumber the 4 target frames
    assert not mem.viable(4)[0] and mem.top_viable(4) == -1
    assert mem.viable(4, dominance=False)[0] and mem.top_viable(4, dominance=False) == 0
    assert mem.top_viable(4, dominance=False, min_itm=0.5) == -1      # the ITM rule still holds
    mem.mark_failed(0, 4)
    assert mem.top_viable(4, dominance=False) == -1                   # and so do f and u


def test_verification_window():
    mem = CandidateMemory()
    obs(mem, 0, (0.0, 0.0, True, 0.9, 0.6))
    mem.reset_window(0)
    assert mem.window(0) == (0, 0.0, 0.0)
    obs(mem, 1, (0.0, 0.0, True, 0.5, 0.2))
    obs(mem, 2, (0.0, 0.0, True, 0.7, 0.4))
    h, kappa, eta = mem.window(0)
    assert (h, kappa) == (2, 0.7) and eta == pytest.approx(0.3)


def test_snapshot_is_a_small_table_by_priority():
    mem = CandidateMemory()
    obs(mem, 0, *[(3.0 * k, 0.0, True, 0.2 + 0.1 * k, 0.3) for k in range(8)])
    snap = mem.snapshot(k=3)
    assert snap["size"] == 8 and len(snap["rows"]) == 3
    xs = [row[snap["columns"].index("x")] for row in snap["rows"]]
    assert xs == [21.0, 18.0, 15.0]              # the three highest scores
    assert CandidateMemory().snapshot() == {"size": 0, "columns": snap["columns"], "rows": []}


def test_observations_from_detections():
    dets = [Detection("sofa", 0.8, (0, 0, 1, 1), itm=0.3, position=np.array([1.0, 2.0])),
            Detection("armchair", 0.5, (0, 0, 1, 1), itm=0.1, position=np.array([3.0, 2.0])),
            Detection("sofa", 0.9, (0, 0, 1, 1), itm=0.3, position=None)]
    pos, tgt, sc, itm = observations(dets, "sofa")
    assert pos.shape == (2, 2) and list(tgt) == [True, False] and list(sc) == [0.8, 0.5]


def test_observations_keep_only_the_targets_lookalike_group():
    # evidence about a chair hypothesis comes from "chair" only (chair has no look-alikes); a
    # table, a sofa or a cabinet beside it says nothing about it. For a sofa, the other
    # members of its group (bed, armchair, bench) count against it; a table never does.
    dets = [Detection(c, 0.8, (0, 0, 1, 1), itm=0.2, position=np.array([float(k), 0.0]))
            for k, c in enumerate(("chair", "table", "sofa", "bed", "cabinet", "armchair"))]
    pos, tgt, _, _ = observations(dets, "chair")
    assert pos[:, 0].tolist() == [0.0] and tgt.tolist() == [True]
    pos, tgt, _, _ = observations(dets, "sofa")
    assert pos[:, 0].tolist() == [2.0, 3.0, 5.0] and tgt.tolist() == [True, False, False]
    assert len(observations(dets, "toilet")[0]) == 0
