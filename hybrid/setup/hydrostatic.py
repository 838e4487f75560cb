"""The hydrostatic start of the weakly compressible SPH and the settling of still water.

``p = -rho0 g y`` (the incompressible column) is not at rest in the SPH equations: with
``rho = rho0 + p / c0^2`` the bulk accelerates by ``g (1 - rho0 / rho)`` and the rows
within a kernel radius of a free surface (the truncated kernel) by a good part of g, which
rings the column's acoustic mode. The rest state of the weakly compressible fluid is
``dp/dy = -rho g``, i.e. ``p = rho0 c0^2 (exp(-g (y - y_s) / c0^2) - 1)`` (``exact``); the
still tank built from it is then settled with its velocity damped, so the near-surface rows
relax to the discrete rest state (see :mod:`hybrid.cases.standing_wave` for the wave it
matters to).
"""
from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from hybrid.simulation.runner import SimulationUnstable
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.particles import ParticleKind, Particles


def hydrostatic_pressure(y: np.ndarray, rho0: float, gravity: float, c0: float,
                         kind: str = "exact") -> np.ndarray:
    """Hydrostatic pressure under a surface at ``y = 0`` with gravity ``g`` (> 0, downwards).

    ``"linear"``: ``-rho0 g y``. ``"exact"``: the weakly compressible rest state
    ``dp/dy = -rho g`` with ``rho = rho0 + p / c0^2``, i.e. ``rho0 c0^2 (exp(-g y / c0^2) - 1)``,
    which differs from the linear one by ``g |y| / (2 c0^2)`` (``1/200`` at the bottom for
    ``c0 = 10 sqrt(g H)``) and leaves the discrete bulk at rest (the linear one accelerates it
    by ``g (1 - rho0 / rho)``, about ``-g^2 |y| / c0^2``).
    """
    if kind == "linear":
        return -rho0 * gravity * np.asarray(y, float)
    if kind == "exact":
        return rho0 * c0 * c0 * np.expm1(-gravity * np.asarray(y, float) / (c0 * c0))
    raise ValueError(f"hydrostatic={kind!r} must be 'exact' or 'linear'")


def check_settling(model: SPHModel, fluid: np.ndarray, c0: float) -> None:
    """Stop a settling that blew up: a still tank has no particle near the sound speed."""
    pa = model.particles
    speed2 = pa.u[fluid] ** 2 + pa.v[fluid] ** 2
    worst = int(np.argmax(np.where(np.isfinite(speed2), speed2, np.inf)))
    speed = math.sqrt(speed2[worst]) if np.isfinite(speed2[worst]) else math.inf
    if speed < c0:
        return
    index = int(np.flatnonzero(fluid)[worst])
    raise SimulationUnstable(f"the still tank did not settle: a fluid particle moves at {speed:.3g}, "
                             f"above the sound speed c0 = {c0:.3g}", model.time, model.step_count,
                             array="u, v", index=(index,), value=speed,
                             position=(float(pa.x[index]), float(pa.y[index])),
                             location=f"fluid particle {index} of the settling tank")


def settle(model: SPHModel, settle_time: float, settle_damping: float) -> None:
    """Run a still tank for ``settle_time`` with the fluid velocity damped by
    ``exp(-settle_damping dt)`` after every step, then set it to rest."""
    c0 = model.params.c0
    while model.time < settle_time * (1 - 1e-12):
        dt = min(model.stable_dt(), settle_time - model.time)
        model.step(dt)
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        check_settling(model, fluid, c0)
        factor = math.exp(-settle_damping * dt)
        pa.u[fluid] *= factor
        pa.v[fluid] *= factor
    pa = model.particles
    pa.u[:] = 0.0
    pa.v[:] = 0.0


@functools.lru_cache(maxsize=8)
def settled_tank(points: tuple[bytes, ...], n_fluid: int, volume: float, surface: float,
                 gravity: float, parameters: tuple[tuple[str, Any], ...], settle_time: float,
                 settle_damping: float, kind: str = "exact") -> dict[str, np.ndarray]:
    """The still tank of fluid and wall particles at ``points`` (the bytes of x, y and the
    walls' free-slip flags; fluid first), started from the exact hydrostatic state under
    ``surface`` (``kind`` "exact" or "linear", :func:`hydrostatic_pressure`) and settled. Cached, so regions cut from one tank share it; the arrays
    returned are read-only."""
    x, y, free_slip = (np.frombuffer(b, dtype=d) for b, d in zip(points, (np.float64, np.float64, np.int8)))
    params = SPHParameters(**dict(parameters))
    rho0, c0 = params.rho0, params.c0
    n_wall = x.size - n_fluid
    pressure = hydrostatic_pressure(y - surface if surface else y, rho0, gravity, c0, kind)
    density = rho0 + pressure / (c0 * c0)
    particles = Particles.from_arrays(
        x=x.copy(), y=y.copy(), u=np.zeros(x.size), v=np.zeros(x.size),
        rho=density, p=pressure,
        # wall particles keep the volume m / rho0 in the SPH model
        m=np.concatenate([density[:n_fluid] * volume, np.full(n_wall, rho0 * volume)]),
        kind=np.concatenate([np.full(n_fluid, int(ParticleKind.FLUID), np.int8),
                             np.full(n_wall, int(ParticleKind.WALL), np.int8)]),
        free_slip=free_slip.copy())
    model = SPHModel(particles, params)
    settle(model, settle_time, settle_damping)
    arrays = model.particles.arrays()
    for values in arrays.values():
        values.setflags(write=False)
    return arrays
