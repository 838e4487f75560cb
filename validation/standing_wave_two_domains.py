"""Standing gravity wave with two coupled SPH domains, Re = 1500 (paper section VI-A,
Tables III and IV).

An upper domain (free surface) over (y_i, 0) and a lower domain (free-slip bottom) over
(-H, y_i), y_i = -0.25 moved to the nearest lattice line between rows (at lambda/dx = 50
that is -0.26, at 25 it is -0.269), each bounded by one periodic interface line whose band
(width max(0.1 lambda, R)) lies in the other domain and carries the other domain's field
(:class:`hybrid.coupling.sph_sph.CoupledSPH`; the finer domain sub-cycles). Table III runs
the bands without removal, seeding or packing (``manage_filling=False``), Table IV with
them. Error = relative L2 difference (in %) of E_k(t)/E_k(0) (fluid particles of both
domains) from the linearised Navier-Stokes reference over 0 <= t <= t_end (10):

    table3_<dom1>_<dom2>, table4_<dom1>_<dom2>        (dom1 = upper, dom2 = lower)
    single_<n>                                        (one SPH domain over the whole depth)
    table<3|4>_<dom1>_<dom2>_vs_single_<n>            (pair against the single domain at n:
                                                       the error the coupling itself adds)
    ..._period_error_percent, ..._envelope_error_percent   (phase and damping parts)
    ..._wall_time_s                                   (wall time of each run)
    period_error_sensitivity                          (E_k error, %, per % of period error,
                                                       from the reference alone: 12.6)
    table<3|4>_<dom1>_<dom2>_paper_period_budget_percent  (the paper's error over it: the
                                                       period error that alone uses it up)
    single_<n>_k_sigma_squared                        ((k sigma)^2, sigma the kernel's rms
                                                       radius, k = 2 pi / lambda)
    single_period_smoothing_coefficient, single_period_offset_percent
                                                      (period error % = coefficient (k sigma)^2
                                                       + offset, fitted over the single runs)

``--h-over-dx`` (default 2) sets h / dx in both domains: at 2 the particle lattice under
the hydrostatic pressure stiffens against shear and shortens the period by ~0.5 % at every
resolution (``tests/sph/test_lattice_stiffness.py``); 2.5 leaves a third of it (-0.16 %,
the lattice's diagonal shear modulus; validation/RESULTS.md has both tables).

Rows are ``--rows 25x25,50x50,100x100,200x200,100x200`` (dom1 x dom2); a row whose
resolutions do not share the interface line is refused. Timings are wall-clock on a shared
machine: compare them within one run only.

    python validation/standing_wave_two_domains.py --rows 25x25,50x50 --out out/sw2
    python validation/standing_wave_two_domains.py --quick --out out/sw2_quick
    python validation/standing_wave_two_domains.py --rows 25x25,50x50,100x100 --tables none \
        --kernel wendland_c4 --h-over-dx 2.5 --out out/sw2_singles   # single domains only
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # the reference's dense algebra vs numba threads
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from hybrid.cases.standing_wave import (  # noqa: E402
    fluid_kinetic_energy,
    make_standing_wave,
    make_standing_wave_pair,
)
from hybrid.solutions.standing_wave import standing_wave_history  # noqa: E402
from hybrid.solutions.standing_wave_errors import (  # noqa: E402
    oscillation_errors,
    period_error_sensitivity,
)
from hybrid.output.tables import write_results, write_table  # noqa: E402
from hybrid.simulation import run_sampled  # noqa: E402
from hybrid.sph.kernels import KERNELS, get_kernel  # noqa: E402

PAPER = {  # (dom1, dom2): (Table III, Table IV), errors in %
    (25, 25): (1.1, 1.2), (50, 50): (0.5, 0.5), (100, 100): (0.3, 0.4),
    (200, 200): (0.3, 0.3), (100, 200): (0.2, 0.3),
}
DEFAULT_ROWS = "25x25,50x50,100x100,200x200,100x200"


def relative_l2_percent(values: np.ndarray, reference: np.ndarray) -> float:
    return float(100.0 * np.sqrt(np.sum((values - reference) ** 2) / np.sum(reference ** 2)))


def parse_rows(text: str) -> list[tuple[int, int]]:
    rows = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        try:
            a, b = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise ValueError(f"--rows: {item!r} is not <dom1>x<dom2> (e.g. 100x200)") from None
        if a < 8 or b < 8:
            raise ValueError(f"--rows: {item!r}: resolutions must be >= 8")
        rows.append((a, b))
    if not rows:
        raise ValueError("--rows is empty")
    return rows


def _advance(model, energy, t_end: float, label: str, sample_dt: float) -> dict:
    """Step ``model`` to t_end, recording E_k every step; returns the history and timing."""
    run = run_sampled(model, t_end, lambda sim: {"kinetic_energy": energy()}, label=label)
    e0 = run.samples["kinetic_energy"][0]
    wall = run.simulation.wall_time
    times = run.samples["time"]
    values = run.samples["kinetic_energy"] / e0
    # a light history for the CSV (every sample_dt), the error uses every step
    keep = np.unique(np.searchsorted(times, np.arange(0.0, times[-1] + 1e-12, sample_dt)))
    return {"times": times, "energy": values, "wall_time_s": wall, "steps": model.step_count,
            "initial_energy": e0, "csv_index": keep[keep < times.size]}


def run_single(n: int, args) -> dict:
    domain = make_standing_wave(n, args.re, amplitude=args.amplitude, cfl=args.cfl,
                                h_over_dx=args.h_over_dx, kernel=args.kernel)
    result = _advance(domain.model, lambda: fluid_kinetic_energy(domain.model), args.t_end,
                      f"single {n}", args.sample_dt)
    result["particles"] = int(domain.model.particles.n)
    result["lambda_over_dx"] = n
    # the kernel's smoothing width against the wavelength (1): the smoothing's share of the
    # period error goes as (k sigma)^2
    sigma = get_kernel(args.kernel).rms_radius(domain.model.params.h)
    result["k_sigma_squared"] = (2.0 * np.pi * sigma) ** 2
    return result


def run_pair(n_upper: int, n_lower: int, manage_filling: bool, args) -> dict:
    pair = make_standing_wave_pair(n_upper, n_lower, args.re, args.interface_level,
                                   manage_filling=manage_filling, amplitude=args.amplitude,
                                   cfl=args.cfl, h_over_dx=args.h_over_dx, kernel=args.kernel)
    table = 4 if manage_filling else 3
    result = _advance(pair.coupled, pair.kinetic_energy, args.t_end,
                      f"table{table} {n_upper}x{n_lower}", args.sample_dt)
    coupled = pair.coupled
    result["interface_level"] = pair.interface_level
    # mean fine sub-steps per coarse step (the last step, trimmed to land on t_end, may need one)
    result["substeps"] = coupled.fine.step_count / max(coupled.coarse.step_count, 1)
    result["particles"] = {"upper": int(pair.upper.model.particles.n),
                           "lower": int(pair.lower.model.particles.n)}
    result["bands"] = {"upper": pair.upper.bands.summary(), "lower": pair.lower.bands.summary()}
    result["timers"] = coupled.all_timers().as_dict()
    seconds = coupled.all_timers().seconds
    coupling = sum(s for name, s in seconds.items()
                   if name == "capture" or name.endswith("interface_values")
                   or name.endswith("interface_bookkeeping") or name.endswith("packing"))
    result["coupling_fraction"] = coupling / result["wall_time_s"]
    return result


def figure(out_dir: Path, runs: dict, reference_times: np.ndarray, reference: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tables = [t for t in (3, 4) if any(k[0] == t for k in runs)] or ["single"]
    fig, axes = plt.subplots(len(tables), 1, figsize=(10, 4 * len(tables)), squeeze=False)
    for ax, table in zip(axes[:, 0], tables):
        ax.plot(reference_times, reference, "k-", lw=1.5, label="reference (linearised NS)")
        for key, run in runs.items():
            if key[0] == "single":
                if table == tables[0]:
                    ax.plot(run["times"], run["energy"], "--", lw=0.8, label=f"single {key[1]}")
            elif key[0] == table:
                ax.plot(run["times"], run["energy"], lw=0.9, label=f"{key[1]}x{key[2]}")
        ax.set_ylabel("E_k / E_k(0)")
        ax.set_title({3: "Table III (no seeding/packing)", 4: "Table IV (seeding/packing)"}
                     .get(table, "single domains"))
        ax.legend(fontsize=8, ncol=2)
    axes[-1, 0].set_xlabel("t sqrt(g / lambda)")
    fig.tight_layout()
    fig.savefig(out_dir / "kinetic_energy.png", dpi=120)
    plt.close(fig)


def period_fit_figure(out_dir: Path, singles: list[dict], coefficient: float, offset: float,
                      label: str) -> None:
    """Single-domain period errors against (k sigma)^2 with their straight-line fit."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.array([run["k_sigma_squared"] for run in singles])
    y = np.array([run["period_error_percent"] for run in singles])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(x, y, "o", label=label)
    line = np.linspace(0.0, x.max() * 1.05, 50)
    ax.plot(line, coefficient * line + offset, "-", lw=1,
            label=f"{coefficient:.1f} (k sigma)^2 {offset:+.3f} %")
    for run, xi, yi in zip(singles, x, y):
        ax.annotate(f"lambda/dx = {run['lambda_over_dx']}", (xi, yi), fontsize=7,
                    textcoords="offset points", xytext=(4, -10))
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("(k sigma)^2, sigma the kernel's rms radius")
    ax.set_ylabel("period error %")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_dir / "period_fit.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/standing_wave_two_domains"))
    parser.add_argument("--rows", default=DEFAULT_ROWS, help=f"dom1xdom2 list (default {DEFAULT_ROWS})")
    parser.add_argument("--tables", default="3,4",
                        help="which tables: 3 (no seeding), 4 (seeding), none (single domains only)")
    parser.add_argument("--no-single", action="store_true", help="skip the single-domain baselines")
    parser.add_argument("--re", type=float, default=1500.0)
    parser.add_argument("--amplitude", type=float, default=0.01, help="A / lambda (default 0.01)")
    parser.add_argument("--interface-level", type=float, default=-0.25)
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--cfl", type=float, default=1.5)
    parser.add_argument("--h-over-dx", type=float, default=2.0,
                        help="smoothing length over particle spacing (default 2.0; 2.5 removes the "
                             "lattice's pressure-induced shear stiffness, see the module docstring)")
    parser.add_argument("--kernel", default="wendland_c2", choices=sorted(KERNELS),
                        help="SPH kernel of every domain (default wendland_c2)")
    parser.add_argument("--sample-dt", type=float, default=0.02, help="history CSV spacing")
    parser.add_argument("--quick", action="store_true", help="lambda/dx = 16, t <= 1")
    args = parser.parse_args(argv)
    try:
        rows = parse_rows(args.rows)
        tables = [] if args.tables.strip().lower() == "none" else \
            sorted({int(t) for t in args.tables.split(",") if t.strip()})
    except ValueError as error:
        parser.error(str(error))
    if not set(tables) <= {3, 4}:
        parser.error(f"--tables={args.tables!r}: choose among 3 and 4, or none")
    if not tables and args.no_single:
        parser.error("--tables none with --no-single leaves nothing to run")
    if args.quick:
        rows, args.t_end = [(16, 16)], 1.0
    args.out.mkdir(parents=True, exist_ok=True)

    runs: dict = {}
    results: dict = {"re": args.re, "amplitude": args.amplitude, "t_end": args.t_end,
                     "h_over_dx": args.h_over_dx, "kernel": args.kernel, "rows": [f"{a}x{b}" for a, b in rows]}
    if not args.no_single:
        for n in sorted({n for row in rows for n in row}):
            runs[("single", n)] = run_single(n, args)
    for a, b in rows:
        for table in tables:
            runs[(table, a, b)] = run_pair(a, b, table == 4, args)

    def error_of(run):
        ref = standing_wave_history(args.re, run["times"], amplitude=args.amplitude).kinetic_energy_normalised
        run.update(oscillation_errors(run["times"], run["energy"], ref))
        return relative_l2_percent(run["energy"], ref)

    # what the paper's errors leave for the period: E_k/E_k(0) oscillates about 8 times by
    # t = 10, so a period error drifts its phase and dominates the error
    sensitivity = period_error_sensitivity(args.re, args.t_end, amplitude=args.amplitude)
    results["period_error_sensitivity"] = sensitivity
    for (a, b), paper in PAPER.items():
        if (a, b) in rows:  # the paper's figures only: written with or without the pair runs
            for table in (3, 4):
                results[f"table{table}_{a}_{b}_paper_period_budget_percent"] = paper[table - 3] / sensitivity

    table_rows = []
    for key, run in runs.items():
        run["error_percent"] = error_of(run)
        if key[0] == "single":
            name = f"single_{key[1]}"
        else:
            name = f"table{key[0]}_{key[1]}_{key[2]}"
        results[name] = run["error_percent"]
        results[f"{name}_wall_time_s"] = run["wall_time_s"]
        results[f"{name}_steps"] = run["steps"]
        for extra in ("period_error_percent", "envelope_error_percent"):
            if extra in run:
                results[f"{name}_{extra}"] = run[extra]
        if key[0] == "single":
            results[f"{name}_k_sigma_squared"] = run["k_sigma_squared"]
        else:
            results[f"{name}_bands"] = run["bands"]
            results[f"{name}_interface_level"] = run["interface_level"]
            results[f"{name}_coupling_fraction"] = run["coupling_fraction"]
            results[f"{name}_timers"] = run["timers"]
    singles = [run for key, run in runs.items() if key[0] == "single" and "period_error_percent" in run]
    if len(singles) >= 2:
        # period error = coefficient (k sigma)^2 + offset: the kernel's smoothing plus the
        # lattice's resolution-independent stiffness (tests/sph/test_lattice_stiffness.py)
        coefficient, offset = np.polyfit([run["k_sigma_squared"] for run in singles],
                                         [run["period_error_percent"] for run in singles], 1)
        results["single_period_smoothing_coefficient"] = float(coefficient)
        results["single_period_offset_percent"] = float(offset)
        period_fit_figure(args.out, singles, float(coefficient), float(offset),
                          f"{args.kernel}, h/dx = {args.h_over_dx:g}")
    for a, b in rows:
        row = {"dom1 (upper)": a, "dom2 (lower)": b}
        for table in tables:
            run = runs[(table, a, b)]
            row[f"error T{'III' if table == 3 else 'IV'} %"] = run["error_percent"]
            row[f"paper T{'III' if table == 3 else 'IV'} %"] = PAPER.get((a, b), (None, None))[table - 3]
            row[f"wall T{table} s"] = run["wall_time_s"]
            row[f"mean substeps T{table}"] = run["substeps"]
            bands = run["bands"]["upper"] + run["bands"]["lower"]
            row[f"seeded T{table}"] = sum(band["seeded"] for band in bands)
            row[f"crossings T{table}"] = sum(band["to_fluid"] + band["to_ghost"] for band in bands)
            for n in sorted({a, b}):
                if ("single", n) in runs:
                    single = runs[("single", n)]
                    # the coupling's own error: the pair against one domain at that spacing
                    difference = relative_l2_percent(np.interp(single["times"], run["times"], run["energy"]),
                                                     single["energy"])
                    row[f"T{table} vs single {n} %"] = difference
                    results[f"table{table}_{a}_{b}_vs_single_{n}"] = difference
            row[f"period err T{table} %"] = run.get("period_error_percent")
            row[f"envelope err T{table} %"] = run.get("envelope_error_percent")
        for n in sorted({a, b}):
            if ("single", n) in runs:
                single = runs[("single", n)]
                row[f"single {n} error %"] = single["error_percent"]
                row[f"single {n} period err %"] = single.get("period_error_percent")
                row[f"single {n} envelope err %"] = single.get("envelope_error_percent")
                row[f"single {n} wall s"] = single["wall_time_s"]
        table_rows.append(row)
    write_table(args.out, "tables_3_4", table_rows,
                title=f"Standing wave, two SPH domains, Re={args.re:g}, A={args.amplitude:g} lambda, "
                      f"0 <= t <= {args.t_end:g}: relative L2 error of E_k/E_k(0) (paper Tables III, IV)")
    for key, run in runs.items():
        label = f"single_{key[1]}" if key[0] == "single" else f"table{key[0]}_{key[1]}_{key[2]}"
        index = run["csv_index"]
        ref = standing_wave_history(args.re, run["times"][index], amplitude=args.amplitude)
        write_table(args.out, f"history_{label}",
                    [{"t": t, "E_k/E_k0": e, "reference": r}
                     for t, e, r in zip(run["times"][index], run["energy"][index],
                                        ref.kinetic_energy_normalised)])
    grid = np.linspace(0.0, args.t_end, 1001)
    reference = standing_wave_history(args.re, grid, amplitude=args.amplitude).kinetic_energy_normalised
    figure(args.out, runs, grid, reference)
    write_results(args.out, results, " ".join(sys.argv))
    for row in table_rows:
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
