"""make_standing_wave (one SPH domain over all or part of the depth, with analytic regions
feeding its bands) and the two-domain pair on the setup layer build what the builders
before it built: same particles, bands and state after the first step."""
from __future__ import annotations

import numpy as np
import pytest

import hybrid.cases.standing_wave as sw
from _legacy_standing_wave_fv import legacy_make_standing_wave
from _legacy_standing_wave_pair import legacy_make_standing_wave_pair

CASES = [
    dict(lambda_over_dx=25),
    dict(lambda_over_dx=30, y_range=(-0.25, 0.0), manage_filling=True, h_over_dx=2.5, kernel="wendland_c4"),
    dict(lambda_over_dx=20, y_range=(-0.5, -0.2), hydrostatic="linear", cfl=1.0, shifting=True),
    dict(lambda_over_dx=20, y_range=(-0.4, -0.1), amplitude=0.0, settle_time=0.5),
]


def _same(old_model, new_model) -> None:
    a, b = old_model.state_arrays(), new_model.state_arrays()
    assert sorted(a) == sorted(b)
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-13, err_msg=key)


@pytest.mark.parametrize("options", CASES, ids=["whole-25", "upper-c4", "lower-linear", "middle-still"])
def test_one_standing_wave_domain_is_rebuilt_unchanged(options):
    options = dict(options)
    lam = options.pop("lambda_over_dx")
    old = legacy_make_standing_wave(lam, **options)
    new = sw.make_standing_wave(lam, **options)
    assert new.model.params == old.model.params
    assert (new.y_range, new.interface_levels, new.holds_surface, new.holds_bottom) == \
        (old.y_range, old.interface_levels, old.holds_surface, old.holds_bottom)
    if old.bands is None:
        assert new.bands is None
    else:
        assert [i.name for i in new.bands.interfaces] == [i.name for i in old.bands.interfaces]
        assert [r.initial_count for r in new.bands.records] == [r.initial_count for r in old.bands.records]
        for a, b in zip(old.bands.seed_points, new.bands.seed_points):
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
    _same(old.model, new.model)
    dt = old.model.stable_dt()
    old.model.step(dt)
    new.model.step(dt)
    _same(old.model, new.model)


PAIRS = [dict(upper=20, lower=40, manage_filling=True),
         dict(upper=40, lower=20, interface_level=-0.3, amplitude=0.02, cfl=1.0, settle_time=0.5),
         dict(upper=24, lower=24, kernel="wendland_c4", h_over_dx=2.5, hydrostatic="linear", settle_time=0.5)]


@pytest.mark.parametrize("options", PAIRS, ids=["fine-below-seeding", "fine-above", "equal-c4"])
def test_the_two_domain_pair_is_rebuilt_unchanged(options):
    options = dict(options)
    upper, lower = options.pop("upper"), options.pop("lower")
    old = legacy_make_standing_wave_pair(upper, lower, 1500.0, **options)
    new = sw.make_standing_wave_pair(upper, lower, 1500.0, **options)
    assert new.coupled.names == old.coupled.names
    assert new.interface_level == old.interface_level
    for name in ("upper", "lower"):
        a, b = getattr(old, name), getattr(new, name)
        assert b.model.params == a.model.params
        assert (b.y_range, b.interface_levels, b.holds_surface, b.holds_bottom, b.dy) == \
            (a.y_range, a.interface_levels, a.holds_surface, a.holds_bottom, a.dy)
        assert [i.name for i in b.bands.interfaces] == [i.name for i in a.bands.interfaces]
        assert [r.initial_count for r in b.bands.records] == [r.initial_count for r in a.bands.records]
    assert new.coupled.parameters() == old.coupled.parameters()
    for _ in range(2):
        _same(old.coupled, new.coupled)
        dt = old.coupled.stable_dt()
        old.coupled.step(dt)
        new.coupled.step(dt)
    _same(old.coupled, new.coupled)
    assert new.coupled.last_substeps == old.coupled.last_substeps
