"""The coupled standing wave's builder as it was before the setup layer (commit 308f3ca),
kept verbatim (with the SPH domain builder and the settled tank it used) as the reference
that the setup layer's rebuild must reproduce: same particles and cells, same state after
the first step to round-off (``tests/setup/test_standing_wave_fv_setup.py``)."""
from __future__ import annotations

import functools
import math
from typing import Any, Sequence

import numpy as np

from hybrid.cases.standing_wave import (DEFAULT_BAND_FRACTION, SPH_FV_CFL, StandingWaveDomain,
                                        StandingWaveSetup, StandingWaveStart, initial_velocity)
from hybrid.setup.hydrostatic import check_settling as _check_settling
from hybrid.solutions.standing_wave_theory import standing_wave_initial_velocity
from hybrid.protocol import ExternalSolution
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.fv.block import FVBlock
from hybrid.fv.layout import FVLayout
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.sph.kernels import get_kernel
from hybrid.sph.model import MACH_FACTOR, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def hydrostatic_pressure(y: np.ndarray, rho0: float, gravity: float, c0: float,
                         kind: str = "exact") -> np.ndarray:
    """Hydrostatic pressure under a surface at ``y = 0``.

    ``"linear"``: ``-rho0 g y``. ``"exact"``: the rest state of the weakly compressible fluid,
    ``dp/dy = -rho g`` with ``rho = rho0 + p / c0^2``, i.e. ``rho0 c0^2 (exp(-g y / c0^2) - 1)``,
    which differs from the linear one by ``g |y| / (2 c0^2)`` (0.5 % at the bottom for the
    default ``c0``) and leaves the discrete bulk at rest (the linear one accelerates it by
    ``g (1 - rho0 / rho)``, about ``-g^2 |y| / c0^2``).
    """
    if kind == "linear":
        return -rho0 * gravity * np.asarray(y, float)
    if kind == "exact":
        return rho0 * c0 * c0 * np.expm1(-gravity * np.asarray(y, float) / (c0 * c0))
    raise ValueError(f"hydrostatic={kind!r} must be 'exact' or 'linear'")


def lattice_spacing(lambda_over_dx: int, wavelength: float = 1.0,
                    depth: float = 0.5) -> tuple[float, float, int]:
    """``(dx, dy, ny)`` of the lattice (see the module docstring)."""
    dx = wavelength / lambda_over_dx
    ny = int(math.ceil(depth / dx - 1e-9))
    return dx, depth / ny, ny


def snap_to_lattice(level: float, lambda_over_dx: int, wavelength: float = 1.0,
                    depth: float = 0.5) -> float:
    """The lattice line between two rows nearest to ``level`` (``-H < level < 0``)."""
    _, dy, ny = lattice_spacing(lambda_over_dx, wavelength, depth)
    j = int(round((level + depth) / dy))
    return -depth + min(max(j, 1), ny - 1) * dy




