"""Sparse operators of one block, assembled once per layout (scipy.sparse, CSR).

* :func:`velocity_laplacian`: the part of the five-point Laplacian of one velocity
  component that acts on its unknowns (reflections at walls folded in); the rest (fixed
  boundary and fringe values) is applied by the stencil kernel on a boundary-only array.
* :func:`pressure_matrix`: ``-D G`` on the active cells with homogeneous Neumann
  conditions on every boundary face (normal velocity given there): symmetric positive
  semi-definite, one constant null vector per connected active region; a region that
  touches an outflow side has a Dirichlet condition there and a regular matrix.
* :func:`gradient_matrix`: the cell-to-face gradient at the unknown faces; at an outflow
  face the ghost cell is the Dirichlet reflection ``2 p_out - p_inside``, whose constant
  part is :func:`gradient_offset`.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from hybrid.fv.faces import FaceSet
from hybrid.fv.kinds import FACE_REFLECT, FACE_UNKNOWN
from hybrid.fv.topology import CellSet


def _neighbour_offsets(dx: float, dy: float) -> list[tuple[int, int, float]]:
    return [(0, -1, 1.0 / dx**2), (0, 1, 1.0 / dx**2), (-1, 0, 1.0 / dy**2), (1, 0, 1.0 / dy**2)]


def velocity_laplacian(faces: FaceSet, dx: float, dy: float) -> sp.csr_matrix:
    """Linear part of the Laplacian on the unknowns of one velocity component."""
    n = faces.n_unknown
    nx_a = faces.shape[1]
    kind = faces.kind.ravel()
    reflect_src = np.full(kind.size, -1, dtype=np.int64)
    reflect_a = np.zeros(kind.size)
    reflect_src[faces.reflect_dst] = faces.reflect_src
    reflect_a[faces.reflect_dst] = faces.reflect_a
    J, I = np.divmod(faces.unknown_flat, nx_a)
    rows = [np.arange(n)]
    cols = [np.arange(n)]
    vals = [np.full(n, -2.0 / dx**2 - 2.0 / dy**2)]
    for dJ, dI, coef in _neighbour_offsets(dx, dy):
        nb = faces.canonical[J + dJ, I + dI]
        direct = kind[nb] == FACE_UNKNOWN
        rows.append(np.nonzero(direct)[0])
        cols.append(faces.unknown_number[nb[direct]])
        vals.append(np.full(int(direct.sum()), coef))
        refl = kind[nb] == FACE_REFLECT
        src = reflect_src[nb[refl]]
        via = kind[src] == FACE_UNKNOWN
        rows.append(np.nonzero(refl)[0][via])
        cols.append(faces.unknown_number[src[via]])
        vals.append(coef * reflect_a[nb[refl]][via])
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    vals = np.concatenate(vals)
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def pressure_matrix(cells: CellSet, faces: dict[str, FaceSet], dx: float, dy: float) -> sp.csr_matrix:
    """``-D G`` on the active cells, Neumann on every non-unknown face."""
    n = cells.n_active
    nx_a = cells.status.shape[1]
    J, I = np.divmod(cells.active_flat, nx_a)
    rows, cols, vals = [], [], []
    diag = np.zeros(n)
    dirichlet_mask = _dirichlet_mask(cells)
    for comp, dJf, dIf, dJn, dIn, coef in (
        ("u", 0, 0, 0, -1, 1.0 / dx**2),
        ("u", 0, 1, 0, 1, 1.0 / dx**2),
        ("v", 0, 0, -1, 0, 1.0 / dy**2),
        ("v", 1, 0, 1, 0, 1.0 / dy**2),
    ):
        fs = faces[comp]
        face = fs.canonical[J + dJf, I + dIf]
        open_face = fs.kind.ravel()[face] == FACE_UNKNOWN
        nb_flat = cells.canonical[J + dJn, I + dIn]
        nb = cells.active_number[nb_flat]
        sel = open_face & (nb >= 0)
        diag[sel] += coef
        # an open face to a Dirichlet ghost: phi_ghost = -phi_inside
        diag[open_face & dirichlet_mask[nb_flat]] += 2.0 * coef
        rows.append(np.nonzero(sel)[0])
        cols.append(nb[sel])
        vals.append(np.full(int(sel.sum()), -coef))
    rows.append(np.arange(n))
    cols.append(np.arange(n))
    vals.append(diag)
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def _dirichlet_mask(cells: CellSet) -> np.ndarray:
    """Flat mask of the ghost cells behind outflow sides."""
    mask = np.zeros(cells.status.size, dtype=bool)
    mask[cells.dirichlet_dst] = True
    return mask


def _face_cells(cells: CellSet, faces: FaceSet) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the cells before and after each unknown face."""
    J, I = np.divmod(faces.unknown_flat, faces.shape[1])
    if faces.component == "u":
        before = cells.canonical[J, I - 1]
    else:
        before = cells.canonical[J - 1, I]
    return before, cells.canonical[J, I]


def gradient_matrix(cells: CellSet, faces: FaceSet, spacing: float) -> sp.csr_matrix:
    """(phi_after - phi_before) / spacing at the unknown faces of one component.

    At an outflow face the ghost is ``-phi_inside`` (the homogeneous part of the Dirichlet
    reflection; the constant part is :func:`gradient_offset`)."""
    n = faces.n_unknown
    before, after = _face_cells(cells, faces)
    cb = cells.active_number[before]
    ca = cells.active_number[after]
    dirichlet = _dirichlet_mask(cells)
    ghost_before = (cb < 0) & dirichlet[before]
    ghost_after = (ca < 0) & dirichlet[after]
    if ((cb < 0) & ~ghost_before).any() or ((ca < 0) & ~ghost_after).any():
        raise RuntimeError("an unknown face lies next to a non-active cell")
    inner = ~ghost_before & ~ghost_after
    rows = np.concatenate([np.nonzero(inner)[0], np.nonzero(inner)[0],
                           np.nonzero(ghost_before)[0], np.nonzero(ghost_after)[0]])
    cols = np.concatenate([ca[inner], cb[inner], ca[ghost_before], cb[ghost_after]])
    vals = np.concatenate([np.full(int(inner.sum()), 1.0 / spacing),
                           np.full(int(inner.sum()), -1.0 / spacing),
                           np.full(int(ghost_before.sum()), 2.0 / spacing),
                           np.full(int(ghost_after.sum()), -2.0 / spacing)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, cells.n_active))


def gradient_offset(cells: CellSet, faces: FaceSet, spacing: float) -> np.ndarray:
    """Constant part of the pressure gradient at the unknown faces: ``+-2 p_out / spacing``
    at outflow faces (ghost after / before the face), zero elsewhere."""
    value = np.zeros(cells.status.size)
    value[cells.dirichlet_dst] = cells.dirichlet_value
    before, after = _face_cells(cells, faces)
    offset = np.zeros(faces.n_unknown)
    ghost_after = cells.active_number[after] < 0
    ghost_before = cells.active_number[before] < 0
    offset[ghost_after] = 2.0 * value[after[ghost_after]] / spacing
    offset[ghost_before] = -2.0 * value[before[ghost_before]] / spacing
    return offset
