"""Benchmark report: throughput, time to error, stage breakdown, memory and a roofline-style
estimate of the SPH pair kernel on this machine; writes ``validation/BENCHMARKS.md``.

Sections (each figure in BENCHMARKS.md with the command that produced it):

* **Throughput**: SPH neighbour pairs per second of the continuity + momentum pair loop
  (``rhs_pass``, the ``rhs`` stage, Taylor-Green lattice displaced by 0.1 dx), SPH
  particles x steps per second (full RK4 steps), FV cells x steps per second (periodic
  Taylor-Green block).
* **MLS exchange**: points per second of :func:`hybrid.coupling.mls.mls_interpolate_sorted`
  (first and second order, three fields) on a band of points inside a disordered donor
  lattice, h = 2 dx, the donors gathered in cell order once, as a coupled domain's ghosts
  sample a captured level.
* **Time to error**: SPH Taylor-Green (Re = 100, lattice displaced by 0.1 dx) at three
  resolutions: wall time of the run against the relative L2 velocity error at ``t_end``.
* **Stage breakdown**: the stage timers of one ``taylor-green`` and one ``standing-wave-fv``
  run built by :mod:`hybrid.cases.registry` (the table ``hybrid run`` prints).
* **Memory**: peak resident set size (``resource.getrusage``) of fresh processes that build
  and step each case once.
* **Roofline**: flops and bytes per pair interaction of ``rhs_pass`` counted from
  ``hybrid/sph/rhs_kernels.py`` (:data:`PAIR_COUNT`), this machine's floating-point rate
  (a compiled loop of independent multiply-adds on L1-resident lanes, with the package's
  compiler flags, one lane block per thread) and memory bandwidth (numpy copy and triad, and
  a compiled parallel triad, on arrays far larger than the caches); the limit
  ``min(peak_flops / flops_per_pair, bandwidth / bytes_per_pair)`` and the measured
  fraction of it.

``results.json`` keys: ``sph_pairs_per_s``, ``sph_pair_limit_per_s``,
``sph_kernel_fraction_of_limit``, ``flops_per_pair``, ``bytes_per_pair``, ``peak_gflops``,
``bandwidth_gb_s``, plus ``sph_particle_steps_per_s``, ``fv_cell_steps_per_s``,
``peak_scalar_gflops``, ``mls_points_per_s_order1``, ``mls_points_per_s_order2``,
``time_to_error``, ``stages``, ``memory``. Timings on a shared 2-core
machine are noisy: each rate is the best of ``--repeats`` timed blocks.

    python validation/benchmarks.py --out out/benchmarks          # writes validation/BENCHMARKS.md
    python validation/benchmarks.py --quick --out out/benchmarks_quick
"""
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hybrid.output.tables import write_results, write_table

ROOT = Path(__file__).resolve().parents[1]

# machine_kernels.py lives next to this script (it serves only this benchmark); the tests load
# this file by path, so its folder is not necessarily on sys.path yet.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine_kernels import LANES, multiply_add_lanes, multiply_add_scalar, parallel_triad  # noqa: E402

# ---- the pair count of rhs_pass -----------------------------------------------------------------
# Per candidate pair (every j of the cell stencil): dx = xi - xs[j] - sx, dy likewise (4),
# r2 = dx*dx + dy*dy (3), the compare; loads xs[j], ys[j] (16 B).
# Per interacting pair (r2 < R^2), Wendland C2, delta term and viscosity on, no wall:
#   q = sqrt(r2) * inv_h                                          2 (sqrt counted as 1)
#   F = norm * a^3, a = 1 - 0.5 q; fv = F * vol_j                  6
#   divergence += ((u_j - u_i) dx + (v_j - v_i) dy) fv             7
#   pressure = (p_i + p_j) fv; pressure_x/y += pressure dx/dy      6
#   delta: (2 (rho_j - rho_i) + (gx_i + gx_j) dx + (gy_i + gy_j) dy) fv; diffusion -= term   10
#   viscosity: pij = -((vu_j - vu_i) dx + (vv_j - vv_i) dy) / (r2 + floor)   8
#              viscous_x/y += pij fv dx/dy                         6
#   = 45 flops beyond the distance (7): 52 per interacting pair.
# Bytes loaded per interacting pair beyond xs, ys: vol, u, v, p, rho, grad_rho (2),
# visc_u, visc_v (8 B each: 72 B) and kind (1 B): 73 B; with xs, ys: 89 B.
PAIR_COUNT = {
    "distance_flops": 7,
    "distance_bytes": 16,
    "terms": {"kernel (q, F, fv)": 8, "continuity divergence": 7, "pressure gradient": 6,
              "delta diffusion": 10, "laminar viscosity": 14},
    "term_bytes": 73,
}


