"""sectorize: the paper's 20 sectors of 10 deg over 200 deg (eq. 5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.errors import InputError
from ftnav.sensors.sectors import sector_edges, sectorize, sectorize_reference
from ftnav.sensors.types import LaserConfig, LaserScan

FOV = np.deg2rad(200.0)


def _scan(ranges, angles_deg, rmin=0.02, rmax=4.0, mount=0.0):
    r = np.asarray(ranges, dtype=float)
    return LaserScan(r, np.deg2rad(np.asarray(angles_deg, float)), np.zeros(r.size, bool),
                     rmin, rmax, mount)


def test_edges_agree_with_laser_config_centres():
    lc = LaserConfig()
    e = sector_edges(lc.n_sectors, lc.fov_rad)
    np.testing.assert_allclose((e[:-1] + e[1:]) / 2, lc.sector_bearings_rad)
    np.testing.assert_allclose(np.diff(e), np.deg2rad(10.0))


def test_nearest_return_and_its_bearing():
    # sector 10 covers [0, 10) deg; sector 0 covers [-100, -90)
    s = sectorize(_scan([1.0, 0.9, 0.7, 3.0, 2.0], [1.0, 3.0, 8.0, -99.0, -91.0]), 20, FOV)
    assert s.distances_m[10] == 0.7
    assert s.bearings_rad[10] == pytest.approx(np.deg2rad(8.0))
    assert s.distances_m[0] == 2.0
    assert s.bearings_rad[0] == pytest.approx(np.deg2rad(-91.0))
    assert s.valid[[0, 10]].all() and not s.valid[[1, 5, 9, 11, 19]].any()


def test_invalid_beams_ignored_and_empty_sector_marked():
    r = [np.nan, np.inf, -np.inf, -0.5, 0.0, 0.01, 0.5]
    a = [11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 45.0]  # all in sector 11 except the last (14)
    s = sectorize(_scan(r, a), 20, FOV)
    assert not s.valid[11]
    assert s.distances_m[11] == 4.0  # range_max
    assert s.bearings_rad[11] == pytest.approx(np.deg2rad(15.0))  # centre when invalid
    assert s.valid[14] and s.distances_m[14] == 0.5


def test_beyond_range_max_clipped_and_edges_of_fov():
    s = sectorize(_scan([9.0, 1.0, 2.0, 0.3], [100.0, -100.0, 150.0, -150.0]), 20, FOV)
    assert s.valid[19] and s.distances_m[19] == 4.0  # clipped, beam at +fov/2 in last sector
    assert s.valid[0] and s.distances_m[0] == 1.0  # beam at -fov/2 in first sector
    assert s.valid.sum() == 2  # beams outside the field of view are ignored


def test_full_circle_and_wrapped_angles():
    s = sectorize(_scan([1.0, 2.0], [179.0, 181.0]), 36, 2 * np.pi)  # 181 deg == -179 deg
    assert s.valid[35] and s.distances_m[35] == 1.0
    assert s.valid[0] and s.distances_m[0] == 2.0
    assert s.bearings_rad[0] == pytest.approx(np.deg2rad(-179.0))


def test_mount_copied_and_bad_input_typed():
    s = sectorize(_scan([1.0], [0.0], mount=0.175), 20, FOV)
    assert s.mount_x_m == 0.175 and s.range_max_m == 4.0
    with pytest.raises(InputError, match="n_sectors"):
        sectorize(_scan([1.0], [0.0]), 0, FOV)
    with pytest.raises(InputError, match="fov_rad"):
        sectorize(_scan([1.0], [0.0]), 20, 7.0)
    bad = LaserScan(np.ones(3), np.zeros(2), np.zeros(3, bool), 0.0, 4.0)
    with pytest.raises(InputError, match="ranges_m"):
        sectorize(bad, 20, FOV)


_ranges = st.one_of(
    st.floats(-1.0, 6.0), st.just(np.nan), st.just(np.inf), st.just(-np.inf), st.just(0.0)
)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(_ranges, st.floats(-200.0, 200.0)), min_size=0, max_size=60),
    st.integers(1, 40),
    st.floats(10.0, 360.0),
)
def test_kernel_matches_reference(beams, n, fov_deg):
    r = np.array([b[0] for b in beams], float)
    a = np.array([b[1] for b in beams], float)
    scan = _scan(r, a)
    fov = np.deg2rad(fov_deg)
    k, ref = sectorize(scan, n, fov), sectorize_reference(scan, n, fov)
    np.testing.assert_array_equal(k.valid, ref.valid)
    np.testing.assert_allclose(k.distances_m, ref.distances_m)
    np.testing.assert_allclose(k.bearings_rad, ref.bearings_rad, atol=1e-12)
    assert np.all(np.isfinite(k.distances_m)) and np.all(k.distances_m <= 4.0)
    assert np.all(k.distances_m[k.valid] >= 0.02)
