"""A seeded procedural river valley: a meandering channel, its floodplain, valley walls, bluffs on
the inside of the bends and a low roughness, sampled on a node-registered grid.

Coordinates: p east, q north (m); the river flows from north (upstream, the map's top edge
q_N = q_nodes[-1]) to south (q_S = q_nodes[0]). ``z[j, i]`` is the elevation at
(p_nodes[i], q_nodes[j]). Pure numpy (with scipy's k-d tree and opensimplex noise); nothing here
imports the configuration or the world model.

**Centreline** — Langbein & Leopold's sine-generated curve. Along the arc length s (m, s = 0 at
the north edge, growing downstream) the direction angle, counter-clockwise from +p, is::

    ψ(s) = 2π s / M + φ,    θ(s) = −π/2 + ω sin ψ(s)
    dp/ds = cos θ = sin(ω sin ψ),    dq/ds = sin θ = −cos(ω sin ψ)

with M the arc wavelength, ω the maximum deflection from due south and φ ~ U[0, 2π) drawn from
``np.random.default_rng(seed)``. It starts at (centre_p, q_N) and is integrated by the midpoint
rule with a step Δs = M / ⌈2M / c⌉ ≤ c/2 (c the smaller node spacing), downstream past the south
edge and, for the distance field only, upstream and downstream beyond the map by a margin E (the
distance past which the cross-section is flat) so that no end of it shows in the map. One full
period advances the curve M·J0(ω) down-valley whatever its phase; ω < 2.40 (J0's first zero) is
required, and for ω > π/2 the channel runs north for part of each bend (a gooseneck).

**Bend apices** — the curvature κ = dθ/ds = (2πω/M) cos ψ peaks in magnitude at ψ = kπ, where the
channel heads due south (θ = −π/2, the bend's furthest excursion across the valley); the
crossings between bends (|θ + π/2| = ω, κ = 0) are the inflections. The centre of curvature lies
on the left of travel when κ > 0; the left normal (−sin θ, cos θ) is +p at an apex, so the inside
of the bend is east for even k and west for odd k. Only apices inside the map are kept.

**Cross-section** — with d the distance of a node from the centreline (nearest vertex from a
k-d tree, refined on the two segments beside it), s* the arc length of that nearest point,
w the channel width, D its depth, b each bank's width (w/4 unless given), F the floodplain width
beyond each bank, σ_f its cross slope, σ_w the wall slope and H the wall height::

    f(d) = −D·(1 − S(t)),  t = (d − (w/2 − b))/b                  d < w/2  (flat bed, smooth banks)
    f(d) = σ_f·min(d − w/2, F) + H·S((d − w/2 − F)/(1.5·H/σ_w))  d ≥ w/2  (floodplain, walls)

The valley falls down-valley as b(q) = g·(q − q_S) (g the valley gradient). The channel's bed
follows B(s) = g·(min_{s' ≤ s} q(s') − q_S), which never rises downstream and equals b(q(s)) when
ω ≤ π/2; a node's datum blends the two, all B on the flat bed and all b from the bank top out::

    z = (1 − β(d))·b(q) + β(d)·B(s*) + f(d) + bluffs + a·γ(d)·N(p/λ, q/λ)
    β(d) = 1 − S((d − (w/2 − b))/b),   γ(d) = S((d − w/2)/(w/2)),   S(x) = 3x² − 2x³ on clip(x, 0, 1)

The banks are level at their foot and their top (no crease a vehicle's hull could strike) and at
most 1.5·D/b steep in between: a vehicle that drives into the channel at speed meets a slope
its tyres and break-over angle take when 1.5·D/b is below about 0.4 (22°).

so the nodes nearest the centreline (within w/2 − b of it: c < (w/2 − b)·√2) are exactly B(s*) − D and the
bed is smooth and runs downhill (unless the arms of a tight gooseneck come within w of each other:
the channels then merge and the bed may step up by g times the q the loop fell between them, e.g.
0.1 m for ω = 1.9, M = 300 m, w = 30 m). N is opensimplex noise (|N| < 0.87) of feature size λ and
amplitude a, damped by γ to nothing inside the channel.

**Bluffs** — a raised-cosine mound of radius R and height h, m(r) = h·(1 + cos(π r/R))/2 for
r < R, centred (1.2·w/2 + R) from each apex toward its centre of curvature, so its foot meets the
channel's keep-out line d = 1.2·w/2. It stands on the floodplain level fp(d) = σ_f·clip(d − w/2,
0, F) and never lowers the terrain: ``f ← max(f, fp(d) + S((d − 1.2·w/2)/R)·m(r))`` for
d ≥ 1.2·w/2 (the taper keeps it continuous where a tight bend brings the channel closer).

Only ``sin``, ``cos``, ``hypot`` and arithmetic are used (the same bits on every CPU, see
:mod:`aavsim.fmath`), and the noise is opensimplex's plain arithmetic and ``floor`` (numba-compiled,
the same bits as its pure-Python fallback): the same arguments give the same grid everywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import opensimplex
from numpy.typing import NDArray
from scipy.spatial import cKDTree

__all__ = ["DEFAULTS", "ProceduralValley", "generate_valley"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Defaults (SI) for a ~300 m wide, ~700 m long valley map with 1 m cells; keys are
#: :func:`generate_valley`'s keyword arguments (all but ``seed``).
DEFAULTS: dict[str, float] = {
    "centre_p_m": 0.0,
    "valley_gradient": 0.002,
    "wavelength_m": 300.0,
    "max_deflection_rad": 1.0,
    "channel_width_m": 40.0,
    "channel_depth_m": 3.0,
    "bank_width_m": 15.0,
    "floodplain_width_m": 40.0,
    "floodplain_cross_slope": 0.02,
    "wall_slope": 0.3,
    "wall_height_m": 15.0,
    "bluff_height_m": 5.0,
    "bluff_radius_m": 25.0,
    "roughness_amplitude_m": 0.3,
    "roughness_wavelength_m": 40.0,
}

#: Largest maximum deflection ω (rad): J0(ω) > 0, so the curve makes way down-valley (J0's first
#: zero is 2.4048); the sine-generated curve crosses itself a little beyond 2.2 rad.
MAX_DEFLECTION_RAD = 2.4
#: The channel's keep-out half-width for bluffs, as a multiple of half the channel width.
BLUFF_KEEP_OUT = 1.2
#: Relative tolerance on the node spacing's uniformity.
_SPACING_RTOL = 1e-6


@dataclass(frozen=True)
class ProceduralValley:
    """A generated valley (see the module docstring).

    Attributes:
        z: (ny, nx) elevations (m), ``z[j, i]`` at (p_nodes[i], q_nodes[j]).
        centreline_m: (K, 2) the channel's centreline (p, q) (m), upstream (north) first, every
            Δs ≤ half a cell of arc, from the north edge (q = q_nodes[-1]) to the first point at or
            south of the south edge (q ≤ q_nodes[0]).
        bluffs_m: (B, 3) each bluff's centre (p, q) (m) and its peak height above the
            floodplain (m).
        bend_apices_m: (A, 2) the bend apices (p, q) inside the map (m), upstream first.
    """

    z: FloatArray
    centreline_m: FloatArray
    bluffs_m: FloatArray
    bend_apices_m: FloatArray


@dataclass(frozen=True)
class _Curve:
    """The densely sampled centreline, extended beyond the map (internal).

    Attributes:
        s: (n,) arc length (m), 0 at the north edge, ascending by ``ds``.
        pq: (n, 2) points (p, q) (m).
        ds: the arc step (m).
        phase: φ (rad).
    """

    s: FloatArray
    pq: FloatArray
    ds: float
    phase: float


def _spacing(nodes: FloatArray, name: str) -> float:
    """Check that ``nodes`` are ≥ 2 finite, ascending and equally spaced; return the spacing (m).

    Raises:
        ValueError: if they are not.
    """
    if nodes.ndim != 1 or nodes.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 nodes, got shape {nodes.shape}")
    if not np.all(np.isfinite(nodes)):
        raise ValueError(f"{name} must be finite")
    steps = np.diff(nodes)
    cell = float(nodes[-1] - nodes[0]) / (nodes.size - 1)
    if not np.all(steps > 0.0):
        raise ValueError(f"{name} must be strictly ascending")
    if float(np.max(np.abs(steps - cell))) > _SPACING_RTOL * cell:
        raise ValueError(f"{name} must be equally spaced (steps from {steps.min()} to {steps.max()} m)")
    return cell


def _march(n_steps: int, ds: float, start_s: float, start_pq: tuple[float, float], *, direction: float,
           omega: float, wavelength: float, phase: float) -> tuple[FloatArray, FloatArray]:
    """Integrate the curve ``n_steps`` steps from ``start_s`` (midpoint rule).

    Args:
        n_steps: number of steps.
        ds: step (m).
        start_s: arc length of the start (m).
        start_pq: its (p, q) (m).
        direction: +1 downstream, −1 upstream.
        omega: ω (rad).
        wavelength: M (m).
        phase: φ (rad).

    Returns:
        The arc lengths (n_steps,) and points (n_steps, 2) after the start, in marching order.
    """
    k = np.arange(1, n_steps + 1, dtype=np.float64)
    s = start_s + direction * ds * k
    psi = 2.0 * math.pi * (s - direction * 0.5 * ds) / wavelength + phase
    dev = omega * np.sin(psi)
    p = start_pq[0] + np.cumsum(direction * ds * np.sin(dev))
    q = start_pq[1] + np.cumsum(-direction * ds * np.cos(dev))
    return s, np.stack([p, q], axis=1)


def _curve(q_south: float, q_north: float, margin: float, cell: float, centre_p: float, *, omega: float,
           wavelength: float, phase: float) -> _Curve:
    """The centreline from ``margin`` north of the map to ``margin`` south of it (and a period more).

    Args:
        q_south, q_north: the map's south and north edges (m).
        margin: how far beyond each edge (down-valley) the curve must reach (m).
        cell: the smaller node spacing (m).
        centre_p: p at the north edge (m).
        omega: ω (rad).
        wavelength: M (m).
        phase: φ (rad).

    Raises:
        ValueError: if ω is negative or so large that the curve makes no way down-valley.
    """
    if not 0.0 <= omega < MAX_DEFLECTION_RAD:
        raise ValueError(f"max_deflection_rad must be in [0, {MAX_DEFLECTION_RAD}) rad, got {omega}")
    per_period = math.ceil(2.0 * wavelength / cell)
    ds = wavelength / per_period
    k = np.arange(per_period, dtype=np.float64)
    drop = float(ds * np.sum(np.cos(omega * np.sin(2.0 * math.pi * (k + 0.5) / per_period))))
    n_up = (math.floor(margin / drop) + 2) * per_period
    n_down = (math.floor((q_north - q_south + margin) / drop) + 2) * per_period
    march = {"omega": omega, "wavelength": wavelength, "phase": phase}
    s_up, pq_up = _march(n_up, ds, 0.0, (centre_p, q_north), direction=-1.0, **march)
    s_dn, pq_dn = _march(n_down, ds, 0.0, (centre_p, q_north), direction=1.0, **march)
    s = np.concatenate([s_up[::-1], [0.0], s_dn])
    pq = np.concatenate([pq_up[::-1], [[centre_p, q_north]], pq_dn])
    return _Curve(s=s, pq=pq, ds=ds, phase=phase)


def _in_map_span(curve: _Curve, q_south: float, q_north: float) -> slice:
    """The slice of ``curve`` from its last point at or north of the map to its first at or south
    of it, beyond which it never returns into the map's q range."""
    q = curve.pq[:, 1]
    inside = np.flatnonzero((q < q_north) & (q > q_south))
    return slice(int(inside[0]) - 1, int(inside[-1]) + 2)


