"""The campaign's timing record: where the wall time of a campaign went.

Filled as a campaign runs (phase marks in the parent, each episode's CPU time and span from its
row, each local worker's start-up, the parent's time recording rows) and written as JSON to the
file named by the environment variable :data:`ENV` when it is set (``benchmarks/efficiency.py``
sets it and prints the breakdown). Nothing is recorded in ``results.csv``.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

#: Environment variable naming the file the timing record of a campaign is written to.
ENV = "AAVSIM_CAMPAIGN_TIMING"


@dataclass
class TimingRecord:
    """Where a campaign's time went; epoch seconds (``time.time()``) so that other processes'
    stamps (workers, the benchmark that started the command) compare with them."""

    #: Phase name -> when it was reached (``main``, ``built``, ``opened``, ``dispatch``, ...).
    marks: dict[str, float] = field(default_factory=dict)
    #: Phase name -> this (parent) process's CPU time then (``time.process_time()``).
    marks_cpu: dict[str, float] = field(default_factory=dict)
    #: Per finished episode: ``pid``, ``start``, ``end``, ``cpu_s`` (see ``backends.run_spec``).
    episodes: list[dict[str, Any]] = field(default_factory=list)
    #: Per local worker process: ``pid``, ``start``, ``end``, ``cpu_s`` of its start-up.
    inits: list[dict[str, Any]] = field(default_factory=list)
    #: Parent seconds spent recording rows (store append: write, fsync, progress bar).
    handle_s: float = 0.0
    #: The store's ``write_s``, ``fsync_s``, ``fsyncs``.
    io: dict[str, float] = field(default_factory=dict)
    workers: int = 0
    backend: str = ""

    def mark(self, name: str) -> None:
        self.marks[name] = time.time()
        self.marks_cpu[name] = time.process_time()

    def add_episode(self, timing: dict[str, Any] | None) -> None:
        """Record a row's timing (``backends.TIMING_KEY``), if it has one."""
        if not timing:
            return
        init = timing.pop("init", None)
        if init is not None:
            self.inits.append({"pid": timing.get("pid"), **init})
        self.episodes.append(timing)

    def write(self) -> None:
        """Write the record as JSON to the file named by :data:`ENV` (best effort; nothing
        without it)."""
        path = os.environ.get(ENV)
        if not path:
            return
        data = asdict(self)
        data["parent_cpu_s"] = time.process_time()
        with contextlib.suppress(OSError):
            Path(path).write_text(json.dumps(data) + "\n", encoding="utf-8")


#: The record of the campaign running in this process (reset by ``grid.main``).
RECORD = TimingRecord()


def reset() -> TimingRecord:
    """A fresh :data:`RECORD`."""
    global RECORD
    RECORD = TimingRecord()
    return RECORD
