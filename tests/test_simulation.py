"""The runner: schedules, time-step trimming, stop conditions, callbacks, several models,
and the toy model's numerics against its exact solutions."""
from __future__ import annotations

import io
import math
import time

import numpy as np

from hybrid.simulation import (AnyOf, IterationInterval, ProgressMessenger, Simulation,
                               TimeInterval, WallTimeInterval)
from hybrid.cases.toy import ToyModel


def recorder(log: list):
    def record(sim: Simulation) -> None:
        log.append((sim.time, sim.iteration))
    return record


def test_time_interval_output_times_are_landed_on_exactly():
    model = ToyModel(cells=8)
    sim = Simulation(model, stop_time=0.5)
    log: list = []
    sim.add_callback(recorder(log), TimeInterval(0.07))
    assert model.stable_dt() < 0.07 < 2 * model.stable_dt()  # trimming is exercised
    assert sim.run() == "stop_time"
    times = np.array([t for t, _ in log])
    expected = 0.07 * np.arange(len(times))
    assert len(times) == math.floor(0.5 / 0.07) + 1
    assert np.max(np.abs(times - expected)) < 1e-14
    assert abs(sim.time - 0.5) < 1e-14


def test_trimming_never_exceeds_stable_dt_and_avoids_slivers():
    model = ToyModel(cells=8)
    stable = model.stable_dt()
    sim = Simulation(model, stop_time=1.0)
    steps: list[float] = []
    sim.add_callback(lambda s: steps.append(s.dt), IterationInterval(1))
    sim.add_callback(lambda s: None, TimeInterval(0.1))
    sim.run()
    dts = np.array(steps[1:])  # the first entry is the initial call (dt undefined)
    assert np.all(dts <= stable * (1 + 1e-12))
    # No step shorter than a quarter of the stable one: trimming splits, not slivers.
    assert dts.min() > 0.25 * stable


def test_iteration_interval_fires_on_multiples_including_start():
    sim = Simulation(ToyModel(cells=8), stop_iteration=10)
    log: list = []
    sim.add_callback(recorder(log), IterationInterval(3))
    assert sim.run() == "stop_iteration"
    assert [i for _, i in log] == [0, 3, 6, 9]
    assert sim.iteration == 10


def test_wall_time_interval_and_wall_time_limit():
    sim = Simulation(ToyModel(cells=8), stop_iteration=5)
    log: list = []
    sim.add_callback(recorder(log), WallTimeInterval(1e-12))
    sim.run()
    assert [i for _, i in log] == [0, 1, 2, 3, 4, 5]
    rare = Simulation(ToyModel(cells=8), stop_iteration=5)
    rare_log: list = []
    rare.add_callback(recorder(rare_log), WallTimeInterval(3600.0))
    rare.run()
    assert rare_log == []
    limited = Simulation(ToyModel(cells=8), stop_time=100.0, wall_time_limit=1e-12)
    assert limited.run() == "wall_time_limit"
    assert limited.iteration == 0

    class SlowToy(ToyModel):
        def step(self, dt: float) -> None:
            time.sleep(0.01)
            super().step(dt)

    slow = Simulation(SlowToy(cells=8), stop_time=100.0, wall_time_limit=0.05)
    assert slow.run() == "wall_time_limit"
    assert 1 <= slow.iteration <= 6  # each step takes at least 0.01 s


def test_callback_can_stop_and_callbacks_run_in_priority_order():
    sim = Simulation(ToyModel(cells=8), stop_time=10.0)
    order: list[str] = []

    def late(s):
        order.append("late")
        if s.iteration == 4:
            s.stop("enough")

    sim.add_callback(late, IterationInterval(1), priority=10)
    sim.add_callback(lambda s: order.append("early"), IterationInterval(1), priority=-10)
    assert sim.run() == "enough"
    assert sim.iteration == 4
    assert order[:4] == ["early", "late", "early", "late"]


