"""The standing-wave cases: SPH alone (``standing-wave``), two SPH domains
(``standing-wave-pair``) and SPH coupled with the FV solver (``standing-wave-fv``), built by
:mod:`hybrid.cases.standing_wave` and :mod:`hybrid.cases.standing_wave_fv`, each reported
against the linearised viscous reference."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hybrid.cases.registry import register_case
from hybrid.simulation.case import Case, Parameter

# the names of hybrid.sph.kernels.KERNELS, spelled out so that listing the cases does not
# import the compiled kernels (a test keeps the two equal)
SPH_KERNEL_NAMES = ("gaussian", "wendland_c2", "wendland_c4")

TIME_UNIT = "sqrt(lambda/g)"


def smoothing_parameters(prefix: str = "") -> tuple[Parameter, Parameter]:
    """The SPH smoothing length over spacing and the kernel, as the wave cases take them.
    The range is the union of the kernels' ranges; the chosen kernel's own range is checked
    when the case is built."""
    return (Parameter(f"{prefix}h_over_dx", float, 2.0, "SPH smoothing length over spacing "
                      "(within the kernel's own range)", "", 0.9, 3.0),
            Parameter(f"{prefix}kernel", str, "wendland_c2", "SPH kernel",
                      choices=SPH_KERNEL_NAMES))


def _reynolds(default: float) -> Parameter:
    return Parameter("re", float, default, "Reynolds number lambda sqrt(g lambda) / nu", "",
                     10.0, 1e5, cli_flag="re")


# The resolution at which the first run of the coupled case shows the method at its best
# within a minute: see docs/decisions.md, "The main job runs at lambda/dx = 50".
FV_DEFAULT_RESOLUTION = 50


@register_case(
    "standing-wave-fv",
    description="Standing gravity wave: SPH near the free surface coupled both ways with the "
                "FV solver in the bulk (paper section VI-B); energy and enstrophy against "
                "the linearised viscous reference",
    parameters=(
        Parameter("resolution", int, FV_DEFAULT_RESOLUTION,
                  "SPH particles per wavelength (lambda/dx)", "particles", 25, 400,
                  cli_flag="resolution"),
        _reynolds(500.0),
        Parameter("fv_cells", int, 0, "FV cells per wavelength (0: the SPH resolution)",
                  "cells", 0, 1024),
        Parameter("fv_refinement", int, 1, "refinement of a finer FV block over the overlap "
                  "(1: none)", "", 1, 4),
        *smoothing_parameters("sph_"),
    ),
    stop_time=10.0, max_stop_time=1e4, time_unit=TIME_UNIT,
    requires=("hybrid.cases.standing_wave_fv", "hybrid.fv.layout"))
def standing_wave_fv_case(resolution: int = FV_DEFAULT_RESOLUTION, re: float = 500.0,
                          fv_cells: int = 0, fv_refinement: int = 1,
                          sph_h_over_dx: float = 2.0, sph_kernel: str = "wendland_c2") -> Case:
    from hybrid.cases.standing_wave_fv import make_standing_wave_fv

    model = make_standing_wave_fv(resolution, re, fv_cells if fv_cells > 0 else None,
                                  fv_refinement=fv_refinement, sph_h_over_dx=sph_h_over_dx,
                                  sph_kernel=sph_kernel)
    return Case(name="standing-wave-fv", model=model, report=report_standing_wave)


@register_case(
    "standing-wave",
    description="Standing gravity wave by SPH over the whole depth (free surface, free-slip "
                "bottom); energy and enstrophy against the linearised viscous reference",
    parameters=(
        Parameter("resolution", int, 25, "particles per wavelength (lambda/dx)", "particles",
                  8, 400, cli_flag="resolution"),
        _reynolds(500.0),
        *smoothing_parameters(),
    ),
    stop_time=10.0, max_stop_time=1e4, time_unit=TIME_UNIT,
    requires=("hybrid.cases.standing_wave",))
def standing_wave_case(resolution: int = 25, re: float = 500.0, h_over_dx: float = 2.0,
                       kernel: str = "wendland_c2") -> Case:
    from hybrid.cases.standing_wave import make_standing_wave

    model = make_standing_wave(resolution, re, h_over_dx=h_over_dx, kernel=kernel).model
    return Case(name="standing-wave", model=model, report=report_standing_wave)


@register_case(
    "standing-wave-pair",
    description="Standing gravity wave by two SPH domains, the upper one with the free "
                "surface, coupled both ways through interface bands, the finer one sub-cycled "
                "(paper section VI-A, Tables III and IV); energy and enstrophy against the "
                "linearised viscous reference",
    parameters=(
        Parameter("resolution", int, 25, "particles per wavelength of the upper domain "
                  "(lambda/dx)", "particles", 8, 400, cli_flag="resolution"),
        Parameter("lower_resolution", int, 0, "particles per wavelength of the lower domain "
                  "(0: the upper's); the two lattices must share the interface line",
                  "particles", 0, 400),
        _reynolds(1500.0),
        Parameter("interface_level", float, -0.25, "height of the interface line (the surface "
                  "at 0, the bottom at -lambda/2), moved to the coarser lattice", "lambda",
                  -0.4, -0.1),
        Parameter("seeding", bool, False, "removal, seeding and packing in the bands "
                  "(Table IV; off: Table III)"),
        *smoothing_parameters(),
    ),
    stop_time=10.0, max_stop_time=1e4, time_unit=TIME_UNIT,
    requires=("hybrid.cases.standing_wave",))
def standing_wave_pair_case(resolution: int = 25, lower_resolution: int = 0,
                            re: float = 1500.0, interface_level: float = -0.25,
                            seeding: bool = False, h_over_dx: float = 2.0,
                            kernel: str = "wendland_c2") -> Case:
    from hybrid.cases.standing_wave import make_standing_wave_pair

    pair = make_standing_wave_pair(resolution, lower_resolution or resolution, re,
                                   interface_level, manage_filling=seeding,
                                   h_over_dx=h_over_dx, kernel=kernel)
    pair.coupled.setup = pair.upper.setup
    return Case(name="standing-wave-pair", model=pair.coupled, scene=pair.scene, report=report_standing_wave)


def report_standing_wave(run_dir: Path, history: Mapping[str, np.ndarray],
                         model: Any) -> dict[str, Any]:
    """Kinetic energy and enstrophy histories against the linearised viscous reference."""
    from hybrid.solutions.standing_wave import StandingWaveReference
    from hybrid.output.plotting import pyplot, save_figure
    from hybrid.output.tables import write_quantities

    setup = model.setup if hasattr(model, "setup") else model.standing_wave
    times = np.asarray(history["time"], dtype=float)
    energy = np.asarray(history["kinetic_energy"], dtype=float)
    enstrophy = np.asarray(history["enstrophy"], dtype=float)
    reference = StandingWaveReference(setup.re, depth=setup.depth, wavelength=setup.wavelength,
                                      gravity=setup.gravity, amplitude=setup.amplitude)
    ref_energy = reference.normalised_kinetic_energy(times)
    ref_enstrophy = reference.enstrophy(times)
    normalised = energy / energy[0]
    result = {
        "time": float(times[-1]),
        "kinetic_energy_error_percent": float(100.0 * np.sqrt(np.sum((normalised - ref_energy) ** 2)
                                                              / np.sum(ref_energy ** 2))),
        "enstrophy_error_percent": float(100.0 * np.sqrt(np.sum((enstrophy - ref_enstrophy) ** 2)
                                                         / max(np.sum(ref_enstrophy ** 2), 1e-300))),
    }
    plt = pyplot()
    figure, axes = plt.subplots(2, 1, figsize=(7.0, 5.5), sharex=True)
    axes[0].plot(times, normalised, "o-", markersize=2, label="computed")
    axes[0].plot(times, ref_energy, "k-", label="linearised reference")
    axes[0].set_ylabel("E_k / E_k(0)")
    axes[1].plot(times, enstrophy, "o-", markersize=2, label="computed")
    axes[1].plot(times, ref_enstrophy, "k-", label="linearised reference")
    axes[1].set_ylabel("enstrophy")
    axes[1].set_xlabel("t sqrt(g / lambda)")
    axes[0].legend()
    save_figure(figure, run_dir / "report.png")
    write_quantities(run_dir, "standing wave: error against the linearised viscous reference",
                     result)
    return result
