"""External fringes: cells of a block whose values come from another solver, any
:class:`~hybrid.protocol.ExternalSolution`, sampled at t^n and t^{n+1}; and the flux
correction that makes each block's Poisson problem compatible with its fringe values."""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybrid.protocol import ExternalSolution
from hybrid.fv.block import FVBlock
from hybrid.fv.block_runtime import BlockRuntime

logger = logging.getLogger(__name__)


@dataclass
class ExternalFringe:
    mask: np.ndarray  # extended cell mask
    source: ExternalSolution
    follow_level: bool = True
    """The block's pressure level follows the source's (else the layout keeps its own)."""


def region_mask(blk: FVBlock, region: Any) -> np.ndarray:
    """The extended cell mask ``(ny + 2, nx + 2)`` of an external fringe region.

    ``region`` is ``"sides"``, a mask over the cells or the extended cells, or a callable
    ``(x, y) -> bool`` of cell centres (see :meth:`~hybrid.fv.layout.FVLayout.set_external_fringe`).
    """
    ny, nx = blk.ny, blk.nx
    if isinstance(region, str):
        if region != "sides":
            raise ValueError(f"block {blk.name!r}: region {region!r} must be 'sides', a mask or a callable")
        mask = np.zeros((ny + 2, nx + 2), dtype=bool)
        for side, where in (("left", (slice(1, ny + 1), 0)), ("right", (slice(1, ny + 1), nx + 1)),
                            ("bottom", (0, slice(1, nx + 1))), ("top", (ny + 1, slice(1, nx + 1)))):
            if blk.bc[side].kind == "fringe":
                mask[where] = True
        if not mask.any():
            raise ValueError(f"block {blk.name!r}: region 'sides' but no side is 'fringe'")
    elif callable(region):
        xc, yc = blk.mesh("p")
        mask = np.asarray(region(xc, yc), dtype=bool)
        if mask.shape != xc.shape:
            raise ValueError(f"block {blk.name!r}: region callable returned shape {mask.shape}, "
                             f"expected {xc.shape}")
    else:
        mask = np.asarray(region, dtype=bool)
        if mask.shape == (ny, nx):
            mask = np.pad(mask, 1, constant_values=False)
        elif mask.shape != (ny + 2, nx + 2):
            raise ValueError(f"block {blk.name!r}: region mask shape {mask.shape} must be "
                             f"{(ny, nx)} or {(ny + 2, nx + 2)}")
    if not mask.any():
        raise ValueError(f"block {blk.name!r}: external fringe region selects no cell")
    return mask


def external_points(rt: BlockRuntime) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """(name, flat indices, x, y) of the entries that take external values: u and v faces,
    p cells and the cells matching the pressure level (only if the block has external cells)."""
    topo = rt.topo
    out = []
    for name, flat, (x, y) in (("u", topo.faces["u"].external_flat, (topo.faces["u"].x, topo.faces["u"].y)),
                               ("v", topo.faces["v"].external_flat, (topo.faces["v"].x, topo.faces["v"].y)),
                               ("p", topo.cells.external_flat, (topo.cells.x, topo.cells.y)),
                               ("match", topo.cells.match_flat, (topo.cells.x, topo.cells.y))):
        if name == "match" and not topo.has_external:
            flat = flat[:0]
        out.append((name, flat, x.ravel()[flat], y.ravel()[flat]))
    return out


