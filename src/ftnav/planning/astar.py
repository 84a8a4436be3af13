"""Optimal grid search: A* and jump point search on an 8-connected occupancy grid.

Graph
-----
Cells are ``occupied[iy, ix]`` (True = blocked), 8-connected. A cardinal move costs 1, a
diagonal move ``sqrt(2)`` (cell units). A diagonal move is allowed only when **both**
orthogonally adjacent cells are free (no corner cutting, no squeezing between two diagonal
obstacles); this is the MovingAI benchmark's rule. With an optional per-cell cost ``c >= 0`` an
edge between cells ``a`` and ``b`` costs ``length * (1 + (c[a] + c[b]) / 2)`` (symmetric).

Search
------
The heuristic is the octile distance ``max(dx, dy) + (sqrt(2) - 1) * min(dx, dy)``, consistent
for both cost models, so a node's ``g`` is final when it is popped and no node is reopened.
Ties in ``f`` are broken by smaller ``h`` (deeper nodes first), then by the smaller flat index
``iy * W + ix``: results do not depend on anything but the inputs.

Two compiled kernels (numba, ``cache=True``):

* ``method="jps"`` (default on uniform cost): jump point search with the no-corner-cutting
  pruning rules. It returns the same optimal cost as A* on binary maps while pushing far fewer
  nodes; its ``expanded`` counts jump points, not cells.
* ``method="astar"``: plain A* with an indexed binary heap; the only kernel that accepts a
  per-cell cost.

:func:`astar_reference` is a plain-Python A* (``heapq``) with the same tie-breaking, used in
tests to check the kernels. :func:`plan_path` wraps the search in world coordinates.

Cost-aware planning on a Nav2 ``uint8`` cost map (:mod:`ftnav.planning.layers`)
-------------------------------------------------------------------------------
:func:`astar_on_costmap` / :func:`plan_path_on_costmap` block only the cells where the robot's
centre certainly collides (cost ``>= 253``, inscribed: an obstacle within the inscribed radius)
and turn every lower cost into a traversal penalty, as Nav2's Smac planners do: a cell of cost
``c`` gets the factor ``cost_penalty * c / 252`` (:func:`costmap_cell_cost`), so an edge costs
``length * (1 + cost_penalty * mean(c_a, c_b) / 252)``. Margins are costs, not walls: paths keep
off obstacles where there is room and still pass where there is not. The unit-cost search
(:func:`astar`, :func:`plan_path` without ``cell_cost``) is unchanged and stays the default for
MovingAI and the existing callers. :func:`cost_to_go` is the same graph searched backwards from
a goal over the whole grid (Dijkstra), the obstacle heuristic of the SE(2) planner.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import GoalOccupied, NoPath, OutOfMap, StartOccupied
from ftnav.planning.layers import INSCRIBED, MAX_NON_OBSTACLE, NO_INFORMATION
from ftnav.world.grid import Grid

__all__ = [
    "PlanResult",
    "astar",
    "octile_distance",
    "path_cost",
    "snap_to_free",
    "plan_path",
    "prune_line_of_sight",
    "line_of_sight",
    "cost_to_go",
    "costmap_cell_cost",
    "astar_on_costmap",
    "plan_path_on_costmap",
]

SQRT2 = math.sqrt(2.0)
_DX = np.array([1, 0, -1, 0, 1, -1, -1, 1], dtype=np.int64)
_DY = np.array([0, 1, 0, -1, 1, 1, -1, -1], dtype=np.int64)


@dataclass(frozen=True, slots=True)
class PlanResult:
    """Result of a grid search.

    Attributes
    ----------
    cells : (N, 2) int64 array
        ``(ix, iy)`` of every cell on the path, start first, goal last; consecutive cells are
        8-neighbours.
    cost : float
        Path cost (cell units, times the cell-cost factor when a per-cell cost was given).
    expanded : int
        Nodes popped from the open list (cells for A*, jump points for JPS).
    """

    cells: NDArray[np.int64]
    cost: float
    expanded: int


def octile_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Octile distance between cells ``a`` and ``b`` ``(ix, iy)`` (cell units).

    >>> round(octile_distance((0, 0), (3, 1)), 6)
    3.414214
    """
    pa = np.asarray(a, dtype=np.int64).ravel()
    pb = np.asarray(b, dtype=np.int64).ravel()
    dx = abs(int(pa[0]) - int(pb[0]))
    dy = abs(int(pa[1]) - int(pb[1]))
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


# ---------------------------------------------------------------------------------------------
# workspace: arrays reused between queries; a generation stamp replaces clearing them
# ---------------------------------------------------------------------------------------------


class _Workspace:
    __slots__ = ("n", "stamp", "g", "parent", "pos", "hf", "hh", "hn", "gen")

    def __init__(self, n: int) -> None:
        self.n = n
        self.stamp = np.zeros(n, dtype=np.int32)
        self.g = np.empty(n, dtype=np.float64)
        self.parent = np.empty(n, dtype=np.int64)
        self.pos = np.empty(n, dtype=np.int32)  # heap slot, -1 = closed
        self.hf = np.empty(n, dtype=np.float64)
        self.hh = np.empty(n, dtype=np.float64)
        self.hn = np.empty(n, dtype=np.int64)
        self.gen = 0

    def next_gen(self) -> int:
        self.gen += 1
        if self.gen >= 2**31 - 2:
            self.stamp[:] = 0
            self.gen = 1
        return self.gen


