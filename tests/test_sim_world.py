"""The pybullet world: FORWARD never crosses a wall or furniture, depth is metric, seg is ids."""

import math

import numpy as np
import pybullet as pb
import pytest

from consistnav_bt.errors import InputError
from consistnav_bt.interfaces import CameraSpec
from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance
from consistnav_bt.sim.grid import NavGrid
from consistnav_bt.sim.spec import parse_spec
from consistnav_bt.sim.world import PyBulletWorld
from consistnav_bt.task import FORWARD, LEFT, RIGHT, STOP

ROOM = "name: box\nrooms:\n  - {name: a, type: living_room, rect: [0, 0, 6, 4]}\n"


def crossed(spec, p0, p1, radius) -> bool:
    """Independent of the world's segment test: dense samples along the move."""
    t = np.linspace(0.0, 1.0, 101)[:, None]
    pts = np.asarray(p0)[None, :] * (1 - t) + np.asarray(p1)[None, :] * t
    return bool((points_boxes_distance(pts, BoxSet(spec.obstacle_boxes())) <= radius - 1e-9).any())


def pybullet_penetrates(world) -> bool:
    """pybullet's own opinion: does the agent cylinder overlap any other body?"""
    c = world.client
    for uid in range(pb.getNumBodies(physicsClientId=c)):
        if uid == world.agent_uid:
            continue
        for cp in pb.getClosestPoints(world.agent_uid, uid, 0.0, physicsClientId=c):
            if cp[8] < -1e-4:
                return True
    return False


@pytest.mark.parametrize("seed", [0, 1])
def test_forward_never_enters_an_obstacle_random(seed):
    """Many random starts hugging walls and furniture, random headings, FORWARD after FORWARD."""
    spec = generate(seed, furniture_density=1.0, distractor_rate=1.0)
    grid = NavGrid.from_spec(spec)
    rng = np.random.default_rng(seed)
    near = np.nonzero(grid.free & (grid.clearance < grid.agent_radius + 0.3))
    blocked = moved = 0
    with PyBulletWorld(spec, CameraSpec(width=16, height=12)) as world:
        for _ in range(120):
            k = rng.integers(len(near[0]))
            x, y = grid.xy(near[0][k], near[1][k])
            world.set_start((x, y, rng.uniform(-math.pi, math.pi)))
            world.reset()
            for _ in range(6):
                before = world.pose
                obs = world.step(FORWARD)
                after = world.pose
                if obs.collided:
                    blocked += 1
                    assert np.array_equal(before, after)  # no sliding: not moved at all
                    world.set_start((after[0], after[1], after[2] + rng.uniform(-2, 2)))
                    world.reset()
                    continue
                moved += 1
                assert np.isclose(np.hypot(*(after[:2] - before[:2])), 0.25)
                assert not crossed(spec, before[:2], after[:2], world.agent_radius), (before, after)
                assert world.is_valid_position(after[:2])
                assert not pybullet_penetrates(world), after
    assert blocked > 50 and moved > 50


def test_step_blocks_without_sliding_at_any_angle():
    spec = parse_spec(ROOM)
    with PyBulletWorld(spec, CameraSpec(width=32, height=24)) as world:
        # 0.2 m from the east wall's face (x = 5.95): centre at 5.95 - 0.18 - 0.02
        for deg in range(-85, 86, 5):
            th = math.radians(deg)
            world.set_start((5.75, 2.0, th))
            world.reset()
            obs = world.step(FORWARD)
            reach = 0.25 * math.cos(th)
            if reach > 0.02 + 1e-6:
                assert obs.collided and np.allclose(world.pose, (5.75, 2.0, th)), deg
            else:
                assert not obs.collided and world.pose[0] <= 5.77, deg
            assert world.pose[0] + world.agent_radius < 5.95


