"""The ``taylor-green`` case: the periodic vortex of :mod:`hybrid.cases.taylor_green`,
with its report against the exact decaying vortex."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter


@register_case(
    "taylor-green",
    description="Taylor-Green vortex on the periodic unit square with delta-SPH and particle "
                "shifting (paper section IV, case A); error against the exact decaying vortex",
    parameters=(
        Parameter("resolution", int, 32, "particles per side of the square", "particles",
                  8, 1024, cli_flag="resolution"),
        Parameter("re", float, 100.0, "Reynolds number U P / nu (P: side of the square)", "",
                  1.0, 1e5, cli_flag="re"),
    ),
    stop_time=1.0, max_stop_time=1e4, time_unit="P/U",
    requires=("hybrid.cases.taylor_green", "hybrid.sph.model"))
def taylor_green_case(resolution: int = 32, re: float = 100.0) -> Case:
    from hybrid.cases.taylor_green import make_taylor_green

    return Case(name="taylor-green", model=make_taylor_green(nx=resolution, re=re),
                report=report_taylor_green)


def report_taylor_green(run_dir: Path, history: Mapping[str, np.ndarray],
                        model: Any) -> dict[str, Any]:
    """Velocity error of the final state against the exact vortex, and the kinetic-energy
    decay rate fitted over the run against the exact one (``2 nu k^2`` for the velocity,
    twice that for the energy)."""
    from hybrid.output.tables import write_quantities

    exact = model.exact
    fluid = fluid_particles(model)
    sample = exact.sample(fluid.x, fluid.y, float(model.time))
    error = np.hypot(fluid.fields["u"] - sample.u, fluid.fields["v"] - sample.v)
    exact_speed = np.hypot(sample.u, sample.v)
    result: dict[str, Any] = {
        "time": float(model.time),
        "velocity_l2_relative_error": float(np.sqrt(np.sum(error ** 2)
                                                    / max(np.sum(exact_speed ** 2), 1e-300))),
        "velocity_linf_relative_error": float(error.max() / max(exact_speed.max(), 1e-300)),
        "decay_rate_exact": float(exact.decay_rate),
    }
    times = np.asarray(history["time"], dtype=float)
    energy = np.asarray(history.get("kinetic_energy", np.zeros(0)), dtype=float)
    if energy.size >= 2 and times[-1] > times[0] and np.all(energy > 0):
        slope = np.polyfit(times, np.log(energy), 1)[0]
        result["decay_rate_fitted"] = float(-0.5 * slope)
        result["decay_rate_relative_error"] = float(abs(-0.5 * slope - exact.decay_rate)
                                                    / exact.decay_rate)
        _plot_energy_decay(run_dir / "report.png", times, energy, exact.decay_rate)
    write_quantities(run_dir, "taylor-green: error against the exact solution", result)
    return result


def fluid_particles(model: Any) -> Any:
    """The model's SPH output set restricted to fluid particles (kind 0)."""
    from hybrid.protocol import ParticleOutput

    record = next(r for r in model.output_fields().values() if isinstance(r, ParticleOutput))
    keep = np.asarray(record.fields["kind"]) == 0 if "kind" in record.fields else \
        np.ones(np.size(record.x), dtype=bool)
    return ParticleOutput(np.asarray(record.x)[keep], np.asarray(record.y)[keep],
                          {k: np.asarray(v)[keep] for k, v in record.fields.items()})


def _plot_energy_decay(path: Path, times: np.ndarray, energy: np.ndarray, rate: float) -> None:
    from hybrid.output.plotting import pyplot, save_figure

    plt = pyplot()
    figure, axis = plt.subplots(figsize=(5.0, 3.5))
    axis.semilogy(times, energy / energy[0], "o", markersize=3, label="SPH")
    axis.semilogy(times, np.exp(-2.0 * rate * (times - times[0])), "-", label="exact")
    axis.set_xlabel("time")
    axis.set_ylabel("kinetic energy / initial")
    axis.legend()
    axis.grid(True, alpha=0.3)
    save_figure(figure, path)
