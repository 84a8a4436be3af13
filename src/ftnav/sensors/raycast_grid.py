"""Exact ray casting into an occupancy raster (Amanatides-Woo grid traversal).

Grid convention (Nav2, see :mod:`ftnav.world.grid`): ``origin_xy_m`` is the lower-left corner of
cell ``(0, 0)``, arrays are indexed ``occupied[iy, ix]`` and row 0 is the bottom row.

Semantics of a ray from ``o`` along the unit direction ``u`` with range limit ``R``:

* the range is the exact distance ``t`` to the first point where the ray enters an occupied
  cell (the cell boundary it crosses), i.e. the smallest ``t >= 0`` with ``o + t u`` in the closed
  square of an occupied cell; no stepping error, only float rounding;
* ``R`` when no occupied cell is entered before ``t = R`` (a hit exactly at ``R`` also reads
  ``R``);
* ``0`` when the ray starts inside an occupied cell (the cell is the one ``world_to_cell``
  gives, i.e. ``floor`` of the cell coordinates);
* everything outside the raster is free: a ray that leaves the map returns ``R`` (no return),
  and a ray that starts outside the map is traced from the point where it enters it.

The traversal visits exactly the cells the ray passes through (Amanatides & Woo 1987), computing
every boundary crossing afresh as ``(boundary - o) / u`` so the returned distance carries no
accumulated error. A ray through a cell corner reads the same distance whichever of the two
cells it is said to visit first (both are entered at the corner).

Speed: on a raster prepared once (:func:`prepare_raycast_grid`, a :class:`RaycastGrid`), open
space is crossed by sphere tracing on a precomputed lower bound of the distance to the nearest
occupied cell (exact square-to-square distance), and the exact DDA takes over within a cell of
obstacles, so results are identical to the plain DDA; rays from one origin are traced in
interleaved pairs so that their dependent memory loads overlap. :class:`GridRayCaster` holds a
prepared raster and the beam trigonometry for a simulated laser.

``cast_rays_grid`` is the public function: a serial numba kernel for small batches, a ``prange``
kernel over poses for large ones (the particle filter's case). ``cast_rays_grid_reference`` is
the brute-force numpy version (slab test of every occupied cell) the kernels are tested against.
``cells_along_ray`` / ``ray_cells_kernel`` give the cells a segment visits (the occupancy
mapper's traversal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import binary_dilation, distance_transform_edt

from ftnav.errors import InputError
from ftnav.sensors.raycast_sweep import (
    TILE,
    index_arrays,
    items_in_range_per_tile,
    prepare_sweep,
    sweep_kernel,
    uniform_beams,
)
from ftnav.world.grid import Grid

__all__ = [
    "GridRayCaster",
    "RaycastGrid",
    "prepare_raycast_grid",
    "cast_rays_grid",
    "cast_scan_grid",
    "cells_along_ray",
    "ray_cells_kernel",
]

_FILE = "cast_rays_grid"
#: Batches of at least this many rays go to the parallel kernel when ``parallel`` is None.
PARALLEL_MIN_RAYS = 4096


#: Non-zero direction components smaller than this are raised to it, sign kept: ``1/d`` of a
#: subnormal ``d`` overflows to inf and ``0 * inf`` is NaN, which stalled the traversal (a hang
#: found by the property test). The step direction (which side of a boundary the ray is on) is
#: kept; the position error is below 1e-12 cells per cell travelled.
_TINY = 1e-12


@njit(cache=True, inline="always")
def _clean(d):
    if d == 0.0 or d >= _TINY or d <= -_TINY:
        return d
    return _TINY if d > 0.0 else -_TINY


@njit(cache=True, inline="always")
def _entry(h, w, gx, gy, dx, dy, tlim):
    """Clip the ray to the raster box. Returns ``(t0, t1, inv_dx, inv_dy)`` in cell units;
    ``t0 >= t1`` means the ray never enters the raster before ``tlim``."""
    t0 = 0.0
    t1 = tlim
    if dx != 0.0:
        inv_dx = 1.0 / dx
        ta = (0.0 - gx) * inv_dx
        tb = (w - gx) * inv_dx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    else:
        inv_dx = np.inf
        if not (0.0 <= gx < w):
            t1 = -1.0
    if dy != 0.0:
        inv_dy = 1.0 / dy
        ta = (0.0 - gy) * inv_dy
        tb = (h - gy) * inv_dy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    else:
        inv_dy = np.inf
        if not (0.0 <= gy < h):
            t1 = -1.0
    return t0, t1, inv_dx, inv_dy


@njit(cache=True, inline="always")
def _start_cell(h, w, gx, gy, dx, dy, t0):
    if t0 > 0.0:
        px = gx + t0 * dx
        py = gy + t0 * dy
    else:
        px = gx
        py = gy
    ix = min(max(int(math.floor(px)), 0), w - 1)
    iy = min(max(int(math.floor(py)), 0), h - 1)
    return ix, iy


@njit(cache=True, inline="always")
def _axis_step(i, g, d, inv_d):
    """DDA state along one axis from cell ``i`` at coordinate ``g`` (cells) with direction
    component ``d``: ``(step, next boundary, ray distance to it)``."""
    if d > 0.0:
        b = float(i + 1)
        return 1, b, (b - g) * inv_d
    if d < 0.0:
        b = float(i)
        return -1, b, (b - g) * inv_d
    return 0, 0.0, np.inf


@njit(cache=True)
def _cast_one(occ, h, w, gx, gy, dx, dy, tlim):
    """First occupied-cell entry distance (cell units) of one ray, or -1 when none before
    ``tlim``. ``occ`` is the flattened ``(H * W,)`` uint8 raster."""
    dx = _clean(dx)
    dy = _clean(dy)
    t0, t1, inv_dx, inv_dy = _entry(h, w, gx, gy, dx, dy, tlim)
    if t0 >= t1 and not (t0 == 0.0 and t1 == 0.0):
        return -1.0
    ix, iy = _start_cell(h, w, gx, gy, dx, dy, t0)
    sx, bx, tx = _axis_step(ix, gx, dx, inv_dx)
    sy, by, ty = _axis_step(iy, gy, dy, inv_dy)
    idx = iy * w + ix
    t = t0
    while True:
        if occ[idx]:
            return max(t, t0)
        if tx <= ty:
            t = tx
            ix += sx
            if t >= tlim or ix < 0 or ix >= w:
                return -1.0
            idx += sx
            bx += sx
            tx = (bx - gx) * inv_dx
        else:
            t = ty
            iy += sy
            if t >= tlim or iy < 0 or iy >= h:
                return -1.0
            idx += sy * w
            by += sy
            ty = (by - gy) * inv_dy


_JMIN = 1.0  # jump when the safe distance is at least this many cells (else DDA steps)


@njit(cache=True)
def _skip_continue(q, h, w, gx, gy, dx, dy, inv_dx, inv_dy, t0, t1, t, ix, iy):
    """The distance-skip traversal from state ``(t, ix, iy)`` (``t`` inside cell ``(ix, iy)``)."""
    sx = 1 if dx > 0.0 else (-1 if dx < 0.0 else 0)
    sy = 1 if dy > 0.0 else (-1 if dy < 0.0 else 0)
    while True:
        idx = iy * w + ix
        v = q[idx]
        while v >= _JMIN:
            t += v
            if t >= t1:
                return -1.0
            # t < t1 keeps the point inside the closed raster box, so the coordinates are
            # >= -rounding and truncation equals floor after the clamp
            ix = min(int(gx + t * dx), w - 1)
            iy = min(int(gy + t * dy), h - 1)
            idx = iy * w + ix
            v = q[idx]
        _, bx, tx = _axis_step(ix, gx, dx, inv_dx)  # sx, sy are the signs of dx, dy
        _, by, ty = _axis_step(iy, gy, dy, inv_dy)
        while True:
            if v < 0.0:
                return max(t, t0)
            if v >= _JMIN:
                break
            # leaving the raster along x happens exactly at t = (W or 0 - gx) / dx >= t1
            # (same expression as in _entry), so t >= t1 also guards the index
            if tx <= ty:
                t = tx
                if t >= t1:
                    return -1.0
                ix += sx
                idx += sx
                bx += sx
                tx = (bx - gx) * inv_dx
            else:
                t = ty
                if t >= t1:
                    return -1.0
                iy += sy
                idx += sy * w
                by += sy
                ty = (by - gy) * inv_dy
            v = q[idx]


@njit(cache=True)
def _cast_one_skip(q, h, w, gx, gy, dx, dy, tlim):
    """As :func:`_cast_one` over a skip raster ``q`` ``(H * W,)`` float32: negative = occupied,
    else a lower bound (cells) on the distance from any point of the cell to any occupied cell.
    Open space is crossed in jumps of that length (sphere tracing); near obstacles it falls back
    to exact DDA steps, so the result is the plain DDA's."""
    dx = _clean(dx)
    dy = _clean(dy)
    t0, t1, inv_dx, inv_dy = _entry(h, w, gx, gy, dx, dy, tlim)
    if t0 >= t1 and not (t0 == 0.0 and t1 == 0.0):
        return -1.0
    ix, iy = _start_cell(h, w, gx, gy, dx, dy, t0)
    return _skip_continue(q, h, w, gx, gy, dx, dy, inv_dx, inv_dy, t0, t1, t0, ix, iy)


