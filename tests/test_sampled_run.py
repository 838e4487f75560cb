"""The runner's pieces for studies: step landing by clipping, time schedules that sample
without trimming, the Recorder, per-model step seconds and run_sampled."""
from __future__ import annotations

import io
import math

import numpy as np
import pytest

from hybrid.simulation import (IterationInterval, Recorder, Simulation, SimulationUnstable,
                               TimeInterval, run_sampled)
from hybrid.cases.toy import ToyModel


def plain_loop(model, output_times):
    """The loop the studies wrote by hand: dt = min(stable_dt, t_out - t)."""
    times = []
    for t_out in output_times:
        while model.time < t_out - 1e-12:
            model.step(min(model.stable_dt(), t_out - model.time))
        times.append(model.time)
    return np.array(times), model.state_arrays()


def test_clip_landing_repeats_the_plain_loop_bit_for_bit():
    interval, stop = 0.07, 0.5
    output_times = interval * np.arange(math.floor(stop / interval) + 1)
    reference_times, reference = plain_loop(ToyModel(cells=8), list(output_times) + [stop])
    model = ToyModel(cells=8)
    run = run_sampled(model, stop, lambda sim: {"u0": float(model.state_arrays()["temperature"].flat[0])},
                      TimeInterval(interval), progress_interval=None)
    assert np.array_equal(run.samples["time"], reference_times[:-1])
    assert model.time == reference_times[-1]
    for name, array in model.state_arrays().items():
        assert np.array_equal(array, reference[name]), name
    # the default landing splits the last gap instead: another step sequence
    even = ToyModel(cells=8)
    sim = Simulation(even, stop_time=stop)
    sim.add_callback(lambda s: None, TimeInterval(interval))
    sim.run()
    assert even.step_count != model.step_count or not np.array_equal(
        even.state_arrays()["temperature"], model.state_arrays()["temperature"])


def test_an_unknown_landing_is_refused():
    with pytest.raises(ValueError, match="landing = 'round'"):
        Simulation(ToyModel(cells=8), stop_time=1.0, landing="round")


def test_a_time_interval_without_landing_leaves_the_steps_alone():
    model = ToyModel(cells=8)
    stable = model.stable_dt()
    sim = Simulation(model, stop_time=10 * stable)
    sampler = Recorder(lambda s: {})
    sim.add_callback(sampler, TimeInterval(0.37 * stable, land=False))
    steps: list[float] = []
    sim.add_callback(lambda s: steps.append(s.dt), IterationInterval(1))
    sim.run()
    assert np.allclose(steps[1:], stable, rtol=1e-12)  # no step trimmed to a sample time
    times = sampler.column("time")
    # the first step at or past each sample time, every step covering at least one
    assert times[0] == 0.0 and np.allclose(np.diff(times), stable, rtol=1e-12)


def test_recorder_rows_columns_and_the_initial_state():
    model = ToyModel(cells=8)
    sim = Simulation(model, stop_iteration=6)
    every = Recorder(lambda s: {"step_twice": 2 * s.iteration}, name="every")
    after = Recorder(lambda s: {"step_twice": 2 * s.iteration}, initial=False, name="after")
    sim.add_callback(every, IterationInterval(2))
    sim.add_callback(after, IterationInterval(2))
    sim.run()
    assert every.column("step").tolist() == [0, 2, 4, 6]
    assert after.column("step").tolist() == [2, 4, 6]
    assert after.columns()["step_twice"].tolist() == [4, 8, 12]
    with pytest.raises(KeyError, match="no column 'speed'"):
        every.column("speed")
    restored = Recorder(lambda s: {})
    restored.load_state(every.state())
    assert restored.rows == every.rows


def test_step_seconds_are_kept_per_model():
    first, second = ToyModel(cells=8), ToyModel(cells=16)
    sim = Simulation([first, second], stop_iteration=3)
    sim.run()
    assert len(sim.step_seconds) == 2 and all(s > 0 for s in sim.step_seconds)
    assert sum(sim.step_seconds) <= sim.timers.seconds["step"] * (1 + 1e-9)


def test_run_sampled_stops_on_a_non_finite_state_and_reports_it():
    model = ToyModel(cells=8)

    def poison(sim):
        if sim.iteration == 3:
            model.state_arrays()["temperature"].flat[0] = math.nan
        return {}

    stream = io.StringIO()
    run = run_sampled(model, 1.0, poison, stream=stream, progress_interval=1e-9,
                      catch_unstable=True)
    assert run.stop_reason == "unstable" and not run.stable
    assert run.error.step == 4  # the check after the poisoned step's next step
    assert isinstance(run.error, SimulationUnstable)
    with pytest.raises(SimulationUnstable):
        run_sampled(ToyModel(cells=8), 1.0, lambda s: {}, check_interval=1,
                    bounds={"temperature": (None, -1.0)}, progress_interval=None)


@pytest.mark.parametrize("keyword, value", [("check_interval", 0), ("progress_interval", 0.0)])
def test_run_sampled_refuses_bad_intervals(keyword, value):
    with pytest.raises(ValueError, match=keyword):
        run_sampled(ToyModel(cells=8), 1.0, **{keyword: value})


def test_fixed_dt_takes_the_prescribed_steps_without_asking_stable_dt():
    model = ToyModel(cells=8)
    dt = 0.3 * model.stable_dt()
    asked = []
    original = model.stable_dt
    model.stable_dt = lambda: asked.append(1) or original()
    reference = ToyModel(cells=8)
    for _ in range(7):
        reference.step(dt)
    run = run_sampled(model, math.inf, lambda s: {"dt": s.dt}, initial=False, fixed_dt=dt,
                      stop_iteration=7, progress_interval=None)
    assert run.stop_reason == "stop_iteration" and not asked
    assert run.samples["dt"].tolist() == [dt] * 7
    assert model.time == reference.time
    assert np.array_equal(model.state_arrays()["temperature"],
                          reference.state_arrays()["temperature"])
    with pytest.raises(ValueError, match="fixed_dt = 0.1 and max_dt = 0.2"):
        Simulation(ToyModel(cells=8), stop_time=1.0, fixed_dt=0.1, max_dt=0.2)
