"""An FV region as derived from a scene: its blocks reaching across each SPH interface by
the overlap and the fringe rows, the fringe mask fed by the SPH, and the optional finer
block (see :mod:`hybrid.setup.derive`)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybrid.setup.plan import SIDE_AXIS, overlap_cells, side_condition
from hybrid.setup.scene import FV, FreeSlip, NoSlip, Outflow, Scene, SceneError, Velocity
from hybrid.setup.sph_part import SPHPart


CHIMERA_ROWS = 6
"""Coarse cells by which the bulk FV block reaches into a finer one: room for both
fringes' biquadratic donor stencils; a wider overlap also takes fewer Schwarz sweeps a step
(validation/RESULTS.md, "Standing wave, SPH coupled with FV", the finer FV block)."""


# -- FV regions -------------------------------------------------------------------------------
@dataclass
class FVPart:
    """An FV region as derived: the blocks, the block fed by the SPH and its fringe mask."""

    region: FV
    blocks: list
    fringe_block: str | None
    fringe_mask: np.ndarray | None
    levels: dict[str, float]


def _fv_side(scene: Scene, side: str) -> Any:
    condition = side_condition(scene, side)
    if condition is None:
        return "fringe"
    if isinstance(condition, NoSlip):
        return "no_slip"
    if isinstance(condition, FreeSlip):
        return "free_slip"
    if isinstance(condition, Velocity):
        return condition.velocity
    if isinstance(condition, Outflow):
        from hybrid.fv.boundary import Outflow as FVOutflow

        return FVOutflow(condition.pressure, condition.sponge_length, condition.sponge_rate)
    return condition.kind


@dataclass(frozen=True)
class AxisPlan:
    """The FV block along one axis: from ``start`` with ``cells`` cells, and the SPH
    interfaces it reaches across (``fringe_low``: the fringe line below/left of an SPH
    region above/right of it, ``fringe_high`` the other way)."""

    start: float
    cells: int
    length: float
    low_side: str
    high_side: str
    fringe_lines: tuple[tuple[str, float], ...] = ()


def fv_axis_plan(scene: Scene, fv: FV, sph: SPHPart | None, axis: str) -> AxisPlan:
    """How far the FV block reaches along ``axis`` (see the module docstring)."""
    box = scene.box
    h = fv.cell_size
    lo_side, hi_side = ("left", "right") if axis == "x" else ("bottom", "top")
    d_lo, d_hi = (box.x0, box.x1) if axis == "x" else (box.y0, box.y1)
    x0, x1, y0, y1 = fv.shape.bounds()
    f_lo, f_hi = (max(x0, d_lo), min(x1, d_hi)) if axis == "x" else (max(y0, d_lo), min(y1, d_hi))
    crossing = [] if sph is None else [e for e in sph.edges if e.neighbour == fv.name and SIDE_AXIS[e.side] == axis]
    tol = 1e-9 * (d_hi - d_lo)
    spans = f_lo <= d_lo + tol and f_hi >= d_hi - tol
    if spans:
        cells = int(round((d_hi - d_lo) / h))
        lines = []
        for edge in crossing:
            n = overlap_cells(fv, sph.region, scene, edge)
            if edge.side == lo_side:  # the SPH region above (right of) the line: the FV reaches up into it
                k = int(math.ceil((edge.value + n * h - d_lo) / h - 1e-9))
                lines.append(("above", d_lo + k * h))
            else:
                k = int(math.floor((edge.value - n * h - d_lo) / h + 1e-9))
                lines.append(("below", d_lo + k * h))
        return AxisPlan(d_lo, cells, d_hi - d_lo, _fv_side(scene, lo_side), _fv_side(scene, hi_side), tuple(lines))
    if len(crossing) != 1:
        raise SceneError(f"FV region {fv.name!r}: along {axis} it must span the domain or meet one SPH "
                         f"interface ({len(crossing)} found)")
    edge = crossing[0]
    n_overlap = overlap_cells(fv, sph.region, scene, edge)
    if edge.side == hi_side:  # the FV region lies above (right of) the SPH region: counted from its far side
        active = int(math.ceil((f_hi - (edge.value - n_overlap * h)) / h - 1e-9))
        cells = active + int(fv.fringe_rows)
        return AxisPlan(f_hi - cells * h, cells, cells * h, "fringe", _fv_side(scene, hi_side),
                        (("below", f_hi - active * h),))
    start = f_lo
    active = int(math.ceil((edge.value + n_overlap * h - start) / h - 1e-9))
    cells = active + int(fv.fringe_rows)
    return AxisPlan(start, cells, cells * h, _fv_side(scene, lo_side), "fringe", (("above", start + active * h),))


def fringe_mask(block, sph: SPHPart, lines_x, lines_y) -> np.ndarray:
    """The extended cells of ``block`` past the fringe lines inside the SPH region (the
    periodic ghost entries left out: they are copies)."""
    xc, yc = block.mesh("p")
    rect = sph.rect
    mask = (xc >= rect.x0) & (xc <= rect.x1) & (yc >= rect.y0) & (yc <= rect.y1)
    for direction, line in lines_x:
        mask &= (xc > line) if direction == "above" else (xc < line)
    for direction, line in lines_y:
        mask &= (yc > line) if direction == "above" else (yc < line)
    if block.periodic_x:
        mask[:, 0] = mask[:, -1] = False
    if block.periodic_y:
        mask[0, :] = mask[-1, :] = False
    return mask


def build_fv(scene: Scene, fv: FV, sph: SPHPart | None):
    """The FV layout of one region (module docstring); returns (layout, FVPart)."""
    from hybrid.fv.block import FVBlock
    from hybrid.fv.layout import FVLayout

    px = fv_axis_plan(scene, fv, sph, "x")
    py = fv_axis_plan(scene, fv, sph, "y")
    sides = {"left": px.low_side, "right": px.high_side, "bottom": py.low_side, "top": py.high_side}
    levels: dict[str, float] = {}
    blocks = []
    fringe_block, mask = None, None
    if fv.refinement == 1 or sph is None:
        block = FVBlock(fv.name, (px.start, py.start), (px.length, py.length), (px.cells, py.cells), sides)
        blocks.append(block)
        if sph is not None:
            fringe_block, mask = fv.name, fringe_mask(block, sph, px.fringe_lines, py.fringe_lines)
    else:
        blocks, fringe_block, mask = refined_blocks(scene, fv, sph, px, py, sides)
    if sph is not None:
        for edge in (e for e in sph.edges if e.neighbour == fv.name):
            if edge.side == "bottom":
                levels.update(sph_interface=edge.value, band_bottom=edge.value - sph.region.band,
                              fringe_level=py.fringe_lines[0][1], fv_top=py.start + py.length)
            elif edge.side == "top":
                levels.update(sph_interface=edge.value, band_top=edge.value + sph.region.band,
                              fringe_level=py.fringe_lines[0][1], fv_bottom=py.start)
            else:
                levels[f"sph_interface_{edge.side}"] = edge.value
        for direction, line in px.fringe_lines:
            levels[f"fringe_{'left' if direction == 'above' else 'right'}"] = line
    acceleration = scene.fluid.acceleration
    layout = FVLayout(blocks, nu=scene.fluid.viscosity, rho0=scene.fluid.rho0,
                      gravity=(acceleration[0], acceleration[1]), cfl=fv.cfl, max_dt=fv.max_dt,
                      **dict(fv.options))
    return layout, FVPart(fv, blocks, fringe_block, mask, levels)


def refined_blocks(scene: Scene, fv: FV, sph: SPHPart, px: AxisPlan, py: AxisPlan, sides: dict):
    """A bulk block and a block ``refinement`` times finer over the band, the overlap and the
    fringe of a horizontal interface, on the coarse grid's lines; the bulk reaches
    CHIMERA_ROWS coarse cells into the fine block."""
    from hybrid.fv.block import FVBlock

    if not py.fringe_lines or px.fringe_lines or py.fringe_lines[0][0] != "above":
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement} is derived for a horizontal "
                         "SPH interface above the FV region only")
    h, r = fv.cell_size, int(fv.refinement)
    interface = [e for e in sph.edges if e.neighbour == fv.name][0]
    active = int(round((py.fringe_lines[0][1] - py.start) / h))
    band_bottom = interface.value - sph.region.band
    rows_below = int(math.floor((band_bottom - py.start) / h + 1e-9)) - int(fv.fine_margin)
    if rows_below < 3:
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement}: the fine block would start "
                         f"{rows_below} coarse cells above the bottom (at least 3); lower fine_margin or "
                         f"raise the SPH region {sph.region.name!r}")
    if rows_below + CHIMERA_ROWS >= active:
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement}: the bulk block, reaching "
                         f"{CHIMERA_ROWS} coarse cells into the fine one, would pass the fringe level; raise "
                         "fine_margin or refine the cells")
    rows = py.cells - rows_below
    bulk = FVBlock("bulk", (px.start, py.start), (px.length, (rows_below + CHIMERA_ROWS) * h),
                   (px.cells, rows_below + CHIMERA_ROWS), sides)
    near_sides = {"left": sides["left"], "right": sides["right"], "bottom": "fringe", "top": "fringe"}
    near = FVBlock("near", (px.start, py.start + rows_below * h), (px.length, rows * h),
                   (r * px.cells, r * rows), near_sides)
    return [bulk, near], "near", fringe_mask(near, sph, px.fringe_lines, py.fringe_lines)
