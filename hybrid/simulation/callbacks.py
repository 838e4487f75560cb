"""Standard callbacks: progress line, instability check, samples, snapshots, history,
checkpoints.

Priorities order the callbacks within a step: the instability check runs first (nothing is
written from a broken state), writers next, the checkpoint last (so it records the state
after every other callback of the step has run, and a restart repeats none of them).
"""
from __future__ import annotations

import logging
import math
import os
import sys
import time as _time
from pathlib import Path
from typing import Any, Callable, Mapping, TextIO

import numpy as np

from hybrid.protocol import GridOutput, ParticleOutput
from hybrid.simulation.runner import Simulation, SimulationUnstable

logger = logging.getLogger(__name__)

PRIORITY_CHECK = -100
PRIORITY_WRITER = 0
PRIORITY_PROGRESS = 50
PRIORITY_CHECKPOINT = 100


def _format_duration(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--:--"
    seconds = int(round(seconds))
    hours, remainder = divmod(seconds, 3600)
    minutes, seconds = divmod(remainder, 60)
    return f"{hours:d}:{minutes:02d}:{seconds:02d}"


class ProgressMessenger:
    """One line per call on ``stream`` (stderr by default)::

        t = <time> / <stop time> (<share>%)  step <n>  dt <dt>  <rate> steps/s  wall <h:mm:ss>  ETA <h:mm:ss>

    Steps per second and ETA use the progress since the previous line. A line is printed
    when a run starts and when it ends too.
    """

    priority = PRIORITY_PROGRESS
    name = "progress"

    def __init__(self, stream: TextIO | None = None, label: str = "") -> None:
        self.stream = stream
        self.label = label
        self._last_wall = 0.0
        self._last_time = 0.0
        self._last_iteration = 0

    def _write(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        stream.write(text + "\n")
        stream.flush()

    def _remember(self, sim: Simulation) -> None:
        self._last_wall = _time.perf_counter()
        self._last_time = sim.time
        self._last_iteration = sim.iteration

    def start(self, sim: Simulation) -> None:
        target = "" if math.isinf(sim.stop_time) else f" to t = {sim.stop_time:.6g}"
        self._write(f"{self.label}starting at t = {sim.time:.6g}, step {sim.iteration}"
                    f"{target}")
        self._remember(sim)

    def __call__(self, sim: Simulation) -> None:
        now = _time.perf_counter()
        elapsed = max(now - self._last_wall, 1e-12)
        steps_per_second = (sim.iteration - self._last_iteration) / elapsed
        time_rate = (sim.time - self._last_time) / elapsed
        remaining = []
        if math.isfinite(sim.stop_time) and time_rate > 0:
            remaining.append((sim.stop_time - sim.time) / time_rate)
        if sim.stop_iteration is not None and steps_per_second > 0:
            remaining.append((sim.stop_iteration - sim.iteration) / steps_per_second)
        if sim.wall_time_limit is not None:
            remaining.append(sim.wall_time_limit - sim.run_wall_time)
        eta = min(remaining) if remaining else math.nan
        if math.isfinite(sim.stop_time) and sim.stop_time > 0:
            where = f"t = {sim.time:.6g} / {sim.stop_time:.6g} " \
                    f"({100.0 * sim.time / sim.stop_time:5.1f}%)"
        else:
            where = f"t = {sim.time:.6g}"
        self._write(f"{self.label}{where}  step {sim.iteration}  dt {sim.dt:.3e}  "
                    f"{steps_per_second:.4g} steps/s  wall {_format_duration(sim.wall_time)}"
                    f"  ETA {_format_duration(eta)}")
        self._remember(sim)

    def finalize(self, sim: Simulation) -> None:
        self._write(f"{self.label}stopped ({sim.stop_reason}) at t = {sim.time:.6g}, step "
                    f"{sim.iteration}, after {sim.run_wall_time:.2f} s of wall time")


def first_non_finite(arrays: Mapping[str, np.ndarray]) -> tuple[str, tuple[int, ...], float] | None:
    """Name, index and value of the first non-finite entry of any floating array."""
    for name, array in arrays.items():
        values = np.asarray(array)
        if not (np.issubdtype(values.dtype, np.floating)
                or np.issubdtype(values.dtype, np.complexfloating)):
            continue
        finite = np.isfinite(values)
        if not finite.all():
            index = np.unravel_index(int(np.argmin(finite.ravel())), values.shape) \
                if values.ndim else ()
            index = tuple(int(i) for i in index)
            return name, index, values[index].item()
    return None


def locate(model: Any, array_name: str, array: np.ndarray,
           index: tuple[int, ...]) -> tuple[str | None, tuple[float, float] | None]:
    """Which particle set or grid an entry of a state array belongs to, and its position.

    A model may answer itself with ``locate(array_name, index) -> (label, (x, y))``;
    otherwise an array whose first dimension equals the size of exactly one particle set is
    taken to be per-particle, and one shaped like a grid's fields to be per-cell."""
    own = getattr(model, "locate", None)
    if own is not None:
        try:
            return own(array_name, index)
        except Exception:  # the model is in a broken state; fall back to shapes
            logger.debug("model.locate failed", exc_info=True)
    try:
        outputs = model.output_fields()
    except Exception:
        return None, None
    shape = np.shape(array)
    particle_sets = [(name, record) for name, record in outputs.items()
                     if isinstance(record, ParticleOutput) and shape[:1] == np.shape(record.x)]
    if len(particle_sets) == 1 and index:
        name, record = particle_sets[0]
        i = index[0]
        return f"particle {i} of set {name!r}", (float(record.x[i]), float(record.y[i]))
    for name, record in outputs.items():
        if isinstance(record, GridOutput) and len(shape) >= 2 and \
                shape[-2:] == (np.size(record.y_centres), np.size(record.x_centres)):
            j, i = index[-2], index[-1]
            return (f"cell (row {j}, column {i}) of grid {name!r}",
                    (float(record.x_centres[i]), float(record.y_centres[j])))
    return None, None


class InstabilityCheck:
    """Stops the run when a state array holds a non-finite value, a quantity a model
    watches leaves its range (``model.watch()``, :class:`~hybrid.protocol.Watched`:
    an SPH domain's density beyond the weakly compressible range, say; ``watch=False``
    skips them) or a bounded quantity leaves its bounds; writes the last state that passed
    (kept in memory) to ``last_good_path`` first.

    ``bounds`` maps names to ``(lower, upper)`` (``None`` for no bound). A name that is a
    state array bounds every entry of it (cheap, and the offending entry is located, e.g.
    ``{"u": (-5.0, 5.0)}``); any other name is a diagnostic (e.g.
    ``{"max_speed": (None, 5.0)}``), and only then are the diagnostics computed. The saved
    file is a checkpoint: a run can restart from it (with other parameters, for example a
    smaller time step).
    """

    priority = PRIORITY_CHECK
    name = "instability_check"

    def __init__(self, last_good_path: str | os.PathLike | None = None,
                 bounds: Mapping[str, tuple[float | None, float | None]] | None = None,
                 metadata: Mapping[str, Any] | None = None, watch: bool = True) -> None:
        self.last_good_path = None if last_good_path is None else Path(last_good_path)
        self.watch = bool(watch)
        self.bounds = dict(bounds or {})
        for key, pair in self.bounds.items():
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise ValueError(f"bounds[{key!r}] = {pair!r} must be a (lower, upper) pair")
        self.metadata = dict(metadata or {})
        self._last_good: dict[str, Any] | None = None
        self._passed = False
        self.saved_path: str | None = None

    def check(self, sim: Simulation) -> None:
        """Raise :class:`SimulationUnstable` if the current state is broken."""
        diagnostic_bounds = dict(self.bounds)
        for model_index, model in enumerate(sim.models):
            arrays = model.state_arrays()
            prefix = f"m{model_index}." if len(sim.models) > 1 else ""
            found = first_non_finite(arrays)
            if found is not None:
                name, index, value = found
                label, position = locate(model, name, np.asarray(arrays[name]), index)
                raise SimulationUnstable("non-finite value", sim.time, sim.iteration,
                                         array=prefix + name, index=index, value=value,
                                         position=position, location=label)
            watch = getattr(model, "watch", None) if self.watch else None
            for name, watched in (watch() if watch is not None else {}).items():
                if not watched.inside():
                    raise SimulationUnstable(
                        f"watched quantity outside [{watched.lower}, {watched.upper}] "
                        f"({watched.reason})", sim.time, sim.iteration, array=prefix + name,
                        value=float(watched.value), position=watched.position,
                        location=watched.location)
            for name in [key for key in diagnostic_bounds if key in arrays]:
                lower, upper = diagnostic_bounds[name]
                values = np.asarray(arrays[name])
                outside = np.zeros(values.shape, dtype=bool)
                if lower is not None:
                    outside |= values < lower
                if upper is not None:
                    outside |= values > upper
                if outside.any():
                    index = tuple(int(i) for i in np.unravel_index(int(np.argmax(outside)),
                                                                   values.shape))
                    label, position = locate(model, name, values, index)
                    raise SimulationUnstable(
                        f"value out of bounds [{lower}, {upper}]", sim.time, sim.iteration,
                        array=prefix + name, index=index, value=values[index].item(),
                        position=position, location=label)
        for model in sim.models:
            for name in list(diagnostic_bounds):
                if name in model.state_arrays():
                    del diagnostic_bounds[name]
        if not diagnostic_bounds:
            return
        diagnostics = sim.diagnostics()
        for key, (lower, upper) in diagnostic_bounds.items():
            if key not in diagnostics:
                raise ValueError(f"bounds names {key!r}, which is neither a state array nor a "
                                 f"diagnostic of the model (diagnostics: {sorted(diagnostics)})")
            value = float(diagnostics[key])
            if not math.isfinite(value):
                raise SimulationUnstable("non-finite diagnostic", sim.time, sim.iteration,
                                         array=key, value=value)
            if (lower is not None and value < lower) or (upper is not None and value > upper):
                raise SimulationUnstable(
                    f"diagnostic out of bounds [{lower}, {upper}]", sim.time, sim.iteration,
                    array=key, value=value)

    def __call__(self, sim: Simulation) -> None:
        self._passed = False
        self.check(sim)
        self._passed = True

    def post_callbacks(self, sim: Simulation) -> None:
        # Captured after all callbacks of the step so that a restart from it repeats none;
        # only when there is a file to save it to (a copy of every state array per check).
        if self._passed and self.last_good_path is not None:
            self._last_good = sim.capture()

    def abort(self, sim: Simulation, error: BaseException) -> None:
        if self._last_good is None or self.last_good_path is None or self.saved_path:
            return
        self.last_good_path.parent.mkdir(parents=True, exist_ok=True)
        metadata = dict(self.metadata, reason=str(error))
        self.saved_path = sim.checkpoint(str(self.last_good_path), metadata, self._last_good)
        if isinstance(error, SimulationUnstable):
            error.last_good_path = self.saved_path
        logger.error("run failed; last good state (time %r, step %d) saved to %s",
                     self._last_good["model_times"][0], self._last_good["model_steps"][0],
                     self.saved_path)


class Recorder:
    """Keeps a row ``{"time", "step", **sample(sim)}`` each time it is called: the time
    series a study needs at its output times (a :class:`TimeInterval` schedule lands the
    steps on them) or every N steps.

    ``sample(sim)`` returns a mapping of names to numbers (all rows the same names).
    ``initial=False`` skips the initial state of a fresh run (samples after steps only).
    The rows go into the checkpoint, so a restarted run continues the same series.
    """

    priority = PRIORITY_WRITER
    name = "samples"

    def __init__(self, sample: Callable[[Simulation], Mapping[str, float]],
                 initial: bool = True, name: str | None = None) -> None:
        if not callable(sample):
            raise ValueError(f"Recorder sample = {sample!r} is not callable")
        self.sample = sample
        self.initial = bool(initial)
        if name is not None:
            self.name = name
        self.rows: list[dict[str, float]] = []

    def __call__(self, sim: Simulation) -> None:
        if sim.at_initial_state and not self.initial:
            return
        row = {"time": sim.time, "step": float(sim.iteration)}
        row.update({key: float(value) for key, value in self.sample(sim).items()})
        self.rows.append(row)

    def column(self, key: str) -> np.ndarray:
        """One quantity over the rows, as an array."""
        if self.rows and key not in self.rows[0]:
            raise KeyError(f"Recorder has no column {key!r}; it has {sorted(self.rows[0])}")
        return np.array([row[key] for row in self.rows], dtype=float)

    def columns(self) -> dict[str, np.ndarray]:
        """Every quantity over the rows, as arrays (``time`` and ``step`` included)."""
        keys = list(self.rows[0]) if self.rows else ["time", "step"]
        return {key: self.column(key) for key in keys}

    def state(self) -> dict[str, Any]:
        return {"rows": [dict(row) for row in self.rows]}

    def load_state(self, state: Mapping[str, Any]) -> None:
        self.rows = [dict(row) for row in state.get("rows", [])]


class SnapshotWriter:
    """Writes ``<directory>/<prefix>XXXXX.h5`` (particles and grids of every model, time,
    step, parameters, version, git commit) each time it is called."""

    priority = PRIORITY_WRITER
    name = "snapshots"

    def __init__(self, directory: str | os.PathLike, prefix: str = "snap_",
                 metadata: Mapping[str, Any] | None = None) -> None:
        self.directory = Path(directory)
        self.prefix = prefix
        self.metadata = dict(metadata or {})
        self.next_index = 0
        self.written: list[Path] = []

    def path(self, index: int) -> Path:
        return self.directory / f"{self.prefix}{index:05d}.h5"

    def __call__(self, sim: Simulation) -> None:
        from hybrid.output.hdf5 import write_snapshot

        self.directory.mkdir(parents=True, exist_ok=True)
        path = write_snapshot(self.path(self.next_index), sim.output_fields(), sim.time,
                              sim.iteration, sim.parameters(), self.metadata)
        self.written.append(path)
        self.next_index += 1

    def state(self) -> dict[str, Any]:
        return {"next_index": self.next_index}

    def load_state(self, state: Mapping[str, Any]) -> None:
        self.next_index = int(state.get("next_index", 0))
        # Snapshots written after the checkpoint by the interrupted run are stale.
        for stale in sorted(self.directory.glob(f"{self.prefix}[0-9][0-9][0-9][0-9][0-9].h5")):
            if int(stale.stem[len(self.prefix):]) >= self.next_index:
                stale.unlink()


class HistoryWriter:
    """Appends a row of diagnostics (time, step, dt, wall seconds, then the models'
    diagnostics) to a CSV file each time it is called; keeps the rows in ``rows``.

    The columns are fixed by the first row; later keys are ignored (logged once), missing
    ones written as ``nan``.
    """

    priority = PRIORITY_WRITER
    name = "history"

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.columns: list[str] | None = None
        self.rows: list[dict[str, float]] = []
        self._warned = False

    def __call__(self, sim: Simulation) -> None:
        from hybrid.output.history import LEADING_COLUMNS, append_history_row

        row: dict[str, float] = {"time": sim.time, "step": sim.iteration,
                                 "dt": sim.dt, "wall_seconds": sim.wall_time}
        row.update({k: float(v) for k, v in sim.diagnostics().items()})
        if self.columns is None:
            self.columns = list(LEADING_COLUMNS) + [k for k in row if k not in LEADING_COLUMNS]
            if self.path.exists():
                self.path.unlink()
        extra = [k for k in row if k not in self.columns]
        if extra and not self._warned:
            logger.warning("history: diagnostics %s appeared after the first row; not written",
                           extra)
            self._warned = True
        self.path.parent.mkdir(parents=True, exist_ok=True)
        append_history_row(self.path, row, self.columns)
        self.rows.append({k: row.get(k, math.nan) for k in self.columns})

    def state(self) -> dict[str, Any]:
        return {"rows": len(self.rows), "columns": self.columns}

    def load_state(self, state: Mapping[str, Any]) -> None:
        from hybrid.output.history import history_rows, read_history, write_history

        count = int(state.get("rows", 0))
        self.columns = state.get("columns")
        self.rows = []
        if count == 0 or self.columns is None:
            self.columns = None
            return
        if not self.path.is_file():
            raise ValueError(f"restart needs the history file {str(self.path)!r} written by "
                             f"the interrupted run ({count} rows); it does not exist")
        _, rows = history_rows(read_history(self.path))
        if len(rows) < count:
            raise ValueError(f"history file {str(self.path)!r} has {len(rows)} rows, the "
                             f"checkpoint expects at least {count}")
        # Rows written after the checkpoint by the interrupted run are dropped.
        self.rows = rows[:count]
        write_history(self.path, self.rows, self.columns)


class Checkpointer:
    """Writes the restart state to ``path`` (atomically) when due and, if ``at_end``,
    when the run ends (stop time, wall-time limit, SIGINT/SIGTERM). Refuses to write a
    state with non-finite values, so the file on disk is always the last good one."""

    priority = PRIORITY_CHECKPOINT
    name = "checkpoint"

    def __init__(self, path: str | os.PathLike, at_end: bool = True,
                 metadata: Mapping[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.at_end = at_end
        self.metadata = dict(metadata or {})
        self.written = 0

    def __call__(self, sim: Simulation) -> None:
        for model_index, model in enumerate(sim.models):
            found = first_non_finite(model.state_arrays())
            if found is not None:
                name, index, value = found
                raise SimulationUnstable(
                    "non-finite value (checkpoint not written; the previous one is kept)",
                    sim.time, sim.iteration, array=name, index=index, value=value)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        sim.checkpoint(str(self.path), self.metadata)
        self.written += 1

    def finalize(self, sim: Simulation) -> None:
        if self.at_end:
            self(sim)
