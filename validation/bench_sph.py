"""Throughput and memory of the delta-SPH right-hand side.

For N = 10k, 40k, 160k particles (a periodic Taylor-Green box, lattice perturbed by
0.1 dx, Wendland C2, h = 2 dx: about 50 neighbours) on the ``--threads`` counts (default 1
and 2, set with ``numba.set_num_threads``) it times full right-hand-side evaluations
(state equation, cell list, renormalisation pass, continuity + momentum pass) and full RK4
steps, and writes to ``--out`` (default ``out/bench_sph``):

* ``results.json`` with ``evals_per_s_<N>k_<T>threads`` (particles x RHS evaluations per
  second), ``pairs_per_s_<N>k_<T>threads`` (neighbour pairs i-j, j != i, within the kernel
  radius, per RHS evaluation, per second), ``steps_per_s_<N>k_<T>threads``, the mean
  neighbour count, and ``peak_rss_mb_1m``: peak resident memory of a fresh process that
  builds a one-million-particle model (state, work arrays, cell list) and takes one step;
* ``results.md`` / ``results.csv``: the table; ``throughput.png``: the figure.

Timings on a shared machine are noisy: each figure is the best of ``--repeats`` timed
blocks. ``--quick`` runs 10k particles only and a 100k memory probe.
"""
from __future__ import annotations

import os

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

MEMORY_PROBE = """
import os, resource, sys, json
from hybrid.cases.taylor_green import make_taylor_green
nx = int(sys.argv[1])
model = make_taylor_green(nx, 100.0, perturbation=0.1)
model.step(model.stable_dt())
peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"peak_rss_mb": peak_kb / 1024.0, "model_mb": model.memory_bytes() / 2**20,
                  "n": model.particles.n}))
"""


def _model(n_side: int):
    from hybrid.cases.taylor_green import make_taylor_green

    return make_taylor_green(n_side, 100.0, perturbation=0.1)