@njit(cache=True)
def _cast_pair_skip(q, h, w, gx, gy, dxa, dya, dxb, dyb, tlim):
    """Two rays from one origin: their open-space jumps are interleaved so that the two
    dependent load chains overlap in the CPU, then each finishes alone. Same results as two
    :func:`_cast_one_skip` calls."""
    dxa = _clean(dxa)
    dya = _clean(dya)
    dxb = _clean(dxb)
    dyb = _clean(dyb)
    a0, a1, ia_x, ia_y = _entry(h, w, gx, gy, dxa, dya, tlim)
    b0, b1, ib_x, ib_y = _entry(h, w, gx, gy, dxb, dyb, tlim)
    if (a0 >= a1 and not (a0 == 0.0 and a1 == 0.0)) or (
            b0 >= b1 and not (b0 == 0.0 and b1 == 0.0)):
        return (_cast_one_skip(q, h, w, gx, gy, dxa, dya, tlim),
                _cast_one_skip(q, h, w, gx, gy, dxb, dyb, tlim))
    ax, ay = _start_cell(h, w, gx, gy, dxa, dya, a0)
    bx, by = _start_cell(h, w, gx, gy, dxb, dyb, b0)
    ta = a0
    tb = b0
    va = q[ay * w + ax]
    vb = q[by * w + bx]
    ra = 0.0  # 0: running, -1: no return
    rb = 0.0
    while va >= _JMIN and vb >= _JMIN:
        ta += va
        tb += vb
        if ta >= a1:
            ra = -1.0
        else:
            ax = min(int(gx + ta * dxa), w - 1)
            ay = min(int(gy + ta * dya), h - 1)
        if tb >= b1:
            rb = -1.0
        else:
            bx = min(int(gx + tb * dxb), w - 1)
            by = min(int(gy + tb * dyb), h - 1)
        if ra < 0.0 or rb < 0.0:
            break
        va = q[ay * w + ax]
        vb = q[by * w + bx]
    if ra < 0.0:
        out_a = -1.0
    else:
        out_a = _skip_continue(q, h, w, gx, gy, dxa, dya, ia_x, ia_y, a0, a1, ta, ax, ay)
    if rb < 0.0:
        out_b = -1.0
    else:
        out_b = _skip_continue(q, h, w, gx, gy, dxb, dyb, ib_x, ib_y, b0, b1, tb, bx, by)
    return out_a, out_b


