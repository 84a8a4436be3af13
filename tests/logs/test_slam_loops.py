"""Loop closures that a corridor makes ambiguous (issue 18, Freiburg 079): the score surface,
the ambiguity of a match, and the SLAM rejecting such closures."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.io.robotlog import LaserGeometry, RobotLog, compose, relative
from ftnav.logs.scanmatch import (
    MatcherConfig,
    make_table,
    match_ambiguity,
    score_surface,
    score_surface_reference,
)
from ftnav.logs.slam import SlamConfig, run_slam
from ftnav.logs.synthetic import cast


def _wall(x0: float, y0: float, x1: float, y1: float, n: int) -> np.ndarray:
    return np.column_stack([np.linspace(x0, x1, n), np.linspace(y0, y1, n)])


@settings(derandomize=True, max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.floats(-0.3, 0.3), st.floats(0.05, 0.3))
def test_score_surface_kernel_equals_reference(seed: int, yaw: float, half: float) -> None:
    rng = np.random.default_rng(seed)
    mc = MatcherConfig()
    t = make_table(rng.uniform(-2, 2, (60, 2)), mc)
    pts = rng.uniform(-1.5, 1.5, (40, 2))
    pose = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), yaw])
    yaws = np.array([-0.01, 0.0, 0.02])
    a = score_surface(t, pts, pose, mc, half, yaws)
    b = score_surface_reference(t, pts, pose, mc, half, yaws)
    w = 2 * math.ceil(half / mc.resolution_m) + 1
    assert a.shape == b.shape == (3, w, w)
    np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)


def test_corridor_match_is_ambiguous_along_it_a_corner_is_not() -> None:
    mc = MatcherConfig()
    corridor = np.vstack([_wall(-10, 1, 10, 1, 401), _wall(-10, -1, 10, -1, 401)])
    t = make_table(corridor, mc)
    pts = np.vstack([_wall(-3, 1, 3, 1, 61), _wall(-3, -1, 3, -1, 61)])  # the scan sees both walls
    cov, sd = match_ambiguity(t, pts, np.zeros(3), mc, 1.0)
    assert sd > 0.4 and cov[0, 0] > 50 * cov[1, 1]  # free along x, pinned across
    corner = np.vstack([_wall(-3, 1, 3, 1, 121), _wall(3, 1, 3, -3, 81)])
    tc = make_table(corner, mc)
    _, sdc = match_ambiguity(tc, corner, np.zeros(3), mc, 1.0)
    assert sdc < 0.1


def _corridor_log(n: int = 400) -> RobotLog:
    """Out and back along a 40 m corridor (2 m wide, no feature but its ends, beyond the
    laser's 8 m): the way back passes the outbound keyframes; odometry 3 % long."""
    segs = np.array([[-1.0, -1.0, 41.0, -1.0], [-1.0, 1.0, 41.0, 1.0],
                     [-1.0, -1.0, -1.0, 1.0], [41.0, -1.0, 41.0, 1.0]])
    half = n // 2
    x = np.concatenate([np.linspace(0.0, 38.0, half), np.linspace(38.0, 0.0, n - half)])
    th = np.concatenate([np.zeros(half), np.full(n - half, math.pi)])
    th[half - 5:half + 5] = np.linspace(0.0, math.pi, 10)
    ref = np.column_stack([x, np.zeros(n), th])
    angles = np.linspace(-math.pi / 2, math.pi / 2, 181)
    rng = np.random.default_rng(0)
    ranges = np.vstack([cast(p, angles, segs, 8.0) for p in ref])
    nr = ~np.isfinite(ranges)
    ranges = ranges + 0.01 * rng.standard_normal(ranges.shape)
    ranges[nr] = np.nan
    inc = relative(ref[:-1], ref[1:])
    inc[:, 0] *= 1.03
    odom = np.zeros_like(ref)
    odom[0] = ref[0]
    for k in range(1, n):
        odom[k] = compose(odom[k - 1], inc[k - 1])
    return RobotLog("corridor", "synthetic", np.arange(n) * 0.2, ranges.astype(np.float32), nr,
                    LaserGeometry(angles, 0.0, 8.0), ref.copy(), odom, np.ones(n, bool),
                    "synthetic odometry", None, ref.copy(), "true pose", {}, {}, {})


def test_slam_rejects_ambiguous_corridor_closures() -> None:
    log = _corridor_log()
    cfg = replace(SlamConfig(), loop_search_m=3.0)
    res = run_slam(log, cfg)
    assert res.stats["n_loop_attempts"] > 0
    assert res.stats["n_loops_ambiguous"] > 0
    assert res.stats["n_loop_closures"] == 0  # no closure in a featureless corridor
    assert all(lp["ambiguity_m"] > cfg.loop_max_ambiguity_m for lp in res.loops if lp["score"] >= cfg.loop_min_score)
    off = run_slam(log, replace(cfg, loop_max_ambiguity_m=math.inf))
    assert off.stats["n_loop_closures"] > 0  # without the test they are taken


def test_gain_noise_floor_scales_with_the_step_noise() -> None:
    from ftnav.io.robotlog import BREEZY_ROBOT, ticks_to_odometry
    from ftnav.logs.faults import FaultConfig, gain_noise_floor

    per_tick = 2 * math.pi * BREEZY_ROBOT["wheel_radius_m"] / BREEZY_ROBOT["ticks_per_rev"]
    n = 400
    ticks = np.column_stack([np.arange(n) * 0.04 / per_tick, np.arange(n) * 0.04 / per_tick]).round().astype(np.int64)
    kf = np.arange(0, n, 10)  # 0.4 m steps
    truth = ticks_to_odometry(ticks, BREEZY_ROBOT)[kf]
    out = {}
    for s in (0.01, 0.04):
        noisy = truth.copy()
        noisy[:, 0] += np.random.default_rng(1).normal(0, s, kf.size)
        out[s] = gain_noise_floor(ticks, kf, noisy, BREEZY_ROBOT, FaultConfig())
    for s, o in out.items():
        assert abs(o["step_noise_std_m"][0] / (s * math.sqrt(2)) - 1) < 0.3  # a step differences two poses
    ratio = out[0.04]["min_detectable_gain_whole_run"][0] / out[0.01]["min_detectable_gain_whole_run"][0]
    assert 3.0 < ratio < 5.0
    assert out[0.01]["noise_gain_threshold_window"][0] > out[0.01]["min_detectable_gain_whole_run"][0]


@settings(derandomize=True, max_examples=10, deadline=None)
@given(st.integers(0, 10_000), st.integers(5, 40), st.integers(5, 40))
def test_pyramid_levels_equal_block_max(seed: int, h: int, w: int) -> None:
    from ftnav.logs.scanmatch import _pyramid, block_max_reference

    a = np.random.default_rng(seed).random((h, w)).astype(np.float32)
    pyr = _pyramid(a, 6)
    for lev in range(6):
        np.testing.assert_array_equal(pyr[lev], block_max_reference(a, 1 << lev))
