"""The closed loop: world -> sensors -> navigator -> diagnoser -> actuators -> physics.

Only this module calls the robot, the sensors, the navigator and the diagnoser, always in the
same order, so a recorded log can be replayed through any stage. Physics advances with a fixed
step ``physics_dt_s``; the navigator runs every ``control_dt_s`` and sees only what the robot
senses (laser, depth, encoders, heading sensor), never the true world.

Randomness: one ``SeedSequence(seed)`` spawns one child generator per component, in a fixed
order (actuators, laser, depth, encoders, heading, navigator, diagnoser), so the same seed
gives the same run bit for bit and adding a sensor does not change the others' noise.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.control.base import Command, NavContext, Observation
from ftnav.diagnosis.sensor_faults import SensorFaultGuard
from ftnav.errors import FtnavError, PlanningError, SimulationError
from ftnav.geometry import angle_diff
from ftnav.robot.actuator import Actuators
from ftnav.robot.diffdrive import arc_step
from ftnav.robot.proprio import HeadingSensor, Odometry
from ftnav.robot.wheel_limits import limit_wheels
from ftnav.scenario import Scenario
from ftnav.sensors.faults import SensorFaultInjector
from ftnav.sensors.simulate import scan_depth, scan_laser
from ftnav.sim.invariants import check_readings, check_state
from ftnav.sim.log import RunLog
from ftnav.sim.record import EpisodeRecorder, StepRecord, record_histories, run_metadata
from ftnav.world.shapes import point_distance_kernel

__all__ = ["Simulator", "RunResult", "RunStep", "StepRecord", "run", "OUTCOMES"]

#: Every way a run can end.
OUTCOMES = ("goal_reached", "collision", "timeout", "stuck", "unreachable", "navigator_error", "stopped",
            "sensor_fault", "invariant_violation")

#: A run ends as ``stuck`` when the robot's true position moved less than ``STUCK_DISTANCE_M``
#: over the last ``max(STUCK_WINDOW_S, 20 control periods)`` (boxed in, or a navigator that
#: spins in place forever), instead of waiting for the time limit.
STUCK_WINDOW_S = 60.0
STUCK_DISTANCE_M = 0.05

_STREAMS = ("actuators", "laser", "depth", "encoders", "heading", "navigator", "diagnoser")


@dataclass
class RunResult:
    """A finished run: its log, how it ended, and the scenario it ran."""

    log: RunLog
    outcome: str
    reason: str
    scenario: Scenario
    navigator_name: str
    seed: int

    @property
    def success(self) -> bool:
        return self.outcome == "goal_reached"

    @property
    def collided(self) -> bool:
        return self.outcome == "collision"


@dataclass(frozen=True, slots=True)
class RunStep:
    """What ``run(..., on_step=f)`` hands ``f`` after each logged row (read only: do not mutate).

    ``obs`` is what the navigator saw at ``obs.t_s``, ``pose_true`` ``(3,)`` the true pose then,
    ``cmd`` the navigator's answer, ``nav_telemetry`` / ``diag_telemetry`` the navigator's and
    the diagnoser's telemetry after the step (shallow copies), ``final`` marks the end row and
    ``navigator`` gives the navigator's public histories (``map_history``, ``plan_history``);
    ``scenario`` is the scenario being run."""

    k: int
    obs: Observation
    pose_true: NDArray[np.float64]
    cmd: Command
    nav_telemetry: dict[str, Any]
    diag_telemetry: dict[str, Any]
    final: bool
    navigator: Any
    scenario: Scenario


class Simulator:
    """A Gymnasium-like simulator over one scenario: ``reset(seed) -> Observation``,
    ``step(Command) -> (Observation, StepRecord)``. ``run`` drives it with a navigator.

    >>> from ftnav.scenario import load_scenario
    >>> sim = Simulator(load_scenario("default"))
    >>> obs = sim.reset(seed=0)
    >>> obs.laser.ranges_m.shape
    (200,)
    """

    def __init__(self, scenario: Scenario, diagnoser: Any = None) -> None:
        self.scenario = scenario
        self.diagnoser = diagnoser
        self._n_sub = int(round(scenario.model.control_dt_s / scenario.model.physics_dt_s))

    # -- state -------------------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        sc = self.scenario
        self.seed = sc.model.seed if seed is None else int(seed)
        rngs = dict(
            zip(
                _STREAMS,
                (np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(len(_STREAMS))),
                strict=True,
            )
        )
        self.rngs = rngs
        self.t_s = 0.0
        self.k = 0
        self.pose = sc.start_pose.astype(float).copy()
        self.actuators = Actuators(sc.robot, sc.actuator, sc.faults, rngs["actuators"])
        self.odometry = Odometry(sc.robot, sc.encoders, rngs["encoders"])
        self.odometry.reset(self.pose)
        self.heading = HeadingSensor(sc.heading, rngs["heading"])
        self.injector = SensorFaultInjector(sc.sensor_faults)  # injected sensor faults (tests, benches)
        self.est_pose = self.pose.copy()
        self.wheel_meas = np.zeros(2)
        self.done = False
        self.outcome = ""
        self.reason = ""
        self.last_clearance = self._clearance(self.pose, 0.0)
        self._trail: deque[tuple[float, float, float]] = deque([(0.0, float(self.pose[0]), float(self.pose[1]))])
        if self.diagnoser is not None:
            self.diagnoser.reset(0.0, self.est_pose.copy(), sc.robot.wheel_base_m, sc.model.control_dt_s)
        self._obs = self._sense()
        return self._obs

    def context(self) -> NavContext:
        sc = self.scenario
        known = None
        if sc.model.navigator.known_map:
            from ftnav.world.rasterize import world_occupancy

            known = world_occupancy(sc.world, sc.model.navigator.known_map_resolution_m)
        return NavContext(
            robot=sc.robot,
            laser=sc.laser,
            depth=sc.depth,
            control_dt_s=sc.model.control_dt_s,
            waypoints_xy_m=sc.waypoints_xy_m.copy(),
            goal_tolerance_m=sc.model.goal_tolerance_m,
            start_pose=sc.start_pose.copy(),
            v_max_mps=sc.v_max_mps,
            known_map=known,
        )

    def _clearance(self, pose: NDArray[np.float64], t_s: float) -> float:
        w = self.scenario.world
        fp = self.scenario.robot.footprint
        if fp is not None and not fp.is_circle:  # exact polygon distance to every obstacle
            return w.footprint_clearance(fp.points_m, pose, t_s)
        prim = w.primitives_at(t_s)
        d = point_distance_kernel(float(pose[0]), float(pose[1]), prim.circles, prim.segments, prim.poly_ranges)[0]
        if w.raster is not None:
            d = min(d, w.raster_distance(float(pose[0]), float(pose[1])))
        return float(d) - self.scenario.robot.radius_m

    def _sense(self) -> Observation:
        sc = self.scenario
        laser = scan_laser(sc.world, self.pose, self.t_s, sc.laser, self.rngs["laser"]) if sc.laser else None
        depth = scan_depth(sc.world, self.pose, self.t_s, sc.depth, self.rngs["depth"]) if sc.depth else None
        # ---- invariant (ftnav.sim.invariants), then injected sensor faults (ftnav.sensors.faults)
        check_readings(self.k, self.t_s, laser, depth)
        if self.injector:
            laser, depth = self.injector.laser(laser, self.t_s), self.injector.depth(depth, self.t_s)
        # ----
        return Observation(
            t_s=self.t_s,
            pose=self.est_pose.copy(),
            odom_pose=self.odometry.pose.copy(),
            wheel_speeds_mps=self.wheel_meas.copy(),
            heading_rad=float(self.est_pose[2]),
            laser=laser,
            depth=depth,
        )

    # -- one control period --------------------------------------------------------------------
    def step(self, cmd: Command) -> tuple[Observation, StepRecord]:
        """Apply ``cmd`` for one control period; returns the next observation and the period's
        :class:`~ftnav.sim.record.StepRecord` (truthy when the run ended: ``done``)."""
        sc = self.scenario
        r = sc.robot
        dt = sc.model.physics_dt_s
        nominal = limit_wheels(cmd.v_mps, cmd.w_radps, sc.v_max_mps, r.v_wheel_max_mps, r.wheel_base_m)
        sent = nominal
        if self.diagnoser is not None:
            sent = np.asarray(self.diagnoser.step(self.t_s, self._obs.pose, nominal), dtype=float)
        self.last_nominal, self.last_sent = nominal, sent
        self.actuators.new_period()
        actual_sum = np.zeros(2)
        min_clear = math.inf
        goal = sc.goal_xy_m
        for _ in range(self._n_sub):
            wheels = self.actuators.step(sent, self.t_s, dt)
            actual_sum += wheels
            vl, vr = float(wheels[0]), float(wheels[1])
            self.pose = np.array(
                arc_step(self.pose[0], self.pose[1], self.pose[2], 0.5 * (vr + vl), (vr - vl) / r.wheel_base_m, dt)
            )
            self.odometry.accumulate(self.injector.encoder_wheels(wheels, self.t_s) if self.injector else wheels, dt)
            self.t_s += dt
            c = self._clearance(self.pose, self.t_s)
            min_clear = min(min_clear, c)
            if c < 0.0:
                self.done, self.outcome = True, "collision"
                self.reason = f"footprint overlaps an obstacle at t={self.t_s:.2f} s"
                break
            if math.hypot(self.pose[0] - goal[0], self.pose[1] - goal[1]) <= sc.model.goal_tolerance_m:
                self.done, self.outcome, self.reason = True, "goal_reached", ""
                break
        self.k += 1
        self.t_s = round(self.t_s, 9)
        self.last_actual = actual_sum / max(1, self._n_sub)
        self.last_clearance = min_clear
        # proprioception at the end of the period
        period = self._n_sub * dt
        self.wheel_meas, travel = self.odometry.read(period)
        heading = self.heading.read(float(self.pose[2]), period)
        mid = self.est_pose[2] + 0.5 * float(angle_diff(heading, self.est_pose[2]))
        d = 0.5 * (float(travel[0]) + float(travel[1]))  # = np.mean of the two
        self.est_pose = np.array([self.est_pose[0] + d * math.cos(mid), self.est_pose[1] + d * math.sin(mid), heading])
        # ---- per-step invariant (ftnav.sim.invariants): finite state or a SimulationError
        check_state(self.k, self.t_s, pose=self.pose, wheel_speeds=self.last_actual, wheel_readings=self.wheel_meas,
                    pose_estimate=self.est_pose)
        # ----
        self._trail.append((self.t_s, float(self.pose[0]), float(self.pose[1])))
        window = max(STUCK_WINDOW_S, 20 * sc.model.control_dt_s)
        while len(self._trail) > 1 and self._trail[1][0] <= self.t_s - window:
            self._trail.popleft()
        if not self.done and self._trail[0][0] <= self.t_s - window + 1e-9:
            px, py = float(self.pose[0]), float(self.pose[1])
            # oldest first: a moving robot is far from where it was a window ago, so this stops
            # at the first sample (a max over the whole window cost ~25 % of a control step)
            moved_away = any(math.hypot(x - px, y - py) >= STUCK_DISTANCE_M for _, x, y in self._trail)
            if not moved_away:
                self.done, self.outcome = True, "stuck"
                self.reason = f"moved less than {STUCK_DISTANCE_M} m in the last {window:g} s"
        if not self.done and self.t_s >= sc.model.time_limit_s - 1e-9:
            self.done, self.outcome, self.reason = True, "timeout", f"time limit {sc.model.time_limit_s:g} s"
        self._obs = self._sense()
        record = StepRecord(self.t_s, self.pose.copy(), nominal, sent, self.last_actual, min_clear, self.done,
                            self.outcome, self.reason)
        return self._obs, record


def run(
    scenario: Scenario,
    navigator: Any = None,
    seed: int | None = None,
    diagnoser: Any = None,
    progress: bool = False,
    record_telemetry: bool = True,
    callback: Any = None,
    on_step: Callable[[RunStep], Any] | None = None,
    sensor_guard: bool = True,
) -> RunResult:
    """Run ``scenario`` to its end with ``navigator`` (default: the scenario's own).

    ``callback(sim, obs, cmd)`` (optional) is called after every control step (used by the
    MCAP writer and animations; nothing is drawn unless asked for).

    ``on_step(RunStep)`` (optional) is called once per logged row, after the row is
    recorded (live streaming); it must not change what it is given, so the run is the same with
    and without it. A true return value ends the run there as ``stopped`` (e.g. on Ctrl-C), with
    the usual final row.

    ``sensor_guard`` (default on): a :class:`~ftnav.diagnosis.sensor_faults.SensorFaultGuard`
    watches every observation; on a detected sensor fault it stops the robot instead of the
    navigator and the run ends as ``sensor_fault`` once the robot is at rest (telemetry under
    ``tel/sensor/``). A non-finite simulator state ends the run as ``invariant_violation``.

    >>> from ftnav.scenario import load_scenario
    >>> res = run(load_scenario("default"), seed=0)
    >>> res.outcome
    'goal_reached'
    """
    from ftnav.sim.factory import make_diagnoser, make_navigator

    m = scenario.model
    if navigator is None:
        params = scenario.navigator_config if scenario.navigator_config is not None else m.navigator.params
        navigator = make_navigator(m.navigator.name, params, scenario.source)
        nav_name: str = m.navigator.name
    else:
        nav_name = str(getattr(navigator, "name", type(navigator).__name__))
    if diagnoser is None:
        diagnoser = make_diagnoser(
            m.diagnosis.enabled, m.diagnosis.accommodate, m.diagnosis.params, scenario.source, scenario
        )
    sim = Simulator(scenario, diagnoser)
    obs = sim.reset(seed)
    navigator.reset(sim.context(), sim.rngs["navigator"])
    rec = EpisodeRecorder(telemetry=record_telemetry)
    n_max = int(math.ceil(m.time_limit_s / m.control_dt_s)) + 1
    bar = None
    if progress:
        from ftnav.progress import Progress

        bar = Progress(n_max, scenario.name, unit="step", leave=False)
    outcome, reason = "", ""
    # ---- sensor-fault guard (ftnav.diagnosis.sensor_faults): the one safe stop for every navigator
    guard = SensorFaultGuard.for_scenario(scenario) if sensor_guard else None
    log_guard = guard is not None and bool(scenario.sensor_faults)  # fault-free logs stay as they were
    # ----

    def emit(o: Observation, pose: NDArray[np.float64], c: Command, final: bool) -> bool:
        if on_step is None:
            return False
        nav_t, diag_t = getattr(navigator, "telemetry", {}), getattr(diagnoser, "telemetry", {})
        return bool(on_step(RunStep(rec.n - 1, o, pose, c, dict(nav_t), dict(diag_t or {}), final, navigator,
                                       scenario)))

    try:
        for _ in range(n_max):
            try:
                cmd = navigator.step(obs) if guard is None else guard.command(obs, navigator.step)
            except PlanningError as e:  # the navigator gave up on the goal
                outcome, reason = "unreachable", f"{e.reason}: {e}"
                cmd = Command.stop(f"abort:{reason}")
            except FtnavError as e:
                cmd, outcome, reason = Command.stop("error"), "navigator_error", str(e)
            if cmd.mode.startswith("abort") and not outcome:  # a navigator that stops the run
                outcome, reason = "stopped", cmd.mode.partition(":")[2] or cmd.mode
                if cmd.mode.startswith("abort:stuck"):  # its own no-progress detection
                    outcome, reason = "stuck", reason.partition(":")[2].strip() or reason
            rec.command(obs, sim.pose, cmd, getattr(navigator, "telemetry", {}))
            if guard is not None and (log_guard or guard.fault is not None):
                log_guard = True
                rec.add_group("tel/sensor/", guard.telemetry)
            diag_tel = getattr(diagnoser, "telemetry", {}) if diagnoser is not None else None
            if outcome:
                rec.stopped(sim.last_clearance, diag_tel)
                emit(obs, sim.pose.copy(), cmd, True)
                break
            seen = (obs, sim.pose.copy()) if on_step is not None else None
            try:
                obs, step = sim.step(cmd)
            except SimulationError as e:  # the per-step invariant
                outcome, reason = "invariant_violation", str(e)
                rec.stopped(sim.last_clearance, diag_tel)
                emit(obs, sim.pose.copy(), cmd, True)
                break
            rec.stepped(step, getattr(diagnoser, "telemetry", {}) if diagnoser is not None else None)
            stop = seen is not None and emit(seen[0], seen[1], cmd, False)
            if callback is not None:
                callback(sim, obs, cmd)
            if bar is not None:
                bar.update(1)
            faulted = guard is not None and not step.done and guard.done(sim.t_s, sim.last_actual)
            if step.done or stop or faulted:
                if step.done:
                    outcome, reason = step.outcome, step.reason
                    if guard is not None and guard.fault is not None:
                        reason = f"{reason} (after the sensor fault {guard.fault})"
                elif faulted:
                    outcome, reason = "sensor_fault", guard.reason()  # type: ignore[union-attr]
                else:
                    outcome, reason = "stopped", "stopped by the on_step hook"
                rec.end(obs, sim.pose, step.min_clearance_m)
                emit(obs, sim.pose.copy(), Command(0.0, 0.0, "end"), True)
                break
    finally:
        if bar is not None:
            bar.close()
    if not outcome:
        outcome, reason = "timeout", f"time limit {m.time_limit_s:g} s"
    arrays = rec.arrays()
    meta = run_metadata(scenario, nav_name, sim.seed, outcome, reason, record_histories(navigator, arrays))
    return RunResult(RunLog(arrays, meta), outcome, reason, scenario, nav_name, sim.seed)
