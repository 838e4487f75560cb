"""The declaration of a hybrid case: domain, boundaries, fluid, regions (see docs/decisions.md,
section "Scenes").

A :class:`Scene` says what the flow is and which solver takes which part of it; nothing in
it is derived. :meth:`Scene.check` refuses a scene that cannot work, before any work, with
an error naming the region, the boundary and the number; :meth:`Scene.build` derives the
particles, cells, bands, fringes and the coupling (:mod:`hybrid.setup.derive`) and returns
a :class:`~hybrid.simulation.case.Case`.

Boundary parts name a piece of the domain's outline (:class:`Edge`) or a wall body inside
the fluid (:class:`Body`) and give it a condition: :class:`NoSlip`, :class:`FreeSlip`,
:class:`FreeSurface`, :class:`Velocity` (prescribed, possibly time-dependent),
:class:`Outflow` or :class:`Periodic`. Regions are solved by one solver each: :class:`SPH`,
:class:`FV` or :class:`Analytic`. Two regions that share a piece of outline are coupled
across it (an interface); regions may not overlap otherwise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from hybrid.setup.shapes import Rectangle, Shape

VelocityField = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
ScalarField = Callable[[np.ndarray, np.ndarray], np.ndarray]

MIN_OVERLAP_LENGTHS = 0.13
"""Least distance between an SPH interface and the FV fringe beyond it, in the scene's
length scale (the wavelength of a wave): the exchange loop across the overlap grows below
it (see docs/decisions.md, "The SPH interface and the FV fringe are at least 0.13
wavelengths apart")."""


class SceneError(ValueError):
    """A scene that cannot be built; the message names the region, boundary and number."""


# -- boundary conditions ----------------------------------------------------------------------
@dataclass(frozen=True)
class NoSlip:
    """A wall at rest, no slip (the fluid's velocity vanishes on it)."""

    kind: str = "no-slip"


@dataclass(frozen=True)
class FreeSlip:
    """A wall with zero normal velocity and zero shear."""

    kind: str = "free-slip"


@dataclass(frozen=True)
class FreeSurface:
    """A free surface at rest on the outline; ``excursion`` is how far it moves from there
    (an FV block must stay below it by that much and half a cell)."""

    excursion: float = 0.0
    kind: str = "free-surface"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.excursion) and self.excursion >= 0):
            raise SceneError(f"FreeSurface: excursion={self.excursion!r} must be a finite number >= 0")


@dataclass(frozen=True)
class Velocity:
    """A prescribed velocity ``velocity(x, y, t) -> (u, v)``: an inflow, or a moving wall
    (its tangential part)."""

    velocity: Callable[[np.ndarray, np.ndarray, float], tuple[Any, Any]]
    kind: str = "velocity"


@dataclass(frozen=True)
class Outflow:
    """Zero normal gradient of the velocity and the reference ``pressure``; a sponge of
    ``sponge_length`` damps the velocity along the edge before it at up to ``sponge_rate``
    (:class:`hybrid.fv.boundary.Outflow`)."""

    pressure: float = 0.0
    sponge_length: float = 0.0
    sponge_rate: float = 0.0
    kind: str = "outflow"


@dataclass(frozen=True)
class Periodic:
    """The edge is glued to the opposite one (the scene's ``periodic`` names the axis)."""

    kind: str = "periodic"


Condition = NoSlip | FreeSlip | FreeSurface | Velocity | Outflow | Periodic
WALL_CONDITIONS = (NoSlip, FreeSlip, Velocity)


@dataclass(frozen=True)
class Edge:
    """The straight piece of the domain's outline at ``x = value`` or ``y = value`` (give
    one), optionally limited to ``span`` = (from, to) along the other axis."""

    x: float | None = None
    y: float | None = None
    span: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if (self.x is None) == (self.y is None):
            raise SceneError(f"Edge(x={self.x!r}, y={self.y!r}): give exactly one of x and y")
        if self.span is not None:
            lo, hi = (float(v) for v in self.span)
            if not hi > lo:
                raise SceneError(f"Edge: span={self.span!r} must be (from, to) with from < to")
            object.__setattr__(self, "span", (lo, hi))

    @property
    def axis(self) -> str:
        """The axis the edge is normal to."""
        return "x" if self.x is not None else "y"

    @property
    def value(self) -> float:
        return float(self.x if self.x is not None else self.y)


@dataclass(frozen=True)
class Body:
    """A solid body inside the fluid, bounded by the outline of ``shape``."""

    shape: Shape


