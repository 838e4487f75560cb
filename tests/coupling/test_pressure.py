"""Pressure mapping between the weakly compressible SPH and the incompressible FV solver."""
import numpy as np
import pytest

from hybrid.cases.standing_wave import hydrostatic_pressure
from hybrid.coupling.pressure import (AsIncompressible, AsWeaklyCompressible, RelativeToReference,
                                      incompressible_pressure, weakly_compressible_pressure)
from hybrid.protocol import FieldSample


def test_the_two_maps_are_inverse_and_first_order_identity():
    p = np.linspace(-0.3, 2.0, 50)
    rho0, c0 = 1.3, 4.0
    back = incompressible_pressure(weakly_compressible_pressure(p, rho0, c0), rho0, c0)
    np.testing.assert_allclose(back, p, rtol=1e-13, atol=1e-15)
    small = 1e-6 * p
    np.testing.assert_allclose(weakly_compressible_pressure(small, rho0, c0), small, rtol=1e-6)


def test_the_incompressible_column_at_rest_maps_onto_the_sph_column_at_rest():
    # SPH at rest: dp/dy = -rho g with rho = rho0 + p / c0^2; FV at rest: p = -rho0 g y
    y = np.linspace(-0.5, 0.0, 21)
    rho0, g, c0 = 1.0, 1.0, 5.0
    sph = hydrostatic_pressure(y, rho0, g, c0, "exact")
    np.testing.assert_allclose(weakly_compressible_pressure(-rho0 * g * y, rho0, c0), sph, rtol=1e-12)
    # and unmapped they differ at second order: rho0 g^2 y^2 / (2 c0^2) at the bottom
    assert abs(sph[0] - 0.5) == pytest.approx(0.5 ** 2 / (2 * c0 ** 2), rel=0.05)


class _Field:
    def sample(self, x, y, t):
        x = np.asarray(x, float)
        return FieldSample(p=0.2 + 0 * x, u=x, v=2 * x)


def test_views_map_the_pressure_only():
    rho0, c0 = 1.0, 3.0
    x = np.array([0.1, 0.2])
    wc = AsWeaklyCompressible(_Field(), rho0, c0).sample(x, x, 0.0)
    inc = AsIncompressible(_Field(), rho0, c0).sample(x, x, 0.0)
    np.testing.assert_allclose(wc.p, weakly_compressible_pressure(0.2, rho0, c0))
    np.testing.assert_allclose(inc.p, incompressible_pressure(0.2, rho0, c0))
    np.testing.assert_array_equal(wc.u, x)
    np.testing.assert_array_equal(inc.v, 2 * x)
    with pytest.raises(ValueError, match="c0"):
        AsIncompressible(_Field(), rho0, 0.0)


class _LinearInTime:
    """p = 3 + 2 x - y + level(t), u = x, v = -y: a pressure with a level that moves."""

    def __init__(self):
        self.calls = 0

    def sample(self, x, y, t):
        self.calls += 1
        x, y = np.asarray(x, float), np.asarray(y, float)
        return FieldSample(p=3.0 + 2.0 * x - y + 0.5 * t, u=x, v=-y)


def test_the_relative_view_takes_the_reference_mean_out_and_keeps_the_rest():
    source = _LinearInTime()
    xr, yr = np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, 3.0])  # mean p = 3 + 2 - 1 + t / 2
    view = RelativeToReference(source, xr, yr)
    x, y = np.array([0.3, 1.7]), np.array([0.2, -0.4])
    for t in (0.0, 1.0, 2.5):
        got = view.sample(x, y, t)
        np.testing.assert_allclose(got.p, 2.0 * x - y - 1.0, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(got.u, x)
        np.testing.assert_array_equal(got.v, -y)
        np.testing.assert_allclose(view.sample(xr, yr, t).p.mean(), 0.0, atol=1e-14)
    # one reference sample per time, until the source changes
    calls = source.calls
    view.sample(x, y, 2.5)
    assert source.calls == calls + 1
    view.invalidate()
    view.sample(x, y, 2.5)
    assert source.calls == calls + 3
    with pytest.raises(ValueError, match="reference points"):
        RelativeToReference(source, np.array([]), np.array([]))
