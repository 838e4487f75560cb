"""Sweep benchmark: four independent SPH Taylor-Green runs serially and on two local processes.

The same four cases (periodic SPH Taylor-Green, Re = 100, lattice displaced by 0.05 dx with
a different seed per case, ``--nx`` particles per side to ``--t-end``) run

1. serially in this process (``run_sweep(workers=1)``, numba with its default threads);
2. serially in this process with numba on one thread (what each worker process gets);
3. on two spawned local processes, one numba thread each (``run_sweep(workers=2)``; the
   time includes starting the processes and loading the cached kernels in them),

back to back in one run (the kernels are compiled or loaded from the cache first). Writes
``results.json`` with ``sweep_parallel_ratio`` (3 over 1, target < 0.6),
``sweep_serial_s`` (1), ``sweep_parallel_s`` (3), ``sweep_serial_one_thread_s`` (2),
``sweep_parallel_ratio_one_thread`` (3 over 2), ``sweep_results_identical`` (every
final particle position, velocity and density of 3 equal to 1 and 2, bit for bit),
``sweep_worker_startup_s`` (a sweep of two tiny cases on two processes: the fixed cost of
starting them) and ``load_average_1min`` (before and after each round: the load others put
on the same cores), plus
``bench_sweep.md/csv`` and ``bench_sweep.png``. Wall times on a shared 2-core machine: the
ratio depends on what else runs (two busy processes on two cores measured about 1.2x
slower each than alone); ``--repeats`` keeps the best of several rounds.

    python validation/bench_sweep.py --out out/bench_sweep          # ~10-20 s a case
    python validation/bench_sweep.py --quick --out out/bench_sweep_quick
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.output.tables import write_results, write_table
from hybrid.sweeps import run_sweep

CASE_COUNT = 4


def taylor_green_case(case: dict[str, Any]) -> dict[str, Any]:
    """One Taylor-Green run; the final state sorted by position (storage order is a cell
    sort) and the wall time inside the worker."""
    from hybrid.cases.taylor_green import make_taylor_green
    from hybrid.simulation import run_sampled

    start = time.perf_counter()
    model = make_taylor_green(case["nx"], case["re"], perturbation=0.05, seed=case["seed"])
    run_sampled(model, case["t_end"], label=f"seed {case['seed']}")
    pa = model.particles
    order = np.lexsort((pa.y, pa.x))
    return {"seed": case["seed"], "steps": model.step_count, "time": model.time,
            "x": pa.x[order].copy(), "y": pa.y[order].copy(), "u": pa.u[order].copy(),
            "v": pa.v[order].copy(), "rho": pa.rho[order].copy(),
            "case_wall_s": time.perf_counter() - start, "pid": os.getpid()}


def identical(first: list[dict], second: list[dict]) -> bool:
    if [r["seed"] for r in first] != [r["seed"] for r in second]:
        return False
    return all(a["steps"] == b["steps"] and a["time"] == b["time"]
               and all(np.array_equal(a[k], b[k]) for k in ("x", "y", "u", "v", "rho"))
               for a, b in zip(first, second))


def _timed(function, *args, **kwargs) -> tuple[float, Any]:
    start = time.perf_counter()
    value = function(*args, **kwargs)
    return time.perf_counter() - start, value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench_sweep"))
    parser.add_argument("--quick", action="store_true", help="about 2 s a case")
    parser.add_argument("--nx", type=int, default=None, help="particles per side (default 64; quick 32)")
    parser.add_argument("--t-end", type=float, default=None, help="end time (default 1.5; quick 1.5)")
    parser.add_argument("--repeats", type=int, default=1, help="rounds; the best time of each kind is kept")
    args = parser.parse_args(argv)
    nx = args.nx or (32 if args.quick else 64)
    t_end = args.t_end or 1.5
    if nx < 8 or t_end <= 0 or args.repeats < 1:
        parser.error(f"need --nx >= 8 (got {nx}), --t-end > 0 (got {t_end}), --repeats >= 1 "
                     f"(got {args.repeats})")
    import numba

    cases = [{"nx": nx, "re": 100.0, "t_end": t_end, "seed": seed} for seed in range(CASE_COUNT)]
    taylor_green_case({"nx": 12, "re": 100.0, "t_end": 0.01, "seed": 0})  # compile / load
    default_threads = numba.get_num_threads()
    times: dict[str, list[float]] = {"serial": [], "serial_one_thread": [], "parallel": []}
    same = True
    loads = [os.getloadavg()[0]]  # other users' work on the same cores shows here
    for _ in range(args.repeats):
        numba.set_num_threads(default_threads)
        seconds, serial = _timed(run_sweep, taylor_green_case, cases, workers=1)
        times["serial"].append(seconds)
        numba.set_num_threads(1)
        seconds, serial_one = _timed(run_sweep, taylor_green_case, cases, workers=1)
        times["serial_one_thread"].append(seconds)
        numba.set_num_threads(default_threads)
        seconds, parallel = _timed(run_sweep, taylor_green_case, cases, workers=2)
        times["parallel"].append(seconds)
        same = same and identical(serial, parallel) and identical(serial_one, parallel)
        loads.append(os.getloadavg()[0])
        print(f"serial {times['serial'][-1]:.2f} s ({default_threads} threads), serial one "
              f"thread {times['serial_one_thread'][-1]:.2f} s, 2 processes "
              f"{times['parallel'][-1]:.2f} s, identical {same}", flush=True)
    # what starting two workers costs: the same sweep machinery on two tiny cases
    tiny = [{"nx": 12, "re": 100.0, "t_end": 0.01, "seed": seed} for seed in range(2)]
    startup = min(_timed(run_sweep, taylor_green_case, tiny, workers=2)[0]
                  for _ in range(args.repeats))
    best = {key: min(values) for key, values in times.items()}
    results = {
        "sweep_parallel_ratio": best["parallel"] / best["serial"],
        "sweep_serial_s": best["serial"],
        "sweep_parallel_s": best["parallel"],
        "sweep_serial_one_thread_s": best["serial_one_thread"],
        "sweep_parallel_ratio_one_thread": best["parallel"] / best["serial_one_thread"],
        "sweep_results_identical": bool(same),
        "sweep_worker_startup_s": startup,
        "load_average_1min": loads,
        "serial_threads": default_threads,
        "cases": CASE_COUNT, "nx": nx, "t_end": t_end, "steps_per_case": serial[0]["steps"],
        "case_wall_s_serial": [r["case_wall_s"] for r in serial],
        "case_wall_s_parallel": [r["case_wall_s"] for r in parallel],
        "worker_pids": sorted({r["pid"] for r in parallel}),
        "all_times": times, "quick": args.quick,
        "note": "wall time on a shared 2-core machine; best of --repeats rounds; noisy",
    }
    out = args.out
    write_results(out, results, " ".join(sys.argv))
    rows = [{"run": "serial", "threads": default_threads, "processes": 1,
             "wall_s": best["serial"], "ratio_to_serial": 1.0},
            {"run": "serial, one thread", "threads": 1, "processes": 1,
             "wall_s": best["serial_one_thread"],
             "ratio_to_serial": best["serial_one_thread"] / best["serial"]},
            {"run": "2 local processes", "threads": 1, "processes": 2,
             "wall_s": best["parallel"], "ratio_to_serial": results["sweep_parallel_ratio"]}]
    write_table(out, "bench_sweep", rows,
                title=f"{CASE_COUNT} Taylor-Green cases, nx={nx}, t_end={t_end:g} "
                      f"({serial[0]['steps']} steps each); results identical: {same}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    ax.barh([r["run"] for r in rows], [r["wall_s"] for r in rows])
    ax.set_xlabel(f"wall time of {CASE_COUNT} cases [s]")
    fig.tight_layout()
    fig.savefig(out / "bench_sweep.png", dpi=120)
    plt.close(fig)
    print(f"sweep_parallel_ratio = {results['sweep_parallel_ratio']:.3f} (one-thread serial: "
          f"{results['sweep_parallel_ratio_one_thread']:.3f}); identical {same} -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
