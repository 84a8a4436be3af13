"""A*/JPS: optimality against Dijkstra and MovingAI, kernel vs reference, failures, pruning, CLI."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ftnav.errors import GoalOccupied, NoPath, OutOfMap, StartOccupied
from ftnav.planning.astar import (
    astar,
    astar_reference,
    line_of_sight,
    path_cost,
    plan_path,
    prune_line_of_sight,
)
from ftnav.planning.plan_cli import add_plan_parser, run_plan
from ftnav.world.grid import Grid

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "movingai"


def grid_graph(occ, cost=None):
    """Sparse matrix of the 8-connected no-corner-cutting graph (independent construction)."""
    H, W = occ.shape
    rows, cols, w = [], [], []
    for iy in range(H):
        for ix in range(W):
            if occ[iy, ix]:
                continue
            for dx, dy in ((1, 0), (0, 1), (1, 1), (-1, 1)):
                jx, jy = ix + dx, iy + dy
                if not (0 <= jx < W and 0 <= jy < H) or occ[jy, jx]:
                    continue
                if dx and dy and (occ[iy, jx] or occ[jy, ix]):
                    continue
                length = math.sqrt(2.0) if dx and dy else 1.0
                if cost is not None:
                    length *= 1.0 + 0.5 * (cost[iy, ix] + cost[jy, jx])
                rows.append(iy * W + ix)
                cols.append(jy * W + jx)
                w.append(length)
    n = H * W
    return coo_matrix((w, (rows, cols)), shape=(n, n)).tocsr()


def random_case(rng, max_side=24):
    H, W = (int(v) for v in rng.integers(2, max_side, 2))
    occ = rng.random((H, W)) < rng.uniform(0.0, 0.45)
    free = np.argwhere(~occ)
    if len(free) < 2:
        occ[0, 0] = occ[-1, -1] = False
        free = np.argwhere(~occ)
    a, b = free[rng.integers(len(free), size=2)]
    return occ, (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


@pytest.mark.parametrize("method", ["jps", "astar"])
def test_equals_dijkstra_on_random_grids(method):
    rng = np.random.default_rng(5)
    for _ in range(120):
        occ, s, g = random_case(rng)
        W = occ.shape[1]
        d = dijkstra(grid_graph(occ), directed=False, indices=s[1] * W + s[0])[g[1] * W + g[0]]
        if np.isinf(d):
            with pytest.raises(NoPath):
                astar(occ, s, g, method=method)
            continue
        r = astar(occ, s, g, method=method)
        assert r.cost == pytest.approx(d, abs=1e-9)
        assert path_cost(r.cells, occ) == pytest.approx(d, abs=1e-9)  # legal, no corner cut
        assert tuple(r.cells[0]) == s and tuple(r.cells[-1]) == g


def test_cell_cost_equals_weighted_dijkstra():
    rng = np.random.default_rng(6)
    for _ in range(40):
        occ, s, g = random_case(rng, 16)
        cost = rng.uniform(0, 3, occ.shape)
        W = occ.shape[1]
        graph = grid_graph(occ, cost)
        d = dijkstra(graph, directed=False, indices=s[1] * W + s[0])[g[1] * W + g[0]]
        if np.isinf(d):
            continue
        r = astar(occ, s, g, cell_cost=cost)
        assert r.cost == pytest.approx(d, abs=1e-9)
        ref = astar_reference(occ, s, g, cell_cost=cost)
        assert np.array_equal(r.cells, ref.cells)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_numba_astar_kernel_equals_reference(seed):
    occ, s, g = random_case(np.random.default_rng(seed), 20)
    try:
        ref = astar_reference(occ, s, g)
    except NoPath:
        with pytest.raises(NoPath):
            astar(occ, s, g, method="astar")
        return
    r = astar(occ, s, g, method="astar")
    assert np.array_equal(r.cells, ref.cells)  # same tie-breaking -> same path
    assert r.cost == ref.cost and r.expanded == ref.expanded
    assert astar(occ, s, g, method="jps").cost == pytest.approx(ref.cost, abs=1e-9)


def test_deterministic_and_corner_rule():
    occ = np.zeros((2, 2), bool)
    occ[0, 1] = True  # (ix=1, iy=0) blocks the diagonal (0,0)->(1,1)
    r = astar(occ, (0, 0), (1, 1))
    assert r.cost == 2.0 and r.cells.tolist() == [[0, 0], [0, 1], [1, 1]]
    occ[1, 0] = True  # squeezing between two diagonal obstacles is not allowed
    with pytest.raises(NoPath):
        astar(occ, (0, 0), (1, 1))
    a = astar(np.zeros((30, 30), bool), (0, 0), (29, 17))
    b = astar(np.zeros((30, 30), bool), (0, 0), (29, 17))
    assert np.array_equal(a.cells, b.cells)


def test_typed_failures_and_snap():
    occ = np.zeros((5, 5), bool)
    occ[2, 2] = True
    with pytest.raises(OutOfMap):
        astar(occ, (5, 0), (0, 0))
    with pytest.raises(OutOfMap):
        astar(occ, (0, 0), (0, -1))
    with pytest.raises(StartOccupied):
        astar(occ, (2, 2), (0, 0))
    with pytest.raises(GoalOccupied):
        astar(occ, (0, 0), (2, 2))
    r = astar(occ, (2, 2), (0, 0), snap_radius_cells=1.0)
    assert tuple(r.cells[0]) == (2, 1) and not occ[r.cells[0][1], r.cells[0][0]]
    walled = np.zeros((5, 5), bool)
    walled[:, 2] = True
    with pytest.raises(NoPath):
        astar(walled, (0, 0), (4, 4))


def segment_cells(a, b, n=400):
    """Cells touched by the segment between cell centres, by dense sampling (+- epsilon)."""
    t = np.linspace(0, 1, n)[:, None]
    p = (np.asarray(a) + 0.5) * (1 - t) + (np.asarray(b) + 0.5) * t
    out = set()
    for e in ((0, 0), (1e-7, 0), (-1e-7, 0), (0, 1e-7), (0, -1e-7)):
        q = np.floor(p + np.array(e)).astype(int)
        out |= {tuple(c) for c in q}
    return out


def test_pruned_path_stays_in_free_cells():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        occ = rng.random((30, 30)) < 0.25
        free = np.argwhere(~occ)
        a, b = free[rng.integers(len(free), size=2)]
        try:
            r = astar(occ, (a[1], a[0]), (b[1], b[0]))
        except NoPath:
            continue
        pr = prune_line_of_sight(occ, r.cells)
        assert tuple(pr[0]) == tuple(r.cells[0]) and tuple(pr[-1]) == tuple(r.cells[-1])
        assert len(pr) <= len(r.cells)
        for p, q in zip(pr[:-1], pr[1:], strict=True):
            assert line_of_sight(occ, p, q)
            for cx, cy in segment_cells(p, q):
                assert not occ[cy, cx]
            checked += 1
    assert checked > 50


def test_plan_path_world():
    g = Grid(np.zeros((10, 20), bool), 0.1, origin_xy_m=(-1.0, 2.0))
    wp = plan_path(g, (-0.95, 2.05), (0.95, 2.95), prune=True)
    assert wp.shape == (2, 2)
    np.testing.assert_allclose(wp, [[-0.95, 2.05], [0.95, 2.95]])
    with pytest.raises(OutOfMap):
        plan_path(g, (-2.0, 2.05), (0.95, 2.95))


@pytest.mark.skipif(not DATA.is_dir(), reason="shared MovingAI data not found at ../shared/data")
def test_movingai_optimal_lengths():
    from ftnav.world.movingai import load_map, load_scen, movingai_to_cell

    n = 0
    for m in sorted(DATA.glob("*.map")):
        g = load_map(m)
        sc = load_scen(str(m) + ".scen")
        H = g.shape[0]
        # spread over the buckets, the hardest included; fewer on the slow 1024 map
        k = 12 if g.data.size > 600_000 else 30
        for i in np.linspace(0, len(sc) - 1, k).astype(int):
            s = sc[i]
            st_ = tuple(int(v) for v in movingai_to_cell(*s.start_xy, H))
            go = tuple(int(v) for v in movingai_to_cell(*s.goal_xy, H))
            r = astar(g.data, st_, go)
            assert abs(r.cost - s.optimal_length) <= 6e-3, (m.name, i, r.cost, s.optimal_length)
            n += 1
    assert n >= 250


def _cli(argv):
    p = argparse.ArgumentParser()
    add_plan_parser(p.add_subparsers(dest="command"))
    args = p.parse_args(["plan", *argv])
    return run_plan(args)


def test_cli_json_and_errors(tmp_path, capsys):
    m = tmp_path / "t.map"
    m.write_text("type octile\nheight 3\nwidth 3\nmap\n...\n.@.\n...\n")
    s = tmp_path / "t.map.scen"
    s.write_text("version 1\n0\tt.map\t3\t3\t0\t0\t2\t2\t4.00000000\n")
    assert _cli([str(m), "--scen", str(s), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out.strip())
    assert set(rec) == {"id", "cost", "optimal", "time_ms", "expanded"}
    assert rec["cost"] == pytest.approx(4.0) and rec["optimal"] == 4.0
    assert _cli([str(m), "--start", "1,1", "--goal", "0,0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "start_occupied" in err
    assert _cli([str(m), "--start", "1,x", "--goal", "0,0"]) == 2
    assert "--start" in capsys.readouterr().err


# --- cost-to-go and cost-aware planning on a Nav2 uint8 cost map ---------------------------


@settings(derandomize=True, max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_cost_to_go_matches_astar(seed, with_cost):
    from ftnav.planning.astar import cost_to_go

    rng = np.random.default_rng(seed)
    H, W = (int(v) for v in rng.integers(2, 14, 2))
    occ = rng.random((H, W)) < 0.25
    cc = rng.random((H, W)) * 3 if with_cost else None
    free = np.argwhere(~occ)
    if len(free) < 2:
        return
    gy, gx = free[rng.integers(len(free))]
    field = cost_to_go(occ, (gx, gy), cell_cost=cc)
    for sy, sx in free[: 12]:
        try:
            ref = astar_reference(occ, (sx, sy), (gx, gy), cell_cost=cc).cost
        except NoPath:
            assert np.isinf(field[sy, sx])
            continue
        assert field[sy, sx] == pytest.approx(ref, rel=1e-12, abs=1e-12)
    assert np.all(np.isinf(field[occ]))


def test_costmap_planner_keeps_off_walls_and_passes_margins():
    from ftnav.planning.astar import astar_on_costmap, costmap_cell_cost
    from ftnav.planning.layers import inflation_costs

    res = 0.05
    occ = np.zeros((60, 80), bool)
    occ[:5, :] = True  # wall along the bottom (y < 0.25 m)
    cost = inflation_costs(occ, res, 0.2, 1.0, 3.0)
    s, t = (5, 11), (74, 11)  # 0.3 m above the wall's face
    unit = astar(cost >= 253, s, t)
    aware = astar_on_costmap(cost, s, t)
    assert unit.cells[:, 1].max() == 11  # unit cost: straight along the wall
    assert aware.cells[:, 1].max() >= 20  # cost-aware: swings away from the wall
    # a gap whose every cell is in the decay band: passable (a cost, not a wall)
    occ2 = np.zeros((30, 30), bool)
    occ2[:, 15] = True
    occ2[14:17, 15] = False  # a 3-cell gap
    cost2 = inflation_costs(occ2, res, 0.04, 0.5, 10.0)
    blocked, pen = costmap_cell_cost(cost2)
    assert not blocked[15, 15] and pen[15, 15] > 1.0
    r = astar_on_costmap(cost2, (2, 15), (27, 15))
    assert [15, 15] in r.cells.tolist()
    with pytest.raises(NoPath):
        astar_on_costmap(cost2, (2, 15), (27, 15), blocked_cost=100)  # gap costs 138
