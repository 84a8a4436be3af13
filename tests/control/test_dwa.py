"""DWANavigator and its exact arc-contact kernel, on a tiny synthetic loop with circle obstacles."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation, check_navigator
from ftnav.control.dwa import (
    DWAConfig,
    DWANavigator,
    arc_contact_distance,
    arc_contact_distance_ref,
    scan_to_points,
)
from ftnav.robot.diffdrive import integrate_arc, preset
from ftnav.sensors.types import LaserConfig, LaserScan

ROBOT = preset("qbot2")
DT = 0.1
LASER = LaserConfig(fov_rad=2 * np.pi, n_beams=360, range_max_m=4.0, mount_x_m=0.05)


def ray_circle_ranges(pose, lc, circles):
    """Analytic ranges (n_beams,) from the sensor origin to circles [(cx, cy, r)], + no_return."""
    th = pose[2]
    ox, oy = pose[0] + lc.mount_x_m * np.cos(th), pose[1] + lc.mount_x_m * np.sin(th)
    a = lc.angles_rad
    dx, dy = np.cos(th + a), np.sin(th + a)
    out = np.full(a.shape, np.inf)
    for cx, cy, r in circles:
        fx, fy = ox - cx, oy - cy
        b = fx * dx + fy * dy
        disc = b * b - (fx * fx + fy * fy - r * r)
        sq = np.sqrt(np.maximum(disc, 0.0))
        t1, t2 = -b - sq, -b + sq
        t = np.where(t1 >= 0, t1, np.where(t2 >= 0, t2, np.inf))
        out = np.minimum(out, np.where(disc >= 0, t, np.inf))
    nr = out > lc.range_max_m
    return np.where(nr, lc.range_max_m, out), nr


def _scan(pose, circles, lc=LASER):
    r, nr = ray_circle_ranges(pose, lc, circles)
    return LaserScan(r, lc.angles_rad, nr, lc.range_min_m, lc.range_max_m, lc.mount_x_m)


def _ctx(goal, lc=LASER, tol=0.2):
    return NavContext(ROBOT, lc, None, DT, np.atleast_2d(np.asarray(goal, float)), tol,
                      np.zeros(3), 0.5)


def _obs(t, pose, scan):
    return Observation(t, pose.copy(), pose.copy(), np.zeros(2), float(pose[2]), scan)


def _clearance(pose, circles):
    if not circles:
        return np.inf
    return min(np.hypot(pose[0] - cx, pose[1] - cy) - r for cx, cy, r in circles) - ROBOT.radius_m


# ------------------------------------------------------------------ kernel


finite = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(v=st.lists(st.floats(-0.7, 0.7), min_size=1, max_size=12),
       seed=st.integers(0, 10_000), n=st.integers(0, 40), with_zero=st.booleans())
def test_kernel_matches_numpy_reference(v, seed, n, with_zero):
    rng = np.random.default_rng(seed)
    v = np.array(v)
    w = rng.uniform(-4, 4, v.size)
    if with_zero:
        w[::2] = 0.0
    pts = rng.uniform(-2, 2, (n, 2))
    a = arc_contact_distance(v, w, pts, 0.2, 3.0, 0.18)
    b = arc_contact_distance_ref(v, w, pts, 0.2, 3.0, 0.18)
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    cap = rng.uniform(0.05, 3.0, v.size)  # per-sample caps (the navigator's early stop)
    np.testing.assert_allclose(arc_contact_distance(v, w, pts, 0.2, cap, 0.18),
                               np.minimum(b, cap), rtol=1e-9, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(v=st.floats(-0.7, 0.7).filter(lambda x: abs(x) > 1e-3), w=st.floats(-3, 3),
       px=finite, py=finite)
def test_kernel_against_brute_force_arc(v, w, px, py):
    """Before the returned arc length the disc never covers the point; at it, it touches."""
    R, cap = 0.25, 3.0
    if px * px + py * py <= R * R:
        return  # start overlaps: covered by the directional rule, tested below
    s = float(arc_contact_distance([v], [w], [[px, py]], R, cap)[0])
    ss = np.linspace(0.0, s, 400)
    poses = integrate_arc(np.zeros((ss.size, 3)), np.sign(v) * ss, w / abs(v) * ss, 1.0)
    d = np.hypot(poses[:, 0] - px, poses[:, 1] - py)
    assert d[:-1].min() >= R - 1e-6
    if s < cap:
        assert d[-1] == pytest.approx(R, abs=1e-6)


def test_kernel_directional_rule_for_overlapping_points():
    pts = [[0.1, 0.0]]  # inside the disc, ahead
    s = arc_contact_distance([0.3, -0.3, 0.0], [0.0, 0.0, 1.0], pts, 0.2, 2.0)
    assert s.tolist() == [0.0, 2.0, 2.0]  # forward blocked; reversing and turning free


def test_scan_to_points_applies_mount_offset_and_validity():
    s = LaserScan(np.array([1.0, -1.0, np.inf, 0.0, 2.0]),
                  np.array([0.0, 0.1, 0.2, 0.3, np.pi / 2]), np.zeros(5, bool), 0.02, 4.0,
                  mount_x_m=0.1)
    pts, n_valid = scan_to_points(s)
    assert n_valid == 2
    np.testing.assert_allclose(pts, [[1.1, 0.0], [0.1, 2.0]], atol=1e-12)


# ------------------------------------------------------------------ closed loop


def _run(nav, circles, goal, lc=LASER, n=600):
    ctx = _ctx(goal, lc)
    nav.reset(ctx, np.random.default_rng(0))
    pose = np.zeros(3)
    out = {"min_clearance": np.inf, "modes": [], "reached": False, "cmds": [], "scans": []}
    for k in range(n):
        scan = _scan(pose, circles, lc)
        cmd = nav.step(_obs(k * DT, pose, scan))
        out["modes"].append(cmd.mode)
        out["cmds"].append((pose.copy(), cmd, scan))
        if cmd.mode == "goal":
            out["reached"] = True
            break
        pose = integrate_arc(pose, cmd.v_mps, cmd.w_radps, DT)
        out["min_clearance"] = min(out["min_clearance"], _clearance(pose, circles))
    out["pose"] = pose
    return out


@pytest.mark.parametrize("lc", [LASER, LaserConfig(fov_rad=np.deg2rad(200), n_beams=200,
                                                   range_max_m=4.0, mount_x_m=0.05)])
@pytest.mark.parametrize("circles", [[(2.0, 0.0, 0.4)], [(2.0, 0.05, 0.5), (3.5, -0.6, 0.3)]])
def test_reaches_goal_around_circle_without_collision(lc, circles):
    res = _run(DWANavigator(), circles, [4.0, 0.0], lc)
    assert res["reached"], f"stopped at {res['pose']} modes {set(res['modes'])}"
    assert res["min_clearance"] > 0.0
    assert np.hypot(*(res["pose"][:2] - [4.0, 0.0])) <= 0.1 + 1e-9
    # it actually went around: the straight line is blocked
    assert "dwa" in res["modes"]


def test_never_picks_a_velocity_whose_stopping_arc_hits_a_point():
    nav = DWANavigator()
    circles = [(2.0, 0.0, 0.4), (1.2, 0.8, 0.3)]
    res = _run(nav, circles, [4.0, 0.5], n=250)
    a_v = ROBOT.a_wheel_max_mps2
    a_w = 2 * ROBOT.a_wheel_max_mps2 / ROBOT.wheel_base_m
    r_hard = ROBOT.radius_m + 0.5 * nav.config.safety_margin_m
    for _, cmd, scan in res["cmds"]:
        if cmd.v_mps == 0.0:
            continue
        pts, _ = scan_to_points(scan)
        t_stop = max(abs(cmd.v_mps) / a_v, abs(cmd.w_radps) / a_w)
        length = abs(cmd.v_mps) * (DT + 0.5 * t_stop)
        ss = np.linspace(0.0, length, 50)
        arc = integrate_arc(np.zeros((50, 3)), np.sign(cmd.v_mps) * ss,
                            cmd.w_radps / abs(cmd.v_mps) * ss, 1.0)
        d = np.hypot(arc[:, None, 0] - pts[None, :, 0], arc[:, None, 1] - pts[None, :, 1])
        d0 = np.hypot(pts[:, 0], pts[:, 1])
        # points outside the margin stay outside it; points already in it stay out of its core
        lim = np.where(d0 <= nav.radius_, r_hard, nav.radius_)
        assert np.all(d >= lim[None, :] - 1e-9), cmd


HOSTILE = {
    "nan": np.full(360, np.nan),
    "inf": np.full(360, np.inf),
    "neg_inf": np.full(360, -np.inf),
    "zeros": np.zeros(360),
    "negative": -np.ones(360),
    "mixed": np.where(np.arange(360) % 2, np.nan, -1.0),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_scans_stop_safely_and_say_why(name):
    nav = DWANavigator()
    nav.reset(_ctx([3.0, 0.0]), np.random.default_rng(0))
    scan = LaserScan(HOSTILE[name], LASER.angles_rad, np.zeros(360, bool), 0.02, 4.0, 0.05)
    cmd = nav.step(_obs(0.0, np.zeros(3), scan))
    assert (cmd.v_mps, cmd.w_radps) == (0.0, 0.0)
    assert cmd.mode == "invalid_scan" and nav.telemetry["reason"]
    assert nav.telemetry["invalid_fraction"] == 1.0


def test_malformed_or_missing_scan_and_pose_never_raise():
    nav = DWANavigator()
    nav.reset(_ctx([3.0, 0.0]), np.random.default_rng(0))
    bad_shape = LaserScan(np.ones(5), np.zeros(3), np.zeros(5, bool), 0.02, 4.0)
    empty = LaserScan(np.zeros(0), np.zeros(0), np.zeros(0, bool), 0.02, 4.0)
    for scan in (bad_shape, empty, None):
        cmd = nav.step(_obs(0.0, np.zeros(3), scan))
        assert cmd.v_mps == 0.0 and cmd.mode == "invalid_scan"
    good = _scan(np.zeros(3), [(2.0, 0.0, 0.3)])
    cmd = nav.step(_obs(0.0, np.array([np.nan, 0.0, 0.0]), good))
    assert cmd.mode == "bad_pose" and cmd.v_mps == 0.0


def test_partly_invalid_scan_still_drives():
    r, nr = ray_circle_ranges(np.zeros(3), LASER, [(2.0, 0.0, 0.3)])
    r = r.copy()
    r[::4] = np.nan  # a quarter of the beams invalid
    nav = DWANavigator()
    nav.reset(_ctx([3.0, 0.0]), np.random.default_rng(0))
    cmd = nav.step(_obs(0.0, np.zeros(3), LaserScan(r, LASER.angles_rad, nr, 0.02, 4.0, 0.05)))
    assert cmd.mode == "dwa" and cmd.v_mps > 0
    assert nav.telemetry["invalid_fraction"] == pytest.approx(0.25)
    assert nav.telemetry["n_admissible"] > 0


def test_stops_at_goal_and_respects_limits():
    res = _run(DWANavigator(), [], [1.5, 1.0])
    assert res["reached"]
    for _, cmd, _ in res["cmds"]:
        assert abs(cmd.v_mps) <= 0.5 + 1e-12
        wheel = abs(cmd.v_mps) + abs(cmd.w_radps) * ROBOT.wheel_base_m / 2
        assert wheel <= ROBOT.v_wheel_max_mps + 1e-9


def test_bad_config_raises():
    with pytest.raises(ValueError, match="n_v"):
        DWAConfig(n_v=1)
    with pytest.raises(ValueError, match="sim_time_s"):
        DWAConfig(sim_time_s=0.0)


def test_contract():
    circles = [(2.0, 0.0, 0.4)]
    poses = integrate_arc(np.zeros((15, 3)), np.linspace(0, 1.0, 15), 0.2, 1.0)
    obs = [_obs(0.1 * k, p, _scan(p, circles)) for k, p in enumerate(poses)]
    obs.append(_obs(1.5, poses[-1], LaserScan(np.full(360, np.nan), LASER.angles_rad,
                                              np.zeros(360, bool), 0.02, 4.0)))
    check_navigator(DWANavigator(), _ctx([4.0, 0.0]), obs)


# ------------------------------------------------------------------ in the simulator

DATA = Path(__file__).resolve().parents[1] / "data"


def test_goal_half_a_metre_from_a_wall_is_reached_issue_14():
    """Issue 14: DWA circled a goal 0.5 m from the wall of a plain 6 m x 4 m room until the
    time limit (free space beyond the goal rewarded turning away from it)."""
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    res = run(load_scenario(str(DATA / "dwa_goal_near_wall.yaml")), seed=0)
    assert res.outcome == "goal_reached", res.reason
    assert compute_metrics(res)["path_length_m"] < 4.6  # 4.4 m straight; it used to drive 23.6 m


def _crossing_scenario():
    from ftnav.scenario import scenario_from_dict

    return scenario_from_dict({
        "name": "crossing", "robot": {"preset": "paper"},
        "sensors": {"laser": {"fov_deg": 200, "n_beams": 200, "range_max_m": 4.0, "noise_std_m": 0.005}},
        "world": {"bounds": [0, 6, 0, 4], "walls_around": True, "obstacles": []},
        "dynamic_obstacles": [{"shape": {"type": "circle", "center": [3.0, 0.5], "radius": 0.15},
                               "path": [[3.0, 0.5], [3.0, 3.5]], "speed_mps": 0.1}],
        "start": {"x_m": 0.5, "y_m": 2.0, "theta_deg": 0}, "goal": {"x_m": 5.5, "y_m": 2.0},
        "time_limit_s": 80, "control_dt_s": 0.1, "physics_dt_s": 0.02, "v_max_mps": 0.2,
        "navigator": {"name": "dwa"}}, "crossing")


def _min_gap_to_moving(res):
    sc = res.scenario
    d = sc.world.dynamic[0]
    a = res.log.arrays
    c = np.array([d.shape_at(t).center_m for t in a["t_s"]])
    return float(np.min(np.hypot(*(a["pose_true"][:, :2] - c).T)) - 0.15 - sc.robot.radius_m)


def test_crossing_obstacle_is_predicted_and_avoided():
    """An obstacle crosses the straight line at 0.1 m/s. Without prediction DWA treats its
    returns as static, drives into its path and collides (measured: min gap -0.002 m); with the
    laser tracker's prediction it reaches the goal with a clear gap (measured: 0.169 m)."""
    from ftnav.sim.loop import run

    sc = _crossing_scenario()
    blind = run(sc.with_navigator("dwa", {"predict_obstacles": False}), seed=0)
    seeing = run(sc.with_navigator("dwa", {"predict_obstacles": True}), seed=0)
    assert blind.outcome == "collision"
    assert seeing.outcome == "goal_reached", seeing.reason
    assert _min_gap_to_moving(seeing) > 0.1 > _min_gap_to_moving(blind)
    assert np.nanmax(seeing.log.arrays["tel/nav/n_moving"]) >= 1  # it came from the tracker
