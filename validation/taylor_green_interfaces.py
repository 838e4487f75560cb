"""Taylor-Green vortex: periodic SPH against SPH inside five analytic interfaces (paper IV).

Run A is SPH on the periodic square [0, 2 pi L]^2. Run B is the same particles cut to the
pentagon of validation.md; each of its five edges is an interface whose band carries the
exact solution. Both advance with the same time steps; at each sample time A's velocity is
interpolated (MLS) at B's fluid particles.

Writes ``results.json`` with ``tg_interface_vs_periodic_l2`` (largest relative L2 velocity
difference of B from A over one decay time 1 / (2 nu k^2)) and
``periodic_decay_rate_error`` (kinetic-energy decay rate of A against 4 nu k^2), a table of
the difference history, cuts of u and v, and vorticity maps of A, B and B - A.

    python validation/taylor_green_interfaces.py --out out/tg_interfaces
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from hybrid.cases.taylor_green import make_taylor_green
from hybrid.coupling.mls import mls_interpolate
from hybrid.interfaces.bands import InterfaceBands
from hybrid.output.tables import write_results, write_table
from hybrid.simulation import TimeInterval, run_sampled
from hybrid.sph.neighbours import CellList
from hybrid.sph.particles import ParticleKind

PENTAGON = np.array([(0.9, 0.7), (0.6, 4.1), (3.2, 5.7), (5.8, 4.6), (5.4, 1.2)])
"""Vertices in units of L, clockwise: the fluid is on the right of each edge."""


def build_pair(nx: int, re: float, band_over_radius: float, start: str = "packed",
               viscosity_normalisation: bool = True):
    """A (periodic) and B (inside the pentagon) from the same particles and parameters.

    Defaults: a packed start and Morris's viscous term normalised by the discrete second
    moment (``viscosity_form="morris"``, ``viscosity_normalisation``). On packed
    (disordered) particles the plain Monaghan-Cleary term over-dissipates: A's decay rate
    comes out 1.4 % high at nx = 64 and its velocity error grows to 1.4 % over the decay
    time; normalised, 1.0 %; Morris's form normalised, 0.64 %. ``viscosity_normalisation=
    False`` gives the plain Monaghan-Cleary term.
    """
    period = 2.0 * math.pi
    options = dict(period=period, shifting=True, start=start,
                   viscosity_normalisation=viscosity_normalisation,
                   viscosity_form="morris" if viscosity_normalisation else "monaghan")
    periodic = make_taylor_green(nx, re, **options)
    bounded = make_taylor_green(nx, re, polygon=PENTAGON, band_over_radius=band_over_radius, **options)
    bands = next(b for b in bounded.boundaries if isinstance(b, InterfaceBands))
    return periodic, bounded, bands


def evaluation_points(bounded, bands) -> tuple[np.ndarray, np.ndarray]:
    """A lattice of spacing dx inside the pentagon, offset from the particle lattice."""
    dx = bounded.params.dx
    axis = (np.arange(int(round(2 * math.pi / dx))) + 0.25) * dx
    x, y = np.meshgrid(axis, axis)
    x, y = x.ravel(), y.ravel()
    phi, _, _ = bands.boundary_set.closest(x, y)
    return x[phi > 0], y[phi > 0]


def mls_velocity(model, x: np.ndarray, y: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
    """MLS of (u, v[, extra]) of the model's fluid and ghost particles at the points."""
    pa = model.particles
    params = model.params
    donors = (pa.kind != ParticleKind.FROZEN).astype(np.int8)
    cells = CellList.build(pa.x, pa.y, params.radius, params.box, active=donors)
    values = [pa.u, pa.v] + ([extra] if extra is not None else [])
    return mls_interpolate(cells, x, y, pa.m / pa.rho, np.vstack(values), params.h,
                           params.kernel_id).values


def velocity_difference(periodic, bounded, points) -> float:
    """Relative L2 difference of B's velocity from A's, both reconstructed by MLS at the
    same points (so the reconstruction's own smoothing cancels)."""
    a = mls_velocity(periodic, *points)
    b = mls_velocity(bounded, *points)
    return math.sqrt(float(np.sum((b - a) ** 2)) / float(np.sum(a ** 2)))


