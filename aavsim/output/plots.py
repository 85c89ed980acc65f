"""Static figures: an episode's trajectories (the paper's Figs 3–8) and CDFs (Figs 9–11).

Both functions draw with matplotlib's Agg canvas on a private :class:`~matplotlib.figure.Figure`
(no pyplot state, no display needed) and write a PNG.

Trajectory view (plan view, p east, q north, metres):

- the valley shaded by terrain elevation ``z(p)`` (docs/DESIGN.md's V-valley);
- the river extent at the final true ``d_ref``: the band where ``z(p) < d_ref``, i.e.
  ``−d_ref/slope_west < p < d_ref/slope_east``;
- on a grid terrain (:mod:`aavsim.terrain`) instead: the grid's elevation z(p, q), hill-shaded
  (bluffs and walls stand out), the river's wet area at the *initial* true d_ref filled (the
  nodes the water reaches, ``d_ref > t``, bounded by the contour ``t = d_ref``), its edge at the
  final d_ref dashed, and the channel centreline dotted;
- each vehicle's true path, with its L × W rectangle oriented by the heading θ every few steps
  (faint) and at the end (solid), as the paper draws AAVs;
- each target's true path while it is in the problem, and its rescue point (a star) or the
  point where it was lost (a cross);
- the map's edge (dashed): a victim that leaves the map (past its south edge, in practice) is lost.

CDF view: for each planner, the empirical cumulative frequency ``F(t) = #{runs: avg ≤ t} / n``
of the runs' average rescue times (steps), as a step curve; the paper's value for a planner,
when given, is a dashed vertical line of the same colour.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from numpy.typing import NDArray

from aavsim import world
from aavsim.config import Scenario
from aavsim.output import terrainview as tv
from aavsim.terrain import TerrainGrid

FloatArray = NDArray[np.float64]

#: Figure width in inches (the height follows the view's shape) and resolution of written PNGs.
_FIGSIZE_IN = (7.0, 8.0)
_DPI = 120
#: Draw a faint vehicle rectangle along the path every this many steps.
_RECT_EVERY_STEPS = 10
#: Most grid nodes along each side of a grid terrain's image (the grid is decimated above it).
_GRID_MAX_PX = 800


def _vehicle_corners(p_m: float, q_m: float, heading_rad: float, length_m: float,
                     width_m: float) -> FloatArray:
    """(4, 2) corners of an L × W rectangle centred at (p, q), its long axis along θ."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float) * [length_m / 2, width_m / 2]
    rot = np.array([[c, -s], [s, c]])
    return half @ rot.T + [p_m, q_m]


def _view_box(result: Any, scenario: Scenario, margin_m: float = 25.0) -> tuple[float, ...]:
    """Axis limits (p0, p1, q0, q1) around every path (the whole map if there is none).

    Not clipped to the map: a vehicle or victim that left it stays in view.
    """
    (mp0, mp1), (mq0, mq1) = scenario.terrain.p_range_m, scenario.terrain.q_range_m
    pts = [np.asarray(result.vehicle_paths)[..., [world.P, world.Q]].reshape(-1, 2),
           world.target_positions(np.asarray(result.target_paths)).reshape(-1, 2)]
    xy = np.concatenate(pts, axis=0)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if xy.size == 0:
        return mp0, mp1, mq0, mq1
    lo, hi = xy.min(axis=0) - margin_m, xy.max(axis=0) + margin_m
    return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))


def _draw_valley(fig: Figure, ax: Any, result: Any, scenario: Scenario,
                 box: tuple[float, ...]) -> None:
    """Terrain shading, the river (the V's band at the final true d_ref, or a grid's wet area),
    the V's crease or a grid's centreline, and the map edge."""
    if scenario.terrain.grid is not None:
        _draw_grid_valley(fig, ax, result, scenario, box)
    else:
        _draw_v_valley(fig, ax, result, scenario, box)
    (mp0, mp1), (mq0, mq1) = scenario.terrain.p_range_m, scenario.terrain.q_range_m
    ax.add_patch(Rectangle((mp0, mq0), mp1 - mp0, mq1 - mq0, fill=False, ec="dimgray", lw=1.0,
                           ls="--", zorder=2, label="map edge"))


def _draw_v_valley(fig: Figure, ax: Any, result: Any, scenario: Scenario, box: tuple[float, ...]) -> None:
    """The V: shading by z(p), the river band at the final true d_ref and the crease."""
    p0, p1, q0, q1 = box
    # Valley shading: elevation only depends on p, so one row stretched over q.
    pp = np.linspace(p0, p1, 400)
    z = world.elevation(scenario.terrain, pp)
    im = ax.imshow(z[None, :], extent=(p0, p1, q0, q1), origin="lower", aspect="auto",
                   cmap="YlOrBr", alpha=0.8, zorder=0)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="terrain elevation z (m)")
    depth_final = np.asarray(result.depth_ref_true, dtype=float)
    d_ref = float(depth_final[-1]) if depth_final.size else scenario.river.depth_ref_m
    west = -d_ref / scenario.terrain.slope_west
    east = d_ref / scenario.terrain.slope_east
    ax.axvspan(max(west, p0), min(east, p1), color="tab:blue", alpha=0.25, lw=0, zorder=1,
               label=f"river at final d_ref = {d_ref:.2f} m")
    ax.axvline(0.0, color="tab:blue", lw=0.6, ls=":", zorder=1)


