"""The gap and neural packages: every name of the former modules is importable from the same
paths, the typed frames carry what a navigator built on the gap navigator needs."""

from __future__ import annotations

import ast
import importlib
import math
from pathlib import Path

import numpy as np
import pytest

import ftnav.control.neural.navigator as neural_navigator
from ftnav.control.base import NavContext, Observation
from ftnav.control.gap import GapConfig, GapFront, GapNavigator, _front_kernel, front_stage
from ftnav.robot.diffdrive import preset
from ftnav.sensors.types import LaserConfig, LaserScan

# the names the former single-file modules defined (their __all__ and the kernels / oracles tests use)
FORMER = {
    "ftnav.control.gap": [
        "GapConfig", "Gaps", "Candidates", "CurvatureInterval", "WIDE", "MEDIUM", "NARROW", "reference_angle",
        "obstacle_points", "cspace_circles", "sector_clearance", "occupied_sectors", "find_gaps",
        "candidates_and_costs", "select_direction", "turning_radius", "free_distance_ahead", "braking_speed_cap",
        "arc_clearance", "safe_curvature_interval", "GapNavigator", "GapFrame", "GapGeometry", "_front_kernel",
        "_points_kernel", "_clearance_kernel", "_gaps_kernel", "_blocker_points", "_candidates_kernel",
        "_l_min_kernel", "sector_clearance_reference", "find_gaps_reference", "candidates_and_costs_reference",
        "_INVALID_RULES", "_TRAP_STRATEGIES",
    ],
    "ftnav.control.neural": [
        "DEFAULT_WEIGHTS", "PHASE1_SUFFIX", "NeuralConfig", "NeuralNavigator", "ShieldResult", "beam_points",
        "default_weights_path", "phase1_weights_path", "load_network", "shield_curvature", "_ARC_MODES", "DRNN",
        "KAPPA_MAX_1PM", "N_INPUTS", "N_SECTORS", "SENSITIVITY_MODES", "OnlineConfig", "OnlineLearner",
        "OnlineRecord", "build_input", "radius_to_curvature",
    ],
    "ftnav.control.drnn": [
        "N_SECTORS", "N_INPUTS", "INPUT_NAMES", "KAPPA_MAX_1PM", "WEIGHTS_FORMAT", "DRNNConfig", "Normalizer",
        "TrainingHistory", "DRNN", "OnlineConfig", "OnlineRecord", "OnlineLearner", "build_input",
        "radius_to_curvature", "curvature_to_radius", "drnn_step", "sign_sensitivity", "arc_sensitivity",
        "SENSITIVITY_MODES", "learning_rate_bound", "linearised_dv", "online_step", "quadratic_model_bound",
        "sequence_grad", "output_gradient", "sequence_grad_reference", "MAX_WEIGHT",
    ],
}


@pytest.mark.parametrize("module", sorted(FORMER))
def test_every_former_name_is_importable_from_the_old_path(module):
    m = importlib.import_module(module)
    assert [n for n in FORMER[module] if not hasattr(m, n)] == []


def test_the_drnn_names_are_the_same_objects_on_both_paths():
    import ftnav.control.drnn as drnn
    import ftnav.control.neural as neural

    for n in ("DRNN", "OnlineLearner", "build_input", "N_SECTORS"):
        assert getattr(drnn, n) is getattr(neural, n)


LASER = LaserConfig(mount_x_m=0.175)


def _nav(goal=(2.0, 0.0), **kw):
    ctx = NavContext(preset("paper"), LASER, None, 1.0, np.array([goal]), 0.1, np.zeros(3), 0.3)
    nav = GapNavigator(GapConfig(**kw))
    nav.reset(ctx, np.random.default_rng(0))
    return nav


def _scan(ranges):
    n = LASER.n_beams
    return LaserScan(np.asarray(ranges, float), LASER.angles_rad, np.zeros(n, bool), 0.02, 4.0, 0.175)


def _obs(scan):
    return Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan)


def test_front_stage_is_the_fused_kernel_as_a_typed_record():
    nav = _nav()
    g, cfg = nav.geometry, nav.config
    r = np.full(LASER.n_beams, 4.0)
    r[90:110] = 0.4  # a wall ahead
    scan = _scan(r)
    front = front_stage(scan, g, cfg)
    raw = _front_kernel(scan.ranges_m, scan.angles_rad, 0.02, 4.0, g.n, g.fov, cfg.r_safe_m, 0.175, g.rays,
                        cfg.rays_per_sector, g.centres, g.radius, False, g.diameter, cfg.wide_factor,
                        cfg.medium_factor)
    assert isinstance(front, GapFront)
    got = (front.sectors.distances_m, front.sectors.bearings_rad, front.sectors.valid, front.points_xy_m,
           front.rho_m, front.phi_rad, front.L_m, front.blocker, front.occupied, front.gaps.start, front.gaps.end,
           front.gaps.width_m, front.gaps.cls)
    for a, b in zip(got, raw, strict=True):
        np.testing.assert_array_equal(a, b)
    assert front.occupied.any() and not front.occupied.all() and front.points_xy_m.shape[0] > 0


def test_the_frame_carries_the_speed_rule_and_the_braking_cap():
    nav = _nav(v_mps=0.1, speed_modulation=True)
    cmd = nav.step(_obs(_scan(np.full(LASER.n_beams, 4.0))))
    fr = nav.frame_
    assert fr is not None and fr.mode == cmd.mode == "straight_to_goal"
    assert fr.v_rule_mps == pytest.approx(0.1) and math.isinf(fr.brake_cap_mps)  # open space; the shield brakes
    nav = _nav(v_mps=0.1, speed_modulation=True, brake_mode="straight")
    r = np.full(LASER.n_beams, 4.0)
    r[60:140] = 0.45
    nav.step(_obs(_scan(r)))
    fr = nav.frame_
    assert fr.mode in ("gap", "straight_to_goal")
    assert fr.v_rule_mps < 0.1 and math.isfinite(fr.brake_cap_mps)  # modulated near the wall, capped
    nav = _nav(goal=(-2.0, 0.0))
    nav.step(_obs(_scan(np.full(LASER.n_beams, 4.0))))  # the goal behind: escape, no arc
    assert nav.frame_.mode == "escape" and math.isnan(nav.frame_.v_rule_mps)


def test_the_neural_navigator_reads_only_the_gap_navigators_public_surface():
    tree = ast.parse(Path(neural_navigator.__file__).read_text(encoding="utf-8"))
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            base = node.value
            if (isinstance(base, ast.Name) and base.id == "gap") or (
                    isinstance(base, ast.Attribute) and base.attr == "gap_"):
                used.add(node.attr)
    assert used <= {"step", "reset", "telemetry", "frame_", "geometry", "footprint_shield", "wheel_limit"}, used
    assert "frame_" in used and "footprint_shield" in used
