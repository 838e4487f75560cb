"""Force on a body from a momentum balance over a control surface around it.

For the fluid between a body and a curve ``C`` around it (outward normal ``n``, pointing
away from the body), the momentum balance gives the force of the fluid on the body

``F = oint_C (sigma . n - rho u (u . n)) dS + int_V rho g dV - d/dt int_V rho u dV``,

``sigma = -p I + rho nu (grad u + grad u^T)``. The field is read from any
:class:`~hybrid.protocol.ExternalSolution` (an FV layout, an exact solution, an SPH
domain through :class:`~hybrid.coupling.sph_domain.SPHDomainSolution`'s MLS), so the
same curve checks the wall-particle force of an SPH body
(:meth:`hybrid.sph.model.SPHModel.wall_forces`) against an independent estimate. The
volume terms are the caller's (``volume_force``: gravity on the enclosed fluid minus its
momentum change; zero in a steady flow without body force).
"""
from __future__ import annotations

import math

import numpy as np

from hybrid.protocol import ExternalSolution


def control_surface_force(source: ExternalSolution, x: np.ndarray, y: np.ndarray, t: float,
                          rho: float, nu: float, step: float, closed: bool = True,
                          volume_force: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """``(Fx, Fy)`` on the body inside the polygon ``(x, y)`` (module docstring).

    Each segment contributes its midpoint value times its length (second order in the
    segment length); the velocity gradient is the central difference over ``step``. A
    ``closed`` polygon may run either way round (the normal is turned away from the
    enclosed area); an open one (a periodic body: the ends are images of each other, so
    the sides between them cancel) takes the normal to the right of its direction.
    """
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape or x.size < (3 if closed else 2):
        raise ValueError(f"x and y must be 1-D arrays of equal length >= {3 if closed else 2}, "
                         f"got {x.shape} and {y.shape}")
    for name, value in (("rho", rho), ("step", step)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} = {value} must be finite and > 0")
    if not (math.isfinite(nu) and nu >= 0.0):
        raise ValueError(f"nu = {nu} must be finite and >= 0")
    if closed:
        x_end, y_end = np.roll(x, -1), np.roll(y, -1)
    else:
        x, y, x_end, y_end = x[:-1], y[:-1], x[1:], y[1:]
    tx, ty = x_end - x, y_end - y
    nx, ny = ty, -tx  # right of the direction, times the segment length
    if closed and np.sum(x * y_end - x_end * y) < 0.0:
        nx, ny = -nx, -ny
    xm, ym = 0.5 * (x + x_end), 0.5 * (y + y_end)
    count = xm.size
    offsets = ((0.0, 0.0), (step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step))
    sample = source.sample(np.concatenate([xm + ox for ox, _ in offsets]),
                           np.concatenate([ym + oy for _, oy in offsets]), t)
    u = np.asarray(sample.u, dtype=float).reshape(5, count)
    v = np.asarray(sample.v, dtype=float).reshape(5, count)
    p = np.asarray(sample.p, dtype=float).reshape(5, count)[0]
    dudx, dvdx = (u[1] - u[2]) / (2 * step), (v[1] - v[2]) / (2 * step)
    dudy, dvdy = (u[3] - u[4]) / (2 * step), (v[3] - v[4]) / (2 * step)
    mu = rho * nu
    sxx, syy, sxy = -p + 2 * mu * dudx, -p + 2 * mu * dvdy, mu * (dudy + dvdx)
    flux = rho * (u[0] * nx + v[0] * ny)
    fx = np.sum(sxx * nx + sxy * ny - flux * u[0]) + volume_force[0]
    fy = np.sum(sxy * nx + syy * ny - flux * v[0]) + volume_force[1]
    return float(fx), float(fy)
