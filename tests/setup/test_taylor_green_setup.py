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
