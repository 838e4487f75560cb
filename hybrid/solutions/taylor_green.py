"""The decaying Taylor-Green vortex, an exact Navier-Stokes solution (any ``nu``).

On a periodic square of side ``period`` P (k = 2 pi / P), centred at (x0, y0):
``u = U sin(k x) cos(k y) F``, ``v = -U cos(k x) sin(k y) F``,
``p = p0 + rho0 U^2 / 4 (cos 2kx + cos 2ky) F^2``, ``F = exp(-2 nu k^2 t)``, ``nu = U P / Re``.
On [0, 1]^2 this is ``F = exp(-8 pi^2 t / Re)``; the paper's square [0, 2 pi L]^2 is
``period = 2 pi L`` (:meth:`TaylorGreenSolution.from_length_scale`).
With gravity ``(gx, gy)`` the hydrostatic part ``rho0 (gx x + gy y)`` is added to p.
"""
from __future__ import annotations

import math

import numpy as np

from hybrid.protocol import FieldSample

__all__ = ["TaylorGreenSolution"]


class TaylorGreenSolution:
    """Exact decaying Taylor-Green vortex (implements ``ExternalSolution``)."""

    def __init__(self, velocity: float = 1.0, period: float = 1.0, nu: float = 0.01,
                 rho0: float = 1.0, x0: float = 0.0, y0: float = 0.0,
                 background_pressure: float = 0.0,
                 gravity: tuple[float, float] = (0.0, 0.0)) -> None:
        if not period > 0:
            raise ValueError(f"period={period} must be > 0")
        if not (math.isfinite(nu) and nu >= 0):
            raise ValueError(f"nu={nu} must be finite and >= 0")
        if not rho0 > 0:
            raise ValueError(f"rho0={rho0} must be > 0")
        self.velocity_scale = float(velocity)
        self.period = float(period)
        self.nu = float(nu)
        self.rho0 = float(rho0)
        self.x0 = float(x0)
        self.y0 = float(y0)
        self.background_pressure = float(background_pressure)
        self.gravity = (float(gravity[0]), float(gravity[1]))

    @classmethod
    def from_length_scale(cls, length: float, velocity: float = 1.0, nu: float = 0.01,
                          rho0: float = 1.0, background_pressure: float = 0.0) -> "TaylorGreenSolution":
        """The paper's form on [0, 2 pi L]^2: u = U sin(x/L) cos(y/L) F."""
        return cls(velocity=velocity, period=2.0 * math.pi * length, nu=nu, rho0=rho0,
                   background_pressure=background_pressure)

    @property
    def wavenumber(self) -> float:
        return 2.0 * math.pi / self.period

    @property
    def decay_rate(self) -> float:
        """Velocity decay rate 2 nu k^2 (F = exp(-decay_rate t))."""
        return 2.0 * self.nu * self.wavenumber ** 2

    def decay(self, t: float) -> float:
        """F(t) = exp(-2 nu k^2 t)."""
        return math.exp(-self.decay_rate * t)

    def amplitude(self, t: float) -> float:
        """U F(t): the maximum speed at time t."""
        return self.velocity_scale * self.decay(t)

    def velocity(self, x: np.ndarray, y: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        k = self.wavenumber
        kx = k * (np.asarray(x, dtype=np.float64) - self.x0)
        ky = k * (np.asarray(y, dtype=np.float64) - self.y0)
        amplitude = self.amplitude(t)
        return amplitude * np.sin(kx) * np.cos(ky), -amplitude * np.cos(kx) * np.sin(ky)

    def pressure(self, x: np.ndarray, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        k = self.wavenumber
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        kx = k * (x - self.x0)
        ky = k * (y - self.y0)
        amplitude = self.amplitude(t)
        hydrostatic = self.rho0 * (self.gravity[0] * x + self.gravity[1] * y)
        return (self.background_pressure + hydrostatic
                + 0.25 * self.rho0 * amplitude ** 2 * (np.cos(2.0 * kx) + np.cos(2.0 * ky)))

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        u, v = self.velocity(x, y, t)
        return FieldSample(p=self.pressure(x, y, t), u=u, v=v)

    def speed(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        s = self.sample(x, y, t)
        return np.hypot(s.u, s.v)
