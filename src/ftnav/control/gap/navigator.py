"""The gap navigator ``gap`` (:class:`GapNavigator`): the stages of the package, one step."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.control.base import Command, NavContext, Observation, goal_stop_tolerance
from ftnav.control.gap.config import GapConfig
from ftnav.control.gap.cspace import reference_angle, sector_clearance
from ftnav.control.gap.frame import GapFrame, GapGeometry, front_stage
from ftnav.control.gap.safety import braking_speed_cap, free_distance_ahead
from ftnav.control.gap.selection import candidates_and_costs, select_direction, turning_radius
from ftnav.control.shield import Shield, ShieldConfig, scan_points
from ftnav.errors import InputError
from ftnav.geometry import angle_diff, wrap_to_pi
from ftnav.robot.wheel_limits import scale_to_wheel_limit
from ftnav.sensors.sectors import sector_edges

__all__ = ["GapNavigator"]


@dataclass
class GapNavigator:
    """Navigator ``gap``: the paper's section 2.1, one pure-function pipeline per step.

    State between steps: the current waypoint, the escape rotation direction, the trap-leaving
    heading, the travelled distance, the no-progress history. ``telemetry`` holds the signals
    of the last step (see ``docs/gap_navigator.md``).

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig, LaserScan
    >>> lc = LaserConfig(mount_x_m=0.175)
    >>> ctx = NavContext(preset("paper"), lc, None, 1.0, np.array([[1.5, -1.5]]), 0.1,
    ...                  np.zeros(3), 0.3)
    >>> nav = GapNavigator(GapConfig(v_mps=0.03))
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> n = lc.n_beams
    >>> scan = LaserScan(np.full(n, 4.0), lc.angles_rad, np.ones(n, bool), 0.02, 4.0, 0.175)
    >>> obs = Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan)
    >>> cmd = nav.step(obs)
    >>> cmd.mode, cmd.v_mps, round(cmd.w_radps, 4), round(float(nav.telemetry["r_c_m"]), 4)
    ('straight_to_goal', 0.03, -0.0943, -0.3182)
    """

    config: GapConfig = field(default_factory=GapConfig)
    telemetry: dict[str, Any] = field(default_factory=dict)

    # state (set by reset)
    context_: NavContext | None = field(default=None, init=False, repr=False)
    geom_: GapGeometry | None = field(default=None, init=False, repr=False)
    waypoint_index_: int = field(default=0, init=False)
    escape_dir_: float = field(default=0.0, init=False)
    escape_blocked_: bool = field(default=False, init=False)
    leave_heading_: float = field(default=float("nan"), init=False)
    leave_until_m_: float = field(default=0.0, init=False)
    travelled_m_: float = field(default=0.0, init=False)
    last_xy_: tuple[float, float] | None = field(default=None, init=False, repr=False)
    history_: deque = field(default_factory=deque, init=False, repr=False)
    follow_side_: float = field(default=0.0, init=False)
    follow_d_hit_m_: float = field(default=float("nan"), init=False)
    follow_start_m_: float = field(default=0.0, init=False)
    follow_tangent_: float = field(default=float("nan"), init=False)
    spin_dir_: float = field(default=0.0, init=False)
    shield_: Shield | None = field(default=None, init=False, repr=False)
    """The footprint shield (``brake_to_stop`` with ``brake_mode="shield"``), else None."""
    frame_: GapFrame | None = field(default=None, init=False, repr=False)
    """The last step's :class:`GapFrame`; None before the first step and after a safe stop."""

    @property
    def geometry(self) -> GapGeometry:
        """The per-run constants set by ``reset`` (sector layout, robot numbers, speeds)."""
        if self.geom_ is None:
            raise InputError("GapNavigator", "reset", "geometry read before reset()")
        return self.geom_

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Take the robot, laser and waypoints of a new run (``rng`` is unused: deterministic)."""
        cfg = self.config
        if context.laser is None:
            raise InputError("NavContext", "laser", "the gap navigator needs a laser")
        wps = np.asarray(context.waypoints_xy_m, dtype=float)
        if wps.ndim != 2 or wps.shape[1] != 2 or wps.shape[0] < 1 or not np.isfinite(wps).all():
            raise InputError("NavContext", "waypoints_xy_m",
                             f"must be a finite (K, 2) array with K >= 1, got shape {wps.shape}")
        lc = context.laser
        n = cfg.n_sectors or lc.n_sectors or 20
        fov = float(lc.fov_rad)
        edges = sector_edges(n, fov)
        w = fov / n
        centres = edges[:-1] + w / 2
        k = cfg.rays_per_sector
        sub = (np.arange(k) + 0.5) / k * w - w / 2 if k > 1 else np.zeros(1)
        rays = (centres[:, None] + sub[None, :]).reshape(-1)
        rob = context.robot
        radius = rob.radius_m + cfg.margin_m
        v = min(cfg.v_mps if cfg.v_mps is not None else math.inf, context.v_max_mps, rob.v_wheel_max_mps)
        use_shield = cfg.brake_to_stop and cfg.brake_mode == "shield"
        if use_shield and cfg.speed_from_range:
            v = min(v, braking_speed_cap(cfg.r_safe_m, float(rob.a_wheel_max_mps2), float(context.control_dt_s),
                                         cfg.brake_margin_m))
        self.shield_ = (Shield(rob, float(context.control_dt_s),
                               ShieldConfig(margin_m=cfg.shield_margin_m, memory_s=cfg.shield_memory_s))
                        if use_shield else None)
        self.geom_ = GapGeometry(
            n=n, fov=fov, edges=edges, centres=centres, rays=rays, radius=radius,
            diameter=2.0 * rob.radius_m, half_base=rob.wheel_base_m / 2.0,
            v_wheel_max=rob.v_wheel_max_mps, v=v,
            w_escape=min(cfg.w_escape_radps, rob.w_max_radps),
            lookahead=cfg.r_safe_m if cfg.lookahead_m is None else cfg.lookahead_m,
            behind=fov / 2.0 if cfg.goal_behind_rad is None else cfg.goal_behind_rad,
            slow_down=cfg.r_safe_m if cfg.slow_down_m is None else cfg.slow_down_m,
            goal_tol=goal_stop_tolerance(cfg.goal_tolerance_m, context),
            decel=float(rob.a_wheel_max_mps2), dt=float(context.control_dt_s), footprint=rob.footprint,
        )
        self.context_ = context
        self.waypoint_index_ = 0
        self.escape_dir_ = 0.0
        self.escape_blocked_ = False
        self.leave_heading_ = float("nan")
        self.leave_until_m_ = 0.0
        self.travelled_m_ = 0.0
        self.last_xy_ = None
        self.history_ = deque()
        self.follow_side_ = 0.0
        self.follow_d_hit_m_ = float("nan")
        self.follow_start_m_ = 0.0
        self.follow_tangent_ = float("nan")
        self.spin_dir_ = 0.0
        self.frame_ = None
        self.telemetry = {}

    # -- helpers -------------------------------------------------------------------------
    def brake_cap(self, scan: Any) -> float:
        """The braking-distance speed cap (m/s) for ``scan`` (:func:`braking_speed_cap` of
        :func:`free_distance_ahead`); ``inf`` when ``brake_to_stop`` is off or the shield
        brakes instead (``brake_mode="shield"``)."""
        g, cfg = self.geom_, self.config
        assert g is not None
        if not cfg.brake_to_stop or g.footprint is None or self.shield_ is not None:
            return math.inf
        r = np.asarray(scan.ranges_m, dtype=float)
        with np.errstate(invalid="ignore"):
            ok = ~np.asarray(scan.no_return, dtype=bool) & np.isfinite(r) & (r >= float(scan.range_min_m))
        free = free_distance_ahead(r, scan.angles_rad, ok, float(scan.mount_x_m), g.footprint)
        return braking_speed_cap(free, g.decel, g.dt, cfg.brake_margin_m)

    @property
    def footprint_shield(self) -> Shield | None:
        """The footprint shield of this run (``brake_to_stop`` with ``brake_mode="shield"``),
        else None: a navigator built on this one filters its own commands through it."""
        return self.shield_

    def wheel_limit(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, w)`` together so both wheel speeds stay within the robot's limit (same
        curvature): :func:`ftnav.robot.wheel_limits.scale_to_wheel_limit`."""
        return self._limit(v, w)

    def _limit(self, v: float, w: float) -> tuple[float, float]:
        """Scale ``(v, w)`` together so both wheel speeds stay within the limit (same radius)."""
        g = self.geom_
        assert g is not None
        return scale_to_wheel_limit(v, w, g.half_base, g.v_wheel_max)

    def _waypoint(self, xy: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, bool]:
        ctx = self.context_
        assert ctx is not None
        wps = ctx.waypoints_xy_m
        tol_wp = (ctx.goal_tolerance_m if self.config.waypoint_tolerance_m is None
                  else self.config.waypoint_tolerance_m)
        last = wps.shape[0] - 1
        x, y = float(xy[0]), float(xy[1])
        while self.waypoint_index_ < last:
            wx, wy = wps[self.waypoint_index_]
            if math.hypot(wx - x, wy - y) > tol_wp:
                break
            self.waypoint_index_ += 1
            self.history_.clear()
        target = wps[self.waypoint_index_]
        dist = math.hypot(float(target[0]) - x, float(target[1]) - y)
        assert self.geom_ is not None
        reached = self.waypoint_index_ == last and dist <= self.geom_.goal_tol
        return target, dist, reached

    def _no_progress(self, t: float, dist: float, x: float = 0.0, y: float = 0.0) -> bool:
        h = self.history_
        h.append((t, dist, x, y))
        win = self.config.no_progress_window_s
        while len(h) > 1 and h[1][0] <= t - win:
            h.popleft()
        t0, d0 = h[0][0], h[0][1]
        return bool(t - t0 >= win - 1e-9 and d0 - dist < self.config.no_progress_min_m)

    def _update_follow(self, escaped: bool, no_progress: bool, pts: NDArray[np.float64],
                       rho: NDArray[np.float64], phi: NDArray[np.float64], gamma_goal: float,
                       dist: float, range_max: float, heading: float) -> None:
        """``trap_strategy="follow"``: enter, keep or leave boundary following.

        Enter at the end of an escape from a blocked front (obstacle on the side opposite to the
        rotation) or on no progress (the side whose tangent along the nearest obstacle point
        points against the robot's net motion over the no-progress window: the way it tried
        has failed, so it reverses). Leave when the waypoint is ``follow_leave_margin_m``
        closer than at entry and the ray toward it is free (a Bug-style leave rule: the distance
        at each leave point decreases, so the robot cannot cycle through the same trap).
        """
        g, cfg = self.geom_, self.config
        assert g is not None
        if self.follow_side_ != 0.0:
            closer = dist < self.follow_d_hit_m_ - cfg.follow_leave_margin_m
            if closer and abs(gamma_goal) <= g.fov / 2:
                L_goal, _ = sector_clearance([gamma_goal], rho, phi, g.radius, range_max)
                if bool(L_goal[0] > cfg.r_safe_m):
                    self.follow_side_ = 0.0
                    self.history_.clear()
                    return
            if self.travelled_m_ - self.follow_start_m_ > cfg.follow_max_m:
                self.follow_side_ = -self.follow_side_
                self.follow_d_hit_m_ = dist
                self.follow_start_m_ = self.travelled_m_
            return
        if escaped:
            side = -self.escape_dir_
        elif no_progress and pts.shape[0] > 0:
            # the way tried over the window has failed: reverse it. Take the side whose tangent
            # along the nearest obstacle point points away from the window's net motion (or,
            # when the robot hardly moved, away from the goal)
            j = int(np.argmin(np.hypot(pts[:, 0], pts[:, 1])))
            bearing = math.atan2(float(pts[j, 1]), float(pts[j, 0]))
            _, _, x0, y0 = self.history_[0]
            _, _, x1, y1 = self.history_[-1]
            if math.hypot(x1 - x0, y1 - y0) > 0.02:
                away = float(angle_diff(math.atan2(y1 - y0, x1 - x0), heading))
            else:
                away = gamma_goal
            t_left = abs(float(angle_diff(bearing - math.pi / 2, away)))
            t_right = abs(float(angle_diff(bearing + math.pi / 2, away)))
            side = 1.0 if t_left >= t_right else -1.0
        else:
            return
        self.follow_side_ = side
        self.follow_d_hit_m_ = dist
        self.follow_start_m_ = self.travelled_m_
        self.follow_tangent_ = float("nan")
        self.history_.clear()

    def _follow_reference(self, pts: NDArray[np.float64], heading: float) -> float:
        """The reference direction (rad, robot frame) while following: the tangent of the
        nearest obstacle point ``pts`` ``(m, 2)`` with a distance correction, or the last
        tangent (kept as a world heading) when no point is in view."""
        cfg = self.config
        s = self.follow_side_
        if pts.shape[0] == 0:
            # the obstacle was lost (a convex corner): arc toward its side to find it again
            return s * cfg.follow_angle_rad
        d = np.hypot(pts[:, 0], pts[:, 1])
        j = int(np.argmin(d))
        bearing = math.atan2(float(pts[j, 1]), float(pts[j, 0]))
        corr = cfg.follow_gain_radpm * (float(d[j]) - cfg.follow_distance_m)
        corr = min(max(corr, -cfg.follow_angle_rad), cfg.follow_angle_rad)
        ref = float(wrap_to_pi(bearing - s * math.pi / 2 + s * corr))
        self.follow_tangent_ = float(wrap_to_pi(heading + ref))
        return ref

    # -- the step ------------------------------------------------------------------------
    def _safe_stop(self, mode: str, reason: str, w_radps: float = 0.0) -> Command:
        """Stop (or turn in place at ``w_radps``) and say why in telemetry: hostile input never
        raises inside the loop."""
        self.telemetry = {"mode": mode, "reason": reason}
        self.frame_ = None
        if self.shield_ is not None and w_radps == 0.0:
            self.shield_.last_cmd_ = (0.0, 0.0)  # the wheel model follows the stop
        return Command(0.0, w_radps, mode)

    def step(self, obs: Observation) -> Command:
        """One control step: sectors -> C-space -> gaps -> direction -> arc (or escape).

        A non-finite pose stops the robot (mode ``invalid_pose``); a scan without any valid
        sector turns it in place (mode ``invalid_scan``); the reason is in
        ``telemetry["reason"]``."""
        g, cfg = self.geom_, self.config
        if g is None:
            raise InputError("GapNavigator", "reset", "step() called before reset()")
        if obs.laser is None:
            raise InputError("Observation", "laser", "the gap navigator needs a laser scan")
        pose = np.asarray(obs.pose, dtype=float)
        if pose.shape != (3,):
            raise InputError("Observation", "pose", f"must be a (3,) array, got {pose.shape}")
        px, py, pth = float(pose[0]), float(pose[1]), float(pose[2])
        if not (math.isfinite(px) and math.isfinite(py) and math.isfinite(pth)):
            return self._safe_stop("invalid_pose", f"pose estimate not finite: {pose.tolist()}")
        xy = pose[:2]
        if self.last_xy_ is not None:
            self.travelled_m_ += math.hypot(px - self.last_xy_[0], py - self.last_xy_[1])
        self.last_xy_ = (px, py)
        target, dist, reached = self._waypoint(xy)
        no_progress = self._no_progress(float(obs.t_s), dist, px, py)

        # steps 2-5 (they do not depend on the goal), one kernel call
        scan = obs.laser
        front = front_stage(scan, g, cfg)
        sec, pts, rho, phi, L, occ, gaps = (front.sectors, front.points_xy_m, front.rho_m, front.phi_rad,
                                            front.L_m, front.occupied, front.gaps)
        range_max = sec.range_max_m
        valid = sec.valid
        if self.shield_ is not None:
            r_all = np.asarray(scan.ranges_m, dtype=float)
            with np.errstate(invalid="ignore"):
                ok = ~np.asarray(scan.no_return, dtype=bool) & np.isfinite(r_all) & (r_all >= float(scan.range_min_m))
            self.shield_.observe(scan_points(r_all, scan.angles_rad, ok, float(scan.mount_x_m)), pose,
                                 float(obs.t_s), g.fov / 2.0, float(scan.mount_x_m))
        if not valid.any():
            # nothing valid in the whole view: do not drive blind, turn in place to look around
            w_turn = g.w_escape if self.shield_ is None else self.shield_.filter(0.0, g.w_escape).w_radps
            return self._safe_stop("invalid_scan", "no valid laser return in any sector", w_turn)
        blocked = gaps.start.size == 0

        # step 1, or the trap-leaving heading right after an escape from a blocked front
        gamma_goal = reference_angle(pose, target)
        escaped = not blocked and self.escape_dir_ != 0.0 and self.escape_blocked_
        if cfg.trap_strategy == "commit":
            if escaped:
                self.leave_heading_ = pth
                self.leave_until_m_ = self.travelled_m_ + cfg.escape_commit_m
        else:
            self._update_follow(escaped, no_progress, pts, rho, phi, gamma_goal, dist,
                                sec.range_max_m, pth)
        following = self.follow_side_ != 0.0
        leaving = self.travelled_m_ < self.leave_until_m_
        if following:
            gamma_ref = self._follow_reference(pts, pth)
        elif leaving:
            gamma_ref = float(angle_diff(self.leave_heading_, pth))
        else:
            gamma_ref = gamma_goal
        behind = (not leaving) and (not following) and abs(gamma_ref) > g.behind

        # step 6
        goal_free = False
        if abs(gamma_ref) <= g.fov / 2:
            L_goal, _ = sector_clearance([gamma_ref], rho, phi, g.radius, range_max)
            goal_free = bool(L_goal[0] > cfg.r_safe_m)
        cands = candidates_and_costs(gaps, g.centres, gamma_ref, cfg.c1, cfg.c2, goal_free)

        gamma_desired = float("nan")
        r_c = float("nan")
        l_min = float(L.min())
        brake_bound = False
        v_rule = v_brake = math.nan
        if reached:
            v, w, mode = 0.0, 0.0, "goal_reached"
            self.escape_dir_ = 0.0
            self.escape_blocked_ = False
        elif blocked or behind:
            # step 8: rotate in place, keeping the direction chosen on entry
            if self.escape_dir_ == 0.0:
                if blocked:
                    cap = np.minimum(L, g.lookahead)
                    side = float(np.sum(cap[g.centres > 0]) - np.sum(cap[g.centres < 0]))
                    self.escape_dir_ = float(np.sign(side) or np.sign(gamma_ref) or 1.0)
                else:
                    self.escape_dir_ = float(np.sign(gamma_ref) or 1.0)
            self.escape_blocked_ = self.escape_blocked_ or blocked
            v, w, mode = 0.0, self.escape_dir_ * g.w_escape, "escape"
        else:
            self.escape_dir_ = 0.0
            self.escape_blocked_ = False
            # step 6 (selection) and step 7
            sel = select_direction(cands)
            gamma_desired = float(cands.beta_rad[sel])
            r_c, l_min = turning_radius(gamma_desired, L, g.edges, cfg.d_safe2_m, cfg.r_large_m,
                                        g.lookahead, cfg.straight_tol_rad)
            mode = "straight_to_goal" if bool(cands.is_goal[sel]) and not leaving else "gap"
            if following:
                mode = "follow"
            v = g.v
            if cfg.speed_modulation:
                span = max(g.slow_down - cfg.d_safe2_m, 1e-9)
                frac = (l_min - cfg.d_safe2_m) / span
                v *= min(max(frac, cfg.v_min_frac), 1.0)
            v_rule = v
            v_brake = self.brake_cap(scan)
            if v_brake < v:
                v = v_brake
                brake_bound = True
            if self.shield_ is not None and v > 0.0:
                # the largest safe fraction of the speed on the chosen arc (footprint, braking)
                w_arc = 0.0 if np.isinf(r_c) or abs(r_c) < max(cfg.r_min_m, 1e-9) else v / r_c
                v_arc, w_arc = self._limit(v, w_arc)
                frac = self.shield_.safe_scale(v_arc, w_arc)
                if frac < 1.0:
                    v *= frac
                    brake_bound = True
            if v <= 0.0 and not abs(r_c) < max(cfg.r_min_m, 1e-9):
                r_c = 0.0  # cannot drive ahead without hitting: turn toward the chosen direction
            if np.isinf(r_c):
                w = 0.0
            elif abs(r_c) < max(cfg.r_min_m, 1e-9):
                # turn in place; with trap_strategy "follow" the direction is kept until an arc
                # is driven again (without it the view changes by one rotation step and the
                # choice can flip back and forth: the robot dithers in place)
                turn = float(np.sign(gamma_desired)) or 1.0
                if cfg.trap_strategy == "follow":
                    if self.spin_dir_ == 0.0:
                        self.spin_dir_ = turn
                    turn = self.spin_dir_
                v, w = 0.0, turn * g.w_escape
            else:
                w = v / r_c
                self.spin_dir_ = 0.0
        v, w = self._limit(v, w)
        shield_active, shield_clear = False, math.inf
        if self.shield_ is not None:
            verdict = self.shield_.filter(v, w)
            if verdict.v_mps == 0.0 and verdict.w_radps == 0.0 and (v != 0.0 or w != 0.0) and cfg.shield_back_mps > 0:
                # wedged: neither the arc nor a turn in place is clear; back out straight (the blind
                # sector behind is covered by the remembered returns), else stay stopped
                back = (self.shield_.filter_back(cfg.shield_back_mps) if cfg.shield_back_trail
                        else self.shield_.filter(-cfg.shield_back_mps, 0.0))
                if back.v_mps < 0.0:
                    verdict, mode = back, "shield_back"
            v, w, shield_active, shield_clear = verdict.v_mps, verdict.w_radps, verdict.active, verdict.clearance_m

        self.telemetry = {
            "mode": mode,
            "sector_d_m": sec.distances_m,
            "sector_bearing_rad": sec.bearings_rad,
            "sector_valid": sec.valid,
            "L_m": L,
            "occupied": occ,
            "gap_start": gaps.start,
            "gap_end": gaps.end,
            "gap_width_m": gaps.width_m,
            "gap_class": gaps.cls,
            "cand_beta_rad": cands.beta_rad,
            "cand_cost": cands.cost,
            "cand_class": cands.cls,
            "cand_is_goal": cands.is_goal,
            "gamma_ref_rad": float(gamma_ref),
            "gamma_goal_rad": float(gamma_goal),
            "gamma_desired_rad": gamma_desired,
            "L_min_m": float(l_min),
            "r_c_m": float(r_c),
            "n_obstacle_points": int(pts.shape[0]),
            "goal_behind": bool(behind),
            "leaving": bool(leaving),
            "no_progress": no_progress,
            "following": bool(following),
            "follow_side": float(self.follow_side_),
            "waypoint_index": int(self.waypoint_index_),
            "dist_to_waypoint_m": dist,
            "brake_bound": brake_bound,
            "footprint_shield_active": bool(shield_active),
            "footprint_clearance_m": float(shield_clear),
        }
        self.frame_ = GapFrame(mode, sec.distances_m, sec.bearings_rad, sec.valid, float(gamma_ref), float(l_min),
                               float(r_c), int(self.waypoint_index_), dist, v_rule_mps=float(v_rule),
                               brake_cap_mps=float(v_brake))
        return Command(float(v), float(w), mode)
