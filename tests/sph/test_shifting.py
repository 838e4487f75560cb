"""Particle shifting: what it moves, and the free-surface treatment."""
import numpy as np

from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles


def _layer_with_free_surface(free_surface: bool, seed: int = 3) -> SPHModel:
    """A disordered fluid layer 0 < y < 0.5 on dummy walls, periodic in x, free on top."""
    rng = np.random.default_rng(seed)
    dx = 1.0 / 40
    i, j = np.meshgrid(np.arange(40), np.arange(-4, 20))
    x = (i.ravel() + 0.5) * dx
    y = (j.ravel() + 0.5) * dx
    fluid = y > 0
    x = x + np.where(fluid, 0.15 * dx * rng.uniform(-1, 1, x.size), 0.0)
    y = y + np.where(fluid, 0.15 * dx * rng.uniform(-1, 1, x.size), 0.0)
    kind = np.where(fluid, ParticleKind.FLUID, ParticleKind.WALL).astype(np.int8)
    particles = Particles.from_arrays(x=x, y=y, rho=1.0, m=dx * dx, kind=kind)
    params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, shifting=True,
                           free_surface=free_surface, box=Box(0.0, 1.0, None, None, periodic_x=True))
    return SPHModel(particles, params)


def test_free_surface_treatment_keeps_the_surface_in_place():
    shifts = {}
    for free_surface in (False, True):
        model = _layer_with_free_surface(free_surface)
        pa = model.particles
        top = (pa.kind == ParticleKind.FLUID) & (pa.y > 0.5 - 2 * model.params.dx)
        before = pa.y.copy()
        dr = model.shift_particles(model.stable_dt())
        shifts[free_surface] = (dr[top, 1].mean(), np.abs(dr[top]).mean(), dr)
        np.testing.assert_allclose(model.particles.y - before, dr[:, 1], atol=1e-15)
    outward, size, _ = shifts[False]
    # without the treatment the surface particles are pushed outwards...
    assert outward > 0.3 * size
    # ...with it they only slide along the surface
    along, size_fs, dr = shifts[True]
    assert abs(along) < 0.05 * size_fs
    assert size_fs > 0  # they still move tangentially


def test_only_fluid_particles_move_and_shift_is_clipped():
    model = _layer_with_free_surface(True)
    pa = model.particles
    walls = pa.kind == ParticleKind.WALL
    wall_x = pa.x[walls].copy()
    dr = model.shift_particles(model.stable_dt())
    np.testing.assert_array_equal(model.particles.x[model.particles.kind == ParticleKind.WALL], wall_x)
    assert np.all(dr[walls] == 0)
    assert np.max(np.hypot(dr[:, 0], dr[:, 1])) <= model.params.shift_max_fraction * model.params.dx * (1 + 1e-12)


def test_shift_vanishes_on_a_regular_lattice_and_corrects_linear_fields_exactly():
    dx = 1.0 / 30
    i, j = np.meshgrid(np.arange(30), np.arange(30))
    x = (i.ravel() + 0.5) * dx
    y = (j.ravel() + 0.5) * dx
    box = Box(0.0, 1.0, 0.0, 1.0, periodic_x=True, periodic_y=True)
    params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, shifting=True, box=box)
    lattice = SPHModel(Particles.from_arrays(x=x, y=y, rho=1.0, m=dx * dx), params)
    dr = lattice.shift_particles(lattice.stable_dt())
    assert np.max(np.abs(dr)) < 1e-12 * dx
    # a disordered cloud carrying a uniform velocity gradient in a sub-region: the
    # first-order correction keeps u = a + G x at the new positions exactly
    rng = np.random.default_rng(1)
    xs = x + 0.2 * dx * rng.uniform(-1, 1, x.size)
    ys = y + 0.2 * dx * rng.uniform(-1, 1, y.size)
    u = 0.3 + 0.2 * xs - 0.1 * ys
    v = -0.4 + 0.05 * xs + 0.2 * ys
    cloud = SPHModel(Particles.from_arrays(x=xs, y=ys, u=u, v=v, rho=1.0, m=dx * dx), params)
    dr = cloud.shift_particles(cloud.stable_dt())
    pa = cloud.particles
    assert np.max(np.abs(dr)) > 1e-3 * dx
    # away from the periodic seam the linear field is exact (the wrap breaks linearity)
    inner = (pa.x > 0.2) & (pa.x < 0.8) & (pa.y > 0.2) & (pa.y < 0.8)
    np.testing.assert_allclose(pa.u[inner], 0.3 + 0.2 * pa.x[inner] - 0.1 * pa.y[inner], atol=1e-12)
    np.testing.assert_allclose(pa.v[inner], -0.4 + 0.05 * pa.x[inner] + 0.2 * pa.y[inner], atol=1e-12)
