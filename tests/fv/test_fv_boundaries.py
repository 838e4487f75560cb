"""Boundary conditions against exact solutions: free-slip, no-slip, moving and prescribed
walls, gravity with the total pressure."""
import math

import numpy as np

from hybrid.fv import FVBlock, FVLayout, PrescribedVelocity
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv.analysis import fitted_order, velocity_errors


def _advance(layout, t_end, dt):
    steps = int(math.ceil(t_end / dt - 1e-9))
    for _ in range(steps):
        layout.step(t_end / steps)


def test_free_slip_channel_taylor_green_is_second_order():
    # the vortex with v = 0 and du/dy = 0 on y = 0, pi is exact under free-slip walls
    nu, t_end = 0.1, 0.5
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    spacings, errors = [], []
    for n in (16, 32, 64):
        block = FVBlock("channel", (0.0, 0.0), (2 * math.pi, math.pi), (n, n // 2),
                        {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "free_slip"})
        layout = FVLayout([block], nu=nu)
        layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                           pressure=lambda x, y: exact.pressure(x, y, 0.0))
        _advance(layout, t_end, 0.5 * block.dx)
        spacings.append(block.dx)
        errors.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).max)
    assert fitted_order(spacings, errors) >= 1.9


def test_couette_flow_reaches_the_linear_profile_to_round_off():
    # the three-point Laplacian with mirrored wall ghosts is exact for linear profiles;
    # dt keeps nu dt / dy^2 near 2, where Crank-Nicolson still damps the stiffest mode
    lid = PrescribedVelocity(lambda x, y, t: (np.full_like(x, 0.7), np.zeros_like(x)))
    block = FVBlock("couette", (0.0, 0.0), (1.0, 1.0), (8, 16),
                    {"left": "periodic", "right": "periodic", "bottom": "no_slip", "top": lid})
    layout = FVLayout([block], nu=1.0, max_dt=0.01)
    layout.set_initial()
    _advance(layout, 6.0, 0.008)
    err = velocity_errors(layout, lambda x, y: (0.7 * y, np.zeros_like(x)))
    assert err.max < 1e-9


def test_poiseuille_flow_converges_at_second_order():
    nu, u0, d = 1.0, 1.0, 1.0
    force = 8.0 * nu * u0 / d**2
    spacings, errors = [], []
    for n in (8, 16, 32):
        block = FVBlock("channel", (0.0, 0.0), (2 * d, d), (8, n),
                        {"left": "periodic", "right": "periodic", "bottom": "no_slip", "top": "no_slip"})
        layout = FVLayout([block], nu=nu, gravity=(force, 0.0), max_dt=0.02)
        layout.set_initial()
        _advance(layout, 4.0, 0.02)
        spacings.append(block.dy)
        errors.append(velocity_errors(layout, lambda x, y: (4 * u0 * (y / d) * (1 - y / d), 0 * x)).max)
    assert fitted_order(spacings, errors) >= 1.9


def test_prescribed_inflow_and_outflow_carry_a_uniform_stream():
    stream = PrescribedVelocity(lambda x, y, t: (np.full_like(x, 1.3), np.zeros_like(x)))
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (16, 8),
                    {"left": stream, "right": stream, "bottom": "free_slip", "top": "free_slip"})
    layout = FVLayout([block], nu=0.01)
    layout.set_initial(velocity=lambda x, y: (np.full_like(x, 1.3), np.zeros_like(x)))
    for _ in range(10):
        layout.step(layout.stable_dt())
    err = velocity_errors(layout, lambda x, y: (np.full_like(x, 1.3), np.zeros_like(x)))
    assert err.max < 1e-12


def test_hydrostatic_box_stays_at_rest_with_total_pressure():
    g, rho0 = 9.81, 1000.0
    block = FVBlock("tank", (0.0, -1.0), (1.0, 1.0), (12, 12),
                    {"left": "no_slip", "right": "no_slip", "bottom": "free_slip", "top": "no_slip"})
    layout = FVLayout([block], nu=1e-3, rho0=rho0, gravity=(0.0, -g), max_dt=0.01)
    layout.set_initial(pressure=lambda x, y: -rho0 * g * y)
    for _ in range(20):
        layout.step(0.01)
    assert velocity_errors(layout, lambda x, y: (0 * x, 0 * y)).max < 1e-10
    sample = layout.sample(np.array([0.5, 0.2]), np.array([-0.5, -0.9]), layout.time)
    np.testing.assert_allclose(sample.p, -rho0 * g * np.array([-0.5, -0.9]), rtol=1e-10)


def test_hydrostatic_pressure_builds_up_from_zero():
    # started with p = 0 the first pressure increment carries the whole hydrostatic field
    g = 2.0
    block = FVBlock("tank", (0.0, 0.0), (1.0, 2.0), (8, 16),
                    {"left": "free_slip", "right": "free_slip", "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout([block], nu=0.1, gravity=(0.0, -g), max_dt=0.01)
    layout.set_initial()
    for _ in range(30):
        layout.step(0.01)
    y = np.linspace(0.2, 1.8, 5)
    p = layout.sample(np.full(5, 0.5), y, layout.time).p
    np.testing.assert_allclose(np.diff(p) / np.diff(y), -g, rtol=1e-8)
    assert velocity_errors(layout, lambda x, y: (0 * x, 0 * y)).max < 1e-10
