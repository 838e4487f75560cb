"""Periodic Taylor-Green vortex on one finite-volume block: space and time convergence.

Space: grids of n x n cells on [0, 2 pi]^2 with dt at a fixed convective CFL, errors
against the exact solution at t_end (velocity on the solved faces, pressure p^{n+1/2}
against the exact pressure at t_end - dt/2, means removed). Time: one grid, several dt,
errors against a run on the same grid with ``--reference-factor`` times more steps.

Writes ``results.json`` with

    order_u, order_p              fitted space orders (max norm) over the grids
    order_u_rms, order_p_rms      the same in the root-mean-square norm
    order_u_time, order_p_time    fitted time orders (max norm)
    max_div                       largest max |div u| after projection over all runs
    kinetic_energy_error_finest   relative error of the kinetic energy on the finest grid

and ``space.md/csv``, ``time.md/csv``, ``convergence.png``.

    python validation/fv_taylor_green.py --out out/fv_taylor_green
    python validation/fv_taylor_green.py --quick

The runs are independent: ``--workers N`` runs them on N local processes (default 2; 1:
serially), ``--scheduler ADDRESS`` on a Dask cluster.
"""
from __future__ import annotations

import os

# numba and a multi-threaded BLAS compete for the same cores; BLAS work here is vector-sized
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv.analysis import fitted_order, pressure_errors, solved_velocities, velocity_errors
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import run_sampled
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

L = 2.0 * math.pi
PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}


def run(n: int, nu: float, t_end: float, steps: int,
        poisson_tol: float) -> tuple[FVLayout, float, float, float]:
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (L, L), (n, n), PERIODIC)], nu=nu,
                      poisson_tol=poisson_tol, helmholtz_tol=min(poisson_tol, 1e-12))
    dt = t_end / steps
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))
    # a time-convergence study prescribes its steps: exactly `steps` of dt
    run = run_sampled(layout, math.inf, lambda sim: {"max_div": layout.diagnostics()["max_div"]},
                      initial=False, fixed_dt=dt, stop_iteration=steps, label=f"fv n={n}")
    max_div = max(0.0, float(np.max(run.samples["max_div"])))
    return layout, dt, max_div, run.simulation.wall_time


