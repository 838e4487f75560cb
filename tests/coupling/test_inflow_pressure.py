"""The ghosts' pressure where the flow enters the SPH: extrapolated from the fluid."""
from __future__ import annotations

import numpy as np
import pytest

from band_strip import band_strip

from hybrid.coupling.inflow_pressure import mirrored_pressure
from hybrid.interfaces.bands import InterfaceBands, inflow_weight
from hybrid.solutions.analytic import LinearField
from hybrid.sph.model import SPHModel
from hybrid.sph.particles import ParticleKind

DX = 0.05
SPEED = 1.0
P_EXTERNAL = 5.0


def _strip(u_flow: float, inflow_pressure) -> tuple[SPHModel, InterfaceBands]:
    """The band strip (:func:`band_strip`) with the external pressure P_EXTERNAL."""
    return band_strip(DX, u_flow, SPEED, 0.0, LinearField(p0=P_EXTERNAL, u0=u_flow), inflow_pressure=inflow_pressure)


def _linear_fluid_pressure(model: SPHModel) -> tuple[np.ndarray, np.ndarray]:
    pa = model.particles
    fluid = pa.kind == ParticleKind.FLUID
    pa.p[fluid] = 0.4 + 1.5 * pa.x[fluid]
    return fluid, pa.kind == ParticleKind.GHOST


@pytest.mark.parametrize("u_flow", [SPEED, -SPEED])
def test_ghosts_where_the_flow_enters_carry_the_fluids_linear_pressure(u_flow):
    # a field linear in x only: exact for every mirror in the y-periodic strip
    model, bands = _strip(u_flow, mirrored_pressure)
    _, ghost = _linear_fluid_pressure(model)
    before = bands.extrapolated_ghosts
    bands.prepare_stage(model, 0.0)
    pa = model.particles
    entering = ghost & ((pa.x < 0.0) if u_flow > 0 else (pa.x > 1.0))
    leaving = ghost & ~entering
    assert np.count_nonzero(entering) == np.count_nonzero(leaving) == 5 * 20
    np.testing.assert_allclose(pa.p[entering], 0.4 + 1.5 * pa.x[entering], rtol=0, atol=1e-10)
    np.testing.assert_array_equal(pa.p[leaving], P_EXTERNAL)
    params = model.params
    np.testing.assert_allclose(pa.rho[ghost], params.rho0 + pa.p[ghost] / params.c0 ** 2, rtol=1e-14)
    assert bands.extrapolated_ghosts - before == 5 * 20


def test_external_ghost_pressure_is_the_default():
    model, bands = _strip(SPEED, None)
    _, ghost = _linear_fluid_pressure(model)
    bands.prepare_stage(model, 0.0)
    np.testing.assert_array_equal(model.particles.p[ghost], P_EXTERNAL)
    assert bands.extrapolated_ghosts == 0


def test_the_weight_ramps_with_the_entering_normal_speed():
    n = np.ones(5)
    u = np.array([-1.0, 0.0, 0.02, 0.05, 0.2])
    np.testing.assert_allclose(inflow_weight(n, 0 * n, u, 0 * u, 0.05), [0, 0, 0.4, 1, 1])
    np.testing.assert_allclose(inflow_weight(0 * n, -n, 0 * u, -u, 0.05), [0, 0, 0.4, 1, 1])
    with pytest.raises(ValueError, match="ramp"):
        inflow_weight(n, n, u, u, 0.0)


def test_a_mirror_without_fluid_gives_nan():
    model, _ = _strip(SPEED, None)
    p = mirrored_pressure(model, np.array([0.5, 3.0]), np.array([0.5, 0.5]),
                          np.array([0.5, 3.0]), np.array([0.5, 0.5]))
    assert np.isfinite(p[0]) and np.isnan(p[1])


def test_an_unknown_inflow_pressure_is_refused():
    with pytest.raises(ValueError, match="inflow_pressure"):
        _strip(SPEED, "fluid")
    from hybrid.setup import SPH, Rectangle
    from hybrid.setup.scene import SceneError

    with pytest.raises(SceneError, match="inflow_pressure"):
        SPH("sph", Rectangle((0.0, 0.0), (1.0, 1.0)), 0.1, inflow_pressure="fluid")
