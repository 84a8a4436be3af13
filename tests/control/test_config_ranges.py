"""The gap, neural, planned and mppi configs carry their bounds in their field types: a bad value in a
scenario file fails at ``load_scenario`` with the one-line ``FILE: navigator.params.FIELD: REASON``."""

from __future__ import annotations

import math

import pytest

from ftnav.config import ConfigError
from ftnav.control.gap import GapConfig
from ftnav.control.neural import NeuralConfig
from ftnav.control.planned import PlannedConfig
from ftnav.errors import ScenarioError
from ftnav.perception.localization import LocalizerConfig
from ftnav.scenario import load_scenario

SCENARIO = """\
name: ranges
robot: {preset: paper}
sensors:
  laser: {fov_deg: 200, n_beams: 200, range_max_m: 4.0, n_sectors: 20}
world:
  bounds: [-0.6, 3.4, -1.6, 1.6]
  walls_around: true
start: {x_m: 0.0, y_m: 0.0, theta_deg: 0}
goal: {x_m: 2.8, y_m: 0.0}
time_limit_s: 10
navigator: {name: %s, params: %s}
"""


def _load(tmp_path, name, params):
    p = tmp_path / "s.yaml"
    p.write_text(SCENARIO % (name, params))
    return p, load_scenario(p)


@pytest.mark.parametrize(
    ("name", "params", "field", "reason"),
    [
        ("gap", "{r_safe_m: -0.5}", "r_safe_m", "must be > 0, got -0.5"),
        ("gap", "{margin_m: .nan}", "margin_m", "must be a finite number"),
        ("gap", "{v_mps: 0}", "v_mps", "must be > 0, got 0"),
        ("gap", "{v_min_frac: 1.5}", "v_min_frac", "must be <= 1, got 1.5"),
        ("gap", "{rays_per_sector: 0}", "rays_per_sector", "must be >= 1, got 0"),
        ("gap", "{follow_angle_rad: 4.0}", "follow_angle_rad", "must be <= 3.14159, got 4.0"),
        ("gap", "{brake_to_stop: maybe}", "brake_to_stop", "must be true or false"),
        ("gap", "{medium_factor: 3.0}", "medium_factor", "need 0 < medium_factor <= wide_factor"),
        ("gap", "{r_min_m: 6.0}", "r_min_m", "must be < r_large_m"),
        ("neural", "{online_fraction: 0}", "online_fraction", "must be > 0, got 0"),
        ("neural", "{shield_grid_n: 2}", "shield_grid_n", "must be >= 3, got 2"),
        ("neural", "{input_range_m: -1}", "input_range_m", "must be > 0, got -1"),
        ("neural", "{online_output_step_max: .nan}", "online_output_step_max", "must be > 0"),
        ("neural", "{gap: {r_safe_m: 0}}", "gap.r_safe_m", "must be > 0, got 0"),
        ("neural", "{gap: {n_sectors: 10}}", "gap.n_sectors", "the network takes 20 sectors"),
        ("neural", "{gap: {medium_factor: 3.0}}", "gap.medium_factor", "need 0 < medium_factor"),
        ("planned", "{map_resolution_m: 0}", "map_resolution_m", "must be > 0, got 0"),
        ("planned", "{max_map_snapshots: 1}", "max_map_snapshots", "must be >= 2, got 1"),
        ("planned", "{v_max_mps: -0.1}", "v_max_mps", "must be > 0, got -0.1"),
        ("planned", "{check_skip_m: -1}", "check_skip_m", "must be >= 0, got -1"),
        ("planned", "{localization: {mode: pf, n_particles: 0}}", "localization.n_particles", "must be >= 1, got 0"),
        ("planned", "{localization: {mode: pf, n_particle: 5}}", "localization.n_particle",
         "unknown key; did you mean 'n_particles'?"),
        ("planned", "{localization: {alphas: [0.1, -0.1, 0.1, 0.1]}}", "localization.alphas[1]", "must be >= 0"),
        ("planned", "{localization: {map_resolution_m: 0.1}}", "localization.map_resolution_m",
         "set map_resolution_m"),
        ("planned", "{pf_gate_m: -1}", "localization.gate_m", "must be >= 0, got -1"),
        ("mppi", "{temperature: 0}", "temperature", "must be > 0, got 0"),
        ("mppi", "{batch_size: 0}", "batch_size", "must be >= 1, got 0"),
        ("mppi", "{batch_size: true}", "batch_size", "must be an integer, got True"),
        ("mppi", "{batch_size: 2.5}", "batch_size", "must be an integer, got 2.5"),
        ("mppi", "{path_align_offset: -1}", "path_align_offset", "must be >= 0, got -1"),
        ("mppi", "{gamma: .inf}", "gamma", "must be a finite number"),
        ("mppi", "{ax_min_mps2: 1.0}", "ax_min_mps2", "must be < 0, got 1.0"),
        ("mppi", "{goal_yaw: north}", "goal_yaw", "must be one of 'bearing', 'plan' or 'none'"),
        ("mppi", "{vx_min_mps: 0.9}", "vx_min_mps", "must be <= vx_max_mps"),
        ("mppi", "{min_valid_fraction: 1.5}", "min_valid_fraction", "must be <= 1, got 1.5"),
        ("mppi", "{costmap_width_m: 0}", "costmap_width_m", "must be > 0, got 0"),
        ("mppi", "{tracker_coast_unseen_s: -1}", "tracker_coast_unseen_s", "must be >= 0, got -1"),
        ("mppi", "{predict_obstacles: maybe}", "predict_obstacles", "must be true or false"),
        ("planned", "{follower: mppi, follower_params: {temperature: 0}}", "follower_params.temperature",
         "must be > 0, got 0"),
        ("planned", "{follower: mppi, follower_params: {goal_tolerance_m: -1}}", "follower_params.goal_tolerance_m",
         "must be > 0, got -1"),
        ("mppi", "{temperatur: 0.3}", "temperatur", "unknown key; did you mean 'temperature'?"),
    ],
)
def test_a_bad_value_fails_at_load_naming_file_and_field(tmp_path, name, params, field, reason):
    with pytest.raises(ScenarioError) as e:
        _load(tmp_path, name, params)
    msg = str(e.value)
    assert "\n" not in msg and "Value error" not in msg and "Input should" not in msg, msg
    assert msg.startswith(f"{tmp_path / 's.yaml'}: navigator.params.{field}: "), msg
    assert reason in msg, msg


