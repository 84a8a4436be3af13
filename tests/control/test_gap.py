"""The paper's gap navigator (section 2.1): each step with hand-computed geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ftnav.control.base import Command, NavContext, Observation, check_navigator
from ftnav.control.gap import (
    MEDIUM,
    NARROW,
    WIDE,
    Candidates,
    GapConfig,
    GapNavigator,
    Gaps,
    _front_kernel,
    _points_kernel,
    arc_clearance,
    candidates_and_costs,
    candidates_and_costs_reference,
    cspace_circles,
    find_gaps,
    find_gaps_reference,
    obstacle_points,
    occupied_sectors,
    reference_angle,
    safe_curvature_interval,
    sector_clearance,
    sector_clearance_reference,
    select_direction,
    turning_radius,
)
from ftnav.errors import InputError
from ftnav.robot.diffdrive import preset
from ftnav.sensors.sectors import sector_edges, sectorize
from ftnav.sensors.types import LaserConfig, LaserScan, SectorScan

R = 0.175  # the paper's robot radius (35 cm diameter)
EDGES = sector_edges(20, np.deg2rad(200.0))
CENTRES = (EDGES[:-1] + EDGES[1:]) / 2  # -95, -85, ..., 95 deg
LASER = LaserConfig(mount_x_m=R)  # the paper's sensor: R ahead of the reference point


def _ray_hit(beta, p, radius):
    """Independent near intersection of the ray at ``beta`` from the origin with a circle."""
    u = np.array([math.cos(beta), math.sin(beta)])
    b = float(u @ p)
    c = float(p @ p) - radius**2
    disc = b * b - c
    if disc < 0 or b < 0:
        return math.inf
    return b - math.sqrt(disc)


def _sectors(d, bearings=None, valid=None, mount=R):
    d = np.asarray(d, float)
    b = CENTRES.copy() if bearings is None else np.asarray(bearings, float)
    v = np.ones(d.size, bool) if valid is None else np.asarray(valid, bool)
    return SectorScan(d, b, v, 4.0, mount)


def _context(goal=(1.5, -1.5), waypoints=None, tol=0.1):
    wps = np.array([goal], float) if waypoints is None else np.asarray(waypoints, float)
    return NavContext(preset("paper"), LASER, None, 1.0, wps, tol, np.zeros(3), 0.3)


def _laser_scan_from_sectors(sec: SectorScan) -> LaserScan:
    """A 20-beam scan whose beams sit at the sector bearings (so sectorize gives ``sec``)."""
    r = np.where(sec.valid, sec.distances_m, np.nan)
    return LaserScan(r, sec.bearings_rad, np.zeros(r.size, bool), 0.02, 4.0, sec.mount_x_m)


def _obs(scan, pose=(0.0, 0.0, 0.0), t=0.0):
    p = np.asarray(pose, float)
    return Observation(t, p, p.copy(), np.zeros(2), float(p[2]), scan)


# ----------------------------------------------------------------------------- step 1


def test_reference_angle_eq3():
    assert reference_angle([0, 0, 0], [1.5, -1.5]) == pytest.approx(-np.pi / 4)
    assert reference_angle([0, 0, -np.pi / 4], [1.5, -1.5]) == pytest.approx(0.0)
    # goal behind-left of a robot facing +x: 135 deg, wrapped to [-pi, pi)
    assert reference_angle([0, 0, 0], [-1, 1]) == pytest.approx(3 * np.pi / 4)
    assert reference_angle([0, 0, np.pi / 2], [0, -1]) == pytest.approx(-np.pi)


# ----------------------------------------------------------------------------- steps 2-5


def test_one_point_obstacle_ahead_hand_computed():
    """Point 0.3 m ahead of the sensor (sensor R ahead of the reference point).

    Eq. 7: centre I = (R + 0.3, 0) = (0.475, 0), rho = 0.475, phi = 0. Eq. 8 span:
    arcsin(0.175 / 0.475) = 21.62 deg, so the sector directions +-5 and +-15 deg (sectors 8-11)
    hit it. L(5 deg) = 0.475 cos 5 - sqrt(0.175^2 - (0.475 sin 5)^2) = 0.47319 - 0.17003
    = 0.30316; L(15 deg) = 0.45881 - 0.12454 = 0.33427; both <= R_safe = 0.5: occupied.
    """
    d = np.full(20, 4.0)
    d[10] = 0.3
    b = CENTRES.copy()
    b[10] = 0.0  # the return came from the beam straight ahead
    sec = _sectors(d, b)
    pts, idx = obstacle_points(sec, 0.5, R)
    np.testing.assert_allclose(pts, [[0.475, 0.0]])
    assert idx.tolist() == [10]
    rho, phi = cspace_circles(pts)
    assert rho[0] == pytest.approx(0.475) and phi[0] == pytest.approx(0.0)
    for fn in (sector_clearance, sector_clearance_reference):
        L, blk = fn(CENTRES, rho, phi, R, 4.0)
        np.testing.assert_allclose(L[[9, 10]], 0.30316, atol=1e-5)
        np.testing.assert_allclose(L[[8, 11]], 0.33427, atol=1e-5)
        assert np.all(L[:8] == 4.0) and np.all(L[12:] == 4.0)
        assert blk[8:12].tolist() == [0, 0, 0, 0] and np.all(blk[:8] == -1)
        occ = occupied_sectors(L, 0.5)
        assert np.flatnonzero(occ).tolist() == [8, 9, 10, 11]
    # gaps: 0-7 and 12-19, each open to one side of the view -> wide
    gaps = find_gaps(occ, np.where(blk[:, None] >= 0, pts[0], np.nan), CENTRES, 2 * R)
    assert gaps.start.tolist() == [0, 12] and gaps.end.tolist() == [7, 19]
    assert np.all(np.isinf(gaps.width_m)) and gaps.cls.tolist() == [WIDE, WIDE]
    # goal 2 deg left of ahead: edges -25 and +25 deg cost (eq. 9, c1=1, c2=0.2)
    # |2+25| + 0.2*25 = 32 deg and |2-25| + 0.2*25 = 28 deg: +25 wins
    g_ref = np.deg2rad(2.0)
    cands = candidates_and_costs(gaps, CENTRES, g_ref, 1.0, 0.2, goal_free=False)
    k = select_direction(cands)
    assert np.rad2deg(cands.beta_rad[k]) == pytest.approx(25.0)
    assert np.rad2deg(cands.cost[k]) == pytest.approx(28.0)
    # eq. 11: sectors meeting [0, 25 deg] are 9 (touches 0), 10, 11, 12 -> L_min = L(+-5 deg)
    r_c, l_min = turning_radius(cands.beta_rad[k], L, EDGES, 0.05, 5.0, lookahead_m=0.5)
    assert l_min == pytest.approx(0.30316, abs=1e-5)
    assert r_c == pytest.approx((0.30316 - 0.05) / (2 * math.sin(np.deg2rad(25.0))), abs=1e-4)
    assert r_c == pytest.approx(0.29951, abs=1e-4)


def test_reference_point_inside_cobstacle():
    # point 0.1 m from the reference point: directions toward it are blocked at once (L = 0),
    # directions away from it are not blocked by it
    L, blk = sector_clearance(CENTRES, [0.1], [np.deg2rad(30.0)], R, 4.0)
    Lr, _ = sector_clearance_reference(CENTRES, [0.1], [np.deg2rad(30.0)], R, 4.0)
    np.testing.assert_allclose(L, Lr)
    toward = np.abs(CENTRES - np.deg2rad(30.0)) <= np.pi / 2
    assert np.all(L[toward] == 0.0) and np.all(L[~toward] == 4.0)
    assert np.all(blk[toward] == 0) and np.all(blk[~toward] == -1)


def test_invalid_rule():
    L = np.array([4.0, 4.0, 0.2])
    valid = np.array([True, False, True])
    assert occupied_sectors(L, 0.5, valid, "free").tolist() == [False, False, True]
    assert occupied_sectors(L, 0.5, valid, "occupied").tolist() == [False, True, True]
    assert occupied_sectors([np.nan], 0.5).tolist() == [True]
    with pytest.raises(InputError, match="invalid_rule"):
        GapConfig(invalid_rule="unknown")


def test_gap_classes_by_physical_width():
    # occupied 0 and 4 bounded by points 0.5 m (medium), 0.8 m (wide), 0.3 m (narrow) apart
    occ = np.array([True, False, True])
    for width, cls in ((0.5, MEDIUM), (0.8, WIDE), (0.3, NARROW)):
        pts = np.array([[0.4, -width / 2], [np.nan, np.nan], [0.4, width / 2]])
        for fn in (find_gaps, find_gaps_reference):
            g = fn(occ, pts, np.deg2rad([-10.0, 0.0, 10.0]), 2 * R, 2.0, 1.2)
            assert g.width_m[0] == pytest.approx(width)
            assert g.cls.tolist() == [cls]


def test_no_free_sector_gives_no_candidate():
    g = find_gaps(np.ones(20, bool), np.full((20, 2), np.nan), CENTRES, 2 * R)
    assert g.start.size == 0
    c = candidates_and_costs(g, CENTRES, 0.0, goal_free=True)
    assert c.beta_rad.size == 0 and select_direction(c) == -1


def test_select_wide_before_cheaper_narrow():
    c = Candidates(np.array([0.0, 1.0, 0.5]), np.array([0.0, 0.9, 0.3]),
                   np.array([NARROW, WIDE, MEDIUM]), np.array([0, 1, 2]), np.zeros(3, bool))
    assert select_direction(c) == 1


# ----------------------------------------------------------------------------- closed cases


def _corridor_scan(half_width_left, half_width_right, mount=R):
    """Two walls parallel to x at y = +hl and y = -hr, as 200 beams from the sensor."""
    lc = LASER
    a = lc.angles_rad
    s = np.sin(a)
    with np.errstate(divide="ignore"):
        r = np.where(s > 1e-9, half_width_left / np.abs(s),
                     np.where(s < -1e-9, half_width_right / np.abs(s), np.inf))
    r = np.minimum(r, lc.range_max_m)
    return LaserScan(r, a, r >= lc.range_max_m, lc.range_min_m, lc.range_max_m, mount)


def test_symmetric_corridor_goes_straight():
    nav = GapNavigator()
    nav.reset(_context(goal=(3.0, 0.0)), np.random.default_rng(0))
    cmd = nav.step(_obs(_corridor_scan(0.4, 0.4)))
    t = nav.telemetry
    assert t["n_obstacle_points"] > 0 and t["occupied"].any()
    assert t["gamma_desired_rad"] == 0.0
    assert cmd.mode == "straight_to_goal" and cmd.w_radps == 0.0 and cmd.v_mps > 0
    assert math.isinf(t["r_c_m"])
    # mirror symmetry of the clearances
    np.testing.assert_allclose(t["L_m"], t["L_m"][::-1], atol=1e-9)


def test_wall_on_the_left_turns_right_with_eq11_radius():
    """Returns at 0.3 m in every left sector (5..95 deg), goal 20 deg to the left.

    The left C-obstacles also block the directions -5 and -15 deg (the circle of the 5 deg
    point spans +-21.6 deg about phi = 3.16 deg), so the free gap is sectors 0-7 and its left
    edge, -25 deg, is the best candidate. L_min over the sectors meeting [-25, 0] deg (7, 8, 9
    and 10, which touches 0) is the 5 deg direction against the 15 deg point: 0.29870 m, so
    r_c = (0.29870 - 0.05) / (2 sin(-25 deg)) = -0.29423 m (a right turn).
    """
    d = np.full(20, 4.0)
    d[10:] = 0.3
    sec = _sectors(d)
    pts, _ = obstacle_points(sec, 0.5, R)
    # independent clearances
    L_hand = np.array([min(_ray_hit(b, p, R) for p in pts) for b in CENTRES])
    L_hand = np.minimum(L_hand, 4.0)
    nav = GapNavigator(GapConfig(v_mps=0.03))
    nav.reset(_context(goal=(math.cos(0.349066), math.sin(0.349066))), np.random.default_rng(0))
    cmd = nav.step(_obs(_laser_scan_from_sectors(sec)))
    t = nav.telemetry
    np.testing.assert_allclose(t["L_m"], L_hand, atol=1e-9)
    assert np.flatnonzero(~t["occupied"]).tolist() == list(range(8))
    assert t["gamma_ref_rad"] == pytest.approx(np.deg2rad(20.0), abs=1e-5)
    assert t["gamma_desired_rad"] == pytest.approx(np.deg2rad(-25.0))
    assert t["L_min_m"] == pytest.approx(L_hand[7:11].min())
    assert t["L_min_m"] == pytest.approx(0.29870, abs=1e-5)
    assert t["r_c_m"] == pytest.approx((0.29870 - 0.05) / (2 * math.sin(np.deg2rad(-25.0))),
                                       abs=1e-4)
    assert t["r_c_m"] == pytest.approx(-0.29423, abs=1e-4)
    assert cmd.mode == "gap" and cmd.v_mps == pytest.approx(0.03)
    assert cmd.w_radps == pytest.approx(0.03 / t["r_c_m"]) and cmd.w_radps < 0


def test_all_sectors_occupied_rotates_toward_more_space():
    d = np.full(20, 0.15)
    d[10:] = 0.3  # a bit more room on the left
    nav = GapNavigator()
    nav.reset(_context(goal=(2.0, 0.0)), np.random.default_rng(0))
    cmd = nav.step(_obs(_laser_scan_from_sectors(_sectors(d))))
    assert nav.telemetry["occupied"].all()
    assert cmd.mode == "escape" and cmd.v_mps == 0.0 and cmd.w_radps > 0
    # the direction is kept while the escape lasts, even if the right now looks freer
    d2 = np.full(20, 0.15)
    d2[:10] = 0.3
    cmd2 = nav.step(_obs(_laser_scan_from_sectors(_sectors(d2)), t=1.0))
    assert cmd2.mode == "escape" and cmd2.w_radps > 0


def test_leaves_along_escape_heading_after_blocked_front():
    cfg = GapConfig(escape_commit_m=0.5, trap_strategy="commit")
    nav = GapNavigator(cfg)
    nav.reset(_context(goal=(2.0, 0.0)), np.random.default_rng(0))
    nav.step(_obs(_laser_scan_from_sectors(_sectors(np.full(20, 0.15)))))
    free = _laser_scan_from_sectors(_sectors(np.full(20, 4.0)))
    # rotated by 150 deg: the goal is behind, yet the robot leaves ahead instead of turning
    cmd = nav.step(_obs(free, pose=(0.0, 0.0, np.deg2rad(150.0)), t=1.0))
    assert cmd.mode == "gap" and cmd.v_mps > 0 and nav.telemetry["leaving"]
    assert nav.telemetry["gamma_ref_rad"] == pytest.approx(0.0)
    # after escape_commit_m of travel the goal is the reference again: goal behind -> rotate
    cmd = nav.step(_obs(free, pose=(-0.6, 0.0, np.deg2rad(150.0)), t=2.0))
    assert not nav.telemetry["leaving"] and cmd.mode == "escape"
    assert cmd.w_radps < 0  # goal at -150 deg: the goal's side


def test_goal_behind_rotates_toward_goal_side():
    nav = GapNavigator()
    nav.reset(_context(goal=(-1.0, -0.5)), np.random.default_rng(0))
    cmd = nav.step(_obs(_laser_scan_from_sectors(_sectors(np.full(20, 4.0)))))
    assert nav.telemetry["goal_behind"] and cmd.mode == "escape"
    assert cmd.v_mps == 0.0 and cmd.w_radps < 0


def test_goal_reached_and_waypoints_advance():
    free = _laser_scan_from_sectors(_sectors(np.full(20, 4.0)))
    nav = GapNavigator()
    nav.reset(_context(waypoints=[[0.5, 0.0], [0.5, 1.0]], tol=0.1), np.random.default_rng(0))
    nav.step(_obs(free, pose=(0.0, 0.0, 0.0)))
    assert nav.telemetry["waypoint_index"] == 0
    assert nav.telemetry["gamma_ref_rad"] == pytest.approx(0.0)
    nav.step(_obs(free, pose=(0.45, 0.0, 0.0), t=1.0))
    assert nav.telemetry["waypoint_index"] == 1
    assert nav.telemetry["gamma_ref_rad"] == pytest.approx(math.atan2(1.0, 0.05))
    # the robot stops within half the scenario's tolerance by its estimate (odometry may drift)
    assert nav.step(_obs(free, pose=(0.5, 0.93, 0.0), t=2.0)).mode != "goal_reached"
    cmd = nav.step(_obs(free, pose=(0.5, 0.96, 0.0), t=3.0))
    assert cmd == Command(0.0, 0.0, "goal_reached")
    own = GapNavigator(GapConfig(goal_tolerance_m=0.1))
    own.reset(_context(waypoints=[[0.5, 1.0]], tol=0.1), np.random.default_rng(0))
    assert own.step(_obs(free, pose=(0.5, 0.93, 0.0))).mode == "goal_reached"
    with pytest.raises(InputError, match="goal_tolerance_m"):
        GapConfig(goal_tolerance_m=0.0)


def test_no_progress_flag():
    free = _laser_scan_from_sectors(_sectors(np.full(20, 4.0)))
    nav = GapNavigator(GapConfig(no_progress_window_s=5.0, no_progress_min_m=0.05))

    def flags(poses):
        nav.reset(_context(goal=(2.0, 0.0)), np.random.default_rng(0))
        out = []
        for i, p in enumerate(poses):
            nav.step(_obs(free, pose=p, t=float(i)))
            out.append(nav.telemetry["no_progress"])
        return out

    assert flags([(0.0, 0.0, 0.0)] * 7) == [False] * 5 + [True, True]
    assert not any(flags([(0.03 * i, 0.0, 0.0) for i in range(8)]))


def test_speed_modulation_slows_near_obstacles():
    d = np.full(20, 4.0)
    d[10:] = 0.3
    scan = _laser_scan_from_sectors(_sectors(d))
    ctx = _context(goal=(1.0, 0.35))
    base, slow = GapNavigator(), GapNavigator(GapConfig(speed_modulation=True))
    for nav in (base, slow):
        nav.reset(ctx, np.random.default_rng(0))
    c0, c1 = base.step(_obs(scan)), slow.step(_obs(scan))
    assert c1.v_mps < c0.v_mps
    # same arc: the radius is kept
    assert c1.v_mps / c1.w_radps == pytest.approx(c0.v_mps / c0.w_radps)


def test_wheel_limits_respected_on_tight_arcs():
    ctx = NavContext(preset("paper"), LASER, None, 1.0, np.array([[0.0, 1.0]]), 0.1,
                     np.zeros(3), 0.3)
    nav = GapNavigator(GapConfig(v_mps=0.3, r_min_m=0.01))
    nav.reset(ctx, np.random.default_rng(0))
    cmd = nav.step(_obs(_laser_scan_from_sectors(_sectors(np.full(20, 4.0)))))
    b = ctx.robot.wheel_base_m
    assert max(abs(cmd.v_mps + cmd.w_radps * b / 2), abs(cmd.v_mps - cmd.w_radps * b / 2)) \
        <= ctx.robot.v_wheel_max_mps + 1e-12


def test_missing_laser_is_a_typed_error():
    nav = GapNavigator()
    with pytest.raises(InputError, match="laser"):
        nav.reset(NavContext(preset("paper"), None, None, 1.0, np.array([[1.0, 0.0]]), 0.1,
                             np.zeros(3), 0.3), np.random.default_rng(0))
    nav.reset(_context(), np.random.default_rng(0))
    with pytest.raises(InputError, match="laser"):
        nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, None))


# ----------------------------------------------------------------------------- robustness


_weird = st.one_of(st.floats(-5.0, 10.0), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e300]))


@settings(max_examples=60, deadline=None)
@given(st.lists(_weird, min_size=200, max_size=200), st.floats(-4.0, 4.0),
       st.sampled_from(["free", "occupied"]), st.integers(1, 3))
def test_bad_readings_never_crash(ranges, heading, rule, k):
    r = np.array(ranges, float)
    scan = LaserScan(r, LASER.angles_rad, np.zeros(200, bool), 0.02, 4.0, R)
    nav = GapNavigator(GapConfig(invalid_rule=rule, rays_per_sector=k))
    nav.reset(_context(), np.random.default_rng(0))
    cmd = nav.step(_obs(scan, pose=(0.0, 0.0, heading)))
    assert math.isfinite(cmd.v_mps) and math.isfinite(cmd.w_radps)
    assert cmd.mode in ("gap", "straight_to_goal", "escape", "invalid_scan")
    if cmd.mode == "invalid_scan":  # nothing valid anywhere: turn in place, never drive blind
        assert cmd.v_mps == 0.0 and "reason" in nav.telemetry
    else:
        assert np.all(np.isfinite(nav.telemetry["L_m"]))


def test_check_navigator_contract():
    rng = np.random.default_rng(3)
    obs = []
    a = LASER.angles_rad
    for i in range(25):
        r = rng.uniform(0.1, 4.0, a.size)
        r[rng.random(a.size) < 0.1] = np.nan
        if i % 5 == 0:
            r[:] = 0.15  # blocked
        scan = LaserScan(r, a, np.zeros(a.size, bool), 0.02, 4.0, R)
        obs.append(_obs(scan, pose=(0.02 * i, -0.01 * i, rng.uniform(-3, 3)), t=float(i)))
    check_navigator(GapNavigator(), _context(), obs)


# ----------------------------------------------------------------------------- properties


@settings(max_examples=200, deadline=None)
@given(st.floats(0.2, 3.0), st.floats(-np.pi, np.pi), st.floats(0.05, 0.5),
       st.floats(-np.pi, np.pi))
def test_eq8_equals_brute_force_ray_circle(rho, phi, radius, beta):
    assume(rho > radius * 1.01)
    c = np.array([rho * math.cos(phi), rho * math.sin(phi)])
    u = np.array([math.cos(beta), math.sin(beta)])
    # brute force: march along the ray in 1e-4 m steps
    t = np.arange(0.0, rho + radius + 1e-3, 1e-4)
    inside = np.hypot(t * u[0] - c[0], t * u[1] - c[1]) <= radius
    miss_dist = abs(float(u[0] * c[1] - u[1] * c[0]))  # distance of the line to the centre
    for fn in (sector_clearance, sector_clearance_reference):
        L, blk = fn([beta], [rho], [phi], radius, 10.0)
        if inside.any():
            assert L[0] == pytest.approx(t[np.argmax(inside)], abs=1.5e-4)
            assert blk[0] == 0
        else:  # a miss, or a graze thinner than the marching step
            assert L[0] == 10.0 or miss_dist > radius - 1e-3


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 3.0), st.floats(-np.pi, np.pi)), max_size=12),
       st.floats(0.05, 0.4), st.integers(1, 30))
def test_clearance_kernel_matches_reference(circles, radius, n):
    rho = np.array([c[0] for c in circles], float)
    phi = np.array([c[1] for c in circles], float)
    beta = np.linspace(-np.pi, np.pi, n, endpoint=False)
    L, blk = sector_clearance(beta, rho, phi, radius, 2.5)
    Lr, blkr = sector_clearance_reference(beta, rho, phi, radius, 2.5)
    np.testing.assert_allclose(L, Lr, atol=1e-12)
    np.testing.assert_array_equal(blk, blkr)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=25), st.integers(0, 2**31 - 1),
       st.floats(-np.pi, np.pi), st.booleans())
def test_gap_and_candidate_kernels_match_reference(occ, seed, g_ref, goal_free):
    occ = np.array(occ)
    n = occ.size
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (n, 2))
    pts[rng.random(n) < 0.3] = np.nan
    beta = np.linspace(-1.7, 1.7, n)
    g, gr = find_gaps(occ, pts, beta, 0.35), find_gaps_reference(occ, pts, beta, 0.35)
    for f in Gaps.__slots__:
        np.testing.assert_array_equal(getattr(g, f), getattr(gr, f))
    c = candidates_and_costs(g, beta, g_ref, 1.0, 0.3, goal_free)
    cr = candidates_and_costs_reference(g, beta, g_ref, 1.0, 0.3, goal_free)
    for f in Candidates.__slots__:
        np.testing.assert_allclose(getattr(c, f), getattr(cr, f), atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.0, 5.0) | st.just(np.nan), st.floats(-2.0, 2.0),
                          st.booleans()), min_size=1, max_size=25), st.floats(0.0, 0.3))
def test_points_kernel_matches_obstacle_points(readings, offset):
    d = np.array([x[0] for x in readings])
    b = np.array([x[1] for x in readings])
    v = np.array([x[2] for x in readings])
    pts, rho, phi = _points_kernel(d, b, v, 0.5, offset)
    sec = SectorScan(d, b, v, 4.0, offset)
    pr, _ = obstacle_points(sec, 0.5, offset)
    rr, fr = cspace_circles(pr)
    np.testing.assert_allclose(pts, pr, atol=1e-12)
    np.testing.assert_allclose(rho, rr, atol=1e-12)
    np.testing.assert_allclose(phi, fr, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.01, 1.6), st.floats(0.06, 2.0), st.booleans())
def test_eq11_arc_passes_through_the_target_point(gamma, l_min, left):
    g = gamma if left else -gamma
    L = np.full(20, l_min)
    r_c, lm = turning_radius(g, L, EDGES, 0.05, 1e6)
    assert lm == pytest.approx(l_min)
    rho = l_min - 0.05
    p = np.array([rho * math.cos(g), rho * math.sin(g)])
    # the arc is tangent to x at the origin with centre (0, r_c), so |p - centre| = |r_c|
    assert math.hypot(p[0], p[1] - r_c) == pytest.approx(abs(r_c), rel=1e-9, abs=1e-12)
    assert math.copysign(1.0, r_c) == math.copysign(1.0, g)


def test_turning_radius_saturation_and_straight():
    L = np.full(20, 4.0)
    assert turning_radius(1e-5, L, EDGES, 0.05, 3.0)[0] == math.inf
    assert turning_radius(-0.01, L, EDGES, 0.05, 3.0)[0] == -3.0
    assert turning_radius(0.5, np.full(20, 0.04), EDGES, 0.05, 3.0)[0] == 0.0


# ----------------------------------------------------------------------------- shield


@settings(max_examples=100, deadline=None)
@given(st.floats(-6.0, 6.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.1, 1.5))
def test_arc_clearance_equals_sampled_arc(kappa, px, py, length):
    s = np.linspace(0.0, length, 20001)
    if abs(kappa) < 1e-9:
        x, y = s, 0 * s
    else:
        x, y = np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa
    brute = np.min(np.hypot(x - px, y - py)) - R
    got = arc_clearance([kappa], [[px, py]], R, length)[0]
    assert got == pytest.approx(brute, abs=2e-4)


def test_safe_curvature_interval_blocks_straight_and_clamps():
    d = np.full(20, 4.0)
    d[9] = d[10] = 0.3
    sec = _sectors(d, CENTRES)
    ci = safe_curvature_interval(sec, R, GapConfig(), kappa_radpm=np.linspace(-5, 5, 21))
    assert not ci.safe[10]  # straight ahead hits the obstacle
    assert ci.safe[0] and ci.safe[-1]  # tight turns avoid it
    lo, hi = ci.interval(0.5)
    assert lo > 0.5 or hi < 0.5  # 0.5 1/m itself is unsafe
    assert ci.clamp(0.5) in (lo, hi)
    assert ci.safe[np.argmin(np.abs(ci.kappa_radpm - ci.clamp(0.5)))]
    free = safe_curvature_interval(_sectors(np.full(20, 4.0)), R)
    assert free.safe.all() and free.clamp(1.3) == 1.3
    inside = safe_curvature_interval(_sectors(np.full(20, 0.05)), R)
    assert not inside.any_safe and math.isnan(inside.clamp(0.0))


def test_follow_strategy_contours_then_leaves_closer_to_goal():
    nav = GapNavigator(GapConfig(trap_strategy="follow"))
    nav.reset(_context(goal=(2.0, 0.0)), np.random.default_rng(0))
    d0 = np.full(20, 0.15)
    d0[:10] = 0.3  # more room on the right
    cmd = nav.step(_obs(_laser_scan_from_sectors(_sectors(d0))))
    assert cmd.mode == "escape" and cmd.w_radps < 0
    # a wall on the left (sensor frame y = +0.3 m, x from 0 to 0.4 m) after rotating by -150 deg:
    # the escape ends, the robot follows with the obstacle kept on its left (rotated right)
    d = np.full(20, 4.0)
    bear = sector_edges(20, np.deg2rad(200.0))[:-1] + np.deg2rad(5.0)
    for j in range(20):
        if 0.3 < bear[j] < 1.6:
            d[j] = 0.3 / math.sin(bear[j])
    d = np.where(d <= 0.5, d, 4.0)
    wall = _laser_scan_from_sectors(_sectors(d, bearings=bear))
    pose = (0.0, 0.0, np.deg2rad(-150.0))
    cmd = nav.step(_obs(wall, pose=pose, t=1.0))
    t = nav.telemetry
    assert t["following"] and t["follow_side"] == 1.0 and cmd.mode == "follow"
    assert not t["goal_behind"] and cmd.v_mps > 0  # the goal is behind, yet it drives on
    # the reference is the tangent of the nearest point seen (ahead-left: the laser is R ahead),
    # turned toward it by 2 rad/m times its distance beyond 0.35 m
    seen = (d <= 0.5) & (np.abs(bear) <= np.deg2rad(100.0))
    px, py = R + d[seen] * np.cos(bear[seen]), d[seen] * np.sin(bear[seen])
    j = int(np.argmin(np.hypot(px, py)))
    want = math.atan2(py[j], px[j]) - math.pi / 2 + 2.0 * (math.hypot(px[j], py[j]) - 0.35)
    assert t["gamma_ref_rad"] == pytest.approx(want, abs=1e-9)
    # still following while no closer to the goal than at entry (2.0 m)
    free = _laser_scan_from_sectors(_sectors(np.full(20, 4.0)))
    nav.step(_obs(free, pose=(0.0, 0.5, 0.0), t=2.0))
    assert nav.telemetry["following"]
    assert nav.telemetry["gamma_ref_rad"] == pytest.approx(np.deg2rad(45.0))  # lost wall: arc left
    # closer than at entry and the goal ray free: back to the goal
    cmd = nav.step(_obs(free, pose=(0.5, 0.0, 0.0), t=3.0))
    assert not nav.telemetry["following"] and cmd.mode == "straight_to_goal"


def test_trap_strategy_is_validated():
    with pytest.raises(InputError):
        GapConfig(trap_strategy="wander")
    with pytest.raises(InputError):
        GapConfig(follow_angle_rad=0.0)


@settings(max_examples=60, deadline=None)
@given(
    ranges=st.lists(st.one_of(st.floats(0.0, 5.0), st.just(float("nan")), st.just(float("inf")), st.just(-1.0)),
                    min_size=45, max_size=45),
    k=st.sampled_from([1, 3]),
    rule=st.sampled_from(["free", "occupied"]),
    offset=st.sampled_from([0.0, 0.175]),
)
def test_front_kernel_equals_the_public_stages(ranges, k, rule, offset):
    """The navigator's fused steps 2-5 give what the public functions give one by one."""
    n, fov, r_safe, radius, diameter = 20, np.deg2rad(200.0), 0.5, 0.2, 0.35
    angles = np.linspace(-fov / 2, fov / 2, 45)
    scan = LaserScan(np.array(ranges), angles, np.zeros(45, bool), 0.02, 4.0, offset)
    edges = sector_edges(n, fov)
    w = fov / n
    centres = edges[:-1] + w / 2
    sub = (np.arange(k) + 0.5) / k * w - w / 2 if k > 1 else np.zeros(1)
    rays = (centres[:, None] + sub[None, :]).reshape(-1)
    got = _front_kernel(scan.ranges_m, angles, 0.02, 4.0, n, fov, r_safe, offset, rays, k, centres, radius,
                        rule == "occupied", diameter, 2.0, 1.2)
    d, b, valid, pts, rho, phi, L, blk, occ, st_, en, wd, cl = got
    sec = sectorize(scan, n, fov)
    np.testing.assert_array_equal(d, sec.distances_m)
    np.testing.assert_array_equal(b, sec.bearings_rad)
    np.testing.assert_array_equal(valid, sec.valid)
    ref_pts, _ = obstacle_points(sec, r_safe, offset)
    np.testing.assert_allclose(pts, ref_pts, atol=1e-12)
    L_all, blk_all = sector_clearance(rays, rho, phi, radius, 4.0)
    j = np.argmin(L_all.reshape(n, k), axis=1)
    L_ref = L_all.reshape(n, k)[np.arange(n), j]
    blk_ref = blk_all.reshape(n, k)[np.arange(n), j]
    if rule == "occupied":
        L_ref = np.where(sec.valid, L_ref, 0.0)
    np.testing.assert_array_equal(L, L_ref)
    np.testing.assert_array_equal(blk, blk_ref)
    occ_ref = occupied_sectors(L_ref, r_safe, sec.valid, rule)
    np.testing.assert_array_equal(occ, occ_ref)
    blk_xy = np.full((n, 2), np.nan)
    blk_xy[blk_ref >= 0] = ref_pts[blk_ref[blk_ref >= 0]]
    gaps = find_gaps(occ_ref, blk_xy, centres, diameter, 2.0, 1.2, r_safe)
    for a, b_ in zip((st_, en, wd, cl), (gaps.start, gaps.end, gaps.width_m, gaps.cls), strict=True):
        np.testing.assert_array_equal(a, b_)


