"""System identification of the planner's vehicle model against the MuJoCo vehicle.

The planners plan on eqs (19)–(21) with the scenario's vehicle. The physics vehicle answers a
command (f, φ) differently: its controller tracks eq (19)'s speed and heading within what its
drive, jets, tyres and hull allow. :func:`calibrate` measures how it answers and fits the
planner model's vehicle part (``[planner_model]``, :class:`aavsim.config.PlannerModelConfig`):

1. **Excite** (:func:`excite`). Single vehicles of the scenario's MuJoCo world (victims left out)
   are driven open loop through seeded manoeuvres, in three kinds of run: along the bank (on
   land, heading along the channel), afloat (starting at the victims' start points) and across
   the river (from each vehicle start towards the channel, both banks). Each run strings
   full-throttle runs to the speed cap, steps in f, steering steps at the speeds reached,
   braking from speed to rest and random piecewise-constant commands. Per period the measured
   state ``(p, q, v, θ)``, the command and the true d_ref are recorded; nothing is the planner's.
2. **Fit** (:func:`fit`). With the true river, the model predicts from every recorded state the
   next ``H`` states under the recorded commands (eq 19/21, the medium of each step from the
   model's own position, as a planner rolls it out). ``scipy.optimize.least_squares`` minimises
   the prediction errors at horizons 1…H: position (m), heading times :data:`HEADING_WEIGHT_M`
   and speed times T. The parameters, per medium ``m ∈ {land, water}``: the acceleration
   achieved per commanded f > 0 (``accel_gain``) and f < 0 (``brake_gain``), the heading change
   as a factor on eq (19)'s (``turn_factor``), the speed cap ``max_speed_mps``; afloat the
   share of the current the vehicle drifts with (``water_current_factor``). A parameter that
   the data do not move (no sample where it acts) keeps the scenario's value and says so.
3. **Intervals.** 95 % intervals from the cluster-robust (sandwich) covariance of the estimate,
   ``(JᵀJ)⁻¹ (Σ_c J_cᵀ r_c r_cᵀ J_c) (JᵀJ)⁻¹`` with one cluster per H consecutive start
   states of a run, because overlapping windows share their errors.
   The fitted gains are *effective*: eq (19) moves the vehicle by its speed at the start of
   the period (forward Euler), so under acceleration it falls short by ``a T²/2`` a step, and
   gains above 1 make up for that in the positions. How closely the speed itself follows the
   command is measured apart (:func:`speed_response`) and reported beside them.
4. **Errors** (:func:`prediction_errors`): position RMSE (m) and heading RMSE (deg) at horizons 1
   and H, before (the scenario's model) and after (the fit), on manoeuvres of another seed and
   on NBO episodes in the MuJoCo world, none of which the fit used.

The true world is never changed: the table only changes what the planner believes. The model
has no lag in speed or heading (the paper's has none); where the residual errors show one, the
report's errors say how much is left.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import MediumModel, PlannerModelConfig, Scenario, VehicleStart
from aavsim.sim.episode import EpisodeStart, Observer, StepRecord
from aavsim.sim.truth import Truth

FloatArray = NDArray[np.float64]

#: Planning horizon of the errors and of the fit (steps): NBO's H.
HORIZON = 6
#: Metres of position error one radian of heading error counts as in the fit: at 3 m/rad the fit
#: traded heading for position (held-out heading error +15 % on III), at 10 m/rad it does not.
HEADING_WEIGHT_M = 10.0
#: Periods per excitation run.
RUN_PERIODS = 80
#: Parameters of the fit, in the order of the vector ``x``: (medium, field) or the current factor.
PARAMETERS = (("land", "accel_gain"), ("land", "brake_gain"), ("land", "turn_factor"), ("land", "max_speed_mps"),
              ("water", "accel_gain"), ("water", "brake_gain"), ("water", "turn_factor"),
              ("water", "max_speed_mps"), ("", "water_current_factor"), ("", "entry_speed_factor"),
              ("", "exit_speed_factor"))


@dataclass(frozen=True)
class Record:
    """One recorded run: N+1 measured states and the N commands between them.

    Attributes:
        name: what was driven (``"land 0"``, ``"water 1"``, ``"crossing 0"``, ``"nbo s1000 v2"``).
        states: (N+1, 4) measured (p_m, q_m, v_mps, θ_rad), v through the water when wet.
        controls: (N, 2) commands (f_mps2, φ_rad) of each period.
        depth_ref_m: (N+1,) true d_ref at each state.
    """

    name: str
    states: FloatArray
    controls: FloatArray
    depth_ref_m: FloatArray


@dataclass(frozen=True)
class Estimate:
    """A fitted parameter: value, 95 % interval and whether the data identified it."""

    name: str
    before: float
    value: float
    low: float
    high: float
    identified: bool


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` found (see the module docstring)."""

    scenario: str
    seed: int
    model: PlannerModelConfig
    estimates: tuple[Estimate, ...]
    errors: dict[str, dict[str, dict[str, float]]]
    samples: int
    runs: int
    speed_response: dict[str, float] = dataclasses.field(default_factory=dict)

    def as_json(self) -> dict[str, Any]:
        """The fitted ``parameters``, their intervals and the errors; position RMSE (m) by
        horizon as ``before_rmse_m`` / ``after_rmse_m`` (all held-out data pooled)."""
        pooled = self.errors["held_out"]
        return {
            "scenario": self.scenario, "seed": self.seed, "samples": self.samples, "runs": self.runs,
            "parameters": {e.name: e.value for e in self.estimates},
            "intervals": {e.name: [e.low, e.high] for e in self.estimates},
            "identified": {e.name: e.identified for e in self.estimates},
            "before_rmse_m": {h: pooled[f"before_{h}"]["position_m"] for h in ("1", str(HORIZON))},
            "after_rmse_m": {h: pooled[f"after_{h}"]["position_m"] for h in ("1", str(HORIZON))},
            "errors": self.errors, "speed_response": self.speed_response,
        }


