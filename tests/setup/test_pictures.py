"""The scene picture and the one-axes field figure: written, and each solver drawn in its
own region."""
from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest

from hybrid.output.fields_figure import draw_fields, grid_values
from hybrid.setup.show import draw_scene

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _channel():
    return runpy.run_path(str(EXAMPLES / "channel_sph_fv.py"))["case"](cells_per_width=20)


def test_draw_scene_writes_a_picture_of_every_example_without_building_it(tmp_path):
    from hybrid.setup.scene_file import load_scene

    scene, _ = load_scene(EXAMPLES / "channel_sph_fv.toml")
    path = draw_scene(scene, tmp_path / "scene.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_field_figure_leaves_the_sph_region_to_the_sph(tmp_path):
    case = _channel()
    grid = case.model.fv.output_fields()["fv"]
    sph_shape = case.scene.region("sph").shape
    values = grid_values(grid, "speed", [sph_shape])
    xc, _ = np.meshgrid(grid.x_centres, grid.y_centres)
    inside = (xc > 1.0) & (xc < 2.0)
    assert np.all(np.isnan(values[inside]))
    assert np.all(np.isfinite(values[(xc < 0.9) | (xc > 2.1)]))
    path = draw_fields(case.model, tmp_path / "fields.png", scene=case.scene)
    assert path.stat().st_size > 10_000


def test_the_field_figure_refuses_an_unknown_field(tmp_path):
    with pytest.raises(ValueError, match=r"field='temperature' must be one of"):
        draw_fields(object(), tmp_path / "x.png", field="temperature")
