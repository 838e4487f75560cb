"""Run models to a stop time and return sampled time series, with the standard callbacks.

Studies (the validation scripts) need the same thing again and again: step one or more
models to ``stop_time``, sample some quantities at output times or every N steps, stop on
a non-finite state, print a progress line, and know where the wall time went.
:func:`run_sampled` is that loop on :class:`~hybrid.simulation.runner.Simulation`, so the
progress line, the NaN check and the timers are the same in every study.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, TextIO

import numpy as np

from hybrid.simulation.callbacks import InstabilityCheck, ProgressMessenger, Recorder
from hybrid.simulation.runner import Simulation, SimulationUnstable
from hybrid.simulation.schedules import IterationInterval, Schedule, WallTimeInterval

UNSTABLE = "unstable"


@dataclass
class SampledRun:
    """What :func:`run_sampled` returns: the samples, the simulation (its timers, per-model
    step seconds, final state) and why it stopped (``"unstable"`` with ``error`` set when
    the instability check or a failing step stopped it and ``catch_unstable`` was on)."""

    samples: dict[str, np.ndarray]
    simulation: Simulation
    stop_reason: str
    error: SimulationUnstable | None = None

    @property
    def stable(self) -> bool:
        return self.error is None

    @property
    def step_seconds(self) -> float:
        """Wall seconds in the models' steps (the solvers' cost, without the callbacks)."""
        return self.simulation.timers.seconds.get("step", 0.0)

    @property
    def sampling_seconds(self) -> float:
        """Wall seconds in the sample function."""
        return self.simulation.timers.seconds.get(Recorder.name, 0.0)


def run_sampled(models: Any, stop_time: float,
                sample: Callable[[Simulation], Mapping[str, float]] | None = None,
                schedule: Schedule | None = None, *, label: str = "", initial: bool = True,
                check_interval: int = 1,
                bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
                progress_interval: float | None = 10.0, landing: str = "clip",
                max_dt: float | None = None, fixed_dt: float | None = None,
                stop_iteration: int | None = None, stream: TextIO | None = None,
                callbacks: Iterable[tuple[Callable[[Simulation], Any], Schedule]] = (),
                catch_unstable: bool = False) -> SampledRun:
    """Advance ``models`` to ``stop_time``, recording ``sample(sim)`` when ``schedule`` is due.

    ``schedule`` defaults to every step; a :class:`~hybrid.simulation.schedules.TimeInterval`
    lands the steps on its output times. ``initial=False`` records after steps only. The
    state is checked for non-finite values (and ``bounds``, see
    :class:`~hybrid.simulation.callbacks.InstabilityCheck`) every ``check_interval`` steps;
    a progress line goes to ``stream`` (stderr) every ``progress_interval`` wall seconds
    (``None``: none). ``landing`` is the runner's (``"clip"``: full steps, the last before a
    target clipped to it); ``max_dt``, ``fixed_dt`` and ``stop_iteration`` are the runner's
    too (``stop_time=math.inf`` with ``stop_iteration``: a fixed number of steps). Extra
    ``callbacks`` are ``(function, schedule)`` pairs.
    An instability raises :class:`SimulationUnstable` unless ``catch_unstable``: then the
    run returns with the samples so far and ``stop_reason = "unstable"``.
    """
    if isinstance(check_interval, bool) or not isinstance(check_interval, int) \
            or check_interval < 1:
        raise ValueError(f"check_interval = {check_interval!r} is outside the allowed range "
                         "[1, inf) (an integer number of steps)")
    if progress_interval is not None and not (math.isfinite(progress_interval)
                                              and progress_interval > 0):
        raise ValueError(f"progress_interval = {progress_interval!r} is outside the allowed "
                         "range (0, inf) (wall seconds), or None for no progress line")
    sim = Simulation(models, stop_time=stop_time, stop_iteration=stop_iteration,
                     landing=landing, max_dt=max_dt, fixed_dt=fixed_dt)
    sim.add_callback(InstabilityCheck(bounds=bounds), IterationInterval(check_interval))
    recorder = None
    if sample is not None:
        recorder = Recorder(sample, initial=initial)
        sim.add_callback(recorder, schedule)
    for function, function_schedule in callbacks:
        sim.add_callback(function, function_schedule)
    if progress_interval is not None:
        prefix = f"[{label}] " if label else ""
        sim.add_callback(ProgressMessenger(stream, label=prefix),
                         WallTimeInterval(progress_interval))
    error = None
    try:
        reason = sim.run()
    except SimulationUnstable as unstable:
        if not catch_unstable:
            raise
        error, reason = unstable, UNSTABLE
    samples = recorder.columns() if recorder is not None else {}
    return SampledRun(samples, sim, reason, error)
