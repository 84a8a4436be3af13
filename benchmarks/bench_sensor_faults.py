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
matrix case and each false-alarm run is also appended to a JSON-lines file as it finishes
(``results/sensor_faults_matrix.jsonl``, ``results/sensor_faults_runs.jsonl``), so a stopped
long run still says how many it did: ``--resume`` runs only the missing ones, ``--rerun-alarms``
reruns the false alarms with the current code, ``--summarize``
writes the summary of what is there without running anything.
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


def _read_jsonl(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--worlds", type=int, default=None, help="random worlds (default 80, quick 4)")
    ap.add_argument("--skip-matrix", action="store_true")
    ap.add_argument("--navigators", default=",".join(SWEEP_NAVIGATORS),
                    help="comma-separated navigators of the false-alarm sweep (default: %(default)s)")
    ap.add_argument("--resume", action="store_true",
                    help="keep the runs already in the JSON-lines files and run only the missing ones")
    ap.add_argument("--skip-sweep", action="store_true", help="only the fault matrix")
    ap.add_argument("--rerun-alarms", action="store_true",
                    help="rerun (with the current code) the runs of the JSON-lines file that were false alarms or "
                         "raised, replacing their records (the old record kept under 'previous'): valid after a "
                         "change that can only remove alarms, since a run is the same until the guard first fires")
    ap.add_argument("--summarize", action="store_true",
                    help="run nothing: the summary of what the JSON-lines files hold (a stopped long run)")
    args = ap.parse_args()
    from bench_scale import random_specs

    sweep_navs = tuple(n for n in args.navigators.split(",") if n)
    n_worlds = args.worlds or (4 if args.quick else 80)
    tag = "_quick" if args.quick else ""
    jsonl = RESULTS_DIR / f"sensor_faults_runs{tag}.jsonl"
    mjsonl = RESULTS_DIR / f"sensor_faults_matrix{tag}.jsonl"
    keep = args.resume or args.summarize
    if not keep:
        jsonl.unlink(missing_ok=True)
        if not args.skip_matrix:
            mjsonl.unlink(missing_ok=True)
    t0 = time.perf_counter()
    matrix = _read_jsonl(mjsonl)
    runs = _read_jsonl(jsonl)
    if not args.summarize:
        if not args.skip_matrix:
            done = {(m["navigator"], m["fault"]) for m in matrix}
            cases = [(n, f) for n in NAVIGATORS for f, _ in FAULTS if (n, f) not in done]
            with ProcessPoolExecutor(args.workers) as ex, open(mjsonl, "a") as f:
                for rec in ex.map(matrix_case, cases):
                    matrix.append(rec)
                    f.write(json.dumps(rec) + "\n")
                    f.flush()
                    print(f"{rec['navigator']:8s} {rec['fault']:20s} detected={rec['detected']} "
                          f"latency={rec['latency_s']} outcome={rec['outcome']}", flush=True)
        specs = [(s.suite, s.world_id, s.kind, s.arg) for s in random_specs(n_worlds)]
        done = {(r["world"], r["navigator"]) for r in runs}
        todo = [] if args.skip_sweep else [(s, nav) for s in specs for nav in sweep_navs if (s[1], nav) not in done]
        if args.rerun_alarms:
            by_id = {s[1]: s for s in specs}
            again = [i for i, r in enumerate(runs) if r["false_alarm"] or r["outcome"] == "exception"]
            with ProcessPoolExecutor(args.workers) as ex:
                for i, rec in zip(again, ex.map(false_alarm_case, [(by_id[runs[i]["world"]], runs[i]["navigator"])
                                                                   for i in again]), strict=True):
                    rec["previous"] = {k: v for k, v in runs[i].items() if k != "previous"}
                    runs[i] = rec
                    print(f"rerun {rec['world']} {rec['navigator']}: {rec['outcome']} "
                          f"(was {rec['previous']['outcome']})", flush=True)
            jsonl.write_text("".join(json.dumps(r) + "\n" for r in runs))
            todo = []
        with ProcessPoolExecutor(args.workers) as ex, open(jsonl, "a") as f:
            for rec in ex.map(false_alarm_case, todo):
                runs.append(rec)
                f.write(json.dumps(rec) + "\n")
                f.flush()
    planned = n_worlds * len(sweep_navs)
    runs = [r for r in runs if r["navigator"] in sweep_navs]
    det = [m for m in matrix if m["detected"]]
    lat = sorted(m["latency_s"] for m in det)
    sim_h = sum(r.get("sim_s", 0.0) for r in runs) / 3600.0
    n_fa = sum(r["false_alarm"] for r in runs)
    summary = {
        "matrix_cases": len(matrix),
        "matrix_detected": len(det),
        "matrix_latency_s_min_median_max": [lat[0], lat[len(lat) // 2], lat[-1]] if lat else None,
        "matrix_max_latency_s": lat[-1] if lat else None,
        "matrix_within_1s": sum(1 for x in lat if x <= 1.0),
        "matrix_sensor_fault_outcomes": sum(m["outcome"] == "sensor_fault" for m in matrix),
        "matrix_collisions_after_detection": sum(m["collision_after_detection"] for m in matrix),
        "false_alarm_navigators": list(sweep_navs),
        "false_alarm_worlds_planned": n_worlds,
        "false_alarm_runs_planned": planned,
        "false_alarm_runs": len(runs),
        "false_alarm_worlds_done": len({r["world"] for r in runs}),
        "false_alarms": n_fa,
        "false_alarm_rate_per_run": n_fa / len(runs) if runs else None,
        "false_alarm_sim_h": round(sim_h, 3),
        "false_alarm_exceptions": sum(r["outcome"] == "exception" for r in runs),
        "false_alarm_outcomes": {o: sum(r["outcome"] == o for r in runs) for o in sorted({r["outcome"] for r in runs})},
    }
    if len(runs) < planned:
        summary["note"] = (f"partial: {len(runs)} of the {planned} planned fault-free runs are in {jsonl.name} "
                           "(the long run was stopped); counts are of the runs done")
    print(json.dumps(summary, indent=1))
    write_result(f"sensor_faults{tag}",
                 {"benchmark": "sensor-fault detection: fault matrix and false alarms on random worlds",
                  "command": "python benchmarks/bench_sensor_faults.py " + " ".join(sys.argv[1:]),
                  "machine": machine_info(), "wall_s": time.perf_counter() - t0, "summary": summary,
                  "matrix": matrix, "false_alarm_runs": [r for r in runs if r["false_alarm"] or
                                                         r["outcome"] == "exception" or "previous" in r]})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
