"""Checks of a declared scene, run by :meth:`~hybrid.setup.scene.Scene.build` before any
work: each refuses a scene that cannot work with a :class:`~hybrid.setup.scene.SceneError`
naming the region, the boundary and the number.
"""
from __future__ import annotations

import math

import numpy as np

from hybrid.setup import plan
from hybrid.setup.scene import (FV, MIN_OVERLAP_LENGTHS, SPH, SPH_FV_OPTIONS, SPH_PAIR_OPTIONS, WALL_CONDITIONS,
                                Analytic, Body, Edge, FreeSurface, Outflow, Periodic, Scene, SceneError,
                                Velocity)
from hybrid.setup.shapes import offers_fitted_layers

SAMPLES_PER_SIDE = 241
"""Points per side of the grid the region overlap and coverage are tested on (odd, and
offset from round numbers, so no point sits on a shared outline)."""


def check_scene(scene: Scene) -> None:
    """Every check of this module, cheapest first."""
    check_names(scene)
    check_boundaries(scene)
    check_fluid(scene)
    check_regions_in_domain(scene)
    check_overlap_and_coverage(scene)
    check_solver_combination(scene)
    for region in plan.fv_regions(scene):
        check_fv_cells(scene, region)
    for region in plan.sph_regions(scene):
        check_body_walls(scene, region)
        if plan.polygon_of(region) is not None:
            check_sph_polygon(scene, region)
        else:
            check_sph_region(scene, region)
    for region in plan.fv_regions(scene):
        check_fv_region(scene, region)


def _sides_text(scene: Scene) -> str:
    box = scene.box
    return f"x = {box.x0:g}, {box.x1:g} and y = {box.y0:g}, {box.y1:g}"


def check_names(scene: Scene) -> None:
    for kind, names in (("region", [r.name for r in scene.regions]),
                        ("boundary", [b.name for b in scene.boundaries])):
        seen = set()
        for name in names:
            if name in seen:
                raise SceneError(f"two {kind} parts are named {name!r}; {kind} names must be unique")
            seen.add(name)
    from hybrid.coupling.sph_fv import TIME_COUPLINGS

    if scene.time_coupling is not None and scene.time_coupling not in TIME_COUPLINGS:
        raise SceneError(f"Scene: time_coupling={scene.time_coupling!r} must be one of {TIME_COUPLINGS} "
                         "or None (chosen by the coupling)")


def check_boundaries(scene: Scene) -> None:
    box = scene.box
    sides = {"left": box.x0, "right": box.x1, "bottom": box.y0, "top": box.y1}
    for part in scene.boundaries:
        where = part.where
        if isinstance(where, Edge):
            side = [s for s, v in sides.items() if (s in ("left", "right")) == (where.axis == "x")
                    and plan.close(where.value, v, scene)]
            if not side:
                raise SceneError(f"boundary {part.name!r}: Edge({where.axis}={where.value:g}) is not on the "
                                 f"domain's outline (its sides are at {_sides_text(scene)})")
            axis = where.axis
            if isinstance(part.condition, Periodic) and axis not in scene.periodic:
                raise SceneError(f"boundary {part.name!r}: periodic at {axis} = {where.value:g}, but the scene "
                                 f"is not periodic in {axis} (periodic={scene.periodic!r}); inconsistent periodicity")
            if axis in scene.periodic and not isinstance(part.condition, Periodic):
                raise SceneError(f"boundary {part.name!r}: {part.condition.kind} at {axis} = {where.value:g}, but "
                                 f"the scene is periodic in {axis}; inconsistent periodicity")
            if isinstance(part.condition, FreeSurface) and side[0] != "top":
                raise SceneError(f"boundary {part.name!r}: a free surface is derived on the domain's top "
                                 f"(y = {box.y1:g}) only, not at {axis} = {where.value:g}")
        elif isinstance(where, Body):
            if not isinstance(part.condition, WALL_CONDITIONS):
                raise SceneError(f"boundary {part.name!r}: a body is a wall (no-slip, free-slip or velocity), "
                                 f"not {part.condition.kind}")
            bx0, bx1, by0, by1 = where.shape.bounds()
            if bx0 <= box.x0 or bx1 >= box.x1 or by0 <= box.y0 or by1 >= box.y1:
                raise SceneError(f"boundary {part.name!r}: the body spans x {bx0:g}..{bx1:g}, y {by0:g}..{by1:g}, "
                                 f"not inside the domain (x {box.x0:g}..{box.x1:g}, y {box.y0:g}..{box.y1:g})")
    for side in plan.SIDES:
        normal = "x" if side in ("left", "right") else "y"
        if normal in scene.periodic:
            continue
        parts = plan.domain_side_parts(scene, side)
        if not parts:
            raise SceneError(f"the domain's {side} side ({normal} = {plan.side_value(box, side):g}) has no boundary "
                             f"condition; declare a BoundaryPart on Edge({normal}={plan.side_value(box, side):g})"
                             f" or make the scene periodic in {normal}")
        if len(parts) > 1 or parts[0].where.span is not None:
            raise SceneError(f"boundary {parts[0].name!r}: the derivation takes one condition per side of the "
                             f"domain ({side}: {[p.name for p in parts]})")


