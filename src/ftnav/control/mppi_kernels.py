"""Numba kernels of the MPPI controller (:mod:`ftnav.control.mppi`) and their numpy references.

Conventions
-----------
* A batch of ``K`` sampled control sequences of ``T`` steps is ``ctrl (K, T, 2)`` with columns
  ``[v_mps, w_radps]``; ``ctrl[k, t]`` is applied during step ``t`` (``[t dt, (t+1) dt)``).
* Its rollout is ``traj (K, T, 3)``: ``traj[k, t]`` is the pose ``[x_m, y_m, theta_rad]`` at the
  *end* of step ``t`` (heading not wrapped). The model is Nav2's diff-drive integration:
  ``x += v cos(theta) dt; y += v sin(theta) dt; theta += w dt`` (heading of the step start).
* The cost map is Nav2-style ``uint8`` (``(H, W)``, indexed ``[iy, ix]``, 254 lethal, 253
  inscribed, 255 unknown); ``origin`` is the lower-left corner of cell ``(0, 0)``. Points outside
  the window read as free (0): the navigator sizes the window to contain the horizon.
* A footprint is a polygon ``poly (P, 2)`` in the base frame (m) or, with ``P == 0``, a circle of
  ``radius``.

Every kernel runs the samples independently (``prange`` over blocks of samples; each sample
writes only its own rows), so results do not depend on the number of threads.

Speed (one control cycle at Nav2's defaults, 2000 x 56, in ``benchmarks/bench_mppi.py``), with
the results of the direct forms kept:

* **Rollout**: the heading's cosine and sine are carried along by rotating them by each step's
  turn, whose sine and cosine come from a Taylor series in a loop the compiler vectorises
  (``math.sin``/``cos`` beyond ``_SMALL_TURN_RAD``); controls and headings are the same numbers
  as the direct form, positions agree to ~1e-15 m.
* **Footprint cost**: the cost critic only needs "does the footprint overlap a lethal cell".
  Per call, row prefix counts and a summed-area table of lethal cells are built over the window
  the trajectories can reach; per pose, the polygon's bounding box (O(1)), then its convex
  hull's x-extent in each cell row (a few O(1) row queries) rule most poses out exactly, and
  the rest are decided row by row (:func:`_placed_hits_lethal`); only a pose with a coordinate
  within 1e-9 cell of a grid line goes to the cell-by-cell scan (:func:`_placed_cost`, the
  scan :func:`footprint_cell_cost` runs). The same cells count as overlapped throughout.
* **Obstacles critic**: the heading's cosine and sine only for poses with an obstacle near,
  the square root only for obstacles not clearly beyond the margin.
* **Update**: Nav2's control cost, the softmax and the weighted mean in one numba pass
  (:func:`weighted_mean_control`; the sums run in another order than numpy's, ~1e-15).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import angle_diff

__all__ = [
    "N_CRITICS",
    "CRITIC_NAMES",
    "rollout",
    "footprint_cell_cost",
    "polygon_signed_distance",
    "furthest_path_index",
    "score",
    "weighted_mean_control",
]

CRITIC_NAMES = ("constraint", "cost", "goal", "goal_angle", "path_align", "path_follow",
                "path_angle", "prefer_forward", "obstacles")
N_CRITICS = len(CRITIC_NAMES)
_LETHAL = 254
_INSCRIBED = 253
_NO_INFO = 255


# --------------------------------------------------------------------------------- rollout


@njit(cache=True, inline="always")
def _accel_clamp(x, x_prev, up, down):
    """Clamp ``x`` to what is reachable from ``x_prev`` in one step: speeding up (away from 0)
    by at most ``up``, slowing down by at most ``down`` (both >= 0)."""
    if x_prev >= 0.0:
        lo = x_prev - down
        hi = x_prev + up
    else:
        lo = x_prev - up
        hi = x_prev + down
    return min(max(x, lo), hi)


# Taylor coefficients of sin and cos (1/n! with alternating signs) for |a| <= _SMALL_TURN_RAD
_S3, _S5, _S7, _S9, _S11, _S13 = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0,
                                  -1.0 / 39916800.0, 1.0 / 6227020800.0)
_C2, _C4, _C6, _C8, _C10, _C12, _C14 = (-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0,
                                        -1.0 / 3628800.0, 1.0 / 479001600.0,
                                        -1.0 / 87178291200.0)
# up to this turn per step (rad) the series above are exact to a unit in the last place (the
# first dropped terms, a^15/15! and a^16/16!, are < 1e-22 at 0.3 rad); above it math.sin/cos
_SMALL_TURN_RAD = 0.3


@njit(cache=True, inline="always")
def _sincos_series(x):
    """``(sin x, cos x)`` by the Taylor series, for ``|x| <= _SMALL_TURN_RAD``."""
    x2 = x * x
    return (x + x * x2 * (_S3 + x2 * (_S5 + x2 * (_S7 + x2 * (_S9 + x2 * (_S11 + x2 * _S13))))),
            1.0 + x2 * (_C2 + x2 * (_C4 + x2 * (_C6 + x2 * (_C8 + x2 * (_C10 + x2 * (_C12 + x2 * _C14)))))))


@njit(cache=True, inline="always")
def _turn_sincos(a, sa, ca):
    """``sa[t], ca[t] = sin(a[t]), cos(a[t])`` of the steps' turns ``a = w dt`` (rad): a Taylor
    series (multiplications only, a loop the compiler vectorises) where ``|a| <=
    _SMALL_TURN_RAD``, ``math.sin`` / ``math.cos`` elsewhere."""
    n = a.shape[0]
    for t in range(n):
        x = a[t]
        x2 = x * x
        sa[t] = x + x * x2 * (_S3 + x2 * (_S5 + x2 * (_S7 + x2 * (_S9 + x2 * (_S11 + x2 * _S13)))))
        ca[t] = 1.0 + x2 * (_C2 + x2 * (_C4 + x2 * (_C6 + x2 * (_C8 + x2 * (_C10 + x2 * (_C12 + x2 * _C14))))))
    for t in range(n):
        if abs(a[t]) > _SMALL_TURN_RAD:
            sa[t] = math.sin(a[t])
            ca[t] = math.cos(a[t])


_ROLLOUT_BLOCK = 32  # samples per parallel task (each task owns its scratch rows)


@njit(cache=True, parallel=True)
def _rollout_kernel(u, eps, v0, w0, x0, y0, th0, dt, v_lo, v_hi, w_hi, dv_up, dv_down, dw,
                    ctrl, traj):  # pragma: no cover - compiled
    """Per sample, three passes over the horizon: the constrained controls and the heading
    (summed exactly as ``theta += w dt``), the sine and cosine of every step's turn, then the
    positions, with the heading's cosine and sine carried along by rotating them by each turn
    (angle addition) instead of evaluating ``cos(theta)``, ``sin(theta)`` at every step. Positions
    agree with the direct form to ~1e-15 m over the horizon (``rollout_reference``)."""
    K = eps.shape[0]
    T = eps.shape[1]
    c0 = math.cos(th0)
    s0 = math.sin(th0)
    n_blocks = (K + _ROLLOUT_BLOCK - 1) // _ROLLOUT_BLOCK
    for b in prange(n_blocks):
        turn = np.empty(T)
        sa = np.empty(T)
        ca = np.empty(T)
        for k in range(b * _ROLLOUT_BLOCK, min((b + 1) * _ROLLOUT_BLOCK, K)):
            vp = v0
            wp = w0
            th = th0
            for t in range(T):
                v = min(max(u[t, 0] + eps[k, t, 0], v_lo), v_hi)
                w = min(max(u[t, 1] + eps[k, t, 1], -w_hi), w_hi)
                v = _accel_clamp(v, vp, dv_up, dv_down)
                w = _accel_clamp(w, wp, dw, dw)
                ctrl[k, t, 0] = v
                ctrl[k, t, 1] = w
                a = w * dt
                turn[t] = a
                th += a
                traj[k, t, 2] = th
                vp = v
                wp = w
            _turn_sincos(turn, sa, ca)
            x = x0
            y = y0
            c = c0
            s = s0
            for t in range(T):
                v = ctrl[k, t, 0]
                x += v * c * dt
                y += v * s * dt
                c, s = c * ca[t] - s * sa[t], s * ca[t] + c * sa[t]
                traj[k, t, 0] = x
                traj[k, t, 1] = y


def rollout(u: NDArray[np.float64], eps: NDArray, state: ArrayLike, dt_s: float,
            v_limits_mps: tuple[float, float], w_max_radps: float,
            accel: tuple[float, float, float]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Sample, constrain and integrate ``K`` control sequences.

    Parameters
    ----------
    u : (T, 2)
        Mean control sequence ``[v, w]``.
    eps : (K, T, 2)
        Perturbations (float32 or float64).
    state : (5,)
        ``[x_m, y_m, theta_rad, v_mps, w_radps]`` now.
    dt_s : float
        Model step (s).
    v_limits_mps : (v_min, v_max)
    w_max_radps : float
    accel : (dv_up, dv_down, dw)
        Largest change per step (m/s, m/s, rad/s) when speeding up, slowing down, turning.

    Returns
    -------
    ctrl : (K, T, 2)
        The sampled controls after the limits: ``clip(u + eps)``, then within one step's
        acceleration of the previous step's velocity (the first step's of ``state``).
    traj : (K, T, 3)

    >>> c, tr = rollout(np.full((3, 2), [1.0, 0.0]), np.zeros((1, 3, 2)), [0, 0, 0, 0, 0], 0.1,
    ...                 (-1.0, 1.0), 1.0, (0.2, 0.3, 0.5))
    >>> c[0, :, 0].round(3).tolist(), tr[0, -1].round(3).tolist()
    ([0.2, 0.4, 0.6], [0.12, 0.0, 0.0])
    """
    s = np.asarray(state, dtype=np.float64).reshape(5)
    u = np.ascontiguousarray(u, dtype=np.float64)
    K, T = eps.shape[0], eps.shape[1]
    ctrl = np.empty((K, T, 2))
    traj = np.empty((K, T, 3))
    _rollout_kernel(u, eps, s[3], s[4], s[0], s[1], s[2], float(dt_s), float(v_limits_mps[0]),
                    float(v_limits_mps[1]), float(w_max_radps), float(accel[0]), float(accel[1]),
                    float(accel[2]), ctrl, traj)
    return ctrl, traj


