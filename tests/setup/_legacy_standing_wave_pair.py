"""The two-domain standing wave as it was built before it was a scene of two SPH regions
(hybrid/cases/standing_wave.py at commit d426ee4: two one-domain builders and the coupling
by hand), kept as the reference its rebuild must reproduce (tests/setup)."""
from __future__ import annotations

import math
from typing import Any

from _legacy_standing_wave_fv import legacy_make_standing_wave
from hybrid.cases.standing_wave import StandingWavePair, snap_to_lattice


def legacy_make_standing_wave_pair(upper_lambda_over_dx: int, lower_lambda_over_dx: int, re: float = 1500.0,
                                   interface_level: float = -0.25, *, manage_filling: bool = False,
                                   band_width: float | None = None, max_substeps: int = 256,
                                   **options: Any) -> StandingWavePair:
    from hybrid.coupling.sph_sph import CoupledSPH

    wavelength = options.get("wavelength", 1.0)
    depth = options.get("depth", 0.5)
    coarse_resolution = min(int(upper_lambda_over_dx), int(lower_lambda_over_dx))
    level = snap_to_lattice(float(interface_level), coarse_resolution, wavelength, depth)
    upper = legacy_make_standing_wave(upper_lambda_over_dx, re, (level, 0.0), manage_filling=manage_filling,
                                      band_width=band_width, **options)
    lower = legacy_make_standing_wave(lower_lambda_over_dx, re, (-depth, level), manage_filling=manage_filling,
                                      band_width=band_width, **options)
    for name, domain, key in (("upper", upper, "lower"), ("lower", lower, "upper")):
        if not math.isclose(domain.interface_levels[key], level, rel_tol=0, abs_tol=1e-9 * depth):
            raise ValueError(f"the {name} domain's lattice has no line at the interface level {level:.9g}")
    names = ("upper", "lower")
    coarse, fine = upper, lower
    if lower_lambda_over_dx < upper_lambda_over_dx:
        coarse, fine = lower, upper
        names = ("lower", "upper")
    coupled = CoupledSPH(coarse.model, fine.model, coarse.bands, fine.bands, names=names,
                         max_substeps=max_substeps)
    return StandingWavePair(coupled=coupled, upper=upper, lower=lower, interface_level=level)
