"""A floating FV region takes its level from the source it borders (docs/decisions.md,
"A floating FV region takes its level from the source it borders").

A duct cut across its height by a strip fed by another solver, as an SPH strip across a
channel cuts it: the region downstream of the strip reaches the outflow and has its level,
the one upstream has none of its own. The flow is a uniformly accelerating plug,
``u = a t``, whose exact pressure is ``rho a (L - x)`` with the outflow at ``x = L``; the
source carries that pressure plus an arbitrary level of its own (a weakly compressible
solver's). Both regions must then carry the exact pressure: the downstream one by its
outflow, the upstream one by joining the source's pressure, its level taken out.
"""
import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout, Outflow, PrescribedVelocity
from hybrid.protocol import FieldSample

LENGTH, ACCELERATION, STRIP = 2.0, 0.8, (0.8, 1.2)


class _AcceleratingPlug:
    """u = a t, v = 0, p = rho a (L - x) + level (rho = 1)."""

    def __init__(self, level):
        self.level = level

    def sample(self, x, y, t):
        x = np.asarray(x, float)
        return FieldSample(ACCELERATION * (LENGTH - x) + self.level, np.full(x.shape, ACCELERATION * t),
                           np.zeros(x.shape))


def _inflow(x, y, t=0.0):
    return np.full_like(np.asarray(x, float), ACCELERATION * t), np.zeros_like(np.asarray(x, float))


def _duct(level, follow_level=False):
    block = FVBlock("duct", (0.0, 0.0), (LENGTH, 0.5), (40, 10),
                    {"left": PrescribedVelocity(_inflow), "right": Outflow(0.0),
                     "bottom": "free_slip", "top": "free_slip"})
    layout = FVLayout(block, nu=0.01)
    layout.set_external_fringe(0, lambda x, y: (x > STRIP[0]) & (x < STRIP[1]), _AcceleratingPlug(level),
                               follow_level=follow_level)
    layout.set_initial(velocity=lambda x, y: _inflow(x, y, 0.0), pressure=lambda x, y: 0.0 * x)
    return layout


@pytest.mark.parametrize("level", [0.0, 5.0, -3.0])
def test_the_region_upstream_of_a_strip_joins_the_source_pressure(level):
    layout = _duct(level)
    rt = layout.runtime(0)
    assert rt.topo.cells.n_components == 2 and rt.topo.cells.grounded.sum() == 1
    for _ in range(4):
        layout.step(0.05)
    x = np.array([0.1, 0.4, 0.7, 1.3, 1.6, 1.9])
    y = np.full(x.size, 0.25)
    got = layout.sample(x, y, layout.time, step_pressure=True)
    np.testing.assert_allclose(got.u, ACCELERATION * layout.time, atol=1e-10)
    np.testing.assert_allclose(got.p, ACCELERATION * (LENGTH - x), atol=1e-9)


def test_the_region_upstream_of_a_strip_follows_the_source_when_asked():
    # the source owns the level: both regions carry its pressure, level included
    layout = _duct(5.0, follow_level=True)
    for _ in range(4):
        layout.step(0.05)
    x = np.array([0.1, 0.7, 1.3, 1.9])
    got = layout.sample(x, np.full(x.size, 0.25), layout.time, step_pressure=True)
    upstream = x < STRIP[0]
    np.testing.assert_allclose(got.p[upstream], ACCELERATION * (LENGTH - x[upstream]) + 5.0, atol=1e-9)
