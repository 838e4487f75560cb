"""A scene that cannot work is refused before any work, with a message that names the
region, the boundary and the number at fault."""
from __future__ import annotations

import dataclasses

import pytest

import hybrid.setup.derive as derive
from hybrid.setup import (FV, SPH, Body, BoundaryPart, Difference, Disc, Edge, Fluid, FreeSlip,
                          FreeSurface, InitialState, NoSlip, Outflow, Periodic, Rectangle, Scene,
                          SceneError)


@pytest.fixture(autouse=True)
def no_work(monkeypatch):
    """Any derivation (particles, settling, FV blocks) fails the test: the checks come first."""
    def refuse(scene):
        raise AssertionError("the derivation started before the scene was refused")

    monkeypatch.setattr(derive, "derive_model", refuse)


def wave(sph_level=-0.3, sph=None, fv=None, boundaries=None, **scene):
    """The coupled standing wave's scene at lambda/dx = 25 (SPH on top, FV below)."""
    sph = sph or SPH("sph", Rectangle((0.0, sph_level), (1.0, 0.0)), 1 / 25, band_margin=0.02)
    fv = fv or FV("fv", Rectangle((0.0, -0.5), (1.0, sph_level)), 1 / 25)
    boundaries = boundaries if boundaries is not None else [
        BoundaryPart("bottom", Edge(y=-0.5), FreeSlip()),
        BoundaryPart("surface", Edge(y=0.0), FreeSurface(excursion=0.02))]
    options = dict(domain=Rectangle((0.0, -0.5), (1.0, 0.0)), periodic="x", name="wave",
                   fluid=Fluid(nu=0.002, velocity_scale=0.05, gravity=(0.0, -1.0)),
                   boundaries=boundaries, regions=[sph, fv])
    options.update(scene)
    return Scene(**options)


def channel(slab=(1.0, 2.0), cells=20, **scene):
    """The periodic channel with SPH in a vertical slab, FV around it."""
    domain, block = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((slab[0], 0.0), (slab[1], 1.0))
    options = dict(domain=domain, periodic="x", name="channel",
                   fluid=Fluid(re=20.0, body_force=(0.4, 0.0)),
                   boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                               BoundaryPart("top", Edge(y=1.0), NoSlip())],
                   regions=[SPH("sph", block, 1 / cells), FV("fv", Difference(domain, block), 1 / cells)])
    options.update(scene)
    return Scene(**options)


def refused(scene_or_factory, *fragments):
    with pytest.raises(SceneError) as caught:
        scene = scene_or_factory() if callable(scene_or_factory) else scene_or_factory
        scene.build()
    message = str(caught.value)
    for fragment in fragments:
        assert fragment in message, message
    return message


def test_the_base_scenes_pass_every_check():
    wave().check()
    channel().check()


def test_regions_that_overlap_without_an_interface():
    refused(wave(sph=SPH("sph", Rectangle((0.0, -0.35), (1.0, 0.0)), 1 / 25)),
            "regions 'sph' and 'fv' overlap", "without an interface")


def test_a_band_outside_its_donors_region():
    """The left band, 1.6 wide, crosses the FV part (1.5 wide with the periodic seam) into
    the SPH region itself; a band that ends at a wall is only cut short, and allowed."""
    domain, block = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.5, 1.0))
    scene = channel(regions=[SPH("sph", block, 0.05, band_width=1.6), FV("fv", Difference(domain, block), 0.05)])
    refused(scene, "SPH region 'sph'", "interface 'left'", "width 1.6", "x = -0.6", "outside its donor 'fv'")
    wave(sph=SPH("sph", Rectangle((0.0, -0.3), (1.0, 0.0)), 1 / 25, band_width=0.3)).check()


def test_a_seeded_band_whose_frozen_layer_reaches_the_inflow():
    """A seeded band needs the frozen layer a kernel radius behind it where flow crosses:
    at D/dx = 10 the cylinder's band and frozen layer are 0.08 deep, so the box may start at
    x = 0.08 from the inflow, not at 0.05. Against a wall the cut is allowed."""
    from hybrid.cases.cylinder_channel import cylinder_scene

    refused(cylinder_scene(10, box=(0.05, 0.0, 0.40, 0.41)), "SPH region 'sph'", "interface 'left'",
            "band_width 0.04", "kernel radius, 0.04", "0.08 in all", "x = 0 ('inflow')", "x >= 0.08")
    cylinder_scene(10, box=(0.08, 0.0, 0.40, 0.41)).check()
    cylinder_scene(10, box=(0.08, 0.06, 0.40, 0.35)).check()
    wave(sph=SPH("sph", Rectangle((0.0, -0.3), (1.0, 0.0)), 1 / 25, band_width=0.3, manage_filling=True)).check()


