"""The small protocols the coupling layer and the runner speak.

* :class:`ExternalSolution` is what an interface asks of the solution on its far side:
  an analytic field, another SPH domain, an FV layout all implement ``sample``.
* :class:`Model` is what the :class:`~hybrid.simulation.Simulation` runner asks of any
  solver it advances (an SPH domain, an FV layout, a coupled pair).
* :class:`Watched` is one quantity a model watches for the runner's instability check
  (:meth:`Model.watch`): a value, the range it must stay in and why, and where it sits.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


class FieldSample(NamedTuple):
    """Pressure and velocity at a set of points (1-D arrays of equal length)."""

    p: np.ndarray
    u: np.ndarray
    v: np.ndarray


@runtime_checkable
class ExternalSolution(Protocol):
    """A solution that can be evaluated at arbitrary points and times."""

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> FieldSample:
        """p, u, v at points (x, y) at time t. Pressure is total (hydrostatic included)."""
        ...


@dataclass
class ParticleOutput:
    """A particle set for snapshots: positions and per-particle 1-D fields of length n."""

    x: np.ndarray
    y: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class GridOutput:
    """A Cartesian block for snapshots: cell-centre coordinates (1-D) and cell fields of
    shape (len(y_centres), len(x_centres)), interpolated to centres."""

    x_centres: np.ndarray
    y_centres: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Watched:
    """One quantity a model watches: its current extreme value, the range it must stay in
    (``None`` for no bound on that side), why that range, and where the extreme sits (which
    part of the model, and its (x, y) when it has one).

    A value outside its range means the model has left the regime its parameters were
    chosen for (a weakly compressible fluid compressed beyond its design Mach number, an
    incompressible field that is no longer divergence-free): the run is stopped, as for a
    non-finite value."""

    value: float
    lower: float | None
    upper: float | None
    reason: str
    location: str | None = None
    position: tuple[float, float] | None = None

    def inside(self) -> bool:
        """True when the value is finite and within its range."""
        value = float(self.value)
        if value != value or value in (float("inf"), float("-inf")):
            return False
        return (self.lower is None or value >= self.lower) and (self.upper is None or value <= self.upper)

    def prefixed(self, prefix: str) -> "Watched":
        """The same quantity with its location named inside a larger model."""
        location = prefix if self.location is None else f"{prefix}: {self.location}"
        return Watched(self.value, self.lower, self.upper, self.reason, location, self.position)


@runtime_checkable
class Model(Protocol):
    """A solver that owns its state and advances it."""

    time: float
    step_count: int

    def step(self, dt: float) -> None:
        """Advance the state by dt (and ``time`` by dt, ``step_count`` by one)."""
        ...

    def stable_dt(self) -> float:
        """Largest dt the model accepts for its next step."""
        ...

    def diagnostics(self) -> dict[str, float]:
        """Scalar diagnostics (kinetic energy, mass, max speed, ...)."""
        ...

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Every array needed to restart bit for bit (copies or views)."""
        ...

    def load_state(self, arrays: dict[str, np.ndarray], time: float, step_count: int) -> None:
        """Restore what :meth:`state_arrays` gave."""
        ...

    def parameters(self) -> dict[str, Any]:
        """The full, JSON-serialisable parameters of the model."""
        ...

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        """Named particle sets and grids for snapshots and ParaView export."""
        ...

    def watch(self) -> dict[str, Watched]:
        """The quantities whose range the runner's instability check enforces, by name
        (empty if the model watches nothing beyond finiteness)."""
        ...
