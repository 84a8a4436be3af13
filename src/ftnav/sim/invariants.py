"""The simulator's per-step invariant: finite state, no NaN in what the sensors produced.

Checked once per control period by :class:`ftnav.sim.loop.Simulator` (a few microseconds): a
violation raises :class:`ftnav.errors.SimulationError` naming what and when, which
:func:`ftnav.sim.loop.run` records as outcome ``invariant_violation`` instead of letting NaN
spread silently (a NaN pose never collides and never reaches the goal).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import SimulationError
from ftnav.sensors.types import DepthRow, LaserScan

__all__ = ["check_state", "check_readings"]


def _finite(a: NDArray[np.float64]) -> bool:
    # a sum is finite iff every term is (the state is bounded far below overflow by the schema)
    return math.isfinite(sum(a.tolist()))  # tolist + sum: faster than numpy on a few values


def check_state(step: int, t_s: float, **arrays: NDArray[np.float64]) -> None:
    """Raise :class:`SimulationError` when any of the small state ``arrays`` (pose ``(3,)``,
    wheel speeds ``(2,)``, ...) holds a NaN or inf; the keyword names it.

    >>> check_state(3, 0.3, pose=np.array([0.0, 1.0, 0.5]))
    >>> check_state(3, 0.3, pose=np.array([0.0, np.inf, 0.5]))
    Traceback (most recent call last):
    ...
    ftnav.errors.SimulationError: step 3 (t=0.30 s): pose is not finite: [0, inf, 0.5]
    """
    total = 0.0
    for a in arrays.values():
        total += sum(a.tolist())
    if math.isfinite(total):
        return
    for name, a in arrays.items():
        if not _finite(a):
            vals = ", ".join(f"{float(v):.4g}" for v in np.ravel(a)[:6])
            raise SimulationError(f"{name} is not finite: [{vals}]", step, t_s)


def check_readings(step: int, t_s: float, laser: LaserScan | None, depth: DepthRow | None) -> None:
    """Raise :class:`SimulationError` when the simulated laser or depth reading holds a NaN
    (the simulator's own sensors never produce one; an injected fault is applied after this)."""
    if laser is not None and math.isnan(laser.ranges_m.sum()):
        n = int(np.count_nonzero(np.isnan(laser.ranges_m)))
        raise SimulationError(f"laser scan has {n} NaN ranges", step, t_s)
    if depth is not None and math.isnan(depth.depth_m.sum()):
        n = int(np.count_nonzero(np.isnan(depth.depth_m)))
        raise SimulationError(f"depth row has {n} NaN columns", step, t_s)
