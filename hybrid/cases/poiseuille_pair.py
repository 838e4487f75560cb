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
"""
from __future__ import annotations

import math


from hybrid.cases.poiseuille import channel_viscous_options, make_poiseuille
from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.coupling.sph_sph import DEFAULT_REFIT_SHIFT, CoupledSPH
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.setup import SPH, Analytic, BoundaryPart, Edge, Fluid, NoSlip, Outflow, Rectangle, Scene, Velocity
from hybrid.sph.kernels import get_kernel
from hybrid.sph.model import SPHModel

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


def make_inner_channel(d_over_dx: int, re: float, x_range: tuple[float, float],
                       continuity_form: str = "renormalised", fill_threshold: float = 0.03) -> SPHModel:
    """The inner channel slab: fluid over x_range plus room for the bands and frozen layers
    on both sides, no-slip walls under all of it, fluid at rest; its bands ("inflow",
    "outflow") are attached, fed by analytic regions until the coupling feeds them."""
    exact = PoiseuilleStartup.from_reynolds(re, 1.0, 1.0)
    dx = 1.0 / d_over_dx
    radius = get_kernel("wendland_c2").radius(2.0 * dx)
    margin = int(math.ceil(2 * radius / dx - 1e-9)) * dx  # band (width R) and frozen layer (R)
    x0, x1 = x_range
    domain = Rectangle((x0 - margin, 0.0), (x1 + margin, 1.0))
    scene = Scene(
        domain=domain, name="poiseuille-inner", fluid=Fluid(nu=exact.nu, body_force=(exact.body_force, 0.0)),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()), BoundaryPart("top", Edge(y=1.0), NoSlip()),
                    BoundaryPart("upstream", Edge(x=x0 - margin), Velocity(lambda x, y, t: (exact.velocity(y, t), 0.0))),
                    BoundaryPart("downstream", Edge(x=x1 + margin), Outflow())],
        regions=[SPH("inner", Rectangle((x0, 0.0), (x1, 1.0)), dx, band_width=radius, c0=MACH_FACTOR * 1.0,
                     fill_threshold=fill_threshold,
                     options={"shifting": SHIFTING, "continuity_form": continuity_form,
                              **channel_viscous_options(exact.nu)}),
                 # zero at t = 0: the bands' values until the coupling hands them the outer domain
                 Analytic("inflow", Rectangle((x0 - margin, 0.0), (x0, 1.0)), exact),
                 Analytic("outflow", Rectangle((x1, 0.0), (x1 + margin, 1.0)), exact)])
    model = scene.build().model
    model.exact = exact
    return model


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
    ``("outer", "inner")``. Table II's rows: (25, 25), (50, 50), (50, 100), (50, 200).

    ``fill_threshold``: the bands' count threshold for seeding and packing; ``mls_order``,
    ``continuity_form``: see :data:`MLS_ORDER` and :data:`CONTINUITY_FORM` for why these
    defaults; ``refit_shift``: :class:`~hybrid.coupling.sph_sph.CoupledSPH`'s. A slab too narrow for the outer bands raises ``ValueError`` (see
    :func:`slab_width_problem`).
    """
    x0, x1 = slab_range(d_outer, slab_width)
    outer, _ = make_poiseuille(d_outer, re, shifting=SHIFTING, continuity_form=continuity_form)
    problem = slab_width_problem(outer.params, d_outer, slab_width)
    if problem:
        raise ValueError(problem)
    inner = make_inner_channel(d_inner, re, (x0, x1), continuity_form, fill_threshold)
    exact = outer.exact  # zero at t = 0: the bands' values until the coupling takes over
    outer_band = outer.params.radius
    outer_interfaces = [
        # fluid on the right of the direction of travel: left of x0 walking down, right of x1 up
        Interface(Boundary([(x0, 1.0), (x0, 0.0)]), exact, outer_band, fill_threshold=fill_threshold,
                  seed_region=(x0, x1, 0.0, 1.0), name="slab_left"),
        Interface(Boundary([(x1, 0.0), (x1, 1.0)]), exact, outer_band, fill_threshold=fill_threshold,
                  seed_region=(x0, x1, 0.0, 1.0), name="slab_right"),
    ]
    outer_bands = InterfaceBands(outer, outer_interfaces)
    inner_bands = next(b for b in inner.boundaries if isinstance(b, InterfaceBands))
    return CoupledSPH(outer, inner, outer_bands, inner_bands, names=("outer", "inner"),
                      mls_order=mls_order, refit_shift=refit_shift)
