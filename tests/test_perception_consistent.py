"""View-consistent perception errors: persistent labels, ITM offsets, anchored false positives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from stack_synthetic import observation, render, room

from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.stack.perception.consistent import (TAG_LABEL, Anchor, SceneLayout, anchor_in_view,
                                                      anchor_label, centre_from_view, hash_normal, hash_uniform,
                                                      place_anchors, view_key)
from consistnav_bt.stack.perception.noise import NoiseConfigError, NoiseModel, knob_problems
from consistnav_bt.stack.perception.projection import project_mask
from consistnav_bt.stack.perception.simulated import SimulatedDetector, _draw

CAM = CameraSpec()
SOFA = (3, (0.0, 0.0), (0.7, 0.7, 0.7), 0.0)  # a look-alike-group object at the origin


def _quiet(**kw) -> NoiseModel:
    """A noise model with nothing random except what the test sets."""
    base = dict(miss_rate=0.0, near_range=3.0, far_miss=0.0, occlusion_miss=0.0, truncation_miss=0.0,
                confusion_rate=0.0, false_positive_rate=0.0, score_noise=0.0, itm_noise=0.0,
                correlation=0.0, itm_instance_noise=0.0, fp_anchors_per_room=0.0)
    base.update(kw)
    return NoiseModel(**base)


def _facing(centre, angle: float, dist: float) -> np.ndarray:
    """The pose ``dist`` from ``centre`` in direction ``angle``, looking at it."""
    x, y = centre[0] + dist * math.cos(angle), centre[1] + dist * math.sin(angle)
    return np.array([x, y, math.atan2(centre[1] - y, centre[0] - x)])


def _labels(det, obs, n: int, target: str = "sofa") -> list[str]:
    return [d.category for _ in range(n) for d in det.detect(obs, CAM, target) if d.instance_id == 3]


LAYOUT = SceneLayout(centres={3: (0.0, 0.0)})


# -- persistent labels ------------------------------------------------------------------------

def test_same_sector_and_band_gives_the_same_label_every_frame_at_correlation_1():
    nm = _quiet(confusion_rate=0.6, correlation=1.0)
    seen = set()
    for k in range(16):
        obs = observation([SOFA], _facing((0, 0), 2 * math.pi * k / 16 + 0.1, 2.0), CAM)
        labels = _labels(SimulatedDetector({3: "sofa"}, nm, seed=5, layout=LAYOUT), obs, 60)
        assert len(labels) == 60 and len(set(labels)) == 1, labels
        seen.add(labels[0])
    assert len(seen) > 1  # other sides, other labels


def test_the_label_is_the_persistent_draw_of_its_view_key():
    nm = _quiet(confusion_rate=0.6, correlation=1.0, view_sectors=4, distance_band_m=1.0)
    det = SimulatedDetector({3: "sofa"}, nm, seed=9, layout=LAYOUT)
    row = nm.confusion_row("sofa")
    for angle in np.linspace(0.0, 2 * math.pi, 24, endpoint=False):
        for dist in (1.2, 1.9, 2.6):
            pose = _facing((0, 0), angle, dist)
            sector, band = view_key(pose[:2], (0.0, 0.0), 4, 1.0, 9, 3)
            assert _labels(det, observation([SOFA], pose, CAM), 1) == [
                _draw(row, hash_uniform(9, TAG_LABEL, 3, sector, band))]


def test_view_keys_follow_direction_and_distance():
    keys = {view_key(_facing((1, 2), a, 2.0)[:2], (1, 2), 8, 1.0, 4, 7)
            for a in np.linspace(0, 2 * math.pi, 64, endpoint=False)}
    assert {s for s, _ in keys} == set(range(8)) and len({b for _, b in keys}) == 1
    bands = [view_key(_facing((1, 2), 0.3, d)[:2], (1, 2), 8, 1.0, 4, 7)[1]
             for d in np.linspace(0.6, 4.4, 40)]
    assert bands == sorted(bands) and set(bands) == set(range(bands[0], bands[-1] + 1)) and len(set(bands)) >= 4
    # a point and its neighbour a degree away share a key except at one of 8 boundaries
    a = np.linspace(0, 2 * math.pi, 360, endpoint=False)
    ks = [view_key(_facing((1, 2), t, 2.0)[:2], (1, 2), 8, 1.0, 4, 7) for t in a]
    assert sum(k != ks[i - 1] for i, k in enumerate(ks)) == 8


def test_persistent_labels_keep_the_confusion_rate():
    # Over many (instance, key) pairs the persistent label follows the confusion row.
    nm = NoiseModel(confusion_rate=0.4)
    row = nm.confusion_row("sofa")
    labels = [_draw(row, hash_uniform(1, TAG_LABEL, iid, s, b)) for iid in range(200) for s in range(8) for b in range(3)]
    assert abs(labels.count("sofa") / len(labels) - 0.6) < 0.02


def test_different_seeds_give_different_persistent_labels():
    nm = _quiet(confusion_rate=0.6, correlation=1.0)
    runs = []
    for seed in (1, 2):
        run = []
        for k in range(24):
            obs = observation([SOFA], _facing((0, 0), 2 * math.pi * k / 24 + 0.05, 1.5 + (k % 3) * 0.9), CAM)
            run += _labels(SimulatedDetector({3: "sofa"}, nm, seed=seed, layout=LAYOUT), obs, 1)
        runs.append(run)
    assert len(runs[0]) == len(runs[1]) == 24 and runs[0] != runs[1]
    assert sum(a != b for a, b in zip(*runs)) >= 6


def test_correlation_0_is_the_independent_model_draw_for_draw():
    obs = observation([SOFA, (4, (0.0, 1.0), (0.5, 0.5, 0.9), 0.0)], (-2.2, 0.3, 0.0), CAM)
    table = {3: "sofa", 4: "armchair"}
    old = SimulatedDetector(table, NoiseModel.independent(false_positive_rate=0.2), seed=11)
    new = SimulatedDetector(table, NoiseModel.independent(false_positive_rate=0.2, correlation=0.0, view_sectors=3,
                                              fp_anchor_fire=1.0), seed=11, layout=SceneLayout(
        centres={3: (0.0, 0.0), 4: (0.0, 1.0)}, rooms=((-4.0, -3.0, 3.0, 3.0),)))
    for _ in range(300):
        a = [(d.instance_id, d.category, d.score, d.itm, d.box) for d in old.detect(obs, CAM, "sofa")]
        b = [(d.instance_id, d.category, d.score, d.itm, d.box) for d in new.detect(obs, CAM, "sofa")]
        assert a == b and old.last_frame_itm == new.last_frame_itm
    assert new.anchors == ()


#: sha256 of 120 frames of detections of the independent model, computed with the detector
#: before the view-consistent effects existed (main at a4e6683): with them off, nothing moved.
INDEPENDENT_DIGEST = "711f9109212c9a21e695d4faf26d6b1a7c6156b25e04164c992d1686cde19a4a"


@pytest.mark.parametrize("knobs, layout", [
    ({}, None),
    ({"correlation": 0.0, "view_sectors": 5, "fp_anchor_fire": 1.0},
     SceneLayout(centres={3: (0.0, 0.0)}, rooms=((-4.0, -3.0, 3.0, 3.0),))),
])
def test_the_model_off_gives_the_old_detectors_frames(knobs, layout):
    import hashlib

    boxes = [SOFA, (4, (0.0, 1.0), (0.5, 0.5, 0.9), 0.0), (5, (0.5, -1.0), (0.6, 0.4, 1.0), 0.3)]
    obs = [observation(boxes, (-2.2 - 0.1 * k, 0.3 * (k % 3), 0.05 * k), CAM) for k in range(6)]
    det = SimulatedDetector({3: "sofa", 4: "armchair", 5: "tv_monitor"},
                            NoiseModel.independent(false_positive_rate=0.3, **knobs), seed=17, layout=layout)
    h = hashlib.sha256()
    for i in range(120):
        for d in det.detect(obs[i % 6], CAM, "sofa"):
            h.update(repr((d.instance_id, d.category, d.score, d.itm, d.box, int(d.mask.sum()))).encode())
        h.update(repr(det.last_frame_itm).encode())
    assert h.hexdigest() == INDEPENDENT_DIGEST


def test_correlation_0_labels_are_independent_frame_to_frame():
    obs = observation([SOFA], _facing((0, 0), 0.4, 2.0), CAM)
    row = [0.4, 0.2, 0.2, 0.2]  # confusion_rate 0.6 over three look-alikes
    agree_independent = sum(p * p for p in row)
    for correlation, want in ((0.0, agree_independent), (1.0, 1.0)):
        labels = _labels(SimulatedDetector({3: "sofa"}, _quiet(confusion_rate=0.6, correlation=correlation),
                                           seed=2, layout=LAYOUT), obs, 2000)
        agree = np.mean([a == b for a, b in zip(labels, labels[1:])])
        assert abs(agree - want) < 0.04, (correlation, agree)


def test_intermediate_correlation_mixes_persistent_and_fresh_draws():
    obs = observation([SOFA], _facing((0, 0), 0.4, 2.0), CAM)
    nm = _quiet(confusion_rate=0.6, correlation=0.7)
    det = SimulatedDetector({3: "sofa"}, nm, seed=3, layout=LAYOUT)
    labels = _labels(det, obs, 3000)
    persistent = _labels(SimulatedDetector({3: "sofa"}, _quiet(confusion_rate=0.6, correlation=1.0), seed=3,
                                           layout=LAYOUT), obs, 1)[0]
    p = nm.confusion_row("sofa")[persistent]
    assert abs(labels.count(persistent) / len(labels) - (0.7 + 0.3 * p)) < 0.03


def test_persistent_draws_leave_the_generator_stream_alone():
    obs = observation([SOFA], _facing((0, 0), 0.4, 2.0), CAM)
    a = SimulatedDetector({3: "sofa"}, NoiseModel(), seed=4)
    b = SimulatedDetector({3: "sofa"}, NoiseModel(correlation=1.0, itm_instance_noise=0.1, fp_anchors_per_room=3),
                          seed=4, layout=SceneLayout(centres={3: (0.0, 0.0)}, rooms=((-3.0, -3.0, 3.0, 3.0),)))
    for _ in range(50):
        a.detect(obs, CAM, "sofa"), b.detect(obs, CAM, "sofa")
    assert a.rng.bit_generator.state == b.rng.bit_generator.state


def test_an_instance_without_a_known_centre_gets_one_from_the_view():
    pose = _facing((0, 0), 1.0, 2.0)
    obs = observation([SOFA], pose, CAM)
    det = SimulatedDetector({3: "sofa"}, _quiet(confusion_rate=0.6, correlation=1.0), seed=5)
    assert len(set(_labels(det, obs, 40))) == 1
    v = det.last_views[0]
    centre = centre_from_view(v.box, v.distance, pose, CAM)
    assert np.linalg.norm(centre) < 0.5  # on the ray to the centre, at the front face's depth


# -- ITM ----------------------------------------------------------------------------------------

def test_the_itm_offset_is_constant_over_an_episode():
    nm = _quiet(itm_instance_noise=0.08)
    det = SimulatedDetector({3: "sofa"}, nm, seed=6, layout=LAYOUT)
    offsets = [det.itm_offset(3)]
    itms = []
    for k in range(12):
        obs = observation([SOFA], _facing((0, 0), 0.5 * k, 1.8), CAM)
        for d in det.detect(obs, CAM, "sofa"):
            f = nm.area_factor(det.last_views[0].area_frac)
            itms.append(d.itm / math.sqrt(f))
        offsets.append(det.itm_offset(3))
    assert len(set(offsets)) == 1 and offsets[0] != 0.0
    assert np.allclose(itms, nm.itm_target + offsets[0])
    assert SimulatedDetector({3: "sofa"}, nm, seed=7).itm_offset(3) != offsets[0]
    spread = np.std([det.itm_offset(i) for i in range(2000)])
    assert abs(spread - 0.08) < 0.006


def test_a_lookalike_can_outscore_the_target_for_the_whole_episode():
    nm = _quiet(itm_instance_noise=0.06, itm_noise=0.03)
    table = {1: "sofa", 2: "armchair"}
    boxes = [(1, (2.0, -0.6), (0.6, 0.6, 0.7), 0.0), (2, (2.0, 0.6), (0.6, 0.6, 0.7), 0.0)]
    obs = observation(boxes, (0, 0, 0), CAM)
    gap = nm.itm_target - nm.itm_lookalike
    offsets = {s: SimulatedDetector(table, nm, seed=s).itm_offset for s in range(60)}
    flipped = [s for s, off in offsets.items() if off(2) - off(1) > gap + 0.04]
    assert 2 <= len(flipped) <= 30  # some episodes, not most
    det = SimulatedDetector(table, nm, seed=flipped[0])
    wins = []
    for _ in range(200):
        itm = {d.instance_id: d.itm for d in det.detect(obs, CAM, "sofa")}
        wins.append(itm[2] > itm[1])
    assert np.mean(wins) > 0.8  # the look-alike out-scores the target nearly every frame


def test_frame_itm_comes_from_this_frames_detections_when_the_model_is_on():
    obs = observation([SOFA], _facing((0, 0), 0.4, 1.6), CAM)
    blind = dict(miss_rate=1.0, frame_itm_background=0.05)
    off = SimulatedDetector({3: "sofa"}, _quiet(**blind), seed=1)
    assert off.detect(obs, CAM, "sofa") == [] and off.last_frame_itm > 0.2  # ground truth of a missed sofa
    for knobs in ({"correlation": 0.5}, {"itm_instance_noise": 0.05}):
        on = SimulatedDetector({3: "sofa"}, _quiet(**blind, **knobs), seed=1, layout=LAYOUT)
        assert on.detect(obs, CAM, "sofa") == [] and on.last_frame_itm == 0.05
        seeing = SimulatedDetector({3: "sofa"}, _quiet(**knobs), seed=1, layout=LAYOUT)
        [d] = seeing.detect(obs, CAM, "sofa")
        assert seeing.last_frame_itm == pytest.approx(max(d.itm, 0.05))


# -- anchored false positives ------------------------------------------------------------------

ROOM_RECT = (-3.0, -2.0, 3.0, 2.0)


def _room_obs(pose, extra=()):
    return observation(room(6.0, 4.0) + list(extra), pose, CAM)


def _wall_anchor(**kw) -> Anchor:
    base = dict(index=0, room=0, xyz=(-2.94, 0.0, 0.9), facing=0.0, on_wall=True, label_u=0.2, score_u=0.5, itm_z=0.0)
    base.update(kw)
    return Anchor(**base)


def test_anchors_are_placed_deterministically_inside_rooms_by_walls_and_not_in_doors():
    sofa = (0.0, -1.5, 0.45, 1.0, math.pi / 2)  # a sofa against the south wall: nothing under it
    layout = SceneLayout(rooms=(ROOM_RECT, (3.0, -2.0, 7.0, 2.0)), doors=((3.0, 0.0, 0.9, False),),
                         footprints=(sofa,))
    a = place_anchors(layout, 2.0, seed=3)
    assert a == place_anchors(layout, 2.0, seed=3) and a != place_anchors(layout, 2.0, seed=4)
    counts = [len(place_anchors(layout, 2.0, seed=s)) for s in range(300)]
    assert abs(np.mean(counts) - 4.0) < 0.35
    for s in range(60):
        for anc in place_anchors(layout, 2.0, seed=s):
            x0, y0, x1, y1 = layout.rooms[anc.room]
            x, y, z = anc.xyz
            assert x0 < x < x1 and y0 < y < y1
            gap = min(x - x0, x1 - x, y - y0, y1 - y)
            assert (0.05 < gap < 0.07 and 0.3 <= z <= 1.5) if anc.on_wall else (0.3 < gap < 1.0 and z == 0.0)
            assert not (abs(x - 3.0) < 0.2 and abs(y) < 0.45 + 0.3)  # the doorway
            assert anc.on_wall or not (abs(x) < 1.1 and y < -1.05 + 0.1)  # the sofa
    assert place_anchors(layout, 0.0, seed=3) == ()


def test_an_anchor_fires_from_inside_its_fov_and_range_only():
    anchor = _wall_anchor()  # on the west wall, facing east (+x)
    fov, rng = 90.0, 3.5

    def sees(angle_deg, dist, extra=()):
        pose = _facing(anchor.xyz[:2], math.radians(angle_deg), dist)
        depth, _ = render(room(6.0, 4.0) + list(extra), pose, CAM)
        return anchor_in_view(anchor, pose, depth, CAM, fov, rng) is not None

    assert all(sees(a, d) for a in (-40, -20, 0, 20, 40) for d in (1.0, 2.0, 3.2))
    assert not any(sees(a, 2.0) for a in (-55, 55, 70))                 # outside the 90-degree cone
    assert not sees(0, 4.0)                                              # beyond the range
    assert not sees(0, 2.0, [(-1, (-1.8, 0.0), (0.3, 0.8, 1.5), 0.0)])   # hidden behind a box
    pose = _facing(anchor.xyz[:2], 0.0, 2.0)
    pose[2] += math.pi                                                   # looking away
    depth, _ = render(room(6.0, 4.0), pose, CAM)
    assert anchor_in_view(anchor, pose, depth, CAM, fov, rng) is None


def test_anchor_detections_are_stable_and_project_to_their_place():
    nm = _quiet(fp_anchors_per_room=1.0, fp_anchor_fire=1.0, fp_anchor_fov_deg=120.0)
    det = SimulatedDetector({}, nm, seed=0, layout=SceneLayout(rooms=(ROOM_RECT,)))
    anchor = _wall_anchor(label_u=0.9, score_u=0.25)
    det.anchors = (anchor,)
    seen, placed = [], []
    for angle in (-40, -10, 15, 45):
        for dist in (1.2, 2.5):
            pose = _facing(anchor.xyz[:2], math.radians(angle), dist)
            obs = _room_obs(pose)
            [d] = det.detect(obs, CAM, "sofa")
            assert det.last_anchors == [0] and d.instance_id == -1
            seen.append((d.category, d.score, d.itm))
            placed.append(project_mask(obs.depth, d.mask, CAM, pose, box=d.box)[0])
    assert len(set(seen)) == 1
    placed = np.array(placed)
    assert np.linalg.norm(placed - placed.mean(axis=0), axis=1).max() < 0.3  # one place from every view
    assert np.linalg.norm(placed.mean(axis=0) - np.array(anchor.xyz[:2])) < 0.5
    assert seen[0] == (anchor_label(anchor, "sofa"), nm.fp_score_min + 0.25 * (nm.fp_score_max - nm.fp_score_min),
                       nm.itm_other)
    assert seen[0][0] in {"armchair", "bed", "bench"}


def test_anchors_fire_with_their_probability():
    nm = _quiet(fp_anchors_per_room=1.0, fp_anchor_fire=0.3)
    det = SimulatedDetector({}, nm, seed=2, layout=SceneLayout(rooms=(ROOM_RECT,)))
    det.anchors = (_wall_anchor(),)
    obs = _room_obs(_facing((-2.94, 0.0), 0.2, 2.0))
    fired = sum(len(det.detect(obs, CAM, "toilet")) for _ in range(2000))
    assert abs(fired / 2000 - 0.3) < 0.03


def test_anchor_labels_are_the_target_or_a_lookalike():
    labels = [anchor_label(_wall_anchor(label_u=u), "tv_monitor") for u in np.linspace(0, 0.999, 50)]
    assert set(labels) == {"tv_monitor", "picture"} and labels.count("tv_monitor") == 25
    assert {anchor_label(_wall_anchor(label_u=u), "toilet") for u in (0.1, 0.9)} == {"toilet"}


def test_hashes_are_stable_numbers():
    # Fixed values: a change of the hash would silently change every persistent error.
    assert hash_uniform(0) == 0.8833108082136426 and hash_uniform(7, 1, 3, 2, 1) == 0.7550611610646155
    assert abs(np.mean([hash_normal(1, i) for i in range(4000)])) < 0.05
    assert abs(np.std([hash_normal(1, i) for i in range(4000)]) - 1) < 0.05


# -- the world and the knobs --------------------------------------------------------------------

def test_for_world_passes_the_layout():
    from consistnav_bt.paths import builtin
    from consistnav_bt.sim.spec import load_spec
    from consistnav_bt.sim.world import PyBulletWorld
    from consistnav_bt.stack.navigation import NavigationStack

    spec = load_spec(builtin("scenes") / "specs" / "studio.yaml")
    with PyBulletWorld(spec) as world:
        det = NavigationStack.for_world(world, noise={"fp_anchors_per_room": 3.0}, seed=3).detector
    assert det.layout.rooms == ((0.0, 0.0, 5.0, 4.0),)
    assert det.layout.centres == {o.instance_id: tuple(o.center) for o in spec.objects}
    assert len(det.layout.footprints) == len(spec.objects)
    assert det.anchors == place_anchors(det.layout, 3.0, 3) and det.seed == 3


@pytest.mark.parametrize("knobs, message", [
    ({"correlation": 1.5}, "perception.correlation: 1.5 is above the maximum 1.0"),
    ({"view_sectors": 8.5}, "perception.view_sectors: expected a whole number, got 8.5"),
    ({"view_sectors": 0}, "perception.view_sectors: 0 is below the minimum 1"),
    ({"distance_band_m": 0}, "perception.distance_band_m: 0 is below the minimum 0.1"),
    ({"itm_instance_noise": "big"}, "perception.itm_instance_noise: expected a number, got 'big'"),
    ({"fp_anchors_per_room": -1}, "perception.fp_anchors_per_room: -1 is below the minimum 0.0"),
    ({"fp_anchor_fov_deg": 400}, "perception.fp_anchor_fov_deg: 400 is above the maximum 360.0"),
    ({"fp_anchor_fire": float("inf")}, "perception.fp_anchor_fire: inf is not a finite number"),
    ({"fp_anchor_size": 0.01}, "perception.fp_anchor_size: 0.01 is below the minimum 0.05"),
    ({"fp_anchor_rang": 2}, "perception: unknown knob 'fp_anchor_rang'; did you mean 'fp_anchor_range'?"),
])
def test_bad_view_consistent_knobs_are_one_line(knobs, message):
    assert [p.message for p in knob_problems(knobs)] == [message]
    with pytest.raises(NoiseConfigError) as err:
        NoiseModel.from_mapping(knobs, file="s.yaml")
    assert "\n" not in str(err.value) and message in str(err.value)


def test_a_suites_bad_view_consistent_knob_is_one_positioned_line():
    from consistnav_bt.errors import InputError
    from consistnav_bt.trials.suite import suite_from_text

    text = ("version: 1\nname: s\nscenes: {generator: apartment, seeds: [1]}\nepisodes_per_scene: 1\n"
            "perception: {correlation: 0.5, view_sectors: 2.5}\n")
    with pytest.raises(InputError) as err:
        suite_from_text(text, "s.yaml")
    assert str(err.value).splitlines() == [
        "s.yaml:5:46: error[bad-suite]: perception.view_sectors: expected a whole number, got 2.5"]


def test_defaults_are_the_calibrated_view_consistent_model_and_independent_is_the_old_one():
    nm = NoiseModel()
    assert (nm.correlation, nm.itm_instance_noise, nm.fp_anchors_per_room) == (0.85, 0.06, 0.4)
    assert (nm.itm_noise, nm.false_positive_rate) == (0.04, 0.01) and nm.view_consistent
    old = NoiseModel.independent()
    assert (old.correlation, old.itm_instance_noise, old.fp_anchors_per_room) == (0.0, 0.0, 0.0)
    assert (old.itm_noise, old.false_positive_rate) == (0.07, 0.05) and not old.view_consistent
    assert NoiseModel.independent(fp_anchors_per_room=0.5).view_consistent
