"""BARN passability: in how many of the 300 worlds does the Jackal's footprint find an SE(2) path?

    python benchmarks/bench_barn_passability.py [--quick] [--data DIR] [--resolution 0.01]

For every world: the cylinders are rasterised at ``--resolution`` (a cell is lethal when it
overlaps a cylinder, :func:`ftnav.world.barn.rasterize_cylinders`) over the pen, the field and
the goal region; the Nav2 inflation layer (inscribed radius of the footprint, Nav2's defaults
0.55 m / 10.0) gives the cost map; :func:`ftnav.planning.hybrid_astar.plan_se2` plans from the
challenge's start pose ``(-2.25, 3.0, 1.57)`` to the goal ``(-2.25, 13.0)`` (any final heading)
with the Jackal's polygon footprint (chassis 0.420 x 0.310 m plus four 0.196 x 0.040 m wheels
at x = +-0.131, y = +-0.1878 m; the 1.28 cm slot between each wheel and the chassis is filled,
so the polygon is 20 vertices, 0.458 x 0.4156 m overall). Every returned path is checked again
here, pose by pose and between poses, against the exact cylinder geometry (polygon-to-circle
distance), independent of the raster.

A world without a path is replanned on a raster twice as fine; if it stays without one, the
footprint is checked exactly (against the circles, no raster) along BARN's reference path,
heading along the path: the poses where it overlaps a cylinder, and by how much, are reported.

``--quick`` runs every 30th world (10 worlds, under a minute). Plan times exclude the map
build (rasterise + inflate, reported separately) and the JIT warm-up (one untimed call first). Writes
``benchmarks/results/barn_passability.json`` and prints a summary.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.errors import PlanningError  # noqa: E402
from ftnav.planning.hybrid_astar import HybridAStarConfig, plan_se2_result  # noqa: E402
from ftnav.planning.layers import InflationLayerConfig, footprint_radii, inflation_costs  # noqa: E402
from ftnav.world.barn import BARN_N_WORLDS, barn_world, rasterize_cylinders  # noqa: E402

# the data folder: --data, else $FTNAV_BARN_DIR, else ../shared/data/barn beside the repo
DATA = Path(os.environ.get("FTNAV_BARN_DIR") or
            Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "barn")
BOUNDS_M = (-4.8, 0.3, -0.3, 13.8)  # x_min, x_max, y_min, y_max: pen, field, goal

# The Jackal's collision geometry projected to the ground, as one simple polygon (CCW).
# Defined here until robot/footprint.py has the preset.
_CX, _CY = 0.21, 0.155  # chassis half sizes
_WX0, _WX1, _WY = 0.033, 0.229, 0.2078  # wheel x extent (0.131 -+ 0.098) and outer y
JACKAL_FOOTPRINT_M = np.array([
    [_WX1, -_WY], [_WX1, -_CY], [_CX, -_CY], [_CX, _CY], [_WX1, _CY], [_WX1, _WY],
    [_WX0, _WY], [_WX0, _CY], [-_WX0, _CY], [-_WX0, _WY], [-_WX1, _WY], [-_WX1, _CY],
    [-_CX, _CY], [-_CX, -_CY], [-_WX1, -_CY], [-_WX1, -_WY], [-_WX0, -_WY], [-_WX0, -_CY],
    [_WX0, -_CY], [_WX0, -_WY],
])


def polygon_circle_clearance(poly: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """Signed clearance (m) between a world-frame polygon ``(K, 2)`` and each circle
    ``(C, 3)`` ``[x, y, r]``: distance from the circle to the polygon, negative when they
    overlap (a centre inside the polygon counts as overlap by ``r + depth``)."""
    a = poly
    b = np.roll(poly, -1, axis=0)
    c = circles[:, None, :2]
    e = (b - a)[None]
    t = np.clip(np.einsum("cke,cke->ck", c - a[None], e) / np.einsum("cke,cke->ck", e, e), 0, 1)
    d = np.linalg.norm(a[None] + t[..., None] * e - c, axis=2).min(axis=1)
    # even-odd inside test of each centre
    ay, by = a[None, :, 1], b[None, :, 1]
    cx, cy = circles[:, None, 0], circles[:, None, 1]
    cross = (ay > cy) != (by > cy)
    xint = a[None, :, 0] + (cy - ay) * (b[None, :, 0] - a[None, :, 0]) / np.where(by != ay, by - ay, 1)
    inside = (np.sum(cross & (cx < xint), axis=1) % 2) == 1
    return np.where(inside, -d, d) - circles[:, 2]


def posed(fp: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.column_stack([pose[0] + c * fp[:, 0] - s * fp[:, 1], pose[1] + s * fp[:, 0] + c * fp[:, 1]])


def exact_path_clearance(path: np.ndarray, circles: np.ndarray, fp: np.ndarray, step_m: float) -> float:
    """Smallest polygon-to-cylinder clearance (m) along ``path`` (N, 3), interpolated so that
    no footprint point moves more than ``step_m`` between checked poses."""
    rc = float(np.max(np.hypot(fp[:, 0], fp[:, 1])))
    best = math.inf
    for i in range(len(path)):
        if i == 0:
            poses = path[:1]
        else:
            p0, p1 = path[i - 1], path[i]
            dth = (p1[2] - p0[2] + math.pi) % (2 * math.pi) - math.pi
            move = math.hypot(*(p1[:2] - p0[:2])) + rc * abs(dth)
            m = max(1, math.ceil(move / step_m))
            f = np.arange(1, m + 1)[:, None] / m
            poses = np.column_stack([p0[:2] + f * (p1[:2] - p0[:2]), p0[2] + f[:, 0] * dth])
        for q in poses:
            # circles beyond rc + 1 m cannot be the nearest when one is within that range
            near = circles[np.hypot(circles[:, 0] - q[0], circles[:, 1] - q[1]) < rc + 1.0]
            if len(near) == 0:
                near = circles
            best = min(best, float(polygon_circle_clearance(posed(fp, q), near).min()))
    return best


def build_costmap(world, res: float, inflation: InflationLayerConfig, fp: np.ndarray):
    grid = rasterize_cylinders(world.cylinders, res, BOUNDS_M)
    ri, _ = footprint_radii(fp)
    cost = inflation_costs(grid.data, res, ri, inflation.inflation_radius_m, inflation.cost_scaling_factor)
    return grid, cost


def reference_path_poses(world) -> np.ndarray:
    """BARN's reference path at the cylinder-cell centres, heading along the path."""
    rc = world.path_rc
    xy = np.column_stack([-4.425 + 0.15 * rc[:, 0], 5.175 + 0.15 * rc[:, 1]])
    keep = np.r_[True, np.any(np.diff(xy, axis=0) != 0, axis=1)]
    xy = xy[keep]
    d = np.diff(xy, axis=0)
    th = np.arctan2(d[:, 1], d[:, 0])
    th = np.r_[th, th[-1]]
    return np.column_stack([xy, th])


