"""Sensor-fault detection (ftnav.diagnosis.sensor_faults) in the closed loop.

1. **Fault matrix**: every navigator (goto, gap, neural, dwa, mppi, planned) x every injected
   sensor fault (frozen laser, stuck left / right / both encoders, invalid depth row) on the
   default room with a depth sensor added, fault onset at 2 s: detected?, detection latency
   (first observation flagged minus onset), outcome (``sensor_fault`` = safe stop at rest),
   collisions after detection.
2. **False alarms**: the scale suite's fault-free random worlds (``bench_scale.random_specs``:
   densities 0.05-0.20, with and without a dynamic obstacle) for the scale suite's navigators;
   a run that ends as ``sensor_fault`` (or flags a fault at any row) is a false alarm.

``--quick``: 4 random worlds. Results: ``benchmarks/results/sensor_faults[_quick].json``; each
false-alarm run is also appended to a JSON-lines file as it
finishes (``results/sensor_faults_runs.jsonl``), so a stopped long run still says how many it did.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, machine_info, write_result  # noqa: E402

NAVIGATORS = ("goto", "gap", "neural", "dwa", "mppi", "planned")
FAULTS = (
    ("frozen_laser", {"kind": "frozen_laser"}),
    ("stuck_encoder_left", {"kind": "stuck_encoder", "wheel": "left"}),
    ("stuck_encoder_right", {"kind": "stuck_encoder", "wheel": "right"}),
    ("stuck_encoder_both", {"kind": "stuck_encoder", "wheel": "both"}),
    ("invalid_depth_row", {"kind": "invalid_depth_row"}),
)
ONSET_S = 2.0
# The false-alarm sweep's navigators: the scale suite's five of the 400-run plan (80 worlds x 5).
# mppi and planned+mppi joined bench_scale later and cost ~10x more per run; they are in the
# fault matrix above and can be added with --navigators.
SWEEP_NAVIGATORS = ("goto", "gap", "neural", "dwa", "planned")


def fault_scenario(fault: dict | None, navigator: str):
    from ftnav.scenario import load_scenario, scenario_from_dict

    m = load_scenario("default").model.model_dump()
    m["sensors"]["depth"] = {}
    m["time_limit_s"] = 30.0
    m["faults"] = [dict(fault, onset_s=ONSET_S)] if fault else []
    return scenario_from_dict(m, "bench_sensor_faults").with_navigator(navigator)


def first_flag_t(result) -> float | None:
    flag = result.log.arrays.get("tel/sensor/fault")
    if flag is None or not flag.astype(bool).any():
        return None
    return float(result.log["t_s"][flag.astype(bool)][0])


def matrix_case(args: tuple[str, str]) -> dict:
    from ftnav.sim.loop import run

    nav, name = args
    fault = dict(FAULTS)[name]
    r = run(fault_scenario(fault, nav), seed=0)
    t = first_flag_t(r)
    return {"navigator": nav, "fault": name, "outcome": r.outcome, "detected": t is not None,
            "latency_s": None if t is None else round(t - ONSET_S, 3),
            "collision_after_detection": t is not None and r.outcome == "collision", "reason": r.reason}


def false_alarm_case(args: tuple[tuple, str]) -> dict:
    from ftnav.experiments.suites import WorldSpec, build_scenario
    from ftnav.sim.loop import run

    spec_t, nav = args
    spec = WorldSpec(*spec_t)
    t0 = time.perf_counter()
    try:
        r = run(build_scenario(spec).with_navigator(nav), seed=0, record_telemetry=True)
    except Exception as e:  # counted and listed, never hidden
        return {"world": spec.world_id, "navigator": nav, "outcome": "exception", "reason": repr(e)[:200],
                "false_alarm": False, "wall_s": time.perf_counter() - t0}
    flagged = first_flag_t(r) is not None
    return {"world": spec.world_id, "navigator": nav, "outcome": r.outcome, "reason": r.reason[:200],
            "false_alarm": flagged or r.outcome == "sensor_fault", "sim_s": round(float(r.log["t_s"][-1]), 2),
            "wall_s": round(time.perf_counter() - t0, 2)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--worlds", type=int, default=None, help="random worlds (default 80, quick 4)")
    ap.add_argument("--skip-matrix", action="store_true")
    ap.add_argument("--navigators", default=",".join(SWEEP_NAVIGATORS),
                    help="comma-separated navigators of the false-alarm sweep (default: %(default)s)")
    args = ap.parse_args()
    from bench_scale import random_specs

    sweep_navs = tuple(n for n in args.navigators.split(",") if n)

    n_worlds = args.worlds or (4 if args.quick else 80)
    t0 = time.perf_counter()
    matrix: list[dict] = []
    if not args.skip_matrix:
        cases = [(n, f) for n in NAVIGATORS for f, _ in FAULTS]
        with ProcessPoolExecutor(args.workers) as ex:
            for rec in ex.map(matrix_case, cases):
                matrix.append(rec)
                print(f"{rec['navigator']:8s} {rec['fault']:20s} detected={rec['detected']} "
                      f"latency={rec['latency_s']} outcome={rec['outcome']}", flush=True)
    jsonl = RESULTS_DIR / ("sensor_faults_runs_quick.jsonl" if args.quick else "sensor_faults_runs.jsonl")
    jsonl.unlink(missing_ok=True)
    specs = [(s.suite, s.world_id, s.kind, s.arg) for s in random_specs(n_worlds)]
    runs: list[dict] = []
    with ProcessPoolExecutor(args.workers) as ex, open(jsonl, "a") as f:
        for rec in ex.map(false_alarm_case, [(s, nav) for s in specs for nav in sweep_navs]):
            runs.append(rec)
            f.write(json.dumps(rec) + "\n")
            f.flush()
    det = [m for m in matrix if m["detected"]]
    summary = {
        "matrix_cases": len(matrix),
        "matrix_detected": len(det),
        "matrix_max_latency_s": max((m["latency_s"] for m in det), default=None),
        "matrix_within_1s": sum(1 for m in det if m["latency_s"] <= 1.0),
        "matrix_collisions_after_detection": sum(m["collision_after_detection"] for m in matrix),
        "false_alarm_navigators": list(sweep_navs),
        "false_alarm_worlds": n_worlds,
        "false_alarm_runs": len(runs),
        "false_alarms": sum(r["false_alarm"] for r in runs),
        "false_alarm_sim_s": round(sum(r.get("sim_s", 0.0) for r in runs), 1),
        "false_alarm_exceptions": sum(r["outcome"] == "exception" for r in runs),
        "false_alarm_outcomes": {o: sum(r["outcome"] == o for r in runs) for o in sorted({r["outcome"] for r in runs})},
    }
    print(json.dumps(summary, indent=1))
    write_result("sensor_faults_quick" if args.quick else "sensor_faults",
                 {"benchmark": "sensor-fault detection: fault matrix and false alarms on random worlds",
                  "command": "python benchmarks/bench_sensor_faults.py " + " ".join(sys.argv[1:]),
                  "machine": machine_info(), "wall_s": time.perf_counter() - t0, "summary": summary,
                  "matrix": matrix, "false_alarm_runs": [r for r in runs if r["false_alarm"] or
                                                         r["outcome"] == "exception"]})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
