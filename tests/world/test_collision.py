"""Polygon footprint distances: numba kernels against their plain references, and both against
brute force (shapely, and dense sampling of the boundaries)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from ftnav.robot.footprint import jackal_footprint
from ftnav.world.collision import (
    footprint_raster_sd,
    footprint_world_sd,
    polygon_circle_sd,
    polygon_circle_sd_reference,
    polygon_polygon_sd,
    polygon_polygon_sd_reference,
    polygon_raster_sd,
    polygon_raster_sd_reference,
    polygon_segment_sd,
    polygon_segment_sd_reference,
    posed_polygon,
)
from ftnav.world.shapes import Circle, Polygon, Rect, Wall, primitives_of

shapely = pytest.importorskip("shapely")

SETTINGS = settings(derandomize=True, deadline=None, max_examples=150)
coord = st.floats(-1.5, 1.5, allow_nan=False)


@st.composite
def star_polygons(draw, centre=None):
    """Simple polygons: star-shaped about a centre (angles strictly increasing)."""
    k = draw(st.integers(3, 9))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=k, max_size=k)))
    ang = np.cumsum(gaps) / gaps.sum() * 2 * np.pi + draw(st.floats(0, 2 * np.pi))
    rad = np.array(draw(st.lists(st.floats(0.1, 0.8), min_size=k, max_size=k)))
    c = centre if centre is not None else (draw(coord), draw(coord))
    return np.stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)], axis=1)


@st.composite
def footprints(draw):
    """A posed footprint: a random star polygon or the Jackal at a random pose."""
    if draw(st.booleans()):
        return draw(star_polygons(centre=(0.0, 0.0)))
    x, y, th = draw(coord), draw(coord), draw(st.floats(-np.pi, np.pi))
    return posed_polygon(jackal_footprint().points_m, x, y, th)


def _interiors_meet(a, b) -> bool:
    return bool(shapely.relate_pattern(a, b, "T********"))


def _sampled(P: np.ndarray, n: int = 100) -> np.ndarray:
    """Points along the closed polyline ``P`` (every edge split into ``n`` pieces)."""
    t = np.linspace(0, 1, n, endpoint=False)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in zip(P, np.roll(P, -1, axis=0), strict=True)])


# -- kernel == reference ----------------------------------------------------------------------
@SETTINGS
@given(footprints(), coord, coord, st.floats(0.02, 1.0))
def test_circle_kernel_matches_reference_and_shapely(P, cx, cy, r) -> None:
    d = polygon_circle_sd(P, cx, cy, r)
    assert d == pytest.approx(polygon_circle_sd_reference(P, cx, cy, r), abs=1e-12)
    poly, pt = shapely.Polygon(P), shapely.Point(cx, cy)
    dc = pt.distance(poly.exterior)
    truth = (-dc if poly.contains(pt) else dc) - r  # the documented value, inside and out
    assert d == pytest.approx(truth, abs=1e-9)
    disc = pt.buffer(r, quad_segs=256)
    if abs(d) > 1e-3:  # away from tangency, where the 1024-gon differs from the disc
        assert (d < 0) == _interiors_meet(poly, disc)


@SETTINGS
@given(footprints(), coord, coord, coord, coord)
def test_segment_kernel_matches_reference_and_shapely(P, x1, y1, x2, y2) -> None:
    d = polygon_segment_sd(P, x1, y1, x2, y2)
    assert d == pytest.approx(polygon_segment_sd_reference(P, x1, y1, x2, y2), abs=1e-12)
    poly, line = shapely.Polygon(P), shapely.LineString([(x1, y1), (x2, y2)])
    dist = poly.distance(line)
    if d > 0:
        assert d == pytest.approx(dist, abs=1e-9)
    elif d < 0:
        assert dist == 0.0 and _interiors_meet(line, poly)
    if dist > 1e-9:
        assert d > 0
    elif poly.intersection(line).length > 1e-7 and not poly.exterior.contains(line):
        assert d < 0  # the wall enters the interior


@SETTINGS
@given(footprints(), star_polygons())
def test_polygon_kernel_matches_reference_and_shapely(P, Q) -> None:
    d = polygon_polygon_sd(P, Q)
    assert d == pytest.approx(polygon_polygon_sd_reference(P, Q), abs=1e-12)
    a, b = shapely.Polygon(P), shapely.Polygon(Q)
    dist = a.distance(b)
    if d > 0:
        assert d == pytest.approx(dist, abs=1e-9)
    if dist > 1e-9:
        assert d > 0
    area = a.intersection(b).area
    if area > 1e-9:
        assert d < 0
    if d < -1e-9:
        assert area > 0
        # the depth of a point inside one of them: no more than that one's inscribed radius
        assert -d <= math.sqrt(max(a.area, b.area) / math.pi) + 1e-9


@SETTINGS
@given(footprints(), star_polygons())
def test_positive_distance_against_dense_sampling(P, Q) -> None:
    d = polygon_polygon_sd(P, Q)
    if d <= 0:
        return
    A, B = _sampled(P), _sampled(Q)
    brute = cKDTree(B).query(A)[0].min()
    spacing = max(np.hypot(*np.diff(A, axis=0).T).max(), np.hypot(*np.diff(B, axis=0).T).max())
    assert d <= brute + 1e-12  # the exact distance is never above a sampled one
    assert brute - d <= spacing  # and the sampled one converges to it


@st.composite
def rasters(draw):
    h, w = draw(st.integers(2, 9)), draw(st.integers(2, 9))
    bits = draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))
    occ = np.array(bits, dtype=bool).reshape(h, w)
    res = draw(st.sampled_from([0.1, 0.25, 0.3]))
    return occ, res, (draw(coord), draw(coord))


@SETTINGS
@given(footprints(), rasters())
def test_raster_kernels_match_reference_and_shapely(P, raster) -> None:
    from scipy.ndimage import distance_transform_edt

    occ, res, (x0, y0) = raster
    ref = polygon_raster_sd_reference(P, occ, res, x0, y0)
    assert polygon_raster_sd(P, occ, res, x0, y0) == pytest.approx(ref, abs=1e-12)
    if not occ.any():
        assert ref == math.inf
        return
    cells = shapely.union_all([shapely.box(x0 + ix * res, y0 + iy * res, x0 + (ix + 1) * res, y0 + (iy + 1) * res)
                               for iy, ix in zip(*np.nonzero(occ), strict=True)])
    poly = shapely.Polygon(P)
    dist = poly.distance(cells)
    if ref > 0:
        assert ref == pytest.approx(dist, abs=1e-9)
    if poly.intersection(cells).area > 1e-9:
        assert ref < 0
    # the fast kernel, for the polygon posed at the origin (local == world)
    edt = distance_transform_edt(~occ) * res
    fast = footprint_raster_sd(np.ascontiguousarray(P), 0.0, 0.0, 0.0, occ, edt, res, x0, y0, 100.0)
    if ref > 0 or fast > 0:
        assert fast == pytest.approx(ref, abs=1e-12)
    else:
        assert fast <= 0 and (fast < 0) == (ref < 0)
    lower = footprint_raster_sd(np.ascontiguousarray(P), 0.0, 0.0, 0.0, occ, edt, res, x0, y0, 0.0)
    assert lower <= ref + 1e-12  # beyond exact_within_m: a lower bound


# -- the world kernel: exact min over every primitive, despite culling -------------------------
@st.composite
def worlds(draw):
    shapes = []
    for _ in range(draw(st.integers(1, 6))):
        kind = draw(st.sampled_from(["circle", "rect", "polygon", "wall"]))
        if kind == "circle":
            shapes.append(Circle((draw(coord) * 2, draw(coord) * 2), draw(st.floats(0.05, 0.6))))
        elif kind == "rect":
            shapes.append(Rect((draw(coord) * 2, draw(coord) * 2), (draw(st.floats(0.1, 1)), draw(st.floats(0.1, 1))),
                               draw(st.floats(-3, 3))))
        elif kind == "polygon":
            shapes.append(Polygon(tuple(map(tuple, draw(star_polygons()) * 2))))
        else:
            shapes.append(Wall((draw(coord) * 2, draw(coord) * 2), (draw(coord) * 2 + 0.01, draw(coord) * 2)))
    return shapes


def _brute_world(P: np.ndarray, shapes) -> float:
    best = math.inf
    for sh in shapes:
        if isinstance(sh, Circle):
            best = min(best, polygon_circle_sd_reference(P, *sh.center_m, sh.radius_m))
        elif isinstance(sh, Polygon):
            best = min(best, polygon_polygon_sd_reference(P, sh.array))
        else:
            best = min(best, polygon_segment_sd_reference(P, *sh.start_m, *sh.end_m))
    return best


@SETTINGS
@given(worlds(), coord, coord, st.floats(-np.pi, np.pi))
def test_world_kernel_is_the_minimum_over_obstacles(shapes, x, y, th) -> None:
    local = jackal_footprint().points_m
    prim = primitives_of(shapes)
    d = footprint_world_sd(np.ascontiguousarray(local), x, y, th, prim.circles, prim.segments, prim.poly_ranges)
    truth = _brute_world(posed_polygon(local, x, y, th), shapes)
    if truth > 0 or d > 0:
        assert d == pytest.approx(truth, abs=1e-12)
    else:  # both overlap; culling may report another overlapping obstacle's value
        assert d <= 0 and (d < 0) == (truth < 0)


def test_empty_world_is_infinitely_far() -> None:
    prim = primitives_of([])
    local = np.ascontiguousarray(jackal_footprint().points_m)
    assert footprint_world_sd(local, 0.0, 0.0, 0.0, prim.circles, prim.segments, prim.poly_ranges) == math.inf


def test_hand_values() -> None:
    sq = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    assert polygon_circle_sd(sq, 2.0, 0.0, 0.5) == pytest.approx(1.0)
    assert polygon_circle_sd(sq, 1.5, 1.5, 0.1) == pytest.approx(math.sqrt(2) - 0.1)
    assert polygon_circle_sd(sq, 0.0, 0.0, 0.1) == pytest.approx(-0.6)
    assert polygon_segment_sd(sq, 1.0, -2.0, 1.0, 2.0) == pytest.approx(0.5)
    assert polygon_segment_sd(sq, 0.5, -2.0, 0.5, 2.0) == 0.0  # along an edge: touching
    assert polygon_segment_sd(sq, 0.3, -2.0, 0.3, 2.0) == pytest.approx(-0.2)  # crossing: chord midpoint depth
    assert polygon_polygon_sd(sq, sq + [1.0, 0.0]) == 0.0  # sharing an edge: touching
    assert polygon_polygon_sd(sq, sq + [2.0, 2.0]) == pytest.approx(math.sqrt(2))
    assert polygon_polygon_sd(sq, 0.25 * sq) == pytest.approx(-0.375)  # inside: vertex depth
