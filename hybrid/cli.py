"""The ``hybrid`` command: list cases, run one, export to ParaView, plot.

Exit codes of ``hybrid run``: 0 finished (stop time, step or wall-time limit; the last two
leave a checkpoint to continue from), 1 bad input or failure, 2 bad command line,
3 numerical instability (the last good state is in ``DIR/last_good.h5``),
130 / 143 stopped by SIGINT / SIGTERM after writing ``DIR/checkpoint.h5``.
"""
from __future__ import annotations

import argparse
import inspect
import logging
import math
import shutil
import signal
import sys
import time as _time
from pathlib import Path
from typing import Any, Sequence

from hybrid.cases.registry import CaseSpec, cli_flags, get_case, list_cases

logger = logging.getLogger("hybrid.cli")

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNSTABLE = 3

CHECKPOINT_NAME = "checkpoint.h5"
LAST_GOOD_NAME = "last_good.h5"
HISTORY_NAME = "history.csv"

DEFAULT_SNAPSHOTS = 10
DEFAULT_HISTORY_ROWS = 50
DEFAULT_CHECKPOINT_WALL = 300.0
DEFAULT_PROGRESS_WALL = 2.0
DEFAULT_CHECK_STEPS = 10


def _flag_help(flag: str, generic: str) -> str:
    entries = cli_flags(list_cases(include_unavailable=True)).get(flag, [])
    details = "; ".join(f"{case}: {parameter.describe()}" for case, parameter in entries)
    return f"{generic} ({details})" if details else generic


def _stop_time_help() -> str:
    details = "; ".join(f"{spec.name}: default {spec.default_stop_time:g}"
                        f"{' ' + spec.time_unit if spec.time_unit else ''}, allowed "
                        f"(0, {spec.max_stop_time:g}]"
                        for spec in list_cases(include_unavailable=True))
    return (f"stop time T in the case's time unit ({details}). On --restart, a later "
            "stop time extends the run")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybrid",
        description="Run the hybrid SPH / finite-volume cases, export them for ParaView and "
                    "plot them. Start with 'hybrid list', then 'hybrid run CASE'.",
        epilog="Example: hybrid run toy --out runs/toy && hybrid export runs/toy --vtu && "
               "hybrid plot runs/toy")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="log details (INFO level) on stderr")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands.required = True

    listing = commands.add_parser(
        "list", help="list the cases with their parameters, defaults, ranges and units",
        description="List the cases with their parameters, defaults, ranges and units.")
    listing.add_argument("--all", action="store_true",
                         help="also list cases whose solver modules are not installed")

    run = commands.add_parser(
        "run", help="run a case",
        description="Run a case: validate every parameter, build the model, advance it with a "
                    "progress line on stderr, write DIR/snap_XXXXX.h5 snapshots, "
                    "DIR/history.csv, DIR/checkpoint.h5, DIR/results.json, DIR/results.md, the "
                    "figures DIR/diagnostics.png and DIR/fields.png, the case's report "
                    "(DIR/report.md) and a ParaView series DIR/vtu/series.pvd.",
        epilog="Exit codes: 0 done, 1 error, 2 bad command line, 3 numerical instability "
               "(last good state in DIR/last_good.h5), 130/143 stopped by SIGINT/SIGTERM "
               "(continue with --restart DIR/checkpoint.h5).")
    run.add_argument("case", nargs="?", metavar="CASE",
                     help="case name (see 'hybrid list'); may be omitted with --restart")
    run.add_argument("--resolution", metavar="N", default=None,
                     help=_flag_help("resolution", "resolution of the case"))
    run.add_argument("--re", metavar="RE", default=None,
                     help=_flag_help("re", "Reynolds number"))
    run.add_argument("--t-end", metavar="T", default=None, help=_stop_time_help())
    run.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                     dest="settings",
                     help="set any other case parameter (repeatable), e.g. --set "
                          "diffusivity=0.02; 'hybrid list' shows names, units, ranges")
    run.add_argument("--out", metavar="DIR", default=None,
                     help="output directory (default: runs/CASE; with --restart: the "
                          "checkpoint's directory). Old snapshots there are replaced")
    run.add_argument("--restart", metavar="FILE", default=None,
                     help="continue from a checkpoint (DIR/checkpoint.h5 or "
                          "DIR/last_good.h5); the case and its parameters are read from it, "
                          "so no other option is needed; the continued run equals an "
                          "uninterrupted one bit for bit")
    run.add_argument("--snapshot-interval", metavar="T", default=None,
                     help=f"simulated time between HDF5 snapshots, in the case's time unit "
                          f"(default: t_end / {DEFAULT_SNAPSHOTS}; allowed (0, t_end])")
    run.add_argument("--history-interval", metavar="T", default=None,
                     help=f"simulated time between rows of history.csv, in the case's time "
                          f"unit (default: t_end / {DEFAULT_HISTORY_ROWS}; allowed (0, t_end])")
    run.add_argument("--checkpoint-interval", metavar="S", default=None,
                     help=f"wall-clock seconds between checkpoints (default "
                          f"{DEFAULT_CHECKPOINT_WALL:g} s; a checkpoint is also written at "
                          f"every snapshot and at the end; allowed (0, inf))")
    run.add_argument("--wall-time-limit", metavar="S", default=None,
                     help="stop after S wall-clock seconds, leaving a checkpoint to continue "
                          "from (default: no limit; allowed (0, inf))")
    run.add_argument("--max-steps", metavar="N", default=None,
                     help="stop after N more time steps, leaving a checkpoint (default: no "
                          "limit; allowed [1, inf))")
    run.add_argument("--check-interval", metavar="N", default=None,
                     help=f"steps between checks for non-finite values (default "
                          f"{DEFAULT_CHECK_STEPS}; allowed [1, inf))")
    run.add_argument("--progress-interval", metavar="S", default=None,
                     help=f"wall-clock seconds between progress lines on stderr (default "
                          f"{DEFAULT_PROGRESS_WALL:g} s; allowed (0, inf))")
    run.add_argument("--threads", metavar="N", default=None,
                     help="threads of the compiled loops (default: all the machine's, as "
                          "numba counts them; allowed [1, that count]); 1 for several runs "
                          "side by side")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--no-vtu", action="store_true",
                     help="skip the VTU/PVD export at the end (run 'hybrid export' later)")

    export = commands.add_parser(
        "export", help="convert a run's snapshots for ParaView",
        description="Convert DIR/snap_XXXXX.h5 to DIR/vtu/snap_XXXXX_<set>.vtu (one file per "
                    "particle set and per grid) and the ParaView collections "
                    "DIR/vtu/series.pvd (all sets, as parts of one time series) and "
                    "DIR/vtu/<set>.pvd. Open series.pvd in ParaView.")
    export.add_argument("directory", metavar="DIR", help="run directory")
    export.add_argument("--vtu", action="store_true", required=True,
                        help="write VTU files and PVD collections (the only format)")

    plot = commands.add_parser(
        "plot", help="draw a run's diagnostics and last snapshot",
        description="Draw DIR/history.csv into DIR/diagnostics.png (one panel per "
                    "diagnostic against time) and the last snapshot into DIR/fields.png.")
    plot.add_argument("directory", metavar="DIR", help="run directory")
    return parser