def check_fluid(scene: Scene) -> None:
    velocity = scene.fluid.initial.velocity
    box = scene.box
    x = np.array([box.x0, 0.5 * (box.x0 + box.x1), box.x1])
    y = np.array([box.y0, 0.5 * (box.y0 + box.y1), box.y1])
    for label, function in (("velocity", velocity), ("pressure", scene.fluid.initial.pressure)):
        if not callable(function):
            continue
        values = function(x, y)
        values = values if label == "velocity" else (values,)
        if label == "velocity" and len(values) != 2:
            raise SceneError(f"Fluid: the initial velocity returned {len(values)} values, expected (u, v)")
        for value in values:
            value = np.asarray(value, float)
            if value.shape not in ((), (3,)) or not np.all(np.isfinite(value)):
                raise SceneError(f"Fluid: the initial {label} returned {value!r} for 3 points; expected finite "
                                 "values of the points' shape")


def check_regions_in_domain(scene: Scene) -> None:
    box = scene.box
    tol = plan.TOLERANCE * plan.scale_of(scene)
    for region in scene.regions:
        x0, x1, y0, y1 = region.shape.bounds()
        for label, value, low, high in (("x", x0, box.x0, box.x1), ("x", x1, box.x0, box.x1),
                                        ("y", y0, box.y0, box.y1), ("y", y1, box.y0, box.y1)):
            if math.isfinite(value) and not low - tol <= value <= high + tol:
                raise SceneError(f"region {region.name!r} reaches {label} = {value:g}, outside the domain "
                                 f"({label} from {low:g} to {high:g})")


