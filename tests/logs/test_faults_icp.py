"""The full-rate ICP motion reference and the wheel-fault detector built on it (issue 18 item 7)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from ftnav.io.robotlog import BREEZY_ROBOT, LaserGeometry, RobotLog, compose, relative
from ftnav.logs.faults import (
    WheelFaultConfig,
    calibrate_noise,
    detect_windows,
    encoder_travel,
    fit_wheel_model,
    inject_fault,
    reference_steps,
    run_wheel_fault_study,
    window_sums,
)
from ftnav.logs.icp import (
    IcpConfig,
    icp_reference,
    icp_step,
    icp_step_reference,
    lateral_residual,
    line_normals,
    scan_points,
)
from ftnav.logs.synthetic import cast, room_segments

PER_TICK = 2 * math.pi * BREEZY_ROBOT["wheel_radius_m"] / BREEZY_ROBOT["ticks_per_rev"]
ANGLES = np.linspace(-math.radians(120), math.radians(120), 241)
MOUNT = (0.145, 0.0, 0.0)


def _drive(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """True poses ``(n, 3)`` of a differential-drive robot in the synthetic room (a smooth loop
    around the inner block at ~0.4 m/s, 10 Hz) and its exact wheel ticks ``(n, 2)``."""
    rng = np.random.default_rng(seed)
    dt = 0.1
    pose = np.array([2.0, 1.6, 0.0])
    out = [pose.copy()]
    wheel = [np.zeros(2)]
    b = BREEZY_ROBOT["wheel_base_m"]
    for k in range(1, n):
        # steer towards a loop around the block centre (5, 4), radius ~2.6 m
        c = np.array([5.0, 4.0])
        rvec = pose[:2] - c
        ang = math.atan2(rvec[1], rvec[0]) + 0.5 * math.pi
        err = math.atan2(math.sin(ang - pose[2]), math.cos(ang - pose[2]))
        rad_err = 2.6 - float(np.hypot(*rvec))
        v = 0.4 + 0.05 * math.sin(k / 17.0) + 0.01 * rng.standard_normal()
        w = 1.5 * err - 0.8 * rad_err
        dl, dr = (v - 0.5 * b * w) * dt, (v + 0.5 * b * w) * dt
        ds, dth = 0.5 * (dl + dr), (dr - dl) / b
        pose = compose(pose, np.array([ds * math.cos(0.5 * dth), ds * math.sin(0.5 * dth), dth]))
        out.append(pose.copy())
        wheel.append(wheel[-1] + [dl, dr])
    ticks = np.round(np.asarray(wheel) / PER_TICK).astype(np.int64)
    return np.asarray(out), ticks


def _log(poses: np.ndarray, ticks: np.ndarray, noise_m: float = 0.005, seed: int = 0,
         path: str = "synthetic.dat") -> RobotLog:
    """A BreezySLAM-like log: the 240 deg laser 0.145 m ahead, ray cast in the synthetic room."""
    rng = np.random.default_rng(seed)
    segs = room_segments()
    n = poses.shape[0]
    rng_m = np.empty((n, ANGLES.size))
    for k in range(n):
        lp = compose(poses[k], np.array(MOUNT))
        rng_m[k] = cast(lp, ANGLES, segs, 5.5)
    nr = ~np.isfinite(rng_m)
    rng_m = rng_m + noise_m * rng.standard_normal(rng_m.shape)
    rng_m[nr] = np.nan
    from ftnav.io.robotlog import ticks_to_odometry

    odom = ticks_to_odometry(ticks, BREEZY_ROBOT, start=poses[0])
    return RobotLog(path, "breezyslam", np.arange(n) * 0.1, rng_m.astype(np.float32), nr,
                    LaserGeometry(ANGLES, 0.02, 5.6, MOUNT), None, odom, np.ones(n, dtype=bool),
                    "wheel encoders", ticks, poses.copy(), "true pose", {"scan": n}, {}, dict(BREEZY_ROBOT))


@pytest.fixture(scope="module")
def runs():
    """Two clean synthetic runs (the calibration and the test run) and their ICP references."""
    out = []
    for seed in (1, 2):
        p, t = _drive(300, seed)
        lg = _log(p, t, seed=seed, path=f"synthetic{seed}.dat")
        out.append((lg, icp_reference(lg)))
    return out


# ---------------------------------------------------------------------------- ICP reference


def test_icp_recovers_a_known_motion_and_matches_the_plain_implementation() -> None:
    p, t = _drive(2, 0)
    true = np.array([[2.0, 1.6, 0.0], [2.07, 1.62, 0.05]])
    lg = _log(true, t, noise_m=0.003)
    cfg = IcpConfig()
    tgt = scan_points(lg, 0, cfg)
    tree = cKDTree(tgt)
    nrm, ok = line_normals(tgt, tree, cfg)
    nrm = np.where(ok[:, None], nrm, 0.0)
    src = scan_points(lg, 1, cfg)
    prior = np.array([0.04, 0.0, 0.0])  # 3 cm and 0.05 rad off
    x, m, _, _ = icp_step(src, tgt, nrm, tree, prior, cfg)
    want = relative(true[0], true[1])
    assert m >= cfg.min_pairs
    assert np.abs(x[:2] - want[:2]).max() < 0.005 and abs(x[2] - want[2]) < 0.003
    xr = icp_step_reference(src, tgt, nrm, prior, cfg)
    assert np.abs(xr - x).max() < 1e-6


def test_reference_has_little_sideways_motion(runs) -> None:
    """On a synthetic scan sequence the ICP reference's steps move the robot sideways (beyond
    the arc's chord) by < 5 mm (std), and its poses stay within 5 cm of the truth; the
    nonholonomic check itself sees the sideways motion of a corrupted trajectory."""
    lg, ref = runs[0]
    lat = lateral_residual(ref.poses)
    assert lat.std() < 0.005
    assert np.abs(lateral_residual(lg.ref_pose)).max() < 1e-9  # exact arcs: no sideways motion
    assert np.hypot(*(ref.poses[:, :2] - lg.ref_pose[:, :2]).T).max() < 0.05
    bad = lg.ref_pose.copy()
    bad[1::2, :2] += 0.02 * np.column_stack([-np.sin(bad[1::2, 2]), np.cos(bad[1::2, 2])])
    assert lateral_residual(bad).std() > 0.015


def test_reference_ignores_a_faulty_prior(runs) -> None:
    """The fault study computes the reference once with the clean odometry as the prior: with
    the odometry of a 10 % gain fault as the prior, the reference steps barely change."""
    lg, ref = runs[0]
    from ftnav.io.robotlog import ticks_to_odometry

    bad = ticks_to_odometry(inject_fault(lg.ticks, "gain", "left", 0.1, 100), lg.robot, start=lg.ref_pose[0])
    alt = icp_reference(lg.subset(slice(0, 200)), odom=bad[:200])
    d = reference_steps(alt.poses) - reference_steps(ref.poses[:200])
    assert np.abs(d[:, 0]).max() < 0.005


# ----------------------------------------------------------------------------- the detector


def test_encoder_travel_delay_and_window_sums() -> None:
    ticks = np.column_stack([np.arange(11) * 100, np.arange(11) * 200])
    t = np.arange(11) * 0.1
    e0 = encoder_travel(ticks, t, BREEZY_ROBOT)
    assert np.allclose(e0, [[100 * PER_TICK, 200 * PER_TICK]] * 10)
    e1 = encoder_travel(ticks, t, BREEZY_ROBOT, -0.05)
    assert np.isclose(e1[0, 0], 50 * PER_TICK) and np.allclose(e1[1:], e0[1:])
    r = np.arange(10.0)
    assert window_sums(r, 3).tolist() == [3.0, 6.0, 9.0, 12.0, 15.0, 18.0, 21.0, 24.0]


def test_wheel_model_fit_recovers_radius_and_base() -> None:
    """Reference steps = differences of noisy poses (the ICP reference's error model): the fit on
    the cumulative travel recovers the wheel model; a per-step least-squares fit is biased."""
    rng = np.random.default_rng(0)
    k = np.arange(600)
    steps = np.column_stack([0.05 + 0.01 * np.sin(k / 9.0), 0.06 * np.sin(k / 23.0)])
    truth = np.array([[1.03, 1.02], [-0.2, 0.19]])
    enc = steps @ truth
    cum = np.cumsum(steps, axis=0) + 0.02 * rng.standard_normal(steps.shape)  # 2 cm / 0.02 rad pose noise
    noisy = np.diff(np.vstack([np.zeros(2), cum]), axis=0)
    c = fit_wheel_model(enc, noisy, np.ones(k.size, dtype=bool))
    assert np.abs(c - truth).max() < 0.01
    per_step = np.linalg.lstsq(noisy, enc, rcond=None)[0]
    assert np.abs(per_step - truth).max() > 0.05


@settings(derandomize=True, max_examples=12, deadline=None)
@given(st.sampled_from(["left", "right"]), st.floats(0.3, 0.6))
def test_five_percent_gain_detected_and_isolated_clean_not(runs, wheel: str, onset_frac: float) -> None:
    """Thresholds from one clean synthetic run, applied to the other: no alarm on the clean run,
    a 5 % gain fault of either wheel detected and isolated."""
    (cal, cref), (lg, ref) = runs
    cfg = WheelFaultConfig(windows_steps=(20, 40, 80))
    noise = calibrate_noise(cal.ticks, cal.t_s, cref.poses, ~cref.degenerate[1:], cal.robot, cfg)
    use = ~ref.degenerate[1:]
    _, a0, _ = detect_windows(lg.ticks, lg.t_s, ref.poses, use, lg.robot, noise)
    assert not a0.any()
    onset = int(onset_frac * lg.n_scans)
    bad = inject_fault(lg.ticks, "gain", wheel, 0.05, onset)
    _, a, iso = detect_windows(bad, lg.t_s, ref.poses, use, lg.robot, noise)
    hits = np.nonzero(a)[0]
    assert hits.size and hits[0] + noise.window_steps > onset
    assert ("left", "right")[int(iso[hits[0]])] == wheel


def test_study_reports_noise_model_and_counts(runs) -> None:
    (cal, cref), (lg, ref) = runs
    cfg = replace(WheelFaultConfig(windows_steps=(20, 40, 80)), gains=(0.05,), onset_fractions=(0.5,))
    st_ = run_wheel_fault_study(lg, cal, replace(cfg, method="window"), refs={cal.path: cref, lg.path: ref})
    assert st_["false_alarms_clean"] == 0 and st_["windows_clean"] == lg.n_scans - 1 - st_["noise"]["window_steps"] + 1
    gains = [r for r in st_["injected"] if r["kind"] == "gain"]
    assert len(gains) == 2 and all(r["detected"] and r["isolated_correctly"] for r in gains)
    nz = st_["noise"]
    assert nz["window_steps"] in (20, 40, 80) and max(nz["min_detectable_gain"]) < 0.05
    assert abs(nz["tick_delay_s"]) <= 0.05  # the synthetic ticks are read at the scan time


def test_study_replays_every_fault_with_its_faulty_prior(runs) -> None:
    """replay="all": every injected fault's reference is recomputed from its faulty odometry (as
    a robot would run it); the 5 % gain faults are still detected and isolated there, with no
    alarm before the onset."""
    (cal, cref), (lg, ref) = runs
    cfg = replace(WheelFaultConfig(windows_steps=(20, 40, 80)), gains=(0.05,), onset_fractions=(0.5,),
                  bias_mps=0.02)
    st_ = run_wheel_fault_study(lg, cal, cfg, refs={cal.path: cref, lg.path: ref}, replay="all")
    assert all("replayed" in r for r in st_["injected"])
    gains = [r for r in st_["injected"] if r["kind"] == "gain"]
    assert all(r["replayed"]["detected"] and r["replayed"]["isolated"] == r["wheel"] for r in gains)
    assert all(r["replayed"]["alarms_before_onset"] == 0 for r in st_["injected"])


def test_gap_in_the_log_is_rejected() -> None:
    from ftnav.errors import InputError

    cfg = WheelFaultConfig(windows_steps=(50,))
    with pytest.raises(InputError, match="windows_steps"):
        calibrate_noise(np.zeros((10, 2), dtype=np.int64), np.arange(10) * 0.1, np.zeros((10, 3)),
                        np.ones(9, dtype=bool), BREEZY_ROBOT, cfg)


def test_directional_statistic_cancels_common_noise() -> None:
    """Window residuals with a strong common (both-wheel) noise: the single-wheel statistic of a
    one-wheel fault stands out of its clean spread far more than the plain residual does."""
    from ftnav.logs.faults import directional

    rng = np.random.default_rng(0)
    common = 0.1 * rng.standard_normal(2000)
    clean = np.column_stack([common + 0.01 * rng.standard_normal(2000), common + 0.01 * rng.standard_normal(2000)])
    inv = np.linalg.inv(np.cov(clean.T, bias=True))
    fault = np.array([[0.1, 0.0]])  # 0.1 m on the left wheel
    t_clean = directional(clean, inv)
    t_fault = directional(fault, inv)
    assert abs(t_fault[0, 0]) / t_clean[:, 0].std() > 5.0  # ~7 sigma
    assert abs(fault[0, 0]) / clean[:, 0].std() < 1.5  # the plain residual: ~1 sigma


def test_study_with_the_directional_test(runs) -> None:
    (cal, cref), (lg, ref) = runs
    cfg = replace(WheelFaultConfig(windows_steps=(20, 40, 80)), gains=(0.05,), onset_fractions=(0.5,),
                  directional=True, method="window")
    st_ = run_wheel_fault_study(lg, cal, cfg, refs={cal.path: cref, lg.path: ref})
    assert st_["false_alarms_clean"] == 0
    assert st_["noise"]["directional_threshold"] is not None
    assert all(r["detected"] for r in st_["injected"] if r["kind"] == "gain")


def test_cli_faults_writes_metrics_and_figure(tmp_path) -> None:
    """``ftnav logs faults LOG.dat --out DIR`` on a BreezySLAM-format file of a synthetic run."""
    import json

    from ftnav.cli import main

    poses, ticks = _drive(160, 3)
    ang = np.linspace(-math.radians(120), math.radians(120), 682)
    segs = room_segments()
    lines = []
    for k in range(poses.shape[0]):
        r = cast(compose(poses[k], np.array(MOUNT)), ang, segs, 5.5)
        mm = np.where(np.isfinite(r), np.round(r * 1000), 0).astype(int)
        lines.append(" ".join(map(str, [int(k * 100_000), 0, int(ticks[k, 0]), int(ticks[k, 1])] + [0] * 20
                                  + mm.tolist() + [0])))
    src = tmp_path / "run.dat"
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "f"
    assert main(["logs", "faults", str(src), "--out", str(out), "--no-progress", "--gains", "0.1"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["false_alarms_clean"] == 0 and m["windows_clean"] > 0
    g = [r for r in m["injected"] if r["kind"] == "gain"]
    assert len(g) == 2 * len(WheelFaultConfig().onset_fractions) and all(r["detected"] for r in g)
    assert (out / "faults.png").stat().st_size > 1000


def test_constant_velocity_prior_uses_no_odometry(runs) -> None:
    """With the constant-velocity prior the reference reads only the start pose of the
    odometry: garbage odometry after it gives the same poses, and they still follow the truth."""
    lg, _ = runs[0]
    sub = lg.subset(slice(0, 60))
    a = icp_reference(sub, prior="constant_velocity")
    junk = np.random.default_rng(0).normal(size=(60, 3))
    junk[0] = sub.odom_pose[0]  # the start pose is the only thing taken from it
    b = icp_reference(sub, odom=junk, prior="constant_velocity")
    assert np.array_equal(a.poses, b.poses)
    assert np.hypot(*(a.poses[:, :2] - sub.ref_pose[:, :2]).T).max() < 0.05
    from ftnav.errors import InputError

    with pytest.raises(InputError, match="prior"):
        icp_reference(sub, prior="gps")


# ------------------------------------------------------------- the heading test (round 5)


def test_heading_scan_matches_a_plain_loop() -> None:
    """:func:`heading_scan` (cumulative sums) against the definition written as loops."""
    from ftnav.logs.faults import heading_scan

    rng = np.random.default_rng(4)
    hf = rng.normal(size=(60, 2))
    wins, v = np.array([5, 9, 20]), np.array([1.0, 2.0, 3.5])
    z, k0 = heading_scan(hf, wins, v)
    for i, k in enumerate(range(5, 61)):
        best, start = 0.0, k - 5
        for n, vv in zip(wins, v, strict=True):
            if k >= n and abs(hf[k - n:k, 1].sum()) / vv > best:
                best, start = abs(hf[k - n:k, 1].sum()) / vv, k - n
        assert math.isclose(z[i], best, rel_tol=1e-9, abs_tol=1e-12) and k0[i] == start


def test_heading_isolation_names_the_wheel_from_the_forward_residual() -> None:
    """A one-wheel fault since scan 10 (heading residual -k d_l for the left wheel, +k d_r for
    the right; forward residual k d / 2), under a common forward noise: the wheel named from
    the sign of forward x heading, confirmed once the other wheel's predicted forward residual
    is rejected at the forward threshold (and the named one's is not)."""
    from ftnav.logs.faults import NoiseModel, heading_forward, heading_isolate

    rng = np.random.default_rng(1)
    s, d, k = 200, 0.06, 0.1
    noise = NoiseModel(0.0, np.eye(2), {}, 20, np.ones(2), 0.1, heading_windows=np.array([20, 50]),
                       heading_threshold_m=np.array([0.05, 0.05]), forward_threshold_m=np.array([0.2, 0.3]))
    for wheel in (0, 1):
        for sign in (1.0, -1.0):
            r = np.zeros((s, 2))
            r[:, :] += 0.003 * rng.standard_normal((s, 1))  # common (forward) noise
            r[10:, wheel] += sign * k * d
            hf = heading_forward(r)
            got, k_iso = heading_isolate(hf, 20, 10, noise)
            assert got == wheel
            # the other's prediction is k d n = 0.006 n off: >= V_f(n) = 0.2 + 0.1 (n - 20) / 30 at n ~ 50
            assert k_iso is not None and 10 + 35 <= k_iso <= 10 + 90
    # a heading change with no forward evidence (both predictions as far) is never confirmed
    hf = np.column_stack([np.zeros(s), np.full(s, 0.01)])
    assert heading_isolate(hf, 20, 0, noise)[1] is None


@settings(derandomize=True, max_examples=8, deadline=None)
@given(st.sampled_from(["left", "right"]), st.floats(0.3, 0.5))
def test_heading_test_detects_and_isolates_five_percent_clean_not(runs, wheel: str, onset_frac: float) -> None:
    """The default detector (heading test, thresholds from the other clean synthetic run): no
    alarm on the clean run; a 5 % gain fault on either wheel detected after its onset, with
    the faulty wheel named and confirmed before the log ends."""
    from ftnav.logs.faults import _heading_outcome, heading_detect

    (cal, cref), (lg, ref) = runs
    cfg = WheelFaultConfig(windows_steps=(20, 40, 80))
    noise = calibrate_noise(cal.ticks, cal.t_s, cref.poses, ~cref.degenerate[1:], cal.robot, cfg)
    use = ~ref.degenerate[1:]
    z0, _, _ = heading_detect(lg.ticks, lg.t_s, ref.poses, use, lg.robot, noise)
    assert z0.max() < 1.0
    onset = int(onset_frac * lg.n_scans)
    bad = inject_fault(lg.ticks, "gain", wheel, 0.05, onset)
    res, _ = _heading_outcome(bad, lg.t_s, ref.poses, use, lg.robot, noise, float(lg.t_s[onset]), 0.0)
    assert res["detected"] and res["alarms_before_onset"] == 0 and res["delay_s"] >= 0
    assert res["isolated"] == wheel and res["isolation_confirmed"]
    assert res["change_estimate_s"] <= lg.t_s[onset] + 1e-9 + res["delay_s"]


def test_default_study_is_the_heading_test(runs) -> None:
    (cal, cref), (lg, ref) = runs
    cfg = replace(WheelFaultConfig(windows_steps=(20, 40, 80)), gains=(0.05,), onset_fractions=(0.5,))
    st_ = run_wheel_fault_study(lg, cal, cfg, refs={cal.path: cref, lg.path: ref})
    assert st_["method"] == "heading" and st_["false_alarms_clean"] == 0
    assert st_["windows_clean"] == lg.n_scans - 1 - 20 + 1  # every window end from the shortest window on
    gains = [r for r in st_["injected"] if r["kind"] == "gain"]
    assert all(r["detected"] and r["isolated_correctly"] for r in gains)
    nz = st_["noise"]
    assert nz["heading_windows_steps"] == [20, 40, 80] and max(nz["heading_min_detectable_gain"]) < 0.05
    from ftnav.errors import InputError

    with pytest.raises(InputError, match="method"):
        WheelFaultConfig(method="cusum")
