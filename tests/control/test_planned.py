"""PlannedNavigator (thesis ch. 4): closed-loop runs of the thesis' two experiments, replanning
only when the path is blocked, unreachable goals, particle-filter modes, contract, pieces."""

import dataclasses

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation, check_navigator
from ftnav.control.planned import (
    PlannedConfig,
    PlannedNavigator,
    disk_offsets,
    path_blocked,
    plan_on_map,
    polyline_cells,
)
from ftnav.errors import GoalOccupied, NoPath, OutOfMap, ScenarioError
from ftnav.perception.pose_error import pose_errors
from ftnav.planning.costmap import CostmapConfig
from ftnav.planning.costmap_query import path_blocked_reference
from ftnav.robot.diffdrive import preset
from ftnav.scenario import load_scenario, scenario_from_dict
from ftnav.sensors.types import DepthConfig, DepthRow, LaserConfig, LaserScan
from ftnav.sim.factory import make_navigator
from ftnav.sim.loop import Simulator, run
from ftnav.world.grid import Grid

ROBOT = preset("qbot2")


def _scenario_dict(name: str) -> dict:
    return yaml.safe_load(load_scenario(name).model.model_dump_json())


def _run(sc, seed=0):
    nav = make_navigator("planned", sc.model.navigator.params)
    res = run(sc, nav, seed=seed)
    return res, nav


@pytest.fixture(scope="module")
def static_run():
    return _run(load_scenario("thesis_static"))


@pytest.fixture(scope="module")
def dynamic_run():
    return _run(load_scenario("thesis_dynamic"))


# --------------------------------------------------------------------------- closed loop


def test_thesis_static_reaches_goal_without_replanning(static_run):
    res, nav = static_run
    assert res.outcome == "goal_reached", res.reason
    assert res.log["min_clearance_m"].min() > 0.0
    modes = res.log["tel/nav/mode"]
    # one full turn first, then one plan, then following
    assert modes[0] == "spin" and "plan" in set(modes.tolist())
    first_plan = int(np.flatnonzero(modes == "plan")[0])
    assert np.all(modes[:first_plan] == "spin")
    assert res.log["tel/nav/n_replans"][-1] == 0
    assert len(nav.plan_history()) == 1
    # the thesis' straight path: obstacles beside the line do not bend it
    wp = nav.plan_history()[0][1]
    assert np.abs(wp[:, 1]).max() < 0.05
    # the thesis' timeline: at 60 s the robot is 1-1.6 m out (thesis 5.1.2: ~1.5 m)
    k60 = int(np.searchsorted(res.log["t_s"], 60.0))
    assert 1.0 < res.log["pose_true"][k60, 0] < 1.6
    assert res.log["t_s"][-1] > 80.0


def test_thesis_dynamic_replans_around_the_obstacle(dynamic_run):
    res, nav = dynamic_run
    assert res.outcome == "goal_reached", res.reason
    assert res.log["min_clearance_m"].min() > 0.0
    n_rep = int(res.log["tel/nav/n_replans"][-1])
    assert n_rep >= 1
    appear = res.scenario.model.dynamic_obstacles[0].appear_s
    plans = nav.plan_history()
    assert len(plans) == n_rep + 1
    # no replan before the obstacle exists; the first one soon after it appears
    assert plans[0][0] < appear and all(t >= appear for t, _ in plans[1:])
    assert plans[1][0] < appear + 5.0
    # the first plan goes through the obstacle's square, the replanned ones keep clear of it
    sq = res.scenario.world.dynamic[0].shape

    def min_dist(wp):
        pts = np.concatenate([np.linspace(a, b, 50) for a, b in zip(wp[:-1], wp[1:], strict=True)])
        return float(np.min(res.scenario.world.clearance(pts, appear + 1.0)))

    assert min_dist(plans[0][1]) <= 0.0
    assert min_dist(plans[-1][1]) > ROBOT.radius_m
    assert sq is not None
    # the log carries the histories for the figures
    assert "plans_t_s" in res.log and len(res.log["plans_t_s"]) == len(plans)
    assert res.log["maps"].ndim == 3 and res.log["maps"].dtype == np.int8


