"""The weakly compressible delta-SPH model (method.md section 1) behind the ``Model`` protocol.

One step is classical RK4. Each of the four right-hand-side evaluations:

1. state equation ``p = c0^2 (rho - rho0)`` for FLUID particles;
2. the ``prepare_stage(model, t)`` hook of every registered boundary (sets ghosts);
3. cell list rebuilt at the stage positions (FROZEN particles left out);
4. dummy wall values extrapolated from the fluid (only if there are wall particles);
5. renormalisation pass: L_i and the renormalised density gradient G_i (only if delta > 0);
6. continuity + momentum pass.

Then, once per step: particle shifting (if switched on) and the ``end_step(model)`` hooks.

Time step: ``dt = min(cfl h / (c0 + U_max), 0.125 h^2 / nu, 0.25 sqrt(h / a_max))``.

Largest stable CFL (acoustic, ``c0 dt / h``): RK4's stability interval on the imaginary
axis is 2.83, so the acoustic modes of the kernel reach about ``c0 k_max h ~ 1.1``.
:data:`CFL_MAX_STABLE` = 2.5 is the largest value accepted; :data:`CFL_DEFAULT` = 1.5 (see
docs/decisions.md, "Largest stable CFL 2.5, default 1.5").

Particle shifting (delta-plus form of Sun et al. 2017): after the step every FLUID
particle moves by ``dr_i = -C U dt h sum_j [1 + R (W_ij/W(dx))^4] grad_i W_ij V_j``
(``C`` = ``shift_coefficient``, ``U`` = ``velocity_scale``, ``R`` = ``shift_tensile_r``;
Sun's ``CFL Ma (2h)^2`` is ``C = 4`` here), clipped to ``shift_max_fraction dx``; with
``shift_correction`` its velocity and density are re-interpolated to first order
(``f += grad f . dr``, exact for linear fields). With ``free_surface`` the normal component
of dr is removed within a kernel radius of the free surface (particles whose smallest
eigenvalue of ``L_i^-1`` is below ``surface_threshold``; the normal is the smoothed normal
of those particles) and isolated particles (below ``splash_threshold``) are not moved.

Density diffusion at a free surface. With ``free_surface`` the delta term of each pair is
weighted by ``w_i w_j`` (``delta_surface_taper = (low, high)``: ``w`` goes from 0 at
``lambda_i = low`` to 1 at ``high``, ``lambda_i`` the smallest eigenvalue of ``L_i^-1``;
``None`` switches the taper off). In the truncated kernel support the term no longer
vanishes on the wave's curved density field and damps a standing gravity wave at first
order in h; the weight is symmetric, so mass is conserved (see docs/decisions.md, "Density
diffusion tapered at a free surface").

Why ``C = 3``: weak shifting leaves a lattice-breakup transient that dissipates energy; at
``C`` >= 5 the shift outruns its own stability (particles zig-zag) and, through the velocity
correction, feeds energy into the flow (see docs/decisions.md, "Particle shifting
coefficient C = 3"). Shifting does not conserve momentum exactly (the correction is an
interpolation).
"""
from __future__ import annotations

import logging
import math
from typing import Any, Mapping

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput, Watched
from hybrid.sph import force_kernels as fk
from hybrid.sph import gradient_kernels as gk
from hybrid.sph import rhs_kernels as rk
from hybrid.sph import shifting_kernels as sk
from hybrid.sph import update_kernels as uk
from hybrid.sph.forces import BodySelector, check_bodies, force_diagnostics, group_forces
from hybrid.sph.kernels import get_kernel, kernel_value
from hybrid.sph.neighbours import CellList
from hybrid.sph import parameters as sph_parameters
from hybrid.sph.parameters import (  # noqa: F401 (some names re-exported)
    CFL_DEFAULT,
    CFL_MAX_STABLE,
    GRADIENT_MIN_RCOND,
    MACH_FACTOR,
    VORTICITY_ORDERS,
    SPHParameters,
    _require,
)
from hybrid.sph.particles import ALL_FIELDS, ParticleKind, Particles
from hybrid.timing import StageTimers

logger = logging.getLogger(__name__)

