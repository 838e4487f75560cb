"""Interface boundaries: :class:`Boundary` polylines and the
orientation check of a boundary set (:func:`check_orientation`).

The sign convention and the classification that use them are described in
:mod:`hybrid.interfaces.geometry`.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hybrid.interfaces import geometry_kernels as gk
from hybrid.sph.neighbours import Box

# Lengths below this fraction of the geometry's size count as zero (coincident ends,
# zero-length segments, touching segments).
RELATIVE_TOLERANCE = 1e-9


def _tolerance(points: np.ndarray) -> float:
    """Absolute length tolerance for a set of points: a fraction of its diagonal."""
    span = np.ptp(points, axis=0)
    return RELATIVE_TOLERANCE * max(float(np.hypot(span[0], span[1])), np.finfo(float).tiny)


def _fmt(point: np.ndarray) -> str:
    return f"({point[0]:.6g}, {point[1]:.6g})"


class Boundary:
    """An oriented boundary polyline, fluid on the right of the direction of travel.

    ``vertices`` (n, 2): at least 2 vertices (3 if ``closed``), finite, no zero-length
    segment, and simple: segments cross or touch only at the vertex shared by consecutive
    segments (for a closed one, including the closing segment from the last vertex back to
    the first).
    """

    __slots__ = ("_vertices", "_closed")

    def __init__(self, vertices: np.ndarray | Sequence[Sequence[float]], closed: bool = False) -> None:
        if not isinstance(closed, (bool, np.bool_)):
            raise ValueError(f"closed={closed!r} must be True or False")
        closed = bool(closed)
        try:
            points = np.array(vertices, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"vertices must be an (n, 2) array of numbers, got {vertices!r}") from None
        if points.ndim != 2 or points.shape[1] != 2:
            raise ValueError(f"vertices must have shape (n, 2), got shape {points.shape}")
        minimum = 3 if closed else 2
        if points.shape[0] < minimum:
            kind = "a closed" if closed else "an open"
            raise ValueError(
                f"vertices has {points.shape[0]} vertex(es); {kind} boundary needs at least {minimum}"
            )
        bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
        if bad.size:
            raise ValueError(
                f"vertices[{bad[0]}]={points[bad[0]].tolist()} is not finite; every coordinate must be finite"
            )
        starts = points
        ends = np.roll(points, -1, axis=0)
        if not closed:
            starts, ends = starts[:-1], ends[:-1]
        tol = _tolerance(points)
        lengths = np.hypot(*(ends - starts).T)
        short = np.flatnonzero(lengths <= tol)
        if short.size:
            s = int(short[0])
            raise ValueError(
                f"vertices: segment {s} from {_fmt(starts[s])} to {_fmt(ends[s])} has zero length "
                f"({lengths[s]:.3g} <= {tol:.3g}); remove the repeated vertex"
            )
        n_seg = starts.shape[0]
        next_segment = np.arange(1, n_seg + 1, dtype=np.int64)
        next_segment[-1] = 0 if closed else -1
        i, j = gk.first_touching_pair(
            np.ascontiguousarray(starts), np.ascontiguousarray(ends), next_segment, tol, 0.0, 0.0
        )
        if i >= 0:
            raise ValueError(
                f"vertices: segment {i} ({_fmt(starts[i])}-{_fmt(ends[i])}) and segment {j} "
                f"({_fmt(starts[j])}-{_fmt(ends[j])}) cross or touch; a boundary must be a simple polyline"
                + (" (a closed boundary a simple polygon)" if closed else "")
            )
        points.setflags(write=False)
        self._vertices = points
        self._closed = closed

    @property
    def vertices(self) -> np.ndarray:
        """The (n, 2) vertices (read-only)."""
        return self._vertices

    @property
    def closed(self) -> bool:
        """Whether a segment joins the last vertex back to the first."""
        return self._closed

    @property
    def n_segments(self) -> int:
        return self._vertices.shape[0] - (0 if self._closed else 1)

    @property
    def start(self) -> np.ndarray:
        return self._vertices[0]

    @property
    def end(self) -> np.ndarray:
        """The last point of the polyline (the first vertex again if closed)."""
        return self._vertices[0] if self._closed else self._vertices[-1]

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Start and end points, each (n_segments, 2), in the direction of travel."""
        ends = np.roll(self._vertices, -1, axis=0)
        if self._closed:
            return self._vertices.copy(), ends
        return self._vertices[:-1].copy(), ends[:-1]

    def fluid_normals(self) -> np.ndarray:
        """Unit normal of each segment pointing to the fluid (the right-hand side)."""
        starts, ends = self.segments()
        direction = ends - starts
        direction /= np.hypot(*direction.T)[:, None]
        return np.column_stack([direction[:, 1], -direction[:, 0]])

    def length(self) -> float:
        starts, ends = self.segments()
        return float(np.hypot(*(ends - starts).T).sum())

    def reversed(self) -> Boundary:
        """The same polyline walked the other way (fluid on the other side)."""
        return Boundary(self._vertices[::-1].copy(), closed=self._closed)

    def __repr__(self) -> str:
        return f"Boundary(vertices={self._vertices.tolist()!r}, closed={self._closed})"