@functools.lru_cache(maxsize=8)
def _still_tank(lambda_over_dx: int, setup: StandingWaveSetup, c0: float, hydrostatic: str,
                settle_time: float, settle_damping: float,
                overrides: tuple[tuple[str, Any], ...]) -> dict[str, np.ndarray]:
    """Particles of the whole-depth tank at rest (fluid and bottom walls), settled.

    Settling runs the still tank with the velocity damped by ``exp(-settle_damping dt)``
    after every step, so the near-surface layer, where the truncated kernel leaves the
    hydrostatic start out of balance, relaxes to the discrete rest state; the column's
    acoustic mode (period ``4 H / c0``) is damped with it. Returned arrays are read-only.
    """
    depth, wavelength, gravity, rho0 = setup.depth, setup.wavelength, setup.gravity, setup.rho0
    dx, dy, ny = lattice_spacing(lambda_over_dx, wavelength, depth)
    row_y = -depth + (np.arange(ny) + 0.5) * dy
    column_x = (np.arange(lambda_over_dx) + 0.5) * dx
    fx, fy = (a.ravel() for a in np.meshgrid(column_x, row_y))
    volume = dx * dy
    pressure = hydrostatic_pressure(fy, rho0, gravity, c0, hydrostatic)
    density = rho0 + pressure / (c0 * c0)
    settings = dict(overrides)
    for name in ("shifting", "free_surface", "fixed_dt"):
        settings.pop(name, None)
    params = SPHParameters(dx=dx, c0=c0, velocity_scale=setup.velocity_scale, nu=setup.nu, rho0=rho0,
                           gravity=(0.0, -gravity), box=Box(0.0, wavelength, None, None, periodic_x=True),
                           shifting=False, free_surface=True, **settings)
    layers = int(math.ceil(params.radius / dy - 1e-9))
    wall_rows = -depth - (np.arange(layers) + 0.5) * dy
    wx, wy = (a.ravel() for a in np.meshgrid(column_x, wall_rows))
    wall_p = hydrostatic_pressure(wy, rho0, gravity, c0, hydrostatic)
    n_fluid, n_wall = fx.size, wx.size
    particles = Particles.from_arrays(
        x=np.concatenate([fx, wx]), y=np.concatenate([fy, wy]),
        u=np.zeros(n_fluid + n_wall), v=np.zeros(n_fluid + n_wall),
        rho=np.concatenate([density, rho0 + wall_p / (c0 * c0)]),
        p=np.concatenate([pressure, wall_p]),
        # wall particles keep the volume m / rho0 in the SPH model
        m=np.concatenate([density * volume, np.full(n_wall, rho0 * volume)]),
        kind=np.concatenate([np.full(n_fluid, int(ParticleKind.FLUID), np.int8),
                             np.full(n_wall, int(ParticleKind.WALL), np.int8)]),
        free_slip=np.concatenate([np.zeros(n_fluid, np.int8), np.ones(n_wall, np.int8)]))
    model = SPHModel(particles, params)
    while model.time < settle_time * (1 - 1e-12):
        dt = min(model.stable_dt(), settle_time - model.time)
        model.step(dt)
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        _check_settling(model, fluid, c0)
        factor = math.exp(-settle_damping * dt)
        pa.u[fluid] *= factor
        pa.v[fluid] *= factor
    pa = model.particles
    pa.u[:] = 0.0
    pa.v[:] = 0.0
    arrays = pa.arrays()
    for values in arrays.values():
        values.setflags(write=False)
    return arrays


