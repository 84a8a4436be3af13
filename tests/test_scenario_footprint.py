"""Scenario files with footprints: robot.footprint_m / radius_m, and the one-line errors."""

from __future__ import annotations

import textwrap

import pytest

from ftnav.errors import ScenarioError
from ftnav.robot.footprint import jackal_footprint
from ftnav.scenario import load_scenario

BASE = """
name: fp
robot: ROBOT
start: {x_m: 0, y_m: 0, theta_deg: THETA}
goal: {x_m: 2, y_m: 2}
world:
  obstacles:
    - {type: circle, center: [0.6, 0.0], radius: 0.15}
"""
LONG = "[[0.5, -0.1], [0.5, 0.1], [-0.5, 0.1], [-0.5, -0.1]]"


def _load(tmp_path, robot: str, theta: float = 90.0):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(BASE).replace("ROBOT", robot).replace("THETA", str(theta)))
    return load_scenario(p), str(p)


def test_footprint_m_makes_a_polygon_robot(tmp_path) -> None:
    sc, _ = _load(tmp_path, "{preset: paper, footprint_m: " + LONG + "}")
    fp = sc.robot.footprint
    assert not fp.is_circle and fp.points_m.shape == (4, 2)
    assert sc.robot.radius_m == pytest.approx(fp.circumscribed_radius_m)
    assert sc.laser is not None and sc.laser.mount_x_m == pytest.approx(0.5)  # the footprint's front


def test_presets_and_radius_override(tmp_path) -> None:
    sc, _ = _load(tmp_path, "{preset: jackal}", theta=0.0)
    assert sc.robot.footprint == jackal_footprint()
    sc, _ = _load(tmp_path, "{preset: jackal, radius_m: 0.3}")
    assert sc.robot.footprint.is_circle and sc.robot.radius_m == 0.3


def test_start_overlap_depends_on_the_heading(tmp_path) -> None:
    # lengthwise along x, the 1 m body's front (x = 0.5) overlaps the disc (x >= 0.45) ...
    with pytest.raises(ScenarioError) as e:
        _load(tmp_path, "{preset: paper, footprint_m: " + LONG + "}", theta=0.0)
    assert str(e.value).endswith(": start: robot footprint at start overlaps obstacle 0")
    assert "\n" not in str(e.value)
    # ... turned 90 degrees it is clear (the disc's centre circle test would not tell them apart)
    sc, _ = _load(tmp_path, "{preset: paper, footprint_m: " + LONG + "}", theta=90.0)
    assert sc.world.footprint_obstacle(sc.robot.footprint.points_m, sc.start_pose) is None


@pytest.mark.parametrize(
    ("robot", "reason"),
    [
        ("{footprint_m: [[0, 0], [1, 1], [1, 0], [0, 1]]}", "is not a simple polygon"),
        ("{footprint_m: [[0, 0], [1, 0], [2, 0]]}", "has zero area"),
        ("{footprint_m: [[0, 0], [1, 0]]}", "needs at least 3 points"),
        ("{footprint_m: []}", "needs at least 3 points"),
        ("{footprint_m: [[0, 0], [1, 0], [.nan, 1]]}", "points must be finite"),
        ("{footprint_m: [[0, 0], [1, 0], [.inf, 1]]}", "points must be finite"),
        ("{radius_m: 0.2, footprint_m: [[0.1, 0], [0, 0.1], [-0.1, -0.1]]}", "either footprint_m or radius_m"),
    ],
)
def test_bad_footprints_are_one_line_errors(tmp_path, robot: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as e:
        _load(tmp_path, robot)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(tmp_path / "s.yaml") + ": robot.footprint_m: ")
    assert reason in msg
