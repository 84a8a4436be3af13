"""MCAP run logs, read back with the independent ``rosbags`` reader."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
rosbags_hl = pytest.importorskip("rosbags.highlevel")

from ftnav.errors import InputError  # noqa: E402
from ftnav.io import MissingExtraError  # noqa: E402
from ftnav.io.mcap_log import map_to_odom, world_occupancy, write_mcap  # noqa: E402
from ftnav.io.ros2_msgdefs import MSGDEFS, full_name, msgdef_text  # noqa: E402
from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.factory import make_navigator  # noqa: E402
from ftnav.sim.log import RunLog  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

PER_STEP = ("/scan", "/odom", "/tf", "/ground_truth", "/pose_estimate", "/cmd_vel")


def read_back(path: Path) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log_time_ns, message)] with rosbags (schemas from the file itself)."""
    out: dict[str, list[tuple[int, object]]] = {}
    with rosbags_hl.AnyReader([path]) as rd:
        types = {c.topic: c.msgtype for c in rd.connections}
        for con, ts, raw in rd.messages():
            out.setdefault(con.topic, []).append((ts, rd.deserialize(raw, con.msgtype)))
    out["__types__"] = types  # type: ignore[assignment]
    return out


@pytest.fixture(scope="module")
def real_run(tmp_path_factory: pytest.TempPathFactory):
    sc = load_scenario("default").with_overrides(time_limit_s=2.0)
    res = run(sc, navigator=make_navigator("goto"), seed=3)
    path = tmp_path_factory.mktemp("mcap") / "run.mcap"
    counts = write_mcap(res, path, start_time_ns=1_700_000_000_000_000_000)
    return res, path, counts, read_back(path)


def test_topics_types_and_counts(real_run) -> None:
    res, path, counts, msgs = real_run
    k = res.log.n_steps
    types = msgs["__types__"]
    assert types["/map"] == "nav_msgs/msg/OccupancyGrid"
    assert types["/scan"] == "sensor_msgs/msg/LaserScan"
    assert types["/odom"] == "nav_msgs/msg/Odometry"
    assert types["/tf"] == types["/tf_static"] == "tf2_msgs/msg/TFMessage"
    assert types["/cmd_vel"] == "geometry_msgs/msg/Twist"
    assert types["/ground_truth"] == "geometry_msgs/msg/PoseStamped"
    assert types["/ftnav/wheel_meas_mps"] == "std_msgs/msg/Float64MultiArray"
    assert types["/ftnav/min_clearance_m"] == "std_msgs/msg/Float64"
    assert types["/ftnav/mode"] == "std_msgs/msg/String"
    for topic in PER_STEP:
        assert len(msgs[topic]) == k == counts[topic], topic
    assert len(msgs["/map"]) == len(msgs["/tf_static"]) == 1
    import os

    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # as open() would, not mkstemp's 0600
    assert "/plan" not in types and "/robot_map" not in types  # absent from this log


def test_timestamps_follow_log(real_run) -> None:
    res, _, _, msgs = real_run
    want = 1_700_000_000_000_000_000 + np.round(res.log["t_s"] * 1e9).astype(np.int64)
    for topic in ("/scan", "/ground_truth", "/odom"):
        got = np.array([ts for ts, _ in msgs[topic]])
        np.testing.assert_array_equal(got, want)
        hdr = np.array(
            [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs[topic]]
        )
        np.testing.assert_array_equal(hdr, want)


def test_values_match_log(real_run) -> None:
    res, _, _, msgs = real_run
    log = res.log
    gt = np.array(
        [
            [
                m.pose.position.x,
                m.pose.position.y,
                2 * math.atan2(m.pose.orientation.z, m.pose.orientation.w),
            ]
            for _, m in msgs["/ground_truth"]
        ]
    )
    np.testing.assert_allclose(gt[:, :2], log["pose_true"][:, :2], atol=1e-12)
    np.testing.assert_allclose(
        np.angle(np.exp(1j * (gt[:, 2] - log["pose_true"][:, 2]))), 0.0, atol=1e-9
    )
    odom = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in msgs["/odom"]])
    np.testing.assert_allclose(odom, log["pose_odom"][:, :2], atol=1e-12)
    # scan: float32 ranges, no-return beams as +inf, geometry from the laser metadata
    meta = log.metadata["laser"]
    rmax = meta["range_max_m"]
    for k in (0, log.n_steps // 2, log.n_steps - 1):
        scan = msgs["/scan"][k][1]
        want = np.where(log["laser_ranges_m"][k] >= rmax, np.inf, log["laser_ranges_m"][k]).astype(
            np.float32
        )
        np.testing.assert_array_equal(np.asarray(scan.ranges), want)
        assert scan.header.frame_id == "laser"
    scan = msgs["/scan"][0][1]
    ang = np.asarray(meta["angles_rad"])
    n = len(scan.ranges)
    got_angles = scan.angle_min + np.arange(n) * scan.angle_increment
    np.testing.assert_allclose(got_angles, ang, atol=1e-5)
    assert scan.angle_max == pytest.approx(ang[-1], abs=1e-6)
    cmd = np.array([[m.linear.x, m.angular.z] for _, m in msgs["/cmd_vel"]])
    np.testing.assert_allclose(cmd, np.column_stack([log["cmd_v_mps"], log["cmd_w_radps"]]))
    # static tf: the laser mount
    (tf,) = msgs["/tf_static"][0][1].transforms
    assert (tf.header.frame_id, tf.child_frame_id) == ("base_link", "laser")
    assert tf.transform.translation.x == pytest.approx(meta["mount_x_m"])


def _se2(t) -> np.ndarray:
    yaw = 2 * math.atan2(t.rotation.z, t.rotation.w)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, t.translation.x], [s, c, t.translation.y], [0, 0, 1]])


