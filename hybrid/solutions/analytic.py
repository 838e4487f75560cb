"""Analytic fields in the :class:`~hybrid.protocol.ExternalSolution` protocol.

* :class:`AnalyticSolution` wraps any callable ``f(x, y, t) -> (p, u, v)`` and checks what
  goes in and what comes out, so a bad formula fails where it is sampled rather than deep
  inside an interface update.
* :class:`LinearField` is the field ``q(x, y) = q0 + grad_q . (x - x0, y - y0)`` for p, u
  and v: every first-order consistent interpolation (MLS, bilinear) must reproduce it to
  round-off, which is what the interpolation tests check.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hybrid.protocol import FieldSample

__all__ = ["AnalyticSolution", "LinearField", "as_sample_points"]

FieldFunction = Callable[[np.ndarray, np.ndarray, float], Sequence[Any]]


def as_sample_points(x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
    """Sample coordinates as two finite 1-D float arrays of equal length.

    Scalars and length-1 arrays broadcast against the other coordinate; arrays of more than
    one dimension, unequal lengths and non-finite values raise ``ValueError``.
    """
    x_arr = np.atleast_1d(np.asarray(x, dtype=float))
    y_arr = np.atleast_1d(np.asarray(y, dtype=float))
    for name, arr in (("x", x_arr), ("y", y_arr)):
        if arr.ndim != 1:
            raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    if x_arr.size != y_arr.size and 1 not in (x_arr.size, y_arr.size):
        raise ValueError(
            f"x and y must have equal lengths (or one of them length 1), got {x_arr.size} "
            f"and {y_arr.size}"
        )
    x_arr, y_arr = np.broadcast_arrays(x_arr, y_arr)
    for name, arr in (("x", x_arr), ("y", y_arr)):
        if not np.all(np.isfinite(arr)):
            bad = int(np.count_nonzero(~np.isfinite(arr)))
            raise ValueError(f"{name} must be finite, got {bad} non-finite value(s)")
    return np.array(x_arr, dtype=float), np.array(y_arr, dtype=float)


def _as_time(t: Any) -> float:
    try:
        t_value = float(t)
    except (TypeError, ValueError):
        raise ValueError(f"t must be a real scalar, got {t!r}") from None
    if not math.isfinite(t_value):
        raise ValueError(f"t must be finite, got {t_value}")
    return t_value


class AnalyticSolution:
    """An ``ExternalSolution`` defined by a callable ``f(x, y, t) -> (p, u, v)``.

    ``f`` receives 1-D float arrays ``x``, ``y`` of equal length ``n`` and a float ``t``; each
    of ``p``, ``u``, ``v`` it returns must be a scalar or an array of shape ``(n,)`` (a
    scalar is broadcast, so ``v = 0.0`` is fine). Pressure is total (hydrostatic included).
    """

    def __init__(self, function: FieldFunction, name: str | None = None) -> None:
        if not callable(function):
            raise ValueError(f"function must be callable f(x, y, t) -> (p, u, v), got {function!r}")
        self.function = function
        self.name = name if name is not None else getattr(function, "__name__", "analytic")

    def __repr__(self) -> str:
        return f"AnalyticSolution({self.name!r})"

    def sample(self, x: Any, y: Any, t: float) -> FieldSample:
        """p, u, v at the points (x, y) at time t, as float arrays of the points' length."""
        x_arr, y_arr = as_sample_points(x, y)
        t_value = _as_time(t)
        result = self.function(x_arr.copy(), y_arr.copy(), t_value)
        try:
            components = tuple(result)
        except TypeError:
            raise ValueError(
                f"{self.name} must return a (p, u, v) triple, got {type(result).__name__}"
            ) from None
        if len(components) != 3:
            raise ValueError(f"{self.name} must return (p, u, v), got {len(components)} values")
        n = x_arr.size
        arrays = []
        for label, value in zip(("p", "u", "v"), components):
            arr = np.asarray(value, dtype=float)
            if arr.ndim == 0:
                arr = np.full(n, float(arr))
            elif arr.shape != (n,):
                raise ValueError(
                    f"{self.name} returned {label} of shape {arr.shape}; expected a scalar or "
                    f"shape ({n},) for {n} sample points"
                )
            else:
                arr = arr.copy()
            if not np.all(np.isfinite(arr)):
                bad = int(np.count_nonzero(~np.isfinite(arr)))
                raise ValueError(
                    f"{self.name} returned {bad} non-finite {label} value(s) at t = {t_value}"
                )
            arrays.append(arr)
        return FieldSample(*arrays)


def _as_gradient(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a pair (d/dx, d/dy), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _as_finite(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number}")
    return number


class LinearField:
    """The steady linear field ``q = q0 + grad_q[0] (x - x0) + grad_q[1] (y - y0)``
    for each of p, u, v (``origin = (x0, y0)``)."""

    def __init__(
        self,
        p0: float = 0.0,
        grad_p: Sequence[float] = (0.0, 0.0),
        u0: float = 0.0,
        grad_u: Sequence[float] = (0.0, 0.0),
        v0: float = 0.0,
        grad_v: Sequence[float] = (0.0, 0.0),
        origin: Sequence[float] = (0.0, 0.0),
    ) -> None:
        self.p0 = _as_finite("p0", p0)
        self.u0 = _as_finite("u0", u0)
        self.v0 = _as_finite("v0", v0)
        self.grad_p = _as_gradient("grad_p", grad_p)
        self.grad_u = _as_gradient("grad_u", grad_u)
        self.grad_v = _as_gradient("grad_v", grad_v)
        self.origin = _as_gradient("origin", origin)

    def __repr__(self) -> str:
        return (
            f"LinearField(p0={self.p0}, grad_p={self.grad_p.tolist()}, u0={self.u0}, "
            f"grad_u={self.grad_u.tolist()}, v0={self.v0}, grad_v={self.grad_v.tolist()}, "
            f"origin={self.origin.tolist()})"
        )

    def sample(self, x: Any, y: Any, t: float) -> FieldSample:
        """p, u, v at the points (x, y); the field does not depend on t."""
        x_arr, y_arr = as_sample_points(x, y)
        _as_time(t)
        dx = x_arr - self.origin[0]
        dy = y_arr - self.origin[1]
        return FieldSample(
            self.p0 + self.grad_p[0] * dx + self.grad_p[1] * dy,
            self.u0 + self.grad_u[0] * dx + self.grad_u[1] * dy,
            self.v0 + self.grad_v[0] * dx + self.grad_v[1] * dy,
        )
