"""make_poiseuille on the setup layer (the periodic channel, and the channel between analytic
inflow and outflow regions) builds what the builder before it built."""
from __future__ import annotations

import numpy as np
import pytest

from _legacy_poiseuille import legacy_make_poiseuille
from hybrid.cases.poiseuille import make_poiseuille


@pytest.mark.parametrize("interfaces", [False, True], ids=["periodic", "interfaces"])
def test_the_channel_is_rebuilt_unchanged(interfaces):
    old, old_bands = legacy_make_poiseuille(16, 20.0, interfaces=interfaces)
    new, new_bands = make_poiseuille(16, 20.0, interfaces=interfaces)
    assert new.params == old.params
    if interfaces:
        assert [i.name for i in new_bands.interfaces] == ["inflow", "outflow"]
        assert [r.initial_count for r in new_bands.records] == [r.initial_count for r in old_bands.records]
        for a, b in zip(old_bands.seed_points, new_bands.seed_points):
            np.testing.assert_allclose(b, a, atol=1e-14)
    for step in range(3):
        a, b = old.state_arrays(), new.state_arrays()
        for key in a:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-13, err_msg=f"{key} step {step}")
        dt = old.stable_dt()
        old.step(dt)
        new.step(dt)




@pytest.mark.parametrize("d_outer, d_inner, options", [(10, 20, {"slab_width": 1.0}),
                                                       (16, 16, {"slab_width": 0.75, "mls_order": 1})],
                         ids=["sub-cycled", "equal-narrow-mls1"])
def test_the_two_domain_channel_is_rebuilt_unchanged(d_outer, d_inner, options):
    """The slab inside the periodic channel (Table II's layout), sub-cycled at twice the
    outer resolution: its particles, bands and the coupled state after two coarse steps."""
    from _legacy_poiseuille_pair import legacy_make_poiseuille_pair
    from hybrid.cases.poiseuille_pair import make_poiseuille_pair

    old = legacy_make_poiseuille_pair(d_outer, d_inner, **options)
    new = make_poiseuille_pair(d_outer, d_inner, **options)
    assert new.names == old.names
    for bands in ("coarse_bands", "fine_bands"):
        a, b = getattr(old, bands), getattr(new, bands)
        assert [(i.band_width, i.fill_threshold, i.manage_filling) for i in b.interfaces] == \
            [(i.band_width, i.fill_threshold, i.manage_filling) for i in a.interfaces]
        for i, j in zip(a.interfaces, b.interfaces):
            np.testing.assert_allclose(j.boundary.vertices, i.boundary.vertices, rtol=0, atol=1e-12)
        assert [r.initial_count for r in b.records] == [r.initial_count for r in a.records]
    assert new.coarse.params == old.coarse.params and new.fine.params == old.fine.params
    for step in range(3):
        a, b = old.state_arrays(), new.state_arrays()
        assert sorted(a) == sorted(b)
        # the inner lattice's origin differs by round-off, which may reorder particles lying
        # on cell edges when the storage is sorted: compare each particle set in position order
        for name in {key.rsplit(".", 1)[0] for key in a if key.endswith(".x")}:
            order_a = np.lexsort((np.round(a[f"{name}.y"], 9), np.round(a[f"{name}.x"], 9)))
            order_b = np.lexsort((np.round(b[f"{name}.y"], 9), np.round(b[f"{name}.x"], 9)))
            n = a[f"{name}.x"].size
            for key in a:
                if key.rsplit(".", 1)[0] != name or np.ndim(a[key]) == 0:
                    continue
                if np.shape(a[key])[0] == n:
                    a[key], b[key] = a[key][order_a], b[key][order_b]
                elif np.ndim(a[key]) == 2 and np.shape(a[key])[1] == n:
                    a[key], b[key] = a[key][:, order_a], b[key][:, order_b]
        for key in a:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-10, atol=1e-12, err_msg=f"{key} step {step}")
        dt = old.stable_dt()
        old.step(dt)
        new.step(dt)
