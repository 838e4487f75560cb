"""Kinds of the faces of one velocity component of a block, and the check that every
stencil of the active region reads a face with a value source (see :mod:`hybrid.fv.topology`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid.fv.block import FVBlock
from hybrid.fv.kinds import (CELL_ACTIVE, CELL_EXTERNAL, CELL_FRINGE, CELL_NAMES, FACE_EXTERNAL,
                             FACE_FRINGE, FACE_REFLECT, FACE_UNKNOWN, FACE_UNUSED, FACE_WALL,
                             SIDE_BOTTOM, SIDE_LEFT, SIDE_RIGHT, SIDE_TOP, canonical_map, is_outflow,
                             is_wall, propagate, side_kind)


@dataclass
class FaceSet:
    """Classification of one velocity component's faces of one block."""

    component: str
    shape: tuple[int, int]
    kind: np.ndarray
    canonical: np.ndarray
    unknown_flat: np.ndarray
    unknown_number: np.ndarray
    wall_flat: np.ndarray
    wall_side: np.ndarray
    wall_x: np.ndarray
    wall_y: np.ndarray
    reflect_dst: np.ndarray
    reflect_src: np.ndarray
    reflect_a: np.ndarray
    reflect_side: np.ndarray
    reflect_x: np.ndarray
    reflect_y: np.ndarray
    fringe_flat: np.ndarray
    external_flat: np.ndarray
    duplicate_dst: np.ndarray
    duplicate_src: np.ndarray
    owned: np.ndarray
    x: np.ndarray
    y: np.ndarray

    @property
    def n_unknown(self) -> int:
        return int(self.unknown_flat.size)


