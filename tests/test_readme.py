"""The README stays true: its scenario example loads and runs, its commands exist."""

import re
from pathlib import Path

import pytest

from ftnav.cli import build_parser
from ftnav.scenario import builtin_names, load_scenario, scenario_from_dict
from ftnav.sim.loop import run

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_scenario_example_loads_and_runs(tmp_path):
    text = README.read_text()
    block = re.search(r"## Scenario format.*?```yaml\n(.*?)```", text, re.S).group(1)
    p = tmp_path / "my_world.yaml"
    p.write_text(block)
    sc = load_scenario(p)
    assert sc.name == "my_world" and len(sc.world.obstacles) == 4 + 4  # 4 shapes + walls_around
    res = run(sc.with_overrides(time_limit_s=5.0), seed=0)
    assert res.log.n_steps > 1


def test_readme_commands_parse():
    text = README.read_text()
    block = re.search(r"## Quick start.*?```\n(.*?)```", text, re.S).group(1)
    parser = build_parser()
    for line in block.splitlines():
        line = line.split("#")[0].strip()
        if not line.startswith("ftnav "):
            continue
        args = line.split()[1:]
        ns = parser.parse_args(args)
        assert ns.func is not None, line


def test_readme_planned_mppi_block_is_the_variant():
    import yaml

    from ftnav.experiments.batch import variant_navigator

    text = README.read_text()
    block = re.search(r"The same navigator in a scenario of your own.*?```yaml\n(.*?)```", text, re.S).group(1)
    nav = yaml.safe_load(block)["navigator"]
    assert (nav["name"], nav["params"]) == variant_navigator("planned+mppi")
    m = load_scenario("default").model.model_dump()
    m["navigator"] = nav  # and it loads as a scenario's navigator
    scenario_from_dict(m, "readme")


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_runs(name):
    sc = load_scenario(name)
    res = run(scenario_from_dict(dict(sc.model.model_dump(), time_limit_s=min(sc.model.time_limit_s, 4.0)),
                                 sc.source), seed=0)
    assert res.outcome in ("goal_reached", "timeout", "stuck"), (name, res.outcome, res.reason)
