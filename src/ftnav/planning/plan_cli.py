"""``ftnav plan``: run the grid planner on a MovingAI map (with its scenarios) or a ROS map.

::

    ftnav plan MAP.map --scen MAP.map.scen [--json] [--limit N]
    ftnav plan MAP.map --start X,Y --goal X,Y        # MovingAI cells (column, row from top)
    ftnav plan MAP.yaml --start X,Y --goal X,Y       # ROS map_server map, world metres

Per query it prints the id, the computed cost, the listed optimal length (``-`` if none), the
search time (ms) and the nodes expanded; ``--json`` prints one JSON object per line with the
keys ``id``, ``cost``, ``optimal``, ``time_ms``, ``expanded``. A query that has no path
reports ``cost`` null and ``error`` ``no_path``. Input errors print one line on stderr and
return exit status 2.

This module is command-line glue, so it prints; the planning functions it calls do not.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ftnav.cli_format import DefaultsHelpFormatter
from ftnav.errors import FtnavError, InputError, PlanningError

__all__ = ["add_plan_parser", "run_plan"]


def add_plan_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``plan`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "plan",
        help="run A*/JPS on a MovingAI .map (with a .scen) or a ROS map .yaml",
        description=__doc__.split("::")[0].strip() if __doc__ else None,
        formatter_class=DefaultsHelpFormatter,
    )
    p.add_argument("map", help="a MovingAI .map file or a ROS map_server .yaml")
    p.add_argument("--scen", help="MovingAI .map.scen with the queries (MovingAI maps only)")
    p.add_argument(
        "--start",
        help="X,Y: MovingAI cell for .map, world metres for .yaml (write --start=-1,2 if negative)",
    )
    p.add_argument(
        "--goal",
        help="X,Y: MovingAI cell for .map, world metres for .yaml (write --goal=-1,2 if negative)",
    )
    p.add_argument("--limit", type=int, default=None, help="run only the first N queries of --scen (default: all)")
    p.add_argument("--json", action="store_true",
                   help="one JSON object per query on stdout, the summary line on stderr (default: a table)")
    p.add_argument(
        "--method", choices=("auto", "jps", "astar"), default="auto",
        help="search kernel: auto picks JPS on uniform-cost grids (default auto)"
    )
    p.add_argument(
        "--radius-m", type=float, default=0.0, help="ROS maps: inflation radius (m), default 0"
    )
    p.add_argument(
        "--unknown",
        choices=("obstacle", "free"),
        default="obstacle",
        help="ROS maps: how unknown cells count (default obstacle, as in the thesis)",
    )
    p.set_defaults(func=run_plan)
    return p


def _pair(text: str, field: str, as_int: bool) -> tuple[float, float]:
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        vals = [int(v) if as_int else float(v) for v in parts]
    except ValueError:
        kind = "integers" if as_int else "numbers"
        raise InputError("<command line>", field, f"expected X,Y {kind}, got {text[:40]!r}") from None
    # magnitude first: math.isfinite of a 400-digit integer raises OverflowError
    if max(abs(v) for v in vals) > 1e7 or not all(math.isfinite(v) for v in vals):
        raise InputError("<command line>", field, f"must be finite and within +-1e7, got {text[:40]!r}")
    return vals[0], vals[1]


def _queries(args: argparse.Namespace) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Occupancy (H, W) bool and the queries as dicts with id, start, goal (cells), optimal."""
    path = Path(args.map)
    if path.suffix.lower() in (".yaml", ".yml"):
        return _ros_queries(args, path)
    from ftnav.world.movingai import load_map, load_scen, movingai_to_cell

    grid = load_map(path)
    H, W = grid.shape
    occ = grid.data
    queries: list[dict[str, Any]] = []
    if args.scen:
        for s in load_scen(args.scen):
            if (s.width, s.height) != (W, H):
                raise InputError(
                    args.scen, f"line {s.index + 2}", f"map size {s.width}x{s.height} != {W}x{H}"
                )
            queries.append(
                {
                    "id": s.index,
                    "start": tuple(int(v) for v in movingai_to_cell(*s.start_xy, H)),
                    "goal": tuple(int(v) for v in movingai_to_cell(*s.goal_xy, H)),
                    "optimal": s.optimal_length,
                }
            )
    elif args.start and args.goal:
        sx, sy = _pair(args.start, "--start", True)
        gx, gy = _pair(args.goal, "--goal", True)
        queries.append(
            {
                "id": 0,
                "start": tuple(int(v) for v in movingai_to_cell(sx, sy, H)),
                "goal": tuple(int(v) for v in movingai_to_cell(gx, gy, H)),
                "optimal": None,
            }
        )
    else:
        raise InputError("<command line>", "--scen", "give --scen FILE or both --start and --goal")
    return occ, queries


