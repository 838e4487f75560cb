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

from hybrid.cases.standing_wave import SPH_FV_CFL, StandingWaveSetup, initial_velocity
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.setup import (FV, SPH, BoundaryPart, Edge, FreeSlip, FreeSurface, Fluid, InitialState,
                          Rectangle, Scene)
from hybrid.setup.fv_part import CHIMERA_ROWS  # noqa: F401  (re-exported: the chimera overlap)
from hybrid.setup.scene import MIN_OVERLAP_LENGTHS as MIN_OVERLAP_WAVELENGTHS  # noqa: F401
from hybrid.sph.kernels import get_kernel


def make_standing_wave_fv(
    lambda_over_dx: int = 25, re: float = 500.0, cells_per_lambda: int | None = None, *,
    depth: float = 0.5, amplitude: float = 0.01, gravity: float = 1.0, sph_level: float | None = None,
    band_width: float | None = None, fringe_rows: int = 1, overlap_cells: int | None = None,
    fv_steps_per_period: int = 80, fv_cfl: float = 0.5, sph_cfl: float | None = None,
    sph_c0: float | None = None, sph_h_over_dx: float = 2.0, sph_kernel: str = "wendland_c2",
    time_coupling: str = "extrapolated", fv_refinement: int = 1, fine_block_margin: int = 4,
) -> CoupledSPHFV:
    """The coupled standing wave (see the module docstring). Re = lambda sqrt(g lambda) / nu."""
    cells = int(lambda_over_dx) if cells_per_lambda is None else cells_per_lambda
    for name, value, least in (("lambda_over_dx", lambda_over_dx, 8), ("cells_per_lambda", cells, 8),
                               ("fv_steps_per_period", fv_steps_per_period, 1)):
        if isinstance(value, bool) or int(value) != value or value < least:
            raise ValueError(f"{name}={value!r} must be an integer >= {least}")
    wave = StandingWaveSetup(float(re), 1.0, depth, gravity, amplitude)
    dx, dy = 1.0 / int(lambda_over_dx), 1.0 / int(cells)
    radius = get_kernel(sph_kernel).radius(float(sph_h_over_dx) * dx)
    if sph_level is None:  # deep enough for the band, the particle excursion and three cells
        sph_level = -min(0.6 * depth, max(0.24, 2.0 * radius + 2.0 * amplitude + 3.0 * dy))
    fluid = Fluid(nu=wave.nu, velocity_scale=wave.velocity_scale, gravity=(0.0, -gravity),
                  initial=InitialState(velocity=lambda x, y: initial_velocity(wave, x, y)))
    scene = Scene(
        domain=Rectangle((0.0, -depth), (1.0, 0.0)), periodic="x", fluid=fluid,
        boundaries=[BoundaryPart("bottom", Edge(y=-depth), FreeSlip()),
                    BoundaryPart("surface", Edge(y=0.0), FreeSurface(excursion=2.0 * amplitude))],
        regions=[SPH("sph", Rectangle((0.0, sph_level), (1.0, 0.0)), dx, sph_kernel, sph_h_over_dx,
                     band_width=band_width, band_margin=2.0 * amplitude, c0=sph_c0,
                     options={"cfl": SPH_FV_CFL if sph_cfl is None else sph_cfl}),
                 FV("bulk", Rectangle((0.0, -depth), (1.0, sph_level)), dy, fringe_rows=fringe_rows,
                    overlap=None if overlap_cells is None else overlap_cells * dy,
                    refinement=fv_refinement, fine_margin=fine_block_margin, cfl=fv_cfl,
                    max_dt=2.0 * math.pi / wave.frequency / fv_steps_per_period)],
        time_coupling=time_coupling, name="standing-wave-fv")
    coupled = scene.build().model
    coupled.setup = wave
    return coupled
