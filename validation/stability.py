"""Stability stress matrix: long runs, Reynolds numbers, time steps, disorder, a draining band.

Every row runs through :class:`hybrid.simulation.Simulation` with an
:class:`~hybrid.simulation.callbacks.InstabilityCheck` after every step (the bounds of the
case in :mod:`hybrid.cases.registry`: ``|u|, |v| < c0 / 2``) that writes the last good state
to ``DIR/rows/<row>/last_good.h5`` before stopping. Each row ends in one of

* ``stable``: the run reached its end time and its state is finite;
* ``refused``: the set-up refused the parameters before any step (``ValueError``);
* ``stopped``: the instability check raised its diagnosis and the last good state is on disk.

Rows (full run; ``--quick`` runs every row smaller and shorter):

* Taylor-Green (periodic SPH, Re = 100) to 10 decay times ``1 / (2 nu k^2)``;
* the standing wave with two SPH domains and with SPH over FV, over 50 periods ``2 pi / w``;
* Taylor-Green at Re = 50, 500, 5000;
* Taylor-Green at acoustic CFL 0.5, 1.0, 1.5, 2.5, 4.0 with the adaptive step (4.0 is above
  ``CFL_MAX_STABLE`` and refused), a fixed step at 0.9 and 2 times the stability limit
  (the second refused by ``SPHParameters``), a step twice the limit handed to
  ``SPHModel.step`` (refused), and CFL 4.0 with the acceptance check lifted, which shows
  what the refusal prevents (expected: stopped with a diagnosis);
* Taylor-Green from a lattice displaced at random by up to 10 % of dx (seeded);
* Poiseuille between analytic inflow and outflow interfaces for 100 flow-through times
  ``L / U_bulk`` (``U_bulk = 2 U0 / 3``) at d/dx = 10 and 16: the inflow band drains into
  the fluid every step and is seeded and packed;
* the SPH-FV channel (:mod:`hybrid.cases.channel_sph_fv`, 20 per width) on the old
  defaults of the coupling (extrapolated time coupling, first-order fringe fit), which
  blows up without producing a NaN: a row that must end ``stopped`` by the weakly
  compressible watch (``expected``).

Columns: case, parameter, outcome, time reached, ``max_density_variation``
(max over the run of ``max |rho / rho0 - 1|`` of the fluid particles; the standing waves'
includes the hydrostatic compression, about ``g H / c0^2 = 0.01``), ``energy_drift``, the
kinetic-energy error against the expected energy as a fraction of the initial energy
(Taylor-Green: ``E / E(0) - exp(-4 nu k^2 t)`` at the end; standing waves: the largest
``E_k / E_k(0)`` over the last half period, which holds one energy peak, minus that of the
linearised viscous reference; Poiseuille, which starts at rest: ``E / E_exact - 1`` with the
exact start-up field at the particles), ``energy_ratio_to_expected`` (computed over expected
energy at the end: after many decay times the expected energy is nearly zero and this ratio
measures the noise floor, not a drift), wall time (a shared 2-core machine: noisy) and the
message. A row that ends with any other exception is ``error`` (the message names it; the
check's abort hook still saves the last good state).

``results.json``: ``stress_rows`` (the rows), ``stress_silent_failures`` (rows whose state
holds NaN or inf without a diagnosis, or stopped without a last state on disk: must be 0),
``stress_unexpected_outcomes`` (rows that declare an ``expected`` outcome and ended
otherwise: must be 0), ``stress_stable_count``, ``stress_refused_count``, ``stress_stopped_count``,
``stress_error_count``; ``stability.md`` / ``stability.csv``, ``stability.png``.

    python validation/stability.py --out out/stability            # about 10-30 min
    python validation/stability.py --quick --out out/stability_quick
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.output.tables import write_results, write_table
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

OUTCOMES = ("stable", "refused", "stopped", "error")
FLOW_THROUGH_FRACTION = 2.0 / 3.0  # bulk speed of the Poiseuille profile over U0


# ---- the rows --------------------------------------------------------------------------------
def stress_rows(quick: bool, out: Path) -> list[dict[str, Any]]:
    """Every row of the matrix as a plain (picklable) description."""
    tg_nx_long = 16 if quick else 48
    tg_nx = 16 if quick else 32
    tg_t = 0.5 if quick else 5.0
    decay_times = 1.0 if quick else 10.0
    wave_resolution = 25 if quick else 50
    periods = 1.0 if quick else 50.0
    poiseuille_resolutions = (8,) if quick else (10, 16)
    flow_throughs = 2.0 if quick else 100.0
    rows: list[dict[str, Any]] = []

    def add(case: str, parameter: str, builder: str, t_end: float | None = None,
            expected: str | None = None, **options):
        slug = f"{len(rows):02d}_{case}_{parameter}".replace(" ", "").replace("=", "")
        slug = "".join(c if c.isalnum() or c in "._-" else "_" for c in slug)
        rows.append({"case": case, "parameter": parameter, "builder": builder,
                     "t_end": t_end, "options": options, "directory": str(out / "rows" / slug),
                     "expected": expected})

    re_tg = 100.0
    add("taylor-green", f"{decay_times:g} decay times, nx={tg_nx_long}", "taylor_green",
        decay_times=decay_times, nx=tg_nx_long, re=re_tg)
    # the Reynolds numbers of the paper's two-domain (1500) and SPH-FV (500) standing waves
    add("standing-wave two SPH domains", f"{periods:g} periods, lambda/dx={wave_resolution}",
        "wave_pair", periods=periods, resolution=wave_resolution, re=1500.0)
    add("standing-wave SPH-FV", f"{periods:g} periods, lambda/dx={wave_resolution}", "wave_fv",
        periods=periods, resolution=wave_resolution, re=500.0)
    # long rows first: the sweep hands rows out in order
    for resolution in poiseuille_resolutions:
        add("poiseuille interfaces", f"{flow_throughs:g} flow-through times, d/dx={resolution}",
            "poiseuille", flow_throughs=flow_throughs, resolution=resolution, re=20.0)
    # the old SPH-FV defaults on a flow through the interface: no NaN, the watch must stop it
    add("channel SPH-FV", "old defaults, 20 per width", "channel_fv", 2.0, expected="stopped",
        cells_per_width=20, time_coupling="extrapolated", mls_order=1, coupling_iterations=1,
        ghost_order=1, pressure_level="sph")
    for re in (50.0, 500.0, 5000.0):
        add("taylor-green", f"Re={re:g}", "taylor_green", tg_t, nx=tg_nx, re=re)
    for cfl in (0.5, 1.0, 1.5, 2.5, 4.0):
        add("taylor-green", f"cfl={cfl:g} adaptive", "taylor_green", tg_t, nx=tg_nx, re=re_tg,
            cfl=cfl)
    add("taylor-green", "fixed dt=0.9 limit", "taylor_green", tg_t, nx=tg_nx, re=re_tg,
        fixed_dt_fraction=0.9)
    add("taylor-green", "fixed dt=2 limit", "taylor_green", tg_t, nx=tg_nx, re=re_tg,
        fixed_dt_fraction=2.0)
    add("taylor-green", "step(dt=2 limit)", "explicit_step", nx=tg_nx, re=re_tg,
        dt_fraction=2.0)
    add("taylor-green", "cfl=4 acceptance lifted", "taylor_green", tg_t, nx=tg_nx, re=re_tg,
        cfl=4.0, lift_cfl_check=True)
    add("taylor-green", "10% dx random displacement", "taylor_green", tg_t, nx=tg_nx, re=re_tg,
        perturbation=0.1, seed=12345)
    return rows


# ---- building a row's model ------------------------------------------------------------------
def _sph_models(model: Any) -> list[Any]:
    """The SPH domains inside a model (itself, a coupled pair's two, SPH-FV's one)."""
    if hasattr(model, "particles"):
        return [model]
    if hasattr(model, "coarse") and hasattr(model, "fine"):
        return [model.coarse, model.fine]
    return [model.sph]


def _build(row: dict[str, Any]) -> tuple[Any, float, dict[str, Any]]:
    """The model, its end time and what the metrics need (a ``ValueError`` is a refusal)."""
    builder = row["builder"]
    options = dict(row["options"])
    if builder in ("taylor_green", "explicit_step"):
        from hybrid.cases.taylor_green import make_taylor_green

        overrides = {key: options[key] for key in ("cfl", "perturbation", "seed") if key in options}
        fraction = options.get("fixed_dt_fraction")
        if fraction is not None:
            probe = make_taylor_green(options["nx"], options["re"])
            limit = probe.params.dt_limit(probe.params.velocity_scale, 0.0,
                                          _cfl_max_stable())
            overrides["fixed_dt"] = fraction * limit
        model = make_taylor_green(options["nx"], options["re"], **overrides)
        rate = model.exact.decay_rate
        if row["t_end"] is not None:
            t_end = row["t_end"]
        else:
            t_end = options.get("decay_times", 0.0) / rate
        return model, t_end, {"kind": "taylor_green", "rate": rate}
    if builder == "wave_pair":
        from hybrid.cases.standing_wave import make_standing_wave_pair

        pair = make_standing_wave_pair(options["resolution"], options["resolution"], options["re"])
        setup = pair.upper.setup
        period = 2.0 * math.pi / setup.frequency
        return pair.coupled, options["periods"] * period, {"kind": "wave", "setup": setup,
                                                           "period": period}
    if builder == "wave_fv":
        from hybrid.cases.standing_wave_fv import make_standing_wave_fv

        coupled = make_standing_wave_fv(options["resolution"], options["re"])
        setup = coupled.setup
        period = 2.0 * math.pi / setup.frequency
        return coupled, options["periods"] * period, {"kind": "wave", "setup": setup,
                                                      "period": period}
    if builder == "channel_fv":
        from hybrid.cases.channel_sph_fv import make_channel_sph_fv

        return make_channel_sph_fv(**options), row["t_end"], {"kind": "channel"}
    if builder == "poiseuille":
        from hybrid.cases.poiseuille import make_poiseuille

        model, bands = make_poiseuille(options["resolution"], options["re"], interfaces=True)
        length, u0 = 2.0, 1.0
        flow_through = length / (FLOW_THROUGH_FRACTION * u0)
        return model, options["flow_throughs"] * flow_through, {"kind": "poiseuille",
                                                                "bands": bands}
    raise ValueError(f"row builder = {builder!r} is unknown")


def _cfl_max_stable() -> float:
    from hybrid.sph import parameters as sph_parameters

    return sph_parameters.CFL_MAX_STABLE


def _bounds(model: Any) -> dict[str, tuple[float, float]]:
    """The registry's instability bounds, |u|, |v| < c0 / 2, on every SPH domain."""
    names = [""]
    if hasattr(model, "coarse"):
        names = [f"{name}." for name in model.names]
    elif not hasattr(model, "particles"):
        names = ["sph."]
    bounds = {}
    for prefix, sph in zip(names, _sph_models(model)):
        limit = 0.5 * float(sph.params.c0)
        bounds[prefix + "u"] = (-limit, limit)
        bounds[prefix + "v"] = (-limit, limit)
    return bounds


