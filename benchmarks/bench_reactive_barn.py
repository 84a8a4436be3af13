"""The paper's reactive navigators (gap, neural) on BARN with the footprint shield, and the
random worlds of the scale suite with and without it.

* BARN: ``ftnav suite barn``'s runs for ``gap`` and ``neural`` (the default configuration: the
  footprint braking shield on, :mod:`ftnav.control.shield`) over all 300 worlds, or 6 with
  ``--quick``; ``--from DIR`` summarises an existing ``ftnav suite barn --out DIR`` folder instead
  of running (the numbers in ``results/reactive_barn300.json`` come from
  ``ftnav suite barn --data DATA --navigators gap,neural --out /tmp/reactive-barn300``).
* Random worlds (``--random N``, default 0): the scale suite's first ``N`` seeded random worlds
  (``bench_scale.random_specs``), each navigator with the shield (``brake_mode="shield"``) and
  with the earlier straight-ahead braking cap (``brake_mode="straight"``), same worlds and seeds.

Collisions are classified by where the footprint touched: ``front`` / ``rear`` / ``side``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.experiments.barn_suite import barn_summary  # noqa: E402
from ftnav.experiments.batch import FaultSpec, Job, load_records, run_batch, summarize  # noqa: E402
from ftnav.experiments.suites import suite_worlds  # noqa: E402

NAVS = ("gap", "neural")


def _barn_rows(recs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = barn_summary(recs, summarize(recs))
    keep = ("navigator", "runs", "success", "collision", "timeout", "other", "barn_score", "barn_score_2022",
            "outcomes")
    return [{k: r.get(k) for k in keep} for r in rows]


def _random_compare(n: int) -> dict[str, Any]:
    from bench_scale import random_specs

    from ftnav.control.gap import GapConfig, GapNavigator
    from ftnav.control.neural import NeuralConfig, NeuralNavigator
    from ftnav.experiments.suites import gap_params
    from ftnav.sim.loop import run

    rows = []
    for mode in ("straight", "shield"):
        for nav_name in NAVS:
            outs: dict[str, int] = {}
            for spec in random_specs(n):
                sc = spec.build(None)
                gp = dict(gap_params(sc), brake_mode=mode)
                nav = (GapNavigator(GapConfig(**gp)) if nav_name == "gap"
                       else NeuralNavigator(NeuralConfig(gap=GapConfig(**gp))))
                res = run(sc, nav, seed=0, record_telemetry=False)
                outs[res.outcome] = outs.get(res.outcome, 0) + 1
            k = sum(outs.values())
            rows.append({"brake_mode": mode, "navigator": nav_name, "runs": k,
                         "success": outs.get("goal_reached", 0) / k, "collision": outs.get("collision", 0) / k,
                         "outcomes": dict(sorted(outs.items()))})
    return {"worlds": n, "rows": rows}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="6 BARN worlds (0, 50, ..., 250)")
    ap.add_argument("--barn", default=os.environ.get("FTNAV_BARN_DIR", "/work/shared/data/barn"))
    ap.add_argument("--from", dest="from_dir", default=None, help="summarise this `ftnav suite barn --out` folder")
    ap.add_argument("--out", default="/tmp/reactive-bench-barn", help="run folder (resumable)")
    ap.add_argument("--random", type=int, default=None, help="random worlds to compare (default 0)")
    ap.add_argument("--random-json", default=None,
                    help="embed an earlier random-world comparison (the JSON of _random_compare) instead of running it")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.from_dir:
        recs = [r for r in load_records(args.from_dir) if r["navigator"] in NAVS]
        both = set.intersection(*({r["world"] for r in recs if r["navigator"] == n} for n in NAVS))
        recs = [r for r in recs if r["world"] in both]  # a run still in progress: the worlds both finished
        source = f"ftnav suite barn --out {args.from_dir}"
    else:
        worlds = suite_worlds("barn", None, args.barn)
        if args.quick:
            worlds = [w for w in worlds if w.arg % 50 == 0]
        jobs = [Job(w, nav, 0, FaultSpec(), args.barn) for w in worlds for nav in NAVS]
        recs = run_batch(jobs, args.out, workers=args.workers, progress=False)
        source = f"bench_reactive_barn.py{' --quick' if args.quick else ''}"
    worlds_n = len({r["world"] for r in recs})
    rows = _barn_rows(recs)
    coll = sorted((r["world"], r["navigator"], round(float(r["time_s"]), 2))
                  for r in recs if r["outcome"] == "collision")
    n_random = args.random or 0
    rnd = _random_compare(n_random) if n_random > 0 else None
    if args.random_json:
        import json

        rnd = json.loads(Path(args.random_json).read_text())
    table = markdown_table([[r["navigator"], r["runs"], r["success"], r["collision"], r["timeout"], r["other"],
                             r["barn_score"], r["barn_score_2022"]] for r in rows],
                           ["navigator", "runs", "success", "collision", "timeout", "other", "score (2 OT)",
                            "score (4 OT)"])
    print(f"BARN, {worlds_n} worlds ({source})")
    print(table)
    if coll:
        print("collisions:", coll)
    if rnd:
        print(markdown_table([[r["brake_mode"], r["navigator"], r["runs"], r["success"], r["collision"]]
                              for r in rnd["rows"]], ["brake_mode", "navigator", "runs", "success", "collision"]))
    payload = {
        "benchmark": "gap and neural navigators on BARN with the footprint shield (issue #16 item 6)",
        "source": source,
        "machine": machine_info(),
        "barn_worlds": worlds_n,
        "barn_complete": worlds_n == 300 or bool(args.quick),
        "barn_world_ids": sorted({r["world"] for r in recs}),
        "barn": rows,
        "barn_collisions": coll,
        "random_worlds": rnd,
        "wall_s": time.perf_counter() - t0,
        "table": table,
    }
    if not args.quick:
        write_result("reactive_barn300", payload)  # barn_complete says whether all 300 ran
    else:
        write_result("reactive_barn_quick", payload)
    return 0 if math.isfinite(payload["wall_s"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
