"""A packed band keeps its ghosts inside it, also where the domain's outline cuts off the
frozen layer that holds its far side (docs/decisions.md, "A packed ghost stays inside its
band")."""
from __future__ import annotations

import numpy as np

from hybrid.cases.cylinder_channel import make_cylinder_channel
from hybrid.sph.particles import ParticleKind


def test_a_band_whose_frozen_layer_is_cut_packs_without_pushing_ghosts_out():
    # D/dx = 10: band 0.04 deep, frozen layer another 0.04; from y0 = 0.06 the channel's
    # bottom wall leaves 0.02 of it, and no wall particles stand there
    model = make_cylinder_channel(10, 1.5, box=(0.08, 0.06, 0.40, 0.35)).model
    sph, bands = model.sph, model.sph_bands
    k = [i.name for i in bands.interfaces].index("lower")
    pa = sph.particles
    frozen = (pa.kind == ParticleKind.FROZEN) & (pa.owner == k)
    ghost = (pa.kind == ParticleKind.GHOST) & (pa.owner == k)
    assert 0 < frozen.sum() < ghost.sum()  # uncut, the frozen layer holds more (its corners)
    # a lack of a fifth of the band, seeded and packed as the filling check does
    rng = np.random.default_rng(3)
    lost = np.zeros(pa.n, bool)
    lost[rng.choice(np.flatnonzero(ghost), ghost.sum() // 5, replace=False)] = True
    pa.remove(lost)
    count = int(((pa.kind == ParticleKind.GHOST) & (pa.owner == k)).sum())
    bands._seed(sph, k, bands.records[k].initial_count - count)
    bands._pack(sph, k)
    ghost = (sph.particles.kind == ParticleKind.GHOST) & (sph.particles.owner == k)
    phi = bands.boundary_set.signed_distances(sph.particles.x[ghost], sph.particles.y[ghost])[:, k]
    assert np.all(phi < 0)
    assert np.all(phi > -bands.band_widths[k])
