"""MPPI: kernels against their numpy references, the controller alone (limits, predicted
obstacles, determinism), the navigator in closed loop and through the navigator contract."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control import mppi_kernels as K
from ftnav.control.base import NavContext, Observation, check_navigator
from ftnav.control.mppi import (
    MPPIConfig,
    MPPIController,
    MPPIControllerConfig,
    MPPINavigator,
    local_plan,
    robot_footprint,
)
from ftnav.planning.layers import inflation_costs
from ftnav.robot.diffdrive import preset
from ftnav.scenario import scenario_from_dict
from ftnav.sensors.types import LaserConfig, LaserScan
from ftnav.sim.factory import make_navigator
from ftnav.sim.loop import run
from ftnav.world.grid import Grid

ROBOT = preset("qbot2")
# the Jackal's union of chassis and wheels (issue 16), non-convex
JACKAL_POLY = np.array([
    [0.21, -0.155], [0.21, -0.1678], [0.229, -0.1678], [0.229, -0.2078], [0.033, -0.2078],
    [0.033, -0.155], [-0.033, -0.155], [-0.033, -0.2078], [-0.229, -0.2078], [-0.229, -0.1678],
    [-0.21, -0.1678], [-0.21, 0.1678], [-0.229, 0.1678], [-0.229, 0.2078], [-0.033, 0.2078],
    [-0.033, 0.155], [0.033, 0.155], [0.033, 0.2078], [0.229, 0.2078], [0.229, 0.1678],
    [0.21, 0.1678], [0.21, 0.155]])


class _Poly:
    """A robot description with a polygon footprint, as the footprint work will provide."""

    def __init__(self, pts, base=0.37, v_wheel=2.0):
        self.points_m = np.asarray(pts, float)
        self.wheel_base_m = base
        self.v_wheel_max_mps = v_wheel


# --------------------------------------------------------------------------- kernels


@settings(max_examples=25, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), v0=st.floats(-0.5, 0.5), w0=st.floats(-2, 2))
def test_rollout_matches_reference(seed, v0, w0):
    rng = np.random.default_rng(seed)
    u = rng.uniform(-0.6, 0.6, (12, 2))
    eps = rng.normal(0, 0.4, (7, 12, 2)).astype(np.float32)
    args = ([0.3, -0.2, 1.0, v0, w0], 0.05, (-0.35, 0.5), 1.9, (0.15, 0.1, 0.175))
    c1, t1 = K.rollout(u, eps, *args)
    c2, t2 = K.rollout_reference(u, eps, *args)
    np.testing.assert_allclose(c1, c2, atol=1e-12)
    np.testing.assert_allclose(t1, t2, atol=1e-12)
    # limits: speed box and per-step changes
    assert c1[..., 0].max() <= 0.5 + 1e-12 or v0 > 0.5
    dv = np.diff(np.concatenate([np.full((7, 1), v0), c1[..., 0]], axis=1), axis=1)
    assert np.all(np.abs(dv) <= 0.15 + 1e-12)


def _poly_strategy():
    return st.sampled_from(["square", "jackal", "triangle"])


def _poly(name):
    return {"square": np.array([[0.2, 0.15], [-0.2, 0.15], [-0.2, -0.15], [0.2, -0.15]]),
            "jackal": JACKAL_POLY,
            "triangle": np.array([[0.3, 0.0], [-0.1, 0.2], [-0.1, -0.23]])}[name]


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), name=_poly_strategy())
def test_footprint_cost_matches_brute_force(seed, name):
    rng = np.random.default_rng(seed)
    g = rng.integers(0, 256, (14, 16)).astype(np.uint8)
    g[rng.random(g.shape) < 0.85] = 0
    poses = np.column_stack([rng.uniform(-0.1, 0.9, 6), rng.uniform(-0.1, 0.8, 6), rng.uniform(-4, 4, 6)])
    a = K.footprint_cell_cost(g, 0.05, (0.0, 0.0), _poly(name), poses)
    b = K.footprint_cell_cost_reference(g, 0.05, (0.0, 0.0), _poly(name), poses)
    assert a.tolist() == b.tolist()


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), name=_poly_strategy())
def test_polygon_distance_matches_reference(seed, name):
    pts = np.random.default_rng(seed).uniform(-0.5, 0.5, (20, 2))
    np.testing.assert_allclose(K.polygon_signed_distance(_poly(name), pts),
                               K.polygon_signed_distance_reference(_poly(name), pts), atol=1e-12)


def test_furthest_index_matches_reference():
    rng = np.random.default_rng(3)
    traj = rng.uniform(0, 2, (30, 5, 3))
    path = np.column_stack([np.linspace(0, 2, 41), np.linspace(0, 1, 41)])
    assert K.furthest_path_index(traj, path) == K.furthest_path_index_reference(traj, path)


@pytest.mark.parametrize("name", ["circle", "jackal"])
def test_score_matches_reference(name):
    rng = np.random.default_rng(5)
    lethal = np.zeros((40, 40), bool)
    lethal[rng.integers(0, 40, 25), rng.integers(0, 40, 25)] = True
    poly = np.zeros((0, 2)) if name == "circle" else JACKAL_POLY
    r_in = 0.2 if name == "circle" else 0.155
    g = inflation_costs(lethal, 0.05, r_in, 0.45, 10.0)
    g[:3, :3] = 255
    ctl = MPPIController(MPPIControllerConfig(batch_size=60, time_steps=16, inflation_radius_m=0.45),
                         _Poly(poly) if len(poly) else ROBOT)
    state = np.array([0.6, 0.9, 0.3, 0.2, 0.0])
    u = np.tile([0.3, 0.2], (16, 1))
    eps = rng.normal(0, 0.3, (60, 16, 2))
    ctrl, traj = K.rollout(u, eps, state, 0.05, (-0.35, 0.5), 1.9, (0.15, 0.15, 0.175))
    path = np.column_stack([np.linspace(0.6, 1.9, 27), np.linspace(0.9, 1.3, 27)])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    valid = rng.random(27) > 0.2
    idx = np.array([12, 8, 10], dtype=np.int64)
    obs = np.stack([np.array([[1.0, 1.0, 0.2], [1.4, 0.6, np.nan]]) + [0.01 * t, 0.0, 0.0] for t in range(10)])
    fp = ctl._footprint_args(0.05)
    params = ctl._params(1.0, (True, True))
    params[0][9] = 3.0  # goal angle on
    args = (traj, ctrl, 0.05, g, 0.05, (0.0, 0.0), fp, params, np.array([1.9, 1.3, 0.4]), path, s,
            valid, idx, obs)
    c1, p1, col1 = K.score(*args)
    c2, p2, col2 = K.score_reference(*args)
    np.testing.assert_allclose(p1, p2, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c1, c2, rtol=1e-9, atol=1e-9)
    assert col1.tolist() == col2.tolist()
    assert np.all(p1 >= 0) and p1[:, 1].max() > 0 and p1[:, 8].max() > 0


def test_robot_footprint_adapter():
    poly, r = robot_footprint(_Poly(JACKAL_POLY))
    assert poly.shape == (22, 2) and r == pytest.approx(np.hypot(0.229, 0.2078))

    class WithFootprint:
        radius_m = 0.5
        footprint = _Poly(JACKAL_POLY)

    assert robot_footprint(WithFootprint())[0].shape == (22, 2)
    assert robot_footprint(ROBOT) == (pytest.approx(np.zeros((0, 2))), ROBOT.radius_m)


def test_local_plan_goes_around_a_wall():
    g = Grid(np.zeros((61, 61), np.uint8), 0.05, (-1.525, -1.525))
    g.data[10:50, 40] = 254
    plan, ok = local_plan(g, [0.0, 0.0], [[3.0, 0.0]])
    assert ok and plan[-1].tolist() == [3.0, 0.0]
    ix, iy, inside = g.world_to_cell(plan)
    assert not np.any(g.data[iy[inside], ix[inside]] >= 253)


# --------------------------------------------------------------------------- controller alone


def _drive(ctl, pose, goal, steps, dt, costmap, obstacles_at=None):
    """Kinematic closed loop of the controller alone; returns poses (N, 3) and commands (N, 2)."""
    pose = np.asarray(pose, float).copy()
    cmd = np.zeros(2)
    poses, cmds = [pose.copy()], []
    for i in range(steps):
        ctl.set_plan(np.vstack([pose[:2], goal]))
        pred = obstacles_at(i * dt) if obstacles_at is not None else None
        v, w = ctl.compute(pose, cmd, costmap, pred)
        cmd = np.array([v, w])
        cmds.append(cmd)
        for _ in range(10):
            pose = pose + np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w]) * dt / 10
        poses.append(pose.copy())
        if np.hypot(*(pose[:2] - goal)) < 0.05:
            break
    return np.array(poses), np.array(cmds)


EMPTY = Grid(np.zeros((160, 160), np.uint8), 0.05, (-2.0, -4.0))


def test_empty_world_converges_within_limits():
    cfg = MPPIControllerConfig(batch_size=400, control_dt_s=0.05)
    ctl = MPPIController(cfg, ROBOT)
    ctl.reset(np.random.default_rng(0))
    goal = np.array([3.0, 1.0])
    poses, cmds = _drive(ctl, [0.0, 0.0, -0.5], goal, 300, 0.05, EMPTY)
    assert np.hypot(*(poses[-1, :2] - goal)) < 0.15
    v, w = cmds[:, 0], cmds[:, 1]
    assert v.max() <= cfg.vx_max_mps + 1e-12 and v.min() >= cfg.vx_min_mps - 1e-12
    assert np.abs(w).max() <= cfg.wz_max_radps + 1e-12
    dv = np.diff(np.concatenate([[0.0], v]))
    dw = np.diff(np.concatenate([[0.0], w]))
    assert np.all(dv <= cfg.ax_max_mps2 * cfg.model_dt_s + 1e-9)
    assert np.all(dv >= cfg.ax_min_mps2 * cfg.model_dt_s - 1e-9)
    assert np.all(np.abs(dw) <= cfg.az_max_radps2 * cfg.model_dt_s + 1e-9)
    assert np.all(np.abs(v) + np.abs(w) * ROBOT.wheel_base_m / 2 <= ROBOT.v_wheel_max_mps + 1e-9)


def test_same_seed_same_commands_and_thread_count_does_not_matter():
    import numba

    def once(threads):
        old = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            ctl = MPPIController(MPPIControllerConfig(batch_size=300), ROBOT)
            ctl.reset(np.random.default_rng(42))
            return _drive(ctl, [0.0, 0.0, 0.0], np.array([2.0, 0.5]), 15, 0.05, EMPTY)[1]
        finally:
            numba.set_num_threads(old)

    a = once(1)
    b = once(numba.config.NUMBA_NUM_THREADS)
    assert np.array_equal(a, b)
    ctl = MPPIController(MPPIControllerConfig(batch_size=300), ROBOT)
    ctl.reset(np.random.default_rng(43))
    c = _drive(ctl, [0.0, 0.0, 0.0], np.array([2.0, 0.5]), 15, 0.05, EMPTY)[1]
    assert not np.array_equal(a, c)


def test_predicted_crossing_obstacle_is_not_hit():
    """A 0.3 m disc crosses the straight line at x = 1.5 m, timed to meet the robot there; with
    its predicted motion the robot waits or swerves and never overlaps it."""
    cfg = MPPIControllerConfig(batch_size=600, control_dt_s=0.05)
    ctl = MPPIController(cfg, ROBOT)
    ctl.reset(np.random.default_rng(1))
    speed, r_obs = 0.5, 0.3
    t_meet = 1.5 / 0.45

    def obstacle(t):
        return np.array([1.5, -speed * (t - t_meet), r_obs])

    def predicted(t):
        ts = t + cfg.model_dt_s * np.arange(1, cfg.time_steps + 1)
        return np.stack([obstacle(tt) for tt in ts])[:, None, :]

    goal = np.array([3.0, 0.0])
    poses, _ = _drive(ctl, [0.0, 0.0, 0.0], goal, 400, 0.05, EMPTY, predicted)
    t = 0.05 * np.arange(len(poses))
    ob = np.array([obstacle(tt) for tt in t])
    clearance = np.hypot(*(poses[:, :2] - ob[:, :2]).T) - r_obs - ROBOT.radius_m
    assert clearance.min() > 0.0
    assert np.hypot(*(poses[-1, :2] - goal)) < 0.15
    # without the prediction the same robot drives into it
    ctl.reset(np.random.default_rng(1))
    blind, _ = _drive(ctl, [0.0, 0.0, 0.0], goal, 120, 0.05, EMPTY)  # past the meeting time
    ob = np.array([obstacle(tt) for tt in 0.05 * np.arange(len(blind))])
    assert (np.hypot(*(blind[:, :2] - ob[:, :2]).T) - r_obs - ROBOT.radius_m).min() < 0.0


# --------------------------------------------------------------------------- navigator


def _scenario(obstacles, goal=(3.0, 0.0), params=None):
    return scenario_from_dict({
        "name": "mppi_test", "robot": {"preset": "qbot2"},
        "sensors": {"laser": {"fov_deg": 360, "n_beams": 360, "range_max_m": 4.0, "noise_std_m": 0.0,
                              "n_sectors": 0}},
        "world": {"bounds": [-1, 4.5, -2, 2], "walls_around": True, "obstacles": obstacles},
        "start": {"x_m": 0.0, "y_m": 0.0}, "goal": {"x_m": goal[0], "y_m": goal[1]},
        "goal_tolerance_m": 0.15, "time_limit_s": 40, "control_dt_s": 0.1, "physics_dt_s": 0.01,
        "v_max_mps": 0.5, "navigator": {"name": "mppi", "params": params or {"batch_size": 500}}})


def _commands_within_limits(res, nav):
    ccfg = nav.controller_.config
    live = res.log["mode"] != "end"
    v, w = res.log["cmd_v_mps"][live], res.log["cmd_w_radps"][live]
    dt = 0.1
    assert v.max() <= ccfg.vx_max_mps + 1e-9 and v.min() >= ccfg.vx_min_mps - 1e-9
    assert np.abs(w).max() <= ccfg.wz_max_radps + 1e-9
    dv = np.diff(np.concatenate([[0.0], v]))
    assert np.all(np.abs(dv) <= ccfg.ax_max_mps2 * dt + 1e-9)
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], w]))) <= ccfg.az_max_radps2 * dt + 1e-9)


def test_navigator_empty_world_reaches_goal():
    sc = _scenario([])
    nav = make_navigator("mppi", {"batch_size": 500})
    res = run(sc, nav, seed=0)
    assert res.outcome == "goal_reached", res.reason
    _commands_within_limits(res, nav)


def test_navigator_avoids_static_obstacle():
    sc = _scenario([{"type": "circle", "center": [1.5, 0.0], "radius": 0.3}])
    nav = make_navigator("mppi", {"batch_size": 500})
    res = run(sc, nav, seed=0)
    assert res.outcome == "goal_reached", res.reason
    assert res.log["min_clearance_m"].min() > 0.05
    assert np.abs(res.log["pose_true"][:, 1]).max() > 0.3  # it went around
    _commands_within_limits(res, nav)


def test_navigator_same_seed_same_run():
    sc = _scenario([{"type": "circle", "center": [1.5, 0.2], "radius": 0.25}])
    a = run(sc, make_navigator("mppi", {"batch_size": 300}), seed=3)
    b = run(sc, make_navigator("mppi", {"batch_size": 300}), seed=3)
    assert np.array_equal(a.log["cmd_v_mps"], b.log["cmd_v_mps"])
    assert np.array_equal(a.log["pose_true"], b.log["pose_true"])


def test_navigator_contract():
    lc = LaserConfig(n_beams=60, fov_rad=2 * np.pi, range_max_m=4.0)
    ctx = NavContext(ROBOT, lc, None, 0.1, np.array([[2.0, 0.5], [3.0, 0.0]]), 0.2, np.zeros(3), 0.5)
    ranges = np.full(60, 4.0)
    ranges[:5] = 1.0
    nr = ranges >= 4.0
    bad = np.full(60, np.nan)
    obs = []
    for i in range(8):
        r = bad if i == 5 else ranges
        scan = LaserScan(r, lc.angles_rad, nr if i != 5 else np.zeros(60, bool), 0.02, 4.0)
        p = np.array([0.05 * i, 0.0, 0.0])
        obs.append(Observation(0.1 * i, p, p, np.zeros(2), 0.0, scan))
    obs.append(Observation(0.9, np.array([np.nan, 0, 0]), np.zeros(3), np.zeros(2), 0.0, None))
    check_navigator(MPPINavigator(MPPIConfig(batch_size=200)), ctx, obs)


def test_config_rejects_bad_values():
    from ftnav.errors import InputError, ScenarioError

    with pytest.raises(InputError, match="temperature"):
        MPPIControllerConfig(temperature=0.0)
    with pytest.raises(InputError, match="batch_size"):
        MPPIConfig(batch_size=0)
    with pytest.raises(ScenarioError, match="bogus"):
        make_navigator("mppi", {"bogus": 1})


def test_footprint_cost_agrees_with_planning_footprint_check():
    """The critic's in-kernel footprint cost and ftnav.planning.footprint_check count the same
    cells (away from the map border and without unknown cells, where their conventions differ:
    outside / unknown is lethal there, free here)."""
    from ftnav.planning.footprint_check import poses_cost

    rng = np.random.default_rng(11)
    g = rng.integers(0, 254, (40, 40)).astype(np.uint8)
    g[rng.random(g.shape) < 0.9] = 0
    g[rng.random(g.shape) < 0.01] = 254
    poses = np.column_stack([rng.uniform(0.6, 1.4, 50), rng.uniform(0.6, 1.4, 50), rng.uniform(-4, 4, 50)])
    for poly in (JACKAL_POLY, _poly("triangle")):
        a = K.footprint_cell_cost(g, 0.05, (0.0, 0.0), poly, poses)
        b = poses_cost(g, 0.0, 0.0, 0.05, poly, poses)
        assert a.tolist() == b.tolist()


# --------------------------------------------------------------------------- issue 16: scale


def _probe_scenario(v_max, dynamic=(), time_limit=40.0, obstacles=(), params=None):
    return scenario_from_dict({
        "name": "mppi_probe", "robot": {"preset": "qbot2"},
        "sensors": {"laser": {"fov_deg": 360, "n_beams": 360, "range_max_m": 4.0, "noise_std_m": 0.005,
                              "n_sectors": 0}},
        "world": {"bounds": [-1, 4.5, -2.5, 2.5], "walls_around": True, "obstacles": list(obstacles)},
        "dynamic_obstacles": list(dynamic),
        "start": {"x_m": 0.0, "y_m": 0.0}, "goal": {"x_m": 3.0, "y_m": 0.0},
        "goal_tolerance_m": 0.15, "time_limit_s": time_limit, "control_dt_s": 0.1, "physics_dt_s": 0.02,
        "v_max_mps": v_max, "navigator": {"name": "mppi", "params": params or {"batch_size": 300}}})


def test_navigator_moves_at_a_low_speed_limit():
    """At the thesis' 0.03 m/s the robot covers most of what the limit allows (it crept at a
    tenth of it when the control cost was not scaled with the noise)."""
    res = run(_probe_scenario(0.03, time_limit=20.0), make_navigator("mppi", {"batch_size": 300}), seed=0)
    x = res.log["pose_true"][:, 0]
    assert x[-1] > 0.5 * 0.03 * 20.0, x[-1]
    assert res.log["cmd_v_mps"].max() <= 0.03 + 1e-9


def test_navigator_moves_with_a_one_second_horizon():
    """With a 1 s horizon (20 steps of 0.05 s) the robot still drives to a goal 3 m away."""
    nav = make_navigator("mppi", {"batch_size": 300, "time_steps": 20})
    res = run(_probe_scenario(0.2, time_limit=30.0), nav, seed=0)
    assert res.outcome == "goal_reached", res.reason
    print("time", res.log["t_s"][-1])


def test_navigator_predicts_and_avoids_a_crossing_obstacle():
    """A 0.15 m disc crosses the start-goal line at x = 1.5 m at 0.15 m/s, timed to meet the
    robot there. With its laser tracker's predictions (the navigator never reads the world) the
    robot reaches the goal; blind to the motion it collides with it."""
    speed, t_meet = 0.15, 7.0
    dyn = [{"shape": {"type": "circle", "center": [1.5, speed * t_meet], "radius": 0.15}, "appear_s": 0.0,
            "path": [[1.5, speed * t_meet], [1.5, -2.0]], "speed_mps": speed}]
    seen, gap = [], []

    def on_step(st):
        seen.append(len(st.navigator.tracker_.moving_tracks()))
        c = np.array(st.scenario.world.dynamic[0].shape_at(st.obs.t_s).center_m)
        gap.append(float(np.hypot(*(st.pose_true[:2] - c))) - 0.15 - st.scenario.robot.radius_m)

    res = run(_probe_scenario(0.3, dyn), make_navigator("mppi", {"batch_size": 400}), seed=0, on_step=on_step)
    assert res.outcome == "goal_reached", res.reason
    assert max(seen) == 1  # the obstacle was tracked and predicted, nothing else
    # avoided with room to spare, and predicted well before the closest approach
    k_close = int(np.argmin(gap))
    assert gap[k_close] > 0.05, gap[k_close]
    first = seen.index(1)
    assert first < k_close - 10, (first, k_close)
    blind = run(_probe_scenario(0.3, dyn), make_navigator("mppi", {"batch_size": 400, "predict_obstacles": False}),
                seed=0)
    assert blind.outcome == "collision", blind.reason


def test_planned_mppi_follows_at_the_thesis_speed():
    """thesis_static_nofault (0.03 m/s) with the MPPI follower, its first 50 s: after the
    mapping turn the robot follows the plan at most of the speed limit. The whole run reaches the
    goal at t = 335 s (too long for a unit test; README). Before the control cost was scaled
    with the speed, MPPI at 0.03 m/s crept at 0.0035 m/s (an empty-world probe)."""
    from ftnav.scenario import load_scenario

    sc = load_scenario("thesis_static_nofault")
    p = dict(sc.model.navigator.params)
    p.update({"follower": "mppi", "follower_params": {"batch_size": 100}})
    res = run(sc.with_navigator("planned", p).with_overrides(time_limit_s=50.0), seed=0, record_telemetry=False)
    follow = res.log["mode"] == "follow"
    t_follow = float(np.count_nonzero(follow)) * 0.1
    assert t_follow > 15.0
    x = res.log["pose_true"][:, 0]
    assert x[-1] > 0.5 * 0.03 * t_follow, (x[-1], t_follow)


def test_mppi_tracker_options_defaults_and_overrides():
    """The MPPI navigator's tracker coasts (4 s), re-confirms (3 s), keeps moving cut clusters and
    associates moving clusters only by default, without velocity inflation; the plain
    ``TrackerConfig`` (DWA's) has all of them off; the parameters reach the tracker, and a bad
    value is refused naming the field."""
    from ftnav.control.mppi import MPPIConfig, MPPIFollowerConfig
    from ftnav.errors import InputError
    from ftnav.perception.tracking import TrackerConfig

    sc = _probe_scenario(0.3).with_overrides(time_limit_s=0.3)
    nav = make_navigator("mppi", {"batch_size": 100})
    run(sc, nav, seed=0, record_telemetry=False)
    c = nav.tracker_.config
    assert c.coast_unseen_s == 4.0 and c.predict_sigma_k == 0.0 and c.reconfirm_s == 3.0
    assert c.keep_cut_moving and c.associate_moving_only
    on = make_navigator("mppi", {"batch_size": 100, "tracker_coast_unseen_s": 0.0, "tracker_predict_sigma_k": 1.0,
                                 "tracker_keep_cut_moving": False})
    run(sc, on, seed=0, record_telemetry=False)
    assert on.tracker_.config.coast_unseen_s == 0.0 and on.tracker_.config.predict_sigma_k == 1.0
    assert not on.tracker_.config.keep_cut_moving
    f = MPPIFollowerConfig()  # the follower keeps the plain tracker (README, session 7)
    assert f.tracker_coast_unseen_s == 0.0 and f.tracker_reconfirm_s == 0.0
    assert not f.tracker_keep_cut_moving and not f.tracker_associate_moving_only
    plain = TrackerConfig()
    assert plain.coast_unseen_s == 0.0 and plain.predict_sigma_k == 0.0 and plain.reconfirm_s == 0.0
    assert not plain.keep_cut_moving and not plain.associate_moving_only
    for cls in (MPPIConfig, MPPIFollowerConfig):
        with pytest.raises(InputError, match="tracker_coast_unseen_s"):
            cls(tracker_coast_unseen_s=-1.0)


def test_planned_leaves_a_tracked_moving_obstacle_to_the_mppi_follower():
    """With ``moving_obstacles_to_follower`` the planner's blocked-path check skips the path cells
    near a moving obstacle that the MPPI follower tracks (its ``moving_discs``): a blocked cell
    there does not make it replan; by default it does."""
    import numpy as np

    sc = _probe_scenario(0.2, time_limit=0.3).with_navigator(
        "planned", {"follower": "mppi", "follower_params": {"batch_size": 50}, "spin": False})
    navs = {}
    for on in (False, True):
        nav = make_navigator("planned", {"follower": "mppi", "follower_params": {"batch_size": 50},
                                         "spin": False, "moving_obstacles_to_follower": on})
        run(sc, nav, seed=0, record_telemetry=False)
        navs[on] = nav
    for on, nav in navs.items():
        nav.follower_.moving_discs = lambda: np.array([[1.5, 0.0, 0.15]])
        m = nav.mapper_
        res = m.resolution_m
        xs = np.arange(0.0, 3.0, res)
        cells = np.column_stack([np.floor((xs - m.origin_xy_m[0]) / res),
                                 np.full(len(xs), np.floor((0.0 - m.origin_xy_m[1]) / res))]).astype(np.int64)
        kept = nav._away_from_moving(cells)
        kx = m.origin_xy_m[0] + (kept[:, 0] + 0.5) * res
        assert len(kept) < len(cells) and np.all(np.abs(kx - 1.5) > 0.15 + 0.175)
        assert np.any(kx < 1.0) and np.any(kx > 2.0)
        # an obstacle cell on the path, where the moving disc is
        nav.path_ = np.array([[3.0, 0.0]])
        nav.follower_.set_plan(np.array([[0.0, 0.0], [3.0, 0.0]]))
        ix, iy = int(np.floor((1.5 - m.origin_xy_m[0]) / res)), int(np.floor(-m.origin_xy_m[1] / res))
        m.logodds_[:] = -5.0
        m.logodds_[iy, ix] = 5.0
        nav.path_optimistic_ = True
        assert nav._blocked(np.array([0.0, 0.0, 0.0])) == (not on)


# --------------------------------------------------------------------------- moving obstacles beyond the horizon


def test_lane_dwell_cost_ahead_in_the_lane_only():
    """An obstacle comes down x = 0 at 0.1 m/s: ending in its lane ahead of it costs, more the
    sooner it arrives and the nearer the centre line; beside the lane, behind the obstacle,
    beyond ``lane_horizon_s``, or leaving the lane sideways in time costs nothing."""
    from ftnav.control.mppi import lane_dwell_cost

    ob = np.array([[[0.0, y, 0.15]] for y in 2.0 - 0.1 * 0.05 * np.arange(1, 57)])
    ends = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.3, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 3.0, 0.0],
                     [0.0, -5.0, 0.0]])
    c = lane_dwell_cost(ends, np.zeros(len(ends)), ob, 0.05, 56, 0.2, 20.0)
    assert c[0] > 0 and c[1] > c[0]  # sooner is worse
    assert 0 < c[2] < c[0]  # off the centre line is better, still inside (0.45 m half width)
    assert c[3] == 0 and c[4] == 0 and c[5] == 0  # beside, behind, 70 s away
    # crossing the lane at 0.2 m/s (0.45 m to go, 2.3 s) beats the obstacle (13 s away)
    assert lane_dwell_cost(ends[:1], np.array([0.2]), ob, 0.05, 56, 0.2, 20.0)[0] == 0
    # ... but not at 0.02 m/s (22 s); nor going along the lane (heading down it)
    assert lane_dwell_cost(ends[:1], np.array([0.02]), ob, 0.05, 56, 0.2, 20.0)[0] > 0
    assert lane_dwell_cost(np.array([[0.0, 0.0, -np.pi / 2]]), np.array([0.2]), ob, 0.05, 56, 0.2,
                           20.0)[0] > 0
    # no prediction, a single row (no velocity) or a standing obstacle: no lane
    assert not lane_dwell_cost(ends, np.zeros(len(ends)), ob[:1], 0.05, 56, 0.2, 20.0).any()
    still = np.repeat(ob[:1], 56, axis=0)
    assert not lane_dwell_cost(ends, np.zeros(len(ends)), still, 0.05, 56, 0.2, 20.0).any()


def test_lane_and_escape_options_off_for_the_follower_on_for_the_navigator():
    from ftnav.control.mppi import MPPIFollowerConfig

    assert MPPIControllerConfig().lane_weight == 0 and not MPPIControllerConfig().escape_samples
    assert MPPIFollowerConfig().lane_weight == 0 and not MPPIFollowerConfig().escape_samples
    assert MPPIConfig().lane_weight > 0 and MPPIConfig().escape_samples
    assert MPPIConfig().unseen_reverse_weight == 0 and MPPIControllerConfig().unseen_reverse_weight == 0


@pytest.mark.parametrize("seed", [0, 1])
def test_stopped_robot_leaves_the_lane_of_an_oncoming_obstacle(seed):
    """The robot stands at its goal, a wall behind its right side; a 0.15 m disc comes down its
    lane at 0.15 m/s and stops where the robot is. The plain controller stays (it turns on the
    spot: white noise averaged over the horizon hardly moves a sample's end) and is hit; with
    the escape samples and the lane cost it drives out of the lane: no contact."""
    res = 0.05
    lethal = np.zeros((160, 160), bool)
    lethal[int(3.4 / res):int(3.55 / res), int(1.4 / res):int(3.2 / res)] = True  # y -0.6..-0.45, x -0.6..1.2
    cm = Grid(inflation_costs(lethal, res, ROBOT.radius_m, 0.55, 10.0), res, (-2.0, -4.0))
    speed, r = 0.15, 0.15

    def gap(lane_weight, escape):
        from ftnav.control.mppi import scaled_to_speed

        cfg = scaled_to_speed(MPPIControllerConfig(batch_size=500, control_dt_s=0.1, vx_max_mps=0.2,
                                                   vx_min_mps=-0.2, lane_weight=lane_weight,
                                                   escape_samples=escape))
        ctl = MPPIController(cfg, ROBOT)
        ctl.reset(np.random.default_rng(seed))
        pose, cmd, out = np.array([0.3, 0.0, 0.0]), np.zeros(2), []
        for i in range(250):
            t = 0.1 * i
            ob = np.array([0.3, max(2.5 - speed * t, -0.1)])
            out.append(float(np.hypot(*(pose[:2] - ob))) - r - ROBOT.radius_m)
            ts = t + cfg.model_dt_s * np.arange(1, cfg.time_steps + 1)
            pred = np.stack([np.full_like(ts, 0.3), 2.5 - speed * ts, np.full_like(ts, r)], axis=1)[:, None, :]
            ctl.set_plan(np.array([[0.3, 0.0], [0.32, 0.0]]))
            v, w = ctl.compute(pose, cmd, cm, pred)
            cmd = np.array([v, w])
            for _ in range(10):
                pose = pose + np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w]) * 0.01
        return min(out)

    assert gap(0.0, False) < 0.0
    assert gap(30.0, True) > 0.1


def test_no_backing_onto_cells_never_seen():
    """The goal is 1 m behind the robot and everything behind it (x < 0.2 m) was never seen:
    with ``unseen_reverse_weight`` the robot turns round instead of backing there (a few
    centimetres at most, while its first samples brake); without it, it backs most of the way."""
    seen = np.ones(EMPTY.data.shape, bool)
    seen[:, :int((0.2 + 2.0) / 0.05)] = False

    def backed_blind_m(weight, seed):
        from ftnav.control.mppi import scaled_to_speed

        cfg = scaled_to_speed(MPPIControllerConfig(batch_size=400, control_dt_s=0.1, vx_max_mps=0.2,
                                                   vx_min_mps=-0.2, unseen_reverse_weight=weight))
        ctl = MPPIController(cfg, ROBOT)
        ctl.reset(np.random.default_rng(seed))
        pose, cmd, goal, out = np.array([0.3, 0.0, 0.0]), np.zeros(2), np.array([-0.7, 0.0]), 0.0
        for _ in range(100):
            ctl.set_plan(np.vstack([pose[:2], goal]))
            v, w = ctl.compute(pose, cmd, EMPTY, None, seen)
            cmd = np.array([v, w])
            if v < 0 and pose[0] - ROBOT.radius_m * np.cos(pose[2]) < 0.2:
                out += -v * 0.1
            for _ in range(10):
                pose = pose + np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w]) * 0.01
        assert np.hypot(*(pose[:2] - goal)) < 0.6  # it still heads for the goal
        return out

    for seed in (0, 1):
        assert backed_blind_m(0.0, seed) > 0.1
        assert backed_blind_m(100.0, seed) < 0.03