def test_walls_are_never_crossed_through_a_thin_wall():
    """A 0.1 m wall: starts on either side at any heading; the agent stays on its side."""
    spec = parse_spec(ROOM + "walls:\n  - [3, 0, 3, 4]\n")
    rng = np.random.default_rng(7)
    with PyBulletWorld(spec, CameraSpec(width=16, height=12)) as world:
        for _ in range(150):
            side = rng.choice([-1, 1])
            world.set_start((3 + side * rng.uniform(0.231, 0.5), rng.uniform(0.4, 3.6), rng.uniform(-math.pi, math.pi)))
            world.reset()
            for _ in range(4):
                world.step(FORWARD)
                assert np.sign(world.pose[0] - 3) == side
                assert abs(world.pose[0] - 3) > 0.05 + world.agent_radius


def test_turns_in_place_and_stop():
    with PyBulletWorld(parse_spec(ROOM), CameraSpec(width=32, height=24)) as world:
        world.set_start((3, 2, 0))
        world.reset()
        world.step(LEFT)
        assert np.allclose(world.pose, (3, 2, math.radians(30)))
        world.step(RIGHT)
        world.step(RIGHT)
        assert np.allclose(world.pose, (3, 2, math.radians(-30)))
        obs = world.step(STOP)
        assert np.allclose(world.pose, (3, 2, math.radians(-30))) and obs.step == 4
        with pytest.raises(ValueError):
            world.step("JUMP")


def test_depth_of_a_known_wall_and_range_limits():
    cam = CameraSpec()
    with PyBulletWorld(parse_spec(ROOM), cam) as world:
        for x, expect in ((2.0, 3.95), (4.95, 1.0), (5.6, None)):
            world.set_start((x, 2.0, 0.0))
            obs = world.reset()
            assert obs.depth.dtype == np.float32 and obs.depth.shape == (cam.height, cam.width)
            assert obs.rgb.dtype == np.uint8 and obs.rgb.shape == (cam.height, cam.width, 3)
            row = obs.depth[cam.height // 2, cam.width // 2 - 50: cam.width // 2 + 50]  # far wall only
            if expect is None:  # 0.35 m from the wall: closer than depth_min
                assert np.isnan(row).all()
            else:
                # planar (z) depth: the whole row of a wall facing the camera reads the same
                assert np.nanmax(np.abs(row - expect)) < 0.01, (x, row[::40])
            assert (obs.seg == -1).all()  # only structure in view


def test_segmentation_names_the_instance_and_render_is_deterministic():
    spec = parse_spec(ROOM + "objects:\n  - {id: 7, category: cabinet, center: [4.5, 2.0], yaw: 180}\n")
    with PyBulletWorld(spec) as world:
        world.set_start((2.0, 2.0, 0.0))
        obs = world.reset()
        assert set(np.unique(obs.seg)) == {-1, 7}
        centre = obs.seg[obs.seg.shape[0] // 2, obs.seg.shape[1] // 2]
        assert centre == 7
        # the cabinet's front face is 2.5 - 0.225 m away
        assert abs(obs.depth[120, 160] - (4.5 - 0.225 - 2.0)) < 0.01
        again = world.reset()
        assert np.array_equal(obs.rgb, again.rgb) and np.array_equal(obs.seg, again.seg)
        assert world.instances[7].category == "cabinet"


def test_odometry_noise_is_seeded_and_truth_is_kept():
    spec = parse_spec(ROOM)
    poses = []
    for seed in (3, 3, 4):
        with PyBulletWorld(spec, CameraSpec(width=32, height=24), odometry_noise=0.2, seed=seed) as world:
            world.set_start((1.0, 2.0, 0.0))
            world.reset()
            for a in (FORWARD, FORWARD, LEFT, FORWARD):
                obs = world.step(a)
            assert np.allclose(obs.info["true_pose"], world.pose)
            poses.append(obs.pose)
    assert np.array_equal(poses[0], poses[1]) and not np.allclose(poses[0], poses[2])
    with PyBulletWorld(spec, CameraSpec(width=32, height=24)) as world:
        world.set_start((1.0, 2.0, 0.0))
        world.reset()
        obs = world.step(FORWARD)
        assert np.allclose(obs.pose, world.pose) and np.allclose(world.pose, (1.25, 2.0, 0.0))


def test_bad_start_is_an_input_error():
    with PyBulletWorld(parse_spec(ROOM), CameraSpec(width=32, height=24)) as world:
        with pytest.raises(InputError) as info:
            world.set_start((0.1, 2.0, 0.0))
        assert info.value.code == "bad-start"
