"""The outflow ("do nothing") side: zero normal velocity gradient and a reference pressure.

Poiseuille flow fed by its exact profile through a prescribed-velocity side and leaving
through an outflow: the velocity and the pressure gradient converge to the exact
``u = 4 Um y (H - y) / H^2``, ``dp/dx = rho nu d2u/dy2 = -8 rho nu Um / H^2`` at second
order, and the flux out equals the flux in to round-off (the outflow faces come from the
projection, which makes every cell divergence-free).
"""
import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout, Outflow, PrescribedVelocity
from hybrid.fv.analysis import fitted_order, velocity_errors
from hybrid.fv.boundary import as_boundary_condition, describe
from hybrid.protocol import FieldSample

H, LENGTH, UM, NU, RHO = 1.0, 1.5, 1.0, 1.0, 1.3


def _parabola(x, y, t=0.0):
    return 4.0 * UM * y * (H - y) / H**2, np.zeros_like(y)


def _steady(layout, tol=1e-9, max_steps=3000):
    """Step until no face velocity changes by more than ``tol`` in a step."""
    rt = layout.runtime(0)
    for _ in range(max_steps):
        u_before, v_before = rt.u.copy(), rt.v.copy()
        layout.step(layout.stable_dt())
        change = max(np.abs(rt.u - u_before).max(), np.abs(rt.v - v_before).max())
        if change < tol:
            return change
    raise AssertionError(f"no steady state after {max_steps} steps (last change {change:.3e})")


def _channel(ny, outflow_pressure=0.0):
    block = FVBlock("channel", (0.0, 0.0), (LENGTH, H), (round(LENGTH / H * ny), ny),
                    {"left": PrescribedVelocity(_parabola), "right": Outflow(outflow_pressure),
                     "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout(block, nu=NU, rho0=RHO, cfl=0.9, helmholtz_tol=1e-13)
    layout.set_initial(velocity=_parabola)
    return layout


@pytest.fixture(scope="module")
def poiseuille_runs():
    runs = []
    for ny in (8, 16, 32):
        layout = _channel(ny, outflow_pressure=0.25)
        _steady(layout)
        runs.append(layout)
    return runs


def _pressure_gradient(layout):
    """Mean dp/dx between the middle and three quarters of the channel (integer level)."""
    rt = layout.runtime(0)
    blk = rt.block
    p = rt.p_level[1:-1, 1:-1]
    i1, i2 = blk.nx // 2, 3 * blk.nx // 4
    return float((p[:, i2] - p[:, i1]).mean() / ((i2 - i1) * blk.dx))


def test_poiseuille_profile_through_an_outflow_is_second_order(poiseuille_runs):
    # the flux is fixed by the inflow, so the developed discrete profile (mirrored wall
    # ghosts) is u_j = A [y_j (H - y_j) + h^2 / 4] with A = (4 Um / H^2) (1 - 3 h^2 / 2H^2
    # + ...): its largest error, in the wall row, is Um (h/H)^2 (1 - 3 h/H + ...), whose
    # h^3 part still bends the max-norm fit at these spacings; the rms error is h^2 pure
    spacings = [lay.blocks[0].dy for lay in poiseuille_runs]
    norms = [velocity_errors(lay, _parabola_xy) for lay in poiseuille_runs]
    rms = [n.rms / UM for n in norms]
    largest = [n.max / UM for n in norms]
    assert largest[-1] < 1e-3
    assert 1.85 < fitted_order(spacings, rms) < 2.15
    assert 1.8 < np.log2(largest[-2] / largest[-1]) < 2.1


def _parabola_xy(x, y):
    return _parabola(x, y)


def test_poiseuille_pressure_gradient_through_an_outflow_is_second_order(poiseuille_runs):
    exact = -8.0 * RHO * NU * UM / H**2
    spacings = [lay.blocks[0].dy for lay in poiseuille_runs]
    errors = [abs(_pressure_gradient(lay) / exact - 1.0) for lay in poiseuille_runs]
    assert errors[-1] < 3e-3
    assert 1.9 < fitted_order(spacings, errors) < 2.1


def test_outflow_pressure_is_the_reference_on_the_side(poiseuille_runs):
    # the ghost is the Dirichlet reflection, so the side's value is p_out exactly
    for layout in poiseuille_runs:
        blk = layout.blocks[0]
        y = blk.cell_centres()[1]
        p_side = layout.sample(np.full(y.size, blk.x1), y, layout.time).p
        np.testing.assert_allclose(p_side, 0.25, atol=1e-12)


def test_outflow_flux_equals_inflow_flux_to_round_off(poiseuille_runs):
    for layout in poiseuille_runs:
        inflow = -layout.side_flux(0, "left")
        outflow = layout.side_flux(0, "right")
        assert inflow > 0.6
        assert abs(outflow - inflow) <= 1e-13 * inflow
        assert layout.diagnostics()["outflow_flux"] == pytest.approx(outflow, rel=1e-15)
        assert layout.diagnostics()["max_div"] < 1e-11


def _uniform(u0):
    return lambda x, y, t=0.0: (np.full_like(x, u0), np.zeros_like(x))


def test_uniform_flow_through_inflow_and_outflow_stays_uniform():
    u0, p_out = 0.8, -0.4
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (20, 10),
                    {"left": PrescribedVelocity(_uniform(u0)), "right": Outflow(p_out),
                     "bottom": "free_slip", "top": "free_slip"})
    layout = FVLayout(block, nu=0.05)
    layout.set_initial(velocity=_uniform(u0), pressure=lambda x, y: np.full_like(x, p_out))
    for _ in range(20):
        layout.step(layout.stable_dt())
    err = velocity_errors(layout, lambda x, y: _uniform(u0)(x, y))
    assert err.max < 1e-13
    rt = layout.runtime(0)
    np.testing.assert_allclose(rt.p_level[rt.topo.cells.status == 0], p_out, atol=1e-13)


def test_pressure_level_settles_on_the_outflow_value():
    # started at p = 0, the outflow sets the level: no gauge, no drift
    u0, p_out = 0.8, 2.0
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (20, 10),
                    {"left": PrescribedVelocity(_uniform(u0)), "right": Outflow(p_out),
                     "bottom": "free_slip", "top": "free_slip"})
    layout = FVLayout(block, nu=0.05)
    layout.set_initial(velocity=_uniform(u0))
    for _ in range(200):
        layout.step(layout.stable_dt())
    rt = layout.runtime(0)
    np.testing.assert_allclose(rt.p_level[rt.topo.cells.status == 0], p_out, atol=1e-9)
    assert velocity_errors(layout, lambda x, y: _uniform(u0)(x, y)).max < 1e-9


