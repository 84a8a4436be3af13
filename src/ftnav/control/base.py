"""The navigator interface: one job, turn an observation into a command.

A navigator never sees the true world: it gets an :class:`Observation` built by the
simulation loop from the robot's own sensors and odometry. ``reset`` receives the
:class:`NavContext` (what the robot knows about itself and its task) and a seeded generator.
After every ``step`` the navigator's ``telemetry`` holds the named internal signals of that
step (floats or small arrays), which the loop logs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.robot.diffdrive import RobotParams
from ftnav.sensors.types import DepthConfig, DepthRow, LaserConfig, LaserScan

__all__ = ["Observation", "Command", "NavContext", "Navigator", "check_navigator", "GOAL_STOP_FRACTION",
           "goal_stop_tolerance", "ProgressWatch", "MapHistory", "PlanHistory", "WaypointTarget", "PathFollower",
           "PathProgress"]

GOAL_STOP_FRACTION = 0.5
"""Unless configured otherwise, a navigator stops within this fraction of the scenario's goal
tolerance by its own pose estimate, so that the loop's goal test on the true pose also passes
when odometry has drifted by up to the rest of the tolerance."""


@dataclass(frozen=True, slots=True)
class Command:
    """Forward speed ``v_mps`` and turn rate ``w_radps``; ``mode`` names what produced it."""

    v_mps: float
    w_radps: float
    mode: str = ""

    @staticmethod
    def stop(mode: str = "stop") -> Command:
        return Command(0.0, 0.0, mode)


@dataclass(frozen=True, slots=True)
class NavContext:
    """What a navigator knows at ``reset``: itself, its sensors and its task.

    ``waypoints_xy_m`` is ``(K, 2)``; the last row is the goal. ``known_map`` is a
    :class:`ftnav.world.grid.Grid` when the scenario gives the robot a prior map, else None.
    """

    robot: RobotParams
    laser: LaserConfig | None
    depth: DepthConfig | None
    control_dt_s: float
    waypoints_xy_m: NDArray[np.float64]
    goal_tolerance_m: float
    start_pose: NDArray[np.float64]
    v_max_mps: float
    known_map: Any = None
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def goal_xy_m(self) -> NDArray[np.float64]:
        return self.waypoints_xy_m[-1]


def goal_stop_tolerance(configured_m: float | None, context: NavContext) -> float:
    """Distance to the goal (m) at which a navigator stops: ``configured_m``, or when None
    :data:`GOAL_STOP_FRACTION` of ``context.goal_tolerance_m``."""
    return float(configured_m if configured_m is not None else GOAL_STOP_FRACTION * context.goal_tolerance_m)


@dataclass(slots=True)
class ProgressWatch:
    """Whether a run still makes progress towards its goal: it is stalled when the distance to
    the goal has not fallen ``distance_m`` below its best value for ``timeout_s`` (the clock
    restarts at every new best, and :meth:`reset` starts a new goal). ``planned`` and ``dwa``
    end such a run as ``stuck`` (their ``no_progress_timeout_s`` / ``no_progress_distance_m``).

    >>> w = ProgressWatch(timeout_s=10.0, distance_m=0.3)
    >>> w.stalled(0.0, 5.0), w.stalled(9.0, 4.8), w.stalled(10.0, 4.8)
    (False, False, True)
    >>> w.stalled(10.5, 4.6), w.best_m, w.best_t_s
    (False, 4.6, 10.5)
    """

    timeout_s: float
    distance_m: float
    best_m: float = math.inf
    best_t_s: float = 0.0

    def reset(self) -> None:
        """Forget the best distance (a new goal): the next call starts the clock."""
        self.best_m = math.inf

    def stalled(self, t_s: float, distance_m: float) -> bool:
        """Record the distance to the goal at time ``t_s``; True once the run has stalled."""
        if distance_m <= self.best_m - self.distance_m or not math.isfinite(self.best_m):
            self.best_m, self.best_t_s = distance_m, t_s
            return False
        return t_s - self.best_t_s >= self.timeout_s - 1e-9


@dataclass(frozen=True, slots=True)
class Observation:
    """What the robot senses at one control step.

    Attributes
    ----------
    t_s : float
        Time since start (s).
    pose : (3,) array
        The robot's own pose estimate ``[x_m, y_m, theta_rad]``: wheel odometry fused with the
        heading sensor (never the ground truth).
    odom_pose : (3,) array
        Pure wheel-odometry pose (for a particle filter's motion model).
    wheel_speeds_mps : (2,) array
        Measured ``(vL, vR)`` from the encoders over the last control period (m/s).
    heading_rad : float
        Heading sensor reading (rad).
    laser : LaserScan or None
    depth : DepthRow or None
    """

    t_s: float
    pose: NDArray[np.float64]
    odom_pose: NDArray[np.float64]
    wheel_speeds_mps: NDArray[np.float64]
    heading_rad: float
    laser: LaserScan | None = None
    depth: DepthRow | None = None


@runtime_checkable
class Navigator(Protocol):
    """Turns observations into commands. See :func:`check_navigator`."""

    telemetry: dict[str, Any]

    def reset(self, context: NavContext, rng: np.random.Generator) -> None: ...

    def step(self, obs: Observation) -> Command: ...


@runtime_checkable
class MapHistory(Protocol):
    """Optional capability: a navigator that builds a map keeps snapshots of it.

    ``map_history()`` returns ``[(t_s, Grid)]`` (int8 occupancy, -1 unknown); the loop stores
    them in the log as ``maps_t_s`` and ``maps``."""

    def map_history(self) -> list[tuple[float, Any]]: ...


@runtime_checkable
class PlanHistory(Protocol):
    """Optional capability: a navigator that plans keeps its plans, ``[(t_s, (N, 2) m)]``;
    the loop stores them in the log as ``plans_t_s`` and ``plans/<i>``."""

    def plan_history(self) -> list[tuple[float, NDArray[np.float64]]]: ...


@runtime_checkable
class WaypointTarget(Protocol):
    """Optional capability: the way points can be replaced while driving (``(K, 2)`` m, the
    last one the goal)."""

    def set_waypoints(self, waypoints_xy_m: NDArray[np.float64]) -> None: ...


@dataclass(frozen=True, slots=True)
class PathProgress:
    """Where a follower is on its plan: ``index`` of the way point it drives to and the
    ``remaining_xy_m`` ``(M, 2)`` way points from it to the end (m)."""

    index: int
    remaining_xy_m: NDArray[np.float64]


@runtime_checkable
class PathFollower(Protocol):
    """Follows a plan (see :mod:`ftnav.control.follower`): ``set_plan`` on every new plan
    ``(K, 2)`` m, ``step`` every control period, ``progress`` for what is left of the plan."""

    telemetry: dict[str, Any]

    def reset(self, context: NavContext, rng: np.random.Generator) -> None: ...

    def set_plan(self, path_xy_m: ArrayLike) -> None: ...

    def step(self, obs: Observation) -> Command: ...

    def progress(self) -> PathProgress: ...


def check_navigator(nav: Navigator, context: NavContext, observations: list[Observation]) -> None:
    """Contract test every navigator passes (in the spirit of Gymnasium's ``check_env``).

    Runs ``reset`` then ``step`` over ``observations``; raises ``AssertionError`` when a command
    is not a finite :class:`Command`, exceeds the robot's limits, or when ``telemetry`` is not a
    dict of str keys to numbers/arrays/strings, or when the same seed does not reproduce the
    same commands.
    """
    assert isinstance(nav, Navigator), "navigator must have reset(), step() and telemetry"
    runs = []
    for _ in range(2):
        nav.reset(context, np.random.default_rng(0))
        cmds = []
        for obs in observations:
            cmd = nav.step(obs)
            assert isinstance(cmd, Command), f"step() returned {type(cmd).__name__}, not Command"
            assert np.isfinite(cmd.v_mps) and np.isfinite(cmd.w_radps), f"non-finite command {cmd}"
            assert abs(cmd.v_mps) <= context.robot.v_wheel_max_mps + 1e-9, f"v over limit: {cmd}"
            assert isinstance(nav.telemetry, dict)
            for k, v in nav.telemetry.items():
                assert isinstance(k, str)
                assert isinstance(v, (int, float, str, bool, np.ndarray, np.generic, list, tuple)), (
                    f"telemetry[{k!r}] has type {type(v).__name__}"
                )
            cmds.append((cmd.v_mps, cmd.w_radps))
        runs.append(cmds)
    assert runs[0] == runs[1], "same seed and observations gave different commands"
