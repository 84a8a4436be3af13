"""The angular-culling circle caster equals the plain analytic caster bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.sensors.raycast_shapes import cast_rays_circles_culled, cast_rays_shapes, cast_rays_shapes_reference
from ftnav.sensors.types import LaserConfig


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([(360.0, 64), (360.0, 360), (200.0, 200), (240.0, 61), (90.0, 7)]),
       st.floats(-7.0, 7.0), st.sampled_from([1.0, 4.0, 10.0]))
def test_culled_equals_unculled(seed, laser, th, range_max):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(0, 25))
    circles = np.column_stack([rng.uniform(-5, 5, (k, 2)), rng.uniform(0.05, 1.0, k)])
    ox, oy = rng.uniform(-5, 5, 2)
    if rng.random() < 0.2 and k:  # rays tangent to a circle: the culling margin's hardest case
        c = circles[0]
        d = np.hypot(c[0] - ox, c[1] - oy)
        th = float(np.arctan2(c[1] - oy, c[0] - ox) - np.arcsin(min(c[2] / d, 1.0)))
    lz = LaserConfig(fov_rad=np.deg2rad(laser[0]), n_beams=laser[1], range_max_m=range_max)
    rel = lz.angles_rad
    out = np.empty(rel.size)
    cast_rays_circles_culled(ox, oy, th, rel, float(rel[0]), float(rel[1] - rel[0]), circles, range_max, out)
    ref = cast_rays_shapes(ox, oy, th + rel, circles, np.zeros((0, 4)), range_max)
    assert np.array_equal(out, ref)
    assert np.allclose(out, cast_rays_shapes_reference(ox, oy, th + rel, circles, np.zeros((0, 4)), range_max))