def paper_model(s: Scenario) -> PlannerModelConfig:
    """The scenario's ``planner_model`` with the paper's vehicle part (its river factors kept)."""
    return dataclasses.replace(s.planner_model, land=MediumModel(), water=MediumModel(), water_current_factor=1.0,
                               entry_speed_factor=1.0, exit_speed_factor=1.0)


def model_from_vector(base: PlannerModelConfig, x: Sequence[float] | FloatArray) -> PlannerModelConfig:
    """``base`` with the parameters of :data:`PARAMETERS` set from ``x``."""
    media: dict[str, dict[str, float]] = {"land": {}, "water": {}, "": {}}
    for (medium, name), value in zip(PARAMETERS, x, strict=True):
        media[medium][name] = float(value)
    return dataclasses.replace(base, land=dataclasses.replace(base.land, **media["land"]),
                               water=dataclasses.replace(base.water, **media["water"]), **media[""])


def vector_of(s: Scenario, model: PlannerModelConfig) -> FloatArray:
    """The :data:`PARAMETERS` of ``model`` (a cap left unset is the vehicle's)."""
    out = []
    for medium, name in PARAMETERS:
        if not medium:
            out.append(getattr(model, name))
            continue
        value = getattr(getattr(model, medium), name)
        if value is None:
            value = getattr(s.vehicle, medium).max_speed_mps
        out.append(float(value))
    return np.array(out)


# --- the model's predictions -------------------------------------------------------------------


