"""The case registry: named, documented, validated set-ups that ``hybrid run`` builds.

A :class:`CaseSpec` lists its typed parameters (default, allowed range, unit, help), how to
build the model from them, the default stop time and an optional ``report(run_dir, history)``
or ``report(run_dir, history, model)`` writing case-specific tables and figures after a run
and returning the figures for ``results.json``. Specs are light; the solver modules are
imported only inside ``build`` and ``report``, so ``hybrid list`` and ``hybrid --help``
stay fast.

To add a case: write ``build(**parameters) -> Model`` (optionally
``report(run_dir, history, model) -> dict`` and ``instability_bounds(model) -> {diagnostic:
(lower, upper)}``) and append a :class:`CaseSpec` to ``_CASES``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

_TYPE_NAMES = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}


@dataclass(frozen=True)
class Parameter:
    """A typed case parameter. ``minimum``/``maximum`` are inclusive; ``choices`` limits a
    string parameter."""

    name: str
    kind: type
    default: Any
    help: str
    unit: str = ""
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    cli_flag: str | None = None

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        low = "-inf" if self.minimum is None else f"{self.minimum:g}"
        high = "inf" if self.maximum is None else f"{self.maximum:g}"
        return f"[{low}, {high}]"

    def describe(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.help}{unit}; default {self.default!r}, allowed {self.range_text()}"

    def convert(self, value: Any) -> Any:
        """The value as this parameter's type; a string (from the command line) is parsed."""
        kind_text = _TYPE_NAMES.get(self.kind, self.kind.__name__)
        fail = ValueError(f"parameter {self.name!r} = {value!r} must be {kind_text}, allowed "
                          f"{self.range_text()}")
        if self.kind is bool:
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on"):
                return True
            if isinstance(value, str) and value.lower() in ("false", "0", "no", "off"):
                return False
            raise fail
        if self.kind is int:
            if isinstance(value, (bool, np.bool_)):
                raise fail
            if isinstance(value, (int, np.integer)):
                return int(value)
            if isinstance(value, str):
                try:
                    return int(value.strip())
                except ValueError:
                    raise fail from None
            if isinstance(value, (float, np.floating)) and float(value).is_integer():
                return int(value)
            raise fail
        if self.kind is float:
            if isinstance(value, (bool, np.bool_)):
                raise fail
            if isinstance(value, (int, float, np.integer, np.floating)):
                return float(value)
            if isinstance(value, str):
                try:
                    return float(value.strip())
                except ValueError:
                    raise fail from None
            raise fail
        if self.kind is str:
            if isinstance(value, str):
                return value
            raise fail
        raise TypeError(f"parameter {self.name!r} has unsupported kind {self.kind!r}")

    def validate(self, value: Any) -> Any:
        """Convert and range-check ``value``; ``ValueError`` naming the parameter, its
        value and the allowed range otherwise."""
        converted = self.convert(value)
        unit = f" {self.unit}" if self.unit else ""
        if self.kind is float and not math.isfinite(converted):
            raise ValueError(f"parameter {self.name!r} = {value!r} is not finite; allowed "
                             f"{self.range_text()}{unit}")
        if self.kind in (int, float):
            if (self.minimum is not None and converted < self.minimum) or \
                    (self.maximum is not None and converted > self.maximum):
                raise ValueError(f"parameter {self.name!r} = {value!r} is outside the allowed "
                                 f"range {self.range_text()}{unit}")
        if self.choices is not None and converted not in self.choices:
            raise ValueError(f"parameter {self.name!r} = {value!r} is not allowed; allowed "
                             f"{self.range_text()}")
        return converted