def classify_faces(block: FVBlock, status: np.ndarray, component: str) -> FaceSet:
    """Kind of every face of one velocity component (see module docstring)."""
    nx, ny = block.nx, block.ny
    shape = block.array_shape(component)
    ny_a, nx_a = shape
    J, I = np.meshgrid(np.arange(ny_a), np.arange(nx_a), indexing="ij")
    canonical = canonical_map(block, component)
    is_canonical = canonical.ravel() == np.arange(canonical.size)
    is_canonical = is_canonical.reshape(shape)
    x, y = block.mesh(component)
    kind = np.full(shape, FACE_UNUSED, dtype=np.int8)
    side_x = np.where(I <= nx // 2 + 1, SIDE_LEFT, SIDE_RIGHT)
    side_y = np.where(J <= ny // 2 + 1, SIDE_BOTTOM, SIDE_TOP)
    wall_left, wall_right = is_wall(block, SIDE_LEFT), is_wall(block, SIDE_RIGHT)
    wall_bottom, wall_top = is_wall(block, SIDE_BOTTOM), is_wall(block, SIDE_TOP)
    wall_x_side = np.where(side_x == SIDE_LEFT, wall_left, wall_right)
    wall_y_side = np.where(side_y == SIDE_BOTTOM, wall_bottom, wall_top)
    open_x_side = np.where(side_x == SIDE_LEFT, is_outflow(block, SIDE_LEFT),
                           is_outflow(block, SIDE_RIGHT))
    open_y_side = np.where(side_y == SIDE_BOTTOM, is_outflow(block, SIDE_BOTTOM),
                           is_outflow(block, SIDE_TOP))
    px, py = block.periodic_x, block.periodic_y
    if component == "u":
        outside_x = (~np.bool_(px)) & ((I == 0) | (I == nx + 2))
        line_x = (~np.bool_(px)) & ((I == 1) | (I == nx + 1))
        outside_y = (~np.bool_(py)) & ((J == 0) | (J == ny + 1))
        line_y = np.zeros(shape, dtype=bool)
        cell_a = (J, np.clip(I - 1, 0, nx + 1))
        cell_b = (J, np.clip(I, 0, nx + 1))
    else:
        outside_x = (~np.bool_(px)) & ((I == 0) | (I == nx + 1))
        line_x = np.zeros(shape, dtype=bool)
        outside_y = (~np.bool_(py)) & ((J == 0) | (J == ny + 2))
        line_y = (~np.bool_(py)) & ((J == 1) | (J == ny + 1))
        cell_a = (np.clip(J - 1, 0, ny + 1), I)
        cell_b = (np.clip(J, 0, ny + 1), I)
    status_a = status[cell_a]
    status_b = status[cell_b]
    # the ordering of these rules matters: walls win over fringe, outside-corners are unused
    normal_outside = outside_x if component == "u" else outside_y
    tangential_outside = outside_y if component == "u" else outside_x
    on_line = line_x if component == "u" else line_y
    line_is_wall = wall_x_side if component == "u" else wall_y_side
    tangential_is_wall = wall_y_side if component == "u" else wall_x_side
    line_is_open = open_x_side if component == "u" else open_y_side
    tangential_is_open = open_y_side if component == "u" else open_x_side
    # beyond an outflow side the normal ghost mirrors the face inside (zero normal gradient)
    normal_mirror = normal_outside & line_is_open & ~tangential_outside
    kind[normal_mirror] = FACE_REFLECT
    decided = normal_outside.copy()
    wall = ~decided & on_line & line_is_wall
    kind[wall & ~tangential_outside] = FACE_WALL
    # a wall line's entry beyond an outflow side is read by the outflow faces: it mirrors
    decided |= wall & ~(tangential_outside & tangential_is_open)
    # the faces on an outflow side are unknowns (the cell inside is checked to be active)
    open_line = ~decided & on_line & line_is_open & ~tangential_outside
    kind[open_line] = FACE_UNKNOWN
    decided |= open_line
    reflect = ~decided & tangential_outside & (tangential_is_wall | tangential_is_open)
    kind[reflect] = FACE_REFLECT
    decided |= reflect
    rest = ~decided
    both_active = (status_a == CELL_ACTIVE) & (status_b == CELL_ACTIVE)
    any_external = (status_a == CELL_EXTERNAL) | (status_b == CELL_EXTERNAL)
    any_fringe = (status_a == CELL_FRINGE) | (status_b == CELL_FRINGE)
    if component == "u":
        valid_cells = (I >= 1) & (I <= nx + 1)
    else:
        valid_cells = (J >= 1) & (J <= ny + 1)
    rest &= valid_cells
    kind[rest & both_active] = FACE_UNKNOWN
    kind[rest & ~both_active & any_external] = FACE_EXTERNAL
    kind[rest & ~both_active & ~any_external & any_fringe] = FACE_FRINGE
    kind = propagate(kind, canonical)
    # reflection rules (canonical destinations): tangential ghosts mirror the first face
    # inside the side, normal ghosts beyond an outflow the face one cell inside it
    refl = (kind == FACE_REFLECT) & is_canonical
    Jr, Ir = np.nonzero(refl)
    if component == "u":
        normal = (Ir == 0) | (Ir == nx + 2)
        sides = np.where(normal, np.where(Ir == 0, SIDE_LEFT, SIDE_RIGHT),
                         np.where(Jr == 0, SIDE_BOTTOM, SIDE_TOP))
        Js = np.where(normal, Jr, np.where(Jr == 0, 1, ny))
        Is = np.where(normal, np.where(Ir == 0, 2, nx), Ir)
        wall_xs = np.where(normal, np.where(Ir == 0, block.x0, block.x1), x[Jr, Ir])
        wall_ys = np.where(normal, y[Jr, Ir], np.where(Jr == 0, block.y0, block.y1))
    else:
        normal = (Jr == 0) | (Jr == ny + 2)
        sides = np.where(normal, np.where(Jr == 0, SIDE_BOTTOM, SIDE_TOP),
                         np.where(Ir == 0, SIDE_LEFT, SIDE_RIGHT))
        Is = np.where(normal, Ir, np.where(Ir == 0, 1, nx))
        Js = np.where(normal, np.where(Jr == 0, 2, ny), Jr)
        wall_xs = np.where(normal, x[Jr, Ir], np.where(Ir == 0, block.x0, block.x1))
        wall_ys = np.where(normal, np.where(Jr == 0, block.y0, block.y1), y[Jr, Ir])
    src = canonical[Js, Is]
    mirror_kinds = ("free_slip", "outflow")
    a = np.array([+1.0 if side_kind(block, s) in mirror_kinds else -1.0 for s in sides], dtype=float)
    wall_sel = (kind == FACE_WALL) & is_canonical
    Jw, Iw = np.nonzero(wall_sel)
    if component == "u":
        wsides = np.where(Iw == 1, SIDE_LEFT, SIDE_RIGHT)
    else:
        wsides = np.where(Jw == 1, SIDE_BOTTOM, SIDE_TOP)
    flat = np.arange(kind.size).reshape(shape)
    unknown_flat = flat[(kind == FACE_UNKNOWN) & is_canonical]
    unknown_number = np.full(kind.size, -1, dtype=np.int64)
    unknown_number[unknown_flat] = np.arange(unknown_flat.size)
    unknown_number = unknown_number[canonical.ravel()]
    dup = ~is_canonical
    return FaceSet(
        component=component,
        shape=shape,
        kind=kind,
        canonical=canonical,
        unknown_flat=unknown_flat,
        unknown_number=unknown_number,
        wall_flat=flat[Jw, Iw],
        wall_side=wsides.astype(np.int64),
        wall_x=x[Jw, Iw],
        wall_y=y[Jw, Iw],
        reflect_dst=flat[Jr, Ir],
        reflect_src=src.ravel(),
        reflect_a=a,
        reflect_side=sides.astype(np.int64),
        reflect_x=np.asarray(wall_xs, dtype=float),
        reflect_y=np.asarray(wall_ys, dtype=float),
        fringe_flat=flat[(kind == FACE_FRINGE) & is_canonical],
        external_flat=flat[(kind == FACE_EXTERNAL) & is_canonical],
        duplicate_dst=flat[dup],
        duplicate_src=canonical[dup],
        owned=np.zeros(shape, dtype=bool),
        x=x,
        y=y,
    )


def needed_faces(block: FVBlock, status: np.ndarray, faces: dict[str, FaceSet]) -> dict[str, np.ndarray]:
    """Canonical flat indices every stencil of the active region reads, per component."""
    fu, fv = faces["u"], faces["v"]
    nxu = fu.shape[1]
    nxv = fv.shape[1]
    need = {"u": [], "v": []}
    Ju, Iu = np.divmod(fu.unknown_flat, nxu)
    for dJ, dI in ((0, -1), (0, 1), (-1, 0), (1, 0)):
        need["u"].append(fu.canonical[Ju + dJ, Iu + dI])
    for dJ, dI in ((0, -1), (0, 0), (1, -1), (1, 0)):
        need["v"].append(fv.canonical[Ju + dJ, Iu + dI])
    Jv, Iv = np.divmod(fv.unknown_flat, nxv)
    for dJ, dI in ((0, -1), (0, 1), (-1, 0), (1, 0)):
        need["v"].append(fv.canonical[Jv + dJ, Iv + dI])
    for dJ, dI in ((-1, 0), (-1, 1), (0, 0), (0, 1)):
        need["u"].append(fu.canonical[Jv + dJ, Iv + dI])
    Jc, Ic = np.nonzero(status == CELL_ACTIVE)
    need["u"] += [fu.canonical[Jc, Ic], fu.canonical[Jc, Ic + 1]]
    need["v"] += [fv.canonical[Jc, Ic], fv.canonical[Jc + 1, Ic]]
    return {c: np.unique(np.concatenate(v)) for c, v in need.items()}


def cell_of_face(component: str, J: int, I: int, status: np.ndarray) -> tuple[int, int]:
    """The non-active cell next to a face (for error messages), interior (j, i) indices."""
    candidates = [(J, I - 1), (J, I)] if component == "u" else [(J - 1, I), (J, I)]
    for Jc, Ic in candidates:
        if 0 <= Jc < status.shape[0] and 0 <= Ic < status.shape[1] and status[Jc, Ic] != CELL_ACTIVE:
            return Jc - 1, Ic - 1
    return candidates[0][0] - 1, candidates[0][1] - 1


def check_and_trim(block: FVBlock, status: np.ndarray, faces: dict[str, FaceSet]) -> None:
    """Raise if a stencil of the active region reads a face without a value source; drop
    fringe and external faces nobody reads."""
    need = needed_faces(block, status, faces)
    for component, fs in faces.items():
        kinds = fs.kind.ravel()
        bad = need[component][kinds[need[component]] == FACE_UNUSED]
        if bad.size:
            J, I = np.divmod(int(bad[0]), fs.shape[1])
            j, i = cell_of_face(component, J, I, status)
            raise ValueError(
                f"block {block.name!r}: {component} face (J={J}, I={I}) at "
                f"({fs.x[J, I]:.6g}, {fs.y[J, I]:.6g}) next to the active region has no value "
                f"source (cell (j={j}, i={i}) is {CELL_NAMES.get(int(status[j + 1, i + 1]), '?')}); "
                f"{bad.size} such faces in all"
            )
        needed_mask = np.zeros(kinds.size, dtype=bool)
        needed_mask[need[component]] = True
        unread = np.concatenate([fs.fringe_flat[~needed_mask[fs.fringe_flat]],
                                 fs.external_flat[~needed_mask[fs.external_flat]]])
        fs.fringe_flat = fs.fringe_flat[needed_mask[fs.fringe_flat]]
        fs.external_flat = fs.external_flat[needed_mask[fs.external_flat]]
        kinds[unread] = FACE_UNUSED
        fs.kind = kinds[fs.canonical.ravel()].reshape(fs.shape)
        kinds = fs.kind.ravel()
        owned = (kinds == FACE_UNKNOWN) | (kinds == FACE_WALL)
        refl_ok = np.zeros(kinds.size, dtype=bool)
        refl_ok[fs.reflect_dst] = owned[fs.reflect_src]
        owned = owned | refl_ok
        fs.owned = owned[fs.canonical.ravel()].reshape(fs.shape)
