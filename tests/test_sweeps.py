"""Sweeps: serial, local-process and Dask runs of independent cases give the same results,
in input order; bad arguments are refused before any work."""
from __future__ import annotations

import argparse
import importlib.util

import numpy as np
import pytest

from hybrid.sweeps import add_sweep_arguments, run_sweep, sweep_options


def taylor_green_steps(case: tuple[int, float, int]) -> dict:
    """A few RK4 steps of the SPH Taylor-Green vortex; the final state and its energy."""
    from hybrid.cases.taylor_green import make_taylor_green

    nx, re, steps = case
    model = make_taylor_green(nx, re, perturbation=0.05, seed=nx)
    for _ in range(steps):
        model.step(model.stable_dt())
    pa = model.particles
    order = np.lexsort((pa.y, pa.x))  # storage order is a cell sort; compare by position
    return {"case": case, "time": model.time, "x": pa.x[order].copy(), "u": pa.u[order].copy(),
            "rho": pa.rho[order].copy(),
            "kinetic_energy": model.diagnostics()["kinetic_energy"]}


def square(value: int) -> int:
    return value * value


def worker_threads(_: int) -> tuple:
    import os

    import numba

    return (os.environ.get("NUMBA_NUM_THREADS"), os.environ.get("OMP_NUM_THREADS"),
            os.environ.get("OPENBLAS_NUM_THREADS"), int(numba.config.NUMBA_NUM_THREADS),
            os.getpid())


def failing(value: int) -> int:
    if value == 2:
        raise RuntimeError("case two fails")
    return value


CASES = [(16, 100.0, 3), (12, 50.0, 4), (16, 1000.0, 2)]


def _same(first: list[dict], second: list[dict]) -> None:
    assert [r["case"] for r in first] == [r["case"] for r in second]
    for a, b in zip(first, second):
        assert a["time"] == b["time"]
        assert a["kinetic_energy"] == b["kinetic_energy"]
        for key in ("x", "u", "rho"):
            assert np.array_equal(a[key], b[key]), key


@pytest.fixture(scope="module")
def serial_results() -> list[dict]:
    return run_sweep(taylor_green_steps, CASES, workers=1)


def test_processes_bit_for_bit_and_in_order(serial_results):
    assert [r["case"] for r in serial_results] == CASES
    # the cases differ, so an order mix-up cannot pass
    energies = [r["kinetic_energy"] for r in serial_results]
    assert len(set(energies)) == len(energies)
    _same(serial_results, run_sweep(taylor_green_steps, CASES, workers=2))


def test_order_preserved_with_more_cases_than_workers():
    values = list(range(9, -1, -1))
    assert run_sweep(square, values, workers=2) == [v * v for v in values]
    assert run_sweep(square, [], workers=2) == []


def test_workers_run_one_thread_each_and_parent_environment_kept():
    import os

    before = {name: os.environ.get(name) for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    rows = run_sweep(worker_threads, [0, 1, 2, 3], workers=2)
    assert all(row[:4] == ("1", "1", "1", 1) for row in rows)
    assert os.getpid() not in {row[4] for row in rows}
    assert {name: os.environ.get(name) for name in before} == before


def test_case_error_is_raised():
    with pytest.raises(RuntimeError, match="case two fails"):
        run_sweep(failing, [1, 2, 3], workers=2)


def test_function_of_a_file_loaded_by_path(tmp_path):
    source = tmp_path / "sweep_script_by_path.py"
    source.write_text("def cube(value):\n    return value ** 3\n")
    spec = importlib.util.spec_from_file_location("sweep_script_by_path", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # not in sys.modules, as the validation tests load scripts
    assert run_sweep(module.cube, [1, 2, 3], workers=2) == [1, 8, 27]


@pytest.mark.parametrize("kwargs, match", [
    ({"workers": 0}, "workers"),
    ({"workers": -2}, "workers"),
    ({"workers": 1.5}, "workers"),
    ({"workers": True}, "workers"),
    ({"scheduler": "localhost:8786"}, "scheduler"),
    ({"scheduler": 42}, "scheduler"),
    ({"scheduler": "tcp://127.0.0.1:1", "workers": 2}, "both"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(square, [1, 2], **kwargs)


def test_bad_function_and_cases():
    with pytest.raises(ValueError, match="function"):
        run_sweep(42, [1])
    with pytest.raises(ValueError, match="cases"):
        run_sweep(square, "abc")
    with pytest.raises(ValueError, match="cases"):
        run_sweep(square, 3)
    with pytest.raises(ValueError, match="module-level"):
        run_sweep(lambda v: v, [1, 2], workers=2)


def test_script_options():
    parser = argparse.ArgumentParser()
    add_sweep_arguments(parser)
    assert sweep_options(parser.parse_args([])) == {"workers": 2}
    assert sweep_options(parser.parse_args(["--workers", "1"])) == {"workers": 1}
    assert sweep_options(parser.parse_args(["--scheduler", "tcp://h:1"])) == {"scheduler": "tcp://h:1"}
    with pytest.raises(ValueError, match="both"):
        sweep_options(parser.parse_args(["--workers", "2", "--scheduler", "tcp://h:1"]))
    with pytest.raises(ValueError, match="workers"):
        sweep_options(parser.parse_args(["--workers", "0"]))
    # given the parser, a bad option ends the script the argparse way (exit status 2)
    with pytest.raises(SystemExit) as stop:
        sweep_options(parser.parse_args(["--workers", "0"]), parser)
    assert stop.value.code == 2


def test_dask_local_cluster_identical(serial_results):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        _same(serial_results, run_sweep(taylor_green_steps, CASES, scheduler=client))
        # by address: run_sweep opens and closes its own client
        assert run_sweep(square, [3, 1, 2], scheduler=cluster.scheduler_address) == [9, 1, 4]
