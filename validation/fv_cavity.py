"""Lid-driven cavity at Re = 100 and 1000 on one finite-volume block, against Ghia et al.

Each Reynolds number is run from rest until the steady-state residual
``max |u^{n+1} - u^n| / dt`` falls below ``--tol``. The extrema of u on x = 0.5 and of v
on y = 0.5 (parabola through the three extreme face values) are compared with the
extrema tabulated by Ghia, Ghia & Shin (1982). Writes ``results.json`` with

    cavity_re100_umin_error, cavity_re1000_umin_error,
    cavity_re1000_vmax_error, cavity_re1000_vmin_error      relative errors (fractions)

plus the values, locations, steps, residuals and wall times. With ``--refinement N1 N2 N3``
Re = 100 is also run on those grids and its u minimum extrapolated (Richardson, observed
order): ``cavity_re100_umin_extrapolated``, ``cavity_re100_umin_observed_order`` and
``cavity_re100_ghia_vs_extrapolated`` (how far Ghia's value is from the grid limit).
Files: ``extrema.md/csv``,
``profiles.csv`` and the figure ``profiles.png`` (both centreline profiles against Ghia's
points).

    python validation/fv_cavity.py --out out/fv_cavity          # 128^2, Re 100 and 1000
    python validation/fv_cavity.py --quick                      # 32^2, Re 100

The runs are independent: ``--workers N`` runs them on N local processes (default 2; 1:
serially), ``--scheduler ADDRESS`` on a Dask cluster.
"""
from __future__ import annotations

import os

# numba and a multi-threaded BLAS compete for the same cores; BLAS work here is vector-sized
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hybrid.cases.cavity import (GHIA_EXTREMA, GHIA_U, GHIA_V, GHIA_X, GHIA_Y, cavity_layout,
                              centreline_extrema, centreline_profiles, run_to_steady)
from hybrid.output.tables import write_results, write_table
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options


