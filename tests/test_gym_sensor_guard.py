"""The Gym env's sensor-fault guard: the same safe stop and ``sensor_fault`` end as ``run()``."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import ftnav.gym as fgym  # noqa: E402
from ftnav.scenario import load_scenario, scenario_from_dict  # noqa: E402
from ftnav.sim.factory import make_navigator  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

ONSET_S = 1.0


def faulty(fault: dict, depth: bool = False):
    m = load_scenario("default").model.model_dump()
    if depth:
        m["sensors"]["depth"] = {}
    m["time_limit_s"] = 20.0
    m["faults"] = [dict(fault, onset_s=ONSET_S)]
    return scenario_from_dict(m, "test_gym_sensor_guard")


@pytest.mark.parametrize("fault", [{"kind": "frozen_laser"}, {"kind": "stuck_encoder", "wheel": "left"}])
def test_navigator_through_env_stops_like_run(fault) -> None:
    sc = faulty(fault)
    env = fgym.NavigateEnv(sc)
    res = fgym.rollout(env, fgym.NavigatorPolicy(make_navigator("gap")), seed=0)
    ref = run(sc, make_navigator("gap"), seed=0)
    assert ref.outcome == "sensor_fault"
    assert res.outcome == "sensor_fault" and res.reason == ref.reason
    np.testing.assert_array_equal(res.log["pose_true"], ref.log["pose_true"])
    np.testing.assert_array_equal(res.log["tel/sensor/fault"], ref.log["tel/sensor/fault"])
    with pytest.raises(RuntimeError, match="ended"):
        env.step(np.zeros(2, np.float32))


def test_agent_actions_are_overridden_and_the_episode_truncated() -> None:
    env = fgym.NavigateEnv(faulty({"kind": "stuck_encoder", "wheel": "both"}), wheel_speeds=True)
    obs, info = env.reset(seed=0)
    assert "sensor_fault" not in info
    flagged_at = None
    for _ in range(400):  # an agent that keeps turning on the spot, whatever it sees
        obs, r, term, trunc, info = env.step(np.array([0.0, 0.5], np.float32))
        if flagged_at is None and "sensor_fault" in info:
            flagged_at = info["t_s"]
            assert info["sensor_fault"].startswith("encoder_") and info["outcome"] == ""
            assert not (term or trunc)
        if term or trunc:
            break
    assert flagged_at is not None and flagged_at - ONSET_S <= 1.0  # detected within 1 s
    assert trunc and not term and info["outcome"] == "sensor_fault"
    log = env.episode_result().log
    after = log["t_s"] > flagged_at + 1e-9
    assert after.any() and (log["wheel_cmd_mps"][after] == 0.0).all()  # the stop, not the agent
    assert all(str(m).startswith(("sensor_fault:", "end")) for m in np.asarray(log["mode"])[after])


def test_invalid_depth_row_ends_the_episode() -> None:
    env = fgym.NavigateEnv(faulty({"kind": "invalid_depth_row"}, depth=True))
    res = fgym.rollout(env, fgym.NavigatorPolicy(make_navigator("goto")), seed=0)
    assert res.outcome == "sensor_fault" and "invalid_depth_row" in res.reason


def test_guard_off_drives_on() -> None:
    env = fgym.NavigateEnv(faulty({"kind": "frozen_laser"}), sensor_guard=False)
    res = fgym.rollout(env, fgym.NavigatorPolicy(make_navigator("gap")), seed=0, max_steps=100)
    assert res.outcome != "sensor_fault" and "tel/sensor/fault" not in res.log.arrays
