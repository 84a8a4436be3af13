"""MCAP: the footprint as geometry_msgs/PolygonStamped on /footprint, read back with rosbags."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mcap_ros2")
rosbags_hl = pytest.importorskip("rosbags.highlevel")

from ftnav.io.mcap_log import write_mcap  # noqa: E402
from ftnav.scenario import scenario_from_dict  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


def _footprints(path) -> tuple[str, list[np.ndarray], list[str]]:
    polys, frames, typ = [], [], ""
    with rosbags_hl.AnyReader([path]) as rd:
        cons = [c for c in rd.connections if c.topic == "/footprint"]
        typ = cons[0].msgtype
        for con, _, raw in rd.messages(connections=cons):
            msg = rd.deserialize(raw, con.msgtype)
            frames.append(msg.header.frame_id)
            polys.append(np.array([[p.x, p.y, p.z] for p in msg.polygon.points]))
    return typ, polys, frames


@pytest.mark.parametrize("robot", [{"preset": "jackal"}, {"preset": "paper"}])
def test_footprint_topic_follows_the_true_pose(tmp_path, robot) -> None:
    sc = scenario_from_dict({
        "name": "fp", "robot": robot, "world": {"bounds": [-1, 3, -1, 2]},
        "start": {"x_m": 0, "y_m": 0, "theta_deg": 30},
        "goal": {"x_m": 2, "y_m": 1}, "time_limit_s": 1.0, "navigator": {"name": "goto"},
    })
    res = run(sc, seed=0)
    path = tmp_path / "run.mcap"
    counts = write_mcap(res, path)
    typ, polys, frames = _footprints(path)
    assert typ == "geometry_msgs/msg/PolygonStamped"
    assert counts["/footprint"] == len(polys) == res.log.n_steps and set(frames) == {"map"}
    fp = sc.robot.footprint
    want = fp.at(res.log["pose_true"], n_circle=32)
    assert all(p.shape == (want.shape[1], 3) for p in polys)
    np.testing.assert_allclose(np.stack(polys)[:, :, :2], want, atol=1e-5)  # float32 on the wire
    assert len(polys[0]) == (20 if robot["preset"] == "jackal" else 32)
