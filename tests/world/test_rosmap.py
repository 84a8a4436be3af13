"""ROS map_server maps: the shared Nav2 maps' counts, round trips, malformed files."""

from __future__ import annotations

import csv
import io
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ftnav.errors import InputError, MapFormatError
from ftnav.world import rosmap
from ftnav.world.grid import Grid
from ftnav.world.rosmap import load_ros_map, occupancy_lut, read_pgm, save_ros_map, write_pgm

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "rosmaps"
needs_data = pytest.mark.skipif(
    not (DATA / "occupancy_counts_expected.tsv").is_file(),
    reason=f"shared ROS maps not found at {DATA}",
)

GOOD_YAML = (
    "image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)
GOOD_PGM = b"P5\n3 2\n255\n" + bytes([0, 205, 254, 254, 0, 205])


def _expected_rows() -> list[dict[str, str]]:
    if not (DATA / "occupancy_counts_expected.tsv").is_file():
        return []
    with open(DATA / "occupancy_counts_expected.tsv", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    return [r for r in rows if r["rule"].startswith("nav2")]


@needs_data
@pytest.mark.parametrize("row", _expected_rows(), ids=lambda r: r["map"])
def test_shared_map_counts_match_oracle(row):
    m = load_ros_map(DATA / f"{row['map']}.yaml")
    d = m.grid.data
    assert d.dtype == np.int8
    assert m.grid.shape == (int(row["height_px"]), int(row["width_px"]))
    assert int((d == 100).sum()) == int(row["n_occupied"])
    assert int((d == 0).sum()) == int(row["n_free"])
    assert int((d == -1).sum()) == int(row["n_unknown_or_scaled"])
    assert m.resolution_m == pytest.approx(float(row["resolution_m"]))
    assert m.negate is bool(int(row["negate"]))
    assert m.mode == row["mode"]
    assert m.grid.origin_xy_m == tuple(m.origin[:2])
    assert m.image_path.resolve() == (DATA / f"{row['map']}.pgm").resolve()


@needs_data
def test_shared_map_rows_are_flipped_and_round_trip(tmp_path):
    m = load_ros_map(DATA / "depot.yaml")
    px, _ = read_pgm(DATA / "depot.pgm")
    lut = occupancy_lut("trinary", False, 0.65, 0.25)
    assert np.array_equal(m.grid.data[0], lut[px[-1]])  # grid row 0 = last image row
    again = save_ros_map(m.grid, tmp_path / "depot.yaml", occupied_thresh=m.occupied_thresh,
                         free_thresh=m.free_thresh)
    back = load_ros_map(tmp_path / "depot.yaml")
    assert np.array_equal(back.grid.data, m.grid.data)
    assert np.array_equal(again.grid.data, m.grid.data)
    assert back.origin == m.origin and back.resolution_m == m.resolution_m


@needs_data
def test_negated_map_matches_inverted_image(tmp_path):
    m = load_ros_map(DATA / "100by100_20.yaml")
    assert m.negate
    # the same image inverted with negate 0 gives the same grid
    px, _ = read_pgm(DATA / "100by100_20.pgm")
    (tmp_path / "inv.pgm").write_bytes(write_pgm((255 - px).astype(np.uint8)))
    (tmp_path / "inv.yaml").write_text(GOOD_YAML.replace("m.pgm", "inv.pgm"))
    inv = load_ros_map(tmp_path / "inv.yaml")
    assert np.array_equal(inv.grid.data, m.grid.data)


def test_lut_follows_nav2_inclusive_thresholds():
    # threshold exactly on a grey level: 0.2 = 51/255 -> p >= occ and p <= free are inclusive
    lut = occupancy_lut("trinary", False, 0.8, 0.2)
    assert lut[255 - 51] == 0 and lut[255 - 52] == -1
    assert lut[255 - 204] == 100 and lut[255 - 203] == -1
    neg = occupancy_lut("trinary", True, 0.8, 0.2)
    assert neg[51] == 0 and neg[204] == 100
    sc = occupancy_lut("scale", False, 0.65, 0.196)
    inner = sc[(sc != 0) & (sc != 100)]
    assert inner.min() >= 0 and inner.max() <= 100
    assert np.all(np.diff(sc.astype(int)) <= 0)  # darker never less occupied
    raw = occupancy_lut("raw", False, 0.65, 0.196)
    assert raw[:101].tolist() == list(range(101)) and set(raw[101:].tolist()) == {-1}


@pytest.mark.parametrize("fmt", ["pgm", "png"])
@pytest.mark.parametrize("negate", [False, True])
def test_trinary_round_trip(tmp_path, fmt, negate):
    rng = np.random.default_rng(1)
    data = rng.choice(np.array([-1, 0, 100], dtype=np.int8), size=(7, 5))
    g = Grid(data, 0.1, (-1.5, 2.25), 0.3)
    save_ros_map(g, tmp_path / "t.yaml", fmt, negate=negate)
    m = load_ros_map(tmp_path / "t.yaml")
    assert np.array_equal(m.grid.data, data)
    assert m.origin == (-1.5, 2.25, 0.3) and m.grid.origin_yaw_rad == 0.3
    assert m.negate is negate and m.mode == "trinary"
    assert m.image_path.name == f"t.{fmt}"


def test_trinary_save_thresholds_intermediate_values_like_map_saver(tmp_path):
    g = Grid(np.array([[10, 19, 20, 64, 65, 99]], dtype=np.int8), 1.0)
    out = save_ros_map(g, tmp_path / "t.yaml", free_thresh=0.196)
    assert out.grid.data.tolist() == [[0, 0, 0, -1, 100, 100]]
    assert load_ros_map(tmp_path / "t.yaml").grid.data.tolist() == out.grid.data.tolist()


def test_scale_round_trip_png_with_unknown_and_pgm(tmp_path):
    data = np.arange(-1, 101, dtype=np.int8).reshape(6, 17)
    g = Grid(data, 0.05)
    save_ros_map(g, tmp_path / "s.yaml", "png", "scale")
    assert np.array_equal(load_ros_map(tmp_path / "s.yaml").grid.data, data)
    known = Grid(np.where(data < 0, 0, data).astype(np.int8), 0.05)
    for negate in (False, True):
        save_ros_map(known, tmp_path / "p.yaml", "pgm", "scale", negate=negate)
        assert np.array_equal(load_ros_map(tmp_path / "p.yaml").grid.data, known.data)
    with pytest.raises(ValueError, match="png"):
        save_ros_map(g, tmp_path / "bad.yaml", "pgm", "scale")


def test_raw_round_trip_all_values(tmp_path):
    data = np.arange(-1, 101, dtype=np.int8).reshape(17, 6)
    save_ros_map(Grid(data, 0.05), tmp_path / "r.yaml", mode="raw", negate=True)
    m = load_ros_map(tmp_path / "r.yaml")
    assert np.array_equal(m.grid.data, data) and m.mode == "raw"


def test_bool_grid_saves_as_free_and_occupied(tmp_path):
    occ = np.array([[True, False], [False, False]])
    save_ros_map(Grid(occ, 0.5), tmp_path / "b.yaml")
    assert load_ros_map(tmp_path / "b.yaml").grid.data.tolist() == [[100, 0], [0, 0]]


def test_save_rejects_bad_grids_and_options(tmp_path):
    with pytest.raises(ValueError, match="cell values"):
        save_ros_map(Grid(np.array([[5, -7]], dtype=np.int8), 1.0), tmp_path / "x.yaml")
    with pytest.raises(ValueError, match="dtype"):
        save_ros_map(Grid(np.zeros((2, 2)), 1.0), tmp_path / "x.yaml")
    ok = Grid(np.zeros((2, 2), dtype=np.int8), 1.0)
    with pytest.raises(InputError, match="image_format"):
        save_ros_map(ok, tmp_path / "x.yaml", "jpg")
    with pytest.raises(InputError, match="free_thresh"):
        save_ros_map(ok, tmp_path / "x.yaml", free_thresh=0.7)
    assert not list(tmp_path.iterdir())  # nothing half-written


def test_sixteen_bit_and_ascii_pgm(tmp_path):
    px = np.array([[0, 65535], [32896, 257]], dtype=">u2")
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n65535\n" + px.tobytes())
    (tmp_path / "m.yaml").write_text(GOOD_YAML.replace("negate: 0", "negate: 0\nmode: raw"))
    # raw: 16-bit values scaled to 8 bit (0, 255, 128, 1), then bottom row first
    assert load_ros_map(tmp_path / "m.yaml").grid.data.tolist() == [[-1, 1], [0, -1]]
    (tmp_path / "m.pgm").write_bytes(b"P2\n# comment\n2 2 15\n0 15\n8 15\n")
    assert load_ros_map(tmp_path / "m.yaml").grid.data.tolist() == [[-1, -1], [0, -1]]


def test_png_alpha_and_colour(tmp_path):
    from PIL import Image

    la = np.zeros((1, 3, 2), dtype=np.uint8)
    la[0, :, 0] = [254, 254, 0]
    la[0, :, 1] = [255, 0, 255]  # the middle pixel is transparent
    Image.fromarray(la).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(GOOD_YAML.replace("m.pgm", "m.png"))
    assert load_ros_map(tmp_path / "m.yaml").grid.data.tolist() == [[0, -1, 100]]
    rgb = np.array([[[255, 255, 255], [0, 0, 0], [205, 205, 205], [255, 0, 0]]], dtype=np.uint8)
    Image.fromarray(rgb).save(tmp_path / "m.png")
    # red: luma 76 -> p = 0.70 -> occupied
    assert load_ros_map(tmp_path / "m.yaml").grid.data.tolist() == [[0, 100, -1, 100]]


def test_missing_pillow_gives_clear_errors(tmp_path, monkeypatch):
    from PIL import Image

    Image.fromarray(np.zeros((2, 2), dtype=np.uint8)).save(tmp_path / "m.png")
    (tmp_path / "m.yaml").write_text(GOOD_YAML.replace("m.pgm", "m.png"))
    monkeypatch.setattr(rosmap, "_pil", lambda: None)
    with pytest.raises(MapFormatError, match="Pillow") as e:
        load_ros_map(tmp_path / "m.yaml")
    assert e.value.file.endswith("m.png")
    with pytest.raises(InputError, match="Pillow"):
        save_ros_map(Grid(np.zeros((2, 2), dtype=np.int8), 1.0), tmp_path / "o.yaml", "png")


def test_yaml_quirks_that_nav2_accepts(tmp_path):
    (tmp_path / "m.pgm").write_bytes(GOOD_PGM)
    text = GOOD_YAML.replace("0.05", "5e-2").replace("negate: 0", "negate: false")
    (tmp_path / "m.yaml").write_text(text + "extra_field: 3\n")
    m = load_ros_map(tmp_path / "m.yaml")
    assert m.resolution_m == 0.05 and m.negate is False and m.extra_keys == ("extra_field",)
    abs_yaml = GOOD_YAML.replace("m.pgm", str(tmp_path / "m.pgm"))
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "a.yaml").write_text(abs_yaml)
    assert load_ros_map(sub / "a.yaml").grid.shape == (2, 3)


def _swap(key: str, value: str | None) -> str:
    lines = [ln for ln in GOOD_YAML.splitlines() if not ln.startswith(key + ":")]
    if value is not None:
        lines.append(f"{key}: {value}")
    return "\n".join(lines) + "\n"


BAD_YAMLS = [
    ("resolution", _swap("resolution", None)),
    ("resolution", _swap("resolution", "-0.05")),
    ("resolution", _swap("resolution", "0")),
    ("resolution", _swap("resolution", "abc")),
    ("resolution", _swap("resolution", ".nan")),
    ("resolution", _swap("resolution", "[0.05]")),
    ("image", _swap("image", None)),
    ("image", _swap("image", "''")),
    ("image", _swap("image", "[a, b]")),
    ("origin", _swap("origin", "[0, 0]")),
    ("origin", _swap("origin", "[0, x, 0]")),
    ("origin", _swap("origin", "7")),
    ("negate", _swap("negate", None)),
    ("negate", _swap("negate", "2")),
    ("negate", _swap("negate", "yes please")),
    ("occupied_thresh", _swap("occupied_thresh", None)),
    ("occupied_thresh", _swap("occupied_thresh", "1.5")),
    ("free_thresh", _swap("free_thresh", "0.9")),
    ("free_thresh", _swap("free_thresh", "-0.1")),
    ("mode", GOOD_YAML + "mode: ternary\n"),
    ("yaml", "- image: m.pgm\n- resolution: 0.05\n"),
    ("yaml", "just a string\n"),
    ("yaml", ""),
    ("yaml", "image: [unclosed\n"),
]


@pytest.mark.parametrize(("field", "text"), BAD_YAMLS)
def test_malformed_yaml_names_file_and_field(tmp_path, field, text):
    (tmp_path / "m.pgm").write_bytes(GOOD_PGM)
    (tmp_path / "m.yaml").write_text(text)
    with pytest.raises(MapFormatError) as e:
        load_ros_map(tmp_path / "m.yaml")
    assert e.value.file == str(tmp_path / "m.yaml")
    assert e.value.field == field
    assert "\n" not in str(e.value)


BAD_PGMS = [
    ("pixels", GOOD_PGM[:-1]),
    ("pixels", b"P5\n3 2\n255\n"),
    ("pixels", GOOD_PGM + b"junk"),
    ("magic", b"P6\n3 2\n255\n" + bytes(18)),
    ("magic", b"XX\n3 2\n255\n" + bytes(6)),
    ("magic", b""),
    ("width", b"P5\n-3 2\n255\n" + bytes(6)),
    ("width", b"P5\n0 2\n255\n"),
    ("height", b"P5\n3 x\n255\n" + bytes(6)),
    ("maxval", b"P5\n3 2\n0\n" + bytes(6)),
    ("maxval", b"P5\n3 2\n70000\n" + bytes(12)),
    ("maxval", b"P5\n3 2"),
    ("header", b"P53 2\n255\n" + bytes(6)),
    ("pixels", b"P5\n3 2\n100\n" + bytes([0, 0, 0, 0, 0, 101])),
    ("pixels", b"P2\n3 2\n255\n0 0 0 0 0\n"),
    ("pixels", b"P2\n3 2\n255\n0 0 0 0 0 256\n"),
    ("pixels", b"P2\n3 2\n255\n0 0 0 0 0 a\n"),
    ("image", None),  # image file missing
]


@pytest.mark.parametrize(("field", "payload"), BAD_PGMS)
def test_malformed_pgm_names_file_and_field(tmp_path, field, payload):
    if payload is not None:
        (tmp_path / "m.pgm").write_bytes(payload)
    (tmp_path / "m.yaml").write_text(GOOD_YAML)
    with pytest.raises(MapFormatError) as e:
        load_ros_map(tmp_path / "m.yaml")
    assert e.value.file == str(tmp_path / "m.pgm")
    assert e.value.field == field
    assert "\n" not in str(e.value)


def test_missing_yaml_and_garbage_png(tmp_path):
    with pytest.raises(MapFormatError) as e:
        load_ros_map(tmp_path / "none.yaml")
    assert e.value.field == "yaml" and "not found" in e.value.reason
    (tmp_path / "m.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 20)
    (tmp_path / "m.yaml").write_text(GOOD_YAML.replace("m.pgm", "m.png"))
    with pytest.raises(MapFormatError) as e:
        load_ros_map(tmp_path / "m.yaml")
    assert e.value.file.endswith("m.png") and e.value.field == "image"


def test_written_yaml_is_standard_and_pgm_is_readable(tmp_path):
    save_ros_map(Grid(np.zeros((2, 3), dtype=np.int8), 1e-5, (1e20, -0.0)), tmp_path / "s.yaml")
    import yaml

    doc = yaml.safe_load((tmp_path / "s.yaml").read_text())
    assert set(doc) == {"image", "mode", "resolution", "origin", "negate", "occupied_thresh",
                        "free_thresh"}
    assert isinstance(doc["resolution"], float) and doc["resolution"] == 1e-5
    assert doc["origin"] == [1e20, 0.0, 0.0] and doc["image"] == "s.pgm"
    px, maxval = read_pgm(tmp_path / "s.pgm")
    assert px.shape == (2, 3) and maxval == 255 and set(px.ravel().tolist()) == {254}


@settings(max_examples=40, deadline=None)
@given(
    data=arrays(np.int8, st.tuples(st.integers(1, 6), st.integers(1, 6)),
                elements=st.sampled_from([-1, 0, 100])),
    raw=arrays(np.int8, st.tuples(st.integers(1, 6), st.integers(1, 6)),
               elements=st.integers(-1, 100)),
    fmt=st.sampled_from(["pgm", "png"]),
    negate=st.booleans(),
    res=st.floats(1e-3, 10.0),
    ox=st.floats(-1e4, 1e4),
)
def test_random_grids_round_trip(data, raw, fmt, negate, res, ox):
    with tempfile.TemporaryDirectory() as d:
        g = Grid(data, res, (ox, -ox))
        save_ros_map(g, Path(d) / "g.yaml", fmt, negate=negate)
        m = load_ros_map(Path(d) / "g.yaml")
        assert np.array_equal(m.grid.data, data)
        assert m.resolution_m == res and m.grid.origin_xy_m == (ox, -ox)
        for mode in ("raw", "scale"):
            save_ros_map(Grid(raw, res), Path(d) / "r.yaml", "png", mode, negate=negate)
            assert np.array_equal(load_ros_map(Path(d) / "r.yaml").grid.data, raw)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=64))
def test_fuzzed_pgm_never_crashes(blob):
    try:
        px, maxval = read_pgm("fuzz.pgm", b"P5" + blob)
    except MapFormatError as e:
        assert e.file == "fuzz.pgm" and "\n" not in str(e)
    else:
        assert px.ndim == 2 and px.max() <= maxval


def test_write_pgm_rejects_non_uint8():
    with pytest.raises(ValueError):
        write_pgm(np.zeros((2, 2), dtype=np.int16))
    assert io.BytesIO(write_pgm(np.zeros((1, 1), np.uint8), "c")).read().startswith(b"P5\n# c\n")