@dataclass(frozen=True)
class CaseSpec:
    """A named set-up: parameters, a model builder, a default stop time, a report."""

    name: str
    description: str
    parameters: tuple[Parameter, ...]
    build: Callable[..., Any]
    default_stop_time: float
    max_stop_time: float = 1e6
    time_unit: str = ""
    report: Callable[..., Mapping[str, Any] | None] | None = None
    instability_bounds: Callable[[Any], Mapping[str, tuple[float | None, float | None]]] | \
        None = None

    def bounds_for(self, model: Any) -> dict[str, tuple[float | None, float | None]]:
        """Diagnostic bounds beyond which a run of this model is declared unstable."""
        return dict(self.instability_bounds(model)) if self.instability_bounds else {}

    def parameter(self, name: str) -> Parameter:
        for parameter in self.parameters:
            if parameter.name == name:
                return parameter
        known = ", ".join(p.name for p in self.parameters) or "none"
        raise ValueError(f"case {self.name!r} has no parameter {name!r}; its parameters are: "
                         f"{known}")

    def defaults(self) -> dict[str, Any]:
        return {parameter.name: parameter.default for parameter in self.parameters}

    def validate(self, values: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """All parameters (defaults filled in) converted and range-checked."""
        values = dict(values or {})
        for name in values:
            self.parameter(name)
        return {parameter.name: parameter.validate(values.get(parameter.name,
                                                              parameter.default))
                for parameter in self.parameters}

    def validate_stop_time(self, value: Any) -> float:
        """The stop time, range-checked against (0, max_stop_time]."""
        stop = Parameter("t_end", float, self.default_stop_time, "stop time", self.time_unit,
                         minimum=0.0, maximum=self.max_stop_time)
        converted = stop.validate(value)
        if converted <= 0.0:
            raise ValueError(f"parameter 't_end' = {value!r} is outside the allowed range "
                             f"(0, {self.max_stop_time:g}]")
        return converted

    def build_model(self, values: Mapping[str, Any] | None = None) -> Any:
        """Validate the parameters, then build the model."""
        return self.build(**self.validate(values))


# ---- toy: the example case --------------------------------------------------------------------
def _write_quantities(run_dir: Path, title: str, result: Mapping[str, float]) -> None:
    """``report.md``: a title and a table of the report's quantities."""
    lines = ["| quantity | value |", "|---|---|"]
    lines += [f"| {key} | {value:.6g} |" for key, value in result.items()]
    (run_dir / "report.md").write_text(f"# {title}\n\n" + "\n".join(lines) + "\n")


def _pyplot():
    """matplotlib's pyplot on the file-only backend (reports never open a window)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _build_toy(cells: int, particles_per_side: int, diffusivity: float, wind: float,
               swirl: float, nan_at_step: int) -> Any:
    from hybrid.cases.toy import ToyModel

    return ToyModel(cells=cells, particles_per_side=particles_per_side,
                    diffusivity=diffusivity, wind=wind, swirl=swirl, nan_at_step=nan_at_step)


def _report_toy(run_dir: Path, history: Mapping[str, np.ndarray], model: Any) -> dict[str, Any]:
    """Error of the grid's mode amplitude against exp(-2 k^2 alpha t) and of the particle
    positions against their exact trajectories."""
    k = model.wavenumber
    times = np.asarray(history["time"])
    exact = np.exp(-2.0 * k * k * model.diffusivity * times)
    error = np.abs(np.asarray(history["mode_amplitude"]) - exact)
    x_exact, y_exact = model.exact_positions()
    position_error = float(np.max(np.hypot(model.x - x_exact,
                                           _periodic_difference(model.y - y_exact,
                                                                model.length))))\
        if model.x.size else 0.0
    lines = ["| time | mode amplitude | exact | abs. error |", "|---|---|---|---|"]
    lines += [f"| {t:.6g} | {a:.8f} | {e:.8f} | {d:.3e} |"
              for t, a, e, d in zip(times, history["mode_amplitude"], exact, error)]
    (run_dir / "report.md").write_text(
        "# toy: grid diffusion against the exact decay\n\n" + "\n".join(lines) + "\n\n"
        f"Largest particle position error at the end: {position_error:.3e}\n")
    return {"max_amplitude_error": float(error.max()) if error.size else math.nan,
            "final_position_error": position_error}


def _periodic_difference(delta: np.ndarray, length: float) -> np.ndarray:
    return (delta + 0.5 * length) % length - 0.5 * length


# ---- taylor-green ------------------------------------------------------------------------------
def _build_taylor_green(resolution: int, re: float) -> Any:
    from hybrid.cases.taylor_green import make_taylor_green

    return make_taylor_green(nx=resolution, re=re)


def _report_taylor_green(run_dir: Path, history: Mapping[str, np.ndarray],
                         model: Any) -> dict[str, Any]:
    """Velocity error of the final state against the exact vortex, and the kinetic-energy
    decay rate fitted over the run against the exact one (``2 nu k^2`` for the velocity,
    twice that for the energy)."""
    exact = model.exact
    fluid = _fluid_particles(model)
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
    _write_quantities(run_dir, "taylor-green: error against the exact solution", result)
    return result


def _taylor_green_bounds(model: Any) -> dict[str, tuple[float | None, float | None]]:
    # Past half the sound speed the weakly compressible model no longer holds: a blow-up.
    # Bounds on the velocity arrays are checked without computing any diagnostic.
    limit = 0.5 * float(model.params.c0)
    return {"u": (-limit, limit), "v": (-limit, limit)}


def _fluid_particles(model: Any) -> Any:
    """The SPH output set restricted to fluid particles."""
    from hybrid.protocol import ParticleOutput
    from hybrid.sph.kinds import FLUID

    record = next(r for r in model.output_fields().values() if isinstance(r, ParticleOutput))
    keep = np.asarray(record.fields["kind"]) == FLUID if "kind" in record.fields else \
        np.ones(np.size(record.x), dtype=bool)
    return ParticleOutput(np.asarray(record.x)[keep], np.asarray(record.y)[keep],
                          {k: np.asarray(v)[keep] for k, v in record.fields.items()})


def _plot_energy_decay(path: Path, times: np.ndarray, energy: np.ndarray, rate: float) -> None:
    plt = _pyplot()

    figure, axis = plt.subplots(figsize=(5.0, 3.5))
    axis.semilogy(times, energy / energy[0], "o", markersize=3, label="SPH")
    axis.semilogy(times, np.exp(-2.0 * rate * (times - times[0])), "-", label="exact")
    axis.set_xlabel("time")
    axis.set_ylabel("kinetic energy / initial")
    axis.legend()
    axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


# ---- standing waves ----------------------------------------------------------------------------
# the names of hybrid.sph.kernels.KERNELS, spelled out so that listing the cases does not
# import the compiled kernels (a test keeps the two equal)
SPH_KERNEL_NAMES = ("gaussian", "wendland_c2", "wendland_c4")


def _smoothing_parameters(prefix: str = "") -> tuple[Parameter, Parameter]:
    """The SPH smoothing length over spacing and the kernel, as the wave cases take them.
    The range is the union of the kernels' ranges (gaussian 0.9-2, Wendland from 1.3 or
    1.5 to 3); the chosen kernel's own range is checked when the case is built."""
    return (Parameter(f"{prefix}h_over_dx", float, 2.0, "SPH smoothing length over spacing "
                      "(within the kernel's own range)", "", 0.9, 3.0),
            Parameter(f"{prefix}kernel", str, "wendland_c2", "SPH kernel", choices=SPH_KERNEL_NAMES))