_WS: dict[int, _Workspace] = {}


def _workspace(n: int) -> _Workspace:
    ws = _WS.get(n)
    if ws is None:
        if len(_WS) >= 4:  # keep memory bounded
            _WS.clear()
        ws = _WS[n] = _Workspace(n)
    return ws


# ---------------------------------------------------------------------------------------------
# numba kernels
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True, inline="always")
def _less(f1, h1, n1, f2, h2, n2):
    if f1 != f2:
        return f1 < f2
    if h1 != h2:
        return h1 < h2
    return n1 < n2


@nb.njit(cache=True)
def _sift_up(i, hf, hh, hn, pos):
    f, h, n = hf[i], hh[i], hn[i]
    while i > 0:
        p = (i - 1) >> 1
        if _less(f, h, n, hf[p], hh[p], hn[p]):
            hf[i], hh[i], hn[i] = hf[p], hh[p], hn[p]
            pos[hn[i]] = i
            i = p
        else:
            break
    hf[i], hh[i], hn[i] = f, h, n
    pos[n] = i


@nb.njit(cache=True)
def _pop(size, hf, hh, hn, pos):
    """Remove the top; returns its node. ``size`` is the size before the pop."""
    top = hn[0]
    pos[top] = -1
    size -= 1
    if size > 0:
        f, h, n = hf[size], hh[size], hn[size]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and _less(hf[c + 1], hh[c + 1], hn[c + 1], hf[c], hh[c], hn[c]):
                c += 1
            if _less(hf[c], hh[c], hn[c], f, h, n):
                hf[i], hh[i], hn[i] = hf[c], hh[c], hn[c]
                pos[hn[i]] = i
                i = c
            else:
                break
        hf[i], hh[i], hn[i] = f, h, n
        pos[n] = i
    return top


@nb.njit(cache=True, inline="always")
def _octile(x0, y0, x1, y1):
    dx = abs(x0 - x1)
    dy = abs(y0 - y1)
    if dx > dy:
        return dx + (1.4142135623730951 - 1.0) * dy
    return dy + (1.4142135623730951 - 1.0) * dx


