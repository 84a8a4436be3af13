"""Planner + controller as Nav2 composes them: the planned navigator with the MPPI follower on its
own Nav2 cost map, and the ``costmap`` / ``se2`` planners."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.config import ConfigError
from ftnav.control.follower import follower_names, make_follower
from ftnav.control.mppi import MPPIFollower
from ftnav.control.planned import PlannedConfig, PlannedNavigator
from ftnav.errors import ScenarioError
from ftnav.planning.layers import INSCRIBED, LETHAL
from ftnav.scenario import scenario_from_dict
from ftnav.sim.loop import run

CLUTTER = [
    {"type": "circle", "center": [1.2, 0.15], "radius": 0.2},
    {"type": "circle", "center": [1.9, -0.55], "radius": 0.2},
    {"type": "circle", "center": [2.4, 0.45], "radius": 0.2},
    {"type": "rect", "center": [3.0, -0.2], "size": [0.3, 0.5]},
]


def _scenario(obstacles, params, goal=(3.8, 0.0), robot=None, bounds=(-0.8, 4.6, -1.5, 1.5),
              time_limit_s=90):
    return scenario_from_dict({
        "name": "planned_nav2_test", "robot": robot or {"preset": "qbot2"},
        "sensors": {"laser": {"fov_deg": 360, "n_beams": 360, "range_max_m": 4.0, "noise_std_m": 0.0,
                              "n_sectors": 0}},
        "world": {"bounds": list(bounds), "walls_around": True, "obstacles": obstacles},
        "start": {"x_m": 0.0, "y_m": 0.0}, "goal": {"x_m": goal[0], "y_m": goal[1]},
        "goal_tolerance_m": 0.15, "time_limit_s": time_limit_s, "control_dt_s": 0.1,
        "physics_dt_s": 0.01, "v_max_mps": 0.4,
        "navigator": {"name": "planned", "params": params}}, "planned_nav2_test")


MPPI_FAST = {"batch_size": 300}


def test_mppi_is_a_registered_follower_bound_to_the_navigators_costmap():
    assert "mppi" in follower_names()
    f = make_follower(PlannedConfig(follower="mppi", follower_params=MPPI_FAST))
    assert isinstance(f, MPPIFollower) and f.config.batch_size == 300
    sc = _scenario([{"type": "circle", "center": [1.0, 0.0], "radius": 0.2}],
                   {"follower": "mppi", "follower_params": MPPI_FAST, "mapping_sensor": "laser"})
    from ftnav.sim.loop import Simulator

    sim = Simulator(sc)
    obs = sim.reset(seed=0)
    nav = PlannedNavigator(PlannedConfig(follower="mppi", follower_params=MPPI_FAST, mapping_sensor="laser"))
    nav.reset(sim.context(), np.random.default_rng(0))
    for _ in range(4):  # a few scans (of the initial turn) make the free space known
        obs, _ = sim.step(nav.step(obs))
    cm = nav.nav2_costmap()
    assert nav.follower_.costmap_fn_() is cm  # the follower scores on the navigator's own map
    assert cm.data.dtype == np.uint8 and cm.data.shape == nav.mapper_.shape
    # the obstacle's surface is lethal, inflated from the footprint's inscribed radius (qbot2: 0.175 m)
    ix, iy, _ = cm.world_to_cell(np.array([[0.81, 0.0], [0.81 - 0.12, 0.0], [0.81 - 0.4, 0.0]]))
    c = cm.data[iy, ix]
    assert c[0] == LETHAL and c[1] == INSCRIBED and 0 < c[2] < INSCRIBED
    # the controller's inflation parameters are the map's
    ccfg = nav.follower_.controller_.config
    assert ccfg.inflation_radius_m == nav.inflation_radius_m_
    assert ccfg.cost_scaling_factor == nav.config.inflation_cost_scaling_factor


def test_planned_with_mppi_reaches_the_goal_in_clutter():
    sc = _scenario(CLUTTER, {"follower": "mppi", "follower_params": MPPI_FAST, "mapping_sensor": "laser",
                             "spin_w_radps": 0.8})
    res = run(sc, seed=0)
    assert res.outcome == "goal_reached", res.reason
    assert res.log["min_clearance_m"].min() > 0.02
    assert set(res.log["tel/nav/mode"].tolist()) >= {"follow"}


def test_config_errors_are_one_line_at_load():
    sc = _scenario([], {})
    with pytest.raises(ScenarioError, match=r"navigator\.params\.planner: unknown planner 'se3'; did you mean 'se2'\?"):
        sc.with_navigator("planned", {"planner": "se3"})
    with pytest.raises(ScenarioError, match=r"params\.follower: unknown follower 'mpi'; did you mean 'mppi'\?"):
        sc.with_navigator("planned", {"follower": "mpi"})
    with pytest.raises(ScenarioError, match=r"follower_params\.batch: unknown key; did you mean 'batch_size'\?"):
        sc.with_navigator("planned", {"follower": "mppi", "follower_params": {"batch": 10}})
    with pytest.raises(ScenarioError, match=r"planner_params\.angle_bin: unknown key"):
        sc.with_navigator("planned", {"planner": "se2", "planner_params": {"angle_bin": 8}})
    with pytest.raises(ScenarioError, match=r"planner_params: is used only with planner 'se2'"):
        sc.with_navigator("planned", {"planner": "costmap", "planner_params": {"angle_bins": 8}})
    for msg in ("x",):
        try:
            sc.with_navigator("planned", {"planner": "se3"})
        except ScenarioError as e:
            assert "\n" not in str(e), msg
    with pytest.raises(ConfigError):
        PlannedConfig(planner="astar")


GAP = [{"type": "rect", "center": [2.0, -0.855], "size": [0.1, 1.29]},
       {"type": "rect", "center": [2.0, 0.855], "size": [0.1, 1.29]}]  # a 0.42 m gap at y = 0
LONG_ROBOT = {"preset": "qbot2", "footprint_m": [[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]]}


def test_margins_are_costs_in_the_costmap_planner():
    """The 0.6 x 0.3 m robot's circumscribed disc (0.67 m) cannot pass the 0.42 m gap: the
    thesis' grid planner declares the goal unreachable; the cost-aware planner, which blocks only
    the inscribed radius, plans through it and the robot (oriented along the path) gets there."""
    base = {"mapping_sensor": "laser", "spin_w_radps": 0.8}
    grid = run(_scenario(GAP, base, robot=LONG_ROBOT, goal=(3.6, 0.3)), seed=0)
    assert grid.outcome == "unreachable"
    cost = run(_scenario(GAP, {**base, "planner": "costmap"}, robot=LONG_ROBOT, goal=(3.6, 0.3)), seed=0)
    assert cost.outcome == "goal_reached", cost.reason


def test_se2_planner_plans_the_oriented_footprint_through_the_gap():
    from ftnav.sim.loop import Simulator

    sc = _scenario(GAP, {"mapping_sensor": "laser", "planner": "se2"}, robot=LONG_ROBOT, goal=(3.6, 0.3))
    sim = Simulator(sc)
    obs = sim.reset(seed=0)
    nav = PlannedNavigator(PlannedConfig(mapping_sensor="laser", planner="se2", spin=False))
    nav.reset(sim.context(), np.random.default_rng(0))
    for _ in range(3):
        nav._map(np.zeros(3), obs)
    wp = nav._plan_nav2(np.zeros(3), np.array([3.6, 0.3]), strict=False)
    poses = nav.path_poses_
    assert poses is not None and not nav.plan_fallback_
    assert np.allclose(wp[-1], [3.6, 0.3])
    # it crosses the wall inside the gap, oriented across it (|theta| small there)
    k = int(np.argmin(np.abs(poses[:, 0] - 2.0)))
    assert abs(poses[k, 1]) < 0.06 and abs(np.cos(poses[k, 2])) > 0.95
    # every pose of it is free for the exact footprint on the navigator's own cost map
    from ftnav.planning.footprint_check import trajectory_first_collision

    cm = nav.nav2_costmap()
    known = np.where(cm.data == 255, 0, cm.data).astype(np.uint8)  # planned with unknown = free
    assert trajectory_first_collision(known, cm.origin_xy_m[0], cm.origin_xy_m[1],
                                      cm.resolution_m, nav._poly, poses) < 0