def pair_cost(candidates_per_pair: float) -> tuple[float, float]:
    """(flops, bytes) per interacting pair, the distance test of the non-interacting
    candidates of the cell stencil included."""
    flops = PAIR_COUNT["distance_flops"] * candidates_per_pair + sum(PAIR_COUNT["terms"].values())
    data = PAIR_COUNT["distance_bytes"] * candidates_per_pair + PAIR_COUNT["term_bytes"]
    return float(flops), float(data)


# ---- machine figures ----------------------------------------------------------------------------
def best_time(function: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def peak_flops(threads: int, repeats: int, quick: bool) -> dict[str, float]:
    """Multiply-add rates (the package compiles without contraction: 2 flops, 2 operations)."""
    import numba

    iterations = 20_000 if quick else 200_000
    out = np.zeros(threads)
    a, b = 0.999999, 1e-7
    multiply_add_lanes(10, threads, a, b, out)
    numba.set_num_threads(threads)
    seconds = best_time(lambda: multiply_add_lanes(iterations, threads, a, b, out), repeats)
    vector = 2.0 * LANES * iterations * threads / seconds
    scalar_iterations = 50 * iterations
    multiply_add_scalar(10, a, b)
    seconds = best_time(lambda: multiply_add_scalar(scalar_iterations, a, b), repeats)
    scalar = 2.0 * 8 * scalar_iterations / seconds
    return {"peak_gflops": vector / 1e9, "peak_scalar_gflops_one_thread": scalar / 1e9,
            "peak_scalar_gflops": scalar * threads / 1e9}


def bandwidth(threads: int, repeats: int, quick: bool) -> dict[str, float]:
    """Memory bandwidth in GB/s (bytes read + written, no write-allocate counted)."""
    import numba

    n = (1 << 23) if quick else (1 << 25)  # 64 MB / 256 MB per array
    a = np.zeros(n)
    b = np.ones(n)
    c = np.full(n, 2.0)
    copy = best_time(lambda: np.copyto(a, b), repeats)
    triad = best_time(lambda: np.add(b, np.multiply(c, 3.0, out=a), out=a), repeats)
    numba.set_num_threads(threads)
    parallel_triad(a[:16], b[:16], c[:16], 3.0)
    parallel = best_time(lambda: parallel_triad(a, b, c, 3.0), repeats)
    gb = 8.0 * n / 1e9
    figures = {"copy_numpy_gb_s": 2 * gb / copy, "triad_numpy_gb_s": 4 * gb / triad,
               "triad_parallel_gb_s": 3 * gb / parallel}
    figures["bandwidth_gb_s"] = max(figures.values())
    return figures


# ---- SPH and FV throughput -------------------------------------------------------------------------
def sph_throughput(n_side: int, repeats: int, evaluations: int) -> dict[str, float]:
    from hybrid.cases.taylor_green import make_taylor_green
    from hybrid.sph.neighbours import CellList

    model = make_taylor_green(n_side, 100.0, perturbation=0.1)
    model.evaluate_rhs(0.0)
    pa = model.particles
    params = model.params
    cells = CellList.build(pa.x, pa.y, params.radius, params.box)
    offsets, _, _, _ = cells.neighbours_of_points(pa.x, pa.y)
    pairs = float(np.sum(np.diff(offsets)) - pa.n)  # j != i within the radius
    candidates = _candidate_pairs(model)
    rhs_rates, eval_rates = [], []
    for _ in range(repeats):
        model.timers.reset()
        start = time.perf_counter()
        for _ in range(evaluations):
            model.evaluate_rhs(0.0)
        wall = time.perf_counter() - start
        rhs_rates.append(pairs * evaluations / model.timers.seconds["rhs"])
        eval_rates.append(pa.n * evaluations / wall)
    stages = {k: v / evaluations for k, v in model.timers.seconds.items()}
    dt = model.stable_dt()
    steps = max(2, evaluations // 4)
    step_seconds = best_time(lambda: [model.step(dt) for _ in range(steps)], repeats) / steps
    return {"n": int(pa.n), "pairs_per_evaluation": pairs,
            "mean_neighbours": pairs / pa.n, "candidates_per_pair": candidates / pairs,
            "sph_pairs_per_s": max(rhs_rates),
            "sph_particle_evaluations_per_s": max(eval_rates),
            "sph_particle_steps_per_s": pa.n / step_seconds,
            "seconds_per_evaluation_by_stage": stages}


def mls_throughput(n_side: int, n_points: int, repeats: int, calls: int) -> dict[str, float]:
    """Points per second of the MLS map from a disordered lattice (0.3 dx jitter) to points
    in a band across it, both orders, without and with the interpolant's gradient (what a
    reusable fit costs, :class:`hybrid.coupling.sph_domain.SPHDomainSolution`); also the donors
    per point."""
    from hybrid.coupling.mls import mls_interpolate_sorted, sorted_donors
    from hybrid.sph.kernels import WENDLAND_C2
    from hybrid.sph.neighbours import Box, CellList

    rng = np.random.default_rng(0)
    dx = 1.0 / n_side
    axis = (np.arange(n_side) + 0.5) * dx
    x, y = (a.ravel() for a in np.meshgrid(axis, axis))
    x = x + 0.3 * dx * rng.uniform(-1, 1, x.size)
    y = y + 0.3 * dx * rng.uniform(-1, 1, y.size)
    h = 2.0 * dx
    cells = CellList.build(x, y, 2.0 * h, Box())
    volume = np.full(x.size, dx * dx)
    values = np.vstack([x, y, x * y])
    px = rng.uniform(0.1, 0.9, n_points)
    py = rng.uniform(0.45, 0.55, n_points)
    offsets, _, _, _ = cells.neighbours_of_points(px, py)
    volume_sorted, values_sorted = sorted_donors(cells, volume, values)
    out: dict[str, float] = {"donors": int(x.size), "points": int(n_points),
                             "donors_per_point": float(np.mean(np.diff(offsets)))}
    for order in (1, 2):
        for with_gradient, suffix in ((False, ""), (True, "_with_gradient")):
            def fit(order=order, with_gradient=with_gradient):
                for _ in range(calls):
                    mls_interpolate_sorted(cells, px, py, volume_sorted, values_sorted, h, WENDLAND_C2,
                                           order=order, with_gradient=with_gradient)
            fit()
            out[f"mls_points_per_s_order{order}{suffix}"] = n_points * calls / best_time(fit, repeats)
    return out


def _candidate_pairs(model: Any) -> float:
    """Pairs the cell stencil visits (the distance test runs for each)."""
    cells = model._cells  # the model's own cell list, as rhs_pass sees it
    starts = np.asarray(cells.seg_start)
    ends = np.asarray(cells.seg_end)
    per_cell = np.sum(ends - starts, axis=1)
    cell_of = np.asarray(cells.cell_sorted)[: cells.n_sorted]
    return float(np.sum(per_cell[cell_of]))


def fv_throughput(n: int, repeats: int, steps: int) -> dict[str, float]:
    from hybrid.fv import FVBlock, FVLayout
    from hybrid.solutions.taylor_green import TaylorGreenSolution

    length = 2.0 * math.pi
    periodic = {side: "periodic" for side in ("left", "right", "bottom", "top")}
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (length, length), (n, n), periodic)], nu=0.05)
    dt = 0.5 * length / n
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))
    layout.step(dt)
    seconds = best_time(lambda: [layout.step(dt) for _ in range(steps)], repeats) / steps
    return {"cells": n * n, "fv_seconds_per_step": seconds, "fv_cell_steps_per_s": n * n / seconds}