def rollout_reference(u, eps, state, dt_s, v_limits_mps, w_max_radps, accel):
    """Plain numpy :func:`rollout` (vectorised over the batch, a loop over time).

    >>> c, tr = rollout_reference(np.full((3, 2), [1.0, 0.0]), np.zeros((1, 3, 2)),
    ...                           [0, 0, 0, 0, 0], 0.1, (-1.0, 1.0), 1.0, (0.2, 0.3, 0.5))
    >>> tr[0, -1].round(3).tolist()
    [0.12, 0.0, 0.0]
    """
    s = np.asarray(state, dtype=np.float64).reshape(5)
    eps = np.asarray(eps, dtype=np.float64)
    K, T = eps.shape[:2]
    up, down, dw = accel

    def clamp(x, prev, a_up, a_down):
        lo = np.where(prev >= 0, prev - a_down, prev - a_up)
        hi = np.where(prev >= 0, prev + a_up, prev + a_down)
        return np.minimum(np.maximum(x, lo), hi)

    ctrl = np.empty((K, T, 2))
    traj = np.empty((K, T, 3))
    vp, wp = np.full(K, s[3]), np.full(K, s[4])
    x, y, th = np.full(K, s[0]), np.full(K, s[1]), np.full(K, s[2])
    for t in range(T):
        v = np.clip(u[t, 0] + eps[:, t, 0], v_limits_mps[0], v_limits_mps[1])
        w = np.clip(u[t, 1] + eps[:, t, 1], -w_max_radps, w_max_radps)
        v = clamp(v, vp, up, down)
        w = clamp(w, wp, dw, dw)
        ctrl[:, t, 0], ctrl[:, t, 1] = v, w
        x = x + v * np.cos(th) * dt_s
        y = y + v * np.sin(th) * dt_s
        th = th + w * dt_s
        traj[:, t, 0], traj[:, t, 1], traj[:, t, 2] = x, y, th
        vp, wp = v, w
    return ctrl, traj


# ------------------------------------------------------------------------------- footprint


@njit(cache=True)
def _cell_cost(grid, ix, iy):
    if ix < 0 or iy < 0 or iy >= grid.shape[0] or ix >= grid.shape[1]:
        return 0
    return int(grid[iy, ix])


@njit(cache=True, inline="always")
def _place(poly, x, y, th, res, ox, oy, vx, vy):  # pragma: no cover - compiled
    """The polygon's vertices at pose ``(x, y, th)`` in cell units: ``vx, vy (P,)``."""
    _place_cs(poly, x, y, math.cos(th), math.sin(th), res, ox, oy, vx, vy)


@njit(cache=True, inline="always")
def _place_cs(poly, x, y, c, s, res, ox, oy, vx, vy):  # pragma: no cover - compiled
    """:func:`_place` with the heading's cosine ``c`` and sine ``s`` given."""
    for i in range(poly.shape[0]):
        vx[i] = (x + c * poly[i, 0] - s * poly[i, 1] - ox) / res
        vy[i] = (y + s * poly[i, 0] + c * poly[i, 1] - oy) / res


@njit(cache=True)
def _placed_cost(grid, vx, vy, buf):  # pragma: no cover - compiled
    """Max cost of the cells the placed polygon ``vx, vy`` (cell units) overlaps: cells crossed
    by an edge (exact grid traversal) and cells whose centre lies inside (scan line, even-odd
    rule). Stops at lethal. ``buf (P + 1,)`` is scratch."""
    P = vx.shape[0]
    best = 0
    ymin = 1e300
    ymax = -1e300
    for i in range(P):
        j = i + 1 if i + 1 < P else 0
        ax = vx[i]
        ay = vy[i]
        bx = vx[j]
        by = vy[j]
        ymin = min(ymin, ay)
        ymax = max(ymax, ay)
        ix = int(math.floor(ax))
        iy = int(math.floor(ay))
        ex = int(math.floor(bx))
        ey = int(math.floor(by))
        dx = bx - ax
        dy = by - ay
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        tmx = ((ix + 1 - ax) / dx if dx > 0 else (ax - ix) / -dx) if dx != 0 else 1e300
        tmy = ((iy + 1 - ay) / dy if dy > 0 else (ay - iy) / -dy) if dy != 0 else 1e300
        tdx = 1.0 / abs(dx) if dx != 0 else 1e300
        tdy = 1.0 / abs(dy) if dy != 0 else 1e300
        n = abs(ex - ix) + abs(ey - iy) + 1
        for _ in range(n):
            v = _cell_cost(grid, ix, iy)
            if v == _LETHAL:
                return v
            if v > best and v != _NO_INFO:
                best = v
            if ix == ex and iy == ey:
                break
            if tmx < tmy:
                ix += sx
                tmx += tdx
            else:
                iy += sy
                tmy += tdy
    # interior: rows of cell centres yc = iy + 0.5 inside [ymin, ymax]
    r0 = int(math.ceil(ymin - 0.5))
    r1 = int(math.floor(ymax - 0.5))
    for iy in range(r0, r1 + 1):
        yc = iy + 0.5
        m = 0
        for i in range(P):
            j = i + 1 if i + 1 < P else 0
            ay = vy[i]
            by = vy[j]
            if (ay <= yc) != (by <= yc):
                ax = vx[i]
                bx = vx[j]
                xc = ax + (yc - ay) * (bx - ax) / (by - ay)
                q = m
                while q > 0 and buf[q - 1] > xc:  # insertion sort
                    buf[q] = buf[q - 1]
                    q -= 1
                buf[q] = xc
                m += 1
        for p in range(0, m - 1, 2):
            c0 = int(math.ceil(buf[p] - 0.5))
            c1 = int(math.floor(buf[p + 1] - 0.5))
            for ix in range(c0, c1 + 1):
                v = _cell_cost(grid, ix, iy)
                if v == _LETHAL:
                    return v
                if v > best and v != _NO_INFO:
                    best = v
    return best


