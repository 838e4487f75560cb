"""Compiled geometry of interface boundaries: closest features, signed distances, classes.

All boundaries of a set are flattened into one list of directed segments ``a -> b``.
Per segment the kernels receive

* ``seg_a``, ``seg_b`` (m, 2): start and end points,
* ``seg_normal`` (m, 2): unit normal pointing to the fluid (the right of the direction of
  travel),
* ``start_normal``, ``end_normal`` (m, 2): the pseudo-normal of the start and end vertex:
  the sum of the fluid normals of the two segments meeting there, or the segment's own
  normal at a free end (which is the straight extension of the end segment),
* ``seg_owner`` (m,): the boundary the segment belongs to.

The sign of a point is the side of the closest feature of the whole set: inside a segment,
that segment's side; at a vertex, the side of the vertex pseudo-normal. Both are exact
inside/outside tests where that feature is the closest one (the 2D form of the
angle-weighted pseudo-normal test), near convex and concave corners alike.

Periodic axes have a period > 0 (0 means not periodic). Distances use the minimum image:
the point is wrapped relative to the segment midpoint and its neighbouring images are
tried; that is exact when no segment spans more than one period along a periodic axis
(the Python layer checks this).
"""
from __future__ import annotations

import math

import numpy as np

from hybrid._jit import njit, njit_parallel, prange
from hybrid.sph.kinds import DELETED, FLUID, FROZEN, GHOST

_TIE_FACTOR = 1.0 - 1e-12


@njit
def wrap_offset(offset: float, period: float) -> float:
    """The minimum-image value of a coordinate difference (unchanged if period is 0)."""
    if period > 0.0:
        return offset - period * math.floor(offset / period + 0.5)
    return offset


@njit
def point_segment_offset(px, py, ax, ay, bx, by):
    """Closest point of segment a-b to p: (squared distance, parameter t in [0, 1],
    offset p - closest point)."""
    ex = bx - ax
    ey = by - ay
    wx = px - ax
    wy = py - ay
    t = (wx * ex + wy * ey) / (ex * ex + ey * ey)
    if t < 0.0:
        t = 0.0
    elif t > 1.0:
        t = 1.0
    dx = wx - t * ex
    dy = wy - t * ey
    return dx * dx + dy * dy, t, dx, dy


@njit
def periodic_point_segment_offset(px, py, ax, ay, bx, by, period_x, period_y):
    """``point_segment_offset`` over the periodic images of p (minimum image)."""
    mx = 0.5 * (ax + bx)
    my = 0.5 * (ay + by)
    ux = wrap_offset(px - mx, period_x)
    uy = wrap_offset(py - my, period_y)
    n_x = 3 if period_x > 0.0 else 1
    n_y = 3 if period_y > 0.0 else 1
    best_d2 = np.inf
    best_t = 0.0
    best_dx = 0.0
    best_dy = 0.0
    for ix in range(n_x):
        qx = mx + ux + (ix - 1) * period_x if n_x == 3 else px
        for iy in range(n_y):
            qy = my + uy + (iy - 1) * period_y if n_y == 3 else py
            d2, t, dx, dy = point_segment_offset(qx, qy, ax, ay, bx, by)
            if d2 < best_d2:
                best_d2 = d2
                best_t = t
                best_dx = dx
                best_dy = dy
    return best_d2, best_t, best_dx, best_dy


