"""A channel whose flow crosses the SPH-FV interfaces: Poiseuille flow, SPH in the middle.

Geometry (lengths in channel widths d = 1, speeds in the centre speed U0 = 1): a channel
periodic in x over ``[0, length]`` (default 3) between no-slip walls at y = 0 and y = 1,
driven by the body force ``f = 8 nu U0 / d^2`` (Re = U0 d / nu) and started from the steady
profile ``u = 4 U0 y (1 - y)``. The SPH region holds ``[sph_x0, sph_x1]`` (default the
middle third), the FV region the rest; particles and cells have the same spacing
``1 / cells_per_width``. Declared as a scene: the setup layer derives the two vertical
interfaces (the inflow one at ``sph_x0``, the outflow one at ``sph_x1``), their bands, the
FV fringe inside the SPH region and the coupling (:mod:`hybrid.setup.derive`), as it does
for any scene; ``examples/channel_sph_fv.py`` is the same flow as a user writes it.

The exchange's scheme is the coupling's (:class:`~hybrid.coupling.sph_fv.CoupledSPHFV`,
chosen from the flux through the bands). The exact solution is the steady profile, which is
also the start-up solution's limit (:class:`~hybrid.solutions.poiseuille.PoiseuilleStartup`).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid.cases.poiseuille import channel_viscous_options
from hybrid.coupling.sph_fv import CoupledSPHFV
from hybrid.setup import FV, SPH, BoundaryPart, Difference, Edge, Fluid, InitialState, NoSlip, Rectangle, Scene
from hybrid.solutions.poiseuille import PoiseuilleStartup


def _profile(exact: PoiseuilleStartup, y: np.ndarray) -> np.ndarray:
    """The steady profile between the walls, zero beyond them (where ghost cells ask)."""
    y = np.asarray(y, dtype=float)
    return np.where((y >= 0.0) & (y <= 1.0), exact.steady_velocity(np.clip(y, 0.0, 1.0)), 0.0)


def channel_scene(cells_per_width: int = 20, re: float = 20.0, *, length: float = 3.0,
                  sph_x0: float = 1.0, sph_x1: float = 2.0, shifting: bool = True,
                  time_coupling: str | None = None, **coupling: Any) -> Scene:
    """The channel as a scene (see the module docstring). ``coupling``: options of the SPH-FV
    pair (:data:`hybrid.setup.scene.SPH_FV_OPTIONS`), unset: the coupling's defaults."""
    if isinstance(cells_per_width, bool) or int(cells_per_width) != cells_per_width or cells_per_width < 8:
        raise ValueError(f"cells_per_width={cells_per_width!r} must be an integer >= 8")
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"re={re!r} must be a finite number > 0")
    if not (math.isfinite(length) and 0.0 < sph_x0 < sph_x1 < length):
        raise ValueError(f"sph_x0={sph_x0!r}, sph_x1={sph_x1!r} must satisfy 0 < sph_x0 < sph_x1 "
                         f"< length = {length!r}")
    exact = PoiseuilleStartup.from_reynolds(float(re), 1.0, 1.0)
    spacing = 1.0 / int(cells_per_width)
    domain = Rectangle((0.0, 0.0), (length, 1.0))
    slab = Rectangle((sph_x0, 0.0), (sph_x1, 1.0))
    options = dict(channel_viscous_options(exact.nu), shifting=bool(shifting))
    return Scene(
        domain=domain, periodic="x", name="channel-sph-fv",
        fluid=Fluid(re=float(re), body_force=(exact.body_force, 0.0),
                    initial=InitialState(velocity=lambda x, y: (_profile(exact, y), 0.0 * y))),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                    BoundaryPart("top", Edge(y=1.0), NoSlip())],
        regions=[SPH("sph", slab, spacing, options=options),
                 FV("fv", Difference(domain, slab), spacing)],
        time_coupling=time_coupling, coupling=coupling)


def make_channel_sph_fv(cells_per_width: int = 20, re: float = 20.0, **options: Any) -> CoupledSPHFV:
    """The coupled channel (see the module docstring; ``options`` as :func:`channel_scene`).

    The model carries ``exact`` (the Poiseuille solution) and ``layout_levels`` with the
    interface lines ``sph_x0``, ``sph_x1``, the FV fringe's ``fringe_x0``, ``fringe_x1``
    and the bands' ``band_width``, which the validation's flux lines and probes use.
    """
    scene = channel_scene(cells_per_width, re, **options)
    model = scene.build(parameters={"cells_per_width": cells_per_width, "re": re}).model
    model.exact = PoiseuilleStartup.from_reynolds(float(re), 1.0, 1.0)
    derived = model.layout_levels
    model.layout_levels = {"sph_x0": derived["sph_interface_left"], "sph_x1": derived["sph_interface_right"],
                           "fringe_x0": derived["fringe_left"], "fringe_x1": derived["fringe_right"],
                           "band_width": min(i.band_width for i in model.sph_bands.interfaces)}
    return model
