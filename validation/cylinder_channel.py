"""Schäfer-Turek 2D-1 (Re = 20) and 2D-2 (Re = 100) coupled: SPH in a box around the
cylinder, FV over the channel (issue 21; :mod:`hybrid.cases.cylinder_channel`).

``--case 2d1`` (default), ``2d2`` or ``both``. Each resolution ``D/dx`` (``--resolutions``
for 2D-1, ``--resolutions-2d2`` for 2D-2) runs from rest, the inflow raised over ``--ramp``
time units, to ``--t-end`` or until ``--max-wall`` seconds of wall time, whichever comes
first; a run that leaves the flow's range (largest particle speed above 10 Um), turns
non-finite or raises is stopped and reported as such, with the time it reached. 2D-1 has
Um = ``--um`` (0.3), 2D-2 Um = 1.5 (U = 2 Um / 3 = 1). The last step is a whole one, so a run
ends within one FV step after ``--t-end``. Every ``--sample`` time units (by
default 0.02 for 2D-1, 0.005 for 2D-2, some 60 samples per shedding period) a history row:
Cd, Cl from the wall particles' force on the cylinder (``force_x_cylinder``,
``force_y_cylinder``), Delta p from the SPH pressure at (0.15, 0.2) and (0.25, 0.2) (MLS),
the SPH fluid mass ``sph_mass``, the coupling passes of the last FV step
(``coupling_passes``) and the two parts of a control-surface momentum balance around the
cylinder (``surface_flux_cd``, ``surface_flux_cl``, ``enclosed_momentum_cd``,
``enclosed_momentum_cl``: :func:`hybrid.cases.cylinder_channel.surface_terms`); the tables ``history_<n>`` (2D-1) and ``history_2d2_<n>``. Samples
are taken at the end of a coupled (FV) step, so no two are closer than one such step.

2D-1, steady: the means over the last ``--average`` time units (the force on the wall
particles carries the particles' noise, with no trend once the flow has settled), with their
standard deviations. Steady-state criterion: the mean Cd over the last window differs from
the mean over the window before by less than 0.5 % of itself (``st1_steady_<n>`` 1 if met).

2D-2, periodic (:func:`hybrid.cases.cylinder_channel.shedding_coefficients`,
:mod:`hybrid.output.periodic_signal`): the samples at ``t >= --settle`` count. The frequency
f from the lift's up-crossings of its mid-range level (with hysteresis against the sample
noise, crossing times interpolated linearly), over the whole periods between the first and
the last crossing; St = D f / U. Over those periods the phase averages of Cd, Cl and Delta p
(least-squares Fourier series of four harmonics of f): Cd max and Cl max their maxima, Delta
p its value at t0 + 1 / (2 f), t0 the time of the largest lift (Schäfer and Turek's
definition). Settled criterion: the settled periods' Cl maxima (each period's own fit)
change by less than 2 % of their mean over the settled time, by their least-squares line
(``st2_cl_max_change_<n>``), and there are at least 10 of them (``st2_settled_<n>`` 1 if
met). Fewer than two whole periods after ``--settle`` (a quick run): the coefficients
NaN and the status says so.

Band statistics, summed over the interfaces (:class:`hybrid.interfaces.bands.BandRecord`):
``seeded`` ghosts added by the corrections, ``to_fluid`` ghosts that crossed into the fluid,
``to_ghost`` fluid particles that entered a band, ``removed`` ghosts that left a band's far
edge. The mass through the interfaces counts the particles that changed kind, times the
particle mass: ``mass_in = to_fluid m``, ``mass_out = to_ghost m`` (gross: a particle that
jitters across an interface counts each way; their difference is the net inflow);
``mass_record_mismatch`` = (the SPH fluid mass's change - the net inflow) / the initial mass,
which is zero if the records count every change of the fluid's mass.

Cost: the coupled run's wall time per unit flow time (``*_wall_per_time_<n>``); SPH over the
whole channel at the same spacing is estimated as its fluid particle count times its steps
per unit time (the SPH step of the run) times the per-particle-step wall time the run
measured in its SPH sub-steps (bands included); ``st1_cost_ratio_vs_sph_channel`` = coupled
over that estimate, at the last (finest) 2D-1 resolution.

Keys (``<c>`` is ``st1`` or ``st2``, ``<n>`` the resolution D/dx):
- 2D-1: ``st1_cd_<n>``, ``st1_cl_<n>``, ``st1_dp_<n>`` (means over the last window),
  ``st1_cd_viscous_<n>`` (the viscous pair terms' share of that Cd, the rest the pressure's),
  ``st1_cd_std_<n>``, ``st1_cl_std_<n>``, ``st1_dp_std_<n>``, ``st1_steady_<n>``,
  ``st1_surface_cd_<n>`` (Cd of a control-surface momentum balance at the end, the check of
  the wall-particle force; valid in a steady flow), ``st1_recirculation_length_<n>`` (at the
  end, :func:`hybrid.cases.cylinder_channel.recirculation_length`), ``st1_per_particle_step_s_<n>``,
  ``st1_sph_channel_wall_per_time_<n>``, ``st1_cost_ratio_vs_sph_channel``,
  ``st1_reference_{cd,cl,dp}`` (high-precision values), ``st1_reference_interval_{cd,cl,dp}``.
- 2D-2: ``st2_cd_max_<n>``, ``st2_cl_max_<n>``, ``st2_strouhal_<n>``, ``st2_dp_<n>``,
  ``st2_frequency_<n>``, ``st2_periods_<n>`` (whole settled periods), ``st2_cd_max_std_<n>``,
  ``st2_cl_max_std_<n>`` (spreads of the periods' maxima), ``st2_cl_max_change_<n>``,
  ``st2_settled_<n>``, ``st2_surface_cd_max_<n>``, ``st2_surface_cl_max_<n>`` (the same
  maxima of the control-surface balance's Cd and Cl, ``S - dM/dt`` over the history: the
  check of the wall particles' force in the unsteady flow; NaN for a history without its
  terms), ``st2_settle``, ``st2_reference_interval_{cd_max,cl_max,strouhal,dp}``;
  ``st2_windows_<n>`` (and the table ``windows_2d2_<n>``): per quarter time unit, each
  coefficient's range, mean and mean change from one sample to the next (``cl_min``,
  ``cl_max``, ``cd_mean``, ``cd_step``, ...), for a shedding that has not settled.
- both: ``<c>_status_<n>``, ``<c>_t_reached_<n>``, ``<c>_wall_s_<n>``, ``<c>_wall_per_time_<n>``,
  ``<c>_max_band_lack_<n>`` (largest lack of a band after a correction, relative to its
  initial count), ``<c>_seeded_<n>``, ``<c>_to_fluid_<n>``, ``<c>_to_ghost_<n>``,
  ``<c>_removed_<n>``, ``<c>_mass_in_<n>``, ``<c>_mass_out_<n>``, ``<c>_mass_net_in_<n>``,
  ``<c>_mass_record_mismatch_<n>``, ``<c>_mass_drift_<n>`` (largest ``|M / M0 - 1|`` of the SPH
  fluid, at any step: the start-up's compression and the particles in transit across the bands
  included), ``<c>_mass_window_drift_<n>`` (largest ``|mean M / M0 - 1|`` over successive
  windows of ``--average`` time units after the ramp: the drift without the single particles'
  count noise), ``<c>_coupling_passes_per_step_<n>`` (mean passes of the iterated exchange per FV
  step), ``<c>_fv_steps_<n>``, ``<c>_stage_seconds_<n>`` (wall seconds by solver stage, the
  coupled model's timers: ``sph.rhs``, ``fv.poisson``, ...; of the continued part after a
  ``--resume``), ``<c>_sph_share`` (SPH box over channel area), ``<c>_c0_over_um`` (the SPH's sound speed over
  Um, None: the setup layer's 15; :func:`hybrid.cases.cylinder_channel.sound_speed_over_um`), ``figures``.

The final state of each run: ``state_<c>_<n>.h5`` (a checkpoint of the coupled model,
:func:`hybrid.output.hdf5.read_checkpoint`), for analyses of the flow after the run and for
``--resume DIR``: each run then continues from ``DIR``'s state and history (``DIR`` may be
``--out``), to the new ``--t-end``, with the same case options (checked against the state's).
The coupled model restarts bit for bit, and the continued run takes the steps and samples
the uninterrupted one would have taken; the wall times add up; ``mass_drift`` is the largest
over the steps of both parts; ``per_particle_step_s`` is the continued part's.
``--warm-start DIR``: each run starts from the flow of ``DIR``'s state (its particles, cells
and fringe levels, :meth:`~hybrid.coupling.sph_fv.CoupledSPHFV.load_flow`) under options that
may differ from that run's in the SPH, the coupling and the sound speed, the layout (spacing,
speed, box, FV cells, outflow) the same: an option varied from a developed flow rather than from
rest. Its history, wall time, mass reference and band records start at the state's time; a
later ``--resume`` of it continues as from any run. The FV's hole follows the overlap, whose
default follows the kernel's radius: under a narrower kernel give the state's run's overlap
(``--fv overlap=0.025`` for h = 2 dx at D/dx = 20: a kernel radius and a cell).

Figures: ``vorticity_<c>_<n>.png`` (the FV cells and SPH particles at the end, the SPH box
outlined: its sides in the channel are the interfaces), ``coefficients_time_<c>.png`` (Cd and
Cl against time; for 2D-2 the control-surface balance's dotted beside the wall particles'), ``coefficients_resolution_<c>.png`` (one panel per coefficient against
D/dx, the reference interval shaded).

    python validation/cylinder_channel.py --out out/cylinder_channel
    python validation/cylinder_channel.py --case 2d2 --out out/cylinder_channel_2d2
    python validation/cylinder_channel.py --quick --case both --out out/cylinder_channel_quick
    python validation/cylinder_channel.py --case 2d2 --t-end 12 --resume out/cylinder_channel_2d2 --out out/cylinder_channel_2d2
    python validation/cylinder_channel.py --case 2d2 --resolutions-2d2 20 --t-end 16 --settle 11 --sph h_over_dx=1.5 --fv overlap=0.025 --warm-start out/cylinder_channel_2d2 --out out/cylinder_channel_2d2_h1.5
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import csv
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.cases.cylinder_channel import (CASE_COUPLING, CHANNEL_HEIGHT, CHANNEL_LENGTH, DEFAULT_BOX, DIAMETER,
                                           INTERVALS_2D1, INTERVALS_2D2, RECIRCULATION_2D1, REFERENCE_2D1, coefficients,
                                           cylinder_scene, make_cylinder_channel, mean_speed, outflow_options,
                                           recirculation_length, shedding_coefficients, sound_speed_over_um,
                                           surface_coefficients, surface_terms)
from hybrid.key_values import parse_key_values
from hybrid.output.hdf5 import read_checkpoint, write_checkpoint
from hybrid.output.periodic_signal import window_summary
from hybrid.output.tables import write_results, write_table
from hybrid.sph.particles import ParticleKind

UM_2D2 = 1.5
SETTLED_CHANGE, SETTLED_PERIODS = 0.02, 10
SAMPLE = {"st1": 0.02, "st2": 0.005}
WINDOW_2D2 = 0.25
"""Width of the 2D-2 history's summary windows (``st2_windows_<n>``): under a shedding period
(about 0.33) by less than a period's fraction, so a growing swing shows window by window."""
BAND_COUNTS = ("seeded", "to_fluid", "to_ghost", "removed")
COMMON_KEYS = ("status", "t_reached", "wall_s", "wall_per_time", "max_band_lack", *BAND_COUNTS, "mass_in",
               "mass_out", "mass_net_in", "mass_record_mismatch", "mass_drift", "mass_window_drift",
               "coupling_passes_per_step",
               "fv_steps", "stage_seconds")
