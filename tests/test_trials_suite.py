"""Suite files: the shipped suites load; every problem is one positioned line."""

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.trials.suite import load_suite, suite_from_text

GOOD = """version: 1
name: tiny
scenes:
  generator: apartment
  seeds: [1, 2]
episodes_per_scene: 3
targets: [chair, sofa]
protocol: {max_steps: 200}
"""


def test_shipped_suites_load_and_val_has_at_least_100_episodes():
    smoke, val, default = load_suite("smoke"), load_suite("val"), load_suite("default.yaml")
    assert smoke.episode_count <= 4
    assert val.episode_count >= 100
    assert default.name == "default"


def test_good_suite():
    s = suite_from_text(GOOD, "tiny.yaml")
    assert (s.name, s.seed, s.episodes_per_scene, s.targets) == ("tiny", 0, 3, ("chair", "sofa"))
    assert s.max_steps == 200 and s.success_distance == 0.2
    assert s.episode_count == 6


@pytest.mark.parametrize("text, where, words", [
    (GOOD.replace("targets", "target"), "tiny.yaml:7:1:", "unknown key 'target'"),
    (GOOD.replace("version: 1", "version: 2"), "tiny.yaml:1:10:", "version must be 1"),
    (GOOD.replace("[chair, sofa]", "[chair, couch]"), "tiny.yaml:7:18:", "unknown target category 'couch'"),
    (GOOD.replace("[1, 2]", "[1, -2]"), "tiny.yaml:5:14:", "not a non-negative integer"),
    (GOOD.replace("[1, 2]", "[1, 1]"), "tiny.yaml:5:14:", "appears twice"),
    (GOOD.replace("episodes_per_scene: 3", "episodes_per_scene: 0"), "tiny.yaml:6:21:", "positive integer"),
    (GOOD.replace("max_steps: 200", "max_steps: -1"), "tiny.yaml:8:23:", "max_steps"),
    (GOOD.replace("  generator: apartment\n", "  generator: apartment\n  files: [a.yaml]\n"),
     "tiny.yaml:4:3:", "exactly one of"),
    (GOOD.replace("name: tiny", "name: Tiny Suite"), "tiny.yaml:2:7:", "name must match"),
    ("version: 1\nname: [oops\n", "tiny.yaml:", "not valid YAML"),
    (GOOD.replace("episodes_per_scene: 3\n", ""), "tiny.yaml:", "missing required key 'episodes_per_scene'"),
])
def test_bad_suites_are_one_positioned_line(text, where, words):
    with pytest.raises(InputError) as info:
        suite_from_text(text, "tiny.yaml")
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(where), msg
    assert "error[bad-suite]" in msg and words in msg


