"""Log-odds occupancy mapping: exact single-ray updates, invalid readings, clears, export."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftnav.errors import InputError
from ftnav.perception.occupancy import (
    OccupancyConfig,
    OccupancyMapper,
    depth_row_rays,
    laser_scan_rays,
    update_logodds,
    update_logodds_reference,
)
from ftnav.sensors.raycast_grid import cast_rays_grid
from ftnav.sensors.types import DepthConfig, DepthRow, LaserScan

CFG = OccupancyConfig()


def _scan(ranges, angles, no_return=None, rmax=4.0) -> LaserScan:
    r = np.asarray(ranges, dtype=float)
    nr = np.zeros(r.shape, bool) if no_return is None else np.asarray(no_return, bool)
    return LaserScan(r, np.asarray(angles, dtype=float), nr, 0.02, rmax)


def test_single_hand_made_ray_exact_values() -> None:
    m = OccupancyMapper(CFG, (5, 10), 0.5, (0.0, 0.0))
    # sensor at (0.25, 1.25) = centre of cell (0, 2), beam along +x, return at x = 3.1 (cell 6)
    n = m.update_scan([0.25, 1.25, 0.0], _scan([2.85], [0.0]))
    assert n == 7
    expect = np.zeros((5, 10))
    expect[2, 0:6] = CFG.l_free
    expect[2, 6] = CFG.l_occ
    np.testing.assert_array_equal(m.logodds_, expect)
    assert CFG.l_occ == pytest.approx(np.log(0.7 / 0.3))
    assert CFG.l_free == pytest.approx(np.log(0.3 / 0.7))
    m.update_scan([0.25, 1.25, 0.0], _scan([2.85], [0.0]))
    np.testing.assert_allclose(m.logodds_, 2 * expect)
    for _ in range(20):  # clamped
        m.update_scan([0.25, 1.25, 0.0], _scan([2.85], [0.0]))
    assert m.logodds_[2, 0] == CFG.l_min
    assert m.logodds_[2, 6] == CFG.l_max
    assert np.all(np.delete(m.logodds_, 2, axis=0) == 0.0)


def test_mount_offset_and_heading() -> None:
    m = OccupancyMapper(CFG, (10, 10), 1.0, (0.0, 0.0))
    # robot at (5.5, 2.5) facing +y; laser 1 m ahead at (5.5, 3.5); return 2.0 m ahead -> y=5.5
    s = LaserScan(np.array([2.0]), np.array([0.0]), np.array([False]), 0.02, 4.0, mount_x_m=1.0)
    m.update_scan([5.5, 2.5, np.pi / 2], s)
    assert m.logodds_[3, 5] == CFG.l_free and m.logodds_[4, 5] == CFG.l_free
    assert m.logodds_[5, 5] == CFG.l_occ
    assert m.logodds_[2, 5] == 0.0


def test_depth_zero_is_invalid_not_obstacle() -> None:
    dc = DepthConfig()
    m = OccupancyMapper(CFG, (100, 100), 0.05, (-2.5, -2.5))
    m.update_depth([0.0, 0.0, 0.0], DepthRow(np.zeros(dc.n_cols), dc.angles_rad, 0.5, 6.0))
    assert np.all(m.logodds_ == 0.0)
    depth = np.zeros(dc.n_cols)
    depth[320] = 1.0  # the centre column (bearing 0): an obstacle 1 m ahead
    m.update_depth([0.0, 0.0, 0.0], DepthRow(depth, dc.angles_rad, 0.5, 6.0))
    assert (m.logodds_ > 0).sum() == 1
    assert m.logodds_[50, 70] == CFG.l_occ  # x = 1.0 + eps lies in column 70 (x in [1.0, 1.05))
    assert (m.logodds_ < 0).sum() == 20


def test_depth_is_along_the_optical_axis() -> None:
    # column 400 (thesis eq. 4.1): alpha = -(400 - 320) * 57/640 deg (image right = robot right)
    dc = DepthConfig()
    alpha = dc.angles_rad[400]
    assert np.rad2deg(alpha) == pytest.approx(-(400 - 320) * 57 / 640)
    depth = np.zeros(dc.n_cols)
    depth[400] = 2.0
    a, r, hit = depth_row_rays(DepthRow(depth, dc.angles_rad, 0.5, 6.0))
    assert r[0] == pytest.approx(2.0 / np.cos(alpha))
    end = r[0] * np.array([np.cos(a[0]), np.sin(a[0])])
    np.testing.assert_allclose(end, [2.0, 2.0 * np.tan(alpha)])  # thesis: P = (d, d tan alpha)


def test_max_range_clears_without_marking_and_invalid_skipped() -> None:
    m = OccupancyMapper(CFG, (20, 20), 0.5, (-5.0, -5.0))
    s = _scan([4.0, np.nan, 1.0, -1.0, np.inf], [0.0, 1.0, 2.0, 3.0, -2.0],
              no_return=[True, False, False, False, False])
    a, r, hit = laser_scan_rays(s)
    np.testing.assert_array_equal(hit, [False, True, False])  # inf >= range_max: a clear
    m.update_scan([0.25, 0.25, 0.0], _scan([4.0], [0.0], no_return=[True]))
    assert np.all(m.logodds_ <= 0.0)
    np.testing.assert_array_equal(np.nonzero(m.logodds_[10])[0], np.arange(10, 19))
    m2 = OccupancyMapper(CFG, (20, 20), 0.5, (-5.0, -5.0))
    m2.update_scan([0.25, 0.25, 0.0], _scan([np.nan, -1.0, 0.0], [0.0, 1.0, 2.0]))
    assert np.all(m2.logodds_ == 0.0)


def test_kernel_equals_reference_on_random_scans() -> None:
    rng = np.random.default_rng(11)
    for _ in range(20):
        L = rng.normal(0, 1, (30, 40))
        pose = [rng.uniform(-1, 3), rng.uniform(-1, 2), rng.uniform(-np.pi, np.pi)]
        a = rng.uniform(-np.pi, np.pi, 50)
        r = rng.uniform(0, 3, 50)
        hit = rng.random(50) < 0.7
        ref = update_logodds_reference(L, 0.1, (-0.5, -0.5), pose, a, r, hit, CFG, 0.1)
        got = L.copy()
        update_logodds(got, 0.1, (-0.5, -0.5), pose, a, r, hit, CFG, 0.1)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_mapping_a_grid_world_from_its_own_ray_caster() -> None:
    """Returns land exactly on cell faces: the face's occupied cell must be the one marked."""
    occ = np.zeros((60, 60), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[20:30, 35:40] = True
    m = OccupancyMapper(CFG, occ.shape, 0.05, (0.0, 0.0))
    ang = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    for pose in ([1.0, 1.0, 0.0], [2.0, 2.2, 1.0], [0.8, 2.5, -2.0]):
        r = cast_rays_grid(occ, 0.05, (0, 0), [pose], ang, 10.0)[0]
        m.update_scan(pose, _scan(r, ang, rmax=10.0))
    ros = m.to_ros_int8().data
    assert ros.dtype == np.int8 and set(np.unique(ros)) <= {-1, 0, 100}
    assert np.all(occ[ros == 100])  # every cell mapped occupied is occupied
    assert np.all(~occ[ros == 0])  # every cell mapped free is free
    assert (ros == 100).sum() > 150


def test_exports_and_ros_round_trip(tmp_path: Path) -> None:
    m = OccupancyMapper(CFG, (5, 10), 0.5, (1.0, -2.0))
    m.update_scan([1.25, -0.75, 0.0], _scan([2.85], [0.0]))
    img = m.to_thesis_image()
    np.testing.assert_array_equal(img[2, :8], [255] * 6 + [0, 100])
    assert np.all(np.delete(img, 2, axis=0) == 100)
    g = m.to_ros_int8()
    assert g.origin_xy_m == (1.0, -2.0) and g.resolution_m == 0.5
    rosmap = pytest.importorskip("ftnav.world.rosmap")
    rosmap.save_ros_map(g, tmp_path / "map.yaml")
    back = rosmap.load_ros_map(tmp_path / "map.yaml")
    np.testing.assert_array_equal(back.grid.data, g.data)
    occ = m.occupied_grid()
    assert occ.data.dtype == np.bool_ and occ.data.sum() == 1


def test_typed_errors() -> None:
    with pytest.raises(InputError, match="p_hit"):
        OccupancyConfig(p_hit=0.4)
    with pytest.raises(InputError, match="pose"):
        OccupancyMapper(CFG, (4, 4), 0.1).update_scan([0.0, np.nan, 0.0], _scan([1.0], [0.0]))
    with pytest.raises(InputError, match="logodds"):
        update_logodds(np.zeros((4, 4), np.float32), 0.1, (0, 0), [0, 0, 0], [0.0], [1.0],
                       [True], CFG)
