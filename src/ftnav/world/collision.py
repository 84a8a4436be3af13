"""Exact distances between a posed footprint polygon and the world's obstacles.

The footprint ``P`` is a simple polygon ``(K, 2)`` in the world frame (vertices in order, either
orientation). Obstacles are circles ``[cx, cy, r]``, walls (segments ``[x1, y1, x2, y2]``, no
interior), solid simple polygons ``(V, 2)`` and occupied raster cells (closed squares; Nav2's grid
convention: origin at the lower-left corner of cell ``(0, 0)``, ``grid[iy, ix]``).

**Signed distance** ``sd(P, B)``:

* ``> 0``: ``P`` and ``B`` are disjoint, and ``sd`` is exactly the Euclidean distance between
  them (the smallest distance between a point of ``P`` and a point of ``B``);
* ``0``: they touch (boundaries meet, interiors do not);
* ``< 0``: their interiors overlap (for a wall: the segment enters ``P``'s interior). For a
  circle it is ``sd_P(c) - r`` (the centre's signed distance to ``P`` minus the radius); for a
  wall, polygon or cell it is minus the deepest penetration among the witness points (vertices,
  segment end points and the midpoints of each edge's pieces between boundary crossings) into
  the other shape, or, for two polygons that are the same set, the common depth of an interior
  point: a lower bound on the penetration depth, never 0 when interiors overlap.

The **unsigned distance** is ``max(sd, 0)``. The collision test is ``sd < 0``, as for a
circular robot (``distance(centre) - radius < 0``).

Every kernel is ``numba.njit(cache=True)``; ``*_reference`` functions are plain Python/numpy
implementations of the same definitions that the tests compare against (and both against
brute force: dense boundary sampling and shapely).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.world.shapes import _seg_dist as _pt_seg  # point-to-segment distance, one kernel for both

__all__ = [
    "polygon_circle_sd",
    "polygon_segment_sd",
    "polygon_polygon_sd",
    "polygon_raster_sd",
    "footprint_world_sd",
    "footprint_raster_sd",
    "posed_polygon",
    "unsigned",
]


# --------------------------------------------------------------------------------------------
# primitives
@njit(cache=True)
def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _on_seg(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> bool:
    # p collinear with a-b: is it within the bounding box?
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@njit(cache=True)
def _segs_meet(ax, ay, bx, by, cx, cy, dx, dy) -> bool:  # pragma: no cover - numba
    """Closed segments a-b and c-d share a point."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and ((o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)):
        return True
    if o1 == 0 and _on_seg(ax, ay, bx, by, cx, cy):
        return True
    if o2 == 0 and _on_seg(ax, ay, bx, by, dx, dy):
        return True
    if o3 == 0 and _on_seg(cx, cy, dx, dy, ax, ay):
        return True
    if o4 == 0 and _on_seg(cx, cy, dx, dy, bx, by):
        return True
    return False


@njit(cache=True)
def _seg_seg(ax, ay, bx, by, cx, cy, dx, dy) -> float:  # pragma: no cover - numba
    if _segs_meet(ax, ay, bx, by, cx, cy, dx, dy):
        return 0.0
    return min(
        min(_pt_seg(ax, ay, cx, cy, dx, dy), _pt_seg(bx, by, cx, cy, dx, dy)),
        min(_pt_seg(cx, cy, ax, ay, bx, by), _pt_seg(dx, dy, ax, ay, bx, by)),
    )