# ---- metrics ---------------------------------------------------------------------------------
class _Probe:
    """Samples the kinetic energy and the largest density variation during the run."""

    def __init__(self, model: Any, info: dict[str, Any]) -> None:
        self.model = model
        self.info = info
        self.times: list[float] = []
        self.energy: list[float] = []
        self.max_density_variation = 0.0

    def kinetic_energy(self) -> float:
        if self.info["kind"] == "wave" and not hasattr(self.model, "coarse"):
            return float(self.model.diagnostics()["kinetic_energy"])  # SPH plus FV
        from hybrid.sph.particles import ParticleKind

        total = 0.0
        for sph in _sph_models(self.model):
            pa = sph.particles
            fluid = pa.kind == ParticleKind.FLUID
            total += 0.5 * float(np.sum(pa.m[fluid] * (pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))
        return total

    def __call__(self, sim: Any) -> None:
        from hybrid.sph.particles import ParticleKind

        for sph in _sph_models(self.model):
            pa = sph.particles
            fluid = pa.kind == ParticleKind.FLUID
            if np.any(fluid):
                variation = float(np.max(np.abs(pa.rho[fluid] / sph.params.rho0 - 1.0)))
                if math.isfinite(variation):
                    self.max_density_variation = max(self.max_density_variation, variation)
        self.times.append(float(sim.time))
        self.energy.append(self.kinetic_energy())

    def energy_drift(self) -> tuple[float, float]:
        """``(drift, ratio)``: the energy error against the expected energy as a fraction of
        the initial energy (of the expected one for Poiseuille, which starts at rest), and
        the computed over the expected energy at the end (see the module docstring)."""
        kind = self.info["kind"]
        if kind == "channel":
            return math.nan, math.nan
        if len(self.times) < 2 or not (self.energy[0] > 0 or kind == "poiseuille"):
            return math.nan, math.nan
        times = np.asarray(self.times)
        energy = np.asarray(self.energy)
        if kind == "taylor_green":
            expected = math.exp(-2.0 * self.info["rate"] * times[-1])
            computed = energy[-1] / energy[0]
            return float(computed - expected), float(computed / expected)
        if kind == "wave":
            from hybrid.solutions.standing_wave import standing_wave_history

            setup = self.info["setup"]
            # the kinetic energy peaks twice a period: the last half period holds one peak
            last = times > times[-1] - 0.5 * self.info["period"] * (1 + 1e-9)
            reference = standing_wave_history(setup.re, times[last], depth=setup.depth,
                                              wavelength=setup.wavelength,
                                              gravity=setup.gravity,
                                              amplitude=setup.amplitude).kinetic_energy_normalised
            computed = float(np.max(energy[last] / energy[0]))
            expected = float(np.max(reference))
            return computed - expected, computed / expected
        from hybrid.sph.particles import ParticleKind

        pa = self.model.particles
        fluid = pa.kind == ParticleKind.FLUID
        exact = self.model.exact.sample(pa.x[fluid], pa.y[fluid], self.model.time)
        expected = 0.5 * float(np.sum(pa.m[fluid] * (exact.u ** 2 + exact.v ** 2)))
        if not expected > 0:
            return math.nan, math.nan
        return float(energy[-1] / expected - 1.0), float(energy[-1] / expected)


def _state_finite(model: Any) -> bool:
    for array in model.state_arrays().values():
        values = np.asarray(array)
        if np.issubdtype(values.dtype, np.floating) and not np.all(np.isfinite(values)):
            return False
    return True


# ---- one row -----------------------------------------------------------------------------------
def run_row(row: dict[str, Any]) -> dict[str, Any]:
    """Build and run one row; never raises (the outcome and message say what happened)."""
    from hybrid.simulation import Simulation, SimulationUnstable
    from hybrid.simulation.callbacks import InstabilityCheck
    from hybrid.simulation.schedules import IterationInterval
    from hybrid.sph import parameters as sph_parameters

    start = time.perf_counter()
    result: dict[str, Any] = {"case": row["case"], "parameter": row["parameter"],
                              "outcome": "error", "time_reached": 0.0, "t_end": math.nan,
                              "steps": 0, "max_density_variation": math.nan,
                              "energy_drift": math.nan, "energy_ratio_to_expected": math.nan,
                              "wall_s": math.nan,
                              "last_state": "", "state_finite": True, "message": "",
                              "expected": row.get("expected")}
    accepted = sph_parameters.CFL_MAX_STABLE
    if row["options"].get("lift_cfl_check"):
        sph_parameters.CFL_MAX_STABLE = max(accepted, row["options"]["cfl"])
    try:
        try:
            model, t_end, info = _build(row)
        except ValueError as error:
            result.update(outcome="refused", message=f"set-up refused: {error}")
            return result
        except Exception as error:
            result.update(outcome="error", message=f"set-up failed: {type(error).__name__}: "
                                                   f"{error}",
                          traceback=traceback.format_exc(limit=6))
            return result
        result["t_end"] = t_end
        if row["builder"] == "explicit_step":
            limit = model.params.dt_limit(model.params.velocity_scale, 0.0, _cfl_max_stable())
            try:
                model.step(row["options"]["dt_fraction"] * limit)
            except ValueError as error:
                result.update(outcome="refused", message=f"step refused: {error}",
                              state_finite=_state_finite(model))
                return result
            result.update(outcome="error", time_reached=model.time,
                          state_finite=_state_finite(model),
                          message="SPHModel.step accepted a step above the stability limit")
            return result
        directory = Path(row["directory"])
        last_good = directory / "last_good.h5"
        if last_good.exists():
            last_good.unlink()
        sim = Simulation(model, stop_time=t_end)
        check = InstabilityCheck(last_good, bounds=_bounds(model),
                                 metadata={"case": row["case"], "parameter": row["parameter"]})
        sim.add_callback(check, IterationInterval(1), name="check")
        probe = _Probe(model, info)
        # sampled by step count: a time schedule would shorten steps to land on its times
        first_dt = float(model.stable_dt())
        sample_time = info["period"] / 40.0 if info["kind"] == "wave" else t_end / 200.0
        sim.add_callback(probe, IterationInterval(max(1, int(sample_time / first_dt))),
                         name="probe")
        try:
            sim.run()
            result["outcome"] = "stable"
            result["message"] = f"reached t_end in {sim.iteration} steps"
        except SimulationUnstable as error:
            saved = error.last_good_path is not None and Path(error.last_good_path).is_file()
            result["outcome"] = "stopped"
            result["last_state"] = str(error.last_good_path or "")
            result["last_state_on_disk"] = bool(saved)
            result["message"] = f"diagnosis: {error}"
        except Exception as error:  # anything else is reported, not hidden
            result["outcome"] = "error"
            result["message"] = f"{type(error).__name__}: {error}"
            result["traceback"] = traceback.format_exc(limit=8)
            if check.saved_path:  # the check's abort hook saves the last good state anyway
                result["last_state"] = str(check.saved_path)
                result["last_state_on_disk"] = Path(check.saved_path).is_file()
                result["message"] += f"; last good state saved to {check.saved_path}"
        result["time_reached"] = float(sim.time)
        result["steps"] = int(sim.iteration)
        result["state_finite"] = _state_finite(model)
        result["max_density_variation"] = probe.max_density_variation
        if result["outcome"] == "stable":
            result["energy_drift"], result["energy_ratio_to_expected"] = probe.energy_drift()
        if info["kind"] == "poiseuille":
            summary = info["bands"].summary()
            result["bands"] = summary
            result["message"] += "; bands: " + ", ".join(
                f"{b['name']} seeded {b['seeded']} in {b['corrections']} corrections, "
                f"max lack after correction {b['max_relative_lack_after_correction']:.3g}"
                for b in summary)
        result["history"] = {"t": probe.times, "kinetic_energy": probe.energy}
        return result
    finally:
        sph_parameters.CFL_MAX_STABLE = accepted
        result["wall_s"] = time.perf_counter() - start


def silent_failure(result: dict[str, Any]) -> bool:
    """NaN/inf left in the state without a diagnosis, or a stop without its last state."""
    if result["outcome"] == "stopped":
        return not result.get("last_state_on_disk", False)
    if result["outcome"] == "refused":
        return False
    return not result["state_finite"]


# ---- output ----------------------------------------------------------------------------------
def _figure(out: Path, results: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with_history = [r for r in results if r.get("history") and len(r["history"]["t"]) > 1]
    fig, ax = plt.subplots(figsize=(8, 5))
    for r in with_history:
        t = np.asarray(r["history"]["t"])
        e = np.asarray(r["history"]["kinetic_energy"])
        if e[0] > 0 and t[-1] > 0:
            ax.semilogy(t / t[-1] if r["outcome"] == "stable" else t / r["t_end"], e / e[0],
                        lw=0.8, label=f"{r['case']}: {r['parameter']} ({r['outcome']})")
    ax.set_xlabel("t / t_end")
    ax.set_ylabel("E_k / E_k(0)")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "stability.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/stability"))
    parser.add_argument("--quick", action="store_true", help="every row small and short (< 1 min)")
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    options = sweep_options(args, parser)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    rows = stress_rows(args.quick, out)
    start = time.perf_counter()
    results = run_sweep(run_row, rows, **options)
    wall = time.perf_counter() - start
    silent = sum(silent_failure(r) for r in results)
    unexpected = sum(1 for r in results if r.get("expected") and r["outcome"] != r["expected"])
    counts = {outcome: sum(r["outcome"] == outcome for r in results) for outcome in OUTCOMES}
    table = [{key: r[key] for key in ("case", "parameter", "outcome", "time_reached", "t_end",
                                      "steps", "max_density_variation", "energy_drift",
                                      "energy_ratio_to_expected", "wall_s", "message")}
             for r in results]
    summary = {
        "stress_silent_failures": int(silent),
        "stress_unexpected_outcomes": int(unexpected),
        "stress_stable_count": counts["stable"],
        "stress_refused_count": counts["refused"],
        "stress_stopped_count": counts["stopped"],
        "stress_error_count": counts["error"],
        "stress_row_count": len(results),
        "stress_wall_time_s": wall,
        "quick": args.quick,
        "sweep": sweep_description(options),
        "note": "wall times on a shared 2-core machine, rows run concurrently: noisy",
    }
    write_results(out, {**summary, "stress_rows": results}, " ".join(sys.argv))
    write_table(out, "stability", table,
                title=f"Stability stress matrix ({'quick' if args.quick else 'full'}): "
                      f"{counts['stable']} stable, {counts['refused']} refused, "
                      f"{counts['stopped']} stopped, {counts['error']} errors, "
                      f"{silent} silent failures; {sweep_description(options)}, {wall:.0f} s")
    _figure(out, results)
    for row in table:
        print(f"{row['case']:<32} {row['parameter']:<34} {row['outcome']:<8} "
              f"t={row['time_reached']:<9.4g} drho={row['max_density_variation']:<10.3g} "
              f"drift={row['energy_drift']:<10.3g} {row['wall_s']:6.1f}s  {row['message'][:90]}")
    print(f"stress_silent_failures = {silent}; {counts} in {wall:.0f} s -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