@njit(cache=True)
def _rays_from(occ, skip, h, w, res, gx, gy, c, s, ca, sa, q, tlim, range_max, out, p):
    """All beams ``ca[q], sa[q]`` rotated by ``(c, s)`` from cell coordinates ``(gx, gy)``
    into ``out[p]``; distance-skip rays go in interleaved pairs."""
    m = ca.shape[1]
    i = 0
    if skip:
        while i + 1 < m:
            dxa = c * ca[q, i] - s * sa[q, i]
            dya = s * ca[q, i] + c * sa[q, i]
            dxb = c * ca[q, i + 1] - s * sa[q, i + 1]
            dyb = s * ca[q, i + 1] + c * sa[q, i + 1]
            ta, tb = _cast_pair_skip(occ, h, w, gx, gy, dxa, dya, dxb, dyb, tlim)
            out[p, i] = range_max if ta < 0.0 else min(ta * res, range_max)
            out[p, i + 1] = range_max if tb < 0.0 else min(tb * res, range_max)
            i += 2
    while i < m:
        dx = c * ca[q, i] - s * sa[q, i]
        dy = s * ca[q, i] + c * sa[q, i]
        if skip:
            t = _cast_one_skip(occ, h, w, gx, gy, dx, dy, tlim)
        else:
            t = _cast_one(occ, h, w, gx, gy, dx, dy, tlim)
        out[p, i] = range_max if t < 0.0 else min(t * res, range_max)
        i += 1


@njit(cache=True)
def _cast_serial(occ, skip, h, w, res, x0, y0, ox, oy, cth, sth, ca, sa, range_max, out):
    stride = 0 if ca.shape[0] == 1 else 1
    inv_res = 1.0 / res
    tlim = range_max * inv_res
    for p in range(ox.shape[0]):
        _rays_from(occ, skip, h, w, res, (ox[p] - x0) * inv_res, (oy[p] - y0) * inv_res,
                   cth[p], sth[p], ca, sa, p * stride, tlim, range_max, out, p)


@njit(cache=True, parallel=True)
def _cast_parallel(occ, skip, h, w, res, x0, y0, ox, oy, cth, sth, ca, sa, range_max, out):
    stride = 0 if ca.shape[0] == 1 else 1
    inv_res = 1.0 / res
    tlim = range_max * inv_res
    for p in prange(ox.shape[0]):
        _rays_from(occ, skip, h, w, res, (ox[p] - x0) * inv_res, (oy[p] - y0) * inv_res,
                   cth[p], sth[p], ca, sa, p * stride, tlim, range_max, out, p)