@njit(cache=True)
def _footprint_cost(grid, res, ox, oy, poly, x, y, th, buf):  # pragma: no cover - compiled
    """:func:`_placed_cost` of the polygon at a pose; ``buf (3 P + 1,)`` is scratch."""
    P = poly.shape[0]
    vx = buf[:P]
    vy = buf[P:2 * P]
    _place(poly, x, y, th, res, ox, oy, vx, vy)
    return _placed_cost(grid, vx, vy, buf[2 * P:])


@njit(cache=True)
def _footprint_cost_batch(grid, res, ox, oy, poly, poses, out):  # pragma: no cover - compiled
    buf = np.empty(3 * poly.shape[0] + 1)
    for i in range(poses.shape[0]):
        out[i] = _footprint_cost(grid, res, ox, oy, poly, poses[i, 0], poses[i, 1], poses[i, 2],
                                 buf)


# A window of the cost map with the count of lethal cells in every rectangle from its corner
# (a summed-area table): a polygon whose cell bounding box, its vertices' extent widened by
# _TIE cell, holds no lethal cell cannot overlap one, which the score kernel learns in O(1)
# before any exact scan. The widening covers the grid traversal, which can step one cell past
# an edge's end cell only where that end lies on a grid line to rounding, and the scan line's
# interpolated crossings.

@njit(cache=True)
def _lethal_tables(grid, wx0, wy0, w, h, rows, table):  # pragma: no cover - compiled
    """Prefix counts of lethal cells in the window ``[wx0, wx0 + w) x [wy0, wy0 + h)``:
    ``rows (h, w + 1)``, ``rows[j, i]`` in row ``wy0 + j``, columns ``wx0 .. wx0 + i - 1``, and the
    summed-area ``table (h + 1, w + 1)``, ``table[j, i]`` in rows ``wy0 .. wy0 + j - 1`` too."""
    for i in range(w + 1):
        table[0, i] = 0
    for j in range(h):
        rows[j, 0] = 0
        table[j + 1, 0] = 0
        run = 0
        for i in range(w):
            if grid[wy0 + j, wx0 + i] == _LETHAL:
                run += 1
            rows[j, i + 1] = run
            table[j + 1, i + 1] = table[j, i + 1] + run


_TIE = 1e-9  # cell units: coordinates this close to a grid line go to the exact scan


@njit(cache=True, inline="always")
def _near_line(v):
    return abs(v - math.floor(v + 0.5)) < _TIE


@njit(cache=True, inline="always")
def _row_hits(rows, wx0, wy0, W, H, r, lo, hi):  # pragma: no cover - compiled
    """Lethal cells in row ``r`` among the cells meeting ``[lo, hi]`` (cell units): 1 if any, 0
    if none, -1 when the row is beyond the tables."""
    if r < 0 or r >= H:
        return 0  # beyond the map: free
    c0 = max(int(math.floor(lo)), 0)
    c1 = min(int(math.floor(hi)), W - 1)
    if c0 > c1:
        return 0
    b = r - wy0
    a0 = c0 - wx0
    a1 = c1 - wx0 + 1
    if b < 0 or b >= rows.shape[0] or a0 < 0 or a1 >= rows.shape[1]:
        return -1
    return 1 if rows[b, a1] - rows[b, a0] > 0 else 0


@njit(cache=True)
def _hull_indices(poly):  # pragma: no cover - compiled
    """Indices of the convex hull's vertices of ``poly (P, 2)``, counter-clockwise (Andrew's
    monotone chain; collinear points dropped)."""
    P = poly.shape[0]
    order = np.argsort(poly[:, 0] + 1e-12 * poly[:, 1])
    # sort by (x, y) exactly: insertion sort on the nearly sorted order
    for a in range(1, P):
        q = a
        while q > 0 and (poly[order[q - 1], 0] > poly[order[q], 0]
                         or (poly[order[q - 1], 0] == poly[order[q], 0]
                             and poly[order[q - 1], 1] > poly[order[q], 1])):
            order[q - 1], order[q] = order[q], order[q - 1]
            q -= 1
    out = np.empty(2 * P + 1, dtype=np.int64)
    n = 0
    for rep in range(2):
        start = n
        for a in range(P):
            i = order[a] if rep == 0 else order[P - 1 - a]
            while n >= start + 2:
                o = out[n - 2]
                m = out[n - 1]
                cr = ((poly[m, 0] - poly[o, 0]) * (poly[i, 1] - poly[o, 1])
                      - (poly[m, 1] - poly[o, 1]) * (poly[i, 0] - poly[o, 0]))
                if cr > 0:
                    break
                n -= 1
            out[n] = i
            n += 1
        n -= 1  # the last point of each chain starts the other
    return out[:max(n, 1)].copy()


@njit(cache=True)
def _row_extents_may_hit(vx, vy, rows, wx0, wy0, W, H, lo, hi):  # pragma: no cover - compiled
    """False when the placed polygon (cell units) certainly overlaps no lethal cell: in each
    cell row, no lethal cell under the polygon's whole x-extent in that row (the extent of its
    edges clipped to the row: the leftmost and rightmost points of the polygon in a strip lie on
    its boundary), widened by ``_TIE``. A superset of the cells :func:`_placed_cost` visits, so
    a False is exact; True means "scan". ``lo, hi (>= rows spanned,)``: scratch."""
    P = vx.shape[0]
    ymin = 1e300
    ymax = -1e300
    for i in range(P):
        ymin = min(ymin, vy[i])
        ymax = max(ymax, vy[i])
    r0 = int(math.floor(ymin - _TIE))
    n_rows = int(math.floor(ymax + _TIE)) - r0 + 1
    if n_rows > lo.shape[0]:
        return True
    for q in range(n_rows):
        lo[q] = 1e300
        hi[q] = -1e300
    for i in range(P):
        j = i + 1 if i + 1 < P else 0
        ax = vx[i]
        ay = vy[i]
        bx = vx[j]
        by = vy[j]
        ylo = min(ay, by)
        yhi = max(ay, by)
        s = (bx - ax) / (by - ay) if by != ay else 0.0
        for r in range(int(math.floor(ylo - _TIE)), int(math.floor(yhi + _TIE)) + 1):
            if by == ay:
                x0 = ax
                x1 = bx
            else:
                y0 = min(max(float(r), ylo), yhi)
                y1 = min(max(float(r + 1), ylo), yhi)
                x0 = ax + (y0 - ay) * s
                x1 = ax + (y1 - ay) * s
            q = r - r0
            lo[q] = min(lo[q], min(x0, x1))
            hi[q] = max(hi[q], max(x0, x1))
    for q in range(n_rows):
        r = r0 + q
        if r < 0 or r >= H or lo[q] > hi[q]:
            continue
        c0 = max(int(math.floor(lo[q] - _TIE)), 0)
        c1 = min(int(math.floor(hi[q] + _TIE)), W - 1)
        if c0 > c1:
            continue
        b = r - wy0
        a0 = c0 - wx0
        a1 = c1 - wx0 + 1
        if b < 0 or b >= rows.shape[0] or a0 < 0 or a1 >= rows.shape[1]:
            return True
        if rows[b, a1] - rows[b, a0] > 0:
            return True
    return False