def test_missing_scene_file(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("version: 1\nname: s\nscenes:\n  files: [nowhere.yaml]\nepisodes_per_scene: 1\n")
    with pytest.raises(InputError, match=r"s.yaml:4:11: error\[bad-suite\]: scene file 'nowhere.yaml' not found"):
        load_suite(p)


def test_unknown_suite_name():
    with pytest.raises(InputError, match="suite 'no_such_suite' not found"):
        load_suite("no_such_suite")


# -- checked before anything runs: every problem at once, each at its place -------------------

def suite_errors(text: str) -> list[str]:
    with pytest.raises(InputError) as info:
        suite_from_text(text, "val.yaml")
    return str(info.value).splitlines()


def test_several_independent_problems_are_all_reported():
    text = GOOD.replace("[1, 2]", "[1, -2]").replace("episodes_per_scene: 3", "episodes_per_scene: 0") \
        .replace("[chair, sofa]", "[chair, couch]") + "perception: {miss_ratez: 0.1}\n"
    assert suite_errors(text) == [
        "val.yaml:5:14: error[bad-suite]: scene seed -2 is not a non-negative integer",
        "val.yaml:6:21: error[bad-suite]: episodes_per_scene must be a positive integer, not 0",
        "val.yaml:7:18: error[bad-suite]: unknown target category 'couch'; expected one of chair, bed, "
        "plant, toilet, tv_monitor, sofa",
        "val.yaml:9:14: error[bad-suite]: perception: unknown knob 'miss_ratez'; did you mean 'miss_rate'?",
    ]


def test_a_check_on_an_invalid_value_is_not_reported_twice():
    # the seed is not an integer: no "appears twice" on top; the row's bad label: no sum check
    lines = suite_errors(GOOD.replace("[1, 2]", "[x, x]")
                         + "perception: {confusions: {sofa: {bedd: 0.9, bed: 0.9}}}\n")
    assert len(lines) == 3 and all("error[bad-suite]" in line for line in lines)
    assert not any("twice" in line or "sum" in line for line in lines)


@pytest.mark.parametrize("extra, where, words", [
    ("perception: {miss_ratez: 0.1}\n", "val.yaml:9:14:", "unknown knob 'miss_ratez'; did you mean 'miss_rate'?"),
    ("perception: {miss_rate: 5}\n", "val.yaml:9:25:", "perception.miss_rate: 5 is above the maximum 1.0"),
    ("perception: {far_range: 1.0}\n", "val.yaml:9:25:", "far_range: 1.0 must be greater than near_range 1.5"),
    ("perception: {near_range: 6}\n", "val.yaml:9:26:", "far_range: 5.0 must be greater than near_range 6"),
    ("perception: {confusions: {sofaa: {bed: 0.1}}}\n", "val.yaml:9:27:", "did you mean 'sofa'"),
    ("perception: [miss_rate]\n", "val.yaml:9:13:", "perception must be a mapping"),
])
def test_perception_knobs_are_checked(extra, where, words):
    (line,) = suite_errors(GOOD + extra)
    assert line.startswith(where + " error[bad-suite]: ") and words in line, line


@pytest.mark.parametrize("protocol, where, words", [
    ("{max_step: 100}", "val.yaml:8:12:", "unknown protocol key 'max_step'; did you mean 'max_steps'?"),
    ("{max_steps: 200, min_start_distance: 1000}", "val.yaml:8:48:",
     "protocol 'min_start_distance' must be a number in [0, 50], got 1000"),
    ("{max_steps: 200, odometry_noise: -0.1}", "val.yaml:8:44:", "'odometry_noise' must be a number in [0, 1]"),
    ("{max_steps: 200, agent_radius: 0}", "val.yaml:8:42:", "'agent_radius' must be a number in (0, 1]"),
    ("{max_steps: 2.5}", "val.yaml:8:23:", "'max_steps' must be an integer"),
])
def test_protocol_keys_are_checked(protocol, where, words):
    (line,) = suite_errors(GOOD.replace("{max_steps: 200}", protocol))
    assert line.startswith(where + " error[bad-suite]: ") and words in line, line


def test_every_protocol_key_the_code_reads_is_known():
    from consistnav_bt.sim.episodes import DEFAULT_PROTOCOL, PROTOCOL

    assert set(DEFAULT_PROTOCOL) | {"odometry_noise"} == set(PROTOCOL)
    s = suite_from_text(GOOD.replace("{max_steps: 200}", "{" + ", ".join(
        f"{k}: {v.default}" for k, v in PROTOCOL.items()) + "}"), "val.yaml")
    assert s.max_steps == 500 and s.protocol["odometry_noise"] == 0.0


@pytest.mark.parametrize("params, where, words", [
    ("{n_rooms: 0}", "val.yaml:6:21:", "apartment param 'n_rooms' must be an integer in [1, 8], got 0"),
    ("{rooms: 3}", "val.yaml:6:12:", "unknown apartment generator param 'rooms'; did you mean 'n_rooms'?"),
    ("{size_range: [50, 60]}", "val.yaml:6:24:", "'size_range' must be [min, max] metres with 2 <= min <= max <= 40"),
    ("[3]", "val.yaml:6:11:", "scenes.params must be a mapping"),
])
def test_generator_params_are_checked(params, where, words):
    text = GOOD.replace("  seeds: [1, 2]\n", f"  seeds: [1, 2]\n  params: {params}\n")
    (line,) = suite_errors(text)
    assert line.startswith(where + " error[bad-suite]: ") and words in line, line


def test_an_unknown_generator_is_a_suite_error():
    (line,) = suite_errors(GOOD.replace("generator: apartment", "generator: apartmnt"))
    assert line.startswith("val.yaml:4:14: error[bad-suite]: unknown scene generator 'apartmnt'; "
                           "did you mean 'apartment'?")


def test_trial_with_n_rooms_0_names_the_suite_file_before_any_episode(tmp_path, capsys):
    from consistnav_bt import cli

    suite = tmp_path / "val.yaml"
    suite.write_text(GOOD.replace("  seeds: [1, 2]\n", "  seeds: [1, 2]\n  params: {n_rooms: 0}\n"))
    code = cli.main(["trial", "--tree", "trees/consistnav.yaml", "--suite", str(suite),
                     "--out", str(tmp_path / "out"), "--no-progress"])
    _, err = capsys.readouterr()
    assert code == 1
    assert err.splitlines() == [f"{suite}:6:21: error[bad-suite]: apartment param 'n_rooms' must be an "
                                f"integer in [1, 8], got 0"]
    assert not (tmp_path / "out").exists()  # refused before the results folder is opened


def test_a_min_start_distance_no_scene_can_meet_is_an_error_at_that_key(tmp_path):
    from consistnav_bt.trials.plan import plan_trial

    suite_file = tmp_path / "val.yaml"
    suite_file.write_text(GOOD.replace("  seeds: [1, 2]\n", "  seeds: [1]\n  params: {n_rooms: 2}\n")
                          .replace("{max_steps: 200}", "{max_steps: 200, min_start_distance: 30}"))
    suite = load_suite(suite_file)
    with pytest.raises(InputError) as info:
        plan_trial(suite)
    (line,) = str(info.value).splitlines()
    assert line.startswith(f"{suite_file}:9:48: error[bad-suite]: protocol 'min_start_distance' 30 m "
                           f"cannot be met in scene 'apartment-1'")
    # left out, the default falls back to the farthest start, as it always did
    relaxed = suite_from_text(suite_file.read_text().replace(", min_start_distance: 30", ""), suite_file)
    assert len(plan_trial(relaxed)) == 3


def test_a_suite_that_is_a_device_is_refused():
    with pytest.raises(InputError) as info:
        load_suite("/dev/zero")
    assert str(info.value) == ("/dev/zero: error[bad-suite]: /dev/zero is a character device, not a "
                               "suite file; only regular files are read")


# -- the shipped suites: val for development, test and large sealed ----------------------------

def _generator_seeds() -> dict[str, set[int]]:
    from consistnav_bt import paths

    out = {}
    for f in sorted((paths.builtin("scenes") / "suites").glob("*.yaml")):
        s = load_suite(f)
        if "generator" in s.scenes:
            out[s.name] = set(s.scenes["seeds"])
    return out


def test_test_and_large_are_sealed_sized_and_on_seeds_no_other_suite_uses():
    test, large = load_suite("test"), load_suite("large")
    test2, large2 = load_suite("test2"), load_suite("large2")
    test3, large3 = load_suite("test3"), load_suite("large3")
    assert test.episode_count >= 300 and large.episode_count >= 100
    for t, lg in ((test2, large2), (test3, large3)):
        assert t.episode_count >= 300 and lg.episode_count >= 100
        assert lg.scenes["params"] == large.scenes["params"] and t.scenes["params"] == test.scenes["params"]
    for s in (test, large, load_suite("test_learned"), test2, large2, test3, large3):
        head = s.path.read_text().split("\nversion:")[0]   # the comment at the top
        assert "SEALED" in head and "ONCE" in head and "ONE commit" in head, s.path
        assert f"ablate --suite {s.name}" in head and "--resume" in head and "never" in head.lower()
    seeds = _generator_seeds()
    assert {"smoke", "val", "default", "train", "test", "large", "test2", "large2", "test3", "large3"} <= set(seeds)
    names = sorted(seeds)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            # val's and test's episodes under the old noise or the learned detector: the same seeds
            if {a, b} <= {"val", "val_independent", "val_learned"} or {a, b} == {"test", "test_learned"}:
                assert seeds[a] == seeds[b]
                continue
            assert not seeds[a] & seeds[b], f"suites {a} and {b} share seeds {sorted(seeds[a] & seeds[b])}"


@pytest.mark.parametrize("name", ["large", "large2", "large3"])
def test_large_generates_seven_room_apartments_11_to_14_m_a_side(name):
    from consistnav_bt.sim.catalog import scenes_from_suite

    large = load_suite(name)
    specs = scenes_from_suite(large.scenes, large.base_dir, str(large.path))
    assert len(specs) == large.scene_count == 34
    for spec, _ in specs:
        rects = [r.rect for r in spec.rooms]
        width = max(r[2] for r in rects) - min(r[0] for r in rects)
        depth = max(r[3] for r in rects) - min(r[1] for r in rects)
        assert len(spec.rooms) >= 7, spec.name
        assert 11.0 <= width <= 14.0 and 11.0 <= depth <= 14.0, (spec.name, width, depth)
