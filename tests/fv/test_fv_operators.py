"""Sparse operators against the stencil kernels on fully ghost-filled arrays."""
import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout, PrescribedVelocity
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block_runtime import apply_reflections, divergence


def _layout(boundaries, external=False, shape=(9, 7)):
    block = FVBlock("b", origin=(0.3, -0.2), size=(1.8, 1.1), shape=shape, boundaries=boundaries)
    layout = FVLayout([block], nu=0.1)
    if external:
        layout.set_external_fringe(0, "sides", TaylorGreenSolution.from_length_scale(1.0, nu=0.1))
    rng = np.random.default_rng(11)
    layout.set_initial(velocity=lambda x, y: (rng.standard_normal(x.shape), rng.standard_normal(x.shape)),
                       project=False)
    return layout


BOUNDARY_SETS = {
    "walls": {"left": "no_slip", "right": "free_slip", "bottom": "no_slip",
              "top": PrescribedVelocity(lambda x, y, t: (1.0 + x, 0.5 * x))},
    "periodic_x_free_slip": {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "free_slip"},
    "periodic_both": {s: "periodic" for s in ("left", "right", "bottom", "top")},
    "external_top": {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "fringe"},
}


@pytest.mark.parametrize("name", sorted(BOUNDARY_SETS))
def test_velocity_laplacian_split_reproduces_full_stencil(name):
    layout = _layout(BOUNDARY_SETS[name], external=name == "external_top")
    rt = layout.runtime(0)
    blk = rt.block
    for comp, arr in (("u", rt.u), ("v", rt.v)):
        fs = rt.topo.faces[comp]
        full = np.zeros_like(arr)
        sk.laplacian(arr, blk.dx, blk.dy, full)
        boundary_only = arr.copy()
        boundary_only.ravel()[fs.unknown_flat] = 0.0
        apply_reflections(rt, comp, boundary_only, layout.time)
        offset = np.zeros_like(arr)
        sk.laplacian(boundary_only, blk.dx, blk.dy, offset)
        split = rt.lap[comp] @ arr.ravel()[fs.unknown_flat] + offset.ravel()[fs.unknown_flat]
        np.testing.assert_allclose(split, full.ravel()[fs.unknown_flat], rtol=1e-11, atol=1e-9)
        sym = rt.lap[comp] - rt.lap[comp].T
        assert abs(sym).max() < 1e-9 * abs(rt.lap[comp]).max()


@pytest.mark.parametrize("name", sorted(BOUNDARY_SETS))
def test_pressure_matrix_is_minus_divergence_of_gradient(name):
    layout = _layout(BOUNDARY_SETS[name], external=name == "external_top")
    rt = layout.runtime(0)
    blk = rt.block
    matrix = rt.poisson.matrix
    phi = np.random.default_rng(2).standard_normal(matrix.shape[0])
    gu = np.zeros(blk.array_shape("u"))
    gv = np.zeros(blk.array_shape("v"))
    for comp, arr in (("u", gu), ("v", gv)):
        fs = rt.topo.faces[comp]
        arr.ravel()[fs.unknown_flat] = rt.grad[comp] @ phi
        arr.ravel()[fs.duplicate_dst] = arr.ravel()[fs.duplicate_src]
    div = divergence(rt, gu, gv)
    np.testing.assert_allclose(matrix @ phi, -div, rtol=1e-11, atol=1e-9)
    assert abs(matrix - matrix.T).max() < 1e-12 * abs(matrix).max()
    np.testing.assert_allclose(matrix @ np.ones(matrix.shape[0]), 0.0, atol=1e-9)


def test_walls_classify_ghosts_by_side():
    layout = _layout(BOUNDARY_SETS["walls"])
    rt = layout.runtime(0)
    fu = rt.topo.faces["u"]
    # u behind the bottom no-slip wall mirrors with a = -1; v behind the right free-slip wall with +1
    bottom = fu.reflect_side == 2
    assert bottom.any() and np.all(fu.reflect_a[bottom] == -1.0)
    fv = rt.topo.faces["v"]
    right = fv.reflect_side == 1
    assert right.any() and np.all(fv.reflect_a[right] == 1.0)
    # the lid's tangential ghost carries 2 u_wall: u_ghost + u_inner = 2 (1 + x)
    top = fu.reflect_side == 3
    ghost = rt.u.ravel()[fu.reflect_dst[top]]
    inner = rt.u.ravel()[fu.reflect_src[top]]
    np.testing.assert_allclose(ghost + inner, 2.0 * (1.0 + fu.reflect_x[top]), rtol=1e-13)
