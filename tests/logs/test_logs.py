"""Mapping, localization, scan matching, SLAM, metrics and fault injection on generated logs."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.cli import main
from ftnav.io.robotlog import BREEZY_ROBOT, read_log, relative, ticks_to_odometry
from ftnav.logs.faults import FaultConfig, calibrate, detect, inject_fault, wheel_statistics
from ftnav.logs.localize import LocalizeConfig, kld_count, localize
from ftnav.logs.mapping import build_map
from ftnav.logs.scanmatch import (
    MatcherConfig,
    _block_max,
    block_max_reference,
    make_table,
    match,
    match_reference,
    refine,
    transform_points,
)
from ftnav.logs.slam import Edge, SlamConfig, optimize_pose_graph, run_slam
from ftnav.logs.synthetic import synthetic_log
from ftnav.logs.trajectory import read_tum, relations_error, trajectory_errors, write_tum


@pytest.fixture(scope="module")
def loop_log():
    return synthetic_log(n_scans=160, laps=2.0, odom_scale=1.02, odom_yaw_bias=0.01, seed=1)


def write_carmen(log, path: Path) -> None:
    """The synthetic log as a raw CARMEN file: odometry in FLASER, the truth in TRUEPOS."""
    lines = []
    for k in range(log.n_scans):
        r = np.where(np.isfinite(log.ranges_m[k]), log.ranges_m[k], 81.9)
        p, o = log.ref_pose[k], log.odom_pose[k]
        lines.append(f"TRUEPOS {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {o[0]:.6f} {o[1]:.6f} {o[2]:.6f} {k:.6f} h {k:.6f}")
        lines.append(f"FLASER {r.size} " + " ".join(f"{v:.4f}" for v in r)
                     + f" {o[0]:.6f} {o[1]:.6f} {o[2]:.6f} {o[0]:.6f} {o[1]:.6f} {o[2]:.6f} {0.5 * k:.6f} h {k:.6f}")
    path.write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------- metrics


def test_tum_roundtrip_one_line_per_scan(tmp_path: Path) -> None:
    t = np.array([0.0, 0.0, 0.0, 1.25])  # repeated stamps keep their lines
    p = np.array([[0, 0, 0.1], [1, 2, -3.0], [1, 2, 3.0], [5, 6, 0.0]])
    write_tum(tmp_path / "a.tum", t, p)
    assert len((tmp_path / "a.tum").read_text().splitlines()) == 4
    tt, pp = read_tum(tmp_path / "a.tum")
    np.testing.assert_allclose(tt, t)
    np.testing.assert_allclose(pp, p, atol=1e-8)


def test_evo_errors_rigid_offset_aligned_away() -> None:
    ref = np.column_stack([np.linspace(0, 10, 50), np.sin(np.linspace(0, 3, 50)), np.zeros(50)])
    moved = ref.copy()
    c, s = math.cos(0.3), math.sin(0.3)
    moved[:, 0], moved[:, 1] = c * ref[:, 0] - s * ref[:, 1] + 2, s * ref[:, 0] + c * ref[:, 1] - 1
    moved[:, 2] = ref[:, 2] + 0.3
    assert trajectory_errors(moved, ref, align=True)["ape_trans_rmse_m"] < 1e-6
    assert trajectory_errors(moved, ref, align=False)["ape_trans_rmse_m"] > 1.0


@settings(derandomize=True, max_examples=25, deadline=None)
@given(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.3, 0.3))
def test_relations_error_of_a_known_perturbation(dx: float, dy: float, dth: float) -> None:
    t = np.arange(6.0)
    P = np.column_stack([t, 0.5 * t, 0.1 * t])
    rel = np.column_stack([t[:-1], t[1:], relative(P[:-1], P[1:])])
    r0 = relations_error(t, P, rel)
    assert r0.trans_abs_mean_m < 1e-9 and r0.rot_abs_mean_deg < 1e-9
    rel2 = rel.copy()
    rel2[:, 2] += dx
    rel2[:, 3] += dy
    rel2[:, 4] += dth
    r = relations_error(t, P, rel2)
    # delta = ref^-1 est: its translation has the perturbation's length
    assert r.trans_abs_mean_m == pytest.approx(math.hypot(dx, dy), abs=1e-9)
    assert r.rot_abs_mean_deg == pytest.approx(abs(math.degrees(dth)), abs=1e-9)
    assert r.trans_sq_mean_m2 == pytest.approx(dx * dx + dy * dy, abs=1e-9)


# ----------------------------------------------------------------------------- matching


@settings(derandomize=True, max_examples=10, deadline=None)
@given(st.integers(1, 6), st.integers(2, 8))
def test_block_max_matches_reference(seed: int, f: int) -> None:
    a = np.random.default_rng(seed).random((13, 17)).astype(np.float32)
    np.testing.assert_array_equal(_block_max(a, f), block_max_reference(a, f))


def test_branch_and_bound_equals_exhaustive_search(loop_log) -> None:
    cfg = MatcherConfig(window_xy_m=0.2, window_yaw_rad=0.05)
    ref = loop_log.ref_pose
    world = np.vstack([transform_points(ref[k], loop_log.hit_points(k)) for k in range(0, 20, 4)])
    table = make_table(world, cfg)
    for k, off in [(3, (0.13, -0.07, 0.03)), (9, (-0.11, 0.04, -0.02))]:
        prior = ref[k] + np.asarray(off)
        a = match(table, loop_log.hit_points(k), prior, cfg)
        b = match_reference(table, loop_log.hit_points(k), prior, cfg)
        assert a.score == pytest.approx(b.score, abs=1e-9)
        q = refine(table, loop_log.hit_points(k), a.pose, cfg)
        assert np.hypot(*(q[:2] - ref[k, :2])) < 0.04 and abs(q[2] - ref[k, 2]) < 0.02


def test_pose_graph_closes_a_square() -> None:
    truth = np.array([[0, 0, 0], [1, 0, math.pi / 2], [1, 1, math.pi], [0, 1, -math.pi / 2]], float)
    z = [relative(truth[i], truth[(i + 1) % 4]) for i in range(4)]
    drift = truth.copy()
    drift[1:] += [[0.05, 0.02, 0.03], [0.1, 0.1, 0.06], [0.2, 0.1, 0.1]]
    edges = [Edge(i, i + 1, z[i], (0.01, 0.01), False) for i in range(3)] + [Edge(3, 0, z[3], (0.01, 0.01), True)]
    x = optimize_pose_graph(drift, edges)
    np.testing.assert_allclose(x[:, :2], truth[:, :2], atol=1e-6)


# --------------------------------------------------------------------- mapping, filter, slam


def test_map_localize_tracking(loop_log) -> None:
    m = build_map(loop_log, loop_log.ref_pose)
    g = m.to_ros_int8()
    assert (g.data == 100).sum() > 300 and (g.data == 0).sum() > 5000
    res = localize(loop_log, g, LocalizeConfig(), np.random.default_rng(0))
    e = np.hypot(*(res.poses[:, :2] - loop_log.ref_pose[:, :2]).T)
    assert np.sqrt(np.mean(e ** 2)) < 0.05 and e.max() < 0.2
    odo = np.hypot(*(loop_log.odom_pose[:, :2] - loop_log.ref_pose[:, :2]).T)
    assert odo.max() > 1.0  # the odometry alone drifts by metres


def test_global_localization_converges(loop_log) -> None:
    g = build_map(loop_log, loop_log.ref_pose).to_ros_int8()
    cfg = LocalizeConfig()
    res = localize(loop_log.subset(slice(0, 60)), g, cfg, np.random.default_rng(3), global_start=True)
    e = np.hypot(*(res.poses[-10:, :2] - loop_log.ref_pose[50:60, :2]).T)
    assert e.max() < 0.2
    assert res.n_particles[-1] < cfg.n_global  # KLD shrank the set from n_global


def test_kld_count_grows_with_spread() -> None:
    rng = np.random.default_rng(0)
    a = kld_count(rng.normal(0, 0.1, (1000, 3)), 0.01, 0.99, 50, 100000)
    b = kld_count(rng.normal(0, 3.0, (1000, 3)), 0.01, 0.99, 50, 100000)
    assert a < b


def test_slam_loop_closure_beats_scan_matching(loop_log) -> None:
    sm = run_slam(loop_log, replace(SlamConfig(), loop_closure=False))
    full = run_slam(loop_log, SlamConfig())
    e_odo = trajectory_errors(loop_log.odom_pose, loop_log.ref_pose)["ape_trans_rmse_m"]
    e_sm = trajectory_errors(sm.poses, loop_log.ref_pose)["ape_trans_rmse_m"]
    e_full = trajectory_errors(full.poses, loop_log.ref_pose)["ape_trans_rmse_m"]
    assert full.stats["n_loop_closures"] > 0
    assert e_full < e_sm < e_odo
    assert sm.poses.shape == (loop_log.n_scans, 3)


# -------------------------------------------------------------------------------- faults


def _straight_ticks(n: int = 200):
    """Ticks of a robot driving a gentle S, its exact keyframe poses and times."""
    per_tick = 2 * math.pi * BREEZY_ROBOT["wheel_radius_m"] / BREEZY_ROBOT["ticks_per_rev"]
    k = np.arange(n)
    vl = 0.3 + 0.05 * np.sin(k / 15)
    vr = 0.3 - 0.05 * np.sin(k / 15)
    t_s = 0.1 * k
    ticks = np.column_stack([np.concatenate([[0], np.cumsum(vl[1:] * 0.1 / per_tick)]),
                             np.concatenate([[0], np.cumsum(vr[1:] * 0.1 / per_tick)])]).round().astype(np.int64)
    truth = ticks_to_odometry(ticks, BREEZY_ROBOT)
    kf = np.arange(0, n, 4)
    noisy = truth[kf] + np.random.default_rng(0).normal(0, [0.003, 0.003, 0.002], (kf.size, 3))
    return ticks, t_s, kf, noisy


def test_gain_fault_detected_and_isolated() -> None:
    ticks, t_s, kf, kp = _straight_ticks()
    cfg = FaultConfig()
    cal = calibrate(wheel_statistics(ticks, t_s, kf, kp, BREEZY_ROBOT, cfg.window), cfg)
    alarm, _ = detect(wheel_statistics(ticks, t_s, kf, kp, BREEZY_ROBOT, cfg.window), cal)
    assert not alarm.any()
    for wheel in ("left", "right"):
        bad = inject_fault(ticks, "gain", wheel, 0.1, 100)
        a, iso = detect(wheel_statistics(bad, t_s, kf, kp, BREEZY_ROBOT, cfg.window), cal)
        assert a.any() and iso[int(np.nonzero(a)[0][0])] == wheel


# ---------------------------------------------------------------------------------- CLI


def test_cli_map_localize_slam_eval(tmp_path: Path, capsys) -> None:
    log = synthetic_log(n_scans=80, laps=1.0, seed=2)
    src = tmp_path / "syn.log"
    write_carmen(log, src)
    rl = read_log(src)
    assert rl.ref_source == "TRUEPOS" and rl.n_scans == 80
    assert main(["logs", "info", str(src), "--no-progress"]) == 0
    assert "TRUEPOS" in capsys.readouterr().out
    assert main(["logs", "map", str(src), "--poses", "ref", "--out", str(tmp_path / "m"), "--no-progress"]) == 0
    for f in ("map.yaml", "map.pgm", "map.png", "poses.tum", "metrics.json"):
        assert (tmp_path / "m" / f).exists()
    assert main(["logs", "localize", str(src), "--map", str(tmp_path / "m" / "map.yaml"), "--out",
                 str(tmp_path / "l"), "--start", ",".join(f"{v}" for v in log.ref_pose[0]), "--no-progress"]) == 0
    met = json.loads((tmp_path / "l" / "metrics.json").read_text())
    assert met["ape_trans_rmse_m"] < 0.05 and met["lost_track"] is False
    t, p = read_tum(tmp_path / "l" / "poses.tum")
    assert p.shape == (80, 3)
    np.testing.assert_allclose(t, 0.5 * np.arange(80))
    assert main(["logs", "slam", str(src), "--out", str(tmp_path / "s"), "--no-progress"]) == 0
    met = json.loads((tmp_path / "s" / "metrics.json").read_text())
    assert met["ape_trans_rmse_m"] < met["odometry_ape_trans_rmse_m"]
    rel = tmp_path / "rel.txt"
    P = log.ref_pose
    rows = [f"{0.5 * i} {0.5 * (i + 5)} " + " ".join(f"{v}" for v in (*relative(P[i], P[i + 5])[:2], 0, 0, 0,
                                                                          relative(P[i], P[i + 5])[2]))
            for i in range(0, 70, 7)]
    rel.write_text("\n".join(rows) + "\n")
    capsys.readouterr()
    assert main(["logs", "eval", str(tmp_path / "l" / "poses.tum"), "--relations", str(rel)]) == 0
    assert "relations: 10 used" in capsys.readouterr().out


def test_cli_eval_bad_tum(tmp_path: Path, capsys) -> None:
    p = tmp_path / "bad.tum"
    p.write_text("0 1 2 3\n")
    assert main(["logs", "eval", str(p), "--relations", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"ftnav: error: {p}: line 1: TUM: expected 8 fields, got 4"
