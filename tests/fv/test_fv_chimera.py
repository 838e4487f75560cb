"""Two overlapping blocks (coarse periodic background, finer inner block) on the Taylor-Green
vortex: second-order convergence, compatible fringe fluxes, finest-block sampling."""
import math

import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv.analysis import fitted_order, pressure_errors, velocity_errors
from hybrid.fv.topology import CELL_FRINGE, CELL_HOLE

L = 2.0 * math.pi
PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}


def _chimera(n, nu=0.05, **options):
    # inner block on whole coarse cells, at half the coarse spacing, off the symmetry lines
    inner = FVBlock("inner", (L * 9 / 32, L * 11 / 32), (L * 12 / 32, L * 12 / 32), (n * 3 // 4, n * 3 // 4))
    return FVLayout([FVBlock("background", (0.0, 0.0), (L, L), (n, n), PERIODIC), inner], nu=nu, **options)


def _run(layout, exact, t_end, cfl=0.4):
    h = min(b.dx for b in layout.blocks)
    steps = int(math.ceil(t_end / (cfl * h)))
    dt = t_end / steps
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))
    stats = []
    for _ in range(steps):
        layout.step(dt)
        stats.append(dict(layout.last_stats))
    return stats


def test_two_block_layout_converges_at_second_order():
    nu, t_end = 0.05, 0.5
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    spacings, errors, p_errors = [], [], []
    for n in (16, 32, 64):
        layout = _chimera(n, nu)
        stats = _run(layout, exact, t_end)
        dt = t_end / len(stats)
        spacings.append(L / n)
        errors.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).rms)
        # absolute pressure: the inner block follows the background, the layout keeps its mean
        p_errors.append(pressure_errors(layout, lambda x, y: exact.pressure(x, y, t_end - 0.5 * dt),
                                        remove_mean=False).max)
    assert fitted_order(spacings, errors) >= 1.9
    assert fitted_order(spacings, p_errors) >= 1.9


def test_fringe_fluxes_are_compatible_and_iteration_converges():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    layout = _chimera(32, schwarz_tol=1e-9)
    stats = _run(layout, exact, 0.2)
    assert max(s["flux_before_correction"] for s in stats) > 1e-8  # interpolation is not conservative
    assert max(s["flux_relative_after_correction"] for s in stats) < 1e-12
    assert max(s["schwarz_change"] for s in stats) <= 1e-9
    assert layout.diagnostics()["max_div"] < 1e-6


def test_hole_and_fringe_cells_are_found():
    layout = _chimera(32)
    layout.build()
    status = layout.topology("background").cells.status
    assert (status == CELL_HOLE).any()
    assert (status == CELL_FRINGE).any()
    inner = layout.topology("inner").cells.status
    # the inner block's ghost ring is fringe, its cells are all solved
    assert np.all(inner[1:-1, 1:-1] == 0)
    assert np.all(inner[0, 1:-1] == CELL_FRINGE) and np.all(inner[-1, 1:-1] == CELL_FRINGE)


def test_sampling_prefers_the_finest_block():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    layout = _chimera(16)
    _run(layout, exact, 0.1)
    x = np.array([2.5, 3.0, 3.3])
    y = np.array([2.6, 3.1, 3.9])
    got = layout.sample(x, y, layout.time)
    inner = layout.runtime("inner")
    from hybrid.fv.topology import bilinear_stencil
    for name, arr in (("u", inner.u), ("v", inner.v), ("p", inner.p_level)):
        _, flat, weights = bilinear_stencil(inner.block, name, x, y)
        np.testing.assert_allclose(getattr(got, name), (weights * arr.ravel()[flat]).sum(axis=1), rtol=1e-13)


def test_energy_counts_overlapping_cells_once():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    layout = _chimera(32)
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0), project=False)
    # pi^2 F^2 for the vortex on [0, 2 pi]^2; the composite quadrature is second order
    assert layout.diagnostics()["kinetic_energy"] == pytest.approx(math.pi**2, rel=5e-3)


