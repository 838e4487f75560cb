"""A case run to its stop time with the standard outputs, from Python or ``hybrid run``.

:func:`run_case` is the Python entry point::

    from hybrid.cases.registry import get_case
    from hybrid.simulation.run import run_case
    result = run_case(get_case("toy").build_case({"cells": 32}), "runs/toy")

It writes what ``hybrid run`` writes: ``snap_XXXXX.h5`` snapshots, ``history.csv``,
``checkpoint.h5`` (``last_good.h5`` when a run turns unstable), the case's report,
``results.json`` / ``results.md``, ``diagnostics.png`` / ``fields.png`` and a ParaView
series. A :class:`RunPlan` holds every option, validated (with the output directory) before
any work, so that the command line can refuse bad input before building the case.
"""
from __future__ import annotations

import importlib
import logging
import math
import os
import shutil
import tempfile
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from hybrid.simulation.case import Case, CaseSpec

logger = logging.getLogger(__name__)

CHECKPOINT_NAME = "checkpoint.h5"
LAST_GOOD_NAME = "last_good.h5"
HISTORY_NAME = "history.csv"

DEFAULT_SNAPSHOTS = 10
DEFAULT_HISTORY_ROWS = 50
DEFAULT_CHECKPOINT_WALL = 300.0
DEFAULT_PROGRESS_WALL = 2.0
DEFAULT_CHECK_STEPS = 10

UNSTABLE = "unstable"


def optional_import(module: str, attribute: str) -> Any:
    """``module.attribute``, or ``None`` when the module (or a package above it) is not
    part of this installation; an import error inside it is raised. For the optional
    pieces of other layers (the setup layer's scene files and pictures), imported by name
    so that an installation without them still runs every built-in case."""
    try:
        loaded = importlib.import_module(module)
    except ModuleNotFoundError as error:
        if error.name is not None and (module == error.name or
                                       module.startswith(error.name + ".")):
            return None
        raise
    return getattr(loaded, attribute)


# ---- option checks ------------------------------------------------------------------------------
def positive(name: str, text: Any, upper: float = math.inf) -> float:
    """A number in (0, upper]; ``ValueError`` naming the option otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {text!r} must be a number in (0, {upper:g}]") from None
    if not math.isfinite(value) or value <= 0.0 or value > upper:
        raise ValueError(f"{name} = {text!r} is outside the allowed range (0, {upper:g}]")
    return value


def positive_int(name: str, text: Any) -> int:
    """An integer in [1, inf); ``ValueError`` naming the option otherwise."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{name} = {text!r} must be an integer in [1, inf)") from None
    if value < 1:
        raise ValueError(f"{name} = {text!r} is outside the allowed range [1, inf)")
    return value


def thread_count(text: Any, name: str = "--threads") -> int:
    """A thread count in [1, numba's count on this machine]."""
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{name} = {text!r} must be an integer in [1, {most}]") from None
    if not 1 <= value <= most:
        raise ValueError(f"{name} = {text!r} is outside the allowed range [1, {most}] "
                         "(numba's thread count on this machine)")
    return value


