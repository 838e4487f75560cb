"""MLS particle-to-point interpolation: exactness, reference, fallback, convergence."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.coupling import mls_kernels as mk
from hybrid.coupling.mls import mls_interpolate, shifted_values
from hybrid.sph.kernels import WENDLAND_C2, kernel_value
from hybrid.sph.neighbours import Box, CellList


def _disordered_lattice(n: int, amplitude: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    dx = 1.0 / n
    g = (np.arange(n) + 0.5) * dx
    x, y = np.meshgrid(g, g)
    x = x.ravel() + amplitude * dx * rng.uniform(-1, 1, n * n)
    y = y.ravel() + amplitude * dx * rng.uniform(-1, 1, n * n)
    return x, y, dx


def _reference(px, py, x, y, volume, values, h, min_rcond):
    """Plain Python, one point at a time, with numpy's solver."""
    out = np.empty((values.shape[0], px.size))
    for i in range(px.size):
        a = np.zeros((3, 3))
        b = np.zeros((values.shape[0], 3))
        shepard_num = np.zeros(values.shape[0])
        shepard_den = 0.0
        for j in range(x.size):
            r = math.hypot(px[i] - x[j], py[i] - y[j])
            w = kernel_value(r, h, WENDLAND_C2) * volume[j]
            if w == 0.0:
                continue
            pj = np.array([1.0, (x[j] - px[i]) / h, (y[j] - py[i]) / h])
            a += w * np.outer(pj, pj)
            b += w * values[:, j, None] * pj[None, :]
            shepard_num += w * values[:, j]
            shepard_den += w
        if 1.0 / np.linalg.cond(a, 1) >= min_rcond:
            out[:, i] = np.linalg.solve(a, b.T)[0]
        else:
            out[:, i] = shepard_num / shepard_den
    return out


def test_linear_fields_reproduced_exactly_on_a_disordered_cloud():
    x, y, dx = _disordered_lattice(30, 0.3)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx) * np.random.default_rng(1).uniform(0.7, 1.3, x.size)
    values = np.vstack([3.0 + 2.0 * x - 5.0 * y, -1.0 + 0.5 * x + 4.0 * y])
    rng = np.random.default_rng(2)
    px = rng.uniform(0.2, 0.8, 200)
    py = rng.uniform(0.2, 0.8, 200)
    result = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2)
    assert result.shepard_count == 0
    np.testing.assert_allclose(result.values[0], 3.0 + 2.0 * px - 5.0 * py, atol=1e-12)
    np.testing.assert_allclose(result.values[1], -1.0 + 0.5 * px + 4.0 * py, atol=1e-12)


def test_matches_plain_python_reference_including_the_boundary_of_the_cloud():
    x, y, dx = _disordered_lattice(12, 0.4, seed=3)
    h = 1.5 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx)
    values = np.vstack([np.sin(3 * x) * np.cos(2 * y)])
    rng = np.random.default_rng(4)
    # points inside, near the edge and just outside the cloud (one-sided neighbourhoods)
    px = rng.uniform(-0.1, 1.1, 60)
    py = rng.uniform(-0.1, 1.1, 60)
    result = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, min_rcond=1e-2)
    has_donor = result.method != mk.NO_DONOR
    expected = _reference(px[has_donor], py[has_donor], x, y, volume, values, h, 1e-2)
    np.testing.assert_allclose(result.values[:, has_donor], expected, rtol=1e-10, atol=1e-12)


def test_degenerate_neighbourhood_falls_back_to_shepard():
    # donors on one line: the moment matrix is singular in the normal direction
    x = np.linspace(0.0, 1.0, 41)
    y = np.zeros_like(x)
    h = 0.05
    cells = CellList.build(x, y, 2 * h, Box())
    values = np.vstack([1.0 + x])
    result = mls_interpolate(cells, np.array([0.5]), np.array([0.02]), np.full(x.size, 0.025),
                             values, h, WENDLAND_C2)
    assert result.method[0] == mk.SHEPARD_USED
    # the Shepard estimate of a linear field about a symmetric row of donors is exact in x
    assert result.values[0, 0] == pytest.approx(1.5, abs=1e-12)


def test_point_without_donor_is_flagged():
    x, y, dx = _disordered_lattice(8, 0.0)
    cells = CellList.build(x, y, 4 * dx, Box())
    result = mls_interpolate(cells, np.array([5.0]), np.array([5.0]), np.full(x.size, dx * dx),
                             np.vstack([x]), 2 * dx, WENDLAND_C2)
    assert result.empty_count == 1 and np.isnan(result.values[0, 0])


