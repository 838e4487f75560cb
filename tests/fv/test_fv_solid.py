"""A solid body in an FV block by direct forcing: its fractions, its force as the momentum
it takes out of a periodic box, and its rest."""
import math

import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout

PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}
RADIUS, CENTRE = 0.15, (0.5, 0.5)


def _inside(x, y):
    return (x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2 < RADIUS ** 2


def _box(n=32, nu=0.01):
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (1.0, 1.0), (n, n), PERIODIC)], nu=nu)
    layout.set_initial(velocity=lambda x, y: (np.ones_like(x), np.zeros_like(x)))
    layout.add_solid(_inside, samples=8)
    return layout


def _momentum(layout):
    rt = layout._runtime[0]
    blk = rt.block
    area = blk.dx * blk.dy
    return np.array([rt.u.ravel()[rt.topo.faces["u"].unknown_flat].sum() * area,
                     rt.v.ravel()[rt.topo.faces["v"].unknown_flat].sum() * area])


def test_the_solid_fractions_hold_the_bodys_area():
    layout = _box(n=64)
    rt = layout._runtime[0]
    area = rt.block.dx * rt.block.dy
    for comp in ("u", "v"):
        fraction = rt.solid[comp]
        assert np.all((fraction >= 0) & (fraction <= 1))
        # 8 x 8 samples per face: the area to the sampling's outline error
        assert fraction.sum() * area == pytest.approx(math.pi * RADIUS ** 2, rel=5e-3)


def test_the_force_is_the_momentum_the_body_takes_out_of_a_periodic_box():
    # centred convection, diffusion and projection conserve the momentum of a periodic box;
    # what changes it is the forcing alone
    layout = _box()
    for _ in range(10):
        before = _momentum(layout)
        dt = 0.01
        layout.step(dt)
        change = _momentum(layout) - before
        force = np.array(layout.solid_force())
        np.testing.assert_allclose(change, -force * dt, rtol=0, atol=1e-12 + 1e-9 * np.abs(before).max())
    assert force[0] > 0  # dragged along the flow
    assert abs(force[1]) < 1e-9 * force[0]  # the body and the flow are symmetric about y = 0.5


def test_the_body_stays_near_rest():
    layout = _box()
    for _ in range(20):
        layout.step(0.01)
    rt = layout._runtime[0]
    solid = rt.solid["u"] == 1.0
    u = rt.u.ravel()[rt.topo.faces["u"].unknown_flat]
    # the projection leaves the body a velocity of order dt grad phi, far below the flow's
    assert np.abs(u[solid]).max() < 0.05 * np.abs(u).max()


def test_a_solid_comes_after_the_initial_state():
    layout = FVLayout([FVBlock("a", (0.0, 0.0), (1.0, 1.0), (8, 8), PERIODIC)], nu=0.01)
    with pytest.raises(RuntimeError, match="set_initial"):
        layout.add_solid(_inside)
