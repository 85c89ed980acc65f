"""The low-level controller on the AAV model on flat ground: turning radius, speed tracking."""

from __future__ import annotations

import math
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from aavsim.config import Scenario, build_options
from aavsim.errors import ConfigError
from aavsim.physics.arena import AAV_XML
from aavsim.physics.control import Controller, ControllerGains, actuator_map, wrap_angle

SCENE = AAV_XML.parent / "scene.xml"
SCENARIO = Scenario()
L = SCENARIO.vehicle.wheelbase_m
#: An east position on the scenario's dry bank: the controller applies the land limits there.
DRY_P = -80.0


#: (timestep s, physics steps per control update): the model's own 4 ms with 20 ms updates,
#: 10 ms and 20 ms steps with 40 ms updates, and the MuJoCo fidelity's default 20 ms × 5 (100 ms).
STEPPING = [(0.004, 5), (0.01, 4), (0.02, 2), (0.02, 5)]


def _vehicle(timestep_s: float | None = None) -> tuple[mujoco.MjModel, mujoco.MjData, SimpleNamespace]:
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    if timestep_s is not None:
        m.opt.timestep = timestep_s
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    a = lambda n: m.actuator(n).id  # noqa: E731
    h = SimpleNamespace(
        body_id=m.body("chassis").id, mass_kg=float(m.body_subtreemass[m.body("chassis").id]),
        steer_actuators=(a("front_left_steer"), a("front_right_steer")),
        drive_actuators=(a("front_left_drive"), a("front_right_drive")),
        thrust_actuators=(a("front_left_jet"), a("front_right_jet")),
        wheel_joints=tuple(m.joint(f"{w}_spin").id for w in ("front_left", "front_right", "rear_left", "rear_right")),
        wheel_radius_m=float(m.geom("front_left_wheel").size[0]),
    )
    return m, d, h


def _drive(m: mujoco.MjModel, d: mujoco.MjData, ctl: Controller, commands: list[tuple[float, float]],
           hold: int = 5) -> np.ndarray:
    """Run one period per command; returns (K, 4) rows of (x, y, v, θ) every update."""
    dt = m.opt.timestep * hold
    n = round(SCENARIO.episode.step_s / dt)
    body = m.body("chassis").id
    out = []

    def state() -> tuple[float, float]:
        mat = d.xmat[body]
        th = math.atan2(mat[3], mat[0])
        return float(d.qvel[0] * math.cos(th) + d.qvel[1] * math.sin(th)), th

    mujoco.mj_forward(m, d)
    for f, phi in commands:
        v, th = state()
        ctl.set_command(np.array([[f, phi]]), np.array([[DRY_P, 0.0, v, th]]), SCENARIO.river.depth_ref_m)
        for u in range(n):
            v, th = state()
            ctl.update(d.ctrl, u * dt, dt, np.array([v]), np.array([th]))
            mujoco.mj_step(m, d, hold)
            out.append((d.xpos[body][0], d.xpos[body][1], v, th))
    return np.array(out)


def _circle_radius(xy: np.ndarray) -> float:
    # Least-squares (Kåsa) circle fit: x² + y² = 2ax + 2by + c.
    a = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))])
    sol = np.linalg.lstsq(a, (xy**2).sum(axis=1), rcond=None)[0]
    return float(math.sqrt(sol[2] + sol[0] ** 2 + sol[1] ** 2))


@pytest.mark.parametrize("phi", [0.2, 0.4])
@pytest.mark.parametrize(("timestep_s", "hold"), STEPPING)
def test_constant_steering_turns_on_radius_l_over_tan_phi(phi: float, timestep_s: float, hold: int) -> None:
    m, d, h = _vehicle(timestep_s)
    ctl = Controller(SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange, ControllerGains(steer_mode="direct"),
                     frictionloss=m.dof_frictionloss)
    rows = _drive(m, d, ctl, [(1.0, 0.0)] * 3 + [(0.0, phi)] * 12, hold)
    turning = rows[-round(8.0 / (timestep_s * hold)):]  # the last 8 s, at a steady 3 m/s
    assert _circle_radius(turning[:, :2]) == pytest.approx(L / math.tan(phi), rel=0.15)
    assert np.all(np.diff(np.unwrap(turning[:, 3])) < 0)  # φ > 0 turns clockwise


@pytest.mark.parametrize(("timestep_s", "hold"), STEPPING)
def test_constant_acceleration_reaches_the_commanded_speed_and_holds_it(timestep_s: float, hold: int) -> None:
    m, d, h = _vehicle(timestep_s)
    ctl = Controller(SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange, frictionloss=m.dof_frictionloss)
    rows = _drive(m, d, ctl, [(0.8, 0.0)] * 5 + [(0.0, 0.0)] * 3, hold)
    per = len(rows) // 8
    # Kinematic prediction after 5 periods of f = 0.8 m/s²: v = 4 m/s (within 5 %).
    assert rows[5 * per - 1, 2] == pytest.approx(4.0, rel=0.05)
    assert rows[-1, 2] == pytest.approx(4.0, rel=0.05)
    # Tracks the ramp on the way (within 0.3 m/s after the first second).
    t = (np.arange(5 * per) + 1) / per
    assert np.max(np.abs(rows[per:5 * per, 2] - 0.8 * t[per:])) < 0.3
    assert abs(rows[-1, 1]) < 0.5  # and it drives straight


