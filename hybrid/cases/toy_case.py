"""The ``toy`` case: the example model of :mod:`hybrid.cases.toy`, with its
report against the exact solutions (seconds to run)."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter


@register_case(
    "toy",
    description="Example case: heat diffusing on a periodic grid plus particles carried "
                "through the square (seconds to run; exact solution for both)",
    parameters=(
        Parameter("cells", int, 16, "grid cells per side", "cells", 4, 1024,
                  cli_flag="resolution"),
        Parameter("particles_per_side", int, 8, "particles per side of the start lattice",
                  "particles", 1, 1024),
        Parameter("diffusivity", float, 0.01, "thermal diffusivity alpha", "m^2/s", 1e-8, 10.0),
        Parameter("wind", float, 1.0, "uniform carrier speed U0 in x", "m/s", 1e-6, 100.0),
        Parameter("swirl", float, 0.2, "amplitude A of v = A sin(2 pi x / L)", "m/s",
                  0.0, 100.0),
        Parameter("nan_at_step", int, 0, "inject a NaN at this step to exercise the "
                  "instability check (0: never)", "steps", 0, 10**9),
    ),
    stop_time=1.0, max_stop_time=1e4, time_unit="s")
def toy_case(cells: int = 16, particles_per_side: int = 8, diffusivity: float = 0.01,
             wind: float = 1.0, swirl: float = 0.2, nan_at_step: int = 0) -> Case:
    from hybrid.cases.toy import ToyModel

    model = ToyModel(cells=cells, particles_per_side=particles_per_side,
                     diffusivity=diffusivity, wind=wind, swirl=swirl, nan_at_step=nan_at_step)
    return Case(name="toy", model=model, report=report_toy)


def report_toy(run_dir: Path, history: Mapping[str, np.ndarray], model: Any) -> dict[str, Any]:
    """Error of the grid's mode amplitude against exp(-2 k^2 alpha t) and of the particle
    positions against their exact trajectories."""
    k = model.wavenumber
    times = np.asarray(history["time"])
    exact = np.exp(-2.0 * k * k * model.diffusivity * times)
    error = np.abs(np.asarray(history["mode_amplitude"]) - exact)
    position_error = 0.0
    if model.x.size:
        x_exact, y_exact = model.exact_positions()
        dy = (model.y - y_exact + 0.5 * model.length) % model.length - 0.5 * model.length
        position_error = float(np.max(np.hypot(model.x - x_exact, dy)))
    lines = ["| time | mode amplitude | exact | abs. error |", "|---|---|---|---|"]
    lines += [f"| {t:.6g} | {a:.8f} | {e:.8f} | {d:.3e} |"
              for t, a, e, d in zip(times, history["mode_amplitude"], exact, error)]
    (run_dir / "report.md").write_text(
        "# toy: grid diffusion against the exact decay\n\n" + "\n".join(lines) + "\n\n"
        f"Largest particle position error at the end: {position_error:.3e}\n")
    return {"max_amplitude_error": float(error.max()) if error.size else math.nan,
            "final_position_error": position_error}
