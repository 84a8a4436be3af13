"""Angles, frames and small planar-geometry helpers shared by every stage.

Conventions: SI units, radians, a pose is ``(3,)`` ``[x_m, y_m, theta_rad]`` and a batch of
poses is ``(N, 3)``. Angles are wrapped to ``[-pi, pi)``. This module is the only place that
defines :func:`wrap_to_pi` and :func:`angle_diff`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "polyline_length",
    "wrap_to_pi",
    "angle_diff",
    "circular_mean",
    "rotation",
    "to_local",
    "to_world",
]

_SCALARS = (float, int, np.float64)


def wrap_to_pi(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles (rad) to ``[-pi, pi)``.

    >>> float(wrap_to_pi(3 * np.pi / 2))
    -1.5707963267948966
    >>> float(wrap_to_pi(np.pi))
    -3.141592653589793
    """
    if type(angle) is float or type(angle) is np.float64:  # scalar fast path, same arithmetic as np.mod
        return float((angle + math.pi) % (2.0 * math.pi) - math.pi)
    a = np.asarray(angle, dtype=float)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    if w.ndim == 0:
        return float(w)
    return w


def angle_diff(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64] | float:
    """Signed smallest difference ``a - b`` (rad), wrapped to ``[-pi, pi)``.

    >>> round(float(angle_diff(np.deg2rad(179), np.deg2rad(-179))), 6)
    -0.034907
    """
    if type(a) in _SCALARS and type(b) in _SCALARS:
        return wrap_to_pi(float(a) - float(b))  # type: ignore[arg-type]
    return wrap_to_pi(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


def circular_mean(angles: ArrayLike, weights: ArrayLike | None = None) -> float:
    """Weighted circular mean of angles (rad); weights default to equal.

    >>> round(circular_mean([np.pi - 0.1, -np.pi + 0.1]), 6) in (round(np.pi, 6), round(-np.pi, 6))
    True
    """
    a = np.asarray(angles, dtype=float)
    w = np.ones_like(a) if weights is None else np.asarray(weights, dtype=float)
    s = float(np.sum(w * np.sin(a)))
    c = float(np.sum(w * np.cos(a)))
    return float(wrap_to_pi(np.arctan2(s, c)))


def rotation(theta: float) -> NDArray[np.float64]:
    """2x2 rotation matrix for angle ``theta`` (rad)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def to_local(points: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """World points ``(N, 2)`` (m) into the frame of ``pose`` ``(3,)``; returns ``(N, 2)``.

    >>> to_local([[1.0, 1.0]], [1.0, 0.0, np.pi / 2]).round(12) + 0.0
    array([[1., 0.]])
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    x, y, th = np.asarray(pose, dtype=float)
    d = p - np.array([x, y])
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def to_world(points: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """Points ``(N, 2)`` in the frame of ``pose`` ``(3,)`` into the world frame; ``(N, 2)``.

    >>> to_world([[1.0, -0.0]], [1.0, 0.0, np.pi / 2]).round(12)
    array([[1., 1.]])
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    x, y, th = np.asarray(pose, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.column_stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]])


def polyline_length(points: ArrayLike) -> float:
    """Length (m) of a polyline ``(N, 2)``: the sum of its segment lengths (0 for N < 2).

    >>> polyline_length([[0, 0], [3, 4], [3, 5]])
    6.0
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0
