"""Taylor-Green vortex on the periodic unit square with the delta-SPH core.

Runs the case at ``--nx`` particles per side and Reynolds number ``--re`` up to
``--t-end`` (U = 1, c0 = 10 U, lattice start, particle shifting on) and writes to
``--out`` (default ``out/taylor_green``):

* ``results.json``: ``max_speed_error`` (relative error of max |u| against
  U exp(-8 pi^2 t / Re) at t_end), ``l1_speed_error`` (mean | |u| - |u_exact| | / mean
  |u_exact| at t_end), ``decay_rate_error`` (relative error of the decay rate fitted to
  log(E_k) / 2 over the run), ``wall_time_s`` (stepping loop of the main run, numba cache
  warm), the resolution table and the studies;
* ``results.md`` / ``results.csv``: the tables;
* ``speed_history.png``, ``speed_error_map.png``, ``convergence.png``.

Tables: errors at three or more resolutions (``--resolutions``, default nx/2, nx, 2 nx) with
the observed orders; the CFL study (largest stable CFL); the shifting study (what shifting
and its coefficient do to the errors) and the error-budget study (start arrangement,
viscosity normalisation, Mach number). ``--no-studies`` skips the last three.
``--quick`` runs a small variant in seconds.

The main run is timed alone in this process; the other runs (resolutions and studies) are
independent: ``--workers N`` runs them on N local processes (default 2; 1: serially),
``--scheduler ADDRESS`` on a Dask cluster.
"""
from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import time
from pathlib import Path

import numpy as np

from hybrid.cases.taylor_green import make_taylor_green
from hybrid.simulation import run_sampled
from hybrid.sph.model import CFL_DEFAULT, CFL_MAX_STABLE
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

logger = logging.getLogger("validation.taylor_green")


def run_case(nx: int, re: float, t_end: float, **options) -> dict:
    """One run; returns the error measures, the histories and the final particle state.

    Max |u| and E_k are recorded every step; a run whose max |u| is not finite or exceeds
    10 U stops there and counts as unstable."""
    setup_start = time.perf_counter()
    model = make_taylor_green(nx, re, **options)
    setup_time = time.perf_counter() - setup_start
    exact = model.exact

    def speeds(sim):
        pa = model.particles
        speed = np.hypot(pa.u, pa.v)
        # the initial E_k from u^2 + v^2, later ones from |u|^2: the tables' rounding
        squared = pa.u ** 2 + pa.v ** 2 if sim.at_initial_state else speed ** 2
        values = {"max_speed": float(np.max(speed)),
                  "kinetic_energy": float(0.5 * np.sum(pa.m * squared))}
        if not np.isfinite(values["max_speed"]) or values["max_speed"] > 10 * exact.velocity_scale:
            sim.stop("unstable")
        return values

    start = time.perf_counter()
    run = run_sampled(model, t_end, speeds, label=f"taylor-green nx={nx}", catch_unstable=True)
    wall_time = time.perf_counter() - start
    finite = run.stable and run.stop_reason != "unstable"
    times = run.samples["time"].tolist()
    max_speed = run.samples["max_speed"].tolist()
    energy = run.samples["kinetic_energy"].tolist()
    pa = model.particles
    speed = np.hypot(pa.u, pa.v)
    speed_exact = exact.speed(pa.x, pa.y, model.time)
    amplitude = exact.amplitude(model.time)
    times_a = np.asarray(times)
    energy_a = np.asarray(energy)
    rate = exact.decay_rate
    if finite and len(times_a) > 2 and np.all(energy_a > 0):
        fitted = -0.5 * np.polyfit(times_a, np.log(energy_a), 1)[0]
        fitted_max = -np.polyfit(times_a, np.log(np.asarray(max_speed)), 1)[0]
    else:
        fitted = fitted_max = math.nan
    return {
        "nx": nx,
        "re": re,
        "t_end": float(model.time),
        "steps": model.step_count,
        "wall_time_s": wall_time,
        "setup_time_s": setup_time,
        "stable": bool(finite),
        "max_speed_error": float(abs(np.max(speed) - amplitude) / amplitude) if finite else math.inf,
        "signed_max_speed_error": float((np.max(speed) - amplitude) / amplitude) if finite else math.inf,
        "l1_speed_error": float(np.mean(np.abs(speed - speed_exact)) / np.mean(speed_exact)) if finite else math.inf,
        "decay_rate_error": float(abs(fitted - rate) / rate),
        "signed_decay_rate_error": float((fitted - rate) / rate),
        "decay_rate_error_from_max_speed": float(abs(fitted_max - rate) / rate),
        "kinetic_energy_ratio": float(energy_a[-1] / energy_a[0] / math.exp(-2 * rate * model.time)),
        "history": {"t": times, "max_speed": max_speed, "kinetic_energy": energy},
        "final": {"x": pa.x.copy(), "y": pa.y.copy(), "speed": speed, "speed_exact": speed_exact},
        "timers": model.timers.as_dict(),
        "parameters": model.parameters(),
    }


