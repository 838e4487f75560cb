"""The Taylor-Green builder as it was before the setup layer (commit 308f3ca), kept as the
reference its rebuild must reproduce (tests/setup/test_taylor_green_setup.py)."""

from __future__ import annotations

import math

import numpy as np

from hybrid.protocol import FieldSample
from hybrid.interfaces.packing import PackingParameters, pack_particles
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

PACKED_START_DISPLACEMENT = 0.3
"""Random lattice displacement (in dx) a packed start relaxes from."""


class TaylorGreenSolution:
    """Exact decaying Taylor-Green vortex (implements ``ExternalSolution``)."""

    def __init__(self, velocity: float = 1.0, period: float = 1.0, nu: float = 0.01,
                 rho0: float = 1.0, x0: float = 0.0, y0: float = 0.0,
                 background_pressure: float = 0.0) -> None:
        if not period > 0:
            raise ValueError(f"period={period} must be > 0")
        if not nu >= 0:
            raise ValueError(f"nu={nu} must be >= 0")
        if not rho0 > 0:
            raise ValueError(f"rho0={rho0} must be > 0")
        self.velocity = float(velocity)
        self.period = float(period)
        self.nu = float(nu)
        self.rho0 = float(rho0)
        self.x0 = float(x0)
        self.y0 = float(y0)
        self.background_pressure = float(background_pressure)

    @classmethod
    def from_length_scale(cls, length: float, velocity: float = 1.0, nu: float = 0.01,
                          rho0: float = 1.0) -> "TaylorGreenSolution":
        """The paper's form on [0, 2 pi L]^2: u = U sin(x/L) cos(y/L) F."""
        return cls(velocity=velocity, period=2.0 * math.pi * length, nu=nu, rho0=rho0)

    @property
    def wavenumber(self) -> float:
        return 2.0 * math.pi / self.period

    @property
    def decay_rate(self) -> float:
        """Velocity decay rate 2 nu k^2 (F = exp(-decay_rate t))."""
        return 2.0 * self.nu * self.wavenumber ** 2

    def amplitude(self, t: float) -> float:
        """U F(t): the maximum speed at time t."""
        return self.velocity * math.exp(-self.decay_rate * t)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        k = self.wavenumber
        kx = k * (np.asarray(x, dtype=np.float64) - self.x0)
        ky = k * (np.asarray(y, dtype=np.float64) - self.y0)
        amplitude = self.amplitude(t)
        u = amplitude * np.sin(kx) * np.cos(ky)
        v = -amplitude * np.cos(kx) * np.sin(ky)
        p = (self.background_pressure
             + 0.25 * self.rho0 * amplitude ** 2 * (np.cos(2.0 * kx) + np.cos(2.0 * ky)))
        return FieldSample(p=p, u=u, v=v)

    def speed(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        s = self.sample(x, y, t)
        return np.hypot(s.u, s.v)


def legacy_make_taylor_green(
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
    **overrides,
) -> SPHModel:
    """A periodic Taylor-Green SPH model with ``nx x nx`` particles on a lattice.

    ``start="packed"`` relaxes the particles first (a lattice displaced at random by 0.3 dx,
    then :func:`~hybrid.interfaces.packing.pack_particles` in the periodic box): the lattice
    is an unstable arrangement under the vortex's strain, and its break-up is the largest
    early error of a lattice start (relative L2 velocity error 3.5 % at t = 1.6 for
    nx = 64 over 2 pi, Re = 100, against 0.5 % from a packed start).

    ``c0 = mach_factor U``; the initial pressure is the exact one and the density follows
    from the state equation, masses ``m = rho dx^2`` (so V = dx^2 at t = 0).
    ``perturbation`` displaces the lattice randomly by up to that fraction of dx;
    ``background_pressure`` is added to the exact pressure (and so to the density).
    ``overrides`` go to :class:`SPHParameters` (e.g. ``cfl``, ``kernel``, ``delta``).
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
    dx = period / nx
    nu = velocity * period / re
    params = SPHParameters(
        dx=dx, c0=mach_factor * velocity, velocity_scale=velocity, nu=nu, shifting=shifting,
        box=Box(0.0, period, 0.0, period, periodic_x=True, periodic_y=True), **overrides,
    )
    exact = TaylorGreenSolution(velocity=velocity, period=period, nu=nu, rho0=params.rho0,
                                background_pressure=background_pressure)
    centres = (np.arange(nx) + 0.5) * dx
    x, y = np.meshgrid(centres, centres, indexing="xy")
    x = x.ravel()
    y = y.ravel()
    if start == "packed":
        perturbation = max(perturbation, PACKED_START_DISPLACEMENT)
    if perturbation > 0:
        rng = np.random.default_rng(seed)
        x = x + perturbation * dx * rng.uniform(-1, 1, x.shape)
        y = y + perturbation * dx * rng.uniform(-1, 1, y.shape)
    if start == "packed":
        params.box.wrap(x, y)
        pack_particles(x, y, np.ones(x.size, dtype=bool), dx, params.h, params.kernel, params.box,
                       PackingParameters(energy_tolerance=1e-4, max_iterations=2000))
    state = exact.sample(x, y, 0.0)
    rho = params.rho0 + state.p / params.c0 ** 2
    particles = Particles.from_arrays(x=x, y=y, u=state.u, v=state.v, rho=rho, p=state.p,
                                      m=rho * dx * dx, kind=int(ParticleKind.FLUID))
    model = SPHModel(particles, params)
    model.exact = exact
    return model
