"""The loop's collision test and clearance with a polygon footprint: exact at every physics
sub-step, against walls, moving obstacles and rasters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftnav.control.base import Command
from ftnav.scenario import scenario_from_dict
from ftnav.sim.factory import make_navigator
from ftnav.sim.loop import Simulator, run

QUIET = {
    "actuator": {"tau_s": 0.0, "noise_std_mps": 0.0},
    "sensors": {"laser": None, "encoders": {"slip_std": 0.0}, "heading": {"noise_std_deg": 0.0}},
}


def _rect(length_m: float, width_m: float) -> list[list[float]]:
    hx, hy = length_m / 2, width_m / 2
    return [[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]]


def _passage(robot: dict) -> dict:
    """Two walls 0.4 m apart along x from 0 to 2 m; the robot drives straight through."""
    return {
        "name": "passage",
        "robot": {"preset": "paper", **robot},
        **QUIET,
        "world": {"bounds": [-1.5, 3.5, -1, 1], "obstacles": [
            {"type": "wall", "start": [0.0, 0.2], "end": [2.0, 0.2]},
            {"type": "wall", "start": [0.0, -0.2], "end": [2.0, -0.2]},
        ]},
        "start": {"x_m": -1.0, "y_m": 0.0, "theta_deg": 0.0},
        "goal": {"x_m": 3.0, "y_m": 0.0},
        "time_limit_s": 60, "v_max_mps": 0.3,
        "navigator": {"name": "goto"},
    }


def test_lengthwise_footprint_passes_and_wider_ones_collide() -> None:
    long = run(scenario_from_dict(_passage({"footprint_m": _rect(0.6, 0.3)})), seed=0)
    assert long.outcome == "goal_reached"
    # 0.05 m to each wall, exactly (the circumscribed disc, r = 0.335 m, would not fit)
    assert float(np.nanmin(long.log["min_clearance_m"])) == pytest.approx(0.05, abs=1e-9)
    wide = run(scenario_from_dict(_passage({"footprint_m": _rect(0.3, 0.45)})), seed=0)
    assert wide.outcome == "collision"
    x_hit = float(wide.log["pose_true"][-1, 0])
    assert -0.2 <= x_hit <= 0.0  # the front (0.15 m ahead) reached the walls' ends at x = 0
    disc = run(scenario_from_dict(_passage({"radius_m": math.hypot(0.3, 0.15)})), seed=0)
    assert disc.outcome == "collision"


def _crossing(footprint: dict) -> Simulator:
    sc = scenario_from_dict({
        "name": "crossing", "robot": {"preset": "paper", **footprint}, **QUIET,
        "dynamic_obstacles": [{"shape": {"type": "circle", "center": [1.0, 0.0], "radius": 0.1},
                               "path": [[1.0, 0.0], [-1.0, 0.0]], "speed_mps": 0.5}],
        "start": {"x_m": 0.0, "y_m": 0.0}, "goal": {"x_m": 0.0, "y_m": 2.0}, "time_limit_s": 10,
    })
    sim = Simulator(sc)
    sim.reset(seed=0)
    return sim


def _time_of_collision(sim: Simulator) -> float:
    done = False
    while not done:
        _, done = sim.step(Command(0.0, 0.0))
    assert sim.outcome == "collision"
    return float(sim.reason.split("t=")[1].split(" ")[0])


def test_moving_obstacle_hits_the_polygon_at_the_right_sub_step() -> None:
    # the disc's edge (centre - 0.1) meets the front x = 0.3 when the centre is at 0.4: t = 1.2 s
    t_poly = _time_of_collision(_crossing({"footprint_m": _rect(0.6, 0.2)}))
    assert 1.2 <= t_poly <= 1.2 + 0.01 + 1e-9
    # its circumscribed disc (0.316 m) is hit earlier, when the centre is at 0.416 m
    t_disc = _time_of_collision(_crossing({"radius_m": math.hypot(0.3, 0.1)}))
    t_touch = (1.0 - (0.1 + math.hypot(0.3, 0.1))) / 0.5
    assert t_touch <= t_disc <= t_touch + 0.01 + 1e-9
    assert t_disc < t_poly


def test_rotated_footprint_misses_what_the_lengthwise_one_hits() -> None:
    # the same 0.6 x 0.2 body turned 90 degrees: the front is 0.1 m ahead, hit at centre 0.2 m
    sim = _crossing({"footprint_m": [[y, -x] for x, y in _rect(0.6, 0.2)]})
    t = _time_of_collision(sim)
    assert 1.6 <= t <= 1.6 + 0.01 + 1e-9


def test_raster_world_clearance_is_exact(tmp_path) -> None:
    # a MovingAI map: row 0 is the top; the '@' cells make a wall at y in [1, 2) m, x in [0, 5)
    (tmp_path / "m.map").write_text("type octile\nheight 4\nwidth 5\nmap\n.....\n.....\n@@@@@\n.....\n")
    sc = scenario_from_dict({
        "name": "raster", "robot": {"preset": "paper", "footprint_m": _rect(0.6, 0.2)}, **QUIET,
        "world": {"map": {"file": str(tmp_path / "m.map"), "resolution_m": 1.0}},
        "start": {"x_m": 2.5, "y_m": 0.5, "theta_deg": 0.0}, "goal": {"x_m": 2.5, "y_m": 3.5},
    })
    sim = Simulator(sc)
    sim.reset(seed=0)
    assert sim.last_clearance == pytest.approx(0.4, abs=1e-12)  # 1.0 - (0.5 + 0.1)
    sim.pose = np.array([2.5, 0.5, math.pi / 2])
    assert sim._clearance(sim.pose, 0.0) == pytest.approx(0.2, abs=1e-12)  # 1.0 - (0.5 + 0.3)
    sim.pose = np.array([2.5, 0.75, math.pi / 2])
    assert sim._clearance(sim.pose, 0.0) < 0


def test_goto_drives_the_jackal_polygon(tmp_path) -> None:
    nav = make_navigator("goto")
    sc = scenario_from_dict({**_passage({}), "robot": {"preset": "jackal"}})
    assert not sc.robot.footprint.is_circle
    res = run(sc, navigator=nav, seed=0)
    # 0.416 m wide at the wheels: it does not fit 0.4 m
    assert res.outcome == "collision"
    assert res.log.metadata["robot"]["footprint_m"] == sc.robot.footprint.points_m.tolist()
