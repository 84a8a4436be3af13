"""The sensor-fault guard of the batched simulator: :class:`ftnav.diagnosis.sensor_faults.SensorFaultGuard`
for N robots, one numba call per control step (issue #20).

:func:`ftnav.sim.loop.run` wraps every navigator in a
:class:`~ftnav.diagnosis.sensor_faults.SensorFaultGuard` (on by default): a
:class:`~ftnav.diagnosis.sensor_faults.SensorFaultMonitor` watches each observation (encoders
against the heading sensor, invalid laser ranges, a frozen laser, encoders against scan-to-scan
motion); once it reports a fault the command is a stop (mode ``sensor_fault:<cause>``, the
navigator no longer stepped) and the run ends as ``sensor_fault`` when the robot is at rest or
``brake_time_s`` passed. :class:`BatchSensorGuard` does the same for the robots of a
:class:`~ftnav.sim.batch.BatchSimulator`: :func:`monitor_batch` performs the monitor's checks
for all robots in the same order with the same arithmetic (running sums, numpy's median), and
the fault's cause, time and detail string equal the single monitor's (a test compares whole
runs with an injected frozen laser against :func:`ftnav.sim.loop.run`, and the kernel against
the monitor on random observations: the plain reference is the monitor itself).

Without a laser stamp and without a depth camera (the batched simulator has neither), so the
``stale_laser_stamp`` and ``invalid_depth_row`` checks never fire, as in the loop.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ftnav.diagnosis.sensor_faults import SENSOR_FAULT_CAUSES, SensorFaultConfig, SensorFaultGuard

__all__ = ["BatchSensorGuard", "monitor_batch"]

_HEAD, _LASER, _FROZEN, _SCAN = 4, 2, 0, 5  # SENSOR_FAULT_CAUSES indices of the causes that can fire
# columns of the per-robot constant table ``cpar`` (N, _NC)
(_C_DT, _C_BASE, _C_YAW, _C_SCAN, _C_FROZEN_N, _C_FROZEN_M, _C_FROZEN_RAD, _C_MIN_RET, _C_INV_FRAC, _C_INV_N,
 _C_WIN, _C_SCAN_MIN, _C_STILL) = range(13)
_NC = 13
# columns of the per-robot state table ``fs`` (N, _NF)
(_F_PREV_HEAD, _F_HAS_HEAD, _F_HAS_PREV, _F_SAME, _F_MOVED, _F_TURNED, _F_BAD, _F_ENC, _F_HSUM, _F_TRAVEL,
 _F_CMD_TRAVEL, _F_CMD_GIVEN) = range(12)
_NF = 12


@njit(cache=True)
def _wrap(a):  # pragma: no cover - numba
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def _median(x, n):  # pragma: no cover - numba
    """``np.median(x[:n])`` (n >= 1): the middle order statistic, or the mean of the two."""
    s = np.sort(x[:n])
    h = n // 2
    if n % 2:
        return s[h]
    return (s[h - 1] + s[h]) / 2.0


@njit(cache=True)
def monitor_batch(active, t_s, wheel_meas, heading, ranges, no_return, n_beams, range_min, cmd, has_cmd, cpar, fs,
                  yaw, yaw_head, yaw_n, sc_travel, sc_cmd, sc_r, sc_nr, sc_min, sc_head, sc_n, prev, fault, fault_t,
                  fault_num):  # pragma: no cover - numba
    """``SensorFaultMonitor.update`` for every robot of ``active`` ``(N,)`` without a fault yet.

    Inputs: ``t_s`` ``(N,)``, ``wheel_meas`` ``(N, 2)`` (m/s), ``heading`` ``(N,)`` (rad),
    ``ranges`` / ``no_return`` ``(N, M)``, ``n_beams`` ``(N,)``, ``range_min`` ``(N,)`` (m),
    ``cmd`` ``(N, 2)`` the (v m/s, w rad/s) command of the period that led to this observation,
    valid where ``has_cmd`` ``(N,)``, ``cpar`` ``(N, 13)`` thresholds. State: ``fs`` ``(N, 12)``,
    the yaw ring ``yaw`` ``(N, W, 2)``, the scan ring ``sc_*`` ``(N, S + 1, ...)`` (``sc_cmd``: the
    commanded travel at each scan), ``prev`` ``(N, M)`` the last scan. Outputs: ``fault`` ``(N,)``
    cause index + 1 (0: none), ``fault_t`` ``(N,)``, ``fault_num`` ``(N, 4)`` the numbers of the
    detail string."""
    for i in range(active.shape[0]):
        if not active[i] or fault[i] != 0:
            continue
        found = -1
        dt = cpar[i, _C_DT]
        if has_cmd[i]:  # the commanded wheel travel, as the monitor sums it
            fs[i, _F_CMD_GIVEN] = 1.0
            vl = cmd[i, 0] - 0.5 * cpar[i, _C_BASE] * cmd[i, 1]
            vr = cmd[i, 0] + 0.5 * cpar[i, _C_BASE] * cmd[i, 1]
            if math.isfinite(vl) and math.isfinite(vr):
                fs[i, _F_CMD_TRAVEL] += (abs(vl) + abs(vr)) * dt
        wl = wheel_meas[i, 0]
        wr = wheel_meas[i, 1]
        wheels_ok = math.isfinite(wl) and math.isfinite(wr)
        travel = (abs(wl) + abs(wr)) * dt if wheels_ok else 0.0
        fs[i, _F_TRAVEL] += travel
        h = heading[i]
        dhead = 0.0
        if math.isfinite(h):
            if fs[i, _F_HAS_HEAD] > 0.0:
                dhead = _wrap(h - fs[i, _F_PREV_HEAD])
            fs[i, _F_PREV_HEAD] = h
            fs[i, _F_HAS_HEAD] = 1.0
        win = int(cpar[i, _C_WIN])
        if wheels_ok:
            if yaw_n[i] == win:
                a0 = yaw[i, yaw_head[i], 0]
                b0 = yaw[i, yaw_head[i], 1]
                fs[i, _F_ENC] -= a0
                fs[i, _F_HSUM] -= b0
                yaw_head[i] = (yaw_head[i] + 1) % win
                yaw_n[i] -= 1
            a1 = (wr - wl) / cpar[i, _C_BASE] * dt
            k = (yaw_head[i] + yaw_n[i]) % win
            yaw[i, k, 0] = a1
            yaw[i, k, 1] = dhead
            yaw_n[i] += 1
            fs[i, _F_ENC] += a1
            fs[i, _F_HSUM] += dhead
            enc = fs[i, _F_ENC]
            hs = fs[i, _F_HSUM]
            if yaw_n[i] == win and abs(enc - hs) > cpar[i, _C_YAW]:
                found = _HEAD
                fault_num[i, 0] = enc
                fault_num[i, 1] = yaw_n[i] * dt
                fault_num[i, 2] = hs
        # the laser
        m = n_beams[i]
        rmin = range_min[i]
        n_bad = 0
        ret = 0
        same = fs[i, _F_HAS_PREV] > 0.0
        for j in range(m):
            v = ranges[i, j]
            if not (math.isfinite(v) and v >= 0.0):
                n_bad += 1
            elif v >= rmin and not no_return[i, j]:
                ret += 1
            if same:
                p = prev[i, j]
                if not (v == p or (math.isnan(v) and math.isnan(p))):
                    same = False
        frac = n_bad / m if m else 0.0
        if frac > cpar[i, _C_INV_FRAC]:
            fs[i, _F_BAD] += 1.0
        else:
            fs[i, _F_BAD] = 0.0
        if found < 0 and fs[i, _F_BAD] >= cpar[i, _C_INV_N]:
            found = _LASER
            fault_num[i, 0] = 100 * frac
        if same:
            fs[i, _F_SAME] += 1.0
            fs[i, _F_MOVED] += travel
            fs[i, _F_TURNED] += dhead  # net turn (the single guard's rule)
        else:
            fs[i, _F_SAME] = 0.0
            fs[i, _F_MOVED] = 0.0
            fs[i, _F_TURNED] = 0.0
        if (found < 0 and fs[i, _F_SAME] >= cpar[i, _C_FROZEN_N] and ret >= cpar[i, _C_MIN_RET]
                and (fs[i, _F_MOVED] >= cpar[i, _C_FROZEN_M] or abs(fs[i, _F_TURNED]) >= cpar[i, _C_FROZEN_RAD])):
            found = _FROZEN
            fault_num[i, 0] = fs[i, _F_SAME] + 1
            fault_num[i, 1] = fs[i, _F_MOVED]
            fault_num[i, 2] = abs(fs[i, _F_TURNED])
        for j in range(m):
            prev[i, j] = ranges[i, j]
        fs[i, _F_HAS_PREV] = 1.0
        # the scan ring (a deque of scan_window + 1 scans)
        cap = sc_r.shape[1]
        if sc_n[i] == cap:
            sc_head[i] = (sc_head[i] + 1) % cap
            sc_n[i] -= 1
        k = (sc_head[i] + sc_n[i]) % cap
        sc_travel[i, k] = fs[i, _F_TRAVEL]
        sc_cmd[i, k] = fs[i, _F_CMD_TRAVEL]
        for j in range(m):
            sc_r[i, k, j] = ranges[i, j]
            sc_nr[i, k, j] = no_return[i, j]
        sc_min[i, k] = rmin
        sc_n[i] += 1
        n_sc = sc_n[i]
        smin = int(cpar[i, _C_SCAN_MIN])
        if found < 0 and not same and n_sc > smin:
            tr = fs[i, _F_TRAVEL]
            j = n_sc - 1
            while j > 0 and tr - sc_travel[i, (sc_head[i] + j - 1) % cap] < cpar[i, _C_STILL]:
                j -= 1
            if n_sc - 1 - j >= smin:
                e = (sc_head[i] + j) % cap
                om = sc_min[i, e]
                diffs = np.empty(m)
                nd = 0
                for q in range(m):
                    o = sc_r[i, e, q]
                    r = ranges[i, q]
                    if (math.isfinite(o) and o >= om and not sc_nr[i, e, q] and math.isfinite(r) and r >= rmin
                            and not no_return[i, q]):
                        diffs[nd] = abs(r - o)
                        nd += 1
                if nd >= cpar[i, _C_MIN_RET]:
                    motion = _median(diffs, nd)
                    told_m = fs[i, _F_CMD_TRAVEL] - sc_cmd[i, e]
                    told = fs[i, _F_CMD_GIVEN] == 0.0 or told_m >= cpar[i, _C_FROZEN_M]
                    if motion > cpar[i, _C_SCAN] and told:
                        found = _SCAN
                        fault_num[i, 0] = tr - sc_travel[i, e]
                        fault_num[i, 1] = (n_sc - 1 - j) * dt
                        fault_num[i, 2] = motion
                        fault_num[i, 3] = told_m
        if found >= 0:
            fault[i] = found + 1
            fault_t[i] = t_s[i]


class BatchSensorGuard:
    """:class:`~ftnav.diagnosis.sensor_faults.SensorFaultGuard` for the N robots of a batched
    simulator (see the module docstring); thresholds per robot from its scenario, as
    :meth:`SensorFaultGuard.for_scenario` sets them.

    Call :meth:`update` once per control step before the navigators decide (it returns the robots
    whose commands must be the stop), and :meth:`done` after the step.
    """

    def __init__(self, scenarios: Sequence[Any], config: SensorFaultConfig | None = None) -> None:
        n = len(scenarios)
        self.n = n
        cfg = config or SensorFaultConfig()
        if cfg.scan_motion_both_sides:
            raise ValueError("BatchSensorGuard: SensorFaultConfig.scan_motion_both_sides is not batched "
                             "(run these scenarios with run())")
        self.config = cfg
        self.cpar = np.zeros((n, _NC))
        for i, sc in enumerate(scenarios):
            mon = SensorFaultGuard.for_scenario(sc, cfg).monitor  # the single guard's thresholds
            row = self.cpar[i]
            row[_C_DT], row[_C_BASE] = mon.control_dt_s, mon.wheel_base_m
            row[_C_YAW], row[_C_SCAN] = mon.yaw_threshold_rad, mon.scan_threshold_m
            row[_C_FROZEN_N], row[_C_FROZEN_M], row[_C_FROZEN_RAD] = cfg.frozen_scans, cfg.frozen_motion_m, \
                cfg.frozen_turn_rad
            row[_C_MIN_RET], row[_C_INV_FRAC], row[_C_INV_N] = cfg.min_returns, cfg.invalid_fraction, \
                cfg.invalid_periods
            row[_C_WIN], row[_C_SCAN_MIN], row[_C_STILL] = cfg.window_periods, cfg.scan_min_periods, \
                cfg.encoder_still_m
        m = max(sc.laser.n_beams for sc in scenarios)
        self.n_beams = np.array([sc.laser.n_beams for sc in scenarios], dtype=np.int64)
        self.range_min = np.array([sc.laser.range_min_m for sc in scenarios], dtype=float)
        s = cfg.scan_window_periods + 1
        self.fs = np.zeros((n, _NF))
        self.yaw = np.zeros((n, cfg.window_periods, 2))
        self.yaw_head = np.zeros(n, dtype=np.int64)
        self.yaw_n = np.zeros(n, dtype=np.int64)
        self.sc_travel = np.zeros((n, s))
        self.sc_cmd = np.zeros((n, s))
        self.sc_r = np.zeros((n, s, m))
        self.sc_nr = np.zeros((n, s, m), dtype=np.bool_)
        self.sc_min = np.zeros((n, s))
        self.sc_head = np.zeros(n, dtype=np.int64)
        self.sc_n = np.zeros(n, dtype=np.int64)
        self.prev = np.zeros((n, m))
        self.fault = np.zeros(n, dtype=np.int64)
        self.fault_t = np.zeros(n)
        self.fault_num = np.zeros((n, 4))
        self.t_end = np.zeros(n)
        self.cmd = np.zeros((n, 2))  # the last command per robot (v m/s, w rad/s), see commanded()
        self.has_cmd = np.zeros(n, dtype=np.bool_)

    def reset(self, indices: Sequence[int] | NDArray[np.int64] | None = None) -> None:
        """Forget the history of robots ``indices`` (default: all), as ``SensorFaultMonitor.reset``."""
        idx = np.arange(self.n) if indices is None else np.asarray(indices, dtype=np.int64)
        for a in (self.fs, self.yaw_head, self.yaw_n, self.sc_head, self.sc_n, self.fault, self.fault_t,
                  self.has_cmd):
            a[idx] = 0

    def commanded(self, v_mps: NDArray[np.float64], w_radps: NDArray[np.float64],
                  robots: Sequence[int] | NDArray[np.int64]) -> None:
        """Record the commands ``(N,)`` sent to ``robots`` this step: the next :meth:`update`
        passes them to the checks as ``SensorFaultGuard`` passes its last command."""
        idx = np.asarray(robots, dtype=np.int64)
        self.cmd[idx, 0] = np.asarray(v_mps, dtype=float)[idx]
        self.cmd[idx, 1] = np.asarray(w_radps, dtype=float)[idx]
        self.has_cmd[idx] = True

    def update(self, sim: Any, active: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """Check the current observations of ``sim``'s robots ``active`` ``(N,)``; returns the
        robots ``(N,)`` with a fault (now or before), whose command must be :meth:`mode`'s stop."""
        monitor_batch(np.asarray(active, dtype=np.bool_), sim.t_s, sim.wheel_meas,
                      np.ascontiguousarray(sim.est_pose[:, 2]), sim.laser_ranges_m, sim.laser_no_return,
                      self.n_beams, self.range_min, self.cmd, self.has_cmd, self.cpar, self.fs, self.yaw,
                      self.yaw_head, self.yaw_n, self.sc_travel, self.sc_cmd, self.sc_r, self.sc_nr, self.sc_min,
                      self.sc_head, self.sc_n, self.prev, self.fault, self.fault_t, self.fault_num)
        return self.fault != 0

    def cause(self, i: int) -> str:
        """Robot ``i``'s fault cause ("" without a fault)."""
        f = int(self.fault[i])
        return SENSOR_FAULT_CAUSES[f - 1] if f else ""

    def mode(self, i: int) -> str:
        """The stop's mode string, ``sensor_fault:<cause>``."""
        return f"sensor_fault:{self.cause(i)}"

    def report(self, i: int) -> str:
        """``str(SensorFaultReport)`` of robot ``i``'s fault (the single monitor's text)."""
        c = self.cause(i)
        a, b, d, told = (float(x) for x in self.fault_num[i])
        if c == "encoder_heading_disagree":
            detail = f"encoders imply {a:+.2f} rad of turn over {b:.1f} s, the heading sensor {d:+.2f} rad"
        elif c == "invalid_laser":
            detail = f"{a:.0f}% of the beams NaN, inf or negative"
        elif c == "frozen_laser":
            detail = f"{int(a)} identical scans while the robot moved {b:.2f} m and turned {d:.2f} rad"
        elif c == "encoder_scan_disagree":
            told_txt = f"; commanded travel {told:.2f} m" if self.fs[i, _F_CMD_GIVEN] else ""
            detail = (f"encoders report {a:.3f} m of wheel travel over {b:.1f} s while the scan moved {d:.2f} m "
                      f"(median range change; right {d:.2f} m, left {d:.2f} m{told_txt})")
        else:
            return ""
        return f"{c} at t={float(self.fault_t[i]):.2f} s: {detail}"

    def done(self, i: int, t_s: float, wheel_speeds_mps: NDArray[np.float64]) -> bool:
        """``SensorFaultGuard.done``: robot ``i`` has a fault and is at rest (both actual wheel
        speeds ``(2,)`` below ``rest_speed_mps``) or ``brake_time_s`` passed since detection."""
        if not self.fault[i]:
            return False
        self.t_end[i] = float(t_s)
        c = self.config
        at_rest = bool(np.all(np.abs(np.asarray(wheel_speeds_mps, dtype=float)) < c.rest_speed_mps))
        return at_rest or float(t_s) - float(self.fault_t[i]) >= c.brake_time_s

    def reason(self, i: int) -> str:
        """``SensorFaultGuard.reason()`` of robot ``i``."""
        return f"{self.report(i)} (stopped; run ended at t={float(self.t_end[i]):.2f} s)" if self.fault[i] else ""