DENSITY_VARIATION_BOUND = 5.0 / MACH_FACTOR**2
"""Largest ``|rho / rho0 - 1|`` the instability check lets a run reach
(:meth:`SPHModel.watch`). The sound speed is chosen for a Mach number of at most
``1 / MACH_FACTOR`` (``c0 >= 10 U``, and ``10 sqrt(g H)`` under gravity), for which the density
varies by about ``Ma^2 = 1 / MACH_FACTOR^2``; five times that leaves room for a flow's peaks
and its hydrostatic compression, and a run past it no longer is the weakly compressible
flow c0 was chosen for. See docs/decisions.md, "Weakly compressible watch"."""



class _Work:
    """Work arrays of the model, grown when the particle count grows."""

    STATE = ("x0", "y0", "u0", "v0", "rho0", "acc_x", "acc_y", "acc_u", "acc_v", "acc_rho",
             "du", "dv", "drho")
    SORTED = ("u_s", "v_s", "rho_s", "p_s", "m_s", "vol_s", "visc_u_s", "visc_v_s",
              "drho_s", "du_s", "dv_s")

    def __init__(self) -> None:
        self.capacity = 0

    def ensure(self, n: int) -> None:
        if n <= self.capacity:
            return
        capacity = int(n * 1.25) + 16
        for name in self.STATE + self.SORTED:
            setattr(self, name, np.zeros(capacity))
        self.kind_s = np.zeros(capacity, np.int8)
        self.free_slip_s = np.zeros(capacity, np.int8)
        self.l_s = np.zeros((capacity, 3))
        self.grad_rho_s = np.zeros((capacity, 2))
        self.moment_s = np.ones(capacity)
        self.lambda_s = np.ones(capacity)
        self.bulk_s = np.zeros(capacity)
        self.div_s = np.zeros(capacity)
        self.capacity = capacity

    def nbytes(self) -> int:
        return sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray))


