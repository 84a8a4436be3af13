"""The Gymnasium environment: contract, seeding, flags, classical navigators as policies."""

from __future__ import annotations

import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import ftnav.gym as fgym  # noqa: E402
from ftnav.metrics import compute_metrics  # noqa: E402
from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.factory import make_navigator  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


@pytest.mark.parametrize(
    "kw", [{}, {"action_type": "curvature", "wheel_speeds": True, "render_mode": "rgb_array"}]
)
def test_check_env_passes(kw) -> None:
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(fgym.ENV_ID, **kw)
    check_env(env.unwrapped)  # warnings are errors in this test suite
    env.close()


def test_registered_and_spaces() -> None:
    assert fgym.ENV_ID in gymnasium.registry
    env = gymnasium.make(fgym.ENV_ID, scenario="default", wheel_speeds=True)
    obs, info = env.reset(seed=0)
    assert set(obs) == {"sectors", "goal", "wheel_speeds"}
    assert obs["sectors"].shape == (20,) and obs["sectors"].dtype == np.float32
    assert obs["goal"][0] == pytest.approx(2.8, abs=1e-3) and abs(obs["goal"][1]) < 0.02
    assert env.action_space.shape == (2,)
    assert info["sim_seed"] == 0


def test_seeded_reset_is_reproducible() -> None:
    env = fgym.NavigateEnv("default")
    actions = np.random.default_rng(1).uniform(-1, 1, (15, 2)).astype(np.float32)

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs["sectors"].copy()]
        for a in actions:
            obs, r, term, trunc, _ = env.step(a)
            out.append(np.append(obs["sectors"], r))
            if term or trunc:
                break
        return np.concatenate(out)

    a, b, c = episode(7), episode(7), episode(8)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)  # laser noise differs with the seed
    # unseeded resets continue the env's own generator: reproducible after a seeded one
    env.reset(seed=3)
    s1 = env.reset()[1]["sim_seed"]
    env.reset(seed=3)
    assert env.reset()[1]["sim_seed"] == s1


def test_gap_navigator_through_env_reaches_goal_and_matches_run() -> None:
    env = gymnasium.make(fgym.ENV_ID, scenario="default")
    res = fgym.rollout(env, fgym.NavigatorPolicy(make_navigator("gap")), seed=0)
    assert res.outcome == "goal_reached"
    ref = run(load_scenario("default"), make_navigator("gap"), seed=0)
    np.testing.assert_array_equal(res.log["pose_true"], ref.log["pose_true"])
    m, mr = fgym.episode_metrics(env), compute_metrics(ref)
    for key in ("success", "path_length_m", "sm1_m", "sm2_m", "tbe", "time_s", "steps"):
        assert m[key] == mr[key], key


def test_termination_on_goal_and_collision_and_truncation() -> None:
    rc = fgym.RewardConfig()
    # straight ahead in the default room hits the first obstacle: terminated with the penalty
    env = fgym.NavigateEnv("default")
    env.reset(seed=0)
    for _ in range(400):
        _, r, term, trunc, info = env.step(np.array([1.0, 0.0], np.float32))
        if term or trunc:
            break
    assert term and not trunc and info["outcome"] == "collision"
    assert r < -rc.collision_penalty + 1.0
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2, np.float32))
    # standing still until the time limit: truncated, not terminated
    sc = load_scenario("default").with_overrides(time_limit_s=1.0)
    env = fgym.NavigateEnv(sc)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    # an open room with the goal straight ahead: terminated with the bonus
    sc = load_scenario("default").with_overrides(
        world={"bounds": [-1, 3, -1, 1], "walls_around": True}, goal={"x_m": 0.5, "y_m": 0.0}
    )
    env = fgym.NavigateEnv(sc, action_type="curvature")
    env.reset(seed=0)
    for _ in range(100):
        _, r, term, trunc, info = env.step(np.zeros(1, np.float32))
        if term or trunc:
            break
    assert term and info["outcome"] == "goal_reached" and r > rc.goal_bonus - 1.0
    assert compute_metrics(env.episode_result())["success"] is True


def test_reward_is_progress_minus_time() -> None:
    env = fgym.NavigateEnv("default")
    _, info0 = env.reset(seed=0)
    _, r, *_, info1 = env.step(np.array([1.0, 0.0], np.float32))
    rc = env.reward_config
    want = (
        rc.progress_weight * (info0["distance_to_goal_m"] - info1["distance_to_goal_m"])
        - rc.time_penalty
    )
    assert r == pytest.approx(want)
    assert (
        info0["distance_to_goal_m"] - info1["distance_to_goal_m"] > 0.002
    )  # it moved toward the goal


def test_curvature_actions_map_to_commands() -> None:
    env = fgym.NavigateEnv("default", action_type="curvature")
    cmd = env.action_to_command(np.array([0.5], np.float32))
    b = env.scenario.robot.wheel_base_m
    assert cmd.v_mps == pytest.approx(env.v_max)
    assert cmd.w_radps / cmd.v_mps == pytest.approx(0.5 * 2 / b)  # kappa = 1 / r_c
    np.testing.assert_allclose(env.command_to_action(cmd), [0.5], rtol=1e-6)


def test_render_rgb_array() -> None:
    env = fgym.NavigateEnv("default", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # something was drawn


def test_scenario_without_sectors_is_an_error() -> None:
    from ftnav.errors import ScenarioError

    sc = load_scenario("default").with_overrides(sensors={"laser": {"n_sectors": 0}})
    with pytest.raises(ScenarioError, match="n_sectors"):
        fgym.NavigateEnv(sc)


def test_import_without_gymnasium_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib

    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "ftnav.gym")
    with pytest.raises(ImportError, match=r"pip install ftnav\[gym\]"):
        importlib.import_module("ftnav.gym")
    monkeypatch.setitem(sys.modules, "ftnav.gym", fgym)
