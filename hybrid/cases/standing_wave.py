"""The standing gravity wave (validation.md, paper section VI): one SPH domain over all or
part of the depth, and the two-domain pair of Tables III and IV.

Wavelength ``lambda``, periodic in x over one wavelength, depth ``H``, free-slip flat
bottom of wall particles at ``y = -H``, gravity ``g``, flat free surface at ``y = 0`` with
the linear potential-flow velocity of amplitude ``A`` at ``t = 0``
(:func:`~hybrid.solutions.standing_wave_theory.standing_wave_initial_velocity`) and a
hydrostatic density. ``Re = lambda sqrt(g lambda) / nu``; ``c0 = 10 max(U, sqrt(g H))`` by
default, ``U`` the largest initial speed ``A w coth(kH)``.

Hydrostatic start. validation.md prescribes ``p = -rho0 g y`` with rho from the state
equation (``hydrostatic="linear"``). That state is not at rest in the discrete equations:
the bulk accelerates by ``g (1 - rho0 / rho)`` (about ``-g^2 |y| / c0^2``) and the rows
within a kernel radius of the surface more (the truncated kernel), which rings the column's
acoustic mode. The default (``hydrostatic="exact"``) is the weakly compressible rest state
``dp/dy = -rho g`` (:func:`hydrostatic_pressure`) and the still tank is then settled
(``settle_time`` with the velocity damped at rate ``settle_damping``) before the wave's
velocity is put on the settled particles (see docs/decisions.md, "The standing wave starts
from the exact hydrostatic state, settled").

Particle shifting is off by default: the lattice deforms little at ``A = 0.01``, and in the
coupled pair shifting moves fluid particles against ghosts that are never shifted, which
grows an interface mode (see docs/decisions.md, "Particle shifting off for the standing
wave").

A domain covers the fluid rows in ``y_range``. Where that range ends inside the water
(not at the bottom or at the surface) the domain is bounded by a horizontal periodic
interface line whose ghost band (width ``band_width``, default ``max(0.1 lambda, R)``) and
frozen layer lie beyond it; the band carries ``interface_source`` (default: the potential
start, frozen in time, which only serves to classify and initialise the band: a coupled
run replaces it with the other domain, see :mod:`hybrid.coupling.sph_sph`). The free
surface is switched on where the domain holds the surface.

Lattice. All domains of one resolution cut their rows from the same settled tank over the
whole depth: ``nx = lambda/dx`` columns at ``x = (i + 1/2) dx`` and ``ny = ceil(H / dx)`` rows
at ``y = -H + (j + 1/2) dy`` with ``dy = H / ny``, so the bottom and the surface are exactly at
``-H`` and ``0`` (``dy = dx`` whenever ``H / dx`` is a whole number; at ``lambda/dx = 25`` and
``H = lambda/2``, ``dy = 0.96 dx``). Particle volumes are ``dx dy``, masses ``rho dx dy``
(wall particles ``rho0 dx dy``: the SPH model keeps their volume at ``m / rho0``). An
interface level is moved to the nearest lattice line between two rows (so no particle sits
on a boundary); the level used is :attr:`StandingWaveDomain.interface_levels`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from hybrid.interfaces.bands import InterfaceBands
from hybrid.protocol import ExternalSolution, FieldSample
from hybrid.setup import (SPH, Analytic, BoundaryPart, Edge, FreeSlip, FreeSurface, Fluid,
                          InitialState, Rectangle, Scene)
from hybrid.setup.hydrostatic import hydrostatic_pressure
from hybrid.solutions.standing_wave_theory import inviscid_frequency, standing_wave_initial_velocity
from hybrid.sph.kernels import get_kernel
from hybrid.sph.model import MACH_FACTOR, SPHModel
from hybrid.sph.particles import ParticleKind

SPH_FV_CFL = 2.0
"""Acoustic CFL of the SPH domain of the SPH-FV standing wave
(:func:`hybrid.cases.standing_wave_fv.make_standing_wave_fv`; the package default is 1.5):
there 2.0 gives the same error for 3/4 of the steps, while the two-SPH-domain pair keeps
1.5, where its interface mode stays stable (see docs/decisions.md, "CFL 2.0 for the SPH of
the SPH-FV standing wave")."""

DEFAULT_BAND_FRACTION = 0.1
"""Default band width in wavelengths: far more than the particle excursion (about A)."""


@dataclass(frozen=True)
class StandingWaveSetup:
    """Physical parameters of the standing wave; derived scales as properties."""

    re: float
    wavelength: float = 1.0
    depth: float = 0.5
    gravity: float = 1.0
    amplitude: float = 0.01
    rho0: float = 1.0

    def __post_init__(self) -> None:
        for name in ("re", "wavelength", "depth", "gravity", "amplitude", "rho0"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating, np.integer))
                    and math.isfinite(value) and (value > 0 or (name == "amplitude" and value == 0))):
                allowed = ">= 0" if name == "amplitude" else "> 0"
                raise ValueError(f"{name}={value!r} must be a finite number {allowed}")

    @property
    def nu(self) -> float:
        """``lambda sqrt(g lambda) / Re``."""
        return self.wavelength * math.sqrt(self.gravity * self.wavelength) / self.re

    @property
    def wavenumber(self) -> float:
        return 2.0 * math.pi / self.wavelength

    @property
    def frequency(self) -> float:
        """Inviscid ``w = sqrt(g k tanh(kH))``."""
        return inviscid_frequency(self.depth, self.wavelength, self.gravity)

    @property
    def max_speed(self) -> float:
        """Largest initial speed ``A w coth(kH)`` (at the surface)."""
        k = self.wavenumber
        return self.amplitude * self.frequency / math.tanh(k * self.depth)

    @property
    def velocity_scale(self) -> float:
        """The speed U the SPH parameters declare: :attr:`max_speed`, or for a still tank
        (``A = 0``) ``1e-3 sqrt(g H)``, which only scales the (then idle) particle shift."""
        return self.max_speed if self.amplitude > 0 else 1e-3 * math.sqrt(self.gravity * self.depth)

    @property
    def default_sound_speed(self) -> float:
        """``10 max(U, sqrt(g H))``."""
        return MACH_FACTOR * max(self.max_speed, math.sqrt(self.gravity * self.depth))

    @property
    def initial_kinetic_energy(self) -> float:
        """``rho0 g A^2 lambda / 4`` per wavelength and unit width (the potential start)."""
        return self.rho0 * self.gravity * self.amplitude ** 2 * self.wavelength / 4.0

    def as_dict(self) -> dict[str, float]:
        return {"re": self.re, "wavelength": self.wavelength, "depth": self.depth,
                "gravity": self.gravity, "amplitude": self.amplitude, "rho0": self.rho0,
                "nu": self.nu}


