"""Which cells of each block are solved, which are fringe, and where each value comes from.

Built once per layout (plain numpy, no numba: it runs once).

Cells (extended grid, see :mod:`hybrid.fv.block`) are ``ACTIVE`` (solved), ``FRINGE``
(values interpolated from a donor block), ``EXTERNAL`` (values from an external
solution), ``HOLE`` (unused) or ``WALL`` (ghost cell behind a physical wall or an outflow
side; behind an outflow its pressure is the Dirichlet reflection ``2 p_out - p_inside``). Periodic
ghost cells are copies of their images: every array entry has a *canonical* entry, itself
for non-periodic positions.

Faces of each velocity component are

* ``UNKNOWN``: both neighbouring cells active; solved by the momentum predictor;
* ``WALL``: on a wall side; the normal velocity is the boundary value;
* ``REFLECT``: tangential ghost behind a wall, ``value = a * mirror + b``;
* ``FRINGE`` / ``EXTERNAL``: taken from a donor block / an external solution;
* ``UNUSED``: not needed by any stencil.

A fringe face next to an active cell is a boundary face of that block's Poisson problem:
its normal velocity is adjusted so that every Poisson problem is compatible, and so that
no net flux crosses the fringe of an *enclosed* external hole (a connected set of
external cells bounded by active cells and closed walls only; see
:func:`enclosed_external_holes` and docs/decisions.md, "An enclosed external hole takes
no net flux").

The codes live in :mod:`hybrid.fv.kinds`, the face rules in :mod:`hybrid.fv.faces`, the
interpolation stencils in :mod:`hybrid.fv.stencils`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from hybrid.fv.block import FVBlock
from hybrid.fv.faces import FaceSet, cell_of_face, check_and_trim, classify_faces
from hybrid.fv.kinds import (CELL_ACTIVE, CELL_NAMES, CELL_EXTERNAL, CELL_FRINGE, CELL_HOLE, CELL_WALL,
                             FACE_EXTERNAL, FACE_FRINGE, FACE_UNKNOWN, SIDE_BOTTOM, SIDE_LEFT,
                             SIDE_NAMES, SIDE_RIGHT, SIDE_TOP, canonical_map, propagate,
                             side_kind)
from hybrid.fv.stencils import biquadratic_stencil, bilinear_stencil, stencil_owned


@dataclass
class CellSet:
    """Classification of one block's cells (pressure)."""

    status: np.ndarray
    canonical: np.ndarray
    active_flat: np.ndarray
    active_number: np.ndarray
    wall_dst: np.ndarray
    wall_src1: np.ndarray
    wall_src2: np.ndarray
    wall_c1: np.ndarray
    wall_c2: np.ndarray
    dirichlet_dst: np.ndarray
    dirichlet_src: np.ndarray
    dirichlet_value: np.ndarray
    fringe_flat: np.ndarray
    external_flat: np.ndarray
    duplicate_dst: np.ndarray
    duplicate_src: np.ndarray
    owned: np.ndarray
    component: np.ndarray
    n_components: int
    grounded: np.ndarray
    match_flat: np.ndarray
    x: np.ndarray
    y: np.ndarray

    @property
    def n_active(self) -> int:
        return int(self.active_flat.size)

    @property
    def has_outflow(self) -> bool:
        """True if a region of the block touches an outflow side (its pressure level is set)."""
        return bool(self.grounded.any())


@dataclass
class BoundaryFaces:
    """Faces bounding the active region: their outward sign, area, adjustability."""

    component: np.ndarray  # 0 for u, 1 for v
    flat: np.ndarray
    sign: np.ndarray
    area: np.ndarray
    adjustable: np.ndarray
    region: np.ndarray  # connected component of the active cell they bound
    hole: np.ndarray  # enclosed external hole across the face, -1 if none
    n_holes: int = 0


@dataclass
class DonorStencils:
    """Bilinear stencils into one donor block for a subset of a receiver's entries."""

    donor: int
    receiver_rows: np.ndarray  # positions in the receiver's fringe list
    flat: np.ndarray  # (n, 4) flat indices into the donor's array
    weights: np.ndarray  # (n, 4)


@dataclass
class BlockTopology:
    block: FVBlock
    priority: int
    cells: CellSet
    faces: dict[str, FaceSet]
    boundary: BoundaryFaces
    donors: dict[str, list[DonorStencils]] = field(default_factory=dict)
    match_donors: list[DonorStencils] = field(default_factory=list)
    has_chimera: bool = False
    has_external: bool = False
    follows_external_level: bool = False


