"""Independent runs of a sweep, serially, on local processes or on a Dask cluster.

``run_sweep(function, cases)`` returns ``[function(case) for case in cases]``, in input
order, computed

* in this process (``workers=1``);
* on local worker processes (default: one per core, at most one per case) started with the
  ``spawn`` method, each with numba, OpenMP and BLAS restricted to one thread so that
  ``workers`` processes do not oversubscribe the cores;
* on a Dask cluster (``scheduler="tcp://host:8786"`` or a ``distributed.Client``); Dask is
  an optional dependency (the ``dask`` extra) imported only then.

Every path computes the same numbers: the kernels take no decision that depends on the
thread count (parallel loops gather into separate outputs), so a deterministic case gives
bit-identical results serially and in parallel.

``function`` must be a module-level function (a worker process imports it by name). One
defined in a script run as ``__main__`` or in a file loaded by path (not importable by its
module name) is loaded from its file in the worker.

The convergence scripts of ``validation/`` take ``--workers`` and ``--scheduler``
(:func:`add_sweep_arguments`, :func:`sweep_options`).
"""
from __future__ import annotations

import argparse
import concurrent.futures
import importlib.util
import logging
import multiprocessing
import os
import pickle
import sys
import threading
from typing import Any, Callable, Iterable, Sequence

logger = logging.getLogger(__name__)

WORKER_THREAD_VARIABLES = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                           "MKL_NUM_THREADS")
"""Environment variables set to 1 in local worker processes (read when numba and BLAS load)."""

DEFAULT_SCRIPT_WORKERS = 2
"""``--workers`` default of the validation scripts."""

_DASK_HINT = ("the Dask path needs dask.distributed: install the optional extra with "
              "`pip install 'hybrid[dask]'` (or `pip install 'dask[distributed]'`)")
_SCHEDULER_PREFIXES = ("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")
_environment_lock = threading.Lock()


def default_workers(case_count: int) -> int:
    """One worker per core, at most one per case, at least one."""
    return max(1, min(os.cpu_count() or 1, case_count))


def run_sweep(function: Callable[[Any], Any], cases: Iterable[Any], *,
              workers: int | None = None, scheduler: Any = None) -> list:
    """``[function(case) for case in cases]``, computed serially, on local processes or on
    a Dask cluster (see the module docstring).

    ``workers``: number of local processes (1: in this process; default: one per core, at
    most one per case). ``scheduler``: a Dask scheduler address (``"tcp://..."``) or a
    ``distributed.Client``; not together with ``workers``. An exception raised by a case is
    raised again here (the other cases are cancelled).
    """
    if not callable(function):
        raise ValueError(f"function = {function!r} is not callable")
    if isinstance(cases, (str, bytes)):
        raise ValueError(f"cases = {cases!r} must be a sequence of cases, not a string")
    try:
        case_list = list(cases)
    except TypeError:
        raise ValueError(f"cases = {cases!r} must be an iterable of cases") from None
    if scheduler is not None:
        if workers is not None:
            raise ValueError(f"workers = {workers!r} and scheduler = {scheduler!r} were both "
                             "given; give one (a Dask cluster sets its own workers)")
        _validate_scheduler(scheduler)
    elif workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers = {workers!r} must be an integer >= 1 (1: serial)")
    if not case_list:
        return []
    if scheduler is not None:
        # Dask's serialiser sends functions of __main__ or of unimportable files by value
        return _run_dask(_Task(function, None, None), case_list, scheduler)
    count = default_workers(len(case_list)) if workers is None else min(workers, len(case_list))
    if count == 1:
        return [function(case) for case in case_list]
    return _run_processes(_Task.of(function), case_list, count)


def _validate_scheduler(scheduler: Any) -> None:
    if isinstance(scheduler, str):
        if not scheduler.startswith(_SCHEDULER_PREFIXES):
            raise ValueError(f"scheduler = {scheduler!r} must be a Dask scheduler address "
                             f"starting with one of {', '.join(_SCHEDULER_PREFIXES)} (e.g. "
                             "tcp://127.0.0.1:8786) or a distributed.Client")
        return
    if not (hasattr(scheduler, "map") and hasattr(scheduler, "gather")):
        raise ValueError(f"scheduler = {scheduler!r} must be a Dask scheduler address or a "
                         "distributed.Client (an object with map and gather)")


