"""The velocity gradient of the diagnostics (vorticity, enstrophy): first order (renormalised)
and second and third order (least squares), against a plain numpy reference, on polynomial
fields, and on the standing wave's surface layer at Re = 500 against its exact enstrophy."""
import numpy as np
import pytest

from hybrid.cases.standing_wave import make_standing_wave
from hybrid.solutions.standing_wave import StandingWaveReference
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles
from sph_reference import reference_velocity_gradient

DX = 0.05


def _patch(rng, fields, jitter=0.3, periodic=False, n=16):
    """A jittered n x n patch: periodic both ways, or with free edges all round."""
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    x = (i.ravel() + 0.5) * DX + jitter * DX * rng.uniform(-1, 1, n * n)
    y = (j.ravel() + 0.5) * DX + jitter * DX * rng.uniform(-1, 1, n * n)
    u, v = fields(x, y)
    kind = np.zeros(n * n, np.int8)
    kind[rng.choice(n * n, 12, replace=False)] = ParticleKind.GHOST
    kind[rng.choice(np.flatnonzero(kind == ParticleKind.FLUID), 8, replace=False)] = ParticleKind.FROZEN
    rho = 1.0 + 0.01 * rng.uniform(-1, 1, n * n)
    particles = Particles.from_arrays(x=x, y=y, u=u, v=v, rho=rho, m=rho * DX * DX, kind=kind)
    box = Box(0.0, n * DX, 0.0, n * DX, periodic_x=True, periodic_y=True) if periodic else Box()
    params = SPHParameters(dx=DX, c0=10.0, velocity_scale=1.0, h_over_dx=2.0, box=box)
    return particles, params


def _quadratic(x, y):
    return (0.3 + 1.2 * x - 0.7 * y + 2.0 * x * x - 1.5 * x * y + 0.8 * y * y,
            -0.2 + 0.4 * x + 0.9 * y - 1.1 * x * x + 0.6 * x * y - 2.2 * y * y)


def _quadratic_gradient(x, y):
    return np.stack([1.2 + 4.0 * x - 1.5 * y, -0.7 - 1.5 * x + 1.6 * y,
                     0.4 - 2.2 * x + 0.6 * y, 0.9 + 0.6 * x - 4.4 * y], axis=1)


def _fits_on_free_patch(seed, fields, gradient, orders):
    """Positions, exact gradient and the model's gradient of each order at the non-FROZEN
    particles of a jittered patch with free edges carrying ``fields``."""
    particles, params = _patch(np.random.default_rng(seed), fields)
    model = SPHModel(particles, params)
    active = particles.kind != ParticleKind.FROZEN
    x, y = particles.x[active], particles.y[active]
    return x, y, gradient(x, y), {order: model.velocity_gradient(order)[active] for order in orders}


