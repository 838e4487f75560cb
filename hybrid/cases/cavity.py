"""Lid-driven cavity: set-up, steady-state run and centreline extrema.

Reference: Ghia, Ghia & Shin, J. Comput. Phys. 48 (1982) 387-411, tables I and II
(u on the vertical centreline x = 0.5, v on the horizontal centreline y = 0.5).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from hybrid.fv.layout import FVLayout
from hybrid.setup import FV, BoundaryPart, Edge, Fluid, NoSlip, Rectangle, Scene, Velocity

logger = logging.getLogger(__name__)

GHIA_Y = np.array([1.0000, 0.9766, 0.9688, 0.9609, 0.9531, 0.8516, 0.7344, 0.6172, 0.5000,
                   0.4531, 0.2813, 0.1719, 0.1016, 0.0703, 0.0625, 0.0547, 0.0000])
GHIA_X = np.array([1.0000, 0.9688, 0.9609, 0.9531, 0.9453, 0.9063, 0.8594, 0.8047, 0.5000,
                   0.2344, 0.2266, 0.1563, 0.0938, 0.0781, 0.0703, 0.0625, 0.0000])
GHIA_U = {
    100: np.array([1.0000, 0.84123, 0.78871, 0.73722, 0.68717, 0.23151, 0.00332, -0.13641,
                   -0.20581, -0.21090, -0.15662, -0.10150, -0.06434, -0.04775, -0.04192,
                   -0.03717, 0.00000]),
    1000: np.array([1.0000, 0.65928, 0.57492, 0.51117, 0.46604, 0.33304, 0.18719, 0.05702,
                    -0.06080, -0.10648, -0.27805, -0.38289, -0.29730, -0.22220, -0.20196,
                    -0.18109, 0.00000]),
}
GHIA_V = {
    100: np.array([0.00000, -0.05906, -0.07391, -0.08864, -0.10313, -0.16914, -0.22445,
                   -0.24533, 0.05454, 0.17527, 0.17507, 0.16077, 0.12317, 0.10890, 0.10091,
                   0.09233, 0.00000]),
    1000: np.array([0.00000, -0.21388, -0.27669, -0.33714, -0.39188, -0.51550, -0.42665,
                    -0.31966, 0.02526, 0.32235, 0.33075, 0.37095, 0.32627, 0.30353, 0.29012,
                    0.27485, 0.00000]),
}
GHIA_EXTREMA = {
    100: {"umin": -0.21090},
    1000: {"umin": -0.38289, "vmax": 0.37095, "vmin": -0.51550},
}


def lid_velocity(x: np.ndarray, y: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The lid's velocity: 1 along x."""
    return np.ones_like(x), np.zeros_like(x)


def cavity_scene(n: int, reynolds: float, cfl: float = 0.5, **options) -> Scene:
    """The unit cavity as a scene: one FV region of ``n x n`` cells, no-slip walls and the
    lid (u = 1) on top as a prescribed-velocity part, nu = 1 / Re, at rest."""
    if not (isinstance(n, (int, np.integer)) and n > 0):
        raise ValueError(f"n = {n} must be a positive integer")
    if not reynolds > 0:
        raise ValueError(f"reynolds = {reynolds} must be > 0")
    box = Rectangle((0.0, 0.0), (1.0, 1.0))
    return Scene(domain=box, name="cavity", fluid=Fluid(nu=1.0 / reynolds),
                 boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                             BoundaryPart("left", Edge(x=0.0), NoSlip()),
                             BoundaryPart("right", Edge(x=1.0), NoSlip()),
                             BoundaryPart("lid", Edge(y=1.0), Velocity(lid_velocity))],
                 regions=[FV("cavity", box, 1.0 / n, cfl=cfl, options=options)])


def cavity_layout(n: int, reynolds: float, cfl: float = 0.5, **options) -> FVLayout:
    """Unit cavity of ``n x n`` cells, lid u = 1 on top, nu = 1 / Re: the FV layout derived
    from :func:`cavity_scene` (``options`` go to :class:`~hybrid.fv.layout.FVLayout`)."""
    return cavity_scene(n, reynolds, cfl, **options).build().model


@dataclass
class SteadyRun:
    steps: int
    time: float
    residual: float
    wall_seconds: float
    converged: bool
    history: list[tuple[int, float, float]]


def run_to_steady(layout: FVLayout, tol: float, max_steps: int, dt: float | None = None,
                  check_every: int = 10,
                  progress: Callable[[int, float, float], None] | None = None) -> SteadyRun:
    """Step until ``max |u^{n+1} - u^n| / dt`` (velocity change rate) is below ``tol``."""
    rt = layout.runtime(0)
    fu, fv = rt.topo.faces["u"].unknown_flat, rt.topo.faces["v"].unknown_flat
    start = time.perf_counter()
    residual = float("inf")
    history = []
    step = 0
    for step in range(1, max_steps + 1):
        h = dt if dt is not None else layout.stable_dt()
        check = step % check_every == 0
        if check:
            u0 = rt.u.ravel()[fu].copy()
            v0 = rt.v.ravel()[fv].copy()
        layout.step(h)
        if check:
            rt = layout.runtime(0)
            residual = max(float(np.abs(rt.u.ravel()[fu] - u0).max()),
                           float(np.abs(rt.v.ravel()[fv] - v0).max())) / h
            history.append((step, layout.time, residual))
            if progress is not None:
                progress(step, layout.time, residual)
            if residual < tol:
                return SteadyRun(step, layout.time, residual, time.perf_counter() - start, True, history)
    return SteadyRun(step, layout.time, residual, time.perf_counter() - start, False, history)


def _parabola_extremum(s: np.ndarray, q: np.ndarray, k: int) -> tuple[float, float]:
    """Extremum of the parabola through (s, q) at k - 1, k, k + 1 (uniform s)."""
    if k <= 0 or k >= q.size - 1:
        return float(s[k]), float(q[k])
    qm, q0, qp = q[k - 1], q[k], q[k + 1]
    curvature = qm - 2.0 * q0 + qp
    if curvature == 0.0:
        return float(s[k]), float(q0)
    shift = 0.5 * (qm - qp) / curvature
    h = s[k + 1] - s[k]
    return float(s[k] + shift * h), float(q0 - 0.25 * (qm - qp) * shift)


def centreline_profiles(layout: FVLayout) -> dict[str, np.ndarray]:
    """u(0.5, y) and v(x, 0.5) at the solved faces (n even: faces lie on the centrelines)."""
    rt = layout.runtime(0)
    blk = rt.block
    n = blk.nx
    if n % 2 or blk.ny % 2:
        raise ValueError(f"cavity centreline profiles need even cell counts, got {blk.shape}")
    i_mid = n // 2 + 1
    j_mid = blk.ny // 2 + 1
    _, yu = blk.coordinates("u")
    xv, _ = blk.coordinates("v")
    return {"y": yu[1:-1], "u": rt.u[1:-1, i_mid].copy(), "x": xv[1:-1], "v": rt.v[j_mid, 1:-1].copy()}


def centreline_extrema(layout: FVLayout) -> dict[str, tuple[float, float]]:
    """(location, value) of min u on x = 0.5 and of max / min v on y = 0.5 (parabolic fit)."""
    prof = centreline_profiles(layout)
    return {
        "umin": _parabola_extremum(prof["y"], prof["u"], int(np.argmin(prof["u"]))),
        "vmax": _parabola_extremum(prof["x"], prof["v"], int(np.argmax(prof["v"]))),
        "vmin": _parabola_extremum(prof["x"], prof["v"], int(np.argmin(prof["v"]))),
    }