def _ros_queries(args: argparse.Namespace, path: Path) -> tuple[np.ndarray, list[dict[str, Any]]]:
    try:
        from ftnav.world.rosmap import load_ros_map
    except ImportError:
        raise InputError(str(path), "map", "ROS map support is not available") from None
    from ftnav.planning.costmap import binarize, inflate

    r = args.radius_m
    if not (math.isfinite(r) and 0.0 <= r <= 100.0):
        raise InputError("<command line>", "--radius-m", f"must be in [0, 100] m, got {r}")
    if args.scen:
        raise InputError("<command line>", "--scen", "scenario files apply to MovingAI maps only")
    if not (args.start and args.goal):
        raise InputError("<command line>", "--start", "a ROS map needs --start X,Y and --goal X,Y")
    grid = load_ros_map(path).grid
    if abs(grid.origin_yaw_rad) > 0:
        raise InputError(str(path), "origin", "planning needs an origin yaw of 0")
    occ = inflate(binarize(grid, args.unknown == "obstacle"), args.radius_m)
    xy = np.array([_pair(args.start, "--start", False), _pair(args.goal, "--goal", False)])
    ix, iy, ok = occ.world_to_cell(xy)
    for k, name in enumerate(("--start", "--goal")):
        if not ok[k]:
            raise InputError(
                "<command line>", name, f"{xy[k].tolist()} m is outside the map {occ.extent_m}"
            )
    q = {"id": 0, "start": (int(ix[0]), int(iy[0])), "goal": (int(ix[1]), int(iy[1]))}
    q["optimal"] = None
    return occ.data, [q]


def run_plan(args: argparse.Namespace) -> int:
    """Run the ``plan`` subcommand; returns the exit status (2 on input errors)."""
    from ftnav.planning.astar import astar

    try:
        occ, queries = _queries(args)
    except FtnavError as exc:
        print(f"ftnav: error: {exc}", file=sys.stderr)
        return 2
    if args.limit is not None:
        if args.limit < 0:
            print("ftnav: error: <command line>: --limit: must be >= 0", file=sys.stderr)
            return 2
        queries = queries[: args.limit]
    # compile (or load the cache) before timing
    astar(np.zeros((2, 2), bool), (0, 0), (1, 1), method=args.method)
    single = len(queries) == 1 and queries[0]["optimal"] is None
    header = not args.json
    times_ms: list[float] = []
    n_listed = n_optimal = n_nopath = 0
    for q in queries:
        rec: dict[str, Any] = {"id": q["id"], "cost": None, "optimal": q["optimal"]}
        t0 = time.perf_counter()
        try:
            res = astar(occ, q["start"], q["goal"], method=args.method)
            rec["time_ms"] = (time.perf_counter() - t0) * 1e3
            rec["cost"] = res.cost
            rec["expanded"] = res.expanded
        except PlanningError as exc:
            rec["time_ms"] = (time.perf_counter() - t0) * 1e3
            rec["expanded"] = None
            rec["error"] = exc.reason
            if single:
                given = f"--start {args.start} --goal {args.goal}"
                print(f"ftnav: error: {args.map}: {given}: {exc.reason}: {exc}", file=sys.stderr)
                return 2
        times_ms.append(rec["time_ms"])
        n_nopath += rec["cost"] is None
        if rec["optimal"] is not None:
            n_listed += 1
            n_optimal += rec["cost"] is not None and abs(rec["cost"] - rec["optimal"]) <= 1e-4 * max(
                1.0, rec["optimal"])
        if header:
            print(f"{'id':>6} {'cost':>12} {'optimal':>12} {'time_ms':>9} {'expanded':>9}")
            header = False
        if args.json:
            print(json.dumps(rec))
        else:
            cost = "-" if rec["cost"] is None else f"{rec['cost']:.6f}"
            opt = "-" if rec["optimal"] is None else f"{rec['optimal']:.6f}"
            exp = "-" if rec["expanded"] is None else str(rec["expanded"])
            err = f"  {rec['error']}" if "error" in rec else ""
            print(f"{rec['id']:>6} {cost:>12} {opt:>12} {rec['time_ms']:>9.3f} {exp:>9}{err}")
    if queries:
        listed = f", {n_optimal}/{n_listed} optimal (the listed length within 1e-4)" if n_listed else ""
        line = (f"{len(queries)} queries{listed}, {n_nopath} without a path, median {np.median(times_ms):.3f} ms, "
                f"total {sum(times_ms) / 1e3:.2f} s")
        print(line, file=sys.stderr if args.json else sys.stdout)
    return 0
