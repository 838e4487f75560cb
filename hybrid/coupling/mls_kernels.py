"""Moving-least-squares interpolation from particles to points, first and second order (numba).

For a point x with donor particles j (kernel W, volumes V_j):

    A(x) = sum_j P_j P_j^T W_j V_j,   P_j = [1, (x_j - x)/h, (y_j - y)/h]^T
    f(x) = e1^T A^-1 sum_j P_j f_j W_j V_j

which reproduces linear fields exactly. The offsets are scaled by h so that A is
dimensionless and its reciprocal condition number means the same at every resolution.
Where A is ill-conditioned (too few or one-sided donors) the Shepard estimate
sum_j f_j W_j V_j / sum_j W_j V_j is used instead.

The second-order fit (``order`` 2) uses ``P_j = [1, rx, ry, rx^2, rx ry, ry^2]`` and is
exact for quadratic fields; its 6 x 6 moment matrix holds the first-order one as its leading
3 x 3 block, and every entry is one of the 15 moments ``sum_j w_j rx^p ry^q`` (p + q <= 4),
so one pass over the donors serves both fits; the first-order estimate (then Shepard) is
taken where the larger system is ill-conditioned.

The donors are walked straight from a cell list (:class:`hybrid.sph.neighbours.CellList`,
particles in cell order, arrays ``_s``), twice per point: the moments, then the weighted
sum. Why not a neighbour list first: building it costs as much as the first-order fit (see
docs/decisions.md, "MLS walks the donors straight from the cell list").
``validation/benchmarks.py`` reports the rate (``mls_points_per_s_order1|2``).

On request the kernel also returns the gradient of the interpolant (the weights' change
with the point included, not only the fit's slope), at the cost of a third walk: a caller
that asks again at points that moved a little (a band's ghosts, every RK stage) takes the
values moved by it instead of a new fit (:mod:`hybrid.coupling.sph_domain`).
"""
from __future__ import annotations

import math

import numpy as np

from hybrid._jit import njit, njit_parallel, prange
from hybrid.linalg_kernels import invert_with_rcond
from hybrid.sph.kernels import kernel_gradient_factor, kernel_value
from hybrid.sph.neighbours_kernels import point_cell

MLS_USED = 0
SHEPARD_USED = 1
NO_DONOR = 2


@njit
def donor_weight(dx: float, dy: float, h: float, kernel_kind: int, volume: float) -> float:
    """W(|x - x_j|) V_j, the weight of one donor in both fits."""
    return kernel_value(math.sqrt(dx * dx + dy * dy), h, kernel_kind) * volume


@njit
def _first_order_inverse(a00: float, a01: float, a02: float, a11: float, a12: float,
                         a22: float, min_rcond: float, inverse: np.ndarray) -> bool:
    """``inverse[:3, :3]`` <- the inverse of the symmetric 3 x 3 moment matrix if its
    reciprocal 1-norm condition number reaches ``min_rcond`` (True); else the Shepard row
    ``1 / a00`` in ``inverse[0, 0]`` and zeros (False)."""
    # inverse of the symmetric 3x3 matrix by cofactors
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    norm_a = max(abs(a00) + abs(a01) + abs(a02),
                 abs(a01) + abs(a11) + abs(a12),
                 abs(a02) + abs(a12) + abs(a22))
    for r in range(3):
        for q in range(3):
            inverse[r, q] = 0.0
    if det != 0.0:
        norm_inv = max(abs(c00) + abs(c01) + abs(c02),
                       abs(c01) + abs(c11) + abs(c12),
                       abs(c02) + abs(c12) + abs(c22)) / abs(det)
        if 1.0 / (norm_a * norm_inv) >= min_rcond:
            inverse[0, 0] = c00 / det
            inverse[0, 1] = inverse[1, 0] = c01 / det
            inverse[0, 2] = inverse[2, 0] = c02 / det
            inverse[1, 1] = c11 / det
            inverse[1, 2] = inverse[2, 1] = c12 / det
            inverse[2, 2] = c22 / det
            return True
    inverse[0, 0] = 1.0 / a00
    return False


