"""The two-domain channel builder as it was before the setup layer (commit 308f3ca), kept as
the reference its rebuild must reproduce (tests/setup/test_poiseuille_setup.py)."""

from __future__ import annotations

import math

import numpy as np

from _legacy_poiseuille import legacy_make_poiseuille as make_poiseuille
from hybrid.cases.poiseuille import channel_viscous_options
from hybrid.solutions.poiseuille import PoiseuilleStartup
from hybrid.coupling.sph_sph import DEFAULT_REFIT_SHIFT, CoupledSPH
from hybrid.interfaces.bands import Interface, InterfaceBands
from hybrid.interfaces.geometry import Boundary
from hybrid.sph.model import SPHModel, SPHParameters
from hybrid.sph.neighbours import Box
from hybrid.sph.particles import ParticleKind, Particles

CHANNEL_LENGTH = 2.0
SLAB_CENTRE = 1.0
SLAB_WIDTH = 1.0  # Table II's slab [0.5, 1.5]
MACH_FACTOR = 10.0
# Particle shifting in both domains, as in the single channel. With the plain continuity
# sum it made the pair worse (row A, t* <= 20: mean U 0.89 / std V 0.0027 without shifting;
# 0.87 / 0.0040 with it in the outer domain only, 0.83 / 0.0066 in the inner only, 0.69 /
# 0.023 in both); with the renormalised continuity (CONTINUITY_FORM) and second-order
# ghosts it takes row A's std V from 0.0043 to 0.00027 (mean U 1.007 -> 0.993).
SHIFTING = True
# The ghosts take the other domain's field by second-order MLS (``--mls-order``): the
# first-order fit smooths the parabolic profile by (sigma^2 / 2) u'' (sigma^2 the kernel's
# second moment per direction), 0.7 % of the centre speed at d/dx = 25, and the slow ghost
# bands hold the channel back. Both fixes together (this and CONTINUITY_FORM), over
# 5 < t* < 20, mean U / std V:
#   row A  plain + first order 0.892 / 0.0027, plain + second 0.996 / 0.0034,
#          renormalised + first 0.942 / 0.0046, renormalised + second 1.007 / 0.0043;
#   row B  plain + first 0.997 / 0.0023, plain + second 1.044 / 0.0024 (climbing with the
#          density), renormalised + second 1.026 / 0.0034.
# Only the last puts both rows' mean U within the paper's; the noise grows with it.
MLS_ORDER = 2
# Both domains integrate density with the renormalised velocity divergence
# (SPHParameters.continuity_form): with the plain sum the disordered particles the bands
# seed and pass on read the shear as compression, and the mean density of both domains
# climbed 1.1 % by t* = 5 (row A), so the pressure ramped up along each domain.
CONTINUITY_FORM = "renormalised"


def slab_range(d_over_dx_outer: int, width: float = SLAB_WIDTH) -> tuple[float, float]:
    """The slab of ``width`` centred at x = 1 ([0.5, 1.5] by default) moved to the nearest
    lines between columns of the outer lattice."""
    dx = 1.0 / d_over_dx_outer
    return tuple(round(x / dx) * dx for x in (SLAB_CENTRE - 0.5 * width, SLAB_CENTRE + 0.5 * width))


def make_inner_channel(d_over_dx: int, re: float, x_range: tuple[float, float],
               continuity_form: str = "renormalised") -> SPHModel:
    """The inner channel slab: fluid over x_range plus room for the bands and frozen layers
    on both sides, no-slip walls under all of it, fluid at rest."""
    exact = PoiseuilleStartup.from_reynolds(re, 1.0, 1.0)
    dx = 1.0 / d_over_dx
    params = SPHParameters(dx=dx, c0=MACH_FACTOR * 1.0, velocity_scale=1.0, nu=exact.nu,
                           gravity=(exact.body_force, 0.0), box=Box(),
                           shifting=SHIFTING, continuity_form=continuity_form,
                           **channel_viscous_options(exact.nu))
    radius = params.radius
    margin = int(math.ceil(2 * radius / dx - 1e-9))  # band (width R) and frozen layer (R)
    columns = int(round((x_range[1] - x_range[0]) / dx))
    xs = x_range[0] + (np.arange(-margin, columns + margin) + 0.5) * dx
    ys = (np.arange(d_over_dx) + 0.5) * dx
    layers = int(math.ceil(radius / dx - 1e-9))
    wall_ys = np.concatenate([-(np.arange(layers) + 0.5) * dx, 1.0 + (np.arange(layers) + 0.5) * dx])
    fx, fy = (a.ravel() for a in np.meshgrid(xs, ys))
    wx, wy = (a.ravel() for a in np.meshgrid(xs, wall_ys))
    n = fx.size + wx.size
    kind = np.concatenate([np.full(fx.size, int(ParticleKind.FLUID), np.int8),
                           np.full(wx.size, int(ParticleKind.WALL), np.int8)])
    particles = Particles.from_arrays(x=np.concatenate([fx, wx]), y=np.concatenate([fy, wy]),
                                      rho=np.full(n, params.rho0), m=np.full(n, params.rho0 * dx * dx),
                                      kind=kind)
    model = SPHModel(particles, params)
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


def legacy_make_poiseuille_pair(d_outer: int, d_inner: int, re: float = 20.0, fill_threshold: float = 0.03,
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
    inner = make_inner_channel(d_inner, re, (x0, x1), continuity_form)
    exact = outer.exact  # zero at t = 0: the bands' values until the coupling takes over
    outer_band = outer.params.radius
    inner_band = inner.params.radius
    outer_interfaces = [
        # fluid on the right of the direction of travel: left of x0 walking down, right of x1 up
        Interface(Boundary([(x0, 1.0), (x0, 0.0)]), exact, outer_band, fill_threshold=fill_threshold,
                  seed_region=(x0, x1, 0.0, 1.0), name="slab_left"),
        Interface(Boundary([(x1, 0.0), (x1, 1.0)]), exact, outer_band, fill_threshold=fill_threshold,
                  seed_region=(x0, x1, 0.0, 1.0), name="slab_right"),
    ]
    outer_bands = InterfaceBands(outer, outer_interfaces)
    reach = 2 * inner_band + inner.params.dx
    inner_interfaces = [
        Interface(Boundary([(x0, 0.0), (x0, 1.0)]), exact, inner_band, fill_threshold=fill_threshold,
                  seed_region=(x0 - reach, x1 + reach, 0.0, 1.0), name="inflow"),
        Interface(Boundary([(x1, 1.0), (x1, 0.0)]), exact, inner_band, fill_threshold=fill_threshold,
                  seed_region=(x0 - reach, x1 + reach, 0.0, 1.0), name="outflow"),
    ]
    inner_bands = InterfaceBands(inner, inner_interfaces,
                                 lattice_origin=(x0 + 0.5 * inner.params.dx, 0.5 * inner.params.dx))
    return CoupledSPH(outer, inner, outer_bands, inner_bands, names=("outer", "inner"),
                      mls_order=mls_order, refit_shift=refit_shift)
