"""The true world as an occupancy raster (for a robot that is given the map, and for logs)."""

from __future__ import annotations

import math

import numpy as np

from ftnav.errors import InputError
from ftnav.world.grid import Grid
from ftnav.world.shapes import primitives_of, signed_distance
from ftnav.world.world import World

__all__ = ["world_occupancy"]


def world_occupancy(
    world: World,
    resolution_m: float = 0.05,
    t_s: float = 0.0,
    bounds_m: tuple[float, float, float, float] | None = None,
    max_cells: int = 4_000_000,
) -> Grid:
    """The true static world as a ROS occupancy grid (``int8``: 0 free, 100 occupied).

    A cell is occupied when its centre is within half a cell of a static obstacle (so a thin
    wall becomes a line of cells; one on a cell edge marks both sides) or when the world's own
    raster marks it. With a raster the grid reuses the raster's resolution and origin;
    otherwise it covers ``bounds_m`` (default ``world.bounds_m``) plus one cell all round at
    ``resolution_m``, coarsened by factors of 2 while it would exceed ``max_cells``.
    Dynamic obstacles are not included.

    >>> from ftnav.world.shapes import Circle
    >>> g = world_occupancy(World([Circle((0.5, 0.5), 0.2)], bounds_m=(0, 1, 0, 1)), 0.1)
    >>> g.data.shape, int(g.data[6, 6]), int(g.data[1, 1]), g.origin_xy_m
    ((12, 12), 100, 0, (-0.1, -0.1))
    """
    del t_s  # static world: the same at every time
    if world.raster is not None:
        r = world.raster
        res, (x0, y0) = r.resolution_m, r.origin_xy_m
        h, w = r.shape
        occ = np.asarray(r.data, dtype=bool).copy()
    else:
        b = bounds_m if bounds_m is not None else world.bounds_m
        if b is None:
            raise InputError(
                "<world>", "bounds_m", "a world without bounds or raster needs bounds_m"
            )
        res = float(resolution_m)
        if not (res > 0 and math.isfinite(res)):
            raise InputError(
                "<world>", "resolution_m", f"must be a positive number, got {resolution_m}"
            )
        while math.ceil((b[1] - b[0]) / res) * math.ceil((b[3] - b[2]) / res) > max_cells:
            res *= 2.0
        # one cell of margin all round, so walls on the bounds are inside the grid
        x0, y0 = b[0] - res, b[2] - res
        w = max(1, math.ceil((b[1] - b[0]) / res - 1e-9) + 2)
        h = max(1, math.ceil((b[3] - b[2]) / res - 1e-9) + 2)
        occ = np.zeros((h, w), dtype=bool)
    if world.obstacles:
        xs = x0 + (np.arange(w) + 0.5) * res
        ys = y0 + (np.arange(h) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        d = signed_distance(
            np.column_stack([gx.ravel(), gy.ravel()]), primitives_of(list(world.obstacles))
        )
        occ |= (d <= 0.5 * res + 1e-9).reshape(h, w)
    data = np.where(occ, 100, 0).astype(np.int8)
    return Grid(data, res, (float(x0), float(y0)))
