"""A cylinder in a periodic channel, SPH alone: no-slip walls at y = 0 and 1 and around the
disc, the flow driven from rest by a body force (Re = 20 on the channel's width and the
speed the force would give without the cylinder). Run: hybrid run examples/cylinder_channel_sph.py"""
from hybrid.setup import SPH, Body, BoundaryPart, Disc, Edge, Fluid, NoSlip, Rectangle, Scene


def case(cells_per_width: int = 20, re: float = 20.0):
    """The channel and its cylinder at ``cells_per_width`` particles across the channel."""
    nu = 1.0 / re
    scene = Scene(
        domain=Rectangle((0.0, 0.0), (2.0, 1.0)), periodic="x", name="cylinder-channel-sph",
        fluid=Fluid(re=re, body_force=(8.0 * nu, 0.0)),
        boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                    BoundaryPart("top", Edge(y=1.0), NoSlip()),
                    BoundaryPart("cylinder", Body(Disc((1.0, 0.5), 0.15)), NoSlip())],
        regions=[SPH("water", Rectangle((0.0, 0.0), (2.0, 1.0)), 1.0 / cells_per_width,
                     options={"shifting": True, "viscosity_form": "morris", "bulk_viscosity": 2.0 * nu})])
    return scene.build(parameters={"cells_per_width": cells_per_width, "re": re}, stop_time=5.0)
