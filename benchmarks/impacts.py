"""What touches what at an episode's contact-force and acceleration peaks (by hand).

    python benchmarks/impacts.py EPISODE [EPISODE ...] [--force-w 2.0] [--accel-g 1.5]
    python benchmarks/impacts.py --sweep WORLD --scenarios meander floodplain --planners greedy --seeds 0-99

``EPISODE`` is ``world:scenario:planner:seed``, ``world`` one of ``mujoco`` (the MuJoCo preset)
and ``paper`` (MuJoCo vehicles and victims, paper sensing), e.g. ``mujoco:meander:greedy:31``.
The episode runs as the campaign runs it (the compiled reads, but the physics steps in the Python
loop so that every step is looked at: the same physics bit for bit). Every physics step whose
largest contact normal force passes ``--force-w`` weights, or a chassis acceleration (gravity
excluded, outside vehicle–vehicle contact) ``--accel-g`` g, is a *strike* step; strikes less than
0.5 s apart are one event, printed at its worst step: the time, the contacts above 0.05 W (the two
geoms and bodies, the normal force in weights, the penetration, the contact normal's z, whether
a wheel plane, the heightfield or a fender carries it), and each vehicle's pose (speed, vertical
speed, pitch and roll), its acceleration, the terrain under it (elevation, slope, the hull's
lowest corner's clearance above the heightfield), the water depth there (wet or dry), and its
wheel planes' jump since the previous step. The last line gives the episode's physics summary.

``--sweep WORLD`` instead runs every (seed, scenario, planner) of that world in the ordinary
compiled loop and prints one JSON line per episode: the peak contact force (W), the own-dynamics
peak (g), the vehicle contacts and the hull strikes on victims and on the terrain (counts, total
force in W, acceleration in g).
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from aavsim import config
from aavsim import terrain as grids
from aavsim.physics import _kernels
from aavsim.physics.contacts import ContactMonitor
from aavsim.physics.mujoco_truth import MujocoTruth
from aavsim.sim.episode import run_episode

G = 9.81
#: Strikes less than this apart (s) are one event.
EVENT_GAP_S = 0.5


def _name(m: mujoco.MjModel, kind: Any, i: int) -> str:
    return str(mujoco.mj_id2name(m, kind, i) or f"#{i}")


def _carrier(m: mujoco.MjModel, g1: int, g2: int) -> str:
    """What carries a contact: a wheel plane, the heightfield (a hull's: a terrain strike), a hull
    and a victim, two fenders or something else."""
    names = (_name(m, mujoco.mjtObj.mjOBJ_GEOM, g1), _name(m, mujoco.mjtObj.mjOBJ_GEOM, g2))
    hull = any(n.endswith("/hull") for n in names)
    if any(n.startswith("ground_") for n in names):
        return "wheel plane"
    if "terrain" in names:
        return "hull–terrain (heightfield)" if hull else "heightfield"
    if hull and any(n.startswith("victim_") for n in names):
        return "hull–victim"
    if all(n.endswith("fender") for n in names):
        return "fenders"
    return "other"


def _grid(truth: MujocoTruth) -> grids.TerrainGrid:
    """The scenario's terrain grid (the procedural valleys have one)."""
    grid = truth.scenario.terrain.grid
    assert grid is not None, "a grid terrain (meander, floodplain, ...)"
    return grid


def _hull_clearance(truth: MujocoTruth, v: Any, grid: grids.TerrainGrid) -> float:
    """The lowest of the hull box's 8 corners above the heightfield under it (m; < 0 inside)."""
    d = truth.data
    x, r = d.xpos[v.body_id], d.xmat[v.body_id].reshape(3, 3)
    hx, hy, hz = v.hull_half_extents_m
    best = math.inf
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                c = x + r @ (np.array(v.hull_center_m) + np.array([sx * hx, sy * hy, sz * hz]))
                h, _, _ = _kernels._height_gradient(grid.z, grid.geometry, float(c[0]), float(c[1]))
                best = min(best, float(c[2] - h))
    return best


def _vehicle_line(truth: MujocoTruth, i: int, jump: float) -> str:
    d, grid, v = truth.data, _grid(truth), truth.arena.vehicles[i]
    x, r = d.xpos[v.body_id], d.xmat[v.body_id].reshape(3, 3)
    vel = d.qvel[v.dof_adr:v.dof_adr + 3]
    acc = d.qacc[v.dof_adr:v.dof_adr + 3]
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, -r[2, 0]))))
    roll = math.degrees(math.atan2(r[2, 1], r[2, 2]))
    h, gx, gy = _kernels._height_gradient(grid.z, grid.geometry, float(x[0]), float(x[1]))
    depth = float(grids.depth(grid, x[0], x[1], truth.depth_ref()))
    heading = math.atan2(r[1, 0], r[0, 0])
    along = gx * math.cos(heading) + gy * math.sin(heading)  # the slope ahead (rise/run)
    return (f"    aav_{i}: p,q=({x[0]:.1f},{x[1]:.1f}) z-h={x[2] - h:.2f} m speed={math.hypot(vel[0], vel[1]):.2f} "
            f"vz={vel[2]:+.2f} m/s pitch={pitch:+.1f} roll={roll:+.1f} deg |a|={np.linalg.norm(acc) / G:.2f} g "
            f"(z {acc[2] / G:+.2f}) slope={math.degrees(math.atan(math.hypot(gx, gy))):.1f} deg "
            f"(ahead {math.degrees(math.atan(along)):+.1f}) ground={h:.2f} m depth={depth:.2f} m "
            f"{'wet' if depth > 0 else 'dry'} hull clearance={_hull_clearance(truth, v, grid):+.3f} m "
            f"plane jump={jump * 1000:.1f} mm")


