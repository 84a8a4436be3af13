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
from ftnav.errors import FtnavError
from ftnav.geometry import angle_diff
from ftnav.robot.actuator import Actuators
from ftnav.robot.diffdrive import arc_step
from ftnav.robot.proprio import HeadingSensor, Odometry
from ftnav.scenario import Scenario
from ftnav.sensors.simulate import scan_depth, scan_laser
from ftnav.sim.log import RunLog
from ftnav.world.shapes import point_distance_kernel

__all__ = ["Simulator", "RunResult", "StepRecord", "run", "OUTCOMES"]

#: Every way a run can end.
OUTCOMES = ("goal_reached", "collision", "timeout", "stuck", "unreachable", "navigator_error", "stopped")

#: A run ends as ``stuck`` when the robot's true position moved less than ``STUCK_DISTANCE_M``
#: over the last ``max(STUCK_WINDOW_S, 20 control periods)`` (boxed in, or a navigator that
#: spins in place forever), instead of waiting for the time limit.
STUCK_WINDOW_S = 60.0
STUCK_DISTANCE_M = 0.05

_STREAMS = ("actuators", "laser", "depth", "encoders", "heading", "navigator", "diagnoser")


def limit_wheels(v_mps: float, w_radps: float, v_max: float, wheel_max: float, b: float) -> NDArray[np.float64]:
    """Wheel speeds for ``(v, w)`` with ``|v| <= v_max`` and each wheel within ``+-wheel_max``,
    scaled down together so the turning radius is kept. NaN commands become a stop."""
    if not (math.isfinite(v_mps) and math.isfinite(w_radps)):
        return np.zeros(2)
    if abs(v_mps) > v_max:
        s = v_max / abs(v_mps)
        v_mps, w_radps = v_mps * s, w_radps * s
    wl, wr = v_mps - w_radps * b / 2.0, v_mps + w_radps * b / 2.0  # twist_to_wheels, in scalars
    m = max(abs(wl), abs(wr))
    if m > wheel_max:
        s = wheel_max / m
        wl, wr = wl * s, wr * s
    return np.array([wl, wr])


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
class StepRecord:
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
    ``step(Command) -> (Observation, done)``. ``run`` drives it with a navigator.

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
        prim = w.primitives_at(t_s)
        d = point_distance_kernel(float(pose[0]), float(pose[1]), prim.circles, prim.segments, prim.poly_ranges)[0]
        if w.raster is not None:
            d = min(d, w.raster_distance(float(pose[0]), float(pose[1])))
        return float(d) - self.scenario.robot.radius_m

    def _sense(self) -> Observation:
        sc = self.scenario
        laser = scan_laser(sc.world, self.pose, self.t_s, sc.laser, self.rngs["laser"]) if sc.laser else None
        depth = scan_depth(sc.world, self.pose, self.t_s, sc.depth, self.rngs["depth"]) if sc.depth else None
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
    def step(self, cmd: Command) -> tuple[Observation, bool]:
        """Apply ``cmd`` for one control period; returns the next observation and ``done``."""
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
            self.odometry.accumulate(wheels, dt)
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
        return self._obs, self.done


