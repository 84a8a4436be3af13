"""MPPI and planned + MPPI on the scale check's random worlds, with every failure classified.

The worlds are those of ``bench_scale.py`` (``random_specs(80)``: seeds ``5000 + i``, densities
0.05-0.20, the ``dyn1`` half with one crossing obstacle), run on noise seed 0 with the
navigators ``mppi`` and ``planned`` with ``follower: mppi``. ``--seed-base 6000`` builds the same
kinds of worlds from other seeds (``6000 + i``): the tuning set, kept apart from the evaluation.

Each run is classified (from the ground truth, *after* the run; no navigator reads it):

* a collision is ``dynamic`` when the true footprint is clear of every static obstacle at the
  end (so it hit the moving one), else ``static``; a dynamic collision is ``predicted`` when
  the navigator's laser tracker predicted at least one moving obstacle on that step; the
  robot's own motion then is recorded too: ``robot_motion`` is ``stationary`` when its last
  command before the collision had ``|v| < 0.02 m/s``, ``backing`` when ``v <= -0.02 m/s``,
  else ``forward`` (the collision is counted either way: an obstacle that hits a stopped robot
  is a collision like any other);
* ``false_track_steps``: in the static worlds, control steps on which the tracker predicted a
  moving obstacle (there is none): every one is a false track;
* the rest as the run ends (``timeout``, ``stuck``, ``unreachable``, ...).

MPPI runs with ``--batch-size`` samples (default 2000, the navigators' own default and Nav2's;
sessions 6-8 evaluated at 1000 to halve the CPU, and the session-8 scale check showed that this
changes the moving-obstacle outcomes on the same worlds: mppi 1 -> 3 collisions in 40,
planned + mppi 5 -> 9, README) and numba on one thread per process (``NUMBA_NUM_THREADS=1``: on a loaded
2-core machine the kernels' thread pool made a call ~25 ms of wall time whatever the batch).
``--quick``: 4 worlds (2 static, 2 dynamic), ``mppi`` only, batch 300, under a minute on an
idle core. ``--thesis``: planned + mppi in ``thesis_static_nofault`` instead.
Writes ``benchmarks/results/mppi_scale[_quick|_LABEL].json``.

Run from the repository root::

    PYTHONPATH=$PWD/src python benchmarks/bench_mppi_scale.py --workers 2
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # before numba is imported (module docstring)

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, write_result  # noqa: E402

NAVIGATORS = ("mppi", "planned+mppi")


def world_specs(n: int, seed_base: int = 5000) -> list[Any]:
    """The scale check's ``random_specs(n)`` with seeds ``seed_base + i`` (5000: the suite's)."""
    from ftnav.experiments.suites import WorldSpec

    dens = (0.05, 0.1, 0.15, 0.2)
    out = []
    for i in range(n):
        d = dens[i % len(dens)]
        dyn = (i // len(dens)) % 2
        out.append(WorldSpec("random", f"rand-d{d:.2f}-dyn{dyn}-{i:03d}", "random", (seed_base + i, d, dyn)))
    return out


def _tracker(nav: Any) -> Any:
    t = getattr(nav, "tracker_", None)
    if t is None:
        t = getattr(getattr(nav, "follower_", None), "tracker_", None)
    return t


def scenario_for(spec: Any, navigator: str, batch_size: int, params: dict[str, Any]) -> Any:
    """The world's scenario with ``navigator`` (``mppi`` or ``planned+mppi``)."""
    from ftnav.experiments.batch import variant_navigator

    sc = spec.build()
    mp = {"batch_size": batch_size, **params.get("mppi", {})}
    if navigator == "planned+mppi":  # the scale check's variant (ftnav.experiments.batch)
        var = variant_navigator("planned+mppi")[1]  # its own follower_params under the bench's
        pp = {**var, "follower_params": {**var.get("follower_params", {}), **mp}, **params.get("planned", {})}
        return sc.with_navigator("planned", pp)
    return sc.with_navigator("mppi", mp)


