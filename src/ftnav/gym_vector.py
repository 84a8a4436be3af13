"""A Gymnasium vector environment over the batched simulator: ``ftnav/Navigate-v0`` x N.

:class:`NavigateVectorEnv` is the vector entry point of ``ftnav/Navigate-v0``::

    envs = gymnasium.make_vec("ftnav/Navigate-v0", num_envs=256, vectorization_mode="vector_entry_point",
                              scenario="default")

It steps N copies of :class:`ftnav.gym.NavigateEnv`'s task with one
:class:`ftnav.sim.batch.BatchSimulator` step (numba kernels over all robots) instead of N Python
simulators. Spaces, actions, reward, seeding and infos are the single env's, batched:
observation ``"sectors"`` ``(N, n)`` (or ``"laser"`` ``(N, n_beams)`` with
``observation="laser"``) and ``"goal"`` ``(N, 2)`` ``[distance_m, bearing_rad]`` in the robot's
own estimated frame (plus ``"wheel_speeds"`` ``(N, 2)``), all float32; rewards ``(N,)``
float64; infos as Gymnasium's ``SyncVectorEnv`` builds them (one array per key, plus the
``_key`` masks).

Autoreset is Gymnasium 1.x's default **next-step** mode (``metadata["autoreset_mode"]``): the
step on which sub-env ``i`` terminates or truncates returns its last observation; the *next*
``step`` ignores its action, resets it (with the next seed from its own ``np_random``, as
``NavigateEnv.reset()`` does) and returns the first observation of the new episode with reward
0 and ``terminated = truncated = False``.

Same episodes: with the same seeds, ``NavigateVectorEnv(N, scenario)`` returns exactly what
``SyncVectorEnv([NavigateEnv(scenario)] * N)`` returns, step for step (a test compares them),
because the batched simulator equals the single one bit for bit. One difference: a run that
ends ``stuck`` (the loop's stuck window) is ``truncated`` here, while the single env reports
neither flag for it. On a scenario with injected sensor faults (the batched simulator injects
``frozen_laser`` only) the two agree when both have the sensor-fault guard (below) or neither.

Sensor-fault guard (``sensor_guard=True``; **off by default**, unlike ``NavigateEnv``): per
robot the single env's guard (:class:`ftnav.sim.batch_guard.BatchSensorGuard`, the
``SensorFaultGuard`` checks in one numba call per step). From the step whose observation shows
a fault, that robot's action is ignored and it is sent a stop; ``info["sensor_fault"]`` (the
cause) and ``info["sensor_fault_reason"]`` appear for it (object arrays, None and a False
``_sensor_fault`` mask for the others, as ``SyncVectorEnv`` batches them); once it is at rest
(or the guard's brake time passed) it ends ``truncated`` with ``info["outcome"] ==
"sensor_fault"``. The other robots are unaffected, and autoreset clears the robot's guard
history. Why off by default: the guard keeps each robot's last ``scan_window_periods + 1`` = 16
scans (float64 ranges and a bool no-return mask) plus the previous scan, about 152 bytes per
robot and beam: **228 MB at 4096 robots x 360 beams** (the guard's arrays, measured), more than
the batched simulator's own 201 MB at that size, and with the batched simulator's sensors the
only fault it can report on a fault-free scenario is a false alarm. ``sensor_guard=True`` with
more than :data:`GUARD_MAX_ROBOT_BEAMS` robots x beams (about 0.9 GB of history) is an
:class:`~ftnav.errors.InputError`. Fault-free episodes are bit for bit the same with the
guard on or off.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.diagnosis.sensor_faults import SensorFaultConfig
from ftnav.errors import InputError
from ftnav.gym import NavigateEnv, RewardConfig
from ftnav.scenario import Scenario, load_scenario
from ftnav.sim import batch_kernels as K
from ftnav.sim.batch import OUTCOME_NAMES, BatchSimulator
from ftnav.sim.batch_guard import BatchSensorGuard

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.utils import seeding
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError:  # pragma: no cover - ftnav.gym raised first
    raise

__all__ = ["NavigateVectorEnv", "OBSERVATIONS", "GUARD_MAX_ROBOT_BEAMS", "guard_history_bytes"]

OBSERVATIONS = ("sectors", "laser")
#: Largest ``num_envs x n_beams`` the sensor-fault guard accepts: about 0.9 GB of scan history
#: (:func:`guard_history_bytes`); 16,384 envs x 360 beams (5.9 million) still fit.
GUARD_MAX_ROBOT_BEAMS = 6_000_000


def guard_history_bytes(num_envs: int, n_beams: int) -> int:
    """Bytes of the sensor-fault guard's per-beam history for ``num_envs`` robots with
    ``n_beams`` beams: the scan ring ``(N, scan_window_periods + 1, n_beams)`` of float64 ranges
    and bool no-return flags, and the previous scan ``(N, n_beams)`` float64 (the guard's other
    arrays add about 3.5 kB per robot).

    >>> round(guard_history_bytes(4096, 360) / 1e6, 1)
    224.1
    """
    s = SensorFaultConfig().scan_window_periods + 1
    return int(num_envs) * int(n_beams) * (s * (8 + 1) + 8)


class NavigateVectorEnv(VectorEnv):  # type: ignore[misc]
    """N sub-environments of ``ftnav/Navigate-v0`` on the batched simulator (module docstring).

    Parameters
    ----------
    num_envs : int
    scenario : str, Path or Scenario
        As :class:`ftnav.gym.NavigateEnv` (one scenario for every sub-env).
    action_type, wheel_speeds, reward
        As :class:`ftnav.gym.NavigateEnv`.
    observation : {"sectors", "laser"}
        ``"sectors"`` is the single env's observation; ``"laser"`` replaces it with the whole
        scan ``(n_beams,)`` in ``[0, range_max_m]``.
    parallel : bool or None
        The batched simulator's kernels over numba's threads (None: for large N).
    sensor_guard : bool
        The single env's sensor-fault guard per robot (module docstring; off by default for its
        memory: 228 MB at 4096 envs x 360 beams). An :class:`~ftnav.errors.InputError` when not
        a bool, or when on with ``num_envs x n_beams`` above :data:`GUARD_MAX_ROBOT_BEAMS`.

    Examples
    --------
    >>> envs = NavigateVectorEnv(3, "default")
    >>> obs, info = envs.reset(seed=0)
    >>> obs["sectors"].shape, obs["goal"].shape
    ((3, 20), (3, 2))
    >>> obs, r, terminated, truncated, info = envs.step(np.tile(np.float32([1.0, 0.0]), (3, 1)))
    >>> r.round(3).tolist(), terminated.tolist()
    ([0.046, 0.045, 0.044], [False, False, False])
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario = "default",
        action_type: str = "twist",
        wheel_speeds: bool = False,
        reward: RewardConfig | None = None,
        observation: str = "sectors",
        parallel: bool | None = None,
        render_mode: str | None = None,
        sensor_guard: bool = False,
    ) -> None:
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        if render_mode is not None:
            raise ValueError("NavigateVectorEnv does not render; use NavigateEnv for frames")
        if not isinstance(sensor_guard, (bool, np.bool_)):
            raise InputError("NavigateVectorEnv", "sensor_guard", f"must be True or False, got {sensor_guard!r}")
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
        if sensor_guard and sc.laser is not None and int(num_envs) * sc.laser.n_beams > GUARD_MAX_ROBOT_BEAMS:
            nb = guard_history_bytes(int(num_envs), sc.laser.n_beams)
            raise InputError(sc.source, "sensor_guard",
                             f"{int(num_envs)} envs x {sc.laser.n_beams} beams exceed GUARD_MAX_ROBOT_BEAMS = "
                             f"{GUARD_MAX_ROBOT_BEAMS:,} (the guard's scan history would take {nb / 1e9:.1f} GB); "
                             "use fewer envs or beams, or sensor_guard=False")
        # the single env defines spaces, action scaling and the goal box
        self.template = NavigateEnv(sc, action_type, wheel_speeds, reward, record=False)
        self.scenario = sc
        self.num_envs = n = int(num_envs)
        self.observation = observation
        self.reward_config = self.template.reward_config
        obs_spaces = dict(self.template.observation_space.spaces)
        lz = sc.laser
        assert lz is not None
        if observation == "laser":
            del obs_spaces["sectors"]
            obs_spaces = {"laser": spaces.Box(0.0, np.float32(lz.range_max_m), (lz.n_beams,), np.float32),
                          **obs_spaces}
        self.single_observation_space = spaces.Dict(obs_spaces)
        self.single_action_space = self.template.action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.sim = BatchSimulator(sc, n=n, parallel=parallel)
        self._goal = np.ascontiguousarray(np.tile(sc.goal_xy_m.astype(float), (n, 1)))
        self._sub_rngs: list[np.random.Generator | None] = [None] * n
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._d_prev = np.zeros(n)
        self._ready = False
        self._range_min = np.full(n, lz.range_min_m)
        self._range_max = np.full(n, lz.range_max_m)
        self._sector_of = np.zeros(self.sim.angles.shape, dtype=np.int64)  # each beam's sector (fixed)
        K.sector_index(self.sim.angles, self.sim.n_beams, lz.n_sectors, lz.fov_rad, self._sector_of)
        self.sensor_guard = bool(sensor_guard)
        # the single env's guard per robot (SensorFaultGuard.for_scenario's thresholds)
        self.guard: BatchSensorGuard | None = BatchSensorGuard([sc] * n) if self.sensor_guard else None
        self._guard_ended = np.zeros(n, dtype=np.bool_)  # ended by the guard this step (outcome sensor_fault)

    # -- helpers -------------------------------------------------------------------------------
    def _distance_true(self) -> NDArray[np.float64]:
        p = self.sim.pose
        g = self._goal
        return np.array([math.hypot(a, b) for a, b in zip((p[:, 0] - g[:, 0]).tolist(), (p[:, 1] - g[:, 1]).tolist(),
                                                            strict=True)])

    def _observe(self) -> dict[str, NDArray[np.float32]]:
        sim = self.sim
        lz = self.scenario.laser
        assert lz is not None
        out: dict[str, NDArray[np.float32]] = {}
        if self.observation == "sectors":
            d = np.empty((self.num_envs, lz.n_sectors))
            K.sector_min_batch(sim.laser_ranges_m, self._sector_of, sim.n_beams, self._range_min, self._range_max,
                               lz.n_sectors, d)
            out["sectors"] = np.clip(d, 0.0, lz.range_max_m).astype(np.float32)
        else:
            out["laser"] = np.clip(sim.laser_ranges_m[:, : lz.n_beams], 0.0, lz.range_max_m).astype(np.float32)
        g = np.empty((self.num_envs, 2))
        K.goal_in_frame(sim.est_pose, self._goal, g)
        box = self.template._goal_box
        out["goal"] = np.clip(g.astype(np.float32), box.low, box.high)
        if self.template.wheel_speeds:
            wb = self.template._wheel_box
            assert wb is not None
            out["wheel_speeds"] = np.clip(sim.wheel_meas, -wb.high, wb.high).astype(np.float32)
        return out

    def _info(self, dist: NDArray[np.float64]) -> dict[str, Any]:
        n = self.num_envs
        outcome = np.full(n, None, dtype=object)
        outcome[:] = [OUTCOME_NAMES[c] for c in self.sim.outcome.tolist()]
        outcome[self._guard_ended] = "sensor_fault"
        info: dict[str, Any] = {
            "t_s": self.sim.t_s.copy(),
            "outcome": outcome,
            "sim_seed": self.sim.seeds.astype(int).copy(),
            "distance_to_goal_m": dist.copy(),
        }
        for k in list(info):
            info["_" + k] = np.ones(n, dtype=np.bool_)
        g = self.guard
        if g is not None and g.fault.any():  # the keys the single env adds for a robot with a fault
            has = g.fault != 0
            cause = np.full(n, None, dtype=object)
            text = np.full(n, None, dtype=object)
            for i in np.flatnonzero(has).tolist():
                cause[i] = g.cause(i)
                text[i] = g.report(i)
            info["sensor_fault"], info["_sensor_fault"] = cause, has.copy()
            info["sensor_fault_reason"], info["_sensor_fault_reason"] = text, has.copy()
        return info

    def _reset_envs(self, idx: NDArray[np.int64], seeds: list[int | None]) -> None:
        sim_seeds = []
        for i, s in zip(idx.tolist(), seeds, strict=True):
            if s is not None:
                self._sub_rngs[i], _ = seeding.np_random(int(s))
                sim_seeds.append(int(s))
            else:
                rng = self._sub_rngs[i]
                if rng is None:
                    rng, _ = seeding.np_random()
                    self._sub_rngs[i] = rng
                sim_seeds.append(int(rng.integers(0, 2**31 - 1)))
        self.sim.reset(sim_seeds, idx)
        self._guard_ended[idx] = False
        if self.guard is not None:  # a new episode: the guard forgets the robot's history
            self.guard.reset(idx)

    # -- Gymnasium API ---------------------------------------------------------------------------
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset every sub-env (or those of ``options["reset_mask"]``); ``seed`` an int (sub-env
        ``i`` gets ``seed + i``, as ``SyncVectorEnv``), a list of N seeds or None."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"need {n} seeds, got {len(seeds)}")
        mask = np.ones(n, dtype=np.bool_)
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError("options['reset_mask'] must be a (num_envs,) bool array with a True value")
        idx = np.flatnonzero(mask)
        self._reset_envs(idx, [seeds[i] for i in idx.tolist()])
        self._autoreset[idx] = False
        dist = self._distance_true()
        self._d_prev[idx] = dist[idx]
        self._ready = True
        return self._observe(), self._info(dist)

    def step(self, actions: Any) -> tuple[Any, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_],
                                           dict[str, Any]]:
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        n = self.num_envs
        tpl = self.template
        a = np.asarray(actions, dtype=float).reshape(n, -1)
        box = self.template.action_space
        a = np.clip(a, box.low, box.high)
        if tpl.action_type == "twist":
            v = tpl.v_max * a[:, 0]
            w = tpl.w_max * a[:, 1]
        else:
            v = np.full(n, tpl.v_max)
            w = tpl.v_max * tpl.kappa_max * a[:, 0]
        reset = self._autoreset.copy()
        go = ~reset
        g = self.guard
        if g is not None:  # the observation each action answers; a stop once it shows a fault
            stop = g.update(self.sim, go) & go
            if stop.any():
                v = np.where(stop, 0.0, v)
                w = np.where(stop, 0.0, w)
            g.commanded(v, w, np.flatnonzero(go))
        self.sim.step(v, w, go)
        ended_by_guard = np.zeros(n, dtype=np.bool_)
        if g is not None:  # at rest (or the brake time passed) after a fault: the episode ends
            for i in np.flatnonzero(go & (g.fault != 0) & ~self.sim.done).tolist():
                ended_by_guard[i] = g.done(i, float(self.sim.t_s[i]), self.sim.last_actual[i])
        self._guard_ended = ended_by_guard
        dist = self._distance_true()
        rc = self.reward_config
        reward = rc.progress_weight * (self._d_prev - dist) - rc.time_penalty
        oc = self.sim.outcome
        goal = oc == K.OUT_GOAL
        coll = oc == K.OUT_COLLISION
        reward = np.where(goal, reward + rc.goal_bonus, np.where(coll, reward - rc.collision_penalty, reward))
        terminated = (goal | coll) & go
        truncated = (((oc == K.OUT_TIMEOUT) | (oc == K.OUT_STUCK)) & go) | ended_by_guard
        self._d_prev[go] = dist[go]
        ridx = np.flatnonzero(reset)
        if ridx.size:
            self._reset_envs(ridx, [None] * ridx.size)
            dist = self._distance_true()
            self._d_prev[ridx] = dist[ridx]
            reward[ridx] = 0.0
        self._autoreset = terminated | truncated
        return self._observe(), reward.astype(np.float64), terminated, truncated, self._info(dist)

    def close_extras(self, **kwargs: Any) -> None:
        self.template.close()


def _register() -> None:
    """Make sure ``ftnav/Navigate-v0`` names this class as its vector entry point (``ftnav.gym``
    registers it; this covers a registry entry made before that line existed)."""
    from ftnav.gym import ENV_ID

    spec = gymnasium.registry.get(ENV_ID)
    if spec is not None and spec.vector_entry_point is None:
        spec.vector_entry_point = "ftnav.gym_vector:NavigateVectorEnv"


_register()
