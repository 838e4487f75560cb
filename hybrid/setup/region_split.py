"""The SPH-FV coupling with its diagnostics split by a region test instead of a level.

:class:`~hybrid.coupling.sph_fv.CoupledSPHFV` splits the combined kinetic energy and
enstrophy at a horizontal ``split_level``; an SPH region between two vertical interfaces
needs ``sph_region(x, y) -> bool``: the SPH counts where it is True, the FV elsewhere. The
coupling takes that argument itself once it has it (the setup layer then passes it there);
this subclass gives it to the couplings that do not.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.sph.particles import ParticleKind

RegionTest = Callable[[np.ndarray, np.ndarray], np.ndarray]


class RegionSplitSPHFV(CoupledSPHFV):
    """:class:`CoupledSPHFV` whose diagnostics count the SPH fluid inside ``sph_region`` and
    the FV cells (counted once, by centre) outside it."""

    def __init__(self, *args, sph_region: RegionTest, **kwargs) -> None:
        self.sph_region = sph_region
        super().__init__(*args, **kwargs)

    def _fv_below_split(self) -> tuple[float, float]:
        energy = 0.0
        enstrophy = 0.0
        rho0 = self.fv.rho0
        for name, record in self.fv.output_fields().items():
            xc, yc = record.x_centres, record.y_centres
            dx, dy = float(xc[1] - xc[0]), float(yc[1] - yc[0])
            outside = ~np.asarray(self.sph_region(*np.meshgrid(xc, yc)), bool)
            counted = self.fv.counted_cells(name) & outside
            u, v, w = record.fields["u"], record.fields["v"], record.fields["vorticity"]
            energy += 0.5 * rho0 * float(np.sum(np.where(counted, u * u + v * v, 0.0))) * dx * dy
            enstrophy += float(np.nansum(np.where(counted, w * w, 0.0))) * dx * dy
        return energy, enstrophy

    def _sph_above_split(self) -> tuple[float, float]:
        pa = self.sph.particles
        fluid = (pa.kind == ParticleKind.FLUID) & np.asarray(self.sph_region(pa.x, pa.y), bool)
        omega = self.sph.vorticity()[fluid]
        energy = 0.5 * float(np.sum(pa.m[fluid] * (pa.u[fluid] ** 2 + pa.v[fluid] ** 2)))
        enstrophy = float(np.sum(pa.m[fluid] / pa.rho[fluid] * omega * omega))
        return energy, enstrophy
