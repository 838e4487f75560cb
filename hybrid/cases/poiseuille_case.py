"""The Poiseuille cases: the start-up channel flow by one SPH domain (``poiseuille``,
:mod:`hybrid.cases.poiseuille`) and with a finer inner domain (``poiseuille-pair``,
:mod:`hybrid.cases.poiseuille_pair`), the latter reported against the exact start-up flow."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter


def _reynolds() -> Parameter:
    return Parameter("re", float, 20.0, "Reynolds number U0 d / nu", "", 0.1, 1e4,
                     cli_flag="re")


@register_case(
    "poiseuille",
    description="Start-up Poiseuille flow between no-slip walls, periodic or with analytic "
                "inflow and outflow interfaces (paper section V)",
    parameters=(
        Parameter("resolution", int, 20, "particles across the channel (d/dx)", "particles",
                  8, 400, cli_flag="resolution"),
        _reynolds(),
        Parameter("interfaces", bool, False, "analytic in/outflow interfaces instead of a "
                  "periodic channel"),
    ),
    stop_time=2.0, max_stop_time=1e4, time_unit="d/U0",
    requires=("hybrid.cases.poiseuille",))
def poiseuille_case(resolution: int = 20, re: float = 20.0, interfaces: bool = False) -> Case:
    from hybrid.cases.poiseuille import make_poiseuille

    model, _ = make_poiseuille(resolution, re, interfaces=interfaces)
    return Case(name="poiseuille", model=model)


@register_case(
    "poiseuille-pair",
    description="Start-up Poiseuille flow in the periodic channel with a finer SPH domain "
                "over a slab across it, coupled both ways, the inner one sub-cycled (paper "
                "section V-B, Table II); the inner profile against the exact flow",
    parameters=(
        Parameter("resolution", int, 25, "particles across the channel in the outer domain "
                  "(d/dx)", "particles", 8, 400, cli_flag="resolution"),
        Parameter("inner_resolution", int, 0, "particles across the channel in the inner "
                  "domain (0: the outer's)", "particles", 0, 800),
        _reynolds(),
        Parameter("slab_width", float, 1.0, "width of the inner slab, centred at x = d "
                  "(Table II: 1)", "d", 0.1, 1.9),
    ),
    stop_time=2.0, max_stop_time=1e4, time_unit="d/U0",
    requires=("hybrid.cases.poiseuille_pair",))
def poiseuille_pair_case(resolution: int = 25, inner_resolution: int = 0, re: float = 20.0,
                         slab_width: float = 1.0) -> Case:
    from hybrid.cases.poiseuille_pair import make_poiseuille_pair

    model = make_poiseuille_pair(resolution, inner_resolution or resolution, re,
                                 slab_width=slab_width)
    return Case(name="poiseuille-pair", model=model, scene=model.scene, report=report_poiseuille_pair)


def report_poiseuille_pair(run_dir: Path, history: Mapping[str, np.ndarray],
                           model: Any) -> dict[str, Any]:
    """The inner domain's velocity profile across the middle of the slab (MLS of its fluid
    and ghosts) against the exact start-up flow at the last time."""
    from hybrid.coupling.mls import probe_velocity
    from hybrid.output.plotting import pyplot, save_figure
    from hybrid.output.tables import write_quantities

    exact = model.coarse.exact
    heights = np.linspace(0.05, 0.95, 19)
    computed = np.array([probe_velocity(model.fine, 1.0, y)[0] for y in heights])
    reference = exact.velocity(heights, model.time)
    scale = max(float(np.max(np.abs(reference))), 1e-300)
    result = {
        "time": float(model.time),
        "centre_velocity": float(probe_velocity(model.fine, 1.0, 0.5)[0]),
        "exact_centre_velocity": float(exact.velocity(np.array([0.5]), model.time)[0]),
        "profile_error_relative_max": float(np.max(np.abs(computed - reference)) / scale),
    }
    plt = pyplot()
    figure, axis = plt.subplots(figsize=(5.0, 4.0))
    axis.plot(computed, heights, "o", markersize=3, label="inner domain, x = 1")
    axis.plot(reference, heights, "k-", label="exact start-up flow")
    axis.set_xlabel("u / U0")
    axis.set_ylabel("y / d")
    axis.legend()
    save_figure(figure, run_dir / "report.png")
    write_quantities(run_dir, "Poiseuille with an inner domain: profile against the exact "
                     "start-up flow", result)
    return result
