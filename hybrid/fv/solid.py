"""A solid body inside an FV block by direct forcing on volume fractions.

The FV blocks have no solid cells; a body is declared by its inside test and enters the
projection step as a forcing (the limit of Brinkman penalisation with a vanishing
permeability, Angot, Bruneau and Fabrie 1999; direct forcing, Fadlun, Verzicco, Orlandi and
Mohd-Yusof 2000). Every unknown face gets the solid fraction ``chi`` of its control volume
(the ``dx`` by ``dy`` rectangle centred on the face, from ``samples^2`` points); after the
viscous predictor its velocity becomes ``(1 - chi) u*``, and the pressure projection then
makes the field divergence-free (which leaves the body a velocity of order
``dt grad phi``, taken out again at the next step). The body's force is the momentum the
forcing takes out per unit time, ``F = rho0 sum chi u* dx dy / dt``.

The body's outline is smeared over a cell, so the error is first order in the cell size:
the crudest body a Cartesian grid can carry, meant as a reference for a coupled run at the
same grid (validation/cylinder_fv_solid.py), not as a substitute for SPH at a wall.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from hybrid.fv.block_runtime import BlockRuntime, apply_reflections

SOLID_SAMPLES = 4
"""Sample points per direction in a face's control volume for its solid fraction."""


def solid_fractions(rt: BlockRuntime, inside: Callable[[np.ndarray, np.ndarray], np.ndarray],
                    samples: int = SOLID_SAMPLES) -> dict[str, np.ndarray]:
    """Per velocity component, the solid fraction of every unknown face's control volume."""
    if not (isinstance(samples, int) and samples >= 1):
        raise ValueError(f"samples={samples!r} must be an integer >= 1")
    blk = rt.block
    offsets = (np.arange(samples) + 0.5) / samples - 0.5
    fractions = {}
    for comp in ("u", "v"):
        x, y = blk.mesh(comp)
        flat = rt.topo.faces[comp].unknown_flat
        xf, yf = x.ravel()[flat], y.ravel()[flat]
        count = np.zeros(flat.size)
        for ox in offsets:
            for oy in offsets:
                count += np.asarray(inside(xf + ox * blk.dx, yf + oy * blk.dy), dtype=bool)
        fractions[comp] = count / samples ** 2
    return fractions


def force_solid(rt: BlockRuntime, stars: dict[str, tuple[np.ndarray, np.ndarray]], dt: float,
                rho0: float, t_new: float) -> None:
    """Scale the predicted velocity of the solid's faces by ``1 - chi`` and keep the force
    that took out (``rt.solid_force``, the fluid's force on the body)."""
    blk = rt.block
    force = []
    for comp in ("u", "v"):
        full, offsets = stars[comp]
        flat = rt.topo.faces[comp].unknown_flat
        values = full.ravel()[flat]
        removed = rt.solid[comp] * values
        full.ravel()[flat] = values - removed
        apply_reflections(rt, comp, full, t_new, offsets)
        force.append(float(rho0 * removed.sum() * blk.dx * blk.dy / dt))
    rt.solid_force = (force[0], force[1])