def _build_standing_wave_fv(resolution: int, re: float, fv_cells: int, fv_refinement: int,
                            sph_h_over_dx: float, sph_kernel: str) -> Any:
    from hybrid.cases.standing_wave_fv import make_standing_wave_fv

    return make_standing_wave_fv(resolution, re, fv_cells if fv_cells > 0 else None,
                                 fv_refinement=fv_refinement, sph_h_over_dx=sph_h_over_dx,
                                 sph_kernel=sph_kernel)


def _build_standing_wave(resolution: int, re: float, h_over_dx: float, kernel: str) -> Any:
    from hybrid.cases.standing_wave import make_standing_wave

    return make_standing_wave(resolution, re, h_over_dx=h_over_dx, kernel=kernel).model


def _report_standing_wave(run_dir: Path, history: Mapping[str, np.ndarray],
                          model: Any) -> dict[str, Any]:
    """Kinetic energy and enstrophy histories against the linearised viscous reference."""
    from hybrid.solutions.standing_wave import StandingWaveReference

    setup = model.setup if hasattr(model, "setup") else model.standing_wave
    times = np.asarray(history["time"], dtype=float)
    energy = np.asarray(history["kinetic_energy"], dtype=float)
    enstrophy = np.asarray(history["enstrophy"], dtype=float)
    reference = StandingWaveReference(setup.re, depth=setup.depth, wavelength=setup.wavelength,
                                      gravity=setup.gravity, amplitude=setup.amplitude)
    ref_energy = reference.normalised_kinetic_energy(times)
    ref_enstrophy = reference.enstrophy(times)
    normalised = energy / energy[0]
    result = {
        "time": float(times[-1]),
        "kinetic_energy_error_percent": float(100.0 * np.sqrt(np.sum((normalised - ref_energy) ** 2)
                                                              / np.sum(ref_energy ** 2))),
        "enstrophy_error_percent": float(100.0 * np.sqrt(np.sum((enstrophy - ref_enstrophy) ** 2)
                                                         / max(np.sum(ref_enstrophy ** 2), 1e-300))),
    }
    plt = _pyplot()

    figure, axes = plt.subplots(2, 1, figsize=(7.0, 5.5), sharex=True)
    axes[0].plot(times, normalised, "o-", markersize=2, label="computed")
    axes[0].plot(times, ref_energy, "k-", label="linearised reference")
    axes[0].set_ylabel("E_k / E_k(0)")
    axes[1].plot(times, enstrophy, "o-", markersize=2, label="computed")
    axes[1].plot(times, ref_enstrophy, "k-", label="linearised reference")
    axes[1].set_ylabel("enstrophy")
    axes[1].set_xlabel("t sqrt(g / lambda)")
    axes[0].legend()
    figure.tight_layout()
    figure.savefig(run_dir / "report.png", dpi=110)
    plt.close(figure)
    _write_quantities(run_dir, "standing wave: error against the linearised viscous reference",
                      result)
    return result


