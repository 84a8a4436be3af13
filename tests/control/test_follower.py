"""The path-follower interface: planned's follower is a registered, validated config field."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.config import ConfigError
from ftnav.control.base import PathFollower
from ftnav.control.follower import follower_names, make_follower
from ftnav.control.planned import PlannedConfig
from ftnav.errors import ScenarioError
from ftnav.scenario import load_scenario
from ftnav.sim.loop import Simulator


@pytest.mark.parametrize("name", ["p", "dwa"])
def test_builtin_followers_implement_the_interface(name):
    sim = Simulator(load_scenario("default"))
    obs = sim.reset(seed=0)
    f = make_follower(PlannedConfig(follower=name))
    assert isinstance(f, PathFollower)
    f.reset(sim.context(), np.random.default_rng(0))
    f.set_plan([[1.0, 0.0], [2.0, 0.5], [3.0, 0.0]])
    prog = f.progress()
    assert prog.index == 0 and prog.remaining_xy_m.shape == (3, 2)
    cmd = f.step(obs)
    assert np.isfinite(cmd.v_mps) and np.isfinite(cmd.w_radps)


def test_p_is_the_default_follower():
    assert PlannedConfig().follower == "p" and follower_names()[:2] == ("p", "dwa")


def test_planned_with_the_dwa_follower_reaches_the_goal():
    from ftnav.sim.loop import run

    sc = load_scenario("paper_exp3").with_navigator("planned", {"follower": "dwa"})
    res = run(sc, seed=0)
    assert res.outcome == "goal_reached", res.reason


def test_follower_choice_and_params_are_validated_at_load():
    sc = load_scenario("default")
    with pytest.raises(ScenarioError,
                       match=r"navigator\.params\.follower: unknown follower 'dwaa'; did you mean 'dwa'\?"):
        sc.with_navigator("planned", {"follower": "dwaa"})
    with pytest.raises(ScenarioError, match=r"navigator\.params\.follower_params\.n_v: must be >= 2, got 1"):
        sc.with_navigator("planned", {"follower": "dwa", "follower_params": {"n_v": 1}})
    with pytest.raises(ScenarioError, match=r"navigator\.params\.follower_params\.k_rho: unknown key"):
        sc.with_navigator("planned", {"follower": "p", "follower_params": {"k_rho": 1}})
    with pytest.raises(ConfigError):
        PlannedConfig(follower="nope")
