"""The vector env's sensor-fault guard: per robot the single env's stop and ``sensor_fault`` end
(same step, same reason as ``NavigateEnv(sensor_guard=True)`` and ``run()``), the other robots
of the batch unaffected, autoreset clearing the guard, fault-free episodes unchanged."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import data_equivalence  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

from ftnav.control.base import Command  # noqa: E402
from ftnav.errors import InputError  # noqa: E402
from ftnav.gym import NavigateEnv  # noqa: E402
from ftnav.gym_vector import GUARD_MAX_ROBOT_BEAMS, NavigateVectorEnv  # noqa: E402
from ftnav.scenario import load_scenario, scenario_from_dict  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

ONSET_S = 1.0
SEED = 3


def frozen_laser_scenario(time_limit_s: float = 20.0):
    m = load_scenario("default").model.model_dump()
    m["time_limit_s"] = time_limit_s
    m["faults"] = [{"kind": "frozen_laser", "onset_s": ONSET_S}]
    return scenario_from_dict(m, "test_gym_vector_guard")


def staggered_actions(n_steps: int) -> np.ndarray:
    """``(n_steps, 3, 2)`` twist actions: robot 0 drives from the start, robot 1 waits 15 steps
    (1.5 s, past the fault's onset) and then drives, robot 2 never moves (a frozen laser
    on a robot at rest is not a fault anyone can see: it repeats the scan it would take, and the
    heading sensor's noise is no net turn, so the guard never flags it)."""
    a = np.zeros((n_steps, 3, 2), np.float32)
    a[:, 0] = (0.8, 0.1)
    a[15:, 1] = (0.6, -0.2)
    return a


def first(mask_rows: list[np.ndarray], i: int) -> int | None:
    """The first step whose mask row has robot ``i`` set (None: never)."""
    return next((k for k, m in enumerate(mask_rows) if m[i]), None)


class Replay:
    """A navigator that sends given twist commands in order (the vector env's actions as
    ``NavigateEnv.action_to_command`` turns them into commands)."""

    name = "replay"

    def __init__(self, commands: list[Command]) -> None:
        self.commands = commands
        self.k = 0

    def reset(self, context, rng) -> None:
        self.k = 0

    def step(self, obs) -> Command:
        cmd = self.commands[min(self.k, len(self.commands) - 1)]
        self.k += 1
        return cmd


def test_frozen_laser_ends_each_robot_as_the_single_env_does() -> None:
    sc = frozen_laser_scenario()
    n_steps = 40
    acts = staggered_actions(n_steps)
    ours = NavigateVectorEnv(3, sc, sensor_guard=True)
    sync = SyncVectorEnv([lambda: NavigateEnv(sc, record=False)] * 3,  # sensor_guard=True: its default
                         autoreset_mode=AutoresetMode.NEXT_STEP)
    off = NavigateVectorEnv(3, sc, sensor_guard=False)
    r_ours, r_sync, r_off = [ours.reset(seed=SEED)], [sync.reset(seed=SEED)], [off.reset(seed=SEED)]
    nominal = []  # the wheel commands (N, 2) each step sent
    assert data_equivalence(r_ours[0], r_sync[0], exact=True) and "sensor_fault" not in r_ours[0][1]
    for a in acts:
        r_ours.append(ours.step(a))
        r_sync.append(sync.step(a))
        r_off.append(off.step(a))
        nominal.append(ours.sim.last_nominal.copy())
        # the same step, stop, reason and truncation as N single envs with the guard
        assert data_equivalence(r_ours[-1], r_sync[-1], exact=True)
    steps = r_ours[1:]
    flagged = [s[4].get("_sensor_fault", np.zeros(3, bool)) for s in steps]
    ended = [s[3] for s in steps]
    k0, k1, k2 = first(flagged, 0), first(flagged, 1), first(flagged, 2)
    e0, e1 = first(ended, 0), first(ended, 1)
    assert k0 is not None and k1 is not None and e0 is not None and e1 is not None
    assert k0 < e0 < k1 < e1  # robot 0 flagged and ended while robot 1 was still driving
    assert k2 is None
    for i, (k, e) in enumerate(((k0, e0), (k1, e1))):
        info = steps[k][4]
        assert info["sensor_fault"][i] == "frozen_laser" and info["outcome"][i] == ""
        assert info["sensor_fault_reason"][i].startswith("frozen_laser at t=")
        assert not steps[k][3][i] and not steps[k][2][i]
        end = steps[e]
        assert end[3][i] and not end[2][i] and end[4]["outcome"][i] == "sensor_fault"
        assert end[4]["sensor_fault_reason"][i] == info["sensor_fault_reason"][i]
    # the stop: robot i's action is ignored from its flagged step until its episode ends
    for i, k, e in ((0, k0, e0), (1, k1, e1)):
        assert all((nominal[j][i] == 0.0).all() for j in range(k, e + 1))
        assert (nominal[k - 1][i] != 0.0).any()
    # the other robots are unaffected: equal to the guard-off env until their own fault
    for k in range(n_steps):
        for i, until in ((0, k0), (1, k1), (2, n_steps if k2 is None else k2)):
            if k >= until:
                continue
            o1, r1, t1, u1, inf1 = steps[k]
            o2, r2, t2, u2, inf2 = r_off[k + 1]
            assert data_equivalence({key: v[i] for key, v in o1.items()}, {key: v[i] for key, v in o2.items()},
                                    exact=True)
            assert (r1[i], t1[i], u1[i], inf1["t_s"][i]) == (r2[i], t2[i], u2[i], inf2["t_s"][i])
    # without the guard robot 0 keeps driving on the frozen scan: it moves on after the flagged step
    assert not data_equivalence(steps[e0][0]["goal"][0], r_off[e0 + 1][0]["goal"][0], exact=True)


def test_reason_and_end_time_equal_run_with_the_same_commands() -> None:
    sc = frozen_laser_scenario()
    acts = staggered_actions(40)[:, 0]  # robot 0's actions
    env = NavigateVectorEnv(1, sc, sensor_guard=True)
    env.reset(seed=SEED)
    info = None
    for a in acts:
        _, _, term, trunc, info = env.step(a[None, :])
        if term[0] or trunc[0]:
            break
    assert info is not None and trunc[0] and info["outcome"][0] == "sensor_fault"
    tpl = NavigateEnv(sc, record=False)
    ref = run(sc, Replay([tpl.action_to_command(a) for a in acts]), seed=SEED, record_telemetry=False)
    assert ref.outcome == "sensor_fault"
    t_end = float(info["t_s"][0])
    assert ref.reason == f"{info['sensor_fault_reason'][0]} (stopped; run ended at t={t_end:.2f} s)"
    assert float(ref.log["t_s"][-1]) == t_end
    np.testing.assert_array_equal(ref.log["pose_true"][-1], env.sim.pose[0])


def test_autoreset_clears_the_guard() -> None:
    sc = frozen_laser_scenario()
    env = NavigateVectorEnv(2, sc, sensor_guard=True)
    sync = SyncVectorEnv([lambda: NavigateEnv(sc, record=False)] * 2, autoreset_mode=AutoresetMode.NEXT_STEP)
    env.reset(seed=[11, 12])
    sync.reset(seed=[11, 12])
    a = np.tile(np.float32([0.8, 0.1]), (2, 1))
    flag_t: list[float] = []  # the episode time at which robot 0 was flagged, per episode
    ends = 0
    was_flagged = False
    for _ in range(50):
        out = env.step(a)
        assert data_equivalence(out, sync.step(a), exact=True)  # across the autoresets too
        obs, r, term, trunc, info = out
        flagged = bool(info.get("_sensor_fault", np.zeros(2, bool))[0])
        if flagged and not was_flagged:
            flag_t.append(float(info["t_s"][0]))
        if was_flagged and not flagged:  # the autoreset step: a fresh episode, no fault carried over
            assert info["t_s"][0] == 0.0 and r[0] == 0.0 and env.guard is not None
            assert env.guard.fault[0] == 0 and info["outcome"][0] == ""
        was_flagged = flagged
        ends += int(trunc[0])
    assert ends >= 2 and len(flag_t) >= 3
    assert flag_t[0] > ONSET_S and len(set(flag_t)) == 1  # each new episode flagged at the same time


@pytest.mark.parametrize("action_type", ["twist", "curvature"])
def test_fault_free_episodes_identical_with_the_guard_on_and_off(action_type) -> None:
    sc = load_scenario("default").with_overrides(time_limit_s=2.5)  # autoresets within the horizon
    on = NavigateVectorEnv(4, sc, action_type=action_type, wheel_speeds=True, sensor_guard=True)
    off = NavigateVectorEnv(4, sc, action_type=action_type, wheel_speeds=True, sensor_guard=False)
    assert off.guard is None and on.guard is not None
    assert data_equivalence(on.reset(seed=7), off.reset(seed=7), exact=True)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(60):
        act = rng.uniform(-1, 1, on.action_space.shape).astype(np.float32)
        act[:, 0] = np.abs(act[:, 0])
        r1, r2 = on.step(act), off.step(act)
        assert data_equivalence(r1, r2, exact=True) and "sensor_fault" not in r1[4]
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended >= 4


def test_bad_arguments_give_one_line_typed_errors() -> None:
    with pytest.raises(InputError, match="sensor_guard: must be True or False") as e:
        NavigateVectorEnv(2, "default", sensor_guard="yes")  # type: ignore[arg-type]
    assert "\n" not in str(e.value)
    n = GUARD_MAX_ROBOT_BEAMS // 200 + 1  # default: 200 beams; raised before anything is allocated
    with pytest.raises(InputError, match="sensor_guard: .*exceed GUARD_MAX_ROBOT_BEAMS") as e:
        NavigateVectorEnv(n, "default", sensor_guard=True)
    assert "\n" not in str(e.value) and f"{n} envs x 200 beams" in str(e.value)
