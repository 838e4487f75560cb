"""Operators, solvers and state of one block of a layout, and the boundary values that read
that block alone: wall values, reflected ghosts and pressure ghosts."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hybrid.fv import stencil_kernels as sk
from hybrid.fv.block import FVBlock
from hybrid.fv.boundary import PrescribedVelocity
from hybrid.fv.kinds import SIDE_NAMES
from hybrid.fv.operators import gradient_matrix, gradient_offset, pressure_matrix, velocity_laplacian
from hybrid.fv.solvers import DIRECT_MAX_UNKNOWNS, HelmholtzSolver, PoissonSolver
from hybrid.fv.topology import BlockTopology


@dataclass
class BlockRuntime:
    """Operators, solvers and state of one block."""

    topo: BlockTopology
    lap: dict[str, Any]
    grad: dict[str, Any]
    grad_offset: dict[str, np.ndarray]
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
    convection_used: dict[str, np.ndarray] = field(default_factory=dict)
    fringe: dict[str, np.ndarray] = field(default_factory=dict)
    external_new: dict[str, np.ndarray] = field(default_factory=dict)
    external_old: dict[str, np.ndarray] = field(default_factory=dict)
    external_source_index: dict[str, np.ndarray] = field(default_factory=dict)
    explicit_scale: float = 0.0
    flux_before: float = 0.0
    flux_after: float = 0.0
    flux_scale: float = 0.0
    hole_flux_before: float = 0.0
    hole_flux_after: float = 0.0
    solid: dict[str, np.ndarray] | None = None
    """Solid fractions of the unknown faces (:mod:`hybrid.fv.solid`); None: no body."""
    solid_force: tuple[float, float] = (0.0, 0.0)
    backflow: dict[str, list[tuple[np.ndarray, float, float]]] | None = None
    """The outflow sides' normal-velocity faces (:func:`hybrid.fv.stepping.backflow_faces`)."""
    sponge: dict[str, list[tuple[np.ndarray, np.ndarray]]] | None = None
    """The outflow sponges' faces and rates (:func:`hybrid.fv.stepping.sponge_faces`)."""

    @property
    def block(self) -> FVBlock:
        return self.topo.block

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Copies of the block's arrays needed to restart bit for bit, keyed ``<block>.<name>``."""
        out: dict[str, np.ndarray] = {}
        prefix = self.block.name + "."
        for name in ("u", "v", "p", "u_old", "v_old", "p_old", "p_level", "p_level_old", "phi"):
            value = getattr(self, name)
            if value is not None:
                out[prefix + name] = value.copy()
        if self.conv_old is not None:
            out[prefix + "conv_u"] = self.conv_old["u"].copy()
            out[prefix + "conv_v"] = self.conv_old["v"].copy()
        for name, values in self.external_old.items():
            out[prefix + "external_" + name] = values.copy()
        return out

    def load_state(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`state_arrays` gave."""
        prefix = self.block.name + "."
        for name in ("u", "v", "p", "phi"):
            key = prefix + name
            if key not in arrays:
                raise ValueError(f"load_state: array {key!r} missing")
            setattr(self, name, np.array(arrays[key], dtype=float))
        for name in ("u_old", "v_old", "p_old", "p_level", "p_level_old"):
            key = prefix + name
            setattr(self, name, np.array(arrays[key], dtype=float) if key in arrays else None)
        if self.p_level is None:
            self.p_level = self.p.copy()
        if prefix + "conv_u" in arrays:
            self.conv_old = {"u": np.array(arrays[prefix + "conv_u"]), "v": np.array(arrays[prefix + "conv_v"])}
        else:
            self.conv_old = None
        self.external_old = {key[len(prefix + "external_"):]: np.array(value)
                             for key, value in arrays.items() if key.startswith(prefix + "external_")}


def assemble_block(topo: BlockTopology, poisson_method: str, amg: str, poisson_tol: float,
                   poisson_max_iterations: int, helmholtz_tol: float,
                   helmholtz_max_iterations: int) -> BlockRuntime:
    """Operators and solvers of one classified block, with its fields at zero.

    ``poisson_method`` ``auto`` factorises blocks of at most ``DIRECT_MAX_UNKNOWNS`` cells
    and solves larger ones by CG preconditioned with the ``amg`` hierarchy.
    """
    blk = topo.block
    lap = {c: velocity_laplacian(topo.faces[c], blk.dx, blk.dy) for c in ("u", "v")}
    grad = {"u": gradient_matrix(topo.cells, topo.faces["u"], blk.dx),
            "v": gradient_matrix(topo.cells, topo.faces["v"], blk.dy)}
    grad_offset = {"u": gradient_offset(topo.cells, topo.faces["u"], blk.dx),
                   "v": gradient_offset(topo.cells, topo.faces["v"], blk.dy)}
    helm = {c: HelmholtzSolver(lap[c], helmholtz_tol, helmholtz_max_iterations,
                               name=f"{blk.name}.{c}") for c in ("u", "v")}
    matrix = pressure_matrix(topo.cells, topo.faces, blk.dx, blk.dy)
    direct = poisson_method == "direct" or (
        poisson_method == "auto" and matrix.shape[0] <= DIRECT_MAX_UNKNOWNS)
    poisson = PoissonSolver(matrix, topo.cells.component, topo.cells.n_components,
                            poisson_tol, poisson_max_iterations,
                            "direct" if direct else amg, name=blk.name,
                            grounded=topo.cells.grounded)
    rt = BlockRuntime(topo=topo, lap=lap, grad=grad, grad_offset=grad_offset, helmholtz=helm, poisson=poisson,
                      u=np.zeros(blk.array_shape("u")), v=np.zeros(blk.array_shape("v")),
                      p=np.zeros(blk.array_shape("p")))
    rt.phi = np.zeros(topo.cells.n_active)
    return rt


def wall_values(rt: BlockRuntime, comp: str, t: float) -> tuple[np.ndarray, np.ndarray]:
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


def apply_reflections(rt: BlockRuntime, comp: str, arr: np.ndarray, t: float,
                      offsets: np.ndarray | None = None) -> None:
    """Reflected ghosts behind walls and periodic copies of one velocity array, in place."""
    fs = rt.topo.faces[comp]
    flat = arr.ravel()
    if offsets is None:
        offsets = wall_values(rt, comp, t)[1]
    flat[fs.reflect_dst] = fs.reflect_a * flat[fs.reflect_src] + offsets
    flat[fs.duplicate_dst] = flat[fs.duplicate_src]


def boundary_arrays(rt: BlockRuntime, t: float,
                    use_current_fringe: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Arrays holding only the boundary values at time t (zero at the unknowns)."""
    out = []
    for comp in ("u", "v"):
        fs = rt.topo.faces[comp]
        arr = np.zeros(fs.shape)
        flat = arr.ravel()
        normal, _ = wall_values(rt, comp, t)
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


def divergence(rt: BlockRuntime, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Discrete divergence of (u, v) at the block's active cells."""
    blk = rt.block
    div = np.empty(blk.array_shape("p"))
    sk.divergence(u, v, blk.dx, blk.dy, div)
    return div.ravel()[rt.topo.cells.active_flat]


def fill_pressure_ghosts(rt: BlockRuntime, p: np.ndarray, external: np.ndarray | None = None) -> None:
    """Wall ghosts (extrapolated), outflow ghosts (Dirichlet reflection), external cells
    (given) and periodic copies of a pressure array."""
    cells = rt.topo.cells
    flat = p.ravel()
    flat[cells.wall_dst] = cells.wall_c1 * flat[cells.wall_src1] + cells.wall_c2 * flat[cells.wall_src2]
    flat[cells.dirichlet_dst] = 2.0 * cells.dirichlet_value - flat[cells.dirichlet_src]
    if external is not None and cells.external_flat.size:
        flat[cells.external_flat] = external
    flat[cells.duplicate_dst] = flat[cells.duplicate_src]


def fill_boundaries(rt: BlockRuntime, t: float) -> None:
    """Wall, external and ghost values of the block's current arrays at time t."""
    for comp, arr in (("u", rt.u), ("v", rt.v)):
        fs = rt.topo.faces[comp]
        normal, offsets = wall_values(rt, comp, t)
        flat = arr.ravel()
        flat[fs.wall_flat] = normal
        if fs.external_flat.size:
            flat[fs.external_flat] = rt.external_old[comp]
        apply_reflections(rt, comp, arr, t, offsets)
    fill_pressure_ghosts(rt, rt.p, rt.external_old.get("p"))
