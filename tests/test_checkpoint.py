"""Checkpoint and restart: bit-for-bit continuation, atomic writes that survive a crash,
SIGINT/SIGTERM, and the instability check that keeps the last good state on disk."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from hybrid.cli import main
from hybrid.output.hdf5 import read_checkpoint, read_snapshot
from hybrid.output.history import read_history
from hybrid.simulation import (Checkpointer, HistoryWriter, InstabilityCheck,
                               IterationInterval, Simulation, SimulationUnstable,
                               SnapshotWriter, TimeInterval)
from hybrid.cases.toy import ToyModel

TOY = dict(cells=12, particles_per_side=6, swirl=0.3)
STOP_TIME = 0.9
HYBRID = [sys.executable, "-m", "hybrid.cli"]


def make_simulation(directory: Path, model: ToyModel | None = None, **kwargs):
    model = ToyModel(**TOY) if model is None else model
    sim = Simulation(model, stop_time=STOP_TIME, **kwargs)
    sim.add_callback(InstabilityCheck(directory / "last_good.h5"), IterationInterval(4))
    sim.add_callback(HistoryWriter(directory / "history.csv"), TimeInterval(0.07))
    sim.add_callback(SnapshotWriter(directory), TimeInterval(0.2))
    sim.add_callback(Checkpointer(directory / "checkpoint.h5"), TimeInterval(0.3))
    return sim


def assert_same_state(first: dict, second: dict) -> None:
    assert set(first) == set(second)
    for name in first:
        a, b = np.asarray(first[name]), np.asarray(second[name])
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name  # bit for bit, NaN-safe


def assert_same_outputs(first: Path, second: Path) -> None:
    history_a, history_b = read_history(first / "history.csv"), read_history(second /
                                                                              "history.csv")
    assert list(history_a) == list(history_b)
    for column in history_a:
        if column != "wall_seconds":
            assert history_a[column].tobytes() == history_b[column].tobytes(), column
    snaps_a = sorted(p.name for p in first.glob("snap_*.h5"))
    assert snaps_a == sorted(p.name for p in second.glob("snap_*.h5")) and snaps_a
    for name in snaps_a:
        a, b = read_snapshot(first / name), read_snapshot(second / name)
        assert (a.time, a.step) == (b.time, b.step)
        for set_name, record in a.particles.items():
            assert_same_state({"x": record.x, "y": record.y, **record.fields},
                              {"x": b.particles[set_name].x, "y": b.particles[set_name].y,
                               **b.particles[set_name].fields})
        for grid_name, record in a.grids.items():
            assert_same_state(record.fields, b.grids[grid_name].fields)


@pytest.mark.parametrize("interrupt_at", [1, 6, 17])
def test_restart_equals_uninterrupted_run_bit_for_bit(tmp_path, interrupt_at):
    whole, split = tmp_path / "whole", tmp_path / "split"
    reference = make_simulation(whole)
    reference.run()

    first = make_simulation(split, stop_iteration=interrupt_at)
    assert first.run() == "stop_iteration"
    first.checkpoint(str(split / "checkpoint.h5"))
    second = make_simulation(split)
    second.restore(split / "checkpoint.h5")
    assert second.iteration == interrupt_at
    assert second.run() == "stop_time"

    assert reference.time == second.time and reference.iteration == second.iteration
    assert_same_state(reference.model.state_arrays(), second.model.state_arrays())
    assert_same_outputs(whole, split)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_writes_a_final_checkpoint_and_the_run_continues_identically(tmp_path, signum):
    whole, split = tmp_path / "whole", tmp_path / "split"
    reference = make_simulation(whole)
    reference.run()

    sim = make_simulation(split, handle_signals=True)

    def interrupt(s):
        if s.iteration == 9:
            os.kill(os.getpid(), signum)

    sim.add_callback(interrupt, IterationInterval(1), name="interrupt")
    handler_before = signal.getsignal(signum)
    assert sim.run() == "interrupted"
    assert signal.getsignal(signum) is handler_before
    assert sim.signal_received == signum
    assert read_checkpoint(split / "checkpoint.h5").step == 9

    resumed = make_simulation(split)
    resumed.add_callback(lambda s: None, IterationInterval(1), name="interrupt")
    resumed.restore(split / "checkpoint.h5")
    resumed.run()
    assert_same_state(reference.model.state_arrays(), resumed.model.state_arrays())
    assert_same_outputs(whole, split)


def test_failed_checkpoint_write_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    import h5py

    sim = make_simulation(tmp_path, stop_iteration=5)
    sim.run()
    path = tmp_path / "checkpoint.h5"
    good = read_checkpoint(path)
    Simulation(sim.model, stop_iteration=9).run()  # move the state on

    original = h5py.Group.create_dataset
    calls = {"count": 0}

    def failing(self, *args, **kwargs):
        calls["count"] += 1
        if calls["count"] == 3:
            raise OSError("No space left on device")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(OSError, match="No space left"):
        sim.checkpoint(str(path))
    monkeypatch.setattr(h5py.Group, "create_dataset", original)
    kept = read_checkpoint(path)
    assert kept.step == good.step == 5
    assert_same_state(kept.model_states[0], good.model_states[0])
    assert not (tmp_path / "checkpoint.h5.tmp").exists()


def test_process_killed_mid_checkpoint_leaves_the_previous_one_readable(tmp_path):
    script = textwrap.dedent(f"""
        import os, h5py
        from hybrid.simulation import Simulation
        from hybrid.cases.toy import ToyModel
        sim = Simulation(ToyModel(cells=12), stop_iteration=3)
        sim.run()
        sim.checkpoint({str(tmp_path / 'checkpoint.h5')!r})
        Simulation(sim.model, stop_iteration=8).run()
        original = h5py.Group.create_dataset
        calls = [0]
        def dying(self, *args, **kwargs):
            calls[0] += 1
            if calls[0] == 4:
                os._exit(9)  # no cleanup, no exception handler: like a kill -9
            return original(self, *args, **kwargs)
        h5py.Group.create_dataset = dying
        sim.checkpoint({str(tmp_path / 'checkpoint.h5')!r})
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert result.returncode == 9, result.stderr.decode()
    assert (tmp_path / "checkpoint.h5.tmp").exists()  # the half-written file
    kept = read_checkpoint(tmp_path / "checkpoint.h5")
    assert kept.step == 3
    model = ToyModel(cells=12)
    Simulation(model, stop_iteration=3).run()
    assert_same_state(kept.model_states[0], model.state_arrays())


