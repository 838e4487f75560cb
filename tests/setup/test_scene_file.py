"""Scene files: named fields from the package's solutions, and bad files refused by name."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.setup import SceneError
from hybrid.setup.scene_file import load_case, load_scene
from hybrid.solutions.taylor_green import TaylorGreenSolution

VORTEX = """
name = "vortex"
periodic = "xy"
[domain]
rectangle = [[0.0, 0.0], [1.0, 1.0]]
[fluid]
re = 100.0
initial = { velocity = "taylor_green" }
[regions.sph]
solver = "sph"
rectangle = [[0.0, 0.0], [1.0, 1.0]]
dx = 0.0625
"""


def _file(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def test_a_named_initial_field_is_the_packages_solution(tmp_path):
    model = load_case(_file(tmp_path, VORTEX)).model
    pa = model.particles
    exact = TaylorGreenSolution(velocity=1.0, period=1.0, nu=0.01).sample(pa.x, pa.y, 0.0)
    np.testing.assert_allclose(pa.u, exact.u, atol=1e-15)
    np.testing.assert_allclose(pa.v, exact.v, atol=1e-15)


def test_an_unknown_boundary_name_is_refused(tmp_path):
    text = VORTEX.replace('periodic = "xy"', 'periodic = "x"') + '[boundaries]\nbotom = "no-slip"\n'
    with pytest.raises(SceneError, match=r"unknown boundary name 'botom': a boundary is a side of the domain"):
        load_scene(_file(tmp_path, text))


def test_an_unknown_field_and_an_unknown_override_are_refused(tmp_path):
    with pytest.raises(SceneError, match=r"fluid.initial.velocity: unknown velocity field 'vortex'; known: "):
        load_scene(_file(tmp_path, VORTEX.replace('"taylor_green"', '"vortex"')))
    with pytest.raises(SceneError, match=r"--set fluid.mu: no entry 'mu' there; the entries are: re"):
        load_scene(_file(tmp_path, VORTEX), {"fluid.mu": "1"})


def test_an_unreadable_or_invalid_file_is_refused(tmp_path):
    with pytest.raises(SceneError, match=r"cannot be read"):
        load_scene(tmp_path / "missing.toml")
    with pytest.raises(SceneError, match=r"is not valid TOML"):
        load_scene(_file(tmp_path, "name = "))


TWO_SPH = """
name = "shelf"
periodic = "x"
[coupling]
mls_order = 2
max_substeps = 8
[domain]
rectangle = [[0.0, 0.0], [1.0, 1.0]]
[fluid]
nu = 0.01
[boundaries]
bottom = "free-slip"
top = "free-slip"
[regions.coarse]
solver = "sph"
rectangle = [[0.0, 0.5], [1.0, 1.0]]
dx = 0.05
[regions.fine]
solver = "sph"
rectangle = [[0.0, 0.0], [1.0, 0.5]]
dx = 0.025
"""


def test_two_sph_regions_in_a_file_are_coupled_with_its_options(tmp_path):
    model = load_case(_file(tmp_path, TWO_SPH)).model
    assert model.names == ("coarse", "fine")
    assert (model.mls_order, model.max_substeps) == (2, 8)
    # each band reads the other region, at the shared line y = 0.5
    assert [i.source for i in model.coarse_bands.interfaces] == [model.fine_solution]
    assert [i.source for i in model.fine_bands.interfaces] == [model.coarse_solution]
    np.testing.assert_allclose(model.coarse_bands.interfaces[0].boundary.vertices[:, 1], 0.5)
    model.step(model.stable_dt())
    assert model.last_substeps >= 2  # the finer region sub-cycles
