"""Detection observer and threshold: exact discretisation against closed forms and fine ODE
integration, noise envelope against Monte Carlo."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from ftnav.diagnosis.observer import (
    NoiseModel,
    discrete_gains,
    eta_bar_from_noise,
    hold_noise_gain,
    nominal_rates,
    observer_step,
    residual,
    state_delta,
    threshold_closed_form,
    threshold_update,
)
from ftnav.robot.diffdrive import integrate_arc

Z3 = np.zeros(3)


@settings(max_examples=40, deadline=None)
@given(a=st.floats(0.05, 10.0), dt=st.floats(0.005, 0.5),
       eta=st.lists(st.floats(0.0, 2.0), min_size=3, max_size=3))
def test_threshold_recursion_equals_closed_form(a, dt, eta):
    eta = np.array(eta)
    v = Z3.copy()
    n = 60
    got = [v.copy()]
    for _ in range(n):
        v, _, _, _ = threshold_update(v, Z3, Z3, 0.0, eta, Z3, Z3, a, dt, 1.0)
        got.append(v.copy())
    want = threshold_closed_form(np.arange(n + 1) * dt, eta, a)
    np.testing.assert_allclose(np.array(got), want, rtol=1e-10, atol=1e-13)


def test_threshold_closed_form_with_initial_term_and_limit():
    v = threshold_closed_form([0.0, 1e6], [0.3], 2.0, v0=[0.5])
    np.testing.assert_allclose(v[:, 0], [0.5, 0.15])


def _continuous_observer(x_hat0, x_prev, x_now, phi, a, dt, hold):
    """Reference: integrate dX^/dt = -a (X^ - X(t)) + phi with an ODE solver."""
    d = state_delta(x_now, x_prev)

    def x_of_t(t):
        return x_prev + (d * t / dt if hold == "foh" else 0.0)

    def f(t, z):
        return -a * (z - x_of_t(t)) + phi

    # integrate in unwrapped coordinates relative to x_prev
    z0 = x_prev + state_delta(x_hat0, x_prev)
    sol = solve_ivp(f, (0.0, dt), z0, rtol=1e-12, atol=1e-14, method="DOP853")
    return sol.y[:, -1]


@pytest.mark.parametrize("hold", ["foh", "zoh"])
def test_observer_step_equals_fine_integration(hold):
    rng = np.random.default_rng(7)
    for _ in range(20):
        a = rng.uniform(0.1, 5.0)
        dt = rng.uniform(0.01, 0.5)
        x_prev = rng.uniform(-3, 3, 3)
        x_prev[2] = rng.uniform(-np.pi, np.pi)
        x_now = x_prev + rng.normal(0, 0.05, 3)
        x_hat = x_prev + rng.normal(0, 0.1, 3)
        phi = rng.normal(0, 0.3, 3)
        got = observer_step(x_hat, x_prev, x_now, phi, a, dt, hold)
        want = _continuous_observer(x_hat, x_prev, x_now, phi, a, dt, hold)
        np.testing.assert_allclose(got[:2], want[:2], atol=1e-10)
        assert abs(float(state_delta(got, want)[2])) < 1e-10


def test_foh_residual_is_driven_by_velocity_mismatch():
    # X~(k+1) = p X~(k) + g (dX/T - phi): exactly, for any data
    rng = np.random.default_rng(1)
    a, dt = 1.3, 0.1
    p, g = discrete_gains(a, dt)
    x_prev = np.array([0.2, -0.1, 3.1])
    x_hat = x_prev + np.array([0.01, -0.02, 0.03])
    for _ in range(50):
        x_now = x_prev + rng.normal(0, 0.03, 3)
        phi = rng.normal(0, 0.2, 3)
        r_prev = residual(x_prev, x_hat)
        x_hat = observer_step(x_hat, x_prev, x_now, phi, a, dt, "foh")
        want = p * r_prev + g * (state_delta(x_now, x_prev) / dt - phi)
        np.testing.assert_allclose(residual(x_now, x_hat), want, atol=1e-12)
        x_prev = x_now


def test_observer_tracks_exact_arc_with_zero_residual_foh():
    # noise-free constant arc crossing +-pi: with arc-averaged phi the FOH residual stays ~0
    b, dt, a = 0.235, 0.1, 1.0
    x = np.array([0.0, 0.0, 3.0])
    x_hat = x.copy()
    vl, vr = 0.1, 0.3
    for _ in range(100):
        phi = nominal_rates(x[2], vl, vr, b, dt)
        x_new = integrate_arc(x, 0.5 * (vl + vr), (vr - vl) / b, dt)
        x_hat = observer_step(x_hat, x, x_new, phi, a, dt, "foh")
        x = x_new
        assert np.max(np.abs(residual(x, x_hat))) < 1e-12


@settings(max_examples=50, deadline=None)
@given(psi=st.floats(-np.pi, np.pi), vl=st.floats(-0.7, 0.7), vr=st.floats(-0.7, 0.7),
       dt=st.floats(0.01, 0.5))
def test_nominal_rates_is_chord_of_arc(psi, vl, vr, dt):
    b = 0.3
    start = np.array([1.0, -2.0, psi])
    end = integrate_arc(start, 0.5 * (vl + vr), (vr - vl) / b, dt)
    chord = state_delta(end, start) / dt
    phi = nominal_rates(psi, vl, vr, b, dt)
    np.testing.assert_allclose(phi[:2], chord[:2], atol=1e-9)
    if abs((vr - vl) / b * dt) < np.pi:
        assert abs(phi[2] - chord[2]) < 1e-9


def test_measurement_noise_envelope_matches_monte_carlo():
    # residual driven only by white measurement noise, X^(0) = X(0) (measured)
    rng = np.random.default_rng(3)
    a, dt, sig, n_paths, n_steps = 1.0, 0.1, 0.01, 20000, 40
    for hold in ("foh", "zoh"):
        c = hold_noise_gain(a, dt, hold)
        noise = rng.normal(0, sig, (n_steps + 1, n_paths))
        x_hat = noise[0].copy()  # true state is 0, observer starts at the measurement
        p, g = discrete_gains(a, dt)
        var_u, c_prev = Z3.copy(), 0.0
        sm = np.full(3, sig)
        for k in range(n_steps):
            x_prev, x_now = noise[k], noise[k + 1]
            x_hat = p * x_hat + (1 - p) * x_prev + g * 0.0
            if hold == "foh":
                x_hat = x_hat + (1 - g / dt) * (x_now - x_prev)
            _, _, var_u, var_tot = threshold_update(Z3, Z3, var_u, c_prev, Z3, Z3, sm, a, dt, c)
            c_prev = c
            emp = np.var(x_now - x_hat)
            assert emp == pytest.approx(var_tot[0], rel=0.05), (hold, k)


def test_velocity_noise_envelope_matches_monte_carlo():
    rng = np.random.default_rng(4)
    a, dt, sig, n_paths = 0.7, 0.1, 0.02, 20000
    p, g = discrete_gains(a, dt)
    r = np.zeros(n_paths)
    var_v = Z3.copy()
    sv = np.full(3, sig)
    for _ in range(60):
        r = p * r + g * rng.normal(0, sig, n_paths)
        _, var_v, _, var_tot = threshold_update(Z3, var_v, Z3, 0.0, Z3, sv, Z3, a, dt, 1.0)
        assert np.var(r) == pytest.approx(var_tot[0], rel=0.05)


def test_eta_bar_terms():
    quiet = NoiseModel(0.0, 0.0, 0.0, 0.0, 0.5)
    np.testing.assert_allclose(eta_bar_from_noise(quiet, 0.2, 0.1, 1.0), 0.0)
    np.testing.assert_allclose(eta_bar_from_noise(quiet, 0.2, 0.1, 1.0, margin=(1, 2, 3)),
                               [1, 2, 3])
    _, g = discrete_gains(1.0, 0.1)
    zoh = eta_bar_from_noise(quiet, 0.2, 0.1, 1.0, hold="zoh")
    np.testing.assert_allclose(zoh, [(0.1 / g - 1) * 0.5] * 2 + [(0.1 / g - 1) * 5.0])
    held = eta_bar_from_noise(quiet, 0.2, 0.1, 1.0, arc_phi=False)
    np.testing.assert_allclose(held[:2], 0.25 * 0.1 / 0.8)
    lo = eta_bar_from_noise(NoiseModel(0.01), 0.2, 0.1, 1.0)
    hi = eta_bar_from_noise(NoiseModel(0.02), 0.2, 0.1, 1.0)
    assert np.all(hi > lo)
    assert np.all(eta_bar_from_noise(NoiseModel(0.01), 0.2, 0.1, 1.0, include_random=False) < lo)


def test_noise_model_rejects_negative():
    with pytest.raises(ValueError):
        NoiseModel(wheel_speed_std_mps=-1.0)
