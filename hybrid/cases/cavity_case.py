"""The ``cavity`` case: the lid-driven cavity on one finite-volume block
(:mod:`hybrid.cases.cavity`), with its centreline extrema against Ghia, Ghia & Shin (1982)."""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter


@register_case(
    "cavity",
    description="Lid-driven cavity on one finite-volume block, from rest towards the steady "
                "state; centreline extrema against Ghia, Ghia & Shin (1982) at Re = 100 "
                "and 1000",
    parameters=(
        Parameter("resolution", int, 32, "cells per side (even: the centrelines are faces)",
                  "cells", 8, 512, cli_flag="resolution"),
        Parameter("re", float, 100.0, "Reynolds number U L / nu (lid speed U, side L)", "",
                  1.0, 1e4, cli_flag="re"),
    ),
    stop_time=20.0, max_stop_time=1e5, time_unit="L/U",
    requires=("hybrid.cases.cavity",))
def cavity_case(resolution: int = 32, re: float = 100.0) -> Case:
    from hybrid.cases.cavity import cavity_scene

    if resolution % 2:
        raise ValueError(f"parameter 'resolution' = {resolution} must be even (the "
                         "centreline profiles are read on faces)")
    return cavity_scene(resolution, re).build(name="cavity",
                                              report=functools.partial(report_cavity, re=re))


def report_cavity(run_dir: Path, history: Mapping[str, np.ndarray], model: Any,
                  re: float) -> dict[str, Any]:
    """The centreline extrema (location, value) at the last time and, where Ghia et al.
    tabulate the Reynolds number, their relative errors against the table."""
    from hybrid.cases.cavity import GHIA_EXTREMA, centreline_extrema
    from hybrid.output.tables import write_quantities

    extrema = centreline_extrema(model)
    result: dict[str, Any] = {"time": float(model.time)}
    for name, (location, value) in extrema.items():
        result[f"{name}_location"] = float(location)
        result[name] = float(value)
    reference = GHIA_EXTREMA.get(int(re), {}) if float(re).is_integer() else {}
    for name, value in reference.items():
        result[f"{name}_relative_error"] = abs(result[name] - value) / abs(value)
    write_quantities(run_dir, "cavity: centreline extrema against Ghia, Ghia & Shin (1982)",
                     result)
    return result
