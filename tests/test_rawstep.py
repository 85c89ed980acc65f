"""The compiled step loop (C ``mj_step`` from numba): the layout it reads, and the same physics
and diagnostics as the Python loop, bit for bit."""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np
import pytest

from aavsim.config import load_scenario, scenario_from_dict
from aavsim.errors import PhysicsError
from aavsim.physics import MujocoTruth, _rawstep

SMALL = {
    "name": "small",
    "terrain": {"p_range_m": [-45.0, 45.0], "q_range_m": [-120.0, 40.0]},
    "river": {"depth_ref_m": 2.0},
    "vehicles": [{"p_m": -30.0, "q_m": 0.0, "heading_rad": np.pi / 2},
                 {"p_m": -30.0, "q_m": 14.0, "heading_rad": -np.pi / 2}],
    "targets": [{"p_m": 5.0, "q_m": 20.0}],
}


def test_the_offsets_read_the_bindings_values_of_a_world_in_motion() -> None:
    # Checked on the probe model once per process; here on an arena after steps with contacts.
    t = MujocoTruth(load_scenario("III"), np.random.default_rng(0))
    assert t._raw is not None  # this MuJoCo build: the C loop runs by default
    controls, on = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, -0.1]]), np.ones(3, dtype=bool)
    t.step(controls, on, ~on)
    d, a = t.data, t._raw
    base = d._address
    assert d.ncon > 0 and d.nefc > 0
    assert ctypes.c_int.from_address(base + int(a[_rawstep.OFF_NCON])).value == d.ncon
    assert ctypes.c_int.from_address(base + int(a[_rawstep.OFF_NEFC])).value == d.nefc
    assert ctypes.c_void_p.from_address(base + int(a[_rawstep.OFF_EFC_FORCE])).value == d.efc_force.ctypes.data
    contact = ctypes.c_void_p.from_address(base + int(a[_rawstep.OFF_CONTACT])).value
    assert contact is not None
    geoms = [(ctypes.c_int.from_address(contact + k * int(a[_rawstep.CON_SIZE]) + int(a[_rawstep.CON_GEOM])).value,
              ctypes.c_int.from_address(contact + k * int(a[_rawstep.CON_SIZE]) + int(a[_rawstep.CON_GEOM]) + 4).value)
             for k in range(d.ncon)]
    assert geoms == [tuple(g) for g in d.contact.geom[:d.ncon].tolist()]
    efc = [ctypes.c_int.from_address(contact + k * int(a[_rawstep.CON_SIZE]) + int(a[_rawstep.CON_EFC])).value
           for k in range(d.ncon)]
    assert efc == d.contact.efc_address[:d.ncon].tolist() and max(efc) > 0
    t.close()


def _episode(scenario: Any, raw: bool, monkeypatch: pytest.MonkeyPatch, periods: int, seed: int,
             dt: float = 0.02) -> tuple[np.ndarray, dict[str, Any], tuple[Any, ...]]:
    monkeypatch.setattr(MujocoTruth, "raw_steps", raw)
    t = MujocoTruth(scenario, np.random.default_rng(seed), timestep_s=dt)
    assert (t._raw is not None) == raw
    rng = np.random.default_rng(seed + 1)
    n, m = len(scenario.vehicles), len(scenario.targets)
    rows = []
    for k in range(periods):
        controls = np.column_stack([rng.uniform(-0.5, 1.5, n), rng.uniform(-0.6, 0.6, n)])
        t.step(controls, np.arange(m) >= k // 12, rng.random(m) < 0.2)
        rows.append(np.concatenate([t.data.qpos, t.data.qvel, t.data.ctrl]))
    out = (np.array(rows), t.diagnostics(), t.vehicle_contact_events())
    t.close()
    return out


@pytest.mark.parametrize(("name", "dt"), [("III", 0.004), ("III", 0.02), ("meander", 0.02)])
def test_the_c_loop_gives_the_python_loop_s_physics_and_peaks(name: str, dt: float,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Also on a grid terrain, whose wheel planes both loops place before every step."""
    s = load_scenario(name)
    python, c = (_episode(s, raw, monkeypatch, 30, 3, dt) for raw in (False, True))
    assert np.array_equal(python[0], c[0])
    assert python[1] == c[1] and python[1]["peak_contact_force_N"] > 0.0


def test_the_c_loop_reads_a_collision_as_the_python_loop(monkeypatch: pytest.MonkeyPatch) -> None:
    # Head on at ≈ 3.5 m/s: the vehicles are near, the loop returns to Python for the touching steps.
    s = scenario_from_dict(SMALL, "<test>")

    def run(raw: bool) -> tuple[np.ndarray, dict[str, Any], tuple[Any, ...]]:
        monkeypatch.setattr(MujocoTruth, "raw_steps", raw)
        t = MujocoTruth(s, np.random.default_rng(0), timestep_s=0.01)
        rows = []
        for _ in range(8):
            t.step(np.array([(0.6, 0.0)] * 2), np.array([True]), np.array([False]))
            rows.append(t.data.qpos.copy())
        out = (np.array(rows), t.diagnostics(), t.vehicle_contact_events())
        t.close()
        return out

    python, c = run(False), run(True)
    assert c[2] and python[2] == c[2] and c[1]["vehicle_contacts"] >= 1
    assert np.array_equal(python[0], c[0]) and python[1] == c[1]


def test_a_layout_that_does_not_read_the_bindings_values_falls_back_to_the_python_loop(
        monkeypatch: pytest.MonkeyPatch) -> None:
    real = _rawstep._offsets

    def shifted(data: Any) -> tuple[int, ...] | None:
        offs = real(data)
        return None if offs is None else (offs[0] + 4, *offs[1:])

    _rawstep.layout.cache_clear()
    monkeypatch.setattr(_rawstep, "_offsets", shifted)
    try:
        assert _rawstep.layout() is None
        t = MujocoTruth(scenario_from_dict(SMALL, "<test>"), np.random.default_rng(0))
        assert t._raw is None
        t.step(np.array([(0.6, 0.0)] * 2), np.array([True]), np.array([False]))  # the Python loop
        assert t.diagnostics()["peak_contact_force_N"] > 0.0
        t.close()
    finally:
        monkeypatch.undo()
        _rawstep.layout.cache_clear()
    assert _rawstep.layout() is not None


def test_a_divergence_in_the_c_loop_is_a_physics_error() -> None:
    # MuJoCo's warning is counted in the data whoever calls mj_step; the check after the update
    # raises it.
    t = MujocoTruth(scenario_from_dict(SMALL, "<test>"), np.random.default_rng(0))
    assert t._raw is not None
    wheel = t.arena.vehicles[0].wheel_bodies[0]
    t.data.xfrc_applied[wheel, :3] = 1e300
    with pytest.raises(PhysicsError, match=r"^MuJoCo warning BAD(QACC|QPOS|QVEL) \(index \d+\) "
                                           r"at t = 0\.100 s \(update 1 of 10"):
        t.step(np.zeros((2, 2)), np.array([True]), np.array([False]))