def test_tf_chain_gives_true_pose(real_run) -> None:
    res, _, _, msgs = real_run
    for k, (_, m) in enumerate(msgs["/tf"]):
        frames = {(t.header.frame_id, t.child_frame_id): t.transform for t in m.transforms}
        assert set(frames) == {("map", "odom"), ("odom", "base_link")}
        chain = _se2(frames[("map", "odom")]) @ _se2(frames[("odom", "base_link")])
        np.testing.assert_allclose(chain[:2, 2], res.log["pose_true"][k, :2], atol=1e-9)


def test_map_is_the_true_world(real_run) -> None:
    res, _, _, msgs = real_run
    grid = msgs["/map"][0][1]
    w, h, r = grid.info.width, grid.info.height, grid.info.resolution
    data = np.asarray(grid.data).reshape(h, w)  # row 0 = bottom (ROS convention)
    ox, oy = grid.info.origin.position.x, grid.info.origin.position.y

    def cell(x: float, y: float) -> int:
        return int(data[int((y - oy) / r), int((x - ox) / r)])

    assert cell(1.0, 0.1) == 100  # centre of the first circle obstacle
    assert cell(0.0, 0.0) == 0  # the start
    assert cell(-0.58, 0.0) == 100  # the left wall (x = -0.6)
    assert set(np.unique(data)) <= {0, 100}


def test_channels_carry_ros2_qos(real_run) -> None:
    from mcap.reader import make_reader

    _, path, _, _ = real_run
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chans = {c.topic: c for c in summary.channels.values()}
    for topic, c in chans.items():
        assert "offered_qos_profiles" in c.metadata, topic
    assert "durability: 1" in chans["/map"].metadata["offered_qos_profiles"]  # transient local
    assert "durability: 2" in chans["/scan"].metadata["offered_qos_profiles"]  # volatile


def test_map_to_odom_inverts_odometry() -> None:
    rng = np.random.default_rng(0)
    true = rng.uniform(-3, 3, (50, 3))
    odom = rng.uniform(-3, 3, (50, 3))
    t = map_to_odom(true, odom)
    c, s = np.cos(t[:, 2]), np.sin(t[:, 2])
    x = t[:, 0] + c * odom[:, 0] - s * odom[:, 1]
    y = t[:, 1] + s * odom[:, 0] + c * odom[:, 1]
    np.testing.assert_allclose(np.column_stack([x, y]), true[:, :2], atol=1e-12)


def _synthetic_log(k: int = 6) -> RunLog:
    t = np.arange(k) * 0.1
    pose = np.column_stack([0.1 * np.arange(k), np.zeros(k), np.linspace(0, 0.5, k)])
    maps = np.full((2, 4, 5), -1, dtype=np.int8)
    maps[0, 0, :] = 0
    maps[1, 0, :] = 100  # bottom row occupied in the second map
    occ = np.zeros((k - 1, 20), dtype=bool)  # telemetry one row short (no final sample)
    occ[:, 3] = True
    arrays = {
        "t_s": t,
        "pose_true": pose,
        "pose_odom": pose + [0.01, 0.0, 0.0],
        "pose_est": pose,
        "cmd_v_mps": np.full(k, 0.2),
        "cmd_w_radps": np.zeros(k),
        "mode": np.array(["track"] * k),
        "maps_t_s": np.array([0.0, 0.3]),
        "maps": maps,
        "plans_t_s": np.array([0.1]),
        "plans/0": np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
        "tel/diag/residual": np.arange(3 * k, dtype=float).reshape(k, 3),
        "tel/diag/threshold": np.ones((k, 3)),
        "tel/diag/theta_hat": np.zeros((k, 2)),
        "tel/diag/alarm": np.array([False] * 3 + [True] * (k - 3)),
        "tel/nav/occupied": occ,
        "tel/nav/gamma_desired_rad": np.linspace(-0.3, 0.3, k - 1),
        "tel/nav/mode": np.array(["gap"] * (k - 1)),
    }
    meta = {
        "goal_xy_m": [1.0, 1.0],
        "control_dt_s": 0.1,
        "robot": {"wheel_base_m": 0.3},
        "map_grid": {"resolution_m": 0.25, "origin_xy_m": [-0.5, -0.5]},
        "start_time_ns": 5 * 10**9,
    }
    return RunLog(arrays, meta)


