"""Wheel-encoder faults injected into real encoder ticks, detected and isolated against
scan-matched motion.

The detector the CLI and the benchmark use is :func:`run_wheel_fault_study` (full-rate ICP
reference, :mod:`ftnav.logs.icp`): by default (``WheelFaultConfig.method="heading"``, round 5)
detection on the *heading* residual over several windows and isolation afterwards from the
forward residual (section "round 5: heading test" below); ``method="window"`` is round 4's
per-wheel window test. What follows is the first (keyframe-referenced) study, kept for its
tests:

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
           "detect", "gain_noise_floor", "run_fault_study", "WheelFaultConfig", "NoiseModel", "encoder_travel",
           "reference_steps", "fit_wheel_model", "window_sums", "calibrate_noise", "detect_windows", "directional",
           "run_wheel_fault_study", "save_fault_figure", "heading_forward", "heading_scan", "heading_isolate",
           "heading_detect"]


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


# ------------------------------------------------------------------ full-rate ICP reference
#
# Round 4 (issue 18 item 7). The keyframe reference above is the laser's noise, not the
# encoders': its 0.4 m steps move the robot sideways by 0.07-0.10 m. The reference below is
# :func:`ftnav.logs.icp.icp_reference` (every scan, point-to-line ICP against a local submap),
# whose consecutive poses move sideways by ~0.01 m; the encoder ticks are read at the scan time
# shifted by a delay estimated on the clean calibration run (the ticks of a row are ~0.15 s
# newer than its scan in both BreezySLAM runs: read at the row's stamp - 0.15 s they match).
#
# Residual, per wheel ``w`` and scan step ``i``: ``r_i = e_i - C_w . (ds_i, dth_i)``, ``e_i`` the
# encoder travel, ``(ds_i, dth_i)`` the reference step, ``C_w`` fitted on the calibration run's
# *cumulative* travel (wheel radius and effective wheel base: a per-step fit is biased by the
# reference's per-step noise). Statistic: the residual summed over a window of ``n`` steps,
# ``R_n = sum r_i`` (m). A gain fault ``k`` adds ``k * (wheel travel in the window)``, a bias
# ``beta`` adds ``beta * (window duration)``.
#
# Threshold from the measured noise (as the thesis' ``V(t) = int e^{-a (t - tau)} eta_bar``
# bounds the residual by a bound on the modelling uncertainty): on the clean calibration run,
# ``R_n`` over every window has a standard deviation ``s_n`` and a largest magnitude ``m_n``;
# the threshold is ``V_n = max(k_sigma s_n, margin m_n)``. The window is chosen from the same
# noise: the ``n`` of the candidates that minimises ``V_n / D_n`` (``D_n`` the median wheel
# travel of a window of ``n`` steps on the calibration run): the smallest detectable gain,
# ``g_min = V_n / D_n``. The detection delay is at most the window's duration.


@dataclass(frozen=True, slots=True)
class WheelFaultConfig:
    """Settings of the ICP-referenced wheel fault detector.

    ``windows_steps``: candidate window lengths (scan steps) the noise picks from;
    ``delays_s``: candidate tick-to-scan delays; ``onset_fractions``: fault onsets (fraction of
    the run); ``gains``: gain fault sizes; ``bias_mps``: bias fault size (m/s, both signs);
    ``min_independent_windows``: a window is a candidate only if the calibration run holds at
    least this many disjoint ones (its covariance is estimated from them); ``method``:
    ``"heading"`` (default, round 5: detection on the heading residual over every candidate
    window, isolation afterwards from the forward residual since the change point, see
    :func:`heading_detect`) or ``"window"`` (the per-wheel window test of round 4);
    ``directional`` (``method="window"`` only): also
    alarm on the single-wheel statistic of :func:`directional` (the window then minimises its
    detectable gain; off by default: see ``docs/real_logs.md`` for what it does on the real
    runs)."""

    k_sigma: float = 5.0
    margin: float = 1.25
    windows_steps: tuple[int, ...] = (20, 30, 50, 80, 120, 160, 200)
    delays_s: tuple[float, ...] = tuple(round(-0.3 + 0.025 * i, 3) for i in range(17))
    onset_fractions: tuple[float, ...] = (0.3, 0.5, 0.7)
    gains: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2)
    bias_mps: float = 0.02
    min_independent_windows: float = 3.0
    directional: bool = False
    method: str = "heading"

    def __post_init__(self) -> None:
        if self.method not in ("heading", "window"):
            raise InputError("WheelFaultConfig", "method", f"must be heading or window, got {self.method!r}")
        if not self.windows_steps or min(self.windows_steps) < 2:
            raise InputError("WheelFaultConfig", "windows_steps", f"need window lengths >= 2, got {self.windows_steps}")


def encoder_travel(ticks: NDArray[np.int64], t_s: NDArray[np.float64], robot: dict[str, float],
                   delay_s: float = 0.0) -> NDArray[np.float64]:
    """Wheel travel ``(N-1, 2)`` (m) of each scan step from the cumulative ``ticks`` ``(N, 2)``
    read at ``t_s + delay_s`` (linear interpolation of the ticks in their own time stamps).

    >>> t = np.array([[0, 0], [100, 200], [200, 400]]); ts = np.array([0.0, 0.1, 0.2])
    >>> rb = {"wheel_radius_m": 1 / (2 * np.pi), "ticks_per_rev": 100.0}
    >>> (encoder_travel(t, ts, rb, -0.05) * 100).round(6).tolist()
    [[50.0, 100.0], [100.0, 200.0]]
    """
    per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
    tk = np.asarray(ticks, dtype=float)
    tt = np.asarray(t_s, dtype=float)
    if delay_s != 0.0:
        order = np.argsort(tt, kind="stable")
        tk = np.column_stack([np.interp(tt + delay_s, tt[order], tk[order, w]) for w in range(2)])
    return np.asarray(np.diff(tk, axis=0) * per_tick, dtype=np.float64)


def reference_steps(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """Forward travel and turn ``(N-1, 2)`` (m, rad) of each step of reference poses ``(N, 3)``."""
    rel = relative(poses[:-1], poses[1:])
    return np.column_stack([rel[:, 0], rel[:, 2]])


def fit_wheel_model(enc: NDArray[np.float64], steps: NDArray[np.float64], use: NDArray[np.bool_]
                    ) -> NDArray[np.float64]:
    """``C`` ``(2, 2)``: wheel travel ``enc`` ``(S, 2)`` ~ ``steps`` ``(S, 2)`` @ ``C``, fitted on
    the cumulative sums over the steps ``use`` ``(S,)`` (not biased by per-step noise)."""
    x = np.cumsum(np.where(use[:, None], steps, 0.0), axis=0)
    y = np.cumsum(np.where(use[:, None], enc, 0.0), axis=0)
    return np.asarray(np.linalg.lstsq(x, y, rcond=None)[0], dtype=np.float64)


def window_sums(r: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """Sums ``(S-n+1, ...)`` of ``r`` ``(S, ...)`` over every window of ``n`` consecutive steps."""
    c = np.concatenate([np.zeros((1,) + r.shape[1:]), np.cumsum(r, axis=0)])
    return np.asarray(c[n:] - c[:-n], dtype=np.float64)


@dataclass(frozen=True, slots=True)
class NoiseModel:
    """What the clean calibration run measured: tick delay (s), wheel model ``C`` ``(2, 2)``,
    per window length ``n``: residual std ``s_n`` ``(2,)``, largest ``m_n`` ``(2,)``, threshold
    ``V_n`` ``(2,)`` (m), median window wheel travel ``D_n`` ``(2,)`` (m); the chosen window."""

    delay_s: float
    model: NDArray[np.float64]
    per_window: dict[int, dict[str, list[float]]]
    window_steps: int
    threshold_m: NDArray[np.float64]
    scan_period_s: float
    inv_cov: NDArray[np.float64] | None = None  # (2, 2) inverse covariance of (R_left, R_right)
    directional_threshold: NDArray[np.float64] | None = None  # (2,) on t_w (dimensionless)
    heading_windows: NDArray[np.int64] | None = None  # (K,) candidate windows of the heading test
    heading_threshold_m: NDArray[np.float64] | None = None  # (K,) V_d(n) on the heading residual
    forward_threshold_m: NDArray[np.float64] | None = None  # (K,) V_c(n) on the forward residual

    def summary(self) -> dict[str, Any]:
        hd = {} if self.heading_windows is None or self.heading_threshold_m is None \
            or self.forward_threshold_m is None else {
                "heading_windows_steps": self.heading_windows.tolist(),
                "heading_threshold_m": self.heading_threshold_m.tolist(),
                "forward_threshold_m": self.forward_threshold_m.tolist(),
                "heading_min_detectable_gain": [self.per_window[int(n)]["heading_min_detectable_gain"]
                                                for n in self.heading_windows]}
        return {**hd, "tick_delay_s": self.delay_s, "wheel_model": self.model.tolist(),
                "window_steps": self.window_steps,
                "window_s": self.window_steps * self.scan_period_s,
                "threshold_m": self.threshold_m.tolist(),
                "min_detectable_gain": self.per_window[self.window_steps]["min_detectable_gain"],
                "min_detectable_gain_directional":
                    self.per_window[self.window_steps].get("min_detectable_gain_directional"),
                "directional_threshold": None if self.directional_threshold is None
                else self.directional_threshold.tolist(),
                "per_window": {str(k): v for k, v in self.per_window.items()}}


def _residual(enc: NDArray[np.float64], steps: NDArray[np.float64], use: NDArray[np.bool_],
              model: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(use[:, None], enc - steps @ model, 0.0)


def calibrate_noise(ticks: NDArray[np.int64], t_s: NDArray[np.float64], ref_poses: NDArray[np.float64],
                    use: NDArray[np.bool_], robot: dict[str, float], config: WheelFaultConfig) -> NoiseModel:
    """The noise model of a clean run (see the section comment): the tick delay minimising the
    residual over the longest candidate window, the wheel model, and per window the threshold;
    the window with the smallest detectable gain."""
    steps = reference_steps(ref_poses)
    n_max = max(w for w in config.windows_steps if w < steps.shape[0]) if any(
        w < steps.shape[0] for w in config.windows_steps) else None
    if n_max is None:
        raise InputError("calibrate_noise", "windows_steps", f"{steps.shape[0]} steps, shorter than every window")
    best = (math.inf, 0.0)
    for dl in config.delays_s:
        enc = encoder_travel(ticks, t_s, robot, dl)
        c = fit_wheel_model(enc, steps, use)
        s = float(window_sums(_residual(enc, steps, use, c), min(30, n_max)).std(axis=0).sum())
        best = min(best, (s, dl))
    delay = best[1]
    enc = encoder_travel(ticks, t_s, robot, delay)
    model = fit_wheel_model(enc, steps, use)
    r = _residual(enc, steps, use, model)
    travel = np.abs(np.where(use[:, None], enc, 0.0))
    per: dict[int, dict[str, list[float]]] = {}
    for n in config.windows_steps:
        if n >= steps.shape[0]:
            continue
        w = window_sums(r, n)
        sd, mx = w.std(axis=0), np.abs(w).max(axis=0)
        v = np.maximum(config.k_sigma * sd, config.margin * mx)
        dn = np.median(window_sums(travel, n), axis=0)
        inv = np.linalg.inv(np.cov(w.T, bias=True) + 1e-12 * np.eye(2))
        t = directional(w, inv)
        tv = np.maximum(config.k_sigma * t.std(axis=0), config.margin * np.abs(t).max(axis=0))
        gd = tv / (np.maximum(dn, 1e-9) * np.sqrt(np.diag(inv)))
        hf = window_sums(heading_forward(r), n)  # (W, 2): forward, heading residual
        vhf = np.maximum(config.k_sigma * hf.std(axis=0), config.margin * np.abs(hf).max(axis=0))
        per[n] = {"forward_std_m": float(hf[:, 0].std()), "forward_max_m": float(np.abs(hf[:, 0]).max()),
                  "forward_threshold_m": float(vhf[0]), "heading_std_m": float(hf[:, 1].std()),
                  "heading_max_m": float(np.abs(hf[:, 1]).max()), "heading_threshold_m": float(vhf[1]),
                  # a gain k on one wheel adds k * (its travel) to the heading residual
                  "heading_min_detectable_gain": float(vhf[1] / max(float(dn.min()), 1e-9)),
                  "residual_std_m": sd.tolist(), "residual_max_m": mx.tolist(), "threshold_m": v.tolist(),
                  "median_travel_m": dn.tolist(), "min_detectable_gain": (v / np.maximum(dn, 1e-9)).tolist(),
                  "residual_correlation": float(np.corrcoef(w.T)[0, 1]), "inv_cov": inv.tolist(),
                  "directional_threshold": tv.tolist(), "min_detectable_gain_directional": gd.tolist(),
                  "independent_windows": steps.shape[0] / n}
    ok = [n for n in per if steps.shape[0] >= config.min_independent_windows * n] or [min(per)]
    key = "min_detectable_gain_directional" if config.directional else "min_detectable_gain"
    chosen = min(ok, key=lambda n: max(per[n][key]))
    period = float(np.median(np.diff(t_s)))
    pc = per[chosen]
    hw = np.asarray(sorted(ok), dtype=np.int64)
    heading = {"heading_windows": hw,
               "heading_threshold_m": np.asarray([per[int(n)]["heading_threshold_m"] for n in hw]),
               "forward_threshold_m": np.asarray([per[int(n)]["forward_threshold_m"] for n in hw])}
    if not config.directional:
        return NoiseModel(delay, model, per, chosen, np.asarray(pc["threshold_m"]), period, **heading)
    return NoiseModel(delay, model, per, chosen, np.asarray(pc["threshold_m"]), period,
                      np.asarray(pc["inv_cov"]), np.asarray(pc["directional_threshold"]), **heading)


# ------------------------------------------------------------------ round 5: heading test
#
# What the clean runs measured (``docs/real_logs.md``): the two wheels' window residuals are
# correlated 0.94-0.97, i.e. almost all of the noise is *forward* (both wheels alike: the ICP's
# travel along corridors, the tick time stamps' jitter), while the *heading* residual (right
# minus left wheel, ``b`` times the encoder's turn minus the laser's) is 3-4 times smaller over
# 200 steps (0.04 m against 0.10-0.17 m std) and is what a fault on one wheel changes most: a
# gain ``k`` on the left wheel adds ``-k d_l`` to it, on the right ``+k d_r``. So:
#
# * detection: the heading residual summed over each candidate window ``n`` (every window end,
#   every ``n`` with at least ``min_independent_windows`` disjoint windows in the calibration
#   run), against its own threshold ``V_d(n) = max(k_sigma s_d(n), margin m_d(n))`` from the
#   clean calibration run; alarm when any window is over (a scan over change times: the window
#   that alarms says when the change began, ``k0``);
# * isolation, after the alarm: a left fault predicts a forward residual of ``-R_d / 2`` since
#   ``k0``, a right fault ``+R_d / 2`` (``R_d`` the heading residual since ``k0``: a positive or
#   negative gain on either wheel). The wheel named is the one whose prediction is nearer the
#   observed forward residual ``R_f`` (the sign of ``R_f R_d``); it is *confirmed* once the other
#   wheel's prediction is rejected, ``|R_f - pred_other| >= V_f(n)``, while the named one is
#   not, ``|R_f - pred_named| < V_f(n)`` (``V_f`` from the clean forward residual as ``V_d``; a
#   wrong confirmation needs forward noise beyond it), ``n`` the steps since ``k0`` (``V_f``
#   interpolated between candidate windows, held beyond the longest); until then the current
#   answer is reported as unconfirmed.


def heading_forward(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Forward (mean of the wheels) and heading (right minus left) residuals ``(S, 2)`` of the
    per-wheel residuals ``r`` ``(S, 2)`` (m).

    >>> heading_forward(np.array([[0.1, 0.3]])).round(6).tolist()
    [[0.2, 0.2]]
    """
    return np.column_stack([0.5 * (r[:, 0] + r[:, 1]), r[:, 1] - r[:, 0]])


