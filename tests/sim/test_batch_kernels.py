"""The batched simulator's own kernels against their plain references."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.sensors.raycast_shapes import cast_rays_shapes, cast_rays_shapes_reference
from ftnav.sensors.types import LaserConfig
from ftnav.sim.batch_kernels import ATAN2_APPROX_ERR_RAD, atan2_approx, cast_shapes_fused


def test_atan2_approx_error_is_bounded():
    a = np.linspace(-math.pi, math.pi, 200_001)
    for rho in (1e-3, 1.0, 37.0):
        xs, ys = rho * np.cos(a), rho * np.sin(a)
        err = max(abs(atan2_approx(y, x) - math.atan2(y, x)) for x, y in zip(xs.tolist(), ys.tolist(), strict=True))
        assert err < ATAN2_APPROX_ERR_RAD
    for x, y in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (-1.0, -1e-300), (1.0, 1.0)):
        assert abs(atan2_approx(y, x) - math.atan2(y, x)) < ATAN2_APPROX_ERR_RAD


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.integers(0, 10_000), st.sampled_from([(360.0, 64), (360.0, 360), (200.0, 200), (240.0, 61), (90.0, 7)]),
       st.floats(-7.0, 7.0), st.sampled_from([1.0, 4.0, 10.0]))
def test_fused_cast_equals_plain_cast(seed, laser, th, range_max):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(0, 25))
    circles = np.column_stack([rng.uniform(-5, 5, (k, 2)), rng.uniform(0.0, 1.0, k)])
    ox, oy = rng.uniform(-5, 5, 2)
    n_seg = int(rng.integers(0, 12))
    segs = rng.uniform(-6, 6, (n_seg, 4))
    if n_seg and rng.random() < 0.5:  # segments through, from, towards and along the origin
        segs[0] = (ox - 1.0, oy - 0.5, ox + 2.0, oy + 1.0)
        segs[-1, :2] = (ox, oy)
        if n_seg > 2:
            segs[1] = (ox + 1.0, oy, ox + 3.0, oy)  # collinear with the beam along +x
            segs[2, 2:] = segs[2, :2]  # degenerate
    if rng.random() < 0.3:
        circles, k = circles[:0], 0  # segments only (inside no circle)
    if rng.random() < 0.3 and k:  # rays tangent to a circle: the window's hardest case
        c = circles[int(rng.integers(0, k))]
        d = np.hypot(c[0] - ox, c[1] - oy)
        th = float(np.arctan2(c[1] - oy, c[0] - ox) - np.arcsin(min(c[2] / d, 1.0)) * rng.choice([-1.0, 1.0]))
        th += float(rng.choice([0.0, 1e-9, -1e-9, 1e-7]))
    lz = LaserConfig(fov_rad=np.deg2rad(laser[0]), n_beams=laser[1], range_max_m=range_max)
    rel = lz.angles_rad
    m = rel.size
    if n_seg and rng.random() < 0.3:  # a beam through a segment's end point: its window's edge
        q = segs[int(rng.integers(0, n_seg))]
        e = int(rng.integers(0, 2))
        th = float(np.arctan2(q[2 * e + 1] - oy, q[2 * e] - ox) - rel[int(rng.integers(0, m))])
    out, ca, sa = np.full(m + 3, -1.0), np.empty(m + 3), np.empty(m + 3)
    seen = np.empty(m + 3, np.bool_)
    relp = np.concatenate([rel, [9.0, 9.0, 9.0]])  # longer rows: only the first m are read
    cast_shapes_fused(ox, oy, th, relp, m, float(rel[0]), float(rel[1] - rel[0]), circles, segs, range_max, out, ca,
                      sa, seen)
    ref = cast_rays_shapes(ox, oy, th + rel, circles, segs, range_max)
    assert np.array_equal(out[:m], ref)
    assert np.all(out[m:] == -1.0)
    assert np.allclose(out[:m], cast_rays_shapes_reference(ox, oy, th + rel, circles, segs, range_max))


def test_fused_cast_from_inside_a_circle_reads_zero():
    out, ca, sa, seen = np.empty(8), np.empty(8), np.empty(8), np.empty(8, np.bool_)
    rel = np.linspace(-np.pi, np.pi, 8, endpoint=False)
    circles = np.array([[5.0, 5.0, 0.5], [0.1, 0.0, 0.3]])
    wall = np.array([[1.0, -1, 1, 1]])
    cast_shapes_fused(0.0, 0.0, 0.3, rel, 8, float(rel[0]), float(rel[1] - rel[0]), circles, wall, 10.0, out, ca, sa,
                      seen)
    assert out.tolist() == [0.0] * 8


def test_round9_is_pythons_round():
    from ftnav.sim.batch_kernels import round9

    vals = []
    for dt in (0.01, 0.05, 0.1, 0.02, 1.0 / 3.0, 0.125):  # the loop's sums of steps, rounded each time
        t = 0.0
        for _ in range(3000):
            t = round(t + dt, 9)
            vals.append(t + dt)
    rng = np.random.default_rng(0)
    vals += rng.uniform(0, 4e6, 20_000).tolist() + rng.uniform(0, 1e-3, 5_000).tolist()
    vals += [k / 1024.0 + j * 2.0**-20 for k in range(0, 40_000, 7) for j in (0, 1, -1)]  # exact ties and near
    vals += [(2 * k + 1) * 5e-10 for k in range(2000)] + [0.0, -0.0, 1e-300, -2.5e-9, -0.0009765625]
    for x in vals:
        assert round9(x) == round(x, 9), x
    assert math.isnan(round9(5e6)) and math.isnan(round9(float("nan")))


def test_sector_min_batch_equals_sectorize_batch():
    from ftnav.sim.batch_kernels import sector_index, sector_min_batch, sectorize_batch

    rng = np.random.default_rng(4)
    n, m = 40, 90
    n_beams = rng.integers(1, m + 1, n)
    angles = np.sort(rng.uniform(-4.0, 4.0, (n, m)), axis=1)
    angles[3, 5] = np.nan
    ranges = rng.uniform(-0.5, 12.0, (n, m))
    ranges[rng.random((n, m)) < 0.05] = np.nan
    ranges[rng.random((n, m)) < 0.05] = np.inf
    rmin, rmax = rng.uniform(0.0, 0.3, n), rng.uniform(3.0, 10.0, n)
    for n_sec, fov in ((20, np.deg2rad(200.0)), (7, 2 * np.pi), (36, np.deg2rad(90.0))):
        ref, out = np.empty((n, n_sec)), np.empty((n, n_sec))
        sectorize_batch(ranges, angles, n_beams, rmin, rmax, n_sec, fov, ref)
        idx = np.empty((n, m), dtype=np.int64)
        sector_index(angles, n_beams, n_sec, fov, idx)
        sector_min_batch(ranges, idx, n_beams, rmin, rmax, n_sec, out)
        assert np.array_equal(out, ref)
