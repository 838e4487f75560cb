"""The iterated exchange's residual over the entries the SPH read (``coupling_norm="rms"``):
the entries are the FV arrays' stencil around the points the ghosts sampled, in the order of
the exchange vector; the root mean square of the scaled residual over them is held against
the tolerance. Checked on a single block (the marks), on vectors (the norms) and on the
coupled channel, where the read entries lie by the SPH interfaces and nowhere else."""
from __future__ import annotations

import numpy as np
import pytest

from hybrid.coupling.iterated_exchange import (READ_MARGIN, ReadEntries, check_exchange_options, exchange_vector,
                                               residual_size)
from hybrid.fv.block import FVBlock


def _block() -> FVBlock:
    return FVBlock("b", (0.0, 0.0), (1.0, 0.5), (20, 10))


def test_a_sampled_point_marks_its_stencil_on_every_array_and_nothing_else():
    block = _block()
    read = ReadEntries([block])
    x, y = 0.52, 0.27  # in cell (10, 5)
    read.record(np.array([x]), np.array([y]))
    for kind in ("u", "v", "p"):
        marks = read.marks[("b", kind)]
        xs, ys = block.mesh(kind)
        # every marked entry within the margin of the point, every entry of the 4 x 4 stencil
        # around the point's cell marked
        distance_x, distance_y = np.abs(xs - x) / block.dx, np.abs(ys - y) / block.dy
        assert np.all(distance_x[marks] <= READ_MARGIN + 1) and np.all(distance_y[marks] <= READ_MARGIN + 1)
        assert np.all(marks[(distance_x <= 1.5) & (distance_y <= 1.5)])
        assert marks.sum() == (2 * READ_MARGIN + 2) ** 2
    # a point outside the block marks nothing, and clear forgets
    read.clear()
    read.record(np.array([5.0]), np.array([5.0]))
    assert not any(m.any() for m in read.marks.values())


def test_the_mask_follows_the_exchange_vector_order():
    block = _block()
    read = ReadEntries([block])
    read.record(np.array([0.1, 0.9]), np.array([0.1, 0.4]))
    state = {f"b.{kind}": read.marks[("b", kind)].astype(float) * (i + 1)
             for i, kind in enumerate(("u", "v", "p"))}
    state["b.u_old"] = np.zeros(3)
    vector = exchange_vector(state, 1.0)
    mask = read.mask(state)
    assert mask.shape == vector.shape
    np.testing.assert_array_equal(vector != 0, mask)


def test_the_norms():
    residual = np.array([3.0, -4.0, 0.0, 12.0])
    assert residual_size(residual, "max") == 12.0
    assert residual_size(residual, "rms") == pytest.approx(np.sqrt((9 + 16 + 144) / 4))
    read = np.array([True, True, False, False])
    assert residual_size(residual, "rms", read) == pytest.approx(np.sqrt(12.5))
    assert residual_size(residual, "rms", np.zeros(4, bool)) == 0.0
    with pytest.raises(ValueError, match="coupling_norm"):
        residual_size(residual, "l1")
    with pytest.raises(ValueError, match="coupling_norm"):
        check_exchange_options(5, 1e-3, "aitken", 8, "l1")


def test_the_coupled_channel_reads_the_fv_by_its_interfaces_and_iterates_on_that_residual():
    """The read entries lie within the bands' reach of the SPH interfaces; held tight, the
    residual over them still needs passes (it is not empty), and it is never larger than the
    largest entry over the whole field, so the rms exchange takes no more passes."""
    from hybrid.cases.channel_sph_fv import make_channel_sph_fv

    rms = make_channel_sph_fv(12, coupling_tolerance=1e-6, coupling_norm="rms")
    full = make_channel_sph_fv(12, coupling_tolerance=1e-6)
    assert rms.parameters()["coupling_norm"] == "rms" and full.read is None
    for _ in range(3):
        rms.step(rms.stable_dt())
        full.step(full.stable_dt())
        assert 1 < rms.last_iterations <= full.last_iterations
    assert rms.read.count > 0
    levels = rms.layout_levels
    reach = levels["band_width"] + 2 * rms.sph.params.h + (READ_MARGIN + 1) * max(b.dx for b in rms.fv.blocks)
    for (name, kind), marks in rms.read.marks.items():
        xs, _ = next(b for b in rms.fv.blocks if b.name == name).mesh(kind)
        near = np.minimum(np.abs(xs - levels["sph_x0"]), np.abs(xs - levels["sph_x1"]))
        assert np.all(near[marks] <= reach)
    assert any(m.any() for m in rms.read.marks.values())