def diagnose(world, fp: np.ndarray) -> dict:
    """Exact (circle) footprint check along the reference path, heading along it."""
    poses = reference_path_poses(world)
    bad = []
    for i, q in enumerate(poses):
        cl = polygon_circle_clearance(posed(fp, q), world.cylinders)
        j = int(np.argmin(cl))
        if cl[j] < 0:
            bad.append({"pose": i, "xy_m": [round(float(q[0]), 3), round(float(q[1]), 3)],
                        "heading_deg": round(math.degrees(q[2]), 1),
                        "cylinder_xy_m": [round(float(v), 3) for v in world.cylinders[j, :2]],
                        "overlap_m": round(float(-cl[j]), 4)})
    return {"reference_poses": len(poses), "reference_poses_overlapping": len(bad), "first": bad[:5]}


def run_world(index: int, data: Path, res: float, inflation: InflationLayerConfig,
              config: HybridAStarConfig, fp: np.ndarray) -> dict:
    world = barn_world(index, data)
    t0 = time.perf_counter()
    grid, cost = build_costmap(world, res, inflation, fp)
    t1 = time.perf_counter()
    row: dict = {"world": index, "map_s": t1 - t0}
    try:
        plan = plan_se2_result(cost, grid.origin_xy_m, res, fp, world.start_pose, world.goal_xy_m, config)
        t2 = time.perf_counter()
        path = plan.path
        row.update(found=True, plan_s=t2 - t1, expanded=plan.expanded, poses=len(path),
                   reversing_poses=int(plan.reverse.sum()),
                   length_m=float(np.sum(np.hypot(*np.diff(path[:, :2], axis=0).T))),
                   exact_clearance_m=exact_path_clearance(path, world.cylinders, fp, res / 2))
    except PlanningError as e:
        t2 = time.perf_counter()
        row.update(found=False, plan_s=t2 - t1, error=f"{type(e).__name__}: {e}")
        grid2, cost2 = build_costmap(world, res / 2, inflation, fp)
        try:
            plan2 = plan_se2_result(cost2, grid2.origin_xy_m, res / 2, fp, world.start_pose,
                                    world.goal_xy_m, config)
            row["finer_raster"] = {"resolution_m": res / 2, "found": True,
                                   "exact_clearance_m": exact_path_clearance(
                                       plan2.path, world.cylinders, fp, res / 4)}
        except PlanningError as e2:
            row["finer_raster"] = {"resolution_m": res / 2, "found": False,
                                   "error": f"{type(e2).__name__}: {e2}"}
        row["diagnosis"] = diagnose(world, fp)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="every 30th world (10)")
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--resolution", type=float, default=0.01, help="raster cell (m)")
    ap.add_argument("--worlds", type=str, default=None, help="comma-separated world indices")
    args = ap.parse_args()
    fp = JACKAL_FOOTPRINT_M
    inflation = InflationLayerConfig()
    config = HybridAStarConfig()
    if args.worlds:
        worlds = [int(w) for w in args.worlds.split(",")]
    else:
        worlds = list(range(0, BARN_N_WORLDS, 30 if args.quick else 1))
    # JIT warm-up (numba cache load or compile), untimed
    run_world(worlds[0], args.data, args.resolution, inflation, config, fp)
    rows = []
    for i in worlds:
        r = run_world(i, args.data, args.resolution, inflation, config, fp)
        rows.append(r)
        tag = "path" if r["found"] else "NO PATH"
        extra = (f"exp {r['expanded']:6d}  clear {r['exact_clearance_m'] * 100:5.2f} cm"
                 if r["found"] else r["error"][:90])
        print(f"world {i:3d}  {tag:7s}  plan {r['plan_s']:.3f} s  map {r['map_s']:.3f} s  {extra}",
              flush=True)
    found = [r for r in rows if r["found"]]
    t_plan = np.array([r["plan_s"] for r in found]) if found else np.array([np.nan])
    t_map = np.array([r["map_s"] for r in rows])
    summary = {
        "worlds": len(rows), "with_path": len(found),
        "without_path": [r["world"] for r in rows if not r["found"]],
        "plan_s_median": float(np.median(t_plan)), "plan_s_mean": float(np.mean(t_plan)),
        "plan_s_p90": float(np.percentile(t_plan, 90)), "plan_s_max": float(np.max(t_plan)),
        "map_s_median": float(np.median(t_map)),
        "expanded_median": float(np.median([r["expanded"] for r in found])) if found else None,
        "min_exact_clearance_m": min((r["exact_clearance_m"] for r in found), default=None),
        "paths_with_reversing": sum(1 for r in found if r["reversing_poses"] > 0),
    }
    payload = {
        "benchmark": "barn_passability", "quick": args.quick, "resolution_m": args.resolution,
        "bounds_m": BOUNDS_M, "footprint_m": JACKAL_FOOTPRINT_M.tolist(),
        "inflation": {"inflation_radius_m": inflation.inflation_radius_m,
                      "cost_scaling_factor": inflation.cost_scaling_factor},
        "planner": {k: getattr(config, k) for k in config.__slots__},
        "machine": machine_info(), "summary": summary, "worlds": rows,
    }
    out = write_result("barn_passability_quick" if args.quick else "barn_passability", payload)
    print()
    print(markdown_table(
        [[summary["worlds"], summary["with_path"], summary["plan_s_median"], summary["plan_s_p90"],
          summary["plan_s_max"], summary["map_s_median"], summary["expanded_median"],
          summary["min_exact_clearance_m"]]],
        ["worlds", "with path", "plan median (s)", "plan p90 (s)", "plan max (s)",
         "map build median (s)", "expanded median", "min exact clearance (m)"]))
    for r in rows:
        if not r["found"]:
            print(f"world {r['world']}: {r['error']}; finer raster: {r['finer_raster']}; "
                  f"reference path: {r['diagnosis']}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
