"""A channel periodic in x, walls at y = 0 and 1, driven to a Poiseuille profile of centre
speed 1 at Re = 20 and started from it: SPH in the middle third, FV in the rest, coupled
across the two vertical interfaces the flow crosses. Run: hybrid run examples/channel_sph_fv.py"""
from hybrid.setup import FV, SPH, BoundaryPart, Difference, Edge, Fluid, InitialState, NoSlip, Rectangle, Scene


def case(cells_per_width: int = 20, re: float = 20.0):
    """The coupled channel at ``cells_per_width`` particles and cells across it."""
    nu = 1.0 / re  # centre speed 1 and width 1 are the scales
    domain, slab = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    scene = Scene(
        domain=domain, periodic="x", name="channel-sph-fv",
        fluid=Fluid(re=re, body_force=(8.0 * nu, 0.0),
                    initial=InitialState(velocity=lambda x, y: (4.0 * y * (1.0 - y), 0.0 * y))),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                    BoundaryPart("top", Edge(y=1.0), NoSlip())],
        regions=[SPH("sph", slab, 1.0 / cells_per_width,
                     options={"shifting": True, "viscosity_form": "morris", "bulk_viscosity": 2.0 * nu,
                              "continuity_form": "renormalised"}),
                 FV("fv", Difference(domain, slab), 1.0 / cells_per_width)])
    return scene.build(parameters={"cells_per_width": cells_per_width, "re": re}, stop_time=2.0)
