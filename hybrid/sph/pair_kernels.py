"""The pieces every SPH pair loop shares, inlined into the calling kernel.

A pass takes the cell list as ``neighbourhood = (cell_s, seg_start, seg_end, seg_shift_x,
seg_shift_y)`` (the cell of each sorted particle, its cell's neighbour ranges and their
image shifts, see :mod:`hybrid.sph.neighbours_kernels`) and visits the neighbours of
particle ``i`` as

.. code-block:: python

    for s in range(nseg):
        sx = seg_shift_x[c, s]
        sy = seg_shift_y[c, s]
        for j in range(seg_start[c, s], seg_end[c, s]):
            dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
            if r2 < r2max:
                fv = gradient_factor_r2(r2, inv_h, gradient_norm, kernel_kind) * vol_s[j]
                ...

``dx, dy = x_i - x_j`` (nearest image), ``F`` with ``grad_i W_ij = F (x_i - x_j)``,
``fv = F V_j``. The helpers keep the operation order of the written-out loops, so the
results are the same to the last bit.
"""
from __future__ import annotations

import math

from hybrid._jit import njit, njit_inline
from hybrid.sph.kernels import gradient_factor_q, kernel_norms

# below this determinant B_i is treated as singular (fewer than ~3 neighbours around)
_SINGULAR_DET = 1e-6


@njit
def invert_symmetric(bxx: float, bxy: float, byy: float) -> tuple[float, float, float, bool]:
    """Inverse of a symmetric 2x2 matrix, or the identity (flag False) if near singular."""
    det = bxx * byy - bxy * bxy
    if det > _SINGULAR_DET:
        inv = 1.0 / det
        return byy * inv, -bxy * inv, bxx * inv, True
    return 1.0, 0.0, 1.0, False


@njit
def smallest_eigenvalue(bxx: float, bxy: float, byy: float) -> float:
    """Smaller eigenvalue of a symmetric 2x2 matrix."""
    half_trace = 0.5 * (bxx + byy)
    half_diff = 0.5 * (bxx - byy)
    return half_trace - math.sqrt(half_diff * half_diff + bxy * bxy)


@njit_inline
def pass_constants(h: float, kernel_kind: int, radius: float) -> tuple[float, float, float, float]:
    """``(R^2, 1 / h, value norm, gradient norm)`` of a pass."""
    value_norm, gradient_norm = kernel_norms(h, kernel_kind)
    return radius * radius, 1.0 / h, value_norm, gradient_norm


@njit_inline
def pair_offset(
    xi: float, yi: float, xj: float, yj: float, sx: float, sy: float
) -> tuple[float, float, float]:
    """``(dx, dy, r2)`` of the pair i-j, ``x_j`` moved by its segment's image shift."""
    dx = xi - xj - sx
    dy = yi - yj - sy
    return dx, dy, dx * dx + dy * dy


@njit_inline
def gradient_factor_r2(r2: float, inv_h: float, gradient_norm: float, kernel_kind: int) -> float:
    """``F(r)`` from ``r^2``: ``grad_i W_ij = F (x_i - x_j)``. The caller multiplies by
    ``V_j`` after the call, so that ``V_j`` is loaded only once ``F`` is known."""
    return gradient_factor_q(math.sqrt(r2) * inv_h, gradient_norm, kernel_kind)


@njit_inline
def add_moment(
    bxx: float, bxy: float, byy: float, fv: float, dx: float, dy: float
) -> tuple[float, float, float]:
    """``B_i += r_ji (x) grad_i W_ij V_j`` (symmetric: xx, xy, yy)."""
    return bxx - fv * dx * dx, bxy - fv * dx * dy, byy - fv * dy * dy


@njit_inline
def add_gradient(gx: float, gy: float, difference: float, dx: float, dy: float) -> tuple[float, float]:
    """``g += (f_j - f_i) grad_i W_ij V_j``, ``difference = (f_j - f_i) fv``."""
    return gx + difference * dx, gy + difference * dy


@njit_inline
def apply_symmetric(lxx: float, lxy: float, lyy: float, gx: float, gy: float) -> tuple[float, float]:
    """``L g`` for a symmetric ``L`` stored as xx, xy, yy."""
    return lxx * gx + lxy * gy, lxy * gx + lyy * gy
