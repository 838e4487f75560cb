"""MLS interpolation of a particle field at arbitrary points (the particle-to-point map).

Used in both directions of a coupling: an SPH domain feeding another domain's ghosts, and
an SPH domain feeding FV fringe cells. A pure mapping: it holds no state between calls.
"""
from __future__ import annotations

import numpy as np

from hybrid.coupling import mls_kernels as mk
from hybrid.sph.neighbours import CellList

DEFAULT_MIN_RCOND_QUADRATIC = 1e-3
"""The same threshold for the second-order (6 x 6) moment matrix; below it the first-order
estimate is used. On a lattice with h = 2 dx: 0.045 inside, 0.005 on the edge of a
half-plane of donors, 0.003 at a corner, 2e-4 one spacing outside the donors (an
extrapolation, rejected), 0 two spacings outside."""

DEFAULT_MIN_RCOND = 1e-3
"""Below this reciprocal condition number of the (h-scaled) moment matrix, Shepard is used.
On a full lattice the value is about 0.1; near a free surface or a one-sided cloud it falls
towards 1e-2; 1e-3 only rejects truly degenerate neighbourhoods (collinear or single donors)."""


class MLSResult:
    """Interpolated fields and, per point, which estimate was used."""

    def __init__(self, values: np.ndarray, method: np.ndarray) -> None:
        self.values = values
        self.method = method
        self.quadratic = np.zeros(method.shape, dtype=bool)
        self.gradient: np.ndarray | None = None
        """With ``with_gradient``: (n_fields, 2, n_points), the x and y derivatives of the
        interpolant at each point (see :func:`shifted_values`)."""

    @property
    def shepard_count(self) -> int:
        return int(np.count_nonzero(self.method == mk.SHEPARD_USED))

    @property
    def empty_count(self) -> int:
        return int(np.count_nonzero(self.method == mk.NO_DONOR))


def mls_interpolate(
    cells: CellList,
    points_x: np.ndarray,
    points_y: np.ndarray,
    volume: np.ndarray,
    values: np.ndarray,
    h: float,
    kernel_kind: int,
    min_rcond: float = DEFAULT_MIN_RCOND,
    order: int = 1,
    min_rcond_quadratic: float = DEFAULT_MIN_RCOND_QUADRATIC,
    with_gradient: bool = False,
) -> MLSResult:
    """Interpolate ``values`` (n_fields, n_particles) of the particles in ``cells`` at points.

    ``volume`` and ``values`` are indexed like the particles the cell list was built from;
    inactive particles of the cell list are not donors. Points with no donor within the
    kernel radius get NaN and ``method == NO_DONOR``. ``order`` 2 fits quadratics (exact
    for quadratic fields) where the 6 x 6 moment matrix is conditioned
    (``min_rcond_quadratic``), first order elsewhere (``method`` then tells MLS, Shepard
    or no donor as for ``order`` 1; :attr:`MLSResult.quadratic` marks the second-order points).
    ``with_gradient``: see :func:`mls_interpolate_sorted`.
    """
    values = np.atleast_2d(np.asarray(values, dtype=np.float64))
    volume = np.asarray(volume, dtype=np.float64)
    if values.shape[1] != cells.n or volume.shape[0] != cells.n:
        raise ValueError(
            f"values has {values.shape[1]} and volume {volume.shape[0]} particles; the cell list "
            f"was built on {cells.n}"
        )
    volume_sorted, values_sorted = sorted_donors(cells, volume, values)
    return mls_interpolate_sorted(cells, points_x, points_y, volume_sorted, values_sorted, h,
                                  kernel_kind, min_rcond, order, min_rcond_quadratic, with_gradient)


