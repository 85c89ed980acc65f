"""Benchmark of the MuJoCo fidelity (by hand, not CI): speed, validation numbers, rescue times.

Usage::

    python benchmarks/physics.py speed       [--periods 10] [--repeats 5] [--out benchmarks/results/physics.md]
    python benchmarks/physics.py validate
    python benchmarks/physics.py episodes    [--seeds 0 1 2] [--planners greedy nbo] [--scenarios I II III]
    python benchmarks/physics.py sanity      [--seeds 0 … 9] [--planners greedy nbo] [--timesteps 0.004 0.01 0.02]
                                             [--scenarios I II III spare four four_spare]
    python benchmarks/physics.py endtoend    [--seeds 0 1 2] [--planners greedy nbo] [--scenarios I II III]
    python benchmarks/physics.py build       [--repeats 5] [--scenarios I II III]
    python benchmarks/physics.py collisions  --scenarios III --planners greedy --seeds 6 --timesteps 0.004
    python benchmarks/physics.py terrain     --scenarios I --grids meander floodplain --planners greedy nbo
                                             --seeds 0 --repeats 3

Scenarios are built-in names, TOML paths, or the names of ``benchmarks/scenarios/*.toml``
(``spare``), e.g. ``sanity --scenarios meander floodplain --timesteps 0.02 --planners greedy nbo``.

``speed`` runs Scenario III (3 vehicles, 3 victims) physics alone — low-level control and water
forces included, no planner — for several (timestep, control_substeps) settings and three
simulated windows (on the banks, mixed, afloat), all in one process, and compares each with a
baseline of ``mj_step`` alone replaying the same controls and water forces from the same state:
physics steps per CPU second, real-time factor (simulated s per CPU s), and the share of the CPU
time spent in our force code (water), the controller, and ``mj_step``; the fastest of
``--repeats`` repeats (the machine is shared). ``validate`` prints each validation quantity
measured against its analytic value. ``episodes`` runs full episodes at mujoco fidelity and
reports the average rescue time per scenario and planner.

``sanity`` runs every episode of the given scenarios × planners × seeds at each timestep (by
default :data:`SANITY_SCENARIOS`: I–III, more vehicles than victims with three and with four
vehicles, and four vehicles on three victims, where vehicle–vehicle contacts are most frequent) and
checks the physics diagnostics against the validation limits (every contact force ≤ 3× the
vehicle's weight, chassis ≤ 2 g in any physics step, no MuJoCo warning), and reports beside them
the chassis acceleration outside collisions (the steps in which that vehicle touches no other:
its own dynamics, where a contact artefact would show) and averaged over each control update
(0.1 s), how many episodes had vehicle–vehicle (fender) contacts, how many such events, the
largest force between two vehicles, and per cell the collisions themselves (their count, fastest
closing speed, largest acceleration and force); from the same episodes it gives the
timestep study: the mean average rescue time with its 95 % confidence interval per scenario ×
planner × timestep (the default timestep should be the largest whose distributions agree with
4 ms; the issue's study is 30 seeds: ``--seeds $(seq 0 29)``).

``build`` times a scenario's model build (``aavsim.physics.arena._build``: compose, compile,
heightfield samples, settled starts) with ``MjSpec`` (the build path) against the same build
with the PyMJCF composition (``aavsim.physics.arena_mjcf.compose_mjcf``, compiled from its XML),
alternating, the fastest and the median of ``--repeats``, and the ratio.

``collisions`` lists the vehicle–vehicle (fender) contact events of the given episodes, as the
MuJoCo world counts them (``MujocoTruth.vehicle_contact_events``): when each began, the two
vehicles, their closing speed along the line between their chassis at first touch, and the
event's peak total normal force (in vehicle weights), to tell a collision from a contact artefact.

``terrain`` times the same episode on a V (the first of ``--scenarios``) with its two planes,
with the heightfield, and sampled onto a grid with the grid world's wheel planes and with the
heightfield, alternated ``--repeats`` times in one process, then whole episodes on the grid
scenarios ``--grids``: the real-time factors of the physics, of its steps and of the episode, the
planner's ms per step, and the episodes' worst contact force and chassis acceleration.

Each mode appends its markdown section to ``--out`` when given (the results file is assembled
from the three runs).
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from aavsim.config import RiverConfig, TerrainConfig, load_scenario
from aavsim.physics import MujocoTruth
from aavsim.physics.water import FloatingBody, WaterForces, WaterParams
from aavsim.sim.episode import Observer


class _Timed:
    """Wraps a callable and accumulates its CPU time."""

    def __init__(self, fn: Any) -> None:
        self.fn, self.total, self.calls = fn, 0.0, 0

    def __call__(self, *a: Any, **k: Any) -> Any:
        t = time.process_time()
        out = self.fn(*a, **k)
        self.total += time.process_time() - t
        self.calls += 1
        return out


class _Recorder:
    """Stands in for ``mujoco`` inside the truth module: records the inputs of every ``mj_step``
    call (controls, applied forces, water mocap) so that the baseline can replay them."""

    def __init__(self) -> None:
        self.inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []

    def _step(self, m: Any, d: Any, nstep: int = 1) -> None:
        self.inputs.append((d.ctrl.copy(), d.xfrc_applied.copy(), d.mocap_pos.copy(), nstep))
        mujoco.mj_step(m, d, nstep)

    def __getattr__(self, name: str) -> Any:
        return self._step if name == "mj_step" else getattr(mujoco, name)


def _speed_case(dt: float, hold: int, warmup: int, periods: int, repeats: int,
                terrain: str = "planes", every: bool = True, compiled: bool = True) -> dict[str, Any]:
    """Time ``periods`` periods of Scenario III physics (after ``warmup`` periods) ``repeats`` times
    from the same start state: each repeat one plain run (the real-time factor: nothing but the
    world's own code), one instrumented run (the CPU shares: the water forces, the controller and
    the physics steps, each wrapped in a timer) and an ``mj_step``-only baseline replaying the
    same controls and water forces from the same state (the same trajectory, nothing else); keeps
    the fastest of each (the least disturbed by other jobs on the shared machine).
    ``every``: diagnostics_every_step; ``compiled``: :attr:`MujocoTruth.compiled` (false: the
    plain-Python per-update code and step loop, the previous build's)."""
    mt: Any = __import__("sys").modules[MujocoTruth.__module__]
    s = load_scenario("III")
    saved = MujocoTruth.compiled
    MujocoTruth.compiled = compiled
    try:
        truth = MujocoTruth(s, np.random.default_rng(0), timestep_s=dt, control_substeps=hold,
                            terrain_collision=terrain, diagnostics_every_step=every)
    finally:
        MujocoTruth.compiled = saved
    controls = np.array([[1.0, 0.0], [1.0, 0.1], [1.0, -0.1]])
    active = np.ones(3, dtype=bool)
    for _ in range(warmup):  # vehicles driving from the banks towards the river
        truth.step(controls, active, np.zeros(3, dtype=bool))
    m, d = truth.model, truth.data
    snap = mujoco.MjData(m)
    mujoco.mj_copyData(snap, m, d)
    c = truth.controller
    start = (truth.sim_time_s, truth._d_ref, list(c._integral), c._integral_a.copy(),
             truth._rng.bit_generator.state)
    # The controller's share: the measurements, the controller and the added mass.
    parts = ("_update_compiled",) if compiled else ("_control_inputs", "_set_added_mass")
    raw, fused = truth._raw, truth._fused

    def run(proxy: Any, timed: bool) -> tuple[float, float, float, float]:
        mujoco.mj_copyData(d, m, snap)
        truth.sim_time_s, truth._d_ref = start[0], start[1]
        c._integral, c._integral_a = list(start[2]), start[3].copy()
        truth._rng.bit_generator.state = start[4]
        water, steps = _Timed(truth.water.apply), _Timed(truth._steps)
        ctrl = [_Timed(getattr(truth, n)) for n in parts]
        if not compiled:
            ctrl.append(_Timed(c.update))
        if timed:
            truth.water.apply, truth._steps = water, steps  # type: ignore[method-assign]
            for n, f in zip(parts, ctrl, strict=False):
                setattr(truth, n, f)
            if not compiled:
                c.update = ctrl[-1]  # type: ignore[method-assign]
        if proxy is not None:  # the recording run: every mj_step through Python
            mt.mujoco, truth._raw = proxy, None
        # The timed parts are called one update at a time: the instrumented run takes that path.
        truth._fused = fused and not timed
        sunk = np.zeros(3, dtype=bool)
        t0 = time.process_time()
        try:
            for k in range(periods):
                truth.step(controls, active, sunk)
                if k == periods // 2:
                    sunk = np.array([True, False, False])
        finally:
            wall = time.process_time() - t0
            mt.mujoco, truth._raw, truth._fused = mujoco, raw, fused
            if timed:
                del truth.water.apply, truth._steps
                for n in parts:
                    delattr(truth, n)
                if not compiled:
                    del c.update
        return wall, water.total, sum(f.total for f in ctrl), steps.total

    recorder = _Recorder()
    run(recorder, timed=False)
    n_steps = round(periods * s.episode.step_s / dt)
    sim = periods * s.episode.step_s
    best: dict[str, float] = {"wall_s": math.inf, "timed_s": math.inf, "base_s": math.inf}
    walls: list[float] = []
    base_d = mujoco.MjData(m)
    for _ in range(repeats):
        wall = run(None, timed=False)[0]
        walls.append(wall)
        best["wall_s"] = min(best["wall_s"], wall)
        timed, water_s, ctrl_s, steps_s = run(None, timed=True)
        if timed < best["timed_s"]:
            best.update(timed_s=timed, water=water_s, control=ctrl_s, steps=steps_s)
        best["base_s"] = min(best["base_s"], _replay(m, base_d, snap, recorder.inputs))
    row = _speed_row(best, dt, hold, terrain, f"{warmup}–{warmup + periods} s", n_steps, sim)
    return {**row, "peaks": "every step" if every else "every update",
            "code": ("compiled" + (", C step loop" if raw is not None and every else "")) if compiled
            else "Python (before)", "rtf_slowest": sim / max(walls)}


def _replay(m: Any, d: Any, snap: Any, inputs: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]]) -> float:
    """CPU time of ``mj_step`` alone replaying the recorded inputs from ``snap``."""
    mujoco.mj_copyData(d, m, snap)
    t1 = time.process_time()
    for ctrl_in, xfrc_in, mocap_in, nstep in inputs:
        d.ctrl[:], d.xfrc_applied[:], d.mocap_pos[:] = ctrl_in, xfrc_in, mocap_in
        mujoco.mj_step(m, d, nstep)
    return time.process_time() - t1