def heading_scan(hf: NDArray[np.float64], windows: NDArray[np.int64], threshold_m: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The heading test over every window end: for ``k = n_min .. S`` (scan index of the
    window's end), ``max_n |sum of hf[k-n:k, 1]| / V_d(n)`` ``(S - n_min + 1,)`` over the
    candidate ``windows`` ``(K,)`` that fit (thresholds ``threshold_m`` ``(K,)``), and the start
    ``k - n`` of the window attaining it ``(S - n_min + 1,)``.

    >>> z, k0 = heading_scan(np.column_stack([np.zeros(6), [0, 0, 0, 1.0, 1.0, 1.0]]),
    ...                      np.array([2, 4]), np.array([1.0, 4.0]))
    >>> z.tolist(), k0.tolist()
    ([0.0, 0.0, 1.0, 2.0, 2.0], [0, 1, 2, 3, 4])
    """
    c = np.concatenate([[0.0], np.cumsum(hf[:, 1])])
    s = hf.shape[0]
    n0 = int(windows.min())
    ks = np.arange(n0, s + 1)
    z = np.zeros(ks.size)
    k0 = ks - n0
    for n, v in zip(windows, threshold_m, strict=True):
        ok = ks >= n
        zz = np.zeros(ks.size)
        zz[ok] = np.abs(c[ks[ok]] - c[ks[ok] - n]) / v
        better = zz > z
        z = np.where(better, zz, z)
        k0 = np.where(better, ks - n, k0)
    return z, k0


def heading_isolate(hf: NDArray[np.float64], k_alarm: int, k0: int, noise: NoiseModel
                    ) -> tuple[int, int | None]:
    """The wheel (0 left, 1 right) a heading alarm at scan ``k_alarm`` (change from scan ``k0``)
    names from the forward and heading residuals ``hf`` ``(S, 2)``, and the first scan at which
    the name is confirmed (the other wheel's predicted forward residual rejected at
    ``V_f(k - k0)``, the named one's not; see the section comment), or ``None`` if never by the
    log's end (the name is then the nearer prediction at the last scan, unconfirmed)."""
    assert noise.heading_windows is not None and noise.forward_threshold_m is not None
    c = np.vstack([np.zeros((1, 2)), np.cumsum(hf, axis=0)])
    ks = np.arange(k_alarm, hf.shape[0] + 1)
    rf, rd = c[ks, 0] - c[k0, 0], c[ks, 1] - c[k0, 1]
    vf = np.interp(ks - k0, noise.heading_windows, noise.forward_threshold_m)
    right = rf * rd > 0  # the observed forward residual is nearer the right wheel's prediction
    near = np.abs(rf - np.where(right, 0.5, -0.5) * rd)  # distance to the named wheel's prediction
    far = np.abs(rf - np.where(right, -0.5, 0.5) * rd)  # ... and to the other's
    conf = np.nonzero((far >= vf) & (near < vf))[0]
    j = int(conf[0]) if conf.size else ks.size - 1
    return int(right[j]), (int(ks[j]) if conf.size else None)


def heading_detect(ticks: NDArray[np.int64], t_s: NDArray[np.float64], ref_poses: NDArray[np.float64],
                   use: NDArray[np.bool_], robot: dict[str, float], noise: NoiseModel
                   ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """The heading test of a run: normalised statistic per window end ``(W,)`` (alarm when
    >= 1), the change start of each ``(W,)`` (see :func:`heading_scan`) and the forward /
    heading residuals ``(S, 2)``; window ``j`` ends at scan ``j + n_min``."""
    assert noise.heading_windows is not None and noise.heading_threshold_m is not None
    steps = reference_steps(ref_poses)
    enc = encoder_travel(ticks, t_s, robot, noise.delay_s)
    hf = heading_forward(_residual(enc, steps, use, noise.model))
    z, k0 = heading_scan(hf, noise.heading_windows, noise.heading_threshold_m)
    return z, k0, hf


def _heading_outcome(ticks: NDArray[np.int64], t_s: NDArray[np.float64], poses: NDArray[np.float64],
                     use: NDArray[np.bool_], robot: dict[str, float], noise: NoiseModel, t_on: float,
                     t0: float) -> tuple[dict[str, Any], NDArray[np.float64]]:
    """Detection / isolation of one faulty run by the heading test (``t_on`` the onset, s)."""
    assert noise.heading_windows is not None
    z, k0, hf = heading_detect(ticks, t_s, poses, use, robot, noise)
    t_end = t_s[int(noise.heading_windows.min()):]
    after = t_end >= t_on  # the step into the onset scan is the first faulty one (inject_fault)
    hits = np.nonzero((z >= 1.0) & after)[0]
    out: dict[str, Any] = {"detected": bool(hits.size), "isolated": "none", "isolation_confirmed": False,
                           "delay_s": None, "isolation_delay_s": None, "isolated_at_alarm": "none",
                           "change_estimate_s": None, "alarms_before_onset": int(np.sum((z >= 1.0) & ~after)),
                           "peak_statistic": float(z[after].max()) if after.any() else 0.0}
    if hits.size:
        j = int(hits[0])
        k_alarm = j + int(noise.heading_windows.min())
        wheel, k_iso = heading_isolate(hf, k_alarm, int(k0[j]), noise)
        c = np.vstack([np.zeros((1, 2)), np.cumsum(hf, axis=0)])
        r = c[k_alarm] - c[int(k0[j])]
        out.update(detected=True, isolated=("left", "right")[wheel], isolation_confirmed=k_iso is not None,
                   delay_s=float(t_end[j] - t_on),
                   isolation_delay_s=None if k_iso is None else float(t_s[k_iso] - t_on),
                   isolated_at_alarm=("left", "right")[int(r[0] * r[1] > 0)],
                   change_estimate_s=float(t_s[int(k0[j])] - t0))
    return out, z


def directional(r: NDArray[np.float64], inv_cov: NDArray[np.float64]) -> NDArray[np.float64]:
    """Single-wheel fault statistics ``(W, 2)`` of window residuals ``r`` ``(W, 2)``: for the
    fault direction ``a_w`` (one wheel), ``t_w = a_w' S^-1 r / sqrt(a_w' S^-1 a_w)`` with ``S`` the
    clean residual covariance (``inv_cov`` its inverse): the generalised likelihood ratio
    statistic of a fault on wheel ``w`` in Gaussian noise. The two wheels' window residuals are
    strongly correlated on the real runs (a common forward error of the reference), which this
    statistic cancels; a fault on one wheel is not common.

    >>> directional(np.array([[1.0, 1.0], [1.0, 0.0]]), np.eye(2)).tolist()
    [[1.0, 1.0], [1.0, 0.0]]
    """
    q = r @ inv_cov.T
    return np.asarray(q / np.sqrt(np.diag(inv_cov)), dtype=np.float64)


def detect_windows(ticks: NDArray[np.int64], t_s: NDArray[np.float64], ref_poses: NDArray[np.float64],
                   use: NDArray[np.bool_], robot: dict[str, float], noise: NoiseModel
                   ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
    """Normalised window statistics ``(W, 2)``: per wheel the larger of ``|R_n| / V_n`` (the plain
    test) and ``|t_w| / T_n`` (the single-wheel directional test, :func:`directional`), alarm per
    window ``(W,)`` (either test over its threshold) and the isolated wheel per window ``(W,)``
    (0 left, 1 right: the larger directional statistic, else the larger plain one); window
    ``j`` ends at scan ``j + n``."""
    steps = reference_steps(ref_poses)
    enc = encoder_travel(ticks, t_s, robot, noise.delay_s)
    w = window_sums(_residual(enc, steps, use, noise.model), noise.window_steps)
    z = np.abs(w) / noise.threshold_m
    if noise.inv_cov is None or noise.directional_threshold is None:
        return z, np.any(z >= 1.0, axis=1), np.argmax(z, axis=1)
    zd = np.abs(directional(w, noise.inv_cov)) / noise.directional_threshold
    iso = np.where(np.any(zd >= 1.0, axis=1), np.argmax(zd, axis=1), np.argmax(z, axis=1))
    zz = np.maximum(z, zd)
    return zz, np.any(zz >= 1.0, axis=1), iso


def run_wheel_fault_study(log: RobotLog, calibration: RobotLog | None = None,
                          config: WheelFaultConfig | None = None, *,
                          icp_config: Any = None,
                          progress: Callable[[int], None] | None = None,
                          refs: dict[str, Any] | None = None,
                          replay: tuple[tuple[str, float, float], ...] | str = ()) -> dict[str, Any]:
    """Thresholds from the clean ``calibration`` run (default ``log`` itself), applied to the
    clean ``log`` (false alarms per window) and to copies of it with every fault of
    ``config`` injected into its real ticks (each wheel, each onset): detection, isolation,
    delay. ``refs`` caches the ICP references by log path.

    The reference is computed once, with the clean odometry as the ICP prior (the prior only
    starts the local search; degenerate steps, where the prior is kept, are left out of the
    statistics). ``replay``: faults ``(kind, size, onset_fraction)`` (both wheels) whose
    reference is *recomputed* with the faulty odometry as the prior, as a robot would run it;
    their rows get ``replayed`` (detected, isolated, delay with that reference); ``"all"``
    replays every fault (one ICP pass over the log per fault).

    With ``config.method == "heading"`` (default) a row also has ``isolation_confirmed``,
    ``isolation_delay_s`` (onset to confirmation), ``isolated_at_alarm`` (the sign's answer at
    the alarm), ``change_estimate_s`` and ``alarms_before_onset``; the clean run's false alarms
    count window ends (every scan from the shortest window on) where the heading test is over.
    The clean statistic ``_z_clean`` is ``(W, 1)`` (heading) or ``(W, 2)`` (per wheel)."""
    from ftnav.logs.icp import IcpConfig, icp_reference, lateral_residual

    cfg = config or WheelFaultConfig()
    icfg = icp_config or IcpConfig()
    cal = log if calibration is None else calibration
    for lg in (log, cal):
        if lg.ticks is None:
            raise InputError(lg.path, "ticks", "fault injection needs wheel encoder ticks (BreezySLAM .dat)")
    cache = {} if refs is None else refs
    for lg in (log, cal):
        if lg.path not in cache:
            cache[lg.path] = icp_reference(lg, icfg, progress=progress)
    ref, cref = cache[log.path], cache[cal.path]
    assert log.ticks is not None and cal.ticks is not None
    cuse, use = ~cref.degenerate[1:], ~ref.degenerate[1:]
    noise = calibrate_noise(cal.ticks, cal.t_s, cref.poses, cuse, cal.robot, cfg)
    heading = cfg.method == "heading"
    t0 = float(log.t_s[0])
    if heading:
        assert noise.heading_windows is not None
        n = int(noise.heading_windows.min())
        zh, _, _ = heading_detect(log.ticks, log.t_s, ref.poses, use, log.robot, noise)
        z0, a0 = zh[:, None], zh >= 1.0
    else:
        z0, a0, _ = detect_windows(log.ticks, log.t_s, ref.poses, use, log.robot, noise)
        n = noise.window_steps
    t_end = log.t_s[n:]
    faults: list[tuple[str, str, float]] = [("gain", w, g) for g in cfg.gains for w in ("left", "right")]
    faults += [("bias", w, s * cfg.bias_mps) for s in (1.0, -1.0) for w in ("left", "right")]
    rows = []
    for frac in cfg.onset_fractions:
        onset = int(frac * log.n_scans)
        t_on = float(log.t_s[onset])
        for kind, wheel, size in faults:
            tk = inject_fault(log.ticks, kind, wheel, size, onset, log.t_s, log.robot)
            row: dict[str, Any] = {"kind": kind, "wheel": wheel, "size": size, "onset_s": t_on - t0}
            if heading:
                res, _ = _heading_outcome(tk, log.t_s, ref.poses, use, log.robot, noise, t_on, t0)
                row.update(res)
            else:
                z, a, iso = detect_windows(tk, log.t_s, ref.poses, use, log.robot, noise)
                after = t_end > t_on
                hits = np.nonzero(a & after)[0]
                det = bool(hits.size)
                row.update(detected=det, isolated=("left", "right")[int(iso[hits[0]])] if det else "none",
                           delay_s=float(t_end[hits[0]] - t_on) if det else None,
                           peak_statistic=float(z[after].max()) if after.any() else 0.0)
            row["isolated_correctly"] = row["isolated"] == wheel
            if replay == "all" or (kind, size, frac) in replay:
                from ftnav.io.robotlog import ticks_to_odometry

                od = ticks_to_odometry(tk, log.robot, start=None if log.odom_pose is None else log.odom_pose[0])
                rr = icp_reference(log, icfg, odom=od)
                after = t_end > t_on
                if heading:
                    rep, _ = _heading_outcome(tk, log.t_s, rr.poses, ~rr.degenerate[1:], log.robot, noise, t_on, t0)
                else:
                    z2, a2, iso2 = detect_windows(tk, log.t_s, rr.poses, ~rr.degenerate[1:], log.robot, noise)
                    h2 = np.nonzero(a2 & after)[0]
                    rep = {"detected": bool(h2.size),
                           "isolated": ("left", "right")[int(iso2[h2[0]])] if h2.size else "none",
                           "delay_s": float(t_end[h2[0]] - t_on) if h2.size else None,
                           "alarms_before_onset": int(np.sum(a2 & ~after))}
                dstep = reference_steps(rr.poses) - reference_steps(ref.poses)
                rep["reference_step_difference_max_m"] = float(np.abs(dstep[:, 0]).max())
                rep["reference_step_difference_std_m"] = float(dstep[:, 0].std())
                row["replayed"] = rep
            rows.append(row)
    lat = lateral_residual(ref.poses)
    clat = lateral_residual(cref.poses)
    return {"reference": "icp (full-rate point-to-line, scan-to-submap)", "calibration_log": cal.path,
            "method": cfg.method, "noise": noise.summary(), "false_alarms_clean": int(a0.sum()),
            "windows_clean": int(a0.size), "peak_statistic_clean": float(z0.max()) if z0.size else 0.0,
            "reference_lateral_std_m": float(lat.std()), "calibration_reference_lateral_std_m": float(clat.std()),
            "reference_degenerate_steps": int((~use).sum()), "injected": rows,
            "_z_clean": z0, "_t_end": t_end}


def save_fault_figure(path: Any, t_s: NDArray[np.float64], z_clean: NDArray[np.float64],
                      injected: list[dict[str, Any]], title: str = "") -> None:
    """The clean run's normalised statistics ``z_clean`` ``(W, 2)`` (per wheel) or ``(W, 1)``
    (the heading test) at window end times
    ``t_s`` ``(W,)`` against the threshold 1, and the detection delay of every injected fault."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(9, 7))
    if z_clean.shape[1] == 1:  # the heading test (method="heading")
        ax[0].plot(t_s, z_clean[:, 0], label="heading test (max over windows)")
    else:
        ax[0].plot(t_s, z_clean[:, 0], label="left")
        ax[0].plot(t_s, z_clean[:, 1], label="right")
    ax[0].axhline(1.0, color="k", ls="--", lw=0.8, label="threshold")
    ax[0].set_xlabel("window end (s)")
    ax[0].set_ylabel("|residual| / threshold (clean)")
    ax[0].legend(fontsize=8)
    ax[0].set_title(title)
    for kind, mk in (("gain", "o"), ("bias", "s")):
        rows = [r for r in injected if r["kind"] == kind]
        x = [abs(r["size"]) * (100 if kind == "gain" else 1000) for r in rows]
        y = [r["delay_s"] if r["detected"] else np.nan for r in rows]
        ax[1].plot(x, y, mk, label=f"{kind} ({'%' if kind == 'gain' else 'mm/s'})")
        miss = [xx for xx, yy in zip(x, y, strict=True) if not np.isfinite(yy)]
        ax[1].plot(miss, [0.0] * len(miss), "x", color="r")
    ax[1].set_xlabel("fault size (red x: missed)")
    ax[1].set_ylabel("detection delay (s)")
    ax[1].legend(fontsize=8)
    # fixed margins and fast PNG compression: tight_layout and the default zlib level were
    # half of this function's CPU time (0.35 -> 0.18 s), and this figure is on the
    # command's real-time budget (issue 18: >= 50x)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.95, bottom=0.07, hspace=0.3)
    fig.savefig(path, dpi=90, pil_kwargs={"compress_level": 1})
    plt.close(fig)
