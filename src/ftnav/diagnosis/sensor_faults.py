"""Sensor-fault detection: stale or frozen scans, invalid ranges, stuck or disagreeing encoders,
an invalid depth row. Beyond the thesis (which diagnoses actuator faults only).

:class:`SensorFaultMonitor` watches every :class:`~ftnav.control.base.Observation` of a run and
reports the first fault it finds as a :class:`SensorFaultReport` (cause, time, detail). Checks,
each over consecutive control periods so one odd reading is not an alarm:

* **frozen laser**: ``frozen_scans`` scans bit-identical to the one before while odometry or the
  heading sensor says the robot moved (``frozen_motion_m`` of wheel travel or a net turn of
  ``frozen_turn_rad``: the heading sensor's white noise, summed as absolute steps, would reach it
  on a robot at rest within a second) and at least ``min_returns`` beams had a return (a
  noise-free laser in open space or a robot at rest legitimately repeats its scan); or laser
  stamps (when given) not advancing.
* **invalid laser**: more than ``invalid_fraction`` of the beams NaN, inf or negative for
  ``invalid_periods`` periods (``no_return`` beams at ``range_max_m`` are valid).
* **invalid depth row**: more than ``invalid_fraction`` of the columns NaN, inf or negative
  (0 is the Kinect's "no return" and is valid) for ``invalid_periods`` periods.
* **encoders vs heading**: over the last ``window_periods`` periods the yaw the encoders imply,
  ``sum (v_R - v_L) / b * dt``, differs from the heading sensor's yaw change by more than
  ``yaw_disagree_rad + 4 sqrt(2) sigma_heading`` (a stuck or slipping encoder).
* **encoders vs scan motion**: the encoders report less than ``encoder_still_m`` of wheel travel
  since a scan at least ``scan_min_periods`` (at most ``scan_window_periods``) periods old, while
  the median range change since that scan of the beams valid in both exceeds
  ``scan_motion_m + 3 sqrt(2) sigma_laser``, and, when the commands are known
  (:class:`SensorFaultGuard` passes them), the commanded wheel travel over that time is at
  least ``frozen_motion_m``: both encoders stuck while the robot drives. A moving obstacle
  passing close to a robot at rest can cover half the field of view or more: the fault-free
  sweep of ``benchmarks/bench_sensor_faults.py`` had three such false alarms with the median
  alone, all with the robot told to stand still. ``scan_motion_both_sides`` (off) also asks
  for the median change on each side of the scan (bearing below and above 0): it removes a
  one-sided block without commands, but missed goto's stuck encoders in the fault matrix.

:class:`SensorFaultGuard` is what the simulation loop uses: once the monitor reports a fault it
replaces every navigator's command by a stop until the robot is at rest (or ``brake_time_s``
passed), and the run ends with outcome ``sensor_fault``. The loop does this once for every
navigator, so none of them needs its own check.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from ftnav.control.base import Command, Observation
from ftnav.geometry import angle_diff

__all__ = ["SensorFaultConfig", "SensorFaultReport", "SensorFaultMonitor", "SensorFaultGuard",
           "invalid_fraction", "scan_summary", "SENSOR_FAULT_CAUSES"]

SENSOR_FAULT_CAUSES = ("frozen_laser", "stale_laser_stamp", "invalid_laser", "invalid_depth_row",
                       "encoder_heading_disagree", "encoder_scan_disagree")


@dataclass(frozen=True, slots=True)
class SensorFaultConfig:
    """Thresholds of :class:`SensorFaultMonitor` (see the module docstring)."""

    frozen_scans: int = 2
    frozen_motion_m: float = 0.02
    frozen_turn_rad: float = 0.05
    min_returns: int = 5
    invalid_fraction: float = 0.5
    invalid_periods: int = 2
    window_periods: int = 10
    yaw_disagree_rad: float = 0.05
    scan_window_periods: int = 15
    scan_min_periods: int = 3
    scan_motion_m: float = 0.03
    scan_motion_both_sides: bool = False
    encoder_still_m: float = 0.004
    brake_time_s: float = 3.0
    rest_speed_mps: float = 0.005

    def __post_init__(self) -> None:
        for name in ("frozen_scans", "min_returns", "invalid_periods", "window_periods", "scan_window_periods",
                     "scan_min_periods"):
            if getattr(self, name) < 1:
                raise ValueError(f"SensorFaultConfig.{name} must be >= 1")
        if not 0.0 < self.invalid_fraction <= 1.0:
            raise ValueError("SensorFaultConfig.invalid_fraction must be in (0, 1]")



_EMPTY = np.zeros(0)


@dataclass(frozen=True, slots=True)
class SensorFaultReport:
    """A detected sensor fault: ``cause`` (one of :data:`SENSOR_FAULT_CAUSES`), the time
    ``t_s`` of the observation that confirmed it and a one-line ``detail``."""

    cause: str
    t_s: float
    detail: str

    def __str__(self) -> str:
        return f"{self.cause} at t={self.t_s:.2f} s: {self.detail}"


def invalid_fraction(values: NDArray[np.float64]) -> float:
    """Fraction of ``values`` ``(n,)`` that are NaN, inf or negative (0 for an empty array).

    >>> invalid_fraction(np.array([1.0, np.nan, -1.0, np.inf]))
    0.75
    """
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return 0.0
    return float(np.count_nonzero(~(np.isfinite(v) & (v >= 0.0)))) / v.size


@numba.njit(cache=True)
def scan_summary(ranges_m: NDArray[np.float64], prev_m: NDArray[np.float64], range_min_m: float,
                 no_return: NDArray[np.bool_]) -> tuple[int, bool, int]:
    """One pass over a scan ``(n,)``: ``(n_invalid, identical, n_returns)``: beams NaN, inf or
    negative; whether ``ranges_m`` equals ``prev_m`` ``(n,)`` element for element (NaN equal to
    NaN; False when the lengths differ); beams with a valid return (finite, ``>= range_min_m``,
    not ``no_return`` ``(n,)``). :func:`scan_summary_reference` is the plain-numpy version.

    >>> scan_summary(np.array([1.0, np.nan, 2.0]), np.array([1.0, np.nan, 2.0]), 0.02, np.zeros(3, np.bool_))
    (1, True, 2)
    """
    n = ranges_m.shape[0]
    same = prev_m.shape[0] == n
    bad = 0
    ret = 0
    for i in range(n):
        v = ranges_m[i]
        if not (np.isfinite(v) and v >= 0.0):
            bad += 1
        elif v >= range_min_m and not no_return[i]:
            ret += 1
        if same:
            p = prev_m[i]
            if not (v == p or (np.isnan(v) and np.isnan(p))):
                same = False
    return bad, same, ret


def scan_summary_reference(ranges_m: NDArray[np.float64], prev_m: NDArray[np.float64], range_min_m: float,
                           no_return: NDArray[np.bool_]) -> tuple[int, bool, int]:
    """Plain-numpy :func:`scan_summary` (the reference its test compares against)."""
    r = np.asarray(ranges_m, dtype=float)
    valid = np.isfinite(r) & (r >= 0.0)
    same = prev_m.shape == r.shape and bool(np.array_equal(r, prev_m, equal_nan=True))
    returns = valid & (r >= range_min_m) & ~np.asarray(no_return, dtype=bool)
    return int(np.count_nonzero(~valid)), same, int(np.count_nonzero(returns))


class SensorFaultMonitor:
    """Watches observations for sensor faults; ``update(obs)`` returns the first fault found
    (and keeps returning it), else None. ``telemetry`` holds the signals of the last update.

    Parameters
    ----------
    wheel_base_m : distance between the wheels (m).
    control_dt_s : control period (s).
    heading_noise_std_rad, laser_noise_std_m : the sensors' noise, widening the thresholds.

    >>> from ftnav.sensors.types import LaserScan
    >>> m = SensorFaultMonitor(0.23, 0.1)
    >>> scan = LaserScan(np.full(10, np.nan), np.linspace(-1, 1, 10), np.zeros(10, bool), 0.02, 4.0)
    >>> obs = Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan, None)
    >>> m.update(obs) is None, str(m.update(obs))
    (True, 'invalid_laser at t=0.00 s: 100% of the beams NaN, inf or negative')
    """

    def __init__(self, wheel_base_m: float, control_dt_s: float, config: SensorFaultConfig | None = None,
                 heading_noise_std_rad: float = 0.0, laser_noise_std_m: float = 0.0) -> None:
        self.config = config or SensorFaultConfig()
        self.wheel_base_m = float(wheel_base_m)
        self.control_dt_s = float(control_dt_s)
        self.yaw_threshold_rad = self.config.yaw_disagree_rad + 4.0 * math.sqrt(2.0) * heading_noise_std_rad
        self.scan_threshold_m = self.config.scan_motion_m + 3.0 * math.sqrt(2.0) * laser_noise_std_m
        self.reset()

    def reset(self) -> None:
        c = self.config
        self.fault: SensorFaultReport | None = None
        self._prev_ranges: NDArray[np.float64] | None = None
        self._prev_heading: float | None = None
        self._prev_stamp: float | None = None
        self._same = 0
        self._stale = 0
        self._moved_m = 0.0
        self._turned_rad = 0.0
        self._bad_laser = 0
        self._bad_depth = 0
        self._yaw: deque[tuple[float, float]] = deque(maxlen=c.window_periods)
        self._enc_sum = self._head_sum = 0.0  # running sums over self._yaw
        # (cumulative wheel travel (m), ranges (n,), no_return (n,), range_min_m)
        self._scans: deque[tuple[float, NDArray[np.float64], NDArray[np.bool_], float]] = deque(
            maxlen=c.scan_window_periods + 1)
        self._travel_m = 0.0
        self._cmd_travel_m = 0.0  # cumulative commanded wheel travel (m), when commands are given
        self._cmd_given = False
        self._cmd_at_scan: deque[float] = deque(maxlen=c.scan_window_periods + 1)
        self.telemetry: dict[str, Any] = {"fault": False, "cause": "", "laser_invalid_frac": 0.0,
                                          "depth_invalid_frac": 0.0, "yaw_disagree_rad": 0.0,
                                          "scan_motion_m": 0.0, "same_scans": 0}

    def update(self, obs: Observation, laser_stamp_s: float | None = None,
               command: Command | None = None) -> SensorFaultReport | None:
        """Check one observation; ``laser_stamp_s`` is the scan's own time stamp when known;
        ``command`` the command of the period that led to it (None: unknown, e.g. the first; a
        monitor never given one judges the scan motion without it)."""
        if self.fault is not None:
            return self.fault
        if command is not None:
            self._cmd_given = True
            vl = command.v_mps - 0.5 * self.wheel_base_m * command.w_radps
            vr = command.v_mps + 0.5 * self.wheel_base_m * command.w_radps
            if math.isfinite(vl) and math.isfinite(vr):
                self._cmd_travel_m += (abs(vl) + abs(vr)) * self.control_dt_s
        c, tel, t = self.config, self.telemetry, float(obs.t_s)
        found: tuple[str, str] | None = None
        dt = self.control_dt_s
        wl, wr = float(obs.wheel_speeds_mps[0]), float(obs.wheel_speeds_mps[1])
        wheels_ok = math.isfinite(wl) and math.isfinite(wr)
        travel = (abs(wl) + abs(wr)) * dt if wheels_ok else 0.0
        self._travel_m += travel
        heading = float(obs.heading_rad)
        dhead = 0.0
        if math.isfinite(heading):
            if self._prev_heading is not None:
                dhead = float(angle_diff(heading, self._prev_heading))
            self._prev_heading = heading
        # -- encoders against the heading sensor
        if wheels_ok:
            if len(self._yaw) == c.window_periods:
                a0, b0 = self._yaw[0]
                self._enc_sum -= a0
                self._head_sum -= b0
            a1 = (wr - wl) / self.wheel_base_m * dt
            self._yaw.append((a1, dhead))
            self._enc_sum += a1
            self._head_sum += dhead
            enc, head = self._enc_sum, self._head_sum
            tel["yaw_disagree_rad"] = abs(enc - head)
            if len(self._yaw) == c.window_periods and abs(enc - head) > self.yaw_threshold_rad:
                found = ("encoder_heading_disagree",
                         f"encoders imply {enc:+.2f} rad of turn over {len(self._yaw) * dt:.1f} s, the heading "
                         f"sensor {head:+.2f} rad")
        # -- the laser
        scan = obs.laser
        if scan is not None:
            r = np.asarray(scan.ranges_m, dtype=np.float64)
            no_ret = np.asarray(scan.no_return, dtype=np.bool_)
            prev = self._prev_ranges if self._prev_ranges is not None else _EMPTY
            n_bad, same, returns = scan_summary(r, prev, float(scan.range_min_m), no_ret)
            same = same and self._prev_ranges is not None
            frac = n_bad / r.size if r.size else 0.0
            tel["laser_invalid_frac"] = frac
            self._bad_laser = self._bad_laser + 1 if frac > c.invalid_fraction else 0
            if found is None and self._bad_laser >= c.invalid_periods:
                found = ("invalid_laser", f"{100 * frac:.0f}% of the beams NaN, inf or negative")
            if laser_stamp_s is not None:
                stale = self._prev_stamp is not None and not laser_stamp_s > self._prev_stamp
                self._stale = self._stale + 1 if stale else 0
                self._prev_stamp = laser_stamp_s if self._prev_stamp is None else max(self._prev_stamp,
                                                                                     laser_stamp_s)
                if found is None and self._stale >= c.frozen_scans:
                    found = ("stale_laser_stamp", f"scan stamp has not advanced for {self._stale} periods")
            if same:
                self._same += 1
                self._moved_m += travel
                self._turned_rad += dhead  # net turn: the heading sensor's white noise does not add up
            else:
                self._same, self._moved_m, self._turned_rad = 0, 0.0, 0.0
            tel["same_scans"] = self._same
            if (found is None and self._same >= c.frozen_scans and returns >= c.min_returns
                    and (self._moved_m >= c.frozen_motion_m or abs(self._turned_rad) >= c.frozen_turn_rad)):
                found = ("frozen_laser",
                         f"{self._same + 1} identical scans while the robot moved {self._moved_m:.2f} m and "
                         f"turned {abs(self._turned_rad):.2f} rad")
            r = r.copy()
            self._prev_ranges = r
            # -- encoders against scan-to-scan motion (only while the encoders report no travel)
            self._scans.append((self._travel_m, r, no_ret, float(scan.range_min_m)))
            self._cmd_at_scan.append(self._cmd_travel_m)
            tel["scan_motion_m"] = 0.0
            if found is None and not same and len(self._scans) > c.scan_min_periods:
                # the oldest scan since which the encoders report (almost) no wheel travel
                j = len(self._scans) - 1
                while j > 0 and self._travel_m - self._scans[j - 1][0] < c.encoder_still_m:
                    j -= 1
                if len(self._scans) - 1 - j >= c.scan_min_periods:
                    t0, old, old_nr, old_min = self._scans[j]
                    both = (np.isfinite(old) & (old >= old_min) & ~old_nr & np.isfinite(r)
                            & (r >= scan.range_min_m) & ~no_ret) if old.shape == r.shape else None
                    if both is not None and np.count_nonzero(both) >= c.min_returns:
                        change = np.abs(r[both] - old[both])
                        motion = float(np.median(change))
                        tel["scan_motion_m"] = motion
                        if motion > self.scan_threshold_m:
                            left = np.asarray(scan.angles_rad, dtype=np.float64)[both] > 0.0
                            n_left = int(np.count_nonzero(left))
                            sides = (float(np.median(change[~left])), float(np.median(change[left]))) if (
                                min(n_left, change.size - n_left) >= c.min_returns) else None
                            told_m = self._cmd_travel_m - self._cmd_at_scan[j]
                            told = not self._cmd_given or told_m >= c.frozen_motion_m
                            if not c.scan_motion_both_sides:
                                sides = (motion, motion)
                            if sides is not None and min(sides) > self.scan_threshold_m and told:
                                told_txt = f"; commanded travel {told_m:.2f} m" if self._cmd_given else ""
                                found = ("encoder_scan_disagree",
                                         f"encoders report {self._travel_m - t0:.3f} m of wheel travel over "
                                         f"{(len(self._scans) - 1 - j) * dt:.1f} s while the scan moved "
                                         f"{motion:.2f} m (median range change; right {sides[0]:.2f} m, "
                                         f"left {sides[1]:.2f} m{told_txt})")
        # -- the depth row
        row = obs.depth
        if row is not None:
            d = np.asarray(row.depth_m, dtype=np.float64)
            n_bad = scan_summary(d, _EMPTY, 0.0, np.zeros(d.shape[0], np.bool_))[0] if d.size else 0
            frac = n_bad / d.size if d.size else 0.0
            tel["depth_invalid_frac"] = frac
            self._bad_depth = self._bad_depth + 1 if frac > c.invalid_fraction else 0
            if found is None and self._bad_depth >= c.invalid_periods:
                found = ("invalid_depth_row", f"{100 * frac:.0f}% of the depth columns NaN, inf or negative")
        if found is not None:
            self.fault = SensorFaultReport(found[0], t, found[1])
            tel["fault"], tel["cause"] = True, found[0]
        return self.fault


class SensorFaultGuard:
    """The simulation loop's safe stop on a sensor fault, the same for every navigator.

    ``command(obs, nav_step)`` returns ``nav_step(obs)`` while the sensors are healthy and a stop
    command (mode ``sensor_fault:<cause>``) once the monitor reported a fault;
    ``done(t_s, speeds)`` is True once the robot is at rest (both actual wheel speeds ``(2,)``
    below ``rest_speed_mps``) or ``brake_time_s`` passed since detection.
    """

    def __init__(self, monitor: SensorFaultMonitor) -> None:
        self.monitor = monitor
        self.detected_at_s: float | None = None
        self._t_s = 0.0
        self._last_cmd: Command | None = None  # the command that led to the next observation

    @classmethod
    def for_scenario(cls, scenario: Any, config: SensorFaultConfig | None = None) -> SensorFaultGuard:
        """The guard of a :class:`~ftnav.scenario.Scenario`, thresholds widened by its sensor noise."""
        laser_noise = scenario.laser.noise_std_m if scenario.laser is not None else 0.0
        return cls(SensorFaultMonitor(scenario.robot.wheel_base_m, scenario.model.control_dt_s, config,
                                      scenario.heading.noise_std_rad, laser_noise))

    @property
    def fault(self) -> SensorFaultReport | None:
        return self.monitor.fault

    @property
    def telemetry(self) -> dict[str, Any]:
        return self.monitor.telemetry

    def command(self, obs: Observation, nav_step: Any) -> Command:
        self._t_s = float(obs.t_s)
        fault = self.monitor.update(obs, command=self._last_cmd)
        if fault is None:
            cmd: Command = nav_step(obs)
            self._last_cmd = cmd
            return cmd
        if self.detected_at_s is None:
            self.detected_at_s = fault.t_s
        self._last_cmd = Command(0.0, 0.0, f"sensor_fault:{fault.cause}")
        return self._last_cmd

    def done(self, t_s: float, wheel_speeds_mps: NDArray[np.float64]) -> bool:
        if self.detected_at_s is None:
            return False
        self._t_s = float(t_s)
        c = self.monitor.config
        at_rest = bool(np.all(np.abs(np.asarray(wheel_speeds_mps, dtype=float)) < c.rest_speed_mps))
        return at_rest or self._t_s - self.detected_at_s >= c.brake_time_s

    def reason(self) -> str:
        f = self.monitor.fault
        return "" if f is None else f"{f} (stopped; run ended at t={self._t_s:.2f} s)"
