"""The projection step of one block (the scheme in :mod:`hybrid.fv.layout`): explicit terms,
implicit viscous predictor, pressure Poisson solve and correction, and the hand-over of the
new time level."""
from __future__ import annotations

import numpy as np

from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block_runtime import (BlockRuntime, apply_reflections, boundary_arrays, divergence,
                                     wall_values)
from hybrid.fv.external import correct_fluxes
from hybrid.fv.solid import force_solid
from hybrid.timing import StageTimers


def _largest_face(rt: BlockRuntime, comp: str, t: float) -> tuple[float, int]:
    """The largest |comp| over the block's solved and wall faces and the wall offsets
    (half of one: a wall face's value is the mean of the two sides), with the flat index
    of the face that holds it (-1 when a wall offset does)."""
    fs = rt.topo.faces[comp]
    vals = getattr(rt, comp).ravel()
    largest, where = 0.0, -1
    for flat in (fs.unknown_flat, fs.wall_flat):
        if flat.size:
            k = int(np.abs(vals[flat]).argmax())
            if abs(vals[flat[k]]) > largest:
                largest, where = float(abs(vals[flat[k]])), int(flat[k])
    _, offsets = wall_values(rt, comp, t)
    if offsets.size and float(np.abs(offsets).max()) / 2.0 > largest:
        largest, where = float(np.abs(offsets).max()) / 2.0, -1
    return largest, where


def max_speeds(runtime: list[BlockRuntime], t: float) -> list[float]:
    """Per block, max(|u|) / dx + max(|v|) / dy over solved and wall faces: the two maxima
    may sit far apart (:func:`fastest_faces` says where)."""
    rates = []
    for rt in runtime:
        umax, _ = _largest_face(rt, "u", t)
        vmax, _ = _largest_face(rt, "v", t)
        rates.append(umax / rt.block.dx + vmax / rt.block.dy)
    return rates


def fastest_faces(runtime: list[BlockRuntime], t: float) -> list[tuple[str, str, float, float, float]]:
    """Per block and component, (block, "u" or "v", largest |value|, x, y) of the face that
    sets :func:`max_speeds` (x, y NaN where a wall offset does): where a short CFL step
    comes from."""
    found = []
    for rt in runtime:
        for comp in ("u", "v"):
            value, where = _largest_face(rt, comp, t)
            x = y = float("nan")
            if where >= 0:
                xs, ys = rt.block.coordinates(comp)
                row, col = np.unravel_index(where, getattr(rt, comp).shape)
                x, y = float(xs[col]), float(ys[row])
            found.append((rt.block.name, comp, value, x, y))
    return found


AMPLIFICATION_SAMPLES = 64
"""Wavenumbers in (0, pi] at which :func:`ab2_amplification` evaluates the modes."""


def ab2_amplification(cfl: float, viscous_number: float) -> float:
    """Largest amplification per step of the AB2 / Crank-Nicolson step on the modes
    ``exp(i theta x / dx)`` of the linearised, constant-coefficient problem:
    ``g^2 (1 + a/2) - g (1 - a/2 + 3z/2) + z/2 = 0`` with the centred convection's
    ``z = -i cfl sin(theta)`` and the five-point diffusion's ``a = 4 r sin^2(theta / 2)``,
    ``r = nu dt / dx^2``. Above 1 the step amplifies some mode (AB2 alone does so for any
    CFL > 0: ``|g| ~ 1 + (cfl sin theta)^4 / 4``) and only the corrector keeps it bounded."""
    theta = np.linspace(0.0, np.pi, AMPLIFICATION_SAMPLES + 1)[1:]
    z = -1j * cfl * np.sin(theta)
    a = 4.0 * viscous_number * np.sin(0.5 * theta) ** 2
    lead, middle, last = 1.0 + 0.5 * a, -(1.0 - 0.5 * a + 1.5 * z), 0.5 * z
    root = np.sqrt(middle * middle - 4.0 * lead * last)
    g = np.maximum(np.abs(-middle + root), np.abs(-middle - root)) / (2.0 * lead)
    return float(g.max())


