"""The :class:`Simulation` runner: advances models to a stop time and calls callbacks.

A run is a loop of ``dt = min(model.stable_dt())`` (trimmed so the run lands exactly on
every landing :class:`~hybrid.simulation.schedules.TimeInterval` actuation and on
``stop_time``; ``landing`` says how),
``model.step(dt)`` for every model, then the callbacks whose schedules are due, in order of
``priority`` (instability checks first, checkpoints last). Everything a callback or the
runner needs to continue a run identically (schedule counters, output counters) goes into
the checkpoint through ``state()`` / ``load_state()``.

Callback hooks (all optional except ``__call__``): ``priority`` (int, lower first),
``start(sim)`` at the beginning of every :meth:`Simulation.run`, ``__call__(sim)`` when due,
``post_callbacks(sim)`` after all callbacks of a step in which it was due,
``finalize(sim)`` when a run ends without error, ``abort(sim, error)`` when it ends with
one, ``state()`` and ``load_state(state)`` for restarts.
"""
from __future__ import annotations

import copy
import logging
import math
import signal
import threading
import time as _time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from hybrid.protocol import GridOutput, Model, ParticleOutput
from hybrid.simulation.schedules import IterationInterval, Schedule
from hybrid.timing import StageTimers

logger = logging.getLogger(__name__)

STOP_TIME = "stop_time"
STOP_ITERATION = "stop_iteration"
WALL_TIME_LIMIT = "wall_time_limit"
INTERRUPTED = "interrupted"
STOPPED_BY_CALLBACK = "stopped_by_callback"

LANDINGS = ("even", "clip")
"""How a step is trimmed to land on a target time (an output time, ``stop_time``):
``"even"`` makes the last two steps before it equal when a full step would leave a sliver
(a tiny step disturbs schemes whose error depends on dt, such as a pressure projection);
``"clip"`` takes full steps and clips the one that would pass the target, the step
sequence of ``dt = min(stable_dt, target - t)`` loops (reproduces their results bit for bit)."""


class SimulationUnstable(RuntimeError):
    """A non-finite or out-of-bound value stopped the run.

    ``array`` names the state array (or diagnostic), ``index`` the offending entry,
    ``position`` its (x, y) when the array belongs to a particle set or a grid, and
    ``last_good_path`` the file holding the last state that passed the check.
    """

    def __init__(self, reason: str, time: float, step: int, array: str | None = None,
                 index: tuple[int, ...] | None = None, value: float | None = None,
                 position: tuple[float, float] | None = None,
                 location: str | None = None) -> None:
        self.reason = reason
        self.time = time
        self.step = step
        self.array = array
        self.index = index
        self.value = value
        self.position = position
        self.location = location
        self.last_good_path: str | None = None
        super().__init__(self._message())

    def _message(self) -> str:
        parts = [f"{self.reason} at time {self.time!r}, step {self.step}"]
        if self.array is not None:
            parts.append(f"in {self.array!r}")
        if self.index is not None:
            parts.append(f"at index {self.index if len(self.index) > 1 else self.index[0]}")
        if self.value is not None:
            parts.append(f"(value {self.value!r})")
        if self.location is not None:
            parts.append(f"[{self.location}]")
        if self.position is not None:
            parts.append(f"at position x = {self.position[0]!r}, y = {self.position[1]!r}")
        message = " ".join(parts)
        if self.last_good_path:
            message += f"; last good state saved to {self.last_good_path}"
        return message

    def __str__(self) -> str:
        return self._message()


@dataclass
class Callback:
    """A function and the schedule on which the runner calls it."""

    name: str
    function: Callable[["Simulation"], Any]
    schedule: Schedule
    priority: int = 0

    def hook(self, name: str) -> Callable[..., Any] | None:
        return getattr(self.function, name, None)