# ---- list ---------------------------------------------------------------------------------------
def command_list(args: argparse.Namespace) -> int:
    from hybrid.cases.registry import available

    for spec in list_cases(include_unavailable=args.all):
        ok, why = available(spec)
        suffix = "" if ok else f"  [unavailable: {why}]"
        print(f"{spec.name}: {spec.description}{suffix}")
        unit = f" {spec.time_unit}" if spec.time_unit else ""
        print(f"    t_end{'':<20} default {spec.default_stop_time:g}{unit}, allowed "
              f"(0, {spec.max_stop_time:g}]  (--t-end)")
        for parameter in spec.parameters:
            flag = f"--{parameter.cli_flag}" if parameter.cli_flag else \
                f"--set {parameter.name}=..."
            print(f"    {parameter.name:<25} {parameter.describe()}  ({flag})")
    return EXIT_OK


# ---- run: validation ----------------------------------------------------------------------------
def _positive(name: str, text: Any, upper: float = math.inf) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {text!r} must be a number in (0, {upper:g}]") from None
    if not math.isfinite(value) or value <= 0.0 or value > upper:
        raise ValueError(f"{name} = {text!r} is outside the allowed range (0, {upper:g}]")
    return value


def _positive_int(name: str, text: Any) -> int:
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"{name} = {text!r} must be an integer in [1, inf)") from None
    if value < 1:
        raise ValueError(f"{name} = {text!r} is outside the allowed range [1, inf)")
    return value


def _threads(text: Any) -> int:
    import numba

    most = int(numba.config.NUMBA_NUM_THREADS)
    try:
        value = int(str(text).strip())
    except ValueError:
        raise ValueError(f"--threads = {text!r} must be an integer in [1, {most}]") from None
    if not 1 <= value <= most:
        raise ValueError(f"--threads = {text!r} is outside the allowed range [1, {most}] "
                         "(numba's thread count on this machine)")
    return value


