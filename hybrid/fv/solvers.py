"""Linear solvers of the projection step.

* :class:`PoissonSolver`: pyamg hierarchy (classical Ruge-Stueben by default, smoothed
  aggregation as an option) built once per block layout and reused every step as the
  preconditioner of a conjugate-gradient iteration, warm-started from the previous
  solution. The Neumann problems are singular: the right-hand side is projected on zero
  mean in each connected active region, and so is every preconditioned residual. A
  region that touches an outflow side (``grounded``) has a Dirichlet condition there: its
  problem is regular and is solved as it stands (no projection, no pinned cell).
  ``method="direct"`` factorises the matrix once instead (sparse LU, one pinned cell per
  region), which on small blocks is much cheaper per solve than the Python-level CG and
  V-cycle (:data:`DIRECT_MAX_UNKNOWNS`: the layout's ``poisson_method="auto"`` picks it
  up to that size).
* :class:`HelmholtzSolver`: ``(I - c L) x = b`` for the Crank-Nicolson viscous step, by
  Jacobi-preconditioned CG (the operator is well conditioned at convective time steps:
  cond ~ 1 + 8 c / h^2). No hierarchy, so a change of dt only re-forms the matrix.
"""
from __future__ import annotations

import logging

import numpy as np
import pyamg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from hybrid.fv import stencil_kernels as sk

logger = logging.getLogger(__name__)

AMG_METHODS = ("ruge_stuben", "smoothed_aggregation")
POISSON_METHODS = AMG_METHODS + ("direct",)

DIRECT_MAX_UNKNOWNS = 20000
"""Largest Poisson system ``poisson_method="auto"`` factorises directly: a small system is
solved faster by LU than by the AMG-preconditioned CG, and the LU fill of a 2-D grid grows
like n log n, so large grids keep the AMG hierarchy (see docs/decisions.md, "Small Poisson
systems are factorised directly")."""

ROUND_OFF = 1e-13
"""Relative size below which a Poisson right-hand side is rounding noise."""


