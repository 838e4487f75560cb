"""Stages a scene does not need are never entered (so they cost nothing), and those it
needs are: checked on the stage timers after a few steps of each kind of scene."""
import math

from hybrid.cases.poiseuille import make_poiseuille
from hybrid.cases.standing_wave import make_standing_wave
from hybrid.cases.taylor_green import make_taylor_green

INTERFACE_STAGES = {"interface_values", "interface_bookkeeping", "packing"}


def _stages(model, steps=3):
    for _ in range(steps):
        model.step(model.stable_dt())
    return set(model.timers.seconds)


def test_periodic_scene_without_walls_surface_or_interfaces_runs_none_of_them():
    stages = _stages(make_taylor_green(16, 100.0, period=2 * math.pi))
    assert {"neighbours", "rhs", "renormalisation", "shifting"} <= stages
    assert not stages & ({"walls", "boundaries", "free_surface"} | INTERFACE_STAGES)


def test_no_density_diffusion_and_no_shifting_skip_their_passes():
    stages = _stages(make_taylor_green(16, 100.0, period=2 * math.pi, shifting=False, delta=0.0))
    assert "rhs" in stages
    assert not stages & {"renormalisation", "shifting", "free_surface"}


def test_walls_without_interfaces_run_the_wall_stage_only():
    model, bands = make_poiseuille(12, interfaces=False)
    assert bands is None
    stages = _stages(model)
    assert "walls" in stages
    assert not stages & INTERFACE_STAGES


def test_periodic_flux_band_never_seeds_or_packs():
    # the two-domain standing wave's bands: periodic flux, manage_filling off
    domain = make_standing_wave(16, 1500.0, y_range=(-0.25, 0.0), settle_time=0.0)
    stages = _stages(domain.model, steps=5)
    assert {"interface_values", "interface_bookkeeping"} <= stages
    assert "packing" not in stages


def test_free_surface_detection_runs_only_with_a_free_surface_and_shifting():
    domain = make_standing_wave(16, 1500.0, settle_time=0.0, shifting=True)
    assert "free_surface" in _stages(domain.model)
    domain = make_standing_wave(16, 1500.0, settle_time=0.0, shifting=False)
    assert "free_surface" not in _stages(domain.model)
