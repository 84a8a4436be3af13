"""FaultDiagnoser in closed loop with a minimal test plant (exact arcs from
``integrate_arc``, seeded wheel-speed and measurement noise): no false alarms, detection,
estimation, isolation, accommodation, hostile inputs. This harness is not the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.diagnosis import (
    DetectionConfig,
    DiagnoserConfig,
    EstimationConfig,
    FaultDiagnoser,
    NoiseModel,
    NullDiagnoser,
    check_diagnoser,
)
from ftnav.errors import InputError
from ftnav.robot.diffdrive import integrate_arc, twist_to_wheels, wheels_to_twist

B = 0.235  # QBot 2 wheel base (m)
T = 0.1  # control period (s)
NOISE = NoiseModel(wheel_speed_std_mps=0.01, position_std_m=0.002, heading_std_rad=0.002,
                   v_wheel_max_mps=0.7)


def _cfg(mode="per_wheel", accommodate=True, noise=NOISE, **det):
    return DiagnoserConfig(detection=DetectionConfig(noise=noise, **det),
                           estimation=EstimationConfig(mode=mode), accommodate=accommodate)


def run_plant(diag, seed, bias=(0.0, 0.0), t_fault=60.0, t_end=60.0, noisy=True,
              w_amp=0.4, v=0.25):
    """Drive a wandering robot (v, w = w_amp sin(0.3 t)); bias added to both wheels' actual
    speeds from ``t_fault`` on. Returns per-step arrays of the telemetry and the sent/actual
    wheel speeds."""
    rng = np.random.default_rng(seed)
    sw, sp, sh = (0.01, 0.002, 0.002) if noisy else (0.0, 0.0, 0.0)
    pose = np.zeros(3)

    def meas(p):
        m = p + rng.normal(0.0, [sp, sp, sh])
        m[2] = (m[2] + np.pi) % (2 * np.pi) - np.pi
        return m

    diag.reset(0.0, meas(pose), B, T)
    log = {"alarm": [], "nominal": [], "sent": [], "actual": [], "theta": [], "t": []}
    for k in range(int(round(t_end / T)) + 1):
        t = k * T
        u_nom = np.array(twist_to_wheels(v, w_amp * np.sin(0.3 * t), B))
        u = diag.step(t, meas(pose), u_nom)
        bb = np.asarray(bias, dtype=float) if t >= t_fault - 1e-9 else np.zeros(2)
        act = u + bb + rng.normal(0.0, sw, 2)
        pose = integrate_arc(pose, *wheels_to_twist(act[0], act[1], B), T)
        log["t"].append(t)
        log["alarm"].append(diag.telemetry.get("alarm", False))
        log["nominal"].append(u_nom)
        log["sent"].append(u)
        log["actual"].append(u + bb)
        log["theta"].append(diag.telemetry.get("theta_hat", np.zeros(2)))
    return {k: np.array(v) for k, v in log.items()}


@pytest.mark.parametrize("method,hold", [("envelope", "foh"), ("bound", "foh"),
                                         ("envelope", "zoh")])
def test_no_false_alarm_fault_free(method, hold):
    n_seeds = 25 if (method, hold) == ("envelope", "foh") else 6
    for seed in range(n_seeds):
        d = FaultDiagnoser(_cfg(threshold_method=method, hold=hold))
        run_plant(d, seed)
        assert not d.telemetry["alarm"], (seed, d.telemetry["detection_time_s"])
        assert np.all(np.abs(d.telemetry["residual"]) <= d.telemetry["threshold"])


def test_thesis_fault_detected_within_one_second():
    # 0.2 m/s on both wheels at t = 60 s (thesis ch. 5)
    for seed in range(5):
        for mode in ("symmetric", "per_wheel"):
            d = FaultDiagnoser(_cfg(mode))
            run_plant(d, seed, bias=(0.2, 0.2), t_end=62.0)
            delay = d.telemetry["detection_time_s"] - 60.0
            assert 0.0 <= delay <= 1.0, (seed, mode, delay)


@pytest.mark.parametrize("bias", [(0.05, 0.0), (0.0, 0.05), (0.05, 0.05), (-0.05, 0.0),
                                  (0.0, -0.05), (-0.05, -0.05), (0.05, -0.05)])
def test_small_biases_detected_within_three_seconds(bias):
    for seed in range(3):
        d = FaultDiagnoser(_cfg())
        run_plant(d, seed, bias=bias, t_fault=20.0, t_end=23.0)
        delay = d.telemetry["detection_time_s"] - 20.0
        assert 0.0 <= delay <= 3.0, (seed, delay)


def _settle_time(t, theta, truth, t0, frac=0.05):
    err = np.max(np.abs(theta - truth), axis=1)
    outside = np.nonzero(err > frac * np.max(np.abs(truth)))[0]
    if not outside.size:
        return 0.0
    return t[outside[-1] + 1] - t0 if outside[-1] + 1 < t.size else np.inf


@pytest.mark.parametrize("mode,bias", [("symmetric", (0.2, 0.2)), ("per_wheel", (0.2, 0.2)),
                                       ("per_wheel", (0.0, 0.1)), ("per_wheel", (0.1, -0.05))])
def test_estimate_converges_noise_free(mode, bias):
    d = FaultDiagnoser(_cfg(mode))
    log = run_plant(d, 0, bias=bias, t_fault=10.0, t_end=40.0, noisy=False)
    theta_true = np.array(bias)
    np.testing.assert_allclose(log["theta"][-1], theta_true, atol=2e-3)
    settle = _settle_time(log["t"], log["theta"], theta_true, 10.0)
    assert settle < 13.0  # thesis: about 10 s


@pytest.mark.parametrize("bias,which", [((0.1, 0.0), "left"), ((0.0, -0.08), "right"),
                                        ((0.2, 0.2), "both")])
def test_faulty_wheel_is_isolated(bias, which):
    d = FaultDiagnoser(_cfg())
    run_plant(d, 2, bias=bias, t_fault=10.0, t_end=35.0)
    assert d.telemetry["isolated"] == which


def test_fault_free_isolation_and_estimate_stay_idle():
    d = FaultDiagnoser(_cfg())
    run_plant(d, 4, t_end=30.0)
    assert d.telemetry["isolated"] == "unknown" and not d.telemetry["estimating"]
    np.testing.assert_array_equal(d.telemetry["theta_hat"], [0.0, 0.0])


@pytest.mark.parametrize("mode,bias", [("symmetric", (0.2, 0.2)), ("per_wheel", (0.05, 0.15))])
def test_accommodation_restores_nominal_wheel_speeds(mode, bias):
    d = FaultDiagnoser(_cfg(mode))
    log = run_plant(d, 5, bias=bias, t_fault=10.0, t_end=40.0)
    late = log["t"] > 30.0
    # actual (sent + true bias) ~= nominal
    err = log["actual"][late] - log["nominal"][late]
    assert np.max(np.abs(err)) < 0.01
    assert d.telemetry["accommodating"]


def test_without_accommodation_commands_pass_through():
    d = FaultDiagnoser(_cfg(accommodate=False))
    log = run_plant(d, 5, bias=(0.2, 0.2), t_fault=10.0, t_end=30.0)
    np.testing.assert_array_equal(log["sent"], log["nominal"])
    assert d.telemetry["alarm"] and abs(d.telemetry["theta_hat"][0] - 0.2) < 0.02


def test_heading_wraps_across_pi_without_alarm():
    # spinning robot: heading crosses +-pi many times
    d = FaultDiagnoser(_cfg())
    d.reset(0.0, np.array([0.0, 0.0, 3.1]), B, T)
    pose = np.array([0.0, 0.0, 3.1])
    for k in range(400):
        u = d.step(k * T, pose.copy(), np.array(twist_to_wheels(0.1, 1.5, B)))
        pose = integrate_arc(pose, *wheels_to_twist(u[0], u[1], B), T)
    assert not d.telemetry["alarm"]


def test_hostile_inputs_hold_and_never_raise():
    d = FaultDiagnoser(_cfg())
    pose = np.zeros(3)
    d.reset(0.0, pose.copy(), B, T)
    u_nom = np.array([0.2, 0.25])
    reasons = set()
    prev = pose.copy()
    for k in range(300):
        t = k * T
        m = pose.copy()
        if k % 37 == 5:
            m[0] = np.nan
        if k % 41 == 7:
            m = m[:2]
        if k % 29 == 3 and k > 0:  # stalled localisation: repeat the previous measurement
            m = prev.copy()
        if k == 150:
            m[:2] += 3.0  # re-localisation jump
            pose[:2] += 3.0
        tt = np.nan if k == 200 else t
        u = d.step(tt, m, u_nom if k != 100 else np.array([np.inf, 0.0]))
        assert u.shape == (2,) and np.all(np.isfinite(u))
        reasons.add(d.telemetry["hold_reason"])
        prev = m if m.shape == (3,) and np.all(np.isfinite(m)) else pose.copy()
        pose = integrate_arc(pose, *wheels_to_twist(u[0], u[1], B), T)
    assert not d.telemetry["alarm"], d.telemetry
    assert {"bad_state", "stalled", "jump", "bad_time", "bad_command"} <= reasons
    assert d.telemetry["n_held"] > 0


def test_blocked_wheel_is_not_hidden_by_stall_handling():
    # a fully blocked robot gives identical measurements: held a few times, then detected
    d = FaultDiagnoser(_cfg())
    d.reset(0.0, np.zeros(3), B, T)
    for k in range(40):
        d.step(k * T, np.zeros(3), np.array([0.2, 0.2]))
    assert d.telemetry["alarm"]


def test_contract_and_reset_validation():
    rng = np.random.default_rng(0)
    states = np.cumsum(rng.normal(0, 0.01, (30, 3)), axis=0)
    cmds = np.full((30, 2), 0.1)
    check_diagnoser(FaultDiagnoser(_cfg()), B, T, states, cmds)
    check_diagnoser(NullDiagnoser(), B, T, states, cmds)
    with pytest.raises(InputError, match="wheel_base_m"):
        FaultDiagnoser().reset(0.0, np.zeros(3), -1.0, T)
    d = FaultDiagnoser()
    d.reset(0.0, np.full(3, np.nan), B, T)  # bad start state: starts at first good sample
    assert d.telemetry["hold_reason"] == "bad_state"
    d.step(0.1, np.zeros(3), np.zeros(2))
    assert d.telemetry["hold_reason"] == ""
