"""Standing wave at Re = 500: SPH near the surface coupled with the FV solver in the bulk,
against the same wave by pure SPH, both against the linearised viscous reference
(paper section VI-B, figs. 20-22).

For each resolution (SPH lambda/dx and FV cells per lambda refined together) the coupled run
and a pure-SPH run over the whole depth go to ``--t-end`` (default 10); the script reports
the relative L2 errors (in %) of E_k(t)/E_k(0) and of the enstrophy against the reference,
their observed orders, the wall times, and the time-to-accuracy comparison:

* ``fv_coupled_ke_error_finest``, ``fv_coupled_enstrophy_error_finest`` (in %),
  ``fv_coupled_ke_order``, ``fv_coupled_enstrophy_order``;
* ``sph_ke_error_<n>``, ``fv_coupled_ke_error_<n>``, ``..._wall_time_s_<n>`` (the time
  stepping, the solvers' cost) and ``..._sampling_time_s_<n>`` (the diagnostics at every
  output time, which a production run need not compute: the enstrophy's third-order fit
  costs about one SPH step per sample);
* ``coupled_vs_sph_time_ratio``: for the finest coupled run, its wall time over the wall
  time pure SPH needs for the same E_k error (log-log interpolation along the SPH runs'
  cost-accuracy front; extrapolated by its fitted power law past its most accurate run;
  :func:`sph_time_at_error`); where that extrapolates, ``coupled_vs_sph_time_ratio_bound``
  is the ratio to pure SPH's most accurate run, still less accurate than the coupled
  run: pure SPH needs at least that run's time, so this upper bound takes no model;
* ``fv_fraction``, ``exchange_fraction``: shares of the finest coupled run's wall time in
  the FV steps and in the exchange (FV field on the ghosts, SPH capture and MLS on the
  fringe);
* ``..._period_error_percent_<n>``, ``..._envelope_error_percent_<n>``: the phase and damping
  parts of each E_k error (:func:`~hybrid.solutions.standing_wave_errors.oscillation_errors`);
  ``histories.csv`` holds every history;
* ``long_run_periods``: wave periods the coarsest coupled run completes without blowing
  up when run for ``--long-periods`` periods (skipped with ``--long-periods 0``).

Why Wendland C4 with h/dx = 2.5 and lambda/dx = 100, 140, 200 by default (both runs
alike): under pressure the square lattice resists shear (``tests/sph/test_lattice_stiffness.py``),
which shortens the period of any SPH wave in deep water at every resolution. With C2 the
moduli's mean is 0.0063 at h/dx = 2 (period -0.5 %: the coupled error stops falling past
lambda/dx = 50, 3.3 % at 100) and 0.0021 at 2.5 (period -0.16 %: the error rises again
past 140, 1.04 % at 200); with C4 at 2.5 it is 0.0004, and the errors keep falling. C4 damps
the wave more at coarse spacings (coupled E_k error at 100: 1.37 % against C2's 0.71 %), so
the table starts at 100; its enstrophy is the closer at every resolution (12.4 % against
16.9 % at 100). ``--sph-kernel wendland_c2 --resolutions 50,70,100`` runs the C2 table,
``--sph-h-over-dx 2 --sph-kernel wendland_c2 --resolutions 25,50,100`` the package's
default smoothing length (its band fits the tank at 25, 2.5's does not).

    python validation/standing_wave_fv.py --out out/standing_wave_fv
    python validation/standing_wave_fv.py --quick --out out/standing_wave_fv_quick
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from hybrid.cases.standing_wave import SPH_FV_CFL, make_standing_wave
from hybrid.cases.standing_wave_fv import make_standing_wave_fv
from hybrid.solutions.standing_wave import StandingWaveReference
from hybrid.solutions.standing_wave_errors import oscillation_errors
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import TimeInterval, run_sampled
from hybrid.sph.kernels import KERNELS


def advance(model, times: np.ndarray, label: str) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Kinetic energy and enstrophy at the output times ``times[k] = k dt_out`` (steps
    landed on them), the wall time of the steps and that of the sampling (the diagnostics:
    the enstrophy's third-order velocity fit costs about one SPH step per sample)."""
    interval = float(times[1] - times[0])
    if times[0] != 0.0 or not np.array_equal(times, np.arange(times.size) * interval):
        raise ValueError(f"{label}: output times must be k * dt_out from 0, got {times[:3]}...")

    def energies(sim):
        diag = model.diagnostics()
        return {"kinetic_energy": diag["kinetic_energy"], "enstrophy": diag["enstrophy"]}

    run = run_sampled(model, float(times[-1]), energies, TimeInterval(interval), label=label)
    energy, enstrophy = run.samples["kinetic_energy"], run.samples["enstrophy"]
    if energy.size != times.size:
        raise RuntimeError(f"{label}: {energy.size} samples for {times.size} output times")
    return energy, enstrophy, run.step_seconds, run.sampling_seconds