ST1_KEYS = ("cd", "cl", "dp", "cd_viscous", "cd_std", "cl_std", "dp_std", "steady", "per_particle_step_s",
            "sph_channel_wall_per_time", "surface_cd", "recirculation_length")
ST2_KEYS = ("cd_max", "cl_max", "strouhal", "dp", "frequency", "periods", "cd_max_std", "cl_max_std",
            "cl_max_change", "settled", "surface_cd_max", "surface_cl_max")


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
        return {k: math.nan for k in ("cd", "cl", "dp", "cd_viscous", "cd_std", "cl_std", "dp_std",
                                      "cd_viscous_std")}, False
    end = history[-1]["time"]
    last = [h for h in history if h["time"] > end - width]
    before = [h for h in history if end - 2 * width < h["time"] <= end - width]
    out = {}
    for key in ("cd", "cl", "dp", "cd_viscous"):
        values = np.array([h[key] for h in last])
        out[key], out[f"{key}_std"] = float(np.mean(values)), float(np.std(values))
    steady = bool(len(last) > 1 and len(before) > 1 and end >= 2 * width and
                  abs(out["cd"] - float(np.mean([h["cd"] for h in before]))) < 5e-3 * abs(out["cd"]))
    return out, steady


def window_drift(history: list[dict[str, float]], mass0: float, start: float, width: float) -> float:
    """The largest ``|mean M / M0 - 1|`` of the SPH mass over successive windows of ``width``
    from ``start`` (NaN before a whole window)."""
    if not history:
        return math.nan
    t = np.array([h["time"] for h in history])
    mass = np.array([h["sph_mass"] for h in history])
    drifts = [abs(float(np.mean(mass[(t > a) & (t <= a + width)])) / mass0 - 1.0)
              for a in np.arange(start, t[-1] - width + 1e-9, width) if np.any((t > a) & (t <= a + width))]
    return max(drifts) if drifts else math.nan


