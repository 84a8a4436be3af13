"""The MPPI follower's yield rule (ftnav.control.mppi_follow_yield): leave a moving obstacle's
lane instead of standing in it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation
from ftnav.control.mppi import MPPIFollower, MPPIFollowerConfig
from ftnav.control.mppi_follow_yield import escape_point, sweep_time_s, yield_threat
from ftnav.robot.diffdrive import preset
from ftnav.world.grid import Grid

_f = st.floats(-3.0, 3.0, allow_nan=False)


def _sweep_reference(xy, reach, states, t_max=60.0, dt=1e-3):
    """Brute force: the first sampled time the disc is within reach."""
    out = []
    ts = np.arange(0.0, t_max, dt)
    for (x, y, vx, vy), r in zip(states, reach, strict=True):
        d = np.hypot(x + vx * ts - xy[0], y + vy * ts - xy[1])
        hit = np.flatnonzero(d <= r)
        out.append(ts[hit[0]] if len(hit) else math.inf)
    return np.array(out)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(x=_f, y=_f, vx=st.floats(-0.5, 0.5), vy=st.floats(-0.5, 0.5), r=st.floats(0.1, 1.0))
def test_sweep_time_matches_a_sampled_reference(x, y, vx, vy, r):
    s = np.array([[x, y, vx, vy]])
    t = sweep_time_s(np.zeros(2), np.array([r]), s)[0]
    ref = _sweep_reference(np.zeros(2), [r], s)[0]
    if math.isinf(ref):
        assert math.isinf(t) or t > 59.0
    else:
        assert abs(t - ref) <= 2e-3


def test_escape_point_takes_the_free_side():
    state = np.array([2.0, 0.0, -0.5, 0.0])  # coming along the x axis towards the robot at y = +0.1
    assert escape_point(np.array([0.0, 0.1]), state, 0.5).round(3).tolist() == [0.0, 0.6]
    data = np.zeros((40, 40), np.uint8)
    cm = Grid(data, 0.05, (-1.0, -1.0))
    data[30:36, 18:22] = 254  # the robot's side (y = 0.6) is an obstacle
    assert escape_point(np.array([0.0, 0.1]), state, 0.5, cm).round(3).tolist() == [0.0, -0.4]
    data[10:16, 18:22] = 254  # both sides
    assert escape_point(np.array([0.0, 0.1]), state, 0.5, cm) is None
    assert escape_point(np.zeros(2), np.array([1.0, 0.0, 0.0, 0.0]), 0.5) is None  # not moving
    assert yield_threat(np.zeros(2), 0.2, 0.1, np.zeros((0, 4)), np.zeros(0)) == (math.inf, -1)


@dataclass
class _Track:
    state: np.ndarray
    radius_m: float


class _StubTracker:
    """One moving disc at constant velocity (a stand-in for the laser tracker)."""

    def __init__(self, state):
        self.state0 = np.asarray(state, float)
        self.t_s_ = None

    def update(self, t, pose, scan):
        self.t_s_ = t

    def _now(self):
        t = 0.0 if self.t_s_ is None else self.t_s_
        s = self.state0.copy()
        s[:2] += t * s[2:]
        return s

    def moving_tracks(self):
        return [_Track(self._now(), 0.15)]

    def predict(self, steps, dt):
        s = self._now()
        tk = (np.arange(steps) + 1.0) * dt
        out = np.zeros((steps, 1, 3))
        out[:, 0, 0] = s[0] + tk * s[2]
        out[:, 0, 1] = s[1] + tk * s[3]
        out[:, 0, 2] = 0.15
        return out


def _follower(tracker, heading_rad=0.0, **cfg):
    """The follower of the drives below: paper preset, no reverse, 300 samples, an empty cost map,
    its plan along +x from the origin, starting at rest facing ``heading_rad``, ``tracker`` as its
    tracker; ``cfg`` are further :class:`MPPIFollowerConfig` fields."""
    ctx = NavContext(preset("paper"), None, None, 0.1, np.array([[3.0, 0.0]]), 0.2,
                     np.array([0.0, 0.0, heading_rad]), 0.2)
    f = MPPIFollower(MPPIFollowerConfig(batch_size=300, vx_min_mps=0.0, **cfg))
    cm = Grid(np.zeros((100, 120), np.uint8), 0.05, (-2.0, -2.5))
    f.bind_costmap(lambda: cm, 0.55, 10.0)
    f.reset(ctx, np.random.default_rng(0))
    f.tracker_ = tracker
    f.set_plan([[0.0, 0.0], [3.0, 0.0]])
    f.last_cmd_ = (0.0, 0.0)
    return f


def _roll(f, heading_rad, n):
    """``n`` control steps of 0.1 s from the origin facing ``heading_rad``, each command applied
    exactly (unicycle). Returns the poses ``(n, 3)``, the yield flags and the first yield point."""
    pose = np.array([0.0, 0.0, heading_rad])
    poses, yields, first = [], [], None
    for k in range(n):
        obs = Observation(0.1 * k, pose.copy(), pose.copy(), np.zeros(2), float(pose[2]))
        f.tracker_.update(0.1 * k, pose, None)
        cmd = f.step(obs)
        yields.append(bool(f.telemetry.get("yield")))
        if first is None and f.yield_xy_ is not None:
            first = f.yield_xy_.copy()
        pose = pose + 0.1 * np.array([cmd.v_mps * math.cos(pose[2]), cmd.v_mps * math.sin(pose[2]), cmd.w_radps])
        poses.append(pose.copy())
    return np.array(poses), yields, first


def _drive(yield_time_s, n=25):
    """The robot (paper preset, 0.2 m/s) stands at the origin with its plan along +x; a disc
    comes down the y axis towards it at 0.15 m/s from 0.9 m away. Returns the poses and yields."""
    f = _follower(_StubTracker([0.0, 0.9, 0.0, -0.15]), yield_time_s=yield_time_s)
    poses, yields, _ = _roll(f, 0.0, n)
    return poses, yields, f


def test_the_follower_yields_only_when_on():
    poses, yields, f = _drive(3.0)
    assert yields[0] and f.n_yields_ == 1
    # the escape point is beside the disc's line (x = 0), on the robot's side: it drives off the line
    assert f.yield_xy_ is None or abs(f.yield_xy_[0]) >= 0.59
    assert abs(poses[-1, 0]) > 0.1
    # the plan is the planner's again after each yielding step
    assert f.controller_.plan_[-1].tolist() == [3.0, 0.0]
    _, yields_off, off = _drive(0.0, n=5)
    assert not any(yields_off) and off.n_yields_ == 0


def test_escape_point_with_heading_takes_the_side_the_robot_faces():
    """A robot 0.05 m beside a lane along x (disc coming at -0.15 m/s): its own side is -y. Facing
    +y (it cannot back up), turning round costs pi / turn rate, more than the 0.1 m extra to the
    far edge of the lane: the heading-aware choice is +y; facing -y it stays -y; no heading:
    the robot's side whatever it faces."""
    state = np.array([1.0, 0.05, -0.15, 0.0])
    r = np.zeros(2)
    assert escape_point(r, state, 0.6).round(3).tolist() == [0.0, -0.6]
    kw = {"reach_m": 0.475, "speed_mps": 0.2, "turn_rate_radps": 1.9}
    assert escape_point(r, state, 0.6, heading_rad=math.pi / 2, **kw).round(3).tolist() == [0.0, 0.6]
    assert escape_point(r, state, 0.6, heading_rad=-math.pi / 2, **kw).round(3).tolist() == [0.0, -0.6]
    # far off the line on its own side, the robot's side wins even when it faces the other way
    assert escape_point(np.array([0.0, -0.4]), state, 0.6, heading_rad=math.pi / 2,
                        **kw).round(3).tolist() == [0.0, -1.0]
    # the side it faces is not free: the other one
    data = np.zeros((40, 40), np.uint8)
    cm = Grid(data, 0.05, (-1.0, -1.0))
    data[30:34, 18:22] = 254  # around (0, 0.6)
    assert escape_point(r, state, 0.6, cm, heading_rad=math.pi / 2, **kw).round(3).tolist() == [0.0, -0.6]


