"""Scene spec loading: a good spec loads, and each kind of bad input is one positioned error."""

import math
from pathlib import Path

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.sim.spec import load_spec, parse_spec

GOOD = """\
version: 1
name: two
rooms:
  - {name: a, type: living_room, rect: [0, 0, 4, 3]}
  - {name: b, type: bedroom, rect: [4, 0, 7, 3]}
doors:
  - {at: [4, 1.5], width: 0.9}
objects:
  - {category: sofa, center: [2, 2.5], yaw: -90}
  - {category: bed, center: [5.9, 1.5], size: [1.4, 2.0, 1.0], yaw: 180}
"""


def err(text: str) -> InputError:
    with pytest.raises(InputError) as info:
        parse_spec(text, "spec.yaml")
    return info.value


def test_good_spec_loads_and_hashes_stably():
    spec = parse_spec(GOOD, "spec.yaml")
    assert [r.name for r in spec.rooms] == ["a", "b"]
    assert [o.category for o in spec.objects] == ["sofa", "bed"]
    assert spec.objects[1].room == "b" and math.isclose(spec.objects[0].yaw, -math.pi / 2)
    assert spec.hash() == parse_spec(GOOD, "other.yaml").hash()
    # the shared wall x = 4 is cut by the door: two pieces with a 0.9 m clear gap
    pieces = sorted((w.y0, w.y1) for w in spec.wall_segments() if not w.horizontal and abs(w.x0 - 4) < 1e-9)
    assert len(pieces) == 2
    gap = (pieces[1][0] - spec.wall_thickness / 2) - (pieces[0][1] + spec.wall_thickness / 2)
    assert gap == pytest.approx(0.9)


SPECS = Path(__file__).resolve().parents[1] / "scenes" / "specs"


def test_builtin_specs_load():
    assert list(SPECS.glob("*.yaml"))
    for path in sorted(SPECS.glob("*.yaml")):
        spec = load_spec(path)
        assert spec.objects, path


def test_overlapping_walls():
    e = err(GOOD.replace("doors:", "walls:\n  - [1, 1, 3, 1]\n  - [2, 1, 3.5, 1]\ndoors:"))
    assert (e.file, e.line, e.col, e.code) == ("spec.yaml", 8, 5, "overlapping-walls")
    assert "merge them" in e.message
    assert str(e).startswith("spec.yaml:8:5: error[overlapping-walls]: ")


def test_wall_on_a_room_edge_overlaps():
    e = err(GOOD.replace("doors:", "walls:\n  - [0, 3, 2, 3]\ndoors:"))
    assert (e.line, e.code) == (7, "overlapping-walls") and "room 'a'" in e.message


def test_overlapping_rooms():
    e = err(GOOD.replace("rect: [4, 0, 7, 3]", "rect: [3, 0, 7, 3]"))
    assert (e.line, e.col, e.code) == (5, 36, "overlapping-rooms")


def test_object_outside_the_apartment():
    e = err(GOOD.replace("center: [2, 2.5]", "center: [2, 3.3]"))
    assert (e.line, e.col, e.code) == (9, 30, "object-outside")
    assert "move it inside" in e.message


def test_object_cutting_into_a_wall():
    e = err(GOOD.replace("center: [5.9, 1.5]", "center: [5.0, 1.5]"))
    assert (e.line, e.code) == (10, "object-in-wall")


def test_unknown_category_suggests_the_fix():
    e = err(GOOD.replace("category: sofa", "category: soffa"))
    assert (e.line, e.col, e.code) == (9, 16, "unknown-category")
    assert "did you mean 'sofa'" in e.message


@pytest.mark.parametrize("bad, what", [("abc", "must be a number"), (".nan", "finite"), ("-1.0", "> 0")])
def test_bad_numbers(bad, what):
    e = err(GOOD.replace("size: [1.4, 2.0, 1.0]", f"size: [1.4, {bad}, 1.0]"))
    assert (e.line, e.code) == (10, "bad-number") and what in e.message


def test_non_axis_aligned_wall():
    e = err(GOOD.replace("doors:", "walls:\n  - [1, 1, 2, 2]\ndoors:"))
    assert (e.line, e.code) == (7, "bad-wall")


def test_door_off_any_wall():
    e = err(GOOD.replace("at: [4, 1.5]", "at: [3, 1.5]"))
    assert (e.line, e.code) == (7, "door-off-wall")


def test_unknown_key_and_yaml_syntax():
    e = err(GOOD.replace("rooms:", "roms: []\nrooms:"))
    assert (e.line, e.col, e.code) == (3, 1, "unknown-key") and "did you mean 'rooms'" in e.message
    e = err("name: [unclosed\n")
    assert e.code == "yaml" and e.line is not None


def test_start_inside_furniture():
    e = err(GOOD + "start: [2, 2.5, 0]\n")
    assert e.code == "bad-start" and e.line == 11


def test_round_trip_through_to_dict():
    from consistnav_bt.sim.spec import spec_from_dict

    spec = parse_spec(GOOD, "spec.yaml")
    assert spec_from_dict(spec.to_dict()).hash() == spec.hash()


def test_missing_file():
    with pytest.raises(InputError) as info:
        load_spec("/nonexistent/spec.yaml")
    assert info.value.code == "no-file"
