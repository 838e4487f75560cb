"""Schäfer-Turek 2D-1 (Re = 20) and 2D-2 (Re = 100, ``um=1.5``): a cylinder in a channel,
SPH around the cylinder, FV over the channel (issue 21; see docs/decisions.md, section
"Cylinder in a channel"); :func:`shedding_coefficients` reads the 2D-2 coefficients off the
sampled Cd, Cl and Delta p.

Geometry (Schäfer and Turek 1996, "Benchmark computations of laminar flow around a
cylinder"): the channel ``[0, 2.2] x [0, 0.41]``, a cylinder of diameter ``D = 0.1`` at
``(0.2, 0.2)``, ``rho = 1``, ``nu = 1e-3``; inflow ``u = 4 Um y (H - y) / H^2`` at x = 0,
outflow ("do nothing", p = 0) at x = 2.2, no-slip walls and cylinder. The coefficients use
the mean inflow speed ``U = 2 Um / 3``: ``Cd = 2 F_D / (rho U^2 D)``, ``Cl = 2 F_L / (rho U^2
D)``, ``Delta p = p(0.15, 0.2) - p(0.25, 0.2)``.

The layout is declared as a scene: one SPH region, a box around the cylinder (the cylinder
a wall body inside it, its force a diagnostic ``force_x_cylinder``), and one FV region, the
channel less the box; the setup layer derives the four interfaces (their bands fed by the
FV), the FV hole fed by the SPH, and the coupling.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

CHANNEL_LENGTH, CHANNEL_HEIGHT = 2.2, 0.41
DIAMETER, CENTRE = 0.1, (0.2, 0.2)
NU, RHO = 1e-3, 1.0
DEFAULT_BOX = (0.08, 0.0, 0.40, CHANNEL_HEIGHT)
"""The SPH region ``(x0, y0, x1, y1)``: 0.7 D upstream of the cylinder's front, 1.5 D behind
its back (past the recirculation, about 0.85 D long at Re = 20), across the channel's height
(two interfaces). The longer strip to 2.5 D behind gave the same
coefficients at D/dx = 10 (docs/decisions.md, "The cylinder's SPH region"). The box closed
by four interfaces (CLOSED_BOX) holds its mass since its bands' frozen layers fit in the
channel (same section)."""
CLOSED_BOX = (0.08, 0.08, 0.50, 0.33)
"""An SPH box clear of the walls by its bands and their frozen layers at D/dx = 10 (docs/decisions.md,
"A packed ghost stays inside its band"): four interfaces."""
REFERENCE_2D1 = {"cd": 5.5795, "cl": 0.010619, "dp": 0.11752}
"""The high-precision 2D-1 values (Schäfer and Turek 1996, and later refinements)."""
RECIRCULATION_2D1 = (0.0842, 0.0852)
"""Schäfer and Turek's interval for the 2D-1 recirculation length ``L_a``."""
INTERVALS_2D1 = {"cd": (5.57, 5.59), "cl": (0.0104, 0.0110), "dp": (0.1172, 0.1176)}
"""Schäfer and Turek's reference intervals for the steady 2D-1 (Um = 0.3, Re = 20)."""
INTERVALS_2D2 = {"cd_max": (3.22, 3.24), "cl_max": (0.99, 1.01), "strouhal": (0.295, 0.305), "dp": (2.46, 2.50)}
"""Schäfer and Turek's reference intervals for the periodic 2D-2 (Um = 1.5, Re = 100)."""
PRESSURE_PROBES = ((0.15, 0.2), (0.25, 0.2))
COUPLING_TOLERANCE = 1e-2
"""The iterated exchange's tolerance for this case, looser than the coupling's default: the
coefficients do not move with it beyond their noise, the passes per FV step fall to about
two (see docs/decisions.md, "The cylinder's exchange tolerance")."""
COUPLING_ACCELERATION = "iqn-ils"
"""The iterated exchange's step for this case: the quasi-Newton step, which takes fewer passes
than Aitken's relaxation where this case's loop is stiff, at the finer resolutions
(docs/decisions.md, "The iterated exchange's quasi-Newton step")."""
COUPLING_NORM = "rms"
"""The iterated exchange's residual for this case: its rms over the FV entries the SPH reads,
which ends the exchange in fewer passes than the largest entry over the whole field does, at
the same coefficients (docs/decisions.md, "The exchange's residual over the entries the
SPH reads")."""
CASE_COUPLING = {"coupling_tolerance": COUPLING_TOLERANCE, "coupling_acceleration": COUPLING_ACCELERATION,
                 "coupling_norm": COUPLING_NORM}
