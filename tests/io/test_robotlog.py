"""Robot log readers: CARMEN, BreezySLAM, ROS 2 bags; malformed files give one-line errors."""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ftnav.cli import main
from ftnav.io.robotlog import (
    BREEZY_ROBOT,
    LogFormatError,
    carmen_beam_angles,
    compose,
    read_breezyslam,
    read_carmen,
    read_log,
    relative,
    ticks_to_odometry,
)

SHARED = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "reallogs"
SHARED = SHARED if SHARED.exists() else Path("/work/shared/data/reallogs")
needs_shared = pytest.mark.skipif(not SHARED.exists(), reason="../shared/data/reallogs is absent (real logs)")


def _flaser(ranges, pose, odom, t, name="FLASER"):
    r = " ".join(f"{x:g}" for x in ranges)
    return (f"{name} {len(ranges)} {r} {pose[0]:g} {pose[1]:g} {pose[2]:g} {odom[0]:g} {odom[1]:g} "
            f"{odom[2]:g} {t:.6f} host {t:.6f}\n")


def _odom(p, t):
    return f"ODOM {p[0]:g} {p[1]:g} {p[2]:g} 0 0 0 {t:.6f} host {t:.6f}\n"


def raw_log(n=6) -> str:
    """A raw CARMEN log: odometry in the laser messages' odom fields, ODOM lines in between."""
    lines = ["# message formats\n", "PARAM robot_front_laser_max 81.9 host 0\n"]
    for k in range(n):
        p = (0.1 * k, 0.0, 0.05 * k)
        lines.append(_odom(p, k - 0.5))
        lines.append(_flaser([1.0, 2.0, 81.9, 3.0, 1.5], p, p, k))
    return "".join(lines)


def corrected_log(n=6) -> tuple[str, np.ndarray, np.ndarray]:
    """A corrected log in the Radish layout: the ODOM stream restarts at each scan's pose."""
    corr = np.array([[0.5 * k, 0.1 * k, 0.02 * k] for k in range(n)])
    true_inc = relative(corr[:-1], corr[1:])
    odom_inc = true_inc * [1.1, 1.0, 1.0]  # the raw odometry overestimates by 10 %
    lines = []
    for k in range(n):
        if k > 0:
            mid = compose(corr[k - 1], 0.5 * odom_inc[k - 1])
            end = compose(corr[k - 1], odom_inc[k - 1])
            lines.append(_odom(mid, k - 0.5))
            lines.append(_odom(end, k))
        lines.append(_flaser([1.0, 2.0, 3.0], corr[k], corr[k], k))
        lines.append(_odom(corr[k], 0.0))  # the restart
        lines.append("NEFF 10\n")
    return "".join(lines), corr, odom_inc


def test_raw_carmen_odometry_from_laser_fields(tmp_path: Path) -> None:
    p = tmp_path / "raw.log"
    p.write_text(raw_log())
    log = read_carmen(p)
    assert log.n_scans == 6 and log.laser.n_beams == 5
    assert log.odom_source == "laser odom fields" and log.ref_pose is None
    assert log.laser.range_max_m == pytest.approx(81.9)
    assert log.no_return[:, 2].all() and not log.no_return[:, [0, 1, 3, 4]].any()
    np.testing.assert_allclose(log.odom_pose[-1], [0.5, 0.0, 0.25], atol=1e-9)
    assert log.counts["ODOM"] == 6 and log.counts["FLASER"] == 6
    np.testing.assert_allclose(log.t_s, np.arange(6.0))


def test_corrected_carmen_increments_from_restarted_odom(tmp_path: Path) -> None:
    text, corr, odom_inc = corrected_log()
    p = tmp_path / "c.log.gz"
    with gzip.open(p, "wt") as f:
        f.write(text)
    log = read_log(p)
    assert log.odom_source.startswith("ODOM (restarts")
    np.testing.assert_allclose(log.ref_pose, corr)
    inc = relative(log.odom_pose[:-1], log.odom_pose[1:])
    np.testing.assert_allclose(inc, odom_inc, atol=1e-5)
    assert log.odom_valid.all()


