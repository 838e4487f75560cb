"""Scene files: a :class:`~hybrid.setup.scene.Scene` written in TOML (read by the standard
library's ``tomllib``), with analytic fields named from the package's solutions.

Layout (``examples/channel_sph_fv.toml`` is a complete one)::

    name = "channel"            # the case's name
    periodic = "x"              # "", "x", "y" or "xy"
    stop_time = 2.0             # optional default stop time
    time_coupling = "extrapolated"  # optional; absent: chosen by the coupling
    [coupling] mls_order, max_substeps, ... (two SPH regions: CoupledSPH's options)
    [domain]   rectangle = [[x0, y0], [x1, y1]]
    [fluid]    rho0, nu or re, velocity_scale, length_scale, gravity, body_force
    [fluid.initial]  velocity = "<field name>" (table with `name` and its parameters, or
                     "rest"); pressure = "hydrostatic"; settle_time, settle_damping
    [boundaries]  <side> = "<condition>"  (side: bottom, top, left, right)
                  or [boundaries.<name>] side = ... | body = {disc = {centre, radius}} ...,
                  condition = "no-slip" | "free-slip" | "free-surface" | "outflow" | "periodic",
                  excursion (free surface), pressure, sponge_length, sponge_rate (outflow)
    [regions.<name>]  solver = "sph" | "fv" | "analytic"; the shape (rectangle = ...,
                  disc = {centre, radius}, polygon = [[x, y], ...]) or rest = true (the
                  domain minus the other regions); then the region's own fields
                  (sph: dx, kernel, h_over_dx, band_margin, ..., [options]; fv: cell_size,
                  overlap, fringe_rows, ...; analytic: solution = "<field name>" or a table)

``overrides`` ("key=value" from ``--set``) replace entries by dotted path
(``fluid.re=40``, ``regions.sph.dx=0.025``); the value is read as a TOML value (a bare word
as a string).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from hybrid.setup.scene import (FV, SPH, Analytic, Body, BoundaryPart, Edge, Fluid, FreeSlip,
                                FreeSurface, InitialState, NoSlip, Outflow, Periodic, Scene,
                                SceneError)
from hybrid.setup.shapes import Difference, Disc, Polygon, Rectangle, Shape, Union

SIDES = ("bottom", "top", "left", "right")
CONDITIONS = {"no-slip": NoSlip, "free-slip": FreeSlip, "free-surface": FreeSurface,
              "outflow": Outflow, "periodic": Periodic}


# -- named fields ---------------------------------------------------------------------------
def _poiseuille_profile(scene_box: Rectangle, fluid: Mapping[str, Any], centre_speed: float | None = None):
    """The steady channel profile ``u = 4 U s (1 - s)``, s across the domain's height."""
    speed = float(fluid.get("velocity_scale", 1.0)) if centre_speed is None else float(centre_speed)
    y0, height = scene_box.y0, scene_box.y1 - scene_box.y0

    def velocity(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = (np.asarray(y, float) - y0) / height
        return 4.0 * speed * s * (1.0 - s), np.zeros_like(s)

    return velocity


def _viscosity(fluid: Mapping[str, Any]) -> float:
    if fluid.get("nu") is not None:
        return float(fluid["nu"])
    return float(fluid.get("velocity_scale", 1.0)) * float(fluid.get("length_scale", 1.0)) / float(fluid["re"])


def _taylor_green(scene_box: Rectangle, fluid: Mapping[str, Any], **parameters: Any):
    """The decaying Taylor-Green vortex over the domain's width
    (:class:`~hybrid.solutions.taylor_green.TaylorGreenSolution`)."""
    from hybrid.solutions.taylor_green import TaylorGreenSolution

    parameters.setdefault("velocity", float(fluid.get("velocity_scale", 1.0)))
    parameters.setdefault("period", scene_box.x1 - scene_box.x0)
    return TaylorGreenSolution(nu=_viscosity(fluid), rho0=float(fluid.get("rho0", 1.0)),
                               x0=scene_box.x0, y0=scene_box.y0, **parameters)


def _poiseuille_startup(scene_box: Rectangle, fluid: Mapping[str, Any], **parameters: Any):
    """The start-up channel flow between the domain's walls
    (:class:`~hybrid.solutions.poiseuille.PoiseuilleStartup`)."""
    from hybrid.solutions.poiseuille import PoiseuilleStartup

    width = scene_box.y1 - scene_box.y0
    speed = float(parameters.pop("centre_speed", fluid.get("velocity_scale", 1.0)))
    return PoiseuilleStartup.from_reynolds(speed * width / _viscosity(fluid), speed, width, **parameters)


def _linear(scene_box: Rectangle, fluid: Mapping[str, Any], **parameters: Any):
    """A field linear in x and y (:class:`~hybrid.solutions.analytic.LinearField`)."""
    from hybrid.solutions.analytic import LinearField

    return LinearField(**parameters)


def _standing_wave(scene_box: Rectangle, fluid: Mapping[str, Any], amplitude: float = 0.01):
    """The standing wave's potential-flow start under a surface at the domain's top, one
    wavelength the domain's width
    (:func:`~hybrid.solutions.standing_wave_theory.standing_wave_initial_velocity`)."""
    from hybrid.solutions.standing_wave_theory import standing_wave_initial_velocity

    gravity = -float((fluid.get("gravity") or (0.0, -1.0))[1])
    depth, wavelength = scene_box.y1 - scene_box.y0, scene_box.x1 - scene_box.x0

    def velocity(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return standing_wave_initial_velocity(np.asarray(x, float) - scene_box.x0, np.asarray(y, float) - scene_box.y1,
                                              depth, wavelength, gravity, amplitude)

    return velocity


VELOCITY_FIELDS: dict[str, Callable[..., Any]] = {
    "poiseuille": _poiseuille_profile,
    "taylor_green": lambda box, fluid, **p: (lambda x, y: _taylor_green(box, fluid, **p).sample(x, y, 0.0)[1:]),
    "standing_wave": _standing_wave,
}
"""Initial velocity fields by name: each ``(domain, fluid table, **parameters)`` -> ``(x, y) -> (u, v)``."""

SOLUTIONS: dict[str, Callable[..., Any]] = {
    "taylor_green": _taylor_green,
    "poiseuille_startup": _poiseuille_startup,
    "linear": _linear,
}
"""Analytic solutions by name: each ``(domain, fluid table, **parameters)`` -> ExternalSolution."""


def _named(kind: str, table: Mapping[str, Callable[..., Any]], entry: Any, where: str,
           box: Rectangle, fluid: Mapping[str, Any]) -> Any:
    if isinstance(entry, str):
        name, parameters = entry, {}
    elif isinstance(entry, Mapping) and isinstance(entry.get("name"), str):
        parameters = {k: v for k, v in entry.items() if k != "name"}
        name = entry["name"]
    else:
        raise SceneError(f"{where}: {entry!r} must be a {kind} name or a table with `name`")
    if name not in table:
        raise SceneError(f"{where}: unknown {kind} {name!r}; known: {sorted(table)}")
    try:
        return table[name](box, fluid, **parameters)
    except TypeError as error:
        raise SceneError(f"{where}: {kind} {name!r}: {error}") from None


# -- the file -------------------------------------------------------------------------------
def _pair(value: Any, where: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2):
        raise SceneError(f"{where}={value!r} must be two numbers [x, y]")
    return float(value[0]), float(value[1])


def _shape(table: Mapping[str, Any], where: str) -> Shape | None:
    shapes = []
    if "rectangle" in table:
        corners = table["rectangle"]
        if not (isinstance(corners, list) and len(corners) == 2):
            raise SceneError(f"{where}.rectangle={corners!r} must be [[x0, y0], [x1, y1]]")
        shapes.append(Rectangle(_pair(corners[0], f"{where}.rectangle[0]"), _pair(corners[1], f"{where}.rectangle[1]")))
    if "disc" in table:
        disc = table["disc"]
        shapes.append(Disc(_pair(disc.get("centre"), f"{where}.disc.centre"), float(disc.get("radius", math.nan))))
    if "polygon" in table:
        shapes.append(Polygon(tuple(_pair(p, f"{where}.polygon") for p in table["polygon"])))
    if len(shapes) > 1:
        return Union(tuple(shapes))
    return shapes[0] if shapes else None


def _boundaries(data: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """(name, place, condition) of each entry of [boundaries]; sides resolved later."""
    parts = []
    for name, entry in data.items():
        where = f"boundaries.{name}"
        table = {"condition": entry} if isinstance(entry, str) else dict(entry)
        if name in SIDES and "body" not in table:
            table.setdefault("side", name)  # [boundaries.right] is the right side
        condition_name = table.pop("condition", None)
        if condition_name not in CONDITIONS:
            raise SceneError(f"{where}: condition={condition_name!r} must be one of {sorted(CONDITIONS)}")
        cls = CONDITIONS[condition_name]
        settings = {k: table.pop(k) for k in ("excursion", "pressure", "sponge_length", "sponge_rate")
                    if k in table}
        try:
            condition = cls(**settings)
        except TypeError:
            raise SceneError(f"{where}: condition {condition_name!r} takes none of {sorted(settings)}") from None
        if "body" in table:
            shape = _shape(table.pop("body"), f"{where}.body")
            place: Edge | Body = Body(shape)
        else:
            side = table.pop("side", None)
            if side not in SIDES:
                raise SceneError(f"unknown boundary name {name!r}: a boundary is a side of the domain "
                                 f"{SIDES} or a table with `side` or `body`")
            place = ("side", side)  # resolved against the domain below
        if table:
            raise SceneError(f"{where}: unknown keys {sorted(table)}")
        parts.append((name, place, condition))
    return parts


def _resolve_sides(parts, domain: Rectangle) -> list[BoundaryPart]:
    values = {"bottom": ("y", domain.y0), "top": ("y", domain.y1), "left": ("x", domain.x0), "right": ("x", domain.x1)}
    resolved = []
    for name, place, condition in parts:
        if isinstance(place, tuple):
            axis, value = values[place[1]]
            place = Edge(**{axis: value})
        resolved.append(BoundaryPart(name, place, condition))
    return resolved


def _fluid(data: Mapping[str, Any], domain: Rectangle) -> Fluid:
    table = dict(data)
    initial = dict(table.pop("initial", {}))
    velocity = initial.pop("velocity", "rest")
    velocity_field = None if velocity == "rest" else _named("velocity field", VELOCITY_FIELDS, velocity,
                                                            "fluid.initial.velocity", domain, data)
    pressure = initial.pop("pressure", "hydrostatic")
    state = InitialState(velocity=velocity_field, pressure=pressure, **initial)
    for key in ("gravity", "body_force"):
        if key in table:
            table[key] = _pair(table[key], f"fluid.{key}")
    try:
        return Fluid(initial=state, **table)
    except TypeError as error:
        raise SceneError(f"fluid: {error}") from None


def _regions(data: Mapping[str, Any], domain: Rectangle, fluid: Mapping[str, Any]) -> list:
    shapes: dict[str, Shape | None] = {}
    for name, table in data.items():
        shapes[name] = _shape(table, f"regions.{name}")
        if shapes[name] is None and not table.get("rest"):
            raise SceneError(f"regions.{name}: give its shape (rectangle, disc, polygon) or rest = true")
    regions = []
    for name, entry in data.items():
        table = {k: v for k, v in entry.items() if k not in ("rectangle", "disc", "polygon", "rest")}
        shape = shapes[name]
        if shape is None:
            others = [s for n, s in shapes.items() if n != name and s is not None]
            shape = domain
            for other in others:
                shape = Difference(shape, other)
        solver = table.pop("solver", None)
        try:
            if solver == "sph":
                regions.append(SPH(name, shape, **table))
            elif solver == "fv":
                regions.append(FV(name, shape, **table))
            elif solver == "analytic":
                solution = _named("solution", SOLUTIONS, table.pop("solution", None), f"regions.{name}.solution",
                                  domain, fluid)
                regions.append(Analytic(name, shape, solution, **table))
            else:
                raise SceneError(f"regions.{name}: solver={solver!r} must be 'sph', 'fv' or 'analytic'")
        except TypeError as error:
            raise SceneError(f"regions.{name}: {error}") from None
    return regions


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(data: dict[str, Any], overrides: Mapping[str, str] | None) -> dict[str, Any]:
    """``data`` with each dotted ``key`` of ``overrides`` replaced (it must exist)."""
    for key, text in (overrides or {}).items():
        node = data
        path = key.split(".")
        for depth, part in enumerate(path[:-1]):
            if not isinstance(node.get(part), dict):
                raise SceneError(f"--set {key}: the scene file has no table {'.'.join(path[:depth + 1])!r}")
            node = node[part]
        if path[-1] not in node:
            known = ", ".join(sorted(k for k, v in node.items() if not isinstance(v, dict)))
            raise SceneError(f"--set {key}: no entry {path[-1]!r} there; the entries are: {known}")
        node[path[-1]] = _parse_value(text) if isinstance(text, str) else text
    return data


def flat_parameters(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Every scalar entry of the file by dotted key (what ``--set`` can change)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(flat_parameters(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def load_scene(path: str | Path, overrides: Mapping[str, str] | None = None) -> tuple[Scene, dict[str, Any]]:
    """The scene of a TOML file and the file's entries after ``overrides``."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as error:
        raise SceneError(f"scene file {str(path)!r} cannot be read ({error.strerror or error})") from None
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"scene file {str(path)!r} is not valid TOML: {error}") from None
    data = apply_overrides(data, overrides)
    table = dict(data)
    unknown = set(table) - {"name", "periodic", "stop_time", "time_coupling", "coupling", "domain", "fluid",
                            "boundaries", "regions"}
    if unknown:
        raise SceneError(f"scene file {str(path)!r}: unknown top-level keys {sorted(unknown)}")
    domain = _shape(table.get("domain", {}), "domain")
    if not isinstance(domain, Rectangle):
        raise SceneError(f"scene file {str(path)!r}: [domain] must give rectangle = [[x0, y0], [x1, y1]]")
    parts = _resolve_sides(_boundaries(table.get("boundaries", {})), domain)
    fluid = _fluid(table.get("fluid", {}), domain)
    regions = _regions(table.get("regions", {}), domain, table.get("fluid", {}))
    scene = Scene(domain=domain, fluid=fluid, regions=tuple(regions), boundaries=tuple(parts),
                  periodic=str(table.get("periodic", "")), name=str(table.get("name", path.stem)),
                  time_coupling=(None if table.get("time_coupling") is None else str(table["time_coupling"])),
                  coupling=dict(table.get("coupling", {})))
    return scene, data


def load_case(path: str | Path, overrides: Mapping[str, str] | None = None):
    """The :class:`~hybrid.simulation.case.Case` of a TOML scene file (module docstring)."""
    scene, data = load_scene(path, overrides)
    stop_time = data.get("stop_time")
    return scene.build(parameters=flat_parameters(data), stop_time=None if stop_time is None else float(stop_time))
