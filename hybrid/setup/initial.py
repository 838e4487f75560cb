"""The initial state a scene declares, as each solver takes it: the velocity and the
incompressible (FV) and weakly compressible (SPH) pressures."""
from __future__ import annotations

from typing import Callable

import numpy as np

from hybrid.protocol import FieldSample
from hybrid.setup.hydrostatic import hydrostatic_pressure
from hybrid.setup.plan import free_surface_level
from hybrid.setup.scene import Scene


# -- the initial state ------------------------------------------------------------------------
def initial_velocity(scene: Scene, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    velocity = scene.fluid.initial.velocity
    if velocity is None:
        return np.zeros_like(x, dtype=float), np.zeros_like(x, dtype=float)
    u, v = velocity(x, y)
    return (np.broadcast_to(np.asarray(u, float), np.shape(x)),
            np.broadcast_to(np.asarray(v, float), np.shape(x)))


def surface_height(scene: Scene) -> float:
    """The height of the free surface, or the top of the domain where there is none."""
    level = free_surface_level(scene)
    return level[0] if level is not None else scene.box.y1


def incompressible_pressure(scene: Scene) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The FV's initial (total) pressure: the declared callable, or the hydrostatic column
    ``-rho0 g (y - y_s)`` under the surface (the domain's top without one)."""
    pressure = scene.fluid.initial.pressure
    if callable(pressure):
        return pressure
    rho0, (gx, gy) = scene.fluid.rho0, scene.fluid.gravity
    surface = surface_height(scene)

    def hydrostatic(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        p = -rho0 * -gy * (np.asarray(y, float) - surface)
        return p + rho0 * gx * (np.asarray(x, float) - scene.box.x0) if gx else p

    return hydrostatic


def sph_pressure(scene: Scene, c0: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The SPH's initial pressure: the declared callable or the exact weakly compressible
    column (:func:`~hybrid.setup.hydrostatic.hydrostatic_pressure`)."""
    pressure = scene.fluid.initial.pressure
    if callable(pressure):
        return np.broadcast_to(np.asarray(pressure(x, y), float), np.shape(x)).copy()
    gy = scene.fluid.gravity[1]
    if gy == 0.0:
        return np.zeros(np.shape(x))
    surface = surface_height(scene)
    return hydrostatic_pressure(y - surface if surface else y, scene.fluid.rho0, -gy, c0,
                                scene.fluid.initial.hydrostatic)


class InitialField:
    """The declared initial state as an external solution (pressure from the SPH's state
    equation side): what a band holds until the coupling hands it the neighbour's field."""

    def __init__(self, scene: Scene, c0: float) -> None:
        self.scene = scene
        self.c0 = float(c0)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        x, y = np.asarray(x, float), np.asarray(y, float)
        u, v = initial_velocity(self.scene, x, y)
        return FieldSample(sph_pressure(self.scene, self.c0, x, y), np.array(u), np.array(v))