# ---- time to error ---------------------------------------------------------------------------------
def time_to_error(resolutions: list[int], t_end: float) -> list[dict[str, float]]:
    from hybrid.cases.taylor_green import make_taylor_green
    from hybrid.simulation import run_sampled

    rows = []
    for nx in resolutions:
        model = make_taylor_green(nx, 100.0, perturbation=0.1, seed=1)
        model.step(model.stable_dt() * 1e-3)  # kernels loaded outside the timing
        model = make_taylor_green(nx, 100.0, perturbation=0.1, seed=1)
        wall = run_sampled(model, t_end, label=f"time to error nx={nx}").simulation.wall_time
        pa = model.particles
        exact = model.exact.sample(pa.x, pa.y, model.time)
        error = math.sqrt(float(np.sum((pa.u - exact.u) ** 2 + (pa.v - exact.v) ** 2))
                          / float(np.sum(exact.u ** 2 + exact.v ** 2)))
        rows.append({"nx": nx, "particles": int(pa.n), "steps": model.step_count,
                     "wall_s": wall, "velocity_l2_relative_error": error})
        print(f"time to error: nx={nx} error {error:.4g} in {wall:.2f} s", flush=True)
    return rows


# ---- stage breakdown ---------------------------------------------------------------------------------
def stage_breakdown(case: str, parameters: dict[str, Any], stop_time: float) -> dict[str, Any]:
    from hybrid.cases.registry import get_case
    from hybrid.simulation import Simulation
    from hybrid.timing import StageTimers

    spec = get_case(case)
    model = spec.build_model(parameters)
    parts = [model] + [getattr(model, name) for name in ("sph", "fv")
                       if getattr(model, name, None) is not None and getattr(model, name) is not model]
    for part in parts:  # set-up work (initial projections) is not part of the run
        part.timers.reset()
    sim = Simulation(model, stop_time=stop_time)
    start = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - start
    timers = StageTimers()
    timers.merge(sim.model_timers())
    for name, part in zip(("sph", "fv"), parts[1:]):
        if not any(stage.startswith(f"{name}.") for stage in timers.seconds):
            timers.merge(part.timers, prefix=f"{name}.")  # unless the runner merged them
    return {"case": case, "parameters": parameters, "stop_time": stop_time,
            "steps": sim.iteration, "wall_s": wall, "table": timers.table(wall),
            "stages": timers.as_dict()}


