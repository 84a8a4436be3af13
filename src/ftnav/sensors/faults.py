"""Injected sensor faults (scenario ``faults:`` entries of a sensor kind), for tests and benchmarks
of :mod:`ftnav.diagnosis.sensor_faults`.

* ``frozen_laser``: from ``onset_s`` the laser repeats the last scan it produced before onset
  (a hung driver republishing its buffer), until ``end_s``.
* ``stuck_encoder``: the ``wheel`` encoder (``left``, ``right`` or ``both``) stops counting
  ticks: its measured speed is 0 and odometry does not advance on that wheel.
* ``invalid_depth_row``: every column of the depth row reads NaN (a driver failure; the Kinect's
  own "no return" is 0, which is not a fault).

The simulator applies them with :class:`SensorFaultInjector` after the sensors measured (and
after the simulator's own invariant check), so the world and the noise streams are the same
with and without a fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftnav.sensors.types import DepthRow, LaserScan

__all__ = ["SENSOR_FAULT_KINDS", "SensorFault", "SensorFaultInjector"]

SENSOR_FAULT_KINDS = ("frozen_laser", "stuck_encoder", "invalid_depth_row")


@dataclass(frozen=True, slots=True)
class SensorFault:
    """A sensor fault of ``kind`` active for ``onset_s <= t < end_s``; ``wheel`` (``left``,
    ``right`` or ``both``) is the stuck encoder of ``stuck_encoder``.

    >>> SensorFault("frozen_laser", 2.0).active(2.0)
    True
    """

    kind: str
    onset_s: float
    end_s: float = math.inf
    wheel: str = "both"

    def __post_init__(self) -> None:
        if self.kind not in SENSOR_FAULT_KINDS:
            raise ValueError(f"unknown sensor fault kind {self.kind!r}")
        if self.wheel not in ("left", "right", "both"):
            raise ValueError(f"wheel must be left, right or both, got {self.wheel!r}")

    def active(self, t_s: float) -> bool:
        return self.onset_s <= t_s < self.end_s


class SensorFaultInjector:
    """Applies a scenario's sensor faults to the readings of one run.

    >>> inj = SensorFaultInjector([SensorFault("stuck_encoder", 1.0, wheel="left")])
    >>> inj.encoder_wheels(np.array([0.2, 0.3]), 0.5).tolist(), inj.encoder_wheels(np.array([0.2, 0.3]), 1.0).tolist()
    ([0.2, 0.3], [0.0, 0.3])
    """

    def __init__(self, faults: tuple[SensorFault, ...] | list[SensorFault]) -> None:
        self.faults = tuple(faults)
        self._frozen: LaserScan | None = None

    def __bool__(self) -> bool:
        return bool(self.faults)

    def _active(self, kind: str, t_s: float) -> list[SensorFault]:
        return [f for f in self.faults if f.kind == kind and f.active(t_s)]

    def laser(self, scan: LaserScan | None, t_s: float) -> LaserScan | None:
        """The scan the navigator sees at ``t_s``: the last pre-onset scan while frozen."""
        if scan is None:
            return None
        if self._active("frozen_laser", t_s):
            if self._frozen is None:
                self._frozen = scan
            return self._frozen
        self._frozen = scan
        return scan

    def depth(self, row: DepthRow | None, t_s: float) -> DepthRow | None:
        """The depth row at ``t_s``: all NaN while an ``invalid_depth_row`` fault is active."""
        if row is None or not self._active("invalid_depth_row", t_s):
            return row
        return DepthRow(np.full(row.depth_m.shape, np.nan), row.angles_rad, row.range_min_m, row.range_max_m,
                        row.mount_x_m)

    def encoder_wheels(self, wheels_mps: NDArray[np.float64], t_s: float) -> NDArray[np.float64]:
        """Wheel speeds ``(2,)`` (left, right) the encoders count at ``t_s``: 0 on a stuck wheel."""
        stuck = self._active("stuck_encoder", t_s)
        if not stuck:
            return wheels_mps
        out = np.array(wheels_mps, dtype=float)
        for f in stuck:
            if f.wheel in ("left", "both"):
                out[0] = 0.0
            if f.wheel in ("right", "both"):
                out[1] = 0.0
        return out
