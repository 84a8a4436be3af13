"""SE(2) hybrid A*: oriented passages, reversing, typed failures, exact validity of paths."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.config import ConfigError
from ftnav.errors import GoalOccupied, NoPath, OutOfMap, StartOccupied
from ftnav.planning.footprint_check import (
    footprint_cells_reference,
    poses_cost,
    trajectory_collides,
)
from ftnav.planning.hybrid_astar import (
    HybridAStarConfig,
    motion_primitives,
    plan_se2,
    plan_se2_result,
)
from ftnav.planning.layers import LETHAL, footprint_radii, inflation_costs

RES = 0.02
# 0.46 m long, 0.40 m wide box
BOX = np.array([[0.23, -0.2], [0.23, 0.2], [-0.23, 0.2], [-0.23, -0.2]])


def wall_with_gap(gap_m: float) -> np.ndarray:
    """2.0 x 1.8 m; a wall across x at y in [0.9, 1.0) with a gap of ``gap_m`` centred at x=1."""
    H, W = int(round(1.8 / RES)), int(round(2.0 / RES))
    occ = np.zeros((H, W), bool)
    w0, w1 = int(round(0.9 / RES)), int(round(1.0 / RES))
    occ[w0:w1, :] = True
    g0, g1 = int(round((1.0 - gap_m / 2) / RES)), int(round((1.0 + gap_m / 2) / RES))
    occ[w0:w1, g0:g1] = False
    return occ


def costmap(occ: np.ndarray, fp: np.ndarray) -> np.ndarray:
    ri, _ = footprint_radii(fp)
    return inflation_costs(occ, RES, ri, 0.55, 10.0)


def assert_valid(cost, fp, path, start, goal):
    assert path.shape[1] == 3 and len(path) >= 2
    np.testing.assert_allclose(path[0], start, atol=1e-12)
    np.testing.assert_allclose(path[-1, : len(goal)], goal, atol=1e-12)
    assert np.all((path[:, 2] >= -math.pi) & (path[:, 2] < math.pi))
    assert not trajectory_collides(cost, 0.0, 0.0, RES, fp, path)
    assert poses_cost(cost, 0.0, 0.0, RES, fp, path).max() < LETHAL


def test_passes_gap_only_lengthwise_and_wider_footprint_cannot():
    occ = wall_with_gap(0.44)  # 0.40 m wide box fits with 2 cm a side, 0.46 m long does not
    cost = costmap(occ, BOX)
    start = np.array([0.4, 0.4, 0.0])  # facing along the wall: must turn to pass
    goal = np.array([1.6, 1.45])
    path = plan_se2(cost, (0.0, 0.0), RES, BOX, start, goal)
    assert_valid(cost, BOX, path, start, goal)
    # in the gap the box is oriented across the wall (heading ~ +-90 deg)
    in_gap = (path[:, 1] > 0.85) & (path[:, 1] < 1.05)
    assert in_gap.any()
    assert np.all(np.abs(np.abs(path[in_gap, 2]) - math.pi / 2) < math.radians(12))
    wider = BOX * np.array([1.0, 1.15])  # 0.46 m wide
    with pytest.raises(NoPath):
        plan_se2(costmap(occ, wider), (0.0, 0.0), RES, wider, start, goal)


def test_path_poses_exact_against_clipping_reference():
    occ = wall_with_gap(0.5)
    cost = costmap(occ, BOX)
    path = plan_se2(cost, (0.0, 0.0), RES, BOX, (0.7, 0.4, 1.0), (1.3, 1.45, -2.0))
    lethal = cost >= LETHAL
    for q in path[:: max(1, len(path) // 15)]:
        lo, _ = footprint_cells_reference(cost.shape, 0.0, 0.0, RES, BOX, q)
        assert not np.any(lo & lethal)
    assert path[-1, 2] == pytest.approx(-2.0)


def test_goal_heading_and_determinism():
    cost = np.zeros((60, 80), np.uint8)
    a = plan_se2_result(cost, (0.0, 0.0), 0.05, BOX, (1.0, 1.5, 0.0), (3.0, 1.5, math.pi / 2))
    b = plan_se2_result(cost, (0.0, 0.0), 0.05, BOX, (1.0, 1.5, 0.0), (3.0, 1.5, math.pi / 2))
    assert np.array_equal(a.path, b.path) and a.expanded == b.expanded
    assert a.path[-1].tolist() == pytest.approx([3.0, 1.5, math.pi / 2])
    # an open straight line: the analytic expansion finishes it at once
    assert a.expanded <= 3


def test_dead_end_needs_reverse_or_rotation():
    # a corridor 0.5 m wide, closed at x = 2.0; the robot faces the closed end, goal behind it
    H, W = int(1.5 / RES), int(2.5 / RES)
    occ = np.zeros((H, W), bool)
    occ[: int(0.5 / RES), :] = True
    occ[int(1.0 / RES):, :] = True
    occ[:, int(2.0 / RES):] = True
    cost = costmap(occ, BOX)
    start, goal = (1.6, 0.75, 0.0), (0.4, 0.75)
    only_reverse = HybridAStarConfig(allow_rotate_in_place=False)
    r = plan_se2_result(cost, (0.0, 0.0), RES, BOX, start, goal, only_reverse)
    assert_valid(cost, BOX, r.path, np.array(start), np.array(goal))
    assert r.reverse.any()  # 0.5 m is too narrow to turn a 0.61 m diagonal round
    with pytest.raises(NoPath):
        plan_se2(cost, (0.0, 0.0), RES, BOX, start, goal,
                 HybridAStarConfig(allow_rotate_in_place=False, allow_reverse=False))


def test_margins_are_costs_not_walls():
    # the gap is inside the decay band everywhere (cost > 0 but < 253): still a path
    occ = wall_with_gap(0.46)
    cost = costmap(occ, BOX)
    gap_cost = cost[int(0.95 / RES), int(1.0 / RES)]
    assert 0 < gap_cost < 253
    path = plan_se2(cost, (0.0, 0.0), RES, BOX, (1.0, 0.4, math.pi / 2), (1.0, 1.45))
    assert ((path[:, 1] > 0.9) & (path[:, 1] < 1.0)).any()


def test_typed_failures():
    occ = wall_with_gap(0.44)
    cost = costmap(occ, BOX)
    with pytest.raises(OutOfMap):
        plan_se2(cost, (0.0, 0.0), RES, BOX, (-1.0, 0.4, 0.0), (1.0, 1.45))
    with pytest.raises(OutOfMap):
        plan_se2(cost, (0.0, 0.0), RES, BOX, (1.0, 0.4, 0.0), (1.0, 9.0))
    with pytest.raises(StartOccupied):
        plan_se2(cost, (0.0, 0.0), RES, BOX, (0.5, 0.95, 0.0), (1.0, 1.45))
    with pytest.raises(StartOccupied):  # the footprint leaves the map
        plan_se2(cost, (0.0, 0.0), RES, BOX, (0.1, 0.4, 0.0), (1.0, 1.45))
    with pytest.raises(GoalOccupied):
        plan_se2(cost, (0.0, 0.0), RES, BOX, (1.0, 0.4, 0.0), (0.5, 0.95))
    with pytest.raises(GoalOccupied):  # fits only across the wall's gap, asked along it
        plan_se2(cost, (0.0, 0.0), RES, BOX, (1.0, 0.4, 0.0), (1.0, 0.95, 0.0))
    closed = occ.copy()
    closed[int(round(0.9 / RES)):int(round(1.0 / RES)), :] = True
    with pytest.raises(NoPath):
        plan_se2(costmap(closed, BOX), (0.0, 0.0), RES, BOX, (1.0, 0.4, 0.0), (1.0, 1.45))
    with pytest.raises(NoPath, match="expansions"):
        plan_se2(cost, (0.0, 0.0), RES, BOX, (0.4, 0.4, 0.0), (1.6, 1.45),
                 HybridAStarConfig(max_iterations=3))


def test_primitives_follow_smac_geometry():
    cfg = HybridAStarConfig()
    t, kind, rev = motion_primitives(0.05, cfg)
    R = 0.4
    # arcs lie on the circle of the minimum turning radius, tangent to the heading
    for row in t[kind == 1]:
        dx, dy, dth, length = row
        assert math.hypot(dx, dy - math.copysign(R, dy)) == pytest.approx(R)
        assert length == pytest.approx(R * abs(dth))
    # the chord leaves a search cell (>= sqrt(2) cells)
    assert t[0, 3] >= math.sqrt(2) * 0.05
    with pytest.raises(ConfigError, match="angle_bins: input should be a multiple of 2"):
        HybridAStarConfig(angle_bins=7)
    for bad in ({"angle_bins": 2}, {"search_resolution_m": -1.0}, {"non_straight_penalty": 0.5},
                {"analytic_expansion_max_cost": 256}, {"max_step_m": float("nan")}, {"max_iterations": True}):
        with pytest.raises(ConfigError, match=f"{next(iter(bad))}: "):
            HybridAStarConfig(**bad)


@settings(derandomize=True, max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0, 1]))
def test_zone_shortcuts_agree_with_the_exact_check(seed, which):
    """FAR / CLEAR poses are free and CORE poses collide under the full footprint check."""
    from ftnav.planning.hybrid_astar import _CLEAR, _CORE, _FAR, _zone_map

    rng = np.random.default_rng(seed)
    fp = (BOX, np.array([[0.25, 0.0], [-0.1, 0.12], [-0.15, -0.1]]))[which]
    res = 0.02
    lethal = rng.random((100, 120)) < rng.uniform(0.0005, 0.003)
    cost = np.where(lethal, LETHAL, 0).astype(np.uint8)
    ri, rc = footprint_radii(fp)
    lmax = 0.1
    zone = _zone_map(lethal, ri / res, rc / res, (rc + lmax) / res + math.sqrt(2) + 1e-6)
    xy = rng.uniform(0, [120 * res, 100 * res], size=(400, 2))
    th = rng.uniform(-math.pi, math.pi, 400)
    z = zone[(xy[:, 1] // res).astype(int), (xy[:, 0] // res).astype(int)]
    c = poses_cost(cost, 0.0, 0.0, res, fp, np.column_stack([xy, th]))
    assert (z <= _CLEAR).any() and (z == _CORE).any()
    assert np.all(c[z <= _CLEAR] < LETHAL)
    assert np.all(c[z == _CORE] >= LETHAL)
    for i in np.flatnonzero(z == _FAR)[:20]:
        d = rng.uniform(-1, 1, 2)
        d *= rng.uniform(0, lmax) / np.linalg.norm(d)
        end = [xy[i, 0] + d[0], xy[i, 1] + d[1], th[i] + rng.uniform(-1, 1)]
        assert not trajectory_collides(cost, 0.0, 0.0, res, fp, [[*xy[i], th[i]], end])