def _sample_grid(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    box = scene.box
    n = SAMPLES_PER_SIDE
    fx = (np.arange(n) + 0.5 + 0.0137) / n
    xs = box.x0 + fx * (box.x1 - box.x0)
    ys = box.y0 + fx * (box.y1 - box.y0)
    gx, gy = np.meshgrid(xs, ys)
    return gx.ravel(), gy.ravel()


def check_overlap_and_coverage(scene: Scene) -> None:
    x, y = _sample_grid(scene)
    solid = np.zeros(x.shape, bool)
    for part in plan.bodies(scene):
        solid |= part.where.shape.contains(x, y)
    inside = np.array([region.shape.contains(x, y) for region in scene.regions])
    count = inside.sum(axis=0)
    twice = np.flatnonzero((count > 1) & ~solid)
    if twice.size:
        k = twice[0]
        names = [scene.regions[j].name for j in np.flatnonzero(inside[:, k])]
        raise SceneError(f"regions {names[0]!r} and {names[1]!r} overlap (at ({x[k]:.4g}, {y[k]:.4g})) without an "
                         "interface; regions may only share an outline, the derivation makes the overlap")
    empty = np.flatnonzero((count == 0) & ~solid)
    if empty.size:
        k = empty[0]
        raise SceneError(f"the fluid at ({x[k]:.4g}, {y[k]:.4g}) belongs to no region "
                         f"({empty.size} of {x.size} test points); extend a region to cover it")


def check_solver_combination(scene: Scene) -> None:
    sphs, fvs, analytic = plan.sph_regions(scene), plan.fv_regions(scene), plan.analytic_regions(scene)
    pair, allowed = (("two SPH regions", SPH_PAIR_OPTIONS) if len(sphs) == 2 and not fvs
                     else ("an SPH-FV pair", SPH_FV_OPTIONS))
    misplaced = sorted(set(scene.coupling) - set(allowed))
    if misplaced:
        raise SceneError(f"Scene: coupling options {misplaced} do not apply to {pair}; it takes {list(allowed)}")
    if len(sphs) == 2 and not fvs:
        check_sph_pair(scene, *sphs)
    elif len(sphs) > 1 or len(fvs) > 1:
        raise SceneError(f"scene {scene.name!r} has {len(sphs)} SPH and {len(fvs)} FV regions; the derivation "
                         "couples at most one SPH region with one FV region, or two SPH regions (and analytic "
                         "regions)")
    if analytic and not sphs:
        raise SceneError(f"Analytic region {analytic[0].name!r} borders no SPH region; analytic fields feed SPH bands")
    for region in fvs:
        if plan.bodies(scene):
            body = plan.bodies(scene)[0]
            if np.any(region.shape.contains(*_points_of(body.where.shape))):
                raise SceneError(f"FV region {region.name!r} holds the body {body.name!r}: the FV blocks have no "
                                 "immersed walls; give the body to an SPH region")


def check_sph_pair(scene: Scene, first: SPH, second: SPH) -> None:
    """Two SPH regions meet along sides that the lattices of both their spacings share (the
    interface is one line for both)."""
    shared = []
    for region, other in ((first, second), (second, first)):
        edges = plan.region_edges(scene, region, plan.snapped_rectangle(scene, region))
        shared.append({e.side: e.value for e in edges if e.neighbour == other.name})
    if not shared[0]:
        raise SceneError(f"SPH regions {first.name!r} and {second.name!r} share no side; two SPH regions are "
                         "coupled across the sides they share")
    for side, value in shared[0].items():
        opposite = plan.OPPOSITE[side]
        other = shared[1].get(opposite)
        if other is None or not plan.close(value, other, scene):
            axis = plan.SIDE_AXIS[side]
            raise SceneError(f"SPH regions {first.name!r} (dx={first.dx:g}) and {second.name!r} (dx={second.dx:g}): "
                             f"their lattices put the shared interface at {axis} = {value:.9g} and "
                             f"{axis} = {other if other is not None else float('nan'):.9g}; choose spacings whose "
                             "lattices share the line (e.g. one a multiple of the other, both a whole number "
                             "of rows)")


def _points_of(shape) -> tuple[np.ndarray, np.ndarray]:
    x0, x1, y0, y1 = shape.bounds()
    gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 9))
    inside = shape.contains(gx.ravel(), gy.ravel())
    return gx.ravel()[inside], gy.ravel()[inside]


def _periods(scene: Scene, spacing: float, what: str) -> None:
    box = scene.box
    for axis, length in (("x", box.x1 - box.x0), ("y", box.y1 - box.y0)):
        if axis not in scene.periodic:
            continue
        count = length / spacing
        if abs(count - round(count)) > 1e-6 * max(1.0, count):
            raise SceneError(f"{what}={spacing:g} does not divide the period {length:g} along {axis} "
                             f"({count:.4g} spacings); inconsistent periodicity")


