"""Every example in examples/ builds at a small size and runs a few steps, and each shows
what it should (the channel holds its profile, the cavity stays divergence-free, the
cylinder's flow is symmetric about the channel's axis); the TOML channel is the Python one."""
from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

from hybrid.setup.scene_file import load_case
from hybrid.simulation.case import Case

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _case(name: str, **parameters) -> Case:
    case = runpy.run_path(str(EXAMPLES / name))["case"](**parameters)
    assert isinstance(case, Case)
    assert case.scene is not None and parameters.items() <= case.parameters.items()
    return case


def _run(model, steps: int) -> None:
    for _ in range(steps):
        model.step(model.stable_dt())


def test_every_example_is_tested():
    tested = {"channel_sph_fv.py", "channel_sph_fv.toml", "cavity_fv.py", "cylinder_channel_sph.py",
              "standing_wave_sph_fv.toml"}
    assert {p.name for p in EXAMPLES.iterdir() if p.suffix in (".py", ".toml")} == tested


def test_the_channel_example_is_declared_in_at_most_25_lines():
    assert len((EXAMPLES / "channel_sph_fv.py").read_text().splitlines()) <= 25


def test_the_coupled_channel_holds_its_poiseuille_profile_and_its_bands_seed():
    model = _case("channel_sph_fv.py", cells_per_width=20).model
    start = model.diagnostics()
    _run(model, 4)
    end = model.diagnostics()
    # the steady profile is the exact solution: its energy holds to the solvers' error
    assert end["kinetic_energy"] == pytest.approx(start["kinetic_energy"], rel=0.02)
    assert end["max_speed"] == pytest.approx(1.0, abs=0.03)
    bands = {s["name"]: s for s in model.sph_bands.summary()}
    assert set(bands) == {"left", "right"}
    # the flow enters the slab on the left: that band loses particles to the fluid and is refilled
    assert bands["left"]["to_fluid"] > 0 and bands["left"]["seeded"] > 0
    assert bands["right"]["removed"] > 0


def test_the_toml_channel_is_the_python_channel():
    from_python = _case("channel_sph_fv.py", cells_per_width=20).model
    from_file = load_case(EXAMPLES / "channel_sph_fv.toml").model
    assert from_file.sph.particles.n == from_python.sph.particles.n
    assert [b.shape for b in from_file.fv.blocks] == [b.shape for b in from_python.fv.blocks]
    dt = from_python.stable_dt()
    from_python.step(dt)
    from_file.step(dt)
    a, b = from_python.state_arrays(), from_file.state_arrays()
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-14, err_msg=key)


def test_the_toml_file_takes_overrides_by_dotted_key():
    case = load_case(EXAMPLES / "channel_sph_fv.toml", {"fluid.re": "40", "regions.sph.dx": "0.04"})
    assert case.parameters["fluid.re"] == 40
    assert case.model.sph.params.dx == 0.04
    assert case.model.sph.params.nu == pytest.approx(1.0 / 40)


def test_the_cavity_stays_divergence_free_and_spins_up():
    model = _case("cavity_fv.py", cells=16).model
    _run(model, 5)
    diagnostics = model.diagnostics()
    assert diagnostics["max_div"] < 1e-10
    assert diagnostics["kinetic_energy"] > 0


def test_the_cylinder_flow_is_symmetric_about_the_channel_axis():
    model = _case("cylinder_channel_sph.py", cells_per_width=10).model
    pa = model.particles
    walls = pa.kind == 1
    inside_disc = np.hypot(pa.x - 1.0, pa.y - 0.5) < 0.15
    assert np.count_nonzero(walls & inside_disc) > 0  # the body's wall particles
    _run(model, 5)
    diagnostics = model.diagnostics()
    assert diagnostics["momentum_x"] > 0
    assert abs(diagnostics["momentum_y"]) < 1e-6 * diagnostics["momentum_x"]


def test_the_toml_standing_wave_is_the_built_in_coupled_wave():
    """The scene file declares what make_standing_wave_fv(25, 500) builds: the same model,
    step for step, and its energy is the potential start's, rho0 g A^2 lambda / 4."""
    from hybrid.cases.standing_wave_fv import make_standing_wave_fv

    from_file = load_case(EXAMPLES / "standing_wave_sph_fv.toml").model
    built_in = make_standing_wave_fv(25, 500.0)
    assert from_file.diagnostics()["kinetic_energy"] == pytest.approx(0.01 ** 2 / 4, rel=0.02)
    for _ in range(2):
        a, b = built_in.state_arrays(), from_file.state_arrays()
        assert sorted(a) == sorted(b)
        for key in a:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-14, err_msg=key)
        dt = built_in.stable_dt()
        built_in.step(dt)
        from_file.step(dt)


def test_readme_shows_the_channel_example_verbatim():
    readme = (EXAMPLES.parent / "README.md").read_text()
    section = readme[readme.index("## Your own case"):]
    block = section[section.index("```python\n") + len("```python\n"):section.index("```\n", section.index("```python\n") + 10)]
    assert block == (EXAMPLES / "channel_sph_fv.py").read_text()
