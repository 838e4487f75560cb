"""Start-up Poiseuille flow at Re = 20: periodic channel against analytic in/outflow
interfaces (paper section V, Table I).

For each case the velocity at mid-channel (x = d, y = d/2) is sampled (MLS of the fluid
and ghost particles) every ``--sample-every`` steps; over t U0 / 2d in [5, 20] and
[40, 50] the script reports mean U/U0 and the standard deviation of V/U0:

    poiseuille_<case>_mean_u_<a>_<b>, poiseuille_<case>_std_v_<a>_<b>

with <case> in (periodic, interface) and <a>_<b> in (5_20, 40_50) (a window is reported
only if the run reaches its end). For the interface case it also reports the largest
relative lack of each band's ghost count below N0 after every corrective step (and its
largest excess, which drains through the removal beyond S), and
``interface_fraction`` / ``packing_fraction``: the shares of the step spent in interface
bookkeeping (values, crossings, seeding) and in packing.

    python validation/poiseuille.py --out out/poiseuille              # d/dx = 50, t* = 50
    python validation/poiseuille.py --quick --out out/poiseuille_quick

The cases are independent: ``--workers N`` runs them on N local processes (default 2; 1:
serially), ``--scheduler ADDRESS`` on a Dask cluster.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from hybrid.cases.poiseuille import make_poiseuille
from hybrid.coupling.mls import probe_velocity
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import IterationInterval, run_sampled
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

PAPER_TABLE_I = {
    "periodic": {"mean_u_5_20": 1.02, "std_v_5_20": 0.0009, "mean_u_40_50": 1.013, "std_v_40_50": 0.0012},
    "interface": {"mean_u_5_20": 0.99, "std_v_5_20": 0.0019, "mean_u_40_50": 0.992, "std_v_40_50": 0.0019},
}
WINDOWS = ((5.0, 20.0), (40.0, 50.0))


def run_case(name: str, d_over_dx: int, re: float, t_end_star: float, sample_every: int,
             initial: str, progress_seconds: float = 10.0) -> dict:
    model, bands = make_poiseuille(d_over_dx, re, interfaces=(name == "interface"), initial=initial)
    t_end = 2.0 * t_end_star  # t* = t U0 / 2d with U0 = d = 1
    start = time.perf_counter()

    def probe(sim):
        u, v = probe_velocity(model, 1.0, 0.5)
        return {"u": u, "v": v}

    run = run_sampled(model, t_end, probe, IterationInterval(sample_every), label=name,
                      initial=False, progress_interval=progress_seconds)
    step_time = run.step_seconds
    samples = np.column_stack([run.samples["time"] / 2.0, run.samples["u"], run.samples["v"]])
    out = {"case": name, "d_over_dx": d_over_dx, "steps": model.step_count,
           "wall_time_s": time.perf_counter() - start, "samples": samples}
    for a, b in WINDOWS:
        if t_end_star < b - 1e-9:
            continue
        window = (samples[:, 0] >= a) & (samples[:, 0] <= b)
        out[f"mean_u_{a:g}_{b:g}"] = float(np.mean(samples[window, 1]))
        out[f"std_v_{a:g}_{b:g}"] = float(np.std(samples[window, 2]))
    seconds = model.timers.seconds
    if bands is not None:
        bookkeeping = seconds.get("interface_values", 0.0) + seconds.get("interface_bookkeeping", 0.0)
        out["interface_fraction"] = bookkeeping / step_time
        out["packing_fraction"] = seconds.get("packing", 0.0) / step_time
        out["bands"] = bands.summary()
        out["max_count_lack_after_correction"] = max(
            b["max_relative_lack_after_correction"] for b in out["bands"])
        out["max_count_excess"] = max(b["max_relative_excess"] for b in out["bands"])
    out["timers"] = model.timers.as_dict()
    return out


def run_sweep_case(arguments: tuple) -> dict:
    """:func:`run_case` with its arguments in one tuple (a sweep case)."""
    return run_case(*arguments)


def figure(out_dir: Path, runs: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for run in runs:
        s = run["samples"]
        axes[0].plot(s[:, 0], s[:, 1], lw=1, label=run["case"])
        axes[1].plot(s[:, 0], s[:, 2], lw=0.8, label=run["case"])
    axes[0].axhline(1.0, color="k", lw=0.5)
    axes[0].set_ylabel("U / U0 at (d, d/2)")
    axes[1].set_ylabel("V / U0 at (d, d/2)")
    axes[1].set_xlabel("t U0 / 2d")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out_dir / "mid_channel_velocity.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/poiseuille"))
    parser.add_argument("--d-over-dx", type=int, default=50, help="particles across the channel (default 50)")
    parser.add_argument("--re", type=float, default=20.0, help="Re = U0 d / nu (default 20)")
    parser.add_argument("--t-end", type=float, default=50.0, help="end time in t U0 / 2d (default 50)")
    parser.add_argument("--cases", default="periodic,interface", help="comma-separated: periodic, interface")
    parser.add_argument("--sample-every", type=int, default=5, help="probe every N steps (default 5)")
    parser.add_argument("--initial", choices=("lattice", "packed"), default="lattice",
                        help="initial fluid particles (default lattice, a packed fixed point)")
    parser.add_argument("--quick", action="store_true", help="d/dx = 16 to t* = 1")
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    if args.quick:
        args.d_over_dx, args.t_end = 16, 1.0
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    for case in cases:
        if case not in PAPER_TABLE_I:
            parser.error(f"--cases: {case!r} is not one of {sorted(PAPER_TABLE_I)}")
    options = sweep_options(args, parser)
    print(f"{len(cases)} cases on {sweep_description(options)}", file=sys.stderr)
    runs = run_sweep(run_sweep_case,
                     [(case, args.d_over_dx, args.re, args.t_end, args.sample_every, args.initial)
                      for case in cases], **options)
    results: dict = {"d_over_dx": args.d_over_dx, "re": args.re, "t_end_star": args.t_end}
    rows = []
    for run in runs:
        row = {"case": run["case"], "d/dx": run["d_over_dx"], "steps": run["steps"],
               "wall_time_s": run["wall_time_s"]}
        for key in ("mean_u_5_20", "std_v_5_20", "mean_u_40_50", "std_v_40_50"):
            if key in run:
                results[f"poiseuille_{run['case']}_{key}"] = run[key]
                row[key] = run[key]
                row[f"paper_{key}"] = PAPER_TABLE_I[run["case"]][key]
        rows.append(row)
        results[f"poiseuille_{run['case']}_wall_time_s"] = run["wall_time_s"]
        for key in ("interface_fraction", "packing_fraction", "max_count_lack_after_correction",
                    "max_count_excess",
                    "bands", "timers"):
            if key in run:
                results[key if key != "timers" else f"{run['case']}_timers"] = run[key]
    write_table(args.out, "table1", rows, title=f"Poiseuille Re={args.re:g}, d/dx={args.d_over_dx} (paper Table I)")
    for run in runs:
        write_table(args.out, f"probe_{run['case']}",
                    [{"t_star": s[0], "u": s[1], "v": s[2]} for s in run["samples"]])
    figure(args.out, runs)
    write_results(args.out, results, " ".join(sys.argv))
    for row in rows:
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