def _case_values(spec: CaseSpec, args: argparse.Namespace) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for flag in ("resolution", "re"):
        given = getattr(args, flag)
        if given is None:
            continue
        matches = [p for p in spec.parameters if p.cli_flag == flag]
        if not matches:
            raise ValueError(f"--{flag} = {given!r} does not apply to case {spec.name!r}; its "
                             f"parameters are: {', '.join(p.name for p in spec.parameters)}")
        values[matches[0].name] = given
    for setting in args.settings:
        if "=" not in setting:
            raise ValueError(f"--set {setting!r} must have the form NAME=VALUE")
        name, text = (part.strip() for part in setting.split("=", 1))
        parameter = spec.parameter(name)
        if name in values:
            raise ValueError(f"parameter {name!r} is given twice (--{parameter.cli_flag} and "
                             "--set)")
        values[name] = text
    return values


class RunPlan:
    """Everything ``hybrid run`` will do, validated before any of it is done."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.checkpoint = None
        restart_metadata: dict[str, Any] = {}
        if args.restart is not None:
            from hybrid.output.hdf5 import read_checkpoint

            self.checkpoint = read_checkpoint(args.restart)
            restart_metadata = self.checkpoint.metadata
            if "case" not in restart_metadata:
                raise ValueError(f"--restart {args.restart!r} is a checkpoint without case "
                                 "metadata (written from Python, not by 'hybrid run'); "
                                 "restart it with Simulation.restore")
            if args.case is not None and args.case != restart_metadata["case"]:
                raise ValueError(f"CASE = {args.case!r} differs from the checkpoint's case "
                                 f"{restart_metadata['case']!r}")
            args.case = restart_metadata["case"]
        if args.case is None:
            raise ValueError("CASE is missing: give a case name (see 'hybrid list') or "
                             "--restart FILE")
        self.spec = get_case(args.case)
        given = _case_values(self.spec, args)
        if self.checkpoint is not None:
            stored = self.spec.validate(restart_metadata.get("parameters", {}))
            for name, value in self.spec.validate(given).items():
                if name in given and value != stored[name]:
                    raise ValueError(f"parameter {name!r} = {given[name]!r} differs from the "
                                     f"checkpoint's {stored[name]!r}; a restart keeps the "
                                     "parameters of the run it continues")
            self.parameters = stored
        else:
            self.parameters = self.spec.validate(given)

        options = restart_metadata.get("run_options", {})
        t_end_text = args.t_end if args.t_end is not None else \
            options.get("t_end", self.spec.default_stop_time)
        self.t_end = self.spec.validate_stop_time(t_end_text)
        if self.checkpoint is not None and self.t_end < self.checkpoint.time:
            raise ValueError(f"--t-end = {t_end_text!r} is before the checkpoint's time "
                             f"{self.checkpoint.time!r}; allowed [{self.checkpoint.time!r}, "
                             f"{self.spec.max_stop_time:g}]")
        self.snapshot_interval = self._interval(
            "--snapshot-interval", args.snapshot_interval, options.get("snapshot_interval"),
            self.t_end / DEFAULT_SNAPSHOTS)
        self.history_interval = self._interval(
            "--history-interval", args.history_interval, options.get("history_interval"),
            self.t_end / DEFAULT_HISTORY_ROWS)
        self.checkpoint_interval = _positive(
            "--checkpoint-interval", args.checkpoint_interval) \
            if args.checkpoint_interval is not None else DEFAULT_CHECKPOINT_WALL
        self.wall_time_limit = None if args.wall_time_limit is None else \
            _positive("--wall-time-limit", args.wall_time_limit)
        self.max_steps = None if args.max_steps is None else \
            _positive_int("--max-steps", args.max_steps)
        self.check_interval = DEFAULT_CHECK_STEPS if args.check_interval is None else \
            _positive_int("--check-interval", args.check_interval)
        self.progress_interval = DEFAULT_PROGRESS_WALL if args.progress_interval is None else \
            _positive("--progress-interval", args.progress_interval)
        self.threads = None if args.threads is None else _threads(args.threads)
        self.quiet = bool(args.quiet)
        self.export_vtu = not args.no_vtu

        if args.out is not None:
            self.out = Path(args.out)
        elif args.restart is not None:
            self.out = Path(args.restart).resolve().parent
        else:
            self.out = Path("runs") / self.spec.name
        if self.out.exists() and not self.out.is_dir():
            raise ValueError(f"--out = {str(self.out)!r} exists and is not a directory")
        self.restart_path = None if args.restart is None else Path(args.restart)

    def _interval(self, name: str, given: Any, stored: Any, default: float) -> float:
        if given is not None:
            value = _positive(name, given, self.t_end)
            if stored is not None and value != float(stored):
                raise ValueError(f"{name} = {given!r} differs from the checkpoint's "
                                 f"{stored!r}; a restart keeps the output times of the run "
                                 "it continues")
            return value
        if stored is not None:
            return float(stored)
        return default

    def metadata(self) -> dict[str, Any]:
        return {"case": self.spec.name, "parameters": self.parameters,
                "run_options": {"t_end": self.t_end,
                                "snapshot_interval": self.snapshot_interval,
                                "history_interval": self.history_interval}}


# ---- run ----------------------------------------------------------------------------------------
def _prepare_directory(plan: RunPlan) -> None:
    plan.out.mkdir(parents=True, exist_ok=True)
    if plan.checkpoint is None:
        # A fresh run: outputs of an earlier run here would mix with the new ones.
        for stale in list(plan.out.glob("snap_[0-9][0-9][0-9][0-9][0-9].h5")) + \
                [plan.out / HISTORY_NAME, plan.out / LAST_GOOD_NAME]:
            if stale.exists():
                stale.unlink()
        return
    source_dir = plan.restart_path.resolve().parent
    if source_dir != plan.out.resolve() and (source_dir / HISTORY_NAME).exists():
        shutil.copyfile(source_dir / HISTORY_NAME, plan.out / HISTORY_NAME)


def build_simulation(plan: RunPlan, model: Any) -> tuple[Any, dict[str, Any]]:
    """The simulation of a validated plan, with the standard callbacks."""
    from hybrid.simulation import (AnyOf, Checkpointer, HistoryWriter, InstabilityCheck,
                                   IterationInterval, ProgressMessenger, Simulation,
                                   SnapshotWriter, TimeInterval, WallTimeInterval)

    stop_iteration = None if plan.max_steps is None else model.step_count + plan.max_steps
    if plan.checkpoint is not None and plan.max_steps is not None:
        stop_iteration = plan.checkpoint.step + plan.max_steps
    sim = Simulation(model, stop_time=plan.t_end, stop_iteration=stop_iteration,
                     wall_time_limit=plan.wall_time_limit, handle_signals=True)
    metadata = plan.metadata()
    parts = {
        "check": InstabilityCheck(plan.out / LAST_GOOD_NAME,
                                  bounds=plan.spec.bounds_for(model), metadata=metadata),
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


def _write_results(plan: RunPlan, sim: Any, status: str, wall: float,
                   extra: dict[str, Any]) -> Path:
    from hybrid.output.provenance import git_commit, package_version, to_json

    diagnostics: dict[str, Any] = {}
    try:
        diagnostics = sim.diagnostics()
    except Exception:  # a broken state may not even give diagnostics
        logger.debug("diagnostics failed", exc_info=True)
    steps_this_run = extra.pop("steps_this_run", 0)
    results = {
        "case": plan.spec.name, "parameters": plan.parameters, "t_end": plan.t_end,
        "status": status, "time": sim.time, "steps": sim.iteration,
        "wall_seconds": wall, "steps_per_second": steps_this_run / wall if wall > 0 else None,
        "final_diagnostics": diagnostics,
        "timers": {"model": sim.model_timers().as_dict(), "runner": sim.timers.as_dict()},
        "version": package_version(), "git_commit": git_commit(),
    }
    results.update(extra)
    path = plan.out / "results.json"
    path.write_text(to_json(results, indent=2) + "\n")
    lines = [f"# {plan.spec.name}", "", "| quantity | value |", "|---|---|"]
    rows: list[tuple[str, Any]] = [("status", status), ("time", sim.time),
                                   ("steps", sim.iteration), ("wall seconds", f"{wall:.3f}")]
    rows += [(f"parameter {k}", v) for k, v in plan.parameters.items()]
    rows += [(f"final {k}", v) for k, v in diagnostics.items()]
    rows += [(f"report {k}", v) for k, v in extra.get("report", {}).items()]
    lines += [f"| {name} | {value:.6g} |" if isinstance(value, float) else
              f"| {name} | {value} |" for name, value in rows]
    (plan.out / "results.md").write_text("\n".join(lines) + "\n")
    return path


def command_run(args: argparse.Namespace) -> int:
    from hybrid.simulation import SimulationUnstable
    from hybrid.simulation.runner import INTERRUPTED

    plan = RunPlan(args)  # every parameter and option validated here, before any work
    if plan.threads is not None:
        import numba

        numba.set_num_threads(plan.threads)
    model = plan.spec.build(**plan.parameters)
    _prepare_directory(plan)
    sim, parts = build_simulation(plan, model)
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
        print(f"hybrid: error: numerical instability: {error}", file=sys.stderr)
        if error.last_good_path:
            print(f"hybrid: continue from the last good state with: hybrid run "
                  f"{plan.spec.name} --restart {error.last_good_path}", file=sys.stderr)
        _write_results(plan, sim, "unstable", wall, {
            "steps_this_run": sim.iteration - start_iteration,
            "instability": {"message": str(error), "time": error.time, "step": error.step,
                            "array": error.array, "index": error.index,
                            "position": error.position,
                            "last_good_path": error.last_good_path}})
        return EXIT_UNSTABLE
    wall = _time.perf_counter() - wall_start
    extra: dict[str, Any] = {"steps_this_run": sim.iteration - start_iteration}
    written: list[tuple[Path, str]] = []
    if status != INTERRUPTED:
        extra["report"] = _report(plan, parts, model)
        if plan.export_vtu:
            from hybrid.output.vtu import export_vtu

            written.append((export_vtu(plan.out)[0],
                            "ParaView: open it for every particle set and grid over time"))
    written.append((_write_results(plan, sim, status, wall, extra),
                    "run summary (also results.md)"))
    try:
        from hybrid.output.plotting import plot_run

        figures = plot_run(plan.out)
        written.append((figures[0], "diagnostics against time"))
        if len(figures) > 1:
            written.append((figures[1], "fields of the last snapshot"))
    except ValueError as error:
        logger.warning("no figures: %s", error)
    for name, what in (("report.md", "error against the reference solution"),
                       ("report.png", "figure of the report")):
        if status != INTERRUPTED and (plan.out / name).is_file():
            written.append((plan.out / name, what))
    written.append((plan.out / CHECKPOINT_NAME, "restart state (hybrid run --restart FILE)"))
    if not plan.quiet:
        timers = sim.model_timers()
        timers.merge(sim.timers, prefix="run:")
        print(timers.table(wall), file=sys.stderr)
    width = max(len(str(path)) for path, _ in written)
    for path, what in written:
        print(f"wrote {str(path):<{width}}  {what}", file=sys.stderr)
    if status == INTERRUPTED:
        print(f"hybrid: interrupted; continue with: hybrid run {plan.spec.name} --restart "
              f"{plan.out / CHECKPOINT_NAME}", file=sys.stderr)
        return 128 + int(sim.signal_received or signal.SIGINT)
    if status in ("wall_time_limit", "stop_iteration"):
        print(f"hybrid: stopped ({status}) at t = {sim.time:.6g}; continue with: hybrid run "
              f"{plan.spec.name} --restart {plan.out / CHECKPOINT_NAME}", file=sys.stderr)
    return EXIT_OK


def _report(plan: RunPlan, parts: dict[str, Any], model: Any) -> dict[str, Any]:
    if plan.spec.report is None:
        return {}
    from hybrid.output.history import read_history

    history = read_history(plan.out / HISTORY_NAME)
    report = plan.spec.report
    try:
        takes_model = len(inspect.signature(report).parameters) >= 3
    except (TypeError, ValueError):
        takes_model = True
    result = report(plan.out, history, model) if takes_model else report(plan.out, history)
    return dict(result or {})


# ---- export / plot ------------------------------------------------------------------------------
def command_export(args: argparse.Namespace) -> int:
    from hybrid.output.vtu import export_vtu

    written = export_vtu(args.directory)
    print(f"wrote {written[0]} (open it in ParaView) and {len(written) - 1} per-set series",
          file=sys.stderr)
    return EXIT_OK


def command_plot(args: argparse.Namespace) -> int:
    from hybrid.output.plotting import plot_run

    for path in plot_run(args.directory):
        print(f"wrote {path}", file=sys.stderr)
    return EXIT_OK


COMMANDS = {"list": command_list, "run": command_run, "export": command_export,
            "plot": command_plot}


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="hybrid: %(levelname)s: %(name)s: %(message)s")
    try:
        return COMMANDS[args.command](args)
    except ValueError as error:
        print(f"hybrid: error: {error}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
