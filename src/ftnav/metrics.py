"""Run metrics: the paper's five (SM1, SM2, P_L, T_A, TB_E) and the outcome figures.

Definitions (paper section 3, metrics of Munoz et al. 2007):

* **SM1** (m): mean over the mission of the mean of the sector distances, each clipped at the
  viewing threshold (0.5 m in the paper).
* **SM2** (m): mean over the mission of the minimum sector distance (clipped likewise).
* **P_L** (m): eq. 29, the sum of distances between successive positions of the control-step
  samples.
* **T_A** (s): time to the end of the mission.
* **TB_E**: eq. 30, the sum of squared curvatures at the samples. Eq. 31 writes curvature as
  ``f''/(1+f'^2)^(3/2)`` for ``y = f(x)``, which fails on vertical segments; we use the
  parametric curvature ``(x'y'' - y'x'')/(x'^2 + y'^2)^(3/2)`` (the same quantity) in its
  discrete form, turning angle over mean segment length (:func:`curvature`), after merging
  samples less than 5 mm apart (rotation in place has no path curvature). A reversal of
  direction is a cusp and counts with its large curvature, as it should for an energy
  measure.

Sector distances come from the logged laser, reduced with :func:`ftnav.sensors.sectors.sectorize`
(the paper's 20 sectors over 200 deg when the laser is configured so).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import polyline_length

__all__ = [
    "path_length",
    "curvature",
    "bending_energy",
    "security_metrics",
    "compute_metrics",
    "METRIC_KEYS",
]

#: The keys of ``metrics.json`` (and of every batch result row), in order.
METRIC_KEYS = (
    "success",
    "collided",
    "outcome",
    "reason",
    "time_s",
    "path_length_m",
    "sm1_m",
    "sm2_m",
    "tbe",
    "min_clearance_m",
    "goal_error_m",
    "steps",
    "pose_rmse_m",
    "heading_rmse_rad",
)


def path_length(xy: ArrayLike) -> float:
    """Eq. 29: sum of segment lengths of a path ``(N, 2)`` (m); :func:`ftnav.geometry.polyline_length`.

    >>> path_length([[0, 0], [3, 4], [3, 5]])
    6.0
    """
    return polyline_length(xy)


def curvature(xy: ArrayLike, min_step_m: float = 0.005) -> NDArray[np.float64]:
    """Signed curvature ``(N,)`` (1/m) at each sample of a path ``(N, 2)``.

    The discrete form of ``(x'y'' - y'x'')/(x'^2 + y'^2)^(3/2)``: the turning angle between the
    segments into and out of a sample divided by the mean of their lengths (exact on a
    polygon inscribed in a circle up to ``O(dtheta^2)``, and independent of how the samples are
    spaced). Samples closer than ``min_step_m`` to the previous kept sample are merged first:
    turning in place has no defined path curvature, and sensor jitter while standing still
    would otherwise dominate the sum. 0 at the end points and at merged samples. Positive
    turns left.

    >>> t = np.linspace(0, np.pi, 200); k = curvature(np.column_stack([2 * np.cos(t), 2 * np.sin(t)]))
    >>> bool(np.allclose(k[1:-1], 0.5, rtol=1e-3))
    True
    """
    p = np.asarray(xy, dtype=float)
    n = p.shape[0]
    k = np.zeros(n)
    if n < 3:
        return k
    keep = [0]
    for i in range(1, n):
        if np.hypot(*(p[i] - p[keep[-1]])) >= min_step_m:
            keep.append(i)
    idx = np.asarray(keep)
    if idx.size < 3:
        return k
    q = p[idx]
    d = np.diff(q, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.mod(np.diff(heading) + np.pi, 2 * np.pi) - np.pi
    k[idx[1:-1]] = turn / (0.5 * (seg[:-1] + seg[1:]))
    return k


def bending_energy(xy: ArrayLike) -> float:
    """Eq. 30: ``TB_E = sum k_i^2`` over the samples of a path ``(N, 2)``.

    >>> bending_energy([[0, 0], [1, 0], [2, 0], [3, 0]])
    0.0
    """
    return float(np.sum(curvature(xy) ** 2))


def security_metrics(sector_distances_m: ArrayLike, threshold_m: float = 0.5) -> tuple[float, float]:
    """``(SM1, SM2)`` (m) from sector distances ``(K, n_sectors)`` clipped at ``threshold_m``.

    Non-finite readings count as the threshold (nothing seen within it).

    >>> security_metrics([[0.2, 0.9, 0.4], [0.5, 0.1, 1.0]])
    (0.3666666666666667, 0.15000000000000002)
    """
    d = np.asarray(sector_distances_m, dtype=float)
    if d.size == 0:
        return (math.nan, math.nan)
    d = np.where(np.isfinite(d), np.minimum(d, threshold_m), threshold_m)
    d = np.maximum(d, 0.0)
    return float(np.mean(d.mean(axis=1))), float(np.mean(d.min(axis=1)))


def sector_history(log: Any) -> NDArray[np.float64] | None:
    """Sector distances ``(K, n_sectors)`` from a run log's laser ranges (None without laser)."""
    meta = log.metadata.get("laser")
    if meta is None or "laser_ranges_m" not in log or not meta.get("n_sectors"):
        return None
    from ftnav.sensors.sectors import sectorize
    from ftnav.sensors.types import LaserScan

    angles = np.asarray(meta["angles_rad"])
    rows = []
    for r in log["laser_ranges_m"]:
        scan = LaserScan(
            r, angles, r >= meta["range_max_m"], meta["range_min_m"], meta["range_max_m"], meta["mount_x_m"]
        )
        rows.append(sectorize(scan, meta["n_sectors"], meta["fov_rad"]).distances_m)
    return np.asarray(rows)


def compute_metrics(result: Any, view_threshold_m: float = 0.5) -> dict[str, Any]:
    """The ``metrics.json`` dictionary of a :class:`~ftnav.sim.loop.RunResult`.

    Keys: ``success``, ``collided``, ``outcome``, ``reason``, ``time_s``, ``path_length_m``,
    ``sm1_m``, ``sm2_m``, ``tbe``, ``min_clearance_m``, ``goal_error_m``, ``steps``,
    ``pose_rmse_m`` and ``heading_rmse_rad`` (the navigator's pose estimate against the truth).
    """
    log = result.log
    xy = log["pose_true"][:, :2]
    sectors = sector_history(log)
    sm1, sm2 = security_metrics(sectors, view_threshold_m) if sectors is not None else (math.nan, math.nan)
    goal = np.asarray(log.metadata["goal_xy_m"])
    clear = log["min_clearance_m"] if "min_clearance_m" in log else np.array([math.nan])
    out: dict[str, Any] = {
        "success": bool(result.success),
        "collided": bool(result.collided),
        "outcome": result.outcome,
        "reason": result.reason,
        "time_s": float(log["t_s"][-1]),
        "path_length_m": path_length(xy),
        "sm1_m": sm1,
        "sm2_m": sm2,
        "tbe": bending_energy(xy),
        "min_clearance_m": float(np.nanmin(clear)) if np.isfinite(clear).any() else math.nan,
        "goal_error_m": float(np.hypot(*(xy[-1] - goal))),
        "steps": int(log.n_steps - 1),
    }
    from ftnav.perception.pose_error import pose_errors

    pe = pose_errors(log)
    out["pose_rmse_m"] = pe.get("pose_rmse_m", math.nan)
    out["heading_rmse_rad"] = pe.get("heading_rmse_rad", math.nan)
    return out
