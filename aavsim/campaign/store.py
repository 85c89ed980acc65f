"""The results store of a campaign ``--out``: the lock, the manifest, ``results.csv``, the outputs.

Layout of a campaign folder::

    campaign.lock   while a campaign runs on it: the pid of that process (POSIX record lock)
    campaign.json   the manifest: what the rows were made with
    results.csv     one line per finished episode
    summary.json, summary.md, cdf_*.png, sweep_*.png, ladder_*.png   recomputed from results.csv

Integrity rules:

- one campaign at a time per folder: :class:`CampaignLock` takes an exclusive ``lockf`` lock on
  ``campaign.lock`` (the kernel drops it when its process dies, so a lock left by a killed
  campaign is taken over; the file names the pid of the live holder for the refusal message);
- the manifest records everything that determines a row beyond its key: each scenario's
  content hash, every planner's options, ``max_steps``, the swept fields and their (normalised)
  values, and any further axis a caller adds. Resuming with any of them changed is refused with
  one line naming what changed (:func:`merge_manifest`); a campaign may grow by scenarios,
  planners, seeds and sweep values;
- nothing is written before every check has passed (:func:`open_campaign_out`);
- ``results.csv`` is written only by the parent process, one line per row in one ``write``
  flushed to the kernel as the row arrives, so a SIGKILL of the campaign or a full disk tears
  at most the last line, which the next run cuts off; every other line must be a well-formed
  row, and two rows of one episode must agree. The file is fsync'd at most every
  :data:`FSYNC_PERIOD_S` (and when it is closed): a crash of the whole machine loses at most the
  rows of that last period (an fsync per row cost 3 ms each in the parent, 0.9 s of a 300-row
  kinematic campaign).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import io
import json
import math
import os
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from aavsim.campaign import report
from aavsim.campaign.backends import PHYSICS_COLUMNS, SIGHT_COLUMNS
from aavsim.errors import ConfigError
from aavsim.sim.factors import FACTOR_NAMES

KEY_COLUMNS = ("scenario", "planner", "fidelity", *FACTOR_NAMES, "seed")
RESULT_COLUMNS = ("avg_rescue_time", "rescued", "n_targets", "steps", "planner_ms_median",
                  "wall_s", "status", "reason", *PHYSICS_COLUMNS, *SIGHT_COLUMNS)
#: Columns that differ between identical runs.
TIMING_COLUMNS = ("planner_ms_median", "wall_s")
STATUSES = ("ok", "failed", "error")
#: Columns that hold a number (or nothing, for an episode that did not produce it).
NUMBER_COLUMNS = ("seed", "avg_rescue_time", "rescued", "n_targets", "steps", "planner_ms_median",
                  "wall_s")
#: Columns an episode with a result (status ok or failed) always fills.
RESULT_REQUIRED = ("avg_rescue_time", "rescued", "n_targets")
#: Seconds between fsyncs of ``results.csv`` while rows arrive (rows are flushed one by one).
FSYNC_PERIOD_S = 1.0
LOCK_NAME = "campaign.lock"
MANIFEST_NAME = "campaign.json"
RESULTS_NAME = "results.csv"

Row = dict[str, Any]


def csv_value(v: Any) -> str:
    """How a value is written in a CSV cell (JSON for numbers and lists, text as it is)."""
    if v is None:
        return ""
    if isinstance(v, str):
        return v.replace("\r", " ").replace("\n", " | ")
    return json.dumps(v)


def _where(out: Path) -> str:
    return f"--out {out}"


def write_error(path: Path, exc: OSError, saved: str = "") -> ConfigError:
    """The one-line error of a failed write (disk full, read-only, no permission)."""
    what = exc.strerror or type(exc).__name__
    return ConfigError(_where(path.parent), path.name, f"cannot be written ({what}){saved}")


class CampaignLock:
    """An exclusive lock on a campaign folder, held while a campaign runs on it.

    ``lockf`` (POSIX record) locks belong to the process: worker processes forked by the pool
    do not inherit them, and the kernel releases them when the process dies, however it dies.
    """

    def __init__(self, out: Path) -> None:
        self.path = out / LOCK_NAME
        self.fd: int | None = None
        #: Pid found in a lock file whose holder was gone (the lock was taken over).
        self.stale_pid: int | None = None

    def acquire(self) -> None:
        """Take the lock or refuse.

        Raises:
            ConfigError: another live process holds it (its pid is named).
        """
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                holder = _read_pid(fd)
                os.close(fd)
                if exc.errno not in (errno.EACCES, errno.EAGAIN):
                    raise
                who = f"process {holder}" if holder else "another process"
                raise ConfigError(_where(self.path.parent), LOCK_NAME,
                                  f"another campaign ({who}) is running on this folder; wait "
                                  "for it to finish or use another --out") from None
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # released and unlinked by its holder between open and lock: retry
                os.close(fd)
                continue
            old = _read_pid(fd)
            self.stale_pid = old if old not in (None, os.getpid()) else None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            self.fd = fd
            return

    def release(self) -> None:
        """Remove the lock file and drop the lock (in that order: a waiter then retries)."""
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self.fd)
        self.fd = None


def _read_pid(fd: int) -> int | None:
    """The pid written in a lock file (read through ``fd``: opening the file again and closing it
    would drop this process's own ``lockf`` lock)."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


class ResultStore:
    """``results.csv``: validate what exists, then append rows durably.

    :meth:`load` only reads (and refuses a file it cannot trust); :meth:`open` cuts a torn last
    line and opens the file for appending.
    """

    def __init__(self, out: Path, columns: Sequence[str]) -> None:
        self.path = out / RESULTS_NAME
        self.columns = tuple(columns)
        self.key_columns = tuple(c for c in self.columns if c not in RESULT_COLUMNS)
        self.rows: dict[tuple[str, ...], dict[str, str]] = {}
        self.dropped_torn = False
        self._keep_bytes: int | None = None
        self._file: IO[str] | None = None
        self._synced_at = 0.0  # time.monotonic() of the last fsync
        #: Time spent writing rows (``write_s``, fsyncs included), in fsyncs (``fsync_s``), and
        #: their count (``fsyncs``): the campaign's timing record.
        self.io: dict[str, float] = {"write_s": 0.0, "fsync_s": 0.0, "fsyncs": 0}

    def key_of(self, row: Mapping[str, str]) -> tuple[str, ...]:
        return tuple(row[c] for c in self.key_columns)

    def _refuse(self, what: str) -> ConfigError:
        return ConfigError(_where(self.path.parent), RESULTS_NAME, f"{what}; fix or move the file, "
                           "or use another --out")

    def load(self) -> None:
        """Read and check the existing rows; writes nothing.

        Raises:
            ConfigError: not a regular file, not readable, not UTF-8, other columns (a different
                sweep), a malformed line other than a torn last one, or two rows of one episode
                with different results.
        """
        if not self.path.exists() and not self.path.is_symlink():
            return
        if not self.path.is_file():
            raise self._refuse("is not a regular file")
        try:
            data = self.path.read_bytes()
        except OSError as exc:
            raise self._refuse(f"cannot be read ({exc.strerror})") from None
        if data and not data.endswith(b"\n"):
            # A SIGKILL or a full disk mid-write leaves a partial last line: it is cut off later.
            self._keep_bytes = data.rfind(b"\n") + 1
            self.dropped_torn = True
            data = data[:self._keep_bytes]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            line = data[:exc.start].count(b"\n") + 1
            raise self._refuse(f"line {line} is not UTF-8 text") from None
        if text:
            self._load_rows(text)

    def _load_rows(self, text: str) -> None:
        reader = csv.reader(io.StringIO(text))
        header = tuple(next(reader))
        if header != self.columns:
            raise ConfigError(_where(self.path.parent), RESULTS_NAME,
                              f"has columns {', '.join(header)}; this campaign writes "
                              f"{', '.join(self.columns)}; use another --out")
        lines: dict[tuple[str, ...], int] = {}
        for fields in reader:
            line = reader.line_num
            if not fields:  # a blank line holds no row
                continue
            if len(fields) != len(self.columns):
                raise self._refuse(f"line {line} has {len(fields)} cells, expected {len(self.columns)}")
            row = dict(zip(self.columns, fields, strict=True))
            self._check_row(row, line)
            key = self.key_of(row)
            if key in self.rows:
                if _result(self.rows[key]) != _result(row):
                    raise self._refuse(f"line {line} repeats the episode of line {lines[key]} "
                                       "with a different result")
                continue
            self.rows[key] = row
            lines[key] = line

    def _check_row(self, row: Mapping[str, str], line: int) -> None:
        if row["status"] not in STATUSES:
            raise self._refuse(f"line {line}: status: expected one of {', '.join(STATUSES)}, "
                               f"got {row['status']!r}")
        for col in NUMBER_COLUMNS:
            cell = row[col]
            required = col == "seed" or (col in RESULT_REQUIRED and row["status"] != "error")
            if cell == "" and not required:
                continue
            try:
                ok = math.isfinite(float(cell))
            except ValueError:
                ok = False
            if not ok:
                raise self._refuse(f"line {line}: {col}: expected a number, got {cell!r}")

    def open(self) -> None:
        """Cut a torn last line and open for appending (writing the header to a new file).

        Raises:
            ConfigError: the file cannot be written (one line naming why).
        """
        try:
            if self._keep_bytes is not None:
                with self.path.open("r+b") as f:
                    f.truncate(self._keep_bytes)
                    f.flush()
                    os.fsync(f.fileno())
            new = not self.path.exists() or self.path.stat().st_size == 0
            self._file = self.path.open("a", encoding="utf-8", newline="")
            if new:
                self._write_line(self.columns, sync=True)
        except OSError as exc:
            self.close()
            raise write_error(self.path, exc) from None

    def _write_line(self, fields: Sequence[str], *, sync: bool = False) -> None:
        assert self._file is not None
        t0 = time.perf_counter()
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(fields)
        self._file.write(buf.getvalue())  # one write per row: a crash tears at most this line
        self._file.flush()
        if sync or time.monotonic() - self._synced_at >= FSYNC_PERIOD_S:
            self._sync()
        self.io["write_s"] += time.perf_counter() - t0

    def _sync(self) -> None:
        assert self._file is not None
        t0 = time.perf_counter()
        os.fsync(self._file.fileno())
        self._synced_at = time.monotonic()
        self.io["fsync_s"] += time.perf_counter() - t0
        self.io["fsyncs"] += 1

    def append(self, row: Row) -> dict[str, str] | None:
        """Write one finished episode; returns the stored row, or ``None`` if already present.

        Raises:
            ConfigError: the row cannot be written (disk full, ...): the rows written before it
                are kept, a partial line is cut off by the next run.
        """
        text = {c: csv_value(row.get(c)) for c in self.columns}
        key = self.key_of(text)
        if key in self.rows:
            return None
        try:
            self._write_line([text[c] for c in self.columns])
        except OSError as exc:
            raise write_error(self.path, exc, f"; the {len(self.rows)} episodes finished before "
                              "it are saved: re-run the same command to finish") from None
        self.rows[key] = text
        return text

    def rewrite_in_order(self, keys: Sequence[tuple[str, ...]]) -> None:
        """Rewrite ``results.csv`` atomically with its rows in grid order.

        Rows arrive as episodes finish (any order with several workers); once a campaign has
        finished, the file is rewritten with the rows of ``keys`` first, in that order, then any
        row of an earlier, larger grid in its previous order. The same rows, reordered.

        Raises:
            ConfigError: the file cannot be written (the appended file is kept as it was).
        """
        order = {k: i for i, k in enumerate(keys)}
        rows = sorted(self.rows.items(), key=lambda kv: order.get(kv[0], len(order)))
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.columns)
        writer.writerows([row.get(c, "") for c in self.columns] for _, row in rows)
        try:
            write_atomic(self.path, buf.getvalue())
        except OSError as exc:
            raise write_error(self.path, exc, "; the rows appended so far are kept") from None
        self.rows = dict(rows)

    def close(self) -> None:
        """fsync the rows written since the last fsync and close the file."""
        if self._file is not None:
            with contextlib.suppress(OSError):  # a row that failed to write stays unwritten
                self._file.flush()
                self._sync()
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None