def _edge(x, y):
    """Within a spacing of the 16 x 16 patch's free edges."""
    return (np.minimum(x, y) < DX) | (np.maximum(x, y) > 15 * DX)


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("periodic", [False, True])
def test_gradient_equals_numpy_reference(order, periodic):
    rng = np.random.default_rng(5)
    random_fields = lambda x, y: (rng.normal(0, 0.5, x.size), rng.normal(0, 0.5, x.size))  # noqa: E731
    particles, params = _patch(rng, random_fields, periodic=periodic)
    expected = reference_velocity_gradient(particles, params, order)
    grad = SPHModel(particles, params).velocity_gradient(order)
    active = particles.kind != ParticleKind.FROZEN
    np.testing.assert_allclose(grad[active], expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_second_order_is_exact_for_a_quadratic_field_up_to_the_free_edges():
    """Exact (to round-off) at every particle whose fit is usable, the free edges and
    corners included; the first-order gradient is off by O(h) there and O(h^2) inside."""
    x, y, exact, grads = _fits_on_free_patch(9, _quadratic, _quadratic_gradient, (1, 2))
    np.testing.assert_allclose(grads[2], exact, rtol=0, atol=1e-9)
    assert np.abs(grads[1] - exact)[_edge(x, y)].max() > 0.05


def _cubic(x, y):
    u, v = _quadratic(x, y)
    return (u + 1.3 * x ** 3 - 0.9 * x * x * y + 2.1 * x * y * y - 0.6 * y ** 3,
            v - 0.8 * x ** 3 + 1.7 * x * x * y - 0.5 * x * y * y + 1.4 * y ** 3)


def _cubic_gradient(x, y):
    return _quadratic_gradient(x, y) + np.stack([
        3.9 * x * x - 1.8 * x * y + 2.1 * y * y, -0.9 * x * x + 4.2 * x * y - 1.8 * y * y,
        -2.4 * x * x + 3.4 * x * y - 0.5 * y * y, 1.7 * x * x - 1.0 * x * y + 4.2 * y * y], axis=1)


def test_third_order_is_exact_for_a_cubic_field_up_to_the_free_edges():
    """The degree-3 fit is exact wherever it is usable, free edges included; its moment
    matrix's rcond is ~5e-3 inside, 1e-4 on an edge and 4e-5 at a corner against the 1e-5
    floor, so only a corner particle jittered outwards (rcond 4e-6 here) takes the
    second-order value, which is not exact for a cubic."""
    x, y, exact, grads = _fits_on_free_patch(11, _cubic, _cubic_gradient, (2, 3))
    third, second = grads[3], grads[2]
    fitted = np.abs(third - exact).max(axis=1) < 1e-8
    corner = (np.minimum(x, 16 * DX - x) < DX) & (np.minimum(y, 16 * DX - y) < DX)
    assert fitted.sum() >= fitted.size - 2 and np.all(corner[~fitted])
    np.testing.assert_array_equal(third[~fitted], second[~fitted])
    assert np.abs(second - exact)[_edge(x, y)].max() > 1e-3


def test_orders_refuse_anything_else():
    rng = np.random.default_rng(1)
    particles, params = _patch(rng, _quadratic, periodic=True)
    model = SPHModel(particles, params)
    for order in (0, 4):
        with pytest.raises(ValueError, match="order"):
            model.velocity_gradient(order)
        with pytest.raises(ValueError, match="vorticity_order"):
            SPHParameters(dx=DX, c0=10.0, velocity_scale=1.0, vorticity_order=order)


@pytest.mark.slow
def test_standing_wave_surface_layer_enstrophy():
    """The exact Re = 500 field (t = 1.4, the enstrophy's largest peak) put on the settled
    tank's lattice, h/dx = 2.5: the enstrophy of the second-order gradient converges on the
    reference (7 % low at lambda/dx = 50, within 2 % at 100), the first-order one stays far
    below (the layer, 1.6 h thick at 100, is smoothed away)."""
    reference = StandingWaveReference(500.0)
    t = 1.4
    ratios = {}
    for n in (50, 100):
        model = make_standing_wave(n, 500.0, h_over_dx=2.5, settle_time=0.0).model
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        pa.u[fluid], pa.v[fluid] = reference.velocity(pa.x[fluid], np.clip(pa.y[fluid], -0.5, 0.0), t)
        volume = pa.m[fluid] / pa.rho[fluid]
        for order in (1, 2):
            omega = model.vorticity(order)[fluid]
            ratios[n, order] = float(np.sum(volume * omega * omega)) / reference.enstrophy(t)
    assert abs(ratios[100, 2] - 1.0) < 0.02
    assert abs(ratios[100, 2] - 1.0) < 0.5 * abs(ratios[50, 2] - 1.0)
    assert ratios[100, 1] < 0.8 and ratios[50, 1] < 0.5


@pytest.mark.slow
def test_standing_wave_enstrophy_history_of_the_exact_field():
    """The exact Re = 500 field of every t = 0.25, 0.5, ..., 10 on the tank's lattice
    (h/dx = 2.5): the relative L2 error of the enstrophy history. Near the enstrophy's
    minima the vorticity sits below the surface in a layer a quadratic cannot follow over
    the kernel (at t = 0.75 the second-order gradient keeps 73 % at lambda/dx = 100, the
    third-order one 94 %): over the history 19.5 / 4.0 % (second order) and 8.0 / 1.3 %
    (third order) at lambda/dx = 50 / 100."""
    reference = StandingWaveReference(500.0)
    times = np.arange(0.25, 10.0 + 1e-9, 0.25)
    exact = reference.enstrophy(times)
    errors = {}
    for n in (50, 100):
        model = make_standing_wave(n, 500.0, h_over_dx=2.5, settle_time=0.0).model
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        volume = pa.m[fluid] / pa.rho[fluid]
        values = {2: [], 3: []}
        for t in times:
            pa.u[fluid], pa.v[fluid] = reference.velocity(pa.x[fluid], np.clip(pa.y[fluid], -0.5, 0.0), t)
            for order in values:
                values[order].append(np.sum(volume * model.vorticity(order)[fluid] ** 2))
        for order, z in values.items():
            errors[n, order] = float(np.linalg.norm(np.array(z) - exact) / np.linalg.norm(exact))
    assert errors[100, 3] < 0.02 and errors[100, 3] < 0.5 * errors[100, 2]
    assert errors[100, 3] < 0.25 * errors[50, 3]
