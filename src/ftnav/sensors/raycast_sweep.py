"""Exact grid ray casting by an angular sweep over obstacle cells: many beams from one origin.

The grid DDA (:mod:`ftnav.sensors.raycast_grid`) walks every beam cell by cell, which in sparse
clutter (isolated occupied cells everywhere) costs tens of cell visits per beam. A laser scan
is many beams from *one* origin, so the problem can be turned around: for every occupied cell
within range, find the few beams whose direction passes over it (from its bearing and angular
size) and keep, per beam, the smallest entry distance of the cells it crosses. That minimum is
exactly the DDA's answer (the first occupied cell a ray enters is the one it enters first), and
the entry distance is computed with the same expression the DDA uses for a boundary crossing,
``(boundary - origin) / direction`` in cell units, so the two agree to the last bit except for
rays that graze a cell corner or run along a cell edge, where which cell is "first" is decided by
float rounding in either method.

Only **boundary cells** are visited (occupied cells with a free 4-neighbour, or on the raster's
edge): a ray can enter an interior cell only through an occupied neighbour, which it entered no
later. Cells are bucketed in square tiles so that a scan looks only at tiles within range.

Cost: O(boundary cells in range + beams x cells each covers) per scan, against O(beams x cells
each crosses) for the DDA. :func:`sweep_cost` and :func:`dda_cost_estimate` let the caller pick
(see :class:`ftnav.sensors.raycast_grid.GridRayCaster`).

Semantics are those of :func:`ftnav.sensors.raycast_grid.cast_rays_grid`: 0 from inside an
occupied cell, the range limit when nothing is entered before it (a hit exactly at the limit
also reads the limit), everything outside the raster free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import InputError

__all__ = ["SweepIndex", "cells_in_range_per_tile", "prepare_sweep", "sweep_kernel", "sweep_scan",
           "uniform_beams"]

TILE = 16
"""Tile side (cells) of the bucket grid."""


@dataclass(frozen=True, slots=True)
class SweepIndex:
    """Boundary cells of a bool raster, bucketed in ``TILE x TILE`` tiles (CSR layout).

    ``tile_start`` ``(n_tiles + 1,)``: cells of tile ``t = ty * tiles_x + tx`` are
    ``cell_ix[tile_start[t]:tile_start[t + 1]]`` (and ``cell_iy``). ``occupied`` is the raster
    as ``(H * W,)`` uint8 (for the origin-cell test). ``counts`` ``(tiles_y, tiles_x)`` is the
    number of boundary cells per tile (cost estimates).
    """

    tile_start: NDArray[np.int64]
    cell_ix: NDArray[np.int32]
    cell_iy: NDArray[np.int32]
    counts: NDArray[np.int64]
    occupied: NDArray[np.uint8]
    shape: tuple[int, int]
    tiles_x: int
    tiles_y: int


def prepare_sweep(occupied: ArrayLike) -> SweepIndex:
    """Bucket the boundary cells of ``occupied`` ``(H, W)`` bool (True = occupied).

    >>> occ = np.zeros((4, 5), dtype=bool); occ[1:4, 1:4] = True
    >>> idx = prepare_sweep(occ)
    >>> int(idx.tile_start[-1])   # the 3 x 3 block has 8 boundary cells (its centre is interior)
    8
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0 or occ.dtype != np.bool_:
        raise InputError("prepare_sweep", "occupied",
                         f"must be a non-empty (H, W) bool array, got {occ.dtype} {occ.shape}")
    h, w = occ.shape
    pad = np.pad(occ, 1, constant_values=False)  # outside the raster is free
    interior = pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    iy, ix = np.nonzero(occ & ~interior)
    tiles_x, tiles_y = -(-w // TILE), -(-h // TILE)
    tile = (iy // TILE) * tiles_x + ix // TILE
    order = np.argsort(tile, kind="stable")
    counts = np.bincount(tile, minlength=tiles_x * tiles_y)
    start = np.zeros(tiles_x * tiles_y + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return SweepIndex(start, ix[order].astype(np.int32), iy[order].astype(np.int32),
                      counts.reshape(tiles_y, tiles_x).astype(np.int64),
                      np.ascontiguousarray(occ).reshape(-1).view(np.uint8), (int(h), int(w)),
                      int(tiles_x), int(tiles_y))


def cells_in_range_per_tile(index: SweepIndex, range_cells: float) -> NDArray[np.float64]:
    """``(tiles_y, tiles_x)``: boundary cells in the tiles whose centres lie within
    ``range_cells`` of each tile's centre, about the number a scan from that tile visits (the
    sweep's cost, used to choose between it and the DDA).

    >>> occ = np.zeros((40, 40), dtype=bool); occ[0, :] = True
    >>> cells_in_range_per_tile(prepare_sweep(occ), 20.0).astype(int).tolist()
    [[32, 40, 24], [16, 16, 8], [0, 0, 0]]
    """
    from scipy.ndimage import convolve

    r = int(math.floor(range_cells / TILE))
    off = np.arange(-r, r + 1) * TILE
    disc = (off[None, :] ** 2 + off[:, None] ** 2 <= range_cells**2).astype(np.float64)
    return np.asarray(convolve(index.counts.astype(np.float64), disc, mode="constant", cval=0.0))


def uniform_beams(angles_rad: ArrayLike) -> tuple[float, float, bool] | None:
    """``(a0, step, full_circle)`` when the bearings are ``a0 + k step`` with ``step > 0``
    (to 1e-9 rad), else None; ``full_circle`` when ``M step = 2 pi``.

    >>> uniform_beams(-np.pi + np.arange(4) * np.pi / 2)
    (-3.141592653589793, 1.5707963267948966, True)
    >>> uniform_beams([0.0, 0.1, 0.3]) is None
    True
    """
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    if a.size < 2:
        return None
    step = (a[-1] - a[0]) / (a.size - 1)
    if not step > 0 or np.max(np.abs(a - (a[0] + step * np.arange(a.size)))) > 1e-9:
        return None
    return float(a[0]), float(step), bool(abs(a.size * step - 2 * np.pi) < 1e-9)


@njit(cache=True, inline="always")
def _atan2_fast(y, x):  # pragma: no cover
    """atan2 to about 1e-5 rad (the sweep only needs a conservative beam index range)."""
    ax = abs(x)
    ay = abs(y)
    if ax == 0.0 and ay == 0.0:
        return 0.0
    if ax >= ay:
        z = ay / ax
        swap = False
    else:
        z = ax / ay
        swap = True
    z2 = z * z
    r = z * (0.9998660 + z2 * (-0.3302995 + z2 * (0.1801410 + z2 * (-0.0851330 + z2 * 0.0208351))))
    if swap:
        r = 0.5 * math.pi - r
    if x < 0.0:
        r = math.pi - r
    if y < 0.0:
        r = -r
    return r


@njit(cache=True, inline="always")
def _clean(d):  # pragma: no cover
    # as raycast_grid._clean: a subnormal direction component would make 0 * inf = NaN
    if d == 0.0 or d >= 1e-12 or d <= -1e-12:
        return d
    return 1e-12 if d > 0.0 else -1e-12


@njit(cache=True)
def sweep_kernel(tile_start, cell_ix, cell_iy, occ, h, w, tiles_x, tiles_y, gx, gy, c, s, ca, sa,
                 a0, step, full, tlim, res, range_max, out):  # pragma: no cover
    """One scan into ``out`` ``(M,)`` (m). ``(gx, gy)``: sensor position in cell units
    (``(xy - origin) * (1 / res)``, as the DDA kernels); ``(c, s)``: cos and sin of the heading;
    ``ca, sa`` ``(M,)``: cos and sin of the robot-frame bearings ``a0 + k step``; ``full``: the
    beams span the full circle; ``tlim``: the range in cells."""
    m = ca.shape[0]
    if 0.0 <= gx < w and 0.0 <= gy < h and occ[int(gy) * w + int(gx)]:
        for k in range(m):
            out[k] = 0.0
        return
    dxs = np.empty(m)
    dys = np.empty(m)
    ixs = np.empty(m)
    iys = np.empty(m)
    best = np.full(m, np.inf)
    for k in range(m):
        # the same rotation as the DDA kernels' beams
        dx = _clean(c * ca[k] - s * sa[k])
        dy = _clean(s * ca[k] + c * sa[k])
        dxs[k] = dx
        dys[k] = dy
        ixs[k] = 1.0 / dx if dx != 0.0 else np.inf
        iys[k] = 1.0 / dy if dy != 0.0 else np.inf
    two_pi = 2.0 * math.pi
    th0 = (math.atan2(s, c) + a0 + math.pi) % two_pi - math.pi  # world bearing of beam 0, [-pi, pi)
    inv_step = 1.0 / step
    tl2 = tlim * tlim
    tx_lo = max(int(math.floor((gx - tlim) / TILE)), 0)
    tx_hi = min(int(math.floor((gx + tlim) / TILE)), tiles_x - 1)
    ty_lo = max(int(math.floor((gy - tlim) / TILE)), 0)
    ty_hi = min(int(math.floor((gy + tlim) / TILE)), tiles_y - 1)
    for ty in range(ty_lo, ty_hi + 1):
        y_lo = ty * TILE
        ny = max(y_lo - gy, 0.0, gy - (y_lo + TILE))
        for tx in range(tx_lo, tx_hi + 1):
            x_lo = tx * TILE
            nx = max(x_lo - gx, 0.0, gx - (x_lo + TILE))
            if nx * nx + ny * ny >= tl2:
                continue
            t = ty * tiles_x + tx
            for q in range(tile_start[t], tile_start[t + 1]):
                lx = float(cell_ix[q])
                ly = float(cell_iy[q])
                ex = max(lx - gx, 0.0, gx - (lx + 1.0))
                ey = max(ly - gy, 0.0, gy - (ly + 1.0))
                if ex * ex + ey * ey >= tl2:
                    continue  # no point of the cell within range
                cx = lx + 0.5 - gx
                cy = ly + 0.5 - gy
                dist = math.sqrt(cx * cx + cy * cy)
                phi = _atan2_fast(cy, cx)
                if ex == 0.0 and ey == 0.0:
                    half = math.pi  # origin on the cell's boundary: any beam may touch it
                elif dist >= 3.0:
                    half = 0.7072 / dist * 1.02 + 1e-4  # >= asin(half diagonal / dist) + atan error
                else:
                    half = 0.0
                    for cxo in (lx - gx, lx + 1.0 - gx):
                        for cyo in (ly - gy, ly + 1.0 - gy):
                            dphi = _atan2_fast(cyo, cxo) - phi
                            dphi = (dphi + math.pi) % two_pi - math.pi
                            half = max(half, abs(dphi))
                    half += 1e-4
                u = phi - th0  # in (-2 pi, 2 pi): bring to [0, 2 pi)
                if u < 0.0:
                    u += two_pi
                if u >= two_pi:
                    u -= two_pi
                for shift in (0.0, -two_pi):
                    if full and shift != 0.0:
                        break
                    # the beams whose bearing lies in [u - half, u + half] (half is conservative)
                    klo = int(math.ceil((u + shift - half) * inv_step))
                    khi = int(math.floor((u + shift + half) * inv_step))
                    if not full:
                        klo = max(klo, 0)
                        khi = min(khi, m - 1)
                    elif khi - klo + 1 > m:
                        klo = 0
                        khi = m - 1
                    for k in range(klo, khi + 1):
                        kk = k
                        if full:
                            if kk < 0:
                                kk += m
                            elif kk >= m:
                                kk -= m
                        # slab test of the closed cell square, cell units; a ray parallel to an
                        # axis and exactly on a cell edge runs in the cell above / right of it
                        dx = dxs[kk]
                        if dx != 0.0:
                            ta = (lx - gx) * ixs[kk]
                            tb = (lx + 1.0 - gx) * ixs[kk]
                            txn = min(ta, tb)
                            txf = max(ta, tb)
                        elif lx <= gx < lx + 1.0:
                            txn = -np.inf
                            txf = np.inf
                        else:
                            continue
                        dy = dys[kk]
                        if dy != 0.0:
                            ta = (ly - gy) * iys[kk]
                            tb = (ly + 1.0 - gy) * iys[kk]
                            tyn = min(ta, tb)
                            tyf = max(ta, tb)
                        elif ly <= gy < ly + 1.0:
                            tyn = -np.inf
                            tyf = np.inf
                        else:
                            continue
                        tn = max(txn, tyn, 0.0)
                        if tn <= min(txf, tyf) and tn < tlim and tn < best[kk]:
                            best[kk] = tn
    for k in range(m):
        b = best[k]
        out[k] = range_max if b == np.inf else min(b * res, range_max)


def sweep_scan(index: SweepIndex, resolution_m: float, origin_xy_m: ArrayLike, sensor_xy_m: ArrayLike,
               heading_rad: float, angles_rad: ArrayLike, range_max_m: float,
               out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Ranges ``(M,)`` (m) of uniformly spaced beams ``angles_rad`` (robot frame, see
    :func:`uniform_beams`) from the sensor at ``sensor_xy_m`` with heading ``heading_rad``.

    >>> occ = np.zeros((10, 10), dtype=bool); occ[:, 7] = True   # a wall at x in [0.7, 0.8)
    >>> idx = prepare_sweep(occ)
    >>> sweep_scan(idx, 0.1, (0.0, 0.0), (0.25, 0.55), 0.0, [0.0, np.pi / 2, np.pi, -np.pi / 2], 5.0).round(12)
    array([0.45, 5.  , 5.  , 5.  ])
    """
    a = np.asarray(angles_rad, dtype=float).reshape(-1)
    u = uniform_beams(a)
    if u is None:
        raise InputError("sweep_scan", "angles_rad", "must be uniformly spaced and increasing")
    org = np.asarray(origin_xy_m, dtype=float).reshape(2)
    p = np.asarray(sensor_xy_m, dtype=float).reshape(2)
    res = float(resolution_m)
    inv_res = 1.0 / res  # cell coordinates exactly as the DDA kernels form them
    h, w = index.shape
    if out is None:
        out = np.empty(a.size)
    sweep_kernel(index.tile_start, index.cell_ix, index.cell_iy, index.occupied, h, w, index.tiles_x,
                  index.tiles_y, (p[0] - org[0]) * inv_res, (p[1] - org[1]) * inv_res, math.cos(heading_rad),
                  math.sin(heading_rad), np.cos(a), np.sin(a), u[0], u[1], u[2], float(range_max_m) * inv_res,
                  res, float(range_max_m), out)
    return out
