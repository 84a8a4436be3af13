"""A rolling local cost map from the laser, as Nav2's local costmap builds it.

A square window of ``width_m`` centred on the robot (its origin snapped to whole cells of the
world grid, so cells never move relative to the world) holds log-odds occupancy: each scan
marks the cell of every return and clears the cells its beam crosses (exact grid traversal,
:func:`ftnav.perception.occupancy.update_logodds`: Nav2's obstacle layer marking and
ray-trace clearing; beams without a return clear to ``range_max``). When the robot moves, the
window shifts by whole cells and the cells that enter are unknown. A cell with occupancy
probability above ``occupied_thresh`` is lethal; one clearing beam after one hit removes it,
so a moving obstacle leaves no trail. The lethal mask goes through Nav2's inflation layer
(:func:`ftnav.planning.layers.inflation_costs`): 254 lethal, 253 within the footprint's
inscribed radius, ``floor(252 exp(-k (d - r_in)))`` out to ``inflation_radius_m``.

Poses are the robot's own estimate (odometry), so the memory smears with odometry drift;
obstacles that leave the laser's field of view are remembered until a beam clears them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import InputError
from ftnav.perception.occupancy import OccupancyConfig, laser_scan_rays, update_logodds
from ftnav.planning.layers import inflation_costs
from ftnav.sensors.types import LaserScan
from ftnav.world.grid import Grid

__all__ = ["LocalCostmapConfig", "LocalCostmap"]

_SRC = "LocalCostmapConfig"


@dataclass(frozen=True, slots=True)
class LocalCostmapConfig:
    """Rolling window and inflation (Nav2 local costmap and inflation layer defaults).

    Attributes
    ----------
    width_m : float
        Side of the square window (m); Nav2's default local costmap is 3 m.
    resolution_m : float
        Cell side (m).
    inscribed_radius_m : float
        Footprint's inscribed radius (m): cells this close to an obstacle cost 253.
    inflation_radius_m : float
        Cells farther than this from every obstacle cost 0 (m).
    cost_scaling_factor : float
        Decay rate of the inflation cost (1/m).
    occupancy : OccupancyConfig
        Inverse sensor model of the marking and clearing.
    """

    width_m: float = 3.0
    resolution_m: float = 0.05
    inscribed_radius_m: float = 0.2
    inflation_radius_m: float = 0.55
    cost_scaling_factor: float = 10.0
    occupancy: OccupancyConfig = OccupancyConfig()

    def __post_init__(self) -> None:
        for f in ("width_m", "resolution_m"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise InputError(_SRC, f, f"must be a finite number > 0, got {v}")
        for f in ("inscribed_radius_m", "inflation_radius_m", "cost_scaling_factor"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(_SRC, f, f"must be a finite number >= 0, got {v}")
        if self.width_m / self.resolution_m > 4096:
            raise InputError(_SRC, "width_m", "more than 4096 cells a side")

    @property
    def n_cells(self) -> int:
        """Cells a side (odd, so the robot's cell is the centre one)."""
        n = int(math.ceil(self.width_m / self.resolution_m))
        return n + 1 if n % 2 == 0 else n


class LocalCostmap:
    """Rolling laser cost map (module docstring).

    >>> from ftnav.sensors.types import LaserConfig
    >>> lc = LaserConfig(n_beams=3, fov_rad=0.2, range_max_m=4.0)
    >>> cm = LocalCostmap(LocalCostmapConfig(width_m=2.0, resolution_m=0.1, inscribed_radius_m=0.1,
    ...                                      inflation_radius_m=0.3))
    >>> scan = LaserScan(np.full(3, 0.55), lc.angles_rad, np.zeros(3, bool), 0.02, 4.0)
    >>> g = cm.update(np.zeros(3), scan)
    >>> g.data.shape, int(g.data.max()), g.origin_xy_m
    ((21, 21), 254, (-1.0, -1.0))
    """

    def __init__(self, config: LocalCostmapConfig | None = None) -> None:
        self.config = config if config is not None else LocalCostmapConfig()
        n = self.config.n_cells
        self.logodds_: NDArray[np.float64] = np.zeros((n, n))
        self.corner_: tuple[int, int] | None = None  # world cell index of window cell (0, 0)
        self.costs_: NDArray[np.uint8] = np.zeros((n, n), dtype=np.uint8)

    def reset(self) -> None:
        """Forget everything."""
        self.logodds_[:] = 0.0
        self.corner_ = None

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        if self.corner_ is None:
            raise RuntimeError("LocalCostmap.origin_xy_m before the first update()")
        r = self.config.resolution_m
        return (round(self.corner_[0] * r, 12), round(self.corner_[1] * r, 12))

    def _roll_to(self, pose: NDArray[np.float64]) -> None:
        r = self.config.resolution_m
        half = self.config.n_cells // 2
        cx = int(math.floor(pose[0] / r))
        cy = int(math.floor(pose[1] / r))
        corner = (cx - half, cy - half)
        if self.corner_ is None:
            self.corner_ = corner
            return
        dx = corner[0] - self.corner_[0]
        dy = corner[1] - self.corner_[1]
        if dx == 0 and dy == 0:
            return
        n = self.config.n_cells
        new = np.zeros_like(self.logodds_)
        if abs(dx) < n and abs(dy) < n:
            sx0, sx1 = max(dx, 0), n + min(dx, 0)
            sy0, sy1 = max(dy, 0), n + min(dy, 0)
            new[sy0 - dy:sy1 - dy, sx0 - dx:sx1 - dx] = self.logodds_[sy0:sy1, sx0:sx1]
        self.logodds_ = new
        self.corner_ = corner

    def update(self, pose: ArrayLike, scan: LaserScan) -> Grid:
        """Move the window to ``pose`` ``(3,)``, fuse ``scan``, return the ``uint8`` cost map."""
        p = np.asarray(pose, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError("LocalCostmap", "pose", f"must be 3 finite numbers, got {pose!r}")
        cfg = self.config
        self._roll_to(p)
        a, r, hit = laser_scan_rays(scan)
        mount = float(scan.mount_x_m) if np.isfinite(scan.mount_x_m) else 0.0
        update_logodds(self.logodds_, cfg.resolution_m, self.origin_xy_m, p, a, r, hit,
                       cfg.occupancy, mount)
        lethal = self.logodds_ > np.log(cfg.occupancy.occupied_thresh / (1 - cfg.occupancy.occupied_thresh))
        self.costs_ = inflation_costs(lethal, cfg.resolution_m, cfg.inscribed_radius_m,
                                      cfg.inflation_radius_m, cfg.cost_scaling_factor)
        return self.grid()

    def seen_mask(self) -> NDArray[np.bool_]:
        """``(n, n)`` bool, aligned with :meth:`grid`: cells a beam has marked or cleared (their
        log-odds moved off the prior) since they entered the window; the others were never seen.

        >>> from ftnav.sensors.types import LaserConfig
        >>> lc = LaserConfig(n_beams=3, fov_rad=0.2, range_max_m=4.0)
        >>> cm = LocalCostmap(LocalCostmapConfig(width_m=2.0, resolution_m=0.1))
        >>> _ = cm.update(np.zeros(3), LaserScan(np.full(3, 0.55), lc.angles_rad, np.zeros(3, bool), 0.02, 4.0))
        >>> m = cm.seen_mask(); bool(m[10, 13]), bool(m[10, 7])  # ahead of the robot / behind it
        (True, False)
        """
        return self.logodds_ != 0.0

    def grid(self) -> Grid:
        """The current cost map as a :class:`ftnav.world.grid.Grid` of ``uint8`` costs."""
        return Grid(self.costs_, self.config.resolution_m, self.origin_xy_m)
