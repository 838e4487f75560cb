"""AnalyticSolution and LinearField: protocol, broadcasting, and input/output checks."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.solutions.analytic import AnalyticSolution, LinearField, as_sample_points
from hybrid.protocol import ExternalSolution, FieldSample


def taylor_green(x, y, t, nu=0.01):
    decay = np.exp(-2.0 * nu * t)
    u = np.sin(x) * np.cos(y) * decay
    v = -np.cos(x) * np.sin(y) * decay
    p = 0.25 * (np.cos(2 * x) + np.cos(2 * y)) * decay**2
    return p, u, v


def test_wrapped_callable_is_an_external_solution_and_matches_the_formula():
    solution = AnalyticSolution(taylor_green)
    assert isinstance(solution, ExternalSolution)
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 2 * np.pi, 50)
    y = rng.uniform(0, 2 * np.pi, 50)
    sample = solution.sample(x, y, 0.7)
    assert isinstance(sample, FieldSample)
    p, u, v = taylor_green(x, y, 0.7)
    np.testing.assert_array_equal(sample.p, p)
    np.testing.assert_array_equal(sample.u, u)
    np.testing.assert_array_equal(sample.v, v)
    for component in sample:
        assert component.shape == (50,) and component.dtype == np.float64


def test_scalar_coordinates_and_scalar_components_broadcast():
    solution = AnalyticSolution(lambda x, y, t: (1.5, x + y, 0.0))
    sample = solution.sample(2.0, np.array([0.0, 1.0, 2.0]), 0.0)
    np.testing.assert_array_equal(sample.p, [1.5, 1.5, 1.5])
    np.testing.assert_array_equal(sample.u, [2.0, 3.0, 4.0])
    np.testing.assert_array_equal(sample.v, [0.0, 0.0, 0.0])


def test_callable_cannot_modify_the_callers_arrays():
    def destructive(x, y, t):
        x *= 0.0
        return x, x, x

    x = np.array([1.0, 2.0])
    AnalyticSolution(destructive).sample(x, np.array([0.0, 0.0]), 0.0)
    np.testing.assert_array_equal(x, [1.0, 2.0])


@pytest.mark.parametrize(
    "x, y, message",
    [
        (np.zeros(3), np.zeros(4), "equal lengths"),
        (np.zeros((2, 2)), np.zeros(4), "1-D"),
        (np.array([0.0, np.nan]), np.zeros(2), "finite"),
        (np.zeros(2), np.array([np.inf, 0.0]), "finite"),
    ],
)
def test_bad_coordinates_raise(x, y, message):
    with pytest.raises(ValueError, match=message):
        as_sample_points(x, y)
    with pytest.raises(ValueError, match=message):
        AnalyticSolution(taylor_green).sample(x, y, 0.0)


@pytest.mark.parametrize("t", [np.nan, np.inf, "soon", None])
def test_bad_time_raises(t):
    with pytest.raises(ValueError, match="t must be"):
        AnalyticSolution(taylor_green).sample(np.zeros(2), np.zeros(2), t)


@pytest.mark.parametrize(
    "function, message",
    [
        (lambda x, y, t: (x, y), "must return \\(p, u, v\\)"),
        (lambda x, y, t: 3.0, "triple"),
        (lambda x, y, t: (x[:-1], x, x), "p of shape \\(2,\\)"),
        (lambda x, y, t: (x, np.stack([x, y]), y), "u of shape \\(2, 3\\)"),
        (lambda x, y, t: (x, y, x / 0.0), "non-finite v"),
    ],
)
def test_wrong_output_raises_with_the_component_named(function, message):
    solution = AnalyticSolution(function)
    with np.errstate(divide="ignore", invalid="ignore"):
        with pytest.raises(ValueError, match=message):
            solution.sample(np.array([1.0, 2.0, 3.0]), np.array([0.0, 1.0, 2.0]), 0.0)


def test_non_callable_is_rejected():
    with pytest.raises(ValueError, match="callable"):
        AnalyticSolution(3.0)


def test_linear_field_against_its_formula_and_is_exact_for_first_order_interpolation():
    field = LinearField(
        p0=2.0, grad_p=(0.5, -1.0), u0=-1.0, grad_u=(3.0, 0.25), v0=0.5, grad_v=(-2.0, 1.0),
        origin=(1.0, -1.0),
    )
    assert isinstance(field, ExternalSolution)
    rng = np.random.default_rng(7)
    x = rng.uniform(-2, 2, 40)
    y = rng.uniform(-2, 2, 40)
    sample = field.sample(x, y, 5.0)
    np.testing.assert_allclose(sample.p, 2.0 + 0.5 * (x - 1) - 1.0 * (y + 1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(sample.u, -1.0 + 3.0 * (x - 1) + 0.25 * (y + 1), rtol=0, atol=1e-14)
    np.testing.assert_allclose(sample.v, 0.5 - 2.0 * (x - 1) + 1.0 * (y + 1), rtol=0, atol=1e-14)
    # Bilinear interpolation from the corners of any cell reproduces a linear field.
    corners_x = np.array([0.2, 0.9, 0.2, 0.9])
    corners_y = np.array([-0.3, -0.3, 0.4, 0.4])
    corner = field.sample(corners_x, corners_y, 0.0)
    sx, sy = 0.3, 0.8
    weights = np.array([(1 - sx) * (1 - sy), sx * (1 - sy), (1 - sx) * sy, sx * sy])
    point = field.sample(0.2 + sx * 0.7, -0.3 + sy * 0.7, 0.0)
    for a, b in zip(corner, point):
        np.testing.assert_allclose(weights @ a, b[0], rtol=0, atol=1e-13)


def test_linear_field_does_not_depend_on_time():
    field = LinearField(p0=1.0, grad_p=(1.0, 2.0))
    a = field.sample([0.3, 0.7], [0.1, 0.2], 0.0)
    b = field.sample([0.3, 0.7], [0.1, 0.2], 100.0)
    for first, second in zip(a, b):
        np.testing.assert_array_equal(first, second)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"grad_p": (1.0,)}, "grad_p must be a pair"),
        ({"grad_u": (1.0, np.nan)}, "grad_u must be finite"),
        ({"v0": np.inf}, "v0 must be finite"),
        ({"origin": (0.0, 0.0, 0.0)}, "origin must be a pair"),
    ],
)
def test_linear_field_rejects_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LinearField(**kwargs)
