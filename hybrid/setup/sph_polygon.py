"""An SPH region bounded by a polygon: the particles of the whole domain (its lattice, or
its packed arrangement where the region asks for packing), classified by the bands along the
polygon's edges (ghosts, frozen layer, deleted beyond), each band fed by the analytic region
across its edge (see docs/decisions.md, section "Scenes")."""
from __future__ import annotations

import dataclasses

from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.setup.plan import polygon_neighbours, polygon_of
from hybrid.setup.scene import Scene, SPH
from hybrid.setup.shapes import Rectangle
from hybrid.setup.sph_part import SPHPart, build_sph


def build_sph_polygon(scene: Scene, region: SPH) -> SPHPart:
    """The region's model with its edge bands attached (module docstring). The particles
    are those the region would have over the whole domain, so the start (a lattice, packed
    or displaced) does not depend on where the edges run; the model keeps the domain's
    periodicity, along which the frozen layer of an edge near a seam wraps."""
    whole = build_sph(scene, dataclasses.replace(region, shape=scene.box))
    points = polygon_of(region)
    params = whole.model.params
    box = scene.box
    # with a periodic box there is no wall to keep a band's packing in
    seeds = None if params.box.periodic_x and params.box.periodic_y else (box.x0, box.x1, box.y0, box.y1)
    interfaces = []
    for k, neighbour in enumerate(polygon_neighbours(scene, region)):
        a, b = points[k], points[(k + 1) % len(points)]
        manage = True if region.manage_filling is None else region.manage_filling
        interfaces.append(Interface(Boundary([tuple(a), tuple(b)]), scene.region(neighbour).solution, region.band,
                                    fill_threshold=region.fill_threshold, manage_filling=manage,
                                    seed_region=seeds, name=f"edge{k}"))
    lattice = whole.lattice
    bands = InterfaceBands(whole.model, interfaces, fluid_inside=True,
                           lattice_origin=(lattice.x0 + 0.5 * lattice.dx, lattice.y0 + 0.5 * lattice.dy),
                           tangential_shifting=region.tangential_shifting,
                          inflow_pressure=region.inflow_pressure_rule)
    x0, x1, y0, y1 = region.shape.bounds()
    return SPHPart(region, whole.model, bands, Rectangle((x0, y0), (x1, y1)), [], lattice)