def initial_velocity(setup: StandingWaveSetup, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The potential-flow start at (x, y), y clipped into the water at rest (zero if A = 0)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.clip(np.asarray(y, dtype=np.float64), -setup.depth, 0.0)
    if setup.amplitude == 0:
        return np.zeros_like(x), np.zeros_like(x)
    u, v = standing_wave_initial_velocity(x, y, setup.depth, setup.wavelength, setup.gravity,
                                          setup.amplitude)
    return np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64)


class StandingWaveStart:
    """The initial field (potential-flow velocity, hydrostatic pressure) as an
    ``ExternalSolution``. It does not depend on ``t``: it stands for the solution at
    ``t = 0`` only (set-up and classification of a band)."""

    def __init__(self, setup: StandingWaveSetup, c0: float, hydrostatic: str = "exact") -> None:
        self.setup = setup
        self.c0 = float(c0)
        self.hydrostatic = hydrostatic

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        s = self.setup
        u, v = initial_velocity(s, x, y)
        p = hydrostatic_pressure(np.asarray(y, dtype=np.float64), s.rho0, s.gravity, self.c0,
                                 self.hydrostatic)
        return FieldSample(p, u, v)


@dataclass
class StandingWaveDomain:
    """One SPH domain of the standing wave and what was built around it."""

    model: SPHModel
    bands: InterfaceBands | None
    setup: StandingWaveSetup
    y_range: tuple[float, float]
    """Fluid rows of the domain (after moving interface levels to lattice lines)."""
    interface_levels: dict[str, float] = field(default_factory=dict)
    """``"lower"`` / ``"upper"``: the interface lines of the domain, if any (index order of
    the interfaces in :attr:`bands` is lower first)."""
    holds_surface: bool = False
    holds_bottom: bool = False
    dy: float = 0.0

    def kinetic_energy(self) -> float:
        return fluid_kinetic_energy(self.model)


