"""make_channel_sph_fv on the setup layer builds what the hand-composed builder before it
built: the same particles, cells, bands and fringe, the same state after the first steps."""
from __future__ import annotations

import numpy as np
import pytest

from _legacy_channel_sph_fv import legacy_make_channel_sph_fv
from hybrid.cases.channel_sph_fv import make_channel_sph_fv
from hybrid.setup import SceneError

PARTICLE_FIELDS = ("x", "y", "u", "v", "rho", "p", "m", "kind")


def _particles_in_order(model) -> dict[str, np.ndarray]:
    """The particle fields sorted by kind and place (the two builders list them differently)."""
    pa = model.sph.particles
    order = np.lexsort((np.round(pa.y, 9), np.round(pa.x, 9), pa.kind))
    return {k: np.asarray(getattr(pa, k))[order] for k in PARTICLE_FIELDS}


def _assert_same(old, new) -> None:
    a, b = _particles_in_order(old), _particles_in_order(new)
    for key in PARTICLE_FIELDS:
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-12, err_msg=key)
    fa, fb = old.fv.state_arrays(), new.fv.state_arrays()
    for key, value in fa.items():
        np.testing.assert_allclose(fb[key.replace("channel.", "fv.")], value, rtol=1e-12, atol=1e-12,
                                   err_msg=key)


@pytest.mark.parametrize("options", [dict(cells_per_width=16), dict(cells_per_width=12, re=50.0),
                                     dict(cells_per_width=40)],
                         ids=["16", "12-re50", "40"])
def test_the_scene_rebuilds_the_hand_composed_channel(options):
    old = legacy_make_channel_sph_fv(**options)
    new = make_channel_sph_fv(**options)
    assert new.sph.params == old.sph.params
    assert new.layout_levels == pytest.approx(old.layout_levels, abs=1e-14)
    assert [(i.band_width, i.fill_threshold) for i in new.sph_bands.interfaces] == \
        [(i.band_width, i.fill_threshold) for i in old.sph_bands.interfaces]
    assert (new.time_coupling, new.mls_order, new.iterations, new.pressure_level) == \
        (old.time_coupling, old.mls_order, old.iterations, old.pressure_level)
    np.testing.assert_array_equal(new.fv.topology("fv").cells.status, old.fv.topology("channel").cells.status)
    _assert_same(old, new)
    for _ in range(3):
        dt = old.stable_dt()
        assert new.stable_dt() == pytest.approx(dt, rel=1e-12)
        old.step(dt)
        new.step(dt)
    _assert_same(old, new)


def test_the_coupling_options_reach_the_coupling_and_misplaced_ones_are_refused():
    model = make_channel_sph_fv(12, mls_order=1, coupling_iterations=3, pressure_level="sph")
    assert (model.mls_order, model.iterations, model.pressure_level) == (1, 3, "sph")
    with pytest.raises(SceneError, match=r"\['max_substeps'\] do not apply to an SPH-FV pair"):
        make_channel_sph_fv(12, max_substeps=4)
    with pytest.raises(SceneError, match="unknown options"):
        make_channel_sph_fv(12, relaxation=0.3)
