"""SPHModel: conservation, boundary hooks, particle kinds, restart, bad input."""

import numpy as np
import pytest

from hybrid.protocol import Model, ParticleOutput
from hybrid.sph.model import CFL_MAX_STABLE, SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def _random_periodic_model(n_side=16, shifting=False, **overrides):
    rng = np.random.default_rng(0)
    dx = 1.0 / n_side
    i, j = np.meshgrid(np.arange(n_side), np.arange(n_side))
    x = (i.ravel() + 0.5) * dx + 0.2 * dx * rng.uniform(-1, 1, n_side ** 2)
    y = (j.ravel() + 0.5) * dx + 0.2 * dx * rng.uniform(-1, 1, n_side ** 2)
    u = rng.normal(0, 0.3, x.size)
    v = rng.normal(0, 0.3, x.size)
    rho = 1 + rng.normal(0, 0.005, x.size)
    m = rho * dx * dx * rng.uniform(0.9, 1.1, x.size)
    particles = Particles.from_arrays(x=x, y=y, u=u, v=v, rho=rho, m=m)
    params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, nu=0.01, shifting=shifting,
                           box=Box(0, 1, 0, 1, periodic_x=True, periodic_y=True), **overrides)
    return SPHModel(particles, params)


def test_model_follows_the_protocol():
    model = _random_periodic_model()
    assert isinstance(model, Model)
    out = model.output_fields()["sph"]
    assert isinstance(out, ParticleOutput) and out.fields["u"].shape == (model.particles.n,)


def test_momentum_and_mass_conserved_to_round_off_in_periodic_box():
    model = _random_periodic_model()
    before = model.diagnostics()
    masses = np.sort(model.particles.m)
    for _ in range(20):
        model.step(model.stable_dt())
    after = model.diagnostics()
    momentum_scale = before["mass"] * 0.3
    assert abs(after["momentum_x"] - before["momentum_x"]) < 1e-13 * momentum_scale
    assert abs(after["momentum_y"] - before["momentum_y"]) < 1e-13 * momentum_scale
    # particle masses are untouched (the storage is only reordered)
    np.testing.assert_array_equal(np.sort(model.particles.m), masses)
    # the flow did evolve (the check above is not vacuous)
    assert abs(after["kinetic_energy"] - before["kinetic_energy"]) > 1e-3 * before["kinetic_energy"]


class _Recorder:
    """A boundary that drives its ghosts with a uniform velocity and records the calls."""

    def __init__(self, velocity):
        self.velocity = velocity
        self.stage_times = []
        self.end_steps = 0

    def prepare_stage(self, model, t):
        self.stage_times.append(t)
        pa = model.particles
        ghosts = pa.kind == ParticleKind.GHOST
        pa.u[ghosts] = self.velocity[0]
        pa.v[ghosts] = self.velocity[1]
        pa.p[ghosts] = 0.0
        pa.rho[ghosts] = model.params.rho0

    def end_step(self, model):
        self.end_steps += 1


def test_hooks_run_every_stage_and_ghosts_move_with_their_velocity():
    model = _random_periodic_model(n_side=20)
    pa = model.particles
    pa.kind[:40] = ParticleKind.GHOST
    pa.kind[40:60] = ParticleKind.FROZEN
    frozen_x = pa.x[40:60].copy()
    ghost_x = pa.x[:40].copy()
    ghost_y = pa.y[:40].copy()
    ghost_ids = np.arange(40)
    pa.owner[:40] = ghost_ids  # follow the ghosts through the storage reordering
    recorder = _Recorder((0.3, -0.2))
    model.add_boundary(recorder)
    dt = model.stable_dt()
    recorder.stage_times.clear()
    model.step(dt)
    assert recorder.stage_times == pytest.approx([0.0, dt / 2, dt / 2, dt])
    assert recorder.end_steps == 1
    pa = model.particles
    ghosts = np.flatnonzero(pa.kind == ParticleKind.GHOST)
    ids = pa.owner[ghosts]
    expected_x = (ghost_x[ids] + 0.3 * dt) % 1.0
    expected_y = (ghost_y[ids] - 0.2 * dt) % 1.0
    np.testing.assert_allclose(pa.x[ghosts], expected_x, atol=1e-14)
    np.testing.assert_allclose(pa.y[ghosts], expected_y, atol=1e-14)
    # frozen particles neither move nor count
    np.testing.assert_array_equal(np.sort(pa.x[pa.kind == ParticleKind.FROZEN]), np.sort(frozen_x))


