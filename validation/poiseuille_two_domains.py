"""Start-up Poiseuille flow at Re = 20 with a finer SPH domain inside the periodic channel
(paper section V-B, figures 14-16, Table II).

Geometry: :func:`hybrid.cases.poiseuille_pair.make_poiseuille_pair` (the periodic channel
with the finer slab of ``slab_width`` inside, coupled both ways, the inner domain
sub-cycled; removal, seeding and packing on in every band).

Probe: the paper reads the inner domain "at x = 0.5 d, y = 0.5 d" of its own frame, i.e.
the middle of the slab: here (x, y) = (1.0, 0.5), MLS of the inner domain's fluid and ghost
particles, every ``--sample-dt``. Over 5 < t U0 / 2d < 20:

    table2_<row>_mean_u, table2_<row>_std_v, table2_<row>_wall_time_s

for rows A (25/25), B (50/50), C (50/100), D (50/200) (``--rows``). And
``subcycling_cost_ratio``: wall time of the sub-cycled pair (outer coarse + inner fine) over
that of one periodic channel at the inner's spacing everywhere, both stepped over the same
``--cost-time`` in this run (configuration ``--cost-row``, default the finest row run), for
each inner slab width of ``--cost-slab-widths`` (default 0.25, 0.5 and 1.0 d) against the
same single run: ``subcycling_cost_ratio_by_slab_width``,
``subcycling_fine_particle_fraction_by_slab_width``.
The inner domain steps at the fine step like the single channel, so the ratio cannot fall
below the fine particle fraction (the inner domain's particles over the single channel's);
the ratio's excess over the fraction is what the outer domain and the exchange cost.
``subcycling_cost_ratio`` (and ``subcycling_fine_particle_fraction``) is the narrowest
slab's: the question it answers is whether a fine domain over part of the flow costs less
than refining everywhere, and Table II's slab (width 1.0, also reported as
``subcycling_cost_ratio_table2_slab``) is not such a part: with its bands and walls it holds
0.58 of the single fine channel's particles at row C, above any useful bound on the ratio.
A width too narrow for the cost row's outer bands (0.25 at d/dx = 25) is dropped from the
default list and refused, before any run, when given. ``--cost-repeats`` rounds (default 2)
keep each configuration's shortest time.
Timings are wall-clock on a shared machine: compare them within one run only.

    python validation/poiseuille_two_domains.py --rows A,B --out out/poiseuille2
    python validation/poiseuille_two_domains.py --quick --out out/poiseuille2_quick

The rows are independent: ``--workers N`` runs them on N local processes (default 2; 1:
serially), ``--scheduler ADDRESS`` on a Dask cluster; the sub-cycling cost ratio is timed
afterwards in this process alone.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from hybrid.cases.poiseuille import make_poiseuille
from hybrid.cases.poiseuille_pair import (CHANNEL_LENGTH, CONTINUITY_FORM, MLS_ORDER, SHIFTING,
                                         SLAB_WIDTH, make_poiseuille_pair, slab_range,
                                         slab_width_problem)
from hybrid.coupling.mls import probe_velocity
from hybrid.coupling.sph_sph import DEFAULT_REFIT_SHIFT
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import TimeInterval, run_sampled
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

PAPER_TABLE_II = {"A": (25, 25, 0.90, 0.0021), "B": (50, 50, 0.97, 0.0015),
                  "C": (50, 100, 0.99, 0.0012), "D": (50, 200, 0.99, 0.0010)}
WINDOW = (5.0, 20.0)
PROBE = (1.0, 0.5)


def run_row(name: str, d_outer: int, d_inner: int, args) -> dict:
    coupled = make_poiseuille_pair(d_outer, d_inner, args.re, mls_order=args.mls_order,
                                   continuity_form=args.continuity, refit_shift=args.refit_shift)
    t_end = 2.0 * args.t_end  # t* = t U0 / 2d

    def probe(sim):
        u, v = probe_velocity(coupled.fine, *PROBE)
        return {"u": u, "v": v}

    # sampled on the first step at or past each sample time: the steps are not trimmed
    run = run_sampled(coupled, t_end, probe, TimeInterval(args.sample_dt, land=False),
                      label=name)
    wall = run.simulation.wall_time
    samples = np.column_stack([run.samples["time"] / 2.0, run.samples["u"], run.samples["v"]])
    out = {"row": name, "d_outer": d_outer, "d_inner": d_inner, "wall_time_s": wall,
           "steps": coupled.step_count, "inner_steps": coupled.fine.step_count,
           "substeps": coupled.last_substeps, "samples": samples,
           "particles": {"outer": int(coupled.coarse.particles.n), "inner": int(coupled.fine.particles.n)},
           "bands": {"outer": coupled.coarse_bands.summary(), "inner": coupled.fine_bands.summary()},
           "timers": coupled.all_timers().as_dict(), "slab": list(slab_range(d_outer))}
    a, b = WINDOW
    if args.t_end >= b - 1e-9:
        window = (samples[:, 0] >= a) & (samples[:, 0] <= b)
        out["mean_u"] = float(np.mean(samples[window, 1]))
        out["std_v"] = float(np.std(samples[window, 2]))
    return out


def run_sweep_row(arguments: tuple) -> dict:
    """:func:`run_row` with its arguments in one tuple (a sweep case)."""
    return run_row(*arguments)


def _time_stepping(model, duration: float) -> tuple[float, int]:
    """The runner's wall time to advance ``model`` by ``duration``, and its step count."""
    model.stable_dt()  # first evaluation outside the timing
    run = run_sampled(model, model.time + duration, label="cost")
    return run.simulation.wall_time, model.step_count