def _standing_wave_bounds(model: Any) -> dict[str, tuple[float | None, float | None]]:
    sph = getattr(model, "sph", model)
    limit = 0.5 * float(sph.params.c0)
    prefix = "sph." if sph is not model else ""
    return {prefix + "u": (-limit, limit), prefix + "v": (-limit, limit)}


def _build_standing_wave_pair(resolution: int, lower_resolution: int, re: float,
                              interface_level: float, seeding: bool, h_over_dx: float,
                              kernel: str) -> Any:
    from hybrid.cases.standing_wave import make_standing_wave_pair

    pair = make_standing_wave_pair(resolution, lower_resolution or resolution, re, interface_level,
                                   manage_filling=seeding, h_over_dx=h_over_dx, kernel=kernel)
    pair.coupled.setup = pair.upper.setup
    return pair.coupled


def _pair_bounds(model: Any) -> dict[str, tuple[float | None, float | None]]:
    """Half of each domain's sound speed, for the velocities of a coupled SPH pair."""
    bounds: dict[str, tuple[float | None, float | None]] = {}
    for name, domain in model.domains:
        limit = 0.5 * float(domain.params.c0)
        bounds[f"{name}.u"] = (-limit, limit)
        bounds[f"{name}.v"] = (-limit, limit)
    return bounds


# ---- poiseuille --------------------------------------------------------------------------------
def _build_poiseuille(resolution: int, re: float, interfaces: bool) -> Any:
    from hybrid.cases.poiseuille import make_poiseuille

    model, _ = make_poiseuille(resolution, re, interfaces=interfaces)
    return model


def _build_poiseuille_pair(resolution: int, inner_resolution: int, re: float,
                           slab_width: float) -> Any:
    from hybrid.cases.poiseuille_pair import make_poiseuille_pair

    return make_poiseuille_pair(resolution, inner_resolution or resolution, re,
                                slab_width=slab_width)


def _report_poiseuille_pair(run_dir: Path, history: Mapping[str, np.ndarray],
                            model: Any) -> dict[str, Any]:
    """The inner domain's velocity profile across the middle of the slab (MLS of its fluid
    and ghosts) against the exact start-up flow at the last time."""
    from hybrid.coupling.mls import probe_velocity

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
    plt = _pyplot()

    figure, axis = plt.subplots(figsize=(5.0, 4.0))
    axis.plot(computed, heights, "o", markersize=3, label="inner domain, x = 1")
    axis.plot(reference, heights, "k-", label="exact start-up flow")
    axis.set_xlabel("u / U0")
    axis.set_ylabel("y / d")
    axis.legend()
    figure.tight_layout()
    figure.savefig(run_dir / "report.png", dpi=110)
    plt.close(figure)
    _write_quantities(run_dir, "Poiseuille with an inner domain: profile against the exact "
                      "start-up flow", result)
    return result


_WAVE_REYNOLDS = Parameter("re", float, 500.0, "Reynolds number lambda sqrt(g lambda) / nu", "",
                           10.0, 1e5, cli_flag="re")