"""The case's SPH-FV options, under those a caller gives."""
CASE_OUTFLOW = {"sponge_length": 0.5, "sponge_rate": 30.0}
"""The case's outflow options, under those a caller gives: a sponge over the last 5 D of the
channel, 1.5 m behind the SPH region (docs/decisions.md, "A sponge before an FV outflow";
``sponge_length=0 sponge_rate=0``: the bare do-nothing side)."""


SHEDDING_REYNOLDS = 45.0
"""The Reynolds number (mean inflow speed, D, nu) from which the case takes the wake to shed:
a little below the onset behind a free cylinder (about 47); the channel's walls delay the
onset, so a flow near it gets the shedding's faster sound (more cost, not less stability)."""
SHEDDING_C0_OVER_UM = 20.0
"""The SPH's sound speed over Um where the wake sheds. The shedding wake's FV speeds set the
pair's FV step; at the setup layer's 15 Um that step falls short of the sound's travel to the
fringe and 2D-2 leaves the flow's range, at 20 Um it holds (docs/decisions.md, "The iterated
exchange's step covers the sound's travel to the fringe"). A faster sound moves the shedding's
coefficients at D/dx = 10 but not at 20, and doubles the cost ("The shedding's sound speed")."""


def mean_speed(um: float) -> float:
    """The mean inflow speed ``2 Um / 3`` of the parabolic profile."""
    return 2.0 * um / 3.0


def reynolds_number(um: float) -> float:
    """Re = U D / nu with U the mean inflow speed: 20 for 2D-1, 100 for 2D-2."""
    return mean_speed(um) * DIAMETER / NU


def sound_speed_over_um(um: float) -> float | None:
    """The case's SPH sound speed over Um: None (the setup layer's ten times the velocity
    scale, 15 Um) where the wake is steady, :data:`SHEDDING_C0_OVER_UM` from
    :data:`SHEDDING_REYNOLDS` on, where it sheds."""
    return SHEDDING_C0_OVER_UM if reynolds_number(um) >= SHEDDING_REYNOLDS else None


def inflow_profile(um: float, ramp_time: float = 0.0):
    """``(x, y, t) -> (u, v)``: the parabolic inflow of centre speed ``um``, raised from
    rest as ``sin^2(pi t / (2 T))`` over ``ramp_time`` T (0: at once)."""
    def velocity(x, y, t=0.0):
        y = np.asarray(y, dtype=float)
        factor = 1.0 if t >= ramp_time else math.sin(0.5 * math.pi * t / ramp_time) ** 2
        return factor * 4.0 * um * y * (CHANNEL_HEIGHT - y) / CHANNEL_HEIGHT ** 2 + 0.0 * np.asarray(x, float), 0.0 * y
    return velocity