def error_against_exact(model) -> float:
    """Relative L2 velocity error of the fluid particles against the exact solution."""
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    exact = model.exact.sample(pa.x[fluid], pa.y[fluid], model.time)
    err = (pa.u[fluid] - exact.u) ** 2 + (pa.v[fluid] - exact.v) ** 2
    return math.sqrt(float(np.sum(err)) / float(np.sum(exact.u ** 2 + exact.v ** 2)))


def run(nx: int, re: float, decay_times: float, samples: int, band_over_radius: float,
        start: str = "packed", viscosity_normalisation: bool = True):
    periodic, bounded, bands = build_pair(nx, re, band_over_radius, start, viscosity_normalisation)
    points = evaluation_points(bounded, bands)
    t_end = decay_times / periodic.exact.decay_rate
    energy_a = [(0.0, periodic.diagnostics()["kinetic_energy"])]

    def compare(sim):
        difference = velocity_difference(periodic, bounded, points)
        diag_a = periodic.diagnostics()
        energy_a.append((periodic.time, diag_a["kinetic_energy"]))
        counts = bands.ghost_counts(bounded)
        return {"l2_difference": difference,
                "l2_error_periodic": error_against_exact(periodic),
                "l2_error_interfaces": error_against_exact(bounded),
                "kinetic_energy_periodic": diag_a["kinetic_energy"], "ghosts": int(counts.sum())}

    # both advance with the same steps (the smaller stable one), landed on the sample times
    sampled = run_sampled([periodic, bounded], t_end, compare, TimeInterval(t_end / samples),
                      label="taylor-green interfaces", initial=False)
    columns = sampled.samples
    history = [{"t": float(columns["time"][i]),
                **{key: float(columns[key][i]) for key in ("l2_difference", "l2_error_periodic",
                                                          "l2_error_interfaces",
                                                          "kinetic_energy_periodic")},
                "ghosts": int(columns["ghosts"][i]), "steps": int(columns["step"][i])}
               for i in range(columns["time"].size)]
    wall = {"periodic": sampled.simulation.step_seconds[0],
            "interfaces": sampled.simulation.step_seconds[1]}
    times, energies = np.array(energy_a).T
    rate = -np.polyfit(times, np.log(energies), 1)[0]
    rate_exact = 2.0 * periodic.exact.decay_rate
    return periodic, bounded, bands, points, history, abs(rate / rate_exact - 1.0), wall


