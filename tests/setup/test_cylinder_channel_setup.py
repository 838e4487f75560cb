"""The Schäfer-Turek cylinder case as the setup layer derives it: an SPH region around the
cylinder (across the channel's height, two interfaces; or a closed box, four interfaces),
the cylinder a wall body in it, the FV cells inside it a hole fed by the SPH."""
import numpy as np
import pytest

from hybrid.cases.cylinder_channel import (CENTRE, CHANNEL_HEIGHT, CLOSED_BOX, DEFAULT_BOX, DIAMETER,
                                           make_cylinder_channel)
from hybrid.sph.particles import ParticleKind

D_OVER_DX = 10


@pytest.fixture(scope="module", params=[DEFAULT_BOX, CLOSED_BOX], ids=["strip", "closed"])
def built(request):
    return request.param, make_cylinder_channel(D_OVER_DX, box=request.param).model


def _interface_sides(box):
    x0, y0, x1, y1 = box
    sides = {"left": True, "right": True, "lower": y0 > 0, "upper": y1 < CHANNEL_HEIGHT}
    return sorted(name for name, inside in sides.items() if inside)


def test_particles_bands_and_body(built):
    box, model = built
    pa = model.sph.particles
    dx = DIAMETER / D_OVER_DX
    x0, y0, x1, y1 = box
    fluid = pa.kind == ParticleKind.FLUID
    # the fluid fills the box less the disc, one particle per dx^2
    area = (x1 - x0) * (y1 - y0) - np.pi * DIAMETER ** 2 / 4
    assert abs(fluid.sum() * dx * dx - area) < 0.03 * area
    assert np.all((pa.x[fluid] > x0) & (pa.x[fluid] < x1) & (pa.y[fluid] > y0) & (pa.y[fluid] < y1))
    # one band per side inside the channel, each with ghosts outside the box only
    bands = model.sph_bands
    assert sorted(i.name for i in bands.interfaces) == _interface_sides(box)
    ghost = pa.kind == ParticleKind.GHOST
    counts = np.bincount(pa.owner[ghost], minlength=len(bands.interfaces))
    assert np.all(counts > 0)
    outside = (pa.x[ghost] < x0) | (pa.x[ghost] > x1) | (pa.y[ghost] < y0) | (pa.y[ghost] > y1)
    assert outside.all()
    # the cylinder's wall particles: inside the disc, within a kernel radius of its outline
    wall = (pa.kind == ParticleKind.WALL) & (pa.y > 0) & (pa.y < CHANNEL_HEIGHT)  # not the channel's walls
    r = np.hypot(pa.x[wall] - CENTRE[0], pa.y[wall] - CENTRE[1])
    assert wall.sum() > 0 and np.all(r < DIAMETER / 2) and np.all(r > DIAMETER / 2 - model.sph.params.h * 2.01)
    assert "force_x_cylinder" in model.diagnostics()


def test_fv_hole_inside_the_box(built):
    box, model = built
    x0, y0, x1, y1 = box
    record = model.fv.output_fields()["fv"]
    counted = model.fv.counted_cells("fv")
    xc, yc = np.meshgrid(record.x_centres, record.y_centres)
    hole = ~counted
    assert hole.any()
    # every uncounted cell lies inside the box, clear of its sides by the overlap (> a kernel radius)
    radius = 2.0 * model.sph.params.h
    # (a side on a channel wall: the hole reaches the wall)
    low = y0 + radius if y0 > 0 else -1.0
    high = y1 - radius if y1 < CHANNEL_HEIGHT else 1.0
    assert np.all((xc[hole] > x0 + radius) & (xc[hole] < x1 - radius) & (yc[hole] > low) & (yc[hole] < high))
    # and the cylinder is in the hole: the FV computes no cell inside the body
    inside_body = np.hypot(xc - CENTRE[0], yc - CENTRE[1]) < DIAMETER / 2
    assert not np.any(counted & inside_body)


