"""Schäfer-Turek 2D-1 and 2D-2 on the FV alone, the cylinder held by direct forcing.

A reference for the coupled runs of validation/cylinder_channel.py at the same grid: the
channel on one FV block of cells ``D / n``, the inflow, walls and outflow of
:func:`hybrid.cases.cylinder_channel.cylinder_scene`, and the cylinder as a solid body of
the FV (:mod:`hybrid.fv.solid`: the predicted velocity of every face scaled by one minus
its control volume's solid fraction, the force the momentum that takes out). The body's
outline is smeared over a cell, so its coefficients carry a first-order error of their own;
what the run tells is how the FV's scheme, step and outflow shed vortices behind a body at
that grid without any SPH.

Each resolution runs from rest, the inflow raised over ``--ramp`` time units, to
``--t-end``, sampling Cd, Cl (from the forcing's force) and Delta p (the FV pressure at
(0.15, 0.2) and (0.25, 0.2), on the smeared outline) every ``--sample`` time units.
2D-1 (``--case 2d1``): the means over the last time unit. 2D-2 (``--case 2d2``): the
coefficients of :func:`hybrid.cases.cylinder_channel.shedding_coefficients` over
``t >= --settle`` and the quarter-unit windows of the coupled script.

Keys (``<n>`` the resolution D/dx): ``fvsolid_st1_{cd,cl,dp}_<n>``;
``fvsolid_st2_{cd_max,cl_max,strouhal,dp,periods,cl_max_change}_<n>``, ``fvsolid_st2_windows_<n>``;
``fvsolid_<c>_wall_s_<n>``, ``fvsolid_<c>_steps_<n>``, ``fvsolid_<c>_status_<n>``;
``fvsolid_<c>_fastest_u_<n>`` and ``..._fastest_u_x_<n>``: the largest face speed ``|u|`` over
the samples and where it stood (the faces that set the CFL step).
``--outflow KEY=VALUE`` sets the outflow's options over the case's (its sponge,
:data:`hybrid.cases.cylinder_channel.CASE_OUTFLOW`; ``sponge_length=0 sponge_rate=0``: none).

    python validation/cylinder_fv_solid.py --case 2d2 --resolutions 10 20 --out out/cylinder_fv_solid
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.cases.cylinder_channel import (PRESSURE_PROBES, RHO, DIAMETER, fv_alone_channel, mean_speed,
                                           outflow_options, shedding_coefficients)
from hybrid.key_values import parse_key_values
from hybrid.output.periodic_signal import window_summary
from hybrid.output.tables import write_results, write_table

UM = {"2d1": 0.3, "2d2": 1.5}
TAG = {"2d1": "st1", "2d2": "st2"}
FORCE_LIMIT = 100.0
"""A drag coefficient beyond this stops a run: the flow has left its range."""
WINDOW = 0.25
"""The width of the 2D-2 summary's windows, as in validation/cylinder_channel.py."""


