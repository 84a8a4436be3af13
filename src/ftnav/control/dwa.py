"""Dynamic Window Approach (Fox, Burgard, Thrun 1997), the ROS navigation baseline.

Each control step, with the robot at the origin of its own frame:

1. **Obstacle points** ``(P, 2)``: the valid laser returns converted to the robot frame,
   ``(mount_x + r cos a, r sin a)``. A beam is invalid when its range is non-finite, negative
   or below ``range_min``; ``no_return`` beams are valid but carry no point.
2. **Dynamic window** ``V_d``: the velocities reachable within one control period from the
   current ``(v, w)`` with accelerations ``a_v``, ``a_w``, intersected with the speed limits
   ``V_s`` and the wheel limits ``|v| + |w| b / 2 <= v_wheel_max``; sampled on an
   ``n_v x n_w`` grid.
3. **Clearance** ``dist(v, w)``: the arc length the robot travels on the circle of curvature
   ``w / v`` before its footprint, inflated to ``radius_m + safety_margin_m``, first touches an
   obstacle point (exact circle-circle intersection, :func:`arc_contact_distance`), capped at
   ``dist_cap_m``. Turning in place never touches anything (circular footprint). A point
   already inside the margin is tested against ``radius_m + safety_margin_m / 2`` instead, so
   the robot can move along or out of the margin but never into its inner half.
4. **Admissible velocities** ``V_a``: the robot, after driving ``(v, w)`` for one control
   period, can still stop on the same arc before the contact:
   ``v dt + v t_stop / 2 <= dist(v, w)`` with ``t_stop = max(|v|/a_v, |w|/a_w)`` (braking both
   at full deceleration along constant curvature). For ``w = 0`` this is Fox's
   ``v <= sqrt(2 dist a_v)`` (plus the one-period delay).
5. **Objective** over ``V_r = V_s & V_d & V_a``:
   ``G(v, w) = alpha heading + beta dist + gamma vel``, each term divided by its maximum over
   ``V_r`` (so each lies in ``[0, 1]``). ``heading = pi - |theta_err|`` where ``theta_err`` is the
   angle between the robot's predicted heading after ``sim_time_s`` on the arc and the direction
   from that predicted position to the target (the prediction stops early when the arc would
   carry the robot further than the target is away); ``vel = v``. The ``dist`` *term* credits
   only the forward-going quarter turn of the arc, ``min(dist, dist_cap, |v/w| pi/2)``, so that
   tight loops that never leave the spot, and turning in place, do not count as free space
   (without it the objective prefers circling on the spot near obstacles). While heading for
   the goal the credit is also capped at the goal distance ``d_goal``: free space beyond the
   goal is worth nothing (without it a wall just behind the goal makes every arc that turns
   away from the wall score better than the one onto the goal, and the robot circles the goal
   until the time limit, issue #14).
6. **Recovery**: when ``V_r`` is empty the robot stops and turns in place towards the target
   (``mode = "no_admissible"``); when the distance to the target has not shrunk by
   ``progress_m`` for ``stuck_time_s`` the heading term is dropped (``alpha = 0``) for
   ``recovery_time_s`` so the robot explores the most open, fastest arcs
   (``mode = "recover"``). A scan with too few valid beams stops the robot
   (``mode = "invalid_scan"``, ``telemetry["reason"]`` says why).

7. **Moving obstacles** (``predict_obstacles``): a :class:`ftnav.perception.tracking.Tracker`
   runs on the robot's own laser and pose estimate (with the scenario's known map when it has
   one) and predicts the moving obstacles ``(T, M, 3)`` over ``predict_horizon_s``. Each arc's
   footprint (the disc of ``radius_m + safety_margin_m``) is rolled out at the same times; its
   smallest predicted gap ``g`` to any obstacle adds ``delta * clip(g / dynamic_clearance_m,
   0, 1)`` to ``G``, and an arc predicted to overlap (``g < 0``) ranks below every arc that
   stays clear. Without a moving track nothing changes.

Near the goal the speed limit is lowered to ``sqrt(2 a_v goal_brake_fraction d_goal)`` so the
robot can stop on it; within the goal tolerance it returns ``Command.stop("goal")``.

Exact footprint (``exact_footprint``; on by default for a polygon footprint, issue #16)
----------------------------------------------------------------------------------------
With the disc of a polygon's circumscribed radius (the Jackal: 0.309 m, 0.62 m across, in
passages that leave 2-3 cm beside its 0.416 m width) every nearby return was "inside the
margin", where steps 3-4 let any motion not towards a point pass: on BARN the robot swung its
body into cylinders while turning (71 % of runs collided), and the recovery's full-rate turns
were sent while it still coasted. With the exact check, steps 3, 4 and 6 become:

* **Admissibility** is judged by :class:`ftnav.control.shield.Shield`, the braking shield of the
  reactive navigators (no second copy of its kernels): from the *modelled* wheel speeds (the
  window is centred on them, not on the last command), the sample ``(v, w)`` is held for one
  control period and then both wheels brake to 0 at the wheel acceleration limit, every
  physics step of it with the footprint's convex hull against the laser returns and the
  remembered returns of the blind sector; it is admissible when that rollout keeps
  :meth:`Shield.threshold` (``exact_margin_m``, or, where the robot already is nearer, no nearer
  than stopping, never below ``exact_floor_m``). Fox's ``v <= sqrt(2 dist a_v)`` is the straight
  special case. The samples are checked lazily, best ``G`` first, and the first admissible one
  is driven (``G``'s terms are then normalised over the whole feasible window, not ``V_r``).
* **Noise.** The check takes the minimum distance over hundreds of returns, which independent
  range noise (0.01 m in BARN) pushes 2-3 standard deviations inside the true surface: ranges
  are median-filtered over ``exact_smoothing_beams`` neighbouring beams on smooth surfaces
  (:func:`smoothed_scan_points`) and averaged over the scans while the robot stands still
  (``exact_average_scans``).
* **Scoring.** The clearance *term* uses the polygon's inscribed disc (how far the body's core
  gets along the arc); it only ranks, the check above decides.
* **Recovery.** No admissible sample: turn in place towards the target at the first of 1, 1/2,
  1/4 of the rate the check passes, else brake (the continuation of a checked rollout). Wedged
  (no 0.05 m nor 0.3 rad of motion for ``backout_after_s``): back out straight
  (``backout_dist_m``, checked with the strip behind the body the trail has not covered as
  obstacles), then explore without the heading term; the wedge point is remembered and arcs
  ending near it rank lower (``wedge_penalty``). ``no_progress_timeout_s`` (BARN: 20 s) ends a
  run that no longer gains on the goal as ``stuck``.

A circle footprint keeps the disc test (exact for it), and the batched DWA
(:mod:`ftnav.control.batched`), which has only the disc test, refuses the exact check.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ftnav.config import FiniteFloat, NonNegFloat, PosFloat, config_dataclass
from ftnav.control.base import Command, NavContext, Observation, ProgressWatch, goal_stop_tolerance
from ftnav.control.goto import saturate_wheels, validate_waypoints
from ftnav.control.shield import Shield, ShieldConfig, rollout_clearances
from ftnav.geometry import angle_diff, to_local, wrap_to_pi
from ftnav.perception.tracking import Tracker, TrackerConfig
from ftnav.robot.diffdrive import wheels_to_twist
from ftnav.sensors.types import LaserScan

__all__ = [
    "DWAConfig",
    "DWANavigator",
    "arc_contact_distance",
    "arc_contact_distance_ref",
    "scan_to_points",
    "smoothed_scan_points",
]

_SRC = "navigator dwa"
_AtLeastTwo = Annotated[int, Field(ge=2)]
_UnitInterval = Annotated[float, Field(ge=0, le=1, allow_inf_nan=False)]
_STRAIGHT = 1e-9  # |w| <= _STRAIGHT * |v|: the arc is a straight line (radius > 1e9 m)
_TWO_PI = 2.0 * np.pi
_OVERLAP_PENALTY = 10.0  # larger than any sum of the normalised terms
_EXACT_CHUNKS = (4, 16, 64, 1 << 30)  # samples per exact-check kernel call, in the order of G


@config_dataclass
class DWAConfig:
    """Parameters of the Dynamic Window Approach.

    Attributes
    ----------
    v_min_mps : float
        Lowest forward speed sampled (m/s); negative allows reversing.
    v_max_mps, w_max_radps : float or None
        Speed limits (m/s, rad/s); None takes the robot's (``min(context.v_max_mps,
        v_wheel_max)`` and ``2 v_wheel_max / b``).
    a_v_mps2, a_w_radps2 : float or None
        Linear / angular acceleration (also braking deceleration); None derives them from the
        wheel acceleration ``a_wheel``: ``a_v = a_wheel``, ``a_w = 2 a_wheel / b``.
    n_v, n_w : int
        Velocity resolution: samples of ``v`` and ``w`` across the dynamic window.
    sim_time_s : float
        Horizon of the heading prediction (s).
    dt_s : float or None
        Period over which the window is reachable (s); None uses the control period.
    alpha, beta, gamma : float
        Weights of the heading, clearance and velocity terms of ``G(v, w)``.
    safety_margin_m : float
        Added to the robot radius when inflating the obstacle points (m).
    dist_cap_m : float
        Clearance beyond this arc length counts as free (m).
    waypoint_tolerance_m : float
        Intermediate waypoints count as reached within this distance (m).
    goal_tolerance_m : float or None
        Stop within this distance of the goal (m); None uses half the scenario's tolerance.
    goal_brake_fraction : float
        Fraction of ``a_v`` used to plan the stop on the goal.
    min_valid_fraction : float
        Below this fraction of valid beams the scan is not trusted and the robot stops.
    stuck_time_s, progress_m, recovery_time_s : float
        No-progress detection and the duration of the heading-free recovery.
    use_measured_velocity : bool
        Centre the window on the encoder twist (True) or on the last command (False).
    predict_obstacles : bool
        Track moving obstacles with :class:`ftnav.perception.tracking.Tracker` on the robot's own
        laser and penalise arcs whose footprint is predicted to overlap them.
    predict_horizon_s, predict_dt_s : float
        Horizon and time step of that prediction (s).
    delta : float
        Weight of the predicted clearance to moving obstacles in ``G(v, w)``.
    dynamic_clearance_m : float
        Predicted clearance (m) beyond which a moving obstacle costs nothing.
    exact_footprint : bool or None
        Judge admissibility with the robot's true footprint (module docstring, "Exact
        footprint"): every sample's rollout (held for one period from the modelled wheel
        speeds, then braked to a stop at the wheels' acceleration limit) must keep
        ``exact_margin_m`` between the footprint and every laser return and remembered return
        (:class:`ftnav.control.shield.Shield`). None (default): on for a polygon footprint, off
        for a circle (whose disc test is already exact; the batched DWA stays equal to it).
    exact_margin_m : float
        Clearance (m) the exact check keeps (the shield's ``margin_m``).
    exact_floor_m : float
        Smallest clearance (m) an accepted rollout keeps when the robot is already within
        ``exact_margin_m`` (the shield's ``floor_m``).
    exact_smoothing_beams : int
        The exact check uses the ranges median-filtered over this many neighbouring beams on
        smooth surfaces (:func:`smoothed_scan_points`; < 3: the raw returns). The check is against
        the smallest distance to hundreds of returns, so independent range noise (0.01 m in BARN)
        biases it low by two to three standard deviations, which alone closed passages a few
        centimetres wider than the robot.
    wedge_penalty, wedge_radius_m, wedge_ahead_m : float
        With the exact check: the point ``wedge_ahead_m`` (m) ahead of the base where the robot
        was wedged is remembered; a sample whose heading-prediction endpoint lies within
        ``wedge_radius_m`` (m) of one loses up to ``wedge_penalty`` of ``G`` (linearly, full at the
        point), so after backing out it does not drive straight back into the same pocket.
    no_progress_timeout_s : float or None
        End the run as ``stuck`` (``Command.stop("abort:stuck: ...")``) when the distance to the
        goal has not fallen ``no_progress_distance_m`` below its best for this long (s); None
        (default): never (the simulator's own stand-still window still applies).
    no_progress_distance_m : float
        See ``no_progress_timeout_s`` (m).
    exact_average_scans : int
        While the robot stands still the exact check averages each beam's range over up to this
        many scans (:meth:`DWANavigator._averaged_scan`; 1: off).
    backout_after_s, backout_dist_m, backout_speed_mps : float
        With the exact check: when the robot has not moved ``0.05 m`` nor turned ``0.3 rad``
        for ``backout_after_s`` (s) (wedged nose first against obstacles it can neither pass
        nor turn beside), it backs out straight at up to ``backout_speed_mps`` (m/s) for
        ``backout_dist_m`` (m), each command checked with the strip behind the body that its
        trail has not covered counted as obstacles (:meth:`Shield.filter_back`), then explores
        for ``recovery_time_s`` without the heading term.
    """

    v_min_mps: FiniteFloat = 0.0
    v_max_mps: PosFloat | None = None
    w_max_radps: PosFloat | None = None
    a_v_mps2: PosFloat | None = None
    a_w_radps2: PosFloat | None = None
    n_v: _AtLeastTwo = 21
    n_w: _AtLeastTwo = 21
    sim_time_s: PosFloat = 1.0
    dt_s: PosFloat | None = None
    alpha: NonNegFloat = 0.8
    beta: NonNegFloat = 0.5
    gamma: NonNegFloat = 0.3
    safety_margin_m: NonNegFloat = 0.03
    dist_cap_m: PosFloat = 2.0
    waypoint_tolerance_m: PosFloat = 0.3
    goal_tolerance_m: PosFloat | None = None
    goal_brake_fraction: PosFloat = 0.5
    min_valid_fraction: _UnitInterval = 0.5
    stuck_time_s: PosFloat = 8.0
    progress_m: PosFloat = 0.1
    recovery_time_s: PosFloat = 4.0
    use_measured_velocity: bool = False
    predict_obstacles: bool = True
    predict_horizon_s: PosFloat = 2.0
    predict_dt_s: PosFloat = 0.1
    delta: NonNegFloat = 0.5
    dynamic_clearance_m: PosFloat = 0.5
    exact_footprint: bool | None = None
    exact_margin_m: NonNegFloat = 0.02
    exact_floor_m: NonNegFloat = 0.005
    exact_smoothing_beams: Annotated[int, Field(ge=0)] = 5
    exact_average_scans: Annotated[int, Field(ge=1)] = 20
    no_progress_timeout_s: PosFloat | None = None
    no_progress_distance_m: PosFloat = 0.3
    backout_after_s: PosFloat = 1.5
    wedge_penalty: NonNegFloat = 1.5
    wedge_radius_m: PosFloat = 0.6
    wedge_ahead_m: NonNegFloat = 0.3
    backout_dist_m: PosFloat = 0.3
    backout_speed_mps: PosFloat = 0.3

    def __post_init__(self) -> None:
        if self.v_max_mps is not None and self.v_min_mps > self.v_max_mps:
            raise ValueError(f"{_SRC}: v_min_mps must be <= v_max_mps")


# --------------------------------------------------------------------------- numerics


def scan_to_points(scan: LaserScan) -> tuple[NDArray[np.float64], int]:
    """Obstacle points ``(P, 2)`` in the robot frame (m) from a scan, and the valid-beam count.

    A beam is valid when its range is finite, ``>= 0`` and ``>= range_min_m``; valid beams that
    are ``no_return`` (or beyond ``range_max_m``) give no point. The sensor origin is
    ``mount_x_m`` ahead of the reference point.

    >>> s = LaserScan(np.array([1.0, np.nan, 4.0]), np.array([0.0, 0.5, 1.0]),
    ...               np.array([False, False, True]), 0.02, 4.0, mount_x_m=0.1)
    >>> pts, n_valid = scan_to_points(s)
    >>> pts.round(3).tolist(), n_valid
    ([[1.1, 0.0]], 2)
    """
    r = np.asarray(scan.ranges_m, dtype=float).ravel()
    a = np.asarray(scan.angles_rad, dtype=float).ravel()
    nr = np.asarray(scan.no_return, dtype=bool).ravel()
    if a.shape != r.shape or nr.shape != r.shape:
        return np.zeros((0, 2)), 0
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & np.isfinite(a) & (r >= max(float(scan.range_min_m), 0.0))
        hit = valid & ~nr & (r <= float(scan.range_max_m))
    rh, ah = r[hit], a[hit]
    mx = float(scan.mount_x_m) if np.isfinite(scan.mount_x_m) else 0.0
    pts = np.column_stack([mx + rh * np.cos(ah), rh * np.sin(ah)])
    return pts, int(np.count_nonzero(valid))


def smoothed_scan_points(scan: LaserScan, window: int = 5, max_spread_m: float = 0.05) -> NDArray[np.float64]:
    """The returns ``(P, 2)`` (robot frame, m) as :func:`scan_to_points` gives them, each range
    replaced by the median of the ``window`` beams centred on it when all of them are returns
    within ``max_spread_m`` of each other (a smooth surface: the laser's independent range
    noise shrinks about ``sqrt(window)``-fold and the geometry is kept, since a median of a
    monotone run of ranges is its middle one); beams next to an edge, a gap or a no-return keep
    their raw range, so no object loses its outline.

    >>> s = LaserScan(np.array([1.0, 1.1, 0.9, 1.0, 1.0, 3.0]), np.linspace(-0.05, 0.05, 6),
    ...               np.zeros(6, bool), 0.02, 4.0)
    >>> p = smoothed_scan_points(s, 3, 0.25)
    >>> np.hypot(p[:, 0], p[:, 1]).round(3).tolist()  # the 3 m return is an edge: kept raw
    [1.0, 1.0, 1.0, 1.0, 1.0, 3.0]
    """
    r = np.asarray(scan.ranges_m, dtype=float).ravel()
    a = np.asarray(scan.angles_rad, dtype=float).ravel()
    nr = np.asarray(scan.no_return, dtype=bool).ravel()
    if a.shape != r.shape or nr.shape != r.shape or window < 3 or r.size < window:
        return scan_to_points(scan)[0]
    with np.errstate(invalid="ignore"):
        hit = (np.isfinite(r) & np.isfinite(a) & (r >= max(float(scan.range_min_m), 0.0)) & ~nr
               & (r <= float(scan.range_max_m)))
    h = window // 2
    rw = np.lib.stride_tricks.sliding_window_view(np.where(hit, r, np.nan), 2 * h + 1)  # (n - 2h, 2h+1)
    with np.errstate(invalid="ignore"):
        ok = np.all(np.isfinite(rw), axis=1)
        ok &= (np.max(np.where(ok[:, None], rw, 0.0), axis=1) - np.min(np.where(ok[:, None], rw, 0.0), axis=1)
               <= max_spread_m)
    med = np.median(np.where(ok[:, None], rw, 0.0), axis=1)
    rs = r.copy()
    mid = np.arange(h, r.size - h)
    rs[mid[ok]] = med[ok]
    rh, ah = rs[hit], a[hit]
    mx = float(scan.mount_x_m) if np.isfinite(scan.mount_x_m) else 0.0
    return np.column_stack([mx + rh * np.cos(ah), rh * np.sin(ah)])


@njit(cache=True, error_model="numpy")
def _contact_one(v: float, w: float, px: float, py: float, radius: float, hard: float) -> float:
    """Arc length to first contact of one point (inf when never); see arc_contact_distance."""
    if v == 0.0:
        return np.inf
    if v < 0.0:  # reversing on (v, w) == driving forward on (-v, -w) with x mirrored
        px = -px
        w = -w
        v = -v
    if w < 0.0:  # right turn == left turn with y mirrored
        py = -py
        w = -w
    d0 = px * px + py * py
    if d0 <= radius * radius:  # inside the margin already: only the hard radius counts
        radius = hard
        if d0 <= hard * hard:  # overlapping: blocked only when moving towards it
            return 0.0 if px > 0.0 else np.inf
    r2 = radius * radius
    if w <= _STRAIGHT * v:
        if abs(py) > radius:
            return np.inf
        s = px - np.sqrt(r2 - py * py)
        return s if s >= 0.0 else np.inf
    rho = v / w  # turning radius, centre at (0, rho)
    qy = py - rho
    e = px * px + py * py - 2.0 * py * rho  # d^2 - rho^2, without cancellation
    d = np.sqrt(px * px + qy * qy)
    delta = e / (d + rho)  # d - rho
    if abs(delta) > radius:
        return np.inf
    # half-angle h of the arc within `radius` of the point: sin^2(h/2) = (R^2 - delta^2)/(4 rho d)
    s2 = (r2 - delta * delta) / (4.0 * rho * d)
    s2 = min(max(s2, 0.0), 1.0)
    h = 2.0 * np.arcsin(np.sqrt(s2))
    beta = np.arctan2(qy, px)  # robot starts at polar angle -pi/2 about the centre
    phi = beta - h + 0.5 * np.pi
    phi = phi - _TWO_PI * np.floor(phi / _TWO_PI)
    return rho * phi


@njit(cache=True, error_model="numpy")
def _arc_contact_kernel(v, w, px, py, r0, radius, hard, cap):  # pragma: no cover - compiled
    """Min over points of _contact_one for every sample; ``cap`` is ``(S,)``.

    Points are sorted by their range ``r0``; the arc length to touch a point is at least
    ``r0 - radius``, so the scan over points stops once that bound passes the best so far.
    A squared-distance band test rejects points that the arc's swept annulus never reaches
    before the exact (sqrt/arcsin) evaluation.
    """
    n = v.shape[0]
    rmax = max(radius, hard)
    band = rmax * rmax
    out = np.empty(n)
    for i in range(n):
        best = cap[i]
        vi = v[i]
        wi = w[i]
        if vi == 0.0:
            out[i] = best
            continue
        sx = 1.0
        if vi < 0.0:
            sx = -1.0
            vi = -vi
            wi = -wi
        sy = 1.0
        if wi < 0.0:
            sy = -1.0
            wi = -wi
        curved = wi > _STRAIGHT * vi
        rho = vi / wi if curved else 0.0
        lo = rho - rmax
        lo2 = lo * lo if lo > 0.0 else 0.0
        hi2 = (rho + rmax) * (rho + rmax)
        for j in range(px.shape[0]):
            if r0[j] - rmax >= best:  # points sorted by r0: none further can be nearer
                break
            x = sx * px[j]
            y = sy * py[j]
            if r0[j] * r0[j] > band:  # cheap rejection of points the swept band never reaches
                if curved:
                    d2 = x * x + (y - rho) * (y - rho)
                    if d2 > hi2 or d2 < lo2:
                        continue
                elif y > rmax or y < -rmax or x <= 0.0:
                    continue
            s = _contact_one(vi, wi, x, y, radius, hard)
            if s < best:
                best = s
        out[i] = best
    return out


def arc_contact_distance(v_mps: ArrayLike, w_radps: ArrayLike, points_xy_m: ArrayLike,
                         radius_m: float, cap_m: ArrayLike,
                         hard_radius_m: float | None = None) -> NDArray[np.float64]:
    """Arc length (m) each ``(v, w)`` travels before the disc of ``radius_m`` touches a point.

    The robot starts at the origin facing +x and moves on the circle of curvature ``w / v``
    (a line when ``w = 0``, backwards when ``v < 0``). ``v_mps``, ``w_radps`` are ``(S,)``,
    ``points_xy_m`` ``(P, 2)`` in the robot frame; ``cap_m`` is a scalar or ``(S,)``.
    Returns ``(S,)``, ``min(contact, cap_m)``;
    turning in place (``v = 0``) never touches. A point already inside the disc of
    ``radius_m`` (the robot inflated by a safety margin) is tested against the smaller
    ``hard_radius_m`` (the bare footprint; default ``radius_m``) so the robot can leave the
    margin; a point inside the hard disc blocks any motion towards it (``0``) and none away
    from it. Numba kernel; reference:
    :func:`arc_contact_distance_ref`.

    >>> pts = [[2.0, 0.0], [1.0, 1.0]]
    >>> arc_contact_distance([1.0, 1.0, 0.0], [0.0, 1.0, 1.0], pts, 0.5, 10.0).round(4)
    array([ 1.5   ,  1.0654, 10.    ])
    """
    v = np.ascontiguousarray(np.asarray(v_mps, dtype=float).ravel())
    w = np.ascontiguousarray(np.asarray(w_radps, dtype=float).ravel())
    if v.shape != w.shape:
        raise ValueError(f"v and w must have the same shape, got {v.shape} and {w.shape}")
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    r0 = np.hypot(p[:, 0], p[:, 1])
    order = np.argsort(r0, kind="stable")
    px = np.ascontiguousarray(p[order, 0])
    py = np.ascontiguousarray(p[order, 1])
    hard = float(radius_m if hard_radius_m is None else hard_radius_m)
    cap = np.ascontiguousarray(np.broadcast_to(np.asarray(cap_m, dtype=float), v.shape))
    return _arc_contact_kernel(v, w, px, py, np.ascontiguousarray(r0[order]),
                               float(radius_m), hard, cap)


def arc_contact_distance_ref(v_mps: ArrayLike, w_radps: ArrayLike, points_xy_m: ArrayLike,
                             radius_m: float, cap_m: ArrayLike,
                             hard_radius_m: float | None = None) -> NDArray[np.float64]:
    """Plain numpy reference of :func:`arc_contact_distance` (all ``S x P`` pairs at once).

    >>> arc_contact_distance_ref([1.0], [1.0], [[2.0, 0.0], [1.0, 1.0]], 0.5, 10.0).round(4)
    array([1.0654])
    """
    v = np.asarray(v_mps, dtype=float).ravel()[:, None]
    w = np.asarray(w_radps, dtype=float).ravel()[:, None]
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    px = np.broadcast_to(p[None, :, 0], (v.shape[0], p.shape[0])).copy()
    py = np.broadcast_to(p[None, :, 1], (v.shape[0], p.shape[0])).copy()
    back = v < 0
    px = np.where(back, -px, px)
    w = np.where(back, -w, w)
    v = np.abs(v)
    py = np.where(w < 0, -py, py)
    w = np.abs(w)
    d0 = px**2 + py**2
    hard = float(radius_m if hard_radius_m is None else hard_radius_m)
    R = np.where(d0 <= float(radius_m) ** 2, hard, float(radius_m))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inside = d0 <= R * R
        straight = w <= _STRAIGHT * v
        s_line = np.where(np.abs(py) <= R, px - np.sqrt(np.maximum(R * R - py**2, 0.0)), np.inf)
        s_line = np.where(s_line >= 0, s_line, np.inf)
        rho = np.where(straight, 1.0, v / np.where(w > 0, w, 1.0))
        qy = py - rho
        e = px**2 + py**2 - 2.0 * py * rho
        d = np.sqrt(px**2 + qy**2)
        delta = e / (d + rho)
        s2 = np.clip((R * R - delta**2) / (4.0 * rho * d), 0.0, 1.0)
        h = 2.0 * np.arcsin(np.sqrt(s2))
        phi = np.mod(np.arctan2(qy, px) - h + 0.5 * np.pi, _TWO_PI)
        s_arc = np.where(np.abs(delta) <= R, rho * phi, np.inf)
    s = np.where(straight, s_line, s_arc)
    s = np.where(inside, np.where(px > 0, 0.0, np.inf), s)
    s = np.where(v == 0, np.inf, s)
    out = np.min(s, axis=1, initial=np.inf) if p.shape[0] else np.full(v.shape[0], np.inf)
    return np.minimum(out, np.asarray(cap_m, dtype=float))


def _arc_endpoints(v: NDArray[np.float64], w: NDArray[np.float64],
                   t_s: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses ``(S, 3)`` reached from the origin after ``t_s`` ``(S,)`` at ``(v, w)`` ``(S,)``.

    The same exact arcs as :func:`ftnav.robot.diffdrive.integrate_arc`, with one horizon per
    sample (heading not wrapped).

    >>> _arc_endpoints(np.array([1.0]), np.array([np.pi / 2]), np.array([1.0])).round(6)
    array([[0.63662 , 0.63662 , 1.570796]])
    """
    dth = w * t_s
    small = np.abs(dth) < 1e-6
    safe = np.where(small, 1.0, dth)
    sx = np.where(small, 1.0 - dth**2 / 6.0, np.sin(safe) / safe)
    cy = np.where(small, dth / 2.0 - dth**3 / 24.0, (1.0 - np.cos(safe)) / safe)
    d = v * t_s
    return np.column_stack([d * sx, d * cy, dth])


def _normalise(x: NDArray[np.float64], mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """``x / max(x[mask])`` (0 where the max is not positive)."""
    m = float(np.max(x[mask])) if np.any(mask) else 0.0
    return x / m if m > 0 else np.zeros_like(x)


# --------------------------------------------------------------------------- navigator


class DWANavigator:
    """Dynamic Window Approach local planner driven by the laser (module docstring).

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig
    >>> lc = LaserConfig(n_beams=5)
    >>> ctx = NavContext(preset("qbot2"), lc, None, 0.1, np.array([[3.0, 0.0]]), 0.2,
    ...                  np.zeros(3), 0.5)
    >>> nav = DWANavigator()
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> scan = LaserScan(np.full(5, 4.0), lc.angles_rad, np.ones(5, bool), 0.02, 4.0)
    >>> cmd = nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan))
    >>> round(cmd.v_mps, 3), round(cmd.w_radps, 3), cmd.mode
    (0.2, 0.0, 'dwa')
    """

    def __init__(self, config: DWAConfig | None = None) -> None:
        self.config = config if config is not None else DWAConfig()
        self.telemetry: dict[str, Any] = {}
        self.context_: NavContext | None = None
        self.waypoints_: NDArray[np.float64] = np.zeros((1, 2))
        self.index_: int = 0

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Take limits and task from ``context``; ``rng`` is unused (DWA is deterministic)."""
        cfg = self.config
        rb = context.robot
        self.context_ = context
        self.v_max_ = float(min(context.v_max_mps, rb.v_wheel_max_mps,
                                cfg.v_max_mps if cfg.v_max_mps is not None else np.inf))
        self.v_min_ = float(max(cfg.v_min_mps, -rb.v_wheel_max_mps))
        self.w_max_ = float(min(rb.w_max_radps,
                                cfg.w_max_radps if cfg.w_max_radps is not None else np.inf))
        a_wheel = rb.a_wheel_max_mps2 if np.isfinite(rb.a_wheel_max_mps2) else 1e3
        self.a_v_ = float(cfg.a_v_mps2 if cfg.a_v_mps2 is not None else a_wheel)
        self.a_w_ = float(cfg.a_w_radps2 if cfg.a_w_radps2 is not None
                          else 2.0 * a_wheel / rb.wheel_base_m)
        self.dt_ = float(cfg.dt_s if cfg.dt_s is not None else context.control_dt_s)
        self.goal_tol_ = goal_stop_tolerance(cfg.goal_tolerance_m, context)
        fp = rb.footprint
        polygon = fp is not None and not fp.is_circle
        exact = bool(cfg.exact_footprint) if cfg.exact_footprint is not None else polygon
        # the disc of the objective's clearance term: with the exact check (which alone decides
        # admissibility) a polygon's inscribed disc, how far the body's core gets along the arc
        r_disc = float(fp.inscribed_radius_m) if exact and polygon and fp is not None else float(rb.radius_m)
        self.radius_ = r_disc + float(cfg.safety_margin_m)
        # inside the margin only its inner half counts, which keeps a reserve for the laser's
        # angular sampling (the true surface bulges between beams) and for small noise
        self.hard_radius_ = r_disc + 0.5 * float(cfg.safety_margin_m)
        self.shield_: Shield | None = None
        self.fov_half_rad_ = np.pi
        if exact:
            self.shield_ = Shield(rb, float(context.control_dt_s),
                                  ShieldConfig(margin_m=cfg.exact_margin_m,
                                               floor_m=min(cfg.exact_floor_m, cfg.exact_margin_m)))
            if context.laser is not None:
                self.fov_half_rad_ = 0.5 * float(context.laser.fov_rad)
        self.last_cmd_ = (0.0, 0.0)
        self.best_dist_ = np.inf
        self.t_best_ = -np.inf
        self.recover_until_ = -np.inf
        self.anchor_: tuple[float, float, float, float] | None = None  # (t, x, y, heading)
        self.avg_: dict[str, Any] | None = None
        self.wedges_: list[tuple[float, float]] = []  # world (x, y) ahead of each wedge
        self.progress_watch_ = (ProgressWatch(cfg.no_progress_timeout_s, cfg.no_progress_distance_m)
                                if cfg.no_progress_timeout_s is not None else None)
        self.backout_from_: NDArray[np.float64] | None = None
        self.telemetry = {}
        self.tracker_: Tracker | None = None
        if cfg.predict_obstacles:
            self.tracker_ = Tracker(TrackerConfig(), context.known_map)
        self.n_pred_ = int(np.ceil(cfg.predict_horizon_s / cfg.predict_dt_s - 1e-9))
        self.set_waypoints(context.waypoints_xy_m)

    def set_waypoints(self, waypoints: ArrayLike) -> None:
        """Steer towards a new sequence of waypoints ``(K, 2)`` (m); the last is the goal."""
        self.waypoints_ = validate_waypoints(waypoints, _SRC)
        self.index_ = 0

    # -- helpers
    def _emit(self, v: float, w: float, mode: str, **extra: Any) -> Command:
        v, w = float(v), float(w)
        if self.context_ is not None:
            rb = self.context_.robot
            v, w = saturate_wheels(v, w, rb.wheel_base_m, rb.v_wheel_max_mps)
        self.last_cmd_ = (v, w)
        if self.shield_ is not None and self.context_ is not None:  # the command the wheel model follows
            half = 0.5 * float(self.context_.robot.wheel_base_m)
            self.shield_.last_cmd_ = (v - w * half, v + w * half)
        tele: dict[str, Any] = {
            "v_mps": v, "w_radps": w, "mode": mode, "reason": "",
            "heading_term": np.nan, "clearance_term": np.nan, "velocity_term": np.nan,
            "cost": np.nan, "clearance_m": np.nan, "n_admissible": 0, "n_samples": 0,
            "n_points": 0, "invalid_fraction": np.nan, "target_index": int(self.index_),
            "goal_distance_m": np.nan, "n_moving": 0, "moving_clearance_m": np.nan,
            "exact_clearance_m": np.nan, "n_checked": 0,
        }
        tele.update(extra)
        self.telemetry = tele
        return Command(v, w, mode)

    def _current_twist(self, obs: Observation) -> tuple[float, float]:
        if self.shield_ is not None and self.context_ is not None:  # the modelled wheel speeds
            v, w = wheels_to_twist(self.shield_.wheels_[0], self.shield_.wheels_[1],
                                   self.context_.robot.wheel_base_m)
            return float(v), float(w)
        if self.config.use_measured_velocity and self.context_ is not None:
            ws = np.asarray(obs.wheel_speeds_mps, dtype=float).ravel()
            if ws.shape == (2,) and np.all(np.isfinite(ws)):
                v, w = wheels_to_twist(ws[0], ws[1], self.context_.robot.wheel_base_m)
                return float(v), float(w)
        return self.last_cmd_

    def _moving_clearance(self, v: NDArray[np.float64], w: NDArray[np.float64],
                          pose: NDArray[np.float64], moving: NDArray[np.float64]) -> NDArray[np.float64]:
        """Smallest predicted gap (m) ``(S,)`` between the footprint (inflated by the safety
        margin) driving each arc ``(v, w)`` ``(S,)`` and the moving obstacles ``moving``
        ``(T, M, 3)`` (world ``[x, y, radius]`` at ``(k + 1) predict_dt_s``); negative = overlap."""
        T, M = moving.shape[0], moving.shape[1]
        tk = (np.arange(T) + 1.0) * self.config.predict_dt_s
        S = v.size
        ends = _arc_endpoints(np.repeat(v, T), np.repeat(w, T), np.tile(tk, S))  # (S*T, 3)
        rx = ends[:, 0].reshape(S, T)
        ry = ends[:, 1].reshape(S, T)
        obj = to_local(moving[:, :, :2].reshape(-1, 2), pose).reshape(T, M, 2)
        d = np.hypot(rx[:, :, None] - obj[None, :, :, 0], ry[:, :, None] - obj[None, :, :, 1])
        gap = d - moving[None, :, :, 2] - self.radius_
        return np.asarray(gap.reshape(S, -1).min(axis=1), dtype=float)

    def _turn_towards(self, bearing: float) -> float:
        """Turn rate (rad/s) towards a bearing, half the limit, left when straight ahead."""
        return (1.0 if bearing >= 0 else -1.0) * 0.5 * self.w_max_

    def _observe_exact(self, obs: Observation, pose: NDArray[np.float64]) -> None:
        """Hand this step's returns and pose estimate to the exact check (every step, so that
        its wheel model advances once per control period)."""
        if self.shield_ is None:
            return
        pts = np.zeros((0, 2))
        mount = 0.0
        p = pose if pose.shape == (3,) else np.full(3, np.nan)
        if obs.laser is not None:
            scan = self._averaged_scan(obs.laser, p)
            pts = (smoothed_scan_points(scan, self.config.exact_smoothing_beams)
                   if self.config.exact_smoothing_beams >= 3 else scan_to_points(scan)[0])
            mount = float(obs.laser.mount_x_m) if np.isfinite(obs.laser.mount_x_m) else 0.0
        t = float(obs.t_s) if np.isfinite(obs.t_s) else 0.0
        self.shield_.observe(pts, p, t, self.fov_half_rad_, mount)

    def _averaged_scan(self, scan: LaserScan, pose: NDArray[np.float64]) -> LaserScan:
        """The scan with each range averaged over the scans since the robot (pose estimate) last
        moved ``3 mm`` or turned ``5 mrad`` (at most ``exact_average_scans`` of them; beams whose
        range jumped by more than 5 cm restart): a robot standing wedged beside an obstacle
        measures the same surface again and again, and the mean's noise shrinks with their
        number (the exact check's minimum over hundreds of noisy returns otherwise sits two to
        three standard deviations inside the true surface and freezes it)."""
        n_max = self.config.exact_average_scans
        r = np.asarray(scan.ranges_m, dtype=float).ravel()
        nr = np.asarray(scan.no_return, dtype=bool).ravel()
        a = self.avg_
        still = (a is not None and n_max > 1 and np.all(np.isfinite(pose)) and a["r"].shape == r.shape
                 and np.hypot(pose[0] - a["pose"][0], pose[1] - a["pose"][1]) <= 0.003
                 and abs(angle_diff(pose[2], a["pose"][2])) <= 0.005)
        if not still:
            self.avg_ = {"pose": pose.copy(), "r": r.copy(), "n": np.ones(r.shape), "nr": nr.copy()}
            return scan
        assert a is not None
        with np.errstate(invalid="ignore"):
            same = np.isfinite(r) & np.isfinite(a["r"]) & ~nr & ~a["nr"] & (np.abs(r - a["r"]) <= 0.05)
        n = np.where(same, np.minimum(a["n"] + 1.0, float(n_max)), 1.0)
        avg = np.where(same, a["r"] + (r - a["r"]) / n, r)
        a.update(r=avg, n=n, nr=nr.copy())
        return LaserScan(avg, scan.angles_rad, scan.no_return, scan.range_min_m, scan.range_max_m, scan.mount_x_m)

    def _exact_checker(self, thr: float) -> Any:
        """``check(v (S,), w (S,)) -> (S,)``: :meth:`Shield.clearances` with ``stop_below = thr``
        for this step, the returns sorted by range once (each rollout sees only those it can
        reach)."""
        sh = self.shield_
        assert sh is not None
        rb = sh.robot
        pts = sh.points_
        rng = np.hypot(pts[:, 0], pts[:, 1])
        order = np.argsort(rng, kind="stable")
        pts, rng = np.ascontiguousarray(pts[order]), rng[order]
        half = 0.5 * float(rb.wheel_base_m)
        vmax = float(rb.v_wheel_max_mps)
        a = float(rb.a_wheel_max_mps2)
        sub = sh.config.sub_dt_s
        w0 = max(abs(sh.wheels_[0]), abs(sh.wheels_[1]))

        def check(v: NDArray[np.float64], w: NDArray[np.float64]) -> NDArray[np.float64]:
            wl = np.clip(v - w * half, -vmax, vmax)
            wr = np.clip(v + w * half, -vmax, vmax)
            vpk = np.maximum(w0, np.maximum(np.abs(wl), np.abs(wr)))
            path = vpk * (sh.control_dt_s + (vpk / a if a > 0 else 0.0) + 2.0 * sub)
            n = np.searchsorted(rng, path + sh.radius_ + max(thr, 0.0) + 1e-6, side="right")
            return rollout_clearances(pts, sh.hull_, sh.radius_, sh.wheels_[0], sh.wheels_[1], wl, wr,
                                      sh.control_dt_s, a, sub, float(rb.wheel_base_m), thr, n)

        return check

    def _exact_fallback(self, bearing: float, reason: str, base: dict[str, Any]) -> Command:
        """No admissible sample under the exact check: turn in place towards the target at the
        first of 1, 1/2, 1/4 of the recovery rate whose rollout the check passes, else stop
        (the braking that every sent command was checked with)."""
        assert self.shield_ is not None
        thr = self.shield_.threshold()
        turn = self._turn_towards(bearing)
        cands = np.array([turn, 0.5 * turn, 0.25 * turn])
        clr = self.shield_.clearances(np.zeros(3), cands, thr)
        ok = np.flatnonzero(clr >= thr)
        if ok.size:
            return self._emit(0.0, float(cands[ok[0]]), "no_admissible", reason=reason,
                              exact_clearance_m=float(clr[ok[0]]), **base)
        return self._emit(0.0, 0.0, "no_admissible", reason=reason + "; no turn in place is clear: stop",
                          **base)

    def _filter_back(self, v_back_mps: float) -> Any:
        """:meth:`Shield.filter` of the straight back-out ``(-v_back, 0)`` with the strip behind
        the body that the trail has not covered counted as obstacles, as
        :meth:`Shield.filter_back`, but without the strip's two outer rows: those lie on the
        swept band's edge (clearance 0) and a heading change of a few mrad since the trail's
        poses leaves them uncovered, which blocked every back-out of a wedged robot (an
        obstacle reaching into the band reaches the inner rows too; the remembered returns
        cover the blind sector)."""
        sh = self.shield_
        assert sh is not None and self.context_ is not None
        rb = self.context_.robot
        depth = v_back_mps * sh.control_dt_s + v_back_mps**2 / (2.0 * float(rb.a_wheel_max_mps2))
        extra = sh.uncovered_behind(depth + sh.config.margin_m + 0.02)
        half = float(np.max(np.abs(sh.hull_[:, 1]))) if sh.hull_.shape[0] else sh.radius_
        extra = extra[np.abs(extra[:, 1]) <= half - sh.config.margin_m - 0.01]
        saved = sh.points_
        sh.points_ = np.concatenate([saved, extra]) if extra.size else saved
        try:
            verdict = sh.filter(-float(v_back_mps), 0.0)
        finally:
            sh.points_ = saved
        if verdict.v_mps < 0.0 or not extra.size or not self._came_from_behind():
            return verdict
        # blocked by the uncovered strip, but the trail passes behind the robot (it turned a
        # little after driving in): that space was seen on the way in, the remembered returns cover it
        return sh.filter(-float(v_back_mps), 0.0)

    def _came_from_behind(self, older_s: float = 1.0) -> bool:
        """Whether the robot's trail (pose estimates) passes behind it: a pose at least
        ``older_s`` old lies 0.1-1.5 m behind the base, within 0.3 m of its axis (the space the
        back-out enters is where it came from, seen on the way in)."""
        sh = self.shield_
        if sh is None or len(sh.trail_) < 2:
            return False
        t, x, y, th = sh.trail_[-1]
        c, s = np.cos(th), np.sin(th)
        for tt, xx, yy, _ in sh.trail_[:-1]:
            if t - tt < older_s:
                continue
            bx, by = c * (xx - x) + s * (yy - y), -s * (xx - x) + c * (yy - y)
            if -1.5 <= bx <= -0.1 and abs(by) <= 0.3:
                return True
        return False

    def _backout(self, t: float, pose: NDArray[np.float64], base: dict[str, Any]) -> Command | None:
        """The wedge detector and back-out of the exact mode (``backout_after_s``); a command
        while backing out, else None (and a started recovery when a back-out just ended)."""
        assert self.shield_ is not None
        cfg = self.config
        a = self.anchor_
        if a is None or np.hypot(pose[0] - a[1], pose[1] - a[2]) > 0.05 or abs(angle_diff(pose[2], a[3])) > 0.3:
            self.anchor_ = a = (t, float(pose[0]), float(pose[1]), float(pose[2]))
        if self.backout_from_ is None and t - a[0] >= cfg.backout_after_s:
            self.backout_from_ = pose[:2].copy()
            c, s_ = np.cos(pose[2]), np.sin(pose[2])
            self.wedges_.append((float(pose[0] + cfg.wedge_ahead_m * c), float(pose[1] + cfg.wedge_ahead_m * s_)))
        if self.backout_from_ is None:
            return None
        if np.hypot(*(pose[:2] - self.backout_from_)) < cfg.backout_dist_m:
            verdict = self._filter_back(cfg.backout_speed_mps)
            if verdict.v_mps < 0.0:
                return self._emit(verdict.v_mps, verdict.w_radps, "backout",
                                  exact_clearance_m=float(verdict.clearance_m), **base)
        # backed out far enough, or blocked behind: explore without the heading term
        self.backout_from_ = None
        self.anchor_ = (t, float(pose[0]), float(pose[1]), float(pose[2]))
        self.recover_until_ = t + cfg.recovery_time_s
        self.best_dist_ = float(base["goal_distance_m"])
        self.t_best_ = t + cfg.recovery_time_s
        return None

    def step(self, obs: Observation) -> Command:
        if self.context_ is None:
            raise RuntimeError("DWANavigator.step() called before reset()")
        cfg = self.config
        pose = np.asarray(obs.pose, dtype=float)
        self._observe_exact(obs, pose)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            return self._emit(0.0, 0.0, "bad_pose", reason="pose estimate is not finite (3,)")
        wp = self.waypoints_
        xy = pose[:2]
        d_goal = float(np.hypot(*(wp[-1] - xy)))
        if d_goal <= self.goal_tol_:
            self.index_ = len(wp) - 1
            return self._emit(0.0, 0.0, "goal", goal_distance_m=d_goal)
        k = self.index_
        while k < len(wp) - 1 and np.hypot(*(wp[k] - xy)) < cfg.waypoint_tolerance_m:
            k += 1
        self.index_ = k
        target = wp[k]
        d_target = float(np.hypot(*(target - xy)))
        bearing = float(angle_diff(np.arctan2(target[1] - xy[1], target[0] - xy[0]), pose[2]))
        base: dict[str, Any] = {"goal_distance_m": d_goal}
        t = float(obs.t_s) if np.isfinite(obs.t_s) else 0.0
        moving = np.zeros((self.n_pred_, 0, 3))
        if self.tracker_ is not None:
            self.tracker_.update(t, pose, obs.laser)
            moving = self.tracker_.predict(self.n_pred_, cfg.predict_dt_s)
            base["n_moving"] = int(moving.shape[1])

        if obs.laser is None:
            return self._emit(0.0, 0.0, "invalid_scan", reason="no laser scan", **base)
        n_beams = int(np.asarray(obs.laser.ranges_m).size)
        pts, n_valid = scan_to_points(obs.laser)
        invalid_frac = 1.0 - n_valid / n_beams if n_beams else 1.0
        base.update(invalid_fraction=float(invalid_frac), n_points=int(pts.shape[0]))
        if n_beams == 0 or n_valid < cfg.min_valid_fraction * n_beams or n_valid == 0:
            return self._emit(0.0, 0.0, "invalid_scan",
                              reason=f"{n_beams - n_valid} of {n_beams} beams invalid "
                                     "(NaN, inf, negative or below range_min)", **base)

        pw = self.progress_watch_
        if pw is not None and pw.stalled(t, d_goal):
            return self._emit(0.0, 0.0, f"abort:stuck: the distance to the goal did not fall by "
                              f"{cfg.no_progress_distance_m:g} m in {cfg.no_progress_timeout_s:g} s "
                              f"(best {pw.best_m:.2f} m)", **base)
        # progress monitor: when stuck, drop the heading term for recovery_time_s (explore)
        if d_goal < self.best_dist_ - cfg.progress_m or not np.isfinite(self.t_best_):
            self.best_dist_ = d_goal
            self.t_best_ = t
        if t - self.t_best_ > cfg.stuck_time_s and t >= self.recover_until_:
            self.recover_until_ = t + cfg.recovery_time_s
            self.best_dist_ = d_goal
            self.t_best_ = t + cfg.recovery_time_s
        if self.shield_ is not None:
            cmd = self._backout(t, pose, base)
            if cmd is not None:
                return cmd
        recovering = t < self.recover_until_
        alpha = 0.0 if recovering else cfg.alpha
        mode = "recover" if recovering else "dwa"

        # dynamic window
        v0, w0 = self._current_twist(obs)
        dt = self.dt_
        v_cap = min(self.v_max_, float(np.sqrt(2.0 * self.a_v_ * cfg.goal_brake_fraction * d_goal)))
        v_lo = max(self.v_min_, v0 - self.a_v_ * dt)
        v_hi = min(v_cap, v0 + self.a_v_ * dt)
        if v_lo > v_hi:  # outside the limits (e.g. a fault): brake as hard as allowed
            v_lo = v_hi = float(np.clip(v0 - np.sign(v0) * self.a_v_ * dt, self.v_min_, v_cap))
        w_lo = max(-self.w_max_, w0 - self.a_w_ * dt)
        w_hi = min(self.w_max_, w0 + self.a_w_ * dt)
        if w_lo > w_hi:
            w_lo = w_hi = float(np.clip(w0 - np.sign(w0) * self.a_w_ * dt, -self.w_max_,
                                        self.w_max_))
        vv, ww = np.meshgrid(np.linspace(v_lo, v_hi, cfg.n_v), np.linspace(w_lo, w_hi, cfg.n_w),
                             indexing="ij")
        v = vv.ravel()
        w = ww.ravel()
        rb = self.context_.robot
        feasible = np.abs(v) + np.abs(w) * (0.5 * rb.wheel_base_m) <= rb.v_wheel_max_mps + 1e-9

        t_stop = np.maximum(np.abs(v) / self.a_v_, np.abs(w) / self.a_w_)
        stop_len = np.abs(v) * (dt + 0.5 * t_stop)
        # clearance credit covers only the forward-going part of the arc (a quarter turn):
        # tight loops that never leave the spot, and turning in place, are not "free space".
        # Contacts beyond max(credit, stopping length) change nothing, so the kernel stops there.
        aw = np.abs(w)
        quarter = np.divide(0.5 * np.pi * np.abs(v), aw, out=np.full(v.size, np.inf),
                            where=aw > 0)
        credit = np.minimum(quarter, cfg.dist_cap_m)
        if k == len(wp) - 1:
            # towards the goal, free space beyond the goal is worth nothing: an arc that is free
            # for d_goal earns the full credit. Without this cap a wall just behind the goal
            # makes every arc that turns away from it look better than the one onto the goal,
            # and the robot circles the goal (issue #14).
            credit = np.minimum(credit, d_goal)
        exact_clr = np.full(v.size, np.inf)
        if self.shield_ is None:
            dist = arc_contact_distance(v, w, pts, self.radius_, np.maximum(credit, stop_len),
                                        self.hard_radius_)
            admissible = feasible & (stop_len <= dist)
            norm = admissible
            n_adm = int(np.count_nonzero(admissible))
            base.update(n_samples=int(v.size), n_admissible=n_adm)
            if n_adm == 0:
                return self._emit(0.0, self._turn_towards(bearing), "no_admissible",
                                  reason="no admissible velocity in the dynamic window", **base)
        else:
            # the disc only scores; admissibility is the exact check below, in the order of G
            dist = arc_contact_distance(v, w, self.shield_.points_, self.radius_, credit,
                                        self.hard_radius_)
            admissible = feasible
            norm = feasible

        # objective G(v, w)
        # predict over sim_time_s, but no further along the arc than the target is away
        t_pred = np.minimum(cfg.sim_time_s, d_target / np.maximum(np.abs(v), 1e-9))
        pred = _arc_endpoints(v, w, t_pred)
        tl = to_local(target[None, :], pose)[0]
        err = wrap_to_pi(np.arctan2(tl[1] - pred[:, 1], tl[0] - pred[:, 0]) - pred[:, 2])
        heading = np.pi - np.abs(err)
        clear = np.minimum(dist, credit)
        vel = v - min(self.v_min_, 0.0)
        h_n = _normalise(heading, norm)
        c_n = _normalise(clear, norm)
        v_n = _normalise(vel, norm)
        g = alpha * h_n + cfg.beta * c_n + cfg.gamma * v_n
        dyn_gap = np.full(v.size, np.inf)
        if moving.shape[1] > 0:
            dyn_gap = self._moving_clearance(v, w, pose, moving)
            # any arc predicted to stay clear beats every arc predicted to overlap; among
            # the rest, more predicted clearance is better (saturating at dynamic_clearance_m)
            g = (g + cfg.delta * np.clip(dyn_gap / cfg.dynamic_clearance_m, 0.0, 1.0)
                 - np.where(dyn_gap < 0.0, _OVERLAP_PENALTY, 0.0))
        if self.shield_ is not None and self.wedges_ and cfg.wedge_penalty > 0:
            # a pocket it was wedged in once: arcs predicted to end near it rank lower
            c, s_ = np.cos(pose[2]), np.sin(pose[2])
            ex = pose[0] + c * pred[:, 0] - s_ * pred[:, 1]
            ey = pose[1] + s_ * pred[:, 0] + c * pred[:, 1]
            wz = np.asarray(self.wedges_)
            near = np.min(np.hypot(ex[:, None] - wz[None, :, 0], ey[:, None] - wz[None, :, 1]), axis=1)
            g = g - cfg.wedge_penalty * np.clip(1.0 - near / cfg.wedge_radius_m, 0.0, 1.0)
        g = np.where(admissible, g, -np.inf)
        if self.shield_ is None:
            i = int(np.argmax(g))
        else:
            # the best sample of G whose rollout the exact check passes; standing still is never
            # progress (and the turn in place towards the target that would replace it may be
            # blocked), so it is checked last
            g = np.where((v == 0.0) & (w == 0.0), np.where(feasible, -1e9, -np.inf), g)
            order = np.argsort(-g, kind="stable")[: int(np.count_nonzero(feasible))]
            thr = self.shield_.threshold()
            check = self._exact_checker(thr)
            i = -1
            n_checked = 0
            c0 = 0
            for size in _EXACT_CHUNKS:
                idx = order[c0:c0 + size]
                c0 += size
                if idx.size == 0:
                    break
                clr = check(v[idx], w[idx])
                exact_clr[idx] = clr
                ok = np.flatnonzero(clr >= thr)
                if ok.size:
                    n_checked += int(ok[0]) + 1
                    i = int(idx[ok[0]])
                    break
                n_checked += idx.size
            base.update(n_samples=int(v.size), n_admissible=int(i >= 0), n_checked=n_checked)
            if i < 0:
                return self._exact_fallback(bearing, "no admissible velocity in the dynamic window", base)
        base["moving_clearance_m"] = float(dyn_gap[i]) if np.isfinite(dyn_gap[i]) else np.nan
        if v[i] == 0.0 and w[i] == 0.0:
            # standing still is never progress: turn towards the target instead
            if self.shield_ is not None:
                return self._exact_fallback(bearing, "best admissible velocity is zero", base)
            return self._emit(0.0, self._turn_towards(bearing), "no_admissible",
                              reason="best admissible velocity is zero", **base)
        ec = float(exact_clr[i]) if np.isfinite(exact_clr[i]) else np.nan
        return self._emit(
            v[i], w[i], mode, heading_term=float(h_n[i]), clearance_term=float(c_n[i]),
            velocity_term=float(v_n[i]), cost=float(g[i]), clearance_m=float(clear[i]),
            exact_clearance_m=ec, **base)

