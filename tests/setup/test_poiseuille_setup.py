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


