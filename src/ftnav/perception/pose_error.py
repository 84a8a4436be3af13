"""Localization error of a run: the navigator's pose estimate against the ground truth.

The navigator never sees the true pose; this is computed afterwards from the run log. The
estimate is the navigator's own (telemetry ``pose_est_nav``, e.g. a particle filter's), or,
when a navigator publishes none, the robot's dead reckoning ``pose_est`` (odometry fused with
the heading sensor). Rows are aligned by control step (row ``k`` of every array is the pose
at the start of step ``k``); rows where either pose is not finite are left out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import InputError
from ftnav.geometry import angle_diff

__all__ = ["pose_errors", "pose_error_series", "ESTIMATE_KEYS"]

#: Where the estimate is looked for, in order.
ESTIMATE_KEYS = ("tel/nav/pose_est_nav", "pose_est")


def pose_error_series(true_poses: ArrayLike, est_poses: ArrayLike
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Position error (m) and signed heading error (rad, wrapped) per row, each ``(K,)``, of
    estimates ``(K, 3)`` against true poses ``(K', 3)`` (the first ``min(K, K')`` rows).

    >>> e, h = pose_error_series([[0, 0, 0], [1, 0, 3.1]], [[0.3, 0.4, 0.1], [1, 0, -3.1]])
    >>> e.round(6).tolist(), h.round(6).tolist()
    ([0.5, 0.0], [0.1, 0.083185])
    """
    t = np.asarray(true_poses, dtype=float)
    e = np.asarray(est_poses, dtype=float)
    if t.ndim != 2 or e.ndim != 2 or t.shape[1] < 3 or e.shape[1] < 3:
        raise InputError("pose_errors", "poses", f"need (K, 3) arrays, got {t.shape} and {e.shape}")
    n = min(len(t), len(e))
    t, e = t[:n, :3], e[:n, :3]
    pos = np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])
    head = np.asarray(angle_diff(e[:, 2], t[:, 2]), dtype=float)
    return pos, head


def pose_errors(log: Any) -> dict[str, Any]:
    """Pose error summary of a run log (:class:`ftnav.sim.log.RunLog` or a mapping of arrays).

    Returns
    -------
    dict
        ``pose_rmse_m``, ``heading_rmse_rad``, ``pose_max_error_m``, ``pose_final_error_m``
        (floats, NaN when nothing can be compared), ``pose_error_samples`` (int) and
        ``pose_error_source`` (the log key of the estimate used).

    >>> log = {"pose_true": np.zeros((4, 3)),
    ...        "pose_est": np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0.2], [0, 0, 0]])}
    >>> d = pose_errors(log)
    >>> round(d["pose_rmse_m"], 6), round(d["heading_rmse_rad"], 6), d["pose_error_source"]
    (0.070711, 0.1, 'pose_est')
    """
    arrays = log.arrays if hasattr(log, "arrays") else log
    if "pose_true" not in arrays:
        raise InputError("pose_errors", "pose_true", "the log has no ground-truth poses")
    key = next((k for k in ESTIMATE_KEYS if k in arrays), None)
    if key is None:
        raise InputError("pose_errors", "pose_est", "the log has no pose estimate")
    pos, head = pose_error_series(arrays["pose_true"], arrays[key])
    ok = np.isfinite(pos) & np.isfinite(head)
    n = int(ok.sum())
    nan = float("nan")
    out: dict[str, Any] = {
        "pose_rmse_m": nan, "heading_rmse_rad": nan, "pose_max_error_m": nan,
        "pose_final_error_m": nan, "pose_error_samples": n, "pose_error_source": key,
    }
    if n:
        p, h = pos[ok], head[ok]
        out["pose_rmse_m"] = math.sqrt(float(np.mean(p * p)))
        out["heading_rmse_rad"] = math.sqrt(float(np.mean(h * h)))
        out["pose_max_error_m"] = float(p.max())
        out["pose_final_error_m"] = float(p[-1])
    return out
