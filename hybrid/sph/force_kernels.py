"""Compiled pair loop of the force the fluid exerts on each dummy wall particle.

The momentum equation of a FLUID particle (:func:`hybrid.sph.rhs_kernels.rhs_pass`) is a
sum of pair terms. Between two fluid particles the pressure and viscous terms, times the
masses, are antisymmetric and cancel in the total momentum; between a fluid particle
``i`` and a wall particle ``j`` nothing cancels them, since the wall gets no equation. The
force of the fluid on ``j`` is therefore minus its share of the fluid's momentum change,

``f_j = - sum_{i fluid} m_i a_ij``,
``a_ij = -(p_i + p_j + 2 q_i) F V_j (x_i - x_j) / rho_i + K (rho0 / rho_i) visc_ij``,

with the viscous pair term ``visc_ij`` of the model's form (Monaghan-Cleary
``pi_ij F V_j (x_i - x_j)`` or Morris ``(u~_i - u~_j) F V_j / 4``, times the moment
normalisation if on) and the velocities the viscous term sees. Then, exactly,
``sum_fluid m_i du_i/dt = M g - sum_walls f_j + (pairs with ghosts)``: the total force on
the walls is the momentum balance's missing term (see docs/decisions.md, "Forces on a wall
body: the wall particles' share of the momentum equation"). With the tensile instability
control the fluid's own equation takes ``p_j - p_i`` at ``p_i < 0``, whose wall pairs hold
only the pressure's change across the wall layer, not the pressure on the wall; the force
keeps the sum form, the pressure the wall carries (docs/decisions.md, "The tensile
instability control"). A background pressure ``p_b`` (``SPHParameters.background_pressure``)
stays out of ``f_j``: the balance then misses the background's wall pairs, ``p_b`` times the
lattice's error, which a uniform pressure on a closed body does not exert (docs/decisions.md,
"A background pressure in the momentum equation").
"""
from __future__ import annotations

import numpy as np

from hybrid._jit import njit_parallel, prange
from hybrid.sph.kinds import FLUID, WALL
from hybrid.sph.pair_kernels import gradient_factor_r2, pair_offset, pass_constants


@njit_parallel
def wall_force_pass(
    xs: np.ndarray,
    ys: np.ndarray,
    visc_u_s: np.ndarray,
    visc_v_s: np.ndarray,
    rho_s: np.ndarray,
    p_s: np.ndarray,
    m_s: np.ndarray,
    vol_s: np.ndarray,
    moment_s: np.ndarray,
    bulk_s: np.ndarray,
    kind_s: np.ndarray,
    neighbourhood: tuple,
    count: int,
    h: float,
    kernel_kind: int,
    radius: float,
    rho0: float,
    viscosity_k: float,
    morris_viscosity: bool,
    fx_s: np.ndarray,
    fy_s: np.ndarray,
    viscous_x_s: np.ndarray,
    viscous_y_s: np.ndarray,
) -> None:
    """``f_j`` (module docstring) on every WALL particle ``j``, and its viscous part alone
    in ``viscous_*_s``; zero on the others.

    The arrays are the sorted state of a right-hand side evaluation (wall values
    extrapolated, ``moment_s`` / ``bulk_s`` of length 0 when off, as in ``rhs_pass``).
    """
    cell_s, seg_start, seg_end, seg_shift_x, seg_shift_y = neighbourhood
    r2max, inv_h, value_norm, gradient_norm = pass_constants(h, kernel_kind, radius)
    nseg = seg_start.shape[1]
    with_viscosity = viscosity_k != 0.0
    normalise = moment_s.shape[0] > 0
    with_bulk = bulk_s.shape[0] > 0
    for j in prange(count):
        fx_s[j] = 0.0
        fy_s[j] = 0.0
        viscous_x_s[j] = 0.0
        viscous_y_s[j] = 0.0
        if kind_s[j] != WALL:
            continue
        c = cell_s[j]
        xj = xs[j]
        yj = ys[j]
        vol_j = vol_s[j]
        force_x = 0.0
        force_y = 0.0
        viscous_x = 0.0
        viscous_y = 0.0
        for s in range(nseg):
            # pair_offset gives x_j - x_i with i at its image; the rhs pass uses x_i - x_j
            sx = seg_shift_x[c, s]
            sy = seg_shift_y[c, s]
            for i in range(seg_start[c, s], seg_end[c, s]):
                if kind_s[i] != FLUID:
                    continue
                mdx, mdy, r2 = pair_offset(xj, yj, xs[i], ys[i], sx, sy)
                if r2 < r2max:
                    dx = -mdx  # x_i - x_j
                    dy = -mdy
                    fv = gradient_factor_r2(r2, inv_h, gradient_norm, kernel_kind) * vol_j
                    pressure = p_s[i] + p_s[j]
                    if with_bulk:
                        pressure += 2.0 * bulk_s[i]
                    inv_rho = 1.0 / rho_s[i]
                    ax = -pressure * fv * dx * inv_rho
                    ay = -pressure * fv * dy * inv_rho
                    if with_viscosity:
                        if morris_viscosity:
                            scale = 0.25 * fv
                            if normalise:
                                scale *= 0.5 * (moment_s[i] + moment_s[j])
                            vx = (visc_u_s[i] - visc_u_s[j]) * scale
                            vy = (visc_v_s[i] - visc_v_s[j]) * scale
                        else:
                            pij = -((visc_u_s[j] - visc_u_s[i]) * dx
                                    + (visc_v_s[j] - visc_v_s[i]) * dy) / r2
                            if normalise:
                                pij *= 0.5 * (moment_s[i] + moment_s[j])
                            vx = pij * fv * dx
                            vy = pij * fv * dy
                        ax += viscosity_k * rho0 * inv_rho * vx
                        ay += viscosity_k * rho0 * inv_rho * vy
                        viscous_x -= m_s[i] * viscosity_k * rho0 * inv_rho * vx
                        viscous_y -= m_s[i] * viscosity_k * rho0 * inv_rho * vy
                    force_x -= m_s[i] * ax
                    force_y -= m_s[i] * ay
        fx_s[j] = force_x
        fy_s[j] = force_y
        viscous_x_s[j] = viscous_x
        viscous_y_s[j] = viscous_y
