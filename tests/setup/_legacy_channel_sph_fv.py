"""The SPH-FV channel's builder as it was before the setup layer derived it (composed by
hand: lattice, bands, FV block and fringe), kept as the reference that the scene's
derivation must reproduce: same particles and cells, same state after the first steps to
round-off (``tests/setup/test_channel_sph_fv_setup.py``)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.cases.poiseuille import channel_viscous_options
from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.fv.block import FVBlock
from hybrid.fv.layout import FVLayout
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.sph.model import MACH_FACTOR, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def _channel_lattice(x_lo: float, x_hi: float, per_width: int, wall_layers: int,
                     width: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fluid and wall particle positions of a channel ``[x_lo, x_hi] x [0, width]`` on the
    lattice of spacing ``width / per_width`` (cell centres), with ``wall_layers`` rows of
    wall particles beyond each wall: ``(fluid x, fluid y, wall x, wall y)``."""
    dx = width / per_width
    nx = int(round((x_hi - x_lo) / dx))
    xs = x_lo + (np.arange(nx) + 0.5) * dx
    ys = (np.arange(per_width) + 0.5) * dx
    wall_ys = np.concatenate([-(np.arange(wall_layers) + 0.5) * dx,
                              width + (np.arange(wall_layers) + 0.5) * dx])
    fx, fy = (a.ravel() for a in np.meshgrid(xs, ys))
    wx, wy = (a.ravel() for a in np.meshgrid(xs, wall_ys))
    return fx, fy, wx, wy