def _speed_row(best: dict[str, float], dt: float, hold: int, terrain: str, window: str, n_steps: int,
               sim: float) -> dict[str, Any]:
    """The shares and µs per update are of the instrumented run (``timed_s``), the real-time
    factor of the plain one."""
    wall, timed, n_updates = best["wall_s"], best["timed_s"], n_steps // hold
    return {
        "dt": dt, "hold": hold, "terrain": terrain, "window": window,
        "steps_per_s": n_steps / wall, "rtf": sim / wall,
        "water_share": best["water"] / timed, "control_share": best["control"] / timed,
        "steps_share": best["steps"] / timed, "baseline_rtf": sim / best["base_s"],
        "water_us": best["water"] / n_updates * 1e6, "control_us": best["control"] / n_updates * 1e6,
        "steps_us": best["steps"] / n_updates * 1e6,
        "rest_us": (timed - best["steps"] - best["water"] - best["control"]) / n_updates * 1e6,
    }


#: (timestep s, physics steps per control / water-force update, terrain collision, peaks read
#: every physics step, compiled per-update code) measured by ``speed``; the first is the
#: default, the second the same with the previous build's plain-Python per-update code.
SPEED_CASES = ((0.02, 5, "planes", True, True), (0.02, 5, "planes", True, False),
               (0.02, 5, "planes", False, True), (0.01, 10, "planes", True, True),
               (0.004, 25, "planes", True, True))
#: (warm-up periods, timed periods): with the benchmark's commands the vehicles drive on the
#: banks for the first ~6 s (12–16 wheel/terrain contacts) and float from ~7 s on (none); the
#: middle window is the previous benchmark's.
WINDOWS = ((0, 5), (3, 10), (8, 10))


