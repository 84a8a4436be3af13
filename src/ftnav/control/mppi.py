"""Model Predictive Path Integral control (Williams et al., "Information theoretic MPC for
model-based reinforcement learning", ICRA 2017), with Nav2's MPPI controller as the reference for
its critics and defaults.

One control cycle (:meth:`MPPIController.compute`):

1. **Sample** ``K = batch_size`` perturbations ``eps ~ N(0, diag(vx_std, wz_std)^2)`` of the
   mean control sequence ``u (T, 2)`` (``T = time_steps`` of ``model_dt_s``), from the generator
   given to :meth:`~MPPIController.reset`.
2. **Constrain and roll out** (:func:`ftnav.control.mppi_kernels.rollout`): each sampled control
   is clipped to ``[vx_min, vx_max] x [-wz_max, wz_max]`` and to within one step's acceleration
   (``ax_max``, ``ax_min``, ``az_max``) of the previous step's velocity, the first step's being the
   robot's current velocity; the diff-drive is integrated as in Nav2.
3. **Score** every trajectory with the critics (:func:`ftnav.control.mppi_kernels.score`), each
   a Nav2 critic with Nav2's default weight and threshold (``cost_power`` is 1 throughout):

   ==================  =====================================================================
   constraint          ``w sum_t (speed beyond [vx_min, vx_max] + wheel speed beyond the
                       wheel limit, |v| + |w| b/2 - v_wheel_max) dt``
   cost (CostCritic)   over every ``cost_point_step``-th pose: the centre cell's cost when it is
                       below the *possible-collision* cost, else the footprint's cost (cells the
                       polygon overlaps); a lethal footprint (a circle: centre >= inscribed) is
                       a collision, scored ``collision_cost``; otherwise ``critical_cost`` for a
                       centre at >= 253 and the centre cost elsewhere (dropped within
                       ``cost_near_goal_distance_m`` of the goal); mean times ``w / 254``
   goal                within ``goal_threshold_m`` of the goal: ``w`` mean distance to the goal
   goal angle          within ``goal_angle_threshold_m``: ``w`` mean ``|heading - goal yaw|``;
                       the goal yaw is ``goal_yaw``'s (our tasks give none: see below)
   path align          beyond ``path_align_threshold_m`` of the goal, once the batch reaches
                       ``path_align_offset`` path points and at most ``path_align_max_occupancy``
                       of them are blocked: ``w`` mean distance of every
                       ``path_align_point_step``-th pose to the path point at the same arc length
   path follow         beyond ``path_follow_threshold_m``: ``w`` distance of the final pose to
                       the first unblocked path point ``path_follow_offset`` points past the
                       furthest one the batch reaches
   path angle          beyond ``path_angle_threshold_m``, when the robot faces more than
                       ``path_angle_max_angle_rad`` away from the point ``path_angle_offset``
                       past the furthest: ``w`` mean ``|bearing to it - heading|``
   prefer forward      beyond ``prefer_forward_threshold_m``: ``w sum_t max(-v, 0) dt``
   obstacles           predicted obstacles ``(T, M, 3)``: a pose whose footprint overlaps a
                       predicted disc scores ``obstacle_collision_cost (T - t) / T`` (sooner is
                       worse); clearance ``c < obstacle_margin_m`` adds
                       ``w (1 - c / margin)`` (mean over the poses). Not a Nav2 critic.
   ==================  =====================================================================

   Path points whose cost is >= 253 are "blocked" (Nav2's path validity).
4. **Update**: add Nav2's control cost ``gamma / std^2 sum_t u_t (ctrl_t - u_t)`` per channel,
   weight the samples by ``softmax(-(S - min S) / temperature)``, set ``u`` to the weighted mean of
   the sampled controls and constrain it again along the sequence from the current velocity
   (repeated ``iteration_count`` times).
5. **Fallback**: when every trajectory collides with the cost map, ``u`` is reset to zero and the
   cycle repeated up to ``retry_attempt_limit`` times; then the controller brakes at
   its deceleration limits and reports ``status_ = "no_valid_control"``.
6. **Command** ``u[0]`` (within the wheel limits), then **warm start**: ``u`` is shifted by
   ``round(control_dt / model_dt)`` steps (the last step repeated) for the next call.

Differences from Nav2: no Savitzky-Golay smoothing of ``u``; the noise of a cycle is drawn from
a bank made at reset, by rows the caller's generator picks (Nav2's default reuses one set); the
robot state used is the one passed in (the navigator passes its last command, Nav2's
``open_loop``), and the first step's acceleration bound is one ``model_dt`` (Nav2: one
controller period); our tasks give no goal yaw, so by default (``goal_yaw="bearing"``) the goal
angle critic's goal yaw is the bearing from the robot to the goal, which turns the robot
towards a goal it is beside (``"plan"``: the heading of the plan's last segment, an artefact of
the plan: 0.2 m from the goal and facing along a last segment that pointed away from it, the
critic outweighed the goal critic and the robot stopped there until the run was declared
stuck; ``"none"``: the critic is off); cells outside the cost map read as free (the navigator
sizes its window to hold the horizon); the obstacles critic is ours.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ftnav.config import (
    ConfigError,
    FiniteFloat,
    NonNegFloat,
    NonNegInt,
    PosFloat,
    PosInt,
    UnitFloat,
    config_dataclass,
)
from ftnav.control import mppi_kernels as K
from ftnav.control.base import Command, NavContext, Observation, goal_stop_tolerance
from ftnav.control.goto import saturate_wheels, validate_waypoints
from ftnav.control.mppi_follow_yield import escape_point, yield_threat
from ftnav.errors import InputError
from ftnav.geometry import angle_diff
from ftnav.perception.local_costmap import LocalCostmap, LocalCostmapConfig
from ftnav.planning.layers import INSCRIBED, compute_cost, footprint_radii
from ftnav.world.grid import Grid

__all__ = [
    "MPPIControllerConfig",
    "MPPIController",
    "MPPIConfig",
    "MPPINavigator",
    "robot_footprint",
    "local_plan",
    "MPPIFollowerConfig",
    "MPPIFollower",
    "resolve_controller_config",
    "scaled_to_speed",
    "tracker_config",
    "lane_dwell_cost",
]

_SRC = "navigator mppi"
_YIELD_REACHED_M = 0.1  # the yield rule's escape point counts as reached within this (m)
NegFloat = Annotated[float, Field(lt=0, allow_inf_nan=False)]  # a finite number < 0
_NAV2_VX_MAX_MPS = 0.5  # Nav2 MPPI's default vx_max, the speed its noise and temperature suit


@config_dataclass
class MPPIControllerConfig:
    """MPPI parameters; defaults are Nav2's (``nav2_params.yaml`` for the critics' weights).

    Sizes and noise: ``batch_size``, ``time_steps``, ``model_dt_s``, ``iteration_count``,
    ``temperature``, ``gamma``, ``vx_std_mps``, ``wz_std_radps``, ``retry_attempt_limit``.
    ``regenerate_noises`` False (Nav2's default, which reuses one noise set drawn at reset): a
    bank of ``noise_bank_factor * batch_size`` perturbation sequences is drawn at reset and each
    iteration takes ``batch_size`` of them, chosen with replacement by the generator; True: fresh
    noise every iteration.
    Limits: ``vx_max_mps``, ``vx_min_mps``, ``wz_max_radps``, ``ax_max_mps2`` (speeding up),
    ``ax_min_mps2`` (slowing down, negative), ``az_max_radps2``. ``control_dt_s`` is the period of
    :meth:`MPPIController.compute` calls (None: ``model_dt_s``), ``prune_distance_m`` the length
    of plan kept ahead of the robot, ``path_resolution_m`` the spacing the plan is resampled to.
    ``inflation_radius_m`` and ``cost_scaling_factor`` must be those of the cost map's inflation
    (they give the possible-collision cost). Critic weights and thresholds: module docstring
    (``goal_yaw``: ``"bearing"`` from the robot to the goal, ``"plan"`` the heading of the
    plan's last segment, ``"none"`` the goal angle critic off).

    Moving obstacles beyond the horizon (both off by default, so the planned navigator's
    follower is unchanged; the ``mppi`` navigator turns them on): ``lane_weight`` (> 0: on)
    scores where each trajectory *ends* against every predicted obstacle's lane
    (:func:`lane_dwell_cost`, ``lane_horizon_s`` ahead, ``lane_margin_m`` of extra clearance):
    a robot that stops in the path of an obstacle still seconds away is a collision waiting to
    happen, which the obstacles critic, limited to the horizon, does not see.
    ``escape_samples``: while any obstacle is predicted, five of the sampled sequences are
    replaced by constant commands (full speed ahead, full speed back, stop, and ahead while
    turning either way at half the turn limit): white noise averaged over the horizon moves a
    sample's end only a few centimetres from the mean's, too little to find the way out of an
    obstacle's lane from a standstill.
    ``unseen_reverse_weight`` (> 0: on; needs the ``seen_mask`` of :meth:`MPPIController.compute`):
    ``w sum_t dt`` over the poses of a trajectory that backs (``v < 0``) with the footprint's
    rear point (``radius`` behind the centre) on a cell the laser never saw: backing is for
    where the robot has looked (the paper robot's 200-degree laser leaves 160 degrees behind
    it unseen).
    """

    batch_size: PosInt = 2000
    time_steps: PosInt = 56
    model_dt_s: PosFloat = 0.05
    iteration_count: PosInt = 1
    temperature: PosFloat = 0.3
    gamma: NonNegFloat = 0.015
    vx_std_mps: PosFloat = 0.2
    wz_std_radps: PosFloat = 0.4
    vx_max_mps: PosFloat = 0.5
    vx_min_mps: FiniteFloat = -0.35
    wz_max_radps: PosFloat = 1.9
    ax_max_mps2: PosFloat = 3.0
    ax_min_mps2: NegFloat = -3.0
    az_max_radps2: PosFloat = 3.5
    retry_attempt_limit: NonNegInt = 1
    regenerate_noises: bool = False
    noise_bank_factor: PosInt = 4
    control_dt_s: PosFloat | None = None
    prune_distance_m: PosFloat = 1.7
    path_resolution_m: PosFloat = 0.05
    inflation_radius_m: NonNegFloat = 0.55
    cost_scaling_factor: NonNegFloat = 10.0
    constraint_weight: NonNegFloat = 4.0
    cost_weight: NonNegFloat = 3.81
    cost_critical_cost: NonNegFloat = 300.0
    cost_collision_cost: NonNegFloat = 1e6
    cost_near_goal_distance_m: NonNegFloat = 1.0
    cost_point_step: PosInt = 2
    cost_consider_footprint: bool | None = None
    goal_weight: NonNegFloat = 5.0
    goal_threshold_m: NonNegFloat = 1.4
    goal_angle_weight: NonNegFloat = 3.0
    goal_angle_threshold_m: NonNegFloat = 0.5
    goal_yaw: Literal["bearing", "plan", "none"] = "bearing"
    path_align_weight: NonNegFloat = 14.0
    path_align_threshold_m: NonNegFloat = 0.5
    path_align_offset: NonNegInt = 20
    path_align_point_step: PosInt = 4
    path_align_max_occupancy: NonNegFloat = 0.05
    path_follow_weight: NonNegFloat = 5.0
    path_follow_threshold_m: NonNegFloat = 1.4
    path_follow_offset: NonNegInt = 5
    path_angle_weight: NonNegFloat = 2.0
    path_angle_threshold_m: NonNegFloat = 0.5
    path_angle_offset: NonNegInt = 4
    path_angle_max_angle_rad: NonNegFloat = 1.0
    prefer_forward_weight: NonNegFloat = 5.0
    prefer_forward_threshold_m: NonNegFloat = 0.5
    obstacle_weight: NonNegFloat = 20.0
    obstacle_margin_m: PosFloat = 0.3
    obstacle_collision_cost: NonNegFloat = 1e6
    lane_weight: NonNegFloat = 0.0
    lane_horizon_s: PosFloat = 10.0
    lane_margin_m: NonNegFloat = 0.1
    escape_samples: bool = False
    unseen_reverse_weight: NonNegFloat = 0.0

    def __post_init__(self) -> None:  # the bound that joins two fields (the others are in the types)
        if self.vx_min_mps > self.vx_max_mps:
            raise ConfigError(type(self).__name__, "vx_min_mps",
                              f"must be <= vx_max_mps, got {self.vx_min_mps} and {self.vx_max_mps}")

    @property
    def horizon_s(self) -> float:
        return self.time_steps * self.model_dt_s


def scaled_to_speed(cfg: MPPIControllerConfig) -> MPPIControllerConfig:
    """``cfg`` with Nav2's sampling noise and temperature scaled to a speed limit below Nav2's
    0.5 m/s by ``k = vx_max / 0.5``: ``vx_std_mps``, ``temperature`` and ``gamma`` times ``k``.
    The distance-based critics' spread between samples shrinks by ``k`` with the noise, so the
    temperature follows it; the control cost ``gamma / std^2 sum u eps`` does not shrink (``u``
    and ``eps`` both scale by ``k``), so ``gamma`` must, or it outweighs the critics ``1 / k``
    times more than at Nav2's speed and holds ``u`` near zero (at 0.03 m/s the robot crept at
    a tenth of its limit). Unchanged at 0.5 m/s and above.

    >>> c = scaled_to_speed(MPPIControllerConfig(vx_max_mps=0.05))
    >>> round(c.vx_std_mps, 3), round(c.temperature, 3), round(c.gamma, 4)
    (0.02, 0.03, 0.0015)
    """
    if cfg.vx_max_mps >= _NAV2_VX_MAX_MPS:
        return cfg
    k = cfg.vx_max_mps / _NAV2_VX_MAX_MPS
    return dataclasses.replace(cfg, vx_std_mps=cfg.vx_std_mps * k, temperature=cfg.temperature * k,
                               gamma=cfg.gamma * k)


def tracker_config(context: NavContext, coast_unseen_s: float = 0.0, predict_sigma_k: float = 0.0,
                   reconfirm_s: float = 0.0, keep_cut_moving: bool = False,
                   associate_moving_only: bool = False) -> Any:
    """The laser tracker's :class:`~ftnav.perception.tracking.TrackerConfig` for a task: the
    defaults with the laser's range noise (so static surfaces' scattered returns make no track),
    and the options given (``TrackerConfig``'s ``coast_unseen_s``, ``predict_sigma_k``,
    ``reconfirm_s``, ``keep_cut_moving``, ``associate_moving_only``: off here, as in
    ``TrackerConfig``; the MPPI navigator and follower pass their ``tracker_*`` parameters,
    whose defaults turn all but ``predict_sigma_k`` on).

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig
    >>> ctx = NavContext(preset("qbot2"), LaserConfig(noise_std_m=0.02), None, 0.1, np.zeros((1, 2)), 0.2,
    ...                  np.zeros(3), 0.5)
    >>> tracker_config(ctx).range_noise_std_m
    0.02
    """
    from ftnav.perception.tracking import TrackerConfig

    noise = float(getattr(context.laser, "noise_std_m", 0.0) or 0.0) if context.laser is not None else 0.0
    return TrackerConfig(range_noise_std_m=noise if math.isfinite(noise) and noise > 0 else 0.0,
                         coast_unseen_s=float(coast_unseen_s), predict_sigma_k=float(predict_sigma_k),
                         reconfirm_s=float(reconfirm_s), keep_cut_moving=bool(keep_cut_moving),
                         associate_moving_only=bool(associate_moving_only))


def braked_command(last: tuple[float, float], brake: tuple[float, float]) -> tuple[float, float]:
    """The last command ``(v_mps, w_radps)`` brought ``brake`` = (dv, dw) closer to a stop within
    one control period (without reversing): what the navigator and the follower send when they
    cannot trust their inputs.

    >>> braked_command((0.5, -1.0), (0.2, 0.5))
    (0.3, -0.5)
    """
    v, w = last
    return (math.copysign(max(abs(v) - brake[0], 0.0), v), math.copysign(max(abs(w) - brake[1], 0.0), w))


def lane_dwell_cost(end_pose: NDArray[np.float64], end_v_mps: NDArray[np.float64],
                    obstacles_pred: NDArray[np.float64], model_dt_s: float, horizon_steps: int,
                    robot_radius_m: float, lane_horizon_s: float, margin_m: float = 0.1
                    ) -> NDArray[np.float64]:
    """The cost, in ``[0, M]`` (before a weight), of ending trajectories in the lanes of
    predicted obstacles: a plain numpy function (``K`` end states times ``M`` obstacles).

    Each obstacle's lane is the straight line its prediction moves along (the velocity is the
    prediction's first to last row), widened to ``radius + robot_radius_m + margin_m`` either
    side. A trajectory's end pose ``[x_m, y_m, theta_rad]`` (``horizon_steps`` model steps from
    now) inside a lane, *ahead* of its obstacle, is reached by it ``tau`` seconds after the
    horizon if the robot stays; it costs ``(1 - tau / lane_horizon_s) (0.5 + 0.5 depth)``
    (``depth`` in ``[0, 1]``: 1 on the lane's centre line, 0 at its edge, so the way out is
    downhill from the inside), times ``min(1, (t_exit - tau) / 1 s)`` with ``t_exit`` the time
    the robot needs to leave the lane sideways at its end speed ``end_v_mps`` and heading (0:
    it clears the lane before the obstacle arrives). Behind an obstacle (it moves away), or
    ``lane_horizon_s`` or more away, the cost is 0.

    Parameters
    ----------
    end_pose : (K, 3)
    end_v_mps : (K,)
    obstacles_pred : (T', M, 3)
        As :meth:`MPPIController.compute` takes them (row ``t`` is ``(t + 1) model_dt_s``
        ahead; NaN radius: none); fewer than 2 rows give no velocity, so no lanes.

    Returns
    -------
    (K,) float64

    >>> ob = np.array([[[0.0, y, 0.15]] for y in 2.0 - 0.1 * 0.05 * np.arange(1, 57)])  # 0.1 m/s down
    >>> ends = np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 3.0, 0.0]])  # in its way / beside / behind
    >>> lane_dwell_cost(ends, np.zeros(3), ob, 0.05, 56, 0.2, 20.0).round(3).tolist()
    [0.365, 0.0, 0.0]
    >>> float(lane_dwell_cost(ends[:1], np.array([0.2]), ob, 0.05, 56, 0.2, 20.0)[0])  # driving out in time
    0.0
    """
    pose = np.asarray(end_pose, dtype=np.float64).reshape(-1, 3)
    v_end = np.asarray(end_v_mps, dtype=np.float64).reshape(-1)
    ob = np.asarray(obstacles_pred, dtype=np.float64)
    out = np.zeros(len(pose))
    if ob.ndim != 3 or ob.shape[0] < 2 or ob.shape[1] == 0 or lane_horizon_s <= 0:
        return out
    t_end = horizon_steps * model_dt_s  # the end pose's time from now
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    for m in range(ob.shape[1]):
        first, last = ob[0, m], ob[-1, m]
        if not (np.isfinite(first).all() and np.isfinite(last).all() and first[2] >= 0):
            continue
        vel = (last[:2] - first[:2]) / ((ob.shape[0] - 1) * model_dt_s)
        speed = float(np.hypot(*vel))
        if speed < 1e-3:
            continue
        u = vel / speed
        n = np.array([-u[1], u[0]])
        o_end = first[:2] + vel * (t_end - model_dt_s)  # the obstacle at the end pose's time
        half = float(first[2]) + robot_radius_m + margin_m
        rel = pose[:, :2] - o_end
        along = rel @ u
        side = rel @ n
        inside = (np.abs(side) < half) & (along > -half)
        tau = np.maximum(along - half, 0.0) / speed
        inside &= tau < lane_horizon_s
        if not inside.any():
            continue
        v_n = v_end * (c * n[0] + s * n[1])  # end speed across the lane
        away = v_n * side > 0
        dist = np.where(away, half - np.abs(side), half + np.abs(side))
        with np.errstate(divide="ignore"):
            t_exit = np.where(np.abs(v_n) > 1e-6, dist / np.maximum(np.abs(v_n), 1e-6), np.inf)
        late = np.clip(t_exit - tau, 0.0, 1.0)
        depth = 1.0 - np.abs(side) / half
        cost = (1.0 - tau / lane_horizon_s) * (0.5 + 0.5 * depth) * late
        out += np.where(inside, cost, 0.0)
    return out


def robot_footprint(robot: Any) -> tuple[NDArray[np.float64], float]:
    """``(polygon (P, 2), radius_m)`` of a robot description; ``P == 0`` for a circle.

    Accepts :class:`ftnav.robot.diffdrive.RobotParams` (``radius_m``), an object with a polygon
    ``points_m`` ``(P, 2)`` (directly, or as its ``footprint`` attribute), or a bare ``(P, 2)``
    array. For a polygon, ``radius_m`` is its circumscribed radius.

    >>> from ftnav.robot.diffdrive import preset
    >>> poly, r = robot_footprint(preset("qbot2")); poly.shape, r
    ((0, 2), 0.175)
    >>> poly, r = robot_footprint([[0.3, 0.4], [-0.3, 0.4], [-0.3, -0.4], [0.3, -0.4]]); poly.shape, r
    ((4, 2), 0.5)
    """
    pts = None
    for obj in (robot, getattr(robot, "footprint", None)):
        if obj is None:
            continue
        if getattr(obj, "is_circle", False):  # a Footprint circle: its radius below
            break
        if getattr(obj, "points_m", None) is not None:
            pts = obj.points_m
            break
    if pts is None and not hasattr(robot, "radius_m") and not hasattr(robot, "footprint"):
        pts = robot
    if pts is not None:
        poly = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        if len(poly) < 3 or not np.all(np.isfinite(poly)):
            raise InputError("robot", "footprint", f"polygon needs >= 3 finite points, got {poly.shape}")
        return np.ascontiguousarray(poly), footprint_radii(poly)[1]
    r = float(getattr(robot, "radius_m", getattr(getattr(robot, "footprint", None), "radius_m", np.nan)))
    if not (math.isfinite(r) and r > 0):
        raise InputError("robot", "radius_m", f"must be > 0, got {r}")
    return np.zeros((0, 2)), r


def _densify(path: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Resample a polyline ``(N, 2)`` so that no two consecutive points are more than ``step``
    apart (the original points kept)."""
    if len(path) < 2:
        return path.copy()
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(int(math.ceil(np.hypot(*(b - a)) / step)), 1)
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.vstack(out)


