"""The lid-driven cavity, FV alone: a unit square, no-slip walls, the lid moving at speed 1,
Re = 100. Run: hybrid run examples/cavity_fv.py"""
from hybrid.setup import FV, BoundaryPart, Edge, Fluid, NoSlip, Rectangle, Scene, Velocity


def lid(x, y, t):
    """The lid's velocity: 1 along x."""
    return 1.0, 0.0


def case(cells: int = 32, re: float = 100.0):
    """The cavity on ``cells`` x ``cells`` cells."""
    scene = Scene(
        domain=Rectangle((0.0, 0.0), (1.0, 1.0)), name="cavity-fv", fluid=Fluid(re=re),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                    BoundaryPart("left", Edge(x=0.0), NoSlip()),
                    BoundaryPart("right", Edge(x=1.0), NoSlip()),
                    BoundaryPart("lid", Edge(y=1.0), Velocity(lid))],
        regions=[FV("cavity", Rectangle((0.0, 0.0), (1.0, 1.0)), 1.0 / cells)])
    return scene.build(parameters={"cells": cells, "re": re}, stop_time=20.0)