def test_an_overlap_below_the_stable_minimum():
    refused(wave(fv=FV("fv", Rectangle((0.0, -0.5), (1.0, -0.3)), 1 / 25, overlap=0.05)),
            "FV region 'fv'", "overlap 0.08", "SPH region 'sph'", "stable minimum 0.13")


def test_a_region_too_thin_for_the_kernel():
    refused(wave(sph_level=-0.1), "SPH region 'sph' is 0.1154 thick", "interface 'lower'", "kernel radius (0.16)")


def test_an_fv_block_with_no_computed_cells():
    refused(wave(fv=FV("fv", Rectangle((0.0, -0.5), (1.0, -0.49)), 0.04),
                 sph=SPH("sph", Rectangle((0.0, -0.49), (1.0, 0.0)), 1 / 25)),
            "FV region 'fv' has no computed cell", "0.04", "1 by 0.01")


def test_an_sph_region_that_leaves_the_fv_no_room_for_both_overlaps():
    refused(channel(slab=(1.0, 1.4)), "FV region 'fv'", "SPH region 'sph' is too narrow",
            "x = 1.25 and 1.15")


def test_an_unknown_boundary_name():
    with pytest.raises(SceneError, match=r"unknown boundary 'botom'; the boundaries are \['bottom', 'surface'\]"):
        wave().boundary("botom")


def test_a_wall_on_a_periodic_side_is_inconsistent():
    boundaries = [BoundaryPart("bottom", Edge(y=-0.5), FreeSlip()),
                  BoundaryPart("surface", Edge(y=0.0), FreeSurface()),
                  BoundaryPart("left", Edge(x=0.0), NoSlip())]
    refused(wave(boundaries=boundaries), "boundary 'left'", "no-slip at x = 0", "periodic in x",
            "inconsistent periodicity")


def test_a_periodic_side_on_an_axis_that_is_not_periodic():
    boundaries = [BoundaryPart("floor", Edge(y=0.0), Periodic()), BoundaryPart("lid", Edge(y=1.0), NoSlip())]
    refused(channel(boundaries=boundaries), "boundary 'floor'", "periodic at y = 0", "not periodic in y")


def test_a_spacing_that_does_not_divide_the_period():
    refused(wave(sph=SPH("sph", Rectangle((0.0, -0.3), (1.0, 0.0)), 0.03)),
            "SPH region 'sph': dx=0.03", "period 1 along x", "33.33 spacings")


def test_a_free_surface_inside_an_fv_region():
    refused(Scene(domain=Rectangle((0.0, -0.5), (1.0, 0.0)), periodic="x", name="tank",
                  fluid=Fluid(nu=0.01, gravity=(0.0, -1.0)),
                  boundaries=[BoundaryPart("bottom", Edge(y=-0.5), FreeSlip()),
                              BoundaryPart("surface", Edge(y=0.0), FreeSurface())],
                  regions=[FV("water", Rectangle((0.0, -0.5), (1.0, 0.0)), 0.05)]),
            "FV region 'water' reaches the free surface 'surface' at y = 0")


def test_an_fv_block_reaching_into_the_surfaces_excursion():
    boundaries = [BoundaryPart("bottom", Edge(y=-0.5), FreeSlip()),
                  BoundaryPart("surface", Edge(y=0.0), FreeSurface(excursion=0.1))]
    refused(wave(boundaries=boundaries), "FV region 'fv'", "y = -0.06", "excursion (0.1)",
            "free surface 'surface'")


def test_a_side_without_a_condition():
    refused(wave(boundaries=[BoundaryPart("surface", Edge(y=0.0), FreeSurface())]),
            "the domain's bottom side (y = -0.5) has no boundary condition")