def _result(row: Mapping[str, str]) -> tuple[str, ...]:
    return tuple(v for c, v in row.items() if c in RESULT_COLUMNS and c not in TIMING_COLUMNS)


def read_manifest(out: Path) -> dict[str, Any] | None:
    """The manifest of ``out`` (``None`` when there is none yet).

    Raises:
        ConfigError: it cannot be read or is not a JSON object.
    """
    path = out / MANIFEST_NAME
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) else f"not valid JSON: {exc}"
        raise ConfigError(_where(out), MANIFEST_NAME, f"cannot be read ({why}); restore it or "
                          "use another --out") from None
    if not isinstance(data, dict):
        raise ConfigError(_where(out), MANIFEST_NAME, "is not a JSON object; restore it or use "
                          "another --out")
    return data


def _changed(out: Path, what: str, was: Any, now: Any) -> ConfigError:
    return ConfigError(_where(out), MANIFEST_NAME,
                       f"{what} changed since its rows were made (was {json.dumps(was)}, now "
                       f"{json.dumps(now)}); use another --out")


def merge_manifest(out: Path, old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest after this run, or a refusal naming what changed.

    Rules per entry: ``seeds`` grow (the union); ``sweep`` (field -> values) must sweep the same
    fields, values are added;
    any other mapping (``scenarios``: label -> content hash, ``planner_options``: planner ->
    options, further axes) keeps every name it has, names present in both must be equal and new
    names are added; anything else (``max_steps``) must be equal. An entry the old manifest
    lacks is recorded.

    Raises:
        ConfigError: ``"--out DIR: campaign.json: <what> changed since its rows were made ..."``.
    """
    new = json.loads(json.dumps(new))
    if old is None:
        return dict(new)
    merged = dict(old)
    for key, now in new.items():
        if key not in old:
            merged[key] = now
            continue
        was = old[key]
        if key == "seeds" and isinstance(was, list) and isinstance(now, list):
            merged[key] = sorted({*was, *now})  # resuming with other seeds grows the campaign
        elif key == "sweep" and isinstance(was, dict) and isinstance(now, dict):
            if sorted(was) != sorted(now):
                raise _changed(out, "the swept fields", sorted(was), sorted(now))
            merged[key] = {f: [*was[f], *(v for v in now[f] if v not in was[f])] for f in was}
        elif isinstance(was, dict) and isinstance(now, dict):
            for name, value in now.items():
                if name in was and was[name] != value:
                    raise _changed(out, _entry_name(key, name), was[name], value)
            merged[key] = {**was, **now}
        elif was != now:
            raise _changed(out, key, was, now)
    return merged


def _entry_name(key: str, name: str) -> str:
    if key == "scenarios":
        return f"scenario {name} (its content hash)"
    if key == "planner_options":
        return f"the options of planner {name}"
    return f"{key} {name}"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed over it.

    Raises:
        OSError: the write failed (the temporary file is removed; ``path`` is unchanged).
    """
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def open_campaign_out(out: Path, manifest: Mapping[str, Any],
                      columns: Sequence[str]) -> Iterator[ResultStore]:
    """Lock ``out``, check it against this campaign, record the manifest, open the store.

    Every check (folder, lock, manifest, results) runs before anything is written; a refused
    command leaves ``out`` as it found it (a folder it had to create is removed again). The lock
    is held until the block ends.

    Raises:
        ConfigError: ``out`` is a file or cannot be created, another campaign holds it, the
            manifest or ``results.csv`` refuse this campaign, or a write fails.
    """
    if out.exists() and not out.is_dir():
        raise ConfigError(_where(out), "<folder>", "is not a folder")
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(_where(out), "<folder>", f"cannot be created ({exc.strerror})") from None
    lock = CampaignLock(out)
    store = ResultStore(out, columns)
    try:
        try:
            lock.acquire()
        except OSError as exc:
            raise write_error(lock.path, exc) from None
        old = read_manifest(out)
        merged = merge_manifest(out, old, manifest)
        store.load()
        if merged != old:
            try:
                write_atomic(out / MANIFEST_NAME, json.dumps(merged, indent=2) + "\n")
            except OSError as exc:
                raise write_error(out / MANIFEST_NAME, exc) from None
        store.open()
    except BaseException:
        store.close()
        lock.release()
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if still empty
        raise
    if lock.stale_pid is not None:
        print(f"aavsim campaign: took over the lock of process {lock.stale_pid}, which is no "
              "longer running", file=sys.stderr)
    try:
        yield store
    finally:
        store.close()
        lock.release()


def write_outputs(out: Path, rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str]) -> str:
    """Write ``summary.json``, ``summary.md`` and the plots; return the markdown table.

    Raises:
        ConfigError: a file cannot be written (disk full, ...); ``results.csv`` is untouched.
    """
    cells = report.summarise(rows, sweep_fields)
    steps = report.ladder(rows, sweep_fields)
    md = report.summary_markdown(cells, sweep_fields) + report.ladder_markdown(steps, sweep_fields)
    summary: dict[str, Any] = {"episodes": len(rows), "sweep_fields": list(sweep_fields), "cells": cells}
    if steps:
        summary["ladder"] = steps
    path = out / "summary.json"
    try:
        write_atomic(path, json.dumps(summary, indent=2) + "\n")
        path = out / "summary.md"
        write_atomic(path, md)
        path = out / "plots"
        if rows:
            report.plot_cdfs(rows, out, pooled_over_sweep=bool(sweep_fields))
            if sweep_fields:
                report.plot_sweeps(rows, sweep_fields, out)
            if steps:
                report.plot_ladder(steps, out, sweep_fields)
    except OSError as exc:
        raise write_error(path, exc, "; results.csv is complete: re-run the same command to "
                          "write the summaries") from None
    return md
