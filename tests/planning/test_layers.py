"""Nav2 inflation layer: hand values, brute force, footprint radii."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.planning.layers import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    InflationLayerConfig,
    circumscribed_cost,
    compute_cost,
    footprint_radii,
    inflation_costs,
    inflation_costs_reference,
    inflation_layer,
)


def test_defaults_are_nav2s():
    cfg = InflationLayerConfig()
    assert cfg.inflation_radius_m == 0.55 and cfg.cost_scaling_factor == 10.0
    with pytest.raises(ValueError):
        InflationLayerConfig(inflation_radius_m=-1.0)


def test_hand_values_single_obstacle():
    # 0.05 m cells, obstacle at (ix=0, iy=0); inscribed 0.1 m, inflation 0.3 m, factor 10
    occ = np.zeros((3, 8), bool)
    occ[0, 0] = True
    c = inflation_costs(occ, 0.05, 0.1, 0.3, 10.0)
    # along the row: d = 0, .05, .1 (inscribed), .15, .2, .25, .3, .35 (beyond)
    # 252 e^{-0.5} = 152.84, 252 e^{-1} = 92.70, 252 e^{-1.5} = 56.23, 252 e^{-2} = 34.10
    assert c[0].tolist() == [254, 253, 253, 152, 92, 56, 34, 0]
    # diagonal (1, 1): d = 0.0707 -> inscribed; (2, 2): 0.1414 -> 252 e^{-0.414} = 166.6
    assert c[1, 1] == 253 and c[2, 2] == 166
    assert c.dtype == np.uint8


def test_cost_is_monotone_in_distance_and_zero_beyond_radius():
    occ = np.zeros((1, 40), bool)
    occ[0, 0] = True
    c = inflation_costs(occ, 0.025, 0.2, 0.55, 10.0)[0].astype(int)
    assert np.all(np.diff(c) <= 0)
    d = np.arange(40) * 0.025
    assert np.all(c[d > 0.55 + 1e-9] == 0) and np.all(c[(d > 0) & (d <= 0.2 + 1e-12)] == INSCRIBED)


@settings(derandomize=True, max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.3), st.floats(0.0, 0.6), st.floats(0.5, 20.0))
def test_matches_brute_force(seed, inscribed, inflation, factor):
    rng = np.random.default_rng(seed)
    H, W = (int(v) for v in rng.integers(1, 16, 2))
    occ = rng.random((H, W)) < 0.1
    got = inflation_costs(occ, 0.05, inscribed, inflation, factor)
    ref = inflation_costs_reference(occ, 0.05, inscribed, inflation, factor)
    # floor of 252 e^{...} may differ by one count where the two distance computations round
    # differently at an integer boundary; elsewhere identical
    assert np.max(np.abs(got.astype(int) - ref.astype(int)), initial=0) <= 1
    assert np.mean(got == ref) > 0.99


def test_unknown_kept_unless_inscribed():
    occ = np.zeros((1, 6), bool)
    occ[0, 0] = True
    unk = np.zeros((1, 6), bool)
    unk[0, 1] = unk[0, 3] = unk[0, 5] = True
    c = inflation_costs(occ, 0.1, 0.1, 0.3, 10.0, unknown=unk)
    assert c[0].tolist() == [LETHAL, INSCRIBED, 92, NO_INFORMATION, 0, NO_INFORMATION]


def test_footprint_radii_and_threshold():
    box = [[0.21, 0.155], [-0.21, 0.155], [-0.21, -0.155], [0.21, -0.155]]
    ins, circ = footprint_radii(box)
    assert ins == pytest.approx(0.155) and circ == pytest.approx(math.hypot(0.21, 0.155))
    # triangle whose nearest edge point is not a vertex
    ins, circ = footprint_radii([[1.0, -1.0], [1.0, 1.0], [-1.0, 0.0]])
    assert ins == pytest.approx(1 / math.sqrt(5)) and circ == pytest.approx(math.sqrt(2))
    assert circumscribed_cost(0.3, 0.2, 10.0) == compute_cost(0.3, 0.2, 10.0) == 92
    occ = np.zeros((1, 3), bool)
    occ[0, 0] = True
    assert inflation_layer(occ, 0.155, box, InflationLayerConfig(0.5, 10.0))[0, 1] == INSCRIBED
