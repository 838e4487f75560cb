"""The FV convection's time integration under stress: AB2 alone against the ``auto`` scheme
(AB2 with the trapezoidal corrector where AB2 would amplify a mode; docs/decisions.md,
"The FV's convection corrector").

Two flows on periodic blocks, each run at several convective CFL numbers:

- noise: a uniform flow (2, 1) on [0, 1]^2 with grid-scale noise of 1e-3, nu = 1e-6 (a cell
  Reynolds number of about 10^4): the largest deviation from the uniform flow after the
  run over the one at its start. Above 1 the scheme lets the noise grow; ``inf`` where the
  step's CFL limit tripped (the noise grew to the size of the flow).
- translating vortex: the Taylor-Green vortex carried by (2, 1) on [0, 2 pi]^2, nu = 1e-3,
  to ``--t-end``: the largest velocity error against the exact, translated solution, the
  kinetic energy's relative excess over the exact one (positive only if the scheme adds
  energy the viscosity does not remove) and the wall time per step.

Writes ``results.json`` with, for ``scheme`` in ``ab2``, ``auto`` and ``c`` the CFL times 10,

    noise_growth_<scheme>_cfl<c>        deviation at the end / at the start
    tg_error_<scheme>_cfl<c>            largest velocity error at t_end
    tg_energy_excess_<scheme>_cfl<c>    (E - E_exact) / E_exact at t_end
    tg_ms_per_step_<scheme>_cfl<c>      wall time per step (ms)
    corrected_fraction_auto_cfl<c>      share of the auto run's steps that took the corrector
    corrected_steps_cavity_re<Re>_<n>   steps of the standalone cavity (CFL 0.5) that took it
    corrected_steps_taylor_green_<n>    the same for the standalone vortex (nu = 0.05, CFL 0.5)

and ``convection.md/csv``, ``convection.png``.

    python validation/fv_convection.py --out out/fv_convection
    python validation/fv_convection.py --quick
"""
from __future__ import annotations

import os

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

from hybrid.cases.cavity import cavity_layout
from hybrid.fv import FVBlock, FVLayout
from hybrid.fv.analysis import velocity_errors
from hybrid.output.tables import write_results, write_table
from hybrid.solutions.taylor_green import TaylorGreenSolution

PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}
SCHEMES = {"ab2": "adams-bashforth", "auto": "auto"}
DRIFT = (2.0, 1.0)


def noise_growth(convection: str, cfl: float, n: int, steps: int, seed: int = 1) -> float:
    """Deviation from the uniform flow after ``steps`` steps over the one at the start."""
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (1.0, 1.0), (n, n), PERIODIC)], nu=1e-6,
                      convection=convection)
    rng = np.random.default_rng(seed)
    layout.set_initial(velocity=lambda x, y: (DRIFT[0] + 1e-3 * rng.standard_normal(np.shape(x)),
                                              DRIFT[1] + 1e-3 * rng.standard_normal(np.shape(x))))

    def deviation() -> float:
        rt = layout.runtime(0)
        return max(float(np.abs(rt.u[1:-1, 1:-1] - DRIFT[0]).max()),
                   float(np.abs(rt.v[1:-1, 1:-1] - DRIFT[1]).max()))

    start = deviation()
    dt = layout.stable_dt(cfl=cfl)  # held: a growing noise then trips the CFL limit
    try:
        for _ in range(steps):
            layout.step(dt)
    except ValueError:  # the CFL limit: the noise has grown to the size of the flow
        return math.inf
    return deviation() / start


def translating_vortex(convection: str, cfl: float, n: int, t_end: float) -> dict[str, float]:
    """Error, energy excess, wall time per step and corrected share of one run."""
    nu = 1e-3
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    length = 2.0 * math.pi

    def velocity(x, y, t):
        u, v = exact.velocity(x - DRIFT[0] * t, y - DRIFT[1] * t, t)
        return DRIFT[0] + u, DRIFT[1] + v

    layout = FVLayout([FVBlock("box", (0.0, 0.0), (length, length), (n, n), PERIODIC)], nu=nu,
                      convection=convection)
    layout.set_initial(velocity=lambda x, y: velocity(x, y, 0.0))
    steps = corrected = 0
    start = time.perf_counter()
    while layout.time < t_end * (1.0 - 1e-12):
        layout.step(min(layout.stable_dt(cfl=cfl), t_end - layout.time))
        steps += 1
        corrected += int(layout.last_stats["convection_corrected"])
    wall = time.perf_counter() - start
    energy = math.pi ** 2 * exact.decay(t_end) ** 2 + 0.5 * (DRIFT[0] ** 2 + DRIFT[1] ** 2) * length ** 2
    return {"error": velocity_errors(layout, lambda x, y: velocity(x, y, t_end)).max,
            "energy_excess": layout.diagnostics()["kinetic_energy"] / energy - 1.0,
            "ms_per_step": 1e3 * wall / steps, "corrected_fraction": corrected / steps}


