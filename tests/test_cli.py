"""The ``hybrid`` command: help, list, a three-step run of every listed case, export, plot."""
from __future__ import annotations

import json
import subprocess
import sys

import meshio
import pytest

from hybrid.cases.registry import case_names, get_case
from hybrid.cli import build_parser, main
from hybrid.output.hdf5 import read_snapshot

HYBRID = [sys.executable, "-m", "hybrid.cli"]
COMMANDS = ["list", "run", "show", "export", "plot"]


def test_top_level_help_lists_every_command():
    result = subprocess.run(HYBRID + ["--help"], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0
    for command in COMMANDS:
        assert command in result.stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_every_option_of_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as leaving:
        main([command, "--help"])
    assert leaving.value.code == 0
    text = capsys.readouterr().out
    subparsers = next(a for a in build_parser()._actions if a.dest == "command")
    for action in subparsers.choices[command]._actions:
        assert action.help, f"{command}: {action.option_strings or action.dest} has no help"
        for flag in action.option_strings:
            assert flag in text


def test_run_help_gives_units_defaults_and_ranges(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    spec = get_case("toy")
    cells = spec.parameter("cells")
    assert f"grid cells per side [{cells.unit}]; default {cells.default}" in text
    assert "allowed [4, 1024]" in text
    assert "default 1 s" in text  # toy stop time and its unit
    assert "wall-clock seconds between checkpoints (default 300 s" in text


def test_list_prints_every_case_with_its_parameters(capsys):
    assert main(["list"]) == 0
    text = capsys.readouterr().out
    for name in case_names():
        assert text.count(f"{name}: ") == 1
        for parameter in get_case(name).parameters:
            assert parameter.name in text


@pytest.mark.parametrize("case", case_names())
def test_three_step_run_of_every_listed_case(case, tmp_path, capsys):
    run_dir = tmp_path / case
    code = main(["run", case, "--max-steps", "3", "--out", str(run_dir),
                 "--progress-interval", "0.001"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"[{case}] starting at t = 0" in err and "stopped (stop_iteration)" in err
    results = json.loads((run_dir / "results.json").read_text())
    assert results["status"] == "stop_iteration" and results["steps"] == 3
    assert results["case"] == case
    assert results["parameters"] == get_case(case).validate({})
    for name in ("history.csv", "checkpoint.h5", "results.md", "diagnostics.png", "fields.png",
                 "snap_00000.h5", "vtu/series.pvd"):
        assert (run_dir / name).is_file(), name
    snapshot = read_snapshot(run_dir / "snap_00000.h5")
    assert snapshot.metadata["case"] == case and snapshot.step == 0
    vtu_files = sorted((run_dir / "vtu").glob("*.vtu"))
    assert vtu_files
    for path in vtu_files:
        assert len(meshio.read(path).points) > 0


def test_full_toy_run_then_export_and_plot(tmp_path, capsys):
    run_dir = tmp_path / "toy"
    assert main(["run", "toy", "--out", str(run_dir), "--quiet", "--no-vtu"]) == 0
    results = json.loads((run_dir / "results.json").read_text())
    assert results["status"] == "stop_time" and results["time"] == pytest.approx(1.0, abs=1e-12)
    assert len(list(run_dir.glob("snap_*.h5"))) == 11
    # The report's error is the scheme's: a few 1e-3 at 16 cells, far below the decay (0.5).
    assert 0 < results["report"]["max_amplitude_error"] < 5e-3
    assert 0 < results["report"]["final_position_error"] < 1e-3
    assert (run_dir / "report.md").is_file()
    assert not (run_dir / "vtu").exists()

    assert main(["export", str(run_dir), "--vtu"]) == 0
    assert "series.pvd (open it in ParaView)" in capsys.readouterr().err
    assert len(list((run_dir / "vtu").glob("*.vtu"))) == 22
    (run_dir / "diagnostics.png").unlink()
    assert main(["plot", str(run_dir)]) == 0
    assert (run_dir / "diagnostics.png").is_file() and (run_dir / "fields.png").is_file()


def test_fresh_run_replaces_old_snapshots(tmp_path):
    run_dir = tmp_path / "toy"
    assert main(["run", "toy", "--out", str(run_dir), "--quiet", "--no-vtu"]) == 0
    assert main(["run", "toy", "--out", str(run_dir), "--quiet", "--no-vtu",
                 "--snapshot-interval", "0.5"]) == 0
    assert sorted(p.name for p in run_dir.glob("snap_*.h5")) == \
        ["snap_00000.h5", "snap_00001.h5", "snap_00002.h5"]


def test_wall_time_limit_leaves_a_checkpoint_to_continue_from(tmp_path, capsys):
    run_dir = tmp_path / "toy"
    assert main(["run", "toy", "--out", str(run_dir), "--wall-time-limit", "1e-9",
                 "--quiet", "--no-vtu"]) == 0
    err = capsys.readouterr().err
    assert "stopped (wall_time_limit)" in err and "--restart" in err
    assert json.loads((run_dir / "results.json").read_text())["status"] == "wall_time_limit"
    assert main(["run", "--restart", str(run_dir / "checkpoint.h5"), "--quiet",
                 "--no-vtu"]) == 0
    assert json.loads((run_dir / "results.json").read_text())["status"] == "stop_time"


def test_restart_can_extend_the_stop_time(tmp_path):
    run_dir = tmp_path / "toy"
    assert main(["run", "toy", "--out", str(run_dir), "--t-end", "0.5", "--quiet",
                 "--no-vtu"]) == 0
    assert main(["run", "--restart", str(run_dir / "checkpoint.h5"), "--t-end", "0.7",
                 "--quiet", "--no-vtu"]) == 0
    results = json.loads((run_dir / "results.json").read_text())
    assert results["time"] == pytest.approx(0.7, abs=1e-12) and results["t_end"] == 0.7


def test_threads_sets_the_compiled_loops_thread_count(tmp_path):
    import numba

    before = numba.get_num_threads()
    try:
        assert main(["run", "toy", "--out", str(tmp_path / "one"), "--max-steps", "2", "--threads", "1",
                     "--quiet", "--no-vtu"]) == 0
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before)