class MPPIController:
    """The MPPI optimiser (module docstring), usable by any planner as its local controller.

    Parameters
    ----------
    config : MPPIControllerConfig
    robot : robot description for :func:`robot_footprint` (default: a 0.2 m circle) and, when it
        has them, ``wheel_base_m`` and ``v_wheel_max_mps`` (the constraint critic's wheel limit).

    >>> from ftnav.robot.diffdrive import preset
    >>> ctl = MPPIController(MPPIControllerConfig(batch_size=200), preset("qbot2"))
    >>> ctl.reset(np.random.default_rng(0))
    >>> ctl.set_plan(np.array([[0.0, 0.0], [2.0, 0.0]]))
    >>> cm = Grid(np.zeros((80, 80), np.uint8), 0.05, (-2.0, -2.0))
    >>> v = w = 0.0
    >>> for _ in range(20):
    ...     v, w = ctl.compute(np.zeros(3), np.array([v, w]), cm)
    >>> 0.3 < v <= 0.5, abs(w) < 0.5
    (True, True)
    """

    def __init__(self, config: MPPIControllerConfig | None = None, robot: Any = None) -> None:
        self.config = config if config is not None else MPPIControllerConfig()
        self.robot = robot
        poly, radius = robot_footprint(robot) if robot is not None else (np.zeros((0, 2)), 0.2)
        self.footprint_poly_ = poly
        self.footprint_radius_ = radius
        self.half_base_ = 0.5 * float(getattr(robot, "wheel_base_m", 0.0) or 0.0)
        self.v_wheel_max_ = float(getattr(robot, "v_wheel_max_mps", np.inf) or np.inf)
        cfg = self.config
        self.n_shift_ = max(1, int(round((cfg.control_dt_s or cfg.model_dt_s) / cfg.model_dt_s)))
        self.rng_: np.random.Generator | None = None
        self.noise_bank_: NDArray[np.float32] | None = None
        self.u_ = np.zeros((cfg.time_steps, 2))
        self.plan_ = np.zeros((0, 2))
        self.closest_ = 0
        self.status_ = "idle"
        self.info_: dict[str, Any] = {}
        self.trajectory_ = np.zeros((cfg.time_steps, 3))

    # ------------------------------------------------------------------ interface
    def reset(self, rng: np.random.Generator) -> None:
        """Zero the warm start; draw all future noise from ``rng``."""
        self.rng_ = rng
        cfg = self.config
        self.u_ = np.zeros((cfg.time_steps, 2))
        self.noise_bank_ = None if cfg.regenerate_noises else self._noise(cfg.noise_bank_factor * cfg.batch_size)
        self.closest_ = 0
        self.status_ = "idle"
        self.info_ = {}

    def set_plan(self, path_xy: ArrayLike) -> None:
        """Follow ``path_xy`` ``(N, 2)`` (m, world frame; its last point is the goal)."""
        p = validate_waypoints(path_xy, "MPPIController.set_plan")
        self.plan_ = _densify(p, self.config.path_resolution_m)
        self.closest_ = 0

    def compute(self, pose: ArrayLike, velocity: ArrayLike, costmap: Grid,
                obstacles_pred: ArrayLike | None = None,
                seen_mask: NDArray[np.bool_] | None = None) -> tuple[float, float]:
        """One control cycle: the command ``(v_mps, w_radps)``.

        Parameters
        ----------
        pose : (3,)
            Robot pose ``[x_m, y_m, theta_rad]`` (world frame, like the plan and the cost map).
        velocity : (2,)
            Current ``[v_mps, w_radps]`` (the acceleration limits apply relative to it).
        costmap : Grid
            ``uint8`` Nav2 costs (254 lethal, 253 inscribed, 255 unknown), built with the
            footprint's inscribed radius, ``inflation_radius_m`` and ``cost_scaling_factor``.
        obstacles_pred : (T', M, 3), optional
            Predicted obstacle discs ``[x_m, y_m, radius_m]``; row ``t`` is the prediction
            ``(t + 1) model_dt_s`` ahead (rows beyond ``T'`` repeat the last; NaN radius = none).
        seen_mask : (H, W) bool, optional
            Cells of ``costmap`` the laser has seen (``unseen_reverse_weight``); None: all seen.
        """
        if self.rng_ is None:
            raise RuntimeError("MPPIController.compute() called before reset()")
        if len(self.plan_) == 0:
            raise RuntimeError("MPPIController.compute() called before set_plan()")
        cfg = self.config
        x = np.asarray(pose, dtype=np.float64).reshape(-1)
        vel = np.asarray(velocity, dtype=np.float64).reshape(-1)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise InputError("MPPIController.compute", "pose", f"must be 3 finite numbers, got {pose!r}")
        if vel.shape != (2,) or not np.all(np.isfinite(vel)):
            raise InputError("MPPIController.compute", "velocity", f"must be 2 finite numbers, got {velocity!r}")
        grid = np.ascontiguousarray(costmap.data, dtype=np.uint8)
        obs = self._obstacles(obstacles_pred)
        state = np.array([x[0], x[1], x[2], vel[0], vel[1]])
        path = self._prune(x)
        res = float(costmap.resolution_m)
        path_valid = self._path_valid(path, grid, res, costmap.origin_xy_m)
        goal = self._goal(path, x)
        d_goal = float(np.hypot(goal[0] - x[0], goal[1] - x[1]))
        fp = self._footprint_args(res)
        dt = cfg.model_dt_s
        limits = ((cfg.vx_min_mps, cfg.vx_max_mps), cfg.wz_max_radps,
                  (cfg.ax_max_mps2 * dt, -cfg.ax_min_mps2 * dt, cfg.az_max_radps2 * dt))
        status = "ok"
        predicted = obs.shape[0] > 0 and obs.shape[1] > 0 and bool(np.any(obs[0, :, 2] >= 0))
        lanes = predicted and cfg.lane_weight > 0
        escape = predicted and cfg.escape_samples
        lane = np.zeros(cfg.batch_size)
        blind = None
        if seen_mask is not None and cfg.unseen_reverse_weight > 0:
            blind = ~np.asarray(seen_mask, dtype=bool)
            if blind.shape != grid.shape:
                raise InputError("MPPIController.compute", "seen_mask",
                                 f"must have the cost map's shape {grid.shape}, got {blind.shape}")
        for attempt in range(cfg.retry_attempt_limit + 1):
            for _ in range(cfg.iteration_count):
                if self.noise_bank_ is None:
                    eps = self._noise(cfg.batch_size)
                else:
                    eps = self.noise_bank_[self.rng_.integers(0, len(self.noise_bank_), cfg.batch_size)]
                if escape:
                    eps = self._escape(eps)
                ctrl, traj = K.rollout(self.u_, eps, state, dt, *limits)
                path_idx, w_active = self._path_indices(traj, path, path_valid, x, d_goal)
                costs, parts, collide = K.score(
                    traj, ctrl, dt, grid, res, costmap.origin_xy_m, fp,
                    self._params(d_goal, w_active), goal, path, self._path_s(path), path_valid,
                    path_idx, obs)
                if blind is not None:
                    costs = costs + self._unseen_reverse(traj, ctrl, blind, res, costmap.origin_xy_m)
                if lanes:
                    lane = cfg.lane_weight * lane_dwell_cost(
                        traj[:, -1], ctrl[:, -1, 0], obs, dt, cfg.time_steps, self.footprint_radius_,
                        cfg.lane_horizon_s, cfg.lane_margin_m)
                    costs = costs + lane
                self._update(ctrl, costs, state, limits)
            if not collide.all():
                break
            self.u_[:] = 0.0
            status = "no_valid_control" if attempt == cfg.retry_attempt_limit else "retry"
        if status == "no_valid_control":
            v, w = self._brake(vel)
        else:
            v, w = float(self.u_[0, 0]), float(self.u_[0, 1])
            if self.half_base_ > 0 and math.isfinite(self.v_wheel_max_):
                v, w = saturate_wheels(v, w, 2 * self.half_base_, self.v_wheel_max_)
            up, down = limits[2][0], limits[2][1]
            lo, hi = (vel[0] - down, vel[0] + up) if vel[0] >= 0 else (vel[0] - up, vel[0] + down)
            v = float(min(max(v, lo), hi))  # the wheel saturation may not brake harder than allowed
        self.status_ = status
        sm = np.exp(-(costs - costs.min()) / cfg.temperature)
        sm /= sm.sum()
        self.trajectory_ = K.rollout(self.u_, np.zeros((1, cfg.time_steps, 2)), state, dt, *limits)[1][0]
        self.info_ = {"status": status, "goal_distance_m": d_goal,
                      "collide_fraction": float(collide.mean()), "min_cost": float(costs.min()),
                      "n_path": int(len(path)), "follow_index": int(path_idx[0])}
        self.info_.update({f"critic_{n}": float(c) for n, c in zip(K.CRITIC_NAMES, sm @ parts, strict=True)})
        self.info_["critic_lane"] = float(sm @ lane)
        # warm start for the next call
        n = min(self.n_shift_, cfg.time_steps - 1)
        self.u_[:-n] = self.u_[n:].copy()
        self.u_[-n:] = self.u_[-n - 1]
        return v, w

    # ------------------------------------------------------------------ pieces
    def _noise(self, n: int) -> NDArray[np.float32]:
        cfg = self.config
        assert self.rng_ is not None
        eps = self.rng_.standard_normal((n, cfg.time_steps, 2), dtype=np.float32)
        eps *= np.array([cfg.vx_std_mps, cfg.wz_std_radps], dtype=np.float32)
        return eps

    def _unseen_reverse(self, traj: NDArray[np.float64], ctrl: NDArray[np.float64], blind: NDArray[np.bool_],
                        res: float, origin: tuple[float, float]) -> NDArray[np.float64]:
        """``unseen_reverse_weight`` cost ``(K,)`` of backing onto unseen cells (outside the
        window counts as unseen)."""
        cfg = self.config
        r = self.footprint_radius_
        bx = traj[..., 0] - r * np.cos(traj[..., 2])
        by = traj[..., 1] - r * np.sin(traj[..., 2])
        ix = np.floor((bx - origin[0]) / res).astype(np.int64)
        iy = np.floor((by - origin[1]) / res).astype(np.int64)
        inside = (ix >= 0) & (iy >= 0) & (ix < blind.shape[1]) & (iy < blind.shape[0])
        unseen = np.ones(ix.shape, dtype=bool)
        unseen[inside] = blind[iy[inside], ix[inside]]
        backing = ctrl[..., 0] < -1e-3
        return cfg.unseen_reverse_weight * cfg.model_dt_s * np.count_nonzero(backing & unseen, axis=1)

    def _escape(self, eps: NDArray) -> NDArray:
        """``eps`` with its first rows replaced so that their controls are the escape commands
        (``escape_samples``): ahead at full speed, back at full speed, stop, ahead turning
        either way at half the turn limit (the rollout's limits then apply as to any sample)."""
        cfg = self.config
        cands = [(cfg.vx_max_mps, 0.0), (cfg.vx_min_mps, 0.0), (0.0, 0.0),
                 (cfg.vx_max_mps, 0.5 * cfg.wz_max_radps), (cfg.vx_max_mps, -0.5 * cfg.wz_max_radps)]
        out = np.array(eps, copy=True)
        for j, (v, w) in enumerate(cands[:len(out)]):
            out[j, :, 0] = v - self.u_[:, 0]
            out[j, :, 1] = w - self.u_[:, 1]
        return out

    def _obstacles(self, obstacles_pred: ArrayLike | None) -> NDArray[np.float64]:
        if obstacles_pred is None:
            return np.zeros((0, 0, 3))
        o = np.asarray(obstacles_pred, dtype=np.float64)
        if o.ndim != 3 or o.shape[2] != 3:
            raise InputError("MPPIController.compute", "obstacles_pred",
                             f"must have shape (T, M, 3), got {o.shape}")
        return np.ascontiguousarray(o)

    def _prune(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The plan from the point closest to the robot (searched forward within
        ``prune_distance_m`` of the last closest one) to ``prune_distance_m`` beyond it."""
        p = self.plan_
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
        i0 = self.closest_
        win = np.flatnonzero(s <= s[i0] + self.config.prune_distance_m)
        win = win[win >= i0]
        d = np.hypot(p[win, 0] - x[0], p[win, 1] - x[1])
        i = int(win[int(np.argmin(d))])
        self.closest_ = i
        j = int(np.searchsorted(s, s[i] + self.config.prune_distance_m, side="right"))
        return np.ascontiguousarray(p[i:max(j, i + 1)])

    @staticmethod
    def _path_s(path: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])

    @staticmethod
    def _path_valid(path, grid, res, origin) -> NDArray[np.bool_]:
        ix = np.floor((path[:, 0] - origin[0]) / res).astype(np.int64)
        iy = np.floor((path[:, 1] - origin[1]) / res).astype(np.int64)
        ok = (ix >= 0) & (iy >= 0) & (ix < grid.shape[1]) & (iy < grid.shape[0])
        c = np.zeros(len(path), dtype=np.int64)
        c[ok] = grid[iy[ok], ix[ok]]
        return (c < INSCRIBED) | (c == 255)

    def _goal(self, path: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        g = self.plan_[-1]
        if self.config.goal_yaw == "bearing" and np.hypot(g[0] - x[0], g[1] - x[1]) > 1e-9:
            yaw = math.atan2(g[1] - x[1], g[0] - x[0])
        elif len(self.plan_) >= 2:
            a = self.plan_[-2]
            yaw = math.atan2(g[1] - a[1], g[0] - a[0])
        else:
            yaw = float(x[2])
        return np.array([g[0], g[1], yaw])

    def _footprint_args(self, res: float) -> tuple:
        cfg = self.config
        poly = self.footprint_poly_
        consider = cfg.cost_consider_footprint if cfg.cost_consider_footprint is not None else len(poly) > 0
        if consider and len(poly) == 0:
            consider = False  # a circle is exactly its centre cost against the inscribed band
        if consider:
            r_in, r_out = footprint_radii(poly)
            reach = r_out + math.sqrt(2.0) * res  # the footprint's cells lie within this of the centre
            poss = compute_cost(reach, r_in, cfg.cost_scaling_factor) if reach <= cfg.inflation_radius_m else 0
        else:
            poss = INSCRIBED
        return (poly, self.footprint_radius_, bool(consider), int(poss))

    def _path_indices(self, traj, path, path_valid, x, d_goal):
        cfg = self.config
        n = len(path)
        far = K.furthest_path_index(traj, path)
        follow = min(far + cfg.path_follow_offset, n - 1)
        while not path_valid[follow] and follow < n - 1:
            follow += 1
        angle = min(far + cfg.path_angle_offset, n - 1)
        align = d_goal >= cfg.path_align_threshold_m and far >= cfg.path_align_offset
        if align:
            bad = int(np.count_nonzero(~path_valid[:far]))
            align = not (bad > 2 and bad / max(far, 1) > cfg.path_align_max_occupancy)
        bearing = math.atan2(path[angle, 1] - x[1], path[angle, 0] - x[0])
        angle_on = (d_goal >= cfg.path_angle_threshold_m
                    and abs(angle_diff(bearing, float(x[2]))) > cfg.path_angle_max_angle_rad)
        return np.array([follow, angle, far], dtype=np.int64), (align, angle_on)

    def _params(self, d_goal: float, active: tuple[bool, bool]) -> tuple:
        cfg = self.config
        align_on, angle_on = active
        fpar = np.array([
            cfg.constraint_weight, cfg.vx_min_mps, cfg.vx_max_mps, self.half_base_, self.v_wheel_max_,
            cfg.cost_weight / 254.0, cfg.cost_critical_cost, cfg.cost_collision_cost,
            cfg.goal_weight if d_goal < cfg.goal_threshold_m else 0.0,
            cfg.goal_angle_weight if cfg.goal_yaw != "none" and d_goal < cfg.goal_angle_threshold_m else 0.0,
            cfg.path_align_weight if align_on else 0.0,
            cfg.path_follow_weight if d_goal >= cfg.path_follow_threshold_m else 0.0,
            cfg.path_angle_weight if angle_on else 0.0,
            cfg.prefer_forward_weight if d_goal >= cfg.prefer_forward_threshold_m else 0.0,
            cfg.obstacle_weight, cfg.obstacle_margin_m, cfg.obstacle_collision_cost,
            float(np.max(np.hypot(*self.footprint_poly_.T))) if len(self.footprint_poly_) else self.footprint_radius_,
        ])
        ipar = np.array([cfg.cost_point_step, int(d_goal < cfg.cost_near_goal_distance_m),
                         cfg.path_align_point_step], dtype=np.int64)
        return fpar, ipar

    def _update(self, ctrl, costs, state, limits) -> None:
        cfg = self.config
        new, _ = K.weighted_mean_control(ctrl, self.u_, costs, (cfg.gamma / cfg.vx_std_mps**2,
                                                                cfg.gamma / cfg.wz_std_radps**2),
                                         cfg.temperature)
        # constrain the mean sequence from the current velocity (as a single zero-noise rollout)
        self.u_ = K.rollout(new, np.zeros((1, cfg.time_steps, 2)), state, cfg.model_dt_s, *limits)[0][0]

    def _brake(self, vel: NDArray[np.float64]) -> tuple[float, float]:
        cfg = self.config
        dt = cfg.model_dt_s
        dv = -cfg.ax_min_mps2 * dt
        dw = cfg.az_max_radps2 * dt
        v = float(np.sign(vel[0]) * max(abs(vel[0]) - dv, 0.0))
        w = float(np.sign(vel[1]) * max(abs(vel[1]) - dw, 0.0))
        return v, w


# =========================================================================== navigator


@config_dataclass
class MPPIConfig(MPPIControllerConfig):
    """The ``mppi`` navigator: :class:`MPPIControllerConfig` plus the local cost map and the task.

    Attributes (beyond the controller's)
    ----------
    speed_from_scenario : bool
        True: ``vx_max_mps`` is the scenario's and robot's limit ``min(v_max_mps, v_wheel_max)``
        (Nav2's 0.5 m/s default applies when False); ``wz_max_radps`` and the accelerations are
        always capped by the wheels (``2 v_wheel_max / b``, ``a_wheel``, ``2 a_wheel / b``).
    costmap_width_m : float or None
        Side of the rolling window (m); None: twice the distance the horizon covers at
        ``vx_max`` plus the circumscribed radius and 0.5 m, at least 5 m (Nav2's default is
        3 m; with it the local plan aimed only 0.75 m ahead, inside the window, and chose
        narrow high-cost gaps the robot then stalled in front of).
    costmap_resolution_m : float
    waypoint_tolerance_m : float
        Intermediate waypoints count as reached within this distance (m).
    goal_tolerance_m : float or None
        Stop within this distance of the goal (m); None: half the scenario's tolerance.
    min_valid_fraction : float
        Below this fraction of valid beams the scan is not trusted and the robot brakes.
    plan_cost_weight : float
        Cost-map penalty of the local plan (:func:`local_plan`).
    predict_obstacles : bool
        Track moving obstacles with :class:`ftnav.perception.tracking.Tracker` on the robot's own
        laser (with the scenario's known map when it has one) and give their predictions to the
        obstacles critic (a ``predictor`` given to the constructor takes precedence).
    scale_to_speed : bool
        As :class:`MPPIFollowerConfig`: below Nav2's 0.5 m/s, ``vx_std_mps`` and ``temperature``
        are scaled by ``vx_max / 0.5``, and the path critics' point offsets by the fraction of
        Nav2's horizon distance (0.5 m/s x 2.8 s) that this horizon covers.
    tracker_coast_unseen_s, tracker_predict_sigma_k : float
        The tracker's coasting while unseen or merged (s; default 4) and velocity-aware
        inflation (standard deviations; 0, off: it made the robot no safer):
        :class:`ftnav.perception.tracking.TrackerConfig`'s ``coast_unseen_s`` and
        ``predict_sigma_k``.
    tracker_reconfirm_s, tracker_keep_cut_moving, tracker_associate_moving_only :
        The tracker's quick re-confirmation (s; default 3), keeping of cut clusters that show
        motion (default True) and association with moving clusters only (default True):
        ``TrackerConfig``'s ``reconfirm_s``, ``keep_cut_moving``, ``associate_moving_only``.
        These four are on for the ``mppi`` navigator (session 7, tuning seeds 6000-6031: the
        causes of the moving-obstacle collisions; on the evaluation equal rates, every collision
        predicted: README); DWA and the MPPI follower keep the plain tracker.
    lane_weight, escape_samples :
        :class:`MPPIControllerConfig`'s lane cost beyond the horizon (here 30 by default) and
        escape samples (here on): session 8, the evaluation's moving-obstacle collisions were
        all predicted, the robot stopped, crawling or backing in the obstacle's way (README).
    unseen_reverse_weight :
        :class:`MPPIControllerConfig`'s cost of backing onto cells the laser never saw (on the
        rolling cost map's memory, :meth:`~ftnav.perception.local_costmap.LocalCostmap.seen_mask`).
        Off (0) by default: on tuning seeds 7000-7063 at 100 per second it left 3 of 16 static
        worlds stuck against 1 without it, and the moving-obstacle worlds had no fewer
        collisions (the backing collision it was meant for, 7045, stayed: that box was not in
        the cost map's unseen cells).
    """

    speed_from_scenario: bool = True
    costmap_width_m: PosFloat | None = None
    costmap_resolution_m: PosFloat = 0.05
    waypoint_tolerance_m: PosFloat = 0.3
    goal_tolerance_m: PosFloat | None = None
    min_valid_fraction: UnitFloat = 0.5
    plan_cost_weight: NonNegFloat = 3.0
    predict_obstacles: bool = True
    scale_to_speed: bool = True
    tracker_coast_unseen_s: NonNegFloat = 4.0
    tracker_predict_sigma_k: NonNegFloat = 0.0
    tracker_reconfirm_s: NonNegFloat = 3.0
    tracker_keep_cut_moving: bool = True
    tracker_associate_moving_only: bool = True
    lane_weight: NonNegFloat = 30.0
    escape_samples: bool = True
    unseen_reverse_weight: NonNegFloat = 0.0


class MPPINavigator:
    """Goal-directed MPPI on a rolling laser cost map (:mod:`ftnav.perception.local_costmap`).

    Each step the plan is the straight polyline from the pose estimate through the remaining
    waypoints; the controller's path critics follow it where it is free and give way to the cost
    critic where the laser shows it blocked. ``predictor`` (optional) maps an observation to
    predicted obstacles ``(T, M, 3)`` for the obstacles critic (no navigator reads ground truth).
    Within the goal tolerance, on a bad pose or scan, and when the controller finds no valid
    control, the robot brakes at its deceleration limits.

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig, LaserScan
    >>> lc = LaserConfig(n_beams=90, fov_rad=2 * np.pi)
    >>> ctx = NavContext(preset("qbot2"), lc, None, 0.1, np.array([[3.0, 0.0]]), 0.2, np.zeros(3), 0.5)
    >>> nav = MPPINavigator(MPPIConfig(batch_size=300))
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> scan = LaserScan(np.full(90, 4.0), lc.angles_rad, np.ones(90, bool), 0.02, 4.0)
    >>> cmd = nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan))
    >>> cmd.mode, 0.0 < cmd.v_mps <= 0.15 + 1e-9
    ('mppi', True)
    """

    def __init__(self, config: MPPIConfig | None = None,
                 predictor: Callable[[Observation], NDArray[np.float64] | None] | None = None) -> None:
        self.config = config if config is not None else MPPIConfig()
        self.predictor = predictor
        self.telemetry: dict[str, Any] = {}
        self.context_: NavContext | None = None
        self.controller_: MPPIController | None = None
        self.costmap_: LocalCostmap | None = None
        self.tracker_: Any = None
        self.waypoints_ = np.zeros((1, 2))
        self.index_ = 0
        self.last_cmd_ = (0.0, 0.0)

    def controller_config(self, context: NavContext) -> MPPIControllerConfig:
        """The controller's parameters with the limits resolved against the robot and task."""
        cfg = self.config
        return resolve_controller_config(cfg, context, speed_from_scenario=cfg.speed_from_scenario,
                                         inflation_radius_m=self._inflation_radius(context),
                                         cost_scaling_factor=cfg.cost_scaling_factor)

    def _inflation_radius(self, context: NavContext) -> float:
        poly, r = robot_footprint(context.robot)
        reach = r + math.sqrt(2.0) * self.config.costmap_resolution_m
        return float(max(self.config.inflation_radius_m, reach + self.config.costmap_resolution_m))

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        cfg = self.config
        self.context_ = context
        ccfg = self.controller_config(context)
        if cfg.scale_to_speed:
            ccfg = scaled_to_speed(ccfg)
        self.controller_ = MPPIController(ccfg, context.robot)
        self.controller_.reset(rng)
        self.tracker_ = None
        if cfg.predict_obstacles and self.predictor is None:
            from ftnav.perception.tracking import Tracker

            self.tracker_ = Tracker(tracker_config(context, cfg.tracker_coast_unseen_s, cfg.tracker_predict_sigma_k,
                                                   cfg.tracker_reconfirm_s, cfg.tracker_keep_cut_moving,
                                                   cfg.tracker_associate_moving_only),
                                    context.known_map)
        poly, r = robot_footprint(context.robot)
        inscribed = footprint_radii(poly)[0] if len(poly) else r
        width = cfg.costmap_width_m
        if width is None:
            width = max(5.0, 2.0 * (ccfg.vx_max_mps * ccfg.horizon_s + r + 0.5))
        self.costmap_ = LocalCostmap(LocalCostmapConfig(
            width_m=float(width), resolution_m=cfg.costmap_resolution_m, inscribed_radius_m=float(inscribed),
            inflation_radius_m=ccfg.inflation_radius_m, cost_scaling_factor=ccfg.cost_scaling_factor))
        self.goal_tol_ = goal_stop_tolerance(cfg.goal_tolerance_m, context)
        self.brake_ = (-ccfg.ax_min_mps2 * context.control_dt_s, ccfg.az_max_radps2 * context.control_dt_s)
        self.last_cmd_ = (0.0, 0.0)
        self.telemetry = {}
        self.set_waypoints(context.waypoints_xy_m)

    def set_waypoints(self, waypoints: ArrayLike) -> None:
        """Head for a new sequence of waypoints ``(K, 2)`` (m); the last is the goal."""
        self.waypoints_ = validate_waypoints(waypoints, _SRC)
        self.index_ = 0

    def _emit(self, v: float, w: float, mode: str, **extra: Any) -> Command:
        self.last_cmd_ = (float(v), float(w))
        tele: dict[str, Any] = {"v_mps": float(v), "w_radps": float(w), "mode": mode, "reason": "",
                                "goal_distance_m": np.nan, "target_index": int(self.index_)}
        tele.update(extra)
        self.telemetry = tele
        return Command(float(v), float(w), mode)

    def _brake(self, mode: str, **extra: Any) -> Command:
        return self._emit(*braked_command(self.last_cmd_, self.brake_), mode, **extra)

    def step(self, obs: Observation) -> Command:
        if self.context_ is None or self.controller_ is None or self.costmap_ is None:
            raise RuntimeError("MPPINavigator.step() called before reset()")
        cfg = self.config
        pose = np.asarray(obs.pose, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            return self._brake("bad_pose", reason="pose estimate is not finite (3,)")
        wp = self.waypoints_
        d_goal = float(np.hypot(*(wp[-1] - pose[:2])))
        if d_goal <= self.goal_tol_:
            self.index_ = len(wp) - 1
            return self._brake("goal", goal_distance_m=d_goal)
        k = self.index_
        while k < len(wp) - 1 and np.hypot(*(wp[k] - pose[:2])) < cfg.waypoint_tolerance_m:
            k += 1
        self.index_ = k
        if obs.laser is None:
            return self._brake("invalid_scan", reason="no laser scan", goal_distance_m=d_goal)
        r = np.asarray(obs.laser.ranges_m, dtype=float)
        with np.errstate(invalid="ignore"):
            n_valid = int(np.count_nonzero(np.isfinite(r) & (r >= obs.laser.range_min_m)
                                           | np.asarray(obs.laser.no_return, dtype=bool)))
        if r.size == 0 or n_valid < cfg.min_valid_fraction * r.size:
            return self._brake("invalid_scan", goal_distance_m=d_goal,
                               reason=f"{r.size - n_valid} of {r.size} beams invalid")
        if self.tracker_ is not None:
            self.tracker_.update(float(obs.t_s), pose, obs.laser)
        grid = self.costmap_.update(pose, obs.laser)
        plan, planned = local_plan(grid, pose[:2], wp[k:], cfg.plan_cost_weight)
        self.controller_.set_plan(plan)
        ccfg = self.controller_.config
        pred = None
        if self.predictor is not None:
            pred = self.predictor(obs)
        elif self.tracker_ is not None:
            pred = self.tracker_.predict(ccfg.time_steps, ccfg.model_dt_s)
        seen = self.costmap_.seen_mask() if ccfg.unseen_reverse_weight > 0 else None
        v, w = self.controller_.compute(pose, np.array(self.last_cmd_), grid, pred, seen)
        info = self.controller_.info_
        if info["status"] == "no_valid_control":
            return self._emit(v, w, "no_valid_control", goal_distance_m=d_goal,
                              reason="every sampled trajectory collides")
        extra = {key: val for key, val in info.items() if key.startswith("critic_")}
        return self._emit(v, w, "mppi", goal_distance_m=d_goal, local_plan=bool(planned),
                          n_predicted=int(pred.shape[1]) if pred is not None else 0,
                          collide_fraction=info["collide_fraction"], min_cost=info["min_cost"],
                          centre_cost=int(_centre_cost(grid, pose)), **extra)


def local_plan(grid: Grid, xy: ArrayLike, waypoints: ArrayLike,
               cost_weight: float = 3.0) -> tuple[NDArray[np.float64], bool]:
    """The plan ``(N, 2)`` the navigator hands the controller, and whether A* found it.

    A cost-aware A* (:func:`ftnav.planning.astar.astar`, cells ``>= 253`` blocked, the others
    costing ``cost_weight * cost / 252``) on the rolling cost map from the robot ``xy`` to the
    next waypoint, or, when that lies outside the window, to the point where the straight line to
    it leaves the window (1 m inside the border), snapped to the nearest free cell within 1 m;
    the remaining waypoints follow as straight segments. Without a path: the straight polyline
    through the waypoints (the cost critic then steers around what blocks it).

    >>> g = Grid(np.zeros((41, 41), np.uint8), 0.1, (-2.05, -2.05)); g.data[15:26, 25] = 254
    >>> plan, ok = local_plan(g, [0.0, 0.0], [[1.5, 0.0]])
    >>> ok, plan[-1].tolist(), bool(np.abs(plan[:, 1]).max() > 0.5)
    (True, [1.5, 0.0], True)
    """
    from ftnav.errors import PlanningError
    from ftnav.planning.astar import astar

    p0 = np.asarray(xy, dtype=float).reshape(2)
    wps = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    straight = np.vstack([p0, wps])
    data = np.asarray(grid.data)
    res = grid.resolution_m
    x0, x1, y0, y1 = grid.extent_m
    margin = min(1.0, 0.25 * (x1 - x0))
    target = wps[0]
    d = target - p0
    inner = (x0 + margin, x1 - margin, y0 + margin, y1 - margin)
    clipped = not (inner[0] <= target[0] <= inner[1] and inner[2] <= target[1] <= inner[3])
    if clipped:
        t = 1.0
        for ax, lo, hi in ((0, inner[0], inner[1]), (1, inner[2], inner[3])):
            if d[ax] > 0:
                t = min(t, (hi - p0[ax]) / d[ax])
            elif d[ax] < 0:
                t = min(t, (lo - p0[ax]) / d[ax])
        target = p0 + max(t, 0.0) * d
    occ = (data >= INSCRIBED) & (data != 255)
    cost = np.where(occ | (data == 255), 0.0, data.astype(float) * (cost_weight / 252.0))
    ix, iy, ok = grid.world_to_cell(np.vstack([p0, target]))
    if not ok.all():
        return straight, False
    try:
        r = astar(occ, (int(ix[0]), int(iy[0])), (int(ix[1]), int(iy[1])), cell_cost=cost,
                  snap_radius_cells=1.0 / res)
    except PlanningError:
        return straight, False
    cells = grid.cell_to_world(r.cells[:, 0], r.cells[:, 1])
    rest = wps if clipped else wps[1:]
    if not clipped:
        cells[-1] = wps[0]
    return np.vstack([p0, cells[1:], rest]), True


def _centre_cost(grid: Grid, pose: NDArray[np.float64]) -> int:
    ix, iy, ok = grid.world_to_cell(pose[None, :2])
    return int(grid.data[iy[0], ix[0]]) if ok[0] else 0


# =========================================================================== path follower


@config_dataclass
class MPPIFollowerConfig(MPPIControllerConfig):
    """``follower_params`` of the planned navigator's ``mppi`` follower: the controller's
    parameters plus how the limits and the goal are resolved.

    Attributes (beyond the controller's)
    ----------
    speed_from_scenario : bool
        As :class:`MPPIConfig`: ``vx_max_mps`` is the scenario's and robot's limit.
    goal_tolerance_m : float or None
        The leg counts as done within this distance of its last point (m); None: half the
        scenario's tolerance.
    predict_obstacles : bool
        Track moving obstacles with :class:`ftnav.perception.tracking.Tracker` on the robot's own
        laser (with the scenario's known map when it has one) and give their predictions to the
        obstacles critic.
    scale_to_speed : bool
        Nav2's sampling noise and temperature are tuned for its 0.5 m/s: when the resolved speed
        limit ``vx_max`` is lower, ``vx_std_mps`` and ``temperature`` are multiplied by
        ``vx_max / 0.5`` (the distance-based critics' spread between samples shrinks by that
        factor too), so a slow robot (the thesis' 0.03 m/s) is not driven by clipped noise.

    tracker_coast_unseen_s, tracker_predict_sigma_k : float
        The tracker's coasting while unseen or merged (s) and velocity-aware
        inflation (standard deviations; 0, off: it made the robot no safer):
        :class:`ftnav.perception.tracking.TrackerConfig`'s ``coast_unseen_s`` and
        ``predict_sigma_k``.
    tracker_reconfirm_s, tracker_keep_cut_moving, tracker_associate_moving_only :
        The tracker's quick re-confirmation (s), keeping of cut clusters that show motion and
        association with moving clusters only:
        ``TrackerConfig``'s ``reconfirm_s``, ``keep_cut_moving``, ``associate_moving_only``.
        All off by default: with them all on, planned + mppi collided in 7 of the 40
        moving-obstacle worlds of the session-7 evaluation, against 3 (README). The
        ``planned+mppi`` variant of the scale check turns them on again, with ``vx_min_mps``
        0 (no backing) and the yield rule (session 8,
        :data:`ftnav.experiments.batch.VARIANT_OWN_WORLD_PARAMS`), as the ``mppi`` navigator
        has them (all but ``predict_sigma_k``).

    yield_time_s : float
        The yield rule (:mod:`ftnav.control.mppi_follow_yield`; 0, the default: off). When a
        moving track would come within the robot's radius + its own + ``yield_margin_m`` of the
        standing robot within this many seconds, and the robot's last command was slower than
        ``yield_speed_mps``, the controller steers to a point ``yield_distance_m`` beside the
        track's line of motion (on the robot's side; the other side when that one is not free
        in the cost map) until no track threatens it for ``yield_hold_s``; telemetry ``yield``.
    yield_margin_m, yield_speed_mps, yield_distance_m, yield_hold_s : float
        Parameters of the yield rule (m, m/s, m, s).
    yield_heading_aware : bool
        Default False: the escape point is on the robot's side of the track's line (the other
        side when that one is not free). True: the side the robot leaves the lane by sooner,
        counting the turn to face the point at ``wz_max_radps`` and the drive at ``vx_max_mps``
        (:func:`ftnav.control.mppi_follow_yield.escape_point` with ``heading_rad``): a robot
        without reverse (``vx_min_mps`` 0) that stands on the line facing one side does not
        turn round in the lane first.
    yield_until_reached : bool
        Default False: the robot takes up its plan again ``yield_hold_s`` after the last threat,
        wherever it is. True: not before it has reached the escape point (within 0.1 m) or
        yielded for ``yield_max_s`` (s): a track that is lost or runs off while the robot
        turns away does not send it back into the lane half-way.

    ``inflation_radius_m`` and ``cost_scaling_factor`` are ignored: the planned navigator sets
    them from the inflation of the cost map it hands the controller.
    """

    speed_from_scenario: bool = True
    goal_tolerance_m: PosFloat | None = None
    predict_obstacles: bool = True
    scale_to_speed: bool = True
    tracker_coast_unseen_s: NonNegFloat = 0.0
    tracker_predict_sigma_k: NonNegFloat = 0.0
    tracker_reconfirm_s: NonNegFloat = 0.0
    tracker_keep_cut_moving: bool = False
    tracker_associate_moving_only: bool = False
    yield_time_s: NonNegFloat = 0.0
    yield_margin_m: NonNegFloat = 0.15
    yield_speed_mps: NonNegFloat = 0.08
    yield_distance_m: PosFloat = 0.6
    yield_hold_s: NonNegFloat = 1.0
    yield_heading_aware: bool = False
    yield_until_reached: bool = False
    yield_max_s: PosFloat = 10.0


def resolve_controller_config(cfg: MPPIControllerConfig, context: NavContext, *, speed_from_scenario: bool,
                              inflation_radius_m: float, cost_scaling_factor: float) -> MPPIControllerConfig:
    """The controller's parameters of ``cfg`` with the speed, turn and acceleration limits capped
    by the robot (and the scenario's speed when ``speed_from_scenario``), the control period the
    scenario's, and the inflation the cost map's (as :meth:`MPPINavigator.controller_config`)."""
    rb = context.robot
    a_wheel = rb.a_wheel_max_mps2 if math.isfinite(rb.a_wheel_max_mps2) else np.inf
    v_max = min(context.v_max_mps, rb.v_wheel_max_mps) if speed_from_scenario else cfg.vx_max_mps
    v_max = min(v_max, rb.v_wheel_max_mps)
    kw = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(MPPIControllerConfig)}
    kw.update(
        vx_max_mps=float(v_max),
        vx_min_mps=float(max(cfg.vx_min_mps, -v_max)),
        wz_max_radps=float(min(cfg.wz_max_radps, rb.w_max_radps)),
        ax_max_mps2=float(min(cfg.ax_max_mps2, a_wheel)),
        ax_min_mps2=float(max(cfg.ax_min_mps2, -a_wheel)),
        az_max_radps2=float(min(cfg.az_max_radps2, 2.0 * a_wheel / rb.wheel_base_m)),
        control_dt_s=float(context.control_dt_s),
        prune_distance_m=float(max(cfg.prune_distance_m, 1.2 * v_max * cfg.horizon_s)),
        inflation_radius_m=float(inflation_radius_m),
        cost_scaling_factor=float(cost_scaling_factor),
    )
    return MPPIControllerConfig(**kw)


class MPPIFollower:
    """MPPI as the local controller of a planner (a :class:`~ftnav.control.base.PathFollower`).

    The planner owns the cost map: before :meth:`reset` it calls :meth:`bind_costmap` with a
    function returning its current Nav2 ``uint8`` cost map (a :class:`~ftnav.world.grid.Grid`,
    world frame) and that map's inflation radius and scaling factor. Each :meth:`step` scores
    the samples on that map, with moving-obstacle predictions from a laser tracker of its own
    (``predict_obstacles``; never the ground truth). The command the controller gave last is
    the velocity it starts from (Nav2's ``open_loop``). Within ``goal_tolerance_m`` of the
    plan's last point the robot brakes at its deceleration limits and the mode is ``"goal"``.

    >>> from ftnav.robot.diffdrive import preset
    >>> ctx = NavContext(preset("qbot2"), None, None, 0.1, np.array([[2.0, 0.0]]), 0.2, np.zeros(3), 0.5)
    >>> f = MPPIFollower(MPPIFollowerConfig(batch_size=200))
    >>> cm = Grid(np.zeros((80, 80), np.uint8), 0.05, (-1.0, -2.0))
    >>> f.bind_costmap(lambda: cm, 0.55, 10.0)
    >>> f.reset(ctx, np.random.default_rng(0))
    >>> f.set_plan([[0.0, 0.0], [2.0, 0.0]])
    >>> cmd = f.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0))
    >>> cmd.mode, 0.0 < cmd.v_mps <= 0.5
    ('mppi', True)
    """

    def __init__(self, config: MPPIFollowerConfig | None = None) -> None:
        self.config = config if config is not None else MPPIFollowerConfig()
        self.telemetry: dict[str, Any] = {}
        self.costmap_fn_: Callable[[], Grid] | None = None
        self.inflation_ = (self.config.inflation_radius_m, self.config.cost_scaling_factor)
        self.controller_: MPPIController | None = None
        self.tracker_: Any = None
        self.last_cmd_ = (0.0, 0.0)
        self.plan_ = np.zeros((0, 2))

    def bind_costmap(self, costmap_fn: Callable[[], Grid], inflation_radius_m: float,
                     cost_scaling_factor: float) -> None:
        """Score on ``costmap_fn()`` (called every step), inflated with these parameters."""
        self.costmap_fn_ = costmap_fn
        self.inflation_ = (float(inflation_radius_m), float(cost_scaling_factor))

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        from ftnav.perception.tracking import Tracker

        cfg = self.config
        self.context_ = context
        ccfg = resolve_controller_config(cfg, context, speed_from_scenario=cfg.speed_from_scenario,
                                         inflation_radius_m=self.inflation_[0],
                                         cost_scaling_factor=self.inflation_[1])
        if cfg.scale_to_speed:
            ccfg = scaled_to_speed(ccfg)
        self.controller_ = MPPIController(ccfg, context.robot)
        self.controller_.reset(rng)
        self.goal_tol_ = goal_stop_tolerance(cfg.goal_tolerance_m, context)
        self.brake_ = (-ccfg.ax_min_mps2 * context.control_dt_s, ccfg.az_max_radps2 * context.control_dt_s)
        self.tracker_ = (Tracker(tracker_config(context, cfg.tracker_coast_unseen_s, cfg.tracker_predict_sigma_k,
                                                   cfg.tracker_reconfirm_s, cfg.tracker_keep_cut_moving,
                                                   cfg.tracker_associate_moving_only),
                                 context.known_map) if cfg.predict_obstacles else None)
        self.last_cmd_ = (0.0, 0.0)
        self.plan_ = np.zeros((0, 2))
        self.yield_xy_: NDArray[np.float64] | None = None
        self.yield_until_s_ = -math.inf
        self.yield_start_s_ = -math.inf
        self.n_yields_ = 0
        self.telemetry = {}

    def set_plan(self, path_xy_m: ArrayLike) -> None:
        if self.controller_ is None:
            raise RuntimeError("MPPIFollower.set_plan() called before reset()")
        self.controller_.set_plan(path_xy_m)
        self.plan_ = self.controller_.plan_

    def progress(self) -> Any:
        from ftnav.control.base import PathProgress

        if self.controller_ is None or len(self.plan_) == 0:
            return PathProgress(0, np.zeros((0, 2)))
        k = int(self.controller_.closest_)
        return PathProgress(k, self.plan_[k:])

    def _emit(self, v: float, w: float, mode: str, **extra: Any) -> Command:
        self.last_cmd_ = (float(v), float(w))
        tele: dict[str, Any] = {"v_mps": float(v), "w_radps": float(w), "mode": mode}
        tele.update(extra)
        self.telemetry = tele
        return Command(float(v), float(w), mode)

    def _brake(self, mode: str, **extra: Any) -> Command:
        return self._emit(*braked_command(self.last_cmd_, self.brake_), mode, **extra)

    def moving_discs(self) -> NDArray[np.float64]:
        """``[x_m, y_m, radius_m]`` ``(M, 3)`` of the moving obstacles the tracker predicts, at
        its last scan (``(0, 3)`` without a tracker): a planner may leave them to this
        controller instead of replanning around them."""
        if self.tracker_ is None:
            return np.zeros((0, 3))
        mov = self.tracker_.moving_tracks()
        return np.array([[tr.state[0], tr.state[1], tr.radius_m] for tr in mov]).reshape(-1, 3)

    def seen_free(self, xy_m: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)``: the tracker's :meth:`~ftnav.perception.tracking.Tracker.seen_free` of the
        points ``(N, 2)`` (m, world frame): cells its free-space memory saw free; all False
        without a tracker."""
        if self.tracker_ is None:
            return np.zeros(len(np.asarray(xy_m, dtype=float).reshape(-1, 2)), dtype=bool)
        return self.tracker_.seen_free(xy_m)

    def observe(self, obs: Observation, pose: ArrayLike | None = None) -> None:
        """Feed the laser tracker one observation (``pose``: the planner's estimate; default
        ``obs.pose``). The planner calls it on every step, also while it spins or plans, so the
        tracker's free-space memory covers what the robot saw before it started following (a
        scan is taken once, however often it is offered)."""
        if self.tracker_ is None or obs.laser is None:
            return
        t = float(obs.t_s)
        if self.tracker_.t_s_ is not None and t <= self.tracker_.t_s_:
            return
        p = np.asarray(obs.pose if pose is None else pose, dtype=float)
        if p.shape == (3,) and np.all(np.isfinite(p)):
            self.tracker_.update(t, p, obs.laser)

    def step(self, obs: Observation) -> Command:
        ctl = self.controller_
        if ctl is None or self.costmap_fn_ is None:
            raise RuntimeError("MPPIFollower.step() needs bind_costmap() and reset() first")
        pose = np.asarray(obs.pose, dtype=float)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            return self._brake("bad_pose")
        if len(self.plan_) == 0:
            return self._brake("no_plan")
        d_goal = float(np.hypot(*(self.plan_[-1] - pose[:2])))
        self.observe(obs, pose)
        if d_goal <= self.goal_tol_:
            return self._brake("goal", goal_distance_m=d_goal)
        pred = None
        if self.tracker_ is not None:
            pred = self.tracker_.predict(ctl.config.time_steps, ctl.config.model_dt_s)
        grid = self.costmap_fn_()
        escape = self._yield_target(float(obs.t_s), pose, grid)
        if escape is None:
            v, w = ctl.compute(pose, np.array(self.last_cmd_), grid, pred)
        else:  # steer to the escape point for this step, then take up the plan again
            plan, closest = ctl.plan_, ctl.closest_
            ctl.set_plan(np.vstack([pose[None, :2], escape[None, :]]))
            try:
                v, w = ctl.compute(pose, np.array(self.last_cmd_), grid, pred)
            finally:
                ctl.plan_, ctl.closest_ = plan, closest
        info = ctl.info_
        mode = "no_valid_control" if info["status"] == "no_valid_control" else "mppi"
        return self._emit(v, w, mode, goal_distance_m=d_goal, collide_fraction=info["collide_fraction"],
                          n_predicted=int(pred.shape[1]) if pred is not None else 0,
                          **{"yield": escape is not None})

    def _yield_target(self, t: float, pose: NDArray[np.float64], grid: Grid) -> NDArray[np.float64] | None:
        """The yield rule's escape point ``(2,)`` this step, or None (``yield_time_s``; module
        :mod:`ftnav.control.mppi_follow_yield`)."""
        cfg = self.config
        if cfg.yield_time_s <= 0 or self.tracker_ is None:
            return None
        mov = self.tracker_.moving_tracks()
        states = np.array([tr.state for tr in mov], dtype=float).reshape(-1, 4)
        radii = np.array([tr.radius_m for tr in mov], dtype=float)
        t_hit, k = yield_threat(pose[:2], float(self.context_.robot.radius_m), cfg.yield_margin_m, states, radii)
        threat = k >= 0 and t_hit <= cfg.yield_time_s
        if threat and (self.yield_xy_ is not None or abs(self.last_cmd_[0]) < cfg.yield_speed_mps):
            if self.yield_xy_ is None or np.hypot(*(self.yield_xy_ - pose[:2])) < _YIELD_REACHED_M:
                if cfg.yield_heading_aware:
                    reach = float(self.context_.robot.radius_m) + float(radii[k]) + cfg.yield_margin_m
                    e = escape_point(pose[:2], states[k], cfg.yield_distance_m, grid, heading_rad=float(pose[2]),
                                     reach_m=reach, speed_mps=self.controller_.config.vx_max_mps,
                                     turn_rate_radps=self.controller_.config.wz_max_radps)
                else:
                    e = escape_point(pose[:2], states[k], cfg.yield_distance_m, grid)
                if e is None:
                    return self.yield_xy_
                if self.yield_xy_ is None:
                    self.n_yields_ += 1
                    self.yield_start_s_ = t
                self.yield_xy_ = e
            self.yield_until_s_ = t + cfg.yield_hold_s
        elif self.yield_xy_ is not None and t >= self.yield_until_s_:
            short = (cfg.yield_until_reached and float(np.hypot(*(self.yield_xy_ - pose[:2]))) >= _YIELD_REACHED_M
                     and t - self.yield_start_s_ < cfg.yield_max_s)
            if not short:
                self.yield_xy_ = None
        return self.yield_xy_
