"""Footprint value type, the Jackal preset, and RobotParams' footprint field."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.robot.diffdrive import RobotParams, preset
from ftnav.robot.footprint import Footprint, footprint_problem, jackal_footprint, polygon_area

shapely = pytest.importorskip("shapely")


def test_jackal_is_the_union_of_chassis_and_wheels() -> None:
    fp = jackal_footprint()
    box = shapely.box(-0.21, -0.155, 0.21, 0.155)
    wheels = [shapely.box(x - 0.098, y - 0.02, x + 0.098, y + 0.02) for x in (-0.131, 0.131) for y in (-0.1878, 0.1878)]
    bridges = [shapely.box(x - 0.098, -0.1678, x + 0.098, -0.155) for x in (-0.131, 0.131)]
    bridges += [shapely.box(x - 0.098, 0.155, x + 0.098, 0.1678) for x in (-0.131, 0.131)]
    poly = shapely.Polygon(fp.points_m)
    assert poly.is_valid and polygon_area(fp.points_m) > 0  # simple, counter-clockwise
    assert poly.symmetric_difference(shapely.union_all([box, *wheels, *bridges])).area < 1e-12
    assert poly.contains(shapely.union_all([box, *wheels]))
    lo, hi = fp.points_m.min(axis=0), fp.points_m.max(axis=0)
    assert hi - lo == pytest.approx([0.458, 0.4156], abs=1e-12)
    assert fp.inscribed_radius_m == pytest.approx(0.155)
    assert fp.circumscribed_radius_m == pytest.approx(math.hypot(0.229, 0.2078))


def test_jackal_preset_uses_the_polygon_and_its_circumscribed_radius() -> None:
    r = preset("jackal")
    assert not r.footprint.is_circle and r.footprint == jackal_footprint()
    assert r.radius_m == pytest.approx(0.3092278, abs=1e-6)
    disc = r.with_overrides(radius_m=0.3)
    assert disc.footprint == Footprint.circle(0.3) and disc.radius_m == 0.3
    sq = Footprint.polygon([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])
    back = disc.with_overrides(footprint=sq)
    assert back.radius_m == pytest.approx(math.sqrt(0.02)) and back.footprint == sq


def test_circle_robots_are_unchanged() -> None:
    p = preset("paper")
    assert p.footprint == Footprint.circle(0.175) and p.radius_m == 0.175
    assert RobotParams().footprint.is_circle
    assert p.with_overrides(wheel_base_m=0.4).footprint == p.footprint
    with pytest.raises(ValueError, match="differs"):
        RobotParams(radius_m=0.2, footprint=Footprint.circle(0.3))


def test_orientation_radii_and_posing() -> None:
    cw = [[0.3, 0.1], [0.3, -0.1], [-0.1, -0.1], [-0.1, 0.1]]
    fp = Footprint.polygon(cw)
    assert polygon_area(fp.points_m) == pytest.approx(0.08)  # reversed to CCW
    assert fp.inscribed_radius_m == pytest.approx(0.1)
    assert fp.circumscribed_radius_m == pytest.approx(math.hypot(0.3, 0.1))
    assert fp.front_m == pytest.approx(0.3)
    assert Footprint.polygon([[1, 1], [2, 1], [2, 2]]).inscribed_radius_m == 0.0  # origin outside
    one = fp.at([1.0, 2.0, math.pi / 2])
    assert one.shape == (4, 2)
    i = int(np.flatnonzero((fp.points_m == [0.3, 0.1]).all(axis=1))[0])
    np.testing.assert_allclose(one[i], [0.9, 2.3], atol=1e-12)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, math.pi / 2]])
    batch = fp.at(poses)
    assert batch.shape == (2, 4, 2)
    np.testing.assert_allclose(batch[1], one)
    np.testing.assert_allclose(batch[0], fp.points_m)
    assert fp.points_m.flags.writeable is False
    again = pickle.loads(pickle.dumps(fp))
    assert again == fp and again.points_m.flags.writeable is False
    assert fp == Footprint.polygon(cw[::-1]) and hash(fp) == hash(Footprint.polygon(cw[::-1]))


@settings(derandomize=True, deadline=None, max_examples=60)
@given(st.floats(0.05, 2.0), st.integers(3, 64))
def test_circle_as_polygon_contains_the_disc(r: float, n: int) -> None:
    fp = Footprint.circle(r)
    assert fp.is_circle and fp.points_m.shape == (0, 2)
    poly = fp.as_polygon(n)
    assert poly.shape == (n, 2) and polygon_area(poly) > 0
    # every edge is tangent to the disc or outside it
    a, b = poly, np.roll(poly, -1, axis=0)
    mid = 0.5 * (a + b)
    assert np.hypot(*mid.T).min() == pytest.approx(r, rel=1e-12)
    assert shapely.Polygon(poly).contains(shapely.Point(0, 0).buffer(r * (1 - 1e-9), quad_segs=64))


@pytest.mark.parametrize(
    ("points", "reason"),
    [
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "not a simple polygon"),
        ([[0, 0], [1, 0], [2, 0]], "zero area"),
        ([[0, 0], [1, 0]], "at least 3 points"),
        ([[0, 0], [1, 0], [float("nan"), 1]], "finite"),
        ([[0, 0], [1, 0], [1, 1], [1, 0], [0, 1]], "repeated vertices"),
    ],
)
def test_bad_polygons_are_named(points, reason) -> None:
    assert reason in footprint_problem(points)


def test_constructor_rejects_what_it_can_check() -> None:
    with pytest.raises(ValueError, match="at least 3"):
        Footprint.polygon([[0, 0], [1, 0]])
    with pytest.raises(ValueError, match="zero area"):
        Footprint.polygon([[0, 0], [1, 0], [2, 0]])
    with pytest.raises(ValueError, match="finite"):
        Footprint.polygon([[0, 0], [1, 0], [math.inf, 1]])
    with pytest.raises(ValueError, match="radius"):
        Footprint.circle(0.0)
