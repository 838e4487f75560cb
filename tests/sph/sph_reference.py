"""Plain numpy references (all pairs, no cell list) for the SPH kernels under test.

Slow and obvious on purpose: every formula is written as in method.md.
"""
from __future__ import annotations

import numpy as np

from hybrid.sph.kernels import kernel_gradient_factor, kernel_value
from hybrid.sph.particles import ParticleKind


def pair_geometry(x, y, box):
    """dx[i, j] = x_i - x_j (nearest image), dy, r."""
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    if box.periodic_x:
        dx -= box.length_x * np.round(dx / box.length_x)
    if box.periodic_y:
        dy -= box.length_y * np.round(dy / box.length_y)
    return dx, dy, np.hypot(dx, dy)


def kernel_arrays(r, h, kind, radius):
    w = np.vectorize(lambda q: kernel_value(q, h, kind))(r)
    f = np.vectorize(lambda q: kernel_gradient_factor(q, h, kind))(r)
    inside = r < radius
    return np.where(inside, w, 0.0), np.where(inside, f, 0.0)


def reference_wall_state(particles, params):
    """Fluid pressures from the state equation, dummy wall values from the fluid, volumes
    and the pair geometry: what every pair sum of the right-hand side reads."""
    kind = particles.kind.astype(int)
    active = kind != ParticleKind.FROZEN
    x, y = particles.x.copy(), particles.y.copy()
    u, v = particles.u.copy(), particles.v.copy()
    rho, p, m = particles.rho.copy(), particles.p.copy(), particles.m.copy()
    c0, rho0, h = params.c0, params.rho0, params.h
    fluid = kind == ParticleKind.FLUID
    p[fluid] = c0**2 * (rho[fluid] - rho0)
    dx, dy, r = pair_geometry(x, y, params.box)
    w, f = kernel_arrays(r, h, params.kernel_id, params.radius)
    mask = active[:, None] & active[None, :]
    w = w * mask
    f = f * mask
    gx, gy = params.gravity
    wall = kind == ParticleKind.WALL
    visc_u, visc_v = u.copy(), v.copy()
    source = (kind == ParticleKind.FLUID) | (kind == ParticleKind.GHOST)
    for i in np.flatnonzero(wall & active):
        wi = w[i] * source
        total = wi.sum()
        if total > 0:
            pw = (np.sum(p * wi) + gx * np.sum(rho * dx[i] * wi) + gy * np.sum(rho * dy[i] * wi)) / total
            um, vm = np.sum(u * wi) / total, np.sum(v * wi) / total
        else:
            pw, um, vm = 0.0, u[i], v[i]
        if particles.free_slip[i]:
            visc_u[i], visc_v[i] = um, vm
        else:
            visc_u[i], visc_v[i] = 2 * u[i] - um, 2 * v[i] - vm
        p[i] = pw
        rho[i] = rho0 + pw / c0**2
    vol = np.where(wall, m / rho0, m / rho)
    return {"kind": kind, "active": active, "fluid": fluid, "wall": wall, "x": x, "y": y,
            "u": u, "v": v, "rho": rho, "p": p, "m": m, "visc_u": visc_u, "visc_v": visc_v,
            "vol": vol, "dx": dx, "dy": dy, "r": r, "w": w, "f": f}


def reference_wall_forces(particles, params, viscous_only=False):
    """Force (n x 2) of the fluid on each WALL particle j: ``-sum_i m_i a_ij`` over FLUID
    particles i, ``a_ij`` the pressure and viscous pair terms of i's momentum equation
    with neighbour j (no bulk viscosity, no moment normalisation); ``viscous_only``: the
    viscous terms alone."""
    st = reference_wall_state(particles, params)
    k_visc = 8.0 * params.nu
    n = len(st["x"])
    force = np.zeros((n, 2))
    for j in np.flatnonzero(st["wall"] & st["active"]):
        for i in np.flatnonzero(st["fluid"]):
            if st["r"][i, j] >= params.radius:
                continue
            rx, ry = st["dx"][i, j], st["dy"][i, j]  # x_i - x_j
            grad = st["f"][i, j] * np.array([rx, ry])  # grad_i W_ij
            vol_j = st["vol"][j]
            rho_i = st["rho"][i]
            acc = -(st["p"][i] + st["p"][j]) * grad * vol_j / rho_i
            dvel = np.array([st["visc_u"][j] - st["visc_u"][i], st["visc_v"][j] - st["visc_v"][i]])
            if getattr(params, "viscosity_form", "monaghan") == "morris":
                viscous = -0.25 * dvel * st["f"][i, j] * vol_j
            else:
                pij = -(dvel[0] * rx + dvel[1] * ry) / st["r"][i, j] ** 2
                viscous = pij * grad * vol_j
            acc = (0.0 * acc if viscous_only else acc) + k_visc * params.rho0 / rho_i * viscous
            force[j] -= st["m"][i] * acc
    return force


