"""The SPH-FV channel, whose flow crosses the interfaces: watch, step control, region split."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.cases.channel_sph_fv import make_channel_sph_fv
from hybrid.coupling.pressure import incompressible_pressure
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.simulation import InstabilityCheck, Simulation, SimulationUnstable
from hybrid.sph.particles import ParticleKind

DENSITY_WATCHES = ("sph.density_variation", "sph.ghost_pressure", "fv.pressure_as_density")


def _fluid_density_variation(model) -> float:
    pa = model.sph.particles
    fluid = pa.kind == ParticleKind.FLUID
    return float(np.max(np.abs(pa.rho[fluid] / model.sph.params.rho0 - 1.0)))


def test_the_old_defaults_are_stopped_by_the_density_watch_before_rho_reaches_1_1(tmp_path):
    """The old defaults (extrapolated scheme, first-order fringe fit, bilinear ghosts, the
    SPH's pressure level) at 20 per width blow up (the density would pass 1.5 rho0 by
    t = 2); the watch stops it with where and when, and the
    last good state on disk, while the SPH density is still within 10 % of rho0."""
    model = make_channel_sph_fv(20, time_coupling="extrapolated", mls_order=1, coupling_iterations=1,
                                ghost_order=1, pressure_level="sph")
    sim = Simulation(model, stop_time=2.0)
    seen: list[float] = []
    sim.add_callback(lambda s: seen.append(_fluid_density_variation(model)), name="probe",
                     priority=-200)
    sim.add_callback(InstabilityCheck(tmp_path / "last_good.h5"), name="check")
    with pytest.raises(SimulationUnstable) as caught:
        sim.run()
    error = caught.value
    assert error.array in DENSITY_WATCHES, str(error)
    assert error.position is not None and error.location
    assert (tmp_path / "last_good.h5").is_file() and error.last_good_path
    assert max(seen) < 0.1, max(seen)
    assert error.time < 2.0


def test_the_step_never_runs_past_the_fv_extrapolation_window():
    model = make_channel_sph_fv(16, time_coupling="extrapolated", coupling_iterations=1)
    model.step(model.stable_dt())
    short = 0.2 * model.stable_dt()
    model.step(short)  # a step landing on an output time
    horizon = model.fv.extrapolation_horizon() - model.time
    assert horizon == pytest.approx(1.5 * short)
    assert model.stable_dt() <= horizon * (1 + 1e-9)
    with pytest.raises(ValueError, match="extrapolated"):
        model.step(2.0 * horizon)


def test_the_diagnostics_split_the_solvers_by_region():
    """At the start the flow is the exact profile u = 4 y (1 - y) on both sides: the SPH
    holds the kinetic energy of its third of the channel, 8/30, the FV the rest, 16/30, once
    the fringe fit is of second order (exact on the parabola). A first-order fit reads the
    parabola low, and the FV's projection makes its whole flow rate follow the fringe's."""
    energy = {}
    for order in (1, 2):
        d = make_channel_sph_fv(20, mls_order=order).diagnostics()
        energy[order] = (d["kinetic_energy_sph"], d["kinetic_energy_fv"])
    assert energy[2][0] == pytest.approx(8.0 / 30.0, rel=1e-3)
    assert energy[2][1] == pytest.approx(16.0 / 30.0, rel=1e-3)
    assert energy[1][1] < 0.99 * 16.0 / 30.0


def test_a_split_level_or_a_region_is_needed_and_bad_orders_refused():
    model = make_channel_sph_fv(16)
    with pytest.raises(ValueError, match="split_level"):
        CoupledSPHFV(model.sph, model.sph_bands, model.fv, "fv", lambda x, y: x > 1.25)
    with pytest.raises(ValueError, match="pressure_level='gauge'"):
        CoupledSPHFV(model.sph, model.sph_bands, model.fv, "fv", lambda x, y: x > 1.25, split_level=0.5,
                     pressure_level="gauge")
    with pytest.raises(ValueError, match="mls_order=3"):
        make_channel_sph_fv(16, mls_order=3)
    with pytest.raises(ValueError, match="relative_pressure=True needs pressure_level='fv'"):
        make_channel_sph_fv(16, pressure_level="sph", relative_pressure=True)


def test_the_ghosts_see_the_fv_pressure_less_its_band_mean_where_an_outflow_sets_the_level():
    """Where the FV's level is set by an outflow, far from the SPH, the ghosts see the FV
    pressure less its mean over the bands' lattice points, so the SPH holds no compression
    for it (the default there); the periodic channel's FV level is its gauge and the ghosts
    see it as it is unless asked."""
    from hybrid.cases.cylinder_channel import make_cylinder_channel

    assert make_cylinder_channel(10).model.relative_pressure
    relative, absolute = make_channel_sph_fv(16, relative_pressure=True), make_channel_sph_fv(16)
    assert relative.relative_pressure and not absolute.relative_pressure
    for model in (relative, absolute):
        model.fv.load_state({k: v + 0.3 if k.endswith(".p") else v for k, v in model.fv.state_arrays().items()},
                            model.fv.time, model.fv.step_count)
        if model.pressure_reference is not None:
            model.pressure_reference.invalidate()  # the FV field changed at the same time
        model.sph_bands.set_external_values(model.sph, model.time)
    reference = relative.pressure_reference
    level = reference.level(relative.time)
    assert level == pytest.approx(0.3, abs=0.05)
    seeds = np.concatenate([s[0] for s in relative.sph_bands.seed_points]), \
        np.concatenate([s[1] for s in relative.sph_bands.seed_points])
    assert float(np.mean(reference.sample(*seeds, relative.time).p)) == pytest.approx(0.0, abs=1e-12)
    ghosts = relative.sph.particles.kind == ParticleKind.GHOST
    rho0, c0 = relative.sph.params.rho0, relative.sph.params.c0
    # the same FV pressure, less the level, through the state equation's map
    np.testing.assert_allclose(incompressible_pressure(relative.sph.particles.p[ghosts], rho0, c0) + level,
                               incompressible_pressure(absolute.sph.particles.p[ghosts], rho0, c0),
                               rtol=0, atol=1e-12)


def test_the_flow_through_default_holds_the_profile_and_the_pressure():
    """On its defaults (bands that seed and remove ghosts: the iterated step-pressure
    exchange, second-order fringe fit) the channel at 16 per width holds the Poiseuille
    profile to t = 1 on both sides (the old defaults are stopped, above), and its
    FV pressure jump between the interfaces stays at the level of the flow's own."""
    model = make_channel_sph_fv(16)
    assert (model.time_coupling, model.mls_order, model.iterations) == ("step-pressure", 2, 10)
    sim = Simulation(model, stop_time=1.0)
    sim.add_callback(InstabilityCheck(), name="check")
    sim.run()
    pa = model.sph.particles
    fluid = pa.kind == ParticleKind.FLUID
    exact = model.exact.steady_velocity(pa.y[fluid])
    assert np.sqrt(np.sum((pa.u[fluid] - exact) ** 2) / np.sum(exact ** 2)) < 0.01
    y = (np.arange(64) + 0.5) / 64
    fv = model.fv.sample(np.full(64, 0.5), y, model.time)
    assert np.max(np.abs(fv.u - 4 * y * (1 - y))) < 0.01
    assert model.watch()["fv.pressure_as_density"].value < 0.002
    assert 1.0 < model.iterations_total / model.step_count < 5.0


