"""Integrals and output fields of a layout: the cells counted once over overlapping blocks,
kinetic energy, enstrophy, divergence, and the centred fields of each block."""
from __future__ import annotations

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput, Watched
from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block_runtime import BlockRuntime
from hybrid.fv.kinds import CELL_ACTIVE


def counted_cells(runtime: list[BlockRuntime], rt: BlockRuntime) -> np.ndarray:
    """Active cells not covered by a finer block (each point of space counted once)."""
    cells = rt.topo.cells
    counted = cells.status == CELL_ACTIVE
    counted &= (cells.canonical.ravel() == np.arange(cells.status.size)).reshape(cells.status.shape)
    for other in runtime:
        if other.topo.priority > rt.topo.priority:
            ob = other.block
            counted &= ~((cells.x > ob.x0) & (cells.x < ob.x1) & (cells.y > ob.y0) & (cells.y < ob.y1))
    return counted


def composite_mean(runtime: list[BlockRuntime], attribute: str) -> float:
    """Area mean of a pressure array over the counted cells of every block."""
    total = area = 0.0
    for rt in runtime:
        counted = counted_cells(runtime, rt)
        cell_area = rt.block.dx * rt.block.dy
        total += cell_area * float(getattr(rt, attribute)[counted].sum())
        area += cell_area * float(counted.sum())
    return total / area if area > 0 else 0.0


def node_vorticity(rt: BlockRuntime) -> tuple[np.ndarray, np.ndarray]:
    """Vorticity at the nodes and where all four faces around a node hold values."""
    blk = rt.block
    nodes = np.zeros((blk.ny + 3, blk.nx + 3))
    sk.vorticity_nodes(rt.u, rt.v, blk.dx, blk.dy, nodes)
    has_u = rt.topo.faces["u"].kind != 0
    has_v = rt.topo.faces["v"].kind != 0
    valid = np.zeros(nodes.shape, dtype=bool)
    valid[1:-1, 1:-1] = has_u[1:, 1:-1] & has_u[:-1, 1:-1] & has_v[1:-1, 1:] & has_v[1:-1, :-1]
    return np.where(valid, nodes, 0.0), valid


