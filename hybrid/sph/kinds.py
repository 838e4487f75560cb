"""The particle-kind codes, defined once.

Plain module-level ints, so numba kernels read them as compile-time constants;
:class:`hybrid.sph.particles.ParticleKind` is built on the same numbers, and the
interface classification (:mod:`hybrid.interfaces.geometry_kernels`) writes them.
"""
from __future__ import annotations

FLUID = 0
"""Gets the SPH right-hand side."""
WALL = 1
"""Fixed dummy particle, pressure and velocity extrapolated from the fluid."""
GHOST = 2
"""Neighbour in every sum, values set from outside, moved with its own velocity."""
FROZEN = 3
"""In no SPH sum (packing only)."""
DELETED = -1
"""Not a stored kind: the interface classification's mark for a point to delete."""