class ExternalFringes:
    """The external fringes of a layout: per block index, the regions in the order they were
    set (a later region takes the cells it shares with an earlier one) and their sources."""

    def __init__(self) -> None:
        self.entries: dict[int, list[ExternalFringe]] = {}

    def add(self, k: int, mask: np.ndarray, source: ExternalSolution, follow_level: bool = True) -> None:
        self.entries.setdefault(k, []).append(ExternalFringe(mask, source, bool(follow_level)))

    def follow_level(self, k: int) -> bool:
        """Whether block ``k``'s pressure level follows one of its external sources."""
        return any(e.follow_level for e in self.entries.get(k, []))

    def remove_last(self, k: int) -> None:
        self.entries[k].pop()

    def mask(self, k: int) -> np.ndarray | None:
        """Union of the block's external regions (None if it has none)."""
        entries = self.entries.get(k)
        if not entries:
            return None
        mask = entries[0].mask.copy()
        for e in entries[1:]:
            mask |= e.mask
        return mask

    def describe(self, blocks: list[FVBlock]) -> dict[str, list[str]]:
        """Block name -> the type names of its sources, for the layout's parameters."""
        return {blocks[k].name: [type(e.source).__name__ for e in entries]
                for k, entries in self.entries.items()}

    def assign_sources(self, k: int, rt: BlockRuntime) -> None:
        """Which source feeds each external entry of block ``k``."""
        entries = self.entries.get(k, [])
        topo = rt.topo
        for name, flat, arr_kind in (("u", topo.faces["u"].external_flat, "u"),
                                     ("v", topo.faces["v"].external_flat, "v"),
                                     ("p", topo.cells.external_flat, "p"),
                                     ("match", topo.cells.match_flat, "p")):
            index = np.zeros(flat.size, dtype=np.int64)
            if name != "match" and flat.size and len(entries) > 1:
                shape = topo.block.array_shape(arr_kind)
                J, I = np.divmod(flat, shape[1])
                for e_index in range(len(entries) - 1, -1, -1):
                    mask = entries[e_index].mask
                    if arr_kind == "u":
                        hit = mask[J, np.clip(I - 1, 0, mask.shape[1] - 1)] | mask[J, np.clip(I, 0, mask.shape[1] - 1)]
                    elif arr_kind == "v":
                        hit = mask[np.clip(J - 1, 0, mask.shape[0] - 1), I] | mask[np.clip(J, 0, mask.shape[0] - 1), I]
                    else:
                        hit = mask[J, I]
                    index[hit] = e_index
            rt.external_source_index[name] = index

    def sample(self, runtime: list[BlockRuntime], t: float, store_as: str) -> None:
        """Sample every external source at its fringe points (one call per source)."""
        for k, rt in enumerate(runtime):
            entries = self.entries.get(k, [])
            result = {name: np.zeros(flat.size) for name, flat, _, _ in external_points(rt)}
            if entries:
                points = external_points(rt)
                for e_index, entry in enumerate(entries):
                    xs, ys, slots = [], [], []
                    for name, flat, x, y in points:
                        sel = rt.external_source_index[name] == e_index
                        xs.append(x[sel])
                        ys.append(y[sel])
                        slots.append((name, sel))
                    x_all = np.concatenate(xs)
                    y_all = np.concatenate(ys)
                    if x_all.size == 0:
                        continue
                    sample = entry.source.sample(x_all, y_all, t)
                    start = 0
                    for name, sel in slots:
                        count = int(sel.sum())
                        part = slice(start, start + count)
                        start += count
                        field_values = {"u": sample.u, "v": sample.v}.get(name, sample.p)
                        result[name][sel] = np.asarray(field_values, dtype=float)[part]
                for name, values in result.items():
                    if not np.all(np.isfinite(values)):
                        raise ValueError(f"block {rt.block.name!r}: external source returned "
                                         f"non-finite {name} values at t = {t}")
            if store_as == "old":
                rt.external_old = result
            else:
                rt.external_new = result


