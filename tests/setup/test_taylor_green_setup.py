"""make_taylor_green on the setup layer (lattice, displaced and packed starts) and the
packed Poiseuille start build what the builders before it built."""
from __future__ import annotations

import numpy as np
import pytest

from _legacy_poiseuille import legacy_make_poiseuille
from _legacy_taylor_green import legacy_make_taylor_green
from hybrid.cases.poiseuille import make_poiseuille
from hybrid.cases.taylor_green import make_taylor_green


def _same_after_steps(old, new, steps: int = 2) -> None:
    assert new.params == old.params
    for step in range(steps + 1):
        a, b = old.state_arrays(), new.state_arrays()
        for key in a:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-13, err_msg=f"{key} step {step}")
        dt = old.stable_dt()
        old.step(dt)
        new.step(dt)


@pytest.mark.parametrize("options", [dict(), dict(perturbation=0.2, seed=3, background_pressure=2.0),
                                     dict(start="packed", kernel="wendland_c4", h_over_dx=2.5)],
                         ids=["lattice", "displaced", "packed-c4"])
def test_taylor_green_is_rebuilt_unchanged(options):
    _same_after_steps(legacy_make_taylor_green(16, 100.0, **options), make_taylor_green(16, 100.0, **options))


def test_the_packed_poiseuille_start_is_rebuilt_unchanged():
    old, _ = legacy_make_poiseuille(12, 20.0, initial="packed")
    new, _ = make_poiseuille(12, 20.0, initial="packed")
    _same_after_steps(old, new, 1)


PENTAGON = [(0.9, 0.7), (0.6, 4.1), (3.2, 5.7), (5.8, 4.6), (5.4, 1.2)]


def _legacy_pentagon(nx: int, band_over_radius: float, **options):
    """The bounded run of validation/taylor_green_interfaces.py as it was built before the
    polygon region (commit d426ee4): the periodic model, five edge bands by hand."""
    from hybrid.interfaces.bands import Interface, InterfaceBands
    from hybrid.interfaces.geometry import Boundary

    model = legacy_make_taylor_green(nx, 100.0, **options)
    width = band_over_radius * model.params.radius
    points = np.array(PENTAGON)
    interfaces = [Interface(Boundary([points[k], points[(k + 1) % 5]]), model.exact, width, name=f"edge{k}")
                  for k in range(5)]
    return model, InterfaceBands(model, interfaces, fluid_inside=True)


@pytest.mark.parametrize("nx, band, options", [
    (24, 1.0, dict(period=2 * np.pi, start="packed", shifting=True, viscosity_normalisation=True,
                   viscosity_form="morris")),
    (20, 1.5, dict(period=2 * np.pi, perturbation=0.1, seed=2))], ids=["packed", "displaced-wide"])
def test_the_pentagon_is_rebuilt_unchanged(nx, band, options):
    from hybrid.interfaces.bands import InterfaceBands

    old, old_bands = _legacy_pentagon(nx, band, **options)
    new = make_taylor_green(nx, 100.0, polygon=PENTAGON[::-1], band_over_radius=band, **options)
    new_bands = next(b for b in new.boundaries if isinstance(b, InterfaceBands))
    assert [i.name for i in new_bands.interfaces] == [i.name for i in old_bands.interfaces]
    for a, b in zip(old_bands.interfaces, new_bands.interfaces):
        np.testing.assert_array_equal(b.boundary.vertices, a.boundary.vertices)
        assert (b.band_width, b.fill_threshold, b.manage_filling) == (a.band_width, a.fill_threshold, a.manage_filling)
    assert [r.initial_count for r in new_bands.records] == [r.initial_count for r in old_bands.records]
    for a, b in zip(old_bands.seed_points, new_bands.seed_points):
        np.testing.assert_allclose(b[0], a[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(b[1], a[1], rtol=0, atol=1e-12)
    _same_after_steps(old, new, 2)
