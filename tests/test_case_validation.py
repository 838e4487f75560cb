"""Bad input is refused before any work, with a message naming the parameter, its value and
the allowed range."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.cases.registry import get_case
from hybrid.cli import main
from hybrid.output.hdf5 import write_snapshot
from hybrid.simulation.case import Parameter
from hybrid.simulation import (IterationInterval, Simulation, TimeInterval,
                               WallTimeInterval)
from hybrid.cases.toy import ToyModel

# (command-line arguments after "run", expected text of the error)
BAD_RUNS = [
    (["nope"], "case = 'nope' is not a known case; known cases: "),
    (["toy", "--resolution", "2"],
     "parameter 'cells' = '2' is outside the allowed range [4, 1024] cells"),
    (["toy", "--resolution", "5000"],
     "parameter 'cells' = '5000' is outside the allowed range [4, 1024] cells"),
    (["toy", "--resolution", "3.5"], "parameter 'cells' = '3.5' must be an integer, allowed [4, 1024]"),
    (["toy", "--resolution", "many"], "parameter 'cells' = 'many' must be an integer"),
    (["toy", "--re", "100"], "--re = '100' does not apply to case 'toy'"),
    (["toy", "--t-end", "-1"], "parameter 't_end' = '-1' is outside the allowed range [0, 10000] s"),
    (["toy", "--t-end", "0"], "parameter 't_end' = '0' is outside the allowed range (0, 10000]"),
    (["toy", "--t-end", "nan"], "parameter 't_end' = 'nan' is not finite"),
    (["toy", "--t-end", "1e9"], "parameter 't_end' = '1e9' is outside the allowed range"),
    (["toy", "--set", "diffusivity=-1"],
     "parameter 'diffusivity' = '-1' is outside the allowed range [1e-08, 10] m^2/s"),
    (["toy", "--set", "diffusivity=inf"], "parameter 'diffusivity' = 'inf' is not finite"),
    (["toy", "--set", "nosuch=1"],
     "case 'toy' has no parameter 'nosuch'; its parameters are: cells, particles_per_side"),
    (["toy", "--set", "cells"], "--set 'cells' must have the form NAME=VALUE"),
    (["toy", "--resolution", "8", "--set", "cells=8"], "parameter 'cells' is given twice"),
    (["toy", "--snapshot-interval", "0"],
     "--snapshot-interval = '0' is outside the allowed range (0, 1]"),
    (["toy", "--snapshot-interval", "2"],
     "--snapshot-interval = '2' is outside the allowed range (0, 1]"),
    (["toy", "--history-interval", "often"], "--history-interval = 'often' must be a number"),
    (["toy", "--max-steps", "0"], "--max-steps = '0' is outside the allowed range [1, inf)"),
    (["toy", "--wall-time-limit", "-5"],
     "--wall-time-limit = '-5' is outside the allowed range (0, inf]"),
    (["toy", "--checkpoint-interval", "0"], "--checkpoint-interval = '0' is outside the allowed"),
    (["toy", "--progress-interval", "nan"], "--progress-interval = 'nan' is outside the allowed"),
    (["toy", "--check-interval", "1.5"], "--check-interval = '1.5' must be an integer in [1, inf)"),
    (["toy", "--threads", "0"], "--threads = '0' is outside the allowed range [1, "),
    (["toy", "--threads", "100000"], "--threads = '100000' is outside the allowed range [1, "),
    (["toy", "--threads", "two"], "--threads = 'two' must be an integer in [1, "),
    (["--resolution", "8"], "CASE is missing: give a case name"),
    (["toy", "--restart", "missing.h5"], "checkpoint file 'missing.h5' does not exist"),
]


@pytest.mark.parametrize("arguments, expected", BAD_RUNS,
                         ids=[" ".join(a) for a, _ in BAD_RUNS])
def test_bad_run_arguments_are_refused_before_any_work(arguments, expected, tmp_path, capsys,
                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "never"
    code = main(["run", *arguments, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert expected in err
    assert not out.exists()  # validation happens before the output directory is made


def make_checkpoint(tmp_path):
    run_dir = tmp_path / "done"
    assert main(["run", "toy", "--t-end", "0.2", "--out", str(run_dir), "--quiet",
                 "--no-vtu"]) == 0
    return run_dir / "checkpoint.h5"


@pytest.mark.parametrize("arguments, expected", [
    (["--resolution", "20"], "parameter 'cells' = '20' differs from the checkpoint's 16"),
    (["--t-end", "0.1"], "--t-end = '0.1' is before the checkpoint's time 0.2"),
    (["--history-interval", "0.01"],
     "--history-interval = '0.01' differs from the checkpoint's 0.004"),
    (["--set", "wind=2"], "parameter 'wind' = '2' differs from the checkpoint's 1.0"),
])
def test_restart_with_conflicting_options_is_refused(arguments, expected, tmp_path, capsys):
    checkpoint = make_checkpoint(tmp_path)
    capsys.readouterr()
    assert main(["run", "--restart", str(checkpoint), *arguments]) == 1
    assert expected in capsys.readouterr().err


def test_restart_from_files_that_are_not_checkpoints(tmp_path, capsys):
    write_snapshot(tmp_path / "snap.h5", {}, 0.0, 0, {})
    (tmp_path / "text.h5").write_text("not hdf5")
    assert main(["run", "--restart", str(tmp_path / "snap.h5")]) == 1
    assert "is a snapshot file, expected a checkpoint" in capsys.readouterr().err
    assert main(["run", "--restart", str(tmp_path / "text.h5")]) == 1
    assert "is not a readable HDF5 file" in capsys.readouterr().err


def test_restart_case_must_match(tmp_path, capsys):
    checkpoint = make_checkpoint(tmp_path)
    capsys.readouterr()
    assert main(["run", "taylor-green", "--restart", str(checkpoint)]) == 1
    assert "CASE = 'taylor-green' differs from the checkpoint's case 'toy'" in \
        capsys.readouterr().err


def test_out_must_be_a_directory(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    assert main(["run", "toy", "--out", str(tmp_path / "file")]) == 1
    assert "--out = " in capsys.readouterr().err


@pytest.mark.parametrize("command, expected", [
    (["export", "{missing}", "--vtu"], "run directory '{missing}' does not exist"),
    (["export", "{empty}", "--vtu"], "holds no snapshots"),
    (["plot", "{empty}"], "history file '{empty}/history.csv' does not exist"),
])
def test_export_and_plot_of_bad_directories(command, expected, tmp_path, capsys):
    names = {"missing": str(tmp_path / "missing"), "empty": str(tmp_path)}
    assert main([part.format(**names) for part in command]) == 1
    assert expected.format(**names) in capsys.readouterr().err


# ---- the Python interface --------------------------------------------------------------------
@pytest.mark.parametrize("make, expected", [
    (lambda: IterationInterval(0), r"IterationInterval interval = 0 is outside the allowed "
                                   r"range \[1, inf\)"),
    (lambda: IterationInterval(2.5), "IterationInterval interval = 2.5"),
    (lambda: TimeInterval(-0.1), r"TimeInterval interval = -0.1 is outside the allowed range "
                                 r"\(0, inf\)"),
    (lambda: WallTimeInterval(math.nan), "WallTimeInterval interval = nan is outside"),
    (lambda: Simulation([]), "models is empty"),
    (lambda: Simulation(object()), r"models\[0\] \(object\) does not implement the Model "
                                   "protocol: missing time"),
    (lambda: Simulation(ToyModel(), stop_time=-1.0),
     r"stop_time = -1.0 is outside the allowed range \[0.0, inf\]"),
    (lambda: Simulation(ToyModel(), stop_iteration=-3), "stop_iteration = -3 is outside"),
    (lambda: Simulation(ToyModel(), wall_time_limit=0), r"wall_time_limit = 0 is outside the "
                                                        r"allowed range \(0, inf\)"),
    (lambda: Simulation(ToyModel(), max_dt=math.nan), "max_dt = nan is outside"),
    (lambda: Simulation(ToyModel()).run(), "the simulation has no stop condition"),
    (lambda: Simulation(ToyModel(), stop_time=1).add_callback(42), "callback function = 42 "
                                                                   "is not callable"),
    (lambda: Simulation(ToyModel(), stop_time=1).add_callback(print, schedule=5),
     "schedule = 5 has no due"),
    (lambda: ToyModel(cells=2), r"cells = 2 is outside the allowed range \[4, 4096\]"),
    (lambda: ToyModel(fourier=0.3), r"fourier = 0.3 is outside the allowed range"),
    (lambda: get_case("toy").validate({"cells": True}), "parameter 'cells' = True must be an "
                                                        "integer"),
    (lambda: get_case("toy").validate({"wind": "fast"}), "parameter 'wind' = 'fast' must be "
                                                         "a number"),
    (lambda: Parameter("mode", str, "a", "mode", choices=("a", "b")).validate("c"),
     "parameter 'mode' = 'c' is not allowed; allowed one of a, b"),
])
def test_bad_python_arguments(make, expected):
    with pytest.raises(ValueError, match=expected):
        make()


def test_models_at_different_times_are_refused():
    late = ToyModel()
    late.time = 0.5
    with pytest.raises(ValueError, match=r"models start at different times \[0.0, 0.5\]"):
        Simulation([ToyModel(), late], stop_time=1.0)


def test_duplicate_callback_names_are_refused():
    sim = Simulation(ToyModel(), stop_time=1.0)
    sim.add_callback(print, name="out")
    with pytest.raises(ValueError, match="callback name = 'out' is already used"):
        sim.add_callback(print, name="out")


def test_every_case_default_is_inside_its_own_range():
    for name in ("toy",):
        spec = get_case(name)
        assert spec.validate({}) == spec.defaults()
        for parameter in spec.parameters:
            if parameter.minimum is not None:
                with pytest.raises(ValueError, match=f"parameter '{parameter.name}'"):
                    parameter.validate(parameter.minimum - max(1, abs(parameter.minimum)))
            if parameter.maximum is not None:
                with pytest.raises(ValueError, match=f"parameter '{parameter.name}'"):
                    parameter.validate(parameter.maximum * 2 + 1)
    assert np.isfinite(get_case("toy").default_stop_time)


def test_the_listed_kernel_names_are_the_compiled_kernels():
    from hybrid.cases.standing_wave_case import SPH_KERNEL_NAMES
    from hybrid.sph.kernels import KERNELS

    assert SPH_KERNEL_NAMES == tuple(sorted(KERNELS))


def test_an_unknown_sph_kernel_is_refused_by_name():
    spec = get_case("standing-wave-fv")
    with pytest.raises(ValueError, match="parameter 'sph_kernel' = 'cubic'.*wendland_c4"):
        spec.validate({"sph_kernel": "cubic"})
    assert spec.validate({"sph_kernel": "wendland_c4"})["sph_kernel"] == "wendland_c4"


def test_the_coupled_wave_refuses_a_smoothing_length_outside_its_kernels_range():
    from hybrid.cases.standing_wave_fv import make_standing_wave_fv

    with pytest.raises(ValueError, match=r"SPH region 'sph': h_over_dx=1.4 is outside "
                                         r"\[1.5, 3.0\] for kernel 'wendland_c4'"):
        make_standing_wave_fv(40, sph_kernel="wendland_c4", sph_h_over_dx=1.4)
    with pytest.raises(ValueError, match="kernel='cubic' is not known"):
        make_standing_wave_fv(40, sph_kernel="cubic")


def test_the_smoothing_range_of_the_wave_cases_spans_every_kernel():
    from hybrid.sph.kernels import KERNELS

    for name in ("standing-wave", "standing-wave-pair", "standing-wave-fv"):
        parameter = next(p for p in get_case(name).parameters if p.name.endswith("h_over_dx"))
        assert parameter.minimum == min(k.h_over_dx_range[0] for k in KERNELS.values())
        assert parameter.maximum == max(k.h_over_dx_range[1] for k in KERNELS.values())
