"""The Poiseuille channel builder as it was before the setup layer (commit 308f3ca), kept as the
reference its rebuild must reproduce (tests/setup/test_poiseuille_setup.py). The start-up
Poiseuille flow between no-slip walls, periodic or with analytic inflow and outflow interfaces.

Channel of width d between walls at y = 0 and y = d, length 2d, driven by the body force
f = 8 nu U0 / d^2 from rest; Re = U0 d / nu. The walls are ``wall_layers`` rows of fixed
no-slip dummy particles (enough to cover the kernel radius). With ``interfaces=True`` the
channel is not periodic: an inflow interface at x = 0 and an outflow interface at x = 2d
carry the exact start-up solution (:class:`~hybrid.solutions.poiseuille.PoiseuilleStartup`)
in their bands; the walls run under the bands.

Initial particles: the fluid starts on a Cartesian lattice, which is a fixed point of the
packing algorithm (a test shows it), so it *is* the packed distribution of this rectangle.
``initial="packed"`` starts instead from a lattice displaced at random by up to
``packing_disorder`` dx and packs it with the walls held, as a test of the packing tool.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.interfaces.packing import PackingParameters, pack_particles
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def channel_viscous_options(nu: float) -> dict[str, Any]:
    """The viscous model of the Poiseuille channels (see :func:`make_poiseuille`): Morris's
    term with bulk viscosity 2 nu, as :class:`SPHParameters` keywords."""
    return {"viscosity_form": "morris", "bulk_viscosity": 2.0 * nu}


def legacy_make_poiseuille(
    d_over_dx: int = 50,
    re: float = 20.0,
    interfaces: bool = False,
    band_over_radius: float = 1.0,
    initial: str = "lattice",
    packing_disorder: float = 0.25,
    mach_factor: float = 10.0,
    fill_threshold: float = 0.03,
    seed: int = 0,
    **overrides,
) -> tuple[SPHModel, InterfaceBands | None]:
    """The channel model and, with ``interfaces=True``, its interface bands.

    Lengths in units of d, velocities in units of U0 (d = U0 = 1).

    The viscous term is Morris's component-wise Laplacian (``viscosity_form="morris"``,
    override to change): on the particle lattice the Monaghan-Cleary form's viscosity is
    4 % low for shear along the lattice axes (``tests/sph/test_rhs.py``), and the channel's
    centre velocity then settles 2.2 % above U0 at any resolution (1.0201 / 1.0237 at d/dx =
    20 / 40, t U0 / 2d = 10); with Morris's form 1.0046 / 1.0003. Morris's form carries
    no bulk viscosity, so ``bulk_viscosity = 2 nu`` puts back the acoustic damping the
    Monaghan-Cleary form has (std V at mid-channel over [5, 20], d/dx = 50: periodic
    0.00028 -> 0.00019, interfaces 0.00219 -> 0.00204).

    Particle shifting is on (``shifting=True``): the particles seeded and packed in the
    inflow band reach the fluid off the lattice, and without shifting that disorder
    travels down the channel as a transverse-velocity noise at the advective time scale
    (std V over [5, 20] with interfaces 0.00204 without shifting, 0.00007 with it).
    """
    if not (isinstance(d_over_dx, (int, np.integer)) and d_over_dx >= 8):
        raise ValueError(f"d_over_dx={d_over_dx} must be an integer >= 8")
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"re={re} must be > 0")
    if initial not in ("lattice", "packed"):
        raise ValueError(f"initial={initial!r} must be 'lattice' or 'packed'")
    if not 0 <= packing_disorder < 0.5:
        raise ValueError(f"packing_disorder={packing_disorder} must be in [0, 0.5)")
    width, length, u0 = 1.0, 2.0, 1.0
    dx = width / d_over_dx
    exact = PoiseuilleStartup.from_reynolds(re, u0, width)
    for name, value in channel_viscous_options(exact.nu).items():
        overrides.setdefault(name, value)
    overrides.setdefault("shifting", True)
    probe = SPHParameters(dx=dx, c0=mach_factor * u0, velocity_scale=u0)
    radius = probe.radius
    wall_layers = int(math.ceil(radius / dx - 1e-9))
    band = band_over_radius * radius
    if interfaces:
        # room for the band and the frozen layer behind it, in whole lattice spacings
        margin = int(math.ceil((band + radius) / dx - 1e-9)) * dx
        x_lo, x_hi = -margin, length + margin
        box = Box()
    else:
        x_lo, x_hi = 0.0, length
        box = Box(0.0, length, None, None, periodic_x=True)
    params = SPHParameters(dx=dx, c0=mach_factor * u0, velocity_scale=u0, nu=exact.nu,
                           gravity=(exact.body_force, 0.0), box=box, **overrides)
    nx = int(round((x_hi - x_lo) / dx))
    xs = x_lo + (np.arange(nx) + 0.5) * dx
    ys = (np.arange(d_over_dx) + 0.5) * dx
    wall_ys = np.concatenate([-(np.arange(wall_layers) + 0.5) * dx,
                              width + (np.arange(wall_layers) + 0.5) * dx])
    fx, fy = (a.ravel() for a in np.meshgrid(xs, ys))
    wx, wy = (a.ravel() for a in np.meshgrid(xs, wall_ys))
    if initial == "packed":
        rng = np.random.default_rng(seed)
        fx = fx + packing_disorder * dx * rng.uniform(-1, 1, fx.size)
        fy = np.clip(fy + packing_disorder * dx * rng.uniform(-1, 1, fy.size), 0.1 * dx, width - 0.1 * dx)
        x = np.concatenate([fx, wx])
        y = np.concatenate([fy, wy])
        movable = np.zeros(x.size, bool)
        movable[: fx.size] = True
        pack_box = Box(x_lo, x_hi, None, None, periodic_x=True)
        pack_particles(x, y, movable, dx, params.h, params.kernel, pack_box,
                       PackingParameters(max_iterations=2000, energy_tolerance=1e-5))
        fx, fy = x[movable], y[movable]
    n_fluid, n_wall = fx.size, wx.size
    kind = np.concatenate([np.full(n_fluid, int(ParticleKind.FLUID), np.int8),
                           np.full(n_wall, int(ParticleKind.WALL), np.int8)])
    particles = Particles.from_arrays(
        x=np.concatenate([fx, wx]), y=np.concatenate([fy, wy]),
        u=np.zeros(n_fluid + n_wall), v=np.zeros(n_fluid + n_wall),
        rho=np.full(n_fluid + n_wall, params.rho0), p=np.zeros(n_fluid + n_wall),
        m=np.full(n_fluid + n_wall, params.rho0 * dx * dx), kind=kind)
    model = SPHModel(particles, params)
    model.exact = exact
    bands = None
    if interfaces:
        region = (x_lo - dx, x_hi + dx, 0.0, width)
        inflow = Interface(Boundary([(0.0, 0.0), (0.0, width)]), exact, band,
                           fill_threshold=fill_threshold, seed_region=region, name="inflow")
        outflow = Interface(Boundary([(length, width), (length, 0.0)]), exact, band,
                            fill_threshold=fill_threshold, seed_region=region, name="outflow")
        bands = InterfaceBands(model, [inflow, outflow])
    return model, bands