def test_nan_stops_the_run_and_the_last_good_state_is_on_disk(tmp_path):
    nan_step = 10
    sim = make_simulation(tmp_path, model=ToyModel(**TOY, nan_at_step=nan_step))
    with pytest.raises(SimulationUnstable) as caught:
        sim.run()
    error = caught.value
    assert error.step == 12 and error.array == "release_time"  # first check after step 10
    index = error.index[0]
    assert error.position == (sim.model.x[index], sim.model.y[index])
    assert f"step {error.step}" in str(error) and "release_time" in str(error)
    assert "position x = " in str(error) and "last good state saved to" in str(error)
    saved = read_checkpoint(error.last_good_path)
    assert saved.step == 8

    clean = make_simulation(tmp_path / "clean", stop_iteration=8)
    clean.run()
    assert_same_state(saved.model_states[0], clean.model.state_arrays())
    assert saved.time == clean.time

    restarted = make_simulation(tmp_path, model=ToyModel(**TOY, nan_at_step=nan_step))
    restarted.restore(error.last_good_path)
    assert restarted.iteration == 8


def test_out_of_bound_diagnostic_stops_the_run(tmp_path):
    sim = Simulation(ToyModel(cells=8), stop_time=1.0)
    sim.add_callback(InstabilityCheck(tmp_path / "last_good.h5",
                                      bounds={"mode_amplitude": (0.9, None)}),
                     IterationInterval(1))
    with pytest.raises(SimulationUnstable, match=r"diagnostic out of bounds \[0.9, None\].*"
                                                 r"'mode_amplitude'") as caught:
        sim.run()
    saved = read_checkpoint(tmp_path / "last_good.h5")
    assert saved.step == caught.value.step - 1
    assert ToyModel(cells=8).load_state(saved.model_states[0], saved.time, saved.step) is None