# -- cells --------------------------------------------------------------------------------
def initial_cell_status(block: FVBlock, external_mask: np.ndarray | None) -> np.ndarray:
    """Status of the extended cell grid before hole cutting (canonical entries only valid)."""
    nx, ny = block.nx, block.ny
    status = np.full((ny + 2, nx + 2), CELL_ACTIVE, dtype=np.int8)
    ghost_slices = {
        SIDE_LEFT: (slice(1, ny + 1), 0),
        SIDE_RIGHT: (slice(1, ny + 1), nx + 1),
        SIDE_BOTTOM: (0, slice(1, nx + 1)),
        SIDE_TOP: (ny + 1, slice(1, nx + 1)),
    }
    for side, where in ghost_slices.items():
        kind = side_kind(block, side)
        if kind == "periodic":
            continue
        status[where] = CELL_FRINGE if kind == "fringe" else CELL_WALL
    for J in (0, ny + 1):
        for I in (0, nx + 1):
            if not block.periodic_x and not block.periodic_y:
                status[J, I] = CELL_HOLE
    if external_mask is not None:
        take = external_mask & ((status == CELL_ACTIVE) | (status == CELL_FRINGE))
        status[take] = CELL_EXTERNAL
    return status


def _core_rectangle(block: FVBlock, margin_x: float, margin_y: float) -> tuple[float, float, float, float]:
    """The part of ``block`` deep enough inside it to cut holes in lower-priority blocks."""
    x0, x1, y0, y1 = block.x0, block.x1, block.y0, block.y1
    if side_kind(block, SIDE_LEFT) == "fringe":
        x0 += margin_x
    if side_kind(block, SIDE_RIGHT) == "fringe":
        x1 -= margin_x
    if side_kind(block, SIDE_BOTTOM) == "fringe":
        y0 += margin_y
    if side_kind(block, SIDE_TOP) == "fringe":
        y1 -= margin_y
    return x0, x1, y0, y1


def cut_holes(block: FVBlock, status: np.ndarray, finer: list[FVBlock], overlap_cells: float,
              overlap_fraction: float = 0.0) -> None:
    """Blank the cells of ``block`` covered by higher-priority blocks; their edge becomes fringe."""
    if not finer:
        return
    xc, yc = block.mesh("p")
    interior = np.zeros(status.shape, dtype=bool)
    interior[1:-1, 1:-1] = True
    covered = np.zeros(status.shape, dtype=bool)
    for other in finer:
        width = overlap_fraction * min(other.size)
        x0, x1, y0, y1 = _core_rectangle(other, max(overlap_cells * block.dx, width),
                                         max(overlap_cells * block.dy, width))
        covered |= (xc > x0) & (xc < x1) & (yc > y0) & (yc < y1)
    status[interior & covered & (status == CELL_ACTIVE)] = CELL_HOLE


def mark_fringe_around_active(block: FVBlock, status: np.ndarray) -> np.ndarray:
    """HOLE cells that touch (8-neighbourhood) an active cell become fringe."""
    canonical = canonical_map(block, "p")
    full = propagate(status, canonical)
    active = full == CELL_ACTIVE
    near = np.zeros_like(active)
    near[1:-1, 1:-1] = (active[:-2, :-2] | active[:-2, 1:-1] | active[:-2, 2:]
                        | active[1:-1, :-2] | active[1:-1, 2:]
                        | active[2:, :-2] | active[2:, 1:-1] | active[2:, 2:])
    interior = np.zeros_like(active)
    interior[1:-1, 1:-1] = True
    status = status.copy()
    status[interior & near & (status == CELL_HOLE)] = CELL_FRINGE
    return propagate(status, canonical)


