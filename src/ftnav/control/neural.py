"""The paper's neural navigator (sections 2.2-2.3), navigator ``neural``.

The geometric gap navigator (:class:`ftnav.control.gap.GapNavigator`) runs every step and
provides the geometry: the 20 sector distances, ``gamma_ref``, the selected ``gamma_desired``
and its proposed turning radius ``r_c``. The diagonal recurrent network
(:class:`ftnav.control.drnn.DRNN`) maps those to a signed curvature ``kappa`` (1/m); a safety
shield clamps it into the set of arcs that stay clear of the C-obstacles the geometric layer
computed (:func:`shield_curvature`); the robot drives ``v`` from the gap navigator's speed rule
and ``w = v * kappa``. The network is used only in the gap navigator's arc modes (``gap``,
``straight_to_goal``); when it escapes (no free sector, goal behind), follows a boundary, turns
in place or has reached the goal, its command is used unchanged.

Phase 2 (optional, ``NeuralConfig.online``): every step, before the new forward pass, the
weights are updated with the previous step's output and the position now reached (the robot's
own pose estimate, never the ground truth) by the paper's eqs. 12-16 with the learning-rate
bound of eq. 28 (:class:`ftnav.control.drnn.OnlineLearner`). See docs/neural_navigator.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ftnav.config import ConfigError, config_dataclass
from ftnav.control.base import Command, NavContext, Observation
from ftnav.control.drnn import (
    DRNN,
    KAPPA_MAX_1PM,
    N_INPUTS,
    N_SECTORS,
    SENSITIVITY_MODES,
    OnlineConfig,
    OnlineLearner,
    OnlineRecord,
    build_input,
    radius_to_curvature,
)
from ftnav.control.gap import GapConfig, GapNavigator, safe_curvature_interval
from ftnav.errors import InputError
from ftnav.robot.wheel_limits import scale_to_wheel_limit
from ftnav.sensors.types import LaserScan, SectorScan

__all__ = [
    "DEFAULT_WEIGHTS",
    "NeuralConfig",
    "NeuralNavigator",
    "ShieldResult",
    "beam_points",
    "default_weights_path",
    "phase1_weights_path",
    "load_network",
    "shield_curvature",
]

DEFAULT_WEIGHTS = "drnn_default.npz"
"""File name of the packaged default weights in ``ftnav/data``."""
PHASE1_SUFFIX = "_phase1"
"""``ftnav train drnn`` also writes the network before phase 2 as ``<stem>_phase1.npz``."""

_ARC_MODES = ("gap", "straight_to_goal")
"""Gap navigator modes in which the network chooses the arc; in every other mode (escape,
boundary following, goal reached, ...) the gap navigator's command is used unchanged."""


def default_weights_path() -> Path:
    """Path of the packaged default weights (``ftnav/data/drnn_default.npz``).

    >>> default_weights_path().name
    'drnn_default.npz'
    """
    return Path(str(resources.files("ftnav") / "data" / DEFAULT_WEIGHTS))


def phase1_weights_path(weights_path: str | os.PathLike[str] | None = None) -> Path:
    """The phase-1 (offline only) weights written beside ``weights_path`` (default: the packaged
    weights), ``<stem>_phase1.npz``: the network before any online learning, from which the
    learning curves start (docs/neural_navigator.md).

    >>> phase1_weights_path().name
    'drnn_default_phase1.npz'
    """
    p = default_weights_path() if weights_path is None else Path(weights_path)
    return p.with_name(p.stem + PHASE1_SUFFIX + p.suffix)


def load_network(weights_path: str | os.PathLike[str] | None = None) -> DRNN:
    """Load a weight file, or the packaged default when ``weights_path`` is None.

    Raises :class:`ftnav.errors.InputError` when the file is missing or malformed, or when
    the network does not take the navigator's 23 inputs.

    >>> net = load_network()
    >>> net.config.n_inputs
    23
    """
    path = default_weights_path() if weights_path is None else Path(weights_path)
    if weights_path is None and not path.is_file():
        raise InputError(str(path), "", "packaged DRNN weights missing; make them with "
                         "`ftnav train drnn --seed 0 --out src/ftnav/data/drnn_default.npz`")
    net = DRNN.load(path)
    if net.config.n_inputs != N_INPUTS:
        raise InputError(str(path), "metadata.architecture.n_inputs",
                         f"the neural navigator needs {N_INPUTS} inputs, got {net.config.n_inputs}")
    return net


