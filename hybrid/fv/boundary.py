"""Boundary conditions of one side of a finite-volume block.

A side is one of ``left``, ``right``, ``bottom``, ``top``. Its condition is one of

* :class:`Periodic` -- both opposite sides must be periodic;
* :class:`NoSlip` -- wall at rest;
* :class:`FreeSlip` -- wall with zero normal velocity and zero shear;
* :class:`PrescribedVelocity` -- wall or inflow whose velocity is a callable
  ``velocity(x, y, t) -> (u, v)``;
* :class:`Outflow` -- an open side ("do nothing"): zero normal gradient of both velocity
  components and a reference pressure; the normal velocity on the side is solved for;
  optionally a sponge before it that damps the velocity along the side;
* :class:`Fringe` -- an overset side: the ghost cells outside it take their values from
  another block (chimera donor) or from an external solution.

Strings ``"periodic"``, ``"no_slip"``, ``"free_slip"``, ``"outflow"`` and ``"fringe"`` are
accepted in place of the objects.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Union

import math

import numpy as np

SIDES = ("left", "right", "bottom", "top")

VelocityFunction = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Periodic:
    """The side is glued to the opposite side."""

    kind: str = "periodic"


@dataclass(frozen=True)
class NoSlip:
    """A wall at rest: u = v = 0 on the wall."""

    kind: str = "no_slip"


@dataclass(frozen=True)
class FreeSlip:
    """A wall with zero normal velocity and zero tangential stress."""

    kind: str = "free_slip"


@dataclass(frozen=True)
class PrescribedVelocity:
    """Velocity imposed on the side: ``velocity(x, y, t) -> (u, v)`` on arrays of points.

    The normal component sets the face values on the side (inflow or outflow where it is
    not zero), the tangential component the no-slip value (a moving lid, for instance).
    """

    velocity: VelocityFunction
    kind: str = "velocity"

    def evaluate(self, x: np.ndarray, y: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        u, v = self.velocity(x, y, t)
        return (np.broadcast_to(np.asarray(u, dtype=float), np.shape(x)),
                np.broadcast_to(np.asarray(v, dtype=float), np.shape(x)))


@dataclass(frozen=True)
class Outflow:
    """An open side: ``du/dn = dv/dn = 0`` and ``p = pressure`` on the side.

    The faces on the side are unknowns of the momentum equation and of the projection
    (their ghosts beyond the side mirror the interior), and the pressure is a Dirichlet
    condition there: the Poisson problem of a region touching an outflow is regular, and
    the outflow flux is whatever makes every cell divergence-free (see docs/decisions.md,
    "Outflow: a Dirichlet side of the Poisson problem").

    ``sponge_length`` > 0 damps the velocity component along the side within that distance
    of it at the rate ``sponge_rate (1 - d / sponge_length)^2`` (``d`` the distance from
    the side; :func:`hybrid.fv.stepping.sponge_damping`), so that what reaches the side is
    the flow along its normal that a do-nothing condition presumes (docs/decisions.md, "A
    sponge before an FV outflow"). Both zero (the default): no sponge.
    """

    pressure: float = 0.0
    sponge_length: float = 0.0
    sponge_rate: float = 0.0
    kind: str = "outflow"

    def __post_init__(self) -> None:
        for name in ("pressure", "sponge_length", "sponge_rate"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or (name != "pressure" and value < 0.0):
                allowed = "finite" if name == "pressure" else "finite and >= 0"
                raise ValueError(f"Outflow {name} = {getattr(self, name)!r} must be {allowed}")
            object.__setattr__(self, name, value)
        if (self.sponge_length > 0.0) != (self.sponge_rate > 0.0):
            raise ValueError(f"Outflow sponge_length = {self.sponge_length!r} and sponge_rate = "
                             f"{self.sponge_rate!r} must be both positive (a sponge) or both 0 (none)")


@dataclass(frozen=True)
class Fringe:
    """An overset side: ghost values come from another block or an external solution."""

    kind: str = "fringe"


BoundaryCondition = Union[Periodic, NoSlip, FreeSlip, PrescribedVelocity, Outflow, Fringe]

_BY_NAME = {"periodic": Periodic, "no_slip": NoSlip, "free_slip": FreeSlip, "outflow": Outflow,
            "fringe": Fringe}

WALL_KINDS = ("no_slip", "free_slip", "velocity")


def as_boundary_condition(value: object, block: str, side: str) -> BoundaryCondition:
    """Turn a string or a condition object into a condition object, or raise ValueError."""
    if isinstance(value, (Periodic, NoSlip, FreeSlip, PrescribedVelocity, Outflow, Fringe)):
        return value
    if isinstance(value, str) and value in _BY_NAME:
        return _BY_NAME[value]()
    if callable(value):
        return PrescribedVelocity(value)
    raise ValueError(
        f"block {block!r}: boundary {side!r} = {value!r} is not one of "
        f"{sorted(_BY_NAME)}, a PrescribedVelocity or a callable velocity(x, y, t)"
    )


def describe(condition: BoundaryCondition) -> str:
    """A JSON-friendly name of a condition (the callable of a prescribed velocity by name)."""
    if isinstance(condition, PrescribedVelocity):
        name = getattr(condition.velocity, "__qualname__", type(condition.velocity).__name__)
        return f"velocity:{name}"
    if isinstance(condition, Outflow):
        sponge = (f",sponge={condition.sponge_length:.17g}@{condition.sponge_rate:.17g}"
                  if condition.sponge_length > 0.0 else "")
        return f"outflow:p={condition.pressure:.17g}{sponge}"
    return condition.kind
