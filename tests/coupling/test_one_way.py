"""An SPH strip whose ghosts read an FV layout one way."""
from __future__ import annotations

import math

import numpy as np
import pytest

from band_strip import band_strip

from hybrid.coupling.one_way import feed_bands_one_way, step_one_way
from hybrid.coupling.pressure import weakly_compressible_pressure
from hybrid.fv.block import FVBlock
from hybrid.fv.layout import FVLayout
from hybrid.solutions.analytic import LinearField
from hybrid.sph.particles import ParticleKind

DX = 0.05
SPEED = 0.5


def _strip():
    """The band strip (:func:`band_strip`), its bands' own source a constant field the
    one-way feed must replace."""
    return band_strip(DX, SPEED, SPEED, 0.01, LinearField(p0=9.0, u0=-1.0))


def _fv() -> FVLayout:
    """A y-periodic FV channel over the strip with a field varying in x and y."""
    block = FVBlock("channel", (-0.6, 0.0), (2.2, 1.0), (44, 20),
                    {"left": "outflow", "right": "outflow", "bottom": "periodic", "top": "periodic"})
    layout = FVLayout([block], nu=0.01)
    layout.set_initial(velocity=lambda x, y: (SPEED + 0.1 * np.sin(2 * math.pi * y) + 0 * x, 0.05 + 0 * x),
                       pressure=lambda x, y: 2.0 + 0.3 * x + 0.1 * np.cos(2 * math.pi * y), project=False)
    return layout


@pytest.mark.parametrize("interfaces", [None, [1]])
def test_the_fed_ghosts_carry_the_fv_field_relative_to_its_band_mean(interfaces):
    model, bands = _strip()
    fv = _fv()
    feed_bands_one_way(model, bands, fv, interfaces)
    pa = model.particles
    ghost = pa.kind == ParticleKind.GHOST
    fed = ghost & (pa.x > 1.0) if interfaces else ghost
    seeds_x = np.concatenate([s[0] for s in bands.seed_points])
    seeds_y = np.concatenate([s[1] for s in bands.seed_points])
    level = np.mean(fv.sample(seeds_x, seeds_y, 0.0, order=2).p)
    exact = fv.sample(pa.x[fed], pa.y[fed], 0.0, order=2)
    np.testing.assert_allclose(pa.u[fed], exact.u, rtol=0, atol=1e-14)
    np.testing.assert_allclose(pa.v[fed], exact.v, rtol=0, atol=1e-14)
    expected_p = weakly_compressible_pressure(exact.p - level, model.params.rho0, model.params.c0)
    np.testing.assert_allclose(pa.p[fed], expected_p, rtol=0, atol=1e-12)
    if interfaces:
        # the level is the two bands' mean, not the fed band's: the pressure drop survives
        assert abs(level - np.mean(exact.p)) > 0.1
        np.testing.assert_array_equal(pa.u[ghost & (pa.x < 0.0)], -1.0)


@pytest.mark.parametrize("fields", ["velocity", "pressure"])
def test_a_band_may_take_only_the_velocity_or_only_the_pressure(fields):
    model, bands = _strip()
    fv = _fv()
    feed_bands_one_way(model, bands, fv, [0, 1], fields=[fields, "all"])
    pa = model.particles
    left, right = (pa.kind == ParticleKind.GHOST) & (pa.x < 0.0), (pa.kind == ParticleKind.GHOST) & (pa.x > 1.0)
    sample = fv.sample(pa.x[left], pa.y[left], 0.0, order=2)
    seeds = [np.concatenate([s[i] for s in bands.seed_points]) for i in (0, 1)]
    level = np.mean(fv.sample(seeds[0], seeds[1], 0.0, order=2).p)
    if fields == "velocity":
        np.testing.assert_allclose(pa.u[left], sample.u, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(pa.p[left], 9.0)  # the band's own source
    else:
        np.testing.assert_array_equal(pa.u[left], -1.0)
        expected = weakly_compressible_pressure(sample.p - level, model.params.rho0, model.params.c0)
        np.testing.assert_allclose(pa.p[left], expected, rtol=0, atol=1e-12)
    # the other band takes everything from the FV
    np.testing.assert_allclose(pa.u[right], fv.sample(pa.x[right], pa.y[right], 0.0, order=2).u, rtol=0, atol=1e-14)


def test_a_one_way_step_brings_the_sph_to_the_fv_time():
    model, bands = _strip()
    fv = _fv()
    view = feed_bands_one_way(model, bands, fv)
    dt = 0.02
    steps = step_one_way(model, fv, view, dt)
    assert steps == math.ceil(dt / model.stable_dt() * (1 - 1e-12))
    assert model.time == pytest.approx(fv.time, abs=1e-15) and fv.time == pytest.approx(dt)
    pa = model.particles
    ghost = pa.kind == ParticleKind.GHOST
    # the ghosts at the end read the FV field of the step's end (it changed from the uniform
    # 0.05 by some 1e-4; the ghosts moved by a last sub-step since, 1e-11 in v)
    sample = fv.sample(pa.x[ghost], pa.y[ghost], fv.time, order=2)
    assert np.max(np.abs(sample.v - 0.05)) > 1e-4
    np.testing.assert_allclose(pa.v[ghost], sample.v, rtol=0, atol=1e-9)


def test_bad_input_is_refused():
    model, bands = _strip()
    fv = _fv()
    with pytest.raises(ValueError, match="interfaces"):
        feed_bands_one_way(model, bands, fv, [2])
    with pytest.raises(ValueError, match="interfaces"):
        feed_bands_one_way(model, bands, fv, [])
    with pytest.raises(ValueError, match="fields"):
        feed_bands_one_way(model, bands, fv, [0], fields="density")
    with pytest.raises(ValueError, match="fields"):
        feed_bands_one_way(model, bands, fv, [0, 1], fields=["all"])
    view = feed_bands_one_way(model, bands, fv)
    with pytest.raises(ValueError, match="dt"):
        step_one_way(model, fv, view, 0.0)
    model.time = 0.5
    with pytest.raises(ValueError, match="same time"):
        step_one_way(model, fv, view, 0.01)