class PoissonSolver:
    """Poisson solves with a reused pyamg hierarchy: singular (all-Neumann or periodic) in
    the floating regions, regular in the ``grounded`` ones (True per region)."""

    setups_total = 0
    """Hierarchies built by every instance in this process (for tests and benchmarks)."""

    def __init__(self, matrix: sp.csr_matrix, regions: np.ndarray, n_regions: int, tol: float,
                 max_iterations: int = 100, method: str = "ruge_stuben", name: str = "",
                 grounded: np.ndarray | None = None) -> None:
        if method not in POISSON_METHODS:
            raise ValueError(f"poisson method {method!r} is not one of {POISSON_METHODS}")
        self.matrix = matrix.tocsr()
        self.regions = regions
        self.n_regions = n_regions
        self.region_sizes = np.bincount(regions, minlength=n_regions).astype(float)
        self.grounded = (np.zeros(n_regions, dtype=bool) if grounded is None
                         else np.asarray(grounded, dtype=bool))
        if self.grounded.shape != (n_regions,):
            raise ValueError(f"grounded has shape {self.grounded.shape}, expected ({n_regions},)")
        self.tol = tol
        self.max_iterations = max_iterations
        self.name = name
        self.method = method
        self.lu = None
        self.pinned = None
        if method == "direct":
            self._factorise()
        elif method == "ruge_stuben":
            self.hierarchy = pyamg.ruge_stuben_solver(self.matrix, max_coarse=64)
        else:
            self.hierarchy = pyamg.smoothed_aggregation_solver(self.matrix, symmetry="symmetric",
                                                               max_coarse=64)
        if method != "direct":
            self.preconditioner = self.hierarchy.aspreconditioner(cycle="V")
        PoissonSolver.setups_total += 1
        self.setups = 1
        self.last_iterations = 0
        self.last_residual = 0.0
        self.last_incompatibility = 0.0

    def _factorise(self) -> None:
        """LU of the matrix with the first cell of each floating region pinned (its row and
        column replaced by the identity). For a right-hand side with zero mean in every
        such region the pinned row's equation follows from the others, so the pinned
        system's solution solves the singular one up to the per-region constant removed
        afterwards. Grounded regions are regular and keep every row."""
        first = np.full(self.n_regions, -1, dtype=np.int64)
        order = np.arange(self.regions.size)[::-1]
        first[self.regions[order]] = order
        first[self.grounded] = -1
        self.pinned = first[first >= 0]
        keep = np.ones(self.matrix.shape[0])
        keep[self.pinned] = 0.0
        mask = sp.diags(keep)
        pinned = mask @ self.matrix @ mask + sp.diags(1.0 - keep)
        self.lu = spla.splu(pinned.tocsc())

    def _remove_region_means(self, values: np.ndarray) -> np.ndarray:
        """``values`` less their mean in each floating region (grounded ones untouched)."""
        if self.n_regions == 1:
            return values if self.grounded[0] else values - values.mean()
        means = np.bincount(self.regions, weights=values, minlength=self.n_regions) / self.region_sizes
        means[self.grounded] = 0.0
        return values - means[self.regions]

    def solve(self, rhs: np.ndarray, x0: np.ndarray | None = None, scale: float = 0.0) -> np.ndarray:
        """Solve ``matrix x = rhs`` (rhs made compatible first in the floating regions);
        returns x with zero mean in each floating region.

        ``scale``: magnitude of the terms whose cancellation gave ``rhs``; a right-hand
        side below round-off of it (a flow at rest under gravity, say) is taken as zero,
        where CG would only chase rounding noise.
        """
        compatible = self._remove_region_means(rhs)
        self.last_incompatibility = float(np.abs(rhs - compatible).max()) if rhs.size else 0.0
        residuals: list[float] = []
        if not np.any(compatible) or float(np.abs(compatible).max()) <= ROUND_OFF * scale:
            self.last_iterations = 0
            self.last_residual = 0.0
            return np.zeros_like(compatible)
        if self.lu is not None:
            rhs_pinned = compatible.copy()
            rhs_pinned[self.pinned] = 0.0
            x = self.lu.solve(rhs_pinned)
            residual = float(np.linalg.norm(compatible - self.matrix @ x))
            residuals = [float(np.linalg.norm(compatible)), residual]
        else:
            x, residuals = self._projected_cg(compatible, x0)
        norm_b = float(np.linalg.norm(compatible)) or 1.0
        self.last_iterations = max(len(residuals) - 1, 0)
        self.last_residual = residuals[-1] / norm_b if residuals else 0.0
        if self.last_residual > self.tol:
            logger.warning("poisson %s: residual %.3e above tol %.1e after %d iterations",
                           self.name, self.last_residual, self.tol, self.last_iterations)
        return self._remove_region_means(x)

    def _projected_cg(self, b: np.ndarray, x0: np.ndarray | None) -> tuple[np.ndarray, list[float]]:
        """CG preconditioned by one AMG V-cycle, with the null space (one constant per
        floating region) projected out of every preconditioned residual. Without the projection the
        V-cycle's constant component grows until CG loses positivity on large grids."""
        a = self.matrix
        x = np.zeros_like(b) if x0 is None else self._remove_region_means(np.asarray(x0, dtype=float))
        r = b - a @ x
        norm_b = float(np.linalg.norm(b)) or 1.0
        residuals = [float(np.linalg.norm(r))]
        if residuals[0] <= self.tol * norm_b:
            return x, residuals
        z = self._remove_region_means(self.preconditioner @ r)
        p = z.copy()
        rz = float(r @ z)
        for _ in range(self.max_iterations):
            q = a @ p
            pq = float(p @ q)
            if pq <= 0.0 or rz <= 0.0:
                break  # round-off level reached
            alpha = rz / pq
            x += alpha * p
            r -= alpha * q
            residuals.append(float(np.linalg.norm(r)))
            if residuals[-1] <= self.tol * norm_b:
                break
            z = self._remove_region_means(self.preconditioner @ r)
            rz_new = float(r @ z)
            p = z + (rz_new / rz) * p
            rz = rz_new
        return x, residuals


class HelmholtzSolver:
    """``(I - c L) x = b`` by Jacobi-preconditioned CG; re-formed when c changes."""

    def __init__(self, laplacian: sp.csr_matrix, tol: float, max_iterations: int = 500,
                 name: str = "") -> None:
        self.laplacian = laplacian.tocsr()
        self.tol = tol
        self.max_iterations = max_iterations
        self.name = name
        self.coefficient: float | None = None
        self.matrix: sp.csr_matrix | None = None
        self.inv_diagonal: np.ndarray | None = None
        self.last_iterations = 0
        self.last_residual = 0.0

    def set_coefficient(self, coefficient: float) -> None:
        if self.coefficient == coefficient:
            return
        n = self.laplacian.shape[0]
        matrix = (sp.identity(n, format="csr") - coefficient * self.laplacian).tocsr()
        matrix.sort_indices()
        self.matrix = matrix
        self.inv_diagonal = 1.0 / matrix.diagonal()
        self.coefficient = coefficient

    def solve(self, rhs: np.ndarray, x0: np.ndarray) -> np.ndarray:
        if self.matrix is None:
            raise RuntimeError("HelmholtzSolver.set_coefficient must be called before solve")
        x = np.array(x0, dtype=float, copy=True)
        if x.size == 0:
            return x
        m = self.matrix
        iterations, residual = sk.jacobi_pcg(m.indptr, m.indices, m.data, self.inv_diagonal,
                                             np.ascontiguousarray(rhs, dtype=float), x,
                                             self.tol, self.max_iterations)
        self.last_iterations = int(iterations)
        self.last_residual = float(residual)
        if residual > self.tol:
            logger.warning("helmholtz %s: residual %.3e above tol %.1e after %d iterations",
                           self.name, residual, self.tol, iterations)
        return x