def test_two_outflow_sides_split_the_inflow_symmetrically():
    # a jet from the bottom leaving left and right: well posed (both sides Dirichlet);
    # the split is symmetric and the two outflows carry the inflow together
    def jet(x, y, t):
        return np.zeros_like(x), 0.5 * np.sin(np.pi * x / 2.0) ** 2
    block = FVBlock("tee", (0.0, 0.0), (2.0, 1.0), (24, 12),
                    {"left": "outflow", "right": Outflow(0.0), "bottom": PrescribedVelocity(jet),
                     "top": "no_slip"})
    layout = FVLayout(block, nu=0.1)
    layout.set_initial()
    for _ in range(40):
        layout.step(layout.stable_dt())
    left, right = layout.side_flux(0, "left"), layout.side_flux(0, "right")
    inflow = -layout.side_flux(0, "bottom")
    assert inflow == pytest.approx(0.5, rel=1e-12)
    assert abs(left - right) < 1e-10 * inflow
    assert abs(left + right - inflow) < 1e-13 * inflow


def _fringe_outflux(rt):
    """Outward flux through the fringe faces of a block's active region."""
    bnd = rt.topo.boundary
    values = np.where(bnd.component == 0, rt.u.ravel()[np.where(bnd.component == 0, bnd.flat, 0)],
                      rt.v.ravel()[np.where(bnd.component == 1, bnd.flat, 0)])
    return float(np.sum((bnd.sign * bnd.area * values)[bnd.adjustable]))


def test_outflow_with_a_finer_block_inside_keeps_its_level():
    # chimera: the fine block is all-Neumann and follows the coarse one; the coarse block's
    # outflow sets the level. Its hole's fringe fluxes are interpolated, not corrected (a
    # grounded region needs no compatibility), so the outflow carries the inflow plus the
    # hole's interpolation mismatch: the block's budget closes to round-off
    coarse = FVBlock("coarse", (0.0, 0.0), (2.0, 1.0), (24, 12),
                     {"left": PrescribedVelocity(lambda x, y, t: _parabola(x, y)),
                      "right": Outflow(0.0), "bottom": "no_slip", "top": "no_slip"})
    fine = FVBlock("fine", (0.5, 0.25), (0.5, 0.5), (12, 12))
    layout = FVLayout([coarse, fine], nu=0.5)
    layout.set_initial(velocity=_parabola_xy)
    for _ in range(10):
        layout.step(layout.stable_dt())
    inflow = -layout.side_flux("coarse", "left")
    hole = _fringe_outflux(layout.runtime("coarse"))
    assert abs(hole) < 1e-5 * inflow
    assert abs(layout.side_flux("coarse", "right") + hole - inflow) < 1e-13 * inflow
    y = coarse.cell_centres()[1]
    np.testing.assert_allclose(layout.sample(np.full(y.size, 2.0), y, layout.time).p, 0.0,
                               atol=1e-12)


def test_outflow_names_and_description():
    assert as_boundary_condition("outflow", "b", "right") == Outflow(0.0)
    assert describe(Outflow(1.5)) == "outflow:p=1.5"
    with pytest.raises(ValueError, match="Outflow pressure"):
        Outflow(float("nan"))