@nb.njit(cache=True)
def _astar_kernel(occ, H, W, s, t, cost, use_cost, stamp, g, parent, pos, hf, hh, hn, gen):
    """A* with an indexed binary heap. Returns (found, expanded)."""
    tx = t % W
    ty = t // W
    dxs = (1, 0, -1, 0, 1, -1, -1, 1)
    dys = (0, 1, 0, -1, 1, 1, -1, -1)
    stamp[s] = gen
    g[s] = 0.0
    parent[s] = -1
    h0 = _octile(s % W, s // W, tx, ty)
    hf[0], hh[0], hn[0] = h0, h0, s
    pos[s] = 0
    size = 1
    expanded = 0
    while size > 0:
        u = _pop(size, hf, hh, hn, pos)
        size -= 1
        expanded += 1
        if u == t:
            return True, expanded
        ux = u % W
        uy = u // W
        gu = g[u]
        cu = cost[u] if use_cost else 0.0
        for k in range(8):
            dx = dxs[k]
            dy = dys[k]
            vx = ux + dx
            vy = uy + dy
            if vx < 0 or vy < 0 or vx >= W or vy >= H:
                continue
            v = vy * W + vx
            if occ[v]:
                continue
            if k >= 4:
                if occ[uy * W + vx] or occ[vy * W + ux]:
                    continue
                step = 1.4142135623730951
            else:
                step = 1.0
            if use_cost:
                step = step * (1.0 + 0.5 * (cu + cost[v]))
            gv = gu + step
            if stamp[v] != gen:
                stamp[v] = gen
                g[v] = gv
                parent[v] = u
                h = _octile(vx, vy, tx, ty)
                hf[size], hh[size], hn[size] = gv + h, h, v
                _sift_up(size, hf, hh, hn, pos)
                size += 1
            elif pos[v] >= 0 and gv < g[v]:
                g[v] = gv
                parent[v] = u
                i = pos[v]
                hf[i] = gv + hh[i]
                _sift_up(i, hf, hh, hn, pos)
    return False, expanded


@nb.njit(cache=True, inline="always")
def _free(occ, H, W, x, y):
    return x >= 0 and y >= 0 and x < W and y < H and not occ[y * W + x]


@nb.njit(cache=True)
def _jump_h(occ, H, W, x, y, dx, t):
    """Horizontal jump starting at cell (x, y) moving dx; returns the jump point or -1."""
    row = y * W
    up = y + 1 < H
    dn = y > 0
    while True:
        if x < 0 or x >= W or occ[row + x]:
            return -1
        n = row + x
        if n == t:
            return n
        xb = x - dx
        if up:
            if not occ[n + W] and (xb < 0 or xb >= W or occ[row + W + xb]):
                return n
        if dn:
            if not occ[n - W] and (xb < 0 or xb >= W or occ[row - W + xb]):
                return n
        x += dx


@nb.njit(cache=True)
def _jump_v(occ, H, W, x, y, dy, t):
    """Vertical jump starting at cell (x, y) moving dy; returns the jump point or -1."""
    rt = x + 1 < W
    lt = x > 0
    while True:
        if y < 0 or y >= H or occ[y * W + x]:
            return -1
        n = y * W + x
        if n == t:
            return n
        yb = y - dy
        if rt:
            if not occ[n + 1] and (yb < 0 or yb >= H or occ[yb * W + x + 1]):
                return n
        if lt:
            if not occ[n - 1] and (yb < 0 or yb >= H or occ[yb * W + x - 1]):
                return n
        y += dy


@nb.njit(cache=True)
def _jump(occ, H, W, x, y, dx, dy, t):
    """Jump from the cell before (x, y) in direction (dx, dy); returns the jump point or -1."""
    if dy == 0:
        return _jump_h(occ, H, W, x, y, dx, t)
    if dx == 0:
        return _jump_v(occ, H, W, x, y, dy, t)
    while True:
        if not _free(occ, H, W, x, y):
            return -1
        n = y * W + x
        if n == t:
            return n
        if _jump_h(occ, H, W, x + dx, y, dx, t) >= 0 or _jump_v(occ, H, W, x, y + dy, dy, t) >= 0:
            return n
        if not (_free(occ, H, W, x + dx, y) and _free(occ, H, W, x, y + dy)):
            return -1
        x += dx
        y += dy


@nb.njit(cache=True)
def _jps_kernel(occ, H, W, s, t, stamp, g, parent, pos, hf, hh, hn, gen):
    """Jump point search (no corner cutting). Returns (found, expanded)."""
    tx = t % W
    ty = t // W
    stamp[s] = gen
    g[s] = 0.0
    parent[s] = -1
    h0 = _octile(s % W, s // W, tx, ty)
    hf[0], hh[0], hn[0] = h0, h0, s
    pos[s] = 0
    size = 1
    expanded = 0
    ndx = np.empty(8, dtype=np.int64)
    ndy = np.empty(8, dtype=np.int64)
    while size > 0:
        u = _pop(size, hf, hh, hn, pos)
        size -= 1
        expanded += 1
        if u == t:
            return True, expanded
        ux = u % W
        uy = u // W
        # pruned successor directions
        m = 0
        p = parent[u]
        if p < 0:
            for k in range(8):
                dx = (1, 0, -1, 0, 1, -1, -1, 1)[k]
                dy = (0, 1, 0, -1, 1, 1, -1, -1)[k]
                ndx[m] = dx
                ndy[m] = dy
                m += 1
        else:
            px = p % W
            py = p // W
            dx = (ux > px) - (ux < px)
            dy = (uy > py) - (uy < py)
            if dx != 0 and dy != 0:
                fy = _free(occ, H, W, ux, uy + dy)
                fx = _free(occ, H, W, ux + dx, uy)
                if fy:
                    ndx[m] = 0
                    ndy[m] = dy
                    m += 1
                if fx:
                    ndx[m] = dx
                    ndy[m] = 0
                    m += 1
                if fx and fy:
                    ndx[m] = dx
                    ndy[m] = dy
                    m += 1
            elif dx != 0:
                fn = _free(occ, H, W, ux + dx, uy)
                fu = _free(occ, H, W, ux, uy + 1)
                fd = _free(occ, H, W, ux, uy - 1)
                if fn:
                    ndx[m] = dx
                    ndy[m] = 0
                    m += 1
                    if fu:
                        ndx[m] = dx
                        ndy[m] = 1
                        m += 1
                    if fd:
                        ndx[m] = dx
                        ndy[m] = -1
                        m += 1
                if fu:
                    ndx[m] = 0
                    ndy[m] = 1
                    m += 1
                if fd:
                    ndx[m] = 0
                    ndy[m] = -1
                    m += 1
            else:
                fn = _free(occ, H, W, ux, uy + dy)
                fr = _free(occ, H, W, ux + 1, uy)
                fl = _free(occ, H, W, ux - 1, uy)
                if fn:
                    ndx[m] = 0
                    ndy[m] = dy
                    m += 1
                    if fr:
                        ndx[m] = 1
                        ndy[m] = dy
                        m += 1
                    if fl:
                        ndx[m] = -1
                        ndy[m] = dy
                        m += 1
                if fr:
                    ndx[m] = 1
                    ndy[m] = 0
                    m += 1
                if fl:
                    ndx[m] = -1
                    ndy[m] = 0
                    m += 1
        gu = g[u]
        for k in range(m):
            dx = ndx[k]
            dy = ndy[k]
            if dx != 0 and dy != 0:
                # the first diagonal step itself must not cut a corner
                if not (_free(occ, H, W, ux + dx, uy) and _free(occ, H, W, ux, uy + dy)):
                    continue
            v = _jump(occ, H, W, ux + dx, uy + dy, dx, dy, t)
            if v < 0:
                continue
            vx = v % W
            vy = v // W
            gv = gu + _octile(ux, uy, vx, vy)  # jumps are straight or diagonal lines
            if stamp[v] != gen:
                stamp[v] = gen
                g[v] = gv
                parent[v] = u
                h = _octile(vx, vy, tx, ty)
                hf[size], hh[size], hn[size] = gv + h, h, v
                _sift_up(size, hf, hh, hn, pos)
                size += 1
            elif pos[v] >= 0 and gv < g[v]:
                g[v] = gv
                parent[v] = u
                i = pos[v]
                hf[i] = gv + hh[i]
                _sift_up(i, hf, hh, hn, pos)
    return False, expanded


@nb.njit(cache=True)
def _trace(parent, s, t, W):
    """Cells (ix, iy) from s to t following parents, filling straight/diagonal gaps."""
    n = 0
    v = t
    total = 1
    while v != s:
        p = parent[v]
        total += max(abs(v % W - p % W), abs(v // W - p // W))
        v = p
        n += 1
    out = np.empty((total, 2), dtype=np.int64)
    i = total - 1
    v = t
    out[i, 0] = v % W
    out[i, 1] = v // W
    while v != s:
        p = parent[v]
        vx = v % W
        vy = v // W
        px = p % W
        py = p // W
        sx = (px > vx) - (px < vx)
        sy = (py > vy) - (py < vy)
        k = max(abs(vx - px), abs(vy - py))
        for j in range(1, k + 1):
            i -= 1
            out[i, 0] = vx + j * sx
            out[i, 1] = vy + j * sy
        v = p
    return out


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------


def _check_cell(name: str, cell: ArrayLike, H: int, W: int) -> tuple[int, int]:
    c = np.asarray(cell).ravel()
    if c.size != 2:
        raise OutOfMap(f"{name} must be a cell (ix, iy), got {cell!r}")
    ix, iy = int(c[0]), int(c[1])
    if not (0 <= ix < W and 0 <= iy < H):
        raise OutOfMap(f"{name} cell ({ix}, {iy}) is outside the {W}x{H} grid")
    return ix, iy


def snap_to_free(
    occupied: NDArray[np.bool_], cell: ArrayLike, radius_cells: float
) -> tuple[int, int] | None:
    """Nearest free cell to ``cell`` ``(ix, iy)`` within ``radius_cells`` (Euclidean), or None.

    Ties are broken by the smaller flat index ``iy * W + ix``.

    >>> occ = np.zeros((3, 3), bool); occ[1, 1] = True
    >>> snap_to_free(occ, (1, 1), 1.0)
    (1, 0)
    """
    H, W = occupied.shape
    c = np.asarray(cell, dtype=np.int64).ravel()
    ix, iy = int(c[0]), int(c[1])
    r = int(math.floor(radius_cells))
    x0, x1 = max(ix - r, 0), min(ix + r, W - 1)
    y0, y1 = max(iy - r, 0), min(iy + r, H - 1)
    if x0 > x1 or y0 > y1:
        return None
    yy, xx = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    d2 = (xx - ix) ** 2 + (yy - iy) ** 2
    ok = (~occupied[y0 : y1 + 1, x0 : x1 + 1]) & (d2 <= radius_cells**2)
    if not ok.any():
        return None
    d2 = np.where(ok, d2, np.iinfo(np.int64).max)
    k = int(np.argmin(d2))  # row-major = smallest flat index among ties
    return int(xx.flat[k]), int(yy.flat[k])


def astar(
    occupied: ArrayLike,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    cell_cost: ArrayLike | None = None,
    method: str = "auto",
    snap_radius_cells: float = 0.0,
) -> PlanResult:
    """Optimal 8-connected path from ``start`` to ``goal`` (no corner cutting).

    Parameters
    ----------
    occupied : (H, W) bool array
        True = blocked, indexed ``[iy, ix]``.
    start, goal : (2,) int
        Cells ``(ix, iy)``.
    cell_cost : (H, W) float array, optional
        Extra cost factor ``>= 0`` per cell; an edge costs ``length * (1 + mean of its two
        cells)``. Forces ``method="astar"``.
    method : {"auto", "jps", "astar"}
        ``auto`` = JPS without ``cell_cost``, A* with it.
    snap_radius_cells : float
        When > 0, an occupied start/goal moves to the nearest free cell within this radius
        (see :func:`snap_to_free`) instead of raising.

    Returns
    -------
    PlanResult

    Raises
    ------
    OutOfMap, StartOccupied, GoalOccupied, NoPath

    Examples
    --------
    >>> occ = np.zeros((3, 4), bool); occ[1, 1:3] = True
    >>> r = astar(occ, (0, 0), (3, 2))
    >>> round(r.cost, 6), r.cells[0].tolist(), r.cells[-1].tolist()
    (5.0, [0, 0], [3, 2])
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2:
        raise ValueError(f"occupied must be a 2-D array, got shape {occ.shape}")
    if occ.dtype != np.bool_:
        occ = occ != 0
    H, W = occ.shape
    sx, sy = _check_cell("start", start, H, W)
    gx, gy = _check_cell("goal", goal, H, W)
    if occ[sy, sx]:
        snapped = snap_to_free(occ, (sx, sy), snap_radius_cells) if snap_radius_cells > 0 else None
        if snapped is None:
            raise StartOccupied(f"start cell ({sx}, {sy}) is occupied")
        sx, sy = snapped
    if occ[gy, gx]:
        snapped = snap_to_free(occ, (gx, gy), snap_radius_cells) if snap_radius_cells > 0 else None
        if snapped is None:
            raise GoalOccupied(f"goal cell ({gx}, {gy}) is occupied")
        gx, gy = snapped
    s = sy * W + sx
    t = gy * W + gx
    if s == t:
        return PlanResult(np.array([[sx, sy]], dtype=np.int64), 0.0, 0)
    flat = np.ascontiguousarray(occ).reshape(-1).view(np.uint8)
    if method not in ("auto", "jps", "astar"):
        raise ValueError(f"method must be 'auto', 'jps' or 'astar', got {method!r}")
    ws = _workspace(H * W)
    gen = ws.next_gen()
    if cell_cost is not None or method == "astar":
        if cell_cost is not None:
            cost = np.ascontiguousarray(cell_cost, dtype=np.float64)
            if cost.shape != (H, W):
                raise ValueError(f"cell_cost shape {cost.shape} != occupied shape {(H, W)}")
            if not np.all(cost >= 0):  # also rejects NaN
                raise ValueError("cell_cost must be >= 0 and not NaN")
            cost = cost.reshape(-1)
            use = True
        else:
            cost = np.zeros(1, dtype=np.float64)
            use = False
        found, expanded = _astar_kernel(
            flat, H, W, s, t, cost, use, ws.stamp, ws.g, ws.parent, ws.pos, ws.hf, ws.hh, ws.hn, gen
        )
    else:
        found, expanded = _jps_kernel(
            flat, H, W, s, t, ws.stamp, ws.g, ws.parent, ws.pos, ws.hf, ws.hh, ws.hn, gen
        )
    if not found:
        raise NoPath(f"no path from ({sx}, {sy}) to ({gx}, {gy}) ({int(expanded)} nodes expanded)")
    cells = _trace(ws.parent, s, t, W)
    return PlanResult(cells, float(ws.g[t]), int(expanded))


def astar_reference(
    occupied: ArrayLike,
    start: ArrayLike,
    goal: ArrayLike,
    cell_cost: ArrayLike | None = None,
) -> PlanResult:
    """Plain-Python A* (``heapq``), same graph and tie-breaking as the kernels; slow, for tests.

    >>> occ = np.zeros((3, 4), bool); occ[1, 1:3] = True
    >>> round(astar_reference(occ, (0, 0), (3, 2)).cost, 6)
    5.0
    """
    occ = np.asarray(occupied, dtype=bool)
    H, W = occ.shape
    sx, sy = _check_cell("start", start, H, W)
    gx, gy = _check_cell("goal", goal, H, W)
    if occ[sy, sx]:
        raise StartOccupied(f"start cell ({sx}, {sy}) is occupied")
    if occ[gy, gx]:
        raise GoalOccupied(f"goal cell ({gx}, {gy}) is occupied")
    cost = None if cell_cost is None else np.asarray(cell_cost, dtype=float)
    s, t = sy * W + sx, gy * W + gx
    if s == t:
        return PlanResult(np.array([[sx, sy]], dtype=np.int64), 0.0, 0)
    g = {s: 0.0}
    parent = {s: -1}
    closed: set[int] = set()
    h0 = octile_distance((sx, sy), (gx, gy))
    heap = [(h0, h0, s)]
    expanded = 0
    while heap:
        f, h, u = heapq.heappop(heap)
        if u in closed or f != g[u] + h:
            continue
        closed.add(u)
        expanded += 1
        if u == t:
            break
        ux, uy = u % W, u // W
        for k in range(8):
            vx, vy = ux + int(_DX[k]), uy + int(_DY[k])
            if not (0 <= vx < W and 0 <= vy < H) or occ[vy, vx]:
                continue
            if k >= 4 and (occ[uy, vx] or occ[vy, ux]):
                continue
            step = SQRT2 if k >= 4 else 1.0
            if cost is not None:
                step = step * (1.0 + 0.5 * (cost[uy, ux] + cost[vy, vx]))
            v = vy * W + vx
            gv = g[u] + step
            if v in closed or gv >= g.get(v, math.inf):
                continue
            g[v] = gv
            parent[v] = u
            hv = octile_distance((vx, vy), (gx, gy))
            heapq.heappush(heap, (gv + hv, hv, v))
    if t not in closed:
        raise NoPath(f"no path from ({sx}, {sy}) to ({gx}, {gy})")
    cells = [t]
    while cells[-1] != s:
        cells.append(parent[cells[-1]])
    arr = np.array([[c % W, c // W] for c in reversed(cells)], dtype=np.int64)
    return PlanResult(arr, g[t], expanded)


def path_cost(cells: ArrayLike, occupied: ArrayLike | None = None) -> float:
    """Octile length of a cell path ``(N, 2)``; checks moves are legal when ``occupied`` is given.

    >>> round(path_cost([[0, 0], [1, 1], [2, 1]]), 6)
    2.414214
    """
    c = np.asarray(cells, dtype=np.int64)
    d = np.abs(np.diff(c, axis=0))
    if np.any(d.max(axis=1, initial=0) != 1):
        raise ValueError("consecutive path cells must be 8-neighbours")
    if occupied is not None:
        occ = np.asarray(occupied, dtype=bool)
        if occ[c[:, 1], c[:, 0]].any():
            raise ValueError("path enters an occupied cell")
        diag = (d[:, 0] == 1) & (d[:, 1] == 1)
        a, b = c[:-1][diag], c[1:][diag]
        if (occ[a[:, 1], b[:, 0]] | occ[b[:, 1], a[:, 0]]).any():
            raise ValueError("path cuts a corner")
    n_diag = int(np.sum((d[:, 0] == 1) & (d[:, 1] == 1)))
    return float(len(d) - n_diag + SQRT2 * n_diag)


@nb.njit(cache=True)
def _los_kernel(occ, H, W, x0, y0, x1, y1):
    """Supercover line of sight between cell centres: every cell the segment touches is free.

    At an exact lattice corner crossing all four cells around the corner must be free (the
    segment passes through the corner point itself, so the robot would graze both diagonal
    neighbours).
    """
    dx = x1 - x0
    dy = y1 - y0
    sx = 1 if dx > 0 else -1
    sy = 1 if dy > 0 else -1
    ax = abs(dx)
    ay = abs(dy)
    x = x0
    y = y0
    if occ[y * W + x]:
        return False
    # walk cell boundaries; error term compares (i + 0.5) / ax with (j + 0.5) / ay
    i = 0
    j = 0
    while i < ax or j < ay:
        e = (2 * i + 1) * ay - (2 * j + 1) * ax
        if e == 0:
            # passes exactly through a lattice corner
            if occ[y * W + x + sx] or occ[(y + sy) * W + x]:
                return False
            x += sx
            y += sy
            i += 1
            j += 1
        elif e < 0:
            x += sx
            i += 1
        else:
            y += sy
            j += 1
        if occ[y * W + x]:
            return False
    return True


def line_of_sight(occupied: NDArray[np.bool_], a: ArrayLike, b: ArrayLike) -> bool:
    """True when the segment between the centres of cells ``a`` and ``b`` touches only free cells.

    >>> occ = np.zeros((3, 3), bool); occ[1, 1] = True
    >>> line_of_sight(occ, (0, 0), (2, 0)), line_of_sight(occ, (0, 0), (2, 2))
    (True, False)
    """
    occ = np.ascontiguousarray(occupied, dtype=bool)
    H, W = occ.shape
    pa = np.asarray(a, dtype=np.int64).ravel()
    pb = np.asarray(b, dtype=np.int64).ravel()
    flat = occ.reshape(-1).view(np.uint8)
    return bool(_los_kernel(flat, H, W, int(pa[0]), int(pa[1]), int(pb[0]), int(pb[1])))


def prune_line_of_sight(occupied: NDArray[np.bool_], cells: ArrayLike) -> NDArray[np.int64]:
    """Keep only the path corners needed so that every kept segment has line of sight.

    Greedy: from the current corner, go as far along the path as the line of sight reaches.
    Returns ``(M, 2)`` cells, first and last kept.

    >>> occ = np.zeros((3, 5), bool)
    >>> prune_line_of_sight(occ, [[0, 0], [1, 0], [2, 1], [3, 1], [4, 2]]).tolist()
    [[0, 0], [4, 2]]
    """
    occ = np.ascontiguousarray(occupied, dtype=bool)
    H, W = occ.shape
    flat = occ.reshape(-1).view(np.uint8)
    c = np.asarray(cells, dtype=np.int64)
    if len(c) <= 2:
        return c.copy()
    keep = [0]
    i = 0
    n = len(c)
    while i < n - 1:
        j = i + 1
        # advance while the line of sight from c[i] holds
        while j + 1 < n and _los_kernel(flat, H, W, c[i, 0], c[i, 1], c[j + 1, 0], c[j + 1, 1]):
            j += 1
        keep.append(j)
        i = j
    return c[keep]


def plan_path(
    costmap: Grid,
    start_xy: ArrayLike,
    goal_xy: ArrayLike,
    *,
    cell_cost: ArrayLike | None = None,
    prune: bool = False,
    snap_radius_m: float = 0.0,
) -> NDArray[np.float64]:
    """Plan in world coordinates on a boolean costmap; returns way points ``(N, 2)`` (m).

    Parameters
    ----------
    costmap : Grid
        ``data`` (H, W) bool, True = blocked (e.g. the output of
        :func:`ftnav.planning.costmap.inflate`).
    start_xy, goal_xy : (2,) float
        World positions (m). Way points are the centres of the path cells, from the start
        cell (or its snapped replacement) to the goal cell.
    cell_cost : (H, W) float array, optional
        Per-cell extra cost (see :func:`astar`).
    prune : bool
        Keep only line-of-sight corners (every kept segment crosses free cells only).
    snap_radius_m : float
        Snap an occupied start/goal to the nearest free cell within this radius (m).

    >>> g = Grid(np.zeros((4, 4), bool), 0.5)
    >>> plan_path(g, (0.25, 0.25), (1.75, 0.25), prune=True).tolist()
    [[0.25, 0.25], [1.75, 0.25]]
    """
    occ = np.asarray(costmap.data)
    if occ.dtype != np.bool_:
        raise ValueError(f"plan_path needs a boolean costmap, got dtype {occ.dtype}")
    pts = np.array([np.asarray(start_xy, float), np.asarray(goal_xy, float)])
    ix, iy, ok = costmap.world_to_cell(pts)
    if not ok[0]:
        raise OutOfMap(f"start {pts[0].tolist()} m is outside the map {costmap.extent_m}")
    if not ok[1]:
        raise OutOfMap(f"goal {pts[1].tolist()} m is outside the map {costmap.extent_m}")
    res = astar(
        occ,
        (ix[0], iy[0]),
        (ix[1], iy[1]),
        cell_cost=cell_cost,
        snap_radius_cells=snap_radius_m / costmap.resolution_m,
    )
    cells = prune_line_of_sight(occ, res.cells) if prune else res.cells
    return costmap.cell_to_world(cells[:, 0], cells[:, 1])


# ---------------------------------------------------------------------------------------------
# cost-to-go field and cost-aware planning on a Nav2 uint8 cost map
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True)
def _dijkstra_kernel(occ, H, W, t, cost, use_cost, corner_cutting, g, pos, hf, hh, hn):
    """Cost from every cell to ``t`` on the 8-connected graph (symmetric edges); ``g`` must
    be ``inf`` on entry. Returns the number of cells settled."""
    dxs = (1, 0, -1, 0, 1, -1, -1, 1)
    dys = (0, 1, 0, -1, 1, 1, -1, -1)
    g[t] = 0.0
    hf[0], hh[0], hn[0] = 0.0, 0.0, t
    pos[t] = 0
    size = 1
    settled = 0
    while size > 0:
        u = _pop(size, hf, hh, hn, pos)
        size -= 1
        settled += 1
        ux = u % W
        uy = u // W
        gu = g[u]
        cu = cost[u] if use_cost else 0.0
        for k in range(8):
            vx = ux + dxs[k]
            vy = uy + dys[k]
            if vx < 0 or vy < 0 or vx >= W or vy >= H:
                continue
            v = vy * W + vx
            if occ[v] or pos[v] == -1:
                continue
            if k >= 4:
                if not corner_cutting and (occ[uy * W + vx] or occ[vy * W + ux]):
                    continue
                step = 1.4142135623730951
            else:
                step = 1.0
            if use_cost:
                step = step * (1.0 + 0.5 * (cu + cost[v]))
            gv = gu + step
            if gv < g[v]:
                g[v] = gv
                if pos[v] >= 0:
                    i = pos[v]
                    hf[i] = gv
                    _sift_up(i, hf, hh, hn, pos)
                else:
                    hf[size], hh[size], hn[size] = gv, 0.0, v
                    _sift_up(size, hf, hh, hn, pos)
                    size += 1
    return settled


def cost_to_go(
    occupied: ArrayLike,
    goal: ArrayLike,
    *,
    cell_cost: ArrayLike | None = None,
    corner_cutting: bool = False,
) -> NDArray[np.float64]:
    """Optimal cost (cell units) from every cell to ``goal`` ``(ix, iy)``; ``inf`` where
    unreachable or occupied. Same graph and edge costs as :func:`astar` (``corner_cutting``
    additionally allows diagonal moves past blocked orthogonal neighbours).

    Returns
    -------
    (H, W) float64

    >>> occ = np.zeros((3, 4), bool); occ[1, 1:3] = True
    >>> cost_to_go(occ, (3, 2))[0, 0]  # the same 5.0 as astar((0, 0) -> (3, 2))
    np.float64(5.0)
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2:
        raise ValueError(f"occupied must be a 2-D array, got shape {occ.shape}")
    occ = occ != 0 if occ.dtype != np.bool_ else occ
    H, W = occ.shape
    gx, gy = _check_cell("goal", goal, H, W)
    out = np.full(H * W, np.inf)
    if occ[gy, gx]:
        return out.reshape(H, W)
    if cell_cost is not None:
        cost = np.ascontiguousarray(cell_cost, dtype=np.float64)
        if cost.shape != (H, W):
            raise ValueError(f"cell_cost shape {cost.shape} != occupied shape {(H, W)}")
        if not np.all(cost >= 0):
            raise ValueError("cell_cost must be >= 0 and not NaN")
        cost = cost.reshape(-1)
        use = True
    else:
        cost = np.zeros(1)
        use = False
    n = H * W
    pos = np.full(n, -2, dtype=np.int32)
    hf = np.empty(n, dtype=np.float64)
    hh = np.empty(n, dtype=np.float64)
    hn = np.empty(n, dtype=np.int64)
    flat = np.ascontiguousarray(occ).reshape(-1).view(np.uint8)
    _dijkstra_kernel(flat, H, W, gy * W + gx, cost, use, bool(corner_cutting), out, pos, hf, hh, hn)
    return out.reshape(H, W)


def costmap_cell_cost(
    cost: ArrayLike,
    *,
    cost_penalty: float = 2.0,
    blocked_cost: int = INSCRIBED,
    allow_unknown: bool = False,
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Blocked mask and per-cell penalty from a Nav2 ``uint8`` cost map ``(H, W)``.

    A cell is blocked when its cost is ``>= blocked_cost`` (default 253: the centre is within
    the inscribed radius of an obstacle) and it is not unknown (255), or when it is unknown
    and ``allow_unknown`` is False. Every other cell gets ``cost_penalty * c / 252``; allowed
    unknown cells count as 252.

    Returns
    -------
    blocked : (H, W) bool
    cell_cost : (H, W) float64, for :func:`astar`'s ``cell_cost``

    >>> b, c = costmap_cell_cost(np.array([[0, 126, 253, 254, 255]], np.uint8))
    >>> b.tolist(), c.round(3).tolist()
    ([[False, False, True, True, True]], [[0.0, 1.0, 0.0, 0.0, 0.0]])
    """
    c = np.asarray(cost)
    if c.ndim != 2 or c.dtype != np.uint8:
        raise ValueError(f"cost must be a 2-D uint8 array, got {c.dtype} shape {c.shape}")
    if not (math.isfinite(cost_penalty) and cost_penalty >= 0):
        raise ValueError(f"cost_penalty must be finite and >= 0, got {cost_penalty}")
    unknown = c == NO_INFORMATION
    blocked = (c >= blocked_cost) & ~unknown
    if not allow_unknown:
        blocked |= unknown
    eff = np.where(unknown, MAX_NON_OBSTACLE, c).astype(np.float64)
    pen = np.where(blocked, 0.0, cost_penalty * eff / MAX_NON_OBSTACLE)
    return blocked, pen


def astar_on_costmap(
    cost: ArrayLike,
    start: ArrayLike,
    goal: ArrayLike,
    *,
    cost_penalty: float = 2.0,
    blocked_cost: int = INSCRIBED,
    allow_unknown: bool = False,
    snap_radius_cells: float = 0.0,
) -> PlanResult:
    """Cost-aware A* on a Nav2 ``uint8`` cost map ``(H, W)``; cells ``(ix, iy)``.

    See :func:`costmap_cell_cost` for which cells block and what the others cost; the search
    is :func:`astar` with that ``cell_cost``. ``PlanResult.cost`` is in cell units.

    Raises
    ------
    OutOfMap, StartOccupied, GoalOccupied, NoPath

    >>> c = np.zeros((5, 7), np.uint8); c[2, 3] = 254; c[1:4, 2:5] = np.maximum(c[1:4, 2:5], 200)
    >>> r = astar_on_costmap(c, (0, 2), (6, 2))
    >>> bool(np.any((r.cells[:, 1] == 2) & (r.cells[:, 0] == 3)))  # not through the obstacle
    False
    """
    blocked, pen = costmap_cell_cost(
        cost, cost_penalty=cost_penalty, blocked_cost=blocked_cost, allow_unknown=allow_unknown
    )
    return astar(blocked, start, goal, cell_cost=pen, snap_radius_cells=snap_radius_cells)


def plan_path_on_costmap(
    cost: ArrayLike,
    origin_xy_m: tuple[float, float],
    resolution_m: float,
    start_xy: ArrayLike,
    goal_xy: ArrayLike,
    *,
    cost_penalty: float = 2.0,
    blocked_cost: int = INSCRIBED,
    allow_unknown: bool = False,
    snap_radius_m: float = 0.0,
) -> NDArray[np.float64]:
    """:func:`astar_on_costmap` in world coordinates; way points ``(N, 2)`` (m), cell centres.

    >>> c = np.zeros((4, 4), np.uint8)
    >>> plan_path_on_costmap(c, (0.0, 0.0), 0.5, (0.25, 0.25), (1.75, 0.25)).tolist()
    [[0.25, 0.25], [0.75, 0.25], [1.25, 0.25], [1.75, 0.25]]
    """
    c = np.asarray(cost)
    g = Grid(np.zeros(c.shape[:2], bool), float(resolution_m), tuple(origin_xy_m))  # type: ignore[arg-type]
    pts = np.array([np.asarray(start_xy, float), np.asarray(goal_xy, float)])
    ix, iy, ok = g.world_to_cell(pts)
    if not ok[0]:
        raise OutOfMap(f"start {pts[0].tolist()} m is outside the map {g.extent_m}")
    if not ok[1]:
        raise OutOfMap(f"goal {pts[1].tolist()} m is outside the map {g.extent_m}")
    res = astar_on_costmap(
        c, (ix[0], iy[0]), (ix[1], iy[1]), cost_penalty=cost_penalty, blocked_cost=blocked_cost,
        allow_unknown=allow_unknown, snap_radius_cells=snap_radius_m / resolution_m,
    )
    return g.cell_to_world(res.cells[:, 0], res.cells[:, 1])
