"""Write ``aavsim/scenarios/heightmap.tif``: the built-in ``heightmap`` scenario's elevation model.

A generated stand-in until a real elevation model can be shipped: a procedural valley
(:func:`aavsim.procedural.generate_valley`, seed 11, tighter bends and steeper walls than
``meander``) sampled every 2 m, written as a float64 GeoTIFF in UTM zone 32N (EPSG:32632) with
its south-west corner at (500 000, 5 000 000) m, so that reading it exercises a projected CRS,
``origin_m`` and bilinear resampling to the 1 m physics grid. The scenario gives no centreline:
the river is traced from the raster by flow routing. Any real raster a user has is read the same
way. Re-run after changing the generator::

    python benchmarks/scenarios/make_heightmap.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aavsim import procedural, terrain_io

ORIGIN_M = (500_000.0, 5_000_000.0)
CELL_M = 2.0
PARAMS = {**procedural.DEFAULTS, "wavelength_m": 260.0, "max_deflection_rad": 1.2, "channel_width_m": 30.0,
          "channel_depth_m": 2.5, "bank_width_m": 12.0, "floodplain_width_m": 30.0, "wall_slope": 0.3,
          "wall_height_m": 20.0, "bluff_height_m": 5.0, "bluff_radius_m": 25.0, "roughness_amplitude_m": 0.3,
          "roughness_wavelength_m": 25.0, "valley_gradient": 0.004}


def main() -> None:
    p = np.arange(0.0, 300.0 + CELL_M / 2, CELL_M)
    q = np.arange(0.0, 600.0 + CELL_M / 2, CELL_M)
    valley = procedural.generate_valley(p, q, seed=11, **{**PARAMS, "centre_p_m": 150.0})
    out = Path(__file__).resolve().parents[2] / "aavsim" / "scenarios" / "heightmap.tif"
    terrain_io.write_geotiff(out, p + ORIGIN_M[0], q + ORIGIN_M[1], valley.z, crs="EPSG:32632")
    print(f"wrote {out} ({len(p)} x {len(q)} pixels of {CELL_M:g} m)")


if __name__ == "__main__":
    main()
