"""Step 5 of the gap navigator: occupied sectors, and the gaps (runs of free sectors) with
their class by physical opening."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.control.gap.config import _INVALID_RULES
from ftnav.errors import InputError

__all__ = ["WIDE", "MEDIUM", "NARROW", "Gaps", "occupied_sectors", "find_gaps"]

WIDE, MEDIUM, NARROW = 0, 1, 2
"""Gap classes, in search order."""


@dataclass(frozen=True, slots=True)
class Gaps:
    """Runs of adjacent free sectors.

    ``start``, ``end`` ``(g,)`` are the first and last sector index (inclusive, right to left),
    ``width_m`` ``(g,)`` the physical opening (m, ``inf`` when a side is open to the edge of the
    field of view), ``cls`` ``(g,)`` :data:`WIDE`, :data:`MEDIUM` or :data:`NARROW`.
    """

    start: NDArray[np.intp]
    end: NDArray[np.intp]
    width_m: NDArray[np.float64]
    cls: NDArray[np.intp]



def occupied_sectors(
    L_m: ArrayLike,
    r_safe_m: float,
    valid: ArrayLike | None = None,
    invalid_rule: str = "free",
) -> NDArray[np.bool_]:
    """Occupied flags ``(n,)``: ``L_i <= R_safe``, and invalid sectors under the "occupied" rule.

    >>> occupied_sectors([0.3, 0.6, 4.0], 0.5, [True, True, False], "occupied")
    array([ True, False,  True])
    """
    L = np.asarray(L_m, dtype=float)
    occ = ~(L > r_safe_m)  # NaN counts as occupied
    if invalid_rule not in _INVALID_RULES:
        raise InputError("occupied_sectors", "invalid_rule", f"must be one of {_INVALID_RULES}")
    if valid is not None and invalid_rule == "occupied":
        occ |= ~np.asarray(valid, dtype=bool)
    return occ


def find_gaps_reference(
    occupied: ArrayLike,
    blocker_xy_m: ArrayLike,
    directions_rad: ArrayLike,
    robot_diameter_m: float,
    wide_factor: float = 2.0,
    medium_factor: float = 1.2,
    fallback_range_m: float = 0.5,
) -> Gaps:
    """Plain numpy reference of :func:`find_gaps` (used in tests).

    Groups adjacent free sectors into gaps and classifies them by their physical opening.

    The opening of a gap is the distance between the obstacle points that bound it: the
    C-obstacle centre blocking the occupied sector just right of the gap and the one just left
    of it (``blocker_xy_m``). A side at the edge of the field of view is open (``inf``). An
    occupied sector without a blocking point (invalid under the "occupied" rule, NaN in
    ``blocker_xy_m``) stands for a point at ``fallback_range_m`` along its direction.

    Parameters
    ----------
    occupied : (n,) bool array
    blocker_xy_m : (n, 2) array
        Per sector, the point that blocks it (reference frame, m); NaN rows where none.
    directions_rad : (n,) array
        Sector centre directions.
    robot_diameter_m : float
        ``2 R``; the class thresholds are ``wide_factor`` and ``medium_factor`` times it.

    >>> occ = np.array([True, False, False, True, False])
    >>> pts = np.array([[0.3, -0.2], [np.nan, np.nan], [np.nan, np.nan], [0.3, 0.3],
    ...                 [np.nan, np.nan]])
    >>> g = find_gaps_reference(occ, pts, np.deg2rad([-40.0, -20.0, 0.0, 20.0, 40.0]), 0.35)
    >>> g.start, g.end, g.width_m.round(3), g.cls
    (array([1, 4]), array([2, 4]), array([0.5, inf]), array([1, 0]))
    """
    occ = np.asarray(occupied, dtype=bool).reshape(-1)
    pts = np.asarray(blocker_xy_m, dtype=float).reshape(-1, 2)
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    n = occ.size
    free = np.concatenate([[False], ~occ, [False]]).astype(np.int8)
    edges = np.diff(free)
    start = np.flatnonzero(edges == 1).astype(np.intp)
    end = (np.flatnonzero(edges == -1) - 1).astype(np.intp)
    g = start.size
    width = np.full(g, np.inf)
    if g:
        right = start - 1
        left = end + 1
        closed = (right >= 0) & (left < n)
        if np.any(closed):
            r_i, l_i = right[closed], left[closed]
            pr, pl = pts[r_i].copy(), pts[l_i].copy()
            for p, i in ((pr, r_i), (pl, l_i)):
                miss = ~np.isfinite(p).all(axis=1)
                if np.any(miss):
                    p[miss] = fallback_range_m * np.column_stack(
                        [np.cos(beta[i[miss]]), np.sin(beta[i[miss]])]
                    )
            width[closed] = np.hypot(*(pl - pr).T)
    d = float(robot_diameter_m)
    cls = np.where(width >= wide_factor * d, WIDE, np.where(width >= medium_factor * d, MEDIUM,
                                                            NARROW)).astype(np.intp)
    return Gaps(start, end, width, cls)


@njit(cache=True)
def _gaps_kernel(occ, blk_xy, beta, diameter, wide_f, medium_f, fallback):  # pragma: no cover
    n = occ.shape[0]
    start = np.empty(n, dtype=np.intp)
    end = np.empty(n, dtype=np.intp)
    g = 0
    i = 0
    while i < n:
        if occ[i]:
            i += 1
            continue
        start[g] = i
        while i < n and not occ[i]:
            i += 1
        end[g] = i - 1
        g += 1
    width = np.full(g, np.inf)
    cls = np.empty(g, dtype=np.intp)
    for q in range(g):
        a = start[q] - 1
        b = end[q] + 1
        if a >= 0 and b < n:
            ax, ay = blk_xy[a, 0], blk_xy[a, 1]
            if not (np.isfinite(ax) and np.isfinite(ay)):
                ax, ay = fallback * np.cos(beta[a]), fallback * np.sin(beta[a])
            bx, by = blk_xy[b, 0], blk_xy[b, 1]
            if not (np.isfinite(bx) and np.isfinite(by)):
                bx, by = fallback * np.cos(beta[b]), fallback * np.sin(beta[b])
            width[q] = np.hypot(bx - ax, by - ay)
        if width[q] >= wide_f * diameter:
            cls[q] = 0
        elif width[q] >= medium_f * diameter:
            cls[q] = 1
        else:
            cls[q] = 2
    return start[:g].copy(), end[:g].copy(), width, cls


@njit(cache=True)
def _blocker_points(blk, pts):  # pragma: no cover
    """``(n, 2)`` point blocking each sector, NaN rows where ``blk < 0``."""
    out = np.full((blk.shape[0], 2), np.nan)
    for i in range(blk.shape[0]):
        if blk[i] >= 0:
            out[i, 0] = pts[blk[i], 0]
            out[i, 1] = pts[blk[i], 1]
    return out


def find_gaps(
    occupied: ArrayLike,
    blocker_xy_m: ArrayLike,
    directions_rad: ArrayLike,
    robot_diameter_m: float,
    wide_factor: float = 2.0,
    medium_factor: float = 1.2,
    fallback_range_m: float = 0.5,
) -> Gaps:
    """Group adjacent free sectors into gaps and classify them by their physical opening.

    Numba kernel; same contract and result as :func:`find_gaps_reference`. The opening of a
    gap is the distance between the obstacle points (C-obstacle centres, ``blocker_xy_m``
    ``(n, 2)``, NaN rows where none) that block the occupied sectors on either side; a side at
    the edge of the field of view is open (``inf``); an occupied sector without a point stands
    for one at ``fallback_range_m`` along its direction. Wide when the opening is
    ``>= wide_factor * robot_diameter_m``, medium when ``>= medium_factor * robot_diameter_m``,
    else narrow.

    >>> occ = np.array([True, False, False, True, False])
    >>> pts = np.array([[0.3, -0.2], [np.nan, np.nan], [np.nan, np.nan], [0.3, 0.3],
    ...                 [np.nan, np.nan]])
    >>> g = find_gaps(occ, pts, np.deg2rad([-40.0, -20.0, 0.0, 20.0, 40.0]), 0.35)
    >>> g.start, g.end, g.width_m.round(3), g.cls
    (array([1, 4]), array([2, 4]), array([0.5, inf]), array([1, 0]))
    """
    occ = np.ascontiguousarray(occupied, dtype=np.bool_).reshape(-1)
    pts = np.ascontiguousarray(blocker_xy_m, dtype=np.float64).reshape(-1, 2)
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    st, en, wd, cl = _gaps_kernel(occ, pts, beta, float(robot_diameter_m), float(wide_factor),
                                  float(medium_factor), float(fallback_range_m))
    return Gaps(st, en, wd, cl)
