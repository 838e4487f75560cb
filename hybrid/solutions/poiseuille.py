"""Start-up plane Poiseuille flow: the exact solution.

A channel of width ``d`` between no-slip walls at ``y = y_wall`` and ``y = y_wall + d``, fluid
at rest at ``t = 0``, driven from then on by the uniform body force ``f = 8 nu U0 / d^2``
along x, so that the steady centreline speed is ``U0``. With ``s = (y - y_wall) / d`` and
``tau = nu t / d^2`` the velocity ``u(s, tau)`` solves ``u_t = nu u_yy + f``, ``u = 0`` on the
walls, ``u(s, 0) = 0``; ``v = 0`` and the pressure is uniform.

Two exact representations are summed, each where it converges fast:

* the Fourier series (long times)
  ``u / U0 = 4 s (1 - s) - sum_{n odd} 32 / (n pi)^3 sin(n pi s) exp(-(n pi)^2 tau)``
  (``32 / (n pi)^3`` are the sine coefficients of ``4 s (1 - s)``);
* the image series (short times). Writing ``u = f t - phi``, ``phi`` solves the heat
  equation from zero with ``phi = f t`` on both walls; for one wall the solution is
  ``f t 4 i2erfc(y / (2 sqrt(nu t)))`` and alternating images make both walls hold:
  ``u / U0 = 8 tau [1 - 4 sum_{m >= 0} (-1)^m (i2erfc((m + s) / (2 sqrt tau))
  + i2erfc((m + 1 - s) / (2 sqrt tau)))]``, with
  ``i2erfc(z) = [(1 + 2 z^2) erfc(z) - 2 z exp(-z^2) / sqrt(pi)] / 4``.

At ``t = 0`` the Fourier series converges only like ``n^-2`` (a tolerance of 1e-12 would
need ~10^5 terms); the image series is exactly zero there. The switch sits at
``tau = 0.02``, where each series needs fewer than ten terms for 1e-15.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.special import erfcx

from hybrid.solutions.analytic import as_sample_points
from hybrid.protocol import FieldSample

__all__ = [
    "PoiseuilleStartup",
    "poiseuille_fourier_series",
    "poiseuille_image_series",
]

_SWITCH_TAU = 0.02


def _i2erfc(z: np.ndarray) -> np.ndarray:
    """Second repeated integral of erfc, ``int_z^inf int_w^inf erfc``, for z >= 0.

    Written with the scaled ``erfcx(z) = exp(z^2) erfc(z)`` so that large z neither
    underflows to 0/0 nor loses the absolute accuracy the sum needs.
    """
    return 0.25 * np.exp(-z * z) * ((1.0 + 2.0 * z * z) * erfcx(z) - 2.0 * z / math.sqrt(math.pi))


def _fourier_term_count(tau: float, tolerance: float) -> int:
    """Smallest odd n_max such that the series tail after n_max is below ``tolerance``.

    Bound used: the terms beyond N are at most term(N) times the geometric sum of
    ``exp(-4 pi^2 tau N)`` (ratio of consecutive odd-index Gaussian factors).
    """
    n = 1
    while True:
        term = 32.0 / (n * math.pi) ** 3 * math.exp(-((n * math.pi) ** 2) * tau)
        ratio = math.exp(-4.0 * math.pi**2 * tau * n)
        if term / (1.0 - ratio) < tolerance:
            return n
        n += 2


def poiseuille_fourier_series(s: np.ndarray, tau: float, n_max: int) -> np.ndarray:
    """``u / U0`` from the Fourier series with the odd terms ``n <= n_max`` (any tau >= 0)."""
    s = np.asarray(s, dtype=float)
    if n_max < 1:
        raise ValueError(f"n_max must be >= 1, got {n_max}")
    u = 4.0 * s * (1.0 - s)
    # Blocks of terms keep the (points x terms) work array small for long sums.
    odd = np.arange(1, n_max + 1, 2, dtype=float)
    for start in range(0, odd.size, 4096):
        n_pi = odd[start:start + 4096] * math.pi
        coefficients = 32.0 / n_pi**3 * np.exp(-(n_pi**2) * tau)
        u = u - np.sin(np.multiply.outer(s, n_pi)) @ coefficients
    return u


def poiseuille_image_series(s: np.ndarray, tau: float, m_max: int) -> np.ndarray:
    """``u / U0`` from the image series with the images ``m <= m_max`` (tau >= 0)."""
    s = np.asarray(s, dtype=float)
    if tau == 0.0:
        return np.zeros_like(s)
    scale = 1.0 / (2.0 * math.sqrt(tau))
    total = np.zeros_like(s)
    for m in range(m_max + 1):
        total += (-1.0) ** m * (_i2erfc((m + s) * scale) + _i2erfc((m + 1.0 - s) * scale))
    return 8.0 * tau * (1.0 - 4.0 * total)


def _image_count(tau: float, tolerance: float) -> int:
    """Images needed: the first image left out lies ``m / (2 sqrt tau)`` widths away."""
    if tau == 0.0:
        return 0
    # i2erfc(z) < exp(-z^2) / (2 sqrt(pi) z^3); 32 tau times that must fall below tolerance.
    m = 1
    while True:
        z = m / (2.0 * math.sqrt(tau))
        if 32.0 * tau * math.exp(-z * z) / (2.0 * math.sqrt(math.pi) * z**3) < tolerance:
            return m
        m += 1


class PoiseuilleStartup:
    """Exact start-up Poiseuille flow, an ``ExternalSolution`` (``sample(x, y, t)``).

    Parameters: centreline speed ``U0`` of the steady state, channel width ``d``, kinematic
    viscosity ``nu``, the uniform pressure, the y of the lower wall, and the absolute
    tolerance (in units of U0) to which the series are summed.
    """

    def __init__(
        self,
        centreline_velocity: float = 1.0,
        width: float = 1.0,
        nu: float = 0.05,
        pressure: float = 0.0,
        wall_y: float = 0.0,
        tolerance: float = 1e-14,
    ) -> None:
        for name, value in (("centreline_velocity", centreline_velocity), ("width", width),
                            ("nu", nu)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        for name, value in (("pressure", pressure), ("wall_y", wall_y)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        if not (1e-16 <= tolerance <= 1e-3):
            raise ValueError(f"tolerance must lie in [1e-16, 1e-3], got {tolerance}")
        self.centreline_velocity = float(centreline_velocity)
        self.width = float(width)
        self.nu = float(nu)
        self.pressure = float(pressure)
        self.wall_y = float(wall_y)
        self.tolerance = float(tolerance)

    @classmethod
    def from_reynolds(cls, re: float, centreline_velocity: float = 1.0, width: float = 1.0,
                      **kwargs: Any) -> "PoiseuilleStartup":
        """The flow at ``Re = U0 d / nu``."""
        if not (math.isfinite(re) and re > 0.0):
            raise ValueError(f"re must be finite and > 0, got {re}")
        return cls(centreline_velocity, width, centreline_velocity * width / re, **kwargs)

    @property
    def reynolds(self) -> float:
        return self.centreline_velocity * self.width / self.nu

    @property
    def body_force(self) -> float:
        """The driving acceleration ``f = 8 nu U0 / d^2`` (along x)."""
        return 8.0 * self.nu * self.centreline_velocity / self.width**2

    def parameters(self) -> dict[str, float]:
        return {
            "centreline_velocity": self.centreline_velocity,
            "width": self.width,
            "nu": self.nu,
            "pressure": self.pressure,
            "wall_y": self.wall_y,
            "tolerance": self.tolerance,
        }

    def _wall_coordinate(self, y: np.ndarray) -> np.ndarray:
        s = (np.asarray(y, dtype=float) - self.wall_y) / self.width
        slack = 1e-12
        if s.size and (s.min() < -slack or s.max() > 1.0 + slack):
            raise ValueError(
                f"y must lie between the walls [{self.wall_y}, {self.wall_y + self.width}], "
                f"got values in [{np.min(y)}, {np.max(y)}]"
            )
        return np.clip(s, 0.0, 1.0)

    def velocity(self, y: Any, t: float) -> np.ndarray:
        """Streamwise velocity u(y, t) (same shape as y)."""
        t = float(t)
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"t must be finite and >= 0, got {t}")
        y_arr = np.asarray(y, dtype=float)
        s = self._wall_coordinate(y_arr)
        tau = self.nu * t / self.width**2
        if tau < _SWITCH_TAU:
            u = poiseuille_image_series(s, tau, _image_count(tau, self.tolerance))
        else:
            u = poiseuille_fourier_series(s, tau, _fourier_term_count(tau, self.tolerance))
        return self.centreline_velocity * u

    def steady_velocity(self, y: Any) -> np.ndarray:
        """The t -> infinity profile ``4 U0 s (1 - s)``."""
        s = self._wall_coordinate(np.asarray(y, dtype=float))
        return 4.0 * self.centreline_velocity * s * (1.0 - s)

    def sample(self, x: Any, y: Any, t: float) -> FieldSample:
        """p (uniform), u, v = 0 at the points (x, y) at time t.

        Points beyond a wall (a ghost particle pushed a fraction of a spacing into the
        wall layer at coarse resolution) take the wall's value, u = 0: the field continued
        as the no-slip wall. :meth:`velocity` itself still refuses them.
        """
        x_arr, y_arr = as_sample_points(x, y)
        y_arr = np.clip(y_arr, self.wall_y, self.wall_y + self.width)
        u = self.velocity(y_arr, t)
        return FieldSample(np.full(x_arr.size, self.pressure), u, np.zeros(x_arr.size))
