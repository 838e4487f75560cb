"""make_standing_wave_fv on the setup layer builds what the builder before it built: the same
particles and cells, the same bands and fringe, the same state after the first step."""
from __future__ import annotations

import inspect

import numpy as np
import pytest

from _legacy_standing_wave_fv import legacy_make_standing_wave_fv
from hybrid.cases.standing_wave_fv import make_standing_wave_fv

CASES = [
    dict(lambda_over_dx=25, re=500.0),
    dict(lambda_over_dx=50, re=500.0, fv_refinement=2),
    dict(lambda_over_dx=30, re=300.0, cells_per_lambda=40, sph_kernel="wendland_c4", sph_h_over_dx=2.5,
         time_coupling="predictor-corrector"),
]


def _assert_same_state(old, new) -> None:
    a, b = old.state_arrays(), new.state_arrays()
    assert sorted(a) == sorted(b)
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-13, err_msg=key)


@pytest.mark.parametrize("options", CASES, ids=["default-25", "refined-50", "c4-30-cells-40"])
def test_the_setup_layer_rebuilds_the_coupled_wave_unchanged(options):
    old = legacy_make_standing_wave_fv(**options)
    new = make_standing_wave_fv(**options)
    assert new.sph.particles.n == old.sph.particles.n
    np.testing.assert_array_equal(new.sph.particles.kind, old.sph.particles.kind)
    assert [(b.name, b.shape, b.origin, b.size) for b in new.fv.blocks] == \
        [(b.name, b.shape, b.origin, b.size) for b in old.fv.blocks]
    assert [b.bc for b in new.fv.blocks] == [b.bc for b in old.fv.blocks]
    assert new.split_level == old.split_level
    assert new.sph.params == old.sph.params
    assert new.layout_levels == pytest.approx(old.layout_levels, abs=1e-14)
    assert new.sph_bands.records[0].initial_count == old.sph_bands.records[0].initial_count
    for block in new.fv.blocks:
        np.testing.assert_array_equal(new.fv.topology(block.name).cells.status,
                                      old.fv.topology(block.name).cells.status)
    _assert_same_state(old, new)
    dt = old.stable_dt()
    assert new.stable_dt() == pytest.approx(dt, rel=1e-12)
    old.step(dt)
    new.step(dt)
    _assert_same_state(old, new)
    assert new.diagnostics() == pytest.approx(old.diagnostics(), rel=1e-10, abs=1e-14)


def test_the_builder_is_at_most_40_lines():
    lines = inspect.getsource(make_standing_wave_fv).splitlines()
    assert len(lines) <= 40, len(lines)