@njit(cache=True)
def _placed_hits_lethal(vx, vy, rows, wx0, wy0, W, H, buf):  # pragma: no cover - compiled
    """Does the placed polygon (cell units) overlap a lethal cell, as :func:`_placed_cost` counts
    overlap? 1 yes, 0 no, -1 undecided (a coordinate within ``_TIE`` of a grid line, or beyond
    the tables): the caller then runs :func:`_placed_cost`.

    Row by row instead of cell by cell: the cells of row ``r`` that the closed polygon meets
    are those under the x-extent of its boundary inside the strip ``r <= y <= r + 1`` (each edge
    clipped to the strip) and under its spans on the strip's two lines ``y = r``, ``y = r + 1``
    (every point of the polygon in the strip reaches one of these going vertically), and a row
    prefix count answers each such interval at once. Away from grid lines these are exactly the
    cells the exact scan visits: an edge crosses the interior of each cell under its clipped
    extent (the grid traversal visits it), and a span point on a line is an interior point of
    the polygon, so the cell above or below it either holds boundary or lies wholly inside
    (its centre is inside). ``buf (2 P,)``: scratch."""
    P = vx.shape[0]
    inv = buf[:P]
    xs = buf[P:]
    ymin = 1e300
    ymax = -1e300
    for i in range(P):
        j = i + 1 if i + 1 < P else 0
        ax = vx[i]
        ay = vy[i]
        bx = vx[j]
        by = vy[j]
        if _near_line(ax) or _near_line(ay):
            return -1
        ymin = min(ymin, ay)
        ymax = max(ymax, ay)
        if ay == by:  # horizontal: one row
            inv[i] = 0.0
            h = _row_hits(rows, wx0, wy0, W, H, int(math.floor(ay)), min(ax, bx), max(ax, bx))
            if h != 0:
                return h
            continue
        s = (bx - ax) / (by - ay)
        inv[i] = s
        if ay < by:
            ylo, xlo, yhi, xhi = ay, ax, by, bx
        else:
            ylo, xlo, yhi, xhi = by, bx, ay, ax
        r = int(math.floor(ylo))
        r_end = int(math.floor(yhi))
        xb = xlo
        while r <= r_end:
            if r < r_end:
                xt = ax + (r + 1 - ay) * s
                if _near_line(xt):
                    return -1
            else:
                xt = xhi
            h = _row_hits(rows, wx0, wy0, W, H, r, min(xb, xt), max(xb, xt))
            if h != 0:
                return h
            xb = xt
            r += 1
    # spans on the grid lines between the lowest and the highest vertex
    for L in range(int(math.floor(ymin)) + 1, int(math.floor(ymax)) + 1):
        m = 0
        for i in range(P):
            j = i + 1 if i + 1 < P else 0
            ay = vy[i]
            by = vy[j]
            if (ay <= L) != (by <= L):
                xc = vx[i] + (L - ay) * inv[i]
                q = m
                while q > 0 and xs[q - 1] > xc:  # insertion sort
                    xs[q] = xs[q - 1]
                    q -= 1
                xs[q] = xc
                m += 1
        for p in range(0, m - 1, 2):
            h = _row_hits(rows, wx0, wy0, W, H, L - 1, xs[p], xs[p + 1])
            if h != 0:
                return h
            h = _row_hits(rows, wx0, wy0, W, H, L, xs[p], xs[p + 1])
            if h != 0:
                return h
    return 0


@njit(cache=True, inline="always")
def _box_may_hit(table, wx0, wy0, W, H, vx, vy):  # pragma: no cover - compiled
    """False when the placed polygon (cell units) certainly overlaps no lethal cell."""
    xlo = 1e300
    xhi = -1e300
    ylo = 1e300
    yhi = -1e300
    for i in range(vx.shape[0]):
        xlo = min(xlo, vx[i])
        xhi = max(xhi, vx[i])
        ylo = min(ylo, vy[i])
        yhi = max(yhi, vy[i])
    i0 = max(int(math.floor(xlo - _TIE)), 0)
    i1 = min(int(math.floor(xhi + _TIE)), W - 1)
    j0 = max(int(math.floor(ylo - _TIE)), 0)
    j1 = min(int(math.floor(yhi + _TIE)), H - 1)
    if i0 > i1 or j0 > j1:
        return False  # wholly outside the map: every cell reads free
    w = table.shape[1] - 1
    h = table.shape[0] - 1
    a0 = i0 - wx0
    a1 = i1 - wx0 + 1
    b0 = j0 - wy0
    b1 = j1 - wy0 + 1
    if a0 < 0 or b0 < 0 or a1 > w or b1 > h:
        return True  # beyond the table: scan
    return table[b1, a1] - table[b0, a1] - table[b1, a0] + table[b0, a0] > 0


def footprint_cell_cost(costmap: NDArray[np.uint8], resolution_m: float, origin_xy_m: ArrayLike,
                        footprint_xy_m: ArrayLike, poses: ArrayLike) -> NDArray[np.int64]:
    """Largest cost ``(N,)`` of the cells a polygon footprint overlaps at each pose ``(N, 3)``.

    A cell counts when an edge of the placed polygon passes through it or its centre lies
    inside; unknown cells (255) and cells outside the map count as 0; the scan stops at the
    first lethal (254) cell. Numba kernel; reference :func:`footprint_cell_cost_reference`.

    >>> g = np.zeros((10, 10), np.uint8); g[5, 7] = 254; g[5, 2] = 100
    >>> sq = [[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]]
    >>> footprint_cell_cost(g, 0.1, (0, 0), sq, [[0.3, 0.55, 0.0], [0.65, 0.55, 0.0]]).tolist()
    [100, 254]
    """
    g = np.ascontiguousarray(costmap, dtype=np.uint8)
    poly = np.ascontiguousarray(footprint_xy_m, dtype=np.float64).reshape(-1, 2)
    p = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
    o = np.asarray(origin_xy_m, dtype=np.float64).reshape(2)
    out = np.zeros(p.shape[0], dtype=np.int64)
    _footprint_cost_batch(g, float(resolution_m), o[0], o[1], poly, p, out)
    return out


