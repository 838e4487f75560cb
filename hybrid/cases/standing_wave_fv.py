"""The standing wave with SPH near the free surface and the FV solver in the bulk
(paper section VI-B, fig. 20).

Geometry (lengths in wavelengths, default depth H = 0.5):

* SPH: the water above ``sph_level`` (default ``-max(0.24, 2R + 2A + 3 dy_FV)``, at most
  0.6 H deep) with the free surface, bounded below by a periodic interface line whose band
  (``band_width``, default the kernel radius plus twice the amplitude, so the band stays
  filled over the particle excursion: the flux through the line is periodic, so no seeding
  or packing is needed) lies inside the FV region and carries the FV solution.
* FV: one block over the whole width, from the free-slip bottom to ``fv_top`` (default
  ``sph_level + overlap``); its cells above ``fringe_level`` and its top ghost row form an
  external fringe fed by MLS from the SPH particles. The FV computes up to
  ``fringe_level``, ``overlap_cells`` cells above the SPH interface line (default: a kernel
  radius plus one cell, and at least ``MIN_OVERLAP_WAVELENGTHS`` wavelengths): the two
  overlap there. The overlap has a floor because the exchange closes a loop whose gain
  falls with it (:mod:`hybrid.coupling.sph_fv`; see docs/decisions.md, "The SPH interface
  and the FV fringe are at least 0.13 wavelengths apart"); the SPH layer's depth floor: see
  docs/decisions.md, "The SPH layer of the SPH-FV standing wave is at least 0.24 deep".

A finer FV block near the overlap (``fv_refinement`` = r > 1, the chimera machinery of
:mod:`hybrid.fv.layout`): a block at r times the cell count per wavelength over the SPH
band, the overlap and the fringe, from ``fine_block_margin`` coarse cells below the band to
the top; the bulk block ends ``CHIMERA_ROWS`` coarse cells inside it (its top a chimera
fringe fed by the fine block, the fine block's bottom fed by the bulk). The SPH exchange is
the fine block's alone: the ghosts sample it and the fringe is its top rows. It is off by
default (see docs/decisions.md, "No finer FV block over the overlap by default").

``cells_per_lambda`` FV cells per wavelength (default: the SPH ``lambda_over_dx``).
``sph_h_over_dx`` the SPH smoothing length over its spacing (default 2; 2.5 removes most of
the lattice's pressure stiffness but smooths coarse spacings more) and ``sph_kernel``
(default ``"wendland_c2"``; the validation runs Wendland C4 at 2.5 from lambda/dx = 100 up):
see docs/decisions.md, "h = 2 dx by default, knowing its lattice stiffness" and "The SPH-FV
validation runs Wendland C4 at h/dx = 2.5, lambda/dx = 100 to 200".

Time step. The FV step is at most ``period / fv_steps_per_period`` (default 80), cut to a
whole number of SPH steps. The SPH sub-cycles inside it against the FV field extrapolated
in time (``time_coupling``, :mod:`hybrid.coupling.sph_fv`); more FV steps per period is not
safer (the exchange loop above). The SPH sound speed is ``10 sqrt(g d)`` with ``d`` the depth
of the SPH water and band (``sph_c0``), not the tank's: the cheaper choice, not the more
accurate one (see docs/decisions.md, "The coupled SPH takes its sound speed from the depth
it holds"). Both sides start from the linear potential-flow velocity and the hydrostatic
total pressure. Measured errors and times: validation/RESULTS.md, "Standing wave, SPH
coupled with FV".
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.cases.standing_wave import SPH_FV_CFL, StandingWaveSetup, make_standing_wave
from hybrid.solutions.standing_wave_theory import standing_wave_initial_velocity
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.fv.block import FVBlock
from hybrid.fv.layout import FVLayout
from hybrid.sph.kernels import get_kernel
from hybrid.sph.model import MACH_FACTOR

CHIMERA_ROWS = 6
"""Coarse cells by which the bulk block reaches into the fine one (``fv_refinement`` > 1):
room for both fringes' biquadratic donor stencils; a wider overlap also takes fewer Schwarz
sweeps a step (validation/RESULTS.md, "Standing wave, SPH coupled with FV", the finer FV
block)."""

MIN_OVERLAP_WAVELENGTHS = 0.13
"""Smallest default distance between the SPH interface and the FV fringe, in wavelengths."""


def make_standing_wave_fv(
    lambda_over_dx: int = 25,
    re: float = 500.0,
    cells_per_lambda: int | None = None,
    *,
    depth: float = 0.5,
    amplitude: float = 0.01,
    gravity: float = 1.0,
    sph_level: float | None = None,
    band_width: float | None = None,
    fringe_rows: int = 1,
    overlap_cells: int | None = None,
    fv_steps_per_period: int = 80,
    fv_cfl: float = 0.5,
    sph_cfl: float | None = None,
    sph_c0: float | None = None,
    sph_h_over_dx: float = 2.0,
    sph_kernel: str = "wendland_c2",
    time_coupling: str = "extrapolated",
    fv_refinement: int = 1,
    fine_block_margin: int = 4,
) -> CoupledSPHFV:
    """The coupled standing wave (see the module docstring). Re = lambda sqrt(g lambda) / nu."""
    wavelength = 1.0
    if cells_per_lambda is None:
        cells_per_lambda = int(lambda_over_dx)
    if isinstance(cells_per_lambda, bool) or int(cells_per_lambda) != cells_per_lambda or cells_per_lambda < 8:
        raise ValueError(f"cells_per_lambda={cells_per_lambda!r} must be an integer >= 8")
    dx = wavelength / int(lambda_over_dx)
    kernel = get_kernel(sph_kernel)
    low, high = kernel.h_over_dx_range
    if not low <= float(sph_h_over_dx) <= high:
        raise ValueError(f"sph_h_over_dx={sph_h_over_dx!r} is outside [{low}, {high}] "
                         f"for sph_kernel {sph_kernel!r}")
    radius = kernel.radius(float(sph_h_over_dx) * dx)
    dy = wavelength / int(cells_per_lambda)
    if sph_level is None:
        sph_level = -min(0.6 * depth, max(0.24, 2.0 * radius + 2.0 * amplitude + 3.0 * dy))
    if overlap_cells is None:
        # the FV fringe sits a kernel radius above the SPH interface, where the SPH fluid
        # no longer feels the ghosts that carry the FV field: with a thinner overlap the
        # two solvers drive each other towards rest (measured at lambda/dx = 50)
        overlap_cells = max(int(math.ceil(radius / dy - 1e-9)) + 1,
                            int(math.ceil(MIN_OVERLAP_WAVELENGTHS * wavelength / dy - 1e-9)))
    if not -depth < sph_level < 0:
        raise ValueError(f"sph_level={sph_level} must be in (-depth, 0) = ({-depth}, 0)")
    if isinstance(fv_refinement, bool) or int(fv_refinement) != fv_refinement or not 1 <= fv_refinement <= 4:
        raise ValueError(f"fv_refinement={fv_refinement!r} must be an integer in [1, 4]")
    if isinstance(fine_block_margin, bool) or int(fine_block_margin) != fine_block_margin \
            or fine_block_margin < 3:
        raise ValueError(f"fine_block_margin={fine_block_margin!r} must be an integer >= 3 "
                         "(coarse cells of the fine block below the band: the chimera overlap)")
    for name, value in (("fringe_rows", fringe_rows), ("overlap_cells", overlap_cells),
                        ("fv_steps_per_period", fv_steps_per_period)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name}={value!r} must be an integer >= 1")
    overrides: dict[str, Any] = {"cfl": SPH_FV_CFL if sph_cfl is None else sph_cfl,
                                 "h_over_dx": float(sph_h_over_dx), "kernel": sph_kernel}
    # the default band: the kernel radius plus the particle excursion, twice the amplitude
    band = radius + 2.0 * amplitude if band_width is None else float(band_width)
    if sph_c0 is None:
        # the SPH holds the water down to the bottom of its band only: the weakly
        # compressible rule c0 >= 10 sqrt(g d) takes that depth, not the tank's
        sph_depth = min(depth, -sph_level + band)
        wave = StandingWaveSetup(float(re), wavelength, depth, gravity, amplitude)
        sph_c0 = MACH_FACTOR * max(wave.max_speed, math.sqrt(gravity * sph_depth))
    domain = make_standing_wave(int(lambda_over_dx), re, y_range=(sph_level, 0.0), depth=depth,
                                amplitude=amplitude, gravity=gravity, band_width=band,
                                manage_filling=False, c0=sph_c0, **overrides)
    setup = domain.setup
    level = domain.interface_levels["lower"]
    sph = domain.model

    fringe_level = level + overlap_cells * dy
    ny_active = int(math.ceil((fringe_level + depth) / dy - 1e-9))
    ny = ny_active + int(fringe_rows)
    height = ny * dy
    if -depth + height > -2.0 * amplitude - 0.5 * dy:
        raise ValueError(
            f"the FV block would reach y={-depth + height:.4g}, into the free surface's excursion; "
            "lower sph_level, overlap_cells or fringe_rows, or refine cells_per_lambda")
    sides = {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "fringe"}
    if fv_refinement == 1:
        blocks = [FVBlock("bulk", (0.0, -depth), (wavelength, height), (int(cells_per_lambda), ny), sides)]
        fringe_block = "bulk"
        region = np.zeros((ny + 2, int(cells_per_lambda) + 2), dtype=bool)
        region[ny_active + 1:, 1:-1] = True  # the fringe rows and the top ghost row
    else:
        # the fine block on the coarse grid's lines, from fine_block_margin coarse cells
        # below the band to the top; the bulk block reaches CHIMERA_ROWS cells into it
        band_bottom = level - band
        rows_below = int(math.floor((band_bottom + depth) / dy + 1e-9)) - int(fine_block_margin)
        if rows_below < 3:
            raise ValueError(f"fv_refinement={fv_refinement}: the fine block would start {rows_below} "
                             "coarse cells above the bottom (at least 3); lower fine_block_margin "
                             "or raise sph_level")
        if rows_below + CHIMERA_ROWS >= ny_active:
            raise ValueError(f"fv_refinement={fv_refinement}: the bulk block, reaching {CHIMERA_ROWS} "
                             "coarse cells into the fine one, would pass the fringe level; raise "
                             "fine_block_margin or refine cells_per_lambda")
        rows = ny - rows_below
        r = int(fv_refinement)
        bulk = FVBlock("bulk", (0.0, -depth), (wavelength, (rows_below + CHIMERA_ROWS) * dy),
                       (int(cells_per_lambda), rows_below + CHIMERA_ROWS), sides)
        near = FVBlock("near", (0.0, -depth + rows_below * dy), (wavelength, rows * dy),
                       (r * int(cells_per_lambda), r * rows),
                       {"left": "periodic", "right": "periodic", "bottom": "fringe", "top": "fringe"})
        blocks = [bulk, near]
        fringe_block = "near"
        region = np.zeros((r * rows + 2, near.nx + 2), dtype=bool)
        region[r * (ny_active - rows_below) + 1:, 1:-1] = True
    period = 2.0 * math.pi / setup.frequency
    fv = FVLayout(blocks, nu=setup.nu, rho0=setup.rho0, gravity=(0.0, -gravity), cfl=fv_cfl,
                  max_dt=period / fv_steps_per_period)

    def velocity(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return standing_wave_initial_velocity(x, y, amplitude=amplitude, depth=depth,
                                              wavelength=wavelength, gravity=gravity)

    def pressure(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return -setup.rho0 * gravity * y

    coupled = CoupledSPHFV(sph, domain.bands, fv, fringe_block, region, split_level=level,
                           fv_velocity=velocity, fv_pressure=pressure, time_coupling=time_coupling)
    coupled.setup = setup
    coupled.layout_levels = {"sph_interface": level, "band_bottom": level - band,
                             "fringe_level": -depth + ny_active * dy, "fv_top": -depth + height}
    return coupled
