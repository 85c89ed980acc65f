"""``aavsim calibrate``: the fit recovers a known vehicle, the report's errors, the table round trip."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from aavsim import calibrate as cal
from aavsim import world
from aavsim.cli import main
from aavsim.config import MediumModel, PlannerModelConfig, load_scenario

S = load_scenario("I")
KNOWN = PlannerModelConfig(land=MediumModel(1.2, 0.7, 0.85, 5.2), water=MediumModel(1.4, 1.6, 0.75, 2.2),
                           water_current_factor=0.9, entry_speed_factor=0.8, exit_speed_factor=0.7)


def _synthetic(model: PlannerModelConfig, starts: list[tuple[float, float, float]], seed: int,
               program: np.ndarray | None = None) -> list[cal.Record]:
    """Runs driven on the kinematic model ``model`` itself (noise-free), as :func:`cal.drive` records them."""
    rng = np.random.default_rng(seed)
    out = []
    for i, (p, q, th) in enumerate(starts):
        u = cal._program(rng, 60) if program is None else program
        k = world.kinematic_constants(S.terrain, S.river, S.vehicle, S.episode.step_s, model)
        x, prev = np.array([p, q, 0.0, th]), None
        states, controls = [x], []
        for step in range(u.shape[0]):
            wet, w, wx = world.step_medium(k, None, x[:1], x[1:2], S.river.depth_ref_m)
            c = u[step] * world.medium_bounds(wet, S.vehicle)[0, :2]
            x = np.concatenate(world.step_kernel(k, *(x[i:i + 1] for i in range(4)), c[0], c[1], wet, w, wx, prev))
            prev = wet
            states.append(x)
            controls.append(c)
        out.append(cal.Record(f"synthetic {i}", np.array(states), np.array(controls),
                              np.full(len(states), S.river.depth_ref_m)))
    return out


def test_the_fit_recovers_a_known_vehicle() -> None:
    records = _synthetic(KNOWN, [(-90.0, -100.0, 0.5 * np.pi), (-90.0, 0.0, -0.5 * np.pi), (-60.0, 0.0, 0.0),
                                 (-20.0, 50.0, 0.3), (10.0, -50.0, 2.0)], seed=3)
    model, estimates = cal.fit(S, records)
    want = cal.vector_of(S, KNOWN)
    got = np.array([e.value for e in estimates])
    assert all(e.identified for e in estimates)
    # within 1 %: a transition on the first step of a window is not in the model (nor in a planner's rollout)
    np.testing.assert_allclose(got, want, rtol=1e-2)
    assert all(e.low <= e.value <= e.high for e in estimates)
    assert cal.prediction_errors(S, model, records)["6"]["position_m"] < 0.1


def test_what_the_runs_do_not_reach_is_kept_and_said() -> None:
    """Runs only on land (the west bank, along the river) identify nothing afloat."""
    straight = np.array([(1.0, 0.0)] * 8 + [(0.5, 0.0), (-0.5, 0.0)] * 3 + [(-1.0, 0.0)] * 4 + [(1.0, 0.0)] * 8)
    records = _synthetic(KNOWN, [(-90.0, -100.0, 0.5 * np.pi), (-80.0, 0.0, -0.5 * np.pi)], 4, straight)
    assert all((r.states[:, 0] < -50.0).all() for r in records)
    model, estimates = cal.fit(S, records)
    by = {e.name: e for e in estimates}
    assert not by["water.accel_gain"].identified and by["water.accel_gain"].value == 1.0
    assert not by["water_current_factor"].identified and model.water_current_factor == 1.0
    assert by["land.accel_gain"].identified and by["land.accel_gain"].value == pytest.approx(1.2, rel=2e-3)
    assert not by["land.turn_factor"].identified  # never steered
    assert "not identified (kept)" in cal.report(dataclasses.replace(
        cal.calibrate(S, seed=0, episodes=[]), estimates=estimates))


@pytest.fixture(scope="module")
def result() -> cal.Calibration:
    return cal.calibrate(S, seed=5, episodes=[1005])


def test_calibration_of_the_mujoco_vehicle_reports_every_parameter_and_error(result: cal.Calibration) -> None:
    names = [e.name for e in result.estimates]
    assert names == [f"{m}.{n}" if m else n for m, n in cal.PARAMETERS]
    out = result.as_json()
    assert set(out["before_rmse_m"]) == set(out["after_rmse_m"]) == {"1", "6"}
    assert set(out["parameters"]) == set(names)
    # least squares cannot do worse than its start on the data it fitted
    fit = result.errors["fit"]
    assert fit["after_6"]["position_m"] <= fit["before_6"]["position_m"]
    for label in ("manoeuvres", "nbo", "held_out"):
        assert result.errors[label]["before_1"]["samples"] > 0
    text = cal.report(result)
    assert "land.accel_gain" in text and "nbo position (m)" in text


def test_calibration_is_deterministic(result: cal.Calibration) -> None:
    again = cal.calibrate(S, seed=5, episodes=[1005])
    assert again.model == result.model
    assert again.errors == result.errors


def test_the_table_round_trips_through_a_scenario_file(result: cal.Calibration, tmp_path: Path) -> None:
    path = tmp_path / "I_calibrated.toml"
    path.write_text('name = "I-calibrated"\n' + cal.table_toml(result), encoding="utf-8")
    loaded = load_scenario(path)
    assert loaded.planner_model == result.model
    assert loaded.river == S.river and loaded.vehicle == S.vehicle  # the truth is unchanged


def test_cli_writes_the_table_and_prints_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "pm.toml"
    assert main(["calibrate", "--scenario", "I", "--seed", "5", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["scenario"] == "I" and set(data["after_rmse_m"]) == {"1", "6"}
    assert "[planner_model.land]" in out.read_text(encoding="utf-8")
    assert main(["calibrate", "--scenario", "I", "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip() == f"aavsim: error: --out: {out}: exists; give --overwrite to replace it"


@pytest.mark.parametrize(("args", "message"), [
    (["--scenario", "I", "--out", "pm.txt"], "aavsim: error: --out: pm.txt: expected a path ending in .toml"),
    (["--scenario", "nope"], "aavsim: error: unknown scenario 'nope'; allowed: I, II, III, floodplain, heightmap, "
                             "meander, <path to a .toml file>"),
])
def test_cli_errors_are_one_line(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", *args]) == 2
    assert capsys.readouterr().err.strip() == message
