"""The batched gap navigator against the single one: every command, mode and frame value bit for
bit, step by step on several worlds and configurations, and whole batched episodes equal to
single runs; its exact twins of ``math.hypot`` and ``np.sum``."""

import collections
import math

import numpy as np
import pytest

from ftnav.control.batched_gap import GAP_MODES, BatchGap, np_pairwise_sum, py_hypot
from ftnav.control.gap import GapConfig, GapNavigator
from ftnav.experiments.random_worlds import random_world_dict
from ftnav.scenario import scenario_from_dict
from ftnav.sim.batch import BatchSimulator, batched_navigator, run_batch
from ftnav.sim.loop import run

KEYS = ("t_s", "pose_true", "pose_est", "cmd_v_mps", "cmd_w_radps", "mode", "wheel_meas_mps", "laser_ranges_m",
        "wheel_actual_mps", "min_clearance_m")


def test_py_hypot_is_math_hypot():
    rng = np.random.default_rng(0)
    a = rng.uniform(-3, 3, 20000)
    b = rng.uniform(-3, 3, 20000)
    wide = rng.uniform(-10, 10, (2, 5000)) * 10.0 ** rng.integers(-300, 300, (2, 5000))
    edge = [(0.0, 0.0), (5e-324, 5e-324), (1e-310, -3e-310), (np.inf, np.nan), (np.nan, 1.0), (1e308, 1e308),
            (-0.0, 2.0), (3.0, 4.0)]
    pairs = list(zip(a, b, strict=True)) + list(zip(*wide, strict=True)) + edge
    got = np.array([py_hypot(float(x), float(y)) for x, y in pairs])
    want = np.array([math.hypot(x, y) for x, y in pairs])
    assert np.array_equal(got, want, equal_nan=True)
    # libm's hypot (numpy's) differs in the last bit often enough that the twin matters
    assert np.count_nonzero(np.hypot(a, b) != want[: a.size]) > 0


def test_np_pairwise_sum_is_np_sum():
    rng = np.random.default_rng(1)
    for n in [0, 1, 7, 8, 9, 15, 16, 17, 127, 128, 129, 300, 1000, 2049]:
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
        assert np_pairwise_sum(x, n) == np.sum(x), n


def _world(seed, density, robot="paper", time_limit_s=60.0, params=None):
    d = random_world_dict(seed, density, robot=robot, navigator="gap", time_limit_s=time_limit_s)
    d["navigator"]["params"] = dict(params or {})
    return scenario_from_dict(d, f"random:{seed}")


CONFIGS = [
    {},  # the default: footprint shield, follow strategy, back-out over the trail
    {"brake_mode": "straight"},
    {"trap_strategy": "commit", "brake_to_stop": False},
    {"shield_back_trail": False, "rays_per_sector": 3, "invalid_rule": "occupied"},
    {"speed_modulation": True, "n_sectors": 15, "margin_m": 0.02, "shield_memory_s": 0.0},
    {"v_mps": 0.15, "no_progress_window_s": 8.0, "follow_max_m": 1.5, "escape_commit_m": 0.3},
]


def test_batch_gap_commands_equal_gap_navigator_step_by_step():
    """N robots on the batched simulator: each step the batched decision of every robot equals the
    single navigator's on the same observation (command, mode, r_c, gamma_ref, distance, sectors)."""
    worlds = [(1, 0.2, "paper"), (2, 0.05, "paper"), (3, 0.2, "qbot2"), (4, 0.25, "jackal"), (5, 0.15, "paper"),
              (6, 0.3, "paper")]
    scs, cfgs = [], []
    for j, (seed, dens, robot) in enumerate(worlds):
        for c, params in enumerate(CONFIGS):
            if (j + c) % 2:  # a spread of (world, config) pairs, not all 36
                continue
            scs.append(_world(seed, dens, robot, params=params))
            cfgs.append(GapConfig(**params))
    n = len(scs)
    sim = BatchSimulator(scs, polygon_as_circle=True)  # the decisions are compared, not collisions
    sim.reset(list(range(100, 100 + n)))
    ctxs = [sim.context(i) for i in range(n)]
    batch = BatchGap(cfgs)
    batch.reset(ctxs)
    navs = []
    for i in range(n):
        nav = GapNavigator(cfgs[i])
        nav.reset(ctxs[i], np.random.default_rng(0))
        navs.append(nav)
    seen = collections.Counter()
    running = np.ones(n, dtype=bool)
    for step in range(260):
        v, w, mode = batch.decide(sim, running)
        for i in np.flatnonzero(running).tolist():
            cmd = navs[i].step(sim.observation(i))
            assert (v[i], w[i], GAP_MODES[mode[i]]) == (cmd.v_mps, cmd.w_radps, cmd.mode), (step, i)
            tel = navs[i].telemetry
            if "r_c_m" in tel:
                fr = batch.frame
                assert np.array_equal(fr["r_c_m"][i], tel["r_c_m"], equal_nan=True)
                assert fr["gamma_ref_rad"][i] == tel["gamma_ref_rad"]
                assert fr["dist_to_waypoint_m"][i] == tel["dist_to_waypoint_m"]
                m = tel["sector_d_m"].size
                assert np.array_equal(fr["sector_d_m"][i, :m], tel["sector_d_m"], equal_nan=True)
                assert batch.st[i, 4] == navs[i].travelled_m_  # the travelled distance, bit for bit
            seen[cmd.mode] += 1
        sim.step(v, w, running)
        running &= ~sim.done
        if not running.any():
            break
    assert {"gap", "straight_to_goal", "follow", "escape"} <= set(seen), seen


@pytest.mark.parametrize("params", [{}, {"brake_mode": "straight"}])
def test_batched_gap_episodes_equal_single_runs(params):
    scs = [_world(s, d, time_limit_s=30.0, params=params) for s, d in ((1, 0.2), (7, 0.05), (8, 0.3))]
    seeds = [10, 11, 12]
    batch = run_batch(scs, seeds, navigator="gap")
    for sc, s, b in zip(scs, seeds, batch, strict=True):
        single = run(sc, seed=s, record_telemetry=False)
        assert b.outcome == single.outcome and b.reason == single.reason
        for k in KEYS:
            assert np.array_equal(b.log.arrays[k], single.log.arrays[k]), k
    unbatched = run_batch(scs, seeds, navigator="gap", batched=False)
    for a, b in zip(batch, unbatched, strict=True):
        assert np.array_equal(a.log.arrays["pose_true"], b.log.arrays["pose_true"])


def test_batched_navigator_has_gap():
    assert isinstance(batched_navigator("gap", [{}], ["x"]), BatchGap)
