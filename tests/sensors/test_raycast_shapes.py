import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.sensors.raycast_shapes import (
    cast_rays_shapes,
    cast_rays_shapes_batch,
    cast_rays_shapes_reference,
)


def _brute(ox, oy, a, circles, segments, rmax, step=1e-4):
    """March along the ray and return the first sample inside a circle or just past a crossing
    of a segment (side change while between its end points): coarse, agrees to ~step."""
    t = np.arange(0, rmax, step)
    x, y = ox + t * np.cos(a), oy + t * np.sin(a)
    hit = np.zeros_like(t, dtype=bool)
    for cx, cy, r in circles:
        hit |= (x - cx) ** 2 + (y - cy) ** 2 <= r**2
    for x1, y1, x2, y2 in segments:
        side = np.sign((x2 - x1) * (y - y1) - (y2 - y1) * (x - x1))
        along = ((x - x1) * (x2 - x1) + (y - y1) * (y2 - y1)) / ((x2 - x1) ** 2 + (y2 - y1) ** 2)
        cross = np.zeros_like(hit)
        cross[1:] = (side[1:] != side[:-1]) & (along[1:] >= 0) & (along[1:] <= 1)
        hit |= cross
    i = np.argmax(hit)
    return t[i] if hit.any() else rmax


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_kernel_equals_reference_on_random_worlds(seed):
    rng = np.random.default_rng(seed)
    circles = np.column_stack([rng.uniform(-4, 4, (6, 2)), rng.uniform(0.05, 0.6, 6)])
    segments = rng.uniform(-4, 4, (8, 4))
    o = rng.uniform(-1, 1, 2)
    a = rng.uniform(-np.pi, np.pi, 64)
    r1 = cast_rays_shapes(o[0], o[1], a, circles, segments, 8.0)
    r2 = cast_rays_shapes_reference(o[0], o[1], a, circles, segments, 8.0)
    assert np.allclose(r1, r2, atol=1e-12)


def test_against_brute_force_marching():
    rng = np.random.default_rng(3)
    circles = np.column_stack([rng.uniform(-3, 3, (4, 2)), rng.uniform(0.2, 0.5, 4)])
    segments = rng.uniform(-3, 3, (3, 4))
    for a in np.linspace(-np.pi, np.pi, 12, endpoint=False):
        if any((c[0]) ** 2 + c[1] ** 2 <= c[2] ** 2 for c in circles):
            continue
        exact = cast_rays_shapes(0.0, 0.0, np.array([a]), circles, segments, 5.0)[0]
        assert abs(exact - _brute(0.0, 0.0, a, circles, segments, 5.0, 2e-3)) <= 4e-3


def test_inside_circle_reads_zero_and_miss_reads_max():
    c = np.array([[0.0, 0.0, 1.0]])
    assert cast_rays_shapes(0.2, 0.0, np.array([0.0]), c, np.zeros((0, 4)), 5.0)[0] == 0.0
    assert cast_rays_shapes(3.0, 0.0, np.array([0.0]), c, np.zeros((0, 4)), 5.0)[0] == 5.0


def test_batch_equals_serial():
    rng = np.random.default_rng(1)
    circles = np.column_stack([rng.uniform(-4, 4, (5, 2)), rng.uniform(0.1, 0.4, 5)])
    segments = rng.uniform(-4, 4, (5, 4))
    origins = rng.uniform(-1, 1, (7, 2))
    angles = rng.uniform(-np.pi, np.pi, (7, 30))
    b = cast_rays_shapes_batch(origins, angles, circles, segments, 6.0)
    for i in range(7):
        assert np.array_equal(b[i], cast_rays_shapes(origins[i, 0], origins[i, 1], angles[i], circles, segments, 6.0))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_grouped_culling_equals_unculled(seed):
    from ftnav.sensors.raycast_shapes import cast_rays_grouped
    from ftnav.world.shapes import Circle, Rect, Wall, primitives_of

    rng = np.random.default_rng(seed)
    shapes = [Rect(rng.uniform(-4, 4, 2), rng.uniform(0.1, 2, 2), rng.uniform(-3, 3)) for _ in range(6)]
    shapes += [
        Circle(tuple(rng.uniform(-4, 4, 2)), 0.3),
        Wall(tuple(rng.uniform(-4, 4, 2)), tuple(rng.uniform(-4, 4, 2))),
    ]
    p = primitives_of(shapes)
    o = rng.uniform(-4, 4, 2)
    a = rng.uniform(-np.pi, np.pi, 100)
    r1 = cast_rays_shapes(o[0], o[1], a, p.circles, p.segments, 9.0)
    r2 = cast_rays_grouped(o[0], o[1], a, p.circles, p.segments, p.groups, p.group_bounds, 9.0)
    assert np.array_equal(r1, r2)
