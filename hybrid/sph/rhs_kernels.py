"""Compiled pair loops of the delta-SPH right-hand side (method.md section 1).

All loops run over particles in cell order (arrays with suffix ``_s`` are indexed by the
sorted position, see :mod:`hybrid.sph.neighbours_kernels`) and gather over the
neighbourhood ranges of their cell, so the parallel loop writes only its own particle.

Pair notation: ``dx, dy = x_i - x_j`` (nearest image), ``r2 = |x_i - x_j|^2``,
``F = F(r)`` with ``grad_i W_ij = F (x_i - x_j)`` (F <= 0), ``V_j = m_j / rho_j``.
Every pair sum below vanishes for ``j = i`` (its gradient is zero), so the self pair
needs no branch.

Passes per right-hand side:

1. :func:`wall_extrapolation` (only with wall particles): pressure and velocity of the
   dummy wall particles from the surrounding fluid (Adami, Hu, Adams 2012).
2. :func:`renormalisation_pass`: ``B_i = sum_j r_ji (x) grad_i W_ij V_j`` (symmetric here),
   ``L_i = B_i^-1``, the renormalised density gradient
   ``G_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j`` and (with bulk viscosity) the
   bulk-viscous pressure from the renormalised velocity divergence.
3. :func:`rhs_pass`: continuity with the delta term, momentum with viscosity.

The loops' shared pieces are in :mod:`hybrid.sph.pair_kernels`; particle shifting in
:mod:`hybrid.sph.shifting_kernels`, the velocity-gradient diagnostics in
:mod:`hybrid.sph.gradient_kernels`.
"""
from __future__ import annotations

import math

import numpy as np

from hybrid._jit import njit_parallel, prange
from hybrid.sph.kernels import kernel_value_q
from hybrid.sph.kinds import FLUID, GHOST, WALL
from hybrid.sph.pair_kernels import (
    add_gradient,
    add_moment,
    apply_symmetric,
    gradient_factor_r2,
    invert_symmetric,
    pair_offset,
    pass_constants,
    smallest_eigenvalue,
)


