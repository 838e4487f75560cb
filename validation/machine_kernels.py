"""Compiled loops that measure this machine's floating-point rate and memory bandwidth
(used by ``validation/benchmarks.py`` for the roofline estimate of the SPH pair loop).

They are compiled with the package's flags (:mod:`hybrid._jit`, no ``fastmath``): a
multiply-add stays a multiply and an add, as in the package's own kernels.
"""
from __future__ import annotations

import numpy as np

from hybrid._jit import njit, njit_parallel, prange

LANES = 256  # 2 KB of lanes per thread: in L1, enough independent vectors to hide latency


@njit_parallel
def multiply_add_lanes(iterations: int, blocks: int, a: float, b: float, out: np.ndarray) -> None:
    """``2 LANES iterations`` flops per block, one block per thread: ``lane = lane a + b``
    over L1-resident lanes (the lane loop vectorises); ``out[t]`` keeps the result live."""
    for t in prange(blocks):
        lanes = np.empty(LANES)
        for k in range(LANES):
            lanes[k] = 1.0 + 1e-3 * k + t
        for _ in range(iterations):
            for k in range(LANES):
                lanes[k] = lanes[k] * a + b
        total = 0.0
        for k in range(LANES):
            total += lanes[k]
        out[t] = total


@njit
def multiply_add_scalar(iterations: int, a: float, b: float) -> float:
    """``16 iterations`` flops on eight independent scalar dependency chains."""
    x0, x1, x2, x3, x4, x5, x6, x7 = 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7
    for _ in range(iterations):
        x0 = x0 * a + b
        x1 = x1 * a + b
        x2 = x2 * a + b
        x3 = x3 * a + b
        x4 = x4 * a + b
        x5 = x5 * a + b
        x6 = x6 * a + b
        x7 = x7 * a + b
    return x0 + x1 + x2 + x3 + x4 + x5 + x6 + x7


@njit_parallel
def parallel_triad(a: np.ndarray, b: np.ndarray, c: np.ndarray, scale: float) -> None:
    """``a = b + scale c`` (24 bytes moved per entry), split over the threads."""
    for i in prange(a.shape[0]):
        a[i] = b[i] + scale * c[i]
