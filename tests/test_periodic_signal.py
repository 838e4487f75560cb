"""The shedding analysis (frequency, maxima, the value half a period after the lift's
maximum) on synthetic signals of known frequency and amplitude, sampled irregularly, with a
growing transient and sample noise."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.cases.cylinder_channel import shedding_coefficients, surface_coefficients
from hybrid.output.periodic_signal import frequency, period_peaks, up_crossings, value_at

F = 3.0  # the St = 0.3 of 2D-2 with D = 0.1, U = 1


def _times(end: float, step: float = 0.005, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(step * rng.uniform(0.5, 1.5, int(1.2 * end / step)))[:-1][: int(end / step)]


def _signals(t: np.ndarray, noise: float, seed: int = 2):
    rng = np.random.default_rng(seed)
    grow = 1.0 - np.exp(-t / 0.4)  # the amplitude's growth, settled after a few time units
    phase = 2 * np.pi * F * t
    cl = grow * 1.0 * np.sin(phase) + noise * rng.standard_normal(t.size)
    cd = 3.2 + grow * 0.03 * np.sin(2 * phase + 0.7) + noise * rng.standard_normal(t.size)
    dp = 2.48 + grow * 0.1 * np.sin(phase + 0.4) + noise * rng.standard_normal(t.size)
    return cd, cl, dp


def test_frequency_from_up_crossings_of_an_irregularly_sampled_sine():
    t = _times(4.0)
    signal = np.sin(2 * np.pi * F * t + 0.3)
    f, crossings = frequency(t, signal)
    assert f == pytest.approx(F, rel=1e-4)
    assert crossings.size - 1 == 11  # whole periods between the first and last up-crossing
    assert np.allclose(np.diff(crossings), 1 / F, rtol=1e-3)


def test_noise_adds_no_crossing():
    t = _times(4.0)
    clean = up_crossings(t, np.sin(2 * np.pi * F * t))
    noisy = up_crossings(t, np.sin(2 * np.pi * F * t) + 0.05 * np.random.default_rng(3).standard_normal(t.size))
    assert noisy.size == clean.size
    assert np.max(np.abs(noisy - clean)) < 0.03 / F


def test_period_peaks_and_value_at_average_the_noise_out():
    # over many noise draws the fitted maxima are unbiased, where the largest sample is not
    t = _times(2.0)
    exact = 2.0 * np.cos(2 * np.pi * F * (t - 0.5)) + 0.3 * np.cos(6 * np.pi * F * (t - 0.5))
    crossings = up_crossings(t, exact)
    tops, largest, quarter = [], [], []
    for seed in range(20):
        signal = exact + 0.05 * np.random.default_rng(seed).standard_normal(t.size)
        when, top = period_peaks(t, signal, crossings)
        assert np.allclose((when - 0.5) * F, np.round((when - 0.5) * F), atol=0.01)
        tops += list(top)
        inside = (t >= crossings[0]) & (t < crossings[1])
        largest.append(signal[inside].max())
        quarter.append(value_at(t, signal, 0.5 + 0.25 / F, 1 / F))
    assert np.mean(tops) == pytest.approx(2.3, abs=0.005)
    assert np.mean(largest) - 2.3 > 0.01
    # cos(pi / 2) + 0.3 cos(3 pi / 2) = 0
    assert np.mean(quarter) == pytest.approx(0.0, abs=0.005)


def test_too_few_samples_per_period_fail_loudly():
    t = np.linspace(0.0, 2.0, 40)
    signal = np.sin(2 * np.pi * F * t)
    with pytest.raises(ValueError, match="sample more often"):
        period_peaks(t, signal, up_crossings(t, signal))


def test_shedding_coefficients_of_a_settled_synthetic_shedding():
    t = _times(6.0)
    cd, cl, dp = _signals(t, noise=0.02)
    out = shedding_coefficients(t, cd, cl, dp, um=1.5, settle=3.0)
    assert out["strouhal"] == pytest.approx(0.1 * F, rel=1e-3)
    assert out["periods"] == 8  # 3 time units at f = 3, less the part before the first crossing
    assert out["cl_max"] == pytest.approx(1.0, abs=0.01)
    assert out["cd_max"] == pytest.approx(3.23, abs=0.005)
    # the lift peaks at phase pi/2; half a period later dp's phase is 3 pi / 2 + 0.4
    assert out["dp"] == pytest.approx(2.48 + 0.1 * math.sin(1.5 * np.pi + 0.4), abs=0.005)
    assert abs(out["cl_max_change"]) < 0.02


def test_the_control_surface_balance_takes_the_enclosed_momentum_change_off():
    # S = F + dM/dt with an enclosed momentum swinging at the shedding's frequency: the
    # balance's maxima are the force's, S's own are not
    t = _times(6.0)
    cd, cl, dp = _signals(t, noise=0.0)
    phase = 2 * np.pi * F * t
    momentum = {"cd": 0.2 + 0.004 * np.sin(2 * phase), "cl": 0.02 * np.cos(phase)}
    rate = {"cd": 0.004 * 4 * np.pi * F * np.cos(2 * phase), "cl": -0.02 * 2 * np.pi * F * np.sin(phase)}
    rows = [{"surface_flux_cd": cd[i] + rate["cd"][i], "surface_flux_cl": cl[i] + rate["cl"][i],
             "enclosed_momentum_cd": momentum["cd"][i], "enclosed_momentum_cl": momentum["cl"][i]}
            for i in range(t.size)]
    balance_cd, balance_cl = surface_coefficients(t, rows)
    inner = slice(1, -1)  # the end points' one-sided differences are first order in the step
    assert np.abs(balance_cl[inner] - cl[inner]).max() < 2e-3
    out = shedding_coefficients(t, balance_cd, balance_cl, dp, um=1.5, settle=3.0)
    assert out["cl_max"] == pytest.approx(1.0, abs=0.01)
    assert out["cd_max"] == pytest.approx(3.23, abs=0.005)
    surface_only = shedding_coefficients(t, *(np.array([r[k] for r in rows]) for k in
                                              ("surface_flux_cd", "surface_flux_cl")), dp, um=1.5, settle=3.0)
    assert abs(surface_only["cl_max"] - 1.0) > 0.3  # 1 - 0.02 (2 pi F): the rate is not small
    assert surface_coefficients(t, rows[:2]) is None
    assert surface_coefficients(t[:5], [{"surface_flux_cd": 1.0}] * 5) is None


def test_a_still_growing_amplitude_shows_in_the_change():
    # the amplitude 0.5 + 0.05 t: its change over the whole periods relative to its mean
    t = _times(6.0)
    cl = (0.5 + 0.05 * t) * np.sin(2 * np.pi * F * t)
    out = shedding_coefficients(t, cl, cl, cl, um=1.5, settle=0.0)
    span = out["periods"] / F - 1 / F  # from the first to the last period's maximum
    mean = 0.5 + 0.05 * 3.0
    assert out["cl_max_change"] == pytest.approx(0.05 * span / mean, rel=0.03)


def test_fewer_than_two_settled_periods_fail_loudly():
    t = _times(6.0)
    cd, cl, dp = _signals(t, noise=0.02)
    with pytest.raises(ValueError, match=r"settle=5.5: the signal holds 1 whole period"):
        shedding_coefficients(t, cd, cl, dp, um=1.5, settle=5.5)
    with pytest.raises(ValueError, match="at least 2"):
        frequency(t[:5], cl[:5])


def test_bad_input_is_refused():
    t = _times(1.0)
    with pytest.raises(ValueError, match="hysteresis"):
        up_crossings(t, np.sin(t), hysteresis=1.0)
    with pytest.raises(ValueError, match="increase strictly"):
        up_crossings(t[::-1], np.sin(t))
    with pytest.raises(ValueError, match="one length"):
        up_crossings(t, np.sin(t[:-1]))


def test_window_summary_separates_a_growing_swing_from_fast_noise():
    """A lift of growing amplitude plus an oscillation at the sampling rate, larger than the
    slow signal's change per sample: each window's range follows the envelope, and the
    mean sample-to-sample change is the fast oscillation's, 2 a (|d + 2a| + |d - 2a| = 4a
    for |d| < 2a)."""
    from hybrid.output.periodic_signal import window_summary

    dt, f, fast = 0.005, 3.0, 0.1
    t = np.arange(0.0, 2.0, dt) + 0.5 * dt
    envelope = 0.5 + 0.5 * t
    slow = envelope * np.sin(2 * np.pi * f * t)
    noisy = slow + fast * (-1.0) ** np.arange(t.size)
    rows = window_summary(t, {"cl": noisy, "smooth": slow}, 0.5)
    assert [r["t0"] for r in rows] == [0.0, 0.5, 1.0, 1.5] and all(r["samples"] == 100 for r in rows)
    for row in rows:
        crests = (np.arange(10) + 0.25) / f  # where sin = 1
        crests = crests[(crests >= row["t0"]) & (crests < row["t1"])]
        peak = 0.5 + 0.5 * crests[-1]
        assert row["smooth_max"] == pytest.approx(peak, abs=0.01 * peak)
        assert row["cl_step"] == pytest.approx(2 * fast, rel=0.02)
        # the slow signal alone changes by about 4 f A dt per sample on average
        assert row["smooth_step"] == pytest.approx(4 * f * np.mean(envelope[(t >= row["t0"]) & (t < row["t1"])]) * dt,
                                                   rel=0.05)
    with pytest.raises(ValueError, match="width=0"):
        window_summary(t, {"cl": slow}, 0.0)