def figures(out: Path, periodic, bounded, points) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    exact = periodic.exact
    pa_a, pa_b = periodic.particles, bounded.particles
    fluid_b = pa_b.kind == ParticleKind.FLUID
    t = periodic.time

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    centre = PENTAGON.mean(axis=0)
    for ax, (component, axis) in zip(axes, (("u", 0), ("v", 1))):
        other = 1 - axis
        band = np.abs([pa_a.y, pa_a.x][axis] - centre[other]) < 0.5 * periodic.params.dx + 1e-12
        band_b = fluid_b & (np.abs([pa_b.y, pa_b.x][axis] - centre[other]) < 0.5 * periodic.params.dx + 1e-12)
        coord_a = [pa_a.x, pa_a.y][axis][band]
        coord_b = [pa_b.x, pa_b.y][axis][band_b]
        value_a = getattr(pa_a, component)[band]
        value_b = getattr(pa_b, component)[band_b]
        line = np.linspace(0, 2 * math.pi, 400)
        pts = (line, np.full_like(line, centre[1])) if axis == 0 else (np.full_like(line, centre[0]), line)
        sample = exact.sample(*pts, t)
        ax.plot(line, getattr(sample, component), "k-", lw=1, label="exact")
        order = np.argsort(coord_a)
        ax.plot(coord_a[order], value_a[order], "o", ms=3, mfc="none", label="A: periodic")
        ax.plot(coord_b, value_b, "x", ms=4, label="B: interfaces")
        name = "horizontal cut y" if axis == 0 else "vertical cut x"
        ax.set_title(f"{component} on the {name} = {centre[other]:.2f}, t = {t:.2f}")
        ax.set_xlabel("x" if axis == 0 else "y")
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "cuts.png", dpi=120)
    plt.close(fig)

    omega_a = periodic.vorticity()
    omega_b = bounded.vorticity()
    omega_a_pts = mls_velocity(periodic, *points, extra=omega_a)[2]
    omega_b_pts = mls_velocity(bounded, *points, extra=omega_b)[2]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    limit = np.max(np.abs(omega_a))
    panels = [(pa_a.x, pa_a.y, omega_a, "A: periodic", limit),
              (pa_b.x[fluid_b], pa_b.y[fluid_b], omega_b[fluid_b], "B: five interfaces", limit),
              (points[0], points[1], omega_b_pts - omega_a_pts, "B - A (MLS at common points)",
               None)]
    for ax, (x, y, c, title, lim) in zip(axes, panels):
        lim = lim if lim is not None else max(np.max(np.abs(c)), 1e-12)
        art = ax.scatter(x, y, c=c, s=4, cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.plot(*np.vstack([PENTAGON, PENTAGON[:1]]).T, "k-", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title(f"vorticity, {title}")
        fig.colorbar(art, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(out / "vorticity.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/taylor_green_interfaces"))
    parser.add_argument("--nx", type=int, default=64, help="particles per 2 pi L (default 64)")
    parser.add_argument("--re", type=float, default=100.0, help="Re = U 2 pi L / nu (default 100)")
    parser.add_argument("--decay-times", type=float, default=1.0,
                        help="run length in decay times 1 / (2 nu k^2) (default 1)")
    parser.add_argument("--samples", type=int, default=10, help="comparison times (default 10)")
    parser.add_argument("--band", type=float, default=1.0,
                        help="band width S in kernel radii, >= 1 (default 1)")
    parser.add_argument("--start", choices=("packed", "lattice"), default="packed",
                        help="initial particles of both runs (default packed: the lattice's "
                             "break-up under the vortex strain dominates A's error)")
    parser.add_argument("--plain-viscosity", action="store_true",
                        help="the plain Monaghan-Cleary viscous term (default: Morris's, "
                             "normalised by the second moment)")
    parser.add_argument("--quick", action="store_true", help="32 particles, 0.1 decay times")
    args = parser.parse_args(argv)
    if args.quick:
        args.nx, args.decay_times, args.samples = 32, 0.1, 2
    start = time.perf_counter()
    periodic, bounded, bands, points, history, rate_error, wall = run(
        args.nx, args.re, args.decay_times, args.samples, args.band, args.start,
        not args.plain_viscosity)
    out = args.out
    write_table(out, "difference_history", history,
                title=f"Taylor-Green, B (interfaces) against A (periodic), nx={args.nx}, Re={args.re:g}")
    write_table(out, "interfaces", bands.summary(), title="Interface bookkeeping")
    figures(out, periodic, bounded, points)
    results = {
        "tg_interface_vs_periodic_l2": max(row["l2_difference"] for row in history),
        "tg_interface_vs_periodic_l2_final": history[-1]["l2_difference"],
        "periodic_decay_rate_error": rate_error,
        "nx": args.nx, "re": args.re, "start": args.start,
        "viscosity_normalisation": not args.plain_viscosity, "t_end": periodic.time,
        "wall_time_periodic_s": wall["periodic"], "wall_time_interfaces_s": wall["interfaces"],
        "wall_time_s": time.perf_counter() - start,
        "interface_stage_seconds": bounded.timers.as_dict(),
        "interfaces": bands.summary(),
    }
    write_results(out, results, " ".join(sys.argv))
    print(f"tg_interface_vs_periodic_l2 = {results['tg_interface_vs_periodic_l2']:.5f}  "
          f"periodic_decay_rate_error = {rate_error:.5f}  -> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