# ----------------------------------------------------------------------------- safety shield


def beam_points(scan: LaserScan) -> SectorScan:
    """Every valid return of ``scan`` as a one-beam "sector" (for the shield's obstacle points).

    Valid: finite, ``>= range_min_m`` and not a no-return beam. Each sector distance of the
    gap navigator is one of these returns, so the points are a superset of the sector points.

    >>> from ftnav.sensors.types import LaserScan
    >>> sc = LaserScan(np.array([0.4, 4.0, np.nan]), np.array([-0.1, 0.0, 0.1]),
    ...                np.array([False, True, False]), 0.02, 4.0, 0.175)
    >>> beam_points(sc).valid.tolist()
    [True, False, False]
    """
    r = np.asarray(scan.ranges_m, dtype=float)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= scan.range_min_m) & ~np.asarray(scan.no_return, bool)
    return SectorScan(np.where(valid, r, scan.range_max_m), np.asarray(scan.angles_rad, float),
                      valid, scan.range_max_m, scan.mount_x_m)


@dataclass(frozen=True, slots=True)
class ShieldResult:
    """Outcome of :func:`shield_curvature`.

    ``kappa_1pm`` is the curvature to drive (NaN when no forward arc is safe), ``active`` is
    True when it differs from the proposal, ``lo_1pm``/``hi_1pm`` bound the safe run it lies in
    (NaN when none), ``clearance_m`` is the exact clearance of the returned arc (NaN when none).
    """

    kappa_1pm: float
    active: bool
    any_safe: bool
    lo_1pm: float
    hi_1pm: float
    clearance_m: float


def shield_curvature(
    kappa_1pm: float,
    sectors: SectorScan,
    robot_radius_m: float,
    gap_config: GapConfig | None = None,
    lookahead_m: float | None = None,
    clearance_min_m: float = 0.0,
    kappa_max_1pm: float = KAPPA_MAX_1PM,
    n_grid: int = 161,
    extra_1pm: tuple[float, ...] = (),
) -> ShieldResult:
    """Clamp a proposed curvature to the arcs that stay clear of the C-obstacles (a pure function).

    The geometric layer's :func:`ftnav.control.gap.safe_curvature_interval` is evaluated on a
    grid of ``n_grid`` curvatures over ``+-kappa_max_1pm`` to which the proposal itself and
    ``extra_1pm`` (e.g. the geometric curvature) are added, so the proposal's own arc is checked
    exactly, not interpolated. A safe proposal is returned unchanged; an unsafe one moves to the
    nearest end of the nearest safe run, a grid curvature whose arc was itself checked. Every
    returned curvature therefore has an arc whose clearance (over ``lookahead_m``, default the
    gap config's ``r_safe_m``) exceeds ``clearance_min_m``. When no arc is safe the result is
    NaN and the caller must not drive an arc.

    >>> d = np.full(20, 4.0); d[9] = d[10] = 0.3
    >>> b = np.deg2rad(np.arange(-95.0, 96.0, 10.0))
    >>> s = SectorScan(d, b, np.ones(20, bool), 4.0, 0.175)
    >>> r = shield_curvature(0.0, s, 0.175)
    >>> r.active, r.kappa_1pm > 0 or r.kappa_1pm < 0, r.clearance_m > 0
    (True, True, True)
    >>> shield_curvature(12.0, s, 0.175).active
    False
    """
    k0 = float(kappa_1pm)
    if not math.isfinite(k0):
        raise InputError("shield_curvature", "kappa_1pm", f"must be finite, got {k0}")
    grid = np.linspace(-kappa_max_1pm, kappa_max_1pm, n_grid)
    extras = [k0, *(float(e) for e in extra_1pm if math.isfinite(float(e)))]
    grid = np.unique(np.concatenate([grid, np.asarray(extras, dtype=float)]))
    ci = safe_curvature_interval(sectors, robot_radius_m, gap_config, grid, lookahead_m,
                                 clearance_min_m)
    if not ci.any_safe:
        nan = float("nan")
        return ShieldResult(nan, True, False, nan, nan, nan)
    j0 = int(np.searchsorted(ci.kappa_radpm, k0))
    if ci.safe[j0]:
        lo, hi = ci.interval(k0)
        return ShieldResult(k0, False, True, lo, hi, float(ci.clearance_m[j0]))
    k = ci.clamp(k0)  # k0 is in no safe run: this is a safe run's end, a checked grid value
    j = int(np.argmin(np.abs(ci.kappa_radpm - k)))
    lo, hi = ci.interval(k)
    return ShieldResult(float(ci.kappa_radpm[j]), True, True, lo, hi, float(ci.clearance_m[j]))


