"""The neural navigator ``neural`` (:class:`NeuralNavigator`): the gap navigator's frame, the
DRNN's curvature, the shields, the optional online learning."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.control.base import Command, NavContext, Observation
from ftnav.control.gap import GapNavigator
from ftnav.control.neural.config import NeuralConfig
from ftnav.control.neural.network import DRNN, N_SECTORS, build_input, radius_to_curvature
from ftnav.control.neural.online import OnlineLearner, OnlineRecord
from ftnav.control.neural.shield import beam_points, shield_curvature
from ftnav.control.neural.weights import load_network
from ftnav.errors import InputError
from ftnav.sensors.types import SectorScan

__all__ = ["NeuralNavigator"]

_ARC_MODES = ("gap", "straight_to_goal")
"""Gap navigator modes in which the network chooses the arc; in every other mode (escape,
boundary following, goal reached, ...) the gap navigator's command is used unchanged."""


_NAN = float("nan")


def _nan_record() -> dict[str, float]:
    return {"eta": _NAN, "eta_bound": _NAN, "V": _NAN, "dV_lin": _NAN, "online_update": False,
            "online_drive_m": _NAN}


@dataclass
class NeuralNavigator:
    """Navigator ``neural``: the gap navigator's geometry, a DRNN's curvature, a safety shield.

    State: the wrapped ``gap_`` navigator, the network ``net_`` (loaded at the first ``reset``,
    reloaded at every ``reset`` unless ``carry_weights``), the online learner ``learner_``
    and the previous network step ``(kappa, dkappa/dW)`` for the online update. ``telemetry``
    holds the gap navigator's signals of the step plus ``gap_mode``, ``nn_active``,
    ``kappa_geo_1pm``, ``kappa_nn_1pm``, ``kappa_cmd_1pm``, ``shield_active``,
    ``shield_no_safe``, ``safe_lo_1pm``, ``safe_hi_1pm``, ``shield_clearance_m`` and the online
    learning record ``eta``, ``eta_bound``, ``V`` (m^2), ``dV_lin``, ``online_update``
    (NaN / False where a signal does not apply).

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig, LaserScan
    >>> lc = LaserConfig(mount_x_m=0.175)
    >>> ctx = NavContext(preset("paper"), lc, None, 0.1, np.array([[1.5, 0.3]]), 0.1,
    ...                  np.zeros(3), 0.3)
    >>> nav = NeuralNavigator()
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> scan = LaserScan(np.full(lc.n_beams, 4.0), lc.angles_rad, np.ones(lc.n_beams, bool),
    ...                  0.02, 4.0, 0.175)
    >>> cmd = nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan))
    >>> cmd.mode, cmd.v_mps > 0, bool(nav.telemetry["nn_active"])
    ('neural', True, True)
    """

    config: NeuralConfig = field(default_factory=NeuralConfig)
    telemetry: dict[str, Any] = field(default_factory=dict)

    gap_: GapNavigator | None = field(default=None, init=False, repr=False)
    net_: DRNN | None = field(default=None, init=False, repr=False)
    learner_: OnlineLearner | None = field(default=None, init=False, repr=False)
    context_: NavContext | None = field(default=None, init=False, repr=False)
    prev_kappa_: float | None = field(default=None, init=False)
    prev_grad_: NDArray[np.float64] | None = field(default=None, init=False, repr=False)
    prev_target_: NDArray[np.float64] | None = field(default=None, init=False, repr=False)
    memory_: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list, init=False,
                                                              repr=False)

    @property
    def online_records(self) -> list[OnlineRecord]:
        """The online learner's records of the current episode (empty when offline)."""
        return [] if self.learner_ is None else list(self.learner_.records_)

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Start a run: reset the gap navigator, (re)load the network, zero its state."""
        cfg = self.config
        self.gap_ = GapNavigator(cfg.gap)
        self.gap_.reset(context, rng)
        n = self.gap_.geometry.n
        if n != N_SECTORS:
            raise InputError("NavContext", "laser.n_sectors", f"the network takes {N_SECTORS} sectors, got {n}")
        if self.net_ is None or not cfg.carry_weights:
            self.net_ = load_network(cfg.weights_path)
        self.net_.reset_state()
        self.learner_ = OnlineLearner(cfg.online_config) if cfg.online else None
        self.context_ = context
        self.prev_kappa_ = None
        self.prev_grad_ = None
        self.prev_target_ = None
        self.memory_ = []
        self.telemetry = {}

    def _with_memory(self, sec: SectorScan, t_s: float, pose: NDArray[np.float64]) -> SectorScan:
        """``sec`` plus the remembered points of the last ``shield_memory_s`` seconds.

        The current points near the robot (within the shield's reach) are stored in the frame
        of the pose estimate; the remembered ones are moved into the current sensor frame and
        appended as extra one-point "sectors" (valid, at their distance and bearing).
        """
        cfg = self.config
        look = cfg.gap.r_safe_m if cfg.shield_lookahead_m is None else cfg.shield_lookahead_m
        assert self.context_ is not None
        reach = look + 2.0 * (self.context_.robot.radius_m + cfg.gap.margin_m)
        d = np.asarray(sec.distances_m, dtype=float)
        b = np.asarray(sec.bearings_rad, dtype=float)
        m = sec.mount_x_m
        keep = np.asarray(sec.valid, bool) & np.isfinite(d) & (d <= reach + abs(m))
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        c, s_ = math.cos(th), math.sin(th)
        lx, ly = m + d[keep] * np.cos(b[keep]), d[keep] * np.sin(b[keep])  # robot frame
        self.memory_ = [(t, p) for t, p in self.memory_ if t_s - t <= cfg.shield_memory_s]
        old = [p for _, p in self.memory_]
        self.memory_.append((t_s, np.column_stack([x + c * lx - s_ * ly, y + s_ * lx + c * ly])))
        if not old:
            return sec
        w = np.concatenate(old)
        dx, dy = w[:, 0] - x, w[:, 1] - y
        rx, ry = c * dx + s_ * dy - m, -s_ * dx + c * dy  # sensor frame
        dm, bm = np.hypot(rx, ry), np.arctan2(ry, rx)
        # only what the laser cannot see now (inside its field of view it is measured again),
        # thinned to one point per 1 cm cell
        fov_half = float(np.max(np.abs(b))) if b.size else math.pi
        near = (dm <= reach + abs(m)) & (np.abs(bm) > fov_half)
        if not near.any():
            return sec
        cells = np.unique(np.round(np.column_stack([rx[near], ry[near]]) / 0.01), axis=0) * 0.01
        dm, bm = np.hypot(cells[:, 0], cells[:, 1]), np.arctan2(cells[:, 1], cells[:, 0])
        return SectorScan(np.concatenate([d, dm]), np.concatenate([b, bm]),
                          np.concatenate([np.asarray(sec.valid, bool), np.ones(dm.size, bool)]),
                          sec.range_max_m, m)

    def _forget_previous(self) -> None:
        self.prev_kappa_ = None
        self.prev_grad_ = None
        if self.learner_ is not None:
            self.learner_.forget()

    def step(self, obs: Observation) -> Command:
        """One control step: gap geometry -> DRNN curvature -> shield -> ``(v, v * kappa)``."""
        gap, net, ctx = self.gap_, self.net_, self.context_
        if gap is None or net is None or ctx is None:
            raise InputError("NeuralNavigator", "reset", "step() called before reset()")
        cfg = self.config
        cmd_gap = gap.step(obs)
        tel = dict(gap.telemetry)
        frame = gap.frame_
        if frame is None:  # the gap navigator's safe stop on hostile input: pass it through
            self._forget_previous()
            self.telemetry = dict(tel, nn_active=False)
            return cmd_gap
        gap_mode = frame.mode
        r_c = frame.r_c_m
        target = np.asarray(ctx.waypoints_xy_m[frame.waypoint_index], dtype=float)
        pose = np.asarray(obs.pose, dtype=float)

        # phase 2: learn from the previous network step and the position it led to
        online = _nan_record()
        if (self.learner_ is not None and self.prev_kappa_ is not None
                and self.prev_grad_ is not None and self.prev_target_ is not None):
            rec = self.learner_.step(net, pose[:2], self.prev_target_, self.prev_kappa_,
                                     self.prev_grad_, float(pose[2]))
            online = {"eta": rec.eta, "eta_bound": rec.eta_bound, "V": rec.V,
                      "dV_lin": rec.dV_lin, "online_update": rec.update_norm > 0.0,
                      "online_drive_m": rec.drive}

        # escape, following, goal reached, turn in place: the gap navigator's command as it is
        defer = gap_mode not in _ARC_MODES or math.isnan(r_c) or cmd_gap.v_mps == 0.0
        kappa_geo = radius_to_curvature(r_c, cfg.kappa_max_1pm) if not math.isnan(r_c) else _NAN
        kappa_nn = kappa_cmd = lo = hi = clear = _NAN
        shield_active = no_safe = False
        if defer:
            cmd = cmd_gap
            self._forget_previous()
        else:
            d_in = np.asarray(frame.sector_d_m, dtype=float)
            if cfg.input_range_m is not None:
                d_in = np.minimum(d_in, cfg.input_range_m)
            u = build_input(d_in, float(frame.dist_to_waypoint_m),
                            frame.gamma_ref_rad, kappa_geo, cfg.kappa_max_1pm)
            kappa_nn = net.forward(u)
            grad = net.gradient()
            kappa_cmd = float(np.clip(kappa_nn, -cfg.kappa_max_1pm, cfg.kappa_max_1pm))
            shield_active = kappa_cmd != kappa_nn
            if cfg.shield:
                if cfg.shield_points == "beams" and obs.laser is not None:
                    sec = beam_points(obs.laser)
                else:
                    sec = SectorScan(np.asarray(frame.sector_d_m, float),
                                     np.asarray(frame.sector_bearing_rad, float),
                                     np.asarray(frame.sector_valid, bool), obs.laser.range_max_m
                                     if obs.laser is not None else 4.0,
                                     obs.laser.mount_x_m if obs.laser is not None else 0.0)
                if cfg.shield_memory_s > 0:
                    sec = self._with_memory(sec, float(obs.t_s), pose)
                sh = shield_curvature(kappa_cmd, sec, ctx.robot.radius_m, cfg.gap,
                                      cfg.shield_lookahead_m, cfg.shield_clearance_m,
                                      cfg.kappa_max_1pm, cfg.shield_grid_n, (kappa_geo,))
                lo, hi, clear = sh.lo_1pm, sh.hi_1pm, sh.clearance_m
                no_safe = not sh.any_safe
                shield_active = shield_active or sh.active
                kappa_cmd = sh.kappa_1pm
            if no_safe:
                # no forward arc is clear over the look-ahead: the geometric layer decides
                cmd = cmd_gap
                self._forget_previous()
            else:
                # the gap navigator's speed rule and braking cap of this step, on the network's arc
                v = min(frame.v_rule_mps, frame.brake_cap_mps)
                v, w = gap.wheel_limit(v, v * kappa_cmd)
                mode = "neural_shielded" if shield_active else "neural"
                fp_shield = gap.footprint_shield
                if fp_shield is not None:
                    # the footprint shield (gap navigator's brake_mode "shield"): the network's arc,
                    # slower where needed; where no forward speed on it is safe, the geometric
                    # layer's (already shielded) command, which turns in place toward its direction
                    verdict = fp_shield.filter(v, w)
                    if verdict.v_mps <= 0.0 and v > 0.0:
                        verdict = fp_shield.filter(cmd_gap.v_mps, cmd_gap.w_radps)
                        mode = "neural_footprint_gap"
                    elif verdict.active:
                        mode = "neural_footprint"
                    v, w = verdict.v_mps, verdict.w_radps
                cmd = Command(float(v), float(w), mode)
                # a clamped output does not depend on the weights: its gradient is 0
                self.prev_kappa_ = kappa_cmd
                self.prev_grad_ = np.zeros_like(grad) if shield_active else grad
                self.prev_target_ = target

        tel.update({
            "mode": cmd.mode,
            "gap_mode": gap_mode,
            "nn_active": not defer and not no_safe,
            "kappa_geo_1pm": kappa_geo,
            "kappa_nn_1pm": kappa_nn,
            "kappa_cmd_1pm": kappa_cmd,
            "shield_active": bool(shield_active),
            "shield_no_safe": bool(no_safe),
            "safe_lo_1pm": lo,
            "safe_hi_1pm": hi,
            "shield_clearance_m": clear,
            **online,
        })
        self.telemetry = tel
        return cmd
