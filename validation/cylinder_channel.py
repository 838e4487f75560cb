"""Schäfer-Turek 2D-1 (Re = 20) coupled: SPH in a box around the cylinder, FV over the
channel (issue 21; :mod:`hybrid.cases.cylinder_channel`).

Each resolution ``D/dx`` in ``--resolutions`` runs from rest, the inflow raised over
``--ramp`` time units, towards the steady state to ``--t-end`` or until ``--max-wall``
seconds of wall time, whichever comes first; a run that leaves the flow's range (largest
particle speed above 10 Um), turns non-finite or raises is stopped and reported as such,
with the time it reached. Every ``--sample`` time units: Cd, Cl from the wall particles'
force on the cylinder (``force_x_cylinder``, ``force_y_cylinder``), Delta p from the SPH
pressure at (0.15, 0.2) and (0.25, 0.2) (MLS), the SPH fluid mass.

Coefficients of the steady flow: the means over the last ``--average`` time units (the
force on the wall particles carries the particles' noise, a few percent sample to sample,
with no trend once the flow has settled), with their standard deviations. Steady-state
criterion: the mean Cd over the last window differs from the mean over the window before by
less than 0.5 % of itself (``st1_steady_<n>`` 1 if met). Cost: the coupled run's wall time per unit flow time
(``st1_wall_per_time_<n>``); SPH over the whole channel at the same spacing is estimated
as its fluid particle count times its steps per unit time (the SPH step of the run) times
the per-particle-step wall time the run measured in its SPH sub-steps (bands included);
``st1_cost_ratio_vs_sph_channel`` = coupled over that estimate.

Keys: ``st1_cd_<n>``, ``st1_cl_<n>``, ``st1_dp_<n>`` (means over the last window), ``st1_cd_std_<n>``,
``st1_cl_std_<n>``, ``st1_dp_std_<n>`` (their samples' standard deviations), ``st1_t_reached_<n>``,
``st1_status_<n>``, ``st1_steady_<n>``, ``st1_wall_per_time_<n>``, ``st1_max_band_lack_<n>``
(largest lack of a band after a correction, relative to its initial count),
``st1_surface_cd_<n>`` (Cd of a control-surface momentum balance at the end, the check of
the wall-particle force; valid in a steady flow),
``st1_coupling_passes_per_step_<n>`` (the iterated exchange's mean passes per FV step),
``st1_fv_steps_<n>``, ``st1_mass_drift_<n>`` (largest ``|M / M0 - 1|`` of the SPH fluid), ``st1_sph_share`` (SPH
box over channel area), ``st1_cost_ratio_vs_sph_channel`` (the last, finest resolution).

    python validation/cylinder_channel.py --out out/cylinder_channel
    python validation/cylinder_channel.py --quick --out out/cylinder_channel_quick
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.cases.cylinder_channel import (CHANNEL_HEIGHT, CHANNEL_LENGTH, DEFAULT_BOX, DIAMETER,
                                           REFERENCE_2D1, coefficients, make_cylinder_channel)
from hybrid.output.tables import write_results, write_table
from hybrid.sph.particles import ParticleKind


class _Counter:
    """Wraps the SPH model's step to count particle-steps and their wall time."""

    def __init__(self, sph) -> None:
        self.sph, self.inner = sph, sph.step
        self.particle_steps, self.seconds, self.steps = 0, 0.0, 0
        self.last_dt = float("nan")
        sph.step = self

    def __call__(self, dt: float) -> None:
        n = int(np.count_nonzero(self.sph.particles.kind == ParticleKind.FLUID))
        start = time.perf_counter()
        self.inner(dt)
        self.seconds += time.perf_counter() - start
        self.particle_steps += n
        self.steps += 1
        self.last_dt = dt


def window_means(history: list[dict[str, float]], width: float) -> tuple[dict[str, float], bool]:
    """The means and standard deviations of cd, cl, dp over the last ``width`` time units,
    and whether the mean Cd moved by less than 0.5 % from the window before (module
    docstring)."""
    if not history:
        return {k: math.nan for k in ("cd", "cl", "dp", "cd_std", "cl_std", "dp_std")}, False
    end = history[-1]["time"]
    last = [h for h in history if h["time"] > end - width]
    before = [h for h in history if end - 2 * width < h["time"] <= end - width]
    out = {}
    for key in ("cd", "cl", "dp"):
        values = np.array([h[key] for h in last])
        out[key], out[f"{key}_std"] = float(np.mean(values)), float(np.std(values))
    steady = bool(len(last) > 1 and len(before) > 1 and end >= 2 * width and
                  abs(out["cd"] - float(np.mean([h["cd"] for h in before]))) < 5e-3 * abs(out["cd"]))
    return out, steady


