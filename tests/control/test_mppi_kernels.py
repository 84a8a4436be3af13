"""The fast paths of :mod:`ftnav.control.mppi_kernels` against their plain references: the
rotated-heading rollout, the row-wise footprint test and its filters, the fused softmax update,
and one whole controller cycle on the kernels against one on the numpy references."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control import mppi_kernels as K
from ftnav.control.mppi import MPPIController, MPPIControllerConfig
from ftnav.planning.layers import footprint_radii, inflation_costs
from ftnav.world.grid import Grid

JACKAL = np.array([
    [0.21, -0.155], [0.21, -0.1678], [0.229, -0.1678], [0.229, -0.2078], [0.033, -0.2078],
    [0.033, -0.155], [-0.033, -0.155], [-0.033, -0.2078], [-0.229, -0.2078], [-0.229, -0.1678],
    [-0.21, -0.1678], [-0.21, 0.1678], [-0.229, 0.1678], [-0.229, 0.2078], [-0.033, 0.2078],
    [-0.033, 0.155], [0.033, 0.155], [0.033, 0.2078], [0.229, 0.2078], [0.229, 0.1678],
    [0.21, 0.1678], [0.21, 0.155]])
POLYS = {
    "jackal": JACKAL,
    "square": np.array([[0.2, 0.15], [-0.2, 0.15], [-0.2, -0.15], [0.2, -0.15]]),
    "triangle": np.array([[0.3, 0.0], [-0.1, 0.2], [-0.1, -0.23]]),
    "star": np.array([[np.cos(a) * r, np.sin(a) * r] for a, r in
                      zip(np.linspace(0, 2 * np.pi, 10, endpoint=False), [0.3, 0.1] * 5, strict=True)]),
}


class _Poly:
    def __init__(self, pts):
        self.points_m = np.asarray(pts, float)
        self.wheel_base_m = 0.37
        self.v_wheel_max_mps = 2.0


# ------------------------------------------------------------------------------- rollout


def test_turn_series_matches_libm():
    a = np.concatenate([np.linspace(-0.3, 0.3, 2001), [0.31, -0.5, 1.0, 3.0, 0.0]])
    sa, ca = np.empty_like(a), np.empty_like(a)
    K._turn_sincos(a, sa, ca)
    np.testing.assert_allclose(sa, np.sin(a), rtol=0, atol=3e-16)
    np.testing.assert_allclose(ca, np.cos(a), rtol=0, atol=3e-16)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), w_max=st.sampled_from([1.9, 8.0]), th0=st.floats(-7, 7))
def test_rollout_matches_reference_long_horizon_and_fast_turns(seed, w_max, th0):
    """Over 200 steps, with turns per step beyond the series' range (w_max 8 rad/s x 0.05 s),
    positions agree with cos/sin of the summed heading to 1e-12 m; controls and headings are
    the same numbers."""
    rng = np.random.default_rng(seed)
    T = 200
    u = rng.uniform(-0.6, 0.6, (T, 2))
    eps = rng.normal(0, 2.0, (9, T, 2)).astype(np.float32)
    args = ([0.3, -0.2, th0, 0.1, 0.0], 0.05, (-0.35, 0.5), w_max, (0.15, 0.1, 0.4 * w_max))
    c1, t1 = K.rollout(u, eps, *args)
    c2, t2 = K.rollout_reference(u, eps, *args)
    assert np.array_equal(c1, c2)
    assert np.array_equal(t1[..., 2], t2[..., 2])
    np.testing.assert_allclose(t1[..., :2], t2[..., :2], rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------- footprint


def _tables(g):
    H, W = g.shape
    rows = np.empty((H, W + 1), np.int32)
    table = np.empty((H + 1, W + 1), np.int32)
    K._lethal_tables(g, 0, 0, W, H, rows, table)
    return rows, table


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 100_000), name=st.sampled_from(sorted(POLYS)),
       res=st.sampled_from([0.025, 0.05, 0.1]), aligned=st.booleans())
def test_footprint_filters_and_row_test_match_the_exact_scan(seed, name, res, aligned):
    """Every stage the score kernel runs before the exact scan: the bounding-box and convex-hull
    filters never say "no" where the scan finds a lethal cell, and the row test agrees with the
    scan wherever it decides (poses on the grid included, where it defers)."""
    rng = np.random.default_rng(seed)
    H, W = rng.integers(6, 24, 2)
    g = np.zeros((H, W), np.uint8)
    g[rng.random((H, W)) < rng.uniform(0.005, 0.15)] = 254
    g[rng.random((H, W)) < 0.05] = 255
    rows, table = _tables(g)
    poly = POLYS[name]
    hull = np.ascontiguousarray(poly[K._hull_indices(poly)])
    P = len(poly)
    vx, vy, hx, hy = np.empty(P), np.empty(P), np.empty(len(hull)), np.empty(len(hull))
    buf, lo, hi = np.empty(2 * P + 1), np.empty(40), np.empty(40)
    decided = 0
    for _ in range(40):
        if aligned:  # vertices on grid lines: the row test must defer, not guess
            x, y = rng.integers(-2, W + 2) * res, rng.integers(-2, H + 2) * res
            th = float(rng.choice([0.0, np.pi / 2, np.pi, -np.pi / 2]))
        else:
            x, y = rng.uniform(-0.2, W * res + 0.2), rng.uniform(-0.2, H * res + 0.2)
            th = rng.uniform(-4, 4)
        K._place(poly, x, y, th, res, 0.0, 0.0, vx, vy)
        K._place(hull, x, y, th, res, 0.0, 0.0, hx, hy)
        exact = K._placed_cost(g, vx, vy, buf) == 254
        if exact:
            assert K._box_may_hit(table, 0, 0, W, H, vx, vy)
            assert K._row_extents_may_hit(hx, hy, rows, 0, 0, W, H, lo, hi)
            assert K._row_extents_may_hit(vx, vy, rows, 0, 0, W, H, lo, hi)
        h = K._placed_hits_lethal(vx, vy, rows, 0, 0, W, H, buf)
        if h >= 0:
            decided += 1
            assert bool(h) == exact
    if not aligned:
        assert decided == 40


def test_hull_indices():
    h = K._hull_indices(JACKAL)
    assert sorted(map(tuple, JACKAL[h])) == sorted([(-0.229, -0.2078), (0.229, -0.2078),
                                                    (0.229, 0.2078), (-0.229, 0.2078)])
    for poly in POLYS.values():
        hp = poly[K._hull_indices(poly)]
        e = np.roll(hp, -1, axis=0) - hp
        # every vertex on the inner (left) side of every counter-clockwise hull edge
        d = poly[None, :, :] - hp[:, None, :]
        cross = e[:, None, 0] * d[..., 1] - e[:, None, 1] * d[..., 0]
        assert np.all(cross >= -1e-12)


@pytest.mark.parametrize("name", ["jackal", "star"])
def test_score_matches_reference_in_dense_clutter(name):
    """Dense lethal cells, every pose above the possible-collision cost: the footprint critic's
    fast path against the brute-force reference."""
    rng = np.random.default_rng(11)
    lethal = rng.random((36, 36)) < 0.04
    lethal[10:26, 8:28] = False
    lethal[17:27, 27] = True  # a wall some samples reach
    poly = POLYS[name]
    r_in, _ = footprint_radii(poly)
    g = inflation_costs(lethal, 0.05, r_in, 0.45, 10.0)
    ctl = MPPIController(MPPIControllerConfig(batch_size=40, time_steps=14, inflation_radius_m=0.45), _Poly(poly))
    state = np.array([0.9, 0.9, 0.4, 0.3, 0.0])
    ctrl, traj = K.rollout(np.tile([0.4, 0.3], (14, 1)), rng.normal(0, 0.4, (40, 14, 2)), state, 0.05,
                           (-0.35, 0.5), 1.9, (0.15, 0.15, 0.175))
    fp = (ctl.footprint_poly_, ctl.footprint_radius_, True, 1)  # every non-free pose scanned
    params = ctl._params(2.0, (False, False))
    args = (traj, ctrl, 0.05, g, 0.05, (0.0, 0.0), fp, params, np.array([1.7, 1.7, 0.0]), np.zeros((0, 2)),
            np.zeros(0), np.zeros(0, bool), np.zeros(3, np.int64), np.zeros((0, 0, 3)))
    c1, p1, col1 = K.score(*args)
    c2, p2, col2 = K.score_reference(*args)
    assert col1.tolist() == col2.tolist()
    assert 0 < col1.sum() < len(col1)
    np.testing.assert_allclose(p1, p2, rtol=1e-12, atol=1e-12)


# -------------------------------------------------------------------------------- update


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10_000), temperature=st.floats(0.01, 3.0))
def test_weighted_mean_matches_reference(seed, temperature):
    rng = np.random.default_rng(seed)
    ctrl = rng.normal(0, 0.5, (300, 20, 2))
    u = rng.normal(0, 0.3, (20, 2))
    costs = rng.uniform(0, 50, 300)
    a, wa = K.weighted_mean_control(ctrl, u, costs, (0.375, 0.094), temperature)
    b, wb = K.weighted_mean_control_reference(ctrl, u, costs, (0.375, 0.094), temperature)
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(wa, wb, rtol=1e-11, atol=1e-300)
    assert abs(wa.sum() - 1.0) < 1e-12


# ---------------------------------------------------------------------- whole cycle


def test_controller_commands_equal_on_kernels_and_on_references(monkeypatch):
    """The chosen commands of a controller on the numba kernels and of the same controller on
    the plain-numpy references (rollout, score with brute-force footprint cells, update), over
    closed-loop cycles in clutter with a predicted obstacle: equal to 1e-9."""
    rng = np.random.default_rng(2)
    lethal = np.zeros((50, 50), bool)
    lethal[rng.integers(0, 50, 40), rng.integers(0, 50, 40)] = True
    lethal[20:30, 0:12] = False
    r_in, _ = footprint_radii(JACKAL)
    grid = Grid(inflation_costs(lethal, 0.05, r_in, 0.45, 10.0), 0.05, (0.0, 0.0))
    obs = np.stack([np.array([[1.6, 0.6 + 0.02 * t, 0.2]]) for t in range(12)])
    path = np.column_stack([np.linspace(0.2, 2.4, 23), np.full(23, 1.25)])

    def drive():
        cfg = MPPIControllerConfig(batch_size=48, time_steps=12, inflation_radius_m=0.45)
        ctl = MPPIController(cfg, _Poly(JACKAL))
        ctl.reset(np.random.default_rng(5))
        ctl.set_plan(path)
        pose, vel, out = np.array([0.2, 1.25, 0.0]), np.zeros(2), []
        for _ in range(6):
            v, w = ctl.compute(pose, vel, grid, obs)
            out.append((v, w))
            vel = np.array([v, w])
            pose = pose + 0.05 * np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w])
        return np.array(out)

    fast = drive()
    monkeypatch.setattr(K, "rollout", K.rollout_reference)
    monkeypatch.setattr(K, "score", K.score_reference)
    monkeypatch.setattr(K, "weighted_mean_control", K.weighted_mean_control_reference)
    ref = drive()
    assert np.abs(fast).max() > 0.05
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
