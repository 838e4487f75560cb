"""Start-up Poiseuille flow: initial state, steady limit, the PDE, and both series."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.solutions.poiseuille import (
    PoiseuilleStartup,
    poiseuille_fourier_series,
    poiseuille_image_series,
)
from hybrid.protocol import ExternalSolution

U0, WIDTH, RE = 1.3, 0.8, 20.0


@pytest.fixture
def flow() -> PoiseuilleStartup:
    return PoiseuilleStartup.from_reynolds(RE, centreline_velocity=U0, width=WIDTH, wall_y=0.25)


def test_parameters_follow_the_reynolds_number(flow):
    assert flow.nu == pytest.approx(U0 * WIDTH / RE, rel=1e-15)
    assert flow.reynolds == pytest.approx(RE, rel=1e-15)
    assert flow.body_force == pytest.approx(8 * flow.nu * U0 / WIDTH**2, rel=1e-15)


def test_fluid_is_at_rest_at_t0(flow):
    y = flow.wall_y + np.linspace(0.0, WIDTH, 201)
    assert np.abs(flow.velocity(y, 0.0)).max() < 1e-10
    # The Fourier series alone also sums to zero at t = 0 once enough terms are taken:
    # its coefficients are exactly the sine coefficients of 4 s (1 - s).
    s = np.linspace(0.0, 1.0, 41)
    assert np.abs(poiseuille_fourier_series(s, 0.0, 100001)).max() < 1e-10


def test_steady_limit_is_the_parabola(flow):
    y = flow.wall_y + np.linspace(0.0, WIDTH, 101)
    late = 40.0 * WIDTH**2 / flow.nu  # tau = 40: the slowest mode is down by exp(-395)
    np.testing.assert_allclose(flow.velocity(y, late), flow.steady_velocity(y), rtol=0,
                               atol=1e-13)
    s = (y - flow.wall_y) / WIDTH
    np.testing.assert_allclose(flow.steady_velocity(y), 4 * U0 * s * (1 - s), rtol=0, atol=1e-15)
    assert flow.steady_velocity(flow.wall_y + WIDTH / 2) == pytest.approx(U0, rel=1e-15)


def test_no_slip_on_both_walls_at_all_times(flow):
    walls = np.array([flow.wall_y, flow.wall_y + WIDTH])
    for tau in (1e-4, 0.01, 0.05, 0.5):
        t = tau * WIDTH**2 / flow.nu
        assert np.abs(flow.velocity(walls, t)).max() < 1e-13


def test_short_and_long_time_series_agree_where_both_converge():
    s = np.linspace(0.0, 1.0, 57)
    for tau in (0.003, 0.01, 0.02, 0.04, 0.1):
        long_time = poiseuille_fourier_series(s, tau, 801)
        short_time = poiseuille_image_series(s, tau, 12)
        np.testing.assert_allclose(short_time, long_time, rtol=0, atol=2e-14)


def test_momentum_equation_holds_with_second_order_finite_differences(flow):
    """u_t - nu u_yy - f by central differences falls as h^2 (on both series' sides)."""
    y = flow.wall_y + WIDTH * np.linspace(0.15, 0.85, 15)
    for tau in (0.006, 0.08):  # image-series branch, Fourier branch
        t = tau * WIDTH**2 / flow.nu
        residuals = []
        steps = np.array([0.04, 0.02, 0.01])
        for step in steps:
            hy = step * WIDTH
            ht = step * t
            u_t = (flow.velocity(y, t + ht) - flow.velocity(y, t - ht)) / (2 * ht)
            u_yy = (flow.velocity(y + hy, t) - 2 * flow.velocity(y, t)
                    + flow.velocity(y - hy, t)) / hy**2
            residuals.append(np.abs(u_t - flow.nu * u_yy - flow.body_force).max())
        order = np.polyfit(np.log(steps), np.log(residuals), 1)[0]
        scale = flow.body_force
        assert residuals[-1] < 1e-3 * scale
        assert order == pytest.approx(2.0, abs=0.1), (tau, residuals)


def test_centreline_speed_rises_monotonically(flow):
    centre = flow.wall_y + WIDTH / 2
    times = np.linspace(0.0, 2.0 * WIDTH**2 / flow.nu, 200)
    speeds = np.array([flow.velocity(centre, t) for t in times])
    assert np.all(np.diff(speeds) > 0)
    assert speeds[-1] == pytest.approx(U0, rel=1e-6)


def test_sample_is_an_external_solution(flow):
    assert isinstance(flow, ExternalSolution)
    x = np.linspace(-1.0, 3.0, 9)
    y = flow.wall_y + WIDTH * np.linspace(0.0, 1.0, 9)
    t = 0.3 * WIDTH**2 / flow.nu
    sample = flow.sample(x, y, t)
    np.testing.assert_array_equal(sample.u, flow.velocity(y, t))
    np.testing.assert_array_equal(sample.v, 0.0)
    np.testing.assert_array_equal(sample.p, flow.pressure)
    assert sample.p.shape == sample.u.shape == sample.v.shape == (9,)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"centreline_velocity": 0.0}, "centreline_velocity"),
        ({"width": -1.0}, "width"),
        ({"nu": np.nan}, "nu"),
        ({"tolerance": 0.1}, "tolerance"),
        ({"wall_y": np.inf}, "wall_y"),
    ],
)
def test_bad_parameters_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        PoiseuilleStartup(**kwargs)


def test_points_outside_the_channel_and_negative_times_raise(flow):
    with pytest.raises(ValueError, match="between the walls"):
        flow.velocity(flow.wall_y - 0.01, 1.0)
    # sampling (the ghost bands' source) continues the field into the walls as u = 0
    beyond = flow.sample([0.0, 0.0], [flow.wall_y + 1.01 * WIDTH, flow.wall_y - 0.01 * WIDTH], 1.0)
    np.testing.assert_allclose(beyond.u, 0.0, atol=1e-12 * flow.centreline_velocity)
    with pytest.raises(ValueError, match="t must be"):
        flow.velocity(flow.wall_y + 0.1, -1.0)
