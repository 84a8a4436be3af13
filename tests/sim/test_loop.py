import numpy as np

from ftnav.metrics import compute_metrics
from ftnav.scenario import scenario_from_dict
from ftnav.sim.log import RunLog
from ftnav.sim.loop import Simulator, limit_wheels, run

EMPTY = {
    "name": "empty",
    "robot": {"preset": "qbot2"},
    "start": {"x_m": 0, "y_m": 0, "theta_deg": 90},
    "goal": {"x_m": 2.0, "y_m": 1.0},
    "time_limit_s": 60,
    "control_dt_s": 0.1,
    "navigator": {"name": "goto"},
}


def test_goto_reaches_goal_in_empty_world():
    res = run(scenario_from_dict(EMPTY), seed=1)
    m = compute_metrics(res)
    assert res.outcome == "goal_reached", res.reason
    assert m["goal_error_m"] <= 0.1 + 1e-9
    assert m["path_length_m"] >= np.hypot(2, 1) - 0.11
    assert not m["collided"]


def test_collision_is_detected_and_ends_the_run():
    d = dict(
        EMPTY,
        world={"obstacles": [{"type": "rect", "center": [1.0, 0.5], "size": [0.2, 3.0]}]},
        start={"x_m": 0, "y_m": 0.5, "theta_deg": 0},
        goal={"x_m": 2.0, "y_m": 0.5},
    )
    res = run(scenario_from_dict(d), seed=0)
    assert res.outcome == "collision"
    m = compute_metrics(res)
    assert m["min_clearance_m"] < 0
    # stopped at the wall: the reference point never passed the obstacle face minus the radius
    assert res.log["pose_true"][:, 0].max() < 0.9 - 0.175 + 0.02


def test_timeout():
    d = dict(EMPTY, time_limit_s=1.0)
    res = run(scenario_from_dict(d), seed=0)
    assert res.outcome == "timeout"


def test_same_seed_same_run_bit_for_bit(tmp_path):
    sc = scenario_from_dict(dict(EMPTY, actuator={"noise_std_mps": 0.01}))
    a, b = run(sc, seed=7), run(sc, seed=7)
    for k in a.log.arrays:
        assert np.array_equal(a.log[k], b.log[k]), k
    c = run(sc, seed=8)
    assert not np.array_equal(a.log["pose_true"], c.log["pose_true"])
    a.log.save(tmp_path / "log.npz")
    back = RunLog.load(tmp_path / "log.npz")
    assert np.array_equal(back["pose_true"], a.log["pose_true"]) and back.metadata["seed"] == 7


def test_navigator_sees_no_ground_truth():
    sc = scenario_from_dict(dict(EMPTY, sensors={"encoders": {"slip_std": 0.05}}))
    res = run(sc, seed=3)
    drift = np.abs(res.log["pose_est"][:, :2] - res.log["pose_true"][:, :2]).max()
    assert drift > 1e-4  # the estimate is odometry, not the truth


def test_limit_wheels_keeps_radius():
    w = limit_wheels(1.0, 2.0, 0.5, 0.6, 0.3)
    v, om = (w[0] + w[1]) / 2, (w[1] - w[0]) / 0.3
    assert abs(v) <= 0.5 + 1e-12 and np.all(np.abs(w) <= 0.6 + 1e-12)
    assert np.isclose(v / om, 0.5)
    assert np.array_equal(limit_wheels(np.nan, 1.0, 1, 1, 0.3), np.zeros(2))


def test_simulator_gym_like_interface():
    from ftnav.control.base import Command

    sim = Simulator(scenario_from_dict(EMPTY))
    obs = sim.reset(seed=0)
    assert obs.pose.shape == (3,) and obs.laser is not None
    obs2, done = sim.step(Command(0.2, 0.0))
    assert obs2.t_s > obs.t_s and not done


def test_boxed_in_robot_ends_stuck_with_reason():
    walls = [
        {"type": "wall", "start": a, "end": b}
        for a, b in [
            ([-0.5, -0.5], [0.5, -0.5]),
            ([0.5, -0.5], [0.5, 0.5]),
            ([0.5, 0.5], [-0.5, 0.5]),
            ([-0.5, 0.5], [-0.5, -0.5]),
        ]
    ]
    d = dict(
        EMPTY,
        world={"obstacles": walls},
        navigator={"name": "gap", "params": {"trap_strategy": "commit"}},
        time_limit_s=300,
        start={"x_m": 0, "y_m": 0, "theta_deg": 0},
        goal={"x_m": 2.0, "y_m": 0.0},
    )
    res = run(scenario_from_dict(d), seed=0)
    assert res.outcome == "stuck", (res.outcome, res.reason)
    assert "moved less than" in res.reason
    assert res.log["t_s"][-1] < 200


def test_telemetry_is_logged_for_every_row():
    res = run(scenario_from_dict(dict(EMPTY, navigator={"name": "gap"})), seed=0)
    keys = [k for k in res.log.arrays if k.startswith("tel/nav/")]
    assert "tel/nav/mode" in keys and len(keys) > 5
    for k in keys:
        assert res.log[k].shape[0] == res.log.n_steps, k


def test_recorder_fills_keys_missing_on_some_steps():
    from ftnav.sim.record import EpisodeRecorder as _Recorder

    r = _Recorder()
    for k in range(4):
        r.add("t_s", float(k))
        if k != 2:
            r.add("tel/nav/x", float(k))
        if k == 1:
            r.add("tel/nav/only_once", np.array([1.0, 2.0]))
        r.add("tel/nav/mode", "a" if k % 2 else "b")
    a = r.arrays()
    assert a["tel/nav/x"].tolist()[:2] == [0.0, 1.0] and np.isnan(a["tel/nav/x"][2]) and a["tel/nav/x"][3] == 3.0
    assert a["tel/nav/only_once"].shape == (4, 2) and np.isnan(a["tel/nav/only_once"][0]).all()
    assert a["tel/nav/mode"].tolist() == ["b", "a", "b", "a"]