@njit
def _value_and_gradient(i, xi, yi, c, xs, ys, volume_s, values_s, seg_start, seg_end, seg_shift_x,
                        seg_shift_y, h, kernel_kind, r2max, inverse, basis, out, gradient_out):
    """Point i's value and gradient (see :func:`mls_interpolate_cells`) from the inverse
    moment matrix of its fit (``basis`` 6 or 3 terms)."""
    n_fields = values_s.shape[0]
    inv_h = 1.0 / h
    nseg = seg_start.shape[1]
    # b_fk = sum_j w_j P_k(r_j) f_j
    b = np.zeros((n_fields, 6))
    for s in range(nseg):
        sx = seg_shift_x[c, s]
        sy = seg_shift_y[c, s]
        for j in range(seg_start[c, s], seg_end[c, s]):
            dx = xi - xs[j] - sx
            dy = yi - ys[j] - sy
            if dx * dx + dy * dy < r2max:
                rx = -dx * inv_h
                ry = -dy * inv_h
                w = donor_weight(dx, dy, h, kernel_kind, volume_s[j])
                for f in range(n_fields):
                    wf = w * values_s[f, j]
                    b[f, 0] += wf
                    b[f, 1] += wf * rx
                    b[f, 2] += wf * ry
                    if basis == 6:
                        b[f, 3] += wf * rx * rx
                        b[f, 4] += wf * rx * ry
                        b[f, 5] += wf * ry * ry
    a = np.zeros((n_fields, 6))
    for f in range(n_fields):
        for q in range(basis):
            total = 0.0
            for k in range(basis):
                total += inverse[q, k] * b[f, k]
            a[f, q] = total
    # g_fdk = sum_j (d w_j / dx_d) rho_fj P_k(r_j)
    g = np.zeros((n_fields, 2, 6))
    for s in range(nseg):
        sx = seg_shift_x[c, s]
        sy = seg_shift_y[c, s]
        for j in range(seg_start[c, s], seg_end[c, s]):
            dx = xi - xs[j] - sx
            dy = yi - ys[j] - sy
            r2 = dx * dx + dy * dy
            if r2 < r2max:
                rx = -dx * inv_h
                ry = -dy * inv_h
                factor = kernel_gradient_factor(math.sqrt(r2), h, kernel_kind) * volume_s[j]
                wx = factor * dx
                wy = factor * dy
                for f in range(n_fields):
                    fit = a[f, 0] + a[f, 1] * rx + a[f, 2] * ry
                    if basis == 6:
                        fit += a[f, 3] * rx * rx + a[f, 4] * rx * ry + a[f, 5] * ry * ry
                    residual = values_s[f, j] - fit
                    g[f, 0, 0] += wx * residual
                    g[f, 1, 0] += wy * residual
                    g[f, 0, 1] += wx * residual * rx
                    g[f, 1, 1] += wy * residual * rx
                    g[f, 0, 2] += wx * residual * ry
                    g[f, 1, 2] += wy * residual * ry
                    if basis == 6:
                        g[f, 0, 3] += wx * residual * rx * rx
                        g[f, 1, 3] += wy * residual * rx * rx
                        g[f, 0, 4] += wx * residual * rx * ry
                        g[f, 1, 4] += wy * residual * rx * ry
                        g[f, 0, 5] += wx * residual * ry * ry
                        g[f, 1, 5] += wy * residual * ry * ry
    for f in range(n_fields):
        out[f, i] = a[f, 0]
        for d in range(2):
            total = a[f, 1 + d] * inv_h
            for k in range(basis):
                total += inverse[0, k] * g[f, d, k]
            gradient_out[f, d, i] = total


