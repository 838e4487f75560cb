"""numba stencils of the staggered (MAC) grid, on the extended (ghosted) arrays.

Array layout: see :mod:`hybrid.fv.block` (u face (J, I) is the left face of cell (J, I),
v face (J, I) the bottom face). Every kernel writes each output entry once from a gather
of neighbours. They are serial on purpose: at the block sizes used (up to a few 10^5
entries) a stencil sweep takes well under a millisecond, less than waking worker threads
on a shared machine costs. Entries whose stencil would leave the array are left
untouched; callers only read entries with complete stencils.
"""
from __future__ import annotations

import numpy as np

from hybrid._jit import njit, njit_inline


@njit
def convection_u(u: np.ndarray, v: np.ndarray, dx: float, dy: float, out: np.ndarray) -> None:
    """Divergence-form centred convection d(uu)/dx + d(uv)/dy at u faces."""
    ny_a, nx_a = u.shape
    for J in range(1, ny_a - 1):
        for I in range(1, nx_a - 1):
            u_east = 0.5 * (u[J, I] + u[J, I + 1])
            u_west = 0.5 * (u[J, I - 1] + u[J, I])
            u_north = 0.5 * (u[J, I] + u[J + 1, I])
            v_north = 0.5 * (v[J + 1, I - 1] + v[J + 1, I])
            u_south = 0.5 * (u[J - 1, I] + u[J, I])
            v_south = 0.5 * (v[J, I - 1] + v[J, I])
            out[J, I] = ((u_east * u_east - u_west * u_west) / dx
                         + (u_north * v_north - u_south * v_south) / dy)


@njit
def convection_v(u: np.ndarray, v: np.ndarray, dx: float, dy: float, out: np.ndarray) -> None:
    """Divergence-form centred convection d(uv)/dx + d(vv)/dy at v faces."""
    ny_a, nx_a = v.shape
    for J in range(1, ny_a - 1):
        for I in range(1, nx_a - 1):
            u_east = 0.5 * (u[J - 1, I + 1] + u[J, I + 1])
            v_east = 0.5 * (v[J, I] + v[J, I + 1])
            u_west = 0.5 * (u[J - 1, I] + u[J, I])
            v_west = 0.5 * (v[J, I - 1] + v[J, I])
            v_north = 0.5 * (v[J, I] + v[J + 1, I])
            v_south = 0.5 * (v[J - 1, I] + v[J, I])
            out[J, I] = ((u_east * v_east - u_west * v_west) / dx
                         + (v_north * v_north - v_south * v_south) / dy)


@njit
def laplacian(f: np.ndarray, dx: float, dy: float, out: np.ndarray) -> None:
    """Five-point Laplacian at every entry with four neighbours."""
    ny_a, nx_a = f.shape
    inv_dx2 = 1.0 / (dx * dx)
    inv_dy2 = 1.0 / (dy * dy)
    for J in range(1, ny_a - 1):
        for I in range(1, nx_a - 1):
            out[J, I] = ((f[J, I - 1] - 2.0 * f[J, I] + f[J, I + 1]) * inv_dx2
                         + (f[J - 1, I] - 2.0 * f[J, I] + f[J + 1, I]) * inv_dy2)


@njit
def divergence(u: np.ndarray, v: np.ndarray, dx: float, dy: float, out: np.ndarray) -> None:
    """Cell divergence (u_east - u_west) / dx + (v_north - v_south) / dy at every cell."""
    ny_a, nx_a = out.shape
    for J in range(ny_a):
        for I in range(nx_a):
            out[J, I] = (u[J, I + 1] - u[J, I]) / dx + (v[J + 1, I] - v[J, I]) / dy


@njit
def vorticity_nodes(u: np.ndarray, v: np.ndarray, dx: float, dy: float, out: np.ndarray) -> None:
    """dv/dx - du/dy at the nodes: node (J, I) is the lower-left corner of cell (J, I)."""
    ny_a, nx_a = out.shape
    for J in range(1, ny_a):
        for I in range(1, nx_a):
            out[J, I] = (v[J, I] - v[J, I - 1]) / dx - (u[J, I] - u[J - 1, I]) / dy


