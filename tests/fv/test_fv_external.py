"""External fringes fed by analytic fields, and sampling of a layout in space and time."""
import math

import numpy as np
import pytest

from hybrid.protocol import ExternalSolution, FieldSample
from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution
from hybrid.fv.analysis import fitted_order, pressure_errors, velocity_errors
from hybrid.fv.layout import EXTRAPOLATION_STEPS


class _Hydrostatic:
    """Fluid at rest under gravity: p = p0 - rho0 g y."""

    def __init__(self, p0, rho0, g):
        self.p0, self.rho0, self.g = p0, rho0, g

    def sample(self, x, y, t):
        x = np.asarray(x, float)
        return FieldSample(p=self.p0 - self.rho0 * self.g * np.asarray(y, float), u=0 * x, v=0 * x)


class _Linear:
    def sample(self, x, y, t):
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        return FieldSample(p=2.0 - x + 3.0 * y, u=0.5 + 2.0 * x - y, v=-1.0 + x - 2.0 * y)


def _ring_run(n, nu=0.05, t_end=0.5):
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu, background_pressure=0.37)
    block = FVBlock("ring", (1.0, 0.5), (2.5, 3.0), (n, (6 * n) // 5))
    layout = FVLayout([block], nu=nu, poisson_tol=1e-12)
    layout.set_external_fringe(0, "sides", exact)
    # CFL 0.2: the time error (second order too) stays below the space error at every n,
    # so the fitted order measures the space discretisation
    dt_target = 0.2 * block.dx
    steps = int(math.ceil(t_end / dt_target))
    dt = t_end / steps
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, -0.5 * dt))
    for _ in range(steps):
        layout.step(dt)
    return layout, exact, dt, block.dx


def test_outer_ring_fed_by_the_exact_solution_converges_at_second_order():
    t_end = 0.5
    spacings, eu, ep = [], [], []
    for n in (10, 20, 40):
        layout, exact, dt, h = _ring_run(n, t_end=t_end)
        spacings.append(h)
        eu.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).max)
        # the pressure level follows the source: compare without removing the mean
        ep.append(pressure_errors(layout, lambda x, y: exact.pressure(x, y, t_end - 0.5 * dt),
                                  remove_mean=False).max)
        assert layout.diagnostics()["flux_relative_after_correction"] < 1e-12
    assert fitted_order(spacings, eu) >= 1.9
    assert fitted_order(spacings, ep) >= 1.9


def test_interior_cells_can_be_an_external_fringe():
    nu, t_end = 0.05, 0.4
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=nu)
    spacings, errors = [], []
    # at n = 16 the external patch is only 5 x 4 cells, before the asymptotic range
    for n in (32, 64, 128):
        periodic = {s: "periodic" for s in ("left", "right", "bottom", "top")}
        block = FVBlock("box", (0.0, 0.0), (2 * math.pi, 2 * math.pi), (n, n), periodic)
        layout = FVLayout([block], nu=nu)
        layout.set_external_fringe(0, lambda x, y: (np.abs(x - 3.0) < 1.0) & (np.abs(y - 2.5) < 0.7), exact)
        layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                           pressure=lambda x, y: exact.pressure(x, y, 0.0))
        steps = int(math.ceil(t_end / (0.2 * block.dx)))
        for _ in range(steps):
            layout.step(t_end / steps)
        status = layout.topology(0).cells.status
        assert (status == 2).sum() > 0
        spacings.append(block.dx)
        errors.append(velocity_errors(layout, lambda x, y: exact.velocity(x, y, t_end)).max)
    assert fitted_order(spacings, errors) >= 1.9


def test_rest_state_under_gravity_takes_the_source_pressure_level():
    # the standing-wave arrangement: periodic x, free-slip bottom, external fringe on top
    source = _Hydrostatic(p0=12.5, rho0=1.0, g=1.0)
    block = FVBlock("lower", (0.0, -0.5), (1.0, 0.3), (16, 6),
                    {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "fringe"})
    layout = FVLayout([block], nu=2e-3, gravity=(0.0, -1.0), max_dt=0.02)
    layout.set_external_fringe(0, "sides", source)
    layout.set_initial()
    for _ in range(10):
        layout.step(0.02)
    xs, ys = np.array([0.1, 0.5, 0.93]), np.array([-0.45, -0.3, -0.22])
    got = layout.sample(xs, ys, layout.time)
    np.testing.assert_allclose(got.p, source.sample(xs, ys, 0.0).p, rtol=1e-9)
    assert np.abs(got.u).max() < 1e-10 and np.abs(got.v).max() < 1e-10



