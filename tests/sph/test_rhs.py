"""The compiled right-hand side against a plain numpy reference on random clouds."""
import numpy as np
import pytest

from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles
from sph_reference import reference_rhs


def _perturbed_lattice(rng, nx, ny, dx, x0=0.0, y0=0.0, amount=0.3):
    i, j = np.meshgrid(np.arange(nx), np.arange(ny))
    x = x0 + (i.ravel() + 0.5) * dx + amount * dx * rng.uniform(-1, 1, nx * ny)
    y = y0 + (j.ravel() + 0.5) * dx + amount * dx * rng.uniform(-1, 1, nx * ny)
    return x, y


def _random_fields(rng, n, c0):
    return dict(
        u=rng.normal(0, 0.5, n), v=rng.normal(0, 0.5, n),
        rho=1.0 + rng.normal(0, 0.01, n),
    )


def _periodic_cloud(kernel="wendland_c2", h_over_dx=2.0, stencil=1):
    rng = np.random.default_rng(42)
    dx = 0.05
    x, y = _perturbed_lattice(rng, 20, 16, dx)
    n = len(x)
    fields = _random_fields(rng, n, 10.0)
    kind = np.full(n, int(ParticleKind.FLUID), np.int8)
    kind[rng.choice(n, 30, replace=False)] = ParticleKind.GHOST
    kind[rng.choice(np.flatnonzero(kind == ParticleKind.FLUID), 20, replace=False)] = ParticleKind.FROZEN
    p_ghost = rng.normal(0, 0.3, n)
    particles = Particles.from_arrays(x=x, y=y, m=fields["rho"] * dx * dx, kind=kind,
                                      p=np.where(kind == ParticleKind.GHOST, p_ghost, 0.0),
                                      **fields)
    params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, nu=0.02, gravity=(0.3, -1.0),
                           kernel=kernel, h_over_dx=h_over_dx, stencil=stencil,
                           box=Box(0.0, 20 * dx, 0.0, 16 * dx, periodic_x=True, periodic_y=True))
    return particles, params


def _channel_cloud():
    rng = np.random.default_rng(1)
    dx = 0.05
    x, y = _perturbed_lattice(rng, 20, 10, dx, amount=0.25)
    n = len(x)
    fields = _random_fields(rng, n, 10.0)
    i, j = np.meshgrid(np.arange(20), np.arange(4))
    wx = (i.ravel() + 0.5) * dx
    wy = -(j.ravel() + 0.5) * dx
    top_y = 10 * dx + (j.ravel() + 0.5) * dx
    nw = len(wx)
    slip = np.concatenate([np.zeros(nw, np.int8), np.ones(nw, np.int8)])
    particles = Particles.from_arrays(
        x=np.concatenate([x, wx, wx]), y=np.concatenate([y, wy, top_y]),
        u=np.concatenate([fields["u"], np.zeros(nw), np.full(nw, 0.7)]),
        v=np.concatenate([fields["v"], np.zeros(2 * nw)]),
        rho=np.concatenate([fields["rho"], np.ones(2 * nw)]),
        m=np.concatenate([fields["rho"] * dx * dx, np.full(2 * nw, dx * dx)]),
        kind=np.concatenate([np.zeros(n, np.int8), np.ones(2 * nw, np.int8)]),
        free_slip=np.concatenate([np.zeros(n, np.int8), slip]),
    )
    params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, nu=0.05, gravity=(0.0, -1.0),
                           box=Box(0.0, 20 * dx, None, None, periodic_x=True))
    return particles, params


def _with(case, **changes):
    import dataclasses

    particles, params = case
    return particles, dataclasses.replace(params, **changes)


