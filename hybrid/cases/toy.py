"""A small, fast model that implements the :class:`~hybrid.protocol.Model`
protocol: the ``toy`` case and the runner's tests use it, and it is the example to copy
when wrapping a new solver.

Two independent parts share a unit square:

* a grid of ``cells x cells`` cell-centred temperatures on the periodic square, diffused
  with the explicit 5-point scheme (forward Euler) from ``T = 1 + sin(k x) sin(k y)``,
  ``k = 2 pi / L``; the exact solution is ``T = 1 + sin(k x) sin(k y) exp(-2 k^2 alpha t)``;
* particles carried by the steady field ``u = U0``, ``v = A sin(k x)`` with the midpoint
  rule; particles are removed half a spacing past ``x = L`` and a new column enters at
  ``x = 0`` each time the flow has moved one spacing, so the particle count alternates
  between two values during a run.
  A particle released at ``(x0, y0)`` at time ``t0`` is at ``x = x0 + U0 (t - t0)``,
  ``y = y0 + A / (k U0) (cos(k x0) - cos(k x))`` (``y`` taken modulo ``L``).

``nan_at_step`` > 0 writes a NaN into one particle's age at that step: a failure to test
the instability check with.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput, Watched
from hybrid.timing import StageTimers


def _check_range(name: str, value: Any, low: float, high: float, integer: bool = False) -> None:
    if integer and (isinstance(value, bool) or not isinstance(value, (int, np.integer))):
        raise ValueError(f"{name} = {value!r} must be an integer in [{low}, {high}]")
    if not integer and (isinstance(value, bool) or not isinstance(value, (int, float))):
        raise ValueError(f"{name} = {value!r} must be a number in [{low}, {high}]")
    if not (low <= value <= high):  # also rejects NaN
        raise ValueError(f"{name} = {value!r} is outside the allowed range [{low}, {high}]")


class ToyModel:
    """Diffusing grid plus advected particles on the unit square (see module docstring)."""

    def __init__(self, cells: int = 16, particles_per_side: int = 8, diffusivity: float = 0.01,
                 wind: float = 1.0, swirl: float = 0.2, length: float = 1.0, cfl: float = 0.5,
                 fourier: float = 0.2, nan_at_step: int = 0) -> None:
        _check_range("cells", cells, 4, 4096, integer=True)
        _check_range("particles_per_side", particles_per_side, 1, 4096, integer=True)
        _check_range("diffusivity", diffusivity, 1e-12, 1e6)
        _check_range("wind", wind, 1e-12, 1e6)
        _check_range("swirl", swirl, 0.0, 1e6)
        _check_range("length", length, 1e-12, 1e12)
        _check_range("cfl", cfl, 1e-6, 1.0)
        _check_range("fourier", fourier, 1e-6, 0.25)
        _check_range("nan_at_step", nan_at_step, 0, 10**12, integer=True)
        self.cells = int(cells)
        self.particles_per_side = int(particles_per_side)
        self.diffusivity = float(diffusivity)
        self.wind = float(wind)
        self.swirl = float(swirl)
        self.length = float(length)
        self.cfl = float(cfl)
        self.fourier = float(fourier)
        self.nan_at_step = int(nan_at_step)
        self.wavenumber = 2.0 * math.pi / self.length
        self.cell_size = self.length / self.cells
        self.spacing = self.length / self.particles_per_side
        self.timers = StageTimers()
        self.time = 0.0
        self.step_count = 0

        centres = (np.arange(self.cells) + 0.5) * self.cell_size
        self.x_centres = centres
        self.y_centres = centres.copy()
        xx, yy = np.meshgrid(self.x_centres, self.y_centres)
        self._mode = np.sin(self.wavenumber * xx) * np.sin(self.wavenumber * yy)
        self.temperature = 1.0 + self._mode

        lattice = (np.arange(self.particles_per_side) + 0.5) * self.spacing
        px, py = np.meshgrid(lattice, lattice)
        self.x = px.ravel().copy()
        self.y = py.ravel().copy()
        self.x0 = self.x.copy()
        self.y0 = self.y.copy()
        self.release_time = np.zeros(self.x.size)
        self.ids = np.arange(self.x.size, dtype=np.int64)
        self.next_id = np.int64(self.x.size)
        # Distance the flow moved since the last column entered, in [0, spacing).
        self.inflow_distance = 0.5 * self.spacing

    # ---- Model protocol ------------------------------------------------------------------
    def parameters(self) -> dict[str, Any]:
        return {"model": "toy", "cells": self.cells,
                "particles_per_side": self.particles_per_side,
                "diffusivity": self.diffusivity, "wind": self.wind, "swirl": self.swirl,
                "length": self.length, "cfl": self.cfl, "fourier": self.fourier,
                "nan_at_step": self.nan_at_step}

    def max_speed(self) -> float:
        return math.hypot(self.wind, self.swirl)

    def stable_dt(self) -> float:
        advective = self.cfl * self.spacing / self.max_speed()
        diffusive = self.fourier * self.cell_size ** 2 / self.diffusivity
        return min(advective, diffusive)

    def _velocity(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.full_like(x, self.wind), self.swirl * np.sin(self.wavenumber * x)

    def step(self, dt: float) -> None:
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt = {dt!r} is outside the allowed range (0, inf)")
        with self.timers.stage("diffusion"):
            t = self.temperature
            laplacian = (np.roll(t, 1, 0) + np.roll(t, -1, 0) + np.roll(t, 1, 1)
                         + np.roll(t, -1, 1) - 4.0 * t) / self.cell_size ** 2
            self.temperature = t + self.diffusivity * dt * laplacian
        with self.timers.stage("advection"):
            u, v = self._velocity(self.x)
            u_mid, v_mid = self._velocity(self.x + 0.5 * dt * u)
            self.x = self.x + dt * u_mid
            self.y = np.mod(self.y + dt * v_mid, self.length)
        with self.timers.stage("inflow_outflow"):
            self._remove_and_inject(dt)
        self.time += dt
        self.step_count += 1
        if self.nan_at_step and self.step_count == self.nan_at_step and self.x.size:
            self.release_time[self.x.size // 2] = math.nan

    def _remove_and_inject(self, dt: float) -> None:
        inside = self.x < self.length + 0.5 * self.spacing
        if not inside.all():
            self.x, self.y = self.x[inside], self.y[inside]
            self.x0, self.y0 = self.x0[inside], self.y0[inside]
            self.release_time, self.ids = self.release_time[inside], self.ids[inside]
        self.inflow_distance += self.wind * dt
        while self.inflow_distance >= self.spacing:
            self.inflow_distance -= self.spacing
            # The column entered when the flow had moved inflow_distance less than now.
            entry_time = self.time + dt - self.inflow_distance / self.wind
            count = self.particles_per_side
            y_new = (np.arange(count) + 0.5) * self.spacing
            x_entry = np.zeros(count)
            x_now = x_entry + self.inflow_distance
            y_now = np.mod(y_new + self._swirl_drift(x_entry, x_now), self.length)
            self.x = np.concatenate([self.x, x_now])
            self.y = np.concatenate([self.y, y_now])
            self.x0 = np.concatenate([self.x0, x_entry])
            self.y0 = np.concatenate([self.y0, y_new])
            self.release_time = np.concatenate([self.release_time, np.full(count, entry_time)])
            self.ids = np.concatenate(
                [self.ids, np.arange(self.next_id, self.next_id + count, dtype=np.int64)])
            self.next_id = np.int64(self.next_id + count)

    def _swirl_drift(self, x_start: np.ndarray, x_end: np.ndarray) -> np.ndarray:
        k = self.wavenumber
        return self.swirl / (k * self.wind) * (np.cos(k * x_start) - np.cos(k * x_end))

    def mode_amplitude(self) -> float:
        """Projection of ``T - 1`` on the initial mode (1 at t = 0)."""
        return float(np.sum((self.temperature - 1.0) * self._mode) / np.sum(self._mode ** 2))

    def diagnostics(self) -> dict[str, float]:
        ages = self.time - self.release_time
        return {"heat": float(np.sum(self.temperature) * self.cell_size ** 2),
                "mode_amplitude": self.mode_amplitude(),
                "particle_count": float(self.x.size),
                "max_speed": self.max_speed(),
                "mean_age": float(np.mean(ages)) if ages.size else 0.0}

    def watch(self) -> dict[str, Watched]:
        """The temperature within [0, 2], the range of its initial field, which the explicit
        scheme keeps at Fourier numbers up to 1/4 (discrete maximum principle)."""
        j, i = np.unravel_index(int(np.argmax(np.abs(self.temperature - 1.0))), self.temperature.shape)
        return {"temperature": Watched(float(self.temperature[j, i]), 0.0, 2.0,
                                       "the initial range, kept by the maximum principle",
                                       f"cell (row {j}, column {i})",
                                       (float(self.x_centres[i]), float(self.y_centres[j])))}

    def state_arrays(self) -> dict[str, np.ndarray]:
        return {"temperature": self.temperature, "x": self.x, "y": self.y, "x0": self.x0,
                "y0": self.y0, "release_time": self.release_time, "ids": self.ids,
                "next_id": np.asarray(self.next_id),
                "inflow_distance": np.asarray(self.inflow_distance)}

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        expected = set(self.state_arrays())
        if set(arrays) != expected:
            raise ValueError(f"state arrays {sorted(arrays)} do not match the toy model's "
                             f"{sorted(expected)}")
        if np.shape(arrays["temperature"]) != (self.cells, self.cells):
            raise ValueError(f"temperature shape {np.shape(arrays['temperature'])} does not "
                             f"match cells = {self.cells}")
        self.temperature = np.array(arrays["temperature"], dtype=np.float64)
        for name in ("x", "y", "x0", "y0", "release_time"):
            setattr(self, name, np.array(arrays[name], dtype=np.float64))
        self.ids = np.array(arrays["ids"], dtype=np.int64)
        self.next_id = np.int64(arrays["next_id"])
        self.inflow_distance = float(arrays["inflow_distance"])
        self.time = float(time)
        self.step_count = int(step_count)

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        return {
            "particles": ParticleOutput(self.x, self.y, {
                "id": self.ids, "age": self.time - self.release_time,
                "temperature": self.sample_temperature(self.x, self.y)}),
            "grid": GridOutput(self.x_centres, self.y_centres,
                               {"temperature": self.temperature}),
        }

    # ---- exact solutions ---------------------------------------------------------------------
    def exact_temperature(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        k = self.wavenumber
        return 1.0 + np.sin(k * x) * np.sin(k * y) * math.exp(-2.0 * k * k * self.diffusivity * t)

    def exact_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Exact positions of the current particles at the current time."""
        x = self.x0 + self.wind * (self.time - self.release_time)
        y = np.mod(self.y0 + self._swirl_drift(self.x0, x), self.length)
        return x, y

    def sample_temperature(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear, periodic interpolation of the grid temperature at points."""
        h = self.cell_size
        fx = np.mod(np.asarray(x) / h - 0.5, self.cells)
        fy = np.mod(np.asarray(y) / h - 0.5, self.cells)
        fx = np.where(np.isfinite(fx), fx, 0.0)
        fy = np.where(np.isfinite(fy), fy, 0.0)
        i0 = np.floor(fx).astype(np.int64) % self.cells
        j0 = np.floor(fy).astype(np.int64) % self.cells
        wx, wy = fx - np.floor(fx), fy - np.floor(fy)
        i1, j1 = (i0 + 1) % self.cells, (j0 + 1) % self.cells
        t = self.temperature
        return ((1 - wx) * (1 - wy) * t[j0, i0] + wx * (1 - wy) * t[j0, i1]
                + (1 - wx) * wy * t[j1, i0] + wx * wy * t[j1, i1])
