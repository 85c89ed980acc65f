"""The procedural river valley (:mod:`aavsim.procedural`): seeded, deterministic, a channel that runs
downhill and is the lowest part of the valley, bluffs on the inside of the bends."""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pytest
from scipy.spatial import cKDTree

from aavsim.procedural import DEFAULTS, ProceduralValley, generate_valley

CELL = 2.0
P = np.arange(-150.0, 150.0 + CELL / 2, CELL)
Q = np.arange(-400.0, 150.0 + CELL / 2, CELL)
W = DEFAULTS["channel_width_m"]
G = DEFAULTS["valley_gradient"]


@cache
def _cached(seed: int, items: tuple[tuple[str, float], ...]) -> ProceduralValley:
    return generate_valley(P, Q, seed=seed, **{**DEFAULTS, **dict(items)})


def _valley(seed: int = 7, **overrides: float) -> ProceduralValley:
    return _cached(seed, tuple(sorted(overrides.items())))


def _distance(valley: ProceduralValley, pts: np.ndarray) -> np.ndarray:
    """Distance of points from the returned centreline (its vertices, every ≤ half a cell)."""
    d, _ = cKDTree(valley.centreline_m).query(pts)
    return np.asarray(d)


def _nearest_nodes(valley: ProceduralValley) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of the node nearest each centreline point inside the map."""
    c = valley.centreline_m
    inside = (c[:, 0] >= P[0]) & (c[:, 0] <= P[-1]) & (c[:, 1] >= Q[0]) & (c[:, 1] <= Q[-1])
    i = np.rint((c[inside, 0] - P[0]) / CELL).astype(int)
    j = np.rint((c[inside, 1] - Q[0]) / CELL).astype(int)
    return j, i


def test_same_arguments_give_the_same_bits() -> None:
    a = generate_valley(P, Q, seed=3, **DEFAULTS)
    b = generate_valley(P, Q, seed=3, **DEFAULTS)
    for name in ("z", "centreline_m", "bluffs_m", "bend_apices_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.z.shape == (Q.size, P.size) and a.z.dtype == np.float64


def test_the_seed_changes_the_grid() -> None:
    a, b = _valley(0), _valley(1)
    assert not np.array_equal(a.z, b.z)
    # The phase moves the meanders, not only the roughness.
    assert not np.array_equal(a.centreline_m, b.centreline_m)
    flat_a, flat_b = _valley(0, roughness_amplitude_m=0.0), _valley(1, roughness_amplitude_m=0.0)
    assert np.abs(flat_a.z - flat_b.z).max() > 1.0


@pytest.mark.parametrize("omega", [1.0, 1.7])
def test_the_centreline_spans_the_map_upstream_first(omega: float) -> None:
    c = _valley(max_deflection_rad=omega).centreline_m
    assert c.ndim == 2 and c.shape[1] == 2
    assert c[0, 1] >= Q[-1] and c[-1, 1] <= Q[0]
    step = np.hypot(*np.diff(c, axis=0).T)
    assert step.max() <= CELL / 2 + 1e-12 and step.min() > 0.0
    if omega < math.pi / 2:
        # It enters at centre_p on the north edge and only ever heads south.
        np.testing.assert_allclose(c[0], (DEFAULTS["centre_p_m"], Q[-1]), atol=1e-12)
        assert np.all(np.diff(c[:, 1]) < 0.0)
    else:
        # A gooseneck: part of each bend runs north.
        assert np.any(np.diff(c[:, 1]) > 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("omega", [1.0, 1.7])
def test_the_bed_under_the_centreline_runs_downhill(seed: int, omega: float) -> None:
    valley = _valley(seed, max_deflection_rad=omega)
    j, i = _nearest_nodes(valley)
    bed = valley.z[j, i]
    assert np.diff(bed).max() <= 1e-9
    # It is the channel's bed (D below the down-valley datum) and it falls with the valley.
    depth = DEFAULTS["channel_depth_m"]
    np.testing.assert_allclose(bed, G * (Q[j] - Q[0]) - depth, atol=G * W)
    assert bed[0] - bed[-1] > 0.9 * G * (Q[-1] - Q[0])


@pytest.mark.parametrize("seed", [0, 5])
def test_bluffs_stand_on_the_inside_of_the_bends(seed: int) -> None:
    valley = _valley(seed)
    h, radius = DEFAULTS["bluff_height_m"], DEFAULTS["bluff_radius_m"]
    apices, bluffs, c = valley.bend_apices_m, valley.bluffs_m, valley.centreline_m
    assert apices.shape[0] >= 2 and bluffs.shape == (apices.shape[0], 3)
    np.testing.assert_array_equal(bluffs[:, 2], h)
    pp, qq = np.meshgrid(P, Q)
    nodes = np.stack([pp.ravel(), qq.ravel()], axis=1)
    d = _distance(valley, nodes).reshape(pp.shape)
    checked = 0
    for apex, bluff in zip(apices, bluffs, strict=True):
        # Inside: toward the centre of curvature (left of travel when the channel turns left).
        k = int(np.argmin(np.hypot(*(c - apex).T)))
        before, after = c[k] - c[max(k - 10, 0)], c[min(k + 10, len(c) - 1)] - c[k]
        turn = before[0] * after[1] - before[1] * after[0]
        left = np.array([-after[1] - before[1], after[0] + before[0]])
        assert math.copysign(1.0, turn) * float(np.dot(bluff[:2] - apex, left)) > 0.0
        # Its peak stands h above the floodplain level where it stands.
        near = np.hypot(pp - bluff[0], qq - bluff[1]) < radius / 3
        if not near.any():
            continue
        peak = np.unravel_index(np.argmax(np.where(near, valley.z, -np.inf)), pp.shape)
        floodplain = G * (Q[peak[0]] - Q[0]) + DEFAULTS["floodplain_cross_slope"] * (d[peak] - W / 2)
        assert valley.z[peak] - floodplain >= 0.9 * h
        checked += 1
    assert checked >= 2


def test_bluffs_only_raise_the_terrain_and_keep_out_of_the_channel() -> None:
    with_bluffs, without = _valley(5), _valley(5, bluff_height_m=0.0)
    assert without.bluffs_m.shape == (0, 3)
    raised = with_bluffs.z - without.z
    assert raised.min() >= 0.0 and raised.max() > 0.5 * DEFAULTS["bluff_height_m"]
    pp, qq = np.meshgrid(P, Q)
    d = _distance(with_bluffs, np.stack([pp.ravel(), qq.ravel()], axis=1)).reshape(pp.shape)
    assert np.all(raised[d < 1.2 * W / 2 - CELL] == 0.0)


def test_the_channel_is_the_lowest_part_of_each_row() -> None:
    valley = _valley(4)
    c = valley.centreline_m
    centre_p = np.interp(Q, c[::-1, 1], c[::-1, 0])
    lowest = P[np.argmin(valley.z, axis=1)]
    assert np.abs(lowest - centre_p).max() <= W / 2


def test_the_cross_section_follows_the_distance_from_the_channel() -> None:
    smooth = _valley(2, roughness_amplitude_m=0.0, bluff_height_m=0.0)
    rough = _valley(2, bluff_height_m=0.0)
    pp, qq = np.meshgrid(P, Q)
    d = _distance(smooth, np.stack([pp.ravel(), qq.ravel()], axis=1)).reshape(pp.shape)
    rel = smooth.z - G * (qq - Q[0])
    # Away from the map's ends (where the channel beyond the map is nearer than the one inside).
    mid = (qq > Q[0] + 110.0) & (qq < Q[-1] - 110.0)
    half, fp, wall = W / 2, DEFAULTS["floodplain_width_m"], DEFAULTS["wall_height_m"]
    out = np.maximum(d - half, 0.0)
    ramp = np.clip((out - fp) / (1.5 * wall / DEFAULTS["wall_slope"]), 0.0, 1.0)
    dry = DEFAULTS["floodplain_cross_slope"] * np.minimum(out, fp) + wall * ramp * ramp * (3.0 - 2.0 * ramp)
    np.testing.assert_allclose(rel[mid & (d > half)], dry[mid & (d > half)], atol=0.01)
    bed = half - DEFAULTS["bank_width_m"]
    np.testing.assert_allclose(rel[mid & (d < bed)], -DEFAULTS["channel_depth_m"], atol=G * W)
    assert rel[mid & (d > half + fp + 1.5 * wall / DEFAULTS["wall_slope"] + CELL)].min() == pytest.approx(
        DEFAULTS["floodplain_cross_slope"] * fp + wall)
    # The roughness is damped to nothing inside the channel and present outside it.
    noise = rough.z - smooth.z
    assert np.all(noise[d < half - CELL] == 0.0)
    assert np.abs(noise[d > W + CELL]).max() > 0.5 * DEFAULTS["roughness_amplitude_m"]
    assert np.abs(noise).max() <= DEFAULTS["roughness_amplitude_m"]


def test_a_straight_channel_has_no_bends() -> None:
    valley = _valley(1, max_deflection_rad=0.0)
    assert valley.bend_apices_m.shape == (0, 2) and valley.bluffs_m.shape == (0, 3)
    np.testing.assert_allclose(valley.centreline_m[:, 0], DEFAULTS["centre_p_m"], atol=1e-12)


@pytest.mark.parametrize(("p_nodes", "message"), [
    (np.array([0.0]), "at least 2"),
    (np.array([2.0, 1.0, 0.0]), "ascending"),
    (np.array([0.0, 1.0, 3.0]), "equally spaced"),
    (np.zeros((2, 2)), "1-D"),
    (np.array([0.0, np.nan]), "finite"),
])
def test_bad_nodes_are_refused(p_nodes: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        generate_valley(p_nodes, Q, seed=0, **DEFAULTS)
    with pytest.raises(ValueError, match=message):
        generate_valley(P, p_nodes, seed=0, **DEFAULTS)


def test_a_deflection_past_the_curves_limit_is_refused() -> None:
    kwargs: dict[str, Any] = {**DEFAULTS, "max_deflection_rad": 2.5}
    with pytest.raises(ValueError, match="max_deflection_rad"):
        generate_valley(P, Q, seed=0, **kwargs)