def test_periodic_images_are_donors():
    n = 24
    x, y, dx = _disordered_lattice(n, 0.2, seed=5)
    box = Box(0.0, 1.0, 0.0, 1.0, periodic_x=True, periodic_y=True)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, box)
    values = np.vstack([np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y)])
    px = np.array([0.001, 0.999, 0.5])
    py = np.array([0.5, 0.001, 0.999])
    result = mls_interpolate(cells, px, py, np.full(x.size, dx * dx), values, h, WENDLAND_C2)
    assert result.shepard_count == 0
    exact = np.sin(2 * np.pi * px) * np.cos(2 * np.pi * py)
    assert np.max(np.abs(result.values[0] - exact)) < 0.05


def test_second_order_convergence_on_a_smooth_field():
    rate, tolerance = 2.0, 0.3
    errors, spacings = [], []
    rng = np.random.default_rng(6)
    px = rng.uniform(0.3, 0.7, 300)
    py = rng.uniform(0.3, 0.7, 300)
    for n in (20, 40, 80):
        x, y, dx = _disordered_lattice(n, 0.25, seed=n)
        h = 2 * dx
        cells = CellList.build(x, y, 2 * h, Box())
        values = np.vstack([np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y)])
        result = mls_interpolate(cells, px, py, np.full(x.size, dx * dx), values, h, WENDLAND_C2)
        exact = np.sin(2 * np.pi * px) * np.cos(2 * np.pi * py)
        errors.append(np.max(np.abs(result.values[0] - exact)))
        spacings.append(dx)
    order = np.polyfit(np.log(spacings), np.log(errors), 1)[0]
    assert order == pytest.approx(rate, abs=tolerance)


def _reference_quadratic(px, py, x, y, volume, values, h):
    """Plain Python second-order fit at each point, with numpy's solver."""
    out = np.empty((values.shape[0], px.size))
    for i in range(px.size):
        a = np.zeros((6, 6))
        b = np.zeros((values.shape[0], 6))
        for j in range(x.size):
            w = kernel_value(math.hypot(px[i] - x[j], py[i] - y[j]), h, WENDLAND_C2) * volume[j]
            if w == 0.0:
                continue
            rx, ry = (x[j] - px[i]) / h, (y[j] - py[i]) / h
            pj = np.array([1.0, rx, ry, rx * rx, rx * ry, ry * ry])
            a += w * np.outer(pj, pj)
            b += w * values[:, j, None] * pj[None, :]
        out[:, i] = np.linalg.solve(a, b.T)[0]
    return out


def test_second_order_reproduces_quadratic_fields_and_matches_the_reference():
    x, y, dx = _disordered_lattice(30, 0.3, seed=4)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx) * np.random.default_rng(5).uniform(0.7, 1.3, x.size)
    quadratic = 1.0 + 2.0 * x - 3.0 * y + 4.0 * x * x - 5.0 * x * y + 6.0 * y * y
    values = np.vstack([quadratic, np.sin(3.0 * x) * np.cos(2.0 * y)])
    rng = np.random.default_rng(6)
    # inside, and on the edge of the cloud (a one-sided support, still well posed)
    px = np.concatenate([rng.uniform(0.2, 0.8, 100), rng.uniform(0.2, 0.8, 20)])
    py = np.concatenate([rng.uniform(0.2, 0.8, 100), np.full(20, 0.5 * dx)])
    first = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2)
    second = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=2)
    assert second.quadratic.all()
    exact = 1.0 + 2.0 * px - 3.0 * py + 4.0 * px * px - 5.0 * px * py + 6.0 * py * py
    np.testing.assert_allclose(second.values[0], exact, rtol=0, atol=1e-11)
    # the first-order fit misses the curvature by about sigma^2 laplacian / 2
    assert np.max(np.abs(first.values[0] - exact)) > 1e-3
    reference = _reference_quadratic(px[:15], py[:15], x, y, volume, values, h)
    np.testing.assert_allclose(second.values[:, :15], reference, rtol=1e-10, atol=1e-12)


def test_second_order_falls_back_to_first_order_outside_the_donors():
    x, y, dx = _disordered_lattice(20, 0.0)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx)
    values = np.vstack([2.0 + x - y])
    # two spacings below the lowest row: the quadratic fit is singular there
    px, py = np.array([0.5, 0.5]), np.array([0.5, 0.5 * dx - 2.0 * dx])
    first = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2)
    second = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=2)
    assert second.quadratic.tolist() == [True, False]
    np.testing.assert_array_equal(second.values[0, 1], first.values[0, 1])
    with pytest.raises(ValueError, match="order=3 must be 1 or 2"):
        mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=3)