def cylinder_scene(d_over_dx: int = 20, um: float = 0.3, box: tuple[float, float, float, float] = DEFAULT_BOX,
                   fv_cell_over_dx: float = 1.0, cfl: float = 0.2, ramp_time: float = 1.0,
                   time_coupling: str | None = None, coupling: dict[str, Any] | None = None,
                   c0: float | None = None, sph: dict[str, Any] | None = None, fv: dict[str, Any] | None = None,
                   channel_length: float = CHANNEL_LENGTH, outflow: dict[str, Any] | None = None):
    """The coupled scene: particles of spacing ``D / d_over_dx`` in ``box``, FV cells of
    ``fv_cell_over_dx`` particle spacings elsewhere, started from rest with the inflow
    raised over ``ramp_time`` (an impulsive start sends a pressure shock through the weakly
    compressible SPH). ``coupling``: options of the SPH-FV pair
    (:data:`hybrid.setup.scene.SPH_FV_OPTIONS`) over the case's (:data:`CASE_COUPLING`).
    ``c0``: the SPH's sound speed, by default ten times the largest speed (1.5 Um, by the
    cylinder) where the wake is steady and 20 Um where it sheds (:func:`sound_speed_over_um`);
    a larger one lowers the weak compressibility's error at the price of a proportionally
    smaller SPH step. ``sph``: the SPH region's options over the case's
    (:class:`~hybrid.setup.scene.SPH`: ``h_over_dx``, ``kernel``, ``tangential_shifting``, ``inflow_pressure``,
    ``body_walls``, or the model's options such as ``shifting``, ``viscosity_form``).
    ``fv``: the FV region's options (:class:`~hybrid.setup.scene.FV`: ``overlap`` with the SPH
    region, by default a kernel radius plus one cell; ``max_dt``, ``cfl``, ``fringe_rows``).
    ``channel_length``: where the outflow stands, the benchmark's 2.2 by default; a longer
    channel tells what the outflow's distance does to the flow by the cylinder. ``outflow``:
    the outflow's options over the case's (:data:`CASE_OUTFLOW`, :func:`outflow_options`)."""
    from hybrid.setup import FV, SPH, Body, BoundaryPart, Difference, Disc, Edge, Fluid, InitialState, NoSlip, Rectangle, Scene
    from hybrid.setup.scene import Velocity

    if not (isinstance(d_over_dx, int) and 10 <= d_over_dx <= 200 and d_over_dx % 10 == 0):
        raise ValueError(f"d_over_dx={d_over_dx!r} must be a multiple of 10 in [10, 200] (the channel's "
                         "height, 4.1 D, a whole number of particle spacings)")
    if not (math.isfinite(um) and 0 < um <= 3.0):
        raise ValueError(f"um={um!r} must be in (0, 3]")
    if not (math.isfinite(channel_length) and 1.0 <= channel_length <= 10.0):
        raise ValueError(f"channel_length={channel_length!r} must be in [1, 10]")
    x0, y0, x1, y1 = (float(v) for v in box)
    cx, cy = CENTRE
    r = 0.5 * DIAMETER
    if not (0 < x0 < cx - r and cx + r < x1 < channel_length and 0 <= y0 < cy - r and cy + r < y1 <= CHANNEL_HEIGHT):
        raise ValueError(f"box={box!r} must hold the cylinder, inside the channel (it may span its height)")
    if c0 is not None and not (math.isfinite(c0) and c0 >= 15.0 * um):
        raise ValueError(f"c0={c0!r} must be at least 10 times the largest speed, 15 Um = {15.0 * um:g}")
    if c0 is None and (shedding := sound_speed_over_um(um)) is not None:
        c0 = shedding * um
    fv_fields = {f.name for f in dataclasses.fields(FV)} - {"name", "shape", "cell_size"}
    if set(fv or {}) - fv_fields:
        raise ValueError(f"fv={fv!r}: unknown option(s) {sorted(set(fv) - fv_fields)}; allowed: {sorted(fv_fields)}")
    cells_high = CHANNEL_HEIGHT / (DIAMETER / d_over_dx * fv_cell_over_dx)
    if not (math.isfinite(fv_cell_over_dx) and 0.25 <= fv_cell_over_dx <= 4.0
            and abs(cells_high - round(cells_high)) < 1e-6):
        raise ValueError(f"fv_cell_over_dx={fv_cell_over_dx!r} must be in [0.25, 4] and make the channel's height "
                         f"a whole number of cells (it makes {cells_high:.6g})")
    dx = DIAMETER / d_over_dx
    # shifting along the interfaces: neutral on the strip, half the closed box's particle loss
    # (docs/decisions.md, "Shifting along the interfaces"); the pressure gradient exact for a
    # linear pressure beside the curved wall ("The pressure gradient's form")
    options = {"shifting": True, "tangential_shifting": True, "viscosity_form": "morris", "cfl": cfl,
               "continuity_form": "renormalised", "pressure_gradient": "renormalised",
               **(sph or {})}
    fields = {name: options.pop(name) for name in ("h_over_dx", "kernel", "tangential_shifting", "body_walls",
                                                   "inflow_pressure") if name in options}
    profile = inflow_profile(um, ramp_time)
    domain, sph_box = Rectangle((0.0, 0.0), (channel_length, CHANNEL_HEIGHT)), Rectangle((x0, y0), (x1, y1))
    return Scene(
        domain=domain, name="cylinder-channel", time_coupling=time_coupling,
        coupling={**CASE_COUPLING, **(coupling or {})},
        # velocity_scale sets c0 = 10 U: the largest speed, by the cylinder, is about 1.5 Um
        fluid=Fluid(rho0=RHO, nu=NU, velocity_scale=1.5 * um, length_scale=DIAMETER,
                    initial=InitialState(velocity=None, pressure=lambda x, y: 0.0 * x)),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                    BoundaryPart("top", Edge(y=CHANNEL_HEIGHT), NoSlip()),
                    BoundaryPart("inflow", Edge(x=0.0), Velocity(profile)),
                    BoundaryPart("outflow", Edge(x=channel_length), outflow_condition(outflow)),
                    BoundaryPart("cylinder", Body(Disc(CENTRE, r)), NoSlip())],
        regions=[SPH("sph", sph_box, dx, c0=c0, **fields, options=options),
                 FV("fv", Difference(domain, sph_box), dx * fv_cell_over_dx, **(fv or {}))])


