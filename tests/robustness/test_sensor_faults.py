"""Sensor-fault detection (ftnav.diagnosis.sensor_faults), fault injection (scenario ``faults:``
of a sensor kind), the loop's safe stop for every navigator, and the per-step invariant."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ftnav.control.base import Command, Observation
from ftnav.diagnosis.sensor_faults import (
    SensorFaultConfig,
    SensorFaultMonitor,
    scan_summary,
    scan_summary_reference,
)
from ftnav.errors import ScenarioError
from ftnav.scenario import load_scenario, scenario_from_dict
from ftnav.sensors.types import DepthRow, LaserScan
from ftnav.sim.loop import run

N = 60
ANG = np.linspace(-1.5, 1.5, N)


def _scan(r):
    r = np.asarray(r, float)
    return LaserScan(r, ANG, r >= 4.0, 0.02, 4.0)


def _obs(t, ranges, wheels=(0.0, 0.0), heading=0.0, depth=None):
    d = None if depth is None else DepthRow(np.asarray(depth, float), np.linspace(-0.5, 0.5, len(depth)), 0.5, 6.0)
    return Observation(t, np.zeros(3), np.zeros(3), np.asarray(wheels, float), heading, _scan(ranges), d)


BASE = np.linspace(1.0, 3.0, N)


def _noisy(rng):
    """A scan of a robot at rest: the same walls, 5 mm range noise."""
    return BASE + rng.normal(0.0, 0.005, N)


ranges = hnp.arrays(np.float64, st.integers(0, 40),
                    elements=st.one_of(st.floats(-1, 5), st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 0.02])))


@settings(derandomize=True, max_examples=200, deadline=None)
@given(ranges, st.booleans(), st.integers(0, 3))
def test_scan_summary_kernel_matches_reference(r, same, flip):
    prev = r.copy()
    if not same and r.size:
        prev[flip % r.size] = prev[flip % r.size] + 1.0 if np.isfinite(prev[flip % r.size]) else 1.0
    no_ret = (np.arange(r.size) % 4) == 0
    assert scan_summary(r, prev, 0.02, no_ret) == scan_summary_reference(r, prev, 0.02, no_ret)
    assert scan_summary(r, np.zeros(r.size + 1), 0.02, no_ret)[1] is False


def test_identical_scans_of_a_robot_at_rest_are_not_a_fault():
    m = SensorFaultMonitor(0.23, 0.1)
    r = np.full(N, 2.0)
    for k in range(50):  # a noise-free laser, robot standing still: the scan legitimately repeats
        assert m.update(_obs(0.1 * k, r)) is None


def test_heading_noise_of_a_robot_at_rest_is_not_a_turn():
    # a noise-free laser repeats its scan while the heading sensor's white noise (5 mrad) jitters:
    # the absolute steps would add up to frozen_turn_rad within a second, the net turn never does
    m = SensorFaultMonitor(0.23, 0.1)
    r = np.full(N, 2.0)
    head = np.random.default_rng(3).normal(0.0, 0.005, 300)
    assert np.sum(np.abs(np.diff(head[:12]))) > SensorFaultConfig().frozen_turn_rad
    for k in range(300):  # 30 s at rest
        assert m.update(_obs(0.1 * k, r, heading=float(head[k]))) is None


def test_identical_scans_while_turning_in_place_are_a_frozen_laser():
    m = SensorFaultMonitor(0.23, 0.1)
    r = np.full(N, 2.0)
    found = [m.update(_obs(0.1 * k, r, heading=0.02 * k)) for k in range(6)]  # 0.2 rad/s, wheels read 0
    assert found[2] is None and found[-1] is not None and found[-1].cause == "frozen_laser"
    k = next(i for i, f in enumerate(found) if f is not None)
    assert f"turned {0.02 * k:.2f} rad" in found[k].detail  # the net turn over the identical scans


def test_identical_scans_while_driving_are_a_frozen_laser():
    m = SensorFaultMonitor(0.23, 0.1)
    r = np.full(N, 2.0)
    found = [m.update(_obs(0.1 * k, r, wheels=(0.2, 0.2))) for k in range(6)]
    assert found[1] is None and found[-1] is not None and found[-1].cause == "frozen_laser"


def test_identical_open_space_scans_are_not_judged():
    m = SensorFaultMonitor(0.23, 0.1)
    r = np.full(N, 4.0)  # every beam without return: nothing to compare
    assert all(m.update(_obs(0.1 * k, r, wheels=(0.2, 0.2))) is None for k in range(20))


def test_stamps_not_advancing():
    m = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
    rng = np.random.default_rng(0)
    out = [m.update(_obs(0.1 * k, _noisy(rng)), laser_stamp_s=1.0 if k > 2 else 0.1 * k)
           for k in range(8)]
    assert out[3] is None and out[-1].cause == "stale_laser_stamp"


def test_invalid_fraction_needs_two_periods_and_zero_depth_is_valid():
    m = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
    rng = np.random.default_rng(1)
    bad = np.where(np.arange(N) % 3 == 0, BASE, np.nan)  # 2/3 invalid
    assert m.update(_obs(0.0, bad)) is None
    assert m.update(_obs(0.1, _noisy(rng))) is None  # one bad scan alone is no alarm
    for k in range(10):  # a Kinect seeing nothing in range reads 0: valid
        assert m.update(_obs(0.2 + 0.1 * k, _noisy(rng), depth=np.zeros(32))) is None
    m2 = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
    m2.update(_obs(0.0, _noisy(rng), depth=np.full(32, np.nan)))
    assert m2.update(_obs(0.1, _noisy(rng), depth=np.full(32, np.nan))).cause == "invalid_depth_row"
    m3 = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
    m3.update(_obs(0.0, bad))
    assert m3.update(_obs(0.1, bad)).cause == "invalid_laser"


def test_encoder_disagreeing_with_the_heading_sensor():
    m = SensorFaultMonitor(0.23, 0.1, heading_noise_std_rad=0.005, laser_noise_std_m=0.005)
    rng = np.random.default_rng(2)
    # the robot turns at 0.5 rad/s (heading says so) but the encoders report straight driving
    out = [m.update(_obs(0.1 * k, _noisy(rng), wheels=(0.2, 0.2), heading=0.05 * k)) for k in range(20)]
    hit = next(i for i, f in enumerate(out) if f is not None)
    assert out[hit].cause == "encoder_heading_disagree" and hit <= 10
    # a consistent turn is fine: (vR - vL) / b = 0.5 rad/s
    m = SensorFaultMonitor(0.23, 0.1, heading_noise_std_rad=0.005, laser_noise_std_m=0.005)
    b = 0.23
    assert all(m.update(_obs(0.1 * k, _noisy(rng), wheels=(0.2 - 0.25 * b, 0.2 + 0.25 * b),
                             heading=0.05 * k)) is None for k in range(30))


def test_encoders_still_while_the_scan_moves():
    m = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
    out = [m.update(_obs(0.1 * k, BASE - 0.03 * k)) for k in range(10)]  # walls approach 0.3 m/s
    assert out[-1] is not None and out[-1].cause == "encoder_scan_disagree"


# ---------------------------------------------------------------------------------------------
# scenario fault kinds


def _room(faults, navigator="gap", depth=True):
    m = load_scenario("default").model.model_dump()
    if depth:
        m["sensors"]["depth"] = {}
    m["time_limit_s"] = 30.0
    m["faults"] = faults
    return scenario_from_dict(m, "room.yaml").with_navigator(navigator)


@pytest.mark.parametrize(
    ("fault", "match"),
    [({"kind": "frozen_laser", "onset_s": 1, "bias_left_mps": 0.1}, "bias_left_mps applies to kind 'wheel'"),
     ({"kind": "frozen_laser", "onset_s": 1, "wheel": "left"}, "wheel applies to kind 'stuck_encoder'"),
     ({"kind": "stuck_encoder", "onset_s": 1, "wheel": "middle"}, "faults"),
     ({"kind": "melted_laser", "onset_s": 1}, "faults"),
     ({"kind": "stuck_encoder", "onset_s": -1}, "onset_s")],
)
def test_bad_fault_entries_are_refused_with_file_and_field(fault, match):
    with pytest.raises(ScenarioError, match=match) as e:
        _room([fault])
    assert str(e.value).startswith("room.yaml: faults")


def test_a_fault_of_a_missing_sensor_is_refused():
    with pytest.raises(ScenarioError, match=r"faults\[0\].kind: invalid_depth_row needs a depth sensor"):
        _room([{"kind": "invalid_depth_row", "onset_s": 1}], depth=False)


def test_fault_free_runs_are_unchanged_and_log_no_sensor_telemetry():
    sc = load_scenario("default")
    a = run(sc, seed=0)
    b = run(sc, seed=0, sensor_guard=False)
    assert a.outcome == b.outcome == "goal_reached"
    assert not any(k.startswith("tel/sensor/") for k in a.log.arrays)
    for k, v in b.log.arrays.items():
        np.testing.assert_array_equal(a.log.arrays[k], v)


def test_the_batched_simulator_refuses_sensor_faults():
    from ftnav.errors import InputError
    from ftnav.sim.batch import BatchSimulator

    m = load_scenario("default").model.model_dump()
    m["faults"] = [{"kind": "stuck_encoder", "onset_s": 1.0, "wheel": "left"}]  # frozen_laser is injected there
    with pytest.raises(InputError, match="faults: the batched simulator injects only frozen_laser"):
        BatchSimulator([scenario_from_dict(m, "x.yaml")])


FAULTS = [{"kind": "frozen_laser"}, {"kind": "stuck_encoder", "wheel": "left"},
          {"kind": "stuck_encoder", "wheel": "both"}, {"kind": "invalid_depth_row"}]


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: f["kind"] + "-" + f.get("wheel", ""))
@pytest.mark.parametrize("navigator", ["goto", "gap", "neural", "dwa", "mppi", "planned"])
def test_every_navigator_stops_safely_within_1s_of_each_fault(navigator, fault):
    onset = 2.0
    for f in [fault]:
        r = run(_room([dict(f, onset_s=onset)], navigator), seed=0)
        flag = r.log["tel/sensor/fault"].astype(bool)
        assert flag.any(), (navigator, f, r.outcome)
        t_detect = float(r.log["t_s"][flag][0])
        assert onset < t_detect <= onset + 1.0, (navigator, f, t_detect)
        assert r.outcome == "sensor_fault", (navigator, f, r.outcome, r.reason)
        assert r.reason.startswith(str(r.log["tel/sensor/cause"][flag][0])), r.reason
        # the robot came to rest: the last actual wheel speeds are (near) zero
        assert np.all(np.abs(r.log["wheel_actual_mps"][-1]) < 0.01), (navigator, f)
        assert r.log["min_clearance_m"][flag].min() > 0.0
        modes = r.log["mode"][flag]
        assert all(str(m).startswith("sensor_fault:") for m in modes[:-1])


# ---------------------------------------------------------------------------------------------
# the per-step invariant


class _NaNNavigator:
    name = "nan"
    telemetry: dict = {}

    def reset(self, context, rng):
        self.k = 0

    def step(self, obs):
        self.k += 1
        return Command(0.1 if self.k < 5 else math.nan, 0.0, "drive")


def test_a_nan_command_never_makes_the_state_non_finite():
    r = run(load_scenario("default").with_overrides(time_limit_s=3.0), navigator=_NaNNavigator(), seed=0)
    assert r.outcome != "invariant_violation" and np.all(np.isfinite(r.log["pose_true"]))


def test_a_non_finite_pose_ends_the_run_as_invariant_violation(monkeypatch):
    import ftnav.sim.loop as loop

    real = loop.arc_step
    calls = {"n": 0}

    def broken(x, y, th, v, w, dt):
        calls["n"] += 1
        out = real(x, y, th, v, w, dt)
        return (math.nan, out[1], out[2]) if calls["n"] > 35 else out  # physics step 36 is in control step 4

    monkeypatch.setattr(loop, "arc_step", broken)
    r = run(load_scenario("default"), seed=0)
    assert r.outcome == "invariant_violation"
    assert r.reason.startswith("step 4 (t=0.40 s): pose is not finite: [nan, "), r.reason
    assert r.log.metadata["outcome"] == "invariant_violation" and r.log.metadata["reason"] == r.reason


def test_a_nan_in_the_simulated_scan_is_caught(monkeypatch):
    import ftnav.sim.loop as loop

    real = loop.scan_laser

    def broken(world, pose, t_s, cfg, rng):
        s = real(world, pose, t_s, cfg, rng)
        if t_s > 0.45:
            s.ranges_m[3] = np.nan
        return s

    monkeypatch.setattr(loop, "scan_laser", broken)
    r = run(load_scenario("default"), seed=0)
    assert r.outcome == "invariant_violation"
    assert r.reason == "step 5 (t=0.50 s): laser scan has 1 NaN ranges"


def test_a_moving_obstacle_over_half_the_scan_is_not_encoder_motion():
    # the robot is at rest; an obstacle close by fills 55 % of the beams (one block from the
    # right end, as in the sweep's false alarms) and moves 0.1 m per period; the rest of the scan
    # is still: the median of all range changes says the scan moved, yet no fault when the
    # commands (standing still) are known, or with the side test
    from ftnav.control.base import Command
    from ftnav.diagnosis.sensor_faults import SensorFaultConfig

    n = BASE.size
    block = np.arange(int(0.55 * n))

    def run_monitor(config=None, command=None):
        m = SensorFaultMonitor(0.23, 0.1, config, laser_noise_std_m=0.005)
        rng = np.random.default_rng(4)
        out = None
        for k in range(20):
            r = _noisy(rng).copy()
            r[block] = 0.5 + 0.1 * (k % 10)
            out = m.update(_obs(0.1 * k, r), command=command) or out
        return out

    assert run_monitor().cause == "encoder_scan_disagree"  # neither: the median alone
    assert run_monitor(command=Command(0.0, 0.0, "wait")) is None
    sides = SensorFaultConfig(scan_motion_both_sides=True)
    assert run_monitor(sides) is None
    # with the change on both sides (as ego-motion makes it) the side test does not object
    block = np.r_[np.arange(int(0.3 * n)), n - 1 - np.arange(int(0.3 * n))]
    assert run_monitor(sides).cause == "encoder_scan_disagree"


def test_scan_motion_needs_commanded_travel_when_commands_are_known():
    from ftnav.control.base import Command

    def run_monitor(v_mps):
        m = SensorFaultMonitor(0.23, 0.1, laser_noise_std_m=0.005)
        out = None
        for k in range(10):  # walls approach at 0.3 m/s, the encoders report no travel
            out = m.update(_obs(0.1 * k, BASE - 0.03 * k), command=Command(v_mps, 0.0, "test")) or out
        return out

    assert run_monitor(0.0) is None  # told to stand still: the world moved, not the robot
    out = run_monitor(0.3)
    assert out is not None and out.cause == "encoder_scan_disagree" and "commanded travel" in out.detail
