"""A layout of overlapping finite-volume blocks: the incompressible projection solver.

Time step (Brown, Cortez & Minion, J. Comput. Phys. 168 (2001), pressure-increment form),
per block, with ``c = nu dt / 2``::

    (I - c L) u* = u^n + dt [ -(AB2 convection) - G p^{n-1/2} / rho0 + g ] + c L u^n
    u* = u_b^{n+1} on boundary and fringe faces (fringe fluxes corrected first)
    -D G phi = -D u* / dt            (homogeneous Neumann, singular, compatible)
    u^{n+1} = u* - dt G phi
    p^{n+1/2} = p^{n-1/2} + rho0 (phi - nu/2 D u*)

AB2 with centred convection is unstable on the imaginary axis (a mode of convective CFL
``s`` grows by about ``s^4 / 4`` per step, left only to the viscosity to damp). Where the
step would amplify a mode of its linearised problem
(:func:`~hybrid.fv.stepping.ab2_amplification` of the step's CFL and ``nu dt / dx^2``
above 1: a long step at a high cell Reynolds number, as the coupling's steps lengthened
up to ``CFL_LIMIT``), ``convection="auto"`` re-solves the step once with the trapezoidal
mean ``(N(u^n) + N(u^{n+1}_p)) / 2`` of the convection at t^n and at the predicted level
(AB2 predictor, trapezoidal corrector: second order, stable up to CFL 1.28 on the
imaginary axis; docs/decisions.md, "The FV's convection corrector").

The pressure is the total pressure (hydrostatic part included when ``gravity`` is on).
It lives at half steps; :meth:`FVLayout.sample` and the outputs use its second-order
extrapolation to the integer time levels.

Pressure level: a single block keeps the mean of its initial pressure (the increments
have zero mean); in a chimera layout each finer block follows its coarser donors and the
whole layout keeps the area mean over the cells counted once (a hole does not conserve
the mean of one block); a block with an external fringe follows the external source. A
block with an :class:`~hybrid.fv.boundary.Outflow` side has its level set there (its
Poisson problem is regular: Dirichlet on the outflow, the increment phi is zero on it),
and the layout then keeps no gauge of its own.

Chimera: the fringe values of each block at t^{n+1} are interpolated from donor blocks;
the blocks are solved in turn (coarsest first, Gauss-Seidel) until no fringe value
changes by more than ``schwarz_tol`` (relative to the largest speed). External fringes
take their values from any :class:`~hybrid.protocol.ExternalSolution` at
t^{n+1}.

:class:`FVLayout` composes the pieces: :mod:`~hybrid.fv.block_runtime` (one block's
operators, state and boundary fills), :mod:`~hybrid.fv.stepping` (the projection step of a
block), :mod:`~hybrid.fv.chimera` (donor exchange, Schwarz iteration, pressure levels),
:mod:`~hybrid.fv.external` (external fringes, flux correction), :mod:`~hybrid.fv.sampling`
and :mod:`~hybrid.fv.diagnostics`.
"""
from __future__ import annotations

import logging
import math
from typing import Any, Callable, Sequence

import numpy as np

from hybrid.protocol import ExternalSolution, FieldSample, GridOutput, ParticleOutput, Watched
from hybrid.fv.block import FVBlock
from hybrid.fv.block_runtime import BlockRuntime, assemble_block, fill_boundaries
from hybrid.fv.chimera import ChimeraCoupling
from hybrid.fv.diagnostics import (composite_mean, counted_cells, divergence_watch, flow_diagnostics,
                                   output_grids, side_flux)
from hybrid.fv.external import ExternalFringes, region_mask
from hybrid.fv.kinds import FACE_EXTERNAL
from hybrid.fv.sampling import EXTRAPOLATION_STEPS, extrapolation_horizon, sample_blocks, time_weight
from hybrid.fv.solid import SOLID_SAMPLES, solid_fractions
from hybrid.fv.solvers import AMG_METHODS
from hybrid.fv.stencils import INTERPOLATIONS
from hybrid.fv.stepping import (ab2_amplification, advance_levels, correct_convection, explicit_terms,
                                fastest_faces, flux_stats, max_speeds, project_initial, solve_block, start_iterates)
from hybrid.fv.topology import BlockTopology, build_topologies
from hybrid.timing import StageTimers