@dataclass(frozen=True, slots=True)
class RaycastGrid:
    """A bool raster prepared for fast casting (reuse it while the map does not change).

    Attributes
    ----------
    skip : (H, W) float32 array
        -1 = occupied; otherwise a lower bound (cells) on the distance from any point of the
        cell to any occupied cell: the exact square-to-square distance, i.e. the Euclidean
        distance transform of the occupied cells dilated by their 8 neighbours (the nearest
        point of the 3x3 block around an occupied cell centre is a cell centre), lowered by
        1e-3 cell against rounding.
    """

    skip: NDArray[np.float32]

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.skip.shape[0]), int(self.skip.shape[1]))


def prepare_raycast_grid(occupied: ArrayLike) -> RaycastGrid:
    """Precompute the skip raster of a bool ``occupied`` ``(H, W)`` (one dilation and one
    Euclidean distance transform, O(H W)); pass the result to :func:`cast_rays_grid`.

    >>> occ = np.zeros((1, 6), dtype=bool); occ[0, 0] = True
    >>> np.round(prepare_raycast_grid(occ).skip.astype(float), 3).tolist()
    [[-1.0, 0.0, 0.999, 1.999, 2.999, 3.999]]
    """
    occ = np.asarray(occupied)
    if occ.ndim != 2 or occ.size == 0 or occ.dtype != np.bool_:
        raise InputError("prepare_raycast_grid", "occupied",
                         f"must be a non-empty (H, W) bool array, got {occ.dtype} {occ.shape}")
    if not occ.any():
        return RaycastGrid(np.full(occ.shape, 1e9, dtype=np.float32))
    near = binary_dilation(occ, structure=np.ones((3, 3), dtype=bool))
    safe = np.maximum(distance_transform_edt(~near) - 1e-3, 0.0).astype(np.float32)
    safe[occ] = -1.0
    return RaycastGrid(np.ascontiguousarray(safe))


def _check_common(occupied: ArrayLike | RaycastGrid, resolution_m: float, origin_xy_m: ArrayLike,
                  range_max_m: float) -> tuple[NDArray, bool, int, int, float, float]:
    if isinstance(occupied, RaycastGrid):
        occ = occupied.skip
        skip = True
    else:
        occ = np.asarray(occupied)
        skip = False
        if occ.dtype != np.bool_:
            raise InputError(_FILE, "occupied",
                             f"must be a bool array (True = occupied), got {occ.dtype}")
    if occ.ndim != 2 or occ.size == 0:
        raise InputError(_FILE, "occupied",
                         f"must be a non-empty (H, W) array, got shape {occ.shape}")
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise InputError(_FILE, "resolution_m", f"must be a positive number, got {resolution_m}")
    if not (np.isfinite(range_max_m) and range_max_m > 0):
        raise InputError(_FILE, "range_max_m", f"must be a positive number, got {range_max_m}")
    org = np.asarray(origin_xy_m, dtype=float).reshape(-1)
    if org.shape != (2,) or not np.all(np.isfinite(org)):
        raise InputError(_FILE, "origin_xy_m", f"must be 2 finite numbers, got {origin_xy_m!r}")
    h, w = occ.shape
    flat = np.ascontiguousarray(occ).reshape(-1)
    if not skip:
        flat = flat.view(np.uint8)
    return flat, skip, int(h), int(w), float(org[0]), float(org[1])


