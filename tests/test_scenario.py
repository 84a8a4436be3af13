import textwrap

import pytest

from ftnav.errors import ScenarioError
from ftnav.scenario import builtin_names, load_scenario

BASE = """
name: t
start: {x_m: 0, y_m: 0}
goal: {x_m: 2, y_m: 0}
world:
  obstacles:
    - {type: circle, center: [1.0, 1.0], radius: 0.2}
"""


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_builtins_load():
    names = builtin_names()
    assert "default" in names
    for n in names:
        assert load_scenario(n).name


def test_hand_written_file_loads(tmp_path):
    sc = load_scenario(_write(tmp_path, BASE))
    assert sc.name == "t" and sc.goal_xy_m.tolist() == [2.0, 0.0]
    assert sc.laser is not None and sc.laser.mount_x_m == sc.robot.radius_m


@pytest.mark.parametrize(
    "patch, field, reason",
    [
        ("goal: {x_m: 1.0, y_m: 1.0}", "goal", "inside obstacle 0"),
        ("start: {x_m: 1.0, y_m: 0.75}", "start", "overlaps obstacle 0"),
        ("goal_tolerance_m: -1", "goal_tolerance_m", "must be > 0, got -1"),
        ("control_dt_s: 0.015", "control_dt_s", "whole multiple"),
        ("navigator: {name: nope}", "navigator.name", "unknown navigator 'nope'"),
        ("robot: {preset: paper, radius_mm: 3}", "robot.radius_mm", "unknown key; did you mean 'radius_m'?"),
        ("sensors: {laser: {range_min_m: 5, range_max_m: 4}}", "sensors.laser.range_min_m", "smaller"),
    ],
)
def test_bad_fields_give_one_line_errors(tmp_path, patch, field, reason):
    lines = [line for line in BASE.strip().splitlines() if not line.startswith(patch.split(":")[0] + ":")]
    if patch.startswith("goal:") or patch.startswith("start:"):
        text = "\n".join(lines) + "\n" + patch + "\n"
    else:
        text = BASE + patch + "\n"
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert "\n" not in msg
    assert msg.startswith(str(p) + ": " + field), msg
    assert reason in msg


def test_bad_obstacle_field_is_named(tmp_path):
    p = _write(tmp_path, BASE.replace("radius: 0.2", "radius: -0.2"))
    with pytest.raises(ScenarioError, match=r"world\.obstacles\[0\]\.radius"):
        load_scenario(p)


def test_invalid_yaml_and_non_mapping(tmp_path):
    with pytest.raises(ScenarioError, match="invalid YAML"):
        load_scenario(_write(tmp_path, "a: [1, 2\n"))
    with pytest.raises(ScenarioError, match="must be a mapping"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "missing.yaml")
    with pytest.raises(ScenarioError, match="built-in"):
        load_scenario("no_such_builtin")


def test_unknown_navigator_param_is_named(tmp_path):
    from ftnav.sim.factory import make_navigator

    with pytest.raises(ScenarioError, match=r"navigator\.params\.bogus"):
        make_navigator("goto", {"bogus": 1}, "x.yaml")


def test_ros_map_as_scenario_world_is_seen_by_the_laser(tmp_path):
    import numpy as np

    from ftnav.sim.loop import Simulator
    from ftnav.world.grid import Grid
    from ftnav.world.rosmap import save_ros_map

    data = np.zeros((60, 80), dtype=np.int8)
    data[:, 50:52] = 100  # a wall at x in [2.5, 2.6) m
    data[:2, :] = -1  # unknown border counts as solid in the true world
    save_ros_map(Grid(data, 0.05, (0.0, 0.0)), tmp_path / "room.yaml")
    p = tmp_path / "s.yaml"
    p.write_text(
        "start: {x_m: 1.0, y_m: 1.5, theta_deg: 0}\ngoal: {x_m: 2.0, y_m: 1.5}\n"
        "world: {map: {file: room.yaml}}\n"
        "sensors: {laser: {fov_deg: 20, n_beams: 3, range_max_m: 4.0, noise_std_m: 0.0, mount_x_m: 0.0}}\n"
    )
    sc = load_scenario(p)
    assert sc.world.raster is not None and sc.world.raster.data.dtype == bool
    obs = Simulator(sc).reset(seed=0)
    assert abs(obs.laser.ranges_m[1] - 1.5) < 1e-9  # straight ahead to the wall face at x = 2.5


@pytest.mark.parametrize(
    "start, goal, field",
    [((5.0, 0.0), (2.0, 0.0), "start"), ((0.0, 0.0), (2.0, 3.5), "goal"), ((0.0, 0.0), (-1.5, 0.0), "goal")],
)
def test_start_or_goal_outside_the_walls_is_an_error(tmp_path, start, goal, field):
    text = BASE.replace("start: {x_m: 0, y_m: 0}", f"start: {{x_m: {start[0]}, y_m: {start[1]}}}").replace(
        "goal: {x_m: 2, y_m: 0}", f"goal: {{x_m: {goal[0]}, y_m: {goal[1]}}}"
    ).replace("world:\n", "world:\n  bounds: [-1, 3, -2, 2]\n  walls_around: true\n")
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    assert str(e.value).startswith(f"{p}: {field}: ") and "outside the walls" in str(e.value)
    # the same points without walls are a valid (open) world
    load_scenario(_write(tmp_path, text.replace("walls_around: true", "walls_around: false"), "open.yaml"))


def test_builtin_summaries_are_one_short_line():
    from ftnav.scenario import builtin_descriptions

    short = builtin_descriptions()
    assert set(short) == set(builtin_names())
    assert all(0 < len(s) <= 80 and "\n" not in s for s in short.values())
    assert all(len(long) >= len(short[n]) for n, long in builtin_descriptions(short=False).items())


def test_a_misspelled_key_is_named_with_a_suggestion(tmp_path):
    p = _write(tmp_path, BASE.replace("goal:", "gaol:", 1) if "goal:" in BASE else BASE + "gaol: 1\n")
    with pytest.raises(ScenarioError, match=r"gaol: unknown key; did you mean 'goal'\?"):
        load_scenario(p)
