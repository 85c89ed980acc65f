"""Campaign summaries and plots from ``results.csv`` rows.

Per cell (sweep values × scenario × planner × world: the preset's name, or
``vehicles/victims/sensing``), over the episodes that produced a
result (``status`` ``ok`` or ``failed``; ``error`` rows are counted but carry no number):

- mean and median of the per-episode average rescue time ``x_s`` (steps; an unrescued target
  counts as the episode limit, so the numbers are censored at ``max_steps``);
- a 95 % percentile-bootstrap interval of the mean: ``B`` resamples of the ``n`` values with
  replacement, the 2.5 and 97.5 percentiles of their means. The generator is seeded with a
  fixed seed, so the same rows give the same interval;
- rescue rate ``Σ rescued / Σ n_targets``;
- the ratio of each planner's mean to the greedy planner's mean in the same sweep cell,
  scenario and fidelity (``nbo/greedy``; the paper's single-run figures give 36/64, 45/62,
  48/76 for scenarios I–III);
- the paper's figure for scenarios I–III (Figs 3–8, one run each) beside ours;
- with two or more rungs of the fidelity ladder, per sweep cell × scenario × planner: each
  rung's mean and its change from the rung before, paired by seed, with a 95 % bootstrap
  interval of the paired differences (:func:`ladder`).
"""

from __future__ import annotations

import json
import math
import re
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aavsim.sim.factors import FACTOR_NAMES, LADDER, Factors

#: The paper's average rescue times (steps), Figs 3–8.
PAPER: dict[str, dict[str, float]] = {
    "I": {"nbo": 36.0, "greedy": 64.0},
    "II": {"nbo": 45.0, "greedy": 62.0},
    "III": {"nbo": 48.0, "greedy": 76.0},
}
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 20130101