def classify_cells(block: FVBlock, status: np.ndarray, faces: dict[str, FaceSet]) -> CellSet:
    """Active-cell numbering, connected regions, pressure ghost rules, matching cells."""
    nx = block.nx
    canonical = canonical_map(block, "p")
    shape = status.shape
    flat = np.arange(status.size).reshape(shape)
    is_canonical = (canonical.ravel() == np.arange(canonical.size)).reshape(shape)
    active_flat = flat[(status == CELL_ACTIVE) & is_canonical]
    active_number = np.full(status.size, -1, dtype=np.int64)
    active_number[active_flat] = np.arange(active_flat.size)
    active_number = active_number[canonical.ravel()]
    # connectivity through unknown faces
    fu, fv = faces["u"], faces["v"]
    rows, cols = [], []
    for fs, off in ((fu, (0, -1)), (fv, (-1, 0))):
        Jf, If = np.divmod(fs.unknown_flat, fs.shape[1])
        a = active_number[canonical[Jf + off[0], If + off[1]]]
        b = active_number[canonical[Jf, If]]
        rows.append(a)
        cols.append(b)
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    inner = (rows >= 0) & (cols >= 0)  # an outflow face has a ghost on one side
    rows, cols = rows[inner], cols[inner]
    n = active_flat.size
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))
    n_components, component = connected_components(graph, directed=False)
    # wall ghosts of the pressure: linear extrapolation along the wall normal
    wall_cells = (status == CELL_WALL) & is_canonical
    Jw, Iw = np.nonzero(wall_cells)
    src1 = np.empty(Jw.size, dtype=np.int64)
    src2 = np.empty(Jw.size, dtype=np.int64)
    for k, (J, I) in enumerate(zip(Jw, Iw)):
        if I == 0:
            step = (0, 1)
        elif I == nx + 1:
            step = (0, -1)
        elif J == 0:
            step = (1, 0)
        else:
            step = (-1, 0)
        src1[k] = canonical[J + step[0], I + step[1]]
        J2, I2 = J + 2 * step[0], I + 2 * step[1]
        src2[k] = canonical[min(max(J2, 0), shape[0] - 1), min(max(I2, 0), shape[1] - 1)]
    st = status.ravel()
    two_point = (st[src1] == CELL_ACTIVE) & (st[src2] == CELL_ACTIVE)
    c1 = np.where(two_point, 2.0, 1.0)
    c2 = np.where(two_point, -1.0, 0.0)
    ghost_side = np.where(Iw == 0, SIDE_LEFT, np.where(Iw == nx + 1, SIDE_RIGHT,
                                                       np.where(Jw == 0, SIDE_BOTTOM, SIDE_TOP)))
    behind_outflow = np.array([side_kind(block, int(sd)) == "outflow" for sd in ghost_side],
                              dtype=bool)
    outflow_pressure = np.array([getattr(block.bc[SIDE_NAMES[int(sd)]], "pressure", 0.0)
                                 for sd in ghost_side], dtype=float)
    keep = (st[src1] == CELL_ACTIVE) & ~behind_outflow
    dirichlet = (st[src1] == CELL_ACTIVE) & behind_outflow
    grounded = np.zeros(n_components, dtype=bool)
    grounded[component[active_number[src1[dirichlet]]]] = True
    # cells bordering the active region (8-neighbourhood) that take values from outside
    active_full = status == CELL_ACTIVE
    near = _near_active_with_edges(active_full)
    fringe_flat = flat[(status == CELL_FRINGE) & is_canonical & near]
    external_flat = flat[(status == CELL_EXTERNAL) & is_canonical & near]
    # matching cells: active cells touching fringe/external cells, for the pressure level; a
    # block with an external fringe follows the external source, so only the cells beside
    # it (a chimera fringe elsewhere in the block may lie outside the source's reach)
    external = status == CELL_EXTERNAL
    outside = external if external.any() else (status == CELL_FRINGE)
    touches = _near_active_with_edges(outside)
    match_flat = flat[active_full & is_canonical & touches]
    owned = active_full.copy().ravel()
    owned[flat[Jw, Iw][keep | dirichlet]] = True
    owned = owned[canonical.ravel()].reshape(shape)
    x, y = block.mesh("p")
    dup = ~is_canonical
    return CellSet(
        status=status,
        canonical=canonical,
        active_flat=active_flat,
        active_number=active_number,
        wall_dst=flat[Jw, Iw][keep],
        wall_src1=src1[keep],
        wall_src2=src2[keep],
        wall_c1=c1[keep],
        wall_c2=c2[keep],
        dirichlet_dst=flat[Jw, Iw][dirichlet],
        dirichlet_src=src1[dirichlet],
        dirichlet_value=outflow_pressure[dirichlet],
        fringe_flat=fringe_flat,
        external_flat=external_flat,
        duplicate_dst=flat[dup],
        duplicate_src=canonical[dup],
        owned=owned,
        component=component.astype(np.int64),
        n_components=int(n_components),
        grounded=grounded,
        match_flat=match_flat,
        x=x,
        y=y,
    )