def fluid_kinetic_energy(*models: SPHModel) -> float:
    """``sum m |u|^2 / 2`` over the FLUID particles of the given domains.

    The fluid particles of coupled domains do not overlap (each domain's fluid ends where its
    band starts), so the sum over domains is the energy per wavelength of the whole water.
    """
    total = 0.0
    for model in models:
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        total += 0.5 * float(np.sum(pa.m[fluid] * (pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))
    return total


def lattice_spacing(lambda_over_dx: int, wavelength: float = 1.0,
                    depth: float = 0.5) -> tuple[float, float, int]:
    """``(dx, dy, ny)`` of the lattice (see the module docstring)."""
    dx = wavelength / lambda_over_dx
    ny = int(math.ceil(depth / dx - 1e-9))
    return dx, depth / ny, ny


def snap_to_lattice(level: float, lambda_over_dx: int, wavelength: float = 1.0,
                    depth: float = 0.5) -> float:
    """The lattice line between two rows nearest to ``level`` (``-H < level < 0``)."""
    _, dy, ny = lattice_spacing(lambda_over_dx, wavelength, depth)
    j = int(round((level + depth) / dy))
    return -depth + min(max(j, 1), ny - 1) * dy


def _water_region(name: str, lambda_over_dx: int, y_range: tuple[float, float], setup: StandingWaveSetup,
                  c0: float, band_width: float | None, manage_filling: bool | None, fill_threshold: float,
                  shifting: bool, overrides: dict[str, Any]) -> SPH:
    """An SPH region of the standing wave over the (lattice) rows ``y_range``; its band
    ``band_width``, by default ``max(0.1 lambda, R)``."""
    overrides = dict(overrides)
    dx = setup.wavelength / lambda_over_dx
    kernel, h_over_dx = overrides.pop("kernel", "wendland_c2"), overrides.pop("h_over_dx", 2.0)
    radius = get_kernel(kernel).radius(float(h_over_dx) * dx)
    band = max(DEFAULT_BAND_FRACTION * setup.wavelength, radius) if band_width is None else float(band_width)
    if not (math.isfinite(band) and band >= radius * (1 - 1e-12)):
        raise ValueError(f"band_width={band_width!r} must be >= the kernel radius {radius:.6g}")
    return SPH(name, Rectangle((0.0, y_range[0]), (setup.wavelength, y_range[1])), dx, kernel, h_over_dx,
               band_width=band, c0=c0, manage_filling=manage_filling, fill_threshold=fill_threshold,
               options={"shifting": shifting, **overrides})


def _wave_scene(setup: StandingWaveSetup, regions: list[Any], hydrostatic: str, settle_time: float,
                settle_damping: float, coupling: dict[str, Any] | None = None) -> Scene:
    """The periodic tank of one wavelength with its free-slip bottom and free surface, the
    potential-flow start on the settled hydrostatic state."""
    start = InitialState(velocity=lambda x, y: initial_velocity(setup, x, y), hydrostatic=hydrostatic,
                         settle_time=settle_time, settle_damping=settle_damping)
    depth, wavelength = setup.depth, setup.wavelength
    return Scene(domain=Rectangle((0.0, -depth), (wavelength, 0.0)), periodic="x", regions=regions,
                 fluid=Fluid(rho0=setup.rho0, nu=setup.nu, velocity_scale=setup.velocity_scale,
                             length_scale=wavelength, gravity=(0.0, -setup.gravity), initial=start),
                 boundaries=[BoundaryPart("bottom", Edge(y=-depth), FreeSlip()),
                             BoundaryPart("surface", Edge(y=0.0), FreeSurface())], name="standing-wave",
                 coupling=dict(coupling or {}))


def make_standing_wave(
    lambda_over_dx: int,
    re: float = 1500.0,
    y_range: Sequence[float] | None = None,
    *,
    wavelength: float = 1.0,
    depth: float = 0.5,
    gravity: float = 1.0,
    amplitude: float = 0.01,
    rho0: float = 1.0,
    c0: float | None = None,
    band_width: float | None = None,
    manage_filling: bool = False,
    fill_threshold: float = 0.03,
    interface_source: ExternalSolution | None = None,
    shifting: bool = False,
    hydrostatic: str = "exact",
    settle_time: float = 2.0,
    settle_damping: float = 5.0,
    **overrides: Any,
) -> StandingWaveDomain:
    """One SPH domain of the standing wave over ``y_range`` (default the whole depth).

    ``manage_filling`` switches on removal, seeding and packing in the interface bands
    (off: the band only exchanges particles with the fluid, right for this periodic flux).
    ``overrides`` go to :class:`~hybrid.sph.model.SPHParameters` (``cfl``, ``delta``, ...).
    """
    if isinstance(lambda_over_dx, bool) or not isinstance(lambda_over_dx, (int, np.integer)) \
            or lambda_over_dx < 8:
        raise ValueError(f"lambda_over_dx={lambda_over_dx!r} must be an integer >= 8")
    setup = StandingWaveSetup(float(re), wavelength, depth, gravity, amplitude, rho0)
    if y_range is None:
        y_range = (-depth, 0.0)
    try:
        y_lo, y_hi = (float(v) for v in y_range)
    except (TypeError, ValueError):
        raise ValueError(f"y_range={y_range!r} must be two numbers (lower, upper)") from None
    if not (-depth <= y_lo < y_hi <= 0.0):
        raise ValueError(f"y_range={y_range!r} must satisfy -depth={-depth} <= lower < upper <= 0")
    c0 = setup.default_sound_speed if c0 is None else float(c0)
    dx, dy, ny = lattice_spacing(int(lambda_over_dx), wavelength, depth)
    tolerance = 1e-9 * depth
    holds_bottom, holds_surface = y_lo <= -depth + tolerance, y_hi >= -tolerance
    levels: dict[str, float] = {}
    y_lo = -depth if holds_bottom else levels.setdefault(
        "lower", snap_to_lattice(y_lo, int(lambda_over_dx), wavelength, depth))
    y_hi = 0.0 if holds_surface else levels.setdefault(
        "upper", snap_to_lattice(y_hi, int(lambda_over_dx), wavelength, depth))
    if not y_hi - y_lo >= dy * (1 - 1e-9):
        raise ValueError(f"y_range={y_range!r} holds no row of particles at lambda/dx={lambda_over_dx} "
                         f"(row spacing {dy:.6g})")
    regions: list[Any] = [_water_region("water", int(lambda_over_dx), (y_lo, y_hi), setup, c0, band_width,
                                        manage_filling, fill_threshold, shifting, overrides)]
    source = StandingWaveStart(setup, c0, hydrostatic) if interface_source is None else interface_source
    if not holds_bottom:
        regions.append(Analytic("lower", Rectangle((0.0, -depth), (wavelength, y_lo)), source))
    if not holds_surface:
        regions.append(Analytic("upper", Rectangle((0.0, y_hi), (wavelength, 0.0)), source))
    scene = _wave_scene(setup, regions, hydrostatic, settle_time, settle_damping)
    model = scene.build().model
    bands = next((b for b in model.boundaries if isinstance(b, InterfaceBands)), None)
    model.standing_wave = setup
    return StandingWaveDomain(model=model, bands=bands, setup=setup, y_range=(y_lo, y_hi),
                              interface_levels=levels, holds_surface=holds_surface,
                              holds_bottom=holds_bottom, dy=dy)


@dataclass
class StandingWavePair:
    """The two-domain standing wave: the coupled model and its two domains."""

    coupled: Any
    upper: StandingWaveDomain
    lower: StandingWaveDomain
    interface_level: float
    scene: Any = None
    """The scene the pair was derived from (None when built by hand)."""

    def kinetic_energy(self) -> float:
        """Fluid kinetic energy of both domains (their fluid particles do not overlap)."""
        return fluid_kinetic_energy(self.upper.model, self.lower.model)


def make_standing_wave_pair(
    upper_lambda_over_dx: int,
    lower_lambda_over_dx: int,
    re: float = 1500.0,
    interface_level: float = -0.25,
    *,
    manage_filling: bool = False,
    band_width: float | None = None,
    max_substeps: int = 256,
    wavelength: float = 1.0,
    depth: float = 0.5,
    gravity: float = 1.0,
    amplitude: float = 0.01,
    rho0: float = 1.0,
    c0: float | None = None,
    fill_threshold: float = 0.03,
    shifting: bool = False,
    hydrostatic: str = "exact",
    settle_time: float = 2.0,
    settle_damping: float = 5.0,
    **overrides: Any,
) -> StandingWavePair:
    """An upper SPH region (free surface) over ``(interface_level, 0)`` and a lower one (free-
    slip bottom) over ``(-H, interface_level)`` in one scene, derived as two SPH regions
    coupled both ways across their shared side (:class:`~hybrid.coupling.sph_sph.CoupledSPH`).

    Each band (width ``band_width``, default ``max(0.1 lambda, R)`` of its own region) lies in
    the other region's fluid. The coarser region (larger lattice spacing; the upper one if
    equal) is the coupled model's coarse domain and the other sub-cycles. The interface
    level is moved to a lattice line of the coarser region, which must also be one of the
    finer's. The other options are :func:`make_standing_wave`'s, for both regions.
    """
    for label, value in (("upper_lambda_over_dx", upper_lambda_over_dx),
                         ("lower_lambda_over_dx", lower_lambda_over_dx)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 8:
            raise ValueError(f"{label}={value!r} must be an integer >= 8")
    setup = StandingWaveSetup(float(re), wavelength, depth, gravity, amplitude, rho0)
    c0 = setup.default_sound_speed if c0 is None else float(c0)
    coarse_resolution = min(int(upper_lambda_over_dx), int(lower_lambda_over_dx))
    level = snap_to_lattice(float(interface_level), coarse_resolution, wavelength, depth)
    common = (setup, c0, band_width, manage_filling, fill_threshold, shifting, overrides)
    regions = [_water_region("upper", int(upper_lambda_over_dx), (level, 0.0), *common),
               _water_region("lower", int(lower_lambda_over_dx), (-depth, level), *common)]
    scene = _wave_scene(setup, regions, hydrostatic, settle_time, settle_damping,
                        coupling={"max_substeps": max_substeps})
    coupled = scene.build().model
    domains = {}
    for name, model, bands in ((coupled.names[0], coupled.coarse, coupled.coarse_bands),
                               (coupled.names[1], coupled.fine, coupled.fine_bands)):
        model.standing_wave = setup
        upper = name == "upper"
        resolution = upper_lambda_over_dx if upper else lower_lambda_over_dx
        domains[name] = StandingWaveDomain(
            model=model, bands=bands, setup=setup, y_range=(level, 0.0) if upper else (-depth, level),
            interface_levels={"lower" if upper else "upper": level}, holds_surface=upper,
            holds_bottom=not upper, dy=lattice_spacing(int(resolution), wavelength, depth)[1])
    return StandingWavePair(coupled=coupled, upper=domains["upper"], lower=domains["lower"], interface_level=level,
                            scene=scene)