def _drive_lane(heading_aware: bool, n=32):
    """The robot (paper preset, no reverse) stands at the origin facing +y, 0.05 m beside the
    line of a disc that comes along x from 0.8 m at 0.15 m/s (a threat at once); plan along +x."""
    f = _follower(_StubTracker([0.8, 0.05, -0.15, 0.0]), math.pi / 2, yield_time_s=3.0,
                  yield_heading_aware=heading_aware)
    poses, _, first = _roll(f, math.pi / 2, n)
    return poses[-1], first


def test_the_heading_aware_yield_drives_out_ahead_instead_of_turning_round():
    """Off (the default): the escape point is behind the robot (its own side, -y), so it turns
    in the lane and is still in it after 3.2 s. On: the point ahead (+y), and by then the robot
    has left the lane that way (more than robot + disc radius from the line)."""
    pose_off, first_off = _drive_lane(False)
    assert first_off is not None and first_off[1] < -0.5
    assert abs(pose_off[1] - 0.05) < 0.175 + 0.15
    pose_on, first_on = _drive_lane(True)
    assert first_on is not None and first_on[1] > 0.5
    assert pose_on[1] - 0.05 > 0.175 + 0.15


class _VanishingTracker(_StubTracker):
    """The stub's disc, lost after ``lost_s`` (the track gone while the robot turns away)."""

    def __init__(self, state, lost_s):
        super().__init__(state)
        self.lost_s = lost_s

    def moving_tracks(self):
        return [] if (self.t_s_ or 0.0) > self.lost_s else super().moving_tracks()

    def predict(self, steps, dt):
        return np.zeros((steps, 0, 3)) if (self.t_s_ or 0.0) > self.lost_s else super().predict(steps, dt)


def _yield_after_loss(until_reached: bool, n=30):
    """As :func:`_drive_lane` (robot facing +y, escape point behind it at y = -0.6), the track
    lost after 0.3 s, ``yield_hold_s`` 1 s. Returns the yield flags per step."""
    f = _follower(_VanishingTracker([0.8, 0.05, -0.15, 0.0], 0.3), math.pi / 2, yield_time_s=3.0,
                  yield_hold_s=1.0, yield_until_reached=until_reached, yield_max_s=2.5)
    return _roll(f, math.pi / 2, n)[1]


def test_yield_until_reached_keeps_going_after_the_track_is_lost():
    """Off: the yield ends 1 s (``yield_hold_s``) after the last threat (t = 0.3 s), far from the
    escape point. On: it goes on (the point is 0.6 m away, behind the robot), and ends at the
    latest ``yield_max_s`` (2.5 s) after it began."""
    off = _yield_after_loss(False)
    assert all(off[:12]) and not any(off[12:])
    on = _yield_after_loss(True)
    assert all(on[:25]) and not any(on[25:])