def test_corrected_carmen_missing_increment(tmp_path: Path) -> None:
    """Between two scans only the restart line: the increment is not measured."""
    text = (_flaser([1, 2, 3], (0, 0, 0), (0, 0, 0), 0) + _odom((0, 0, 0), 0)
            + _flaser([1, 2, 3], (1, 0, 0), (1, 0, 0), 0) + _odom((1, 0, 0), 0)
            + _odom((1.5, 0, 0), 0) + _flaser([1, 2, 3], (2, 0, 0), (2, 0, 0), 0) + _odom((2, 0, 0), 0))
    p = tmp_path / "m.log"
    p.write_text(text)
    log = read_carmen(p)
    assert log.odom_valid.tolist() == [True, False, True]
    assert log.duration_s == 0.0


def test_robotlaser_and_truepos(tmp_path: Path) -> None:
    rng = " ".join(["2.0"] * 4)
    rl = (f"ROBOTLASER1 0 -1.0 2.0 0.5 30.0 0.01 0 4 {rng} 0 "
          "1.1 2.0 0.5 1.0 2.0 0.5 0 0 0.5 0.5 0 12.5 host 12.5\n")
    p = tmp_path / "r.clf"
    p.write_text("TRUEPOS 5 6 0.1 1 2 0.5 12.4 host 12.4\n" + rl + rl.replace("12.5", "13.5"))
    log = read_carmen(p)
    np.testing.assert_allclose(log.laser.angles_rad, [-1.0, -1 / 3, 1 / 3, 1.0])
    np.testing.assert_allclose(log.laser.mount, [0.1 * math.cos(0.5), -0.1 * math.sin(0.5), 0.0], atol=1e-12)
    assert log.ref_source == "TRUEPOS"
    np.testing.assert_allclose(log.ref_pose[0], [5, 6, 0.1])
    np.testing.assert_allclose(log.t_s, [12.5, 13.5])


def test_beam_angle_conventions() -> None:
    assert carmen_beam_angles(361)[-1] == pytest.approx(math.pi / 2)
    assert carmen_beam_angles(360)[-1] == pytest.approx(math.pi / 2 - math.pi / 360)
    np.testing.assert_allclose(carmen_beam_angles(3, -0.5, 1.0), [-0.5, 0.0, 0.5])


def test_rlaser_mount_points_backwards(tmp_path: Path) -> None:
    p = tmp_path / "r.log"
    p.write_text(_flaser([1.0, 1.0, 1.0], (0, 0, 0), (0, 0, 0), 0, name="RLASER"))
    log = read_carmen(p)
    pts = log.hit_points(0)
    assert np.all(pts[:, 0] <= 1e-9) and log.laser.mount[2] == pytest.approx(math.pi)


def breezy_rows(n: int, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n):
        r = rng.integers(300, 3000, 682)
        r[rng.random(682) < 0.3] = 0
        rows.append(" ".join(map(str, [k * 100000, 0, 40 * k, 44 * k] + [0] * 20 + r.tolist() + [0])))
    return "\n".join(rows) + "\n"


def test_breezyslam(tmp_path: Path) -> None:
    p = tmp_path / "e.dat"
    p.write_text(breezy_rows(5))
    log = read_breezyslam(p)
    assert log.n_scans == 5 and log.laser.n_beams == 682
    assert log.ticks[-1].tolist() == [160, 176]
    assert log.laser.mount[0] == pytest.approx(0.145)
    assert log.laser.fov_rad == pytest.approx(math.radians(240))
    assert np.array_equal(np.isnan(log.ranges_m), log.no_return)
    np.testing.assert_allclose(log.odom_pose, ticks_to_odometry(log.ticks, BREEZY_ROBOT))
    assert log.odom_pose[-1, 2] > 0  # the right wheel turned more: a left turn


def test_ticks_to_odometry_turns_in_place() -> None:
    per_rev = BREEZY_ROBOT["ticks_per_rev"]
    circ = 2 * math.pi * BREEZY_ROBOT["wheel_radius_m"]
    # each wheel travels a quarter of the axle circle: pi * b / 4, opposite directions
    t = round(math.pi * BREEZY_ROBOT["wheel_base_m"] / 4 / circ * per_rev)
    o = ticks_to_odometry(np.array([[0, 0], [-t, t]]), BREEZY_ROBOT)
    assert abs(o[1, 0]) < 1e-9 and o[1, 2] == pytest.approx(math.pi / 2, abs=2e-3)


