"""The vector env against Gymnasium's SyncVectorEnv over the single env: same episodes, same
autoreset, same spaces and infos."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import data_equivalence  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

from ftnav.gym import ENV_ID, NavigateEnv  # noqa: E402
from ftnav.gym_vector import NavigateVectorEnv  # noqa: E402
from ftnav.scenario import load_scenario  # noqa: E402


def _scenario():
    # short episodes so that several end (timeouts, collisions) and autoreset is exercised
    return load_scenario("default").with_overrides(time_limit_s=2.5)


def _compare(ours, sync, n_steps, rng, action_space):
    o1, i1 = ours.reset(seed=5)
    o2, i2 = sync.reset(seed=5)
    assert data_equivalence(o1, o2, exact=True)
    assert data_equivalence(i1, i2, exact=True)
    ended = 0
    resets_seen = 0
    for _ in range(n_steps):
        a = rng.uniform(-1, 1, action_space.shape).astype(np.float32)
        a[:, 0] = np.abs(a[:, 0])  # mostly forward, so that some robots collide
        r1 = ours.step(a)
        r2 = sync.step(a)
        for x, y in zip(r1, r2, strict=True):
            assert data_equivalence(x, y, exact=True)
        assert ours.observation_space.contains(r1[0])
        ended += int(np.sum(r1[2] | r1[3]))
        resets_seen += int(np.sum((r1[1] == 0.0) & ~r1[2] & ~r1[3]))
    return ended, resets_seen


@pytest.mark.parametrize("action_type", ["twist", "curvature"])
def test_vector_env_equals_sync_vector_env_of_single_envs(action_type):
    sc = _scenario()
    n = 6
    ours = NavigateVectorEnv(n, sc, action_type=action_type, wheel_speeds=True)
    sync = SyncVectorEnv([lambda: NavigateEnv(sc, action_type, wheel_speeds=True, record=False)] * n,
                         autoreset_mode=AutoresetMode.NEXT_STEP)
    assert ours.single_observation_space == sync.single_observation_space
    assert ours.single_action_space == sync.single_action_space
    assert ours.observation_space == sync.observation_space
    assert ours.action_space == sync.action_space
    ended, resets = _compare(ours, sync, 70, np.random.default_rng(0), ours.action_space)
    assert ended >= n  # every sub-env ended at least once (time limit 25 steps) and was autoreset
    assert resets >= n


def test_next_step_autoreset_semantics():
    sc = _scenario()
    env = NavigateVectorEnv(2, sc)
    env.reset(seed=[1, 2])
    act = np.zeros((2, 2), np.float32)
    for _ in range(40):
        obs, r, term, trunc, info = env.step(act)
        if trunc.any():
            break
    assert trunc.all() and info["outcome"].tolist() == ["timeout", "timeout"]
    seeds_before = info["sim_seed"].copy()
    obs, r, term, trunc, info = env.step(np.ones((2, 2), np.float32))  # the action is ignored
    assert r.tolist() == [0.0, 0.0] and not term.any() and not trunc.any()
    assert info["t_s"].tolist() == [0.0, 0.0]
    assert (info["sim_seed"] != seeds_before).all()  # next seeds from each sub-env's np_random


def test_registered_vector_entry_point_and_laser_observation():
    envs = gymnasium.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario="default",
                              observation="laser")
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=0)
    assert obs["laser"].shape == (3, 200) and obs["laser"].dtype == np.float32
    assert envs.observation_space.contains(obs)
    envs.action_space.seed(0)
    obs, *_ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    # a standard vector wrapper accepts it (checks autoreset_mode)
    flat = gymnasium.wrappers.vector.FlattenObservation(envs)
    o, _ = flat.reset(seed=1)
    assert o.shape == (3, 202)
    envs.close()


def test_reset_mask_resets_only_some():
    env = NavigateVectorEnv(3, "default")
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.tile(np.float32([1.0, 0.2]), (3, 1)))
    t_before = env.sim.t_s.copy()
    obs, info = env.reset(seed=[None, 7, None], options={"reset_mask": np.array([False, True, False])})
    assert env.sim.t_s.tolist() == [t_before[0], 0.0, t_before[2]]
    single = NavigateEnv("default", record=False)
    o1, _ = single.reset(seed=7)
    assert data_equivalence({k: v[1] for k, v in obs.items()}, o1, exact=True)