CASES = {
    "periodic_c2": lambda: _periodic_cloud(),
    "periodic_c2_stencil2": lambda: _periodic_cloud(stencil=2),
    "periodic_c4": lambda: _periodic_cloud(kernel="wendland_c4", h_over_dx=2.2),
    "periodic_gaussian": lambda: _periodic_cloud(kernel="gaussian", h_over_dx=1.3),
    "walls": _channel_cloud,
    "walls_morris": lambda: _with(_channel_cloud(), viscosity_form="morris"),
    "periodic_morris": lambda: _with(_periodic_cloud(), viscosity_form="morris"),
    "walls_morris_bulk": lambda: _with(_channel_cloud(), viscosity_form="morris", bulk_viscosity=0.1),
    "periodic_bulk": lambda: _with(_periodic_cloud(), bulk_viscosity=0.1),
    "walls_renormalised_continuity": lambda: _with(_channel_cloud(), continuity_form="renormalised"),
    "periodic_renormalised_continuity_bulk": lambda: _with(
        _periodic_cloud(), continuity_form="renormalised", bulk_viscosity=0.1, delta=0.0),
    "walls_tensile_control": lambda: _with(_channel_cloud(), tensile_control=True),
    "periodic_tensile_control_bulk": lambda: _with(_periodic_cloud(), tensile_control=True, bulk_viscosity=0.1),
    "walls_difference_form": lambda: _with(_channel_cloud(), pressure_gradient="difference",
                                           background_pressure=2.0),
    "walls_renormalised_pressure": lambda: _with(_channel_cloud(), pressure_gradient="renormalised"),
    "periodic_renormalised_pressure_continuity": lambda: _with(
        _periodic_cloud(), pressure_gradient="renormalised", continuity_form="renormalised"),
    "walls_background_pressure": lambda: _with(_channel_cloud(), background_pressure=4.0),
    # p_b inside the fluid's pressure range: the control acts on some particles, not all
    "walls_tensile_control_background": lambda: _with(_channel_cloud(), tensile_control=True,
                                                      background_pressure=1.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_rhs_equals_numpy_reference(case):
    particles, params = CASES[case]()
    reference = reference_rhs(particles.copy(), params)
    model = SPHModel(particles, params)
    model.evaluate_rhs(0.0)
    n = particles.n
    work = model._work
    drho, du, dv, p, rho = reference
    scale_rho = np.abs(drho).max()
    scale_u = max(np.abs(du).max(), np.abs(dv).max())
    np.testing.assert_allclose(work.drho[:n], drho, rtol=0, atol=1e-12 * scale_rho)
    np.testing.assert_allclose(work.du[:n], du, rtol=0, atol=1e-12 * scale_u)
    np.testing.assert_allclose(work.dv[:n], dv, rtol=0, atol=1e-12 * scale_u)
    walls = particles.kind == ParticleKind.WALL
    np.testing.assert_allclose(model.particles.p[walls], p[walls], rtol=0, atol=1e-12 * max(1, np.abs(p).max()))
    np.testing.assert_allclose(model.particles.rho[walls], rho[walls], rtol=1e-14)
    # non-fluid particles get no right-hand side
    others = particles.kind != ParticleKind.FLUID
    assert np.all(work.du[:n][others] == 0) and np.all(work.drho[:n][others] == 0)


def test_rhs_terms_switch_off():
    particles, params = _periodic_cloud()
    import dataclasses

    bare = dataclasses.replace(params, nu=0.0, delta=0.0, gravity=(0.0, 0.0))
    reference = reference_rhs(particles.copy(), bare)
    model = SPHModel(particles, bare)
    model.evaluate_rhs(0.0)
    n = particles.n
    np.testing.assert_allclose(model._work.du[:n], reference[1], atol=1e-12 * np.abs(reference[1]).max())
    np.testing.assert_allclose(model._work.drho[:n], reference[0], atol=1e-12 * np.abs(reference[0]).max())
    assert "renormalisation" not in model.timers.seconds


@pytest.mark.parametrize("form, axis_ratio, diagonal_ratio", [("morris", 1.0, 1.0)])
def test_viscous_operator_is_isotropic_on_a_lattice(form, axis_ratio, diagonal_ratio):
    """A shear wave along an axis and along the diagonal of a square lattice: Morris's
    component-wise Laplacian gives nu k^2 in both directions (to the kernel's (kh)^2
    smoothing); the Monaghan-Cleary form is 4 % low along the axes and 4 % high along the
    diagonal at h = 2 dx (its lattice sum of dx^2 dy^2 / r^2 is not isotropic), the cause
    of a lattice Poiseuille flow running 2 % fast."""
    n, nu = 80, 0.05
    dx = 1.0 / n
    c = (np.arange(n) + 0.5) * dx
    x, y = (a.ravel() for a in np.meshgrid(c, c))
    k = 2 * np.pi
    ratios = {}
    for viscosity_form in ("monaghan", form):
        for mode in ("axis", "diagonal"):
            if mode == "axis":
                u, v, kk = np.sin(k * y), 0 * x, k * k
            else:
                u = np.sin(k * (x + y)) / np.sqrt(2)
                v, kk = -u, 2 * k * k
            params = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, nu=nu, delta=0.0,
                                   viscosity_form=viscosity_form,
                                   box=Box(0, 1, 0, 1, periodic_x=True, periodic_y=True))
            particles = Particles.from_arrays(x=x.copy(), y=y.copy(), u=u, v=v, rho=np.ones_like(x),
                                              m=np.full(x.size, dx * dx), kind=int(ParticleKind.FLUID))
            model = SPHModel(particles, params)
            model.evaluate_rhs(0.0)
            exact = -nu * kk * model.particles.u
            strong = np.abs(exact) > 0.5 * np.abs(exact).max()
            ratios[viscosity_form, mode] = np.median(model._work.du[: x.size][strong] / exact[strong])
    assert ratios[form, "axis"] == pytest.approx(axis_ratio, abs=0.005)
    assert ratios[form, "diagonal"] == pytest.approx(diagonal_ratio, abs=0.005)
    assert ratios["monaghan", "axis"] < 0.97 and ratios["monaghan", "diagonal"] > 1.03


def _lattice_wave_rhs(u, v, x, dx, **params):
    """du, dv of a periodic unit-square lattice carrying (u, v), uniform density."""
    box = Box(0, 1, 0, 1, periodic_x=True, periodic_y=True)
    particles = Particles.from_arrays(x=x[0].copy(), y=x[1].copy(), u=u, v=v, rho=np.ones_like(u),
                                      m=np.full(u.size, dx * dx), kind=int(ParticleKind.FLUID))
    model = SPHModel(particles, SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, delta=0.0,
                                              box=box, **params))
    model.evaluate_rhs(0.0)
    return model._work.du[: u.size].copy(), model._work.dv[: u.size].copy()


