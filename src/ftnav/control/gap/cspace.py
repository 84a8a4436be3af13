"""Steps 1-4 of the gap navigator: the reference direction, the obstacle points of the sector
view, their C-obstacle circles and the clearance ``L_i`` along each sector direction.

Frame: the robot's local frame at the reference point (the footprint centre, the middle of the
wheel axle), ``x`` forward, ``y`` to the left, angles counter-clockwise; the laser sits
``sensor_offset_m`` ahead on the ``x`` axis.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import angle_diff, wrap_to_pi
from ftnav.sensors.types import SectorScan

__all__ = [
    "reference_angle",
    "obstacle_points",
    "cspace_circles",
    "sector_clearance",
]


def reference_angle(pose: ArrayLike, goal_xy_m: ArrayLike) -> float:
    """``gamma_ref`` (rad): bearing of the goal (eq. 3, with atan2) minus the heading, wrapped.

    >>> round(float(np.rad2deg(reference_angle([0.0, 0.0, 0.0], [1.5, -1.5]))), 6)
    -45.0
    >>> round(float(np.rad2deg(reference_angle([1.0, 1.0, np.pi / 2], [0.0, 1.0]))), 6)
    90.0
    """
    p = pose if isinstance(pose, np.ndarray) else np.asarray(pose, dtype=float)
    q = goal_xy_m if isinstance(goal_xy_m, np.ndarray) else np.asarray(goal_xy_m, dtype=float)
    x, y, th = float(p[0]), float(p[1]), float(p[2])
    gx, gy = float(q[0]), float(q[1])
    return float(wrap_to_pi(math.atan2(gy - y, gx - x) - th))


def obstacle_points(
    sectors: SectorScan, r_safe_m: float, sensor_offset_m: float
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Obstacle points (eq. 6) in the reference-point frame (eq. 7's centres).

    A valid sector reading with ``d_j <= r_safe_m`` gives the point
    ``(sensor_offset + d_j cos beta_j, d_j sin beta_j)``.

    Returns
    -------
    points_xy_m : (m, 2) array
    sector_index : (m,) int array
        The sector each point came from.

    >>> s = SectorScan(np.array([0.3, 2.0]), np.array([0.0, 0.5]), np.array([True, True]), 4.0)
    >>> obstacle_points(s, 0.5, 0.175)
    (array([[0.475, 0.   ]]), array([0]))
    """
    d = np.asarray(sectors.distances_m, dtype=float)
    b = np.asarray(sectors.bearings_rad, dtype=float)
    with np.errstate(invalid="ignore"):
        keep = np.asarray(sectors.valid, dtype=bool) & np.isfinite(d) & (d >= 0) & (d <= r_safe_m)
    idx = np.flatnonzero(keep)
    dk, bk = d[idx], b[idx]
    pts = np.column_stack([sensor_offset_m + dk * np.cos(bk), dk * np.sin(bk)])
    return pts, idx


@njit(cache=True)
def _points_kernel(d, b, valid, r_safe, offset):  # pragma: no cover
    n = d.shape[0]
    pts = np.empty((n, 2))
    rho = np.empty(n)
    phi = np.empty(n)
    m = 0
    for j in range(n):
        dj = d[j]
        if valid[j] and np.isfinite(dj) and 0.0 <= dj <= r_safe:
            x = offset + dj * np.cos(b[j])
            y = dj * np.sin(b[j])
            pts[m, 0] = x
            pts[m, 1] = y
            rho[m] = np.hypot(x, y)
            phi[m] = np.arctan2(y, x)
            m += 1
    return pts[:m].copy(), rho[:m].copy(), phi[:m].copy()


