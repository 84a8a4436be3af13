"""The gap navigator's configuration, :class:`GapConfig` (every field a file can set)."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field

from ftnav.config import ConfigError, FiniteFloat, Fraction, NonNegFloat, PosFloat, PosInt, config_dataclass

__all__ = ["GapConfig"]

_INVALID_RULES = ("free", "occupied")
_TRAP_STRATEGIES = ("commit", "follow")
_HalfTurn = Annotated[float, Field(gt=0, le=math.pi, allow_inf_nan=False)]
"""An angle in ``(0, pi]`` (rad)."""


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

    r_safe_m: PosFloat = 0.5
    margin_m: NonNegFloat = 0.0
    sensor_offset_m: FiniteFloat | None = None
    d_safe2_m: NonNegFloat = 0.05
    r_large_m: PosFloat = 5.0
    r_min_m: NonNegFloat = 0.02
    c1: PosFloat = 1.0
    c2: NonNegFloat = 0.2
    wide_factor: PosFloat = 2.0
    medium_factor: PosFloat = 1.2
    v_mps: PosFloat | None = None
    w_escape_radps: PosFloat = 0.3
    invalid_rule: Literal["free", "occupied"] = "free"
    rays_per_sector: PosInt = 1
    lookahead_m: PosFloat | None = None
    straight_tol_rad: NonNegFloat = 1e-3
    goal_behind_rad: PosFloat | None = None
    escape_commit_m: NonNegFloat = 0.5
    speed_modulation: bool = False
    slow_down_m: PosFloat | None = None
    v_min_frac: Fraction = 0.25
    no_progress_window_s: PosFloat = 30.0
    no_progress_min_m: NonNegFloat = 0.05
    waypoint_tolerance_m: PosFloat | None = None
    goal_tolerance_m: PosFloat | None = None
    n_sectors: PosInt | None = None
    trap_strategy: Literal["commit", "follow"] = "follow"
    follow_distance_m: NonNegFloat = 0.35
    follow_gain_radpm: NonNegFloat = 2.0
    follow_angle_rad: _HalfTurn = math.pi / 4
    follow_leave_margin_m: NonNegFloat = 0.05
    follow_max_m: PosFloat = 12.0
    brake_to_stop: bool = True
    brake_margin_m: NonNegFloat = 0.05
    brake_mode: Literal["shield", "straight"] = "shield"
    shield_margin_m: NonNegFloat = 0.02
    shield_memory_s: NonNegFloat = 30.0
    shield_back_mps: NonNegFloat = 0.2
    shield_back_trail: bool = True
    speed_from_range: bool = True

    def __post_init__(self) -> None:  # the bounds that join two fields (the others are in the types)
        if self.medium_factor > self.wide_factor:
            raise ConfigError("GapConfig", "medium_factor", "need 0 < medium_factor <= wide_factor, got "
                              f"{self.medium_factor} and {self.wide_factor}")
        if self.r_min_m >= self.r_large_m:
            raise ConfigError("GapConfig", "r_min_m", "must be < r_large_m")
