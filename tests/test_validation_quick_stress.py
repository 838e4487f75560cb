"""The stress, sweep and benchmark scripts run their --quick variants and write their keys;
no stress row ends in NaN without a diagnosis."""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

VALIDATION = Path(__file__).resolve().parents[1] / "validation"


def _run(script: str, out: Path, *extra: str) -> dict:
    spec = importlib.util.spec_from_file_location(script.replace(".py", ""), VALIDATION / script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--out", str(out), *extra]) == 0
    return json.loads((out / "results.json").read_text())


def test_stability_quick(tmp_path):
    results = _run("stability.py", tmp_path)
    assert results["stress_silent_failures"] == 0
    rows = results["stress_rows"]
    assert results["stress_row_count"] == len(rows)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in ("stable", "refused", "stopped", "error")}
    assert counts["stable"] == results["stress_stable_count"]
    assert counts["refused"] == results["stress_refused_count"]
    assert counts["stopped"] == results["stress_stopped_count"]
    assert counts["error"] == results["stress_error_count"] == 0
    by_parameter = {r["parameter"]: r for r in rows}
    # above the documented CFL limit and an over-large explicit step: refused before any step
    for parameter in ("cfl=4 adaptive", "fixed dt=2 limit", "step(dt=2 limit)"):
        assert by_parameter[parameter]["outcome"] == "refused", parameter
        assert by_parameter[parameter]["steps"] == 0
    # what the refusal prevents: RK4 beyond its stability interval blows up, and the runner
    # stops with a diagnosis and the last good state on disk
    lifted = by_parameter["cfl=4 acceptance lifted"]
    assert lifted["outcome"] == "stopped"
    assert Path(lifted["last_state"]).is_file()
    for row in rows:
        if row["outcome"] == "stable":
            assert row["state_finite"]
            assert row["time_reached"] == pytest.approx(row["t_end"], rel=1e-12)
            assert math.isfinite(row["max_density_variation"])
    # the SPH-FV channel on the old coupling defaults: no NaN, stopped by the watch
    assert results["stress_unexpected_outcomes"] == 0
    channel = by_parameter["old defaults, 20 per width"]
    assert channel["outcome"] == "stopped" and "watched quantity" in channel["message"]
    assert Path(channel["last_state"]).is_file()
    assert (tmp_path / "stability.md").is_file() and (tmp_path / "stability.csv").is_file()


def test_benchmarks_quick(tmp_path):
    results = _run("benchmarks.py", tmp_path)
    for key in ("sph_pairs_per_s", "sph_pair_limit_per_s", "sph_kernel_fraction_of_limit",
                "flops_per_pair", "bytes_per_pair", "peak_gflops", "bandwidth_gb_s",
                "mls_points_per_s_order1", "mls_points_per_s_order2"):
        assert math.isfinite(results[key]) and results[key] > 0, key
    assert results["sph_pair_limit_per_s"] == pytest.approx(
        min(results["peak_gflops"] * 1e9 / results["flops_per_pair"],
            results["bandwidth_gb_s"] * 1e9 / results["bytes_per_pair"]))
    # the distance test of each visited candidate comes on top of the terms
    assert results["flops_per_pair"] > sum(results["pair_count"]["terms"].values())
    assert results["sph_throughput"]["candidates_per_pair"] > 1.0
    text = (tmp_path / "BENCHMARKS.md").read_text()
    assert "python validation/benchmarks.py --quick" in text
    assert (tmp_path / "time_to_error.png").is_file()


def test_bench_sweep_small(tmp_path):
    results = _run("bench_sweep.py", tmp_path, "--nx", "16", "--t-end", "0.3")
    for key in ("sweep_parallel_ratio", "sweep_serial_s", "sweep_parallel_s"):
        assert math.isfinite(results[key]) and results[key] > 0, key
    assert results["sweep_results_identical"] is True
    assert len(results["worker_pids"]) == 2


@pytest.mark.slow
def test_bench_speedup_quick(tmp_path):
    results = _run("bench_speedup.py", tmp_path)
    for key in ("speedup_vs_start", "start_wall_s", "current_wall_s", "start_kinetic_energy",
                "current_kinetic_energy"):
        assert math.isfinite(results[key]) and results[key] > 0, key
    # the same physics on both trees
    assert results["kinetic_energy_relative_difference"] < 1e-2
    assert (tmp_path / "speedup.md").is_file()
