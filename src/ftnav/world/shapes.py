"""Obstacle shapes and the world they make: exact distances and collision tests.

Every obstacle is reduced to two primitive arrays that the numeric kernels use:
``circles`` ``(K, 3)`` ``[cx_m, cy_m, r_m]`` and ``segments`` ``(S, 4)`` ``[x1, y1, x2, y2]`` (m)
(rectangles and polygons contribute their edges, walls one segment). Solid polygons also keep
their vertex lists so a point inside one is known to be inside (signed distance < 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Circle",
    "Rect",
    "Polygon",
    "Wall",
    "Shape",
    "Primitives",
    "primitives_of",
    "signed_distance",
    "point_distance_kernel",
]


@dataclass(frozen=True, slots=True)
class Circle:
    """A disc of ``radius_m`` centred at ``center_m`` ``(2,)``."""

    center_m: tuple[float, float]
    radius_m: float

    def translated(self, dx: float, dy: float) -> Circle:
        return Circle((self.center_m[0] + dx, self.center_m[1] + dy), self.radius_m)


@dataclass(frozen=True, slots=True)
class Polygon:
    """A solid simple polygon with vertices ``points_m`` ``(V, 2)`` (either orientation)."""

    points_m: tuple[tuple[float, float], ...]

    def translated(self, dx: float, dy: float) -> Polygon:
        return Polygon(tuple((float(x + dx), float(y + dy)) for x, y in self.points_m))

    @property
    def array(self) -> NDArray[np.float64]:
        return np.asarray(self.points_m, dtype=float)


def Rect(center_m: ArrayLike, size_m: ArrayLike, yaw_rad: float = 0.0) -> Polygon:  # noqa: N802
    """A solid rectangle ``size_m = (length along its x, width)`` rotated by ``yaw_rad``.

    >>> Rect((0, 0), (2, 1)).points_m[0]
    (-1.0, -0.5)
    """
    cx, cy = (float(v) for v in np.asarray(center_m, dtype=float).reshape(2))
    lx, ly = (float(v) / 2 for v in np.asarray(size_m, dtype=float).reshape(2))
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    corners = [(-lx, -ly), (lx, -ly), (lx, ly), (-lx, ly)]
    return Polygon(tuple((float(cx + c * x - s * y), float(cy + s * x + c * y)) for x, y in corners))


@dataclass(frozen=True, slots=True)
class Wall:
    """A thin wall from ``start_m`` to ``end_m`` (a line segment)."""

    start_m: tuple[float, float]
    end_m: tuple[float, float]

    def translated(self, dx: float, dy: float) -> Wall:
        return Wall((self.start_m[0] + dx, self.start_m[1] + dy), (self.end_m[0] + dx, self.end_m[1] + dy))


Shape = Circle | Polygon | Wall


@dataclass(frozen=True, slots=True)
class Primitives:
    """Flattened obstacles: circles ``(K, 3)``, segments ``(S, 4)``, and for each solid polygon
    its edge range in ``segments`` (``poly_ranges`` ``(P, 2)`` of ``[first, stop)``), plus for
    every primitive the index of the obstacle it came from (``circle_owner`` ``(K,)``,
    ``segment_owner`` ``(S,)``)."""

    circles: NDArray[np.float64]
    segments: NDArray[np.float64]
    poly_ranges: NDArray[np.int64]
    circle_owner: NDArray[np.int64]
    segment_owner: NDArray[np.int64]
    poly_owner: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    groups: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 2), np.int64))
    group_bounds: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    """Segment groups (one per polygon or wall) ``(G, 2)`` ``[first, stop)`` and their bounding
    circles ``(G, 3)`` ``[cx, cy, r]`` for ray-casting culling."""


def primitives_of(shapes: list[Shape]) -> Primitives:
    """Flatten shapes into :class:`Primitives`.

    >>> p = primitives_of([Circle((1, 0), 0.5), Rect((0, 3), (1, 1)), Wall((0, 0), (1, 1))])
    >>> p.circles.shape, p.segments.shape, p.poly_ranges.tolist()
    ((1, 3), (5, 4), [[0, 4]])
    """
    circles: list[tuple[float, float, float]] = []
    segs: list[tuple[float, float, float, float]] = []
    c_own: list[int] = []
    s_own: list[int] = []
    ranges: list[tuple[int, int]] = []
    p_own: list[int] = []
    for i, sh in enumerate(shapes):
        if isinstance(sh, Circle):
            circles.append((sh.center_m[0], sh.center_m[1], sh.radius_m))
            c_own.append(i)
        elif isinstance(sh, Polygon):
            pts = sh.array
            first = len(segs)
            for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
                segs.append((a[0], a[1], b[0], b[1]))
                s_own.append(i)
            ranges.append((first, len(segs)))
            p_own.append(i)
        elif isinstance(sh, Wall):
            segs.append((*sh.start_m, *sh.end_m))
            s_own.append(i)
        else:  # pragma: no cover - closed set
            raise TypeError(f"unknown shape {type(sh).__name__}")
    seg_arr = np.asarray(segs, dtype=float).reshape(-1, 4)
    groups, bounds = [], []
    g0 = 0
    while g0 < len(s_own):
        g1 = g0
        while g1 < len(s_own) and s_own[g1] == s_own[g0]:
            g1 += 1
        pts = seg_arr[g0:g1].reshape(-1, 2)
        c = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        groups.append((g0, g1))
        bounds.append((c[0], c[1], float(np.max(np.hypot(*(pts - c).T))) * (1 + 1e-9) + 1e-12))
        g0 = g1
    return Primitives(
        np.asarray(circles, dtype=float).reshape(-1, 3),
        seg_arr,
        np.asarray(ranges, dtype=np.int64).reshape(-1, 2),
        np.asarray(c_own, dtype=np.int64),
        np.asarray(s_own, dtype=np.int64),
        np.asarray(p_own, dtype=np.int64),
        np.asarray(groups, dtype=np.int64).reshape(-1, 2),
        np.asarray(bounds, dtype=float).reshape(-1, 3),
    )


@njit(cache=True)
def _seg_dist(px: float, py: float, x1: float, y1: float, x2: float, y2: float) -> float:
    dx = x2 - x1
    dy = y2 - y1
    L2 = dx * dx + dy * dy
    t = 0.0
    if L2 > 0.0:
        t = ((px - x1) * dx + (py - y1) * dy) / L2
        t = min(1.0, max(0.0, t))
    ex = x1 + t * dx - px
    ey = y1 + t * dy - py
    return np.sqrt(ex * ex + ey * ey)


@njit(cache=True)
def point_distance_kernel(
    px: float,
    py: float,
    circles: np.ndarray,
    segments: np.ndarray,
    poly_ranges: np.ndarray,
) -> tuple[float, int, int]:
    """Signed distance (m) from a point to the nearest obstacle (negative inside), with the
    primitive kind (0 circle, 1 segment) and index that achieved it; ``(inf, -1, -1)`` when the
    world is empty."""
    best = np.inf
    kind = -1
    idx = -1
    for k in range(circles.shape[0]):
        d = np.sqrt((px - circles[k, 0]) ** 2 + (py - circles[k, 1]) ** 2) - circles[k, 2]
        if d < best:
            best = d
            kind = 0
            idx = k
    seg_best = np.inf
    seg_idx = -1
    for s in range(segments.shape[0]):
        d = _seg_dist(px, py, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3])
        if d < seg_best:
            seg_best = d
            seg_idx = s
    # inside a solid polygon: crossing-number test over its edges
    for p in range(poly_ranges.shape[0]):
        inside = False
        for s in range(poly_ranges[p, 0], poly_ranges[p, 1]):
            x1, y1, x2, y2 = segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
            if (y1 > py) != (y2 > py):
                xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
                if px < xc:
                    inside = not inside
        if inside:
            dmin = np.inf
            for s in range(poly_ranges[p, 0], poly_ranges[p, 1]):
                d = _seg_dist(px, py, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3])
                dmin = min(dmin, d)
            if -dmin < best:
                best = -dmin
                kind = 1
                idx = poly_ranges[p, 0]
    if seg_best < best:
        best = seg_best
        kind = 1
        idx = seg_idx
    return best, kind, idx


def signed_distance(points: ArrayLike, prim: Primitives) -> NDArray[np.float64]:
    """Signed distance ``(N,)`` (m) from points ``(N, 2)`` to the obstacles: negative inside a
    circle or solid polygon, ``inf`` for an empty world.

    >>> signed_distance([[3.0, 0.0], [1.0, 0.0]], primitives_of([Circle((1, 0), 0.5)])).tolist()
    [1.5, -0.5]
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    out = np.empty(p.shape[0])
    for i in range(p.shape[0]):
        out[i] = point_distance_kernel(p[i, 0], p[i, 1], prim.circles, prim.segments, prim.poly_ranges)[0]
    return out