class _Recorder:
    """Collects per-step values; a key published on only some steps is filled with NaN (or "")
    on the others, so every array has one row per logged step.

    A row starts with ``add("t_s", ...)``. Telemetry dicts are kept whole (one append per step)
    and turned into one column per key only at the end, by :meth:`arrays`."""

    def __init__(self) -> None:
        self.n = 0  # rows started
        self.rows: dict[str, list[Any]] = {}
        self.at: dict[str, list[int]] = {}
        self.groups: dict[str, list[tuple[int, dict[str, Any]]]] = {}

    def add_group(self, prefix: str, values: dict[str, Any]) -> None:
        """A whole telemetry dict for the current row, expanded into ``prefix + key`` arrays at
        the end (one append per step instead of one per key)."""
        if values:
            self.groups.setdefault(prefix, []).append((self.n - 1, dict(values)))

    def add(self, key: str, value: Any) -> None:
        if key == "t_s":
            self.n += 1
        vals = self.rows.get(key)
        if vals is None:
            vals = self.rows[key] = []
            self.at[key] = []
        vals.append(value)
        self.at[key].append(self.n - 1)

    def repeat_last(self, prefix: str) -> None:
        n = self.n
        for g, entries in self.groups.items():
            if g.startswith(prefix) and entries and entries[-1][0] == n - 2:
                entries.append((n - 1, entries[-1][1]))
        for k, vals in self.rows.items():
            if k.startswith(prefix) and vals and self.at[k][-1] == n - 2:
                vals.append(vals[-1])
                self.at[k].append(n - 1)

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for k, vals in self.rows.items():
            a = self._stack(vals)
            if a is not None:
                out[k] = self._place(a, self.at[k])
        for prefix, entries in self.groups.items():
            first = entries[0][1].keys()
            uniform = all(d.keys() == first for _, d in entries)  # the usual case: same keys every step
            keys: dict[str, None] = dict.fromkeys(first)
            if not uniform:
                for _, d in entries:
                    keys.update(dict.fromkeys(d))
            all_rows = [row for row, _ in entries]
            for k in keys:
                if uniform or all(k in d for _, d in entries):
                    rows, vals = all_rows, [d[k] for _, d in entries]
                else:
                    rows = [row for row, d in entries if k in d]
                    vals = [d[k] for _, d in entries if k in d]
                a = _telemetry_column(vals)
                if a is not None:
                    out[prefix + k] = self._place(a, rows)
        return out

    def _place(self, a: np.ndarray, at: list[int]) -> np.ndarray:
        """``a`` (one entry per recorded row ``at``) as ``(n, ...)`` rows, NaN or "" elsewhere."""
        n = self.n
        rows = np.asarray(at)
        if a.shape[0] == n and np.array_equal(rows, np.arange(n)):
            return a
        full = np.full(
            (n,) + a.shape[1:],
            "" if a.dtype.kind in "US" else np.nan,
            dtype=a.dtype if a.dtype.kind in "US" else float,
        )
        ok = (rows >= 0) & (rows < n)
        full[rows[ok]] = a[ok]
        return full

    @staticmethod
    def _stack(vals: list[Any]) -> np.ndarray | None:
        try:
            a = np.asarray(vals)
        except ValueError:
            a = None
        if a is None or a.dtype == object:
            try:
                return _pad([np.atleast_1d(np.asarray(v, dtype=float)) for v in vals])
            except (TypeError, ValueError):
                return np.asarray([str(v) for v in vals])
        return a


def _telemetry_column(vals: list[Any]) -> np.ndarray | None:
    """One telemetry key's values as an array: bools stay bool, numbers become float64,
    strings stay strings, array values are stacked (ragged ones NaN-padded)."""
    try:
        a = np.asarray(vals)
    except ValueError:
        a = None
    if a is not None and a.dtype != object:
        kind = a.dtype.kind
        if a.ndim > 1 and kind in "biuf":
            return a
        if a.ndim == 1:
            if kind == "b" or a.dtype == np.float64:
                return a
            if kind in "iuf":
                return a.astype(np.float64)
            if kind == "U" and all(isinstance(v, str) for v in vals):
                return a
    elif a is None and all(isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "biuf" for v in vals):
        return _pad(vals)  # ragged 1-D numeric arrays (e.g. one entry per gap)
    return _Recorder._stack([_telemetry_value(v) for v in vals])


def _pad(rows: list[np.ndarray]) -> np.ndarray:
    """Rows of different lengths as one float ``(len(rows), longest)`` array, NaN-padded."""
    m = max((r.shape[0] for r in rows), default=0)
    out = np.full((len(rows), m), np.nan)
    if rows and all(r.ndim == 1 for r in rows):  # the usual case, in one assignment
        lengths = np.array([r.shape[0] for r in rows])
        out[np.arange(m) < lengths[:, None]] = np.concatenate(rows)
        return out
    for i, r in enumerate(rows):
        out[i, : r.shape[0]] = r.reshape(-1)[:m]
    return out


