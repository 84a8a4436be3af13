"""Batched navigators against their single-robot references: commands bit for bit on the same
observations, and whole batched episodes equal to single runs."""

import numpy as np
import pytest

from ftnav.control.base import NavContext, Observation
from ftnav.control.batched import DWA_MODES, BatchDWA
from ftnav.control.dwa import DWAConfig, DWANavigator
from ftnav.errors import InputError
from ftnav.experiments.random_worlds import random_world_dict
from ftnav.robot.diffdrive import preset
from ftnav.scenario import scenario_from_dict
from ftnav.sensors.types import LaserConfig, LaserScan
from ftnav.sim.batch import batched_navigator, run_batch
from ftnav.sim.loop import run

KEYS = ("t_s", "pose_true", "pose_est", "cmd_v_mps", "cmd_w_radps", "mode", "wheel_meas_mps", "laser_ranges_m",
        "wheel_actual_mps", "min_clearance_m")
STATIC = {"predict_obstacles": False}


def _configs(n):
    """Varied static-DWA configs (window sizes, weights, reversing, measured twist)."""
    out = []
    for i in range(n):
        out.append(DWAConfig(
            predict_obstacles=False, n_v=[21, 5, 11][i % 3], n_w=[21, 7, 3][i % 3],
            v_min_mps=-0.1 if i % 4 == 1 else 0.0, alpha=[0.8, 0.0, 1.2][i % 3], gamma=0.3 + 0.1 * (i % 2),
            use_measured_velocity=i % 5 == 2, stuck_time_s=[8.0, 0.5][i % 2], recovery_time_s=0.7,
            waypoint_tolerance_m=0.4, min_valid_fraction=0.3 if i % 6 == 3 else 0.5))
    return out


def test_batch_dwa_commands_equal_dwa_navigator():
    rng = np.random.default_rng(5)
    n = 48
    robot = preset("qbot2")
    lasers = [LaserConfig(n_beams=m) for m in (90, 37, 180)]
    cfgs = _configs(n)
    contexts, navs = [], []
    for i in range(n):
        wps = rng.uniform(-3, 3, (1 + i % 3, 2))
        ctx = NavContext(robot, lasers[i % 3], None, 0.1, wps, 0.2, np.zeros(3), 0.5)
        nav = DWANavigator(cfgs[i])
        nav.reset(ctx, np.random.default_rng(0))
        contexts.append(ctx)
        navs.append(nav)
    batch = BatchDWA(cfgs)
    batch.reset(contexts)
    m_max = max(lz.n_beams for lz in lasers)
    poses = rng.uniform(-3, 3, (n, 3))
    seen = set()
    for step in range(60):
        t = np.full(n, 0.1 * step)
        t[5] = np.nan  # a bad clock counts as t = 0
        poses[:, 2] += rng.normal(0, 0.3, n)
        if step == 7:
            poses[3] = np.nan  # bad pose
        poses[9, :2] = contexts[9].waypoints_xy_m[-1] + 0.02  # at the goal
        wheel = rng.normal(0.1, 0.1, (n, 2))
        wheel[11] = np.nan
        ranges = rng.uniform(0.05, 4.5, (n, m_max))
        close = rng.random((n, m_max)) < 0.05
        ranges[close] = rng.uniform(0.1, 0.25, close.sum())  # obstacles inside the margin
        ranges[rng.random((n, m_max)) < 0.05] = np.nan
        ranges[13, : m_max // 2 + 10] = np.inf  # too few valid beams
        ranges[15] = rng.uniform(0.16, 0.2, m_max)  # boxed in
        no_ret = ranges > 4.0
        active = rng.random(n) < 0.9
        v, w, mode = batch.step(poses, t, wheel, ranges, no_ret, active)
        for i in np.flatnonzero(active).tolist():
            lz = contexts[i].laser
            m = lz.n_beams
            scan = LaserScan(ranges[i, :m].copy(), lz.angles_rad, no_ret[i, :m].copy(), lz.range_min_m,
                             lz.range_max_m, lz.mount_x_m)
            cmd = navs[i].step(Observation(float(t[i]), poses[i].copy(), poses[i].copy(), wheel[i].copy(),
                                           float(poses[i, 2]), scan))
            assert (v[i], w[i], batch.mode_name(mode[i])) == (cmd.v_mps, cmd.w_radps, cmd.mode), (step, i)
            assert batch.index[i] == navs[i].index_
            seen.add(cmd.mode)
        poses[:, :2] += rng.normal(0, 0.1, (n, 2))
    assert seen >= {"dwa", "recover", "no_admissible", "goal", "invalid_scan", "bad_pose"}
    assert set(DWA_MODES) == seen


def _circle_ranges(pose, angles, mount_x, centre, radius, r_max):
    """Ranges ``(M,)`` of the beams from ``pose`` to one circle (``r_max`` where they miss)."""
    x, y, th = pose
    ox, oy = x + mount_x * np.cos(th), y + mount_x * np.sin(th)
    dx, dy = np.cos(th + angles), np.sin(th + angles)
    fx, fy = ox - centre[0], oy - centre[1]
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - radius * radius
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (t > 0), np.minimum(t, r_max), r_max)


