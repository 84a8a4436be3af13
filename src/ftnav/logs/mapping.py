"""Occupancy mapping over a log: the log-odds mapper of :mod:`ftnav.perception.occupancy`
driven by the log's scans at given poses (``(N, 3)``, one per scan)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.io.robotlog import RobotLog
from ftnav.perception.occupancy import OccupancyConfig, OccupancyMapper

__all__ = ["map_bounds", "build_map", "DEFAULT_MAP_RANGE_M"]

#: Returns beyond this are not used as hits by default.
DEFAULT_MAP_RANGE_M = 80.0
#: Rays clear free space up to this distance (m); farther returns only mark their end cell.
DEFAULT_FREE_RANGE_M = 12.0
#: A return's ray clears free space only up to this far short of it (m): rays that graze a wall
#: would otherwise clear its near face, the walls end up behind the returns, and a scan matched
#: to the map lands ahead of its own pose (Freiburg 079: +0.036 m along the heading, measured).
DEFAULT_FREE_STOP_M = 0.1
#: A cell returned at least this many times (in as many scans) is occupied whatever the rays
#: that crossed it say.
DEFAULT_MIN_HITS = 2


def map_bounds(log: RobotLog, poses: NDArray[np.float64], resolution_m: float,
               max_range_m: float, margin_m: float = 1.0) -> tuple[tuple[int, int], tuple[float, float]]:
    """Shape ``(H, W)`` and origin of a grid holding every hit point within ``max_range_m``."""
    lo = np.array([np.inf, np.inf])
    hi = -lo
    for k in range(0, log.n_scans, max(1, log.n_scans // 400)):
        pts = log.hit_points(k, max_range_m)
        c, s = np.cos(poses[k, 2]), np.sin(poses[k, 2])
        w = np.column_stack([poses[k, 0] + c * pts[:, 0] - s * pts[:, 1],
                             poses[k, 1] + s * pts[:, 0] + c * pts[:, 1]]) if pts.size else poses[k:k + 1, :2]
        lo = np.minimum(lo, w.min(axis=0))
        hi = np.maximum(hi, w.max(axis=0))
    lo = np.minimum(lo, poses[:, :2].min(axis=0)) - margin_m
    hi = np.maximum(hi, poses[:, :2].max(axis=0)) + margin_m
    shape = (int(np.ceil((hi[1] - lo[1]) / resolution_m)), int(np.ceil((hi[0] - lo[0]) / resolution_m)))
    if shape[0] * shape[1] > 60_000_000:
        raise InputError(log.path, "resolution", f"map of {shape} cells is too large; use a coarser resolution")
    return shape, (float(lo[0]), float(lo[1]))


def build_map(log: RobotLog, poses: NDArray[np.float64], *, resolution_m: float = 0.05,
              max_range_m: float = DEFAULT_MAP_RANGE_M, clear_range_m: float | None = None,
              free_range_m: float | None = DEFAULT_FREE_RANGE_M,
              free_stop_m: float = DEFAULT_FREE_STOP_M,
              min_hits: int | None = DEFAULT_MIN_HITS,
              config: OccupancyConfig | None = None,
              every: int = 1, progress: Callable[[int], None] | None = None) -> OccupancyMapper:
    """Fuse every ``every``-th scan at ``poses`` ``(N, 3)`` into a new log-odds map sized to fit.

    Returns shorter than ``max_range_m`` (and the laser's maximum) are hits; no-return beams
    clear the cells up to ``clear_range_m`` when it is given, else they are not used. A return
    beyond ``free_range_m`` clears the cells only up to ``free_range_m`` and marks its end cell
    occupied (once per scan): long rays graze walls at shallow angles and would otherwise erase
    them (the long corridors of ACES lose their walls). Every hit's ray stops clearing
    ``free_stop_m`` short of its return, for the same reason at the scale of one wall's face.

    >>> from ftnav.logs.synthetic import synthetic_log
    >>> log = synthetic_log(n_scans=5)
    >>> m = build_map(log, log.ref_pose)
    >>> bool(m.occupied_grid().data.sum() > 50)
    True
    """
    p = np.asarray(poses, dtype=float)
    if p.shape != (log.n_scans, 3):
        raise InputError(log.path, "poses", f"need ({log.n_scans}, 3), got {p.shape}")
    if not (np.isfinite(free_stop_m) and free_stop_m >= 0):
        raise InputError(log.path, "free_stop_m", f"must be >= 0, got {free_stop_m}")
    rmax = min(float(max_range_m), log.laser.range_max_m)
    ok = np.all(np.isfinite(p), axis=1)
    shape, origin = map_bounds(log, np.where(ok[:, None], p, p[ok][0]), resolution_m, rmax)
    m = OccupancyMapper(config or OccupancyConfig(), shape, resolution_m, origin)
    cfg = m.config
    h, w = m.shape
    flat = m.logodds_.reshape(-1)
    hits = np.zeros(flat.shape[0], dtype=np.int32)
    for k in range(0, log.n_scans, every):
        if ok[k]:
            a, r, hit = log.scan_rays(k, rmax, clear_range_m)
            mx, my, _ = log.laser.mount
            c, s = np.cos(p[k, 2]), np.sin(p[k, 2])
            sx, sy = p[k, 0] + c * mx - s * my, p[k, 1] + s * mx + c * my
            # hits mark their end cell (once per scan); their rays clear free space only up to
            # free_stop_m short of the return and at most to free_range_m
            ex = sx + r[hit] * np.cos(p[k, 2] + a[hit])
            ey = sy + r[hit] * np.sin(p[k, 2] + a[hit])
            rf = r.copy()
            rf[hit] = np.maximum(r[hit] - free_stop_m, 0.0)
            if free_range_m is not None:
                rf[hit] = np.minimum(rf[hit], free_range_m)
            m.update_rays([sx, sy, p[k, 2]], a, rf, np.zeros_like(hit), 0.0)
            ix = np.floor((ex - m.origin_xy_m[0]) / m.resolution_m).astype(np.int64)
            iy = np.floor((ey - m.origin_xy_m[1]) / m.resolution_m).astype(np.int64)
            inb = (ix >= 0) & (iy >= 0) & (ix < w) & (iy < h)
            cells = np.unique(iy[inb] * w + ix[inb])
            flat[cells] = np.minimum(flat[cells] + cfg.l_occ, cfg.l_max)
            hits[cells] += 1
        if progress is not None:
            progress(1)
    if min_hits is not None:
        flat[hits >= min_hits] = cfg.l_max
    return m