def speed(periods: int, repeats: int = 5, cases: int = len(SPEED_CASES)) -> str:
    """``periods`` only scales the windows (10 = the windows of :data:`WINDOWS`); ``cases``: the
    first so many of :data:`SPEED_CASES`. The default and the previous code alternate window by
    window (the same machine load for both)."""
    rows = [_speed_case(dt, hold, w, max(1, round(n * periods / 10)), repeats, terrain=terrain, every=every,
                        compiled=compiled)
            for dt, hold, terrain, every, compiled in SPEED_CASES[:cases] for w, n in WINDOWS]
    load = os.getloadavg()
    lines = ["## Speed: Scenario III physics alone (3 AAVs + 3 victims, water forces and control)", "",
             f"Load average during the run: {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on "
             f"{os.cpu_count()} cores (shared machine). All times are CPU time of this process "
             f"(``time.process_time``), the fastest of {repeats} repeats from the same start state "
             "(\"slowest\": the slowest repeat). Each repeat is a plain run (the real-time factor), "
             "an instrumented run (the shares and µs per update: the water forces, the controller "
             "and the physics steps each wrapped in a timer, which adds its own cost to the rest) "
             "and the `mj_step`-only baseline. Windows: 0–5 s the vehicles drive on the "
             "banks (12–16 wheel/terrain contacts), 8–18 s they float (no contacts), 3–13 s is the "
             "previous benchmark's mixed window.", "",
             "| timestep | substeps per update | peaks read | per-update code | simulated window "
             "| real-time factor | slowest repeat | mj_step-alone RTF "
             "| water force share | controller share | physics steps share | water µs/update "
             "| controller µs/update | physics steps µs/update | rest µs/update |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['dt'] * 1e3:g} ms | {r['hold']} | {r['peaks']} | {r['code']} | {r['window']} "
                     f"| {r['rtf']:.1f}× | {r['rtf_slowest']:.1f}× "
                     f"| {r['baseline_rtf']:.1f}× | {100 * r['water_share']:.1f} % "
                     f"| {100 * r['control_share']:.1f} % | {100 * r['steps_share']:.1f} % "
                     f"| {r['water_us']:.0f} | {r['control_us']:.0f} | {r['steps_us']:.0f} "
                     f"| {r['rest_us']:.0f} |")
    lines += ["", "Shares are of the instrumented run's CPU time; \"controller\" is the vehicle "
              "measurements, the controller and the added mass; \"physics steps\" are the "
              "`mj_step` calls with the peak reads between them (one compiled call per update "
              "with the C step loop, `aavsim.physics._rawstep`); the rest is the contact loads, "
              "checks, the loop and the timers. "
              "The first row is the default (`physics.timestep_s` = 20 ms, water forces and control "
              "updated every 100 ms, the peaks read every physics step, compiled per-update code "
              "and step loop); \"Python (before)\" is the same with `MujocoTruth.compiled = False`, "
              "the previous builds' per-update code and Python step loop (bit-identical results). "
              "`mj_step`-alone RTF: the same model stepped from the same start state with nothing else."]
    return "\n".join(lines) + "\n"


# -- validation ---------------------------------------------------------------------------

RHO, G = 1000.0, 9.81
HULL = (1.8, 0.9, 0.5)


def _box(mass: float, half: tuple[float, float, float], z0: float,
         quat: tuple[float, ...] = (1, 0, 0, 0), xy: tuple[float, float] = (0.0, 0.0), dt: float = 0.004
         ) -> tuple[mujoco.MjModel, mujoco.MjData]:
    hx, hy, hz = half
    inertia = (mass / 3 * (hy**2 + hz**2), mass / 3 * (hx**2 + hz**2), mass / 3 * (hx**2 + hy**2))
    xml = f"""<mujoco><option timestep="{dt}"/><worldbody>
      <body name="box" pos="{xy[0]} {xy[1]} {z0}" quat="{' '.join(map(str, quat))}"><freejoint/>
      <inertial pos="0 0 0" mass="{mass}" diaginertia="{' '.join(map(str, inertia))}"/>
      <geom type="box" size="{hx} {hy} {hz}" density="0"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def _water(m: mujoco.MjModel, half: tuple[float, float, float], victim: bool = False) -> WaterForces:
    p = WaterParams()
    cd, beta = (p.victim_cd, p.victim_linear_nspm3) if victim else (p.vehicle_cd, p.vehicle_linear_nspm3)
    return WaterForces([FloatingBody(m.body("box").id, 0, half, (0, 0, 0), cd, beta)], TerrainConfig(),
                       RiverConfig(), p)


def _sim(m: mujoco.MjModel, d: mujoco.MjData, w: WaterForces, level: float, seconds: float,
         hold: int) -> np.ndarray:
    mujoco.mj_forward(m, d)
    z = []
    for _ in range(round(seconds / (m.opt.timestep * hold))):
        w.apply(d, level, 0.5 * hold * m.opt.timestep if hold > 1 else 0.0)
        for _ in range(hold):
            mujoco.mj_step(m, d)
            z.append(d.qpos[2])
    return np.array(z)


def _row(out: list[str], name: str, hold: str, meas: float, ref: float) -> None:
    out.append(f"| {name} | {hold} | {meas:.5g} | {ref:.5g} | {100 * (meas - ref) / ref:+.2f} % |")


def validate() -> str:
    out = ["## Validation (measured vs analytic)", "",
           "| check | timestep × substeps per water update | measured | analytic | error |",
           "| --- | --- | --- | --- | --- |"]
    _validate_volume(out)
    for dt, hold in ((0.004, 1), (0.004, 10), (0.01, 4), (0.02, 2)):
        _validate_floating(out, dt, hold)
    _validate_controller(out)
    return "\n".join(out) + "\n"


def _validate_volume(out: list[str]) -> None:
    """Archimedes on a submerged tilted hull; the closed-form volume against a grid."""
    m, d = _box(1500.0, HULL, -3.0, (0.96, 0.2, 0.1, 0.15))
    w = _water(m, HULL)
    mujoco.mj_forward(m, d)
    vol = 8 * HULL[0] * HULL[1] * HULL[2]
    _row(out, "Archimedes, submerged tilted hull: buoyancy (N)", "-",
         w.compute(d.xpos, d.xmat, d.xipos, np.zeros(m.nv), 0.0)[0, 2], RHO * G * vol)
    # Closed-form submerged volume vs a 200³ midpoint grid over random tilts and levels.
    from scipy.spatial.transform import Rotation

    from aavsim.physics.water import submerged_box

    g = 200
    axes = [(np.arange(g) + 0.5) / g * 2 * h - h for h in HULL]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(1)
    errs, cerr = [], []
    for _ in range(8):
        n = Rotation.from_euler("xyz", rng.normal(0.0, 0.5, 3)).as_matrix()[2, :]
        c = rng.uniform(-0.6, 0.6)
        v, cen = submerged_box(np.array([HULL]), n[None, :], np.array([c]))
        wet = pts @ n <= c
        errs.append(abs(v[0] - wet.mean() * vol) / (wet.mean() * vol))
        cerr.append(float(np.max(np.abs(cen[0] - pts[wet].mean(axis=0)))))
    out.append(f"| closed-form V_sub vs 8·10⁶-point grid, 8 random tilts: max rel. diff / centroid diff | - "
               f"| {max(errs):.1e} / {max(cerr) * 1e3:.2f} mm | 0 | (grid resolution) |")


def _validate_floating(out: list[str], dt: float, hold: int) -> None:
    """Neutral body, draft, heave period and decay (water forces alone, no added mass), drift."""
    mass, area = 1500.0, 4 * HULL[0] * HULL[1]
    vol = 8 * HULL[0] * HULL[1] * HULL[2]
    tag = f"{dt * 1e3:g} ms × {hold}"
    m, d = _box(RHO * vol, HULL, -2.0, dt=dt)
    z = _sim(m, d, _water(m, HULL), 0.0, 5.0, hold)
    out.append(f"| neutral body, max depth drift over 5 s (m) | {tag} | {np.max(np.abs(z + 2.0)):.2e} | 0 | - |")
    m, d = _box(mass, HULL, 0.3, dt=dt)
    z = _sim(m, d, _water(m, HULL), 0.0, 15.0, hold)
    _row(out, "floating draft (m)", tag, -(z[-1] - HULL[2]), mass / (RHO * area))
    eq = HULL[2] - mass / (RHO * area)
    m, d = _box(mass, HULL, eq + 0.08, dt=dt)
    z = _sim(m, d, _water(m, HULL), 0.0, 6.0, hold) - eq
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    _row(out, "heave period (s)", tag, float(np.mean(np.diff(up))) * m.opt.timestep,
         2 * math.pi * math.sqrt(mass / (RHO * G * area)))
    first, later = np.max(np.abs(z[:up[0]])), np.max(np.abs(z[up[1]:up[2]]))
    out.append(f"| heave amplitude ratio, 2nd/1st cycle | {tag} | {later / first:.3f} | < 1 | - |")
    vic = (0.85, 0.225, 0.05)
    m, d = _box(75.0, vic, 5.0 - 0.048, xy=(-10.0, 0.0), dt=dt)
    _sim(m, d, _water(m, vic, victim=True), 5.0, 25.0, hold)
    _row(out, "victim drift speed at p = -10 m (m/s)", tag, -d.qvel[1], 0.6 * (math.log(4.0) + 1.0))


def _validate_controller(out: list[str]) -> None:
    """Turning radius and speed on flat ground, direct steering, via the controller test helpers."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_control as tc

    from aavsim.physics.control import Controller, ControllerGains, actuator_map

    for dt, hold in tc.STEPPING:
        tag = f"{dt * 1e3:g} ms × {hold}"
        for phi in (0.2, 0.4):
            m, d, h = tc._vehicle(dt)
            ctl = Controller(tc.SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange,
                             ControllerGains(steer_mode="direct"))
            rows = tc._drive(m, d, ctl, [(1.0, 0.0)] * 3 + [(0.0, phi)] * 12, hold)
            _row(out, f"turning radius, φ = {phi} (m)", tag,
                 tc._circle_radius(rows[-round(8.0 / (dt * hold)):, :2]), 3.0 / math.tan(phi))
        m, d, h = tc._vehicle(dt)
        ctl = Controller(tc.SCENARIO, actuator_map(m, [h]), m.actuator_ctrlrange)
        rows = tc._drive(m, d, ctl, [(0.8, 0.0)] * 5, hold)
        _row(out, "speed after 5 s of f = 0.8 m/s² (m/s)", tag, rows[-1, 2], 4.0)


