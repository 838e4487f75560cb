"""Closed-form linear theory of the standing gravity wave: the dispersion relations (inviscid,
viscous deep-water and viscous finite-depth) and the potential-flow start
(see :mod:`hybrid.solutions.standing_wave` for the problem and the reference solution)."""
from __future__ import annotations

import cmath
import math
from typing import Any, Callable

import numpy as np

__all__ = [
    "deep_water_decay",
    "finite_depth_decay",
    "inviscid_frequency",
    "standing_wave_initial_velocity",
]


def _positive(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number > 0, got {value!r}") from None
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be finite and > 0, got {number}")
    return number


def _viscosity(re: float, wavelength: float, gravity: float) -> float:
    return wavelength * math.sqrt(gravity * wavelength) / re


def inviscid_frequency(depth: float = 0.5, wavelength: float = 1.0, gravity: float = 1.0) -> float:
    """``w0 = sqrt(g k tanh(k H))``, the inviscid standing-wave frequency."""
    depth = _positive("depth", depth)
    k = 2.0 * math.pi / _positive("wavelength", wavelength)
    return math.sqrt(_positive("gravity", gravity) * k * math.tanh(k * depth))


def _newton(function: Callable[[complex], tuple[complex, complex]], start: complex,
            what: str, max_iterations: int = 60) -> complex:
    n = start
    for _ in range(max_iterations):
        value, slope = function(n)
        step = value / slope
        n -= step
        if abs(step) <= 1e-15 * abs(n):
            return n
    raise RuntimeError(f"{what}: Newton did not converge from {start} (last iterate {n})")


def deep_water_decay(re: float, wavelength: float = 1.0, gravity: float = 1.0) -> complex:
    """Complex rate ``n`` (time factor ``exp(n t)``, ``Im n > 0``) of Lamb's deep-water mode.

    Solves ``(n + 2 nu k^2)^2 + g k = 4 nu^2 k^3 m``, ``m = sqrt(k^2 + n / nu)`` on the
    principal branch (``Re m > 0``), by Newton from the inviscid ``n = i sqrt(g k)``.
    Below Re ~ 10 the wave is overdamped and the root reached is real.
    """
    re = _positive("re", re)
    wavelength = _positive("wavelength", wavelength)
    gravity = _positive("gravity", gravity)
    k = 2.0 * math.pi / wavelength
    nu = _viscosity(re, wavelength, gravity)

    def residual(n: complex) -> tuple[complex, complex]:
        m = cmath.sqrt(k * k + n / nu)
        value = (n + 2 * nu * k * k) ** 2 + gravity * k - 4 * nu * nu * k**3 * m
        slope = 2 * (n + 2 * nu * k * k) - 2 * nu * k**3 / m
        return value, slope

    return _newton(residual, 1j * math.sqrt(gravity * k), f"deep_water_decay(re={re})")


def _coth_and_csch2(z: complex) -> tuple[complex, complex]:
    """coth z and 1 / sinh^2 z for Re z >= 0 without overflow."""
    decay = cmath.exp(-2.0 * z)
    return (1.0 + decay) / (1.0 - decay), 4.0 * decay / (1.0 - decay) ** 2


def finite_depth_decay(re: float, depth: float = 0.5, wavelength: float = 1.0,
                       gravity: float = 1.0) -> complex:
    """Complex rate ``n`` (``Im n > 0``) of the standing-wave mode at depth H, free-slip bottom.

    Solves ``(n + 2 nu k^2)^2 + g k tanh(kH) = 4 nu^2 k^3 m coth(mH) tanh(kH)`` (derived in
    the module docstring) by Newton from the inviscid ``n = i w0``.
    """
    re = _positive("re", re)
    depth = _positive("depth", depth)
    wavelength = _positive("wavelength", wavelength)
    gravity = _positive("gravity", gravity)
    k = 2.0 * math.pi / wavelength
    nu = _viscosity(re, wavelength, gravity)
    tanh_kh = math.tanh(k * depth)

    def residual(n: complex) -> tuple[complex, complex]:
        m = cmath.sqrt(k * k + n / nu)
        coth, csch2 = _coth_and_csch2(m * depth)
        value = ((n + 2 * nu * k * k) ** 2 + gravity * k * tanh_kh
                 - 4 * nu * nu * k**3 * tanh_kh * m * coth)
        d_m_coth_dm = coth - m * depth * csch2
        slope = 2 * (n + 2 * nu * k * k) - 2 * nu * k**3 * tanh_kh * d_m_coth_dm / m
        return value, slope

    start = 1j * inviscid_frequency(depth, wavelength, gravity)
    return _newton(residual, start, f"finite_depth_decay(re={re}, depth={depth})")


def _sinh_ratio(k: float, y: np.ndarray, depth: float) -> np.ndarray:
    """sinh(k (y + H)) / sinh(k H) for -H <= y <= 0, without overflow at large k H."""
    bottom = 1.0 - math.exp(-2.0 * k * depth)
    return np.exp(k * y) * (1.0 - np.exp(-2.0 * k * (y + depth))) / bottom


def _cosh_ratio(k: float, y: np.ndarray, depth: float) -> np.ndarray:
    """cosh(k (y + H)) / sinh(k H), as :func:`_sinh_ratio`."""
    bottom = 1.0 - math.exp(-2.0 * k * depth)
    return np.exp(k * y) * (1.0 + np.exp(-2.0 * k * (y + depth))) / bottom


def standing_wave_initial_velocity(
    x: Any,
    y: Any,
    depth: float = 0.5,
    wavelength: float = 1.0,
    gravity: float = 1.0,
    amplitude: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """The potential-flow start ``(u, v)`` of validation.md at points (x, y), y <= 0.

    ``u = -A w0 cosh(k (y + H)) sin(kx) / sinh(kH)``,
    ``v = A w0 sinh(k (y + H)) cos(kx) / sinh(kH)``; the pressure that goes with it is
    hydrostatic, ``-rho0 g y``. Shapes of x and y broadcast.
    """
    depth = _positive("depth", depth)
    wavelength = _positive("wavelength", wavelength)
    gravity = _positive("gravity", gravity)
    amplitude = _positive("amplitude", amplitude)
    x_arr, y_arr = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    k = 2.0 * math.pi / wavelength
    w0 = inviscid_frequency(depth, wavelength, gravity)
    u = -amplitude * w0 * _cosh_ratio(k, y_arr, depth) * np.sin(k * x_arr)
    v = amplitude * w0 * _sinh_ratio(k, y_arr, depth) * np.cos(k * x_arr)
    return u, v
