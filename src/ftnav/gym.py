"""A Gymnasium environment over ftnav's simulator, scenarios and metrics: ``ftnav/Navigate-v0``.

Importing this module registers ``ftnav/Navigate-v0`` (``gymnasium.make("ftnav/Navigate-v0",
scenario="default")``). Gymnasium is an optional extra (``pip install ftnav[gym]``).

Spaces (``n`` = the scenario laser's ``n_sectors``, 20 in the paper):

* observation, a ``Dict``: ``"sectors"`` ``(n,)`` float32 in ``[0, range_max_m]``, the nearest
  return per sector from the laser origin (:func:`ftnav.sensors.sectors.sectorize`; a sector
  with no valid beam reads ``range_max_m``), right to left; ``"goal"`` ``(2,)`` float32
  ``[distance_m, bearing_rad]`` of the goal seen from the robot's *own* pose estimate (bearing
  in ``[-pi, pi]``, positive to the left; distance clipped at ``max_goal_distance_m``, the
  diagonal of the world bounds, 1000 m without bounds); with ``wheel_speeds=True`` also
  ``"wheel_speeds"`` ``(2,)`` float32 measured ``(vL, vR)`` (m/s). Wrap with
  ``gymnasium.wrappers.FlattenObservation`` for a flat ``Box``.
* action, normalised to ``[-1, 1]`` (as RL libraries prefer): ``action_type="twist"``
  (default) ``(2,)`` = ``(v / v_max, w / w_max)`` with ``v_max`` the scenario's speed limit and
  ``w_max = 2 v_wheel_max / b`` (both wheels at full speed in opposite directions);
  ``action_type="curvature"`` ``(1,)`` = ``kappa / kappa_max``, the inverse turning radius
  ``kappa = 1/r_c`` (1/m, positive left, 0 = straight) driven at ``v_max``, with
  ``kappa_max = 2/b`` (one wheel stopped). The paper's navigator outputs ``r_c``; its inverse
  keeps a straight line finite. The simulator scales both wheels down together when one would
  exceed its limit, keeping the radius.

Reward per control step (:class:`RewardConfig`)::

    r = progress_weight * (d_before - d_after) - time_penalty
        + goal_bonus        (on reaching the goal)
        - collision_penalty (on a collision)

with ``d`` the *true* distance (m) from the robot to the goal. ``terminated`` is True on
``goal_reached`` or ``collision``; ``truncated`` on the scenario's ``time_limit_s`` and on a
sensor fault (below).

Sensor-fault guard (``sensor_guard=True``, the default, as in :func:`ftnav.sim.loop.run`): a
:class:`~ftnav.diagnosis.sensor_faults.SensorFaultGuard` watches every observation (frozen or
stale scans, invalid ranges, an invalid depth row, stuck or disagreeing encoders). From the
step whose observation confirms a fault, the env ignores the action and sends a stop (mode
``sensor_fault:<cause>``), and ``info`` carries ``"sensor_fault"`` (the cause) and
``"sensor_fault_reason"``; once the robot is at rest (or the guard's brake time passed) the
episode ends with ``truncated=True`` and ``info["outcome"] == "sensor_fault"``: the task did not
end, the sensors did, so a learner should not treat it as a terminal state. Fault-free
episodes are unchanged (no extra ``info`` key). The vector env (:mod:`ftnav.gym_vector`, on
the batched simulator) has the same guard per robot, off by default there for its memory
(``NavigateVectorEnv(sensor_guard=True)``); the batched simulator injects ``frozen_laser`` faults.

Seeding: ``reset(seed=s)`` runs the simulator with seed ``s`` (its ``SeedSequence`` spawns the
noise streams), so ``NavigatorPolicy(make_navigator("gap"))`` through the env reproduces
``ftnav.sim.loop.run(scenario, gap, seed=s)`` exactly; ``reset()`` without a seed draws the next
simulator seed from the env's ``np_random``.

Each episode is recorded like a run (:meth:`NavigateEnv.episode_result`), so learned and
classical methods share one metric set (:func:`episode_metrics`, :func:`rollout`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import ScenarioError
from ftnav.io import MissingExtraError

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised by test with gymnasium hidden
    raise MissingExtraError("ftnav.gym (the Gymnasium environment)", "gymnasium", "gym") from None

from ftnav.control.base import Command, Observation
from ftnav.diagnosis.sensor_faults import SensorFaultGuard
from ftnav.geometry import to_local
from ftnav.scenario import Scenario, load_scenario
from ftnav.sensors.sectors import sectorize
from ftnav.sim.log import RunLog
from ftnav.sim.loop import RunResult, Simulator
from ftnav.sim.record import EpisodeRecorder, run_metadata

__all__ = [
    "ENV_ID",
    "RewardConfig",
    "NavigateEnv",
    "NavigatorPolicy",
    "rollout",
    "episode_metrics",
]

ENV_ID = "ftnav/Navigate-v0"
ACTION_TYPES = ("twist", "curvature")


@dataclass(frozen=True, slots=True)
class RewardConfig:
    """Reward terms (see the module docstring): ``progress_weight`` (1/m), ``time_penalty``
    per control step, ``goal_bonus``, ``collision_penalty`` (both positive numbers)."""

    progress_weight: float = 10.0
    time_penalty: float = 0.01
    goal_bonus: float = 10.0
    collision_penalty: float = 10.0


class NavigateEnv(gymnasium.Env):  # type: ignore[misc]
    """Drive a scenario's robot to its goal (see the module docstring for spaces and reward).

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in name (``"default"``), a YAML path or a loaded :class:`Scenario`. It needs a
        laser with ``n_sectors >= 1``.
    action_type : {"twist", "curvature"}
    wheel_speeds : bool
        Add the measured wheel speeds to the observation.
    reward : RewardConfig
    render_mode : {None, "rgb_array"}
    record : bool
        Keep the episode log for :meth:`episode_result` (cheap; no drawing).
    sensor_guard : bool
        Stop the robot and end the episode on a detected sensor fault (module docstring).

    Examples
    --------
    >>> env = NavigateEnv("default")
    >>> obs, info = env.reset(seed=0)
    >>> obs["sectors"].shape, [round(float(x), 3) for x in obs["goal"]]
    ((20,), [2.8, 0.0])
    >>> obs, r, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
    >>> round(float(r), 3), terminated, truncated
    (0.046, False, False)
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    observation_space: spaces.Dict
    action_space: spaces.Box

    def __init__(
        self,
        scenario: str | Scenario = "default",
        action_type: str = "twist",
        wheel_speeds: bool = False,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        record: bool = True,
        sensor_guard: bool = True,
    ) -> None:
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
        if sc.laser is None or sc.laser.n_sectors < 1:
            raise ScenarioError(
                sc.source, "sensors.laser.n_sectors", "the Gym env observes sectors: needs >= 1"
            )
        if action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be one of {ACTION_TYPES}, got {action_type!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.scenario = sc
        self.action_type = action_type
        self.wheel_speeds = bool(wheel_speeds)
        self.reward_config = reward or RewardConfig()
        self.render_mode = render_mode
        self.record = bool(record)
        self.sensor_guard = bool(sensor_guard)
        self.guard: SensorFaultGuard | None = None
        self._log_guard = False
        self._guard_ended = False
        self.v_max = float(sc.v_max_mps)
        self.w_max = float(2.0 * sc.robot.v_wheel_max_mps / sc.robot.wheel_base_m)
        self.kappa_max = float(2.0 / sc.robot.wheel_base_m)
        lz = sc.laser
        b = sc.world.bounds_m
        span = math.hypot(b[1] - b[0], b[3] - b[2]) if b is not None else 1000.0
        self.max_goal_distance_m = float(np.float32(span))
        obs_spaces: dict[str, Any] = {
            "sectors": spaces.Box(0.0, np.float32(lz.range_max_m), (lz.n_sectors,), np.float32),
            "goal": spaces.Box(
                np.array([0.0, -np.pi], np.float32),
                np.array([self.max_goal_distance_m, np.pi], np.float32),
                dtype=np.float32,
            ),
        }
        if self.wheel_speeds:
            vw = np.float32(sc.robot.v_wheel_max_mps * 1.5)  # measured speeds carry noise
            obs_spaces["wheel_speeds"] = spaces.Box(-vw, vw, (2,), np.float32)
        self.observation_space = spaces.Dict(obs_spaces)
        self._goal_box: spaces.Box = obs_spaces["goal"]
        self._wheel_box: spaces.Box | None = obs_spaces.get("wheel_speeds")
        if action_type == "twist":
            self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.sim = Simulator(sc, self._diagnoser())
        self.sim_obs: Observation | None = None
        self._recorder = EpisodeRecorder(telemetry=True)

    # -- helpers ----------------------------------------------------------------------------------
    def _diagnoser(self) -> Any:
        m = self.scenario.model
        if not m.diagnosis.enabled:
            return None
        from ftnav.sim.factory import make_diagnoser

        return make_diagnoser(
            m.diagnosis.enabled, m.diagnosis.accommodate, m.diagnosis.params, self.scenario.source
        )

    def _goal_distance_true(self) -> float:
        g = self.scenario.goal_xy_m
        return float(math.hypot(self.sim.pose[0] - g[0], self.sim.pose[1] - g[1]))

    def _observe(self, o: Observation) -> dict[str, NDArray[np.float32]]:
        lz = self.scenario.laser
        assert lz is not None and o.laser is not None
        sec = sectorize(o.laser, lz.n_sectors, lz.fov_rad)
        d = np.clip(sec.distances_m, 0.0, lz.range_max_m).astype(np.float32)
        local = to_local(self.scenario.goal_xy_m[None, :], o.pose)[0]
        goal = np.array(
            [math.hypot(local[0], local[1]), math.atan2(local[1], local[0])], np.float32
        )
        goal = np.clip(goal, self._goal_box.low, self._goal_box.high)
        out = {"sectors": d, "goal": goal}
        if self.wheel_speeds:
            assert self._wheel_box is not None
            hi = self._wheel_box.high
            out["wheel_speeds"] = np.clip(o.wheel_speeds_mps, -hi, hi).astype(np.float32)
        return out

    def _outcome(self) -> tuple[str, str]:
        """``(outcome, reason)`` of the episode so far ("" while it runs), as ``run`` names them."""
        g = self.guard
        if self._guard_ended and g is not None:
            return "sensor_fault", g.reason()
        reason = self.sim.reason
        if self.sim.outcome and g is not None and g.fault is not None:
            reason = f"{reason} (after the sensor fault {g.fault})"
        return self.sim.outcome, reason

    def _info(self) -> dict[str, Any]:
        info: dict[str, Any] = {
            "t_s": float(self.sim.t_s),
            "outcome": self._outcome()[0],
            "sim_seed": int(self.sim.seed),
            "distance_to_goal_m": self._goal_distance_true(),
        }
        if self.guard is not None and self.guard.fault is not None:
            info["sensor_fault"] = self.guard.fault.cause
            info["sensor_fault_reason"] = str(self.guard.fault)
        return info

    def action_to_command(self, action: Any) -> Command:
        """The :class:`Command` an action means (clipped to the action space)."""
        a = np.clip(
            np.asarray(action, dtype=float).reshape(-1),
            self.action_space.low,
            self.action_space.high,
        )
        if self.action_type == "twist":
            return Command(self.v_max * float(a[0]), self.w_max * float(a[1]), "gym")
        return Command(self.v_max, self.v_max * self.kappa_max * float(a[0]), "gym")

    def command_to_action(self, cmd: Command) -> NDArray[np.float32]:
        """The action closest to ``cmd`` (a rotation in place has no finite curvature at speed
        ``v_max``: it becomes the tightest turn)."""
        if self.action_type == "twist":
            a = np.array([cmd.v_mps / self.v_max, cmd.w_radps / self.w_max])
        elif abs(cmd.v_mps) > 1e-9:
            a = np.array([cmd.w_radps / cmd.v_mps / self.kappa_max])
        else:
            a = np.array([math.copysign(1.0, cmd.w_radps) if cmd.w_radps else 0.0])
        return np.clip(a, self.action_space.low, self.action_space.high).astype(np.float32)

    # -- Gymnasium API ----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        sim_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.sim_obs = self.sim.reset(sim_seed)
        self._recorder = EpisodeRecorder(telemetry=True)
        self.guard = SensorFaultGuard.for_scenario(self.scenario) if self.sensor_guard else None
        self._log_guard = self.guard is not None and bool(self.scenario.sensor_faults)  # as run() logs it
        self._guard_ended = False
        self._d_prev = self._goal_distance_true()
        return self._observe(self.sim_obs), self._info()

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        if self.sim_obs is None:
            raise RuntimeError("call reset() before step()")
        if self.sim.done or self._guard_ended:
            raise RuntimeError("the episode has ended: call reset()")
        cmd = action if isinstance(action, Command) else self.action_to_command(action)
        guard = self.guard
        if guard is not None:  # the observation the action answers; a stop once it shows a fault
            agent_cmd = cmd
            cmd = guard.command(self.sim_obs, lambda _obs: agent_cmd)
        rec = self._recorder if self.record else None
        if rec is not None:
            rec.command(self.sim_obs, self.sim.pose, cmd)
            if guard is not None and (self._log_guard or guard.fault is not None):
                self._log_guard = True
                rec.add_group("tel/sensor/", guard.telemetry)
        self.sim_obs, step = self.sim.step(cmd)
        done = step.done
        if guard is not None and not done and guard.done(self.sim.t_s, self.sim.last_actual):
            self._guard_ended = True
        if rec is not None:
            diag = self.sim.diagnoser
            rec.stepped(step, getattr(diag, "telemetry", {}) if diag is not None else None)
            if done or self._guard_ended:
                rec.end(self.sim_obs, self.sim.pose, step.min_clearance_m)
        d = self._goal_distance_true()
        rc = self.reward_config
        reward = rc.progress_weight * (self._d_prev - d) - rc.time_penalty
        self._d_prev = d
        outcome = self._outcome()[0]
        terminated = outcome in ("goal_reached", "collision")
        truncated = outcome in ("timeout", "sensor_fault")
        if outcome == "goal_reached":
            reward += rc.goal_bonus
        elif outcome == "collision":
            reward -= rc.collision_penalty
        return self._observe(self.sim_obs), float(reward), terminated, truncated, self._info()

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode != "rgb_array":
            return None
        from ftnav.viz.animate import render_state

        o = self.sim_obs
        return render_state(
            self.scenario, self.sim.pose, self.sim.t_s, o.laser.ranges_m if o and o.laser else None
        )

    # -- ftnav side -------------------------------------------------------------------------------
    def episode_result(self, navigator_name: str = "gym") -> RunResult:
        """The episode so far as a :class:`RunResult` (log arrays as :func:`ftnav.sim.loop.run`
        records them), for :func:`ftnav.metrics.compute_metrics`, MCAP and animations."""
        if not self.record:
            raise RuntimeError("NavigateEnv(record=False) keeps no episode log")
        arrays = self._recorder.arrays()
        sc = self.scenario
        outcome, reason = self._outcome()
        outcome = outcome or "stopped"
        meta = run_metadata(sc, navigator_name, int(self.sim.seed), outcome, reason)
        return RunResult(RunLog(arrays, meta), outcome, reason, sc, navigator_name, int(self.sim.seed))


class NavigatorPolicy:
    """An ftnav navigator as a policy of a :class:`NavigateEnv`: ``action = policy(obs, info)``.

    The navigator sees the full ftnav :class:`Observation` (laser, odometry, heading) the env
    holds, not only the sector summary, exactly as in :func:`ftnav.sim.loop.run`; ``reset``
    gives it the simulator's context and its ``navigator`` random stream.

    >>> from ftnav.sim.factory import make_navigator
    >>> env = NavigateEnv("default")
    >>> policy = NavigatorPolicy(make_navigator("goto"))
    >>> obs, info = env.reset(seed=0); policy.reset(env)
    >>> policy(obs, info).shape
    (2,)
    """

    def __init__(self, navigator: Any) -> None:
        self.navigator = navigator
        self.name = getattr(navigator, "name", type(navigator).__name__)
        self.env: NavigateEnv | None = None

    def reset(self, env: Any) -> None:
        self.env = env.unwrapped
        self.navigator.reset(self.env.sim.context(), self.env.sim.rngs["navigator"])

    def command(self) -> Command:
        assert self.env is not None and self.env.sim_obs is not None, (
            "call reset(env) after env.reset()"
        )
        return self.navigator.step(self.env.sim_obs)

    def __call__(self, obs: Any = None, info: Any = None) -> NDArray[np.float32]:
        return self.env.command_to_action(self.command()) if self.env else np.zeros(0, np.float32)


def rollout(
    env: Any, policy: Any, seed: int | None = None, max_steps: int | None = None
) -> RunResult:
    """Run one episode of ``env`` with ``policy`` (a :class:`NavigatorPolicy` or any
    ``policy(obs, info) -> action``) and return it as a :class:`RunResult`.

    A :class:`NavigatorPolicy` drives the simulator with its exact :class:`Command` (no
    rounding to float32), so the run equals :func:`ftnav.sim.loop.run` with the same seed.
    """
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    is_nav = isinstance(policy, NavigatorPolicy)
    if is_nav:
        policy.reset(env)
    n = 0
    while max_steps is None or n < max_steps:
        action = policy.command() if is_nav else policy(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        n += 1
        if terminated or truncated:
            break
    return base.episode_result(getattr(policy, "name", type(policy).__name__))


def episode_metrics(env: Any, view_threshold_m: float = 0.5) -> dict[str, Any]:
    """:func:`ftnav.metrics.compute_metrics` of the env's current (or last) episode."""
    from ftnav.metrics import compute_metrics

    return compute_metrics(env.unwrapped.episode_result(), view_threshold_m)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(ENV_ID, "ftnav.gym:NavigateEnv", vector_entry_point="ftnav.gym_vector:NavigateVectorEnv")