def test_state_round_trip_is_bit_for_bit():
    model = _random_periodic_model(shifting=True)
    for _ in range(3):
        model.step(model.stable_dt())
    arrays = model.state_arrays()
    time, count = model.time, model.step_count
    copy = _random_periodic_model(shifting=True)
    copy.load_state(arrays, time, count)
    for _ in range(3):
        dt = model.stable_dt()
        assert copy.stable_dt() == dt
        model.step(dt)
        copy.step(dt)
    for name, values in model.state_arrays().items():
        np.testing.assert_array_equal(copy.state_arrays()[name], values, err_msg=name)


def test_parameters_are_json_serialisable():
    import json

    model = _random_periodic_model()
    text = json.dumps(model.parameters())
    assert "wendland_c2" in text


BASE = dict(dx=0.01, c0=10.0, velocity_scale=1.0, nu=0.01,
            box=Box(0, 1, 0, 1, periodic_x=True, periodic_y=True))


@pytest.mark.parametrize("change, name", [
    (dict(dx=0.0), "dx"),
    (dict(dx=-1.0), "dx"),
    (dict(h_over_dx=5.0), "h_over_dx"),
    (dict(h_over_dx=1.0), "h_over_dx"),
    (dict(c0=9.9), "c0"),
    (dict(cfl=CFL_MAX_STABLE * 1.01), "cfl"),
    (dict(fixed_dt=1.0), "fixed_dt"),
    (dict(kernel="cubic"), "kernel"),
    (dict(nu=-1.0), "nu"),
    (dict(velocity_scale=0.0), "velocity_scale"),
])
def test_bad_parameters_raise_naming_the_parameter(change, name):
    with pytest.raises(ValueError, match=name):
        SPHParameters(**{**BASE, **change})


def test_fixed_dt_at_the_limit_is_accepted_and_step_checks_dt():
    limit = SPHParameters(**BASE).dt_limit(1.0, 0.0, CFL_MAX_STABLE)
    SPHParameters(**{**BASE, "fixed_dt": limit})
    model = _random_periodic_model()
    with pytest.raises(ValueError, match="dt"):
        model.step(10.0)
    with pytest.raises(ValueError, match="dt"):
        model.step(-1e-3)


def test_bad_particles_raise_before_any_step():
    params = SPHParameters(**BASE)
    with pytest.raises(ValueError, match="FLUID"):
        SPHModel(Particles.from_arrays(x=[0.5], y=[0.5], rho=1.0, m=1e-4, kind=int(ParticleKind.WALL)), params)
    with pytest.raises(ValueError, match="rho"):
        SPHModel(Particles.from_arrays(x=[0.5], y=[0.5], rho=0.0, m=1e-4), params)
    with pytest.raises(ValueError, match="non-finite"):
        SPHModel(Particles.from_arrays(x=[np.nan], y=[0.5], rho=1.0, m=1e-4), params)


def test_particles_add_remove_permute_copy():
    pa = Particles(capacity=2)
    first = pa.add(x=[0.0, 1.0], y=[0.0, 1.0], rho=1.0)
    second = pa.add(x=np.arange(30.0), y=np.zeros(30), kind=int(ParticleKind.GHOST), owner=3)
    assert first.tolist() == [0, 1] and second[0] == 2 and pa.n == 32
    assert pa.capacity >= 32 and pa.owner[0] == -1 and pa.owner[5] == 3
    copy = pa.copy()
    pa.remove(pa.kind == ParticleKind.GHOST)
    assert pa.n == 2 and copy.n == 32
    copy.permute(np.arange(32)[::-1])
    assert copy.x[0] == 29.0 and copy.kind[-1] == ParticleKind.FLUID
    with pytest.raises(ValueError, match="unknown"):
        pa.add(x=[0.0], y=[0.0], speed=1.0)
