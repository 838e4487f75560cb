"""What the derivation and the checks both need to know about a scene's geometry: the
domain's sides and their conditions, the SPH lattice of a spacing, each SPH region's edges
(on the outline or shared with a neighbour region), the FV overlap rule.

Plain functions on the declaration; nothing here builds a solver.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybrid.setup.scene import (FV, MIN_OVERLAP_LENGTHS, SPH, Analytic, Body, Condition,
                                Edge, FreeSurface, Periodic, Region, Scene, SceneError)
from hybrid.setup.shapes import Difference, Polygon, Rectangle

SIDES = ("bottom", "top", "left", "right")
SIDE_AXIS = {"bottom": "y", "top": "y", "left": "x", "right": "x"}
OUTWARD = {"bottom": (0.0, -1.0), "top": (0.0, 1.0), "left": (-1.0, 0.0), "right": (1.0, 0.0)}
OPPOSITE = {"bottom": "top", "top": "bottom", "left": "right", "right": "left"}
INTERFACE_NAMES = {"bottom": "lower", "top": "upper", "left": "left", "right": "right"}
TOLERANCE = 1e-9


def side_value(rect: Rectangle, side: str) -> float:
    return {"bottom": rect.y0, "top": rect.y1, "left": rect.x0, "right": rect.x1}[side]


def side_span(rect: Rectangle, side: str) -> tuple[float, float]:
    return (rect.x0, rect.x1) if SIDE_AXIS[side] == "y" else (rect.y0, rect.y1)


def scale_of(scene: Scene) -> float:
    box = scene.box
    return max(box.x1 - box.x0, box.y1 - box.y0)


def close(a: float, b: float, scene: Scene) -> bool:
    return abs(a - b) <= TOLERANCE * scale_of(scene)


def domain_side_parts(scene: Scene, side: str) -> list:
    """The boundary parts declared on one side of the domain."""
    box = scene.box
    axis = SIDE_AXIS[side]
    return [part for part in scene.boundaries if isinstance(part.where, Edge)
            and part.where.axis == axis and close(part.where.value, side_value(box, side), scene)]


def side_condition(scene: Scene, side: str) -> Condition | None:
    """The condition on a whole side of the domain: Periodic along a periodic axis, else the
    condition of the part declared there (None if none is)."""
    normal_axis = "x" if side in ("left", "right") else "y"
    if normal_axis in scene.periodic:
        return Periodic()
    parts = domain_side_parts(scene, side)
    return parts[0].condition if parts else None


def free_surface_level(scene: Scene) -> tuple[float, FreeSurface] | None:
    """The height of the free surface (the domain's top declared FreeSurface) or None."""
    condition = side_condition(scene, "top")
    if isinstance(condition, FreeSurface):
        return scene.box.y1, condition
    return None


def bodies(scene: Scene) -> list:
    return [part for part in scene.boundaries if isinstance(part.where, Body)]


@dataclass(frozen=True)
class Lattice:
    """The particle lattice of one spacing over the whole domain: ``nx x ny`` points at
    ``(x0 + (i + 1/2) dx, y0 + (j + 1/2) dy)``; along each axis the whole number of spacings
    nearest above the extent over ``dx``, so walls and surfaces fall between two rows."""

    x0: float
    y0: float
    dx: float
    dy: float
    nx: int
    ny: int

    def snap(self, value: float, axis: str) -> float:
        """The lattice line between two rows (or columns) nearest to ``value``."""
        origin, spacing, n = (self.x0, self.dx, self.nx) if axis == "x" else (self.y0, self.dy, self.ny)
        j = int(round((value - origin) / spacing))
        return origin + min(max(j, 1), n - 1) * spacing


def lattice_of(scene: Scene, dx: float) -> Lattice:
    box = scene.box
    lx, ly = box.x1 - box.x0, box.y1 - box.y0
    nx = int(math.ceil(lx / dx - 1e-9))
    ny = int(math.ceil(ly / dx - 1e-9))
    return Lattice(box.x0, box.y0, lx / nx, ly / ny, nx, ny)


@dataclass(frozen=True)
class RegionEdge:
    """One side of a rectangular region: on the domain's outline (``condition``), across a
    periodic seam the region spans (``periodic``), or shared with ``neighbour``."""

    side: str
    value: float
    span: tuple[float, float]
    condition: Condition | None = None
    neighbour: str | None = None
    periodic: bool = False
    hole: Rectangle | None = None
    """For a side of a hole in the region: the hole (the side's ``side`` is the one it plays
    for the region's water, e.g. the hole's left side bounds the water on its right)."""

    @property
    def is_interface(self) -> bool:
        return self.neighbour is not None


def polygon_of(region: Region) -> np.ndarray | None:
    """The vertices of a polygon region, clockwise (its water on the right of each edge walked
    from vertex k to k + 1), or None for any other shape."""
    if not isinstance(region.shape, Polygon):
        return None
    points = np.array(region.shape.vertices, dtype=float)
    x, y = points[:, 0], points[:, 1]
    signed_area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return points[::-1].copy() if signed_area > 0 else points


def polygon_neighbours(scene: Scene, region: Region) -> list[str]:
    """The region across each edge of a polygon region (probed outside its midpoint)."""
    points = polygon_of(region)
    step = 1e-6 * scale_of(scene)
    names = []
    for k in range(len(points)):
        a, b = points[k], points[(k + 1) % len(points)]
        tangent = (b - a) / np.hypot(*(b - a))
        outward = np.array([-tangent[1], tangent[0]])  # left of the walk: outside a clockwise outline
        mid = 0.5 * (a + b) + step * outward
        found = region_at(scene, float(mid[0]), float(mid[1]), region.name)
        if len(found) != 1:
            raise SceneError(f"SPH region {region.name!r}: beyond its edge {k} ({a[0]:.4g}, {a[1]:.4g}) - "
                             f"({b[0]:.4g}, {b[1]:.4g}) lie {len(found)} regions {found}; one region per edge")
        names.append(found[0])
    return names


def hole_of(region: Region) -> Rectangle | None:
    """The gap a region's shape cuts across it: a rectangle less a rectangle that spans it
    across one axis (the other region of a periodic strip), else None."""
    shape = region.shape
    if not (isinstance(shape, Difference) and shape.as_rectangle() is None):
        return None
    base, cut = shape.base.as_rectangle(), shape.removed.as_rectangle()
    if base is None or cut is None:
        return None
    across_y = cut.y0 <= base.y0 and cut.y1 >= base.y1 and base.x0 < cut.x0 < cut.x1 < base.x1
    across_x = cut.x0 <= base.x0 and cut.x1 >= base.x1 and base.y0 < cut.y0 < cut.y1 < base.y1
    return cut if across_x or across_y else None


def rectangle_of(region: Region) -> Rectangle:
    """The region's rectangle (for a region with a hole, :func:`hole_of`, the rectangle the
    hole is cut from)."""
    hole = hole_of(region)
    rect = region.shape.base.as_rectangle() if hole is not None else region.shape.as_rectangle()
    if rect is None:
        raise SceneError(f"{type(region).__name__} region {region.name!r}: its shape is not a rectangle; "
                         "the derivation of SPH regions works on rectangles (or a rectangle less a "
                         "rectangle across it)")
    return rect


def spans_axis(scene: Scene, rect: Rectangle, axis: str) -> bool:
    box = scene.box
    if axis == "x":
        return close(rect.x0, box.x0, scene) and close(rect.x1, box.x1, scene)
    return close(rect.y0, box.y0, scene) and close(rect.y1, box.y1, scene)


def snapped_rectangle(scene: Scene, region: SPH) -> Rectangle:
    """The SPH region's rectangle with its sides inside the domain moved to the nearest
    lattice lines (no particle sits on an interface)."""
    rect = rectangle_of(region)
    box = scene.box
    lattice = lattice_of(scene, region.dx)
    values = {}
    for side in SIDES:
        value = side_value(rect, side)
        axis = "x" if side in ("left", "right") else "y"
        on_outline = close(value, side_value(box, side), scene)
        values[side] = side_value(box, side) if on_outline else lattice.snap(value, axis)
    return Rectangle((values["left"], values["bottom"]), (values["right"], values["top"]))


def region_at(scene: Scene, x: float, y: float, exclude: str) -> list[str]:
    """Names of the regions (other than ``exclude``) whose shape holds the point, the point
    wrapped into the domain along periodic axes."""
    box = scene.box
    if "x" in scene.periodic:
        x = box.x0 + (x - box.x0) % (box.x1 - box.x0)
    if "y" in scene.periodic:
        y = box.y0 + (y - box.y0) % (box.y1 - box.y0)
    return [r.name for r in scene.regions if r.name != exclude
            and bool(r.shape.contains(np.array([x]), np.array([y]))[0])]


def region_edges(scene: Scene, region: Region, rect: Rectangle | None = None) -> list[RegionEdge]:
    """The four sides of a rectangular region, each classified (see :class:`RegionEdge`)."""
    rect = rect or rectangle_of(region)
    box = scene.box
    step = 1e-6 * scale_of(scene)
    edges = []
    for side in SIDES:
        value = side_value(rect, side)
        span = side_span(rect, side)
        normal_axis = "x" if side in ("left", "right") else "y"
        on_outline = close(value, side_value(box, side), scene)
        if on_outline and normal_axis in scene.periodic and spans_axis(scene, rect, normal_axis):
            edges.append(RegionEdge(side, value, span, periodic=True))
            continue
        if on_outline and normal_axis not in scene.periodic:
            edges.append(RegionEdge(side, value, span, condition=side_condition(scene, side)))
            continue
        # inside the domain (or on a periodic seam): who is on the other side?
        nx, ny = OUTWARD[side]
        neighbours: set[str] = set()
        for fraction in (0.25, 0.5, 0.75):
            along = span[0] + fraction * (span[1] - span[0])
            px, py = (value + nx * step, along) if normal_axis == "x" else (along, value + ny * step)
            neighbours.update(region_at(scene, px, py, region.name))
        if len(neighbours) > 1:
            raise SceneError(f"region {region.name!r}: its {side} edge at {normal_axis} = {value:.6g} borders "
                             f"several regions {sorted(neighbours)}; one interface per edge")
        if not neighbours:
            raise SceneError(f"region {region.name!r}: beyond its {side} edge at {normal_axis} = {value:.6g} "
                             "(inside the domain) the fluid belongs to no region; extend a region to it")
        edges.append(RegionEdge(side, value, span, neighbour=neighbours.pop()))
    return edges + hole_edges(scene, region)


def hole_edges(scene: Scene, region: Region) -> list[RegionEdge]:
    """The two sides of a region's hole (:func:`hole_of`), moved to its lattice lines, each an
    interface to the region beyond it; named by the side they play for the region's water."""
    hole = hole_of(region)
    if hole is None:
        return []
    lattice = lattice_of(scene, region.dx) if isinstance(region, SPH) else None
    vertical = hole.y0 <= rectangle_of(region).y0
    pairs = (("right", hole.x0, "x"), ("left", hole.x1, "x")) if vertical else \
        (("top", hole.y0, "y"), ("bottom", hole.y1, "y"))
    edges = []
    for side, value, axis in pairs:
        snapped = lattice.snap(value, axis) if lattice is not None else value
        span = side_span(rectangle_of(region), side)
        along = 0.5 * (span[0] + span[1])
        inward = 1e-6 * scale_of(scene) * (1.0 if side in ("right", "top") else -1.0)
        point = (value + inward, along) if axis == "x" else (along, value + inward)
        neighbours = region_at(scene, *point, exclude=region.name)
        if len(neighbours) != 1:
            raise SceneError(f"region {region.name!r}: its hole's side at {axis} = {value:.6g} borders "
                             f"{len(neighbours)} regions {neighbours}; the hole must be one other region")
        edges.append(RegionEdge(side, snapped, span, neighbour=neighbours[0], hole=hole))
    return edges


def spans_period(scene: Scene, edge: RegionEdge) -> bool:
    """Whether an interface runs the whole length of a periodic axis: no net flux crosses
    it between a wall-bounded part and the rest, so its band needs no seeding."""
    along = "x" if SIDE_AXIS[edge.side] == "y" else "y"
    if along not in scene.periodic:
        return False
    box = scene.box
    lo, hi = (box.x0, box.x1) if along == "x" else (box.y0, box.y1)
    return edge.span[0] == lo and edge.span[1] == hi


def band_is_seeded(scene: Scene, region: SPH, edge: RegionEdge) -> bool:
    """Whether the band of an interface is seeded and packed (``manage_filling``): as the
    region declares, else unless the interface spans the period."""
    if region.manage_filling is not None:
        return bool(region.manage_filling)
    return not spans_period(scene, edge)


def overlap_cells(fv: FV, sph: SPH, scene: Scene, edge: RegionEdge | None = None) -> int:
    """FV cells between an SPH interface and the FV fringe: the declared ``overlap`` in
    whole cells, else a kernel radius plus one cell (the fringe where the SPH no longer
    feels the ghosts that carry the FV field), and for an interface whose flux is periodic
    (``edge`` spanning a period, or not given) at least MIN_OVERLAP_LENGTHS length scales.
    Where flow crosses, a wider overlap only lengthens the sound's travel to the fringe
    that the coupled step must cover (docs/decisions.md, "The iterated exchange's step
    covers the sound's travel to the fringe")."""
    h = fv.cell_size
    if fv.overlap is not None:
        return int(math.ceil(fv.overlap / h - 1e-9))
    cells = int(math.ceil(sph.radius / h - 1e-9)) + 1
    if edge is None or spans_period(scene, edge):
        cells = max(cells, int(math.ceil(MIN_OVERLAP_LENGTHS * scene.fluid.length_scale / h - 1e-9)))
    return cells


def sph_regions(scene: Scene) -> list[SPH]:
    return [r for r in scene.regions if isinstance(r, SPH)]


def fv_regions(scene: Scene) -> list[FV]:
    return [r for r in scene.regions if isinstance(r, FV)]


def analytic_regions(scene: Scene) -> list[Analytic]:
    return [r for r in scene.regions if isinstance(r, Analytic)]