@njit(cache=True)
def _inside(px: float, py: float, P: np.ndarray) -> bool:
    """Crossing-number test (points on the boundary may go either way; callers pair it with
    the boundary distance, which is 0 there)."""
    inside = False
    K = P.shape[0]
    for i in range(K):
        j = i + 1 if i + 1 < K else 0
        x1, y1, x2, y2 = P[i, 0], P[i, 1], P[j, 0], P[j, 1]
        if (y1 > py) != (y2 > py):
            if px < x1 + (py - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
    return inside


@njit(cache=True)
def _boundary_dist(px: float, py: float, P: np.ndarray) -> float:
    K = P.shape[0]
    best = np.inf
    for i in range(K):
        j = i + 1 if i + 1 < K else 0
        d = _pt_seg(px, py, P[i, 0], P[i, 1], P[j, 0], P[j, 1])
        if d < best:
            best = d
    return best


@njit(cache=True)
def _point_sd(px: float, py: float, P: np.ndarray) -> float:
    d = _boundary_dist(px, py, P)
    return -d if _inside(px, py, P) else d


@njit(cache=True)
def _depth(px: float, py: float, P: np.ndarray) -> float:
    """Distance from a point inside ``P`` to its boundary; 0 outside or on it."""
    if not _inside(px, py, P):
        return 0.0
    return _boundary_dist(px, py, P)


@njit(cache=True)
def _segment_depth(x1, y1, x2, y2, P) -> float:  # pragma: no cover - numba
    """Deepest witness point of segment 1-2 inside ``P``: its end points and the midpoints of
    its pieces between crossings of ``P``'s boundary."""
    K = P.shape[0]
    ts = np.empty(2 * K + 2)
    ts[0] = 0.0
    ts[1] = 1.0
    n = 2
    rx = x2 - x1
    ry = y2 - y1
    rr = rx * rx + ry * ry
    for i in range(K):
        j = i + 1 if i + 1 < K else 0
        qx, qy = P[i, 0], P[i, 1]
        sx, sy = P[j, 0] - qx, P[j, 1] - qy
        den = rx * sy - ry * sx
        wx, wy = qx - x1, qy - y1
        if den != 0.0:
            t = (wx * sy - wy * sx) / den
            u = (wx * ry - wy * rx) / den
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                ts[n] = t
                n += 1
        elif rr > 0.0 and wx * ry - wy * rx == 0.0:  # collinear: the edge's end points
            t0 = (wx * rx + wy * ry) / rr
            t1 = ((P[j, 0] - x1) * rx + (P[j, 1] - y1) * ry) / rr
            if 0.0 < t0 < 1.0:
                ts[n] = t0
                n += 1
            if 0.0 < t1 < 1.0:
                ts[n] = t1
                n += 1
    t_sorted = np.sort(ts[:n])
    best = max(_depth(x1, y1, P), _depth(x2, y2, P))
    for k in range(n - 1):
        if t_sorted[k + 1] > t_sorted[k]:
            tm = 0.5 * (t_sorted[k] + t_sorted[k + 1])
            d = _depth(x1 + tm * rx, y1 + tm * ry, P)
            if d > best:
                best = d
    return best


@njit(cache=True)
def _interior_point(P: np.ndarray) -> tuple[float, float]:  # pragma: no cover - numba
    """A point strictly inside the simple polygon ``P`` (O'Rourke's construction): at the
    lowest (then leftmost) vertex ``v``, a strictly convex corner with neighbours ``a``, ``b``,
    the centroid of triangle ``a v b`` when no other vertex lies in it, else the midpoint of
    ``v`` and the vertex in it nearest ``v`` (a diagonal)."""
    K = P.shape[0]
    iv = 0
    for k in range(1, K):
        if P[k, 1] < P[iv, 1] or (P[k, 1] == P[iv, 1] and P[k, 0] < P[iv, 0]):
            iv = k
    ia = iv - 1 if iv > 0 else K - 1
    ib = iv + 1 if iv + 1 < K else 0
    ax, ay, vx, vy, bx, by = P[ia, 0], P[ia, 1], P[iv, 0], P[iv, 1], P[ib, 0], P[ib, 1]
    s = _orient(ax, ay, vx, vy, bx, by)
    best = -1.0
    iq = -1
    for k in range(K):
        if k == ia or k == iv or k == ib:
            continue
        qx, qy = P[k, 0], P[k, 1]
        o1 = _orient(ax, ay, vx, vy, qx, qy) * s
        o2 = _orient(vx, vy, bx, by, qx, qy) * s
        o3 = _orient(bx, by, ax, ay, qx, qy) * s
        if o1 >= 0 and o2 >= 0 and o3 >= 0:
            h = abs(_orient(ax, ay, bx, by, qx, qy))
            if h > best:
                best = h
                iq = k
    if iq < 0:
        return (ax + vx + bx) / 3.0, (ay + vy + by) / 3.0
    return 0.5 * (vx + P[iq, 0]), 0.5 * (vy + P[iq, 1])


@njit(cache=True)
def _common_interior_depth(P: np.ndarray, Q: np.ndarray) -> float:  # pragma: no cover - numba
    """min(depth in P, depth in Q) of an interior point of each: > 0 when ``P`` and ``Q`` are
    the same set (the one overlap that no boundary witness sees)."""
    best = 0.0
    for k in range(2):
        px, py = _interior_point(P) if k == 0 else _interior_point(Q)
        best = max(best, min(_depth(px, py, P), _depth(px, py, Q)))
    return best


# --------------------------------------------------------------------------------------------
# polygon against one obstacle
@njit(cache=True)
def polygon_circle_sd(P: np.ndarray, cx: float, cy: float, r: float) -> float:
    """Signed distance (m) between polygon ``P`` ``(K, 2)`` and the disc ``(cx, cy, r)``."""
    return _point_sd(cx, cy, P) - r


@njit(cache=True)
def polygon_segment_sd(P: np.ndarray, x1: float, y1: float, x2: float, y2: float) -> float:
    """Signed distance (m) between polygon ``P`` ``(K, 2)`` and the wall (segment) 1-2."""
    K = P.shape[0]
    d = np.inf
    for i in range(K):
        j = i + 1 if i + 1 < K else 0
        e = _seg_seg(P[i, 0], P[i, 1], P[j, 0], P[j, 1], x1, y1, x2, y2)
        if e < d:
            d = e
    if d > 0.0 and not _inside(x1, y1, P):
        return d
    p = _segment_depth(x1, y1, x2, y2, P)
    return -p if p > 0.0 else 0.0


@njit(cache=True)
def polygon_polygon_sd(P: np.ndarray, Q: np.ndarray) -> float:
    """Signed distance (m) between the solid polygons ``P`` ``(K, 2)`` and ``Q`` ``(V, 2)``."""
    K = P.shape[0]
    V = Q.shape[0]
    d = np.inf
    for i in range(K):
        i2 = i + 1 if i + 1 < K else 0
        for j in range(V):
            j2 = j + 1 if j + 1 < V else 0
            e = _seg_seg(P[i, 0], P[i, 1], P[i2, 0], P[i2, 1], Q[j, 0], Q[j, 1], Q[j2, 0], Q[j2, 1])
            if e < d:
                d = e
    if d > 0.0 and not _inside(P[0, 0], P[0, 1], Q) and not _inside(Q[0, 0], Q[0, 1], P):
        return d
    p = 0.0
    for j in range(V):
        j2 = j + 1 if j + 1 < V else 0
        p = max(p, _segment_depth(Q[j, 0], Q[j, 1], Q[j2, 0], Q[j2, 1], P))
    for i in range(K):
        i2 = i + 1 if i + 1 < K else 0
        p = max(p, _segment_depth(P[i, 0], P[i, 1], P[i2, 0], P[i2, 1], Q))
    if p == 0.0:
        p = _common_interior_depth(P, Q)
    return -p if p > 0.0 else 0.0


@njit(cache=True)
def _square_sd(P, sq, sx, sy, res) -> float:  # pragma: no cover - numba
    sq[0, 0] = sx
    sq[0, 1] = sy
    sq[1, 0] = sx + res
    sq[1, 1] = sy
    sq[2, 0] = sx + res
    sq[2, 1] = sy + res
    sq[3, 0] = sx
    sq[3, 1] = sy + res
    return polygon_polygon_sd(P, sq)


@njit(cache=True)
def polygon_raster_sd(P, occ, res, x0, y0) -> float:  # pragma: no cover - numba
    """Signed distance (m) between polygon ``P`` ``(K, 2)`` and the union of the occupied cells
    of ``occ`` ``(H, W)`` bool (resolution ``res``, lower-left corner ``(x0, y0)``), by
    visiting every occupied cell (``inf`` when none is); see :func:`footprint_raster_sd` for
    the fast version."""
    h, w = occ.shape
    sq = np.empty((4, 2))
    best = np.inf
    for iy in range(h):
        for ix in range(w):
            if occ[iy, ix]:
                d = _square_sd(P, sq, x0 + ix * res, y0 + iy * res, res)
                if d < best:
                    best = d
    return best


# --------------------------------------------------------------------------------------------
# a footprint in the world
@njit(cache=True)
def posed_polygon(local: np.ndarray, x: float, y: float, th: float) -> np.ndarray:
    """Base-frame vertices ``local`` ``(K, 2)`` placed at pose ``(x, y, th)``: ``(K, 2)``."""
    c = math.cos(th)
    s = math.sin(th)
    out = np.empty_like(local)
    for k in range(local.shape[0]):
        out[k, 0] = x + c * local[k, 0] - s * local[k, 1]
        out[k, 1] = y + s * local[k, 0] + c * local[k, 1]
    return out


@njit(cache=True)
def footprint_world_sd(local, x, y, th, circles, segments, poly_ranges) -> float:  # pragma: no cover - numba
    """Signed distance (m) between the footprint ``local`` ``(K, 2)`` (base frame) at pose
    ``(x, y, th)`` and the nearest obstacle of a world given as primitives (circles ``(C, 3)``,
    segments ``(S, 4)``, solid polygons as ranges ``(P, 2)`` of consecutive segments, the other
    segments walls; see :class:`~ftnav.world.shapes.Primitives`). ``inf`` for an empty world.

    Exact: an obstacle is skipped only when the lower bound ``distance(pose, obstacle) - R``
    (``R`` the footprint's circumscribed radius about the pose) is no smaller than the best so far
    (the nearest circle is evaluated first). When the footprint overlaps several obstacles the
    value is negative but not necessarily the most negative of theirs.
    """
    P = posed_polygon(local, x, y, th)
    R = 0.0
    for k in range(local.shape[0]):
        R = max(R, math.sqrt(local[k, 0] ** 2 + local[k, 1] ** 2))
    best = np.inf
    # the circle nearest the pose first, for a tight bound that culls the rest
    k0 = -1
    lb0 = np.inf
    for k in range(circles.shape[0]):
        lb = math.sqrt((x - circles[k, 0]) ** 2 + (y - circles[k, 1]) ** 2) - circles[k, 2]
        if lb < lb0:
            lb0 = lb
            k0 = k
    if k0 >= 0:
        best = polygon_circle_sd(P, circles[k0, 0], circles[k0, 1], circles[k0, 2])
    for k in range(circles.shape[0]):
        if k == k0:
            continue
        lb = math.sqrt((x - circles[k, 0]) ** 2 + (y - circles[k, 1]) ** 2) - circles[k, 2] - R
        if lb >= best:
            continue
        d = polygon_circle_sd(P, circles[k, 0], circles[k, 1], circles[k, 2])
        if d < best:
            best = d
    S = segments.shape[0]
    npr = poly_ranges.shape[0]
    pr = 0
    s = 0
    while s < S:
        if pr < npr and s == poly_ranges[pr, 0]:
            a = poly_ranges[pr, 0]
            b = poly_ranges[pr, 1]
            pr += 1
            Q = np.ascontiguousarray(segments[a:b, 0:2])
            lb = _point_sd(x, y, Q) - R
            if lb < best:
                d = polygon_polygon_sd(P, Q)
                if d < best:
                    best = d
            s = b
        else:
            lb = _pt_seg(x, y, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]) - R
            if lb < best:
                d = polygon_segment_sd(P, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3])
                if d < best:
                    best = d
            s += 1
    return best