@njit_parallel
def wall_extrapolation(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    rho_s: np.ndarray,
    p_s: np.ndarray,
    kind_s: np.ndarray,
    free_slip_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    gravity_x: float,
    gravity_y: float,
    rho0: float,
    c0: float,
    visc_u_s: np.ndarray,
    visc_v_s: np.ndarray,
) -> None:
    """Dummy wall values from the fluid and ghost particles around each wall particle.

    ``p_w = [sum_f p_f W + g . sum_f rho_f (x_w - x_f) W] / sum_f W`` (fixed walls),
    ``rho_w`` from the state equation, and the velocity the viscous term sees:
    ``2 u_wall - u~`` (no-slip) or ``u~`` (free-slip), ``u~`` the Shepard average of the
    fluid velocity. ``u_s, v_s`` of walls keep the prescribed wall velocity (used by the
    continuity equation). Non-wall particles get ``visc_u = u``.
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    inv_c2 = 1.0 / (c0 * c0)
    for i in prange(count):
        if kind_s[i] != WALL:
            visc_u_s[i] = u_s[i]
            visc_v_s[i] = v_s[i]
            continue
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        sum_w = 0.0
        sum_p = 0.0
        sum_rx = 0.0
        sum_ry = 0.0
        sum_u = 0.0
        sum_v = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                kj = kind_s[j]
                if kj != FLUID and kj != GHOST:
                    continue
                dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
                if r2 < r2max:
                    w = kernel_value_q(math.sqrt(r2) * inv_h, value_norm, kernel_kind)
                    sum_w += w
                    sum_p += p_s[j] * w
                    sum_rx += rho_s[j] * dx * w
                    sum_ry += rho_s[j] * dy * w
                    sum_u += u_s[j] * w
                    sum_v += v_s[j] * w
        if sum_w > 0.0:
            inv = 1.0 / sum_w
            pw = (sum_p + gravity_x * sum_rx + gravity_y * sum_ry) * inv
            um = sum_u * inv
            vm = sum_v * inv
        else:
            pw = 0.0
            um = u_s[i]
            vm = v_s[i]
        p_s[i] = pw
        rho_s[i] = rho0 + pw * inv_c2
        if free_slip_s[i] != 0:
            visc_u_s[i] = um
            visc_v_s[i] = vm
        else:
            visc_u_s[i] = 2.0 * u_s[i] - um
            visc_v_s[i] = 2.0 * v_s[i] - vm



@njit_parallel
def renormalisation_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    rho_s: np.ndarray,
    vol_s: np.ndarray,
    kind_s: np.ndarray,
    skip_walls: bool,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    with_density_gradient: bool,
    l_s: np.ndarray,
    grad_rho_s: np.ndarray,
    lambda_s: np.ndarray,
    moment_s: np.ndarray,
    bulk_viscosity: float,
    bulk_s: np.ndarray,
    div_s: np.ndarray,
) -> None:
    """L_i (stored xx, xy, yy), G_i and the smallest eigenvalue of B_i = L_i^-1.

    ``moment_s`` (length 0 if not wanted) gets ``2 / trace(B_i)``, the factor that makes
    the discrete second moment of the kernel gradient exact.

    ``bulk_s`` (length 0 if not wanted) gets the bulk-viscous pressure
    ``-rho_i zeta D_i``, ``D_i = tr(L_i sum_j (u_j - u_i) (x) grad_i W_ij V_j)`` the
    renormalised velocity divergence (exact for a linear field even in a truncated
    support, as at the outer rows of a ghost band) and ``zeta = bulk_viscosity``.
    ``div_s`` (length 0 if not wanted) gets ``D_i`` itself (the plain sum where ``B_i`` is
    singular), for the renormalised continuity equation.

    ``lambda_s`` may have length 0 (not wanted); ``with_density_gradient`` False skips
    G (a scene without the delta term). ``skip_walls``: WALL particles get L = I, G = 0,
    lambda = 1, D = q = 0 without a sum, for a caller that reads none of their values
    (:func:`rhs_pass` reads only ``moment_s`` of a wall).
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    want_lambda = lambda_s.shape[0] > 0
    want_moment = moment_s.shape[0] > 0
    want_bulk = bulk_s.shape[0] > 0
    want_div = div_s.shape[0] > 0
    want_velocity = want_bulk or want_div
    for i in prange(count):
        if skip_walls and kind_s[i] == WALL:
            l_s[i, 0] = 1.0
            l_s[i, 1] = 0.0
            l_s[i, 2] = 1.0
            if with_density_gradient:
                grad_rho_s[i, 0] = 0.0
                grad_rho_s[i, 1] = 0.0
            if want_lambda:
                lambda_s[i] = 1.0
            if want_bulk:
                bulk_s[i] = 0.0
            if want_div:
                div_s[i] = 0.0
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
        gx = 0.0
        gy = 0.0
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
                    if with_density_gradient:
                        gx, gy = add_gradient(gx, gy, (rho_s[j] - rhoi) * fv, dx, dy)
                    if want_velocity:
                        gux, guy = add_gradient(gux, guy, (u_s[j] - ui) * fv, dx, dy)
                        gvx, gvy = add_gradient(gvx, gvy, (v_s[j] - vi) * fv, dx, dy)
        lxx, lxy, lyy, regular = invert_symmetric(bxx, bxy, byy)
        if want_bulk:
            divergence = lxx * gux + lxy * guy + lxy * gvx + lyy * gvy if regular else 0.0
            bulk_s[i] = -rhoi * bulk_viscosity * divergence
        if want_div:
            div_s[i] = lxx * gux + lxy * guy + lxy * gvx + lyy * gvy if regular else gux + gvy
        l_s[i, 0] = lxx
        l_s[i, 1] = lxy
        l_s[i, 2] = lyy
        if with_density_gradient:
            if regular:
                grad_rho_s[i, 0], grad_rho_s[i, 1] = apply_symmetric(lxx, lxy, lyy, gx, gy)
            else:
                grad_rho_s[i, 0] = 0.0
                grad_rho_s[i, 1] = 0.0
        if want_lambda:
            lambda_s[i] = smallest_eigenvalue(bxx, bxy, byy)
        if want_moment:
            trace = bxx + byy
            moment_s[i] = 2.0 / trace if trace > 0.5 else 1.0



