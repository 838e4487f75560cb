"""The sponge before an outflow side: the velocity along the side damped at the rate
``sigma(d) = rate (1 - d / L)^2`` within ``L`` of it, integrated exactly over each step.

A cross-flow uniform along the side (``u = 0``, ``v = V0``, periodic along it) is
divergence-free and carries no convection and, with a vanishing viscosity, no stress: the
exact solution is ``v(x, t) = V0 exp(-sigma(x) t)``, ``u = 0``. A developed channel flow has
no velocity along the outflow side and must leave the sponge unchanged.
"""
import math

import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout, Outflow, PrescribedVelocity
from hybrid.fv.boundary import describe

LENGTH, HEIGHT, SPONGE, RATE, V0 = 1.0, 0.5, 0.4, 6.0, 0.3


def _cross_flow_layout(sponge_length=SPONGE, sponge_rate=RATE):
    block = FVBlock("box", (0.0, 0.0), (LENGTH, HEIGHT), (20, 10),
                    {"left": "free_slip", "right": Outflow(0.0, sponge_length, sponge_rate),
                     "bottom": "periodic", "top": "periodic"})
    layout = FVLayout(block, nu=1e-12, rho0=1.0, cfl=0.5, helmholtz_tol=1e-14)
    layout.set_initial(velocity=lambda x, y, t=0.0: (0.0 * x, V0 + 0.0 * y))
    return layout


def _expected_rate(distance):
    """The sponge's rate at a distance from the side, written out point by point."""
    return [RATE * (1.0 - d / SPONGE) ** 2 if d < SPONGE else 0.0 for d in distance]


def test_a_uniform_cross_flow_decays_at_the_sponges_rate_exactly():
    layout = _cross_flow_layout()
    dt, steps = 0.02, 15
    for _ in range(steps):
        layout.step(dt)
    rt = layout.runtime(0)
    x = rt.block.mesh("v")[0][1:-1, 1:-1]
    expected = V0 * np.exp(-np.array([_expected_rate(LENGTH - row) for row in x]) * dt * steps)
    np.testing.assert_allclose(rt.v[1:-1, 1:-1], expected, rtol=0.0, atol=1e-9)
    assert np.abs(rt.u).max() < 1e-9
    # the faces beyond the sponge keep the cross-flow as it was
    assert np.all(rt.v[1:-1, 1:-1][x < LENGTH - SPONGE] == pytest.approx(V0, abs=1e-12))


def test_the_sponge_damps_no_more_than_once_whatever_the_step():
    # exact integration: one step of the whole time and many short ones agree
    long, short = _cross_flow_layout(), _cross_flow_layout()
    long.step(0.15)  # sigma dt up to 0.9: an explicit damping would be far off
    for _ in range(15):
        short.step(0.01)
    np.testing.assert_allclose(long.runtime(0).v, short.runtime(0).v, rtol=0.0, atol=1e-9)
    assert np.all(long.runtime(0).v[1:-1, 1:-1] > 0.0)


def _parabola(x, y, t=0.0):
    return 4.0 * y * (HEIGHT - y) / HEIGHT ** 2, np.zeros_like(y)


def _developed_channel(outflow):
    block = FVBlock("channel", (0.0, 0.0), (2.0 * LENGTH, HEIGHT), (32, 8),
                    {"left": PrescribedVelocity(_parabola), "right": outflow,
                     "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout(block, nu=0.05, rho0=1.0, cfl=0.9, helmholtz_tol=1e-13)
    layout.set_initial(velocity=_parabola)
    for _ in range(400):
        layout.step(layout.stable_dt())
    return layout.runtime(0)


def test_a_developed_channel_flow_is_left_alone_by_the_sponge():
    plain = _developed_channel(Outflow(0.0))
    sponged = _developed_channel(Outflow(0.0, sponge_length=0.8, sponge_rate=20.0))
    assert np.abs(sponged.u - plain.u).max() < 1e-9
    assert np.abs(sponged.p - plain.p).max() < 1e-9


def test_sponge_options_are_checked_and_described():
    assert describe(Outflow(0.5, 0.25, 4.0)) == "outflow:p=0.5,sponge=0.25@4"
    assert describe(Outflow(0.5)) == "outflow:p=0.5"
    with pytest.raises(ValueError, match="sponge_length = -0.1 must be finite and >= 0"):
        Outflow(0.0, -0.1, 1.0)
    with pytest.raises(ValueError, match="sponge_rate"):
        Outflow(0.0, 0.1, math.inf)
    with pytest.raises(ValueError, match="both positive"):
        Outflow(0.0, 0.1, 0.0)


def test_a_scene_file_outflow_takes_its_sponge_to_the_fv_block(tmp_path):
    from hybrid.setup.scene_file import load_scene

    path = tmp_path / "channel.toml"
    path.write_text("""
[domain]
rectangle = [[0.0, 0.0], [2.0, 0.5]]
[fluid]
rho0 = 1.0
nu = 0.05
[boundaries]
bottom = "no-slip"
top = "no-slip"
left = "no-slip"
[boundaries.right]
condition = "outflow"
sponge_length = 0.5
sponge_rate = 10.0
[regions.fv]
solver = "fv"
rest = true
cell_size = 0.0625
""")
    scene, _ = load_scene(path)
    layout = scene.build().model
    condition = layout.blocks[0].bc["right"]
    assert (condition.kind, condition.sponge_length, condition.sponge_rate) == ("outflow", 0.5, 10.0)
