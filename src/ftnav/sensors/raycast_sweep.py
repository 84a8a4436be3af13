"""Exact grid ray casting by an angular sweep over the obstacle boundary: many beams, one origin.

The grid DDA (:mod:`ftnav.sensors.raycast_grid`) walks every beam cell by cell: tens of cell
visits per beam in open rooms and in sparse clutter. A laser scan is many beams from *one*
origin, so the problem can be turned around: for every piece of obstacle boundary within range,
find the beams whose direction passes over it (from the bearings of its ends) and keep, per
beam, the smallest entry distance. That minimum is exactly the DDA's answer (the first occupied
cell a ray enters is the one it enters first), and the entry distance is computed with the same
expression the DDA uses for a boundary crossing, ``(boundary - origin) / direction`` in cell
units, so the two agree to the last bit except for rays that graze a cell corner or run along a
cell edge, where which cell is "first" is decided by float rounding in either method.

The boundary is indexed once (:func:`prepare_sweep`) as

* **face segments**: maximal runs of cell faces that border free space (a wall side, a box
  side), split at tile boundaries. A ray enters a cell through a face that faces its origin, so
  only faces seen from the front are tested; an interior cell can only be entered through an
  occupied neighbour, entered no later, so interior cells are never looked at;
* **isolated cells** (all four neighbours free), tested as squares (a slab test).

Items are bucketed in square tiles so that a scan looks only at tiles within range.

Cost: O(items in range + beams x items each covers) per scan, against O(beams x cells each
crosses) for the DDA. :func:`items_in_range_per_tile` lets the caller pick (see
:class:`ftnav.sensors.raycast_grid.GridRayCaster`).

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

__all__ = ["SweepIndex", "items_in_range_per_tile", "index_arrays", "prepare_sweep", "sweep_kernel", "sweep_scan",
           "uniform_beams"]

TILE = 16
"""Tile side (cells) of the bucket grid."""


@dataclass(frozen=True, slots=True)
class SweepIndex:
    """The obstacle boundary of a bool raster, bucketed in ``TILE x TILE`` tiles (CSR layouts).

    Two kinds of items: **isolated cells** (occupied, all four neighbours free), tile ``t``
    holding ``cell_ix/cell_iy[cell_start[t]:cell_start[t + 1]]``; and **face segments**, maximal
    runs of cell faces that border free space (split at tile boundaries), tile ``t`` holding
    ``seg_*[seg_start[t]:seg_start[t + 1]]``. ``seg_kind``: 0 = faces looking toward -x (the
    left side of their cells, on the line ``x = seg_line``, entered by rays with ``dx > 0``),
    1 = toward +x, 2 = toward -y, 3 = toward +y; the run covers ``[seg_lo, seg_hi]`` along the
    other axis (cells). ``occupied`` is the raster as ``(H * W,)`` uint8 (the origin-cell
    test); ``counts`` ``(tiles_y, tiles_x)`` the items per tile (cost estimates).
    """

    cell_start: NDArray[np.int64]
    cell_ix: NDArray[np.int32]
    cell_iy: NDArray[np.int32]
    seg_start: NDArray[np.int64]
    seg_kind: NDArray[np.uint8]
    seg_line: NDArray[np.float64]
    seg_lo: NDArray[np.float64]
    seg_hi: NDArray[np.float64]
    counts: NDArray[np.int64]
    occupied: NDArray[np.uint8]
    shape: tuple[int, int]
    tiles_x: int
    tiles_y: int


def _csr(tile: NDArray[np.int64], n_tiles: int) -> tuple[NDArray[np.int64], NDArray[np.intp], NDArray[np.int64]]:
    order = np.argsort(tile, kind="stable")
    counts = np.bincount(tile, minlength=n_tiles).astype(np.int64)
    start = np.zeros(n_tiles + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return start, order, counts


def _runs(mask: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """Runs of True along axis 1 of ``mask``, broken at multiples of ``TILE``:
    ``(row, first, last)`` (last inclusive)."""
    col = np.arange(mask.shape[1])
    prev = np.zeros_like(mask)
    prev[:, 1:] = mask[:, :-1]
    nxt = np.zeros_like(mask)
    nxt[:, :-1] = mask[:, 1:]
    first = mask & (~prev | (col % TILE == 0)[None, :])
    last = mask & (~nxt | (col % TILE == TILE - 1)[None, :])
    r0, c0 = np.nonzero(first)
    _, c1 = np.nonzero(last)  # same row-major order: the k-th start pairs with the k-th end
    return r0, c0, c1


def prepare_sweep(occupied: ArrayLike) -> SweepIndex:
    """Index the obstacle boundary of ``occupied`` ``(H, W)`` bool (True = occupied).

    >>> occ = np.zeros((4, 5), dtype=bool); occ[1:4, 1:4] = True; occ[0, 0] = True
    >>> idx = prepare_sweep(occ)
    >>> int(idx.cell_start[-1]), int(idx.seg_start[-1])   # one isolated cell, the block's 4 sides
    (1, 4)
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0 or occ.dtype != np.bool_:
        raise InputError("prepare_sweep", "occupied",
                         f"must be a non-empty (H, W) bool array, got {occ.dtype} {occ.shape}")
    h, w = occ.shape
    tiles_x, tiles_y = -(-w // TILE), -(-h // TILE)
    n_tiles = tiles_x * tiles_y
    pad = np.pad(occ, 1, constant_values=False)  # outside the raster is free
    free_l, free_r = ~pad[1:-1, :-2], ~pad[1:-1, 2:]
    free_b, free_t = ~pad[:-2, 1:-1], ~pad[2:, 1:-1]
    isolated = occ & free_l & free_r & free_b & free_t
    iy, ix = np.nonzero(isolated)
    c_start, c_order, c_counts = _csr((iy // TILE) * tiles_x + ix // TILE, n_tiles)
    kinds, lines, los, his, tiles = [], [], [], [], []
    for kind, free in enumerate((free_l, free_r, free_b, free_t)):
        faces = occ & free & ~isolated
        if kind < 2:  # vertical faces: runs along y in one column
            col, a, b = _runs(faces.T)
            line = col + (kind == 1)
            tile = (a // TILE) * tiles_x + col // TILE
        else:  # horizontal faces: runs along x in one row
            row, a, b = _runs(faces)
            line = row + (kind == 3)
            tile = (row // TILE) * tiles_x + a // TILE
        kinds.append(np.full(a.size, kind, dtype=np.uint8))
        lines.append(line.astype(np.float64))
        los.append(a.astype(np.float64))
        his.append(b.astype(np.float64) + 1.0)
        tiles.append(tile)
    s_start, s_order, s_counts = _csr(np.concatenate(tiles).astype(np.int64), n_tiles)
    return SweepIndex(
        c_start, ix[c_order].astype(np.int32), iy[c_order].astype(np.int32),
        s_start, np.concatenate(kinds)[s_order], np.concatenate(lines)[s_order],
        np.concatenate(los)[s_order], np.concatenate(his)[s_order],
        (c_counts + s_counts).reshape(tiles_y, tiles_x),
        np.ascontiguousarray(occ).reshape(-1).view(np.uint8), (int(h), int(w)), int(tiles_x), int(tiles_y))


def items_in_range_per_tile(index: SweepIndex, range_cells: float) -> NDArray[np.float64]:
    """``(tiles_y, tiles_x)``: items (face segments and isolated cells) in the tiles whose
    centres lie within ``range_cells`` of each tile's centre, about the number a scan from that
    tile visits (the sweep's cost, used to choose between it and the DDA).

    >>> occ = np.zeros((40, 40), dtype=bool); occ[0, ::2] = True   # 20 isolated cells in a row
    >>> items_in_range_per_tile(prepare_sweep(occ), 20.0).astype(int).tolist()
    [[16, 20, 12], [8, 8, 4], [0, 0, 0]]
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


@njit(cache=True, inline="always")
def _slab(lo, g, d, inv_d):  # pragma: no cover
    """Entry and exit distances (cell units) of a ray from ``g`` with direction component ``d``
    across the cell slab ``[lo, lo + 1]``; empty (``inf, -inf``) when parallel outside it. A ray
    parallel to the axis exactly on a cell edge runs in the cell above / right of it."""
    if d != 0.0:
        ta = (lo - g) * inv_d
        tb = (lo + 1.0 - g) * inv_d
        return min(ta, tb), max(ta, tb)
    if lo <= g < lo + 1.0:
        return -np.inf, np.inf
    return np.inf, -np.inf


@njit(cache=True, inline="always")
def _beam_range(lo, hi, th0, inv_step, m, full):  # pragma: no cover
    """Beam indices ``k`` whose world bearing ``th0 + k step`` lies in ``[lo, hi]`` (rad, an
    arc shorter than 2 pi): ``(k_lo, k_hi, k_lo2, k_hi2)``; with ``full`` the indices may run
    past ``[0, m)`` and are taken modulo ``m``, else the second range covers the arc one turn
    down (empty ranges have ``k_hi < k_lo``)."""
    two_pi = 2.0 * math.pi
    u = lo - th0
    while u < 0.0:
        u += two_pi
    while u >= two_pi:
        u -= two_pi
    v = u + (hi - lo)
    klo = int(math.ceil(u * inv_step))
    khi = int(math.floor(v * inv_step))
    if full:
        if khi - klo + 1 > m:
            return 0, m - 1, 1, 0
        return klo, khi, 1, 0
    return max(klo, 0), min(khi, m - 1), max(int(math.ceil((u - two_pi) * inv_step)), 0), \
        min(int(math.floor((v - two_pi) * inv_step)), m - 1)


@njit(cache=True)
def sweep_kernel(arrays, h, w, tiles_x, tiles_y, gx, gy, c, s, ca, sa, a0, step, full, tlim, res,
                 range_max, out):  # pragma: no cover
    """One scan into ``out`` ``(M,)`` (m). ``arrays``: the :class:`SweepIndex` arrays
    ``(cell_start, cell_ix, cell_iy, seg_start, seg_kind, seg_line, seg_lo, seg_hi, occupied)``;
    ``(gx, gy)``: sensor position in cell units (``(xy - origin) * (1 / res)``, as the DDA
    kernels); ``(c, s)``: cos and sin of the heading; ``ca, sa`` ``(M,)``: cos and sin of the
    robot-frame bearings ``a0 + k step``; ``full``: the beams span the full circle; ``tlim``:
    the range in cells."""
    cell_start, cell_ix, cell_iy, seg_start, seg_kind, seg_line, seg_lo, seg_hi, occ = arrays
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
    th0 = math.atan2(s, c) + a0  # world bearing of beam 0
    inv_step = 1.0 / step
    tl2 = tlim * tlim
    half_pi = 0.5 * math.pi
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
            # face segments: the ray enters a cell through a face toward its origin
            for q in range(seg_start[t], seg_start[t + 1]):
                kind = seg_kind[q]
                lo = seg_lo[q]
                hi = seg_hi[q]
                vertical = kind < 2  # a face on a line x = const (else y = const)
                entering = 1.0 if kind == 0 or kind == 2 else -1.0  # sign of the direction that enters it
                # "across" is the axis the face line crosses, "along" the axis it runs on
                g_across, g_along = (gx, gy) if vertical else (gy, gx)
                off = seg_line[q] - g_across  # the face line, relative to the origin
                if off * entering < 0.0:
                    continue  # seen from behind
                e = max(lo - g_along, 0.0, g_along - hi)
                if off * off + e * e >= tl2:
                    continue
                if vertical:
                    pa = _atan2_fast(lo - gy, off)
                    pb = _atan2_fast(hi - gy, off)
                    centre = 0.0 if kind == 0 else math.pi
                else:
                    pa = _atan2_fast(off, lo - gx)
                    pb = _atan2_fast(off, hi - gx)
                    centre = half_pi if kind == 2 else -half_pi
                # the arc of the face as seen from the origin lies in the half-plane of the
                # rays that can enter it: measure both ends from that half-plane's centre
                da = (pa - centre + math.pi) % two_pi - math.pi
                db = (pb - centre + math.pi) % two_pi - math.pi
                k1, k2, k3, k4 = _beam_range(centre + min(da, db) - 1e-4, centre + max(da, db) + 1e-4, th0,
                                             inv_step, m, full)
                d_across, inv_across, d_along = (dxs, ixs, dys) if vertical else (dys, iys, dxs)
                for rng_i in range(2):
                    ka, kb = (k1, k2) if rng_i == 0 else (k3, k4)
                    for k in range(ka, kb + 1):
                        kk = k % m if full else k
                        if not d_across[kk] * entering > 0.0:
                            continue
                        tt = off * inv_across[kk]  # = (line - g) / d, the DDA's boundary crossing
                        if tt < tlim and tt < best[kk]:
                            u = g_along + tt * d_along[kk]
                            if lo <= u <= hi:
                                best[kk] = tt
            # isolated cells: a slab test of the closed square
            for q in range(cell_start[t], cell_start[t + 1]):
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
                            dphi = (_atan2_fast(cyo, cxo) - phi + math.pi) % two_pi - math.pi
                            half = max(half, abs(dphi))
                    half += 1e-4
                k1, k2, k3, k4 = _beam_range(phi - half, phi + half, th0, inv_step, m, full)
                for rng_i in range(2):
                    ka, kb = (k1, k2) if rng_i == 0 else (k3, k4)
                    for k in range(ka, kb + 1):
                        kk = k % m if full else k
                        txn, txf = _slab(lx, gx, dxs[kk], ixs[kk])
                        tyn, tyf = _slab(ly, gy, dys[kk], iys[kk])
                        tn = max(txn, tyn, 0.0)
                        if tn <= min(txf, tyf) and tn < tlim and tn < best[kk]:
                            best[kk] = tn
    for k in range(m):
        b = best[k]
        out[k] = range_max if b == np.inf else min(b * res, range_max)


def index_arrays(index: SweepIndex) -> tuple[NDArray, ...]:
    """The arrays :func:`sweep_kernel` takes, in its order."""
    return (index.cell_start, index.cell_ix, index.cell_iy, index.seg_start, index.seg_kind, index.seg_line,
            index.seg_lo, index.seg_hi, index.occupied)


def sweep_scan(index: SweepIndex, resolution_m: float, origin_xy_m: ArrayLike, sensor_xy_m: ArrayLike,
               heading_rad: float, angles_rad: ArrayLike, range_max_m: float,
               out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Ranges ``(M,)`` (m) of uniformly spaced beams ``angles_rad`` (robot frame, see
    :func:`uniform_beams`) from the sensor at ``sensor_xy_m`` with heading ``heading_rad``.

    >>> occ = np.zeros((10, 10), dtype=bool); occ[:, 7] = True   # a wall at x in [0.7, 0.8)
    >>> idx = prepare_sweep(occ)
    >>> sweep_scan(idx, 0.1, (0.0, 0.0), (0.25, 0.55), 0.0, [-np.pi / 2, 0.0, np.pi / 2, np.pi], 5.0).round(12)
    array([5.  , 0.45, 5.  , 5.  ])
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
    sweep_kernel(index_arrays(index), h, w, index.tiles_x, index.tiles_y, (p[0] - org[0]) * inv_res,
                 (p[1] - org[1]) * inv_res, math.cos(heading_rad), math.sin(heading_rad), np.cos(a), np.sin(a),
                 u[0], u[1], u[2], float(range_max_m) * inv_res, res, float(range_max_m), out)
    return out
