"""Interface geometry: signed distance, classification, seed lattice, validation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid.interfaces.geometry import (
    DELETED,
    FLUID,
    FROZEN,
    GHOST,
    Boundary,
    BoundarySet,
    check_orientation,
    classify,
    seed_lattice,
    select_emptiest,
    signed_distance,
)
from hybrid.sph.neighbours import Box

# validation.md, Taylor-Green case B: clockwise, fluid inside, each edge one interface
PENTAGON = np.array([(0.9, 0.7), (0.6, 4.1), (3.2, 5.7), (5.8, 4.6), (5.4, 1.2)])
# clockwise unit square and an L-shape whose vertex (1, 1) is a concave (reflex) corner
SQUARE = np.array([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)])
L_SHAPE = np.array([(0.0, 0.0), (0.0, 2.0), (1.0, 2.0), (1.0, 1.0), (2.0, 1.0), (2.0, 0.0)])
TWO_PI_BOX = Box(0.0, 2.0 * math.pi, 0.0, 2.0 * math.pi, periodic_x=True, periodic_y=True)


def edges_as_boundaries(vertices: np.ndarray) -> list[Boundary]:
    n = len(vertices)
    return [Boundary([vertices[k], vertices[(k + 1) % n]]) for k in range(n)]


# ----------------------------------------------------------------------------------------
# plain-Python references


def ref_point_segment(px, py, a, b):
    """Distance, parameter and closest point of segment a-b to p (no periodicity)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    t = ((px - a[0]) * ex + (py - a[1]) * ey) / (ex * ex + ey * ey)
    t = min(1.0, max(0.0, t))
    qx, qy = a[0] + t * ex, a[1] + t * ey
    return math.hypot(px - qx, py - qy), t, (qx, qy)


def ref_segments(boundaries):
    segs = []
    for k, b in enumerate(boundaries):
        v = [tuple(map(float, p)) for p in b.vertices]
        pairs = list(zip(v[:-1], v[1:]))
        if b.closed:
            pairs.append((v[-1], v[0]))
        for a, c in pairs:
            length = math.hypot(c[0] - a[0], c[1] - a[1])
            normal = ((c[1] - a[1]) / length, -(c[0] - a[0]) / length)
            segs.append((a, c, normal, k))
    return segs


def ref_images(periods, reach=2):
    rx = range(-reach, reach + 1) if periods[0] > 0 else [0]
    ry = range(-reach, reach + 1) if periods[1] > 0 else [0]
    return [(i * periods[0], j * periods[1]) for i in rx for j in ry]


def ref_signed_distance(px, py, boundaries, periods=(0.0, 0.0)):
    """Brute force over images; the sign from the closest feature found geometrically: a
    segment interior gives its side, a vertex the sum of the fluid normals of every segment
    that starts or ends there (in any image)."""
    segs = ref_segments(boundaries)
    images = ref_images(periods)
    best = (math.inf, None, None, None)
    for s, (a, c, normal, k) in enumerate(segs):
        for sx, sy in images:
            d, t, q = ref_point_segment(px - sx, py - sy, a, c)
            if d < best[0]:
                best = (d, s, t, (q[0] + sx, q[1] + sy))
    d, s, t, q = best
    if 0.0 < t < 1.0:
        nx, ny = segs[s][2]
    else:
        nx = ny = 0.0
        for a, c, normal, _ in segs:
            for sx, sy in images:
                for end in (a, c):
                    if math.hypot(end[0] + sx - q[0], end[1] + sy - q[1]) < 1e-12:
                        nx += normal[0]
                        ny += normal[1]
    side = (px - q[0]) * nx + (py - q[1]) * ny
    return (d if side > 0 else -d), segs[s][3]


def ref_distance_to_each(px, py, boundaries, periods=(0.0, 0.0)):
    out = np.full(len(boundaries), np.inf)
    for a, c, _, k in ref_segments(boundaries):
        for sx, sy in ref_images(periods):
            out[k] = min(out[k], ref_point_segment(px - sx, py - sy, a, c)[0])
    return out


def ref_inside_polygon(px, py, vertices):
    """Even-odd ray casting."""
    inside = False
    n = len(vertices)
    for i in range(n):
        (x1, y1), (x2, y2) = vertices[i], vertices[(i + 1) % n]
        if (y1 > py) != (y2 > py):
            x_cross = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
            if px < x_cross:
                inside = not inside
    return inside


def lattice(lo, hi, dx, offset):
    xs = np.arange(lo[0] + offset, hi[0], dx)
    ys = np.arange(lo[1] + offset, hi[1], dx)
    return np.tile(xs, ys.size), np.repeat(ys, xs.size)