def test_a_boundary_off_the_outline():
    boundaries = [BoundaryPart("bottom", Edge(y=-0.5), FreeSlip()),
                  BoundaryPart("surface", Edge(y=0.3), FreeSurface())]
    refused(wave(boundaries=boundaries), "boundary 'surface'", "Edge(y=0.3) is not on the domain's outline")


def test_a_region_outside_the_domain():
    refused(wave(sph=SPH("sph", Rectangle((0.0, -0.3), (1.0, 0.2)), 1 / 25)),
            "region 'sph' reaches y = 0.2, outside the domain")


def test_fluid_that_belongs_to_no_region():
    refused(wave(fv=FV("fv", Rectangle((0.0, -0.5), (1.0, -0.4)), 1 / 25)),
            "belongs to no region")


def test_an_sph_region_on_a_periodic_seam():
    refused(channel(slab=(0.0, 1.0)), "SPH region 'sph' touches the periodic seam x = 0")


def test_two_fv_regions_are_not_derived():
    domain = Rectangle((0.0, 0.0), (3.0, 1.0))
    scene = channel(regions=[FV("a", Rectangle((0.0, 0.0), (1.5, 1.0)), 0.05),
                             FV("b", Rectangle((1.5, 0.0), (3.0, 1.0)), 0.05)])
    del domain
    refused(scene, "scene 'channel' has 0 SPH and 2 FV regions")


def test_a_body_inside_an_fv_region():
    boundaries = [BoundaryPart("bottom", Edge(y=0.0), NoSlip()), BoundaryPart("top", Edge(y=1.0), NoSlip()),
                  BoundaryPart("cylinder", Body(Disc((0.4, 0.5), 0.1)), NoSlip())]
    refused(channel(boundaries=boundaries), "FV region 'fv' holds the body 'cylinder'")


def test_an_unknown_time_coupling():
    refused(wave(time_coupling="implicit"), "time_coupling='implicit' must be one of")


def test_sph_against_an_outflow_side():
    scene = Scene(domain=Rectangle((0.0, 0.0), (2.0, 1.0)), fluid=Fluid(re=20.0), name="duct",
                  boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                              BoundaryPart("top", Edge(y=1.0), NoSlip()),
                              BoundaryPart("inlet", Edge(x=0.0), NoSlip()),
                              BoundaryPart("outlet", Edge(x=2.0), Outflow())],
                  regions=[SPH("sph", Rectangle((0.0, 0.0), (2.0, 1.0)), 0.05)])
    refused(scene, "SPH region 'sph' touches boundary 'outlet' (outflow)")


def test_a_refined_block_too_close_to_the_bottom():
    refused(wave(fv=FV("fv", Rectangle((0.0, -0.5), (1.0, -0.3)), 1 / 25, refinement=2)),
            "FV region 'fv': refinement=2: the fine block would start -4 coarse cells above the bottom")


def test_a_refined_block_across_vertical_interfaces():
    domain, block = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    refused(channel(regions=[SPH("sph", block, 0.05), FV("fv", Difference(domain, block), 0.05, refinement=2)]),
            "FV region 'fv': refinement=2 is derived for a horizontal SPH interface")


def test_declarations_refuse_bad_numbers_by_name():
    with pytest.raises(SceneError, match=r"SPH region 'sph': h_over_dx=1.2 is outside \[1.5, 3.0\]"):
        SPH("sph", Rectangle((0, 0), (1, 1)), 0.05, kernel="wendland_c4", h_over_dx=1.2)
    with pytest.raises(SceneError, match=r"Fluid: give exactly one of nu and re \(got nu=0.1, re=20\)"):
        Fluid(nu=0.1, re=20)
    with pytest.raises(SceneError, match=r"FV region 'fv': fringe_rows=0 must be an integer >= 1"):
        FV("fv", Rectangle((0, 0), (1, 1)), 0.1, fringe_rows=0)


def test_an_initial_velocity_of_the_wrong_shape():
    fluid = Fluid(re=20.0, initial=InitialState(velocity=lambda x, y: (x[:2], y)))
    refused(channel(fluid=fluid), "Fluid: the initial velocity returned", "for 3 points")


def test_the_scene_dataclasses_are_frozen():
    scene = wave()
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.name = "other"  # type: ignore[misc]