def test_out_of_bound_state_array_stops_the_run_at_the_offending_particle(tmp_path):
    model = ToyModel(cells=8)
    sim = Simulation(model, stop_time=1.0)
    sim.add_callback(InstabilityCheck(tmp_path / "last_good.h5",
                                      bounds={"release_time": (None, 0.3)}),
                     IterationInterval(1))
    with pytest.raises(SimulationUnstable, match=r"value out of bounds \[None, 0.3\].*"
                                                 r"'release_time'") as caught:
        sim.run()
    error = caught.value
    index = error.index[0]
    assert model.release_time[index] > 0.3 and np.all(model.release_time[:index] <= 0.3)
    assert error.position == (model.x[index], model.y[index])
    assert "particle" in error.location and "'particles'" in error.location
    assert read_checkpoint(tmp_path / "last_good.h5").step == error.step - 1


def test_diagnostics_are_computed_once_per_step():
    calls = []

    class CountingToy(ToyModel):
        def diagnostics(self):
            calls.append(self.step_count)
            return super().diagnostics()

    sim = Simulation(CountingToy(cells=8), stop_iteration=4)
    for _ in range(3):
        sim.add_callback(lambda s: s.diagnostics(), IterationInterval(1))
    sim.run()
    assert calls == [0, 1, 2, 3, 4]


def test_checkpointer_refuses_a_non_finite_state(tmp_path):
    sim = Simulation(ToyModel(cells=8, nan_at_step=3), stop_time=1.0)
    sim.add_callback(Checkpointer(tmp_path / "checkpoint.h5"), IterationInterval(2))
    with pytest.raises(SimulationUnstable, match="checkpoint not written"):
        sim.run()
    assert read_checkpoint(tmp_path / "checkpoint.h5").step == 2


def test_restore_refuses_a_model_with_other_parameters(tmp_path):
    sim = Simulation(ToyModel(cells=8), stop_iteration=2)
    sim.run()
    sim.checkpoint(str(tmp_path / "c.h5"))
    other = Simulation(ToyModel(cells=10), stop_iteration=2)
    with pytest.raises(ValueError, match="cells: checkpoint 8 vs model 10"):
        other.restore(tmp_path / "c.h5")


# ---- through the command line ---------------------------------------------------------------
def final_state(run_dir: Path) -> dict:
    return read_checkpoint(run_dir / "checkpoint.h5").model_states[0]


def test_cli_restart_equals_uninterrupted_run(tmp_path):
    common = ["--resolution", "12", "--t-end", "0.8", "--quiet", "--no-vtu"]
    assert main(["run", "toy", *common, "--out", str(tmp_path / "whole")]) == 0
    assert main(["run", "toy", *common, "--max-steps", "13",
                 "--out", str(tmp_path / "split")]) == 0
    assert read_checkpoint(tmp_path / "split" / "checkpoint.h5").step == 13
    assert main(["run", "--restart", str(tmp_path / "split" / "checkpoint.h5"),
                 "--quiet", "--no-vtu"]) == 0
    assert_same_state(final_state(tmp_path / "whole"), final_state(tmp_path / "split"))
    assert_same_outputs(tmp_path / "whole", tmp_path / "split")


