"""The navigator registry: a navigator defined and registered in this file alone runs through
``ftnav run``, ``ftnav batch`` and the Gym env; its params are validated when a scenario loads."""

from __future__ import annotations

import json
import math
from typing import Any, Literal

import numpy as np
import pytest

from ftnav.cli import main
from ftnav.config import ConfigError, PosFloat, config_dataclass
from ftnav.control.base import Command, NavContext, Observation, check_navigator
from ftnav.control.registry import (
    make_navigator,
    navigator_names,
    navigator_spec,
    register_navigator,
    unregister_navigator,
)
from ftnav.errors import ScenarioError
from ftnav.geometry import wrap_to_pi
from ftnav.scenario import load_scenario


@config_dataclass
class ToyConfig:
    """Drive toward the goal at ``speed_mps``, turning with ``gain_per_s`` on the bearing."""

    speed_mps: PosFloat = 0.15
    gain_per_s: PosFloat = 1.5
    turn: Literal["smooth", "bang"] = "smooth"


class ToyNavigator:
    def __init__(self, config: ToyConfig) -> None:
        self.config = config
        self.telemetry: dict[str, Any] = {}

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        self.goal_ = np.asarray(context.goal_xy_m, dtype=float)
        self.tol_ = 0.5 * context.goal_tolerance_m
        self.v_ = min(self.config.speed_mps, context.v_max_mps)

    def step(self, obs: Observation) -> Command:
        dx, dy = self.goal_ - obs.pose[:2]
        bearing = float(wrap_to_pi(math.atan2(dy, dx) - obs.pose[2]))
        self.telemetry = {"bearing_rad": bearing}
        if math.hypot(dx, dy) < self.tol_:
            return Command.stop("goal")
        w = self.config.gain_per_s * bearing if self.config.turn == "smooth" else math.copysign(1.0, bearing)
        return Command(self.v_ if abs(bearing) < 1.0 else 0.0, w, "toy")


TOY_YAML = """
name: toy_world
start: {x_m: 0, y_m: 0, theta_deg: 0}
goal: {x_m: 1.0, y_m: 0.5}
time_limit_s: 60
navigator: {name: toy, params: %s}
"""


@pytest.fixture
def toy():
    register_navigator("toy", ToyConfig, ToyNavigator, description="a test navigator")
    yield
    unregister_navigator("toy")


def _scenario_file(tmp_path, params: str = "{speed_mps: 0.2}"):
    p = tmp_path / "toy.yaml"
    p.write_text(TOY_YAML % params)
    return p


