"""Exact ray casting against circles and segments (analytic ray-circle and ray-segment).

A ray from ``(ox, oy)`` at world angle ``a`` meets a circle at the near root of
``|o + t u - c|^2 = r^2`` and a segment where the 2x2 system ``o + t u = p1 + s (p2 - p1)``
has ``t >= 0`` and ``0 <= s <= 1``. A ray that starts inside a circle returns 0 (the sensor is
inside an obstacle). ``cast_rays_shapes`` is numba-compiled; ``cast_rays_shapes_reference``
is the plain numpy version it is tested against.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

__all__ = ["cast_rays_shapes", "cast_rays_grouped", "cast_rays_shapes_batch",
           "cast_rays_circles_culled"]


@njit(cache=True, fastmath=False)
def _cast_one(ox, oy, ca, sa, circles, segments, range_max):
    best = range_max
    for k in range(circles.shape[0]):
        cx = circles[k, 0] - ox
        cy = circles[k, 1] - oy
        r = circles[k, 2]
        b = cx * ca + cy * sa  # projection of the centre on the ray
        c = cx * cx + cy * cy - r * r
        if c <= 0.0:
            return 0.0  # origin inside the circle
        if b <= 0.0:
            continue
        disc = b * b - c
        if disc < 0.0:
            continue
        t = b - np.sqrt(disc)
        if t < best:
            best = t
    for s in range(segments.shape[0]):
        x1 = segments[s, 0] - ox
        y1 = segments[s, 1] - oy
        ex = segments[s, 2] - segments[s, 0]
        ey = segments[s, 3] - segments[s, 1]
        den = ca * ey - sa * ex
        if den == 0.0:
            continue
        t = (x1 * ey - y1 * ex) / den
        u = (x1 * sa - y1 * ca) / den
        if t >= 0.0 and 0.0 <= u <= 1.0 and t < best:
            best = t
    return best


@njit(cache=True)
def cast_rays_shapes(
    ox: float,
    oy: float,
    angles_rad: np.ndarray,
    circles: np.ndarray,
    segments: np.ndarray,
    range_max_m: float,
) -> np.ndarray:
    """Ranges ``(M,)`` (m) from origin ``(ox, oy)`` along world angles ``(M,)``; ``range_max_m``
    where nothing is hit. ``circles`` ``(K, 3)``, ``segments`` ``(S, 4)``.

    >>> r = cast_rays_shapes(0.0, 0.0, np.array([0.0, np.pi]), np.array([[2.0, 0.0, 0.5]]),
    ...                      np.zeros((0, 4)), 10.0)
    >>> r.tolist()
    [1.5, 10.0]
    """
    m = angles_rad.shape[0]
    out = np.empty(m)
    for i in range(m):
        out[i] = _cast_one(ox, oy, np.cos(angles_rad[i]), np.sin(angles_rad[i]), circles, segments, range_max_m)
    return out


@njit(cache=True)
def cast_rays_grouped(
    ox: float,
    oy: float,
    angles_rad: np.ndarray,
    circles: np.ndarray,
    segments: np.ndarray,
    groups: np.ndarray,
    bounds: np.ndarray,
    range_max_m: float,
) -> np.ndarray:
    """:func:`cast_rays_shapes` with bounding-circle culling: the segments of group ``g``
    (``segments[groups[g, 0]:groups[g, 1]]``, e.g. one polygon's edges) are tested only when
    the ray passes within ``bounds[g, 2]`` of ``bounds[g, :2]`` nearer than the best hit so far.
    Same results as the unculled kernel."""
    m = angles_rad.shape[0]
    out = np.empty(m)
    empty = segments[:0]
    for i in range(m):
        ca = np.cos(angles_rad[i])
        sa = np.sin(angles_rad[i])
        best = _cast_one(ox, oy, ca, sa, circles, empty, range_max_m)
        if best == 0.0:
            out[i] = 0.0
            continue
        for g in range(groups.shape[0]):
            cx = bounds[g, 0] - ox
            cy = bounds[g, 1] - oy
            r = bounds[g, 2]
            b = cx * ca + cy * sa
            c = cx * cx + cy * cy - r * r
            if c > 0.0:  # origin outside the bounding circle
                if b <= 0.0 or b * b < c or b - np.sqrt(b * b - c) >= best:
                    continue
            t = _cast_one(ox, oy, ca, sa, circles[:0], segments[groups[g, 0]:groups[g, 1]], best)
            if t < best:
                best = t
        out[i] = best
    return out


@njit(cache=True, parallel=True)
def cast_rays_shapes_batch(
    origins: np.ndarray,
    angles_rad: np.ndarray,
    circles: np.ndarray,
    segments: np.ndarray,
    range_max_m: float,
) -> np.ndarray:
    """Batched form: ``origins`` ``(N, 2)``, ``angles_rad`` ``(N, M)`` world angles; returns ``(N, M)``."""
    n, m = angles_rad.shape
    out = np.empty((n, m))
    for p in prange(n):
        for i in range(m):
            a = angles_rad[p, i]
            out[p, i] = _cast_one(origins[p, 0], origins[p, 1], np.cos(a), np.sin(a), circles, segments, range_max_m)
    return out


def cast_rays_shapes_reference(
    ox: float, oy: float, angles_rad: NDArray, circles: NDArray, segments: NDArray, range_max_m: float
) -> NDArray[np.float64]:
    """Plain numpy reference of :func:`cast_rays_shapes` (vectorised over rays and shapes)."""
    a = np.asarray(angles_rad, dtype=float)[:, None]
    u = np.concatenate([np.cos(a), np.sin(a)], axis=1)  # (M, 2)
    best = np.full(a.shape[0], float(range_max_m))
    if len(circles):
        c = np.asarray(circles)[None, :, :2] - np.array([ox, oy])  # (1, K, 2)
        r = np.asarray(circles)[None, :, 2]
        b = np.einsum("mk,mjk->mj", u, np.broadcast_to(c, (u.shape[0],) + c.shape[1:]))
        cc = np.sum(c**2, axis=2) - r**2
        disc = b**2 - cc
        with np.errstate(invalid="ignore"):
            t = b - np.sqrt(disc)
        ok = (disc >= 0) & (b > 0)
        t = np.where(ok, t, np.inf)
        t = np.where(cc <= 0, 0.0, t)
        best = np.minimum(best, t.min(axis=1))
    if len(segments):
        s = np.asarray(segments)
        p1 = s[None, :, :2] - np.array([ox, oy])
        e = s[None, :, 2:] - s[None, :, :2]
        ca, sa = u[:, :1], u[:, 1:]
        den = ca * e[..., 1] - sa * e[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (p1[..., 0] * e[..., 1] - p1[..., 1] * e[..., 0]) / den
            w = (p1[..., 0] * sa - p1[..., 1] * ca) / den
        ok = (den != 0) & (t >= 0) & (w >= 0) & (w <= 1)
        t = np.where(ok, t, np.inf)
        best = np.minimum(best, t.min(axis=1))
    return best


@njit(cache=True)
def cast_rays_circles_culled(
    ox: float,
    oy: float,
    th: float,
    angles_rel: np.ndarray,
    a0: float,
    step: float,
    circles: np.ndarray,
    range_max_m: float,
    out: np.ndarray,
) -> None:
    """:func:`cast_rays_shapes` against circles only, for uniformly spaced beams, with angular
    culling: each circle is tested only by the beams within its angular half-width
    ``asin(r / d)`` (plus a 1e-6 rad margin, far above rounding) of its bearing, with the very
    expressions of :func:`_cast_one`, so the ranges are identical (a test checks it).

    ``angles_rel`` ``(M,)`` are bearings relative to ``th`` with ``angles_rel[j] = a0 + j step``
    (up to rounding); the world angle of beam ``j`` is ``th + angles_rel[j]`` as the caller of
    :func:`cast_rays_shapes` would pass it. Writes ``out[:M]``.

    >>> out = np.empty(2)
    >>> cast_rays_circles_culled(0.0, 0.0, 0.0, np.array([0.0, np.pi]), 0.0, np.pi,
    ...                          np.array([[2.0, 0.0, 0.5]]), 10.0, out)
    >>> out.tolist()
    [1.5, 10.0]
    """
    m = angles_rel.shape[0]
    for j in range(m):
        out[j] = range_max_m
    two_pi = 2.0 * np.pi
    for k in range(circles.shape[0]):
        cx = circles[k, 0] - ox
        cy = circles[k, 1] - oy
        r = circles[k, 2]
        if cx * cx + cy * cy - r * r <= 0.0:  # origin inside: every ray reads 0
            for j in range(m):
                out[j] = 0.0
            return
    for k in range(circles.shape[0]):
        cx = circles[k, 0] - ox
        cy = circles[k, 1] - oy
        r = circles[k, 2]
        d = np.sqrt(cx * cx + cy * cy)
        if d - r >= range_max_m * (1.0 + 1e-9) + 1e-9:
            continue  # t >= d - r (up to rounding, far below the margin): never below the limit
        q = r / d
        half = np.arcsin(q) if q < 1.0 else 0.5 * np.pi
        rel = (np.arctan2(cy, cx) - th + np.pi) % two_pi - np.pi  # bearing in the robot frame
        lo_a = rel - half - 1e-6
        hi_a = rel + half + 1e-6
        for shift in (-two_pi, 0.0, two_pi):
            lo = int(np.ceil((lo_a + shift - a0) / step)) - 1
            hi = int(np.floor((hi_a + shift - a0) / step)) + 1
            if lo < 0:
                lo = 0
            if hi > m - 1:
                hi = m - 1
            for j in range(lo, hi + 1):
                a = th + angles_rel[j]
                ca = np.cos(a)
                sa = np.sin(a)
                b = cx * ca + cy * sa
                c = cx * cx + cy * cy - r * r
                if b <= 0.0:
                    continue
                disc = b * b - c
                if disc < 0.0:
                    continue
                t = b - np.sqrt(disc)
                if t < out[j]:
                    out[j] = t
