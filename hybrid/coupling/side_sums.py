"""Kinetic energy and enstrophy of an SPH-FV layout with each point of the plane counted
once: the FV cells on the FV side of ``sph_region`` (a cut cell by its share), the SPH
fluid particles inside it. The overlap is where both solvers hold the flow; counting it
twice would make the combined sums move with the overlap's width, not with the flow."""
from __future__ import annotations

from typing import Callable

import numpy as np

from hybrid.protocol import GridOutput
from hybrid.sph.particles import ParticleKind

Region = Callable[[np.ndarray, np.ndarray], np.ndarray]

SHARE_POINTS = 4
"""Sub-points per cell side with which a cell cut by ``sph_region`` is split."""


def fv_side_share(record: GridOutput, sph_region: Region, split_level: float | None = None) -> np.ndarray:
    """The share of each cell of an FV grid outside ``sph_region``: exact for the
    ``split_level`` shortcut (the SPH at ``y >= split_level``), else from a
    ``SHARE_POINTS`` x ``SHARE_POINTS`` sub-grid of points."""
    xc, yc = record.x_centres, record.y_centres
    dx, dy = float(xc[1] - xc[0]), float(yc[1] - yc[0])
    if split_level is not None:
        below = np.clip((split_level - (yc - 0.5 * dy)) / dy, 0.0, 1.0)
        return np.broadcast_to(below[:, None], (yc.size, xc.size))
    offsets = (np.arange(SHARE_POINTS) + 0.5) / SHARE_POINTS - 0.5
    share = np.zeros((yc.size, xc.size))
    for oy in offsets:
        for ox in offsets:
            xx, yy = np.meshgrid(xc + ox * dx, yc + oy * dy)
            share += ~np.asarray(sph_region(xx, yy), dtype=bool)
    return share / SHARE_POINTS ** 2


def fv_side_sums(fv, sph_region: Region, split_level: float | None = None) -> tuple[float, float]:
    """FV kinetic energy and enstrophy over the cells on the FV side, each active cell once
    (not fringe, not external, not under a finer block: ``FVLayout.counted_cells``)."""
    energy = enstrophy = 0.0
    for name, record in fv.output_fields().items():
        dy = float(record.y_centres[1] - record.y_centres[0])
        dx = float(record.x_centres[1] - record.x_centres[0])
        weight = fv_side_share(record, sph_region, split_level)
        counted = fv.counted_cells(name)
        u, v, w = record.fields["u"], record.fields["v"], record.fields["vorticity"]
        energy += 0.5 * fv.rho0 * float(np.sum(np.where(counted, weight * (u * u + v * v), 0.0))) * dx * dy
        enstrophy += float(np.nansum(np.where(counted, weight * w * w, 0.0))) * dx * dy
    return energy, enstrophy


def sph_side_sums(sph, sph_region: Region) -> tuple[float, float]:
    """SPH kinetic energy and enstrophy of the fluid particles inside ``sph_region``."""
    pa = sph.particles
    fluid = (pa.kind == ParticleKind.FLUID) & np.asarray(sph_region(pa.x, pa.y), dtype=bool)
    omega = sph.vorticity()[fluid]
    energy = 0.5 * float(np.sum(pa.m[fluid] * (pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))
    enstrophy = float(np.sum(pa.m[fluid] / pa.rho[fluid] * omega * omega))
    return energy, enstrophy
