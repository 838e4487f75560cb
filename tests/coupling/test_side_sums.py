"""Each point of an SPH-FV layout counted once: the FV cells' share outside the SPH region,
and the sums over the two sides against exact values."""
import numpy as np
import pytest

from hybrid.coupling.side_sums import SHARE_POINTS, fv_side_share, fv_side_sums
from hybrid.protocol import GridOutput


def _grid(n: int = 8, length: float = 1.0, fields=None) -> GridOutput:
    centres = (np.arange(n) + 0.5) * length / n
    return GridOutput(centres, centres, fields or {})


def test_the_level_shortcut_gives_the_exact_share_below_the_level():
    record = _grid(8)  # cells of 0.125
    level = 0.3  # 0.05 into the third row
    share = fv_side_share(record, lambda x, y: y >= level, split_level=level)
    assert share[:2] == pytest.approx(1.0)
    assert share[2] == pytest.approx(0.4)
    assert share[3:] == pytest.approx(0.0)


def test_a_cut_on_the_sub_points_is_split_exactly_and_the_level_shortcut_agrees():
    record = _grid(8)
    edge = 0.25 + 0.125 / SHARE_POINTS  # one sub-column of the third column on the SPH side
    share = fv_side_share(record, lambda x, y: x >= edge)
    assert share[:, :2] == pytest.approx(1.0)
    assert share[:, 2] == pytest.approx(1.0 / SHARE_POINTS)
    assert share[:, 3:] == pytest.approx(0.0)
    level = 0.25 + 0.125 * 3 / SHARE_POINTS
    by_points = fv_side_share(record, lambda x, y: y >= level)
    assert by_points == pytest.approx(fv_side_share(record, lambda x, y: y >= level, split_level=level))


class _UniformFV:
    """A one-block FV stand-in with a uniform flow and a rigid rotation's vorticity."""
    rho0 = 2.0

    def __init__(self, n: int, u: float, v: float, vorticity: float) -> None:
        shape = (n, n)
        self.record = _grid(n, fields={"u": np.full(shape, u), "v": np.full(shape, v),
                                       "vorticity": np.full(shape, vorticity)})

    def output_fields(self):
        return {"block": self.record}

    def counted_cells(self, name):
        return np.ones(self.record.fields["u"].shape, dtype=bool)


def test_the_fv_side_sums_are_the_uniform_flows_over_the_area_outside_the_region():
    fv = _UniformFV(16, u=0.5, v=-1.0, vorticity=3.0)
    level = 0.4  # not on a cell face: a cut row
    energy, enstrophy = fv_side_sums(fv, lambda x, y: y >= level, split_level=level)
    assert energy == pytest.approx(0.5 * 2.0 * (0.25 + 1.0) * level)
    assert enstrophy == pytest.approx(9.0 * level)
