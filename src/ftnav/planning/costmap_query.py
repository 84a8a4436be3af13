"""Costmap queries for planners and navigators: which cells a path touches, whether an inflated
map blocks it, and the A* plan on a ROS map (the planned navigator's planning layer).

Pure functions over grids (Nav2 conventions: origin at the lower-left corner of cell (0, 0),
``grid[iy, ix]``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import GoalOccupied, OutOfMap, StartOccupied
from ftnav.planning.astar import astar, prune_line_of_sight, snap_to_free
from ftnav.planning.costmap import CostmapConfig, build_costmap
from ftnav.world.grid import Grid, disk_offsets

__all__ = ["disk_offsets", "path_blocked", "plan_on_map", "polyline_cells"]


def polyline_cells(points: ArrayLike, grid_shape: tuple[int, int], resolution_m: float,
                   origin_xy_m: tuple[float, float], skip_m: float = 0.0) -> NDArray[np.int64]:
    """Cells ``(M, 2)`` ``(ix, iy)`` a polyline ``(N, 2)`` (m) touches, in order of first
    visit, inside the grid only; the first ``skip_m`` metres are left out.

    The polyline is sampled every quarter cell; where two consecutive samples lie in
    diagonal neighbours both cells beside that corner are added, so the result contains every
    cell the polyline crosses (a conservative supercover: at most one extra cell per corner).

    >>> polyline_cells([[0.05, 0.05], [0.35, 0.05]], (2, 4), 0.1, (0.0, 0.0)).tolist()
    [[0, 0], [1, 0], [2, 0], [3, 0]]
    >>> polyline_cells([[0.05, 0.05], [0.15, 0.15]], (2, 2), 0.1, (0.0, 0.0)).tolist()
    [[0, 0], [1, 0], [0, 1], [1, 1]]
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    step = 0.25 * resolution_m
    seg = np.diff(p, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1]) if len(p) > 1 else np.zeros(0)
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    total = float(cum[-1])
    s0 = min(skip_m, total)
    s = np.arange(s0, total, step) if total > 0 else np.zeros(0)
    s = np.unique(np.concatenate([s, cum[cum >= s0], [total]]))  # every vertex is a sample
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, max(len(seg) - 1, 0))
    if len(seg):
        frac = np.where(seg_len[k] > 0, (s - cum[k]) / np.where(seg_len[k] > 0, seg_len[k], 1), 0)
        xy = p[k] + frac[:, None] * seg[k]
        # a sample at a vertex is the vertex itself (cum[k] + seg_len[k] need not round back to
        # the next vertex: an end exactly on a cell edge would fall into the cell before it)
        v = np.minimum(np.searchsorted(cum, s, side="left"), len(cum) - 1)
        at_vertex = cum[v] == s
        xy[at_vertex] = p[v[at_vertex]]
    else:
        xy = p[:1].copy()
    ix = np.floor((xy[:, 0] - origin_xy_m[0]) / resolution_m).astype(np.int64)
    iy = np.floor((xy[:, 1] - origin_xy_m[1]) / resolution_m).astype(np.int64)
    diag = np.flatnonzero((np.abs(np.diff(ix)) == 1) & (np.abs(np.diff(iy)) == 1))
    if diag.size:
        # insert (ix[i+1], iy[i]) and (ix[i], iy[i+1]) between samples i and i + 1
        pos = np.repeat(diag + 1, 2)
        add_x = np.column_stack([ix[diag + 1], ix[diag]]).ravel()
        add_y = np.column_stack([iy[diag], iy[diag + 1]]).ravel()
        ix = np.insert(ix, pos, add_x)
        iy = np.insert(iy, pos, add_y)
    h, w = grid_shape
    ok = (ix >= 0) & (iy >= 0) & (ix < w) & (iy < h)
    flat = (iy * w + ix)[ok]
    _, first = np.unique(flat, return_index=True)
    order = np.sort(first)
    return np.column_stack([ix[ok][order], iy[ok][order]])


def path_blocked(blocked: NDArray[np.bool_], cells: ArrayLike, offsets: NDArray[np.int64]) -> int:
    """Index of the first of ``cells`` ``(M, 2)`` that the inflation of ``blocked`` ``(H, W)``
    (obstacle cells, True = obstacle) by the disk ``offsets`` ``(K, 2)`` covers, or -1.

    Equivalent to looking the cells up in ``inflate(blocked)`` (tested against it) but touches
    only ``M K`` cells instead of the whole map. Offsets falling outside the map count as free.

    >>> occ = np.zeros((5, 5), bool); occ[2, 4] = True
    >>> path_blocked(occ, [[0, 2], [1, 2], [2, 2], [3, 2]], disk_offsets(1.0, 1.0))
    3
    """
    c = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    if len(c) == 0:
        return -1
    h, w = blocked.shape
    x = c[:, 0:1] + offsets[None, :, 0]
    y = c[:, 1:2] + offsets[None, :, 1]
    ok = (x >= 0) & (y >= 0) & (x < w) & (y < h)
    hit = np.zeros(x.shape, dtype=bool)
    hit[ok] = blocked[y[ok], x[ok]]
    rows = np.flatnonzero(hit.any(axis=1))
    return int(rows[0]) if rows.size else -1


