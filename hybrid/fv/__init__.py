"""Incompressible finite-volume projection solver on overlapping (chimera) Cartesian blocks.

Five lines make a run::

    block = FVBlock("box", origin=(0, 0), size=(1, 1), shape=(64, 64), boundaries={...})
    layout = FVLayout([block], nu=1e-2)
    layout.set_initial(velocity=lambda x, y: (u0(x, y), v0(x, y)))
    while layout.time < t_end:
        layout.step(layout.stable_dt())
"""
from __future__ import annotations

from hybrid.fv.block import FVBlock
from hybrid.fv.boundary import FreeSlip, Fringe, NoSlip, Outflow, Periodic, PrescribedVelocity
from hybrid.fv.layout import CFL_LIMIT, FVLayout

__all__ = [
    "CFL_LIMIT",
    "FVBlock",
    "FVLayout",
    "FreeSlip",
    "Fringe",
    "NoSlip",
    "Outflow",
    "Periodic",
    "PrescribedVelocity",
]