def test_first_steps_watch_quiet(built):
    box, model = built
    for _ in range(2):
        model.step(min(model.stable_dt(), 2e-3))
    loud = {k: w.value for k, w in model.watch().items() if not w.inside()}
    assert not loud
    assert np.isfinite(model.diagnostics()["mass_sph"])


@pytest.mark.parametrize("x_r, expected", [(0.33, 0.08), (0.30, 0.05)])
def test_the_recirculation_length_is_where_u_turns_positive_behind_the_cylinder(x_r, expected):
    """A velocity linear in x (which the MLS reproduces) that turns positive at ``x_r``."""
    from hybrid.cases.cylinder_channel import recirculation_length

    model = make_cylinder_channel(D_OVER_DX).model
    pa = model.sph.particles
    pa.u[:] = pa.x - x_r
    pa.v[:] = 0.0
    assert recirculation_length(model) == pytest.approx(expected, abs=1e-6)
    pa.u[:] = 1.0  # nowhere negative: no recirculation
    assert recirculation_length(model) == 0.0
    pa.u[:] = -1.0  # never positive again inside the region
    assert np.isnan(recirculation_length(model))


def test_a_longer_channel_moves_the_outflow_and_keeps_the_inflow():
    """``channel_length`` sets where the outflow stands: the FV grid reaches it, and the
    coupled step runs on the longer layout."""
    model = make_cylinder_channel(D_OVER_DX, um=1.5, channel_length=3.0, ramp_time=0.0).model
    record = model.fv.output_fields()["fv"]
    cell = DIAMETER / D_OVER_DX
    assert abs(record.x_centres[-1] + 0.5 * cell - 3.0) < 1e-9
    model.step(model.stable_dt())
    assert np.isfinite(model.diagnostics()["max_speed"])


@pytest.mark.parametrize("length", [0.5, 11.0, float("nan")])
def test_a_channel_length_out_of_range_is_refused(length):
    with pytest.raises(ValueError, match="channel_length"):
        make_cylinder_channel(D_OVER_DX, channel_length=length)


def test_the_outflow_takes_the_case_sponge_unless_told_otherwise():
    from hybrid.cases.cylinder_channel import CASE_OUTFLOW, cylinder_scene

    def outflow(**options):
        scene = cylinder_scene(D_OVER_DX, um=1.5, **options)
        return next(part.condition for part in scene.boundaries if part.name == "outflow")

    default = outflow()
    assert (default.sponge_length, default.sponge_rate) == (CASE_OUTFLOW["sponge_length"], CASE_OUTFLOW["sponge_rate"])
    bare = outflow(outflow={"sponge_length": 0.0, "sponge_rate": 0.0})
    assert (bare.sponge_length, bare.sponge_rate) == (0.0, 0.0)
    with pytest.raises(ValueError, match="unknown option"):
        outflow(outflow={"sponge": 1.0})
    with pytest.raises(ValueError, match="both positive"):
        outflow(outflow={"sponge_length": 0.0})


@pytest.mark.parametrize("um, c0_over_um", [(0.3, 15.0), (0.6, 15.0), (0.7, 20.0), (1.5, 20.0)])
def test_the_sound_speed_is_the_setup_layers_where_the_wake_is_steady_and_faster_where_it_sheds(um, c0_over_um):
    """15 Um (ten times the velocity scale 1.5 Um) up to Re = 45 (Um = 0.675), 20 Um from
    there on; a c0 given wins."""
    from hybrid.cases.cylinder_channel import cylinder_scene
    from hybrid.setup.sph_part import sound_speed

    def c0(**options):
        scene = cylinder_scene(D_OVER_DX, um=um, **options)
        return sound_speed(scene, next(region for region in scene.regions if region.name == "sph"))

    assert c0() == pytest.approx(c0_over_um * um, rel=1e-12)
    assert c0(c0=25.0 * um) == pytest.approx(25.0 * um, rel=1e-12)
