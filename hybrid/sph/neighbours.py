"""Cell-linked-list neighbour search, periodic in x and/or y.

:class:`CellList` sorts particles by cell with a counting sort (compiled, no Python loop
over particles) and stores, for each cell, the ranges of sorted particles that make up
its neighbourhood (see :mod:`hybrid.sph.neighbours_kernels`). The SPH pair loops walk
those ranges directly; arbitrary points are queried against the same structure with
:meth:`CellList.neighbours_of_points` (CSR lists, the general gather helper for
interfaces and MLS interpolation) and :func:`kernel_sum_at_points`.

Cells have width ``radius / stencil`` (``stencil`` = 1: the classic 3 x 3 block; 2: a
5 x 5 block of half-size cells, whose area ``6.25 R^2`` against ``9 R^2`` holds fewer
candidates). On a non-periodic axis the grid spans the particles' bounding box plus
``stencil`` empty margin cells, so any point within ``radius`` of a particle lands in a
cell whose stencil is stored. On a periodic axis the grid spans the box exactly and needs at least
``2 * stencil + 1`` cells (box length >= (2 + 1/stencil) radius).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybrid.sph import neighbours_kernels as nk
from hybrid.sph.kernels import get_kernel


@dataclass(frozen=True)
class Box:
    """Domain extent and periodicity.

    Bounds are required on periodic axes (the period is ``x_max - x_min``); on the other
    axes they are informational and the grid follows the particles.
    """

    x_min: float | None = None
    x_max: float | None = None
    y_min: float | None = None
    y_max: float | None = None
    periodic_x: bool = False
    periodic_y: bool = False

    def __post_init__(self) -> None:
        # float bounds, so the kernels that take them compile once (an int bound is another
        # numba signature)
        for name in ("x_min", "x_max", "y_min", "y_max"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, float(value))
        for axis, periodic, lo, hi in (
            ("x", self.periodic_x, self.x_min, self.x_max),
            ("y", self.periodic_y, self.y_min, self.y_max),
        ):
            if periodic and (lo is None or hi is None):
                raise ValueError(f"box: periodic in {axis} needs {axis}_min and {axis}_max")
            if periodic and not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(f"box: periodic in {axis} needs finite {axis}_min={lo} and {axis}_max={hi}")
            if lo is not None and hi is not None and not hi > lo:
                raise ValueError(f"box: {axis}_max={hi} must exceed {axis}_min={lo}")

    @property
    def length_x(self) -> float:
        return float(self.x_max - self.x_min) if self.periodic_x else 0.0

    @property
    def length_y(self) -> float:
        return float(self.y_max - self.y_min) if self.periodic_y else 0.0

    @property
    def periods(self) -> tuple[float, float]:
        """(Lx, Ly), 0 along an axis that is not periodic."""
        return self.length_x, self.length_y

    def periodic_range(self, axis: int) -> tuple[float, float] | None:
        """(lower, upper) of axis 0 (x) or 1 (y) if it is periodic, else None."""
        if axis == 0:
            return (float(self.x_min), float(self.x_max)) if self.periodic_x else None
        return (float(self.y_min), float(self.y_max)) if self.periodic_y else None

    def wrap(self, x: np.ndarray, y: np.ndarray) -> None:
        """Wrap coordinates into the box along periodic axes, in place."""
        if self.periodic_x:
            np.subtract(x, self.x_min, out=x)
            np.mod(x, self.length_x, out=x)
            np.add(x, self.x_min, out=x)
        if self.periodic_y:
            np.subtract(y, self.y_min, out=y)
            np.mod(y, self.length_y, out=y)
            np.add(y, self.y_min, out=y)

    def minimum_image(self, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Separation vectors reduced to their nearest periodic image."""
        dx = np.array(dx, dtype=np.float64, copy=True)
        dy = np.array(dy, dtype=np.float64, copy=True)
        if self.periodic_x:
            dx -= self.length_x * np.round(dx / self.length_x)
        if self.periodic_y:
            dy -= self.length_y * np.round(dy / self.length_y)
        return dx, dy


