"""The results store of a campaign ``--out``: ``results.csv``, the manifest and the outputs.

``results.csv`` holds one line per finished episode, written only by the parent process,
flushed and fsync'd as each row arrives (a SIGKILL tears at most the last line, which the next
run cuts off). ``campaign.json`` (the manifest) records the settings the rows were made with,
so a resume cannot mix in rows made with other settings. Summaries and plots are written
atomically (a temporary file renamed over the old one).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from aavsim.campaign import report
from aavsim.errors import ConfigError

KEY_COLUMNS = ("scenario", "planner", "fidelity", "seed")
RESULT_COLUMNS = ("avg_rescue_time", "rescued", "n_targets", "steps", "planner_ms_median",
                  "wall_s", "status", "reason")
#: Columns that differ between identical runs.
TIMING_COLUMNS = ("planner_ms_median", "wall_s")
STATUSES = ("ok", "failed", "error")

Row = dict[str, Any]


def csv_value(v: Any) -> str:
    """How a value is written in a CSV cell (JSON for numbers and lists, text as it is)."""
    if v is None:
        return ""
    if isinstance(v, str):
        return v.replace("\r", " ").replace("\n", " | ")
    return json.dumps(v)


class ResultStore:
    """``results.csv``: read what exists (dropping a torn last line), append rows durably."""

    def __init__(self, out: Path, columns: Sequence[str]) -> None:
        self.path = out / "results.csv"
        self.columns = tuple(columns)
        self.key_columns = tuple(c for c in self.columns if c not in RESULT_COLUMNS)
        self.rows: dict[tuple[str, ...], dict[str, str]] = {}
        self.dropped_torn = False
        self._file: IO[str] | None = None

    def key_of(self, row: Mapping[str, str]) -> tuple[str, ...]:
        return tuple(row[c] for c in self.key_columns)

    def open(self) -> None:
        """Load existing rows and open for appending (writing the header to a new file).

        Raises:
            ConfigError: the existing file has other columns (a different sweep).
        """
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                # A SIGKILL mid-write leaves a partial last line: cut it off.
                cut = data.rfind(b"\n") + 1
                with self.path.open("r+b") as f:
                    f.truncate(cut)
                    f.flush()
                    os.fsync(f.fileno())
                self.dropped_torn = True
                data = data[:cut]
            text = data.decode("utf-8")
            if text:
                reader = csv.reader(io.StringIO(text))
                header = tuple(next(reader))
                if header != self.columns:
                    raise ConfigError(f"--out {self.path.parent}", "results.csv",
                                      f"has columns {', '.join(header)}; this campaign writes "
                                      f"{', '.join(self.columns)}; use another --out")
                for fields in reader:
                    if len(fields) != len(self.columns):
                        continue
                    row = dict(zip(self.columns, fields, strict=True))
                    if row["status"] in STATUSES:
                        self.rows.setdefault(self.key_of(row), row)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = self.path.open("a", encoding="utf-8", newline="")
        if new:
            self._write_line(self.columns)

    def _write_line(self, fields: Sequence[str]) -> None:
        assert self._file is not None
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(fields)
        self._file.write(buf.getvalue())  # one write per row: a crash tears at most this line
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: Row) -> dict[str, str] | None:
        """Write one finished episode; returns the stored row, or ``None`` if already present."""
        text = {c: csv_value(row.get(c)) for c in self.columns}
        key = self.key_of(text)
        if key in self.rows:
            return None
        self._write_line([text[c] for c in self.columns])
        self.rows[key] = text
        return text

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def check_manifest(out: Path, manifest: Mapping[str, Any]) -> None:
    """Refuse to mix results made with other settings into ``out``; record the settings.

    ``max_steps`` must match, and so must the options of every planner both runs use; a planner
    new to ``out`` is added to its record (so a campaign can grow by a planner or by seeds).
    """
    path = out / "campaign.json"
    new = json.loads(json.dumps(manifest))
    if not path.exists():
        write_atomic(path, json.dumps(new, indent=2) + "\n")
        return
    old = json.loads(path.read_text(encoding="utf-8"))
    old_opts, new_opts = old.get("planner_options", {}), new["planner_options"]
    clash = old.get("max_steps") != new["max_steps"] or any(
        old_opts[p] != o for p, o in new_opts.items() if p in old_opts)
    if clash:
        raise ConfigError(f"--out {out}", "campaign.json",
                          f"was run with {json.dumps(old)}; this run has {json.dumps(new)}; "
                          "use another --out")
    if set(new_opts) - set(old_opts):
        merged = {**old, "planner_options": {**old_opts, **new_opts}}
        write_atomic(path, json.dumps(merged, indent=2) + "\n")


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def write_outputs(out: Path, rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str]) -> str:
    """Write ``summary.json``, ``summary.md`` and the plots; return the markdown table."""
    cells = report.summarise(rows, sweep_fields)
    md = report.summary_markdown(cells, sweep_fields)
    write_atomic(out / "summary.json", json.dumps(
        {"episodes": len(rows), "sweep_fields": list(sweep_fields), "cells": cells}, indent=2) + "\n")
    write_atomic(out / "summary.md", md)
    if rows:
        report.plot_cdfs(rows, out, pooled_over_sweep=bool(sweep_fields))
        if sweep_fields:
            report.plot_sweeps(rows, sweep_fields, out)
    return md