def _nearest_on_curve(curve: _Curve, pts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distance (m) of each point (m, 2) from the polyline and the arc length s* (m) of its nearest
    point: the nearest vertex (k-d tree), refined on the segments before and after it."""
    _, k = cKDTree(curve.pq).query(pts)
    k = np.asarray(k, dtype=np.intp)
    last = curve.pq.shape[0] - 2
    best_d = np.hypot(pts[:, 0] - curve.pq[k, 0], pts[:, 1] - curve.pq[k, 1])
    best_s = curve.s[k]
    for k0 in (np.clip(k - 1, 0, last), np.clip(k, 0, last)):
        a = curve.pq[k0]
        e = curve.pq[k0 + 1] - a
        rel = pts - a
        t = np.clip((rel[:, 0] * e[:, 0] + rel[:, 1] * e[:, 1]) / (e[:, 0] ** 2 + e[:, 1] ** 2), 0.0, 1.0)
        dist = np.hypot(rel[:, 0] - t * e[:, 0], rel[:, 1] - t * e[:, 1])
        better = dist < best_d
        best_d = np.where(better, dist, best_d)
        best_s = np.where(better, curve.s[k0] + t * curve.ds, best_s)
    return best_d, best_s


def _smoothstep(x: FloatArray) -> FloatArray:
    """S(x) = 3x² − 2x³ on clip(x, 0, 1): 0 below 0, 1 above 1, zero slope at both."""
    c = np.clip(x, 0.0, 1.0)
    return c * c * (3.0 - 2.0 * c)


def _cross_section(d: FloatArray, width: float, depth: float, bank: float, fp_width: float, fp_slope: float,
                   wall_slope: float, wall_height: float) -> FloatArray:
    """The cross-section f(d) (m) relative to the datum at distance ``d`` (m) from the centreline.

    Args:
        d: distances from the centreline (m).
        width: channel width w (m).
        depth: channel depth D (m).
        bank: each bank's width b ≤ w/2 (m): the bed is flat to w/2 − b, then rises as a
            smoothstep to the bank top at w/2 (steepest 1.5·D/b, level at both ends).
        fp_width: floodplain width F beyond each bank (m).
        fp_slope: floodplain cross slope σ_f (m/m).
        wall_slope: valley wall slope σ_w (m/m).
        wall_height: wall height H above the floodplain's edge (m).
    """
    half = 0.5 * width
    channel = -depth * (1.0 - _smoothstep((d - (half - bank)) / bank))
    out = np.maximum(d - half, 0.0)
    dry = fp_slope * np.minimum(out, fp_width) + wall_profile(out - fp_width, wall_slope, wall_height)
    return np.where(d < half, channel, dry)


def wall_profile(x: FloatArray, slope: float, height: float) -> FloatArray:
    """A valley wall ``x`` metres beyond the floodplain's edge (m): ``H·S(x / (1.5·H/σ_w))``, rising
    from level ground to level ground at most σ_w steep (no crease at its foot or top); 0 for x ≤ 0."""
    if slope <= 0.0 or height <= 0.0:
        return np.zeros_like(x)
    return height * _smoothstep(x / (1.5 * height / slope))


def _apices(curve: _Curve, span: slice, p_nodes: FloatArray, q_nodes: FloatArray, omega: float,
            wavelength: float) -> tuple[FloatArray, FloatArray]:
    """The bend apices inside the map, upstream first, and the p-direction (±1) of each one's inside.

    Args:
        curve: the centreline.
        span: its in-map slice.
        p_nodes, q_nodes: the grid's nodes (m).
        omega: ω (rad); 0 (a straight channel) has no bends.
        wavelength: M (m).

    Returns:
        (A, 2) apices (p, q) (m) and (A,) their insides' p-direction.
    """
    s = curve.s[span]
    if omega == 0.0:
        return np.empty((0, 2)), np.empty(0)
    # ψ = kπ at s_k = (kπ − φ)·M/(2π).
    k_first = math.ceil((2.0 * math.pi * s[0] / wavelength + curve.phase) / math.pi)
    k_last = math.floor((2.0 * math.pi * s[-1] / wavelength + curve.phase) / math.pi)
    k = np.arange(k_first, k_last + 1)
    s_k = (k * math.pi - curve.phase) * wavelength / (2.0 * math.pi)
    pts = np.stack([np.interp(s_k, curve.s, curve.pq[:, 0]), np.interp(s_k, curve.s, curve.pq[:, 1])], axis=1)
    inside = np.where(k % 2 == 0, 1.0, -1.0)
    keep = ((pts[:, 0] >= p_nodes[0]) & (pts[:, 0] <= p_nodes[-1])
            & (pts[:, 1] >= q_nodes[0]) & (pts[:, 1] <= q_nodes[-1]))
    return pts[keep], inside[keep]


def _add_bluffs(f: FloatArray, d: FloatArray, p_nodes: FloatArray, q_nodes: FloatArray, apices: FloatArray,
                inside: FloatArray, *, width: float, fp_width: float, fp_slope: float, height: float,
                radius: float) -> FloatArray:
    """Raise ``f`` (in place) with a bluff inside each bend (see the module docstring).

    Args:
        f: (ny, nx) cross-section (m).
        d: (ny, nx) distances from the centreline (m).
        p_nodes, q_nodes: the grid's nodes (m).
        apices: (A, 2) bend apices (p, q) (m).
        inside: (A,) the p-direction (±1) of each bend's inside.
        width: channel width w (m).
        fp_width: floodplain width F (m).
        fp_slope: floodplain cross slope σ_f (m/m).
        height: bluff height h above the floodplain (m); 0 places none.
        radius: bluff radius R (m).

    Returns:
        (B, 3) the bluffs' centres (p, q) (m) and peak heights above the floodplain (m).
    """
    if height <= 0.0 or apices.shape[0] == 0:
        return np.empty((0, 3))
    keep_out = BLUFF_KEEP_OUT * 0.5 * width
    centres = apices + (keep_out + radius) * np.stack([inside, np.zeros_like(inside)], axis=1)
    for cp, cq in centres:
        i0, i1 = np.searchsorted(p_nodes, [cp - radius, cp + radius])
        j0, j1 = np.searchsorted(q_nodes, [cq - radius, cq + radius])
        if i0 >= i1 or j0 >= j1:
            continue
        dd = d[j0:j1, i0:i1]
        r = np.hypot(p_nodes[None, i0:i1] - cp, q_nodes[j0:j1, None] - cq)
        mound = np.where(r < radius, 0.5 * height * (1.0 + np.cos(math.pi * np.minimum(r / radius, 1.0))), 0.0)
        floodplain = fp_slope * np.clip(dd - 0.5 * width, 0.0, fp_width)
        surface = floodplain + _smoothstep((dd - keep_out) / radius) * mound
        window = f[j0:j1, i0:i1]
        window[...] = np.where(dd >= keep_out, np.maximum(window, surface), window)
    return np.concatenate([centres, np.full((centres.shape[0], 1), height)], axis=1)


def _draws(seed: int) -> tuple[float, int]:
    """The meanders' phase φ ~ U[0, 2π) (rad) and the noise's seed, from ``np.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    return float(rng.uniform(0.0, 2.0 * math.pi)), int(rng.integers(0, 2**62))


def _margin(p_nodes: FloatArray, cell: float, centre_p: float, wavelength: float, flat_beyond: float) -> float:
    """How far (m) beyond the map's ends the centreline must reach for the distance field.

    A node is never further from the curve than from the curve's crossing of its own row, at most
    the map's width + the start's distance off the map + M (the curve strays < M from centre_p);
    and beyond ``flat_beyond`` (m) from the channel the cross-section is flat anyway.
    """
    off_map = abs(centre_p - min(max(centre_p, float(p_nodes[0])), float(p_nodes[-1])))
    return min(flat_beyond, float(p_nodes[-1] - p_nodes[0]) + off_map + wavelength) + 2.0 * cell


def _bank(half: float, bank_width_m: float | None) -> float:
    """Each bank's width (m): ``bank_width_m``, or w/4 when not given; in (0, w/2]."""
    bank = 0.5 * half if bank_width_m is None else float(bank_width_m)
    if not 0.0 < bank <= half:
        raise ValueError(f"bank_width_m must be in (0, channel_width_m / 2 = {half:g}] m, got {bank:g}")
    return bank


def generate_valley(p_nodes: NDArray[np.float64], q_nodes: NDArray[np.float64], *, seed: int,
                    centre_p_m: float, valley_gradient: float, wavelength_m: float, max_deflection_rad: float,
                    channel_width_m: float, channel_depth_m: float, floodplain_width_m: float,
                    floodplain_cross_slope: float, wall_slope: float, wall_height_m: float,
                    bluff_height_m: float, bluff_radius_m: float, roughness_amplitude_m: float,
                    roughness_wavelength_m: float, bank_width_m: float | None = None) -> ProceduralValley:
    """Generate a seeded river valley on a node-registered grid (see the module docstring).

    Args:
        p_nodes: (nx,) ascending, equally spaced east coordinates of the columns (m).
        q_nodes: (ny,) ascending, equally spaced north coordinates of the rows (m).
        seed: seeds the meanders' phase and the roughness (``np.random.default_rng(seed)``).
        centre_p_m: the channel's p where it enters at the north edge (m).
        valley_gradient: down-valley slope g ≥ 0 (m/m).
        wavelength_m: the meanders' arc wavelength M (m).
        max_deflection_rad: ω, the channel's largest angle to due south (rad), in [0, 2.4).
        channel_width_m: channel width w (m); the cell should be under w/(2√2).
        channel_depth_m: bed depth D below the bank tops at the channel's middle (m).
        floodplain_width_m: floodplain width F beyond each bank (m).
        floodplain_cross_slope: the floodplain's rise per metre away from the channel (m/m).
        wall_slope: the valley walls' rise per metre beyond the floodplain (m/m).
        wall_height_m: the walls' height above the floodplain's edge (m); flat beyond.
        bluff_height_m: each bluff's peak above the floodplain (m); 0 places none.
        bluff_radius_m: each bluff's radius (m).
        roughness_amplitude_m: the noise's amplitude (m).
        roughness_wavelength_m: the noise's feature size (m).
        bank_width_m: each bank's width b ≤ w/2 (m; ``None``: w/4); the banks' steepest slope is 1.5·D/b.

    Returns:
        The grid ``z`` (ny, nx), the centreline, the bluffs and the bend apices.

    Raises:
        ValueError: for nodes that are fewer than 2, not ascending or not equally spaced, or a
            deflection outside [0, 2.4) rad.
    """
    p_nodes, q_nodes = np.asarray(p_nodes, dtype=np.float64), np.asarray(q_nodes, dtype=np.float64)
    cell = min(_spacing(p_nodes, "p_nodes"), _spacing(q_nodes, "q_nodes"))
    phase, noise_seed = _draws(seed)
    half = 0.5 * channel_width_m
    bank = _bank(half, bank_width_m)
    flat_beyond = half + floodplain_width_m + (1.5 * wall_height_m / wall_slope if wall_slope > 0.0 else 0.0)
    curve = _curve(float(q_nodes[0]), float(q_nodes[-1]), _margin(p_nodes, cell, centre_p_m, wavelength_m, flat_beyond),
                   cell, centre_p_m, omega=max_deflection_rad, wavelength=wavelength_m, phase=phase)
    span = _in_map_span(curve, float(q_nodes[0]), float(q_nodes[-1]))
    pp, qq = np.meshgrid(p_nodes, q_nodes)
    d, s_star = (a.reshape(pp.shape) for a in _nearest_on_curve(curve, np.stack([pp.ravel(), qq.ravel()], axis=1)))
    f = _cross_section(d, channel_width_m, channel_depth_m, bank, floodplain_width_m, floodplain_cross_slope,
                       wall_slope, wall_height_m)
    apices, inside = _apices(curve, span, p_nodes, q_nodes, max_deflection_rad, wavelength_m)
    bluffs = _add_bluffs(f, d, p_nodes, q_nodes, apices, inside, width=channel_width_m, fp_width=floodplain_width_m,
                         fp_slope=floodplain_cross_slope, height=bluff_height_m, radius=bluff_radius_m)
    # The datum: B(s*) on the flat bed, b(q) from the bank top out (see the module docstring).
    bed_datum = valley_gradient * (np.interp(s_star, curve.s, np.minimum.accumulate(curve.pq[:, 1])) - q_nodes[0])
    beta = 1.0 - _smoothstep((d - (half - bank)) / bank)
    z = (1.0 - beta) * (valley_gradient * (qq - q_nodes[0])) + beta * bed_datum + f
    if roughness_amplitude_m > 0.0:
        noise = opensimplex.OpenSimplex(noise_seed).noise2array(p_nodes / roughness_wavelength_m,
                                                                 q_nodes / roughness_wavelength_m)
        z = z + roughness_amplitude_m * _smoothstep((d - half) / half) * noise
    return ProceduralValley(z=z, centreline_m=curve.pq[span].copy(), bluffs_m=bluffs, bend_apices_m=apices)
