"""Taylor-Green vortex: the exact solution, and the SPH decay rate converging with resolution."""
import math

import numpy as np
import pytest

from hybrid.cases.taylor_green import make_taylor_green
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.protocol import ExternalSolution


@pytest.mark.parametrize("solution", [
    TaylorGreenSolution(velocity=1.3, period=1.0, nu=0.02),
    TaylorGreenSolution.from_length_scale(0.5, velocity=0.7, nu=0.05),
])
def test_exact_solution_satisfies_incompressible_navier_stokes(solution):
    assert isinstance(solution, ExternalSolution)
    rng = np.random.default_rng(0)
    x = rng.uniform(0, solution.period, 50)
    y = rng.uniform(0, solution.period, 50)
    t = 0.3
    e = 1e-5 * solution.period
    et = 1e-5

    def field(xx, yy, tt):
        s = solution.sample(xx, yy, tt)
        return s.u, s.v, s.p

    u, v, p = field(x, y, t)
    ux = (field(x + e, y, t)[0] - field(x - e, y, t)[0]) / (2 * e)
    uy = (field(x, y + e, t)[0] - field(x, y - e, t)[0]) / (2 * e)
    vx = (field(x + e, y, t)[1] - field(x - e, y, t)[1]) / (2 * e)
    vy = (field(x, y + e, t)[1] - field(x, y - e, t)[1]) / (2 * e)
    px = (field(x + e, y, t)[2] - field(x - e, y, t)[2]) / (2 * e)
    py = (field(x, y + e, t)[2] - field(x, y - e, t)[2]) / (2 * e)
    ut = (field(x, y, t + et)[0] - field(x, y, t - et)[0]) / (2 * et)
    vt = (field(x, y, t + et)[1] - field(x, y, t - et)[1]) / (2 * et)

    def laplacian(index):
        centre = field(x, y, t)[index]
        return ((field(x + e, y, t)[index] + field(x - e, y, t)[index]
                 + field(x, y + e, t)[index] + field(x, y - e, t)[index] - 4 * centre) / e ** 2)

    scale = solution.velocity_scale ** 2 / solution.period
    np.testing.assert_allclose(ux + vy, 0, atol=1e-8 * solution.velocity_scale / solution.period)
    residual_u = ut + u * ux + v * uy + px / solution.rho0 - solution.nu * laplacian(0)
    residual_v = vt + u * vx + v * vy + py / solution.rho0 - solution.nu * laplacian(1)
    np.testing.assert_allclose(residual_u, 0, atol=1e-4 * scale)
    np.testing.assert_allclose(residual_v, 0, atol=1e-4 * scale)
    assert solution.amplitude(t) == pytest.approx(
        solution.velocity_scale * math.exp(-2 * solution.nu * (2 * math.pi / solution.period) ** 2 * t))


def _decay_rate_error(nx: int, t_end: float, **options) -> float:
    """Relative error of the decay rate fitted to log(E_k) / 2 over [0, t_end]."""
    model = make_taylor_green(nx, 100.0, **options)
    times, energy = [0.0], [model.diagnostics()["kinetic_energy"]]
    while model.time < t_end - 1e-12:
        model.step(min(model.stable_dt(), t_end - model.time))
        pa = model.particles
        times.append(model.time)
        energy.append(0.5 * np.sum(pa.m * (pa.u ** 2 + pa.v ** 2)))
    rate = -0.5 * np.polyfit(times, np.log(energy), 1)[0]
    return abs(rate - model.exact.decay_rate) / model.exact.decay_rate


@pytest.mark.parametrize("options", [
    # the default scheme from a disordered start, c0 = 20 U so that the O(Ma^2)
    # compressibility error stays below the discretisation error
    dict(perturbation=0.2, mach_factor=20.0),
    # with the viscous term normalised by the discrete second moment of the kernel
    dict(perturbation=0.2, mach_factor=20.0, viscosity_normalisation=True),
])
def test_decay_rate_error_falls_with_resolution(options):
    resolutions = [16, 24, 32]
    errors = [_decay_rate_error(nx, 0.5, **options) for nx in resolutions]
    assert errors[0] > errors[1] > errors[2]
    order = -np.polyfit(np.log(resolutions), np.log(errors), 1)[0]
    assert order > 1.0, (errors, order)


def test_builder_refuses_bad_input():
    with pytest.raises(ValueError, match="nx"):
        make_taylor_green(0, 100.0)
    with pytest.raises(ValueError, match="nx"):
        make_taylor_green(-4, 100.0)
    with pytest.raises(ValueError, match="re"):
        make_taylor_green(20, 0.0)
    with pytest.raises(ValueError, match="c0"):
        make_taylor_green(20, 100.0, mach_factor=5.0)
    with pytest.raises(ValueError, match="h_over_dx"):
        make_taylor_green(20, 100.0, h_over_dx=4.0)


def test_shifting_keeps_a_lattice_start_accurate():
    """Without shifting the lattice disorders and the error grows several times larger."""
    errors = {}
    for shifting in (False, True):
        model = make_taylor_green(24, 100.0, shifting=shifting)
        while model.time < 0.5 - 1e-12:
            model.step(min(model.stable_dt(), 0.5 - model.time))
        pa = model.particles
        speed = np.hypot(pa.u, pa.v)
        exact = model.exact.speed(pa.x, pa.y, model.time)
        errors[shifting] = np.mean(np.abs(speed - exact)) / np.mean(exact)
    assert errors[True] < 0.5 * errors[False]