def make_cylinder_channel(d_over_dx: int = 20, um: float = 0.3, box: tuple[float, float, float, float] = DEFAULT_BOX,
                          fv_cell_over_dx: float = 1.0, cfl: float = 0.2, ramp_time: float = 1.0,
                          time_coupling: str | None = None, stop_time: float | None = 8.0,
                          coupling: dict[str, Any] | None = None, c0: float | None = None,
                          sph: dict[str, Any] | None = None, fv: dict[str, Any] | None = None,
                          channel_length: float = CHANNEL_LENGTH, outflow: dict[str, Any] | None = None):
    """The 2D-1 case (:func:`cylinder_scene`) built: a :class:`~hybrid.simulation.case.Case`
    whose model is the coupled SPH-FV model."""
    scene = cylinder_scene(d_over_dx, um, box, fv_cell_over_dx, cfl, ramp_time, time_coupling,
                           coupling, c0, sph, fv, channel_length, outflow)
    return scene.build(parameters={"d_over_dx": d_over_dx, "um": um},
                       report=lambda run_dir, history, model: coefficients(model, um), stop_time=stop_time)


def outflow_options(outflow: dict[str, Any] | None) -> dict[str, Any]:
    """The effective outflow options: the case's (:data:`CASE_OUTFLOW`) under ``outflow``'s
    (:class:`~hybrid.setup.scene.Outflow`'s ``sponge_length``, ``sponge_rate``), checked
    before any work starts."""
    from hybrid.fv.boundary import Outflow as FVOutflow

    if set(outflow or {}) - set(CASE_OUTFLOW):
        raise ValueError(f"outflow={outflow!r}: unknown option(s) {sorted(set(outflow) - set(CASE_OUTFLOW))}; "
                         f"allowed: {sorted(CASE_OUTFLOW)}")
    options = {**CASE_OUTFLOW, **(outflow or {})}
    FVOutflow(**options)  # its ranges
    return options


