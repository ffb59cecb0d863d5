"""Episodes: deterministic sampling, view points that see the target, geodesic, success."""

import math

import numpy as np
import pytest

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim.episodes import EpisodeSpec, evaluate_stop, sample_episodes
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance
from consistnav_bt.sim.grid import NavGrid
from consistnav_bt.sim.spec import parse_spec
from consistnav_bt.sim.world import PyBulletWorld


def test_sampling_is_deterministic_and_seed_dependent():
    spec = generate(2)
    a = [e.to_dict() for e in sample_episodes(spec, 5, seed=11)]
    b = [e.to_dict() for e in sample_episodes(spec, 5, seed=11)]
    c = [e.to_dict() for e in sample_episodes(spec, 5, seed=12)]
    assert a == b and a != c
    assert EpisodeSpec.from_dict(a[0]).to_dict() == a[0]


def test_episode_fields_are_consistent():
    spec = generate(4)
    grid = NavGrid.from_spec(spec)
    eps = sample_episodes(spec, 8, seed=0)
    present = {o.category for o in spec.objects}
    assert {e.target for e in eps} <= present
    assert len({e.target for e in eps}) == min(8, len(present & {"chair", "bed", "plant", "toilet", "tv_monitor",
                                                                   "sofa"}))
    for e in eps:
        assert grid.is_free(e.start[:2]) and e.feasible
        assert e.target_instances == [o.instance_id for o in spec.objects if o.category == e.target]
        vp = e.view_points
        assert all(grid.is_free(p) for p in vp)
        fps = BoxSet([spec.object(i).footprint() for i in e.target_instances])
        assert (points_boxes_distance(vp, fps) <= 1.0 + 1e-9).all()
        # geodesic >= Euclidean to the nearest view point, and at least the minimum start distance
        euc = float(np.hypot(*(vp - np.asarray(e.start[:2])).T).min())
        assert e.geodesic >= euc - 0.02 and e.geodesic >= 1.0 - 0.05


def test_view_points_see_the_target():
    """Render from view points, facing the target: its instance id is in the segmentation."""
    spec = generate(6)
    eps = sample_episodes(spec, 6, seed=3)
    rng = np.random.default_rng(0)
    seen = total = 0
    with PyBulletWorld(spec, CameraSpec(width=80, height=60)) as world:
        for e in eps:
            for k in rng.choice(len(e.view_points), size=min(8, len(e.view_points)), replace=False):
                x, y = e.view_points[k]
                target = min((spec.object(i) for i in e.target_instances),
                             key=lambda o: math.hypot(o.center[0] - x, o.center[1] - y))
                th = math.atan2(target.center[1] - y, target.center[0] - x)
                _, _, seg = world.render((x, y, th))
                seen += bool(np.isin(seg, e.target_instances).any())
                total += 1
    assert total >= 40 and seen / total >= 0.95, (seen, total)


def test_walls_hide_the_target():
    spec = parse_spec("""
name: hidden
rooms:
  - {name: a, type: living_room, rect: [0, 0, 4, 4]}
  - {name: b, type: bathroom, rect: [4, 0, 8, 4]}
doors:
  - {at: [4, 3.4], width: 0.9}
objects:
  - {category: toilet, center: [4.5, 1.0], size: [0.42, 0.68, 0.78], yaw: 0}
""")
    e = sample_episodes(spec, 1, seed=0)[0]
    assert e.feasible and len(e.view_points)
    assert (e.view_points[:, 0] > 4.0).all()  # within 1 m but behind the wall: not a view point


def test_unreachable_target_is_flagged_infeasible():
    spec = parse_spec("""
name: closed
rooms:
  - {name: a, type: living_room, rect: [0, 0, 5, 4]}
  - {name: b, type: bathroom, rect: [5, 0, 7, 4]}
objects:
  - {category: toilet, center: [6, 2], size: [0.42, 0.68, 0.78], yaw: 0}
  - {category: sofa, center: [2.5, 3.5], yaw: -90}
""")
    eps = sample_episodes(spec, 2, seed=0, targets=["toilet"])
    assert eps and all(not e.feasible and math.isinf(e.geodesic) for e in eps)
    assert all(e.start[0] < 5 for e in eps)  # starts on the main free region
    assert sample_episodes(spec, 3, seed=0, targets=["bed"]) == []


def test_evaluate_stop():
    e = EpisodeSpec("e", "s", None, "chair", (0, 0, 0), np.array([[1.0, 1.0], [3.0, 1.0]]), 2.0, True, [1])
    assert evaluate_stop(e, (1.0, 1.0)) == (True, 0.0)
    ok, d = evaluate_stop(e, (3.0, 1.15))
    assert ok and d == pytest.approx(0.15)
    ok, d = evaluate_stop(e, (2.0, 1.0))
    assert not ok and d == pytest.approx(1.0)
    assert evaluate_stop(e, (3.0, 1.3), success_distance=0.35)[0]
    empty = EpisodeSpec("e", "s", None, "chair", (0, 0, 0), np.zeros((0, 2)), math.inf, False, [])
    assert evaluate_stop(empty, (0, 0)) == (False, math.inf)


def test_protocol_and_targets_are_checked():
    from consistnav_bt.errors import InputError

    spec = generate(1)
    with pytest.raises(InputError):
        sample_episodes(spec, 1, 0, targets=["chiar"])
    with pytest.raises(InputError):
        sample_episodes(spec, 1, 0, protocol={"success_distance": "far"})
    e = sample_episodes(spec, 1, 0, protocol={"success_distance": 0.5, "max_steps": 100, "odometry_noise": 0.1})[0]
    assert e.success_distance == 0.5 and e.max_steps == 100


def test_the_protocol_table_is_the_docs_table_and_its_ranges_are_enforced():
    import re
    from pathlib import Path

    from consistnav_bt.sim.episodes import PROTOCOL, protocol_problems

    docs = (Path(__file__).resolve().parents[1] / "docs" / "scenes.md").read_text()
    table = docs.split("| key | default | range | meaning |")[1].split("\n\n")[0]
    rows = {k: float(d) for k, d in re.findall(r"^\| `(\w+)` \| ([\d.]+) \|", table, re.M)}
    assert rows == {k: float(v.default) for k, v in PROTOCOL.items()}
    assert protocol_problems({k: v.default for k, v in PROTOCOL.items()}) == []
    assert [k for k, _ in protocol_problems({"min_start_distance": 1000, "max_stepz": 3})] == [
        "min_start_distance", "max_stepz"]


def test_a_min_start_distance_the_suite_sets_is_met_or_an_error():
    from consistnav_bt.sim.episodes import StartDistanceError

    spec = generate(1, n_rooms=2)
    with pytest.raises(StartDistanceError, match="cannot be met in scene 'apartment-1'"):
        sample_episodes(spec, 1, 0, protocol={"min_start_distance": 30})
    assert len(sample_episodes(spec, 2, 0, protocol={"min_start_distance": 1.0})) == 2