def observed_orders(resolutions: list[int], errors: list[float]) -> dict:
    """Pairwise orders and the least-squares order of err ~ nx^-order."""
    res = np.asarray(resolutions, float)
    err = np.asarray(errors, float)
    pairwise = [float(math.log(err[i] / err[i + 1]) / math.log(res[i + 1] / res[i]))
                if err[i] > 0 and err[i + 1] > 0 else math.nan for i in range(len(res) - 1)]
    fitted = float(-np.polyfit(np.log(res), np.log(err), 1)[0]) if np.all(err > 0) else math.nan
    return {"pairwise": pairwise, "fitted": fitted}


def _summary(result: dict, label: str, **extra) -> dict:
    row = {"case": label}
    row.update(extra)
    for key in ("nx", "steps", "max_speed_error", "signed_max_speed_error", "l1_speed_error",
                "decay_rate_error", "signed_decay_rate_error", "kinetic_energy_ratio",
                "wall_time_s", "stable"):
        row[key] = result[key]
    return row


def run_job(job: dict) -> dict:
    """One independent run of the resolution table or a study (a sweep case). A ``cfl``
    above CFL_MAX_STABLE lifts the model's acceptance limit for this run only, so that the
    CFL study shows what happens there."""
    options = dict(job.get("options", {}))
    cfl = options.get("cfl")
    if job.get("lift_cfl_limit") and cfl is not None:
        import hybrid.sph.parameters as sph_parameters

        accepted = sph_parameters.CFL_MAX_STABLE
        sph_parameters.CFL_MAX_STABLE = max(accepted, cfl)
        try:
            return run_case(job["nx"], job["re"], job["t_end"], **options)
        finally:
            sph_parameters.CFL_MAX_STABLE = accepted
    return run_case(job["nx"], job["re"], job["t_end"], **options)


def cfl_jobs(nx: int, re: float, t_end: float, cfls: list[float]) -> list[dict]:
    return [{"study": "cfl", "nx": nx, "re": re, "t_end": t_end, "options": {"cfl": cfl},
             "lift_cfl_limit": True, "label": f"cfl={cfl:g}", "extra": {"cfl": cfl}}
            for cfl in cfls]


def cfl_rows(jobs: list[dict], results: list[dict]) -> list[dict]:
    rows = []
    for job, result in zip(jobs, results):
        cfl = job["extra"]["cfl"]
        accurate = result["stable"] and result["l1_speed_error"] < 0.05
        rows.append(_summary(result, job["label"], cfl=cfl, accurate=bool(accurate)))
        logger.info("cfl %.2f: l1 %.4f stable %s", cfl, result["l1_speed_error"], result["stable"])
    return rows


def shifting_jobs(nx: int, re: float, t_end: float, coefficients: list[float]) -> list[dict]:
    jobs = [{"study": "shifting", "nx": nx, "re": re, "t_end": t_end,
             "options": {"shifting": False}, "label": "no shifting",
             "extra": {"shift_coefficient": 0.0}}]
    jobs += [{"study": "shifting", "nx": nx, "re": re, "t_end": t_end,
              "options": {"shift_coefficient": coefficient}, "label": f"shift C={coefficient:g}",
              "extra": {"shift_coefficient": coefficient}} for coefficient in coefficients]
    jobs.append({"study": "shifting", "nx": nx, "re": re, "t_end": t_end,
                 "options": {"shift_correction": False},
                 "label": "shift C=3, no grad f . dr correction",
                 "extra": {"shift_coefficient": 3.0}})
    return jobs


def budget_jobs(nx: int, re: float, t_end: float) -> list[dict]:
    """What limits the error: arrangement, viscous-moment normalisation, Mach number, delta."""
    variants = [
        ("default (lattice start)", {}),
        ("perturbed start (0.2 dx)", {"perturbation": 0.2}),
        ("viscosity normalised by tr(B)/2", {"viscosity_normalisation": True}),
        ("perturbed start + normalised viscosity", {"perturbation": 0.2, "viscosity_normalisation": True}),
        ("c0 = 20 U", {"mach_factor": 20.0}),
        ("perturbed start, c0 = 20 U", {"perturbation": 0.2, "mach_factor": 20.0}),
        ("delta = 0.2", {"delta": 0.2}),
        ("cfl = 1.45 (same scheme, other step sequence)", {"cfl": 1.45}),
    ]
    return [{"study": "budget", "nx": nx, "re": re, "t_end": t_end, "options": options,
             "label": label, "extra": {}} for label, options in variants]


