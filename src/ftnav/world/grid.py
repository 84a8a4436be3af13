"""Occupancy rasters and the cell <-> metre conversion (Nav2 convention).

``origin_xy_m`` is the world position of the lower-left corner of cell ``(0, 0)``; arrays are
indexed ``grid[iy, ix]`` with ``iy`` growing with world ``y`` (row 0 is the *bottom* row, so an
image read top-down is flipped once, in the loader). ``world_to_cell`` returns indices and an
in-bounds mask; cells and metres never mix in one expression elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Grid", "world_to_cell", "cell_to_world", "disk_offsets"]


@dataclass(frozen=True, slots=True)
class Grid:
    """A 2-D raster over the plane.

    Attributes
    ----------
    data : (H, W) array
        ``bool`` (True = occupied) for a binary world or costmap, ``int8`` in ROS
        OccupancyGrid convention (-1 unknown, 0 free, 100 occupied) for a map, or ``float``
        log-odds for a mapper.
    resolution_m : float
        Cell side (m).
    origin_xy_m : (2,) tuple
        World position of the lower-left corner of cell (0, 0) (m).
    origin_yaw_rad : float
        Rotation of the map frame (rad). Only the ROS loader reads it; the rest of ftnav
        works in the map frame and requires 0.
    """

    data: NDArray
    resolution_m: float
    origin_xy_m: tuple[float, float] = (0.0, 0.0)
    origin_yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if np.ndim(self.data) != 2:
            raise ValueError(f"Grid.data must be 2-D, got shape {np.shape(self.data)}")
        if not (self.resolution_m > 0 and np.isfinite(self.resolution_m)):
            raise ValueError(f"Grid.resolution_m must be a positive number, got {self.resolution_m}")

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` = (rows along y, columns along x)."""
        return (int(self.data.shape[0]), int(self.data.shape[1]))

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the raster in metres."""
        h, w = self.shape
        x0, y0 = self.origin_xy_m
        return (x0, x0 + w * self.resolution_m, y0, y0 + h * self.resolution_m)

    def world_to_cell(self, xy: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        """See :func:`world_to_cell`."""
        return world_to_cell(xy, self.resolution_m, self.origin_xy_m, self.shape)

    def cell_to_world(self, ix: ArrayLike, iy: ArrayLike) -> NDArray[np.float64]:
        """See :func:`cell_to_world`."""
        return cell_to_world(ix, iy, self.resolution_m, self.origin_xy_m)


def world_to_cell(
    xy: ArrayLike,
    resolution_m: float,
    origin_xy_m: tuple[float, float],
    shape: tuple[int, int],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
    """World points ``(N, 2)`` (m) to cell indices ``(ix, iy)`` and an in-bounds mask, each ``(N,)``.

    >>> ix, iy, ok = world_to_cell([[0.26, 0.05], [-0.01, 0.0]], 0.1, (0.0, 0.0), (4, 4))
    >>> ix.tolist(), iy.tolist(), ok.tolist()
    ([2, -1], [0, 0], [True, False])
    """
    p = np.atleast_2d(np.asarray(xy, dtype=float))
    ix = np.floor((p[:, 0] - origin_xy_m[0]) / resolution_m).astype(np.int64)
    iy = np.floor((p[:, 1] - origin_xy_m[1]) / resolution_m).astype(np.int64)
    ok = (ix >= 0) & (iy >= 0) & (ix < shape[1]) & (iy < shape[0])
    return ix, iy, ok


def cell_to_world(
    ix: ArrayLike, iy: ArrayLike, resolution_m: float, origin_xy_m: tuple[float, float]
) -> NDArray[np.float64]:
    """Centres of cells ``(ix, iy)`` as world points ``(N, 2)`` (m).

    >>> cell_to_world([2], [0], 0.1, (0.0, 0.0)).round(12).tolist()
    [[0.25, 0.05]]
    """
    ix = np.atleast_1d(np.asarray(ix, dtype=float))
    iy = np.atleast_1d(np.asarray(iy, dtype=float))
    return np.column_stack(
        [origin_xy_m[0] + (ix + 0.5) * resolution_m, origin_xy_m[1] + (iy + 0.5) * resolution_m]
    )


def disk_offsets(radius_m: float, resolution_m: float) -> NDArray[np.int64]:
    """Cell offsets ``(K, 2)`` ``(dx, dy)`` whose centres lie within ``radius_m`` of a cell centre,
    with the same slack (``1e-9``) as :func:`ftnav.planning.costmap.inflate` (so a cell is blocked in the
    inflated map exactly when an obstacle cell lies at one of these offsets).

    >>> disk_offsets(0.1, 0.1).tolist()
    [[0, -1], [-1, 0], [0, 0], [1, 0], [0, 1]]
    """
    r2 = (radius_m / resolution_m) ** 2 * (1 + 1e-9)
    r = int(math.floor(math.sqrt(r2)))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    ok = dx * dx + dy * dy <= r2
    return np.column_stack([dx[ok], dy[ok]]).astype(np.int64)
