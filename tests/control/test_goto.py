"""GotoNavigator: the thesis' proportional go-to-goal / waypoint controller on exact arcs."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation, check_navigator
from ftnav.control.goto import GotoConfig, GotoNavigator, p_control, saturate_wheels
from ftnav.errors import InputError
from ftnav.robot.diffdrive import integrate_arc, preset, twist_to_wheels

ROBOT = preset("qbot2")
DT = 0.1


def _ctx(waypoints, start=(0.0, 0.0, 0.0), tol=0.1, v_max=0.5):
    return NavContext(ROBOT, None, None, DT, np.atleast_2d(np.asarray(waypoints, float)), tol,
                      np.asarray(start, float), v_max)


def _obs(t, pose):
    return Observation(t, pose.copy(), pose.copy(), np.zeros(2), float(pose[2]))


def _drive(nav, ctx, n_steps=1500):
    """Tiny unicycle loop on exact arcs; returns poses (N+1, 3), commands and telemetry."""
    nav.reset(ctx, np.random.default_rng(0))
    pose = np.asarray(ctx.start_pose, float).copy()
    poses, cmds, tele = [pose.copy()], [], []
    for k in range(n_steps):
        cmd = nav.step(_obs(k * DT, pose))
        cmds.append(cmd)
        tele.append(dict(nav.telemetry))
        if cmd.mode == "goal":
            break
        pose = integrate_arc(pose, cmd.v_mps, cmd.w_radps, DT)
        poses.append(pose.copy())
    return np.array(poses), cmds, tele


@settings(max_examples=25, deadline=None)
@given(gx=st.floats(-4, 4), gy=st.floats(-4, 4), th0=st.floats(-np.pi, np.pi))
def test_converges_to_goal_and_stops_within_tolerance(gx, gy, th0):
    ctx = _ctx([[gx, gy]], start=(0.0, 0.0, th0))
    nav = GotoNavigator()
    poses, cmds, _ = _drive(nav, ctx)
    assert cmds[-1].mode == "goal", "did not reach the goal"
    assert cmds[-1].v_mps == 0.0 and cmds[-1].w_radps == 0.0
    # stops within its own tolerance (half the scenario's by default)
    assert np.hypot(*(poses[-1, :2] - [gx, gy])) <= 0.5 * ctx.goal_tolerance_m + 1e-9


@settings(max_examples=25, deadline=None)
@given(gx=st.floats(-5, 5), gy=st.floats(-5, 5), th0=st.floats(-np.pi, np.pi),
       v_max=st.floats(0.05, 2.0), w_max=st.floats(0.2, 8.0))
def test_saturation_respected(gx, gy, th0, v_max, w_max):
    cfg = GotoConfig(k_rho=2.0, k_alpha=5.0, v_max_mps=v_max, w_max_radps=w_max)
    ctx = _ctx([[gx, gy]], start=(0.0, 0.0, th0), v_max=1.0)
    _, cmds, _ = _drive(GotoNavigator(cfg), ctx, n_steps=200)
    v_lim = min(v_max, 1.0, ROBOT.v_wheel_max_mps)
    w_lim = min(w_max, ROBOT.w_max_radps)
    for c in cmds:
        assert abs(c.v_mps) <= v_lim + 1e-12
        assert abs(c.w_radps) <= w_lim + 1e-12
        vl, vr = twist_to_wheels(c.v_mps, c.w_radps, ROBOT.wheel_base_m)
        assert max(abs(vl), abs(vr)) <= ROBOT.v_wheel_max_mps + 1e-9


def test_waypoints_followed_in_order():
    wps = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 2.0]])
    cfg = GotoConfig(waypoint_tolerance_m=0.1)
    poses, cmds, tele = _drive(GotoNavigator(cfg), _ctx(wps))
    assert cmds[-1].mode == "goal"
    idx = [t["target_index"] for t in tele]
    assert np.all(np.diff(idx) >= 0), "target index went backwards"
    assert idx[0] == 0 and idx[-1] == len(wps) - 1
    # each waypoint was approached within tolerance, and in order
    first_visit = [int(np.argmax(np.hypot(*(poses[:, :2] - w).T) < 0.1 + 0.05)) for w in wps[:-1]]
    for k, w in enumerate(wps[:-1]):
        assert np.hypot(*(poses[:, :2] - w).T).min() < 0.1 + 0.05, f"waypoint {k} missed"
    assert first_visit == sorted(first_visit)


def test_thesis_proportional_law_unsaturated():
    cfg = GotoConfig(k_rho=0.4, k_alpha=1.2, rotate_threshold_rad=np.pi / 2)
    # target at distance 0.5, bearing 0.3 rad: v = k_rho * rho, w = k_alpha * alpha
    tgt = 0.5 * np.array([np.cos(0.3), np.sin(0.3)])
    v, w, rho, alpha = p_control([0, 0, 0], tgt, 0.5, cfg, 10.0, 10.0)
    assert rho == pytest.approx(0.5) and alpha == pytest.approx(0.3)
    assert v == pytest.approx(0.4 * 0.5) and w == pytest.approx(1.2 * 0.3)


def test_rotates_in_place_when_heading_error_is_large():
    nav = GotoNavigator()
    nav.reset(_ctx([[-2.0, 0.1]]), np.random.default_rng(0))
    cmd = nav.step(_obs(0.0, np.zeros(3)))
    assert cmd.v_mps == 0.0 and cmd.w_radps > 0 and cmd.mode == "rotate"
    assert nav.telemetry["heading_error_rad"] > np.pi / 2


def test_saturate_wheels_keeps_turn_rate_priority():
    v, w = saturate_wheels(0.7, 3.0, 0.235, 0.7)
    vl, vr = twist_to_wheels(v, w, 0.235)
    assert w == 3.0 and max(abs(vl), abs(vr)) == pytest.approx(0.7)


def test_set_waypoints_replaces_path_and_validates():
    nav = GotoNavigator()
    nav.reset(_ctx([[3.0, 0.0]]), np.random.default_rng(0))
    nav.step(_obs(0.0, np.zeros(3)))
    nav.set_waypoints([[0.0, 1.0], [0.0, 2.0]])
    cmd = nav.step(_obs(0.1, np.zeros(3)))
    assert nav.telemetry["target_index"] == 0
    assert cmd.w_radps > 0  # now turning left towards (0, 1)
    with pytest.raises(InputError, match="waypoints_xy_m"):
        nav.set_waypoints([[0.0, np.nan]])
    with pytest.raises(InputError, match="shape"):
        nav.set_waypoints(np.zeros((3, 3)))


def test_bad_pose_gives_stop_not_error():
    nav = GotoNavigator()
    nav.reset(_ctx([[1.0, 0.0]]), np.random.default_rng(0))
    cmd = nav.step(_obs(0.0, np.array([np.nan, 0.0, 0.0])))
    assert (cmd.v_mps, cmd.w_radps, cmd.mode) == (0.0, 0.0, "bad_pose")


def test_bad_config_raises():
    with pytest.raises(ValueError, match="k_rho"):
        GotoConfig(k_rho=-1.0)
    with pytest.raises(ValueError, match="rotate_threshold_rad"):
        GotoConfig(rotate_threshold_rad=4.0)


def test_contract():
    ctx = _ctx([[1.0, 0.5], [2.0, 0.0]])
    poses = integrate_arc(np.zeros((20, 3)), np.linspace(0, 1.5, 20), 0.3, 1.0)
    check_navigator(GotoNavigator(), ctx, [_obs(0.1 * k, p) for k, p in enumerate(poses)])