def test_good_values_load_with_the_nested_gap_config(tmp_path):
    _, sc = _load(tmp_path, "neural", "{online_output_step_max: .inf, gap: {r_safe_m: 0.7, v_mps: 0.03}}")
    cfg = sc.navigator_config
    assert isinstance(cfg, NeuralConfig) and isinstance(cfg.gap, GapConfig)
    assert cfg.gap.r_safe_m == 0.7 and cfg.gap.v_mps == 0.03 and math.isinf(cfg.online_output_step_max)


def test_mppi_good_values_load_typed_and_match_direct_construction(tmp_path):
    from ftnav.control.mppi import MPPIConfig

    _, sc = _load(tmp_path, "mppi", "{batch_size: 300, temperature: 1, goal_yaw: plan, costmap_width_m: 6}")
    cfg = sc.navigator_config
    assert cfg == MPPIConfig(batch_size=300, temperature=1.0, goal_yaw="plan", costmap_width_m=6.0)
    assert type(cfg.temperature) is float and type(cfg.batch_size) is int
    _, default = _load(tmp_path, "mppi", "{}")
    assert default.navigator_config == MPPIConfig()


def test_mppi_follower_params_are_typed_too():
    from ftnav.control.mppi import MPPIControllerConfig, MPPIFollowerConfig

    for cls in (MPPIControllerConfig, MPPIFollowerConfig):
        with pytest.raises(ConfigError, match=f"{cls.__name__}: noise_bank_factor: must be >= 1, got 0"):
            cls(noise_bank_factor=0)
    with pytest.raises(ConfigError, match="MPPIFollowerConfig: goal_tolerance_m: must be > 0, got -0.1"):
        MPPIFollowerConfig(goal_tolerance_m=-0.1)
    assert MPPIFollowerConfig(goal_tolerance_m=None).goal_tolerance_m is None


def test_direct_construction_raises_the_one_config_error():
    with pytest.raises(ConfigError, match="GapConfig: shield_back_mps: must be >= 0, got -0.1"):
        GapConfig(shield_back_mps=-0.1)
    with pytest.raises(ConfigError, match="NeuralConfig: gap.c1: must be > 0, got 0"):
        NeuralConfig(gap={"c1": 0})


def test_planned_localization_is_one_nested_config(tmp_path):
    _, nested = _load(tmp_path, "planned", "{localization: {mode: pf, n_particles: 50, sensor: laser, gate_m: 0.2}}")
    _, flat = _load(tmp_path, "planned", "{localization: pf, pf_n_particles: 50, pf_sensor: laser, pf_gate_m: 0.2}")
    _, name_only = _load(tmp_path, "planned", "{localization: pf_known_map}")
    want = LocalizerConfig(mode="pf", n_particles=50, sensor="laser", gate_m=0.2)
    assert nested.navigator_config.localization == want
    assert flat.navigator_config == nested.navigator_config  # the deprecated flat keys map onto it
    assert name_only.navigator_config.localization == LocalizerConfig(mode="pf_known_map")
    assert PlannedConfig().localization == LocalizerConfig()


def test_planned_localizer_takes_the_map_resolution():
    from ftnav.control.planned import PlannedNavigator

    nav = PlannedNavigator(PlannedConfig(map_resolution_m=0.1, localization={"mode": "pf", "min_beams": 3}))
    loc = nav.localizer_config()
    assert loc.map_resolution_m == 0.1 and loc.min_beams == 3 and loc.mode == "pf"


@pytest.mark.parametrize("name", ["thesis_static", "thesis_dynamic_accommodated"])
def test_packaged_planned_scenarios_load_the_same_localization(name):
    cfg = load_scenario(name).navigator_config
    assert cfg.localization == LocalizerConfig(mode="odometry")
