"""The Rerun recorder: the .rrd opens with Rerun's reader, holds the documented entities at the
right time points, and never changes the episode."""

from __future__ import annotations

import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from aavsim.config import load_scenario, with_overrides
from aavsim.errors import ConfigError
from aavsim.output import recorder as record
from aavsim.output.recorder import RerunRecorder, ellipses_2sigma
from aavsim.sim.episode import TIMING_KEYS, EpisodeResult, EpisodeStart, Observer, StepRecord, run_episode
from aavsim.sim.truth import Truth

STEPS = 5


class _Spy(Observer):
    """Keeps what the episode showed the observers."""

    def __init__(self) -> None:
        self.records: list[StepRecord] = []

    def on_start(self, start: EpisodeStart) -> None:
        pass

    def on_step(self, record: StepRecord, truth: Truth) -> None:
        self.records.append(record)

    def on_end(self, result: EpisodeResult) -> None:
        pass


def _chunks(path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = defaultdict(list)
    for c in RrdReader(path).stream().collect().stream():
        out[c.entity_path].append(c)
    return out


def _column(chunks: list[Any], name: str) -> list[Any]:
    return [v for c in chunks if not c.is_static for v in c.to_record_batch().column(name).to_pylist()]


def _short_run(tmp_path: Path, steps: int = STEPS, **overrides: Any) -> tuple[Path, _Spy, EpisodeResult]:
    scenario = with_overrides(load_scenario("I"), overrides) if overrides else load_scenario("I")
    path = tmp_path / "episode.rrd"
    spy = _Spy()
    result = run_episode(scenario, "greedy", "kinematic", 3, observers=[RerunRecorder(path), spy],
                         max_steps=steps)
    return path, spy, result


def _plain(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def test_rrd_verifies_with_the_rerun_cli(tmp_path: Path) -> None:
    path, _, _ = _short_run(tmp_path)
    exe = Path(sys.executable).with_name("rerun")
    out = subprocess.run([str(exe), "rrd", "verify", str(path)], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    reader = RrdReader(path)
    assert len(reader.recordings()) == 1
    assert len(reader.blueprints()) == 1  # the default blueprint travels with the file


def test_entities_and_time_points_of_a_short_episode(tmp_path: Path) -> None:
    path, _, result = _short_run(tmp_path)
    assert result.steps == STEPS
    chunks = _chunks(path)
    static = ["/scenario", "/world", "/world/terrain", "/world/river/extent"]
    for entity in static:
        assert chunks[entity] and all(c.is_static for c in chunks[entity]), entity
    # (entity, number of time points): poses from k = 0, per-step data from k = 1.
    expected = {"/world/aav/0": STEPS + 1, "/world/aav/1": STEPS + 1, "/world/aav/0/path": STEPS + 1,
                "/world/target/0/truth": STEPS + 1, "/world/target/1/truth": STEPS + 1,
                "/world/river/surface": STEPS + 1, "/metrics/depth_ref/true": STEPS + 1,
                "/world/target/0/track": STEPS, "/world/target/1/track/ellipse": STEPS,
                "/world/target/1/track/no_fix": STEPS, "/world/plan/0/nominal": STEPS,
                "/world/plan/1/assignment": STEPS, "/metrics/distance/0": STEPS,
                "/metrics/planner_ms": STEPS, "/metrics/rescued": STEPS + 1,
                "/metrics/objective": STEPS, "/metrics/depth_ref/estimate": STEPS,
                "/map/aav": STEPS + 1, "/map/track": STEPS, "/map/plan": STEPS}
    for entity, n in expected.items():
        steps = _column(chunks[entity], "step")
        assert sorted(steps) == list(range(STEPS + 1 - n, STEPS + 1)), entity
    times = _column(chunks["/world/aav/0"], "sim_time")
    assert [t.total_seconds() for t in sorted(times)] == [float(k) for k in range(STEPS + 1)]
    text = chunks["/scenario"][0].to_record_batch().column("TextDocument:text").to_pylist()[0][0]
    assert "two vehicles on opposite banks" in text


def test_vehicle_boxes_have_real_dimensions_and_follow_the_true_path(tmp_path: Path) -> None:
    path, _, result = _short_run(tmp_path)
    chunks = _chunks(path)
    box = next(c for c in chunks["/world/aav/1"] if c.is_static).to_record_batch()
    assert np.allclose(box.column("Boxes3D:half_sizes").to_pylist()[0][0],
                       [1.5, 0.9, record.VEHICLE_HEIGHT_M / 2])
    centres = np.array([row[0] for row in _column(chunks["/world/aav/1"], "Boxes3D:centers")])
    assert np.allclose(centres[:, :2], result.vehicle_paths[:, 1, :2], atol=1e-4)
    quats = np.array([row[0] for row in _column(chunks["/world/aav/1"], "Boxes3D:quaternions")])
    yaw = 2.0 * np.arctan2(quats[:, 2], quats[:, 3])  # (x, y, z, w), rotation about z only
    assert np.allclose(np.cos(yaw), np.cos(result.vehicle_paths[:, 1, 3]), atol=1e-5)
    last_path = _column(chunks["/world/aav/1/path"], "LineStrips3D:strips")[-1][0]
    assert len(last_path) == STEPS + 1


def test_no_fix_marker_exactly_on_steps_without_observation(tmp_path: Path) -> None:
    path, spy, _ = _short_run(tmp_path, steps=12, **{"sensor.sink_prob": 0.6})
    chunks = _chunks(path)
    for j in range(2):
        rows = chunks[f"/world/target/{j}/track/no_fix"]
        marked = [len(p) == 1 for p in _column(rows, "Points3D:positions")]
        expected = [bool(r.active[j] and not r.observed[j]) for r in spy.records]
        assert marked == expected
    assert any(not r.observed.all() for r in spy.records)  # the override made some


def test_rescues_are_text_log_events_and_tracks_clear_after_rescue(tmp_path: Path) -> None:
    path, spy, result = _short_run(tmp_path, steps=300)
    assert result.rescued == 2
    chunks = _chunks(path)
    texts = [row[0] for row in _column(chunks["/events"], "TextLog:text")]
    assert [t for t in texts if "rescued by" in t] == [e for r in spy.records for e in r.events]
    assert texts[-1].startswith("episode ok: 2/2 rescued")
    j = result.rescue_points[0]["target"]
    k = result.rescue_points[0]["step"]
    tracks = _column(chunks[f"/world/target/{j}/track"], "Points3D:positions")
    assert [len(p) for p in tracks] == [1] * (k - 1) + [0] * (result.steps - k + 1)
    rescued = _column(chunks["/metrics/rescued"], "Scalars:scalars")
    assert rescued[-1] == [2.0]


def test_summary_identical_with_and_without_the_recorder(tmp_path: Path) -> None:
    scenario = load_scenario("III")
    plain = run_episode(scenario, "greedy", "kinematic", 11, max_steps=40)
    logged = run_episode(scenario, "greedy", "kinematic", 11, max_steps=40,
                         observers=[RerunRecorder(tmp_path / "e.rrd", flush_every_steps=7)])
    assert _plain(plain.summary()) == _plain(logged.summary())
    assert np.array_equal(plain.vehicle_paths, logged.vehicle_paths)


def test_ellipse_is_two_sigma_along_the_principal_axes() -> None:
    ell = ellipses_2sigma(np.array([[10.0, -5.0]]), np.array([[[4.0, 0.0], [0.0, 1.0]]]))
    assert ell.shape == (1, 49, 2)
    assert np.allclose(ell[0, 0], ell[0, -1])  # closed
    assert np.isclose(ell[0, :, 0].max(), 14.0) and np.isclose(ell[0, :, 0].min(), 6.0)
    assert np.isclose(ell[0, :, 1].max(), -3.0, atol=1e-2) and np.isclose(ell[0, :, 1].min(), -7.0, atol=1e-2)


def test_recorder_needs_somewhere_to_send() -> None:
    with pytest.raises(ConfigError, match=r"^RerunRecorder: path: give a file path, spawn=True or "
                                          r"connect=ADDR$"):
        RerunRecorder(None)


def test_mujoco_fidelity_logs_the_physics_bodies(tmp_path: Path) -> None:
    path = tmp_path / "episode.rrd"
    result = run_episode(load_scenario("I"), "greedy", "mujoco", 0, max_steps=2,
                         observers=[RerunRecorder(path)])
    chunks = _chunks(path)
    chassis = chunks["/world/physics/aav_0.chassis"]
    # From the physics sub-steps at up to the video rate (20 Hz; the sub-steps come at every
    # control update), not once per 1 s step; a sample inside period k -> k+1 is on the step
    # timeline at k+1.
    rows = sorted(zip((t.total_seconds() for t in _column(chassis, "sim_time")), _column(chassis, "step"),
                      strict=True))
    times = np.array([t for t, _ in rows])
    # 20 Hz on average; the samples fall on physics steps (20 ms by default), so the spacing
    # alternates when the step does not divide 50 ms, but never exceeds a control update (0.1 s).
    assert times[0] == 0.0 and np.isclose(times[-1], 2.0) and len(times) >= 2 * 20 + 1
    dt = load_scenario("I").physics.timestep_s
    assert np.diff(times).max() <= 0.1 + 1e-6 and np.diff(times).min() >= dt - 1e-6
    assert all(step == int(np.ceil(t - 1e-9)) for t, step in rows)
    geoms = [e for e in chunks if e.startswith("/world/physics/aav_0.chassis/")]
    assert geoms and all(all(c.is_static for c in chunks[e]) for e in geoms)
    # The heightfield and water plane are drawn by world/terrain and world/river/surface.
    assert "/world/physics/world/terrain" not in chunks
    assert not [e for e in chunks if e.startswith("/world/physics/water/")]
    centres = np.array([row[0] for row in _column(chunks["/world/aav/0"], "Boxes3D:centers")])
    assert np.allclose(centres[:, :2], result.vehicle_paths[:, 0, :2], atol=1e-4)


def test_victims_leave_the_views_when_rescued(tmp_path: Path) -> None:
    path, _, result = _short_run(tmp_path, steps=300)
    chunks = _chunks(path)
    first = min(result.rescue_points, key=lambda pt: pt["step"])
    j, k = first["target"], first["step"]
    assert k < result.steps
    truth = chunks[f"/world/target/{j}/truth"]
    steps = sorted(_column(truth, "step"))
    assert steps == list(range(k + 2))  # drawn up to its rescue (green), then one clear
    cleared = [c for c in truth if not c.is_static
               and any(n.startswith("Clear:") for n in c.to_record_batch().schema.names)]
    assert [s_ for c in cleared for s_ in c.to_record_batch().column("step").to_pylist()] == [k + 1]
    labels = _column(chunks["/map/target"], "Points2D:labels")
    assert len(labels[0]) == 2 and len(labels[k + 1]) == 1  # one victim left on the map


def test_default_blueprint_frames_the_action() -> None:
    from aavsim.output.recorder import Framing

    scenario = load_scenario("I")
    from aavsim.sim.episode import EpisodeStart
    from aavsim.world import initial_target_states, initial_vehicle_states

    start = EpisodeStart(scenario, "greedy", "kinematic", 0, None, initial_vehicle_states(scenario),  # type: ignore[arg-type]
                         np.zeros((2, 7)), initial_target_states(scenario), 5.0)
    f = Framing.of(start)
    # Around the river (banks at +-50 m), the vehicles (q = 0) and the victims (q = 60, 80),
    # not the whole 200 x 550 m map.
    assert f.x_range_m[0] <= -60 - 10 and f.x_range_m[1] >= 60 + 10
    assert f.y_range_m[1] - f.y_range_m[0] < 150
    assert -10 < f.look_target[1] < 80 and f.eye[2] > f.look_target[2]
    record.default_blueprint(f)  # builds


def test_mujoco_parked_victims_are_cleared_never_logged_far_away(tmp_path: Path) -> None:
    path = tmp_path / "episode.rrd"
    result = run_episode(load_scenario("I"), "greedy", "mujoco", 0, max_steps=60,
                         observers=[RerunRecorder(path)])
    assert result.rescue_points, "the episode must rescue someone for this test"
    chunks = _chunks(path)
    # Each victim is a free body (``victim_<j>/``, its attachment frame) with its model's body
    # below it: both are cleared.
    victims = sorted(e for e in chunks if e.startswith("/world/physics/victim_") and e.count("/") == 3)
    assert len(victims) == 4, victims
    for entity in victims:
        poses = [c for c in chunks[entity]
                 if "Transform3D:translation" in c.to_record_batch().schema.names]
        xyz = np.array([row[0] for row in _column(poses, "Transform3D:translation") if row])
        assert np.abs(xyz).max() < 1000.0  # the parking place (1e4 m away) is never logged
    first = min(result.rescue_points, key=lambda pt: pt["step"])

    def clears(entity: str) -> list[int]:
        return [s for c in chunks[entity] if not c.is_static
                and any(n.startswith("Clear:") for n in c.to_record_batch().schema.names)
                for s in c.to_record_batch().column("step").to_pylist()]

    mine = [e for e in victims if e.startswith(f"/world/physics/victim_{first['target']}.")]
    geoms = [e for e in chunks if any(e.startswith(b + "/") for b in mine)]
    assert geoms and not any(c.is_static for e in geoms for c in chunks[e])  # so a clear hides them
    for entity in mine + geoms:
        assert clears(entity) == [first["step"]], entity