_WAVE_OUTPUT = dict(max_stop_time=1e4, time_unit="sqrt(lambda/g)", report=_report_standing_wave,
                    instability_bounds=_standing_wave_bounds)

_CASES: tuple[CaseSpec, ...] = (
    CaseSpec(
        name="toy",
        description="Example case: heat diffusing on a periodic grid plus particles carried "
                    "through the square (seconds to run; exact solution for both)",
        parameters=(
            Parameter("cells", int, 16, "grid cells per side", "cells", 4, 1024,
                      cli_flag="resolution"),
            Parameter("particles_per_side", int, 8, "particles per side of the start lattice",
                      "particles", 1, 1024),
            Parameter("diffusivity", float, 0.01, "thermal diffusivity alpha", "m^2/s",
                      1e-8, 10.0),
            Parameter("wind", float, 1.0, "uniform carrier speed U0 in x", "m/s", 1e-6, 100.0),
            Parameter("swirl", float, 0.2, "amplitude A of v = A sin(2 pi x / L)", "m/s",
                      0.0, 100.0),
            Parameter("nan_at_step", int, 0, "inject a NaN at this step to exercise the "
                      "instability check (0: never)", "steps", 0, 10**9),
        ),
        build=_build_toy, default_stop_time=1.0, max_stop_time=1e4, time_unit="s",
        report=_report_toy),
    CaseSpec(
        name="taylor-green",
        description="Taylor-Green vortex on the periodic unit square with delta-SPH and "
                    "particle shifting (paper section IV, case A); error against the exact "
                    "decaying vortex",
        parameters=(
            Parameter("resolution", int, 32, "particles per side of the square",
                      "particles", 8, 1024, cli_flag="resolution"),
            Parameter("re", float, 100.0, "Reynolds number U P / nu (P: side of the square)",
                      "", 1.0, 1e5,
                      cli_flag="re"),
        ),
        build=_build_taylor_green, default_stop_time=1.0, max_stop_time=1e4,
        time_unit="P/U", report=_report_taylor_green,
        instability_bounds=_taylor_green_bounds),
    CaseSpec(
        name="standing-wave-fv",
        description="Standing gravity wave: SPH near the free surface coupled both ways with "
                    "the FV solver in the bulk (paper section VI-B); energy and enstrophy "
                    "against the linearised viscous reference",
        parameters=(
            Parameter("resolution", int, 25, "SPH particles per wavelength (lambda/dx)",
                      "particles", 25, 400, cli_flag="resolution"),
            _WAVE_REYNOLDS,
            Parameter("fv_cells", int, 0, "FV cells per wavelength (0: the SPH resolution)",
                      "cells", 0, 1024),
            Parameter("fv_refinement", int, 1, "refinement of a finer FV block over the overlap "
                      "(1: none)", "", 1, 4),
            *_smoothing_parameters("sph_"),
        ),
        build=_build_standing_wave_fv, default_stop_time=10.0, **_WAVE_OUTPUT),
    CaseSpec(
        name="standing-wave",
        description="Standing gravity wave by SPH over the whole depth (free surface, free-slip "
                    "bottom); energy and enstrophy against the linearised viscous reference",
        parameters=(
            Parameter("resolution", int, 25, "particles per wavelength (lambda/dx)",
                      "particles", 8, 400, cli_flag="resolution"),
            _WAVE_REYNOLDS,
            *_smoothing_parameters(),
        ),
        build=_build_standing_wave, default_stop_time=10.0, **_WAVE_OUTPUT),
    CaseSpec(
        name="standing-wave-pair",
        description="Standing gravity wave by two SPH domains, the upper one with the free "
                    "surface, coupled both ways through interface bands, the finer one "
                    "sub-cycled (paper section VI-A, Tables III and IV); energy and enstrophy "
                    "against the linearised viscous reference",
        parameters=(
            Parameter("resolution", int, 25, "particles per wavelength of the upper domain "
                      "(lambda/dx)", "particles", 8, 400, cli_flag="resolution"),
            Parameter("lower_resolution", int, 0, "particles per wavelength of the lower "
                      "domain (0: the upper's); the two lattices must share the interface line",
                      "particles", 0, 400),
            Parameter("re", float, 1500.0, "Reynolds number lambda sqrt(g lambda) / nu", "",
                      10.0, 1e5, cli_flag="re"),
            Parameter("interface_level", float, -0.25, "height of the interface line (the "
                      "surface at 0, the bottom at -lambda/2), moved to the coarser lattice",
                      "lambda", -0.4, -0.1),
            Parameter("seeding", bool, False, "removal, seeding and packing in the bands "
                      "(Table IV; off: Table III)"),
            *_smoothing_parameters(),
        ),
        build=_build_standing_wave_pair, default_stop_time=10.0, max_stop_time=1e4,
        time_unit="sqrt(lambda/g)", report=_report_standing_wave,
        instability_bounds=_pair_bounds),
    CaseSpec(
        name="poiseuille",
        description="Start-up Poiseuille flow between no-slip walls, periodic or with analytic "
                    "inflow and outflow interfaces (paper section V)",
        parameters=(
            Parameter("resolution", int, 20, "particles across the channel (d/dx)",
                      "particles", 8, 400, cli_flag="resolution"),
            Parameter("re", float, 20.0, "Reynolds number U0 d / nu", "", 0.1, 1e4,
                      cli_flag="re"),
            Parameter("interfaces", bool, False, "analytic in/outflow interfaces instead of "
                      "a periodic channel"),
        ),
        build=_build_poiseuille, default_stop_time=2.0, max_stop_time=1e4,
        time_unit="d/U0", instability_bounds=_taylor_green_bounds),
    CaseSpec(
        name="poiseuille-pair",
        description="Start-up Poiseuille flow in the periodic channel with a finer SPH domain "
                    "over a slab across it, coupled both ways, the inner one sub-cycled "
                    "(paper section V-B, Table II); the inner profile against the exact flow",
        parameters=(
            Parameter("resolution", int, 25, "particles across the channel in the outer "
                      "domain (d/dx)", "particles", 8, 400, cli_flag="resolution"),
            Parameter("inner_resolution", int, 0, "particles across the channel in the inner "
                      "domain (0: the outer's)", "particles", 0, 800),
            Parameter("re", float, 20.0, "Reynolds number U0 d / nu", "", 0.1, 1e4,
                      cli_flag="re"),
            Parameter("slab_width", float, 1.0, "width of the inner slab, centred at x = d "
                      "(Table II: 1)", "d", 0.1, 1.9),
        ),
        build=_build_poiseuille_pair, default_stop_time=2.0, max_stop_time=1e4,
        time_unit="d/U0", report=_report_poiseuille_pair,
        instability_bounds=_pair_bounds),
)