# ----------------------------------------------------------------------------------------
# signed distance against hand-worked values


def test_segment_hand_values():
    seg = Boundary([(0.0, 0.0), (1.0, 0.0)])  # walking +x: fluid at y < 0
    pts = [
        ((0.5, -0.3), 0.3, 0),
        ((0.5, 0.2), -0.2, 0),
        ((1.3, -0.4), 0.5, 0),  # beyond the free end, fluid side of the extension
        ((-0.3, 0.4), -0.5, 0),
        ((-0.6, -0.8), 1.0, 0),
    ]
    x = np.array([p[0][0] for p in pts])
    y = np.array([p[0][1] for p in pts])
    phi, segment = signed_distance(x, y, seg)
    np.testing.assert_allclose(phi, [p[1] for p in pts], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(segment, [p[2] for p in pts])


def test_open_polyline_hand_values():
    left_turn = Boundary([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])  # fluid below and right
    cases = [
        ((1.2, 0.5), 0.2, 1),
        ((1.3, -0.4), 0.5, 0),  # at the convex-for-fluid vertex (1, 0): pseudo-normal
        ((0.5, 0.5), -0.5, 0),  # equidistant to both segments: lowest index
        ((0.8, 0.1), -0.1, 0),
        ((0.5, -0.2), 0.2, 0),
        ((1.5, 1.4), math.sqrt(0.41), 1),  # free end (1, 1), extension x = 1
        ((0.5, 1.4), -math.sqrt(0.41), 1),
        ((-0.6, 0.8), -1.0, 0),  # free start (0, 0), extension y = 0
    ]
    x, y = np.array([c[0] for c in cases]).T
    phi, segment = signed_distance(x, y, left_turn)
    np.testing.assert_allclose(phi, [c[1] for c in cases], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(segment, [c[2] for c in cases])

    right_turn = Boundary([(0.0, 0.0), (1.0, 0.0), (1.0, -1.0)])  # fluid: x < 1, y < 0
    x = np.array([1.3, 1.1, 0.9, 0.5])
    y = np.array([0.4, -0.5, -0.05, -0.5])
    # (1.3, 0.4): vertex (1, 0) closest, outside the fluid wedge; the extension of the first
    # segment alone would call it outside too, the extension of the second would not
    phi, _ = signed_distance(x, y, right_turn)
    np.testing.assert_allclose(phi, [-0.5, -0.1, 0.05, 0.5], rtol=0, atol=1e-14)


def test_reversing_a_polyline_flips_the_sign():
    rng = np.random.default_rng(3)
    wavy = Boundary(np.column_stack([np.linspace(0, 3, 9), 0.4 * np.sin(np.linspace(0, 5, 9))]))
    x, y = rng.uniform(-1, 4, 500), rng.uniform(-2, 2, 500)
    phi, _ = signed_distance(x, y, wavy)
    phi_reversed, _ = signed_distance(x, y, wavy.reversed())
    np.testing.assert_allclose(phi_reversed, -phi, rtol=0, atol=1e-14)


@pytest.mark.parametrize("as_edges", [False, True])
def test_square_hand_values(as_edges):
    boundaries = edges_as_boundaries(SQUARE) if as_edges else [Boundary(SQUARE, closed=True)]
    x = np.array([0.5, 0.2, 1.3, 0.5, -0.3, 0.9])
    y = np.array([0.5, 0.7, 1.4, -0.25, -0.4, 0.95])
    expected = [0.5, 0.2, -0.5, -0.25, -0.5, 0.05]
    bset = BoundarySet(boundaries, fluid_inside=True)
    phi, owner, _ = bset.closest(x, y)
    np.testing.assert_allclose(phi, expected, rtol=0, atol=1e-14)
    if as_edges:
        # edges 0: x=0, 1: y=1, 2: x=1, 3: y=0; (-0.3, -0.4) is closest to the corner
        # shared by edges 3 and 0: the tie goes to the lower index
        np.testing.assert_array_equal(owner, [0, 0, 1, 3, 0, 1])
        phi_all = bset.signed_distances(x, y)
        np.testing.assert_allclose(phi_all[0], [0.5, 0.5, 0.5, 0.5], atol=1e-14)
        np.testing.assert_allclose(phi_all[2], [-math.sqrt(1.85), -0.5, -0.5, -math.sqrt(2.05)], atol=1e-14)


@pytest.mark.parametrize("as_edges", [False, True])
def test_l_shape_concave_corner(as_edges):
    boundaries = edges_as_boundaries(L_SHAPE) if as_edges else [Boundary(L_SHAPE, closed=True)]
    x = np.array([0.9, 1.2, 0.9, 0.95, 1.3, 1.5, 1.01, 0.5])
    y = np.array([1.2, 0.9, 0.8, 0.95, 1.4, 1.5, 1.02, 2.5])
    expected = [
        0.1,  # near the vertical edge x = 1, inside; beyond the end of the edge y = 1
        0.1,
        math.sqrt(0.05),  # closest to the reflex vertex (1, 1): pseudo-normal (-1, -1)
        math.sqrt(0.005),
        -0.3,
        -0.5,
        -0.01,
        -0.5,
    ]
    bset = BoundarySet(boundaries, fluid_inside=True)
    phi, _, _ = bset.closest(x, y)
    np.testing.assert_allclose(phi, expected, rtol=0, atol=1e-14)
    if as_edges:
        # every phi_k of a fluid point is positive, including the edge y = 1 (boundary 3)
        # whose straight extension runs through the fluid
        phi_all = bset.signed_distances(x, y)
        assert (phi_all[:4] > 0).all()
        np.testing.assert_allclose(phi_all[0, 3], math.hypot(0.1, 0.2), atol=1e-14)
        assert (phi_all[4:] < 0).all()


@pytest.mark.parametrize("split", [False, True])
@pytest.mark.parametrize("reverse", [False, True])
def test_sharp_corner_needs_the_pseudo_normal(split, reverse):
    """(0, 0) -> (2, 0) -> (0, 1) turns by 153 degrees: the non-fluid side is the thin wedge
    between the two segments. Beyond the vertex (2, 0) the extension of either segment alone
    gets some signs wrong; the pseudo-normal (0, -1) + (1, 2)/sqrt(5) does not."""
    vertices = np.array([(0.0, 0.0), (2.0, 0.0), (0.0, 1.0)])
    parts = [vertices[:2], vertices[1:]] if split else [vertices]
    boundaries = [Boundary(p) for p in parts]
    if reverse:
        boundaries = [b.reversed() for b in boundaries[::-1]]
    sign = -1.0 if reverse else 1.0
    x = np.array([3.0, 2.2, 1.0, 1.0])
    y = np.array([0.5, -1.0, 0.2, -0.3])
    expected = sign * np.array([math.sqrt(1.25), math.sqrt(1.04), -0.2, 0.3])
    bset = BoundarySet(boundaries)
    phi, _, _ = bset.closest(x, y)
    np.testing.assert_allclose(phi, expected, rtol=0, atol=1e-14)
    phi_all = bset.signed_distances(x, y)
    expected_signs = np.broadcast_to(np.sign(expected)[:, None], phi_all.shape)
    np.testing.assert_array_equal(np.sign(phi_all), expected_signs)


@pytest.mark.parametrize("as_edges", [False, True])
def test_pentagon_hand_values(as_edges):
    boundaries = edges_as_boundaries(PENTAGON) if as_edges else [Boundary(PENTAGON, closed=True)]
    bset = BoundarySet(boundaries, box=TWO_PI_BOX, fluid_inside=True)
    phi, owner, segment = bset.closest(np.array([3.0, 0.5]), np.array([3.0, 0.5]))
    # (3, 3) to the edge (5.4, 1.2)-(0.9, 0.7): |cross| / length = 9.3 / sqrt(20.5);
    # (0.5, 0.5) is outside, beyond both edges meeting at (0.9, 0.7)
    np.testing.assert_allclose(phi, [9.3 / math.sqrt(20.5), -math.sqrt(0.2)], rtol=1e-14)
    np.testing.assert_array_equal(owner if as_edges else segment, [4, 0])

    delta = 0.05
    for k in range(5):
        a, b = PENTAGON[k], PENTAGON[(k + 1) % 5]
        t = (b - a) / np.linalg.norm(b - a)
        normal = np.array([t[1], -t[0]])  # right-hand side: the fluid
        mid = 0.5 * (a + b)
        pts = np.array([mid + delta * normal, mid - delta * normal])
        phi, owner, segment = bset.closest(pts[:, 0], pts[:, 1])
        np.testing.assert_allclose(phi, [delta, -delta], rtol=1e-12)
        assert ((owner if as_edges else segment) == k).all()
        # outside a convex vertex along the bisector of the outward normals: distance delta
        c = PENTAGON[(k + 2) % 5]
        t_next = (c - b) / np.linalg.norm(c - b)
        outward = -(normal + np.array([t_next[1], -t_next[0]]))
        outward /= np.linalg.norm(outward)
        interior_half_angle = 0.5 * math.acos(float(np.dot(-t, t_next)))
        inward_point = b - outward * delta
        pts = np.array([b + outward * delta, inward_point])
        phi, _, _ = bset.closest(pts[:, 0], pts[:, 1])
        np.testing.assert_allclose(phi, [-delta, delta * math.sin(interior_half_angle)], rtol=1e-12)


def test_pentagon_is_clockwise_and_chains():
    successor = check_orientation(edges_as_boundaries(PENTAGON), fluid_inside=True)
    np.testing.assert_array_equal(successor, [1, 2, 3, 4, 0])


# ----------------------------------------------------------------------------------------
# the kernels against the plain-Python reference


CONFIGURATIONS = {
    "pentagon_edges_periodic": (edges_as_boundaries(PENTAGON), TWO_PI_BOX, (-0.5, 7.0)),
    "l_shape_edges": (edges_as_boundaries(L_SHAPE), None, (-0.7, 2.7)),
    "square_closed": ([Boundary(SQUARE, closed=True)], None, (-0.5, 1.5)),
    "open_zigzag": (
        [Boundary([(0.0, 0.0), (0.5, 0.6), (1.0, 0.1), (1.4, 0.9)]), Boundary([(1.4, 0.9), (2.0, 0.4)])],
        None,
        (-0.6, 2.6),
    ),
    "channel_lines_x_periodic": (
        [Boundary([(0.0, 0.3), (0.4, 0.5), (1.0, 0.3)]), Boundary([(1.0, -0.3), (0.0, -0.3)])],
        Box(0.0, 1.0, periodic_x=True),
        (-0.8, 1.8),
    ),
}


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
def test_kernel_matches_reference_on_random_points(name):
    boundaries, box, (lo, hi) = CONFIGURATIONS[name]
    periods = box.periods if box is not None else (0.0, 0.0)
    rng = np.random.default_rng(sum(map(ord, name)))
    x, y = rng.uniform(lo, hi, (2, 300))
    bset = BoundarySet(boundaries, box=box)
    phi, owner, _ = bset.closest(x, y)
    phi_all = bset.signed_distances(x, y)
    for i in range(x.size):
        ref_phi, ref_owner = ref_signed_distance(x[i], y[i], boundaries, periods)
        assert phi[i] == pytest.approx(ref_phi, abs=1e-12), (x[i], y[i])
        distances = ref_distance_to_each(x[i], y[i], boundaries, periods)
        np.testing.assert_allclose(np.abs(phi_all[i]), distances, rtol=0, atol=1e-12)
        assert np.all(np.sign(phi_all[i]) == np.sign(ref_phi))
        # the owner is a closest boundary (the reference breaks ties the same way)
        assert distances[owner[i]] == pytest.approx(distances.min(), abs=1e-12)
        if distances.size == 1 or np.sort(distances)[1] - distances.min() > 1e-9:
            assert owner[i] == ref_owner


@pytest.mark.parametrize("vertices", [SQUARE, L_SHAPE, PENTAGON], ids=["square", "l_shape", "pentagon"])
def test_sign_matches_point_in_polygon(vertices):
    rng = np.random.default_rng(11)
    lo, hi = vertices.min(axis=0) - 1.0, vertices.max(axis=0) + 1.0
    x, y = rng.uniform(lo, hi, (2000, 2)).T
    inside = np.array([ref_inside_polygon(px, py, vertices) for px, py in zip(x, y)])
    for boundaries in ([Boundary(vertices, closed=True)], edges_as_boundaries(vertices)):
        phi, _, _ = BoundarySet(boundaries).closest(x, y)
        np.testing.assert_array_equal(phi > 0, inside)


def test_periodic_line_equals_tiled_line():
    """A wavy line over one period, its ends joined across the box, against the same line
    tiled over three periods without periodicity."""
    n = 12
    s = np.linspace(0.0, 1.0, n + 1)
    one_period = np.column_stack([s, 0.15 * np.sin(2 * math.pi * s) + 0.05 * np.cos(6 * math.pi * s)])
    periodic = BoundarySet([Boundary(one_period)], box=Box(0.0, 1.0, periodic_x=True))
    assert periodic.successor.tolist() == [0]
    tiled_vertices = np.vstack(
        [one_period[:-1] + (shift, 0.0) for shift in (-1.0, 0.0, 1.0)] + [one_period[-1:] + (1.0, 0.0)]
    )
    tiled = BoundarySet([Boundary(tiled_vertices)])
    rng = np.random.default_rng(5)
    x, y = rng.uniform(0.0, 1.0, 3000), rng.uniform(-0.6, 0.6, 3000)
    x = np.concatenate([x, [0.0, 1e-3, 0.999]])
    y = np.concatenate([y, [0.2, -0.1, 0.3]])
    phi_periodic, _, _ = periodic.closest(x, y)
    phi_tiled, _, _ = tiled.closest(x, y)
    np.testing.assert_allclose(phi_periodic, phi_tiled, rtol=0, atol=1e-13)
    # a shift by whole periods changes nothing
    phi_shifted, _, _ = periodic.closest(x + 3.0, y)
    np.testing.assert_allclose(phi_shifted, phi_periodic, rtol=0, atol=1e-12)


def test_minimum_image_distance():
    short = Boundary([(0.1, 0.0), (0.3, 0.0)])
    phi, _ = signed_distance(np.array([0.95]), np.array([0.0]), short, Box(0.0, 1.0, periodic_x=True))
    assert phi[0] == pytest.approx(-0.15, abs=1e-14)  # via the image at x = 1.1 (on the extension)
    phi, _ = signed_distance(np.array([0.95]), np.array([-0.2]), short, Box(0.0, 1.0, periodic_x=True))
    assert phi[0] == pytest.approx(math.hypot(0.15, 0.2), abs=1e-14)
    phi, _ = signed_distance(np.array([0.95]), np.array([-0.2]), short)
    assert phi[0] == pytest.approx(math.hypot(0.65, 0.2), abs=1e-14)


# ----------------------------------------------------------------------------------------
# classification of lattices


def check_classification(result, x, y, boundaries, band_widths, kernel_radius, inside):
    kind, owner, phi = result
    np.testing.assert_array_equal(kind == FLUID, inside)
    np.testing.assert_array_equal(owner[kind == FLUID], -1)
    assert set(np.unique(kind)) <= {FLUID, GHOST, FROZEN, DELETED}
    for i in range(x.size):
        d = ref_distance_to_each(x[i], y[i], boundaries)
        if kind[i] == FLUID:
            assert phi[i] == pytest.approx(d.min(), abs=1e-12)
            continue
        k = owner[i]
        assert phi[i] == pytest.approx(-d[k], abs=1e-12)
        assert d[k] <= d.min() + 1e-12  # closer to its owner than to any other boundary
        s = band_widths[k]
        if kind[i] == GHOST:
            assert d[k] < s
        elif kind[i] == FROZEN:
            assert s <= d[k] < s + kernel_radius
        else:
            assert d[k] >= s + kernel_radius


@pytest.mark.parametrize("as_edges", [False, True])
@pytest.mark.parametrize("vertices", [SQUARE, L_SHAPE, PENTAGON], ids=["square", "l_shape", "pentagon"])
def test_classification_of_a_lattice(vertices, as_edges):
    boundaries = edges_as_boundaries(vertices) if as_edges else [Boundary(vertices, closed=True)]
    span = float(np.ptp(vertices, axis=0).max())
    dx = span / 23.0
    kernel_radius = 2.0 * dx
    widths = kernel_radius * (1.0 + 0.25 * np.arange(len(boundaries)))
    margin = widths.max() + kernel_radius + 3 * dx
    x, y = lattice(vertices.min(axis=0) - margin, vertices.max(axis=0) + margin, dx, 0.37 * dx)
    inside = np.array([ref_inside_polygon(px, py, vertices) for px, py in zip(x, y)])
    result = classify(x, y, boundaries, widths, kernel_radius, fluid_inside=True)
    assert inside.sum() > 100 and (result.kind == GHOST).sum() > 50
    assert (result.kind == FROZEN).sum() > 0 and (result.kind == DELETED).sum() > 0
    check_classification(result, x, y, boundaries, widths, kernel_radius, inside)


def test_pentagon_ghost_counts_match_band_areas():
    """Per interface, the band of a convex polygon's edge is a rectangle L_k S plus a quarter
    of the exterior sector S^2 theta at each end (split by the bisector)."""
    band = 0.4
    boundaries = edges_as_boundaries(PENTAGON)
    tangents = np.roll(PENTAGON, -1, axis=0) - PENTAGON
    lengths = np.linalg.norm(tangents, axis=1)
    tangents /= lengths[:, None]
    # exterior angle at vertex k+1 between edge k and edge k+1
    exterior = np.arccos(np.clip(np.sum(tangents * np.roll(tangents, -1, axis=0), axis=1), -1, 1))
    areas = lengths * band + band**2 * (np.roll(exterior, 1) + exterior) / 4.0
    perimeter_of_band = 2 * lengths.sum() + 2 * math.pi * band + 10 * band
    for dx in (0.02, 0.01):
        x, y = lattice((0.0, 0.0), (2 * math.pi, 2 * math.pi), dx, 0.5 * dx)
        counts = classify(x, y, boundaries, band, band, box=TWO_PI_BOX).ghost_counts(5)
        # a lattice count misses at most the cells cut by the band's outline
        np.testing.assert_array_less(np.abs(counts * dx * dx - areas), perimeter_of_band * dx * 1.5)
        assert abs(counts.sum() * dx * dx - areas.sum()) < 2 * perimeter_of_band * dx


def test_poiseuille_inflow_outflow_lines():
    d, dx = 1.0, 0.05
    inflow = Boundary([(0.0, 0.0), (0.0, d)])  # walking up: fluid at x > 0
    outflow = Boundary([(2 * d, d), (2 * d, 0.0)])  # walking down: fluid at x < 2d
    band, radius = 0.25, 0.2
    x, y = lattice((-0.6, 0.0), (2 * d + 0.6, d), dx, 0.5 * dx)
    kind, owner, phi = classify(x, y, [inflow, outflow], [band, band], radius)
    distance_in, distance_out = -x, x - 2 * d
    np.testing.assert_array_equal(kind == FLUID, (x > 0) & (x < 2 * d))
    np.testing.assert_array_equal((kind == GHOST) & (owner == 0), (distance_in > 0) & (distance_in < band))
    np.testing.assert_array_equal((kind == GHOST) & (owner == 1), (distance_out > 0) & (distance_out < band))
    behind = np.maximum(distance_in, distance_out)
    np.testing.assert_array_equal(kind == FROZEN, (behind >= band) & (behind < band + radius))
    np.testing.assert_array_equal(kind == DELETED, behind >= band + radius)
    np.testing.assert_allclose(phi, np.where(x < d, x, 2 * d - x), atol=1e-13)
    rows = int(round(d / dx))
    np.testing.assert_array_equal(
        classify(x, y, [inflow, outflow], band, radius).ghost_counts(2), [5 * rows, 5 * rows]
    )


def test_pentagon_in_periodic_box_differs_only_through_images():
    boundaries = edges_as_boundaries(PENTAGON)
    dx = 2 * math.pi / 64
    x, y = lattice((0.0, 0.0), (2 * math.pi, 2 * math.pi), dx, 0.5 * dx)
    periodic = classify(x, y, boundaries, 4 * dx, 4 * dx, box=TWO_PI_BOX)
    plain = classify(x, y, boundaries, 4 * dx, 4 * dx)
    np.testing.assert_array_equal(periodic.kind == FLUID, plain.kind == FLUID)
    # images can only bring a boundary closer; where they do not, nothing changes
    assert np.all(np.abs(periodic.phi) <= np.abs(plain.phi) + 1e-13)
    same = np.isclose(periodic.phi, plain.phi, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(periodic.kind[same], plain.kind[same])
    # across the seam the top vertex (3.2, 5.7) is 0.58 from the bottom of the box
    nearer = ~same & (periodic.kind != plain.kind)
    assert nearer.sum() > 0


# ----------------------------------------------------------------------------------------
# seed lattice and selection


def test_seed_lattices_tile_the_ghost_bands():
    boundaries = edges_as_boundaries(PENTAGON)
    bset = BoundarySet(boundaries, box=TWO_PI_BOX, fluid_inside=True)
    dx = 2 * math.pi / 80
    band = 5 * dx
    x, y = lattice((0.0, 0.0), (2 * math.pi, 2 * math.pi), dx, 0.5 * dx)
    result = bset.classify(x, y, band, 4 * dx)
    origin = (0.5 * dx, 0.5 * dx)
    for k in range(5):
        sx, sy = seed_lattice(k, bset, band, dx, origin)
        want = (result.kind == GHOST) & (result.owner == k)
        assert sx.size == want.sum() > 0
        # same points, in lattice order (rows from the lowest y, x increasing in a row)
        i = np.rint((sx - origin[0]) / dx).astype(int)
        j = np.rint((sy - origin[1]) / dx).astype(int)
        np.testing.assert_allclose(sx, origin[0] + i * dx, atol=1e-12)
        np.testing.assert_allclose(sy, origin[1] + j * dx, atol=1e-12)
        order = j * 1000 + i
        assert np.all(np.diff(order) > 0)
        got = set(zip(i.tolist(), j.tolist()))
        wi = np.rint((x[want] - origin[0]) / dx).astype(int)
        wj = np.rint((y[want] - origin[1]) / dx).astype(int)
        expected = set(zip(wi.tolist(), wj.tolist()))
        assert got == expected


def test_seed_lattice_across_a_periodic_seam_and_in_a_region():
    line = Boundary([(0.0, 0.5), (0.5, 0.6), (1.0, 0.5)])  # walking +x: fluid below
    box = Box(0.0, 1.0, periodic_x=True)
    dx = 0.05
    sx, sy = seed_lattice(0, [line], 0.2, dx, (0.025, 0.025), box)
    assert sx.min() >= 0.0 and sx.max() < 1.0
    phi, _ = signed_distance(sx, sy, line, box)
    assert np.all((phi <= 0) & (phi > -0.2))
    # every column of the periodic lattice is seeded, seam included
    assert np.unique(np.rint((sx - 0.025) / dx)).size == 20

    inflow = Boundary([(0.0, 0.0), (0.0, 1.0)])
    sx, sy = seed_lattice(0, [inflow], 0.2, dx, (0.025, 0.025), region=(-1.0, 1.0, 0.0, 1.0))
    assert sx.size == 4 * 20  # columns x = -0.025 ... -0.175, rows inside the channel
    sx_all, _ = seed_lattice(0, [inflow], 0.2, dx, (0.025, 0.025))
    assert sx_all.size > sx.size  # without a region the quarter discs beyond the ends count


def test_select_emptiest_picks_the_smallest_sums():
    rng = np.random.default_rng(2)
    sums = rng.integers(0, 6, 200).astype(float)  # many ties
    for n in (0, 1, 17, 200):
        picked = select_emptiest(sums, n)
        reference = sorted(range(sums.size), key=lambda i: (sums[i], i))[:n]
        assert picked.tolist() == reference
    assert select_emptiest(np.array([3.0, 1.0, 1.0, 0.5]), 2).tolist() == [3, 1]


@pytest.mark.parametrize("n", [-1, 5, 1.5, True, "2"])
def test_select_emptiest_rejects_bad_counts(n):
    with pytest.raises(ValueError, match="n="):
        select_emptiest(np.zeros(4), n)


def test_select_emptiest_rejects_bad_sums():
    with pytest.raises(ValueError, match="kernel_sums"):
        select_emptiest(np.array([1.0, np.nan]), 1)
    with pytest.raises(ValueError, match="kernel_sums"):
        select_emptiest(np.zeros((2, 2)), 1)


# ----------------------------------------------------------------------------------------
# validation errors


def test_too_few_vertices():
    with pytest.raises(ValueError, match="closed boundary needs at least 3"):
        Boundary([(0.0, 0.0), (1.0, 0.0)], closed=True)
    with pytest.raises(ValueError, match="open boundary needs at least 2"):
        Boundary([(0.0, 0.0)])
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        Boundary([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0)])


def test_non_finite_vertex():
    with pytest.raises(ValueError, match=r"vertices\[1\]"):
        Boundary([(0.0, 0.0), (np.nan, 1.0), (2.0, 0.0)])


def test_open_polyline_where_closed_is_needed():
    with pytest.raises(ValueError, match="needs closed loops, but boundary 0 ends at"):
        check_orientation([Boundary(PENTAGON)], fluid_inside=True)
    with pytest.raises(ValueError, match="boundary 3 ends at"):
        BoundarySet(edges_as_boundaries(PENTAGON)[:4], fluid_inside=True)
    # a line joined to itself across a periodic box encloses nothing
    line = Boundary([(1.0, 0.5), (0.0, 0.5)])
    box = Box(0.0, 1.0, periodic_x=True)
    assert check_orientation([line], box).tolist() == [0]
    with pytest.raises(ValueError, match="wraps around the periodic box"):
        check_orientation([line], box, fluid_inside=False)


@pytest.mark.parametrize(
    "vertices, closed, segments",
    [
        ([(0, 0), (1, 1), (1, 0), (0, 1)], False, (0, 2)),  # crossing
        ([(0, 0), (1, 1), (1, 0), (0, 1)], True, (0, 2)),  # bow-tie polygon
        ([(0, 0), (2, 0), (2, 1), (1, 0), (1, -1)], False, (0, 2)),  # touching at a vertex
        ([(0, 0), (1, 0), (0.5, 0)], False, (0, 1)),  # folding back
        ([(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)], False, (0, 3)),  # ends touch: not closed
    ],
)
def test_self_intersection(vertices, closed, segments):
    i, j = segments
    with pytest.raises(ValueError, match=rf"segment {i} .* and segment {j} .* cross or touch"):
        Boundary(vertices, closed=closed)


def test_zero_length_segment():
    with pytest.raises(ValueError, match=r"segment 1 from \(1, 0\) to \(1, 0\) has zero length"):
        Boundary([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (2.0, 1.0)])
    with pytest.raises(ValueError, match="segment 3 from .* has zero length"):
        Boundary([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0)], closed=True)


def test_inconsistent_orientation():
    edges = edges_as_boundaries(PENTAGON)
    with pytest.raises(ValueError, match="boundaries 1 and 2 both start at"):
        check_orientation([edges[0], edges[1], edges[0].reversed()])
    with pytest.raises(ValueError, match="boundaries 0 and 1 both end at"):
        check_orientation([edges[0], edges[1].reversed()])
    reversed_loop = [e.reversed() for e in edges]
    check_orientation(reversed_loop)  # consistent chaining, orientation not declared
    ccw = r"boundaries \d and \d close a loop .*counterclockwise.*fluid_inside=True"
    with pytest.raises(ValueError, match=ccw):
        check_orientation(reversed_loop, fluid_inside=True)
    cw = r"boundaries \d and \d close a loop .*\(clockwise\).*fluid_inside=False"
    with pytest.raises(ValueError, match=cw):
        check_orientation(edges, fluid_inside=False)
    with pytest.raises(ValueError, match="boundary 0 closes a loop"):
        ccw_polygon = [Boundary(PENTAGON[::-1], closed=True)]
        classify(np.zeros(1), np.zeros(1), ccw_polygon, 1.0, 0.5, fluid_inside=True)
    check_orientation(reversed_loop, fluid_inside=False)


def test_boundaries_that_cross():
    with pytest.raises(ValueError, match="boundaries 0 and 1 cross or touch"):
        BoundarySet([Boundary([(0.0, 0.0), (1.0, 0.0)]), Boundary([(0.5, -1.0), (0.5, 1.0)])])
    with pytest.raises(ValueError, match="boundaries 0 and 1 cross or touch"):
        BoundarySet([Boundary(SQUARE, closed=True), Boundary([(1.0, 0.5), (2.0, 0.5)])])
    # across the periodic seam: the second line's image crosses the first
    with pytest.raises(ValueError, match="boundaries 0 and 1 cross or touch"):
        BoundarySet(
            [Boundary([(0.1, 0.0), (0.1, 1.0)]), Boundary([(0.8, 0.5), (1.3, 0.5)])],
            box=Box(0.0, 1.0, periodic_x=True),
        )


def test_band_thinner_than_kernel_radius():
    with pytest.raises(ValueError, match=r"band_widths\[2\]=0.15 of interface 2 is below kernel_radius=0.2"):
        classify(np.zeros(1), np.zeros(1), edges_as_boundaries(PENTAGON), [0.3, 0.3, 0.15, 0.3, 0.3], 0.2)
    with pytest.raises(ValueError, match="one width per interface"):
        classify(np.zeros(1), np.zeros(1), edges_as_boundaries(PENTAGON), [0.3, 0.3], 0.2)
    with pytest.raises(ValueError, match="kernel_radius"):
        classify(np.zeros(1), np.zeros(1), edges_as_boundaries(PENTAGON), 0.3, -1.0)


def test_bad_points_and_lattice_parameters():
    bset = BoundarySet(edges_as_boundaries(PENTAGON), box=TWO_PI_BOX)
    with pytest.raises(ValueError, match="point 1"):
        bset.closest(np.array([0.0, np.inf]), np.zeros(2))
    with pytest.raises(ValueError, match="equal length"):
        bset.closest(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="does not divide the period"):
        bset.seed_lattice(0, 0.5, 0.3)
    with pytest.raises(ValueError, match="boundary_index=5"):
        bset.seed_lattice(5, 0.5, 2 * math.pi / 64)
    with pytest.raises(ValueError, match="dx="):
        bset.seed_lattice(0, 0.5, 0.0)
    with pytest.raises(ValueError, match="spans .* more than the period"):
        BoundarySet([Boundary([(0.0, 0.0), (1.5, 0.0)])], box=Box(0.0, 1.0, periodic_x=True))
    with pytest.raises(ValueError, match="x_max"):
        Box(1.0, 1.0, periodic_x=True)
    with pytest.raises(ValueError, match="finite"):
        Box(0.0, math.inf, periodic_x=True)


def test_kind_codes_match_the_particle_kinds():
    particles = pytest.importorskip("hybrid.sph.particles")
    kinds = particles.ParticleKind
    assert (FLUID, GHOST, FROZEN) == (kinds.FLUID, kinds.GHOST, kinds.FROZEN)
    assert DELETED not in {int(k) for k in kinds}