def check_output_directory(out: Path, name: str = "--out") -> None:
    """Refuse an output directory that cannot be created or written, without creating it:
    a scratch directory is made (and removed) in its nearest existing ancestor."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"{name} = {str(out)!r} exists and is not a directory")
    ancestor = out if out.exists() else next(
        (parent for parent in out.absolute().parents if parent.exists()), Path("/"))
    if not ancestor.is_dir():
        raise ValueError(f"{name} = {str(out)!r} cannot be created: {str(ancestor)!r} is not "
                         "a directory")
    try:
        probe = tempfile.mkdtemp(prefix=".hybrid-write-check-", dir=ancestor)
        os.rmdir(probe)
    except OSError as error:
        verb = "written" if out.exists() else "created"
        raise ValueError(f"{name} = {str(out)!r} cannot be {verb}: {error.strerror or error} "
                         f"in {str(ancestor)!r}") from None


# ---- the plan ----------------------------------------------------------------------------------
@dataclass
class RunPlan:
    """Everything a run will do, validated before any of it is done.

    ``t_end`` is ``None`` until :meth:`complete` when neither the options nor the spec give
    a stop time (a case whose builder says it); the output times wait for it.
    ``overrides``: the text settings a scene file was loaded with, kept for a restart."""

    spec: CaseSpec
    parameters: dict[str, Any]
    out: Path
    t_end: float | None = None
    snapshot_interval: float | None = None
    history_interval: float | None = None
    checkpoint_interval: float = DEFAULT_CHECKPOINT_WALL
    wall_time_limit: float | None = None
    max_steps: int | None = None
    check_interval: int = DEFAULT_CHECK_STEPS
    progress_interval: float = DEFAULT_PROGRESS_WALL
    threads: int | None = None
    quiet: bool = False
    export_vtu: bool = True
    checkpoint: Any = None
    restart_path: Path | None = None
    case_source: str | None = None
    overrides: dict[str, str] | None = None
    _given_intervals: dict[str, Any] = field(default_factory=dict, repr=False)
    _stored_options: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def validated(cls, spec: CaseSpec, values: Mapping[str, Any] | None = None, *,
                  out: str | os.PathLike | None = None, t_end: Any = None,
                  snapshot_interval: Any = None, history_interval: Any = None,
                  checkpoint_interval: Any = None, wall_time_limit: Any = None,
                  max_steps: Any = None, check_interval: Any = None,
                  progress_interval: Any = None, threads: Any = None, quiet: bool = False,
                  export_vtu: bool = True, checkpoint: Any = None,
                  restart_path: str | os.PathLike | None = None,
                  case_source: str | None = None) -> RunPlan:
        """A plan from option values (numbers or command-line text), each checked against
        its range; on a restart (``checkpoint``, a read ``Checkpoint``) the parameters and
        output times must agree with the checkpoint's. The output directory is checked too
        (created and writable) but not created."""
        given = dict(values or {})
        stored_metadata = checkpoint.metadata if checkpoint is not None else {}
        if checkpoint is not None:
            stored = spec.validate(stored_metadata.get("parameters", {}))
            for name, value in spec.validate(given).items():
                if name in given and value != stored[name]:
                    raise ValueError(f"parameter {name!r} = {given[name]!r} differs from the "
                                     f"checkpoint's {stored[name]!r}; a restart keeps the "
                                     "parameters of the run it continues")
            parameters = stored
        else:
            parameters = spec.validate(given)
        options = dict(stored_metadata.get("run_options", {}))
        plan = cls(spec=spec, parameters=parameters, out=Path("."), checkpoint=checkpoint,
                   restart_path=None if restart_path is None else Path(restart_path),
                   case_source=case_source, quiet=bool(quiet), export_vtu=bool(export_vtu))
        plan._stored_options = options
        plan._given_intervals = {"--snapshot-interval": snapshot_interval,
                                 "--history-interval": history_interval}
        t_end_text = t_end if t_end is not None else \
            options.get("t_end", spec.default_stop_time)
        if t_end_text is not None:
            plan._set_stop_time(t_end_text)
        elif snapshot_interval is not None or history_interval is not None:
            for name, text in plan._given_intervals.items():  # the type now, the range later
                if text is not None:
                    positive(name, text)
        plan.checkpoint_interval = DEFAULT_CHECKPOINT_WALL if checkpoint_interval is None \
            else positive("--checkpoint-interval", checkpoint_interval)
        plan.wall_time_limit = None if wall_time_limit is None else \
            positive("--wall-time-limit", wall_time_limit)
        plan.max_steps = None if max_steps is None else positive_int("--max-steps", max_steps)
        plan.check_interval = DEFAULT_CHECK_STEPS if check_interval is None else \
            positive_int("--check-interval", check_interval)
        plan.progress_interval = DEFAULT_PROGRESS_WALL if progress_interval is None else \
            positive("--progress-interval", progress_interval)
        plan.threads = None if threads is None else thread_count(threads)
        if out is not None:
            plan.out = Path(out)
        elif restart_path is not None:
            plan.out = Path(restart_path).resolve().parent
        else:
            plan.out = Path("runs") / spec.name
        check_output_directory(plan.out)
        return plan

    def _set_stop_time(self, text: Any) -> None:
        self.t_end = self.spec.validate_stop_time(text)
        if self.checkpoint is not None and self.t_end < self.checkpoint.time:
            raise ValueError(f"--t-end = {text!r} is before the checkpoint's time "
                             f"{self.checkpoint.time!r}; allowed [{self.checkpoint.time!r}, "
                             f"{self.spec.max_stop_time:g}]")
        self.snapshot_interval = self._interval(
            "--snapshot-interval", "snapshot_interval", self.t_end / DEFAULT_SNAPSHOTS)
        self.history_interval = self._interval(
            "--history-interval", "history_interval", self.t_end / DEFAULT_HISTORY_ROWS)

    def _interval(self, name: str, key: str, default: float) -> float:
        given, stored = self._given_intervals.get(name), self._stored_options.get(key)
        if given is not None:
            value = positive(name, given, self.t_end)
            if stored is not None and value != float(stored):
                raise ValueError(f"{name} = {given!r} differs from the checkpoint's "
                                 f"{stored!r}; a restart keeps the output times of the run "
                                 "it continues")
            return value
        if stored is not None:
            return float(stored)
        return default

    def complete(self, case: Case) -> None:
        """Take the stop time from the built case when the plan has none yet."""
        if self.t_end is not None:
            return
        if case.stop_time is None:
            raise ValueError(f"case {self.spec.name!r} gives no stop time: pass --t-end T")
        self._set_stop_time(case.stop_time)

    def metadata(self, case: Case | None = None) -> dict[str, Any]:
        """What a checkpoint needs to continue this run (case, parameters, output times)."""
        parameters = dict(case.parameters) if case is not None else dict(self.parameters)
        metadata = {"case": self.spec.name, "parameters": parameters,
                    "run_options": {"t_end": self.t_end,
                                    "snapshot_interval": self.snapshot_interval,
                                    "history_interval": self.history_interval}}
        if self.case_source:
            metadata["case_source"] = self.case_source
        if self.overrides is not None:  # a scene file is rebuilt from the same text
            metadata["overrides"] = dict(self.overrides)
        return metadata


# ---- the run ------------------------------------------------------------------------------------
@dataclass
class RunResult:
    """How a run ended: ``status`` (a :class:`~hybrid.simulation.runner.Simulation` stop
    reason or ``"unstable"``), the simulation, the run's wall time, the files written with
    what each holds, and the instability when there was one."""

    status: str
    simulation: Any
    wall_seconds: float
    results: dict[str, Any]
    written: list[tuple[Path, str]]
    instability: Any = None


def prepare_directory(plan: RunPlan) -> None:
    """Create the output directory; a fresh run removes an earlier run's outputs there, a
    restart elsewhere copies the history it continues."""
    plan.out.mkdir(parents=True, exist_ok=True)
    if plan.checkpoint is None:
        for stale in list(plan.out.glob("snap_[0-9][0-9][0-9][0-9][0-9].h5")) + \
                [plan.out / HISTORY_NAME, plan.out / LAST_GOOD_NAME]:
            if stale.exists():
                stale.unlink()
        return
    source_dir = plan.restart_path.resolve().parent
    if source_dir != plan.out.resolve() and (source_dir / HISTORY_NAME).exists():
        shutil.copyfile(source_dir / HISTORY_NAME, plan.out / HISTORY_NAME)


def build_simulation(plan: RunPlan, case: Case) -> tuple[Any, dict[str, Any]]:
    """The simulation of a validated plan with the standard callbacks (instability check,
    history, snapshots, checkpoints, progress), and those callbacks by name."""
    from hybrid.simulation.callbacks import (Checkpointer, HistoryWriter, InstabilityCheck,
                                             ProgressMessenger, SnapshotWriter)
    from hybrid.simulation.runner import Simulation
    from hybrid.simulation.schedules import (AnyOf, IterationInterval, TimeInterval,
                                             WallTimeInterval)

    plan.complete(case)
    model = case.model
    stop_iteration = None if plan.max_steps is None else model.step_count + plan.max_steps
    if plan.checkpoint is not None and plan.max_steps is not None:
        stop_iteration = plan.checkpoint.step + plan.max_steps
    sim = Simulation(model, stop_time=plan.t_end, stop_iteration=stop_iteration,
                     wall_time_limit=plan.wall_time_limit, handle_signals=True)
    metadata = plan.metadata(case)
    parts = {
        "check": InstabilityCheck(plan.out / LAST_GOOD_NAME, bounds=case.bounds(),
                                  metadata=metadata),
        "history": HistoryWriter(plan.out / HISTORY_NAME),
        "snapshots": SnapshotWriter(plan.out, metadata=metadata),
        "checkpoint": Checkpointer(plan.out / CHECKPOINT_NAME, at_end=True, metadata=metadata),
    }
    sim.add_callback(parts["check"], IterationInterval(plan.check_interval), name="check")
    sim.add_callback(parts["history"], TimeInterval(plan.history_interval), name="history")
    sim.add_callback(parts["snapshots"], TimeInterval(plan.snapshot_interval), name="snapshots")
    sim.add_callback(parts["checkpoint"],
                     AnyOf(TimeInterval(plan.snapshot_interval),
                           WallTimeInterval(plan.checkpoint_interval)), name="checkpoint")
    if not plan.quiet:
        parts["progress"] = ProgressMessenger(label=f"[{plan.spec.name}] ")
        sim.add_callback(parts["progress"], WallTimeInterval(plan.progress_interval),
                         name="progress")
    return sim, parts


def execute(plan: RunPlan, case: Case) -> RunResult:
    """Run a built case by a validated plan and write every output (see the module's
    docstring). An instability ends the run with status ``"unstable"``, not an exception."""
    from hybrid.output.results import write_run_results
    from hybrid.simulation.runner import INTERRUPTED, SimulationUnstable

    if plan.threads is not None:
        import numba

        numba.set_num_threads(plan.threads)
    plan.complete(case)
    prepare_directory(plan)
    sim, parts = build_simulation(plan, case)
    if plan.checkpoint is not None:
        sim.restore(plan.checkpoint)
        logger.info("restarted from %s at time %r, step %d", plan.restart_path, sim.time,
                    sim.iteration)
    start_iteration = sim.iteration
    wall_start = _time.perf_counter()
    try:
        status = sim.run()
    except SimulationUnstable as error:
        wall = _time.perf_counter() - wall_start
        results = write_run_results(plan.out, _summary(plan, case, sim, UNSTABLE, wall,
                                                       start_iteration), {
            "instability": {"message": str(error), "time": error.time, "step": error.step,
                            "array": error.array, "index": error.index,
                            "position": error.position,
                            "last_good_path": error.last_good_path}})
        return RunResult(UNSTABLE, sim, wall, results,
                         [(plan.out / "results.json", "run summary (also results.md)")],
                         instability=error)
    wall = _time.perf_counter() - wall_start
    extra: dict[str, Any] = {}
    written: list[tuple[Path, str]] = []
    if status != INTERRUPTED:
        extra["report"] = _report(plan, case)
        if plan.export_vtu:
            from hybrid.output.vtu import export_vtu

            written.append((export_vtu(plan.out)[0],
                            "ParaView: open it for every particle set and grid over time"))
    results = write_run_results(plan.out, _summary(plan, case, sim, status, wall,
                                                   start_iteration), extra)
    written.append((plan.out / "results.json", "run summary (also results.md)"))
    written += _figures(plan, case)
    for name, what in (("report.md", "error against the reference solution"),
                       ("report.png", "figure of the report")):
        if status != INTERRUPTED and (plan.out / name).is_file():
            written.append((plan.out / name, what))
    written.append((plan.out / CHECKPOINT_NAME, "restart state (hybrid run --restart FILE)"))
    return RunResult(status, sim, wall, results, written)


def run_case(case: Case, out_dir: str | os.PathLike, **options: Any) -> RunResult:
    """Run ``case`` into ``out_dir`` with the outputs of ``hybrid run``. ``options`` are
    those of :meth:`RunPlan.validated` (``t_end``, ``snapshot_interval``, ``max_steps``,
    ``quiet``, ...); the stop time defaults to the case's."""
    from hybrid.simulation.case import CaseSpec

    spec = CaseSpec(name=case.name, description=case.description, parameters=(),
                    build=lambda: case, default_stop_time=case.stop_time,
                    time_unit=case.time_unit)
    options.setdefault("quiet", True)
    plan = RunPlan.validated(spec, out=out_dir, **options)
    plan.parameters = dict(case.parameters)
    return execute(plan, case)


