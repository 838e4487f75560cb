"""The ``hybrid`` command: argument parsing and dispatch (list cases, run one, show its
scene, export to ParaView, plot). The work is done by :mod:`hybrid.simulation.run` (the run
plan and the run), :mod:`hybrid.cases.registry` (the cases) and :mod:`hybrid.output`.

Exit codes of ``hybrid run``: 0 finished (stop time, step or wall-time limit; the last two
leave a checkpoint to continue from), 1 bad input or failure, 2 bad command line,
3 numerical instability (the last good state is in ``DIR/last_good.h5``),
130 / 143 stopped by SIGINT / SIGTERM after writing ``DIR/checkpoint.h5``.
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys
from pathlib import Path
from typing import Any, Sequence

from hybrid.cases.registry import (available, cli_flags, find_case, is_case_file, is_scene_file,
                                   list_cases, scene_file_spec)
from hybrid.simulation.case import CaseSpec
from hybrid.simulation.run import (CHECKPOINT_NAME, DEFAULT_CHECK_STEPS,
                                   DEFAULT_CHECKPOINT_WALL, DEFAULT_HISTORY_ROWS,
                                   DEFAULT_PROGRESS_WALL, DEFAULT_SNAPSHOTS, UNSTABLE, RunPlan,
                                   check_output_directory, execute, optional_import)

logger = logging.getLogger("hybrid.cli")

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNSTABLE = 3

SOURCE_HELP = ("a case name (see 'hybrid list'), a Python file defining a function that "
               "returns a Case (FILE.py, or FILE.py:FUNCTION when it defines several), or a "
               "scene file (FILE.toml)")


def _flag_help(flag: str, generic: str) -> str:
    entries = cli_flags(list_cases(include_unavailable=True)).get(flag, [])
    details = "; ".join(f"{case}: {parameter.describe()}" for case, parameter in entries)
    return f"{generic} ({details})" if details else generic


def _stop_time_help() -> str:
    details = "; ".join(f"{spec.name}: default "
                        f"{'the case' if spec.default_stop_time is None else format(spec.default_stop_time, 'g')}"
                        f"{' ' + spec.time_unit if spec.time_unit else ''}, allowed "
                        f"(0, {spec.max_stop_time:g}]"
                        for spec in list_cases(include_unavailable=True))
    return (f"stop time T in the case's time unit ({details}). On --restart, a later "
            "stop time extends the run")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hybrid",
        description="Run the hybrid SPH / finite-volume cases (built-in, from a Python file "
                    "or a scene file), export them for ParaView and plot them. Start with "
                    "'hybrid list', then 'hybrid run CASE'.",
        epilog="Example: hybrid run toy --out runs/toy && hybrid export runs/toy --vtu && "
               "hybrid plot runs/toy")
    parser.add_argument("-v", "--verbose", action="store_true",
                        help="log details (INFO level) on stderr")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands.required = True

    listing = commands.add_parser(
        "list", help="list the cases with their parameters, defaults, ranges and units",
        description="List the cases with their parameters, defaults, ranges and units.")
    listing.add_argument("source", nargs="?", metavar="CASE|FILE",
                         help="show this case only: " + SOURCE_HELP)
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
    run.add_argument("case", nargs="?", metavar="CASE|FILE",
                     help=SOURCE_HELP + "; may be omitted with --restart")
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
                     help="output directory, checked to be creatable and writable before "
                          "any work (default: runs/CASE; with --restart: the checkpoint's "
                          "directory). Old snapshots there are replaced")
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

    show = commands.add_parser(
        "show", help="draw a case's declared scene",
        description="Build a case and draw its declared scene (regions coloured by solver, "
                    "boundaries with their conditions, interfaces with their bands) into a "
                    "picture, before any run. Cases built without the setup layer have no "
                    "scene.")
    show.add_argument("source", metavar="CASE|FILE", help=SOURCE_HELP)
    show.add_argument("--out", metavar="PNG", default=None,
                      help="the picture's file (default: CASE_scene.png here)")
    show.add_argument("--resolution", metavar="N", default=None,
                      help="the case's resolution parameter, as for 'hybrid run'")
    show.add_argument("--re", metavar="RE", default=None,
                      help="the case's Reynolds number, as for 'hybrid run'")
    show.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                      dest="settings", help="set a case parameter (repeatable)")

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
def print_spec(spec: CaseSpec, note: str = "") -> None:
    """A case's name, description, stop time and parameters, as ``hybrid list`` shows them."""
    print(f"{spec.name}: {spec.description}{note}")
    unit = f" {spec.time_unit}" if spec.time_unit else ""
    default = "the case's" if spec.default_stop_time is None else \
        f"{spec.default_stop_time:g}{unit}"
    print(f"    t_end{'':<20} default {default}, allowed (0, {spec.max_stop_time:g}]  "
          "(--t-end)")
    for parameter in spec.parameters:
        flag = f"--{parameter.cli_flag}" if parameter.cli_flag else \
            f"--set {parameter.name}=..."
        print(f"    {parameter.name:<25} {parameter.describe()}  ({flag})")


