"""Hull strikes: a hull that meets the terrain or a victim is counted and its peaks kept apart,
without leaving the totals, the same by the compiled step loop, the Python loop and the Python
reference."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
import pytest

from aavsim.config import scenario_from_dict
from aavsim.physics import MujocoTruth

#: The small V of ``tests/test_mujoco_truth.py``: a vehicle on the west bank facing east.
SMALL = {
    "name": "small",
    "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 40.0]},
    "river": {"depth_ref_m": 2.0, "depth_walk_var_m2": 0.0},
    "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": 0.0}],
    "targets": [{"p_m": 5.0, "q_m": 20.0}],
}
KEYS = ("terrain_strikes", "peak_terrain_strike_force_N", "peak_terrain_strike_accel_mps2", "victim_strikes",
        "peak_victim_strike_force_N", "peak_victim_strike_accel_mps2")


def _victim_ahead(t: MujocoTruth) -> None:
    """The victim just ahead of the bow at mid-hull height, lying across the heading, and the
    vehicle moving at 3 m/s towards it: the bow strikes it within two steps."""
    d, v, h = t.data, t.arena.vehicles[0], t.arena.victims[0]
    x = d.qpos[v.qpos_adr:v.qpos_adr + 3].copy()
    d.qpos[h.qpos_adr:h.qpos_adr + 3] = x + np.array([v.hull_half_extents_m[0] + 0.3, 0.0, 0.0])
    d.qpos[h.qpos_adr + 3:h.qpos_adr + 7] = (math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4))
    d.qvel[h.dof_adr:h.dof_adr + 6] = 0.0
    d.qvel[v.dof_adr] = 3.0


def _upside_down(t: MujocoTruth) -> None:
    """The vehicle turned over, its deck 5 cm above the bank: it lands on its hull."""
    d, v = t.data, t.arena.vehicles[0]
    x = d.qpos[v.qpos_adr:v.qpos_adr + 3]
    ground = t.scenario.terrain.slope_west * -x[0]
    x[2] = ground + v.hull_center_m[2] + v.hull_half_extents_m[2] + 0.05
    d.qpos[v.qpos_adr + 3:v.qpos_adr + 7] = (0.0, 1.0, 0.0, 0.0)
    d.qvel[v.dof_adr:v.dof_adr + 6] = 0.0


def _episode(monkeypatch: pytest.MonkeyPatch, mode: str, setup: Any, periods: int = 2) -> dict[str, Any]:
    monkeypatch.setattr(MujocoTruth, "compiled", mode != "python")
    monkeypatch.setattr(MujocoTruth, "raw_steps", mode in ("fused", "raw"))
    monkeypatch.setattr(MujocoTruth, "fused", mode == "fused")
    t = MujocoTruth(scenario_from_dict(SMALL, "<test>"), np.random.default_rng(0))
    if setup is not None:
        setup(t)
        mujoco.mj_forward(t.model, t.data)
    for _ in range(periods):
        t.step(np.zeros((1, 2)), np.array([True]), np.array([False]))
    diag = t.diagnostics()
    t.close()
    return diag


@pytest.mark.parametrize(("setup", "kind"), [(_victim_ahead, "victim"), (_upside_down, "terrain")])
def test_a_hull_strike_is_counted_and_its_peaks_kept_apart_within_the_totals(
        monkeypatch: pytest.MonkeyPatch, setup: Any, kind: str) -> None:
    diags = [_episode(monkeypatch, mode, setup) for mode in ("fused", "raw", "loop", "python")]
    assert diags[0] == diags[1] == diags[2] == diags[3]
    diag = diags[0]
    other = "terrain" if kind == "victim" else "victim"
    assert diag[f"{kind}_strikes"] == 1 and diag[f"{other}_strikes"] == 0
    assert diag[f"peak_{kind}_strike_force_N"] > 0.0 and diag[f"peak_{other}_strike_force_N"] == 0.0
    a = diag[f"peak_{kind}_strike_accel_mps2"]
    assert 0.0 < a <= diag["peak_accel_no_collision_mps2"] <= diag["peak_accel_mps2"]  # not taken out
    assert diag[f"peak_{other}_strike_accel_mps2"] == 0.0


def test_driving_on_the_wheels_strikes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """Wheels on the ground, the fender and a victim far away are no strike."""
    monkeypatch.setattr(MujocoTruth, "compiled", True)
    t = MujocoTruth(scenario_from_dict(SMALL, "<test>"), np.random.default_rng(0))
    for _ in range(4):
        t.step(np.array([[1.0, 0.0]]), np.array([True]), np.array([False]))
    diag = t.diagnostics()
    t.close()
    assert all(diag[k] == 0 for k in KEYS), {k: diag[k] for k in KEYS}
    assert diag["peak_contact_force_N"] > 0.0


def test_the_meanders_worst_episode_is_a_hull_running_over_a_victim() -> None:
    """Meander, greedy, seed 31 (MuJoCo world): at t = 34.98 s a vehicle at 4.2 m/s runs its hull
    over a victim it has not yet rescued (1.1 m from its centre, inside the 5 m rescue radius
    between two 1 s checks), wedging it against the bed: the episode's peak contact (4.1 W) and
    own acceleration (8.7 g) are that strike's, and no hull touches the terrain."""
    from aavsim.config import load_scenario
    from aavsim.sim.episode import run_episode

    s = load_scenario("meander")
    ph = run_episode(s, "greedy", "mujoco", 31, max_steps=36).physics
    assert ph is not None
    weight = s.physics.vehicle_mass_kg * 9.81
    assert ph["victim_strikes"] == 1 and ph["terrain_strikes"] == 0 and ph["vehicle_contacts"] == 0
    assert ph["peak_victim_strike_accel_mps2"] == ph["peak_accel_no_collision_mps2"] > 2.0 * 9.81
    assert ph["peak_contact_force_N"] > 3.0 * weight and ph["peak_contact_body"] == "aav_2/chassis"
    assert ph["peak_victim_strike_force_N"] >= ph["peak_contact_force_N"]  # the strike's total