def _victim_line(truth: MujocoTruth, j: int) -> str:
    """Victim ``j``: where it lies, its tilt, the ground and water there, the nearest vehicle."""
    d, grid, h = truth.data, _grid(truth), truth.arena.victims[j]
    x, r = d.xpos[h.body_id], d.xmat[h.body_id].reshape(3, 3)
    ground, _, _ = _kernels._height_gradient(grid.z, grid.geometry, float(x[0]), float(x[1]))
    depth = float(grids.depth(grid, x[0], x[1], truth.depth_ref()))
    near = min((float(np.linalg.norm(d.xpos[v.body_id][:2] - x[:2])), i) for i, v in enumerate(truth.arena.vehicles))
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, r[2, 2]))))
    return (f"    victim_{j}: p,q=({x[0]:.1f},{x[1]:.1f}) z-ground={x[2] - ground:+.3f} m tilt={tilt:.0f} deg "
            f"depth={depth:.2f} m active={bool(truth._active[j])} nearest vehicle aav_{near[1]} at {near[0]:.2f} m")


def _contact_lines(truth: MujocoTruth, weight: float) -> list[str]:
    m, d = truth.model, truth.data
    con = d.contact
    ncon = int(d.ncon)
    force = d.efc_force[con.efc_address[:ncon]] if ncon else np.zeros(0)
    lines: list[str] = []
    victims: set[int] = set()
    for k in np.argsort(-force):
        if force[k] < 0.05 * weight:
            break
        g1, g2 = int(con.geom[k, 0]), int(con.geom[k, 1])
        b1, b2 = (_name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) for g in (g1, g2))
        lines.append(f"    {force[k] / weight:5.2f} W  {_name(m, mujoco.mjtObj.mjOBJ_GEOM, g1)} ({b1}) – "
                     f"{_name(m, mujoco.mjtObj.mjOBJ_GEOM, g2)} ({b2})  dist={con.dist[k] * 1000:+.1f} mm "
                     f"n_z={con.frame[k, 2]:+.2f}  [{_carrier(m, g1, g2)}]")
        victims.update(int(b[7:].split("/")[0]) for b in (b1, b2) if b.startswith("victim_"))
    return lines + [_victim_line(truth, j) for j in sorted(victims)]


