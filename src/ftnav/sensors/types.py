"""Sensor configurations and readings (value types shared by sensors, perception and control).

Frames: bearings are in the robot frame (rad, 0 = forward, positive to the left). A laser
mounted ``mount_x_m`` ahead of the reference point measures ranges from its own origin.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["LaserConfig", "LaserScan", "DepthConfig", "DepthRow", "SectorScan"]


@dataclass(frozen=True, slots=True)
class LaserConfig:
    """A planar laser.

    ``n_beams`` beams spread evenly over ``fov_rad`` centred on the forward axis, both ends
    included (beam ``i`` at ``-fov/2 + i * fov/(n-1)``). With ``n_sectors > 0`` the scan is also
    reduced to sectors of ``fov/n_sectors`` (the paper: 200 deg in 20 sectors of 10 deg).
    ``noise_std_m`` is zero-mean Gaussian range noise. A beam that hits nothing within
    ``range_max_m`` reads ``range_max_m`` (``no_return`` in :class:`LaserScan` marks it).
    """

    fov_rad: float = np.deg2rad(200.0)
    n_beams: int = 200
    range_min_m: float = 0.02
    range_max_m: float = 4.0
    noise_std_m: float = 0.0
    mount_x_m: float = 0.0
    n_sectors: int = 20

    def __post_init__(self) -> None:
        if not (0 < self.fov_rad <= 2 * np.pi):
            raise ValueError(f"LaserConfig.fov_rad must be in (0, 2 pi], got {self.fov_rad}")
        if self.n_beams < 1:
            raise ValueError(f"LaserConfig.n_beams must be >= 1, got {self.n_beams}")
        if not (0 <= self.range_min_m < self.range_max_m):
            raise ValueError("LaserConfig needs 0 <= range_min_m < range_max_m")
        if self.noise_std_m < 0:
            raise ValueError("LaserConfig.noise_std_m must be >= 0")
        if self.n_sectors < 0:
            raise ValueError("LaserConfig.n_sectors must be >= 0")

    @property
    def angles_rad(self) -> NDArray[np.float64]:
        """Beam bearings ``(n_beams,)`` in the robot frame (rad); a read-only array shared by
        every call (the simulator asks for it every scan)."""
        return _beam_angles(self.n_beams, self.fov_rad)

    @property
    def angle_increment_rad(self) -> float:
        a = self.angles_rad
        return float(a[1] - a[0]) if a.size > 1 else 0.0

    @property
    def sector_width_rad(self) -> float:
        return self.fov_rad / self.n_sectors if self.n_sectors else 0.0

    @property
    def sector_bearings_rad(self) -> NDArray[np.float64]:
        """Centre bearing ``beta_j`` of each sector ``(n_sectors,)`` (rad), right to left."""
        n = self.n_sectors
        w = self.sector_width_rad
        return np.asarray(-self.fov_rad / 2 + (np.arange(n) + 0.5) * w, dtype=np.float64)


@functools.lru_cache(maxsize=64)
def _beam_angles(n_beams: int, fov_rad: float) -> NDArray[np.float64]:
    if n_beams == 1:
        a = np.zeros(1)
    elif fov_rad >= 2 * np.pi - 1e-12:  # full circle: do not repeat the end beam
        a = np.asarray(-np.pi + np.arange(n_beams) * (2 * np.pi / n_beams), dtype=np.float64)
    else:
        a = np.linspace(-fov_rad / 2, fov_rad / 2, n_beams, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True)
class LaserScan:
    """One laser reading: ``ranges_m`` and ``angles_rad`` both ``(n_beams,)``.

    ``ranges_m`` is measured from the sensor origin; a beam without return reads ``range_max_m``
    and has ``no_return`` True. Real drivers also emit NaN/inf; consumers must treat any
    non-finite or negative value as invalid.
    """

    ranges_m: NDArray[np.float64]
    angles_rad: NDArray[np.float64]
    no_return: NDArray[np.bool_]
    range_min_m: float
    range_max_m: float
    mount_x_m: float = 0.0


@dataclass(frozen=True, slots=True)
class SectorScan:
    """The paper's sector view (eq. 5): ``distances_m`` and ``bearings_rad`` both ``(n_sectors,)``.

    ``distances_m[j]`` is the nearest valid return among the beams of sector ``j`` measured from
    the sensor origin (``range_max_m`` when none), ``bearings_rad[j]`` the bearing of that return
    (the sector centre when none). ``valid[j]`` is False when every beam in the sector was invalid
    (NaN, negative, below range_min).
    """

    distances_m: NDArray[np.float64]
    bearings_rad: NDArray[np.float64]
    valid: NDArray[np.bool_]
    range_max_m: float
    mount_x_m: float = 0.0


@dataclass(frozen=True, slots=True)
class DepthConfig:
    """A depth camera row (the thesis' Kinect): ``n_cols`` columns over ``fov_rad``.

    Column ``c`` looks at bearing ``alpha = -(c - n_cols/2) * fov/n_cols`` (thesis eq. 4.1 gives
    ``(c - 320) * 57/640`` degrees with image columns growing to the right, i.e. to negative
    bearings in the robot frame). The reading is the Kinect's depth along the optical axis
    (``range * cos(alpha)``), and 0 exactly where the point is outside
    ``[range_min_m, range_max_m]`` or there is no return, as the Kinect driver reports.
    """

    n_cols: int = 640
    fov_rad: float = np.deg2rad(57.0)
    range_min_m: float = 0.5
    range_max_m: float = 6.0
    noise_std_m: float = 0.0
    mount_x_m: float = 0.0

    @property
    def angles_rad(self) -> NDArray[np.float64]:
        """Bearing of each column ``(n_cols,)`` in the robot frame (rad)."""
        c = np.arange(self.n_cols, dtype=float)
        return -(c - self.n_cols / 2) * (self.fov_rad / self.n_cols)


@dataclass(frozen=True, slots=True)
class DepthRow:
    """One depth row ``depth_m`` ``(n_cols,)``, 0 = invalid; ``angles_rad`` ``(n_cols,)``."""

    depth_m: NDArray[np.float64]
    angles_rad: NDArray[np.float64]
    range_min_m: float
    range_max_m: float
    mount_x_m: float = 0.0
