"""A reference shortest path for judging how long a navigator's path is.

:func:`reference_path_length` rasterises the *true* static world finely, grows every obstacle
by the robot radius (the configuration space of a disc robot), plans with A* and keeps the
line-of-sight corners of the path. The result is a collision-free polyline for the robot's
centre, so its length is an upper estimate of the shortest path among the static obstacles;
the straight line is a lower bound. On a 1 cm grid the two bracket the optimum closely enough to
say how much any navigator could still shorten a path (docs/neural_navigator.md uses it).
It knows the whole map, so no reactive navigator is expected to reach it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ftnav.errors import InputError, PlanningError
from ftnav.geometry import polyline_length
from ftnav.planning.astar import plan_path
from ftnav.planning.costmap import binarize, inflate
from ftnav.world.rasterize import world_occupancy
from ftnav.world.world import World

__all__ = ["reference_path_length"]


def reference_path_length(
    world: World,
    start_xy_m: ArrayLike,
    goal_xy_m: ArrayLike,
    robot_radius_m: float,
    resolution_m: float = 0.01,
) -> float:
    """Length (m) of a short collision-free path for a disc robot among the static obstacles.

    A* over the world rasterised at ``resolution_m`` and inflated by ``robot_radius_m``, pruned
    to its line-of-sight corners; dynamic obstacles are ignored. ``inf`` when the goal cannot
    be reached. An upper estimate of the shortest path (see the module docstring).

    >>> from ftnav.world.shapes import Circle
    >>> w = World([Circle((1.0, 0.5), 0.2)], bounds_m=(0.0, 2.0, 0.0, 1.0))
    >>> L = reference_path_length(w, (0.2, 0.5), (1.8, 0.5), 0.1)
    >>> 1.6 < L < 1.8
    True
    """
    r = float(robot_radius_m)
    if not (math.isfinite(r) and r >= 0):
        raise InputError("reference_path_length", "robot_radius_m", f"must be finite and >= 0, got {robot_radius_m}")
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise InputError("reference_path_length", "resolution_m", f"must be > 0, got {resolution_m}")
    cspace = inflate(binarize(world_occupancy(world, resolution_m)), r)
    try:
        pts = plan_path(cspace, start_xy_m, goal_xy_m, prune=True, snap_radius_m=2.0 * resolution_m)
    except PlanningError:  # no path, or a start/goal inside an obstacle: no finite reference
        return math.inf
    if len(pts) < 2:
        return float(np.hypot(*(np.asarray(goal_xy_m, float) - np.asarray(start_xy_m, float))))
    # the path runs between cell centres: put the exact start and goal back at its ends
    pts = np.asarray(pts, dtype=float).copy()
    pts[0], pts[-1] = np.asarray(start_xy_m, float), np.asarray(goal_xy_m, float)
    return polyline_length(pts)