def outflow_condition(outflow: dict[str, Any] | None):
    """The channel's outflow at p = 0 with the effective options (:func:`outflow_options`)."""
    from hybrid.setup.scene import Outflow

    return Outflow(**outflow_options(outflow))


def fv_alone_channel(d_over_dx: int, um: float, cfl: float = 0.5, ramp: float = 1.0,
                     outflow: dict[str, Any] | None = None):
    """The channel on one FV block of cells ``D / d_over_dx`` with the cylinder as a solid
    body of the FV (:mod:`hybrid.fv.solid`, direct forcing), at rest, the inflow raised over
    ``ramp``: the flow without any SPH, the reference of validation/cylinder_fv_solid.py and
    the outer flow that drives the SPH one way (:mod:`hybrid.coupling.one_way`); ``outflow``
    as in :func:`cylinder_scene`."""
    from hybrid.setup import FV, BoundaryPart, Edge, Fluid, NoSlip, Rectangle, Scene, Velocity

    if not (isinstance(d_over_dx, int) and 5 <= d_over_dx <= 200):
        raise ValueError(f"d_over_dx={d_over_dx!r} must be an integer in [5, 200]")
    if not (math.isfinite(um) and 0 < um <= 3.0):
        raise ValueError(f"um={um!r} must be in (0, 3]")
    if not 0 < cfl <= 1.0:
        raise ValueError(f"cfl={cfl!r} must be in (0, 1]")
    cell = DIAMETER / d_over_dx
    if abs(CHANNEL_HEIGHT / cell - round(CHANNEL_HEIGHT / cell)) > 1e-9:
        raise ValueError(f"d_over_dx={d_over_dx}: the channel's height {CHANNEL_HEIGHT} must hold whole cells of "
                         f"{cell:g} (use a multiple of 10)")
    box = Rectangle((0.0, 0.0), (CHANNEL_LENGTH, CHANNEL_HEIGHT))
    scene = Scene(domain=box, name="cylinder-fv-solid", fluid=Fluid(rho0=RHO, nu=NU),
                  boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                              BoundaryPart("top", Edge(y=CHANNEL_HEIGHT), NoSlip()),
                              BoundaryPart("inflow", Edge(x=0.0), Velocity(inflow_profile(um, ramp))),
                              BoundaryPart("outflow", Edge(x=CHANNEL_LENGTH), outflow_condition(outflow))],
                  # the CFL step at the largest speed (1.5 Um, by the cylinder) caps the step
                  # while the flow is still at rest
                  regions=[FV("channel", box, cell, cfl=cfl, max_dt=cfl * cell / (1.5 * um))])
    layout = scene.build().model
    radius2 = (0.5 * DIAMETER) ** 2
    layout.add_solid(lambda x, y: (x - CENTRE[0]) ** 2 + (y - CENTRE[1]) ** 2 < radius2)
    return layout


def probe_pressure(model: Any, points=PRESSURE_PROBES) -> np.ndarray:
    """The SPH pressure at the probes, by the SPH domain's MLS (the probes are on the
    cylinder's surface, inside the SPH region)."""
    from hybrid.coupling.sph_domain import SPHDomainSolution

    x = np.array([p[0] for p in points])
    y = np.array([p[1] for p in points])
    sample = SPHDomainSolution(model.sph).sample(x, y, model.time)
    return np.asarray(sample.p, dtype=float)


