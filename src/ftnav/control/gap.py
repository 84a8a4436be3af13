"""The paper's geometric gap-based reactive navigator (section 2.1), navigator ``gap``.

One control step, each a pure function below (equation numbers are the paper's):

1. :func:`reference_angle` -- ``gamma_ref``, the heading error to the goal (eq. 3).
2. :func:`ftnav.sensors.sectors.sectorize` then :func:`obstacle_points` -- the sector readings
   ``(d_j, beta_j)`` (eq. 5) with ``d_j <= R_safe`` (eq. 6), as points in the reference frame.
3. :func:`cspace_circles` -- the C-obstacle of each point: a circle of radius ``R`` (+ margin)
   centred on it, in polar form ``(rho_j, phi_j)`` about the reference point (eq. 7).
4. :func:`sector_clearance` -- ``L_i``, the distance along each sector direction ``beta_i`` to
   the nearest C-obstacle boundary (eq. 8, near root).
5. :func:`occupied_sectors` and :func:`find_gaps` -- ``L_i <= R_safe`` is occupied; runs of free
   sectors are gaps, classed wide / medium / narrow by their physical opening.
6. :func:`candidates_and_costs` and :func:`select_direction` -- gap edges (and the goal direction
   when it lies in a gap) scored by eq. 9 with absolute values; wide gaps first.
7. :func:`turning_radius` -- eq. 11 through ``(L_min - d_safe2, gamma_desired)``, saturated.
8. :class:`GapNavigator` -- drives the arc ``w = v / r_c``; rotates in place (escape) when no
   sector is free or the goal is behind; flags "no progress".

Frames and signs: the local frame has ``x`` forward and ``y`` to the left, angles are positive
counter-clockwise (to the left), a positive turning radius turns left (centre on ``+y``), as in
:func:`ftnav.robot.diffdrive.turning_radius`. The reference point is the robot's footprint
centre, which is also the midpoint of the wheel axle. Every interpretation of the paper's text
is listed with its reason in ``docs/gap_navigator.md``.

:func:`safe_curvature_interval` gives, from the same sector data, the set of arc curvatures
whose swept path stays clear of the C-obstacles over a look-ahead distance (for a safety
shield around another navigator).

Changes to the paper's method (all off with ``brake_to_stop=False``, as in the paper scenarios
``paper_exp1..5`` and the DRNN's ``DATA_GAP_PARAMS``; on by default, hence in BARN and the scale
suite; see ``docs/gap_navigator.md``, "Footprint shield"):

* the C-obstacle radius ``R`` is the footprint's circumscribed radius (``RobotParams.radius_m``);
* ``brake_mode="shield"``: every command is checked by :class:`ftnav.control.shield.Shield`
  (one held control period plus full braking under the wheel acceleration limit, the whole
  footprint against every laser return and the remembered blind-sector returns); in the arc
  modes the speed is the largest safe fraction on the chosen arc, a turn in place when none is,
  a straight back-out when even that is blocked; ``brake_mode="straight"`` is the earlier cap
  (:func:`braking_speed_cap` of the straight-ahead corridor);
* ``speed_from_range``: the drive speed lets the robot stop within ``R_safe``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.config import ConfigError, config_dataclass
from ftnav.control.base import Command, NavContext, Observation, goal_stop_tolerance
from ftnav.control.shield import Shield, ShieldConfig, scan_points
from ftnav.errors import InputError
from ftnav.geometry import angle_diff, wrap_to_pi
from ftnav.robot.footprint import Footprint
from ftnav.robot.wheel_limits import scale_to_wheel_limit
from ftnav.sensors.sectors import check_scan, sector_edges, sectorize_kernel
from ftnav.sensors.types import SectorScan

__all__ = [
    "GapConfig",
    "Gaps",
    "Candidates",
    "CurvatureInterval",
    "WIDE",
    "MEDIUM",
    "NARROW",
    "reference_angle",
    "obstacle_points",
    "cspace_circles",
    "sector_clearance",
    "occupied_sectors",
    "find_gaps",
    "candidates_and_costs",
    "select_direction",
    "turning_radius",
    "free_distance_ahead",
    "braking_speed_cap",
    "arc_clearance",
    "safe_curvature_interval",
    "GapNavigator",
    "GapFrame",
    "GapGeometry",
]

WIDE, MEDIUM, NARROW = 0, 1, 2
"""Gap classes, in search order."""

_INVALID_RULES = ("free", "occupied")
_TRAP_STRATEGIES = ("commit", "follow")


@config_dataclass
class GapConfig:
    """Parameters of the gap navigator (the paper gives none of their values; see the docs).

    Attributes
    ----------
    r_safe_m : float
        ``R_safe`` (m): readings farther than this are not obstacles (eq. 6) and a sector is
        occupied when ``L_i <= R_safe``. 0.5 m, the paper's "maximum distance that the robot can
        view" of section 3.
    margin_m : float
        Added to the robot radius ``R`` (from ``NavContext.robot.radius_m``) for the C-obstacle
        circles (m). The paper: 0.
    sensor_offset_m : float or None
        Distance of the laser ahead of the reference point (m); the paper's eq. 7 uses ``R``.
        None takes the scan's own ``mount_x_m`` (what the sensor says about itself), so a
        paper-like setup mounts the laser at ``mount_x_m = R``.
    d_safe2_m : float
        Safety buffer of eq. 11 (m): the arc passes through ``(L_min - d_safe2, gamma_desired)``.
    r_large_m : float
        Saturation of the turning radius (m).
    r_min_m : float
        Below this radius the robot turns in place toward ``gamma_desired`` instead (m).
    c1, c2 : float
        Weights of eq. 9: goal direction and current heading.
    wide_factor, medium_factor : float
        A gap is wide when its opening is ``>= wide_factor`` robot diameters, medium when
        ``>= medium_factor`` diameters, narrow otherwise.
    v_mps : float or None
        Forward speed along the arc (m/s); clipped to ``NavContext.v_max_mps``. None (the
        default) drives at the scenario's ``v_max_mps``; the paper scenarios set 0.03 m/s, the
        paper's average speed.
    w_escape_radps : float
        Turn rate when rotating in place (rad/s).
    invalid_rule : {"free", "occupied"}
        A sector without any valid beam: ``"free"`` = no obstacle up to the maximum range,
        ``"occupied"`` = the sector counts as occupied (``L_i = 0``).
    rays_per_sector : int
        Directions at which ``L_i`` is evaluated per sector; 1 = the sector centre (the paper),
        ``k > 1`` = ``k`` evenly spread directions inside the sector, keeping the smallest.
    lookahead_m : float or None
        Cap of ``L_min`` when nothing is seen between ``S_0`` and ``S_desired`` (m); None =
        ``r_safe_m``.
    straight_tol_rad : float
        ``|gamma_desired|`` below this drives straight (rad).
    goal_behind_rad : float or None
        The goal is "behind" when ``|gamma_ref|`` exceeds this (rad); None = half the field of
        view (the goal is outside what the laser sees).
    escape_commit_m : float
        After an escape from a blocked front, keep the heading at which it ended as the reference
        direction (instead of the goal) for this travelled distance (m), so the robot leaves the
        trap instead of turning back into it.
    speed_modulation : bool
        Beyond the paper: scale the speed by ``(L_min - d_safe2) / (slow_down_m - d_safe2)``
        clipped to ``[v_min_frac, 1]``. Off in the paper reproduction.
    slow_down_m : float or None
        Distance at which slowing starts (m); None = ``r_safe_m``.
    v_min_frac : float
        Smallest speed fraction with speed modulation.
    no_progress_window_s : float
        Window of the no-progress detector (s).
    no_progress_min_m : float
        The distance to the current waypoint must shrink by at least this over the window (m).
    waypoint_tolerance_m : float or None
        Distance at which an intermediate waypoint counts as reached (m); None = the context's
        ``goal_tolerance_m``.
    goal_tolerance_m : float or None
        Distance to the final goal, by the pose estimate, at which the robot stops (m); None =
        half the scenario's ``goal_tolerance_m`` (:func:`ftnav.control.base.goal_stop_tolerance`,
        as for ``goto`` and ``dwa``), so that the loop's goal test on the true pose also passes
        when odometry has drifted: with the full tolerance the robot stopped on the edge of the
        circle by its estimate and a few millimetres outside it in truth, then waited for the
        time limit (paper scenario 5, noise seeds 2 and 3).
    n_sectors : int or None
        Number of sectors; None = ``LaserConfig.n_sectors`` (20 when that is 0).
    trap_strategy : {"commit", "follow"}
        What to do after a trap (beyond the paper). ``"commit"``: after an escape from
        a blocked front keep the escape heading for ``escape_commit_m``. ``"follow"`` (default;
        on 24 seeded random worlds it reached 15 goals against 9 for "commit", whose robot
        often dithered in front of an obstacle until it was stuck): contour
        the obstacle (Bug-style boundary following) from the end of a blocked-front escape, or
        from a no-progress detection, until the robot is ``follow_leave_margin_m`` closer to the
        goal than where following began and the goal direction is free.
    follow_distance_m : float
        While following, the reference direction is the tangent of the nearest obstacle point
        (perpendicular to the ray toward it, obstacle on the follow side), turned toward the
        point by ``follow_gain_radpm`` per metre that the point is farther than this from the
        reference point (m), clipped to ``+-follow_angle_rad``. With no point in view (the
        obstacle ended: a convex corner) the reference is ``side * follow_angle_rad``, an arc
        toward the obstacle's side that finds it again.
    follow_gain_radpm : float
        Gain of the distance correction (rad per m).
    follow_angle_rad : float
        Bound of the distance correction (rad).
    follow_leave_margin_m : float
        Following ends once the distance to the waypoint is this much below its value when
        following began (m) and the goal direction is free.
    follow_max_m : float
        After this much travel while following without leaving (m), the side is swapped and the
        reference distance renewed (a guard against circling a lone obstacle forever).
    brake_to_stop : bool
        Beyond the paper (on by default; it never binds at the paper's 0.03 m/s, see
        ``docs/gap_navigator.md``): cap the forward speed so that the robot can stop before the
        nearest laser return in its straight-ahead swept corridor, :func:`braking_speed_cap`
        with the robot's wheel acceleration limit as deceleration. Where the cap is 0 the robot
        turns in place toward the chosen direction instead of driving.
    brake_margin_m : float
        Distance kept free ahead of the footprint when braking (m).
    brake_mode : {"shield", "straight"}
        How ``brake_to_stop`` brakes (beyond the paper). ``"shield"`` (default): the footprint
        shield of :mod:`ftnav.control.shield` checks each command's one-period hold plus full
        braking, with the whole footprint on the commanded arc (not only straight ahead) against
        every laser return and the remembered returns in the blind sector; in an arc mode the
        speed is the largest safe fraction of the drive speed on the chosen arc, a turn in
        place when none is safe, and the final command is filtered (never faster than asked).
        ``"straight"``: the earlier cap, :func:`braking_speed_cap` of the straight-ahead corridor
        only (a BARN robot turning hard swept a front corner into a cylinder with it).
    shield_margin_m : float
        Clearance the shield keeps between the footprint and every return (m).
    shield_memory_s : float
        The shield also checks the returns of the last ``shield_memory_s`` seconds that are now
        outside the laser's field of view (s).
    shield_back_mps : float
        When the shield stops a command that wanted to move (no slower arc and no turn in place
        is clear: the footprint is wedged), back out straight at this speed if that is clear
        (m/s); 0 = never reverse.
    shield_back_trail : bool
        Back out only over ground the footprint has covered in the last ``shield_memory_s``
        (:meth:`ftnav.control.shield.Shield.filter_back`: the strip behind the body that no
        earlier footprint covered counts as an obstacle; the laser does not see behind). On by
        default; measured on the worlds where backing out collided without it
        (docs/gap_navigator.md), not yet on all 300.
    speed_from_range : bool
        Beyond the paper, with ``brake_mode="shield"``: the drive speed is capped so that the robot
        stops within ``R_safe`` (``v dt + v^2 / (2 a) <= R_safe - brake_margin_m``): the gap
        method reacts only to obstacles within ``R_safe``, so it must not drive faster than it
        can stop inside what it reacts to.
    """

    r_safe_m: float = 0.5
    margin_m: float = 0.0
    sensor_offset_m: float | None = None
    d_safe2_m: float = 0.05
    r_large_m: float = 5.0
    r_min_m: float = 0.02
    c1: float = 1.0
    c2: float = 0.2
    wide_factor: float = 2.0
    medium_factor: float = 1.2
    v_mps: float | None = None
    w_escape_radps: float = 0.3
    invalid_rule: Literal["free", "occupied"] = "free"
    rays_per_sector: int = 1
    lookahead_m: float | None = None
    straight_tol_rad: float = 1e-3
    goal_behind_rad: float | None = None
    escape_commit_m: float = 0.5
    speed_modulation: bool = False
    slow_down_m: float | None = None
    v_min_frac: float = 0.25
    no_progress_window_s: float = 30.0
    no_progress_min_m: float = 0.05
    waypoint_tolerance_m: float | None = None
    goal_tolerance_m: float | None = None
    n_sectors: int | None = None
    trap_strategy: Literal["commit", "follow"] = "follow"
    follow_distance_m: float = 0.35
    follow_gain_radpm: float = 2.0
    follow_angle_rad: float = math.pi / 4
    follow_leave_margin_m: float = 0.05
    follow_max_m: float = 12.0
    brake_to_stop: bool = True
    brake_margin_m: float = 0.05
    brake_mode: Literal["shield", "straight"] = "shield"
    shield_margin_m: float = 0.02
    shield_memory_s: float = 30.0
    shield_back_mps: float = 0.2
    shield_back_trail: bool = True
    speed_from_range: bool = True

    def __post_init__(self) -> None:
        def bad(name: str, reason: str) -> ConfigError:
            return ConfigError("GapConfig", name, reason)

        if self.v_mps is not None and not (np.isfinite(self.v_mps) and self.v_mps > 0):
            raise bad("v_mps", f"must be finite and > 0 (or null for the scenario's v_max_mps), got {self.v_mps}")
        for name in ("r_safe_m", "r_large_m", "w_escape_radps", "c1",
                     "no_progress_window_s"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise bad(name, f"must be finite and > 0, got {val}")
        for name in ("margin_m", "d_safe2_m", "r_min_m", "c2", "straight_tol_rad",
                     "escape_commit_m", "no_progress_min_m", "brake_margin_m", "shield_margin_m",
                     "shield_memory_s", "shield_back_mps"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise bad(name, f"must be finite and >= 0, got {val}")
        for name in ("sensor_offset_m", "lookahead_m", "goal_behind_rad", "slow_down_m",
                     "waypoint_tolerance_m", "goal_tolerance_m"):
            val = getattr(self, name)
            if val is not None and not np.isfinite(val):
                raise bad(name, f"must be finite or None, got {val}")
            if val is not None and name != "sensor_offset_m" and val <= 0:
                raise bad(name, f"must be > 0 or None, got {val}")
        if not (0 < self.medium_factor <= self.wide_factor):
            raise bad("medium_factor", "need 0 < medium_factor <= wide_factor, got "
                      f"{self.medium_factor} and {self.wide_factor}")
        if self.invalid_rule not in _INVALID_RULES:
            raise bad("invalid_rule", f"must be one of {_INVALID_RULES}, got {self.invalid_rule!r}")
        if self.rays_per_sector < 1:
            raise bad("rays_per_sector", f"must be >= 1, got {self.rays_per_sector}")
        if not (0 < self.v_min_frac <= 1):
            raise bad("v_min_frac", f"must be in (0, 1], got {self.v_min_frac}")
        if self.n_sectors is not None and self.n_sectors < 1:
            raise bad("n_sectors", f"must be >= 1 or None, got {self.n_sectors}")
        if self.r_min_m >= self.r_large_m:
            raise bad("r_min_m", "must be < r_large_m")
        if self.brake_mode not in ("shield", "straight"):
            raise bad("brake_mode", f"must be 'shield' or 'straight', got {self.brake_mode!r}")
        if self.trap_strategy not in _TRAP_STRATEGIES:
            raise bad("trap_strategy", f"must be one of {_TRAP_STRATEGIES}, got "
                      f"{self.trap_strategy!r}")
        for name in ("follow_distance_m", "follow_gain_radpm"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise bad(name, f"must be finite and >= 0, got {val}")
        if not (np.isfinite(self.follow_angle_rad) and 0 < self.follow_angle_rad <= math.pi):
            raise bad("follow_angle_rad", f"must be in (0, pi], got {self.follow_angle_rad}")
        if not (np.isfinite(self.follow_leave_margin_m) and self.follow_leave_margin_m >= 0):
            raise bad("follow_leave_margin_m", f"must be finite and >= 0, got "
                      f"{self.follow_leave_margin_m}")
        if not (np.isfinite(self.follow_max_m) and self.follow_max_m > 0):
            raise bad("follow_max_m", f"must be finite and > 0, got {self.follow_max_m}")


@dataclass(frozen=True, slots=True)
class Gaps:
    """Runs of adjacent free sectors.

    ``start``, ``end`` ``(g,)`` are the first and last sector index (inclusive, right to left),
    ``width_m`` ``(g,)`` the physical opening (m, ``inf`` when a side is open to the edge of the
    field of view), ``cls`` ``(g,)`` :data:`WIDE`, :data:`MEDIUM` or :data:`NARROW`.
    """

    start: NDArray[np.intp]
    end: NDArray[np.intp]
    width_m: NDArray[np.float64]
    cls: NDArray[np.intp]


@dataclass(frozen=True, slots=True)
class Candidates:
    """Candidate steering angles ``beta_rad`` ``(c,)`` with ``cost`` ``(c,)`` (eq. 9), the class
    ``cls`` and index ``gap`` of their gap ``(c,)``, and ``is_goal`` ``(c,)`` for the goal
    direction itself."""

    beta_rad: NDArray[np.float64]
    cost: NDArray[np.float64]
    cls: NDArray[np.intp]
    gap: NDArray[np.intp]
    is_goal: NDArray[np.bool_]


# ----------------------------------------------------------------------------- steps 1-4


def reference_angle(pose: ArrayLike, goal_xy_m: ArrayLike) -> float:
    """``gamma_ref`` (rad): bearing of the goal (eq. 3, with atan2) minus the heading, wrapped.

    >>> round(float(np.rad2deg(reference_angle([0.0, 0.0, 0.0], [1.5, -1.5]))), 6)
    -45.0
    >>> round(float(np.rad2deg(reference_angle([1.0, 1.0, np.pi / 2], [0.0, 1.0]))), 6)
    90.0
    """
    p = pose if isinstance(pose, np.ndarray) else np.asarray(pose, dtype=float)
    q = goal_xy_m if isinstance(goal_xy_m, np.ndarray) else np.asarray(goal_xy_m, dtype=float)
    x, y, th = float(p[0]), float(p[1]), float(p[2])
    gx, gy = float(q[0]), float(q[1])
    return float(wrap_to_pi(math.atan2(gy - y, gx - x) - th))


def obstacle_points(
    sectors: SectorScan, r_safe_m: float, sensor_offset_m: float
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Obstacle points (eq. 6) in the reference-point frame (eq. 7's centres).

    A valid sector reading with ``d_j <= r_safe_m`` gives the point
    ``(sensor_offset + d_j cos beta_j, d_j sin beta_j)``.

    Returns
    -------
    points_xy_m : (m, 2) array
    sector_index : (m,) int array
        The sector each point came from.

    >>> s = SectorScan(np.array([0.3, 2.0]), np.array([0.0, 0.5]), np.array([True, True]), 4.0)
    >>> obstacle_points(s, 0.5, 0.175)
    (array([[0.475, 0.   ]]), array([0]))
    """
    d = np.asarray(sectors.distances_m, dtype=float)
    b = np.asarray(sectors.bearings_rad, dtype=float)
    with np.errstate(invalid="ignore"):
        keep = np.asarray(sectors.valid, dtype=bool) & np.isfinite(d) & (d >= 0) & (d <= r_safe_m)
    idx = np.flatnonzero(keep)
    dk, bk = d[idx], b[idx]
    pts = np.column_stack([sensor_offset_m + dk * np.cos(bk), dk * np.sin(bk)])
    return pts, idx