def _telemetry_value(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(v)
    if isinstance(v, str):
        return v
    return np.asarray(v)


def run(
    scenario: Scenario,
    navigator: Any = None,
    seed: int | None = None,
    diagnoser: Any = None,
    progress: bool = False,
    record_telemetry: bool = True,
    callback: Any = None,
    on_step: Callable[[StepRecord], Any] | None = None,
) -> RunResult:
    """Run ``scenario`` to its end with ``navigator`` (default: the scenario's own).

    ``callback(sim, obs, cmd)`` (optional) is called after every control step (used by the
    MCAP writer and animations; nothing is drawn unless asked for).

    ``on_step(StepRecord)`` (optional) is called once per logged row, after the row is
    recorded (live streaming); it must not change what it is given, so the run is the same with
    and without it. A true return value ends the run there as ``stopped`` (e.g. on Ctrl-C), with
    the usual final row.

    >>> from ftnav.scenario import load_scenario
    >>> res = run(load_scenario("default"), seed=0)
    >>> res.outcome
    'goal_reached'
    """
    from ftnav.sim.factory import make_diagnoser, make_navigator

    m = scenario.model
    if navigator is None:
        navigator = make_navigator(m.navigator.name, m.navigator.params, scenario.source)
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
    rec = _Recorder()
    n_max = int(math.ceil(m.time_limit_s / m.control_dt_s)) + 1
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_max, desc=scenario.name, unit="step", leave=False)
    outcome, reason = "", ""

    def emit(o: Observation, pose: NDArray[np.float64], c: Command, final: bool) -> bool:
        if on_step is None:
            return False
        nav_t, diag_t = getattr(navigator, "telemetry", {}), getattr(diagnoser, "telemetry", {})
        return bool(on_step(StepRecord(rec.n - 1, o, pose, c, dict(nav_t), dict(diag_t or {}), final, navigator,
                                          scenario)))

    try:
        for _ in range(n_max):
            try:
                cmd = navigator.step(obs)
            except FtnavError as e:
                cmd, outcome, reason = Command.stop("error"), "navigator_error", str(e)
            if cmd.mode.startswith("abort"):
                outcome = "unreachable" if "unreachable" in cmd.mode else "stopped"
                reason = cmd.mode.partition(":")[2] or cmd.mode
            rec.add("t_s", obs.t_s)
            rec.add("pose_true", sim.pose.copy())
            rec.add("pose_odom", obs.odom_pose)
            rec.add("pose_est", obs.pose)
            rec.add("cmd_v_mps", float(cmd.v_mps) if math.isfinite(cmd.v_mps) else 0.0)
            rec.add("cmd_w_radps", float(cmd.w_radps) if math.isfinite(cmd.w_radps) else 0.0)
            rec.add("mode", cmd.mode)
            rec.add("wheel_meas_mps", obs.wheel_speeds_mps)
            if obs.laser is not None:
                rec.add("laser_ranges_m", obs.laser.ranges_m)
            if obs.depth is not None:
                rec.add("depth_m", obs.depth.depth_m)
            if record_telemetry:
                rec.add_group("tel/nav/", getattr(navigator, "telemetry", {}))
            if outcome:
                for key in ("wheel_cmd_mps", "wheel_sent_mps", "wheel_actual_mps"):
                    rec.add(key, np.zeros(2))
                rec.add("min_clearance_m", sim.last_clearance)
                _diag_telemetry(rec, diagnoser, record_telemetry)
                emit(obs, sim.pose.copy(), cmd, True)
                break
            seen = (obs, sim.pose.copy()) if on_step is not None else None
            obs, done = sim.step(cmd)
            rec.add("wheel_cmd_mps", sim.last_nominal)
            rec.add("wheel_sent_mps", sim.last_sent)
            rec.add("wheel_actual_mps", sim.last_actual)
            rec.add("min_clearance_m", sim.last_clearance)
            _diag_telemetry(rec, diagnoser, record_telemetry)
            stop = seen is not None and emit(seen[0], seen[1], cmd, False)
            if callback is not None:
                callback(sim, obs, cmd)
            if bar is not None:
                bar.update(1)
            if done or stop:
                outcome, reason = (sim.outcome, sim.reason) if done else ("stopped", "stopped by the on_step hook")
                # final sample: where the robot ended
                rec.add("t_s", obs.t_s)
                rec.add("pose_true", sim.pose.copy())
                rec.add("pose_odom", obs.odom_pose)
                rec.add("pose_est", obs.pose)
                rec.add("cmd_v_mps", 0.0)
                rec.add("cmd_w_radps", 0.0)
                rec.add("mode", "end")
                rec.add("wheel_meas_mps", obs.wheel_speeds_mps)
                if obs.laser is not None:
                    rec.add("laser_ranges_m", obs.laser.ranges_m)
                if obs.depth is not None:
                    rec.add("depth_m", obs.depth.depth_m)
                for key in ("wheel_cmd_mps", "wheel_sent_mps", "wheel_actual_mps"):
                    rec.add(key, np.zeros(2))
                rec.add("min_clearance_m", sim.last_clearance)
                rec.repeat_last("tel/")  # the end row carries the last published telemetry
                emit(obs, sim.pose.copy(), Command(0.0, 0.0, "end"), True)
                break
    finally:
        if bar is not None:
            bar.close()
    if not outcome:
        outcome, reason = "timeout", f"time limit {m.time_limit_s:g} s"
    arrays = rec.arrays()
    extra_meta = _sparse_histories(navigator, arrays)
    meta = {
        "scenario": scenario.name,
        "source": scenario.source,
        "navigator": nav_name,
        "seed": sim.seed,
        "outcome": outcome,
        "reason": reason,
        "control_dt_s": m.control_dt_s,
        "physics_dt_s": m.physics_dt_s,
        "robot": {
            "name": scenario.robot.name,
            "radius_m": scenario.robot.radius_m,
            "wheel_base_m": scenario.robot.wheel_base_m,
        },
        "goal_xy_m": scenario.goal_xy_m.tolist(),
        "goal_tolerance_m": m.goal_tolerance_m,
        "laser": None
        if scenario.laser is None
        else {
            "fov_rad": scenario.laser.fov_rad,
            "n_beams": scenario.laser.n_beams,
            "range_min_m": scenario.laser.range_min_m,
            "range_max_m": scenario.laser.range_max_m,
            "mount_x_m": scenario.laser.mount_x_m,
            "n_sectors": scenario.laser.n_sectors,
            "angles_rad": scenario.laser.angles_rad.tolist(),
        },
        "faults": [
            dict(
                onset_s=f.onset_s,
                bias_left_mps=f.bias_left_mps,
                bias_right_mps=f.bias_right_mps,
                gain_left=f.gain_left,
                gain_right=f.gain_right,
                end_s=None if math.isinf(f.end_s) else f.end_s,
            )
            for f in scenario.faults
        ],
        **extra_meta,
    }
    return RunResult(RunLog(arrays, meta), outcome, reason, scenario, nav_name, sim.seed)