def test_several_models_share_the_smallest_stable_dt():
    fast = ToyModel(cells=8, cfl=0.5)
    slow = ToyModel(cells=8, cfl=0.1)
    reference = ToyModel(cells=8, cfl=0.1)
    sim = Simulation([fast, slow], stop_iteration=6)
    sim.run()
    Simulation(reference, stop_iteration=6).run()
    assert fast.time == slow.time == reference.time
    assert fast.step_count == slow.step_count == 6
    np.testing.assert_array_equal(slow.temperature, reference.temperature)
    assert set(sim.diagnostics()) == {f"m{i}.{k}" for i in (0, 1) for k in fast.diagnostics()}
    assert set(sim.output_fields()) == {"m0_particles", "m0_grid", "m1_particles", "m1_grid"}


def test_progress_line_reports_time_step_rate_and_eta():
    stream = io.StringIO()
    sim = Simulation(ToyModel(cells=8), stop_time=0.3)
    sim.add_callback(ProgressMessenger(stream), IterationInterval(2))
    sim.run()
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("starting at t = 0")
    assert lines[-1].startswith("stopped (stop_time) at t = 0.3")
    middle = [line for line in lines if "steps/s" in line and line.find("step 2 ") > 0]
    assert middle, lines
    for token in ("t = ", "/ 0.3", "dt ", "steps/s", "ETA "):
        assert token in middle[0]


def test_any_of_fires_for_each_schedule_and_trims_to_the_earliest():
    sim = Simulation(ToyModel(cells=8), stop_time=0.3)
    log: list = []
    sim.add_callback(recorder(log), AnyOf(TimeInterval(0.1), TimeInterval(0.15)))
    sim.run()
    times = np.array([t for t, _ in log])
    np.testing.assert_allclose(times, [0.0, 0.1, 0.15, 0.2, 0.3], atol=1e-14)


def test_particle_count_changes_during_a_run():
    model = ToyModel(cells=8)
    counts = set()
    sim = Simulation(model, stop_time=0.5)
    sim.add_callback(lambda s: counts.add(s.model.x.size), IterationInterval(1))
    sim.run()
    assert len(counts) > 1


def _grid_diffusion_reference(temperature: np.ndarray, factor: float) -> np.ndarray:
    """One explicit 5-point step, written as plain loops."""
    n = temperature.shape[0]
    out = temperature.copy()
    for j in range(n):
        for i in range(n):
            out[j, i] = temperature[j, i] + factor * (
                temperature[(j + 1) % n, i] + temperature[(j - 1) % n, i]
                + temperature[j, (i + 1) % n] + temperature[j, (i - 1) % n]
                - 4.0 * temperature[j, i])
    return out


def test_toy_grid_step_matches_plain_loop_reference():
    model = ToyModel(cells=8)
    model.temperature = model.temperature + np.random.default_rng(3).normal(size=(8, 8))
    before = model.temperature.copy()
    dt = model.stable_dt()
    model.step(dt)
    factor = model.diffusivity * dt / model.cell_size ** 2
    np.testing.assert_allclose(model.temperature, _grid_diffusion_reference(before, factor),
                               rtol=1e-14, atol=1e-14)


def test_toy_grid_diffusion_converges_at_second_order():
    expected_order = 2.0
    errors, sizes = [], []
    for cells in (16, 32, 64):
        model = ToyModel(cells=cells, diffusivity=0.01, wind=1e-3, swirl=0.0)
        Simulation(model, stop_time=0.5).run()
        exact = math.exp(-2.0 * model.wavenumber ** 2 * model.diffusivity * model.time)
        errors.append(abs(model.mode_amplitude() - exact))
        sizes.append(model.cell_size)
    order = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert abs(order - expected_order) < 0.15, (order, errors)
    assert abs(ToyModel(cells=8).diagnostics()["heat"] - model.diagnostics()["heat"]) < 1e-12


def test_toy_particles_follow_exact_trajectories_at_second_order():
    expected_order = 2.0
    errors, steps = [], []
    for cfl in (0.4, 0.2, 0.1):
        model = ToyModel(cells=8, diffusivity=1e-6, swirl=0.3, cfl=cfl)
        Simulation(model, stop_time=0.8).run()
        x_exact, y_exact = model.exact_positions()
        dy = (model.y - y_exact + 0.5) % 1.0 - 0.5
        errors.append(np.max(np.hypot(model.x - x_exact, dy)))
        steps.append(model.stable_dt())
    order = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert abs(order - expected_order) < 0.2, (order, errors)
