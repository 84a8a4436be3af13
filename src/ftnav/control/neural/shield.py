"""The neural navigator's curvature shield: the network's arc clamped into the arcs that stay
clear of the C-obstacles of the gap navigator's geometry (:func:`shield_curvature`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ftnav.control.gap import GapConfig, safe_curvature_interval
from ftnav.control.neural.network import KAPPA_MAX_1PM
from ftnav.errors import InputError
from ftnav.sensors.types import LaserScan, SectorScan

__all__ = ["beam_points", "ShieldResult", "shield_curvature"]


def beam_points(scan: LaserScan) -> SectorScan:
    """Every valid return of ``scan`` as a one-beam "sector" (for the shield's obstacle points).

    Valid: finite, ``>= range_min_m`` and not a no-return beam. Each sector distance of the
    gap navigator is one of these returns, so the points are a superset of the sector points.

    >>> from ftnav.sensors.types import LaserScan
    >>> sc = LaserScan(np.array([0.4, 4.0, np.nan]), np.array([-0.1, 0.0, 0.1]),
    ...                np.array([False, True, False]), 0.02, 4.0, 0.175)
    >>> beam_points(sc).valid.tolist()
    [True, False, False]
    """
    r = np.asarray(scan.ranges_m, dtype=float)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= scan.range_min_m) & ~np.asarray(scan.no_return, bool)
    return SectorScan(np.where(valid, r, scan.range_max_m), np.asarray(scan.angles_rad, float),
                      valid, scan.range_max_m, scan.mount_x_m)


@dataclass(frozen=True, slots=True)
class ShieldResult:
    """Outcome of :func:`shield_curvature`.

    ``kappa_1pm`` is the curvature to drive (NaN when no forward arc is safe), ``active`` is
    True when it differs from the proposal, ``lo_1pm``/``hi_1pm`` bound the safe run it lies in
    (NaN when none), ``clearance_m`` is the exact clearance of the returned arc (NaN when none).
    """

    kappa_1pm: float
    active: bool
    any_safe: bool
    lo_1pm: float
    hi_1pm: float
    clearance_m: float


def shield_curvature(
    kappa_1pm: float,
    sectors: SectorScan,
    robot_radius_m: float,
    gap_config: GapConfig | None = None,
    lookahead_m: float | None = None,
    clearance_min_m: float = 0.0,
    kappa_max_1pm: float = KAPPA_MAX_1PM,
    n_grid: int = 161,
    extra_1pm: tuple[float, ...] = (),
) -> ShieldResult:
    """Clamp a proposed curvature to the arcs that stay clear of the C-obstacles (a pure function).

    The geometric layer's :func:`ftnav.control.gap.safe_curvature_interval` is evaluated on a
    grid of ``n_grid`` curvatures over ``+-kappa_max_1pm`` to which the proposal itself and
    ``extra_1pm`` (e.g. the geometric curvature) are added, so the proposal's own arc is checked
    exactly, not interpolated. A safe proposal is returned unchanged; an unsafe one moves to the
    nearest end of the nearest safe run, a grid curvature whose arc was itself checked. Every
    returned curvature therefore has an arc whose clearance (over ``lookahead_m``, default the
    gap config's ``r_safe_m``) exceeds ``clearance_min_m``. When no arc is safe the result is
    NaN and the caller must not drive an arc.

    >>> d = np.full(20, 4.0); d[9] = d[10] = 0.3
    >>> b = np.deg2rad(np.arange(-95.0, 96.0, 10.0))
    >>> s = SectorScan(d, b, np.ones(20, bool), 4.0, 0.175)
    >>> r = shield_curvature(0.0, s, 0.175)
    >>> r.active, r.kappa_1pm > 0 or r.kappa_1pm < 0, r.clearance_m > 0
    (True, True, True)
    >>> shield_curvature(12.0, s, 0.175).active
    False
    """
    k0 = float(kappa_1pm)
    if not math.isfinite(k0):
        raise InputError("shield_curvature", "kappa_1pm", f"must be finite, got {k0}")
    grid = np.linspace(-kappa_max_1pm, kappa_max_1pm, n_grid)
    extras = [k0, *(float(e) for e in extra_1pm if math.isfinite(float(e)))]
    grid = np.unique(np.concatenate([grid, np.asarray(extras, dtype=float)]))
    ci = safe_curvature_interval(sectors, robot_radius_m, gap_config, grid, lookahead_m,
                                 clearance_min_m)
    if not ci.any_safe:
        nan = float("nan")
        return ShieldResult(nan, True, False, nan, nan, nan)
    j0 = int(np.searchsorted(ci.kappa_radpm, k0))
    if ci.safe[j0]:
        lo, hi = ci.interval(k0)
        return ShieldResult(k0, False, True, lo, hi, float(ci.clearance_m[j0]))
    k = ci.clamp(k0)  # k0 is in no safe run: this is a safe run's end, a checked grid value
    j = int(np.argmin(np.abs(ci.kappa_radpm - k)))
    lo, hi = ci.interval(k)
    return ShieldResult(float(ci.kappa_radpm[j]), True, True, lo, hi, float(ci.clearance_m[j]))
