"""The general world's grid (aavsim.terrain): lookups, the river's level and reach, line of sight."""

from __future__ import annotations

import numpy as np
import pytest

from aavsim import terrain, world
from aavsim.config import load_scenario, scenario_from_dict

RNG = np.random.default_rng(12)


def v_grid(cell: float = 1.0, centreline: list[list[float]] | None = None) -> terrain.TerrainGrid:
    """The paper's V (slopes 0.1) sampled on a grid, its river along p = 0 unless given."""
    p = np.arange(-100.0, 100.0 + cell / 2, cell)
    q = np.arange(-400.0, 150.0 + cell / 2, cell)
    z = 0.1 * np.abs(np.broadcast_to(p, (len(q), len(p))))
    line = [[0.0, 150.0], [0.0, -400.0]] if centreline is None else centreline
    return terrain.build_grid(p, q, z, line)


@pytest.fixture(scope="module")
def meander() -> terrain.TerrainGrid:
    g = load_scenario("meander").terrain.grid
    assert g is not None
    return g


def test_compiled_lookups_equal_the_numpy_reference_bit_for_bit(meander: terrain.TerrainGrid) -> None:
    p = RNG.uniform(-170.0, 170.0, 5000)  # beyond the map too (clamped)
    q = RNG.uniform(-470.0, 170.0, 5000)
    d = RNG.uniform(0.5, 6.0, 5000)
    for layer in (terrain.Z, terrain.E, terrain.T, terrain.TP, terrain.TQ):
        got = terrain.sample(meander, layer, p, q)
        np.testing.assert_array_equal(got, terrain.sample_numpy(meander.layers[layer], meander.geometry, p, q))
    np.testing.assert_array_equal(terrain.depth(meander, p, q, d), terrain.depth_numpy(meander, p, q, d))
    a = np.column_stack([p[:500], q[:500], RNG.uniform(0.0, 10.0, 500)])
    b = np.column_stack([p[500:1000], q[500:1000], RNG.uniform(-3.0, 5.0, 500)])
    los = terrain.line_of_sight(meander, a, b)
    np.testing.assert_array_equal(los, terrain.line_of_sight_numpy(meander, a, b))
    assert 0 < los.sum() < len(los)  # both answers occur


def test_bilinear_is_exact_at_nodes_and_linear_between() -> None:
    g = v_grid(2.0)
    np.testing.assert_array_equal(g.elevation(g.p_nodes, np.full(g.p_nodes.shape, 10.0)),
                                  0.1 * np.abs(g.p_nodes))
    assert g.elevation(3.0, 0.0) == pytest.approx(0.3, abs=1e-12)


def test_the_v_as_a_grid_with_a_straight_centreline_is_the_papers_river() -> None:
    g = v_grid()
    s = load_scenario("I")
    p = RNG.uniform(-100.0, 100.0, 4000)
    q = RNG.uniform(-400.0, 150.0, 4000)
    d = RNG.uniform(1.0, 8.0, 4000)
    np.testing.assert_allclose(terrain.depth(g, p, q, d), world.river_depth(s.terrain, p, None, d), atol=1e-12)
    np.testing.assert_allclose(g.tangent(p, q), np.broadcast_to([0.0, -1.0], (4000, 2)), atol=1e-12)


