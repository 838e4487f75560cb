"""SPH coupled with the FV solver: the time coupling's choices and what they do to the wave."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.cases.standing_wave_fv import make_standing_wave_fv
from hybrid.solutions.standing_wave import StandingWaveReference


def _reference_energy_below(reference: StandingWaveReference, level: float, t: float) -> float:
    x = (np.arange(200) + 0.5) / 200.0
    y = np.linspace(-reference.depth, level, 301)
    u, v = reference.velocity(*np.meshgrid(x, y), t)
    return 0.5 * reference.rho0 * float(np.trapezoid(np.mean(u * u + v * v, axis=1), y))


def test_unknown_time_coupling_is_refused_before_any_work():
    with pytest.raises(ValueError, match="time_coupling='implicit' must be one of"):
        make_standing_wave_fv(25, 500.0, time_coupling="implicit")


def test_ghosts_see_the_fv_velocity_ahead_and_its_pressure_held():
    model = make_standing_wave_fv(25, 500.0)
    for _ in range(3):
        model.step(model.stable_dt())
    band = model.sph_bands.interfaces[0].source
    x, y = np.array([0.1, 0.6]), np.array([-0.33, -0.36])
    ahead = model.fv.time + 0.5 * model.stable_dt()
    seen = band.source.sample(x, y, ahead)  # the FV view under the pressure mapping
    np.testing.assert_array_equal(seen.u, model.fv.sample(x, y, ahead).u)
    np.testing.assert_array_equal(seen.p, model.fv.sample(x, y, model.fv.time).p)


def test_the_fv_part_of_the_wave_keeps_its_energy():
    """At the first velocity maximum (t = 1, lambda/dx = 50) the FV water below the SPH
    interface holds the reference's kinetic energy to 2 %. The predictor-corrector
    scheme gives its ghosts almost none of the FV's wave pressure and loses 4 % there
    by then (and 10 % by t = 9)."""
    reference = StandingWaveReference(500.0)
    ratios = {}
    for scheme in ("extrapolated", "predictor-corrector"):
        model = make_standing_wave_fv(50, 500.0, time_coupling=scheme)
        while model.time < 1.0 - 1e-12:
            model.step(min(model.stable_dt(), 1.0 - model.time))
        expected = _reference_energy_below(reference, model.split_level, model.time)
        ratios[scheme] = model.diagnostics()["kinetic_energy_fv"] / expected
    assert abs(ratios["extrapolated"] - 1.0) < 0.02, ratios
    assert ratios["predictor-corrector"] < 0.97, ratios


def test_a_finer_fv_block_over_the_overlap_carries_the_wave():
    """fv_refinement = 2 at lambda/dx = 50: a block at twice the cells over the band, the
    overlap and the fringe; the ghosts and the fringe use it, and the FV water below the SPH
    interface holds the reference's kinetic energy at t = 1 as the one-block layout does."""
    reference = StandingWaveReference(500.0)
    model = make_standing_wave_fv(50, 500.0, fv_refinement=2)
    bulk, near = model.fv.blocks
    assert (near.nx, near.dy) == (2 * bulk.nx, 0.5 * bulk.dy)
    # the fine block holds the whole band and the fringe; the bulk ends inside it
    assert near.y0 < model.layout_levels["band_bottom"]
    assert near.y0 + near.size[1] == pytest.approx(model.layout_levels["fv_top"])
    assert near.y0 < bulk.y0 + bulk.size[1] < model.layout_levels["fringe_level"]
    while model.time < 1.0 - 1e-12:
        model.step(min(model.stable_dt(), 1.0 - model.time))
    expected = _reference_energy_below(reference, model.split_level, model.time)
    assert abs(model.diagnostics()["kinetic_energy_fv"] / expected - 1.0) < 0.02


def test_a_finer_fv_block_that_does_not_fit_is_refused_before_any_work():
    with pytest.raises(ValueError, match="FV region 'bulk': refinement=2: the fine block would start"):
        make_standing_wave_fv(25, 500.0, fv_refinement=2)
    with pytest.raises(ValueError, match=r"FV region 'bulk': refinement=5 must be an integer in \[1, 4\]"):
        make_standing_wave_fv(50, 500.0, fv_refinement=5)


def test_the_sph_kernel_choice_reaches_the_sph_domain_and_sizes_its_band():
    """The kernel named is the SPH domain's, and the default band is its radius plus twice
    the amplitude."""
    model = make_standing_wave_fv(50, 500.0, sph_kernel="wendland_c4", sph_h_over_dx=2.5)
    assert model.sph.params.kernel == "wendland_c4"
    band = model.layout_levels["sph_interface"] - model.layout_levels["band_bottom"]
    assert band == pytest.approx(model.sph.params.radius + 2.0 * 0.01)