class _DriftingLevel(_Hydrostatic):
    """The hydrostatic field with a level rising in time: p = p0 + rate t - rho0 g y."""

    def __init__(self, p0, rho0, g, rate):
        super().__init__(p0, rho0, g)
        self.rate = rate

    def sample(self, x, y, t):
        s = super().sample(x, y, t)
        return FieldSample(p=s.p + self.rate * t, u=s.u, v=s.v)


@pytest.mark.parametrize("follow_level", [True, False])
def test_pressure_level_follows_the_source_only_on_request(follow_level):
    # a source whose level drifts (a weakly compressible region gaining mass): followed,
    # the layout's level drifts with it; not followed, the layout keeps the mean of its
    # initial pressure and only the source's gradient enters
    rate, dt, steps = 0.5, 0.02, 10
    source = _DriftingLevel(p0=12.5, rho0=1.0, g=1.0, rate=rate)
    block = FVBlock("lower", (0.0, -0.5), (1.0, 0.3), (16, 6),
                    {"left": "periodic", "right": "periodic", "bottom": "free_slip", "top": "fringe"})
    layout = FVLayout([block], nu=2e-3, gravity=(0.0, -1.0), max_dt=dt)
    layout.set_external_fringe(0, "sides", source, follow_level=follow_level)
    layout.set_initial(pressure=lambda x, y: -1.0 * np.asarray(y, float))
    for _ in range(steps):
        layout.step(dt)
    xs, ys = np.array([0.1, 0.5, 0.93]), np.array([-0.45, -0.3, -0.22])
    got = layout.sample(xs, ys, layout.time)
    level = got.p + ys  # p + rho0 g y: the level, the same at every point at rest
    np.testing.assert_allclose(level, level[0], atol=1e-9)
    # the FV pressure is a half step behind its integer level
    expected = 12.5 + rate * layout.time if follow_level else 0.0
    assert abs(level[0] - expected) < rate * dt
    assert np.abs(got.u).max() < 1e-10 and np.abs(got.v).max() < 1e-10

def test_sampling_reproduces_linear_fields():
    source = _Linear()
    block = FVBlock("b", (-1.0, 0.0), (2.0, 1.5), (10, 9))
    layout = FVLayout([block], nu=0.1)
    layout.set_external_fringe(0, "sides", source)
    layout.set_initial(velocity=lambda x, y: (source.sample(x, y, 0).u, source.sample(x, y, 0).v),
                       pressure=lambda x, y: source.sample(x, y, 0).p, project=False)
    rng = np.random.default_rng(8)
    # within one cell of the edges, where every bilinear stencil is complete (the fringe
    # ghosts carry the linear field too); corner stencils are renormalised instead
    x = rng.uniform(-1.0 + block.dx, 1.0 - block.dx, 50)
    y = rng.uniform(block.dy, 1.5 - block.dy, 50)
    got = layout.sample(x, y, 0.0)
    ref = source.sample(x, y, 0.0)
    for name in ("p", "u", "v"):
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=1e-12, atol=1e-12)
    assert isinstance(layout, ExternalSolution)


def _periodic_taylor_green_layout():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.1)
    periodic = {s: "periodic" for s in ("left", "right", "bottom", "top")}
    layout = FVLayout([FVBlock("box", (0, 0), (2 * math.pi, 2 * math.pi), (16, 16), periodic)], nu=0.1)
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0),
                       pressure=lambda x, y: exact.pressure(x, y, 0.0))
    return layout, np.array([0.3, 2.0, 5.5]), np.array([1.1, 4.0, 0.2])