@njit
def gather_weighted(values: np.ndarray, indices: np.ndarray, weights: np.ndarray,
                    out: np.ndarray) -> None:
    """out[k] = sum_m weights[k, m] * values[indices[k, m]] (bilinear interpolation)."""
    n, m = indices.shape
    for k in range(n):
        acc = 0.0
        for q in range(m):
            acc += weights[k, q] * values[indices[k, q]]
        out[k] = acc


@njit
def jacobi_pcg(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray, inv_diagonal: np.ndarray,
               rhs: np.ndarray, x: np.ndarray, rtol: float, max_iterations: int) -> tuple[int, float]:
    """Jacobi-preconditioned conjugate gradients on a CSR matrix, in place on ``x``.

    Stops when ||r|| <= rtol ||rhs||. Returns (iterations, final relative residual).
    """
    n = rhs.shape[0]
    r = np.empty(n)
    z = np.empty(n)
    p = np.empty(n)
    q = np.empty(n)
    norm_b = 0.0
    for k in range(n):
        norm_b += rhs[k] * rhs[k]
    norm_b = np.sqrt(norm_b)
    if norm_b == 0.0:
        norm_b = 1.0
    rz = 0.0
    rr = 0.0
    for k in range(n):
        acc = 0.0
        for e in range(indptr[k], indptr[k + 1]):
            acc += data[e] * x[indices[e]]
        r[k] = rhs[k] - acc
        z[k] = inv_diagonal[k] * r[k]
        p[k] = z[k]
        rz += r[k] * z[k]
        rr += r[k] * r[k]
    iterations = 0
    while np.sqrt(rr) > rtol * norm_b and iterations < max_iterations:
        pq = 0.0
        for k in range(n):
            acc = 0.0
            for e in range(indptr[k], indptr[k + 1]):
                acc += data[e] * p[indices[e]]
            q[k] = acc
            pq += p[k] * acc
        alpha = rz / pq
        rz_new = 0.0
        rr = 0.0
        for k in range(n):
            x[k] += alpha * p[k]
            r[k] -= alpha * q[k]
            z[k] = inv_diagonal[k] * r[k]
            rz_new += r[k] * z[k]
            rr += r[k] * r[k]
        beta = rz_new / rz
        rz = rz_new
        for k in range(n):
            p[k] = z[k] + beta * p[k]
        iterations += 1
    return iterations, np.sqrt(rr) / norm_b


@njit_inline
def _array_index(x: float, y: float, origin_i: float, origin_j: float, inv_dx: float, inv_dy: float,
                 nx_a: int, ny_a: int) -> tuple[float, float, bool]:
    """Fractional array index ``(x inv_dx + origin_i, y inv_dy + origin_j)`` of a point and
    whether it lies on the array (within 1e-9 of its edges)."""
    fi = x * inv_dx + origin_i
    fj = y * inv_dy + origin_j
    tol = 1e-9
    return fi, fj, not (fi < -tol or fi > nx_a - 1 + tol or fj < -tol or fj > ny_a - 1 + tol)


