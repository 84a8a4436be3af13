"""Grid ray casting: DDA kernels (plain and distance-skip) against the brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ftnav.errors import InputError
from ftnav.sensors.raycast_grid import (
    GridRayCaster,
    cast_rays_grid,
    cast_rays_grid_reference,
    cast_scan_grid,
    cells_along_ray,
    prepare_raycast_grid,
)
from ftnav.world.grid import Grid


def _random_case(rng: np.random.Generator, density: float):
    h, w = (int(v) for v in rng.integers(2, 40, 2))
    occ = rng.random((h, w)) < density
    res = float(rng.uniform(0.05, 1.0))
    org = rng.uniform(-2.0, 2.0, 2)
    n = 4
    # origins inside and outside the raster
    pts = np.column_stack([
        org[0] + rng.uniform(-0.3, 1.3, n) * w * res,
        org[1] + rng.uniform(-0.3, 1.3, n) * h * res,
        rng.uniform(-np.pi, np.pi, n),
    ])
    ang = rng.uniform(-np.pi, np.pi, 30)
    rmax = float(rng.uniform(0.1, 1.5) * max(h, w) * res)
    return occ, res, org, pts, ang, rmax


@pytest.mark.parametrize("density", [0.0, 0.01, 0.05, 0.3])
def test_dda_equals_reference_on_random_grids(density: float) -> None:
    rng = np.random.default_rng(42)
    for _ in range(60):
        occ, res, org, pts, ang, rmax = _random_case(rng, density)
        ref = cast_rays_grid_reference(occ, res, org, pts, ang, rmax)
        plain = cast_rays_grid(occ, res, org, pts, ang, rmax)
        fast = cast_rays_grid(prepare_raycast_grid(occ), res, org, pts, ang, rmax)
        np.testing.assert_allclose(plain, ref, rtol=0, atol=1e-9 * max(1.0, rmax))
        np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9 * max(1.0, rmax))


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-1.0, 6.0), y=st.floats(-1.0, 6.0), a=st.floats(-np.pi, np.pi),
    seed=st.integers(0, 2**16),
)
def test_property_world_frame_origins(x: float, y: float, a: float, seed: int) -> None:
    # An origin exactly on a cell edge (hypothesis likes (0.0, 1.0)) lies in one cell or the next
    # by float rounding (x / res vs x * (1 / res)), which changes the answer when one of the two is
    # occupied: the kernels and the reference agree on every origin off the edges.
    for v in (x, y):
        assume(abs(v / 0.2 - round(v / 0.2)) > 1e-6)
    rng = np.random.default_rng(seed)
    occ = rng.random((20, 25)) < 0.08
    args = (0.2, (0.0, 0.0), np.array([[x, y]]), np.array([a, a + 1.0]), 4.0)
    ref = cast_rays_grid_reference(occ, *args)
    np.testing.assert_allclose(cast_rays_grid(occ, *args), ref, atol=1e-9)
    np.testing.assert_allclose(cast_rays_grid(prepare_raycast_grid(occ), *args), ref, atol=1e-9)


def test_hand_made_cases() -> None:
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 7] = True  # wall x in [0.7, 0.8)
    o = (0.0, 0.0)
    # straight at the wall, away from it (leaves the map: no return), along it
    r = cast_rays_grid(occ, 0.1, o, [[0.25, 0.55]], [0.0, np.pi, np.pi / 2], 5.0)
    np.testing.assert_allclose(r, [[0.45, 5.0, 5.0]], atol=1e-12)
    # 45 degrees: hits x = 0.7 after 0.45 * sqrt 2
    r = cast_rays_grid(occ, 0.1, o, [[0.25, 0.25]], [np.pi / 4], 5.0)
    np.testing.assert_allclose(r, [[0.45 * np.sqrt(2.0)]], atol=1e-12)
    # inside an occupied cell: 0
    assert cast_rays_grid(occ, 0.1, o, [[0.75, 0.5]], [1.0], 5.0)[0, 0] == 0.0
    # range limit shorter than the wall distance
    assert cast_rays_grid(occ, 0.1, o, [[0.25, 0.55]], [0.0], 0.3)[0, 0] == 0.3
    # origin left of the map: traced from where it enters, hits the wall at x = 0.7
    np.testing.assert_allclose(cast_rays_grid(occ, 0.1, o, [[-1.0, 0.55]], [0.0], 5.0), [[1.7]])
    # origin outside and pointing away: nothing
    assert cast_rays_grid(occ, 0.1, o, [[-1.0, 0.55]], [np.pi], 5.0)[0, 0] == 5.0
    # poses: angles relative to heading
    r = cast_rays_grid(occ, 0.1, o, [[0.25, 0.55, np.pi]], [np.pi], 5.0)
    np.testing.assert_allclose(r, [[0.45]], atol=1e-12)


def test_parallel_equals_serial_and_per_pose_angles() -> None:
    rng = np.random.default_rng(3)
    occ = rng.random((64, 64)) < 0.03
    g = prepare_raycast_grid(occ)
    poses = np.column_stack([rng.uniform(0, 3.2, 50), rng.uniform(0, 3.2, 50),
                             rng.uniform(-np.pi, np.pi, 50)])
    ang = rng.uniform(-np.pi, np.pi, (50, 20))
    a = cast_rays_grid(g, 0.05, (0.0, 0.0), poses, ang, 2.0, parallel=False)
    b = cast_rays_grid(g, 0.05, (0.0, 0.0), poses, ang, 2.0, parallel=True)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(a, cast_rays_grid_reference(occ, 0.05, (0, 0), poses, ang, 2.0),
                               atol=1e-9)


def test_cast_scan_grid_mount_offset() -> None:
    g = Grid(np.pad(np.zeros((8, 8), dtype=bool), 1, constant_values=True), 0.5)
    r = cast_scan_grid(g, [2.5, 2.5, np.pi / 2], [0.0, -np.pi / 2], 10.0, mount_x_m=0.5)
    np.testing.assert_allclose(r, [1.5, 2.0])  # north to y = 4.5, east to x = 4.5


def test_cells_along_ray_visits_every_cell_touched() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        s = rng.uniform(0, 10, 2)
        e = rng.uniform(-2, 12, 2)
        ix, iy, reached = cells_along_ray(1.0, (0.0, 0.0), (10, 10), s, e)
        # consecutive cells are 4-neighbours
        assert np.all(np.abs(np.diff(ix)) + np.abs(np.diff(iy)) == 1)
        # dense samples of the in-map part of the segment all fall in the visited cells
        f = np.linspace(0, 1, 4001)[:, None]
        p = s + f * (e - s)
        inside = np.all((p >= 0) & (p < 10), axis=1)
        cells = set(zip(np.floor(p[inside, 0]).astype(int), np.floor(p[inside, 1]).astype(int),
                        strict=True))
        assert cells <= set(zip(ix.tolist(), iy.tolist(), strict=True))
        e_in = bool(np.all((e >= 0) & (e < 10)))
        assert reached == e_in
        if e_in:
            assert (ix[-1], iy[-1]) == (int(e[0]), int(e[1]))


def test_typed_errors() -> None:
    with pytest.raises(InputError, match="occupied"):
        cast_rays_grid(np.zeros((4, 4), dtype=np.int8), 0.1, (0, 0), [[0, 0]], [0.0], 1.0)
    with pytest.raises(InputError, match="resolution_m"):
        cast_rays_grid(np.zeros((4, 4), bool), -0.1, (0, 0), [[0, 0]], [0.0], 1.0)
    with pytest.raises(InputError, match="origins"):
        cast_rays_grid(np.zeros((4, 4), bool), 0.1, (0, 0), [[0, 0, 0, 0]], [0.0], 1.0)
    with pytest.raises(InputError, match="angles_rad"):
        cast_rays_grid(np.zeros((4, 4), bool), 0.1, (0, 0), [[0, 0]], np.zeros((3, 2)), 1.0)


def test_grid_ray_caster_matches_function() -> None:
    rng = np.random.default_rng(8)
    occ = rng.random((50, 70)) < 0.02
    g = Grid(occ, 0.1, (-1.0, 2.0))
    ang = np.linspace(-2.0, 2.0, 31)
    rc = GridRayCaster(g, ang, 3.0, mount_x_m=0.2)
    poses = np.column_stack([rng.uniform(-1, 6, 20), rng.uniform(2, 7, 20),
                             rng.uniform(-np.pi, np.pi, 20)])
    batch = rc.scan_batch(poses, parallel=True)
    for p, row in zip(poses, batch, strict=True):
        one = rc.scan(p)
        np.testing.assert_array_equal(one, row)
        np.testing.assert_allclose(one, cast_scan_grid(g, p, ang, 3.0, mount_x_m=0.2), atol=1e-12)
    with pytest.raises(InputError, match="pose"):
        rc.scan([0.0, np.nan, 0.0])


@pytest.mark.parametrize("a", [5e-324, -5e-324, 2.2250738585072014e-308, -1e-300, np.pi / 2 + 1e-17])
def test_subnormal_direction_components_do_not_hang(a: float) -> None:
    """A ray on a cell boundary whose direction has a subnormal component once looped forever
    (1/d = inf, 0 * inf = NaN); it must equal the axis-aligned ray."""
    rng = np.random.default_rng(1)
    occ = rng.random((20, 25)) < 0.08
    for g in (occ, prepare_raycast_grid(occ)):
        r = cast_rays_grid(g, 0.2, (0.0, 0.0), np.array([[0.0, 0.2], [1.0, 1.0]]), np.array([a, a + 1.0]), 4.0)
        ref = cast_rays_grid_reference(occ, 0.2, (0.0, 0.0), np.array([[0.0, 0.2], [1.0, 1.0]]),
                                       np.array([a, a + 1.0]), 4.0)
        np.testing.assert_allclose(r, ref, atol=1e-9)
