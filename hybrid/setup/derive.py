"""From a checked :class:`~hybrid.setup.scene.Scene` to the models that run it.

What is derived, so that a user does not (see docs/decisions.md, section "Scenes"):

* the particle lattice of an SPH region: the domain's lattice of its spacing
  (:func:`~hybrid.setup.plan.lattice_of`), cut to the region and, across each interface, a
  band plus a frozen layer beyond it; wall particles in ``ceil(R / dy)`` rows behind every
  wall the region touches;
* the hydrostatic start (``exact`` under the free surface) and, with gravity, the settling
  of the still water of the whole domain before the region is cut from it
  (:mod:`hybrid.setup.hydrostatic`);
* the SPH sound speed ``10 max(U, sqrt(|g| d))`` with d the depth of the region's water and
  band under the surface;
* the interfaces: each side of an SPH region shared with another region, moved to a lattice
  line, oriented with the SPH water on its right, its band (the kernel radius plus the
  region's ``band_margin``) fed by the neighbour; seeding and packing unless the interface
  spans a whole period (no net flux can cross it);
* the FV blocks: the FV region reaches across each SPH interface by the overlap and then its
  fringe rows, fed by the SPH (an FV block spanning a whole period keeps one block and the
  SPH region cuts a hole in it: the cells past the fringe are external and unused); an
  optional finer block over the band, overlap and fringe;
* the coupled model, its time coupling (the SPH sub-cycles inside each FV step) and the
  region test that splits the diagnostics between the solvers.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from hybrid.protocol import FieldSample
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.setup.hydrostatic import hydrostatic_pressure, settled_tank
from hybrid.setup.plan import bodies as plan_bodies
from hybrid.setup.plan import (INTERFACE_NAMES, SIDE_AXIS, SIDES, Lattice, RegionEdge,
                               free_surface_level, fv_regions, lattice_of,
                               overlap_cells, rectangle_of, region_edges, side_condition,
                               snapped_rectangle, sph_regions)
from hybrid.setup.scene import (FV, SPH, WALL_CONDITIONS, Analytic, FreeSlip, NoSlip, Outflow, Scene,
                                SceneError, Velocity)
from hybrid.setup.shapes import Rectangle
from hybrid.sph.model import MACH_FACTOR, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

CHIMERA_ROWS = 6
"""Coarse cells by which the bulk FV block reaches into a finer one: room for both
fringes' biquadratic donor stencils; a wider overlap also takes fewer Schwarz sweeps a step
(validation/RESULTS.md, "Standing wave, SPH coupled with FV", the finer FV block)."""


# -- the initial state ------------------------------------------------------------------------
def initial_velocity(scene: Scene, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    velocity = scene.fluid.initial.velocity
    if velocity is None:
        return np.zeros_like(x, dtype=float), np.zeros_like(x, dtype=float)
    u, v = velocity(x, y)
    return (np.broadcast_to(np.asarray(u, float), np.shape(x)),
            np.broadcast_to(np.asarray(v, float), np.shape(x)))


def _surface(scene: Scene) -> float:
    level = free_surface_level(scene)
    return level[0] if level is not None else scene.box.y1


def incompressible_pressure(scene: Scene) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The FV's initial (total) pressure: the declared callable, or the hydrostatic column
    ``-rho0 g (y - y_s)`` under the surface (the domain's top without one)."""
    pressure = scene.fluid.initial.pressure
    if callable(pressure):
        return pressure
    rho0, (gx, gy) = scene.fluid.rho0, scene.fluid.gravity
    surface = _surface(scene)

    def hydrostatic(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        p = -rho0 * -gy * (np.asarray(y, float) - surface)
        return p + rho0 * gx * (np.asarray(x, float) - scene.box.x0) if gx else p

    return hydrostatic


def sph_pressure(scene: Scene, c0: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The SPH's initial pressure: the declared callable or the exact weakly compressible
    column (:func:`~hybrid.setup.hydrostatic.hydrostatic_pressure`)."""
    pressure = scene.fluid.initial.pressure
    if callable(pressure):
        return np.broadcast_to(np.asarray(pressure(x, y), float), np.shape(x)).copy()
    gy = scene.fluid.gravity[1]
    if gy == 0.0:
        return np.zeros(np.shape(x))
    surface = _surface(scene)
    return hydrostatic_pressure(y - surface if surface else y, scene.fluid.rho0, -gy, c0,
                                scene.fluid.initial.hydrostatic)


class InitialField:
    """The declared initial state as an external solution (pressure from the SPH's state
    equation side): what a band holds until the coupling hands it the neighbour's field."""

    def __init__(self, scene: Scene, c0: float) -> None:
        self.scene = scene
        self.c0 = float(c0)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        x, y = np.asarray(x, float), np.asarray(y, float)
        u, v = initial_velocity(self.scene, x, y)
        return FieldSample(sph_pressure(self.scene, self.c0, x, y), np.array(u), np.array(v))


# -- SPH regions ------------------------------------------------------------------------------
def sph_depth(scene: Scene, region: SPH) -> float:
    """The depth of the region's water and band under the free surface (the domain's top
    without one), from the declared shape, at most the domain's depth."""
    rect = rectangle_of(region)
    box = scene.box
    bottom = rect.y0 if abs(rect.y0 - box.y0) <= 1e-9 * (box.y1 - box.y0) else rect.y0 - region.band
    return min(box.y1 - box.y0, _surface(scene) - bottom)


def sound_speed(scene: Scene, region: SPH) -> float:
    """``c0``: declared, or ``10 max(U, sqrt(|g| d))`` (Mach number at most 0.1)."""
    if region.c0 is not None:
        return float(region.c0)
    g = math.hypot(*scene.fluid.gravity)
    return MACH_FACTOR * max(scene.fluid.velocity_scale, math.sqrt(g * sph_depth(scene, region)))


def sph_box(scene: Scene, rect: Rectangle) -> Box:
    """The SPH model's periodicity: along a periodic axis of the scene the region spans."""
    box = scene.box
    periodic_x = "x" in scene.periodic and rect.x0 == box.x0 and rect.x1 == box.x1
    periodic_y = "y" in scene.periodic and rect.y0 == box.y0 and rect.y1 == box.y1
    return Box(box.x0 if periodic_x else None, box.x1 if periodic_x else None,
               box.y0 if periodic_y else None, box.y1 if periodic_y else None,
               periodic_x=periodic_x, periodic_y=periodic_y)


def _wall_layers(radius: float, spacing: float) -> int:
    return int(math.ceil(radius / spacing - 1e-9))


def _wall_points(scene: Scene, lattice: Lattice, layers: tuple[int, int],
                 keep_x: tuple[float, float], keep_y: tuple[float, float],
                 touched: set[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wall particles behind the walls in ``touched`` (rows nearest the wall first), over the
    kept range along each wall; the bottom and top walls take the corners."""
    xs_all = lattice.x0 + (np.arange(lattice.nx) + 0.5) * lattice.dx
    ys_all = lattice.y0 + (np.arange(lattice.ny) + 0.5) * lattice.dy
    box = scene.box
    lay_y, lay_x = layers
    walls = {side for side in SIDES if isinstance(side_condition(scene, side), WALL_CONDITIONS)}
    xs = xs_all[(xs_all > keep_x[0]) & (xs_all < keep_x[1])]
    extra_left = -(np.arange(lay_x)[::-1] + 0.5) * lattice.dx + box.x0 if "left" in walls & touched else np.empty(0)
    extra_right = box.x1 + (np.arange(lay_x) + 0.5) * lattice.dx if "right" in walls & touched else np.empty(0)
    xs_corner = np.concatenate([extra_left, xs, extra_right])
    ys = ys_all[(ys_all > keep_y[0]) & (ys_all < keep_y[1])]
    px, py, flag = [], [], []
    for side in ("bottom", "top", "left", "right"):
        if side not in walls & touched:
            continue
        slip = int(isinstance(side_condition(scene, side), FreeSlip))
        if side in ("bottom", "top"):
            sign, edge = (-1.0, box.y0) if side == "bottom" else (1.0, box.y1)
            rows = edge + sign * (np.arange(lay_y) + 0.5) * lattice.dy
            gx, gy = np.meshgrid(xs_corner, rows)
        else:
            sign, edge = (-1.0, box.x0) if side == "left" else (1.0, box.x1)
            columns = edge + sign * (np.arange(lay_x) + 0.5) * lattice.dx
            gy, gx = np.meshgrid(ys, columns)
        px.append(gx.ravel())
        py.append(gy.ravel())
        flag.append(np.full(gx.size, slip, np.int8))
    if not px:
        return np.empty(0), np.empty(0), np.empty(0, np.int8)
    return np.concatenate(px), np.concatenate(py), np.concatenate(flag)



def _bodies_split(scene: Scene, x: np.ndarray, y: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lattice points inside wall bodies: (fluid, body wall, free-slip flag). A point inside
    a body is a wall particle when within ``depth`` of the outline (the kernel's reach),
    else dropped."""
    fluid = np.ones(x.shape, bool)
    wall = np.zeros(x.shape, bool)
    slip = np.zeros(x.shape, np.int8)
    for part in plan_bodies(scene):
        shape = part.where.shape
        inside = shape.contains(x, y)
        near = np.zeros(x.shape, bool)
        for angle in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
            for reach in (0.5 * depth, depth):
                near |= ~shape.contains(x + reach * math.cos(angle), y + reach * math.sin(angle))
        fluid &= ~inside
        wall |= inside & near
        slip[inside & near] = int(isinstance(part.condition, FreeSlip))
    return fluid, wall & ~fluid, slip

@dataclass
class SPHPart:
    """An SPH region as derived: its model, bands, snapped rectangle and edges."""

    region: SPH
    model: SPHModel
    bands: InterfaceBands | None
    rect: Rectangle
    edges: list[RegionEdge]
    lattice: Lattice


def sph_parameters(scene: Scene, region: SPH, rect: Rectangle, c0: float, **changes: Any) -> SPHParameters:
    options = dict(region.options)
    options.update(changes)
    options.setdefault("free_surface", free_surface_level(scene) is not None and rect.y1 == scene.box.y1)
    return SPHParameters(dx=region.dx, c0=c0, velocity_scale=scene.fluid.velocity_scale,
                         nu=scene.fluid.viscosity, rho0=scene.fluid.rho0,
                         gravity=scene.fluid.acceleration, box=sph_box(scene, rect),
                         kernel=region.kernel, h_over_dx=float(region.h_over_dx), **options)


def _keep_range(rect: Rectangle, edges: list[RegionEdge], reach: float) -> tuple[tuple[float, float], tuple[float, float]]:
    margin = {e.side: (reach if e.is_interface else math.inf) for e in edges}
    return ((rect.x0 - margin["left"], rect.x1 + margin["right"]),
            (rect.y0 - margin["bottom"], rect.y1 + margin["top"]))


def build_sph(scene: Scene, region: SPH) -> SPHPart:
    """The particles of one SPH region at the declared initial state (module docstring)."""
    rect = snapped_rectangle(scene, region)
    edges = region_edges(scene, region, rect)
    lattice = lattice_of(scene, region.dx)
    c0 = sound_speed(scene, region)
    params = sph_parameters(scene, region, rect, c0)
    radius = params.radius
    reach = region.band + radius  # the band and the frozen layer behind it
    keep_x, keep_y = _keep_range(rect, edges, reach)
    touched = {e.side for e in edges if e.condition is not None}
    layers = (_wall_layers(radius, lattice.dy), _wall_layers(radius, lattice.dx))
    xs = lattice.x0 + (np.arange(lattice.nx) + 0.5) * lattice.dx
    ys = lattice.y0 + (np.arange(lattice.ny) + 0.5) * lattice.dy
    volume = lattice.dx * lattice.dy
    rho0 = scene.fluid.rho0
    initial = scene.fluid.initial
    if initial.pressure == "hydrostatic" and scene.fluid.gravity != (0.0, 0.0):
        # the whole domain's still water settles; the region is cut from it
        fx, fy = (a.ravel() for a in np.meshgrid(xs, ys))
        wx, wy, wflag = _wall_points(scene, lattice, layers, (-math.inf, math.inf), (-math.inf, math.inf),
                                     set(SIDES))
        in_fluid, in_body, body_slip = _bodies_split(scene, fx, fy, max(layers) * max(lattice.dx, lattice.dy))
        wx, wy = np.concatenate([wx, fx[in_body]]), np.concatenate([wy, fy[in_body]])
        wflag = np.concatenate([wflag, body_slip[in_body]])
        fx, fy = fx[in_fluid], fy[in_fluid]
        settle_params = sph_parameters(scene, region, rect, c0, shifting=False,
                                       free_surface=free_surface_level(scene) is not None, fixed_dt=None)
        settle_params = SPHParameters(**{**settle_params.__dict__, "box": sph_box(scene, scene.box)})
        flags = np.concatenate([np.zeros(fx.size, np.int8), wflag])
        tank = settled_tank((np.concatenate([fx, wx]).tobytes(), np.concatenate([fy, wy]).tobytes(),
                             flags.tobytes()), fx.size, volume, _surface(scene), -scene.fluid.gravity[1],
                            tuple(sorted(settle_params.__dict__.items(), key=lambda kv: kv[0])),
                            float(initial.settle_time), float(initial.settle_damping), initial.hydrostatic)
        fluid = tank["kind"] == int(ParticleKind.FLUID)
        inside = (tank["x"] > keep_x[0]) & (tank["x"] < keep_x[1]) & (tank["y"] > keep_y[0]) & (tank["y"] < keep_y[1])
        wall_sides = _wall_side_of(scene, tank["x"], tank["y"])
        wall_kept = ~fluid & ((np.isin(wall_sides, list(touched)) & _along_kept(scene, tank["x"], tank["y"], keep_x, keep_y))
                              | ((wall_sides == "") & inside))
        keep = (fluid & inside) | wall_kept
        arrays = {name: values[keep].copy() for name, values in tank.items()}
    else:
        fx, fy = (a.ravel() for a in np.meshgrid(xs, ys))
        inside = (fx > keep_x[0]) & (fx < keep_x[1]) & (fy > keep_y[0]) & (fy < keep_y[1])
        fx, fy = fx[inside], fy[inside]
        wx, wy, wflag = _wall_points(scene, lattice, layers, keep_x, keep_y, touched)
        in_fluid, in_body, body_slip = _bodies_split(scene, fx, fy, max(layers) * max(lattice.dx, lattice.dy))
        wx, wy = np.concatenate([wx, fx[in_body]]), np.concatenate([wy, fy[in_body]])
        wflag = np.concatenate([wflag, body_slip[in_body]])
        fx, fy = fx[in_fluid], fy[in_fluid]
        if region.disorder > 0 or region.packing is not None:
            fx, fy = _disorder_and_pack(scene, region, params, fx, fy, wx, wy)
        p_fluid = sph_pressure(scene, c0, fx, fy)
        p_wall = sph_pressure(scene, c0, wx, wy)
        rho_fluid = rho0 + p_fluid / (c0 * c0)
        arrays = dict(x=np.concatenate([fx, wx]), y=np.concatenate([fy, wy]),
                      u=np.zeros(fx.size + wx.size), v=np.zeros(fx.size + wx.size),
                      rho=np.concatenate([rho_fluid, rho0 + p_wall / (c0 * c0)]),
                      p=np.concatenate([p_fluid, p_wall]),
                      m=np.concatenate([rho_fluid * volume, np.full(wx.size, rho0 * volume)]),
                      kind=np.concatenate([np.full(fx.size, int(ParticleKind.FLUID), np.int8),
                                           np.full(wx.size, int(ParticleKind.WALL), np.int8)]),
                      free_slip=np.concatenate([np.zeros(fx.size, np.int8), wflag]))
    moving = arrays["kind"] == int(ParticleKind.FLUID)
    u, v = initial_velocity(scene, arrays["x"][moving], arrays["y"][moving])
    arrays["u"][moving] = u
    arrays["v"][moving] = v
    model = SPHModel(Particles.from_arrays(**arrays), params)
    bands = _bands(scene, region, model, rect, edges, lattice, c0)
    return SPHPart(region, model, bands, rect, edges, lattice)


def _disorder_and_pack(scene: Scene, region: SPH, params: SPHParameters, fx: np.ndarray, fy: np.ndarray,
                       wx: np.ndarray, wy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The fluid lattice displaced at random by up to ``region.disorder`` spacings (kept a
    tenth of a spacing inside walls, wrapped along periodic axes) and packed with the walls
    held (:func:`~hybrid.interfaces.packing.pack_particles`)."""
    from hybrid.interfaces.packing import pack_particles

    dx, box = params.dx, scene.box
    if region.disorder > 0:
        rng = np.random.default_rng(region.seed)
        fx = fx + region.disorder * dx * rng.uniform(-1, 1, fx.size)
        fy = fy + region.disorder * dx * rng.uniform(-1, 1, fy.size)
        if "y" not in scene.periodic:
            fy = np.clip(fy, box.y0 + 0.1 * dx, box.y1 - 0.1 * dx)
        if "x" not in scene.periodic:
            fx = np.clip(fx, box.x0 + 0.1 * dx, box.x1 - 0.1 * dx)
    if region.packing is None:
        return fx, fy
    x, y = np.concatenate([fx, wx]), np.concatenate([fy, wy])
    if params.box.periodic_x or params.box.periodic_y:
        params.box.wrap(x, y)
    movable = np.zeros(x.size, bool)
    movable[: fx.size] = True
    pack_particles(x, y, movable, dx, params.h, params.kernel, params.box, region.packing)
    return x[movable], y[movable]


def _wall_side_of(scene: Scene, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Which side's wall a point behind the outline belongs to (bottom/top take corners)."""
    box = scene.box
    side = np.full(x.shape, "", dtype=object)
    side[x < box.x0] = "left"
    side[x > box.x1] = "right"
    side[y < box.y0] = "bottom"
    side[y > box.y1] = "top"
    return side


def _along_kept(scene: Scene, x: np.ndarray, y: np.ndarray, keep_x, keep_y) -> np.ndarray:
    box = scene.box
    inside_x = (x > keep_x[0]) & (x < keep_x[1]) | (x < box.x0) | (x > box.x1)
    inside_y = (y > keep_y[0]) & (y < keep_y[1]) | (y < box.y0) | (y > box.y1)
    return inside_x & inside_y


def interface_boundary(edge: RegionEdge) -> Boundary:
    """The interface line along a side of an SPH rectangle, walked with the SPH water on the
    right (the rectangle's outline clockwise)."""
    a, b = edge.span
    v = edge.value
    points = {"bottom": [(b, v), (a, v)], "top": [(a, v), (b, v)],
              "left": [(v, a), (v, b)], "right": [(v, b), (v, a)]}[edge.side]
    return Boundary(points)


def _bands(scene: Scene, region: SPH, model: SPHModel, rect: Rectangle, edges: list[RegionEdge],
           lattice: Lattice, c0: float) -> InterfaceBands | None:
    interfaces = [e for e in edges if e.is_interface]
    if not interfaces:
        return None
    box = scene.box
    # seeds come from the band only; the domain bounds the band's packing (walls)
    seed_region = (box.x0, box.x1, box.y0, box.y1)
    placeholder = InitialField(scene, c0)
    made = []
    for edge in interfaces:
        neighbour = scene.region(edge.neighbour)
        source = neighbour.solution if isinstance(neighbour, Analytic) else placeholder
        manage = region.manage_filling
        if manage is None:
            manage = not spans_period(scene, edge)
        # named after the analytic region that feeds it, else after the SPH region's side
        name = neighbour.name if isinstance(neighbour, Analytic) else INTERFACE_NAMES[edge.side]
        made.append(Interface(interface_boundary(edge), source, region.band,
                              fill_threshold=region.fill_threshold, manage_filling=manage,
                              seed_region=seed_region, name=name))
    return InterfaceBands(model, made, lattice_origin=(lattice.x0 + 0.5 * lattice.dx,
                                                       lattice.y0 + 0.5 * lattice.dy))


def spans_period(scene: Scene, edge: RegionEdge) -> bool:
    """Whether an interface runs the whole length of a periodic axis: no net flux crosses
    it between a wall-bounded part and the rest, so its band needs no seeding."""
    along = "x" if SIDE_AXIS[edge.side] == "y" else "y"
    if along not in scene.periodic:
        return False
    box = scene.box
    lo, hi = (box.x0, box.x1) if along == "x" else (box.y0, box.y1)
    return edge.span[0] == lo and edge.span[1] == hi


# -- FV regions -------------------------------------------------------------------------------
@dataclass
class FVPart:
    """An FV region as derived: the blocks, the block fed by the SPH and its fringe mask."""

    region: FV
    blocks: list
    fringe_block: str | None
    fringe_mask: np.ndarray | None
    levels: dict[str, float]


def _fv_side(scene: Scene, side: str) -> Any:
    condition = side_condition(scene, side)
    if condition is None:
        return "fringe"
    if isinstance(condition, NoSlip):
        return "no_slip"
    if isinstance(condition, FreeSlip):
        return "free_slip"
    if isinstance(condition, Velocity):
        return condition.velocity
    if isinstance(condition, Outflow):
        from hybrid.fv.boundary import Outflow as FVOutflow

        return FVOutflow(condition.pressure)
    return condition.kind


@dataclass(frozen=True)
class AxisPlan:
    """The FV block along one axis: from ``start`` with ``cells`` cells, and the SPH
    interfaces it reaches across (``fringe_low``: the fringe line below/left of an SPH
    region above/right of it, ``fringe_high`` the other way)."""

    start: float
    cells: int
    length: float
    low_side: str
    high_side: str
    fringe_lines: tuple[tuple[str, float], ...] = ()


def fv_axis_plan(scene: Scene, fv: FV, sph: SPHPart | None, axis: str) -> AxisPlan:
    """How far the FV block reaches along ``axis`` (see the module docstring)."""
    box = scene.box
    h = fv.cell_size
    lo_side, hi_side = ("left", "right") if axis == "x" else ("bottom", "top")
    d_lo, d_hi = (box.x0, box.x1) if axis == "x" else (box.y0, box.y1)
    x0, x1, y0, y1 = fv.shape.bounds()
    f_lo, f_hi = (max(x0, d_lo), min(x1, d_hi)) if axis == "x" else (max(y0, d_lo), min(y1, d_hi))
    crossing = [] if sph is None else [e for e in sph.edges if e.neighbour == fv.name and SIDE_AXIS[e.side] == axis]
    tol = 1e-9 * (d_hi - d_lo)
    spans = f_lo <= d_lo + tol and f_hi >= d_hi - tol
    if spans:
        cells = int(round((d_hi - d_lo) / h))
        lines = []
        for edge in crossing:
            n = overlap_cells(fv, sph.region, scene)
            if edge.side == lo_side:  # the SPH region above (right of) the line: the FV reaches up into it
                k = int(math.ceil((edge.value + n * h - d_lo) / h - 1e-9))
                lines.append(("above", d_lo + k * h))
            else:
                k = int(math.floor((edge.value - n * h - d_lo) / h + 1e-9))
                lines.append(("below", d_lo + k * h))
        return AxisPlan(d_lo, cells, d_hi - d_lo, _fv_side(scene, lo_side), _fv_side(scene, hi_side), tuple(lines))
    if len(crossing) != 1:
        raise SceneError(f"FV region {fv.name!r}: along {axis} it must span the domain or meet one SPH "
                         f"interface ({len(crossing)} found)")
    edge = crossing[0]
    n_overlap = overlap_cells(fv, sph.region, scene)
    if edge.side == hi_side:  # the FV region lies above (right of) the SPH region: counted from its far side
        active = int(math.ceil((f_hi - (edge.value - n_overlap * h)) / h - 1e-9))
        cells = active + int(fv.fringe_rows)
        return AxisPlan(f_hi - cells * h, cells, cells * h, "fringe", _fv_side(scene, hi_side),
                        (("below", f_hi - active * h),))
    start = f_lo
    active = int(math.ceil((edge.value + n_overlap * h - start) / h - 1e-9))
    cells = active + int(fv.fringe_rows)
    return AxisPlan(start, cells, cells * h, _fv_side(scene, lo_side), "fringe", (("above", start + active * h),))


def _fringe_mask(block, sph: SPHPart, lines_x, lines_y) -> np.ndarray:
    """The extended cells of ``block`` past the fringe lines inside the SPH region (the
    periodic ghost entries left out: they are copies)."""
    xc, yc = block.mesh("p")
    rect = sph.rect
    mask = (xc >= rect.x0) & (xc <= rect.x1) & (yc >= rect.y0) & (yc <= rect.y1)
    for direction, line in lines_x:
        mask &= (xc > line) if direction == "above" else (xc < line)
    for direction, line in lines_y:
        mask &= (yc > line) if direction == "above" else (yc < line)
    if block.periodic_x:
        mask[:, 0] = mask[:, -1] = False
    if block.periodic_y:
        mask[0, :] = mask[-1, :] = False
    return mask


def build_fv(scene: Scene, fv: FV, sph: SPHPart | None):
    """The FV layout of one region (module docstring); returns (layout, FVPart)."""
    from hybrid.fv.block import FVBlock
    from hybrid.fv.layout import FVLayout

    h = fv.cell_size
    px = fv_axis_plan(scene, fv, sph, "x")
    py = fv_axis_plan(scene, fv, sph, "y")
    sides = {"left": px.low_side, "right": px.high_side, "bottom": py.low_side, "top": py.high_side}
    levels: dict[str, float] = {}
    blocks = []
    fringe_block, mask = None, None
    if fv.refinement == 1 or sph is None:
        block = FVBlock(fv.name, (px.start, py.start), (px.length, py.length), (px.cells, py.cells), sides)
        blocks.append(block)
        if sph is not None:
            fringe_block, mask = fv.name, _fringe_mask(block, sph, px.fringe_lines, py.fringe_lines)
    else:
        blocks, fringe_block, mask = _refined_blocks(scene, fv, sph, px, py, sides)
    if sph is not None:
        for edge in (e for e in sph.edges if e.neighbour == fv.name):
            if edge.side == "bottom":
                levels.update(sph_interface=edge.value, band_bottom=edge.value - sph.region.band,
                              fringe_level=py.fringe_lines[0][1], fv_top=py.start + py.length)
            elif edge.side == "top":
                levels.update(sph_interface=edge.value, band_top=edge.value + sph.region.band,
                              fringe_level=py.fringe_lines[0][1], fv_bottom=py.start)
            else:
                levels[f"sph_interface_{edge.side}"] = edge.value
        for direction, line in px.fringe_lines:
            levels[f"fringe_{'left' if direction == 'above' else 'right'}"] = line
    acceleration = scene.fluid.acceleration
    layout = FVLayout(blocks, nu=scene.fluid.viscosity, rho0=scene.fluid.rho0,
                      gravity=(acceleration[0], acceleration[1]), cfl=fv.cfl, max_dt=fv.max_dt,
                      **dict(fv.options))
    return layout, FVPart(fv, blocks, fringe_block, mask, levels)


def _refined_blocks(scene: Scene, fv: FV, sph: SPHPart, px: AxisPlan, py: AxisPlan, sides: dict):
    """A bulk block and a block ``refinement`` times finer over the band, the overlap and the
    fringe of a horizontal interface, on the coarse grid's lines; the bulk reaches
    CHIMERA_ROWS coarse cells into the fine block."""
    from hybrid.fv.block import FVBlock

    if not py.fringe_lines or px.fringe_lines or py.fringe_lines[0][0] != "above":
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement} is derived for a horizontal "
                         "SPH interface above the FV region only")
    h, r = fv.cell_size, int(fv.refinement)
    interface = [e for e in sph.edges if e.neighbour == fv.name][0]
    active = int(round((py.fringe_lines[0][1] - py.start) / h))
    band_bottom = interface.value - sph.region.band
    rows_below = int(math.floor((band_bottom - py.start) / h + 1e-9)) - int(fv.fine_margin)
    if rows_below < 3:
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement}: the fine block would start "
                         f"{rows_below} coarse cells above the bottom (at least 3); lower fine_margin or "
                         f"raise the SPH region {sph.region.name!r}")
    if rows_below + CHIMERA_ROWS >= active:
        raise SceneError(f"FV region {fv.name!r}: refinement={fv.refinement}: the bulk block, reaching "
                         f"{CHIMERA_ROWS} coarse cells into the fine one, would pass the fringe level; raise "
                         "fine_margin or refine the cells")
    rows = py.cells - rows_below
    bulk = FVBlock("bulk", (px.start, py.start), (px.length, (rows_below + CHIMERA_ROWS) * h),
                   (px.cells, rows_below + CHIMERA_ROWS), sides)
    near_sides = {"left": sides["left"], "right": sides["right"], "bottom": "fringe", "top": "fringe"}
    near = FVBlock("near", (px.start, py.start + rows_below * h), (px.length, rows * h),
                   (r * px.cells, r * rows), near_sides)
    return [bulk, near], "near", _fringe_mask(near, sph, px.fringe_lines, py.fringe_lines)


# -- the whole model --------------------------------------------------------------------------
def _region_test(rect: Rectangle) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    def inside(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        x, y = np.asarray(x, float), np.asarray(y, float)
        return (x >= rect.x0) & (x <= rect.x1) & (y >= rect.y0) & (y <= rect.y1)

    return inside


def couple_sph_fv(scene: Scene, sph: SPHPart, layout, fv_part: FVPart):
    """The two-way SPH-FV coupling; the diagnostics split by the SPH region's rectangle."""
    from hybrid.coupling.sph_fv import CoupledSPHFV

    interfaces = [e for e in sph.edges if e.neighbour == fv_part.region.name]
    accepted = inspect.signature(CoupledSPHFV).parameters
    region_test = _region_test(sph.rect)
    horizontal_below = len(interfaces) == 1 and interfaces[0].side == "bottom"
    kwargs: dict[str, Any] = dict(fv_velocity=scene.fluid.initial.velocity,
                                  fv_pressure=incompressible_pressure(scene),
                                  time_coupling=scene.time_coupling)
    if "sph_region" in accepted:
        kwargs["sph_region"] = region_test
        kwargs["split_level"] = interfaces[0].value if horizontal_below else None
        cls = CoupledSPHFV
    elif horizontal_below:
        kwargs["split_level"] = interfaces[0].value
        cls = CoupledSPHFV
    else:
        from hybrid.setup.region_split import RegionSplitSPHFV

        kwargs["split_level"] = sph.rect.y0
        kwargs["sph_region"] = region_test
        cls = RegionSplitSPHFV
    band_indices = [k for k, i in enumerate(sph.bands.interfaces)
                    if not isinstance(scene.region(_neighbour_of(sph, i.name)), Analytic)]
    coupled = cls(sph.model, sph.bands, layout, fv_part.fringe_block, fv_part.fringe_mask,
                  interfaces=band_indices, **kwargs)
    coupled.layout_levels = fv_part.levels
    return coupled


def _neighbour_of(sph: SPHPart, interface_name: str) -> str:
    for edge in sph.edges:
        if edge.is_interface and INTERFACE_NAMES[edge.side] == interface_name:
            return edge.neighbour
    raise SceneError(f"SPH region {sph.region.name!r} has no interface {interface_name!r}")


def derive_model(scene: Scene):
    """The model of a checked scene: one SPH region (alone, or with analytic neighbours),
    one FV region, or one SPH and one FV region coupled."""
    sphs, fvs = sph_regions(scene), fv_regions(scene)
    if len(sphs) > 1 or len(fvs) > 1:
        raise SceneError(f"scene {scene.name!r}: {len(sphs)} SPH and {len(fvs)} FV regions; the derivation "
                         "couples at most one SPH and one FV region")
    sph = build_sph(scene, sphs[0]) if sphs else None
    if not fvs:
        return sph.model
    layout, fv_part = build_fv(scene, fvs[0], sph)
    if sph is None:
        layout.set_initial(scene.fluid.initial.velocity, incompressible_pressure(scene))
        return layout
    return couple_sph_fv(scene, sph, layout, fv_part)