def reference_rhs(particles, params):
    """(drho, du, dv, p, rho) of every particle: wall extrapolation, L_i, G_i, RHS.

    FROZEN particles are left out of every sum; non-FLUID particles get zero derivatives.
    """
    state = reference_wall_state(particles, params)
    active, fluid, wall = state["active"], state["fluid"], state["wall"]
    x, u, v, rho, p = state["x"], state["u"], state["v"], state["rho"], state["p"]
    visc_u, visc_v, vol = state["visc_u"], state["visc_v"], state["vol"]
    dx, dy, r, f = state["dx"], state["dy"], state["r"], state["f"]
    c0, rho0, h = params.c0, params.rho0, params.h
    gx, gy = params.gravity
    n = len(x)
    grad_rho = np.zeros((n, 2))
    bulk = np.zeros(n)
    renormalised_div = np.zeros(n)
    inverse_b = np.zeros((n, 2, 2))
    zeta = getattr(params, "bulk_viscosity", 0.0)
    for i in np.flatnonzero(active):
        # B_i = sum_j r_ji (x) grad_i W_ij V_j with r_ji = x_j - x_i = -(dx, dy)
        gw = np.stack([f[i] * dx[i], f[i] * dy[i]], axis=1)  # grad_i W_ij
        rji = -np.stack([dx[i], dy[i]], axis=1)
        b = np.einsum("ja,jb,j->ab", rji, gw, vol)
        raw = np.einsum("j,ja,j->a", rho - rho[i], gw, vol)
        grad_rho[i] = np.linalg.solve(b, raw)
        inverse_b[i] = np.linalg.inv(b)
        # velocity gradient G_ab = sum_j (u_j - u_i)_a (grad_i W)_c V_j (B^-1)_cb
        raw_u = np.einsum("ja,jc,j->ac", np.stack([u - u[i], v - v[i]], axis=1), gw, vol)
        renormalised_div[i] = np.trace(raw_u @ np.linalg.inv(b))
        bulk[i] = -rho[i] * zeta * renormalised_div[i]
    drho = np.zeros(n)
    du = np.zeros(n)
    dv = np.zeros(n)
    k_visc = 8.0 * params.nu
    for i in np.flatnonzero(fluid):
        gw = np.stack([f[i] * dx[i], f[i] * dy[i]], axis=1)
        rji = -np.stack([dx[i], dy[i]], axis=1)
        r2 = r[i] ** 2
        r2[i] = 1.0  # self pair: its gradient is zero
        div = np.sum(((u - u[i]) * gw[:, 0] + (v - v[i]) * gw[:, 1]) * vol)
        if getattr(params, "continuity_form", "plain") == "renormalised":
            div = renormalised_div[i]
        grad_j = np.where(wall[:, None], grad_rho[i][None, :], grad_rho)
        psi_scalar = 2 * (rho - rho[i]) - np.einsum("ja,ja->j", grad_rho[i] + grad_j, rji)
        psi = psi_scalar[:, None] * rji / r2[:, None]
        diffusion = np.sum(np.einsum("ja,ja->j", psi, gw) * vol)
        drho[i] = -rho[i] * div + params.delta * h * c0 * diffusion
        # bulk-viscous pressure q = -rho zeta div u; a wall neighbour borrows q_i
        q = np.where(wall, bulk[i], bulk)
        # the tensile instability control: p_j - p_i where p_i < 0
        background = getattr(params, "background_pressure", 0.0)
        p_total = p[i] + background
        difference = getattr(params, "pressure_gradient", "sum") != "sum" or (
            getattr(params, "tensile_control", False) and p_total < 0)
        p_own = -p_total if difference else p_total
        pressure = np.sum((p_own + bulk[i] + p + background + q)[:, None] * gw * vol[:, None], axis=0)
        if getattr(params, "pressure_gradient", "sum") == "renormalised":
            pressure = inverse_b[i] @ pressure
        if getattr(params, "viscosity_form", "monaghan") == "morris":
            # Morris: 2 nu sum_j (u_i - u_j) F V_j per component (= K/4 with K = 8 nu)
            weight = f[i] * vol
            viscous = 0.25 * np.array([np.sum((visc_u[i] - visc_u) * weight),
                                       np.sum((visc_v[i] - visc_v) * weight)])
        else:
            pij = ((visc_u - visc_u[i]) * (-dx[i]) + (visc_v - visc_v[i]) * (-dy[i])) / r2
            viscous = np.sum(pij[:, None] * gw * vol[:, None], axis=0)
        acc = -pressure / rho[i] + np.array([gx, gy]) + k_visc * rho0 / rho[i] * viscous
        du[i], dv[i] = acc
    return drho, du, dv, p, rho


