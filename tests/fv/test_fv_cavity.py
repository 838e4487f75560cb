"""Lid-driven cavity at Re = 100 on a coarse grid against Ghia, Ghia & Shin (1982)."""
import pytest

from hybrid.cases.cavity import GHIA_EXTREMA, cavity_layout, centreline_extrema, run_to_steady

# Ghia's Re = 100 centreline extrema (u min -0.21090; v +0.17527, -0.24533 at their grid
# points) differ from grid-converged values by up to 1.5 %; on 32^2 the second-order
# discretisation error of the extrema is about 2 % (32^2 against 128^2 in
# validation/fv_cavity.py). 3 % covers both with little room for anything else.
BOUND = 0.03
GHIA_RE100_V = {"vmax": 0.17527, "vmin": -0.24533}


@pytest.mark.slow
def test_re100_on_32_cells_matches_ghia_within_the_coarse_grid_error():
    layout = cavity_layout(32, 100.0)
    run = run_to_steady(layout, tol=1e-5, max_steps=20_000, dt=0.5 / 32, check_every=20)
    assert run.converged
    extrema = centreline_extrema(layout)
    references = {"umin": GHIA_EXTREMA[100]["umin"], **GHIA_RE100_V}
    for name, reference in references.items():
        location, value = extrema[name]
        assert abs(value - reference) <= BOUND * abs(reference), (name, value, reference)
    assert extrema["umin"][0] == pytest.approx(0.4531, abs=0.03)
    assert layout.diagnostics()["max_div"] < 1e-6
