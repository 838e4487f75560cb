"""The control-surface momentum balance against fields whose body forces are known."""
import numpy as np
import pytest

from hybrid.coupling.control_surface import (annulus_points, control_surface_force, enclosed_momentum,
                                             unsteady_force)
from hybrid.protocol import FieldSample

RHO, U, RADIUS, CIRCULATION = 1.2, 1.5, 0.3, 0.8


class _LiftingCylinder:
    """Potential flow past a cylinder with circulation: ``u - i v = U (1 - a^2 / z^2) +
    Gamma / (2 pi i z)``, Bernoulli pressure; drag 0, lift ``-rho U Gamma``
    (Kutta-Joukowski, counter-clockwise Gamma)."""

    def sample(self, x, y, t):
        z = np.asarray(x) + 1j * np.asarray(y)
        w = U * (1 - RADIUS**2 / z**2) + CIRCULATION / (2j * np.pi * z)
        u, v = w.real, -w.imag
        return FieldSample(0.5 * RHO * (U**2 - u**2 - v**2), u, v)


class _Channel:
    """Plane Poiseuille flow in 0 < y < 1 driven by g_x = 8 nu Um (pressure uniform)."""

    def __init__(self, nu, um):
        self.nu, self.um = nu, um

    def sample(self, x, y, t):
        y = np.asarray(y, dtype=float)
        return FieldSample(np.full(y.shape, 0.3), 4 * self.um * y * (1 - y), np.zeros(y.shape))


class _AcceleratingCylinder:
    """Potential flow past a cylinder in a stream ``U(t) = A t``: ``phi = U(t) (r + a^2 / r)
    cos theta``, unsteady Bernoulli pressure ``-rho (dphi/dt + |u|^2 / 2)``; the force on
    the body is the stream's pressure gradient plus the added mass, ``2 pi rho a^2 A``."""

    def sample(self, x, y, t):
        z = np.asarray(x) + 1j * np.asarray(y)
        w = ACCELERATION * t * (1 - RADIUS**2 / z**2)
        dphi_dt = (ACCELERATION * (z + RADIUS**2 / z)).real
        return FieldSample(-RHO * (dphi_dt + 0.5 * np.abs(w) ** 2), w.real, -w.imag)


ACCELERATION = 0.7


def _square(half, per_side):
    s = np.linspace(-half, half, per_side, endpoint=False)
    return (np.concatenate([s, np.full(per_side, half), -s, np.full(per_side, -half)]),
            np.concatenate([np.full(per_side, -half), s, np.full(per_side, half), -s]))


@pytest.mark.parametrize("reverse", [False, True])
def test_kutta_joukowski_lift_from_a_square_around_the_cylinder(reverse):
    exact = -RHO * U * CIRCULATION
    errors = []
    for per_side in (25, 50, 100):
        x, y = _square(0.7, per_side)
        if reverse:
            x, y = x[::-1], y[::-1]
        fx, fy = control_surface_force(_LiftingCylinder(), x, y, 0.0, RHO, 0.0, step=1e-4)
        errors.append(max(abs(fx), abs(fy - exact)) / abs(exact))
    assert errors[-1] < 1e-4
    assert 1.8 < np.log2(errors[0] / errors[1]) < 2.2  # midpoint rule, second order


def test_wall_shear_of_a_channel_from_an_open_periodic_line():
    # the fluid between the wall and y = yc: shear at yc plus the body force inside
    nu, um, length = 0.4, 1.1, 0.75
    exact = RHO * nu * 4 * um * length  # wall shear times length
    for yc in (0.2, 0.5, 0.9):
        x = np.linspace(length, 0.0, 7)  # right to left: the normal points up, into the fluid
        volume = (RHO * 8 * nu * um * yc * length, 0.0)
        fx, fy = control_surface_force(_Channel(nu, um), x, np.full(x.size, yc), 0.0, RHO, nu,
                                       step=1e-3, closed=False, volume_force=volume)
        assert fx == pytest.approx(exact, rel=1e-12)
        assert fy == pytest.approx(-0.3 * length, rel=1e-12)  # the uniform pressure on the line


def test_unsteady_balance_gives_the_added_mass_of_an_accelerating_stream():
    # S alone is 5 pi rho a^2 A on a circle of radius 2a, dM/dt 3 pi rho a^2 A: F = S - dM/dt
    exact = 2 * np.pi * RHO * RADIUS**2 * ACCELERATION
    angle = np.linspace(0.0, 2 * np.pi, 512, endpoint=False)
    curve = 2 * RADIUS * np.cos(angle), 2 * RADIUS * np.sin(angle)
    times = np.array([0.9, 1.0, 1.15, 1.2])  # uneven
    flow = _AcceleratingCylinder()
    # the ring's momentum U(t) 3 pi a^2 rho: the a^2 / r^2 part is cos(2 theta), which the
    # even angular rule integrates to zero, so any radial count gives it to round-off
    ring = annulus_points((0.0, 0.0), RADIUS, 2 * RADIUS, radial=4, angular=64)
    assert ring[2].sum() == pytest.approx(3 * np.pi * RADIUS**2, rel=1e-12)
    surface = np.array([control_surface_force(flow, *curve, t, RHO, 0.0, step=1e-4) for t in times])
    momentum = np.array([enclosed_momentum(flow, *ring, t, RHO) for t in times])
    np.testing.assert_allclose(momentum[:, 0], 3 * np.pi * RHO * RADIUS**2 * ACCELERATION * times, rtol=1e-12)
    np.testing.assert_allclose(surface[:, 0], 5 * np.pi * RHO * RADIUS**2 * ACCELERATION, rtol=1e-4)
    force = unsteady_force(times, surface, momentum)
    assert np.abs(force - [exact, 0.0]).max() < 1e-4 * exact
    with pytest.raises(ValueError, match="times must increase"):
        unsteady_force(times[::-1], surface, momentum)
    with pytest.raises(ValueError, match="inner"):
        annulus_points((0.0, 0.0), 0.5, 0.2)


def test_bad_curves_are_errors():
    with pytest.raises(ValueError, match="length >= 3"):
        control_surface_force(_LiftingCylinder(), [1.0, 2.0], [0.0, 1.0], 0.0, RHO, 0.0, step=1e-3)
    with pytest.raises(ValueError, match="step = 0.0 must be finite and > 0"):
        control_surface_force(_LiftingCylinder(), *_square(1.0, 4), 0.0, RHO, 0.0, step=0.0)
