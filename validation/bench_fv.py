"""Speed of the finite-volume projection step: wall time per step and Poisson iterations.

For each block size n (periodic Taylor-Green vortex on n x n cells, and the lid-driven
cavity for walls) the layout is built, a few steps are taken to compile the kernels and
warm the Poisson start, then ``--steps`` steps are timed one by one. Writes
``results.json`` with

    step_ms_256                median wall time of one projection step, 256^2, periodic
    poisson_iterations_256     mean AMG-CG iterations per step (warm start, tol 1e-8)
    poisson_iterations_256_max largest count over the timed steps
    poisson_setups_per_step    hierarchies built during the timed steps (per step)
    setup_seconds_256          layout build (classification, operators, AMG hierarchy)

plus the same per size and case, stage shares, ``bench.md/csv`` and ``bench.png``. Timings
on a shared machine are noisy: the median is reported with the quartiles.

    python validation/bench_fv.py --out out/bench_fv
    python validation/bench_fv.py --quick
"""
from __future__ import annotations

import os

# numba and a multi-threaded BLAS compete for the same cores; BLAS work here is vector-sized
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.cases.cavity import cavity_layout
from hybrid.fv.solvers import PoissonSolver
from hybrid.output.tables import write_results, write_table

L = 2.0 * math.pi
PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}


def build(case: str, n: int, tol: float) -> tuple[FVLayout, float, float]:
    start = time.perf_counter()
    if case == "periodic":
        exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.01)
        layout = FVLayout([FVBlock("box", (0.0, 0.0), (L, L), (n, n), PERIODIC)], nu=0.01, poisson_tol=tol)
        layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                           pressure=lambda x, y: exact.pressure(x, y, 0.0))
        dt = 0.5 * L / n
    else:
        layout = cavity_layout(n, 1000.0, poisson_tol=tol)
        dt = 0.5 / n
    return layout, dt, time.perf_counter() - start


def bench(case: str, n: int, steps: int, warmup: int, tol: float) -> dict:
    layout, dt, setup = build(case, n, tol)
    for _ in range(warmup):
        layout.step(dt)
    layout.timers.reset()
    setups_before = PoissonSolver.setups_total
    times, iterations, helmholtz = [], [], []
    for _ in range(steps):
        start = time.perf_counter()
        layout.step(dt)
        times.append(1e3 * (time.perf_counter() - start))
        iterations.append(layout.last_stats["poisson_iterations"])
        helmholtz.append(layout.last_stats["helmholtz_iterations"])
    total = layout.timers.total()
    shares = {name: s / total for name, s in layout.timers.seconds.items()} if total > 0 else {}
    q1, median, q3 = np.percentile(times, [25, 50, 75])
    return {"case": case, "n": n, "steps": steps, "setup_seconds": setup, "step_ms": float(median),
            "step_ms_q1": float(q1), "step_ms_q3": float(q3),
            "poisson_iterations": float(np.mean(iterations)), "poisson_iterations_max": int(max(iterations)),
            "helmholtz_iterations": float(np.mean(helmholtz)),
            "poisson_setups_per_step": (PoissonSolver.setups_total - setups_before) / steps,
            **{f"share_{k}": v for k, v in sorted(shares.items())}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/bench_fv"))
    parser.add_argument("--quick", action="store_true", help="fewer sizes and steps")
    parser.add_argument("--sizes", type=int, nargs="+", default=None)
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--tol", type=float, default=1e-8, help="Poisson relative tolerance")
    args = parser.parse_args(argv)
    sizes = args.sizes or ([64, 256] if args.quick else [64, 128, 256, 512])
    steps = args.steps or (5 if args.quick else 30)
    rows = []
    for case in ("periodic", "cavity"):
        for n in sizes:
            row = bench(case, n, steps, args.warmup, args.tol)
            rows.append(row)
            print(f"{case} {n}^2: {row['step_ms']:.1f} ms/step (q1 {row['step_ms_q1']:.1f}, "
                  f"q3 {row['step_ms_q3']:.1f}), poisson {row['poisson_iterations']:.1f} it, "
                  f"setup {row['setup_seconds']:.2f} s", flush=True)
    results: dict = {"parameters": {"sizes": sizes, "steps": steps, "warmup": args.warmup, "tol": args.tol,
                                    "quick": args.quick}, "rows": rows}
    for row in rows:
        prefix = "" if row["case"] == "periodic" else "cavity_"
        n = row["n"]
        results[f"{prefix}step_ms_{n}"] = row["step_ms"]
        results[f"{prefix}poisson_iterations_{n}"] = row["poisson_iterations"]
        results[f"{prefix}poisson_iterations_{n}_max"] = row["poisson_iterations_max"]
        results[f"{prefix}setup_seconds_{n}"] = row["setup_seconds"]
    results["poisson_setups_per_step"] = max(r["poisson_setups_per_step"] for r in rows)
    out = args.out
    write_results(out, results, command=" ".join(sys.argv))
    write_table(out, "bench", rows, title="FV projection step: wall time (median of timed steps) and iterations")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for case, style in (("periodic", "o-"), ("cavity", "s-")):
        sel = [r for r in rows if r["case"] == case]
        cells = [r["n"] ** 2 for r in sel]
        ax.loglog(cells, [r["step_ms"] for r in sel], style, label=case)
    ax.axhline(150.0, color="k", ls=":", lw=0.8, label="150 ms")
    ax.set_xlabel("cells")
    ax.set_ylabel("ms per step (median)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "bench.png", dpi=120)
    for key in ("step_ms_256", "poisson_iterations_256", "poisson_setups_per_step"):
        if key in results:
            print(f"{key} = {results[key]}")
    print(f"-> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
