"""Interpolation stencils of points in a block's arrays: bilinear (2 x 2) and biquadratic
(3 x 3 Lagrange), with the wrap of periodic directions."""
from __future__ import annotations

import numpy as np

from hybrid.fv.block import FVBlock

WEIGHT_EPS = 1e-12

INTERPOLATIONS = ("bilinear", "biquadratic")


def bilinear_stencil(block: FVBlock, kind: str, x: np.ndarray, y: np.ndarray,
                     wrap: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bilinear stencils of points in the ``kind`` array of ``block``.

    Returns (inside, flat (n, 4), weights (n, 4)); ``inside`` is False where the stencil
    leaves the extended array. Periodic directions wrap the points first.
    """
    if wrap:
        x, y = wrap_into_block(block, x, y)
    else:
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
    ny_a, nx_a = block.array_shape(kind)
    a, b = block.index_offsets(kind)
    fi = (x - block.x0) / block.dx + a
    fj = (y - block.y0) / block.dy + b
    tol = 1e-9
    inside = (fi >= -tol) & (fi <= nx_a - 1 + tol) & (fj >= -tol) & (fj <= ny_a - 1 + tol)
    i0 = np.clip(np.floor(fi), 0, nx_a - 2).astype(np.int64)
    j0 = np.clip(np.floor(fj), 0, ny_a - 2).astype(np.int64)
    tx = np.clip(fi - i0, 0.0, 1.0)
    ty = np.clip(fj - j0, 0.0, 1.0)
    base = j0 * nx_a + i0
    flat = np.stack([base, base + 1, base + nx_a, base + nx_a + 1], axis=1)
    weights = np.stack([(1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty], axis=1)
    return inside, flat, weights


def biquadratic_stencil(block: FVBlock, kind: str, x: np.ndarray,
                        y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3 x 3 Lagrange stencils centred on the nearest entry (error O(h^3))."""
    x, y = wrap_into_block(block, x, y)
    ny_a, nx_a = block.array_shape(kind)
    a, b = block.index_offsets(kind)
    fi = (x - block.x0) / block.dx + a
    fj = (y - block.y0) / block.dy + b
    tol = 1e-9
    # along a periodic axis every wrapped point has its three entries in the extended array
    # (the ghost layer holds the images): one within half a cell of the seam is centred on
    # the first or last interior entry
    inside_x = np.ones(x.size, dtype=bool) if block.periodic_x else (fi >= 1 - tol) & (fi <= nx_a - 2 + tol)
    inside_y = np.ones(y.size, dtype=bool) if block.periodic_y else (fj >= 1 - tol) & (fj <= ny_a - 2 + tol)
    inside = inside_x & inside_y
    ic = np.clip(np.rint(fi), 1, nx_a - 2).astype(np.int64)
    jc = np.clip(np.rint(fj), 1, ny_a - 2).astype(np.int64)
    tx = fi - ic
    ty = fj - jc
    wx = np.stack([0.5 * tx * (tx - 1.0), 1.0 - tx * tx, 0.5 * tx * (tx + 1.0)], axis=1)
    wy = np.stack([0.5 * ty * (ty - 1.0), 1.0 - ty * ty, 0.5 * ty * (ty + 1.0)], axis=1)
    flat = np.empty((x.size, 9), dtype=np.int64)
    weights = np.empty((x.size, 9))
    for q in range(3):
        for r in range(3):
            flat[:, 3 * q + r] = (jc + q - 1) * nx_a + (ic + r - 1)
            weights[:, 3 * q + r] = wy[:, q] * wx[:, r]
    return inside, flat, weights


def wrap_into_block(block: FVBlock, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat copies of the points with their periodic coordinates wrapped into the block."""
    x = np.array(x, dtype=float).ravel()
    y = np.array(y, dtype=float).ravel()
    if block.periodic_x:
        x = block.x0 + np.mod(x - block.x0, block.size[0])
    if block.periodic_y:
        y = block.y0 + np.mod(y - block.y0, block.size[1])
    return x, y


def stencil_owned(owned: np.ndarray, flat: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """True where every stencil point with a non-zero weight is owned by the donor."""
    ok = owned.ravel()[flat] | (weights <= WEIGHT_EPS)
    return ok.all(axis=1)
