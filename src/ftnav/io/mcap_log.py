"""A run as an MCAP file with ROS 2 message schemas (Foxglove opens it, ``ros2 bag play`` plays it).

The container is written by the maintained ``mcap`` / ``mcap-ros2-support`` packages
(:class:`mcap_ros2.writer.Writer`, CDR encoding, ``ros2`` profile); the schemas are the ROS 2
message definitions of :mod:`ftnav.io.ros2_msgdefs`. Every channel carries the
``offered_qos_profiles`` the ros2 profile asks for: ``/map``, ``/robot_map``, ``/tf_static`` and
``/goal`` are *transient local* (latched), the rest volatile, all reliable.

Time: a message of control step ``k`` is stamped (header and MCAP log time)
``start_time_ns + round(t_s[k] * 1e9)``; ``start_time_ns`` is the argument, else
``log.metadata["start_time_ns"]``, else 0 (the Unix epoch, so Foxglove shows run time since
1970-01-01 00:00:00).

Frames (REP 105): ``map`` (the world), ``odom`` (wheel odometry; it starts on the true start
pose, so ``map -> odom`` is the identity at t = 0 and then shows the odometry drift),
``base_link`` (the robot's reference point, the wheel-axle midpoint), ``laser`` (``mount_x_m``
ahead of ``base_link``, a static transform).

Topics (``K`` = control steps of the log; see ``docs/ecosystem.md`` for the full table):

=====================  ================================  ======================================
topic                  type                              messages
=====================  ================================  ======================================
``/tf_static``         tf2_msgs/msg/TFMessage            1: base_link -> laser
``/map``               nav_msgs/msg/OccupancyGrid        1 at t0: the true static world
``/goal``              geometry_msgs/msg/PoseStamped     1 at t0
``/scan``              sensor_msgs/msg/LaserScan         K (no-return beams are +inf, REP 117)
``/odom``              nav_msgs/msg/Odometry             K: odometry pose, measured twist
``/tf``                tf2_msgs/msg/TFMessage            K: map -> odom, odom -> base_link
``/ground_truth``      geometry_msgs/msg/PoseStamped     K: true pose in map
``/footprint``         geometry_msgs/msg/PolygonStamped  K: the robot's footprint at the true pose,
                                                         in map (a circle as a 32-gon)
``/pose_estimate``     geometry_msgs/msg/PoseStamped     K: the robot's own fused estimate
``/cmd_vel``           geometry_msgs/msg/Twist           K
``/robot_map``         nav_msgs/msg/OccupancyGrid        one per ``maps_t_s`` entry
``/plan``              nav_msgs/msg/Path                 one per ``plans_t_s`` entry
``/scene``             foxglove_msgs/msg/SceneUpdate     1 at t0 (world, goal), then K (robot,
                                                         trail segment, moving obstacles)
``/grid/map``          foxglove_msgs/msg/Grid            1 at t0: the true static world
``/grid/robot_map``    foxglove_msgs/msg/Grid            one per ``maps_t_s`` entry (and
``/grid/costmap``                                        its costmap, planned navigator)
``/ftnav/<name>``      std_msgs/msg/Float64,             each other per-step array: ``tel/nav/x``
                       Float64MultiArray or String       -> ``/ftnav/nav/x``, ``tel/diag/x`` ->
                                                         ``/ftnav/diag/x``, ``wheel_*`` ...
=====================  ================================  ======================================

A per-step array of shape ``(K,)`` becomes ``std_msgs/msg/Float64`` (booleans 0/1), ``(K, n)``
``std_msgs/msg/Float64MultiArray`` (one dimension labelled with the key, NaN = no value, e.g. the
padding of a variable number of gaps) and text ``std_msgs/msg/String``; Foxglove's Plot panel
takes ``/ftnav/diag/residual.data[0]``. A telemetry array shorter than ``K`` (no row at the final
sample) is aligned from the first step.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.fileio import atomic_write_bytes
from ftnav.io import MissingExtraError
from ftnav.io.ros2_msgdefs import full_name, msgdef_text
from ftnav.io.scene import (
    costmap_config_for,
    costmap_of,
    dynamic_entity,
    grid_message,
    robot_entity,
    scene_update,
    trail_entity,
    world_entities,
)
from ftnav.robot.diffdrive import wheels_to_twist
from ftnav.sim.log import RunLog
from ftnav.world.rasterize import world_occupancy

__all__ = ["write_mcap", "map_to_odom", "yaw_quaternion", "stamp", "qos_yaml", "StepGeometry", "step_messages",
           "signal_message", "static_messages", "map_messages", "LATCHED"]

#: Topics written once (or once per snapshot) and kept by ROS 2 players (transient local).
LATCHED = frozenset({"/tf_static", "/map", "/goal", "/robot_map"})

#: Log arrays that have their own ROS topic (everything else per-step goes to ``/ftnav/...``).
_DEDICATED = {
    "t_s",
    "pose_true",
    "pose_odom",
    "pose_est",
    "cmd_v_mps",
    "cmd_w_radps",
    "laser_ranges_m",
    "maps_t_s",
    "maps",
    "plans_t_s",
}


def stamp(t_ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` of a time in nanoseconds.

    >>> stamp(1_500_000_000)
    {'sec': 1, 'nanosec': 500000000}
    """
    return {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}


