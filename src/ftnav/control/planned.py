"""The thesis' planned navigator (chapter 4): map -> localize -> A* -> follow -> replan.

Pipeline of one control step (:meth:`PlannedNavigator.step`)
------------------------------------------------------------
1. **Localize** (``localization``):

   * ``"odometry"`` — the robot's own dead reckoning, ``Observation.pose`` (wheel odometry fused
     with the heading sensor); what the thesis' results show ("odometric localization errors");
   * ``"pf"`` — SLAM-like: a :class:`~ftnav.perception.particle_filter.ParticleFilter` predicts
     from the pure wheel odometry (``Observation.odom_pose`` increments) and weighs its
     particles against the map built so far; the map is built with the filter's estimate
     (thesis 4.1-4.2: "the location of the robot ... [is] tracked using the particle filtering
     algorithm given the sensor information from the kinect");
   * ``"pf_known_map"`` — AMCL-like: the filter localizes on ``NavContext.known_map``; the
     robot's own map is seeded from it and keeps being updated (so new obstacles still show).

   The filter is updated only after the robot moved ``localization.update_min_d_m`` or turned
   ``update_min_a_rad`` (as AMCL does), and its likelihood field is recomputed from the map
   at most every ``map_period_s``.
2. **Map**: the depth row (thesis), the laser or both update a log-odds
   :class:`~ftnav.perception.occupancy.OccupancyMapper` from the pose estimate; the cells under
   the robot's footprint are made at least as free as one free observation ("the path where
   the robot has moved is considered to be obstacle free", thesis 4.5).
3. **Decide** (the modes, in telemetry ``mode`` and in the command):

   * ``spin`` — first, one full turn in place at ``spin_w_radps`` (thesis 4.5-4.6: "initially
     when the robot is turned on, it is made to rotate around its origin");
   * ``plan`` — the first plan (and the plan to each next waypoint): binarise (unknown =
     obstacle, ``unknown_is_obstacle``), inflate by robot radius + ``buffer_m``, A* with
     line-of-sight pruning (:func:`plan_on_map`);
   * ``follow`` — the proportional way-point follower (:class:`~ftnav.control.goto.GotoNavigator`);
     every step the remaining path is checked against the newly inflated map
     (:func:`path_blocked`) and, optionally, replanned every ``replan_period_s``;
   * ``replan`` — the step on which a new path was computed from the current pose;
   * ``unreachable`` — no path even with the fallback (below): the robot stops and turns in
     place for ``unreachable_patience_s`` while mapping, retrying every step; if it still finds
     none it raises :class:`~ftnav.errors.GoalUnreachable` and the loop ends the run with
     outcome ``unreachable``;
   * ``goal`` — stopped at the goal.

Fallback rule ("a fair chance")
-------------------------------
With unknown = obstacle (the thesis' rule) nothing behind an obstacle or beyond the sensor's
reach can be planned through. When the strict plan fails (``NoPath`` or ``GoalOccupied`` after
snapping) the planner tries again with unknown = free (Nav2's default); telemetry
``plan_unknown_free`` is 1 for such a plan, and its path is checked with the same optimistic
rule. Only when the optimistic plan fails too — i.e. the *known* obstacles separate the robot
from the goal — does the robot count the goal as unreachable (after the patience turn).

Snapping: an occupied start cell (the robot inside an inflated zone after drift or a newly
seen obstacle) snaps to the nearest free cell within ``start_snap_radius_m``; the goal cell
snaps only within the scenario's goal tolerance, so the robot never settles for another goal.
The true goal is always the last way point.

Never the ground truth: the navigator only sees the observation; the pose error is computed
afterwards from the log (:func:`ftnav.perception.pose_error.pose_errors`), using the estimate
published as telemetry ``pose_est_nav`` (3,).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator
from pydantic_core import ArgsKwargs

from ftnav.config import ConfigError, NonNegFloat, PosFloat, build_config, config_dataclass, did_you_mean
from ftnav.control.base import Command, NavContext, Observation, ProgressWatch
from ftnav.control.follower import follower_config, follower_names, make_follower
from ftnav.errors import GoalOccupied, GoalUnreachable, InputError, NoPath, OutOfMap, PlanningError, StartOccupied
from ftnav.geometry import angle_diff, polyline_length
from ftnav.perception.localization import LocalizerConfig, make_localizer
from ftnav.perception.occupancy import OccupancyConfig, OccupancyMapper
from ftnav.planning.astar import astar, costmap_cell_cost, prune_line_of_sight, snap_to_free
from ftnav.planning.costmap import CostmapConfig
from ftnav.planning.costmap_query import (
    disk_offsets,
    path_blocked,
    plan_on_map,
    polyline_cells,
)
from ftnav.planning.hybrid_astar import HybridAStarConfig, plan_se2
from ftnav.planning.layers import INSCRIBED, LETHAL, MAX_NON_OBSTACLE, NO_INFORMATION, inflation_costs
from ftnav.world.grid import Grid

__all__ = [
    "MODES",
    "PlannedConfig",
    "PlannedNavigator",
    "PLANNERS",
    "disk_offsets",
    "path_blocked",
    "plan_on_map",
    "polyline_cells",
    "polyline_length",
]

_SRC = "navigator planned"
_EPS = 1e-9  # same slack as ftnav.planning.costmap.inflate
MODES = ("spin", "plan", "follow", "replan", "unreachable", "goal")
PLANNERS = ("grid", "costmap", "se2")
_AtLeastTwo = Annotated[int, Field(ge=2)]


@config_dataclass
class PlannedConfig:
    """Parameters of the planned navigator (see the module docstring for the pipeline).

    Attributes
    ----------
    map_size_m : float
        Side of the square map centred on the start (m); grown when needed so that every way
        point lies at least ``map_margin_m`` inside it.
    map_resolution_m : float
        Cell side (m).
    map_margin_m : float
        Minimum distance from any way point to the map border (m).
    mapping_sensor : {"auto", "depth", "laser", "both"}
        What updates the map: the thesis' Kinect row, the laser, or both; ``auto`` (default)
        takes the depth row when the robot has one (the thesis), else the laser.
    p_hit, p_miss, p_min, p_max, occupied_thresh, free_thresh : float
        Log-odds model, passed to :class:`~ftnav.perception.occupancy.OccupancyConfig`.
    clear_footprint : bool
        Make the cells under the robot at least as free as one free observation each step (a
        circle robot: its disc; a polygon: its inscribed disc, so obstacles within reach of
        its corners are not erased).
    buffer_m : float
        Clearance added to the robot radius for inflation (m), the thesis' buffer layer.
    unknown_is_obstacle : bool
        True (thesis): unknown cells block the strict plan; False: they are free.
    unknown_fallback : bool
        Retry with unknown = free when the strict plan fails (see "Fallback rule").
    unknown_cost : float
        In that fallback plan, extra cost per unit length through unknown cells (A* prefers
        known free space; 0 = unknown exactly as free).
    cost_radius_m, cost_scaling_factor : float
        Optional Nav2-like cost near obstacles (0 = binary map, the thesis).
    prune : bool
        Keep only the line-of-sight corners of the A* path.
    start_snap_radius_m : float
        Radius within which an occupied start cell snaps to a free one (m).
    localization : LocalizerConfig, mapping or {"odometry", "pf", "pf_known_map"}
        Where the robot is (:class:`~ftnav.perception.localization.LocalizerConfig`: ``mode``,
        ``n_particles``, ``sensor``, ``alphas``, ...); a mode name alone is ``{mode: NAME}``.
        The former flat keys ``pf_n_particles``, ``pf_sensor``, ... (``pf_`` + a field of it)
        are deprecated: they still load, into ``localization``.
    spin : bool
        Turn once in place before the first plan (thesis).
    spin_angle_rad, spin_w_radps : float
        How far (rad) and how fast (rad/s) the initial turn goes.
    replan_on_block : bool
        Replan when the remaining path crosses a blocked cell of the inflated map.
    replan_period_s : float
        Also replan every that many seconds (0 = never).
    check_skip_m : float
        Path points closer than this to the robot are not checked (m); None = robot radius.
        The robot stands there, so the cells cannot hold an obstacle it could avoid.
    block_margin_m : float or None
        Hysteresis of the blocked-path check (m): the remaining path counts as blocked when an
        obstacle lies within ``robot radius + buffer_m - block_margin_m`` of it, so a path
        planned along the border of the inflated zone is not dropped for every new cell seen
        at that border. None = half the buffer; 0 = the planning radius exactly.
    unreachable_patience_s : float or None
        How long the robot keeps turning and retrying before giving up (s); None = one full
        turn at ``spin_w_radps``.
    k_rho, k_alpha, w_max_radps, waypoint_tolerance_m, rotate_threshold_rad :
        Gains and limits of the way-point follower (:class:`~ftnav.control.goto.GotoConfig`).
    v_max_mps : float or None
        Speed limit of the follower (m/s); None = the scenario's.
    map_snapshot_period_s : float
        Period of the map snapshots in :meth:`PlannedNavigator.map_history` (s), besides one
        per plan.
    max_map_snapshots : int
        Bound on the number of snapshots kept (when full, every other one is dropped).
    follower : str
        The path follower (:mod:`ftnav.control.follower`): ``"p"`` (default, the thesis'
        proportional controller with the gains above), ``"dwa"``, ``"mppi"``, ``"rpp"`` (Nav2's
        Regulated Pure Pursuit, :mod:`ftnav.control.rpp`) or any registered one. A follower
        with a true ``replan_requested_`` attribute (RPP, when its footprint check blocks it)
        makes the navigator replan, like a blocked path.
    moving_obstacles_to_follower : bool
        False (default): every blocked cell of the remaining path triggers a replan. True:
        cells near a moving obstacle that the follower tracks (a follower with a
        ``moving_discs()`` method, e.g. MPPI: body + ``buffer_m`` + 0.1 m around each) do not;
        the follower avoids it with its predictions. With the moving obstacle in the map the
        replanning sent the robot back and forth between routes as the obstacle crossed them.
    no_progress_timeout_s : float or None
        No-progress detection (None = off, the thesis' default): when the estimated distance
        to the current goal has not fallen by ``no_progress_distance_m`` below its best value
        for this long (s), the navigator ends the run with the command mode ``abort:stuck``
        (outcome ``stuck``, :func:`ftnav.sim.loop.run`), instead of waiting for the
        simulator's 60 s stand-still window or the time limit.
    no_progress_distance_m : float
        Progress (m) towards the goal that resets the no-progress clock.
    avoid_wedge_count : int or None
        ``se2`` planner with a follower that reports its wedges (RPP's ``backout_on_wedge``,
        ``wedge_spots_``); None = off (default). Where the robot has wedged this many times
        (wedge spots within ``2 * avoid_wedge_radius_m`` of each other count together), every
        replan treats the disc of ``avoid_wedge_radius_m`` around each such spot as an obstacle, so
        the new plan does not send it into the same mouth again; when no path avoids them (or the
        robot's pose overlaps one), the plan is made without them.
    avoid_wedge_radius_m : float
        Radius (m) of the disc around a wedge spot that a replan avoids.
    se2_clear_start : bool
        ``se2`` only, default False (then a start pose whose footprint touches a lethal cell
        falls back to the ``costmap`` planner for the inscribed disc). When True, such a plan is
        made again by ``se2`` with the lethal cells under the start footprint counted as the
        highest non-obstacle cost: the robot stands there, and the grid counts a cell as an
        obstacle when the footprint covers any part of it, so in BARN's gaps (about 2 cm to
        spare) the robot's own pose "collides" and the disc planner's path ignored its heading.
    moving_obstacles_out_of_plan : bool
        False (default): the planners see every occupied cell. True: when planning, the occupied
        cells within a tracked moving obstacle's disc plus ``moving_plan_margin_m`` (the
        follower's ``moving_discs()``) count as free, so the global route does not turn the
        other way round an obstacle that is only passing; the follower avoids it with its
        predictions (the cost map it scores on keeps those cells).
    moving_plan_margin_m : float
        Margin (m) added to a tracked moving obstacle's radius for ``moving_obstacles_out_of_plan``.
    moving_plan_seen_free_only : bool
        Default False. True (with a follower that has ``seen_free(xy)``, MPPI's): of the cells
        near a tracked moving obstacle, only those its tracker has seen free count as free for
        ``moving_obstacles_out_of_plan`` and are skipped by ``moving_obstacles_to_follower``'s
        blocked-path check. A track that sits on a standing obstacle (a cluster taken over, or
        coasting into it) then frees none of that obstacle's cells: they were never seen free.
    check_unreachable_turn : bool
        Default False (the thesis: the ``unreachable`` turn in place is not checked). When True
        and the follower has a ``checked_turn(pose, w_radps)`` method (RPP), the turn while no
        path is found is checked by it: the other way round, or standing still, when the
        footprint's sweep would hit an obstacle.
    follower_params : dict
        Parameters of the follower, validated against its registered config (``dwa``:
        :class:`~ftnav.control.dwa.DWAConfig`; ``mppi``:
        :class:`~ftnav.control.mppi.MPPIFollowerConfig`; ``rpp``:
        :class:`~ftnav.control.rpp.RPPConfig`; ``p`` takes none).
    planner : {"grid", "costmap", "se2"}
        The global planner. ``grid`` (default, the thesis): A* on the binary map inflated by
        robot radius + ``buffer_m`` (:func:`plan_on_map`). ``costmap``: cost-aware A*
        (:func:`ftnav.planning.astar.astar_on_costmap`) on the navigator's Nav2 cost map
        (:meth:`PlannedNavigator.nav2_costmap`): only cells within the footprint's inscribed
        radius of an obstacle block, the inflation band costs ``planner_cost_penalty * c / 252``
        per cell, so margins are costs, not walls. ``se2``: hybrid A*
        (:func:`ftnav.planning.hybrid_astar.plan_se2`) with the robot's polygon footprint (a
        circle is planned as its circumscribed 16-gon) on the same cost map, for footprints that
        fit only when oriented; when its start or goal pose collides, that plan falls back to
        ``costmap``.
    planner_cost_penalty : float
        Weight of the inflation cost in the ``costmap`` planner (Nav2 NavFn/Smac ``cost_penalty``).
    planner_params : dict
        ``se2`` only: :class:`~ftnav.planning.hybrid_astar.HybridAStarConfig` fields.
    inflation_radius_m : float or None
        Inflation radius of the Nav2 cost map (m); None: the larger of Nav2's 0.55 m and the
        footprint's circumscribed radius plus 2.4 cells (so the "possible collision" cost is
        defined for MPPI's footprint critic).
    inflation_cost_scaling_factor : float
        Nav2's ``cost_scaling_factor`` of that map (1/m).
    """

    map_size_m: PosFloat = 12.0
    map_resolution_m: PosFloat = 0.05
    map_margin_m: NonNegFloat = 2.0
    mapping_sensor: Literal["auto", "depth", "laser", "both"] = "auto"
    p_hit: float = 0.7
    p_miss: float = 0.4
    p_min: float = 0.12
    p_max: float = 0.97
    occupied_thresh: float = 0.65
    free_thresh: float = 0.35
    clear_footprint: bool = True
    buffer_m: NonNegFloat = 0.1
    unknown_is_obstacle: bool = True
    unknown_fallback: bool = True
    unknown_cost: NonNegFloat = 2.0
    cost_radius_m: NonNegFloat = 0.0
    cost_scaling_factor: NonNegFloat = 3.0
    prune: bool = True
    start_snap_radius_m: NonNegFloat = 0.5
    localization: LocalizerConfig = dataclasses.field(default_factory=LocalizerConfig)
    spin: bool = True
    spin_angle_rad: NonNegFloat = 2.0 * math.pi
    spin_w_radps: PosFloat = 0.3
    replan_on_block: bool = True
    replan_period_s: NonNegFloat = 0.0
    check_skip_m: NonNegFloat | None = None
    block_margin_m: NonNegFloat | None = None
    unreachable_patience_s: NonNegFloat | None = None
    k_rho: PosFloat = 0.5
    k_alpha: PosFloat = 1.5
    w_max_radps: PosFloat = 1.0
    waypoint_tolerance_m: PosFloat = 0.1
    rotate_threshold_rad: PosFloat = math.pi / 4
    v_max_mps: PosFloat | None = None
    map_snapshot_period_s: PosFloat = 5.0
    max_map_snapshots: _AtLeastTwo = 40
    follower: str = "p"
    follower_params: dict[str, Any] = dataclasses.field(default_factory=dict)
    planner: str = "grid"
    planner_cost_penalty: NonNegFloat = 2.0
    planner_params: dict[str, Any] = dataclasses.field(default_factory=dict)
    inflation_radius_m: NonNegFloat | None = None
    inflation_cost_scaling_factor: NonNegFloat = 10.0
    no_progress_timeout_s: NonNegFloat | None = None
    no_progress_distance_m: PosFloat = 0.3
    avoid_wedge_count: Annotated[int, Field(ge=1)] | None = None
    avoid_wedge_radius_m: PosFloat = 0.1
    se2_clear_start: bool = False
    moving_obstacles_to_follower: bool = False
    moving_obstacles_out_of_plan: bool = False
    moving_plan_margin_m: NonNegFloat = 0.15
    moving_plan_seen_free_only: bool = False
    check_unreachable_turn: bool = False

    def __post_init__(self) -> None:
        if self.follower not in follower_names():
            raise ConfigError("PlannedConfig", "follower", f"unknown follower {self.follower!r}"
                              f"{did_you_mean(self.follower, follower_names())}")
        try:
            follower_config(self.follower, self.follower_params)
        except InputError as e:
            raise ConfigError("PlannedConfig", e.field, e.reason) from None
        if self.planner not in PLANNERS:
            raise ConfigError("PlannedConfig", "planner", f"unknown planner {self.planner!r}"
                              f"{did_you_mean(self.planner, PLANNERS)}")
        if self.planner_params and self.planner != "se2":
            raise ConfigError("PlannedConfig", "planner_params", "is used only with planner 'se2', got "
                              f"{self.planner_params!r}")
        try:
            self.se2_config()
        except InputError as e:
            raise ConfigError("PlannedConfig", e.field, e.reason) from None
        # the log-odds model validates itself (InputError); surface it as a ValueError here
        try:
            self.occupancy()
        except InputError as e:
            raise ConfigError("PlannedConfig", e.field, e.reason) from None

    @model_validator(mode="before")
    @classmethod
    def _nest_localization(cls, data: Any) -> Any:
        """``localization: NAME`` is ``{mode: NAME}``; the deprecated flat ``pf_*`` keys go into
        ``localization`` (``pf_n_particles`` -> ``localization.n_particles``)."""
        kw = data.kwargs if isinstance(data, ArgsKwargs) else data
        if not isinstance(kw, dict):
            return data
        kw = dict(kw)
        loc = kw.get("localization")
        if isinstance(loc, str):
            loc = {"mode": loc}
        flat = {k.removeprefix("pf_"): kw.pop(k) for k in list(kw) if k.startswith("pf_")}
        if flat:
            if isinstance(loc, LocalizerConfig):
                loc = dataclasses.asdict(loc)
            loc = {**(loc if isinstance(loc, dict) else {}), **flat}
        if isinstance(loc, dict) and "map_resolution_m" in loc:
            raise ConfigError("PlannedConfig", "localization.map_resolution_m",
                              "is the map's: set map_resolution_m")
        if loc is not None:
            kw["localization"] = loc
        return ArgsKwargs(data.args, kw) if isinstance(data, ArgsKwargs) else kw

    def se2_config(self) -> HybridAStarConfig:
        """The hybrid-A* parameters of ``planner_params``."""
        return build_config(HybridAStarConfig, dict(self.planner_params), "PlannedConfig", "planner_params")

    def occupancy(self) -> OccupancyConfig:
        """The log-odds model these parameters describe."""
        return OccupancyConfig(p_hit=self.p_hit, p_miss=self.p_miss, p_min=self.p_min,
                               p_max=self.p_max, occupied_thresh=self.occupied_thresh,
                               free_thresh=self.free_thresh)


# ------------------------------------------------------------------------- pure functions


class PlannedNavigator:
    """The thesis' chapter-4 navigator (module docstring). Implements the Navigator protocol.

    >>> from ftnav.robot.diffdrive import preset
    >>> from ftnav.sensors.types import LaserConfig
    >>> las = LaserConfig(fov_rad=2 * np.pi, n_beams=90, range_max_m=4.0)
    >>> ctx = NavContext(preset("qbot2"), las, None, 0.1, np.array([[1.0, 0.0]]), 0.1,
    ...                  np.zeros(3), 0.3)
    >>> nav = PlannedNavigator(PlannedConfig(mapping_sensor="laser"))
    >>> nav.reset(ctx, np.random.default_rng(0))
    >>> cmd = nav.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0))
    >>> cmd.mode, cmd.v_mps, cmd.w_radps
    ('spin', 0.0, 0.3)
    """

    def __init__(self, config: PlannedConfig | None = None) -> None:
        self.config = config if config is not None else PlannedConfig()
        self.telemetry: dict[str, Any] = {}
        self.context_: NavContext | None = None

    # -- set-up --------------------------------------------------------------------------
    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        """Start a new run: empty map around the start, filter (if any) at the start pose."""
        cfg = self.config
        self.context_ = context
        self.rng_ = rng
        sensor = cfg.mapping_sensor
        if sensor == "auto":
            sensor = "depth" if context.depth is not None else "laser"
        if sensor in ("depth", "both") and context.depth is None:
            raise ValueError(f"{_SRC}: mapping_sensor={sensor!r} needs a depth sensor "
                             "(sensors.depth in the scenario)")
        if sensor in ("laser", "both") and context.laser is None:
            raise ValueError(f"{_SRC}: mapping_sensor={sensor!r} needs a laser")
        self.mapping_sensor_ = sensor
        start = np.asarray(context.start_pose, dtype=float).reshape(3)
        wps = np.asarray(context.waypoints_xy_m, dtype=float).reshape(-1, 2)
        self.goals_ = wps
        self.goal_index_ = 0
        # map geometry: square around the start, grown to hold every way point with a margin
        res = cfg.map_resolution_m
        half = 0.5 * cfg.map_size_m
        reach = float(np.max(np.abs(wps - start[:2]))) + cfg.map_margin_m if len(wps) else 0.0
        half = max(half, reach)
        n = int(math.ceil(2 * half / res))
        origin = (float(start[0] - 0.5 * n * res), float(start[1] - 0.5 * n * res))
        self.mapper_ = OccupancyMapper(cfg.occupancy(), (n, n), res, origin)
        occ_cfg = self.mapper_.config
        self._l_occ_thresh = math.log(occ_cfg.occupied_thresh / (1 - occ_cfg.occupied_thresh))
        self._l_free_thresh = math.log(occ_cfg.free_thresh / (1 - occ_cfg.free_thresh))
        radius = float(context.robot.radius_m)
        self.costmap_config_ = CostmapConfig(
            robot_radius_m=radius, buffer_m=cfg.buffer_m, unknown_is_obstacle=True,
            cost_radius_m=cfg.cost_radius_m, cost_scaling_factor=cfg.cost_scaling_factor)
        margin = 0.5 * cfg.buffer_m if cfg.block_margin_m is None else cfg.block_margin_m
        self._offsets = disk_offsets(max(radius + cfg.buffer_m - margin, 0.0), res)
        fp0 = context.robot.footprint
        # the cells the body covers are free; for a polygon only its inscribed disc (the
        # circumscribed one would erase obstacles beside the body, within its corners' reach)
        self._foot = disk_offsets(radius if fp0 is None or fp0.is_circle else float(fp0.inscribed_radius_m), res)
        self._skip_m = radius if cfg.check_skip_m is None else cfg.check_skip_m
        self._goal_snap_m = float(context.goal_tolerance_m)
        # the Nav2 cost map (built on demand, see nav2_costmap): footprint radii and inflation
        fp = context.robot.footprint
        self._r_in = float(fp.inscribed_radius_m) if fp is not None else radius
        self._r_out = float(fp.circumscribed_radius_m) if fp is not None else radius
        auto_r = max(0.55, self._r_out + (math.sqrt(2.0) + 1.0) * res)
        self.inflation_radius_m_ = float(auto_r if cfg.inflation_radius_m is None else cfg.inflation_radius_m)
        self._nav2: Grid | None = None
        self._lethal_prev: NDArray[np.bool_] | None = None
        self._infl: NDArray[np.uint8] | None = None
        self._map_version = 0
        self._nav2_version = -1
        self.path_poses_: NDArray[np.float64] | None = None
        self.plan_fallback_ = False
        self._se2_cfg = cfg.se2_config()
        if fp is not None and not fp.is_circle:
            self._poly = np.asarray(fp.points_m, dtype=float)
        else:  # a circle as the 16-gon that contains it
            a = np.arange(16) * (2 * math.pi / 16)
            r16 = radius / math.cos(math.pi / 16)
            self._poly = np.column_stack([r16 * np.cos(a), r16 * np.sin(a)])
        # follower (cfg.follower, registered in ftnav.control.follower; "p" = the thesis')
        self.follower_ = make_follower(cfg)
        bind = getattr(self.follower_, "bind_costmap", None)
        if bind is not None:
            bind(self.nav2_costmap, self.inflation_radius_m_, cfg.inflation_cost_scaling_factor)
        self.follower_.reset(context, rng)
        # localization (a perception component)
        self.localizer_ = make_localizer(self.localizer_config(), context, rng, start)
        self.pf_: Any = getattr(self.localizer_, "pf_", None)
        if getattr(self.localizer_, "known_map_", None) is not None:
            self._seed_map(self.localizer_.known_map_)
        # state
        self.mode_ = "spin" if (cfg.spin and cfg.spin_angle_rad > 0) else "plan"
        self.spun_rad_ = 0.0
        self.prev_heading_: float | None = None
        self.path_: NDArray[np.float64] | None = None
        self.path_optimistic_ = False
        self.n_plans_ = 0
        self.n_replans_ = 0
        self.n_wedge_plans_ = 0
        self.n_start_cleared_ = 0
        self.last_plan_t_ = -math.inf
        self.unreachable_since_: float | None = None
        self.unreachable_reason_ = ""
        self.pose_ = start.copy()
        self._maps: list[tuple[float, Grid]] = []
        self._plans: list[tuple[float, NDArray[np.float64]]] = []
        self._snap_period = cfg.map_snapshot_period_s
        self._next_snap_t = 0.0
        self.progress_watch_ = (ProgressWatch(cfg.no_progress_timeout_s, cfg.no_progress_distance_m)
                                if cfg.no_progress_timeout_s is not None else None)
        self.telemetry = {}

    @property
    def n_pf_updates_(self) -> int:
        """Particle-filter updates so far (0 with odometry localization)."""
        return int(self.localizer_.n_updates_)

    def localizer_config(self) -> LocalizerConfig:
        """The localization settings of this config (``localization``, on this map's resolution)."""
        cfg = self.config
        return dataclasses.replace(cfg.localization, map_resolution_m=cfg.map_resolution_m)

    def _seed_map(self, km: Grid) -> None:
        """Start the robot's map from the known map (sampled at the mapper's cell centres)."""
        self.mapper_.seed_from(km)

    # -- the Nav2 cost map ------------------------------------------------------------------
    def nav2_costmap(self) -> Grid:
        """The robot's map as a Nav2 ``uint8`` cost map (:mod:`ftnav.planning.layers`), ``(H, W)``
        like the occupancy map: occupied cells (log-odds above ``occupied_thresh``) lethal,
        inflated from the footprint's inscribed radius out to ``inflation_radius_m_`` with
        ``inflation_cost_scaling_factor``; unknown cells (neither free nor occupied) 255 where the
        inflation leaves them below 253. Recomputed only after the map changed."""
        if self._nav2 is None or self._nav2_version != self._map_version:
            lethal, unknown = self._occupancy_classes()
            self._nav2 = self._with_unknown(self._inflated(lethal), unknown)
            self._nav2_version = self._map_version
        return self._nav2

    def _occupancy_classes(self) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
        """``(lethal, unknown)`` ``(H, W)`` of the map: log-odds above ``occupied_thresh``, and
        neither free nor occupied."""
        L = self.mapper_.logodds_
        lethal = L > self._l_occ_thresh
        return lethal, (L >= self._l_free_thresh) & ~lethal

    def _with_unknown(self, inflated: NDArray[np.uint8], unknown: NDArray[np.bool_]) -> Grid:
        """The cost map of the inflated lethal cells ``(H, W)`` with the unknown cells 255 where
        the inflation leaves them below 253 (= ``inflation_costs(..., unknown)``)."""
        m = self.mapper_
        data = inflated.copy()
        data[unknown & (inflated < INSCRIBED)] = NO_INFORMATION
        return Grid(data, m.resolution_m, tuple(m.origin_xy_m))

    def _inflated(self, lethal: NDArray[np.bool_]) -> NDArray[np.uint8]:
        """``inflation_costs(lethal, ...)`` without the unknown mask, ``(H, W)``, updated only in
        the window the changed cells reach: a cell's cost depends only on the lethal cells within
        the inflation reach of it, so the window of changed cells grown by one reach is recomputed
        from the lethal cells of that window grown by two (exact, equal to a full recomputation)."""
        m = self.mapper_
        reach = max(self.inflation_radius_m_, self._r_in)
        args = (m.resolution_m, self._r_in, self.inflation_radius_m_, self.config.inflation_cost_scaling_factor)
        prev = self._lethal_prev
        if prev is None or prev.shape != lethal.shape or self._infl is None:
            self._infl = inflation_costs(lethal, *args)
        else:
            changed = np.argwhere(prev != lethal)
            if changed.size == 0:
                return self._infl
            r = int(math.ceil(reach / m.resolution_m)) + 1
            h, w = lethal.shape
            (y0, x0), (y1, x1) = changed.min(axis=0), changed.max(axis=0) + 1
            iy0, ix0, iy1, ix1 = max(y0 - r, 0), max(x0 - r, 0), min(y1 + r, h), min(x1 + r, w)
            oy0, ox0, oy1, ox1 = max(y0 - 2 * r, 0), max(x0 - 2 * r, 0), min(y1 + 2 * r, h), min(x1 + 2 * r, w)
            sub = inflation_costs(np.ascontiguousarray(lethal[oy0:oy1, ox0:ox1]), *args)
            self._infl[iy0:iy1, ix0:ix1] = sub[iy0 - oy0:iy1 - oy0, ix0 - ox0:ix1 - ox0]
        self._lethal_prev = lethal
        return self._infl

    # -- histories -----------------------------------------------------------------------
    def map_history(self) -> list[tuple[float, Grid]]:
        """Snapshots ``(t_s, Grid int8)`` of the robot's map (ROS values), one per plan and one
        every ``map_snapshot_period_s``, at most ``max_map_snapshots``."""
        return list(self._maps)

    def plan_history(self) -> list[tuple[float, NDArray[np.float64]]]:
        """``(t_s, path (N, 2) m)`` of every plan and replan, in order: the estimated robot
        position at planning time followed by the way points handed to the follower."""
        return [(t, p.copy()) for t, p in self._plans]

    def _snapshot(self, t_s: float) -> None:
        self._maps.append((t_s, self.mapper_.to_ros_int8()))
        if len(self._maps) > self.config.max_map_snapshots:
            # keep the first and the newest, thin the rest; slow the periodic snapshots
            keep = self._maps[:-1:2] + [self._maps[-1]]
            self._maps = keep
            self._snap_period *= 2.0

    # -- one step ------------------------------------------------------------------------
    def step(self, obs: Observation) -> Command:
        if self.context_ is None:
            raise RuntimeError("PlannedNavigator.step() called before reset()")
        cfg = self.config
        t = float(obs.t_s)
        raw = np.asarray(obs.pose, dtype=float)
        if raw.shape != (3,) or not np.all(np.isfinite(raw)) or not math.isfinite(t):
            # hostile input never raises inside the loop: stop and say why
            self.telemetry = {"mode": "invalid_pose", "reason": f"pose estimate not finite: {raw.tolist()}",
                              "n_plans": int(self.n_plans_), "n_replans": int(self.n_replans_)}
            return Command.stop("invalid_pose")
        pose = self._localize(obs)
        if not np.all(np.isfinite(pose)):
            self.telemetry = {"mode": "invalid_pose", "reason": "localization returned a non-finite pose",
                              "n_plans": int(self.n_plans_), "n_replans": int(self.n_replans_)}
            return Command.stop("invalid_pose")
        self.pose_ = pose
        pw = self.progress_watch_
        if pw is not None and pw.stalled(t, self._goal_distance_m(pose)):
            self._tele("stuck", obs)
            return Command.stop(f"abort:stuck: the distance to goal {self.goal_index_} did not fall by "
                                f"{cfg.no_progress_distance_m:g} m in {cfg.no_progress_timeout_s:g} s "
                                f"(best {pw.best_m:.2f} m)")
        self._map(pose, obs)
        observe = getattr(self.follower_, "observe", None)
        if observe is not None:  # a follower that tracks moving obstacles sees every scan, spin included
            observe(obs, pose)
        if t >= self._next_snap_t:
            self._snapshot(t)
            self._next_snap_t = t + self._snap_period
        plan_mode = ""
        cmd: Command
        if self.mode_ == "spin":
            h = float(pose[2])
            if self.prev_heading_ is not None:
                self.spun_rad_ += abs(float(angle_diff(h, self.prev_heading_)))
            self.prev_heading_ = h
            if self.spun_rad_ < cfg.spin_angle_rad:
                w = min(cfg.spin_w_radps, self.context_.robot.w_max_radps)
                cmd = Command(0.0, w, "spin")
                self._tele(cmd.mode, obs)
                return cmd
            self.mode_ = "plan"
        if self.mode_ in ("plan", "unreachable"):
            plan_mode = "plan" if self.mode_ == "plan" else "replan"
        elif self.mode_ == "follow":
            if cfg.replan_on_block and (self._blocked(pose) or getattr(self.follower_, "replan_requested_", False)):
                plan_mode = "replan"
            elif cfg.replan_period_s > 0 and t - self.last_plan_t_ >= cfg.replan_period_s - 1e-9:
                plan_mode = "replan"
        if plan_mode:
            ok = self._plan(t, pose, plan_mode)
            if not ok:
                return self._unreachable(t, obs)
        cmd = self._follow(obs, pose)
        if cmd.mode == "goal" and self.goal_index_ < len(self.goals_) - 1:
            self.goal_index_ += 1
            self.mode_ = "plan"
            if self.progress_watch_ is not None:
                self.progress_watch_.reset()
            cmd = Command.stop("plan")
        mode = plan_mode or cmd.mode
        cmd = Command(cmd.v_mps, cmd.w_radps, mode)
        self._tele(mode, obs)
        return cmd

    def _goal_distance_m(self, pose: NDArray[np.float64]) -> float:
        """The estimated distance (m) from ``pose`` to the current goal."""
        goal = self.goals_[self.goal_index_]
        return float(math.hypot(float(pose[0]) - float(goal[0]), float(pose[1]) - float(goal[1])))

    # -- stages ---------------------------------------------------------------------------
    def _localize(self, obs: Observation) -> NDArray[np.float64]:
        return self.localizer_.update(obs, self.mapper_, spinning=self.mode_ == "spin")

    def _map(self, pose: NDArray[np.float64], obs: Observation) -> None:
        cfg = self.config
        m = self.mapper_
        self._map_version += 1
        if self.mapping_sensor_ in ("depth", "both") and obs.depth is not None:
            m.update_depth(pose, obs.depth)
        if self.mapping_sensor_ in ("laser", "both") and obs.laser is not None:
            m.update_scan(pose, obs.laser)
        if cfg.clear_footprint:
            ix, iy, ok = self._cell(pose[:2])
            if ok:
                h, w = m.shape
                x = ix + self._foot[:, 0]
                y = iy + self._foot[:, 1]
                keep = (x >= 0) & (y >= 0) & (x < w) & (y < h)
                m.clear_cells(x[keep], y[keep])

    def _cell(self, xy: NDArray[np.float64]) -> tuple[int, int, bool]:
        m = self.mapper_
        ix = int(math.floor((float(xy[0]) - m.origin_xy_m[0]) / m.resolution_m))
        iy = int(math.floor((float(xy[1]) - m.origin_xy_m[1]) / m.resolution_m))
        h, w = m.shape
        return ix, iy, (0 <= ix < w and 0 <= iy < h)

    def _blocked_cells(self, optimistic: bool) -> NDArray[np.bool_]:
        L = self.mapper_.logodds_
        if optimistic:
            return L > self._l_occ_thresh
        return L >= self._l_free_thresh  # occupied or unknown

    def _remaining(self, pose: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.vstack([pose[None, :2], self.follower_.progress().remaining_xy_m])

    def _blocked(self, pose: NDArray[np.float64]) -> bool:
        if self.path_ is None:
            return False
        m = self.mapper_
        cells = polyline_cells(self._remaining(pose), m.shape, m.resolution_m, m.origin_xy_m,
                               skip_m=self._skip_m)
        if self.config.moving_obstacles_to_follower:
            cells = self._away_from_moving(cells)
        if self.config.planner != "grid":
            # margins are costs: the path is blocked only where the inscribed disc collides
            c = np.asarray(self.nav2_costmap().data)[cells[:, 1], cells[:, 0]]
            hit = (c >= INSCRIBED) & (c != NO_INFORMATION)
            if not self.path_optimistic_:
                hit |= c == NO_INFORMATION
            return bool(hit.any())
        blocked = self._blocked_cells(self.path_optimistic_)
        return path_blocked(blocked, cells, self._offsets) >= 0

    def _moving_discs(self) -> NDArray[np.float64]:
        """``(M, 3)`` ``[x_m, y_m, radius_m]`` of the moving obstacles the follower tracks (its
        ``moving_discs()``); none for a follower without a tracker."""
        fn = getattr(self.follower_, "moving_discs", None)
        return np.asarray(fn() if fn is not None else np.zeros((0, 3)), dtype=float).reshape(-1, 3)

    def _away_from_moving(self, cells: NDArray[np.int64]) -> NDArray[np.int64]:
        """The path cells ``(N, 2)`` farther than the body plus the buffer and 0.1 m from every
        moving obstacle the follower tracks (``moving_obstacles_to_follower``)."""
        discs = self._moving_discs()
        if not len(discs) or not len(cells):
            return cells
        m = self.mapper_
        res = m.resolution_m
        x = m.origin_xy_m[0] + (cells[:, 0] + 0.5) * res
        y = m.origin_xy_m[1] + (cells[:, 1] + 0.5) * res
        body = float(self.context_.robot.radius_m) if self.context_ is not None else 0.0
        reach = discs[:, 2] + body + self.config.buffer_m + 0.1
        near = (np.hypot(x[:, None] - discs[None, :, 0], y[:, None] - discs[None, :, 1]) <= reach[None, :]).any(axis=1)
        if self.config.moving_plan_seen_free_only and near.any():
            near[near] = self._seen_free(np.column_stack([x[near], y[near]]))
        return cells[~near]

    def _seen_free(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """``(N,)``: the follower's ``seen_free(xy)`` ``(N, 2)``; all False without one."""
        fn = getattr(self.follower_, "seen_free", None)
        if fn is None:
            return np.zeros(len(xy), dtype=bool)
        return np.asarray(fn(xy), dtype=bool).reshape(len(xy))

    def _moving_mask(self) -> NDArray[np.bool_] | None:
        """Cells ``(H, W)`` whose centre lies within a tracked moving obstacle's disc plus
        ``moving_plan_margin_m`` (``moving_obstacles_out_of_plan``); None when off or none."""
        if not self.config.moving_obstacles_out_of_plan:
            return None
        discs = self._moving_discs()
        if not len(discs):
            return None
        m = self.mapper_
        h, w = m.shape
        res = m.resolution_m
        cx = m.origin_xy_m[0] + (np.arange(w) + 0.5) * res
        cy = m.origin_xy_m[1] + (np.arange(h) + 0.5) * res
        mask = np.zeros((h, w), dtype=bool)
        for x, y, r in discs:
            rr = float(r) + self.config.moving_plan_margin_m
            mask |= (cy[:, None] - y) ** 2 + (cx[None, :] - x) ** 2 <= rr * rr
        if self.config.moving_plan_seen_free_only and mask.any():
            iy, ix = np.nonzero(mask)
            mask[iy, ix] = self._seen_free(np.column_stack([cx[ix], cy[iy]]))
        return mask

    def _plan_costmap(self, mask: NDArray[np.bool_] | None) -> Grid:
        """:meth:`nav2_costmap`, or with ``mask`` ``(H, W)`` the same map built with the occupied
        cells under the mask counted as free (``moving_obstacles_out_of_plan``)."""
        if mask is None:
            return self.nav2_costmap()
        lethal, unknown = self._occupancy_classes()
        # a full inflation: the incremental one (_inflated) keeps the map's own lethal cells
        base = inflation_costs(lethal & ~mask, self.mapper_.resolution_m, self._r_in, self.inflation_radius_m_,
                               self.config.inflation_cost_scaling_factor)
        return self._with_unknown(base, unknown)

    def _plan(self, t: float, pose: NDArray[np.float64], mode: str) -> bool:
        cfg = self.config
        goal = self.goals_[self.goal_index_]
        ros = self.mapper_.to_ros_int8()
        mask = self._moving_mask()
        if mask is not None and cfg.planner == "grid":
            rd = np.array(ros.data, copy=True)
            rd[mask & (rd > 0)] = 0
            ros = dataclasses.replace(ros, data=rd)
        attempts = [cfg.unknown_is_obstacle]
        if cfg.unknown_is_obstacle and cfg.unknown_fallback:
            attempts.append(False)
        reason = ""
        for strict in attempts:
            cc = dataclasses.replace(self.costmap_config_, unknown_is_obstacle=strict)
            try:
                if cfg.planner == "grid":
                    wp = plan_on_map(ros, pose[:2], goal, cc,
                                     start_snap_radius_m=cfg.start_snap_radius_m,
                                     goal_snap_radius_m=self._goal_snap_m, prune=cfg.prune,
                                     unknown_cost=0.0 if strict else cfg.unknown_cost)
                else:
                    wp = self._plan_nav2(pose, goal, strict, mask)
            except (NoPath, GoalOccupied, StartOccupied) as e:
                reason = f"{type(e).__name__}: {e}"
                continue
            except OutOfMap as e:
                reason = f"OutOfMap: {e}"
                break
            except PlanningError as e:  # pragma: no cover - any other planning failure
                reason = f"{type(e).__name__}: {e}"
                break
            # drop a first way point the robot already stands on
            if len(wp) > 1 and np.hypot(*(wp[0] - pose[:2])) < cfg.waypoint_tolerance_m:
                wp = wp[1:]
            self.path_ = wp
            self.path_optimistic_ = not strict
            self.follower_.set_plan(wp)
            self._plans.append((t, np.vstack([pose[None, :2], wp])))
            self.n_plans_ += 1
            if mode == "replan":
                self.n_replans_ += 1
            self.last_plan_t_ = t
            self.mode_ = "follow"
            self.unreachable_since_ = None
            self._snapshot(t)
            return True
        self.unreachable_reason_ = reason
        self.path_ = None
        return False

    def _plan_nav2(self, pose: NDArray[np.float64], goal: NDArray[np.float64], strict: bool,
                   mask: NDArray[np.bool_] | None = None) -> NDArray[np.float64]:
        """Way points ``(N, 2)`` (m) of the ``costmap`` or ``se2`` planner on :meth:`nav2_costmap`
        (unknown cells blocked when ``strict``; occupied cells under ``mask`` ``(H, W)`` free, see
        :meth:`_plan_costmap`); the last is ``goal`` itself."""
        cfg = self.config
        grid = self._plan_costmap(mask)
        data = np.asarray(grid.data)
        self.plan_fallback_ = False
        self.path_poses_ = None
        if cfg.planner == "se2":
            hc = dataclasses.replace(self._se2_cfg, allow_unknown=not strict)
            try:
                poses = None
                marked = self._wedge_marked(data, grid)
                if marked is not None:
                    try:
                        poses = self._se2_plan(marked, grid, pose, goal, hc)
                        self.n_wedge_plans_ += 1
                    except (NoPath, StartOccupied, GoalOccupied):
                        poses = None  # no path around the wedges: plan without them
                if poses is None:
                    poses = self._se2_plan(data, grid, pose, goal, hc)
            except (StartOccupied, GoalOccupied):
                self.plan_fallback_ = True  # the pose itself collides: plan for the inscribed disc
            else:
                self.path_poses_ = poses
                xy = poses[:, :2]
                keep = np.ones(len(xy), dtype=bool)
                keep[1:] = np.hypot(*np.diff(xy, axis=0).T) > 1e-9
                xy = xy[keep].copy()
                xy[-1] = goal
                return xy
        blocked, pen = costmap_cell_cost(data, cost_penalty=cfg.planner_cost_penalty,
                                         allow_unknown=not strict)
        pts = np.vstack([pose[None, :2], np.asarray(goal, float).reshape(1, 2)])
        ix, iy, ok = grid.world_to_cell(pts)
        if not ok[0]:
            raise OutOfMap(f"start {pts[0].round(3).tolist()} m is outside the map {grid.extent_m}")
        if not ok[1]:
            raise OutOfMap(f"goal {pts[1].round(3).tolist()} m is outside the map {grid.extent_m}")
        res = grid.resolution_m
        ends = []
        for k, (radius, err) in enumerate(((cfg.start_snap_radius_m, StartOccupied),
                                           (self._goal_snap_m, GoalOccupied))):
            c = (int(ix[k]), int(iy[k]))
            if blocked[c[1], c[0]]:
                snapped = snap_to_free(blocked, c, radius / res) if radius > 0 else None
                if snapped is None:
                    raise err(f"cell {c} is within the inscribed radius of an obstacle "
                              f"(no free cell within {radius:g} m)")
                c = snapped
            ends.append(c)
        r = astar(blocked, ends[0], ends[1], cell_cost=pen)
        cells = r.cells
        if cfg.prune and len(cells) > 2:
            # shortcuts only through cells of zero cost, so the path's cost does not change
            cells = prune_line_of_sight(blocked | (pen > 0), cells)
        xy = grid.cell_to_world(cells[:, 0], cells[:, 1])
        xy[-1] = goal
        return xy

    def _se2_plan(self, data: NDArray[np.uint8], grid: Grid, pose: NDArray[np.float64], goal: NDArray[np.float64],
                  hc: HybridAStarConfig) -> NDArray[np.float64]:
        """:func:`plan_se2` on ``data`` ``(H, W)``; with ``se2_clear_start``, when the footprint at
        ``pose`` touches a lethal cell, again with the lethal cells under it made passable (when
        that finds no path either, the first ``StartOccupied`` is raised)."""
        try:
            return plan_se2(data, grid.origin_xy_m, grid.resolution_m, self._poly, pose, goal, hc)
        except StartOccupied as e:
            if not self.config.se2_clear_start:
                raise
            first = e
        try:
            out = plan_se2(self._start_cleared(data, grid, pose), grid.origin_xy_m, grid.resolution_m,
                           self._poly, pose, goal, hc)
        except (NoPath, StartOccupied):
            raise first from None  # as without the option: the caller falls back to the disc planner
        self.n_start_cleared_ += 1
        return out

    def _footprint_cells(self, grid: Grid, pose: NDArray[np.float64], shape: tuple[int, int]) -> tuple[
            NDArray[np.intp], NDArray[np.intp]]:
        """Rows and columns of the cells the footprint at ``pose`` ``(3,)`` covers (any part of)."""
        res = grid.resolution_m
        c, s_ = math.cos(float(pose[2])), math.sin(float(pose[2]))
        poly = np.column_stack([pose[0] + c * self._poly[:, 0] - s_ * self._poly[:, 1],
                                pose[1] + s_ * self._poly[:, 0] + c * self._poly[:, 1]])
        h, w = shape
        lo = np.floor((poly.min(axis=0) - np.asarray(grid.origin_xy_m)) / res).astype(int) - 1
        hi = np.floor((poly.max(axis=0) - np.asarray(grid.origin_xy_m)) / res).astype(int) + 1
        xs = np.arange(max(lo[0], 0), min(hi[0], w - 1) + 1)
        ys = np.arange(max(lo[1], 0), min(hi[1], h - 1) + 1)
        gx, gy = np.meshgrid(xs, ys)
        ix, iy = gx.ravel(), gy.ravel()
        pts = np.column_stack([grid.origin_xy_m[0] + (ix + 0.5) * res, grid.origin_xy_m[1] + (iy + 0.5) * res])
        under = _near_polygon(pts, poly, res * math.sqrt(0.5))
        return iy[under], ix[under]

    def _start_cleared(self, data: NDArray[np.uint8], grid: Grid, pose: NDArray[np.float64]) -> NDArray[np.uint8]:
        """``data`` with the lethal cells under the footprint at ``pose`` set to the highest
        non-obstacle cost (the robot stands there; the grid counts partly covered cells)."""
        out = np.array(data, dtype=np.uint8, copy=True)
        iy, ix = self._footprint_cells(grid, pose, out.shape)
        hit = out[iy, ix] == LETHAL
        out[iy[hit], ix[hit]] = MAX_NON_OBSTACLE
        return out

    def _wedge_marked(self, data: NDArray[np.uint8], grid: Grid) -> NDArray[np.uint8] | None:
        """The cost map ``data`` ``(H, W)`` with the discs around the follower's repeated wedge
        spots (``avoid_wedge_count``) set lethal; None when off or there is none."""
        cfg = self.config
        spots = getattr(self.follower_, "wedge_spots_", None)
        if cfg.avoid_wedge_count is None or not spots:
            return None
        sp = np.asarray(spots, dtype=float).reshape(-1, 2)
        r = float(cfg.avoid_wedge_radius_m)
        near = np.hypot(sp[:, None, 0] - sp[None, :, 0], sp[:, None, 1] - sp[None, :, 1]) <= 2 * r
        hot = sp[near.sum(axis=1) >= cfg.avoid_wedge_count]
        if len(hot) == 0:
            return None
        h, w = data.shape
        res = grid.resolution_m
        cx = grid.origin_xy_m[0] + (np.arange(w) + 0.5) * res
        cy = grid.origin_xy_m[1] + (np.arange(h) + 0.5) * res
        out = np.array(data, dtype=np.uint8, copy=True)
        disc = np.zeros(out.shape, dtype=bool)
        for x, y in hot:  # cells whose square comes within r of the spot
            dx = np.maximum(np.abs(cx - x) - 0.5 * res, 0.0)
            dy = np.maximum(np.abs(cy - y) - 0.5 * res, 0.0)
            disc |= dy[:, None] ** 2 + dx[None, :] ** 2 <= r * r
        # never under the robot's own footprint: the plan starts where it stands
        fy, fx = self._footprint_cells(grid, np.asarray(self.pose_, dtype=float).reshape(3), out.shape)
        disc[fy, fx] = False
        out[disc] = LETHAL
        return out

    def _unreachable(self, t: float, obs: Observation) -> Command:
        cfg = self.config
        if self.unreachable_since_ is None:
            self.unreachable_since_ = t
            self._snapshot(t)
        self.mode_ = "unreachable"
        patience = cfg.unreachable_patience_s
        if patience is None:
            patience = 2 * math.pi / cfg.spin_w_radps
        if t - self.unreachable_since_ >= patience - 1e-9:
            self._tele("unreachable", obs)
            raise GoalUnreachable(str(self.unreachable_reason_))
        w = min(cfg.spin_w_radps, self.context_.robot.w_max_radps) if self.context_ else 0.0
        check = getattr(self.follower_, "checked_turn", None) if cfg.check_unreachable_turn else None
        if check is not None:
            w = float(check(self.pose_, w))
        self._tele("unreachable", obs)
        return Command(0.0, w, "unreachable")

    def _follow(self, obs: Observation, pose: NDArray[np.float64]) -> Command:
        o = obs if self.pf_ is None else dataclasses.replace(obs, pose=pose,
                                                             heading_rad=float(pose[2]))
        cmd = self.follower_.step(o)
        if cmd.mode == "goal":
            return cmd
        return Command(cmd.v_mps, cmd.w_radps, "follow")

    def _tele(self, mode: str, obs: Observation) -> None:
        remaining = np.nan
        if self.path_ is not None and self.mode_ == "follow":
            remaining = polyline_length(self._remaining(self.pose_))
        if mode == "goal":
            remaining = 0.0
        tel: dict[str, Any] = {
            "mode": mode,
            "n_plans": int(self.n_plans_),
            "n_replans": int(self.n_replans_),
            "path_remaining_m": float(remaining),
            "plan_unknown_free": bool(self.path_optimistic_) if self.path_ is not None else False,
            "pose_est_nav": np.asarray(self.pose_, dtype=float).copy(),
            "goal_index": int(self.goal_index_),
        }
        if self.config.planner != "grid":
            tel["plan_fallback"] = bool(self.plan_fallback_)
        tel.update(self.localizer_.telemetry())
        self.telemetry = tel


def _near_polygon(pts: NDArray[np.float64], poly: NDArray[np.float64], dist_m: float) -> NDArray[np.bool_]:
    """Whether each point ``(N, 2)`` lies inside the simple polygon ``(K, 2)`` or within
    ``dist_m`` of its boundary.

    >>> sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> _near_polygon(np.array([[0.5, 0.5], [1.05, 0.5], [1.5, 0.5]]), sq, 0.1).tolist()
    [True, True, False]
    """
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    a = np.asarray(poly, dtype=float).reshape(-1, 2)
    b = np.roll(a, -1, axis=0)
    px, py = p[:, 0:1], p[:, 1:2]
    ax, ay, bx, by = a[None, :, 0], a[None, :, 1], b[None, :, 0], b[None, :, 1]
    crosses = ((ay > py) != (by > py)) & (px < ax + (py - ay) * (bx - ax) / np.where(by == ay, 1e-300, by - ay))
    inside = np.count_nonzero(crosses, axis=1) % 2 == 1
    ex, ey = bx - ax, by - ay
    t = np.clip(((px - ax) * ex + (py - ay) * ey) / np.maximum(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
    d = np.hypot(px - (ax + t * ex), py - (ay + t * ey)).min(axis=1)
    return inside | (d <= dist_m)
