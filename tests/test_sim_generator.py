"""The apartment generator: deterministic, every room reachable, furniture where it belongs."""

import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.grid import NavGrid, unreachable_rooms
from consistnav_bt.sim.spec import object_inside, object_wall_overlap
from consistnav_bt.task import TARGET_CATEGORIES as TARGETS

SEEDS = range(12)


def test_same_seed_same_hash_different_seeds_differ():
    assert generate(5).hash() == generate(5).hash()
    assert generate(5, n_rooms=3).hash() == generate(5, n_rooms=3).hash()
    assert generate(5).hash() != generate(5, n_rooms=3).hash()
    hashes = {generate(s).hash() for s in SEEDS}
    assert len(hashes) == len(SEEDS)


@pytest.mark.parametrize("params", [{}, {"n_rooms": 1}, {"n_rooms": 2}, {"n_rooms": 6, "size_range": [8, 11]},
                                    {"furniture_density": 1.0, "distractor_rate": 1.0}])
def test_every_room_reachable_and_objects_inside(params):
    for seed in SEEDS:
        spec = generate(seed, **params)
        assert len(spec.rooms) == params.get("n_rooms", 4)
        grid = NavGrid.from_spec(spec)
        assert unreachable_rooms(spec, grid) == [], (seed, params)
        walls = spec.wall_boxes()
        for o in spec.objects:
            assert object_inside(o, spec.rooms, spec.bounds), (seed, o)
            assert object_wall_overlap(o, walls) is None, (seed, o)


def test_furniture_by_room_type():
    seen = set()
    for seed in range(20):
        spec = generate(seed)
        rooms = {r.name: r.type for r in spec.rooms}
        for o in spec.objects:
            seen.add(o.category)
            if o.category == "toilet":
                assert rooms[o.room] == "bathroom"
            if o.category == "bed":
                assert rooms[o.room] == "bedroom"
            if o.category in ("sofa", "tv_monitor"):
                assert rooms[o.room] == "living_room"
    assert set(TARGETS) <= seen
    assert {"armchair", "bench", "picture", "decor_plant", "cabinet", "table"} <= seen


def test_chairs_stand_by_tables():
    for seed in range(10):
        spec = generate(seed)
        tables = [o for o in spec.objects if o.category == "table"]
        for table in tables:
            near = [o for o in spec.objects if o.category == "chair" and o.room == table.room
                    and abs(o.center[0] - table.center[0]) + abs(o.center[1] - table.center[1]) < 1.6]
            assert near, (seed, table)


def test_sizes_and_colours_vary():
    sofas = [o for s in range(15) for o in generate(s).objects if o.category == "sofa"]
    assert len({o.size for o in sofas}) > 5 and len({o.color for o in sofas}) > 1


@pytest.mark.parametrize("params, needle", [({"n_rooms": 0}, "n_rooms"), ({"rooms": 3}, "unknown"),
                                            ({"size_range": [5]}, "size_range"),
                                            ({"distractor_rate": 2}, "distractor_rate")])
def test_bad_params(params, needle):
    with pytest.raises(InputError) as info:
        generate(1, **params)
    assert info.value.code == "bad-param" and needle in info.value.message