def _near_active_with_edges(mask: np.ndarray) -> np.ndarray:
    """Entries with a True entry among their 8 neighbours (array edges included)."""
    padded = np.pad(mask, 1, constant_values=False)
    near = np.zeros(mask.shape, dtype=bool)
    for dJ in (-1, 0, 1):
        for dI in (-1, 0, 1):
            if dJ == 0 and dI == 0:
                continue
            near |= padded[1 + dJ:1 + dJ + mask.shape[0], 1 + dI:1 + dI + mask.shape[1]]
    return near


CLOSED_SIDES = ("no_slip", "free_slip")
"""Side kinds through which no fluid passes: an external hole bounded by them and by active
cells only is enclosed."""


def enclosed_external_holes(block: FVBlock, status: np.ndarray) -> tuple[np.ndarray, int]:
    """Per extended cell, the index of the enclosed external hole it belongs to (-1 if none),
    and the number of such holes.

    A hole is a connected set (4-neighbours, periodic images joined) of ``EXTERNAL`` cells
    inside the block. It is enclosed when none of its cells lies in the ghost ring or
    borders a ghost cell of a side that lets fluid through (anything but
    :data:`CLOSED_SIDES`): what the external solver hands its fringe then bounds a region
    of the incompressible flow with no other way in or out, so its net flux must be zero.
    """
    nx, ny = block.nx, block.ny
    canonical = canonical_map(block, "p")
    full = propagate(status, canonical)
    shape = full.shape
    flat = np.arange(full.size).reshape(shape)
    is_canonical = canonical == flat
    interior = np.zeros(shape, dtype=bool)
    interior[1:-1, 1:-1] = True
    external = full == CELL_EXTERNAL
    cells = external & interior & is_canonical
    hole = np.full(full.size, -1, dtype=np.int64)
    if not cells.any():
        return hole.reshape(shape), 0
    J, I = np.nonzero(cells)
    own = flat[J, I]
    number = np.full(full.size, -1, dtype=np.int64)
    number[own] = np.arange(own.size)
    open_cell = np.zeros(own.size, dtype=bool)
    rows, cols = [], []
    for dJ, dI in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        Jn, In = J + dJ, I + dI
        other = canonical[Jn, In]
        Jo, Io = np.divmod(other, shape[1])
        ghost = (Jo == 0) | (Jo == ny + 1) | (Io == 0) | (Io == nx + 1)
        for side, on_side in ((SIDE_LEFT, Io == 0), (SIDE_RIGHT, Io == nx + 1),
                              (SIDE_BOTTOM, Jo == 0), (SIDE_TOP, Jo == ny + 1)):
            if side_kind(block, side) not in CLOSED_SIDES:
                open_cell |= ghost & on_side
        open_cell |= ghost & external.ravel()[other]
        linked = ~ghost & (number[other] >= 0)
        rows.append(number[own[linked]])
        cols.append(number[other[linked]])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(rows.size), (rows, cols)), shape=(own.size, own.size))
    n, label = connected_components(graph, directed=False)
    opened = np.zeros(n, dtype=bool)
    opened[label[open_cell]] = True
    renumber = np.full(n, -1, dtype=np.int64)
    renumber[~opened] = np.arange(int((~opened).sum()))
    hole[own] = renumber[label]
    return hole[canonical.ravel()].reshape(shape), int((~opened).sum())


def boundary_faces(block: FVBlock, cells: CellSet, faces: dict[str, FaceSet]) -> BoundaryFaces:
    """Every non-unknown face of an active cell, with its outward sign and area, and the
    enclosed external hole across it (:func:`enclosed_external_holes`)."""
    comps, flats, signs, areas, adjust, regions, holes = [], [], [], [], [], [], []
    nxa = cells.status.shape[1]
    Jc, Ic = np.divmod(cells.active_flat, nxa)
    region = cells.component
    hole_of, n_holes = enclosed_external_holes(block, cells.status)
    for comp, fs, offsets, area in (
        (0, faces["u"], ((0, 0, -1.0), (0, 1, +1.0)), block.dy),
        (1, faces["v"], ((0, 0, -1.0), (1, 0, +1.0)), block.dx),
    ):
        for dJ, dI, sign in offsets:
            f = fs.canonical[Jc + dJ, Ic + dI]
            k = fs.kind.ravel()[f]
            sel = k != FACE_UNKNOWN
            comps.append(np.full(int(sel.sum()), comp))
            flats.append(f[sel])
            signs.append(np.full(int(sel.sum()), sign))
            areas.append(np.full(int(sel.sum()), area))
            adjust.append((k[sel] == FACE_FRINGE) | (k[sel] == FACE_EXTERNAL))
            regions.append(region[sel])
            # the cell across the face: one step along the face's normal, outward
            step = (0, 1) if comp == 0 else (1, 0)
            across = (-1 if sign < 0 else 1)
            Jn = np.clip(Jc[sel] + across * step[0], 0, hole_of.shape[0] - 1)
            In = np.clip(Ic[sel] + across * step[1], 0, hole_of.shape[1] - 1)
            holes.append(np.where(k[sel] == FACE_EXTERNAL, hole_of[Jn, In], -1))
    return BoundaryFaces(
        component=np.concatenate(comps).astype(np.int64),
        flat=np.concatenate(flats).astype(np.int64),
        sign=np.concatenate(signs),
        area=np.concatenate(areas),
        adjustable=np.concatenate(adjust),
        region=np.concatenate(regions).astype(np.int64),
        hole=np.concatenate(holes).astype(np.int64),
        n_holes=n_holes,
    )