@njit(cache=True)
def footprint_raster_sd(local, x, y, th, occ, edt, res, x0, y0, exact_within_m) -> float:  # pragma: no cover
    """Signed distance (m) between the footprint ``local`` ``(K, 2)`` at pose ``(x, y, th)`` and
    the occupied cells of ``occ`` ``(H, W)``; exact up to ``exact_within_m``, beyond it a lower
    bound (from ``edt``, the distance transform of cell centres to occupied centres, in m).
    ``inf`` when no cell is occupied."""
    h, w = occ.shape
    R = 0.0
    for k in range(local.shape[0]):
        R = max(R, math.sqrt(local[k, 0] ** 2 + local[k, 1] ** 2))
    ix = int(np.floor((x - x0) / res))
    iy = int(np.floor((y - y0) / res))
    ixc = min(max(ix, 0), w - 1)
    iyc = min(max(iy, 0), h - 1)
    approx = edt[iyc, ixc]
    if not np.isfinite(approx):
        return np.inf
    cx = x0 + (ixc + 0.5) * res
    cy = y0 + (iyc + 0.5) * res
    off = math.sqrt((x - cx) ** 2 + (y - cy) ** 2)
    lower = approx - off - res * 0.7071067811865476 - R
    if lower > exact_within_m:
        return lower
    P = posed_polygon(local, x, y, th)
    # the occupied square nearest the pose is within approx + off of it; a cell nearer the
    # polygon than that is within approx + off + R of the pose
    rad = int(np.ceil((approx + off + R) / res)) + 2
    sq = np.empty((4, 2))
    best = np.inf
    for jy in range(max(0, iyc - rad), min(h, iyc + rad + 1)):
        for jx in range(max(0, ixc - rad), min(w, ixc + rad + 1)):
            if occ[jy, jx]:
                sx = x0 + jx * res
                sy = y0 + jy * res
                ddx = max(sx - x, x - (sx + res), 0.0)
                ddy = max(sy - y, y - (sy + res), 0.0)
                if math.sqrt(ddx * ddx + ddy * ddy) - R >= best:
                    continue
                d = _square_sd(P, sq, sx, sy, res)
                if d < best:
                    best = d
    return best