def test_the_iterated_exchange_restarts_bit_for_bit():
    """The iterated exchange's relaxation factor carries over from step to step; a run
    continued from the state arrays takes the steps the uninterrupted run takes."""
    straight = make_channel_sph_fv(12, coupling_tolerance=1e-5)
    for _ in range(6):
        straight.step(0.01)
    first = make_channel_sph_fv(12, coupling_tolerance=1e-5)
    for _ in range(3):
        first.step(0.01)
    saved = {k: np.array(v, copy=True) for k, v in first.state_arrays().items()}
    resumed = make_channel_sph_fv(12, coupling_tolerance=1e-5)
    resumed.load_state(saved, first.time, first.step_count)
    for _ in range(3):
        resumed.step(0.01)
    assert straight.relaxation != 0.5  # Aitken has moved it from its start
    assert resumed.relaxation == straight.relaxation
    for key, value in straight.state_arrays().items():
        np.testing.assert_array_equal(resumed.state_arrays()[key], value, err_msg=key)


def _channel_with(h_over_dx: float, overlap: float, c0: float | None = None):
    """The coupled channel at 12 per width with the SPH's kernel radius, the FV's overlap and
    (if given) the SPH's sound speed."""
    import dataclasses

    from hybrid.cases.channel_sph_fv import channel_scene
    from hybrid.setup.scene import FV, SPH

    scene = channel_scene(12)
    sph_changes = {"h_over_dx": h_over_dx, **({} if c0 is None else {"c0": c0})}
    regions = [dataclasses.replace(r, **sph_changes) if isinstance(r, SPH) else
               dataclasses.replace(r, overlap=overlap) if isinstance(r, FV) else r for r in scene.regions]
    return dataclasses.replace(scene, regions=regions).build().model