def test_outflow_side_inside_another_block_is_an_error():
    coarse = FVBlock("coarse", (0.0, 0.0), (2.0, 1.0), (16, 8),
                     {"left": "no_slip", "right": "no_slip", "bottom": "no_slip", "top": "no_slip"})
    inner = FVBlock("inner", (0.5, 0.25), (0.5, 0.5), (8, 8), {"right": "outflow"})
    with pytest.raises(ValueError, match="'inner': outflow side 'right' lies inside block 'coarse'"):
        FVLayout([coarse, inner], nu=0.1).build()


def test_outflow_side_covered_by_a_finer_block_is_an_error():
    coarse = FVBlock("coarse", (0.0, 0.0), (2.0, 1.0), (16, 8),
                     {"left": "no_slip", "right": "outflow", "bottom": "no_slip", "top": "no_slip"})
    fine = FVBlock("fine", (1.5, 0.0), (0.5, 1.0), (8, 16),
                   {"right": "outflow", "bottom": "no_slip", "top": "no_slip"})
    with pytest.raises(ValueError, match="'coarse': outflow side 'right' borders 8 cells"):
        FVLayout([coarse, fine], nu=0.1).build()


class _Still:
    def sample(self, x, y, t):
        z = np.zeros(np.shape(x))
        return FieldSample(z, z, z)


def test_outflow_side_taken_by_an_external_fringe_is_an_error():
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (16, 8),
                    {"left": "no_slip", "right": "outflow", "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout(block, nu=0.1)
    layout.set_external_fringe(0, lambda x, y: (x > 1.5) & (y > 0.5), _Still())
    with pytest.raises(ValueError, match="outflow side 'right' borders 4 cells"):
        layout.build()


class _Uniform:
    """The uniform stream (u0, 0) at pressure p0, as an external solution."""

    def __init__(self, u0, p0):
        self.u0, self.p0 = u0, p0

    def sample(self, x, y, t):
        shape = np.shape(x)
        return FieldSample(np.full(shape, self.p0), np.full(shape, self.u0), np.zeros(shape))


def test_a_hole_fed_by_an_external_solution_next_to_an_outflow():
    # the issue-21 topology: a channel block with a hole whose fringe another solver
    # feeds, inflow left, outflow right; the hole's net flux is zero here, so the stream
    # stays uniform and leaves in full, at the outflow's pressure level
    u0, p_out = 0.6, 0.2
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (24, 12),
                    {"left": PrescribedVelocity(_uniform(u0)), "right": Outflow(p_out),
                     "bottom": "free_slip", "top": "free_slip"})
    layout = FVLayout(block, nu=0.05)
    layout.set_external_fringe(0, lambda x, y: (x - 0.7) ** 2 + (y - 0.5) ** 2 < 0.2 ** 2,
                               _Uniform(u0, p_out))
    layout.set_initial(velocity=_uniform(u0), pressure=lambda x, y: np.full_like(x, p_out))
    for _ in range(10):
        layout.step(layout.stable_dt())
    rt = layout.runtime(0)
    assert rt.topo.cells.external_flat.size > 0 and rt.topo.cells.has_outflow
    assert velocity_errors(layout, lambda x, y: _uniform(u0)(x, y)).max < 1e-12
    np.testing.assert_allclose(rt.p_level[rt.topo.cells.status == 0], p_out, atol=1e-12)
    inflow = -layout.side_flux(0, "left")
    assert abs(layout.side_flux(0, "right") - inflow) < 1e-13 * inflow


def test_backflow_damping_acts_on_inflow_through_the_outflow_side_only():
    from hybrid.fv import stepping

    layout = _channel(8)
    rt = layout.runtime(0)
    flat = rt.topo.faces["u"].unknown_flat
    x = rt.block.mesh("u")[0].ravel()[flat]
    values = np.linspace(-1.0, 1.0, flat.size)
    rate = stepping.backflow_damping(rt, "u", values)
    on_side = np.abs(x - LENGTH) < 1e-12
    assert np.count_nonzero(on_side) == 8
    back = on_side & (values < 0)
    expected = stepping.BACKFLOW_COEFFICIENT * values[back] ** 2 / rt.block.dx
    np.testing.assert_allclose(rate[back], expected, rtol=1e-14)  # decelerates the inflow
    assert np.all(rate[~back] == 0.0)
    assert np.all(stepping.backflow_damping(rt, "v", np.ones(rt.topo.faces["v"].unknown_flat.size)) == 0.0)


def test_an_outflow_without_backflow_is_unchanged_by_the_damping(monkeypatch):
    from hybrid.fv import stepping

    runs = []
    for coefficient in (stepping.BACKFLOW_COEFFICIENT, 0.0):
        monkeypatch.setattr(stepping, "BACKFLOW_COEFFICIENT", coefficient)
        layout = _channel(8)
        for _ in range(20):
            layout.step(layout.stable_dt())
        runs.append(layout.runtime(0).u.copy())
    np.testing.assert_array_equal(runs[0], runs[1])