@pytest.mark.parametrize("order", [1, 2])
def test_the_gradient_is_the_interpolants_derivative_and_exact_for_linear_fields(order):
    """Against central differences of the interpolant itself (step 1e-6 h), on a disordered
    cloud with uneven volumes, inside and just outside the cloud (where the quadratic
    falls back to the first-order fit)."""
    x, y, dx = _disordered_lattice(24, 0.3, seed=8)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx) * np.random.default_rng(9).uniform(0.7, 1.3, x.size)
    values = np.vstack([np.sin(3.0 * x) * np.cos(2.0 * y), 1.0 + 2.0 * x - 3.0 * y])
    rng = np.random.default_rng(10)
    px = np.concatenate([rng.uniform(0.2, 0.8, 30), rng.uniform(0.2, 0.8, 6)])
    py = np.concatenate([rng.uniform(0.2, 0.8, 30), np.full(6, -0.6 * dx)])
    result = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=order, with_gradient=True)
    plain = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=order)
    np.testing.assert_allclose(result.values, plain.values, rtol=1e-12, atol=1e-14)
    step = 1e-6 * h
    for d, (ex, ey) in enumerate(((step, 0.0), (0.0, step))):
        ahead = mls_interpolate(cells, px + ex, py + ey, volume, values, h, WENDLAND_C2, order=order)
        behind = mls_interpolate(cells, px - ex, py - ey, volume, values, h, WENDLAND_C2, order=order)
        same = (ahead.quadratic == behind.quadratic) & (ahead.method == behind.method)
        central = (ahead.values - behind.values) / (2 * step)
        np.testing.assert_allclose(result.gradient[:, d, same], central[:, same], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(result.gradient[1, 0], 2.0, rtol=1e-10)
    np.testing.assert_allclose(result.gradient[1, 1], -3.0, rtol=1e-10)
    if order == 2:
        assert not result.quadratic.all() and result.quadratic.any()


def test_the_gradient_of_a_shepard_point_and_of_a_point_without_donors():
    line = np.linspace(0.0, 1.0, 41)
    cells = CellList.build(line, np.zeros_like(line), 0.1, Box())
    values = np.vstack([1.0 + line * line])
    point_x, point_y = np.array([0.5013]), np.array([0.02])
    shepard = mls_interpolate(cells, point_x, point_y, np.full(41, 0.025), values, 0.05, WENDLAND_C2,
                              with_gradient=True)
    assert shepard.method[0] == mk.SHEPARD_USED
    step = 1e-7
    ahead, behind = (mls_interpolate(cells, point_x + e, point_y, np.full(41, 0.025), values, 0.05,
                                     WENDLAND_C2).values[0, 0] for e in (step, -step))
    assert shepard.gradient[0, 0, 0] == pytest.approx((ahead - behind) / (2 * step), rel=1e-6)
    x, y, dx = _disordered_lattice(8, 0.0)
    cells = CellList.build(x, y, 4 * dx, Box())
    none = mls_interpolate(cells, np.array([5.0]), np.array([5.0]), np.full(x.size, dx * dx),
                           np.vstack([x]), 2 * dx, WENDLAND_C2, with_gradient=True)
    assert np.isnan(none.gradient).all()


@pytest.mark.parametrize("order", [1, 2])
def test_shifted_values_approach_a_new_interpolation_at_second_order_in_the_shift(order):
    x, y, dx = _disordered_lattice(30, 0.3, seed=11)
    h = 2 * dx
    cells = CellList.build(x, y, 2 * h, Box())
    volume = np.full(x.size, dx * dx)
    values = np.vstack([np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y), 1.0 + 2.0 * x - 3.0 * y])
    rng = np.random.default_rng(12)
    px, py = rng.uniform(0.3, 0.7, 200), rng.uniform(0.3, 0.7, 200)
    result = mls_interpolate(cells, px, py, volume, values, h, WENDLAND_C2, order=order, with_gradient=True)
    angle = rng.uniform(0, 2 * np.pi, px.size)
    differences = []
    shifts = (0.04, 0.02, 0.01)
    for shift in shifts:
        sx, sy = shift * h * np.cos(angle), shift * h * np.sin(angle)
        moved = shifted_values(result.values, result.gradient, sx, sy)
        fresh = mls_interpolate(cells, px + sx, py + sy, volume, values, h, WENDLAND_C2, order=order)
        differences.append(np.max(np.abs(moved[0] - fresh.values[0])))
        np.testing.assert_allclose(moved[1], 1.0 + 2.0 * (px + sx) - 3.0 * (py + sy), rtol=0, atol=1e-12)
    rate = np.polyfit(np.log(shifts), np.log(differences), 1)[0]
    assert rate == pytest.approx(2.0, abs=0.2)
    np.testing.assert_array_equal(shifted_values(result.values, result.gradient, 0 * px, 0 * py),
                                  result.values)