def _integer_at_least(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or int(value) != value or value < low:
        raise ValueError(f"{name}={value!r} must be an integer >= {low}")
    return int(value)


def legacy_make_channel_sph_fv(
    cells_per_width: int = 20,
    re: float = 20.0,
    particles_per_width: int | None = None,
    *,
    length: float = 3.0,
    sph_x0: float = 1.0,
    sph_x1: float = 2.0,
    overlap_cells: int | None = None,
    fv_cfl: float = 0.5,
    band_over_radius: float = 1.0,
    shifting: bool = True,
    **coupling: Any,
) -> CoupledSPHFV:
    """The coupled channel (see the module docstring).

    ``particles_per_width`` defaults to ``cells_per_width``. ``overlap_cells``: FV cells
    between an SPH interface and the FV fringe (default: the kernel radius plus one cell).
    ``band_over_radius``: the bands' width in kernel radii; ``shifting``: the SPH's particle
    shifting (on, as in the Poiseuille channels).
    Other keywords go to :class:`~hybrid.coupling.sph_fv.CoupledSPHFV` (``time_coupling``,
    ``mls_order``, ...).
    """
    cells = _integer_at_least("cells_per_width", cells_per_width, 8)
    n_sph = cells if particles_per_width is None else _integer_at_least(
        "particles_per_width", particles_per_width, 8)
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"re={re!r} must be a finite number > 0")
    width, u0 = 1.0, 1.0
    dy = width / cells
    if not (math.isfinite(length) and length > 0 and abs(length / dy - round(length / dy)) < 1e-9):
        raise ValueError(f"length={length!r} must be > 0 and a whole number of cells "
                         f"(dy = {dy:g})")
    if not 0.0 < sph_x0 < sph_x1 < length:
        raise ValueError(f"sph_x0={sph_x0!r}, sph_x1={sph_x1!r} must satisfy 0 < sph_x0 < sph_x1 "
                         f"< length = {length}")
    exact = PoiseuilleStartup.from_reynolds(float(re), u0, width)
    dx = width / n_sph
    options: dict[str, Any] = dict(channel_viscous_options(exact.nu), shifting=bool(shifting))
    probe = SPHParameters(dx=dx, c0=MACH_FACTOR * u0, velocity_scale=u0)
    radius = probe.radius
    if not (math.isfinite(band_over_radius) and 1.0 <= band_over_radius <= 3.0):
        raise ValueError(f"band_over_radius={band_over_radius!r} must be in [1, 3]")
    band = band_over_radius * radius
    if overlap_cells is None:
        overlap_cells = int(math.ceil(radius / dy - 1e-9)) + 1
    overlap_cells = _integer_at_least("overlap_cells", overlap_cells, 1)
    overlap = overlap_cells * dy
    if sph_x0 + overlap >= sph_x1 - overlap - dy:
        raise ValueError(f"overlap_cells={overlap_cells}: the FV fringe ({overlap:g} inside each "
                         f"interface) leaves no hole in the SPH interval [{sph_x0}, {sph_x1}]")
    if sph_x1 - sph_x0 + 2 * (band + radius) >= length:
        raise ValueError("the SPH domain with its bands and frozen layers would wrap around the channel")

    # SPH: the interval, its bands and a frozen layer behind each, on the lattice of x = 0
    margin = math.ceil((band + radius) / dx - 1e-9) * dx
    x_lo = math.floor((sph_x0 - margin) / dx + 1e-9) * dx
    x_hi = math.ceil((sph_x1 + margin) / dx - 1e-9) * dx
    params = SPHParameters(dx=dx, c0=MACH_FACTOR * u0, velocity_scale=u0, nu=exact.nu,
                           gravity=(exact.body_force, 0.0), box=Box(), **options)
    wall_layers = int(math.ceil(radius / dx - 1e-9))
    fx, fy, wx, wy = _channel_lattice(x_lo, x_hi, n_sph, wall_layers, width)
    n_fluid, n_wall = fx.size, wx.size
    kind = np.concatenate([np.full(n_fluid, int(ParticleKind.FLUID), np.int8),
                           np.full(n_wall, int(ParticleKind.WALL), np.int8)])
    u_start = np.concatenate([exact.steady_velocity(fy), np.zeros(n_wall)])
    particles = Particles.from_arrays(
        x=np.concatenate([fx, wx]), y=np.concatenate([fy, wy]), u=u_start,
        v=np.zeros(n_fluid + n_wall), rho=np.full(n_fluid + n_wall, params.rho0),
        p=np.zeros(n_fluid + n_wall), m=np.full(n_fluid + n_wall, params.rho0 * dx * dx),
        kind=kind)
    sph = SPHModel(particles, params)
    region = (x_lo - dx, x_hi + dx, 0.0, width)
    # the FV field replaces these placeholders when the coupling connects the bands
    inflow = Interface(Boundary([(sph_x0, 0.0), (sph_x0, width)]), exact, band,
                       seed_region=region, name="inflow")
    outflow = Interface(Boundary([(sph_x1, width), (sph_x1, 0.0)]), exact, band,
                        seed_region=region, name="outflow")
    bands = InterfaceBands(sph, [inflow, outflow])

    # FV: the whole periodic channel; the cells deeper than the overlap in the SPH interval
    # are its external fringe (only those next to active cells are ever sampled)
    nx_fv = int(round(length / dy))
    block = FVBlock("channel", (0.0, 0.0), (length, width), (nx_fv, cells),
                    {"left": "periodic", "right": "periodic", "bottom": "no_slip", "top": "no_slip"})
    fv = FVLayout([block], nu=exact.nu, gravity=(exact.body_force, 0.0), cfl=fv_cfl)
    fringe_x0, fringe_x1 = sph_x0 + overlap, sph_x1 - overlap

    def fringe(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return (x > fringe_x0) & (x < fringe_x1)

    def velocity(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        inside = (y >= 0.0) & (y <= width)
        return np.where(inside, exact.steady_velocity(np.clip(y, 0.0, width)), 0.0), np.zeros_like(x)

    coupling.setdefault("sph_region", lambda x, y: (np.asarray(x) >= sph_x0) & (np.asarray(x) <= sph_x1))
    coupled = CoupledSPHFV(sph, bands, fv, "channel", fringe, fv_velocity=velocity, **coupling)
    coupled.exact = exact
    coupled.layout_levels = {"sph_x0": sph_x0, "sph_x1": sph_x1, "fringe_x0": fringe_x0,
                             "fringe_x1": fringe_x1, "band_width": band}
    return coupled