def run(d_over_dx: int, um: float, t_end: float, ramp: float, sample: float, cfl: float,
        outflow: dict[str, Any] | None = None) -> dict[str, Any]:
    """A run from rest to ``t_end``: its history, how it ended, its largest face speed."""
    layout = fv_alone_channel(d_over_dx, um, cfl, ramp, outflow)
    scale = 0.5 * RHO * mean_speed(um) ** 2 * DIAMETER
    px = np.array([p[0] for p in PRESSURE_PROBES])
    py = np.array([p[1] for p in PRESSURE_PROBES])
    history: list[dict[str, float]] = []
    start = time.perf_counter()
    next_sample, status, fastest = sample, "reached t-end", (0.0, math.nan)
    while layout.time < t_end - 1e-12:
        layout.step(layout.stable_dt())
        fx, fy = layout.solid_force()
        if not (math.isfinite(fx) and math.isfinite(fy)) or abs(fx) > FORCE_LIMIT * scale:
            status = f"left the flow's range at t={layout.time:.4g} (Cd {fx / scale:.3g})"
            break
        if layout.time >= next_sample - 1e-12:
            p = layout.sample(px, py, layout.time).p
            history.append({"time": float(layout.time), "cd": fx / scale, "cl": fy / scale,
                            "dp": float(p[0] - p[1])})
            fastest = max([fastest] + [(value, x) for _, comp, value, x, _ in layout.fastest_faces()
                                       if comp == "u"])
            next_sample += sample
    return {"history": history, "status": status, "wall_s": time.perf_counter() - start,
            "steps": layout.step_count, "t_reached": float(layout.time), "fastest_u": fastest}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", choices=sorted(UM), default="2d2")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[10, 20], help="D/dx of the FV cells")
    parser.add_argument("--t-end", type=float, default=None, help="default 6 (2d1) or 10 (2d2)")
    parser.add_argument("--settle", type=float, default=6.0, help="2D-2: samples at t >= settle count")
    parser.add_argument("--ramp", type=float, default=1.0)
    parser.add_argument("--cfl", type=float, default=0.5)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--quick", action="store_true", help="D/dx 10 to t = 1 (seconds)")
    parser.add_argument("--outflow", nargs="+", default=[], metavar="KEY=VALUE",
                        help="the outflow's options over the case's, e.g. sponge_length=0.3 sponge_rate=30 (default: "
                             "the case's sponge, hybrid.cases.cylinder_channel.CASE_OUTFLOW; 0 0: none)")
    args = parser.parse_args(argv)
    try:
        outflow = parse_key_values(args.outflow, "--outflow")
        outflow_options(outflow)
    except ValueError as error:
        parser.error(str(error))
    if args.quick:
        args.resolutions, args.t_end = [10], 1.0
    t_end = args.t_end if args.t_end is not None else (6.0 if args.case == "2d1" else 10.0)
    um, tag = UM[args.case], TAG[args.case]
    sample = 0.02 if args.case == "2d1" else 0.005
    results: dict[str, Any] = {"fvsolid_case": args.case, "fvsolid_cfl": args.cfl,
                               "fvsolid_outflow": outflow_options(outflow)}
    rows = []
    for n in args.resolutions:
        out = run(n, um, t_end, args.ramp, sample, args.cfl, outflow)
        history = out["history"]
        key = f"fvsolid_{tag}"
        results.update({f"{key}_wall_s_{n}": out["wall_s"], f"{key}_steps_{n}": out["steps"],
                        f"{key}_status_{n}": out["status"], f"{key}_t_reached_{n}": out["t_reached"],
                        f"{key}_fastest_u_{n}": out["fastest_u"][0], f"{key}_fastest_u_x_{n}": out["fastest_u"][1]})
        write_table(args.out, f"history_{tag}_{n}", history)
        t = np.array([h["time"] for h in history])
        signals = {k: np.array([h[k] for h in history]) for k in ("cd", "cl", "dp")}
        row = {"D/dx": n, "wall s": round(out["wall_s"], 1), "status": out["status"]}
        if args.case == "2d1":
            last = t >= t[-1] - 1.0 if t.size else t
            for k in ("cd", "cl", "dp"):
                results[f"{key}_{k}_{n}"] = float(np.mean(signals[k][last])) if t.size else math.nan
                row[k] = results[f"{key}_{k}_{n}"]
        else:
            results[f"{key}_windows_{n}"] = window_summary(t, signals, WINDOW) if t.size else []
            try:
                found = shedding_coefficients(t, signals["cd"], signals["cl"], signals["dp"], um, args.settle)
            except ValueError as error:
                found = {}
                results[f"{key}_status_{n}"] = f"{out['status']}; too little signal: {error}"
            for k in ("cd_max", "cl_max", "strouhal", "dp", "periods", "cl_max_change"):
                results[f"{key}_{k}_{n}"] = found.get(k, math.nan)
                row[k] = results[f"{key}_{k}_{n}"]
        rows.append(row)
        print(row, flush=True)
    write_table(args.out, f"coefficients_{tag}", rows)
    write_results(args.out, results, command=" ".join(sys.argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
