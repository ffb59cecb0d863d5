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


# -- every problem at once; a scene far beyond an apartment is an error, not a MemoryError ----

def test_several_independent_problems_are_all_reported():
    text = (GOOD.replace("type: bedroom", "type: bedrom").replace("width: 0.9", "width: 0.3")
            .replace("category: sofa", "category: soffa") + "  - {category: chair, center: [1, 1], room: c}\n"
            + "roms: []\n")
    e = err(text)
    assert [line.split(": error[")[1].split("]")[0] for line in str(e).splitlines()] == [
        "unknown-room-type", "bad-number", "unknown-category", "unknown-room", "unknown-key"]
    assert all(line.startswith("spec.yaml:") for line in str(e).splitlines())
    assert (e.line, e.code) == (5, "unknown-room-type")  # the first, for callers that read one


def test_a_check_on_an_invalid_room_is_skipped():
    # room b's rect is not numbers: the bed standing in it is not reported as outside
    e = err(GOOD.replace("rect: [4, 0, 7, 3]", "rect: [4, 0, 7, abc]"))
    assert str(e).splitlines() == ["spec.yaml:5:46: error[bad-number]: rect[3] must be a number, got 'abc'"]


@pytest.mark.parametrize("change, where", [
    (("rect: [0, 0, 4, 3]", "rect: [0, 0, 100000, 3]"), "spec.yaml:4:40:"),
    (("name: two\n", "name: two\nbounds: [0, 0, 100000, 100000]\n"), "spec.yaml:3:9:"),
])
def test_a_scene_of_100_km_is_an_error_at_that_value(change, where):
    e = err(GOOD.replace(*change))
    (line,) = str(e).splitlines()
    assert line.startswith(where + " error[scene-too-large]: ") and "at most 50 m a side" in line, line


def test_rooms_far_apart_make_the_scene_too_large_at_the_room_that_does_it():
    e = err(GOOD.replace("rect: [4, 0, 7, 3]", "rect: [60, 0, 63, 3]").replace("doors:\n  - {at: [4, 1.5], width: 0.9}\n", "")
            .replace("center: [5.9, 1.5]", "center: [61.9, 1.5]"))
    (line,) = str(e).splitlines()
    assert line.startswith("spec.yaml:5:36: error[scene-too-large]: with this, the scene spans 63 x 3 m")


def test_scenes_check_of_a_100_km_room_is_one_line(tmp_path, capsys):
    from consistnav_bt import cli

    p = tmp_path / "big.yaml"
    p.write_text("version: 1\nname: big\nrooms:\n  - {name: a, type: living_room, rect: [0, 0, 100000, 100000]}\n")
    code = cli.main(["scenes", "check", str(p)])
    _, errtext = capsys.readouterr()
    assert code == 1 and "MemoryError" not in errtext
    assert errtext.splitlines() == [f"{p}:4:40: error[scene-too-large]: room rect spans 100000 m; a scene is "
                                    f"at most 50 m a side (coordinates are metres)"]


def test_the_largest_generated_apartment_fits_the_cap():
    from consistnav_bt.sim.generator import SIZE_RANGE_LIMITS, generate
    from consistnav_bt.sim.spec import MAX_SCENE_SIDE, spec_from_dict

    spec = generate(0, n_rooms=1, size_range=[SIZE_RANGE_LIMITS[1]] * 2)
    x0, y0, x1, y1 = spec.bounds
    assert max(x1 - x0, y1 - y0) <= MAX_SCENE_SIDE
    assert spec_from_dict(spec.to_dict()).hash() == spec.hash()


def test_a_spec_through_an_alias_bomb_stops():
    bomb = "version: 1\nname: b\n" + "".join(
        f"{n}: &{n} [{','.join([p] * 9)}]\n" for n, p in zip("abcdefghi", ["1"] + [f"*{c}" for c in "abcdefgh"]))
    e = err(bomb)
    assert e.code == "yaml-too-large" and len(str(e).splitlines()) == 1
