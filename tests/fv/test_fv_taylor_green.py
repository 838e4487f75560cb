"""Periodic Taylor-Green vortex: second order in space and time, divergence-free, reuse
of the AMG hierarchy, bit-for-bit restart."""
import math

import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv.analysis import fitted_order, pressure_errors, solved_velocities, velocity_errors
from hybrid.fv.solvers import PoissonSolver

L = 2.0 * math.pi
PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}
EXPECTED_ORDER = 2.0
ORDER_TOLERANCE = 0.1


def _run(n, nu, t_end, steps=None, cfl=0.5, **options):
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (L, L), (n, n), PERIODIC)], nu=nu, **options)
    if steps is None:
        steps = int(math.ceil(t_end / (cfl * L / n)))
    dt = t_end / steps
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))
    for _ in range(steps):
        layout.step(dt)
    return layout, exact, dt


def test_space_convergence_is_second_order():
    nu, t_end = 0.1, 0.5
    spacings, eu, ep = [], [], []
    for n in (16, 32, 64):
        layout, exact, dt = _run(n, nu, t_end, poisson_tol=1e-12)
        spacings.append(L / n)
        eu.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).max)
        ep.append(pressure_errors(layout, lambda x, y: exact.pressure(x, y, t_end - 0.5 * dt)).max)
    assert fitted_order(spacings, eu) >= EXPECTED_ORDER - ORDER_TOLERANCE
    assert fitted_order(spacings, ep) >= EXPECTED_ORDER - ORDER_TOLERANCE


@pytest.mark.parametrize("convection", ["adams-bashforth", "predictor-corrector"])
def test_time_convergence_is_second_order(convection):
    nu, t_end, n = 0.5, 1.0, 16
    reference, _, _ = _run(n, nu, t_end, steps=320, poisson_tol=1e-13, helmholtz_tol=1e-13,
                           convection=convection)
    u_ref = solved_velocities(reference)
    p_ref = reference.runtime(0).p_level.ravel()[reference.runtime(0).topo.cells.active_flat]
    dts, eu, ep = [], [], []
    for steps in (10, 20, 40):
        layout, _, dt = _run(n, nu, t_end, steps=steps, poisson_tol=1e-13, helmholtz_tol=1e-13,
                             convection=convection)
        rt = layout.runtime(0)
        p = rt.p_level.ravel()[rt.topo.cells.active_flat]
        dts.append(dt)
        eu.append(np.abs(solved_velocities(layout) - u_ref).max())
        ep.append(np.abs((p - p.mean()) - (p_ref - p_ref.mean())).max())
    assert fitted_order(dts, eu) >= EXPECTED_ORDER - ORDER_TOLERANCE
    assert fitted_order(dts, ep) >= EXPECTED_ORDER - ORDER_TOLERANCE


def test_projection_leaves_divergence_at_round_off():
    layout, _, _ = _run(32, 0.05, 0.3, poisson_tol=1e-12)
    diag = layout.diagnostics()
    assert diag["max_div"] < 1e-10
    assert diag["poisson_residual"] <= 1e-12


def test_kinetic_energy_decays_at_the_exact_rate():
    nu, t_end = 0.1, 1.0
    layout, exact, _ = _run(32, nu, t_end)
    # kinetic energy of the vortex on [0, 2 pi]^2: pi^2 F(t)^2 (rho0 = 1). The five-point
    # Laplacian damps sin(x) modes faster by a relative h^2 / 12, so the energy is off by
    # about 4 nu t h^2 / 12 = 1.3e-3 at n = 32.
    expected = math.pi**2 * exact.decay(t_end) ** 2
    assert layout.diagnostics()["kinetic_energy"] == pytest.approx(expected, rel=2e-3)


@pytest.mark.parametrize("method", ["amg", "direct"])
def test_poisson_solver_is_set_up_once_per_layout(method):
    before = PoissonSolver.setups_total
    layout, exact, dt = _run(16, 0.1, 0.2, poisson_method=method)
    assert layout.runtime(0).poisson.method == ("direct" if method == "direct" else "ruge_stuben")
    after_first_run = PoissonSolver.setups_total
    assert after_first_run - before == 1
    for _ in range(25):
        layout.step(dt)
    assert PoissonSolver.setups_total == after_first_run
    assert layout.runtime(0).poisson.setups == 1
    # changing the layout (a new external fringe) is a new layout: one new hierarchy
    layout.set_external_fringe(0, np.pad(np.ones((2, 2), bool), ((3, 11), (3, 11))), exact)
    assert PoissonSolver.setups_total == after_first_run + 1


def test_restart_from_state_arrays_is_bit_for_bit():
    nu = 0.1
    layout, exact, dt = _run(16, nu, 0.1, steps=4)
    state = layout.state_arrays()
    time, count = layout.time, layout.step_count
    for _ in range(5):
        layout.step(dt)
    other = FVLayout([FVBlock("box", (0.0, 0.0), (L, L), (16, 16), PERIODIC)], nu=nu)
    other.load_state(state, time, count)
    for _ in range(5):
        other.step(dt)
    np.testing.assert_array_equal(solved_velocities(other), solved_velocities(layout))
    np.testing.assert_array_equal(other.runtime(0).p, layout.runtime(0).p)
    assert other.time == layout.time and other.step_count == layout.step_count


def test_direct_and_amg_poisson_solves_give_the_same_flow():
    # the same steps with both solvers, the CG run to 1e-12: the two agree to its tolerance,
    # and the direct one's divergence is at round-off
    direct, exact, _ = _run(24, 0.1, 0.3, poisson_method="direct")
    amg, _, _ = _run(24, 0.1, 0.3, poisson_method="amg", poisson_tol=1e-12)
    for name in ("u", "v"):
        a = getattr(direct.runtime(0), name)
        b = getattr(amg.runtime(0), name)
        assert np.max(np.abs(a - b)) < 1e-9
    assert direct.diagnostics()["max_div"] < 1e-11
    with pytest.raises(ValueError, match="poisson_method"):
        FVLayout([FVBlock("box", (0.0, 0.0), (L, L), (8, 8), PERIODIC)], nu=0.1, poisson_method="lu")
