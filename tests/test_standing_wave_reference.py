"""Standing-wave reference: Lamb's decay, the dispersion relations, the equations the fields
satisfy, and the convergence of the solver in points and in time."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from hybrid.protocol import ExternalSolution
from hybrid.solutions.chebyshev import chebyshev_differentiation
from hybrid.solutions.standing_wave import StandingWaveReference, standing_wave_history
from hybrid.solutions.standing_wave_theory import (
    deep_water_decay,
    finite_depth_decay,
    inviscid_frequency,
    standing_wave_initial_velocity,
)

K = 2.0 * math.pi  # wavelength 1
SQRT_GK = math.sqrt(K)  # gravity 1


def fit_decaying_oscillation(t, energy, sigma_guess, omega_guess):
    """Fit ``exp(2 sigma t) (a + b cos 2 omega t + c sin 2 omega t)``; returns (sigma, omega).

    The linear coefficients are eliminated by least squares (variable projection)."""
    def design(params):
        sigma, omega = params
        envelope = np.exp(2.0 * sigma * t)
        return np.column_stack([envelope, envelope * np.cos(2 * omega * t),
                                envelope * np.sin(2 * omega * t)])

    def residual(params):
        matrix = design(params)
        coefficients = np.linalg.lstsq(matrix, energy, rcond=None)[0]
        return matrix @ coefficients - energy

    result = least_squares(residual, [sigma_guess, omega_guess], xtol=1e-14, ftol=1e-14,
                           gtol=1e-14)
    return result.x


# ------------------------------------------------------------------- dispersion relations
def test_lamb_deep_water_rate_at_re_500():
    n = deep_water_decay(500.0)
    assert n.real / SQRT_GK == pytest.approx(-0.05497, rel=1e-3)
    assert n.imag / SQRT_GK == pytest.approx(0.99222, rel=1e-3)
    nu = 1.0 / 500.0
    m = np.sqrt(K * K + n / nu)
    assert m.real > 0.0
    residual = (n + 2 * nu * K * K) ** 2 + K - 4 * nu * nu * K**3 * m
    assert abs(residual) < 1e-12 * K
    # The leading-order rate is 15 % off at this Reynolds number, as validation.md warns.
    assert -2 * nu * K * K / n.real == pytest.approx(1.146, abs=0.005)


def test_finite_depth_relation_limits():
    for re in (200.0, 500.0, 1500.0):
        np.testing.assert_allclose(finite_depth_decay(re, depth=3.0), deep_water_decay(re),
                                   rtol=1e-12)
    for depth in (0.1, 0.5, 2.0):
        n = finite_depth_decay(1e9, depth=depth)
        assert n.imag == pytest.approx(inviscid_frequency(depth), rel=1e-8)
        assert abs(n.real) < 1e-6


@pytest.mark.parametrize("re, depth", [(500.0, 0.5), (1500.0, 0.5), (300.0, 0.2)])
def test_discrete_wave_mode_solves_the_finite_depth_relation(re, depth):
    reference = StandingWaveReference(re, depth=depth, n_cheb=64)
    np.testing.assert_allclose(reference.wave_eigenvalue(), finite_depth_decay(re, depth),
                               rtol=1e-10)


# -------------------------------------------------------------------------- histories
def test_deep_tank_energy_decays_at_the_lamb_rate():
    re = 500.0
    reference = StandingWaveReference(re, depth=3.0, n_cheb=128)
    t = np.linspace(2.0, 10.0, 801)
    energy = reference.normalised_kinetic_energy(t)
    nu = 1.0 / re
    # Start the fit from the inviscid guesses, not from the answer.
    sigma, omega = fit_decaying_oscillation(t, energy, -2 * nu * K * K, SQRT_GK)
    n = deep_water_decay(re)
    assert sigma == pytest.approx(n.real, rel=1e-3)
    assert omega == pytest.approx(n.imag, rel=1e-3)


def test_vanishing_viscosity_gives_the_inviscid_frequency():
    depth = 0.5
    reference = StandingWaveReference(1e7, depth=depth, n_cheb=64)
    t = np.linspace(0.0, 10.0, 801)
    energy = reference.normalised_kinetic_energy(t)
    sigma, omega = fit_decaying_oscillation(t, energy, 0.0, 0.99 * inviscid_frequency(depth))
    assert omega == pytest.approx(math.sqrt(K * math.tanh(K * depth)), rel=1e-7)
    assert abs(sigma) < 1e-4
    total = energy + reference.potential_energy(t) / reference.initial_kinetic_energy
    assert np.abs(total - 1.0).max() < 1e-3


def test_initial_state_is_the_potential_start():
    reference = StandingWaveReference(500.0, amplitude=0.02, rho0=2.0)
    assert reference.initial_kinetic_energy == pytest.approx(2.0 * 1.0 * 0.02**2 / 4.0)
    assert reference.kinetic_energy(0.0) == pytest.approx(reference.initial_kinetic_energy,
                                                          rel=1e-11)
    # The velocity field, not only its energy, is continuous at t = 0.
    assert reference.normalised_kinetic_energy(1e-7) == pytest.approx(1.0, abs=1e-6)
    x, y = np.meshgrid(np.linspace(0.0, 1.0, 9), np.linspace(-0.5, 0.0, 11))
    u, v = reference.velocity(x, y, 0.0)
    u0, v0 = standing_wave_initial_velocity(x, y, amplitude=0.02)
    scale = 0.02 * inviscid_frequency(0.5)
    np.testing.assert_allclose(u, u0, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(v, v0, rtol=0, atol=1e-11 * scale)
    assert reference.enstrophy(0.0) == 0.0
    assert reference.surface_elevation(0.0) == 0.0
    # Flat and hydrostatic at t = 0 except for the viscous normal stress 2 mu v_y, which
    # the harmonic perturbation pressure carries down from the surface.
    column = y[:, 0]
    surface_p = -2.0 * 2.0 * reference.nu * K * reference.velocity(0.25, 0.0, 0.0)[0]
    expected = -2.0 * column + surface_p * np.cosh(K * (column + 0.5)) / np.cosh(K * 0.5)
    np.testing.assert_allclose(reference.pressure(np.zeros(11), column, 0.0), expected,
                               rtol=0, atol=1e-9 * abs(surface_p))


def test_initial_velocity_is_divergence_free_and_free_slip_at_the_bottom():
    h = 1e-4
    x = np.linspace(0.05, 0.95, 7)
    y = np.full_like(x, -0.3)
    du = standing_wave_initial_velocity(x + h, y)[0] - standing_wave_initial_velocity(x - h, y)[0]
    dv = standing_wave_initial_velocity(x, y + h)[1] - standing_wave_initial_velocity(x, y - h)[1]
    assert np.abs((du + dv) / (2 * h)).max() < 1e-8
    assert np.abs(standing_wave_initial_velocity(x, -0.5)[1]).max() < 1e-16
    # Surface velocity of a standing wave of amplitude A: v(0, 0) = A w0.
    assert standing_wave_initial_velocity(0.0, 0.0)[1] == pytest.approx(
        0.01 * inviscid_frequency(0.5), rel=1e-14)


def test_energy_balance_matches_the_dissipation():
    """d(E_k + E_p)/dt = -2 mu int e:e, by fourth-order central differences in t."""
    reference = StandingWaveReference(500.0)
    t = np.linspace(0.1, 10.0, 60)
    h = 5e-3

    def total(times):
        return reference.kinetic_energy(times) + reference.potential_energy(times)

    rate = (-total(t + 2 * h) + 8 * total(t + h) - 8 * total(t - h) + total(t - 2 * h)) / (12 * h)
    dissipation = reference.dissipation_rate(t)
    np.testing.assert_allclose(rate, -dissipation, rtol=0, atol=1e-6 * dissipation.max())


def test_fields_satisfy_the_linearised_navier_stokes_equations():
    """Continuity and both momentum equations by central differences, and the stress-free
    surface: p(x, 0) = rho g eta + 2 mu v_y."""
    re, rho0 = 500.0, 1.3
    reference = StandingWaveReference(re, rho0=rho0)
    nu = reference.nu
    t = 1.7
    x = np.array([0.11, 0.37, 0.62, 0.9])
    y = np.array([-0.41, -0.23, -0.12, -0.05])
    h = 1e-3

    def uv(xx, yy, tt):
        return reference.velocity(xx, yy, tt)

    def p(xx, yy, tt=t):
        return reference.pressure(xx, yy, tt)

    u, v = uv(x, y, t)
    u_t = (uv(x, y, t + h)[0] - uv(x, y, t - h)[0]) / (2 * h)
    v_t = (uv(x, y, t + h)[1] - uv(x, y, t - h)[1]) / (2 * h)
    u_x = (uv(x + h, y, t)[0] - uv(x - h, y, t)[0]) / (2 * h)
    v_y = (uv(x, y + h, t)[1] - uv(x, y - h, t)[1]) / (2 * h)
    lap_u = (uv(x + h, y, t)[0] + uv(x - h, y, t)[0] + uv(x, y + h, t)[0] + uv(x, y - h, t)[0]
             - 4 * u) / h**2
    lap_v = (uv(x + h, y, t)[1] + uv(x - h, y, t)[1] + uv(x, y + h, t)[1] + uv(x, y - h, t)[1]
             - 4 * v) / h**2
    p_x = (p(x + h, y) - p(x - h, y)) / (2 * h)
    p_y = (p(x, y + h) - p(x, y - h)) / (2 * h)
    scale = 0.01 * K * inviscid_frequency(0.5)  # A w0 k: acceleration scale
    assert np.abs(u_x + v_y).max() < 1e-5 * scale
    assert np.abs(u_t + p_x / rho0 - nu * lap_u).max() < 1e-5 * scale
    assert np.abs(v_t + p_y / rho0 + 1.0 - nu * lap_v).max() < 1e-5 * scale
    # Surface: at x = 0 the elevation is E(t) and v_y = -k Psi'(0) = -k u(lambda/4, 0).
    surface_u = uv(0.25, 0.0, t)[0]
    expected = rho0 * reference.surface_elevation(t) - 2 * rho0 * nu * K * surface_u
    assert p(0.0, 0.0) == pytest.approx(expected, rel=1e-9)
    # Zero shear at the surface, u_y + v_x = 0: the one-sided difference residual falls
    # as h^2 (the surface layer makes its constant large).
    xs = np.array([0.2, 0.6])
    steps = np.array([1e-3, 5e-4, 2.5e-4])
    residuals = []
    for hs in steps:
        u_y = (3 * uv(xs, 0.0, t)[0] - 4 * uv(xs, -hs, t)[0] + uv(xs, -2 * hs, t)[0]) / (2 * hs)
        v_x = (uv(xs + hs, 0.0, t)[1] - uv(xs - hs, 0.0, t)[1]) / (2 * hs)
        residuals.append(np.abs(u_y + v_x).max() / np.abs(u_y).max())
    assert np.polyfit(np.log(steps), np.log(residuals), 1)[0] == pytest.approx(2.0, abs=0.1)
    assert residuals[-1] < 2e-4


def test_dissipation_is_continuous_at_the_start():
    reference = StandingWaveReference(500.0)
    potential = 8.0 * reference.nu * K * K * reference.initial_kinetic_energy
    assert reference.dissipation_rate(0.0) == pytest.approx(potential, rel=1e-14)
    # The surface layer (thickness sqrt(nu t)) removes the potential flow's surface shear,
    # so the dissipation falls below its start by an amount ~ sqrt(t): no jump.
    t = np.array([1e-4, 4e-4, 1.6e-3])
    deficit = 1.0 - reference.dissipation_rate(t) / potential
    assert np.all(deficit > 0) and deficit[0] < 1e-2
    assert np.polyfit(np.log(t), np.log(deficit), 1)[0] == pytest.approx(0.5, abs=0.05)


def test_direct_exponential_matches_the_modal_evaluation(monkeypatch):
    import hybrid.solutions.standing_wave as module

    t = np.array([0.0, 0.3, 2.0, 7.5])
    modal = StandingWaveReference(1500.0, n_cheb=48).normalised_kinetic_energy(t)
    monkeypatch.setattr(module, "_MAX_EIGENVECTOR_CONDITION", 0.0)
    direct = StandingWaveReference(1500.0, n_cheb=48)
    assert direct._modal_vectors is None
    np.testing.assert_allclose(direct.normalised_kinetic_energy(t), modal, rtol=0, atol=1e-10)


def test_overdamped_wave_has_no_wave_mode():
    with pytest.raises(ValueError, match="overdamped"):
        StandingWaveReference(5.0, n_cheb=32).wave_eigenvalue()


def test_sample_is_an_external_solution():
    reference = StandingWaveReference(1500.0)
    assert isinstance(reference, ExternalSolution)
    x = np.linspace(0.0, 1.0, 6)
    y = np.linspace(-0.5, 0.0, 6)
    sample = reference.sample(x, y, 3.0)
    u, v = reference.velocity(x, y, 3.0)
    np.testing.assert_array_equal(sample.u, u)
    np.testing.assert_array_equal(sample.v, v)
    np.testing.assert_array_equal(sample.p, reference.pressure(x, y, 3.0))


# ------------------------------------------------------------------------ convergence
@pytest.mark.parametrize("re", [500.0, 1500.0])
def test_energy_history_converges_in_the_number_of_points(re):
    t = np.linspace(0.0, 10.0, 1001)
    histories = {n: StandingWaveReference(re, n_cheb=n).normalised_kinetic_energy(t)
                 for n in (24, 32, 48, 96, 128)}
    changes = [np.abs(histories[b] - histories[a]).max()
               for a, b in ((24, 32), (32, 48), (48, 96))]
    assert changes[0] > changes[1] > changes[2]  # spectral: each refinement gains more
    assert np.abs(histories[128] - histories[96]).max() < 1e-6


def test_enstrophy_converges_once_the_surface_layer_is_resolved():
    t = np.linspace(0.01, 10.0, 500)
    coarse = StandingWaveReference(500.0, n_cheb=96).enstrophy(t)
    fine = StandingWaveReference(500.0, n_cheb=128).enstrophy(t)
    assert np.abs(fine - coarse).max() < 1e-6 * fine.max()


def test_bdf2_converges_at_second_order_to_the_exact_in_time_solution():
    t = np.linspace(0.0, 10.0, 201)
    exact = StandingWaveReference(500.0, n_cheb=48).normalised_kinetic_energy(t)
    steps = np.array([0.01, 0.005, 0.0025])
    errors = []
    for dt in steps:
        bdf = StandingWaveReference(500.0, n_cheb=48, scheme="bdf2", dt=dt)
        errors.append(np.abs(bdf.normalised_kinetic_energy(t) - exact).max())
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.1), errors


def test_descriptor_bdf2_history_changes_below_1e6_when_points_and_step_are_refined():
    """Richardson-extrapolated BDF2 of the full descriptor system, refined in both n_cheb and
    dt, against itself and against the eliminated, exact-in-time solution."""
    t = np.linspace(0.0, 10.0, 101)

    def extrapolated(n_cheb, dt):
        coarse = StandingWaveReference(500.0, n_cheb=n_cheb, scheme="bdf2", dt=dt)
        fine = StandingWaveReference(500.0, n_cheb=n_cheb, scheme="bdf2", dt=dt / 2)
        return (4 * fine.normalised_kinetic_energy(t) - coarse.normalised_kinetic_energy(t)) / 3

    first = extrapolated(48, 0.004)
    second = extrapolated(64, 0.002)
    assert np.abs(second - first).max() < 1e-6
    exact = StandingWaveReference(500.0).normalised_kinetic_energy(t)
    assert np.abs(second - exact).max() < 1e-6


def test_bdf2_values_between_steps_are_interpolated():
    t = np.array([0.0123, 1.00049, 4.5, 9.9997])
    bdf = StandingWaveReference(500.0, n_cheb=48, scheme="bdf2", dt=0.002)
    exact = StandingWaveReference(500.0, n_cheb=48)
    error = np.abs(bdf.normalised_kinetic_energy(t) - exact.normalised_kinetic_energy(t)).max()
    assert error < 1e-4


def test_chebyshev_matrices_differentiate_polynomials_exactly():
    nodes, (d1, d2, d3) = chebyshev_differentiation(17, 3)
    f = nodes**7 - 2 * nodes**4 + nodes
    np.testing.assert_allclose(d1 @ f, 7 * nodes**6 - 8 * nodes**3 + 1, atol=1e-11)
    np.testing.assert_allclose(d2 @ f, 42 * nodes**5 - 24 * nodes**2, atol=1e-10)
    np.testing.assert_allclose(d3 @ f, 210 * nodes**4 - 48 * nodes, atol=1e-9)
    np.testing.assert_allclose(nodes, np.cos(np.pi * np.arange(17) / 16), atol=1e-15)


# ----------------------------------------------------------------------------- API
def test_cached_history_matches_the_reference_object():
    t = np.linspace(0.0, 10.0, 301)
    first = standing_wave_history(1500.0, t)
    second = standing_wave_history(1500.0, t)
    direct = StandingWaveReference(1500.0).history(t)
    np.testing.assert_array_equal(first.kinetic_energy, second.kinetic_energy)
    np.testing.assert_allclose(first.kinetic_energy_normalised, direct.kinetic_energy_normalised,
                               rtol=1e-13)
    np.testing.assert_allclose(first.enstrophy, StandingWaveReference(1500.0).enstrophy(t),
                               rtol=1e-12)
    assert set(first.as_dict()) >= {"times", "kinetic_energy", "enstrophy"}


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"re": -1.0}, "re must be"),
        ({"re": 500.0, "depth": 0.0}, "depth must be"),
        ({"re": 500.0, "n_cheb": 8}, "n_cheb must be"),
        ({"re": 500.0, "n_cheb": 64.5}, "n_cheb must be"),
        ({"re": 500.0, "scheme": "rk4"}, "scheme must be"),
        ({"re": 500.0, "dt": 1e-3}, "dt applies to scheme='bdf2' only"),
        ({"re": 500.0, "scheme": "bdf2", "dt": -1e-3}, "dt must be"),
        ({"re": 500.0, "amplitude": np.nan}, "amplitude must be"),
    ],
)
def test_bad_parameters_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        StandingWaveReference(**kwargs)


def test_bad_times_and_points_raise():
    reference = StandingWaveReference(500.0, n_cheb=32)
    with pytest.raises(ValueError, match="t must be finite and >= 0"):
        reference.kinetic_energy([0.0, -1.0])
    with pytest.raises(ValueError, match="y must lie in the fluid"):
        reference.velocity(0.0, 0.01, 1.0)
    with pytest.raises(ValueError, match="y must lie in the fluid"):
        reference.pressure(0.0, -0.6, 1.0)
    with pytest.raises(ValueError, match="re must be"):
        deep_water_decay(0.0)


def test_oscillation_errors_recover_a_known_period_and_envelope():
    """E_k-like histories exp(-2 a t) cos^2(w t) sampled every 0.05 (a twentieth of the
    oscillation): a period 0.3 % long and a damping that leaves the last maximum 2 % low
    are read back: the period to 0.01 points, the envelope to 0.03 (a three-sample parabola
    misses a peak's value by ~(2 w dt)^4 / 24 ~ 2e-4 of it; the nearest sample alone by up to
    (w dt)^2 ~ 1.6 %)."""
    from hybrid.solutions.standing_wave_errors import oscillation_errors

    times = np.arange(0.0, 10.0 + 1e-9, 0.05)
    w, a = 2.5, 0.1
    reference = np.exp(-2 * a * times) * np.cos(w * times) ** 2
    slow = w / 1.003
    t_last = np.pi * np.floor(slow * 10.0 / np.pi) / slow  # last maximum of the slow history
    extra = -np.log(0.98) / t_last
    values = np.exp(-2 * (a + extra) * times) * np.cos(slow * times) ** 2
    # the reference's last maximum sits at its own time; compare envelopes at each one's
    envelope_expected = 100 * (np.exp(-2 * (a + extra) * t_last)
                               / np.exp(-2 * a * np.pi * np.floor(w * 10.0 / np.pi) / w) - 1)
    errors = oscillation_errors(times, values, reference)
    assert errors["period_error_percent"] == pytest.approx(0.3, abs=0.01)
    assert errors["envelope_error_percent"] == pytest.approx(envelope_expected, abs=0.03)
    with pytest.raises(ValueError, match="1-D of one length"):
        oscillation_errors(times, values[:-1], reference)


def test_period_error_sensitivity_of_a_nearly_inviscid_wave_is_the_cos_squared_figure():
    """At Re = 1e5 E_k/E_k(0) is cos^2(w t) to 1.6 % over t <= 10; stretching the period
    of cos^2 by d changes it by d t dE/dt, so the sensitivity is ||t E'|| / ||E|| of
    cos^2(w t) (about (2/3) w t_end): worked out here on its own, without the reference.
    At Re = 1500 the decay weighs the early, small-drift times more, so it is lower, and
    it does not depend on the size of the (small) stretch."""
    from hybrid.solutions.standing_wave_errors import period_error_sensitivity

    w = inviscid_frequency()
    t = np.linspace(0.0, 10.0, 4001)
    energy = np.cos(w * t) ** 2
    t_derivative = -w * t * np.sin(2 * w * t)
    expected = np.sqrt(np.sum(t_derivative ** 2) / np.sum(energy ** 2))
    assert period_error_sensitivity(1e5) == pytest.approx(expected, rel=0.02)
    at_1500 = period_error_sensitivity(1500.0)
    assert 0.6 * expected < at_1500 < 0.9 * expected
    assert period_error_sensitivity(1500.0, relative_change=4e-4) == pytest.approx(at_1500, rel=0.01)
    with pytest.raises(ValueError, match="relative_change"):
        period_error_sensitivity(1500.0, relative_change=0.5)
