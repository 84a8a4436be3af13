"""Wheel-encoder faults injected into real encoder ticks, detected and isolated against
scan-matched motion.

Reference motion: scan matching without loop closure (:func:`ftnav.logs.slam.run_slam`) on the
clean log gives keyframe poses; between consecutive keyframes ``j-1 -> j`` the forward
displacement ``ds`` and the turn ``dth`` give the wheel displacements the laser saw,
``d_left = ds - dth b / 2``, ``d_right = ds + dth b / 2`` (``b`` the wheel base). The encoders
give their own ``e_left``, ``e_right`` from the ticks.

Residual test, per wheel, over a sliding window of ``window`` keyframe steps: the least-squares
gain ``g = sum((e - d) d) / sum(d d)`` and bias ``beta = sum(e - d - g d) / sum(dt)`` (m/s).
Thresholds come from noise measured on real data, as the thesis derives its threshold from the
measured noise: on a *clean* calibration run (the other log of the pair), the windowed
statistics have a mean (a calibration offset: the nominal wheel radius is not exact) and a
spread; a statistic alarms when it leaves ``mean +- max(k_sigma * std, margin * max|dev|)``.
The faulty wheel is named by :func:`ftnav.diagnosis.estimator.isolate` on the statistics
scaled by their thresholds.

Faults: a gain fault of size ``k`` from time ``t_f`` on scales the wheel's tick increments by
``1 + k``; a bias fault adds ``beta`` m/s of wheel travel (as ticks, rounded) per scan period.
The scan-matched reference is computed once on the clean log (the laser is the same in the
faulty copy; the odometry is only the matcher's prior inside its window).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.diagnosis.estimator import isolate
from ftnav.errors import InputError
from ftnav.io.robotlog import RobotLog, relative, ticks_to_odometry
from ftnav.logs.slam import SlamConfig, run_slam

__all__ = ["FaultConfig", "inject_fault", "reference_motion", "wheel_statistics", "calibrate",
           "detect", "gain_noise_floor", "run_fault_study"]


@dataclass(frozen=True, slots=True)
class FaultConfig:
    window: int = 12
    k_sigma: float = 5.0
    margin: float = 1.25
    onset_fraction: float = 0.4
    bias_mps: float = 0.02


def inject_fault(ticks: NDArray[np.int64], kind: str, wheel: str, size: float, onset: int,
                 t_s: NDArray[np.float64] | None = None, robot: dict[str, float] | None = None
                 ) -> NDArray[np.int64]:
    """Faulty copy of cumulative ``ticks`` ``(N, 2)``: from scan ``onset`` on, ``gain`` scales
    the wheel's increments by ``1 + size``; ``bias`` adds ``size`` m/s of travel.

    >>> t = np.array([[0, 0], [100, 100], [200, 200], [300, 300]])
    >>> inject_fault(t, "gain", "left", 0.1, 2)[:, 0].tolist()
    [0, 100, 210, 320]
    """
    t = np.asarray(ticks, dtype=np.int64)
    col = {"left": 0, "right": 1}.get(wheel)
    if col is None or kind not in ("gain", "bias"):
        raise InputError("inject_fault", "kind", f"need gain|bias and left|right, got {kind}, {wheel}")
    inc = np.diff(t[:, col]).astype(float)
    if kind == "gain":
        inc[onset - 1:] *= 1.0 + size
    else:
        if t_s is None or robot is None:
            raise InputError("inject_fault", "t_s", "a bias fault needs the scan times and the robot")
        per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
        dt = np.diff(t_s)
        inc[onset - 1:] += size * dt[onset - 1:] / per_tick
    out = t.copy()
    out[1:, col] = t[0, col] + np.round(np.cumsum(inc)).astype(np.int64)
    return out


def reference_motion(log: RobotLog, progress: Callable[[int], None] | None = None
                     ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Keyframe scan indices ``(M,)`` and scan-matched keyframe poses ``(M, 3)`` (no loops)."""
    res = run_slam(log, replace(SlamConfig(), loop_closure=False), progress=progress)
    return res.keyframes, res.kf_poses


