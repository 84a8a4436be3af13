"""Moving obstacles from the laser alone: detect, cluster, track, predict.

Every scan goes through five stages (all positions in the world frame, metres):

1. **Points.** The valid returns ``(P, 2)`` of the scan, placed with the robot's own pose
   estimate and the laser mount (``mount_x_m`` ahead of the reference point). Returns beyond
   ``max_range_m`` are ignored.
2. **Static or not.** With a static map (:class:`ftnav.world.grid.Grid`), a point within
   ``map_match_m`` of an occupied cell is static and dropped; every other point may belong to
   a moving obstacle. Without a map, a short-memory local map decides: a rolling grid of
   ``memory_resolution_m`` around the robot counts, per cell, how many scans saw the cell free
   (a beam passed through it, stopping ``free_margin_m`` short of its return). A point in a
   cell seen free by at least ``min_free_views`` scans, the last of them within ``memory_s``,
   and so were all cells within ``evidence_cells`` of it, lies where space was empty: evidence
   of motion. A static obstacle is never seen through, so the cells behind its surface are
   never free and its points carry no such evidence (a beam grazing the surface frees the
   cells it cuts, which is why the neighbourhood must be free too).
3. **Clusters.** Euclidean clustering with a gap threshold (points closer than
   ``cluster_gap_m`` are connected; the clusters are the connected components). A cluster
   with fewer than ``min_cluster_points`` points, wider than ``max_cluster_radius_m`` (walls,
   large static structure), or cut by the laser's range limit or the edge of its field of view
   (a partial view whose centre slides with the robot), or partly hidden behind a nearer return
   on a neighbouring beam (``occlusion_gap_m``: the same sliding) is dropped. Its centre is the centroid
   pushed away from the sensor by ``centre_offset_fraction`` of its half extent (a circle of
   radius ``r`` seen from one side has its visible points' centroid about ``pi r / 4`` in front
   of its centre); its radius is the
   largest distance from that centre to a point (at least ``min_radius_m``).
4. **Association.** Clusters are assigned to the tracks' predicted positions by the Hungarian
   method (:func:`scipy.optimize.linear_sum_assignment`) on the Euclidean distance, gated at
   ``gate_m``. An unassigned cluster starts a tentative track only when it may be moving (no
   map: at least ``min_dynamic_fraction`` and ``min_dynamic_points`` of its points carry
   evidence of motion; with a map:
   always, since it is not in the map).
5. **Kalman filter.** Each track is a constant-velocity filter on ``[x, y, vx, vy]``; the
   process noise is the continuous white-acceleration model with spectral density
   ``accel_psd_m2ps3`` (``Q = q [[dt^3/3, dt^2/2], [dt^2/2, dt]]`` per axis); the measurement
   is the cluster centre with standard deviation ``meas_std_m``. A track is confirmed after
   ``n_confirm`` updates and deleted after ``max_misses`` scans in a row without a cluster
   (tentative tracks after their first miss).

:meth:`Tracker.predict` extrapolates the confirmed tracks whose speed exceeds
``moving_speed_mps`` (and have travelled ``min_travel_m``; without a map, their cluster
showed motion within the last ``evidence_memory_scans`` scans): a ``(T, M, 3)`` array of
``[x_m, y_m, radius_m]`` at times ``(k + 1) dt_s``, ``k = 0 .. T-1``, after the last scan. This is the only source of
moving-obstacle information for a navigator: nothing here reads the simulated world.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ftnav.errors import InputError
from ftnav.geometry import wrap_to_pi
from ftnav.sensors.types import LaserScan
from ftnav.world.grid import Grid

__all__ = [
    "TrackerConfig",
    "Track",
    "Tracker",
    "cluster_points",
    "cluster_points_ref",
    "scan_points_world",
    "update_free_memory",
    "update_free_memory_ref",
]

_SRC = "tracker"


@dataclass(frozen=True, slots=True)
class TrackerConfig:
    """Parameters of the laser tracker (module docstring; SI units in the names).

    Attributes
    ----------
    max_range_m : float
        Returns farther than this from the sensor are ignored (m); also the free-space trace's
        reach.
    cluster_gap_m : float
        Points closer than this are in one cluster (m).
    min_cluster_points : int
        Smaller clusters are noise.
    max_cluster_radius_m : float
        Clusters with a larger half extent are static structure (m).
    min_radius_m : float
        Lower bound of a track's radius (m).
    centre_offset_fraction : float
        The centre is the centroid pushed this fraction of the half extent away from the sensor.
    map_match_m : float
        With a static map: points within this distance of an occupied cell are static (m).
    memory_resolution_m, memory_s : float
        Cell side of the short-memory local map (m) and how long free-space views count (s).
    free_margin_m : float
        Each beam marks cells free up to this short of its return, or of the laser's range
        when it has none (m).
    range_edge_m : float
        A cluster cut by the range limit (a point within this of it, next to a beam without
        return) or by the edge of the field of view is partial: its centre slides as the robot
        moves, so it is ignored (m).
    min_free_views : int
        Scans that must have seen a cell free for a return in it to count as motion.
    evidence_cells : int
        A return shows motion only when every cell within this many cells of its own was seen
        free (the free region eroded by a square of ``2 k + 1`` cells): a beam that grazes a
        static surface frees the cells it cuts, never the ones behind the surface.
    min_dynamic_fraction : float
        Without a map: fraction of a cluster's points that must show motion to start a track.
    min_dynamic_points : int
        Without a map: and at least this many of its points.
    gate_m : float
        Largest distance between a track's predicted position and its cluster (m).
    meas_std_m : float
        Standard deviation of the cluster centre as a measurement (m).
    accel_psd_m2ps3 : float
        Spectral density of the white acceleration (m^2/s^3).
    init_speed_std_mps : float
        Prior standard deviation of a new track's velocity (m/s).
    n_confirm : int
        Updates before a track is confirmed.
    max_misses : int
        Scans in a row without a cluster before a confirmed track is deleted.
    moving_speed_mps : float
        Confirmed tracks faster than this are predicted (m/s)...
    max_speed_mps : float
        ... up to this speed: a faster one is a fragment of static structure (m/s) ...
    min_travel_m : float
        ... once they are this far from where they were born (a static obstacle's track
        jitters about one spot) (m).
    radius_smoothing : float
        Weight of the newest cluster radius in the track's running radius, in (0, 1].
    occlusion_gap_m : float
        A cluster whose end point's neighbouring beam returns more than this much closer is
        partly hidden behind a nearer object (m): as the robot moves the visible part, and so
        the centre, slides along the hidden obstacle, so it is ignored like a cut cluster.
    evidence_memory_scans : int
        Without a map, a confirmed track is predicted only while one of its clusters of the
        last this many scans showed motion (as a birth must): a static obstacle's track never
        does, even when its centre slides.
    coast_unseen_s : float
        Out-of-view coasting (s); 0 (the default): off. When > 0, a confirmed track that
        :meth:`Tracker.moving_tracks` would predict is *not missed* on a scan that could not
        have seen it: its predicted disc is not wholly inside the field of view (two beam
        steps in from its edges), or its near side is beyond ``max_range_m - range_edge_m``,
        or a beam across it returns more than ``cluster_gap_m`` short of its near side
        (hidden), or a beam across it returns inside the disc (something is there: the
        obstacle's points joined a static obstacle's cluster, or its cluster was dropped as
        cut or partly hidden; only beams that pass the disc's far side see the place empty).
        It coasts at constant velocity, stays predicted (its motion evidence does
        not age while unseen) and is deleted ``coast_unseen_s`` after its last cluster. A scan
        that sees the place empty counts a miss as before. Without it an obstacle that came
        round into the laser's blind sector (the paper robot's 200-degree laser) was forgotten
        1 s later while it kept coming.
    keep_cut_moving : bool
        False (the default): every cluster cut by the range limit or the field of view's edge,
        or partly hidden, is dropped. True: such a cluster is kept when at least half of its
        points (and ``min_dynamic_points``) show motion: a static surface's points never do,
        so its sliding partial view still makes no track, while an obstacle half out of view
        (an obstacle 0.5 m beside the paper robot reaches the edge of its 200-degree view) or
        half behind a box stays tracked; its centre is biased towards the visible part.
    associate_moving_only : bool
        False (the default): a track may take any cluster within ``gate_m``. True: only a
        cluster that shows motion (as a birth must; always with a static map): a track whose
        obstacle slid behind a static box was otherwise captured by the box's cluster, sat
        on it at zero speed and took the obstacle's own cluster when it came out.
    reconfirm_s : float
        Quick re-confirmation (s); 0 (the default): off. When > 0, a moving track that is
        deleted is remembered this long; a cluster that starts a track (it shows motion)
        within ``gate_m`` of where the remembered track would be now (constant velocity) takes
        over its velocity, covariance, radius and birth place and is confirmed at once, so it is
        predicted on its first scan instead of after ``n_confirm`` scans and ``min_travel_m``.
        Without it an obstacle whose track was lost next to a static box came back as a
        prediction 0.5 s before it hit the robot.
    predict_sigma_k : float
        Velocity-aware inflation (0, the default: off): :meth:`Tracker.predict` adds
        ``k sigma(t)`` to each predicted radius, ``sigma(t)^2`` the largest eigenvalue of the
        position covariance propagated ``t`` ahead by the constant-velocity model (so it grows
        with the velocity's uncertainty, the prediction time and the time a coasting track has
        gone unseen), at most ``max_inflation_m``.
    max_inflation_m : float
        Cap of that inflation (m).
    range_noise_std_m : float
        The laser's range noise (m), when known (a navigator passes its laser's). A static
        surface's returns scatter by it about the surface, some into cells other beams saw
        free: the evidence neighbourhood grows to at least ``3 sigma`` (``evidence_cells`` at
        least ``ceil(3 sigma / memory_resolution_m)``), and with a map ``map_match_m`` to at least
        ``3 sigma``. At 0.005 m (the default laser) nothing changes; at 0.02-0.05 m, without it,
        static worlds showed confirmed "moving" tracks on most scans.
    """

    max_range_m: float = 6.0
    cluster_gap_m: float = 0.15
    min_cluster_points: int = 3
    max_cluster_radius_m: float = 0.5
    min_radius_m: float = 0.05
    centre_offset_fraction: float = 0.785
    map_match_m: float = 0.1
    memory_resolution_m: float = 0.05
    memory_s: float = 10.0
    free_margin_m: float = 0.1
    range_edge_m: float = 0.3
    min_free_views: int = 5
    evidence_cells: int = 1
    min_dynamic_fraction: float = 0.1
    min_dynamic_points: int = 2
    gate_m: float = 0.5
    meas_std_m: float = 0.03
    accel_psd_m2ps3: float = 0.05
    init_speed_std_mps: float = 0.5
    n_confirm: int = 4
    max_misses: int = 10
    moving_speed_mps: float = 0.03
    max_speed_mps: float = 1.5
    min_travel_m: float = 0.1
    radius_smoothing: float = 0.3
    occlusion_gap_m: float = 0.3
    evidence_memory_scans: int = 10
    range_noise_std_m: float = 0.0
    coast_unseen_s: float = 0.0
    keep_cut_moving: bool = False
    associate_moving_only: bool = False
    reconfirm_s: float = 0.0
    predict_sigma_k: float = 0.0
    max_inflation_m: float = 0.3

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                continue
            if not np.isfinite(v):
                raise InputError(_SRC, f.name, f"must be finite, got {v}")
        positive = ("max_range_m", "cluster_gap_m", "max_cluster_radius_m", "min_radius_m",
                    "memory_resolution_m", "memory_s", "gate_m", "meas_std_m", "accel_psd_m2ps3",
                    "init_speed_std_mps", "radius_smoothing", "max_speed_mps")
        for name in positive:
            if not getattr(self, name) > 0:
                raise InputError(_SRC, name, f"must be > 0, got {getattr(self, name)}")
        for name in ("centre_offset_fraction", "map_match_m", "free_margin_m", "range_edge_m",
                     "moving_speed_mps", "evidence_cells", "min_travel_m", "range_noise_std_m",
                     "occlusion_gap_m", "coast_unseen_s", "reconfirm_s", "predict_sigma_k", "max_inflation_m"):
            if getattr(self, name) < 0:
                raise InputError(_SRC, name, f"must be >= 0, got {getattr(self, name)}")
        for name in ("min_cluster_points", "min_free_views", "min_dynamic_points", "n_confirm",
                     "max_misses", "evidence_memory_scans"):
            if int(getattr(self, name)) < 1:
                raise InputError(_SRC, name, f"must be an integer >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.min_dynamic_fraction <= 1.0:
            raise InputError(_SRC, "min_dynamic_fraction", "must be in [0, 1]")
        if self.radius_smoothing > 1.0:
            raise InputError(_SRC, "radius_smoothing", "must be in (0, 1]")


@dataclass(frozen=True, slots=True)
class Track:
    """A snapshot of one track: ``state`` ``[x_m, y_m, vx_mps, vy_mps]`` ``(4,)`` in the world
    frame at the last scan, its covariance ``(4, 4)``, radius (m), life counters and the
    distance from where it was born (m)."""

    track_id: int
    state: NDArray[np.float64]
    covariance: NDArray[np.float64]
    radius_m: float
    hits: int
    misses: int
    confirmed: bool
    travel_m: float = 0.0

    @property
    def speed_mps(self) -> float:
        return float(np.hypot(self.state[2], self.state[3]))


# --------------------------------------------------------------------------- numerics


def scan_points_world(scan: LaserScan, pose: ArrayLike, max_range_m: float = np.inf
                      ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """World positions ``(P, 2)`` (m) of the scan's valid returns and their beam indices ``(P,)``.

    A return is valid when its range is finite, ``>= range_min_m``, not ``no_return``, and at
    most ``min(range_max_m, max_range_m)``. ``pose`` is the robot's ``[x, y, theta]``; the
    sensor sits ``scan.mount_x_m`` ahead of it.

    >>> s = LaserScan(np.array([1.0, np.nan, 4.0]), np.array([0.0, 0.5, 1.0]),
    ...               np.array([False, False, True]), 0.02, 4.0, mount_x_m=0.1)
    >>> xy, idx = scan_points_world(s, [1.0, 2.0, np.pi / 2])
    >>> xy.round(3).tolist(), idx.tolist()
    ([[1.0, 3.1]], [0])
    """
    r = np.asarray(scan.ranges_m, dtype=float).ravel()
    a = np.asarray(scan.angles_rad, dtype=float).ravel()
    nr = np.asarray(scan.no_return, dtype=bool).ravel()
    p = np.asarray(pose, dtype=float).ravel()
    if a.shape != r.shape or nr.shape != r.shape or p.shape != (3,):
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    with np.errstate(invalid="ignore"):
        ok = (np.isfinite(r) & np.isfinite(a) & (r >= max(float(scan.range_min_m), 0.0)) & ~nr
              & (r <= min(float(scan.range_max_m), float(max_range_m))))
    idx = np.flatnonzero(ok)
    mx = float(scan.mount_x_m) if np.isfinite(scan.mount_x_m) else 0.0
    sx, sy = p[0] + mx * np.cos(p[2]), p[1] + mx * np.sin(p[2])
    ang = p[2] + a[idx]
    xy = np.column_stack([sx + r[idx] * np.cos(ang), sy + r[idx] * np.sin(ang)])
    return xy, idx.astype(np.int64)


@njit(cache=True)
def _cluster_kernel(px, py, gap):  # pragma: no cover - compiled
    """Union-find over all pairs closer than ``gap``; labels numbered by first occurrence."""
    n = px.shape[0]
    parent = np.arange(n)
    g2 = gap * gap
    for i in range(n):
        for j in range(i + 1, n):
            dx = px[i] - px[j]
            dy = py[i] - py[j]
            if dx * dx + dy * dy <= g2:
                a = i
                while parent[a] != a:
                    a = parent[a]
                b = j
                while parent[b] != b:
                    b = parent[b]
                if a != b:
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b
                # path compression of both starts
                k = i
                while parent[k] != k:
                    nxt = parent[k]
                    parent[k] = min(a, b)
                    k = nxt
                k = j
                while parent[k] != k:
                    nxt = parent[k]
                    parent[k] = min(a, b)
                    k = nxt
    labels = np.empty(n, dtype=np.int64)
    root_label = np.full(n, -1, dtype=np.int64)
    count = 0
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        if root_label[r] < 0:
            root_label[r] = count
            count += 1
        labels[i] = root_label[r]
    return labels


def cluster_points(points_xy_m: ArrayLike, gap_m: float) -> NDArray[np.int64]:
    """Euclidean clustering: labels ``(P,)`` of the connected components of the graph that joins
    points at most ``gap_m`` apart, numbered ``0, 1, ...`` in order of their first point.
    Numba kernel (all pairs, union-find); reference: :func:`cluster_points_ref`.

    >>> cluster_points([[0, 0], [0.1, 0], [1, 1], [0.2, 0.05]], 0.15).tolist()
    [0, 0, 1, 0]
    """
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    if p.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(_cluster_kernel(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                                      float(gap_m)), dtype=np.int64)


def cluster_points_ref(points_xy_m: ArrayLike, gap_m: float) -> NDArray[np.int64]:
    """Reference of :func:`cluster_points`: a k-d tree's pairs within ``gap_m`` and scipy's
    connected components, renumbered by first occurrence.

    >>> cluster_points_ref([[0, 0], [0.1, 0], [1, 1], [0.2, 0.05]], 0.15).tolist()
    [0, 0, 1, 0]
    """
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    n = p.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(p).query_pairs(float(gap_m), output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(g, directed=False)
    _, first = np.unique(lab, return_index=True)
    order = np.argsort(first, kind="stable")
    remap = np.empty(order.size, dtype=np.int64)
    remap[order] = np.arange(order.size)
    return remap[lab]


@njit(cache=True)
def _free_memory_kernel(n_free, t_free, stamp, scan_id, t_s, ox, oy, res, sx, sy,
                        dir_x, dir_y, free_len):  # pragma: no cover - compiled
    """See :func:`update_free_memory`; updates the arrays in place."""
    h, w = n_free.shape
    step = 0.5 * res
    for b in range(dir_x.shape[0]):
        n = int(np.ceil(free_len[b] / step))
        for j in range(n):
            s = j * step
            if s >= free_len[b]:
                break
            ix = int(np.floor((sx + s * dir_x[b] - ox) / res))
            iy = int(np.floor((sy + s * dir_y[b] - oy) / res))
            if ix < 0 or iy < 0 or ix >= w or iy >= h:
                continue
            if stamp[iy, ix] != scan_id:
                stamp[iy, ix] = scan_id
                n_free[iy, ix] += 1
                t_free[iy, ix] = t_s


def update_free_memory(n_free: NDArray[np.int32], t_free: NDArray[np.float64],
                       stamp: NDArray[np.int64], scan_id: int, t_s: float,
                       origin_xy_m: tuple[float, float], resolution_m: float,
                       sensor_xy_m: tuple[float, float], dir_xy: NDArray[np.float64],
                       free_len_m: NDArray[np.float64]) -> None:
    """Update the free-space memory in place with one scan (numba kernel).

    ``n_free``, ``t_free``, ``stamp`` are ``(H, W)``: how many scans saw the cell free, the time
    of the last of them (s), and the id of that scan (so one scan counts once per cell). Each
    beam ``b`` (unit direction ``dir_xy[b]``, ``(B, 2)``) marks free the cells of its samples
    ``s = j res / 2 < free_len_m[b]`` from ``sensor_xy_m``. Reference:
    :func:`update_free_memory_ref`.

    >>> nf = np.zeros((1, 10), np.int32); tf = np.full((1, 10), -np.inf); st = np.zeros((1, 10), np.int64)
    >>> update_free_memory(nf, tf, st, 1, 0.0, (0.0, 0.0), 0.1, (0.05, 0.05), np.array([[1.0, 0.0]]),
    ...                    np.array([0.5]))
    >>> nf.tolist()
    [[1, 1, 1, 1, 1, 1, 0, 0, 0, 0]]
    """
    d = np.asarray(dir_xy, dtype=float).reshape(-1, 2)
    _free_memory_kernel(n_free, t_free, stamp, np.int64(scan_id), float(t_s),
                        float(origin_xy_m[0]), float(origin_xy_m[1]), float(resolution_m),
                        float(sensor_xy_m[0]), float(sensor_xy_m[1]),
                        np.ascontiguousarray(d[:, 0]), np.ascontiguousarray(d[:, 1]),
                        np.ascontiguousarray(np.asarray(free_len_m, dtype=float).ravel()))


def update_free_memory_ref(n_free: NDArray[np.int32], t_free: NDArray[np.float64],
                           stamp: NDArray[np.int64], scan_id: int, t_s: float,
                           origin_xy_m: tuple[float, float], resolution_m: float,
                           sensor_xy_m: tuple[float, float], dir_xy: NDArray[np.float64],
                           free_len_m: NDArray[np.float64]) -> None:
    """Plain numpy reference of :func:`update_free_memory` (same samples, vectorised)."""
    h, w = n_free.shape
    res = float(resolution_m)
    step = 0.5 * res
    d = np.asarray(dir_xy, dtype=float).reshape(-1, 2)
    L = np.asarray(free_len_m, dtype=float).ravel()
    n = np.ceil(L / step).astype(np.int64) if L.size else np.zeros(0, np.int64)
    beam = np.repeat(np.arange(L.size), np.maximum(n, 0))
    start = np.concatenate([[0], np.cumsum(np.maximum(n, 0))[:-1]]) if L.size else np.zeros(0, np.int64)
    j = np.arange(beam.size) - np.repeat(start, np.maximum(n, 0))
    s = j * step
    keep = s < L[beam]
    beam, s = beam[keep], s[keep]
    ix = np.floor((sensor_xy_m[0] + s * d[beam, 0] - origin_xy_m[0]) / res).astype(np.int64)
    iy = np.floor((sensor_xy_m[1] + s * d[beam, 1] - origin_xy_m[1]) / res).astype(np.int64)
    ok = (ix >= 0) & (iy >= 0) & (ix < w) & (iy < h)
    cells = np.unique(iy[ok] * w + ix[ok])
    cy, cx = cells // w, cells % w
    new = stamp[cy, cx] != scan_id
    cy, cx = cy[new], cx[new]
    stamp[cy, cx] = scan_id
    n_free[cy, cx] += 1
    t_free[cy, cx] = t_s


def _occupied(grid: Grid) -> NDArray[np.bool_]:
    d = np.asarray(grid.data)
    if d.dtype == bool:
        return d
    if np.issubdtype(d.dtype, np.integer):
        return d >= 65  # ROS OccupancyGrid: 100 occupied (map_server's default threshold 0.65)
    return d > 0.0  # log-odds


# --------------------------------------------------------------------------- tracker


class Tracker:
    """Laser tracker of moving obstacles (module docstring).

    ``static_map`` is an optional :class:`~ftnav.world.grid.Grid` of the static world; without
    it the tracker keeps its own short-memory local map. Feed every scan to :meth:`update`,
    read :meth:`predict` (or :attr:`tracks`).

    >>> tr = Tracker()
    >>> scan = LaserScan(np.full(5, 4.0), np.linspace(-1, 1, 5), np.ones(5, bool), 0.02, 4.0)
    >>> tr.update(0.0, np.zeros(3), scan)
    >>> tr.predict(10, 0.1).shape
    (10, 0, 3)
    """

    def __init__(self, config: TrackerConfig | None = None, static_map: Grid | None = None) -> None:
        self.config = config if config is not None else TrackerConfig()
        self.static_map = static_map
        self.reset()

    def reset(self) -> None:
        """Forget every track and the local map."""
        cfg = self.config
        self.t_s_: float | None = None
        self.next_id_ = 0
        self.x_: list[NDArray[np.float64]] = []  # (4,) states
        self.P_: list[NDArray[np.float64]] = []  # (4, 4) covariances
        self.radius_: list[float] = []
        self.hits_: list[int] = []
        self.misses_: list[int] = []
        self.ids_: list[int] = []
        self.born_: list[NDArray[np.float64]] = []  # (2,) birth positions
        self.evidence_scan_: list[int] = []  # the last scan whose cluster showed motion
        self.last_hit_t_: list[float] = []  # time of the last cluster (s)
        # deleted moving tracks (reconfirm_s): (time of deletion, state, covariance, radius, birth, id)
        self.lost_: list[tuple[float, NDArray[np.float64], NDArray[np.float64], float, NDArray[np.float64], int]] = []
        self.n_scans_ = 0
        self.last_clusters_: NDArray[np.float64] = np.zeros((0, 3))
        self.map_dist_: NDArray[np.float64] | None = None
        if self.static_map is not None:
            occ = _occupied(self.static_map)
            # distance (m) from each cell centre to the nearest occupied cell centre
            self.map_dist_ = ndimage.distance_transform_edt(~occ) * self.static_map.resolution_m
        self.mem_res_ = float(cfg.memory_resolution_m)
        self.evidence_cells_ = max(int(cfg.evidence_cells),
                                   int(np.ceil(3.0 * cfg.range_noise_std_m / self.mem_res_ - 1e-9)))
        side = int(np.ceil(2.0 * (cfg.max_range_m + 2.0) / self.mem_res_))
        self.mem_n_ = side
        self.n_free_ = np.zeros((side, side), np.int32)
        self.t_free_ = np.full((side, side), -np.inf)
        self.stamp_ = np.zeros((side, side), np.int64)
        self.mem_origin_: tuple[float, float] | None = None

    # -- local map ---------------------------------------------------------------------------
    def _recentre(self, sxy: NDArray[np.float64]) -> None:
        """Keep the rolling grid centred on the sensor within 1 m (shift by whole cells)."""
        res, n = self.mem_res_, self.mem_n_
        want = (float(np.floor(sxy[0] / res) - n // 2) * res, float(np.floor(sxy[1] / res) - n // 2) * res)
        if self.mem_origin_ is None:
            self.mem_origin_ = want
            return
        cx = self.mem_origin_[0] + 0.5 * n * res
        cy = self.mem_origin_[1] + 0.5 * n * res
        if max(abs(sxy[0] - cx), abs(sxy[1] - cy)) <= 1.0:
            return
        dx = int(round((want[0] - self.mem_origin_[0]) / res))
        dy = int(round((want[1] - self.mem_origin_[1]) / res))
        for name, fill in (("n_free_", 0), ("t_free_", -np.inf), ("stamp_", 0)):
            old = getattr(self, name)
            new = np.full_like(old, fill)
            # new[iy, ix] = old[iy + dy, ix + dx] where both are inside
            ys, yd = max(0, dy), max(0, -dy)
            xs, xd = max(0, dx), max(0, -dx)
            hh, ww = n - abs(dy), n - abs(dx)
            if hh > 0 and ww > 0:
                new[yd:yd + hh, xd:xd + ww] = old[ys:ys + hh, xs:xs + ww]
            setattr(self, name, new)
        self.mem_origin_ = (self.mem_origin_[0] + dx * res, self.mem_origin_[1] + dy * res)

    def _memory_cells(self, xy: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        """The free-space memory's cell ``(ix, iy)`` of each point ``(P, 2)`` (m, world frame) and
        whether it lies in the rolling grid (``ok``)."""
        assert self.mem_origin_ is not None
        res, n = self.mem_res_, self.mem_n_
        ix = np.floor((xy[:, 0] - self.mem_origin_[0]) / res).astype(np.int64)
        iy = np.floor((xy[:, 1] - self.mem_origin_[1]) / res).astype(np.int64)
        return ix, iy, (ix >= 0) & (iy >= 0) & (ix < n) & (iy < n)

    def seen_free(self, xy_m: ArrayLike) -> NDArray[np.bool_]:
        """``(N,)`` True where the free-space memory counted the cell of each point ``(N, 2)``
        (m, world frame) free on at least ``min_free_views`` scans (of any age still in its
        rolling grid): space something moved into, not a standing obstacle's inside. All False
        before the first scan."""
        xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
        out = np.zeros(len(xy), dtype=bool)
        if self.mem_origin_ is None:
            return out
        ix, iy, ok = self._memory_cells(xy)
        out[ok] = self.n_free_[iy[ok], ix[ok]] >= self.config.min_free_views
        return out

    def _moving_evidence(self, xy: NDArray[np.float64], t_s: float) -> NDArray[np.bool_]:
        """(P,) True where a point lies in space recently seen free (before this scan)."""
        cfg = self.config
        n = self.mem_n_
        ix, iy, ok = self._memory_cells(xy)
        k = self.evidence_cells_
        out = ok.copy()
        # the whole neighbourhood must have been free (the free region eroded by a square);
        # evaluated at the points' cells only, a cell outside the grid counts as not free
        for dy in range(-k, k + 1):
            for dx in range(-k, k + 1):
                jx, jy = ix + dx, iy + dy
                inside = (jx >= 0) & (jy >= 0) & (jx < n) & (jy < n)
                jx, jy = np.where(inside, jx, 0), np.where(inside, jy, 0)
                out &= inside & (self.n_free_[jy, jx] >= cfg.min_free_views) \
                    & (t_s - self.t_free_[jy, jx] <= cfg.memory_s)
        return out

    def _static_by_map(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        assert self.static_map is not None and self.map_dist_ is not None
        ix, iy, ok = self.static_map.world_to_cell(xy)
        out = np.zeros(xy.shape[0], dtype=bool)
        out[ok] = self.map_dist_[iy[ok], ix[ok]] <= max(self.config.map_match_m,
                                                         3.0 * self.config.range_noise_std_m)
        return out

    # -- filter ------------------------------------------------------------------------------
    def _F_Q(self, dt: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        q = self.config.accel_psd_m2ps3
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        Q = np.zeros((4, 4))
        Q[0, 0] = Q[1, 1] = q * dt**3 / 3.0
        Q[2, 2] = Q[3, 3] = q * dt
        Q[0, 2] = Q[2, 0] = Q[1, 3] = Q[3, 1] = q * dt**2 / 2.0
        return F, Q

    def _clusters(self, xy: NDArray[np.float64], sensor: NDArray[np.float64],
                  labels: NDArray[np.int64], cut: NDArray[np.bool_], ev: NDArray[np.bool_] | None = None,
                  ) -> list[tuple[NDArray[np.float64], float, NDArray[np.int64]]]:
        """(centre (2,), radius, member indices) of each kept cluster; ``cut`` ``(P,)`` marks
        points at the range limit or the edge of the field of view; ``ev`` ``(P,)`` the points'
        motion evidence (``keep_cut_moving``)."""
        cfg = self.config
        out: list[tuple[NDArray[np.float64], float, NDArray[np.int64]]] = []
        if labels.size == 0:
            return out
        order = np.argsort(labels, kind="stable")
        counts = np.bincount(labels)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        n_cut = np.bincount(labels, weights=cut.astype(float), minlength=counts.size)
        ok = n_cut == 0
        if cfg.keep_cut_moving and ev is not None and self.static_map is None:
            n_ev = np.bincount(labels, weights=ev.astype(float), minlength=counts.size)
            ok |= (n_ev >= 0.5 * counts) & (n_ev >= cfg.min_dynamic_points)
        for c in np.flatnonzero((counts >= cfg.min_cluster_points) & ok):
            members = order[starts[c]:starts[c] + counts[c]]
            p = xy[members]
            mean = p.mean(axis=0)
            half = float(np.max(np.hypot(*(p - mean).T)))
            if half > cfg.max_cluster_radius_m:
                continue
            u = mean - sensor
            nu = float(np.hypot(*u))
            centre = mean + (u / nu if nu > 0 else 0.0) * cfg.centre_offset_fraction * half
            radius = max(cfg.min_radius_m, float(np.max(np.hypot(*(p - centre).T))))
            out.append((centre, radius, members))
        return out

    def update(self, t_s: float, pose: ArrayLike, scan: LaserScan | None) -> None:
        """Take one scan at time ``t_s`` (s) seen from ``pose`` ``[x_m, y_m, theta_rad]``, the
        robot's own estimate. A missing scan or pose only advances the tracks in time."""
        cfg = self.config
        t = float(t_s)
        pose = np.asarray(pose, dtype=float).ravel()
        dt = 0.0 if self.t_s_ is None else max(0.0, t - self.t_s_)
        self.t_s_ = t
        F, Q = self._F_Q(dt)
        for i in range(len(self.x_)):  # predict every track to now
            self.x_[i] = F @ self.x_[i]
            self.P_[i] = F @ self.P_[i] @ F.T + Q
        if scan is None or pose.shape != (3,) or not np.all(np.isfinite(pose)):
            self._miss_all(set())
            return
        self.n_scans_ += 1
        xy, beams = scan_points_world(scan, pose, cfg.max_range_m)
        mx = float(scan.mount_x_m) if np.isfinite(scan.mount_x_m) else 0.0
        sensor = pose[:2] + mx * np.array([np.cos(pose[2]), np.sin(pose[2])])
        self._recentre(sensor)
        if self.static_map is not None:
            keep = ~self._static_by_map(xy)
            maybe_moving = np.ones(xy.shape[0], dtype=bool)
        else:
            keep = np.ones(xy.shape[0], dtype=bool)
            maybe_moving = self._moving_evidence(xy, t)
        self._update_memory(scan, pose, sensor, t)
        kept = np.flatnonzero(keep)
        labels = cluster_points(xy[kept], cfg.cluster_gap_m)
        cut = self._cut_points(scan, beams)
        clusters = self._clusters(xy[kept], sensor, labels, cut[kept], maybe_moving[kept])
        self.last_clusters_ = (np.array([[c[0][0], c[0][1], c[1]] for c in clusters])
                               if clusters else np.zeros((0, 3)))
        # association: Hungarian on the Euclidean distance, gated
        assigned_tracks: set[int] = set()
        used = np.zeros(len(clusters), dtype=bool)
        if self.x_ and clusters:
            pred = np.array([x[:2] for x in self.x_])
            meas = np.array([c[0] for c in clusters])
            cost = np.hypot(pred[:, None, 0] - meas[None, :, 0], pred[:, None, 1] - meas[None, :, 1])
            big = 1e6
            if cfg.associate_moving_only:
                still = np.array([not self._shows_motion(maybe_moving[kept[c[2]]]) for c in clusters])
                cost[:, still] = big
            rows, cols = linear_sum_assignment(np.where(cost <= cfg.gate_m, cost, big))
            for i, j in zip(rows, cols, strict=True):
                if cost[i, j] > cfg.gate_m:
                    continue
                self._correct(int(i), clusters[j][0], clusters[j][1])
                if self._shows_motion(maybe_moving[kept[clusters[j][2]]]):
                    self.evidence_scan_[int(i)] = self.n_scans_
                assigned_tracks.add(int(i))
                used[j] = True
        coasting = self._coasting(scan, pose, sensor, assigned_tracks) if cfg.coast_unseen_s > 0 else set()
        self._miss_all(assigned_tracks, coasting)
        # births
        for j, (centre, radius, members) in enumerate(clusters):
            if used[j] or not self._shows_motion(maybe_moving[kept[members]]):
                continue
            self._birth(centre, radius)

    def _shows_motion(self, ev: NDArray[np.bool_]) -> bool:
        """Whether a cluster whose points' motion evidence is ``ev`` ``(n,)`` may be moving
        (always with a static map: it is not in the map)."""
        cfg = self.config
        if self.static_map is not None:
            return True
        return bool(ev.size and float(np.mean(ev)) >= cfg.min_dynamic_fraction
                    and int(np.count_nonzero(ev)) >= cfg.min_dynamic_points)

    def _cut_points(self, scan: LaserScan, beams: NDArray[np.int64]) -> NDArray[np.bool_]:
        """(P,) True for returns next to a beam without return (or beyond ``max_range_m``) while
        within ``range_edge_m`` of that limit, and for the first and last beam of a scan that
        does not cover the full circle."""
        cfg = self.config
        r = np.asarray(scan.ranges_m, dtype=float).ravel()
        a = np.asarray(scan.angles_rad, dtype=float).ravel()
        nr = np.asarray(scan.no_return, dtype=bool).ravel()
        n = r.size
        limit = min(float(scan.range_max_m), cfg.max_range_m)
        with np.errstate(invalid="ignore"):
            far = nr | ~np.isfinite(r) | (r > limit)
        full = n > 1 and float(np.ptp(a)) >= 2.0 * np.pi * (1.0 - 1.5 / n)
        b = beams
        left = np.where(b > 0, b - 1, n - 1 if full else b)
        right = np.where(b < n - 1, b + 1, 0 if full else b)
        cut = (far[left] | far[right]) & (r[b] > limit - cfg.range_edge_m)
        # partly hidden behind a nearer return on either side
        with np.errstate(invalid="ignore"):
            near = np.where(far | ~np.isfinite(r), np.inf, r)
        cut |= (near[left] < r[b] - cfg.occlusion_gap_m) | (near[right] < r[b] - cfg.occlusion_gap_m)
        if not full:
            cut |= (b == 0) | (b == n - 1)
        return cut

    def _update_memory(self, scan: LaserScan, pose: NDArray[np.float64], sensor: NDArray[np.float64],
                       t: float) -> None:
        cfg = self.config
        r = np.asarray(scan.ranges_m, dtype=float).ravel()
        a = np.asarray(scan.angles_rad, dtype=float).ravel()
        nr = np.asarray(scan.no_return, dtype=bool).ravel()
        if a.shape != r.shape or nr.shape != r.shape:
            return
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(r) & np.isfinite(a) & (r >= max(float(scan.range_min_m), 0.0))
        # a beam without return says nothing about the range just beyond range_max either,
        # so it stops free_margin_m short of range_max like a return would
        end = np.where(nr, float(scan.range_max_m), np.where(valid, r, 0.0))
        reach = np.minimum(end - cfg.free_margin_m, cfg.max_range_m - cfg.free_margin_m)
        free_len = np.where(valid, np.maximum(reach, 0.0), 0.0)
        ang = pose[2] + np.where(np.isfinite(a), a, 0.0)
        dirs = np.column_stack([np.cos(ang), np.sin(ang)])
        assert self.mem_origin_ is not None
        update_free_memory(self.n_free_, self.t_free_, self.stamp_, self.n_scans_, t, self.mem_origin_,
                           self.mem_res_, (float(sensor[0]), float(sensor[1])), dirs, free_len)

    def _correct(self, i: int, z: NDArray[np.float64], radius: float) -> None:
        cfg = self.config
        H = np.zeros((2, 4))
        H[0, 0] = H[1, 1] = 1.0
        R = np.eye(2) * cfg.meas_std_m**2
        x, P = self.x_[i], self.P_[i]
        S = H @ P @ H.T + R
        K = P @ H.T @ np.linalg.inv(S)
        self.x_[i] = x + K @ (z - H @ x)
        IKH = np.eye(4) - K @ H
        self.P_[i] = IKH @ P @ IKH.T + K @ R @ K.T  # Joseph form: stays symmetric positive
        a = cfg.radius_smoothing
        self.radius_[i] = (1.0 - a) * self.radius_[i] + a * radius
        self.hits_[i] += 1
        self.misses_[i] = 0
        self.last_hit_t_[i] = float(self.t_s_) if self.t_s_ is not None else 0.0

    def _coasting(self, scan: LaserScan, pose: NDArray[np.float64], sensor: NDArray[np.float64],
                  assigned: set[int]) -> set[int]:
        """Indices of the unassigned tracks that coast on this scan (``coast_unseen_s``): moving
        ones that the scan could not have seen."""
        cfg = self.config
        moving = {tr.track_id for tr in self.moving_tracks()}
        cand = [i for i in range(len(self.x_)) if i not in assigned and self.ids_[i] in moving]
        if not cand:
            return set()
        r = np.asarray(scan.ranges_m, dtype=float).ravel()
        a = np.asarray(scan.angles_rad, dtype=float).ravel()
        nr = np.asarray(scan.no_return, dtype=bool).ravel()
        if r.size < 2 or a.shape != r.shape or nr.shape != r.shape:
            return set(cand)
        step = float(np.max(np.abs(np.diff(a))))
        full = float(np.ptp(a)) >= 2.0 * np.pi * (1.0 - 1.5 / r.size)
        lo, hi = float(np.min(a)), float(np.max(a))
        limit = min(float(scan.range_max_m), cfg.max_range_m) - cfg.range_edge_m
        with np.errstate(invalid="ignore"):
            rng = np.where(nr | ~np.isfinite(r), np.inf, r)
        out: set[int] = set()
        for i in cand:
            d = self.x_[i][:2] - sensor
            dist = float(np.hypot(*d))
            rad = float(self.radius_[i])
            if dist <= rad or dist - rad > limit:
                out.add(i)
                continue
            b = float(wrap_to_pi(float(np.arctan2(d[1], d[0])) - pose[2]))
            half = float(np.arcsin(min(1.0, rad / dist)))
            if not full and (b - half < lo + 2.0 * step or b + half > hi - 2.0 * step):
                out.add(i)  # not wholly in view
                continue
            span = np.abs(wrap_to_pi(a - b)) <= half
            if np.any(rng[span] <= dist + rad):
                out.add(i)  # behind a nearer return, or something is there (merged, cut)
        return out

    def _miss_all(self, assigned: set[int], coasting: set[int] | frozenset[int] = frozenset()) -> None:
        cfg = self.config
        keep = []
        t = float(self.t_s_) if self.t_s_ is not None else 0.0
        # tracks that moved (their motion evidence may have aged while they were missed)
        moving = ({tr.track_id for tr in self.tracks if tr.confirmed and tr.travel_m >= cfg.min_travel_m
                   and cfg.moving_speed_mps < tr.speed_mps <= cfg.max_speed_mps}
                  if cfg.reconfirm_s > 0 else set())
        for i in range(len(self.x_)):
            if i in coasting:
                self.evidence_scan_[i] += 1  # motion evidence does not age while unseen
                keep.append(t - self.last_hit_t_[i] <= cfg.coast_unseen_s)
                continue
            if i not in assigned:
                self.misses_[i] += 1
            confirmed = self.hits_[i] >= cfg.n_confirm
            limit = cfg.max_misses if confirmed else 1
            keep.append(self.misses_[i] < limit or (i in assigned))
        if cfg.reconfirm_s > 0:
            self.lost_ = [rec for rec in self.lost_ if t - rec[0] <= cfg.reconfirm_s]
            for i, k in enumerate(keep):
                if not k and self.ids_[i] in moving:
                    self.lost_.append((t, self.x_[i].copy(), self.P_[i].copy(), float(self.radius_[i]),
                                       self.born_[i].copy(), int(self.ids_[i])))
        for name in ("x_", "P_", "radius_", "hits_", "misses_", "ids_", "born_", "evidence_scan_",
                     "last_hit_t_"):
            lst = getattr(self, name)
            setattr(self, name, [v for v, k in zip(lst, keep, strict=True) if k])

    def _birth(self, z: NDArray[np.float64], radius: float) -> None:
        cfg = self.config
        t = float(self.t_s_) if self.t_s_ is not None else 0.0
        if cfg.reconfirm_s > 0 and self.lost_:
            best, best_d = -1, np.inf
            for k, (t0, x0, _, _, _, _) in enumerate(self.lost_):
                d = float(np.hypot(*(x0[:2] + (t - t0) * x0[2:] - z[:2])))
                if t - t0 <= cfg.reconfirm_s and d <= cfg.gate_m and d < best_d:
                    best, best_d = k, d
            if best >= 0:  # the remembered track again: confirmed at once, its velocity kept
                t0, x0, P0, r0, born0, id0 = self.lost_.pop(best)
                P = np.array(P0, dtype=float)
                P[:2, :] = 0.0
                P[:, :2] = 0.0
                P[0, 0] = P[1, 1] = cfg.meas_std_m**2
                self.x_.append(np.array([z[0], z[1], x0[2], x0[3]]))
                self.P_.append(P)
                self.radius_.append(float(max(r0, radius)))
                self.hits_.append(int(cfg.n_confirm))
                self.misses_.append(0)
                self.ids_.append(id0)
                self.born_.append(born0)
                self.evidence_scan_.append(self.n_scans_)
                self.last_hit_t_.append(t)
                return
        self.x_.append(np.array([z[0], z[1], 0.0, 0.0]))
        self.P_.append(np.diag([cfg.meas_std_m**2, cfg.meas_std_m**2,
                                cfg.init_speed_std_mps**2, cfg.init_speed_std_mps**2]))
        self.radius_.append(float(radius))
        self.hits_.append(1)
        self.misses_.append(0)
        self.ids_.append(self.next_id_)
        self.born_.append(np.array(z[:2], dtype=float))
        self.evidence_scan_.append(self.n_scans_)
        self.last_hit_t_.append(float(self.t_s_) if self.t_s_ is not None else 0.0)
        self.next_id_ += 1

    # -- output ------------------------------------------------------------------------------
    @property
    def tracks(self) -> list[Track]:
        """Every live track (tentative and confirmed), oldest first."""
        n = self.config.n_confirm
        return [Track(self.ids_[i], self.x_[i].copy(), self.P_[i].copy(), float(self.radius_[i]),
                      int(self.hits_[i]), int(self.misses_[i]), self.hits_[i] >= n,
                      float(np.hypot(*(self.x_[i][:2] - self.born_[i]))))
                for i in range(len(self.x_))]

    def moving_tracks(self) -> list[Track]:
        """Confirmed tracks with a speed in ``(moving_speed_mps, max_speed_mps]`` that have
        travelled ``min_travel_m`` since birth and (without a map) showed motion within the
        last ``evidence_memory_scans`` scans: the ones :meth:`predict` returns."""
        c = self.config
        recent = {self.ids_[i] for i in range(len(self.x_))
                  if self.n_scans_ - self.evidence_scan_[i] < c.evidence_memory_scans}
        return [tr for tr in self.tracks if tr.confirmed and c.moving_speed_mps < tr.speed_mps
                <= c.max_speed_mps and tr.travel_m >= c.min_travel_m and tr.track_id in recent]

    def predict(self, horizon_steps: int, dt_s: float) -> NDArray[np.float64]:
        """Predicted ``[x_m, y_m, radius_m]`` of the moving tracks, ``(T, M, 3)``, world frame.

        Row ``k`` is at ``(k + 1) dt_s`` seconds after the last scan (constant velocity);
        ``M`` is the number of :meth:`moving_tracks` (0 gives a ``(T, 0, 3)`` array).
        """
        T = int(horizon_steps)
        if T < 0 or not (np.isfinite(dt_s) and dt_s > 0):
            raise InputError(_SRC, "predict", f"needs horizon_steps >= 0 and dt_s > 0, got {horizon_steps}, {dt_s}")
        mov = self.moving_tracks()
        out = np.zeros((T, len(mov), 3))
        if not mov:
            return out
        tk = (np.arange(T) + 1.0) * float(dt_s)
        s = np.array([tr.state for tr in mov])  # (M, 4)
        out[:, :, 0] = s[None, :, 0] + tk[:, None] * s[None, :, 2]
        out[:, :, 1] = s[None, :, 1] + tk[:, None] * s[None, :, 3]
        out[:, :, 2] = np.array([tr.radius_m for tr in mov])[None, :]
        k = self.config.predict_sigma_k
        if k > 0:
            for m, tr in enumerate(mov):
                P = tr.covariance
                for j, tj in enumerate(tk):  # position covariance t ahead: F P F^T (Q left out)
                    pxx = P[0, 0] + 2 * tj * P[0, 2] + tj * tj * P[2, 2]
                    pyy = P[1, 1] + 2 * tj * P[1, 3] + tj * tj * P[3, 3]
                    pxy = P[0, 1] + tj * (P[0, 3] + P[2, 1]) + tj * tj * P[2, 3]
                    lam = 0.5 * (pxx + pyy) + float(np.sqrt(0.25 * (pxx - pyy) ** 2 + pxy * pxy))
                    out[j, m, 2] += min(k * float(np.sqrt(max(lam, 0.0))), self.config.max_inflation_m)
        return out

    def telemetry(self) -> dict[str, Any]:
        """Counts for logging: live, confirmed and moving tracks, clusters of the last scan."""
        tr = self.tracks
        return {"n_tracks": len(tr), "n_confirmed": sum(t.confirmed for t in tr),
                "n_moving": len(self.moving_tracks()), "n_clusters": int(self.last_clusters_.shape[0])}