def reference_velocity_gradient(particles, params, order):
    """(du/dx, du/dy, dv/dx, dv/dy) of every non-FROZEN particle, no walls: order 1 the
    renormalised gradient ``L_i sum_j (u_j - u_i) grad_i W_ij V_j``; order 2 and 3 the
    weighted least-squares fit of ``u_j - u_i`` by the Taylor polynomial of that degree
    without its constant (weights ``W_ij V_j``, ``r = x_j - x_i``) solved by numpy's lstsq,
    each degree taking the next lower one's value where its moment matrix has a reciprocal
    condition number below ``GRADIENT_MIN_RCOND[degree]``."""
    from hybrid.sph.model import GRADIENT_MIN_RCOND

    active = particles.kind != ParticleKind.FROZEN
    x, y = particles.x[active], particles.y[active]
    u, v = particles.u[active], particles.v[active]
    vol = particles.m[active] / particles.rho[active]
    dx, dy, r = pair_geometry(x, y, params.box)
    w, f = kernel_arrays(r, params.h, params.kernel_id, params.radius)
    grad = np.zeros((len(x), 4))
    for i in range(len(x)):
        rx, ry = -dx[i], -dy[i]  # x_j - x_i
        du, dv = u - u[i], v - v[i]
        b = -np.array([[np.sum(f[i] * vol * dx[i] * dx[i]), np.sum(f[i] * vol * dx[i] * dy[i])],
                       [np.sum(f[i] * vol * dx[i] * dy[i]), np.sum(f[i] * vol * dy[i] * dy[i])]])
        g = np.array([[np.sum(du * f[i] * vol * dx[i]), np.sum(du * f[i] * vol * dy[i])],
                      [np.sum(dv * f[i] * vol * dx[i]), np.sum(dv * f[i] * vol * dy[i])]])
        grad[i] = (g @ np.linalg.inv(b).T).ravel()
        near = (w[i] > 0) & (np.arange(len(x)) != i)
        sx, sy = rx[near] / params.h, ry[near] / params.h
        columns = [sx, sy, sx ** 2 / 2, sx * sy, sy ** 2 / 2]
        weight = w[i][near] * vol[near]
        sqrt_w = np.sqrt(weight)[:, None]
        for degree in range(2, order + 1):
            if degree == 3:
                columns += [sx ** 3 / 6, sx ** 2 * sy / 2, sx * sy ** 2 / 2, sy ** 3 / 6]
            basis = np.stack(columns, axis=1)
            moments = basis.T @ (weight[:, None] * basis)
            if 1.0 / np.linalg.cond(moments, 1) < GRADIENT_MIN_RCOND[degree]:
                continue
            fit_u = np.linalg.lstsq(sqrt_w * basis, sqrt_w[:, 0] * du[near], rcond=None)[0]
            fit_v = np.linalg.lstsq(sqrt_w * basis, sqrt_w[:, 0] * dv[near], rcond=None)[0]
            grad[i] = np.array([fit_u[0], fit_u[1], fit_v[0], fit_v[1]]) / params.h
    return grad