class Watcher:
    """Looks at every physics step of one MuJoCo world (installed by :func:`watch`)."""

    def __init__(self, force_w: float, accel_g: float) -> None:
        self.force_w, self.accel_g = force_w, accel_g
        self.truth: MujocoTruth | None = None
        self.events: list[dict[str, Any]] = []
        self._planes_prev: np.ndarray | None = None

    def look(self, monitor: ContactMonitor) -> None:
        truth = self.truth
        if truth is None or truth._contacts is not monitor:
            return
        d = truth.data
        weight = truth.scenario.physics.vehicle_mass_kg * G
        ncon = int(d.ncon)
        force = float(d.efc_force[d.contact.efc_address[:ncon]].max()) / weight if ncon else 0.0
        own = [i for i in range(len(truth.arena.vehicles)) if i not in monitor._settling
               and truth.data.time - monitor._touch_t[i] > truth._dt * 0.5]
        acc = [float(np.linalg.norm(d.qacc[truth.arena.vehicles[i].dof_adr:][:3])) / G for i in own]
        worst_a = max(acc, default=0.0)
        jumps = self._plane_jumps(truth)
        if force < self.force_w and worst_a < self.accel_g:
            return
        severity = max(force / self.force_w, worst_a / self.accel_g)
        t = float(d.time)
        last = self.events[-1] if self.events else None
        if last is not None and t - last["t_end"] < EVENT_GAP_S:
            last["t_end"] = t
            last["steps"] += 1
            if severity <= last["severity"]:
                return
            event = last
        else:
            event = {"t_end": t, "steps": 1}
            self.events.append(event)
        lines = [_vehicle_line(truth, i, jumps[i]) + f" last fender touch {t - monitor._touch_t[i]:.2f} s ago"
                 for i in range(len(truth.arena.vehicles))]
        event.update(severity=severity, t=t, force_w=force, accel_g=worst_a, contacts=_contact_lines(truth, weight),
                     vehicles=lines)

    def _plane_jumps(self, truth: MujocoTruth) -> list[float]:
        """Per vehicle the largest step of a wheel plane at its previous origin since the previous
        physics step, n · (o_prev − o) (m): a smooth surface gives its curvature times the square of
        the move, a plane that jumps the jump."""
        planes = truth.arena.wheel_planes
        if planes is None:
            return [0.0] * len(truth.arena.vehicles)
        d = truth.data
        ids = planes.rows[:, 1:]
        now = d.mocap_pos[ids].copy()  # (N, 4, 3)
        quat = d.mocap_quat[ids]
        w, x, y = quat[..., 0], quat[..., 1], quat[..., 2]  # z = 0: the rotation taking +z to n
        n = np.stack([2.0 * w * y, -2.0 * w * x, 1.0 - 2.0 * (x * x + y * y)], axis=-1)
        prev, self._planes_prev = self._planes_prev, now
        if prev is None:
            return [0.0] * now.shape[0]
        step = np.abs((n * (prev - now)).sum(axis=-1))
        return [float(step[i].max()) for i in range(now.shape[0])]