def command_list(args: argparse.Namespace) -> int:
    if args.source is not None:
        if is_scene_file(args.source):
            spec = scene_file_spec(args.source)
            print(f"{spec.name}: {spec.description}; its parameters are the scene file's "
                  "keys (--set KEY=VALUE)")
            return EXIT_OK
        print_spec(find_case(args.source))
        return EXIT_OK
    for spec in list_cases(include_unavailable=args.all):
        ok, why = available(spec)
        print_spec(spec, "" if ok else f"  [unavailable: {why}]")
    return EXIT_OK


# ---- run ----------------------------------------------------------------------------------------
def _settings(args: argparse.Namespace) -> dict[str, str]:
    """``--set NAME=VALUE`` pairs, text as given."""
    settings: dict[str, str] = {}
    for setting in args.settings:
        if "=" not in setting:
            raise ValueError(f"--set {setting!r} must have the form NAME=VALUE")
        name, text = (part.strip() for part in setting.split("=", 1))
        if name in settings:
            raise ValueError(f"parameter {name!r} is given twice (--set)")
        settings[name] = text
    return settings


def _case_values(spec: CaseSpec, args: argparse.Namespace) -> dict[str, Any]:
    """The parameter values the command line gives (``--resolution``, ``--re``, ``--set``),
    names checked against the spec."""
    values: dict[str, Any] = {}
    for flag in ("resolution", "re"):
        given = getattr(args, flag, None)
        if given is None:
            continue
        matches = [p for p in spec.parameters if p.cli_flag == flag]
        if not matches:
            raise ValueError(f"--{flag} = {given!r} does not apply to case {spec.name!r}; its "
                             f"parameters are: {', '.join(p.name for p in spec.parameters)}")
        values[matches[0].name] = given
    for name, text in _settings(args).items():
        parameter = spec.parameter(name)
        if name in values:
            raise ValueError(f"parameter {name!r} is given twice (--{parameter.cli_flag} and "
                             "--set)")
        values[name] = text
    return values


def _scene_settings(args: argparse.Namespace) -> dict[str, str]:
    """A scene file's overrides: ``--set`` pairs, ``--resolution`` and ``--re`` by name."""
    settings = _settings(args)
    for flag in ("resolution", "re"):
        given = getattr(args, flag, None)
        if given is not None:
            if flag in settings:
                raise ValueError(f"parameter {flag!r} is given twice (--{flag} and --set)")
            settings[flag] = str(given)
    return settings


def _spec_and_values(source: str, args: argparse.Namespace) -> tuple[CaseSpec, dict[str, Any]]:
    if is_scene_file(source):
        return scene_file_spec(source, _scene_settings(args)), {}
    spec = find_case(source)
    return spec, _case_values(spec, args)


