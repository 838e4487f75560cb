"""An enclosed external hole takes no net flux (docs/decisions.md, "An enclosed external
hole takes no net flux").

A channel block with a hole fed by another solver, inflow left, outflow right: the
external field is the uniform stream plus a source ``(a (x - xc), a (y - yc))``, the net
flux a weakly compressible solver hands its fringe while its density changes. The
incompressible answer is that nothing leaves a hole bounded by fluid: the corrected fringe
brings no net flux in, the outflow carries exactly the inflow, and the pressure stays at
the stream's scale. Left uncorrected, the source's flux runs to the outflow and the
pressure that drives it answers the whole channel's inertia.
"""
import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout, Outflow, PrescribedVelocity
from hybrid.fv.external import correct_fluxes
from hybrid.fv.topology import enclosed_external_holes
from hybrid.protocol import FieldSample

U0, P_OUT, CENTRE, RADIUS = 0.6, 0.2, (0.7, 0.5), 0.2


def _uniform(x, y, t=0.0):
    return np.full_like(x, U0), np.zeros_like(x)


class _StreamWithSource:
    """The uniform stream (U0, 0) plus a source of strength ``2 a`` per unit area."""

    def __init__(self, a):
        self.a = a

    def sample(self, x, y, t):
        x, y = np.asarray(x, float), np.asarray(y, float)
        return FieldSample(np.full(x.shape, P_OUT), U0 + self.a * (x - CENTRE[0]),
                           self.a * (y - CENTRE[1]))


def _duct(source, top="free_slip", left=None, region=None):
    block = FVBlock("duct", (0.0, 0.0), (2.0, 1.0), (40, 20),
                    {"left": left or PrescribedVelocity(_uniform), "right": Outflow(P_OUT),
                     "bottom": "free_slip", "top": top})
    layout = FVLayout(block, nu=0.05)
    if region is None:
        def region(x, y):
            return (x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2 < RADIUS ** 2
    layout.set_external_fringe(0, region, source)
    layout.set_initial(velocity=_uniform, pressure=lambda x, y: np.full_like(x, P_OUT))
    return layout


def test_a_source_in_an_enclosed_hole_adds_no_flux_and_no_pressure():
    layout = _duct(_StreamWithSource(a=0.5))
    dt = 0.5 * layout.stable_dt()
    for _ in range(5):
        layout.step(dt)
    rt = layout.runtime(0)
    assert layout.diagnostics()["max_div"] < 1e-10
    inflow = -layout.side_flux(0, "left")
    assert abs(layout.side_flux(0, "right") - inflow) < 1e-12 * inflow
    active = rt.topo.cells.status == 0
    assert np.abs(rt.p_level[active] - P_OUT).max() < 0.5 * U0 ** 2
    # the hole's fringe really carried a net flux, and the correction took it out
    stats = layout.last_stats
    assert stats["hole_flux_before_correction"] > 1e-3
    assert stats["hole_flux_after_correction"] < 1e-14


def test_without_a_source_the_correction_changes_nothing():
    layout = _duct(_StreamWithSource(a=0.0))
    for _ in range(5):
        layout.step(layout.stable_dt())
    rt = layout.runtime(0)
    assert np.abs(rt.u[rt.topo.faces["u"].kind == 1] - U0).max() < 1e-12
    np.testing.assert_allclose(rt.p_level[rt.topo.cells.status == 0], P_OUT, atol=1e-12)


def _holes(layout):
    layout.build()
    topo = layout.topology(0)
    return enclosed_external_holes(topo.block, topo.cells.status)


def test_which_holes_are_enclosed():
    # inside the fluid: enclosed
    assert _holes(_duct(_StreamWithSource(0.0)))[1] == 1
    # on a no-slip wall: still closed (no flux through the wall)
    touching = _duct(_StreamWithSource(0.0), top="no_slip",
                     region=lambda x, y: (np.abs(x - 0.7) < 0.2) & (y > 0.7))
    assert _holes(touching)[1] == 1
    # across the duct from wall to wall: one hole bordering two regions
    strip = _duct(_StreamWithSource(0.0), region=lambda x, y: np.abs(x - 0.7) < 0.2)
    hole_of, n = _holes(strip)
    assert n == 1 and strip.topology(0).cells.n_components == 2
    # on the inflow side: open (fluid enters there), so no condition
    inlet = _duct(_StreamWithSource(0.0), region=lambda x, y: (x < 0.3) & (np.abs(y - 0.5) < 0.2))
    assert _holes(inlet)[1] == 0


def _fringe_arrays(layout, source):
    """The block's u, v arrays with the source's values on every face."""
    rt = layout.runtime(0)
    arrays = []
    for comp in ("u", "v"):
        fs = rt.topo.faces[comp]
        sample = source.sample(fs.x, fs.y, 0.0)
        arrays.append(np.array(sample.u if comp == "u" else sample.v, dtype=float))
    return rt, arrays[0], arrays[1]


def _normal_values(bnd, ub, vb):
    is_u = bnd.component == 0
    values = np.empty(bnd.flat.size)
    values[is_u] = ub.ravel()[bnd.flat[is_u]]
    values[~is_u] = vb.ravel()[bnd.flat[~is_u]]
    return values


@pytest.mark.parametrize("a", [0.5, -0.5])
def test_a_lone_hole_takes_the_uniform_shift(a):
    # a lone enclosed hole in a grounded region: the least correction is the uniform
    # shift of its fringe's outward normal velocities by the net flux over the fringe area
    source = _StreamWithSource(a)
    layout = _duct(source)
    layout.build()
    rt, ub, vb = _fringe_arrays(layout, source)
    bnd = rt.topo.boundary
    before = _normal_values(bnd, ub, vb)
    hole = bnd.hole == 0
    net = float(np.sum((bnd.sign * bnd.area * before)[hole]))
    assert abs(net) > 1e-3
    correct_fluxes(rt, ub, vb)
    change = (_normal_values(bnd, ub, vb) - before) * bnd.sign
    np.testing.assert_allclose(change[hole], -net / bnd.area[hole].sum(), rtol=1e-12)
    assert np.all(change[~hole] == 0.0)


def test_a_strip_meets_its_region_and_its_hole():
    # wall to wall across the duct: the upstream region (inflow, fringe) is floating,
    # the downstream one has the outflow; the corrected fringe closes both the upstream
    # region's balance and the hole's
    source = _StreamWithSource(0.5)
    layout = _duct(source, region=lambda x, y: np.abs(x - 0.7) < 0.2)
    layout.build()
    rt, ub, vb = _fringe_arrays(layout, source)
    bnd = rt.topo.boundary
    assert bnd.n_holes == 1 and list(rt.topo.cells.grounded) in ([False, True], [True, False])
    correct_fluxes(rt, ub, vb)
    flux = bnd.sign * bnd.area * _normal_values(bnd, ub, vb)
    scale = np.abs(flux).sum()
    upstream = int(np.nonzero(~rt.topo.cells.grounded)[0][0])
    assert abs(flux[bnd.region == upstream].sum()) < 1e-14 * scale
    assert abs(flux[bnd.hole == 0].sum()) < 1e-14 * scale