def bootstrap_ci(values: Sequence[float], resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean of ``values`` (deterministic).

    The values are sorted first, so the interval does not depend on the order the episodes
    finished in (which differs between backends and worker counts).
    """
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return (float(lo), float(hi))


def _num(text: str) -> float | None:
    return float(text) if text not in ("", None) else None


def world_label(row: Mapping[str, str]) -> str:
    """A row's true world: the preset's name, or ``vehicles/victims/sensing`` when custom."""
    fid = row.get("fidelity", "")
    if fid != "custom":
        return fid
    return "/".join(row.get(f, "") for f in FACTOR_NAMES)


def _cell_key(row: Mapping[str, str], sweep_fields: Sequence[str]) -> tuple[str, ...]:
    return (*(row.get(f, "") for f in sweep_fields), row["scenario"], world_label(row),
            row["planner"])


def _paper_name(label: str) -> str | None:
    name = Path(label).stem if label.endswith(".toml") else label
    return name if name in PAPER else None


def summarise(rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str]) -> list[dict[str, Any]]:
    """One summary dict per cell, in a stable order (see the module docstring)."""
    groups: dict[tuple[str, ...], list[Mapping[str, str]]] = defaultdict(list)
    for row in rows:
        groups[_cell_key(row, sweep_fields)].append(row)
    cells: list[dict[str, Any]] = []
    for key in sorted(groups):
        grp = groups[key]
        good = [r for r in grp if r["status"] != "error"]
        x = [float(r["avg_rescue_time"]) for r in good]
        rescued = sum(int(r["rescued"]) for r in good)
        n_targets = sum(int(r["n_targets"]) for r in good)
        lo, hi = bootstrap_ci(x)
        scen, fid, planner = key[-3:]
        paper = _paper_name(scen)
        cells.append({
            "sweep": {f: json.loads(v) if v else None for f, v in zip(sweep_fields, key, strict=False)},
            "scenario": scen, "fidelity": grp[0].get("fidelity"), "world": fid,
            **{f: grp[0].get(f) for f in FACTOR_NAMES},
            "planner": planner,
            "n": len(grp), "n_ok": sum(r["status"] == "ok" for r in grp),
            "n_failed": sum(r["status"] == "failed" for r in grp),
            "n_error": len(grp) - len(good),
            "mean": round(float(np.mean(x)), 3) if x else None,
            "median": round(float(np.median(x)), 3) if x else None,
            "ci95": [round(lo, 3), round(hi, 3)] if x else None,
            "rescue_rate": round(rescued / n_targets, 4) if n_targets else None,
            "ratio_to_greedy": None,
            "paper": PAPER[paper].get(planner) if paper else None,
            "paper_ratio_to_greedy": None,
        })
    # The sibling cell of the same sweep values, scenario and fidelity (keys are CSV strings).
    keys = sorted(groups)
    greedy = {k[:-1]: c for k, c in zip(keys, cells, strict=True) if c["planner"] == "greedy"}
    for k, c in zip(keys, cells, strict=True):
        g = greedy.get(k[:-1])
        if c["planner"] != "greedy" and g is not None and c["mean"] is not None and g["mean"]:
            c["ratio_to_greedy"] = round(c["mean"] / g["mean"], 3)
        paper = _paper_name(c["scenario"])
        if c["planner"] != "greedy" and paper and c["paper"] is not None:
            c["paper_ratio_to_greedy"] = round(c["paper"] / PAPER[paper]["greedy"], 3)
    return cells


def _fmt(v: Any, digits: int = 1) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def summary_markdown(cells: Sequence[Mapping[str, Any]], sweep_fields: Sequence[str]) -> str:
    """The ``summary.md`` table (average rescue time in steps)."""
    head = [*sweep_fields, "scenario", "world", "planner", "n", "errors", "mean", "median",
            "95 % CI of mean", "rescue rate", "ratio to greedy", "paper", "paper ratio"]
    lines = ["# Campaign summary", "",
             "Average rescue time per episode, in steps (unrescued targets count as the episode "
             "limit). The paper's figures are single runs (Figs 3–8).", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        ci = c["ci95"]
        vals = [*(_fmt(c["sweep"].get(f), 3) if c["sweep"].get(f) is not None else "–"
                  for f in sweep_fields),
                c["scenario"], c["world"], c["planner"], str(c["n"]), str(c["n_error"]),
                _fmt(c["mean"]), _fmt(c["median"]),
                (f"[{ci[0]:.1f}, {ci[1]:.1f}]" + (" (small sample, n < 10)" if c["n"] < 10 else "")) if ci else "–",
                f"{100 * c['rescue_rate']:.0f} %" if c["rescue_rate"] is not None else "–",
                _fmt(c["ratio_to_greedy"], 2), _fmt(c["paper"], 0), _fmt(c["paper_ratio_to_greedy"], 2)]
        lines.append("| " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def _safe(name: str) -> str:
    base = Path(name).stem if name.endswith(".toml") else name
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", base)


def _file_names(labels: Sequence[str]) -> dict[str, str]:
    """A distinct file-name part per scenario label: the file stem, or, where two labels share a
    stem (``a/x.toml``, ``b/x.toml``, or ``I`` and ``I.toml``), the whole label made safe."""
    stems = [_safe(label) for label in labels]
    return {label: stem if stems.count(stem) == 1 else re.sub(r"[^A-Za-z0-9_.-]+", "_", label)
            for label, stem in zip(labels, stems, strict=True)}


def _figure(ncols: int = 1) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * ncols, 4.0), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, axes


def plot_cdfs(rows: Sequence[Mapping[str, str]], out: Path, pooled_over_sweep: bool) -> list[Path]:
    """``cdf_<scenario>.png``: the CDF of average rescue time per planner (Figs 9–11)."""
    from aavsim.output.plots import plot_cdf

    fidelities = sorted({world_label(r) for r in rows})
    by_scen: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["status"] == "error":
            continue
        label = r["planner"] if len(fidelities) == 1 else f"{r['planner']} ({world_label(r)})"
        by_scen[r["scenario"]][label].append(float(r["avg_rescue_time"]))
    paths = []
    names = _file_names(sorted(by_scen))
    for scen in sorted(by_scen):
        vals = {k: by_scen[scen][k] for k in sorted(by_scen[scen])}
        name = _paper_name(scen)
        paper = {k: PAPER[name][k] for k in vals if name and k in PAPER[name]} or None
        n = max(len(v) for v in vals.values())
        title = f"Scenario {scen}: {n} runs" + (" (pooled over the sweep)" if pooled_over_sweep else "")
        path = out / f"cdf_{names[scen]}.png"
        plot_cdf(vals, path, title, paper=paper)
        paths.append(path)
    return paths


def plot_sweeps(rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str], out: Path) -> list[Path]:
    """``sweep_<field>.png``: mean average rescue time vs the swept value, a line per planner
    (and fidelity) with its 95 % bootstrap interval, one panel per scenario. With several
    swept fields in one grid, each plot pools over the other fields."""
    paths = []
    scenarios = sorted({r["scenario"] for r in rows})
    fidelities = sorted({world_label(r) for r in rows})
    for fld in sweep_fields:
        fig, axes = _figure(len(scenarios))
        for ax, scen in zip(axes, scenarios, strict=True):
            groups: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
            for r in rows:
                if r["scenario"] != scen or r["status"] == "error" or r.get(fld, "") == "":
                    continue
                label = r["planner"] if len(fidelities) == 1 else f"{r['planner']} ({world_label(r)})"
                groups[label][r[fld]].append(float(r["avg_rescue_time"]))
            for label in sorted(groups):
                by_val = groups[label]
                keys = sorted(by_val, key=lambda v: (not _is_number(v), _sort_num(v), v))
                xs = [float(json.loads(k)) if _is_number(k) else i for i, k in enumerate(keys)]
                means = np.array([np.mean(by_val[k]) for k in keys])
                cis = np.array([bootstrap_ci(by_val[k]) for k in keys])
                ax.errorbar(xs, means, yerr=[means - cis[:, 0], cis[:, 1] - means], marker="o",
                            capsize=3, label=label)
                if not all(_is_number(k) for k in keys):
                    ax.set_xticks(xs, keys)
            ax.set_title(f"Scenario {scen}")
            ax.set_xlabel(fld)
            ax.set_ylabel("average rescue time (steps)")
            ax.grid(alpha=0.3)
            if groups:
                ax.legend()
        fig.tight_layout()
        path = out / f"sweep_{_safe(fld)}.png"
        fig.savefig(path)
        paths.append(path)
    return paths


def _is_number(text: str) -> bool:
    try:
        v = json.loads(text)
    except ValueError:
        return False
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _sort_num(text: str) -> float:
    return float(json.loads(text)) if _is_number(text) else 0.0


def paired_change(before: Mapping[str, float], after: Mapping[str, float]) -> dict[str, Any] | None:
    """The mean of ``after[s] − before[s]`` over the seeds s in both, with its 95 % bootstrap
    interval (resampling the paired differences; :func:`bootstrap_ci`); ``None`` without a
    common seed."""
    seeds = sorted(set(before) & set(after), key=lambda s: (len(s), s))
    if not seeds:
        return None
    d = [after[s] - before[s] for s in seeds]
    lo, hi = bootstrap_ci(d)
    return {"n_paired": len(d), "mean": round(float(np.mean(d)), 3), "ci95": [round(lo, 3), round(hi, 3)]}


def _rung(row: Mapping[str, str]) -> int | None:
    f = Factors(*(row.get(n, "") for n in FACTOR_NAMES))
    return next((i for i, (_, g) in enumerate(LADDER) if g == f), None)


def ladder(rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str]) -> list[dict[str, Any]]:
    """The fidelity ladder per sweep cell, scenario and planner (empty below two rungs).

    For each rung present (:data:`aavsim.sim.factors.LADDER`, in order): the mean average rescue
    time with its 95 % bootstrap interval, and its change from the rung before it (the previous
    rung present) paired by seed, with the 95 % bootstrap interval of the paired differences;
    ``total`` is the paired change from the first rung present to the last.
    """
    groups: dict[tuple[str, ...], dict[int, dict[str, float]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        i = _rung(r)
        if i is None or r["status"] == "error":
            continue
        key = (*(r.get(f, "") for f in sweep_fields), r["scenario"], r["planner"])
        groups[key][i][r["seed"]] = float(r["avg_rescue_time"])
    if len({i for g in groups.values() for i in g}) < 2:
        return []
    out = []
    for key in sorted(groups):
        by_rung = groups[key]
        present = sorted(by_rung)
        rungs = []
        for n, i in enumerate(present):
            x = list(by_rung[i].values())
            lo, hi = bootstrap_ci(x)
            rungs.append({"rung": LADDER[i][0], "factors": LADDER[i][1].as_dict(), "n": len(x),
                          "mean": round(float(np.mean(x)), 3), "ci95": [round(lo, 3), round(hi, 3)],
                          "change": paired_change(by_rung[present[n - 1]], by_rung[i]) if n else None})
        out.append({
            "sweep": {f: json.loads(v) if v else None for f, v in zip(sweep_fields, key, strict=False)},
            "scenario": key[-2], "planner": key[-1], "rungs": rungs,
            "total": paired_change(by_rung[present[0]], by_rung[present[-1]]),
        })
    return out


def _ci(c: Sequence[float] | None, signed: bool = False) -> str:
    if not c:
        return "–"
    return f"[{c[0]:+.1f}, {c[1]:+.1f}]" if signed else f"[{c[0]:.1f}, {c[1]:.1f}]"


def ladder_markdown(entries: Sequence[Mapping[str, Any]], sweep_fields: Sequence[str]) -> str:
    """The ``summary.md`` section of the fidelity ladder (empty when there is none)."""
    if not entries:
        return ""
    head = [*sweep_fields, "scenario", "planner", "rung", "n", "mean", "95 % CI of mean",
            "change", "95 % CI of change (paired by seed)"]
    lines = ["", "## Fidelity ladder", "",
             "Average rescue time (steps) on each rung; a rung's change is from the rung above "
             "it, paired by seed.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        sweep = [_fmt(e["sweep"].get(f), 3) if e["sweep"].get(f) is not None else "–"
                 for f in sweep_fields]
        for r in [*e["rungs"], {"rung": "total", "n": None, "mean": None, "ci95": None,
                                "change": e["total"]}]:
            ch = r["change"]
            lines.append("| " + " | ".join([
                *sweep, e["scenario"], e["planner"], r["rung"], _fmt(r["n"]), _fmt(r["mean"]),
                _ci(r["ci95"]), f"{ch['mean']:+.1f}" if ch else "–",
                _ci(ch["ci95"], signed=True) if ch else "–"]) + " |")
    return "\n".join(lines) + "\n"


def plot_ladder(entries: Sequence[Mapping[str, Any]], out: Path,
                sweep_fields: Sequence[str]) -> list[Path]:
    """``ladder_<scenario>.png``: the mean average rescue time with its 95 % interval on each
    rung, a line per planner (and sweep cell)."""
    paths = []
    names = [name for name, _ in LADDER]
    for scen in sorted({e["scenario"] for e in entries}):
        fig, (ax,) = _figure()
        for e in (e for e in entries if e["scenario"] == scen):
            xs = [names.index(r["rung"]) for r in e["rungs"]]
            means = np.array([r["mean"] for r in e["rungs"]])
            cis = np.array([r["ci95"] for r in e["rungs"]])
            tag = ", ".join(f"{f}={e['sweep'][f]}" for f in sweep_fields if e["sweep"].get(f) is not None)
            ax.errorbar(xs, means, yerr=[means - cis[:, 0], cis[:, 1] - means], marker="o",
                        capsize=3, label=e["planner"] + (f" ({tag})" if tag else ""))
        ax.set_xticks(range(len(names)), [n.replace(" ", "\n", 1) for n in names], fontsize=8)
        ax.set_ylabel("average rescue time (steps)")
        ax.set_title(f"Scenario {scen}: fidelity ladder")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / f"ladder_{_safe(scen)}.png"
        fig.savefig(path)
        paths.append(path)
    return paths