def correct_fluxes(rt: BlockRuntime, ub: np.ndarray, vb: np.ndarray) -> None:
    """Shift the fringe normal velocities so each active region that does not touch an
    outflow side has zero net outflow, and no net flux crosses the fringe of an enclosed
    external hole (:func:`~hybrid.fv.topology.enclosed_external_holes`).

    A region touching an outflow side is left alone by the first condition: its outflow
    faces are unknowns of the projection and take up whatever the other boundary faces
    bring in. The second holds in every region: an incompressible flow carries no net flux
    into a region bounded by its own fluid and closed walls, while a weakly compressible
    external solver hands its fringe the flux of its density changes; left in, that flux
    is a source the FV pressure answers with the inertia of all the fluid between the
    hole and the outflow (docs/decisions.md, "An enclosed external hole takes no net
    flux"). Each condition is a row ``sum_f B_rf q_f = 0`` over the face fluxes ``q_f``;
    the adjustable faces take the correction of least ``sum_f a_f dv_f^2`` (``a_f`` the
    face area), ``dv_f = -s_f sum_r B_rf lambda_r`` with ``(B A B^T) lambda = B q``, which
    for one condition is the uniform shift by net flux over fringe area."""
    bnd = rt.topo.boundary
    if bnd.flat.size == 0:
        rt.flux_before = rt.flux_after = rt.flux_scale = 0.0
        rt.hole_flux_before = rt.hole_flux_after = 0.0
        return
    n_regions = rt.topo.cells.n_components
    n_holes = bnd.n_holes
    floating = ~rt.topo.cells.grounded
    is_u = bnd.component == 0
    values = np.empty(bnd.flat.size)
    values[is_u] = ub.ravel()[bnd.flat[is_u]]
    values[~is_u] = vb.ravel()[bnd.flat[~is_u]]
    flux = bnd.sign * bnd.area * values
    adjustable_area = np.bincount(bnd.region, weights=bnd.area * bnd.adjustable,
                                  minlength=n_regions) * floating
    rt.flux_scale = float(np.abs(flux).sum())
    net = _constraint_nets(bnd, flux, floating, n_regions, n_holes)
    rt.flux_before = float(np.abs(net[:n_regions]).max())
    rt.hole_flux_before = float(np.abs(net[n_regions:]).max()) if n_holes else 0.0
    if (adjustable_area == 0).any() and (np.abs(net[:n_regions][adjustable_area == 0])
                                         > 1e-12 * max(rt.flux_scale, 1e-300)).any():
        logger.warning("block %s: net boundary flux %.3e with no fringe face to correct it",
                       rt.block.name, float(np.abs(net[:n_regions][adjustable_area == 0]).max()))
    if n_holes == 0:
        shift = np.where(adjustable_area > 0, net / np.where(adjustable_area > 0, adjustable_area, 1.0), 0.0)
        per_face = shift[bnd.region]
    else:
        per_face = _least_correction(bnd, net, floating, adjustable_area, n_regions, n_holes)
    corrected = values - bnd.adjustable * bnd.sign * per_face
    ub.ravel()[bnd.flat[is_u]] = corrected[is_u]
    vb.ravel()[bnd.flat[~is_u]] = corrected[~is_u]
    after = _constraint_nets(bnd, bnd.sign * bnd.area * corrected, floating, n_regions, n_holes)
    rt.flux_after = float(np.abs(after[:n_regions]).max())
    rt.hole_flux_after = float(np.abs(after[n_regions:]).max()) if n_holes else 0.0


def _constraint_nets(bnd, flux: np.ndarray, floating: np.ndarray, n_regions: int,
                     n_holes: int) -> np.ndarray:
    """The net flux of each condition of :func:`correct_fluxes`: the floating regions'
    (zero for grounded ones), then the enclosed holes' (out of the FV fluid into the hole)."""
    region_net = np.bincount(bnd.region, weights=flux, minlength=n_regions) * floating
    in_hole = bnd.hole >= 0
    hole_net = np.bincount(bnd.hole[in_hole], weights=flux[in_hole], minlength=n_holes)
    return np.concatenate([region_net, hole_net])


def _least_correction(bnd, net: np.ndarray, floating: np.ndarray, adjustable_area: np.ndarray,
                      n_regions: int, n_holes: int) -> np.ndarray:
    """``sum_r B_rf lambda_r`` per boundary face for the conditions of :func:`correct_fluxes`
    (least squares: conditions that repeat one another, a floating region whose only fringe
    is one hole, are consistent and share their multiplier)."""
    n_rows = n_regions + n_holes
    region_row = np.where(floating[bnd.region] & bnd.adjustable, bnd.region, -1)
    hole_row = np.where(bnd.hole >= 0, n_regions + bnd.hole, -1)
    matrix = np.zeros((n_rows, n_rows))
    for a in (region_row, hole_row):
        for b in (region_row, hole_row):
            both = (a >= 0) & (b >= 0)
            np.add.at(matrix, (a[both], b[both]), bnd.area[both])
    used = np.diag(matrix) > 0
    multipliers = np.zeros(n_rows)
    if used.any():
        sub = matrix[np.ix_(used, used)]
        multipliers[used] = np.linalg.lstsq(sub, net[used], rcond=None)[0]
    return (np.where(region_row >= 0, multipliers[np.maximum(region_row, 0)], 0.0)
            + np.where(hole_row >= 0, multipliers[np.maximum(hole_row, 0)], 0.0))