def legacy_make_standing_wave(
    lambda_over_dx: int,
    re: float = 1500.0,
    y_range: Sequence[float] | None = None,
    *,
    wavelength: float = 1.0,
    depth: float = 0.5,
    gravity: float = 1.0,
    amplitude: float = 0.01,
    rho0: float = 1.0,
    c0: float | None = None,
    band_width: float | None = None,
    manage_filling: bool = False,
    fill_threshold: float = 0.03,
    interface_source: ExternalSolution | None = None,
    shifting: bool = False,
    hydrostatic: str = "exact",
    settle_time: float = 2.0,
    settle_damping: float = 5.0,
    **overrides: Any,
) -> StandingWaveDomain:
    """One SPH domain of the standing wave over ``y_range`` (default the whole depth).

    ``manage_filling`` switches on removal, seeding and packing in the interface bands
    (off: the band only exchanges particles with the fluid, right for this periodic flux).
    ``overrides`` go to :class:`~hybrid.sph.model.SPHParameters` (``cfl``, ``delta``, ...).
    """
    if isinstance(lambda_over_dx, bool) or not isinstance(lambda_over_dx, (int, np.integer)) \
            or lambda_over_dx < 8:
        raise ValueError(f"lambda_over_dx={lambda_over_dx!r} must be an integer >= 8")
    setup = StandingWaveSetup(float(re), wavelength, depth, gravity, amplitude, rho0)
    if y_range is None:
        y_range = (-depth, 0.0)
    try:
        y_lo, y_hi = (float(v) for v in y_range)
    except (TypeError, ValueError):
        raise ValueError(f"y_range={y_range!r} must be two numbers (lower, upper)") from None
    if not (-depth <= y_lo < y_hi <= 0.0):
        raise ValueError(f"y_range={y_range!r} must satisfy -depth={-depth} <= lower < upper <= 0")
    c0 = setup.default_sound_speed if c0 is None else float(c0)
    dx, dy, ny = lattice_spacing(int(lambda_over_dx), wavelength, depth)
    tolerance = 1e-9 * depth
    holds_bottom = y_lo <= -depth + tolerance
    holds_surface = y_hi >= -tolerance
    levels: dict[str, float] = {}
    if not holds_bottom:
        y_lo = levels.setdefault("lower", snap_to_lattice(y_lo, int(lambda_over_dx), wavelength, depth))
    else:
        y_lo = -depth
    if not holds_surface:
        y_hi = levels.setdefault("upper", snap_to_lattice(y_hi, int(lambda_over_dx), wavelength, depth))
    else:
        y_hi = 0.0
    if not y_hi - y_lo >= dy * (1 - 1e-9):
        raise ValueError(f"y_range={y_range!r} holds no row of particles at lambda/dx={lambda_over_dx} "
                         f"(row spacing {dy:.6g})")

    box = Box(0.0, wavelength, None, None, periodic_x=True)
    params = SPHParameters(dx=dx, c0=c0, velocity_scale=setup.velocity_scale, nu=setup.nu,
                           rho0=rho0, gravity=(0.0, -gravity), box=box, shifting=shifting,
                           free_surface=holds_surface, **overrides)
    radius = params.radius
    band = max(DEFAULT_BAND_FRACTION * wavelength, radius) if band_width is None else float(band_width)
    if not (math.isfinite(band) and band >= radius * (1 - 1e-12)):
        raise ValueError(f"band_width={band_width!r} must be >= the kernel radius {radius:.6g}")
    if not (math.isfinite(settle_time) and settle_time >= 0):
        raise ValueError(f"settle_time={settle_time!r} must be a finite number >= 0")
    if not (math.isfinite(settle_damping) and settle_damping > 0):
        raise ValueError(f"settle_damping={settle_damping!r} must be a finite number > 0")
    tank = _still_tank(int(lambda_over_dx), setup, c0, hydrostatic, float(settle_time),
                       float(settle_damping), tuple(sorted(overrides.items())))
    reach = band + radius  # band plus the frozen layer behind it
    fluid = tank["kind"] == int(ParticleKind.FLUID)
    keep = fluid.copy()
    if not holds_bottom:
        keep &= tank["y"] > y_lo - reach
    if not holds_surface:
        keep &= tank["y"] < y_hi + reach
    if holds_bottom:
        keep |= ~fluid
    arrays = {name: values[keep].copy() for name, values in tank.items()}
    moving = arrays["kind"] == int(ParticleKind.FLUID)
    u, v = initial_velocity(setup, arrays["x"][moving], arrays["y"][moving])
    arrays["u"][moving] = u
    arrays["v"][moving] = v
    model = SPHModel(Particles.from_arrays(**arrays), params)

    bands = None
    if levels:
        source = interface_source
        if source is None:
            source = StandingWaveStart(setup, c0, hydrostatic)
        interfaces = []
        if "lower" in levels:
            # walking in -x keeps the water (above the line) on the right
            interfaces.append(Interface(Boundary([(wavelength, levels["lower"]), (0.0, levels["lower"])]),
                                        source, band, fill_threshold=fill_threshold,
                                        manage_filling=manage_filling,
                                        seed_region=(0.0, wavelength, -depth, 0.0), name="lower"))
        if "upper" in levels:
            interfaces.append(Interface(Boundary([(0.0, levels["upper"]), (wavelength, levels["upper"])]),
                                        source, band, fill_threshold=fill_threshold,
                                        manage_filling=manage_filling,
                                        seed_region=(0.0, wavelength, -depth, 0.0), name="upper"))
        bands = InterfaceBands(model, interfaces, lattice_origin=(0.5 * dx, -depth + 0.5 * dy))
    model.standing_wave = setup
    return StandingWaveDomain(model=model, bands=bands, setup=setup, y_range=(y_lo, y_hi),
                              interface_levels=levels, holds_surface=holds_surface,
                              holds_bottom=holds_bottom, dy=dy)



CHIMERA_ROWS = 6
"""Coarse cells by which the bulk block reaches into the fine one (``fv_refinement`` > 1):
room for both fringes' biquadratic donor stencils; 3 rows take 21-25 Schwarz sweeps a step,
6 take 13."""

MIN_OVERLAP_WAVELENGTHS = 0.13
"""Smallest default distance between the SPH interface and the FV fringe, in wavelengths."""


def legacy_make_standing_wave_fv(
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
    domain = legacy_make_standing_wave(int(lambda_over_dx), re, y_range=(sph_level, 0.0), depth=depth,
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