def study_rows(jobs: list[dict], results: list[dict]) -> list[dict]:
    return [_summary(result, job["label"], **job["extra"]) for job, result in zip(jobs, results)]


def cfl_study(nx: int, re: float, t_end: float, cfls: list[float]) -> list[dict]:
    jobs = cfl_jobs(nx, re, t_end, cfls)
    return cfl_rows(jobs, [run_job(job) for job in jobs])


def shifting_study(nx: int, re: float, t_end: float, coefficients: list[float]) -> list[dict]:
    jobs = shifting_jobs(nx, re, t_end, coefficients)
    return study_rows(jobs, [run_job(job) for job in jobs])


def budget_study(nx: int, re: float, t_end: float) -> list[dict]:
    jobs = budget_jobs(nx, re, t_end)
    return study_rows(jobs, [run_job(job) for job in jobs])


def _write_table(path_md, path_csv, sections: dict[str, list[dict]], header: str) -> None:
    lines = [header, ""]
    with open(path_csv, "w", newline="") as handle:
        writer = None
        for title, rows in sections.items():
            if not rows:
                continue
            keys = list(rows[0].keys())
            lines += [f"## {title}", "", "| " + " | ".join(keys) + " |",
                      "|" + "---|" * len(keys)]
            for row in rows:
                lines.append("| " + " | ".join(_fmt(row[k]) for k in keys) + " |")
            lines.append("")
            for row in rows:
                flat = {"section": title, **row}
                if writer is None:
                    writer = csv.DictWriter(handle, fieldnames=["section"] + sorted(
                        {k for rs in sections.values() for r in rs for k in r}))
                    writer.writeheader()
                writer.writerow(flat)
    Path(path_md).write_text("\n".join(lines) + "\n")


