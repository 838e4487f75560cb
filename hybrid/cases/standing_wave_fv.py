"""The standing wave with SPH near the free surface and the FV solver in the bulk
(paper section VI-B, fig. 20).

Geometry (lengths in wavelengths, default depth H = 0.5):

* SPH: the water above ``sph_level`` (default ``-max(0.24, 2R + 2A + 3 dy_FV)``, at most
  0.6 H deep) with the free surface, bounded below by
  a periodic interface line whose band (``band_width``, default the kernel radius plus twice
  the amplitude, so the band stays filled over the particle excursion: the flux through the
  line is periodic, so no seeding or packing is needed) lies inside the FV region and
  carries the FV solution.
* FV: one block over the whole width, from the free-slip bottom to ``fv_top`` (default
  ``sph_level + overlap``); its cells above ``fringe_level`` and its top ghost row form an
  external fringe fed by MLS from the SPH particles. The FV computes up to
  ``fringe_level``, ``overlap_cells`` cells above the SPH interface line (default: a kernel
  radius plus one cell, and at least ``MIN_OVERLAP_WAVELENGTHS`` wavelengths): the two
  overlap there.

A finer FV block near the overlap (``fv_refinement`` = r > 1, the chimera machinery of
:mod:`hybrid.fv.layout`): a block at r times the cell count per wavelength over the SPH
band, the overlap and the fringe, from ``fine_block_margin`` coarse cells below the band to
the top; the bulk block ends ``CHIMERA_ROWS`` coarse cells inside it (its top a chimera
fringe fed by the fine block, the fine block's bottom fed by the bulk). The SPH exchange is
the fine block's alone: the ghosts sample it and the fringe is its top rows. Measured at
lambda/dx = 100 (Re = 500, h/dx = 2.5, t = 10, two threads, through the API as
``validation/standing_wave_fv.py``'s ``advance`` samples it every 0.05): E_k error 0.730 %
against 0.710 % with the one block, enstrophy 16.9 % with both, 64 s against 28 s (the FV
43 s: each step iterates the two blocks' Schwarz coupling, 13 sweeps with 6 rows of
overlap, 21-25 with 3). Here the coarse block is accurate enough and SPH sets the error, so
the option does not pay; it is there for flows whose FV error near the overlap matters.

Why the overlap has a floor in wavelengths: the exchange closes a loop (FV pressure in the
band -> ghosts -> SPH next to the band -> MLS sample at the fringe -> FV pressure) whose
gain falls with the overlap d (:mod:`hybrid.coupling.sph_fv`). Measured at lambda/dx =
100, Re = 500, h/dx = 2: with d = 0.05 the energy passes twice its start by t = 1.4, with
d = 0.09 by t = 1.9; d = 0.13 and 0.17 follow the reference to t = 10 (0.13 to t = 30);
at 50, d = 0.10 runs to t = 40.

Why 0.24 at least (measured with the predictor-corrector time coupling, before the
extrapolated one became the default): with the SPH layer 0.13 deep at lambda/dx = 100 the
coupled energy history drifted in phase (30 % error over 0 <= t <= 4), with 0.24 it stayed
within 1.7 %; layers down to -0.28 ... -0.32 let a uniform vertical (m = 0) oscillation of
the SPH water grow from t ~ 4 on (E_k 11x the reference at t = 8.5, no NaN). With the
extrapolated coupling the layer down to -0.30 follows the reference at lambda/dx = 100
(envelope -0.1 % at t ~ 9; E_k error 3.2 %, the lattice's period error at h/dx = 2).

``cells_per_lambda`` FV cells per wavelength (default: the SPH ``lambda_over_dx``).
``sph_h_over_dx`` the SPH smoothing length over its spacing (default 2). h/dx = 2.5 removes
most of the lattice's pressure stiffness that makes pure SPH lose accuracy past lambda/dx
= 50 (the square lattice resists shear under pressure; ``tests/sph/test_lattice_stiffness.py``;
the diagonal modulus left at 2.5 shortens the period by 0.16 % at any resolution):
at lambda/dx = 100, Re = 500 the coupled run's E_k error over 0 <= t <= 10 is 3.3 % with
h/dx = 2 (period -0.5 %, as pure SPH's) and 0.71 % with 2.5 (pure SPH: 3.2 % and 0.84 %).
At coarse spacings the wider kernel smooths the wave more (50: 0.60 % with 2, 6.9 % with
2.5), and at 25 its band does not fit the tank; so 2 stays the default.
``sph_kernel`` (default ``"wendland_c2"``): Wendland C4 at h/dx = 2.5 leaves almost no
lattice stiffness (moduli's mean 0.0004 against C2's 0.0021), so the error keeps falling
past lambda/dx = 140 where C2's turns up again; it damps more at coarse spacings. The
validation's table (``validation/standing_wave_fv.py``) uses it from lambda/dx = 100 up.

Time step. The FV step is at most ``period / fv_steps_per_period`` (default 80), cut to a
whole number of SPH steps. The SPH sub-cycles inside it against the FV field extrapolated
in time (``time_coupling``, :mod:`hybrid.coupling.sph_fv`). More FV steps per period is not
safer: at lambda/dx = 100, h/dx = 2.5, 160 blows up by t = 10 (the loop above) where 80
runs stable. The SPH sound speed is
``10 sqrt(g d)`` with ``d`` the depth of the SPH water and band (``sph_c0``), not the tank's:
the cheaper choice, not the more accurate one. The damping of the terms that scale with c0
(the delta term's diffusion ``delta h c0`` above all) falls with it, and with d = 0.31 of the tank's 0.5 the coupled envelope at t ~ 9 is
+0.47 / +0.74 % at lambda/dx = 100 / 140 where pure SPH's c0 (``10 sqrt(g H)``) gives +0.12 /
+0.29 % (E_k error 0.708 / 0.467 against 0.678 / 0.425 %) for 27 % more SPH steps
(``validation/standing_wave_fv.py --sph-kernel wendland_c2 --sph-c0`` runs it). Both
sides start from the linear potential-flow velocity and the hydrostatic total pressure.
"""
from __future__ import annotations

import math

from hybrid.cases.standing_wave import SPH_FV_CFL, StandingWaveSetup, initial_velocity
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.setup import (FV, SPH, BoundaryPart, Edge, FreeSlip, FreeSurface, Fluid, InitialState,
                          Rectangle, Scene)
from hybrid.setup.derive import CHIMERA_ROWS  # noqa: F401  (re-exported: the chimera overlap)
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