def test_toy_navigator_runs_through_ftnav_run(tmp_path, toy, capsys):
    assert "toy" in navigator_names()
    assert main(["run", str(_scenario_file(tmp_path)), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "navigator toy" in out
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["success"] is True
    # and as an override of a built-in scenario's navigator
    assert main(["run", "default", "--navigator", "toy", "--no-progress"]) == 0
    assert "navigator toy" in capsys.readouterr().out
    # listed by `ftnav scenarios`
    assert main(["scenarios"]) == 0
    assert "a test navigator" in capsys.readouterr().out


def test_toy_navigator_runs_through_ftnav_batch(tmp_path, toy, capsys):
    code = main(["batch", "paper", "--navigators", "toy", "--seeds", "0", "--limit", "1", "--workers", "1",
                 "--out", str(tmp_path / "b"), "--no-progress"])
    assert code == 0
    recs = [json.loads(p.read_text()) for p in (tmp_path / "b" / "runs").glob("*.json")]
    assert len(recs) == 1 and recs[0]["navigator"] == "toy"
    assert recs[0]["outcome"] != "exception", recs[0].get("reason")


def test_toy_navigator_runs_through_the_gym_env(tmp_path, toy):
    pytest.importorskip("gymnasium")
    from ftnav.gym import NavigateEnv, NavigatorPolicy, rollout
    from ftnav.sim.loop import run

    sc = load_scenario(_scenario_file(tmp_path))
    env = NavigateEnv(sc)
    res = rollout(env, NavigatorPolicy(make_navigator("toy", {"speed_mps": 0.2})), seed=3)
    ref = run(sc, seed=3)
    assert res.outcome == ref.outcome == "goal_reached"
    np.testing.assert_array_equal(res.log["pose_true"], ref.log["pose_true"])


def test_toy_navigator_passes_the_contract(toy):
    sc = load_scenario("default")
    from ftnav.sim.loop import Simulator

    sim = Simulator(sc)
    obs = [sim.reset(seed=0)]
    check_navigator(make_navigator("toy"), sim.context(), obs)


@pytest.mark.parametrize(
    "params, field, reason",
    [
        ("{speed_mps: -1}", "navigator.params.speed_mps", "must be > 0, got -1"),
        ("{speed_mps: fast}", "navigator.params.speed_mps", "must be a number, got 'fast'"),
        ("{sped_mps: 0.2}", "navigator.params.sped_mps", "unknown key; did you mean 'speed_mps'?"),
        ("{turn: bnag}", "navigator.params.turn", "must be one of 'smooth' or 'bang', got 'bnag'"),
    ],
)
def test_bad_toy_params_fail_at_load(tmp_path, toy, params, field, reason):
    p = _scenario_file(tmp_path, params)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert str(e.value) == f"{p}: {field}: {reason}"


@pytest.mark.parametrize(
    "name, params, field, reason",
    [
        ("gap", "{r_safe_m: -0.5}", "navigator.params.r_safe_m", "must be > 0, got -0.5"),
        ("gap", "{invalid_rule: maybe}", "navigator.params.invalid_rule", "must be one of"),
        ("gap", "{rsafe_m: 1}", "navigator.params.rsafe_m", "did you mean 'r_safe_m'?"),
        ("neural", "{gap: {r_safe_m: x}}", "navigator.params.gap.r_safe_m", "must be a number"),
        ("neural", "{gap: {medium_factor: 3}}", "navigator.params.gap.medium_factor", "medium_factor <= wide"),
        ("neural", "{shield: maybe}", "navigator.params.shield", "must be true or false"),
        ("goto", "{k_rho: 0}", "navigator.params.k_rho", "must be > 0, got 0"),
        ("dwa", "{n_v: 1}", "navigator.params.n_v", "must be >= 2, got 1"),
        ("dwa", "{n_v: 2.5}", "navigator.params.n_v", "must be an integer"),
        ("planned", "{buffer_m: -1}", "navigator.params.buffer_m", "must be >= 0, got -1"),
        ("planned", "{localization: gps}", "navigator.params.localization.mode", "must be one of"),
        ("planned", "{p_hit: 0.2}", "navigator.params.p_hit", ""),
    ],
)
def test_bad_builtin_params_fail_at_load(tmp_path, name, params, field, reason):
    p = tmp_path / "s.yaml"
    p.write_text(TOY_YAML.replace("name: toy,", f"name: {name},") % params)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert "\n" not in msg and "Value error" not in msg and "Input should" not in msg, msg
    assert msg.startswith(f"{p}: {field}: "), msg
    assert reason in msg


def test_misspelled_navigator_name_suggests_the_closest():
    with pytest.raises(ScenarioError, match=r"navigator\.name: unknown navigator 'plannd'; did you mean 'planned'\?"):
        navigator_spec("plannd")


def test_scenario_carries_the_validated_config(tmp_path, toy):
    sc = load_scenario(_scenario_file(tmp_path, "{speed_mps: 1}"))
    assert isinstance(sc.navigator_config, ToyConfig) and sc.navigator_config.speed_mps == 1.0
    assert isinstance(sc.navigator_config.speed_mps, float)


def test_config_errors_are_one_type():
    from ftnav.control.gap import GapConfig
    from ftnav.control.goto import GotoConfig
    from ftnav.control.planned import PlannedConfig

    for make in (lambda: GapConfig(r_safe_m=-1), lambda: GotoConfig(k_rho="x"),
                 lambda: PlannedConfig(buffer_m=-1), lambda: ToyConfig(turn="no")):
        with pytest.raises(ConfigError):
            make()


def test_register_rejects_duplicates_and_bad_names(toy):
    with pytest.raises(ValueError, match="already registered"):
        register_navigator("toy", ToyConfig, ToyNavigator)
    with pytest.raises(ValueError, match="identifier"):
        register_navigator("my nav", ToyConfig, ToyNavigator)


def test_readme_lists_the_registered_navigators():
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    line = next(x for x in readme.splitlines() if x.startswith("navigator: {name: gap"))
    listed = [n.strip() for n in line.split("#", 1)[1].split("|")]
    assert listed == list(navigator_names())
