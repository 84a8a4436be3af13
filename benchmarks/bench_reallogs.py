"""Real robot logs through the pipeline: what issue 18's "What it must show" lists.

* tracking on the four corrected CARMEN logs (map from the log's poses, filter driven by the raw
  odometry increments): APE RMSE (evo), lost track (> 0.5 m from the reference), throughput;
* global localization from seeded uniform starts: converged when the error is < 0.2 m at the
  end of the first ``global_scans`` scans;
* SLAM without the corrected poses: APE after alignment for raw odometry, scan matching alone and
  scan matching + loop closure, plus relations errors (Kuemmerle 2009 metric) on relations
  derived from the corrected poses (scan pairs about 1 m / 10 scans apart: the published
  relations files are not in the shared data);
* throughput of every command (log duration / wall time);
* fault injection on the BreezySLAM encoder ticks (thresholds calibrated on the other run);
  ``--sections faults`` (any subset) updates only those sections of an existing results file;
* fuzzed and truncated files: every one gives a one-line LogFormatError;
* Orebro (no odometry in 219 of its 236 steps): can the matcher's objective find its steps at
  all? Each step without odometry is matched in the wide window against a submap built from the
  *corrected* poses of the 40 scans before it, from the corrected previous pose (no SLAM error
  can enter): the step is wrong when the found pose is > 0.3 m / 0.05 rad from the corrected
  one, and unobservable when the corrected pose scores below the found one (the matcher's
  objective itself prefers the wrong pose). Twice: with the plain likelihood to 15 m
  (``orebro_observability``, round 3) and as the SLAM now matches such steps, with the laser's
  whole range and the free-space term (``orebro_observability_free_space``).

Every SLAM run also scores its loop closures against the corrected poses (an accepted closure
is wrong when its relative pose is > 0.3 m or > 0.1 rad from theirs): counts only, never used
by the SLAM.

``--quick`` runs the first 40 scans of each log, 2 seeds of global localization over 30 scans,
SLAM with loop closure only, 20 fuzz cases, the Orebro study over its first 20 scans and the
fault study on the first 150 scans of each BreezySLAM run (about a minute: a smoke test of
every part, not a measurement). The long mode runs every scan, 20 seeds over the first 100
scans, both fault studies. Writes ``benchmarks/results/reallogs.json`` (the one results file of
this benchmark) after each part, atomically (a temporary file renamed over it). ``--sections``
(``carmen``, ``slam``, ``faults``, ``fuzz``, ``orebro``; ``--logs`` for a subset of the CARMEN
logs) reruns only those parts: the other parts of the existing file are kept as they were, and
``section_runs`` records which run (mode, command, date, machine, load) made each part.

Throughput is reported twice: ``realtime_factor`` = log duration / wall time and
``realtime_factor_cpu`` = log duration / the process's CPU time. The machine is shared (2
cores, load average 10-16 during these runs), so the wall time is mostly other sessions' jobs;
the CPU time is what the command costs. Orebro's time stamps are all 0: no real-time factor.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ftnav.geometry import wrap_to_pi
from ftnav.io.robotlog import LogFormatError, read_log, relative
from ftnav.logs.localize import LocalizeConfig, localize
from ftnav.logs.mapping import build_map
from ftnav.logs.scanmatch import make_table, match, score_surface, transform_points
from ftnav.logs.slam import SlamConfig, _points, run_slam
from ftnav.logs.trajectory import relations_error, trajectory_errors

HERE = Path(__file__).resolve().parent
DATA = HERE.parent / ".." / "shared" / "data" / "reallogs"
if not DATA.exists():
    DATA = Path("/work/shared/data/reallogs")
CARMEN = ["intel", "aces", "freiburg-079", "orebro"]


def rt(dur: float, wall: float) -> float | None:
    return dur / wall if dur > 0 and wall > 0 else None


class Clock:
    """Wall and CPU time of a block (``with Clock() as c: ...; c.wall_s, c.cpu_s``)."""

    def __enter__(self) -> Clock:
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc) -> None:
        self.wall_s = time.perf_counter() - self._w
        self.cpu_s = time.process_time() - self._c

    def stats(self, dur: float) -> dict:
        return {"wall_s": self.wall_s, "cpu_s": self.cpu_s, "realtime_factor": rt(dur, self.wall_s),
                "realtime_factor_cpu": rt(dur, self.cpu_s)}


def derived_relations(log, step: int = 10):
    idx = np.arange(0, log.n_scans - step, step)
    rel = relative(log.ref_pose[idx], log.ref_pose[idx + step])
    t = np.arange(log.n_scans, dtype=float)  # pair by scan order (some logs repeat timestamps)
    return t, np.column_stack([t[idx], t[idx + step], rel])


def bench_carmen(name: str, quick: bool, seeds: int, global_scans: int, slam_only: bool = False) -> dict:
    path = DATA / "radish" / f"{name}-corrected.log.gz"
    t0 = time.perf_counter()
    log = read_log(path)
    t_read = time.perf_counter() - t0
    if quick:
        log = log.subset(slice(0, min(log.n_scans, 40)))
    dur = log.duration_s
    out: dict = {"n_scans": log.n_scans, "duration_s": dur, "read_s": t_read,
                 "odom_valid_fraction": float(log.odom_valid[1:].mean())}
    if slam_only:
        out["slam"] = bench_slam(name, log, quick, dur)
        return out
    with Clock() as cm:
        m = build_map(log, log.log_pose)
        grid = m.to_ros_int8()
    out["map"] = {**cm.stats(dur), "shape": list(m.shape)}
    # tracking
    with Clock() as cl:
        res = localize(log, grid, LocalizeConfig(), np.random.default_rng(0))
    t_loc = cl.wall_s
    e = np.hypot(*(res.poses[:, :2] - log.ref_pose[:, :2]).T)
    ev = trajectory_errors(res.poses, log.ref_pose, align=False)
    out["tracking"] = {"ape_trans_rmse_m": ev["ape_trans_rmse_m"], "ape_rot_rmse_deg": ev["ape_rot_rmse_deg"],
                       "rpe_trans_rmse_m": ev.get("rpe_trans_rmse_m"), "max_error_m": float(e.max()),
                       "median_error_m": float(np.median(e)), "lost_track": bool(e.max() > 0.5),
                       "n_recoveries": res.n_recoveries, "n_scans_without_odometry": res.n_matched_motion,
                       **cl.stats(dur), "reverse_fraction": res.notes.get("reverse_fraction"),
                       "n_injected": res.notes.get("n_injected"), "target_rmse_m": 0.05,
                       "meets_target": bool(ev["ape_trans_rmse_m"] <= 0.05 and e.max() <= 0.5)}
    print(f"{name}: tracking APE {ev['ape_trans_rmse_m']:.3f} m, max {e.max():.3f} m, {t_loc:.1f} s", flush=True)
    # global localization
    sub = log.subset(slice(0, min(global_scans, log.n_scans)))
    conv = []
    first = []
    with Clock() as cg:
        for s in range(seeds):
            r = localize(sub, grid, LocalizeConfig(), np.random.default_rng(1000 + s), global_start=True)
            eg = np.hypot(*(r.poses[:, :2] - sub.ref_pose[:, :2]).T)
            conv.append(bool(eg[-5:].max() < 0.2))
            ok = np.nonzero(eg < 0.2)[0]
            first.append(int(ok[0]) if ok.size else None)
    out["global"] = {"seeds": seeds, "scans": sub.n_scans, "converged": int(sum(conv)),
                     "fraction": float(np.mean(conv)), "target_fraction": 0.9,
                     "first_scan_within_0.2m": first, "wall_s_per_run": cg.wall_s / max(seeds, 1),
                     **{k: v for k, v in cg.stats(sub.duration_s * seeds).items() if k.startswith("realtime")}}
    print(f"{name}: global {sum(conv)}/{seeds}", flush=True)
    out["slam"] = bench_slam(name, log, quick, dur)
    return out


def bench_slam(name: str, log, quick: bool, dur: float) -> dict:
    t_rel, rel = derived_relations(log)
    slam: dict = {}
    variants = [("odometry", None), ("scan_matching", replace(SlamConfig(), loop_closure=False)),
                ("loop_closure", SlamConfig())]
    if quick:
        variants = [variants[0], variants[2]]
    for key, cfg in variants:
        with Clock() as cs:
            if cfg is None:
                p = log.odom_pose
                stats: dict = {}
            else:
                sr = run_slam(log, cfg)
                p, stats = sr.poses, sr.stats
        ev = trajectory_errors(p, log.ref_pose, align=True)
        rr = relations_error(t_rel, p, rel)
        if cfg is not None and cfg.loop_closure:
            stats = {**stats, **loop_check(log, sr)}
        slam[key] = {"ape_trans_rmse_m": ev["ape_trans_rmse_m"], "ape_rot_rmse_deg": ev["ape_rot_rmse_deg"],
                     "relations_trans_abs_mean_m": rr.trans_abs_mean_m, "relations_trans_abs_std_m": rr.trans_abs_std_m,
                     "relations_rot_abs_mean_deg": rr.rot_abs_mean_deg, "relations_rot_abs_std_deg": rr.rot_abs_std_deg,
                     **cs.stats(dur), **stats}
        print(f"{name}: {key} APE {ev['ape_trans_rmse_m']:.3f} m, {cs.wall_s:.1f} s", flush=True)
    if "scan_matching" in slam:
        slam["loop_closure_better_than_scan_matching"] = bool(
            slam["loop_closure"]["ape_trans_rmse_m"] < slam["scan_matching"]["ape_trans_rmse_m"])
    return slam


def loop_check(log, sr) -> dict:
    """Accepted loop closures of a SLAM result against the corrected poses (counts)."""
    ref = log.ref_pose[sr.keyframes]
    wrong = 0
    loops = [e for e in sr.edges if e.robust]
    for e in loops:
        d = e.z - relative(ref[e.i], ref[e.j])
        wrong += int(math.hypot(d[0], d[1]) > 0.3 or abs(float(wrap_to_pi(d[2]))) > 0.1)
    amb = [lp["ambiguity_m"] for lp in sr.loops if math.isfinite(lp["ambiguity_m"])]
    return {"n_loops_wrong_vs_corrected": wrong, "n_loops_accepted": len(loops),
            "loop_ambiguity_median_m": float(np.median(amb)) if amb else None}


def orebro_observability(log, history: int = 40, negative: bool = False) -> dict:
    """Steps without odometry matched against a submap at the corrected poses (see the module
    doc), in the window of the filter's map match (3.5 m, 1.6 rad: wider than every Orebro step).
    ``negative``: as the SLAM matches such steps, with the laser's whole range
    (``no_odom_max_range_m``) and the free-space term (cells the submap's rays crossed score
    ``-free_penalty``); else the plain likelihood to ``max_range_m`` (the study of round 3)."""
    from ftnav.io.robotlog import compose
    from ftnav.logs.scanmatch import free_space, with_free_space

    cfg = SlamConfig()
    mc = cfg.matcher
    lc = LocalizeConfig()
    wxy, wyaw = lc.no_odom_window_xy_m, lc.no_odom_window_yaw_rad
    rmax = min(cfg.no_odom_max_range_m if negative else cfg.max_range_m, log.laser.range_max_m)
    ref = log.ref_pose
    mount = np.asarray(log.laser.mount, float)
    pts_all = [_points(log, i, rmax, mc.resolution_m) for i in range(log.n_scans)]
    steps = [k for k in range(1, log.n_scans) if not log.odom_valid[k]]
    wrong = unobservable = 0
    rows = []
    for k in steps:
        pts = pts_all[k]
        lo = max(0, k - history)
        ends = [transform_points(ref[i], pts_all[i]) for i in range(lo, k)]
        world = np.vstack(ends)
        tab = make_table(world, mc, margin_m=wxy + 1.0)
        if negative:
            org = np.vstack([np.broadcast_to(compose(ref[i], mount)[:2], e.shape) for i, e in zip(range(lo, k), ends,
                                                                                           strict=True)])
            tab = with_free_space(tab, free_space(tab, org, world, cfg.free_stop_m, cfg.free_clear_m),
                                  cfg.free_penalty, mc)
        mm = match(tab, pts, ref[k - 1], mc, wxy, wyaw)
        e = relative(ref[k], mm.pose)
        bad = bool(math.hypot(e[0], e[1]) > 0.3 or abs(e[2]) > 0.05)
        s_true = float(score_surface(tab, pts, ref[k], mc, 0.0, np.zeros(1))[0, 0, 0])
        step = relative(ref[k - 1], ref[k])
        wrong += int(bad)
        unobservable += int(bad and s_true < mm.score)
        rows.append({"scan": k, "step_m": float(math.hypot(step[0], step[1])), "step_rad": float(step[2]),
                     "error_m": float(math.hypot(e[0], e[1])), "error_rad": float(e[2]),
                     "score_found": mm.score, "score_corrected": s_true})
    inside = [r for r in rows if r["step_m"] <= wxy and abs(r["step_rad"]) <= wyaw]
    bad_rows = [r["scan"] for r in rows if r["error_m"] > 0.3 or abs(r["error_rad"]) > 0.05]
    return {"steps_without_odometry": len(steps), "history_scans": history, "negative_information": negative,
            "free_penalty": cfg.free_penalty if negative else None,
            "window_xy_m": wxy, "window_yaw_rad": wyaw, "max_range_m": rmax,
            "steps_inside_window": len(inside), "steps_wrong": wrong, "wrong_scans": bad_rows,
            "steps_wrong_inside_window": int(sum(r["error_m"] > 0.3 or abs(r["error_rad"]) > 0.05 for r in inside)),
            "steps_wrong_with_corrected_pose_scoring_lower": unobservable, "steps": rows}


def machine() -> dict:
    import os

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"machine": platform.machine(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "load_average_1min_start": os.getloadavg()[0]}


def bench_faults(quick: bool) -> dict:
    """Issue 18 item 7 with the full-rate ICP reference (:mod:`ftnav.logs.icp`): thresholds
    from one clean BreezySLAM run applied to the other, both directions; faults injected into
    the real ticks (gains 2, 5, 10, 20 %, biases +-0.02 m/s, each wheel, onsets at 30, 50, 70 %
    of the run). Also: the old keyframe reference's sideways motion (for the before / after),
    and, as a robot would run it, every fault replayed with the reference recomputed from its
    faulty odometry (the ICP prior): the ``*_faulty_prior`` entries, the headline. The detector
    is ``WheelFaultConfig()``'s (round 5: the heading test); round 4's per-wheel window test is
    ``window_test_variant``."""
    from ftnav.logs.faults import WheelFaultConfig, run_wheel_fault_study
    from ftnav.logs.icp import IcpConfig, icp_reference, lateral_residual

    a = read_log(DATA / "breezyslam" / "exp1.dat")
    b = read_log(DATA / "breezyslam" / "exp2.dat")
    if quick:
        a, b = a.subset(slice(0, 150)), b.subset(slice(0, 150))
    cfg = WheelFaultConfig(windows_steps=(20, 30, 50)) if quick else WheelFaultConfig()
    refs: dict = {}
    out: dict = {"config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
                 "icp_config": {k: getattr(IcpConfig(), k) for k in IcpConfig.__dataclass_fields__}}
    for lg in (a, b):
        with Clock() as c:
            refs[lg.path] = icp_reference(lg, IcpConfig())
        out.setdefault("reference", {})[Path(lg.path).name] = {
            "lateral_std_m": float(lateral_residual(refs[lg.path].poses).std()),
            "degenerate_steps": int(refs[lg.path].degenerate[1:].sum()), "steps": lg.n_scans - 1,
            **c.stats(lg.duration_s)}
        if not quick:  # before: the SLAM keyframes (0.4 m) the round-3 detector used
            kf = run_slam(lg, replace(SlamConfig(), loop_closure=False))
            out["reference"][Path(lg.path).name]["keyframe_reference_lateral_std_m"] = float(
                lateral_residual(kf.kf_poses).std())
    for log, cal in ((a, b), (b, a)):
        with Clock() as c:
            st = run_wheel_fault_study(log, cal, cfg, refs=refs, replay=() if quick else "all")
        inj = st["injected"]

        def rate(rows):
            out = {"detected": f"{sum(r['detected'] for r in rows)}/{len(rows)}",
                   "isolated_correctly": f"{sum(r['isolated_correctly'] for r in rows)}/{len(rows)}",
                   "delay_s_max": max((r["delay_s"] for r in rows if r["detected"]), default=None),
                   "delay_s_median": float(np.median([r["delay_s"] for r in rows if r["detected"]]))
                   if any(r["detected"] for r in rows) else None}
            if rows and "isolation_confirmed" in rows[0]:  # the heading test (round 5)
                ok = [r for r in rows if r["isolation_confirmed"] and r["isolated_correctly"]]
                out |= {"isolation_confirmed_correct": f"{len(ok)}/{len(rows)}",
                        "isolation_confirmed_wrong": sum(r["isolation_confirmed"] and not r["isolated_correctly"]
                                                         for r in rows),
                        "isolated_at_alarm_correct": f"{sum(r['isolated_at_alarm'] == r['wheel'] for r in rows)}"
                                                     f"/{len(rows)}",
                        "isolation_delay_s_median": float(np.median([r["isolation_delay_s"] for r in ok]))
                        if ok else None,
                        "isolation_delay_s_max": max((r["isolation_delay_s"] for r in ok), default=None)}
            return out

        by = {f"gain_{g:g}": rate([r for r in inj if r["kind"] == "gain" and r["size"] == g]) for g in cfg.gains}
        by["bias_+-" + f"{cfg.bias_mps:g}"] = rate([r for r in inj if r["kind"] == "bias"])
        # as a robot would run it: the reference recomputed with the faulty odometry as the ICP prior
        rp = [dict(r["replayed"], wheel=r["wheel"], isolated_correctly=r["replayed"]["isolated"] == r["wheel"])
              for r in inj if "replayed" in r]
        kinds = [(r["kind"], r["size"]) for r in inj if "replayed" in r]
        by_faulty = {f"gain_{g:g}": rate([x for x, k in zip(rp, kinds, strict=True) if k == ("gain", g)])
                     for g in cfg.gains if ("gain", g) in kinds}
        if any(k[0] == "bias" for k in kinds):
            by_faulty["bias_+-" + f"{cfg.bias_mps:g}"] = rate([x for x, k in zip(rp, kinds, strict=True)
                                                              if k[0] == "bias"])
        g5f = [x for x, k in zip(rp, kinds, strict=True) if k[0] == "gain" and k[1] >= 0.05]
        g5 = [r for r in inj if r["kind"] == "gain" and r["size"] >= 0.05]
        rep = [dict(r["replayed"], kind=r["kind"], wheel=r["wheel"], size=r["size"],
                    detected_with_clean_prior=r["detected"]) for r in inj if "replayed" in r]
        name = Path(log.path).name
        out[name] = {"calibrated_on": Path(cal.path).name, "false_alarms_clean": st["false_alarms_clean"],
                     "windows_clean": st["windows_clean"], "peak_statistic_clean": st["peak_statistic_clean"],
                     "gain_faults_ge_5pct_detected": f"{sum(r['detected'] for r in g5)}/{len(g5)}",
                     "by_fault": by, "by_fault_faulty_prior": by_faulty,
                     "gain_faults_ge_5pct_detected_faulty_prior": f"{sum(x['detected'] for x in g5f)}/{len(g5f)}",
                     "gain_faults_ge_5pct_isolated_faulty_prior":
                         f"{sum(x['isolated_correctly'] for x in g5f)}/{len(g5f)}",
                     "gain_faults_ge_5pct_isolation_confirmed_faulty_prior":
                         f"{sum(x['isolated_correctly'] and x.get('isolation_confirmed', True) for x in g5f)}"
                         f"/{len(g5f)}",
                     "method": st["method"],
                     "alarms_before_onset_faulty_prior": sum(x["alarms_before_onset"] for x in rp),
                     "replayed_with_faulty_prior": rep, "noise": st["noise"],
                     "reference_degenerate_steps": st["reference_degenerate_steps"],
                     "injected": inj, **c.stats(log.duration_s)}
        # variant: round 4's per-wheel window test (same references, clean prior, no replay)
        sw = run_wheel_fault_study(log, cal, replace(cfg, method="window"), refs=refs)
        out[name]["window_test_variant"] = {
            "false_alarms_clean": sw["false_alarms_clean"], "windows_clean": sw["windows_clean"],
            "window_steps": sw["noise"]["window_steps"],
            "by_fault": {f"gain_{g:g}": rate([r for r in sw["injected"] if r["kind"] == "gain" and r["size"] == g])
                         for g in cfg.gains}
            | {f"bias_+-{cfg.bias_mps:g}": rate([r for r in sw["injected"] if r["kind"] == "bias"])}}
        # variant: the single-wheel directional test as well (same references, no replay)
        sd = run_wheel_fault_study(log, cal, replace(cfg, directional=True, method="window"), refs=refs)
        out[name]["directional_variant"] = {
            "false_alarms_clean": sd["false_alarms_clean"], "windows_clean": sd["windows_clean"],
            "window_steps": sd["noise"]["window_steps"],
            "min_detectable_gain_directional": sd["noise"]["min_detectable_gain_directional"],
            "by_fault": {f"gain_{g:g}": rate([r for r in sd["injected"] if r["kind"] == "gain" and r["size"] == g])
                         for g in cfg.gains}
            | {f"bias_+-{cfg.bias_mps:g}": rate([r for r in sd["injected"] if r["kind"] == "bias"])}}
        print(f"faults {name} (thresholds from {Path(cal.path).name}): "
              f"{out[name]['gain_faults_ge_5pct_detected']} gain faults >= 5 % detected (clean prior), "
              f"{out[name]['gain_faults_ge_5pct_detected_faulty_prior']} (faulty prior; isolation confirmed "
              f"{out[name]['gain_faults_ge_5pct_isolation_confirmed_faulty_prior']}), "
              f"{st['false_alarms_clean']}/{st['windows_clean']} false alarms, "
              + (f"heading test over {st['noise']['heading_windows_steps']} steps" if st["method"] == "heading"
                 else f"window {st['noise']['window_steps']} steps"), flush=True)
    # the command itself, `ftnav logs faults LOG --out DIR` (thresholds from the log itself),
    # in-process: one warm-up run (imports, numba cache, matplotlib), then `reps` timed runs
    # (read, ICP reference, study, metrics, figure); issue 18's target is >= 50x real time
    import contextlib
    import io
    import tempfile

    from ftnav.cli import main as cli_main

    reps = 1 if quick else 3
    with tempfile.TemporaryDirectory(prefix="ftnav-faults-") as tmp:
        for path in (DATA / "breezyslam" / "exp1.dat", DATA / "breezyslam" / "exp2.dat"):
            args = ["logs", "faults", str(path), "--out", tmp, "--no-progress"]
            cpu = []
            with contextlib.redirect_stdout(io.StringIO()):  # the command's own table
                cli_main(args)
                for _ in range(reps):
                    with Clock() as c:
                        cli_main(args)
                    cpu.append(c.cpu_s)
            dur = read_log(path).duration_s
            out.setdefault("command", {})[path.name] = {
                "cpu_s_runs": cpu, "cpu_s_min": min(cpu), "realtime_factor_cpu_min": rt(dur, min(cpu)),
                "realtime_factor_cpu_median": rt(dur, float(np.median(cpu))), "log_duration_s": dur}
            print(f"logs faults {path.name}: CPU {min(cpu):.2f} s (min of {reps}) = "
                  f"{rt(dur, min(cpu)):.0f}x real time", flush=True)
    return out


def bench_fuzz(n: int) -> dict:
    import tempfile

    rng = np.random.default_rng(0)
    src = gzip.open(DATA / "radish" / "aces-corrected.log.gz", "rb").read()[:60000]
    ok = bad_one_line = tracebacks = 0
    with tempfile.TemporaryDirectory() as d:
        for i in range(n):
            b = bytearray(src)
            for _ in range(int(rng.integers(1, 20))):
                b[int(rng.integers(0, len(b)))] = int(rng.choice(list(b"x-.e9 \n\x00")))
            b = b[: int(rng.integers(100, len(b)))]
            gz = i % 2 == 0
            p = Path(d) / (f"f{i}.log.gz" if gz else f"f{i}.log")
            data = gzip.compress(bytes(b)) if gz else bytes(b)
            if gz and i % 4 == 0:
                data = data[: int(rng.integers(20, len(data)))]
            p.write_bytes(data)
            try:
                read_log(p)
                ok += 1
            except LogFormatError as e:
                bad_one_line += int("\n" not in str(e))
            except Exception:
                tracebacks += 1
    return {"cases": n, "read": ok, "one_line_error": bad_one_line, "other_exception": tracebacks}


def _clean(d):
    if isinstance(d, dict):
        return {k: _clean(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_clean(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    if isinstance(d, np.generic):
        return _clean(d.item())
    return d


SECTIONS = {"carmen", "slam", "faults", "fuzz", "orebro"}


def load_existing(path: Path) -> dict:
    """The results file as it is (``{}`` if missing or unreadable): ``--sections`` replaces only
    the parts it runs, the others stay as measured before."""
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def write_atomic(path: Path, res: dict) -> None:
    """Write ``res`` as JSON to a temporary file next to ``path`` and rename it over ``path``
    (``os.replace``: a reader never sees a half-written file, a killed run leaves the old one)."""
    import os
    import tempfile

    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(_clean(res), indent=2) + "\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--logs", default=",".join(CARMEN))
    ap.add_argument("--out", default=str(HERE / "results" / "reallogs.json"))
    ap.add_argument("--sections", default="carmen,faults,fuzz,orebro",
                    help="which parts to run (slam: only the SLAM part of carmen); the other parts "
                         "of an existing --out file are kept as they are")
    args = ap.parse_args()
    if not DATA.exists():
        print(f"no data at {DATA}", file=sys.stderr)
        return 1
    seeds, gscans = (2, 30) if args.quick else (20, 100)
    t0 = time.perf_counter()
    sections = set(args.sections.split(","))
    unknown = sections - SECTIONS
    if unknown:
        print(f"unknown section(s) {sorted(unknown)}; known: {sorted(SECTIONS)}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    res = load_existing(out)
    run_info = {"mode": "quick" if args.quick else "full", "command": " ".join(sys.argv),
                "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), **machine()}
    res.update(run_info)  # the header describes the last run; "section_runs" says which run made what
    res.setdefault("logs", {})
    res.setdefault("section_runs", {})
    for sec in sections:
        res["section_runs"][sec] = run_info

    def save() -> None:  # after every part, so a long run keeps what it measured
        res["total_wall_s"] = time.perf_counter() - t0
        write_atomic(out, res)

    if "fuzz" in sections:
        res["fuzz"] = bench_fuzz(20 if args.quick else 300)
        save()
    if "faults" in sections:
        res["faults"] = bench_faults(args.quick)
        save()
    if "carmen" in sections or "slam" in sections:
        for name in args.logs.split(","):
            got = bench_carmen(name, args.quick, seeds, gscans, "carmen" not in sections)
            if "carmen" in sections:
                res["logs"][name] = got
            else:  # --sections slam: only the SLAM part of the log's entry is replaced
                res["logs"].setdefault(name, {}).update(got)
            save()
    if "orebro" in sections:
        lg = read_log(DATA / "radish" / "orebro-corrected.log.gz")
        if args.quick:
            lg = lg.subset(slice(0, 20))
        for key, negative in (("orebro_observability", False), ("orebro_observability_free_space", True)):
            with Clock() as co:
                res[key] = orebro_observability(lg, negative=negative)
            res[key]["wall_s"] = co.wall_s
            ob = res[key]
            print(f"orebro ({'free space, whole range' if negative else 'plain'}): {ob['steps_wrong']} of "
                  f"{ob['steps_without_odometry']} steps wrong against the corrected submap "
                  f"{ob['wrong_scans']}, {ob['steps_wrong_with_corrected_pose_scoring_lower']} with the corrected "
                  f"pose scoring lower", flush=True)
            save()
    try:
        import os

        res["load_average_1min"] = os.getloadavg()[0]
    except OSError:
        pass
    save()
    print(f"wrote {args.out} ({res['total_wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