@dataclass(frozen=True)
class BoundaryPart:
    """A named piece of boundary (``where``: an :class:`Edge` or a :class:`Body`) and its
    condition."""

    name: str
    where: Edge | Body
    condition: Condition

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name):
            raise SceneError(f"BoundaryPart: name={self.name!r} must be a non-empty string")
        if not isinstance(self.where, (Edge, Body)):
            raise SceneError(f"boundary {self.name!r}: where={self.where!r} must be an Edge or a Body")
        if not isinstance(self.condition, (NoSlip, FreeSlip, FreeSurface, Velocity, Outflow, Periodic)):
            raise SceneError(f"boundary {self.name!r}: condition={self.condition!r} must be one of "
                             "NoSlip, FreeSlip, FreeSurface, Velocity, Outflow, Periodic")


# -- the fluid --------------------------------------------------------------------------------
@dataclass(frozen=True)
class InitialState:
    """The state at t = 0: ``velocity(x, y) -> (u, v)`` (None: at rest) and ``pressure``
    ``"hydrostatic"`` (under the free surface, or the domain's top; the SPH then settles
    the still water for ``settle_time`` with the velocity damped at ``settle_damping``
    before the velocity is put on) or a callable ``(x, y) -> p`` (total pressure). The SPH's
    hydrostatic column is the weakly compressible rest state (``hydrostatic="exact"``) or
    ``-rho0 g y`` (``"linear"``, see :mod:`hybrid.setup.hydrostatic`)."""

    velocity: VelocityField | None = None
    pressure: str | ScalarField = "hydrostatic"
    settle_time: float = 2.0
    settle_damping: float = 5.0
    hydrostatic: str = "exact"

    def __post_init__(self) -> None:
        if self.velocity is not None and not callable(self.velocity):
            raise SceneError(f"InitialState: velocity={self.velocity!r} must be a callable (x, y) -> (u, v)")
        if not (self.pressure == "hydrostatic" or callable(self.pressure)):
            raise SceneError(f"InitialState: pressure={self.pressure!r} must be 'hydrostatic' or a "
                             "callable (x, y) -> p")
        if not (math.isfinite(self.settle_time) and self.settle_time >= 0):
            raise SceneError(f"InitialState: settle_time={self.settle_time!r} must be a finite number >= 0")
        if self.hydrostatic not in ("exact", "linear"):
            raise SceneError(f"InitialState: hydrostatic={self.hydrostatic!r} must be 'exact' or 'linear'")
        if not (math.isfinite(self.settle_damping) and self.settle_damping > 0):
            raise SceneError(f"InitialState: settle_damping={self.settle_damping!r} must be a finite number > 0")


