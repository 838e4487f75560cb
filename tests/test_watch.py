"""The quantities models watch (``Model.watch``) and the instability check that enforces them."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.protocol import Watched
from hybrid.simulation import InstabilityCheck, Simulation, SimulationUnstable
from hybrid.cases.toy import ToyModel


class _OverStepped(ToyModel):
    """The toy grid at twice its diffusive limit (Fourier 0.5 > 1/4): the checkerboard
    mode grows by |1 - 8 F| = 3 a step, long before any value is non-finite."""

    def __init__(self, **options) -> None:
        super().__init__(**options)
        j, i = np.indices(self.temperature.shape)
        self.temperature += 1e-6 * (-1.0) ** (i + j)

    def stable_dt(self) -> float:
        return 0.5 * self.cell_size ** 2 / self.diffusivity


def test_watched_range_inside_and_outside():
    assert Watched(0.01, None, 0.05, "r").inside()
    assert not Watched(0.06, None, 0.05, "r").inside()
    assert not Watched(-1.0, 0.0, None, "r").inside()
    assert not Watched(float("nan"), None, None, "r").inside()
    assert Watched(1.0, None, 2.0, "r", "cell").prefixed("fv").location == "fv: cell"


def test_a_growing_toy_field_is_stopped_by_its_watch_with_place_and_last_state(tmp_path):
    model = _OverStepped(cells=8, swirl=0.0)
    sim = Simulation(model, stop_time=100.0)
    sim.add_callback(InstabilityCheck(tmp_path / "last_good.h5"), name="check")
    with pytest.raises(SimulationUnstable) as caught:
        sim.run()
    error = caught.value
    assert error.array == "temperature" and "watched quantity outside [0.0, 2.0]" in str(error)
    assert np.all(np.isfinite(model.temperature))
    assert error.position is not None and error.last_good_path is not None
    assert (tmp_path / "last_good.h5").is_file()


def test_the_watch_can_be_switched_off():
    model = _OverStepped(cells=8, swirl=0.0)
    sim = Simulation(model, stop_iteration=30)
    sim.add_callback(InstabilityCheck(watch=False), name="check")
    sim.run()
    assert not model.watch()["temperature"].inside()


def test_sph_watch_reports_the_densest_fluid_particle():
    from hybrid.cases.taylor_green import make_taylor_green

    model = make_taylor_green(16, 100.0)
    model.particles.rho[7] = 1.08 * model.params.rho0
    watched = model.watch()["density_variation"]
    assert watched.value == pytest.approx(0.08) and not watched.inside()
    assert watched.location == "fluid particle 7"
    assert watched.position == (float(model.particles.x[7]), float(model.particles.y[7]))
