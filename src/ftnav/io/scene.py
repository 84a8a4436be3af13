"""Foxglove's scene and grid messages, shared by the MCAP writer and the live server.

Foxglove's schemas in their ROS 2 form (package ``foxglove_msgs``, definitions in
:data:`ftnav.io.ros2_msgdefs.FOXGLOVE_MSGDEFS`, CDR like every other topic, so ``rosbags`` and
``ros2 bag`` still read the file) for what ROS has no type for: the world, the robot's
footprint, the trail and the goal as one ``foxglove_msgs/SceneUpdate`` topic, and occupancy
maps / costmaps as ``foxglove_msgs/Grid``. Each builder returns the message as a dict, so
:mod:`ftnav.io.mcap_log` stores exactly what :mod:`ftnav.io.live` streams.

Topics: ``/scene`` (entities ``world``, ``goal``, ``robot``, ``dynamic`` and one ``trail/<k>``
segment per step, all in frame ``map``), ``/grid/map`` (the true static world), and, when the
navigator keeps a map, ``/grid/robot_map`` and ``/grid/costmap`` at each of its snapshots.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "timestamp",
    "grid_message",
    "world_entities",
    "robot_entity",
    "trail_entity",
    "scene_update",
    "costmap_of",
    "costmap_config_for",
    "dynamic_entity",
]

def timestamp(t_ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` of a time in nanoseconds.

    >>> timestamp(2_000_000_001)
    {'sec': 2, 'nanosec': 1}
    """
    return {"sec": int(t_ns // 1_000_000_000), "nanosec": int(t_ns % 1_000_000_000)}


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> dict[str, Any]:
    return {
        "position": {"x": float(x), "y": float(y), "z": float(z)},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw), "w": math.cos(0.5 * yaw)},
    }


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def grid_message(
    t_ns: int, data: NDArray[Any], resolution_m: float, origin_xy_m: tuple[float, float]
) -> dict[str, Any]:
    """A ``foxglove_msgs/Grid`` in frame ``map`` of a ``(H, W)`` grid indexed ``[iy, ix]`` whose cell
    (0, 0) has its lower-left corner at ``origin_xy_m`` (m): one ``uint8`` field ``value``
    (ROS occupancy 0..100, unknown -1 stored as 255).

    >>> m = grid_message(0, np.array([[0, 100, -1]], np.int8), 0.5, (1.0, 2.0))
    >>> m["column_count"], m["cell_size"], m["data"].hex()
    (3, {'x': 0.5, 'y': 0.5}, '0064ff')
    """
    a = np.ascontiguousarray(np.asarray(data).astype(np.int16).astype(np.uint8))
    h, w = a.shape
    return {
        "timestamp": timestamp(t_ns),
        "frame_id": "map",
        "pose": _pose(origin_xy_m[0], origin_xy_m[1], 0.0),
        "column_count": int(w),
        "cell_size": {"x": float(resolution_m), "y": float(resolution_m)},
        "row_stride": int(w),
        "cell_stride": 1,
        "fields": [{"name": "value", "offset": 0, "type": 1}],
        "data": a.tobytes(),
    }


def _entity(t_ns: int, eid: str, **prims: list[dict[str, Any]]) -> dict[str, Any]:
    ent: dict[str, Any] = {
        "timestamp": timestamp(t_ns),
        "frame_id": "map",
        "id": eid,
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": False,
        "metadata": [],
    }
    for key in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        ent[key] = prims.get(key, [])
    return ent


def _shape_prims(prim: Any, height_m: float, color: dict[str, float]) -> dict[str, list[dict[str, Any]]]:
    cyl = [
        {
            "pose": _pose(c[0], c[1], 0.0, 0.5 * height_m),
            "size": {"x": 2 * c[2], "y": 2 * c[2], "z": height_m},
            "bottom_scale": 1.0,
            "top_scale": 1.0,
            "color": color,
        }
        for c in np.asarray(prim.circles, dtype=float).reshape(-1, 3)
    ]
    seg = np.asarray(prim.segments, dtype=float).reshape(-1, 4)
    lines = []
    if seg.shape[0]:
        pts = [{"x": float(s[i]), "y": float(s[i + 1]), "z": 0.0} for s in seg for i in (0, 2)]
        lines.append({
            "type": 2, "pose": _pose(0, 0, 0), "thickness": 0.03, "scale_invariant": False, "points": pts,
            "color": color, "colors": [], "indices": [],
        })
    return {"cylinders": cyl, "lines": lines}


