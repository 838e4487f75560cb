"""Chimera layout against single blocks on the periodic Taylor-Green vortex.

A coarse periodic background block of n x n cells on [0, 2 pi]^2 plus an overlapping inner
block at half its spacing (off the symmetry lines of the vortex) is compared with a single
coarse block (n^2) and a single fine block ((2n)^2), all with the same dt, at several n.
Writes ``results.json`` with

    chimera_order             fitted order of the composite velocity error (rms over the
                              solved faces of both blocks), default (biquadratic) donors
    chimera_order_max         the same in the max norm
    chimera_order_p           fitted order of the absolute pressure error (max norm, no
                              mean removed: levels matched between blocks)
    chimera_order_bilinear    the composite order with bilinear donor stencils
    chimera_mass_imbalance    largest |net flux| / sum |flux| through a block's boundary
                              after the fringe-flux correction, over every step and run
    chimera_mass_imbalance_before_correction   the same before the correction
    chimera_vs_fine_over_coarse_error  per n: rms of (chimera - single fine block) on the
                              inner block over the rms error of the single coarse block

and ``convergence.md/csv``, ``convergence.png``, ``error_map.png``.

    python validation/fv_chimera.py --out out/fv_chimera
    python validation/fv_chimera.py --quick

The grids are independent: ``--workers N`` runs them on N local processes (default 2; 1:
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
from hybrid.fv.analysis import fitted_order, pressure_errors, velocity_errors
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import run_sampled
from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_description, sweep_options

L = 2.0 * math.pi
PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}
INNER_ORIGIN = (L * 9 / 32, L * 11 / 32)
INNER_SIZE = (L * 12 / 32, L * 12 / 32)


def inner_block(n: int) -> FVBlock:
    cells = (n * 3) // 4  # half the background spacing
    return FVBlock("inner", INNER_ORIGIN, INNER_SIZE, (cells, cells))


def make_layout(kind: str, n: int, nu: float, interpolation: str, schwarz_tol: float) -> FVLayout:
    if kind == "chimera":
        blocks = [FVBlock("background", (0.0, 0.0), (L, L), (n, n), PERIODIC), inner_block(n)]
    elif kind == "coarse":
        blocks = [FVBlock("background", (0.0, 0.0), (L, L), (n, n), PERIODIC)]
    else:
        blocks = [FVBlock("fine", (0.0, 0.0), (L, L), (2 * n, 2 * n), PERIODIC)]
    return FVLayout(blocks, nu=nu, poisson_tol=1e-11, schwarz_tol=schwarz_tol, interpolation=interpolation)


def run(layout: FVLayout, exact: TaylorGreenSolution, t_end: float, steps: int) -> dict:
    dt = t_end / steps
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))

    def step_stats(sim):
        stats = layout.last_stats
        before = max((rt.flux_before / rt.flux_scale if rt.flux_scale > 0 else 0.0)
                     for rt in (layout.runtime(k) for k in range(len(layout.blocks))))
        return {"imbalance": stats["flux_relative_after_correction"], "before": before,
                "schwarz": stats["schwarz_iterations"]}

    # a convergence study prescribes its steps: exactly `steps` of dt
    run = run_sampled(layout, math.inf, step_stats, initial=False, fixed_dt=dt,
                      stop_iteration=steps, label=f"chimera {len(layout.blocks)} blocks")
    samples = run.samples
    schwarz = samples["schwarz"]
    return {"seconds": run.simulation.wall_time,
            "imbalance": max(0.0, float(np.max(samples["imbalance"]))),
            "imbalance_before": max(0.0, float(np.max(samples["before"]))),
            "schwarz_mean": float(np.mean(schwarz)), "schwarz_max": int(max(schwarz))}


def inner_difference(chimera: FVLayout, fine: FVLayout) -> float:
    """rms of chimera - single fine block over the inner block's solved faces."""
    rt = chimera.runtime("inner")
    diffs = []
    for comp, arr in (("u", rt.u), ("v", rt.v)):
        fs = rt.topo.faces[comp]
        x = fs.x.ravel()[fs.unknown_flat]
        y = fs.y.ravel()[fs.unknown_flat]
        ref = getattr(fine.sample(x, y, fine.time), comp)
        diffs.append(arr.ravel()[fs.unknown_flat] - ref)
    d = np.concatenate(diffs)
    return float(np.sqrt(np.mean(d**2)))