def unsigned(sd: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Unsigned distance from a signed one: ``max(sd, 0)``.

    >>> unsigned(-0.2), unsigned(0.5)
    (0.0, 0.5)
    """
    return np.maximum(sd, 0.0) if isinstance(sd, np.ndarray) else max(float(sd), 0.0)


# --------------------------------------------------------------------------------------------
# plain references (vectorised numpy / Python), same definitions
def _edges(P: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([P, np.roll(P, -1, axis=0)], axis=1)  # (K, 4)


def _pt_seg_np(p: NDArray[np.float64], e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distances ``(N, E)`` from points ``(N, 2)`` to segments ``(E, 4)``."""
    a, b = e[None, :, 0:2], e[None, :, 2:4]
    d = b - a
    L2 = np.sum(d * d, axis=-1)
    t = np.where(L2 > 0, np.sum((p[:, None, :] - a) * d, axis=-1) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[..., None] * d
    return np.hypot(*(q - p[:, None, :]).transpose(2, 0, 1))


def _meet_np(e1: NDArray[np.float64], e2: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether closed segments ``(N, 4)`` and ``(M, 4)`` share a point, ``(N, M)``."""

    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])

    def within(a, b, p):
        return ((np.minimum(a[..., 0], b[..., 0]) <= p[..., 0]) & (p[..., 0] <= np.maximum(a[..., 0], b[..., 0]))
                & (np.minimum(a[..., 1], b[..., 1]) <= p[..., 1]) & (p[..., 1] <= np.maximum(a[..., 1], b[..., 1])))

    a, b = e1[:, None, 0:2], e1[:, None, 2:4]
    c, d = e2[None, :, 0:2], e2[None, :, 2:4]
    a, b, c, d = np.broadcast_arrays(a, b, c, d)
    o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
    proper = (np.sign(o1) * np.sign(o2) < 0) & (np.sign(o3) * np.sign(o4) < 0)
    touch = ((o1 == 0) & within(a, b, c)) | ((o2 == 0) & within(a, b, d)) | ((o3 == 0) & within(c, d, a)) | (
        (o4 == 0) & within(c, d, b))
    return proper | touch


def _inside_ref(p: NDArray[np.float64], P: NDArray[np.float64]) -> bool:
    inside = False
    for x1, y1, x2, y2 in _edges(P):
        if (y1 > p[1]) != (y2 > p[1]) and p[0] < x1 + (p[1] - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _depth_ref(p: NDArray[np.float64], P: NDArray[np.float64]) -> float:
    return float(_pt_seg_np(p[None], _edges(P)).min()) if _inside_ref(p, P) else 0.0


def _segment_depth_ref(seg: NDArray[np.float64], P: NDArray[np.float64]) -> float:
    p1, p2 = seg[0:2], seg[2:4]
    r = p2 - p1
    rr = float(r @ r)
    ts = [0.0, 1.0]
    for q1x, q1y, q2x, q2y in _edges(P):
        q, s = np.array([q1x, q1y]), np.array([q2x - q1x, q2y - q1y])
        den = r[0] * s[1] - r[1] * s[0]
        w = q - p1
        if den != 0.0:
            t = (w[0] * s[1] - w[1] * s[0]) / den
            u = (w[0] * r[1] - w[1] * r[0]) / den
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                ts.append(t)
        elif rr > 0 and w[0] * r[1] - w[1] * r[0] == 0.0:
            for end in (q, q + s):
                t = float((end - p1) @ r) / rr
                if 0.0 < t < 1.0:
                    ts.append(t)
    ts = sorted(ts)
    cands = [p1, p2] + [p1 + 0.5 * (a + b) * r for a, b in zip(ts[:-1], ts[1:], strict=True) if b > a]
    return max(_depth_ref(c, P) for c in cands)


def _interior_point_ref(P: NDArray[np.float64]) -> NDArray[np.float64]:
    K = len(P)
    iv = min(range(K), key=lambda k: (P[k, 1], P[k, 0]))
    a, v, b = P[iv - 1], P[iv], P[(iv + 1) % K]

    def cross(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    s = cross(a, v, b)
    inside = [k for k in range(K) if k not in ((iv - 1) % K, iv, (iv + 1) % K)
              and cross(a, v, P[k]) * s >= 0 and cross(v, b, P[k]) * s >= 0 and cross(b, a, P[k]) * s >= 0]
    if not inside:
        return (a + v + b) / 3.0
    q = max(inside, key=lambda k: (abs(cross(a, b, P[k])), -k))
    return 0.5 * (v + P[q])


def _as_poly(P: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(P, dtype=float).reshape(-1, 2)


def polygon_circle_sd_reference(P: ArrayLike, cx: float, cy: float, r: float) -> float:
    """Reference for :func:`polygon_circle_sd`.

    >>> polygon_circle_sd_reference([[0, 0], [1, 0], [1, 1], [0, 1]], 3.0, 0.5, 1.0)
    1.0
    """
    P = _as_poly(P)
    c = np.array([cx, cy], dtype=float)
    d = float(_pt_seg_np(c[None], _edges(P)).min())
    return (-d if _inside_ref(c, P) else d) - r


def polygon_segment_sd_reference(P: ArrayLike, x1: float, y1: float, x2: float, y2: float) -> float:
    """Reference for :func:`polygon_segment_sd`.

    >>> polygon_segment_sd_reference([[0, 0], [1, 0], [1, 1], [0, 1]], 0.5, -1.0, 0.5, 2.0)
    -0.5
    """
    P = _as_poly(P)
    seg = np.array([x1, y1, x2, y2], dtype=float)
    E = _edges(P)
    if _meet_np(E, seg[None]).any():
        d = 0.0
    else:
        d = float(min(_pt_seg_np(P, seg[None]).min(), _pt_seg_np(seg.reshape(2, 2), E).min()))
    if d > 0 and not _inside_ref(seg[0:2], P):
        return d
    p = _segment_depth_ref(seg, P)
    return -p if p > 0 else 0.0


def polygon_polygon_sd_reference(P: ArrayLike, Q: ArrayLike) -> float:
    """Reference for :func:`polygon_polygon_sd`.

    >>> polygon_polygon_sd_reference([[0, 0], [1, 0], [1, 1], [0, 1]], [[2, 0], [3, 0], [3, 1]])
    1.0
    """
    P, Q = _as_poly(P), _as_poly(Q)
    EP, EQ = _edges(P), _edges(Q)
    if _meet_np(EP, EQ).any():
        d = 0.0
    else:
        d = float(min(_pt_seg_np(P, EQ).min(), _pt_seg_np(Q, EP).min()))
    if d > 0 and not _inside_ref(P[0], Q) and not _inside_ref(Q[0], P):
        return d
    p = max(max(_segment_depth_ref(e, P) for e in EQ), max(_segment_depth_ref(e, Q) for e in EP))
    if p == 0:
        p = max(min(_depth_ref(c, P), _depth_ref(c, Q)) for c in (_interior_point_ref(P), _interior_point_ref(Q)))
    return -p if p > 0 else 0.0


def polygon_raster_sd_reference(P: ArrayLike, occ: ArrayLike, res: float, x0: float, y0: float) -> float:
    """Reference for :func:`polygon_raster_sd` and :func:`footprint_raster_sd`: the minimum of
    :func:`polygon_polygon_sd_reference` over every occupied cell square (``inf`` if none)."""
    occ = np.asarray(occ, dtype=bool)
    best = math.inf
    for iy, ix in zip(*np.nonzero(occ), strict=True):
        sx, sy = x0 + ix * res, y0 + iy * res
        square = [[sx, sy], [sx + res, sy], [sx + res, sy + res], [sx, sy + res]]
        best = min(best, polygon_polygon_sd_reference(P, square))
    return best
