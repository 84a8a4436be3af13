"""One recorder: run(), the Gym env and batch log an episode the same way."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.control.base import Command
from ftnav.control.registry import make_navigator
from ftnav.errors import GoalUnreachable
from ftnav.scenario import load_scenario
from ftnav.sim.loop import Simulator, run
from ftnav.sim.record import StepRecord


def test_step_returns_a_typed_record_that_reads_as_done():
    sim = Simulator(load_scenario("default"))
    sim.reset(seed=0)
    obs, rec = sim.step(Command(0.1, 0.0))
    assert isinstance(rec, StepRecord) and not rec and not rec.done
    assert rec.wheel_cmd_mps.shape == rec.wheel_sent_mps.shape == rec.wheel_actual_mps.shape == (2,)
    assert rec.t_s == obs.t_s > 0
    np.testing.assert_array_equal(rec.pose_true, sim.pose)


def test_gym_episode_logs_what_run_logs():
    pytest.importorskip("gymnasium")
    from ftnav.gym import NavigateEnv, NavigatorPolicy, rollout

    sc = load_scenario("paper_exp1").with_navigator("goto")
    ref = run(sc, seed=2)
    res = rollout(NavigateEnv(sc), NavigatorPolicy(make_navigator("goto")), seed=2)
    meta_ref = dict(ref.log.metadata, navigator="")
    meta_gym = dict(res.log.metadata, navigator="")
    assert meta_gym == meta_ref  # same metadata, faults included
    common = [k for k in ref.log.arrays if not k.startswith("tel/") and k != "mode"]
    assert set(common) <= set(res.log.arrays)
    for k in common:
        np.testing.assert_array_equal(res.log[k], ref.log[k], err_msg=k)


class _GivesUp:
    """Raises the typed planning error after two steps."""

    def __init__(self) -> None:
        self.telemetry: dict = {}

    def reset(self, context, rng) -> None:
        self.k = 0

    def step(self, obs) -> Command:
        self.k += 1
        if self.k > 2:
            raise GoalUnreachable("walled in")
        return Command(0.0, 0.1, "turn")


def test_an_unreachable_goal_is_a_typed_error_not_a_mode_string():
    res = run(load_scenario("default"), navigator=_GivesUp(), seed=0)
    assert res.outcome == "unreachable"
    assert res.reason == "unreachable: walled in"
    assert res.log.n_steps == 3