def run_grid(case: dict) -> dict:
    """Chimera (two donor stencils), single coarse and single fine layouts at one n (a
    sweep case); the row, the imbalances and, if asked, the u-error maps of the chimera."""
    n, t_end = case["n"], case["t_end"]
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=case["nu"])
    h = L / n
    steps = int(math.ceil(t_end / (case["cfl"] * 0.5 * h)))
    row = {"n": n, "h": h, "dt": t_end / steps, "steps": steps}
    layouts = {}
    imbalance = imbalance_before = 0.0
    log = []
    for label, kind, interp in (("chimera", "chimera", "biquadratic"),
                                ("chimera_bilinear", "chimera", "bilinear"),
                                ("coarse", "coarse", "biquadratic"), ("fine", "fine", "biquadratic")):
        layout = make_layout(kind, n, case["nu"], interp, case["schwarz_tol"])
        info = run(layout, exact, t_end, steps)
        err = velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end))
        dt = t_end / steps
        row[f"{label}_p_max"] = pressure_errors(
            layout, lambda x, y: exact.pressure(x, y, t_end - 0.5 * dt), remove_mean=False).max
        row[f"{label}_rms"] = err.rms
        row[f"{label}_max"] = err.max
        row[f"{label}_seconds"] = info["seconds"]
        if kind == "chimera":
            for k, name in enumerate(("background", "inner")):
                row[f"{label}_{name}_rms"] = velocity_errors(
                    layout, lambda x, y: exact.velocity(x, y, t_end), blocks=[k]).rms
            row[f"{label}_schwarz_mean"] = info["schwarz_mean"]
            row[f"{label}_schwarz_max"] = info["schwarz_max"]
            row[f"{label}_imbalance"] = info["imbalance"]
            imbalance = max(imbalance, info["imbalance"])
            imbalance_before = max(imbalance_before, info["imbalance_before"])
        layouts[label] = layout
        log.append(f"n={n} {label}: rms {err.rms:.3e} max {err.max:.3e} ({info['seconds']:.1f} s)")
    row["chimera_minus_fine_rms"] = inner_difference(layouts["chimera"], layouts["fine"])
    row["chimera_bilinear_minus_fine_rms"] = inner_difference(layouts["chimera_bilinear"], layouts["fine"])
    row["chimera_vs_fine_over_coarse_error"] = row["chimera_minus_fine_rms"] / row["coarse_rms"]
    error_maps = []
    if case["keep_error_map"]:
        chimera = layouts["chimera"]
        for k in range(2):
            rt = chimera.runtime(k)
            blk = rt.block
            xu, yu = blk.mesh("u")
            err = rt.u - exact.velocity(xu, yu, t_end)[0]
            err[rt.topo.faces["u"].kind != 1] = np.nan
            block_map = {"name": blk.name, "nx": blk.nx, "ny": blk.ny, "x": xu, "y": yu,
                         "error": err}
            if k == 0:
                inner = chimera.blocks[1]
                block_map.update(inner_origin=tuple(inner.origin), inner_size=tuple(inner.size))
            error_maps.append(block_map)
    return {"row": row, "imbalance": imbalance, "imbalance_before": imbalance_before,
            "error_maps": error_maps, "log": log}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/fv_chimera"))
    parser.add_argument("--quick", action="store_true", help="small grids, runs in seconds")
    parser.add_argument("--grids", type=int, nargs="+", default=None, help="background cells per side")
    parser.add_argument("--nu", type=float, default=0.05)
    parser.add_argument("--t-end", type=float, default=1.0)
    parser.add_argument("--cfl", type=float, default=0.4, help="CFL on the inner (fine) spacing")
    parser.add_argument("--schwarz-tol", type=float, default=1e-7)
    add_sweep_arguments(parser)
    args = parser.parse_args(argv)
    grids = args.grids or ([16, 32, 64] if args.quick else [32, 64, 128])
    if any(n % 16 for n in grids):
        parser.error("--grids must be multiples of 16 (the inner block then sits on faces of the fine grid)")
    t_end = args.t_end

    cases = [{"n": n, "nu": args.nu, "t_end": t_end, "cfl": args.cfl,
              "schwarz_tol": args.schwarz_tol, "keep_error_map": n == grids[-1]} for n in grids]
    options = sweep_options(args, parser)
    print(f"{len(cases)} grids on {sweep_description(options)}", flush=True)
    outcomes = run_sweep(run_grid, cases, **options)
    rows = [o["row"] for o in outcomes]
    imbalance = max(o["imbalance"] for o in outcomes)
    imbalance_before = max(o["imbalance_before"] for o in outcomes)
    error_maps = outcomes[-1]["error_maps"]
    for o in outcomes:
        for line in o["log"]:
            print(line, flush=True)

    h = [r["h"] for r in rows]
    results = {
        "chimera_order": fitted_order(h, [r["chimera_rms"] for r in rows]),
        "chimera_order_max": fitted_order(h, [r["chimera_max"] for r in rows]),
        "chimera_order_p": fitted_order(h, [r["chimera_p_max"] for r in rows]),
        "chimera_order_bilinear": fitted_order(h, [r["chimera_bilinear_rms"] for r in rows]),
        "chimera_order_bilinear_max": fitted_order(h, [r["chimera_bilinear_max"] for r in rows]),
        "coarse_order": fitted_order(h, [r["coarse_rms"] for r in rows]),
        "fine_order": fitted_order(h, [r["fine_rms"] for r in rows]),
        "chimera_mass_imbalance": imbalance,
        "chimera_mass_imbalance_before_correction": imbalance_before,
        "chimera_vs_fine_over_coarse_error": [r["chimera_vs_fine_over_coarse_error"] for r in rows],
        "parameters": {"grids": grids, "nu": args.nu, "t_end": t_end, "cfl_fine": args.cfl,
                       "schwarz_tol": args.schwarz_tol, "inner_origin": list(INNER_ORIGIN),
                       "inner_size": list(INNER_SIZE), "quick": args.quick},
        "rows": rows,
    }
    out = args.out
    write_results(out, results, command=" ".join(sys.argv))
    write_table(out, "convergence", rows, title="Chimera (background n^2 + inner block at h/2) vs single blocks")

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, style in (("chimera", "o-"), ("chimera_bilinear", "^--"), ("coarse", "s-"), ("fine", "d-")):
        ax.loglog(h, [r[f"{label}_rms"] for r in rows], style, label=label.replace("_", " "))
    ax.loglog(h, [r["chimera_minus_fine_rms"] for r in rows], "x:", label="chimera - fine (inner block)")
    ax.loglog(h, [rows[0]["coarse_rms"] * (x / h[0]) ** 2 for x in h], "k--", lw=0.8, label="slope 2")
    ax.set_xlabel("background spacing h")
    ax.set_ylabel("rms velocity error at t_end")
    ax.set_title(f"chimera order {results['chimera_order']:.2f} (bilinear {results['chimera_order_bilinear']:.2f})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, block_map in zip(axes, error_maps):
        mesh = ax.pcolormesh(block_map["x"], block_map["y"], block_map["error"], shading="auto",
                             cmap="RdBu_r")
        fig.colorbar(mesh, ax=ax)
        ax.set_aspect("equal")
        ax.set_title(f"u error, block {block_map['name']} ({block_map['nx']}x{block_map['ny']})")
        if "inner_origin" in block_map:
            ax.add_patch(plt.Rectangle(block_map["inner_origin"], *block_map["inner_size"],
                                       fill=False, ec="k", lw=1))
    fig.tight_layout()
    fig.savefig(out / "error_map.png", dpi=120)
    print(f"chimera_order {results['chimera_order']:.3f} (max {results['chimera_order_max']:.3f}, "
          f"pressure {results['chimera_order_p']:.3f}, "
          f"bilinear {results['chimera_order_bilinear']:.3f}); mass imbalance {imbalance:.2e} "
          f"(before correction {imbalance_before:.2e}); chimera-fine / coarse error "
          f"{[round(v, 3) for v in results['chimera_vs_fine_over_coarse_error']]} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