def _summary(plan: RunPlan, case: Case, sim: Any, status: str, wall: float,
             start_iteration: int) -> dict[str, Any]:
    diagnostics: dict[str, Any] = {}
    try:
        diagnostics = sim.diagnostics()
    except Exception:  # a broken state may not even give diagnostics
        logger.debug("diagnostics failed", exc_info=True)
    steps = sim.iteration - start_iteration
    return {"case": plan.spec.name, "parameters": dict(case.parameters), "t_end": plan.t_end,
            "status": status, "time": sim.time, "steps": sim.iteration,
            "wall_seconds": wall, "steps_per_second": steps / wall if wall > 0 else None,
            "final_diagnostics": diagnostics,
            "timers": {"model": sim.model_timers().as_dict(), "runner": sim.timers.as_dict()}}


def _report(plan: RunPlan, case: Case) -> dict[str, Any]:
    if case.report is None:
        return {}
    from hybrid.output.history import read_history

    history = read_history(plan.out / HISTORY_NAME)
    return dict(case.report(plan.out, history, case.model) or {})


def _figures(plan: RunPlan, case: Case) -> list[tuple[Path, str]]:
    """``diagnostics.png`` and ``fields.png``; for a coupled model the fields are drawn by
    ``hybrid.output.fields_figure`` (every solver in one axes) when it is installed."""
    from hybrid.output.plotting import plot_run

    written: list[tuple[Path, str]] = []
    try:
        figures = plot_run(plan.out)
    except ValueError as error:
        logger.warning("no figures: %s", error)
        return written
    written.append((figures[0], "diagnostics against time"))
    fields = figures[1] if len(figures) > 1 else None
    draw_fields = optional_import("hybrid.output.fields_figure", "draw_fields")
    if draw_fields is not None and _is_coupled(case.model):
        fields = draw_fields(case.model, plan.out / "fields.png", case.scene)
    if fields is not None:
        written.append((Path(fields), "fields at the end"))
    return written


def _is_coupled(model: Any) -> bool:
    """Whether the model couples solvers: SPH with FV, or several SPH domains."""
    return getattr(model, "domains", None) is not None or \
        (getattr(model, "sph", None) is not None and getattr(model, "fv", None) is not None)
