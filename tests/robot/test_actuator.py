import numpy as np

from ftnav.robot.actuator import ActuatorConfig, Actuators, WheelFault
from ftnav.robot.diffdrive import preset
from ftnav.robot.proprio import EncoderConfig, Odometry


def _act(faults=(), **cfg):
    return Actuators(preset("qbot2"), ActuatorConfig(**cfg), list(faults), np.random.default_rng(0))


def test_saturation_and_accel_limit():
    a = _act()
    v = a.step(np.array([5.0, -5.0]), 0.0, 0.01)
    assert np.allclose(v, [0.02, -0.02])  # 2 m/s^2 * 0.01 s
    for _ in range(200):
        v = a.step(np.array([5.0, -5.0]), 0.0, 0.01)
    assert np.allclose(v, [0.7, -0.7])


def test_bias_fault_from_onset():
    a = _act([WheelFault(onset_s=60.0, bias_left_mps=0.2, bias_right_mps=0.1)])
    for _ in range(100):
        before = a.step(np.array([0.3, 0.3]), 59.0, 0.01)
    after = a.step(np.array([0.3, 0.3]), 60.0, 0.01)
    assert np.allclose(before, [0.3, 0.3])
    assert np.allclose(after, [0.5, 0.4])


def test_gain_fault():
    a = _act([WheelFault(onset_s=0.0, gain_left=0.5)])
    for _ in range(100):
        v = a.step(np.array([0.4, 0.4]), 1.0, 0.01)
    assert np.allclose(v, [0.2, 0.4])


def test_first_order_lag_reaches_63_percent_after_tau():
    a = Actuators(
        preset("qbot2").with_overrides(a_wheel_max_mps2=1e9), ActuatorConfig(tau_s=0.5), [], np.random.default_rng(0)
    )
    for _ in range(50):
        v = a.step(np.array([0.5, 0.5]), 0.0, 0.01)
    assert np.allclose(v, 0.5 * (1 - np.exp(-1.0)), atol=1e-9)


def test_odometry_quantises_and_integrates():
    r = preset("qbot2")
    odo = Odometry(r, EncoderConfig(ticks_per_rev=1000, slip_std=0.0), np.random.default_rng(0))
    odo.reset(np.zeros(3))
    for _ in range(100):
        odo.accumulate(np.array([0.1, 0.1]), 0.01)
    speeds, travel = odo.read(1.0)
    tick = 2 * np.pi * r.wheel_radius_m / 1000
    assert np.all(travel <= 0.1 + 1e-12) and np.all(travel > 0.1 - tick)
    assert np.allclose(travel / tick, np.round(travel / tick))
    assert abs(odo.pose[0] - travel[0]) < 1e-12