def test_bulk_viscosity_acts_on_divergence_only():
    """Bulk viscosity zeta adds zeta grad(div u): on a compressive wave u = sin(k x) that is
    -zeta k^2 u (to the kernel's smoothing), on a divergence-free shear wave nothing; and
    Morris's form with zeta = 2 nu responds to compression as the Monaghan-Cleary form
    does, whose continuum limit is nu lap u + 2 nu grad div u."""
    n, nu, zeta = 80, 0.05, 0.1
    dx = 1.0 / n
    c = (np.arange(n) + 0.5) * dx
    xy = [a.ravel() for a in np.meshgrid(c, c)]
    k = 2 * np.pi
    compressive = np.sin(k * xy[0])
    zero = 0 * compressive
    bare, _ = _lattice_wave_rhs(compressive, zero, xy, dx)
    with_bulk, _ = _lattice_wave_rhs(compressive, zero, xy, dx, bulk_viscosity=zeta)
    strong = np.abs(compressive) > 0.5
    ratio = np.median((with_bulk - bare)[strong] / (-zeta * k * k * compressive[strong]))
    assert ratio == pytest.approx(1.0, abs=0.01)
    shear = np.sin(k * xy[1])
    du_bare, dv_bare = _lattice_wave_rhs(shear, zero, xy, dx)
    du_bulk, dv_bulk = _lattice_wave_rhs(shear, zero, xy, dx, bulk_viscosity=zeta)
    assert np.abs(du_bulk - du_bare).max() < 1e-10 and np.abs(dv_bulk - dv_bare).max() < 1e-10
    morris, _ = _lattice_wave_rhs(compressive, zero, xy, dx, nu=nu, viscosity_form="morris",
                                  bulk_viscosity=2 * nu)
    monaghan, _ = _lattice_wave_rhs(compressive, zero, xy, dx, nu=nu)
    exact = -3 * nu * k * k * compressive
    assert np.median(morris[strong] / exact[strong]) == pytest.approx(1.0, abs=0.01)
    assert np.median(monaghan[strong] / exact[strong]) == pytest.approx(1.0, abs=0.02)


