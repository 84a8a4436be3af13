import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ftnav.geometry import wrap_to_pi
from ftnav.robot.diffdrive import (
    integrate_arc,
    preset,
    turning_radius,
    twist_to_wheels,
    wheels_to_twist,
)

speeds = st.floats(-1.0, 1.0, allow_nan=False)


@given(speeds, speeds, st.floats(0.1, 1.0))
def test_forward_inverse_roundtrip(vl, vr, b):
    v, w = wheels_to_twist(vl, vr, b)
    vl2, vr2 = twist_to_wheels(v, w, b)
    assert math.isclose(vl, vl2, abs_tol=1e-12) and math.isclose(vr, vr2, abs_tol=1e-12)


@given(speeds, speeds, st.floats(0.1, 1.0))
def test_turning_radius_is_v_over_w(vl, vr, b):
    r = turning_radius(vl, vr, b)
    v, w = wheels_to_twist(vl, vr, b)
    if vr == vl:
        assert math.isinf(r)
    else:
        assert math.isclose(r, v / w, rel_tol=1e-9, abs_tol=1e-12)


@settings(max_examples=200)
@given(st.floats(-2, 2), st.floats(-3, 3), st.floats(0.01, 3.0), st.floats(-math.pi, math.pi))
@example(v=2.0, w=1e-06, dt=2.0, th0=1.75)  # found by exploration: the old straight-line expectation was 4e-6 m off
@example(v=2.0, w=-1e-9, dt=3.0, th0=-3.0)
@example(v=-2.0, w=3.0, dt=3.0, th0=math.pi)
def test_arc_matches_closed_form_circle(v, w, dt, th0):
    p = integrate_arc([1.0, -2.0, th0], v, w, dt)
    dth = w * dt
    if abs(dth) > 1e-3:
        # centre of the circle, then the point at the new heading
        r = v / w
        cx, cy = 1.0 - r * math.sin(th0), -2.0 + r * math.cos(th0)
        th1 = th0 + dth
        expect = [cx + r * math.sin(th1), cy - r * math.cos(th1)]
    else:
        # the chord of the same arc: length v dt sinc(dth / 2), direction th0 + dth / 2
        # (exact for every w, and free of the cancellation of r = v / w when w -> 0)
        chord = v * dt * float(np.sinc(dth / 2.0 / math.pi))
        expect = [1.0 + chord * math.cos(th0 + dth / 2.0), -2.0 + chord * math.sin(th0 + dth / 2.0)]
    assert np.allclose(p[:2], expect, atol=1e-9)
    assert math.isclose(float(wrap_to_pi(p[2] - th0 - w * dt)), 0.0, abs_tol=1e-9)


def test_arc_is_exact_not_euler():
    # one big step equals many small steps (exact integration composes)
    one = integrate_arc([0, 0, 0], 0.5, 1.3, 2.0)
    many = np.array([0.0, 0.0, 0.0])
    for _ in range(1000):
        many = integrate_arc(many, 0.5, 1.3, 0.002)
    assert np.allclose(one, many, atol=1e-9)


def test_batch_shape_matches_single():
    poses = np.array([[0, 0, 0], [1, 1, 1.0]])
    out = integrate_arc(poses, np.array([0.1, 0.2]), np.array([0.0, 0.5]), 1.0)
    assert out.shape == (2, 3)
    assert np.allclose(out[1], integrate_arc(poses[1], 0.2, 0.5, 1.0))


def test_presets():
    q = preset("qbot2")
    assert (q.wheel_base_m, q.wheel_radius_m, q.v_wheel_max_mps, q.diameter_m) == (0.235, 0.035, 0.7, 0.35)
    assert preset("paper").diameter_m == 0.35
    # the Jackal's polygon (0.458 x 0.416 m); radius_m is its circumscribed radius
    assert math.isclose(preset("jackal").radius_m, math.hypot(0.229, 0.2078), abs_tol=1e-12)


@given(st.floats(-2, 2), st.floats(-3, 3), st.floats(0.001, 3.0), st.floats(-math.pi, math.pi))
def test_scalar_arc_step_equals_vectorised(v, w, dt, th0):
    from ftnav.robot.diffdrive import arc_step

    a = np.array(arc_step(0.3, -0.2, th0, v, w, dt))
    b = integrate_arc([0.3, -0.2, th0], v, w, dt)
    assert np.allclose(a[:2], b[:2], atol=1e-12)
    assert abs(float(wrap_to_pi(a[2] - b[2]))) < 1e-12