def band_statistics(bands, mass0: float, mass_end: float) -> dict[str, float]:
    """The band records summed over the interfaces and the mass they account for (module
    docstring)."""
    records = bands.records
    totals = {name: int(sum(getattr(r, name) for r in records)) for name in BAND_COUNTS}
    mass_in, mass_out = totals["to_fluid"] * bands.particle_mass, totals["to_ghost"] * bands.particle_mass
    return {"max_band_lack": max((r.largest_lack_after / r.initial_count for r in records), default=0.0),
            **totals, "mass_in": mass_in, "mass_out": mass_out, "mass_net_in": mass_in - mass_out,
            "mass_record_mismatch": (mass_end - mass0 - (mass_in - mass_out)) / mass0}


def case_options(d_over_dx: int, um: float, box: tuple[float, float, float, float],
                 coupling: dict[str, Any] | None, sph: dict[str, Any] | None,
                 c0_over_um: float | None, fv: dict[str, Any] | None = None,
                 fv_cell_over_dx: float = 1.0, channel_length: float = CHANNEL_LENGTH,
                 outflow: dict[str, Any] | None = None) -> dict[str, Any]:
    """What defines a run's case, as its final state's metadata holds it: a ``--resume``
    must give the same. The coupling's options are the effective ones, the case's included, so
    that a state run before a change of the case's defaults is not continued under the new ones."""
    return {"case": "cylinder-channel", "d_over_dx": d_over_dx, "um": um, "box": [float(v) for v in box],
            "coupling": {**CASE_COUPLING, **(coupling or {})}, "sph": sph or {}, "c0_over_um": c0_over_um,
            **({"fv": fv} if fv else {}),
            **({"fv_cell_over_dx": fv_cell_over_dx} if fv_cell_over_dx != 1.0 else {}),
            **({"channel_length": channel_length} if channel_length != CHANNEL_LENGTH else {}),
            "outflow": outflow_options(outflow)}


