"""Grid A* benchmark: ftnav (JPS, and plain A*) against nano-astar and the other peers.

    python benchmarks/bench_astar.py [--quick]

All engines answer the same queries in one process, interleaved query by query (the engine
order rotates). Per query each engine runs ``--repeat`` times and its median counts. Costs are
checked in the same run: ftnav and nano-astar must match the MovingAI optimal lengths (print
rounding: 6e-3) and each other on the synthetic maps (1e-6); pyastar2d cuts corners, so its
path-length excess over the optimum is reported instead. The slow peers (networkx, pathfinding,
scipy.sparse.csgraph.dijkstra) run on a small subset only. JIT warm-up (the first call, which
loads numba's on-disk cache or compiles) is timed separately and excluded.

Writes benchmarks/results/astar.json and prints a markdown table.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, time_call, write_result  # noqa: E402

from ftnav.planning.astar import astar  # noqa: E402
from ftnav.world.movingai import load_map, load_scen, movingai_to_cell  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "movingai"
SQRT2 = math.sqrt(2.0)


# ------------------------------------------------------------------ synthetic maps (seeded)


def random_map(n: int, density: float, rng: np.random.Generator) -> np.ndarray:
    return rng.random((n, n)) < density


def maze_map(n: int, corridor: int, rng: np.random.Generator) -> np.ndarray:
    """Perfect maze (randomised DFS) with corridors ``corridor`` cells wide, walls 1 cell."""
    p = corridor + 1
    k = (n - 1) // p
    occ = np.ones((n, n), bool)
    seen = np.zeros((k, k), bool)
    stack = [(0, 0)]
    seen[0, 0] = True

    def carve(i: int, j: int) -> None:
        occ[1 + i * p : 1 + i * p + corridor, 1 + j * p : 1 + j * p + corridor] = False

    carve(0, 0)
    while stack:
        i, j = stack[-1]
        nb = [(i + a, j + b) for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1))]
        nb = [(a, b) for a, b in nb if 0 <= a < k and 0 <= b < k and not seen[a, b]]
        if not nb:
            stack.pop()
            continue
        a, b = nb[int(rng.integers(len(nb)))]
        seen[a, b] = True
        carve(a, b)
        r0, r1 = sorted((1 + i * p, 1 + a * p))
        c0, c1 = sorted((1 + j * p, 1 + b * p))
        occ[r0 : r1 + corridor, c0 : c1 + corridor] = False
        stack.append((a, b))
    return occ


def room_map(n: int, room: int, door: int, rng: np.random.Generator) -> np.ndarray:
    """Grid of ``room``-sized rooms, 1-cell walls, one door per wall, some clutter inside."""
    occ = rng.random((n, n)) < 0.05
    for w in range(0, n, room):
        occ[w, :] = True
        occ[:, w] = True
    for w in range(room, n - 1, room):
        for start in range(0, n - room + 1, room):
            d = start + 1 + int(rng.integers(0, room - door - 1))
            occ[w, d : d + door] = False  # door in a horizontal wall
            d = start + 1 + int(rng.integers(0, room - door - 1))
            occ[d : d + door, w] = False  # door in a vertical wall
    return occ


def reachable_pairs(occ: np.ndarray, k: int, rng: np.random.Generator) -> list[tuple]:
    """``k`` start/goal cell pairs ``(ix, iy)`` in the largest component, not too close."""
    from scipy import ndimage

    # with no corner cutting, reachability is 4-connectivity
    lab, nlab = ndimage.label(~occ)
    sizes = np.bincount(lab.ravel())
    sizes[0] = 0
    cells = np.argwhere(lab == int(np.argmax(sizes)))
    n = occ.shape[0]
    out = []
    while len(out) < k:
        a, b = cells[rng.integers(len(cells), size=2)]
        if np.abs(a - b).max() >= n // 4:
            out.append(((int(a[1]), int(a[0])), (int(b[1]), int(b[0]))))
    return out


# ------------------------------------------------------------------ engines


def octile_len(cells_rc: np.ndarray) -> float:
    d = np.abs(np.diff(np.asarray(cells_rc), axis=0))
    nd = int(np.sum((d[:, 0] == 1) & (d[:, 1] == 1)))
    return float(len(d) - nd + SQRT2 * nd)


class Engines:
    """Each engine: ``fn(start_ixiy, goal_ixiy) -> cost`` on one prepared map."""

    def __init__(self, occ: np.ndarray, slow: bool) -> None:
        import nano_astar
        import pyastar2d

        self.occ = occ
        self.occ8 = np.ascontiguousarray(occ.view(np.uint8))
        self.weights = np.where(occ, np.inf, 1.0).astype(np.float32)
        self._nano = nano_astar.astar
        self._pya = pyastar2d.astar_path
        self.slow = slow
        if slow:
            self._prepare_slow()

    def ftnav(self, s, g):
        return astar(self.occ, s, g).cost

    def ftnav_astar(self, s, g):
        return astar(self.occ, s, g, method="astar").cost

    def nano(self, s, g):
        r = self._nano(self.occ8, (s[1], s[0]), (g[1], g[0]))
        return math.nan if r is None else float(r[1])

    def pyastar2d(self, s, g):
        p = self._pya(self.weights, (s[1], s[0]), (g[1], g[0]), allow_diagonal=True)
        return math.nan if p is None else octile_len(p)

    # slow peers ------------------------------------------------------------
    def _prepare_slow(self) -> None:
        import networkx as nx
        from scipy.sparse import coo_matrix

        occ = self.occ
        H, W = occ.shape
        rows, cols, ws = [], [], []
        free = ~occ
        for dx, dy, w in ((1, 0, 1.0), (0, 1, 1.0), (1, 1, SQRT2), (-1, 1, SQRT2)):
            ys, xs = np.nonzero(free)
            jx, jy = xs + dx, ys + dy
            ok = (jx >= 0) & (jx < W) & (jy < H)
            xs, ys, jx, jy = xs[ok], ys[ok], jx[ok], jy[ok]
            ok = free[jy, jx]
            if dx and dy:
                ok &= free[ys, jx] & free[jy, xs]
            rows.append(ys[ok] * W + xs[ok])
            cols.append(jy[ok] * W + jx[ok])
            ws.append(np.full(int(ok.sum()), w))
        r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(ws)
        self.csr = coo_matrix((w, (r, c)), shape=(H * W, H * W)).tocsr()
        G = nx.Graph()
        G.add_weighted_edges_from(zip(r.tolist(), c.tolist(), w.tolist(), strict=True))
        self.G = G
        self.W = W

    def scipy_dijkstra(self, s, g):
        from scipy.sparse.csgraph import dijkstra

        W = self.W
        return float(dijkstra(self.csr, directed=False, indices=s[1] * W + s[0])[g[1] * W + g[0]])

    def networkx(self, s, g):
        import networkx as nx

        W = self.W

        def h(a, b):
            dx, dy = abs(a % W - b % W), abs(a // W - b // W)
            return max(dx, dy) + (SQRT2 - 1) * min(dx, dy)

        return float(nx.astar_path_length(self.G, s[1] * W + s[0], g[1] * W + g[0], h))

    def pathfinding(self, s, g):
        from pathfinding.core.diagonal_movement import DiagonalMovement
        from pathfinding.core.grid import Grid as PFGrid
        from pathfinding.finder.a_star import AStarFinder

        # pathfinding uses (x, y) = (column, row); its matrix is indexed [row][column]
        grid = PFGrid(matrix=(~self.occ).astype(int).tolist())
        finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)
        path, _ = finder.find_path(grid.node(s[0], s[1]), grid.node(g[0], g[1]), grid)
        return octile_len(np.array([(n.y, n.x) for n in path]))


FAST = ("ftnav", "ftnav_astar", "nano", "pyastar2d")
SLOW = ("scipy_dijkstra", "networkx", "pathfinding")


def run_set(name, occ, queries, optimal, repeat, n_slow, rng_order):
    eng = Engines(occ, slow=n_slow > 0)
    rec = []
    for qi, (s, g) in enumerate(queries):
        names = list(FAST) + (list(SLOW) if qi < n_slow else [])
        order = [names[(qi + j) % len(names)] for j in range(len(names))]
        row = {"set": name, "query": qi, "start": s, "goal": g, "optimal": optimal[qi]}
        for e in order:
            fn = getattr(eng, e)
            cost = fn(s, g)
            reps = repeat if e in FAST else 1
            t = time_call(lambda fn=fn, s=s, g=g: fn(s, g), reps)
            row[e] = {"cost": cost, "time_ms": float(np.median(t)) * 1e3}
        rec.append(row)
    return rec


def summarize(records, group):
    """Rows per engine: n, median, min, max (ms), median per-query ratio vs nano, correctness."""
    rows = []
    for e in FAST + SLOW:
        rs = [r for r in records if e in r]
        if not rs:
            continue
        t = np.array([r[e]["time_ms"] for r in rs])
        ratio = np.array([r[e]["time_ms"] / r["nano"]["time_ms"] for r in rs])
        ref = np.array(
            [r["optimal"] if r["optimal"] is not None else r["nano"]["cost"] for r in rs]
        )
        cost = np.array([r[e]["cost"] for r in rs])
        tol = np.array([6e-3 if r["optimal"] is not None else 1e-6 for r in rs])
        ok = int(np.sum(np.abs(cost - ref) <= tol))
        excess = float(np.median(cost / ref - 1.0) * 100)
        rows.append(
            {
                "set": group,
                "engine": e,
                "n": len(rs),
                "median_ms": float(np.median(t)),
                "min_ms": float(t.min()),
                "max_ms": float(t.max()),
                "median_ratio_vs_nano": float(np.median(ratio)),
                "optimal": f"{ok}/{len(rs)}",
                "median_excess_pct": excess,
            }
        )
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer queries (about a minute)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seed", type=int, default=2024)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    per_map = 15 if a.quick else 60
    per_syn = 8 if a.quick else 30

    # warm-up, timed separately
    t0 = time.perf_counter()
    astar(np.zeros((4, 4), bool), (0, 0), (3, 3))
    t_jps = time.perf_counter() - t0
    t0 = time.perf_counter()
    astar(np.zeros((4, 4), bool), (0, 0), (3, 3), method="astar")
    t_astar = time.perf_counter() - t0
    import nano_astar

    t0 = time.perf_counter()
    nano_astar.astar(np.zeros((4, 4), np.uint8), (0, 0), (3, 3))
    t_nano = time.perf_counter() - t0
    warm = {
        "ftnav_jps_first_call_s": t_jps,
        "ftnav_astar_first_call_s": t_astar,
        "nano_first_call_s": t_nano,
    }

    records = []
    if DATA.is_dir():
        for m in sorted(DATA.glob("*.map")):
            g = load_map(m)
            sc = load_scen(str(m) + ".scen")
            H = g.shape[0]
            idx = np.linspace(0, len(sc) - 1, per_map).astype(int)
            qs, opt = [], []
            for i in idx:
                s = sc[i]
                qs.append(
                    (
                        tuple(int(v) for v in movingai_to_cell(*s.start_xy, H)),
                        tuple(int(v) for v in movingai_to_cell(*s.goal_xy, H)),
                    )
                )
                opt.append(s.optimal_length)
            n_slow = 3 if m.stem in ("den312d", "lak303d") else 0
            print(f"movingai {m.stem}: {len(qs)} queries", file=sys.stderr)
            records += run_set(f"movingai/{m.stem}", g.data, qs, opt, a.repeat, n_slow, rng)
    else:
        print(f"MovingAI data not found at {DATA}; synthetic maps only", file=sys.stderr)

    gens = {
        "random-25%": lambda n: random_map(n, 0.25, rng),
        "maze-w4": lambda n: maze_map(n, 4, rng),
        "rooms-32": lambda n: room_map(n, 32, 4, rng),
    }
    for n in (512, 1024):
        for kind, gen in gens.items():
            occ = gen(n)
            qs = reachable_pairs(occ, per_syn, rng)
            print(f"synthetic {kind} {n}: {len(qs)} queries", file=sys.stderr)
            n_slow = 1 if n == 512 and kind == "random-25%" else 0
            records += run_set(
                f"synthetic/{kind}-{n}", occ, qs, [None] * len(qs), a.repeat, n_slow, rng
            )

    sets = sorted({r["set"] for r in records})
    summary = []
    for sname in sets:
        summary += summarize([r for r in records if r["set"] == sname], sname)
    for grp in ("movingai", "synthetic"):
        rs = [r for r in records if r["set"].startswith(grp + "/")]
        if rs:
            summary += summarize(rs, grp + " (all)")
    payload = {
        "benchmark": "grid A*, 8-connected, octile, no corner cutting",
        "machine": machine_info(),
        "quick": a.quick,
        "repeat": a.repeat,
        "seed": a.seed,
        "warmup": warm,
        "notes": (
            "ratio = ftnav time / nano-astar time per query, median over queries. "
            "ftnav = jump point search (default), ftnav_astar = plain heap A*. pyastar2d cuts "
            "corners: its cost column is the octile length of its path, and median_excess_pct "
            "its excess over the optimum. Slow peers ran on a subset (n column)."
        ),
        "summary": summary,
        "queries": records,
    }
    headers = [
        "set",
        "engine",
        "n",
        "median ms",
        "min-max ms",
        "ratio vs nano",
        "optimal",
        "excess %",
    ]
    rows = [
        [
            r["set"],
            r["engine"],
            r["n"],
            r["median_ms"],
            f"{r['min_ms']:.3g}-{r['max_ms']:.3g}",
            r["median_ratio_vs_nano"],
            r["optimal"],
            round(r["median_excess_pct"], 3),
        ]
        for r in summary
    ]
    payload["table"] = markdown_table(rows, headers)
    path = write_result("astar", payload)
    print(markdown_table(rows, headers))
    print(f"\nwarm-up (first call, s): {warm}")
    print(f"machine: {payload['machine']}")
    print(f"written {path}")
    bad = [
        r
        for r in summary
        if r["engine"] in ("ftnav", "ftnav_astar", "nano")
        and r["optimal"].split("/")[0] != r["optimal"].split("/")[1]
    ]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
