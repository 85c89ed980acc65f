"""What a Rerun recording holds, independent of how it was chunked: a comparable fingerprint.

Every data column of every chunk of an ``.rrd`` file is read back row by row as
``(entity, component, static)`` → rows ``(step, sim_time ns, value)`` on the ``step`` and
``sim_time`` timelines (the automatic ``log_time`` / ``log_tick`` ones and the recording's own
properties are left out). The rows of a key, sorted, give its fingerprint: the row count, a hash
of the time points, and of the values a hash (strings, booleans) or, for numbers, the count,
sum, sum of squares and a position-weighted sum of the flattened values (compared with a
relative tolerance, so that a last-bit difference of a float does not fail a comparison but a
changed, missing or moved value does), plus the first and last rows' values.

``python tests/rrd_content.py OUT.json.gz`` records the reference episodes of
``tests/test_rrd_content.py`` with the recorder as it is and writes their fingerprints.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

from rerun.chunk import RrdReader

#: Components whose values are timings (they change from run to run): only their time points count.
TIMED = {("/metrics/planner_ms", "Scalars:scalars")}
#: The reference episodes: (label, scenario, planner, fidelity, seed, max_steps).
EPISODES: list[tuple[str, str, str, str, int, int | None]] = [
    ("kinematic", "III", "nbo", "kinematic", 1, None),
    ("mujoco", "III", "nbo", "mujoco", 1, 30),
    ("grid", "meander", "greedy", "kinematic", 0, 12),
]
Rows = list[tuple[int | None, int | None, Any]]


def _flat(value: Any) -> list[Any]:
    if isinstance(value, list | tuple):
        return [x for v in value for x in _flat(v)]
    if isinstance(value, dict):
        return [x for k in sorted(value) for x in _flat(value[k])]
    return [value]


def rows_of(path: Path) -> dict[tuple[str, str, bool], Rows]:
    """Every data value of the recording at ``path``, by (entity, component, static), as rows."""
    out: dict[tuple[str, str, bool], Rows] = defaultdict(list)
    for chunk in RrdReader(path).stream().collect().stream():
        if chunk.entity_path.startswith("/__properties"):
            continue
        batch = chunk.to_record_batch()
        names = batch.schema.names
        n = batch.num_rows
        steps = batch.column("step").to_pylist() if "step" in names else [None] * n
        times = batch.column("sim_time").cast("int64").to_pylist() if "sim_time" in names else [None] * n
        for field in batch.schema:
            meta = field.metadata or {}
            if meta.get(b"rerun:kind") != b"data":
                continue
            values = batch.column(field.name).to_pylist()
            key = (chunk.entity_path, field.name, bool(chunk.is_static))
            out[key].extend((s, t, v) for s, t, v in zip(steps, times, values, strict=True) if v is not None)
    return dict(out)


def _numbers(flat: list[Any]) -> list[float] | None:
    if flat and all(isinstance(x, int | float) and not isinstance(x, bool) for x in flat):
        return [float(x) for x in flat]
    return None


def fingerprint(rows: Rows, timed: bool = False) -> dict[str, Any]:
    """The comparable summary of one key's rows (module docstring)."""
    rows = sorted(rows, key=lambda r: (r[0] if r[0] is not None else -1, r[1] if r[1] is not None else -1,
                                       json.dumps(r[2], sort_keys=True, default=str)))
    times = [(s, t) for s, t, _ in rows]
    fp: dict[str, Any] = {"rows": len(rows), "times": hashlib.sha1(json.dumps(times).encode()).hexdigest()[:16]}
    if timed or not rows:
        return fp
    flat = _flat([v for _, _, v in rows])
    nums = _numbers(flat)
    if nums is None:
        fp["hash"] = hashlib.sha1(json.dumps(flat, default=str).encode()).hexdigest()[:16]
        return fp
    fp["n"] = len(nums)
    fp["sum"] = math.fsum(nums)
    fp["sq"] = math.fsum(x * x for x in nums)
    fp["wsum"] = math.fsum((i % 97 + 1) * x for i, x in enumerate(nums))
    fp["first"] = [float(x) for x in _flat(rows[0][2])][:6]
    fp["last"] = [float(x) for x in _flat(rows[-1][2])][:6]
    return fp


def fingerprints(path: Path) -> dict[str, dict[str, Any]]:
    """Fingerprints of every key of the recording at ``path``, keyed ``entity|component|static``."""
    return {f"{e}|{c}|{'static' if s else 'temporal'}": fingerprint(r, (e, c) in TIMED)
            for (e, c, s), r in sorted(rows_of(path).items())}


def differences(got: dict[str, dict[str, Any]], want: dict[str, dict[str, Any]], rel: float = 1e-6) -> list[str]:
    """What differs between two fingerprint sets (empty: the same content)."""
    bad = [f"missing {k}" for k in sorted(set(want) - set(got))]
    bad += [f"unexpected {k}" for k in sorted(set(got) - set(want))]
    for k in sorted(set(got) & set(want)):
        g, w = got[k], want[k]
        for field in sorted(set(g) | set(w)):
            a, b = g.get(field), w.get(field)
            if isinstance(a, float) and isinstance(b, float):
                scale = max(1.0, float(w.get("n", 1)))
                same = math.isclose(a, b, rel_tol=rel, abs_tol=rel * scale)
            elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
                same = all(math.isclose(x, y, rel_tol=rel, abs_tol=rel) for x, y in zip(a, b, strict=True))
            else:
                same = a == b
            if not same:
                bad.append(f"{k}: {field} {a!r} != {b!r}")
    return bad


def record(out_dir: Path, label: str, scenario: str, planner: str, fidelity: str, seed: int,
           max_steps: int | None, **recorder: Any) -> Path:
    """Record one reference episode into ``out_dir/<label>.rrd`` and return the path."""
    from aavsim.config import load_scenario
    from aavsim.output.recorder import RerunRecorder
    from aavsim.sim.episode import run_episode

    path = out_dir / f"{label}.rrd"
    run_episode(load_scenario(scenario), planner, fidelity, seed, max_steps=max_steps,
                observers=[RerunRecorder(path, **recorder)])
    return path


def load(path: Path) -> dict[str, dict[str, dict[str, Any]]]:
    """The fingerprints written by :func:`main` (gzipped JSON)."""
    with gzip.open(path, "rt", encoding="utf-8") as f:
        data: dict[str, dict[str, dict[str, Any]]] = json.load(f)
    return data


def main(out: Path) -> None:
    """Write the reference episodes' fingerprints to ``out`` (gzipped JSON), each episode sent in one
    batch (the row-by-row recorder cleared a victim again at the start of every later batch)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        data = {ep[0]: fingerprints(record(Path(tmp), *ep, flush_every_steps=10**6)) for ep in EPISODES}
    with gzip.open(out, "wt", encoding="utf-8", compresslevel=9) as f:
        json.dump(data, f, sort_keys=True, separators=(",", ":"))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
