"""Periods, maxima and phase-locked values of a sampled periodic signal (vortex shedding's
lift, drag and pressure difference), on arrays ``(t, signal)`` sampled at any increasing
times, robust to sample-to-sample noise of a few percent of the amplitude.

- Periods: the up-crossings of the mid-range level ``(max + min) / 2``, with hysteresis (a
  crossing counts only once the signal has been below ``level - hysteresis * half range``
  since the last one and rises above ``level + hysteresis * half range``; noise near the
  level cannot add crossings); the crossing time is the linear interpolation of the last
  sign change before the rise. The frequency is ``(N - 1) / (t_N - t_1)`` over the ``N``
  crossings: ``N - 1`` whole periods.
- Maxima and a value at a phase (half a period after the lift's maximum): from the
  least-squares Fourier series of a few harmonics of the shedding frequency through the
  samples, over one period or, as a phase average, over many. Every sample takes part, so the
  noise averages out, where the largest sample would be biased upwards by it (and the maximum
  of one period's fit, by its noise, less so); the harmonics cover the drag's double frequency
  and the lift's odd ones.
"""
from __future__ import annotations

import numpy as np

MIN_PERIODS = 2
"""Fewer whole periods than this give no frequency: the analysis raises."""
HARMONICS = 4
"""Harmonics of the shedding frequency in a period's fit."""
FINE = 512
"""Points per period at which a fit is searched for its maximum."""


def _checked(t: np.ndarray, signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    signal = np.asarray(signal, dtype=float)
    if t.ndim != 1 or t.shape != signal.shape:
        raise ValueError(f"t and signal must be 1-d arrays of one length (got {t.shape}, {signal.shape})")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(signal))):
        raise ValueError("t and signal must be finite")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise ValueError("t must increase strictly")
    return t, signal


def up_crossings(t: np.ndarray, signal: np.ndarray, hysteresis: float = 0.25) -> np.ndarray:
    """The times the signal rises through its mid-range level (module docstring);
    ``hysteresis`` in [0, 1) is the dead band as a fraction of the half range."""
    t, signal = _checked(t, signal)
    if not 0.0 <= hysteresis < 1.0:
        raise ValueError(f"hysteresis={hysteresis!r} must be in [0, 1)")
    if t.size < 2:
        return np.empty(0)
    low, high = float(signal.min()), float(signal.max())
    level, band = 0.5 * (low + high), 0.5 * hysteresis * (high - low)
    times: list[float] = []
    armed, last_below = False, -1
    for i, value in enumerate(signal):
        if value < level:
            last_below = i
        if value < level - band:
            armed = True
        elif armed and value > level + band and last_below >= 0:
            j = last_below  # signal[j] < level <= signal[j + 1]
            fraction = (level - signal[j]) / (signal[j + 1] - signal[j])
            times.append(float(t[j] + fraction * (t[j + 1] - t[j])))
            armed = False
    return np.array(times)


def frequency(t: np.ndarray, signal: np.ndarray, hysteresis: float = 0.25) -> tuple[float, np.ndarray]:
    """The frequency from the up-crossings and the crossing times (``len - 1`` whole
    periods); a ValueError if fewer than :data:`MIN_PERIODS` whole periods were sampled."""
    crossings = up_crossings(t, signal, hysteresis)
    periods = max(crossings.size - 1, 0)
    if periods < MIN_PERIODS:
        span = f"t in [{float(np.min(t)):.4g}, {float(np.max(t)):.4g}]" if np.size(t) else "no samples"
        raise ValueError(f"the signal holds {periods} whole period(s) ({span}); at least {MIN_PERIODS} "
                         "are needed for a frequency: sample longer or settle earlier")
    return periods / float(crossings[-1] - crossings[0]), crossings


def _design(phase: np.ndarray, harmonics: int) -> np.ndarray:
    columns = [np.ones_like(phase)]
    for k in range(1, harmonics + 1):
        columns += [np.cos(k * phase), np.sin(k * phase)]
    return np.stack(columns, axis=1)