def path_blocked_reference(blocked: NDArray[np.bool_], cells: ArrayLike, radius_m: float,
                           resolution_m: float) -> int:
    """Reference of :func:`path_blocked` through the full inflated map."""
    from ftnav.planning.costmap import inflate

    inf = inflate(Grid(np.asarray(blocked, dtype=bool), resolution_m), radius_m).data
    for i, (ix, iy) in enumerate(np.asarray(cells, dtype=np.int64).reshape(-1, 2)):
        if inf[iy, ix]:
            return i
    return -1


def plan_on_map(
    ros_map: Grid,
    start_xy: ArrayLike,
    goal_xy: ArrayLike,
    costmap_config: CostmapConfig,
    *,
    start_snap_radius_m: float = 0.5,
    goal_snap_radius_m: float = 0.0,
    prune: bool = True,
    unknown_cost: float = 0.0,
) -> NDArray[np.float64]:
    """Way points ``(N, 2)`` (m) from ``start_xy`` to ``goal_xy`` on a ROS ``int8`` map.

    Binarise and inflate (:func:`~ftnav.planning.costmap.build_costmap`), snap an occupied
    start/goal cell within its radius, A* (8-connected, no corner cutting), prune to the
    line-of-sight corners when ``prune``; the last way point is ``goal_xy`` itself. With
    ``unknown_cost > 0`` (and unknown cells passable, ``unknown_is_obstacle=False``) every edge
    touching an unknown cell costs that much more per unit length, so the path crosses unknown
    space only where the known free space offers no way. When unknown cells are passable the
    pruning still treats them as blocked, so a pruned segment never cuts across unknown space
    the A* path went around (inside unknown stretches every path cell is kept).

    Raises
    ------
    OutOfMap, StartOccupied, GoalOccupied, NoPath

    >>> g = Grid(np.zeros((20, 20), np.int8), 0.1, (-1.0, -1.0))
    >>> plan_on_map(g, (0.0, 0.0), (0.5, 0.0), CostmapConfig(0.1, 0.0)).round(3).tolist()
    [[0.05, 0.05], [0.5, 0.0]]
    """
    costmap, cell_cost = build_costmap(ros_map, costmap_config)
    occ = np.asarray(costmap.data, dtype=bool)
    prune_occ = occ
    if not costmap_config.unknown_is_obstacle and np.issubdtype(np.asarray(ros_map.data).dtype,
                                                               np.signedinteger):
        unknown = np.asarray(ros_map.data) < 0
        prune_occ = occ | unknown
        if unknown_cost > 0:
            extra = unknown.astype(np.float64) * unknown_cost
            cell_cost = extra if cell_cost is None else cell_cost + extra
    pts = np.array([np.asarray(start_xy, float).reshape(2), np.asarray(goal_xy, float).reshape(2)])
    ix, iy, ok = costmap.world_to_cell(pts)
    if not ok[0]:
        raise OutOfMap(f"start {pts[0].round(3).tolist()} m is outside the map {costmap.extent_m}")
    if not ok[1]:
        raise OutOfMap(f"goal {pts[1].round(3).tolist()} m is outside the map {costmap.extent_m}")
    res = costmap.resolution_m
    s = (int(ix[0]), int(iy[0]))
    t = (int(ix[1]), int(iy[1]))
    if occ[s[1], s[0]]:
        snapped = (snap_to_free(occ, s, start_snap_radius_m / res)
                   if start_snap_radius_m > 0 else None)
        if snapped is None:
            raise StartOccupied(f"start cell {s} is inside an inflated obstacle "
                                f"(no free cell within {start_snap_radius_m:g} m)")
        s = snapped
    if occ[t[1], t[0]]:
        snapped = snap_to_free(occ, t, goal_snap_radius_m / res) if goal_snap_radius_m > 0 else None
        if snapped is None:
            raise GoalOccupied(f"goal cell {t} is inside an inflated obstacle "
                               f"(no free cell within {goal_snap_radius_m:g} m)")
        t = snapped
    goal_snapped = t != (int(ix[1]), int(iy[1]))
    result = astar(occ, s, t, cell_cost=cell_cost)
    cells = prune_line_of_sight(prune_occ, result.cells) if prune else result.cells
    wp = costmap.cell_to_world(cells[:, 0], cells[:, 1])
    if goal_snapped or len(wp) == 1:
        wp = np.vstack([wp, pts[1]])  # from the snapped cell on to the true goal
    else:
        wp[-1] = pts[1]  # the goal lies in the last cell: aim at the goal itself
    return wp


# --------------------------------------------------------------------------------- state
