"""Exact footprint check of poses and trajectories on a ``uint8`` cost grid.

A polygon footprint ``(K, 2)`` (m, base frame, simple polygon, either orientation) posed at
``(x, y, theta)`` covers a set of grid cells; its cost is the largest cost among them, and a
pose collides when that cost is ``>= LETHAL`` (254). Cells outside the grid count as lethal.

Which cells
-----------
A cell counts when the posed polygon overlaps it: every cell that shares a positive area with
the polygon is included (exact for square cells), and no cell the closed polygon does not
touch. (A cell that the polygon only touches along an edge or at a corner, which is decided by
floating-point rounding, may or may not count.) The cells are found as the union of

* the cells each polygon edge passes through (a grid traversal of the segment), and
* the cells whose centre lies inside the polygon (even-odd scanline at the cell centres).

A cell that shares area with the polygon either has the outline cross its interior (first
set) or lies wholly inside the polygon (second set), so the union is exact: outline **and**
interior, unlike a check of the outline alone.

Trajectories are checked at their poses and at poses interpolated between them so that no
point of the footprint moves more than ``max_step_m`` (default half a cell) from one checked
pose to the next; the swept area between checked poses is not rasterised.

:func:`footprint_cells_reference` clips the polygon against every cell
(Sutherland-Hodgman) and gives the two bounds (positive area / touched) the kernels are
tested against.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import angle_diff
from ftnav.planning.layers import LETHAL

__all__ = [
    "footprint_cost",
    "footprint_cells",
    "poses_cost",
    "trajectory_collides",
    "trajectory_first_collision",
    "check_footprint",
]


# ---------------------------------------------------------------------------------------------
# kernels (grid units: cell (ix, iy) is the square [ix, ix + 1] x [iy, iy + 1])
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True, inline="always")
def _visit(cost, mask, write, ix, iy, best):
    c = cost[iy, ix]
    if write:
        mask[iy, ix] = 1
    if c > best:
        return c
    return best


@nb.njit(cache=True)
def _next_lethal(cost, lethal):
    """``(H, W)`` int32: for each cell the smallest column ``>= ix`` in its row whose cost is
    ``>= lethal`` (``W`` when none), so that a row span ``[c0, c1]`` holds a lethal cell iff
    ``nxt[iy, c0] <= c1``."""
    H, W = cost.shape
    nxt = np.empty((H, W), dtype=np.int32)
    for iy in range(H):
        n = W
        for ix in range(W - 1, -1, -1):
            if cost[iy, ix] >= lethal:
                n = ix
            nxt[iy, ix] = n
    return nxt


@nb.njit(cache=True)
def _posed_max(cost, px, py, stop, mask, write, nxt, use_spans):
    """Largest cost over the cells the polygon (grid units, ``px, py`` (K,)) overlaps.

    Returns ``LETHAL`` at once when the polygon leaves the grid; stops early once the maximum
    reaches ``stop``. When ``write``, every covered cell is set to 1 in ``mask``. When
    ``use_spans`` (a collision query: ``nxt`` from :func:`_next_lethal` with the same
    ``stop``), interior rows are tested in O(1) each and the result is only meaningful as
    ``>= stop`` or not.
    """
    H, W = cost.shape
    K = px.shape[0]
    xmin = px[0]
    xmax = px[0]
    ymin = py[0]
    ymax = py[0]
    for k in range(1, K):
        xmin = min(xmin, px[k])
        xmax = max(xmax, px[k])
        ymin = min(ymin, py[k])
        ymax = max(ymax, py[k])
    out_of_map = xmin < 0.0 or ymin < 0.0 or xmax >= W or ymax >= H
    if out_of_map and not write:
        return LETHAL
    best = 0
    # 1. outline: grid traversal of every edge
    for k in range(K):
        ax = px[k]
        ay = py[k]
        bx = px[(k + 1) % K]
        by = py[(k + 1) % K]
        ix = int(math.floor(ax))
        iy = int(math.floor(ay))
        ex = int(math.floor(bx))
        ey = int(math.floor(by))
        dx = bx - ax
        dy = by - ay
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        nx = abs(ex - ix)
        ny = abs(ey - iy)
        if dx != 0.0:
            tdx = 1.0 / abs(dx)
            tmx = ((ix + 1 - ax) if dx > 0 else (ax - ix)) * tdx
        else:
            tdx = math.inf
            tmx = math.inf
        if dy != 0.0:
            tdy = 1.0 / abs(dy)
            tmy = ((iy + 1 - ay) if dy > 0 else (ay - iy)) * tdy
        else:
            tdy = math.inf
            tmy = math.inf
        if 0 <= ix < W and 0 <= iy < H:
            best = _visit(cost, mask, write, ix, iy, best)
        while nx > 0 or ny > 0:
            if ny == 0 or (nx > 0 and tmx < tmy):
                ix += sx
                tmx += tdx
                nx -= 1
            elif nx == 0 or tmy < tmx:
                iy += sy
                tmy += tdy
                ny -= 1
            else:  # through a lattice corner
                ix += sx
                iy += sy
                tmx += tdx
                tmy += tdy
                nx -= 1
                ny -= 1
            if 0 <= ix < W and 0 <= iy < H:
                best = _visit(cost, mask, write, ix, iy, best)
        if best >= stop:
            return best
    # 2. interior: cells whose centre is inside (even-odd rule on the row through the centres)
    xs = np.empty(K, dtype=np.float64)
    r0 = max(int(math.floor(ymin - 0.5)) + 1, 0)  # first row with centre above ymin
    r1 = min(int(math.floor(ymax - 0.5)), H - 1)
    for iy in range(r0, r1 + 1):
        yc = iy + 0.5
        m = 0
        for k in range(K):
            ay = py[k]
            by = py[(k + 1) % K]
            if (ay <= yc) != (by <= yc):
                ax = px[k]
                bx = px[(k + 1) % K]
                xs[m] = ax + (yc - ay) * (bx - ax) / (by - ay)
                m += 1
        # insertion sort (K is small)
        for i in range(1, m):
            v = xs[i]
            j = i - 1
            while j >= 0 and xs[j] > v:
                xs[j + 1] = xs[j]
                j -= 1
            xs[j + 1] = v
        for i in range(0, m - 1, 2):
            c0 = max(int(math.ceil(xs[i] - 0.5)), 0)
            c1 = min(int(math.floor(xs[i + 1] - 0.5)), W - 1)
            if use_spans:
                if c0 <= c1 and nxt[iy, c0] <= c1:
                    return stop
                continue
            for ix in range(c0, c1 + 1):
                best = _visit(cost, mask, write, ix, iy, best)
            if best >= stop:
                return best
    if out_of_map:
        return LETHAL
    return best


@nb.njit(cache=True, inline="always")
def _pose_to_grid(fp, x, y, th, ox, oy, res, px, py):
    c = math.cos(th)
    s = math.sin(th)
    inv = 1.0 / res
    for k in range(fp.shape[0]):
        px[k] = (x + c * fp[k, 0] - s * fp[k, 1] - ox) * inv
        py[k] = (y + s * fp[k, 0] + c * fp[k, 1] - oy) * inv


@nb.njit(cache=True)
def _footprint_cost(cost, ox, oy, res, fp, x, y, th, stop):
    K = fp.shape[0]
    px = np.empty(K, dtype=np.float64)
    py = np.empty(K, dtype=np.float64)
    _pose_to_grid(fp, x, y, th, ox, oy, res, px, py)
    dummy = np.zeros((1, 1), dtype=np.uint8)
    nxt = np.zeros((1, 1), dtype=np.int32)
    return _posed_max(cost, px, py, stop, dummy, False, nxt, False)


@nb.njit(cache=True)
def footprint_cost(cost, origin_x_m, origin_y_m, resolution_m, fp_xy, x_m, y_m, theta_rad):
    """Largest cost (int) over every cell the footprint posed at ``(x_m, y_m, theta_rad)``
    overlaps; ``LETHAL`` (254) when it leaves the grid.

    ``cost`` (H, W) uint8 indexed ``[iy, ix]``, origin = lower-left corner of cell (0, 0),
    ``fp_xy`` (K, 2) float64 polygon (m, base frame). Compiled (numba); see the module
    docstring for which cells count.

    >>> cost = np.zeros((10, 10), np.uint8); cost[5, 8] = 77
    >>> fp = np.array([[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]])
    >>> int(footprint_cost(cost, 0.0, 0.0, 0.1, fp, 0.5, 0.5, 0.0))
    0
    >>> int(footprint_cost(cost, 0.0, 0.0, 0.1, fp, 0.75, 0.5, 0.0))
    77
    """
    return _footprint_cost(cost, origin_x_m, origin_y_m, resolution_m, fp_xy, x_m, y_m,
                           theta_rad, 256)


@nb.njit(cache=True)
def _poses_cost(cost, ox, oy, res, fp, poses, stop, out):
    K = fp.shape[0]
    px = np.empty(K, dtype=np.float64)
    py = np.empty(K, dtype=np.float64)
    dummy = np.zeros((1, 1), dtype=np.uint8)
    nxt = np.zeros((1, 1), dtype=np.int32)
    for i in range(poses.shape[0]):
        _pose_to_grid(fp, poses[i, 0], poses[i, 1], poses[i, 2], ox, oy, res, px, py)
        out[i] = _posed_max(cost, px, py, stop, dummy, False, nxt, False)


@nb.njit(cache=True)
def _first_collision(cost, ox, oy, res, fp, poses, dth_all, lethal, max_step, rad):
    """Index of the first pose segment that collides (-1 if none); poses interpolated so that
    no footprint point moves more than ``max_step`` (m); ``rad`` = circumscribed radius (m);
    ``dth_all[i]`` = heading change from pose ``i - 1`` to pose ``i`` (wrapped, rad)."""
    K = fp.shape[0]
    px = np.empty(K, dtype=np.float64)
    py = np.empty(K, dtype=np.float64)
    dummy = np.zeros((1, 1), dtype=np.uint8)
    nxt = _next_lethal(cost, lethal)
    n = poses.shape[0]
    for i in range(n):
        x1 = poses[i, 0]
        y1 = poses[i, 1]
        t1 = poses[i, 2]
        if i == 0:
            _pose_to_grid(fp, x1, y1, t1, ox, oy, res, px, py)
            if _posed_max(cost, px, py, lethal, dummy, False, nxt, True) >= lethal:
                return 0
            continue
        x0 = poses[i - 1, 0]
        y0 = poses[i - 1, 1]
        t0 = poses[i - 1, 2]
        dth = dth_all[i]
        move = math.hypot(x1 - x0, y1 - y0) + rad * abs(dth)
        m = max(int(math.ceil(move / max_step)), 1)
        for j in range(1, m + 1):
            f = j / m
            _pose_to_grid(fp, x0 + f * (x1 - x0), y0 + f * (y1 - y0), t0 + f * dth,
                          ox, oy, res, px, py)
            if _posed_max(cost, px, py, lethal, dummy, False, nxt, True) >= lethal:
                return i
    return -1


# ---------------------------------------------------------------------------------------------
# public wrappers
# ---------------------------------------------------------------------------------------------


def check_footprint(footprint_xy: ArrayLike) -> NDArray[np.float64]:
    """Validate a footprint: ``(K >= 3, 2)`` finite, non-zero area, simple (no two non-adjacent
    edges meet). Returns it as a C-contiguous float64 array.

    >>> check_footprint([[0, 0], [1, 0], [0, 1]]).shape
    (3, 2)
    """
    fp = np.ascontiguousarray(footprint_xy, dtype=np.float64)
    if fp.ndim != 2 or fp.shape[1] != 2 or fp.shape[0] < 3:
        raise ValueError(f"footprint must be (K >= 3, 2) points, got shape {fp.shape}")
    if not np.all(np.isfinite(fp)):
        raise ValueError("footprint points must be finite")
    q = np.roll(fp, -1, axis=0)
    K = len(fp)
    # every pair of non-adjacent edges (i, j), i < j: do they share a point?
    i, j = np.triu_indices(K, 2)
    keep = ~((i == 0) & (j == K - 1))
    i, j = i[keep], j[keep]
    a, b, c, d = fp[i], q[i], fp[j], q[j]

    def cross(o, u, v):
        return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (v[:, 0] - o[:, 0])

    d1, d2, d3, d4 = cross(c, d, a), cross(c, d, b), cross(a, b, c), cross(a, b, d)
    straddle = ((d1 > 0) != (d2 > 0)) | (d1 == 0) | (d2 == 0)
    straddle &= ((d3 > 0) != (d4 > 0)) | (d3 == 0) | (d4 == 0)
    # collinear pairs straddle trivially: they meet only if their boxes overlap
    collinear = (d1 == 0) & (d2 == 0)
    boxes = np.all(np.minimum(c, d) <= np.maximum(a, b), axis=1) & \
        np.all(np.maximum(c, d) >= np.minimum(a, b), axis=1)
    meet = straddle & (~collinear | boxes)
    if meet.any():
        k = int(np.argmax(meet))
        raise ValueError(f"footprint is not a simple polygon: edges {i[k]} and {j[k]} meet")
    area = 0.5 * float(np.sum(fp[:, 0] * q[:, 1] - q[:, 0] * fp[:, 1]))
    if abs(area) < 1e-12:
        raise ValueError("footprint has zero area")
    return fp


def _prep(cost: ArrayLike) -> NDArray[np.uint8]:
    c = np.asarray(cost)
    if c.ndim != 2 or c.dtype != np.uint8:
        raise ValueError(f"cost must be a 2-D uint8 array, got {c.dtype} shape {c.shape}")
    return np.ascontiguousarray(c)


def _poses(poses: ArrayLike) -> NDArray[np.float64]:
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=np.float64)))
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"poses must be (N, 3) [x_m, y_m, theta_rad], got shape {p.shape}")
    return p


def footprint_cells(
    shape: tuple[int, int],
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    pose: ArrayLike,
) -> NDArray[np.bool_]:
    """``(H, W)`` bool mask of the in-map cells the posed footprint overlaps.

    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> int(footprint_cells((10, 10), 0.0, 0.0, 0.1, fp, (0.52, 0.53, 0.0)).sum())  # 5 x 3 cells
    15
    """
    H, W = (int(v) for v in shape)
    fp = check_footprint(fp_xy)
    x, y, th = (float(v) for v in np.asarray(pose, dtype=float).ravel()[:3])
    px = np.empty(len(fp))
    py = np.empty(len(fp))
    _pose_to_grid(fp, x, y, th, float(origin_x_m), float(origin_y_m), float(resolution_m), px, py)
    mask = np.zeros((H, W), dtype=np.uint8)
    _posed_max(np.zeros((H, W), np.uint8), px, py, 256, mask, True, np.zeros((1, 1), np.int32), False)
    return mask.view(np.bool_)


def poses_cost(
    cost: ArrayLike,
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    poses: ArrayLike,
) -> NDArray[np.int64]:
    """:func:`footprint_cost` of every pose ``(N, 3)``; returns ``(N,)`` int64.

    >>> cost = np.zeros((10, 10), np.uint8); cost[5, 8] = 77
    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> poses_cost(cost, 0.0, 0.0, 0.1, fp, [[0.5, 0.5, 0.0], [0.75, 0.5, 0.0], [0.1, 0.5, 0.0]])
    array([  0,  77, 254])
    """
    c = _prep(cost)
    fp = check_footprint(fp_xy)
    p = _poses(poses)
    out = np.empty(len(p), dtype=np.int64)
    _poses_cost(c, float(origin_x_m), float(origin_y_m), float(resolution_m), fp, p, 256, out)
    return out


def trajectory_first_collision(
    cost: ArrayLike,
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    poses: ArrayLike,
    *,
    lethal_cost: int = LETHAL,
    max_step_m: float | None = None,
) -> int:
    """Index ``i`` of the first pose whose segment from pose ``i - 1`` (or pose 0 itself)
    reaches ``lethal_cost``, or -1 when the whole trajectory ``(N, 3)`` is free.

    Between consecutive poses the pose is interpolated (position linearly, heading along
    the shorter way) so that no footprint point moves more than ``max_step_m`` (default
    ``resolution_m / 2``) between checked poses.

    >>> cost = np.zeros((10, 30), np.uint8); cost[:, 20] = 254
    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> trajectory_first_collision(cost, 0.0, 0.0, 0.1, fp, [[0.5, 0.5, 0], [1.5, 0.5, 0], [2.8, 0.5, 0]])
    2
    """
    c = _prep(cost)
    fp = check_footprint(fp_xy)
    p = _poses(poses)
    step = resolution_m / 2 if max_step_m is None else float(max_step_m)
    if not step > 0:
        raise ValueError(f"max_step_m must be > 0, got {max_step_m}")
    rad = float(np.max(np.hypot(fp[:, 0], fp[:, 1])))
    dth = np.zeros(len(p))
    dth[1:] = angle_diff(p[1:, 2], p[:-1, 2])
    return int(_first_collision(c, float(origin_x_m), float(origin_y_m), float(resolution_m),
                                fp, p, dth, int(lethal_cost), step, rad))


def trajectory_collides(
    cost: ArrayLike,
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    poses: ArrayLike,
    *,
    lethal_cost: int = LETHAL,
    max_step_m: float | None = None,
) -> bool:
    """True when the footprint along ``poses`` (N, 3) reaches ``lethal_cost`` somewhere (see
    :func:`trajectory_first_collision`).

    >>> cost = np.zeros((10, 30), np.uint8); cost[:, 20] = 254
    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> trajectory_collides(cost, 0.0, 0.0, 0.1, fp, [[0.5, 0.5, 0], [1.5, 0.5, 0]])
    False
    """
    return trajectory_first_collision(cost, origin_x_m, origin_y_m, resolution_m, fp_xy, poses,
                                      lethal_cost=lethal_cost, max_step_m=max_step_m) >= 0


# ---------------------------------------------------------------------------------------------
# brute-force reference
# ---------------------------------------------------------------------------------------------


def _clip_area(poly: NDArray[np.float64], x0: float, x1: float, y0: float, y1: float) -> float:
    """Area of ``poly`` (K, 2) inside the rectangle (Sutherland-Hodgman; any simple polygon)."""
    pts = [tuple(p) for p in poly]
    for axis, bound, keep_less in ((0, x0, False), (0, x1, True), (1, y0, False), (1, y1, True)):
        if not pts:
            return 0.0
        out = []
        n = len(pts)
        for i in range(n):
            a, b = pts[i], pts[(i + 1) % n]
            ina = (a[axis] <= bound) if keep_less else (a[axis] >= bound)
            inb = (b[axis] <= bound) if keep_less else (b[axis] >= bound)
            if ina:
                out.append(a)
            if ina != inb:
                t = (bound - a[axis]) / (b[axis] - a[axis])
                out.append((a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])))
        pts = out
    if len(pts) < 3:
        return 0.0
    p = np.array(pts)
    q = np.roll(p, -1, axis=0)
    return abs(0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1])))


def footprint_cells_reference(
    shape: tuple[int, int],
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    pose: ArrayLike,
    tol: float = 1e-7,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Brute-force bounds on :func:`footprint_cells`: ``(overlap, touched)`` masks, each (H, W).

    ``overlap``: cells that share an area ``> tol**2`` (cell units) with the polygon;
    ``touched``: cells that share a positive area with the polygon once each cell is grown by
    ``tol`` cells on every side. The exact set lies between them.

    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> lo, hi = footprint_cells_reference((10, 10), 0.0, 0.0, 0.1, fp, (0.52, 0.53, 0.0))
    >>> int(lo.sum()), int(hi.sum())
    (15, 15)
    """
    H, W = shape
    fp = np.asarray(fp_xy, dtype=float)
    x, y, th = (float(v) for v in np.asarray(pose, dtype=float).ravel()[:3])
    c, s = math.cos(th), math.sin(th)
    poly = np.column_stack([(x + c * fp[:, 0] - s * fp[:, 1] - origin_x_m) / resolution_m,
                            (y + s * fp[:, 0] + c * fp[:, 1] - origin_y_m) / resolution_m])
    lo = np.zeros((H, W), bool)
    hi = np.zeros((H, W), bool)
    ix0 = max(int(math.floor(poly[:, 0].min())) - 1, 0)
    ix1 = min(int(math.floor(poly[:, 0].max())) + 1, W - 1)
    iy0 = max(int(math.floor(poly[:, 1].min())) - 1, 0)
    iy1 = min(int(math.floor(poly[:, 1].max())) + 1, H - 1)
    for iy in range(iy0, iy1 + 1):
        for ix in range(ix0, ix1 + 1):
            rel = poly - (ix, iy)  # clip near the origin: the areas stay precise
            lo[iy, ix] = _clip_area(rel, 0.0, 1.0, 0.0, 1.0) > tol * tol
            hi[iy, ix] = _clip_area(rel, -tol, 1 + tol, -tol, 1 + tol) > 0
    return lo, hi


