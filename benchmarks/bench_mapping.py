"""Mapping benchmark: one 640-column depth row (and one 360-beam laser scan) fused into a
512x512 log-odds map at 0.05 m.

    python benchmarks/bench_mapping.py [--quick]

Timed: ``OccupancyMapper.update_depth`` (valid-column selection, range = depth / cos(alpha),
exact grid traversal of every column, per-scan fusion, clamping) and ``update_scan`` for a
360-beam 10 m laser, from poses spread over the map; JIT warm-up reported separately.
Correctness in the same run: the numba update equals the plain-Python reference on the same
readings. No peer: no pip-installable log-odds grid mapper with a depth-row model was found
(OctoMap's Python bindings need a C++ toolchain build). Writes benchmarks/results/mapping.json
and prints a markdown table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, time_call, write_result  # noqa: E402
from bench_raycast import make_map  # noqa: E402

from ftnav.perception.occupancy import (  # noqa: E402
    OccupancyConfig,
    OccupancyMapper,
    depth_row_rays,
    laser_scan_rays,
    update_logodds_reference,
)
from ftnav.sensors.raycast_grid import GridRayCaster  # noqa: E402
from ftnav.sensors.types import DepthConfig, DepthRow, LaserConfig, LaserScan  # noqa: E402
from ftnav.world.grid import Grid  # noqa: E402

RES = 0.05


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    occ = make_map("rooms", rng)
    world = Grid(occ, RES)
    dc = DepthConfig()
    lc = LaserConfig(fov_rad=2 * np.pi, n_beams=360, range_max_m=10.0, n_sectors=0)
    depth_cam = GridRayCaster(world, dc.angles_rad, 12.0)
    laser = GridRayCaster(world, lc.angles_rad, lc.range_max_m)
    cfg = OccupancyConfig()
    n_poses = 20 if a.quick else 100
    free = np.argwhere(~occ)
    sel = free[rng.choice(len(free), n_poses, replace=False)]
    poses = np.column_stack([(sel[:, 1] + 0.5) * RES, (sel[:, 0] + 0.5) * RES,
                             rng.uniform(-np.pi, np.pi, n_poses)])

    def depth_row(p):
        r = depth_cam.scan(p)
        d = r * np.cos(dc.angles_rad)  # Kinect depth along the optical axis
        d[(d < dc.range_min_m) | (d > dc.range_max_m)] = 0.0  # the driver's "no data"
        return DepthRow(d, dc.angles_rad, dc.range_min_m, dc.range_max_m)

    def laser_scan(p):
        r = laser.scan(p)
        return LaserScan(r, lc.angles_rad, r >= lc.range_max_m, lc.range_min_m, lc.range_max_m)

    rows_d = [depth_row(p) for p in poses]
    scans = [laser_scan(p) for p in poses]

    t0 = time.perf_counter()
    OccupancyMapper(cfg, (8, 8), RES).update_depth([0.1, 0.1, 0.0], rows_d[0])
    warmup_s = time.perf_counter() - t0

    # correctness against the reference on a few readings
    err = 0.0
    for p, row, sc in list(zip(poses, rows_d, scans, strict=True))[:3]:
        for rays in (depth_row_rays(row), laser_scan_rays(sc)):
            m = OccupancyMapper(cfg, occ.shape, RES)
            m.update_rays(p, *rays)
            ref = update_logodds_reference(np.zeros(occ.shape), RES, (0.0, 0.0), p, *rays, cfg)
            err = max(err, float(np.abs(m.logodds_ - ref).max()))

    m = OccupancyMapper(cfg, occ.shape, RES)
    td = np.array([min(time_call(lambda p=p, r=r: m.update_depth(p, r), 3))
                   for p, r in zip(poses, rows_d, strict=True)])
    tl = np.array([min(time_call(lambda p=p, s=s: m.update_scan(p, s), 3))
                   for p, s in zip(poses, scans, strict=True)])
    valid_cols = float(np.mean([np.count_nonzero(r.depth_m) for r in rows_d]))
    ros = m.to_ros_int8().data
    wrong = int(np.count_nonzero(occ[ros == 0]) + np.count_nonzero(~occ[ros == 100]))
    rows = [["depth row 640 cols", valid_cols, float(np.median(td)) * 1e3, float(td.min()) * 1e3,
             float(td.max()) * 1e3],
            ["laser 360 beams 10 m", 360.0, float(np.median(tl)) * 1e3, float(tl.min()) * 1e3,
             float(tl.max()) * 1e3]]
    note = (f"JIT warm-up {warmup_s:.2f} s (excluded); {n_poses} poses; max |numba - reference| "
            f"{err:.1e}; cells mapped against the truth: {wrong} wrong of "
            f"{int(np.count_nonzero(ros >= 0))} known; no peer")
    table = markdown_table(rows, ["reading", "valid beams", "median ms", "min ms", "max ms"])
    res = {"benchmark": "log-odds mapping into 512x512 @ 0.05 m. " + note, "table": table,
           "machine": machine_info(), "jit_warmup_s": warmup_s, "max_abs_err_vs_reference": err,
           "wrong_cells": wrong, "depth_ms_median": float(np.median(td)) * 1e3,
           "laser_ms_median": float(np.median(tl)) * 1e3, "valid_depth_cols_mean": valid_cols}
    path = write_result("mapping", res)
    print(note)
    print(table)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
