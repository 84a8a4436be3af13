"""Safety geometry beside the gap method: which forward arcs stay clear of the C-obstacles
(:func:`safe_curvature_interval`, the neural navigator's shield), and the straight braking
cap (:func:`braking_speed_cap` of :func:`free_distance_ahead`, ``brake_mode="straight"``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.control.gap.config import GapConfig
from ftnav.control.gap.cspace import obstacle_points
from ftnav.robot.footprint import Footprint
from ftnav.sensors.types import SectorScan

__all__ = [
    "CurvatureInterval",
    "arc_clearance",
    "safe_curvature_interval",
    "free_distance_ahead",
    "braking_speed_cap",
]


@dataclass(frozen=True, slots=True)
class CurvatureInterval:
    """Which forward arcs are safe: ``kappa_radpm`` ``(K,)`` curvatures (1/m, positive left),
    ``clearance_m`` ``(K,)`` the smallest distance between the arc and a C-obstacle boundary
    (negative = the arc enters one), ``safe`` ``(K,)`` ``clearance_m > clearance_min``."""

    kappa_radpm: NDArray[np.float64]
    clearance_m: NDArray[np.float64]
    safe: NDArray[np.bool_]

    @property
    def any_safe(self) -> bool:
        return bool(np.any(self.safe))

    def clamp(self, kappa_radpm: float) -> float:
        """The safe grid curvature nearest ``kappa_radpm``; NaN when no arc is safe.

        A curvature already inside a safe run of the grid is returned unchanged.
        """
        if not self.any_safe:
            return float("nan")
        lo, hi = self.interval(kappa_radpm)
        return float(min(max(kappa_radpm, lo), hi))

    def interval(self, kappa_radpm: float) -> tuple[float, float]:
        """Bounds ``(lo, hi)`` (1/m) of the safe run of grid curvatures containing, or nearest,
        ``kappa_radpm``; ``(nan, nan)`` when no arc is safe."""
        if not self.any_safe:
            return float("nan"), float("nan")
        k = self.kappa_radpm
        idx = np.flatnonzero(self.safe)
        j = int(idx[np.argmin(np.abs(k[idx] - kappa_radpm))])
        a = j
        while a > 0 and self.safe[a - 1]:
            a -= 1
        b = j
        while b < k.size - 1 and self.safe[b + 1]:
            b += 1
        return float(k[a]), float(k[b])


def arc_clearance(
    kappa_radpm: ArrayLike, centres_xy_m: ArrayLike, radius_m: float, length_m: float
) -> NDArray[np.float64]:
    """Smallest clearance ``(K,)`` (m) between forward arcs and C-obstacle discs (exact).

    The arc of curvature ``kappa`` starts at the reference point tangent to the local x axis
    and runs for the arc length ``length_m``; the clearance is the minimum over discs of the
    distance from the disc centre to the arc minus ``radius_m`` (negative when the arc enters
    a disc); ``inf`` when there are no discs.

    >>> arc_clearance([0.0, 2.0], [[0.5, 0.0]], 0.175, 1.0).round(4)
    array([-0.175 ,  0.0321])
    """
    kap = np.asarray(kappa_radpm, dtype=float).reshape(-1)
    c = np.asarray(centres_xy_m, dtype=float).reshape(-1, 2)
    if c.shape[0] == 0:
        return np.full(kap.size, np.inf)
    px, py = c[:, 0][None, :], c[:, 1][None, :]
    k = kap[:, None]
    S = float(length_m)
    # straight segment
    t = np.clip(px, 0.0, S)
    d_line = np.hypot(px - t, py)
    # circular arcs
    small = np.abs(k) < 1e-9
    ks = np.where(small, 1.0, k)
    r = 1.0 / ks
    sgn = np.sign(ks)
    psi0 = -sgn * np.pi / 2
    psi_p = np.arctan2(py - r, px)
    rel = np.mod(sgn * (psi_p - psi0), 2.0 * np.pi)
    sweep = np.abs(ks) * S
    d_circle = np.abs(np.hypot(px, py - r) - np.abs(r))
    ex = np.sin(ks * S) / ks
    ey = (1.0 - np.cos(ks * S)) / ks
    d_ends = np.minimum(np.hypot(px, py), np.hypot(px - ex, py - ey))
    d_arc = np.where((rel <= sweep) | (sweep >= 2 * np.pi), d_circle, d_ends)
    d = np.where(small, d_line, d_arc)
    return np.min(d, axis=1) - radius_m


def safe_curvature_interval(
    sectors: SectorScan,
    robot_radius_m: float,
    config: GapConfig | None = None,
    kappa_radpm: ArrayLike | None = None,
    lookahead_m: float | None = None,
    clearance_min_m: float = 0.0,
) -> CurvatureInterval:
    """Safe forward-arc curvatures for this step, from the same sector data as the navigator.

    The obstacle points are every valid sector reading within ``lookahead + 2 R + offset`` of
    the sensor (not only those within ``R_safe``), with their C-obstacle discs of radius
    ``R + config.margin_m``; an arc is safe when it stays more than ``clearance_min_m`` away from
    every disc over the arc length ``lookahead_m`` (default ``config.r_safe_m``). Invalid sectors
    contribute nothing. Rotation in place is not an arc and is always sweep-free for a disc
    robot turning about its centre. When the reference point is already inside a disc no arc is
    safe.

    Parameters
    ----------
    sectors : SectorScan
    robot_radius_m : float
    config : GapConfig, optional
        Its ``margin_m``, ``sensor_offset_m`` and ``r_safe_m`` are used.
    kappa_radpm : (K,) array, optional
        Curvature grid (1/m); default 81 values evenly spread over ``+-1/0.1 m``.

    >>> d = np.full(20, 4.0); d[9] = d[10] = 0.3
    >>> b = np.deg2rad(np.arange(-95.0, 96.0, 10.0))
    >>> s = SectorScan(d, b, np.ones(20, bool), 4.0, 0.175)
    >>> ci = safe_curvature_interval(s, 0.175, kappa_radpm=np.linspace(-4, 4, 9))
    >>> ci.safe
    array([ True,  True, False, False, False, False, False,  True,  True])
    >>> ci.interval(0.5), ci.clamp(0.5)
    ((3.0, 4.0), 3.0)
    """
    cfg = config if config is not None else GapConfig()
    look = cfg.r_safe_m if lookahead_m is None else float(lookahead_m)
    offset = sectors.mount_x_m if cfg.sensor_offset_m is None else cfg.sensor_offset_m
    radius = float(robot_radius_m) + cfg.margin_m
    pts, _ = obstacle_points(sectors, look + 2 * radius + abs(offset), offset)
    k = np.linspace(-10.0, 10.0, 81) if kappa_radpm is None else np.asarray(kappa_radpm, float)
    clear = arc_clearance(k, pts, radius, look)
    return CurvatureInterval(k, clear, clear > clearance_min_m)


def free_distance_ahead(
    ranges_m: ArrayLike,
    angles_rad: ArrayLike,
    valid: ArrayLike,
    mount_x_m: float,
    footprint: Footprint,
) -> float:
    """Free distance (m) the footprint can drive straight ahead before touching a laser return.

    The swept corridor of a straight drive is ``|y| <= W`` ahead of the body, ``W`` the
    footprint's half width (``max |y|`` of a polygon, the radius of a circle). A return at
    ``(x, y)`` in the base frame inside the corridor is ``x - f(y)`` ahead, ``f(y)`` the body's
    front at that lateral offset: ``sqrt(R^2 - y^2)`` for a circle, the polygon's largest ``x``
    (conservative) for a polygon. Returns are behind the reference point (``x <= 0``), invalid
    or non-finite are ignored; ``inf`` when the corridor is empty; never negative.

    Parameters
    ----------
    ranges_m, angles_rad, valid : (N,) arrays
        The scan (sensor frame, the sensor at ``(mount_x_m, 0)`` looking along ``+x``).
    mount_x_m : float
        Laser position ahead of the reference point (m).
    footprint : Footprint

    >>> fp = Footprint.circle(0.2)
    >>> round(free_distance_ahead([1.0, 0.5], [0.0, 1.2], [True, True], 0.1, fp), 9)
    0.9
    >>> free_distance_ahead([1.0], [np.pi / 2], [True], 0.0, fp)  # beside the corridor
    inf
    """
    r = np.asarray(ranges_m, dtype=float).reshape(-1)
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    ok = np.asarray(valid, dtype=bool).reshape(-1) & np.isfinite(r) & np.isfinite(a)
    x = float(mount_x_m) + r[ok] * np.cos(a[ok])
    y = r[ok] * np.sin(a[ok])
    if footprint.is_circle:
        half = footprint.radius_m
        sel = (x > 0.0) & (np.abs(y) <= half)
        front = np.sqrt(np.maximum(half * half - y[sel] * y[sel], 0.0))
    else:
        pts = footprint.points_m
        half = float(np.max(np.abs(pts[:, 1])))
        sel = (x > 0.0) & (np.abs(y) <= half)
        front = np.full(int(sel.sum()), float(np.max(pts[:, 0])))
    if not sel.any():
        return math.inf
    return max(float(np.min(x[sel] - front)), 0.0)


def braking_speed_cap(free_m: float, decel_mps2: float, dt_s: float, margin_m: float) -> float:
    """Largest forward speed (m/s) from which the robot stops within ``free_m - margin_m``.

    ``v <= sqrt(2 a d)`` with ``d = free_m - margin_m`` and ``a`` the deceleration limit,
    tightened for the control period ``dt_s`` the command is held before braking can start:
    ``v dt + v^2 / (2 a) <= d``, i.e. ``v = -a dt + sqrt((a dt)^2 + 2 a d)`` (``dt = 0`` gives
    ``sqrt(2 a d)``). 0 when ``d <= 0``, ``inf`` when ``free_m`` is.

    >>> round(braking_speed_cap(2.05, 1.0, 0.0, 0.05), 9)
    2.0
    >>> round(braking_speed_cap(0.55, 4.0, 0.1, 0.05), 4), braking_speed_cap(0.04, 4.0, 0.1, 0.05)
    (1.6396, 0.0)
    """
    if math.isinf(free_m):
        return math.inf
    d = free_m - margin_m
    if not d > 0.0:
        return 0.0
    adt = decel_mps2 * dt_s
    return -adt + math.sqrt(adt * adt + 2.0 * decel_mps2 * d)
