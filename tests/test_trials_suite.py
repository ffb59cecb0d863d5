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
