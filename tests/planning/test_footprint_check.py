"""Exact footprint check: cell sets against polygon clipping, costs, trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.planning.footprint_check import (
    check_footprint,
    footprint_cells,
    footprint_cells_reference,
    footprint_cost,
    footprint_cost_reference,
    poses_cost,
    trajectory_collides,
    trajectory_first_collision,
)
from ftnav.planning.layers import LETHAL

# a non-convex footprint: chassis with four wheels sticking out (Jackal-like, bridged)
JACKAL = np.array([
    [0.229, -0.2078], [0.229, -0.155], [0.21, -0.155], [0.21, 0.155], [0.229, 0.155],
    [0.229, 0.2078], [0.033, 0.2078], [0.033, 0.155], [-0.033, 0.155], [-0.033, 0.2078],
    [-0.229, 0.2078], [-0.229, 0.155], [-0.21, 0.155], [-0.21, -0.155], [-0.229, -0.155],
    [-0.229, -0.2078], [-0.033, -0.2078], [-0.033, -0.155], [0.033, -0.155], [0.033, -0.2078],
])
TRIANGLE = np.array([[0.3, 0.0], [-0.2, 0.15], [-0.1, -0.2]])
# a thin L (concave, with an interior larger than its outline's cells)
ELL = np.array([[-0.3, -0.3], [0.4, -0.3], [0.4, -0.2], [-0.2, -0.2], [-0.2, 0.5], [-0.3, 0.5]])


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    st.sampled_from([0, 1, 2]),
    st.floats(0.6, 1.4), st.floats(0.6, 1.4), st.floats(-math.pi, math.pi),
    st.sampled_from([0.05, 0.1, 0.137]),
    st.booleans(),
)
def test_cells_between_clipping_bounds(which, x, y, th, res, clockwise):
    fp = (JACKAL, TRIANGLE, ELL)[which]
    if clockwise:
        fp = fp[::-1].copy()
    shape = (int(2.0 / res) + 1, int(2.0 / res) + 1)
    got = footprint_cells(shape, 0.0, 0.0, res, fp, (x, y, th))
    lo, hi = footprint_cells_reference(shape, 0.0, 0.0, res, fp, (x, y, th))
    assert np.all(got[lo]), "a cell sharing area with the polygon was missed"
    assert not np.any(got & ~hi), "a cell the polygon does not touch was counted"


def test_interior_counts_not_only_outline():
    # a big square footprint over a single lethal cell in its middle
    fp = np.array([[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]])
    cost = np.zeros((40, 40), np.uint8)
    cost[20, 20] = LETHAL
    assert footprint_cost(cost, 0.0, 0.0, 0.05, fp, 1.02, 1.03, 0.3) == LETHAL
    cost[20, 20] = 0
    cost[20, 35] = 200  # 0.75 m right of the centre: outside the 0.5 half-width
    assert footprint_cost(cost, 0.0, 0.0, 0.05, fp, 1.02, 1.03, 0.0) == 0


@settings(derandomize=True, max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.3, 2.3), st.floats(-0.3, 2.3),
       st.floats(-math.pi, math.pi))
def test_cost_between_reference_bounds_and_out_of_map(seed, x, y, th):
    rng = np.random.default_rng(seed)
    cost = rng.integers(0, 256, size=(37, 41)).astype(np.uint8)
    res = 0.05
    got = footprint_cost(cost, 0.0, 0.0, res, JACKAL, x, y, th)
    low, high = footprint_cost_reference(cost, 0.0, 0.0, res, JACKAL, (x, y, th))
    assert low <= got <= high or (got == LETHAL and high >= LETHAL)
    assert poses_cost(cost, 0.0, 0.0, res, JACKAL, [[x, y, th]])[0] == got


def test_fits_only_lengthwise():
    # a corridor 0.45 m wide between two walls: the Jackal (0.416 m wide, 0.458 m long)
    # passes along it, not across it
    res = 0.025
    cost = np.zeros((40, 120), np.uint8)
    cost[:10, :] = LETHAL  # y < 0.25
    cost[28:, :] = LETHAL  # y >= 0.70: free band 0.25 .. 0.70 = 0.45 m
    along = [[x, 0.475, 0.0] for x in np.linspace(0.4, 2.6, 23)]
    across = [[1.5, 0.475, math.pi / 2]]
    assert not trajectory_collides(cost, 0.0, 0.0, res, JACKAL, along)
    assert trajectory_collides(cost, 0.0, 0.0, res, JACKAL, across)
    wider = JACKAL * np.array([1.0, 1.1])  # 0.457 m wide
    assert trajectory_collides(cost, 0.0, 0.0, res, wider, along)


def test_trajectory_interpolates_between_poses():
    cost = np.zeros((10, 40), np.uint8)
    cost[:, 20] = LETHAL  # a one-cell wall at x in [2.0, 2.1)
    fp = np.array([[0.05, 0.05], [-0.05, 0.05], [-0.05, -0.05], [0.05, -0.05]])
    jump = [[1.0, 0.5, 0.0], [3.0, 0.5, 0.0]]  # both poses free, the wall between
    assert poses_cost(cost, 0.0, 0.0, 0.1, fp, jump).max() == 0
    assert trajectory_first_collision(cost, 0.0, 0.0, 0.1, fp, jump) == 1
    # a rotation in place sweeps the corners: checked poses follow the shorter way round
    cost2 = np.zeros((20, 20), np.uint8)
    cost2[10, 13] = LETHAL  # right of the centre (1.0, 1.0) at 0.35 m
    bar = np.array([[0.4, 0.02], [-0.4, 0.02], [-0.4, -0.02], [0.4, -0.02]])
    turn = [[1.0, 1.0, math.pi / 2], [1.0, 1.0, -math.pi / 2 + 1e-3]]  # passes theta = 0
    assert trajectory_collides(cost2, 0.0, 0.0, 0.1, bar, turn)
    turn_back = [[1.0, 1.0, math.pi / 2 - 1e-3], [1.0, 1.0, math.pi / 2 + 1e-3]]
    assert not trajectory_collides(cost2, 0.0, 0.0, 0.1, bar, turn_back)


def test_bad_footprints_rejected():
    with pytest.raises(ValueError, match="simple"):
        check_footprint([[0, 0], [1, 1], [1, 0], [0, 1]])  # bow tie
    with pytest.raises(ValueError, match="zero area"):
        check_footprint([[0, 0], [1, 0], [2, 0]])
    with pytest.raises(ValueError):
        check_footprint([[0, 0], [1, 0]])
    assert check_footprint(JACKAL).shape == (20, 2)