def sorted_donors(cells: CellList, volume: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``volume`` and ``values`` (n_fields, n_particles) of the cell list's active particles,
    in its cell order: what :func:`mls_interpolate_sorted` reads. A caller that samples the
    same donors many times (a captured level) gathers them once."""
    order = cells.order[: cells.n_sorted]
    return (np.ascontiguousarray(np.asarray(volume, dtype=np.float64)[order]),
            np.ascontiguousarray(np.atleast_2d(np.asarray(values, dtype=np.float64))[:, order]))


def mls_interpolate_sorted(
    cells: CellList,
    points_x: np.ndarray,
    points_y: np.ndarray,
    volume_sorted: np.ndarray,
    values_sorted: np.ndarray,
    h: float,
    kernel_kind: int,
    min_rcond: float = DEFAULT_MIN_RCOND,
    order: int = 1,
    min_rcond_quadratic: float = DEFAULT_MIN_RCOND_QUADRATIC,
    with_gradient: bool = False,
) -> MLSResult:
    """:func:`mls_interpolate` on donors already in cell order (:func:`sorted_donors`).

    ``with_gradient`` also returns the interpolant's gradient at each point
    (:attr:`MLSResult.gradient`), from which :func:`shifted_values` gives the values at
    nearby points without walking the donors again.
    """
    if not h > 0:
        raise ValueError(f"h={h} must be > 0")
    if not 0 <= min_rcond < 1:
        raise ValueError(f"min_rcond={min_rcond} must be in [0, 1)")
    if order not in (1, 2):
        raise ValueError(f"order={order!r} must be 1 or 2")
    if not 0 <= min_rcond_quadratic < 1:
        raise ValueError(f"min_rcond_quadratic={min_rcond_quadratic} must be in [0, 1)")
    if volume_sorted.shape != (cells.n_sorted,) or values_sorted.ndim != 2 \
            or values_sorted.shape[1] != cells.n_sorted:
        raise ValueError(f"volume_sorted {volume_sorted.shape} and values_sorted "
                         f"{values_sorted.shape} must hold the cell list's {cells.n_sorted} "
                         "active particles (see sorted_donors)")
    px, py = cells.wrapped_points(points_x, points_y)
    n_points = px.shape[0]
    out = np.empty((values_sorted.shape[0], n_points))
    method = np.empty(n_points, np.int8)
    quadratic = np.empty(n_points, np.int8)
    gradient = np.empty((values_sorted.shape[0], 2, n_points if with_gradient else 0))
    mk.mls_interpolate_cells(px, py, cells.x_sorted, cells.y_sorted, volume_sorted, values_sorted,
                             *cells.point_geometry(), float(h), int(kernel_kind), cells.radius,
                             int(order), float(min_rcond), float(min_rcond_quadratic), out, method,
                             quadratic, gradient)
    result = MLSResult(out, method)
    result.quadratic = quadratic.astype(bool)
    if with_gradient:
        result.gradient = gradient
    return result


def shifted_values(values: np.ndarray, gradient: np.ndarray, shift_x: np.ndarray,
                   shift_y: np.ndarray) -> np.ndarray:
    """The interpolant at its points shifted by (``shift_x``, ``shift_y``), to first order:
    ``values + gradient . shift`` from :attr:`MLSResult.values` and :attr:`MLSResult.gradient`.

    Off from a new interpolation at the shifted points by ``|s|^2 / 2`` times the
    interpolant's second derivatives (``tests/test_mls.py`` measures the order); exact for a
    linear field, which the interpolant and its gradient reproduce. Zero shifts give
    ``values`` exactly.
    """
    return values + gradient[:, 0] * shift_x + gradient[:, 1] * shift_y


def probe_velocity(model, x: float, y: float) -> tuple[float, float]:
    """(u, v) of an SPH model at one point: MLS of its fluid and ghost particles.

    The probe of the channel validations; ghosts count as donors so that a point near an
    interface sees the full kernel support.
    """
    from hybrid.sph.particles import ParticleKind

    pa = model.particles
    params = model.params
    donors = ((pa.kind == ParticleKind.FLUID) | (pa.kind == ParticleKind.GHOST)).astype(np.int8)
    cells = CellList.build(pa.x, pa.y, params.radius, params.box, active=donors)
    values = mls_interpolate(cells, np.array([x]), np.array([y]), pa.m / pa.rho,
                             np.vstack([pa.u, pa.v]), params.h, params.kernel_id).values
    return float(values[0, 0]), float(values[1, 0])
