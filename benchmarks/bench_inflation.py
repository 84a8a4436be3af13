"""Inflation benchmark: a 1024x1024 map inflated by a robot radius, exact disk, three ways.

    python benchmarks/bench_inflation.py [--quick]

Compared in one process, interleaved: ftnav ``inflate`` (numba disk dilation on 64-cell bit words), scipy's exact
Euclidean distance transform thresholded, OpenCV ``dilate`` with the exact disk kernel
(``i^2 + j^2 <= R^2``), and OpenCV's ``distanceTransform`` (DIST_L2, DIST_MASK_PRECISE)
thresholded. Every result is compared cell by cell with scipy's in the same run. Writes
benchmarks/results/inflation.json and prints a markdown table.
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
from scipy import ndimage  # noqa: E402

from ftnav.planning.costmap import inflate  # noqa: E402
from ftnav.world.grid import Grid  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args()
    import cv2

    rng = np.random.default_rng(a.seed)
    repeat = 5 if a.quick else 15
    res = 0.05
    maps = {
        "random-2%": rng.random((1024, 1024)) < 0.02,
        "walls": np.zeros((1024, 1024), bool),
    }
    w = maps["walls"]
    w[::64, :] = True
    w[:, ::64] = True
    w[rng.random(w.shape) < 0.002] = True

    t0 = time.perf_counter()
    inflate(Grid(np.zeros((8, 8), bool) | np.eye(8, dtype=bool), res), 0.1)
    warm = {"ftnav_first_call_s": time.perf_counter() - t0}

    radii = (0.25, 0.5) if a.quick else (0.15, 0.25, 0.5, 1.0)
    rows, out = [], []
    for mname, occ in maps.items():
        g = Grid(occ, res)
        u8 = occ.view(np.uint8)
        inv8 = (~occ).view(np.uint8)
        for r in radii:
            R2 = (r / res) ** 2 * (1 + 1e-9)
            R = int(math.floor(math.sqrt(R2)))
            yy, xx = np.mgrid[-R : R + 1, -R : R + 1]
            kern = (xx**2 + yy**2 <= R2).astype(np.uint8)
            engines = {
                "ftnav": lambda g=g, r=r: inflate(g, r).data,
                "scipy_edt": lambda occ=occ, R2=R2: ndimage.distance_transform_edt(~occ) ** 2 <= R2,
                "cv2_dilate_disk": lambda u8=u8, k=kern: cv2.dilate(u8, k).astype(bool),
                "cv2_distance_transform": lambda inv8=inv8, R2=R2: (
                    cv2.distanceTransform(inv8, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(
                        np.float64
                    )
                    ** 2
                    <= R2 * (1 + 1e-6)
                ),
            }
            ref = engines["scipy_edt"]()
            times: dict[str, list[float]] = {e: [] for e in engines}
            exact = {e: bool(np.array_equal(f(), ref)) for e, f in engines.items()}
            for k in range(repeat):  # interleaved, rotating order
                names = list(engines)
                for e in names[k % len(names) :] + names[: k % len(names)]:
                    times[e] += time_call(engines[e], 1)
            base = float(np.median(times["ftnav"]))
            for e, t in times.items():
                med = float(np.median(t))
                rec = {
                    "map": mname,
                    "radius_m": r,
                    "radius_cells": R,
                    "engine": e,
                    "median_ms": med * 1e3,
                    "min_ms": min(t) * 1e3,
                    "max_ms": max(t) * 1e3,
                    "exact": exact[e],
                    "ftnav_ratio": base / med,
                }
                out.append(rec)
                rows.append(
                    [
                        mname,
                        r,
                        R,
                        e,
                        med * 1e3,
                        f"{min(t) * 1e3:.3g}-{max(t) * 1e3:.3g}",
                        exact[e],
                        base / med,
                    ]
                )
    table = markdown_table(rows, ["map", "radius m", "R cells", "engine", "median ms", "min-max ms", "exact",
                                  "ftnav/engine"])
    payload = {
        "benchmark": "inflation of a 1024x1024 grid (0.05 m) by a radius, exact disk",
        "machine": machine_info(),
        "quick": a.quick,
        "repeat": repeat,
        "warmup": warm,
        "notes": "ftnav_ratio = ftnav time / engine time (< 1: ftnav faster); exact = equal to "
        "scipy's EDT thresholded, cell by cell.",
        "results": out,
        "table": table,
    }
    path = write_result("inflation", payload)
    print(table)
    print(f"\nwarm-up: {warm}\nmachine: {payload['machine']}\nwritten {path}")
    return 0 if all(r["exact"] for r in out if r["engine"] == "ftnav") else 1


if __name__ == "__main__":
    sys.exit(main())
