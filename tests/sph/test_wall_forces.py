"""Forces of the fluid on wall particles: the compiled pass against a plain reference, the
exact momentum balance, a hydrostatic tank and a force-driven Poiseuille channel."""
import math

import numpy as np
import pytest

from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles
from sph_reference import reference_wall_forces
from test_hydrostatic import hydrostatic_column
from test_rhs import _channel_cloud, _with


@pytest.mark.parametrize("case, tensile_control", [("monaghan", False), ("morris", False), ("morris", True)])
def test_wall_forces_equal_the_numpy_reference(case, tensile_control):
    particles, params = _with(_channel_cloud(), viscosity_form=case, tensile_control=tensile_control)
    expected = reference_wall_forces(particles.copy(), params)
    model = SPHModel(particles, params)
    force = model.wall_particle_forces()
    wall = model.particles.kind == ParticleKind.WALL
    assert np.abs(force[wall]).max() > 1e-3
    np.testing.assert_allclose(force, expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())
    assert np.all(force[~wall] == 0.0)
    total, viscous = model.wall_particle_force_parts()
    expected_viscous = reference_wall_forces(particles.copy(), params, viscous_only=True)
    assert np.abs(expected_viscous[wall]).max() > 1e-3 * np.abs(expected[wall]).max()
    np.testing.assert_allclose(viscous, expected_viscous, rtol=1e-10, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(total, force)


def test_wall_forces_take_the_gauge_pressure():
    # p_b moves the fluid (test_rhs) but not the walls' force: a uniform pressure exerts
    # none on a closed body, and the discrete remainder is the lattice's error times p_b
    particles, params = _with(_channel_cloud(), viscosity_form="morris")
    gauge = SPHModel(particles.copy(), params)
    raised = SPHModel(particles.copy(), _with((particles, params), background_pressure=4.0)[1])
    np.testing.assert_array_equal(raised.wall_particle_forces(), gauge.wall_particle_forces())
    assert np.abs(raised._work.du - gauge._work.du).max() > 1e-3


def _fluid_momentum_rate(model):
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    work = model._work
    return np.array([np.sum((pa.m * work.du[:pa.n])[fluid]), np.sum((pa.m * work.dv[:pa.n])[fluid])])


@pytest.mark.parametrize("changes", [{}, {"viscosity_form": "morris"},
                                     {"viscosity_normalisation": True, "bulk_viscosity": 0.1}])
def test_fluid_momentum_change_is_gravity_minus_the_wall_forces(changes):
    # the fluid-fluid pair terms cancel in the sum; what is left is the walls' share
    particles, params = _with(_channel_cloud(), **changes)
    model = SPHModel(particles, params)
    force = model.wall_particle_forces()  # evaluates the right-hand side too
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    gravity = np.asarray(params.gravity) * pa.m[fluid].sum()
    balance = _fluid_momentum_rate(model) - (gravity - force.sum(axis=0))
    scale = np.abs(pa.m[fluid, None] * np.stack([model._work.du[:pa.n], model._work.dv[:pa.n]],
                                                axis=1)[fluid]).sum()
    assert np.abs(balance).max() < 1e-13 * scale


def test_hydrostatic_tank_carries_the_weight_of_its_water():
    # total: the weight to the kernel's lattice moment error, resolution independent at
    # fixed h / dx (the state's own net acceleration, sum m dv = M g (1 - B_yy) inside);
    # split: the side walls' vertical share is an O(dx) layer effect and falls at first
    # order while the bottom takes the weight; horizontal: the side walls take
    # int p dy = rho0 c0^2 int expm1(g (H - y) / c0^2) dy of the weakly compressible state
    spacings, side_shares = [], []
    for n_depth in (10, 20, 40):
        model = hydrostatic_column(n_depth=n_depth)
        bodies = {"left": lambda x, y: x < 0, "right": lambda x, y: x > 0.5,
                  "bottom": lambda x, y: (y < 0) & (x > 0) & (x < 0.5)}
        forces = model.wall_forces(bodies)
        pa = model.particles
        fluid = pa.kind == ParticleKind.FLUID
        weight = float(pa.m[fluid].sum())  # g = 1
        total_y = sum(f[1] for f in forces.values())
        assert abs(-total_y / weight - 1.0) < 1e-3
        c0 = model.params.c0
        side_exact = c0 ** 2 * (c0 ** 2 * math.expm1(1.0 / c0 ** 2) - 1.0)
        assert forces["left"][0] == pytest.approx(-side_exact, rel=1e-3)
        assert forces["right"][0] == pytest.approx(side_exact, rel=1e-3)
        assert forces["left"][1] == pytest.approx(forces["right"][1], rel=1e-12)
        spacings.append(model.params.dx)
        side_shares.append(-(forces["left"][1] + forces["right"][1]) / weight)
    order = np.polyfit(np.log(spacings), np.log(side_shares), 1)[0]
    assert 0.9 < order < 1.1


def _poiseuille_channel(n_across, nu=0.5, um=1.0, layers=4, viscosity_form="monaghan"):
    """Fluid in a periodic channel [0, 12 dx] x [0, 1] between no-slip dummy walls, driven
    by g_x = 8 nu um, started from its exact profile u = 4 um y (1 - y)."""
    dx = 1.0 / n_across
    n_long = 12
    i = np.arange(n_long)
    j = np.arange(-layers, n_across + layers)
    x, y = (a.ravel() for a in np.meshgrid((i + 0.5) * dx, (j + 0.5) * dx))
    fluid = (y > 0) & (y < 1)
    kind = np.where(fluid, ParticleKind.FLUID, ParticleKind.WALL).astype(np.int8)
    particles = Particles.from_arrays(x=x, y=y, u=np.where(fluid, 4 * um * y * (1 - y), 0.0),
                                      rho=np.ones_like(x), m=np.full(x.size, dx * dx), kind=kind)
    params = SPHParameters(dx=dx, c0=10 * um, velocity_scale=um, nu=nu,
                           gravity=(8.0 * nu * um, 0.0), viscosity_form=viscosity_form,
                           box=Box(0.0, n_long * dx, None, None, periodic_x=True))
    bodies = {"bottom": lambda x, y: y < 0, "top": lambda x, y: y > 1}
    return SPHModel(particles, params, bodies=bodies)


def test_poiseuille_wall_shear_balances_the_driving_force():
    # at steady state each wall carries half the body force on the fluid, which is also
    # the exact wall shear rho nu (4 um / H) times the length
    model = _poiseuille_channel(16)
    while model.time < 1.0:
        model.step(model.stable_dt())
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    driving = float(pa.m[fluid].sum()) * model.params.gravity[0]
    history = model.diagnostics()
    bottom, top = history["force_x_bottom"], history["force_x_top"]
    assert bottom == pytest.approx(top, rel=1e-6)
    assert (bottom + top) / driving == pytest.approx(1.0, abs=2e-3)
    # along a flat wall the pressure pushes across it: the shear is viscous but for the
    # particles' small departures from the lattice's symmetry
    assert history["viscous_force_x_bottom"] == pytest.approx(bottom, rel=1e-6)
    length = model.params.box.length_x
    exact_shear = 1.0 * model.params.nu * 4.0 * 1.0 * length
    assert bottom == pytest.approx(exact_shear, rel=2e-2)


def test_bodies_are_checked():
    particles, params = _channel_cloud()
    with pytest.raises(ValueError, match="bodies\\[.lid.\\] = ndarray must be a callable"):
        SPHModel(particles, params, bodies={"lid": np.ones(particles.n, bool)})
    with pytest.raises(ValueError, match="bodies: name 'a b'"):
        SPHModel(particles, params, bodies={"a b": lambda x, y: y > 0})
    model = SPHModel(particles, params, bodies={"lid": lambda x, y: y > 10 * params.dx})
    with pytest.raises(ValueError, match="wall group 'nothing' selects no WALL particle"):
        model.wall_forces({"nothing": lambda x, y: x < -1})
    assert set(model.diagnostics()) >= {"force_x_lid", "force_y_lid"}


def test_control_surface_balance_agrees_with_the_wall_particle_force():
    # two independent estimates of the bottom wall's force in the steady channel: the wall
    # particles' share, and shear plus body force across a line inside the fluid read by
    # MLS. The Morris viscous operator is isotropic on the lattice, so the SPH stress is
    # rho nu du/dy; the Monaghan-Cleary one is not (its effective axial viscosity is a few
    # per cent low), and a balance with the nominal nu would carry that offset
    from hybrid.coupling.control_surface import control_surface_force
    from hybrid.coupling.sph_domain import SPHDomainSolution

    model = _poiseuille_channel(16, viscosity_form="morris")
    while model.time < 1.0:
        model.step(model.stable_dt())
    wall_x, wall_y = model.wall_forces()["bottom"]
    params = model.params
    length = params.box.length_x
    source = SPHDomainSolution(model, mls_order=2)
    for yc in (0.3, 0.7):
        x = np.linspace(length, 0.0, 49)
        volume = (params.rho0 * params.gravity[0] * yc * length, 0.0)
        fx, fy = control_surface_force(source, x, np.full(x.size, yc), model.time, params.rho0,
                                       params.nu, step=0.5 * params.dx, closed=False,
                                       volume_force=volume)
        assert fx == pytest.approx(wall_x, rel=2e-3)
        assert abs(fy - wall_y) < 2e-3 * abs(wall_x)