def subcycling_cost(d_outer: int, d_inner: int, re: float, duration: float,
                    mls_order: int = MLS_ORDER, continuity_form: str = CONTINUITY_FORM,
                    slab_widths: tuple[float, ...] = (SLAB_WIDTH,), repeats: int = 1,
                    refit_shift: float = DEFAULT_REFIT_SHIFT) -> dict:
    """Wall time of the coupled pair against one channel at the inner spacing everywhere.

    Also the split of the pair's time (outer steps, inner sub-steps, captures for the MLS
    exchange) and ``fine_particle_fraction``: the inner domain's particles (fluid, ghosts,
    frozen and walls) over the single fine channel's. Both step at the fine step, so that
    fraction is what the ratio would be if the outer domain and the exchange cost nothing.

    The narrowest of ``slab_widths`` is the headline; every width is timed against the same
    single fine run, in ``by_slab_width``, so the ratio's dependence on the fine fraction
    (its floor) and on the exchange is read in one run. With ``repeats`` > 1 every
    configuration is run that many times from its start, the rounds interleaved (single,
    then each width, then again), and the shortest time of each is kept: a job that shared
    the machine for a while then slows one round, not one configuration.
    """
    def single_model():
        return make_poiseuille(d_inner, re, shifting=SHIFTING, continuity_form=continuity_form)[0]

    def pair_model(width):
        return make_poiseuille_pair(d_outer, d_inner, re, mls_order=mls_order,
                                    continuity_form=continuity_form, slab_width=width,
                                    refit_shift=refit_shift)

    single_times, pair_times = [], {width: [] for width in slab_widths}
    pairs = {}
    for _ in range(repeats):
        single = single_model()
        elapsed, single_steps = _time_stepping(single, duration)
        single_times.append(elapsed)
        for width in slab_widths:
            pair = pair_model(width)
            elapsed, coupled_steps = _time_stepping(pair, duration)
            pair_times[width].append(elapsed)
            if elapsed == min(pair_times[width]):
                pairs[width] = (pair, coupled_steps)
    single_time = min(single_times)
    by_width = []
    for width in slab_widths:
        pair, coupled_steps = pairs[width]
        coupled_time = min(pair_times[width])
        seconds = pair.timers.seconds
        outer_name, inner_name = pair.names
        by_width.append({
            "slab_width": float(width), "slab": list(slab_range(d_outer, width)),
            "coupled_wall_time_s": coupled_time, "coupled_wall_times_s": pair_times[width],
            "coupled_steps": coupled_steps,
            "outer_step_s": seconds.get(f"{outer_name}_step", 0.0),
            "inner_step_s": seconds.get(f"{inner_name}_step", 0.0),
            "capture_s": seconds.get("capture", 0.0),
            "mls_fits": int(pair.coarse_solution.fits + pair.fine_solution.fits),
            "mls_fit_reuses": int(pair.coarse_solution.fit_reuses + pair.fine_solution.fit_reuses),
            "outer_particles": int(pair.coarse.particles.n),
            "inner_particles": int(pair.fine.particles.n),
            "fine_particle_fraction": pair.fine.particles.n / single.particles.n,
            "ratio": coupled_time / single_time})
    return {"d_outer": d_outer, "d_inner": d_inner, "simulated_time": duration, "repeats": repeats,
            **min(by_width, key=lambda c: c["slab_width"]),
            "single_fine_wall_time_s": single_time, "single_fine_wall_times_s": single_times,
            "single_fine_steps": single_steps,
            "single_fine_particles": int(single.particles.n),
            "by_slab_width": by_width}


