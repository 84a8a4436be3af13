"""The ``mppi`` navigator on BARN public test worlds (information, not a benchmark of record).

    FTNAV_BARN_DIR=/path/to/barn python benchmarks/barn_mppi.py [--worlds 0,6,...,54]

Runs each world's scenario (``load_scenario("barn:N")``) with ``navigator: mppi`` at its default
parameters, seed 0, and writes benchmarks/results/mppi_barn.json (outcome, success, collision,
time and BARN score per world).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import write_result  # noqa: E402

from ftnav.experiments.barn_suite import barn_record_score  # noqa: E402
from ftnav.metrics import compute_metrics  # noqa: E402
from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--worlds", default=",".join(str(n) for n in range(0, 60, 6)))
    a = ap.parse_args()
    rows = []
    for n in (int(w) for w in a.worlds.split(",")):
        sc = load_scenario(f"barn:{n}").with_navigator("mppi")
        t0 = time.time()
        res = run(sc, seed=0, record_telemetry=False)
        m = compute_metrics(res)
        row = {"world": n, "outcome": res.outcome, "success": bool(m["success"]), "collided": bool(m["collided"]),
               "time_s": float(m["time_s"]), "barn_score": barn_record_score(n, m)["barn_score"],
               "wall_s": round(time.time() - t0, 1)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    summary = {"runs": len(rows), "success": sum(r["success"] for r in rows),
               "collided": sum(r["collided"] for r in rows)}
    print(summary)
    write_result("mppi_barn", {"benchmark": "mppi_barn", "rows": rows, "summary": summary})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