@njit_parallel
def rhs_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    u_s: np.ndarray,
    v_s: np.ndarray,
    visc_u_s: np.ndarray,
    visc_v_s: np.ndarray,
    rho_s: np.ndarray,
    p_s: np.ndarray,
    vol_s: np.ndarray,
    grad_rho_s: np.ndarray,
    moment_s: np.ndarray,
    bulk_s: np.ndarray,
    kind_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    rho0: float,
    delta_h_c0: float,
    lambda_s: np.ndarray,
    taper_low: float,
    taper_high: float,
    viscosity_k: float,
    morris_viscosity: bool,
    gravity_x: float,
    gravity_y: float,
    drho_s: np.ndarray,
    du_s: np.ndarray,
    dv_s: np.ndarray,
    div_s: np.ndarray,
    difference_below: float,
    background_pressure: float,
    pressure_l_s: np.ndarray,
) -> None:
    """Time derivatives of density and velocity of FLUID particles (others get 0).

    ``drho_i = -rho_i sum_j (u_j - u_i).grad_i W V_j + delta h c0 sum_j psi_ij.grad_i W V_j``
    with ``psi_ij . grad_i W = -F [2 (rho_j - rho_i) + (G_i + G_j).(x_i - x_j)]``;
    ``du_i = -(1/rho_i) sum_j (p_i + p_j) grad_i W V_j + g
    + K (rho0/rho_i) sum_j pi_ij grad_i W V_j``,
    ``pi_ij = (u_j - u_i).(x_j - x_i) / r2`` (with the wall velocity of dummy particles;
    Monaghan-Cleary). With ``morris_viscosity`` the viscous term is instead Morris's
    component-wise Laplacian ``2 nu (rho0/rho_i) sum_j (u_i - u_j) F V_j``.
    ``delta_h_c0 = 0`` or ``viscosity_k = 0`` skip those terms. ``div_s`` (length
    ``count`` from :func:`renormalisation_pass`; length 0: the plain sum above) replaces the
    velocity divergence by the renormalised one, ``drho_i = -rho_i D_i + ...``.
    ``difference_below``: a particle with ``p_i + p_b < difference_below`` takes ``(p_j - p_i)``
    in the pressure sum instead of ``(p_i + p_j)``: 0 is the tensile instability control, inf
    the difference form everywhere, -inf the sum form everywhere
    (:class:`~hybrid.sph.parameters.SPHParameters`). ``background_pressure`` ``p_b`` joins
    every pressure of the sum form, ``(p_i + p_j + 2 p_b)``. ``pressure_l_s`` (``L_i`` of
    :func:`renormalisation_pass`; length 0: off) multiplies each particle's pressure sum, the
    renormalised gradient ``L_i sum_j (p_j - p_i) grad_i W V_j`` of the difference form
    (exact for a linear pressure on any arrangement).

    Bulk viscosity (``bulk_s`` of length ``count`` from :func:`renormalisation_pass`;
    length 0: off): the bulk-viscous pressure joins ``p`` in the pressure sum,
    ``(p_i + q_i + p_j + q_j)``, which keeps the pair antisymmetric (momentum conserved);
    a dummy wall particle borrows ``q_i`` (its velocity is the wall's, not a field's).

    Free-surface taper of the delta term (``lambda_s`` of length ``count``; length 0: off):
    each pair's diffusion is weighted by ``w_i w_j``, ``w`` rising linearly from 0 at
    ``lambda = taper_low`` to 1 at ``taper_high`` (``lambda`` the smallest eigenvalue of
    ``B``; non-fluid particles weigh 1). The weight is symmetric, so the term still
    conserves mass. Why: within a kernel radius of the surface the truncated sum no longer
    cancels the curvature of the wave's density field, and the term then damps gravity
    waves at first order in h (see docs/decisions.md, "Density diffusion tapered at a free
    surface").
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    with_delta = delta_h_c0 != 0.0
    with_viscosity = viscosity_k != 0.0
    normalise = moment_s.shape[0] > 0
    with_bulk = bulk_s.shape[0] > 0
    renormalised = div_s.shape[0] > 0
    renormalised_pressure = pressure_l_s.shape[0] > 0
    taper = lambda_s.shape[0] > 0
    inv_taper_span = 1.0 / (taper_high - taper_low) if taper else 0.0
    # makes the self pair 0 / r2_floor = 0 (its gradient is zero anyway); far below the
    # last bit of any real r2, so it changes no other pair
    r2_floor = 1e-300
    for i in prange(count):
        if kind_s[i] != FLUID:
            drho_s[i] = 0.0
            du_s[i] = 0.0
            dv_s[i] = 0.0
            continue
        c = cell_s[i]
        xi = xs[i]
        yi = ys[i]
        ui = u_s[i]
        vi = v_s[i]
        vui = visc_u_s[i]
        vvi = visc_v_s[i]
        rhoi = rho_s[i]
        pi = p_s[i] + background_pressure
        # the difference form: the pair sum then holds no p_i sum_j grad W V_j
        p_own = (-pi if pi < difference_below else pi) + background_pressure
        qi = bulk_s[i] if with_bulk else 0.0
        gxi = grad_rho_s[i, 0]
        gyi = grad_rho_s[i, 1]
        weight_i = 1.0
        if taper:
            weight_i = min(1.0, max(0.0, (lambda_s[i] - taper_low) * inv_taper_span))
        divergence = 0.0
        diffusion = 0.0
        pressure_x = 0.0
        pressure_y = 0.0
        viscous_x = 0.0
        viscous_y = 0.0
        for s in range(nseg):
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for j in range(seg_start[c, s], seg_end[c, s]):
                dx, dy, r2 = pair_offset(xi, yi, xs[j], ys[j], sx, sy)
                if r2 < r2max:
                    fv = gradient_factor_r2(r2, inv_h, gradient_norm, kernel_kind) * vol_s[j]
                    divergence += ((u_s[j] - ui) * dx + (v_s[j] - vi) * dy) * fv
                    pressure = p_own + p_s[j]
                    if with_bulk:
                        pressure += qi + (qi if kind_s[j] == WALL else bulk_s[j])
                    pressure *= fv
                    pressure_x += pressure * dx
                    pressure_y += pressure * dy
                    if with_delta:
                        # a dummy wall particle borrows G_i: its own gradient is not
                        # reliable (the outer wall layers see no fluid)
                        if kind_s[j] == WALL:
                            gxj = gxi
                            gyj = gyi
                        else:
                            gxj = grad_rho_s[j, 0]
                            gyj = grad_rho_s[j, 1]
                        term = (2.0 * (rho_s[j] - rhoi) + (gxi + gxj) * dx + (gyi + gyj) * dy) * fv
                        if taper:
                            weight_j = 1.0
                            if kind_s[j] == FLUID:
                                weight_j = min(1.0, max(0.0, (lambda_s[j] - taper_low) * inv_taper_span))
                            term *= weight_i * weight_j
                        diffusion -= term
                    if with_viscosity:
                        if morris_viscosity:
                            # sum_j (u_i - u_j) F V_j per component, times K / 4 = 2 nu
                            scale = 0.25 * fv
                            if normalise:
                                scale *= 0.5 * (moment_s[i] + moment_s[j])
                            viscous_x += (vui - visc_u_s[j]) * scale
                            viscous_y += (vvi - visc_v_s[j]) * scale
                        else:
                            pij = -((visc_u_s[j] - vui) * dx + (visc_v_s[j] - vvi) * dy) / (r2 + r2_floor)
                            if normalise:
                                pij *= 0.5 * (moment_s[i] + moment_s[j])
                            viscous_x += pij * fv * dx
                            viscous_y += pij * fv * dy
        inv_rho = 1.0 / rhoi
        if renormalised:
            divergence = div_s[i]
        if renormalised_pressure:
            pressure_x, pressure_y = apply_symmetric(pressure_l_s[i, 0], pressure_l_s[i, 1],
                                                     pressure_l_s[i, 2], pressure_x, pressure_y)
        drho_s[i] = -rhoi * divergence + delta_h_c0 * diffusion
        du_s[i] = -pressure_x * inv_rho + gravity_x + viscosity_k * rho0 * inv_rho * viscous_x
        dv_s[i] = -pressure_y * inv_rho + gravity_y + viscosity_k * rho0 * inv_rho * viscous_y