def run(d_over_dx: int, um: float, t_end: float, ramp: float, sample: float, max_wall: float,
        box: tuple[float, float, float, float] = DEFAULT_BOX, average: float = 1.0) -> dict[str, Any]:
    """One resolution (module docstring)."""
    model = make_cylinder_channel(d_over_dx, um, box=box, ramp_time=ramp).model
    counter = _Counter(model.sph)
    fluid = lambda: model.sph.particles.kind == ParticleKind.FLUID  # noqa: E731
    mass0 = float(np.sum(model.sph.particles.m[fluid()]))
    history: list[dict[str, float]] = []
    status, start, next_sample, drift = "reached t-end", time.perf_counter(), 0.0, 0.0
    try:
        while model.time < t_end - 1e-12:
            model.step(min(model.stable_dt(), t_end - model.time))
            pa = model.sph.particles
            speed = float(np.max(np.hypot(pa.u[fluid()], pa.v[fluid()])))
            drift = max(drift, abs(float(np.sum(pa.m[fluid()])) / mass0 - 1.0))
            if not math.isfinite(speed) or speed > 10.0 * um:
                status = f"left the flow's range (largest speed {speed:.3g} > 10 Um)"
                break
            if model.time >= next_sample - 1e-12:
                history.append(coefficients(model, um))
                next_sample += sample
                print(f"D/dx={d_over_dx} t={model.time:.4f} {history[-1]} "
                      f"wall={time.perf_counter() - start:.0f}s", flush=True)
            if time.perf_counter() - start > max_wall:
                status = f"wall-time limit {max_wall:g} s"
                break
    except ValueError as error:
        status = f"raised: {str(error)[:160]}"
    wall = time.perf_counter() - start
    surface_cd = math.nan
    if history and (status == "reached t-end" or status.startswith("wall-time")):
        surface_cd = _control_surface_cd(model, um)
    records = model.sph_bands.records
    lack = max((r.largest_lack_after / r.initial_count for r in records), default=0.0)
    means, steady = window_means(history, average)
    dx = DIAMETER / d_over_dx
    per_particle_step = counter.seconds / max(counter.particle_steps, 1)
    channel_particles = (CHANNEL_LENGTH * CHANNEL_HEIGHT - math.pi * DIAMETER ** 2 / 4) / dx ** 2
    sph_channel_per_time = channel_particles / counter.last_dt * per_particle_step
    t_reached = float(model.time)
    return {"d_over_dx": d_over_dx, "status": status, "t_reached": t_reached, **means,
            "steady": steady, "wall_s": wall,
            "wall_per_time": wall / t_reached if t_reached > 0 else math.nan,
            "max_band_lack": lack, "mass_drift": drift, "per_particle_step_s": per_particle_step,
            "sph_steps": counter.steps, "sph_channel_particles": channel_particles,
            "sph_channel_wall_per_time": sph_channel_per_time, "surface_cd": surface_cd,
            "coupling_passes_per_step": model.iterations_total / max(model.step_count, 1),
            "fv_steps": model.step_count, "history": history}


def _control_surface_cd(model, um: float) -> float:
    """Cd from the momentum balance over a circle of radius 0.8 D around the cylinder, read
    by the SPH's MLS (:mod:`hybrid.coupling.control_surface`; the enclosed momentum's change
    left out, so it agrees with the wall-particle Cd only in a steady flow)."""
    from hybrid.coupling.control_surface import control_surface_force
    from hybrid.coupling.sph_domain import SPHDomainSolution
    from hybrid.cases.cylinder_channel import CENTRE, NU, RHO, mean_speed

    angle = np.linspace(0.0, 2.0 * np.pi, 256, endpoint=False)
    x = CENTRE[0] + 0.8 * DIAMETER * np.cos(angle)
    y = CENTRE[1] + 0.8 * DIAMETER * np.sin(angle)
    fx, _ = control_surface_force(SPHDomainSolution(model.sph), x, y, model.time, RHO, NU,
                                  step=0.5 * model.sph.params.dx)
    return fx / (0.5 * RHO * mean_speed(um) ** 2 * DIAMETER)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/cylinder_channel"))
    parser.add_argument("--quick", action="store_true", help="D/dx = 10 to t = 0.02 (seconds)")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[20, 30, 40])
    parser.add_argument("--um", type=float, default=0.3)
    parser.add_argument("--t-end", type=float, default=8.0)
    parser.add_argument("--ramp", type=float, default=1.0)
    parser.add_argument("--sample", type=float, default=0.02)
    parser.add_argument("--max-wall", type=float, default=600.0)
    parser.add_argument("--average", type=float, default=1.0,
                        help="time units over which the steady coefficients are averaged")
    parser.add_argument("--box", type=float, nargs=4, default=list(DEFAULT_BOX),
                        help="the SPH region x0 y0 x1 y1 (default: across the channel's height)")
    args = parser.parse_args(argv)
    if args.quick:
        args.resolutions, args.t_end, args.sample, args.max_wall = [10], 0.02, 0.01, 60.0
    results: dict[str, Any] = {"st1_reference_cd": REFERENCE_2D1["cd"], "st1_reference_cl": REFERENCE_2D1["cl"],
                               "st1_reference_dp": REFERENCE_2D1["dp"]}
    x0, y0, x1, y1 = box = tuple(args.box)
    results["st1_sph_share"] = (x1 - x0) * (y1 - y0) / (CHANNEL_LENGTH * CHANNEL_HEIGHT)
    rows = []
    for k, n in enumerate(args.resolutions):
        out = run(n, args.um, args.t_end, args.ramp, args.sample, args.max_wall, box, args.average)
        for key in ("cd", "cl", "dp", "cd_std", "cl_std", "dp_std", "t_reached", "status", "steady", "wall_per_time", "max_band_lack",
                    "mass_drift", "per_particle_step_s", "sph_channel_wall_per_time", "surface_cd",
                    "coupling_passes_per_step", "fv_steps"):
            value = out[key]
            results[f"st1_{key}_{n}"] = int(value) if isinstance(value, bool) else value
        # the finest resolution's (the last)
        results["st1_cost_ratio_vs_sph_channel"] = out["wall_per_time"] / out["sph_channel_wall_per_time"]
        write_table(args.out, f"history_{n}", out["history"], title=f"2D-1 at D/dx = {n}: Cd, Cl, Delta p")
        rows.append({k: out[k] for k in ("d_over_dx", "status", "t_reached", "cd", "cl", "dp", "steady",
                                          "wall_per_time", "max_band_lack", "mass_drift")})
    write_table(args.out, "cylinder_channel", rows, title="Schäfer-Turek 2D-1, coupled SPH-FV")
    write_results(args.out, results, command=" ".join(sys.argv))
    print(results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