def test_periodic_replanning_counts(static_run):
    d = _scenario_dict("thesis_static")
    d["navigator"]["params"] = {**d["navigator"]["params"], "replan_period_s": 10.0}
    res, nav = _run(scenario_from_dict(d))
    assert res.outcome == "goal_reached"
    t_plan = nav.plan_history()[0][0]
    t_end = res.log["t_s"][-1]
    expected = int(np.floor((t_end - t_plan - 1e-9) / 10.0))
    assert abs(int(res.log["tel/nav/n_replans"][-1]) - expected) <= 1
    assert expected >= 5


def _enclosed(goal_inside=True):
    d = _scenario_dict("thesis_static")
    d["world"]["obstacles"] = [
        {"type": "wall", "start": [1.6, -0.4], "end": [2.4, -0.4]},
        {"type": "wall", "start": [2.4, -0.4], "end": [2.4, 0.4]},
        {"type": "wall", "start": [2.4, 0.4], "end": [1.6, 0.4]},
        {"type": "wall", "start": [1.6, 0.4], "end": [1.6, -0.4]},
    ]
    d["goal"] = {"x_m": 2.0, "y_m": 0.0}
    d["v_max_mps"] = 0.2
    d["time_limit_s"] = 150
    d["navigator"]["params"] = {"spin_w_radps": 1.0}
    return scenario_from_dict(d)


def test_enclosed_goal_ends_unreachable_with_a_reason():
    res, nav = _run(_enclosed())
    assert res.outcome == "unreachable"
    assert "NoPath" in res.reason or "GoalOccupied" in res.reason
    assert res.log["min_clearance_m"].min() > 0.0
    modes = res.log["tel/nav/mode"].tolist()
    # it looked (turned in place) before giving up, and it had tried the optimistic plan
    assert "unreachable" in modes
    assert bool(np.any(res.log["tel/nav/plan_unknown_free"]))
    assert res.log["t_s"][-1] < 150.0


def test_pf_slam_mode_tracks_in_thesis_dynamic():
    d = _scenario_dict("thesis_dynamic")
    d["navigator"]["params"] = {**d["navigator"]["params"], "localization": "pf"}
    res, nav = _run(scenario_from_dict(d))
    assert res.outcome == "goal_reached", res.reason
    assert nav.n_pf_updates_ > 20
    err = pose_errors(res.log)
    assert err["pose_error_source"] == "tel/nav/pose_est_nav"
    assert err["pose_rmse_m"] < 0.03  # measured 0.009 m (seed 0)
    assert err["heading_rmse_rad"] < 0.05


def _raster(world, bounds, res=0.05):
    x0, x1, y0, y1 = bounds
    w, h = int(round((x1 - x0) / res)), int(round((y1 - y0) / res))
    yy, xx = np.mgrid[0:h, 0:w]
    c = np.column_stack([x0 + (xx.ravel() + 0.5) * res, y0 + (yy.ravel() + 0.5) * res])
    return Grid((world.clearance(c, 0.0) <= 0.75 * res).reshape(h, w), res, (x0, y0))


def test_pf_known_map_beats_slipping_odometry():
    d = _scenario_dict("thesis_static")
    d["sensors"]["laser"] = {"fov_deg": 360, "n_beams": 180, "range_max_m": 6.0,
                             "noise_std_m": 0.01, "n_sectors": 0}
    d["sensors"]["encoders"] = {"slip_std": 0.05}
    d["v_max_mps"] = 0.15
    sc = scenario_from_dict(d)
    km = _raster(sc.world, (-2.0, 4.5, -2.5, 2.5))
    nav = PlannedNavigator(PlannedConfig(localization="pf_known_map", spin_w_radps=1.0))
    sim = Simulator(sc)
    obs = sim.reset(0)
    nav.reset(dataclasses.replace(sim.context(), known_map=km), sim.rngs["navigator"])
    e_nav, e_odom = [], []
    done = False
    while not done:
        cmd = nav.step(obs)
        e_nav.append(np.hypot(*(nav.telemetry["pose_est_nav"][:2] - sim.pose[:2])))
        e_odom.append(np.hypot(*(obs.odom_pose[:2] - sim.pose[:2])))
        obs, done = sim.step(cmd)
    assert sim.outcome == "goal_reached"
    rms_nav = float(np.sqrt(np.mean(np.square(e_nav))))
    rms_odom = float(np.sqrt(np.mean(np.square(e_odom))))
    assert rms_nav < 0.02  # measured 0.004 m; pure odometry 0.075 m
    assert rms_nav < 0.3 * rms_odom


