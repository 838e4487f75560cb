"""The picture of a declared scene before any run: regions coloured by solver, the
boundaries labelled with their conditions, the interfaces with their bands and frozen
layers, the FV blocks with their fringe lines and the hole an SPH region cuts in them.

Drawn from the declaration and :mod:`hybrid.setup.plan` alone (no particle is made and no
solver built), so it is cheap and shows a scene the checks refuse as far as it can be
drawn.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hybrid.setup import plan
from hybrid.setup.scene import FV, SPH, Analytic, Scene
from hybrid.output.plotting import pyplot, save_figure

COLOURS = {SPH: "#4c72b0", FV: "#dd8452", Analytic: "#55a868"}


def _fill_shape(axes, shape, colour: str, alpha: float, box) -> None:
    x0, x1, y0, y1 = shape.bounds()
    x0, x1, y0, y1 = max(x0, box.x0), min(x1, box.x1), max(y0, box.y0), min(y1, box.y1)
    n = 200
    xs, ys = np.linspace(x0, x1, n), np.linspace(y0, y1, max(2, int(n * (y1 - y0) / max(x1 - x0, 1e-300))))
    gx, gy = np.meshgrid(xs, ys)
    inside = shape.contains(gx, gy).astype(float)
    axes.contourf(gx, gy, inside, levels=[0.5, 1.5], colors=[colour], alpha=alpha)


def _deepest_point(shape, box) -> tuple[float, float]:
    """The point of ``shape`` (within the domain) farthest from its outline: where its label
    goes."""
    from scipy.ndimage import distance_transform_edt

    xs = np.linspace(box.x0, box.x1, 121)
    ys = np.linspace(box.y0, box.y1, 121)
    gx, gy = np.meshgrid(xs, ys)
    inside = np.pad(shape.contains(gx, gy), 1)
    depth = distance_transform_edt(inside)[1:-1, 1:-1]
    j, i = np.unravel_index(int(np.argmax(depth)), depth.shape)
    return float(xs[i]), float(ys[j])


def draw_scene(scene: Scene, path: str | os.PathLike) -> Path:
    """Write the picture of ``scene`` to ``path`` (PNG, PDF, SVG by suffix) and return it."""
    plt = pyplot()
    box = scene.box
    width, height = box.x1 - box.x0, box.y1 - box.y0
    figure, axes = plt.subplots(figsize=(min(12.0, 3.0 + 7.0 * width / max(width, height)),
                                         min(9.0, 2.5 + 6.0 * height / max(width, height))))
    for region in scene.regions:
        colour = COLOURS[type(region)]
        _fill_shape(axes, region.shape, colour, 0.35, box)
        label = f"{region.name} ({type(region).__name__})"
        inside_x, inside_y = _deepest_point(region.shape, box)
        axes.text(inside_x, inside_y, label, ha="center", va="center", fontsize=9, color="k",
                  bbox=dict(facecolor="white", alpha=0.6, edgecolor="none"))
    axes.plot([box.x0, box.x1, box.x1, box.x0, box.x0], [box.y0, box.y0, box.y1, box.y1, box.y0], "k-", lw=1.5)
    for side in plan.SIDES:
        condition = plan.side_condition(scene, side)
        parts = plan.domain_side_parts(scene, side)
        text = (parts[0].name + ": " if parts else "") + (condition.kind if condition else "(none)")
        value = plan.side_value(box, side)
        if side in ("bottom", "top"):
            axes.text(0.5 * (box.x0 + box.x1), value, text, ha="center", va="top" if side == "bottom" else "bottom",
                      fontsize=8)
        else:
            axes.text(value, 0.5 * (box.y0 + box.y1), text, ha="right" if side == "left" else "left",
                      va="center", rotation=90, fontsize=8)
    for part in plan.bodies(scene):
        _fill_shape(axes, part.where.shape, "0.4", 0.9, box)
        x0, x1, y0, y1 = part.where.shape.bounds()
        axes.text(0.5 * (x0 + x1), y1, f"{part.name}: {part.condition.kind}", ha="center", va="bottom", fontsize=8)
    for region in plan.sph_regions(scene):
        _draw_interfaces(axes, scene, region)
    axes.set_xlim(box.x0 - 0.08 * width, box.x1 + 0.08 * width)
    axes.set_ylim(box.y0 - 0.1 * height, box.y1 + 0.1 * height)
    axes.set_aspect("equal")
    axes.set_title(f"scene {scene.name!r}" + (f", periodic in {scene.periodic}" if scene.periodic else ""))
    return save_figure(figure, path, dpi=120)


def _draw_interfaces(axes, scene: Scene, region: SPH) -> None:
    from matplotlib.patches import Rectangle as Patch

    try:
        rect = plan.snapped_rectangle(scene, region)
        edges = plan.region_edges(scene, region, rect)
    except ValueError:
        return
    band, radius = region.band, region.radius
    for edge in edges:
        if not edge.is_interface:
            continue
        a, b = edge.span
        ox, oy = plan.OUTWARD[edge.side]
        name = plan.INTERFACE_NAMES[edge.side]
        box = scene.box
        low, high = (box.y0, box.y1) if edge.side in ("bottom", "top") else (box.x0, box.x1)
        sign = oy if edge.side in ("bottom", "top") else ox

        def strip(inner: float, outer: float) -> tuple[float, float]:
            """The strip from ``inner`` to ``outer`` beyond the line, cut at the domain."""
            ends = sorted((edge.value + sign * inner, edge.value + sign * outer))
            return max(ends[0], low), min(ends[1], high)

        patches = []
        for (start, end), hatch in ((strip(0.0, band), "///"), (strip(band, band + radius), "..")):
            if end <= start:
                continue
            if edge.side in ("bottom", "top"):
                patches.append(Patch((a, start), b - a, end - start, hatch=hatch))
            else:
                patches.append(Patch((start, a), end - start, b - a, hatch=hatch))
        if edge.side in ("bottom", "top"):
            axes.plot([a, b], [edge.value, edge.value], "k-", lw=2.0)
            axes.text(a, edge.value, f" interface {name}: {region.name} | {edge.neighbour}", fontsize=7, va="bottom")
        else:
            axes.plot([edge.value, edge.value], [a, b], "k-", lw=2.0)
            axes.text(edge.value, b, f"{name}", fontsize=7, ha="center", va="bottom")
        for patch in patches:
            patch.set(facecolor="none", edgecolor="#4c72b0", lw=0.5)
            axes.add_patch(patch)
        neighbour = scene.region(edge.neighbour)
        if isinstance(neighbour, FV):
            _draw_fv_reach(axes, scene, neighbour, region, rect, edges)


def _draw_fv_reach(axes, scene: Scene, fv: FV, sph: SPH, rect, edges) -> None:
    from hybrid.setup.fv_part import fv_axis_plan
    from hybrid.setup.sph_part import SPHPart

    part = SPHPart(sph, None, None, rect, edges, plan.lattice_of(scene, sph.dx))  # type: ignore[arg-type]
    try:
        px, py = fv_axis_plan(scene, fv, part, "x"), fv_axis_plan(scene, fv, part, "y")
    except ValueError:
        return
    x0, y0 = px.start, py.start
    axes.plot([x0, x0 + px.length, x0 + px.length, x0, x0], [y0, y0, y0 + py.length, y0 + py.length, y0],
              color="#dd8452", ls="-", lw=1.0)
    for direction, line in py.fringe_lines:
        axes.plot([rect.x0, rect.x1], [line, line], color="#dd8452", ls="--", lw=1.2)
        axes.text(rect.x1, line, " FV fringe", fontsize=7, va="center", color="#dd8452")
    lines = [line for _, line in px.fringe_lines]
    for line in lines:
        axes.plot([line, line], [rect.y0, rect.y1], color="#dd8452", ls="--", lw=1.2)
    if len(lines) == 2:
        from matplotlib.patches import Rectangle as Patch

        hole = Patch((min(lines), rect.y0), abs(lines[1] - lines[0]), rect.y1 - rect.y0, facecolor="none",
                     edgecolor="#dd8452", hatch="xx", lw=0.5)
        axes.add_patch(hole)
        axes.text(0.5 * sum(lines), rect.y0, "FV hole (fringe at its edge)", fontsize=7, ha="center",
                  va="bottom", color="#dd8452")
