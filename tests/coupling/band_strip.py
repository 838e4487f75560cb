"""A fluid strip between two interface bands, periodic in y: the coupling tests' SPH domain."""
from __future__ import annotations

import numpy as np

from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def band_strip(dx: float, u_flow: float, speed: float, nu: float, source, **bands_options) -> tuple[SPHModel, InterfaceBands]:
    """Fluid over x in (0, 1) at rest density moving at ``u_flow``, between a band at x = 0
    and one at x = 1 (five spacings deep, fed by ``source``, no filling), periodic in y."""
    xs = -0.5 + (np.arange(int(round(2.0 / dx))) + 0.5) * dx
    ys = (np.arange(int(round(1.0 / dx))) + 0.5) * dx
    x, y = (a.ravel() for a in np.meshgrid(xs, ys))
    params = SPHParameters(dx=dx, c0=10 * speed, velocity_scale=speed, nu=nu,
                           box=Box(None, None, 0.0, 1.0, periodic_y=True))
    particles = Particles.from_arrays(x=x, y=y, u=np.full(x.size, u_flow), v=np.zeros(x.size),
                                      rho=np.ones(x.size), p=np.zeros(x.size),
                                      m=np.full(x.size, dx * dx), kind=int(ParticleKind.FLUID))
    model = SPHModel(particles, params)
    left = Interface(Boundary([(0.0, 0.0), (0.0, 1.0)]), source, 5 * dx, manage_filling=False)
    right = Interface(Boundary([(1.0, 1.0), (1.0, 0.0)]), source, 5 * dx, manage_filling=False)
    return model, InterfaceBands(model, [left, right], **bands_options)