def test_pf_known_map_without_map_is_an_error():
    ctx = _ctx(depth=DepthConfig())
    nav = PlannedNavigator(PlannedConfig(localization="pf_known_map"))
    with pytest.raises(ValueError, match="known_map"):
        nav.reset(ctx, np.random.default_rng(0))


# ------------------------------------------------------------------ contract, config


def _ctx(laser=None, depth=None, goal=(1.0, 0.0)):
    return NavContext(ROBOT, laser, depth, 0.1, np.array([goal], float), 0.1, np.zeros(3), 0.3)


def _synthetic_obs(n, laser_cfg=None, depth_cfg=None):
    """A robot turning in place in a round room of radius 2 m, then creeping forward."""
    out = []
    for k in range(n):
        th = 0.15 * k
        x = 0.0 if k < 45 else 0.01 * (k - 45)
        pose = np.array([x, 0.0, np.arctan2(np.sin(th), np.cos(th))])
        laser = depth = None
        if laser_cfg is not None:
            a = laser_cfg.angles_rad
            r = np.full(a.shape, 2.0 - x * np.cos(pose[2] + a))
            laser = LaserScan(r, a, np.zeros(a.shape, bool), laser_cfg.range_min_m,
                              laser_cfg.range_max_m)
        if depth_cfg is not None:
            a = depth_cfg.angles_rad
            d = (2.0 - x * np.cos(pose[2] + a)) * np.cos(a)
            d[::37] = 0.0  # invalid columns
            depth = DepthRow(d, a, depth_cfg.range_min_m, depth_cfg.range_max_m)
        out.append(Observation(0.1 * k, pose, pose.copy(), np.zeros(2), float(pose[2]),
                               laser=laser, depth=depth))
    return out


@pytest.mark.parametrize("loc", ["odometry", "pf"])
def test_check_navigator_contract(loc):
    las = LaserConfig(fov_rad=np.deg2rad(270), n_beams=60, range_max_m=4.0)
    dep = DepthConfig(n_cols=64)
    cfg = PlannedConfig(mapping_sensor="both", localization=loc, spin_w_radps=1.5,
                        pf_n_particles=50)
    nav = PlannedNavigator(cfg)
    obs = _synthetic_obs(70, las, dep)
    check_navigator(nav, _ctx(las, dep), obs)


def test_modes_after_the_spin_and_telemetry_keys():
    las = LaserConfig(fov_rad=2 * np.pi, n_beams=90, range_max_m=4.0)
    nav = PlannedNavigator(PlannedConfig(mapping_sensor="laser", spin_w_radps=1.5))
    nav.reset(_ctx(las), np.random.default_rng(0))
    modes = [nav.step(o).mode for o in _synthetic_obs(60, las)]
    assert modes[0] == "spin" and "plan" in modes and modes[-1] == "follow"
    assert modes.index("plan") >= 41  # 2 pi / 0.15 rad per step
    tel = nav.telemetry
    for key in ("mode", "n_replans", "n_plans", "path_remaining_m", "pose_est_nav"):
        assert key in tel
    assert tel["pose_est_nav"].shape == (3,)
    assert 0.0 < tel["path_remaining_m"] < 1.1
    assert not any(k.startswith("pose_true") for k in tel)


def test_config_errors_are_named():
    with pytest.raises(ValueError, match="mapping_sensor"):
        PlannedConfig(mapping_sensor="sonar")
    with pytest.raises(ValueError, match="localization"):
        PlannedConfig(localization="gps")
    with pytest.raises(ValueError, match="p_hit"):
        PlannedConfig(p_hit=0.4)
    with pytest.raises(ScenarioError, match="buffer_m"):
        make_navigator("planned", {"buffer_m": -1.0})
    with pytest.raises(ScenarioError, match="navigator.params.bogus"):
        make_navigator("planned", {"bogus": 1})
    nav = PlannedNavigator(PlannedConfig(mapping_sensor="depth"))
    with pytest.raises(ValueError, match="depth"):
        nav.reset(_ctx(), np.random.default_rng(0))