@pytest.mark.parametrize(("timestep_s", "hold"), STEPPING)
def test_heading_tracks_the_kinematic_turn_rate(timestep_s: float, hold: int) -> None:
    m, d, h = _vehicle(timestep_s)
    ctl = Controller(SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange, frictionloss=m.dof_frictionloss)
    rows = _drive(m, d, ctl, [(1.0, 0.0)] * 3 + [(0.5, 0.5)] * 4, hold)
    per = len(rows) // 7
    turn = np.unwrap(rows[:, 3])[-1] - np.unwrap(rows[:, 3])[3 * per - 1]
    W = SCENARIO.vehicle.track_m
    expected = -4 * 2 * 0.5 * L * math.sin(0.5) / (W**2 + L**2)  # eq (19), 4 periods of T = 1 s
    assert turn == pytest.approx(expected, rel=0.15)


def test_actuator_limits_are_respected() -> None:
    m, d, h = _vehicle()
    ctl = Controller(SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange)
    ctl.set_command(np.array([[50.0, 3.0]]), np.array([[0.0, 0.0, 0.0, 0.0]]), SCENARIO.river.depth_ref_m)
    ctl.update(d.ctrl, 0.5, 0.02, np.array([-20.0]), np.array([3.0]), np.array([0.0]))
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    assert np.all(d.ctrl >= lo - 1e-12) and np.all(d.ctrl <= hi + 1e-12)
    steer = d.ctrl[list(h.steer_actuators)]
    assert np.all(np.abs(steer) <= SCENARIO.vehicle.water.max_steer_rad + 0.05)  # water limit (Ackermann)


def test_unknown_steer_mode_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="controller: steer_mode: expected one of track, direct, got 'x'"):
        ControllerGains(steer_mode="x")
    with pytest.raises(ConfigError, match=r"^opts: steer_mode: expected one of track, direct, got 'x'$"):
        build_options(ControllerGains, {"steer_mode": "x"}, "opts")
    with pytest.raises(ConfigError, match=r"^opts: speed_kp_per_s: expected a number >= 0, got -1\.0$"):
        build_options(ControllerGains, {"speed_kp_per_s": -1.0}, "opts")


def test_wrap_angle() -> None:
    np.testing.assert_allclose(wrap_angle(np.array([3 * math.pi / 2, -3 * math.pi / 2, 0.1])),
                               [-math.pi / 2, math.pi / 2, 0.1])


def test_the_compiled_period_command_equals_numpy_s_bit_for_bit() -> None:
    # Random commands inside and beyond both media's boxes, speeds below 0 and above the caps,
    # and the ties numpy's clip resolves to the bound (−0.0 speed → +0.0, commands on the box
    # edge), NaN kept.
    m, _, h = _vehicle()
    ctls = [Controller(SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange) for _ in range(2)]
    ctls[1].compiled = True
    rng = np.random.default_rng(6)
    lim = ctls[0]._limits
    for k in range(400):
        n = int(rng.choice([1, 3, 4, 17]))  # numpy's SIMD loops and their remainders (one vehicle's limits)
        controls = rng.normal(0.0, 2.0, (n, 2)) * rng.choice([0.1, 1.0, 10.0])
        states = np.column_stack([rng.uniform(-90, 90, n), rng.uniform(-50, 50, n),
                                  rng.normal(1.0, 3.0, n), rng.uniform(-4, 4, n)])
        wet = rng.random(n) < 0.5
        if k % 5 == 0:
            box = lim[wet.astype(int)]
            states[:, 2] = rng.choice([-0.0, 0.0, 1.0, math.nan], n) * np.where(rng.random(n) < 0.5, 1.0, box[:, 2])
            controls[:, 0] = rng.choice([-1.0, 1.0], n) * box[:, 0] * rng.choice([0.0, -0.0, 1.0], n)
            controls[:, 1] = rng.choice([-1.0, 1.0], n) * box[:, 1] * rng.choice([0.0, 1.0], n)
        for c in ctls:
            c.set_command(controls, states, 0.0, wet)
        a, b = ctls[0]._period_a, ctls[1]._period_a
        assert a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))
        for name in ("_v0", "_a_ff", "_vmax", "_steer_max", "_rate", "_theta0", "_wet", "_may_hold"):
            x, y = getattr(ctls[0], name), getattr(ctls[1], name)
            assert np.array_equal(np.asarray(x), np.asarray(y), equal_nan=x.dtype != bool), name
