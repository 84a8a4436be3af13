"""Small synthetic logs for tests and examples: a robot driving a loop in a walled room,
a ray-cast laser, odometry with a known drift, reference poses."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ftnav.geometry import wrap_to_pi
from ftnav.io.robotlog import LaserGeometry, RobotLog, compose, relative

__all__ = ["synthetic_log", "room_segments", "cast"]


def room_segments() -> NDArray[np.float64]:
    """Wall segments ``(S, 4)`` ``[x0, y0, x1, y1]`` of a 10 m x 8 m room with an inner block
    and a few pillars (enough structure for scan matching)."""
    s = [(0, 0, 10, 0), (10, 0, 10, 8), (10, 8, 0, 8), (0, 8, 0, 0),
         (3.5, 3, 6.5, 3), (6.5, 3, 6.5, 5), (6.5, 5, 3.5, 5), (3.5, 5, 3.5, 3),
         (1.0, 6.5, 1.6, 6.5), (8.2, 1.2, 8.2, 1.9), (8.5, 6.8, 9.3, 6.0), (0, 2.5, 0.8, 2.5)]
    return np.asarray(s, dtype=float)


def cast(pose: NDArray[np.float64], angles: NDArray[np.float64], segs: NDArray[np.float64],
         rmax: float) -> NDArray[np.float64]:
    """Ranges ``(B,)`` from ``pose`` ``(3,)`` along robot-frame ``angles`` to ``segs`` (inf = none)."""
    a = pose[2] + angles
    d = np.stack([np.cos(a), np.sin(a)], axis=1)  # (B, 2)
    p0 = segs[:, :2]
    e = segs[:, 2:] - p0  # (S, 2)
    w = p0 - pose[:2]  # (S, 2)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf).min(axis=1)
    return np.where(t <= rmax, t, np.inf)


def synthetic_log(n_scans: int = 120, *, n_beams: int = 181, noise_m: float = 0.01,
                  odom_scale: float = 1.03, odom_yaw_bias: float = 0.01, seed: int = 0,
                  laps: float = 1.0, path: str = "synthetic") -> RobotLog:
    """A loop around the inner block (``laps`` times): true poses as ``ref_pose`` and
    ``log_pose``, odometry with a scale error and a heading bias per step, a 180 deg laser
    with Gaussian range noise.

    >>> log = synthetic_log(n_scans=10)
    >>> log.n_scans, log.ranges_m.shape, bool(np.isfinite(log.ranges_m).mean() > 0.9)
    (10, (10, 181), True)
    """
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 2 * math.pi * laps, n_scans, endpoint=False)
    x = 5.0 + 3.3 * np.cos(u)
    y = 4.0 + 2.6 * np.sin(u)
    th = np.asarray(wrap_to_pi(u + math.pi / 2), dtype=float)
    ref = np.column_stack([x, y, th])
    angles = np.linspace(-math.pi / 2, math.pi / 2, n_beams)
    rmax = 30.0
    segs = room_segments()
    ranges = np.vstack([cast(ref[k], angles, segs, rmax) for k in range(n_scans)])
    nr = ~np.isfinite(ranges)
    ranges = ranges + noise_m * rng.standard_normal(ranges.shape)
    ranges[nr] = np.nan
    inc = relative(ref[:-1], ref[1:])
    odom = np.zeros_like(ref)
    odom[0] = ref[0]
    for k in range(1, n_scans):
        d = inc[k - 1] * [odom_scale, odom_scale, 1.0] + [0.0, 0.0, odom_yaw_bias]
        odom[k] = compose(odom[k - 1], d)
    return RobotLog(path, "synthetic", np.arange(n_scans) * 0.5, ranges.astype(np.float32), nr,
                    LaserGeometry(angles, 0.0, rmax), ref.copy(), odom,
                    np.ones(n_scans, dtype=bool), "synthetic odometry", None, ref.copy(),
                    "true pose", {"FLASER": n_scans}, {}, {})
