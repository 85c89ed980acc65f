"""A recording's content does not depend on how it is sent: the reference episodes recorded now
hold the same entities, time points and values as the fingerprints saved from the row-by-row
recorder (``tests/data/rrd_content.json.gz``, :mod:`rrd_content`), whether the steps go out at the
end or in batches of a few steps (as to a live viewer)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from rerun.chunk import RrdReader
from rrd_content import EPISODES, differences, fingerprint, fingerprints, load, record, rows_of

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