def world_entities(world: Any, goal_xy_m: Any, goal_tolerance_m: float, t_ns: int) -> list[dict[str, Any]]:
    """Scene entities ``world`` (the static obstacles: circles as cylinders, every polygon edge
    and wall as lines) and ``goal`` (a disk of the goal tolerance)."""
    ents = [_entity(t_ns, "world", **_shape_prims(world.primitives_at(0.0) if not world.has_dynamic
                                                  else _static_prims(world), 0.3, _color(0.45, 0.45, 0.5)))]
    if goal_xy_m is not None:
        r = max(float(goal_tolerance_m), 0.02)
        ents.append(_entity(t_ns, "goal", cylinders=[{
            "pose": _pose(goal_xy_m[0], goal_xy_m[1], 0.0, 0.005), "size": {"x": 2 * r, "y": 2 * r, "z": 0.01},
            "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(0.1, 0.8, 0.2, 0.6)}]))
    return ents


def _static_prims(world: Any) -> Any:
    from ftnav.world.shapes import primitives_of

    return primitives_of(list(world.obstacles))


def dynamic_entity(world: Any, t_s: float, t_ns: int) -> dict[str, Any]:
    """Entity ``dynamic``: the moving obstacles active at ``t_s``."""
    from ftnav.world.shapes import primitives_of

    shapes = [d.shape_at(t_s) for d in world.dynamic if d.active(t_s)]
    return _entity(t_ns, "dynamic", **_shape_prims(primitives_of(shapes), 0.3, _color(0.9, 0.5, 0.1)))


def robot_entity(pose: NDArray[np.float64], radius_m: float, t_ns: int) -> dict[str, Any]:
    """Entity ``robot``: the circular footprint ``radius_m`` at the true pose ``(3,)`` and an
    arrow along its heading."""
    x, y, th = (float(v) for v in pose[:3])
    return _entity(
        t_ns,
        "robot",
        cylinders=[{"pose": _pose(x, y, th, 0.05), "size": {"x": 2 * radius_m, "y": 2 * radius_m, "z": 0.1},
                    "bottom_scale": 1.0, "top_scale": 1.0, "color": _color(0.2, 0.4, 0.95, 0.8)}],
        arrows=[{"pose": _pose(x, y, th, 0.11), "shaft_length": 1.2 * radius_m, "shaft_diameter": 0.02,
                 "head_length": 0.4 * radius_m, "head_diameter": 0.06, "color": _color(1.0, 1.0, 1.0)}],
    )


def trail_entity(k: int, xy_from: NDArray[np.float64], xy_to: NDArray[np.float64], t_ns: int) -> dict[str, Any]:
    """Entity ``trail/<k>``: the true path's segment from row ``k - 1`` to row ``k`` (one short
    entity per step, so the trail costs O(1) per message)."""
    pts = [{"x": float(p[0]), "y": float(p[1]), "z": 0.01} for p in (xy_from, xy_to)]
    return _entity(t_ns, f"trail/{k}", lines=[{
        "type": 0, "pose": _pose(0, 0, 0), "thickness": 0.02, "scale_invariant": False, "points": pts,
        "color": _color(0.9, 0.2, 0.2), "colors": [], "indices": []}])


def scene_update(entities: list[dict[str, Any]]) -> dict[str, Any]:
    """A ``foxglove_msgs/SceneUpdate`` that adds or replaces ``entities`` (same id = replaced)."""
    return {"deletions": [], "entities": entities}


def costmap_config_for(scenario: Any, navigator: Any = None) -> Any:
    """The :class:`~ftnav.planning.costmap.CostmapConfig` the navigator plans with: its own
    ``costmap_config_`` when given, else the one the scenario's planned navigator would build;
    None for navigators without a map."""
    cfg = getattr(navigator, "costmap_config_", None)
    if cfg is not None or scenario is None:
        return cfg
    if scenario.model.navigator.name != "planned":
        return None
    from ftnav.planning.costmap import CostmapConfig
    from ftnav.sim.factory import make_navigator

    nav = make_navigator("planned", scenario.model.navigator.params, scenario.source)
    c = nav.config
    return CostmapConfig(robot_radius_m=float(scenario.robot.radius_m), buffer_m=c.buffer_m, unknown_is_obstacle=True,
                         cost_radius_m=c.cost_radius_m, cost_scaling_factor=c.cost_scaling_factor)


def costmap_of(
    map_data: NDArray[Any], resolution_m: float, origin_xy_m: tuple[float, float], config: Any
) -> NDArray[np.int8]:
    """The costmap ``(H, W)`` int8 of a ROS-valued map: 100 where the robot's centre is blocked
    (binarised and inflated as the planner does), else the decaying cost layer scaled to 0..99
    (0 without one)."""
    from ftnav.planning.costmap import build_costmap
    from ftnav.world.grid import Grid

    blocked, cost = build_costmap(Grid(np.asarray(map_data, dtype=np.int8), resolution_m, origin_xy_m), config)
    out = np.zeros(blocked.data.shape, dtype=np.int8)
    if cost is not None and np.any(np.isfinite(cost)):
        c = np.nan_to_num(np.asarray(cost, dtype=float), nan=0.0, posinf=0.0)
        top = float(c.max())
        if top > 0:
            out = np.clip(np.round(99.0 * c / top), 0, 99).astype(np.int8)
    out[np.asarray(blocked.data, dtype=bool)] = 100
    return out