def find_donors(receiver: int, points: tuple[np.ndarray, np.ndarray], kind: str,
                topologies: list[BlockTopology], candidates: list[int],
                owned_of: callable, interpolation: str = "bilinear") -> tuple[list[DonorStencils], np.ndarray]:
    """Stencils in the first candidate block (in order) whose owned entries cover each point.

    Returns the stencil groups and a mask of the points left without a donor.
    """
    x, y = points
    todo = np.ones(x.size, dtype=bool)
    groups: list[DonorStencils] = []
    for donor in candidates:
        if donor == receiver or not todo.any():
            continue
        rows = np.nonzero(todo)[0]
        blk = topologies[donor].block
        stencil = bilinear_stencil if interpolation == "bilinear" else biquadratic_stencil
        inside, flat, weights = stencil(blk, kind, x[rows], y[rows])
        ok = inside & stencil_owned(owned_of(topologies[donor]), flat, weights)
        if ok.any():
            groups.append(DonorStencils(donor, rows[ok], flat[ok], weights[ok]))
            todo[rows[ok]] = False
    return groups, todo


def check_outflow_sides(k: int, blocks: list[FVBlock], status: np.ndarray | None = None) -> None:
    """Raise if an outflow side of ``blocks[k]`` is not on the layout's outer boundary.

    An outflow side fixes the pressure and lets the projection choose the normal
    velocity, so it must bound the flow: a side inside another block (that is an overset
    side, a ``fringe``) or one whose cells a finer block or an external fringe has taken
    (``status`` given: after hole cutting) has no well-defined outflow.
    """
    block = blocks[k]
    nx, ny = block.nx, block.ny
    for side in range(4):
        if side_kind(block, side) != "outflow":
            continue
        name = SIDE_NAMES[side]
        if side in (SIDE_LEFT, SIDE_RIGHT):
            xs = np.full(ny, block.x0 if side == SIDE_LEFT else block.x1)
            ys = block.y0 + (np.arange(ny) + 0.5) * block.dy
        else:
            xs = block.x0 + (np.arange(nx) + 0.5) * block.dx
            ys = np.full(nx, block.y0 if side == SIDE_BOTTOM else block.y1)
        for other in blocks:
            if other is block:
                continue
            tol_x, tol_y = 1e-9 * other.size[0], 1e-9 * other.size[1]
            inside = ((xs > other.x0 + tol_x) & (xs < other.x1 - tol_x)
                      & (ys > other.y0 + tol_y) & (ys < other.y1 - tol_y))
            if inside.any():
                raise ValueError(
                    f"block {block.name!r}: outflow side {name!r} lies inside block "
                    f"{other.name!r} (near ({xs[inside][0]:.6g}, {ys[inside][0]:.6g})); an "
                    f"outflow must be on the outer boundary of the layout: make the side a "
                    f"'fringe' or end block {other.name!r} there")
        if status is None:
            continue
        inner = {SIDE_LEFT: status[1:-1, 1], SIDE_RIGHT: status[1:-1, nx],
                 SIDE_BOTTOM: status[1, 1:-1], SIDE_TOP: status[ny, 1:-1]}[side]
        if (inner != CELL_ACTIVE).any():
            first = int(np.nonzero(inner != CELL_ACTIVE)[0][0])
            raise ValueError(
                f"block {block.name!r}: outflow side {name!r} borders "
                f"{int((inner != CELL_ACTIVE).sum())} cells that are not solved by the block "
                f"(the first, cell {first} along the side, is "
                f"{CELL_NAMES.get(int(inner[first]), '?')}: a finer block or an external "
                f"fringe covers it); the cells along an outflow side must be active")


