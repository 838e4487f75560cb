"""The pressure of ghosts where the flow enters the SPH, taken from the SPH's own fluid.

A subsonic inflow into a weakly compressible domain takes the velocity from outside and
the pressure from inside: of the three characteristics at the boundary two enter (the
vorticity and the incoming sound) and one leaves (the outgoing sound), which the pressure
carries. Open boundaries of weakly compressible SPH follow that rule (Lastiwka, Basa and
Quinlan 2009; Tafuni, Domínguez, Vacondio and Crespo 2018, whose inlet buffers get the
prescribed velocity and a first-order extrapolation of the pressure from the fluid). Ghosts
that carry the external pressure as well over-specify the inflow; where the external
solver is incompressible its pressure there answers the SPH's own acceleration at once
(the FV between the inflow and its fringe is all added mass), so the SPH sees its own
motion pushed back without delay (docs/decisions.md, "The ghosts' pressure where the flow
enters the SPH").

A ghost ``g`` at signed distance ``phi < 0`` with the closest segment's unit normal ``n``
(towards the fluid) has its mirror ``m = g - 2 phi n`` inside the fluid; the first-order
MLS fit of the fluid's pressure at ``m`` gives ``p(g) = p(m) + grad p(m) . (g - m)``
(:func:`mirrored_pressure`, which :class:`~hybrid.interfaces.bands.InterfaceBands` takes
as its ``inflow_pressure``). The bands weigh that pressure against the external one by the
external velocity's normal part, ``w = clip(u . n / ramp, 0, 1)``, so a ghost swept along
its interface does not switch its source from one stage to the next.
"""
from __future__ import annotations

import numpy as np

from hybrid.coupling.mls import DEFAULT_MIN_RCOND, mls_interpolate
from hybrid.sph.neighbours import CellList
from hybrid.sph.particles import ParticleKind

INFLOW_PRESSURES = ("external", "extrapolated")
"""``external``: every ghost's pressure from the external solution (the paper's bands);
``extrapolated``: where the external velocity enters the SPH, from the SPH's fluid."""


def mirrored_pressure(model, x: np.ndarray, y: np.ndarray, mirror_x: np.ndarray,
                      mirror_y: np.ndarray) -> np.ndarray:
    """The fluid's pressure extrapolated to the points (x, y) from its first-order MLS fit
    (value and gradient) at the mirror points; NaN where a mirror point has no FLUID
    particle within the kernel radius."""
    pa = model.particles
    params = model.params
    fluid = np.flatnonzero(pa.kind == ParticleKind.FLUID)
    if fluid.size == 0:
        return np.full(np.shape(x), np.nan)
    cells = CellList.build(pa.x[fluid], pa.y[fluid], params.radius, params.box)
    fit = mls_interpolate(cells, np.ascontiguousarray(mirror_x, dtype=np.float64),
                          np.ascontiguousarray(mirror_y, dtype=np.float64), pa.m[fluid] / pa.rho[fluid],
                          pa.p[fluid][None, :], params.h, params.kernel_id, DEFAULT_MIN_RCOND,
                          order=1, with_gradient=True)
    gradient = fit.gradient[0]
    return fit.values[0] + gradient[0] * (x - mirror_x) + gradient[1] * (y - mirror_y)