class _Task:
    """A picklable handle on ``function``: the function itself when pickle can find it by
    name, else its file and qualified name (a script loaded by path)."""

    def __init__(self, function: Callable | None, path: str | None, qualname: str | None) -> None:
        self.function = function
        self.path = path
        self.qualname = qualname

    @classmethod
    def of(cls, function: Callable) -> "_Task":
        module_name = getattr(function, "__module__", None)
        module = sys.modules.get(module_name) if module_name else None
        path = getattr(module, "__file__", None)
        if module_name == "__main__" and path is None:
            raise ValueError(f"function = {function!r} is defined in an interactive "
                             "__main__; define it in a module or script file to run it in "
                             "worker processes (or use workers=1)")
        try:
            # a spawned worker imports a script's __main__ again from its file
            pickle.dumps(function)
            return cls(function, None, None)
        except (pickle.PicklingError, AttributeError, TypeError):
            pass
        qualname = getattr(function, "__qualname__", "")
        code = getattr(function, "__code__", None)
        if path is None and code is not None and os.path.isfile(code.co_filename):
            path = code.co_filename
        if path is None or "<locals>" in qualname or "<lambda>" in qualname:
            raise ValueError(f"function = {function!r} cannot be sent to worker processes: "
                             "it must be a module-level function (or use workers=1)")
        return cls(None, os.path.abspath(path), qualname)

    def resolve(self) -> Callable:
        if self.function is not None:
            return self.function
        return _load_from_file(self.path, self.qualname)


_loaded_files: dict[str, Any] = {}


def _load_from_file(path: str, qualname: str) -> Callable:
    module = _loaded_files.get(path)
    if module is None:
        name = "_hybrid_sweep_" + os.path.splitext(os.path.basename(path))[0]
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise ImportError(f"cannot load the sweep function's file {path}")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        _loaded_files[path] = module
    target: Any = module
    for part in qualname.split("."):
        target = getattr(target, part)
    return target


def _run_task(task: _Task, case: Any) -> Any:
    """Worker side: one thread for numba (a Dask worker may have loaded it with more)."""
    if "numba" in sys.modules:
        import numba

        if numba.get_num_threads() != 1:
            numba.set_num_threads(1)
    return task.resolve()(case)


def _run_processes(task: _Task, cases: list, workers: int) -> list:
    context = multiprocessing.get_context("spawn")
    executor = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context)
    try:
        # Spawned workers inherit the environment at start; they start while the first
        # tasks are submitted, so the one-thread settings are in place only for that.
        with _environment_lock:
            saved = {name: os.environ.get(name) for name in WORKER_THREAD_VARIABLES}
            os.environ.update({name: "1" for name in WORKER_THREAD_VARIABLES})
            try:
                futures = [executor.submit(_run_task, task, case) for case in cases]
            finally:
                for name, value in saved.items():
                    if value is None:
                        os.environ.pop(name, None)
                    else:
                        os.environ[name] = value
        results = []
        for index, future in enumerate(futures):
            try:
                results.append(future.result())
            except Exception:
                logger.error("sweep case %d of %d failed", index, len(cases))
                raise
        return results
    finally:
        executor.shutdown(wait=True, cancel_futures=True)


def _run_dask(task: _Task, cases: list, scheduler: Any) -> list:
    try:
        from distributed import Client
    except ImportError as error:
        raise ImportError(_DASK_HINT) from error
    owned = isinstance(scheduler, str)
    client = Client(scheduler) if owned else scheduler
    try:
        futures = client.map(_run_task, [task] * len(cases), cases, pure=False)
        return list(client.gather(futures))
    finally:
        if owned:
            client.close()


# ---- command-line options of the sweeping scripts -------------------------------------------
def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` (default 2 local processes, 1: serial) and ``--scheduler ADDRESS``."""
    parser.add_argument("--workers", type=int, default=None,
                        help=f"local worker processes for the independent runs (default "
                             f"{DEFAULT_SCRIPT_WORKERS}; 1: serial in this process)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run the independent runs on this Dask scheduler "
                             "(tcp://host:port) instead of local processes")


def sweep_options(args: argparse.Namespace,
                  parser: argparse.ArgumentParser | None = None) -> dict[str, Any]:
    """The ``run_sweep`` keyword arguments of parsed :func:`add_sweep_arguments` options.

    Bad options raise ``ValueError``, or with ``parser`` end the script through
    ``parser.error`` (the usage line and the message, exit status 2).
    """
    try:
        return _sweep_options(args)
    except ValueError as error:
        if parser is None:
            raise
        parser.error(str(error))
        raise  # parser.error exits; this keeps type checkers content


def _sweep_options(args: argparse.Namespace) -> dict[str, Any]:
    if args.scheduler is not None:
        if args.workers is not None:
            raise ValueError(f"--workers = {args.workers} and --scheduler = {args.scheduler!r} "
                             "were both given; give one")
        _validate_scheduler(args.scheduler)
        return {"scheduler": args.scheduler}
    workers = DEFAULT_SCRIPT_WORKERS if args.workers is None else args.workers
    if workers < 1:
        raise ValueError(f"--workers = {workers} must be an integer >= 1 (1: serial)")
    return {"workers": workers}


def sweep_description(options: dict[str, Any]) -> str:
    """A short text for logs and result files (``"2 local processes"``, ``"serial"``)."""
    if "scheduler" in options:
        return f"Dask scheduler {options['scheduler']}"
    workers = options.get("workers", DEFAULT_SCRIPT_WORKERS)
    return "serial" if workers == 1 else f"{workers} local processes"


__all__: Sequence[str] = ("run_sweep", "add_sweep_arguments", "sweep_options",
                          "sweep_description", "default_workers", "WORKER_THREAD_VARIABLES")