@njit
def closest_feature(px, py, seg_a, seg_b, seg_normal, start_normal, end_normal, period_x, period_y):
    """Closest segment of the set to p and the signed distance taken from its closest feature.

    Returns (signed distance, segment index). Ties (to a relative 1e-12 in squared
    distance) go to the lowest segment index; a point on the boundary gets distance 0.
    """
    best_seg = -1
    best_d2 = np.inf
    best_t = 0.0
    best_dx = 0.0
    best_dy = 0.0
    for s in range(seg_a.shape[0]):
        d2, t, dx, dy = periodic_point_segment_offset(
            px, py, seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1], period_x, period_y
        )
        # equal distances (a vertex shared by two segments) differ by rounding that depends
        # on each segment's periodic image; keep the lower index for ties up to that rounding
        if d2 < best_d2 * _TIE_FACTOR:
            best_seg = s
            best_d2 = d2
            best_t = t
            best_dx = dx
            best_dy = dy
    if best_seg < 0:
        return np.nan, -1
    if best_t <= 0.0:
        side = best_dx * start_normal[best_seg, 0] + best_dy * start_normal[best_seg, 1]
    elif best_t >= 1.0:
        side = best_dx * end_normal[best_seg, 0] + best_dy * end_normal[best_seg, 1]
    else:
        side = best_dx * seg_normal[best_seg, 0] + best_dy * seg_normal[best_seg, 1]
    distance = math.sqrt(best_d2)
    # points exactly on the line of a free-end extension count as outside the fluid
    if side > 0.0:
        return distance, best_seg
    return -distance, best_seg


@njit_parallel
def signed_distance_points(
    px, py, seg_a, seg_b, seg_normal, start_normal, end_normal, period_x, period_y, phi_out, segment_out
):
    """Signed distance of every point to the segment set and its closest segment."""
    for i in prange(px.shape[0]):
        phi, seg = closest_feature(
            px[i], py[i], seg_a, seg_b, seg_normal, start_normal, end_normal, period_x, period_y
        )
        phi_out[i] = phi
        segment_out[i] = seg


@njit_parallel
def distance_to_each_owner(px, py, seg_a, seg_b, seg_owner, period_x, period_y, distance_out):
    """Unsigned distance of every point to every boundary: ``distance_out`` (n, K)."""
    n_owners = distance_out.shape[1]
    for i in prange(px.shape[0]):
        for k in range(n_owners):
            distance_out[i, k] = np.inf
        for s in range(seg_a.shape[0]):
            d2, t, dx, dy = periodic_point_segment_offset(
                px[i], py[i], seg_a[s, 0], seg_a[s, 1], seg_b[s, 0], seg_b[s, 1], period_x, period_y
            )
            k = seg_owner[s]
            d = math.sqrt(d2)
            if d < distance_out[i, k]:
                distance_out[i, k] = d


@njit_parallel
def classify_points(
    px,
    py,
    seg_a,
    seg_b,
    seg_normal,
    start_normal,
    end_normal,
    seg_owner,
    band_widths,
    kernel_radius,
    period_x,
    period_y,
    kind_out,
    owner_out,
    phi_out,
):
    """Fluid / ghost / frozen / deleted for every point against all boundaries at once.

    A point on the fluid side of the closest feature is fluid (owner -1). Any other point
    belongs to the boundary k of its closest segment: ghost if its distance is below
    ``band_widths[k]``, frozen below ``band_widths[k] + kernel_radius``, deleted beyond
    (the owner is kept for deleted points). ``phi_out`` is the signed distance to the
    closest boundary.
    """
    for i in prange(px.shape[0]):
        phi, seg = closest_feature(
            px[i], py[i], seg_a, seg_b, seg_normal, start_normal, end_normal, period_x, period_y
        )
        phi_out[i] = phi
        if phi > 0.0:
            kind_out[i] = FLUID
            owner_out[i] = -1
            continue
        k = seg_owner[seg]
        owner_out[i] = k
        distance = -phi
        if distance < band_widths[k]:
            kind_out[i] = GHOST
        elif distance < band_widths[k] + kernel_radius:
            kind_out[i] = FROZEN
        else:
            kind_out[i] = DELETED


