"""The parameters of an SPH domain (:class:`SPHParameters`) and its time-step limits.

The model that runs on them, and the reasons for the CFL limits, are in
:mod:`hybrid.sph.model`.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from hybrid.sph.kernels import get_kernel
from hybrid.sph.neighbours import Box


CFL_MAX_STABLE = 2.5
"""Largest acoustic CFL (c0 dt / h) accepted; see :mod:`hybrid.sph.model`."""

CFL_DEFAULT = 1.5
"""Default acoustic CFL."""

VISCOUS_DT_FACTOR = 0.125
ACCELERATION_DT_FACTOR = 0.25
MACH_FACTOR = 10.0

VORTICITY_ORDERS = (1, 2, 3)
PRESSURE_GRADIENTS = ("sum", "difference", "renormalised")

GRADIENT_MIN_RCOND = {2: 1e-3, 3: 1e-5}
"""Per fit degree: below this reciprocal condition number (1-norm, offsets over h) of its
5 x 5 (degree 2) or 9 x 9 (degree 3) moment matrix a particle's fitted velocity gradient
falls back to the next lower degree's. The thresholds sit below what a lattice's interior,
edges and corners give and far above a thin film or a line of particles, which leaves the
cubic (or quadratic) undetermined (see docs/decisions.md, "Vorticity and enstrophy from a
third-order fit")."""


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class SPHParameters:
    """Every parameter of an SPH domain, validated on construction.

    ``velocity_scale`` is the declared maximum flow speed U: ``c0 >= 10 U`` is enforced and
    U scales the particle shift. ``fixed_dt`` (optional) replaces the adaptive step and
    must respect the stability limits at U. ``stencil`` picks the cell size of the
    neighbour search (1: cells of one kernel radius, 2: half a radius); ``sort_interval``
    how often (in steps) the particle storage is reordered by cell (default 10: in ten steps
    a particle moves a small fraction of a cell, so the storage stays nearly in cell order;
    see docs/decisions.md, "Particle storage re-sorted every 10 steps").

    ``viscosity_form``: ``"monaghan"`` (Monaghan-Cleary, default) or ``"morris"``
    (component-wise Laplacian). Morris's form is isotropic on a lattice (the Monaghan-Cleary
    viscosity is anisotropic there, ``tests/sph/test_rhs.py``) but misses the free surface's
    share of the dissipation. Use it for confined flows; keep the default with a free
    surface (see docs/decisions.md, "Viscous term: Monaghan-Cleary by default, Morris's with
    bulk viscosity for confined flows").

    ``bulk_viscosity`` (kinematic, zeta >= 0, default 0) adds ``zeta grad(div u)`` through
    a bulk-viscous pressure ``-rho zeta div u`` (renormalised divergence). It damps the
    compressive (acoustic) noise of a weakly compressible flow and leaves a
    divergence-free one alone. The Monaghan-Cleary term carries ``zeta = 2 nu``
    implicitly (its continuum limit is ``nu lap u + 2 nu grad div u``); Morris's form
    carries none, so with it ``bulk_viscosity = 2 nu`` restores the same acoustic damping
    while the shear stays isotropic. The time-step limit uses ``max(nu, zeta / 2)``, the
    bound the Monaghan-Cleary term runs stably under.

    ``continuity_form``: ``"plain"`` (default, ``-rho_i sum_j (u_j - u_i).grad_i W V_j``) or
    ``"renormalised"`` (``-rho_i tr(L_i sum_j (u_j - u_i) (x) grad_i W V_j)``, exact for a
    linear velocity field on any particle arrangement). The plain sum of a shear flow is
    not zero where the arrangement is tilted the way the shear tilts it: it reads the tilt
    as compression (``tests/sph/test_rhs.py``). A lattice whose rows slide past each other
    only wobbles about zero; the disordered particles a channel's interface bands seed and
    pass on are tilted for good, and the density climbs with the plain form (see
    docs/decisions.md, "The two-domain channel: renormalised continuity, second-order
    ghosts, shifting").

    ``tensile_control`` (default off): a FLUID particle at negative pressure takes the
    pressure gradient ``sum_j (p_j - p_i) grad_i W V_j`` instead of ``(p_i + p_j)`` (Sun,
    Colagrossi, Marrone, Antuono and Zhang 2018, the delta-plus-SPH's tensile instability
    control). The sum form pushes a particle along ``p_i sum_j grad_i W V_j``, towards its
    emptier side where ``p_i > 0`` (which keeps the particles ordered) and into clumps where
    ``p_i < 0``; the difference form has no such term and is exact for a uniform pressure
    on any arrangement, at the price of the pair's antisymmetry at those particles
    (momentum is no longer conserved exactly there; a wall body's force keeps the sum form,
    :mod:`hybrid.sph.force_kernels`). Refused with a free surface, where a
    truncated kernel makes the difference form lose the surface's pressure (see
    docs/decisions.md, "The tensile instability control").

    ``pressure_gradient``: ``"sum"`` (default, ``-(1/rho_i) sum_j (p_i + p_j) grad_i W V_j``,
    antisymmetric: momentum conserved, a wall body's force the fluid's momentum change) or
    ``"difference"`` (``sum_j (p_j - p_i) ...`` for every particle: exact for a uniform
    pressure on any arrangement, the sum form's zero-order residue ``p_i sum_j grad_i W V_j``
    gone, at the price of the pairs' antisymmetry; a wall body's force keeps the sum form
    and is then checked by a control surface), or ``"renormalised"`` (the difference form
    times ``L_i``, exact for a linear pressure: first-order consistent). Refused with a free
    surface.

    ``background_pressure`` ``p_b`` (default 0): the momentum equation's pressure sum takes
    ``(p_i + p_j + 2 p_b)``, as if every pressure (fluid, wall, ghost) were raised by
    ``p_b``; everything else (the stored pressures, the ghosts' values, the probes, the
    coupling) keeps the gauge pressure. Where the flow's pressure lies above ``-p_b`` the
    sum form's ``p sum_j grad_i W V_j`` then orders the particles instead of clumping them
    (the wake behind a body runs at negative gauge pressure). A wall body's force is the
    gauge pressure's: a uniform ``p_b`` on a closed body exerts no force, and its discrete
    share, the lattice's error times ``p_b``, is not the flow's (docs/decisions.md, "A
    background pressure in the momentum equation"). Refused with a free surface.

    ``vorticity_order`` (1, 2 or 3, default 3): the velocity gradient behind the vorticity
    and enstrophy of the diagnostics (:meth:`SPHModel.velocity_gradient`); it does not enter
    the dynamics. The first-order (renormalised) gradient is the kernel-smoothed one: a layer
    thinner than the kernel loses most of its vorticity in it; near the enstrophy's minima
    the vorticity lies below the surface in a profile a quadratic cannot follow over the
    kernel, so the default fit is cubic (``tests/sph/test_velocity_gradient.py``). It costs
    about one RK4 step's work per call (see docs/decisions.md, "Vorticity and enstrophy from
    a third-order fit").
    """

    dx: float
    c0: float
    velocity_scale: float
    nu: float = 0.0
    h_over_dx: float = 2.0
    kernel: str = "wendland_c2"
    rho0: float = 1.0
    gravity: tuple[float, float] = (0.0, 0.0)
    delta: float = 0.1
    cfl: float = CFL_DEFAULT
    fixed_dt: float | None = None
    shifting: bool = False
    shift_coefficient: float = 3.0
    shift_tensile_r: float = 0.2
    shift_max_fraction: float = 0.1
    shift_correction: bool = True
    viscosity_normalisation: bool = False
    viscosity_form: str = "monaghan"
    bulk_viscosity: float = 0.0
    continuity_form: str = "plain"
    tensile_control: bool = False
    pressure_gradient: str = "sum"
    background_pressure: float = 0.0
    vorticity_order: int = 3
    free_surface: bool = False
    surface_threshold: float = 0.75
    splash_threshold: float = 0.4
    delta_surface_taper: tuple[float, float] | None = (0.5, 0.75)
    box: Box = field(default_factory=Box)
    stencil: int = 2
    sort_interval: int = 10

    def __post_init__(self) -> None:
        _require(math.isfinite(self.dx) and self.dx > 0, f"dx={self.dx} must be a finite number > 0")
        kernel = get_kernel(self.kernel)
        lo, hi = kernel.h_over_dx_range
        _require(lo <= self.h_over_dx <= hi,
                 f"h_over_dx={self.h_over_dx} is outside [{lo}, {hi}] for kernel {self.kernel!r}")
        _require(math.isfinite(self.rho0) and self.rho0 > 0, f"rho0={self.rho0} must be > 0")
        _require(math.isfinite(self.velocity_scale) and self.velocity_scale > 0,
                 f"velocity_scale={self.velocity_scale} must be > 0")
        _require(math.isfinite(self.c0) and self.c0 >= MACH_FACTOR * self.velocity_scale,
                 f"c0={self.c0} must be >= {MACH_FACTOR:g} x velocity_scale = "
                 f"{MACH_FACTOR * self.velocity_scale:g}")
        _require(math.isfinite(self.nu) and self.nu >= 0, f"nu={self.nu} must be >= 0")
        _require(math.isfinite(self.bulk_viscosity) and self.bulk_viscosity >= 0,
                 f"bulk_viscosity={self.bulk_viscosity} must be a finite number >= 0")
        _require(len(self.gravity) == 2 and all(math.isfinite(g) for g in self.gravity),
                 f"gravity={self.gravity} must be two finite numbers")
        _require(0 <= self.delta <= 1, f"delta={self.delta} must be in [0, 1]")
        _require(0 < self.cfl <= CFL_MAX_STABLE,
                 f"cfl={self.cfl} must be in (0, {CFL_MAX_STABLE}] (largest stable CFL)")
        _require(self.shift_coefficient >= 0, f"shift_coefficient={self.shift_coefficient} must be >= 0")
        _require(self.shift_tensile_r >= 0, f"shift_tensile_r={self.shift_tensile_r} must be >= 0")
        _require(0 < self.shift_max_fraction <= 0.5,
                 f"shift_max_fraction={self.shift_max_fraction} must be in (0, 0.5]")
        _require(0 <= self.splash_threshold <= self.surface_threshold <= 1,
                 f"need 0 <= splash_threshold ({self.splash_threshold}) <= surface_threshold "
                 f"({self.surface_threshold}) <= 1")
        if self.delta_surface_taper is not None:
            taper = self.delta_surface_taper
            _require(len(taper) == 2 and 0 <= taper[0] < taper[1] <= 1,
                     f"delta_surface_taper={taper!r} must be None or (low, high) with "
                     "0 <= low < high <= 1")
        _require(self.viscosity_form in ("monaghan", "morris"),
                 f"viscosity_form={self.viscosity_form!r} must be 'monaghan' or 'morris'")
        _require(self.continuity_form in ("plain", "renormalised"),
                 f"continuity_form={self.continuity_form!r} must be 'plain' or 'renormalised'")
        _require(isinstance(self.tensile_control, bool),
                 f"tensile_control={self.tensile_control!r} must be True or False")
        _require(not (self.tensile_control and self.free_surface),
                 "tensile_control=True needs free_surface=False (the difference form loses a "
                 "free surface's pressure)")
        _require(self.pressure_gradient in PRESSURE_GRADIENTS,
                 f"pressure_gradient={self.pressure_gradient!r} must be one of {PRESSURE_GRADIENTS}")
        _require(not (self.pressure_gradient != "sum" and (self.free_surface or self.tensile_control)),
                 f"pressure_gradient={self.pressure_gradient!r} needs free_surface=False (the difference form loses a "
                 "free surface's pressure) and tensile_control=False (the control is the difference "
                 "form at negative pressure only)")
        _require(math.isfinite(self.background_pressure) and self.background_pressure >= 0,
                 f"background_pressure={self.background_pressure} must be a finite number >= 0")
        _require(not (self.background_pressure > 0 and self.free_surface),
                 "background_pressure > 0 needs free_surface=False (a free surface's pressure "
                 "is zero)")
        _require(self.vorticity_order in VORTICITY_ORDERS,
                 f"vorticity_order={self.vorticity_order!r} must be one of {VORTICITY_ORDERS}")
        _require(self.stencil in (1, 2), f"stencil={self.stencil} must be 1 or 2")
        _require(isinstance(self.sort_interval, int) and self.sort_interval >= 1,
                 f"sort_interval={self.sort_interval} must be an integer >= 1")
        _require(isinstance(self.box, Box), f"box={self.box!r} must be a hybrid.sph.neighbours.Box")
        radius = self.radius
        minimum = (2 + 1 / self.stencil) * radius
        if self.box.periodic_x:
            _require(self.box.length_x >= minimum,
                     f"box: periodic length_x={self.box.length_x} must be >= {minimum:g} "
                     f"((2 + 1/stencil) kernel radii)")
        if self.box.periodic_y:
            _require(self.box.length_y >= minimum,
                     f"box: periodic length_y={self.box.length_y} must be >= {minimum:g} "
                     f"((2 + 1/stencil) kernel radii)")
        if self.fixed_dt is not None:
            limit = self.dt_limit(self.velocity_scale, 0.0, CFL_MAX_STABLE)
            _require(math.isfinite(self.fixed_dt) and 0 < self.fixed_dt <= limit,
                     f"fixed_dt={self.fixed_dt} must be in (0, {limit:.6g}] (stability limit at "
                     f"cfl={CFL_MAX_STABLE}, velocity_scale={self.velocity_scale})")

    @property
    def difference_below(self) -> float:
        """The pressure (plus the background's) below which a particle's pressure sum takes
        the difference form (:func:`hybrid.sph.rhs_kernels.rhs_pass`)."""
        if self.pressure_gradient != "sum":
            return math.inf
        return 0.0 if self.tensile_control else -math.inf

    @property
    def h(self) -> float:
        return self.h_over_dx * self.dx

    @property
    def radius(self) -> float:
        return get_kernel(self.kernel).radius(self.h)

    @property
    def kernel_id(self) -> int:
        return get_kernel(self.kernel).kind

    @property
    def viscosity_k(self) -> float:
        """K = 2 (d + 2) nu = 8 nu in 2-D."""
        return 8.0 * self.nu

    def dt_limit(self, max_speed: float, max_acceleration: float, cfl: float | None = None) -> float:
        """``min(cfl h / (c0 + U), 0.125 h^2 / nu, 0.25 sqrt(h / a))``."""
        cfl = self.cfl if cfl is None else cfl
        h = self.h
        dt = cfl * h / (self.c0 + max_speed)
        diffusivity = max(self.nu, 0.5 * self.bulk_viscosity)
        if diffusivity > 0:
            dt = min(dt, VISCOUS_DT_FACTOR * h * h / diffusivity)
        if max_acceleration > 0:
            dt = min(dt, ACCELERATION_DT_FACTOR * math.sqrt(h / max_acceleration))
        return dt

    def as_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["gravity"] = list(self.gravity)
        if self.delta_surface_taper is not None:
            out["delta_surface_taper"] = list(self.delta_surface_taper)
        return out