def run_one(args: tuple[Any, str, int, dict[str, Any]]) -> dict[str, Any]:
    """Run and classify one world (see the module docstring)."""
    import numpy as np

    from ftnav.metrics import compute_metrics
    from ftnav.sim.loop import run
    from ftnav.world.shapes import point_distance_kernel

    spec, navigator, batch_size, params = args
    sc = scenario_for(spec, navigator, batch_size, params)
    state: dict[str, Any] = {"false": 0, "pred_last": 0, "steps": 0, "max_pred": 0}
    dynamic_world = spec.arg[2] > 0

    def on_step(st: Any) -> bool:
        tr = _tracker(st.navigator)
        n = len(tr.moving_tracks()) if tr is not None else 0
        state["steps"] += 1
        state["pred_last"] = n
        state["max_pred"] = max(state["max_pred"], n)
        if not dynamic_world and n > 0:
            state["false"] += 1
        state["pose"] = np.asarray(st.pose_true, dtype=float).copy()
        if not st.final:
            state["v_cmd"] = float(st.cmd.v_mps)
        return False

    t0 = time.perf_counter()
    res = run(sc, seed=0, record_telemetry=False, on_step=on_step)
    wall = time.perf_counter() - t0
    m = compute_metrics(res)
    rec: dict[str, Any] = {
        "world": spec.world_id, "seed": int(spec.arg[0]), "density": float(spec.arg[1]),
        "dynamic": dynamic_world, "navigator": navigator, "outcome": res.outcome, "reason": res.reason,
        "time_s": float(m["time_s"]), "path_length_m": float(m["path_length_m"]), "wall_s": wall,
        "steps": state["steps"], "false_track_steps": state["false"] if not dynamic_world else None,
        "max_predicted": state["max_pred"],
    }
    if res.outcome == "collision" and "pose" in state:
        pose = state["pose"]
        fp = sc.robot.footprint
        if fp is not None and not fp.is_circle:
            static_clear = sc.world.footprint_clearance(fp.points_m, pose, -1e9)  # before any appears
        else:
            prim = sc.world.static_primitives
            d = point_distance_kernel(float(pose[0]), float(pose[1]), prim.circles, prim.segments,
                                      prim.poly_ranges)[0]
            static_clear = float(d) - sc.robot.radius_m
        kind = "dynamic" if static_clear > 1e-3 else "static"
        rec["collision_kind"] = kind
        rec["static_clearance_m"] = float(static_clear)
        if kind == "dynamic":
            rec["predicted"] = state["pred_last"] > 0
        v = float(state.get("v_cmd", 0.0))
        rec["robot_v_mps"] = v
        rec["robot_motion"] = "stationary" if abs(v) < 0.02 else ("backing" if v < 0 else "forward")
    return rec