def project_initial(rt: BlockRuntime, t: float) -> None:
    """Make the block's current velocity discretely divergence-free (fringe fluxes first)."""
    ub, vb = boundary_arrays(rt, t, use_current_fringe=True)
    correct_fluxes(rt, ub, vb)
    topo = rt.topo
    for comp, arr, bnd in (("u", rt.u, ub), ("v", rt.v, vb)):
        fs = topo.faces[comp]
        unknown = arr.ravel()[fs.unknown_flat].copy()
        arr[...] = bnd
        arr.ravel()[fs.unknown_flat] = unknown
        apply_reflections(rt, comp, arr, t)
    div = divergence(rt, rt.u, rt.v)
    phi = rt.poisson.solve(-div)
    for comp, arr in (("u", rt.u), ("v", rt.v)):
        fs = topo.faces[comp]
        arr.ravel()[fs.unknown_flat] -= rt.grad[comp] @ phi
        apply_reflections(rt, comp, arr, t)


BACKFLOW_COEFFICIENT = 0.5
"""``beta`` of the backflow damping on an outflow side: 1/2 takes out the kinetic energy
that an inflow through the side would bring in."""


def _distance_to_side(rt: BlockRuntime, comp: str, side: str) -> np.ndarray:
    """The distance of each unknown face of ``comp`` from the line of the block's ``side``."""
    blk = rt.block
    x, y = blk.mesh(comp)
    position, line = ((x, blk.x0 if side == "left" else blk.x1) if side in ("left", "right")
                      else (y, blk.y0 if side == "bottom" else blk.y1))
    return np.abs(position.ravel()[rt.topo.faces[comp].unknown_flat] - line)


def backflow_faces(rt: BlockRuntime) -> dict[str, list[tuple[np.ndarray, float, float]]]:
    """Per velocity component, for each outflow side it is normal to: the indices (among
    the component's unknowns) of the faces on the side, the outward normal's sign and the
    spacing normal to the side. Built once and kept on the runtime; a component with no
    outflow side has no entry."""
    if rt.backflow is None:
        blk = rt.block
        rt.backflow = {}
        for side, comp, sign in (("left", "u", -1.0), ("right", "u", 1.0), ("bottom", "v", -1.0), ("top", "v", 1.0)):
            if blk.bc[side].kind != "outflow":
                continue
            spacing = blk.dx if comp == "u" else blk.dy
            on_side = np.flatnonzero(_distance_to_side(rt, comp, side) < 1e-9 * spacing)
            if on_side.size:
                rt.backflow.setdefault(comp, []).append((on_side, sign, spacing))
    return rt.backflow


def backflow_damping(rt: BlockRuntime, comp: str, values: np.ndarray) -> np.ndarray:
    """The rate ``-beta max(-u.n, 0) u / dn`` of the unknown faces of ``comp`` (zero where the
    flow leaves): a do-nothing side lets a vortex crossing it draw flow back in, with the
    kinetic energy it carries, and that energy grows without bound (the backflow
    instability; Bazilevs, Gohean, Hughes, Moser and Zhang 2009, whose boundary traction
    ``beta rho min(u.n, 0) u`` this is, on the normal velocity at the side's faces)."""
    rate = np.zeros_like(values)
    for faces, sign, spacing in backflow_faces(rt).get(comp, ()):
        normal = sign * values[faces]
        rate[faces] = -BACKFLOW_COEFFICIENT * np.maximum(-normal, 0.0) * values[faces] / spacing
    return rate