def wheel_statistics(ticks: NDArray[np.int64], t_s: NDArray[np.float64], kf: NDArray[np.int64],
                     kf_poses: NDArray[np.float64], robot: dict[str, float], window: int
                     ) -> dict[str, NDArray[np.float64]]:
    """Windowed gain ``(W, 2)`` and bias ``(W, 2)`` (m/s) statistics, window end times ``(W,)``."""
    per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
    b = robot["wheel_base_m"]
    rel = relative(kf_poses[:-1], kf_poses[1:])
    ds, dth = rel[:, 0], rel[:, 2]
    d = np.column_stack([ds - 0.5 * b * dth, ds + 0.5 * b * dth])  # laser-seen wheel travel
    e = np.diff(ticks[kf].astype(float), axis=0) * per_tick  # encoder wheel travel
    dt = np.diff(t_s[kf])
    n = d.shape[0]
    if n < window:
        raise InputError("wheel_statistics", "window", f"{n} keyframe steps, fewer than the window {window}")
    g = np.zeros((n - window + 1, 2))
    beta = np.zeros((n - window + 1, 2))
    for i in range(n - window + 1):
        sl = slice(i, i + window)
        for w in range(2):
            dd, ee = d[sl, w], e[sl, w]
            den = float(dd @ dd)
            g[i, w] = float((ee - dd) @ dd) / den if den > 1e-9 else 0.0
            beta[i, w] = float(np.sum(ee - dd - g[i, w] * dd)) / max(float(dt[sl].sum()), 1e-9)
    return {"gain": g, "bias_mps": beta, "t_end_s": t_s[kf[window:]]}


def calibrate(stats: dict[str, NDArray[np.float64]], config: FaultConfig) -> dict[str, NDArray[np.float64]]:
    """Per-statistic mean ``(2,)`` and threshold ``(2,)`` from a clean run's statistics."""
    out: dict[str, NDArray[np.float64]] = {}
    for key in ("gain", "bias_mps"):
        s = stats[key]
        mu = s.mean(axis=0)
        dev = np.abs(s - mu).max(axis=0)
        out[key + "_mean"] = mu
        out[key + "_threshold"] = np.maximum(config.k_sigma * s.std(axis=0), config.margin * dev)
    return out


def detect(stats: dict[str, NDArray[np.float64]], cal: dict[str, NDArray[np.float64]]
           ) -> tuple[NDArray[np.bool_], list[str]]:
    """Alarm per window ``(W,)`` and the isolated wheel per window."""
    z = np.maximum(np.abs(stats["gain"] - cal["gain_mean"]) / cal["gain_threshold"],
                   np.abs(stats["bias_mps"] - cal["bias_mps_mean"]) / cal["bias_mps_threshold"])
    alarm = np.any(z >= 1.0, axis=1)
    return alarm, [isolate(zz, 1.0) for zz in z]


def gain_noise_floor(ticks: NDArray[np.int64], kf: NDArray[np.int64], kf_poses: NDArray[np.float64],
                     robot: dict[str, float], config: FaultConfig) -> dict[str, Any]:
    """The gain threshold derived from the measured noise (as the thesis derives its threshold
    from the noise model): on a clean run, the per-step mismatch of each wheel's encoder travel
    ``e`` and laser-seen travel ``d`` after the run's mean ratio has a standard deviation
    ``s`` (m per keyframe step); the least-squares gain over steps ``d_i`` then has the standard
    deviation ``s / sqrt(sum d_i^2)``. Returned: ``s`` per wheel, ``k_sigma`` times that over
    the median window (the noise-derived window threshold) and over the *whole* run (the
    smallest gain fault any window of this run could show at ``k_sigma``)."""
    per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
    b = robot["wheel_base_m"]
    rel = relative(kf_poses[:-1], kf_poses[1:])
    d = np.column_stack([rel[:, 0] - 0.5 * b * rel[:, 2], rel[:, 0] + 0.5 * b * rel[:, 2]])
    e = np.diff(ticks[kf].astype(float), axis=0) * per_tick
    g = (e * d).sum(axis=0) / np.maximum((d * d).sum(axis=0), 1e-12)
    s = (e - g * d).std(axis=0)
    w = config.window
    win = np.array([(d[i:i + w] ** 2).sum(axis=0) for i in range(d.shape[0] - w + 1)])
    return {"step_noise_std_m": s.tolist(),
            "noise_gain_threshold_window": (config.k_sigma * s / np.sqrt(np.median(win, axis=0))).tolist(),
            "min_detectable_gain_whole_run": (config.k_sigma * s / np.sqrt((d * d).sum(axis=0))).tolist()}