def _two_sph_wave(upper_dx: float, lower_dx: float, level: float = -0.25, **scene):
    return wave(sph=SPH("upper", Rectangle((0.0, level), (1.0, 0.0)), upper_dx, band_margin=0.02),
                fv=SPH("lower", Rectangle((0.0, -0.5), (1.0, level)), lower_dx, band_margin=0.02), **scene)


def test_two_sph_regions_whose_lattices_miss_each_other():
    # 1/20 puts a line at -0.25, 1/30 (rows of 1/30) puts the nearest at -0.2333 or -0.2667
    refused(_two_sph_wave(1 / 20, 1 / 30), "SPH regions 'upper' (dx=0.05) and 'lower' (dx=0.0333333): their "
                                           "lattices put the shared interface at y = -0.25 and y = -0.2")


def test_three_sph_regions_are_not_derived():
    scene = _two_sph_wave(1 / 20, 1 / 40)
    third = SPH("middle", Rectangle((0.0, -0.5), (1.0, -0.4)), 1 / 40)
    lower = SPH("lower", Rectangle((0.0, -0.4), (1.0, -0.25)), 1 / 40, band_margin=0.02)
    refused(dataclasses.replace(scene, regions=[scene.regions[0], lower, third]),
            "scene 'wave' has 3 SPH and 0 FV regions")


def test_unknown_coupling_options():
    with pytest.raises(SceneError, match=r"Scene: coupling has unknown options \['mls'\]"):
        _two_sph_wave(1 / 20, 1 / 40, coupling={"mls": 2})


def test_a_hole_that_does_not_cut_across_the_region():
    domain, box = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.2), (2.0, 0.8))
    refused(channel(regions=[SPH("outer", domain - box, 0.05), SPH("inner", box, 0.025)]),
            "SPH region 'outer': its shape is not a rectangle", "or a rectangle less a rectangle across it")


def _pentagon_scene(outside, band=0.05):
    from hybrid.setup import Polygon
    from hybrid.solutions.taylor_green import TaylorGreenSolution

    square = Rectangle((0.0, 0.0), (1.0, 1.0))
    pentagon = Polygon(((0.2, 0.2), (0.1, 0.6), (0.5, 0.9), (0.9, 0.6), (0.8, 0.2)))
    other = outside(square - pentagon, TaylorGreenSolution())
    return Scene(domain=square, periodic="xy", name="vortex", fluid=Fluid(nu=0.01),
                 regions=[SPH("vortex", pentagon, 1 / 20, band_width=band), other])


def test_a_polygon_sph_region_with_a_band_below_the_kernel_radius():
    from hybrid.setup import Analytic

    refused(_pentagon_scene(lambda shape, exact: Analytic("exact", shape, exact)),
            "SPH region 'vortex': band_width=0.05 is below the kernel radius 0.2")


def test_a_polygon_sph_region_next_to_an_fv_region():
    refused(_pentagon_scene(lambda shape, exact: FV("fv", shape, 0.05), band=0.25),
            "SPH region 'vortex': across its edge 0 lies FV region 'fv'", "to Analytic regions only")


def test_an_fv_region_in_the_hole_of_an_sph_region():
    domain, slab = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    refused(channel(regions=[SPH("outer", domain - slab, 0.05), FV("fv", slab, 0.05)]),
            "SPH region 'outer': its hole holds FV region 'fv'")


def test_unknown_body_walls():
    refused(lambda: channel(regions=[SPH("sph", Rectangle((1.0, 0.0), (2.0, 1.0)), 0.05, body_walls="rings")]),
            "SPH region 'sph': body_walls='rings' must be one of")


def test_fitted_body_walls_need_a_shape_that_offers_them():
    domain, block = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    boundaries = [BoundaryPart("bottom", Edge(y=0.0), NoSlip()), BoundaryPart("top", Edge(y=1.0), NoSlip()),
                  BoundaryPart("plate", Body(Rectangle((1.4, 0.4), (1.6, 0.6))), NoSlip())]
    refused(channel(boundaries=boundaries,
                    regions=[SPH("sph", block, 0.05, body_walls="fitted"), FV("fv", Difference(domain, block), 0.05)]),
            "body_walls='fitted'", "body 'plate' is a Rectangle")