def test_bulk_viscosity_parameter_is_checked():
    with pytest.raises(ValueError, match="bulk_viscosity"):
        SPHParameters(dx=0.1, c0=10.0, velocity_scale=1.0, bulk_viscosity=-1.0)


def test_renormalised_continuity_reads_no_compression_in_a_shear_flow():
    """u = gamma y on a sheared lattice (rows tilted the way the flow tilts them) is
    divergence-free: the renormalised continuity gives drho/dt = 0 to round-off, the plain
    sum reads the tilt as compression at every particle."""
    import dataclasses

    rng = np.random.default_rng(7)
    dx = 0.05
    x, y = _perturbed_lattice(rng, 20, 24, dx, amount=0.0)
    x = x + 0.4 * (y - y.mean())  # a lattice sheared as a shear flow leaves it
    n = len(x)
    particles = Particles.from_arrays(x=x % (20 * dx), y=y, u=2.0 * y, v=np.zeros(n),
                                      rho=np.ones(n), m=np.full(n, dx * dx))
    base = SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, nu=0.0, delta=0.0,
                         box=Box(0.0, 20 * dx, None, None, periodic_x=True))
    # the rows within a kernel radius of the open top and bottom are not looked at
    inner = (y > y.min() + base.radius) & (y < y.max() - base.radius)
    rates = {}
    for form in ("plain", "renormalised"):
        model = SPHModel(particles.copy(), dataclasses.replace(base, continuity_form=form))
        model.evaluate_rhs(0.0)
        rates[form] = model._work.drho[:n][inner]
    assert np.max(np.abs(rates["renormalised"])) < 1e-12
    # compression at every particle, the same everywhere (2.7e-4 = 1.4e-4 gamma here)
    assert np.min(rates["plain"]) > 1e-4
    assert np.ptp(rates["plain"]) < 1e-6 * np.min(rates["plain"]) + 1e-12
    with pytest.raises(ValueError, match="continuity_form='mass' must be 'plain' or 'renormalised'"):
        SPHParameters(dx=dx, c0=10.0, velocity_scale=1.0, continuity_form="mass")


def _still_fluid_push(density, box=None, **changes):
    """(du, dv) of every particle of the disordered cloud, all FLUID and at rest, density
    ``density(x, y)``, no viscosity, diffusion or gravity: the pressure term alone."""
    import dataclasses

    particles, params = _periodic_cloud()
    particles.kind[:] = ParticleKind.FLUID
    particles.u[:] = 0.0
    particles.v[:] = 0.0
    particles.rho[:] = density(particles.x, particles.y)
    box = box or Box(0.0, 20 * 0.05, 0.0, 16 * 0.05, periodic_x=True, periodic_y=True)
    bare = dataclasses.replace(params, nu=0.0, delta=0.0, gravity=(0.0, 0.0), box=box, **changes)
    model = SPHModel(particles, bare)
    model.evaluate_rhs(0.0)
    return np.stack([model._work.du[:particles.n], model._work.dv[:particles.n]]), particles, bare


def _uniform(pressure, c0=10.0):
    return lambda x, y: np.full(x.shape, 1.0 + pressure / c0 ** 2)