def run_fault_study(log: RobotLog, config: FaultConfig, *, gains: list[float], seed: int = 0,
                    calibration: RobotLog | None = None,
                    progress: Callable[[int], None] | None = None) -> dict[str, Any]:
    """Clean run false alarms and every injected fault's detection / isolation / delay.

    ``calibration``: the clean log the thresholds come from (default: ``log`` itself).
    """
    if log.ticks is None:
        raise InputError(log.path, "ticks", "fault injection needs wheel encoder ticks (BreezySLAM .dat)")
    robot = log.robot
    kf, kfp = reference_motion(log, progress)
    if calibration is None or calibration is log:
        ckf, ckfp, clog = kf, kfp, log
    else:
        ckf, ckfp = reference_motion(calibration, progress)
        clog = calibration
    assert clog.ticks is not None
    cal = calibrate(wheel_statistics(clog.ticks, clog.t_s, ckf, ckfp, clog.robot, config.window), config)
    clean = wheel_statistics(log.ticks, log.t_s, kf, kfp, robot, config.window)
    alarm, _ = detect(clean, cal)
    # the reference's own noise: a differential-drive robot cannot move sideways, so the
    # scan-matched keyframe steps' lateral component is matcher error; and the spread of the
    # encoder's forward travel about the scan-matched one (after the mean ratio)
    rel = relative(kfp[:-1], kfp[1:])
    per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
    enc_ds = np.diff(log.ticks[kf].astype(float), axis=0).mean(axis=1) * per_tick
    ratio = float(enc_ds.sum() / rel[:, 0].sum()) if abs(rel[:, 0].sum()) > 1e-9 else 1.0
    noise = gain_noise_floor(clog.ticks, ckf, ckfp, clog.robot, config)
    onset = int(config.onset_fraction * log.n_scans)
    t_on = float(log.t_s[onset])
    faults = [("gain", w, g) for g in gains for w in ("left", "right")]
    faults += [("bias", w, config.bias_mps) for w in ("left", "right")]
    rows = []
    for kind, wheel, size in faults:
        tk = inject_fault(log.ticks, kind, wheel, size, onset, log.t_s, robot)
        st = wheel_statistics(tk, log.t_s, kf, kfp, robot, config.window)
        a, iso = detect(st, cal)
        after = st["t_end_s"] > t_on
        before_alarms = int(np.sum(a & ~after))
        hits = np.nonzero(a & after)[0]
        det = bool(hits.size)
        isolated = iso[hits[0]] if det else "none"
        rows.append({"kind": kind, "wheel": wheel, "size": size, "detected": det,
                     "isolated": isolated, "isolated_correctly": isolated == wheel,
                     "delay_s": float(st["t_end_s"][hits[0]] - t_on) if det else None,
                     "false_alarms_before_onset": before_alarms})
        if progress is not None:
            progress(1)
    return {"threshold": float(cal["gain_threshold"].max()),
            "gain_threshold": cal["gain_threshold"].tolist(), "gain_mean": cal["gain_mean"].tolist(),
            "bias_threshold_mps": cal["bias_mps_threshold"].tolist(),
            "bias_mean_mps": cal["bias_mps_mean"].tolist(), "window_keyframes": config.window,
            "n_keyframes": int(kf.size), "false_alarms_clean": int(alarm.sum()),
            "windows_clean": int(alarm.size), "onset_s": t_on, "calibration_log": clog.path,
            "reference_lateral_std_m": float(np.std(rel[:, 1])), **noise,
            "reference_vs_encoder_step_std_m": float(np.std(enc_ds - ratio * rel[:, 0])),
            "injected": rows, "odometry_from_ticks_m": float(np.sum(np.hypot(*np.diff(
                ticks_to_odometry(log.ticks, robot)[:, :2], axis=0).T))), "seed": seed}
