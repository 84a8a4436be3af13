"""Measured fault claims (issue 6 "Measured claims", issue 9 fault sweep), in the real loop.

Worlds (all QBot 2, control period 0.1 s, the scenario defaults for noise: wheel speed 0.002
m/s per period, heading 0.3 deg, encoder slip 0.2 %, 2578 ticks per turn):

- ``route``: open floor, go-to-goal through three way points with right-angle corners at
  0.4 m/s, no exteroceptive sensors: the command steps exercise the wheels' acceleration limit;
- ``room``: the thesis' room (walls, three obstacles beside the line), go-to-goal at the
  thesis' 0.03 m/s straight to (2.6, 0), no exteroceptive sensors (the planned navigator's
  path there is the same straight line; this world is ~5x cheaper to run);
- ``thesis_static`` / ``thesis_dynamic``: the built-in scenarios ``thesis_*_fault`` (planned
  navigator, depth-row mapping, A*, the dynamic obstacle), with the bias replaced as stated.

Sections:

1. false alarms in fault-free runs (seeds): route, room, thesis_static/dynamic; and the route
   with the motor model switched off (``motor: null``), to show what the acceleration limit
   does to a diagnoser that assumes instant wheels;
2. detection of every bias >= 0.05 m/s on left, right, both: delay median and max over seeds
   and onset times (from the sweep's runs);
3. estimation: settle time (5 % band of the largest bias) and final error for the thesis fault
   (0.2/0.2, symmetric and per-wheel) and unequal biases (per-wheel), thesis_static;
4. goal success with and without accommodation, thesis_static and thesis_dynamic, equal and
   unequal bias;
5. the sweep: magnitude {0, 0.05, 0.1, 0.2, 0.3} m/s x wheel {left, right, both} x onset
   {20, 40, 60} s x accommodation {off, on} in the room: false alarm rate, missed detections,
   delay, estimation error, success.

Usage: ``python benchmarks/bench_faults.py [--quick] [--workers 2]``. Writes
``benchmarks/results/faults.json`` (``faults_quick.json`` with ``--quick``) and prints markdown
tables.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

WHEELS = {"left": (1.0, 0.0), "right": (0.0, 1.0), "both": (1.0, 1.0)}
EST_MIN_S = 15.0  # runs at least this long after the onset count for the estimation error


def _world(kind: str) -> dict[str, Any]:
    """The scenario dictionary of a world (fault-free, diagnosis on, no accommodation)."""
    if kind in ("thesis_static", "thesis_dynamic"):
        from ftnav.scenario import load_scenario

        m = load_scenario(f"{kind}_fault").model.model_dump()
        m["faults"] = []
        return m
    base: dict[str, Any] = {"robot": {"preset": "qbot2"}, "sensors": {"laser": None},
                            "navigator": {"name": "goto"},
                            "diagnosis": {"enabled": True, "accommodate": False, "params": {}}}
    if kind == "route":
        base.update(name="route", start={"x_m": 0, "y_m": 0, "theta_deg": 0},
                    waypoints=[{"x_m": 2, "y_m": 0}, {"x_m": 2, "y_m": 2}, {"x_m": 0, "y_m": 2}],
                    goal={"x_m": 0, "y_m": 0.5}, v_max_mps=0.4, time_limit_s=60)
        return base
    if kind == "room":
        base.update(name="room", start={"x_m": 0, "y_m": 0, "theta_deg": 0},
                    goal={"x_m": 2.6, "y_m": 0.0}, v_max_mps=0.03, time_limit_s=300,
                    world={"bounds": [-1.5, 4.0, -2.0, 2.0], "walls_around": True, "obstacles": [
                        {"type": "rect", "center": [1.2, 1.2], "size": [0.4, 0.4]},
                        {"type": "circle", "center": [2.1, -1.2], "radius": 0.2},
                        {"type": "rect", "center": [0.4, -1.3], "size": [0.5, 0.3],
                         "yaw_deg": 15}]})
        return base
    raise ValueError(kind)


def job(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one spec ``{world, seed, bias_lr, onset_s, accommodate, mode, params}``; a record."""
    from ftnav.experiments.thesis import fault_metrics
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import scenario_from_dict
    from ftnav.sim.loop import run

    t0 = time.perf_counter()
    m = _world(spec["world"])
    bl, br = spec.get("bias_lr", (0.0, 0.0))
    if bl or br:
        m["faults"] = [{"onset_s": spec["onset_s"], "bias_left_mps": bl, "bias_right_mps": br}]
    params = dict(m["diagnosis"].get("params", {}))
    params.update(spec.get("params", {}))
    if "mode" in spec:
        params["mode"] = spec["mode"]
    m["diagnosis"] = {"enabled": True, "accommodate": bool(spec.get("accommodate", False)),
                      "params": params}
    rec = dict(spec)
    try:
        res = run(scenario_from_dict(m, f"bench:{spec['world']}"), seed=spec["seed"])
        mm = compute_metrics(res)
        fm = fault_metrics(res)
        rec.update(outcome=mm["outcome"], success=mm["success"], collided=mm["collided"],
                   time_s=mm["time_s"], goal_error_m=mm["goal_error_m"], **fm)
        if fm["theta_final"] is not None and (bl or br):
            th = fm["theta_final"]
            rec["est_error_mps"] = max(abs(th[0] - bl), abs(th[1] - br))
        rec["detected"] = fm["detection_time_s"] is not None and (
            not (bl or br) or fm["detection_time_s"] >= spec["onset_s"])
    except Exception as e:  # noqa: BLE001 - a benchmark records failures and goes on
        rec.update(outcome="exception", reason=f"{type(e).__name__}: {e}"[:200], success=False)
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def _run_all(specs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    if workers <= 1:
        return [job(s) for s in specs]
    with ProcessPoolExecutor(max_workers=workers) as ex:
        return list(ex.map(job, specs, chunksize=1))


def _stats(xs: list[float]) -> dict[str, Any]:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if not xs:
        return {"n": 0, "median": None, "max": None}
    return {"n": len(xs), "median": statistics.median(xs), "max": max(xs), "min": min(xs)}


def _rate(recs: list[dict[str, Any]], key: str) -> float | None:
    return sum(bool(r.get(key)) for r in recs) / len(recs) if recs else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer seeds and cells (about a minute)")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    q = a.quick
    fa_seeds = range(20 if q else 50)
    fa_thesis_seeds = range(2 if q else 20)
    sweep_seeds = range(1 if q else 5)
    sweep_mags = (0.0, 0.05, 0.2) if q else (0.0, 0.05, 0.1, 0.2, 0.3)
    sweep_onsets = (40.0,) if q else (20.0, 40.0, 60.0)
    est_seeds = range(1 if q else 5)
    succ_seeds = range(1 if q else 5)

    specs: list[dict[str, Any]] = []
    for s in fa_seeds:
        specs.append({"section": "false_alarms", "world": "route", "seed": s, "motor": "modelled"})
        specs.append({"section": "false_alarms", "world": "route", "seed": s, "motor": "none",
                      "params": {"motor": None}})
        specs.append({"section": "false_alarms", "world": "room", "seed": s, "motor": "modelled"})
    for s in fa_thesis_seeds:
        for w in ("thesis_static", "thesis_dynamic"):
            specs.append({"section": "false_alarms", "world": w, "seed": s, "motor": "modelled"})
    for mag in sweep_mags:
        for wheel, (fl, fr) in WHEELS.items():
            if mag == 0.0 and wheel != "both":
                continue
            for onset in sweep_onsets:
                for acc in (False, True):
                    for s in sweep_seeds:
                        specs.append({"section": "sweep", "world": "room", "seed": 100 + s,
                                      "bias_mps": mag, "wheel": wheel if mag else "none",
                                      "bias_lr": (mag * fl, mag * fr), "onset_s": onset,
                                      "accommodate": acc, "mode": "per_wheel"})
    est_cases = [((0.2, 0.2), "symmetric"), ((0.2, 0.2), "per_wheel"), ((0.0, 0.2), "per_wheel"),
                 ((0.1, 0.0), "per_wheel"), ((0.05, 0.15), "per_wheel")]
    for bias, mode in (est_cases[:3] if q else est_cases):
        for s in est_seeds:
            specs.append({"section": "estimation", "world": "thesis_static", "seed": 200 + s,
                          "bias_lr": bias, "onset_s": 60.0, "accommodate": True, "mode": mode})
    for w in ("thesis_static",) if q else ("thesis_static", "thesis_dynamic"):
        for bias in ((0.2, 0.2), (0.0, 0.2)):
            for acc in (False, True):
                for s in succ_seeds:
                    specs.append({"section": "success", "world": w, "seed": 300 + s,
                                  "bias_lr": bias, "onset_s": 60.0, "accommodate": acc,
                                  "mode": "per_wheel"})
    # expensive worlds first, so the pool's tail is short
    order = {"thesis_dynamic": 0, "thesis_static": 1, "room": 2, "route": 3}
    specs.sort(key=lambda s: order[s["world"]])
    t0 = time.perf_counter()
    recs = _run_all(specs, a.workers)
    wall = time.perf_counter() - t0
    exc = [r for r in recs if r.get("outcome") == "exception"]

    out: dict[str, Any] = {"quick": q, "workers": a.workers, "wall_s": wall, "n_runs": len(recs),
                           "n_exceptions": len(exc), "machine": machine_info()}
    # 1. false alarms
    fa_rows = []
    fa_out = []
    by: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in recs:
        if r["section"] == "false_alarms":
            by.setdefault((r["world"], r["motor"]), []).append(r)
    for (w, motor), rs in sorted(by.items()):
        runs_fa = sum(1 for r in rs if (r.get("false_alarms") or 0) > 0)
        episodes = sum(r.get("false_alarms") or 0 for r in rs)
        succ = _rate(rs, "success")
        fa_rows.append([w, motor, len(rs), runs_fa, episodes, succ])
        fa_out.append({"world": w, "motor_model": motor, "runs": len(rs), "runs_with_false_alarm":
                       runs_fa, "false_alarm_episodes": episodes, "success_rate": succ})
    out["false_alarms"] = fa_out
    # 5. sweep, and 2. detection from it
    sw = [r for r in recs if r["section"] == "sweep"]
    cells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in sw:
        cells.setdefault((r["bias_mps"], r["wheel"], r["onset_s"], r["accommodate"]), []).append(r)
    sweep_rows, sweep_out = [], []
    for key in sorted(cells, key=lambda k: (k[0], k[1], k[2], k[3])):
        rs = cells[key]
        mag, wheel, onset, acc = key
        fa = sum(1 for r in rs if (r.get("false_alarms") or 0) > 0) / len(rs)
        missed = (sum(1 for r in rs if not r.get("detected")) / len(rs)) if mag else None
        delay = _stats([r.get("detection_delay_s") for r in rs]) if mag else None
        err = _stats([r.get("est_error_mps") for r in rs]) if mag else None
        # the estimate needs ~10 s: its error is only meaningful in runs that went on long enough
        long_ = [r for r in rs if r.get("time_s", 0.0) - onset >= EST_MIN_S]
        err_long = _stats([r.get("est_error_mps") for r in long_]) if mag else None
        sweep_out.append({"bias_mps": mag, "wheel": wheel, "onset_s": onset, "accommodate": acc,
                          "runs": len(rs), "false_alarm_rate": fa, "missed_rate": missed,
                          "delay_s": delay, "est_error_mps": err,
                          "est_error_runs_15s_mps": err_long,
                          "success_rate": _rate(rs, "success"),
                          "collision_rate": _rate(rs, "collided"),
                          "outcomes": sorted({r.get("outcome", "") for r in rs})})
        sweep_rows.append([mag, wheel, onset, "on" if acc else "off", len(rs), fa, missed,
                           delay["median"] if delay else None, delay["max"] if delay else None,
                           err["max"] if err else None,
                           f"{err_long['max']:.4f} ({err_long['n']})" if err_long and err_long["n"]
                           else "-", _rate(rs, "success"), _rate(rs, "collided")])
    out["sweep"] = sweep_out
    # the sweep summarised over onsets: success without / with accommodation per bias and wheel
    summ_rows, summ_out = [], []
    for mag in sweep_mags:
        for wheel in (("none",) if mag == 0 else tuple(WHEELS)):
            rs = [r for r in sw if r["bias_mps"] == mag and r["wheel"] == wheel]
            off = [r for r in rs if not r["accommodate"]]
            on = [r for r in rs if r["accommodate"]]
            fa = sum(1 for r in rs if (r.get("false_alarms") or 0) > 0)
            missed = sum(1 for r in rs if not r.get("detected")) if mag else None
            d = _stats([r.get("detection_delay_s") for r in rs])
            summ_out.append({"bias_mps": mag, "wheel": wheel, "runs": len(rs),
                             "runs_with_false_alarm": fa, "missed": missed, "delay_s": d,
                             "success_without_acc": _rate(off, "success"),
                             "success_with_acc": _rate(on, "success"),
                             "collision_without_acc": _rate(off, "collided"),
                             "collision_with_acc": _rate(on, "collided")})
            summ_rows.append([mag, wheel, len(rs), fa, missed, d["median"], d["max"],
                              _rate(off, "success"), _rate(off, "collided"), _rate(on, "success"),
                              _rate(on, "collided")])
    out["sweep_summary"] = summ_out
    det_rows, det_out = [], []
    for mag in [m for m in sweep_mags if m > 0]:
        for wheel in WHEELS:
            rs = [r for r in sw if r["bias_mps"] == mag and r["wheel"] == wheel]
            d = _stats([r.get("detection_delay_s") for r in rs])
            missed = sum(1 for r in rs if not r.get("detected"))
            det_out.append({"bias_mps": mag, "wheel": wheel, "runs": len(rs), "missed": missed,
                            "delay_s": d})
            det_rows.append([mag, wheel, len(rs), missed, d["median"], d["max"]])
    out["detection"] = det_out
    # 3. estimation
    est_rows, est_out = [], []
    ecells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in recs:
        if r["section"] == "estimation":
            ecells.setdefault((tuple(r["bias_lr"]), r["mode"]), []).append(r)
    for (bias, mode), rs in ecells.items():
        st_ = _stats([r.get("settle_time_s") for r in rs])
        er = _stats([r.get("est_error_mps") for r in rs])
        not_settled = sum(1 for r in rs if r.get("settle_time_s") is None)
        est_out.append({"bias_lr": list(bias), "mode": mode, "runs": len(rs), "settle_s": st_,
                        "not_settled": not_settled, "final_error_mps": er,
                        "success_rate": _rate(rs, "success")})
        est_rows.append([f"{bias[0]:g}/{bias[1]:g}", mode, len(rs), st_["median"], st_["max"],
                         not_settled, er["max"], _rate(rs, "success")])
    out["estimation"] = est_out
    # 4. success
    succ_rows, succ_out = [], []
    scells: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in recs:
        if r["section"] == "success":
            scells.setdefault((r["world"], tuple(r["bias_lr"]), r["accommodate"]), []).append(r)
    for (w, bias, acc), rs in scells.items():
        outcomes = sorted(r.get("outcome", "") for r in rs)
        succ_out.append({"world": w, "bias_lr": list(bias), "accommodate": acc, "runs": len(rs),
                         "success_rate": _rate(rs, "success"),
                         "collision_rate": _rate(rs, "collided"), "outcomes": outcomes,
                         "time_s": _stats([r.get("time_s") for r in rs])})
        succ_rows.append([w, f"{bias[0]:g}/{bias[1]:g}", "on" if acc else "off", len(rs),
                          _rate(rs, "success"), _rate(rs, "collided"), ",".join(outcomes)])
    out["success"] = succ_out
    out["exceptions"] = [{k: r.get(k) for k in ("world", "seed", "bias_lr", "reason")} for r in exc]

    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        print(f"## Fault benchmark ({'quick' if q else 'full'}): {len(recs)} runs, {wall:.0f} s wall, "
              f"{a.workers} workers, {len(exc)} exceptions\n")
        print("### 1. False alarms in fault-free runs\n")
        print(markdown_table(fa_rows, ["world", "motor model", "runs", "runs with alarm",
                                       "alarm episodes", "success"]))
        print("\n### 2. Detection (room sweep, all onsets and accommodation settings)\n")
        print(markdown_table(det_rows, ["bias m/s", "wheel", "runs", "missed", "delay median s",
                                        "delay max s"]))
        print("\n### 3. Estimation, thesis_static, fault at 60 s, accommodated\n")
        print(markdown_table(est_rows, ["bias L/R", "mode", "runs", "settle median s", "settle max s",
                                        "not settled", "final error max m/s", "success"]))
        print("\n### 4. Goal success with and without accommodation (fault at 60 s)\n")
        print(markdown_table(succ_rows, ["world", "bias L/R", "accommodation", "runs", "success",
                                         "collision", "outcomes"]))
        print("\n### 5. Sweep summary (room, go-to-goal at 0.03 m/s; all onsets and seeds)\n")
        print(markdown_table(summ_rows, ["bias m/s", "wheel", "runs", "runs with false alarm",
                                         "missed", "delay med s", "delay max s", "success no acc",
                                         "collision no acc", "success acc", "collision acc"]))
        print("\n### 5. Sweep cells (room, go-to-goal at 0.03 m/s)\n")
        print(markdown_table(sweep_rows, ["bias", "wheel", "onset s", "acc", "runs", "false alarm",
                                          "missed", "delay med", "delay max", "est err max (end)",
                                          f"est err max, runs >= {EST_MIN_S:g} s after onset (n)",
                                          "success", "collision"]))
    out["table"] = buf.getvalue()
    out["benchmark"] = "actuator-fault detection, estimation and accommodation (thesis ch. 3, 4.7)"
    path = write_result("faults_quick" if q else "faults", out)
    print(buf.getvalue())
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
