"""What the setup layer derives from a scene: bands from the kernel, the overlap rule, the
FV fringe and the hole an SPH region cuts, which bands seed, the sound speed, the split of
the diagnostics; and an SPH layer under an FV region (the interface the other way up)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.fv.topology import CELL_ACTIVE, CELL_EXTERNAL
from hybrid.setup import (FV, SPH, BoundaryPart, Difference, Edge, Fluid, InitialState, NoSlip,
                          Rectangle, Scene)
from hybrid.setup.sph_part import sound_speed
from hybrid.sph.particles import ParticleKind


def profile(x, y):
    return 4.0 * y * (1.0 - y), 0.0 * y


def channel(sph_rect, fv_shape, cells=20, **sph_options):
    return Scene(domain=Rectangle((0.0, 0.0), (3.0, 1.0)), periodic="x", name="channel",
                 fluid=Fluid(re=20.0, body_force=(0.4, 0.0), initial=InitialState(velocity=profile)),
                 boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                             BoundaryPart("top", Edge(y=1.0), NoSlip())],
                 regions=[SPH("sph", sph_rect, 1.0 / cells, **sph_options), FV("fv", fv_shape, 1.0 / cells)])


def test_a_vertical_slab_cuts_a_hole_in_one_periodic_block_past_the_overlap():
    domain, slab = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    model = channel(slab, Difference(domain, slab)).build().model
    (block,) = model.fv.blocks
    assert block.shape == (60, 20) and block.periodic_x
    radius = model.sph.params.radius  # 0.2: the overlap is R + one cell = 5 cells (> 0.13)
    assert model.layout_levels["fringe_left"] == pytest.approx(1.0 + radius + 0.05)
    assert model.layout_levels["fringe_right"] == pytest.approx(2.0 - radius - 0.05)
    status = model.fv.topology("fv").cells.status[1:-1, 1:-1]
    xc = (np.arange(60) + 0.5) * 0.05
    active_columns = np.flatnonzero((status == CELL_ACTIVE).all(axis=0))
    assert xc[active_columns].max() > 2.7 and set(xc[active_columns]) & {1.025, 1.225}
    # past the fringe lines the cells are external (the hole; only those next to active
    # cells are sampled), and none is computed
    external = np.flatnonzero((status == CELL_EXTERNAL).all(axis=0))
    assert xc[external] == pytest.approx(np.arange(1.275, 1.73, 0.05))
    assert not np.any(status[:, (xc > 1.25) & (xc < 1.75)] == CELL_ACTIVE)
    # both bands one kernel radius wide, crossed by the flow: refilled
    assert [(i.name, i.band_width, i.manage_filling) for i in model.sph_bands.interfaces] == \
        [("left", radius, True), ("right", radius, True)]


def test_the_diagnostics_split_at_the_sph_region():
    domain, slab = Rectangle((0.0, 0.0), (3.0, 1.0)), Rectangle((1.0, 0.0), (2.0, 1.0))
    model = channel(slab, Difference(domain, slab), cells=20).build().model
    d = model.diagnostics()
    # the SPH counts its fluid inside the slab (the profile's energy, 16/30 / 2 per length,
    # on the lattice), the FV its computed cells outside it
    assert d["kinetic_energy_sph"] == pytest.approx(0.5 * 16.0 / 30.0, rel=0.005)
    grid = model.fv.output_fields()["fv"]
    xc, _ = np.meshgrid(grid.x_centres, grid.y_centres)
    counted = model.fv.counted_cells("fv") & ((xc < 1.0) | (xc > 2.0))
    speed2 = grid.fields["u"] ** 2 + grid.fields["v"] ** 2
    assert d["kinetic_energy_fv"] == pytest.approx(0.5 * float(np.sum(speed2[counted])) * 0.05 * 0.05, rel=1e-12)
    assert d["kinetic_energy"] == pytest.approx(d["kinetic_energy_sph"] + d["kinetic_energy_fv"], rel=1e-12)


def test_an_sph_layer_under_an_fv_region_is_coupled_the_other_way_up():
    model = channel(Rectangle((0.0, 0.0), (3.0, 0.5)), Rectangle((0.0, 0.5), (3.0, 1.0))).build().model
    (block,) = model.fv.blocks
    # the FV counts its cells from the lid down: overlap 5 cells below the interface, one fringe row
    assert block.y0 + block.size[1] == pytest.approx(1.0)
    assert model.layout_levels["fringe_level"] == pytest.approx(0.5 - 0.25)
    assert block.y0 == pytest.approx(0.5 - 0.25 - 0.05)
    (band,) = model.sph_bands.interfaces
    assert band.name == "upper" and not band.manage_filling  # spans the period: no net flux
    start = model.diagnostics()["kinetic_energy"]
    for _ in range(3):
        model.step(model.stable_dt())
    assert model.diagnostics()["kinetic_energy"] == pytest.approx(start, rel=0.02)


def test_the_sound_speed_comes_from_the_depth_the_sph_holds():
    wave = Scene(domain=Rectangle((0.0, -0.5), (1.0, 0.0)), periodic="x",
                 fluid=Fluid(nu=1e-3, velocity_scale=0.05, gravity=(0.0, -1.0)),
                 boundaries=[BoundaryPart("bottom", Edge(y=-0.5), NoSlip())],
                 regions=[SPH("sph", Rectangle((0.0, -0.3), (1.0, 0.0)), 0.04, band_margin=0.02)])
    region = wave.regions[0]
    depth = 0.3 + region.radius + 0.02
    assert sound_speed(wave, region) == pytest.approx(10.0 * math.sqrt(depth))


def test_wall_layers_cover_the_kernel_radius():
    scene = Scene(domain=Rectangle((0.0, 0.0), (1.0, 1.0)), periodic="x", fluid=Fluid(re=10.0),
                  boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                              BoundaryPart("top", Edge(y=1.0), NoSlip())],
                  regions=[SPH("sph", Rectangle((0.0, 0.0), (1.0, 1.0)), 0.1)])
    model = scene.build().model
    pa = model.particles
    walls = pa.kind == ParticleKind.WALL
    layers = math.ceil(model.params.radius / 0.1 - 1e-9)
    assert np.count_nonzero(walls) == 2 * layers * 10
    assert pa.y[walls].min() == pytest.approx(-(layers - 0.5) * 0.1)


def test_an_fv_duct_takes_a_velocity_inflow_and_an_outflow_side():
    from hybrid.setup import Outflow, Velocity

    scene = Scene(domain=Rectangle((0.0, 0.0), (2.0, 1.0)), fluid=Fluid(re=20.0), name="duct",
                  boundaries=[BoundaryPart("bottom", Edge(y=0.0), NoSlip()),
                              BoundaryPart("top", Edge(y=1.0), NoSlip()),
                              BoundaryPart("inlet", Edge(x=0.0), Velocity(lambda x, y, t: (4.0 * y * (1.0 - y), 0.0))),
                              BoundaryPart("outlet", Edge(x=2.0), Outflow())],
                  regions=[FV("duct", Rectangle((0.0, 0.0), (2.0, 1.0)), 0.1)])
    model = scene.build().model
    (block,) = model.blocks
    assert block.bc["right"].kind == "outflow" and block.bc["left"].kind == "velocity"
    for _ in range(3):
        model.step(model.stable_dt())
    assert model.diagnostics()["max_div"] < 1e-10