@njit_parallel
def mls_interpolate_cells(
    px: np.ndarray,
    py: np.ndarray,
    xs: np.ndarray,
    ys: np.ndarray,
    volume_s: np.ndarray,
    values_s: np.ndarray,
    origin_x: float,
    origin_y: float,
    cell_x: float,
    cell_y: float,
    ncx: int,
    ncy: int,
    seg_start: np.ndarray,
    seg_end: np.ndarray,
    seg_shift_x: np.ndarray,
    seg_shift_y: np.ndarray,
    h: float,
    kernel_kind: int,
    radius: float,
    order: int,
    min_rcond: float,
    min_rcond_quadratic: float,
    out: np.ndarray,
    method: np.ndarray,
    quadratic: np.ndarray,
    gradient_out: np.ndarray,
) -> None:
    """``values_s`` (n_fields, n_sorted) of the cell-ordered donors -> ``out`` (n_fields,
    n_points) at the (wrapped) points; ``method`` per point (MLS_USED, SHEPARD_USED,
    NO_DONOR: NaN) and ``quadratic`` (1 where the second-order fit was used).

    ``gradient_out`` (n_fields, 2, n_points; or with a last dimension of 0: not wanted)
    gets the gradient of the interpolant ``f(x) = e0^T A(x)^-1 b(x)``, the weights' change
    with x included: ``grad f = (a_1, a_2) / h + e0^T A^-1 sum_j grad w_j rho_j P_j``, with
    ``a = A^-1 b`` the local fit and ``rho_j = f_j - P_j^T a`` its residuals (the terms from
    the basis' own change with x cancel by the fit's orthogonality). A third walk over the
    donors, for the residuals. Why not the fit's slope ``(a_1, a_2) / h`` alone: values moved
    by it from a second-order fit drifted from a new fit by up to 1e-3 at a shift of 0.05 h
    (``sin 2 pi x cos 2 pi y``, 15 spacings a period), five times that fit's own error; with
    the residual term the drift is second order in the shift.
    """
    n_fields = values_s.shape[0]
    inv_h = 1.0 / h
    r2max = radius * radius
    nseg = seg_start.shape[1]
    want_gradient = gradient_out.shape[2] > 0
    for i in prange(px.shape[0]):
        xi = px[i]
        yi = py[i]
        c = point_cell(xi, yi, origin_x, origin_y, cell_x, cell_y, ncx, ncy)
        # the moments m_pq = sum_j w_j rx^p ry^q, p + q <= 4 (p + q <= 2 for order 1): every
        # entry of the moment matrix is one of them
        m00 = m10 = m01 = m20 = m11 = m02 = 0.0
        m30 = m21 = m12 = m03 = m40 = m31 = m22 = m13 = m04 = 0.0
        if c >= 0:
            for s in range(nseg):
                sx = seg_shift_x[c, s]
                sy = seg_shift_y[c, s]
                for j in range(seg_start[c, s], seg_end[c, s]):
                    dx = xi - xs[j] - sx
                    dy = yi - ys[j] - sy
                    if dx * dx + dy * dy < r2max:
                        rx = -dx * inv_h
                        ry = -dy * inv_h
                        w = donor_weight(dx, dy, h, kernel_kind, volume_s[j])
                        wx = w * rx
                        wy = w * ry
                        wxx = wx * rx
                        wxy = wx * ry
                        wyy = wy * ry
                        m00 += w
                        m10 += wx
                        m01 += wy
                        m20 += wxx
                        m11 += wxy
                        m02 += wyy
                        if order == 2:
                            m30 += wxx * rx
                            m21 += wxx * ry
                            m12 += wxy * ry
                            m03 += wyy * ry
                            m40 += wxx * rx * rx
                            m31 += wxx * rx * ry
                            m22 += wxx * ry * ry
                            m13 += wxy * ry * ry
                            m04 += wyy * ry * ry
        quadratic[i] = 0
        if m00 <= 0.0:
            for f in range(n_fields):
                out[f, i] = np.nan
                if want_gradient:
                    gradient_out[f, 0, i] = np.nan
                    gradient_out[f, 1, i] = np.nan
            method[i] = NO_DONOR
            continue
        # rows of the inverse moment matrix: row 0 gives the value, rows 1.. the fit's slopes
        inverse = np.zeros((6, 6))
        if order == 2:
            # rows and columns in the basis order 1, rx, ry, rx^2, rx ry, ry^2
            a = np.empty((6, 6))
            a[0, 0] = m00
            a[0, 1] = a[1, 0] = m10
            a[0, 2] = a[2, 0] = m01
            a[0, 3] = a[3, 0] = a[1, 1] = m20
            a[0, 4] = a[4, 0] = a[1, 2] = a[2, 1] = m11
            a[0, 5] = a[5, 0] = a[2, 2] = m02
            a[1, 3] = a[3, 1] = m30
            a[1, 4] = a[4, 1] = a[2, 3] = a[3, 2] = m21
            a[1, 5] = a[5, 1] = a[2, 4] = a[4, 2] = m12
            a[2, 5] = a[5, 2] = m03
            a[3, 3] = m40
            a[3, 4] = a[4, 3] = m31
            a[3, 5] = a[5, 3] = a[4, 4] = m22
            a[4, 5] = a[5, 4] = m13
            a[5, 5] = m04
            inv = np.empty((6, 6))
            work = np.empty((6, 6))
            rcond = invert_with_rcond(a, inv, work)
            if rcond != 0.0 and rcond >= min_rcond_quadratic:
                inverse[:, :] = inv
                quadratic[i] = 1
        if quadratic[i] == 1:
            method[i] = MLS_USED
        else:
            fitted = _first_order_inverse(m00, m10, m01, m20, m11, m02, min_rcond, inverse)
            method[i] = MLS_USED if fitted else SHEPARD_USED
        basis = 6 if quadratic[i] == 1 else 3
        if want_gradient:
            # prange's index is unsigned in the parallel body: one signature, not two
            _value_and_gradient(np.int64(i), xi, yi, c, xs, ys, volume_s, values_s, seg_start, seg_end,
                                seg_shift_x, seg_shift_y, h, kernel_kind, r2max, inverse, basis,
                                out, gradient_out)
            continue
        for f in range(n_fields):
            out[f, i] = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                dx = xi - xs[j] - sx
                dy = yi - ys[j] - sy
                if dx * dx + dy * dy < r2max:
                    rx = -dx * inv_h
                    ry = -dy * inv_h
                    w = donor_weight(dx, dy, h, kernel_kind, volume_s[j])
                    if basis == 6:
                        shape = (inverse[0, 0] + inverse[0, 1] * rx + inverse[0, 2] * ry
                                 + inverse[0, 3] * rx * rx + inverse[0, 4] * rx * ry
                                 + inverse[0, 5] * ry * ry)
                    else:
                        shape = inverse[0, 0] + inverse[0, 1] * rx + inverse[0, 2] * ry
                    weight = w * shape
                    for f in range(n_fields):
                        out[f, i] += weight * values_s[f, j]
