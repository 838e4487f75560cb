"""Interface bands on an SPH model: set-up, external values, crossings, seeding, filling."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.solutions.analytic import LinearField
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary, BoundarySet
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

DX = 0.05
SPEED = 1.0


def _strip_model(u_flow: float = SPEED) -> SPHModel:
    """A lattice over x in [-0.5, 1.5), periodic in y over [0, 1), moving at u_flow."""
    xs = -0.5 + (np.arange(int(2.0 / DX)) + 0.5) * DX
    ys = (np.arange(int(1.0 / DX)) + 0.5) * DX
    x, y = np.meshgrid(xs, ys)
    x, y = x.ravel(), y.ravel()
    params = SPHParameters(dx=DX, c0=10 * SPEED, velocity_scale=SPEED, nu=0.0,
                           box=Box(None, None, 0.0, 1.0, periodic_y=True))
    particles = Particles.from_arrays(x=x, y=y, u=np.full(x.size, u_flow), v=np.zeros(x.size),
                                      rho=np.ones(x.size), p=np.zeros(x.size),
                                      m=np.full(x.size, DX * DX), kind=int(ParticleKind.FLUID))
    return SPHModel(particles, params)


def _inflow_outflow(model: SPHModel, source, manage: bool) -> InterfaceBands:
    band = 5 * DX
    inflow = Interface(Boundary([(0.0, 0.0), (0.0, 1.0)]), source, band, manage_filling=manage,
                       name="inflow")
    outflow = Interface(Boundary([(1.0, 1.0), (1.0, 0.0)]), source, band, manage_filling=manage,
                        name="outflow")
    return InterfaceBands(model, [inflow, outflow])


def _uniform_flow():
    return LinearField(u0=SPEED)


def test_the_bands_wrap_where_the_model_does():
    line = [Boundary([(0.0, 0.5), (1.0, 0.5)])]
    assert BoundarySet(line, Box()).box is None
    assert BoundarySet(line, Box(0.0, 2.0, -1.0, 0.0, periodic_x=True)).periods == (2.0, 0.0)
    both = Box(0.0, 1.0, 0.0, 3.0, periodic_x=True, periodic_y=True)
    assert BoundarySet(line, both).periods == (1.0, 3.0)
    model = _strip_model()
    bands = _inflow_outflow(model, _uniform_flow(), manage=False)
    assert bands.boundary_set.box is model.params.box
    assert bands.boundary_set.periods == (0.0, 1.0)


def test_set_up_classifies_the_lattice_and_counts_the_bands():
    model = _strip_model()
    bands = _inflow_outflow(model, _uniform_flow(), manage=True)
    pa = model.particles
    # 5 columns of ghosts per band, 4 columns (R = 4 dx) frozen, the rest deleted
    assert list(bands.ghost_counts(model)) == [5 * 20, 5 * 20]
    assert np.count_nonzero(pa.kind == ParticleKind.FROZEN) == 2 * 4 * 20
    assert np.count_nonzero(pa.kind == ParticleKind.FLUID) == 20 * 20
    fluid = pa.kind == ParticleKind.FLUID
    assert np.all((pa.x[fluid] > 0) & (pa.x[fluid] < 1))
    assert [len(points[0]) for points in bands.seed_points] == [100, 100]


def test_a_linear_external_field_is_reproduced_exactly_on_the_ghosts():
    source = LinearField(p0=0.3, grad_p=(0.2, -0.1), u0=1.0, grad_u=(0.1, 0.05),
                         v0=-0.2, grad_v=(-0.05, -0.1))
    model = _strip_model()
    bands = _inflow_outflow(model, source, manage=True)
    bands.prepare_stage(model, 0.37)
    pa = model.particles
    ghost = pa.kind == ParticleKind.GHOST
    expected = source.sample(pa.x[ghost], pa.y[ghost], 0.37)
    np.testing.assert_array_equal(pa.p[ghost], expected.p)
    np.testing.assert_array_equal(pa.u[ghost], expected.u)
    np.testing.assert_array_equal(pa.v[ghost], expected.v)
    np.testing.assert_allclose(pa.rho[ghost], 1.0 + expected.p / model.params.c0 ** 2, rtol=1e-15)


def test_crossings_conserve_particle_count_and_mass():
    model = _strip_model()
    bands = _inflow_outflow(model, _uniform_flow(), manage=False)
    pa = model.particles
    n0, mass0 = pa.n, pa.m.sum()
    dt = model.stable_dt()
    for _ in range(40):
        model.step(dt)
    pa = model.particles
    summary = bands.summary()
    assert summary[0]["to_fluid"] > 0 and summary[1]["to_ghost"] > 0
    assert pa.n == n0
    assert pa.m.sum() == pytest.approx(mass0, rel=1e-14)
    # a uniform flow between two analytic bands stays uniform
    fluid = pa.kind == ParticleKind.FLUID
    assert np.max(np.abs(pa.u[fluid] - SPEED)) < 1e-3 * SPEED


def test_a_restart_carries_the_band_bookkeeping_on():
    model = _strip_model()
    bands = _inflow_outflow(model, _uniform_flow(), manage=True)
    dt = model.stable_dt()
    for _ in range(30):
        model.step(dt)
    saved = {key: value.copy() for key, value in model.state_arrays().items()}
    time, steps = model.time, model.step_count
    for _ in range(30):
        model.step(dt)
    restarted = _strip_model()
    again = _inflow_outflow(restarted, _uniform_flow(), manage=True)
    restarted.load_state(saved, time, steps)
    for _ in range(30):
        restarted.step(dt)
    summary = bands.summary()
    assert summary[0]["seeded"] > 0 and summary[1]["removed"] > 0
    assert again.summary() == summary
    np.testing.assert_array_equal(restarted.particles.x, model.particles.x)
    # bands of another set-up (other N0) refuse the saved bookkeeping
    other = _strip_model()
    InterfaceBands(other, [Interface(Boundary([(0.0, 0.0), (0.0, 1.0)]), _uniform_flow(), 6 * DX)])
    with pytest.raises(ValueError, match="not the same interfaces"):
        other.load_state(saved, time, steps)


def test_filling_is_restored_after_every_corrective_step():
    model = _strip_model()
    bands = _inflow_outflow(model, _uniform_flow(), manage=True)
    dt = model.stable_dt()
    for _ in range(60):
        model.step(dt)
    for k, record in enumerate(bands.records):
        lack = (record.initial_count - np.array(record.counts_after)) / record.initial_count
        assert lack.max() <= bands.interfaces[k].fill_threshold, k
    summary = bands.summary()
    assert summary[0]["seeded"] > 0 and summary[1]["removed"] > 0
    assert summary[0]["corrections"] > 0


def test_seeding_refills_exactly_the_emptied_lattice_points():
    model = _strip_model(u_flow=0.0)
    bands = _inflow_outflow(model, LinearField(), manage=True)
    pa = model.particles
    # holes four rows apart in one column: each hole's kernel sum is lower than that of
    # any occupied point (two holes closer than that can make an occupied point emptier)
    column = np.isclose(pa.x, -2.5 * DX)
    rows = np.isclose(np.mod(pa.y / DX - 0.5, 4.0), 0.0)
    holes = np.flatnonzero((pa.kind == ParticleKind.GHOST) & (pa.owner == 0) & column & rows)
    assert holes.size == 5
    hole_xy = set(zip(np.round(pa.x[holes] / DX, 6), np.round(pa.y[holes] / DX, 6)))
    mask = np.zeros(pa.n, bool)
    mask[holes] = True
    pa.remove(mask)
    n_before = pa.n
    bands._seed(model, 0, len(holes))
    pa = model.particles
    new = np.arange(n_before, pa.n)
    new_xy = set(zip(np.round(pa.x[new] / DX, 6), np.round(pa.y[new] / DX, 6)))
    assert new_xy == hole_xy


@pytest.mark.parametrize("width", [0.1, 3.9 * DX])
def test_a_band_thinner_than_the_kernel_radius_is_refused(width):
    model = _strip_model()
    interface = Interface(Boundary([(0.0, 0.0), (0.0, 1.0)]), _uniform_flow(), width)
    with pytest.raises(ValueError, match="kernel_radius"):
        InterfaceBands(model, [interface])


def test_bad_interface_settings_are_refused():
    boundary = Boundary([(0.0, 0.0), (0.0, 1.0)])
    with pytest.raises(ValueError, match="fill_threshold"):
        Interface(boundary, _uniform_flow(), 0.3, fill_threshold=0.0)
    with pytest.raises(ValueError, match="source"):
        Interface(boundary, object(), 0.3)
    with pytest.raises(ValueError, match="band_width"):
        Interface(boundary, _uniform_flow(), -1.0)