def _windows(records: Sequence[Record], horizon: int) -> tuple[FloatArray, ...]:
    """Every start state with ``horizon`` recorded steps after it, stacked: the start states
    (W, 4), commands (W, H, 2), measured states after each step (W, H, 4), d_ref at the start (W,)
    and a cluster id (W,) per H consecutive starts of a run."""
    s0, cmd, truth, dref, cluster = [], [], [], [], []
    offset = 0
    for rec in records:
        n = rec.controls.shape[0] - horizon + 1
        if n <= 0:
            continue
        idx = np.arange(n)[:, None] + np.arange(horizon)[None, :]
        s0.append(rec.states[:n])
        cmd.append(rec.controls[idx])
        truth.append(rec.states[idx + 1])
        dref.append(rec.depth_ref_m[:n])
        cluster.append(offset + np.arange(n) // horizon)
        offset += n // horizon + 1
    if not s0:
        raise ValueError(f"no run is longer than the horizon of {horizon} steps")
    return (np.concatenate(s0), np.concatenate(cmd), np.concatenate(truth), np.concatenate(dref),
            np.concatenate(cluster).astype(float))


def predict(s: Scenario, model: PlannerModelConfig, start: FloatArray, controls: FloatArray,
            depth_ref_m: FloatArray) -> FloatArray:
    """The planner model's states after each of H commands from each start (eqs 19–21).

    Args:
        s: the scenario (terrain, true river, vehicle box).
        model: the planner's vehicle model.
        start: (W, 4) start states; controls: (W, H, 2) commands (clipped to the box of the
            medium at each predicted position, as the controller clips them); depth_ref_m: (W,)
            the nominal d_ref of each window.

    Returns:
        (W, H, 4) predicted states.
    """
    k = world.kinematic_constants(s.terrain, s.river, s.vehicle, s.episode.step_s, model)
    p, q, v, th = (start[:, i].copy() for i in range(4))
    out = np.empty((start.shape[0], controls.shape[1], 4))
    prev = None
    for h in range(controls.shape[1]):
        wet, w, wx = world.step_medium(k, s.terrain.grid, p, q, depth_ref_m)
        c = world.clip_controls(controls[:, h], world.medium_bounds(wet, s.vehicle))
        p, q, v, th = world.step_kernel(k, p, q, v, th, c[:, 0], c[:, 1], wet, w, wx, prev)
        prev = wet
        out[:, h] = np.stack([p, q, v, th], axis=-1)
    return out


def _residuals(s: Scenario, model: PlannerModelConfig, win: tuple[FloatArray, ...]) -> FloatArray:
    """(W, H, 4) errors: position east and north (m), heading × :data:`HEADING_WEIGHT_M`, speed × T."""
    start, cmd, truth, dref, _ = win
    pred = predict(s, model, start, cmd, dref)
    dth = (pred[..., 3] - truth[..., 3] + np.pi) % (2.0 * np.pi) - np.pi
    return np.stack([pred[..., 0] - truth[..., 0], pred[..., 1] - truth[..., 1], HEADING_WEIGHT_M * dth,
                     (pred[..., 2] - truth[..., 2]) * s.episode.step_s], axis=-1)


def prediction_errors(s: Scenario, model: PlannerModelConfig, records: Sequence[Record],
                      horizons: Sequence[int] = (1, HORIZON)) -> dict[str, dict[str, float]]:
    """Position RMSE (m) and heading RMSE (deg) of the model's h-step predictions, per horizon."""
    out: dict[str, dict[str, float]] = {}
    for h in horizons:
        start, cmd, truth, dref, _ = _windows(records, h)
        pred = predict(s, model, start, cmd, dref)[:, -1]
        pos = np.hypot(pred[:, 0] - truth[:, -1, 0], pred[:, 1] - truth[:, -1, 1])
        dth = (pred[:, 3] - truth[:, -1, 3] + np.pi) % (2.0 * np.pi) - np.pi
        out[str(h)] = {"position_m": float(np.sqrt(np.mean(pos**2))),
                       "heading_deg": float(np.degrees(np.sqrt(np.mean(dth**2)))), "samples": int(pos.size)}
    return out


def speed_response(s: Scenario, records: Sequence[Record]) -> dict[str, float]:
    """The speed change per period as a share of the command's ``f T cos φ``, median per medium
    and sign of f, over the periods where neither clip of eq (19) binds (|f| ≥ 10 % of the box,
    the speed away from 0 and from the cap): how closely the vehicle's speed itself follows the
    command, apart from the fit (whose gains also absorb eq (19)'s position update, which moves
    the vehicle at the period's starting speed)."""
    out: dict[str, float] = {}
    x = np.concatenate([r.states[:-1] for r in records])
    x1 = np.concatenate([r.states[1:] for r in records])
    u = np.concatenate([r.controls for r in records])
    d = np.concatenate([r.depth_ref_m[:-1] for r in records])
    wet = world.in_river(s.terrain, x[:, 0], x[:, 1], d)
    wet1 = world.in_river(s.terrain, x1[:, 0], x1[:, 1], d)
    box = world.medium_bounds(wet, s.vehicle)
    want = u[:, 0] * s.episode.step_s * np.cos(u[:, 1])
    v1 = x[:, 2] + want
    ok = (np.abs(u[:, 0]) >= 0.1 * box[:, 0]) & (wet == wet1) & (v1 > 0.3) & (v1 < box[:, 2] - 0.3) & (x[:, 2] > 0.3)
    for medium, sel in (("land", ~wet), ("water", wet)):
        for sign, name in ((1.0, "accel"), (-1.0, "brake")):
            m = ok & sel & (np.sign(u[:, 0]) == sign)
            if m.sum() >= 5:
                out[f"{medium}.{name}"] = float(np.median((x1[m, 2] - x[m, 2]) / want[m]))
    return out


# --- the fit -------------------------------------------------------------------------------------


def _bounds(s: Scenario) -> tuple[FloatArray, FloatArray]:
    lo, hi = [], []
    for medium, name in PARAMETERS:
        if name == "max_speed_mps":
            cap = getattr(s.vehicle, medium).max_speed_mps
            lo.append(0.2 * cap)
            hi.append(1.5 * cap)
        elif not medium:
            lo.append(0.0)
            hi.append(2.0)
        else:
            lo.append(0.05)
            hi.append(5.0)
    return np.array(lo), np.array(hi)


def _sandwich(jac: FloatArray, res: FloatArray, clusters: FloatArray, per_window: int) -> FloatArray:
    """Cluster-robust covariance of a least-squares estimate (see the module docstring)."""
    bread = np.linalg.pinv(jac.T @ jac)
    ids = np.repeat(clusters, per_window)
    meat = np.zeros_like(bread)
    for c in np.unique(ids):
        g = jac[ids == c].T @ res[ids == c]
        meat += np.outer(g, g)
    out: FloatArray = bread @ meat @ bread
    return out


def fit(s: Scenario, records: Sequence[Record], horizon: int = HORIZON) -> tuple[PlannerModelConfig,
                                                                                 tuple[Estimate, ...]]:
    """Least-squares fit of the planner model's vehicle part to recorded runs.

    Returns:
        The fitted model (the scenario's river factors kept) and one :class:`Estimate` per
        parameter of :data:`PARAMETERS`.
    """
    from scipy.optimize import least_squares

    base = paper_model(s)
    x0 = vector_of(s, base)
    win = _windows(records, horizon)
    lo, hi = _bounds(s)

    def res(x: FloatArray) -> FloatArray:
        return _residuals(s, model_from_vector(base, x), win).reshape(-1)

    r0 = res(x0)
    # a parameter that moves no residual (e.g. a speed cap never reached) is not identified
    step = 1e-3 * np.maximum(np.abs(x0), 1.0)
    moves = np.array([np.any(res(x0 + step * (np.arange(x0.size) == i)) != r0) for i in range(x0.size)])
    free = np.flatnonzero(moves)

    def res_free(xf: FloatArray) -> FloatArray:
        x = x0.copy()
        x[free] = xf
        return res(x)

    sol = least_squares(res_free, x0[free], bounds=(lo[free], hi[free]), x_scale="jac", diff_step=1e-4)
    x = x0.copy()
    x[free] = sol.x
    cov = _sandwich(sol.jac, sol.fun, win[4], horizon * 4)
    half = 1.96 * np.sqrt(np.maximum(np.diag(cov), 0.0))
    estimates = []
    for i, (medium, name) in enumerate(PARAMETERS):
        key = f"{medium}.{name}" if medium else name
        j = np.flatnonzero(free == i)
        w = float(half[j[0]]) if j.size else 0.0
        estimates.append(Estimate(key, float(x0[i]), float(x[i]), float(x[i] - w), float(x[i] + w), bool(j.size)))
    return _rounded(model_from_vector(base, x)), tuple(estimates)


def _rounded(m: PlannerModelConfig) -> PlannerModelConfig:
    """The fitted model with 4 significant digits (what the table carries)."""
    def r(v: float) -> float:
        return float(f"{v:.4g}")

    def medium(x: MediumModel) -> MediumModel:
        cap = None if x.max_speed_mps is None else r(x.max_speed_mps)
        return MediumModel(r(x.accel_gain), r(x.brake_gain), r(x.turn_factor), cap)

    return dataclasses.replace(m, land=medium(m.land), water=medium(m.water),
                               water_current_factor=r(m.water_current_factor),
                               entry_speed_factor=r(m.entry_speed_factor), exit_speed_factor=r(m.exit_speed_factor))


# --- excitation ----------------------------------------------------------------------------------


def _program(rng: np.random.Generator, n: int) -> FloatArray:
    """(n, 2) normalised commands (u_f, u_φ) ∈ [−1, 1]²: a full-throttle run, steering steps with
    drive and with braking, a brake to rest, then seeded random piecewise-constant commands."""
    rows: list[tuple[float, float]] = [(1.0, 0.0)] * int(rng.integers(6, 10))
    for _ in range(3):
        amp = float(rng.uniform(0.3, 1.0))
        rows += [(float(rng.uniform(0.2, 1.0)), amp)] * 2 + [(float(rng.uniform(0.2, 1.0)), -amp)] * 2
        rows += [(float(rng.uniform(-1.0, -0.2)), amp * float(rng.choice([-1.0, 1.0])))]
    rows += [(float(rng.choice([-1.0, -0.5])), 0.0)] * 5
    while len(rows) < n:
        length = int(rng.integers(1, 5))
        uf = float(rng.choice([-1.0, -0.5, 0.0, 0.5, 1.0, 1.0, 0.5]))
        uphi = 0.0 if rng.random() < 0.4 else float(rng.uniform(-1.0, 1.0))
        rows += [(uf, uphi)] * length
    return np.array(rows[:n], dtype=float)


def _along_channel(s: Scenario, p: float, q: float) -> float:
    """Heading (rad) along the channel at (p, q): −q on the V, the centreline's tangent on a grid."""
    if s.terrain.grid is None:
        return -0.5 * math.pi
    t = s.terrain.grid.tangent(np.array([p]), np.array([q]))[0]
    return math.atan2(float(t[1]), float(t[0]))


def _towards_channel(s: Scenario, p: float, q: float) -> float:
    """Heading (rad) from (p, q) to the nearest point of the channel's centreline."""
    if s.terrain.grid is None:
        return 0.0 if p < 0.0 else math.pi
    c = s.terrain.grid.centreline_m
    i = int(np.argmin(np.hypot(c[:, 0] - p, c[:, 1] - q)))
    return math.atan2(float(c[i, 1] - q), float(c[i, 0] - p))


def excitation_starts(s: Scenario, rng: np.random.Generator) -> list[tuple[str, VehicleStart]]:
    """The runs of :func:`excite`: along the bank and across from every vehicle start (both
    ways along the bank), afloat from every victim start."""
    out = []
    for i, v in enumerate(s.vehicles):
        along = _along_channel(s, v.p_m, v.q_m)
        out.append((f"land {i}+", VehicleStart(v.p_m, v.q_m, along)))
        out.append((f"land {i}-", VehicleStart(v.p_m, v.q_m, along + math.pi)))
        out.append((f"crossing {i}", VehicleStart(v.p_m, v.q_m, _towards_channel(s, v.p_m, v.q_m))))
    for j, t in enumerate(s.targets):
        heading = _along_channel(s, t.p_m, t.q_m) + float(rng.uniform(-0.5 * math.pi, 0.5 * math.pi))
        out.append((f"water {j}", VehicleStart(t.p_m, t.q_m, heading)))
    return out


def drive(s: Scenario, start: VehicleStart, program: FloatArray, name: str, seed: int) -> Record:
    """Drive one MuJoCo vehicle from ``start`` through the normalised ``program`` (each command
    scaled to the box of the medium the vehicle is in at the start of its period)."""
    from aavsim.errors import PhysicsError
    from aavsim.physics.mujoco_truth import MujocoTruth

    one = dataclasses.replace(s, vehicles=(start,))
    truth = MujocoTruth(one, np.random.default_rng(seed), victims_in_scene=False)
    none = np.zeros(0, dtype=bool)
    states, dref, controls = [truth.vehicle_states()[0].copy()], [truth.depth_ref()], []
    try:
        for u in program:
            x = states[-1]
            box = world.control_bounds(x, dref[-1], s.terrain, s.vehicle)
            cmd = np.array([u[0] * box[0], u[1] * box[1]])
            try:
                truth.step(cmd[None, :], none, none)
            except PhysicsError:
                break
            controls.append(cmd)
            states.append(truth.vehicle_states()[0].copy())
            dref.append(truth.depth_ref())
            if not _on_map(s, states[-1]):
                break
    finally:
        truth.close()
    return Record(name, np.array(states), np.array(controls).reshape(-1, 2), np.array(dref))


def _on_map(s: Scenario, x: FloatArray) -> bool:
    (p0, p1), (q0, q1) = s.terrain.p_range_m, s.terrain.q_range_m
    return bool(p0 + 5.0 < x[0] < p1 - 5.0 and q0 + 5.0 < x[1] < q1 - 5.0)


def excite(s: Scenario, seed: int, periods: int = RUN_PERIODS) -> list[Record]:
    """Every run of :func:`excitation_starts` with its seeded program (see the module docstring)."""
    rng = np.random.default_rng(seed)
    runs = excitation_starts(s, rng)
    return [drive(s, start, _program(rng, periods), name, seed) for name, start in runs]


class _CommandLog(Observer):
    """An episode observer keeping each period's commands and the true states and d_ref."""

    def __init__(self) -> None:
        self.states: list[FloatArray] = []
        self.controls: list[FloatArray] = []
        self.dref: list[float] = []

    def on_start(self, start: EpisodeStart) -> None:
        self.states.append(np.asarray(start.vehicles, dtype=float).copy())
        self.dref.append(float(start.depth_ref_true_m))

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        self.controls.append(np.asarray(record.plan.controls, dtype=float).copy())
        self.states.append(np.asarray(record.vehicles, dtype=float).copy())
        self.dref.append(float(record.depth_ref_true_m))

    def records(self, label: str) -> list[Record]:
        x, u, d = np.array(self.states), np.array(self.controls), np.array(self.dref)
        return [Record(f"{label} v{i}", x[:, i], u[:, i], d) for i in range(x.shape[1])]


def planner_episodes(s: Scenario, seeds: Sequence[int], planner: str = "nbo",
                     max_steps: int = 80) -> list[Record]:
    """The per-vehicle records of ``planner``'s MuJoCo episodes (held-out data for the errors)."""
    from aavsim.sim.episode import run_episode

    out: list[Record] = []
    for seed in seeds:
        log = _CommandLog()
        run_episode(s, planner, "mujoco", seed, observers=(log,), max_steps=max_steps)
        out += log.records(f"{planner} s{seed}")
    return out


def calibrate(s: Scenario, seed: int = 0, *, episodes: Sequence[int] | None = None,
              progress: Callable[[str], None] | None = None) -> Calibration:
    """Excite, fit and measure (the module docstring): the whole of ``aavsim calibrate``.

    Args:
        s: the scenario (its MuJoCo vehicle and world).
        seed: the excitation's seed; the held-out manoeuvres use ``seed + 1``.
        episodes: seeds of the held-out NBO episodes (default ``seed + 1000`` and ``+ 1001``).
        progress: called with a line per stage.
    """
    say = progress or (lambda _line: None)
    train = excite(s, seed)
    say(f"excited: {len(train)} runs, {sum(r.controls.shape[0] for r in train)} periods")
    model, estimates = fit(s, train)
    say("fitted")
    held = excite(s, seed + 1)
    nbo = planner_episodes(s, list(episodes) if episodes is not None else [seed + 1000, seed + 1001])
    say(f"held out: {len(held)} manoeuvre runs, {len(nbo)} NBO vehicle paths")
    paper = paper_model(s)
    errors: dict[str, dict[str, dict[str, float]]] = {}
    for label, recs in (("fit", train), ("manoeuvres", held), ("nbo", nbo), ("held_out", held + nbo)):
        if not recs:
            continue
        for which, m in (("before", paper), ("after", model)):
            for h, e in prediction_errors(s, m, recs).items():
                errors.setdefault(label, {})[f"{which}_{h}"] = e
    return Calibration(s.name, seed, model, estimates, errors, sum(r.controls.shape[0] for r in train), len(train),
                       speed_response(s, train))


def table_toml(c: Calibration) -> str:
    """The ``[planner_model]`` table a scenario file can carry (river factors as the scenario's)."""
    m = c.model
    lines = [f"# aavsim calibrate --scenario {c.scenario} --seed {c.seed}: the planner's vehicle model",
             "# fitted to the MuJoCo vehicle (the true world is unchanged)",
             "[planner_model]", f"river_c1_factor = {m.river_c1_factor!r}", f"river_c2_factor = {m.river_c2_factor!r}",
             f"water_current_factor = {m.water_current_factor!r}",
             f"entry_speed_factor = {m.entry_speed_factor!r}", f"exit_speed_factor = {m.exit_speed_factor!r}"]
    for medium in ("land", "water"):
        x = getattr(m, medium)
        lines += ["", f"[planner_model.{medium}]", f"accel_gain = {x.accel_gain!r}", f"brake_gain = {x.brake_gain!r}",
                  f"turn_factor = {x.turn_factor!r}"]
        if x.max_speed_mps is not None:
            lines.append(f"max_speed_mps = {x.max_speed_mps!r}")
    return "\n".join(lines) + "\n"


def report(c: Calibration) -> str:
    """The parameters with their intervals and the errors before → after, as text."""
    lines = [f"calibration of {c.scenario} (seed {c.seed}): {c.runs} runs, {c.samples} periods fitted", "",
             f"{'parameter':<28}{'before':>9}{'after':>9}   95 % interval"]
    for e in c.estimates:
        ci = f"[{e.low:.3f}, {e.high:.3f}]" if e.identified else "not identified (kept)"
        lines.append(f"{e.name:<28}{e.before:>9.3f}{e.value:>9.3f}   {ci}")
    if c.speed_response:
        lines += ["", "the speed's own response (median Δv / (f T cos φ), clips apart): "
                  + ", ".join(f"{k} {v:.3f}" for k, v in c.speed_response.items())]
    lines += ["", f"{'prediction error (RMSE)':<28}{'h':>3}{'before':>10}{'after':>10}"]
    for label in (x for x in ("manoeuvres", "nbo", "fit") if x in c.errors):
        for h in ("1", str(HORIZON)):
            b, a = c.errors[label][f"before_{h}"], c.errors[label][f"after_{h}"]
            lines.append(f"{label + ' position (m)':<28}{h:>3}{b['position_m']:>10.2f}{a['position_m']:>10.2f}")
            lines.append(f"{label + ' heading (deg)':<28}{h:>3}{b['heading_deg']:>10.2f}{a['heading_deg']:>10.2f}")
    return "\n".join(lines)


__all__ = ["HORIZON", "PARAMETERS", "Calibration", "Estimate", "Record", "calibrate", "drive", "excite", "fit",
           "model_from_vector", "planner_episodes", "predict", "prediction_errors", "report", "table_toml",
           "vector_of"]
