"""Costmap: binarisation, exact disk inflation, distance transform, decaying cost."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.planning.costmap import (
    CostmapConfig,
    binarize,
    build_costmap,
    distance_to_obstacles,
    distance_to_obstacles_reference,
    inflate,
    inflation_cost,
)
from ftnav.world.grid import Grid


def test_binarize_unknown_policy():
    g = Grid(np.array([[-1, 0, 64, 65, 100]], dtype=np.int8), 0.05)
    assert binarize(g).data.tolist() == [[True, False, False, True, True]]
    assert binarize(g, unknown_is_obstacle=False).data.tolist() == [
        [False, False, False, True, True]
    ]
    with pytest.raises(ValueError):
        binarize(Grid(np.zeros((2, 2)), 0.05))


@pytest.mark.parametrize("radius_m", [0.0, 0.05, 0.1, 0.15, 0.25, 0.3, 0.5, 1.0])
def test_inflation_radius_exact_single_cell(radius_m):
    res = 0.05
    occ = np.zeros((61, 61), bool)
    occ[30, 30] = True
    out = inflate(Grid(occ, res), radius_m).data
    yy, xx = np.mgrid[0:61, 0:61]
    d = np.hypot(xx - 30, yy - 30) * res
    expected = d <= radius_m + 1e-9
    assert np.array_equal(out, expected)
    r = int(round(radius_m / res))
    assert out[30, 30 + r] and (30 + r + 1 > 60 or not out[30, 30 + r + 1])  # on-axis edge


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.8))
def test_inflate_and_distance_match_brute_force(seed, radius_m):
    rng = np.random.default_rng(seed)
    H, W = (int(v) for v in rng.integers(1, 25, 2))
    occ = rng.random((H, W)) < rng.uniform(0, 0.15)
    res = 0.05
    ref = distance_to_obstacles_reference(occ, res)
    assert np.array_equal(inflate(Grid(occ, res), radius_m).data, ref <= radius_m * (1 + 1e-9))
    d = distance_to_obstacles(occ, res, radius_m)
    near = ref <= radius_m
    np.testing.assert_allclose(d[near], ref[near], atol=1e-12)
    assert np.all(np.isinf(d[ref > radius_m * (1 + 1e-9)]))
    full = distance_to_obstacles(occ, res)
    np.testing.assert_allclose(full, ref, atol=1e-12)


def test_large_radius_uses_full_transform_and_agrees():
    occ = np.zeros((200, 200), bool)
    occ[100, 100] = True
    out = inflate(Grid(occ, 0.01), 0.9).data  # 90 cells: scipy EDT branch
    yy, xx = np.mgrid[0:200, 0:200]
    assert np.array_equal(out, np.hypot(xx - 100, yy - 100) <= 90 + 1e-7)


def test_inflation_cost_shape():
    d = np.array([0.0, 0.2, 0.3, 0.5, 0.51, np.inf])
    c = inflation_cost(d, 0.2, 0.5, 10.0)
    assert c[0] == c[1] == 1.0
    assert c[2] == pytest.approx(np.exp(-1.0))
    assert c[3] == pytest.approx(np.exp(-3.0))
    assert c[4] == 0.0 and c[5] == 0.0
    assert np.all(np.diff(c) <= 0)


def test_build_costmap_with_cost_layer():
    data = np.zeros((40, 40), np.int8)
    data[20, 20] = 100
    data[0, :] = -1
    cfg = CostmapConfig(robot_radius_m=0.1, buffer_m=0.05, cost_radius_m=0.5, cost_weight=2.0)
    cm, cost = build_costmap(Grid(data, 0.05), cfg)
    assert cm.data[0].all()  # unknown row is an obstacle by default
    assert cm.data[20, 23] and not cm.data[20, 24]  # 0.15 m = 3 cells
    assert cost is not None and cost.max() == pytest.approx(2.0)
    assert cost[20, 24] == pytest.approx(2.0 * np.exp(-3.0 * 0.05))
    assert cost[20, 35] == 0.0  # 0.75 m > cost radius
    cm2, _ = build_costmap(Grid(data, 0.05), CostmapConfig(unknown_is_obstacle=False))
    assert not cm2.data[0, 0]
    with pytest.raises(ValueError):
        CostmapConfig(robot_radius_m=-1.0)


@pytest.mark.parametrize("seed", range(6))
def test_inflate_across_64_cell_words_matches_edt(seed):
    """The bit-word dilation on maps wider than a word, radii up to two words (shifts crossing
    word boundaries, a last word only partly used)."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    H, W = int(rng.integers(3, 40)), int(rng.integers(60, 300))
    occ = rng.random((H, W)) < rng.choice([0.002, 0.02, 0.2])
    occ[rng.integers(H), [0, W - 1]] = True  # obstacles at both ends of a row
    for r_cells in (1, 3, 7.5, 63, 64, 70, 130):
        radius_m = r_cells * 0.05
        ref = ndimage.distance_transform_edt(~occ) ** 2 <= (r_cells**2) * (1 + 1e-9)
        assert np.array_equal(inflate(Grid(occ, 0.05), radius_m).data, ref), (W, r_cells)
