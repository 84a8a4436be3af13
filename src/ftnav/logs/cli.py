"""``ftnav logs info|map|localize|slam|eval|faults``: real robot logs through the pipeline.

Every command that runs over a log writes ``DIR/poses.tum`` (one line per laser scan, in log
order, the scan's own time stamp) and ``DIR/metrics.json`` (wall time, real-time factor and,
where the log has reference poses, ``evo`` APE / RPE), plus figures. Errors are one line
``ftnav: error: FILE: line N: REASON`` (``--lenient`` skips bad lines and counts them).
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

from ftnav.errors import InputError

__all__ = ["add_parser"]


def _progress(args: argparse.Namespace, total: int | None, desc: str):
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, file=sys.stderr, disable=bool(getattr(args, "no_progress", False)),
                mininterval=0.2 if tty else 5.0, unit="scan", dynamic_ncols=tty, ascii=not tty)


def _read(args: argparse.Namespace):
    from ftnav.io.robotlog import read_log

    with _progress(args, None, "read") as bar:
        last = [0]

        def tick(n: int) -> None:
            bar.update(n - last[0])
            last[0] = n

        bar.unit = "line"
        log = read_log(args.log, strict=not args.lenient, progress=tick)
    if log.n_bad_lines:
        print(f"skipped {log.n_bad_lines} bad lines, e.g. {log.bad_examples[0]}", file=sys.stderr)
    for w in log.warnings:
        print(f"ftnav: warning: {w}", file=sys.stderr)
    return log


def _jsonable(d: Any) -> Any:
    if isinstance(d, dict):
        return {str(k): _jsonable(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, float) and not math.isfinite(d):
        return None
    if hasattr(d, "item"):
        return _jsonable(d.item())
    return d


def _write_metrics(out: Path, metrics: dict[str, Any]) -> None:
    from ftnav.fileio import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(_jsonable(metrics), indent=2) + "\n")


def _timing(log, wall_s: float) -> dict[str, Any]:
    dur = log.duration_s
    return {"wall_time_s": wall_s, "log_duration_s": dur, "n_scans": log.n_scans,
            "realtime_factor": dur / wall_s if dur > 0 and wall_s > 0 else None}


def _errors(log, poses: np.ndarray, align: bool) -> dict[str, Any]:
    from ftnav.logs.trajectory import trajectory_errors

    if log.ref_pose is None:
        return {}
    e = trajectory_errors(poses, log.ref_pose, align=align)
    d = np.hypot(poses[:, 0] - log.ref_pose[:, 0], poses[:, 1] - log.ref_pose[:, 1])
    e["reference"] = log.ref_source
    e["max_position_error_unaligned_m"] = float(np.nanmax(d)) if d.size else math.nan
    return e


def _print(metrics: dict[str, Any], keys: list[str]) -> None:
    for k in keys:
        if k in metrics and metrics[k] is not None:
            v = metrics[k]
            print(f"{k:32s} {v:.4g}" if isinstance(v, float) else f"{k:32s} {v}")


# ------------------------------------------------------------------------------------ info


def cmd_info(args: argparse.Namespace) -> int:
    log = _read(args)
    g = log.laser
    a = g.angles_rad
    ov = log.odom_valid
    rows = [
        ("file", log.path), ("format", log.format),
        ("messages", ", ".join(f"{k} {v}" for k, v in sorted(log.counts.items()))),
        ("laser scans", log.n_scans),
        ("duration", f"{log.duration_s:.3f} s"
         + ("  (all timestamps equal: pair by order)" if log.duration_s == 0 else "")),
        ("laser", f"{g.n_beams} beams, {math.degrees(a[0]):.2f} .. {math.degrees(a[-1]):.2f} deg "
                  f"(fov {math.degrees(g.fov_rad):.1f} deg), range {g.range_min_m:g} .. {g.range_max_m:g} m"),
        ("laser mount", f"x {g.mount[0]:g} m, y {g.mount[1]:g} m, yaw {math.degrees(g.mount[2]):g} deg"),
        ("no-return beams", f"{100 * float(log.no_return.mean()):.1f} %"),
        ("odometry", f"{log.odom_source}; increment measured into {int(ov[1:].sum())} "
                     f"of {max(log.n_scans - 1, 0)} scans"),
        ("wheel ticks", "yes" if log.ticks is not None else "no"),
        ("reference poses", log.ref_source or "none"),
        ("pose fields", "yes" if log.log_pose is not None else "no"),
        ("bad lines skipped", log.n_bad_lines),
    ]
    if log.odom_pose is not None and log.n_scans > 1:
        d = float(np.sum(np.hypot(*np.diff(log.odom_pose[:, :2], axis=0).T)))
        rows.append(("odometry path length", f"{d:.2f} m"))
    for k, v in rows:
        print(f"{k:22s} {v}")
    return 0


# ------------------------------------------------------------------------------------- map


def _poses_for(args: argparse.Namespace, log, out: Path) -> tuple[np.ndarray, dict[str, Any]]:
    which = args.poses
    if which == "slam":
        from ftnav.logs.slam import SlamConfig, run_slam

        with _progress(args, log.n_scans, "slam") as bar:
            res = run_slam(log, SlamConfig(), progress=bar.update)
        return res.poses, res.stats
    return log.poses(which), {}


def _save_map(mapper, out: Path, trajectories: dict[str, np.ndarray], title: str) -> None:
    from ftnav.logs.figures import save_map_figure
    from ftnav.world.rosmap import save_ros_map

    grid = mapper.to_ros_int8()
    save_ros_map(grid, out / "map.yaml")
    save_map_figure(out / "map.png", grid, trajectories, title)


def cmd_map(args: argparse.Namespace) -> int:
    from ftnav.logs.mapping import build_map
    from ftnav.logs.trajectory import write_tum

    out = Path(args.out)
    t0 = time.perf_counter()
    log = _read(args)
    poses, extra = _poses_for(args, log, out)
    with _progress(args, log.n_scans, "map") as bar:
        m = build_map(log, poses, resolution_m=args.resolution, max_range_m=args.max_range,
                      free_range_m=args.free_range, progress=bar.update)
    out.mkdir(parents=True, exist_ok=True)
    write_tum(out / "poses.tum", log.t_s, poses)
    trajs = {f"poses ({args.poses})": poses}
    if log.ref_pose is not None and args.poses != "ref":
        trajs = {"reference": log.ref_pose, **trajs}
    _save_map(m, out, trajs, f"{Path(log.path).name}: map from {args.poses} poses")
    wall = time.perf_counter() - t0
    metrics = {"command": "map", "log": log.path, "poses": args.poses, **_timing(log, wall),
               "map_shape": list(m.shape), "resolution_m": args.resolution, **extra}
    if args.poses != "ref":
        metrics.update(_errors(log, poses, align=args.poses in ("odom", "slam")))
    _write_metrics(out, metrics)
    _print(metrics, ["n_scans", "wall_time_s", "realtime_factor", "ape_trans_rmse_m"])
    print(f"wrote {out}/map.yaml, map.pgm, map.png, poses.tum, metrics.json")
    return 0


# -------------------------------------------------------------------------------- localize


def _parse_pose(s: str) -> np.ndarray:
    try:
        v = [float(x) for x in s.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA, got {s!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA, got {s!r}")
    return np.asarray(v)


def cmd_localize(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ftnav.logs.figures import save_error_figure, save_map_figure
    from ftnav.logs.localize import LocalizeConfig, localize
    from ftnav.logs.trajectory import write_tum
    from ftnav.world.rosmap import load_ros_map

    out = Path(args.out)
    t0 = time.perf_counter()
    log = _read(args)
    rm = load_ros_map(args.map)
    cfg = LocalizeConfig()
    if args.particles:
        cfg = replace(cfg, pf=replace(cfg.pf, n_particles=args.particles))
    if args.no_polish:
        cfg = replace(cfg, polish=False)
    with _progress(args, log.n_scans, "localize") as bar:
        res = localize(log, rm.grid, cfg, np.random.default_rng(args.seed), start=args.start,
                       global_start=args.global_, progress=bar.update)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    write_tum(out / "poses.tum", log.t_s, res.poses)
    metrics: dict[str, Any] = {"command": "localize", "log": log.path, "map": str(args.map),
                               "mode": "global" if args.global_ else "tracking", "seed": args.seed,
                               **_timing(log, wall), "n_recoveries": res.n_recoveries,
                               "n_scans_without_odometry": res.n_matched_motion,
                               "particles_final": int(res.n_particles[-1])}
    metrics.update(_errors(log, res.poses, align=False))
    trajs = {"estimate": res.poses}
    if log.ref_pose is not None:
        d = np.hypot(res.poses[:, 0] - log.ref_pose[:, 0], res.poses[:, 1] - log.ref_pose[:, 1])
        metrics["lost_track"] = bool(np.any(d > 0.5))
        metrics["final_position_error_m"] = float(d[-1])
        conv = np.nonzero(d < 0.2)[0]
        metrics["first_scan_within_0.2m"] = int(conv[0]) if conv.size else None
        trajs = {"reference": log.ref_pose, **trajs}
        save_error_figure(out / "errors.png", {"particle filter": d}, Path(log.path).name)
    save_map_figure(out / "trajectory.png", rm.grid, trajs, f"{Path(log.path).name}: localization")
    _write_metrics(out, metrics)
    _print(metrics, ["n_scans", "wall_time_s", "realtime_factor", "ape_trans_rmse_m", "lost_track",
                     "final_position_error_m", "n_recoveries"])
    print(f"wrote {out}/poses.tum, metrics.json, trajectory.png")
    return 0


# ------------------------------------------------------------------------------------ slam


def cmd_slam(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ftnav.logs.figures import save_error_figure
    from ftnav.logs.mapping import build_map
    from ftnav.logs.slam import SlamConfig, run_slam
    from ftnav.logs.trajectory import write_tum

    out = Path(args.out)
    t0 = time.perf_counter()
    log = _read(args)
    cfg = SlamConfig()
    if args.no_loops:
        cfg = replace(cfg, loop_closure=False)
    with _progress(args, log.n_scans, "slam") as bar:
        res = run_slam(log, cfg, progress=bar.update)
    with _progress(args, log.n_scans, "map") as bar:
        m = build_map(log, res.poses, resolution_m=args.resolution, progress=bar.update)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    write_tum(out / "poses.tum", log.t_s, res.poses)
    trajs = {"slam": res.poses}
    metrics: dict[str, Any] = {"command": "slam", "log": log.path, **_timing(log, wall), **res.stats}
    if log.ref_pose is not None:
        metrics.update(_errors(log, res.poses, align=True))
        if log.odom_pose is not None:
            from ftnav.logs.trajectory import trajectory_errors

            metrics["odometry_ape_trans_rmse_m"] = trajectory_errors(log.odom_pose, log.ref_pose)["ape_trans_rmse_m"]
        trajs = {"reference": log.ref_pose, **trajs}
        from ftnav.logs.trajectory import trajectory_errors as te

        al = _aligned(res.poses, log.ref_pose)
        save_error_figure(out / "errors.png", {"slam (aligned)": np.hypot(*(al[:, :2] - log.ref_pose[:, :2]).T)},
                          Path(log.path).name)
        _ = te
    if log.odom_pose is not None:
        trajs["odometry"] = log.odom_pose
    _save_map(m, out, trajs, f"{Path(log.path).name}: SLAM")
    _write_metrics(out, metrics)
    _print(metrics, ["n_scans", "wall_time_s", "realtime_factor", "ape_trans_rmse_m",
                     "odometry_ape_trans_rmse_m", "n_loop_closures"])
    print(f"wrote {out}/map.yaml, map.pgm, map.png, poses.tum, metrics.json")
    return 0


def _aligned(est: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``est`` rigidly aligned to ``ref`` (least squares in the plane, as Umeyama without scale)."""
    a = est[:, :2] - est[:, :2].mean(axis=0)
    b = ref[:, :2] - ref[:, :2].mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    r = (u @ vt).T
    if np.linalg.det(r) < 0:
        vt[-1] *= -1
        r = (u @ vt).T
    out = est.copy()
    out[:, :2] = a @ r.T + ref[:, :2].mean(axis=0)
    out[:, 2] = est[:, 2] + math.atan2(r[1, 0], r[0, 0])
    return out


