"""Weakly compressible delta-SPH in 2-D.

* :mod:`.particles`: :class:`Particles` (structure of arrays) and :class:`ParticleKind`;
* :mod:`.kernels`: Wendland C2 (default, h = 2 dx), Wendland C4, truncated Gaussian;
* :mod:`.neighbours`: :class:`CellList` (periodic cell-linked list, point queries) and
  :func:`kernel_sum_at_points`;
* :mod:`.model`: :class:`SPHParameters` and :class:`SPHModel` (RK4, walls, shifting,
  boundary hooks), implementing the ``Model`` protocol.

Compiled loops live in ``neighbours_kernels``, ``rhs_kernels`` (the equations),
``shifting_kernels``, ``gradient_kernels`` (diagnostics) and ``update_kernels``, sharing
``pair_kernels``; the particle-kind codes in ``kinds``.
"""
from __future__ import annotations

from hybrid.sph.kernels import KERNELS, Kernel, get_kernel
from hybrid.sph.model import CFL_DEFAULT, CFL_MAX_STABLE, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box, CellList, kernel_sum_at_points
from hybrid.sph.particles import ParticleKind, Particles

__all__ = [
    "Box",
    "CFL_DEFAULT",
    "CFL_MAX_STABLE",
    "CellList",
    "KERNELS",
    "Kernel",
    "ParticleKind",
    "Particles",
    "SPHModel",
    "SPHParameters",
    "get_kernel",
    "kernel_sum_at_points",
]
