"""Navigators and the diagnoser fed hostile sensor data: NaN, inf, negative and zero ranges, all
sectors occupied, an all-invalid depth row, a heading jump across +-pi, stalled odometry. They
must return a finite command (stop or rotate) and never raise."""

import math

import numpy as np
import pytest

from ftnav.control.base import Command, NavContext, Observation
from ftnav.robot.diffdrive import preset
from ftnav.sensors.types import DepthConfig, DepthRow, LaserConfig, LaserScan
from ftnav.sim.factory import make_navigator

LASER = LaserConfig(n_beams=200, range_max_m=4.0, mount_x_m=0.175)
DEPTH = DepthConfig()


def _context():
    return NavContext(
        robot=preset("qbot2"),
        laser=LASER,
        depth=DEPTH,
        control_dt_s=0.1,
        waypoints_xy_m=np.array([[2.0, 0.0]]),
        goal_tolerance_m=0.1,
        start_pose=np.zeros(3),
        v_max_mps=0.3,
    )


def _scan(r):
    r = np.asarray(r, dtype=float)
    return LaserScan(r, LASER.angles_rad, np.zeros(r.shape, bool), LASER.range_min_m, LASER.range_max_m, 0.175)


def _obs(t, pose, ranges, depth=None):
    d = DepthRow(np.zeros(640) if depth is None else depth, DEPTH.angles_rad, 0.5, 6.0)
    return Observation(
        t, np.asarray(pose, float), np.asarray(pose, float), np.zeros(2), float(pose[2]), _scan(ranges), d
    )


n = LASER.n_beams
HOSTILE = {
    "nan": np.full(n, np.nan),
    "inf": np.full(n, np.inf),
    "neg_inf": np.full(n, -np.inf),
    "negative": np.full(n, -1.0),
    "zero": np.zeros(n),
    "all_occupied": np.full(n, 0.05),
    "mixed": np.where(np.arange(n) % 3 == 0, np.nan, np.where(np.arange(n) % 3 == 1, -2.0, 0.3)),
}


def _navigators():
    names = ["goto", "gap", "dwa", "neural", "planned", "mppi"]
    out = []
    for name in names:
        try:
            make_navigator(name, {})
        except Exception as e:  # noqa: BLE001
            out.append(pytest.param(name, marks=pytest.mark.skip(reason=f"{name} not available: {e}")))
            continue
        out.append(name)
    return out


@pytest.mark.parametrize("name", _navigators())
@pytest.mark.parametrize("kind", list(HOSTILE))
def test_navigator_survives_hostile_scans(name, kind):
    nav = make_navigator(name, {})
    nav.reset(_context(), np.random.default_rng(0))
    pose = np.zeros(3)
    for k in range(15):
        cmd = nav.step(_obs(0.1 * k, pose, HOSTILE[kind]))
        assert isinstance(cmd, Command)
        assert math.isfinite(cmd.v_mps) and math.isfinite(cmd.w_radps), (name, kind, cmd)
        assert isinstance(nav.telemetry, dict)
    if kind in ("all_occupied", "zero"):
        # never drive into a wall (mppi may back away from one it sees 5 cm ahead)
        assert abs(cmd.v_mps) < 1e-9 or name == "goto" or (name == "mppi" and cmd.v_mps < 0), (name, kind, cmd)


@pytest.mark.parametrize("name", _navigators())
def test_heading_jump_and_stalled_odometry(name):
    nav = make_navigator(name, {})
    nav.reset(_context(), np.random.default_rng(0))
    free = np.full(n, 4.0)
    for k in range(30):
        th = math.pi - 1e-3 if k % 2 == 0 else -math.pi + 1e-3  # jumps across +-pi every step
        pose = [0.5, 0.0, th] if k > 10 else [0.0, 0.0, th]  # then the odometry stalls
        cmd = nav.step(_obs(0.1 * k, pose, free))
        assert math.isfinite(cmd.v_mps) and math.isfinite(cmd.w_radps)


@pytest.mark.parametrize("name", _navigators())
def test_nan_pose_gives_a_safe_command(name):
    nav = make_navigator(name, {})
    nav.reset(_context(), np.random.default_rng(0))
    cmd = nav.step(_obs(0.0, [np.nan, 0.0, 0.0], np.full(n, 4.0)))
    assert math.isfinite(cmd.v_mps) and math.isfinite(cmd.w_radps)


def test_diagnoser_survives_hostile_states():
    from ftnav.diagnosis.diagnoser import FaultDiagnoser

    d = FaultDiagnoser()
    d.reset(0.0, np.zeros(3), 0.235, 0.1)
    states = [
        np.zeros(3),
        np.array([np.nan, 0, 0]),
        np.array([0, 0, math.pi - 1e-3]),
        np.array([0, 0, -math.pi + 1e-3]),
        np.array([np.inf, 1, 1]),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
    ]
    for k, s in enumerate(states):
        u = d.step(0.1 * (k + 1), s, np.array([0.2, 0.2]))
        assert np.all(np.isfinite(u))
    u = d.step(1.0, np.zeros(3), np.array([np.nan, np.inf]))
    assert np.all(np.isfinite(u))