def figure(out_dir: Path, runs: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for run in runs:
        s = run["samples"]
        label = f"{run['row']} ({run['d_outer']}/{run['d_inner']})"
        axes[0].plot(s[:, 0], s[:, 1], lw=1, label=label)
        axes[1].plot(s[:, 0], s[:, 2], lw=0.8, label=label)
    axes[0].axhline(1.0, color="k", lw=0.5)
    axes[0].set_ylabel("U / U0 (inner domain, mid-slab, y = d/2)")
    axes[1].set_ylabel("V / U0")
    axes[1].set_xlabel("t U0 / 2d")
    for ax in axes:
        ax.axvspan(*WINDOW, color="0.9", zorder=0)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out_dir / "inner_velocity.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/poiseuille_two_domains"))
    parser.add_argument("--rows", default="A,B,C,D", help="comma-separated Table II rows (default A,B,C,D)")
    parser.add_argument("--re", type=float, default=20.0)
    parser.add_argument("--t-end", type=float, default=20.0, help="end time in t U0 / 2d (default 20)")
    parser.add_argument("--sample-dt", type=float, default=0.02, help="probe spacing in t (default 0.02)")
    parser.add_argument("--cost-row", default=None, help="row whose configuration the cost ratio uses "
                        "(default: the finest row run)")
    parser.add_argument("--cost-time", type=float, default=0.5, help="simulated time of the cost runs")
    parser.add_argument("--cost-slab-widths", default=None,
                        help="slab widths (in d) the cost ratio is timed at; the narrowest is the "
                             "headline subcycling_cost_ratio (default 0.25,0.5,1.0, --quick 0.75,1.0; "
                             "Table II's is 1.0)")
    parser.add_argument("--cost-repeats", type=int, default=None,
                        help="rounds of the cost runs, the shortest time of each kept "
                             "(default 2, --quick 1; range 1 to 10)")
    parser.add_argument("--mls-order", type=int, default=MLS_ORDER, choices=(1, 2),
                        help=f"order of the MLS fit the ghosts take (default {MLS_ORDER})")
    parser.add_argument("--continuity", default=CONTINUITY_FORM, choices=("plain", "renormalised"),
                        help=f"continuity form of both domains (default {CONTINUITY_FORM})")
    parser.add_argument("--refit-shift", type=float, default=DEFAULT_REFIT_SHIFT,
                        help="ghosts moved less than this many donor h reuse the donor's MLS fit "
                             f"(0: a new fit every time; default {DEFAULT_REFIT_SHIFT}, range [0, 0.5])")
    parser.add_argument("--quick", action="store_true", help="outer 16, inner 32, t* <= 0.5")
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    rows = [r.strip().upper() for r in args.rows.split(",") if r.strip()]
    for row in rows:
        if row not in PAPER_TABLE_II:
            parser.error(f"--rows: {row!r} is not one of {sorted(PAPER_TABLE_II)}")
    configurations = {row: PAPER_TABLE_II[row][:2] for row in rows}
    widths = args.cost_slab_widths or ("0.75,1.0" if args.quick else "0.25,0.5,1.0")
    try:
        slab_widths = tuple(float(w) for w in widths.split(",") if w.strip())
    except ValueError:
        parser.error(f"--cost-slab-widths: {widths!r} is not a list of numbers")
    if not slab_widths or not all(0.0 < w < CHANNEL_LENGTH for w in slab_widths):
        parser.error(f"--cost-slab-widths: every width must be in (0, {CHANNEL_LENGTH:g})")
    if not 0.0 <= args.refit_shift <= 0.5:
        parser.error(f"--refit-shift: {args.refit_shift} must be in [0, 0.5]")
    repeats = args.cost_repeats if args.cost_repeats is not None else (1 if args.quick else 2)
    if not 1 <= repeats <= 10:
        parser.error(f"--cost-repeats: {repeats} must be in [1, 10]")
    if args.quick:
        configurations = {"quick": (16, 32)}
        args.t_end, args.cost_time = 0.5, 0.1
    finest = max(configurations, key=lambda r: configurations[r][1])
    cost_row = args.cost_row.upper() if args.cost_row else finest
    if cost_row not in configurations and cost_row not in PAPER_TABLE_II:
        parser.error(f"--cost-row: {cost_row!r} is not a row")
    cost_config = configurations.get(cost_row) or PAPER_TABLE_II[cost_row][:2]
    outer_params = make_poiseuille(cost_config[0], args.re, shifting=SHIFTING)[0].params
    problems = {w: slab_width_problem(outer_params, cost_config[0], w) for w in slab_widths}
    if args.cost_slab_widths and any(problems.values()):
        parser.error(f"--cost-slab-widths: {next(p for p in problems.values() if p)} (row {cost_row})")
    if any(problems.values()):
        # the default widths: the narrow ones do not fit a coarse outer domain
        slab_widths = tuple(w for w in slab_widths if not problems[w])
        print(f"cost row {cost_row}: slab widths {', '.join(f'{w:g}' for w in problems if problems[w])} "
              f"do not fit at d/dx = {cost_config[0]}; timing {', '.join(f'{w:g}' for w in slab_widths)}",
              file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)

    options = sweep_options(args, parser)
    print(f"{len(configurations)} rows on {sweep_description(options)}", file=sys.stderr)
    row_arguments = argparse.Namespace(re=args.re, t_end=args.t_end, sample_dt=args.sample_dt,
                                       mls_order=args.mls_order, continuity=args.continuity,
                                       refit_shift=args.refit_shift)
    runs = run_sweep(run_sweep_row, [(name, d_outer, d_inner, row_arguments)
                                     for name, (d_outer, d_inner) in configurations.items()],
                     **options)
    # the cost ratio is a timing: measured alone, after the rows
    cost = subcycling_cost(*cost_config, args.re, args.cost_time, args.mls_order, args.continuity,
                           slab_widths, repeats, args.refit_shift)

    results: dict = {"re": args.re, "mls_order": args.mls_order, "continuity_form": args.continuity,
                     "refit_shift": args.refit_shift,
                     "t_end_star": args.t_end, "probe": list(PROBE),
                     "subcycling_cost_ratio": cost["ratio"], "subcycling_cost": cost,
                     "subcycling_fine_particle_fraction": cost["fine_particle_fraction"],
                     "subcycling_cost_row": cost_row,
                     "subcycling_cost_ratio_table2_slab": next(
                         (c["ratio"] for c in cost["by_slab_width"] if c["slab_width"] == SLAB_WIDTH), None),
                     "subcycling_cost_ratio_by_slab_width": {
                         f"{c['slab_width']:g}": c["ratio"] for c in cost["by_slab_width"]},
                     "subcycling_fine_particle_fraction_by_slab_width": {
                         f"{c['slab_width']:g}": c["fine_particle_fraction"] for c in cost["by_slab_width"]}}
    table = []
    for run in runs:
        key = f"table2_{run['row']}"
        paper = PAPER_TABLE_II.get(run["row"])
        row = {"row": run["row"], "d/dx outer": run["d_outer"], "d/dx inner": run["d_inner"],
               "substeps": run["substeps"], "steps": run["steps"], "wall_time_s": run["wall_time_s"]}
        results[f"{key}_wall_time_s"] = run["wall_time_s"]
        if "mean_u" in run:
            results[f"{key}_mean_u"] = run["mean_u"]
            results[f"{key}_std_v"] = run["std_v"]
            row.update({"mean U/U0": run["mean_u"], "std V/U0": run["std_v"]})
            if paper:
                row.update({"paper mean U": paper[2], "paper std V": paper[3],
                            "|mean U - 1| <= paper": abs(run["mean_u"] - 1) <= abs(paper[2] - 1) + 1e-12,
                            "std V <= paper": run["std_v"] <= paper[3]})
        bands = run["bands"]["outer"] + run["bands"]["inner"]
        row["seeded"] = sum(b["seeded"] for b in bands)
        row["max lack after correction"] = max(b["max_relative_lack_after_correction"] for b in bands)
        results[f"{key}_bands"] = run["bands"]
        results[f"{key}_timers"] = run["timers"]
        results[f"{key}_particles"] = run["particles"]
        table.append(row)
        write_table(args.out, f"probe_{run['row']}",
                    [{"t_star": s[0], "u": s[1], "v": s[2]} for s in run["samples"]])
    write_table(args.out, "table2", table,
                title=f"Poiseuille Re={args.re:g} with an inner SPH domain, probe {PROBE}, "
                      f"t U0/2d in [{WINDOW[0]:g}, {WINDOW[1]:g}] (paper Table II)")
    write_table(args.out, "subcycling_cost",
                [{k: v for k, v in c.items() if k not in ("slab", "coupled_wall_times_s")}
                 for c in cost["by_slab_width"]],
                title=f"Sub-cycled pair vs one domain at the fine spacing "
                      f"({cost['single_fine_wall_time_s']:.1f} s), row {cost_row}, "
                      f"{args.cost_time:g} time units, by slab width, shortest of {repeats} rounds")
    figure(args.out, runs)
    write_results(args.out, results, " ".join(sys.argv))
    for row in table:
        print(row)
    for c in cost["by_slab_width"]:
        print({k: c[k] for k in ("slab_width", "fine_particle_fraction", "coupled_wall_time_s", "ratio")},
              f"single fine {cost['single_fine_wall_time_s']:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
