"""Reduce a laser scan to the paper's sector view (eq. 5): one reading per angular sector.

The field of view ``fov_rad`` (centred on the forward axis) is cut into ``n_sectors`` equal
sectors, right to left: sector ``j`` covers bearings ``[-fov/2 + j w, -fov/2 + (j+1) w)`` with
``w = fov / n_sectors`` (the last sector also takes the beam exactly at ``+fov/2``). A sector's
reading ``(d_j, beta_j)`` is the **nearest valid return** among its beams, and ``beta_j`` is the
bearing of that nearest beam (not the sector centre), so that the obstacle point it describes is
a real measured point. A beam is invalid when its range is NaN, infinite, not positive, or below
``range_min_m``; invalid beams are ignored. A finite range above ``range_max_m`` is clipped to
``range_max_m`` (nothing seen within range). A sector with no valid beam reads ``range_max_m``
at its centre bearing and is marked ``valid = False``; what that means for navigation is the
navigator's rule (see :class:`ftnav.control.gap.GapConfig`).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.sensors.types import LaserScan, SectorScan

__all__ = ["check_scan", "sectorize", "sectorize_kernel", "sector_edges", "sector_of_bearing"]


def sector_edges(n_sectors: int, fov_rad: float) -> NDArray[np.float64]:
    """Sector boundary bearings ``(n_sectors + 1,)`` (rad), right to left.

    >>> np.rad2deg(sector_edges(4, np.deg2rad(200.0))).round(6)
    array([-100.,  -50.,    0.,   50.,  100.])
    """
    return -fov_rad / 2.0 + np.arange(n_sectors + 1, dtype=np.float64) * (fov_rad / n_sectors)


def check_scan(scan: LaserScan, n_sectors: int, fov_rad: float) -> None:
    """The arguments :func:`sectorize` accepts (raises :class:`InputError` naming the field)."""
    if n_sectors < 1:
        raise InputError("sectorize", "n_sectors", f"must be >= 1, got {n_sectors}")
    if not (0.0 < fov_rad <= 2.0 * np.pi):
        raise InputError("sectorize", "fov_rad", f"must be in (0, 2 pi], got {fov_rad}")
    if np.shape(scan.ranges_m) != np.shape(scan.angles_rad):
        raise InputError(
            "sectorize", "ranges_m",
            f"shape {np.shape(scan.ranges_m)} differs from angles_rad {np.shape(scan.angles_rad)}",
        )


@njit(cache=True)
def sector_of_bearing(a: float, half: float, width: float, n_sectors: int) -> int:  # pragma: no cover
    """The sector index of bearing ``a`` (rad, already wrapped to ``[-pi, pi)`` by the caller,
    as ``(a + pi) % (2 pi) - pi``) for sectors of ``width`` from ``-half`` (the module's
    convention), or -1 outside the field of view.

    >>> int(sector_of_bearing(0.1, 1.0, 0.5, 4)), int(sector_of_bearing(1.2, 1.0, 0.5, 4))
    (2, -1)
    """
    u = (a + half) / width
    if u < -1e-9 or u > n_sectors + 1e-9:
        return -1
    j = int(np.floor(u))
    if j < 0:
        j = 0
    elif j >= n_sectors:
        j = n_sectors - 1
    return j


@njit(cache=True)
def sectorize_kernel(ranges, angles, range_min, range_max, n_sectors, fov):  # pragma: no cover
    width = fov / n_sectors
    half = fov / 2.0
    d = np.full(n_sectors, np.inf)
    bearing = np.empty(n_sectors)
    for j in range(n_sectors):
        bearing[j] = -half + (j + 0.5) * width
    lo_r = range_min if range_min > 0.0 else 0.0
    for k in range(ranges.shape[0]):
        r = ranges[k]
        a = angles[k]
        if not (np.isfinite(r) and np.isfinite(a)) or r <= 0.0 or r < lo_r:
            continue
        a = (a + np.pi) % (2.0 * np.pi) - np.pi
        j = sector_of_bearing(a, half, width, n_sectors)
        if j < 0:
            continue
        if r > range_max:
            r = range_max
        if r < d[j]:
            d[j] = r
            bearing[j] = a
    valid = np.isfinite(d)
    for j in range(n_sectors):
        if not valid[j]:
            d[j] = range_max
    return d, bearing, valid


def sectorize(
    scan: LaserScan, n_sectors: int = 20, fov_rad: float = np.deg2rad(200.0)
) -> SectorScan:
    """The nearest valid return of each sector (numba kernel; see the module docstring).

    Parameters
    ----------
    scan : LaserScan
        ``ranges_m`` ``(n_beams,)`` from the sensor origin, ``angles_rad`` ``(n_beams,)`` in the
        robot frame (0 = forward, positive to the left).
    n_sectors : int
        Number of sectors (the paper: 20).
    fov_rad : float
        Angular span covered by the sectors, centred on the forward axis (the paper: 200 deg).

    Returns
    -------
    SectorScan
        ``distances_m``, ``bearings_rad``, ``valid`` all ``(n_sectors,)``; ``mount_x_m`` copied
        from the scan.

    Examples
    --------
    >>> a = np.deg2rad([-95.0, -3.0, 2.0, 4.0, 95.0])
    >>> r = np.array([1.0, np.nan, 0.8, 0.6, -1.0])
    >>> scan = LaserScan(r, a, np.zeros(5, bool), 0.02, 4.0)
    >>> s = sectorize(scan, 20, np.deg2rad(200.0))
    >>> s.distances_m[[0, 9, 10, 19]], s.valid[[0, 9, 10, 19]]
    (array([1. , 4. , 0.6, 4. ]), array([ True, False,  True, False]))
    >>> round(float(np.rad2deg(s.bearings_rad[10])), 6)
    4.0
    """
    check_scan(scan, n_sectors, fov_rad)
    r = np.ascontiguousarray(scan.ranges_m, dtype=np.float64).reshape(-1)
    a = np.ascontiguousarray(scan.angles_rad, dtype=np.float64).reshape(-1)
    d, b, v = sectorize_kernel(r, a, float(scan.range_min_m), float(scan.range_max_m),
                                int(n_sectors), float(fov_rad))
    return SectorScan(d, b, v, float(scan.range_max_m), float(scan.mount_x_m))


def sectorize_reference(
    scan: LaserScan, n_sectors: int = 20, fov_rad: float = np.deg2rad(200.0)
) -> SectorScan:
    """Plain numpy reference of :func:`sectorize` (used in tests); same result.

    >>> a = np.deg2rad([-95.0, 2.0, 4.0])
    >>> scan = LaserScan(np.array([1.0, 0.8, 0.6]), a, np.zeros(3, bool), 0.02, 4.0)
    >>> float(sectorize_reference(scan).distances_m[10])
    0.6
    """
    check_scan(scan, n_sectors, fov_rad)
    r = np.asarray(scan.ranges_m, dtype=float).reshape(-1)
    a = np.asarray(scan.angles_rad, dtype=float).reshape(-1)
    width = fov_rad / n_sectors
    centres = -fov_rad / 2.0 + (np.arange(n_sectors) + 0.5) * width
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(r) & np.isfinite(a) & (r > 0.0) & (r >= max(scan.range_min_m, 0.0))
    aw = np.mod(np.where(ok, a, 0.0) + np.pi, 2.0 * np.pi) - np.pi
    u = (aw + fov_rad / 2.0) / width
    ok &= (u >= -1e-9) & (u <= n_sectors + 1e-9)
    idx = np.clip(np.floor(u), 0, n_sectors - 1).astype(np.intp)
    rr = np.minimum(np.where(ok, r, np.inf), scan.range_max_m)
    rr[~ok] = np.inf
    d = np.full(n_sectors, np.inf)
    bearing = centres.copy()
    for j in range(n_sectors):
        sel = np.flatnonzero(ok & (idx == j))
        if sel.size:
            k = sel[np.argmin(rr[sel])]  # first of equal minima, as the kernel
            d[j] = rr[k]
            bearing[j] = aw[k]
    valid = np.isfinite(d)
    d[~valid] = scan.range_max_m
    b64 = np.asarray(bearing, dtype=np.float64)
    return SectorScan(d, b64, valid, float(scan.range_max_m), float(scan.mount_x_m))
