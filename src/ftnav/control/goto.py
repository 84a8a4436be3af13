"""Go-to-goal / waypoint follower with a proportional controller (thesis 4.4).

The thesis feeds the A* waypoints "one after the other" to a proportional controller on the
error between the robot's position and the current waypoint, which outputs the robot's speed
and turn rate; the robot halts at the final target. The thesis gives neither the control law
nor the gains, so ftnav implements the textbook form of that description (see
``docs/baselines.md``)::

    e_x, e_y = p_k - p                    # p_k: current waypoint, p = (x, y) robot position
    rho      = hypot(e_x, e_y)            # distance error (m)
    alpha    = wrap(atan2(e_y, e_x) - theta)   # heading error (rad), in [-pi, pi)
    v        = sat(k_rho * d, v_max)      if |alpha| <= alpha_rot else 0
    w        = sat(k_alpha * alpha, w_max)

with ``d = rho`` (the thesis' literal per-waypoint error, ``speed_on_path_length=False``) or,
by default, ``d = rho + L_rest`` with ``L_rest`` the length of the remaining polyline from
``p_k`` to the goal, so that densely spaced A* waypoints do not make the robot crawl; both
are the same at the last waypoint. ``sat(x, m) = clip(x, -m, m)``. Finally the pair is
saturated in wheel space: ``|v| + |w| b / 2 <= v_wheel_max`` (the turn rate keeps priority,
``v`` is reduced), so the inverse kinematics never asks a wheel for more than it can give.
A waypoint is passed when ``rho < waypoint_tolerance_m``; within ``goal_tolerance_m`` of the
last one the navigator returns ``Command.stop("goal")``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ftnav.config import PosFloat, config_dataclass
from ftnav.control.base import Command, NavContext, Observation, PathProgress, goal_stop_tolerance
from ftnav.errors import InputError
from ftnav.geometry import wrap_to_pi
from ftnav.robot.wheel_limits import saturate_wheels

__all__ = ["GotoConfig", "GotoNavigator", "p_control", "saturate_wheels", "validate_waypoints"]

_SRC = "navigator goto"


@config_dataclass
class GotoConfig:
    """Gains and limits of the proportional go-to-goal controller.

    Attributes
    ----------
    k_rho : float
        Speed gain on the distance error (1/s).
    k_alpha : float
        Turn-rate gain on the heading error (1/s).
    v_max_mps : float or None
        Speed saturation (m/s); None uses ``min(context.v_max_mps, robot.v_wheel_max_mps)``.
    w_max_radps : float
        Turn-rate saturation (rad/s); also capped by the robot's ``w_max_radps``.
    waypoint_tolerance_m : float
        Distance at which an intermediate waypoint counts as reached (m).
    goal_tolerance_m : float or None
        Distance to the final goal at which the robot stops (m); None uses half the scenario's
        ``goal_tolerance_m`` so that the loop's own goal test, on the true pose, also passes.
    rotate_threshold_rad : float
        Above this absolute heading error the robot turns in place (``v = 0``).
    speed_on_path_length : bool
        Speed error is the remaining path length (True) or the distance to the current
        waypoint only (False, the thesis' literal form).
    """

    k_rho: PosFloat = 0.5
    k_alpha: PosFloat = 1.5
    v_max_mps: PosFloat | None = None
    w_max_radps: PosFloat = 1.5
    waypoint_tolerance_m: PosFloat = 0.15
    goal_tolerance_m: PosFloat | None = None
    rotate_threshold_rad: Annotated[float, Field(gt=0, le=math.pi)] = np.pi / 3
    speed_on_path_length: bool = True


def validate_waypoints(waypoints: ArrayLike, source: str = _SRC) -> NDArray[np.float64]:
    """Return waypoints as a finite ``(K, 2)`` float array, ``K >= 1``, or raise InputError.

    >>> validate_waypoints([1.0, 2.0]).tolist()
    [[1.0, 2.0]]
    """
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim == 1 and wp.shape[0] == 2:
        wp = wp[None, :]
    if wp.ndim != 2 or wp.shape[1] != 2 or wp.shape[0] < 1:
        raise InputError(source, "waypoints_xy_m",
                         f"must have shape (K, 2), K >= 1; got {wp.shape}")
    if not np.all(np.isfinite(wp)):
        raise InputError(source, "waypoints_xy_m", "must be finite")
    return np.ascontiguousarray(wp)


def p_control(pose: ArrayLike, target_xy: ArrayLike, speed_error_m: float, cfg: GotoConfig,
              v_max_mps: float, w_max_radps: float) -> tuple[float, float, float, float]:
    """One step of the proportional law (module docstring); returns ``(v, w, rho, alpha)``.

    ``pose`` is ``(3,)``, ``target_xy`` ``(2,)``; ``speed_error_m`` is the distance the speed
    term acts on (``rho`` or the remaining path length). No wheel saturation here.

    >>> v, w, rho, alpha = p_control([0, 0, 0], [1, 0], 1.0, GotoConfig(), 0.3, 1.0)
    >>> (v, w, rho, alpha)
    (0.3, 0.0, 1.0, 0.0)
    """
    x, y, th = (float(c) for c in np.asarray(pose, dtype=float))
    tx, ty = (float(c) for c in np.asarray(target_xy, dtype=float))
    ex, ey = tx - x, ty - y
    rho = float(np.hypot(ex, ey))
    alpha = float(wrap_to_pi(np.arctan2(ey, ex) - th)) if rho > 0 else 0.0
    v = min(cfg.k_rho * speed_error_m, v_max_mps) if abs(alpha) <= cfg.rotate_threshold_rad else 0.0
    w = float(np.clip(cfg.k_alpha * alpha, -w_max_radps, w_max_radps))
    return float(v), w, rho, alpha


class GotoNavigator:
    """Proportional go-to-goal controller following waypoints in order (thesis 4.4).

    >>> from ftnav.robot.diffdrive import preset
    >>> ctx = NavContext(preset("qbot2"), None, None, 0.1, np.array([[1.0, 0.0]]), 0.1,
    ...                  np.zeros(3), 0.5)
    >>> nav = GotoNavigator()
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> obs = Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0)
    >>> nav.step(obs)
    Command(v_mps=0.5, w_radps=0.0, mode='track')
    """

    def __init__(self, config: GotoConfig | None = None) -> None:
        self.config = config if config is not None else GotoConfig()
        self.telemetry: dict[str, Any] = {}
        self.waypoints_: NDArray[np.float64] = np.zeros((1, 2))
        self.rest_length_: NDArray[np.float64] = np.zeros(1)
        self.index_: int = 0
        self.context_: NavContext | None = None

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Take the task from ``context``; ``rng`` is unused (the controller is deterministic)."""
        self.context_ = context
        robot = context.robot
        v_max = min(context.v_max_mps, robot.v_wheel_max_mps)
        if self.config.v_max_mps is not None:
            v_max = min(v_max, self.config.v_max_mps)
        self.v_max_ = float(v_max)
        self.w_max_ = float(min(self.config.w_max_radps, robot.w_max_radps))
        self.goal_tol_ = goal_stop_tolerance(self.config.goal_tolerance_m, context)
        self.telemetry = {}
        self.set_waypoints(context.waypoints_xy_m)

    def set_waypoints(self, waypoints: ArrayLike) -> None:
        """Follow a new path ``(K, 2)`` (m) from its first waypoint (e.g. after a replan)."""
        wp = validate_waypoints(waypoints)
        self.waypoints_ = wp
        seg = np.hypot(*np.diff(wp, axis=0).T) if len(wp) > 1 else np.zeros(0)
        # rest_length_[k]: path length from waypoint k to the goal
        self.rest_length_ = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])
        self.index_ = 0

    def set_plan(self, path_xy_m: ArrayLike) -> None:
        """:class:`~ftnav.control.follower.PathFollower`: follow a new plan ``(K, 2)`` (m)."""
        self.set_waypoints(path_xy_m)

    def progress(self) -> PathProgress:
        """:class:`~ftnav.control.follower.PathFollower`: the way point driven to and the rest."""
        k = min(self.index_, len(self.waypoints_) - 1)
        return PathProgress(k, self.waypoints_[k:])

    def step(self, obs: Observation) -> Command:
        if self.context_ is None:
            raise RuntimeError("GotoNavigator.step() called before reset()")
        cfg = self.config
        ctx = self.context_
        pose = np.asarray(obs.pose, dtype=float)
        wp = self.waypoints_
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            self._tele(-1.0, np.nan, np.nan, 0.0, 0.0, "bad_pose")
            return Command.stop("bad_pose")
        xy = pose[:2]
        d_goal = float(np.hypot(*(wp[-1] - xy)))
        if d_goal <= self.goal_tol_:
            self.index_ = len(wp) - 1
            self._tele(d_goal, d_goal, 0.0, 0.0, 0.0, "goal")
            return Command.stop("goal")
        k = self.index_
        while k < len(wp) - 1 and np.hypot(*(wp[k] - xy)) < cfg.waypoint_tolerance_m:
            k += 1
        self.index_ = k
        rho_k = float(np.hypot(*(wp[k] - xy)))
        speed_err = rho_k + float(self.rest_length_[k]) if cfg.speed_on_path_length else rho_k
        v, w, rho, alpha = p_control(pose, wp[k], speed_err, cfg, self.v_max_, self.w_max_)
        v, w = saturate_wheels(v, w, ctx.robot.wheel_base_m, ctx.robot.v_wheel_max_mps)
        mode = "track" if v > 0 else "rotate"
        self._tele(d_goal, rho, alpha, v, w, mode)
        return Command(v, w, mode)

    def _tele(self, d_goal: float, rho: float, alpha: float, v: float, w: float,
              mode: str) -> None:
        self.telemetry = {
            "target_index": int(self.index_),
            "distance_error_m": float(rho),
            "heading_error_rad": float(alpha),
            "goal_distance_m": float(d_goal),
            "v_mps": float(v),
            "w_radps": float(w),
            "mode": mode,
        }