# the options a --warm-start must share with the state it starts from: the lattice and the grid (the
# FV's hole, which also follows the overlap, checked by CoupledSPHFV.load_flow)
LAYOUT_KEYS = ("case", "d_over_dx", "um", "box", "fv_cell_over_dx", "channel_length", "outflow")


def resumable(state: Path, options: dict[str, Any], t_end: float, keys: tuple[str, ...] | None = None) -> str:
    """Why ``state`` cannot be continued to ``t_end`` with ``options`` (empty if it can):
    missing, run with other case options (of ``keys`` only, if given: a warm start's), ended
    otherwise than at its t-end or its wall-time limit, or already at ``t_end``."""
    if not state.is_file():
        return f"no state {state}"
    checkpoint = read_checkpoint(state)
    meta = checkpoint.metadata
    compared = options.keys() if keys is None else {k for k in (*options, *meta) if k in keys}
    differing = {k: (meta.get(k), options.get(k)) for k in compared if meta.get(k) != options.get(k)}
    if differing:
        return f"{state} was run with other options (saved, now): {differing}"
    if "wall_s" not in meta or "mass_drift" not in meta:
        return f"{state} holds no wall time and mass drift (written before --resume existed)"
    status = str(meta.get("status", ""))
    if not (status == "reached t-end" or status.startswith("wall-time")):
        return f"{state} ended as {status!r}; only a run that reached its t-end or its wall-time limit continues"
    if not checkpoint.time < t_end:
        return f"--t-end={t_end:g} must exceed the time {state.name} reached, {checkpoint.time:g}"
    return ""


def _resumed(model, state: Path, history_csv: Path,
             sample: float) -> tuple[list[dict[str, float]], float, dict[str, Any]]:
    """Load a run's final state (checked by :func:`resumable`) into ``model`` and read its
    history: (history, the next sample time, the state's metadata: ``mass_drift`` the largest
    so far, ``wall_s`` the wall time so far, ``start_time`` and ``reference_mass`` if the run
    did not start at rest)."""
    checkpoint = read_checkpoint(state)
    meta = checkpoint.metadata
    model.load_state(checkpoint.model_states[0], checkpoint.model_times[0], checkpoint.model_steps[0])
    with history_csv.open(newline="") as handle:
        # a column that earlier rows lack (written before it was sampled) is empty there
        history = [{k: float(v) if v != "" else math.nan for k, v in row.items()} for row in csv.DictReader(handle)]
    for row in history:
        row["coupling_passes"] = int(row["coupling_passes"])
    next_sample = float(meta.get("start_time", 0.0))
    for _ in history:  # the same sums as the uninterrupted run's
        next_sample += sample
    return history, next_sample, meta


