"""Steps 6-7 of the gap navigator: candidate directions and their cost (eq. 9), the choice
(wide gaps first), and the turning radius through the chosen direction (eq. 11)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.control.gap.gaps import NARROW, WIDE, Gaps  # noqa: F401 (the doctests use the classes)
from ftnav.geometry import angle_diff

__all__ = ["Candidates", "candidates_and_costs", "select_direction", "turning_radius"]


@dataclass(frozen=True, slots=True)
class Candidates:
    """Candidate steering angles ``beta_rad`` ``(c,)`` with ``cost`` ``(c,)`` (eq. 9), the class
    ``cls`` and index ``gap`` of their gap ``(c,)``, and ``is_goal`` ``(c,)`` for the goal
    direction itself."""

    beta_rad: NDArray[np.float64]
    cost: NDArray[np.float64]
    cls: NDArray[np.intp]
    gap: NDArray[np.intp]
    is_goal: NDArray[np.bool_]



def candidates_and_costs_reference(
    gaps: Gaps,
    directions_rad: ArrayLike,
    gamma_ref_rad: float,
    c1: float = 1.0,
    c2: float = 0.2,
    goal_free: bool = False,
) -> Candidates:
    """Plain numpy reference of :func:`candidates_and_costs` (used in tests).

    Candidate steering angles and their cost ``c1 |gamma_ref - beta| + c2 |beta|`` (eq. 9).

    The candidates of a gap are its edges, taken as the centre directions of its first and last
    free sector (one candidate for a one-sector gap), and, when ``goal_free`` and ``gamma_ref``
    lies between those edges, ``gamma_ref`` itself. ``gamma_ref - beta`` is wrapped to
    ``[-pi, pi)``.

    >>> g = Gaps(np.array([1]), np.array([3]), np.array([np.inf]), np.array([WIDE]))
    >>> beta = np.deg2rad([-30.0, -10.0, 10.0, 30.0])
    >>> c = candidates_and_costs_reference(g, beta, np.deg2rad(5.0), 1.0, 0.5, goal_free=True)
    >>> np.rad2deg(c.beta_rad).round(3), np.rad2deg(c.cost).round(3), c.is_goal
    (array([-10.,  30.,   5.]), array([20. , 40. ,  2.5]), array([False, False,  True]))
    """
    beta = np.asarray(directions_rad, dtype=float).reshape(-1)
    b_lo, b_hi = beta[gaps.start], beta[gaps.end]
    g = np.arange(gaps.start.size, dtype=np.intp)
    two = gaps.end != gaps.start
    cand = [b_lo, b_hi[two]]
    gap_i = [g, g[two]]
    goal = [np.zeros(g.size, bool), np.zeros(int(two.sum()), bool)]
    if goal_free:
        inside = (b_lo <= gamma_ref_rad) & (gamma_ref_rad <= b_hi)
        k = g[inside]
        cand.append(np.full(k.size, float(gamma_ref_rad)))
        gap_i.append(k)
        goal.append(np.ones(k.size, bool))
    b = np.concatenate(cand)
    gi = np.concatenate(gap_i).astype(np.intp)
    cost = c1 * np.abs(angle_diff(gamma_ref_rad, b)) + c2 * np.abs(b)
    return Candidates(b, np.asarray(cost, dtype=float).reshape(-1), gaps.cls[gi], gi,
                      np.concatenate(goal))


@njit(cache=True)
def _candidates_kernel(start, end, cls, beta, gamma_ref, c1, c2, goal_free):  # pragma: no cover
    g = start.shape[0]
    m = 2 * g + (g if goal_free else 0)
    b = np.empty(m)
    gi = np.empty(m, dtype=np.intp)
    goal = np.zeros(m, dtype=np.bool_)
    c = 0
    for q in range(g):
        b[c] = beta[start[q]]
        gi[c] = q
        c += 1
    for q in range(g):
        if end[q] != start[q]:
            b[c] = beta[end[q]]
            gi[c] = q
            c += 1
    if goal_free:
        for q in range(g):
            if beta[start[q]] <= gamma_ref <= beta[end[q]]:
                b[c] = gamma_ref
                gi[c] = q
                goal[c] = True
                c += 1
    cost = np.empty(c)
    ccls = np.empty(c, dtype=np.intp)
    for k in range(c):
        dl = (gamma_ref - b[k] + np.pi) % (2.0 * np.pi) - np.pi
        cost[k] = c1 * abs(dl) + c2 * abs(b[k])
        ccls[k] = cls[gi[k]]
    return b[:c].copy(), cost, ccls, gi[:c].copy(), goal[:c].copy()


def candidates_and_costs(
    gaps: Gaps,
    directions_rad: ArrayLike,
    gamma_ref_rad: float,
    c1: float = 1.0,
    c2: float = 0.2,
    goal_free: bool = False,
) -> Candidates:
    """Candidate steering angles and their cost ``c1 |gamma_ref - beta| + c2 |beta|`` (eq. 9).

    Numba kernel; same contract and result as :func:`candidates_and_costs_reference`. The
    candidates of a gap are the centre directions of its first and last free sector (its
    edges; one candidate for a one-sector gap), and ``gamma_ref`` itself when ``goal_free`` and
    it lies between them. ``gamma_ref - beta`` is wrapped to ``[-pi, pi)``.

    >>> g = Gaps(np.array([1]), np.array([3]), np.array([np.inf]), np.array([WIDE]))
    >>> beta = np.deg2rad([-30.0, -10.0, 10.0, 30.0])
    >>> c = candidates_and_costs(g, beta, np.deg2rad(5.0), 1.0, 0.5, goal_free=True)
    >>> np.rad2deg(c.beta_rad).round(3), np.rad2deg(c.cost).round(3), c.is_goal
    (array([-10.,  30.,   5.]), array([20. , 40. ,  2.5]), array([False, False,  True]))
    """
    beta = np.ascontiguousarray(directions_rad, dtype=np.float64).reshape(-1)
    out = _candidates_kernel(
        np.ascontiguousarray(gaps.start, dtype=np.intp), np.ascontiguousarray(gaps.end, np.intp),
        np.ascontiguousarray(gaps.cls, dtype=np.intp), beta, float(gamma_ref_rad), float(c1),
        float(c2), bool(goal_free))
    return Candidates(*out)


def select_direction(candidates: Candidates) -> int:
    """Index of the chosen candidate: the cheapest within the best class present, -1 if none.

    Wide gaps are searched first, then medium, then narrow (section 2.1).

    >>> c = Candidates(np.array([0.1, 0.5]), np.array([0.0, 0.4]), np.array([NARROW, WIDE]),
    ...                np.array([0, 1]), np.array([False, False]))
    >>> select_direction(c)
    1
    """
    cls, cost = candidates.cls, candidates.cost
    if cost.size == 0:
        return -1
    best_i, best_cls, best_cost = -1, 0, math.inf
    for i in range(cost.size):  # a handful of candidates: plain loop, first of equal minima
        c, k = int(cls[i]), float(cost[i])
        if best_i < 0 or c < best_cls or (c == best_cls and k < best_cost):
            best_i, best_cls, best_cost = i, c, k
    return best_i


@njit(cache=True)
def _l_min_kernel(L, e, lo, hi, lookahead):  # pragma: no cover
    """``min(L_i)`` over the sectors whose closed interval ``[e[i], e[i + 1]]`` meets
    ``[lo, hi]`` (edges ascending), capped at ``lookahead``; NaN if one of them is NaN."""
    n = e.shape[0]
    a = 0
    while a < n and e[a] < lo:  # searchsorted(e, lo, "left")
        a += 1
    b = 0
    while b < n and e[b] <= hi:  # searchsorted(e, hi, "right")
        b += 1
    m = np.inf
    for i in range(max(a - 1, 0), min(b, L.shape[0])):
        v = L[i]
        if v != v:
            return np.nan
        if v < m:
            m = v
    return min(m, lookahead)


def turning_radius(
    gamma_desired_rad: float,
    L_m: ArrayLike,
    edges_rad: ArrayLike,
    d_safe2_m: float,
    r_large_m: float,
    lookahead_m: float = np.inf,
    straight_tol_rad: float = 1e-3,
) -> tuple[float, float]:
    """Signed turning radius ``r_c`` (eq. 11 with the safety buffer) and ``L_min``.

    ``L_min`` is the smallest ``L_i`` over the sectors between ``S_0`` and ``S_desired``: every
    sector whose closed interval ``[edges[i], edges[i+1]]`` meets the closed interval between 0
    and ``gamma_desired`` (both sectors that border the x axis when it lies on a boundary),
    capped at ``lookahead_m``. Then ``r_c = (L_min - d_safe2) / (2 sin gamma_desired)``: the arc
    tangent to the heading through the polar point ``(L_min - d_safe2, gamma_desired)``,
    positive to the left. ``|r_c|`` saturates at ``r_large_m``; ``r_c = inf`` (straight) when
    ``|gamma_desired| < straight_tol_rad``; ``r_c = 0`` (turn in place) when
    ``L_min <= d_safe2``.

    Returns
    -------
    r_c_m : float
    L_min_m : float

    >>> edges = np.deg2rad(np.arange(-100.0, 101.0, 10.0))
    >>> L = np.full(20, 4.0); L[12] = 0.8
    >>> r, lmin = turning_radius(np.deg2rad(-30.0), L, edges, 0.05, 10.0, lookahead_m=1.0)
    >>> round(r, 6), lmin
    (-0.95, 1.0)
    >>> r, lmin = turning_radius(np.deg2rad(25.0), L, edges, 0.05, 10.0, lookahead_m=1.0)
    >>> round(r, 4), lmin
    (0.8873, 0.8)
    """
    L = np.asarray(L_m, dtype=float).reshape(-1)
    e = np.asarray(edges_rad, dtype=float).reshape(-1)
    g = float(gamma_desired_rad)
    l_min = float(_l_min_kernel(L, e, min(0.0, g), max(0.0, g), float(lookahead_m)))
    if abs(g) < straight_tol_rad:
        return math.inf, l_min
    num = l_min - d_safe2_m
    if not num > 0:
        return 0.0, l_min
    r = num / (2.0 * math.sin(abs(g)))
    return math.copysign(min(r, r_large_m), g), l_min
