"""Bad input fails early with a message naming the block, the cell or the parameter."""
import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution

WALLS = {"left": "no_slip", "right": "no_slip", "bottom": "no_slip", "top": "no_slip"}


def _box(**kw):
    args = dict(name="box", origin=(0.0, 0.0), size=(1.0, 1.0), shape=(8, 8), boundaries=WALLS)
    args.update(kw)
    return FVBlock(**args)


@pytest.mark.parametrize("size, shape, match", [
    ((0.0, 1.0), (8, 8), "size lx = 0.0"),
    ((1.0, -2.0), (8, 8), "size ly = -2.0"),
    ((1.0, 1.0), (1, 8), "shape nx = 1"),
    ((1.0, 1.0), (8, 2.5), "shape ny = 2.5"),
])
def test_non_positive_spacing_names_block_and_parameter(size, shape, match):
    with pytest.raises(ValueError, match=f"block 'box': {match}"):
        _box(size=size, shape=shape)


def test_boundary_errors_name_the_block_and_side():
    with pytest.raises(ValueError, match="block 'box': boundary 'left'"):
        _box(boundaries={**WALLS, "left": "sticky"})
    with pytest.raises(ValueError, match="block 'box'.*periodic sides come in pairs"):
        _box(boundaries={**WALLS, "left": "periodic"})
    with pytest.raises(ValueError, match="unknown sides"):
        _box(boundaries={**WALLS, "front": "no_slip"})


@pytest.mark.parametrize("name, value, match", [
    ("nu", 0.0, "nu = 0.0 must be finite and > 0"),
    ("nu", -1e-3, "nu = -0.001"),
    ("rho0", 0.0, "rho0 = 0.0"),
    ("cfl", 1.5, r"cfl = 1.5 must be in \(0, 1.0\]"),
    ("poisson_tol", 0.0, "poisson_tol = 0.0"),
    ("overlap_fraction", 0.7, "overlap_fraction = 0.7"),
    ("interpolation", "cubic", "interpolation = 'cubic'"),
])
def test_layout_parameters_are_validated(name, value, match):
    kwargs = {"nu": 0.01, name: value}
    with pytest.raises(ValueError, match=match):
        FVLayout([_box()], **kwargs)


def test_time_step_above_the_cfl_limit_names_the_block():
    periodic = {side: "periodic" for side in WALLS}
    layout = FVLayout([_box(boundaries=periodic)], nu=0.01)
    layout.set_initial(velocity=lambda x, y: (np.ones_like(x), np.zeros_like(x)))
    limit = _box().dx  # uniform stream of speed 1 along x
    layout.step(0.9 * limit)
    with pytest.raises(ValueError, match="gives CFL .* in block 'box', above the limit 1.0"):
        layout.step(1.2 * limit)
    with pytest.raises(ValueError, match="dt = -0.1"):
        layout.step(-0.1)


def test_fringe_cell_without_donor_names_block_and_cell():
    lonely = _box(name="lonely", boundaries={**WALLS, "top": "fringe"})
    layout = FVLayout([lonely], nu=0.01)
    with pytest.raises(ValueError, match=r"block 'lonely': fringe cell \(j=8, i=\d+\).*has no donor"):
        layout.build()


def test_inner_block_sticking_out_of_its_donor_has_no_donor():
    outer = FVBlock("outer", (0.0, 0.0), (1.0, 1.0), (8, 8), WALLS)
    inner = FVBlock("inner", (0.7, 0.3), (0.5, 0.4), (10, 8))
    layout = FVLayout([outer, inner], nu=0.01)
    with pytest.raises(ValueError, match="block 'inner': fringe cell .* has no donor"):
        layout.build()


def test_external_fringe_region_is_checked():
    layout = FVLayout([_box(boundaries={**WALLS, "top": "fringe"})], nu=0.01)
    source = TaylorGreenSolution.from_length_scale(1.0, nu=0.01)
    with pytest.raises(ValueError, match=r"region mask shape \(3, 3\)"):
        layout.set_external_fringe(0, np.ones((3, 3), bool), source)
    with pytest.raises(ValueError, match="has no sample"):
        layout.set_external_fringe(0, "sides", object())
    with pytest.raises(ValueError, match="block_index = 4"):
        layout.set_external_fringe(4, "sides", source)


def test_stepping_before_initial_state_is_an_error():
    layout = FVLayout([_box()], nu=0.01)
    with pytest.raises(RuntimeError, match="set_initial"):
        layout.step(0.01)
