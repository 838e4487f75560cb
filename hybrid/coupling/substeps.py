"""Sub-cycling one model inside another's step: how many equal steps, and landing on the
step's end exactly (a sum of equal steps drifts by round-off)."""
from __future__ import annotations

import math


def substeps_within(dt: float, stable_dt: float) -> int:
    """The fewest equal steps, at least one, no longer than ``stable_dt`` that span ``dt``
    (a step a round-off longer than stable counts as stable)."""
    return max(1, int(math.ceil(dt / stable_dt * (1.0 - 1e-12))))


def advance_to(model, t_new: float, steps: int) -> None:
    """``model`` from its time to ``t_new`` in ``steps`` equal steps, each the remaining time
    over the steps left, its clock set to ``t_new`` at the end."""
    for i in range(steps):
        model.step((t_new - model.time) / (steps - i))
    model.time = t_new