def test_tensile_control_is_exact_for_a_uniform_negative_pressure():
    # the sum form pushes a disordered particle along p_i sum_j grad W V_j; the difference
    # form that the control takes at p_i < 0 sees no gradient in a uniform pressure
    pushes = {control: np.abs(_still_fluid_push(_uniform(-1.0), tensile_control=control)[0]).max()
              for control in (False, True)}
    assert pushes[False] > 1e-2
    assert pushes[True] < 1e-12 * pushes[False]


def test_background_pressure_turns_the_uniform_pressure_push_around():
    # at a uniform gauge pressure p the sum form pushes a disordered particle by
    # -(2 p / rho) sum_j grad W V_j; with p_b the push is that of p + p_b: here p = -1 (it
    # clumps), p_b = 3 (p + p_b = 2 orders), so exactly -2 times the push without it
    pushes = {p_b: _still_fluid_push(_uniform(-1.0), background_pressure=p_b)[0] for p_b in (0.0, 3.0)}
    scale = np.abs(pushes[0.0]).max()
    assert scale > 1e-2
    np.testing.assert_allclose(pushes[3.0], -2.0 * pushes[0.0], rtol=0, atol=1e-12 * scale)


def test_difference_form_sees_no_uniform_pressure():
    # the uniform-pressure push of the sum form (previous test) is gone at any pressure
    pushes = {form: np.abs(_still_fluid_push(_uniform(2.0), pressure_gradient=form)[0]).max()
              for form in ("sum", "difference")}
    assert pushes["sum"] > 1e-2
    assert pushes["difference"] < 1e-12 * pushes["sum"]
    with pytest.raises(ValueError, match="pressure_gradient='difference' needs"):
        SPHParameters(dx=0.05, c0=10.0, velocity_scale=1.0, pressure_gradient="difference", tensile_control=True)
    with pytest.raises(ValueError, match="must be one of"):
        SPHParameters(dx=0.05, c0=10.0, velocity_scale=1.0, pressure_gradient="corrected")


def test_renormalised_pressure_gradient_is_exact_for_a_linear_pressure():
    # p = c0^2 (rho - rho0) linear in x and y on a disordered patch without periodic images:
    # the renormalised difference form gives grad p / rho exactly at every particle with a
    # full support; the plain difference form does not
    slope = np.array([0.3, -0.2])
    density = lambda x, y: 1.0 + (slope[0] * x + slope[1] * y) / 10.0 ** 2  # noqa: E731
    errors = {}
    for form in ("difference", "renormalised"):
        push, particles, params = _still_fluid_push(density, box=Box(-1.0, 3.0, -1.0, 3.0),
                                                    pressure_gradient=form)
        margin = params.radius + 0.01
        inside = ((particles.x > margin) & (particles.x < 20 * 0.05 - margin)
                  & (particles.y > margin) & (particles.y < 16 * 0.05 - margin))
        assert inside.sum() > 20
        expected = -slope[:, None] / particles.rho[None, inside]
        errors[form] = np.abs(push[:, inside] - expected).max() / np.abs(slope).max()
    assert errors["difference"] > 1e-3
    assert errors["renormalised"] < 1e-10


def test_background_pressure_refuses_a_free_surface_and_negative_values():
    with pytest.raises(ValueError, match="background_pressure"):
        SPHParameters(dx=0.05, c0=10.0, velocity_scale=1.0, background_pressure=1.0, free_surface=True)
    with pytest.raises(ValueError, match=r"background_pressure=-1.0 must be a finite number >= 0"):
        SPHParameters(dx=0.05, c0=10.0, velocity_scale=1.0, background_pressure=-1.0)


def test_tensile_control_refuses_a_free_surface():
    with pytest.raises(ValueError, match="tensile_control"):
        SPHParameters(dx=0.05, c0=10.0, velocity_scale=1.0, tensile_control=True, free_surface=True)
