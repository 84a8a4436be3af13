"""DWA on the scale check's random worlds with a moving obstacle ("random dyn": 40 worlds).

The worlds are exactly those of ``bench_scale.py`` (``random_specs(80)``, the half with
``dyn1``: seeds 5000 + i, densities 0.05-0.20, one crossing obstacle each), run with ``dwa``
on noise seed 0. ``--params JSON`` passes navigator parameters, e.g.
``--params '{"predict_obstacles": false}'`` for DWA without the laser tracker's prediction.
``--quick`` runs the first 6 worlds. Prints success / collision / timeout rates and writes
``benchmarks/results/dwa_dynamic[_quick][_LABEL].json`` with every run's outcome.

Run from the repository root::

    PYTHONPATH=$PWD/src python benchmarks/bench_dwa_dynamic.py --label after
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, write_result  # noqa: E402
from bench_scale import random_specs  # noqa: E402

from ftnav.metrics import compute_metrics  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


def dynamic_specs() -> list:
    """The 40 ``random dyn`` worlds of the scale check, in its order."""
    return [w for w in random_specs(80) if "dyn1" in w.world_id]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="first 6 worlds only (default: all 40)")
    ap.add_argument("--navigator", default="dwa", help="navigator name (default: dwa)")
    ap.add_argument("--params", default="{}", help="navigator params as JSON (default: {})")
    ap.add_argument("--label", default="", help="suffix of the result file (default: none)")
    args = ap.parse_args()
    params = json.loads(args.params)
    specs = dynamic_specs()[: 6 if args.quick else None]
    runs = []
    t0 = time.perf_counter()
    for i, spec in enumerate(specs):
        sc = spec.build().with_navigator(args.navigator, params)
        res = run(sc, seed=0, record_telemetry=False)
        m = compute_metrics(res)
        runs.append({"world": spec.world_id, "outcome": res.outcome, "reason": res.reason,
                     "path_length_m": float(m["path_length_m"]), "time_s": float(m["time_s"])})
        print(f"[{i + 1}/{len(specs)}] {spec.world_id}: {res.outcome} "
              f"({m['path_length_m']:.2f} m) {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    n = len(runs)
    counts = Counter(r["outcome"] for r in runs)
    summary = {"runs": n, "success": counts["goal_reached"] / n, "collision": counts["collision"] / n,
               "timeout": counts["timeout"] / n, "outcomes": dict(sorted(counts.items()))}
    name = "dwa_dynamic" + ("_quick" if args.quick else "") + (f"_{args.label}" if args.label else "")
    write_result(name, {"benchmark": "dwa on the random dyn worlds of the scale check",
                        "navigator": args.navigator, "params": params, "machine": machine_info(),
                        "wall_s": wall, "summary": summary, "runs": runs})
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
