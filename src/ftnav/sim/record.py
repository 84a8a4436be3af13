"""One recorder for every way of driving the simulator: :func:`ftnav.sim.loop.run`, the Gym
env and batch runs all log an episode with :class:`EpisodeRecorder` and describe it with
:func:`run_metadata`, so their logs have the same arrays and the same metadata.

A row of the log is one control step: :meth:`EpisodeRecorder.command` opens it with what the
robot sensed and what it was told (the pose at the *start* of the period), then
:meth:`EpisodeRecorder.stepped` closes it with the simulator's :class:`StepRecord` of that
period (or :meth:`EpisodeRecorder.stopped` when the run ended before moving). When the run
ends, :meth:`EpisodeRecorder.end` adds the final row: where the robot stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.control.base import Command, MapHistory, Observation, PlanHistory

__all__ = ["StepRecord", "EpisodeRecorder", "run_metadata", "record_histories"]


@dataclass(frozen=True, slots=True)
class StepRecord:
    """What happened during one control period (:meth:`ftnav.sim.loop.Simulator.step`).

    ``wheel_*_mps`` are ``(2,)`` ``(vL, vR)``: the navigator's nominal wheel commands, what the
    diagnoser sent on, and the mean actual wheel speed over the period; ``min_clearance_m`` is
    the true footprint clearance over the period; ``pose_true`` ``(3,)`` the true pose at its
    end. ``done`` with ``outcome`` and ``reason`` when the run ended in this period. A record is
    truthy when the run ended, so ``obs, done = sim.step(cmd)`` reads as it always did.
    """

    t_s: float
    pose_true: NDArray[np.float64]
    wheel_cmd_mps: NDArray[np.float64]
    wheel_sent_mps: NDArray[np.float64]
    wheel_actual_mps: NDArray[np.float64]
    min_clearance_m: float
    done: bool
    outcome: str = ""
    reason: str = ""

    def __bool__(self) -> bool:
        return self.done


class EpisodeRecorder:
    """Collects one episode's rows; :meth:`arrays` gives the log arrays of
    :class:`ftnav.sim.log.RunLog`.

    A key published on only some steps is filled with NaN (or "") on the others, so every array
    has one row per logged step. Telemetry dicts are kept whole (one append per step) and turned
    into one column per key only at the end. ``telemetry=False`` records no ``tel/...`` arrays.
    """

    def __init__(self, telemetry: bool = True) -> None:
        self.telemetry = telemetry
        self.n = 0  # rows started
        self.rows: dict[str, list[Any]] = {}
        self.at: dict[str, list[int]] = {}
        self.groups: dict[str, list[tuple[int, dict[str, Any]]]] = {}

    # -- the rows of a run ---------------------------------------------------------------------
    def command(self, obs: Observation, pose_true: NDArray[np.float64], cmd: Command,
                nav_telemetry: dict[str, Any] | None = None) -> None:
        """Open a row: the sensed state at the start of the period and the command for it."""
        self._sensed(obs, pose_true,
                     float(cmd.v_mps) if math.isfinite(cmd.v_mps) else 0.0,
                     float(cmd.w_radps) if math.isfinite(cmd.w_radps) else 0.0, cmd.mode)
        if self.telemetry and nav_telemetry is not None:
            self.add_group("tel/nav/", nav_telemetry)

    def stepped(self, step: StepRecord, diag_telemetry: dict[str, Any] | None = None) -> None:
        """Close the row with what the simulator did in the period."""
        self.add("wheel_cmd_mps", step.wheel_cmd_mps)
        self.add("wheel_sent_mps", step.wheel_sent_mps)
        self.add("wheel_actual_mps", step.wheel_actual_mps)
        self.add("min_clearance_m", step.min_clearance_m)
        self._diag(diag_telemetry)

    def stopped(self, clearance_m: float, diag_telemetry: dict[str, Any] | None = None) -> None:
        """Close the row of a period that was never driven (the navigator ended the run)."""
        for key in ("wheel_cmd_mps", "wheel_sent_mps", "wheel_actual_mps"):
            self.add(key, np.zeros(2))
        self.add("min_clearance_m", clearance_m)
        self._diag(diag_telemetry)

    def end(self, obs: Observation, pose_true: NDArray[np.float64], clearance_m: float) -> None:
        """The final row: where the robot ended (it carries the last published telemetry)."""
        self._sensed(obs, pose_true, 0.0, 0.0, "end")
        for key in ("wheel_cmd_mps", "wheel_sent_mps", "wheel_actual_mps"):
            self.add(key, np.zeros(2))
        self.add("min_clearance_m", clearance_m)
        self.repeat_last("tel/")

    def _sensed(self, obs: Observation, pose_true: NDArray[np.float64], v: float, w: float, mode: str) -> None:
        self.add("t_s", obs.t_s)
        self.add("pose_true", np.array(pose_true, dtype=float))
        self.add("pose_odom", obs.odom_pose)
        self.add("pose_est", obs.pose)
        self.add("cmd_v_mps", v)
        self.add("cmd_w_radps", w)
        self.add("mode", mode)
        self.add("wheel_meas_mps", obs.wheel_speeds_mps)
        if obs.laser is not None:
            self.add("laser_ranges_m", obs.laser.ranges_m)
        if obs.depth is not None:
            self.add("depth_m", obs.depth.depth_m)

    def _diag(self, diag_telemetry: dict[str, Any] | None) -> None:
        if self.telemetry and diag_telemetry is not None:
            self.add_group("tel/diag/", diag_telemetry)

    # -- columns -------------------------------------------------------------------------------
    def add_group(self, prefix: str, values: dict[str, Any]) -> None:
        """A whole telemetry dict for the current row, expanded into ``prefix + key`` arrays at
        the end (one append per step instead of one per key)."""
        if values:
            self.groups.setdefault(prefix, []).append((self.n - 1, dict(values)))

    def add(self, key: str, value: Any) -> None:
        """One value of column ``key`` for the current row (``"t_s"`` starts a new row)."""
        if key == "t_s":
            self.n += 1
        vals = self.rows.get(key)
        if vals is None:
            vals = self.rows[key] = []
            self.at[key] = []
        vals.append(value)
        self.at[key].append(self.n - 1)

    def repeat_last(self, prefix: str) -> None:
        """Copy the previous row's values of the columns under ``prefix`` into this row."""
        n = self.n
        for g, entries in self.groups.items():
            if g.startswith(prefix) and entries and entries[-1][0] == n - 2:
                entries.append((n - 1, entries[-1][1]))
        for k, vals in self.rows.items():
            if k.startswith(prefix) and vals and self.at[k][-1] == n - 2:
                vals.append(vals[-1])
                self.at[k].append(n - 1)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every column as an array with one row per logged step."""
        out: dict[str, np.ndarray] = {}
        for k, vals in self.rows.items():
            a = _stack(vals)
            if a is not None:
                out[k] = self._place(a, self.at[k])
        for prefix, entries in self.groups.items():
            first = entries[0][1].keys()
            uniform = all(d.keys() == first for _, d in entries)  # the usual case: same keys every step
            keys: dict[str, None] = dict.fromkeys(first)
            if not uniform:
                for _, d in entries:
                    keys.update(dict.fromkeys(d))
            all_rows = [row for row, _ in entries]
            for k in keys:
                if uniform or all(k in d for _, d in entries):
                    rows, vals = all_rows, [d[k] for _, d in entries]
                else:
                    rows = [row for row, d in entries if k in d]
                    vals = [d[k] for _, d in entries if k in d]
                a = _telemetry_column(vals)
                if a is not None:
                    out[prefix + k] = self._place(a, rows)
        return out

    def _place(self, a: np.ndarray, at: list[int]) -> np.ndarray:
        """``a`` (one entry per recorded row ``at``) as ``(n, ...)`` rows, NaN or "" elsewhere."""
        n = self.n
        rows = np.asarray(at)
        if a.shape[0] == n and np.array_equal(rows, np.arange(n)):
            return a
        full = np.full(
            (n,) + a.shape[1:],
            "" if a.dtype.kind in "US" else np.nan,
            dtype=a.dtype if a.dtype.kind in "US" else float,
        )
        ok = (rows >= 0) & (rows < n)
        full[rows[ok]] = a[ok]
        return full


def _stack(vals: list[Any]) -> np.ndarray | None:
    try:
        a = np.asarray(vals)
    except ValueError:
        a = None
    if a is None or a.dtype == object:
        try:
            return _pad([np.atleast_1d(np.asarray(v, dtype=float)) for v in vals])
        except (TypeError, ValueError):
            return np.asarray([str(v) for v in vals])
    return a


def _telemetry_column(vals: list[Any]) -> np.ndarray | None:
    """One telemetry key's values as an array: bools stay bool, numbers become float64,
    strings stay strings, array values are stacked (ragged ones NaN-padded)."""
    try:
        a = np.asarray(vals)
    except ValueError:
        a = None
    if a is not None and a.dtype != object:
        kind = a.dtype.kind
        if a.ndim > 1 and kind in "biuf":
            return a
        if a.ndim == 1:
            if kind == "b" or a.dtype == np.float64:
                return a
            if kind in "iuf":
                return a.astype(np.float64)
            if kind == "U" and all(isinstance(v, str) for v in vals):
                return a
    elif a is None and all(isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "biuf" for v in vals):
        return _pad(vals)  # ragged 1-D numeric arrays (e.g. one entry per gap)
    return _stack([_telemetry_value(v) for v in vals])


def _pad(rows: list[np.ndarray]) -> np.ndarray:
    """Rows of different lengths as one float ``(len(rows), longest)`` array, NaN-padded."""
    m = max((r.shape[0] for r in rows), default=0)
    out = np.full((len(rows), m), np.nan)
    if rows and all(r.ndim == 1 for r in rows):  # the usual case, in one assignment
        lengths = np.array([r.shape[0] for r in rows])
        out[np.arange(m) < lengths[:, None]] = np.concatenate(rows)
        return out
    for i, r in enumerate(rows):
        out[i, : r.shape[0]] = r.reshape(-1)[:m]
    return out


def _telemetry_value(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(v)
    if isinstance(v, str):
        return v
    return np.asarray(v)


def record_histories(navigator: Any, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """Store a navigator's sparse histories in ``arrays`` and return their metadata: its map
    snapshots (:class:`~ftnav.control.base.MapHistory`: ``maps_t_s (M,)``, ``maps (M, H, W)``
    int8) and its plans (:class:`~ftnav.control.base.PlanHistory`: ``plans_t_s (P,)``,
    ``plans/<i> (N, 2)`` m)."""
    meta: dict[str, Any] = {}
    if isinstance(navigator, MapHistory):
        hist = list(navigator.map_history())
        if hist:
            g0 = hist[0][1]
            same = [h for h in hist if h[1].data.shape == g0.data.shape]
            arrays["maps_t_s"] = np.array([h[0] for h in same], dtype=float)
            arrays["maps"] = np.stack([np.asarray(h[1].data, dtype=np.int8) for h in same])
            meta["map_grid"] = {"resolution_m": g0.resolution_m, "origin_xy_m": list(g0.origin_xy_m)}
    if isinstance(navigator, PlanHistory):
        plans = list(navigator.plan_history())
        arrays["plans_t_s"] = np.array([p[0] for p in plans], dtype=float)
        for i, (_, path) in enumerate(plans):
            arrays[f"plans/{i}"] = np.asarray(path, dtype=float).reshape(-1, 2)
    return meta


def _footprint_metadata(robot: Any) -> dict[str, Any]:
    """``{"footprint_m": [[x, y], ...]}`` for a polygon footprint, nothing for a circle (whose
    logs stay as they were)."""
    fp = getattr(robot, "footprint", None)
    return {} if fp is None or fp.is_circle else {"footprint_m": fp.points_m.tolist()}


def run_metadata(scenario: Any, navigator_name: str, seed: int, outcome: str, reason: str,
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The metadata of one run's log (what :class:`~ftnav.sim.log.RunLog` saves as JSON)."""
    m = scenario.model
    lz = scenario.laser
    return {
        "scenario": scenario.name,
        "source": scenario.source,
        "navigator": navigator_name,
        "seed": int(seed),
        "outcome": outcome,
        "reason": reason,
        "control_dt_s": m.control_dt_s,
        "physics_dt_s": m.physics_dt_s,
        "robot": {
            "name": scenario.robot.name,
            "radius_m": scenario.robot.radius_m,
            **_footprint_metadata(scenario.robot),
            "wheel_base_m": scenario.robot.wheel_base_m,
        },
        "goal_xy_m": scenario.goal_xy_m.tolist(),
        "goal_tolerance_m": m.goal_tolerance_m,
        "laser": None
        if lz is None
        else {
            "fov_rad": lz.fov_rad,
            "n_beams": lz.n_beams,
            "range_min_m": lz.range_min_m,
            "range_max_m": lz.range_max_m,
            "mount_x_m": lz.mount_x_m,
            "n_sectors": lz.n_sectors,
            "angles_rad": lz.angles_rad.tolist(),
        },
        "faults": [
            dict(
                onset_s=f.onset_s,
                bias_left_mps=f.bias_left_mps,
                bias_right_mps=f.bias_right_mps,
                gain_left=f.gain_left,
                gain_right=f.gain_right,
                end_s=None if math.isinf(f.end_s) else f.end_s,
            )
            for f in scenario.faults
        ],
        **(extra or {}),
    }
