"""The gap navigator's frames: the per-run sector layout and robot numbers
(:class:`GapGeometry`), the fused steps 2-5 of one scan (:func:`front_stage` -> :class:`GapFront`)
and what one step decided (:class:`GapFrame`, what a navigator built on the gap navigator reads)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from ftnav.control.gap.config import GapConfig
from ftnav.control.gap.cspace import _clearance_kernel, _points_kernel
from ftnav.control.gap.gaps import Gaps, _blocker_points, _gaps_kernel
from ftnav.robot.footprint import Footprint
from ftnav.sensors.sectors import check_scan, sectorize_kernel
from ftnav.sensors.types import LaserScan, SectorScan

__all__ = ["GapGeometry", "GapFront", "front_stage", "GapFrame"]


@dataclass(frozen=True, slots=True)
class GapGeometry:
    """Per-reset constants: sector layout and robot numbers."""

    n: int
    fov: float
    edges: NDArray[np.float64]
    centres: NDArray[np.float64]
    rays: NDArray[np.float64]  # (n * k,)
    radius: float
    diameter: float
    half_base: float
    v_wheel_max: float
    v: float
    w_escape: float
    lookahead: float
    behind: float
    slow_down: float
    goal_tol: float  # stop distance to the final goal by the pose estimate (m)
    decel: float = math.inf  # braking deceleration (m/s^2): the wheel acceleration limit
    dt: float = 0.0  # control period (s)
    footprint: Footprint | None = None  # the robot's body, for the braking corridor



@njit(cache=True)
def _front_kernel(ranges, angles, range_min, range_max, n, fov, r_safe, offset, rays, k, centres, radius,
                  invalid_occupied, diameter, wide_f, medium_f):  # pragma: no cover
    """Steps 2-5 in one call, composed of the kernels above (the navigator's per-step path;
    each stage is also public and tested on its own): sectors, obstacle points and C-space
    circles, ``L_i`` (the smallest of each sector's ``k`` rays), occupied flags, gaps."""
    d, bearing, valid = sectorize_kernel(ranges, angles, range_min, range_max, n, fov)
    pts, rho, phi = _points_kernel(d, bearing, valid, r_safe, offset)
    L_all, blk_all = _clearance_kernel(rays, rho, phi, radius, range_max)
    if k > 1:
        L = np.empty(n)
        blk = np.empty(n, dtype=blk_all.dtype)
        for i in range(n):
            best = i * k
            for q in range(i * k + 1, (i + 1) * k):
                if L_all[q] < L_all[best]:
                    best = q
            L[i] = L_all[best]
            blk[i] = blk_all[best]
    else:
        L, blk = L_all, blk_all
    occ = np.empty(n, dtype=np.bool_)
    for i in range(n):
        if invalid_occupied and not valid[i]:
            L[i] = 0.0
        occ[i] = not (L[i] > r_safe) or (invalid_occupied and not valid[i])
    blk_xy = _blocker_points(blk, pts)
    st, en, wd, cl = _gaps_kernel(occ, blk_xy, centres, diameter, wide_f, medium_f, r_safe)
    return d, bearing, valid, pts, rho, phi, L, blk, occ, st, en, wd, cl


@dataclass(frozen=True, slots=True)
class GapFront:
    """Steps 2-5 of one scan, which do not depend on the goal (:func:`front_stage`).

    ``sectors`` the sector view ``(n,)``; ``points_xy_m`` ``(m, 2)`` the obstacle points within
    ``R_safe`` (reference frame, m) and ``rho_m``, ``phi_rad`` ``(m,)`` their polar form (the
    C-obstacle centres); ``L_m`` ``(n,)`` the clearance of each sector, ``blocker`` ``(n,)`` the
    index of the point giving it (-1 for none), ``occupied`` ``(n,)``; ``gaps`` the runs of free
    sectors.
    """

    sectors: SectorScan
    points_xy_m: NDArray[np.float64]
    rho_m: NDArray[np.float64]
    phi_rad: NDArray[np.float64]
    L_m: NDArray[np.float64]
    blocker: NDArray[np.intp]
    occupied: NDArray[np.bool_]
    gaps: Gaps


def front_stage(scan: LaserScan, geometry: GapGeometry, config: GapConfig) -> GapFront:
    """Steps 2-5 for ``scan`` in one kernel call (:func:`_front_kernel`): sectorize,
    :func:`~ftnav.control.gap.cspace.obstacle_points` + :func:`~ftnav.control.gap.cspace.
    cspace_circles`, :func:`~ftnav.control.gap.cspace.sector_clearance`,
    :func:`~ftnav.control.gap.gaps.occupied_sectors`, :func:`~ftnav.control.gap.gaps.find_gaps`
    (each stage is public and tested on its own; a test checks the composition against them).

    Raises :class:`~ftnav.errors.InputError` when the scan does not fit the sector layout.
    """
    g, cfg = geometry, config
    check_scan(scan, g.n, g.fov)
    range_max = float(scan.range_max_m)
    offset = float(scan.mount_x_m) if cfg.sensor_offset_m is None else cfg.sensor_offset_m
    d_s, b_s, valid, pts, rho, phi, L, blk, occ, g_st, g_en, g_wd, g_cl = _front_kernel(
        np.ascontiguousarray(scan.ranges_m, dtype=np.float64).reshape(-1),
        np.ascontiguousarray(scan.angles_rad, dtype=np.float64).reshape(-1),
        float(scan.range_min_m), range_max, g.n, g.fov, cfg.r_safe_m, offset, g.rays,
        cfg.rays_per_sector, g.centres, g.radius, cfg.invalid_rule == "occupied", g.diameter,
        cfg.wide_factor, cfg.medium_factor)
    sec = SectorScan(d_s, b_s, valid, range_max, float(scan.mount_x_m))
    return GapFront(sec, pts, rho, phi, L, blk, occ, Gaps(g_st, g_en, g_wd, g_cl))


@dataclass(frozen=True, slots=True)
class GapFrame:
    """What the gap navigator decided in one step, for a navigator built on it (the neural
    navigator reads this, not the gap navigator's state).

    ``mode`` the step's mode; the sectors ``(n,)`` (``sector_d_m`` distance m,
    ``sector_bearing_rad``, ``sector_valid``); the reference direction ``gamma_ref_rad``; the
    nearest obstacle distance ``L_min_m`` toward the desired direction; the turning radius
    ``r_c_m`` (NaN when it did not choose an arc, 0 when it turns in place); the current way point
    ``waypoint_index`` and its distance ``dist_to_waypoint_m``. In the arc modes (``gap``,
    ``straight_to_goal``, ``follow``) also the drive speed of the speed rule ``v_rule_mps``
    (``v_mps``, speed modulation) and the straight braking cap ``brake_cap_mps`` (``inf`` unless
    ``brake_mode="straight"``), both before the footprint shield; NaN in the other modes.
    """

    mode: str
    sector_d_m: NDArray[np.float64]
    sector_bearing_rad: NDArray[np.float64]
    sector_valid: NDArray[np.bool_]
    gamma_ref_rad: float
    L_min_m: float
    r_c_m: float
    waypoint_index: int
    dist_to_waypoint_m: float
    v_rule_mps: float = math.nan
    brake_cap_mps: float = math.nan