def test_a_v_with_a_centreline_runs_the_grid_world_and_matches_the_analytic_v() -> None:
    grid_s = scenario_from_dict({"river": {"centreline_m": [[0.0, 150.0], [0.0, -400.0]]}}, "<t>")
    v_s = scenario_from_dict({}, "<t>")
    assert grid_s.terrain.grid is not None and v_s.terrain.grid is None
    p = RNG.uniform(-100.0, 100.0, 1000)
    q = RNG.uniform(-400.0, 150.0, 1000)
    for d in (2.0, 5.0, 7.5):
        np.testing.assert_allclose(world.current_velocity(grid_s.terrain, grid_s.river, p, q, d),
                                   world.current_velocity(v_s.terrain, v_s.river, p, q, d), atol=1e-9)
    state = np.column_stack([p, q, RNG.uniform(0.0, 3.0, 1000), RNG.uniform(-3.0, 3.0, 1000)])
    ctrl = np.column_stack([RNG.uniform(-1.0, 1.0, 1000), RNG.uniform(-0.6, 0.6, 1000)])
    a = world.WorldModel.truth(grid_s).step_vehicles(state, ctrl, 5.0)
    b = world.WorldModel.truth(v_s).step_vehicles(state, ctrl, 5.0)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_a_disconnected_low_spot_does_not_flood() -> None:
    p = np.arange(-50.0, 50.5, 1.0)
    q = np.arange(-50.0, 50.5, 1.0)
    pp, qq = np.meshgrid(p, q)
    z = 0.1 * np.abs(pp)
    pit = np.hypot(pp - 45.0, qq) < 3.0  # a pit with its floor at 3 m on the east bank, rim 4.2 m
    z = np.where(pit, 3.0, z)
    g = terrain.build_grid(p, q, z, [[0.0, 50.0], [0.0, -50.0]])
    assert g.depth(45.0, 0.0, 3.2) == 0.0  # the level is above the pit's floor, but it is cut off
    assert g.depth(31.0, 0.0, 3.2) == pytest.approx(0.1, abs=1e-9)  # the channel's own bank floods
    # once the water overtops the rim (4.2 m) the pit fills to the level
    assert g.depth(45.0, 0.0, 4.3) == pytest.approx(1.3, abs=1e-9)


def test_the_level_follows_a_sloping_bed_at_normal_depth() -> None:
    p = np.arange(-50.0, 50.5, 1.0)
    q = np.arange(-200.0, 0.5, 1.0)
    pp, qq = np.meshgrid(p, q)
    z = 0.1 * np.abs(pp) + 0.01 * qq  # the valley falls 2 m toward the south
    g = terrain.build_grid(p, q, z, [[0.0, 0.0], [0.0, -200.0]])
    for qk in (-10.0, -100.0, -190.0):
        assert g.depth(0.0, qk, 1.5) == pytest.approx(1.5, abs=1e-9)  # d_ref above the bed everywhere
        assert g.depth(20.0, qk, 1.5) == 0.0  # 2 m above its own bed: dry


def test_flood_threshold_is_the_minimax_path() -> None:
    e = np.array([[0.0, 5.0, 1.0],
                  [9.0, 9.0, 2.0],
                  [9.0, 9.0, 0.5]])
    seeds = np.zeros_like(e, dtype=bool)
    seeds[0, 0] = True
    t = terrain.flood_threshold(e, seeds)
    np.testing.assert_array_equal(t, [[0.0, 5.0, 5.0], [9.0, 9.0, 5.0], [9.0, 9.0, 5.0]])


def test_compiled_flood_equals_the_heapq_reference(meander: terrain.TerrainGrid) -> None:
    e = meander.layers[terrain.E][::3, ::3].copy()
    seeds = np.zeros(e.shape, dtype=bool)
    seeds[-1, e.shape[1] // 2] = True
    seeds[RNG.integers(0, e.shape[0], 5), RNG.integers(0, e.shape[1], 5)] = True
    np.testing.assert_array_equal(terrain.flood_threshold(e, seeds), terrain.flood_threshold_reference(e, seeds))


def test_line_of_sight_over_a_ridge() -> None:
    p = np.arange(-20.0, 20.5, 1.0)
    q = np.arange(-20.0, 20.5, 1.0)
    pp, _ = np.meshgrid(p, q)
    z = np.where(np.abs(pp) < 2.0, 4.0, 0.0)  # a 4 m wall along q at p = 0
    g = terrain.build_grid(p, q, z, [[-15.0, 20.0], [-15.0, -20.0]])
    a = np.array([[-10.0, 0.0, 2.0], [-10.0, 0.0, 9.0], [-10.0, 0.0, 2.0]])
    b = np.array([[10.0, 0.0, 2.0], [10.0, 0.0, 2.0], [-5.0, 5.0, 0.5]])
    np.testing.assert_array_equal(terrain.line_of_sight(g, a, b), [False, True, True])