def check_sph_polygon(scene: Scene, region: SPH) -> None:
    """A polygon SPH region: its band at least a kernel radius, an analytic region across
    every edge (the bands of polygon edges are fed by known fields)."""
    _periods(scene, region.dx, f"SPH region {region.name!r}: dx")
    if region.band < region.radius * (1 - 1e-12):
        raise SceneError(f"SPH region {region.name!r}: band_width={region.band:g} is below the kernel radius "
                         f"{region.radius:g}")
    for k, name in enumerate(plan.polygon_neighbours(scene, region)):
        if not isinstance(scene.region(name), Analytic):
            raise SceneError(f"SPH region {region.name!r}: across its edge {k} lies {type(scene.region(name)).__name__} "
                             f"region {name!r}; the edges of a polygon SPH region are derived as interfaces to "
                             "Analytic regions only")


def check_body_walls(scene: Scene, region: SPH) -> None:
    """``body_walls="fitted"`` needs bodies whose shape offers fitted layers."""
    if region.body_walls != "fitted":
        return
    for part in plan.bodies(scene):
        shape = part.where.shape
        if not offers_fitted_layers(shape):
            raise SceneError(f"SPH region {region.name!r}: body_walls='fitted' needs bodies whose shape offers "
                             f"fitted wall layers (a Disc); body {part.name!r} is a {type(shape).__name__}: "
                             "use body_walls='lattice' or 'auto'")


def check_sph_region(scene: Scene, region: SPH) -> None:
    rect = plan.rectangle_of(region)
    box = scene.box
    _periods(scene, region.dx, f"SPH region {region.name!r}: dx")
    for axis in scene.periodic:
        lo, hi = (rect.x0, rect.x1) if axis == "x" else (rect.y0, rect.y1)
        d_lo, d_hi = (box.x0, box.x1) if axis == "x" else (box.y0, box.y1)
        spans = plan.close(lo, d_lo, scene) and plan.close(hi, d_hi, scene)
        if not spans and (plan.close(lo, d_lo, scene) or plan.close(hi, d_hi, scene)):
            raise SceneError(f"SPH region {region.name!r} touches the periodic seam {axis} = {d_lo:g} without "
                             f"spanning the period; move the domain's origin so the region lies inside it")
    snapped = plan.snapped_rectangle(scene, region)
    edges = plan.region_edges(scene, region, snapped)
    radius, band = region.radius, region.band
    if band < radius * (1 - 1e-12):
        raise SceneError(f"SPH region {region.name!r}: band_width={band:g} is below the kernel radius {radius:g}")
    for edge in edges:
        if edge.condition is not None and isinstance(edge.condition, (Outflow, Velocity)):
            part = plan.domain_side_parts(scene, edge.side)[0]
            raise SceneError(f"SPH region {region.name!r} touches boundary {part.name!r} ({edge.condition.kind}): an "
                             "SPH inflow or outflow is an interface to an Analytic region carrying that flow")
        if not edge.is_interface:
            continue
        if edge.hole is not None and isinstance(scene.region(edge.neighbour), FV):
            raise SceneError(f"SPH region {region.name!r}: its hole holds FV region {edge.neighbour!r}; the sides "
                             "of a hole are derived as interfaces to SPH or Analytic regions only")
        name = plan.INTERFACE_NAMES[edge.side]
        normal = "x" if edge.side in ("left", "right") else "y"
        thickness = (snapped.x1 - snapped.x0) if normal == "x" else (snapped.y1 - snapped.y0)
        if thickness < radius * (1 - 1e-9):
            raise SceneError(f"SPH region {region.name!r} is {thickness:.4g} thick across its interface {name!r} with "
                             f"{edge.neighbour!r}, less than the kernel radius ({radius:.4g})")
        if edge.hole is None:
            _frozen_layer_room(scene, region, edge, band, radius)
        # the band lies in the neighbour's water, its far side too (or it ends at a wall)
        ox, oy = plan.OUTWARD[edge.side]
        for fraction in (0.01, 0.5, 0.99):
            along = edge.span[0] + fraction * (edge.span[1] - edge.span[0])
            far = edge.value + (ox if normal == "x" else oy) * band * (1 - 1e-9)
            px, py = (far, along) if normal == "x" else (along, far)
            in_domain = (box.x0 <= px <= box.x1 or "x" in scene.periodic) and \
                        (box.y0 <= py <= box.y1 or "y" in scene.periodic)
            if in_domain and edge.neighbour not in plan.region_at(scene, px, py, region.name):
                raise SceneError(f"SPH region {region.name!r}: the band of interface {name!r} (width {band:.4g}) "
                                 f"reaches {normal} = {far:.4g}, outside its donor {edge.neighbour!r}'s computed region")


