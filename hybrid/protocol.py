"""The small protocols the coupling layer and the runner speak.

* :class:`ExternalSolution` is what an interface asks of the solution on its far side:
  an analytic field, another SPH domain, an FV layout all implement ``sample``.
* :class:`Model` is what the :class:`~hybrid.simulation.Simulation` runner asks of any
  solver it advances (an SPH domain, an FV layout, a coupled pair).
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
