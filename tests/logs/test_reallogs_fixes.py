"""Tests of the issue-18 fixes found on the real logs (round 2): unsigned odometry (Freiburg 079),
walls kept by hit counts, scans without odometry (Orebro), the numba matcher kernels, recovery."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ftnav.io.robotlog import LaserGeometry, RobotLog, compose, relative
from ftnav.logs.localize import (
    LocalizeConfig,
    _inject_uniform,
    localize,
    map_table,
    mode_estimate,
    odometry_unsigned,
)
from ftnav.logs.mapping import build_map
from ftnav.logs.scanmatch import (
    MatcherConfig,
    make_table,
    match,
    match_reference,
    refine,
    refine_reference,
    transform_points,
)
from ftnav.logs.synthetic import cast, room_segments, synthetic_log
from ftnav.perception.particle_filter import ParticleFilter


def _log_from_path(ref: np.ndarray, odom_inc: np.ndarray, valid: np.ndarray, seed: int = 0) -> RobotLog:
    """A log in the synthetic room along ``ref`` ``(N, 3)`` with odometry increments
    ``odom_inc`` ``(N - 1, 3)`` (robot frame) and ``valid`` ``(N,)``."""
    rng = np.random.default_rng(seed)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181)
    segs = room_segments()
    ranges = np.vstack([cast(p, angles, segs, 30.0) for p in ref])
    nr = ~np.isfinite(ranges)
    ranges = ranges + 0.01 * rng.standard_normal(ranges.shape)
    ranges[nr] = np.nan
    odom = np.zeros_like(ref)
    odom[0] = ref[0]
    for k in range(1, ref.shape[0]):
        odom[k] = compose(odom[k - 1], odom_inc[k - 1])
    n = ref.shape[0]
    return RobotLog("test", "synthetic", np.arange(n) * 0.2, ranges.astype(np.float32), nr,
                    LaserGeometry(angles, 0.0, 30.0), ref.copy(), odom, valid.copy(),
                    "synthetic odometry", None, ref.copy(), "true pose", {}, {}, {})


def _shuttle(n: int = 120) -> np.ndarray:
    """Forward along y = 1.5 from x = 1.5 to 8.5, then backward (the heading kept: reversing)."""
    s = np.concatenate([np.linspace(1.5, 8.5, n // 2), np.linspace(8.5, 1.5, n // 2)])
    return np.column_stack([s, np.full(n, 1.5), np.zeros(n)])


# ---------------------------------------------------------------------- unsigned odometry


def test_unsigned_odometry_reversed_particles_keep_track() -> None:
    ref = _shuttle()
    inc = relative(ref[:-1], ref[1:])
    inc[:, 0] = np.abs(inc[:, 0])  # the odometry reports the distance, not its sign
    log = _log_from_path(ref, inc, np.ones(ref.shape[0], bool))
    assert odometry_unsigned(log.odom_pose, log.odom_valid, min_moves=20)
    g = build_map(log, log.ref_pose).to_ros_int8()
    errs = {}
    for mode in ("auto", "never"):
        cfg = LocalizeConfig(reverse_mode=mode)
        res = localize(log, g, cfg, np.random.default_rng(0))
        errs[mode] = float(np.hypot(*(res.poses[:, :2] - ref[:, :2]).T).max())
    assert errs["auto"] < 0.1
    assert errs["never"] > 1.0  # without it the filter follows the odometry forward


def test_signed_odometry_is_not_unsigned() -> None:
    ref = _shuttle()
    log = _log_from_path(ref, relative(ref[:-1], ref[1:]), np.ones(ref.shape[0], bool))
    assert not odometry_unsigned(log.odom_pose, log.odom_valid, min_moves=20)


def test_reverse_mode_is_validated() -> None:
    with pytest.raises(Exception, match="reverse_mode"):
        LocalizeConfig(reverse_mode="sometimes")


# ---------------------------------------------------------------------- mapping


def test_cells_hit_in_min_hits_scans_are_occupied() -> None:
    log = synthetic_log(n_scans=30, seed=2)
    m_plain = build_map(log, log.ref_pose, min_hits=None)
    m_hits = build_map(log, log.ref_pose, min_hits=2)
    occ_plain = m_plain.to_ros_int8().data == 100
    occ_hits = m_hits.to_ros_int8().data == 100
    assert np.all(occ_hits[occ_plain])  # the count only adds occupied cells
    # every cell some two scans returned from is occupied
    h, w = m_hits.shape
    cnt = np.zeros(h * w, int)
    for k in range(log.n_scans):
        pts = transform_points(log.ref_pose[k], log.hit_points(k))
        ix = np.floor((pts[:, 0] - m_hits.origin_xy_m[0]) / m_hits.resolution_m).astype(int)
        iy = np.floor((pts[:, 1] - m_hits.origin_xy_m[1]) / m_hits.resolution_m).astype(int)
        cnt[np.unique(iy * w + ix)] += 1
    assert np.all(occ_hits.reshape(-1)[cnt >= 2])


def test_scan_matched_at_its_own_pose_is_unbiased() -> None:
    log = synthetic_log(n_scans=80, seed=4)
    g = build_map(log, log.ref_pose).to_ros_int8()
    t = map_table(g, MatcherConfig())
    d = []
    for k in range(0, 80, 4):
        pts = log.hit_points(k)
        mm = match(t, pts, log.ref_pose[k], MatcherConfig(), 0.15, 0.05)
        d.append(relative(log.ref_pose[k], refine(t, pts, mm.pose, MatcherConfig())))
    assert np.abs(np.mean(d, axis=0)[:2]).max() < 0.01


def test_free_stop_validated() -> None:
    log = synthetic_log(n_scans=3)
    with pytest.raises(Exception, match="free_stop_m"):
        build_map(log, log.ref_pose, free_stop_m=-1.0)


# ---------------------------------------------------------------------- matcher kernels


@pytest.fixture(scope="module")
def room_table():
    log = synthetic_log(n_scans=40, seed=1)
    world = np.vstack([transform_points(log.ref_pose[k], log.hit_points(k)) for k in range(0, 40, 3)])
    return log, world


@pytest.mark.parametrize("wxy,wyaw", [(0.2, 0.05), (0.6, 0.2)])
def test_pyramid_and_two_level_search_equal_exhaustive(room_table, wxy: float, wyaw: float) -> None:
    log, world = room_table
    cfg = MatcherConfig(window_xy_m=wxy, window_yaw_rad=wyaw, max_points=60)
    table = make_table(world, cfg)
    flat = replace(table, pyramid=None)  # the two-level kernel
    for k, off in [(5, (0.13, -0.07, 0.03)), (17, (-0.11, 0.04, -0.02))]:
        prior = log.ref_pose[k] + np.asarray(off) * (wxy / 0.2)
        pts = log.hit_points(k)
        a = match(table, pts, prior, cfg)
        b = match(flat, pts, prior, cfg)
        c = match_reference(table, pts, prior, cfg)
        assert a.score == pytest.approx(c.score, abs=1e-9)
        assert b.score == pytest.approx(c.score, abs=1e-9)


def test_refine_kernel_equals_reference(room_table) -> None:
    log, world = room_table
    cfg = MatcherConfig()
    table = make_table(world, cfg)
    for k, off in [(4, (0.04, -0.03, 0.02)), (22, (-0.05, 0.02, -0.03))]:
        p0 = log.ref_pose[k] + np.asarray(off)
        a = refine(table, log.hit_points(k), p0, cfg)
        b = refine_reference(table, log.hit_points(k), p0, cfg)
        np.testing.assert_allclose(a, b, atol=1e-9)


# ---------------------------------------------------------------------- no odometry


def test_scans_without_odometry_far_apart_are_tracked() -> None:
    # a loop sampled sparsely: up to ~1 m and 0.5 rad between scans, odometry never measured
    log = synthetic_log(n_scans=24, seed=3)
    log = RobotLog(log.path, log.format, log.t_s, log.ranges_m, log.no_return, log.laser,
                   log.log_pose, log.odom_pose, np.r_[True, np.zeros(23, bool)], log.odom_source,
                   None, log.ref_pose, log.ref_source)
    inc = relative(log.ref_pose[:-1], log.ref_pose[1:])
    assert np.hypot(inc[:, 0], inc[:, 1]).max() > 0.7
    g = build_map(log, log.ref_pose).to_ros_int8()
    res = localize(log, g, LocalizeConfig(), np.random.default_rng(0))
    e = np.hypot(*(res.poses[:, :2] - log.ref_pose[:, :2]).T)
    assert res.n_matched_motion == 23
    assert e.max() < 0.1


# ---------------------------------------------------------------------- estimate, recovery


def test_mode_estimate_ignores_a_second_cluster() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal([1.0, 2.0, 0.3], 0.02, (300, 3))
    b = rng.normal([4.0, 2.0, 0.3], 0.02, (200, 3))
    p = np.vstack([a, b])
    est = mode_estimate(p, np.full(500, 1 / 500))
    assert np.hypot(est[0] - 1.0, est[1] - 2.0) < 0.02


def test_injected_particles_are_on_free_cells() -> None:
    log = synthetic_log(n_scans=20)
    g = build_map(log, log.ref_pose).to_ros_int8()
    pf = ParticleFilter(LocalizeConfig().pf, np.random.default_rng(0))
    pf.set_map(g)
    pf.reset(log.ref_pose[0], (0.01, 0.01, 0.01))
    before = pf.particles_.copy()
    m = _inject_uniform(pf, 0.5)
    moved = np.any(pf.particles_ != before, axis=1)
    assert 200 < m < 400 and moved.sum() == m
    ix = ((pf.particles_[moved, 0] - g.origin_xy_m[0]) / g.resolution_m).astype(int)
    iy = ((pf.particles_[moved, 1] - g.origin_xy_m[1]) / g.resolution_m).astype(int)
    assert np.all(g.data[iy, ix] == 0)
    assert pf.weights_.sum() == pytest.approx(1.0)


def test_global_start_recovers_from_a_wrong_convergence() -> None:
    # started confidently at a wrong pose: the absolute lost test restarts globally
    log = synthetic_log(n_scans=80, seed=5)
    g = build_map(log, log.ref_pose).to_ros_int8()
    res = localize(log, g, LocalizeConfig(), np.random.default_rng(0),
                   start=log.ref_pose[0] + np.array([2.0, 1.5, 1.0]))
    assert res.n_recoveries >= 1
    e = np.hypot(*(res.poses[-10:, :2] - log.ref_pose[-10:, :2]).T)
    assert e.max() < 0.2


def test_range_too_large_for_float32_is_a_bad_line(tmp_path) -> None:
    from ftnav.io.robotlog import LogFormatError, read_log

    p = tmp_path / "big.log"
    p.write_text("FLASER 3 1.0 1e300 2.0 0 0 0 0 0 0 1.0 host 1.0\n")
    with pytest.raises(LogFormatError, match=r"line 1: FLASER: field 3: range 1e\+300 m is over 10000 m"):
        read_log(p)


def test_slam_matches_the_reversed_prediction_of_unsigned_odometry() -> None:
    from ftnav.logs.slam import SlamConfig, run_slam

    ref = _shuttle()
    inc = relative(ref[:-1], ref[1:])
    inc[:, 0] = np.abs(inc[:, 0])
    log = _log_from_path(ref, inc, np.ones(ref.shape[0], bool))
    ape = {}
    for flag in (True, False):
        r = run_slam(log, replace(SlamConfig(), loop_closure=False, reverse_unsigned=flag))
        e = np.hypot(*(r.poses[:, :2] - ref[:, :2]).T)  # a line: no alignment
        ape[flag] = float(np.sqrt(np.mean(e ** 2)))
        if flag:
            assert r.stats["odometry_unsigned"] and r.stats["n_reversed_matches"] > 5
    # the keyframe that spans the turnaround itself is off by ~0.7 m (neither prediction is
    # right there); without the reversed prediction the backward half drifts by metres
    assert ape[True] < 1.0 and ape[False] > 3.0
