"""A recording's content does not depend on how it is sent: the reference episodes recorded now
hold the same entities, time points and values as the fingerprints saved from the recorder
before it sent a file's steps at the end (``tests/data/rrd_content.json.gz``, :mod:`rrd_content`),
whether the steps go out at the end, in batches of a few steps, or to a live viewer every 50."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Any

import pytest
import rerun as rr
from rerun.chunk import RrdReader
from rrd_content import EPISODES, differences, fingerprint, fingerprints, load, record, rows_of

from aavsim.config import load_scenario
from aavsim.output.recorder import LIVE_FLUSH_STEPS, RerunRecorder
from aavsim.sim.episode import Observer, StepRecord, run_episode
from aavsim.sim.truth import Truth

EXPECTED = Path(__file__).parent / "data" / "rrd_content.json.gz"


@pytest.fixture(scope="module")
def expected() -> dict[str, dict[str, dict[str, Any]]]:
    return load(EXPECTED)


@pytest.mark.parametrize("episode", EPISODES, ids=[e[0] for e in EPISODES])
def test_recording_holds_the_saved_content(episode: tuple[Any, ...], expected: dict[str, Any],
                                           tmp_path: Path) -> None:
    got = fingerprints(record(tmp_path, *episode))
    assert differences(got, expected[episode[0]]) == []


def test_batches_of_a_few_steps_hold_the_same_content(expected: dict[str, Any], tmp_path: Path) -> None:
    path = record(tmp_path, *EPISODES[0], flush_every_steps=7)
    assert differences(fingerprints(path), expected[EPISODES[0][0]]) == []
    # Each batch is its own chunk on the stream: a live viewer gets the steps every 7 steps.
    chunks = [c for c in RrdReader(path).stream() if c.entity_path == "/world/aav/0" and not c.is_static]
    assert len(chunks) >= 84 // 7


def test_the_comparison_sees_a_changed_value(tmp_path: Path, expected: dict[str, Any]) -> None:
    rows = rows_of(record(tmp_path, *EPISODES[2]))
    want = expected[EPISODES[2][0]]
    key = ("/world/aav/0", "Boxes3D:centers", False)
    s, t, v = rows[key][3]
    rows[key][3] = (s, t, [[v[0][0] + 1e-3, v[0][1], v[0][2]]])
    got = {"|".join([key[0], key[1], "temporal"]): fingerprint(rows[key])}
    assert differences(got, {k: want[k] for k in got}) != []


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_live_viewer_gets_the_steps_at_least_every_50_steps(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                              expected: dict[str, Any]) -> None:
    port = _free_port()
    relay = rr.RecordingStream("relay")
    rr.serve_relay(grpc_port=port, recording=relay)  # stands in for a viewer: it takes the stream
    batches: list[int] = []
    flush = RerunRecorder._flush

    def spy(self: RerunRecorder) -> None:
        batches.append(len(self._steps))
        flush(self)

    monkeypatch.setattr(RerunRecorder, "_flush", spy)
    path = tmp_path / "live.rrd"
    recorder = RerunRecorder(path, connect=str(port))
    assert recorder.flush_every_steps == LIVE_FLUSH_STEPS == 50
    try:
        result = run_episode(load_scenario("III"), "nbo", "kinematic", 1, observers=[recorder])
    finally:
        relay.disconnect()
    assert result.steps == 84 and batches == [50, 34]
    assert differences(fingerprints(path), expected["kinematic"]) == []
    # A file alone is sent once, at the end.
    assert RerunRecorder(tmp_path / "file.rrd").flush_every_steps is None


class _Boom(Observer):
    def on_step(self, record: StepRecord, truth: Truth) -> None:
        if record.step == 6:
            raise RuntimeError("boom")


def test_an_episode_that_raises_still_leaves_its_steps_in_the_file(tmp_path: Path) -> None:
    path = tmp_path / "e.rrd"
    with pytest.raises(RuntimeError, match="boom"):
        run_episode(load_scenario("I"), "greedy", "kinematic", 3, observers=[RerunRecorder(path), _Boom()])
    rows = rows_of(path)
    assert sorted({int(s or 0) for s, _, _ in rows[("/world/aav/0", "Boxes3D:centers", False)]}) == list(range(7))
    objective = rows[("/metrics/objective", "Scalars:scalars", False)]
    assert sorted({int(s or 0) for s, _, _ in objective}) == [1, 2, 3, 4, 5, 6]