def test_sampling_is_linear_in_time_between_steps():
    layout, x, y = _periodic_taylor_green_layout()
    layout.step(0.1)
    before = layout.sample(x, y, layout.time)
    t0 = layout.time
    layout.step(0.1)
    after = layout.sample(x, y, layout.time)
    start = layout.sample(x, y, t0)
    middle = layout.sample(x, y, t0 + 0.025)
    for name in ("p", "u", "v"):
        np.testing.assert_allclose(getattr(start, name), getattr(before, name), rtol=1e-13)
        np.testing.assert_allclose(getattr(middle, name),
                                   0.75 * getattr(before, name) + 0.25 * getattr(after, name), rtol=1e-12)
    with pytest.raises(ValueError, match="outside"):
        layout.sample(x, y, t0 - 0.05)


def test_sampling_extrapolates_ahead_and_holds_the_pressure_on_request():
    """A coupled SPH domain samples the layout through its next step: linear extrapolation
    from the last two states, up to EXTRAPOLATION_STEPS of the last step ahead; the
    pressure may be taken at another time than the velocity."""
    layout, x, y = _periodic_taylor_green_layout()
    layout.step(0.1)
    before = layout.sample(x, y, layout.time)
    layout.step(0.1)
    now = layout.sample(x, y, layout.time)
    ahead = layout.time + 0.13
    got = layout.sample(x, y, ahead)
    held = layout.sample(x, y, ahead, pressure_time=layout.time)
    for name in ("p", "u", "v"):
        np.testing.assert_allclose(getattr(got, name),
                                   2.3 * getattr(now, name) - 1.3 * getattr(before, name), rtol=1e-12)
    np.testing.assert_allclose(held.u, got.u, rtol=0, atol=0)
    np.testing.assert_allclose(held.p, now.p, rtol=1e-13)
    assert np.max(np.abs(held.p - got.p)) > 1e-6  # the pressure does change in time
    limit = layout.time + EXTRAPOLATION_STEPS * 0.1
    layout.sample(x, y, limit - 1e-9)
    with pytest.raises(ValueError, match="outside"):
        layout.sample(x, y, limit + 1e-3)
    with pytest.raises(ValueError, match="outside"):
        layout.sample(x, y, layout.time, pressure_time=limit + 1e-3)


def test_sampling_outside_every_block_raises():
    block = FVBlock("b", (0.0, 0.0), (1.0, 1.0), (4, 4),
                    {"left": "no_slip", "right": "no_slip", "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout([block], nu=0.1)
    layout.set_initial()
    with pytest.raises(ValueError, match="outside every block"):
        layout.sample(np.array([0.5, 3.0]), np.array([0.5, 0.5]), 0.0)


def _channel_read_flux(n: int, order: int) -> float:
    """The flux of a periodic FV channel whose faces hold u = 4 y (1 - y) as points reading
    the field at ``order`` see it (dense midpoint rule over the width)."""
    block = FVBlock("channel", (0.0, 0.0), (1.0, 1.0), (n, n),
                    {"left": "periodic", "right": "periodic", "bottom": "no_slip", "top": "no_slip"})
    layout = FVLayout([block], nu=0.05)
    layout.set_initial(velocity=lambda x, y: (4.0 * y * (1.0 - y), 0.0 * y))
    dense = (np.arange(40 * n) + 0.5) / (40 * n)
    return float(np.mean(layout.sample(np.full(dense.size, 0.37), dense, 0.0, order=order).u))


def test_biquadratic_reading_of_a_concave_profile_loses_no_flux_where_bilinear_does():
    # the faces hold point values of the parabola (flux 2/3); its bilinear interpolant lies
    # below it by t (1 - t) h^2 |f''| / 2, a flux deficit of one sign (second order) that
    # the ghosts of an SPH band would carry; the biquadratic one is exact on it away from
    # the walls, where the no-slip ghost row leaves a third-order remainder
    ns = (10, 20, 40)
    deficits = {order: [2.0 / 3.0 - _channel_read_flux(n, order) for n in ns] for order in (1, 2)}
    spacings = [1.0 / n for n in ns]
    assert all(d > 0 for d in deficits[1])
    assert fitted_order(spacings, deficits[1]) == pytest.approx(2.0, abs=0.15)
    assert all(abs(q) < 0.05 * b for q, b in zip(deficits[2], deficits[1]))
    assert fitted_order(spacings, [abs(q) for q in deficits[2]]) > 2.7
    with pytest.raises(ValueError, match="order=3"):
        _channel_read_flux(10, 3)
