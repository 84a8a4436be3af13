"""Log-odds occupancy mapping from the depth row (the thesis' Kinect, section 4.1) and the laser.

Model (inverse sensor model with per-scan fusion, as OctoMap does): a beam from the sensor at
``s`` along world angle ``a`` with range ``r`` visits the cells of the segment ``s -> s + r u``
(exact grid traversal, :func:`ftnav.sensors.raycast_grid.ray_cells_kernel`):

* a *hit* (a valid return inside the range): every visited cell but the last gets ``l_free``,
  the last one (the end cell, the one containing the return) gets ``l_occ``. The end point is
  taken ``hit_epsilon_cells`` beyond the range so that a return lying exactly on a cell face
  (what a grid ray caster reports) marks the cell behind the face;
* a *clear* (laser ``no_return`` or a reading at ``range_max``): every cell up to ``range_max``
  gets ``l_free`` and nothing is marked;
* an *invalid* reading (depth 0 — the Kinect's "no data", not an obstacle at 0 —, NaN, inf,
  negative, below ``range_min``) is skipped.

Within one scan a cell is updated once: ``l_occ`` if any beam ends in it, else ``l_free`` if any
beam crosses it, so the result does not depend on the beam density (640 depth columns cross
the cells near the sensor hundreds of times). Values are clamped to ``[l_min, l_max]``.

Depth: the Kinect reports depth along the optical axis, so the range of column ``c`` at bearing
``alpha_c`` (:attr:`ftnav.sensors.types.DepthConfig.angles_rad`, thesis eq. 4.1) is
``depth / cos(alpha_c)`` (thesis: ``P = (d, d tan alpha)`` in the sensor frame).

Pictures: :func:`logodds_to_ros` gives ROS ``OccupancyGrid`` values (-1 unknown, 0 free,
100 occupied; p > ``occupied_thresh`` occupied, p < ``free_thresh`` free), which
:func:`ftnav.world.rosmap.save_ros_map` writes as a map_server map;
:func:`logodds_to_thesis_image` gives the thesis' 0 black occupied / 100 grey unknown / 255 white
free. Both keep the grid convention (row 0 = bottom row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import InputError
from ftnav.sensors.raycast_grid import cells_along_ray, ray_cells_kernel
from ftnav.sensors.types import DepthRow, LaserScan
from ftnav.world.grid import Grid

__all__ = [
    "OccupancyConfig",
    "OccupancyMapper",
    "depth_row_rays",
    "laser_scan_rays",
    "update_logodds",
    "logodds_to_ros",
    "logodds_to_thesis_image",
]

_FILE = "OccupancyConfig"
_Rays = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]


def _logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


@dataclass(frozen=True, slots=True)
class OccupancyConfig:
    """Inverse sensor model and thresholds (probabilities; log-odds derived once).

    Attributes
    ----------
    p_hit, p_miss : float
        Occupancy probability of the end cell of a hit, of a crossed cell.
    p_min, p_max : float
        Clamping bounds of the cell probability (keep the map able to change: a dynamic
        obstacle flips a cell clamped at ``p_min`` after a few hits).
    occupied_thresh, free_thresh : float
        ``p > occupied_thresh`` reads occupied, ``p < free_thresh`` free, else unknown.
    hit_epsilon_cells : float
        How far beyond the return the end point is taken (cells), see the module docstring.
    """

    p_hit: float = 0.7
    p_miss: float = 0.3
    p_min: float = 0.12
    p_max: float = 0.97
    occupied_thresh: float = 0.65
    free_thresh: float = 0.35
    hit_epsilon_cells: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("p_hit", "p_miss", "p_min", "p_max", "occupied_thresh", "free_thresh"):
            v = getattr(self, name)
            if not (0.0 < v < 1.0):
                raise InputError(_FILE, name, f"must be a probability in (0, 1), got {v}")
        if not self.p_hit > 0.5:
            raise InputError(_FILE, "p_hit", f"must be > 0.5, got {self.p_hit}")
        if not self.p_miss < 0.5:
            raise InputError(_FILE, "p_miss", f"must be < 0.5, got {self.p_miss}")
        if not self.p_min < 0.5 < self.p_max:
            raise InputError(_FILE, "p_min", "need p_min < 0.5 < p_max")
        if not self.free_thresh <= 0.5 <= self.occupied_thresh:
            raise InputError(_FILE, "free_thresh", "need free_thresh <= 0.5 <= occupied_thresh")
        if not (0.0 <= self.hit_epsilon_cells < 0.5):
            raise InputError(_FILE, "hit_epsilon_cells", "must be in [0, 0.5)")

    @property
    def l_occ(self) -> float:
        return _logit(self.p_hit)

    @property
    def l_free(self) -> float:
        return _logit(self.p_miss)

    @property
    def l_min(self) -> float:
        return _logit(self.p_min)

    @property
    def l_max(self) -> float:
        return _logit(self.p_max)


# ---------------------------------------------------------------------------- readings -> rays


def depth_row_rays(row: DepthRow) -> _Rays:
    """Robot-frame bearings ``(K,)`` (rad), ranges ``(K,)`` (m) and hit flags ``(K,)`` of the
    valid columns of a depth row (0 / non-finite / out-of-range columns dropped).

    >>> a = np.deg2rad([0.0, 60.0, 10.0])
    >>> row = DepthRow(np.array([2.0, 1.0, 0.0]), a, 0.5, 6.0)
    >>> ang, rng_m, hit = depth_row_rays(row)
    >>> np.rad2deg(ang).round(6).tolist(), rng_m.round(6).tolist(), hit.tolist()
    ([0.0, 60.0], [2.0, 2.0], [True, True])
    """
    d = np.asarray(row.depth_m, dtype=float)
    a = np.asarray(row.angles_rad, dtype=float)
    if d.shape != a.shape or d.ndim != 1:
        raise InputError("DepthRow", "depth_m", f"shape {d.shape} != angles {a.shape}")
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(d) & (d > 0.0) & (d >= row.range_min_m) & (d <= row.range_max_m)
        ok &= np.abs(a) < 0.5 * np.pi
    r = d[ok] / np.cos(a[ok])
    return a[ok], r, np.ones(r.shape, dtype=bool)


def laser_scan_rays(scan: LaserScan) -> _Rays:
    """Bearings, ranges and hit flags ``(K,)`` of the usable beams of a laser scan.

    No-return beams and readings at or beyond ``range_max`` become clears to ``range_max``
    (``hit`` False); NaN, inf, negative and below-``range_min`` readings are dropped.

    >>> s = LaserScan(np.array([1.0, 4.0, np.nan, -1.0, 0.01]), np.zeros(5),
    ...               np.array([False, True, False, False, False]), 0.02, 4.0)
    >>> a, r, hit = laser_scan_rays(s)
    >>> r.tolist(), hit.tolist()
    ([1.0, 4.0], [True, False])
    """
    r = np.asarray(scan.ranges_m, dtype=float)
    a = np.asarray(scan.angles_rad, dtype=float)
    nr = np.asarray(scan.no_return, dtype=bool)
    if not (r.shape == a.shape == nr.shape) or r.ndim != 1:
        raise InputError("LaserScan", "ranges_m", "ranges, angles and no_return differ in shape")
    with np.errstate(invalid="ignore"):
        clear = nr | (r >= scan.range_max_m)  # a NaN with no_return set still clears
        ok = clear | (np.isfinite(r) & (r >= scan.range_min_m))
    rr = np.where(clear, scan.range_max_m, r)
    return a[ok], rr[ok], ~clear[ok]


# ---------------------------------------------------------------------------------- kernels


@njit(cache=True)
def _update_kernel(flat, h, w, res, x0, y0, sx, sy, ca, sa, ranges, hit, l_free, l_occ,
                   l_min, l_max, eps, marks, touched, buf_ix, buf_iy):
    gx = (sx - x0) / res
    gy = (sy - y0) / res
    n = 0
    for i in range(ranges.shape[0]):
        tlen = ranges[i] / res
        if hit[i]:
            tlen += eps
        k, reached = ray_cells_kernel(h, w, gx, gy, ca[i], sa[i], tlen, buf_ix, buf_iy)
        mark_end = hit[i] and reached and k > 0
        nfree = k - 1 if mark_end else k
        for j in range(nfree):
            idx = buf_iy[j] * w + buf_ix[j]
            if marks[idx] == 0:
                marks[idx] = 1
                touched[n] = idx
                n += 1
        if mark_end:
            idx = buf_iy[k - 1] * w + buf_ix[k - 1]
            if marks[idx] == 0:
                touched[n] = idx
                n += 1
            marks[idx] = 2
    for j in range(n):
        idx = touched[j]
        v = flat[idx] + (l_occ if marks[idx] == 2 else l_free)
        flat[idx] = min(max(v, l_min), l_max)
        marks[idx] = 0
    return n


def _sensor_rays(pose: ArrayLike, mount_x_m: float, angles_rad: NDArray[np.float64]):
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError("OccupancyMapper", "pose", f"must be 3 finite numbers, got {pose!r}")
    sx = p[0] + mount_x_m * math.cos(p[2])
    sy = p[1] + mount_x_m * math.sin(p[2])
    a = p[2] + angles_rad
    return sx, sy, np.cos(a), np.sin(a)


def update_logodds(
    logodds: NDArray[np.float64],
    resolution_m: float,
    origin_xy_m: ArrayLike,
    pose: ArrayLike,
    angles_rad: ArrayLike,
    ranges_m: ArrayLike,
    hit: ArrayLike,
    config: OccupancyConfig,
    mount_x_m: float = 0.0,
    *,
    _scratch: tuple[NDArray, NDArray, NDArray, NDArray] | None = None,
) -> int:
    """Fuse one scan into ``logodds`` ``(H, W)`` (float64, C-contiguous) **in place**.

    ``pose`` ``(3,)`` is the robot pose, the sensor sits ``mount_x_m`` ahead of it;
    ``angles_rad``, ``ranges_m``, ``hit`` ``(K,)`` are robot-frame bearings, ranges (m) and
    hit flags of valid beams (see :func:`depth_row_rays`, :func:`laser_scan_rays`). Returns the
    number of cells updated.

    >>> L = np.zeros((1, 5))
    >>> update_logodds(L, 1.0, (0.0, 0.0), [0.5, 0.5, 0.0], [0.0], [3.0], [True], OccupancyConfig())
    4
    >>> (L > 0).tolist(), (L < 0).tolist()
    ([[False, False, False, True, False]], [[True, True, True, False, False]])
    """
    if not (isinstance(logodds, np.ndarray) and logodds.dtype == np.float64
            and logodds.ndim == 2 and logodds.flags.c_contiguous):
        raise InputError("update_logodds", "logodds", "must be a C-contiguous (H, W) float64 array")
    h, w = logodds.shape
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    r = np.asarray(ranges_m, dtype=float).reshape(-1)
    hh = np.asarray(hit, dtype=bool).reshape(-1)
    if not (a.shape == r.shape == hh.shape):
        raise InputError("update_logodds", "ranges_m", "angles, ranges and hit differ in shape")
    if r.size and not (np.all(np.isfinite(r)) and np.all(r >= 0)):
        raise InputError("update_logodds", "ranges_m", "must be finite and >= 0 (filter first)")
    org = np.asarray(origin_xy_m, dtype=float).reshape(2)
    sx, sy, ca, sa = _sensor_rays(pose, mount_x_m, a)
    if _scratch is None:
        _scratch = _make_scratch(h, w)
    marks, touched, bix, biy = _scratch
    return int(_update_kernel(logodds.reshape(-1), h, w, float(resolution_m), float(org[0]),
                              float(org[1]), sx, sy, ca, sa, r, hh, config.l_free, config.l_occ,
                              config.l_min, config.l_max, config.hit_epsilon_cells,
                              marks, touched, bix, biy))


def _make_scratch(h: int, w: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    return (np.zeros(h * w, dtype=np.uint8), np.empty(h * w, dtype=np.int64),
            np.empty(h + w + 2, dtype=np.int64), np.empty(h + w + 2, dtype=np.int64))


def update_logodds_reference(
    logodds: NDArray[np.float64],
    resolution_m: float,
    origin_xy_m: ArrayLike,
    pose: ArrayLike,
    angles_rad: ArrayLike,
    ranges_m: ArrayLike,
    hit: ArrayLike,
    config: OccupancyConfig,
    mount_x_m: float = 0.0,
) -> NDArray[np.float64]:
    """Plain-Python reference of :func:`update_logodds`; returns the updated copy."""
    out = np.array(logodds, dtype=float, copy=True)
    h, w = out.shape
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    sx, sy, ca, sa = _sensor_rays(pose, mount_x_m, a)
    free: set[tuple[int, int]] = set()
    occ: set[tuple[int, int]] = set()
    for i, (r, is_hit) in enumerate(zip(np.asarray(ranges_m, float), np.asarray(hit, bool),
                                        strict=True)):
        length = r + (config.hit_epsilon_cells * resolution_m if is_hit else 0.0)
        end = (sx + length * ca[i], sy + length * sa[i])
        ix, iy, reached = cells_along_ray(resolution_m, origin_xy_m, (h, w), (sx, sy), end)
        cells = list(zip(iy.tolist(), ix.tolist(), strict=True))
        if is_hit and reached and cells:
            occ.add(cells[-1])
            cells = cells[:-1]
        free.update(cells)
    for c in free - occ:
        out[c] = min(max(out[c] + config.l_free, config.l_min), config.l_max)
    for c in occ:
        out[c] = min(max(out[c] + config.l_occ, config.l_min), config.l_max)
    return out


def logodds_to_ros(logodds: ArrayLike, config: OccupancyConfig) -> NDArray[np.int8]:
    """ROS OccupancyGrid values ``(H, W)`` int8: 100 occupied, 0 free, -1 unknown.

    >>> logodds_to_ros(np.array([[2.0, 0.0, -2.0]]), OccupancyConfig()).tolist()
    [[100, -1, 0]]
    """
    L = np.asarray(logodds, dtype=float)
    out = np.full(L.shape, -1, dtype=np.int8)
    out[L > _logit(config.occupied_thresh)] = 100
    out[L < _logit(config.free_thresh)] = 0
    return out


def logodds_to_thesis_image(logodds: ArrayLike, config: OccupancyConfig) -> NDArray[np.uint8]:
    """The thesis' picture ``(H, W)`` uint8: 0 black occupied, 100 grey unknown, 255 white free.

    >>> logodds_to_thesis_image(np.array([[2.0, 0.0, -2.0]]), OccupancyConfig()).tolist()
    [[0, 100, 255]]
    """
    ros = logodds_to_ros(logodds, config)
    return np.where(ros == 100, 0, np.where(ros == 0, 255, 100)).astype(np.uint8)


# ------------------------------------------------------------------------------------ state


class OccupancyMapper:
    """A log-odds occupancy grid (thin state around :func:`update_logodds`).

    Parameters
    ----------
    config : OccupancyConfig
    shape : (H, W)
        Cells along y, along x.
    resolution_m : float
        Cell side (m).
    origin_xy_m : (2,)
        Lower-left corner of cell (0, 0) (m), Nav2 convention.

    Attributes
    ----------
    logodds_ : (H, W) float64
        The map (0 = never observed). ``version_`` counts updates (for caches keyed on it).

    Examples
    --------
    >>> m = OccupancyMapper(OccupancyConfig(), (20, 20), 0.1, (-1.0, -1.0))
    >>> s = LaserScan(np.array([0.55]), np.array([0.0]), np.array([False]), 0.02, 4.0)
    >>> m.update_scan([0.0, 0.05, 0.0], s)
    6
    >>> m.to_thesis_image()[10, 10:17].tolist()
    [255, 255, 255, 255, 255, 0, 100]
    """

    def __init__(self, config: OccupancyConfig, shape: tuple[int, int], resolution_m: float,
                 origin_xy_m: tuple[float, float] = (0.0, 0.0)) -> None:
        h, w = (int(v) for v in shape)
        if h < 1 or w < 1:
            raise InputError("OccupancyMapper", "shape", f"must be positive, got {shape}")
        if not (np.isfinite(resolution_m) and resolution_m > 0):
            raise InputError("OccupancyMapper", "resolution_m", f"must be > 0, got {resolution_m}")
        self.config = config
        self.resolution_m = float(resolution_m)
        self.origin_xy_m = (float(origin_xy_m[0]), float(origin_xy_m[1]))
        self.logodds_ = np.zeros((h, w))
        self.version_ = 0
        self._scratch = _make_scratch(h, w)

    @classmethod
    def like(cls, grid: Grid, config: OccupancyConfig | None = None) -> OccupancyMapper:
        """An empty mapper with the geometry of ``grid``."""
        return cls(config or OccupancyConfig(), grid.shape, grid.resolution_m, grid.origin_xy_m)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.logodds_.shape[0]), int(self.logodds_.shape[1]))

    def reset(self) -> None:
        """Forget everything (all cells unknown)."""
        self.logodds_[:] = 0.0
        self.version_ += 1

    def update_rays(self, pose: ArrayLike, angles_rad: ArrayLike, ranges_m: ArrayLike,
                    hit: ArrayLike, mount_x_m: float = 0.0) -> int:
        """Fuse valid beams (robot-frame bearings, ranges, hit flags, each ``(K,)``)."""
        n = update_logodds(self.logodds_, self.resolution_m, self.origin_xy_m, pose, angles_rad,
                           ranges_m, hit, self.config, mount_x_m, _scratch=self._scratch)
        self.version_ += 1
        return n

    def update_depth(self, pose: ArrayLike, row: DepthRow) -> int:
        """Fuse a depth row seen from robot ``pose`` ``(3,)``; returns the cells updated."""
        a, r, hit = depth_row_rays(row)
        return self.update_rays(pose, a, r, hit, row.mount_x_m)

    def update_scan(self, pose: ArrayLike, scan: LaserScan) -> int:
        """Fuse a laser scan seen from robot ``pose`` ``(3,)``; returns the cells updated."""
        a, r, hit = laser_scan_rays(scan)
        return self.update_rays(pose, a, r, hit, scan.mount_x_m)

    def seed_from(self, known: Grid) -> None:
        """Start from a known map (sampled at this map's cell centres): its occupied cells at
        twice the occupied log-odds, its free cells at twice the free log-odds, the rest left.
        ``known`` is bool (True = occupied) or ROS ``int8`` (>= 50 occupied, 0..49 free)."""
        h, w = self.shape
        yy, xx = np.mgrid[0:h, 0:w]
        c = np.column_stack([self.origin_xy_m[0] + (xx.ravel() + 0.5) * self.resolution_m,
                             self.origin_xy_m[1] + (yy.ravel() + 0.5) * self.resolution_m])
        ix, iy, ok = known.world_to_cell(c)
        d = np.asarray(known.data)
        occ = np.zeros(h * w, dtype=bool)
        free = np.zeros(h * w, dtype=bool)
        vals = d[iy[ok], ix[ok]]
        if d.dtype == np.bool_:
            occ[ok], free[ok] = vals, ~vals
        else:
            occ[ok], free[ok] = vals >= 50, (vals >= 0) & (vals < 50)
        L = self.logodds_.reshape(-1)
        L[occ] = 2.0 * self.config.l_occ
        L[free] = 2.0 * self.config.l_free
        self.version_ += 1

    def clear_cells(self, ix: ArrayLike, iy: ArrayLike) -> None:
        """Make cells ``(ix, iy)`` (in bounds) at least as free as one free observation."""
        x = np.asarray(ix, dtype=np.int64)
        y = np.asarray(iy, dtype=np.int64)
        sub = self.logodds_[y, x]
        self.logodds_[y, x] = np.minimum(sub, self.config.l_free)

    def to_ros_int8(self) -> Grid:
        """The map as a ROS-convention ``int8`` :class:`Grid` (-1 / 0 / 100, row 0 = bottom),
        what :func:`ftnav.world.rosmap.save_ros_map` writes."""
        return Grid(logodds_to_ros(self.logodds_, self.config), self.resolution_m,
                    self.origin_xy_m)

    def to_thesis_image(self) -> NDArray[np.uint8]:
        """``(H, W)`` uint8 0 / 100 / 255 (occupied / unknown / free), row 0 = bottom."""
        return logodds_to_thesis_image(self.logodds_, self.config)

    def occupied_grid(self) -> Grid:
        """Bool :class:`Grid` of the cells that read occupied (for the particle filter)."""
        return Grid(self.logodds_ > _logit(self.config.occupied_thresh), self.resolution_m,
                    self.origin_xy_m)

    def probability(self) -> NDArray[np.float64]:
        """Cell occupancy probabilities ``(H, W)``."""
        return 1.0 / (1.0 + np.exp(-self.logodds_))