# ------------------------------------------------------------------------------------ eval


def cmd_eval(args: argparse.Namespace) -> int:
    from ftnav.logs.trajectory import read_relations, read_tum, relations_error, trajectory_errors

    t, poses = read_tum(args.poses)
    metrics: dict[str, Any] = {"command": "eval", "poses": str(args.poses), "n_poses": int(t.size)}
    if args.relations:
        rel = read_relations(args.relations)
        r = relations_error(t, poses, rel, tol_s=args.tolerance)
        metrics["relations"] = r.as_dict()
        print(f"relations: {r.n} used, {r.n_missing} without a pose at t1 or t2")
        print(f"  translational error  abs {r.trans_abs_mean_m:.4f} +- {r.trans_abs_std_m:.4f} m,"
              f" squared {r.trans_sq_mean_m2:.5f} +- {r.trans_sq_std_m2:.5f} m^2")
        print(f"  rotational error     abs {r.rot_abs_mean_deg:.4f} +- {r.rot_abs_std_deg:.4f} deg,"
              f" squared {r.rot_sq_mean_deg2:.4f} +- {r.rot_sq_std_deg2:.4f} deg^2")
    if args.ref:
        tr, pr = read_tum(args.ref)
        if pr.shape != poses.shape:
            raise InputError(str(args.ref), "poses", f"{pr.shape[0]} poses, the estimate has {poses.shape[0]} "
                             "(ftnav pairs TUM files by line: one per scan)")
        e = trajectory_errors(poses, pr, align=args.align)
        metrics["trajectory"] = e
        _print(e, ["ape_trans_rmse_m", "ape_rot_rmse_deg", "rpe_trans_rmse_m", "rpe_rot_rmse_deg"])
    if not (args.relations or args.ref):
        raise InputError(str(args.poses), "", "give --relations FILE and/or --ref REF.tum")
    if args.out:
        _write_metrics(Path(args.out), metrics)
    return 0