def sponge_faces(rt: BlockRuntime) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Per velocity component, for each outflow side with a sponge whose tangential
    component it is: the indices (among the component's unknowns) of the faces within
    ``sponge_length`` of the side and their rates ``sponge_rate (1 - d / sponge_length)^2``.
    Built once and kept on the runtime."""
    if rt.sponge is None:
        blk = rt.block
        rt.sponge = {}
        for side, comp in (("left", "v"), ("right", "v"), ("bottom", "u"), ("top", "u")):
            bc = blk.bc[side]
            if bc.kind != "outflow" or bc.sponge_length == 0.0:
                continue
            distance = _distance_to_side(rt, comp, side)
            inside = np.flatnonzero(distance < bc.sponge_length)
            if inside.size:
                rates = bc.sponge_rate * (1.0 - distance[inside] / bc.sponge_length) ** 2
                rt.sponge.setdefault(comp, []).append((inside, rates))
    return rt.sponge


def sponge_damping(rt: BlockRuntime, comp: str, values: np.ndarray, dt: float) -> np.ndarray:
    """The change over a step ``dt`` of the unknown faces of ``comp`` in the outflow
    sponges, ``(exp(-sigma dt) - 1) u_t``: the damping ``du_t/dt = -sigma(d) u_t`` integrated
    exactly, so that no step reverses it. Why: a vortex street reaching a do-nothing side
    carries its cross-flow through it, with face speeds of two to three times the inflow's
    that set the block's CFL step far from where the flow matters; damping the tangential
    velocity before the side leaves a flow along its normal, and leaves a flow that already
    is one (a developed channel flow) alone. The rate rises smoothly from the sponge's
    inner edge, as the fringe regions of Nordstrom, Nordin and Henningson (1999) do, so
    that the sponge itself reflects little."""
    change = np.zeros_like(values)
    for faces, rates in sponge_faces(rt).get(comp, ()):
        change[faces] += np.expm1(-rates * dt) * values[faces]
    return change


def convection(rt: BlockRuntime, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The centred convection of the velocity (u, v) at the u and v faces of the block."""
    blk = rt.block
    conv_u = np.empty_like(u)
    conv_v = np.empty_like(v)
    sk.convection_u(u, v, blk.dx, blk.dy, conv_u)
    sk.convection_v(u, v, blk.dx, blk.dy, conv_v)
    return conv_u, conv_v


def explicit_terms(rt: BlockRuntime, dt: float, dt_old: float | None, nu: float, rho0: float,
                   gravity: tuple[float, float]) -> None:
    """Right-hand side of the predictor that does not depend on the t^{n+1} boundary."""
    blk = rt.block
    c = 0.5 * nu * dt
    conv_u, conv_v = convection(rt, rt.u, rt.v)
    lap_u = np.empty_like(rt.u)
    lap_v = np.empty_like(rt.v)
    sk.laplacian(rt.u, blk.dx, blk.dy, lap_u)
    sk.laplacian(rt.v, blk.dx, blk.dy, lap_v)
    p_active = rt.p.ravel()[rt.topo.cells.active_flat]
    rt.conv = {}
    scale = 0.0
    for comp, arr, conv, lap, g in (("u", rt.u, conv_u, lap_u, gravity[0]),
                                    ("v", rt.v, conv_v, lap_v, gravity[1])):
        fs = rt.topo.faces[comp]
        n_conv = conv.ravel()[fs.unknown_flat]
        rt.conv[comp] = n_conv
        if rt.conv_old is not None and dt_old:
            ratio = dt / dt_old
            n_star = (1.0 + 0.5 * ratio) * n_conv - 0.5 * ratio * rt.conv_old[comp]
        else:
            n_star = n_conv
        rt.convection_used[comp] = n_star
        grad_p = (rt.grad[comp] @ p_active + rt.grad_offset[comp]) / rho0
        if grad_p.size:
            scale = max(scale, dt * (abs(g) + float(np.abs(grad_p).max())))
        current = arr.ravel()[fs.unknown_flat]
        rt.explicit[comp] = current + dt * (g - n_star - grad_p) + c * lap.ravel()[fs.unknown_flat]
        if comp in backflow_faces(rt):
            rt.explicit[comp] += dt * backflow_damping(rt, comp, current)
        if comp in sponge_faces(rt):
            rt.explicit[comp] += sponge_damping(rt, comp, current, dt)
        rt.helmholtz[comp].set_coefficient(c)
    rt.explicit_scale = scale


def correct_convection(rt: BlockRuntime, dt: float) -> None:
    """Replace the predictor's Adams-Bashforth convection by the trapezoidal mean of the
    convection at t^n and at the predicted t^{n+1} level (``rt.u_new``, ``rt.v_new``):
    the AB2 predictor and trapezoidal corrector (PECE) of :mod:`hybrid.fv.layout`."""
    for comp, conv in zip(("u", "v"), convection(rt, rt.u_new, rt.v_new)):
        predicted = conv.ravel()[rt.topo.faces[comp].unknown_flat]
        trapezoidal = 0.5 * (rt.conv[comp] + predicted)
        rt.explicit[comp] += dt * (rt.convection_used[comp] - trapezoidal)
        rt.convection_used[comp] = trapezoidal
    rt.fringe = {}


def start_iterates(runtime: list[BlockRuntime]) -> None:
    """First guesses of the new level (velocity extrapolated in time) and empty fringes."""
    for rt in runtime:
        if rt.u_old is not None:
            rt.u_new = 2.0 * rt.u - rt.u_old
            rt.v_new = 2.0 * rt.v - rt.v_old
        else:
            rt.u_new = rt.u.copy()
            rt.v_new = rt.v.copy()
        rt.p_new = rt.p.copy()
        rt.phi_new = rt.phi.copy()
        rt.fringe = {}


def solve_block(rt: BlockRuntime, dt: float, t_new: float, nu: float, rho0: float, stats: dict,
                timers: StageTimers) -> None:
    """Predictor, pressure Poisson and correction of one block with its current fringe."""
    blk = rt.block
    topo = rt.topo
    c = 0.5 * nu * dt
    with timers.stage("predictor"):
        ub, vb = boundary_arrays(rt, t_new)
        correct_fluxes(rt, ub, vb)
        stars = {}
        for comp, bnd, work in (("u", ub, rt.u_new), ("v", vb, rt.v_new)):
            fs = topo.faces[comp]
            _, offsets = wall_values(rt, comp, t_new)
            boundary_only = bnd.copy()
            apply_reflections(rt, comp, boundary_only, t_new, offsets)
            lap = np.zeros_like(bnd)
            sk.laplacian(boundary_only, blk.dx, blk.dy, lap)
            rhs = rt.explicit[comp] + c * lap.ravel()[fs.unknown_flat]
            solver = rt.helmholtz[comp]
            unknown = solver.solve(rhs, work.ravel()[fs.unknown_flat])
            stats["helmholtz_iterations"] += solver.last_iterations
            stats["helmholtz_residual"] = max(stats["helmholtz_residual"], solver.last_residual)
            full = bnd
            full.ravel()[fs.unknown_flat] = unknown
            apply_reflections(rt, comp, full, t_new, offsets)
            stars[comp] = (full, offsets)
        if rt.solid is not None:
            force_solid(rt, stars, dt, rho0, t_new)
    u_star, v_star = stars["u"][0], stars["v"][0]
    with timers.stage("poisson"):
        div = divergence(rt, u_star, v_star)
        speed = max(float(np.abs(u_star).max()), float(np.abs(v_star).max()), rt.explicit_scale)
        phi = rt.poisson.solve(-div / dt, rt.phi_new, scale=speed / (min(blk.dx, blk.dy) * dt))
        stats["poisson_iterations"] += rt.poisson.last_iterations
        stats["poisson_residual"] = max(stats["poisson_residual"], rt.poisson.last_residual)
    with timers.stage("correction"):
        for comp, (full, offsets) in stars.items():
            fs = topo.faces[comp]
            full.ravel()[fs.unknown_flat] -= dt * (rt.grad[comp] @ phi)
            apply_reflections(rt, comp, full, t_new, offsets)
        rt.u_new, rt.v_new = u_star, v_star
        rt.phi_new = phi
        p_new = rt.p.copy()
        p_new.ravel()[topo.cells.active_flat] += rho0 * (phi - 0.5 * nu * div)
        rt.p_new = p_new


def advance_levels(runtime: list[BlockRuntime]) -> None:
    """The new level becomes the current one; the integer-level pressure is extrapolated
    from the two half levels, ``p^{n+1} = 3/2 p^{n+1/2} - 1/2 p^{n-1/2}``."""
    for rt in runtime:
        rt.u_old, rt.v_old = rt.u, rt.v
        rt.u, rt.v = rt.u_new, rt.v_new
        rt.p_old, rt.p = rt.p, rt.p_new
        rt.p_level_old = rt.p_level
        rt.p_level = 1.5 * rt.p - 0.5 * rt.p_old
        rt.conv_old = rt.conv
        rt.phi = rt.phi_new
        rt.external_old = rt.external_new
        rt.u_new = rt.v_new = rt.p_new = rt.phi_new = None


def flux_stats(runtime: list[BlockRuntime]) -> dict[str, float]:
    """Largest net boundary flux of any block before and after the fringe flux correction,
    and largest net flux into an enclosed external hole before and after it."""
    return {
        "hole_flux_before_correction": max(rt.hole_flux_before for rt in runtime),
        "hole_flux_after_correction": max(rt.hole_flux_after for rt in runtime),
        "flux_before_correction": max(rt.flux_before for rt in runtime),
        "flux_after_correction": max(rt.flux_after for rt in runtime),
        "flux_relative_after_correction": max(
            rt.flux_after / rt.flux_scale if rt.flux_scale > 0 else 0.0 for rt in runtime),
    }