def _reference_sample(layout, comp, x, y, theta):
    """Plain numpy version of FVLayout.sample's first pass: the finest block whose owned
    entries cover the bilinear stencil, values linear in time between the two levels."""
    from hybrid.fv.topology import bilinear_stencil, stencil_owned
    values = np.full(x.size, np.nan)
    todo = np.ones(x.size, dtype=bool)
    for name in ("inner", "background"):
        rt = layout.runtime(name)
        rows = np.flatnonzero(todo)
        inside, flat, weights = bilinear_stencil(rt.block, comp, x[rows], y[rows])
        owned = rt.topo.cells.owned if comp == "p" else rt.topo.faces[comp].owned
        ok = inside & stencil_owned(owned, flat, weights)
        now = {"u": rt.u, "v": rt.v, "p": rt.p_level}[comp].ravel()
        old = {"u": rt.u_old, "v": rt.v_old, "p": rt.p_level_old}[comp].ravel()
        sel = rows[ok]
        w = weights[ok]
        values[sel] = theta * (w * now[flat[ok]]).sum(axis=1) + (1 - theta) * (w * old[flat[ok]]).sum(axis=1)
        todo[sel] = False
    return values


def test_compiled_sampling_matches_the_numpy_reference_in_space_and_time():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    layout = _chimera(16)
    _run(layout, exact, 0.2)
    rng = np.random.default_rng(3)
    # points all over the periodic square and beyond it (wrapped), many inside the inner block
    x = rng.uniform(-1.0, L + 1.0, 400)
    y = rng.uniform(-1.0, L + 1.0, 400)
    t_old, t_new = layout.time_old, layout.time
    for theta in (1.0, 0.3):
        got = layout.sample(x, y, t_old + theta * (t_new - t_old))
        for comp in ("u", "v", "p"):
            xw = np.mod(x, L)
            yw = np.mod(y, L)
            ref = _reference_sample(layout, comp, xw, yw, theta)
            served = np.isfinite(ref)
            assert served.mean() > 0.95
            np.testing.assert_allclose(getattr(got, comp)[served], ref[served], rtol=1e-12, atol=1e-14)


def _strip_layout(n, nu=0.05, external_top=False):
    """A finer strip over the whole periodic width of the background, fringe below and above
    (or fed by the exact solution above): its ghost row's stencils cross the seam x = 0."""
    strip = FVBlock("strip", (0.0, L * 10 / 32), (L, L * 12 / 32), (2 * n, n * 3 // 4),
                    {"left": "periodic", "right": "periodic", "bottom": "fringe", "top": "fringe"})
    layout = FVLayout([FVBlock("background", (0.0, 0.0), (L, L), (n, n), PERIODIC), strip], nu=nu)
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    if external_top:
        rows = np.zeros((strip.ny + 2, strip.nx + 2), dtype=bool)
        rows[-3:, 1:-1] = True  # its top two rows and the ghost row above them
        layout.set_external_fringe("strip", rows, exact)
    return layout, exact


def test_a_strip_across_the_periodic_seam_converges_at_second_order():
    nu, t_end = 0.05, 0.5
    spacings, errors = [], []
    for n in (16, 32, 64):
        layout, exact = _strip_layout(n, nu)
        _run(layout, exact, t_end)
        spacings.append(L / n)
        errors.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).rms)
    assert fitted_order(spacings, errors) >= 1.9


def test_a_block_with_an_external_fringe_matches_its_pressure_level_beside_it_only():
    # the strip's chimera fringe below lies where the external source need not reach: its
    # pressure level is matched on the cells beside the external rows alone
    layout, exact = _strip_layout(32, external_top=True)
    layout.build()
    topo = layout.topology("strip")
    cells = topo.cells
    match_rows = np.unravel_index(cells.match_flat, cells.status.shape)[0]
    assert match_rows.size and match_rows.min() >= cells.status.shape[0] - 5
    assert topo.faces["v"].fringe_flat.size  # the chimera fringe below is still there
    stats = _run(layout, exact, 0.2)
    assert max(s["flux_relative_after_correction"] for s in stats) < 1e-12
    assert velocity_errors(layout, lambda x, y: exact.velocity(x, y, 0.2)).rms < 1e-2