def run_case(case: dict) -> dict:
    """One run of the space or time study (independent of the others: a sweep case)."""
    n, nu, t_end = case["n"], case["nu"], case["t_end"]
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    if case["study"] == "space":
        steps = int(math.ceil(t_end / (case["cfl"] * L / n)))
        layout, dt, run_div, seconds = run(n, nu, t_end, steps, case["poisson_tol"])
        eu = velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end))
        ep = pressure_errors(layout, lambda x, y: exact.pressure(x, y, t_end - 0.5 * dt))
        ke = layout.diagnostics()["kinetic_energy"]
        ke_exact = math.pi**2 * exact.decay(t_end) ** 2
        return {"max_div": run_div,
                "row": {"n": n, "h": L / n, "dt": dt, "steps": steps, "u_max": eu.max,
                        "u_rms": eu.rms, "p_max": ep.max, "p_rms": ep.rms, "max_div": run_div,
                        "kinetic_energy_error": abs(ke - ke_exact) / ke_exact,
                        "seconds": seconds}}
    steps = case["steps"]
    layout, dt, run_div, seconds = run(n, nu, t_end, steps, case["poisson_tol"])
    rt = layout.runtime(0)
    p = rt.p_level.ravel()[rt.topo.cells.active_flat]
    return {"max_div": run_div, "u": solved_velocities(layout), "p": p - p.mean(),
            "row": {"n": n, "dt": dt, "steps": steps, "seconds": seconds}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/fv_taylor_green"))
    parser.add_argument("--quick", action="store_true", help="small grids, runs in seconds")
    parser.add_argument("--nu", type=float, default=0.05)
    parser.add_argument("--t-end", type=float, default=1.0)
    parser.add_argument("--cfl", type=float, default=0.5)
    parser.add_argument("--grids", type=int, nargs="+", default=None)
    parser.add_argument("--time-grid", type=int, default=None)
    parser.add_argument("--time-nu", type=float, default=0.5,
                        help="viscosity of the time study (a larger nu makes the time error visible)")
    parser.add_argument("--time-steps", type=int, nargs="+", default=None)
    parser.add_argument("--reference-factor", type=int, default=8)
    parser.add_argument("--poisson-tol", type=float, default=1e-12)
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    grids = args.grids or ([16, 32, 64] if args.quick else [32, 64, 128])
    time_grid = args.time_grid or (16 if args.quick else 32)
    time_steps = args.time_steps or ([10, 20, 40] if args.quick else [20, 40, 80])
    t_end = args.t_end
    reference_steps = args.reference_factor * max(time_steps)
    cases = ([{"study": "space", "n": n, "nu": args.nu, "t_end": t_end, "cfl": args.cfl,
               "poisson_tol": args.poisson_tol} for n in grids]
             + [{"study": "time", "n": time_grid, "nu": args.time_nu, "t_end": t_end,
                 "steps": steps, "poisson_tol": args.poisson_tol}
                for steps in [reference_steps] + list(time_steps)])
    options = sweep_options(args, parser)
    print(f"{len(cases)} runs on {sweep_description(options)}", flush=True)
    outcomes = run_sweep(run_case, cases, **options)
    space_rows = [o["row"] for o in outcomes[:len(grids)]]
    for row in space_rows:
        print(f"space n={row['n']}: u {row['u_max']:.3e} p {row['p_max']:.3e} div "
              f"{row['max_div']:.1e} ({row['seconds']:.1f} s)", flush=True)
    reference, timed = outcomes[len(grids)], outcomes[len(grids) + 1:]
    max_div = max(o["max_div"] for o in outcomes)
    time_rows = []
    for outcome in timed:
        row = dict(outcome["row"])
        row["u_max"] = float(np.abs(outcome["u"] - reference["u"]).max())
        row["p_max"] = float(np.abs(outcome["p"] - reference["p"]).max())
        time_rows.append(row)
        print(f"time dt={row['dt']:.4f}: u {row['u_max']:.3e} p {row['p_max']:.3e}", flush=True)

    h = [r["h"] for r in space_rows]
    dts = [r["dt"] for r in time_rows]
    results = {
        "order_u": fitted_order(h, [r["u_max"] for r in space_rows]),
        "order_p": fitted_order(h, [r["p_max"] for r in space_rows]),
        "order_u_rms": fitted_order(h, [r["u_rms"] for r in space_rows]),
        "order_p_rms": fitted_order(h, [r["p_rms"] for r in space_rows]),
        "order_u_time": fitted_order(dts, [r["u_max"] for r in time_rows]),
        "order_p_time": fitted_order(dts, [r["p_max"] for r in time_rows]),
        "max_div": max_div,
        "kinetic_energy_error_finest": space_rows[-1]["kinetic_energy_error"],
        "parameters": {"nu": args.nu, "t_end": t_end, "cfl": args.cfl, "grids": grids,
                       "time_grid": time_grid, "time_nu": args.time_nu, "time_steps": time_steps,
                       "reference_steps": reference_steps,
                       "poisson_tol": args.poisson_tol, "quick": args.quick},
        "space": space_rows,
        "time": time_rows,
    }
    out = args.out
    write_results(out, results, command=" ".join(sys.argv))
    write_table(out, "space", space_rows, title="Taylor-Green, space convergence (dt at fixed CFL)")
    write_table(out, "time", time_rows, title=f"Taylor-Green, time convergence on {time_grid}^2")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    ax = axes[0]
    ax.loglog(h, [r["u_max"] for r in space_rows], "o-", label=f"u, order {results['order_u']:.2f}")
    ax.loglog(h, [r["p_max"] for r in space_rows], "s-", label=f"p, order {results['order_p']:.2f}")
    ax.loglog(h, [space_rows[0]["u_max"] * (x / h[0]) ** 2 for x in h], "k--", label="slope 2")
    ax.set_xlabel("h")
    ax.set_ylabel("max error")
    ax.set_title("space (dt at fixed CFL)")
    ax.legend()
    ax = axes[1]
    ax.loglog(dts, [r["u_max"] for r in time_rows], "o-", label=f"u, order {results['order_u_time']:.2f}")
    ax.loglog(dts, [r["p_max"] for r in time_rows], "s-", label=f"p, order {results['order_p_time']:.2f}")
    ax.loglog(dts, [time_rows[0]["u_max"] * (x / dts[0]) ** 2 for x in dts], "k--", label="slope 2")
    ax.set_xlabel("dt")
    ax.set_title(f"time ({time_grid}^2, nu = {args.time_nu})")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    print(f"order_u {results['order_u']:.3f}  order_p {results['order_p']:.3f}  "
          f"order_u_time {results['order_u_time']:.3f}  order_p_time {results['order_p_time']:.3f}  "
          f"max_div {max_div:.2e}  -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