def available(spec: CaseSpec) -> tuple[bool, str]:
    """Whether the case's solver modules exist in this installation (and why not)."""
    import importlib.util

    modules = {"taylor-green": ("hybrid.cases.taylor_green", "hybrid.sph.model"),
               "standing-wave-fv": ("hybrid.cases.standing_wave_fv", "hybrid.fv.layout"),
               "standing-wave": ("hybrid.cases.standing_wave",),
               "poiseuille": ("hybrid.cases.poiseuille",)}
    for module in modules.get(spec.name, ()):
        if importlib.util.find_spec(module) is None:
            return False, f"needs {module}, which is not installed"
    return True, ""


def case_names(include_unavailable: bool = False) -> list[str]:
    return [spec.name for spec in _CASES if include_unavailable or available(spec)[0]]


def list_cases(include_unavailable: bool = False) -> list[CaseSpec]:
    """The registered cases (those whose optional dependencies are missing only when
    ``include_unavailable``)."""
    return [spec for spec in _CASES if include_unavailable or available(spec)[0]]


def get_case(name: str) -> CaseSpec:
    """The case called ``name``; ``ValueError`` listing the known cases otherwise."""
    for spec in _CASES:
        if spec.name == name:
            ok, why = available(spec)
            if not ok:
                raise ValueError(f"case {name!r} is not available: {why}")
            return spec
    raise ValueError(f"case = {name!r} is not a known case; known cases: "
                     f"{', '.join(case_names())}")


def cli_flags(specs: Sequence[CaseSpec] | None = None) -> dict[str, list[tuple[str, Parameter]]]:
    """Command-line flags (``resolution``, ``re``) and the case parameters they set."""
    flags: dict[str, list[tuple[str, Parameter]]] = {}
    for spec in specs if specs is not None else _CASES:
        for parameter in spec.parameters:
            if parameter.cli_flag:
                flags.setdefault(parameter.cli_flag, []).append((spec.name, parameter))
    return flags