def relative_l2(value: np.ndarray, reference: np.ndarray) -> float:
    return float(np.sqrt(np.sum((value - reference) ** 2) / np.sum(reference ** 2)))


def fitted_order(resolutions: list[int], errors: list[float]) -> float:
    if len(resolutions) < 2:
        return float("nan")
    return float(-np.polyfit(np.log(resolutions), np.log(errors), 1)[0])


def sph_time_at_error(errors: list[float], times: list[float], target: float) -> float:
    """Wall time pure SPH needs for a given E_k error.

    Only runs on the cost-accuracy front count (a run slower than another and not more
    accurate buys nothing: past lambda/dx ~ 140 the error rises again). On the front the
    time is interpolated log-log; a target below the front's best error is extrapolated by
    the power law fitted through the front (through its best run alone there is no slope,
    so then that run's time is a lower bound and is returned); a target the cheapest run
    already meets costs that run's time."""
    order = np.argsort(times)
    front_e, front_t = [], []
    for i in order:
        if not front_e or errors[i] < front_e[-1]:
            front_e.append(float(errors[i]))
            front_t.append(float(times[i]))
    log_e, log_t = np.log(front_e)[::-1], np.log(front_t)[::-1]  # rising error
    log_target = math.log(target)
    if log_target >= log_e[-1]:
        return front_t[0]
    if log_target >= log_e[0]:
        return float(np.exp(np.interp(log_target, log_e, log_t)))
    if len(front_e) < 2:
        return front_t[-1]
    slope, intercept = np.polyfit(log_e, log_t, 1)
    return float(np.exp(intercept + slope * log_target))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/standing_wave_fv"))
    parser.add_argument("--resolutions", default="100,140,200",
                        help="SPH lambda/dx values, comma-separated (default 100,140,200)")
    parser.add_argument("--cells-ratio", type=float, default=1.0,
                        help="FV cells per lambda over SPH lambda/dx (default 1)")
    parser.add_argument("--re", type=float, default=500.0, help="Re = lambda sqrt(g lambda) / nu")
    parser.add_argument("--t-end", type=float, default=10.0, help="end time in sqrt(lambda/g)")
    parser.add_argument("--dt-out", type=float, default=0.05, help="sampling interval")
    parser.add_argument("--long-periods", type=float, default=50.0,
                        help="wave periods of the long coarsest coupled run (0: skip)")
    parser.add_argument("--sph-h-over-dx", type=float, default=2.5,
                        help="SPH smoothing length over spacing, coupled and pure SPH alike (default 2.5)")
    parser.add_argument("--sph-kernel", default="wendland_c4", choices=sorted(KERNELS),
                        help="SPH kernel, coupled and pure SPH alike (default wendland_c4)")
    parser.add_argument("--sph-c0", type=float, default=None,
                        help="sound speed of the coupled run's SPH domain (default: 10 sqrt(g d) "
                             "of the depth d it holds; pure SPH's is 10 sqrt(g H) = 7.07)")
    parser.add_argument("--no-sph", action="store_true", help="skip the pure-SPH runs")
    parser.add_argument("--quick", action="store_true", help="resolutions 40,48 to t = 1.5")
    args = parser.parse_args(argv)
    if args.quick:
        args.resolutions, args.t_end, args.long_periods = "40,48", 1.5, 2.0
    resolutions = sorted(int(r) for r in args.resolutions.split(","))
    times = np.arange(0.0, args.t_end + 1e-9, args.dt_out)
    reference = StandingWaveReference(args.re)
    ref_energy = reference.normalised_kinetic_energy(times)
    ref_enstrophy = reference.enstrophy(times)

    rows, histories = [], {}
    results: dict = {"re": args.re, "t_end": args.t_end, "resolutions": resolutions,
                     "sph_h_over_dx": args.sph_h_over_dx, "sph_kernel": args.sph_kernel,
                     "sph_c0": args.sph_c0}
    finest_stages = None
    for n in resolutions:
        cells = max(8, int(round(args.cells_ratio * n)))
        runs = [("coupled", lambda n=n, cells=cells: make_standing_wave_fv(
            n, args.re, cells, sph_h_over_dx=args.sph_h_over_dx, sph_kernel=args.sph_kernel,
            sph_c0=args.sph_c0))]
        if not args.no_sph:
            # the same acoustic CFL and smoothing length as the coupled run's SPH domain
            runs.append(("sph", lambda n=n: make_standing_wave(
                n, args.re, cfl=SPH_FV_CFL, h_over_dx=args.sph_h_over_dx, kernel=args.sph_kernel).model))
        for label, build in runs:
            start = time.perf_counter()
            model = build()
            setup_time = time.perf_counter() - start
            energy, enstrophy, wall, sampling = advance(model, times, f"{label} {n}")
            ke_error = 100.0 * relative_l2(energy / energy[0], ref_energy)
            z_error = 100.0 * relative_l2(enstrophy, ref_enstrophy)
            histories[(label, n)] = (energy / energy[0], enstrophy)
            row = {"run": label, "lambda/dx": n, "fv_cells_per_lambda": cells if label == "coupled" else "",
                   "ke_error_percent": ke_error, "enstrophy_error_percent": z_error,
                   **oscillation_errors(times, energy / energy[0], ref_energy),
                   "wall_time_s": wall, "sampling_s": sampling, "setup_s": setup_time}
            if label == "coupled":
                stages = model.stage_seconds()
                row["sph_substeps"] = model.sph_substeps
                row["fv_steps"] = model.fv.step_count
                row["fv_fraction"] = stages["fv"] / wall
                row["exchange_fraction"] = stages["exchange"] / wall
                finest_stages = row
            rows.append(row)
            prefix = "fv_coupled" if label == "coupled" else "sph"
            results[f"{prefix}_ke_error_{n}"] = ke_error
            results[f"{prefix}_enstrophy_error_{n}"] = z_error
            results[f"{prefix}_wall_time_s_{n}"] = wall
            results[f"{prefix}_sampling_time_s_{n}"] = sampling
            for part in ("period_error_percent", "envelope_error_percent"):
                if part in row:
                    results[f"{prefix}_{part}_{n}"] = row[part]
            print(f"{label:8s} n={n:4d} E_k error {ke_error:.3f} %  enstrophy error {z_error:.2f} %  "
                  f"wall {wall:.1f} s (+ sampling {sampling:.1f} s)", file=sys.stderr)

    coupled = [r for r in rows if r["run"] == "coupled"]
    sph = [r for r in rows if r["run"] == "sph"]
    results["fv_coupled_ke_error_finest"] = coupled[-1]["ke_error_percent"]
    results["fv_coupled_enstrophy_error_finest"] = coupled[-1]["enstrophy_error_percent"]
    results["fv_coupled_ke_order"] = fitted_order(resolutions, [r["ke_error_percent"] for r in coupled])
    results["fv_coupled_enstrophy_order"] = fitted_order(resolutions, [r["enstrophy_error_percent"] for r in coupled])
    results["fv_fraction"] = finest_stages["fv_fraction"]
    results["exchange_fraction"] = finest_stages["exchange_fraction"]
    if len(sph) >= 2:
        results["sph_ke_order"] = fitted_order(resolutions, [r["ke_error_percent"] for r in sph])
        needed = sph_time_at_error([r["ke_error_percent"] for r in sph], [r["wall_time_s"] for r in sph],
                                   coupled[-1]["ke_error_percent"])
        results["coupled_vs_sph_time_ratio"] = coupled[-1]["wall_time_s"] / needed
        results["sph_wall_time_at_coupled_error_s"] = needed
        # past pure SPH's most accurate run the time above is a power law's; that run's own
        # time is a bound that takes no model: it is less accurate and already costs this
        best = min(sph, key=lambda r: r["ke_error_percent"])
        extrapolated = coupled[-1]["ke_error_percent"] < best["ke_error_percent"]
        results["coupled_vs_sph_time_ratio_extrapolated"] = bool(extrapolated)
        if extrapolated:
            results["coupled_vs_sph_time_ratio_bound"] = coupled[-1]["wall_time_s"] / best["wall_time_s"]

    if args.long_periods > 0:
        model = make_standing_wave_fv(resolutions[0], args.re, max(8, int(round(args.cells_ratio * resolutions[0]))),
                                      sph_h_over_dx=args.sph_h_over_dx, sph_kernel=args.sph_kernel,
                                      sph_c0=args.sph_c0)
        period = 2.0 * math.pi / model.setup.frequency
        target = args.long_periods * period
        start = time.perf_counter()
        # checked every 200 steps: a non-finite state or a speed ten times the wave's
        run = run_sampled(model, target, label="long run", check_interval=200,
                          bounds={"max_speed": (None, 10 * model.setup.max_speed)},
                          catch_unstable=True)
        if run.error is not None:
            print(f"long run stopped at t={model.time:.4g}: {run.error}", file=sys.stderr)
        reached = model.time
        results["long_run_periods"] = reached / period
        results["long_run_wall_time_s"] = time.perf_counter() - start

    out = args.out
    write_table(out, "convergence", rows, title=f"Standing wave Re={args.re:g}: SPH-FV and pure SPH")
    figures(out, times, reference, histories, rows)
    history_rows = [{"t": t, "reference_ke": ref_energy[i], "reference_enstrophy": ref_enstrophy[i],
                     **{f"{label}_{n}_{name}": values[k][i] for (label, n), values in sorted(histories.items())
                        for k, name in enumerate(("ke", "enstrophy"))}}
                    for i, t in enumerate(times)]
    write_table(out, "histories", history_rows, title="E_k / E_k(0) and enstrophy histories")
    write_results(out, results, " ".join(sys.argv))
    for key in ("fv_coupled_ke_error_finest", "fv_coupled_enstrophy_error_finest", "fv_coupled_ke_order",
                "coupled_vs_sph_time_ratio", "coupled_vs_sph_time_ratio_bound", "exchange_fraction",
                "long_run_periods"):
        if key in results:
            print(f"{key} = {results[key]:.4g}")
    return 0