MEMORY_PROBE = """
import json, resource, sys
from hybrid.cases.registry import get_case
spec = get_case(sys.argv[1])
model = spec.build_model(json.loads(sys.argv[2]))
model.step(model.stable_dt())
peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
try:
    # ru_maxrss survives exec (it may be the parent's peak); VmHWM is this process's own
    with open("/proc/self/status") as status:
        peak_kb = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))
except (OSError, StopIteration):
    pass
print(json.dumps({"peak_rss_mb": peak_kb / 1024.0}))
"""


def memory(case: str, parameters: dict[str, Any]) -> dict[str, Any]:
    output = subprocess.run([sys.executable, "-c", MEMORY_PROBE, case, json.dumps(parameters)],
                            check=True, capture_output=True, text=True).stdout
    return {"case": case, "parameters": parameters,
            **json.loads(output.strip().splitlines()[-1])}


# ---- report ----------------------------------------------------------------------------------------
def _figures(out: Path, tte: list[dict[str, float]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog([r["wall_s"] for r in tte], [r["velocity_l2_relative_error"] for r in tte], "o-")
    for r in tte:
        ax.annotate(f"nx={r['nx']}", (r["wall_s"], r["velocity_l2_relative_error"]),
                    textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel("relative L2 velocity error")
    ax.set_title("SPH Taylor-Green, Re = 100: time to error")
    fig.tight_layout()
    fig.savefig(out / "time_to_error.png", dpi=120)
    plt.close(fig)


def _other_results(name: str) -> dict[str, Any] | None:
    path = ROOT / "out" / name / "results.json"
    if path.is_file():
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            return None
    return None


def _number(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, (int, float)) else str(value)


def markdown(results: dict[str, Any], command: str, figure_path: str) -> str:
    r = results
    sph = r["sph_throughput"]
    lines = [
        "# Benchmarks", "",
        f"Generated by `{command}` on {r['machine']} ({r['threads']} numba threads), "
        f"{time.strftime('%Y-%m-%d %H:%M')}, commit {r['commit']}. The machine is shared "
        "by several users: timings are noisy (best of repeated blocks) and will be "
        "re-measured.", "",
        "## Throughput", "",
        f"Command: `{command}` (section throughput).", "",
        "| quantity | value |", "|---|---|",
        f"| SPH pair loop (`rhs_pass`), pairs/s | {r['sph_pairs_per_s']:.4g} |",
        f"| SPH particle RHS evaluations/s (all stages) | {sph['sph_particle_evaluations_per_s']:.4g} |",
        f"| SPH particles x RK4 steps/s | {r['sph_particle_steps_per_s']:.4g} |",
        f"| FV cells x steps/s ({r['fv_throughput']['cells']} cells) | {r['fv_cell_steps_per_s']:.4g} |",
        f"| SPH particles / mean neighbours | {sph['n']} / {sph['mean_neighbours']:.1f} |",
        f"| MLS points/s, first order ({r['mls_throughput']['points']} points, "
        f"{r['mls_throughput']['donors_per_point']:.0f} donors each) | {r['mls_points_per_s_order1']:.4g} |",
        f"| MLS points/s, second order | {r['mls_points_per_s_order2']:.4g} |",
        f"| MLS points/s with the gradient (for reuse), first / second order | "
        f"{r['mls_throughput']['mls_points_per_s_order1_with_gradient']:.4g} / "
        f"{r['mls_throughput']['mls_points_per_s_order2_with_gradient']:.4g} |",
        "",
        "## Time to error", "",
        f"Command: `{command}` (section time to error). Figure: `{figure_path}`.", "",
        "| nx | particles | steps | wall s | L2 velocity error |", "|---|---|---|---|---|",
    ]
    lines += [f"| {t['nx']} | {t['particles']} | {t['steps']} | {t['wall_s']:.3g} | "
              f"{t['velocity_l2_relative_error']:.4g} |" for t in r["time_to_error"]]
    lines += ["", "## Stage breakdown", ""]
    for stage in r["stages"]:
        lines += [f"`{stage['case']}` {stage['parameters']}, to t = {stage['stop_time']:g} "
                  f"({stage['steps']} steps, {stage['wall_s']:.2f} s). Command: `{command}` "
                  f"(section stages; the same table as `hybrid run {stage['case']}` prints; "
                  "`sph.*` and `fv.*` stages run inside `sph` and `fv`).", "",
                  "```", stage["table"], "```", ""]
    lines += ["## Memory", "", f"Command: `{command}` (section memory): a fresh process "
              "builds the case and takes one step.", "",
              "| case | parameters | peak RSS MB |", "|---|---|---|"]
    lines += [f"| {m['case']} | {m['parameters']} | {m['peak_rss_mb']:.0f} |" for m in r["memory"]]
    flops_terms = ", ".join(f"{k} {v}" for k, v in PAIR_COUNT["terms"].items())
    lines += [
        "", "## Roofline estimate of the SPH pair kernel", "",
        f"Command: `{command}` (section roofline).", "",
        "Count per interacting pair of `rhs_pass` (`hybrid/sph/rhs_kernels.py`, Wendland C2, "
        f"delta term and viscosity on): distance {PAIR_COUNT['distance_flops']} flops and "
        f"{PAIR_COUNT['distance_bytes']} B per *candidate* pair of the cell stencil; terms: "
        f"{flops_terms} flops; {PAIR_COUNT['term_bytes']} B of neighbour data (vol, u, v, p, "
        "rho, grad rho, viscous u, v as doubles, kind as one byte). With "
        f"{sph['candidates_per_pair']:.2f} candidates per interacting pair: "
        f"**{r['flops_per_pair']:.0f} flops and {r['bytes_per_pair']:.0f} B per pair**.", "",
        "| quantity | value |", "|---|---|",
        f"| peak_gflops (vectorised multiply-add, {r['threads']} threads) | {r['peak_gflops']:.4g} |",
        f"| eight scalar multiply-add chains, GFLOP/s (one thread x {r['threads']}) | "
        f"{r['peak_scalar_gflops']:.4g} |",
        f"| bandwidth_gb_s (best of copy / triad) | {r['bandwidth_gb_s']:.4g} |",
        f"| flop limit, pairs/s | {r['flop_limit_per_s']:.4g} |",
        f"| bandwidth limit, pairs/s | {r['bandwidth_limit_per_s']:.4g} |",
        f"| sph_pair_limit_per_s | {r['sph_pair_limit_per_s']:.4g} |",
        f"| sph_pairs_per_s (measured) | {r['sph_pairs_per_s']:.4g} |",
        f"| **sph_kernel_fraction_of_limit** | **{r['sph_kernel_fraction_of_limit']:.3f}** |",
        f"| fraction of the scalar flop limit | {r['fraction_of_scalar_flop_limit']:.3f} |",
        "",
        "Why the kernel sits where it does: the bandwidth limit assumes every neighbour "
        "operand comes from main memory, but the particles are stored in cell order and each "
        "is a neighbour of about 50 others, so the operands come from L1/L2 and the memory "
        "bound is not the binding one. The package compiles without `fastmath` (the same "
        "decision on `r^2 < R^2` in every pass, reliable NaN checks): the neighbour loop's "
        "sums cannot be reordered, so the loop runs scalar, and the square root, the branch on "
        "the radius and the loads of the gathered neighbour fields set the rate. The scalar "
        "flop limit (last row) is the relevant roof for that code.", ""]
    others = [("bench_sweep", "Sweeps", ["sweep_parallel_ratio", "sweep_serial_s", "sweep_parallel_s",
                                         "sweep_results_identical"]),
              ("bench_speedup", "Speed-up against the start commit",
               ["speedup_vs_start", "start_wall_s", "current_wall_s", "start_kinetic_energy",
                "current_kinetic_energy"]),
              ("stability", "Stability stress matrix",
               ["stress_silent_failures", "stress_stable_count", "stress_refused_count",
                "stress_stopped_count", "stress_error_count"])]
    for name, title, keys in others:
        other = _other_results(name)
        if not other:
            continue
        command_other = other.get("_provenance", {}).get("command") or f"validation/{name}.py"
        lines += [f"## {title}", "", f"From `out/{name}/results.json`, produced by "
                  f"`.venv/bin/python {command_other}`"
                  f" at commit {other.get('_provenance', {}).get('commit')}.", "",
                  "| key | value |", "|---|---|"]
        lines += [f"| {k} | {other[k]:.4g} |" if isinstance(other.get(k), float) else
                  f"| {k} | {other.get(k)} |" for k in keys if k in other]
        lines.append("")
        if name == "stability" and other.get("stress_rows"):
            lines += ["| case | parameter | outcome | time reached | max drho/rho0 | energy drift "
                      "| message |", "|---|---|---|---|---|---|---|"]
            for row in other["stress_rows"]:
                cells = [row["case"], row["parameter"], row["outcome"],
                         _number(row["time_reached"]), _number(row["max_density_variation"]),
                         _number(row["energy_drift"]), str(row["message"])[:110]]
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/benchmarks"))
    parser.add_argument("--quick", action="store_true", help="small sizes, seconds")
    parser.add_argument("--repeats", type=int, default=3, help="timed blocks per rate (best kept)")
    parser.add_argument("--markdown", type=Path, default=None,
                        help="where to write the report (default validation/BENCHMARKS.md; "
                             "with --quick only DIR/BENCHMARKS.md)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats = {args.repeats} must be >= 1")
    import numba

    from hybrid.output.provenance import git_commit

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    threads = numba.get_num_threads()
    quick = args.quick
    repeats = 1 if quick else args.repeats

    mem = [memory("taylor-green", {"resolution": 100 if quick else 400}),
           memory("standing-wave-fv", {"resolution": 25 if quick else 100})]
    sph = sph_throughput(64 if quick else 160, repeats, 4 if quick else 10)
    numba.set_num_threads(threads)
    fv = fv_throughput(64 if quick else 256, repeats, 5 if quick else 20)
    mls = mls_throughput(64 if quick else 200, 800, repeats, 20 if quick else 200)
    print(f"MLS {mls['mls_points_per_s_order1']:.3g} / {mls['mls_points_per_s_order2']:.3g} "
          "points/s (order 1 / 2)", flush=True)
    print(f"SPH {sph['sph_pairs_per_s']:.3g} pairs/s, {sph['sph_particle_steps_per_s']:.3g} "
          f"particle steps/s; FV {fv['fv_cell_steps_per_s']:.3g} cell steps/s", flush=True)
    flops = peak_flops(threads, repeats, quick)
    memory_bandwidth = bandwidth(threads, repeats, quick)
    numba.set_num_threads(threads)
    print(f"peak {flops['peak_gflops']:.3g} GFLOP/s (scalar {flops['peak_scalar_gflops']:.3g}), "
          f"bandwidth {memory_bandwidth['bandwidth_gb_s']:.3g} GB/s", flush=True)
    tte = time_to_error([12, 16, 24] if quick else [24, 48, 96], 0.2 if quick else 1.0)
    stages = [stage_breakdown("taylor-green", {"resolution": 24 if quick else 64}, 0.1 if quick else 1.0),
              stage_breakdown("standing-wave-fv", {"resolution": 25}, 0.3 if quick else 2.5)]
    for stage in stages:
        print(stage["case"], "\n" + stage["table"], flush=True)

    flops_per_pair, bytes_per_pair = pair_cost(sph["candidates_per_pair"])
    flop_limit = flops["peak_gflops"] * 1e9 / flops_per_pair
    bandwidth_limit = memory_bandwidth["bandwidth_gb_s"] * 1e9 / bytes_per_pair
    limit = min(flop_limit, bandwidth_limit)
    results = {
        "sph_pairs_per_s": sph["sph_pairs_per_s"],
        "sph_pair_limit_per_s": limit,
        "sph_kernel_fraction_of_limit": sph["sph_pairs_per_s"] / limit,
        "flops_per_pair": flops_per_pair,
        "bytes_per_pair": bytes_per_pair,
        "peak_gflops": flops["peak_gflops"],
        "bandwidth_gb_s": memory_bandwidth["bandwidth_gb_s"],
        "peak_scalar_gflops": flops["peak_scalar_gflops"],
        "flop_limit_per_s": flop_limit,
        "bandwidth_limit_per_s": bandwidth_limit,
        "fraction_of_scalar_flop_limit":
            sph["sph_pairs_per_s"] / (flops["peak_scalar_gflops"] * 1e9 / flops_per_pair),
        "sph_particle_steps_per_s": sph["sph_particle_steps_per_s"],
        "fv_cell_steps_per_s": fv["fv_cell_steps_per_s"],
        "mls_points_per_s_order1": mls["mls_points_per_s_order1"],
        "mls_points_per_s_order2": mls["mls_points_per_s_order2"],
        "mls_throughput": mls,
        "sph_throughput": sph, "fv_throughput": fv, "flops": flops,
        "memory_bandwidth": memory_bandwidth, "pair_count": PAIR_COUNT,
        "time_to_error": tte, "stages": stages, "memory": mem,
        "threads": threads, "quick": quick, "commit": git_commit(),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "note": "shared 2-core machine: noisy timings, best of repeated blocks",
    }
    command = "python validation/benchmarks.py " + " ".join(argv if argv is not None else sys.argv[1:])
    write_results(out, results, command)
    write_table(out, "time_to_error", tte, title="SPH Taylor-Green, Re = 100: time to error")
    _figures(out, tte)
    figure_path = str(out / "time_to_error.png")
    report = markdown(results, command.strip(), figure_path)
    (out / "BENCHMARKS.md").write_text(report)
    target = args.markdown if args.markdown is not None else \
        (None if quick else ROOT / "validation" / "BENCHMARKS.md")
    if target is not None:
        target.write_text(report)
    print(f"sph_pairs_per_s {results['sph_pairs_per_s']:.4g}, limit {limit:.4g}, fraction "
          f"{results['sph_kernel_fraction_of_limit']:.3f} ({flops_per_pair:.0f} flops, "
          f"{bytes_per_pair:.0f} B per pair) -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
