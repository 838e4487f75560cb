"""The one place that sets numba's compilation flags.

Every kernel module imports ``njit`` (serial) or ``njit_parallel`` from here, so the
flags can be changed for the whole package at once.

``fastmath`` is off: kernels must take the same decision on the same numbers. On a
particle lattice many neighbours sit exactly at the kernel radius, and a counting pass and
a filling pass compiled with contraction or reassociation can disagree on ``r^2 < R^2``
by one ulp (which overruns a CSR list), and a reciprocal approximation can put a point
on a cell edge in different cells. IEEE semantics also keep the NaN checks reliable.
"""
from __future__ import annotations

import os

# How long an OpenMP worker spins for the next parallel loop before it sleeps. Sleeping at
# once (OMP_WAIT_POLICY=PASSIVE) costs a wake-up for each of the many small parallel loops
# of a coupled step; spinning without end (the libgomp default, or ACTIVE) takes the core
# from other jobs on the machine. 10,000 iterations bridge the Python gaps between one
# step's loops and give the core back soon after (see docs/decisions.md, "OpenMP workers
# spin briefly, then sleep"). A user's OMP_WAIT_POLICY or GOMP_SPINCOUNT wins.
os.environ.setdefault("GOMP_SPINCOUNT", "10000")

import numba  # noqa: E402

FASTMATH = False

njit = numba.njit(cache=True, fastmath=FASTMATH, nogil=True)
"""Decorator for serial kernels."""

njit_inline = numba.njit(cache=True, fastmath=FASTMATH, nogil=True, inline="always")
"""Decorator for small helpers of the pair loops: inlined into the calling kernel's IR,
so a factored loop body compiles to the same code as the written-out one."""

njit_parallel = numba.njit(cache=True, fastmath=FASTMATH, nogil=True, parallel=True)
"""Decorator for kernels whose outer loop is a ``numba.prange`` over independent outputs."""

prange = numba.prange
