"""The cavity builder as it was before the setup layer (hybrid/cases/cavity.py at commit
d426ee4), kept as the reference its rebuild must reproduce (tests/setup/test_cavity_setup.py)."""
from __future__ import annotations

import numpy as np

from hybrid.fv.block import FVBlock
from hybrid.fv.boundary import PrescribedVelocity
from hybrid.fv.layout import FVLayout


def legacy_cavity_layout(n: int, reynolds: float, cfl: float = 0.5, **options) -> FVLayout:
    """Unit cavity of ``n x n`` cells, lid u = 1 on top, nu = 1 / Re."""
    if reynolds <= 0:
        raise ValueError(f"reynolds = {reynolds} must be > 0")
    lid = PrescribedVelocity(lambda x, y, t: (np.ones_like(x), np.zeros_like(x)))
    block = FVBlock("cavity", (0.0, 0.0), (1.0, 1.0), (n, n),
                    {"left": "no_slip", "right": "no_slip", "bottom": "no_slip", "top": lid})
    layout = FVLayout([block], nu=1.0 / reynolds, cfl=cfl, **options)
    layout.set_initial()
    return layout