class SPHModel:
    """A 2-D delta-SPH domain: particles, parameters, RK4 stepping, boundary hooks, and
    the forces on named wall ``bodies`` (``{name: region(x, y) -> bool}``).

    ``particles`` is used in place (positions, velocities and densities evolve in it).
    Boundary objects registered with :meth:`add_boundary` may define
    ``prepare_stage(model, t)`` (before every right-hand side, after the stage positions
    are set: overwrite p, u, v, rho of the ghosts they own) and ``end_step(model)``
    (after every complete step: change kinds, add or remove particles). Particle
    indices are not stable across steps (the storage is reordered by cell).
    """

    def __init__(self, particles: Particles, params: SPHParameters, time: float = 0.0,
                 bodies: Mapping[str, BodySelector] | None = None) -> None:
        if not isinstance(params, SPHParameters):
            raise ValueError(f"params must be SPHParameters, got {type(params).__name__}")
        self.bodies = check_bodies(bodies)
        """Named wall bodies, each ``region(x, y) -> bool`` over wall positions: their
        forces are in :meth:`diagnostics` (see :meth:`wall_forces`)."""
        self.particles = particles
        self.params = params
        self.time = float(time)
        self.step_count = 0
        self.timers = StageTimers()
        self.boundaries: list[Any] = []
        self._kernel = get_kernel(params.kernel)
        self._cells = CellList(params.radius, params.box, params.stencil)
        self._work = _Work()
        self._last_max_acceleration: float | None = None
        self._validate_particles()
        if params.box.periodic_x or params.box.periodic_y:
            params.box.wrap(particles.x, particles.y)

    # -- set-up --------------------------------------------------------------------------
    def _validate_particles(self) -> None:
        pa = self.particles
        _require(isinstance(pa, Particles), "particles must be a hybrid.sph.particles.Particles")
        _require(pa.count(ParticleKind.FLUID) > 0, f"particles: no FLUID particle among n={pa.n}")
        for name in ("x", "y", "u", "v", "rho", "p", "m"):
            values = getattr(pa, name)
            _require(bool(np.all(np.isfinite(values))), f"particles.{name} has non-finite values")
        active = pa.kind != ParticleKind.FROZEN
        _require(bool(np.all(pa.rho[active] > 0)), "particles.rho must be > 0 for active particles")
        _require(bool(np.all(pa.m[active] > 0)), "particles.m must be > 0 for active particles")
        kinds = set(np.unique(pa.kind).tolist())
        _require(kinds <= {int(k) for k in ParticleKind}, f"particles.kind has unknown values {kinds}")

    def add_boundary(self, boundary: Any) -> None:
        """Register an object with ``prepare_stage(model, t)`` and/or ``end_step(model)``."""
        if not (hasattr(boundary, "prepare_stage") or hasattr(boundary, "end_step")):
            raise ValueError("boundary must define prepare_stage(model, t) or end_step(model)")
        self.boundaries.append(boundary)

    # -- right-hand side ---------------------------------------------------------------------
    def _active_mask(self) -> np.ndarray:
        return (self.particles.kind != ParticleKind.FROZEN).astype(np.int8)

    def _build_sorted(self) -> int:
        """Cell list at the current positions and the sorted copies of the fields."""
        pa = self.particles
        work = self._work
        work.ensure(pa.n)
        with self.timers.stage("neighbours"):
            self._cells.rebuild(pa.x, pa.y, self._active_mask())
            cells = self._cells
            uk.gather_state(cells.order, cells.n_sorted, pa.u, pa.v, pa.rho, pa.p, pa.m, pa.kind,
                            pa.free_slip, work.u_s, work.v_s, work.rho_s, work.p_s, work.m_s,
                            work.vol_s, work.kind_s, work.free_slip_s)
        return cells.n_sorted

    def _segments(self) -> tuple:
        """The neighbourhood the pair kernels take: cell of each sorted particle, the
        cell's neighbour ranges and their image shifts."""
        cells = self._cells
        return (cells.cell_sorted, cells.seg_start, cells.seg_end, cells.seg_shift_x, cells.seg_shift_y)

    def _extrapolate_walls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Dummy wall values; returns the velocity arrays the viscous term sees."""
        work = self._work
        if not self._has_walls:
            return work.u_s, work.v_s
        p = self.params
        cells = self._cells
        with self.timers.stage("walls"):
            rk.wall_extrapolation(cells.x_sorted, cells.y_sorted, work.u_s, work.v_s, work.rho_s,
                                  work.p_s, work.kind_s, work.free_slip_s, self._segments(), count,
                                  p.h, p.kernel_id, p.radius, p.gravity[0], p.gravity[1], p.rho0,
                                  p.c0, work.visc_u_s, work.visc_v_s)
            uk.wall_volumes(work.kind_s, work.m_s, p.rho0, count, work.vol_s)
            uk.scatter_wall_state(cells.order, count, work.kind_s, work.rho_s, work.p_s,
                                  self.particles.rho, self.particles.p)
        return work.visc_u_s, work.visc_v_s

    def evaluate_rhs(self, t: float) -> None:
        """drho/dt, du/dt, dv/dt of every particle at the current state into the work arrays."""
        pa = self.particles
        p = self.params
        work = self._work
        work.ensure(pa.n)
        with self.timers.stage("state_equation"):
            uk.equation_of_state(pa.kind, pa.rho, pa.p, p.c0, p.rho0)
        if self.boundaries:
            with self.timers.stage("boundaries"):
                for boundary in self.boundaries:
                    prepare = getattr(boundary, "prepare_stage", None)
                    if prepare is not None:
                        prepare(self, t)
        count = self._build_sorted()
        cells = self._cells
        visc_u, visc_v = self._extrapolate_walls(count)
        normalise = p.viscosity_normalisation and p.nu > 0
        moment = work.moment_s if normalise else _EMPTY
        taper = p.delta_surface_taper if (p.free_surface and p.delta > 0) else None
        lambda_s = work.lambda_s[:count] if taper is not None else _EMPTY
        bulk = work.bulk_s[:count] if p.bulk_viscosity > 0 else _EMPTY
        divergence = work.div_s[:count] if p.continuity_form == "renormalised" else _EMPTY
        renormalised_pressure = p.pressure_gradient == "renormalised"
        if (p.delta > 0 or normalise or p.bulk_viscosity > 0 or divergence.shape[0] > 0
                or renormalised_pressure):
            with self.timers.stage("renormalisation"):
                # a wall's sums are read only through its moment (rhs_pass)
                rk.renormalisation_pass(cells.x_sorted, cells.y_sorted, work.u_s, work.v_s,
                                        work.rho_s, work.vol_s, work.kind_s, not normalise,
                                        self._segments(), count, p.h,
                                        p.kernel_id, p.radius, p.delta > 0, work.l_s,
                                        work.grad_rho_s, lambda_s, moment, p.bulk_viscosity, bulk,
                                        divergence)
        self._rhs_arrays = (visc_u, visc_v, moment, bulk)
        with self.timers.stage("rhs"):
            rk.rhs_pass(cells.x_sorted, cells.y_sorted, work.u_s, work.v_s, visc_u, visc_v,
                        work.rho_s, work.p_s, work.vol_s, work.grad_rho_s, moment, bulk,
                        work.kind_s,
                        self._segments(), count, p.h, p.kernel_id, p.radius, p.rho0,
                        p.delta * p.h * p.c0, lambda_s, *(taper or (0.0, 1.0)), p.viscosity_k,
                        p.viscosity_form == "morris", p.gravity[0], p.gravity[1],
                        work.drho_s, work.du_s, work.dv_s, divergence, p.difference_below,
                        p.background_pressure, work.l_s[:count] if renormalised_pressure else _EMPTY_L)
            n = pa.n
            if count < n:
                # FROZEN particles are outside the sort: no derivative
                work.drho[:n] = 0.0
                work.du[:n] = 0.0
                work.dv[:n] = 0.0
            uk.scatter_derivatives(cells.order, count, work.drho_s, work.du_s, work.dv_s,
                                   work.drho, work.du, work.dv)

    @property
    def _has_walls(self) -> bool:
        return bool(np.any(self.particles.kind == ParticleKind.WALL))

    # -- time stepping -----------------------------------------------------------------------
    def _fluid_max_speed(self) -> float:
        pa = self.particles
        fluid = pa.kind == ParticleKind.FLUID
        if not np.any(fluid):
            return 0.0
        return float(np.sqrt(np.max(pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))

    def _fluid_max_acceleration(self) -> float:
        pa = self.particles
        work = self._work
        n = pa.n
        fluid = pa.kind == ParticleKind.FLUID
        if not np.any(fluid):
            return 0.0
        return float(np.sqrt(np.max(work.du[:n][fluid] ** 2 + work.dv[:n][fluid] ** 2)))

    def stable_dt(self) -> float:
        """The fixed dt if set, else the limits of the module docstring at the current state."""
        p = self.params
        if p.fixed_dt is not None:
            return p.fixed_dt
        if self._last_max_acceleration is None:
            self.evaluate_rhs(self.time)
            self._last_max_acceleration = self._fluid_max_acceleration()
        return p.dt_limit(self._fluid_max_speed(), self._last_max_acceleration)

    def _sort_storage(self) -> None:
        """Reorder the particle storage by cell for memory locality."""
        pa = self.particles
        with self.timers.stage("sort"):
            self._cells.rebuild(pa.x, pa.y, self._active_mask())
            pa.permute(self._cells.order[: pa.n].copy())

    def step(self, dt: float) -> None:
        """Advance by dt with classical RK4, then shift particles and call end_step hooks."""
        p = self.params
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt} must be a finite number > 0")
        cfl_max = sph_parameters.CFL_MAX_STABLE  # read at call time: a study may lift it
        hard_limit = p.dt_limit(self._fluid_max_speed(), 0.0, cfl_max)
        if dt > hard_limit * (1 + 1e-9):
            raise ValueError(f"dt={dt} exceeds the stability limit {hard_limit:.6g} "
                             f"(cfl={cfl_max}, viscous limit)")
        pa = self.particles
        if self.step_count % p.sort_interval == 0:
            self._sort_storage()
        n = pa.n
        work = self._work
        work.ensure(n)
        box = p.box
        wrap = (box.periodic_x, box.x_min if box.periodic_x else 0.0, box.length_x,
                box.periodic_y, box.y_min if box.periodic_y else 0.0, box.length_y)
        x0, y0, u0, v0, rho0 = (work.x0[:n], work.y0[:n], work.u0[:n], work.v0[:n], work.rho0[:n])
        with self.timers.stage("update"):
            uk.copy_state(pa.x, pa.y, pa.u, pa.v, pa.rho, x0, y0, u0, v0, rho0)
        t0 = self.time
        stages = ((0.0, 1.0, 0.5), (0.5, 2.0, 0.5), (0.5, 2.0, 1.0), (1.0, 1.0, 1.0 / 6.0))
        for index, (c_time, weight, coefficient) in enumerate(stages):
            self.evaluate_rhs(t0 + c_time * dt)
            if index == 0:
                self._last_max_acceleration = self._fluid_max_acceleration()
            with self.timers.stage("update"):
                uk.rk4_stage(pa.kind, x0, y0, u0, v0, rho0, pa.x, pa.y, pa.u, pa.v, pa.rho,
                             work.du[:n], work.dv[:n], work.drho[:n], work.acc_x[:n],
                             work.acc_y[:n], work.acc_u[:n], work.acc_v[:n], work.acc_rho[:n],
                             weight, index == 0, index == 3, coefficient * dt, *wrap)
        with self.timers.stage("update"):
            uk.equation_of_state(pa.kind, pa.rho, pa.p, p.c0, p.rho0)
        self.time = t0 + dt
        self.step_count += 1
        if p.shifting:
            self.shift_particles(dt)
        if self.boundaries:
            with self.timers.stage("boundaries"):
                for boundary in self.boundaries:
                    end_step = getattr(boundary, "end_step", None)
                    if end_step is not None:
                        end_step(self)

    # -- particle shifting -----------------------------------------------------------------
    def shift_particles(self, dt: float) -> np.ndarray:
        """Apply the delta-plus particle shift for a step of length dt; returns dr (n x 2)."""
        p = self.params
        pa = self.particles
        count = self._build_sorted()
        cells = self._cells
        work = self._work
        with self.timers.stage("shifting"):
            w_dx = kernel_value(p.dx, p.h, p.kernel_id)
            shift_s = np.empty((count, 2))
            normal_s = np.empty((count, 2))
            lambda_s = np.empty(count)
            grad_s = np.empty((count, 6)) if p.shift_correction else np.empty((1, 6))
            visc_u, visc_v = self._extrapolate_walls(count)
            sk.shifting_pass(cells.x_sorted, cells.y_sorted, visc_u, visc_v, work.rho_s,
                             work.vol_s, work.kind_s, self._segments(), count, p.h, p.kernel_id,
                             p.radius, w_dx, p.shift_tensile_r, p.shift_correction,
                             shift_s, normal_s, lambda_s, grad_s)
            if p.free_surface:
                near_s = np.empty(count, np.int8)
                surface_normal_s = np.empty((count, 2))
                with self.timers.stage("free_surface"):
                    sk.near_surface_pass(cells.x_sorted, cells.y_sorted, lambda_s, normal_s,
                                         work.kind_s, self._segments(), count, p.h, p.kernel_id,
                                         p.radius, p.surface_threshold, near_s, surface_normal_s)
            else:
                near_s, surface_normal_s = self._shift_constraints(cells.order[:count])
            scale = -p.shift_coefficient * p.velocity_scale * dt * p.h
            box = p.box
            dr_s = np.empty((count, 2))
            uk.apply_shift(cells.order, count, work.kind_s, shift_s, normal_s, lambda_s, near_s,
                           surface_normal_s, grad_s, scale, p.shift_max_fraction * p.dx, p.free_surface,
                           p.surface_threshold, p.splash_threshold, p.shift_correction, near_s.size > 1,
                           pa.x, pa.y, pa.u, pa.v, pa.rho,
                           box.periodic_x, box.x_min if box.periodic_x else 0.0, box.length_x,
                           box.periodic_y, box.y_min if box.periodic_y else 0.0, box.length_y,
                           dr_s)
            uk.equation_of_state(pa.kind, pa.rho, pa.p, p.c0, p.rho0)
            dr = np.zeros((pa.n, 2))
            dr[cells.order[:count]] = dr_s
        return dr

    def _shift_constraints(self, order: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sorted (near flag, normal) of the particles whose shift a boundary keeps tangential
        (its ``shift_normals(model)``, e.g. the interface bands'); length-1 arrays if none."""
        near, normal = None, None
        for boundary in self.boundaries:
            hook = getattr(boundary, "shift_normals", None)
            found = hook(self) if hook is not None else None
            if found is None:
                continue
            if near is None:
                near, normal = found[0].copy(), found[1].copy()
            else:
                fresh = found[0] & ~near
                near |= fresh
                normal[fresh] = found[1][fresh]
        if near is None:
            return np.zeros(1, np.int8), np.zeros((1, 2))
        return near[order].astype(np.int8), np.ascontiguousarray(normal[order])

    # -- diagnostics and output -------------------------------------------------------------
    def velocity_gradient(self, order: int | None = None) -> np.ndarray:
        """Velocity gradient (du/dx, du/dy, dv/dx, dv/dy) of every particle.

        ``order`` 1: the renormalised SPH gradient, exact for linear fields; 2 or 3 (default
        :attr:`SPHParameters.vorticity_order`): the least-squares fit of that polynomial
        degree, exact for such fields, each degree taking the next lower one's value where
        its moment matrix is ill-conditioned (reciprocal condition number below
        ``GRADIENT_MIN_RCOND[degree]``).
        """
        p = self.params
        order = p.vorticity_order if order is None else order
        if order not in VORTICITY_ORDERS:
            raise ValueError(f"order={order!r} must be one of {VORTICITY_ORDERS}")
        pa = self.particles
        uk.equation_of_state(pa.kind, pa.rho, pa.p, p.c0, p.rho0)
        count = self._build_sorted()
        cells = self._cells
        visc_u, visc_v = self._extrapolate_walls(count)
        grad_s = np.empty((count, 4))
        gk.velocity_gradient_pass(cells.x_sorted, cells.y_sorted, visc_u, visc_v, self._work.vol_s,
                                  self._segments(), count, p.h, p.kernel_id, p.radius, grad_s)
        if order > 1:
            gk.velocity_gradient_fit_pass(cells.x_sorted, cells.y_sorted, visc_u, visc_v,
                                          self._work.vol_s, self._segments(), count, p.h,
                                          p.kernel_id, p.radius, order, GRADIENT_MIN_RCOND[2],
                                          GRADIENT_MIN_RCOND[3], grad_s)
        grad = np.zeros((pa.n, 4))
        grad[cells.order[:count]] = grad_s
        return grad

    def wall_particle_forces(self) -> np.ndarray:
        """Force (n x 2) of the fluid on every WALL particle at the current state (zero on
        the others): minus the wall particle's share of the fluid's momentum equation
        (:mod:`hybrid.sph.force_kernels`). Evaluates one right-hand side."""
        return self.wall_particle_force_parts()[0]

    def wall_particle_force_parts(self) -> tuple[np.ndarray, np.ndarray]:
        """The per-particle force of :meth:`wall_particle_forces` and its viscous part (the
        rest is the pressure's), both n x 2, from one right-hand side."""
        p = self.params
        self.evaluate_rhs(self.time)
        count = self._cells.n_sorted
        cells = self._cells
        work = self._work
        visc_u, visc_v, moment, bulk = self._rhs_arrays
        force_s = np.empty((4, count))
        fk.wall_force_pass(cells.x_sorted, cells.y_sorted, visc_u, visc_v, work.rho_s, work.p_s,
                           work.m_s, work.vol_s, moment, bulk, work.kind_s, self._segments(),
                           count, p.h, p.kernel_id, p.radius, p.rho0, p.viscosity_k,
                           p.viscosity_form == "morris", force_s[0], force_s[1], force_s[2], force_s[3])
        parts = np.zeros((self.particles.n, 4))
        parts[cells.order[:count]] = force_s.T
        return parts[:, :2].copy(), parts[:, 2:].copy()

    def wall_forces(self, groups: Mapping[str, Any] | None = None) -> dict[str, tuple[float, float]]:
        """``{name: (Fx, Fy)}``, the force of the fluid on each group of wall particles.

        ``groups`` maps names to a ``region(x, y) -> bool`` or a boolean mask over the
        current particles (only its WALL entries count); None: the model's ``bodies``.
        """
        groups = self.bodies if groups is None else groups
        return group_forces(self.particles, self.wall_particle_forces(), groups)

    def body_force_diagnostics(self) -> dict[str, float]:
        """``force_x_<body>``, ``force_y_<body>`` of every declared body and their viscous
        parts ``viscous_force_x_<body>``, ``viscous_force_y_<body>`` (one right-hand side)."""
        if not self.bodies:
            return {}
        total, viscous = self.wall_particle_force_parts()
        return {**force_diagnostics(group_forces(self.particles, total, self.bodies)),
                **force_diagnostics(group_forces(self.particles, viscous, self.bodies), prefix="viscous_")}

    def vorticity(self, order: int | None = None) -> np.ndarray:
        """omega = dv/dx - du/dy from :meth:`velocity_gradient` of that ``order``."""
        grad = self.velocity_gradient(order)
        return grad[:, 2] - grad[:, 1]

    def diagnostics(self) -> dict[str, float]:
        """Kinetic energy, enstrophy, mass, momentum and max speed of the FLUID particles,
        and the forces on every declared body (:meth:`body_force_diagnostics`)."""
        pa = self.particles
        fluid = pa.kind == ParticleKind.FLUID
        m = pa.m[fluid]
        u = pa.u[fluid]
        v = pa.v[fluid]
        omega = self.vorticity()[fluid]
        volume = m / pa.rho[fluid]
        return {
            "time": self.time,
            "kinetic_energy": float(0.5 * np.sum(m * (u * u + v * v))),
            "enstrophy": float(np.sum(volume * omega * omega)),
            "mass": float(np.sum(m)),
            "momentum_x": float(np.sum(m * u)),
            "momentum_y": float(np.sum(m * v)),
            "max_speed": float(np.sqrt(np.max(u * u + v * v))) if u.size else 0.0,
            "n_fluid": float(np.count_nonzero(fluid)),
            **self.body_force_diagnostics(),
        }

    density_variation_bound: float = DENSITY_VARIATION_BOUND
    """The bound of :meth:`watch` (per model; the module's :data:`DENSITY_VARIATION_BOUND`)."""

    def watch(self) -> dict[str, Watched]:
        """The density of the FLUID particles, ``|rho / rho0 - 1|``, and the pressure the
        ghosts carry from another solution seen as a density, ``|p| / (rho0 c0^2)``: both
        within :attr:`density_variation_bound` (see :data:`DENSITY_VARIATION_BOUND`)."""
        pa = self.particles
        params = self.params
        fluid = np.flatnonzero(pa.kind == ParticleKind.FLUID)
        ghost = np.flatnonzero(pa.kind == ParticleKind.GHOST)
        measured = {
            "density_variation": (fluid, np.abs(pa.rho[fluid] / params.rho0 - 1.0), "fluid",
                                  "|rho/rho0 - 1| of the fluid in the weakly compressible range"),
            "ghost_pressure": (ghost, np.abs(pa.p[ghost]) / (params.rho0 * params.c0 ** 2), "ghost",
                               "|p|/(rho0 c0^2) the ghosts carry in the weakly compressible range"),
        }
        out: dict[str, Watched] = {}
        for name, (index, values, label, reason) in measured.items():
            if index.size == 0:
                continue
            worst = int(np.argmax(np.where(np.isfinite(values), values, np.inf)))
            i = int(index[worst])
            out[name] = Watched(float(values[worst]), None, float(self.density_variation_bound),
                                reason, f"{label} particle {i}", (float(pa.x[i]), float(pa.y[i])))
        return out

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The particle arrays and, as ``boundary<i>.<name>``, the state of every boundary
        hook that keeps one (``state_arrays()`` / ``load_state(arrays)``: interface bands)."""
        arrays = self.particles.arrays()
        for i, boundary in enumerate(self.boundaries):
            if hasattr(boundary, "state_arrays"):
                for key, value in boundary.state_arrays().items():
                    arrays[f"boundary{i}.{key}"] = value
        return arrays

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        missing = set(ALL_FIELDS) - set(arrays)
        if missing:
            raise ValueError(f"load_state: arrays lack fields {sorted(missing)}")
        for i, boundary in enumerate(self.boundaries):
            if hasattr(boundary, "load_state"):
                prefix = f"boundary{i}."
                own = {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)}
                if not own:
                    raise ValueError(f"load_state: arrays lack the state of boundary {i} "
                                     f"({type(boundary).__name__})")
                boundary.load_state(own)
        particles = Particles(capacity=len(arrays["x"]))
        particles.add(**{name: arrays[name] for name in ALL_FIELDS})
        self.particles = particles
        self.time = float(time)
        self.step_count = int(step_count)
        self._last_max_acceleration = None
        self._validate_particles()

    def parameters(self) -> dict[str, Any]:
        return {"model": "sph", **self.params.as_dict()}

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        pa = self.particles
        fields = {name: getattr(pa, name).copy() for name in ("u", "v", "p", "rho", "m")}
        fields["kind"] = pa.kind.astype(np.int32)
        fields["owner"] = pa.owner.astype(np.int32)
        fields["vorticity"] = self.vorticity()
        return {"sph": ParticleOutput(x=pa.x.copy(), y=pa.y.copy(), fields=fields)}

    def memory_bytes(self) -> int:
        """Bytes held by particle storage, work arrays and the cell list."""
        return self.particles.nbytes() + self._work.nbytes() + self._cells.nbytes()


_EMPTY = np.empty(0)
_EMPTY_L = np.empty((0, 3))
