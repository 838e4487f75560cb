"""Phase and damping errors of a standing-wave history against the reference
(:mod:`hybrid.solutions.standing_wave`)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.solutions.standing_wave import standing_wave_history

__all__ = ["oscillation_errors", "period_error_sensitivity"]


def period_error_sensitivity(
    re: float,
    t_end: float = 10.0,
    depth: float = 0.5,
    wavelength: float = 1.0,
    gravity: float = 1.0,
    amplitude: float = 0.01,
    samples: int = 4001,
    relative_change: float = 1e-4,
) -> float:
    """The E_k error one percent of period error costs: the relative L2 difference (in %)
    over 0 <= t <= t_end between the reference history E_k(t)/E_k(0) and the same history
    with its period lengthened by ``relative_change``, divided by that change in percent.

    A history whose only fault is a period error d (in %) has an error of about this figure
    times d while the drift stays small, so an error target e asks for a period within
    e / sensitivity. The time stretch ``t / (1 + d)`` also slows the viscous decay by d; its
    share is the decay rate over the phase rate 2 omega, small at Re = 1500."""
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end={t_end!r} must be a finite number > 0")
    if not (0 < relative_change <= 1e-2):
        raise ValueError(f"relative_change={relative_change!r} must be in (0, 1e-2]")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 101:
        raise ValueError(f"samples={samples!r} must be an integer >= 101")
    times = np.linspace(0.0, float(t_end), samples)
    keywords = dict(depth=depth, wavelength=wavelength, gravity=gravity, amplitude=amplitude)
    reference = standing_wave_history(re, times, **keywords).kinetic_energy_normalised
    stretched = standing_wave_history(re, times / (1.0 + relative_change), **keywords).kinetic_energy_normalised
    error = 100.0 * np.sqrt(np.sum((stretched - reference) ** 2) / np.sum(reference ** 2))
    return float(error / (100.0 * relative_change))


def _refined_extrema(times: np.ndarray, values: np.ndarray, minima: bool) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the interior local extrema, each refined by the parabola through
    the sample and its two neighbours (any spacing)."""
    sign = -1.0 if minima else 1.0
    v = sign * values
    k = np.flatnonzero((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:])) + 1
    t0, t1, t2 = times[k - 1], times[k], times[k + 1]
    v0, v1, v2 = values[k - 1], values[k], values[k + 1]
    a, b = t1 - t0, t1 - t2
    numerator = a * a * (v1 - v2) - b * b * (v1 - v0)
    denominator = a * (v1 - v2) - b * (v1 - v0)
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(denominator != 0.0, 0.5 * numerator / denominator, 0.0)
    vertex_t = t1 - shift
    # the parabola's value at its vertex, from the Lagrange form on the three samples
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex_v = (v0 * (vertex_t - t1) * (vertex_t - t2) / ((t0 - t1) * (t0 - t2))
                    + v1 * (vertex_t - t0) * (vertex_t - t2) / ((t1 - t0) * (t1 - t2))
                    + v2 * (vertex_t - t0) * (vertex_t - t1) / ((t2 - t0) * (t2 - t1)))
    return vertex_t, vertex_v


def oscillation_errors(times: Any, values: Any, reference: Any) -> dict[str, float]:
    """Phase and damping parts of an E_k/E_k(0) history's error against the reference on the
    same times: ``period_error_percent`` from straight-line fits of the times of the minima
    (E_k oscillates at twice the wave frequency; three or more needed),
    ``envelope_error_percent`` from the last maximum both have. Extrema are refined by a
    parabola through three samples, so the period is resolved well below the sampling
    interval."""
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    reference = np.asarray(reference, dtype=float)
    if not (times.shape == values.shape == reference.shape and times.ndim == 1):
        raise ValueError(f"times, values and reference must be 1-D of one length, got shapes "
                         f"{times.shape}, {values.shape}, {reference.shape}")
    out: dict[str, float] = {}
    sim_min, _ = _refined_extrema(times, values, True)
    ref_min, _ = _refined_extrema(times, reference, True)
    count = min(sim_min.size, ref_min.size)
    if count >= 3:
        sim_period = np.polyfit(np.arange(count), sim_min[:count], 1)[0]
        ref_period = np.polyfit(np.arange(count), ref_min[:count], 1)[0]
        out["period_error_percent"] = float(100.0 * (sim_period / ref_period - 1.0))
    _, sim_max = _refined_extrema(times, values, False)
    _, ref_max = _refined_extrema(times, reference, False)
    count = min(sim_max.size, ref_max.size)
    if count >= 1:
        out["envelope_error_percent"] = float(100.0 * (sim_max[count - 1] / ref_max[count - 1] - 1.0))
    return out
