"""The planned navigator on BARN public test worlds: defaults vs Nav2-style planner + MPPI.

Information only (issue 16, item 4): success / collision / unreachable / timeout per config.

    FTNAV_BARN_DIR=/work/shared/data/barn PYTHONPATH=src python benchmarks/bench_planned_barn.py \
        [--quick] [--worlds 0,6,...] [--out benchmarks/results/planned_barn.json]

``--quick``: worlds 0 and 6 with a small MPPI batch (under a minute on an idle core).
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

from ftnav.scenario import load_scenario
from ftnav.sim.loop import run

CONFIGS = {
    "planned": {},
    "planned+costmap+mppi": {"planner": "costmap", "follower": "mppi"},
    "planned+se2+mppi": {"planner": "se2", "follower": "mppi"},
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", default=",".join(str(6 * k) for k in range(10)))
    ap.add_argument("--configs", default="planned,planned+costmap+mppi")
    ap.add_argument("--batch-size", type=int, default=2000, help="MPPI batch_size")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="")
    a = ap.parse_args()
    worlds = [0, 6] if a.quick else [int(w) for w in a.worlds.split(",")]
    batch = 200 if a.quick else a.batch_size
    rows = []
    for name in a.configs.split(","):
        params = dict(CONFIGS[name])
        if params.get("follower") == "mppi":
            params["follower_params"] = {"batch_size": batch}
        for w in worlds:
            sc = load_scenario(f"barn:{w}").with_navigator("planned", params)
            t0 = time.perf_counter()
            res = run(sc, seed=0, record_telemetry=False)
            row = {"config": name, "world": w, "outcome": res.outcome, "reason": res.reason[:160],
                   "t_end_s": float(res.log["t_s"][-1]), "wall_s": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    for name in a.configs.split(","):
        c = collections.Counter(r["outcome"] for r in rows if r["config"] == name)
        print(name, dict(c))
    if a.out:
        Path(a.out).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