def test_cli_sigint_checkpoints_exits_130_and_restarts(tmp_path):
    run_dir = tmp_path / "run"
    arguments = ["run", "toy", "--resolution", "160", "--t-end", "0.3", "--no-vtu",
                 "--progress-interval", "0.05", "--out", str(run_dir)]
    process = subprocess.Popen(HYBRID + arguments, stderr=subprocess.PIPE, text=True,
                               cwd=tmp_path)
    try:
        for line in process.stderr:
            if "steps/s" in line:  # running: at least one step done
                process.send_signal(signal.SIGINT)
                break
        _, rest = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, rest
    assert "interrupted; continue with: hybrid run toy --restart" in rest
    interrupted = read_checkpoint(run_dir / "checkpoint.h5")
    assert 0 < interrupted.time < 0.3

    resumed = subprocess.run(HYBRID + ["run", "--restart", str(run_dir / "checkpoint.h5"),
                                       "--quiet", "--no-vtu"],
                             capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    whole = tmp_path / "whole"
    assert main(["run", "toy", "--resolution", "160", "--t-end", "0.3", "--no-vtu", "--quiet",
                 "--out", str(whole)]) == 0
    assert_same_state(final_state(whole), final_state(run_dir))
    assert_same_outputs(whole, run_dir)


def test_cli_nan_injection_exits_3_with_last_good_state(tmp_path, capsys):
    run_dir = tmp_path / "run"
    code = main(["run", "toy", "--set", "nan_at_step=7", "--check-interval", "5", "--quiet",
                 "--out", str(run_dir)])
    assert code == 3
    message = capsys.readouterr().err
    assert "numerical instability: non-finite value at time" in message
    assert "step 10 in 'release_time'" in message and "position x = " in message
    assert f"--restart {run_dir / 'last_good.h5'}" in message
    saved = read_checkpoint(run_dir / "last_good.h5")
    assert saved.step == 5 and saved.metadata["case"] == "toy"
    import json

    results = json.loads((run_dir / "results.json").read_text())
    assert results["status"] == "unstable" and results["instability"]["step"] == 10


def _small_resolution(case: str) -> list[str]:
    from hybrid.cases.registry import get_case

    flagged = [p for p in get_case(case).parameters if p.cli_flag == "resolution"]
    # twice the smallest, or the default where that is smaller
    return ["--resolution", str(int(min(2 * flagged[0].minimum, flagged[0].default)))] if flagged else []


# cylinder-channel: twelve coupled steps from rest iterate the exchange ten times each (about
# two minutes); its restart goes through the same CoupledSPHFV state as standing-wave-fv's
RESTART_CASES = [name for name in __import__("hybrid.cases.registry", fromlist=["case_names"]).case_names()
                 if name != "cylinder-channel"]


@pytest.mark.slow
@pytest.mark.parametrize("case", RESTART_CASES)
def test_every_case_restarts_bit_for_bit(case, tmp_path):
    common = ["run", case, *_small_resolution(case), "--quiet", "--no-vtu"]
    assert main([*common, "--max-steps", "6", "--out", str(tmp_path / "whole")]) == 0
    assert main([*common, "--max-steps", "3", "--out", str(tmp_path / "split")]) == 0
    assert main(["run", "--restart", str(tmp_path / "split" / "checkpoint.h5"),
                 "--max-steps", "3", "--quiet", "--no-vtu"]) == 0
    whole = read_checkpoint(tmp_path / "whole" / "checkpoint.h5")
    split = read_checkpoint(tmp_path / "split" / "checkpoint.h5")
    assert whole.step == split.step == 6 and whole.time == split.time
    assert_same_state(whole.model_states[0], split.model_states[0])
    assert_same_outputs(tmp_path / "whole", tmp_path / "split")


class _FailingToy(ToyModel):
    """A toy model whose step raises like a solver asked for a value it cannot give."""

    def __init__(self, fail_at_step: int, **kwargs):
        super().__init__(**kwargs)
        self.fail_at_step = fail_at_step

    def step(self, dt):
        if self.step_count + 1 == self.fail_at_step:
            raise ValueError("y must lie between the walls")
        super().step(dt)


def test_a_step_that_raises_stops_the_run_with_a_diagnosis_and_the_last_good_state(tmp_path):
    sim = make_simulation(tmp_path, model=_FailingToy(fail_at_step=7, **TOY))
    with pytest.raises(SimulationUnstable, match=r"model step failed \(ValueError: y must lie") as caught:
        sim.run()
    error = caught.value
    assert error.step == 6 and "model 0 (_FailingToy)" in str(error)
    assert isinstance(error.__cause__, ValueError)
    saved = read_checkpoint(error.last_good_path)
    assert saved.step == 4  # the last instability check before the failure
