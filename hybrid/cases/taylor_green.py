"""The Taylor-Green vortex: exact solution and the periodic SPH set-up.

On a periodic square of side ``period`` P (k = 2 pi / P):
``u = U sin(k x) cos(k y) F``, ``v = -U cos(k x) sin(k y) F``,
``p = rho0 U^2 / 4 (cos 2kx + cos 2ky) F^2``, ``F = exp(-2 nu k^2 t)``, ``nu = U P / Re``.
On [0, 1]^2 this is ``F = exp(-8 pi^2 t / Re)``; the paper's square [0, 2 pi L]^2 is
``period = 2 pi L``.

What limits the SPH error: the laminar (Monaghan-Gingold) viscous term sums fourth moments
of the neighbour offsets, which are anisotropic on the square lattice, so a lattice start
decays too fast until the lattice has broken up (and the break-up itself costs kinetic
energy); on a disordered arrangement the decay is too slow instead (kernel smoothing of the
viscous term, compressibility, and the kernel gradient's second moment below one, which
``viscosity_normalisation`` removes). With a lattice start the two partly cancel, so the
tests measure convergence from a disordered start, where the decay-rate error falls with
order above one (see docs/decisions.md, "What limits the Taylor-Green SPH error").
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from hybrid.interfaces.packing import PackingParameters

from hybrid.setup import SPH, Analytic, Fluid, InitialState, Polygon, Rectangle, Scene
from hybrid.sph.kernels import get_kernel
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.sph.model import SPHModel

PACKED_START_DISPLACEMENT = 0.3
"""Random lattice displacement (in dx) a packed start relaxes from."""


def make_taylor_green(
    nx: int,
    re: float,
    velocity: float = 1.0,
    period: float = 1.0,
    mach_factor: float = 10.0,
    shifting: bool = True,
    perturbation: float = 0.0,
    seed: int = 0,
    background_pressure: float = 0.0,
    start: str = "lattice",
    polygon: Sequence[tuple[float, float]] | None = None,
    band_over_radius: float = 1.0,
    **overrides,
) -> SPHModel:
    """A periodic Taylor-Green SPH model with ``nx x nx`` particles on a lattice.

    ``start="packed"`` relaxes the particles first (a lattice displaced at random by 0.3 dx,
    then :func:`~hybrid.interfaces.packing.pack_particles` in the periodic box): the lattice
    is an unstable arrangement under the vortex's strain, and its break-up is the largest
    early error of a lattice start (see docs/decisions.md, "Taylor-Green with interfaces
    starts from packed particles").

    ``c0 = mach_factor U``; the initial pressure is the exact one and the density follows
    from the state equation, masses ``m = rho dx^2`` (so V = dx^2 at t = 0).
    ``perturbation`` displaces the lattice randomly by up to that fraction of dx;
    ``background_pressure`` is added to the exact pressure (and so to the density).
    ``overrides`` go to :class:`SPHParameters` (e.g. ``cfl``, ``kernel``, ``delta``).

    ``polygon``: the SPH region is the polygon through these vertices instead (the pentagon
    of paper section IV), the rest of the square an analytic region carrying the exact
    vortex; the particles are those of the periodic square, cut by bands of
    ``band_over_radius`` kernel radii along each edge (:mod:`hybrid.setup.sph_polygon`).
    """
    if not (isinstance(nx, (int, np.integer)) and nx > 0):
        raise ValueError(f"nx={nx} must be a positive integer")
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"re={re} must be > 0")
    if not velocity > 0:
        raise ValueError(f"velocity={velocity} must be > 0")
    if not 0 <= perturbation < 0.5:
        raise ValueError(f"perturbation={perturbation} must be in [0, 0.5)")
    if start not in ("lattice", "packed"):
        raise ValueError(f"start={start!r} must be 'lattice' or 'packed'")
    nu = velocity * period / re
    exact = TaylorGreenSolution(velocity=velocity, period=period, nu=nu, rho0=overrides.get("rho0", 1.0),
                                background_pressure=background_pressure)
    if start == "packed":
        perturbation = max(perturbation, PACKED_START_DISPLACEMENT)
    kernel, h_over_dx = overrides.pop("kernel", "wendland_c2"), overrides.pop("h_over_dx", 2.0)
    if not (math.isfinite(band_over_radius) and band_over_radius >= 1.0):
        raise ValueError(f"band_over_radius={band_over_radius} must be a finite number >= 1")
    square = Rectangle((0.0, 0.0), (period, period))
    shape = square if polygon is None else Polygon(tuple(tuple(map(float, p)) for p in polygon))
    band = None
    if polygon is not None:
        band = band_over_radius * get_kernel(kernel).radius(float(h_over_dx) * period / nx)
    scene = Scene(domain=square, periodic="xy", name="taylor-green",
                  fluid=Fluid(nu=nu, velocity_scale=velocity, length_scale=period,
                              rho0=overrides.pop("rho0", 1.0),
                              initial=InitialState(velocity=lambda x, y: exact.sample(x, y, 0.0)[1:],
                                                   pressure=lambda x, y: exact.sample(x, y, 0.0).p)),
                  regions=[SPH("vortex", shape, period / nx, kernel, h_over_dx, c0=mach_factor * velocity,
                               band_width=band,
                               disorder=perturbation, seed=seed, options={"shifting": shifting, **overrides},
                               packing=PackingParameters(energy_tolerance=1e-4, max_iterations=2000)
                               if start == "packed" else None)]
                  + ([] if polygon is None else [Analytic("exact", square - shape, exact)]))
    model = scene.build().model
    model.exact = exact
    return model