def _frozen_layer_room(scene: Scene, region: SPH, edge: plan.RegionEdge, band: float, radius: float) -> None:
    """A seeded band and the frozen layer a kernel radius behind it do not reach an inflow
    or outflow side of the domain. The frozen particles are what the seeding's kernel sums
    and the band's packing see beyond the band's far side; cut off by a side the flow
    crosses, the band is seeded at its far side while the flux into the fluid leaves from
    its near side, and the region drains (docs/decisions.md, "A packed ghost stays inside
    its band"). Against a wall, or a band never seeded, the cut is allowed."""
    normal = "x" if edge.side in ("left", "right") else "y"
    if normal in scene.periodic or not plan.band_is_seeded(scene, region, edge):
        return  # a band left unmanaged is never seeded nor packed
    box = scene.box
    reach = band + radius
    sign = plan.OUTWARD[edge.side][0 if normal == "x" else 1]
    far = edge.value + sign * reach
    limit = plan.side_value(box, edge.side)
    tolerance = plan.TOLERANCE * plan.scale_of(scene)
    if sign * (far - limit) <= tolerance:
        return
    part = plan.domain_side_parts(scene, edge.side)
    if not part or not isinstance(part[0].condition, (Velocity, Outflow)):
        return
    bound = f"{'>=' if sign < 0 else '<='} {limit - sign * reach:.6g}"
    raise SceneError(f"SPH region {region.name!r}: its interface {plan.INTERFACE_NAMES[edge.side]!r} at "
                     f"{normal} = {edge.value:.6g} needs its band (band_width {band:.4g}) and the frozen layer "
                     f"behind it (a kernel radius, {radius:.4g}) clear of the flow's way in or out, {reach:.4g} in "
                     f"all, but the domain ends at {normal} = {limit:g}"
                     f" ({part[0].name!r}): place that side at {normal} {bound}, or "
                     "narrow band_width or the kernel")


def check_fv_cells(scene: Scene, region: FV) -> None:
    """An FV region holds at least one of its cells' centres (its own computed cells)."""
    box = scene.box
    h = region.cell_size
    _periods(scene, h, f"FV region {region.name!r}: cell_size")
    xs = box.x0 + (np.arange(int(math.ceil((box.x1 - box.x0) / h - 1e-9))) + 0.5) * h
    ys = box.y0 + (np.arange(int(math.ceil((box.y1 - box.y0) / h - 1e-9))) + 0.5) * h
    gx, gy = np.meshgrid(xs, ys)
    if not np.any(region.shape.contains(gx.ravel(), gy.ravel())):
        x0, x1, y0, y1 = region.shape.bounds()
        raise SceneError(f"FV region {region.name!r} has no computed cell: no centre of its cells of "
                         f"{h:g} lies in it ({x1 - x0:.4g} by {y1 - y0:.4g})")


