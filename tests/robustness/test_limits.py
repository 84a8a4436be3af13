"""Readers refuse what is not a file of the claimed kind and size, before reading it, with one
line that names file and field and never quotes the file's content."""

import os
import textwrap

import pytest

from ftnav.errors import InputError, MapFormatError, ScenarioError
from ftnav.fileio import load_yaml, read_input_bytes
from ftnav.scenario import load_scenario

SECRET = "root:x:0:0:SECRET-CONTENT-7731:/root:/bin/bash"


def _scenario_with_map(tmp_path, map_file):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(f"""
        start: {{x_m: 0.5, y_m: 0.5}}
        goal: {{x_m: 1.0, y_m: 1.0}}
        world:
          map: {{file: {map_file}}}
    """))
    return p


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/null"])
def test_a_device_as_map_is_refused_without_reading_it(tmp_path, target):
    for name in (f"{target}", ):
        with pytest.raises(InputError) as e:
            load_scenario(_scenario_with_map(tmp_path, name))
        assert "not a regular file" in str(e.value) and "\n" not in str(e.value)


def test_a_fifo_and_a_folder_are_refused(tmp_path):
    fifo = tmp_path / "pipe.map"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        read_input_bytes(fifo, "world.map.file", 1024)  # would block forever if opened
    with pytest.raises(InputError, match="is a folder"):
        read_input_bytes(tmp_path, "world.map.file", 1024)


def test_size_is_checked_before_reading(tmp_path):
    big = tmp_path / "big.map"
    with open(big, "wb") as f:
        f.truncate(3 * 2**30)  # 3 GiB sparse file: reading it would need 3 GiB of memory
    with pytest.raises(MapFormatError, match="more than the"):
        from ftnav.world.movingai import load_map

        load_map(big)


@pytest.mark.parametrize("suffix", [".map", ".yaml"])
def test_file_content_is_never_echoed(tmp_path, suffix):
    f = tmp_path / f"passwd{suffix}"
    f.write_text(SECRET + "\n" + SECRET + "\n")
    with pytest.raises(InputError) as e:
        load_scenario(_scenario_with_map(tmp_path, f))
    assert "SECRET" not in str(e.value) and str(f) in str(e.value)


def test_scenario_yaml_limits(tmp_path):
    deep = tmp_path / "deep.yaml"
    deep.write_text("start: " + "[" * 20000 + "]" * 20000 + "\n")
    with pytest.raises(ScenarioError, match="nested more than"):
        load_scenario(deep)
    dup = tmp_path / "dup.yaml"
    dup.write_text("start: {x_m: 0, y_m: 0}\ngoal: {x_m: 1, y_m: 0}\ngoal: {x_m: 2, y_m: 0}\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(dup)
    assert str(e.value) == f"{dup}: line 3: duplicate key 'goal' (the earlier value would be silently replaced)"
    alias = tmp_path / "alias.yaml"
    alias.write_text("a: &x [1, 2]\nb: *x\n")
    with pytest.raises(ScenarioError, match="aliases"):
        load_scenario(alias)


def test_billion_laughs_is_refused_fast():
    lol = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [" + ", ".join([f"*{p}"] * 9) + "]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True))
    with pytest.raises(InputError, match="aliases"):
        load_yaml(lol, "lol.yaml")


def test_node_limit():
    with pytest.raises(InputError, match="more than 100 YAML nodes"):
        load_yaml("[" + ", ".join(["1"] * 200) + "]", "many.yaml", max_nodes=100)


@pytest.mark.parametrize(
    "patch, field",
    [("faults: [{onset_s: 1, bias_left_mps: 1e308}]", "faults[0].bias_left_mps"),
     ("dynamic_obstacles: [{shape: {type: circle, center: [1, 1], radius: 0.1}, speed_mps: 1e308}]",
      "dynamic_obstacles[0].speed_mps"),
     ("seed: " + "9" * 5000, ""),
     ("seed: 99999999999999999999", "seed"),
     ("world: {map: {file: x.map, resolution_m: 1e308}}", "world.map.resolution_m"),
     ("waypoints: [{x_m: 1e20, y_m: 0}]", "waypoints[0].x_m")],
)
def test_numbers_that_would_break_the_simulator_fail_at_load(tmp_path, patch, field):
    p = tmp_path / "s.yaml"
    p.write_text("start: {x_m: 0, y_m: 0}\ngoal: {x_m: 1, y_m: 0}\n" + patch + "\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}: {field}") and "\n" not in msg and len(msg) < 400


@pytest.mark.parametrize("args, needle", [
    (["run", "default", "--seed", "9" * 5000], "--seed"),
    (["run", "default", "--seed", "-1"], "--seed"),
    (["plan", "x.yaml", "--start=-1,0", "--goal", "1e20,0"], ""),
])
def test_cli_numbers_give_the_one_line_error(args, needle, capsys):
    from ftnav.cli import main

    try:
        code = main(args)
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("ftnav: error: ") and needle in err[0]


def test_a_mapping_of_too_many_keys_is_refused_before_it_is_built():
    text = "\n".join(f"k{i}: {i}" for i in range(10_001))
    with pytest.raises(InputError, match="line 10001: a mapping of more than 10000 keys"):
        load_yaml(text, "big.yaml")
    assert len(load_yaml("a: [" + ", ".join(["1"] * 20_000) + "]", "long.yaml")["a"]) == 20_000  # lists may be long


def test_plan_coordinates_of_400_digits_are_a_clean_error():
    from ftnav.planning.plan_cli import _pair

    with pytest.raises(InputError, match="--start: must be finite and within"):
        _pair("9" * 400 + ",0", "--start", True)
    with pytest.raises(InputError, match="--goal: must be finite"):
        _pair("nan,0", "--goal", False)
