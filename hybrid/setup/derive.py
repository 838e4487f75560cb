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
  region test that splits the diagnostics between the solvers; for two SPH regions the
  coupling of their shared sides, the finer region sub-cycling inside the coarser's step.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from hybrid.setup.plan import INTERFACE_NAMES, fv_regions, sph_regions
from hybrid.setup.scene import Analytic, Scene, SceneError
from hybrid.setup.shapes import Rectangle
from hybrid.setup.initial import incompressible_pressure
from hybrid.setup.sph_part import SPHPart, build_sph
from hybrid.setup.fv_part import FVPart, build_fv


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
    horizontal_below = len(interfaces) == 1 and interfaces[0].side == "bottom"
    kwargs: dict[str, Any] = dict(fv_velocity=scene.fluid.initial.velocity,
                                  fv_pressure=incompressible_pressure(scene),
                                  time_coupling=scene.time_coupling, sph_region=_region_test(sph.rect),
                                  # the FV cells' share is exact for a horizontal split
                                  split_level=interfaces[0].value if horizontal_below else None)
    kwargs.update(scene.coupling)  # checked against SPH_FV_OPTIONS before any work
    band_indices = [k for k, i in enumerate(sph.bands.interfaces)
                    if not isinstance(scene.region(_neighbour_of(sph, i.name)), Analytic)]
    coupled = CoupledSPHFV(sph.model, sph.bands, layout, fv_part.fringe_block, fv_part.fringe_mask,
                           interfaces=band_indices, **kwargs)
    coupled.layout_levels = fv_part.levels
    return coupled


def _neighbour_of(sph: SPHPart, interface_name: str) -> str:
    for edge in sph.edges:
        if edge.is_interface and INTERFACE_NAMES[edge.side] == interface_name:
            return edge.neighbour
    raise SceneError(f"SPH region {sph.region.name!r} has no interface {interface_name!r}")


def couple_sph_sph(scene: Scene, first: SPHPart, second: SPHPart):
    """Two SPH regions coupled both ways (:class:`~hybrid.coupling.sph_sph.CoupledSPH`): each
    region's bands across the sides they share read the other through an
    ``SPHDomainSolution`` (the bands towards analytic regions keep their fields); the
    coarser region (larger spacing; the first declared if equal) sets the step and the
    finer one sub-cycles inside it; ``scene.coupling`` gives the coupling's options."""
    from hybrid.coupling.sph_sph import CoupledSPH

    coarse, fine = (second, first) if second.region.dx > first.region.dx else (first, second)

    def towards(part: SPHPart, other: SPHPart) -> list[int]:
        # the bands hold one interface per interface edge, in the edges' order
        shared = [edge.neighbour for edge in part.edges if edge.is_interface]
        return [k for k, neighbour in enumerate(shared) if neighbour == other.region.name]

    return CoupledSPH(coarse.model, fine.model, coarse.bands, fine.bands,
                      coarse_interfaces=towards(coarse, fine), fine_interfaces=towards(fine, coarse),
                      names=(coarse.region.name, fine.region.name), **dict(scene.coupling))


def derive_model(scene: Scene):
    """The model of a checked scene: one SPH region (alone, or with analytic neighbours),
    one FV region, one SPH and one FV region coupled, or two SPH regions coupled."""
    sphs, fvs = sph_regions(scene), fv_regions(scene)
    if len(sphs) == 2 and not fvs:
        return couple_sph_sph(scene, build_sph(scene, sphs[0]), build_sph(scene, sphs[1]))
    if len(sphs) > 1 or len(fvs) > 1:
        raise SceneError(f"scene {scene.name!r}: {len(sphs)} SPH and {len(fvs)} FV regions; the derivation "
                         "couples at most one SPH and one FV region, or two SPH regions")
    sph = build_sph(scene, sphs[0]) if sphs else None
    if not fvs:
        return sph.model
    layout, fv_part = build_fv(scene, fvs[0], sph)
    if sph is None:
        layout.set_initial(scene.fluid.initial.velocity, incompressible_pressure(scene))
        return layout
    return couple_sph_fv(scene, sph, layout, fv_part)