def cast_rays_grid(
    occupied: ArrayLike | RaycastGrid,
    resolution_m: float,
    origin_xy_m: ArrayLike,
    origins: ArrayLike,
    angles_rad: ArrayLike,
    range_max_m: float,
    *,
    parallel: bool | None = None,
) -> NDArray[np.float64]:
    """Exact ranges of rays cast into a bool raster (see the module docstring for semantics).

    Parameters
    ----------
    occupied : (H, W) bool array or RaycastGrid
        True = occupied; ``occupied[iy, ix]``, row 0 at the bottom. A :class:`RaycastGrid`
        from :func:`prepare_raycast_grid` gives the same ranges several times faster.
    resolution_m : float
        Cell side (m).
    origin_xy_m : (2,)
        World position of the lower-left corner of cell (0, 0) (m).
    origins : (N, 2) or (N, 3) array (a single (2,) or (3,) row is promoted to N = 1)
        Ray origins ``[x, y]`` (m), or poses ``[x, y, theta]`` (m, rad).
    angles_rad : (M,) or (N, M) array
        Beam angles (rad): world-frame with ``(N, 2)`` origins, relative to each pose's heading
        with ``(N, 3)`` poses. ``(M,)`` is shared by every origin.
    range_max_m : float
        Range limit (m); returned where nothing is hit.
    parallel : bool or None
        Use the ``prange`` kernel over origins; None picks it for batches of at least
        ``PARALLEL_MIN_RAYS`` rays and ``N > 1``.

    Returns
    -------
    (N, M) float64 array of ranges (m).

    Examples
    --------
    >>> occ = np.zeros((10, 10), dtype=bool); occ[:, 7] = True   # a wall at x in [0.7, 0.8)
    >>> cast_rays_grid(occ, 0.1, (0.0, 0.0), [[0.25, 0.55]], [0.0, np.pi, np.pi / 2], 5.0).round(12)
    array([[0.45, 5.  , 5.  ]])
    >>> cast_rays_grid(occ, 0.1, (0.0, 0.0), [[0.75, 0.5, 0.0]], [1.0], 5.0).tolist()
    [[0.0]]
    """
    occ, skip, h, w, x0, y0 = _check_common(occupied, resolution_m, origin_xy_m, range_max_m)
    o = np.asarray(origins, dtype=float)
    if o.ndim == 1:
        o = o[None, :]
    if o.ndim != 2 or o.shape[1] not in (2, 3):
        raise InputError(_FILE, "origins", f"must be (N, 2) points or (N, 3) poses, got {o.shape}")
    if not np.all(np.isfinite(o)):
        raise InputError(_FILE, "origins", "must be finite")
    n = o.shape[0]
    a = np.asarray(angles_rad, dtype=float)
    if a.ndim == 0:
        a = a[None]
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[0] not in (1, n):
        raise InputError(_FILE, "angles_rad", f"must be (M,) or (N, M) with N = {n}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(_FILE, "angles_rad", "must be finite")
    if o.shape[1] == 3:
        cth, sth = np.cos(o[:, 2]), np.sin(o[:, 2])
    else:
        cth, sth = np.ones(n), np.zeros(n)
    ca = np.ascontiguousarray(np.cos(a))
    sa = np.ascontiguousarray(np.sin(a))
    out = np.empty((n, a.shape[1]))
    if parallel is None:
        parallel = n > 1 and n * a.shape[1] >= PARALLEL_MIN_RAYS
    kern = _cast_parallel if parallel else _cast_serial
    kern(occ, skip, h, w, float(resolution_m), x0, y0, np.ascontiguousarray(o[:, 0]),
         np.ascontiguousarray(o[:, 1]), cth, sth, ca, sa, float(range_max_m), out)
    return out


#: A scan uses the angular sweep (:mod:`ftnav.sensors.raycast_sweep`) instead of the DDA when the
#: sweep's items (face segments and isolated cells) within range number at most this many per
#: beam. Measured on the benchmark's maps (rooms, boxes, 0.2 / 1 / 5 % clutter, an empty hall,
#: the simulator's grid world; 360 beams, 10 m at 0.05 m): the sweep costs about 13-18 us per
#: item per beam, the skip DDA 40-130 us per scan; items per beam are 0.2-0.8 on the maps of
#: rooms and boxes, 2.7 in 1 % clutter (sweep 3x faster), 14.5 in 5 % clutter (DDA 3.5x faster).
SWEEP_MAX_ITEMS_PER_BEAM = 4.0


class GridRayCaster:
    """A laser in a static bool grid world: the skip raster, the sweep index and the beam
    trigonometry are prepared once, so a scan costs the kernel and little else (the
    simulator's case).

    Each scan is cast by the distance-skip DDA or, for uniformly spaced beams where few obstacle
    cells lie within range (sparse clutter, open halls), by the angular sweep of
    :mod:`ftnav.sensors.raycast_sweep`; both give the exact first-entry distance (identical
    except where a ray grazes a cell corner or edge, decided by rounding). ``method`` forces one:
    ``"auto"`` (default; by the sweep's items within range of the origin's tile, see
    ``SWEEP_MAX_ITEMS_PER_BEAM``), ``"dda"`` or ``"sweep"``.

    Parameters
    ----------
    grid : Grid
        ``bool`` data (True = occupied).
    angles_rad : (M,) array
        Robot-frame beam bearings (rad).
    range_max_m : float
        Range limit (m).
    mount_x_m : float
        Sensor offset ahead of the pose along its heading (m).
    method : {"auto", "dda", "sweep"}
        How scans are cast (``"sweep"`` needs uniformly spaced bearings).

    Examples
    --------
    >>> g = Grid(np.pad(np.zeros((8, 8), dtype=bool), 1, constant_values=True), 0.5)
    >>> GridRayCaster(g, [0.0, np.pi / 2], 10.0).scan([2.5, 2.5, 0.0]).tolist()
    [2.0, 2.0]
    """

    def __init__(self, grid: Grid, angles_rad: ArrayLike, range_max_m: float,
                 mount_x_m: float = 0.0, method: str = "auto") -> None:
        if grid.data.dtype != np.bool_:
            raise InputError("GridRayCaster", "grid.data",
                             f"must be bool (True = occupied), got {grid.data.dtype}")
        a = np.asarray(angles_rad, dtype=float).reshape(-1)
        if a.size == 0 or not np.all(np.isfinite(a)):
            raise InputError("GridRayCaster", "angles_rad", "must be a non-empty finite array")
        if not (np.isfinite(range_max_m) and range_max_m > 0):
            raise InputError("GridRayCaster", "range_max_m", f"must be > 0, got {range_max_m}")
        self.grid = grid
        self.angles_rad = a
        self.range_max_m = float(range_max_m)
        self.mount_x_m = float(mount_x_m)
        if method not in ("auto", "dda", "sweep"):
            raise InputError("GridRayCaster", "method", f"must be auto, dda or sweep, got {method!r}")
        beams = uniform_beams(a)
        if method == "sweep" and beams is None:
            raise InputError("GridRayCaster", "angles_rad", "the sweep needs uniformly spaced bearings")
        self.prepared = prepare_raycast_grid(grid.data)
        self._q = self.prepared.skip.reshape(-1)
        self._ca = np.ascontiguousarray(np.cos(a)[None, :])
        self._sa = np.ascontiguousarray(np.sin(a)[None, :])
        self.method = method
        sweep = prepare_sweep(grid.data) if beams is not None and method != "dda" else None
        use = np.zeros((1, 1), dtype=np.bool_)
        if sweep is not None:
            k = items_in_range_per_tile(sweep, self.range_max_m / grid.resolution_m)
            use = np.ones(k.shape, dtype=np.bool_) if method == "sweep" else k <= SWEEP_MAX_ITEMS_PER_BEAM * a.size
        # the arguments every scan passes to _scan_many, fixed at construction
        self._grid_args = (
            index_arrays(sweep) if sweep is not None else _NO_SWEEP, use, sweep is not None,
            sweep.tiles_x if sweep is not None else 1, sweep.tiles_y if sweep is not None else 1,
            self._q, self.prepared.shape[0], self.prepared.shape[1], float(grid.resolution_m),
            float(grid.origin_xy_m[0]), float(grid.origin_xy_m[1]))
        self._beam_args = beams if beams is not None else (0.0, 1.0, False)

    def uses_sweep(self, pose: ArrayLike) -> bool:
        """Whether a scan from ``pose`` ``(3,)`` is cast by the sweep (else by the skip DDA)."""
        x, y, th = (float(v) for v in np.asarray(pose, dtype=float).reshape(3))
        _, use, sweep_ok, _, _, _, h, w, res, x0, y0 = self._grid_args
        _, _, gx, gy = _sensor_cell(x, y, th, self.mount_x_m, x0, y0, 1.0 / res)
        return bool(_tile_uses_sweep(use, sweep_ok, h, w, gx, gy))

    def scan(self, pose: ArrayLike) -> NDArray[np.float64]:
        """Ranges ``(M,)`` (m) from one robot ``pose`` ``(3,)``."""
        if isinstance(pose, np.ndarray) and pose.shape == (3,):
            x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        else:
            x, y, th = (float(v) for v in np.asarray(pose, dtype=float).reshape(3))
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise InputError("GridRayCaster", "pose", f"must be finite, got {pose!r}")
        out = np.empty((1, self._ca.shape[1]))
        _scan_many_serial(*self._grid_args, np.array([[x, y, th]]), self.mount_x_m, self._ca, self._sa,
                          *self._beam_args, self.range_max_m, out)
        return out[0]

    def scan_batch(self, poses: ArrayLike, parallel: bool | None = None) -> NDArray[np.float64]:
        """Ranges ``(N, M)`` (m) from robot poses ``(N, 3)``: row ``i`` equals ``scan(poses[i])``
        (the same kernel), over both cores for large N (``parallel`` None: from
        ``PARALLEL_MIN_RAYS`` rays)."""
        p = np.ascontiguousarray(np.atleast_2d(np.asarray(poses, dtype=float)))
        if p.ndim != 2 or p.shape[1] != 3:
            raise InputError("GridRayCaster", "poses", f"must be (N, 3), got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise InputError("GridRayCaster", "poses", "must be finite")
        m = self._ca.shape[1]
        out = np.empty((p.shape[0], m))
        if parallel is None:
            parallel = p.shape[0] > 1 and p.shape[0] * m >= PARALLEL_MIN_RAYS
        (_scan_many_parallel if parallel else _scan_many_serial)(
            *self._grid_args, p, self.mount_x_m, self._ca, self._sa, *self._beam_args, self.range_max_m, out)
        return out


@njit(cache=True)
def _sensor_cell(px, py, th, mount, x0, y0, inv_res):  # pragma: no cover
    """``(cos th, sin th, gx, gy)``: the sensor ``mount`` ahead of pose ``(px, py, th)``, in cell
    coordinates."""
    c = math.cos(th)
    s = math.sin(th)
    return c, s, (px + mount * c - x0) * inv_res, (py + mount * s - y0) * inv_res


@njit(cache=True)
def _tile_uses_sweep(use, sweep_ok, h, w, gx, gy):  # pragma: no cover
    """The caster's method choice for a sensor at cell coordinates ``(gx, gy)``."""
    return sweep_ok and 0.0 <= gx < w and 0.0 <= gy < h and use[int(gy) // TILE, int(gx) // TILE]


def _scan_many(arrays, use, sweep_ok, tiles_x, tiles_y, q, h, w, res, x0, y0, poses, mount, ca, sa, a0, step,
               full, range_max, out):  # pragma: no cover
    """``GridRayCaster`` scans for each pose ``(N, 3)`` into ``out`` ``(N, M)``, the method chosen
    per pose (compiled twice: serial and over ``prange``)."""
    inv_res = 1.0 / res
    tlim = range_max * inv_res
    for i in prange(poses.shape[0]):
        c, s, gx, gy = _sensor_cell(poses[i, 0], poses[i, 1], poses[i, 2], mount, x0, y0, inv_res)
        if _tile_uses_sweep(use, sweep_ok, h, w, gx, gy):
            sweep_kernel(arrays, h, w, tiles_x, tiles_y, gx, gy, c, s, ca[0], sa[0], a0, step, full, tlim, res,
                         range_max, out[i])
        else:
            _rays_from(q, True, h, w, res, gx, gy, c, s, ca, sa, 0, tlim, range_max, out, i)


_scan_many_serial = njit(cache=True)(_scan_many)
_scan_many_parallel = njit(cache=True, parallel=True)(_scan_many)
_NO_SWEEP = (np.zeros(2, np.int64), np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(2, np.int64),
             np.zeros(0, np.uint8), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(1, np.uint8))


def cast_scan_grid(
    grid: Grid,
    pose: ArrayLike,
    angles_rad: ArrayLike,
    range_max_m: float,
    mount_x_m: float = 0.0,
) -> NDArray[np.float64]:
    """One laser scan ``(M,)`` (m) in a bool :class:`Grid` from a robot ``pose`` ``(3,)``.

    ``angles_rad`` ``(M,)`` are robot-frame bearings; the sensor sits ``mount_x_m`` ahead of the
    pose along its heading.

    >>> g = Grid(np.pad(np.zeros((8, 8), dtype=bool), 1, constant_values=True), 0.5)
    >>> cast_scan_grid(g, [2.5, 2.5, 0.0], [0.0, np.pi / 2], 10.0, mount_x_m=0.25).tolist()
    [1.75, 2.0]
    """
    if grid.data.dtype != np.bool_:
        raise InputError(_FILE, "grid.data",
                         f"must be bool (True = occupied), got {grid.data.dtype}")
    p = np.asarray(pose, dtype=float).reshape(-1)
    if p.shape != (3,):
        raise InputError(_FILE, "pose", f"must be (3,) [x, y, theta], got {p.shape}")
    p = np.array([p[0] + mount_x_m * np.cos(p[2]), p[1] + mount_x_m * np.sin(p[2]), p[2]])
    return cast_rays_grid(grid.data, grid.resolution_m, grid.origin_xy_m, p[None, :],
                          np.asarray(angles_rad, dtype=float).reshape(-1), range_max_m,
                          parallel=False)[0]


def cast_rays_grid_reference(
    occupied: ArrayLike,
    resolution_m: float,
    origin_xy_m: ArrayLike,
    origins: ArrayLike,
    angles_rad: ArrayLike,
    range_max_m: float,
) -> NDArray[np.float64]:
    """Brute-force reference of :func:`cast_rays_grid`: slab test against every occupied cell.

    Same arguments and result (N, M); directions are ``cos/sin(theta + angle)`` computed directly.
    Cost O(N M K) for K occupied cells: for tests only.
    """
    occ = np.asarray(occupied, dtype=bool)
    iy, ix = np.nonzero(occ)
    x0, y0 = (float(v) for v in np.asarray(origin_xy_m, dtype=float).reshape(2))
    lo_x = x0 + ix * resolution_m
    lo_y = y0 + iy * resolution_m
    hi_x = x0 + (ix + 1) * resolution_m
    hi_y = y0 + (iy + 1) * resolution_m
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    a = np.asarray(angles_rad, dtype=float)
    a = np.broadcast_to(a if a.ndim == 2 else a[None, :], (o.shape[0], a.shape[-1]))
    th = o[:, 2:3] if o.shape[1] == 3 else np.zeros((o.shape[0], 1))
    ang = th + a
    out = np.full(ang.shape, float(range_max_m))
    if ix.size == 0:
        return out
    for p in range(o.shape[0]):
        dx = np.cos(ang[p])[:, None]
        dy = np.sin(ang[p])[:, None]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            tx1 = (lo_x[None, :] - o[p, 0]) / dx
            tx2 = (hi_x[None, :] - o[p, 0]) / dx
            ty1 = (lo_y[None, :] - o[p, 1]) / dy
            ty2 = (hi_y[None, :] - o[p, 1]) / dy
        # a ray parallel to an axis and exactly on a cell edge runs in the cell above (right of)
        # the edge: cells are half-open [lo, hi), the DDA's floor convention
        inside_x = (o[p, 0] >= lo_x) & (o[p, 0] < hi_x)
        inside_y = (o[p, 1] >= lo_y) & (o[p, 1] < hi_y)
        txn = np.where(dx == 0, np.where(inside_x, -np.inf, np.inf), np.minimum(tx1, tx2))
        txf = np.where(dx == 0, np.where(inside_x, np.inf, -np.inf), np.maximum(tx1, tx2))
        tyn = np.where(dy == 0, np.where(inside_y, -np.inf, np.inf), np.minimum(ty1, ty2))
        tyf = np.where(dy == 0, np.where(inside_y, np.inf, -np.inf), np.maximum(ty1, ty2))
        tn = np.maximum(np.maximum(txn, tyn), 0.0)
        tf = np.minimum(txf, tyf)
        hit = tn <= tf
        t = np.where(hit, tn, np.inf).min(axis=1)
        out[p] = np.minimum(t, range_max_m)
    return out


@njit(cache=True)
def ray_cells_kernel(h, w, gx, gy, dx, dy, tlen, out_ix, out_iy):
    """Cells a ray visits from cell coordinates ``(gx, gy)`` along unit ``(dx, dy)`` while the
    entry distance is below ``tlen`` (cell units).

    Writes them in order into ``out_ix``/``out_iy`` (each at least ``H + W + 2`` long) and
    returns ``(count, reached)``: ``reached`` is False when the ray left the raster before
    ``tlen`` (then the last cell is a border cell, not the end cell). Only in-raster cells are
    written; a ray starting outside is traced from its entry point.
    """
    dx = _clean(dx)
    dy = _clean(dy)
    t0, t1, inv_dx, inv_dy = _entry(h, w, gx, gy, dx, dy, tlen)
    if t0 >= t1:
        return 0, False
    ix, iy = _start_cell(h, w, gx, gy, dx, dy, t0)
    sx, bx, tx = _axis_step(ix, gx, dx, inv_dx)
    sy, by, ty = _axis_step(iy, gy, dy, inv_dy)
    k = 0
    cap = out_ix.shape[0]
    while k < cap:
        out_ix[k] = ix
        out_iy[k] = iy
        k += 1
        if tx <= ty:
            if tx >= tlen:
                return k, True
            ix += sx
            if ix < 0 or ix >= w:
                return k, False
            bx += sx
            tx = (bx - gx) * inv_dx
        else:
            if ty >= tlen:
                return k, True
            iy += sy
            if iy < 0 or iy >= h:
                return k, False
            by += sy
            ty = (by - gy) * inv_dy
    return k, False


def cells_along_ray(
    resolution_m: float,
    origin_xy_m: ArrayLike,
    shape: tuple[int, int],
    start_xy_m: ArrayLike,
    end_xy_m: ArrayLike,
) -> tuple[NDArray[np.int64], NDArray[np.int64], bool]:
    """Cells ``(ix (K,), iy (K,))`` the segment ``start -> end`` visits, in order, and whether the
    last one is the cell containing ``end`` (False when the segment leaves the raster).

    A segment ending exactly on a cell face ends in the cell *before* the face.

    >>> ix, iy, reached = cells_along_ray(1.0, (0.0, 0.0), (4, 4), [0.5, 0.5], [2.5, 1.5])
    >>> ix.tolist(), iy.tolist(), reached
    ([0, 1, 1, 2], [0, 0, 1, 1], True)
    """
    s = np.asarray(start_xy_m, dtype=float).reshape(2)
    e = np.asarray(end_xy_m, dtype=float).reshape(2)
    org = np.asarray(origin_xy_m, dtype=float).reshape(2)
    h, w = int(shape[0]), int(shape[1])
    d = e - s
    length = float(np.hypot(d[0], d[1]))
    ix = np.empty(h + w + 2, dtype=np.int64)
    iy = np.empty(h + w + 2, dtype=np.int64)
    g = (s - org) / resolution_m
    if length == 0.0:
        cx, cy = int(np.floor(g[0])), int(np.floor(g[1]))
        if 0 <= cx < w and 0 <= cy < h:
            return np.array([cx]), np.array([cy]), True
        return np.zeros(0, np.int64), np.zeros(0, np.int64), False
    u = d / length
    k, reached = ray_cells_kernel(h, w, g[0], g[1], u[0], u[1], length / resolution_m, ix, iy)
    return ix[:k].copy(), iy[:k].copy(), bool(reached)