def _check_model(model: Any, index: int) -> None:
    missing = [name for name in ("time", "step_count", "step", "stable_dt", "diagnostics",
                                 "state_arrays", "load_state", "parameters", "output_fields")
               if not hasattr(model, name)]
    if missing:
        raise ValueError(f"models[{index}] ({type(model).__name__}) does not implement the "
                         f"Model protocol: missing {', '.join(missing)}")


def _optional_positive(name: str, value: float | None, integer: bool = False) -> Any:
    if value is None:
        return None
    if integer:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ValueError(f"{name} = {value!r} is outside the allowed range [0, inf) "
                             "(an integer number of steps)")
        return int(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} must be a number in (0, inf)") from None
    if math.isnan(number) or number <= 0.0:
        raise ValueError(f"{name} = {value!r} is outside the allowed range (0, inf)")
    return number


class Simulation:
    """Advances one or more models together with a shared time step.

    Parameters
    ----------
    models:
        A model or a sequence of models implementing :class:`hybrid.protocol.Model`,
        all at the same time. They are stepped with the same ``dt`` (min of ``stable_dt``).
    stop_time:
        Simulated time at which the run ends (model time units); landed on exactly.
    stop_iteration:
        Step count at which the run ends.
    wall_time_limit:
        Wall-clock seconds after which :meth:`run` returns (checked after each step).
    max_dt:
        Upper bound on the time step (model time units).
    handle_signals:
        Catch SIGINT and SIGTERM during :meth:`run`: finish the current step, run the
        ``finalize`` hooks (a :class:`~hybrid.simulation.callbacks.Checkpointer` writes its
        final checkpoint) and return ``"interrupted"``. A second signal interrupts at once.
    landing:
        How a step is trimmed to land on a target time, one of :data:`LANDINGS`:
        ``"even"`` (default) or ``"clip"``.
    fixed_dt:
        Take every step at this dt (model time units; still trimmed to land on targets)
        instead of ``min(stable_dt)``, which is then not asked: a study of the time error
        prescribes its steps. A model that cannot take the step refuses it in ``step``.
    """

    def __init__(self, models: Model | Iterable[Model], *, stop_time: float = math.inf,
                 stop_iteration: int | None = None, wall_time_limit: float | None = None,
                 max_dt: float | None = None, handle_signals: bool = False,
                 landing: str = "even", fixed_dt: float | None = None) -> None:
        if hasattr(models, "step") or not isinstance(models, (list, tuple)):
            model_list = [models]
        else:
            model_list = list(models)
        if not model_list:
            raise ValueError("models is empty: give at least one model to advance")
        for index, model in enumerate(model_list):
            _check_model(model, index)
        self.models: list[Model] = model_list
        try:
            stop_time = float(stop_time)
        except (TypeError, ValueError):
            raise ValueError(f"stop_time = {stop_time!r} must be a number") from None
        if math.isnan(stop_time) or stop_time < self.time:
            raise ValueError(f"stop_time = {stop_time!r} is outside the allowed range "
                             f"[{self.time!r}, inf] (it must not precede the model time)")
        self.stop_time = stop_time
        self.stop_iteration = _optional_positive("stop_iteration", stop_iteration, integer=True)
        self.wall_time_limit = _optional_positive("wall_time_limit", wall_time_limit)
        self.max_dt = _optional_positive("max_dt", max_dt)
        self.fixed_dt = _optional_positive("fixed_dt", fixed_dt)
        if self.fixed_dt is not None and self.max_dt is not None:
            raise ValueError(f"fixed_dt = {fixed_dt!r} and max_dt = {max_dt!r} are both given; "
                             "give one (fixed_dt sets every step)")
        times = [float(model.time) for model in self.models]
        if max(times) - min(times) > self._tolerance_at(max(abs(t) for t in times), 0.0):
            raise ValueError(f"models start at different times {times}; they must be "
                             "synchronised to be advanced together")
        self.handle_signals = bool(handle_signals)
        if landing not in LANDINGS:
            raise ValueError(f"landing = {landing!r} is not one of {LANDINGS}")
        self.landing = landing
        self.callbacks: dict[str, Callback] = {}
        self.timers = StageTimers()
        # wall seconds in each model's step (the "step" stage holds them all together)
        self.step_seconds = [0.0] * len(self.models)
        self._at_initial_state = False
        self.dt: float = math.nan
        self.stop_reason: str | None = None
        self.wall_time_previous_runs = 0.0
        self._run_wall_start: float | None = None
        self._initialized = False
        self._stop_requested: str | None = None
        self._signal_received: int | None = None
        self._diagnostics_cache: tuple[tuple[int, float], dict[str, float]] | None = None

    # ---- state ---------------------------------------------------------------------------
    @property
    def model(self) -> Model:
        """The first (or only) model."""
        return self.models[0]

    @property
    def time(self) -> float:
        return float(self.models[0].time)

    @property
    def iteration(self) -> int:
        return int(self.models[0].step_count)

    @property
    def wall_time(self) -> float:
        """Wall seconds spent in :meth:`run`, over this and earlier (restarted) runs."""
        current = 0.0 if self._run_wall_start is None else \
            _time.perf_counter() - self._run_wall_start
        return self.wall_time_previous_runs + current

    @property
    def run_wall_time(self) -> float:
        """Wall seconds spent in the current :meth:`run` call."""
        return 0.0 if self._run_wall_start is None else \
            _time.perf_counter() - self._run_wall_start

    @property
    def at_initial_state(self) -> bool:
        """True while the callbacks are called on the initial state of a fresh run (before
        its first step), e.g. for a recorder that samples after steps only."""
        return self._at_initial_state

    @staticmethod
    def _tolerance_at(magnitude: float, dt: float) -> float:
        scale = abs(dt) if math.isfinite(dt) and dt > 0 else 0.0
        return 64.0 * np.finfo(float).eps * max(magnitude, 1e-300) + 1e-9 * scale

    def time_tolerance(self) -> float:
        """Two times closer than this are the same output time (round-off of ``t + dt``)."""
        return self._tolerance_at(abs(self.time), self.dt)

    # ---- callbacks -----------------------------------------------------------------------
    def add_callback(self, function: Callable[["Simulation"], Any],
                     schedule: Schedule | None = None, name: str | None = None,
                     priority: int | None = None) -> str:
        """Call ``function(sim)`` whenever ``schedule`` is due (default: every step).

        Returns the callback's name (unique; used to match restart state)."""
        if not callable(function):
            raise ValueError(f"callback function = {function!r} is not callable")
        schedule = IterationInterval(1) if schedule is None else schedule
        if not hasattr(schedule, "due"):
            raise ValueError(f"schedule = {schedule!r} has no due(sim) method; use "
                             "IterationInterval, TimeInterval or WallTimeInterval")
        if name is None:
            base = getattr(function, "name", None) or getattr(function, "__name__", None) \
                or type(function).__name__
            name, suffix = str(base), 1
            while name in self.callbacks:
                suffix += 1
                name = f"{base}_{suffix}"
        elif name in self.callbacks:
            raise ValueError(f"callback name = {name!r} is already used; names must be unique")
        if priority is None:
            priority = int(getattr(function, "priority", 0))
        self.callbacks[name] = Callback(name, function, schedule, priority)
        return name

    def stop(self, reason: str = STOPPED_BY_CALLBACK) -> None:
        """Ask the run to end after the current step (from a callback)."""
        self._stop_requested = reason

    def _ordered_callbacks(self) -> list[Callback]:
        return sorted(self.callbacks.values(), key=lambda callback: callback.priority)

    def _run_due_callbacks(self) -> None:
        fired = []
        for callback in self._ordered_callbacks():
            if callback.schedule.due(self):
                with self.timers.stage(callback.name):
                    callback.function(self)
                fired.append(callback)
        for callback in fired:
            hook = callback.hook("post_callbacks")
            if hook is not None:
                hook(self)

    def _call_hooks(self, name: str, *args: Any) -> None:
        for callback in self._ordered_callbacks():
            hook = callback.hook(name)
            if hook is not None:
                hook(self, *args)

    # ---- aggregated model views -----------------------------------------------------------
    def diagnostics(self) -> dict[str, float]:
        """Diagnostics of all models (keys prefixed ``m<i>.`` when there are several).

        Computed once per step however many callbacks ask (some cost a neighbour pass)."""
        key = (self.iteration, self.time)
        if self._diagnostics_cache is not None and self._diagnostics_cache[0] == key:
            return dict(self._diagnostics_cache[1])
        if len(self.models) == 1:
            merged = dict(self.models[0].diagnostics())
        else:
            merged = {}
            for index, model in enumerate(self.models):
                merged.update({f"m{index}.{k}": v for k, v in model.diagnostics().items()})
        self._diagnostics_cache = (key, merged)
        return dict(merged)

    def output_fields(self) -> dict[str, ParticleOutput | GridOutput]:
        """Output sets of all models (names prefixed ``m<i>_`` when there are several)."""
        if len(self.models) == 1:
            return dict(self.models[0].output_fields())
        merged: dict[str, ParticleOutput | GridOutput] = {}
        for index, model in enumerate(self.models):
            merged.update({f"m{index}_{k}": v for k, v in model.output_fields().items()})
        return merged

    def parameters(self) -> Any:
        """Parameters of the model (a list of them when there are several)."""
        if len(self.models) == 1:
            return self.models[0].parameters()
        return [model.parameters() for model in self.models]

    def model_timers(self) -> StageTimers:
        """Stage timers of every model; a coupled model's ``all_timers()`` (its own stages
        and those of the solvers inside it, prefixed) when it has one."""
        merged = StageTimers()
        for index, model in enumerate(self.models):
            collect = getattr(model, "all_timers", None)
            timers = collect() if callable(collect) else getattr(model, "timers", None)
            if timers is not None:
                merged.merge(timers, prefix="" if len(self.models) == 1 else f"m{index}.")
        return merged

    # ---- checkpoint ------------------------------------------------------------------------
    def runner_state(self) -> dict[str, Any]:
        """Everything besides the model states needed to continue the run identically."""
        callbacks: dict[str, Any] = {}
        for callback in self.callbacks.values():
            entry: dict[str, Any] = {}
            if hasattr(callback.schedule, "state"):
                entry["schedule"] = callback.schedule.state()  # type: ignore[attr-defined]
            state_hook = callback.hook("state")
            if state_hook is not None:
                entry["callback"] = state_hook()
            callbacks[callback.name] = entry
        return {"initialized": self._initialized, "dt": self.dt,
                "wall_time": self.wall_time, "iteration": self.iteration,
                "time": self.time, "callbacks": callbacks}

    def capture(self) -> dict[str, Any]:
        """A deep copy of the full restart state (model arrays, times, runner state)."""
        return {
            "model_states": [{name: np.array(array, copy=True)
                              for name, array in model.state_arrays().items()}
                             for model in self.models],
            "model_times": [float(model.time) for model in self.models],
            "model_steps": [int(model.step_count) for model in self.models],
            "model_parameters": [copy.deepcopy(model.parameters()) for model in self.models],
            "runner_state": copy.deepcopy(self.runner_state()),
        }

    def checkpoint(self, path: str, metadata: Mapping[str, Any] | None = None,
                   captured: Mapping[str, Any] | None = None) -> str:
        """Write a checkpoint of the current (or a ``captured``) state atomically."""
        from hybrid.output.hdf5 import write_checkpoint

        payload = captured if captured is not None else self.capture()
        write_checkpoint(path, payload["model_states"], payload["model_times"],
                         payload["model_steps"], payload["model_parameters"],
                         payload["runner_state"], metadata)
        return str(path)

    def restore(self, source: Any) -> None:
        """Load a checkpoint (a path or a :class:`~hybrid.output.hdf5.Checkpoint`) into the
        models and callbacks. Add the callbacks first so their state can be restored."""
        from hybrid.output.hdf5 import Checkpoint, read_checkpoint

        checkpoint = source if isinstance(source, Checkpoint) else read_checkpoint(source)
        if len(checkpoint.model_states) != len(self.models):
            raise ValueError(f"checkpoint holds {len(checkpoint.model_states)} model(s), the "
                             f"simulation has {len(self.models)}")
        for index, model in enumerate(self.models):
            stored = checkpoint.model_parameters[index]
            current = _json_round_trip(model.parameters())
            if stored != current:
                raise ValueError(f"models[{index}] parameters differ from the checkpoint's: "
                                 f"{_parameter_difference(stored, current)}")
        for index, model in enumerate(self.models):
            model.load_state(checkpoint.model_states[index], checkpoint.model_times[index],
                             checkpoint.model_steps[index])
        self._diagnostics_cache = None
        state = checkpoint.runner_state
        dt = state.get("dt", math.nan)
        self.dt = float(dt) if isinstance(dt, (int, float)) else math.nan
        self.wall_time_previous_runs = float(state.get("wall_time", 0.0))
        self._initialized = bool(state.get("initialized", True))
        saved = state.get("callbacks", {})
        for callback in self.callbacks.values():
            entry = saved.get(callback.name)
            if entry is None:
                logger.warning("callback %r has no state in the checkpoint; it starts afresh",
                               callback.name)
                if hasattr(callback.schedule, "skip_past"):
                    callback.schedule.skip_past(self.time, self.time_tolerance())
                continue
            if "schedule" in entry and hasattr(callback.schedule, "load_state"):
                callback.schedule.load_state(entry["schedule"])  # type: ignore[attr-defined]
            load_hook = callback.hook("load_state")
            if load_hook is not None:
                load_hook(entry.get("callback", {}))
        for name in saved:
            if name not in self.callbacks:
                logger.warning("checkpoint has state for callback %r, which this simulation "
                               "does not have", name)

    # ---- time stepping ---------------------------------------------------------------------
    def _next_dt(self) -> float:
        if self.fixed_dt is not None:
            dt = self.fixed_dt
        else:
            dt = min(float(model.stable_dt()) for model in self.models)
        if not math.isfinite(dt) or dt <= 0.0:
            raise SimulationUnstable(f"stable_dt() returned {dt!r} (must be finite and > 0)",
                                     self.time, self.iteration, array="stable_dt",
                                     value=dt)
        if self.max_dt is not None:
            dt = min(dt, self.max_dt)
        t = self.time
        tolerance = self._tolerance_at(abs(t), dt)
        targets = [self.stop_time]
        for callback in self.callbacks.values():
            next_time = getattr(callback.schedule, "next_time", None)
            if next_time is not None and getattr(callback.schedule, "land", True):
                targets.append(next_time(self))
        trimmed = dt
        for target in targets:
            gap = target - t
            if not math.isfinite(gap) or gap <= tolerance:
                continue
            if gap <= dt:
                trimmed = min(trimmed, gap)
            elif gap < 2.0 * dt and self.landing == "even":
                # Two equal steps instead of a full one and a sliver.
                trimmed = min(trimmed, 0.5 * gap)
        return trimmed

    def _check_synchronised(self) -> None:
        times = [float(model.time) for model in self.models]
        if max(times) - min(times) > self.time_tolerance():
            raise RuntimeError(f"models drifted apart in time: {times}")

    def _pending_stop(self) -> str | None:
        if self._stop_requested is not None:
            return self._stop_requested
        if self.time >= self.stop_time - self.time_tolerance():
            return STOP_TIME
        if self.stop_iteration is not None and self.iteration >= self.stop_iteration:
            return STOP_ITERATION
        if self.wall_time_limit is not None and self.run_wall_time >= self.wall_time_limit:
            return WALL_TIME_LIMIT
        return None

    def run(self) -> str:
        """Advance until a stop condition; returns the reason (``"stop_time"``,
        ``"stop_iteration"``, ``"wall_time_limit"``, ``"interrupted"`` or a callback's)."""
        if math.isinf(self.stop_time) and self.stop_iteration is None \
                and self.wall_time_limit is None:
            raise ValueError("the simulation has no stop condition: give stop_time, "
                             "stop_iteration or wall_time_limit")
        self._stop_requested = None
        self._signal_received = None
        self._run_wall_start = _time.perf_counter()
        previous_handlers = self._install_signal_handlers()
        reason: str | None = None
        try:
            for callback in self.callbacks.values():
                if hasattr(callback.schedule, "reset"):
                    callback.schedule.reset()  # type: ignore[attr-defined]
            self._call_hooks("start")
            if not self._initialized:
                self._initialized = True
                self._at_initial_state = True
                try:
                    self._run_due_callbacks()
                finally:
                    self._at_initial_state = False
            while True:
                reason = self._pending_stop()
                if reason is not None:
                    break
                dt = self._next_dt()
                with self.timers.stage("step"):
                    for index, model in enumerate(self.models):
                        started = _time.perf_counter()
                        try:
                            model.step(dt)
                        except SimulationUnstable:
                            raise
                        except (ValueError, ArithmeticError, IndexError) as error:
                            # a model that cannot take the step (a particle through a wall
                            # sampled outside its field, a singular solve, ...) stops the
                            # run like an instability: where, when, and the last good state
                            raise SimulationUnstable(
                                f"model step failed ({type(error).__name__}: {error})",
                                self.time, self.iteration,
                                location=f"model {index} ({type(model).__name__})") from error
                        self.step_seconds[index] += _time.perf_counter() - started
                self.dt = dt
                self._check_synchronised()
                self._run_due_callbacks()
                if self._signal_received is not None:
                    reason = INTERRUPTED
                    logger.warning("signal %d received: stopping at time %r, step %d",
                                   self._signal_received, self.time, self.iteration)
                    break
        except Exception as error:
            self._restore_signal_handlers(previous_handlers)
            self._call_hooks("abort", error)
            self._close_run()
            raise
        self._restore_signal_handlers(previous_handlers)
        self.stop_reason = reason
        with self.timers.stage("finalize"):
            self._call_hooks("finalize")
        self._close_run()
        return reason

    def _close_run(self) -> None:
        if self._run_wall_start is not None:
            self.wall_time_previous_runs += _time.perf_counter() - self._run_wall_start
            self._run_wall_start = None

    # ---- signals ---------------------------------------------------------------------------
    def _install_signal_handlers(self) -> dict[int, Any]:
        if not self.handle_signals or threading.current_thread() is not threading.main_thread():
            return {}
        previous: dict[int, Any] = {}

        def handler(signum: int, frame: Any) -> None:
            if self._signal_received is not None:
                # Second signal: the user insists; give back the default behaviour.
                self._restore_signal_handlers(previous)
                raise KeyboardInterrupt
            self._signal_received = signum

        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, handler)
        return previous

    @staticmethod
    def _restore_signal_handlers(previous: dict[int, Any]) -> None:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        previous.clear()

    @property
    def signal_received(self) -> int | None:
        """The signal that interrupted the last run, if any."""
        return self._signal_received


def _json_round_trip(value: Any) -> Any:
    import json

    from hybrid.output.provenance import to_json

    return json.loads(to_json(value))


def _parameter_difference(stored: Any, current: Any) -> str:
    if isinstance(stored, dict) and isinstance(current, dict):
        keys = sorted(set(stored) | set(current))
        differences = [f"{k}: checkpoint {stored.get(k)!r} vs model {current.get(k)!r}"
                       for k in keys if stored.get(k) != current.get(k)]
        return "; ".join(differences[:5])
    return f"checkpoint {stored!r} vs model {current!r}"
