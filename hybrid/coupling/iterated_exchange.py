"""The pieces of the iterated SPH-FV exchange that do not need the coupled model
(:meth:`hybrid.coupling.sph_fv.CoupledSPHFV._iterated_step`; docs/decisions.md, "SPH-FV time
coupling"): the FV state as one residual vector, the field the first pass's ghosts read, and
Aitken's under-relaxation (Kuettler & Wall, Comput. Mech. 43 (2008))."""
from __future__ import annotations

import numpy as np

INITIAL_RELAXATION = 0.5
"""Aitken's rule's first factor (later steps start from the previous step's)."""

MIN_RELAXATION = 0.05
"""Smallest under-relaxation factor Aitken's rule may choose in the iterated exchange."""


def exchange_vector(state: dict[str, np.ndarray], pressure_scale: float) -> np.ndarray:
    """An FV state's velocities and pressure over ``pressure_scale`` (rho0 times a speed),
    one vector: the iterated exchange's residual. The pressure enters because the loop
    lives in it: a small change of the fringe velocity moves the FV pressure by the whole
    FV region's inertia."""
    parts = []
    for key, value in sorted(state.items()):
        if key.endswith(".u") or key.endswith(".v"):
            parts.append(value.ravel())
        elif key.endswith(".p"):
            parts.append(value.ravel() / pressure_scale)
    return np.concatenate(parts)


def predicted_state(start: dict[str, np.ndarray], dt: float, dt_old: float | None) -> dict[str, np.ndarray]:
    """The FV field at t^{n+1} the first pass's ghosts read: the velocities extrapolated
    linearly from t^{n-1}, t^n (``<block>.u_old`` at ``dt_old`` before), the step pressure held
    (``_GhostView`` in :mod:`hybrid.coupling.sph_fv`); held where there is no earlier step."""
    ratio = 0.0 if not dt_old else dt / dt_old
    out = {}
    for key, value in start.items():
        if key.endswith(".u") or key.endswith(".v"):
            old = start.get(key + "_old")
            out[key] = value if old is None else value + ratio * (value - old)
        elif key.endswith(".p"):
            out[key] = value
    return out


def aitken_factor(omega: float, residual: np.ndarray, new_residual: np.ndarray) -> float:
    """Aitken's next relaxation factor from two successive residuals, within
    [``MIN_RELAXATION``, 1] (the last factor kept where the residual did not change)."""
    change = new_residual - residual
    denominator = float(change @ change)
    if denominator <= 0:
        return omega
    return float(np.clip(-omega * float(residual @ change) / denominator, MIN_RELAXATION, 1.0))