@njit
def _orientation(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit
def segment_segment_distance2(ax, ay, bx, by, cx, cy, dx, dy):
    """Squared distance between segments a-b and c-d (0 where they cross)."""
    o1 = _orientation(ax, ay, bx, by, cx, cy)
    o2 = _orientation(ax, ay, bx, by, dx, dy)
    o3 = _orientation(cx, cy, dx, dy, ax, ay)
    o4 = _orientation(cx, cy, dx, dy, bx, by)
    if ((o1 > 0.0 and o2 < 0.0) or (o1 < 0.0 and o2 > 0.0)) and (
        (o3 > 0.0 and o4 < 0.0) or (o3 < 0.0 and o4 > 0.0)
    ):
        return 0.0
    best = point_segment_offset(cx, cy, ax, ay, bx, by)[0]
    best = min(best, point_segment_offset(dx, dy, ax, ay, bx, by)[0])
    best = min(best, point_segment_offset(ax, ay, cx, cy, dx, dy)[0])
    best = min(best, point_segment_offset(bx, by, cx, cy, dx, dy)[0])
    return best


@njit
def _pair_touches(i, j, ax, ay, bx, by, cx, cy, dx, dy, next_segment, tol2):
    """Whether segment i (a-b) and an image of segment j (c-d) touch anywhere other than
    at a vertex they legitimately share (j follows i, or i follows j)."""
    shares_end = next_segment[i] == j and (bx - cx) ** 2 + (by - cy) ** 2 <= tol2
    shares_start = next_segment[j] == i and (dx - ax) ** 2 + (dy - ay) ** 2 <= tol2
    if not shares_end and not shares_start:
        return segment_segment_distance2(ax, ay, bx, by, cx, cy, dx, dy) <= tol2
    # two straight segments from a common vertex meet again only if one folds back onto
    # the other, and then the far end of one lies on the other
    if shares_end:
        if point_segment_offset(ax, ay, cx, cy, dx, dy)[0] <= tol2:
            return True
        if point_segment_offset(dx, dy, ax, ay, bx, by)[0] <= tol2:
            return True
    if shares_start:
        if point_segment_offset(bx, by, cx, cy, dx, dy)[0] <= tol2:
            return True
        if point_segment_offset(cx, cy, ax, ay, bx, by)[0] <= tol2:
            return True
    return False


@njit
def first_touching_pair(seg_a, seg_b, next_segment, tol, period_x, period_y):
    """The first pair (i, j), i <= j, of segments that cross or touch other than at a
    shared consecutive vertex; (-1, -1) if there is none.

    ``next_segment[s]`` is the segment that starts where s ends (-1 at a free end). With
    periodic axes every image of j within two periods is tried (enough when no segment spans
    more than one period), and a segment is also tested against its own shifted images.
    """
    m = seg_a.shape[0]
    tol2 = tol * tol
    n_x = 5 if period_x > 0.0 else 1
    n_y = 5 if period_y > 0.0 else 1
    for i in range(m):
        ax = seg_a[i, 0]
        ay = seg_a[i, 1]
        bx = seg_b[i, 0]
        by = seg_b[i, 1]
        mix = 0.5 * (ax + bx)
        miy = 0.5 * (ay + by)
        for j in range(i, m):
            mjx = 0.5 * (seg_a[j, 0] + seg_b[j, 0])
            mjy = 0.5 * (seg_a[j, 1] + seg_b[j, 1])
            base_x = wrap_offset(mjx - mix, period_x) - (mjx - mix)
            base_y = wrap_offset(mjy - miy, period_y) - (mjy - miy)
            for ix in range(n_x):
                shift_x = base_x + (ix - 2) * period_x if n_x == 5 else 0.0
                for iy in range(n_y):
                    shift_y = base_y + (iy - 2) * period_y if n_y == 5 else 0.0
                    if i == j and abs(shift_x) < 0.5 * tol and abs(shift_y) < 0.5 * tol:
                        continue
                    if _pair_touches(
                        i,
                        j,
                        ax,
                        ay,
                        bx,
                        by,
                        seg_a[j, 0] + shift_x,
                        seg_a[j, 1] + shift_y,
                        seg_b[j, 0] + shift_x,
                        seg_b[j, 1] + shift_y,
                        next_segment,
                        tol2,
                    ):
                        return i, j
    return -1, -1