def build_topologies(blocks: list[FVBlock], external_masks: dict[int, np.ndarray],
                     overlap_cells: float, overlap_fraction: float = 0.0,
                     interpolation: str = "bilinear",
                     external_level: set[int] | None = None) -> list[BlockTopology]:
    """Classify every block of a layout and precompute all donor stencils.
    ``external_level``: the blocks whose pressure level follows their external source
    (default: every block with one)."""
    n = len(blocks)
    # finer blocks have higher priority; later blocks win ties
    priority_order = sorted(range(n), key=lambda k: (-blocks[k].dx * blocks[k].dy, k))
    priority = {b: rank for rank, b in enumerate(priority_order)}
    topologies: list[BlockTopology] = []
    for k, block in enumerate(blocks):
        status = initial_cell_status(block, external_masks.get(k))
        finer = [blocks[o] for o in range(n) if priority[o] > priority[k]]
        cut_holes(block, status, finer, overlap_cells, overlap_fraction)
        status = mark_fringe_around_active(block, status)
        check_outflow_sides(k, blocks, status)
        if not (status == CELL_ACTIVE).any():
            raise ValueError(f"block {block.name!r}: no active cell left after hole cutting")
        faces = {c: classify_faces(block, status, c) for c in ("u", "v")}
        check_and_trim(block, status, faces)
        cells = classify_cells(block, status, faces)
        bnd = boundary_faces(block, cells, faces)
        topologies.append(BlockTopology(block=block, priority=priority[k], cells=cells,
                                        faces=faces, boundary=bnd))
    finest_first = sorted(range(n), key=lambda k: -priority[k])
    for k, topo in enumerate(topologies):
        block = topo.block
        for component in ("u", "v"):
            fs = topo.faces[component]
            pts = (fs.x.ravel()[fs.fringe_flat], fs.y.ravel()[fs.fringe_flat])
            groups, missing = find_donors(k, pts, component, topologies, finest_first,
                                          lambda t, c=component: t.faces[c].owned, interpolation)
            if missing.any():
                f = int(fs.fringe_flat[np.nonzero(missing)[0][0]])
                J, I = divmod(f, fs.shape[1])
                j, i = cell_of_face(component, J, I, topo.cells.status)
                raise ValueError(
                    f"block {block.name!r}: fringe cell (j={j}, i={i}) near "
                    f"({fs.x[J, I]:.6g}, {fs.y[J, I]:.6g}) has no donor: no other block owns a "
                    f"complete bilinear stencil of its {component} face there "
                    f"({int(missing.sum())} {component} faces without donor; widen the overlap "
                    f"or mark the cells as external fringe)"
                )
            topo.donors[component] = groups
        cells = topo.cells
        pts = (cells.x.ravel()[cells.fringe_flat], cells.y.ravel()[cells.fringe_flat])
        groups, missing = find_donors(k, pts, "p", topologies, finest_first, lambda t: t.cells.owned)
        if missing.any():
            f = int(cells.fringe_flat[np.nonzero(missing)[0][0]])
            J, I = divmod(f, cells.status.shape[1])
            raise ValueError(
                f"block {block.name!r}: fringe cell (j={J - 1}, i={I - 1}) at "
                f"({cells.x[J, I]:.6g}, {cells.y[J, I]:.6g}) has no pressure donor"
            )
        topo.donors["p"] = groups
        topo.has_chimera = bool(cells.fringe_flat.size or topo.faces["u"].fringe_flat.size
                                or topo.faces["v"].fringe_flat.size)
        topo.has_external = bool(cells.external_flat.size or topo.faces["u"].external_flat.size
                                 or topo.faces["v"].external_flat.size)
        topo.follows_external_level = topo.has_external and (external_level is None or k in external_level)
        # the pressure level of a block follows coarser blocks (or the external solution)
        coarser = [o for o in finest_first if priority[o] < priority[k]]
        match = cells.match_flat
        if topo.has_chimera and not topo.follows_external_level and coarser and match.size:
            pts = (cells.x.ravel()[match], cells.y.ravel()[match])
            groups, _ = find_donors(k, pts, "p", topologies, coarser, lambda t: t.cells.owned)
            topo.match_donors = groups
    return topologies