# ----------------------------------------------------------------------------- navigator


@config_dataclass
class NeuralConfig:
    """Parameters of the neural navigator.

    Attributes
    ----------
    weights_path : str or None
        DRNN weight file (``.npz``); None = the packaged default ``ftnav/data/drnn_default.npz``.
    online : bool
        Phase 2: update the weights while driving (eqs. 12-16, 28).
    online_fraction : float
        ``eta = online_fraction * min(eta_bound, online_eta_cap)``, in ``(0, 1]``.
    online_eta_cap : float
        Upper cap of the learning rate (see :class:`ftnav.control.drnn.OnlineConfig`).
    online_quadratic_guard : bool
        Also cap eta by the sign model's exact bound (off = the paper's eq. 28 only).
    online_sensitivity : {"arc", "arc_sign", "samples"}
        How ``J_x``, ``J_y`` of eqs. 13-15 are estimated (:data:`ftnav.control.drnn.
        SENSITIVITY_MODES`): ``"samples"`` is the paper's ``sign(Delta x / Delta kappa)`` from
        successive samples; the default ``"arc"`` is the derivative of the step's arc end point
        with respect to the curvature, divided by ``s^2/2`` (see docs/neural_navigator.md for
        why: on the random suite the sample signs lengthened the paths and made learning
        diverge over repeated episodes).
    online_output_step_max : float
        Cap (1/m) on how much one update changes this step's output to first order (a further
        cap of eta below eq. 28's bound); ``inf`` = off.
    carry_weights : bool
        Keep the (online-updated) weights across ``reset`` calls instead of reloading the file:
        repeated episodes then continue learning (the learning curve).
    shield : bool
        Clamp the network's curvature to the safe arcs (:func:`shield_curvature`).
    shield_lookahead_m : float or None
        Arc length checked by the shield (m); None = ``gap.r_safe_m``.
    shield_clearance_m : float
        Clearance an arc needs beyond the C-obstacle boundary to count as safe (m). The discs
        of one nearest point per 10 deg sector under-cover a real obstacle between the points,
        and the laser is noisy: with 0 the shield let an arc hug the disc boundary into a wall.
    shield_memory_s : float
        The shield also checks the obstacle points of the scans of the last ``shield_memory_s``
        seconds (kept in the odometry frame of the pose estimate and moved into the current
        robot frame), 0 = off. The laser sits at the front edge with a 200 deg field of view, so
        an obstacle beside the robot's centre is out of view; an output pushed against the
        shield turned into such obstacles without memory.
    shield_grid_n : int
        Curvatures on the shield's grid over ``+-kappa_max_1pm``.
    shield_points : {"beams", "sectors"}
        Obstacle points the shield checks arcs against: every valid laser return (``"beams"``,
        the default: a superset of the sector points, so an arc safe for it is safe for the
        geometric layer's C-obstacles too) or only the 20 sector points (``"sectors"``, one
        nearest return per 10 deg, which leaves the sides of an obstacle between the points
        uncovered: with it, outputs pushed against the shield drove into rectangles' corners).
    kappa_max_1pm : float
        Bound on ``|kappa|`` (1/m) for the network input and the shield grid.
    input_range_m : float or None
        The network reads the 20 sector distances at most this far (m); None = as measured.
        The training data come from the default 4 m laser, so a longer-range laser (BARN's 30 m)
        would feed it distances it never saw (a 30 m reading is 32 standard deviations out);
        beyond 4 m the network reads "free up to the range it knows". Within 4 m nothing
        changes (the paper's and the random suite's lasers reach 4 m). The geometric layer and
        the shield still use the measured ranges.
    gap : GapConfig or dict
        The wrapped geometric navigator (a dict is turned into a :class:`GapConfig`).
    """

    weights_path: str | Path | None = None
    online: bool = False
    online_fraction: float = 0.5
    online_eta_cap: float = 0.05
    online_quadratic_guard: bool = False
    online_sensitivity: Literal["samples", "arc_sign", "arc"] = "arc"
    online_output_step_max: float = 0.5
    carry_weights: bool = False
    shield: bool = True
    shield_lookahead_m: float | None = None
    shield_clearance_m: float = 0.02
    shield_grid_n: int = 161
    shield_points: Literal["beams", "sectors"] = "beams"
    shield_memory_s: float = 3.0
    kappa_max_1pm: float = KAPPA_MAX_1PM
    input_range_m: float | None = 4.0
    gap: GapConfig = field(default_factory=GapConfig)

    def __post_init__(self) -> None:
        def bad(name: str, reason: str) -> ConfigError:
            return ConfigError("NeuralConfig", name, reason)

        if isinstance(self.gap, dict):
            object.__setattr__(self, "gap", GapConfig(**self.gap))
        elif not isinstance(self.gap, GapConfig):
            raise bad("gap", f"must be a GapConfig or a mapping, got {type(self.gap).__name__}")
        if self.weights_path is not None and not isinstance(self.weights_path, (str, os.PathLike)):
            raise bad("weights_path", "must be a path or None")
        if not 0 < self.online_fraction <= 1:
            raise bad("online_fraction", f"must be in (0, 1], got {self.online_fraction}")
        if not (math.isfinite(self.online_eta_cap) and self.online_eta_cap > 0):
            raise bad("online_eta_cap", f"must be finite and > 0, got {self.online_eta_cap}")
        if self.shield_lookahead_m is not None and not (
                math.isfinite(self.shield_lookahead_m) and self.shield_lookahead_m > 0):
            raise bad("shield_lookahead_m", f"must be > 0 or None, got {self.shield_lookahead_m}")
        if not (math.isfinite(self.shield_clearance_m) and self.shield_clearance_m >= 0):
            raise bad("shield_clearance_m", f"must be finite and >= 0, got "
                      f"{self.shield_clearance_m}")
        if not (math.isfinite(self.shield_memory_s) and self.shield_memory_s >= 0):
            raise bad("shield_memory_s", f"must be finite and >= 0, got {self.shield_memory_s}")
        if self.shield_points not in ("beams", "sectors"):
            raise bad("shield_points", f"must be 'beams' or 'sectors', got {self.shield_points!r}")
        if self.shield_grid_n < 3:
            raise bad("shield_grid_n", f"must be >= 3, got {self.shield_grid_n}")
        if not (math.isfinite(self.kappa_max_1pm) and self.kappa_max_1pm > 0):
            raise bad("kappa_max_1pm", f"must be finite and > 0, got {self.kappa_max_1pm}")
        if self.input_range_m is not None and not (math.isfinite(self.input_range_m) and self.input_range_m > 0):
            raise bad("input_range_m", f"must be > 0 or None, got {self.input_range_m}")
        if self.online_sensitivity not in SENSITIVITY_MODES:
            raise bad("online_sensitivity", f"must be one of {SENSITIVITY_MODES}, got "
                      f"{self.online_sensitivity!r}")
        if not self.online_output_step_max > 0:
            raise bad("online_output_step_max", f"must be > 0, got {self.online_output_step_max}")
        if self.gap.n_sectors not in (None, N_SECTORS):
            raise bad("gap.n_sectors", f"the network takes {N_SECTORS} sectors")

    @property
    def online_config(self) -> OnlineConfig:
        try:
            return OnlineConfig(self.online_fraction, self.online_eta_cap,
                                self.online_quadratic_guard, self.online_sensitivity,
                                self.online_output_step_max)
        except ValueError as exc:
            raise InputError("NeuralConfig", "online", str(exc)) from None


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

    def _speed(self, l_min_m: float) -> float:
        """The gap navigator's speed rule (its ``v_mps``, optional speed modulation)."""
        assert self.gap_ is not None
        g, cfg = self.gap_.geometry, self.config.gap
        v = g.v
        if cfg.speed_modulation:
            span = max(g.slow_down - cfg.d_safe2_m, 1e-9)
            frac = (l_min_m - cfg.d_safe2_m) / span
            v *= min(max(frac, cfg.v_min_frac), 1.0)
        return v

    def _limit(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, w)`` together so both wheels stay within their limit (same curvature)."""
        assert self.gap_ is not None
        g = self.gap_.geometry
        return scale_to_wheel_limit(v, w, g.half_base, g.v_wheel_max)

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
                v = min(self._speed(frame.L_min_m), gap.brake_cap(obs.laser))
                v, w = self._limit(v, v * kappa_cmd)
                mode = "neural_shielded" if shield_active else "neural"
                fp_shield = gap.shield_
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
