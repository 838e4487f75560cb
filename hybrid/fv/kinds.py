"""Codes of cell status, face kind and block side, and the index helpers the classifiers share.

See :mod:`hybrid.fv.topology` for what each code means.
"""
from __future__ import annotations

import numpy as np

from hybrid.fv.block import FVBlock

CELL_ACTIVE, CELL_FRINGE, CELL_EXTERNAL, CELL_HOLE, CELL_WALL = 0, 1, 2, 3, 4
FACE_UNUSED, FACE_UNKNOWN, FACE_WALL, FACE_REFLECT, FACE_FRINGE, FACE_EXTERNAL = 0, 1, 2, 3, 4, 5
CELL_NAMES = {CELL_ACTIVE: "active", CELL_FRINGE: "fringe", CELL_EXTERNAL: "external",
              CELL_HOLE: "hole", CELL_WALL: "wall"}

SIDE_LEFT, SIDE_RIGHT, SIDE_BOTTOM, SIDE_TOP = 0, 1, 2, 3
SIDE_NAMES = ("left", "right", "bottom", "top")


def _canonical_axis(k: np.ndarray, n: int, periodic: bool) -> np.ndarray:
    return ((k - 1) % n) + 1 if periodic else k


def canonical_map(block: FVBlock, kind: str) -> np.ndarray:
    """Flat canonical index of every entry of the ``kind`` array."""
    ny_a, nx_a = block.array_shape(kind)
    J, I = np.meshgrid(np.arange(ny_a), np.arange(nx_a), indexing="ij")
    Jc = _canonical_axis(J, block.ny, block.periodic_y)
    Ic = _canonical_axis(I, block.nx, block.periodic_x)
    return (Jc * nx_a + Ic).astype(np.int64)


def side_kind(block: FVBlock, side: int) -> str:
    return block.bc[SIDE_NAMES[side]].kind


def is_wall(block: FVBlock, side: int) -> bool:
    return side_kind(block, side) in ("no_slip", "free_slip", "velocity")


def is_outflow(block: FVBlock, side: int) -> bool:
    return side_kind(block, side) == "outflow"


def propagate(values: np.ndarray, canonical: np.ndarray) -> np.ndarray:
    """Every entry takes the value of its canonical entry (periodic images become copies)."""
    return values.ravel()[canonical.ravel()].reshape(values.shape)

