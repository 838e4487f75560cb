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
momentum change; zero in a steady flow without body force). In an unsteady flow the
enclosed momentum is integrated over the volume (:func:`enclosed_momentum`) at each time of a
series and differentiated in time (:func:`unsteady_force`).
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


def annulus_points(centre: tuple[float, float], inner: float, outer: float, radial: int = 8,
                   angular: int = 256) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Midpoint quadrature of the ring ``inner < r < outer`` around ``centre``: points ``(x,
    y)`` and their areas ``r dr dtheta`` (summing to the ring's area exactly); the volume of
    a circular control surface around a circular body."""
    if not (0.0 <= inner < outer and math.isfinite(outer)):
        raise ValueError(f"need 0 <= inner ({inner}) < outer ({outer}), both finite")
    if radial < 1 or angular < 3:
        raise ValueError(f"radial = {radial} must be >= 1 and angular = {angular} >= 3")
    edges = np.linspace(inner, outer, radial + 1)
    r = 0.5 * (edges[1:] + edges[:-1])
    theta = (np.arange(angular) + 0.5) * (2.0 * np.pi / angular)
    rr, tt = np.meshgrid(r, theta, indexing="ij")
    area = (rr * np.diff(edges)[:, None] * (2.0 * np.pi / angular)).ravel()
    return centre[0] + (rr * np.cos(tt)).ravel(), centre[1] + (rr * np.sin(tt)).ravel(), area


def enclosed_momentum(source: ExternalSolution, x: np.ndarray, y: np.ndarray, area: np.ndarray,
                      t: float, rho: float) -> tuple[float, float]:
    """``int_V rho u dV`` by the quadrature ``(x, y, area)`` (:func:`annulus_points`), the
    field read from ``source``; its time derivative is the unsteady balance's volume term."""
    sample = source.sample(np.asarray(x, float), np.asarray(y, float), t)
    area = np.asarray(area, dtype=float)
    return (float(rho * np.sum(area * np.asarray(sample.u, float))),
            float(rho * np.sum(area * np.asarray(sample.v, float))))


def unsteady_force(times: np.ndarray, surface: np.ndarray, momentum: np.ndarray) -> np.ndarray:
    """The force on the body over a time series, ``F = S - dM/dt``: ``surface`` the surface
    integrals ``S`` of :func:`control_surface_force` (rows of (Fx, Fy), no volume term),
    ``momentum`` the enclosed momentum ``M`` (:func:`enclosed_momentum`) at the same
    ``times``, differentiated by second-order differences on the (possibly uneven) times."""
    times = np.asarray(times, dtype=float)
    surface, momentum = np.asarray(surface, dtype=float), np.asarray(momentum, dtype=float)
    if times.ndim != 1 or times.size < 3 or surface.shape != (times.size, 2) or momentum.shape != surface.shape:
        raise ValueError(f"need >= 3 times and (n, 2) surface and momentum, got {times.shape}, "
                         f"{surface.shape}, {momentum.shape}")
    if np.any(np.diff(times) <= 0.0):
        raise ValueError("times must increase strictly")
    return surface - np.gradient(momentum, times, axis=0, edge_order=2)