def recirculation_length(model: Any, points: int = 601) -> float:
    """The length ``L_a = x_r - 0.25`` of the recirculation behind the cylinder on the line
    y = 0.2 (Schäfer and Turek's 2D-1 interval :data:`RECIRCULATION_2D1`): ``x_r`` where
    the SPH's u (MLS) turns from negative to positive, linear between ``points`` samples
    from the cylinder's back to the SPH region's downstream end. 0 if u is nowhere negative
    there, NaN if it does not turn positive again inside the region."""
    from hybrid.coupling.sph_domain import SPHDomainSolution
    from hybrid.sph.particles import ParticleKind

    back = CENTRE[0] + 0.5 * DIAMETER
    pa = model.sph.particles
    fluid = pa.kind == ParticleKind.FLUID
    end = float(np.max(pa.x[fluid])) if np.any(fluid) else back
    x = np.linspace(back + 1e-9, end, points)
    u = np.asarray(SPHDomainSolution(model.sph).sample(x, np.full_like(x, CENTRE[1]), model.time).u, float)
    negative = np.flatnonzero(u < 0)
    if negative.size == 0:
        return 0.0
    after = np.flatnonzero((u[1:] >= 0) & (u[:-1] < 0))
    if after.size == 0:
        return math.nan
    i = int(after[0])
    crossing = x[i] - u[i] * (x[i + 1] - x[i]) / (u[i + 1] - u[i])
    return float(crossing - back)


def coefficients(model: Any, um: float) -> dict[str, float]:
    """Cd, Cl from the wall particles' force on the cylinder, Delta p from the probes, and
    ``cd_viscous``, the viscous pair terms' share of Cd (the rest is the pressure's)."""
    diag = model.sph.diagnostics()
    scale = 0.5 * RHO * mean_speed(um) ** 2 * DIAMETER
    p = probe_pressure(model)
    return {"time": float(model.time), "cd": float(diag["force_x_cylinder"]) / scale,
            "cl": float(diag["force_y_cylinder"]) / scale, "dp": float(p[0] - p[1]),
            "cd_viscous": float(diag["viscous_force_x_cylinder"]) / scale}


SURFACE_RADIUS = 0.8 * DIAMETER
"""The control surface around the cylinder: a circle 0.3 D off its wall, inside the SPH box
(:data:`DEFAULT_BOX`) by more than a kernel radius and a band."""


def surface_terms(model: Any, um: float, angular: int = 256, radial: int = 8) -> dict[str, float]:
    """The two parts of the momentum balance over the circle of :data:`SURFACE_RADIUS`,
    read by the SPH's MLS, in units of ``0.5 rho U^2 D`` (:mod:`hybrid.coupling.control_surface`):
    ``surface_flux_cd``, ``surface_flux_cl`` the surface integral ``S`` (stress and momentum
    flux), ``enclosed_momentum_cd``, ``enclosed_momentum_cl`` the momentum ``M`` between the
    cylinder and the circle. The balance's Cd, Cl over a time series is ``S - dM/dt``
    (:func:`~hybrid.coupling.control_surface.unsteady_force`), in a steady flow ``S``: a
    check of the wall particles' force that shares nothing with it but the particles."""
    from hybrid.coupling.control_surface import annulus_points, control_surface_force, enclosed_momentum
    from hybrid.coupling.sph_domain import SPHDomainSolution

    source = SPHDomainSolution(model.sph)
    scale = 0.5 * RHO * mean_speed(um) ** 2 * DIAMETER
    angle = np.linspace(0.0, 2.0 * np.pi, angular, endpoint=False)
    x = CENTRE[0] + SURFACE_RADIUS * np.cos(angle)
    y = CENTRE[1] + SURFACE_RADIUS * np.sin(angle)
    fx, fy = control_surface_force(source, x, y, model.time, RHO, NU, step=0.5 * model.sph.params.dx)
    ring = annulus_points(CENTRE, 0.5 * DIAMETER, SURFACE_RADIUS, radial=radial, angular=angular)
    mx, my = enclosed_momentum(source, *ring, model.time, RHO)
    return {"surface_flux_cd": fx / scale, "surface_flux_cl": fy / scale,
            "enclosed_momentum_cd": mx / scale, "enclosed_momentum_cl": my / scale}