@settings(max_examples=200, deadline=None)
@given(gamma=st.floats(-3.2, 3.2), seed=st.integers(0, 2**16), la=st.sampled_from([0.5, 2.0, np.inf]))
def test_l_min_equals_the_searchsorted_definition(gamma, seed, la):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    edges = np.sort(rng.uniform(-np.pi, np.pi, n + 1))
    if rng.random() < 0.3:
        edges[int(rng.integers(n + 1))] = gamma  # gamma on an edge
        edges.sort()
    L = rng.uniform(0.0, 5.0, n)
    lo, hi = min(0.0, gamma), max(0.0, gamma)
    i0 = max(int(np.searchsorted(edges, lo, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(edges, hi, side="right")), n)
    expected = float(min(L[i0:i1].min(initial=np.inf), la))
    assert turning_radius(gamma, L, edges, 0.05, 10.0, la)[1] == expected


def test_braking_cap_stops_within_the_free_distance():
    from ftnav.control.gap import braking_speed_cap

    for d, a, dt in [(0.3, 4.0, 0.1), (1.0, 1.0, 1.0), (2.0, 20.0, 0.05)]:
        v = braking_speed_cap(d, a, dt, 0.05)
        assert v > 0 and v * dt + v * v / (2 * a) == pytest.approx(d - 0.05)
        assert v <= math.sqrt(2 * a * (d - 0.05))
    assert braking_speed_cap(0.05, 4.0, 0.1, 0.05) == 0.0
    assert braking_speed_cap(math.inf, 4.0, 0.1, 0.05) == math.inf


def test_free_distance_ahead_polygon_corridor():
    from ftnav.control.gap import free_distance_ahead
    from ftnav.robot.footprint import jackal_footprint

    fp = jackal_footprint()
    front = float(fp.points_m[:, 0].max())
    half = float(np.abs(fp.points_m[:, 1]).max())
    # a return 1 m ahead, one beside the corridor, one behind: only the first counts
    r = np.array([1.0, 1.0, 0.5])
    ang = np.array([0.0, math.atan2(half + 0.01, 1.0), math.pi])
    d = free_distance_ahead(r, ang, np.ones(3, bool), 0.12, fp)
    assert d == pytest.approx(1.12 - front)
    assert free_distance_ahead(r, ang, np.array([False, True, True]), 0.12, fp) == math.inf


def test_gap_navigator_brakes_before_a_wall_at_jackal_speed():
    from ftnav.robot.diffdrive import preset
    from ftnav.sensors.types import LaserConfig, LaserScan

    lc = LaserConfig(fov_rad=math.radians(270), n_beams=720, range_max_m=30.0, mount_x_m=0.12, n_sectors=20)
    ctx = NavContext(preset("jackal"), lc, None, 0.1, np.array([[20.0, 0.0]]), 1.0, np.zeros(3), 2.0)

    def cmd_for(wall_x_m, **kw):
        nav = GapNavigator(GapConfig(**kw))
        nav.reset(ctx, np.random.default_rng(0))
        a = lc.angles_rad
        with np.errstate(divide="ignore"):
            r = np.where(np.cos(a) > 1e-6, (wall_x_m - 0.12) / np.cos(a), 30.0)
        r = np.minimum(r, 30.0)
        scan = LaserScan(r, a, r >= 30.0, 0.05, 30.0, 0.12)
        return nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan)), nav

    # the straight-ahead cap (brake_mode "straight"); the default shield is tested in test_shield.py
    far, _ = cmd_for(25.0, brake_mode="straight")
    assert far.v_mps == pytest.approx(2.0)
    # with the shield the drive speed stops within R_safe (speed_from_range): 0.1 v + v^2 / 8 = 0.45
    shielded, _ = cmd_for(25.0)
    assert shielded.v_mps == pytest.approx(-0.4 + math.sqrt(0.16 + 8 * 0.45))
    near, nav = cmd_for(0.7, brake_mode="straight")
    free = 0.7 - float(preset("jackal").footprint.points_m[:, 0].max())
    a = preset("jackal").a_wheel_max_mps2
    assert 0 < near.v_mps < 2.0 and near.v_mps * 0.1 + near.v_mps ** 2 / (2 * a) <= free - 0.05 + 1e-9
    assert nav.telemetry.get("brake_bound") or near.mode == "escape"
    off, _ = cmd_for(0.7, brake_to_stop=False)
    assert off.v_mps >= near.v_mps
