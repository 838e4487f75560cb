"""An SPH region as derived from a scene: its particles cut from the domain's lattice,
the wall layers behind its walls, the bodies inside it, and the interface bands across its
sides shared with other regions (see :mod:`hybrid.setup.derive`)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.setup.hydrostatic import settled_tank
from hybrid.setup.plan import bodies as plan_bodies
from hybrid.setup.plan import OPPOSITE as plan_opposite
from hybrid.setup.plan import (INTERFACE_NAMES, SIDES, Lattice, RegionEdge, band_is_seeded, free_surface_level,
                               lattice_of, polygon_of, rectangle_of, region_edges, side_condition,
                               snapped_rectangle)
from hybrid.setup.scene import SPH, WALL_CONDITIONS, Analytic, FreeSlip, Scene
from hybrid.setup.shapes import Rectangle, offers_fitted_layers
from hybrid.sph.model import MACH_FACTOR, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles
from hybrid.setup.initial import InitialField, surface_height, initial_velocity, sph_pressure


# -- SPH regions ------------------------------------------------------------------------------
def sph_depth(scene: Scene, region: SPH) -> float:
    """The depth of the region's water and band under the free surface (the domain's top
    without one), from the declared shape, at most the domain's depth."""
    box = scene.box
    if polygon_of(region) is not None:
        x0, x1, y0, y1 = region.shape.bounds()
        rect = Rectangle((x0, y0), (x1, y1))
    else:
        rect = rectangle_of(region)
    bottom = rect.y0 if abs(rect.y0 - box.y0) <= 1e-9 * (box.y1 - box.y0) else rect.y0 - region.band
    return min(box.y1 - box.y0, surface_height(scene) - bottom)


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


def _body_walls(scene: Scene, region: SPH, x: np.ndarray, y: np.ndarray,
                depth: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The wall bodies' particles among the lattice points ``x, y``: (the points left fluid,
    wall x, wall y, free-slip flag). With ``region.body_walls == "lattice"`` a point inside a
    body is a wall particle when within ``depth`` of the outline (the kernel's reach), else
    dropped; with ``"fitted"`` (``"auto"``, where the shape offers them) every point inside
    is dropped and the body's :meth:`~hybrid.setup.shapes.Shape.fitted_layers` to ``depth``
    are its walls."""
    fluid = np.ones(x.shape, bool)
    wall = np.zeros(x.shape, bool)
    slip = np.zeros(x.shape, np.int8)
    fitted_x, fitted_y, fitted_slip = [np.empty(0)], [np.empty(0)], [np.empty(0, np.int8)]
    for part in plan_bodies(scene):
        shape = part.where.shape
        inside = shape.contains(x, y)
        fluid &= ~inside
        free_slip = int(isinstance(part.condition, FreeSlip))
        if region.body_walls == "fitted" or (region.body_walls == "auto" and offers_fitted_layers(shape)):
            bx, by = shape.fitted_layers(region.dx, depth) if x.size else (np.empty(0), np.empty(0))
            # a body's layers belong to the region whose lattice points span them
            held = ((bx >= x.min() - region.dx) & (bx <= x.max() + region.dx)
                    & (by >= y.min() - region.dx) & (by <= y.max() + region.dx))
            bx, by = bx[held], by[held]
            fitted_x.append(bx)
            fitted_y.append(by)
            fitted_slip.append(np.full(bx.size, free_slip, np.int8))
            continue
        near = np.zeros(x.shape, bool)
        for angle in np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False):
            for reach in (0.5 * depth, depth):
                near |= ~shape.contains(x + reach * math.cos(angle), y + reach * math.sin(angle))
        wall |= inside & near
        slip[inside & near] = free_slip
    return (fluid, np.concatenate([x[wall]] + fitted_x), np.concatenate([y[wall]] + fitted_y),
            np.concatenate([slip[wall]] + fitted_slip))


def _inside_box(shape, rect: Rectangle) -> bool:
    x0, x1, y0, y1 = shape.bounds()
    return rect.x0 <= x0 and x1 <= rect.x1 and rect.y0 <= y0 and y1 <= rect.y1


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
    # a hole's water is left to the bands' classification (ghosts, frozen, deleted)
    margin = {e.side: (reach if e.is_interface else math.inf) for e in edges if e.hole is None}
    return ((rect.x0 - margin["left"], rect.x1 + margin["right"]),
            (rect.y0 - margin["bottom"], rect.y1 + margin["top"]))


def build_sph(scene: Scene, region: SPH) -> SPHPart:
    """The particles of one SPH region at the declared initial state (module docstring)."""
    if polygon_of(region) is not None:
        from hybrid.setup.sph_polygon import build_sph_polygon

        return build_sph_polygon(scene, region)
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
        in_fluid, bx, by, body_slip = _body_walls(scene, region, fx, fy, max(layers) * max(lattice.dx, lattice.dy))
        wx, wy = np.concatenate([wx, bx]), np.concatenate([wy, by])
        wflag = np.concatenate([wflag, body_slip])
        fx, fy = fx[in_fluid], fy[in_fluid]
        settle_params = sph_parameters(scene, region, rect, c0, shifting=False,
                                       free_surface=free_surface_level(scene) is not None, fixed_dt=None)
        settle_params = SPHParameters(**{**settle_params.__dict__, "box": sph_box(scene, scene.box)})
        flags = np.concatenate([np.zeros(fx.size, np.int8), wflag])
        tank = settled_tank((np.concatenate([fx, wx]).tobytes(), np.concatenate([fy, wy]).tobytes(),
                             flags.tobytes()), fx.size, volume, surface_height(scene), -scene.fluid.gravity[1],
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
        in_fluid, bx, by, body_slip = _body_walls(scene, region, fx, fy, max(layers) * max(lattice.dx, lattice.dy))
        wx, wy = np.concatenate([wx, bx]), np.concatenate([wy, by])
        wflag = np.concatenate([wflag, body_slip])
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
    # every wall body is a force group: its wall particles are the lattice points inside it
    body_groups = {part.name: part.where.shape.contains for part in plan_bodies(scene)
                   if _inside_box(part.where.shape, rect)}
    model = SPHModel(Particles.from_arrays(**arrays), params, bodies=body_groups or None)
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
        manage = band_is_seeded(scene, region, edge)
        # named after the analytic region that feeds it, else after the SPH region's side
        name = neighbour.name if isinstance(neighbour, Analytic) else INTERFACE_NAMES[edge.side]
        seeds = seed_region
        if edge.hole is not None:
            # the band lies in the hole: its seeds and packing stay there
            name = f"hole_{INTERFACE_NAMES[plan_opposite[edge.side]]}"
            seeds = (edge.hole.x0, edge.hole.x1, edge.hole.y0, edge.hole.y1)
        made.append(Interface(interface_boundary(edge), source, region.band,
                              fill_threshold=region.fill_threshold, manage_filling=manage,
                              seed_region=seeds, name=name))
    return InterfaceBands(model, made, lattice_origin=(lattice.x0 + 0.5 * lattice.dx,
                                                       lattice.y0 + 0.5 * lattice.dy),
                          tangential_shifting=region.tangential_shifting,
                          inflow_pressure=region.inflow_pressure_rule)


