"""Costmaps for the grid planner: binarise a ROS occupancy grid, inflate it, add a decaying cost.

The thesis (ch. 4.5-4.6) turns the black/grey/white map into a binary map, counting the grey
(unknown) cells as obstacles, then adds a buffer around every obstacle before A*. Nav2 counts
unknown as free by default (``track_unknown_space: false``); both are available here.

Inflation is exact: a cell is inflated when the Euclidean distance between its centre and the
centre of the nearest occupied cell is ``<= radius_m`` (a disk, not a square kernel). The
comparison allows a relative ``1e-9`` of slack so that a radius of exactly ``k`` cells keeps
cells at distance ``k`` despite decimal-to-binary rounding (0.3 / 0.05 = 5.999999999999999).

The optional cost layer follows Nav2's inflation layer shape: cells within the inscribed
radius cost 1, further cells ``exp(-cost_scaling_factor * (d - inscribed))`` up to
``cost_radius_m`` and 0 beyond (Nav2 scales the same curve to 252).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ftnav.world.grid import Grid

__all__ = [
    "CostmapConfig",
    "binarize",
    "distance_to_obstacles",
    "inflate",
    "inflation_cost",
    "build_costmap",
]

_EPS = 1e-9
# Above this radius (cells) the windowed kernel's O(H W R) work loses to scipy's O(H W) EDT.
_WINDOW_MAX_CELLS = 64
_BITS_MAX_CELLS = 256  # inflation radii (cells) done by the bit-word dilation, beyond: EDT


@dataclass(frozen=True, slots=True)
class CostmapConfig:
    """How a map becomes a planning costmap.

    Attributes
    ----------
    robot_radius_m : float
        Inscribed robot radius (m); the inflation radius is ``robot_radius_m + buffer_m``.
    buffer_m : float
        Extra clearance (m), the thesis' "buffer space".
    unknown_is_obstacle : bool
        True (thesis, default): unknown (-1) cells block; False: they are free (Nav2 default).
    occupied_threshold : int
        A known cell with value ``>= occupied_threshold`` (0..100) is an obstacle.
    cost_radius_m : float
        Radius (m) of the decaying cost layer; 0 disables it.
    cost_scaling_factor : float
        Decay rate of the cost (1/m), Nav2's ``cost_scaling_factor``.
    cost_weight : float
        Multiplies the cost layer before it is handed to A* as ``cell_cost``.
    """

    robot_radius_m: float = 0.2
    buffer_m: float = 0.05
    unknown_is_obstacle: bool = True
    occupied_threshold: int = 65
    cost_radius_m: float = 0.0
    cost_scaling_factor: float = 3.0
    cost_weight: float = 1.0

    def __post_init__(self) -> None:
        for name in ("robot_radius_m", "buffer_m", "cost_radius_m", "cost_scaling_factor"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"CostmapConfig.{name} must be finite and >= 0, got {v}")
        if not 0 < self.occupied_threshold <= 100:
            raise ValueError(f"occupied_threshold must be in 1..100, got {self.occupied_threshold}")
        if not (math.isfinite(self.cost_weight) and self.cost_weight >= 0):
            raise ValueError(f"cost_weight must be finite and >= 0, got {self.cost_weight}")


def binarize(grid: Grid, unknown_is_obstacle: bool = True, occupied_threshold: int = 65) -> Grid:
    """Boolean grid (True = obstacle) from an int8 ROS occupancy grid (-1 unknown, 0..100).

    A boolean grid is returned unchanged.

    >>> g = Grid(np.array([[-1, 0, 100, 70]], dtype=np.int8), 0.05)
    >>> binarize(g).data.tolist(), binarize(g, unknown_is_obstacle=False).data.tolist()
    ([[True, False, True, True]], [[False, False, True, True]])
    """
    d = np.asarray(grid.data)
    if d.dtype == np.bool_:
        return grid
    if not np.issubdtype(d.dtype, np.integer):
        raise ValueError(f"binarize needs an integer occupancy grid, got dtype {d.dtype}")
    occ = d >= occupied_threshold
    unknown = d < 0
    if unknown_is_obstacle:
        occ |= unknown
    return Grid(occ, grid.resolution_m, grid.origin_xy_m, grid.origin_yaw_rad)


@nb.njit(cache=True)
def _row_distance(occ, cap, hd):
    """Fill ``hd[y, x]`` with the distance (cells) along row ``y`` to the nearest occupied
    cell, capped at ``cap`` (both directions; ``hd`` gives the dtype)."""
    H, W = occ.shape
    for y in range(H):
        last = -cap - 1
        for x in range(W):
            if occ[y, x]:
                last = x
            hd[y, x] = min(x - last, cap)
        last = W + cap + 1
        for x in range(W - 1, -1, -1):
            if occ[y, x]:
                last = x
            d = last - x
            if d < hd[y, x]:
                hd[y, x] = d


@nb.njit(cache=True)
def _windowed_d2(occ, R):
    """Exact squared distance (cells^2) to the nearest occupied cell, capped at (R+1)^2."""
    H, W = occ.shape
    cap = R + 1
    hd = np.empty((H, W), dtype=np.int32)
    _row_distance(occ, cap, hd)
    capsq = cap * cap
    out = np.full((H, W), capsq, dtype=np.int32)
    for y in range(H):
        row = out[y]
        for dy in range(-R, R + 1):
            yy = y + dy
            if yy < 0 or yy >= H:
                continue
            src = hd[yy]
            dd = dy * dy
            for x in range(W):
                h = src[x]
                v = h * h + dd
                if v < row[x]:
                    row[x] = v
    return out


@nb.njit(cache=True)
def _shifted_or(dst, src, s):
    """``dst |= src`` moved by ``s`` columns (``s > 0``: toward higher x, ``s < 0``: lower), on
    rows of 64-column words ``(H, n_words)`` uint64 (bit ``b`` of word ``i`` = column
    ``64 i + b``)."""
    H, nw = src.shape
    a = abs(s)
    q = a >> 6
    r = np.uint64(a & 63)
    r_back = np.uint64(64) - r
    for y in range(H):
        for i in range(nw):
            if s > 0:
                j = i - q  # the word that moves into word i
                v = np.uint64(0)
                if j >= 0:
                    v = src[y, j] << r
                    if r != 0 and j >= 1:
                        v |= src[y, j - 1] >> r_back
            else:
                j = i + q
                v = np.uint64(0)
                if j < nw:
                    v = src[y, j] >> r
                    if r != 0 and j + 1 < nw:
                        v |= src[y, j + 1] << r_back
            dst[y, i] |= v


@nb.njit(cache=True)
def _inflate_bits(bits, wdy):
    """Disk dilation on bit rows ``bits`` ``(H, n_words)`` uint64: cell ``(y, x)`` is set when
    some row ``y + dy`` has an obstacle within ``wdy[dy + R]`` columns of ``x``
    (``wdy = floor(sqrt(R^2 - dy^2))``). Each row is dilated horizontally once per width (two
    shifted ORs of the original row per width step), then the rows are ORed vertically: about
    ``3 R + 1`` word operations per 64 cells."""
    H, nw = bits.shape
    R = (len(wdy) - 1) // 2
    horiz = bits.copy()  # the rows dilated by the current width w
    out = np.zeros((H, nw), dtype=np.uint64)
    for w in range(R + 1):
        if w > 0:
            _shifted_or(horiz, bits, w)
            _shifted_or(horiz, bits, -w)
        for dy in range(-R, R + 1):
            if wdy[dy + R] != w:
                continue
            for y in range(max(0, -dy), min(H, H - dy)):
                src = horiz[y + dy]
                for i in range(nw):
                    out[y, i] |= src[i]
    return out


def _disk_dilate(occ: NDArray[np.bool_], wdy: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Disk dilation of a bool raster with half-widths ``wdy`` (see :func:`_inflate_bits`)."""
    H, W = occ.shape
    nbytes = -(-W // 64) * 8
    packed = np.zeros((H, nbytes), dtype=np.uint8)
    packed[:, : -(-W // 8)] = np.packbits(occ, axis=1, bitorder="little")
    out = _inflate_bits(packed.view("<u8"), wdy)
    return np.unpackbits(out.view(np.uint8), axis=1, count=W, bitorder="little").view(np.bool_)


def distance_to_obstacles(
    occupied: NDArray[np.bool_], resolution_m: float, max_distance_m: float | None = None
) -> NDArray[np.float64]:
    """Exact Euclidean distance (m) from every cell centre to the nearest occupied cell centre.

    Parameters
    ----------
    occupied : (H, W) bool
    resolution_m : float
    max_distance_m : float, optional
        Distances beyond it are reported as ``inf``; when small, a windowed kernel
        (O(H W R)) is used, faster than the full transform.

    Returns
    -------
    (H, W) float64 array (m); 0 on occupied cells, ``inf`` where no obstacle is in reach.

    >>> occ = np.zeros((1, 4), bool); occ[0, 0] = True
    >>> distance_to_obstacles(occ, 0.5).tolist()
    [[0.0, 0.5, 1.0, 1.5]]
    """
    occ = np.asarray(occupied, dtype=bool)
    if not occ.any():
        return np.full(occ.shape, np.inf)
    if max_distance_m is not None:
        rf2 = (max_distance_m / resolution_m) ** 2 * (1 + _EPS)
        R = int(math.floor(math.sqrt(rf2)))
        if R <= _WINDOW_MAX_CELLS:
            # exact for every distance <= max: its nearest obstacle lies within R rows
            d2 = _windowed_d2(occ, R)
            d = np.sqrt(d2.astype(np.float64)) * resolution_m
            d[d2 > rf2] = np.inf
            return d
    d = ndimage.distance_transform_edt(~occ) * resolution_m
    if max_distance_m is not None:
        d[d > max_distance_m * (1 + _EPS)] = np.inf
    return d


def distance_to_obstacles_reference(
    occupied: NDArray[np.bool_], resolution_m: float
) -> NDArray[np.float64]:
    """Brute force O((H W)^2) version of :func:`distance_to_obstacles`; for tests.

    >>> occ = np.zeros((2, 2), bool); occ[0, 0] = True
    >>> distance_to_obstacles_reference(occ, 1.0).round(4).tolist()
    [[0.0, 1.0], [1.0, 1.4142]]
    """
    occ = np.asarray(occupied, dtype=bool)
    obs = np.argwhere(occ)
    if len(obs) == 0:
        return np.full(occ.shape, np.inf)
    cells = np.argwhere(np.ones_like(occ))
    d2 = ((cells[:, None, :] - obs[None, :, :]) ** 2).sum(axis=2).min(axis=1)
    return (np.sqrt(d2) * resolution_m).reshape(occ.shape)


def inflate(grid: Grid, radius_m: float) -> Grid:
    """Boolean grid with every cell within ``radius_m`` (centre to centre) of an obstacle set.

    ``grid.data`` must be boolean (see :func:`binarize`).

    >>> occ = np.zeros((5, 5), bool); occ[2, 2] = True
    >>> inflate(Grid(occ, 0.1), 0.1).data.astype(int).sum()  # the cell and its 4 neighbours
    np.int64(5)
    """
    occ = np.asarray(grid.data)
    if occ.dtype != np.bool_:
        raise ValueError(f"inflate needs a boolean grid, got dtype {occ.dtype}")
    if not radius_m >= 0:
        raise ValueError(f"radius_m must be >= 0, got {radius_m}")
    R2 = (radius_m / grid.resolution_m) ** 2 * (1 + _EPS)
    R = int(math.floor(math.sqrt(R2)))
    if R == 0 or not occ.any():
        out = occ.copy()
    elif R <= _BITS_MAX_CELLS:
        wdy = np.array([math.floor(math.sqrt(R2 - dy * dy)) for dy in range(-R, R + 1)], dtype=np.intp)
        out = _disk_dilate(np.ascontiguousarray(occ), wdy)
    else:
        out = ndimage.distance_transform_edt(~occ) ** 2 <= R2
    return Grid(out, grid.resolution_m, grid.origin_xy_m, grid.origin_yaw_rad)


def inflation_cost(
    dist_m: NDArray[np.float64],
    inscribed_radius_m: float,
    cost_radius_m: float,
    cost_scaling_factor: float = 3.0,
) -> NDArray[np.float64]:
    """Nav2-like cost in [0, 1] from a distance map (m), same shape as ``dist_m``.

    1 for ``d <= inscribed_radius_m``; ``exp(-cost_scaling_factor * (d - inscribed))`` for
    ``inscribed < d <= cost_radius_m``; 0 beyond.

    >>> inflation_cost(np.array([0.1, 0.3, 0.5, 2.0]), 0.2, 1.0, 10.0).round(4).tolist()
    [1.0, 0.3679, 0.0498, 0.0]
    """
    d = np.asarray(dist_m, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        c = np.exp(-cost_scaling_factor * (d - inscribed_radius_m))
    c = np.where(d <= inscribed_radius_m, 1.0, c)
    return np.where(d > cost_radius_m * (1 + _EPS), 0.0, c)


def build_costmap(grid: Grid, config: CostmapConfig) -> tuple[Grid, NDArray[np.float64] | None]:
    """Binarise, inflate by ``robot_radius_m + buffer_m`` and optionally build the cost layer.

    Returns
    -------
    costmap : Grid
        ``data`` (H, W) bool, True = blocked for the robot's centre.
    cell_cost : (H, W) float array or None
        ``cost_weight * inflation_cost`` when ``cost_radius_m > 0`` (pass it to
        :func:`ftnav.planning.astar.astar` as ``cell_cost``), else None.

    >>> g = Grid(np.zeros((5, 5), np.int8), 0.1)
    >>> cm, cost = build_costmap(g, CostmapConfig(robot_radius_m=0.1, buffer_m=0.0))
    >>> int(cm.data.sum()), cost is None
    (0, True)
    """
    occ = binarize(grid, config.unknown_is_obstacle, config.occupied_threshold)
    radius = config.robot_radius_m + config.buffer_m
    costmap = inflate(occ, radius)
    if config.cost_radius_m <= 0:
        return costmap, None
    d = distance_to_obstacles(occ.data, grid.resolution_m, max(config.cost_radius_m, radius))
    cost = config.cost_weight * inflation_cost(
        d, radius, config.cost_radius_m, config.cost_scaling_factor
    )
    return costmap, cost