def test_synthetic_histories_and_signals(tmp_path: Path) -> None:
    log = _synthetic_log()
    p = tmp_path / "syn.mcap"
    counts = write_mcap(log, p)
    msgs = read_back(p)
    types = msgs["__types__"]
    assert "/map" not in types and "/scan" not in types  # no world, no laser in this log
    # robot map history: M messages at maps_t_s, data row 0 = bottom
    rm = msgs["/robot_map"]
    assert counts["/robot_map"] == len(rm) == 2
    assert [ts for ts, _ in rm] == [5 * 10**9, 5 * 10**9 + 300_000_000]
    g = rm[1][1]
    assert (g.info.width, g.info.height, g.info.resolution) == (5, 4, 0.25)
    assert (g.info.origin.position.x, g.info.origin.position.y) == (-0.5, -0.5)
    np.testing.assert_array_equal(np.asarray(g.data).reshape(4, 5), log["maps"][1])
    # plan
    ((ts, plan),) = msgs["/plan"]
    assert ts == 5 * 10**9 + 100_000_000
    xy = np.array([[q.pose.position.x, q.pose.position.y] for q in plan.poses])
    np.testing.assert_array_equal(xy, log["plans/0"])
    # diagnosis signals
    res = np.array([m.data for _, m in msgs["/ftnav/diag/residual"]])
    np.testing.assert_array_equal(res, log["tel/diag/residual"])
    assert types["/ftnav/diag/alarm"] == "std_msgs/msg/Float64"
    np.testing.assert_array_equal(
        [m.data for _, m in msgs["/ftnav/diag/alarm"]], [0, 0, 0, 1, 1, 1]
    )
    assert msgs["/ftnav/diag/theta_hat"][0][1].layout.dim[0].label == "theta_hat"
    # gap-navigator internals, one row short: aligned from the first step
    occ = msgs["/ftnav/nav/occupied"]
    assert len(occ) == 5
    assert [ts for ts, _ in occ] == [5 * 10**9 + k * 100_000_000 for k in range(5)]
    assert np.asarray(occ[0][1].data)[3] == 1.0
    assert msgs["/ftnav/nav/mode"][0][1].data == "gap"
    np.testing.assert_allclose(
        [m.data for _, m in msgs["/ftnav/nav/gamma_desired_rad"]], log["tel/nav/gamma_desired_rad"]
    )
    # the whole file is in time order
    with rosbags_hl.AnyReader([p]) as rd:
        times = [ts for _, ts, _ in rd.messages()]
    assert times == sorted(times)


def test_maps_without_grid_metadata_is_an_error(tmp_path: Path) -> None:
    log = _synthetic_log()
    del log.metadata["map_grid"]
    p = tmp_path / "bad.mcap"
    with pytest.raises(InputError, match="map_grid"):
        write_mcap(log, p)
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_missing_mcap_gives_install_hint(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "mcap_ros2.writer", None)
    with pytest.raises(MissingExtraError, match=r"pip install ftnav\[mcap\]"):
        write_mcap(_synthetic_log(), tmp_path / "x.mcap")


@pytest.mark.parametrize("name", sorted(MSGDEFS))
def test_msgdefs_match_ros2_humble(name: str) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ref = get_typestore(Stores.ROS2_HUMBLE).fielddefs
    parsed = get_types_from_msg(msgdef_text(name), full_name(name))
    for typ, (_, fields) in parsed.items():
        assert fields == ref[typ][1], typ


def test_world_occupancy_marks_thin_walls() -> None:
    from ftnav.world.shapes import Wall
    from ftnav.world.world import World

    b = (0.0, 1.0, 0.0, 1.0)
    g = world_occupancy(World([Wall((0.0, 0.52), (1.0, 0.52))], bounds_m=b), 0.1)
    assert g.origin_xy_m == (-0.1, -0.1) and g.data.shape == (12, 12)  # one cell of margin
    rows = np.flatnonzero((g.data == 100).any(axis=1))
    assert rows.tolist() == [6]  # the cell row [0.5, 0.6) holds y = 0.52
    assert (g.data[6, 1:11] == 100).all()
    # a wall on a cell edge marks both sides
    g = world_occupancy(World([Wall((0.0, 0.5), (1.0, 0.5))], bounds_m=b), 0.1)
    assert np.flatnonzero((g.data == 100).any(axis=1)).tolist() == [5, 6]
