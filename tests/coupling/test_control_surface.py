"""The control-surface momentum balance against fields whose body forces are known."""
import numpy as np
import pytest

from hybrid.coupling.control_surface import control_surface_force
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


def test_bad_curves_are_errors():
    with pytest.raises(ValueError, match="length >= 3"):
        control_surface_force(_LiftingCylinder(), [1.0, 2.0], [0.0, 1.0], 0.0, RHO, 0.0, step=1e-3)
    with pytest.raises(ValueError, match="step = 0.0 must be finite and > 0"):
        control_surface_force(_LiftingCylinder(), *_square(1.0, 4), 0.0, RHO, 0.0, step=0.0)
