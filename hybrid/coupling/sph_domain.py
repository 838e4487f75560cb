"""Another SPH domain as an external solution (method.md section 2, item 5).

:class:`SPHDomainSolution` samples p, u, v of a donor :class:`~hybrid.sph.model.SPHModel`
at arbitrary points by first-order MLS with the donor's kernel and smoothing length
(:func:`hybrid.coupling.mls.mls_interpolate`). Only the donor's FLUID particles are donors:
its ghosts carry values that came from the receiving domain, and reading them back would
close a loop with no solver in it; its wall and frozen particles carry no flow.

Time levels. :meth:`SPHDomainSolution.capture` stores the donor's positions, volumes
``m / rho`` and fields at the donor's current time, with the cell list of that level (built
once per capture, reused by every sample). Two levels are kept, the oldest dropped; a
capture at the time of the newest level replaces it. ``sample(x, y, t)`` interpolates
linearly in time between the two levels: each level is sampled at the same points and the
results are combined with weights ``(t1 - t) / (t1 - t0)`` and ``(t - t0) / (t1 - t0)``, so a
field linear in space and in time is reproduced exactly. Outside ``[t0, t1]`` the value is
clamped to the nearer level (no extrapolation): a domain that advances past the donor's
newest level sees the donor frozen at that level. With one level the value is that level's.
With ``extrapolate=True`` a time past the newest level is instead extrapolated linearly from
the two levels (weights ``1 - theta, theta`` with ``theta = (t - t0) / (t1 - t0) > 1``), at
most one level spacing ahead (farther: held there); before the oldest level it still clamps.
That turns the lag of a domain reading a donor that has not advanced yet from first to
second order in time (see :mod:`hybrid.coupling.sph_sph`).

:meth:`SPHDomainSolution.export_levels` / :meth:`~SPHDomainSolution.import_levels` carry the
captured levels through a restart (the cell lists are rebuilt, identically).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from hybrid.coupling.mls import (DEFAULT_MIN_RCOND, MLSResult, mls_interpolate_sorted, shifted_values,
                                 sorted_donors)
from hybrid.protocol import FieldSample
from hybrid.sph.neighbours import CellList
from hybrid.sph.particles import ParticleKind

logger = logging.getLogger(__name__)

MAX_LEVELS = 2
MAX_REFIT_SHIFT = 0.5
MAX_HELD_FITS = 8
"""Fits held for reuse (a domain's bands times two levels, with room)."""


@dataclass(frozen=True)
class CapturedLevel:
    """The donor's FLUID particles at one time, with their cell list."""

    time: float
    x: np.ndarray
    y: np.ndarray
    volume: np.ndarray
    values: np.ndarray
    """(3, n): p, u, v."""
    cells: CellList
    volume_sorted: np.ndarray
    """``volume`` and ``values`` in the cell list's order, gathered once for every sample."""
    values_sorted: np.ndarray

    @property
    def n_donors(self) -> int:
        return int(self.x.shape[0])


class SPHDomainSolution:
    """An ``ExternalSolution`` reading a donor SPH domain (see the module docstring).

    ``capture_now`` stores the donor's current state at once. ``min_rcond`` is the MLS
    conditioning threshold below which the Shepard estimate is used. ``mls_order`` 2 fits
    quadratics where the donors allow it (:func:`hybrid.coupling.mls.mls_interpolate`).

    ``refit_shift`` (in units of the donor's h, range [0, 0.5]; 0: off): points asked of a
    level again, in the same number and each within ``refit_shift h`` of where the level's
    fit was made, get that fit's values moved by its gradient to their new place
    (:func:`hybrid.coupling.mls.shifted_values`) instead of a new fit. A band's ghosts ask at
    every RK stage and every sub-step and move by ``|u| dt`` in between, a few hundredths
    of h: one fit serves until the band's ghosts change (a crossing, a seeding, packing).
    The test is on positions alone, point by point, so a reused value always comes from a
    fit made within ``refit_shift h`` of it. Off, only the very same points reuse a level's
    values (an FV fringe asked twice). The fits held are dropped at every capture, so a run
    continued from a checkpoint (written between coupled steps, after the captures) refits
    exactly where the uninterrupted run did. The default of a coupled pair:
    :data:`hybrid.coupling.sph_sph.DEFAULT_REFIT_SHIFT`.
    """

    def __init__(self, model, *, capture_now: bool = True,
                 min_rcond: float = DEFAULT_MIN_RCOND, extrapolate: bool = False,
                 mls_order: int = 1, refit_shift: float = 0.0) -> None:
        params = getattr(model, "params", None)
        if params is None or not hasattr(model, "particles"):
            raise ValueError(f"model must be an SPHModel, got {type(model).__name__}")
        if not 0 <= min_rcond < 1:
            raise ValueError(f"min_rcond={min_rcond} must be in [0, 1)")
        if mls_order not in (1, 2):
            raise ValueError(f"mls_order={mls_order!r} must be 1 or 2")
        if not 0.0 <= refit_shift <= MAX_REFIT_SHIFT:
            raise ValueError(f"refit_shift={refit_shift!r} must be in [0, {MAX_REFIT_SHIFT}]")
        self.mls_order = int(mls_order)
        self.refit_shift = float(refit_shift)
        self._fits: list[tuple[CapturedLevel, np.ndarray, np.ndarray, MLSResult]] = []
        self.fits = 0
        self.fit_reuses = 0
        self.model = model
        self.min_rcond = float(min_rcond)
        self.extrapolate = bool(extrapolate)
        self.levels: list[CapturedLevel] = []
        self.samples = 0
        self.shepard_points = 0
        if capture_now:
            self.capture()

    # -- time levels ---------------------------------------------------------------------
    def capture(self) -> CapturedLevel:
        """Store the donor's FLUID particles at its current time as the newest level."""
        model = self.model
        pa = model.particles
        fluid = np.flatnonzero(pa.kind == ParticleKind.FLUID)
        if fluid.size == 0:
            raise ValueError("the donor domain has no FLUID particle to sample")
        x = pa.x[fluid].copy()
        y = pa.y[fluid].copy()
        volume = pa.m[fluid] / pa.rho[fluid]
        values = np.vstack([pa.p[fluid], pa.u[fluid], pa.v[fluid]])
        level = self._make_level(float(model.time), x, y, volume, values)
        self._push(level)
        return level

    def _make_level(self, time: float, x: np.ndarray, y: np.ndarray, volume: np.ndarray,
                    values: np.ndarray) -> CapturedLevel:
        params = self.model.params
        cells = CellList.build(x, y, params.radius, params.box)
        return CapturedLevel(time, x, y, volume, values, cells, *sorted_donors(cells, volume, values))

    def _push(self, level: CapturedLevel) -> None:
        self._fits.clear()
        if self.levels and self.levels[-1].time == level.time:
            self.levels[-1] = level
        else:
            if self.levels and level.time < self.levels[-1].time:
                raise ValueError(f"capture at t={level.time} is older than the newest level "
                                 f"t={self.levels[-1].time}; levels must advance in time")
            self.levels.append(level)
            del self.levels[:-MAX_LEVELS]

    def export_levels(self) -> dict[str, np.ndarray]:
        """Arrays of every captured level (``level<k>.time|x|y|volume|values``, oldest first)."""
        out: dict[str, np.ndarray] = {}
        for k, level in enumerate(self.levels):
            out[f"level{k}.time"] = np.array([level.time])
            for name in ("x", "y", "volume", "values"):
                out[f"level{k}.{name}"] = getattr(level, name).copy()
        return out

    def import_levels(self, arrays: dict[str, np.ndarray]) -> None:
        """Replace the levels by those :meth:`export_levels` gave."""
        levels = []
        k = 0
        while f"level{k}.time" in arrays:
            try:
                parts = [np.ascontiguousarray(arrays[f"level{k}.{name}"], dtype=np.float64)
                         for name in ("x", "y", "volume", "values")]
            except KeyError as missing:
                raise ValueError(f"import_levels: level {k} lacks {missing}") from None
            x, y, volume, values = parts
            if not (x.shape == y.shape == volume.shape and values.shape == (3, x.size)):
                raise ValueError(f"import_levels: level {k} arrays have inconsistent shapes")
            time = float(np.asarray(arrays[f"level{k}.time"]).ravel()[0])
            levels.append(self._make_level(time, x, y, volume, values))
            k += 1
        self.levels = []
        for level in levels:
            self._push(level)

    def clear(self) -> None:
        """Forget every level (e.g. after the donor's state was replaced)."""
        self.levels.clear()
        self._fits.clear()

    @property
    def times(self) -> tuple[float, ...]:
        return tuple(level.time for level in self.levels)

    # -- sampling --------------------------------------------------------------------------
    def weights(self, t: float) -> list[tuple[CapturedLevel, float]]:
        """The levels used at time t and their weights (clamped outside the levels)."""
        if not self.levels:
            raise ValueError("SPHDomainSolution has no captured level; call capture() first")
        if not np.isfinite(t):
            raise ValueError(f"t={t} must be finite")
        newest = self.levels[-1]
        if len(self.levels) == 1 or (t >= newest.time and not self.extrapolate):
            return [(newest, 1.0)]
        oldest = self.levels[0]
        if t <= oldest.time:
            return [(oldest, 1.0)]
        if t == newest.time:
            return [(newest, 1.0)]
        theta = min((t - oldest.time) / (newest.time - oldest.time), 2.0)
        return [(oldest, 1.0 - theta), (newest, theta)]

    def _sample_level(self, level: CapturedLevel, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        # a held fit of this level made at these points, or (refit_shift > 0) near them: a
        # band's ghosts between RK stages, an FV fringe asked again (the corrector of one
        # coupled step and the predictor of the next both read the newest level)
        reach = self.refit_shift * self.model.params.h
        for held_level, x0, y0, fit in self._fits:
            if held_level is level and x0.shape == x.shape:
                shift_x = x - x0
                shift_y = y - y0
                if np.max(np.abs(shift_x)) <= reach and np.max(np.abs(shift_y)) <= reach:
                    self.fit_reuses += 1
                    if fit.gradient is None:
                        return fit.values
                    return shifted_values(fit.values, fit.gradient, shift_x, shift_y)
        fit = self._interpolate_level(level, x, y, with_gradient=self.refit_shift > 0.0)
        self._fits.append((level, x.copy(), y.copy(), fit))
        del self._fits[:-MAX_HELD_FITS]
        return fit.values

    def _interpolate_level(self, level: CapturedLevel, x: np.ndarray, y: np.ndarray,
                           with_gradient: bool = False) -> MLSResult:
        params = self.model.params
        self.fits += 1
        result = mls_interpolate_sorted(level.cells, x, y, level.volume_sorted, level.values_sorted,
                                        params.h, params.kernel_id, self.min_rcond,
                                        order=self.mls_order, with_gradient=with_gradient)
        if result.empty_count:
            missing = np.flatnonzero(np.isnan(result.values[0]))
            i = int(missing[0])
            raise ValueError(
                f"{result.empty_count} sample point(s) have no FLUID donor of the domain within "
                f"its kernel radius {params.radius:.6g} at t={level.time:.6g} (first: ({x[i]:.6g}, "
                f"{y[i]:.6g})); the band must lie inside the donor's fluid")
        self.shepard_points += result.shepard_count
        return result

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        """p, u, v at points (x, y) at time t (linear in time between the two levels)."""
        x = np.ascontiguousarray(np.atleast_1d(x), dtype=np.float64)
        y = np.ascontiguousarray(np.atleast_1d(y), dtype=np.float64)
        if x.shape != y.shape or x.ndim != 1:
            raise ValueError(f"x and y must be 1-D arrays of equal length, got {x.shape} and {y.shape}")
        if x.size == 0:
            empty = np.empty(0)
            return FieldSample(empty, empty.copy(), empty.copy())
        total = None
        for level, weight in self.weights(float(t)):
            values = self._sample_level(level, x, y)
            total = weight * values if total is None else total + weight * values
        self.samples += 1
        return FieldSample(total[0].copy(), total[1].copy(), total[2].copy())