# ---------------------------------------------------------------------------------- faults


def cmd_faults(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ftnav.io.robotlog import read_log
    from ftnav.logs.faults import WheelFaultConfig, run_wheel_fault_study, save_fault_figure

    out = Path(args.out)
    t0 = time.perf_counter()
    log = _read(args)
    cal = log if not args.calibration else read_log(args.calibration, strict=not args.lenient)
    cfg = WheelFaultConfig()
    if args.gains:
        cfg = replace(cfg, gains=tuple(float(g) for g in args.gains.split(",")))
    total = log.n_scans + (0 if cal is log else cal.n_scans)
    with _progress(args, total, "faults") as bar:
        study = run_wheel_fault_study(log, cal, cfg, progress=bar.update,
                                      replay="all" if args.faulty_prior else ())
    wall = time.perf_counter() - t0
    z, t_end = study.pop("_z_clean"), study.pop("_t_end")
    metrics = {"command": "faults", "log": log.path, **_timing(log, wall), **study}
    _write_metrics(out, metrics)
    save_fault_figure(out / "faults.png", t_end - log.t_s[0], z, study["injected"],
                      title=f"{Path(log.path).name}: thresholds from {Path(cal.path).name}")
    nz = study["noise"]
    if study.get("method") == "heading":
        print(f"clean run: {study['false_alarms_clean']}/{study['windows_clean']} window ends alarmed; heading "
              f"test over windows of {nz['heading_windows_steps']} steps, thresholds "
              f"{', '.join(f'{v:.3f}' for v in nz['heading_threshold_m'])} m, smallest detectable gain "
              f"{min(nz['heading_min_detectable_gain']):.3f}")
    else:
        print(f"clean run: {study['false_alarms_clean']}/{study['windows_clean']} windows alarmed; window "
              f"{nz['window_steps']} steps ({nz['window_s']:.1f} s), threshold {nz['threshold_m'][0]:.3f} / "
              f"{nz['threshold_m'][1]:.3f} m, smallest detectable gain {nz['min_detectable_gain'][0]:.3f} / "
              f"{nz['min_detectable_gain'][1]:.3f} (left / right)")
    for r in study["injected"]:
        conf = "" if "isolation_confirmed" not in r else (
            f" (confirmed after {r['isolation_delay_s']:.1f} s)" if r["isolation_confirmed"] else " (unconfirmed)")
        print(f"  {r['kind']:5s} {r['wheel']:5s} {r['size']:+.3f} from {r['onset_s']:.1f} s: detected "
              f"{r['detected']}, isolated {r['isolated']}{conf}, delay {r['delay_s']}"
              + (f"; with the faulty prior: detected {r['replayed']['detected']}, isolated "
                 f"{r['replayed']['isolated']}, delay {r['replayed']['delay_s']}" if "replayed" in r else ""))
    print(f"wrote {out}/metrics.json, {out}/faults.png")
    return 0


# ---------------------------------------------------------------------------------- parser


def add_parser(subparsers: Any) -> None:
    """Add ``ftnav logs ...`` to the top-level ``subparsers``."""
    p = subparsers.add_parser("logs", help="real robot logs: info, map, localize, slam, eval, faults")
    sub = p.add_subparsers(dest="logs_command", required=True)

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("log", help="CARMEN .clf/.log[.gz], BreezySLAM .dat, ROS 2 bag (.mcap, .db3 or folder)")
        q.add_argument("--lenient", action="store_true", help="skip malformed lines (counted) instead of failing")
        q.add_argument("--no-progress", action="store_true", help="no progress bar")

    q = sub.add_parser("info", help="messages, duration, laser geometry, odometry source")
    common(q)
    q.set_defaults(func=cmd_info)

    q = sub.add_parser("map", help="log-odds occupancy map over the log (map_server map.yaml + map.pgm)")
    common(q)
    q.add_argument("--poses", choices=["log", "odom", "slam", "ref"], default="log",
                   help="log: the pose fields as written; odom: odometry; slam: scan-matching SLAM; ref: reference")
    q.add_argument("--out", required=True)
    q.add_argument("--resolution", type=float, default=0.05, help="cell size (m)")
    q.add_argument("--max-range", type=float, default=80.0, help="returns beyond are not used (m)")
    q.add_argument("--free-range", type=float, default=12.0, help="rays clear free space up to here (m)")
    q.set_defaults(func=cmd_map)

    q = sub.add_parser("localize", help="particle filter on a map, driven by the log's odometry and laser")
    common(q)
    q.add_argument("--map", required=True, help="map_server YAML")
    q.add_argument("--out", required=True)
    g = q.add_mutually_exclusive_group()
    g.add_argument("--start", type=_parse_pose, help="X,Y,THETA start of tracking (default: the log's first pose)")
    g.add_argument("--global", dest="global_", action="store_true", help="global localization (uniform start)")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--particles", type=int, default=None, help="tracking particles (default 600)")
    q.add_argument("--no-polish", action="store_true", help="report the filter's mean without the scan-to-map polish")
    q.set_defaults(func=cmd_localize)

    q = sub.add_parser("slam", help="correlative scan matching + pose-graph loop closure")
    common(q)
    q.add_argument("--out", required=True)
    q.add_argument("--resolution", type=float, default=0.05)
    q.add_argument("--no-loops", action="store_true", help="scan matching only, no loop closure")
    q.set_defaults(func=cmd_slam)

    q = sub.add_parser("eval", help="Kuemmerle relations metric and/or evo APE/RPE of a TUM file")
    q.add_argument("poses", help="TUM file")
    q.add_argument("--relations", help="relations file: t1 t2 x y z roll pitch yaw per line")
    q.add_argument("--ref", help="reference TUM file (paired by line)")
    q.add_argument("--align", action="store_true", help="align before the APE")
    q.add_argument("--tolerance", type=float, default=1e-3, help="time match tolerance (s)")
    q.add_argument("--out", help="write metrics.json here")
    q.set_defaults(func=cmd_eval)

    q = sub.add_parser("faults", help="inject encoder gain / bias faults into real ticks, detect and isolate")
    common(q)
    q.add_argument("--out", required=True)
    q.add_argument("--gains", help="comma-separated gain fault sizes (default 0.02,0.05,0.1,0.2)")
    q.add_argument("--calibration", help="a clean log of the same robot the thresholds come from "
                   "(default: LOG itself)")
    q.add_argument("--faulty-prior", action="store_true",
                   help="recompute the ICP reference of every injected fault from its faulty odometry, as a robot "
                        "would run it (one more pass over the log per fault; default: the clean-odometry reference)")
    q.add_argument("--seed", type=int, default=0, help="unused (the study is deterministic); kept for scripts")
    q.set_defaults(func=cmd_faults)
