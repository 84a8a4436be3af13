"""Scenario files (YAML): schema, validation and the built-in library.

A scenario describes one run completely: robot, sensors, world, dynamic obstacles, task,
timing, navigator, faults, diagnosis and seed. Files are read with the safe C loader
(:func:`ftnav.fileio.load_yaml`: duplicate keys, aliases, depth and size refused) and
validated by pydantic models with ``extra="forbid"``; every error becomes a one-line
:class:`~ftnav.errors.ScenarioError` ``file: field: reason``. Angles are degrees at the file
boundary (``*_deg``) and radians everywhere inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ftnav.config import ConfigError, build_config, did_you_mean
from ftnav.control.registry import navigator_config, navigator_names
from ftnav.errors import ScenarioError
from ftnav.fileio import MAX_YAML_BYTES, load_yaml, read_input_bytes
from ftnav.robot.actuator import ActuatorConfig, WheelFault
from ftnav.robot.diffdrive import PRESETS, RobotParams
from ftnav.robot.proprio import EncoderConfig, HeadingConfig
from ftnav.sensors.faults import SensorFault
from ftnav.sensors.types import DepthConfig, LaserConfig
from ftnav.world.shapes import Circle, Polygon, Rect, Shape, Wall
from ftnav.world.world import DynamicObstacle, World

__all__ = ["ScenarioModel", "Scenario", "load_scenario", "builtin_names", "scenario_from_dict"]

# Physical ranges: every number that loads is one the simulator can integrate without overflow or
# NaN (1e6 m / 1e6 s is far beyond any robot scene; speeds and biases are robot-sized).
LIMIT = 1e6
Pos = Annotated[float, Field(strict=True, gt=0, le=LIMIT, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(strict=True, ge=0, le=LIMIT, allow_inf_nan=False)]
Finite = Annotated[float, Field(strict=True, ge=-LIMIT, le=LIMIT, allow_inf_nan=False)]
Speed = Annotated[float, Field(strict=True, ge=0, le=100.0, allow_inf_nan=False)]
"""m/s: up to 100 (a robot, not a projectile)."""
Bias = Annotated[float, Field(strict=True, ge=-10.0, le=10.0, allow_inf_nan=False)]
"""m/s: a wheel-speed bias up to 10 in magnitude."""
Resolution = Annotated[float, Field(strict=True, ge=1e-4, le=1e3, allow_inf_nan=False)]
"""m per cell."""
XY = tuple[Finite, Finite]
MAX_ITEMS = 100_000
"""Most obstacles, polygon points, path points or waypoints in one list."""


class _M(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RobotModel(_M):
    preset: Literal["paper", "qbot2", "jackal"] = "paper"
    wheel_base_m: Pos | None = None
    wheel_radius_m: Pos | None = None
    radius_m: Pos | None = None
    footprint_m: list[tuple[float, float]] | None = None  # polygon [[x, y], ...] in the base frame (m)
    v_wheel_max_mps: Pos | None = None
    a_wheel_max_mps2: Pos | None = None


class ActuatorModel(_M):
    tau_s: NonNeg = 0.0
    noise_std_mps: NonNeg = 0.002


class LaserModel(_M):
    fov_deg: Annotated[float, Field(strict=True, gt=0, le=360)] = 200.0
    n_beams: Annotated[int, Field(ge=1, le=100_000)] = 200
    range_min_m: NonNeg = 0.02
    range_max_m: Pos = 4.0
    noise_std_m: NonNeg = 0.005
    mount_x_m: Finite | None = None  # default: the robot's front (its radius for a disc, as in the paper)
    n_sectors: Annotated[int, Field(ge=0, le=3600)] = 20


class DepthModel(_M):
    n_cols: Annotated[int, Field(ge=1, le=10_000)] = 640
    fov_deg: Annotated[float, Field(strict=True, gt=0, lt=180)] = 57.0
    range_min_m: NonNeg = 0.5
    range_max_m: Pos = 6.0
    noise_std_m: NonNeg = 0.005
    mount_x_m: Finite = 0.0


class EncoderModel(_M):
    ticks_per_rev: Annotated[int, Field(ge=1, le=10**8)] = 2578
    slip_std: NonNeg = 0.002


class HeadingModel(_M):
    noise_std_deg: NonNeg = 0.3
    drift_std_degps: NonNeg = 0.0


class SensorsModel(_M):
    laser: LaserModel | None = LaserModel()
    depth: DepthModel | None = None
    encoders: EncoderModel = EncoderModel()
    heading: HeadingModel = HeadingModel()


class CircleModel(_M):
    type: Literal["circle"]
    center: XY
    radius: Pos


class RectModel(_M):
    type: Literal["rect"]
    center: XY
    size: tuple[Pos, Pos]
    yaw_deg: Finite = 0.0


class PolygonModel(_M):
    type: Literal["polygon"]
    points: list[XY] = Field(min_length=3, max_length=MAX_ITEMS)

    @model_validator(mode="after")
    def _simple(self) -> PolygonModel:
        reason = _polygon_problem(np.asarray(self.points, dtype=float))
        if reason:
            raise ValueError(reason)
        return self


def _polygon_problem(p: np.ndarray) -> str:
    """Why the polygon ``p`` ``(n, 2)`` (vertices in order, not closed) is not a simple polygon
    of positive area, or ``""``: a repeated consecutive vertex, (near) zero area, or two edges
    that cross or touch other than at their shared vertex.

    >>> _polygon_problem(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    ''
    >>> _polygon_problem(np.array([[0, 0], [2, 1], [2, 0], [0, 2]], float))
    'edges 0 and 2 cross (the polygon is self-intersecting)'
    """
    n = len(p)
    q = np.roll(p, -1, axis=0)
    d = q - p
    scale = max(float(np.abs(p).max()), 1.0)
    if np.any(np.hypot(d[:, 0], d[:, 1]) <= 1e-12 * scale):
        return "has a repeated consecutive vertex (a zero-length edge)"
    area = 0.5 * abs(float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1])))
    if area <= 1e-12 * scale * scale:
        return "has zero area"
    if n > 4000:  # the O(n^2) edge test below is for hand-written polygons
        return ""

    def orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.sign((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                       - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))

    for i in range(n - 2):
        j = np.arange(i + 2, n if i > 0 else n - 1)  # skip the two edges sharing a vertex with i
        if j.size == 0:
            continue
        a, b, c, e = p[i], q[i], p[j], q[j]
        o1, o2 = orient(a, b, c), orient(a, b, e)
        o3, o4 = orient(c, e, a[None, :]), orient(c, e, b[None, :])
        cross = (o1 * o2 <= 0) & (o3 * o4 <= 0)
        # collinear but disjoint segments pass the sign test: require overlapping bounding boxes
        lo1, hi1 = np.minimum(a, b), np.maximum(a, b)
        lo2, hi2 = np.minimum(c, e), np.maximum(c, e)
        boxes = np.all((lo1 <= hi2) & (lo2 <= hi1), axis=1)
        hit = np.flatnonzero(cross & boxes)
        if hit.size:
            return f"edges {i} and {int(j[hit[0]])} cross (the polygon is self-intersecting)"
    return ""


class WallModel(_M):
    type: Literal["wall"]
    start: XY
    end: XY

    @model_validator(mode="after")
    def _nonzero(self) -> WallModel:
        if self.start == self.end:
            raise ValueError("wall start and end are the same point")
        return self


ShapeModel = Annotated[CircleModel | RectModel | PolygonModel | WallModel, Field(discriminator="type")]


class MapModel(_M):
    file: Annotated[str, Field(min_length=1, max_length=4096)]
    format: Literal["ros", "movingai"] | None = None  # default: from the extension
    resolution_m: Resolution = 1.0  # MovingAI maps carry no resolution
    origin: XY = (0.0, 0.0)  # MovingAI only: world position of the map's lower-left corner


class WorldModel(_M):
    bounds: tuple[Finite, Finite, Finite, Finite] | None = None
    walls_around: bool = False
    obstacles: Annotated[list[ShapeModel], Field(max_length=MAX_ITEMS)] = []
    map: MapModel | None = None

    @field_validator("bounds")
    @classmethod
    def _bounds(cls, b: tuple[float, float, float, float] | None) -> Any:
        if b is not None and not (b[0] < b[1] and b[2] < b[3]):
            raise ValueError("bounds must be [x_min, x_max, y_min, y_max] with min < max")
        return b


class DynamicModel(_M):
    shape: ShapeModel
    appear_s: NonNeg = 0.0
    disappear_s: Pos | None = None
    path: Annotated[list[XY], Field(max_length=MAX_ITEMS)] = []
    speed_mps: Speed = 0.0
    loop: bool = False


class PoseModel(_M):
    x_m: Finite
    y_m: Finite
    theta_deg: Finite = 0.0


class PointModel(_M):
    x_m: Finite
    y_m: Finite


class NavigatorModel(_M):
    name: str = "gap"  # one of ftnav.control.registry.navigator_names()
    params: dict[str, Any] = {}  # validated against the navigator's registered config
    known_map: bool = False  # give the navigator the true static world as a map (AMCL-like use)
    known_map_resolution_m: Resolution = 0.05

    @field_validator("name")
    @classmethod
    def _registered(cls, name: str) -> str:
        if name not in navigator_names():
            raise ValueError(f"unknown navigator {name!r}{did_you_mean(name, navigator_names())}")
        return name


class FaultModel(_M):
    """One injected fault. ``kind: wheel`` (the default) is an actuator fault (bias and gain per
    wheel); the sensor kinds (:data:`ftnav.sensors.faults.SENSOR_FAULT_KINDS`) are
    ``frozen_laser`` (the last scan before onset repeats), ``stuck_encoder`` (the ``wheel``
    encoder's ticks stop advancing) and ``invalid_depth_row`` (every depth column NaN)."""

    kind: Literal["wheel", "frozen_laser", "stuck_encoder", "invalid_depth_row"] = "wheel"
    onset_s: NonNeg
    end_s: Pos | None = None
    bias_left_mps: Bias = 0.0
    bias_right_mps: Bias = 0.0
    gain_left: Annotated[float, Field(strict=True, ge=0, le=2)] = 1.0
    gain_right: Annotated[float, Field(strict=True, ge=0, le=2)] = 1.0
    wheel: Literal["left", "right", "both"] | None = None

    @model_validator(mode="after")
    def _fields_of_kind(self) -> FaultModel:
        actuator = {"bias_left_mps": 0.0, "bias_right_mps": 0.0, "gain_left": 1.0, "gain_right": 1.0}
        if self.kind != "wheel":
            for name, neutral in actuator.items():
                if getattr(self, name) != neutral:
                    raise ValueError(f"{name} applies to kind 'wheel' only, not {self.kind!r}")
        if self.wheel is not None and self.kind != "stuck_encoder":
            raise ValueError(f"wheel applies to kind 'stuck_encoder' only, not {self.kind!r}")
        return self


class DiagnosisModel(_M):
    enabled: bool = False
    accommodate: bool = False
    params: dict[str, Any] = {}


class ScenarioModel(_M):
    """The scenario file schema (see README, "Scenario format")."""

    name: str = "unnamed"
    summary: Annotated[str, Field(max_length=80)] = ""
    description: str = ""
    reproduces: str = ""
    robot: RobotModel = RobotModel()
    actuator: ActuatorModel = ActuatorModel()
    sensors: SensorsModel = SensorsModel()
    world: WorldModel = WorldModel()
    dynamic_obstacles: Annotated[list[DynamicModel], Field(max_length=10_000)] = []
    start: PoseModel
    goal: PointModel
    waypoints: Annotated[list[PointModel], Field(max_length=MAX_ITEMS)] = []
    goal_tolerance_m: Pos = 0.1
    time_limit_s: Annotated[float, Field(strict=True, gt=0, le=1e6)] = 300.0
    physics_dt_s: Annotated[float, Field(strict=True, ge=1e-5, le=1.0)] = 0.01
    control_dt_s: Annotated[float, Field(strict=True, gt=0, le=10.0)] = 0.1
    v_max_mps: Annotated[float, Field(strict=True, gt=0, le=100.0, allow_inf_nan=False)] | None = None
    navigator: NavigatorModel = NavigatorModel()
    faults: Annotated[list[FaultModel], Field(max_length=1000)] = []
    diagnosis: DiagnosisModel = DiagnosisModel()
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 0

    @model_validator(mode="after")
    def _timing(self) -> ScenarioModel:
        ratio = self.control_dt_s / self.physics_dt_s
        if ratio > 10_000:
            raise ConfigError("", "physics_dt_s", f"control_dt_s / physics_dt_s must be at most 10000 physics "
                              f"steps per control period, got {ratio:.3g}")
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError(
                "",
                "control_dt_s",
                f"control_dt_s ({self.control_dt_s}) must be a whole multiple of physics_dt_s ({self.physics_dt_s})"
            )
        return self


@dataclass(frozen=True)
class Scenario:
    """A validated scenario turned into runtime objects (SI units, radians)."""

    model: ScenarioModel
    source: str
    robot: RobotParams
    actuator: ActuatorConfig
    laser: LaserConfig | None
    depth: DepthConfig | None
    encoders: EncoderConfig
    heading: HeadingConfig
    world: World
    start_pose: np.ndarray
    waypoints_xy_m: np.ndarray
    faults: list[WheelFault] = field(default_factory=list)
    navigator_config: Any = None
    """``navigator.params`` validated into the registered navigator's config (at load)."""
    sensor_faults: tuple[SensorFault, ...] = ()
    """The injected sensor faults (``faults:`` entries of a sensor kind); ``faults`` holds the
    actuator ones."""

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def goal_xy_m(self) -> np.ndarray:
        return self.waypoints_xy_m[-1]

    @property
    def v_max_mps(self) -> float:
        return self.model.v_max_mps if self.model.v_max_mps is not None else self.robot.v_wheel_max_mps

    def with_navigator(self, name: str, params: dict[str, Any] | None = None) -> Scenario:
        """The same scenario with another navigator (validated like a file value)."""
        m = self.model.model_dump()
        same = name == self.model.navigator.name
        keep = self.model.navigator.params if same and params is None else (params or {})
        m["navigator"] = dict(m["navigator"], name=name, params=keep)
        return scenario_from_dict(m, self.source)

    def with_overrides(self, **top: Any) -> Scenario:
        m = self.model.model_dump()
        m.update(top)
        return scenario_from_dict(m, self.source)


def _shape(s: BaseModel) -> Shape:
    if isinstance(s, CircleModel):
        return Circle((s.center[0], s.center[1]), s.radius)
    if isinstance(s, RectModel):
        return Rect(s.center, s.size, math.radians(s.yaw_deg))
    if isinstance(s, PolygonModel):
        return Polygon(tuple((p[0], p[1]) for p in s.points))
    assert isinstance(s, WallModel)
    return Wall((s.start[0], s.start[1]), (s.end[0], s.end[1]))




def _load_map(m: MapModel, source: str):
    path = Path(m.file)
    if not path.is_absolute() and source and not source.startswith("builtin:"):
        path = Path(source).parent / path
    fmt = m.format or ("ros" if path.suffix in (".yaml", ".yml") else "movingai")
    if not path.exists():
        raise ScenarioError(source, "world.map.file", f"map file {str(path)!r} does not exist")
    if not path.is_file():
        raise ScenarioError(source, "world.map.file", f"{str(path)!r} is not a regular file")
    from ftnav.world.grid import Grid

    if fmt == "ros":
        from ftnav.world.rosmap import load_ros_map

        rm = load_ros_map(path)
        g = rm.grid
        if abs(g.origin_yaw_rad) > 1e-12:
            raise ScenarioError(source, "world.map.file", "a map with a rotated origin (yaw != 0) cannot be a world")
        # the true world: occupied and unknown cells are solid (unknown is outside the mapped area)
        data = np.asarray(g.data)
        return Grid((data == 100) | (data < 0), g.resolution_m, g.origin_xy_m)
    from ftnav.world.movingai import load_map

    return load_map(path, resolution_m=m.resolution_m, origin_xy_m=m.origin)


def _robot(rm: RobotModel, source: str) -> RobotParams:
    """The preset with the file's overrides; ``footprint_m`` (checked to be a simple polygon)
    and ``radius_m`` each replace the preset's footprint and cannot be given together."""
    over: dict[str, Any] = {k: v for k, v in rm.model_dump().items() if k != "preset" and v is not None}
    pts = over.pop("footprint_m", None)
    if pts is not None:
        if "radius_m" in over:
            raise ScenarioError(source, "robot.footprint_m", "give either footprint_m or radius_m, not both")
        from ftnav.robot.footprint import Footprint, footprint_problem

        problem = footprint_problem(np.asarray(pts, dtype=float).reshape(-1, 2))
        if problem is not None:
            raise ScenarioError(source, "robot.footprint_m", problem)
        over["footprint"] = Footprint.polygon(pts)
    return PRESETS[rm.preset].with_overrides(**over)


def _default_mount_x(robot: RobotParams) -> float:
    """The laser's default mount: the front of the footprint (its radius for a circle)."""
    fp = robot.footprint
    return robot.radius_m if fp is None or fp.is_circle else fp.front_m


def scenario_from_dict(raw: Any, source: str = "<dict>") -> Scenario:
    """Validate a parsed scenario mapping and build the runtime :class:`Scenario`."""
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", f"a scenario must be a mapping, got {type(raw).__name__}")
    m = build_config(ScenarioModel, raw, source, "")
    nav_config = navigator_config(m.navigator.name, m.navigator.params, source)

    robot = _robot(m.robot, source)
    laser = None
    if m.sensors.laser is not None:
        lm = m.sensors.laser
        if lm.range_min_m >= lm.range_max_m:
            raise ScenarioError(source, "sensors.laser.range_min_m", "must be smaller than range_max_m")
        laser = LaserConfig(
            fov_rad=math.radians(lm.fov_deg),
            n_beams=lm.n_beams,
            range_min_m=lm.range_min_m,
            range_max_m=lm.range_max_m,
            noise_std_m=lm.noise_std_m,
            mount_x_m=_default_mount_x(robot) if lm.mount_x_m is None else lm.mount_x_m,
            n_sectors=lm.n_sectors,
        )
    depth = None
    if m.sensors.depth is not None:
        dm = m.sensors.depth
        if dm.range_min_m >= dm.range_max_m:
            raise ScenarioError(source, "sensors.depth.range_min_m", "must be smaller than range_max_m")
        depth = DepthConfig(
            dm.n_cols, math.radians(dm.fov_deg), dm.range_min_m, dm.range_max_m, dm.noise_std_m, dm.mount_x_m
        )
    shapes = [_shape(s) for s in m.world.obstacles]
    if m.world.walls_around:
        if m.world.bounds is None:
            raise ScenarioError(source, "world.walls_around", "needs world.bounds")
        x0, x1, y0, y1 = m.world.bounds
        shapes += [
            Wall((x0, y0), (x1, y0)),
            Wall((x1, y0), (x1, y1)),
            Wall((x1, y1), (x0, y1)),
            Wall((x0, y1), (x0, y0)),
        ]
    raster = _load_map(m.world.map, source) if m.world.map is not None else None
    dyn = [
        DynamicObstacle(
            _shape(d.shape),
            d.appear_s,
            d.disappear_s if d.disappear_s is not None else math.inf,
            tuple((p[0], p[1]) for p in d.path),
            d.speed_mps,
            d.loop,
        )
        for d in m.dynamic_obstacles
    ]
    bounds = m.world.bounds
    if bounds is None and raster is not None:
        bounds = raster.extent_m
    world = World(shapes, dyn, raster, bounds)
    start = np.array([m.start.x_m, m.start.y_m, math.radians(m.start.theta_deg)])
    wps = np.array([[p.x_m, p.y_m] for p in m.waypoints] + [[m.goal.x_m, m.goal.y_m]], dtype=float)

    # semantic checks, with the obstacle named
    if m.world.walls_around and m.world.bounds is not None:
        x0, x1, y0, y1 = m.world.bounds
        named = [("start", start[:2])] + [
            ("goal" if i == len(wps) - 1 else f"waypoints[{i}]", wp) for i, wp in enumerate(wps)
        ]
        for fld, p in named:
            if not (x0 < p[0] < x1 and y0 < p[1] < y1):
                raise ScenarioError(
                    source, fld, f"({p[0]:g}, {p[1]:g}) is outside the walls of world.bounds "
                    f"[{x0:g}, {x1:g}, {y0:g}, {y1:g}] (walls_around is on): no navigator can get there"
                )
    fp = robot.footprint
    if fp is not None and not fp.is_circle:
        hit = world.footprint_obstacle(fp.points_m, start)
    else:
        hit = world.obstacle_containing(start[:2], robot.radius_m)
    if hit is not None:
        what = "the map" if hit == -1 else f"obstacle {hit}"
        raise ScenarioError(source, "start", f"robot footprint at start overlaps {what}")
    for i, wp in enumerate(wps):
        hit = world.obstacle_containing(wp, 0.0)
        if hit is not None:
            what = "the map" if hit == -1 else f"obstacle {hit}"
            fld = "goal" if i == len(wps) - 1 else f"waypoints[{i}]"
            raise ScenarioError(source, fld, f"is inside {what}")
    for i, f in enumerate(m.faults):
        if f.end_s is not None and f.end_s <= f.onset_s:
            raise ScenarioError(source, f"faults[{i}].end_s", "must be after onset_s")
    faults = [
        WheelFault(
            f.onset_s,
            f.bias_left_mps,
            f.bias_right_mps,
            f.gain_left,
            f.gain_right,
            f.end_s if f.end_s is not None else math.inf,
        )
        for f in m.faults
        if f.kind == "wheel"
    ]
    sensor_faults = []
    for i, f in enumerate(m.faults):
        if f.kind == "wheel":
            continue
        if f.kind == "frozen_laser" and laser is None:
            raise ScenarioError(source, f"faults[{i}].kind", "frozen_laser needs a laser in sensors")
        if f.kind == "invalid_depth_row" and depth is None:
            raise ScenarioError(source, f"faults[{i}].kind", "invalid_depth_row needs a depth sensor in sensors")
        sensor_faults.append(SensorFault(f.kind, f.onset_s, f.end_s if f.end_s is not None else math.inf,
                                         f.wheel or "both"))
    return Scenario(
        model=m,
        source=source,
        robot=robot,
        actuator=ActuatorConfig(m.actuator.tau_s, m.actuator.noise_std_mps),
        laser=laser,
        depth=depth,
        encoders=EncoderConfig(m.sensors.encoders.ticks_per_rev, m.sensors.encoders.slip_std),
        heading=HeadingConfig(
            math.radians(m.sensors.heading.noise_std_deg), math.radians(m.sensors.heading.drift_std_degps)
        ),
        world=world,
        start_pose=start,
        waypoints_xy_m=wps,
        faults=faults,
        navigator_config=nav_config,
        sensor_faults=tuple(sensor_faults),
    )


def _builtin_dir():
    return resources.files("ftnav") / "scenarios"


def builtin_names() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.name[:-5] for p in _builtin_dir().iterdir() if p.name.endswith(".yaml"))


def short_description(text: str, width: int = 72) -> str:
    """The first sentence of a scenario's description, cut to ``width`` characters at a word.

    >>> short_description("A room with one box. The robot drives around it to the goal.")
    'A room with one box.'
    >>> short_description("word " * 30, width=20)
    'word word word...'
    """
    flat = " ".join(str(text).split())
    end = flat.find(". ")
    first = flat if end < 0 else flat[: end + 1]
    if len(first) <= width:
        return first
    cut = first[: width - 3].rsplit(" ", 1)[0]
    return cut.rstrip(" ,;:") + "..."


def builtin_descriptions(short: bool = True) -> dict[str, str]:
    """``{name: description}`` of the built-in scenarios: one line each (``short``: the file's
    ``summary``, else the description's first sentence), or the whole description."""
    out = {}
    for n in builtin_names():
        raw = load_yaml((_builtin_dir() / f"{n}.yaml").read_text(), f"builtin:{n}", error=ScenarioError)
        text = str(raw.get("description", "") or "")
        if short:
            out[n] = str(raw.get("summary") or "") or short_description(text)
        else:
            out[n] = " ".join(text.split())
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, a YAML file by path, or ``barn:N`` (BARN world N from
    the folder named by ``FTNAV_BARN_DIR``).

    >>> load_scenario("default").name
    'default'
    """
    s = str(name_or_path)
    if s.startswith("barn:"):
        from ftnav.world.barn import parse_barn_ref
        from ftnav.world.barn_scenario import barn_scenario_dict

        return scenario_from_dict(barn_scenario_dict(parse_barn_ref(s)), s)
    p = Path(s)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.exists():
            raise ScenarioError(s, "", "file not found")
        source = s
        text = read_input_bytes(p, "", MAX_YAML_BYTES, ScenarioError, "scenario file")
    else:
        f = _builtin_dir() / f"{s}.yaml"
        if not f.is_file():
            raise ScenarioError(
                s, "", f"no such file and no built-in scenario of that name; built-ins: {', '.join(builtin_names())}"
            )
        source = f"builtin:{s}"
        text = f.read_text(encoding="utf-8")
    raw = load_yaml(text, source, error=ScenarioError)
    return scenario_from_dict(raw, source)
