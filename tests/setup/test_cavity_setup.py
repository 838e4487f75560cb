"""The cavity on the setup layer builds what the builder before it built: the same cells,
boundary conditions and state after the first steps."""
from __future__ import annotations

import numpy as np
import pytest

from _legacy_cavity import legacy_cavity_layout
from hybrid.cases.cavity import cavity_layout


@pytest.mark.parametrize("n, re, options", [(16, 100.0, {}), (12, 1000.0, {"cfl": 0.3, "poisson_tol": 1e-10})],
                         ids=["re100", "re1000-options"])
def test_the_cavity_is_rebuilt_unchanged(n, re, options):
    old, new = legacy_cavity_layout(n, re, **options), cavity_layout(n, re, **options)
    assert [b.shape for b in new.blocks] == [b.shape for b in old.blocks]
    assert new.nu == old.nu and new.cfl == old.cfl
    for step in range(4):
        a, b = old.runtime(0), new.runtime(0)
        for name in ("u", "v", "p"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-14,
                                       err_msg=f"{name} step {step}")
        assert new.time == old.time
        dt = old.stable_dt()
        assert new.stable_dt() == dt
        old.step(dt)
        new.step(dt)
    assert np.abs(new.runtime(0).u).max() > 0.1  # the lid has set the flow moving
