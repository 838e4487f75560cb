"""All solvers' fields of a model in one axes (as the paper's fig. 20): the FV cells where
the FV computes, the SPH fluid particles where the SPH does, the interfaces outlined.

Works on any model's ``output_fields()`` (particle sets and grids, :mod:`hybrid.protocol`):
grids draw their active cells (``status`` 0) only, particle sets their fluid particles
(``kind`` 0). With the declared ``scene`` the FV cells inside an SPH region are left to the
SPH (each solver in its own region) and the regions' outlines are drawn.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from hybrid.output.plotting import pyplot, save_figure

FIELDS = ("speed", "u", "v", "p", "vorticity")


def _values(fields: dict[str, np.ndarray], field: str) -> np.ndarray:
    if field == "speed":
        return np.hypot(fields["u"], fields["v"])
    return np.asarray(fields[field], float)


def _sph_regions(scene: Any) -> list:
    return [r for r in getattr(scene, "regions", ()) if type(r).__name__ == "SPH"]


def grid_values(record: Any, field: str, sph_shapes: list) -> np.ndarray:
    """A grid's field on its active cells outside the SPH regions' shapes, NaN elsewhere."""
    xc, yc = np.meshgrid(record.x_centres, record.y_centres)
    values = _values(record.fields, field)
    status = record.fields.get("status")
    shown = np.isfinite(values) & (status == 0 if status is not None else True)
    for shape in sph_shapes:
        shown &= ~shape.contains(xc, yc)
    return np.where(shown, values, np.nan)


def draw_fields(model: Any, path: str | os.PathLike, scene: Any = None, field: str = "speed", *,
                limits: tuple[float, float] | None = None, cmap: str = "viridis") -> Path:
    """Write the figure of ``model``'s fields to ``path`` and return the path; ``field`` is
    one of :data:`FIELDS`. The colour range is the fields' own unless ``limits`` (low, high)
    fixes it (e.g. a symmetric range for the vorticity, whose peaks at a wall would leave the
    wake in one colour)."""
    if field not in FIELDS:
        raise ValueError(f"field={field!r} must be one of {FIELDS}")
    if limits is not None and not (len(limits) == 2 and np.all(np.isfinite(limits)) and limits[0] < limits[1]):
        raise ValueError(f"limits={limits!r} must be two finite values, low < high")
    outputs = model.output_fields()
    plt = pyplot()
    sph_shapes = [r.shape for r in _sph_regions(scene)]
    grids, particles = [], []
    for name, record in outputs.items():
        if hasattr(record, "x_centres"):
            grids.append((name, record, grid_values(record, field, sph_shapes)))
        else:
            kind = record.fields.get("kind")
            fluid = kind == 0 if kind is not None else np.ones(record.x.size, bool)
            particles.append((name, record.x[fluid], record.y[fluid], _values(record.fields, field)[fluid]))
    finite = [v[np.isfinite(v)] for _, _, v in grids] + [v for *_, v in particles]
    finite = [v for v in finite if v.size]
    low = min(float(v.min()) for v in finite) if finite else 0.0
    high = max(float(v.max()) for v in finite) if finite else 1.0
    if high <= low:
        high = low + 1.0
    if limits is not None:
        low, high = float(limits[0]), float(limits[1])
    figure, axes = plt.subplots(figsize=(9.0, 4.5))
    mappable = None
    for name, record, values in grids:
        x, y = record.x_centres, record.y_centres
        dx = float(x[1] - x[0]) if x.size > 1 else 1.0
        dy = float(y[1] - y[0]) if y.size > 1 else 1.0
        edges_x = np.concatenate([x - 0.5 * dx, [x[-1] + 0.5 * dx]])
        edges_y = np.concatenate([y - 0.5 * dy, [y[-1] + 0.5 * dy]])
        mappable = axes.pcolormesh(edges_x, edges_y, np.ma.masked_invalid(values), vmin=low, vmax=high,
                                   cmap=cmap, shading="flat")
    size = 4.0
    for name, x, y, values in particles:
        mappable = axes.scatter(x, y, c=values, s=size, vmin=low, vmax=high, cmap=cmap, linewidths=0)
    for region in _sph_regions(scene):
        x0, x1, y0, y1 = region.shape.bounds()
        axes.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k-", linewidth=1.0)
        axes.text(0.5 * (x0 + x1), y1, region.name, ha="center", va="bottom", fontsize=8)
    if mappable is not None:
        figure.colorbar(mappable, ax=axes, label=field)
    axes.set_aspect("equal")
    axes.set_xlabel("x")
    axes.set_ylabel("y")
    time = getattr(model, "time", None)
    axes.set_title(f"{field}" + (f" at t = {time:.4g}" if time is not None else ""))
    return save_figure(figure, path, dpi=120)
