"""The layout speaks the Model and ExternalSolution protocols of the coupling layer."""
import json
import math

import numpy as np

from hybrid.protocol import ExternalSolution, GridOutput, Model
from hybrid.fv import FVBlock, FVLayout
from hybrid.solutions.taylor_green import TaylorGreenSolution

PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}


def _layout():
    exact = TaylorGreenSolution.from_length_scale(1.0, nu=0.1)
    inner = FVBlock("inner", (2.0, 2.0), (1.5, 1.5), (12, 12))
    layout = FVLayout([FVBlock("bg", (0, 0), (2 * math.pi, 2 * math.pi), (16, 16), PERIODIC), inner], nu=0.1)
    layout.set_initial(velocity=lambda x, y: exact.velocity(x, y, 0.0), pressure=lambda x, y: exact.pressure(x, y, 0.0))
    return layout


def test_layout_is_a_model_and_an_external_solution():
    layout = _layout()
    assert isinstance(layout, Model)
    assert isinstance(layout, ExternalSolution)
    dt = layout.stable_dt()
    assert 0 < dt < math.inf
    layout.step(dt)
    assert layout.step_count == 1 and layout.time == dt
    diag = layout.diagnostics()
    for key in ("kinetic_energy", "enstrophy", "max_div", "flux_after_correction", "poisson_iterations"):
        assert key in diag and math.isfinite(diag[key])
    json.dumps(layout.parameters())
    assert {"predictor", "poisson", "correction", "exchange"} <= set(layout.timers.seconds)


def test_output_fields_are_one_grid_per_block():
    layout = _layout()
    outputs = layout.output_fields()
    assert set(outputs) == {"bg", "inner"}
    for name, grid in outputs.items():
        assert isinstance(grid, GridOutput)
        shape = (grid.y_centres.size, grid.x_centres.size)
        for field in ("u", "v", "p", "vorticity", "divergence", "status"):
            assert grid.fields[field].shape == shape
    # cell-centre vorticity of the vortex is 2 sin x sin y: within h^2 |grad^2 w| / 4 ~ 0.03
    # away from the corners; corner cells lack one node and are only first order
    inner = outputs["inner"]
    x, y = np.meshgrid(inner.x_centres, inner.y_centres)
    vort = inner.fields["vorticity"]
    assert np.all(np.isfinite(vort))
    exact = 2 * np.sin(x) * np.sin(y)
    corners = np.zeros(vort.shape, bool)
    corners[[0, 0, -1, -1], [0, -1, 0, -1]] = True
    np.testing.assert_allclose(vort[~corners], exact[~corners], atol=0.03)
    np.testing.assert_allclose(vort[corners], exact[corners], atol=0.1)


def test_state_round_trip_covers_every_block():
    layout = _layout()
    layout.step(0.05)
    state = layout.state_arrays()
    assert {"bg.u", "inner.u", "bg.p", "inner.p", "layout.clock"} <= set(state)
    other = _layout()
    other.load_state(state, layout.time, layout.step_count)
    layout.step(0.05)
    other.step(0.05)
    for k in range(2):
        np.testing.assert_array_equal(layout.runtime(k).u, other.runtime(k).u)


def test_fastest_faces_locate_the_peaks_that_set_the_step():
    """A Gaussian vortex, stream function exp(-r^2 / s) about (3, 3): |u| peaks at
    (3, 3 +- sqrt(s/2)), |v| at (3 +- sqrt(s/2), 3); the faces reported sit within a cell of
    a peak, and their values give the CFL step."""
    layout = FVLayout([FVBlock("bg", (0, 0), (2 * math.pi, 2 * math.pi), (48, 48), PERIODIC)], nu=0.1)
    s, c = 0.5, 3.0

    def velocity(x, y):
        psi = np.exp(-((x - c) ** 2 + (y - c) ** 2) / s)
        return -2.0 * (y - c) / s * psi, 2.0 * (x - c) / s * psi

    layout.set_initial(velocity=velocity)
    faces = {comp: (value, x, y) for _, comp, value, x, y in layout.fastest_faces()}
    cell, offset = 2 * math.pi / 48, math.sqrt(s / 2)
    u_x, u_y = faces["u"][1:]
    v_x, v_y = faces["v"][1:]
    assert abs(u_x - c) <= cell and abs(abs(u_y - c) - offset) <= cell, (u_x, u_y)
    assert abs(v_y - c) <= cell and abs(abs(v_x - c) - offset) <= cell, (v_x, v_y)
    rate = (faces["u"][0] + faces["v"][0]) / cell
    assert math.isclose(layout.stable_dt(cfl=0.5), 0.5 / rate, rel_tol=1e-12)
