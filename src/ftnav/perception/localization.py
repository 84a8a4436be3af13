"""Localization components: where the robot is, from its own observations.

A localizer has one main method, ``update(obs, mapper, spinning) -> pose (3,)``: the pose
estimate ``[x_m, y_m, theta_rad]`` for this control step. :class:`OdometryLocalizer` is the
robot's dead reckoning (``Observation.pose``, the thesis' choice); :class:`ParticleFilterLocalizer`
runs a :class:`~ftnav.perception.particle_filter.ParticleFilter` on the pure wheel odometry and
the laser or depth readings, weighed against the robot's own map (``"pf"``, SLAM-like) or a
known map (``"pf_known_map"``, AMCL-like). The planned navigator holds one
(:func:`make_localizer`).
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ftnav.config import NonNegFloat, PosFloat, PosInt, config_dataclass
from ftnav.errors import InputError
from ftnav.geometry import angle_diff
from ftnav.perception.occupancy import OccupancyMapper, depth_row_rays
from ftnav.world.grid import disk_offsets

__all__ = ["LocalizerConfig", "OdometryLocalizer", "ParticleFilterLocalizer", "make_localizer"]

_SRC = "navigator planned"


@config_dataclass
class LocalizerConfig:
    """Where the robot is: the planned navigator's ``localization`` (nested in
    :class:`~ftnav.control.planned.PlannedConfig`; the former flat ``pf_*`` keys map onto it).

    Attributes
    ----------
    mode : {"odometry", "pf", "pf_known_map"}
        ``odometry``: the robot's dead reckoning; ``pf``: a particle filter on the robot's own
        map (SLAM-like); ``pf_known_map``: on the scenario's known map (AMCL-like).
    n_particles : int
    sensor : {"auto", "laser", "depth"}
        Readings the filter weighs with; ``auto`` = the laser when present, else the depth row.
    alphas : (4,) tuple
        Odometry motion noise (see :class:`~ftnav.perception.particle_filter.ParticleFilterConfig`).
    sigma_hit_m, max_beams :
        Likelihood-field width (m) and beams per update.
    init_spread : (3,) tuple
        Standard deviations of the initial cloud around the start pose (m, m, rad).
    update_min_d_m, update_min_a_rad : float
        Motion since the last filter update that triggers the next one.
    map_period_s : float
        Minimum time between recomputations of the likelihood field from the map (s).
    gate_m : float
        In ``"pf"`` mode only beams ending within this distance of an obstacle already in the
        map weigh the particles (m); see :meth:`ParticleFilterLocalizer.gate_beams`.
    min_beams : int
        Fewer usable beams than this skip the update (the filter only predicts).
    parallel : bool
        Score particles in a numba parallel region (worth it only for thousands of particles;
        a few hundred score faster serially, and a busy machine can stall a parallel region).
    map_resolution_m : float
        The resolution of the map the gate looks up (m); the planned navigator sets its own
        ``map_resolution_m`` here (a scenario does not set it in ``localization``).
    """

    mode: Literal["odometry", "pf", "pf_known_map"] = "odometry"
    n_particles: PosInt = 300
    sensor: Literal["auto", "laser", "depth"] = "auto"
    alphas: tuple[NonNegFloat, NonNegFloat, NonNegFloat, NonNegFloat] = (0.02, 0.02, 0.02, 0.02)
    sigma_hit_m: PosFloat = 0.08
    max_beams: PosInt = 40
    init_spread: tuple[NonNegFloat, NonNegFloat, NonNegFloat] = (0.02, 0.02, 0.02)
    update_min_d_m: NonNegFloat = 0.03
    update_min_a_rad: NonNegFloat = 0.05
    map_period_s: NonNegFloat = 1.0
    gate_m: NonNegFloat = 0.15
    min_beams: PosInt = 8
    parallel: bool = False
    map_resolution_m: PosFloat = 0.05


class OdometryLocalizer:
    """The robot's own dead reckoning: the observation's pose estimate as it is."""

    n_updates_ = 0

    def update(self, obs: Any, mapper: OccupancyMapper | None = None, spinning: bool = False) -> NDArray[np.float64]:
        return np.asarray(obs.pose, dtype=float).copy()

    def telemetry(self) -> dict[str, Any]:
        return {}


class ParticleFilterLocalizer:
    """A particle filter on wheel odometry and range readings.

    The filter is updated only after the robot moved ``update_min_d_m`` or turned
    ``update_min_a_rad`` (as AMCL does), and (``"pf"``) its likelihood field is recomputed from
    the robot's map at most every ``map_period_s``. In ``"pf"`` mode only beams ending within
    ``gate_m`` of an obstacle already in the map weigh the particles (:meth:`gate_beams`).
    """

    def __init__(self, config: LocalizerConfig, context: Any, rng: np.random.Generator,
                 start: NDArray[np.float64]) -> None:
        from ftnav.perception.particle_filter import ParticleFilter, ParticleFilterConfig

        cfg = self.config = config
        src = cfg.sensor
        if src == "auto":
            src = "laser" if context.laser is not None else "depth"
        if src == "laser" and context.laser is None:
            raise ValueError(f"{_SRC}: pf_sensor='laser' but the scenario has no laser")
        if src == "depth" and context.depth is None:
            raise ValueError(f"{_SRC}: pf_sensor='depth' but the scenario has no depth sensor")
        self.rays_ = src
        a1, a2, a3, a4 = (float(v) for v in cfg.alphas)  # a list when read from YAML
        pcfg = ParticleFilterConfig(n_particles=cfg.n_particles, alphas=(a1, a2, a3, a4),
                                    sigma_hit_m=cfg.sigma_hit_m, max_beams=cfg.max_beams,
                                    parallel=cfg.parallel)
        self.pf_ = ParticleFilter(pcfg, rng)
        self.last_map_t_ = -math.inf
        self.last_map_version_ = -1
        self.moved_ = np.zeros(2)  # distance, rotation since the last update
        self.has_map_ = False
        self.occ_: NDArray[np.bool_] | None = None
        self.prev_odom_: NDArray[np.float64] | None = None
        self.n_updates_ = 0
        self.gate_offsets_ = disk_offsets(cfg.gate_m, cfg.map_resolution_m)
        self.known_map_ = None
        if cfg.mode == "pf_known_map":
            km = context.known_map
            if km is None:
                raise ValueError(f"{_SRC}: localization='pf_known_map' needs NavContext.known_map")
            self.pf_.set_map(km)
            self.has_map_ = True
            self.known_map_ = km
        self.pf_.reset(start, np.asarray(cfg.init_spread, dtype=float))

    def update(self, obs: Any, mapper: OccupancyMapper, spinning: bool = False) -> NDArray[np.float64]:
        """Predict from the odometry increment, then weigh the readings when moved enough;
        ``spinning`` (the initial turn in ``"pf"`` mode) skips the weighing."""
        cfg = self.config
        odom = np.asarray(obs.odom_pose, dtype=float)
        if self.prev_odom_ is not None:
            self.pf_.predict(self.prev_odom_, odom)
            prev = self.prev_odom_
            self.moved_ += (math.hypot(odom[0] - prev[0], odom[1] - prev[1]),
                            abs(float(angle_diff(odom[2], prev[2]))))
        self.prev_odom_ = odom.copy()
        t = float(obs.t_s)
        if cfg.mode == "pf":
            m = mapper
            if t - self.last_map_t_ >= cfg.map_period_s - 1e-9 and m.version_ != self.last_map_version_:
                occ = m.occupied_grid()
                if bool(np.asarray(occ.data).any()):
                    self.pf_.set_map(occ)
                    self.occ_ = np.asarray(occ.data, dtype=bool)
                    self.has_map_ = True
                self.last_map_t_ = t
                self.last_map_version_ = m.version_
        moved = self.moved_[0] >= cfg.update_min_d_m or self.moved_[1] >= cfg.update_min_a_rad
        skip = spinning and cfg.mode == "pf"
        if self.has_map_ and moved and not skip:
            rays = self.readings(obs)
            if rays is not None:
                r, a, mount, rmax = rays
                r, a = self.pf_.select_beams(r, a, rmax)
                if cfg.mode == "pf":
                    r, a = self.gate_beams(r, a, mount, mapper)
                if r.size >= cfg.min_beams:
                    self.pf_.update(r, a, mount, rmax)
                    self.n_updates_ += 1
                self.moved_[:] = 0.0
        return self.pf_.estimate()  # type: ignore[no-any-return]

    def gate_beams(self, r: NDArray[np.float64], a: NDArray[np.float64], mount: float,
                   mapper: OccupancyMapper) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Keep the beams whose end point, seen from the current estimate, lies within
        ``gate_m`` of an obstacle the filter's map already holds. Beams ending in space the
        map has not seen yet carry no information about the pose, and scoring them against
        the partial map would pull the particles towards the walls seen so far."""
        if r.size == 0 or self.occ_ is None:
            return r, a
        est = self.pf_.estimate()
        c, s = math.cos(est[2]), math.sin(est[2])
        sx, sy = est[0] + mount * c, est[1] + mount * s
        ang = est[2] + a
        ex = sx + r * np.cos(ang)
        ey = sy + r * np.sin(ang)
        m = mapper
        ix = np.floor((ex - m.origin_xy_m[0]) / m.resolution_m).astype(np.int64)
        iy = np.floor((ey - m.origin_xy_m[1]) / m.resolution_m).astype(np.int64)
        cells = np.column_stack([ix, iy])
        occ = self.occ_
        h, w = occ.shape
        x = cells[:, 0:1] + self.gate_offsets_[None, :, 0]
        y = cells[:, 1:2] + self.gate_offsets_[None, :, 1]
        ok = (x >= 0) & (y >= 0) & (x < w) & (y < h)
        hit = np.zeros(x.shape, dtype=bool)
        hit[ok] = occ[y[ok], x[ok]]
        keep = hit.any(axis=1)
        return r[keep], a[keep]

    def readings(self, obs: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float] | None:
        """``(ranges (M,) m, bearings (M,) rad, mount_x_m, range_max_m)`` of the chosen sensor."""
        if self.rays_ == "laser" and obs.laser is not None:
            s = obs.laser
            r = np.where(np.asarray(s.no_return, bool), np.inf, np.asarray(s.ranges_m, float))
            return r, np.asarray(s.angles_rad, float), float(s.mount_x_m), float(s.range_max_m)
        if self.rays_ == "depth" and obs.depth is not None:
            a, r, _ = depth_row_rays(obs.depth)
            rmax = float(obs.depth.range_max_m) / max(math.cos(float(np.max(np.abs(a)))), 1e-6) \
                if a.size else float(obs.depth.range_max_m)
            return r, a, float(obs.depth.mount_x_m), rmax + 1e-6
        return None

    def telemetry(self) -> dict[str, Any]:
        return {"pf_n_eff": float(self.pf_.n_eff_), "pf_n_resamples": int(self.pf_.n_resamples_),
                "pf_n_updates": int(self.n_updates_)}


def make_localizer(config: LocalizerConfig, context: Any, rng: np.random.Generator,
                   start: NDArray[np.float64]) -> OdometryLocalizer | ParticleFilterLocalizer:
    """The localizer ``config.mode`` names."""
    if config.mode == "odometry":
        return OdometryLocalizer()
    if config.mode in ("pf", "pf_known_map"):
        return ParticleFilterLocalizer(config, context, rng, start)
    raise InputError(_SRC, "localization", f"unknown mode {config.mode!r}")