def check_fv_region(scene: Scene, region: FV) -> None:
    from hybrid.setup.fv_part import fv_axis_plan

    surface = plan.free_surface_level(scene)
    box = scene.box
    below_surface = np.full(101, box.y1 - 1e-6 * (box.y1 - box.y0))
    if surface is not None and np.any(region.shape.contains(box.x0 + (np.arange(101) + 0.5) / 101 * (box.x1 - box.x0),
                                                                below_surface)):
        part = plan.domain_side_parts(scene, "top")[0]
        raise SceneError(f"FV region {region.name!r} reaches the free surface {part.name!r} at y = {surface[0]:g}: "
                         "the FV solver has no free surface; give the water near it to an SPH region")
    sphs = plan.sph_regions(scene)
    neighbour = None
    if sphs:
        from hybrid.setup.sph_part import SPHPart

        sph = sphs[0]
        snapped = plan.snapped_rectangle(scene, sph)
        edges = plan.region_edges(scene, sph, snapped)
        if any(e.neighbour == region.name for e in edges):
            neighbour = SPHPart(sph, None, None, snapped, edges, plan.lattice_of(scene, sph.dx))  # type: ignore[arg-type]
    if neighbour is not None:
        least = MIN_OVERLAP_LENGTHS * scene.fluid.length_scale
        for edge in neighbour.edges:
            if edge.neighbour != region.name or not plan.spans_period(scene, edge):
                continue  # the floor is the periodic flux's (plan.overlap_cells)
            overlap = plan.overlap_cells(region, neighbour.region, scene, edge) * region.cell_size
            if overlap < least * (1 - 1e-9):
                raise SceneError(f"FV region {region.name!r}: the overlap {overlap:.4g} with SPH region "
                                 f"{neighbour.region.name!r} is below the stable minimum {least:.4g} "
                                 f"({MIN_OVERLAP_LENGTHS} length scales) of an interface whose flux is "
                                 "periodic")
    px = fv_axis_plan(scene, region, neighbour, "x")
    py = fv_axis_plan(scene, region, neighbour, "y")
    for axis, p in (("x", px), ("y", py)):
        if p.cells < 2 or abs(p.length / region.cell_size - p.cells) > 1e-6 * p.cells:
            raise SceneError(f"FV region {region.name!r}: cell_size={region.cell_size:g} gives "
                             f"{p.length / region.cell_size:.4g} cells along {axis} (a whole number >= 2 needed)")
    if surface is not None and neighbour is not None:
        top = py.start + py.length
        excursion = surface[1].excursion
        if top > surface[0] - excursion - 0.5 * region.cell_size:
            part = plan.domain_side_parts(scene, "top")[0]
            raise SceneError(f"FV region {region.name!r}: its block would reach y = {top:.4g}, into the excursion "
                             f"({excursion:g}) of the free surface {part.name!r}; lower the SPH interface, the overlap "
                             "or the fringe rows, or refine the cells")
    if neighbour is not None:
        lines = px.fringe_lines
        if len(lines) == 2 and not lines[1][1] > lines[0][1]:
            raise SceneError(f"FV region {region.name!r}: SPH region {neighbour.region.name!r} is too narrow for the "
                             f"overlaps on both sides (fringe lines at x = {lines[0][1]:.4g} and {lines[1][1]:.4g})")
        from hybrid.fv.block import FVBlock
        from hybrid.setup.fv_part import fringe_mask

        sides = {"left": px.low_side, "right": px.high_side, "bottom": py.low_side, "top": py.high_side}
        if region.refinement > 1:
            from hybrid.setup.fv_part import refined_blocks

            refined_blocks(scene, region, neighbour, px, py, sides)
        block = FVBlock(region.name, (px.start, py.start), (px.length, py.length), (px.cells, py.cells), sides)
        mask = fringe_mask(block, neighbour, px.fringe_lines, py.fringe_lines)
        computed = int(np.count_nonzero(~mask[1:-1, 1:-1]))
        if computed == 0:
            raise SceneError(f"FV region {region.name!r}: no computed cell is left (all {px.cells * py.cells} are "
                             f"fringe or hole of SPH region {neighbour.region.name!r})")
        if not mask.any():
            raise SceneError(f"FV region {region.name!r}: no cell is fed by SPH region {neighbour.region.name!r}")