def mean_neighbours(model) -> float:
    """Mean number of neighbours j != i within the kernel radius."""
    from hybrid.sph.neighbours import CellList

    pa = model.particles
    cells = CellList.build(pa.x, pa.y, model.params.radius, model.params.box)
    sample = np.arange(0, pa.n, max(1, pa.n // 5000))
    offsets, _, _, _ = cells.neighbours_of_points(pa.x[sample], pa.y[sample])
    return float(np.mean(np.diff(offsets)) - 1.0)


def time_block(function, minimum_seconds: float) -> tuple[float, int]:
    """Seconds per call, timing whole blocks of at least ``minimum_seconds``."""
    calls = 0
    start = time.perf_counter()
    while True:
        function()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= minimum_seconds and calls >= 2:
            return elapsed / calls, calls


def benchmark(n_side: int, threads: int, repeats: int, seconds: float) -> dict:
    import numba

    numba.set_num_threads(threads)
    model = _model(n_side)
    model.evaluate_rhs(0.0)  # warm: cache loads, array allocation
    n = model.particles.n
    neighbours = mean_neighbours(model)
    rhs_times = [time_block(lambda: model.evaluate_rhs(0.0), seconds)[0] for _ in range(repeats)]
    dt = model.stable_dt()
    step_times = [time_block(lambda: model.step(dt), seconds)[0] for _ in range(repeats)]
    rhs = min(rhs_times)
    step = min(step_times)
    model.timers.reset()
    model.evaluate_rhs(0.0)
    return {
        "n": n,
        "threads": threads,
        "mean_neighbours": neighbours,
        "rhs_seconds": rhs,
        "evals_per_s": n / rhs,
        "pairs_per_s": n * neighbours / rhs,
        "step_seconds": step,
        "steps_per_s": 1.0 / step,
        "stage_share": {k: v for k, v in model.timers.seconds.items()},
    }


def memory_probe(n_side: int) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS=os.environ.get("NUMBA_NUM_THREADS", "2"))
    output = subprocess.run([sys.executable, "-c", MEMORY_PROBE, str(n_side)], check=True,
                            capture_output=True, text=True, env=env).stdout
    return json.loads(output.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench_sph"))
    parser.add_argument("--repeats", type=int, default=None,
                        help="timed blocks per figure (best kept; default 3, 1 with --quick)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="minimum length of a timed block (default 1.0, 0.2 with --quick)")
    parser.add_argument("--threads", default="1,2",
                        help="comma-separated thread counts (default 1,2; at most NUMBA_NUM_THREADS)")
    parser.add_argument("--quick", action="store_true", help="10k particles only, small memory probe")
    args = parser.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (1 if args.quick else 3)
    seconds = args.seconds if args.seconds is not None else (0.2 if args.quick else 1.0)
    if repeats < 1 or seconds <= 0:
        parser.error("--repeats must be >= 1 and --seconds > 0")
    import numba

    try:
        thread_counts = [int(t) for t in args.threads.split(",")]
    except ValueError:
        parser.error(f"--threads={args.threads!r} must be comma-separated integers")
    if not thread_counts or any(not 1 <= t <= numba.config.NUMBA_NUM_THREADS for t in thread_counts):
        parser.error(f"--threads={args.threads!r}: each count must be in 1..{numba.config.NUMBA_NUM_THREADS} "
                     "(NUMBA_NUM_THREADS)")
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = {10: 100} if args.quick else {10: 100, 40: 200, 160: 400}
    rows = []
    results: dict = {}
    for label, n_side in sizes.items():
        for threads in thread_counts:
            row = benchmark(n_side, threads, repeats, seconds)
            row["size"] = f"{label}k"
            rows.append(row)
            results[f"evals_per_s_{label}k_{threads}threads"] = row["evals_per_s"]
            results[f"pairs_per_s_{label}k_{threads}threads"] = row["pairs_per_s"]
            results[f"steps_per_s_{label}k_{threads}threads"] = row["steps_per_s"]
            print(f"{label}k {threads} threads: {row['evals_per_s']:.3g} evals/s, "
                  f"{row['pairs_per_s']:.3g} pairs/s, {row['steps_per_s']:.3g} steps/s", flush=True)
    probe_side = 316 if args.quick else 1000
    probe = memory_probe(probe_side)
    key = "peak_rss_mb_100k" if args.quick else "peak_rss_mb_1m"
    results[key] = probe["peak_rss_mb"]
    results[key.replace("peak_rss", "model")] = probe["model_mb"]
    results["mean_neighbours"] = rows[0]["mean_neighbours"]
    results["rows"] = rows
    results["note"] = "best of repeated timed blocks on a shared 2-core machine; noisy"
    print(f"memory probe n={probe['n']}: peak RSS {probe['peak_rss_mb']:.0f} MB "
          f"(model arrays {probe['model_mb']:.0f} MB)")
    (args.out / "results.json").write_text(json.dumps(results, indent=2))

    keys = ["size", "n", "threads", "mean_neighbours", "rhs_seconds", "evals_per_s",
            "pairs_per_s", "steps_per_s"]
    lines = ["# SPH right-hand-side throughput", "",
             f"Peak RSS, {probe['n']} particles: {probe['peak_rss_mb']:.0f} MB "
             f"(model arrays {probe['model_mb']:.0f} MB). Shared machine: timings are noisy.", "",
             "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        lines.append("| " + " | ".join(f"{row[k]:.4g}" if isinstance(row[k], float) else str(row[k])
                                       for k in keys) + " |")
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    with open(args.out / "results.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row[k] for k in keys})

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    for threads in thread_counts:
        sel = [row for row in rows if row["threads"] == threads]
        ax.plot([row["n"] for row in sel], [row["evals_per_s"] for row in sel], "o-",
                label=f"{threads} thread(s)")
    ax.set_xscale("log")
    ax.set_xlabel("particles")
    ax.set_ylabel("particle RHS evaluations per second")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "throughput.png", dpi=120)
    plt.close(fig)
    return results


if __name__ == "__main__":
    main()
