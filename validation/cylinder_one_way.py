"""Schäfer-Turek 2D-2 (or 2D-1) with the SPH strip's ghosts read one way from the FV alone.

The coupled case of validation/cylinder_channel.py (:func:`hybrid.cases.cylinder_channel.
make_cylinder_channel`, its defaults), but the ghosts of the upstream and the downstream
interface (``--upstream``, ``--downstream``) take what the option names from the solution of
the FV alone (:func:`hybrid.cases.cylinder_channel.fv_alone_channel`: the channel on one
block, the cylinder held by direct forcing), which never sees the SPH
(:mod:`hybrid.coupling.one_way`): ``all`` (the default), only the velocity
(``velocity``), only the pressure (``pressure``), or nothing (``two-way``: the band fed by
the coupled FV, which takes the SPH fringe as in the case).

- Both ``all``: the coupled FV is not stepped; the SPH strip is a zoom on the FV alone's
  flow, its lift and drag the SPH's own answer to a given outer flow.
- Otherwise the two-way pair runs and the bands that read the FV alone read it within each
  of its steps: which of the loops, and which of their fields, a coupled result needs.

Each run: from rest, the inflow raised over one time unit, to ``--t-end``, the FV alone's
step (CFL ``--cfl``; with a two-way interface the pair's own step, which spans the sound's
travel to its fringe, within the FV's CFL limit) shared by both sides; every 0.005 (2D-2) or 0.02 (2D-1) a history row
with the SPH's Cd, Cl (the cylinder's wall particles), Delta p (the SPH's MLS) and the FV
alone's Cd, Cl (its forcing's force). A drag coefficient beyond 100 or a non-finite one
stops a run, as does ``--max-wall`` (its figures then over the time reached). See docs/decisions.md, "The SPH driven one way by the FV alone".

Keys (``<n>`` the resolution D/dx, ``<c>`` ``st1`` or ``st2``): ``oneway_upstream``,
``oneway_downstream``, ``oneway_case``, ``oneway_c0_over_um`` (the SPH's sound speed over Um,
None: the setup layer's 15; ``--c0-over-um``);
``oneway_<c>_windows_<n>`` (the SPH's quarter-unit windows, as validation/cylinder_channel.py's),
``oneway_<c>_fv_windows_<n>`` (the FV alone's); 2D-2: ``oneway_st2_{cd_max,cl_max,strouhal,dp,
periods,cl_max_change}_<n>`` over ``t >= --settle``
(:func:`hybrid.cases.cylinder_channel.shedding_coefficients`) and the FV alone's
``oneway_st2_fv_{cd_max,cl_max,strouhal}_<n>``; 2D-1: ``oneway_st1_{cd,cl,dp}_<n>`` (means over
the last time unit); ``oneway_<c>_status_<n>``, ``oneway_<c>_t_reached_<n>``,
``oneway_<c>_wall_s_<n>``, ``oneway_<c>_sph_mass_drift_<n>`` (largest relative change of the
SPH fluid's mass).

    python validation/cylinder_one_way.py --resolutions 10 --t-end 8 --settle 4 --out out/oneway_all_10
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.cases.cylinder_channel import (DEFAULT_BOX, DIAMETER, RHO, coefficients, cylinder_scene, fv_alone_channel,
                                           make_cylinder_channel, mean_speed, shedding_coefficients,
                                           sound_speed_over_um)
from hybrid.coupling.one_way import FIELDS, feed_bands_one_way, step_one_way
from hybrid.fv.layout import CFL_LIMIT
from hybrid.key_values import parse_key_values
from hybrid.output.periodic_signal import window_summary
from hybrid.output.tables import write_results, write_table
from hybrid.sph.particles import ParticleKind

UM = {"2d1": 0.3, "2d2": 1.5}
TAG = {"2d1": "st1", "2d2": "st2"}
MODES = ("two-way", *FIELDS)
FORCE_LIMIT = 100.0
"""A drag coefficient beyond this stops a run: the flow has left its range."""
WINDOW = 0.25


def _fluid_mass(sph) -> float:
    pa = sph.particles
    return float(np.sum(pa.m[pa.kind == ParticleKind.FLUID]))


def build(d_over_dx: int, um: float, upstream: str, downstream: str, cfl: float, sph_options: dict[str, Any],
          box: tuple[float, float, float, float] = DEFAULT_BOX, c0: float | None = None):
    """The coupled case (``c0`` None: the case's sound speed), the FV alone, the view the
    bands read, and what is stepped."""
    coupled = make_cylinder_channel(d_over_dx, um, box=box, sph=sph_options or None, c0=c0).model
    fv = fv_alone_channel(d_over_dx, um, cfl, 1.0)
    bands = coupled.sph_bands
    first, last = np.argsort([float(np.mean(s[0])) for s in bands.seed_points])[[0, -1]]
    chosen = [(int(k), what) for k, what in ((first, upstream), (last, downstream)) if what != "two-way"]
    view = feed_bands_one_way(coupled.sph, bands, fv, [k for k, _ in chosen], fields=[w for _, w in chosen])
    return coupled, fv, view, coupled.sph if upstream == downstream == "all" else coupled


def run(d_over_dx: int, um: float, upstream: str, downstream: str, t_end: float, sample: float, cfl: float,
        sph_options: dict[str, Any], max_wall: float = math.inf,
        box: tuple[float, float, float, float] = DEFAULT_BOX, c0: float | None = None) -> dict[str, Any]:
    coupled, fv, view, stepped = build(d_over_dx, um, upstream, downstream, cfl, sph_options, box, c0)
    alone = stepped is coupled.sph
    scale = 0.5 * RHO * mean_speed(um) ** 2 * DIAMETER
    mass0 = _fluid_mass(coupled.sph)
    history: list[dict[str, float]] = []
    next_sample, status, drift = sample, "reached t-end", 0.0
    start = time.perf_counter()
    try:
        while fv.time < t_end - 1e-12:
            if time.perf_counter() - start > max_wall:
                status = f"stopped by its wall-time limit at t={fv.time:.4g}"
                break
            # the two-way pair's own step (it spans the sound's travel to its fringe), which the
            # FV alone then takes too, within its CFL limit
            dt = fv.stable_dt() if alone else min(coupled.stable_dt(), fv.stable_dt(cfl=CFL_LIMIT))
            step_one_way(stepped, fv, view, dt)
            if fv.time < next_sample - 1e-12:
                continue
            next_sample += sample
            c = coefficients(coupled, um)
            fx, fy = fv.solid_force()
            drift = max(drift, abs(_fluid_mass(coupled.sph) / mass0 - 1.0))
            history.append({"time": float(fv.time), "cd": c["cd"], "cl": c["cl"], "dp": c["dp"],
                            "cd_fv": fx / scale, "cl_fv": fy / scale})
            if not all(math.isfinite(v) for v in history[-1].values()) or abs(c["cd"]) > FORCE_LIMIT:
                status = f"left the flow's range at t={fv.time:.4g} (Cd {c['cd']:.3g})"
                break
    except (FloatingPointError, RuntimeError, ValueError) as error:
        status = f"stopped at t={fv.time:.4g}: {error}"
    return {"history": history, "status": status, "wall_s": time.perf_counter() - start,
            "t_reached": float(fv.time), "sph_mass_drift": drift}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--upstream", choices=MODES, default="all", help="what the upstream band takes from the FV alone")
    parser.add_argument("--downstream", choices=MODES, default="all", help="what the downstream band takes from it")
    parser.add_argument("--case", choices=sorted(UM), default="2d2")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[10], help="D/dx")
    parser.add_argument("--t-end", type=float, default=8.0)
    parser.add_argument("--settle", type=float, default=4.0, help="2D-2: samples at t >= settle count")
    parser.add_argument("--box", type=float, nargs=4, default=list(DEFAULT_BOX), metavar=("X0", "Y0", "X1", "Y1"),
                        help="the SPH region (validation/cylinder_channel.py --box)")
    parser.add_argument("--max-wall", type=float, default=math.inf, help="seconds per run, then it stops")
    parser.add_argument("--cfl", type=float, default=0.5, help="the FV alone's CFL number")
    parser.add_argument("--c0-over-um", type=float, default=None,
                        help="the SPH's sound speed in units of Um (default: the case's, "
                             "hybrid.cases.cylinder_channel.sound_speed_over_um: 15 for 2D-1, 20 for 2D-2)")
    parser.add_argument("--sph", nargs="+", default=[], metavar="KEY=VALUE",
                        help="the SPH region's options over the case's (validation/cylinder_channel.py --sph)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--quick", action="store_true", help="D/dx 10 to t = 0.05 (seconds)")
    args = parser.parse_args(argv)
    try:
        sph_options = parse_key_values(args.sph, "--sph")
    except ValueError as error:
        parser.error(str(error))
    if args.quick:
        args.resolutions, args.t_end = [10], 0.05
    if not args.t_end > 0:
        parser.error(f"--t-end={args.t_end:g} must be > 0")
    if args.case == "2d2" and not args.quick and not 0 <= args.settle < args.t_end:
        parser.error(f"--settle={args.settle:g} must be in [0, t-end = {args.t_end:g})")
    if any(n % 10 or not 10 <= n <= 200 for n in args.resolutions):
        parser.error(f"--resolutions {args.resolutions} must be multiples of 10 in [10, 200]")
    if args.upstream == args.downstream == "two-way":
        parser.error("--upstream and --downstream are both two-way: that is validation/cylinder_channel.py")
    if not args.max_wall > 0:
        parser.error(f"--max-wall={args.max_wall:g} must be > 0")
    if not 0 < args.cfl <= 1.0:
        parser.error(f"--cfl={args.cfl:g} must be in (0, 1]")
    um, tag = UM[args.case], TAG[args.case]
    c0_over_um = sound_speed_over_um(um) if args.c0_over_um is None else args.c0_over_um
    c0 = None if c0_over_um is None else c0_over_um * um
    for n in args.resolutions:  # the scenes declared (not built): their errors before any work
        try:
            cylinder_scene(n, um, tuple(args.box), sph=sph_options or None, c0=c0)
        except (ValueError, TypeError) as error:
            parser.error(f"D/dx = {n}: {error}")
    sample = 0.02 if args.case == "2d1" else 0.005
    mode = f"upstream {args.upstream}, downstream {args.downstream}"
    results: dict[str, Any] = {"oneway_upstream": args.upstream, "oneway_downstream": args.downstream,
                               "oneway_case": args.case, "oneway_c0_over_um": c0_over_um}
    rows = []
    for n in args.resolutions:
        out = run(n, um, args.upstream, args.downstream, args.t_end, sample, args.cfl, sph_options, args.max_wall, tuple(args.box),
                  c0)
        key, history = f"oneway_{tag}", out["history"]
        results.update({f"{key}_{k}_{n}": out[k] for k in ("status", "t_reached", "wall_s", "sph_mass_drift")})
        write_table(args.out, f"history_{tag}_{n}", history,
                    title=f"{args.case} at D/dx = {n}, one way ({mode}): the SPH's and the FV alone's coefficients")
        t = np.array([h["time"] for h in history])
        sph = {k: np.array([h[k] for h in history]) for k in ("cd", "cl", "dp")}
        alone = {"cd": np.array([h["cd_fv"] for h in history]), "cl": np.array([h["cl_fv"] for h in history])}
        row = {"D/dx": n, "mode": mode, "t reached": round(out["t_reached"], 3),
               "wall s": round(out["wall_s"], 1), "status": out["status"]}
        if args.case == "2d1":
            last = t >= t[-1] - 1.0 if t.size else t
            for k in ("cd", "cl", "dp"):
                results[f"{key}_{k}_{n}"] = row[k] = float(np.mean(sph[k][last])) if t.size else math.nan
        else:
            results[f"{key}_windows_{n}"] = window_summary(t, sph, WINDOW) if t.size > 1 else []
            results[f"{key}_fv_windows_{n}"] = window_summary(t, alone, WINDOW) if t.size > 1 else []
            for name, signals, keys in (("", sph, ("cd_max", "cl_max", "strouhal", "dp", "periods", "cl_max_change")),
                                        ("fv_", {**alone, "dp": sph["dp"]}, ("cd_max", "cl_max", "strouhal"))):
                try:
                    found = shedding_coefficients(t, signals["cd"], signals["cl"], signals["dp"], um, args.settle)
                except ValueError as error:
                    found = {}
                    if not name:
                        results[f"{key}_status_{n}"] = row["status"] = f"{out['status']}; too little signal: {error}"
                for k in keys:
                    results[f"{key}_{name}{k}_{n}"] = row[f"{name}{k}"] = found.get(k, math.nan)
        rows.append(row)
        print(row, flush=True)
    write_table(args.out, f"coefficients_{tag}", rows, title=f"{args.case}, the SPH strip read one way ({mode})")
    write_results(args.out, results, command=" ".join(sys.argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