def _diag_telemetry(rec: _Recorder, diagnoser: Any, on: bool) -> None:
    if on and diagnoser is not None:
        rec.add_group("tel/diag/", getattr(diagnoser, "telemetry", {}))


def _sparse_histories(navigator: Any, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Store a navigator's sparse histories in the log: its own map snapshots
    (``map_history() -> [(t_s, Grid int8)]`` as ``maps_t_s (M,)`` and ``maps (M, H, W)``) and
    its plans (``plan_history() -> [(t_s, (N, 2) m)]`` as ``plans_t_s (P,)`` and
    ``plans/<i>``)."""
    meta: dict[str, Any] = {}
    if hasattr(navigator, "map_history"):
        hist = list(navigator.map_history())
        if hist:
            g0 = hist[0][1]
            same = [h for h in hist if h[1].data.shape == g0.data.shape]
            arrays["maps_t_s"] = np.array([h[0] for h in same], dtype=float)
            arrays["maps"] = np.stack([np.asarray(h[1].data, dtype=np.int8) for h in same])
            meta["map_grid"] = {"resolution_m": g0.resolution_m, "origin_xy_m": list(g0.origin_xy_m)}
    if hasattr(navigator, "plan_history"):
        plans = list(navigator.plan_history())
        arrays["plans_t_s"] = np.array([p[0] for p in plans], dtype=float)
        for i, (_, path) in enumerate(plans):
            arrays[f"plans/{i}"] = np.asarray(path, dtype=float).reshape(-1, 2)
    return meta
