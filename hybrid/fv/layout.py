"""A layout of overlapping finite-volume blocks: the incompressible projection solver.

Time step (Brown, Cortez & Minion, J. Comput. Phys. 168 (2001), pressure-increment form),
per block, with ``c = nu dt / 2``::

    (I - c L) u* = u^n + dt [ -(AB2 convection) - G p^{n-1/2} / rho0 + g ] + c L u^n
    u* = u_b^{n+1} on boundary and fringe faces (fringe fluxes corrected first)
    -D G phi = -D u* / dt            (homogeneous Neumann, singular, compatible)
    u^{n+1} = u* - dt G phi
    p^{n+1/2} = p^{n-1/2} + rho0 (phi - nu/2 D u*)

The pressure is the total pressure (hydrostatic part included when ``gravity`` is on).
It lives at half steps; :meth:`FVLayout.sample` and the outputs use its second-order
extrapolation to the integer time levels.

Pressure level: a single block keeps the mean of its initial pressure (the increments
have zero mean); in a chimera layout each finer block follows its coarser donors and the
whole layout keeps the area mean over the cells counted once (a hole does not conserve
the mean of one block); a block with an external fringe follows the external source.

Chimera: the fringe values of each block at t^{n+1} are interpolated from donor blocks;
the blocks are solved in turn (coarsest first, Gauss-Seidel) until no fringe value
changes by more than ``schwarz_tol`` (relative to the largest speed). External fringes
take their values from any :class:`~hybrid.protocol.ExternalSolution` at
t^{n+1}.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from hybrid.protocol import ExternalSolution, FieldSample, GridOutput, ParticleOutput
from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block import FVBlock
from hybrid.fv.boundary import PrescribedVelocity
from hybrid.fv.operators import gradient_matrix, pressure_matrix, velocity_laplacian
from hybrid.fv.solvers import AMG_METHODS, DIRECT_MAX_UNKNOWNS, HelmholtzSolver, PoissonSolver
from hybrid.fv.topology import (CELL_ACTIVE, CELL_EXTERNAL, CELL_FRINGE, INTERPOLATIONS, SIDE_NAMES,
                                BlockTopology, bilinear_stencil, build_topologies,
                                WEIGHT_EPS, wrap_into_block)
from hybrid.timing import StageTimers

_EMPTY_2D = np.empty((0, 0))

logger = logging.getLogger(__name__)

CFL_LIMIT = 1.0
"""Largest convective CFL number ``dt max(|u|/dx + |v|/dy)`` a step accepts."""

EXTRAPOLATION_STEPS = 1.5
"""How far ahead of its current time the layout may be sampled, in units of the longer of
its last step and ``max_dt``: a coupled SPH domain sub-cycles through the next FV step
against the extrapolated field, and that step may be longer than the last one (a caller
landing on an output time takes a short step, then a full one)."""

VelocityField = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
ScalarField = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class _ExternalFringe:
    mask: np.ndarray  # extended cell mask
    source: ExternalSolution


@dataclass
class _BlockRuntime:
    """Operators, solvers and state of one block."""

    topo: BlockTopology
    lap: dict[str, Any]
    grad: dict[str, Any]
    helmholtz: dict[str, HelmholtzSolver]
    poisson: PoissonSolver
    u: np.ndarray
    v: np.ndarray
    p: np.ndarray
    u_old: np.ndarray | None = None
    v_old: np.ndarray | None = None
    p_old: np.ndarray | None = None
    p_level: np.ndarray | None = None
    p_level_old: np.ndarray | None = None
    conv_old: dict[str, np.ndarray] | None = None
    phi: np.ndarray | None = None
    # working state of the current step
    u_new: np.ndarray | None = None
    v_new: np.ndarray | None = None
    p_new: np.ndarray | None = None
    phi_new: np.ndarray | None = None
    explicit: dict[str, np.ndarray] = field(default_factory=dict)
    conv: dict[str, np.ndarray] = field(default_factory=dict)
    fringe: dict[str, np.ndarray] = field(default_factory=dict)
    external_new: dict[str, np.ndarray] = field(default_factory=dict)
    external_old: dict[str, np.ndarray] = field(default_factory=dict)
    external_source_index: dict[str, np.ndarray] = field(default_factory=dict)
    explicit_scale: float = 0.0
    flux_before: float = 0.0
    flux_after: float = 0.0
    flux_scale: float = 0.0

    @property
    def block(self) -> FVBlock:
        return self.topo.block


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
    """

    def __init__(self, blocks: Sequence[FVBlock] | FVBlock, nu: float, rho0: float = 1.0,
                 gravity: tuple[float, float] = (0.0, 0.0), cfl: float = 0.5,
                 poisson_tol: float = 1e-8, helmholtz_tol: float = 1e-10,
                 poisson_max_iterations: int = 100, helmholtz_max_iterations: int = 1000,
                 schwarz_tol: float = 1e-7, max_schwarz_iterations: int = 50,
                 overlap_cells: float = 2.0, overlap_fraction: float = 0.25,
                 interpolation: str = "biquadratic", amg: str = "ruge_stuben",
                 max_dt: float | None = None, poisson_method: str = "auto") -> None:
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
        self._external: dict[int, list[_ExternalFringe]] = {}
        self._runtime: list[_BlockRuntime] | None = None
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

    def set_external_fringe(self, block: int | str, region: Any, source: ExternalSolution) -> None:
        """Make a set of cells of a block an external fringe fed by ``source``.

        ``region`` is ``"sides"`` (the ghost cells of every ``fringe`` side), a boolean
        mask over the block's cells (shape ``(ny, nx)``) or over its extended cells with
        the ghost layer (``(ny + 2, nx + 2)``), or a callable ``(x, y) -> bool`` of cell
        centres. Each step the faces of these cells take u and v (and the cells p) from
        ``source.sample(x, y, t^{n+1})``; the pressure level of the block follows the
        source. Changing fringes rebuilds the layout's operators.
        """
        k = self._block_index(block)
        blk = self.blocks[k]
        if not isinstance(source, ExternalSolution):
            raise ValueError(f"block {blk.name!r}: source {source!r} has no sample(x, y, t) method")
        ny, nx = blk.ny, blk.nx
        if isinstance(region, str):
            if region != "sides":
                raise ValueError(f"block {blk.name!r}: region {region!r} must be 'sides', a mask or a callable")
            mask = np.zeros((ny + 2, nx + 2), dtype=bool)
            for side, where in (("left", (slice(1, ny + 1), 0)), ("right", (slice(1, ny + 1), nx + 1)),
                                ("bottom", (0, slice(1, nx + 1))), ("top", (ny + 1, slice(1, nx + 1)))):
                if blk.bc[side].kind == "fringe":
                    mask[where] = True
            if not mask.any():
                raise ValueError(f"block {blk.name!r}: region 'sides' but no side is 'fringe'")
        elif callable(region):
            xc, yc = blk.mesh("p")
            mask = np.asarray(region(xc, yc), dtype=bool)
            if mask.shape != xc.shape:
                raise ValueError(f"block {blk.name!r}: region callable returned shape {mask.shape}, "
                                 f"expected {xc.shape}")
        else:
            mask = np.asarray(region, dtype=bool)
            if mask.shape == (ny, nx):
                mask = np.pad(mask, 1, constant_values=False)
            elif mask.shape != (ny + 2, nx + 2):
                raise ValueError(f"block {blk.name!r}: region mask shape {mask.shape} must be "
                                 f"{(ny, nx)} or {(ny + 2, nx + 2)}")
        if not mask.any():
            raise ValueError(f"block {blk.name!r}: external fringe region selects no cell")
        self._external.setdefault(k, []).append(_ExternalFringe(mask, source))
        if self._runtime is not None:
            previous = self._runtime
            try:
                self._rebuild()
            except ValueError:
                self._external[k].pop()
                self._runtime = previous
                raise

    def _external_mask(self, k: int) -> np.ndarray | None:
        entries = self._external.get(k)
        if not entries:
            return None
        mask = entries[0].mask.copy()
        for e in entries[1:]:
            mask |= e.mask
        return mask

    def build(self) -> None:
        """Classify cells, find donors, assemble operators, build the AMG hierarchies."""
        if self._runtime is not None:
            return
        masks = {k: m for k in range(len(self.blocks)) if (m := self._external_mask(k)) is not None}
        topologies = build_topologies(self.blocks, masks, self.overlap_cells, self.overlap_fraction,
                                      self.interpolation)
        runtime = []
        for topo in topologies:
            blk = topo.block
            lap = {c: velocity_laplacian(topo.faces[c], blk.dx, blk.dy) for c in ("u", "v")}
            grad = {"u": gradient_matrix(topo.cells, topo.faces["u"], blk.dx),
                    "v": gradient_matrix(topo.cells, topo.faces["v"], blk.dy)}
            helm = {c: HelmholtzSolver(lap[c], self.helmholtz_tol, self.helmholtz_max_iterations,
                                       name=f"{blk.name}.{c}") for c in ("u", "v")}
            matrix = pressure_matrix(topo.cells, topo.faces, blk.dx, blk.dy)
            direct = self.poisson_method == "direct" or (
                self.poisson_method == "auto" and matrix.shape[0] <= DIRECT_MAX_UNKNOWNS)
            poisson = PoissonSolver(matrix, topo.cells.component, topo.cells.n_components,
                                    self.poisson_tol, self.poisson_max_iterations,
                                    "direct" if direct else self.amg, name=blk.name)
            self.poisson_setups += 1
            rt = _BlockRuntime(topo=topo, lap=lap, grad=grad, helmholtz=helm, poisson=poisson,
                               u=np.zeros(blk.array_shape("u")), v=np.zeros(blk.array_shape("v")),
                               p=np.zeros(blk.array_shape("p")))
            rt.phi = np.zeros(topo.cells.n_active)
            self._assign_external_sources(len(runtime), rt)
            runtime.append(rt)
        self._runtime = runtime
        self._finest_first = sorted(range(len(runtime)), key=lambda k: -runtime[k].topo.priority)
        self._coarsest_first = self._finest_first[::-1]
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
            self._sample_external(self.time, store_as="old")
            self._fill_all_boundaries(self.time)
            for rt in self._runtime:
                self._project_initial(rt)
                rt.p_level = rt.p.copy()
            self._pressure_gauge = self._composite_mean("p")

    def _assign_external_sources(self, k: int, rt: _BlockRuntime) -> None:
        entries = self._external.get(k, [])
        topo = rt.topo
        for name, flat, arr_kind in (("u", topo.faces["u"].external_flat, "u"),
                                     ("v", topo.faces["v"].external_flat, "v"),
                                     ("p", topo.cells.external_flat, "p"),
                                     ("match", topo.cells.match_flat, "p")):
            index = np.zeros(flat.size, dtype=np.int64)
            if name != "match" and flat.size and len(entries) > 1:
                shape = topo.block.array_shape(arr_kind)
                J, I = np.divmod(flat, shape[1])
                for e_index in range(len(entries) - 1, -1, -1):
                    mask = entries[e_index].mask
                    if arr_kind == "u":
                        hit = mask[J, np.clip(I - 1, 0, mask.shape[1] - 1)] | mask[J, np.clip(I, 0, mask.shape[1] - 1)]
                    elif arr_kind == "v":
                        hit = mask[np.clip(J - 1, 0, mask.shape[0] - 1), I] | mask[np.clip(J, 0, mask.shape[0] - 1), I]
                    else:
                        hit = mask[J, I]
                    index[hit] = e_index
            rt.external_source_index[name] = index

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
        self._sample_external(self.time, store_as="old")
        self._fill_all_boundaries(self.time, exchange=velocity is None)
        if project:
            for rt in self._runtime:
                self._project_initial(rt)
        for rt in self._runtime:
            rt.p_level = rt.p.copy()
        self._pressure_gauge = self._composite_mean("p")
        self._initialised = True

    def _project_initial(self, rt: _BlockRuntime) -> None:
        ub, vb = self._boundary_arrays(rt, self.time, use_current_fringe=True)
        self._correct_fluxes(rt, ub, vb)
        topo = rt.topo
        for comp, arr, bnd in (("u", rt.u, ub), ("v", rt.v, vb)):
            fs = topo.faces[comp]
            unknown = arr.ravel()[fs.unknown_flat].copy()
            arr[...] = bnd
            arr.ravel()[fs.unknown_flat] = unknown
            self._apply_reflections(rt, comp, arr, self.time)
        div = self._divergence(rt, rt.u, rt.v)
        phi = rt.poisson.solve(-div)
        for comp, arr in (("u", rt.u), ("v", rt.v)):
            fs = topo.faces[comp]
            arr.ravel()[fs.unknown_flat] -= rt.grad[comp] @ phi
            self._apply_reflections(rt, comp, arr, self.time)

    # -- boundary values ------------------------------------------------------------------
    def _wall_values(self, rt: _BlockRuntime, comp: str, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Normal values on WALL faces and offsets b of REFLECT faces at time t."""
        fs = rt.topo.faces[comp]
        blk = rt.block
        normal = np.zeros(fs.wall_flat.size)
        offset = np.zeros(fs.reflect_dst.size)
        idx = 0 if comp == "u" else 1
        for side in range(4):
            bc = blk.bc[SIDE_NAMES[side]]
            if not isinstance(bc, PrescribedVelocity):
                continue
            sel = fs.wall_side == side
            if sel.any():
                normal[sel] = bc.evaluate(fs.wall_x[sel], fs.wall_y[sel], t)[idx]
            sel = fs.reflect_side == side
            if sel.any():
                offset[sel] = 2.0 * bc.evaluate(fs.reflect_x[sel], fs.reflect_y[sel], t)[idx]
        return normal, offset

    def _apply_reflections(self, rt: _BlockRuntime, comp: str, arr: np.ndarray, t: float,
                           offsets: np.ndarray | None = None) -> None:
        fs = rt.topo.faces[comp]
        flat = arr.ravel()
        if offsets is None:
            offsets = self._wall_values(rt, comp, t)[1]
        flat[fs.reflect_dst] = fs.reflect_a * flat[fs.reflect_src] + offsets
        flat[fs.duplicate_dst] = flat[fs.duplicate_src]

    def _boundary_arrays(self, rt: _BlockRuntime, t: float,
                         use_current_fringe: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Arrays holding only the boundary values at time t (zero at the unknowns)."""
        out = []
        for comp in ("u", "v"):
            fs = rt.topo.faces[comp]
            arr = np.zeros(fs.shape)
            flat = arr.ravel()
            normal, _ = self._wall_values(rt, comp, t)
            flat[fs.wall_flat] = normal
            if use_current_fringe:
                current = (rt.u if comp == "u" else rt.v).ravel()
                flat[fs.fringe_flat] = current[fs.fringe_flat]
                flat[fs.external_flat] = current[fs.external_flat]
            else:
                flat[fs.fringe_flat] = rt.fringe[comp]
                flat[fs.external_flat] = rt.external_new[comp]
            out.append(arr)
        return out[0], out[1]

    def _correct_fluxes(self, rt: _BlockRuntime, ub: np.ndarray, vb: np.ndarray) -> None:
        """Shift the fringe normal velocities so each active region has zero net outflow."""
        bnd = rt.topo.boundary
        if bnd.flat.size == 0:
            rt.flux_before = rt.flux_after = rt.flux_scale = 0.0
            return
        n_regions = rt.topo.cells.n_components
        is_u = bnd.component == 0
        values = np.empty(bnd.flat.size)
        values[is_u] = ub.ravel()[bnd.flat[is_u]]
        values[~is_u] = vb.ravel()[bnd.flat[~is_u]]
        flux = bnd.sign * bnd.area * values
        net = np.bincount(bnd.region, weights=flux, minlength=n_regions)
        adjustable_area = np.bincount(bnd.region, weights=bnd.area * bnd.adjustable, minlength=n_regions)
        rt.flux_before = float(np.abs(net).max())
        rt.flux_scale = float(np.abs(flux).sum())
        shift = np.where(adjustable_area > 0, net / np.where(adjustable_area > 0, adjustable_area, 1.0), 0.0)
        if (adjustable_area == 0).any() and (np.abs(net[adjustable_area == 0]) > 1e-12 * max(rt.flux_scale, 1e-300)).any():
            logger.warning("block %s: net boundary flux %.3e with no fringe face to correct it",
                           rt.block.name, float(np.abs(net[adjustable_area == 0]).max()))
        corrected = values - bnd.adjustable * bnd.sign * shift[bnd.region]
        ub.ravel()[bnd.flat[is_u]] = corrected[is_u]
        vb.ravel()[bnd.flat[~is_u]] = corrected[~is_u]
        flux_after = bnd.sign * bnd.area * corrected
        rt.flux_after = float(np.abs(np.bincount(bnd.region, weights=flux_after, minlength=n_regions)).max())

    def _divergence(self, rt: _BlockRuntime, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        blk = rt.block
        div = np.empty(blk.array_shape("p"))
        sk.divergence(u, v, blk.dx, blk.dy, div)
        return div.ravel()[rt.topo.cells.active_flat]

    def _fill_pressure_ghosts(self, rt: _BlockRuntime, p: np.ndarray,
                              external: np.ndarray | None = None) -> None:
        cells = rt.topo.cells
        flat = p.ravel()
        flat[cells.wall_dst] = cells.wall_c1 * flat[cells.wall_src1] + cells.wall_c2 * flat[cells.wall_src2]
        if external is not None and cells.external_flat.size:
            flat[cells.external_flat] = external
        flat[cells.duplicate_dst] = flat[cells.duplicate_src]

    def _interpolate_from_donors(self, rt: _BlockRuntime, comp: str, arrays: str) -> np.ndarray:
        """Values of a receiver's fringe entries from the donors' ``arrays`` (new or current)."""
        fs_flat = rt.topo.faces[comp].fringe_flat if comp != "p" else rt.topo.cells.fringe_flat
        values = np.zeros(fs_flat.size)
        for group in rt.topo.donors[comp]:
            donor = self._runtime[group.donor]
            src = getattr(donor, {"u": "u", "v": "v", "p": "p"}[comp] + arrays)
            out = np.empty(group.receiver_rows.size)
            sk.gather_weighted(src.ravel(), group.flat, group.weights, out)
            values[group.receiver_rows] = out
        return values

    def _fill_all_boundaries(self, t: float, exchange: bool = True) -> None:
        """Boundary, fringe and ghost values of the current arrays at time t."""
        for rt in self._runtime:
            for comp, arr in (("u", rt.u), ("v", rt.v)):
                fs = rt.topo.faces[comp]
                normal, offsets = self._wall_values(rt, comp, t)
                flat = arr.ravel()
                flat[fs.wall_flat] = normal
                if fs.external_flat.size:
                    flat[fs.external_flat] = rt.external_old[comp]
                self._apply_reflections(rt, comp, arr, t, offsets)
            self._fill_pressure_ghosts(rt, rt.p, rt.external_old.get("p"))
        if exchange:
            for rt in self._runtime:
                for comp, arr in (("u", rt.u), ("v", rt.v), ("p", rt.p)):
                    flat_idx = rt.topo.faces[comp].fringe_flat if comp != "p" else rt.topo.cells.fringe_flat
                    if flat_idx.size:
                        arr.ravel()[flat_idx] = self._interpolate_from_donors(rt, comp, "")
                for comp, arr in (("u", rt.u), ("v", rt.v)):
                    self._apply_reflections(rt, comp, arr, t)
                self._fill_pressure_ghosts(rt, rt.p, rt.external_old.get("p"))

    # -- external sources -----------------------------------------------------------------
    def _external_points(self, rt: _BlockRuntime):
        topo = rt.topo
        out = []
        for name, flat, (x, y) in (("u", topo.faces["u"].external_flat, (topo.faces["u"].x, topo.faces["u"].y)),
                                   ("v", topo.faces["v"].external_flat, (topo.faces["v"].x, topo.faces["v"].y)),
                                   ("p", topo.cells.external_flat, (topo.cells.x, topo.cells.y)),
                                   ("match", topo.cells.match_flat, (topo.cells.x, topo.cells.y))):
            if name == "match" and not topo.has_external:
                flat = flat[:0]
            out.append((name, flat, x.ravel()[flat], y.ravel()[flat]))
        return out

    def _sample_external(self, t: float, store_as: str) -> None:
        """Sample every external source at its fringe points (one call per source)."""
        for k, rt in enumerate(self._runtime):
            entries = self._external.get(k, [])
            result = {name: np.zeros(flat.size) for name, flat, _, _ in self._external_points(rt)}
            if entries:
                points = self._external_points(rt)
                for e_index, entry in enumerate(entries):
                    xs, ys, slots = [], [], []
                    for name, flat, x, y in points:
                        sel = rt.external_source_index[name] == e_index
                        xs.append(x[sel])
                        ys.append(y[sel])
                        slots.append((name, sel))
                    x_all = np.concatenate(xs)
                    y_all = np.concatenate(ys)
                    if x_all.size == 0:
                        continue
                    sample = entry.source.sample(x_all, y_all, t)
                    start = 0
                    for name, sel in slots:
                        count = int(sel.sum())
                        part = slice(start, start + count)
                        start += count
                        field_values = {"u": sample.u, "v": sample.v}.get(name, sample.p)
                        result[name][sel] = np.asarray(field_values, dtype=float)[part]
                for name, values in result.items():
                    if not np.all(np.isfinite(values)):
                        raise ValueError(f"block {rt.block.name!r}: external source returned "
                                         f"non-finite {name} values at t = {t}")
            if store_as == "old":
                rt.external_old = result
            else:
                rt.external_new = result

    # -- time stepping --------------------------------------------------------------------
    def _max_speeds(self) -> list[float]:
        """Per block, max(|u|) / dx + max(|v|) / dy over solved and wall faces."""
        rates = []
        for rt in self._runtime:
            blk = rt.block
            umax = vmax = 0.0
            for comp, arr in (("u", rt.u), ("v", rt.v)):
                fs = rt.topo.faces[comp]
                vals = arr.ravel()
                m = 0.0
                if fs.unknown_flat.size:
                    m = float(np.abs(vals[fs.unknown_flat]).max())
                if fs.wall_flat.size:
                    m = max(m, float(np.abs(vals[fs.wall_flat]).max()))
                _, offsets = self._wall_values(rt, comp, self.time)
                if offsets.size:
                    m = max(m, float(np.abs(offsets).max()) / 2.0)
                if comp == "u":
                    umax = m
                else:
                    vmax = m
            rates.append(umax / blk.dx + vmax / blk.dy)
        return rates

    def stable_dt(self) -> float:
        """dt at the convective CFL number ``cfl`` (capped by ``max_dt``)."""
        self._require_initialised()
        rate = max(self._max_speeds())
        if rate > 0.0:
            dt = self.cfl / rate
        else:
            h = min(min(b.dx, b.dy) for b in self.blocks)
            dt = self.cfl * h * h / self.nu
        if self.max_dt is not None:
            dt = min(dt, self.max_dt)
        return dt

    def _require_initialised(self) -> None:
        if not self._initialised:
            raise RuntimeError("FVLayout.set_initial must be called before stepping or sampling")

    def step(self, dt: float) -> None:
        """Advance every block by dt (one projection step, Schwarz-iterated over the overlap)."""
        self._require_initialised()
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} must be finite and > 0")
        for rt, rate in zip(self._runtime, self._max_speeds()):
            if dt * rate > CFL_LIMIT * (1.0 + 1e-12):
                raise ValueError(f"dt = {dt:.6g} gives CFL {dt * rate:.4g} in block {rt.block.name!r}, "
                                 f"above the limit {CFL_LIMIT}; use dt <= {CFL_LIMIT / rate:.6g}")
        t_new = self.time + dt
        with self.timers.stage("external"):
            if self.step_count == 0 or not all(rt.external_old for rt in self._runtime):
                self._sample_external(self.time, store_as="old")
            self._sample_external(t_new, store_as="new")
        with self.timers.stage("predictor"):
            for rt in self._runtime:
                self._explicit_terms(rt, dt)
        for rt in self._runtime:
            if rt.u_old is not None:
                rt.u_new = 2.0 * rt.u - rt.u_old
                rt.v_new = 2.0 * rt.v - rt.v_old
            else:
                rt.u_new = rt.u.copy()
                rt.v_new = rt.v.copy()
            rt.p_new = rt.p.copy()
            rt.phi_new = rt.phi.copy()
            rt.fringe = {}
        speed = max(max(float(np.abs(rt.u).max()), float(np.abs(rt.v).max())) for rt in self._runtime)
        tol = self.schwarz_tol * max(speed, 1e-300)
        chimera = any(rt.topo.has_chimera for rt in self._runtime)
        stats = {"poisson_iterations": 0, "helmholtz_iterations": 0, "schwarz_iterations": 0,
                 "poisson_residual": 0.0, "helmholtz_residual": 0.0}
        change = 0.0
        for iteration in range(self.max_schwarz_iterations + 1):
            change = 0.0
            for k in self._coarsest_first:
                rt = self._runtime[k]
                with self.timers.stage("exchange"):
                    new_fringe = {c: self._interpolate_from_donors(rt, c, "_new") for c in ("u", "v")}
                    if rt.fringe:
                        block_change = max((float(np.abs(new_fringe[c] - rt.fringe[c]).max())
                                            if new_fringe[c].size else 0.0) for c in ("u", "v"))
                    else:
                        block_change = math.inf if rt.topo.has_chimera else 0.0
                change = max(change, block_change)
                if rt.fringe and block_change <= tol:
                    continue
                rt.fringe = new_fringe
                self._solve_block(rt, dt, t_new, stats)
            stats["schwarz_iterations"] = iteration
            if not chimera or change <= tol:
                break
        else:
            logger.warning("chimera iteration: fringe change %.3e above tol %.3e after %d iterations",
                           change, tol, self.max_schwarz_iterations)
        stats["schwarz_change"] = change / max(speed, 1e-300) if chimera else 0.0
        with self.timers.stage("exchange"):
            # ghosts first: level matching and the fringe read donors' wall ghosts
            external_p = {}
            for k, rt in enumerate(self._runtime):
                if rt.topo.cells.external_flat.size:
                    external_p[k] = 0.5 * (rt.external_old["p"] + rt.external_new["p"])
                self._fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))
            self._match_pressure_levels(external_p)
            if not any(rt.topo.has_external for rt in self._runtime) and len(self._runtime) > 1:
                shift = self._pressure_gauge - self._composite_mean("p_new")
                for k, rt in enumerate(self._runtime):
                    rt.p_new.ravel()[rt.topo.cells.active_flat] += shift
                    self._fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))
            for k, rt in enumerate(self._runtime):
                if rt.topo.cells.fringe_flat.size:
                    rt.p_new.ravel()[rt.topo.cells.fringe_flat] = self._interpolate_from_donors(rt, "p", "_new")
                self._fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))
        for rt in self._runtime:
            rt.u_old, rt.v_old = rt.u, rt.v
            rt.u, rt.v = rt.u_new, rt.v_new
            rt.p_old, rt.p = rt.p, rt.p_new
            rt.p_level_old = rt.p_level
            rt.p_level = 1.5 * rt.p - 0.5 * rt.p_old
            rt.conv_old = rt.conv
            rt.phi = rt.phi_new
            rt.external_old = rt.external_new
            rt.u_new = rt.v_new = rt.p_new = rt.phi_new = None
        stats["flux_before_correction"] = max(rt.flux_before for rt in self._runtime)
        stats["flux_after_correction"] = max(rt.flux_after for rt in self._runtime)
        stats["flux_relative_after_correction"] = max(
            rt.flux_after / rt.flux_scale if rt.flux_scale > 0 else 0.0 for rt in self._runtime)
        self.last_stats = stats
        self.time_old = self.time
        self.time = t_new
        self.dt_old = dt
        self.step_count += 1
        logger.debug("fv step %d t=%.6g dt=%.3g: poisson %d it (res %.2e), helmholtz %d it, "
                     "schwarz %d it (change %.2e)", self.step_count, self.time, dt,
                     stats["poisson_iterations"], stats["poisson_residual"],
                     stats["helmholtz_iterations"], stats["schwarz_iterations"], stats["schwarz_change"])

    def _explicit_terms(self, rt: _BlockRuntime, dt: float) -> None:
        """Right-hand side of the predictor that does not depend on the t^{n+1} boundary."""
        blk = rt.block
        c = 0.5 * self.nu * dt
        conv_u = np.empty_like(rt.u)
        conv_v = np.empty_like(rt.v)
        sk.convection_u(rt.u, rt.v, blk.dx, blk.dy, conv_u)
        sk.convection_v(rt.u, rt.v, blk.dx, blk.dy, conv_v)
        lap_u = np.empty_like(rt.u)
        lap_v = np.empty_like(rt.v)
        sk.laplacian(rt.u, blk.dx, blk.dy, lap_u)
        sk.laplacian(rt.v, blk.dx, blk.dy, lap_v)
        p_active = rt.p.ravel()[rt.topo.cells.active_flat]
        rt.conv = {}
        scale = 0.0
        for comp, arr, conv, lap, g in (("u", rt.u, conv_u, lap_u, self.gravity[0]),
                                        ("v", rt.v, conv_v, lap_v, self.gravity[1])):
            fs = rt.topo.faces[comp]
            n_conv = conv.ravel()[fs.unknown_flat]
            rt.conv[comp] = n_conv
            if rt.conv_old is not None and self.dt_old:
                ratio = dt / self.dt_old
                n_star = (1.0 + 0.5 * ratio) * n_conv - 0.5 * ratio * rt.conv_old[comp]
            else:
                n_star = n_conv
            grad_p = rt.grad[comp] @ p_active / self.rho0
            if grad_p.size:
                scale = max(scale, dt * (abs(g) + float(np.abs(grad_p).max())))
            rt.explicit[comp] = (arr.ravel()[fs.unknown_flat]
                                 + dt * (g - n_star - grad_p)
                                 + c * lap.ravel()[fs.unknown_flat])
            rt.helmholtz[comp].set_coefficient(c)
        rt.explicit_scale = scale

    def _solve_block(self, rt: _BlockRuntime, dt: float, t_new: float, stats: dict) -> None:
        """Predictor, pressure Poisson and correction of one block with its current fringe."""
        blk = rt.block
        topo = rt.topo
        c = 0.5 * self.nu * dt
        with self.timers.stage("predictor"):
            ub, vb = self._boundary_arrays(rt, t_new)
            self._correct_fluxes(rt, ub, vb)
            stars = {}
            for comp, bnd, work in (("u", ub, rt.u_new), ("v", vb, rt.v_new)):
                fs = topo.faces[comp]
                _, offsets = self._wall_values(rt, comp, t_new)
                boundary_only = bnd.copy()
                self._apply_reflections(rt, comp, boundary_only, t_new, offsets)
                lap = np.zeros_like(bnd)
                sk.laplacian(boundary_only, blk.dx, blk.dy, lap)
                rhs = rt.explicit[comp] + c * lap.ravel()[fs.unknown_flat]
                solver = rt.helmholtz[comp]
                unknown = solver.solve(rhs, work.ravel()[fs.unknown_flat])
                stats["helmholtz_iterations"] += solver.last_iterations
                stats["helmholtz_residual"] = max(stats["helmholtz_residual"], solver.last_residual)
                full = bnd
                full.ravel()[fs.unknown_flat] = unknown
                self._apply_reflections(rt, comp, full, t_new, offsets)
                stars[comp] = (full, offsets)
        u_star, v_star = stars["u"][0], stars["v"][0]
        with self.timers.stage("poisson"):
            div = self._divergence(rt, u_star, v_star)
            speed = max(float(np.abs(u_star).max()), float(np.abs(v_star).max()), rt.explicit_scale)
            phi = rt.poisson.solve(-div / dt, rt.phi_new, scale=speed / (min(blk.dx, blk.dy) * dt))
            stats["poisson_iterations"] += rt.poisson.last_iterations
            stats["poisson_residual"] = max(stats["poisson_residual"], rt.poisson.last_residual)
        with self.timers.stage("correction"):
            for comp, (full, offsets) in stars.items():
                fs = topo.faces[comp]
                full.ravel()[fs.unknown_flat] -= dt * (rt.grad[comp] @ phi)
                self._apply_reflections(rt, comp, full, t_new, offsets)
            rt.u_new, rt.v_new = u_star, v_star
            rt.phi_new = phi
            p_new = rt.p.copy()
            p_new.ravel()[topo.cells.active_flat] += self.rho0 * (phi - 0.5 * self.nu * div)
            rt.p_new = p_new

    def _composite_mean(self, attribute: str) -> float:
        """Area mean of a pressure array over the counted cells of every block."""
        total = area = 0.0
        for rt in self._runtime:
            counted = self._counted_cells(rt)
            cell_area = rt.block.dx * rt.block.dy
            total += cell_area * float(getattr(rt, attribute)[counted].sum())
            area += cell_area * float(counted.sum())
        return total / area if area > 0 else 0.0

    def _match_pressure_levels(self, external_p: dict[int, np.ndarray]) -> None:
        """Shift each block's pressure to the level of its coarser donors or external source
        (coarsest first, so every donor is final when a finer block reads it)."""
        for k in self._coarsest_first:
            rt = self._runtime[k]
            cells = rt.topo.cells
            match = cells.match_flat
            if rt.topo.has_external and match.size and "match" in rt.external_new:
                reference = 0.5 * (rt.external_old["match"] + rt.external_new["match"])
                shift = float(np.mean(reference - rt.p_new.ravel()[match]))
            elif rt.topo.match_donors:
                diffs = []
                for group in rt.topo.match_donors:
                    donor = self._runtime[group.donor]
                    out = np.empty(group.receiver_rows.size)
                    sk.gather_weighted(donor.p_new.ravel(), group.flat, group.weights, out)
                    diffs.append(out - rt.p_new.ravel()[match[group.receiver_rows]])
                shift = float(np.mean(np.concatenate(diffs)))
            else:
                continue
            rt.p_new.ravel()[cells.active_flat] += shift
            self._fill_pressure_ghosts(rt, rt.p_new, external_p.get(k))

    # -- sampling (ExternalSolution) ------------------------------------------------------
    def sample(self, x: np.ndarray, y: np.ndarray, t: float,
               pressure_time: float | None = None) -> FieldSample:
        """p, u, v at points by bilinear interpolation, linear in time between steps.

        Each value comes from the finest block whose own solution covers the bilinear
        stencil; points covered only through fringe values use them (with the weights of
        entries that hold no value, next to block corners, renormalised away). ``t`` may lie
        between the previous and the current time, or ahead of the current time by up to
        ``EXTRAPOLATION_STEPS`` times the longer of the last step and ``max_dt`` (linear
        extrapolation); before the first step the current state is returned.
        ``pressure_time`` (default ``t``) is the time of the pressure, within the same range.
        """
        self._require_initialised()
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast_shapes(x.shape, y.shape)
        x = np.broadcast_to(x, shape).ravel()
        y = np.broadcast_to(y, shape).ravel()
        t = float(t)
        velocity_theta = self._time_weight(t)
        pressure_theta = velocity_theta if pressure_time is None else self._time_weight(float(pressure_time))
        out = {}
        wrapped = {}
        for comp in ("u", "v", "p"):
            theta = pressure_theta if comp == "p" else velocity_theta
            values = np.full(x.size, np.nan)
            done = np.zeros(x.size, dtype=bool)
            # first pass, compiled: the finest block whose own entries cover the stencil
            for k in self._finest_first:
                rows = np.flatnonzero(~done)
                if rows.size == 0:
                    break
                rt = self._runtime[k]
                if k not in wrapped:
                    wrapped[k] = wrap_into_block(rt.block, x, y)
                bx, by = wrapped[k]
                a, b = rt.block.index_offsets(comp)
                owned = rt.topo.cells.owned if comp == "p" else rt.topo.faces[comp].owned
                now, old = self._time_arrays(rt, comp)
                use_old = old is not None and theta != 1.0
                sk.sample_owned_bilinear(bx, by, rows, a - rt.block.x0 / rt.block.dx,
                                         b - rt.block.y0 / rt.block.dy, 1.0 / rt.block.dx,
                                         1.0 / rt.block.dy, owned, now,
                                         old if use_old else _EMPTY_2D, theta, WEIGHT_EPS,
                                         values, done)
            todo = ~done
            # second pass, for the few points next to block corners only reached through
            # fringe values: entries that hold no value drop out, the other weights are
            # renormalised (first order there)
            for k in self._finest_first:
                if not todo.any():
                    break
                rt = self._runtime[k]
                rows = np.nonzero(todo)[0]
                inside, flat, weights = bilinear_stencil(rt.block, comp, x[rows], y[rows])
                usable = self._usable_mask(rt, comp).ravel()[flat]
                weights = np.where(usable, weights, 0.0)
                total = weights.sum(axis=1)
                ok = inside & (total >= 0.5)
                weights = weights / np.where(total > 0, total, 1.0)[:, None]
                if not ok.any():
                    continue
                now, old = self._time_arrays(rt, comp)
                sel = rows[ok]
                vals = np.empty(sel.size)
                sk.gather_weighted(now.ravel(), flat[ok], weights[ok], vals)
                if old is not None and theta != 1.0:
                    prev = np.empty(sel.size)
                    sk.gather_weighted(old.ravel(), flat[ok], weights[ok], prev)
                    vals = theta * vals + (1.0 - theta) * prev
                values[sel] = vals
                todo[sel] = False
            if todo.any():
                first = int(np.nonzero(todo)[0][0])
                raise ValueError(f"sample: {int(todo.sum())} points outside every block "
                                 f"(first at ({x[first]:.6g}, {y[first]:.6g}))")
            out[comp] = values.reshape(shape)
        return FieldSample(p=out["p"], u=out["u"], v=out["v"])

    def _usable_mask(self, rt: _BlockRuntime, comp: str) -> np.ndarray:
        if comp == "p":
            st = rt.topo.cells.status
            return (st == CELL_ACTIVE) | (st == CELL_FRINGE) | (st == CELL_EXTERNAL) | rt.topo.cells.owned
        fs = rt.topo.faces[comp]
        return fs.kind != 0

    def _time_weight(self, t: float) -> float:
        if self.time_old is None:
            return 1.0
        span = self.time - self.time_old
        theta = (t - self.time_old) / span
        ahead = EXTRAPOLATION_STEPS * max(span, self.max_dt or 0.0)
        if theta < -1e-9 or t > self.time + ahead * (1.0 + 1e-9):
            raise ValueError(f"t = {t} outside [{self.time_old}, {self.time + ahead}] (previous step "
                             f"to {EXTRAPOLATION_STEPS} times the longer of the last step and max_dt ahead)")
        return theta

    def _time_arrays(self, rt: _BlockRuntime, comp: str) -> tuple[np.ndarray, np.ndarray | None]:
        if comp == "u":
            return rt.u, rt.u_old
        if comp == "v":
            return rt.v, rt.v_old
        return rt.p_level, rt.p_level_old

    # -- diagnostics and output -----------------------------------------------------------
    def _counted_cells(self, rt: _BlockRuntime) -> np.ndarray:
        """Active cells not covered by a finer block (each point of space counted once)."""
        cells = rt.topo.cells
        counted = cells.status == CELL_ACTIVE
        counted &= (cells.canonical.ravel() == np.arange(cells.status.size)).reshape(cells.status.shape)
        for other in self._runtime:
            if other.topo.priority > rt.topo.priority:
                ob = other.block
                counted &= ~((cells.x > ob.x0) & (cells.x < ob.x1) & (cells.y > ob.y0) & (cells.y < ob.y1))
        return counted

    def _node_vorticity(self, rt: _BlockRuntime) -> tuple[np.ndarray, np.ndarray]:
        """Vorticity at the nodes and where all four faces around a node hold values."""
        blk = rt.block
        nodes = np.zeros((blk.ny + 3, blk.nx + 3))
        sk.vorticity_nodes(rt.u, rt.v, blk.dx, blk.dy, nodes)
        has_u = rt.topo.faces["u"].kind != 0
        has_v = rt.topo.faces["v"].kind != 0
        valid = np.zeros(nodes.shape, dtype=bool)
        valid[1:-1, 1:-1] = has_u[1:, 1:-1] & has_u[:-1, 1:-1] & has_v[1:-1, 1:] & has_v[1:-1, :-1]
        return np.where(valid, nodes, 0.0), valid

    @staticmethod
    def _corner_mean(nodes: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Mean over the valid corner nodes of each cell (NaN where none is valid)."""
        total = nodes[:-1, :-1] + nodes[:-1, 1:] + nodes[1:, :-1] + nodes[1:, 1:]
        count = (valid[:-1, :-1].astype(int) + valid[:-1, 1:] + valid[1:, :-1] + valid[1:, 1:])
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / np.maximum(count, 1), np.nan)

    def _centre_fields(self, rt: _BlockRuntime) -> dict[str, np.ndarray]:
        blk = rt.block
        u, v = rt.u, rt.v
        uc = 0.5 * (u[:, :-1] + u[:, 1:])
        vc = 0.5 * (v[:-1, :] + v[1:, :])
        nodes, valid = self._node_vorticity(rt)
        wc = self._corner_mean(nodes, valid)
        div = np.zeros(blk.array_shape("p"))
        sk.divergence(u, v, blk.dx, blk.dy, div)
        return {"u": uc, "v": vc, "vorticity": wc, "divergence": div}

    def diagnostics(self) -> dict[str, float]:
        """Kinetic energy, enstrophy, max |div u|, fringe fluxes and solver statistics.

        Energy and enstrophy are MAC-consistent: each counted cell (active, not covered by
        a finer block) takes half of u^2 on its two u faces and of v^2 on its two v faces,
        and the mean of omega^2 over its corner nodes (those whose four faces hold values).
        """
        self._require_initialised()
        kinetic = enstrophy = 0.0
        max_div = 0.0
        max_speed = 0.0
        for rt in self._runtime:
            blk = rt.block
            u, v = rt.u, rt.v
            counted = self._counted_cells(rt)
            area = blk.dx * blk.dy
            u2 = 0.5 * (u[:, :-1] ** 2 + u[:, 1:] ** 2)
            v2 = 0.5 * (v[:-1, :] ** 2 + v[1:, :] ** 2)
            kinetic += 0.5 * self.rho0 * area * float(np.sum((u2 + v2)[counted]))
            nodes, valid = self._node_vorticity(rt)
            w2 = self._corner_mean(nodes**2, valid)
            enstrophy += area * float(np.nansum(w2[counted]))
            fields = self._centre_fields(rt)
            active = rt.topo.cells.active_flat
            max_div = max(max_div, float(np.abs(fields["divergence"].ravel()[active]).max()))
            speed = np.sqrt(fields["u"] ** 2 + fields["v"] ** 2)
            max_speed = max(max_speed, float(speed[rt.topo.cells.status == CELL_ACTIVE].max()))
        out = {"kinetic_energy": kinetic, "enstrophy": enstrophy, "max_div": max_div,
               "max_speed": max_speed, "time": self.time}
        out.update({k: float(v) for k, v in self.last_stats.items()})
        return out

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array needed to restart bit for bit."""
        self._require_initialised()
        out: dict[str, np.ndarray] = {}
        for rt in self._runtime:
            prefix = rt.block.name + "."
            for name in ("u", "v", "p", "u_old", "v_old", "p_old", "p_level", "p_level_old", "phi"):
                value = getattr(rt, name)
                if value is not None:
                    out[prefix + name] = value.copy()
            if rt.conv_old is not None:
                out[prefix + "conv_u"] = rt.conv_old["u"].copy()
                out[prefix + "conv_v"] = rt.conv_old["v"].copy()
            for name, values in rt.external_old.items():
                out[prefix + "external_" + name] = values.copy()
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
            prefix = rt.block.name + "."
            for name in ("u", "v", "p", "phi"):
                key = prefix + name
                if key not in arrays:
                    raise ValueError(f"load_state: array {key!r} missing")
                setattr(rt, name, np.array(arrays[key], dtype=float))
            for name in ("u_old", "v_old", "p_old", "p_level", "p_level_old"):
                key = prefix + name
                setattr(rt, name, np.array(arrays[key], dtype=float) if key in arrays else None)
            if rt.p_level is None:
                rt.p_level = rt.p.copy()
            if prefix + "conv_u" in arrays:
                rt.conv_old = {"u": np.array(arrays[prefix + "conv_u"]), "v": np.array(arrays[prefix + "conv_v"])}
            else:
                rt.conv_old = None
            rt.external_old = {key[len(prefix + "external_"):]: np.array(value)
                               for key, value in arrays.items() if key.startswith(prefix + "external_")}
        clock = np.asarray(arrays.get("layout.clock", [0.0, 0.0, 0.0, 0.0]), dtype=float)
        self.time_old = float(clock[1]) if clock[0] else None
        self.dt_old = float(clock[3]) if clock[2] else None
        self.time = float(time)
        self.step_count = int(step_count)
        gauge = arrays.get("layout.pressure_gauge")
        self._pressure_gauge = float(np.asarray(gauge).ravel()[0]) if gauge is not None else self._composite_mean("p")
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
            "max_dt": self.max_dt,
            "blocks": [b.describe() for b in self.blocks],
            "external_fringes": {self.blocks[k].name: [type(e.source).__name__ for e in entries]
                                 for k, entries in self._external.items()},
        }

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        """One grid per block: u, v, p, vorticity, divergence and cell status at centres."""
        self._require_initialised()
        out: dict[str, ParticleOutput | GridOutput] = {}
        for rt in self._runtime:
            blk = rt.block
            xc, yc = blk.cell_centres()
            fields = self._centre_fields(rt)
            inner = (slice(1, -1), slice(1, -1))
            out[blk.name] = GridOutput(
                x_centres=xc, y_centres=yc,
                fields={"u": fields["u"][inner].copy(), "v": fields["v"][inner].copy(),
                        "p": rt.p_level[inner].copy(),
                        "vorticity": fields["vorticity"][inner].copy(),
                        "divergence": fields["divergence"][inner].copy(),
                        "status": rt.topo.cells.status[inner].astype(float)})
        return out

    # -- conveniences ---------------------------------------------------------------------
    def runtime(self, block: int | str) -> _BlockRuntime:
        """Operators and arrays of one block (for tests and validation scripts)."""
        self.build()
        return self._runtime[self._block_index(block)]

    def topology(self, block: int | str) -> BlockTopology:
        return self.runtime(block).topo

    def counted_cells(self, block: int | str) -> np.ndarray:
        """(ny, nx) mask of the block's cells that count for integrals over the layout:
        active and not covered by a finer block, so each point of space is counted once."""
        return self._counted_cells(self.runtime(block))[1:-1, 1:-1].copy()
