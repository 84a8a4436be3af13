"""Wheel-speed limits: the two saturation policies, in one place.

* keep the turning radius: scale ``v`` and ``w`` together until both wheels are within the
  limit (:func:`limit_wheels` in wheel space, what the simulator applies to every command;
  :func:`scale_to_wheel_limit` in twist space, what the gap and neural navigators apply to
  their own commands);
* turn rate first: :func:`saturate_wheels` clips ``w`` and reduces ``|v|`` (the proportional
  way-point controller and DWA).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["limit_wheels", "scale_to_wheel_limit", "saturate_wheels"]


def limit_wheels(v_mps: float, w_radps: float, v_max: float, wheel_max: float, b: float) -> NDArray[np.float64]:
    """Wheel speeds for ``(v, w)`` with ``|v| <= v_max`` and each wheel within ``+-wheel_max``,
    scaled down together so the turning radius is kept. NaN commands become a stop."""
    if not (math.isfinite(v_mps) and math.isfinite(w_radps)):
        return np.zeros(2)
    if abs(v_mps) > v_max:
        s = v_max / abs(v_mps)
        v_mps, w_radps = v_mps * s, w_radps * s
    wl, wr = v_mps - w_radps * b / 2.0, v_mps + w_radps * b / 2.0  # twist_to_wheels, in scalars
    m = max(abs(wl), abs(wr))
    if m > wheel_max:
        s = wheel_max / m
        wl, wr = wl * s, wr * s
    return np.array([wl, wr])


def scale_to_wheel_limit(v_mps: float, w_radps: float, half_base_m: float,
                         v_wheel_max_mps: float) -> tuple[float, float]:
    """Scale ``(v, w)`` together so both wheel speeds ``|v| + |w| b/2`` stay within the limit
    (the turning radius is kept).

    >>> [round(x, 9) for x in scale_to_wheel_limit(0.4, 2.0, 0.1, 0.3)]
    [0.2, 1.0]
    """
    peak = abs(v_mps) + abs(w_radps) * half_base_m
    if peak > v_wheel_max_mps:
        s = v_wheel_max_mps / peak
        return v_mps * s, w_radps * s
    return v_mps, w_radps


def saturate_wheels(v_mps: float, w_radps: float, wheel_base_m: float,
                    v_wheel_max_mps: float) -> tuple[float, float]:
    """Clip ``(v, w)`` so that both wheel speeds stay within ``+-v_wheel_max_mps``.

    The turn rate keeps priority: ``w`` is clipped to ``2 v_wheel_max / b`` and ``|v|`` is reduced
    to ``v_wheel_max - |w| b / 2``.

    >>> saturate_wheels(0.7, 2.0, 0.2, 0.5)
    (0.3, 2.0)
    """
    half = 0.5 * wheel_base_m
    w = float(np.clip(w_radps, -v_wheel_max_mps / half, v_wheel_max_mps / half))
    v_lim = max(v_wheel_max_mps - abs(w) * half, 0.0)
    v = float(np.clip(v_mps, -v_lim, v_lim))
    return v, w