# ------------------------------------------------------------------------ the pieces


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), radius=st.floats(0.0, 0.4), density=st.floats(0.0, 0.1))
def test_path_blocked_equals_full_inflation(seed, radius, density):
    rng = np.random.default_rng(seed)
    occ = rng.random((30, 40)) < density
    cells = np.column_stack([rng.integers(0, 40, 25), rng.integers(0, 30, 25)])
    got = path_blocked(occ, cells, disk_offsets(radius, 0.05))
    assert got == path_blocked_reference(occ, cells, radius, 0.05)


@settings(max_examples=30, deadline=None)
@given(pts=st.lists(st.tuples(st.floats(0.01, 1.99), st.floats(0.01, 0.99)), min_size=2,
                    max_size=5))
def test_polyline_cells_cover_the_polyline(pts):
    p = np.array(pts)
    cells = polyline_cells(p, (10, 20), 0.1, (0.0, 0.0))
    dense = np.concatenate([np.linspace(a, b, 800) for a, b in zip(p[:-1], p[1:], strict=True)])
    want = {(int(x), int(y)) for x, y in np.floor(dense / 0.1)}
    got = {tuple(c) for c in cells.tolist()}
    # every crossed cell is found; extras are orthogonal neighbours of crossed cells
    assert want <= got
    for x, y in got - want:
        assert {(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)} & want
    assert len(got) == len(cells)  # no duplicates


def test_plan_on_map_strict_vs_optimistic_and_typed_errors():
    g = np.zeros((40, 60), np.int8)
    g[:, 30:] = -1  # unknown right half
    grid = Grid(g, 0.05, (0.0, 0.0))
    strict = CostmapConfig(0.1, 0.0, unknown_is_obstacle=True)
    loose = CostmapConfig(0.1, 0.0, unknown_is_obstacle=False)
    with pytest.raises((NoPath, GoalOccupied)):
        plan_on_map(grid, (0.3, 1.0), (2.5, 1.0), strict)
    wp = plan_on_map(grid, (0.3, 1.0), (2.5, 1.0), loose)
    assert np.allclose(wp[-1], (2.5, 1.0))
    with pytest.raises(OutOfMap):
        plan_on_map(grid, (0.3, 1.0), (9.0, 1.0), loose)
    # known wall across the map: no path even with unknown = free
    g2 = np.zeros((40, 60), np.int8)
    g2[:, 30] = 100
    with pytest.raises(NoPath):
        plan_on_map(Grid(g2, 0.05), (0.3, 1.0), (2.5, 1.0), loose)
    # goal in the buffer of a wall: snaps only within the allowed radius
    with pytest.raises(GoalOccupied):
        plan_on_map(Grid(g2, 0.05), (0.3, 1.0), (1.47, 1.0), loose, goal_snap_radius_m=0.05)
    wp = plan_on_map(Grid(g2, 0.05), (0.3, 1.0), (1.47, 1.0), loose, goal_snap_radius_m=0.15)
    assert np.allclose(wp[-1], (1.47, 1.0)) and len(wp) >= 2
    assert wp[-2, 0] < 1.4  # the snapped cell, then on to the true goal


def test_unknown_cost_keeps_the_path_in_known_space():
    g = np.full((40, 60), -1, np.int8)
    g[5:12, :] = 0  # a known free corridor along the bottom
    g[5:35, 0:8] = 0
    g[5:35, 52:60] = 0
    grid = Grid(g, 0.05)
    loose = CostmapConfig(0.05, 0.0, unknown_is_obstacle=False)
    direct = plan_on_map(grid, (0.2, 1.5), (2.8, 1.5), loose)
    around = plan_on_map(grid, (0.2, 1.5), (2.8, 1.5), loose, unknown_cost=5.0)
    assert direct[:, 1].min() > 1.4  # straight through the unknown
    assert around[:, 1].min() < 0.6  # goes down to the known corridor


def test_figures_are_written(dynamic_run, tmp_path):
    from ftnav.viz.planned import save_planned_figures

    res, _ = dynamic_run
    paths = save_planned_figures(res, tmp_path)
    assert {p.name for p in paths} == {"planned_map.png", "planned_plans.png",
                                       "planned_pose_error.png"}
    assert all(p.stat().st_size > 5000 for p in paths)
