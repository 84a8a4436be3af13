"""The batched simulator against the single-robot loop (its plain-Python reference): whole runs
bit for bit, per kernel and per navigator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation
from ftnav.control.goto import GotoConfig, GotoNavigator
from ftnav.errors import InputError
from ftnav.experiments.random_worlds import random_world_dict
from ftnav.robot.diffdrive import arc_step, preset
from ftnav.scenario import load_scenario, scenario_from_dict
from ftnav.sim import loop
from ftnav.sim.batch import STREAMS, BatchGoto, BatchSimulator, run_batch
from ftnav.sim.batch_kernels import arc_step_nb
from ftnav.sim.loop import Simulator, run
from ftnav.world.grid import Grid
from ftnav.world.rosmap import save_ros_map

KEYS = ("t_s", "pose_true", "pose_odom", "pose_est", "cmd_v_mps", "cmd_w_radps", "mode", "wheel_meas_mps",
        "laser_ranges_m", "wheel_cmd_mps", "wheel_sent_mps", "wheel_actual_mps", "min_clearance_m")


def assert_same_run(batched, single) -> None:
    assert batched.outcome == single.outcome
    assert batched.reason == single.reason
    a, b = batched.log.arrays, single.log.arrays
    for k in KEYS:
        assert a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k]), f"{k} differs from row {np.flatnonzero(~_rows_equal(a[k], b[k]))[:1]}"


def _rows_equal(x, y):
    return np.array([np.array_equal(p, q) for p, q in zip(x, y, strict=True)])


def test_streams_are_the_loops():
    assert STREAMS == loop._STREAMS


@settings(max_examples=300, derandomize=True, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi), st.floats(-1, 1),
       st.one_of(st.floats(-3, 3), st.floats(-1e-5, 1e-5)), st.sampled_from([0.01, 0.05, 0.1, 1.0]))
def test_arc_step_kernel_equals_arc_step(x, y, th, v, w, dt):
    assert arc_step_nb(x, y, th, v, w, dt) == arc_step(x, y, th, v, w, dt)


def _random(seed, nav, **kw):
    d = random_world_dict(seed, 0.12, navigator=nav, time_limit_s=25.0)
    d.update(kw)
    return scenario_from_dict(d)


def _raster_scenario(tmp_path, nav):
    data = np.zeros((80, 100), dtype=np.int8)
    data[:, :2] = 100
    data[:, -2:] = 100
    data[:2, :] = 100
    data[-2:, :] = 100
    data[30:50, 50:54] = 100  # a pillar between start and goal
    save_ros_map(Grid(data, 0.05, (0.0, 0.0)), tmp_path / "room.yaml")
    p = tmp_path / "raster.yaml"
    p.write_text(
        "start: {x_m: 0.6, y_m: 2.0, theta_deg: 10}\ngoal: {x_m: 4.2, y_m: 2.1}\n"
        "world: {map: {file: room.yaml}, obstacles: [{type: circle, center: [1.6, 3.1], radius: 0.2}]}\n"
        "sensors: {laser: {fov_deg: 240, n_beams: 61, range_max_m: 3.0, noise_std_m: 0.01, mount_x_m: 0.05},\n"
        "          heading: {noise_std_deg: 0.5, drift_std_degps: 0.05}}\n"
        "actuator: {tau_s: 0.08, noise_std_mps: 0.003}\n"
        f"navigator: {{name: {nav}}}\ntime_limit_s: 30\n"
    )
    return load_scenario(p)


@pytest.mark.parametrize("nav", ["goto", "gap"])
def test_batched_runs_equal_single_runs(nav, tmp_path):
    fault = load_scenario("default").with_overrides(
        time_limit_s=20.0, actuator={"tau_s": 0.05, "noise_std_mps": 0.004},
        faults=[{"onset_s": 3.0, "bias_left_mps": 0.05, "bias_right_mps": -0.02, "gain_left": 0.8}])
    scs = [
        load_scenario("default").with_overrides(time_limit_s=20.0),
        load_scenario("paper_exp1").with_overrides(time_limit_s=40.0),  # mount offset, T = 1 s
        fault,
        _random(3, nav),
        _raster_scenario(tmp_path, nav),
        scenario_from_dict({"name": "circles", "world": {"obstacles": [  # circles only: the culled laser cast
            {"type": "circle", "center": [1.0, 0.3], "radius": 0.2}, {"type": "circle", "center": [2.0, -0.4],
                                                                       "radius": 0.3}]},
            "start": {"x_m": 0, "y_m": 0, "theta_deg": 0}, "goal": {"x_m": 3.0, "y_m": 0.0}, "time_limit_s": 30,
            "sensors": {"laser": {"fov_deg": 360, "n_beams": 64, "noise_std_m": 0.01}}, "navigator": {"name": nav}}),
        scenario_from_dict({"name": "empty", "robot": {"preset": "qbot2"},
                            "start": {"x_m": 0, "y_m": 0, "theta_deg": 90}, "goal": {"x_m": 2.0, "y_m": 1.0},
                            "time_limit_s": 30, "navigator": {"name": nav}}),
    ]
    scs = [sc.with_navigator(nav) for sc in scs]
    seeds = [0, 7, 1, 2, 5, 3, 4]
    # every scenario twice (two seeds), mixed worlds and lasers in one batch
    batch = run_batch(scs + scs, seeds + [s + 100 for s in seeds], navigator=nav)
    for sc, s, b in zip(scs + scs, seeds + [s + 100 for s in seeds], batch, strict=True):
        assert_same_run(b, run(sc, seed=s, record_telemetry=False))
    outcomes = {b.outcome for b in batch}
    assert len(outcomes) >= 2  # not a trivial batch: several ways of ending


def test_shared_world_and_generic_path_equal_single_runs():
    sc = _random(11, "goto")
    seeds = [0, 1, 2, 3]
    fast = run_batch(sc, seeds, navigator="goto")
    slow = run_batch(sc, seeds, navigator="goto", batched=False)  # one GotoNavigator per robot
    threads = run_batch(sc, seeds, navigator="goto", parallel=True)  # the prange kernels
    for s, a, b, c in zip(seeds, fast, slow, threads, strict=True):
        single = run(sc, seed=s, record_telemetry=False)
        assert_same_run(a, single)
        assert_same_run(b, single)
        assert_same_run(c, single)


def test_reset_of_some_robots_restarts_them_exactly():
    sc = load_scenario("default")
    sim = BatchSimulator(sc, n=3)
    sim.reset([4, 5, 6])
    for _ in range(5):
        sim.step(np.full(3, 0.2), np.array([0.1, -0.2, 0.3]))
    sim.reset([9], indices=[1])
    ref = Simulator(sc)
    ref.reset(9)
    assert np.array_equal(sim.laser_ranges_m[1], ref._obs.laser.ranges_m)
    from ftnav.control.base import Command

    for _ in range(4):
        sim.step(np.full(3, 0.2), np.array([0.1, -0.2, 0.3]))
        obs, _ = ref.step(Command(0.2, -0.2))
        assert np.array_equal(sim.pose[1], ref.pose)
        assert np.array_equal(sim.est_pose[1], obs.pose)
        assert np.array_equal(sim.laser_ranges_m[1], obs.laser.ranges_m)
        assert sim.t_s[1] == obs.t_s


def test_batch_goto_commands_equal_goto_navigator():
    rng = np.random.default_rng(3)
    robot = preset("qbot2")
    n = 64
    contexts, navs = [], []
    for i in range(n):
        wps = rng.uniform(-3, 3, (1 + i % 4, 2))
        ctx = NavContext(robot, None, None, 0.1, wps, 0.1, np.zeros(3), 0.5)
        cfg = GotoConfig(speed_on_path_length=bool(i % 2), waypoint_tolerance_m=0.4)
        nav = GotoNavigator(cfg)
        nav.reset(ctx, np.random.default_rng(0))
        contexts.append(ctx)
        navs.append(nav)
    batch = BatchGoto([n.config for n in navs])
    batch.reset(contexts)
    poses = rng.uniform(-3, 3, (n, 3))
    for step in range(30):
        poses[:, 2] = rng.uniform(-4, 4, n)
        if step == 5:
            poses[3] = np.nan  # bad pose
        poses[7, :2] = contexts[7].waypoints_xy_m[-1] + 0.01  # at the goal
        v, w, mode = batch.step(poses, np.ones(n, dtype=bool))
        for i in range(n):
            cmd = navs[i].step(Observation(0.0, poses[i].copy(), poses[i].copy(), np.zeros(2), 0.0))
            assert (v[i], w[i], batch.mode_name(mode[i])) == (cmd.v_mps, cmd.w_radps, cmd.mode)
            assert batch.index[i] == navs[i].index_
        poses[:, :2] += rng.normal(0, 0.3, (n, 2))


def test_unsupported_scenarios_are_refused():
    with pytest.raises(InputError, match="diagnosis"):
        BatchSimulator(load_scenario("default").with_overrides(diagnosis={"enabled": True}))
    with pytest.raises(InputError, match="dynamic"):
        BatchSimulator(scenario_from_dict(random_world_dict(1, 0.1, dynamic=1)))
    with pytest.raises(InputError, match="depth"):
        BatchSimulator(load_scenario("thesis_static_fault"))


def test_ftnav_batch_records_from_the_batched_path_equal_run_job():
    from ftnav.experiments.batch import make_jobs, parse_faults, run_job, run_jobs_batched, split_batched
    from ftnav.experiments.suites import suite_worlds

    jobs = make_jobs(suite_worlds("random", 3), ["goto", "rpp"], [0, 1], parse_faults("none,both:0.1@5"))
    take, rest = split_batched(jobs)
    assert {j.navigator for j in take} == {"goto"} and all(j.fault.wheel == "none" for j in take)
    assert len(take) + len(rest) == len(jobs)
    batched = run_jobs_batched(take)
    assert len(batched) == len(take)
    by_key = {r["key"]: r for r in batched}
    for j in take:
        single = run_job(j)
        rec = by_key[j.key]
        assert single.keys() == rec.keys()
        for k in single:
            if k != "wall_time_s":
                assert rec[k] == single[k] or (rec[k] != rec[k] and single[k] != single[k]), k
