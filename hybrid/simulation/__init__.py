"""Running models: the :class:`Simulation` runner, its schedules and standard callbacks.

Five lines run a model to a stop time with progress, snapshots and checkpoints::

    from hybrid.simulation import Simulation, TimeInterval, WallTimeInterval, callbacks
    sim = Simulation(model, stop_time=1.0, handle_signals=True)
    sim.add_callback(callbacks.ProgressMessenger(), WallTimeInterval(2.0))
    sim.add_callback(callbacks.SnapshotWriter("out"), TimeInterval(0.1))
    sim.run()

A case (:class:`Case`, :mod:`hybrid.simulation.case`) runs with every standard output by
:func:`run_case` (:mod:`hybrid.simulation.run`), as ``hybrid run`` runs it.
"""
from __future__ import annotations

from hybrid.simulation import callbacks
from hybrid.simulation.callbacks import (Checkpointer, HistoryWriter, InstabilityCheck,
                                         ProgressMessenger, Recorder, SnapshotWriter)
from hybrid.simulation.case import Case, CaseSpec, Parameter, declare_case
from hybrid.simulation.run import RunPlan, RunResult, run_case
from hybrid.simulation.runner import Simulation, SimulationUnstable
from hybrid.simulation.sampled import SampledRun, run_sampled
from hybrid.simulation.schedules import AnyOf, IterationInterval, TimeInterval, WallTimeInterval

__all__ = [
    "AnyOf", "Case", "CaseSpec", "Checkpointer", "HistoryWriter", "InstabilityCheck",
    "IterationInterval", "Parameter", "ProgressMessenger", "Recorder", "RunPlan",
    "RunResult", "SampledRun", "Simulation", "SimulationUnstable", "SnapshotWriter",
    "TimeInterval", "WallTimeInterval", "callbacks", "declare_case", "run_case",
    "run_sampled",
]
