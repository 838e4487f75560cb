"""SPHDomainSolution: MLS sampling of another SPH domain, two time levels, clamping."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.coupling.sph_domain import SPHDomainSolution
from hybrid.sph.kernels import kernel_value
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

DX = 0.05
C0 = 20.0


def linear(x, y, t=0.0):
    """A field linear in x, y and t for p, u, v."""
    return (2.0 + 0.3 * x - 0.7 * y + 0.4 * t,
            -1.0 + 1.1 * x + 0.2 * y - 0.9 * t,
            0.5 - 0.6 * x + 0.8 * y + 1.3 * t)


def make_domain(n=20, box=None, disorder=0.2, seed=1, ghost_patch=True):
    """A lattice of FLUID particles on [0, n dx]^2, disordered, with a ghost patch whose
    values are nonsense (they must never be donors)."""
    rng = np.random.default_rng(seed)
    coords = (np.arange(n) + 0.5) * DX
    x, y = (a.ravel() for a in np.meshgrid(coords, coords))
    x = x + disorder * DX * rng.uniform(-1, 1, x.size)
    y = y + disorder * DX * rng.uniform(-1, 1, y.size)
    kind = np.full(x.size, int(ParticleKind.FLUID), np.int8)
    if ghost_patch:
        patch = (x > 0.3) & (x < 0.6) & (y > 0.3) & (y < 0.6) & (rng.uniform(size=x.size) < 0.3)
        kind[patch] = int(ParticleKind.GHOST)
    rho = 1.0 + 0.01 * rng.uniform(size=x.size)
    particles = Particles.from_arrays(x=x, y=y, rho=rho, m=rho * DX * DX, kind=kind)
    params = SPHParameters(dx=DX, c0=C0, velocity_scale=1.0, box=box or Box())
    model = SPHModel(particles, params)
    set_fields(model, 0.0)
    return model


def set_fields(model, t):
    pa = model.particles
    p, u, v = linear(pa.x, pa.y, t)
    fluid = pa.kind == ParticleKind.FLUID
    pa.p[:] = np.where(fluid, p, 1e6)
    pa.u[:] = np.where(fluid, u, -1e6)
    pa.v[:] = np.where(fluid, v, 1e6)
    model.time = t


def interior_points(count=200, seed=3, lo=0.25, hi=0.75):
    rng = np.random.default_rng(seed)
    return rng.uniform(lo, hi, count), rng.uniform(lo, hi, count)


def test_linear_field_is_sampled_exactly_and_ghosts_are_never_donors():
    model = make_domain()
    solution = SPHDomainSolution(model)
    x, y = interior_points()
    sample = solution.sample(x, y, 0.0)
    p, u, v = linear(x, y)
    assert solution.shepard_points == 0
    np.testing.assert_allclose(sample.p, p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sample.u, u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sample.v, v, rtol=0, atol=1e-12)


def test_periodic_donor_wraps_points_and_neighbours():
    n = 20
    box = Box(0.0, n * DX, None, None, periodic_x=True)
    model = make_domain(n=n, box=box, ghost_patch=False)
    pa = model.particles
    # linear in y and periodic in x: the wrap must not show
    pa.p[:] = 1.0 + 2.0 * pa.y
    pa.u[:] = 0.5 - pa.y
    pa.v[:] = 0.25 * pa.y
    solution = SPHDomainSolution(model)
    y = np.linspace(0.3, 0.7, 9)
    for x in (0.0, 0.01, n * DX - 0.01, n * DX + 0.02, -0.03):
        sample = solution.sample(np.full(y.size, x), y, 0.0)
        np.testing.assert_allclose(sample.p, 1.0 + 2.0 * y, atol=1e-12)
        np.testing.assert_allclose(sample.u, 0.5 - y, atol=1e-12)
        np.testing.assert_allclose(sample.v, 0.25 * y, atol=1e-12)


def test_time_interpolation_is_exact_for_a_field_linear_in_time_and_clamps_outside():
    model = make_domain()
    t0, t1 = 0.2, 0.45
    set_fields(model, t0)
    solution = SPHDomainSolution(model)
    # the donor moves between the levels: each level is sampled at its own positions
    rng = np.random.default_rng(7)
    pa = model.particles
    pa.x[:] += 0.2 * DX * rng.uniform(-1, 1, pa.n)
    pa.y[:] += 0.2 * DX * rng.uniform(-1, 1, pa.n)
    set_fields(model, t1)
    solution.capture()
    assert solution.times == (t0, t1)
    x, y = interior_points(count=50)
    for t in (t0, 0.3, 0.41, t1):
        sample = solution.sample(x, y, t)
        expected = linear(x, y, t)
        for got, want in zip(sample, expected):
            np.testing.assert_allclose(got, want, atol=1e-12)
    for t, level in ((t0 - 1.0, t0), (t1 + 0.5, t1)):
        sample = solution.sample(x, y, t)
        for got, want in zip(sample, linear(x, y, level)):
            np.testing.assert_allclose(got, want, atol=1e-12)


def _reference_mls(px, py, x, y, volume, values, h, kernel_id):
    """Plain numpy first-order MLS (no Shepard fallback) at one point."""
    rx = (x - px) / h
    ry = (y - py) / h
    w = np.array([kernel_value(math.hypot(a * h, b * h), h, kernel_id) for a, b in zip(rx, ry)]) * volume
    basis = np.vstack([np.ones_like(rx), rx, ry])
    moment = (basis * w) @ basis.T
    rhs = (basis * w) @ values.T
    return np.linalg.solve(moment, rhs)[0]


def test_matches_a_plain_numpy_reference_on_a_nonlinear_field_between_levels():
    model = make_domain(seed=5)
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID

    def fields(t):
        return np.vstack([np.sin(3 * pa.x + t), np.cos(2 * pa.y) * (1 + t), pa.x * pa.y - t])

    values0 = fields(0.0)
    pa.p[:], pa.u[:], pa.v[:] = values0
    model.time = 0.0
    solution = SPHDomainSolution(model)
    snapshot0 = (pa.x[fluid].copy(), pa.y[fluid].copy(), (pa.m / pa.rho)[fluid].copy(), values0[:, fluid])
    pa.x[:] += 0.01
    pa.rho[:] *= 1.002
    values1 = fields(1.0)
    pa.p[:], pa.u[:], pa.v[:] = values1
    model.time = 1.0
    solution.capture()
    snapshot1 = (pa.x[fluid].copy(), pa.y[fluid].copy(), (pa.m / pa.rho)[fluid].copy(), values1[:, fluid])
    x, y = interior_points(count=12, seed=11)
    t = 0.35
    sample = np.vstack(solution.sample(x, y, t))
    params = model.params
    for i in range(x.size):
        ref = np.zeros(3)
        for snap, weight in ((snapshot0, 1 - t), (snapshot1, t)):
            px, py, vol, vals = snap
            near = np.hypot(px - x[i], py - y[i]) < params.radius
            ref += weight * _reference_mls(px[near], py[near], x[i], y[i], vol[near], vals[:, near],
                                           params.h, params.kernel_id)
        np.testing.assert_allclose(sample[:, i], ref, rtol=1e-10, atol=1e-12)


def test_levels_keep_the_two_newest_and_a_capture_at_the_same_time_replaces():
    model = make_domain(ghost_patch=False)
    solution = SPHDomainSolution(model)
    set_fields(model, 0.0)
    model.particles.u[:] += 1.0
    solution.capture()
    assert solution.times == (0.0,)
    x, y = interior_points(count=5)
    np.testing.assert_allclose(solution.sample(x, y, 0.0).u, linear(x, y)[1] + 1.0, atol=1e-12)
    for t in (1.0, 2.0, 3.0):
        set_fields(model, t)
        solution.capture()
    assert solution.times == (2.0, 3.0)


def test_bad_use_raises_value_error():
    model = make_domain(ghost_patch=False)
    solution = SPHDomainSolution(model, capture_now=False)
    with pytest.raises(ValueError, match="no captured level"):
        solution.sample(np.array([0.5]), np.array([0.5]), 0.0)
    solution.capture()
    with pytest.raises(ValueError, match="no FLUID donor"):
        solution.sample(np.array([5.0]), np.array([5.0]), 0.0)
    with pytest.raises(ValueError, match="equal length"):
        solution.sample(np.array([0.5, 0.6]), np.array([0.5]), 0.0)
    model.time = -1.0
    with pytest.raises(ValueError, match="older than the newest level"):
        solution.capture()
    with pytest.raises(ValueError, match="min_rcond"):
        SPHDomainSolution(model, min_rcond=1.5)
    with pytest.raises(ValueError, match="SPHModel"):
        SPHDomainSolution(object())


def test_extrapolation_past_the_newest_level_is_exact_for_a_field_linear_in_time():
    model = make_domain()
    set_fields(model, 1.0)
    solution = SPHDomainSolution(model, extrapolate=True)
    set_fields(model, 1.5)
    solution.capture()
    x, y = interior_points(count=30)
    for t in (1.5, 1.6, 2.0):
        for got, want in zip(solution.sample(x, y, t), linear(x, y, t)):
            np.testing.assert_allclose(got, want, atol=1e-12)
    # at most one level spacing ahead, and never before the oldest level
    for t, held in ((3.0, 2.0), (0.0, 1.0)):
        for got, want in zip(solution.sample(x, y, t), linear(x, y, held)):
            np.testing.assert_allclose(got, want, atol=1e-12)


def test_exported_levels_sample_identically_after_import():
    model = make_domain(seed=9)
    set_fields(model, 0.0)
    solution = SPHDomainSolution(model, extrapolate=True)
    model.particles.x[:] += 0.003
    set_fields(model, 0.5)
    solution.capture()
    copy = SPHDomainSolution(model, capture_now=False, extrapolate=True)
    copy.import_levels({k: v.copy() for k, v in solution.export_levels().items()})
    assert copy.times == solution.times
    x, y = interior_points(count=40, seed=2)
    for t in (0.0, 0.2, 0.5, 0.8):
        for a, b in zip(solution.sample(x, y, t), copy.sample(x, y, t)):
            assert a.tobytes() == b.tobytes()
    with pytest.raises(ValueError, match="inconsistent shapes"):
        copy.import_levels({"level0.time": np.array([0.0]), "level0.x": np.zeros(3), "level0.y": np.zeros(3),
                            "level0.volume": np.zeros(3), "level0.values": np.zeros((3, 2))})


def test_repeated_samples_of_a_level_are_reused_and_a_new_capture_is_read_afresh():
    model = make_domain()
    solution = SPHDomainSolution(model)
    x, y = interior_points()
    first = solution.sample(x, y, 0.0)
    again = solution.sample(x.copy(), y.copy(), 0.0)
    np.testing.assert_array_equal(first.u, again.u)
    # other points are interpolated, not taken from the memo
    other = solution.sample(x[::-1].copy(), y[::-1].copy(), 0.0)
    np.testing.assert_allclose(other.u, first.u[::-1], rtol=1e-12)
    # a new capture (the fields moved on in time) is sampled afresh at the same points
    set_fields(model, 0.5)
    solution.capture()
    later = solution.sample(x, y, 0.5)
    np.testing.assert_allclose(later.p, linear(x, y, 0.5)[0], rtol=1e-10)
    assert not np.allclose(later.p, first.p)


def test_second_order_sampling_takes_the_curvature_of_a_channel_profile():
    """u = 4 y (1 - y) on the donor: the first-order fit is low by about sigma^2 |u''| / 2,
    the second-order one exact (the Poiseuille pair's ghosts)."""
    model = make_domain(ghost_patch=False)
    pa = model.particles
    pa.u[:] = 4.0 * pa.y * (1.0 - pa.y)
    x, y = interior_points(50)
    exact = 4.0 * y * (1.0 - y)
    first = SPHDomainSolution(model).sample(x, y, 0.0).u
    second = SPHDomainSolution(model, mls_order=2).sample(x, y, 0.0).u
    np.testing.assert_allclose(second, exact, rtol=0, atol=1e-11)
    assert np.all(first < exact - 1e-3)
    with pytest.raises(ValueError, match="mls_order=3 must be 1 or 2"):
        SPHDomainSolution(model, mls_order=3)


def test_points_that_moved_a_little_reuse_the_levels_fit_moved_by_its_gradient():
    model = make_domain()
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    pa.u[:] = np.where(fluid, np.sin(3.0 * pa.x) * np.cos(2.0 * pa.y), -1e6)
    h = model.params.h
    solution = SPHDomainSolution(model, refit_shift=0.1)
    fresh = SPHDomainSolution(model)
    x, y = interior_points()
    first = solution.sample(x, y, 0.0)
    assert (solution.fits, solution.fit_reuses) == (1, 0)
    np.testing.assert_allclose(first.u, fresh.sample(x, y, 0.0).u, rtol=1e-12)
    rng = np.random.default_rng(4)
    moved_x = x + 0.05 * h * rng.uniform(-1, 1, x.size)
    moved_y = y + 0.05 * h * rng.uniform(-1, 1, x.size)
    moved = solution.sample(moved_x, moved_y, 0.0)
    assert (solution.fits, solution.fit_reuses) == (1, 1)
    # the linear p is carried exactly; of u's change over the shift the gradient takes all
    # but the second-order part, |s| |u''| / (2 |grad u|) ~ 0.01 of it at |s| <= 0.07 h
    # (second order in the shift: tests/test_mls.py)
    np.testing.assert_allclose(moved.p, linear(moved_x, moved_y)[0], rtol=1e-12)
    new_fit = fresh.sample(moved_x, moved_y, 0.0).u
    assert 0 < np.max(np.abs(moved.u - new_fit)) < 0.03 * np.max(np.abs(new_fit - first.u))
    # farther than refit_shift h, another count of points, or a new capture: a new fit
    solution.sample(x + 0.2 * h, y, 0.0)
    assert solution.fits == 2
    solution.sample(x[:-1], y[:-1], 0.0)
    assert solution.fits == 3
    solution.capture()
    solution.sample(x, y, 0.0)
    assert (solution.fits, solution.fit_reuses) == (4, 1)
    with pytest.raises(ValueError, match=r"refit_shift=0.6 must be in \[0, 0.5\]"):
        SPHDomainSolution(model, refit_shift=0.6)