def surface_coefficients(t: np.ndarray, rows: list[dict[str, float]]) -> tuple[np.ndarray, np.ndarray] | None:
    """The control-surface balance's Cd and Cl at the times ``t`` of history rows that hold
    :func:`surface_terms` (``S - dM/dt``); None if any row lacks them (a history written
    before they were sampled) or there are fewer than three."""
    from hybrid.coupling.control_surface import unsteady_force

    keys = ("surface_flux_cd", "surface_flux_cl", "enclosed_momentum_cd", "enclosed_momentum_cl")
    if len(rows) < 3 or not all(all(k in row and math.isfinite(row[k]) for k in keys) for row in rows):
        return None
    surface = np.array([[row[keys[0]], row[keys[1]]] for row in rows])
    momentum = np.array([[row[keys[2]], row[keys[3]]] for row in rows])
    force = unsteady_force(np.asarray(t, dtype=float), surface, momentum)
    return force[:, 0], force[:, 1]


def shedding_coefficients(t: np.ndarray, cd: np.ndarray, cl: np.ndarray, dp: np.ndarray, um: float,
                          settle: float) -> dict[str, float]:
    """The 2D-2 coefficients from the samples ``(t, cd, cl, dp)`` taken at or after
    ``settle`` (:mod:`hybrid.output.periodic_signal`). The shedding frequency ``f`` from the
    lift's up-crossings, ``St = D f / U``, over the ``periods`` whole periods between the
    first and last crossing. Over those periods, the phase averages (Fourier series of ``f``)
    of the three signals: ``cl_max``, ``cd_max`` their maxima, ``dp`` Delta p at ``t0 + 1 /
    (2 f)``, ``t0`` the time of the largest lift (Schäfer and Turek's definition). Each
    period's own fit gives the spreads: ``cl_max_std``, ``cd_max_std`` of its maxima, and
    ``cl_max_change``, the change of the periods' Cl maxima over the settled time by their
    least-squares line, relative to their mean (a growing amplitude: not yet settled; the line
    keeps one period's noise from deciding). A ValueError if the settled samples hold fewer than two whole
    lift periods, or too few samples per period for the fits."""
    from hybrid.output.periodic_signal import FINE, evaluate_fit, frequency, period_fit, period_peaks

    t = np.asarray(t, dtype=float)
    kept = t >= settle
    t, cd, cl, dp = t[kept], np.asarray(cd, float)[kept], np.asarray(cl, float)[kept], np.asarray(dp, float)[kept]
    try:
        f, crossings = frequency(t, cl)
    except ValueError as error:
        raise ValueError(f"settle={settle:g}: {error}") from None
    periods, start, period = int(crossings.size - 1), float(crossings[0]), 1.0 / f
    grid = start + period * np.arange(FINE) / FINE
    averaged = {name: period_fit(t, signal, start, period, periods=periods)
                for name, signal in (("cd", cd), ("cl", cl), ("dp", dp))}
    lift = evaluate_fit(averaged["cl"], start, period, grid)
    top = int(np.argmax(lift))
    dp_half_later = evaluate_fit(averaged["dp"], start, period, [grid[top] + 0.5 * period])[0]
    lift_times, lift_peaks = period_peaks(t, cl, crossings)
    trend = np.polyfit(lift_times, lift_peaks, 1)[0] * (lift_times[-1] - lift_times[0])
    _, drag_peaks = period_peaks(t, cd, crossings)
    return {"frequency": f, "strouhal": DIAMETER * f / mean_speed(um), "periods": periods,
            "cd_max": float(np.max(evaluate_fit(averaged["cd"], start, period, grid))),
            "cl_max": float(lift[top]), "dp": float(dp_half_later),
            "cd_max_std": float(np.std(drag_peaks)), "cl_max_std": float(np.std(lift_peaks)),
            "cl_max_change": float(trend / np.mean(lift_peaks))}