@njit
def sample_owned_bilinear(x: np.ndarray, y: np.ndarray, rows: np.ndarray, origin_i: float,
                          origin_j: float, inv_dx: float, inv_dy: float, owned: np.ndarray,
                          now: np.ndarray, old: np.ndarray, theta: float, weight_eps: float,
                          values: np.ndarray, done: np.ndarray) -> int:
    """Bilinear values at the points ``rows`` of (x, y) whose stencil is owned by the block.

    Fractional array index ``I = x inv_dx + origin_i`` (``origin_i = a - x0 / dx``), same
    for J; the stencil is that of :func:`hybrid.fv.stencils.bilinear_stencil` (points
    within 1e-9 of the array edge are clamped in). Entries with weight <= ``weight_eps``
    need not be owned. ``old`` of size 0 means no previous level; otherwise
    ``theta now + (1 - theta) old``. Writes ``values[k]`` and sets ``done[k]`` for each
    point served; returns how many.
    """
    ny_a, nx_a = now.shape
    with_old = old.size > 0
    served = 0
    for r in range(rows.shape[0]):
        k = rows[r]
        fi, fj, inside = _array_index(x[k], y[k], origin_i, origin_j, inv_dx, inv_dy, nx_a, ny_a)
        if not inside:
            continue
        i0 = min(max(int(np.floor(fi)), 0), nx_a - 2)
        j0 = min(max(int(np.floor(fj)), 0), ny_a - 2)
        tx = min(max(fi - i0, 0.0), 1.0)
        ty = min(max(fj - j0, 0.0), 1.0)
        w00 = (1.0 - tx) * (1.0 - ty)
        w10 = tx * (1.0 - ty)
        w01 = (1.0 - tx) * ty
        w11 = tx * ty
        if ((w00 > weight_eps and not owned[j0, i0]) or (w10 > weight_eps and not owned[j0, i0 + 1])
                or (w01 > weight_eps and not owned[j0 + 1, i0])
                or (w11 > weight_eps and not owned[j0 + 1, i0 + 1])):
            continue
        value = (w00 * now[j0, i0] + w10 * now[j0, i0 + 1] + w01 * now[j0 + 1, i0]
                 + w11 * now[j0 + 1, i0 + 1])
        if with_old:
            previous = (w00 * old[j0, i0] + w10 * old[j0, i0 + 1] + w01 * old[j0 + 1, i0]
                        + w11 * old[j0 + 1, i0 + 1])
            value = theta * value + (1.0 - theta) * previous
        values[k] = value
        done[k] = True
        served += 1
    return served


@njit
def sample_owned_biquadratic(x: np.ndarray, y: np.ndarray, rows: np.ndarray, origin_i: float,
                             origin_j: float, inv_dx: float, inv_dy: float, owned: np.ndarray,
                             now: np.ndarray, old: np.ndarray, theta: float, weight_eps: float,
                             values: np.ndarray, done: np.ndarray) -> int:
    """Biquadratic (tensor Lagrange, three nodes a direction) values at the points ``rows``
    whose 3 x 3 stencil is owned by the block, arguments as :func:`sample_owned_bilinear`.

    The stencil is centred on the nearest entry (clamped one in from the array edge), so
    the offset ``t`` from it lies in [-1/2, 1/2] inside the array, and the weights are
    ``t (t - 1) / 2``, ``1 - t^2``, ``t (t + 1) / 2``: exact for fields quadratic in each
    direction, where bilinear weights leave ``t (1 - t) h^2 f'' / 2``. Points it does not
    serve (an entry it needs is not owned) are left for the bilinear pass.
    """
    ny_a, nx_a = now.shape
    with_old = old.size > 0
    served = 0
    wx = np.empty(3)
    wy = np.empty(3)
    if nx_a < 3 or ny_a < 3:
        return 0
    for r in range(rows.shape[0]):
        k = rows[r]
        fi, fj, inside = _array_index(x[k], y[k], origin_i, origin_j, inv_dx, inv_dy, nx_a, ny_a)
        if not inside:
            continue
        ic = min(max(int(np.floor(fi + 0.5)), 1), nx_a - 2)
        jc = min(max(int(np.floor(fj + 0.5)), 1), ny_a - 2)
        tx = fi - ic
        ty = fj - jc
        wx[0] = 0.5 * tx * (tx - 1.0)
        wx[1] = 1.0 - tx * tx
        wx[2] = 0.5 * tx * (tx + 1.0)
        wy[0] = 0.5 * ty * (ty - 1.0)
        wy[1] = 1.0 - ty * ty
        wy[2] = 0.5 * ty * (ty + 1.0)
        usable = True
        for b in range(3):
            for a in range(3):
                if abs(wx[a] * wy[b]) > weight_eps and not owned[jc - 1 + b, ic - 1 + a]:
                    usable = False
        if not usable:
            continue
        value = 0.0
        previous = 0.0
        for b in range(3):
            for a in range(3):
                w = wx[a] * wy[b]
                value += w * now[jc - 1 + b, ic - 1 + a]
                if with_old:
                    previous += w * old[jc - 1 + b, ic - 1 + a]
        if with_old:
            value = theta * value + (1.0 - theta) * previous
        values[k] = value
        done[k] = True
        served += 1
    return served
