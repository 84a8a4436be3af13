"""The MPPI follower's yield rule (issue #16): leave a moving obstacle's lane instead of stopping in it.

A tracked moving obstacle is a disc moving at constant velocity. When, with the robot standing
where it is, such a disc would come within the robot's radius plus its own plus a margin inside
``yield_time_s`` (:func:`sweep_time_s`), and the robot is slow (a robot that has stopped or
crawls cannot drive out of the way in time otherwise), the follower steers to a point beside
the obstacle's line of motion (:func:`escape_point`), on the robot's side of it, for as long as
the threat lasts; then it takes up its plan again. Pure functions, numpy only (no kernel).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ftnav.geometry import wrap_to_pi
from ftnav.world.grid import Grid

__all__ = ["sweep_time_s", "escape_point"]


def sweep_time_s(xy_m: NDArray[np.float64], reach_m: NDArray[np.float64],
                 states: NDArray[np.float64]) -> NDArray[np.float64]:
    """First time (s, >= 0) at which each moving disc comes within ``reach_m`` of the point ``xy_m``.

    Parameters
    ----------
    xy_m : (2,)
        The robot's position (m), assumed to stay there.
    reach_m : (M,)
        Contact distance per obstacle (m): robot radius + obstacle radius + margin.
    states : (M, 4)
        ``[x_m, y_m, vx_mps, vy_mps]`` of each obstacle (constant velocity).

    Returns
    -------
    (M,) float
        0 for a disc already within reach, ``inf`` for one that never comes within it.

    >>> sweep_time_s(np.zeros(2), np.array([0.5, 0.5, 0.5]),
    ...              np.array([[2.0, 0.0, -0.5, 0.0], [2.0, 0.0, 0.5, 0.0], [0.3, 0.0, 0.0, 0.0]])).tolist()
    [3.0, inf, 0.0]
    """
    s = np.asarray(states, dtype=float).reshape(-1, 4)
    p = s[:, :2] - np.asarray(xy_m, dtype=float).reshape(1, 2)
    v = s[:, 2:]
    R = np.asarray(reach_m, dtype=float).reshape(-1)
    a = (v * v).sum(axis=1)
    b = 2.0 * (p * v).sum(axis=1)
    c = (p * p).sum(axis=1) - R * R
    out = np.full(len(s), np.inf)
    out[c <= 0] = 0.0
    disc = b * b - 4.0 * a * c
    ok = (c > 0) & (a > 1e-12) & (disc >= 0) & (b < 0)  # outside now, closing, the line comes within reach
    t = (-b[ok] - np.sqrt(disc[ok])) / (2.0 * a[ok])
    out[ok] = np.maximum(t, 0.0)
    return out


def escape_point(xy_m: NDArray[np.float64], state: NDArray[np.float64], distance_m: float,
                 costmap: Grid | None = None, max_cost: int = 252, *, heading_rad: float | None = None,
                 reach_m: float = 0.0, speed_mps: float = 0.2, turn_rate_radps: float = 1.0
                 ) -> NDArray[np.float64] | None:
    """A point ``distance_m`` from ``xy_m`` ``(2,)`` at right angles to the obstacle's velocity,
    on the robot's side of its line of motion (``state`` ``[x_m, y_m, vx_mps, vy_mps]``); when
    that point's cost in ``costmap`` is above ``max_cost`` (or unknown), the other side; None
    when neither side is free (or the obstacle does not move).

    With ``heading_rad`` (the robot's heading; a robot that cannot back up must turn to face the
    point first) the side tried first is the one the robot leaves the lane by sooner:
    ``|turn| / turn_rate_radps + exit / speed_mps``, with ``turn`` the heading change to face the
    point and ``exit`` the distance (m) it then drives until it is ``reach_m`` from the line
    (``reach_m - offset`` on its own side, ``reach_m + offset`` on the other, ``offset`` its
    distance from the line). A robot on the line that faces one side takes that side instead of
    turning round in the lane.

    >>> escape_point(np.array([0.0, 0.1]), np.array([2.0, 0.0, -0.5, 0.0]), 0.5).round(3).tolist()
    [0.0, 0.6]
    >>> escape_point(np.array([0.0, 0.1]), np.array([2.0, 0.0, -0.5, 0.0]), 0.5, heading_rad=-1.5,
    ...              reach_m=0.45).round(3).tolist()
    [0.0, -0.4]
    """
    st = np.asarray(state, dtype=float).reshape(4)
    v = st[2:]
    sp = float(np.hypot(v[0], v[1]))
    if sp <= 1e-9:
        return None
    n = np.array([-v[1], v[0]]) / sp
    r = np.asarray(xy_m, dtype=float).reshape(2)
    offset = float(n @ (r - st[:2]))
    side = 1.0 if offset >= 0.0 else -1.0
    order = (side, -side)
    if heading_rad is not None:
        def cost(sgn: float) -> float:
            d = sgn * n
            turn = abs(float(wrap_to_pi(math.atan2(d[1], d[0]) - float(heading_rad))))
            exit_m = max(float(reach_m) - sgn * offset, 0.0)
            return turn / max(float(turn_rate_radps), 1e-9) + exit_m / max(float(speed_mps), 1e-9)

        order = tuple(sorted(order, key=cost))  # stable: the robot's side on a tie
    for sgn in order:
        e = r + sgn * float(distance_m) * n
        if costmap is None:
            return e
        ix, iy, ok = costmap.world_to_cell(e[None, :])
        if ok[0]:
            c = int(costmap.data[iy[0], ix[0]])
            if c <= max_cost:
                return e
    return None


def yield_threat(xy_m: NDArray[np.float64], robot_radius_m: float, margin_m: float,
                 states: NDArray[np.float64], radii_m: NDArray[np.float64]) -> tuple[float, int]:
    """``(time_s, index)`` of the moving disc that sweeps the standing robot first
    (:func:`sweep_time_s`); ``(inf, -1)`` without any.

    >>> yield_threat(np.zeros(2), 0.2, 0.1, np.array([[2.0, 0.0, -0.5, 0.0]]), np.array([0.2]))
    (3.0, 0)
    """
    s = np.asarray(states, dtype=float).reshape(-1, 4)
    if not len(s):
        return math.inf, -1
    t = sweep_time_s(xy_m, robot_radius_m + np.asarray(radii_m, dtype=float).reshape(-1) + margin_m, s)
    k = int(np.argmin(t))
    return float(t[k]), (k if math.isfinite(t[k]) else -1)