__all__ = ["CFL_LIMIT", "CONVECTION_SCHEMES", "EXTRAPOLATION_STEPS", "FVLayout"]

logger = logging.getLogger(__name__)

CFL_LIMIT = 1.0
"""Largest convective CFL number ``dt max(|u|/dx + |v|/dy)`` a step accepts."""

CONVECTION_SCHEMES = ("auto", "adams-bashforth", "predictor-corrector")
"""``adams-bashforth``: AB2 alone; ``predictor-corrector``: AB2 then the trapezoidal
corrector at every step; ``auto``: the corrector on the steps that AB2 alone would let amplify a mode."""

VelocityField = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
ScalarField = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    value = float(value)
    ok = math.isfinite(value) and (value >= 0.0 if allow_zero else value > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} = {value} must be finite and {bound}")
    return value


class FVLayout:
    """Overlapping Cartesian blocks advanced together (a single block is a layout of one).

    Implements :class:`~hybrid.protocol.Model` and
    :class:`~hybrid.protocol.ExternalSolution`.

    Parameters
    ----------
    blocks: the blocks (finer blocks take precedence where they overlap).
    nu: kinematic viscosity (> 0).
    rho0: density (> 0); pressure is ``rho0`` times the kinematic pressure.
    gravity: body acceleration (gx, gy).
    cfl: convective CFL number of :meth:`stable_dt`, in (0, CFL_LIMIT].
    poisson_tol, helmholtz_tol: relative residual tolerances of the linear solves.
    schwarz_tol: relative change of the fringe values that ends the chimera iteration.
    overlap_cells, overlap_fraction: a finer block's fringe sides are kept out of the hole
        it cuts in a coarser block by the larger of ``overlap_cells`` coarse cells and
        ``overlap_fraction`` times the finer block's shorter side. The overlapping Schwarz
        iteration contracts at a rate ~ 1 - C overlap / block size, which amplifies the
        O(h^2) interpolation error by ~ 1 / (1 - rate): an overlap of a fixed number of
        cells gives first order only; a fixed fraction keeps the layout second order.
    interpolation: donor stencils of the chimera fringes, ``biquadratic`` (3 x 3
        Lagrange, error O(h^3), the default) or ``bilinear`` (2 x 2, error O(h^2)). The
        bilinear error at the coarse spacing exceeds the scheme's own discretisation error
        and then dominates the whole layout (measured in ``validation/fv_chimera.py``).
        Sampling by :meth:`sample` is always bilinear.
    amg: ``ruge_stuben`` or ``smoothed_aggregation``.
    poisson_method: ``auto`` (a direct factorisation for blocks of at most
        :data:`~hybrid.fv.solvers.DIRECT_MAX_UNKNOWNS` cells, AMG-preconditioned CG above),
        ``amg`` or ``direct``.
    max_dt: cap of :meth:`stable_dt` (used when the flow is at rest); None for none.
    convection: one of :data:`CONVECTION_SCHEMES`, the convection's time integration.
    """

    def __init__(self, blocks: Sequence[FVBlock] | FVBlock, nu: float, rho0: float = 1.0,
                 gravity: tuple[float, float] = (0.0, 0.0), cfl: float = 0.5,
                 poisson_tol: float = 1e-8, helmholtz_tol: float = 1e-10,
                 poisson_max_iterations: int = 100, helmholtz_max_iterations: int = 1000,
                 schwarz_tol: float = 1e-7, max_schwarz_iterations: int = 50,
                 overlap_cells: float = 2.0, overlap_fraction: float = 0.25,
                 interpolation: str = "biquadratic", amg: str = "ruge_stuben",
                 max_dt: float | None = None, poisson_method: str = "auto",
                 convection: str = "auto") -> None:
        if isinstance(blocks, FVBlock):
            blocks = [blocks]
        blocks = list(blocks)
        if not blocks or not all(isinstance(b, FVBlock) for b in blocks):
            raise ValueError(f"blocks = {blocks!r} must be a non-empty list of FVBlock")
        names = [b.name for b in blocks]
        if len(set(names)) != len(names):
            raise ValueError(f"block names {names} must be unique")
        self.nu = _check_positive("nu", nu)
        self.rho0 = _check_positive("rho0", rho0)
        gravity = tuple(float(g) for g in gravity)
        if len(gravity) != 2 or not all(math.isfinite(g) for g in gravity):
            raise ValueError(f"gravity = {gravity} must be two finite numbers")
        self.gravity = gravity
        cfl = float(cfl)
        if not (math.isfinite(cfl) and 0.0 < cfl <= CFL_LIMIT):
            raise ValueError(f"cfl = {cfl} must be in (0, {CFL_LIMIT}]")
        self.cfl = cfl
        for label, tol in (("poisson_tol", poisson_tol), ("helmholtz_tol", helmholtz_tol),
                           ("schwarz_tol", schwarz_tol)):
            if not (math.isfinite(tol) and 0.0 < tol < 1.0):
                raise ValueError(f"{label} = {tol} must be in (0, 1)")
        for label, count in (("poisson_max_iterations", poisson_max_iterations),
                             ("helmholtz_max_iterations", helmholtz_max_iterations),
                             ("max_schwarz_iterations", max_schwarz_iterations)):
            if int(count) != count or count < 1:
                raise ValueError(f"{label} = {count} must be an integer >= 1")
        if amg not in AMG_METHODS:
            raise ValueError(f"amg = {amg!r} must be one of {AMG_METHODS}")
        if poisson_method not in ("auto", "amg", "direct"):
            raise ValueError(f"poisson_method = {poisson_method!r} must be one of "
                             "('auto', 'amg', 'direct')")
        self.poisson_method = poisson_method
        if convection not in CONVECTION_SCHEMES:
            raise ValueError(f"convection = {convection!r} must be one of {CONVECTION_SCHEMES}")
        self.convection = convection
        overlap_cells = float(overlap_cells)
        if not (math.isfinite(overlap_cells) and overlap_cells >= 1.0):
            raise ValueError(f"overlap_cells = {overlap_cells} must be >= 1")
        overlap_fraction = float(overlap_fraction)
        if not (math.isfinite(overlap_fraction) and 0.0 <= overlap_fraction < 0.5):
            raise ValueError(f"overlap_fraction = {overlap_fraction} must be in [0, 0.5)")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation = {interpolation!r} must be one of {INTERPOLATIONS}")
        if max_dt is not None:
            max_dt = _check_positive("max_dt", max_dt)
        self.blocks = blocks
        self.poisson_tol = float(poisson_tol)
        self.helmholtz_tol = float(helmholtz_tol)
        self.poisson_max_iterations = int(poisson_max_iterations)
        self.helmholtz_max_iterations = int(helmholtz_max_iterations)
        self.schwarz_tol = float(schwarz_tol)
        self.max_schwarz_iterations = int(max_schwarz_iterations)
        self.overlap_cells = overlap_cells
        self.overlap_fraction = overlap_fraction
        self.interpolation = interpolation
        self.amg = amg
        self.max_dt = max_dt
        self.time = 0.0
        self.step_count = 0
        self.time_old: float | None = None
        self.dt_old: float | None = None
        self.timers = StageTimers()
        self.poisson_setups = 0
        self.last_stats: dict[str, float] = {}
        self._external = ExternalFringes()
        self._runtime: list[BlockRuntime] | None = None
        self._chimera: ChimeraCoupling | None = None
        self._initialised = False
        self._pressure_gauge = 0.0

    # -- set-up ---------------------------------------------------------------------------
    def _block_index(self, block: int | str) -> int:
        if isinstance(block, str):
            names = [b.name for b in self.blocks]
            if block not in names:
                raise ValueError(f"block {block!r} is not one of {names}")
            return names.index(block)
        if int(block) != block or not 0 <= block < len(self.blocks):
            raise ValueError(f"block_index = {block} must be in [0, {len(self.blocks) - 1}]")
        return int(block)

    def set_external_fringe(self, block: int | str, region: Any, source: ExternalSolution,
                            follow_level: bool = True) -> None:
        """Make a set of cells of a block an external fringe fed by ``source``.

        ``region`` is ``"sides"`` (the ghost cells of every ``fringe`` side), a boolean
        mask over the block's cells (shape ``(ny, nx)``) or over its extended cells with
        the ghost layer (``(ny + 2, nx + 2)``), or a callable ``(x, y) -> bool`` of cell
        centres. Each step the faces of these cells take u and v (and the cells p) from
        ``source.sample(x, y, t^{n+1})``. With ``follow_level`` the pressure level of the
        block follows the source (a source with an absolute pressure: a free surface);
        without, the layout keeps its own gauge and the source's level is left to follow
        the FV (see docs/decisions.md, "Who owns the pressure level of an SPH-FV layout").
        Changing fringes rebuilds the layout's operators.
        """
        k = self._block_index(block)
        blk = self.blocks[k]
        if not isinstance(source, ExternalSolution):
            raise ValueError(f"block {blk.name!r}: source {source!r} has no sample(x, y, t) method")
        self._external.add(k, region_mask(blk, region), source, follow_level)
        if self._runtime is not None:
            previous = self._runtime, self._chimera
            try:
                self._rebuild()
            except ValueError:
                self._external.remove_last(k)
                self._runtime, self._chimera = previous
                raise

    def build(self) -> None:
        """Classify cells, find donors, assemble operators, build the AMG hierarchies."""
        if self._runtime is not None:
            return
        masks = {k: m for k in range(len(self.blocks)) if (m := self._external.mask(k)) is not None}
        topologies = build_topologies(self.blocks, masks, self.overlap_cells, self.overlap_fraction,
                                      self.interpolation,
                                      {k for k in masks if self._external.follow_level(k)})
        runtime = []
        for topo in topologies:
            rt = assemble_block(topo, self.poisson_method, self.amg, self.poisson_tol,
                                self.poisson_max_iterations, self.helmholtz_tol,
                                self.helmholtz_max_iterations)
            self.poisson_setups += 1
            self._external.assign_sources(len(runtime), rt)
            runtime.append(rt)
        self._runtime = runtime
        self._chimera = ChimeraCoupling(runtime, self.schwarz_tol, self.max_schwarz_iterations)
        logger.info("fv layout built: %s", ", ".join(
            f"{rt.block.name}: {rt.topo.cells.n_active} active cells, "
            f"{rt.topo.faces['u'].fringe_flat.size + rt.topo.faces['v'].fringe_flat.size} fringe faces, "
            f"{rt.topo.faces['u'].external_flat.size + rt.topo.faces['v'].external_flat.size} external faces"
            for rt in runtime))

    def _rebuild(self) -> None:
        """New topology after a fringe change; u, v, p carry over, the history restarts."""
        old = self._runtime
        self._runtime = None
        self.build()
        if old is not None and self._initialised:
            for rt_old, rt in zip(old, self._runtime):
                rt.u[...] = rt_old.u
                rt.v[...] = rt_old.v
                rt.p[...] = rt_old.p
            self.time_old = None
            self.dt_old = None
            self._external.sample(self._runtime, self.time, store_as="old")
            self._fill_all_boundaries(self.time)
            for rt in self._runtime:
                project_initial(rt, self.time)
                rt.p_level = rt.p.copy()
            self._pressure_gauge = composite_mean(self._runtime, "p")

    # -- initial state --------------------------------------------------------------------
    def set_initial(self, velocity: VelocityField | None = None, pressure: ScalarField | None = None,
                    time: float = 0.0, project: bool = True) -> None:
        """Set u, v from ``velocity(x, y) -> (u, v)`` and p from ``pressure(x, y)``.

        The pressure is taken as p^{-1/2}. With ``project`` the velocity is made
        discretely divergence-free (fringe fluxes corrected first).
        """
        self.build()
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"time = {time} must be finite")
        self.time = time
        self.step_count = 0
        self.time_old = None
        self.dt_old = None
        for rt in self._runtime:
            blk = rt.block
            rt.u[...] = 0.0
            rt.v[...] = 0.0
            rt.p[...] = 0.0
            if velocity is not None:
                xu, yu = blk.mesh("u")
                xv, yv = blk.mesh("v")
                rt.u[...] = np.broadcast_to(velocity(xu, yu)[0], rt.u.shape)
                rt.v[...] = np.broadcast_to(velocity(xv, yv)[1], rt.v.shape)
            if pressure is not None:
                xp, yp = blk.mesh("p")
                rt.p[...] = np.broadcast_to(pressure(xp, yp), rt.p.shape)
            rt.u_old = rt.v_old = rt.p_old = rt.p_level_old = None
            rt.conv_old = None
            rt.phi = np.zeros(rt.topo.cells.n_active)
        self._external.sample(self._runtime, self.time, store_as="old")
        self._fill_all_boundaries(self.time, exchange=velocity is None)
        if project:
            for rt in self._runtime:
                project_initial(rt, self.time)
        for rt in self._runtime:
            rt.p_level = rt.p.copy()
        self._pressure_gauge = composite_mean(self._runtime, "p")
        self._initialised = True

    def _fill_all_boundaries(self, t: float, exchange: bool = True) -> None:
        """Boundary, fringe and ghost values of the current arrays at time t."""
        for rt in self._runtime:
            fill_boundaries(rt, t)
        if exchange:
            self._chimera.exchange(t)

    # -- time stepping --------------------------------------------------------------------
    def stable_dt(self, cfl: float | None = None) -> float:
        """dt at the convective CFL number ``cfl`` (default the layout's; at most
        ``CFL_LIMIT``), capped by ``max_dt``."""
        self._require_initialised()
        cfl = self.cfl if cfl is None else float(cfl)
        if not (math.isfinite(cfl) and 0.0 < cfl <= CFL_LIMIT):
            raise ValueError(f"cfl = {cfl} must be in (0, {CFL_LIMIT}]")
        rate = max(max_speeds(self._runtime, self.time))
        if rate > 0.0:
            dt = cfl / rate
        else:
            h = min(min(b.dx, b.dy) for b in self.blocks)
            dt = cfl * h * h / self.nu
        if self.max_dt is not None:
            dt = min(dt, self.max_dt)
        return dt

    def fastest_faces(self) -> list[tuple[str, str, float, float, float]]:
        """(block, component, largest |value|, x, y) per block and velocity component: the
        faces that set :meth:`stable_dt` (:func:`~hybrid.fv.stepping.fastest_faces`)."""
        self._require_initialised()
        return fastest_faces(self._runtime, self.time)

    def _require_initialised(self) -> None:
        if not self._initialised:
            raise RuntimeError("FVLayout.set_initial must be called before stepping or sampling")

    def add_solid(self, inside: Callable[[np.ndarray, np.ndarray], np.ndarray],
                  samples: int = SOLID_SAMPLES) -> None:
        """A solid body where ``inside(x, y)`` is True, held at rest by direct forcing on
        the faces' solid fractions (:mod:`hybrid.fv.solid`); one block only, after
        :meth:`set_initial`. Its force: :meth:`solid_force`."""
        self._require_initialised()
        if len(self._runtime) != 1:
            raise ValueError(f"add_solid: the layout has {len(self._runtime)} blocks; a solid body "
                             "is supported on a single block")
        self._runtime[0].solid = solid_fractions(self._runtime[0], inside, samples)

    def solid_force(self) -> tuple[float, float]:
        """The fluid's force on the solid body over the last step (zero without one)."""
        self._require_initialised()
        return self._runtime[0].solid_force

    def step(self, dt: float) -> None:
        """Advance every block by dt (one projection step, Schwarz-iterated over the overlap)."""
        self._require_initialised()
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} must be finite and > 0")
        amplification = 0.0
        for rt, rate in zip(self._runtime, max_speeds(self._runtime, self.time)):
            if dt * rate > CFL_LIMIT * (1.0 + 1e-12):
                raise ValueError(f"dt = {dt:.6g} gives CFL {dt * rate:.4g} in block {rt.block.name!r}, "
                                 f"above the limit {CFL_LIMIT}; use dt <= {CFL_LIMIT / rate:.6g}")
            if self.convection == "auto":
                viscous_number = self.nu * dt / max(rt.block.dx, rt.block.dy) ** 2
                amplification = max(amplification, ab2_amplification(dt * rate, viscous_number))
        corrected = (self.convection == "predictor-corrector"
                     or (self.convection == "auto" and amplification > 1.0 + 1e-12))
        t_new = self.time + dt
        with self.timers.stage("external"):
            if self.step_count == 0 or not all(rt.external_old for rt in self._runtime):
                self._external.sample(self._runtime, self.time, store_as="old")
            self._external.sample(self._runtime, t_new, store_as="new")
        with self.timers.stage("predictor"):
            for rt in self._runtime:
                explicit_terms(rt, dt, self.dt_old, self.nu, self.rho0, self.gravity)
        start_iterates(self._runtime)
        stats = {"poisson_iterations": 0, "helmholtz_iterations": 0, "schwarz_iterations": 0,
                 "poisson_residual": 0.0, "helmholtz_residual": 0.0}
        def solve(rt: BlockRuntime) -> None:
            solve_block(rt, dt, t_new, self.nu, self.rho0, stats, self.timers)

        self._chimera.iterate(solve, stats, self.timers)
        if corrected:
            with self.timers.stage("predictor"):
                for rt in self._runtime:
                    correct_convection(rt, dt)
            self._chimera.iterate(solve, stats, self.timers)
        stats["convection_corrected"] = float(corrected)
        with self.timers.stage("exchange"):
            self._chimera.settle_pressure(self._pressure_gauge)
        advance_levels(self._runtime)
        stats.update(flux_stats(self._runtime))
        self.last_stats = stats
        self.time_old = self.time
        self.time = t_new
        self.dt_old = dt
        self.step_count += 1
        logger.debug("fv step %d t=%.6g dt=%.3g: poisson %d it (res %.2e), helmholtz %d it, "
                     "schwarz %d it (change %.2e)", self.step_count, self.time, dt,
                     stats["poisson_iterations"], stats["poisson_residual"],
                     stats["helmholtz_iterations"], stats["schwarz_iterations"], stats["schwarz_change"])

    # -- sampling (ExternalSolution) ------------------------------------------------------
    def sample(self, x: np.ndarray, y: np.ndarray, t: float,
               pressure_time: float | None = None, step_pressure: bool = False,
               order: int = 1) -> FieldSample:
        """p, u, v at points by bilinear (``order`` 1) or biquadratic (``order`` 2, where the
        block owns the 3 x 3 stencil; bilinear elsewhere) interpolation, linear in time
        between steps. The bilinear value of a curved field is off by ``t (1 - t) h^2 f''
        / 2``, a bias of one sign on a concave profile; the biquadratic one is exact on
        quadratics (see docs/decisions.md, "The ghosts read the FV field by biquadratic
        interpolation where flow crosses").

        Each value comes from the finest block whose own solution covers the bilinear
        stencil; points covered only through fringe values use them (with the weights of
        entries that hold no value, next to block corners, renormalised away). ``t`` may lie
        between the previous and the current time, or ahead of the current time by up to
        ``EXTRAPOLATION_STEPS`` times the longer of the last step and ``max_dt`` (linear
        extrapolation); before the first step the current state is returned.
        ``pressure_time`` (default ``t``) is the time of the pressure, within the same range.
        ``step_pressure``: instead the pressure of the step that ended at the current time
        (it lives at the half step and is what accelerated the field over that step; by
        default it is extrapolated to the integer time levels), not interpolated in time.
        """
        self._require_initialised()
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast_shapes(x.shape, y.shape)
        x = np.broadcast_to(x, shape).ravel()
        y = np.broadcast_to(y, shape).ravel()
        t = float(t)
        if order not in (1, 2):
            raise ValueError(f"order={order!r} must be 1 (bilinear) or 2 (biquadratic)")
        velocity_theta = self._time_weight(t)
        pressure_theta = velocity_theta if pressure_time is None else self._time_weight(float(pressure_time))
        return sample_blocks(self._runtime, self._chimera.finest_first, x, y, shape,
                             velocity_theta, pressure_theta, step_pressure, order)

    def _time_weight(self, t: float) -> float:
        return time_weight(t, self.time, self.time_old, self.max_dt)

    def external_face_points(self) -> tuple[np.ndarray, np.ndarray]:
        """x, y of every face between a computed cell and an external one (the rim of the
        external fringes, where the external solution's flux enters), all blocks together."""
        self._require_initialised()
        xs, ys = [np.zeros(0)], [np.zeros(0)]
        for rt in self._runtime:
            bnd = rt.topo.boundary
            for comp, name in ((0, "u"), (1, "v")):
                fs = rt.topo.faces[name]
                flat = bnd.flat[bnd.component == comp]
                flat = flat[fs.kind.ravel()[flat] == FACE_EXTERNAL]
                xs.append(fs.x.ravel()[flat])
                ys.append(fs.y.ravel()[flat])
        return np.concatenate(xs), np.concatenate(ys)

    def extrapolation_horizon(self) -> float:
        """The latest time :meth:`sample` accepts (``EXTRAPOLATION_STEPS`` times the longer of
        the last step and ``max_dt`` ahead; any time before the first step)."""
        return extrapolation_horizon(self.time, self.time_old, self.max_dt)

    # -- diagnostics and output -----------------------------------------------------------
    def diagnostics(self) -> dict[str, float]:
        """Kinetic energy, enstrophy, max |div u|, fringe fluxes, solver statistics and
        (with outflow sides) the volume flux out through them, ``outflow_flux``.

        Energy and enstrophy are MAC-consistent (see
        :func:`~hybrid.fv.diagnostics.flow_diagnostics`).
        """
        self._require_initialised()
        out = flow_diagnostics(self._runtime, self.rho0)
        outflows = [(rt, side) for rt in self._runtime for side, bc in rt.block.bc.items()
                    if bc.kind == "outflow"]
        if outflows:
            out["outflow_flux"] = sum(side_flux(rt, side) for rt, side in outflows)
        out["time"] = self.time
        out.update({k: float(v) for k, v in self.last_stats.items()})
        return out

    def watch(self) -> dict[str, Watched]:
        """What an incompressible solver can lose: its relative divergence
        (:func:`~hybrid.fv.diagnostics.divergence_watch`)."""
        self._require_initialised()
        return {"relative_divergence": divergence_watch(self._runtime)}

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array needed to restart bit for bit."""
        self._require_initialised()
        out: dict[str, np.ndarray] = {}
        for rt in self._runtime:
            out.update(rt.state_arrays())
        out["layout.pressure_gauge"] = np.array([self._pressure_gauge])
        # (has previous time, previous time, has previous dt, previous dt): no NaN markers,
        # so the runner's non-finite check can read every state array
        out["layout.clock"] = np.array([
            0.0 if self.time_old is None else 1.0, self.time_old or 0.0,
            0.0 if self.dt_old is None else 1.0, self.dt_old or 0.0,
        ])
        return out

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        """Restore what :meth:`state_arrays` gave."""
        self.build()
        for rt in self._runtime:
            rt.load_state(arrays)
        clock = np.asarray(arrays.get("layout.clock", [0.0, 0.0, 0.0, 0.0]), dtype=float)
        self.time_old = float(clock[1]) if clock[0] else None
        self.dt_old = float(clock[3]) if clock[2] else None
        self.time = float(time)
        self.step_count = int(step_count)
        gauge = arrays.get("layout.pressure_gauge")
        self._pressure_gauge = (float(np.asarray(gauge).ravel()[0]) if gauge is not None
                                else composite_mean(self._runtime, "p"))
        self._initialised = True

    def parameters(self) -> dict[str, Any]:
        """The full, JSON-serialisable parameters of the layout."""
        return {
            "model": "FVLayout",
            "nu": self.nu,
            "rho0": self.rho0,
            "gravity": list(self.gravity),
            "cfl": self.cfl,
            "cfl_limit": CFL_LIMIT,
            "poisson_tol": self.poisson_tol,
            "helmholtz_tol": self.helmholtz_tol,
            "poisson_max_iterations": self.poisson_max_iterations,
            "helmholtz_max_iterations": self.helmholtz_max_iterations,
            "schwarz_tol": self.schwarz_tol,
            "max_schwarz_iterations": self.max_schwarz_iterations,
            "overlap_cells": self.overlap_cells,
            "overlap_fraction": self.overlap_fraction,
            "interpolation": self.interpolation,
            "amg": self.amg,
            "poisson_method": self.poisson_method,
            "convection": self.convection,
            "max_dt": self.max_dt,
            "blocks": [b.describe() for b in self.blocks],
            "external_fringes": self._external.describe(self.blocks),
        }

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        """One grid per block: u, v, p, vorticity, divergence and cell status at centres."""
        self._require_initialised()
        return output_grids(self._runtime)

    # -- conveniences ---------------------------------------------------------------------
    def runtime(self, block: int | str) -> BlockRuntime:
        """Operators and arrays of one block (for tests and validation scripts)."""
        self.build()
        return self._runtime[self._block_index(block)]

    def topology(self, block: int | str) -> BlockTopology:
        return self.runtime(block).topo

    def side_flux(self, block: int | str, side: str) -> float:
        """Outward volume flux (per unit depth) through one side of a block."""
        self._require_initialised()
        return side_flux(self.runtime(block), side)

    def counted_cells(self, block: int | str) -> np.ndarray:
        """(ny, nx) mask of the block's cells that count for integrals over the layout:
        active and not covered by a finer block, so each point of space is counted once."""
        return counted_cells(self._runtime, self.runtime(block))[1:-1, 1:-1].copy()