def _segment_hits_box(a, b, lo, hi) -> bool:
    """Liang-Barsky: does the segment a-b meet the closed box [lo, hi]?"""
    t0, t1 = 0.0, 1.0
    d = b - a
    for ax in range(2):
        if d[ax] == 0:
            if a[ax] < lo[ax] or a[ax] > hi[ax]:
                return False
            continue
        ta = (lo[ax] - a[ax]) / d[ax]
        tb = (hi[ax] - a[ax]) / d[ax]
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _inside(pts: NDArray[np.float64], poly: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Even-odd point-in-polygon for points ``(N, 2)``."""
    inside = np.zeros(len(pts), dtype=bool)
    q = np.roll(poly, -1, axis=0)
    for (ax, ay), (bx, by) in zip(poly, q, strict=True):
        cross = (ay <= pts[:, 1]) != (by <= pts[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = ax + (pts[:, 1] - ay) * (bx - ax) / (by - ay)
        inside ^= cross & (pts[:, 0] < xc)
    return inside


def footprint_cell_cost_reference(costmap, resolution_m, origin_xy_m, footprint_xy_m, poses):
    """Brute force :func:`footprint_cell_cost`: every cell of the map, overlap tested by
    centre-inside-polygon or an edge meeting the cell square.

    >>> g = np.zeros((10, 10), np.uint8); g[5, 7] = 254
    >>> sq = [[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]]
    >>> footprint_cell_cost_reference(g, 0.1, (0, 0), sq, [[0.65, 0.55, 0.0]]).tolist()
    [254]
    """
    g = np.asarray(costmap)
    poly0 = np.asarray(footprint_xy_m, dtype=float).reshape(-1, 2)
    o = np.asarray(origin_xy_m, dtype=float)
    H, W = g.shape
    iy, ix = np.mgrid[0:H, 0:W]
    centres = np.column_stack([ix.ravel() + 0.5, iy.ravel() + 0.5])
    vals = np.where(g.ravel() == _NO_INFO, 0, g.ravel()).astype(np.int64)
    out = []
    for x, y, th in np.asarray(poses, dtype=float).reshape(-1, 3):
        c, s = np.cos(th), np.sin(th)
        poly = (np.column_stack([x + c * poly0[:, 0] - s * poly0[:, 1],
                                 y + s * poly0[:, 0] + c * poly0[:, 1]]) - o) / resolution_m
        near = np.flatnonzero((centres[:, 0] > poly[:, 0].min() - 1) & (centres[:, 0] < poly[:, 0].max() + 1)
                              & (centres[:, 1] > poly[:, 1].min() - 1) & (centres[:, 1] < poly[:, 1].max() + 1))
        hit = np.zeros(len(centres), dtype=bool)  # cells beyond the bounding box cannot overlap
        hit[near] = _inside(centres[near], poly)
        q = np.roll(poly, -1, axis=0)
        for n in near[~hit[near]]:
            lo = centres[n] - 0.5
            if any(_segment_hits_box(a, b, lo, lo + 1.0) for a, b in zip(poly, q, strict=True)):
                hit[n] = True
        out.append(int(vals[hit].max()) if hit.any() else 0)
    return np.array(out, dtype=np.int64)


@njit(cache=True)
def _poly_sdist(poly, px, py):  # pragma: no cover - compiled
    """Signed distance (m) of the point to the polygon boundary, negative inside."""
    P = poly.shape[0]
    best = 1e300
    inside = False
    for i in range(P):
        j = i + 1 if i + 1 < P else 0
        ax = poly[i, 0]
        ay = poly[i, 1]
        ex = poly[j, 0] - ax
        ey = poly[j, 1] - ay
        L2 = ex * ex + ey * ey
        t = ((px - ax) * ex + (py - ay) * ey) / L2 if L2 > 0 else 0.0
        t = min(max(t, 0.0), 1.0)
        dx = px - ax - t * ex
        dy = py - ay - t * ey
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
        if (ay <= py) != (poly[j, 1] <= py):
            if px < ax + (py - ay) * ex / ey:
                inside = not inside
    d = math.sqrt(best)
    return -d if inside else d


@njit(cache=True)
def _poly_sdist_batch(poly, pts, out):  # pragma: no cover - compiled
    for i in range(pts.shape[0]):
        out[i] = _poly_sdist(poly, pts[i, 0], pts[i, 1])


def polygon_signed_distance(footprint_xy_m: ArrayLike, points_xy_m: ArrayLike) -> NDArray[np.float64]:
    """Signed distance ``(N,)`` (m) from points ``(N, 2)`` to a polygon ``(P, 2)``; < 0 inside.

    >>> sq = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
    >>> polygon_signed_distance(sq, [[0.0, 0.0], [3.0, 0.0], [2.0, 2.0]]).round(4).tolist()
    [-1.0, 2.0, 1.4142]
    """
    poly = np.ascontiguousarray(footprint_xy_m, dtype=np.float64).reshape(-1, 2)
    p = np.ascontiguousarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
    out = np.empty(p.shape[0])
    _poly_sdist_batch(poly, p, out)
    return out


def polygon_signed_distance_reference(footprint_xy_m, points_xy_m):
    """Numpy :func:`polygon_signed_distance` (all point-edge pairs at once).

    >>> polygon_signed_distance_reference([[1, 1], [-1, 1], [-1, -1], [1, -1]], [[0.0, 0.5]])
    array([-0.5])
    """
    poly = np.asarray(footprint_xy_m, dtype=float).reshape(-1, 2)
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    a = poly[None, :, :]
    e = np.roll(poly, -1, axis=0)[None] - a
    L2 = np.sum(e * e, axis=2)
    t = np.clip(np.sum((p[:, None] - a) * e, axis=2) / np.where(L2 > 0, L2, 1.0), 0, 1)
    d = np.min(np.hypot(*np.moveaxis(p[:, None] - a - t[..., None] * e, 2, 0)), axis=1)
    return np.where(_inside(p, poly), -d, d)


# ------------------------------------------------------------------------------------ path


@njit(cache=True, parallel=True)
def _furthest_kernel(traj, px, py, out):  # pragma: no cover - compiled
    K = traj.shape[0]
    T = traj.shape[1]
    N = px.shape[0]
    for k in prange(K):
        x = traj[k, T - 1, 0]
        y = traj[k, T - 1, 1]
        best = 1e300
        bi = 0
        for i in range(N):
            d = (px[i] - x) ** 2 + (py[i] - y) ** 2
            if d < best:
                best = d
                bi = i
        out[k] = bi


def furthest_path_index(traj: NDArray[np.float64], path_xy_m: NDArray[np.float64]) -> int:
    """Nav2's "furthest reached path point": the largest, over the batch, index of the path
    point ``(N, 2)`` nearest to a trajectory's end pose (``traj (K, T, 3)``).

    >>> tr = np.zeros((2, 1, 3)); tr[1, 0, 0] = 0.9
    >>> furthest_path_index(tr, np.column_stack([np.linspace(0, 1, 11), np.zeros(11)]))
    9
    """
    p = np.ascontiguousarray(path_xy_m, dtype=np.float64)
    if p.shape[0] == 0:
        return 0
    out = np.empty(traj.shape[0], dtype=np.int64)
    _furthest_kernel(traj, np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]), out)
    return int(out.max())


def furthest_path_index_reference(traj, path_xy_m) -> int:
    """Numpy :func:`furthest_path_index`.

    >>> tr = np.zeros((1, 1, 3)); tr[0, 0, 0] = 0.3
    >>> furthest_path_index_reference(tr, np.column_stack([np.linspace(0, 1, 11), np.zeros(11)]))
    3
    """
    end = traj[:, -1, :2]
    d = np.sum((end[:, None, :] - np.asarray(path_xy_m)[None]) ** 2, axis=2)
    return int(np.argmin(d, axis=1).max())


# ----------------------------------------------------------------------------------- critics


_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _adiff(a, b):
    """``ftnav.geometry.angle_diff`` inside numba (the same arithmetic; the modulo is skipped
    where it is the identity)."""
    x = a - b + math.pi
    if 0.0 <= x < _TWO_PI:
        return x - math.pi
    return x % _TWO_PI - math.pi


@njit(cache=True)
def _lethal_window(traj, cost_step, reach, res, ox, oy, H, W):  # pragma: no cover - compiled
    """Cells ``(wx0, wy0, w, h)`` of the map within ``reach`` (m) of every scored pose, plus
    two cells."""
    xlo = 1e300
    xhi = -1e300
    ylo = 1e300
    yhi = -1e300
    for k in range(traj.shape[0]):
        for t in range(0, traj.shape[1], cost_step):
            x = traj[k, t, 0]
            y = traj[k, t, 1]
            xlo = min(xlo, x)
            xhi = max(xhi, x)
            ylo = min(ylo, y)
            yhi = max(yhi, y)
    if not (xlo <= xhi and ylo <= yhi):  # no pose, or NaN poses: the whole map
        return 0, 0, W, H
    i0 = min(max(int(math.floor((xlo - reach - ox) / res)) - 2, 0), W)
    i1 = min(max(int(math.floor((xhi + reach - ox) / res)) + 3, 0), W)
    j0 = min(max(int(math.floor((ylo - reach - oy) / res)) - 2, 0), H)
    j1 = min(max(int(math.floor((yhi + reach - oy) / res)) + 3, 0), H)
    return i0, j0, i1 - i0, j1 - j0


_SCORE_BLOCK = 32  # samples per parallel task (each task owns its scratch)


@njit(cache=True, parallel=True)
def _score_kernel(traj, ctrl, dt, grid, res, ox, oy, poly, radius, consider_fp, poss_cost,
                  fpar, ipar, goal, path, path_s, path_valid, path_idx, obs, costs, parts,
                  collide):  # pragma: no cover - compiled
    """See :func:`score`; ``fpar``/``ipar`` are the packed float/int parameters."""
    K = traj.shape[0]
    T = traj.shape[1]
    (w_con, v_lo, v_hi, half_b, v_wheel,
     w_cost, crit_cost, col_cost,
     w_goal, w_gang, w_palign, w_pfollow, w_pangle, w_fwd,
     w_obs, obs_margin, obs_col, circ_r) = (fpar[0], fpar[1], fpar[2], fpar[3], fpar[4],
                                             fpar[5], fpar[6], fpar[7], fpar[8], fpar[9],
                                             fpar[10], fpar[11], fpar[12], fpar[13], fpar[14],
                                             fpar[15], fpar[16], fpar[17])
    cost_step = ipar[0]
    near_goal = ipar[1] != 0
    align_step = ipar[2]
    n_path = path.shape[0]
    follow_idx = path_idx[0]
    angle_idx = path_idx[1]
    align_end = path_idx[2]
    gx = goal[0]
    gy = goal[1]
    gyaw = goal[2]
    M = obs.shape[1]
    Tp = obs.shape[0]
    P = poly.shape[0]
    H = grid.shape[0]
    W = grid.shape[1]
    use_fp = w_cost > 0.0 and consider_fp and P > 0
    if use_fp:
        reach = 0.0
        for i in range(P):
            reach = max(reach, math.sqrt(poly[i, 0] ** 2 + poly[i, 1] ** 2))
        wx0, wy0, ww, wh = _lethal_window(traj, cost_step, reach, res, ox, oy, H, W)
        rows = np.empty((wh, ww + 1), dtype=np.int32)
        table = np.empty((wh + 1, ww + 1), dtype=np.int32)
        _lethal_tables(grid, wx0, wy0, ww, wh, rows, table)
        hull = np.ascontiguousarray(poly[_hull_indices(poly)])
    else:
        hull = np.zeros((0, 2))
        wx0, wy0 = 0, 0
        rows = np.zeros((1, 1), dtype=np.int32)
        table = np.zeros((1, 1), dtype=np.int32)
    n_rows_max = 1
    for i in range(P):  # rows a placed footprint can span
        n_rows_max = max(n_rows_max, int(2.0 * math.sqrt(poly[i, 0] ** 2 + poly[i, 1] ** 2) / res) + 4)
    n_blocks = (K + _SCORE_BLOCK - 1) // _SCORE_BLOCK
    for blk in prange(n_blocks):
        vx = np.empty(P)
        vy = np.empty(P)
        hx = np.empty(hull.shape[0])
        hy = np.empty(hull.shape[0])
        buf = np.empty(2 * P + 1)
        lo = np.empty(n_rows_max)
        hi = np.empty(n_rows_max)
        seg = np.empty(T)
        for k in range(blk * _SCORE_BLOCK, min((blk + 1) * _SCORE_BLOCK, K)):
            # constraint: speed bounds and the wheel-speed limit |v| + |w| b/2 <= v_wheel;
            # prefer forward: backward speed
            c = 0.0
            cf = 0.0
            for t in range(T):
                v = ctrl[k, t, 0]
                c += max(v - v_hi, 0.0) + max(v_lo - v, 0.0)
                c += max(abs(v) + abs(ctrl[k, t, 1]) * half_b - v_wheel, 0.0)
                cf += max(-v, 0.0)
            parts[k, 0] = w_con * c * dt
            parts[k, 7] = w_fwd * cf * dt if w_fwd > 0.0 else 0.0
            # cost critic (Nav2 CostCritic)
            hit = False
            c = 0.0
            n_pts = 0
            have_ref = False
            th_ref = 0.0
            c_ref = 1.0
            s_ref = 0.0
            if w_cost > 0.0:
                for t in range(0, T, cost_step):
                    n_pts += 1
                    x = traj[k, t, 0]
                    y = traj[k, t, 1]
                    ix = int(math.floor((x - ox) / res))
                    iy = int(math.floor((y - oy) / res))
                    pc = _cell_cost(grid, ix, iy)
                    if pc == _NO_INFO:
                        pc = 0
                    if pc < 1 and poss_cost > 0:
                        continue  # free, and no footprint can reach an obstacle from here
                    if consider_fp:
                        if pc == _LETHAL:
                            hit = True
                        elif pc >= poss_cost and P > 0:
                            # the heading's cosine and sine: the last footprint pose's rotated
                            # by the heading change (a few 1e-16 from math.cos / sin)
                            th = traj[k, t, 2]
                            d = th - th_ref
                            if have_ref and abs(d) <= _SMALL_TURN_RAD:
                                sd, cd = _sincos_series(d)
                                c_ref, s_ref = c_ref * cd - s_ref * sd, s_ref * cd + c_ref * sd
                            else:
                                c_ref = math.cos(th)
                                s_ref = math.sin(th)
                            th_ref = th
                            have_ref = True
                            # the convex hull first (its bounding box is the polygon's); the
                            # filters are widened by _TIE cell, far beyond those 1e-16
                            _place_cs(hull, x, y, c_ref, s_ref, res, ox, oy, hx, hy)
                            if (_box_may_hit(table, wx0, wy0, W, H, hx, hy)
                                    and _row_extents_may_hit(hx, hy, rows, wx0, wy0, W, H, lo, hi)):
                                _place_cs(poly, x, y, c_ref, s_ref, res, ox, oy, vx, vy)
                                h = _placed_hits_lethal(vx, vy, rows, wx0, wy0, W, H, buf)
                                if h < 0:  # near a grid line: the exact scan, placed as always
                                    _place(poly, x, y, th, res, ox, oy, vx, vy)
                                    h = 1 if _placed_cost(grid, vx, vy, buf) == _LETHAL else 0
                                hit = h > 0
                    else:
                        if pc >= _INSCRIBED:
                            hit = True
                    if hit:
                        break
                    if pc >= _INSCRIBED:
                        c += crit_cost
                    elif not near_goal:
                        c += pc
                if hit:
                    parts[k, 1] = col_cost
                else:
                    parts[k, 1] = w_cost * c / max(n_pts, 1)
            else:
                parts[k, 1] = 0.0
            # goal and goal angle: mean over the horizon
            if w_goal > 0.0:
                c = 0.0
                for t in range(T):
                    c += math.sqrt((traj[k, t, 0] - gx) ** 2 + (traj[k, t, 1] - gy) ** 2)
                parts[k, 2] = w_goal * c / T
            else:
                parts[k, 2] = 0.0
            if w_gang > 0.0:
                c = 0.0
                for t in range(T):
                    c += abs(_adiff(traj[k, t, 2], gyaw))
                parts[k, 3] = w_gang * c / T
            else:
                parts[k, 3] = 0.0
            # path align: trajectory point at arc length s against the path point at arc length s
            parts[k, 4] = 0.0
            if w_palign > 0.0 and n_path > 0:
                s_traj = 0.0
                j = 0
                acc = 0.0
                n_ok = 0
                n_al = 0
                for t in range(align_step, T, align_step):  # segment lengths (a vector loop)
                    seg[n_al] = math.sqrt((traj[k, t, 0] - traj[k, t - align_step, 0]) ** 2
                                          + (traj[k, t, 1] - traj[k, t - align_step, 1]) ** 2)
                    n_al += 1
                n_al = 0
                for t in range(align_step, T, align_step):
                    x = traj[k, t, 0]
                    y = traj[k, t, 1]
                    s_traj += seg[n_al]
                    n_al += 1
                    while j < align_end and path_s[j] < s_traj:
                        j += 1
                    if path_valid[j]:
                        acc += math.sqrt((path[j, 0] - x) ** 2 + (path[j, 1] - y) ** 2)
                        n_ok += 1
                if n_ok > 0:
                    parts[k, 4] = w_palign * acc / n_ok
            # path follow: end of the trajectory to a path point ahead of the furthest reached
            parts[k, 5] = 0.0
            if w_pfollow > 0.0 and n_path > 0:
                parts[k, 5] = w_pfollow * math.sqrt((traj[k, T - 1, 0] - path[follow_idx, 0]) ** 2
                                                    + (traj[k, T - 1, 1] - path[follow_idx, 1]) ** 2)
            # path angle: heading of every pose against the bearing to a path point ahead
            parts[k, 6] = 0.0
            if w_pangle > 0.0 and n_path > 0:
                c = 0.0
                for t in range(T):
                    b = math.atan2(path[angle_idx, 1] - traj[k, t, 1],
                                   path[angle_idx, 0] - traj[k, t, 0])
                    c += abs(_adiff(b, traj[k, t, 2]))
                parts[k, 6] = w_pangle * c / T
            # predicted obstacles: overlap is a collision (earlier is worse), a margin is penalised
            parts[k, 8] = 0.0
            if M > 0 and Tp > 0 and (w_obs > 0.0 or obs_col > 0.0):
                c = 0.0
                n_pts = 0
                for t in range(0, T, cost_step):
                    n_pts += 1
                    r = t if t < Tp else Tp - 1
                    x = traj[k, t, 0]
                    y = traj[k, t, 1]
                    ct = 0.0
                    st = 0.0
                    placed = False  # the heading's cosine and sine, once an obstacle is near
                    worst = 1e300
                    for m in range(M):
                        rad = obs[r, m, 2]
                        if not (rad >= 0.0):  # NaN rows are padding
                            continue
                        dx = obs[r, m, 0] - x
                        dy = obs[r, m, 1] - y
                        d2 = dx * dx + dy * dy
                        far = rad + circ_r + obs_margin
                        if d2 > far * far * (1.0 + 1e-9):
                            continue  # clearly beyond the test below, without the square root
                        dc = math.sqrt(d2)
                        if dc - rad - circ_r >= obs_margin:
                            continue
                        if P == 0:
                            cl = dc - radius - rad
                        else:
                            if not placed:
                                ct = math.cos(traj[k, t, 2])
                                st = math.sin(traj[k, t, 2])
                                placed = True
                            cl = _poly_sdist(poly, ct * dx + st * dy, -st * dx + ct * dy) - rad
                        worst = min(worst, cl)
                    if worst <= 0.0:
                        c = obs_col * (T - t) / T
                        n_pts = -1
                        break
                    if worst < obs_margin:
                        c += w_obs * (1.0 - worst / obs_margin)
                parts[k, 8] = c if n_pts < 0 else c / max(n_pts, 1)
            collide[k] = hit
            tot = 0.0
            for q in range(parts.shape[1]):
                tot += parts[k, q]
            costs[k] = tot


def score(traj, ctrl, dt_s, costmap, resolution_m, origin_xy_m, footprint, params, goal,
          path, path_s, path_valid, path_idx, obstacles):
    """Score every trajectory with all critics. See :func:`ftnav.control.mppi.MPPIController`.

    Parameters
    ----------
    traj : (K, T, 3), ctrl : (K, T, 2)
    dt_s : float
    costmap : (H, W) uint8
    resolution_m : float
    origin_xy_m : (2,)
    footprint : tuple ``(poly (P, 2), radius_m, consider_footprint, possible_collision_cost)``
    params : tuple ``(fpar (18,), ipar (3,))`` packed weights (see ``MPPIController._params``)
    goal : (3,) ``[x, y, yaw]``
    path : (N, 2), path_s : (N,) arc length from the first point, path_valid : (N,) bool
    path_idx : (3,) int ``[follow_index, angle_index, align_last_index]``
    obstacles : (Tp, M, 3) predicted ``[x, y, radius]`` (``Tp`` or ``M`` may be 0)

    Returns
    -------
    costs : (K,), parts : (K, N_CRITICS), collide : (K,) bool (static cost-map collision)
    """
    K = traj.shape[0]
    costs = np.empty(K)
    parts = np.empty((K, N_CRITICS))
    collide = np.empty(K, dtype=np.bool_)
    poly, radius, consider, poss = footprint
    fpar, ipar = params
    o = np.asarray(origin_xy_m, dtype=np.float64)
    _score_kernel(traj, ctrl, float(dt_s), costmap, float(resolution_m), o[0], o[1], poly,
                  float(radius), bool(consider), int(poss), fpar, ipar, goal, path, path_s,
                  path_valid, path_idx, obstacles, costs, parts, collide)
    return costs, parts, collide


def score_reference(traj, ctrl, dt_s, costmap, resolution_m, origin_xy_m, footprint, params,
                    goal, path, path_s, path_valid, path_idx, obstacles):
    """Plain numpy / python :func:`score` (the same critics, written per critic).

    >>> K, T = 1, 4
    >>> traj = np.zeros((K, T, 3)); traj[0, :, 0] = [0.1, 0.2, 0.3, 0.4]
    >>> ctrl = np.full((K, T, 2), [1.0, 0.0])
    >>> fpar = np.zeros(18); fpar[8] = 1.0; fpar[2] = 1.0; fpar[4] = 1e9
    >>> c, parts, col = score_reference(traj, ctrl, 0.1, np.zeros((4, 4), np.uint8), 0.5, (0, 0),
    ...     (np.zeros((0, 2)), 0.1, False, 253), (fpar, np.array([2, 0, 4])), np.array([1.0, 0, 0]),
    ...     np.zeros((0, 2)), np.zeros(0), np.zeros(0, bool), np.zeros(3, np.int64), np.zeros((0, 0, 3)))
    >>> round(float(c[0]), 3)
    0.75
    """
    fpar, ipar = params
    (w_con, v_lo, v_hi, half_b, v_wheel, w_cost, crit_cost, col_cost, w_goal, w_gang, w_palign,
     w_pfollow, w_pangle, w_fwd, w_obs, obs_margin, obs_col, circ_r) = [float(v) for v in fpar]
    cost_step, near_goal, align_step = int(ipar[0]), bool(ipar[1]), int(ipar[2])
    poly, radius, consider, poss = footprint
    K, T = traj.shape[:2]
    g = np.asarray(costmap)
    o = np.asarray(origin_xy_m, dtype=float)
    parts = np.zeros((K, N_CRITICS))
    collide = np.zeros(K, dtype=bool)
    v, w = ctrl[..., 0], ctrl[..., 1]
    exc = np.maximum(v - v_hi, 0) + np.maximum(v_lo - v, 0) + np.maximum(
        np.abs(v) + np.abs(w) * half_b - v_wheel, 0)
    parts[:, 0] = w_con * exc.sum(axis=1) * dt_s

    def cell(x, y):
        ix, iy = int(np.floor((x - o[0]) / resolution_m)), int(np.floor((y - o[1]) / resolution_m))
        if 0 <= ix < g.shape[1] and 0 <= iy < g.shape[0]:
            val = int(g[iy, ix])
            return 0 if val == _NO_INFO else val
        return 0

    ts = list(range(0, T, cost_step))
    for k in range(K):
        if w_cost > 0:
            acc = 0.0
            for t in ts:
                x, y, th = traj[k, t]
                pc = cell(x, y)
                if pc < 1 and poss > 0:
                    continue
                if consider:
                    sc = pc
                    if pc >= poss:
                        sc = int(footprint_cell_cost_reference(g, resolution_m, o, poly, [[x, y, th]])[0])
                    hit = sc == _LETHAL or pc == _LETHAL
                else:
                    hit = pc >= _INSCRIBED
                if hit:
                    collide[k] = True
                    break
                acc += crit_cost if pc >= _INSCRIBED else (0.0 if near_goal else pc)
            parts[k, 1] = col_cost if collide[k] else w_cost * acc / len(ts)
        if len(path) and w_palign > 0:
            pts = traj[k, align_step::align_step, :2]
            prev = np.vstack([traj[k, :1, :2], pts[:-1]])
            s = np.cumsum(np.hypot(*(pts - prev).T))
            j, acc, n_ok = 0, 0.0, 0
            for (x, y), si in zip(pts, s, strict=True):
                while j < path_idx[2] and path_s[j] < si:
                    j += 1
                if path_valid[j]:
                    acc += np.hypot(path[j, 0] - x, path[j, 1] - y)
                    n_ok += 1
            parts[k, 4] = w_palign * acc / n_ok if n_ok else 0.0
        if obstacles.shape[0] and obstacles.shape[1] and (w_obs > 0 or obs_col > 0):
            acc, n, col = 0.0, 0, False
            for t in ts:
                n += 1
                ob = obstacles[min(t, obstacles.shape[0] - 1)]
                ob = ob[ob[:, 2] >= 0]
                if len(ob) == 0:
                    continue
                x, y, th = traj[k, t]
                d = ob[:, :2] - [x, y]
                if len(poly) == 0:
                    cl = np.hypot(d[:, 0], d[:, 1]) - radius - ob[:, 2]
                else:
                    c, s_ = np.cos(th), np.sin(th)
                    loc = np.column_stack([c * d[:, 0] + s_ * d[:, 1], -s_ * d[:, 0] + c * d[:, 1]])
                    cl = polygon_signed_distance_reference(poly, loc) - ob[:, 2]
                far = np.hypot(d[:, 0], d[:, 1]) - ob[:, 2] - circ_r >= obs_margin
                cl = np.where(far, np.inf, cl)
                worst = float(cl.min())
                if worst <= 0:
                    acc, col = obs_col * (T - t) / T, True
                    break
                if worst < obs_margin:
                    acc += w_obs * (1 - worst / obs_margin)
            parts[k, 8] = acc if col else acc / max(n, 1)
    xy = traj[..., :2]
    if w_goal > 0:
        parts[:, 2] = w_goal * np.hypot(xy[..., 0] - goal[0], xy[..., 1] - goal[1]).mean(axis=1)
    if w_gang > 0:
        parts[:, 3] = w_gang * np.abs(angle_diff(traj[..., 2], goal[2])).mean(axis=1)
    if len(path) and w_pfollow > 0:
        p = path[path_idx[0]]
        parts[:, 5] = w_pfollow * np.hypot(*(traj[:, -1, :2] - p).T)
    if len(path) and w_pangle > 0:
        p = path[path_idx[1]]
        b = np.arctan2(p[1] - xy[..., 1], p[0] - xy[..., 0])
        parts[:, 6] = w_pangle * np.abs(angle_diff(b, traj[..., 2])).mean(axis=1)
    if w_fwd > 0:
        parts[:, 7] = w_fwd * np.maximum(-v, 0).sum(axis=1) * dt_s
    return parts.sum(axis=1), parts, collide


# ------------------------------------------------------------------------------------ update


@njit(cache=True)
def _weighted_mean_kernel(ctrl, u, costs, g_v, g_w, temperature, total, wts, new):  # pragma: no cover - compiled
    K = ctrl.shape[0]
    T = ctrl.shape[1]
    lo = np.inf
    for k in range(K):
        a = 0.0
        b = 0.0
        for t in range(T):
            a += (ctrl[k, t, 0] - u[t, 0]) * u[t, 0]
            b += (ctrl[k, t, 1] - u[t, 1]) * u[t, 1]
        total[k] = costs[k] + g_v * a + g_w * b
        lo = min(lo, total[k])
    z = 0.0
    for k in range(K):
        wts[k] = math.exp(-(total[k] - lo) / temperature)
        z += wts[k]
    for t in range(T):
        new[t, 0] = 0.0
        new[t, 1] = 0.0
    for k in range(K):
        wk = wts[k] / z
        wts[k] = wk
        for t in range(T):
            new[t, 0] += wk * ctrl[k, t, 0]
            new[t, 1] += wk * ctrl[k, t, 1]


def weighted_mean_control(ctrl: NDArray[np.float64], u: NDArray[np.float64], costs: NDArray[np.float64],
                          control_cost: tuple[float, float], temperature: float
                          ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """MPPI's update: the softmax-weighted mean of the sampled controls.

    Nav2's control cost ``gamma / std^2 sum_t u_t (ctrl_t - u_t)`` per channel is added to the
    critics' ``costs``; the weights are ``softmax(-(S - min S) / temperature)``. One pass over
    the samples in numba; reference :func:`weighted_mean_control_reference` (equal to ~1e-15:
    the sums run in another order).

    Parameters
    ----------
    ctrl : (K, T, 2)
        Sampled (constrained) controls ``[v_mps, w_radps]``.
    u : (T, 2)
        The mean sequence they were sampled around.
    costs : (K,)
        The critics' total per sample.
    control_cost : (gamma / vx_std^2, gamma / wz_std^2)
    temperature : float

    Returns
    -------
    new : (T, 2)
        The weighted mean sequence.
    weights : (K,)
        The softmax weights (sum 1).

    >>> ctrl = np.zeros((2, 3, 2)); ctrl[1] = 1.0
    >>> new, w = weighted_mean_control(ctrl, np.zeros((3, 2)), np.array([0.0, 0.3]), (0.0, 0.0), 0.3)
    >>> new[:, 0].round(4).tolist(), w.round(4).tolist()
    ([0.2689, 0.2689, 0.2689], [0.7311, 0.2689])
    """
    K, T = ctrl.shape[0], ctrl.shape[1]
    total = np.empty(K)
    wts = np.empty(K)
    new = np.empty((T, 2))
    _weighted_mean_kernel(np.ascontiguousarray(ctrl, dtype=np.float64), np.ascontiguousarray(u, dtype=np.float64),
                          np.ascontiguousarray(costs, dtype=np.float64), float(control_cost[0]),
                          float(control_cost[1]), float(temperature), total, wts, new)
    return new, wts


def weighted_mean_control_reference(ctrl, u, costs, control_cost, temperature):
    """Numpy :func:`weighted_mean_control` (the update as ``MPPIController`` wrote it before).

    >>> ctrl = np.zeros((2, 3, 2)); ctrl[1] = 1.0
    >>> new, w = weighted_mean_control_reference(ctrl, np.zeros((3, 2)), np.array([0.0, 0.3]), (0, 0), 0.3)
    >>> w.round(4).tolist()
    [0.7311, 0.2689]
    """
    noise = ctrl - u[None]
    costs = costs + control_cost[0] * np.einsum("kt,t->k", noise[..., 0], u[:, 0])
    costs += control_cost[1] * np.einsum("kt,t->k", noise[..., 1], u[:, 1])
    wts = np.exp(-(costs - costs.min()) / temperature)
    wts /= wts.sum()
    return np.einsum("k,ktc->tc", wts, ctrl), wts
