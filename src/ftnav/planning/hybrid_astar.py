"""SE(2) planning for polygon footprints: hybrid A* after Nav2's Smac Hybrid-A*, for a
differential drive (it may also reverse and turn in place).

Search
------
Nodes are ``(search cell, heading bin)``: the plane is cut into square search cells of
``k * resolution_m`` (``k`` the integer nearest to ``search_resolution_m / resolution_m``) and
the heading into ``angle_bins`` bins. Each node keeps the continuous pose that reached it
first or most cheaply (the pose is never snapped to the bin); the heading of a child is the
parent's heading plus a multiple of the bin size.

Motion primitives (Smac's Dubins / Reeds-Shepp tables, in search cells): the turning angle
``2 asin(sqrt(2) / (2 R))`` (``R`` = ``min_turning_radius_m`` in search cells), rounded up to a
whole number ``n`` of bins, so every primitive leaves its cell; straight: the chord of that arc;
left and right arcs of ``n`` bins on radius ``R``; the same three backwards when
``allow_reverse``; and, for a differential drive, in-place rotations by one bin when
``allow_rotate_in_place``.

Costs (Smac's ``NodeHybrid::getTraversalCost``): a primitive of length ``L`` (m; the arc length
for arcs) costs ``L * (1 + cost_penalty * c / 252)`` with ``c`` the cost-map value at the child
pose's cell; arcs are multiplied by ``non_straight_penalty`` (plus ``change_penalty`` when the
turn direction changes), reverse moves by ``reverse_penalty``. An in-place rotation by ``dth``
costs ``rotation_penalty * min_turning_radius_m * |dth|`` (the arc a turn of ``dth`` would take,
weighted), times the same cost factor. (Smac's ``retrospective_penalty`` is not used.)

Heuristic: the larger of (a) the cost-to-go of a 2-D Dijkstra from the goal on the search
grid with the same cost penalty (Smac's obstacle heuristic; a search cell is blocked only when
the footprint certainly collides at every position inside it, so the 2-D problem is a
relaxation), and (b) the straight-line distance from the search cell to the goal.

Analytic expansion (Smac's, with the diff-drive's own shortest motion instead of a Dubins
curve): every ``max(1, h / (search cell * analytic_expansion_ratio))`` expansions within
``analytic_expansion_max_length_m`` of the goal, the node tries to turn in place towards the
goal (or away from it, to back up to it, when reversing is allowed; the one needing the
smaller turn first), drive straight to it, and turn to the goal heading (when one is given).
The shot is rejected when it collides or when a pose on the straight part farther than twice
the circumscribed radius from the goal sits on a cost above ``analytic_expansion_max_cost``;
without ``allow_rotate_in_place`` only shots that need no turn count. A node in the goal's
search cell (and heading bin, when a goal heading is given) also ends the search with one
checked step to the exact goal pose (Smac's goal condition).

Collision
---------
Every motion is checked with the exact footprint check of
:mod:`ftnav.planning.footprint_check` at poses interpolated so that no footprint point moves
more than ``max_step_m`` (default one map cell) between checks: position linearly, heading
along the shorter way. Two exact shortcuts (from a Euclidean distance map of the lethal cells)
skip the cell scan: a pose whose circumscribed disc is clear of every lethal cell is free, and
one whose inscribed disc holds a lethal cell centre collides. The returned path is checked once
more end to end with :func:`ftnav.planning.footprint_check.trajectory_first_collision`; the
planner never returns a path that fails it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field

from ftnav.config import NonNegFloat, NonNegInt, PosFloat, PosInt, config_dataclass
from ftnav.errors import GoalOccupied, NoPath, OutOfMap, StartOccupied
from ftnav.geometry import wrap_to_pi
from ftnav.planning.astar import _pop, _sift_up, cost_to_go
from ftnav.planning.costmap import inflate
from ftnav.planning.footprint_check import (
    _next_lethal,
    _pose_to_grid,
    _posed_max,
    check_footprint,
    footprint_cost,
    trajectory_first_collision,
)
from ftnav.planning.layers import LETHAL, MAX_NON_OBSTACLE, NO_INFORMATION, footprint_radii
from ftnav.world.grid import Grid

__all__ = ["HybridAStarConfig", "SE2Plan", "plan_se2", "plan_se2_result", "motion_primitives"]

_HALF_DIAG = 0.7071067811865476  # half a cell diagonal (cells)


_EvenBins = Annotated[PosInt, Field(ge=4, multiple_of=2)]  # heading bins: an even count >= 4
_AtLeastOne = Annotated[float, Field(ge=1, allow_inf_nan=False)]  # a penalty factor >= 1


@config_dataclass
class HybridAStarConfig:
    """Parameters of :func:`plan_se2` (Smac Hybrid-A* names and defaults where Smac has them).

    Attributes
    ----------
    search_resolution_m : float
        Side of a search cell (m), rounded to a whole number of map cells (at least one).
    angle_bins : int
        Heading bins (Smac ``angle_quantization_bins``, 72).
    min_turning_radius_m : float
        Radius of the arc primitives (m) (Smac 0.4).
    non_straight_penalty, change_penalty, reverse_penalty, cost_penalty : float
        Smac's penalties (1.2, 0.0, 2.0, 2.0).
    rotation_penalty : float
        Weight of an in-place rotation (Smac Lattice's ``rotation_penalty``, 5.0); see the
        module docstring.
    allow_reverse, allow_rotate_in_place : bool
        Which primitives the differential drive may use.
    allow_unknown : bool
        Unknown cells (255) are traversable with cost 252 (Smac's default True); else lethal.
    analytic_expansion_ratio : float
        Smac 3.5.
    analytic_expansion_max_length_m : float
        Smac 3.0.
    analytic_expansion_max_cost : int
        Smac 200.
    max_iterations : int
        Node expansions before giving up (Smac 1,000,000).
    max_step_m : float or None
        Largest motion of any footprint point between two checked poses (m); None = one map
        cell.
    """

    search_resolution_m: PosFloat = 0.05
    angle_bins: _EvenBins = 72
    min_turning_radius_m: PosFloat = 0.4
    non_straight_penalty: _AtLeastOne = 1.2
    change_penalty: NonNegFloat = 0.0
    reverse_penalty: _AtLeastOne = 2.0
    cost_penalty: NonNegFloat = 2.0
    rotation_penalty: NonNegFloat = 5.0
    allow_reverse: bool = True
    allow_rotate_in_place: bool = True
    allow_unknown: bool = True
    analytic_expansion_ratio: PosFloat = 3.5
    analytic_expansion_max_length_m: PosFloat = 3.0
    analytic_expansion_max_cost: Annotated[NonNegInt, Field(le=255)] = 200
    max_iterations: PosInt = 1_000_000
    max_step_m: PosFloat | None = None


@dataclass(frozen=True, slots=True)
class SE2Plan:
    """Result of :func:`plan_se2_result`.

    Attributes
    ----------
    path : (N, 3) float64
        Poses ``[x_m, y_m, theta_rad]`` (theta wrapped to [-pi, pi)), the start first, the goal
        last; consecutive poses are one primitive (or one analytic step) apart.
    reverse : (N,) bool
        True where the motion into the pose is driven backwards.
    expanded : int
        Nodes expanded.
    cost : float
        Search cost of the path up to the analytic expansion (m, penalties included).
    """

    path: NDArray[np.float64]
    reverse: NDArray[np.bool_]
    expanded: int
    cost: float


# primitive kinds
_STRAIGHT, _TURN, _ROTATE = 0, 1, 2


def motion_primitives(
    search_resolution_m: float, config: HybridAStarConfig
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """The primitive table: ``(P, 4)`` float ``[dx_m, dy_m, dtheta_rad, length_m]`` in the
    node's frame, ``(P,)`` kind (0 straight, 1 arc, 2 in-place rotation), ``(P,)`` reverse.

    >>> t, kind, rev = motion_primitives(0.05, HybridAStarConfig())
    >>> t.shape, kind.tolist(), rev.tolist()
    ((8, 4), [0, 1, 1, 0, 1, 1, 2, 2], [False, False, False, True, True, True, False, False])
    >>> round(float(np.degrees(t[1, 2])), 6)  # 3 bins of 5 degrees
    15.0
    """
    B = config.angle_bins
    bin_rad = 2 * math.pi / B
    R = config.min_turning_radius_m / search_resolution_m  # search cells
    arg = math.sqrt(2.0) / (2 * R)
    angle = 2 * math.asin(arg) if arg <= 1 else bin_rad
    inc = 1 if angle < bin_rad else math.ceil(angle / bin_rad - 1e-12)
    angle = inc * bin_rad
    dx = R * math.sin(angle) * search_resolution_m
    dy = R * (1 - math.cos(angle)) * search_resolution_m
    chord = math.hypot(dx, dy)
    arc = config.min_turning_radius_m * angle
    rows = [(chord, 0.0, 0.0, chord, _STRAIGHT, False),
            (dx, dy, angle, arc, _TURN, False),
            (dx, -dy, -angle, arc, _TURN, False)]
    if config.allow_reverse:
        rows += [(-chord, 0.0, 0.0, chord, _STRAIGHT, True),
                 (-dx, dy, -angle, arc, _TURN, True),
                 (-dx, -dy, angle, arc, _TURN, True)]
    if config.allow_rotate_in_place:
        rot = config.rotation_penalty * config.min_turning_radius_m * bin_rad
        rows += [(0.0, 0.0, bin_rad, rot, _ROTATE, False),
                 (0.0, 0.0, -bin_rad, rot, _ROTATE, False)]
    table = np.array([r[:4] for r in rows], dtype=np.float64)
    kind = np.array([r[4] for r in rows], dtype=np.int64)
    rev = np.array([r[5] for r in rows], dtype=np.bool_)
    return table, kind, rev


# ---------------------------------------------------------------------------------------------
# kernels (coordinates in metres relative to the map origin)
# ---------------------------------------------------------------------------------------------


@nb.njit(cache=True, inline="always")
def _wrap(a):
    """Wrap to [-pi, pi): the arithmetic of :func:`ftnav.geometry.wrap_to_pi`."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# zone map values: FAR = no lethal cell within reach of any point of the cell, so every pose
# (any heading) and every motion of length <= lmax from it is free and in the map; CLEAR = every
# pose (any heading) with its base point in the cell is free and in the map; CORE = the cell
# lies within the inscribed radius of a lethal cell centre, so every pose there collides
_FAR, _CLEAR, _NEAR, _CORE = 0, 1, 2, 3


@nb.njit(cache=True)
def _pose_free(coll, nxt, zone, res, fp, x, y, th, px, py, dummy):
    """Exact: the footprint at (x, y, th) (m from the origin) touches no cell of cost
    >= LETHAL and stays in the map."""
    H, W = coll.shape
    ix = int(math.floor(x / res))
    iy = int(math.floor(y / res))
    if ix < 0 or iy < 0 or ix >= W or iy >= H:
        return False
    z = zone[iy, ix]
    if z <= _CLEAR:
        return True
    if z == _CORE:
        return False
    _pose_to_grid(fp, x, y, th, 0.0, 0.0, res, px, py)
    return _posed_max(coll, px, py, LETHAL, dummy, False, nxt, True) < LETHAL


@nb.njit(cache=True)
def _motion_free(coll, nxt, zone, lmax, res, fp, rc, x0, y0, t0, x1, y1, dth, max_step,
                 px, py, dummy):
    """Exact at every pose interpolated from (x0, y0, t0) to (x1, y1, t0 + dth) so that no
    footprint point moves more than ``max_step`` (m); the first pose is assumed checked."""
    H, W = coll.shape
    L = math.hypot(x1 - x0, y1 - y0)
    ix = int(math.floor(x0 / res))
    iy = int(math.floor(y0 / res))
    if 0 <= ix < W and 0 <= iy < H and zone[iy, ix] == _FAR and L <= lmax:
        return True
    move = L + rc * abs(dth)
    m = max(int(math.ceil(move / max_step)), 1)
    for jj in range(m):
        j = m if jj == 0 else jj  # the end pose first: most collisions show there
        f = j / m
        if not _pose_free(coll, nxt, zone, res, fp, x0 + f * (x1 - x0), y0 + f * (y1 - y0),
                          t0 + f * dth, px, py, dummy):
            return False
    return True


@nb.njit(cache=True)
def _analytic(coll, nxt, zone, lmax, res, fp, rc, x, y, th, gx, gy, gth, use_gth, bin_rad, sres,
              max_cost, max_step, backwards, allow_rot, px, py, dummy):
    """Turn in place to face the goal (away from it when ``backwards``), drive straight to it
    (backwards), turn to the goal heading. Without ``allow_rot`` only a shot that needs no
    turn is accepted. Returns (ok, poses (M, 3) without the start pose, reverse (M,))."""
    dist = math.hypot(gx - x, gy - y)
    if dist > 1e-9:
        phi = math.atan2(gy - y, gx - x) + (math.pi if backwards else 0.0)
        d1 = _wrap(phi - th)
    else:
        phi = th
        d1 = 0.0
    d3 = _wrap(gth - phi) if use_gth else 0.0
    n1 = int(math.ceil(abs(d1) / bin_rad - 1e-9)) if abs(d1) > 1e-12 else 0
    n2 = int(math.ceil(dist / sres - 1e-9)) if dist > 1e-9 else 0
    n3 = int(math.ceil(abs(d3) / bin_rad - 1e-9)) if abs(d3) > 1e-12 else 0
    out = np.empty((n1 + n2 + n3, 3), dtype=np.float64)
    rev = np.zeros(n1 + n2 + n3, dtype=np.bool_)
    if not allow_rot and n1 + n3 > 0:
        return False, out[:0], rev[:0]
    k = 0
    cx, cy, ct = x, y, th
    for j in range(1, n1 + 1):
        nt = th + d1 * j / n1
        if not _motion_free(coll, nxt, zone, lmax, res, fp, rc, cx, cy, ct, cx, cy, nt - ct,
                            max_step, px, py, dummy):
            return False, out[:0], rev[:0]
        ct = nt
        out[k, 0], out[k, 1], out[k, 2] = cx, cy, ct
        k += 1
    ct = th + d1
    far2 = (2.0 * rc) ** 2
    H, W = coll.shape
    for j in range(1, n2 + 1):
        nx = x + (gx - x) * j / n2
        ny = y + (gy - y) * j / n2
        if not _motion_free(coll, nxt, zone, lmax, res, fp, rc, cx, cy, ct, nx, ny, 0.0,
                            max_step, px, py, dummy):
            return False, out[:0], rev[:0]
        if (gx - nx) ** 2 + (gy - ny) ** 2 > far2:
            ix = int(math.floor(nx / res))
            iy = int(math.floor(ny / res))
            if 0 <= ix < W and 0 <= iy < H and coll[iy, ix] > max_cost:
                return False, out[:0], rev[:0]
        cx, cy = nx, ny
        out[k, 0], out[k, 1], out[k, 2] = cx, cy, ct
        rev[k] = backwards
        k += 1
    base = ct
    for j in range(1, n3 + 1):
        nt = base + d3 * j / n3
        if not _motion_free(coll, nxt, zone, lmax, res, fp, rc, cx, cy, ct, cx, cy, nt - ct,
                            max_step, px, py, dummy):
            return False, out[:0], rev[:0]
        ct = nt
        out[k, 0], out[k, 1], out[k, 2] = cx, cy, ct
        k += 1
    return True, out[:k], rev[:k]


@nb.njit(cache=True)
def _goal_step(coll, nxt, zone, lmax, res, fp, rc, x, y, th, gx, gy, gth, use_gth, max_step,
               px, py, dummy):
    """The last short motion from a node in the goal's search cell (and heading bin) to the
    exact goal pose, interpolated and checked. Returns (ok, poses (1, 3), reverse (1,))."""
    out = np.empty((1, 3), dtype=np.float64)
    rev = np.zeros(1, dtype=np.bool_)
    dth = _wrap(gth - th) if use_gth else 0.0
    out[0, 0], out[0, 1], out[0, 2] = gx, gy, th + dth
    # the step is at most a search-cell diagonal: drive it forwards or backwards, whichever
    # the heading points along
    rev[0] = (gx - x) * math.cos(th) + (gy - y) * math.sin(th) < 0
    ok = _motion_free(coll, nxt, zone, lmax, res, fp, rc, x, y, th, gx, gy, dth, max_step,
                      px, py, dummy)
    return ok, out, rev


@nb.njit(cache=True)
def _search(coll, nxt, zone, lmax, res, hfield, sres, fp, rc, prim, pkind, prev, B,
            sx, sy, sth, gx, gy, gth, use_gth,
            non_straight, change_pen, reverse_pen, cost_pen,
            ratio, max_len, max_cost, max_iter, max_step, allow_back, allow_rot):
    """Hybrid A*. Returns (status, expanded, cost, poses (M, 3), reverse (M,)); status 0 found,
    1 open list exhausted, 2 iteration limit, 3 start unreachable in the 2-D relaxation."""
    Hs, Ws = hfield.shape
    bin_rad = 2.0 * math.pi / B
    N = Hs * Ws * B
    # only ``pos`` is initialised (-2 = never reached, -1 = closed, >= 0 = heap slot); the
    # other per-node arrays are written when a node is first reached
    pos = np.full(N, -2, dtype=np.int32)
    g = np.empty(N, dtype=np.float64)
    parent = np.empty(N, dtype=np.int64)
    nx_ = np.empty(N, dtype=np.float64)
    ny_ = np.empty(N, dtype=np.float64)
    nt_ = np.empty(N, dtype=np.float64)
    ndir = np.empty(N, dtype=np.int8)
    nrev = np.empty(N, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap, dtype=np.float64)
    hh = np.empty(cap, dtype=np.float64)
    hn = np.empty(cap, dtype=np.int64)
    K = fp.shape[0]
    px = np.empty(K, dtype=np.float64)
    py = np.empty(K, dtype=np.float64)
    dummy = np.zeros((1, 1), dtype=np.uint8)
    H, W = coll.shape
    gcx = gx / sres
    gcy = gy / sres
    gcell = int(math.floor(gcy)) * Ws + int(math.floor(gcx))
    gbin = int(math.floor(_wrap(gth) / bin_rad + 0.5)) % B
    empty_p = np.empty((0, 3), dtype=np.float64)
    empty_r = np.empty(0, dtype=np.bool_)

    ix = int(math.floor(sx / sres))
    iy = int(math.floor(sy / sres))
    hs = hfield[iy, ix]
    if not math.isfinite(hs):
        return 3, 0, 0.0, empty_p, empty_r
    b = int(math.floor(_wrap(sth) / bin_rad + 0.5)) % B
    s = (iy * Ws + ix) * B + b
    g[s] = 0.0
    parent[s] = -1
    nx_[s], ny_[s], nt_[s] = sx, sy, sth
    ndir[s] = 0
    nrev[s] = False
    hf[0], hh[0], hn[0] = hs, hs, s
    pos[s] = 0
    size = 1
    expanded = 0
    countdown = 0
    while size > 0:
        u = _pop(size, hf, hh, hn, pos)
        size -= 1
        expanded += 1
        if expanded > max_iter:
            return 2, expanded, 0.0, empty_p, empty_r
        ux, uy, ut = nx_[u], ny_[u], nt_[u]
        ucell = u // B
        hu = hfield[ucell // Ws, ucell % Ws]
        # goal reached: in the goal's search cell (and heading bin), one checked step to it
        tail = empty_p
        trev = empty_r
        ok = False
        if ucell == gcell and (not use_gth or u % B == gbin):
            ok, tail, trev = _goal_step(coll, nxt, zone, lmax, res, fp, rc, ux, uy, ut, gx, gy,
                                        gth, use_gth, max_step, px, py, dummy)
        # analytic expansion
        if not ok and math.hypot(gx - ux, gy - uy) <= max_len:
            countdown -= 1
            if countdown <= 0:
                countdown = max(int(hu / (sres * ratio)), 1)
                # forwards first unless facing away from the goal (and reversing is allowed)
                back_first = allow_back and math.cos(math.atan2(gy - uy, gx - ux) - ut) < 0
                for attempt in range(2 if allow_back else 1):
                    back = back_first if attempt == 0 else not back_first
                    ok, tail, trev = _analytic(coll, nxt, zone, lmax, res, fp, rc, ux, uy, ut,
                                               gx, gy, gth, use_gth, bin_rad, sres, max_cost,
                                               max_step, back, allow_rot, px, py, dummy)
                    if ok:
                        break
        if ok:
            n = 0
            v = u
            while v >= 0:
                n += 1
                v = parent[v]
            M = n + tail.shape[0]
            poses = np.empty((M, 3), dtype=np.float64)
            revs = np.zeros(M, dtype=np.bool_)
            v = u
            i = n - 1
            while v >= 0:
                poses[i, 0], poses[i, 1], poses[i, 2] = nx_[v], ny_[v], nt_[v]
                revs[i] = nrev[v]
                i -= 1
                v = parent[v]
            poses[n:] = tail
            revs[n:] = trev
            return 0, expanded, g[u], poses, revs
        gu = g[u]
        c_th = math.cos(ut)
        s_th = math.sin(ut)
        for p in range(prim.shape[0]):
            dth = prim[p, 2]
            x2 = ux + c_th * prim[p, 0] - s_th * prim[p, 1]
            y2 = uy + s_th * prim[p, 0] + c_th * prim[p, 1]
            t2 = ut + dth
            jx = int(math.floor(x2 / sres))
            jy = int(math.floor(y2 / sres))
            if jx < 0 or jy < 0 or jx >= Ws or jy >= Hs:
                continue
            h2 = hfield[jy, jx]
            if not math.isfinite(h2):
                continue
            b2 = int(math.floor(_wrap(t2) / bin_rad + 0.5)) % B
            v = (jy * Ws + jx) * B + b2
            if v == u or pos[v] == -1:
                continue
            fx = int(math.floor(x2 / res))
            fy = int(math.floor(y2 / res))
            if fx < 0 or fy < 0 or fx >= W or fy >= H:
                continue
            c = coll[fy, fx]
            tc = prim[p, 3] * (1.0 + cost_pen * c / 252.0)
            kind = pkind[p]
            d = 0
            if kind == 1:
                d = 1 if (dth > 0) != prev[p] else -1
                if ndir[u] == d:
                    tc *= non_straight
                else:
                    tc *= non_straight + change_pen
            if prev[p]:
                tc *= reverse_pen
            g2 = gu + tc
            if pos[v] >= 0 and g2 >= g[v]:
                continue
            if not _motion_free(coll, nxt, zone, lmax, res, fp, rc, ux, uy, ut, x2, y2, dth, max_step,
                                px, py, dummy):
                continue
            # the heuristic of the search cell's centre: the straight-line part
            ex = (jx + 0.5) - gcx
            ey = (jy + 0.5) - gcy
            hd = max(math.hypot(ex, ey) - _HALF_DIAG, 0.0) * sres
            h = max(h2, hd)
            g[v] = g2
            parent[v] = u
            nx_[v], ny_[v], nt_[v] = x2, y2, t2
            ndir[v] = d
            nrev[v] = prev[p]
            if pos[v] >= 0:
                i = pos[v]
                hf[i] = g2 + h
                _sift_up(i, hf, hh, hn, pos)
            else:
                if size == cap:
                    cap *= 2
                    hf2 = np.empty(cap, dtype=np.float64)
                    hh2 = np.empty(cap, dtype=np.float64)
                    hn2 = np.empty(cap, dtype=np.int64)
                    hf2[:size] = hf[:size]
                    hh2[:size] = hh[:size]
                    hn2[:size] = hn[:size]
                    hf, hh, hn = hf2, hh2, hn2
                hf[size], hh[size], hn[size] = g2 + h, h, v
                _sift_up(size, hf, hh, hn, pos)
                size += 1
    return 1, expanded, 0.0, empty_p, empty_r


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------


def _origin_inside(fp: NDArray[np.float64]) -> bool:
    """Even-odd test of the base-frame origin against the footprint."""
    inside = False
    q = np.roll(fp, -1, axis=0)
    for (ax, ay), (bx, by) in zip(fp, q, strict=True):
        if (ay > 0) != (by > 0) and 0 < ax + (0 - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return inside


@nb.njit(cache=True)
def _block_reduce(zone, coll, k):
    """Per ``k x k`` block: whether every cell is CORE, and the smallest cost (partial blocks
    at the top and right edges hold fewer cells)."""
    H, W = coll.shape
    Hs = (H + k - 1) // k
    Ws = (W + k - 1) // k
    core = np.ones((Hs, Ws), dtype=np.bool_)
    cmin = np.full((Hs, Ws), 255.0)
    for iy in range(H):
        by = iy // k
        for ix in range(W):
            bx = ix // k
            if zone[iy, ix] != _CORE:
                core[by, bx] = False
            c = coll[iy, ix]
            if c < cmin[by, bx]:
                cmin[by, bx] = c
    return core, cmin


def _zone_map(lethal: NDArray[np.bool_], ri_cells: float, rc_cells: float,
              reach_cells: float) -> NDArray[np.uint8]:
    """FAR / CLEAR / NEAR / CORE per cell (see ``_FAR``) from exact disk dilations of the lethal
    cells (:func:`ftnav.planning.costmap.inflate`, centre-to-centre distances ``d``, cells).

    A point ``p`` of a cell is within half a diagonal of its centre and a lethal cell's points
    within half a diagonal of its centre, so the clearance from ``p`` to every lethal cell is at
    least ``d - sqrt(2)``. FAR: ``d > reach`` with ``reach`` = circumscribed radius + the
    longest motion checked at once + ``sqrt(2)``. CLEAR: ``d > rc + sqrt(2)``. Cells whose
    radius leaves the map are downgraded (NEAR). CORE (only when the base point lies inside the
    footprint, ``ri_cells > 0``): the cell is lethal, or ``d <= ri - sqrt(2)/2`` (less a
    margin): for any ``p`` of the cell that lethal centre lies inside the inscribed disc, so the
    footprint covers part of its cell."""
    g = Grid(lethal, 1.0)
    zone = np.full(lethal.shape, _NEAR, dtype=np.uint8)

    def mark(radius: float, value: int) -> None:
        ok = ~inflate(g, radius).data
        r = int(math.ceil(radius)) + 1
        ok[:r, :] = ok[-r:, :] = False
        ok[:, :r] = ok[:, -r:] = False
        zone[ok & (zone > value)] = value

    mark(rc_cells + math.sqrt(2.0) + 1e-6, _CLEAR)
    mark(reach_cells, _FAR)
    if ri_cells > 0:  # the base point is inside the footprint: its own cell is covered
        core_r = ri_cells - _HALF_DIAG - 1e-6
        zone[lethal if core_r < 0 else inflate(g, core_r).data] = _CORE
    return zone


def _heuristic_field(
    coll: NDArray[np.uint8], zone: NDArray[np.uint8], k: int, goal_cell: tuple[int, int],
    cost_penalty: float, sres: float,
) -> NDArray[np.float64]:
    """2-D cost-to-go (m) from the goal's search cell on the search grid (``k`` map cells a
    side). A search cell is blocked when all its map cells are CORE (the footprint collides
    at every position inside it); a cell's cost is the smallest map cost inside it, and
    diagonal moves may cut corners, so the 2-D problem is a relaxation."""
    blocked, cmin = _block_reduce(zone, coll, k)
    pen = np.where(blocked, 0.0, cost_penalty * np.minimum(cmin, MAX_NON_OBSTACLE) / MAX_NON_OBSTACLE)
    return cost_to_go(blocked, goal_cell, cell_cost=pen, corner_cutting=True) * sres


def plan_se2_result(
    cost: ArrayLike,
    origin: ArrayLike,
    resolution_m: float,
    footprint_xy: ArrayLike,
    start: ArrayLike,
    goal: ArrayLike,
    config: HybridAStarConfig | None = None,
) -> SE2Plan:
    """:func:`plan_se2` with the search's details (:class:`SE2Plan`)."""
    cfg = config or HybridAStarConfig()
    c = np.asarray(cost)
    if c.ndim != 2 or c.dtype != np.uint8:
        raise ValueError(f"cost must be a 2-D uint8 array, got {c.dtype} shape {c.shape}")
    H, W = c.shape
    org = np.asarray(origin, dtype=np.float64).ravel()
    if org.size != 2 or not np.all(np.isfinite(org)):
        raise ValueError(f"origin must be (2,) finite metres, got {origin!r}")
    res = float(resolution_m)
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
    fp = check_footprint(footprint_xy)
    st = np.asarray(start, dtype=np.float64).ravel()
    gl = np.asarray(goal, dtype=np.float64).ravel()
    if st.size != 3 or not np.all(np.isfinite(st)):
        raise ValueError(f"start must be (3,) [x_m, y_m, theta_rad], got {start!r}")
    if gl.size not in (2, 3) or not np.all(np.isfinite(gl)):
        raise ValueError(f"goal must be (2,) or (3,), got {goal!r}")
    use_gth = gl.size == 3
    x0, y0 = org
    for name, p in (("start", st), ("goal", gl)):
        if not (x0 <= p[0] < x0 + W * res and y0 <= p[1] < y0 + H * res):
            raise OutOfMap(f"{name} ({p[0]:.3f}, {p[1]:.3f}) m is outside the map "
                           f"x [{x0}, {x0 + W * res}], y [{y0}, {y0 + H * res}]")
    coll = c.copy()
    unknown = coll == NO_INFORMATION
    coll[unknown] = MAX_NON_OBSTACLE if cfg.allow_unknown else LETHAL
    coll = np.ascontiguousarray(coll)

    sth = float(wrap_to_pi(float(st[2])))
    if footprint_cost(coll, x0, y0, res, fp, st[0], st[1], sth) >= LETHAL:
        raise StartOccupied(f"the footprint at the start ({st[0]:.3f}, {st[1]:.3f}, {sth:.3f}) "
                            "overlaps an obstacle or leaves the map")
    B = cfg.angle_bins
    if use_gth:
        gth = float(wrap_to_pi(float(gl[2])))
        if footprint_cost(coll, x0, y0, res, fp, gl[0], gl[1], gth) >= LETHAL:
            raise GoalOccupied(f"the footprint at the goal ({gl[0]:.3f}, {gl[1]:.3f}, {gth:.3f}) "
                               "overlaps an obstacle or leaves the map")
    else:
        gth = 0.0
        headings = np.arange(B) * (2 * math.pi / B)
        if all(footprint_cost(coll, x0, y0, res, fp, gl[0], gl[1], t) >= LETHAL for t in headings):
            raise GoalOccupied(f"the footprint at the goal ({gl[0]:.3f}, {gl[1]:.3f}) overlaps an "
                               f"obstacle at every one of {B} headings")

    ri, rc = footprint_radii(fp)
    if not _origin_inside(fp):
        ri = 0.0
    lethal = coll >= LETHAL
    k = max(1, int(round(cfg.search_resolution_m / res)))
    sres = k * res
    prim_t, kind, rev = motion_primitives(sres, cfg)
    # the longest motion checked at once: a primitive or an analytic straight step
    lmax = max(float(np.max(np.hypot(prim_t[:, 0], prim_t[:, 1]))), sres) * (1 + 1e-9)
    zone = _zone_map(lethal, ri / res, rc / res, (rc + lmax) / res + math.sqrt(2.0) + 1e-6)
    gcell = (int((gl[0] - x0) // sres), int((gl[1] - y0) // sres))
    hfield = _heuristic_field(coll, zone, k, gcell, cfg.cost_penalty, sres)
    max_step = res if cfg.max_step_m is None else float(cfg.max_step_m)
    status, expanded, g_cost, poses, revs = _search(
        coll, _next_lethal(coll, LETHAL), zone, lmax, res, hfield, sres, fp, rc, prim_t, kind, rev, B,
        st[0] - x0, st[1] - y0, sth, gl[0] - x0, gl[1] - y0, gth, use_gth,
        cfg.non_straight_penalty, cfg.change_penalty, cfg.reverse_penalty, cfg.cost_penalty,
        cfg.analytic_expansion_ratio, cfg.analytic_expansion_max_length_m,
        int(cfg.analytic_expansion_max_cost), int(cfg.max_iterations), max_step,
        cfg.allow_reverse, cfg.allow_rotate_in_place,
    )
    where = f"from ({st[0]:.3f}, {st[1]:.3f}) to ({gl[0]:.3f}, {gl[1]:.3f})"
    if status == 3:
        raise NoPath(f"no path {where}: the goal is not reachable even by the footprint's "
                     "inscribed disc")
    if status == 2:
        raise NoPath(f"no path {where} within {cfg.max_iterations} expansions")
    if status != 0:
        raise NoPath(f"no path {where}: every SE(2) state reachable from the start was "
                     f"expanded ({expanded}) and none connects to the goal")
    path = poses.copy()
    path[:, 0] += x0
    path[:, 1] += y0
    path[:, 2] = wrap_to_pi(path[:, 2])
    path[0] = (st[0], st[1], sth)
    path[-1, :2] = gl[:2]
    if use_gth:
        path[-1, 2] = gth
    bad = trajectory_first_collision(coll, x0, y0, res, fp, path, max_step_m=max_step)
    if bad >= 0:
        raise NoPath(f"no path {where}: the found path fails the final footprint check at "
                     f"pose {bad} of {len(path)}")
    return SE2Plan(path, np.asarray(revs, dtype=bool), int(expanded), float(g_cost))


def plan_se2(
    cost: ArrayLike,
    origin: ArrayLike,
    resolution_m: float,
    footprint_xy: ArrayLike,
    start: ArrayLike,
    goal: ArrayLike,
    config: HybridAStarConfig | None = None,
) -> NDArray[np.float64]:
    """Plan an SE(2) path for a polygon footprint on a Nav2 ``uint8`` cost map.

    Parameters
    ----------
    cost : (H, W) uint8
        Cost map (:mod:`ftnav.planning.layers`), ``[iy, ix]``; >= 254 is an obstacle, 255
        unknown (see ``allow_unknown``).
    origin : (2,) float
        World position of the lower-left corner of cell (0, 0) (m).
    resolution_m : float
        Cell side (m).
    footprint_xy : (K, 2) float
        Simple polygon in the base frame (m).
    start : (3,) float
        ``[x_m, y_m, theta_rad]``.
    goal : (2,) or (3,) float
        ``[x_m, y_m]`` (any final heading) or ``[x_m, y_m, theta_rad]``.
    config : HybridAStarConfig, optional

    Returns
    -------
    (N, 3) float64 poses, start first, goal last, collision-free under the exact footprint
    check at every pose and between them (see the module docstring).

    Raises
    ------
    OutOfMap, StartOccupied, GoalOccupied, NoPath

    Examples
    --------
    >>> cost = np.zeros((40, 60), np.uint8); cost[:25, 30] = 254  # a wall with a gap above
    >>> fp = [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]
    >>> path = plan_se2(cost, (0.0, 0.0), 0.05, fp, (0.5, 0.5, 0.0), (2.5, 0.5))
    >>> path[0].tolist(), path[-1, :2].tolist(), bool(path[:, 1].max() > 1.25)
    ([0.5, 0.5, 0.0], [2.5, 0.5], True)
    """
    return plan_se2_result(cost, origin, resolution_m, footprint_xy, start, goal, config).path
