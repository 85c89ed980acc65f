"""``aavsim campaign --seeds``: held-out seeds without code (ranges and lists, exclusive with --runs)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from aavsim import cli
from aavsim.campaign.grid import parse_seeds

BASE = ("campaign", "--scenarios", "I", "--planners", "greedy", "--max-steps", "3", "--workers", "1", "--quiet")


def seeds_in(out: Path) -> list[int]:
    with (out / "results.csv").open() as f:
        return sorted(int(r["seed"]) for r in csv.DictReader(f))


def test_seeds_are_ranges_and_lists() -> None:
    assert parse_seeds("100-104") == [100, 101, 102, 103, 104]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("7, 0-2,3") == [0, 1, 2, 3, 7]


def test_a_campaign_on_held_out_seeds_records_them_and_grows_on_resume(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c"
    assert cli.main([*BASE, "--seeds", "100,102", "--out", str(out)]) == 0
    assert seeds_in(out) == [100, 102]
    assert json.loads((out / "campaign.json").read_text())["seeds"] == [100, 102]
    assert cli.main([*BASE, "--seeds", "102-103", "--out", str(out)]) == 0
    assert seeds_in(out) == [100, 102, 103]  # only 103 ran
    assert json.loads((out / "campaign.json").read_text())["seeds"] == [100, 102, 103]
    capsys.readouterr()


@pytest.mark.parametrize(("args", "message"), [
    (("--seeds", "5-2"), "--seeds: 5-2: expected seeds as N, A-B (A <= B) or a comma-separated list of them, "
                         "integers in [0, 2147483647] (e.g. 100-149 or 0,3,7)"),
    (("--seeds", "a,b"), "--seeds: a,b: expected seeds as N, A-B (A <= B) or a comma-separated list of them, "
                         "integers in [0, 2147483647] (e.g. 100-149 or 0,3,7)"),
    (("--seeds", "1", "--runs", "3"), "--seeds: 1: cannot be combined with --runs (--runs N is the seeds 0..N-1)"),
])
def test_a_bad_seed_list_is_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        args: tuple[str, ...], message: str) -> None:
    out = tmp_path / "c"
    assert cli.main([*BASE, *args, "--out", str(out)]) == 2
    assert capsys.readouterr().err == f"aavsim: error: {message}\n"
    assert not out.exists()
