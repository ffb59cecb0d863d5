"""The ground-truth grid: free cells fit the agent; geodesic >= Euclidean, == in open space."""

import math

import numpy as np

from consistnav_bt.sim.generator import generate
from consistnav_bt.sim.grid import NavGrid
from consistnav_bt.sim.spec import parse_spec

OPEN = "name: open\nrooms:\n  - {name: a, type: living_room, rect: [0, 0, 8, 6]}\n"
WALLED = OPEN + "walls:\n  - [4, 0, 4, 5]\n"


def test_free_cells_clear_the_agent():
    spec = generate(3)
    grid = NavGrid.from_spec(spec)
    from consistnav_bt.sim.geometry import BoxSet, points_boxes_distance

    pts = grid.free_xy()
    assert len(pts) > 1000
    d = points_boxes_distance(pts, BoxSet(spec.obstacle_boxes()))
    assert (d > grid.agent_radius).all()


def test_geodesic_equals_euclidean_in_open_space():
    grid = NavGrid.from_spec(parse_spec(OPEN))
    rng = np.random.default_rng(0)
    for _ in range(40):
        a, b = rng.uniform([0.5, 0.5], [7.5, 5.5], size=(2, 2))
        euc = float(np.hypot(*(a - b)))
        geo = grid.distance(a, b)
        # b is measured at its cell centre: up to half a cell diagonal of slack, plus FMM error
        assert abs(geo - euc) <= 0.04 + 0.01 * euc, (a, b, geo, euc)


def test_geodesic_at_least_euclidean_everywhere():
    for spec in (generate(1), generate(2, n_rooms=5), parse_spec(WALLED)):
        grid = NavGrid.from_spec(spec)
        pts = grid.free_xy()
        rng = np.random.default_rng(1)
        for _ in range(6):
            a = pts[rng.integers(len(pts))]
            field = grid.geodesic_from(a)
            ok = np.isfinite(field) & grid.free
            ii, jj = np.nonzero(ok)
            euc = np.hypot(*(grid.xy(ii, jj) - a).T)
            assert (field[ii, jj] >= euc - 0.02).all()


def test_wall_forces_a_detour():
    grid = NavGrid.from_spec(parse_spec(WALLED))
    a, b = (3.0, 1.0), (5.0, 1.0)
    # exact: tangent to the inflated wall-end corner (radius 0.18 around (3.95, 5.05)), the arc
    # over it, 0.1 m across the wall top, and the mirror image down to b
    c, r = (3.95, 5.05), 0.18
    d = math.hypot(c[0] - a[0], c[1] - a[1])
    tangent = math.sqrt(d * d - r * r)
    phi = math.atan2(c[1] - a[1], c[0] - a[0])        # direction a -> corner
    arc = r * (phi + math.pi / 2 - math.acos(r / d))  # tangent point round to the top of the circle
    exact = 2 * (tangent + arc) + 0.1
    geo = grid.distance(a, b)
    assert exact - 0.03 <= geo <= exact * 1.03  # fast marching runs ~2% long around corners
    path = grid.path(a, b)
    assert path is not None and all(grid.is_free(p) for p in path)
    assert np.allclose(path[0], a, atol=0.05) and np.allclose(path[-1], b, atol=0.05)


def test_unreachable_is_inf():
    spec = parse_spec(OPEN + "  - {name: b, type: bathroom, rect: [8, 0, 10, 2]}\n")
    grid = NavGrid.from_spec(spec)
    assert math.isinf(grid.distance((1, 1), (9, 1)))
    assert not grid.is_free((4, 0.1)) and grid.is_free((4, 3))