def period_fit(t: np.ndarray, signal: np.ndarray, start: float, period: float,
               harmonics: int = HARMONICS, periods: int = 1) -> np.ndarray:
    """The coefficients ``(a0, a1, b1, a2, b2, ...)`` of the least-squares Fourier series of
    ``harmonics`` harmonics of ``1 / period`` through the samples in ``[start, start +
    periods * period)``, the phase measured from ``start`` (``periods`` > 1: the phase
    average over that many periods); a ValueError if fewer than ``2 (2 harmonics + 1)``
    samples lie there per period."""
    t, signal = _checked(t, signal)
    if not (isinstance(harmonics, int) and harmonics >= 1):
        raise ValueError(f"harmonics={harmonics!r} must be an integer >= 1")
    if not (isinstance(periods, int) and periods >= 1):
        raise ValueError(f"periods={periods!r} must be an integer >= 1")
    if not period > 0:
        raise ValueError(f"period={period!r} must be > 0")
    end = start + periods * period
    inside = (t >= start) & (t < end)
    needed = 2 * (2 * harmonics + 1) * periods
    if np.count_nonzero(inside) < needed:
        raise ValueError(f"{np.count_nonzero(inside)} samples in [{start:.4g}, {end:.4g}) ({periods} period(s)); "
                         f"a fit of {harmonics} harmonics needs {needed}: sample more often")
    phase = 2 * np.pi * (t[inside] - start) / period
    coefficients, *_ = np.linalg.lstsq(_design(phase, harmonics), signal[inside], rcond=None)
    return coefficients


def evaluate_fit(coefficients: np.ndarray, start: float, period: float, times: np.ndarray) -> np.ndarray:
    """The Fourier series of :func:`period_fit` at ``times``."""
    harmonics = (len(coefficients) - 1) // 2
    phase = 2 * np.pi * (np.asarray(times, dtype=float) - start) / period
    return _design(np.atleast_1d(phase), harmonics) @ coefficients


def value_at(t: np.ndarray, signal: np.ndarray, when: float, period: float, harmonics: int = HARMONICS) -> float:
    """The signal at ``when`` from its Fourier series fitted over the period centred there."""
    start = when - 0.5 * period
    return float(evaluate_fit(period_fit(t, signal, start, period, harmonics), start, period, [when])[0])


def period_peaks(t: np.ndarray, signal: np.ndarray, crossings: np.ndarray,
                 harmonics: int = HARMONICS) -> tuple[np.ndarray, np.ndarray]:
    """The times and values of the maximum of ``signal``'s Fourier series (:func:`period_fit`)
    in each whole period between consecutive ``crossings``."""
    crossings = np.asarray(crossings, dtype=float)
    times, values = [], []
    for start, end in zip(crossings[:-1], crossings[1:]):
        period = end - start
        grid = start + period * np.arange(FINE) / FINE
        fitted = evaluate_fit(period_fit(t, signal, start, period, harmonics), start, period, grid)
        top = int(np.argmax(fitted))
        times.append(float(grid[top]))
        values.append(float(fitted[top]))
    return np.array(times), np.array(values)


def window_summary(t: np.ndarray, signals: dict[str, np.ndarray], width: float) -> list[dict[str, float]]:
    """Each signal's range, mean and mean sample-to-sample change over the windows
    ``[k width, (k + 1) width)`` that hold at least two samples: how a signal that has not
    settled (a growing shedding, a growing fast oscillation) evolves, where the period
    analysis above needs a settled one. The mean change picks out oscillations near the
    sampling rate, which a window's range mixes with the slow signal."""
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"width={width!r} must be a finite number > 0")
    checked = {name: _checked(t, signal)[1] for name, signal in signals.items()}
    t = np.asarray(t, dtype=float)
    rows = []
    for k in range(int(np.floor(t[0] / width)), int(np.floor(t[-1] / width)) + 1) if t.size else ():
        inside = (t >= k * width) & (t < (k + 1) * width)
        if np.count_nonzero(inside) < 2:
            continue
        row = {"t0": k * width, "t1": (k + 1) * width, "samples": int(np.count_nonzero(inside))}
        for name, signal in checked.items():
            part = signal[inside]
            row.update({f"{name}_min": float(part.min()), f"{name}_max": float(part.max()),
                        f"{name}_mean": float(part.mean()), f"{name}_step": float(np.mean(np.abs(np.diff(part))))})
        rows.append(row)
    return rows
