"""The episode runner: rescues, censoring, ending, seeds and stream separation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aavsim.config import TargetStart, load_scenario
from aavsim.sim.episode import TIMING_KEYS, Observer, run_episode, streams
from planners.base import Belief, Plan


class Still:
    """Does nothing: vehicles stay where they are."""

    name = "still"

    def reset(self, rng: np.random.Generator) -> None:
        pass

    def plan(self, b: Belief) -> Plan:
        n = b.n_vehicles
        return Plan(np.zeros((n, 2)), np.zeros(n, dtype=np.int64), np.zeros((n, 1, 2)),
                    np.zeros((b.n_targets, 1, 2)), 0.0)


class Chase(Still):
    """Drives every vehicle at its nearest track with a bang-bang heading rule."""

    name = "chase"

    def plan(self, b: Belief) -> Plan:
        pos = b.target_means[:, [0, 2]]
        d = np.linalg.norm(b.vehicles[:, None, :2] - pos[None], axis=-1)
        a = np.argmin(d, axis=1)
        delta = pos[a] - b.vehicles[:, :2]
        err = (np.arctan2(delta[:, 1], delta[:, 0]) - b.vehicles[:, 3] + np.pi) % (2 * np.pi) - np.pi
        ctrl = np.column_stack([np.ones(b.n_vehicles), np.where(np.abs(err) > 0.1, -np.sign(err), 0.0)])
        n = b.n_vehicles
        return Plan(ctrl, a.astype(np.int64), np.zeros((n, 1, 2)), np.zeros((b.n_targets, 1, 2)), 1.0)


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def test_streams_are_independent_and_reproducible() -> None:
    a, b = streams(3), streams(3)
    assert [g.random() for g in a.values()] == [g.random() for g in b.values()]
    c = streams(3)
    assert len({c["world"].random(), c["sensor"].random(), c["planner"].random()}) == 3


def test_same_seed_same_result_and_a_different_seed_differs() -> None:
    s = load_scenario("III")
    r1, r2 = run_episode(s, Chase(), seed=5), run_episode(s, Chase(), seed=5)
    assert _strip(r1.summary()) == _strip(r2.summary())
    np.testing.assert_array_equal(r1.vehicle_paths, r2.vehicle_paths)
    r3 = run_episode(s, Chase(), seed=6)
    assert not np.array_equal(r1.depth_ref_true, r3.depth_ref_true[: r1.depth_ref_true.size])


def test_a_different_planner_leaves_the_world_noise_unchanged() -> None:
    s = load_scenario("I")
    still = run_episode(s, Still(), seed=2, max_steps=60)
    chase = run_episode(s, Chase(), seed=2, max_steps=60)
    k = chase.steps
    np.testing.assert_array_equal(still.depth_ref_true[: k + 1], chase.depth_ref_true)
    for j in range(s.n_targets):
        # Identical until the victim left the problem in either run.
        t = min(x for x in (still.rescue_times[j], chase.rescue_times[j], k) if x is not None)
        np.testing.assert_array_equal(still.target_paths[: t + 1, j], chase.target_paths[: t + 1, j])


def test_rescues_end_the_episode_and_are_timed() -> None:
    r = run_episode(load_scenario("III"), Chase(), seed=0)
    assert r.status == "ok" and r.rescued == 3
    assert r.steps == max(r.rescue_times)  # ends when the last target is rescued
    for p in r.rescue_points:
        v = r.vehicle_paths[p["step"], p["vehicle"], :2]
        assert np.hypot(v[0] - p["p_m"], v[1] - p["q_m"]) <= 5.0
    assert r.summary()["avg_rescue_time"] == pytest.approx(np.mean(r.rescue_times))


def test_unrescued_targets_are_censored_at_the_limit() -> None:
    r = run_episode(load_scenario("I"), Still(), seed=0, max_steps=40)
    assert r.steps == 40 and r.rescued == 0
    assert r.rescue_times == [None, None]
    assert r.avg_rescue_time == 40.0
    assert r.summary()["rescued"] == 0


def test_a_target_past_the_south_edge_is_lost() -> None:
    s = load_scenario("I")
    s = dataclasses.replace(s, targets=(TargetStart(-5.0, -390.0), TargetStart(-25.0, 80.0)))
    r = run_episode(s, Still(), seed=0, max_steps=50)
    assert r.lost == [0]
    assert r.rescue_times[0] is None
    assert not r.active[-1, 0]


def test_belief_comes_from_tracks_not_truth() -> None:
    seen: list[Belief] = []

    class Spy(Still):
        def plan(self, b: Belief) -> Plan:
            seen.append(b)
            return super().plan(b)

    r = run_episode(load_scenario("I"), Spy(), seed=1, max_steps=5)
    b = seen[-1]
    true_pos = r.target_paths[-2][:, [0, 2]]
    est = b.target_means[:, [0, 2]]
    assert not np.allclose(est, true_pos)  # noisy fixes, not the truth
    assert np.all(np.abs(est - true_pos) < 5.0)
    assert b.target_covs.shape == (2, 4, 4)


def test_observers_are_closed_when_the_episode_raises() -> None:
    closed: list[str] = []

    class Watcher(Observer):
        def on_start(self, start: object) -> None: ...
        def on_step(self, record: object, truth: object) -> None: ...
        def on_end(self, result: object) -> None:
            closed.append("end")
        def close(self) -> None:
            closed.append("close")

    class Crash(Still):
        def plan(self, b: Belief) -> Plan:
            if b.step == 2:
                raise RuntimeError("planner bug")
            return super().plan(b)

    with pytest.raises(RuntimeError, match="planner bug"):
        run_episode(load_scenario("I"), Crash(), seed=0, observers=[Watcher()])
    assert closed == ["close"]
