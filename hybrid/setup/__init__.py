"""The setup layer: declare a hybrid case from its geometry (:mod:`.scene`), check it
(:mod:`.checks`) and derive its models (:mod:`.derive`); TOML scene files
(:mod:`.scene_file`) and the picture of a scene (:mod:`.show`)."""
from __future__ import annotations

from hybrid.setup.scene import (FV, SPH, Analytic, Body, BoundaryPart, Edge, Fluid, FreeSlip,
                                FreeSurface, InitialState, NoSlip, Outflow, Periodic, Scene,
                                SceneError, Velocity)
from hybrid.setup.shapes import Difference, Disc, Intersection, Level, Polygon, Rectangle, Union

__all__ = ["FV", "SPH", "Analytic", "Body", "BoundaryPart", "Difference", "Disc", "Edge", "Fluid",
           "FreeSlip", "FreeSurface", "InitialState", "Intersection", "Level", "NoSlip", "Outflow",
           "Periodic", "Polygon", "Rectangle", "Scene", "SceneError", "Union", "Velocity"]