def test_batch_dwa_with_trackers_equals_dwa_navigator():
    """predict_obstacles on: per-robot trackers see a circle crossing the robot's way."""
    rng = np.random.default_rng(8)
    n = 12
    robot = preset("qbot2")
    lz = LaserConfig(n_beams=120)
    cfgs = [DWAConfig(n_v=11, n_w=11, delta=[0.5, 2.0][i % 2]) for i in range(n)]
    contexts, navs = [], []
    for i in range(n):
        ctx = NavContext(robot, lz, None, 0.1, np.array([[3.0, 0.2 * i - 1.0]]), 0.2, np.zeros(3), 0.5)
        nav = DWANavigator(cfgs[i])
        nav.reset(ctx, np.random.default_rng(0))
        contexts.append(ctx)
        navs.append(nav)
    batch = BatchDWA(cfgs)
    batch.reset(contexts)
    poses = np.zeros((n, 3))
    centres = np.column_stack([rng.uniform(1.0, 2.0, n), rng.uniform(-2.5, -1.5, n)])
    vel = np.column_stack([rng.uniform(-0.1, 0.1, n), rng.uniform(0.3, 0.5, n)])
    n_moving = 0
    for step in range(40):
        t = np.full(n, 0.1 * step)
        c = centres + vel * t[:, None]
        ranges = np.stack([_circle_ranges(poses[i], lz.angles_rad, lz.mount_x_m, c[i], 0.25, lz.range_max_m)
                           for i in range(n)])
        no_ret = ranges >= lz.range_max_m
        v, w, mode = batch.step(poses, t, np.zeros((n, 2)), ranges, no_ret, np.ones(n, dtype=bool))
        for i in range(n):
            scan = LaserScan(ranges[i].copy(), lz.angles_rad, no_ret[i].copy(), lz.range_min_m, lz.range_max_m,
                             lz.mount_x_m)
            cmd = navs[i].step(Observation(float(t[i]), poses[i].copy(), poses[i].copy(), np.zeros(2), 0.0, scan))
            assert (v[i], w[i], batch.mode_name(mode[i])) == (cmd.v_mps, cmd.w_radps, cmd.mode), (step, i)
            n_moving += navs[i].telemetry["n_moving"] > 0
        for i in range(n):  # drive on the commands (exact arcs are not needed here)
            poses[i, 2] += w[i] * 0.1
            poses[i, 0] += v[i] * 0.1 * np.cos(poses[i, 2])
            poses[i, 1] += v[i] * 0.1 * np.sin(poses[i, 2])
    assert n_moving > 50  # the moving-obstacle term was exercised


def test_batched_navigator_forms():
    assert isinstance(batched_navigator("dwa", [{}], ["x"]), BatchDWA)
    assert isinstance(batched_navigator("dwa", [STATIC], ["x"]), BatchDWA)
    assert batched_navigator("rpp", [{}], ["x"]) is None
    with pytest.raises(InputError):
        BatchDWA([DWAConfig()] * 2).reset([NavContext(preset("qbot2"), LaserConfig(n_beams=5), None, 0.1,
                                                      np.array([[1.0, 0.0]]), 0.2, np.zeros(3), 0.5)])


def _random(seed, nav, params=None):
    d = random_world_dict(seed, 0.12, navigator=nav, time_limit_s=35.0)
    d["navigator"]["params"] = dict(params or {})
    return scenario_from_dict(d)


@pytest.mark.parametrize("nav,params", [("dwa", STATIC), ("dwa", None), ("goto", None)])
def test_batched_episodes_equal_single_runs(nav, params):
    from ftnav.metrics import compute_metrics

    scs = [_random(s, nav, params) for s in (1, 2, 3, 4)]
    seeds = [10, 11, 12, 13]
    batch = run_batch(scs, seeds, navigator=nav)
    outcomes = set()
    for sc, s, b in zip(scs, seeds, batch, strict=True):
        single = run(sc, seed=s, record_telemetry=False)
        assert b.outcome == single.outcome and b.reason == single.reason
        for k in KEYS:
            assert np.array_equal(b.log.arrays[k], single.log.arrays[k]), k
        mb, ms = compute_metrics(b), compute_metrics(single)
        for k in ("time_s", "path_length_m"):
            assert mb[k] == ms[k]
        outcomes.add(b.outcome)
    if nav == "dwa":  # not a trivial batch (goto, without a planner, collides in these worlds)
        assert {"goal_reached", "timeout"} <= outcomes


def test_ftnav_batch_dwa_records_from_the_batched_path_equal_run_job():
    from ftnav.experiments.batch import make_jobs, parse_faults, run_job, run_jobs_batched, split_batched
    from ftnav.experiments.suites import suite_worlds

    jobs = make_jobs(suite_worlds("random", 1), ["dwa"], [0, 1], parse_faults("none"))
    take, rest = split_batched(jobs)
    assert len(take) == 2 and not rest
    by_key = {r["key"]: r for r in run_jobs_batched(take)}
    for j in take:
        single = run_job(j)
        rec = by_key[j.key]
        assert single.keys() == rec.keys()
        assert all(rec[k] == single[k] or (rec[k] != rec[k] and single[k] != single[k])
                   for k in single if k != "wall_time_s")