@dataclass(frozen=True)
class Fluid:
    """The fluid: density ``rho0``, viscosity ``nu`` or ``re`` (Re = U L / nu with the scales
    ``velocity_scale`` U and ``length_scale`` L), ``gravity`` (sets the hydrostatic
    pressure) and a ``body_force`` (drives the flow, no hydrostatic part), both per unit
    mass; ``initial`` the state at t = 0. U also sets the SPH sound speed (c0 >= 10 U)."""

    rho0: float = 1.0
    nu: float | None = None
    re: float | None = None
    velocity_scale: float = 1.0
    length_scale: float = 1.0
    gravity: tuple[float, float] = (0.0, 0.0)
    body_force: tuple[float, float] = (0.0, 0.0)
    initial: InitialState = field(default_factory=InitialState)

    def __post_init__(self) -> None:
        for name in ("rho0", "velocity_scale", "length_scale"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise SceneError(f"Fluid: {name}={value!r} must be a finite number > 0")
        if (self.nu is None) == (self.re is None):
            raise SceneError(f"Fluid: give exactly one of nu and re (got nu={self.nu!r}, re={self.re!r})")
        if self.nu is not None and not (math.isfinite(self.nu) and self.nu > 0):
            raise SceneError(f"Fluid: nu={self.nu!r} must be a finite number > 0")
        if self.re is not None and not (math.isfinite(self.re) and self.re > 0):
            raise SceneError(f"Fluid: re={self.re!r} must be a finite number > 0")
        for name in ("gravity", "body_force"):
            value = tuple(float(v) for v in getattr(self, name))
            if len(value) != 2 or not all(math.isfinite(v) for v in value):
                raise SceneError(f"Fluid: {name}={getattr(self, name)!r} must be two finite numbers")
            object.__setattr__(self, name, value)
        if not isinstance(self.initial, InitialState):
            raise SceneError(f"Fluid: initial={self.initial!r} must be an InitialState")

    @property
    def viscosity(self) -> float:
        """nu, given or ``U L / Re``."""
        return float(self.nu) if self.nu is not None else self.velocity_scale * self.length_scale / float(self.re)

    @property
    def acceleration(self) -> tuple[float, float]:
        """Gravity and body force together, what the solvers integrate."""
        return (self.gravity[0] + self.body_force[0], self.gravity[1] + self.body_force[1])


# -- regions ----------------------------------------------------------------------------------
def _check_name(kind: str, name: Any) -> None:
    if not (isinstance(name, str) and name):
        raise SceneError(f"{kind}: name={name!r} must be a non-empty string")


def _check_shape(kind: str, name: str, shape: Any) -> None:
    if not isinstance(shape, Shape):
        raise SceneError(f"{kind} region {name!r}: shape={shape!r} must be a Shape")


BODY_WALLS = ("auto", "fitted", "lattice")
"""How an SPH region places a wall body's particles (:class:`SPH`, ``body_walls``)."""


@dataclass(frozen=True)
class SPH:
    """A region solved by SPH: particles of spacing ``dx`` (the lattice of the whole domain,
    so regions of one spacing share it), ``kernel`` at ``h_over_dx``. ``band_width`` of its
    interface bands (default the kernel radius plus ``band_margin``); ``c0`` (default
    ``10 max(U, sqrt(|g| d))``, d the depth of the region's water and band under the
    surface); ``manage_filling`` of the bands (default: on, unless the interface spans a
    whole period, where no net flux can pass); ``disorder`` displaces the fluid lattice at
    random (``seed``) by up to that many spacings and ``packing``
    (:class:`~hybrid.interfaces.packing.PackingParameters`) then relaxes it, walls held;
    ``tangential_shifting`` keeps the particle shift of the fluid within a kernel radius of
    an interface along it (:meth:`~hybrid.interfaces.bands.InterfaceBands.shift_normals`);
    ``body_walls``: the wall bodies' particles, ``"fitted"`` (layers parallel to the outline,
    :meth:`~hybrid.setup.shapes.Shape.fitted_layers`), ``"lattice"`` (the lattice's points
    inside the body, a staircase) or ``"auto"`` (fitted where the body's shape offers them;
    see docs/decisions.md, "Wall particles fitted to a body"); ``inflow_pressure`` of the
    bands' ghosts where the flow enters the region
    (:data:`~hybrid.coupling.inflow_pressure.INFLOW_PRESSURES`); ``options`` go to
    :class:`~hybrid.sph.model.SPHParameters` (``cfl``, ``shifting``, ``delta``, ...)."""

    name: str
    shape: Shape
    dx: float
    kernel: str = "wendland_c2"
    h_over_dx: float = 2.0
    band_width: float | None = None
    band_margin: float = 0.0
    c0: float | None = None
    manage_filling: bool | None = None
    fill_threshold: float = 0.03
    disorder: float = 0.0
    packing: Any = None
    seed: int = 0
    tangential_shifting: bool = False
    body_walls: str = "auto"
    inflow_pressure: str = "external"
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_name("SPH", self.name)
        if not isinstance(self.tangential_shifting, bool):
            raise SceneError(f"SPH region {self.name!r}: tangential_shifting={self.tangential_shifting!r} "
                             "must be True or False")
        from hybrid.coupling.inflow_pressure import INFLOW_PRESSURES

        if self.inflow_pressure not in INFLOW_PRESSURES:
            raise SceneError(f"SPH region {self.name!r}: inflow_pressure={self.inflow_pressure!r} must be one of "
                             f"{list(INFLOW_PRESSURES)}")
        if self.body_walls not in BODY_WALLS:
            raise SceneError(f"SPH region {self.name!r}: body_walls={self.body_walls!r} must be one of "
                             f"{sorted(BODY_WALLS)}")
        if not (math.isfinite(self.disorder) and 0 <= self.disorder < 0.5):
            raise SceneError(f"SPH region {self.name!r}: disorder={self.disorder!r} must be in [0, 0.5) (spacings)")
        _check_shape("SPH", self.name, self.shape)
        if not (isinstance(self.dx, (int, float)) and math.isfinite(self.dx) and self.dx > 0):
            raise SceneError(f"SPH region {self.name!r}: dx={self.dx!r} must be a finite number > 0")
        from hybrid.sph.kernels import get_kernel

        try:
            low, high = get_kernel(self.kernel).h_over_dx_range
        except ValueError as error:
            raise SceneError(f"SPH region {self.name!r}: {error}") from None
        if not low <= float(self.h_over_dx) <= high:
            raise SceneError(f"SPH region {self.name!r}: h_over_dx={self.h_over_dx!r} is outside "
                             f"[{low}, {high}] for kernel {self.kernel!r}")
        if self.band_width is not None and not (math.isfinite(self.band_width) and self.band_width > 0):
            raise SceneError(f"SPH region {self.name!r}: band_width={self.band_width!r} must be > 0")
        if not (math.isfinite(self.band_margin) and self.band_margin >= 0):
            raise SceneError(f"SPH region {self.name!r}: band_margin={self.band_margin!r} must be >= 0")
        reserved = {"dx", "c0", "velocity_scale", "nu", "rho0", "gravity", "box", "kernel",
                    "h_over_dx", "free_surface"} & set(self.options)
        if reserved:
            raise SceneError(f"SPH region {self.name!r}: options {sorted(reserved)} are derived from "
                             "the scene or set by the region's own fields")

    @property
    def inflow_pressure_rule(self):
        """What the bands take as their ``inflow_pressure`` (None: the external pressure)."""
        from hybrid.coupling.inflow_pressure import mirrored_pressure

        return mirrored_pressure if self.inflow_pressure == "extrapolated" else None

    @property
    def radius(self) -> float:
        """The kernel radius."""
        from hybrid.sph.kernels import get_kernel

        return get_kernel(self.kernel).radius(float(self.h_over_dx) * self.dx)

    @property
    def band(self) -> float:
        return float(self.band_width) if self.band_width is not None else self.radius + self.band_margin


@dataclass(frozen=True)
class FV:
    """A region solved by the finite-volume layout with square cells of ``cell_size``.

    Across an interface with an SPH region the block reaches into the SPH water by the
    ``overlap`` (default: a kernel radius plus one cell, and at least
    :data:`MIN_OVERLAP_LENGTHS` length scales, in whole cells) and then ``fringe_rows``
    cells fed by the SPH. ``refinement`` r > 1 puts a block of r times finer cells over the
    band, the overlap and the fringe, from ``fine_margin`` coarse cells below the band
    (horizontal interfaces). ``max_dt`` caps the FV step, ``cfl`` its convective CFL;
    ``options`` go to :class:`~hybrid.fv.layout.FVLayout`."""

    name: str
    shape: Shape
    cell_size: float
    overlap: float | None = None
    fringe_rows: int = 1
    refinement: int = 1
    fine_margin: int = 4
    max_dt: float | None = None
    cfl: float = 0.5
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_name("FV", self.name)
        _check_shape("FV", self.name, self.shape)
        if not (isinstance(self.cell_size, (int, float)) and math.isfinite(self.cell_size) and self.cell_size > 0):
            raise SceneError(f"FV region {self.name!r}: cell_size={self.cell_size!r} must be a finite number > 0")
        for label, value, least in (("fringe_rows", self.fringe_rows, 1), ("refinement", self.refinement, 1),
                                    ("fine_margin", self.fine_margin, 3)):
            if isinstance(value, bool) or int(value) != value or value < least:
                raise SceneError(f"FV region {self.name!r}: {label}={value!r} must be an integer >= {least}")
        if not 1 <= self.refinement <= 4:
            raise SceneError(f"FV region {self.name!r}: refinement={self.refinement!r} must be an integer in [1, 4]")
        if self.overlap is not None and not (math.isfinite(self.overlap) and self.overlap > 0):
            raise SceneError(f"FV region {self.name!r}: overlap={self.overlap!r} must be a finite number > 0")
        if self.max_dt is not None and not (math.isfinite(self.max_dt) and self.max_dt > 0):
            raise SceneError(f"FV region {self.name!r}: max_dt={self.max_dt!r} must be a finite number > 0")
        if not (math.isfinite(self.cfl) and 0 < self.cfl <= 1):
            raise SceneError(f"FV region {self.name!r}: cfl={self.cfl!r} must be in (0, 1]")


@dataclass(frozen=True)
class Analytic:
    """A region whose flow is known: ``solution`` is any
    :class:`~hybrid.protocol.ExternalSolution` (``sample(x, y, t) -> FieldSample``)."""

    name: str
    shape: Shape
    solution: Any

    def __post_init__(self) -> None:
        _check_name("Analytic", self.name)
        _check_shape("Analytic", self.name, self.shape)
        if not callable(getattr(self.solution, "sample", None)):
            raise SceneError(f"Analytic region {self.name!r}: solution={self.solution!r} has no "
                             "sample(x, y, t) method (an ExternalSolution)")


Region = SPH | FV | Analytic
AXES = ("x", "y")


SPH_PAIR_OPTIONS = ("max_substeps", "extrapolate_fine", "mls_order", "refit_shift")
"""The options of two coupled SPH regions a scene may set (``Scene.coupling``)."""

SPH_FV_OPTIONS = ("mls_order", "coupling_iterations", "coupling_tolerance", "pressure_level", "ghost_order",
                  "relative_pressure", "coupling_acceleration", "coupling_reuse", "coupling_norm")
"""The options of an SPH-FV pair a scene may set (``Scene.coupling``, given to
:class:`~hybrid.coupling.sph_fv.CoupledSPHFV`; unset, the coupling chooses them)."""


@dataclass(frozen=True)
class Scene:
    """A whole case: the fluid ``domain`` (a rectangle, or a rectangle cut by a level), the
    axes it is ``periodic`` along ("", "x", "y" or "xy"), its named ``boundaries``, the
    ``fluid`` and the ``regions``; ``time_coupling`` of an SPH-FV pair
    (:data:`hybrid.coupling.sph_fv.TIME_COUPLINGS`, or None: the coupling chooses it from
    whether flow crosses the interface, see docs/decisions.md, "SPH-FV time coupling");
    ``coupling``: the coupling's options, of two SPH regions (:data:`SPH_PAIR_OPTIONS`, given
    to :class:`~hybrid.coupling.sph_sph.CoupledSPH`) or of an SPH-FV pair
    (:data:`SPH_FV_OPTIONS`)."""

    domain: Shape
    fluid: Fluid
    regions: tuple[Region, ...]
    boundaries: tuple[BoundaryPart, ...] = ()
    periodic: str = ""
    time_coupling: str | None = None
    name: str = "scene"
    coupling: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "regions", tuple(self.regions))
        object.__setattr__(self, "boundaries", tuple(self.boundaries))
        if not isinstance(self.domain, Shape) or self.domain.as_rectangle() is None:
            raise SceneError(f"Scene: domain={self.domain!r} must be a Rectangle (or a Rectangle cut by "
                             "a Level); other outlines are declared as bodies inside it")
        if not isinstance(self.fluid, Fluid):
            raise SceneError(f"Scene: fluid={self.fluid!r} must be a Fluid")
        if not isinstance(self.periodic, str) or set(self.periodic) - set(AXES):
            raise SceneError(f"Scene: periodic={self.periodic!r} must be '', 'x', 'y' or 'xy'")
        if not self.regions:
            raise SceneError("Scene: regions is empty; give at least one SPH, FV or Analytic region")
        for k, region in enumerate(self.regions):
            if not isinstance(region, (SPH, FV, Analytic)):
                raise SceneError(f"Scene: regions[{k}]={region!r} must be an SPH, FV or Analytic region")
        known = list(dict.fromkeys(SPH_PAIR_OPTIONS + SPH_FV_OPTIONS))
        unknown = sorted(set(self.coupling) - set(known))
        if unknown:
            raise SceneError(f"Scene: coupling has unknown options {unknown}; allowed {known}")

    @property
    def box(self) -> Rectangle:
        """The domain's rectangle."""
        return self.domain.as_rectangle()  # type: ignore[return-value]

    def region(self, name: str) -> Region:
        for region in self.regions:
            if region.name == name:
                return region
        raise SceneError(f"no region {name!r}; the regions are {[r.name for r in self.regions]}")

    def boundary(self, name: str) -> BoundaryPart:
        for part in self.boundaries:
            if part.name == name:
                return part
        raise SceneError(f"unknown boundary {name!r}; the boundaries are {[b.name for b in self.boundaries]}")

    def check(self) -> None:
        """Refuse a scene that cannot work (:mod:`hybrid.setup.checks`), before any work."""
        from hybrid.setup.checks import check_scene

        check_scene(self)

    def build(self, name: str | None = None, parameters: Mapping[str, Any] | None = None,
              report: Any = None, stop_time: float | None = None):
        """Check the scene, derive its models (:mod:`hybrid.setup.derive`) and return the
        :class:`~hybrid.simulation.case.Case`."""
        from hybrid.setup.derive import derive_model
        from hybrid.simulation.case import Case

        self.check()
        model = derive_model(self)
        return Case(name=name or self.name, model=model, parameters=dict(parameters or {}),
                    scene=self, report=report, stop_time=stop_time)