def summarize(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rates per navigator and world kind (static / dynamic)."""
    out = []
    for nav in sorted({r["navigator"] for r in runs}):
        for kind in ("static", "dynamic"):
            rs = [r for r in runs if r["navigator"] == nav and r["dynamic"] == (kind == "dynamic")]
            if not rs:
                continue
            n = len(rs)
            c = Counter(r["outcome"] for r in rs)
            coll = [r for r in rs if r["outcome"] == "collision"]
            row = {"navigator": nav, "worlds": kind, "runs": n, "success": c["goal_reached"] / n,
                   "collision": c["collision"] / n,
                   "collision_dynamic": sum(r.get("collision_kind") == "dynamic" for r in coll) / n,
                   "collision_static": sum(r.get("collision_kind") == "static" for r in coll) / n,
                   "dynamic_collisions_predicted": sum(bool(r.get("predicted")) for r in coll),
                   "collisions_robot_stationary": sum(r.get("robot_motion") == "stationary" for r in coll),
                   "collisions_robot_backing": sum(r.get("robot_motion") == "backing" for r in coll),
                   "outcomes": dict(sorted(c.items())),
                   "mean_time_s_successes": (sum(r["time_s"] for r in rs if r["outcome"] == "goal_reached")
                                             / max(c["goal_reached"], 1)),
                   "wall_s": sum(r["wall_s"] for r in rs)}
            if kind == "static":
                row["runs_with_false_tracks"] = sum((r["false_track_steps"] or 0) > 0 for r in rs)
                row["false_track_steps"] = sum(r["false_track_steps"] or 0 for r in rs)
                row["steps"] = sum(r["steps"] for r in rs)
            out.append(row)
    return out


def thesis_run() -> int:
    """planned + mppi with the follower's defaults in thesis_static_nofault (0.03 m/s, 400 s);
    writes ``benchmarks/results/mppi_scale_thesis.json``."""
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    sc = load_scenario("thesis_static_nofault")
    p = dict(sc.model.navigator.params)
    p.update({"follower": "mppi"})
    t0 = time.perf_counter()
    res = run(sc.with_navigator("planned", p), seed=0, record_telemetry=False)
    m = compute_metrics(res)
    rec = {"scenario": "thesis_static_nofault", "navigator": "planned", "params": p, "outcome": res.outcome,
           "reason": res.reason, "time_s": float(m["time_s"]), "path_length_m": float(m["path_length_m"]),
           "wall_s": time.perf_counter() - t0, "machine": machine_info()}
    write_result("mppi_scale_thesis", rec)
    print(json.dumps({k: v for k, v in rec.items() if k != "machine"}))
    return 0


def merge_results(paths: list[Path], label: str) -> int:
    """The union of the runs of several result files (module docstring, ``--merge``)."""
    runs: list[dict[str, Any]] = []
    seen: set[tuple[str, str]] = set()
    parts = []
    for p in paths:
        d = json.loads(p.read_text())
        parts.append({"file": p.name, "command": d.get("command"), "build": d.get("build"),
                      "complete": d.get("complete"), "runs": len(d["runs"]), "wall_s": d.get("wall_s")})
        for r in d["runs"]:
            k = (r["world"], r["navigator"])
            if k not in seen:
                seen.add(k)
                runs.append(r)
    runs.sort(key=lambda r: (r["seed"], r["navigator"]))
    summary = summarize(runs)
    from _common import machine_info as _mi

    write_result(f"mppi_scale_{label}", {
        "benchmark": "mppi and planned + mppi on the scale check's random worlds, failures classified (merged)",
        "merged_from": parts, "machine": _mi(), "summary": summary, "runs": runs})
    for row in summary:
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) and math.isfinite(v) else v)
                          for k, v in row.items()}))
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="4 worlds, mppi only, batch 300")
    ap.add_argument("--n", type=int, default=80, help="worlds of random_specs (default 80: the suite's)")
    ap.add_argument("--only", default="", help="comma-separated world indices (default: all n)")
    ap.add_argument("--seed-base", type=int, default=5000, help="5000: the suite's seeds; 6000: tuning")
    ap.add_argument("--navigators", default=",".join(NAVIGATORS))
    ap.add_argument("--batch-size", type=int, default=2000)
    ap.add_argument("--params", default="{}", help='JSON {"mppi": {...}, "planned": {...}}')
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--label", default="")
    ap.add_argument("--merge", default="",
                    help="instead: comma-separated result JSONs of runs over parts of the worlds (e.g. two "
                         "processes over disjoint --only lists); writes their union (one record per world and "
                         "navigator, the first file's first) as mppi_scale_LABEL.json")
    ap.add_argument("--thesis", action="store_true",
                    help="instead: planned + mppi (the follower's defaults) in thesis_static_nofault")
    args = ap.parse_args()
    if args.thesis:
        return thesis_run()
    if args.merge:
        return merge_results([Path(p) for p in args.merge.split(",") if p], args.label or "merged")
    from ftnav.experiments.batch import build_id

    params = json.loads(args.params)
    navs = [n for n in args.navigators.split(",") if n]
    specs = world_specs(args.n, args.seed_base)
    batch = args.batch_size
    if args.quick:
        specs = [specs[i] for i in (0, 1, 4, 5)]
        navs, batch = ["mppi"], 300
    elif args.only:
        specs = [specs[int(i)] for i in args.only.split(",")]
    jobs = [(s, nav, batch, params) for s in specs for nav in navs]
    t0 = time.perf_counter()
    runs = []
    name = "mppi_scale" + ("_quick" if args.quick else "") + (f"_{args.label}" if args.label else "")

    def save(complete: bool) -> list[dict[str, Any]]:
        summary = summarize(runs)
        write_result(name, {
            "benchmark": "mppi and planned + mppi on the scale check's random worlds, failures classified",
            "complete": complete, "jobs": len(jobs), "command": " ".join(sys.argv), "build": build_id(),
            "seed_base": args.seed_base, "navigators": navs, "batch_size": batch, "params": params,
            "numba_threads": os.environ.get("NUMBA_NUM_THREADS"), "machine": machine_info(),
            "wall_s": time.perf_counter() - t0, "summary": summary, "runs": runs})
        return summary

    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as ex:
        for i, rec in enumerate(ex.map(run_one, jobs)):
            runs.append(rec)
            save(False)  # a partial result survives an interrupted run
            extra = (f" {rec.get('collision_kind', '')}" + (" predicted" if rec.get("predicted") else "")
                     + (f" robot {rec['robot_motion']}" if "robot_motion" in rec else ""))
            print(f"[{i + 1}/{len(jobs)}] {rec['world']} s{rec['seed']} {rec['navigator']}: {rec['outcome']}{extra}"
                  f" t={rec['time_s']:.0f}s ft={rec['false_track_steps']} wall={rec['wall_s']:.0f}s",
                  file=sys.stderr, flush=True)
    summary = save(True)
    for row in summary:
        print(json.dumps({k: (round(v, 3) if isinstance(v, float) and math.isfinite(v) else v)
                          for k, v in row.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