def make_plan(args: argparse.Namespace) -> RunPlan:
    """Every parameter and option of ``hybrid run`` validated, before any work."""
    checkpoint = None
    source = args.case
    if args.restart is not None:
        from hybrid.output.hdf5 import read_checkpoint

        checkpoint = read_checkpoint(args.restart)
        metadata = checkpoint.metadata
        if "case" not in metadata:
            raise ValueError(f"--restart {args.restart!r} is a checkpoint without case "
                             "metadata (written from Python, not by 'hybrid run'); "
                             "restart it with Simulation.restore")
        stored_source = metadata.get("case_source") or metadata["case"]
        if source is not None and source not in (metadata["case"], stored_source):
            raise ValueError(f"CASE = {source!r} differs from the checkpoint's case "
                             f"{metadata['case']!r}")
        source = stored_source
        if is_scene_file(source):
            if args.settings or args.resolution is not None or args.re is not None:
                raise ValueError("a restart keeps the parameters of the run it continues; "
                                 "give no --set, --resolution or --re")
            args.settings = [f"{k}={v}" for k, v in metadata.get("overrides", {}).items()]
    if source is None:
        raise ValueError("CASE is missing: give a case name (see 'hybrid list'), a case "
                         "file (FILE.py), a scene file (FILE.toml) or --restart FILE")
    spec, values = _spec_and_values(source, args)
    if checkpoint is not None and is_scene_file(source):
        checkpoint.metadata = {**checkpoint.metadata, "parameters": {}}
    plan = RunPlan.validated(
        spec, values, out=args.out, t_end=args.t_end,
        snapshot_interval=args.snapshot_interval, history_interval=args.history_interval,
        checkpoint_interval=args.checkpoint_interval, wall_time_limit=args.wall_time_limit,
        max_steps=args.max_steps, check_interval=args.check_interval,
        progress_interval=args.progress_interval, threads=args.threads, quiet=args.quiet,
        export_vtu=not args.no_vtu, checkpoint=checkpoint, restart_path=args.restart,
        case_source=spec.source if is_case_file(source) or is_scene_file(source) else None)
    if is_scene_file(source):
        plan.overrides = _scene_settings(args)
    return plan


def command_run(args: argparse.Namespace) -> int:
    from hybrid.simulation.runner import INTERRUPTED

    plan = make_plan(args)  # every parameter and option validated here, before any work
    if plan.threads is not None:
        import numba

        numba.set_num_threads(plan.threads)
    case = plan.spec.build_case(plan.parameters)
    plan.complete(case)
    outcome = execute(plan, case)
    sim = outcome.simulation
    again = plan.case_source or plan.spec.name
    if outcome.status == UNSTABLE:
        error = outcome.instability
        print(f"hybrid: error: numerical instability: {error}", file=sys.stderr)
        if error.last_good_path:
            print(f"hybrid: continue from the last good state with: hybrid run "
                  f"{again} --restart {error.last_good_path}", file=sys.stderr)
        return EXIT_UNSTABLE
    if not plan.quiet:
        timers = sim.model_timers()
        timers.merge(sim.timers, prefix="run:")
        print(timers.table(outcome.wall_seconds), file=sys.stderr)
    width = max(len(str(path)) for path, _ in outcome.written)
    for path, what in outcome.written:
        print(f"wrote {str(path):<{width}}  {what}", file=sys.stderr)
    if outcome.status == INTERRUPTED:
        print(f"hybrid: interrupted; continue with: hybrid run {again} --restart "
              f"{plan.out / CHECKPOINT_NAME}", file=sys.stderr)
        return 128 + int(sim.signal_received or signal.SIGINT)
    if outcome.status in ("wall_time_limit", "stop_iteration"):
        print(f"hybrid: stopped ({outcome.status}) at t = {sim.time:.6g}; continue with: "
              f"hybrid run {again} --restart {plan.out / CHECKPOINT_NAME}", file=sys.stderr)
    return EXIT_OK


# ---- show ---------------------------------------------------------------------------------------
def command_show(args: argparse.Namespace) -> int:
    spec, values = _spec_and_values(args.source, args)
    parameters = spec.validate(values)
    out = Path(args.out) if args.out is not None else Path(f"{spec.name}_scene.png")
    check_output_directory(out.parent if str(out.parent) else Path("."), name="--out")
    if out.is_dir():
        raise ValueError(f"--out = {str(out)!r} is a directory; give the picture's file name")
    draw_scene = optional_import("hybrid.setup.show", "draw_scene")
    if draw_scene is None:
        raise ValueError("hybrid show needs hybrid.setup.show, which this installation "
                         "does not have")
    case = spec.build_case(parameters)
    if case.scene is None:
        raise ValueError(f"case {spec.name!r} has no scene to show: it is built without the "
                         "setup layer (hybrid.setup)")
    path = draw_scene(case.scene, out)
    print(f"wrote {path}  the scene of {spec.name}", file=sys.stderr)
    return EXIT_OK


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


COMMANDS = {"list": command_list, "run": command_run, "show": command_show,
            "export": command_export, "plot": command_plot}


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