class CellList:
    """Particles sorted by cell, with the neighbourhood ranges of every cell.

    Attributes used by the pair loops: ``order`` (sorted position -> particle index),
    ``n_sorted`` (active particles; inactive ones are never visited), ``cell_sorted``
    (cell of each sorted particle), ``x_sorted, y_sorted``, and the segment arrays.
    Arrays are reused between :meth:`rebuild` calls when the sizes allow.
    """

    def __init__(self, radius: float, box: Box, stencil: int = 1) -> None:
        if not radius > 0:
            raise ValueError(f"radius={radius} must be > 0")
        if stencil not in (1, 2):
            raise ValueError(f"stencil={stencil} must be 1 or 2")
        self.radius = float(radius)
        self.box = box
        self.stencil = int(stencil)
        self.n = 0
        self.n_sorted = 0
        self._cell: np.ndarray = np.empty(0, np.int64)
        self.order: np.ndarray = np.empty(0, np.int64)
        self.cell_start: np.ndarray = np.empty(1, np.int64)
        self.cell_sorted: np.ndarray = np.empty(0, np.int64)
        self.x_sorted: np.ndarray = np.empty(0)
        self.y_sorted: np.ndarray = np.empty(0)
        self._segments_cells = -1

    # -- grid geometry -------------------------------------------------------------------
    def _axis_grid(self, coords: np.ndarray, periodic: bool, lo: float | None, hi: float | None,
                   axis: str) -> tuple[float, float, int]:
        target = self.radius / self.stencil
        if periodic:
            length = float(hi - lo)
            count = int(math.floor(length / target * (1.0 + 1e-12)))
            if count < 2 * self.stencil + 1:
                raise ValueError(
                    f"box: periodic length {length} along {axis} is shorter than "
                    f"{(2 * self.stencil + 1) * target} (= (2 + 1/stencil) x radius {self.radius})"
                )
            return float(lo), length / count, count
        if coords.shape[0] == 0:
            c_min = c_max = 0.0
        else:
            c_min = float(coords.min())
            c_max = float(coords.max())
        if not (math.isfinite(c_min) and math.isfinite(c_max)):
            raise ValueError(f"non-finite particle coordinate along {axis}")
        count = int(math.floor((c_max - c_min) / target)) + 1 + 2 * self.stencil
        return c_min - self.stencil * target, target, count

    def rebuild(self, x: np.ndarray, y: np.ndarray, active: np.ndarray | None = None) -> None:
        """Sort the particles (positions already wrapped into periodic boxes) by cell."""
        n = x.shape[0]
        box = self.box
        if active is None:
            active = np.ones(n, dtype=np.int8)
        if active.shape[0] != n or y.shape[0] != n:
            raise ValueError("x, y and active must have equal lengths")
        self.origin_x, self.cell_x, self.ncx = self._axis_grid(
            x[active != 0] if n else x, box.periodic_x, box.x_min, box.x_max, "x")
        self.origin_y, self.cell_y, self.ncy = self._axis_grid(
            y[active != 0] if n else y, box.periodic_y, box.y_min, box.y_max, "y")
        ncells = self.ncx * self.ncy
        if self._cell.shape[0] < n:
            capacity = int(n * 1.25) + 16
            self._cell = np.empty(capacity, np.int64)
            self.order = np.empty(capacity, np.int64)
            self.cell_sorted = np.empty(capacity, np.int64)
            self.x_sorted = np.empty(capacity)
            self.y_sorted = np.empty(capacity)
        if self.cell_start.shape[0] < ncells + 1:
            self.cell_start = np.empty(int(ncells * 1.25) + 2, np.int64)
        cell = self._cell[:n]
        nk.assign_cells(x, y, active, self.origin_x, self.origin_y, self.cell_x, self.cell_y,
                        self.ncx, self.ncy, box.periodic_x, box.periodic_y, cell)
        order = self.order[:n]
        self.n_sorted = int(nk.counting_sort(cell, ncells, order, self.cell_start))
        self.n = n
        ns = self.n_sorted
        nk.gather_float(x, order, ns, self.x_sorted)
        nk.gather_float(y, order, ns, self.y_sorted)
        # cell of every sorted particle (the sort is stable, so a plain gather does it)
        self.cell_sorted[:ns] = cell[order[:ns]]
        nseg = 2 * (2 * self.stencil + 1)
        if self._segments_cells < ncells:
            size = int(ncells * 1.25) + 2
            self.seg_start = np.empty((size, nseg), np.int64)
            self.seg_end = np.empty((size, nseg), np.int64)
            self.seg_shift_x = np.empty((size, nseg))
            self.seg_shift_y = np.empty((size, nseg))
            self._segments_cells = size
        nk.build_segments(self.cell_start, self.ncx, self.ncy, self.stencil,
                          box.periodic_x, box.periodic_y, box.length_x, box.length_y,
                          self.seg_start, self.seg_end, self.seg_shift_x, self.seg_shift_y)

    @classmethod
    def build(cls, x: np.ndarray, y: np.ndarray, radius: float, box: Box,
              active: np.ndarray | None = None, stencil: int = 1) -> "CellList":
        """A cell list of the given particles (``active`` int8 mask, nonzero = included)."""
        cells = cls(radius, box, stencil)
        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        if box.periodic_x or box.periodic_y:
            x = x.copy()
            y = y.copy()
            box.wrap(x, y)
        if active is not None:
            active = np.ascontiguousarray(active, dtype=np.int8)
        cells.rebuild(x, y, active)
        return cells

    # -- queries -----------------------------------------------------------------------
    def point_geometry(self) -> tuple:
        """The grid and segment arrays a compiled loop over points needs to walk the cells
        (``origin_x, origin_y, cell_x, cell_y, ncx, ncy, seg_start, seg_end, seg_shift_x,
        seg_shift_y``), for points wrapped by :meth:`wrapped_points`."""
        return (self.origin_x, self.origin_y, self.cell_x, self.cell_y, self.ncx, self.ncy,
                self.seg_start, self.seg_end, self.seg_shift_x, self.seg_shift_y)

    def wrapped_points(self, px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the points (flattened, float64) wrapped into the box along periodic axes."""
        px = np.array(px, dtype=np.float64, copy=True).ravel()
        py = np.array(py, dtype=np.float64, copy=True).ravel()
        if px.shape != py.shape:
            raise ValueError(f"points_x and points_y differ in shape: {px.shape} vs {py.shape}")
        self.box.wrap(px, py)
        return px, py

    def neighbours_of_points(
        self, points_x: np.ndarray, points_y: np.ndarray, radius: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Particles within ``radius`` (default: the list's radius) of each point.

        Returns CSR arrays ``offsets`` (len points + 1), ``indices`` (original particle
        indices), ``dx, dy`` (point minus nearest periodic image of the particle), so the
        neighbours of point i are ``indices[offsets[i]:offsets[i+1]]``.
        """
        radius = self.radius if radius is None else float(radius)
        if not 0 < radius <= self.radius * (1 + 1e-12):
            raise ValueError(f"radius={radius} must be in (0, {self.radius}] (the cell list radius)")
        px, py = self.wrapped_points(points_x, points_y)
        counts = np.empty(px.shape[0], np.int64)
        geometry = self.point_geometry()
        nk.count_point_neighbours(px, py, self.x_sorted, self.y_sorted, *geometry, radius, counts)
        offsets = np.zeros(px.shape[0] + 1, np.int64)
        np.cumsum(counts, out=offsets[1:])
        total = int(offsets[-1])
        indices = np.empty(total, np.int64)
        dx = np.empty(total)
        dy = np.empty(total)
        nk.fill_point_neighbours(px, py, self.x_sorted, self.y_sorted, self.order, *geometry,
                                 radius, offsets, indices, dx, dy)
        return offsets, indices, dx, dy

    def kernel_sum(self, points_x: np.ndarray, points_y: np.ndarray, volume: np.ndarray,
                   h: float, kernel_kind: int) -> np.ndarray:
        """sum_j W(|p - x_j|) V_j at each point (``volume`` indexed like the particles)."""
        px, py = self.wrapped_points(points_x, points_y)
        volume = np.ascontiguousarray(volume, dtype=np.float64)
        if volume.shape[0] != self.n:
            raise ValueError(f"volume has length {volume.shape[0]}; expected {self.n}")
        volume_sorted = np.empty(self.n_sorted)
        nk.gather_float(volume, self.order, self.n_sorted, volume_sorted)
        out = np.empty(px.shape[0])
        nk.kernel_sum_points(px, py, self.x_sorted, self.y_sorted, volume_sorted,
                             *self.point_geometry(), float(h), int(kernel_kind), self.radius, out)
        return out

    def nbytes(self) -> int:
        arrays = [self._cell, self.order, self.cell_start, self.cell_sorted, self.x_sorted,
                  self.y_sorted]
        if self._segments_cells > 0:
            arrays += [self.seg_start, self.seg_end, self.seg_shift_x, self.seg_shift_y]
        return sum(a.nbytes for a in arrays)


def kernel_sum_at_points(
    points_x: np.ndarray,
    points_y: np.ndarray,
    particles_x: np.ndarray,
    particles_y: np.ndarray,
    volume: np.ndarray,
    h: float,
    kind: int | str,
    box: Box,
    active: np.ndarray | None = None,
) -> np.ndarray:
    """Number density ``sum_j W(|p - x_j|, h) V_j`` of the particles at arbitrary points.

    ``kind`` is a kernel name (``"wendland_c2"``) or id; ``active`` an optional mask of
    the particles to include.
    """
    kernel = get_kernel(kind) if isinstance(kind, str) else _kernel_by_id(int(kind))
    if not h > 0:
        raise ValueError(f"h={h} must be > 0")
    cells = CellList.build(particles_x, particles_y, kernel.radius(h), box, active)
    return cells.kernel_sum(points_x, points_y, volume, h, kernel.kind)


def _kernel_by_id(kernel_id: int):
    from hybrid.sph.kernels import KERNELS

    for kernel in KERNELS.values():
        if kernel.kind == kernel_id:
            return kernel
    raise ValueError(f"kind={kernel_id} is not a kernel id; choose one of "
                     f"{sorted(k.kind for k in KERNELS.values())}")