# -- episodes -----------------------------------------------------------------------------

def episodes(scenarios: list[str], planners: list[str], seeds: list[int], max_steps: int | None) -> str:
    from aavsim.sim.episode import run_episode

    out = ["## Episodes at mujoco fidelity (average rescue time, steps; unrescued = 300)", "",
           "| scenario | planner | seeds | mean avg rescue time | per seed | rescued | status | "
           "kinematic mean (same seeds) | CPU s/episode |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for sc in scenarios:
        s = _scenario(sc)
        for pl in planners:
            vals, kin, resc, stat, walls = [], [], [], [], []
            for seed in seeds:
                t = time.thread_time()
                r = run_episode(s, pl, "mujoco", seed, max_steps=max_steps)
                walls.append(time.thread_time() - t)
                k = run_episode(s, pl, "kinematic", seed, max_steps=max_steps)
                vals.append(r.avg_rescue_time)
                kin.append(k.avg_rescue_time)
                resc.append(f"{r.rescued}/{r.n_targets}")
                stat.append(r.status if r.reason is None else f"{r.status}: {r.reason}")
                print(sc, pl, seed, r.status, r.reason, r.rescue_times, "kin", k.rescue_times,
                      f"{walls[-1]:.1f}s", flush=True)
            out.append(f"| {sc} | {pl} | {', '.join(map(str, seeds))} | {np.mean(vals):.1f} "
                       f"| {', '.join(f'{v:.1f}' for v in vals)} | {', '.join(resc)} "
                       f"| {', '.join(sorted(set(stat)))} | {np.mean(kin):.1f} | {np.mean(walls):.0f} |")
    return "\n".join(out) + "\n"


def _timed_episode(s: Any, planner: str, seed: int, fidelity_options: dict[str, Any] | None = None,
                   max_steps: int | None = None) -> dict[str, float]:
    """One ``run_episode`` at mujoco fidelity (all defaults but ``fidelity_options``): CPU time of
    the whole episode, of the planner's ``plan`` calls, of ``MujocoTruth.step`` and of its
    physics steps (``MujocoTruth._steps``: ``mj_step`` with the per-step peak reads;
    ``time.process_time``)."""
    from aavsim.sim.episode import run_episode
    from planners.base import make_planner

    pl = make_planner(planner)
    plan, step, steps = _Timed(pl.plan), _Timed(MujocoTruth.step), _Timed(MujocoTruth._steps)
    pl.plan = plan  # type: ignore[method-assign]

    def timed_step(self: MujocoTruth, *a: Any, **k: Any) -> None:
        step(self, *a, **k)

    def timed_steps(self: MujocoTruth, *a: Any, **k: Any) -> None:
        steps(self, *a, **k)

    MujocoTruth.step = timed_step  # type: ignore[method-assign]
    MujocoTruth._steps = timed_steps  # type: ignore[method-assign]
    try:
        t0 = time.process_time()
        r = run_episode(s, pl, "mujoco", seed, fidelity_options=fidelity_options, max_steps=max_steps)
        cpu = time.process_time() - t0
    finally:
        MujocoTruth.step = step.fn  # type: ignore[method-assign]
        MujocoTruth._steps = steps.fn  # type: ignore[method-assign]
    phys = r.physics or {}
    weight = s.physics.vehicle_mass_kg * 9.81
    return {"sim_s": r.steps * s.episode.step_s, "cpu_s": cpu, "planner_s": plan.total,
            "physics_s": step.total, "steps_s": steps.total, "steps": r.steps,
            "ok": float(r.status == "ok"), "plan_calls": plan.calls,
            "f_W": phys.get("peak_contact_force_N", math.nan) / weight,
            "a_g": phys.get("peak_accel_no_collision_mps2", math.nan) / 9.81}


class _PyMJCFComposition:
    """Stands in for ``aavsim.physics.arena._compose``'s ``MjSpec``: the PyMJCF tree of the
    same arena, compiled from its XML (the build before ``MjSpec``)."""

    def __init__(self, scenario: Any, grid: Any, victims: bool = True, terrain_collision: str = "planes") -> None:
        from aavsim.physics.arena_mjcf import compose_mjcf

        self.root = compose_mjcf(scenario, victims=victims, terrain_collision=terrain_collision)

    def compile(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.root.to_xml_string())


class _PyMJCFBuild:
    """Context in which :mod:`aavsim.physics.arena` builds with PyMJCF (compiled arenas dropped
    on entry and exit, so that every build is a build)."""

    def __enter__(self) -> None:
        from aavsim.physics import arena

        self.saved = arena._compose
        arena._compose = _PyMJCFComposition
        arena._CACHE.clear()

    def __exit__(self, *exc: object) -> None:
        from aavsim.physics import arena

        arena._compose = self.saved
        arena._CACHE.clear()


def build_times(scenarios: list[str], repeats: int) -> str:
    """The model build per scenario, ``MjSpec`` and PyMJCF alternating (wall time, ms)."""
    from aavsim.physics import arena

    out = ["## Model build: MjSpec against PyMJCF", "",
           f"``aavsim.physics.arena._build`` per scenario (compose, compile, heightfield, settled starts), "
           f"wall time, {repeats} alternating repeats, fastest / median (ms); load average "
           f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores. The compiled models are the same "
           "(``tests/test_arena_mjcf.py``).", "",
           "| scenario | vehicles / victims | MjSpec (ms) | of it: compose / compile / settle (ms) "
           "| PyMJCF (ms) | PyMJCF / MjSpec |",
           "| --- | --- | --- | --- | --- | --- |"]
    for sc in scenarios:
        s = _scenario(sc)
        spec_t: list[float] = []
        mjcf_t: list[float] = []
        parts: list[tuple[float, float, float]] = []
        for _ in range(repeats):
            t = time.perf_counter()
            arena._build(s)
            spec_t.append(time.perf_counter() - t)
            parts.append(_build_parts(s))
            with _PyMJCFBuild():
                t = time.perf_counter()
                arena._build(s)
                mjcf_t.append(time.perf_counter() - t)
        best = parts[int(np.argmin([sum(p) for p in parts]))]
        out.append(f"| {sc} | {s.n_vehicles} / {s.n_targets} | {1e3 * min(spec_t):.1f} / {1e3 * np.median(spec_t):.1f} "
                   f"| {' / '.join(f'{1e3 * x:.1f}' for x in best)} "
                   f"| {1e3 * min(mjcf_t):.1f} / {1e3 * np.median(mjcf_t):.1f} "
                   f"| {min(mjcf_t) / min(spec_t):.1f}× / {np.median(mjcf_t) / np.median(spec_t):.1f}× |")
        print(out[-1], flush=True)
    return "\n".join(out) + "\n"


def _build_parts(s: Any) -> tuple[float, float, float]:
    """Wall time of the build's compose, compile and settling steps (s)."""
    from aavsim.physics import arena

    grid = arena.heightfield_grid(s)
    t0 = time.perf_counter()
    spec = arena._compose(s, grid)
    t1 = time.perf_counter()
    model = spec.compile()
    t2 = time.perf_counter()
    vehicles = tuple(arena._vehicle_handles(model, i) for i in range(s.n_vehicles))
    victims = tuple(arena._victim_handles(model, j) for j in range(s.n_targets))
    t3 = time.perf_counter()
    arena._settle_starts(model, s, vehicles, victims, arena._starts_on_land(s))
    return t1 - t0, t2 - t1, time.perf_counter() - t3


def _paired_episode(s: Any, planner: str, seed: int, fidelity_options: dict[str, Any] | None = None,
                    max_steps: int | None = None) -> dict[str, float]:
    """:func:`_timed_episode` with the period loop compiled (``MujocoTruth.fused``: the physics
    steps run inside one compiled call per period and cannot be timed apart), then the same
    episode by the per-update path (``fused = False``; bit-identical, the same physics steps),
    which times them: the row is the first's with the second's ``steps_s``, and the second's CPU
    as ``ref_cpu_s``."""
    saved = MujocoTruth.fused
    try:
        MujocoTruth.fused = True
        row = _timed_episode(s, planner, seed, fidelity_options, max_steps)
        MujocoTruth.fused = False
        ref = _timed_episode(s, planner, seed, fidelity_options, max_steps)
    finally:
        MujocoTruth.fused = saved
    return {**row, "steps_s": ref["steps_s"], "ref_cpu_s": ref["cpu_s"]}


def end_to_end(scenarios: list[str], planners: list[str], seeds: list[int], compare: bool = True) -> str:
    """``run_episode`` end to end (mujoco fidelity, all defaults) per planner × scenario: the
    first seed right after the scenario's compiled model was dropped (its build included; once
    more with the PyMJCF composition), the others reusing it; with ``compare`` each is also run
    with the previous build's per-update code (``MujocoTruth.compiled = False``). The process's
    one-off start (loading every planner's compiled kernels) is measured first, on its own."""
    from aavsim.physics import arena

    t0 = time.process_time()
    for pl in planners:  # loads each planner's compiled kernels once, builds I
        _timed_episode(load_scenario("I"), pl, 0)
    warm = time.process_time() - t0
    out = ["## End to end: `run_episode` at mujoco fidelity, all defaults", "",
           f"CPU time (``time.process_time``) per episode; load average {os.getloadavg()[0]:.1f} on "
           f"{os.cpu_count()} cores. The process's first episodes (the compiled kernels loaded from "
           f"their cache, Scenario I built, one episode per planner; importing numba is not in it): "
           f"{warm:.2f} s. Columns: the "
           "first seed with its model build, the real-time factor over the other seeds (model "
           "reused), the planner's and the physics' (``MujocoTruth.step``) shares of their CPU, "
           "what the rest would give with an infinitely fast planner, and the physics steps "
           "(``mj_step`` with the per-step peak reads): their share, their own real-time factor, and "
           "the episode's CPU per CPU second of physics steps. That last ratio is measured within "
           "the process, so it depends far less on how fast the shared host runs than the factors "
           "do. With the period loop compiled (``MujocoTruth.fused``, the default) the steps run "
           "inside one compiled call per period: each episode is followed by the same episode "
           "through the per-update path (bit-identical, the same steps), which times them; the "
           "last column is that episode's own ratio (the per-update path's).", "",
           "| planner | scenario | per-update code | first seed (build included) | first seed, PyMJCF build "
           "| other seeds: sim s / CPU s | real-time factor | planner share | physics share | without the planner "
           "| physics steps share | physics steps alone | episode CPU / steps CPU "
           "| per-update path: episode CPU / steps CPU |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    saved = MujocoTruth.compiled
    try:
        for pl in planners:
            for sc in scenarios:
                s = _scenario(sc)
                for compiled in (True, False) if compare else (True,):
                    MujocoTruth.compiled = compiled
                    arena._CACHE.clear()
                    timed = _paired_episode if compiled and MujocoTruth.fused else _timed_episode
                    rows = [{"ref_cpu_s": math.nan, **timed(s, pl, seed)} for seed in seeds]
                    first, rest = rows[0], rows[1:] or rows
                    with _PyMJCFBuild():
                        old = _timed_episode(s, pl, seeds[0])
                    sim = sum(r["sim_s"] for r in rest)
                    cpu = sum(r["cpu_s"] for r in rest)
                    plan = sum(r["planner_s"] for r in rest)
                    phys = sum(r["physics_s"] for r in rest)
                    steps = sum(r["steps_s"] for r in rest)
                    ref = sum(r["ref_cpu_s"] for r in rest)
                    out.append(f"| {pl} | {sc} | {'compiled' if compiled else 'Python (before)'} "
                               f"| {first['sim_s'] / first['cpu_s']:.0f}× ({first['sim_s']:.0f} s, "
                               f"{first['cpu_s']:.2f} s) | {old['sim_s'] / old['cpu_s']:.0f}× ({old['cpu_s']:.2f} s) "
                               f"| {sim:.0f} / {cpu:.2f} | {sim / cpu:.0f}× "
                               f"| {100 * plan / cpu:.0f} % | {100 * phys / cpu:.0f} % "
                               f"| {sim / (cpu - plan):.0f}× | {100 * steps / cpu:.0f} % | {sim / steps:.0f}× "
                               f"| {cpu / steps:.2f} | {ref / steps:.2f} |")
                    print(out[-1], flush=True)
    finally:
        MujocoTruth.compiled = saved
    return "\n".join(out) + "\n"


def collisions(scenarios: list[str], planners: list[str], seeds: list[int], timesteps: list[float]) -> str:
    """The vehicle–vehicle contact events of each episode
    (:meth:`aavsim.physics.MujocoTruth.vehicle_contact_events`; see the module docstring)."""
    from aavsim.sim.episode import run_episode

    out = ["## Vehicle–vehicle contact events", "",
           "Events of at least 0.1 W. W: the vehicle's weight.", "",
           "| scenario | planner | timestep | seed | t (s) | vehicles | closing speed at first touch (m/s) "
           "| peak force / W |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for sc in scenarios:
        s = _scenario(sc)
        weight = s.physics.vehicle_mass_kg * 9.81
        for pl in planners:
            for dt in timesteps:
                for seed in seeds:
                    grab = _Grab()
                    run_episode(s, pl, "mujoco", seed, fidelity_options={"timestep_s": dt}, observers=[grab])
                    for e in grab.truth.vehicle_contact_events():
                        if e.peak_force_n >= 0.1 * weight:
                            a, b = e.vehicles
                            out.append(f"| {sc} | {pl} | {dt * 1e3:g} ms | {seed} | {e.t_s:.2f} | {a}–{b} "
                                       f"| {e.closing_speed_mps:.2f} | {e.peak_force_n / weight:.2f} |")
    return "\n".join(out) + "\n"


#: The scenarios ``sanity`` runs by default: the shipped I–III, ``spare`` (three vehicles, two
#: victims), ``four`` (four vehicles, three victims) and ``four_spare`` (four vehicles, two victims).
SANITY_SCENARIOS = ["I", "II", "III", "spare", "four", "four_spare"]
#: Scenarios of the benchmarks beside the shipped ones (``--scenarios NAME`` finds
#: ``benchmarks/scenarios/NAME.toml`` when NAME is not a built-in).
BENCH_SCENARIOS = Path(__file__).resolve().parent / "scenarios"


def _scenario(name: str) -> Any:
    """A built-in scenario by name, a TOML file by path, or ``benchmarks/scenarios/<name>.toml``."""
    from aavsim.config import builtin_scenario_names

    local = BENCH_SCENARIOS / f"{name}.toml"
    if name not in builtin_scenario_names() and not Path(name).exists() and local.is_file():
        return load_scenario(local)
    return load_scenario(name)


def _v_grid(s: Any) -> Any:
    """Scenario ``s`` (a V) with its river along the valley floor given as a centreline: the same
    two planes sampled onto a terrain grid (the grid world's code paths on the V's geometry)."""
    from aavsim.config import with_overrides

    q0, q1 = s.terrain.q_range_m
    return with_overrides(s, {"river.centreline_m": [[0.0, q1], [0.0, q0]]})


#: The terrain-collision cases of :func:`terrain_speed` on a V: label, grid (the V sampled onto a
#: grid), terrain_collision.
TERRAIN_CASES = (("V, planes", False, "planes"), ("V, heightfield", False, "heightfield"),
                 ("V as a grid, wheel planes", True, "wheel_planes"), ("V as a grid, heightfield", True, "heightfield"))


def terrain_speed(v_scenario: str, grids: list[str], planners: list[str], seeds: list[int], repeats: int,
                  max_steps: int | None) -> str:
    """The cost of terrain collision: the same episode (scenario, planner, seed) on the V with each
    of :data:`TERRAIN_CASES`, alternated ``repeats`` times in one process (the fastest kept), and
    whole episodes on the grid scenarios ``grids`` (their default collision, the wheel planes):
    real-time factors of the physics (``MujocoTruth.step``), of its physics steps and of the
    whole episode, the planner's ms per step and the episodes' worst contact and acceleration."""
    out = ["## Terrain collision: physics cost and peaks", "",
           f"CPU time (``time.process_time``), the fastest of {repeats} alternating repeats; load average "
           f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores. Physics: ``MujocoTruth.step`` (control, "
           "water forces, physics steps); steps: its ``mj_step`` calls with the per-step reads. W: the "
           "vehicle's weight; accel: the chassis outside vehicle–vehicle contacts.", "",
           "| scenario | collision | planner | seed | sim s | physics: sim s / CPU s | steps: sim s / CPU s "
           "| episode: sim s / CPU s | planner ms / step | worst contact / W | worst accel / g |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    base = _scenario(v_scenario)
    cases = [(f"{v_scenario}{' as a grid' if grid else ''}: {tc}", _v_grid(base) if grid else base, tc)
             for _, grid, tc in TERRAIN_CASES]
    cases += [(g, _scenario(g), None) for g in grids]
    for pl in planners:
        for seed in seeds:
            best: dict[str, dict[str, float]] = {}
            for _ in range(repeats):
                for label, sc, tc in cases:
                    opts = {"terrain_collision": tc} if tc else None
                    row = _paired_episode(sc, pl, seed, opts, max_steps)
                    keep = best.get(label)
                    if keep is None or row["cpu_s"] < keep["cpu_s"]:
                        best[label] = row
            for label, _, tc in cases:
                r = best[label]
                rtf = (r["sim_s"] / r["physics_s"], r["sim_s"] / r["steps_s"], r["sim_s"] / r["cpu_s"])
                ms = 1e3 * r["planner_s"] / max(r["plan_calls"], 1)
                out.append(f"| {label.split(':')[0]} | {tc or 'default (wheel planes)'} | {pl} | {seed} "
                           f"| {r['sim_s']:.0f} | {rtf[0]:.0f}× | {rtf[1]:.0f}× | {rtf[2]:.0f}× "
                           f"| {ms:.2f} | {r['f_W']:.2f} | {r['a_g']:.2f} |")
                print(out[-1], flush=True)
    return "\n".join(out) + "\n"


class _Grab(Observer):
    """Observer that keeps the episode's true world (for its :meth:`diagnostics`)."""

    truth: Any = None

    def on_start(self, start: Any) -> None:
        self.truth = start.truth


def _episode(sc: str, pl: str, seed: int, dt: float, max_steps: int | None) -> tuple[Any, MujocoTruth, float]:
    from aavsim.sim.episode import run_episode

    grab = _Grab()
    t = time.process_time()
    r = run_episode(_scenario(sc), pl, "mujoco", seed, max_steps=max_steps,
                    fidelity_options={"timestep_s": dt, "diagnostics_every_step": True}, observers=[grab])
    return r, grab.truth, time.process_time() - t


def sanity(scenarios: list[str], planners: list[str], seeds: list[int], timesteps: list[float],
           max_steps: int | None, records: Path | None = None) -> str:
    """Every episode (seeds outermost, so an interrupted run leaves whole seeds): one record per
    episode, appended as a JSON line to ``records`` when given; then :func:`report` of them."""
    import json

    recs: list[dict[str, Any]] = []
    for seed in seeds:
        for sc in scenarios:
            weight = _scenario(sc).physics.vehicle_mass_kg * 9.81
            for pl in planners:
                for dt in timesteps:
                    r, truth, c = _episode(sc, pl, seed, dt, max_steps)
                    diag = truth.diagnostics()
                    rec = {"sc": sc, "pl": pl, "dt": dt, "seed": seed, "status": r.status,
                           "avg": r.avg_rescue_time, "steps": r.steps, "cpu": c,
                           "f_W": diag["peak_contact_force_N"] / weight, "body": diag["peak_contact_body"],
                           "a_g": diag["peak_accel_mps2"] / 9.81,
                           "a_own_g": diag["peak_accel_no_collision_mps2"] / 9.81,
                           "a_win_g": diag["peak_accel_window_mps2"] / 9.81,
                           "vv": diag["vehicle_contacts"], "vv_W": diag["peak_vehicle_contact_force_N"] / weight,
                           "ts": diag["terrain_strikes"], "ts_W": diag["peak_terrain_strike_force_N"] / weight,
                           "vs": diag["victim_strikes"], "vs_W": diag["peak_victim_strike_force_N"] / weight,
                           "warnings": diag["warnings"], "rescue_times": list(r.rescue_times),
                           "events": [[e.t_s, *e.vehicles, e.closing_speed_mps, e.peak_force_n / weight,
                                       e.peak_accel_mps2 / 9.81] for e in truth.vehicle_contact_events()]}
                    recs.append(rec)
                    print(json.dumps(rec), flush=True)
                    if records is not None:
                        with records.open("a", encoding="utf-8") as fh:
                            fh.write(json.dumps(rec) + "\n")
    return report(recs)


def _runs(seeds: list[int]) -> str:
    """Sorted seeds as runs of consecutive numbers: ``0–9, 100–109``."""
    out: list[str] = []
    start = prev = seeds[0]
    for s in [*seeds[1:], None]:
        if s is not None and s == prev + 1:
            prev = s
            continue
        out.append(f"{start}–{prev}" if prev > start else f"{start}")
        if s is not None:
            start = prev = s
    return ", ".join(out)


def _ci(vals: np.ndarray, signed: bool = False) -> str:
    """Mean ± the half width of its 95 % confidence interval (normal, 1.96 standard errors)."""
    half = 1.96 * vals.std(ddof=1) / math.sqrt(len(vals)) if len(vals) > 1 else math.nan
    return f"{vals.mean():+.1f} ± {half:.1f}" if signed else f"{vals.mean():.1f} ± {half:.1f}"


def report(recs: list[dict[str, Any]]) -> str:
    """The sanity table (worst contact / weight, worst acceleration / g, warnings, episodes within
    the limits), the collisions table (:func:`_collision_rows`) and the timestep study (mean
    average rescue time with its 95 % CI per scenario × planner × timestep, and the paired
    difference from the smallest timestep, seed by seed) over the seeds every (scenario, planner,
    timestep) cell has."""
    cells: dict[tuple[str, str, float], dict[int, dict[str, Any]]] = {}
    for r in recs:
        cells.setdefault((r["sc"], r["pl"], r["dt"]), {})[r["seed"]] = r
    seeds = sorted(set.intersection(*(set(v) for v in cells.values())))
    dts = sorted({k[2] for k in cells})
    pairs = sorted({k[:2] for k in cells}, key=lambda k: (len(k[0]), k))
    span = _runs(seeds)
    out = ["## Physics sanity over whole episodes (limits: contact ≤ 3 W, chassis ≤ 2 g, no warning)", "",
           "A chassis acceleration read in a step in which that vehicle touches another goes to the "
           "collision (the next table), every other step to the vehicle's own dynamics.", "",
           "| scenario | planner | timestep | seeds | worst contact / W (body) | worst accel / g (step) "
           "| worst accel / g outside collisions | worst accel / g (0.1 s) | warnings | failed "
           "| episodes with vehicle contacts (events) | worst vehicle–vehicle / W "
           "| episodes within limits | … collisions apart | sim s per CPU s |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for sc, pl in pairs:
        for dt in dts:
            rs = [cells[(sc, pl, dt)][s] for s in seeds]
            worst = max(rs, key=lambda r: r["f_W"])
            sane = [r["f_W"] <= 3.0 and not r["warnings"] and r["status"] == "ok" for r in rs]
            ok = sum(s and r["a_g"] <= 2.0 for s, r in zip(sane, rs, strict=True))
            own = [r.get("a_own_g", math.nan) for r in rs]
            ok_own = sum(s and a <= 2.0 for s, a in zip(sane, own, strict=True))
            sim = sum(r["steps"] * _scenario(sc).episode.step_s for r in rs)
            vv = [r.get("vv", 0) for r in rs]
            out.append(f"| {sc} | {pl} | {dt * 1e3:g} ms | {span} | {worst['f_W']:.2f} ({worst['body']}) "
                       f"| {max(r['a_g'] for r in rs):.2f} | {max(own):.2f} "
                       f"| {max(r.get('a_win_g', math.nan) for r in rs):.2f} "
                       f"| {sum(sum(r['warnings'].values()) for r in rs)} "
                       f"| {sum(r['status'] != 'ok' for r in rs)} | {sum(v > 0 for v in vv)} ({sum(vv)}) "
                       f"| {max(r.get('vv_W', math.nan) for r in rs):.2f} | {ok}/{len(rs)} | {ok_own}/{len(rs)} "
                       f"| {sim / sum(r['cpu'] for r in rs):.0f}× |")
    out += _collision_rows(cells, pairs, dts, seeds)
    out += ["", "## Timestep study (the same episodes): mean average rescue time (steps), 95 % CI", "",
            "| scenario | planner | seeds | " + " | ".join(f"{dt * 1e3:g} ms" for dt in dts) + " | "
            + " | ".join(f"{dt * 1e3:g} − {dts[0] * 1e3:g} ms (paired)" for dt in dts[1:]) + " |",
            "| --- | --- | --- | " + " | ".join("---" for _ in range(2 * len(dts) - 1)) + " |"]
    for sc, pl in pairs:
        vals = {dt: np.array([cells[(sc, pl, dt)][s]["avg"] for s in seeds], dtype=float) for dt in dts}
        out.append(f"| {sc} | {pl} | {span} | " + " | ".join(_ci(vals[dt]) for dt in dts) + " | "
                   + " | ".join(_ci(vals[dt] - vals[dts[0]], signed=True) for dt in dts[1:]) + " |")
    return "\n".join(out) + "\n"


def _collision_rows(cells: dict[tuple[str, str, float], dict[int, dict[str, Any]]],
                    pairs: list[tuple[str, str]], dts: list[float], seeds: list[int]) -> list[str]:
    """Per cell, the vehicle–vehicle contact events (records with ``events``): how many, how many
    closing at ≥ 0.5 m/s (bumps; the rest are vehicles pushing on each other), the fastest
    closing speed, the largest chassis acceleration and force in a collision. The fender
    contact itself is checked against its rating in the tests (a centred head-on impact gives
    F = v √(k M/2)); in episodes the impacts are oblique, driven and sometimes three-way, so the
    table reports them rather than comparing them with that formula."""
    out = ["", "## Vehicle–vehicle collisions in the same episodes", "",
           "| scenario | planner | timestep | events (≥ 0.5 m/s) | fastest closing (m/s) | worst accel / g "
           "| worst force / W |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for sc, pl in pairs:
        for dt in dts:
            ev = [e for s in seeds for e in cells[(sc, pl, dt)][s].get("events", [])]
            out.append(f"| {sc} | {pl} | {dt * 1e3:g} ms | {len(ev)} ({sum(e[3] >= 0.5 for e in ev)}) "
                       f"| {max((e[3] for e in ev), default=0.0):.2f} "
                       f"| {max((e[5] for e in ev), default=0.0):.2f} "
                       f"| {max((e[4] for e in ev), default=0.0):.2f} |")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["speed", "validate", "episodes", "sanity", "report", "endtoend", "build",
                                     "collisions", "terrain"])
    ap.add_argument("--grids", nargs="+", default=["meander", "floodplain"],
                    help="terrain: grid scenarios timed whole (names, paths, or benchmarks/scenarios/NAME.toml)")
    ap.add_argument("--records", type=Path, nargs="+", default=None,
                    help="sanity: append one JSON line per episode to the first; report: read them all")
    ap.add_argument("--timesteps", type=float, nargs="+", default=[0.004, 0.01, 0.02])
    ap.add_argument("--periods", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cases", type=int, default=len(SPEED_CASES), help="speed: the first so many cases")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--planners", nargs="+", default=["greedy"])
    ap.add_argument("--scenarios", nargs="+", default=None,
                    help="default I II III (sanity: SANITY_SCENARIOS, with three and four vehicles)")
    ap.add_argument("--max-steps", type=int, default=None)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--no-compare", action="store_true", help="endtoend: skip the previous code's runs")
    a = ap.parse_args()
    if a.scenarios is None:
        a.scenarios = list(SANITY_SCENARIOS) if a.mode == "sanity" else ["I", "II", "III"]
    if a.mode == "speed":
        text = speed(a.periods, a.repeats, a.cases)
    elif a.mode == "validate":
        text = validate()
    elif a.mode == "collisions":
        text = collisions(a.scenarios, a.planners, a.seeds, a.timesteps)
    elif a.mode == "build":
        text = build_times(a.scenarios, a.repeats)
    elif a.mode == "terrain":
        text = terrain_speed(a.scenarios[0], a.grids, a.planners, a.seeds, a.repeats, a.max_steps)
    elif a.mode == "endtoend":
        text = end_to_end(a.scenarios, a.planners, a.seeds, not a.no_compare)
    elif a.mode == "sanity":
        text = sanity(a.scenarios, a.planners, a.seeds, a.timesteps, a.max_steps,
                      a.records[0] if a.records else None)
    elif a.mode == "report":
        import json

        text = report([json.loads(line) for f in a.records or [] for line in f.read_text().splitlines() if line])

    else:
        text = episodes(a.scenarios, a.planners, a.seeds, a.max_steps)
    print(text)
    if a.out is not None:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        with a.out.open("a", encoding="utf-8") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