def figures(out: Path, times, reference, histories, rows) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    axes[0].plot(times, reference.normalised_kinetic_energy(times), "k-", lw=1.5, label="reference")
    axes[1].plot(times, reference.enstrophy(times), "k-", lw=1.5, label="reference")
    for (label, n), (energy, enstrophy) in sorted(histories.items()):
        style = "-" if label == "coupled" else "--"
        axes[0].plot(times, energy, style, lw=0.9, label=f"{label} {n}")
        axes[1].plot(times, enstrophy, style, lw=0.9, label=f"{label} {n}")
    axes[0].set_ylabel("E_k / E_k(0)")
    axes[1].set_ylabel("enstrophy")
    axes[1].set_xlabel("t sqrt(g / lambda)")
    axes[0].legend(fontsize=8, ncol=3)
    fig.tight_layout()
    fig.savefig(out / "energy_enstrophy.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, marker in (("coupled", "o-"), ("sph", "s--")):
        sel = [r for r in rows if r["run"] == label]
        if sel:
            ax.loglog([r["ke_error_percent"] for r in sel], [r["wall_time_s"] for r in sel], marker,
                      label="SPH-FV" if label == "coupled" else "pure SPH")
            for r in sel:
                ax.annotate(str(r["lambda/dx"]), (r["ke_error_percent"], r["wall_time_s"]), fontsize=8)
    ax.set_xlabel("E_k error [%]")
    ax.set_ylabel("wall time [s]")
    ax.set_title("time to accuracy")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "time_to_accuracy.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