def run(d_over_dx: int, um: float, t_end: float, ramp: float, sample: float, max_wall: float,
        box: tuple[float, float, float, float] = DEFAULT_BOX, average: float = 1.0,
        figure: Path | None = None, coupling: dict[str, Any] | None = None,
        c0_over_um: float | None = None, sph: dict[str, Any] | None = None,
        state: Path | None = None, resume: Path | None = None, history_name: str = "",
        warm_start: Path | None = None, **layout: Any) -> dict[str, Any]:
    """One resolution (module docstring); ``figure``: where the vorticity at the end goes,
    ``state``: where the final state goes (a checkpoint, for analyses after the run);
    ``coupling``: SPH-FV options over the case's, ``sph`` the SPH region's; ``c0_over_um``:
    the SPH's sound speed in units of Um (None: the case's, :func:`sound_speed_over_um`); ``layout``: the case's ``fv``,
    ``fv_cell_over_dx``, ``channel_length`` and ``outflow`` (:func:`cylinder_scene`);
    ``resume``: a state to continue from, its history ``history_name.csv`` beside it
    (:func:`_resumed`); ``warm_start``: a state whose flow this run starts from (module
    docstring)."""
    c0_over_um = sound_speed_over_um(um) if c0_over_um is None else c0_over_um
    c0 = None if c0_over_um is None else c0_over_um * um
    channel_length = layout.get("channel_length", CHANNEL_LENGTH)
    case = make_cylinder_channel(d_over_dx, um, box=box, ramp_time=ramp, coupling=coupling, c0=c0, sph=sph,
                                 **layout)
    model = case.model
    counter = _Counter(model.sph)
    fluid = lambda: model.sph.particles.kind == ParticleKind.FLUID  # noqa: E731
    mass0 = float(np.sum(model.sph.particles.m[fluid()]))
    options = case_options(d_over_dx, um, box, coupling, sph, c0_over_um, **layout)
    history: list[dict[str, float]] = []
    next_sample, drift, wall_before = 0.0, 0.0, 0.0
    if warm_start is not None:
        checkpoint = read_checkpoint(warm_start)
        model.load_flow(checkpoint.model_states[0], checkpoint.model_times[0])
        mass0, next_sample = float(np.sum(model.sph.particles.m[fluid()])), float(model.time)
    start_time = next_sample
    if resume is not None:
        history, next_sample, meta = _resumed(model, resume, resume.parent / f"{history_name}.csv", sample)
        drift, wall_before = float(meta["mass_drift"]), float(meta["wall_s"])
        mass0 = float(meta.get("reference_mass", mass0))
        start_time = float(meta.get("start_time", 0.0))
    status, start, mass = "reached t-end", time.perf_counter(), mass0
    try:
        while model.time < t_end - 1e-12:
            # the last step is not shortened onto t_end: a shortened step would also cap the next
            # ones (the FV's extrapolation horizon), and a --resume would not go on as this run would
            model.step(model.stable_dt())
            pa, inside = model.sph.particles, fluid()
            speeds = np.hypot(pa.u[inside], pa.v[inside])
            speed = float(np.max(speeds))
            mass = float(np.sum(pa.m[inside]))
            drift = max(drift, abs(mass / mass0 - 1.0))
            if not math.isfinite(speed) or speed > 10.0 * um:
                broken = ~np.isfinite(speeds)
                fastest = int(np.argmax(broken) if broken.any() else np.argmax(speeds))
                status = (f"left the flow's range (largest speed {speed:.3g} > 10 Um, at "
                          f"({pa.x[inside][fastest]:.3f}, {pa.y[inside][fastest]:.3f}))")
                break
            if model.time >= next_sample - 1e-12:
                history.append({**coefficients(model, um), **surface_terms(model, um), "sph_mass": mass,
                                "coupling_passes": int(model.last_iterations)})
                next_sample += sample
                print(f"D/dx={d_over_dx} Um={um:g} t={model.time:.4f} {history[-1]} "
                      f"wall={time.perf_counter() - start:.0f}s", flush=True)
            if time.perf_counter() - start > max_wall:
                status = f"wall-time limit {max_wall:g} s"
                break
    except ValueError as error:
        status = f"raised: {str(error)[:160]}"
    wall = wall_before + time.perf_counter() - start
    surface_cd = recirculation = math.nan
    if history and (status == "reached t-end" or status.startswith("wall-time")):
        surface_cd, recirculation = surface_terms(model, um)["surface_flux_cd"], recirculation_length(model)
    if figure is not None:
        _vorticity_figure(case, figure, um)
    if state is not None:
        write_checkpoint(state, [model.state_arrays()], [model.time], [model.step_count], [model.parameters()],
                         {}, metadata={**options, "status": status, "mass_drift": drift, "wall_s": wall,
                                       "reference_mass": mass0, "start_time": start_time})
    means, steady = window_means(history, average)
    dx = DIAMETER / d_over_dx
    per_particle_step = counter.seconds / max(counter.particle_steps, 1)
    channel_particles = (channel_length * CHANNEL_HEIGHT - math.pi * DIAMETER ** 2 / 4) / dx ** 2
    sph_channel_per_time = channel_particles / counter.last_dt * per_particle_step
    t_reached = float(model.time)
    return {"d_over_dx": d_over_dx, "status": status, "t_reached": t_reached, **means,
            "steady": steady, "wall_s": wall,
            "wall_per_time": wall / (t_reached - start_time) if t_reached > start_time else math.nan,
            **band_statistics(model.sph_bands, mass0, mass), "mass_drift": drift,
            "mass_window_drift": window_drift(history, mass0, ramp, average),
            "per_particle_step_s": per_particle_step,
            "sph_steps": counter.steps, "sph_channel_particles": channel_particles,
            "sph_channel_wall_per_time": sph_channel_per_time, "surface_cd": surface_cd,
            "recirculation_length": recirculation,
            "coupling_passes_per_step": model.iterations_total / max(model.step_count, 1),
            "fv_steps": model.step_count,
            "stage_seconds": {name: record["seconds"] for name, record in model.all_timers().as_dict().items()},
            "history": history}


def _vorticity_figure(case, path: Path, um: float) -> None:
    """All solvers' vorticity at the end, a symmetric colour range of 10 U / D (the wake's
    vortices in view; the cylinder's surface vorticity is larger and clipped)."""
    from hybrid.output.fields_figure import draw_fields

    scale = 10.0 * mean_speed(um) / DIAMETER
    draw_fields(case.model, path, scene=case.scene, field="vorticity", limits=(-scale, scale), cmap="RdBu_r")


