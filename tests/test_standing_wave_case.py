"""The standing-wave SPH set-up: lattice, hydrostatic rest state, domain split."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from hybrid.cases.standing_wave import (
    StandingWaveSetup,
    fluid_kinetic_energy,
    hydrostatic_pressure,
    lattice_spacing,
    make_standing_wave,
    make_standing_wave_pair,
)
from hybrid.sph.particles import ParticleKind


def _fluid(model):
    pa = model.particles
    return pa.kind == ParticleKind.FLUID


def test_initial_kinetic_energy_converges_at_second_order_to_the_integral():
    # rows fill [-H, 0] exactly (midpoint rule in y, exact in x for the periodic sine):
    # the particle sum of m |u|^2 / 2 converges at second order to the integral with the
    # hydrostatic density; a lattice off by a fraction of a row would give first order
    setup = StandingWaveSetup(re=1500.0)
    c0 = setup.default_sound_speed
    k, w, big_h = setup.wavenumber, setup.frequency, setup.depth

    def integrand(y):
        rho = 1.0 + hydrostatic_pressure(np.array(y), 1.0, 1.0, c0) / c0 ** 2
        speed2 = (setup.amplitude * w / math.sinh(k * big_h)) ** 2 * 0.5 * (
            math.cosh(k * (y + big_h)) ** 2 + math.sinh(k * (y + big_h)) ** 2)
        return 0.5 * float(rho) * speed2

    exact = quad(integrand, -big_h, 0.0, epsabs=0, epsrel=1e-13)[0]
    resolutions = np.array([20, 40, 80])
    errors = []
    for n in resolutions:
        domain = make_standing_wave(int(n), settle_time=0.0)
        errors.append(abs(fluid_kinetic_energy(domain.model) - exact) / exact)
    order = -np.polyfit(np.log(resolutions), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.15)


def test_lattice_rows_reach_bottom_and_surface_exactly():
    for n in (25, 50):
        dx, dy, ny = lattice_spacing(n)
        assert ny * dy == pytest.approx(0.5, rel=1e-14) and dy <= dx
        domain = make_standing_wave(n, settle_time=0.0)
        pa = domain.model.particles
        fluid = _fluid(domain.model)
        assert pa.y[fluid].max() == pytest.approx(-dy / 2, rel=1e-12)
        assert pa.y[fluid].min() == pytest.approx(-0.5 + dy / 2, rel=1e-12)
        walls = pa.kind == ParticleKind.WALL
        assert np.all(pa.free_slip[walls] == 1) and pa.y[walls].max() == pytest.approx(-0.5 - dy / 2)
        assert domain.model.params.free_surface and domain.bands is None


def test_still_tank_stays_at_rest():
    domain = make_standing_wave(25, amplitude=0.0)
    model = domain.model
    scale = math.sqrt(domain.setup.gravity * domain.setup.depth)
    period = 2 * math.pi / domain.setup.frequency
    largest = 0.0
    while model.time < 2 * period:
        model.step(model.stable_dt())
        pa = model.particles
        fluid = _fluid(model)
        largest = max(largest, float(np.sqrt(np.max(pa.u[fluid] ** 2 + pa.v[fluid] ** 2))))
    assert largest < 1e-3 * scale


def test_a_settling_that_blows_up_stops_with_where_and_when():
    from hybrid.setup.hydrostatic import check_settling as _check_settling
    from hybrid.simulation import SimulationUnstable

    model = make_standing_wave(16, 500.0).model
    fluid = _fluid(model)
    c0 = model.params.c0
    _check_settling(model, fluid, c0)  # the wave's speeds are far below c0
    pa = model.particles
    runaway = int(np.flatnonzero(fluid)[7])
    pa.v[runaway] = 1.5 * c0
    with pytest.raises(SimulationUnstable, match="did not settle") as caught:
        _check_settling(model, fluid, c0)
    assert caught.value.index == (runaway,)
    assert caught.value.position == (pa.x[runaway], pa.y[runaway])
    pa.v[runaway] = np.nan
    with pytest.raises(SimulationUnstable, match="inf"):
        _check_settling(model, fluid, c0)


def test_coupled_still_tank_stays_at_rest():
    pair = make_standing_wave_pair(25, 25, amplitude=0.0)
    coupled = pair.coupled
    scale = math.sqrt(pair.upper.setup.gravity * pair.upper.setup.depth)
    period = 2 * math.pi / pair.upper.setup.frequency
    largest = 0.0
    while coupled.time < period:
        coupled.step(coupled.stable_dt())
        largest = max(largest, coupled.diagnostics()["max_speed"])
    assert largest < 1e-3 * scale


def test_two_domains_split_the_single_domain_fluid_without_overlap():
    single = make_standing_wave(50, settle_time=0.0)
    pair = make_standing_wave_pair(50, 50, settle_time=0.0)
    level = pair.interface_level
    # -0.25 is a row centre at lambda/dx = 50: the level moves to the nearest line between rows
    _, dy, _ = lattice_spacing(50)
    assert abs(level + 0.25) == pytest.approx(dy / 2)
    assert pair.upper.interface_levels == {"lower": level} and pair.lower.interface_levels == {"upper": level}
    upper, lower = pair.upper.model, pair.lower.model
    up, low = upper.particles, lower.particles
    assert np.all(up.y[_fluid(upper)] > level) and np.all(low.y[_fluid(lower)] < level)
    assert np.all(up.y[up.kind == ParticleKind.GHOST] < level)
    assert np.all(low.y[low.kind == ParticleKind.GHOST] > level)
    whole = single.model.particles
    split = np.concatenate([up.y[_fluid(upper)], low.y[_fluid(lower)]])
    np.testing.assert_array_equal(np.sort(split), np.sort(whole.y[_fluid(single.model)]))
    assert pair.kinetic_energy() == pytest.approx(fluid_kinetic_energy(single.model), rel=1e-13)
    assert upper.params.free_surface and not lower.params.free_surface
    assert pair.coupled.names == ("upper", "lower") and pair.coupled.last_substeps == 0


@pytest.mark.parametrize("upper_n, lower_n, names", [(20, 40, ("upper", "lower")),
                                                      (40, 20, ("lower", "upper"))])
def test_the_finer_domain_is_the_sub_cycled_one(upper_n, lower_n, names):
    pair = make_standing_wave_pair(upper_n, lower_n, settle_time=0.0)
    coupled = pair.coupled
    assert coupled.names == names
    dt = coupled.stable_dt()
    expected = math.ceil(dt / coupled.fine.stable_dt())
    coupled.step(dt)
    # half the spacing, about half the step (the surface domain's larger speed decides the rest)
    assert coupled.last_substeps == expected and expected in (2, 3)
    assert coupled.fine.step_count == expected


@pytest.mark.parametrize("kwargs, match", [
    ({"lambda_over_dx": 4}, "lambda_over_dx"),
    ({"lambda_over_dx": 25, "y_range": (0.0, -0.2)}, "y_range"),
    ({"lambda_over_dx": 25, "y_range": (-0.25, 0.0), "band_width": 0.01}, "band_width"),
    ({"lambda_over_dx": 25, "hydrostatic": "cubic"}, "hydrostatic"),
    ({"lambda_over_dx": 25, "settle_time": -1.0}, "settle_time"),
    ({"lambda_over_dx": 25, "amplitude": -0.01}, "amplitude"),
])
def test_bad_input_raises_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_standing_wave(**kwargs)