def watch(watcher: Watcher) -> Callable[[], None]:
    """Route every MuJoCo world's steps through the Python loop and ``watcher``; returns the undo."""
    init, peaks, sample = MujocoTruth.__init__, ContactMonitor.sample_peaks_compiled, ContactMonitor.sample_compiled

    def new_init(self: MujocoTruth, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        self._raw = None  # the Python step loop, its reads compiled: the same physics
        watcher.truth = self

    def new_peaks(self: ContactMonitor) -> None:
        peaks(self)
        watcher.look(self)

    def new_sample(self: ContactMonitor) -> None:
        sample(self)
        watcher.look(self)

    MujocoTruth.__init__ = new_init  # type: ignore[method-assign]
    ContactMonitor.sample_peaks_compiled = new_peaks  # type: ignore[method-assign]
    ContactMonitor.sample_compiled = new_sample  # type: ignore[method-assign]

    def undo() -> None:
        MujocoTruth.__init__ = init  # type: ignore[method-assign]
        ContactMonitor.sample_peaks_compiled = peaks  # type: ignore[method-assign]
        ContactMonitor.sample_compiled = sample  # type: ignore[method-assign]
    return undo


def run(episode: str, force_w: float, accel_g: float) -> None:
    world, scenario, planner, seed = episode.split(":")
    watcher = Watcher(force_w, accel_g)
    undo = watch(watcher)
    try:
        result = run_episode(config.load_scenario(scenario), planner, "mujoco", int(seed), **_world(world))
    finally:
        undo()
    print(f"## {episode}: {len(watcher.events)} strike events (≥ {force_w} W or ≥ {accel_g} g)")
    for e in watcher.events:
        print(f"  t={e['t']:.3f} s ({e['steps']} steps to {e['t_end']:.2f} s): max contact {e['force_w']:.2f} W, "
              f"own |a| {e['accel_g']:.2f} g")
        print("\n".join(e["contacts"] + e["vehicles"]))
    for ev in watcher.truth.vehicle_contact_events() if watcher.truth is not None else ():
        weight = config.load_scenario(scenario).physics.vehicle_mass_kg * G
        print(f"  vehicle contact t={ev.t_s:.2f} s aav_{ev.vehicles[0]}–aav_{ev.vehicles[1]} closing "
              f"{ev.closing_speed_mps:.2f} m/s, peak {ev.peak_force_n / weight:.2f} W, {ev.peak_accel_mps2 / G:.2f} g")
    phys = result.summary()["physics"]
    keys = ("peak_contact_force_N", "peak_contact_body", "peak_accel_no_collision_mps2", "peak_accel_window_mps2",
            "vehicle_contacts", "terrain_strikes", "peak_terrain_strike_force_N", "victim_strikes",
            "peak_victim_strike_force_N", "peak_victim_strike_accel_mps2")
    print("  physics: " + ", ".join(f"{k}={phys[k]:.4g}" if isinstance(phys[k], float) else f"{k}={phys[k]}"
                                    for k in keys if k in phys))


def _world(world: str) -> dict[str, Any]:
    """``run_episode``'s factor overrides of a world (``mujoco``: the preset, ``paper``)."""
    return {"vehicles": "mujoco", "victims": "mujoco", "sensing": "paper"} if world == "paper" else {}


def sweep(world: str, scenarios: list[str], planners: list[str], seeds: list[int]) -> None:
    """One JSON line per episode (the module docstring)."""
    loaded = {name: config.load_scenario(name) for name in scenarios}
    for seed in seeds:
        for name, s in loaded.items():
            weight = s.physics.vehicle_mass_kg * G
            for planner in planners:
                ph = run_episode(s, planner, "mujoco", seed, **_world(world)).physics or {}
                rec: dict[str, Any] = {"world": world, "sc": name, "pl": planner, "seed": seed,
                                       "f_W": ph["peak_contact_force_N"] / weight,
                                       "a_own_g": ph["peak_accel_no_collision_mps2"] / G, "vv": ph["vehicle_contacts"]}
                for kind, short in (("victim", "vs"), ("terrain", "ts")):
                    rec |= {short: ph[f"{kind}_strikes"], f"{short}_W": ph[f"peak_{kind}_strike_force_N"] / weight,
                            f"{short}_a_g": ph[f"peak_{kind}_strike_accel_mps2"] / G}
                print(json.dumps(rec), flush=True)


def _seeds(text: str) -> list[int]:
    """``0-99`` or ``3,5,7``."""
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(x) for x in text.split(",")]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("episodes", nargs="*", help="world:scenario:planner:seed (world mujoco or paper)")
    ap.add_argument("--sweep", choices=("mujoco", "paper"), help="sweep this world instead (JSON lines)")
    ap.add_argument("--scenarios", nargs="+", default=["meander", "floodplain"])
    ap.add_argument("--planners", nargs="+", default=["nbo", "nbo-primitives", "nbo-decentralised", "greedy"])
    ap.add_argument("--seeds", type=_seeds, default=list(range(100)), help="0-99 or 3,5,7")
    ap.add_argument("--force-w", type=float, default=2.0, help="contact force threshold (vehicle weights)")
    ap.add_argument("--accel-g", type=float, default=1.5, help="own chassis acceleration threshold (g)")
    args = ap.parse_args(argv)
    if args.sweep:
        sweep(args.sweep, args.scenarios, args.planners, args.seeds)
        return
    for episode in args.episodes:
        run(episode, args.force_w, args.accel_g)


if __name__ == "__main__":
    main()