def cspace_circles(points_xy_m: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Polar centres ``(rho_j, phi_j)`` ``(m,)`` of the C-obstacle circles (eq. 7).

    The C-obstacle of a point obstacle for a disc robot of radius ``R`` is the disc of radius
    ``R`` centred on the point, so the centres are the points themselves; this returns their
    distance ``rho_j`` (m) and bearing ``phi_j`` (rad) from the reference point.

    >>> cspace_circles([[0.475, 0.0], [0.0, 1.0]])
    (array([0.475, 1.   ]), array([0.        , 1.57079633]))
    """
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    return np.hypot(p[:, 0], p[:, 1]), np.arctan2(p[:, 1], p[:, 0])


def sector_clearance_reference(
    directions_rad: ArrayLike,
    rho_m: ArrayLike,
    phi_rad: ArrayLike,
    radius_m: float,
    l_max_m: float = np.inf,
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``L_i`` (eq. 8), plain numpy reference of :func:`sector_clearance` (used in tests).

    Distance along each direction to the nearest C-obstacle boundary.

    For a circle ``(rho_j, phi_j)`` of radius ``R`` and direction ``beta_i`` with
    ``delta = beta_i - phi_j`` inside the span ``|delta| <= arcsin(R / rho_j)``, the ray meets
    the circle first at the near root ``rho_j cos(delta) - sqrt(R^2 - rho_j^2 sin^2(delta))``.
    When the reference point is inside or on a circle (``rho_j <= R``), every direction toward
    it (``|delta| <= pi/2``) has ``L = 0`` and the directions away from it are not blocked by
    it. ``L_i`` is the minimum over circles, ``l_max_m`` when none is hit.

    Parameters
    ----------
    directions_rad : (n,) array
    rho_m, phi_rad : (m,) arrays
        Polar centres from :func:`cspace_circles`.
    radius_m : float
        C-obstacle radius ``R`` (+ margin).
    l_max_m : float
        Value for directions that hit nothing.

    Returns
    -------
    L_m : (n,) array
    blocker : (n,) int array
        Index of the circle giving ``L_i``, -1 when none.

    >>> L, k = sector_clearance_reference(np.deg2rad([-5.0, 5.0, 45.0]), [0.475], [0.0], 0.175,
    ...                                   4.0)
    >>> L.round(4), k
    (array([0.3032, 0.3032, 4.    ]), array([ 0,  0, -1]))
    """
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    rho = np.asarray(rho_m, dtype=float).reshape(-1)
    phi = np.asarray(phi_rad, dtype=float).reshape(-1)
    n = beta.size
    if rho.size == 0:
        return np.full(n, float(l_max_m)), np.full(n, -1, dtype=np.intp)
    delta = angle_diff(beta[:, None], phi[None, :])  # (n, m)
    inside = rho <= radius_m
    half_span = np.arcsin(np.minimum(radius_m / np.maximum(rho, 1e-300), 1.0))
    hit = np.abs(delta) <= np.where(inside, np.pi / 2, half_span)[None, :]
    s = rho[None, :] * np.sin(delta)
    disc = np.maximum(radius_m * radius_m - s * s, 0.0)
    near = rho[None, :] * np.cos(delta) - np.sqrt(disc)
    near = np.where(inside[None, :], 0.0, np.maximum(near, 0.0))
    dist = np.where(hit, near, np.inf)
    k = np.argmin(dist, axis=1).astype(np.intp)
    L = dist[np.arange(n), k]
    none = ~(L <= l_max_m)  # no hit, or only beyond l_max_m
    L[none] = l_max_m
    k[none] = -1
    return L, k


@njit(cache=True)
def _clearance_kernel(beta, rho, phi, radius, l_max):  # pragma: no cover
    n = beta.shape[0]
    L = np.full(n, l_max)
    blk = np.full(n, -1, dtype=np.intp)
    two_pi = 2.0 * np.pi
    for j in range(rho.shape[0]):
        r = rho[j]
        inside = r <= radius
        if inside:
            half = np.pi / 2.0
        else:
            half = np.arcsin(min(radius / r, 1.0))
        for i in range(n):
            dl = (beta[i] - phi[j] + np.pi) % two_pi - np.pi
            if abs(dl) > half:
                continue
            if inside:
                near = 0.0
            else:
                s = r * np.sin(dl)
                near = r * np.cos(dl) - np.sqrt(max(radius * radius - s * s, 0.0))
                if near < 0.0:
                    near = 0.0
            if near > l_max:
                continue
            if blk[i] < 0 or near < L[i]:
                L[i] = near
                blk[i] = j
    return L, blk


def sector_clearance(
    directions_rad: ArrayLike,
    rho_m: ArrayLike,
    phi_rad: ArrayLike,
    radius_m: float,
    l_max_m: float = np.inf,
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """``L_i`` (eq. 8): distance along each direction to the nearest C-obstacle boundary.

    Numba kernel; same contract and result as :func:`sector_clearance_reference`, whose
    docstring states the geometry. Returns ``L_m`` ``(n,)`` and ``blocker`` ``(n,)`` (index of
    the circle giving ``L_i``, -1 when none).

    >>> L, k = sector_clearance(np.deg2rad([-5.0, 5.0, 45.0]), [0.475], [0.0], 0.175, 4.0)
    >>> L.round(4), k
    (array([0.3032, 0.3032, 4.    ]), array([ 0,  0, -1]))
    """
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    rho = np.ascontiguousarray(rho_m, dtype=np.float64).reshape(-1)
    phi = np.ascontiguousarray(phi_rad, dtype=np.float64).reshape(-1)
    return _clearance_kernel(beta, rho, phi, float(radius_m), float(l_max_m))
