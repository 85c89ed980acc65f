"""Campaign summaries and plots from ``results.csv`` rows.

Per cell (sweep values × scenario × planner × fidelity), over the episodes that produced a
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
- the paper's figure for scenarios I–III (Figs 3–8, one run each) beside ours.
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


def _cell_key(row: Mapping[str, str], sweep_fields: Sequence[str]) -> tuple[str, ...]:
    return (*(row.get(f, "") for f in sweep_fields), row["scenario"], row["fidelity"],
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
            "scenario": scen, "fidelity": fid, "planner": planner,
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
    head = [*sweep_fields, "scenario", "fidelity", "planner", "n", "errors", "mean", "median",
            "95 % CI of mean", "rescue rate", "ratio to greedy", "paper", "paper ratio"]
    lines = ["# Campaign summary", "",
             "Average rescue time per episode, in steps (unrescued targets count as the episode "
             "limit). The paper's figures are single runs (Figs 3–8).", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cells:
        ci = c["ci95"]
        vals = [*(_fmt(c["sweep"].get(f), 3) if c["sweep"].get(f) is not None else "–"
                  for f in sweep_fields),
                c["scenario"], c["fidelity"], c["planner"], str(c["n"]), str(c["n_error"]),
                _fmt(c["mean"]), _fmt(c["median"]),
                (f"[{ci[0]:.1f}, {ci[1]:.1f}]" + (" (small sample, n < 10)" if c["n"] < 10 else "")) if ci else "–",
                f"{100 * c['rescue_rate']:.0f} %" if c["rescue_rate"] is not None else "–",
                _fmt(c["ratio_to_greedy"], 2), _fmt(c["paper"], 0), _fmt(c["paper_ratio_to_greedy"], 2)]
        lines.append("| " + " | ".join(vals) + " |")
    return "\n".join(lines) + "\n"


def _safe(name: str) -> str:
    base = Path(name).stem if name.endswith(".toml") else name
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", base)


def _figure(ncols: int = 1) -> tuple[Any, Any]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * ncols, 4.0), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, axes


def _plot_cdf_fallback(values_by_planner: Mapping[str, Sequence[float]], path: str | Path,
                       title: str, paper: Mapping[str, float] | None = None) -> Path:
    """Used when :mod:`aavsim.output.plots` is missing (same signature as its ``plot_cdf``)."""
    fig, (ax,) = _figure()
    for label, vals in values_by_planner.items():
        x = np.sort(np.asarray(vals, dtype=float))
        if x.size == 0:
            continue
        fig_label = label if not paper or label not in paper else f"{label} (paper: {paper[label]:g})"
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=fig_label)
    ax.set_xlabel("average rescue time (steps)")
    ax.set_ylabel("cumulative frequency")
    ax.set_title(title)
    ax.set_ylim(0.0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_cdfs(rows: Sequence[Mapping[str, str]], out: Path, pooled_over_sweep: bool) -> list[Path]:
    """``cdf_<scenario>.png``: the CDF of average rescue time per planner (Figs 9–11)."""
    try:
        from aavsim.output.plots import plot_cdf
    except ImportError:
        plot_cdf = _plot_cdf_fallback
    fidelities = sorted({r["fidelity"] for r in rows})
    by_scen: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["status"] == "error":
            continue
        label = r["planner"] if len(fidelities) == 1 else f"{r['planner']} ({r['fidelity']})"
        by_scen[r["scenario"]][label].append(float(r["avg_rescue_time"]))
    paths = []
    for scen in sorted(by_scen):
        vals = {k: by_scen[scen][k] for k in sorted(by_scen[scen])}
        name = _paper_name(scen)
        paper = {k: PAPER[name][k] for k in vals if name and k in PAPER[name]} or None
        n = max(len(v) for v in vals.values())
        title = f"Scenario {scen}: {n} runs" + (" (pooled over the sweep)" if pooled_over_sweep else "")
        path = out / f"cdf_{_safe(scen)}.png"
        plot_cdf(vals, path, title, paper=paper)
        paths.append(path)
    return paths


def plot_sweeps(rows: Sequence[Mapping[str, str]], sweep_fields: Sequence[str], out: Path) -> list[Path]:
    """``sweep_<field>.png``: mean average rescue time vs the swept value, a line per planner
    (and fidelity) with its 95 % bootstrap interval, one panel per scenario. With several
    swept fields in one grid, each plot pools over the other fields."""
    paths = []
    scenarios = sorted({r["scenario"] for r in rows})
    fidelities = sorted({r["fidelity"] for r in rows})
    for fld in sweep_fields:
        fig, axes = _figure(len(scenarios))
        for ax, scen in zip(axes, scenarios, strict=True):
            groups: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
            for r in rows:
                if r["scenario"] != scen or r["status"] == "error" or r.get(fld, "") == "":
                    continue
                label = r["planner"] if len(fidelities) == 1 else f"{r['planner']} ({r['fidelity']})"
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