def footprint_cost_reference(
    cost: ArrayLike,
    origin_x_m: float,
    origin_y_m: float,
    resolution_m: float,
    fp_xy: ArrayLike,
    pose: ArrayLike,
) -> tuple[int, int]:
    """Bounds ``(low, high)`` on :func:`footprint_cost` from :func:`footprint_cells_reference`
    (an out-of-map overlap gives ``LETHAL``).

    >>> cost = np.zeros((10, 10), np.uint8); cost[5, 8] = 77
    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> footprint_cost_reference(cost, 0.0, 0.0, 0.1, fp, (0.75, 0.5, 0.0))
    (77, 77)
    """
    c = np.asarray(cost)
    H, W = c.shape
    fp = np.asarray(fp_xy, dtype=float)
    x, y, th = (float(v) for v in np.asarray(pose, dtype=float).ravel()[:3])
    cs, sn = math.cos(th), math.sin(th)
    gx = (x + cs * fp[:, 0] - sn * fp[:, 1] - origin_x_m) / resolution_m
    gy = (y + sn * fp[:, 0] + cs * fp[:, 1] - origin_y_m) / resolution_m
    lo, hi = footprint_cells_reference((H, W), origin_x_m, origin_y_m, resolution_m, fp, pose)
    tol = 1e-7
    out_lo = gx.min() < -tol or gy.min() < -tol or gx.max() > W + tol or gy.max() > H + tol
    out_hi = gx.min() < tol or gy.min() < tol or gx.max() > W - tol or gy.max() > H - tol
    low = LETHAL if out_lo else int(c[lo].max(initial=0))
    high = max(int(c[hi].max(initial=0)), LETHAL if out_hi else 0)
    return low, high
