"""Every file reader, fed malformed input: a typed one-line error or a valid result, never any
other exception (issue: bad input never crashes and never lies)."""

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ftnav.errors import FtnavError, InputError

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

GOOD_SCENARIO = {
    "name": "fuzz",
    "start": {"x_m": 0, "y_m": 0, "theta_deg": 0},
    "goal": {"x_m": 2, "y_m": 0},
    "world": {"obstacles": [{"type": "circle", "center": [1.0, 1.0], "radius": 0.2}]},
    "time_limit_s": 10,
}

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**6), 10**6), st.floats(allow_nan=True), st.text(max_size=8)
)
values = st.recursive(
    scalars,
    lambda c: st.one_of(st.lists(c, max_size=4), st.dictionaries(st.text(max_size=6), c, max_size=4)),
    max_leaves=10,
)


def _mutate(d, path, value):
    d = yaml.safe_load(yaml.safe_dump(d))
    node = d
    for k in path[:-1]:
        node = node[k] if isinstance(node, dict) and k in node else node
    if isinstance(node, dict):
        node[path[-1]] = value
    return d


FIELDS = [
    ("name",),
    ("start",),
    ("start", "x_m"),
    ("goal",),
    ("goal", "y_m"),
    ("world",),
    ("world", "obstacles"),
    ("time_limit_s",),
    ("control_dt_s",),
    ("physics_dt_s",),
    ("robot",),
    ("sensors",),
    ("navigator",),
    ("faults",),
    ("seed",),
    ("dynamic_obstacles",),
    ("bogus_key",),
]


def _check_one_line(e: Exception, file_hint: str) -> None:
    msg = str(e)
    assert "\n" not in msg and msg.startswith(file_hint), msg


@SETTINGS
@given(st.sampled_from(FIELDS), values)
def test_scenario_fields_fuzzed(tmp_path, field, value):
    from ftnav.scenario import load_scenario

    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(_mutate(GOOD_SCENARIO, field, value)))
    try:
        load_scenario(p)
    except FtnavError as e:
        _check_one_line(e, str(p))


@SETTINGS
@given(st.binary(max_size=300))
def test_scenario_random_bytes(tmp_path, data):
    from ftnav.scenario import load_scenario

    p = tmp_path / "s.yaml"
    p.write_bytes(data)
    try:
        load_scenario(p)
    except FtnavError as e:
        _check_one_line(e, str(p))


@SETTINGS
@given(st.binary(max_size=400))
def test_movingai_map_and_scen_random_bytes(tmp_path, data):
    from ftnav.world.movingai import load_map, load_scen

    for name, fn in (("m.map", load_map), ("m.map.scen", load_scen)):
        p = tmp_path / name
        p.write_bytes(data)
        try:
            fn(p)
        except FtnavError as e:
            _check_one_line(e, str(p))


@SETTINGS
@given(st.integers(1, 6), st.integers(1, 6), st.text(alphabet=".@T\n\r GSOW", max_size=60))
def test_movingai_truncated_maps(tmp_path, h, w, body):
    from ftnav.world.movingai import load_map

    p = tmp_path / "t.map"
    p.write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n{body}")
    try:
        g = load_map(p)
        assert g.data.shape == (h, w)
    except FtnavError as e:
        _check_one_line(e, str(p))


@SETTINGS
@given(
    st.binary(max_size=200),
    values,
    st.sampled_from(["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"]),
)
def test_ros_map_fuzzed(tmp_path, pgm, value, field):
    from ftnav.world.rosmap import load_ros_map

    (tmp_path / "m.pgm").write_bytes(b"P5\n4 3\n255\n" + bytes(12) if len(pgm) % 3 else pgm)
    doc = {
        "image": "m.pgm",
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "mode": "trinary",
    }
    doc[field] = value
    y = tmp_path / "m.yaml"
    y.write_text(yaml.safe_dump(doc))
    try:
        load_ros_map(y)
    except FtnavError as e:
        _check_one_line(e, str(tmp_path))  # names the yaml or the image file it points at


@SETTINGS
@given(st.binary(max_size=300))
def test_drnn_weight_file_random_bytes(tmp_path, data):
    from ftnav.control.drnn import DRNN

    p = tmp_path / "w.npz"
    p.write_bytes(data)
    with pytest.raises(InputError) as e:
        DRNN.load(p)
    _check_one_line(e.value, str(p))


def test_drnn_weight_file_with_wrong_arrays(tmp_path):
    from ftnav.control.drnn import DRNN

    p = tmp_path / "w.npz"
    buf = io.BytesIO()
    np.savez(buf, WI=np.zeros((2, 2)), WD=np.zeros(3))
    p.write_bytes(buf.getvalue())
    with pytest.raises(InputError, match=str(p)):
        DRNN.load(p)


def _barn_dir() -> Path | None:
    d = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "barn"
    return d if d.exists() else None


@pytest.mark.skipif(_barn_dir() is None, reason="shared BARN data not found at ../shared/data/barn")
@SETTINGS
@given(st.binary(max_size=200), st.sampled_from(["cylinders/world_0.csv", "grids/grid_0.txt"]))
def test_barn_files_corrupted(tmp_path, data, victim):
    import shutil

    from ftnav.world.barn import barn_world

    src = _barn_dir()
    dst = tmp_path / "barn"
    if not dst.exists():
        for sub in ("cylinders", "grids", "path_files"):
            (dst / sub).mkdir(parents=True)
        for rel in ("cylinders/world_0.csv", "grids/grid_0.txt", "path_files/path_0.npy"):
            shutil.copy(src / rel, dst / rel)
        for f in src.iterdir():
            if f.is_file():
                shutil.copy(f, dst / f.name)
    (dst / victim).write_bytes(data)
    try:
        barn_world(0, dst)
    except FtnavError as e:
        _check_one_line(e, "")


@pytest.mark.parametrize(
    "case",
    [["run", "{bad}"], ["run", "no_such_scenario_name"], ["run", "{tmp}/missing.yaml"],
     ["plan", "{bad_map}", "--start", "0,0", "--goal", "1,1"],
     ["batch", "random", "--seeds", "x", "--out", "{tmp}/o"]],
    ids=["bad-field", "unknown-name", "missing-file", "bad-map", "bad-seeds"],
)
def test_cli_bad_inputs_exit_2_one_line_no_traceback(tmp_path, case):
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: {x_m: 0, y_m: 0}\ngoal: {x_m: 1, y_m: 0}\ntime_limit_s: -3\n")
    bad_map = tmp_path / "bad.map"
    bad_map.write_text("type octile\nheight 2\nwidth 3\nmap\n..\n")
    args = [a.format(bad=bad, bad_map=bad_map, tmp=tmp_path) for a in case]
    r = subprocess.run([sys.executable, "-m", "ftnav.cli", *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, (args, r.returncode, r.stderr)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)


def test_cli_debug_shows_the_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: {x_m: 0, y_m: 0}\ngoal: {x_m: 1, y_m: 0}\ntime_limit_s: -3\n")
    r = subprocess.run(
        [sys.executable, "-m", "ftnav.cli", "--debug", "run", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode != 0 and "Traceback" in r.stderr
