"""Start-up Poiseuille flow between no-slip walls (paper section V), periodic or with
analytic inflow and outflow interfaces.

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

from hybrid.interfaces.bands import InterfaceBands
from hybrid.interfaces.packing import PackingParameters
from hybrid.setup import (SPH, Analytic, BoundaryPart, Edge, Fluid, NoSlip, Outflow, Rectangle, Scene,
                          Velocity)
from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.sph.kernels import get_kernel
from hybrid.sph.model import SPHModel


def channel_viscous_options(nu: float) -> dict[str, Any]:
    """The viscous model of the Poiseuille channels (see :func:`make_poiseuille`): Morris's
    term with bulk viscosity 2 nu, as :class:`SPHParameters` keywords."""
    return {"viscosity_form": "morris", "bulk_viscosity": 2.0 * nu}


def make_poiseuille(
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
    low for shear along the lattice axes (``tests/sph/test_rhs.py``), and the channel then
    runs fast at any resolution. Morris's form carries no bulk viscosity, so
    ``bulk_viscosity = 2 nu`` puts back the acoustic damping the Monaghan-Cleary form has
    (see docs/decisions.md, "Viscous term: Monaghan-Cleary by default, Morris's with bulk
    viscosity for confined flows").

    Particle shifting is on (``shifting=True``): the particles seeded and packed in the
    inflow band reach the fluid off the lattice, and without shifting that disorder
    travels down the channel as a transverse-velocity noise at the advective time scale
    (see docs/decisions.md, "Poiseuille: initial particles on a lattice, shifting on").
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
    options = {**channel_viscous_options(exact.nu), "shifting": True, **overrides}
    kernel, h_over_dx = options.pop("kernel", "wendland_c2"), options.pop("h_over_dx", 2.0)
    radius = get_kernel(kernel).radius(float(h_over_dx) * dx)
    band = band_over_radius * radius
    channel = Rectangle((0.0, 0.0), (length, width))
    walls = [BoundaryPart("bottom", Edge(y=0.0), NoSlip()), BoundaryPart("top", Edge(y=width), NoSlip())]
    packed = initial == "packed"
    regions: list = [SPH("channel", channel, dx, kernel, h_over_dx, band_width=band, c0=mach_factor * u0,
                         fill_threshold=fill_threshold, disorder=packing_disorder if packed else 0.0, seed=seed,
                         packing=PackingParameters(max_iterations=2000, energy_tolerance=1e-5) if packed else None,
                         options=options)]
    if interfaces:
        # room for the band and the frozen layer behind it, in whole lattice spacings
        margin = int(math.ceil((band + radius) / dx - 1e-9)) * dx
        domain = Rectangle((-margin, 0.0), (length + margin, width))
        regions += [Analytic("inflow", Rectangle((-margin, 0.0), (0.0, width)), exact),
                    Analytic("outflow", Rectangle((length, 0.0), (length + margin, width)), exact)]
        walls += [BoundaryPart("upstream", Edge(x=-margin), Velocity(lambda x, y, t: (exact.velocity(y, t), 0.0))),
                  BoundaryPart("downstream", Edge(x=length + margin), Outflow())]
    else:
        domain = channel
    scene = Scene(domain=domain, periodic="" if interfaces else "x", boundaries=walls, regions=regions,
                  fluid=Fluid(nu=exact.nu, velocity_scale=u0, length_scale=width,
                              body_force=(exact.body_force, 0.0)), name="poiseuille")
    model = scene.build().model
    model.exact = exact
    return model, next((b for b in model.boundaries if isinstance(b, InterfaceBands)), None)