def corner_mean(nodes: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Mean over the valid corner nodes of each cell (NaN where none is valid)."""
    total = nodes[:-1, :-1] + nodes[:-1, 1:] + nodes[1:, :-1] + nodes[1:, 1:]
    count = (valid[:-1, :-1].astype(int) + valid[:-1, 1:] + valid[1:, :-1] + valid[1:, 1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def centre_fields(rt: BlockRuntime) -> dict[str, np.ndarray]:
    """u, v, vorticity and divergence at the cell centres of the extended grid."""
    blk = rt.block
    u, v = rt.u, rt.v
    uc = 0.5 * (u[:, :-1] + u[:, 1:])
    vc = 0.5 * (v[:-1, :] + v[1:, :])
    nodes, valid = node_vorticity(rt)
    wc = corner_mean(nodes, valid)
    div = np.zeros(blk.array_shape("p"))
    sk.divergence(u, v, blk.dx, blk.dy, div)
    return {"u": uc, "v": vc, "vorticity": wc, "divergence": div}


def flow_diagnostics(runtime: list[BlockRuntime], rho0: float) -> dict[str, float]:
    """Kinetic energy, enstrophy, max |div u| and max speed over the layout.

    Energy and enstrophy are MAC-consistent: each counted cell (active, not covered by
    a finer block) takes half of u^2 on its two u faces and of v^2 on its two v faces,
    and the mean of omega^2 over its corner nodes (those whose four faces hold values).
    """
    kinetic = enstrophy = 0.0
    max_div = 0.0
    max_speed = 0.0
    for rt in runtime:
        blk = rt.block
        u, v = rt.u, rt.v
        counted = counted_cells(runtime, rt)
        area = blk.dx * blk.dy
        u2 = 0.5 * (u[:, :-1] ** 2 + u[:, 1:] ** 2)
        v2 = 0.5 * (v[:-1, :] ** 2 + v[1:, :] ** 2)
        kinetic += 0.5 * rho0 * area * float(np.sum((u2 + v2)[counted]))
        nodes, valid = node_vorticity(rt)
        w2 = corner_mean(nodes**2, valid)
        enstrophy += area * float(np.nansum(w2[counted]))
        fields = centre_fields(rt)
        active = rt.topo.cells.active_flat
        max_div = max(max_div, float(np.abs(fields["divergence"].ravel()[active]).max()))
        speed = np.sqrt(fields["u"] ** 2 + fields["v"] ** 2)
        max_speed = max(max_speed, float(speed[rt.topo.cells.status == CELL_ACTIVE].max()))
    return {"kinetic_energy": kinetic, "enstrophy": enstrophy, "max_div": max_div,
            "max_speed": max_speed}


RELATIVE_DIVERGENCE_BOUND = 1e-4
"""Largest ``h max|div u| / max|u|`` over the active cells that
:meth:`~hybrid.fv.layout.FVLayout.watch` lets a run reach: the projection leaves the
divergence at the Poisson solve's tolerance, far below it; above it the field is no longer
the incompressible one the solver stands for (a failed solve, an incompatible fringe).
See docs/decisions.md, "Weakly compressible watch"."""


def divergence_watch(runtime: list[BlockRuntime]) -> Watched:
    """The relative divergence ``h max|div u| / max|u|`` of the active cells and where its
    largest value sits."""
    worst = None
    speed = 0.0
    for rt in runtime:
        fields = centre_fields(rt)
        active = rt.topo.cells.status == CELL_ACTIVE
        speed = max(speed, float(np.sqrt(fields["u"] ** 2 + fields["v"] ** 2)[active].max()))
        div = np.where(active, np.abs(fields["divergence"]), 0.0) * min(rt.block.dx, rt.block.dy)
        j, i = np.unravel_index(int(np.argmax(div)), div.shape)
        if worst is None or div[j, i] > worst[0]:
            worst = (float(div[j, i]), rt, j, i)
    value, rt, j, i = worst
    return Watched(value / max(speed, 1e-300), None, RELATIVE_DIVERGENCE_BOUND,
                   "h max|div u| / max|u| of the active cells at the projection's tolerance",
                   f"cell (row {j - 1}, column {i - 1}) of block {rt.block.name!r}",
                   (float(rt.topo.cells.x[j, i]), float(rt.topo.cells.y[j, i])))


def side_flux(rt: BlockRuntime, side: str) -> float:
    """Outward volume flux (per unit depth) through one side of a block, from its faces."""
    blk = rt.block
    nx, ny = blk.nx, blk.ny
    if side == "left":
        return -float(rt.u[1:ny + 1, 1].sum()) * blk.dy
    if side == "right":
        return float(rt.u[1:ny + 1, nx + 1].sum()) * blk.dy
    if side == "bottom":
        return -float(rt.v[1, 1:nx + 1].sum()) * blk.dx
    if side == "top":
        return float(rt.v[ny + 1, 1:nx + 1].sum()) * blk.dx
    raise ValueError(f"side = {side!r} must be one of ('left', 'right', 'bottom', 'top')")


def output_grids(runtime: list[BlockRuntime]) -> dict[str, ParticleOutput | GridOutput]:
    """One grid per block: u, v, p, vorticity, divergence and cell status at centres."""
    out: dict[str, ParticleOutput | GridOutput] = {}
    for rt in runtime:
        blk = rt.block
        xc, yc = blk.cell_centres()
        fields = centre_fields(rt)
        inner = (slice(1, -1), slice(1, -1))
        out[blk.name] = GridOutput(
            x_centres=xc, y_centres=yc,
            fields={"u": fields["u"][inner].copy(), "v": fields["v"][inner].copy(),
                    "p": rt.p_level[inner].copy(),
                    "vorticity": fields["vorticity"][inner].copy(),
                    "divergence": fields["divergence"][inner].copy(),
                    "status": rt.topo.cells.status[inner].astype(float)})
    return out