def shedding(history: list[dict[str, float]], settle: float) -> tuple[dict[str, float], str]:
    """The 2D-2 coefficients of a run's history and what kept them from being computed
    (empty if nothing)."""
    out: dict[str, float] = {k: math.nan for k in ST2_KEYS}
    out.update(periods=0, settled=False)
    if not history:
        return out, "too little signal: no sample"
    t, cd, cl, dp = (np.array([h[k] for h in history]) for k in ("time", "cd", "cl", "dp"))
    try:
        found = shedding_coefficients(t, cd, cl, dp, UM_2D2, settle)
    except ValueError as error:
        return out, f"too little signal: {error}"
    out.update({k: found[k] for k in found if k in out})
    out["settled"] = bool(abs(found["cl_max_change"]) < SETTLED_CHANGE and found["periods"] >= SETTLED_PERIODS)
    balance = surface_coefficients(t, history)
    if balance is not None:
        try:
            surface = shedding_coefficients(t, *balance, dp, UM_2D2, settle)
            out["surface_cd_max"], out["surface_cl_max"] = surface["cd_max"], surface["cl_max"]
        except ValueError:
            pass  # the balance's own signal too short or too noisy for its periods: NaN
    return out, ""


def _windows(history: list[dict[str, float]]) -> list[dict[str, float]]:
    """The history's range, mean and mean sample-to-sample change of Cd, Cl and Delta p over
    windows of :data:`WINDOW_2D2` (:func:`hybrid.output.periodic_signal.window_summary`): how
    the shedding grows, and the fast oscillation beside it, where no period has settled."""
    return window_summary(np.array([h["time"] for h in history]),
                          {k: np.array([h[k] for h in history]) for k in ("cd", "cl", "dp")}, WINDOW_2D2)


def _figures(out: Path, tag: str, runs: list[dict[str, Any]], references: dict[str, tuple[float, float]],
             settle: float | None) -> list[str]:
    """Cd, Cl against time and the coefficients against resolution (module docstring)."""
    from hybrid.output.plotting import pyplot, save_figure

    plt = pyplot()
    figure, axes = plt.subplots(2, 1, figsize=(8.0, 5.5), sharex=True)
    for r in runs:
        t = [h["time"] for h in r["history"]]
        balance = surface_coefficients(np.array(t), r["history"]) if tag == "st2" else None
        for index, (axis, key) in enumerate(zip(axes, ("cd", "cl"))):
            line, = axis.plot(t, [h[key] for h in r["history"]], "-", lw=0.8, label=f"D/dx = {r['d_over_dx']}")
            if balance is not None:
                axis.plot(t, balance[index], ":", lw=0.8, color=line.get_color(),
                          label=f"D/dx = {r['d_over_dx']}, control surface")
    for axis, key in zip(axes, ("cd", "cl")):
        span = references.get(key) or references.get(f"{key}_max")
        if span is not None:
            axis.axhspan(*span, color="0.8", label="reference" if key in references else "reference max")
        if settle is not None:
            axis.axvline(settle, color="k", ls=":", lw=0.8)
        axis.set_ylabel(key.capitalize())
        axis.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t")
    names = [save_figure(figure, out / f"coefficients_time_{tag}.png").name]
    keys = list(references)
    figure, axes = plt.subplots(1, len(keys), figsize=(3.2 * len(keys), 3.2), squeeze=False)
    resolutions = [r["d_over_dx"] for r in runs]
    for axis, key in zip(axes.ravel(), keys):
        axis.axhspan(*references[key], color="0.8", label="reference")
        values = np.array([r[key] for r in runs], dtype=float)
        axis.plot(resolutions, values, "o-")
        if not np.isfinite(values).any():
            axis.text(0.5, 0.5, "no value (too little signal)", transform=axis.transAxes, ha="center", fontsize=8)
        axis.set_xticks(resolutions)
        axis.set_xlim(min(resolutions) - 5, max(resolutions) + 5)
        axis.set_title(key, fontsize=10)
        axis.set_xlabel("D / dx")
        axis.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    names.append(save_figure(figure, out / f"coefficients_resolution_{tag}.png").name)
    return names


