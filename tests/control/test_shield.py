"""The footprint braking shield (control/shield.py) and the gap/neural navigators with it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.config import ConfigError
from ftnav.control.gap import GapConfig, GapNavigator
from ftnav.control.neural import NeuralConfig, NeuralNavigator
from ftnav.control.shield import (
    Shield,
    ShieldConfig,
    convex_hull,
    rollout_clearance,
    rollout_clearance_reference,
    rollout_poses,
)
from ftnav.robot.diffdrive import preset
from ftnav.robot.footprint import jackal_footprint

JACKAL = preset("jackal")
HULL = convex_hull(jackal_footprint().points_m)
R_HULL = float(np.max(np.hypot(HULL[:, 0], HULL[:, 1])))

# six BARN cylinders (world 15) around the start: the paper's gap navigator at the Jackal's
# 2 m/s with the straight-ahead braking cap only swept its front right corner into one of them
SWIPE_CYLINDERS = [[-2.175, 5.775, 0.075], [-2.175, 5.925, 0.075], [-2.175, 6.075, 0.075],
                   [-2.025, 5.775, 0.075], [-2.025, 5.925, 0.075], [-1.875, 5.775, 0.075]]


def _swipe_scenario():
    from ftnav.scenario import scenario_from_dict

    return scenario_from_dict({
        "name": "side-swipe",
        "robot": {"preset": "jackal"},
        "sensors": {"laser": {"fov_deg": 270, "n_beams": 720, "range_max_m": 30.0, "noise_std_m": 0.01,
                              "mount_x_m": 0.12, "n_sectors": 20}},
        "world": {"bounds": [-6.0, 1.5, -1.0, 15.0],
                  "obstacles": [{"type": "circle", "center": c[:2], "radius": c[2]} for c in SWIPE_CYLINDERS]},
        "start": {"x_m": -2.25, "y_m": 3.0, "theta_deg": 90.0},
        "goal": {"x_m": -2.25, "y_m": 13.0},
        "goal_tolerance_m": 1.0, "time_limit_s": 20.0, "control_dt_s": 0.1, "physics_dt_s": 0.02,
        "v_max_mps": 2.0, "navigator": {"name": "gap"}, "seed": 0,
    }, "side-swipe")


def test_convex_hull_of_the_jackal_is_its_box():
    assert HULL.shape == (4, 2)
    assert np.allclose(np.sort(np.abs(HULL), axis=0)[-1], [0.229, 0.2078])


def test_rollout_poses_hold_then_brake():
    p = rollout_poses(2.0, 2.0, 2.0, 2.0, 0.1, 4.0, 0.02, 0.37)
    # 0.1 s at 2 m/s, then braking at 4 m/s^2: 0.2 + 2^2 / (2 * 4) m (discretised: 0.2 + 0.48)
    assert p[-1, 0] == pytest.approx(0.68, abs=1e-9)
    assert np.allclose(p[:, 1:], 0.0)
    spin = rollout_poses(0.0, 0.0, -0.185, 0.185, 0.1, 4.0, 0.02, 0.37)
    assert np.allclose(spin[:, :2], 0.0) and spin[-1, 2] > 0


@settings(max_examples=60)
@given(
    pts=st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)), min_size=1, max_size=30),
    wheels=st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)),
    circle=st.booleans(),
)
def test_clearance_kernel_matches_the_reference(pts, wheels, circle):
    p = np.array(pts, dtype=float)
    hull = np.zeros((0, 2)) if circle else HULL
    radius = 0.3 if circle else R_HULL
    poses = rollout_poses(*wheels, 0.1, 4.0, 0.02, 0.37)[1:]
    ref = rollout_clearance_reference(p, hull, radius, poses)
    got = rollout_clearance(p, hull, radius, *wheels, 0.1, 4.0, 0.02, 0.37)
    assert got == pytest.approx(ref, abs=1e-9)


def test_clearance_is_negative_inside_and_early_exit_is_below_the_bound():
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert rollout_clearance(p, HULL, R_HULL, 0, 0, 0, 0, 0.1, 4.0, 0.02, 0.37) == pytest.approx(-0.2078)
    far = np.array([[5.0, 0.0]])
    assert rollout_clearance(far, HULL, R_HULL, 1, 1, 1, 1, 0.1, 4.0, 0.02, 0.37, 10.0) < 10.0


@settings(max_examples=80)
@given(
    v=st.floats(-2.0, 2.0), w=st.floats(-8.0, 8.0),
    pts=st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)), min_size=0, max_size=20),
    prev=st.tuples(st.floats(-2.0, 2.0), st.floats(-8.0, 8.0)),
)
def test_shield_never_raises_the_command(v, w, pts, prev):
    sh = Shield(JACKAL, 0.1)
    p = np.array(pts, dtype=float).reshape(-1, 2)
    sh.observe(p, np.zeros(3), 0.0, math.radians(135), 0.12)
    sh.filter(*prev)  # the wheels now move under some earlier command
    sh.observe(p, np.zeros(3), 0.1, math.radians(135), 0.12)
    out = sh.filter(v, w)
    assert abs(out.v_mps) <= abs(v) + 1e-12 and abs(out.w_radps) <= abs(w) + 1e-12
    assert out.v_mps * v >= 0 and out.w_radps * w >= 0  # never the other way either
    if out.active and (out.v_mps != 0.0 or out.w_radps != 0.0):
        assert sh.safe(out.v_mps, out.w_radps)
    if not out.active:
        assert (out.v_mps, out.w_radps) == (v, w)


def test_shield_slows_before_a_wall_and_passes_a_free_command():
    sh = Shield(JACKAL, 0.1)
    sh.observe(np.array([[0.9, y] for y in np.linspace(-0.5, 0.5, 21)]), np.zeros(3), 0.0, math.radians(135), 0.12)
    sh.wheels_ = (2.0, 2.0)  # driving at 2 m/s: 0.2 m in the period + 0.5 m to stop reach the wall
    slow = sh.filter(2.0, 0.0)
    assert slow.active and 0.0 <= slow.v_mps < 2.0 and slow.clearance_m >= sh.config.margin_m
    sh.wheels_ = (0.3, 0.3)
    free = sh.filter(0.3, 0.0)
    assert not free.active and free.v_mps == 0.3


def test_shield_checks_the_corners_of_a_turn_in_place():
    # a post just outside the box beside its front left corner: turning left swings the corner
    # into it, turning right swings it away
    sh = Shield(JACKAL, 0.1)
    post = np.array([[0.2, 0.24]])
    sh.observe(post, np.zeros(3), 0.0, math.radians(135), 0.12)
    assert not sh.safe(0.0, 1.0)
    assert sh.safe(0.0, -1.0)
    out = sh.filter(0.0, 1.0)
    assert out.active and 0.0 <= out.w_radps < 1.0 and sh.safe(0.0, out.w_radps)


def test_shield_remembers_returns_in_the_blind_sector():
    sh = Shield(JACKAL, 0.1)
    # a post seen ahead, then (after the robot drove 0.5 m past it) behind its rear left corner
    sh.observe(np.array([[0.331, 0.23]]), np.zeros(3), 0.0, math.radians(135), 0.12)
    sh.observe(np.zeros((0, 2)), np.array([0.54, 0.0, 0.0]), 0.1, math.radians(135), 0.12)
    assert sh.points_.shape[0] == 1 and sh.points_[0] == pytest.approx([-0.209, 0.23], abs=0.01)
    assert not sh.safe(0.0, -2.0)  # turning right swings the rear left corner into it
    assert sh.safe(0.0, 2.0)
    off = Shield(JACKAL, 0.1, ShieldConfig(memory_s=0.0))
    off.observe(np.array([[0.331, 0.23]]), np.zeros(3), 0.0, math.radians(135), 0.12)
    off.observe(np.zeros((0, 2)), np.array([0.54, 0.0, 0.0]), 0.1, math.radians(135), 0.12)
    assert off.points_.shape[0] == 0


def test_shield_config_rejects_bad_values():
    with pytest.raises(ConfigError, match="margin_m"):
        ShieldConfig(margin_m=-1.0)
    with pytest.raises(ConfigError, match="scales"):
        ShieldConfig(scales=(1.5,))
    with pytest.raises(ConfigError, match="brake_mode"):
        GapConfig(brake_mode="nope")  # type: ignore[arg-type]


def test_gap_side_swipe_old_collides_new_does_not():
    from ftnav.sim.loop import run

    sc = _swipe_scenario()
    old = run(sc, GapNavigator(GapConfig(brake_mode="straight")), seed=0)
    assert old.outcome == "collision"
    new = run(sc, GapNavigator(GapConfig()), seed=0)
    assert new.outcome == "goal_reached"
    assert float(np.nanmin(new.log["min_clearance_m"])) > 0.0


def test_neural_side_swipe_old_collides_new_does_not():
    from ftnav.sim.loop import run

    sc = _swipe_scenario()
    old = run(sc, NeuralNavigator(NeuralConfig(gap=GapConfig(brake_mode="straight"))), seed=0)
    assert old.outcome == "collision"
    new = run(sc, NeuralNavigator(), seed=0)
    assert new.outcome != "collision"
    assert float(np.nanmin(new.log["min_clearance_m"])) > 0.0


def test_navigator_commands_never_exceed_what_they_asked_the_shield():
    from ftnav.sim.loop import run

    sc = _swipe_scenario()
    seen = []

    class Spy(GapNavigator):
        def step(self, obs):  # type: ignore[override]
            cmd = super().step(obs)
            seen.append((cmd.v_mps, cmd.w_radps, self.telemetry.get("footprint_shield_active", False)))
            return cmd

    res = run(sc, Spy(GapConfig()), seed=0)
    assert res.outcome != "collision"
    v = np.array([s[0] for s in seen])
    assert np.all(np.abs(v) <= 2.0 + 1e-9) and any(s[2] for s in seen)


def test_shield_off_in_the_paper_setting():
    nav = GapNavigator(GapConfig(v_mps=0.03, brake_to_stop=False))
    from ftnav.control.base import NavContext
    from ftnav.sensors.types import LaserConfig

    ctx = NavContext(preset("paper"), LaserConfig(mount_x_m=0.175), None, 0.1, np.array([[1.5, 0.0]]), 0.1,
                     np.zeros(3), 0.3)
    nav.reset(ctx, np.random.default_rng(0))
    assert nav.shield_ is None and nav.geometry.v == 0.03


def test_back_out_only_over_ground_the_body_covered():
    sh = Shield(JACKAL, 0.1)
    sh.observe(np.zeros((0, 2)), np.zeros(3), 0.0, math.radians(135), 0.12)
    sh.wheels_ = (0.0, 0.0)
    # no trail: the whole strip behind is unknown, so the back-out is refused
    assert sh.uncovered_behind(0.05).shape[0] > 0
    assert sh.filter_back(0.2).v_mps == 0.0
    # after driving 0.3 m forward the strip behind lies inside earlier footprints
    sh2 = Shield(JACKAL, 0.1)
    for k in range(7):
        sh2.observe(np.zeros((0, 2)), np.array([0.05 * k, 0.0, 0.0]), 0.1 * k, math.radians(135), 0.12)
    sh2.wheels_ = (0.0, 0.0)
    assert sh2.uncovered_behind(0.05).shape[0] == 0
    assert sh2.filter_back(0.2).v_mps < 0.0
    assert sh2.points_.shape[0] == 0  # the virtual points are not kept