# ----------------------------------------------------------------------------- bad input


def _cli_error(capsys, path: Path, *extra: str) -> str:
    rc = main(["logs", "info", str(path), "--no-progress", *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2, err
    assert len(err) == 1 and err[0].startswith("ftnav: error: "), err
    return err[0]


def test_bad_line_strict_and_lenient(tmp_path: Path, capsys) -> None:
    text = raw_log(4).splitlines(keepends=True)
    text[3] = "FLASER 5 1.0 2.0 abc 3.0\n"
    p = tmp_path / "bad.log"
    p.write_text("".join(text))
    msg = _cli_error(capsys, p)
    assert f"{p}: line 4: FLASER" in msg
    log = read_carmen(p, strict=False)
    assert log.n_bad_lines == 1 and log.n_scans == 3
    assert main(["logs", "info", str(p), "--lenient", "--no-progress"]) == 0


def test_truncated_gzip(tmp_path: Path, capsys) -> None:
    raw = gzip.compress(raw_log(40).encode())
    p = tmp_path / "t.log.gz"
    p.write_bytes(raw[: len(raw) // 2])
    msg = _cli_error(capsys, p)
    assert "truncated or corrupt" in msg and ": line " in msg


def test_missing_file_and_empty(tmp_path: Path, capsys) -> None:
    assert "no such file" in _cli_error(capsys, tmp_path / "nope.log")
    e = tmp_path / "empty.log"
    e.write_text("# nothing\n")
    assert "no laser scan" in _cli_error(capsys, e)
    d = tmp_path / "short.dat"
    d.write_text("1 2 3\n")
    assert "line 1" in _cli_error(capsys, d)


@settings(derandomize=True, max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_carmen_never_tracebacks(tmp_path: Path, data) -> None:
    text = raw_log(5)
    b = bytearray(text.encode())
    for _ in range(data.draw(st.integers(1, 8))):
        i = data.draw(st.integers(0, len(b) - 1))
        b[i] = data.draw(st.sampled_from(list(b"x -.e9\n\x00\xff")))
    cut = data.draw(st.integers(1, len(b)))
    gz = data.draw(st.booleans())
    p = tmp_path / ("f.log.gz" if gz else "f.log")
    payload = bytes(b[:cut])
    p.write_bytes(gzip.compress(payload)[: data.draw(st.integers(10, 400))] if gz else payload)
    try:
        log = read_log(p)
    except LogFormatError as e:
        s = str(e)
        assert "\n" not in s and s.startswith(str(p))
    else:
        assert log.n_scans >= 1 and log.ranges_m.shape[1] == log.laser.n_beams


@settings(derandomize=True, max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(1, 20000), flip=st.integers(0, 20000))
def test_fuzzed_breezyslam_never_tracebacks(tmp_path: Path, cut: int, flip: int) -> None:
    b = bytearray(breezy_rows(3).encode())
    b[flip % len(b)] = ord("q")
    p = tmp_path / "f.dat"
    p.write_bytes(bytes(b[: cut % len(b) + 1]))
    try:
        log = read_log(p)
    except LogFormatError as e:
        assert "\n" not in str(e)
    else:
        assert log.n_scans >= 1


# ------------------------------------------------------------------------------ ROS 2 bags


def test_ftnav_mcap_roundtrip(tmp_path: Path) -> None:
    pytest.importorskip("mcap_ros2")
    pytest.importorskip("rosbags")
    from ftnav.io.mcap_log import write_mcap
    from ftnav.scenario import load_scenario
    from ftnav.sim.factory import make_navigator
    from ftnav.sim.loop import run

    sc = load_scenario("default").with_overrides(time_limit_s=2.0)
    res = run(sc, navigator=make_navigator("goto"), seed=3)
    path = tmp_path / "run.mcap"
    write_mcap(res, path)
    log = read_log(path)
    k = res.log.n_steps
    assert log.format == "rosbag" and log.n_scans == k
    assert log.ref_pose is not None and log.odom_pose is not None
    np.testing.assert_allclose(log.ref_pose[-1, :2], res.log["pose_true"][-1, :2], atol=1e-6)
    np.testing.assert_allclose(log.odom_pose[-1, :2], res.log["pose_odom"][-1, :2], atol=1e-6)
    np.testing.assert_allclose(log.laser.mount[0], res.log.metadata.get("laser_mount_x_m", log.laser.mount[0]))


def test_corrupt_mcap(tmp_path: Path, capsys) -> None:
    p = tmp_path / "bad.mcap"
    p.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 50)
    msg = _cli_error(capsys, p)
    assert str(p) in msg


def test_sqlite_bag(tmp_path: Path) -> None:
    """A rosbag2 sqlite3 bag written with rosbags' own writer."""
    rb = pytest.importorskip("rosbags.rosbag2")
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    LaserScan = ts.types["sensor_msgs/msg/LaserScan"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Odometry = ts.types["nav_msgs/msg/Odometry"]
    g = ts.types["geometry_msgs/msg/PoseWithCovariance"]
    tw = ts.types["geometry_msgs/msg/TwistWithCovariance"]
    Pose = ts.types["geometry_msgs/msg/Pose"]
    Point = ts.types["geometry_msgs/msg/Point"]
    Quat = ts.types["geometry_msgs/msg/Quaternion"]
    Twist = ts.types["geometry_msgs/msg/Twist"]
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    out = tmp_path / "bag"
    with rb.Writer(out, version=8, storage_plugin=rb.StoragePlugin.SQLITE3) as w:
        cs = w.add_connection("/scan", LaserScan.__msgtype__, typestore=ts)
        co = w.add_connection("/odom", Odometry.__msgtype__, typestore=ts)
        for k in range(3):
            t = Time(sec=10 + k, nanosec=0)
            od = Odometry(header=Header(stamp=t, frame_id="odom"), child_frame_id="base_link",
                          pose=g(pose=Pose(position=Point(x=0.1 * k, y=0.0, z=0.0),
                                           orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=np.zeros(36)),
                          twist=tw(twist=Twist(linear=V3(x=0.0, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0)),
                                   covariance=np.zeros(36)))
            w.write(co, (10 + k) * 10**9 - 1, ts.serialize_cdr(od, Odometry.__msgtype__))
            sc = LaserScan(header=Header(stamp=t, frame_id="laser"), angle_min=-1.0, angle_max=1.0,
                           angle_increment=1.0, time_increment=0.0, scan_time=0.1, range_min=0.1,
                           range_max=5.0, ranges=np.array([1.0, np.inf, 2.0], dtype=np.float32),
                           intensities=np.zeros(3, dtype=np.float32))
            w.write(cs, (10 + k) * 10**9, ts.serialize_cdr(sc, LaserScan.__msgtype__))
    log = read_log(out)
    assert log.n_scans == 3 and log.odom_source == "/odom"
    np.testing.assert_allclose(log.t_s, [10, 11, 12])
    np.testing.assert_allclose(log.odom_pose[:, 0], [0.0, 0.1, 0.2])
    assert log.no_return[:, 1].all()
    np.testing.assert_allclose(log.laser.angles_rad, [-1, 0, 1])


# --------------------------------------------------------------------------- shared logs


@needs_shared
@pytest.mark.parametrize("name, n_scans, n_beams", [("intel", 910, 180), ("aces", 440, 180),
                                                    ("freiburg-079", 4791, 360), ("orebro", 237, 181)])
def test_shared_carmen(name: str, n_scans: int, n_beams: int) -> None:
    log = read_log(SHARED / "radish" / f"{name}-corrected.log.gz")
    assert log.n_scans == n_scans and log.laser.n_beams == n_beams
    assert log.odom_source.startswith("ODOM (restarts") and log.ref_pose is not None
    assert log.n_bad_lines == 0


@needs_shared
def test_shared_breezyslam() -> None:
    log = read_log(SHARED / "breezyslam" / "exp1.dat")
    assert log.n_scans == 756 and log.duration_s == pytest.approx(74.6, abs=0.1)
    path = float(np.sum(np.hypot(*np.diff(log.odom_pose[:, :2], axis=0).T)))
    assert 40 < path < 52  # about 46 m driven
