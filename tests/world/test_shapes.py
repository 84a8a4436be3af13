import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.world.shapes import Circle, Rect, Wall, primitives_of, signed_distance
from ftnav.world.world import DynamicObstacle, World


def _brute_polygon_distance(p, poly, n=4000):
    pts = poly.array
    d = np.inf
    for a, b in zip(pts, np.roll(pts, -1, 0), strict=True):
        t = np.linspace(0, 1, n)[:, None]
        q = a + t * (b - a)
        d = min(d, float(np.min(np.hypot(*(q - p).T))))
    from matplotlib.path import Path

    inside = Path(pts).contains_point(p)
    return -d if inside else d


@settings(max_examples=60, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.2, 2), st.floats(0.2, 2), st.floats(-3.1, 3.1))
def test_rect_signed_distance_against_brute_force(px, py, lx, ly, yaw):
    r = Rect((0.3, -0.2), (lx, ly), yaw)
    d = signed_distance([[px, py]], primitives_of([r]))[0]
    assert abs(d - _brute_polygon_distance(np.array([px, py]), r)) < 2e-3


@given(st.floats(-3, 3), st.floats(-3, 3))
def test_circle_and_wall_distance(px, py):
    prim = primitives_of([Circle((1.0, 1.0), 0.5), Wall((-1.0, -1.0), (1.0, -1.0))])
    d = signed_distance([[px, py]], prim)[0]
    dc = np.hypot(px - 1, py - 1) - 0.5
    cx = min(max(px, -1.0), 1.0)
    dw = np.hypot(px - cx, py + 1)
    assert abs(d - min(dc, dw)) < 1e-9


def test_dynamic_obstacle_moves_and_appears():
    d = DynamicObstacle(
        Circle((0.0, 0.0), 0.2), appear_s=10.0, disappear_s=30.0, path_m=((0, 0), (2, 0)), speed_mps=0.1
    )
    w = World([], [d])
    assert np.isinf(w.clearance([[0.0, 0.0]], 5.0)[0])
    assert abs(w.clearance([[1.0, 0.0]], 20.0)[0] - (-0.2)) < 1e-9  # at (1, 0) after 10 s
    assert np.isinf(w.clearance([[1.0, 0.0]], 31.0)[0])


def test_raster_clearance_exact():
    from ftnav.world.grid import Grid

    occ = np.zeros((20, 20), bool)
    occ[10, 10] = True  # square [1.0, 1.1] x [1.0, 1.1]
    w = World(raster=Grid(occ, 0.1))
    assert abs(w.clearance([[1.05, 1.5]])[0] - 0.4) < 1e-9
    assert abs(w.clearance([[0.7, 0.6]])[0] - 0.5) < 1e-9  # corner (1.0, 1.0): hypot(0.3, 0.4)
    assert w.clearance([[1.05, 1.05]])[0] == 0.0


def test_raster_clearance_against_brute_force_random():
    from ftnav.world.grid import Grid

    rng = np.random.default_rng(0)
    occ = rng.random((40, 50)) < 0.03
    w = World(raster=Grid(occ, 0.1, (-1.0, 2.0)), exact_raster_within_m=10.0)
    iy, ix = np.nonzero(occ)
    for p in rng.uniform([-1.2, 1.8], [4.2, 6.2], (200, 2)):
        sx, sy = -1.0 + ix * 0.1, 2.0 + iy * 0.1
        dx = np.maximum(np.maximum(sx - p[0], p[0] - (sx + 0.1)), 0)
        dy = np.maximum(np.maximum(sy - p[1], p[1] - (sy + 0.1)), 0)
        assert abs(w.clearance([p])[0] - np.hypot(dx, dy).min()) < 1e-9
    # beyond the exact range the value is a lower bound, at most 3 res / sqrt(2) below
    w2 = World(raster=Grid(occ, 0.1, (-1.0, 2.0)), exact_raster_within_m=0.0)
    for p in rng.uniform([-1.0, 2.0], [4.0, 6.0], (200, 2)):  # inside the raster
        sx, sy = -1.0 + ix * 0.1, 2.0 + iy * 0.1
        dx = np.maximum(np.maximum(sx - p[0], p[0] - (sx + 0.1)), 0)
        dy = np.maximum(np.maximum(sy - p[1], p[1] - (sy + 0.1)), 0)
        true = np.hypot(dx, dy).min()
        got = w2.clearance([p])[0]
        assert got <= true + 1e-9 and got >= true - 0.3 * 0.7072
