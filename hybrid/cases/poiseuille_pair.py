"""The periodic channel of :func:`hybrid.cases.poiseuille.make_poiseuille` with a finer SPH
domain inside it, coupled both ways (paper section V-B, figures 14-16, Table II).

Geometry (lengths in d, speeds in U0): the outer domain is the periodic channel (x in
[0, 2], no-slip walls at y = 0 and y = 1). The inner domain is the full-height slab of
``slab_width`` centred at x = 1 ([0.5, 1.5] by default, moved to the nearest lines of the
outer lattice: [0.48, 1.52] at d/dx = 25), with its own no-slip wall particles at its own
spacing. Two vertical interface lines bound each domain: the outer's bands (width R_outer)
lie inside the slab and carry the inner field, the inner's bands (width R_inner) lie
outside it and carry the outer field (:class:`hybrid.coupling.sph_sph.CoupledSPH`; the
inner domain sub-cycles). The flow crosses the lines, so removal, seeding and packing are
on in every band. ``validation/poiseuille_two_domains.py`` runs Table II with it.

The pair is one scene of two SPH regions (the outer one the channel less the slab), from
which :mod:`hybrid.setup.derive` derives the bands, their feeds and the sub-cycling.
"""
from __future__ import annotations

import math


import numpy as np

from hybrid.cases.poiseuille import channel_viscous_options
from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.coupling.sph_sph import DEFAULT_REFIT_SHIFT, CoupledSPH
from hybrid.setup import SPH, BoundaryPart, Edge, Fluid, NoSlip, Rectangle, Scene
from hybrid.sph.kernels import get_kernel

CHANNEL_LENGTH = 2.0
SLAB_CENTRE = 1.0
SLAB_WIDTH = 1.0  # Table II's slab [0.5, 1.5]
MACH_FACTOR = 10.0
# Particle shifting in both domains, as in the single channel. With the plain continuity
# sum it made the pair worse; with the renormalised continuity (CONTINUITY_FORM) and
# second-order ghosts it removes the transverse noise (see docs/decisions.md, "The
# two-domain channel: renormalised continuity, second-order ghosts, shifting").
SHIFTING = True
# The ghosts take the other domain's field by second-order MLS (``--mls-order``): the
# first-order fit smooths the parabolic profile by (sigma^2 / 2) u'' (sigma^2 the kernel's
# second moment per direction), and the slow ghost bands hold the channel back. Only this
# and CONTINUITY_FORM together put both rows' mean U within the paper's (validation/
# RESULTS.md, "Poiseuille with a second SPH domain inside", the continuity / MLS table).
MLS_ORDER = 2
# Both domains integrate density with the renormalised velocity divergence
# (SPHParameters.continuity_form): with the plain sum the disordered particles the bands
# seed and pass on read the shear as compression, and the mean density of both domains
# climbs, so the pressure ramps up along each domain (see docs/decisions.md, "The
# two-domain channel: renormalised continuity, second-order ghosts, shifting").
CONTINUITY_FORM = "renormalised"


def slab_range(d_over_dx_outer: int, width: float = SLAB_WIDTH) -> tuple[float, float]:
    """The slab of ``width`` centred at x = 1 ([0.5, 1.5] by default) moved to the nearest
    lines between columns of the outer lattice."""
    dx = 1.0 / d_over_dx_outer
    return tuple(round(x / dx) * dx for x in (SLAB_CENTRE - 0.5 * width, SLAB_CENTRE + 0.5 * width))


def slab_width_problem(outer_params, d_outer: int, slab_width: float) -> str | None:
    """Why a slab of ``slab_width`` does not fit the outer domain of ``outer_params`` (None if
    it does): the outer domain's two bands (a kernel radius each) lie inside the slab, with
    room between them."""
    x0, x1 = slab_range(d_outer, slab_width)
    least = 2.0 * outer_params.radius + 2.0 * outer_params.dx
    if x1 - x0 >= least:
        return None
    return (f"slab_width={slab_width:g}: the slab must span at least two outer kernel radii and "
            f"two spacings ({least:g}) at d/dx = {d_outer}")


def make_poiseuille_pair(d_outer: int, d_inner: int, re: float = 20.0, fill_threshold: float = 0.03,
                         mls_order: int = MLS_ORDER, continuity_form: str = CONTINUITY_FORM,
                         slab_width: float = SLAB_WIDTH,
                         refit_shift: float = DEFAULT_REFIT_SHIFT) -> CoupledSPH:
    """The channel at d/dx = ``d_outer`` with the slab at d/dx = ``d_inner`` inside, both at
    rest (module docstring), as a :class:`~hybrid.coupling.sph_sph.CoupledSPH` named
    ``("outer", "inner")``: one scene of two SPH regions, the outer the periodic channel less
    the slab, the inner the slab. Table II's rows: (25, 25), (50, 50), (50, 100), (50, 200).

    ``fill_threshold``: the bands' count threshold for seeding and packing; ``mls_order``,
    ``continuity_form``: see :data:`MLS_ORDER` and :data:`CONTINUITY_FORM` for why these
    defaults; ``refit_shift``: :class:`~hybrid.coupling.sph_sph.CoupledSPH`'s. A slab too narrow for the outer bands raises ``ValueError`` (see
    :func:`slab_width_problem`).
    """
    for label, value in (("d_outer", d_outer), ("d_inner", d_inner)):
        if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 8):
            raise ValueError(f"{label}={value!r} must be an integer >= 8")
    if not (math.isfinite(re) and re > 0):
        raise ValueError(f"re={re} must be > 0")
    x0, x1 = slab_range(d_outer, slab_width)
    exact = PoiseuilleStartup.from_reynolds(re, 1.0, 1.0)
    channel, slab = Rectangle((0.0, 0.0), (CHANNEL_LENGTH, 1.0)), Rectangle((x0, 0.0), (x1, 1.0))
    options = {**channel_viscous_options(exact.nu), "shifting": SHIFTING, "continuity_form": continuity_form}
    regions = []
    for name, shape, resolution in (("outer", channel - slab, d_outer), ("inner", slab, d_inner)):
        dx = 1.0 / resolution
        radius = get_kernel("wendland_c2").radius(2.0 * dx)
        regions.append(SPH(name, shape, dx, band_width=radius, c0=MACH_FACTOR * 1.0,
                           fill_threshold=fill_threshold, options=options))
    problem = slab_width_problem(regions[0], d_outer, slab_width)
    if problem:
        raise ValueError(problem)
    scene = Scene(domain=channel, periodic="x", name="poiseuille-pair", regions=regions,
                  boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()), BoundaryPart("top", Edge(y=1.0), NoSlip())],
                  fluid=Fluid(nu=exact.nu, velocity_scale=1.0, length_scale=1.0, body_force=(exact.body_force, 0.0)),
                  coupling={"mls_order": mls_order, "refit_shift": refit_shift})
    coupled = scene.build().model
    coupled.coarse.exact = coupled.fine.exact = exact
    coupled.scene = scene  # what `hybrid show` draws
    return coupled