@njit(cache=True)
def _points_kernel(d, b, valid, r_safe, offset):  # pragma: no cover
    n = d.shape[0]
    pts = np.empty((n, 2))
    rho = np.empty(n)
    phi = np.empty(n)
    m = 0
    for j in range(n):
        dj = d[j]
        if valid[j] and np.isfinite(dj) and 0.0 <= dj <= r_safe:
            x = offset + dj * np.cos(b[j])
            y = dj * np.sin(b[j])
            pts[m, 0] = x
            pts[m, 1] = y
            rho[m] = np.hypot(x, y)
            phi[m] = np.arctan2(y, x)
            m += 1
    return pts[:m].copy(), rho[:m].copy(), phi[:m].copy()


def cspace_circles(points_xy_m: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Polar centres ``(rho_j, phi_j)`` ``(m,)`` of the C-obstacle circles (eq. 7).

    The C-obstacle of a point obstacle for a disc robot of radius ``R`` is the disc of radius
    ``R`` centred on the point, so the centres are the points themselves; this returns their
    distance ``rho_j`` (m) and bearing ``phi_j`` (rad) from the reference point.

    >>> cspace_circles([[0.475, 0.0], [0.0, 1.0]])
    (array([0.475, 1.   ]), array([0.        , 1.57079633]))
    """
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    return np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0])


def sector_clearance_reference(
    directions_rad: ArrayLike,
    rho_m: ArrayLike,
    phi_rad: ArrayLike,
    radius_m: float,
    l_max_m: float = np.inf,
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``L_i`` (eq. 8), plain numpy reference of :func:`sector_clearance` (used in tests).

    Distance along each direction to the nearest C-obstacle boundary.

    For a circle ``(rho_j, phi_j)`` of radius ``R`` and direction ``beta_i`` with
    ``delta = beta_i - phi_j`` inside the span ``|delta| <= arcsin(R / rho_j)``, the ray meets
    the circle first at the near root ``rho_j cos(delta) - sqrt(R^2 - rho_j^2 sin^2(delta))``.
    When the reference point is inside or on a circle (``rho_j <= R``), every direction toward
    it (``|delta| <= pi/2``) has ``L = 0`` and the directions away from it are not blocked by
    it. ``L_i`` is the minimum over circles, ``l_max_m`` when none is hit.

    Parameters
    ----------
    directions_rad : (n,) array
    rho_m, phi_rad : (m,) arrays
        Polar centres from :func:`cspace_circles`.
    radius_m : float
        C-obstacle radius ``R`` (+ margin).
    l_max_m : float
        Value for directions that hit nothing.

    Returns
    -------
    L_m : (n,) array
    blocker : (n,) int array
        Index of the circle giving ``L_i``, -1 when none.

    >>> L, k = sector_clearance_reference(np.deg2rad([-5.0, 5.0, 45.0]), [0.475], [0.0], 0.175,
    ...                                   4.0)
    >>> L.round(4), k
    (array([0.3032, 0.3032, 4.    ]), array([ 0,  0, -1]))
    """
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    rho = np.asarray(rho_m, dtype=float).reshape(-1)
    phi = np.asarray(phi_rad, dtype=float).reshape(-1)
    n = beta.size
    if rho.size == 0:
        return np.full(n, float(l_max_m)), np.full(n, -1, dtype=np.intp)
    delta = angle_diff(beta[:, None], phi[None, :])  # (n, m)
    inside = rho <= radius_m
    half_span = np.arcsin(np.minimum(radius_m / np.maximum(rho, 1e-300), 1.0))
    hit = np.abs(delta) <= np.where(inside, np.pi / 2, half_span)[None, :]
    s = rho[None, :] * np.sin(delta)
    disc = np.maximum(radius_m * radius_m - s * s, 0.0)
    near = rho[None, :] * np.cos(delta) - np.sqrt(disc)
    near = np.where(inside[None, :], 0.0, np.maximum(near, 0.0))
    dist = np.where(hit, near, np.inf)
    k = np.argmin(dist, axis=1).astype(np.intp)
    L = dist[np.arange(n), k]
    none = ~(L <= l_max_m)  # no hit, or only beyond l_max_m
    L[none] = l_max_m
    k[none] = -1
    return L, k


@njit(cache=True)
def _clearance_kernel(beta, rho, phi, radius, l_max):  # pragma: no cover
    n = beta.shape[0]
    L = np.full(n, l_max)
    blk = np.full(n, -1, dtype=np.intp)
    two_pi = 2.0 * np.pi
    for j in range(rho.shape[0]):
        r = rho[j]
        inside = r <= radius
        if inside:
            half = np.pi / 2.0
        else:
            half = np.arcsin(min(radius / r, 1.0))
        for i in range(n):
            dl = (beta[i] - phi[j] + np.pi) % two_pi - np.pi
            if abs(dl) > half:
                continue
            if inside:
                near = 0.0
            else:
                s = r * np.sin(dl)
                near = r * np.cos(dl) - np.sqrt(max(radius * radius - s * s, 0.0))
                if near < 0.0:
                    near = 0.0
            if near > l_max:
                continue
            if blk[i] < 0 or near < L[i]:
                L[i] = near
                blk[i] = j
    return L, blk


def sector_clearance(
    directions_rad: ArrayLike,
    rho_m: ArrayLike,
    phi_rad: ArrayLike,
    radius_m: float,
    l_max_m: float = np.inf,
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``L_i`` (eq. 8): distance along each direction to the nearest C-obstacle boundary.

    Numba kernel; same contract and result as :func:`sector_clearance_reference`, whose
    docstring states the geometry. Returns ``L_m`` ``(n,)`` and ``blocker`` ``(n,)`` (index of
    the circle giving ``L_i``, -1 when none).

    >>> L, k = sector_clearance(np.deg2rad([-5.0, 5.0, 45.0]), [0.475], [0.0], 0.175, 4.0)
    >>> L.round(4), k
    (array([0.3032, 0.3032, 4.    ]), array([ 0,  0, -1]))
    """
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    rho = np.ascontiguousarray(rho_m, dtype=np.float64).reshape(-1)
    phi = np.ascontiguousarray(phi_rad, dtype=np.float64).reshape(-1)
    return _clearance_kernel(beta, rho, phi, float(radius_m), float(l_max_m))


# ----------------------------------------------------------------------------- steps 5-7


def occupied_sectors(
    L_m: ArrayLike,
    r_safe_m: float,
    valid: ArrayLike | None = None,
    invalid_rule: str = "free",
) -> NDArray[np.bool_]:
    """Occupied flags ``(n,)``: ``L_i <= R_safe``, and invalid sectors under the "occupied" rule.

    >>> occupied_sectors([0.3, 0.6, 4.0], 0.5, [True, True, False], "occupied")
    array([ True, False,  True])
    """
    L = np.asarray(L_m, dtype=float)
    occ = ~(L > r_safe_m)  # NaN counts as occupied
    if invalid_rule not in _INVALID_RULES:
        raise InputError("occupied_sectors", "invalid_rule", f"must be one of {_INVALID_RULES}")
    if valid is not None and invalid_rule == "occupied":
        occ |= ~np.asarray(valid, dtype=bool)
    return occ


def find_gaps_reference(
    occupied: ArrayLike,
    blocker_xy_m: ArrayLike,
    directions_rad: ArrayLike,
    robot_diameter_m: float,
    wide_factor: float = 2.0,
    medium_factor: float = 1.2,
    fallback_range_m: float = 0.5,
) -> Gaps:
    """Plain numpy reference of :func:`find_gaps` (used in tests).

    Groups adjacent free sectors into gaps and classifies them by their physical opening.

    The opening of a gap is the distance between the obstacle points that bound it: the
    C-obstacle centre blocking the occupied sector just right of the gap and the one just left
    of it (``blocker_xy_m``). A side at the edge of the field of view is open (``inf``). An
    occupied sector without a blocking point (invalid under the "occupied" rule, NaN in
    ``blocker_xy_m``) stands for a point at ``fallback_range_m`` along its direction.

    Parameters
    ----------
    occupied : (n,) bool array
    blocker_xy_m : (n, 2) array
        Per sector, the point that blocks it (reference frame, m); NaN rows where none.
    directions_rad : (n,) array
        Sector centre directions.
    robot_diameter_m : float
        ``2 R``; the class thresholds are ``wide_factor`` and ``medium_factor`` times it.

    >>> occ = np.array([True, False, False, True, False])
    >>> pts = np.array([[0.3, -0.2], [np.nan, np.nan], [np.nan, np.nan], [0.3, 0.3],
    ...                 [np.nan, np.nan]])
    >>> g = find_gaps_reference(occ, pts, np.deg2rad([-40.0, -20.0, 0.0, 20.0, 40.0]), 0.35)
    >>> g.start, g.end, g.width_m.round(3), g.cls
    (array([1, 4]), array([2, 4]), array([0.5, inf]), array([1, 0]))
    """
    occ = np.asarray(occupied, dtype=bool).reshape(-1)
    pts = np.asarray(blocker_xy_m, dtype=float).reshape(-1, 2)
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    n = occ.size
    free = np.concatenate([[False], ~occ, [False]]).astype(np.int8)
    edges = np.diff(free)
    start = np.flatnonzero(edges == 1).astype(np.intp)
    end = (np.flatnonzero(edges == -1) - 1).astype(np.intp)
    g = start.size
    width = np.full(g, np.inf)
    if g:
        right = start - 1
        left = end + 1
        closed = (right >= 0) & (left < n)
        if np.any(closed):
            r_i, l_i = right[closed], left[closed]
            pr, pl = pts[r_i].copy(), pts[l_i].copy()
            for p, i in ((pr, r_i), (pl, l_i)):
                miss = ~np.isfinite(p).all(axis=1)
                if np.any(miss):
                    p[miss] = fallback_range_m * np.column_stack(
                        [np.cos(beta[i[miss]]), np.sin(beta[i[miss]])]
                    )
            width[closed] = np.hypot(*(pl - pr).T)
    d = float(robot_diameter_m)
    cls = np.where(width >= wide_factor * d, WIDE, np.where(width >= medium_factor * d, MEDIUM,
                                                            NARROW)).astype(np.intp)
    return Gaps(start, end, width, cls)


@njit(cache=True)
def _gaps_kernel(occ, blk_xy, beta, diameter, wide_f, medium_f, fallback):  # pragma: no cover
    n = occ.shape[0]
    start = np.empty(n, dtype=np.intp)
    end = np.empty(n, dtype=np.intp)
    g = 0
    i = 0
    while i < n:
        if occ[i]:
            i += 1
            continue
        start[g] = i
        while i < n and not occ[i]:
            i += 1
        end[g] = i - 1
        g += 1
    width = np.full(g, np.inf)
    cls = np.empty(g, dtype=np.intp)
    for q in range(g):
        a = start[q] - 1
        b = end[q] + 1
        if a >= 0 and b < n:
            ax, ay = blk_xy[a, 0], blk_xy[a, 1]
            if not (np.isfinite(ax) and np.isfinite(ay)):
                ax, ay = fallback * np.cos(beta[a]), fallback * np.sin(beta[a])
            bx, by = blk_xy[b, 0], blk_xy[b, 1]
            if not (np.isfinite(bx) and np.isfinite(by)):
                bx, by = fallback * np.cos(beta[b]), fallback * np.sin(beta[b])
            width[q] = np.hypot(bx - ax, by - ay)
        if width[q] >= wide_f * diameter:
            cls[q] = 0
        elif width[q] >= medium_f * diameter:
            cls[q] = 1
        else:
            cls[q] = 2
    return start[:g].copy(), end[:g].copy(), width, cls


@njit(cache=True)
def _blocker_points(blk, pts):  # pragma: no cover
    """``(n, 2)`` point blocking each sector, NaN rows where ``blk < 0``."""
    out = np.full((blk.shape[0], 2), np.nan)
    for i in range(blk.shape[0]):
        if blk[i] >= 0:
            out[i, 0] = pts[blk[i], 0]
            out[i, 1] = pts[blk[i], 1]
    return out


def find_gaps(
    occupied: ArrayLike,
    blocker_xy_m: ArrayLike,
    directions_rad: ArrayLike,
    robot_diameter_m: float,
    wide_factor: float = 2.0,
    medium_factor: float = 1.2,
    fallback_range_m: float = 0.5,
) -> Gaps:
    """Group adjacent free sectors into gaps and classify them by their physical opening.

    Numba kernel; same contract and result as :func:`find_gaps_reference`. The opening of a
    gap is the distance between the obstacle points (C-obstacle centres, ``blocker_xy_m``
    ``(n, 2)``, NaN rows where none) that block the occupied sectors on either side; a side at
    the edge of the field of view is open (``inf``); an occupied sector without a point stands
    for one at ``fallback_range_m`` along its direction. Wide when the opening is
    ``>= wide_factor * robot_diameter_m``, medium when ``>= medium_factor * robot_diameter_m``,
    else narrow.

    >>> occ = np.array([True, False, False, True, False])
    >>> pts = np.array([[0.3, -0.2], [np.nan, np.nan], [np.nan, np.nan], [0.3, 0.3],
    ...                 [np.nan, np.nan]])
    >>> g = find_gaps(occ, pts, np.deg2rad([-40.0, -20.0, 0.0, 20.0, 40.0]), 0.35)
    >>> g.start, g.end, g.width_m.round(3), g.cls
    (array([1, 4]), array([2, 4]), array([0.5, inf]), array([1, 0]))
    """
    occ = np.ascontiguousarray(occupied, dtype=np.bool_).reshape(-1)
    pts = np.ascontiguousarray(blocker_xy_m, dtype=np.float64).reshape(-1, 2)
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    st, en, wd, cl = _gaps_kernel(occ, pts, beta, float(robot_diameter_m), float(wide_factor),
                                  float(medium_factor), float(fallback_range_m))
    return Gaps(st, en, wd, cl)


@njit(cache=True)
def _front_kernel(ranges, angles, range_min, range_max, n, fov, r_safe, offset, rays, k, centres, radius,
                  invalid_occupied, diameter, wide_f, medium_f):  # pragma: no cover
    """Steps 2-5 in one call, composed of the kernels above (the navigator's per-step path;
    each stage is also public and tested on its own): sectors, obstacle points and C-space
    circles, ``L_i`` (the smallest of each sector's ``k`` rays), occupied flags, gaps."""
    d, bearing, valid = sectorize_kernel(ranges, angles, range_min, range_max, n, fov)
    pts, rho, phi = _points_kernel(d, bearing, valid, r_safe, offset)
    L_all, blk_all = _clearance_kernel(rays, rho, phi, radius, range_max)
    if k > 1:
        L = np.empty(n)
        blk = np.empty(n, dtype=blk_all.dtype)
        for i in range(n):
            best = i * k
            for q in range(i * k + 1, (i + 1) * k):
                if L_all[q] < L_all[best]:
                    best = q
            L[i] = L_all[best]
            blk[i] = blk_all[best]
    else:
        L, blk = L_all, blk_all
    occ = np.empty(n, dtype=np.bool_)
    for i in range(n):
        if invalid_occupied and not valid[i]:
            L[i] = 0.0
        occ[i] = not (L[i] > r_safe) or (invalid_occupied and not valid[i])
    blk_xy = _blocker_points(blk, pts)
    st, en, wd, cl = _gaps_kernel(occ, blk_xy, centres, diameter, wide_f, medium_f, r_safe)
    return d, bearing, valid, pts, rho, phi, L, blk, occ, st, en, wd, cl


def candidates_and_costs_reference(
    gaps: Gaps,
    directions_rad: ArrayLike,
    gamma_ref_rad: float,
    c1: float = 1.0,
    c2: float = 0.2,
    goal_free: bool = False,
) -> Candidates:
    """Plain numpy reference of :func:`candidates_and_costs` (used in tests).

    Candidate steering angles and their cost ``c1 |gamma_ref - beta| + c2 |beta|`` (eq. 9).

    The candidates of a gap are its edges, taken as the centre directions of its first and last
    free sector (one candidate for a one-sector gap), and, when ``goal_free`` and ``gamma_ref``
    lies between those edges, ``gamma_ref`` itself. ``gamma_ref - beta`` is wrapped to
    ``[-pi, pi)``.

    >>> g = Gaps(np.array([1]), np.array([3]), np.array([np.inf]), np.array([WIDE]))
    >>> beta = np.deg2rad([-30.0, -10.0, 10.0, 30.0])
    >>> c = candidates_and_costs_reference(g, beta, np.deg2rad(5.0), 1.0, 0.5, goal_free=True)
    >>> np.rad2deg(c.beta_rad).round(3), np.rad2deg(c.cost).round(3), c.is_goal
    (array([-10.,  30.,   5.]), array([20. , 40. ,  2.5]), array([False, False,  True]))
    """
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    b_lo, b_hi = beta[gaps.start], beta[gaps.end]
    g = np.arange(gaps.start.size, dtype=np.intp)
    two = gaps.end != gaps.start
    cand = [b_lo, b_hi[two]]
    gap_i = [g, g[two]]
    goal = [np.zeros(g.size, bool), np.zeros(int(two.sum()), bool)]
    if goal_free:
        inside = (b_lo <= gamma_ref_rad) & (gamma_ref_rad <= b_hi)
        k = g[inside]
        cand.append(np.full(k.size, float(gamma_ref_rad)))
        gap_i.append(k)
        goal.append(np.ones(k.size, bool))
    b = np.concatenate(cand)
    gi = np.concatenate(gap_i).astype(np.intp)
    cost = c1 * np.abs(angle_diff(gamma_ref_rad, b)) + c2 * np.abs(b)
    return Candidates(b, np.asarray(cost, dtype=float).reshape(-1), gaps.cls[gi], gi,
                      np.concatenate(goal))


@njit(cache=True)
def _candidates_kernel(start, end, cls, beta, gamma_ref, c1, c2, goal_free):  # pragma: no cover
    g = start.shape[0]
    m = 2 * g + (g if goal_free else 0)
    b = np.empty(m)
    gi = np.empty(m, dtype=np.intp)
    goal = np.zeros(m, dtype=np.bool_)
    c = 0
    for q in range(g):
        b[c] = beta[start[q]]
        gi[c] = q
        c += 1
    for q in range(g):
        if end[q] != start[q]:
            b[c] = beta[end[q]]
            gi[c] = q
            c += 1
    if goal_free:
        for q in range(g):
            if beta[start[q]] <= gamma_ref <= beta[end[q]]:
                b[c] = gamma_ref
                gi[c] = q
                goal[c] = True
                c += 1
    cost = np.empty(c)
    ccls = np.empty(c, dtype=np.intp)
    for k in range(c):
        dl = (gamma_ref - b[k] + np.pi) % (2.0 * np.pi) - np.pi
        cost[k] = c1 * abs(dl) + c2 * abs(b[k])
        ccls[k] = cls[gi[k]]
    return b[:c].copy(), cost, ccls, gi[:c].copy(), goal[:c].copy()


def candidates_and_costs(
    gaps: Gaps,
    directions_rad: ArrayLike,
    gamma_ref_rad: float,
    c1: float = 1.0,
    c2: float = 0.2,
    goal_free: bool = False,
) -> Candidates:
    """Candidate steering angles and their cost ``c1 |gamma_ref - beta| + c2 |beta|`` (eq. 9).

    Numba kernel; same contract and result as :func:`candidates_and_costs_reference`. The
    candidates of a gap are the centre directions of its first and last free sector (its
    edges; one candidate for a one-sector gap), and ``gamma_ref`` itself when ``goal_free`` and
    it lies between them. ``gamma_ref - beta`` is wrapped to ``[-pi, pi)``.

    >>> g = Gaps(np.array([1]), np.array([3]), np.array([np.inf]), np.array([WIDE]))
    >>> beta = np.deg2rad([-30.0, -10.0, 10.0, 30.0])
    >>> c = candidates_and_costs(g, beta, np.deg2rad(5.0), 1.0, 0.5, goal_free=True)
    >>> np.rad2deg(c.beta_rad).round(3), np.rad2deg(c.cost).round(3), c.is_goal
    (array([-10.,  30.,   5.]), array([20. , 40. ,  2.5]), array([False, False,  True]))
    """
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    out = _candidates_kernel(
        np.ascontiguousarray(gaps.start, dtype=np.intp), np.ascontiguousarray(gaps.end, np.intp),
        np.ascontiguousarray(gaps.cls, dtype=np.intp), beta, float(gamma_ref_rad), float(c1),
        float(c2), bool(goal_free))
    return Candidates(*out)


def select_direction(candidates: Candidates) -> int:
    """Index of the chosen candidate: the cheapest within the best class present, -1 if none.

    Wide gaps are searched first, then medium, then narrow (section 2.1).

    >>> c = Candidates(np.array([0.1, 0.5]), np.array([0.0, 0.4]), np.array([NARROW, WIDE]),
    ...                np.array([0, 1]), np.array([False, False]))
    >>> select_direction(c)
    1
    """
    cls, cost = candidates.cls, candidates.cost
    if cost.size == 0:
        return -1
    best_i, best_cls, best_cost = -1, 0, math.inf
    for i in range(cost.size):  # a handful of candidates: plain loop, first of equal minima
        c, k = int(cls[i]), float(cost[i])
        if best_i < 0 or c < best_cls or (c == best_cls and k < best_cost):
            best_i, best_cls, best_cost = i, c, k
    return best_i


@njit(cache=True)
def _l_min_kernel(L, e, lo, hi, lookahead):  # pragma: no cover
    """``min(L_i)`` over the sectors whose closed interval ``[e[i], e[i + 1]]`` meets
    ``[lo, hi]`` (edges ascending), capped at ``lookahead``; NaN if one of them is NaN."""
    n = e.shape[0]
    a = 0
    while a < n and e[a] < lo:  # searchsorted(e, lo, "left")
        a += 1
    b = 0
    while b < n and e[b] <= hi:  # searchsorted(e, hi, "right")
        b += 1
    m = np.inf
    for i in range(max(a - 1, 0), min(b, L.shape[0])):
        v = L[i]
        if v != v:
            return np.nan
        if v < m:
            m = v
    return min(m, lookahead)


def turning_radius(
    gamma_desired_rad: float,
    L_m: ArrayLike,
    edges_rad: ArrayLike,
    d_safe2_m: float,
    r_large_m: float,
    lookahead_m: float = np.inf,
    straight_tol_rad: float = 1e-3,
) -> tuple[float, float]:
    """Signed turning radius ``r_c`` (eq. 11 with the safety buffer) and ``L_min``.

    ``L_min`` is the smallest ``L_i`` over the sectors between ``S_0`` and ``S_desired``: every
    sector whose closed interval ``[edges[i], edges[i+1]]`` meets the closed interval between 0
    and ``gamma_desired`` (both sectors that border the x axis when it lies on a boundary),
    capped at ``lookahead_m``. Then ``r_c = (L_min - d_safe2) / (2 sin gamma_desired)``: the arc
    tangent to the heading through the polar point ``(L_min - d_safe2, gamma_desired)``,
    positive to the left. ``|r_c|`` saturates at ``r_large_m``; ``r_c = inf`` (straight) when
    ``|gamma_desired| < straight_tol_rad``; ``r_c = 0`` (turn in place) when
    ``L_min <= d_safe2``.

    Returns
    -------
    r_c_m : float
    L_min_m : float

    >>> edges = np.deg2rad(np.arange(-100.0, 101.0, 10.0))
    >>> L = np.full(20, 4.0); L[12] = 0.8
    >>> r, lmin = turning_radius(np.deg2rad(-30.0), L, edges, 0.05, 10.0, lookahead_m=1.0)
    >>> round(r, 6), lmin
    (-0.95, 1.0)
    >>> r, lmin = turning_radius(np.deg2rad(25.0), L, edges, 0.05, 10.0, lookahead_m=1.0)
    >>> round(r, 4), lmin
    (0.8873, 0.8)
    """
    L = np.asarray(L_m, dtype=float).reshape(-1)
    e = np.asarray(edges_rad, dtype=float).reshape(-1)
    g = float(gamma_desired_rad)
    l_min = float(_l_min_kernel(L, e, min(0.0, g), max(0.0, g), float(lookahead_m)))
    if abs(g) < straight_tol_rad:
        return math.inf, l_min
    num = l_min - d_safe2_m
    if not num > 0:
        return 0.0, l_min
    r = num / (2.0 * math.sin(abs(g)))
    return math.copysign(min(r, r_large_m), g), l_min


# ----------------------------------------------------------------------------- safety shield


@dataclass(frozen=True, slots=True)
class CurvatureInterval:
    """Which forward arcs are safe: ``kappa_radpm`` ``(K,)`` curvatures (1/m, positive left),
    ``clearance_m`` ``(K,)`` the smallest distance between the arc and a C-obstacle boundary
    (negative = the arc enters one), ``safe`` ``(K,)`` ``clearance_m > clearance_min``."""

    kappa_radpm: NDArray[np.float64]
    clearance_m: NDArray[np.float64]
    safe: NDArray[np.bool_]

    @property
    def any_safe(self) -> bool:
        return bool(np.any(self.safe))

    def clamp(self, kappa_radpm: float) -> float:
        """The safe grid curvature nearest ``kappa_radpm``; NaN when no arc is safe.

        A curvature already inside a safe run of the grid is returned unchanged.
        """
        if not self.any_safe:
            return float("nan")
        lo, hi = self.interval(kappa_radpm)
        return float(min(max(kappa_radpm, lo), hi))

    def interval(self, kappa_radpm: float) -> tuple[float, float]:
        """Bounds ``(lo, hi)`` (1/m) of the safe run of grid curvatures containing, or nearest,
        ``kappa_radpm``; ``(nan, nan)`` when no arc is safe."""
        if not self.any_safe:
            return float("nan"), float("nan")
        k = self.kappa_radpm
        idx = np.flatnonzero(self.safe)
        j = int(idx[np.argmin(np.abs(k[idx] - kappa_radpm))])
        a = j
        while a > 0 and self.safe[a - 1]:
            a -= 1
        b = j
        while b < k.size - 1 and self.safe[b + 1]:
            b += 1
        return float(k[a]), float(k[b])


def arc_clearance(
    kappa_radpm: ArrayLike, centres_xy_m: ArrayLike, radius_m: float, length_m: float
) -> NDArray[np.float64]:
    """Smallest clearance ``(K,)`` (m) between forward arcs and C-obstacle discs (exact).

    The arc of curvature ``kappa`` starts at the reference point tangent to the local x axis
    and runs for the arc length ``length_m``; the clearance is the minimum over discs of the
    distance from the disc centre to the arc minus ``radius_m`` (negative when the arc enters
    a disc); ``inf`` when there are no discs.

    >>> arc_clearance([0.0, 2.0], [[0.5, 0.0]], 0.175, 1.0).round(4)
    array([-0.175 ,  0.0321])
    """
    kap = np.asarray(kappa_radpm, dtype=float).reshape(-1)
    c = np.asarray(centres_xy_m, dtype=float).reshape(-1, 2)
    if c.shape[0] == 0:
        return np.full(kap.size, np.inf)
    px, py = c[:, 0][None, :], c[:, 1][None, :]
    k = kap[:, None]
    S = float(length_m)
    # straight segment
    t = np.clip(px, 0.0, S)
    d_line = np.hypot(px - t, py)
    # circular arcs
    small = np.abs(k) < 1e-9
    ks = np.where(small, 1.0, k)
    r = 1.0 / ks
    sgn = np.sign(ks)
    psi0 = -sgn * np.pi / 2
    psi_p = np.arctan2(py - r, px)
    rel = np.mod(sgn * (psi_p - psi0), 2.0 * np.pi)
    sweep = np.abs(ks) * S
    d_circle = np.abs(np.hypot(px, py - r) - np.abs(r))
    ex = np.sin(ks * S) / ks
    ey = (1.0 - np.cos(ks * S)) / ks
    d_ends = np.minimum(np.hypot(px, py), np.hypot(px - ex, py - ey))
    d_arc = np.where((rel <= sweep) | (sweep >= 2 * np.pi), d_circle, d_ends)
    d = np.where(small, d_line, d_arc)
    return np.min(d, axis=1) - radius_m


def safe_curvature_interval(
    sectors: SectorScan,
    robot_radius_m: float,
    config: GapConfig | None = None,
    kappa_radpm: ArrayLike | None = None,
    lookahead_m: float | None = None,
    clearance_min_m: float = 0.0,
) -> CurvatureInterval:
    """Safe forward-arc curvatures for this step, from the same sector data as the navigator.

    The obstacle points are every valid sector reading within ``lookahead + 2 R + offset`` of
    the sensor (not only those within ``R_safe``), with their C-obstacle discs of radius
    ``R + config.margin_m``; an arc is safe when it stays more than ``clearance_min_m`` away from
    every disc over the arc length ``lookahead_m`` (default ``config.r_safe_m``). Invalid sectors
    contribute nothing. Rotation in place is not an arc and is always sweep-free for a disc
    robot turning about its centre. When the reference point is already inside a disc no arc is
    safe.

    Parameters
    ----------
    sectors : SectorScan
    robot_radius_m : float
    config : GapConfig, optional
        Its ``margin_m``, ``sensor_offset_m`` and ``r_safe_m`` are used.
    kappa_radpm : (K,) array, optional
        Curvature grid (1/m); default 81 values evenly spread over ``+-1/0.1 m``.

    >>> d = np.full(20, 4.0); d[9] = d[10] = 0.3
    >>> b = np.deg2rad(np.arange(-95.0, 96.0, 10.0))
    >>> s = SectorScan(d, b, np.ones(20, bool), 4.0, 0.175)
    >>> ci = safe_curvature_interval(s, 0.175, kappa_radpm=np.linspace(-4, 4, 9))
    >>> ci.safe
    array([ True,  True, False, False, False, False, False,  True,  True])
    >>> ci.interval(0.5), ci.clamp(0.5)
    ((3.0, 4.0), 3.0)
    """
    cfg = config if config is not None else GapConfig()
    look = cfg.r_safe_m if lookahead_m is None else float(lookahead_m)
    offset = sectors.mount_x_m if cfg.sensor_offset_m is None else cfg.sensor_offset_m
    radius = float(robot_radius_m) + cfg.margin_m
    pts, _ = obstacle_points(sectors, look + 2 * radius + abs(offset), offset)
    k = np.linspace(-10.0, 10.0, 81) if kappa_radpm is None else np.asarray(kappa_radpm, float)
    clear = arc_clearance(k, pts, radius, look)
    return CurvatureInterval(k, clear, clear > clearance_min_m)


# ----------------------------------------------------------------------------- navigator


def free_distance_ahead(
    ranges_m: ArrayLike,
    angles_rad: ArrayLike,
    valid: ArrayLike,
    mount_x_m: float,
    footprint: Footprint,
) -> float:
    """Free distance (m) the footprint can drive straight ahead before touching a laser return.

    The swept corridor of a straight drive is ``|y| <= W`` ahead of the body, ``W`` the
    footprint's half width (``max |y|`` of a polygon, the radius of a circle). A return at
    ``(x, y)`` in the base frame inside the corridor is ``x - f(y)`` ahead, ``f(y)`` the body's
    front at that lateral offset: ``sqrt(R^2 - y^2)`` for a circle, the polygon's largest ``x``
    (conservative) for a polygon. Returns are behind the reference point (``x <= 0``), invalid
    or non-finite are ignored; ``inf`` when the corridor is empty; never negative.

    Parameters
    ----------
    ranges_m, angles_rad, valid : (N,) arrays
        The scan (sensor frame, the sensor at ``(mount_x_m, 0)`` looking along ``+x``).
    mount_x_m : float
        Laser position ahead of the reference point (m).
    footprint : Footprint

    >>> fp = Footprint.circle(0.2)
    >>> round(free_distance_ahead([1.0, 0.5], [0.0, 1.2], [True, True], 0.1, fp), 9)
    0.9
    >>> free_distance_ahead([1.0], [np.pi / 2], [True], 0.0, fp)  # beside the corridor
    inf
    """
    r = np.asarray(ranges_m, dtype=float).reshape(-1)
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    ok = np.asarray(valid, dtype=bool).reshape(-1) & np.isfinite(r) & np.isfinite(a)
    x = float(mount_x_m) + r[ok] * np.cos(a[ok])
    y = r[ok] * np.sin(a[ok])
    if footprint.is_circle:
        half = footprint.radius_m
        sel = (x > 0.0) & (np.abs(y) <= half)
        front = np.sqrt(np.maximum(half * half - y[sel] * y[sel], 0.0))
    else:
        pts = footprint.points_m
        half = float(np.max(np.abs(pts[:, 1])))
        sel = (x > 0.0) & (np.abs(y) <= half)
        front = np.full(int(sel.sum()), float(np.max(pts[:, 0])))
    if not sel.any():
        return math.inf
    return max(float(np.min(x[sel] - front)), 0.0)


def braking_speed_cap(free_m: float, decel_mps2: float, dt_s: float, margin_m: float) -> float:
    """Largest forward speed (m/s) from which the robot stops within ``free_m - margin_m``.

    ``v <= sqrt(2 a d)`` with ``d = free_m - margin_m`` and ``a`` the deceleration limit,
    tightened for the control period ``dt_s`` the command is held before braking can start:
    ``v dt + v^2 / (2 a) <= d``, i.e. ``v = -a dt + sqrt((a dt)^2 + 2 a d)`` (``dt = 0`` gives
    ``sqrt(2 a d)``). 0 when ``d <= 0``, ``inf`` when ``free_m`` is.

    >>> round(braking_speed_cap(2.05, 1.0, 0.0, 0.05), 9)
    2.0
    >>> round(braking_speed_cap(0.55, 4.0, 0.1, 0.05), 4), braking_speed_cap(0.04, 4.0, 0.1, 0.05)
    (1.6396, 0.0)
    """
    if math.isinf(free_m):
        return math.inf
    d = free_m - margin_m
    if not d > 0.0:
        return 0.0
    adt = decel_mps2 * dt_s
    return -adt + math.sqrt(adt * adt + 2.0 * decel_mps2 * d)


@dataclass(frozen=True, slots=True)
class GapGeometry:
    """Per-reset constants: sector layout and robot numbers."""

    n: int
    fov: float
    edges: NDArray[np.float64]
    centres: NDArray[np.float64]
    rays: NDArray[np.float64]  # (n * k,)
    radius: float
    diameter: float
    half_base: float
    v_wheel_max: float
    v: float
    w_escape: float
    lookahead: float
    behind: float
    slow_down: float
    goal_tol: float  # stop distance to the final goal by the pose estimate (m)
    decel: float = math.inf  # braking deceleration (m/s^2): the wheel acceleration limit
    dt: float = 0.0  # control period (s)
    footprint: Footprint | None = None  # the robot's body, for the braking corridor


@dataclass(frozen=True, slots=True)
class GapFrame:
    """What the gap navigator computed in one step, for a navigator built on it (the neural
    navigator): the sectors ``(n,)`` (distance m, bearing rad, valid), the reference direction
    ``gamma_ref_rad``, the nearest obstacle distance ``L_min_m`` toward the desired direction,
    the turning radius ``r_c_m`` (NaN when it turns in place), the current way point and its
    distance, the step's ``mode``, and the per-run constants ``n_sectors``, ``v_mps`` (the
    drive speed), ``slow_down_m``, ``half_base_m`` and ``v_wheel_max_mps``."""

    mode: str
    sector_d_m: NDArray[np.float64]
    sector_bearing_rad: NDArray[np.float64]
    sector_valid: NDArray[np.bool_]
    gamma_ref_rad: float
    L_min_m: float
    r_c_m: float
    waypoint_index: int
    dist_to_waypoint_m: float


@dataclass
class GapNavigator:
    """Navigator ``gap``: the paper's section 2.1, one pure-function pipeline per step.

    State between steps: the current waypoint, the escape rotation direction, the trap-leaving
    heading, the travelled distance, the no-progress history. ``telemetry`` holds the signals
    of the last step (see ``docs/gap_navigator.md``).

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig, LaserScan
    >>> lc = LaserConfig(mount_x_m=0.175)
    >>> ctx = NavContext(preset("paper"), lc, None, 1.0, np.array([[1.5, -1.5]]), 0.1,
    ...                  np.zeros(3), 0.3)
    >>> nav = GapNavigator(GapConfig(v_mps=0.03))
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> n = lc.n_beams
    >>> scan = LaserScan(np.full(n, 4.0), lc.angles_rad, np.ones(n, bool), 0.02, 4.0, 0.175)
    >>> obs = Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan)
    >>> cmd = nav.step(obs)
    >>> cmd.mode, cmd.v_mps, round(cmd.w_radps, 4), round(float(nav.telemetry["r_c_m"]), 4)
    ('straight_to_goal', 0.03, -0.0943, -0.3182)
    """

    config: GapConfig = field(default_factory=GapConfig)
    telemetry: dict[str, Any] = field(default_factory=dict)

    # state (set by reset)
    context_: NavContext | None = field(default=None, init=False, repr=False)
    geom_: GapGeometry | None = field(default=None, init=False, repr=False)
    waypoint_index_: int = field(default=0, init=False)
    escape_dir_: float = field(default=0.0, init=False)
    escape_blocked_: bool = field(default=False, init=False)
    leave_heading_: float = field(default=float("nan"), init=False)
    leave_until_m_: float = field(default=0.0, init=False)
    travelled_m_: float = field(default=0.0, init=False)
    last_xy_: tuple[float, float] | None = field(default=None, init=False, repr=False)
    history_: deque = field(default_factory=deque, init=False, repr=False)
    follow_side_: float = field(default=0.0, init=False)
    follow_d_hit_m_: float = field(default=float("nan"), init=False)
    follow_start_m_: float = field(default=0.0, init=False)
    follow_tangent_: float = field(default=float("nan"), init=False)
    spin_dir_: float = field(default=0.0, init=False)
    shield_: Shield | None = field(default=None, init=False, repr=False)
    """The footprint shield (``brake_to_stop`` with ``brake_mode="shield"``), else None."""
    frame_: GapFrame | None = field(default=None, init=False, repr=False)
    """The last step's :class:`GapFrame`; None before the first step and after a safe stop."""

    @property
    def geometry(self) -> GapGeometry:
        """The per-run constants set by ``reset`` (sector layout, robot numbers, speeds)."""
        if self.geom_ is None:
            raise InputError("GapNavigator", "reset", "geometry read before reset()")
        return self.geom_

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Take the robot, laser and waypoints of a new run (``rng`` is unused: deterministic)."""
        cfg = self.config
        if context.laser is None:
            raise InputError("NavContext", "laser", "the gap navigator needs a laser")
        wps = np.asarray(context.waypoints_xy_m, dtype=float)
        if wps.ndim != 2 or wps.shape[1] != 2 or wps.shape[0] < 1 or not np.isfinite(wps).all():
            raise InputError("NavContext", "waypoints_xy_m",
                             f"must be a finite (K, 2) array with K >= 1, got shape {wps.shape}")
        lc = context.laser
        n = cfg.n_sectors or lc.n_sectors or 20
        fov = float(lc.fov_rad)
        edges = sector_edges(n, fov)
        w = fov / n
        centres = edges[:-1] + w / 2
        k = cfg.rays_per_sector
        sub = (np.arange(k) + 0.5) / k * w - w / 2 if k > 1 else np.zeros(1)
        rays = (centres[:, None] + sub[None, :]).reshape(-1)
        rob = context.robot
        radius = rob.radius_m + cfg.margin_m
        v = min(cfg.v_mps if cfg.v_mps is not None else math.inf, context.v_max_mps, rob.v_wheel_max_mps)
        use_shield = cfg.brake_to_stop and cfg.brake_mode == "shield"
        if use_shield and cfg.speed_from_range:
            v = min(v, braking_speed_cap(cfg.r_safe_m, float(rob.a_wheel_max_mps2), float(context.control_dt_s),
                                         cfg.brake_margin_m))
        self.shield_ = (Shield(rob, float(context.control_dt_s),
                               ShieldConfig(margin_m=cfg.shield_margin_m, memory_s=cfg.shield_memory_s))
                        if use_shield else None)
        self.geom_ = GapGeometry(
            n=n, fov=fov, edges=edges, centres=centres, rays=rays, radius=radius,
            diameter=2.0 * rob.radius_m, half_base=rob.wheel_base_m / 2.0,
            v_wheel_max=rob.v_wheel_max_mps, v=v,
            w_escape=min(cfg.w_escape_radps, rob.w_max_radps),
            lookahead=cfg.r_safe_m if cfg.lookahead_m is None else cfg.lookahead_m,
            behind=fov / 2.0 if cfg.goal_behind_rad is None else cfg.goal_behind_rad,
            slow_down=cfg.r_safe_m if cfg.slow_down_m is None else cfg.slow_down_m,
            goal_tol=goal_stop_tolerance(cfg.goal_tolerance_m, context),
            decel=float(rob.a_wheel_max_mps2), dt=float(context.control_dt_s), footprint=rob.footprint,
        )
        self.context_ = context
        self.waypoint_index_ = 0
        self.escape_dir_ = 0.0
        self.escape_blocked_ = False
        self.leave_heading_ = float("nan")
        self.leave_until_m_ = 0.0
        self.travelled_m_ = 0.0
        self.last_xy_ = None
        self.history_ = deque()
        self.follow_side_ = 0.0
        self.follow_d_hit_m_ = float("nan")
        self.follow_start_m_ = 0.0
        self.follow_tangent_ = float("nan")
        self.spin_dir_ = 0.0
        self.frame_ = None
        self.telemetry = {}

    # -- helpers -------------------------------------------------------------------------
    def brake_cap(self, scan: Any) -> float:
        """The braking-distance speed cap (m/s) for ``scan`` (:func:`braking_speed_cap` of
        :func:`free_distance_ahead`); ``inf`` when ``brake_to_stop`` is off or the shield
        brakes instead (``brake_mode="shield"``)."""
        g, cfg = self.geom_, self.config
        assert g is not None
        if not cfg.brake_to_stop or g.footprint is None or self.shield_ is not None:
            return math.inf
        r = np.asarray(scan.ranges_m, dtype=float)
        with np.errstate(invalid="ignore"):
            ok = ~np.asarray(scan.no_return, dtype=bool) & np.isfinite(r) & (r >= float(scan.range_min_m))
        free = free_distance_ahead(r, scan.angles_rad, ok, float(scan.mount_x_m), g.footprint)
        return braking_speed_cap(free, g.decel, g.dt, cfg.brake_margin_m)

    def _limit(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, w)`` together so both wheel speeds stay within the limit (same radius)."""
        g = self.geom_
        assert g is not None
        return scale_to_wheel_limit(v, w, g.half_base, g.v_wheel_max)

    def _waypoint(self, xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, bool]:
        ctx = self.context_
        assert ctx is not None
        wps = ctx.waypoints_xy_m
        tol_wp = (ctx.goal_tolerance_m if self.config.waypoint_tolerance_m is None
                  else self.config.waypoint_tolerance_m)
        last = wps.shape[0] - 1
        x, y = float(xy[0]), float(xy[1])
        while self.waypoint_index_ < last:
            wx, wy = wps[self.waypoint_index_]
            if math.hypot(wx - x, wy - y) > tol_wp:
                break
            self.waypoint_index_ += 1
            self.history_.clear()
        target = wps[self.waypoint_index_]
        dist = math.hypot(float(target[0]) - x, float(target[1]) - y)
        assert self.geom_ is not None
        reached = self.waypoint_index_ == last and dist <= self.geom_.goal_tol
        return target, dist, reached

    def _no_progress(self, t: float, dist: float, x: float = 0.0, y: float = 0.0) -> bool:
        h = self.history_
        h.append((t, dist, x, y))
        win = self.config.no_progress_window_s
        while len(h) > 1 and h[1][0] <= t - win:
            h.popleft()
        t0, d0 = h[0][0], h[0][1]
        return bool(t - t0 >= win - 1e-9 and d0 - dist < self.config.no_progress_min_m)

    def _update_follow(self, escaped: bool, no_progress: bool, pts: NDArray[np.float64],
                       rho: NDArray[np.float64], phi: NDArray[np.float64], gamma_goal: float,
                       dist: float, range_max: float, heading: float) -> None:
        """``trap_strategy="follow"``: enter, keep or leave boundary following.

        Enter at the end of an escape from a blocked front (obstacle on the side opposite to the
        rotation) or on no progress (the side whose tangent along the nearest obstacle point
        points against the robot's net motion over the no-progress window: the way it tried
        has failed, so it reverses). Leave when the waypoint is ``follow_leave_margin_m``
        closer than at entry and the ray toward it is free (a Bug-style leave rule: the distance
        at each leave point decreases, so the robot cannot cycle through the same trap).
        """
        g, cfg = self.geom_, self.config
        assert g is not None
        if self.follow_side_ != 0.0:
            closer = dist < self.follow_d_hit_m_ - cfg.follow_leave_margin_m
            if closer and abs(gamma_goal) <= g.fov / 2:
                L_goal, _ = sector_clearance([gamma_goal], rho, phi, g.radius, range_max)
                if bool(L_goal[0] > cfg.r_safe_m):
                    self.follow_side_ = 0.0
                    self.history_.clear()
                    return
            if self.travelled_m_ - self.follow_start_m_ > cfg.follow_max_m:
                self.follow_side_ = -self.follow_side_
                self.follow_d_hit_m_ = dist
                self.follow_start_m_ = self.travelled_m_
            return
        if escaped:
            side = -self.escape_dir_
        elif no_progress and pts.shape[0] > 0:
            # the way tried over the window has failed: reverse it. Take the side whose tangent
            # along the nearest obstacle point points away from the window's net motion (or,
            # when the robot hardly moved, away from the goal)
            j = int(np.argmin(np.hypot(pts[:, 0], pts[:, 1])))
            bearing = math.atan2(float(pts[j, 1]), float(pts[j, 0]))
            _, _, x0, y0 = self.history_[0]
            _, _, x1, y1 = self.history_[-1]
            if math.hypot(x1 - x0, y1 - y0) > 0.02:
                away = float(angle_diff(math.atan2(y1 - y0, x1 - x0), heading))
            else:
                away = gamma_goal
            t_left = abs(float(angle_diff(bearing - math.pi / 2, away)))
            t_right = abs(float(angle_diff(bearing + math.pi / 2, away)))
            side = 1.0 if t_left >= t_right else -1.0
        else:
            return
        self.follow_side_ = side
        self.follow_d_hit_m_ = dist
        self.follow_start_m_ = self.travelled_m_
        self.follow_tangent_ = float("nan")
        self.history_.clear()

    def _follow_reference(self, pts: NDArray[np.float64], heading: float) -> float:
        """The reference direction (rad, robot frame) while following: the tangent of the
        nearest obstacle point ``pts`` ``(m, 2)`` with a distance correction, or the last
        tangent (kept as a world heading) when no point is in view."""
        cfg = self.config
        s = self.follow_side_
        if pts.shape[0] == 0:
            # the obstacle was lost (a convex corner): arc toward its side to find it again
            return s * cfg.follow_angle_rad
        d = np.hypot(pts[:, 0], pts[:, 1])
        j = int(np.argmin(d))
        bearing = math.atan2(float(pts[j, 1]), float(pts[j, 0]))
        corr = cfg.follow_gain_radpm * (float(d[j]) - cfg.follow_distance_m)
        corr = min(max(corr, -cfg.follow_angle_rad), cfg.follow_angle_rad)
        ref = float(wrap_to_pi(bearing - s * math.pi / 2 + s * corr))
        self.follow_tangent_ = float(wrap_to_pi(heading + ref))
        return ref

    # -- the step ------------------------------------------------------------------------
    def _safe_stop(self, mode: str, reason: str, w_radps: float = 0.0) -> Command:
        """Stop (or turn in place at ``w_radps``) and say why in telemetry: hostile input never
        raises inside the loop."""
        self.telemetry = {"mode": mode, "reason": reason}
        self.frame_ = None
        if self.shield_ is not None and w_radps == 0.0:
            self.shield_.last_cmd_ = (0.0, 0.0)  # the wheel model follows the stop
        return Command(0.0, w_radps, mode)

    def step(self, obs: Observation) -> Command:
        """One control step: sectors -> C-space -> gaps -> direction -> arc (or escape).

        A non-finite pose stops the robot (mode ``invalid_pose``); a scan without any valid
        sector turns it in place (mode ``invalid_scan``); the reason is in
        ``telemetry["reason"]``."""
        g, cfg = self.geom_, self.config
        if g is None:
            raise InputError("GapNavigator", "reset", "step() called before reset()")
        if obs.laser is None:
            raise InputError("Observation", "laser", "the gap navigator needs a laser scan")
        pose = np.asarray(obs.pose, dtype=float)
        if pose.shape != (3,):
            raise InputError("Observation", "pose", f"must be a (3,) array, got {pose.shape}")
        px, py, pth = float(pose[0]), float(pose[1]), float(pose[2])
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pth)):
            return self._safe_stop("invalid_pose", f"pose estimate not finite: {pose.tolist()}")
        xy = pose[:2]
        if self.last_xy_ is not None:
            self.travelled_m_ += math.hypot(px - self.last_xy_[0], py - self.last_xy_[1])
        self.last_xy_ = (px, py)
        target, dist, reached = self._waypoint(xy)
        no_progress = self._no_progress(float(obs.t_s), dist, px, py)

        # steps 2-5 (they do not depend on the goal): sectorize, obstacle_points + cspace_circles,
        # sector_clearance, occupied_sectors, find_gaps, composed in one kernel call (the stages
        # are public and tested one by one; a test checks the composition against them)
        scan = obs.laser
        check_scan(scan, g.n, g.fov)
        range_max = float(scan.range_max_m)
        offset = float(scan.mount_x_m) if cfg.sensor_offset_m is None else cfg.sensor_offset_m
        d_s, b_s, valid, pts, rho, phi, L, blk, occ, g_st, g_en, g_wd, g_cl = _front_kernel(
            np.ascontiguousarray(scan.ranges_m, dtype=np.float64).reshape(-1),
            np.ascontiguousarray(scan.angles_rad, dtype=np.float64).reshape(-1),
            float(scan.range_min_m), range_max, g.n, g.fov, cfg.r_safe_m, offset, g.rays,
            cfg.rays_per_sector, g.centres, g.radius, cfg.invalid_rule == "occupied", g.diameter,
            cfg.wide_factor, cfg.medium_factor)
        sec = SectorScan(d_s, b_s, valid, range_max, float(scan.mount_x_m))
        if self.shield_ is not None:
            r_all = np.asarray(scan.ranges_m, dtype=float)
            with np.errstate(invalid="ignore"):
                ok = ~np.asarray(scan.no_return, dtype=bool) & np.isfinite(r_all) & (r_all >= float(scan.range_min_m))
            self.shield_.observe(scan_points(r_all, scan.angles_rad, ok, float(scan.mount_x_m)), pose,
                                 float(obs.t_s), g.fov / 2.0, float(scan.mount_x_m))
        if not valid.any():
            # nothing valid in the whole view: do not drive blind, turn in place to look around
            w_turn = g.w_escape if self.shield_ is None else self.shield_.filter(0.0, g.w_escape).w_radps
            return self._safe_stop("invalid_scan", "no valid laser return in any sector", w_turn)
        gaps = Gaps(g_st, g_en, g_wd, g_cl)
        blocked = g_st.size == 0

        # step 1, or the trap-leaving heading right after an escape from a blocked front
        gamma_goal = reference_angle(pose, target)
        escaped = not blocked and self.escape_dir_ != 0.0 and self.escape_blocked_
        if cfg.trap_strategy == "commit":
            if escaped:
                self.leave_heading_ = pth
                self.leave_until_m_ = self.travelled_m_ + cfg.escape_commit_m
        else:
            self._update_follow(escaped, no_progress, pts, rho, phi, gamma_goal, dist,
                                sec.range_max_m, pth)
        following = self.follow_side_ != 0.0
        leaving = self.travelled_m_ < self.leave_until_m_
        if following:
            gamma_ref = self._follow_reference(pts, pth)
        elif leaving:
            gamma_ref = float(angle_diff(self.leave_heading_, pth))
        else:
            gamma_ref = gamma_goal
        behind = (not leaving) and (not following) and abs(gamma_ref) > g.behind

        # step 6
        goal_free = False
        if abs(gamma_ref) <= g.fov / 2:
            L_goal, _ = sector_clearance([gamma_ref], rho, phi, g.radius, range_max)
            goal_free = bool(L_goal[0] > cfg.r_safe_m)
        cands = candidates_and_costs(gaps, g.centres, gamma_ref, cfg.c1, cfg.c2, goal_free)

        gamma_desired = float("nan")
        r_c = float("nan")
        l_min = float(L.min())
        brake_bound = False
        if reached:
            v, w, mode = 0.0, 0.0, "goal_reached"
            self.escape_dir_ = 0.0
            self.escape_blocked_ = False
        elif blocked or behind:
            # step 8: rotate in place, keeping the direction chosen on entry
            if self.escape_dir_ == 0.0:
                if blocked:
                    cap = np.minimum(L, g.lookahead)
                    side = float(np.sum(cap[g.centres > 0]) - np.sum(cap[g.centres < 0]))
                    self.escape_dir_ = float(np.sign(side) or np.sign(gamma_ref) or 1.0)
                else:
                    self.escape_dir_ = float(np.sign(gamma_ref) or 1.0)
            self.escape_blocked_ = self.escape_blocked_ or blocked
            v, w, mode = 0.0, self.escape_dir_ * g.w_escape, "escape"
        else:
            self.escape_dir_ = 0.0
            self.escape_blocked_ = False
            # step 6 (selection) and step 7
            sel = select_direction(cands)
            gamma_desired = float(cands.beta_rad[sel])
            r_c, l_min = turning_radius(gamma_desired, L, g.edges, cfg.d_safe2_m, cfg.r_large_m,
                                        g.lookahead, cfg.straight_tol_rad)
            mode = "straight_to_goal" if bool(cands.is_goal[sel]) and not leaving else "gap"
            if following:
                mode = "follow"
            v = g.v
            if cfg.speed_modulation:
                span = max(g.slow_down - cfg.d_safe2_m, 1e-9)
                frac = (l_min - cfg.d_safe2_m) / span
                v *= min(max(frac, cfg.v_min_frac), 1.0)
            v_brake = self.brake_cap(scan)
            if v_brake < v:
                v = v_brake
                brake_bound = True
            if self.shield_ is not None and v > 0.0:
                # the largest safe fraction of the speed on the chosen arc (footprint, braking)
                w_arc = 0.0 if np.isinf(r_c) or abs(r_c) < max(cfg.r_min_m, 1e-9) else v / r_c
                v_arc, w_arc = self._limit(v, w_arc)
                frac = self.shield_.safe_scale(v_arc, w_arc)
                if frac < 1.0:
                    v *= frac
                    brake_bound = True
            if v <= 0.0 and not abs(r_c) < max(cfg.r_min_m, 1e-9):
                r_c = 0.0  # cannot drive ahead without hitting: turn toward the chosen direction
            if np.isinf(r_c):
                w = 0.0
            elif abs(r_c) < max(cfg.r_min_m, 1e-9):
                # turn in place; with trap_strategy "follow" the direction is kept until an arc
                # is driven again (without it the view changes by one rotation step and the
                # choice can flip back and forth: the robot dithers in place)
                turn = float(np.sign(gamma_desired)) or 1.0
                if cfg.trap_strategy == "follow":
                    if self.spin_dir_ == 0.0:
                        self.spin_dir_ = turn
                    turn = self.spin_dir_
                v, w = 0.0, turn * g.w_escape
            else:
                w = v / r_c
                self.spin_dir_ = 0.0
        v, w = self._limit(v, w)
        shield_active, shield_clear = False, math.inf
        if self.shield_ is not None:
            verdict = self.shield_.filter(v, w)
            if verdict.v_mps == 0.0 and verdict.w_radps == 0.0 and (v != 0.0 or w != 0.0) and cfg.shield_back_mps > 0:
                # wedged: neither the arc nor a turn in place is clear; back out straight (the blind
                # sector behind is covered by the remembered returns), else stay stopped
                back = (self.shield_.filter_back(cfg.shield_back_mps) if cfg.shield_back_trail
                        else self.shield_.filter(-cfg.shield_back_mps, 0.0))
                if back.v_mps < 0.0:
                    verdict, mode = back, "shield_back"
            v, w, shield_active, shield_clear = verdict.v_mps, verdict.w_radps, verdict.active, verdict.clearance_m

        self.telemetry = {
            "mode": mode,
            "sector_d_m": sec.distances_m,
            "sector_bearing_rad": sec.bearings_rad,
            "sector_valid": sec.valid,
            "L_m": L,
            "occupied": occ,
            "gap_start": gaps.start,
            "gap_end": gaps.end,
            "gap_width_m": gaps.width_m,
            "gap_class": gaps.cls,
            "cand_beta_rad": cands.beta_rad,
            "cand_cost": cands.cost,
            "cand_class": cands.cls,
            "cand_is_goal": cands.is_goal,
            "gamma_ref_rad": float(gamma_ref),
            "gamma_goal_rad": float(gamma_goal),
            "gamma_desired_rad": gamma_desired,
            "L_min_m": float(l_min),
            "r_c_m": float(r_c),
            "n_obstacle_points": int(pts.shape[0]),
            "goal_behind": bool(behind),
            "leaving": bool(leaving),
            "no_progress": no_progress,
            "following": bool(following),
            "follow_side": float(self.follow_side_),
            "waypoint_index": int(self.waypoint_index_),
            "dist_to_waypoint_m": dist,
            "brake_bound": brake_bound,
            "footprint_shield_active": bool(shield_active),
            "footprint_clearance_m": float(shield_clear),
        }
        self.frame_ = GapFrame(mode, sec.distances_m, sec.bearings_rad, sec.valid, float(gamma_ref), float(l_min),
                               float(r_c), int(self.waypoint_index_), dist)
        return Command(float(v), float(w), mode)