def _signed_area(points: np.ndarray) -> float:
    """Shoelace area of a closed vertex loop: > 0 counterclockwise, < 0 clockwise."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _check_boundary_list(boundaries: Sequence[Boundary]) -> list[Boundary]:
    boundaries = list(boundaries)
    if not boundaries:
        raise ValueError("boundaries is empty; give at least one Boundary")
    for k, b in enumerate(boundaries):
        if not isinstance(b, Boundary):
            raise ValueError(f"boundaries[{k}] is a {type(b).__name__}, not a Boundary")
    return boundaries


def _check_box(box: Box | None) -> Box | None:
    """The box, or None when it has no periodic axis (distances then do not wrap)."""
    if box is not None and not isinstance(box, Box):
        raise ValueError(f"box={box!r} must be a hybrid.sph.neighbours.Box or None")
    if box is None or not (box.periodic_x or box.periodic_y):
        return None
    return box


def _wrap_vector(d: np.ndarray, periods: tuple[float, float]) -> np.ndarray:
    return np.array([gk.wrap_offset(float(d[0]), periods[0]), gk.wrap_offset(float(d[1]), periods[1])])


def _find_joins(boundaries: list[Boundary], box: Box | None, tol: float):
    """successor[k] (boundary starting where k ends, -1 if none) and shift[k], the whole
    periods between the end of k and that start (start - end, minus its minimum image)."""
    periods = box.periods if box is not None else (0.0, 0.0)
    n = len(boundaries)
    open_ids = [k for k, b in enumerate(boundaries) if not b.closed]

    def meets(p: np.ndarray, q: np.ndarray) -> np.ndarray | None:
        raw = q - p
        wrapped = _wrap_vector(raw, periods)
        return raw - wrapped if np.hypot(*wrapped) <= tol else None

    for pos, a in enumerate(open_ids):
        for b in open_ids[pos + 1 :]:
            if meets(boundaries[a].start, boundaries[b].start) is not None:
                raise ValueError(
                    f"boundaries {a} and {b} both start at {_fmt(boundaries[a].start)}: joined boundaries "
                    "must chain head to tail (the end of one at the start of the next); reverse one of them"
                )
            if meets(boundaries[a].end, boundaries[b].end) is not None:
                raise ValueError(
                    f"boundaries {a} and {b} both end at {_fmt(boundaries[a].end)}: joined boundaries "
                    "must chain head to tail (the end of one at the start of the next); reverse one of them"
                )
    successor = np.full(n, -1, dtype=np.int64)
    shift = np.zeros((n, 2))
    for a in open_ids:
        for b in open_ids:
            s = meets(boundaries[a].end, boundaries[b].start)
            if s is not None:
                successor[a] = b
                shift[a] = s
    return successor, shift


def check_orientation(
    boundaries: Sequence[Boundary],
    box: Box | None = None,
    fluid_inside: bool | None = None,
) -> np.ndarray:
    """Check that boundaries whose ends meet chain head-to-tail, and loop orientations.

    Ends meet when they coincide to within a 1e-9 fraction of the set's size (minimum image
    in a periodic ``box``). A head-to-head or tail-to-tail meeting raises ``ValueError``
    naming the two boundaries. With ``fluid_inside`` declared (True: the fluid is inside the
    loops, False: outside) every boundary must lie on a loop (a closed boundary or a chain
    of boundaries that returns to its start without wrapping around a periodic axis), and a
    loop whose signed area contradicts the declaration (counterclockwise = fluid outside for
    a fluid-on-the-right orientation) raises ``ValueError`` naming the boundaries that close
    it. Returns ``successor`` (K,): the boundary that starts where k ends, -1 if none.
    """
    boundaries = _check_boundary_list(boundaries)
    box = _check_box(box)
    if fluid_inside is not None and not isinstance(fluid_inside, (bool, np.bool_)):
        raise ValueError(f"fluid_inside={fluid_inside!r} must be True, False or None")
    tol = _tolerance(np.vstack([b.vertices for b in boundaries]))
    successor, shift = _find_joins(boundaries, box, tol)
    if fluid_inside is None:
        return successor
    predecessor = np.full(len(boundaries), -1, dtype=np.int64)
    for a, b in enumerate(successor):
        if b >= 0:
            predecessor[b] = a
    where = "inside" if fluid_inside else "outside"
    visited = np.zeros(len(boundaries), dtype=bool)
    for k, boundary in enumerate(boundaries):
        if visited[k]:
            continue
        if boundary.closed:
            visited[k] = True
            chain, points = [k], boundary.vertices
        else:
            # walk back to the head of the chain so a free end is reported from its start
            head = k
            while predecessor[head] >= 0 and predecessor[head] != k:
                head = predecessor[head]
            if predecessor[head] == k:
                head = k  # a cycle: start it where the search began
            chain, pieces, offset = [], [], np.zeros(2)
            current = head
            while True:
                visited[current] = True
                chain.append(int(current))
                pieces.append(boundaries[current].vertices[:-1] + offset)
                nxt = successor[current]
                if nxt < 0:
                    free = boundaries[current].end
                    raise ValueError(
                        f"fluid_inside={fluid_inside} needs closed loops, but boundary {current} ends at "
                        f"{_fmt(free)} without joining another boundary (chain {chain}); close the "
                        "polyline (closed=True) or chain its end to the start of the next boundary"
                    )
                # the next boundary continues from this end once moved back by the shift
                offset = offset - shift[current]
                current = nxt
                if current == head:
                    break
            if np.hypot(*offset) > tol:
                raise ValueError(
                    f"fluid_inside={fluid_inside} needs loops that enclose a region, but the chain of "
                    f"boundaries {chain} wraps around the periodic box (net shift {offset.tolist()})"
                )
            points = np.vstack(pieces)
        area = _signed_area(points)
        if (area > 0.0) == bool(fluid_inside):
            first, last = chain[0], chain[-1]
            sense = "counterclockwise" if area > 0 else "clockwise"
            names = f"boundary {first} closes" if first == last else f"boundaries {last} and {first} close"
            raise ValueError(
                f"{names} a loop {chain} of signed area {area:.6g} ({sense}), so with the fluid on "
                f"the right of each boundary the fluid would be {'outside' if fluid_inside else 'inside'}, "
                f"but fluid_inside={fluid_inside} declares it {where}; reverse every boundary of the loop"
            )
    return successor
