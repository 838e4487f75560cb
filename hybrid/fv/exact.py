"""Exact solutions used to verify the finite-volume solver."""
from __future__ import annotations

import math

import numpy as np

from hybrid.protocol import FieldSample


class TaylorGreenField:
    """Decaying Taylor-Green vortex, an exact Navier-Stokes solution (any ``nu``):

    ``u = U sin(kx) cos(ky) F``, ``v = -U cos(kx) sin(ky) F``,
    ``p = p0 + rho0 U^2 (cos 2kx + cos 2ky) F^2 / 4``, ``F = exp(-2 nu k^2 t)``.

    With gravity ``(gx, gy)`` the hydrostatic part ``rho0 (gx x + gy y)`` is added to p.
    Implements :class:`~hybrid.protocol.ExternalSolution`.
    """

    def __init__(self, nu: float, rho0: float = 1.0, amplitude: float = 1.0, wavenumber: float = 1.0,
                 p0: float = 0.0, gravity: tuple[float, float] = (0.0, 0.0)) -> None:
        if not (math.isfinite(nu) and nu >= 0.0):
            raise ValueError(f"nu = {nu} must be finite and >= 0")
        self.nu = float(nu)
        self.rho0 = float(rho0)
        self.amplitude = float(amplitude)
        self.k = float(wavenumber)
        self.p0 = float(p0)
        self.gravity = (float(gravity[0]), float(gravity[1]))

    def decay(self, t: float) -> float:
        return math.exp(-2.0 * self.nu * self.k**2 * t)

    def velocity(self, x: np.ndarray, y: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        f = self.amplitude * self.decay(t)
        kx, ky = self.k * np.asarray(x, dtype=float), self.k * np.asarray(y, dtype=float)
        return f * np.sin(kx) * np.cos(ky), -f * np.cos(kx) * np.sin(ky)

    def pressure(self, x: np.ndarray, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        f = self.amplitude * self.decay(t)
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        hydro = self.rho0 * (self.gravity[0] * x + self.gravity[1] * y)
        return self.p0 + hydro + 0.25 * self.rho0 * f * f * (np.cos(2 * self.k * x) + np.cos(2 * self.k * y))

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        u, v = self.velocity(x, y, t)
        return FieldSample(p=self.pressure(x, y, t), u=u, v=v)