def run_case(case: dict) -> dict:
    """One cavity run from rest to the steady state (a sweep case)."""
    n, re, cfl = case["n"], case["re"], case["cfl"]
    layout = cavity_layout(n, re, cfl=cfl)
    dt = cfl / n  # lid speed 1 sets the CFL

    def progress(step: int, t: float, residual: float) -> None:
        if step % 2000 == 0:
            print(f"Re {re}: step {step} t {t:.2f} residual {residual:.2e}", flush=True)

    run = run_to_steady(layout, case["tol"], case["max_steps"], dt=dt, check_every=20,
                        progress=progress if case["report"] else None)
    return {"run": {"steps": run.steps, "time": run.time, "residual": run.residual,
                    "converged": run.converged, "wall_seconds": run.wall_seconds},
            "extrema": centreline_extrema(layout), "profiles": centreline_profiles(layout)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/fv_cavity"))
    parser.add_argument("--quick", action="store_true", help="32^2 at Re = 100 only")
    parser.add_argument("--n", type=int, default=None, help="cells per side (even)")
    parser.add_argument("--reynolds", type=int, nargs="+", default=None, choices=sorted(GHIA_EXTREMA))
    parser.add_argument("--cfl", type=float, default=0.5)
    parser.add_argument("--tol", type=float, default=1e-6, help="steady-state residual")
    parser.add_argument("--max-steps", type=int, default=400_000)
    parser.add_argument("--refinement", type=int, nargs=3, default=None,
                        help="three grids (ratio 2) for a Re = 100 Richardson extrapolation")
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    n = args.n or (32 if args.quick else 128)
    reynolds_list = args.reynolds or ([100] if args.quick else [100, 1000])
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    results: dict = {"parameters": {"n": n, "reynolds": reynolds_list, "cfl": args.cfl, "tol": args.tol,
                                    "max_steps": args.max_steps, "quick": args.quick}}
    grids = sorted(args.refinement) if args.refinement else []
    extra_grids = [m for m in grids if not (m == n and 100 in reynolds_list)]
    cases = ([{"n": n, "re": re, "cfl": args.cfl, "tol": args.tol, "max_steps": args.max_steps,
               "report": True} for re in reynolds_list]
             + [{"n": m, "re": 100, "cfl": args.cfl, "tol": args.tol,
                 "max_steps": args.max_steps, "report": False} for m in extra_grids])
    options = sweep_options(args, parser)
    print(f"{len(cases)} runs on {sweep_description(options)}", flush=True)
    outcomes = run_sweep(run_case, cases, **options)

    rows = []
    profiles = {}
    for re, outcome in zip(reynolds_list, outcomes):
        run, extrema = outcome["run"], outcome["extrema"]
        profiles[re] = outcome["profiles"]
        prefix = f"cavity_re{re}"
        results[f"{prefix}_steps"] = run["steps"]
        results[f"{prefix}_time"] = run["time"]
        results[f"{prefix}_residual"] = run["residual"]
        results[f"{prefix}_converged"] = run["converged"]
        results[f"{prefix}_wall_seconds"] = run["wall_seconds"]
        results[f"{prefix}_step_ms"] = 1e3 * run["wall_seconds"] / max(run["steps"], 1)
        for name, (location, value) in extrema.items():
            results[f"{prefix}_{name}"] = value
            results[f"{prefix}_{name}_location"] = location
            reference = GHIA_EXTREMA[re].get(name)
            row = {"Re": re, "quantity": name, "value": value, "location": location}
            if reference is not None:
                error = abs(value - reference) / abs(reference)
                results[f"{prefix}_{name}_error"] = error
                row.update({"ghia": reference, "relative_error": error})
            rows.append(row)
        print(f"Re {re}: {run['steps']} steps to residual {run['residual']:.2e} "
              f"({run['wall_seconds']:.0f} s); "
              + ", ".join(f"{k} {v[1]:.5f} at {v[0]:.4f}" for k, v in extrema.items()), flush=True)

    if args.refinement:
        refined = iter(outcomes[len(reynolds_list):])
        values = []
        for m in grids:
            if m == n and 100 in reynolds_list:
                values.append(results["cavity_re100_umin"])
                continue
            outcome = next(refined)
            values.append(outcome["extrema"]["umin"][1])
            print(f"Re 100 on {m}^2: umin {values[-1]:.6f} ({outcome['run']['steps']} steps, "
                  f"{outcome['run']['wall_seconds']:.0f} s)", flush=True)
        coarse, medium, fine = values
        ratio = (coarse - medium) / (medium - fine)
        order = float(np.log(abs(ratio)) / np.log(grids[1] / grids[0]))
        limit = fine + (fine - medium) / (2.0 ** order - 1.0)
        results["cavity_re100_refinement"] = {"grids": grids, "umin": values}
        results["cavity_re100_umin_observed_order"] = order
        results["cavity_re100_umin_extrapolated"] = limit
        results["cavity_re100_ghia_vs_extrapolated"] = abs(GHIA_EXTREMA[100]["umin"] - limit) / abs(limit)
        for m, value in zip(grids, values):
            rows.append({"Re": 100, "quantity": f"umin on {m}^2", "value": value,
                         "ghia": GHIA_EXTREMA[100]["umin"],
                         "relative_error": abs(value - GHIA_EXTREMA[100]["umin"]) / abs(GHIA_EXTREMA[100]["umin"])})
        rows.append({"Re": 100, "quantity": f"umin extrapolated (order {order:.2f})", "value": limit,
                     "ghia": GHIA_EXTREMA[100]["umin"],
                     "relative_error": results["cavity_re100_ghia_vs_extrapolated"]})
        print(f"Re 100 umin extrapolated {limit:.6f} (order {order:.2f}); Ghia is "
              f"{results['cavity_re100_ghia_vs_extrapolated']:.2%} from it", flush=True)

    write_results(out, results, command=" ".join(sys.argv))
    write_table(out, "extrema", rows, title=f"Lid-driven cavity {n}^2: centreline extrema against Ghia et al.")
    with (out / "profiles.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["Re", "line", "coordinate", "velocity"])
        for re, prof in profiles.items():
            writer.writerows([re, "u(x=0.5)", s, q] for s, q in zip(prof["y"], prof["u"]))
            writer.writerows([re, "v(y=0.5)", s, q] for s, q in zip(prof["x"], prof["v"]))
    fig, axes = plt.subplots(1, len(profiles), figsize=(5.5 * len(profiles), 5), squeeze=False)
    for ax, (re, prof) in zip(axes[0], profiles.items()):
        ax.plot(prof["u"], prof["y"], "b-", label="u(0.5, y)")
        ax.plot(GHIA_U[re], GHIA_Y, "bo", mfc="none", label="Ghia u")
        ax.plot(prof["x"], prof["v"], "r-", label="v(x, 0.5)")
        ax.plot(GHIA_X, GHIA_V[re], "rs", mfc="none", label="Ghia v")
        ax.set_title(f"Re = {re}, {n}^2")
        ax.set_xlabel("u  /  x")
        ax.set_ylabel("y  /  v")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "profiles.png", dpi=120)
    for key in ("cavity_re100_umin_error", "cavity_re1000_umin_error", "cavity_re1000_vmax_error",
                "cavity_re1000_vmin_error"):
        if key in results:
            print(f"{key} = {results[key]:.4%}")
    print(f"-> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