def yaw_quaternion(yaw_rad: float) -> dict[str, float]:
    """``geometry_msgs/Quaternion`` of a rotation by ``yaw_rad`` about z.

    >>> q = yaw_quaternion(math.pi / 2); round(q["z"], 6), round(q["w"], 6)
    (0.707107, 0.707107)
    """
    return {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw_rad), "w": math.cos(0.5 * yaw_rad)}


def map_to_odom(
    pose_true: NDArray[np.float64], pose_odom: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The ``map -> odom`` transforms ``(K, 3)`` ``[x_m, y_m, yaw_rad]`` that put each odometry
    pose ``(K, 3)`` (in ``odom``) on the true pose ``(K, 3)`` (in ``map``):
    ``T_map_odom = T_map_base * inverse(T_odom_base)``.

    >>> t = map_to_odom(np.array([[1.0, 1.0, np.pi / 2]]), np.array([[1.0, 0.0, 0.0]]))
    >>> np.round(t, 6).tolist()
    [[1.0, 0.0, 1.570796]]
    """
    pt = np.atleast_2d(np.asarray(pose_true, dtype=float))
    po = np.atleast_2d(np.asarray(pose_odom, dtype=float))
    th = pt[:, 2] - po[:, 2]
    c, s = np.cos(th), np.sin(th)
    x = pt[:, 0] - (c * po[:, 0] - s * po[:, 1])
    y = pt[:, 1] - (s * po[:, 0] + c * po[:, 1])
    return np.column_stack([x, y, np.arctan2(np.sin(th), np.cos(th))])


def qos_yaml(latched: bool) -> str:
    """The ``offered_qos_profiles`` string rosbag2 stores per topic (reliable; transient local
    when ``latched``, else volatile; keep last; durations 0 = unspecified)."""
    dur = "{sec: 0, nsec: 0}"
    return (
        f"- history: 1\n  depth: {1 if latched else 10}\n  reliability: 1\n"
        f"  durability: {1 if latched else 2}\n  deadline: {dur}\n  lifespan: {dur}\n"
        f"  liveliness: 1\n  liveliness_lease_duration: {dur}\n"
        "  avoid_ros_namespace_conventions: false"
    )


class _Out:
    """Thin state around :class:`mcap_ros2.writer.Writer`: one schema per type, one channel per
    topic registered with its QoS metadata, message counts; messages are queued and written in
    time order by :meth:`flush` (stable: equal times keep the order they were queued in)."""

    def __init__(self, writer: Any) -> None:
        self.w = writer
        self.schemas: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self.queue: list[tuple[int, int, str, Any, dict[str, Any], int]] = []

    def channel(self, topic: str, typ: str, latched: bool = False) -> Any:
        if typ not in self.schemas:
            self.schemas[typ] = self.w.register_msgdef(full_name(typ), msgdef_text(typ))
        schema = self.schemas[typ]
        if topic not in self.counts:
            self.counts[topic] = 0
            # mcap-ros2-support registers channels on first write without metadata; register
            # ours first, with the QoS the ros2 profile requires (checked by the tests).
            inner = getattr(self.w, "_writer", None)
            ids = getattr(self.w, "_channel_ids", None)
            if inner is not None and isinstance(ids, dict):
                ids[topic] = inner.register_channel(
                    topic=topic,
                    message_encoding="cdr",
                    schema_id=schema.id,
                    metadata={"offered_qos_profiles": qos_yaml(latched)},
                )
        return schema

    def write(
        self, topic: str, typ: str, msg: dict[str, Any], t_ns: int, latched: bool = False
    ) -> None:
        schema = self.channel(topic, typ, latched)
        self.queue.append((int(t_ns), len(self.queue), topic, schema, msg, self.counts[topic]))
        self.counts[topic] += 1

    def flush(self) -> None:
        self.queue.sort(key=lambda q: (q[0], q[1]))
        for t_ns, _, topic, schema, msg, seq in self.queue:
            self.w.write_message(topic, schema, msg, log_time=t_ns, publish_time=t_ns, sequence=seq)
        self.queue.clear()


def _header(t_ns: int, frame: str) -> dict[str, Any]:
    return {"stamp": stamp(t_ns), "frame_id": frame}


def _pose(x: float, y: float, yaw: float) -> dict[str, Any]:
    return {
        "position": {"x": float(x), "y": float(y), "z": 0.0},
        "orientation": yaw_quaternion(float(yaw)),
    }


def _tf(
    t_ns: int, parent: str, child: str, x: float, y: float, yaw: float, z: float = 0.0
) -> dict[str, Any]:
    return {
        "header": _header(t_ns, parent),
        "child_frame_id": child,
        "transform": {
            "translation": {"x": float(x), "y": float(y), "z": float(z)},
            "rotation": yaw_quaternion(float(yaw)),
        },
    }


def _grid_msg(
    t_ns: int, data: NDArray[Any], res: float, origin: tuple[float, float]
) -> dict[str, Any]:
    h, w = data.shape
    return {
        "header": _header(t_ns, "map"),
        "info": {
            "map_load_time": stamp(t_ns),
            "resolution": float(res),
            "width": int(w),
            "height": int(h),
            "origin": _pose(origin[0], origin[1], 0.0),
        },
        "data": np.asarray(data, dtype=np.int8).ravel().tolist(),
    }


def _path_msg(t_ns: int, xy: NDArray[np.float64]) -> dict[str, Any]:
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if xy.shape[0] > 1:
        d = np.diff(xy, axis=0)
        yaw = np.arctan2(d[:, 1], d[:, 0])
        yaw = np.append(yaw, yaw[-1])
    else:
        yaw = np.zeros(xy.shape[0])
    return {
        "header": _header(t_ns, "map"),
        "poses": [
            {"header": _header(t_ns, "map"), "pose": _pose(p[0], p[1], a)}
            for p, a in zip(xy, yaw, strict=True)
        ],
    }


def _scan_geometry(meta: dict[str, Any], path: str) -> tuple[float, float, float]:
    a = np.asarray(meta["angles_rad"], dtype=float)
    if a.size < 2:
        return float(a[0]) if a.size else 0.0, float(a[0]) if a.size else 0.0, 0.0
    inc = (a[-1] - a[0]) / (a.size - 1)
    if not np.allclose(np.diff(a), inc, atol=1e-9):
        raise InputError(
            path,
            "metadata.laser.angles_rad",
            "beams are not evenly spaced; a LaserScan cannot hold them",
        )
    return float(a[0]), float(a[-1]), float(inc)


def _footprint(scenario: Any, meta: dict[str, Any]) -> Any:
    """The robot's :class:`~ftnav.robot.footprint.Footprint`: the scenario's, else from the log
    metadata (``robot.footprint_m`` or ``robot.radius_m``), else None."""
    from ftnav.robot.footprint import Footprint

    if scenario is not None:
        return scenario.robot.footprint
    robot = meta.get("robot") or {}
    if robot.get("footprint_m"):
        return Footprint.polygon(robot["footprint_m"])
    if robot.get("radius_m"):
        return Footprint.circle(float(robot["radius_m"]))
    return None


def _queue(out: _Out, topic: str, typ: str, msg: dict[str, Any], t_ns: int) -> None:
    out.write(topic, typ, msg, t_ns, latched=topic in LATCHED)


@dataclass(frozen=True, slots=True)
class StepGeometry:
    """What every step's messages need besides the step's own values: the scan's angles
    (rad) and ranges (m), the control period (s), the wheel base (m), and for the scene the
    robot radius (m) and the world (None: no ``/scene`` per step)."""

    has_laser: bool = False
    angle_min_rad: float = 0.0
    angle_max_rad: float = 0.0
    angle_increment_rad: float = 0.0
    range_min_m: float = 0.0
    range_max_m: float = 0.0
    scan_time_s: float = 0.0
    wheel_base_m: float = 0.0
    robot_radius_m: float = 0.0
    world: Any = None
    footprint: Any = None  # the robot's Footprint: /footprint per step when set

    @classmethod
    def from_meta(cls, meta: dict[str, Any], path: str, scenario: Any = None) -> StepGeometry:
        """From a run log's metadata (``laser``, ``robot``, ``control_dt_s``); ``path`` names
        the file in errors."""
        laser = meta.get("laser") or {}
        amin = amax = ainc = 0.0
        if laser:
            amin, amax, ainc = _scan_geometry(laser, path)
        robot = meta.get("robot", {}) or {}
        return cls(
            has_laser=bool(laser),
            angle_min_rad=amin,
            angle_max_rad=amax,
            angle_increment_rad=ainc,
            range_min_m=float(laser.get("range_min_m", 0.0)) if laser else 0.0,
            range_max_m=float(laser.get("range_max_m", 0.0)) if laser else 0.0,
            scan_time_s=float(meta.get("control_dt_s", 0.0) or 0.0),
            wheel_base_m=float(robot.get("wheel_base_m", 0.0) or 0.0),
            robot_radius_m=float(robot.get("radius_m", 0.0) or 0.0),
            world=None if scenario is None else scenario.world,
            footprint=_footprint(scenario, meta),
        )


def static_messages(
    t_ns: int, meta: dict[str, Any], scenario: Any = None, map_resolution_m: float = 0.05
) -> list[tuple[str, str, dict[str, Any]]]:
    """The messages written once at ``t_ns``: ``/tf_static``, ``/map`` and ``/grid/map`` (the
    true static world, with a scenario), ``/goal``, and ``/scene``'s ``world`` and ``goal``."""
    laser: dict[str, Any] = meta.get("laser") or {}
    mount_x = float(laser["mount_x_m"]) if laser else 0.0
    msgs: list[tuple[str, str, dict[str, Any]]] = [
        ("/tf_static", "tf2_msgs/TFMessage", {"transforms": [_tf(t_ns, "base_link", "laser", mount_x, 0.0, 0.0)]})
    ]
    if scenario is not None:
        g = world_occupancy(scenario.world, map_resolution_m)
        msgs.append(("/map", "nav_msgs/OccupancyGrid", _grid_msg(t_ns, g.data, g.resolution_m, g.origin_xy_m)))
        msgs.append(("/grid/map", "foxglove_msgs/Grid", grid_message(t_ns, g.data, g.resolution_m, g.origin_xy_m)))
    goal = meta.get("goal_xy_m")
    if goal is not None:
        pose = {"header": _header(t_ns, "map"), "pose": _pose(goal[0], goal[1], 0.0)}
        msgs.append(("/goal", "geometry_msgs/PoseStamped", pose))
    if scenario is not None:
        ents = world_entities(scenario.world, goal, float(meta.get("goal_tolerance_m", 0.0) or 0.0), t_ns)
        msgs.append(("/scene", "foxglove_msgs/SceneUpdate", scene_update(ents)))
    return msgs


def step_messages(
    k: int,
    t_ns: int,
    geo: StepGeometry,
    *,
    pose_true: NDArray[np.float64] | None,
    pose_odom: NDArray[np.float64] | None,
    pose_est: NDArray[np.float64] | None,
    ranges_m: NDArray[np.float64] | None,
    wheel_meas_mps: NDArray[np.float64] | None,
    cmd: tuple[float, float] | None,
    prev_xy_m: NDArray[np.float64] | None = None,
    t_s: float = 0.0,
) -> list[tuple[str, str, dict[str, Any]]]:
    """The messages of log row ``k`` stamped ``t_ns``: ``/scan``, ``/odom``, ``/tf``,
    ``/ground_truth``, ``/pose_estimate``, ``/cmd_vel`` (ROS 2 types) and, when ``geo.world``
    is set, ``/scene`` (the robot, the trail segment from ``prev_xy_m`` (2,), the moving
    obstacles at ``t_s``). Poses are ``(3,)`` ``[x_m, y_m, theta_rad]``, ranges ``(n_beams,)``,
    wheel speeds ``(2,)`` m/s, ``cmd`` is ``(v_mps, w_radps)``; a None value skips its topic.
    The MCAP writer and the live server both build their messages here."""
    out: list[tuple[str, str, dict[str, Any]]] = []
    if ranges_m is not None and geo.has_laser:
        r = np.where(ranges_m >= geo.range_max_m, np.inf, ranges_m)
        out.append((
            "/scan",
            "sensor_msgs/LaserScan",
            {
                "header": _header(t_ns, "laser"),
                "angle_min": geo.angle_min_rad,
                "angle_max": geo.angle_max_rad,
                "angle_increment": geo.angle_increment_rad,
                "time_increment": 0.0,
                "scan_time": geo.scan_time_s,
                "range_min": geo.range_min_m,
                "range_max": geo.range_max_m,
                "ranges": r.astype(np.float32).tolist(),
                "intensities": [],
            },
        ))
    if pose_odom is not None:
        v = w = 0.0
        if wheel_meas_mps is not None and geo.wheel_base_m > 0:
            v, w = (float(u) for u in wheels_to_twist(wheel_meas_mps[0], wheel_meas_mps[1], geo.wheel_base_m))
        cov = [0.0] * 36
        out.append((
            "/odom",
            "nav_msgs/Odometry",
            {
                "header": _header(t_ns, "odom"),
                "child_frame_id": "base_link",
                "pose": {"pose": _pose(*pose_odom), "covariance": cov},
                "twist": {
                    "twist": {"linear": {"x": v, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": w}},
                    "covariance": cov,
                },
            },
        ))
    tfs = []
    if pose_true is not None and pose_odom is not None:
        tfs.append(_tf(t_ns, "map", "odom", *map_to_odom(pose_true, pose_odom)[0]))
    if pose_odom is not None:
        tfs.append(_tf(t_ns, "odom", "base_link", *pose_odom))
    elif pose_true is not None:
        tfs.append(_tf(t_ns, "map", "base_link", *pose_true))
    if tfs:
        out.append(("/tf", "tf2_msgs/TFMessage", {"transforms": tfs}))
    if pose_true is not None:
        out.append(("/ground_truth", "geometry_msgs/PoseStamped", _stamped(t_ns, pose_true)))
    if pose_true is not None and geo.footprint is not None:
        poly = geo.footprint.at(pose_true, n_circle=32)
        out.append(("/footprint", "geometry_msgs/PolygonStamped",
                    {"header": _header(t_ns, "map"),
                     "polygon": {"points": [{"x": float(x), "y": float(y), "z": 0.0} for x, y in poly]}}))
    if pose_est is not None:
        out.append(("/pose_estimate", "geometry_msgs/PoseStamped", _stamped(t_ns, pose_est)))
    if cmd is not None:
        out.append((
            "/cmd_vel",
            "geometry_msgs/Twist",
            {"linear": {"x": float(cmd[0]), "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": float(cmd[1])}},
        ))
    if geo.world is not None and pose_true is not None:
        ents = [robot_entity(pose_true, geo.robot_radius_m, t_ns)]
        if prev_xy_m is not None:
            ents.append(trail_entity(k, prev_xy_m, pose_true[:2], t_ns))
        if geo.world.has_dynamic:
            ents.append(dynamic_entity(geo.world, t_s, t_ns))
        out.append(("/scene", "foxglove_msgs/SceneUpdate", scene_update(ents)))
    return out


def _stamped(t_ns: int, pose: NDArray[np.float64]) -> dict[str, Any]:
    return {"header": _header(t_ns, "map"), "pose": _pose(*pose)}


def map_messages(
    t_ns: int, data: NDArray[Any], resolution_m: float, origin_xy_m: tuple[float, float], costmap_config: Any = None
) -> list[tuple[str, str, dict[str, Any]]]:
    """One snapshot ``(H, W)`` (ROS values) of the navigator's map: ``/robot_map``
    (OccupancyGrid), ``/grid/robot_map`` and, with a costmap config, ``/grid/costmap``
    (``foxglove_msgs/Grid``; 100 = blocked for the robot's centre)."""
    out = [
        ("/robot_map", "nav_msgs/OccupancyGrid", _grid_msg(t_ns, data, resolution_m, origin_xy_m)),
        ("/grid/robot_map", "foxglove_msgs/Grid", grid_message(t_ns, data, resolution_m, origin_xy_m)),
    ]
    if costmap_config is not None:
        cm = costmap_of(data, resolution_m, origin_xy_m, costmap_config)
        out.append(("/grid/costmap", "foxglove_msgs/Grid", grid_message(t_ns, cm, resolution_m, origin_xy_m)))
    return out


def plan_message(t_ns: int, xy_m: NDArray[np.float64]) -> tuple[str, str, dict[str, Any]]:
    """``/plan`` (nav_msgs/Path in ``map``) of a path ``(N, 2)`` m."""
    return ("/plan", "nav_msgs/Path", _path_msg(t_ns, xy_m))


def signal_message(key: str, value: Any) -> tuple[str, str, dict[str, Any]] | None:
    """The ``/ftnav/...`` message of one row of the per-step array ``key``: a number (or bool)
    is ``std_msgs/Float64``, a 1-D array ``std_msgs/Float64MultiArray`` (dimension labelled with
    the key's last part), text ``std_msgs/String``; None for anything else.

    >>> signal_message("tel/diag/alarm", True)
    ('/ftnav/diag/alarm', 'std_msgs/Float64', {'data': 1.0})
    """
    topic = _numeric_topic(key)
    if isinstance(value, (str, np.str_)):
        return topic, "std_msgs/String", {"data": str(value)}
    a = np.asarray(value)
    if a.dtype.kind not in "biuf":
        return None
    if a.ndim == 0:
        return topic, "std_msgs/Float64", {"data": float(a)}
    if a.ndim != 1:
        return None
    n = a.shape[0]
    name = key.rsplit("/", 1)[-1]
    return (
        topic,
        "std_msgs/Float64MultiArray",
        {
            "layout": {"dim": [{"label": name, "size": n, "stride": n}], "data_offset": 0},
            "data": a.astype(float).tolist(),
        },
    )


def _numeric_topic(key: str) -> str:
    if key.startswith("tel/"):
        key = key[4:]
    return "/ftnav/" + "".join(c if (c.isalnum() or c in "/_") else "_" for c in key)


def write_mcap(
    result: Any,
    path: str | Path,
    start_time_ns: int | None = None,
    map_resolution_m: float = 0.05,
) -> dict[str, int]:
    """Write a finished run as an MCAP file (ROS 2 schemas, CDR) at ``path``, atomically.

    Parameters
    ----------
    result : RunResult or RunLog
        A finished run (its scenario gives the world for ``/map``); a bare :class:`RunLog`
        gets no ``/map``.
    path : str or Path
        Output file, conventionally ``*.mcap``.
    start_time_ns : int, optional
        Epoch of ``t_s = 0`` (ns since 1970); default ``log.metadata["start_time_ns"]`` or 0.
    map_resolution_m : float
        Cell side (m) of the rasterised true world on ``/map`` (a raster world keeps its own).

    Returns
    -------
    dict
        Messages written per topic.

    Raises
    ------
    MissingExtraError
        When ``mcap`` / ``mcap-ros2-support`` are not installed (``pip install ftnav[mcap]``).

    Examples
    --------
    >>> import tempfile, os
    >>> from ftnav.scenario import load_scenario
    >>> from ftnav.sim.factory import make_navigator
    >>> from ftnav.sim.loop import run
    >>> sc = load_scenario("default").with_overrides(time_limit_s=0.3)
    >>> res = run(sc, navigator=make_navigator("goto"), seed=0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     counts = write_mcap(res, os.path.join(d, "run.mcap"))
    >>> counts["/scan"] == res.log.n_steps, counts["/map"]
    (True, 1)
    """
    try:
        from mcap_ros2.writer import Writer
    except ImportError:
        raise MissingExtraError("writing MCAP files", "mcap-ros2-support", "mcap") from None
    log: RunLog = result.log if hasattr(result, "log") else result
    scenario = getattr(result, "scenario", None)
    meta = log.metadata
    spath = str(path)
    if "t_s" not in log:
        raise InputError(spath, "t_s", "the run log has no time stamps")
    t_s = np.asarray(log["t_s"], dtype=float)
    k_steps = t_s.shape[0]
    t0 = int(start_time_ns if start_time_ns is not None else meta.get("start_time_ns", 0))
    tns = t0 + np.round(t_s * 1e9).astype(np.int64)
    t_first = int(tns[0]) if k_steps else t0

    buf = io.BytesIO()
    writer = Writer(buf)
    out = _Out(writer)
    writer.add_metadata(
        "ftnav",
        {
            k: str(meta.get(k, ""))
            for k in (
                "scenario",
                "source",
                "navigator",
                "seed",
                "outcome",
                "reason",
                "control_dt_s",
            )
        },
    )

    # -- latched, at t0 ------------------------------------------------------------------------
    geo = StepGeometry.from_meta(meta, spath, scenario)
    for topic, typ, msg in static_messages(t_first, meta, scenario, map_resolution_m):
        _queue(out, topic, typ, msg, t_first)

    # -- per control step ------------------------------------------------------------------------
    def col(key: str) -> NDArray[np.float64] | None:
        return np.asarray(log[key], dtype=float) if key in log else None

    pose_true, pose_odom, pose_est = col("pose_true"), col("pose_odom"), col("pose_est")
    ranges = col("laser_ranges_m") if geo.has_laser else None
    meas = col("wheel_meas_mps")
    has_cmd = "cmd_v_mps" in log and "cmd_w_radps" in log
    for k in range(k_steps):
        tk = int(tns[k])
        msgs = step_messages(
            k,
            tk,
            geo,
            pose_true=None if pose_true is None else pose_true[k],
            pose_odom=None if pose_odom is None else pose_odom[k],
            pose_est=None if pose_est is None else pose_est[k],
            ranges_m=None if ranges is None else ranges[k],
            wheel_meas_mps=None if meas is None else meas[k],
            cmd=(float(log["cmd_v_mps"][k]), float(log["cmd_w_radps"][k])) if has_cmd else None,
            prev_xy_m=None if (pose_true is None or k == 0) else pose_true[k - 1, :2],
            t_s=float(t_s[k]),
        )
        for topic, typ, msg in msgs:
            _queue(out, topic, typ, msg, tk)

    # -- sparse histories -------------------------------------------------------------------------
    if "maps_t_s" in log and "maps" in log:
        mg = meta.get("map_grid")
        if not mg:
            raise InputError(
                spath,
                "metadata.map_grid",
                "the log has maps but no map_grid (resolution_m, origin_xy_m)",
            )
        res, origin = (
            float(mg["resolution_m"]),
            (float(mg["origin_xy_m"][0]), float(mg["origin_xy_m"][1])),
        )
        cm_cfg = costmap_config_for(scenario)
        for tm, m in zip(np.asarray(log["maps_t_s"], dtype=float), log["maps"], strict=True):
            tk = t0 + int(round(tm * 1e9))
            for topic, typ, msg in map_messages(tk, m, res, origin, cm_cfg):
                _queue(out, topic, typ, msg, tk)
    if "plans_t_s" in log:
        for i, tp in enumerate(np.asarray(log["plans_t_s"], dtype=float)):
            key = f"plans/{i}"
            if key not in log:
                raise InputError(spath, key, f"plans_t_s has {i + 1}+ entries but {key} is missing")
            tk = t0 + int(round(tp * 1e9))
            out.write("/plan", "nav_msgs/Path", _path_msg(tk, log[key]), tk)

    # -- everything else per step: numeric and text topics ----------------------------------------
    for key in sorted(log.arrays):
        if key in _DEDICATED or key.startswith("plans/"):
            continue
        a = np.asarray(log.arrays[key])
        if a.ndim == 0 or a.shape[0] > k_steps or a.ndim > 2:
            continue
        if a.dtype.kind not in "USbiuf":
            continue
        if a.dtype.kind in "biuf":
            a = a.astype(float)
        for k in range(a.shape[0]):
            sig = signal_message(key, a[k])
            if sig is not None:
                out.write(sig[0], sig[1], sig[2], int(tns[k]))
    out.flush()
    writer.finish()
    atomic_write_bytes(path, buf.getvalue())
    return dict(out.counts)