def standalone_corrected_steps(quick: bool) -> dict[str, int]:
    """How many steps of the standalone validation flows at their CFL 0.5 take the corrector
    under ``auto`` (the cavity of validation/fv_cavity.py, the vortex of
    validation/fv_taylor_green.py), over their first steps."""
    counts: dict[str, int] = {}
    cavities, vortices, steps = (((100, 32),), (32,), 50) if quick else (((100, 128), (1000, 128), (1000, 256)),
                                                                          (32, 64, 128), 300)
    for reynolds, n in cavities:
        layout = cavity_layout(n, reynolds)
        counts[f"corrected_steps_cavity_re{reynolds}_{n}"] = _corrected_steps(layout, steps, 0.5)
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.05)
    length = 2.0 * math.pi
    for n in vortices:
        layout = FVLayout([FVBlock("box", (0.0, 0.0), (length, length), (n, n), PERIODIC)], nu=0.05)
        layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0))
        counts[f"corrected_steps_taylor_green_{n}"] = _corrected_steps(layout, steps, 0.5)
    return counts


def _corrected_steps(layout: FVLayout, steps: int, cfl: float) -> int:
    count = 0
    for _ in range(steps):
        layout.step(layout.stable_dt(cfl=cfl))
        count += int(layout.last_stats["convection_corrected"])
    return count


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/fv_convection"))
    parser.add_argument("--quick", action="store_true", help="small grids and short runs, seconds")
    parser.add_argument("--cfl", type=float, nargs="+", default=[0.3, 0.5, 0.7, 0.9],
                        help="CFL numbers in (0, 1); the noise run holds its first step, so at 1 any growth trips it")
    parser.add_argument("--noise-grid", type=int, default=32)
    parser.add_argument("--noise-steps", type=int, default=200)
    parser.add_argument("--vortex-grid", type=int, default=64)
    parser.add_argument("--t-end", type=float, default=3.0)
    args = parser.parse_args(argv)
    if args.quick:
        args.cfl, args.noise_grid, args.noise_steps, args.vortex_grid, args.t_end = [0.5, 0.9], 16, 60, 16, 0.5
    for cfl in args.cfl:
        if not (0.0 < cfl < 1.0):
            raise SystemExit(f"--cfl {cfl}: each CFL must be in (0, 1)")
    results: dict[str, float] = {}
    rows = []
    for cfl in args.cfl:
        tag = f"cfl{round(10 * cfl):d}"
        for scheme, convection in SCHEMES.items():
            growth = noise_growth(convection, cfl, args.noise_grid, args.noise_steps)
            vortex = translating_vortex(convection, cfl, args.vortex_grid, args.t_end)
            results[f"noise_growth_{scheme}_{tag}"] = growth
            results[f"tg_error_{scheme}_{tag}"] = vortex["error"]
            results[f"tg_energy_excess_{scheme}_{tag}"] = vortex["energy_excess"]
            results[f"tg_ms_per_step_{scheme}_{tag}"] = vortex["ms_per_step"]
            if scheme == "auto":
                results[f"corrected_fraction_auto_{tag}"] = vortex["corrected_fraction"]
            rows.append({"cfl": cfl, "scheme": scheme, "noise growth": f"{growth:.3g}",
                         "vortex error": f"{vortex['error']:.3e}",
                         "energy excess": f"{vortex['energy_excess']:.2e}",
                         "ms/step": f"{vortex['ms_per_step']:.2f}",
                         "corrected": f"{vortex['corrected_fraction']:.2f}"})
            print(rows[-1], flush=True)
    standalone = standalone_corrected_steps(args.quick)
    print(standalone, flush=True)
    results.update(standalone)
    out = args.out
    write_table(out, "convection", rows, title=(
        f"noise on (2, 1), {args.noise_grid}^2, nu 1e-6, {args.noise_steps} steps; translating vortex "
        f"{args.vortex_grid}^2, nu 1e-3, t = {args.t_end}"))
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for scheme in SCHEMES:
        growth = [results[f"noise_growth_{scheme}_cfl{round(10 * c):d}"] for c in args.cfl]
        shown = [g if math.isfinite(g) else 1e6 for g in growth]
        ax.semilogy(args.cfl, shown, "o-", label=scheme)
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.set_xlabel("convective CFL")
    ax.set_ylabel("noise growth (1e6: CFL limit tripped)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "convection.png", dpi=120)
    plt.close(fig)
    write_results(out, results, command=" ".join(sys.argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