def test_a_flow_loads_under_a_narrower_kernel_on_the_models_own_layers_and_bookkeeping():
    """load_flow takes another run's fluid particles and cells as they are and keeps the
    model's own walls, ghosts and frozen layer (fewer under a narrower kernel) and its own
    band records and exchange history; the fluid's mass then holds over the next steps; an FV
    with other cells (another overlap) is refused."""
    source = _channel_with(2.0, 0.4)
    for _ in range(3):
        source.step(0.01)
    saved = {k: np.array(v, copy=True) for k, v in source.state_arrays().items()}
    narrow = _channel_with(1.5, 0.4)
    fresh = {k: np.array(v, copy=True) for k, v in narrow.state_arrays().items()}
    narrow.load_flow(saved, source.time)
    assert narrow.time == source.time and narrow.sph.time == source.sph.time
    assert narrow.step_count == narrow.iterations_total == 0 < source.step_count
    pa, fluid = narrow.sph.particles, saved["sph.kind"] == ParticleKind.FLUID
    for name in ("x", "y", "u", "v", "p", "m"):
        np.testing.assert_array_equal(getattr(pa, name)[pa.kind == ParticleKind.FLUID], saved[f"sph.{name}"][fluid],
                                      err_msg=name)
        np.testing.assert_array_equal(getattr(pa, name)[pa.kind != ParticleKind.FLUID],
                                      fresh[f"sph.{name}"][fresh["sph.kind"] != ParticleKind.FLUID], err_msg=name)
    # the density from the pressure under the same sound speed: the state's, to round-off
    np.testing.assert_allclose(pa.rho[pa.kind == ParticleKind.FLUID], saved["sph.rho"][fluid], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(pa.rho[pa.kind != ParticleKind.FLUID],
                                  fresh["sph.rho"][fresh["sph.kind"] != ParticleKind.FLUID])
    assert np.sum(pa.kind == ParticleKind.WALL) < np.sum(saved["sph.kind"] == ParticleKind.WALL)
    for key in (k for k in saved if k.startswith("fv.")):
        np.testing.assert_array_equal(narrow.state_arrays()[key], saved[key], err_msg=key)
    for key in (k for k in fresh if k.startswith("sph.boundary")):
        np.testing.assert_array_equal(narrow.state_arrays()[key], fresh[key], err_msg=key)
    # the particles crossing the interfaces move the fluid's mass by a few particles from step
    # to step; the source's walls and frozen layer kept under the narrower kernel drain it, by
    # eleven particles over the last ten of these steps
    particle, mass = float(pa.m[0]), np.sum(pa.m[pa.kind == ParticleKind.FLUID])
    masses = []
    for _ in range(30):
        narrow.step(0.01)
        pa = narrow.sph.particles
        masses.append(np.sum(pa.m[pa.kind == ParticleKind.FLUID]))
    assert abs(np.mean(masses[-10:]) - mass) < 1.5 * particle
    assert np.isfinite(pa.u).all()
    with pytest.raises(ValueError, match="FV's cells differ"):
        _channel_with(1.5, 0.25).load_flow(saved, source.time)


def test_a_flow_loads_under_another_sound_speed_with_its_pressure():
    """Under twice the flow's sound speed load_flow keeps the fluid's pressure and a quarter of
    its density departure (p = c0^2 (rho - rho0)); the flow's density, kept, would carry four
    times the flow's pressure."""
    source = _channel_with(2.0, 0.4)
    for _ in range(3):
        source.step(0.01)
    saved = {k: np.array(v, copy=True) for k, v in source.state_arrays().items()}
    c0, rho0 = source.sph.params.c0, source.sph.params.rho0
    faster = _channel_with(2.0, 0.4, c0=2.0 * c0)
    assert faster.sph.params.c0 == 2.0 * c0
    faster.load_flow(saved, source.time)
    pa, theirs = faster.sph.particles, saved["sph.kind"] == ParticleKind.FLUID
    fluid = pa.kind == ParticleKind.FLUID
    departure = saved["sph.rho"][theirs] - rho0
    assert np.max(np.abs(departure)) > 1e-6  # a flow with pressure in it
    np.testing.assert_array_equal(pa.p[fluid], saved["sph.p"][theirs])
    np.testing.assert_allclose(pa.rho[fluid] - rho0, 0.25 * departure, rtol=0, atol=1e-14)
    faster.step(0.01)
    assert np.isfinite(faster.sph.particles.p).all()


def test_the_iterated_exchange_steps_over_the_sounds_travel_to_the_fringe():
    """The FV step of the iterated exchange covers ACOUSTIC_STEP_FACTOR times the time sound
    takes from an SPH interface to the FV fringe's rim (see docs/decisions.md, "The iterated
    exchange's step covers the sound's travel to the fringe"); the explicit exchange keeps
    its CFL step."""
    from hybrid.coupling.sph_fv import ACOUSTIC_STEP_FACTOR
    from hybrid.fv.kinds import CELL_ACTIVE, CELL_EXTERNAL

    model = make_channel_sph_fv(12)
    record = next(iter(model.fv.output_fields().values()))
    status = record.fields["status"]
    row = status[status.shape[0] // 2]
    dx = float(record.x_centres[1] - record.x_centres[0])
    # the rim faces: between a computed cell and an external one along the middle row
    rims = [0.5 * (record.x_centres[i] + record.x_centres[i + 1]) for i in range(row.size - 1)
            if {int(row[i]), int(row[i + 1])} == {CELL_ACTIVE, CELL_EXTERNAL}]
    interfaces = [float(i.boundary.vertices[0][0]) for i in model.sph_bands.interfaces]
    farthest = max(min(abs(r - x) for x in interfaces) for r in rims)
    assert len(rims) == 2 and farthest > 2 * dx
    assert model.acoustic_delay == pytest.approx(farthest / model.sph.params.c0, rel=1e-9)

    model.fv.cfl = 0.1  # a CFL step well below the acoustic delay
    short = model.fv.stable_dt()
    least = min(ACOUSTIC_STEP_FACTOR * model.acoustic_delay, model.fv.stable_dt(cfl=1.0))
    assert short < 0.5 * least
    dt = model.stable_dt()
    # rounded down to whole SPH steps
    assert least - model.sph.stable_dt() <= dt <= least * (1 + 1e-9)
    model.step(dt)
    assert model.last_iterations >= 1 and np.isfinite(model.diagnostics()["max_speed"])

    explicit = make_channel_sph_fv(12, coupling_iterations=1)
    explicit.fv.cfl = 0.1
    assert explicit.stable_dt() <= explicit.fv.stable_dt() * (1 + 1e-9)


def test_a_step_short_of_the_sounds_travel_is_warned_once_with_the_faces_that_set_it(caplog):
    """The FV capped below the acoustic delay even at CFL 1: one warning, naming the faces
    whose speeds set the FV's step (where a short step comes from)."""
    model = make_channel_sph_fv(12)
    model.fv.max_dt = 0.2 * model.acoustic_delay
    with caplog.at_level("WARNING", logger="hybrid.coupling.sph_fv"):
        model.stable_dt()
        model.stable_dt()
    warned = [r.getMessage() for r in caplog.records if "sound's travel" in r.getMessage()]
    assert len(warned) == 1
    for block, comp, value, x, y in model.fv.fastest_faces():
        assert f"|{comp}| {value:.3g} at ({x:.3g}, {y:.3g}) in {block!r}" in warned[0]


def test_the_iterated_exchange_ends_after_one_pass_when_the_fv_answers_its_prediction():
    """The first pass's SPH ran against the FV field extrapolated to t^{n+1}; when the FV
    step answers that field within the tolerance the exchange has its fixed point and stops
    (a second pass would only check it). Loose, every step stops there; tight, none does."""
    loose = make_channel_sph_fv(12, coupling_tolerance=0.5)
    tight = make_channel_sph_fv(12, coupling_tolerance=1e-6)
    for _ in range(4):
        loose.step(loose.stable_dt())
        tight.step(tight.stable_dt())
        assert loose.last_iterations == 1
        assert tight.last_iterations > 1
    assert loose.iterations_total == 4
