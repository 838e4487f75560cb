"""Compiled velocity-gradient fits of the SPH particles, for diagnostics (vorticity).

:func:`velocity_gradient_pass`: the renormalised first-order estimate;
:func:`velocity_gradient_fit_pass`: least-squares fits of degree 2 or 3 that replace it
where their moment system is well conditioned. Notation as in :mod:`hybrid.sph.rhs_kernels`.
"""
from __future__ import annotations

import math

import numpy as np

from hybrid._jit import njit_parallel, prange
from hybrid.linalg_kernels import invert_with_rcond
from hybrid.sph.kernels import kernel_value_q
from hybrid.sph.pair_kernels import (
    add_gradient,
    add_moment,
    apply_symmetric,
    gradient_factor_r2,
    invert_symmetric,
    pair_offset,
    pass_constants,
)


@njit_parallel
def velocity_gradient_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    vol_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    grad_s: np.ndarray,
) -> None:
    """Renormalised velocity gradient (du/dx, du/dy, dv/dx, dv/dy) of every sorted particle."""
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    for i in prange(count):
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        ui = u_s[i]
        vi = v_s[i]
        bxx = 0.0
        bxy = 0.0
        byy = 0.0
        gux = 0.0
        guy = 0.0
        gvx = 0.0
        gvy = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
                if r2 < r2max:
                    fv = gradient_factor_r2(r2, inv_h, gradient_norm, kernel_kind) * vol_s[j]
                    bxx, bxy, byy = add_moment(bxx, bxy, byy, fv, dx, dy)
                    gux, guy = add_gradient(gux, guy, (u_s[j] - ui) * fv, dx, dy)
                    gvx, gvy = add_gradient(gvx, gvy, (v_s[j] - vi) * fv, dx, dy)
        lxx, lxy, lyy, regular = invert_symmetric(bxx, bxy, byy)
        if not regular:
            lxx = 0.0
            lxy = 0.0
            lyy = 0.0
        grad_s[i, 0], grad_s[i, 1] = apply_symmetric(lxx, lxy, lyy, gux, guy)
        grad_s[i, 2], grad_s[i, 3] = apply_symmetric(lxx, lxy, lyy, gvx, gvy)



@njit_parallel
def velocity_gradient_fit_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    vol_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    degree: int,
    min_rcond_quadratic: float,
    min_rcond_cubic: float,
    grad_s: np.ndarray,
) -> None:
    """Least-squares velocity gradient of polynomial ``degree`` (2 or 3), in place of
    ``grad_s`` where it is usable.

    Fits ``u_j - u_i`` by the Taylor polynomial of that degree without its constant,
    ``g . r + r^T H r / 2 (+ the cubic terms / 6)`` (``r = x_j - x_i`` over h), over the
    neighbours with weights ``W_ij V_j``: a 5 x 5 (degree 2) or 9 x 9 (degree 3) moment
    system per particle, exact for polynomial fields of that degree on any arrangement.
    Where the cubic system's reciprocal condition number is below ``min_rcond_cubic`` the
    quadratic fit (the leading 5 x 5 block of the same sums) is tried against
    ``min_rcond_quadratic``; where that fails too (too few or too one-sided neighbours)
    ``grad_s`` keeps what the caller put there (the first-order estimate).
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    size = 5 if degree == 2 else 9
    for i in prange(count):
        a = np.zeros((size, size))
        inv = np.empty((size, size))
        work = np.empty((size, size))
        a5 = np.empty((5, 5))
        inv5 = np.empty((5, 5))
        work5 = np.empty((5, 5))
        basis = np.empty(size)
        bu = np.zeros(size)
        bv = np.zeros(size)
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        ui = u_s[i]
        vi = v_s[i]
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                # r = x_j - x_i; the segment shift moves x_j to its image nearest x_i
                dx = xs[j] + sx - xi
                dy = ys[j] + sy - yi
                r2 = dx * dx + dy * dy
                if r2 < r2max and j != i:
                    w = kernel_value_q(math.sqrt(r2) * inv_h, value_norm, kernel_kind) * vol_s[j]
                    rx = dx * inv_h
                    ry = dy * inv_h
                    basis[0] = rx
                    basis[1] = ry
                    basis[2] = 0.5 * rx * rx
                    basis[3] = rx * ry
                    basis[4] = 0.5 * ry * ry
                    if size == 9:
                        basis[5] = rx * rx * rx / 6.0
                        basis[6] = 0.5 * rx * rx * ry
                        basis[7] = 0.5 * rx * ry * ry
                        basis[8] = ry * ry * ry / 6.0
                    du = u_s[j] - ui
                    dv = v_s[j] - vi
                    for r in range(size):
                        wb = w * basis[r]
                        bu[r] += wb * du
                        bv[r] += wb * dv
                        for q in range(r, size):
                            a[r, q] += wb * basis[q]
        for r in range(size):
            for q in range(r):
                a[r, q] = a[q, r]
        # try the requested degree, then the quadratic on the leading block of the same sums
        used = 0
        if size == 9:
            rcond = invert_with_rcond(a, inv, work)
            if rcond > 0.0 and rcond >= min_rcond_cubic:
                used = 9
        if used == 0:
            for r in range(5):
                for q in range(5):
                    a5[r, q] = a[r, q]
            rcond = invert_with_rcond(a5, inv5, work5)
            if rcond > 0.0 and rcond >= min_rcond_quadratic:
                used = 5
                for r in range(2):
                    for q in range(5):
                        inv[r, q] = inv5[r, q]
        if used == 0:
            continue
        gux = 0.0
        guy = 0.0
        gvx = 0.0
        gvy = 0.0
        for q in range(used):
            gux += inv[0, q] * bu[q]
            guy += inv[1, q] * bu[q]
            gvx += inv[0, q] * bv[q]
            gvy += inv[1, q] * bv[q]
        grad_s[i, 0] = gux * inv_h
        grad_s[i, 1] = guy * inv_h
        grad_s[i, 2] = gvx * inv_h
        grad_s[i, 3] = gvy * inv_h
