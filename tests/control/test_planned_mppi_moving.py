"""planned + mppi with a moving obstacle (issue #16): the planner leaves tracked moving obstacles
to the follower, margins are costs (a 0.45 m gap is not 'unreachable' for the paper robot)."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.control.planned import PlannedConfig, PlannedNavigator
from ftnav.scenario import scenario_from_dict
from ftnav.sim.loop import Simulator


def _nav(params: dict, goal=(3.0, 0.0)) -> PlannedNavigator:
    """A planned navigator reset in an empty 4 x 3 m world (paper robot, r = 0.175 m), its map
    then set by hand: every cell free."""
    sc = scenario_from_dict({
        "name": "plmppi_test", "robot": {"preset": "paper"},
        "sensors": {"laser": {"fov_deg": 200, "n_beams": 100, "range_max_m": 4.0, "noise_std_m": 0.0,
                              "n_sectors": 0}},
        "world": {"bounds": [-1.0, 4.0, -1.5, 1.5], "walls_around": True, "obstacles": []},
        "start": {"x_m": 0.0, "y_m": 0.0}, "goal": {"x_m": goal[0], "y_m": goal[1]},
        "goal_tolerance_m": 0.15, "time_limit_s": 10, "control_dt_s": 0.1, "physics_dt_s": 0.01,
        "v_max_mps": 0.2, "navigator": {"name": "planned", "params": {}}}, "plmppi_test")
    sim = Simulator(sc)
    sim.reset(seed=0)
    nav = PlannedNavigator(PlannedConfig(follower="mppi", follower_params={"batch_size": 50}, spin=False,
                                         mapping_sensor="laser", **params))
    nav.reset(sim.context(), np.random.default_rng(0))
    nav.mapper_.logodds_[:] = -5.0
    nav._map_version += 1
    return nav


def _occupy(nav: PlannedNavigator, cx: float, cy: float, r: float) -> None:
    m = nav.mapper_
    h, w = m.shape
    res = m.resolution_m
    x = m.origin_xy_m[0] + (np.arange(w) + 0.5) * res
    y = m.origin_xy_m[1] + (np.arange(h) + 0.5) * res
    m.logodds_[(y[:, None] - cy) ** 2 + (x[None, :] - cx) ** 2 <= r * r] = 5.0
    nav._map_version += 1


def _occupy_rect(nav: PlannedNavigator, x0: float, x1: float, y0: float, y1: float) -> None:
    m = nav.mapper_
    h, w = m.shape
    res = m.resolution_m
    x = m.origin_xy_m[0] + (np.arange(w) + 0.5) * res
    y = m.origin_xy_m[1] + (np.arange(h) + 0.5) * res
    m.logodds_[((y[:, None] >= y0) & (y[:, None] <= y1)) & ((x[None, :] >= x0) & (x[None, :] <= x1))] = 5.0
    nav._map_version += 1


@pytest.mark.parametrize("planner", ["grid", "costmap"])
def test_a_tracked_moving_obstacle_does_not_bend_the_route(planner):
    """The moving obstacle's cells (a 0.15 m disc on the start-goal line, tracked by the follower)
    bend the planned route round it by default; with ``moving_obstacles_out_of_plan`` the route
    stays straight (the follower avoids it), while a static obstacle elsewhere still counts."""
    ys = {}
    for on in (False, True):
        nav = _nav({"planner": planner, "moving_obstacles_out_of_plan": on})
        _occupy(nav, 1.5, 0.0, 0.15)
        _occupy(nav, 2.4, 0.6, 0.2)  # static, off the line: never removed
        nav.follower_.moving_discs = lambda: np.array([[1.5, 0.0, 0.15]])
        assert nav._plan(0.0, np.zeros(3), "plan")
        p = np.vstack([[0.0, 0.0], nav.path_])
        dense = np.concatenate([np.linspace(a, b, 20) for a, b in zip(p[:-1], p[1:], strict=True)])
        ys[on] = float(np.abs(dense[:, 1]).max())
        # the occupied cells stay in the map (and in the follower's cost map)
        assert nav.mapper_.logodds_.max() == 5.0
        assert int(nav.nav2_costmap().data.max()) >= 253
    assert ys[False] > 0.3  # round the disc: its radius plus the robot's
    assert ys[True] < 0.05


def test_without_a_track_the_mask_is_empty():
    nav = _nav({"planner": "costmap", "moving_obstacles_out_of_plan": True})
    nav.follower_.moving_discs = lambda: np.zeros((0, 3))
    assert nav._moving_mask() is None
    off = _nav({"planner": "costmap"})
    off.follower_.moving_discs = lambda: np.array([[1.5, 0.0, 0.15]])
    assert off._moving_mask() is None


def test_a_045_m_gap_is_not_unreachable_with_the_costmap_planner():
    """A wall across the way with a 0.45 m gap: the paper robot (0.35 m wide) fits. The thesis'
    grid planner inflates by radius + buffer (0.275 m) and finds no path; the costmap planner
    (margins as costs, only the inscribed disc blocks) plans through the gap."""
    out = {}
    for planner in ("grid", "costmap"):
        nav = _nav({"planner": planner, "unknown_fallback": False})
        _occupy_rect(nav, 1.45, 1.55, -50.0, -0.225)  # across the whole map
        _occupy_rect(nav, 1.45, 1.55, 0.225, 50.0)
        out[planner] = nav._plan(0.0, np.zeros(3), "plan")
        if out[planner]:
            p = np.vstack([[0.0, 0.0], nav.path_])
            dense = np.concatenate([np.linspace(a, b, 50) for a, b in zip(p[:-1], p[1:], strict=True)])
            at = dense[np.abs(dense[:, 0] - 1.5) < 0.03]
            assert len(at) and np.all(np.abs(at[:, 1]) < 0.225 - 0.175 + 0.03)
    assert out == {"grid": False, "costmap": True}


def _route_offset(nav: PlannedNavigator) -> float:
    assert nav._plan(0.0, np.zeros(3), "plan")
    p = np.vstack([[0.0, 0.0], nav.path_])
    dense = np.concatenate([np.linspace(a, b, 20) for a, b in zip(p[:-1], p[1:], strict=True)])
    return float(np.abs(dense[:, 1]).max())


def test_seen_free_only_keeps_a_standing_obstacle_under_a_track_in_the_plan():
    """A track sitting on a standing obstacle (a disc on the start-goal line the tracker never
    saw free): with ``moving_plan_seen_free_only`` its cells stay in the plan (the route goes
    round) and the blocked-path check still sees them; where the tracker saw the cells free
    (something moved in), they are freed as without the option."""
    for seen, bends in ((False, True), (True, False)):
        nav = _nav({"planner": "costmap", "moving_obstacles_out_of_plan": True,
                    "moving_obstacles_to_follower": True, "moving_plan_seen_free_only": True})
        _occupy(nav, 1.5, 0.0, 0.15)
        nav.follower_.moving_discs = lambda: np.array([[1.5, 0.0, 0.15]])
        nav.follower_.seen_free = lambda xy, seen=seen: np.full(len(xy), seen)
        assert (_route_offset(nav) > 0.3) == bends
        # the straight path through the disc: blocked unless the disc's cells were seen free
        nav.path_ = np.array([[1.0, 0.0], [3.0, 0.0]])
        nav.path_optimistic_ = True
        nav.follower_.set_plan(nav.path_)
        assert nav._blocked(np.zeros(3)) == (not seen)


def test_the_follower_reports_cells_its_tracker_saw_free():
    nav = _nav({"planner": "costmap"})
    f = nav.follower_
    tr = f.tracker_
    assert tr is not None
    assert not f.seen_free(np.array([[0.5, 0.5]])).any()  # no scan yet
    tr.mem_origin_ = (-2.0, -2.0)
    res = tr.mem_res_
    ix, iy = 20, 25
    tr.n_free_[iy, ix] = tr.config.min_free_views
    tr.n_free_[iy, ix + 1] = tr.config.min_free_views - 1
    cx, cy = -2.0 + (ix + 0.5) * res, -2.0 + (iy + 0.5) * res  # cell centres
    xy = np.array([[cx, cy], [cx + res, cy], [-50.0, 0.0]])
    assert f.seen_free(xy).tolist() == [True, False, False]
