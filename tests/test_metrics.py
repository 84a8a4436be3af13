import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ftnav.metrics import bending_energy, curvature, path_length, security_metrics


def test_straight_line_has_zero_bending_energy_and_exact_length():
    xy = np.column_stack([np.linspace(0, 3, 31), np.linspace(0, 4, 31)])
    assert bending_energy(xy) < 1e-20
    assert math.isclose(path_length(xy), 5.0)


def test_vertical_line_works():  # the y = f(x) form of eq. 31 fails here
    xy = np.column_stack([np.zeros(10), np.arange(10.0)])
    assert bending_energy(xy) == 0.0


@given(st.floats(0.2, 20.0))
def test_circle_curvature_is_one_over_r(r):
    t = np.linspace(0, 1.5 * np.pi, 400)
    k = curvature(np.column_stack([r * np.cos(t), r * np.sin(t)]), min_step_m=0.0)
    assert np.allclose(k[1:-1], 1.0 / r, rtol=2e-3)
    k_cw = curvature(np.column_stack([r * np.cos(-t), r * np.sin(-t)]), min_step_m=0.0)
    assert np.allclose(k_cw[1:-1], -1.0 / r, rtol=2e-3)


def test_security_metrics_clip_and_nan():
    d = np.array([[0.1, 2.0, np.nan], [0.3, 0.4, 0.5]])
    sm1, sm2 = security_metrics(d, 0.5)
    assert math.isclose(sm1, ((0.1 + 0.5 + 0.5) / 3 + (0.3 + 0.4 + 0.5) / 3) / 2)
    assert math.isclose(sm2, 0.2)


def test_curvature_ignores_jitter_while_standing_still():
    rng = np.random.default_rng(0)
    still = rng.normal(0, 1e-4, (50, 2))  # turning in place with encoder noise
    line = np.column_stack([np.linspace(0.01, 1, 50), np.zeros(50)])
    path = np.vstack([still, line])
    assert bending_energy(path) < 0.05  # only the junction's tiny kink remains
    assert float(np.sum(curvature(path, min_step_m=0.0) ** 2)) > 1e4  # unmerged jitter explodes


def test_curvature_independent_of_sample_spacing():
    t = np.sort(np.random.default_rng(1).uniform(0, np.pi, 300))
    k = curvature(np.column_stack([3 * np.cos(t), 3 * np.sin(t)]), min_step_m=0.0)
    assert np.allclose(k[1:-1], 1 / 3, rtol=5e-3)


def test_compute_metrics_has_exactly_the_documented_keys():
    from ftnav.metrics import METRIC_KEYS, compute_metrics
    from ftnav.scenario import scenario_from_dict
    from ftnav.sim.loop import run

    d = {"start": {"x_m": 0, "y_m": 0}, "goal": {"x_m": 0.5, "y_m": 0}, "navigator": {"name": "goto"},
         "time_limit_s": 20}
    m = compute_metrics(run(scenario_from_dict(d), seed=0))
    assert tuple(m) == METRIC_KEYS