def _store(results: dict[str, Any], tag: str, out: dict[str, Any], keys: tuple[str, ...]) -> None:
    for key in keys:
        value = out[key]
        results[f"{tag}_{key}_{out['d_over_dx']}"] = int(value) if isinstance(value, bool) else value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/cylinder_channel"))
    parser.add_argument("--quick", action="store_true", help="D/dx = 10 to t = 0.02 (seconds)")
    parser.add_argument("--case", choices=("2d1", "2d2", "both"), default="2d1")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[20, 30, 40], help="2D-1's D/dx")
    parser.add_argument("--resolutions-2d2", type=int, nargs="+", default=[20, 30], help="2D-2's D/dx")
    parser.add_argument("--um", type=float, default=0.3, help="2D-1's centre inflow speed")
    parser.add_argument("--t-end", type=float, default=8.0)
    parser.add_argument("--ramp", type=float, default=1.0)
    parser.add_argument("--sample", type=float, default=None,
                        help=f"sampling interval (default {SAMPLE['st1']} for 2D-1, {SAMPLE['st2']} for 2D-2)")
    parser.add_argument("--settle", type=float, default=4.0, help="2D-2: the samples from this time on count")
    parser.add_argument("--max-wall", type=float, default=600.0)
    parser.add_argument("--average", type=float, default=1.0,
                        help="time units over which the steady coefficients are averaged")
    parser.add_argument("--box", type=float, nargs=4, default=list(DEFAULT_BOX),
                        help="the SPH region x0 y0 x1 y1 (default: across the channel's height)")
    parser.add_argument("--coupling", nargs="+", default=[], metavar="KEY=VALUE",
                        help="SPH-FV coupling options over the case's, e.g. coupling_tolerance=1e-3 "
                             "relative_pressure=false (values read as JSON)")
    parser.add_argument("--sph", nargs="+", default=[], metavar="KEY=VALUE",
                        help="SPH region options over the case's, e.g. h_over_dx=1.5 shifting=false")
    parser.add_argument("--c0-over-um", type=float, default=None,
                        help="the SPH's sound speed in units of Um (default: the case's, "
                             "hybrid.cases.cylinder_channel.sound_speed_over_um: 15 = 10 x 1.5 Um for 2D-1, "
                             "20 for 2D-2)")
    parser.add_argument("--fv", nargs="+", default=[], metavar="KEY=VALUE",
                        help="FV region options over the case's, e.g. overlap=0.04 (default: a kernel radius "
                             "plus one cell) max_dt=5e-4")
    parser.add_argument("--fv-cell-over-dx", type=float, default=1.0,
                        help="the FV cell size in particle spacings (default 1; the channel's height a whole number "
                             "of cells)")
    parser.add_argument("--channel-length", type=float, default=CHANNEL_LENGTH,
                        help="where the outflow stands (default the benchmark's 2.2)")
    parser.add_argument("--outflow", nargs="+", default=[], metavar="KEY=VALUE",
                        help="the outflow's options over the case's, e.g. sponge_length=0.3 sponge_rate=30 (default: "
                             "the case's sponge, hybrid.cases.cylinder_channel.CASE_OUTFLOW; 0 0: none)")
    parser.add_argument("--resume", type=Path, default=None, metavar="DIR",
                        help="continue each run from DIR's final state and history (DIR may be --out)")
    parser.add_argument("--warm-start", type=Path, default=None, metavar="DIR",
                        help="start each run from the flow of DIR's final state of its resolution, under these "
                             "SPH, coupling and sound-speed options (the layout's the same as DIR's run)")
    args = parser.parse_args(argv)
    if args.resume is not None and args.warm_start is not None:
        parser.error("--resume and --warm-start exclude each other (a warm-started run is continued by --resume)")
    try:
        coupling, sph = parse_key_values(args.coupling, "--coupling"), parse_key_values(args.sph, "--sph")
        fv, outflow = parse_key_values(args.fv, "--fv"), parse_key_values(args.outflow, "--outflow")
    except ValueError as error:
        parser.error(str(error))
    if args.quick:
        args.resolutions, args.resolutions_2d2, args.t_end, args.max_wall = [10], [10], 0.02, 60.0
        args.sample = args.sample or 0.01
    if not (args.t_end > 0 and args.ramp >= 0 and args.max_wall > 0 and (args.sample is None or args.sample > 0)):
        parser.error("--t-end, --max-wall and --sample must be > 0, --ramp >= 0")
    if not 0 <= args.settle < args.t_end and args.case != "2d1" and not args.quick:
        parser.error(f"--settle={args.settle:g} must be in [0, t-end = {args.t_end:g})")
    used = (args.resolutions if args.case != "2d2" else []) + (args.resolutions_2d2 if args.case != "2d1" else [])
    if any(n % 10 or not 10 <= n <= 200 for n in used):
        parser.error(f"resolutions {used} must be multiples of 10 in [10, 200]")
    x0, y0, x1, y1 = box = tuple(args.box)
    c0_over_um = {tag: args.c0_over_um if args.c0_over_um is not None else sound_speed_over_um(um)
                  for tag, um in (("st1", args.um), ("st2", UM_2D2))}
    layout = {"fv": fv, "fv_cell_over_dx": args.fv_cell_over_dx, "channel_length": args.channel_length,
              "outflow": outflow}
    runs_asked = ([("st1", n, args.um) for n in args.resolutions] if args.case != "2d2" else []) + \
        ([("st2", n, UM_2D2) for n in args.resolutions_2d2] if args.case != "2d1" else [])
    for tag, n, um in runs_asked:  # the scenes declared (not built): their errors before any work
        try:
            cylinder_scene(n, um, box, ramp_time=args.ramp, coupling=coupling, sph=sph,
                           c0=None if c0_over_um[tag] is None else c0_over_um[tag] * um, **layout)
        except (ValueError, TypeError) as error:  # a SceneError is a ValueError
            parser.error(f"{tag} at D/dx = {n}: {error}")
    for flag, source, keys in (("--resume", args.resume, None), ("--warm-start", args.warm_start, LAYOUT_KEYS)):
        for tag, n, um in runs_asked if source is not None else []:
            problem = resumable(source / f"state_{tag}_{n}.h5",
                                case_options(n, um, box, coupling, sph, c0_over_um[tag], **layout),
                                args.t_end, keys)
            if problem:
                parser.error(f"{flag} {source}: {problem}")
    resume = (lambda tag: args.resume / f"state_{tag}.h5") if args.resume is not None else (lambda tag: None)
    warm = (lambda tag: args.warm_start / f"state_{tag}.h5") if args.warm_start is not None else (lambda tag: None)
    share = (x1 - x0) * (y1 - y0) / (args.channel_length * CHANNEL_HEIGHT)
    results: dict[str, Any] = {}
    figures: list[str] = []
    if args.case in ("2d1", "both"):
        results.update({f"st1_reference_{k}": REFERENCE_2D1[k] for k in REFERENCE_2D1})
        results.update({f"st1_reference_interval_{k}": list(v) for k, v in INTERVALS_2D1.items()})
        results["st1_reference_interval_recirculation_length"] = list(RECIRCULATION_2D1)
        results.update(st1_sph_share=share, st1_c0_over_um=c0_over_um["st1"])
        runs = []
        for n in args.resolutions:
            out = run(n, args.um, args.t_end, args.ramp, args.sample or SAMPLE["st1"], args.max_wall, box,
                      args.average, figure=args.out / f"vorticity_st1_{n}.png", coupling=coupling,
                      c0_over_um=c0_over_um["st1"], sph=sph, state=args.out / f"state_st1_{n}.h5",
                      resume=resume(f"st1_{n}"), warm_start=warm(f"st1_{n}"), history_name=f"history_{n}", **layout)
            figures.append(f"vorticity_st1_{n}.png")
            _store(results, "st1", out, COMMON_KEYS + ST1_KEYS)
            # the finest resolution's (the last)
            results["st1_cost_ratio_vs_sph_channel"] = out["wall_per_time"] / out["sph_channel_wall_per_time"]
            write_table(args.out, f"history_{n}", out["history"], title=f"2D-1 at D/dx = {n}: Cd, Cl, Delta p")
            runs.append(out)
        write_table(args.out, "cylinder_channel",
                    [{k: r[k] for k in ("d_over_dx", "status", "t_reached", "cd", "cl", "dp", "steady",
                                        "wall_per_time", "max_band_lack", "mass_drift", "seeded",
                                        "mass_net_in")} for r in runs],
                    title="Schäfer-Turek 2D-1, coupled SPH-FV")
        figures += _figures(args.out, "st1", runs, INTERVALS_2D1, None)
    if args.case in ("2d2", "both"):
        results.update({f"st2_reference_interval_{k}": list(v) for k, v in INTERVALS_2D2.items()})
        results.update(st2_sph_share=share, st2_settle=args.settle, st2_c0_over_um=c0_over_um["st2"])
        runs = []
        for n in args.resolutions_2d2:
            out = run(n, UM_2D2, args.t_end, args.ramp, args.sample or SAMPLE["st2"], args.max_wall, box,
                      args.average, figure=args.out / f"vorticity_st2_{n}.png", coupling=coupling,
                      c0_over_um=c0_over_um["st2"], sph=sph, state=args.out / f"state_st2_{n}.h5",
                      resume=resume(f"st2_{n}"), warm_start=warm(f"st2_{n}"), history_name=f"history_2d2_{n}", **layout)
            figures.append(f"vorticity_st2_{n}.png")
            found, problem = shedding(out["history"], args.settle)
            out.update(found)
            if problem:
                out["status"] += f"; {problem}"
            _store(results, "st2", out, COMMON_KEYS + ST2_KEYS)
            write_table(args.out, f"history_2d2_{n}", out["history"], title=f"2D-2 at D/dx = {n}: Cd, Cl, Delta p")
            windows = _windows(out["history"])
            results[f"st2_windows_{n}"] = windows
            if windows:
                write_table(args.out, f"windows_2d2_{n}", windows,
                            title=f"2D-2 at D/dx = {n}: Cd, Cl, Delta p by {WINDOW_2D2:g} time units")
            runs.append(out)
        write_table(args.out, "cylinder_channel_2d2",
                    [{k: r[k] for k in ("d_over_dx", "status", "t_reached", "cd_max", "cl_max", "strouhal", "dp",
                                        "periods", "settled", "wall_per_time", "max_band_lack", "mass_drift",
                                        "seeded", "mass_net_in")} for r in runs],
                    title="Schäfer-Turek 2D-2, coupled SPH-FV")
        figures += _figures(args.out, "st2", runs, INTERVALS_2D2, args.settle)
    results["figures"] = figures
    write_results(args.out, results, command=" ".join(sys.argv))
    print({k: v for k, v in results.items() if not isinstance(v, list)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
