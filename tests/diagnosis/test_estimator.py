"""Adaptive estimator: exact step against an ODE solver, regressor against the arc kinematics,
noise-free convergence of the pure functions on a simple plant, projection, isolation and
accommodation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ftnav.diagnosis.estimator import (
    accommodate,
    adaptation_gain,
    estimator_step,
    isolate,
    project,
    regressor,
    wheel_bias,
)
from ftnav.diagnosis.observer import nominal_rates, state_delta
from ftnav.robot.diffdrive import integrate_arc, wheels_to_twist

B_WHEEL = 0.235


@pytest.mark.parametrize("mode", ["symmetric", "per_wheel", "gain"])
def test_estimator_step_equals_fine_integration(mode):
    rng = np.random.default_rng(11)
    for _ in range(10):
        B = regressor(mode, rng.uniform(-np.pi, np.pi), rng.uniform(-0.5, 0.5, 2), B_WHEEL, 0.1,
                      rng.uniform(-1, 1))
        G = adaptation_gain(B, 0.3, 1e-3)
        P = B.shape[1]
        eps0, th0, d = rng.normal(0, 0.1, 3), rng.normal(0, 0.1, P), rng.normal(0, 0.3, 3)
        lam, dt = rng.uniform(0.2, 3.0), rng.uniform(0.02, 0.5)

        def f(t, z, B=B, G=G, P=P, d=d, lam=lam):
            e, th = z[:3], z[3:]
            return np.concatenate([-lam * e + d - B @ th, G @ B.T @ e])

        sol = solve_ivp(f, (0, dt), np.concatenate([eps0, th0]), rtol=1e-12, atol=1e-14,
                        method="DOP853")
        e, th = estimator_step(eps0, th0, d, B, G, lam, dt)
        np.testing.assert_allclose(np.concatenate([e, th]), sol.y[:, -1], atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(psi=st.floats(-np.pi, np.pi), vl=st.floats(-0.5, 0.5), vr=st.floats(-0.5, 0.5),
       tl=st.floats(-0.3, 0.3), tr=st.floats(-0.3, 0.3))
def test_per_wheel_regressor_is_exact_for_arcs(psi, vl, vr, tl, tr):
    # with w_model = actual turn rate, phi + B theta equals the biased arc's chord / T
    dt = 0.1
    start = np.array([0.0, 0.0, psi])
    v_a, w_a = wheels_to_twist(vl + tl, vr + tr, B_WHEEL)
    chord = state_delta(integrate_arc(start, v_a, w_a, dt), start) / dt
    phi = nominal_rates(psi, vl, vr, B_WHEEL, dt, w_arc_radps=w_a)
    B = regressor("per_wheel", psi, [vl, vr], B_WHEEL, dt, w_model_radps=w_a)
    model = phi + B @ np.array([tl, tr])
    np.testing.assert_allclose(model[:2], chord[:2], atol=1e-9)
    if abs(w_a * dt) < np.pi:
        assert abs(model[2] - chord[2]) < 1e-9


def _run_pure(mode, theta_true, t_end=40.0, dt=0.1, lam=1.0, gamma=0.25):
    """Noise-free plant driven by commands with turns; estimator from the pure functions."""
    x = np.array([0.0, 0.0, 0.5])
    eps = np.zeros(3)
    P = 1 if mode == "symmetric" else 2
    th = np.zeros(P)
    hist = []
    for k in range(int(t_end / dt)):
        t = k * dt
        u = np.array([0.2 - 0.05 * np.sin(0.3 * t), 0.2 + 0.05 * np.sin(0.3 * t)])
        if mode == "gain":
            act = u * (1.0 + np.asarray(theta_true))
        else:
            act = u + np.asarray(theta_true)
        x_new = integrate_arc(x, *wheels_to_twist(act[0], act[1], B_WHEEL), dt)
        w_c = (u[1] - u[0]) / B_WHEEL
        if mode == "per_wheel":
            w_model = w_c + (th[1] - th[0]) / B_WHEEL
        elif mode == "gain":
            w_model = w_c + (th[1] * u[1] - th[0] * u[0]) / B_WHEEL
        else:
            w_model = w_c
        phi = nominal_rates(x[2], u[0], u[1], B_WHEEL, dt, w_arc_radps=w_model)
        B = regressor(mode, x[2], u, B_WHEEL, dt, w_model)
        G = adaptation_gain(B, gamma, 1e-6 if mode != "gain" else 1e-3)
        eps, th = estimator_step(eps, th, state_delta(x_new, x) / dt - phi, B, G, lam, dt)
        th = project(th, 0.5)
        x = x_new
        hist.append(th.copy())
    return np.array(hist)


@pytest.mark.parametrize("mode,theta", [("symmetric", [0.2]), ("per_wheel", [0.0, 0.1]),
                                        ("per_wheel", [0.15, -0.05]), ("gain", [-0.3, 0.0])])
def test_pure_estimator_converges_noise_free(mode, theta):
    hist = _run_pure(mode, theta)
    tol = 1e-3 if mode != "gain" else 1e-2
    np.testing.assert_allclose(hist[-1], theta, atol=tol)


def test_symmetric_settles_in_about_ten_seconds():
    # lambda = 1, gamma = lambda^2/4: critically damped, 5 % band reached after ~9.5 s
    hist = _run_pure("symmetric", [0.2], t_end=30.0)
    err = np.abs(hist[:, 0] - 0.2)
    outside = np.nonzero(err > 0.01)[0]
    settle = (outside[-1] + 1) * 0.1
    assert 7.0 < settle < 12.0


def test_projection_bounds_estimate():
    hist = _run_pure("symmetric", [0.45], t_end=20.0, gamma=4.0)
    assert np.all(np.abs(hist) <= 0.5 + 1e-12)


def test_adaptation_gain_normalises_per_wheel_regressor():
    B = regressor("per_wheel", 0.3, [0.2, 0.2], B_WHEEL, 0.1)
    G = adaptation_gain(B, 0.25, 0.0)
    # B G B^T is gamma times the projector on range(B)
    M = B @ G @ B.T
    np.testing.assert_allclose(M @ M, 0.25 * M, atol=1e-10)


def test_accommodation_restores_nominal_wheel_speeds():
    u = np.array([0.12, 0.31])
    for mode, theta, plant in [("symmetric", [0.2], lambda s: s + 0.2),
                               ("per_wheel", [-0.05, 0.1], lambda s: s + [-0.05, 0.1]),
                               ("gain", [-0.4, 0.0], lambda s: s * [0.6, 1.0])]:
        sent = accommodate(mode, u, theta)
        np.testing.assert_allclose(plant(sent), u, atol=1e-12)


def test_wheel_bias_and_isolate():
    assert wheel_bias("per_wheel", [0.1, -0.2]).tolist() == [0.1, -0.2]
    assert wheel_bias("gain", [0.1, -0.2]).tolist() == [0.0, 0.0]
    assert isolate([-0.05, 0.0], 0.025) == "left"
    assert isolate([0.0, -0.03], 0.025) == "right"
    assert isolate([0.01, 0.01], 0.025) == "none"