def _grid_window(grid: TerrainGrid, box: tuple[float, ...]) -> tuple[FloatArray, FloatArray, Any]:
    """Node coordinates (p, q) and the index window of the grid's nodes inside ``box`` (one node
    beyond each side, every ``s``-th so that the image has at most ``_GRID_MAX_PX`` per side)."""
    p0, p1, q0, q1 = box
    pn, qn = grid.p_nodes, grid.q_nodes
    i0, i1 = (int(np.clip(np.searchsorted(pn, v) + d, 0, pn.size - 1)) for v, d in ((p0, -1), (p1, 1)))
    j0, j1 = (int(np.clip(np.searchsorted(qn, v) + d, 0, qn.size - 1)) for v, d in ((q0, -1), (q1, 1)))
    s = max(1, -(-max(i1 - i0, j1 - j0) // _GRID_MAX_PX))
    ii, jj = np.arange(i0, i1 + 1, s), np.arange(j0, j1 + 1, s)
    return pn[ii], qn[jj], np.ix_(jj, ii)


def _draw_grid_valley(fig: Figure, ax: Any, result: Any, scenario: Scenario, box: tuple[float, ...]) -> None:
    """A grid terrain: hill-shaded z(p, q), the wet area at the initial true d_ref (filled), its
    edge at the final one (dashed) and the channel centreline (dotted)."""
    from matplotlib.colors import LightSource

    from aavsim import terrain as grids

    g = scenario.terrain.grid
    assert g is not None
    p, q, win = _grid_window(g, box)
    z = g.z[win]
    half = 0.5 * (p[1] - p[0] if p.size > 1 else g.cell_m)
    extent = (p[0] - half, p[-1] + half, q[0] - half, q[-1] + half)
    im = ax.imshow(z, extent=extent, origin="lower", aspect="auto", cmap="YlOrBr", alpha=0.8, zorder=0)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="terrain elevation z (m)")
    shade = LightSource(azdeg=315.0, altdeg=40.0).hillshade(z, vert_exag=2.0, dx=2 * half, dy=2 * half)
    ax.imshow(shade, extent=extent, origin="lower", aspect="auto", cmap="gray", alpha=0.25, zorder=0.5)
    t = g.layers[grids.T][win]
    t = tv.never_floods(t)
    d = np.asarray(result.depth_ref_true, dtype=float)
    d0, d1 = (float(d[0]), float(d[-1])) if d.size else (scenario.river.depth_ref_m,) * 2
    if t.min() < d0:
        ax.contourf(p, q, t, levels=[float(t.min()) - 1.0, d0], colors=["tab:blue"], alpha=0.3,
                    zorder=1).set_gid("river-initial")
        ax.fill([], [], color="tab:blue", alpha=0.3, lw=0, label=f"river at initial d_ref = {d0:.2f} m")
    if t.min() < d1 < t.max():
        ax.contour(p, q, t, levels=[d1], colors=["tab:blue"], linewidths=0.9, linestyles="--",
                   zorder=1).set_gid("river-final")
        ax.plot([], [], color="tab:blue", lw=0.9, ls="--", label=f"river edge at final d_ref = {d1:.2f} m")
    cl = g.centreline_m
    ax.plot(cl[:, 0], cl[:, 1], color="navy", lw=0.8, ls=":", zorder=1, label="channel centreline",
            gid="centreline")


def _draw_vehicles(ax: Any, result: Any, scenario: Scenario) -> None:
    """Each vehicle's true path, a faint rectangle every few steps and a solid one at the end."""
    length_m, width_m = scenario.vehicle.wheelbase_m, scenario.vehicle.track_m
    v_paths = np.asarray(result.vehicle_paths, dtype=float)
    colors = [f"C{i}" for i in range(10)]
    for i in range(v_paths.shape[1]):
        col = colors[i % len(colors)]
        traj = v_paths[:, i, :]
        ax.plot(traj[:, world.P], traj[:, world.Q], color=col, lw=1.4, zorder=3,
                label=f"vehicle {i}")
        for k in range(0, traj.shape[0] - 1, _RECT_EVERY_STEPS):
            ax.add_patch(Polygon(_vehicle_corners(traj[k, world.P], traj[k, world.Q],
                                                  traj[k, world.THETA], length_m, width_m),
                                 closed=True, fill=False, ec=col, lw=0.6, alpha=0.5, zorder=3))
        end = traj[-1]
        ax.add_patch(Polygon(_vehicle_corners(end[world.P], end[world.Q], end[world.THETA],
                                              length_m, width_m),
                             closed=True, fc=col, ec="black", lw=0.8, zorder=5))


def _draw_targets(ax: Any, result: Any) -> None:
    """Target paths while in the problem, rescue points (stars) and lost targets (crosses)."""
    t_paths = np.asarray(result.target_paths, dtype=float)
    active = np.asarray(result.active, dtype=bool)
    for j in range(t_paths.shape[1]):
        # Include the step at which the target left the problem (rescue/loss position).
        upto = int(active[:, j].sum()) + 1 if active.size else t_paths.shape[0]
        xy = world.target_positions(t_paths[:upto, j, :])
        ax.plot(xy[:, 0], xy[:, 1], color="black", lw=1.0, ls="--", zorder=4,
                label="target paths" if j == 0 else None)
        ax.plot(xy[0, 0], xy[0, 1], "o", ms=4, color="black", zorder=4)
        ax.annotate(f"T{j}", xy[0], textcoords="offset points", xytext=(4, 4), fontsize=8)
    for n_pt, pt in enumerate(result.rescue_points):
        ax.plot(pt["p_m"], pt["q_m"], "*", ms=13, mfc="gold", mec="black", zorder=6,
                label="rescue points" if n_pt == 0 else None)
    for n_lost, j in enumerate(result.lost):
        xy = world.target_positions(t_paths[-1, j, :])
        ax.plot(xy[0], xy[1], "x", ms=10, mew=2, color="red", zorder=6,
                label="lost" if n_lost == 0 else None)


def plot_trajectories(result: Any, scenario: Scenario, path: str | Path) -> Path:
    """Draw one episode in plan view (the paper's Figs 3–8) and write it as a PNG.

    Args:
        result: an :class:`aavsim.sim.episode.EpisodeResult` (its true paths, rescue points, lost
            targets and summary fields are used).
        scenario: the scenario the episode ran (terrain, vehicle size).
        path: output file (``.png``); parent folders must exist.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    trajectory_figure(result, scenario).savefig(path, dpi=_DPI)
    return path


def trajectory_figure(result: Any, scenario: Scenario) -> Figure:
    """The figure :func:`plot_trajectories` writes (on its own Agg canvas; one axes)."""
    box = _view_box(result, scenario)
    p0, p1, q0, q1 = box
    # Equal axes: size the figure to the view's shape (room for the title and the colour bar).
    width_in = _FIGSIZE_IN[0]
    height_in = float(np.clip(5.2 * (q1 - q0) / max(p1 - p0, 1e-9) + 1.6, 4.0, 11.0))
    fig = Figure(figsize=(width_in, height_in), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    _draw_valley(fig, ax, result, scenario, box)
    _draw_vehicles(ax, result, scenario)
    _draw_targets(ax, result)
    ax.set_xlim(p0, p1)
    ax.set_ylim(q0, q1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("p, east (m)")
    ax.set_ylabel("q, north (m)")
    status = "" if result.status == "ok" else f" [{result.status}]"
    ax.set_title(f"Scenario {result.scenario}, {result.planner} ({result.fidelity}, seed "
                 f"{result.seed}){status}\naverage rescue time = {result.avg_rescue_time:.1f} "
                 f"steps, {result.rescued}/{result.n_targets} rescued", fontsize=10)
    ax.legend(loc="best", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    return fig


def plot_cdf(values_by_planner: Mapping[str, Sequence[float]], path: str | Path, title: str,
             paper: Mapping[str, float] | None = None) -> Path:
    """Cumulative frequency of average rescue times per planner (the paper's Figs 9–11).

    Args:
        values_by_planner: planner name → the average rescue time (steps) of each run.
        path: output file (``.png``); parent folders must exist.
        title: figure title (e.g. ``"Scenario I, kinematic, 50 runs"``).
        paper: optional planner name → the paper's value (steps), drawn as a dashed vertical
            line in the planner's colour and named in the legend.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    fig = Figure(figsize=(7.0, 4.5), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    paper = dict(paper or {})
    names = list(values_by_planner)
    names += [n for n in paper if n not in values_by_planner]
    for i, name in enumerate(names):
        col = f"C{i % 10}"
        vals = np.sort(np.asarray(values_by_planner.get(name, ()), dtype=float))
        vals = vals[np.isfinite(vals)]
        if vals.size:
            frac = np.arange(1, vals.size + 1) / vals.size
            # Start the curve at 0 so a single run still draws a visible step.
            ax.step(np.concatenate([[vals[0]], vals]), np.concatenate([[0.0], frac]),
                    where="post", color=col, lw=1.8,
                    label=f"{name} (n = {vals.size}, mean {vals.mean():.1f})")
        if name in paper:
            ax.axvline(float(paper[name]), color=col, ls="--", lw=1.2,
                       label=f"{name}, paper: {float(paper[name]):g}")
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("average rescue time (steps)")
    ax.set_ylabel("cumulative frequency")
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    if names:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=_DPI)
    return path
