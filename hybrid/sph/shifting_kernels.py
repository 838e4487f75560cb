"""Compiled pair loops of particle shifting and the free-surface detection it needs.

Delta-plus shifting (Sun et al. 2017, see :mod:`hybrid.sph.model`): :func:`shifting_pass`
sums the shift, the surface normal, the smallest eigenvalue of ``B_i`` and (for the
first-order correction of the moved particle's fields) the renormalised gradients;
:func:`near_surface_pass` marks the particles within a kernel radius of the free surface.
Notation as in :mod:`hybrid.sph.rhs_kernels`.
"""
from __future__ import annotations

import math

import numpy as np

from hybrid._jit import njit_parallel, prange
from hybrid.sph.kernels import gradient_factor_q, kernel_value_q
from hybrid.sph.kinds import FLUID
from hybrid.sph.pair_kernels import (
    add_gradient,
    add_moment,
    apply_symmetric,
    invert_symmetric,
    pair_offset,
    pass_constants,
    smallest_eigenvalue,
)


@njit_parallel
def shifting_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    rho_s: np.ndarray,
    vol_s: np.ndarray,
    kind_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    w_dx: float,
    tensile_r: float,
    with_gradients: bool,
    shift_s: np.ndarray,
    normal_s: np.ndarray,
    lambda_s: np.ndarray,
    grad_s: np.ndarray,
) -> None:
    """Sums the particle shift needs, for FLUID particles.

    ``shift_s = sum_j [1 + R (W_ij / W(dx))^4] grad_i W_ij V_j`` (the caller scales it);
    ``normal_s = -L_i sum_j grad_i W_ij V_j`` (outward, unnormalised) and ``lambda_s``
    (smallest eigenvalue of B_i) for the free-surface treatment; with ``with_gradients``,
    ``grad_s[i] = (du/dx, du/dy, dv/dx, dv/dy, drho/dx, drho/dy)`` renormalised by L_i, for
    the first-order correction of the transported fields.
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    inv_w_dx = 1.0 / w_dx
    for i in prange(count):
        if kind_s[i] != FLUID:
            shift_s[i, 0] = 0.0
            shift_s[i, 1] = 0.0
            continue
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        ui = u_s[i]
        vi = v_s[i]
        rhoi = rho_s[i]
        bxx = 0.0
        bxy = 0.0
        byy = 0.0
        ax = 0.0
        ay = 0.0
        cx = 0.0
        cy = 0.0
        gux = 0.0
        guy = 0.0
        gvx = 0.0
        gvy = 0.0
        grx = 0.0
        gry = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
                if r2 < r2max:
                    q = math.sqrt(r2) * inv_h
                    fv = gradient_factor_q(q, gradient_norm, kernel_kind) * vol_s[j]
                    ratio = kernel_value_q(q, value_norm, kernel_kind) * inv_w_dx
                    ratio2 = ratio * ratio
                    weight = (1.0 + tensile_r * ratio2 * ratio2) * fv
                    ax, ay = add_gradient(ax, ay, weight, dx, dy)
                    cx, cy = add_gradient(cx, cy, fv, dx, dy)
                    bxx, bxy, byy = add_moment(bxx, bxy, byy, fv, dx, dy)
                    if with_gradients:
                        gux, guy = add_gradient(gux, guy, (u_s[j] - ui) * fv, dx, dy)
                        gvx, gvy = add_gradient(gvx, gvy, (v_s[j] - vi) * fv, dx, dy)
                        grx, gry = add_gradient(grx, gry, (rho_s[j] - rhoi) * fv, dx, dy)
        lxx, lxy, lyy, regular = invert_symmetric(bxx, bxy, byy)
        shift_s[i, 0] = ax
        shift_s[i, 1] = ay
        nx, ny = apply_symmetric(lxx, lxy, lyy, cx, cy)
        normal_s[i, 0] = -nx
        normal_s[i, 1] = -ny
        lambda_s[i] = smallest_eigenvalue(bxx, bxy, byy)
        if with_gradients:
            if not regular:
                lxx = 0.0
                lxy = 0.0
                lyy = 0.0
            grad_s[i, 0], grad_s[i, 1] = apply_symmetric(lxx, lxy, lyy, gux, guy)
            grad_s[i, 2], grad_s[i, 3] = apply_symmetric(lxx, lxy, lyy, gvx, gvy)
            grad_s[i, 4], grad_s[i, 5] = apply_symmetric(lxx, lxy, lyy, grx, gry)



@njit_parallel
def near_surface_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    lambda_s: np.ndarray,
    normal_s: np.ndarray,
    kind_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    surface_threshold: float,
    near_s: np.ndarray,
    surface_normal_s: np.ndarray,
) -> None:
    """Free-surface neighbourhood of every FLUID particle.

    ``near_s[i] = 1`` if a FLUID particle within ``radius`` has lambda below the
    threshold; ``surface_normal_s[i]`` is then the kernel-weighted mean of those surface
    particles' unit normals, a smoother direction than a particle's own estimate.
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    for i in prange(count):
        near_s[i] = 0
        surface_normal_s[i, 0] = 0.0
        surface_normal_s[i, 1] = 0.0
        if kind_s[i] != FLUID:
            continue
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        flag = 0
        nx = 0.0
        ny = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                if kind_s[j] == FLUID and lambda_s[j] < surface_threshold:
                    dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
                    if r2 < r2max:
                        flag = 1
                        length = math.sqrt(normal_s[j, 0] ** 2 + normal_s[j, 1] ** 2)
                        if length > 0.0:
                            w = kernel_value_q(math.sqrt(r2) * inv_h, value_norm, kernel_kind) / length
                            nx += w * normal_s[j, 0]
                            ny += w * normal_s[j, 1]
        near_s[i] = flag
        surface_normal_s[i, 0] = nx
        surface_normal_s[i, 1] = ny
