"""The convection's time integration: AB2's amplification of the linearised modes against
a plain root-finding reference, the trapezoidal corrector keeping grid-scale noise bounded
where AB2 alone lets it grow, and ``auto`` leaving viscous steps to AB2 bit for bit."""
import math

import numpy as np
import pytest

from hybrid.fv import FVBlock, FVLayout
from hybrid.fv.stepping import ab2_amplification

PERIODIC = {side: "periodic" for side in ("left", "right", "bottom", "top")}


def _reference_amplification(cfl, viscous_number, samples=64):
    """Largest root modulus of the AB2 / Crank-Nicolson characteristic polynomial, mode by mode."""
    largest = 0.0
    for k in range(1, samples + 1):
        theta = math.pi * k / samples
        z = -1j * cfl * math.sin(theta)
        a = 4.0 * viscous_number * math.sin(0.5 * theta) ** 2
        roots = np.roots([1.0 + 0.5 * a, -(1.0 - 0.5 * a + 1.5 * z), 0.5 * z])
        largest = max(largest, float(np.abs(roots).max()))
    return largest


@pytest.mark.parametrize("cfl, viscous_number", [(0.1, 0.0), (0.5, 0.0), (0.9, 0.03), (0.9, 0.3),
                                                 (0.5, 0.06), (1.0, 2.0)])
def test_amplification_matches_the_characteristic_roots(cfl, viscous_number):
    assert ab2_amplification(cfl, viscous_number) == pytest.approx(
        _reference_amplification(cfl, viscous_number), rel=1e-12)


def test_inviscid_ab2_amplifies_by_a_quarter_of_the_fourth_power():
    # |g| = 1 + s^4 / 4 + O(s^6) at theta = pi / 2, the worst mode
    for cfl in (0.02, 0.05, 0.1):
        excess = ab2_amplification(cfl, 0.0) - 1.0
        assert excess == pytest.approx(0.25 * cfl ** 4, rel=0.03)


def _noisy_uniform_flow(convection, cfl, steps, n=32, seed=1):
    """Uniform flow (2, 1) with 1e-3 noise, nu = 1e-6; the largest deviation from the
    uniform flow before and after ``steps`` steps at ``cfl`` (inf if the CFL limit trips)."""
    layout = FVLayout([FVBlock("box", (0.0, 0.0), (1.0, 1.0), (n, n), PERIODIC)], nu=1e-6,
                      convection=convection)
    rng = np.random.default_rng(seed)
    layout.set_initial(velocity=lambda x, y: (2.0 + 1e-3 * rng.standard_normal(np.shape(x)),
                                              1.0 + 1e-3 * rng.standard_normal(np.shape(x))))

    def deviation():
        rt = layout.runtime(0)
        return max(np.abs(rt.u[1:-1, 1:-1] - 2.0).max(), np.abs(rt.v[1:-1, 1:-1] - 1.0).max())

    start = deviation()
    dt = cfl / (3.0 * n)
    try:
        for _ in range(steps):
            layout.step(dt)
    except ValueError:
        return start, math.inf, layout
    return start, deviation(), layout


def test_corrector_keeps_grid_scale_noise_bounded_where_ab2_lets_it_grow():
    start, ab2_end, _ = _noisy_uniform_flow("adams-bashforth", 0.9, 100)
    assert ab2_end > 10.0 * start
    start, corrected_end, layout = _noisy_uniform_flow("auto", 0.9, 100)
    assert layout.last_stats["convection_corrected"] == 1.0
    assert corrected_end <= start


def test_auto_leaves_viscous_steps_to_ab2_bit_for_bit():
    runs = []
    for convection in ("auto", "adams-bashforth"):
        layout = FVLayout([FVBlock("box", (0.0, 0.0), (1.0, 1.0), (16, 16), PERIODIC)], nu=0.1,
                          convection=convection)
        layout.set_initial(velocity=lambda x, y: (np.sin(2 * np.pi * y), np.sin(2 * np.pi * x)))
        for _ in range(5):
            layout.step(layout.stable_dt())
        assert layout.last_stats["convection_corrected"] == 0.0
        runs.append(layout.runtime(0).u.copy())
    assert np.array_equal(runs[0], runs[1])


def test_unknown_convection_scheme_is_refused():
    with pytest.raises(ValueError, match="convection"):
        FVLayout([FVBlock("box", (0.0, 0.0), (1.0, 1.0), (8, 8), PERIODIC)], nu=0.1, convection="rk3")