def _fmt(value) -> str:
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return str(value)
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _figures(out: Path, main: dict, table: list[dict], resolutions: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    re = main["re"]
    fig, ax = plt.subplots(figsize=(6, 4))
    for result in resolutions:
        hist = result["history"]
        ax.plot(hist["t"], hist["max_speed"], label=f"SPH nx={result['nx']}")
    t = np.linspace(0, main["t_end"], 200)
    ax.plot(t, np.exp(-8 * math.pi ** 2 * t / re), "k--", label="exact U F(t)")
    ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel("max |u|")
    ax.set_title(f"Taylor-Green, Re = {re:g}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "speed_history.png", dpi=120)
    plt.close(fig)

    final = main["final"]
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    error = (final["speed"] - final["speed_exact"]) / np.max(final["speed_exact"])
    scale = max(np.max(np.abs(error)), 1e-12)
    sc = ax.scatter(final["x"], final["y"], c=error, s=4, cmap="RdBu_r", vmin=-scale, vmax=scale)
    fig.colorbar(sc, ax=ax, label="(|u| - |u_exact|) / max |u_exact|")
    ax.set_aspect("equal")
    ax.set_title(f"speed error at t = {main['t_end']:g}, nx = {main['nx']}")
    fig.tight_layout()
    fig.savefig(out / "speed_error_map.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    nxs = [row["nx"] for row in table]
    for key in ("decay_rate_error", "l1_speed_error", "max_speed_error"):
        ax.loglog(nxs, [row[key] for row in table], "o-", label=key)
    ax.set_xlabel("particles per side")
    ax.set_ylabel("error")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)
    plt.close(fig)


def _warm_up() -> None:
    """Load (or compile) every kernel on a tiny case so the timed run is cache-warm."""
    model = make_taylor_green(12, 100.0)
    model.step(model.stable_dt())


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--nx", type=int, default=50, help="particles per side (main run)")
    parser.add_argument("--re", type=float, default=100.0, help="Reynolds number U L / nu")
    parser.add_argument("--t-end", type=float, default=2.0, help="end time")
    parser.add_argument("--resolutions", type=str, default=None,
                        help="comma-separated nx for the table (default nx/2, nx, 2 nx)")
    parser.add_argument("--no-studies", action="store_true", help="skip the CFL, shifting and budget studies")
    parser.add_argument("--quick", action="store_true", help="small variant, a few seconds")
    parser.add_argument("--out", type=Path, default=Path("out/taylor_green"))
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    options = sweep_options(args, parser)
    if args.nx <= 0:
        parser.error(f"--nx={args.nx} must be > 0")
    if args.quick:
        args.nx = min(args.nx, 24)
        args.t_end = min(args.t_end, 0.3)
    if args.resolutions:
        resolutions = sorted({int(v) for v in args.resolutions.split(",")})
    elif args.quick:
        resolutions = [16, 24, 32]
    else:
        resolutions = sorted({max(8, args.nx // 2), args.nx, 2 * args.nx})
    args.out.mkdir(parents=True, exist_ok=True)

    _warm_up()
    logger.info("main run: nx=%d Re=%g t_end=%g", args.nx, args.re, args.t_end)
    main_run = run_case(args.nx, args.re, args.t_end)
    logger.info("max_speed_error %.5f l1_speed_error %.5f wall %.2f s", main_run["max_speed_error"],
                main_run["l1_speed_error"], main_run["wall_time_s"])
    resolution_jobs = [{"study": "resolution", "nx": nx, "re": args.re, "t_end": args.t_end}
                       for nx in resolutions if nx != args.nx]
    study_jobs: dict[str, list[dict]] = {}
    if not args.no_studies:
        study_nx = args.nx
        cfls = [1.0, CFL_DEFAULT, 2.0, CFL_MAX_STABLE, 2.8, 3.2]
        study_jobs = {"cfl": cfl_jobs(study_nx, args.re, args.t_end, cfls),
                      "shifting": shifting_jobs(study_nx, args.re, args.t_end,
                                                [1.0, 2.0, 3.0, 4.0, 6.0]),
                      "budget": budget_jobs(study_nx, args.re, args.t_end)}
    jobs = resolution_jobs + [job for group in study_jobs.values() for job in group]
    logger.info("%d further runs on %s", len(jobs), sweep_description(options))
    outcomes = iter(run_sweep(run_job, jobs, **options))
    runs = {args.nx: main_run} if args.nx in resolutions else {}
    for job in resolution_jobs:
        runs[job["nx"]] = next(outcomes)
    for nx in resolutions:
        logger.info("nx=%d decay-rate error %.5f l1 %.5f", nx, runs[nx]["decay_rate_error"],
                    runs[nx]["l1_speed_error"])
    table = [_summary(runs[nx], f"nx={nx}") for nx in resolutions]
    orders = {key: observed_orders(resolutions, [runs[nx][key] for nx in resolutions])
              for key in ("decay_rate_error", "l1_speed_error", "max_speed_error")}

    studies: dict[str, list[dict]] = {}
    if not args.no_studies:
        study_results = {name: [next(outcomes) for _ in group] for name, group in study_jobs.items()}
        studies["cfl"] = cfl_rows(study_jobs["cfl"], study_results["cfl"])
        studies["shifting"] = study_rows(study_jobs["shifting"], study_results["shifting"])
        studies["budget"] = study_rows(study_jobs["budget"], study_results["budget"])
        stable = [row["cfl"] for row in studies["cfl"] if row["accurate"]]
        largest = max(stable) if stable else math.nan
    else:
        largest = math.nan

    results = {
        "max_speed_error": main_run["max_speed_error"],
        "l1_speed_error": main_run["l1_speed_error"],
        "wall_time_s": main_run["wall_time_s"],
        "decay_rate_error": main_run["decay_rate_error"],
        "signed_max_speed_error": main_run["signed_max_speed_error"],
        "kinetic_energy_ratio": main_run["kinetic_energy_ratio"],
        "steps": main_run["steps"],
        "nx": args.nx,
        "re": args.re,
        "t_end": args.t_end,
        "largest_accurate_cfl_in_study": largest,
        "cfl_max_stable": CFL_MAX_STABLE,
        "resolution_table": table,
        "observed_orders": orders,
        "studies": studies,
        "timers": main_run["timers"],
        "parameters": main_run["parameters"],
        "threads": _threads(),
    }
    (args.out / "results.json").write_text(json.dumps(results, indent=2, default=_json_default))
    header = (f"# Taylor-Green vortex, Re = {args.re:g}, t_end = {args.t_end:g}\n\n"
              f"Main run nx = {args.nx}: max_speed_error = {main_run['max_speed_error']:.4g}, "
              f"l1_speed_error = {main_run['l1_speed_error']:.4g}, decay_rate_error = "
              f"{main_run['decay_rate_error']:.4g}, wall_time_s = {main_run['wall_time_s']:.3g} "
              f"({results['threads']} threads; timings on a shared machine are noisy).\n\n"
              f"Observed orders (fitted): decay rate {orders['decay_rate_error']['fitted']:.3g}, "
              f"L1 {orders['l1_speed_error']['fitted']:.3g}.")
    _write_table(args.out / "results.md", args.out / "results.csv",
                 {"resolutions": table, **{f"{k} study": v for k, v in studies.items()}}, header)
    _figures(args.out, main_run, table, [runs[nx] for nx in resolutions])
    logger.info("wrote %s", args.out)
    return results


def _threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(type(value))


if __name__ == "__main__":
    main()
