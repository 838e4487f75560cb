"""A user's case file for the tests: the toy model with a declared range on one parameter.

Run it with ``hybrid run tests/data/tiny_case.py --set cells=12``."""
from __future__ import annotations

from hybrid.simulation.case import Case, Parameter, declare_case
from hybrid.cases.toy import ToyModel


@declare_case(parameters=(Parameter("cells", int, 8, "grid cells per side", "cells", 4, 64),),
              stop_time=0.1, time_unit="s")
def tiny(cells: int = 8, wind: float = 1.0, swirl: float = 0.0, label: str = "a",
         upwind: bool = False) -> Case:
    """A tiny diffusing grid with particles carried by a uniform wind."""
    return Case(name="tiny", model=ToyModel(cells=cells, particles_per_side=4, wind=wind,
                                           swirl=swirl))
