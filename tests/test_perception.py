"""Perception: projection accuracy, the noise model's rates, the simulated detector's behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from stack_synthetic import observation, render

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.perception.noise import NoiseConfigError, NoiseModel
from consistnav_bt.stack.perception.projection import project_mask
from consistnav_bt.stack.perception.simulated import SimulatedDetector, instance_views
from consistnav_bt.task import lookalike_group

CAM = CameraSpec()


def _quiet(**kw) -> NoiseModel:
    """A noise model with nothing random except what the test sets."""
    base = dict(miss_rate=0.0, near_range=3.0, far_miss=0.0, occlusion_miss=0.0, truncation_miss=0.0, confusion_rate=0.0,
                false_positive_rate=0.0, score_noise=0.0, itm_noise=0.0,
                correlation=0.0, itm_instance_noise=0.0, fp_anchors_per_room=0.0)
    base.update(kw)
    return NoiseModel(**base)


# -- projection -------------------------------------------------------------------------------

def test_projected_centre_within_10cm_at_1_to_4m_synthetic():
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(120):
        d, bearing = rng.uniform(1.0, 4.0), rng.uniform(-0.4, 0.4)
        side, height, yaw = rng.uniform(0.4, 0.6), rng.uniform(0.4, 1.0), rng.uniform(0, math.pi)
        pose = np.array([rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)])
        c = pose[:2] + d * np.array([math.cos(pose[2] + bearing), math.sin(pose[2] + bearing)])
        depth, seg = render([(5, c, (side, side, height), yaw)], pose, CAM)
        placed = project_mask(depth, seg == 5, CAM, pose)
        assert placed is not None
        errors.append(np.linalg.norm(placed[0] - c))
        assert abs(placed[1] - d) < 0.15
    assert max(errors) < 0.1, max(errors)


def test_projected_centre_of_compact_objects_in_pybullet():
    """Real pybullet renders of the studio's compact objects (plant: pot + foliage; armchair;
    TV and picture against a wall), fully in view at 1 to 4 m: centre within 0.1 m in the
    median and 0.17 m at worst (the round plant and the chunky armchair are not boxes)."""
    from consistnav_bt.paths import builtin
    from consistnav_bt.sim.spec import load_spec
    from consistnav_bt.sim.world import PyBulletWorld

    spec = load_spec(builtin("scenes") / "specs" / "studio.yaml")
    errors = []
    with PyBulletWorld(spec) as world:
        for obj in world.instances.values():
            if obj.category not in ("plant", "armchair", "tv_monitor", "picture"):
                continue
            for d in (1.0, 1.5, 2.0, 3.0, 4.0):
                for ang in np.linspace(0.0, 2 * math.pi, 16, endpoint=False):
                    c = np.array(obj.center)
                    xy = c + d * np.array([math.cos(ang), math.sin(ang)])
                    if not world.is_valid_position(xy):
                        continue
                    pose = np.array([xy[0], xy[1], math.atan2(c[1] - xy[1], c[0] - xy[0])])
                    _, depth, seg = world.render(pose)
                    v = instance_views(seg, depth, CAM, {obj.instance_id: obj.category})
                    if not v or v[0].truncated or v[0].occlusion > 0.05:
                        continue
                    placed = project_mask(depth, seg == obj.instance_id, CAM, pose)
                    assert placed is not None
                    errors.append(float(np.linalg.norm(placed[0] - c)))
    assert len(errors) >= 12
    assert np.median(errors) < 0.1 and max(errors) < 0.17, errors


def test_projection_ignores_invalid_depth_and_small_masks():
    depth, seg = render([(5, (2.0, 0.0), (0.5, 0.5, 0.8), 0.0)], (0, 0, 0), CAM)
    depth_bad = depth.copy()
    depth_bad[seg == 5] = np.nan
    assert project_mask(depth_bad, seg == 5, CAM, np.zeros(3)) is None
    tiny = np.zeros_like(seg, dtype=bool)
    tiny[120, 160] = True
    assert project_mask(depth, tiny, CAM, np.zeros(3)) is None


# -- the noise model's knobs ------------------------------------------------------------------

def test_unknown_knob_is_one_line_with_suggestion():
    with pytest.raises(NoiseConfigError) as err:
        NoiseModel.from_mapping({"mis_rate": 0.2}, file="scenes/suites/val.yaml")
    msg = str(err.value)
    assert "\n" not in msg and "mis_rate" in msg and "miss_rate" in msg and "val.yaml" in msg


@pytest.mark.parametrize("knobs, word", [
    ({"miss_rate": 1.5}, "maximum"), ({"score_noise": -0.1}, "minimum"), ({"confusion_rate": "high"}, "number"),
    ({"far_range": 1.0}, "near_range"), ({"confusions": {"sofa": {"bed": 0.8, "bench": 0.5}}}, "sum"),
    ({"confusions": {"sofaa": {"bed": 0.1}}}, "did you mean"), ({"itm_noise": float("nan")}, "finite"),
])
def test_bad_knob_values_are_rejected(knobs, word):
    with pytest.raises(NoiseConfigError) as err:
        NoiseModel.from_mapping(knobs)
    assert word in str(err.value) and "\n" not in str(err.value)


def test_every_knob_is_settable_from_a_mapping():
    defaults = NoiseModel().as_dict()
    for name, value in defaults.items():
        if name == "confusions":
            continue
        if name == "detector":
            assert NoiseModel.from_mapping({name: "learned"}).detector == "learned"
            continue
        new = value // 2 if isinstance(value, int) else value * 0.5 if name not in (
            "far_range", "full_area_frac", "fp_score_max") else value
        assert getattr(NoiseModel.from_mapping({name: new}), name) == new


def test_confusion_rows_are_within_lookalike_groups():
    nm = NoiseModel(confusion_rate=0.3)
    row = nm.confusion_row("sofa")
    assert set(row) == lookalike_group("sofa") and abs(sum(row.values()) - 1) < 1e-9
    assert row["sofa"] == pytest.approx(0.7) and row["bed"] == pytest.approx(0.1)
    assert nm.confusion_row("toilet") == {"toilet": 1.0}
    assert NoiseModel(confusions={"armchair": {"sofa": 0.4}}).confusion_row("armchair") == {"sofa": 0.4, "armchair": pytest.approx(0.6)}


# -- measured rates over many frames ----------------------------------------------------------

def _near_object_obs(iid=3):
    # A 0.7 m box 2.2 m ahead: inside near_range 3 m, large, unoccluded, not truncated.
    return observation([(iid, (2.2, 0.0), (0.7, 0.7, 0.7), 0.0)], (0, 0, 0), CAM)


def test_miss_rate_matches_setting():
    obs = _near_object_obs()
    det = SimulatedDetector({3: "chair"}, _quiet(miss_rate=0.25), seed=1)
    v = det.detect(obs, CAM, "chair") and det.last_views[0]
    assert v.distance < 3.0 and v.area_frac > 0.02 and not v.truncated and v.occlusion == 0
    n = 3000
    hits = sum(len(det.detect(obs, CAM, "chair")) for _ in range(n))
    assert abs(1 - hits / n - 0.25) < 0.03


def test_misses_grow_with_distance():
    det = SimulatedDetector({3: "chair"}, NoiseModel(false_positive_rate=0.0), seed=2)
    near = observation([(3, (1.4, 0.0), (0.7, 0.7, 0.7), 0.0)], (0, 0, 0), CAM)
    far = observation([(3, (4.6, 0.0), (0.7, 0.7, 0.7), 0.0)], (0, 0, 0), CAM)
    rate = lambda obs: np.mean([len(det.detect(obs, CAM, "chair")) for _ in range(1500)])
    r_near, r_far = rate(near), rate(far)
    assert r_near > r_far + 0.3


def test_confusion_rate_matches_setting():
    obs = _near_object_obs()
    det = SimulatedDetector({3: "sofa"}, _quiet(confusion_rate=0.3), seed=3)
    labels = [d.category for _ in range(3000) for d in det.detect(obs, CAM, "sofa")]
    assert len(labels) == 3000
    frac = {c: labels.count(c) / len(labels) for c in ("sofa", "bed", "armchair", "bench")}
    assert abs(frac["sofa"] - 0.7) < 0.03
    for c in ("bed", "armchair", "bench"):
        assert abs(frac[c] - 0.1) < 0.02
    assert set(labels) <= lookalike_group("sofa")


def test_explicit_confusion_matrix_row():
    obs = _near_object_obs()
    det = SimulatedDetector({3: "armchair"}, _quiet(confusions={"armchair": {"sofa": 0.4}}), seed=4)
    labels = [d.category for _ in range(3000) for d in det.detect(obs, CAM, "sofa")]
    assert abs(labels.count("sofa") / len(labels) - 0.4) < 0.03 and set(labels) == {"sofa", "armchair"}


def test_false_positive_rate_matches_setting():
    obs = observation([(-1, (3.0, 0.0), (0.1, 8.0, 3.0), 0.0)], (0, 0, 0), CAM)  # a wall filling the view
    det = SimulatedDetector({}, _quiet(false_positive_rate=0.1), seed=5)
    dets = [d for _ in range(3000) for d in det.detect(obs, CAM, "tv_monitor")]
    assert abs(len(dets) / 3000 - 0.1) < 0.02
    assert all(d.instance_id == -1 and d.category == "tv_monitor" for d in dets)
    assert all(0.25 <= d.score <= 0.70 for d in dets)  # the default fp_score_min..fp_score_max


def test_score_falls_with_distance_and_occlusion():
    nm = NoiseModel()
    assert nm.mean_score(1.0, 0.05, 0.0, False) > nm.mean_score(3.0, 0.05, 0.0, False) > nm.mean_score(4.5, 0.05, 0.0, False)
    assert nm.mean_score(2.0, 0.05, 0.0, False) > nm.mean_score(2.0, 0.05, 0.6, False)
    assert nm.mean_score(2.0, 0.05, 0.0, False) > nm.mean_score(2.0, 0.005, 0.0, False)
    assert nm.detect_probability(1.0, 0.0005, 0.0, False) == 0.0


def test_occlusion_is_measured_from_nearer_surfaces():
    # A wall segment in front of the left half of the object.
    boxes = [(3, (3.0, 0.0), (0.6, 0.6, 0.8), 0.0), (-1, (1.8, 0.25), (0.1, 0.5, 2.0), 0.0)]
    depth, seg = render(boxes, (0, 0, 0), CAM)
    v = instance_views(seg, depth, CAM, {3: "chair"})[0]
    d_clear, s_clear = render(boxes[:1], (0, 0, 0), CAM)
    clear = instance_views(s_clear, d_clear, CAM, {3: "chair"})[0]
    assert v.occlusion > 0.2 and clear.occlusion == 0.0


def test_itm_is_highest_for_the_true_target():
    obs = observation([(1, (1.4, -0.5), (0.6, 0.6, 0.7), 0.0), (2, (1.4, 0.5), (0.6, 0.6, 0.7), 0.0)], (0, 0, 0), CAM)
    det = SimulatedDetector({1: "sofa", 2: "armchair"}, NoiseModel(miss_rate=0.0, false_positive_rate=0.0, confusion_rate=0.0), seed=6)
    itm = {1: [], 2: []}
    for _ in range(400):
        for d in det.detect(obs, CAM, "sofa"):
            itm[d.instance_id].append(d.itm)
    assert np.mean(itm[1]) > np.mean(itm[2]) + 0.05
    assert np.std(itm[1]) > 0.02  # noisy


def test_detector_is_deterministic_for_a_seed():
    obs = _near_object_obs()
    run = lambda seed: [(d.category, round(d.score, 9), d.itm) for _ in range(50)
                        for d in SimulatedDetector({3: "sofa"}, NoiseModel(), seed=seed).detect(obs, CAM, "sofa")]
    a = SimulatedDetector({3: "sofa"}, NoiseModel(false_positive_rate=0.2), seed=11)
    b = SimulatedDetector({3: "sofa"}, NoiseModel(false_positive_rate=0.2), seed=11)
    sa = [[(d.category, d.score, d.box) for d in a.detect(obs, CAM, "sofa")] for _ in range(200)]
    sb = [[(d.category, d.score, d.box) for d in b.detect(obs, CAM, "sofa")] for _ in range(200)]
    assert sa == sb
    assert run(1) == run(1)


def test_the_knob_table_is_the_noise_models_fields_and_the_docs_table():
    import re
    from dataclasses import fields
    from pathlib import Path

    from consistnav_bt.stack.perception.noise import KNOBS

    assert list(KNOBS) == [f.name for f in fields(NoiseModel)]
    docs = (Path(__file__).resolve().parents[1] / "docs" / "stack.md").read_text()
    table = docs.split("| knob | default | range | meaning |")[1].split("\n\n")[0]
    rows = dict(re.findall(r"^\| `(\w+)` \| [^|]+ \| ([^|]+) \|", table, re.M))
    assert set(rows) == set(KNOBS)
    for name, knob in KNOBS.items():
        if knob.kind in ("number", "integer"):
            low = f"{knob.low:g}"
            assert rows[name].startswith(f"[{low}, {knob.high:g}]" if knob.high is not None else f">= {low}"), name


def test_the_detector_knob_is_a_choice_with_a_did_you_mean():
    from consistnav_bt.stack.perception.noise import knob_problems

    assert NoiseModel().detector == "simulated"
    assert knob_problems({"detector": "learned"}) == []
    [problem] = knob_problems({"detector": "learnd"})
    assert problem.path == ("detector",)
    assert problem.message == ("perception.detector: 'learnd' is not one of simulated, learned; "
                               "did you mean 'learned'?")


@pytest.mark.parametrize("name", ["miss_rate", "score_decay", "itm_noise"])
def test_each_knob_range_from_the_table_is_enforced(name):
    from consistnav_bt.stack.perception.noise import KNOBS, knob_problems

    knob = KNOBS[name]
    assert knob_problems({name: knob.low}) == []
    assert [p.path for p in knob_problems({name: knob.low - 0.01})] == [(name,)]
    if knob.high is not None:
        assert [p.path for p in knob_problems({name: knob.high + 0.01})] == [(name,)]
