"""Fuzzing the readers test_fuzz_readers.py does not cover: robot logs (CARMEN, BreezySLAM) and
``.npz`` / ``.npy`` structure (lying headers, odd dtypes, truncated data). Deterministic (the
project's hypothesis profile); a failing input found while exploring is kept under
``regressions/`` (see ``_readers.py``) and replayed by test_regressions.py."""

import io
import struct
import sys
import zipfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _readers import check_reader, keep_failing_input  # noqa: E402

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

FLASER = "FLASER 4 1.5 1.6 1.7 1.8 0.0 0.0 0.0 0.0 0.0 0.0 1.0 host 1.0\n"
ODOM = "ODOM 0.0 0.0 0.0 0.0 0.0 0.0 1.1 host 1.1\n"
BREEZY = "1000 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 " + " ".join(["1500"] * 8) + "\n"
TOKENS = st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "9" * 400, "x", "", "\x00",
                          "1.5", "FLASER", "ODOM", "ROBOTLASER1", "2147483648", "-0"])


def _mutate(text: str, edits: list[tuple[int, str]]) -> str:
    tok = text.split(" ")
    for i, t in edits:
        tok[i % len(tok)] = t
    return " ".join(tok)


def _check(reader: str, tmp_path: Path, name: str, data: bytes) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    try:
        check_reader(reader, p)
    except BaseException:
        keep_failing_input(reader, f"fuzz_{name}", data)
        raise


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 200), TOKENS), max_size=4), st.integers(1, 6), st.booleans())
def test_carmen_lines_mutated(tmp_path, edits, repeat, cut):
    text = _mutate((FLASER + ODOM) * repeat, edits)
    if cut:
        text = text[: len(text) * 2 // 3]
    _check("carmen", tmp_path, "m.log", text.encode())


@SETTINGS
@given(st.binary(max_size=400))
def test_carmen_and_breezyslam_random_bytes(tmp_path, data):
    _check("carmen", tmp_path, "r.log", data)
    _check("breezyslam", tmp_path, "r.dat", data)


@SETTINGS
@given(st.lists(st.tuples(st.integers(0, 40), TOKENS), max_size=4), st.integers(1, 5), st.booleans())
def test_breezyslam_lines_mutated(tmp_path, edits, repeat, cut):
    text = _mutate(BREEZY * repeat, edits)
    if cut:
        text = text[: len(text) * 2 // 3]
    _check("breezyslam", tmp_path, "m.dat", text.encode())


DESCRS = st.sampled_from(["<f8", "<i8", "|b1", "<U4", "|O", "<c16", "|S3", "<M8[s]", "[('a', '<f8')]", "<f2",
                          ">f8", "junk", "<f8)"])
SHAPES = st.one_of(st.tuples(st.integers(-3, 10)), st.tuples(st.integers(-1, 10), st.integers(-1, 3)),
                   st.tuples(st.integers(10**5, 10**13), st.just(2)), st.just(()), st.just("bad"))


def _header(shape, descr: str, version: int) -> bytes:
    d = f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': {shape!r}, }}".encode()
    if version == 1:
        return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(d) + 1) + d + b"\n"
    return b"\x93NUMPY" + bytes([version, 0]) + struct.pack("<I", len(d) + 1) + d + b"\n"


@SETTINGS
@given(SHAPES, DESCRS, st.sampled_from([1, 2, 3, 7]), st.integers(0, 200))
def test_npy_headers_that_lie(tmp_path, shape, descr, version, n_data):
    data = _header(shape, descr, version) + bytes(n_data)
    p = tmp_path / "path_0.npy"
    p.write_bytes(data)
    try:
        out = check_reader("npy", p)
        assert out is None or (out.ndim == 2 and out.shape[1] == 2)
    except BaseException:
        keep_failing_input("npy", "fuzz_header.npy", data)
        raise


@SETTINGS
@given(st.sampled_from(["WI", "WD", "bias", "WO", "metadata"]), SHAPES, DESCRS, st.integers(0, 64))
def test_drnn_weight_members_that_lie(tmp_path, member, shape, descr, n_data):
    src = Path(__file__).resolve().parents[2] / "src" / "ftnav" / "data" / "drnn_default.npz"
    buf = io.BytesIO()
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(buf, "w") as zout:
        for n in zin.namelist():
            zout.writestr(n, _header(shape, descr, 1) + bytes(n_data) if n == member + ".npy" else zin.read(n))
    data = buf.getvalue()
    p = tmp_path / "w.npz"
    p.write_bytes(data)
    try:
        out = check_reader("drnn_weights", p)
        assert out is None  # every lying member must be refused
    except BaseException:
        keep_failing_input("drnn_weights", "fuzz_member.npz", data)
        raise


def test_packaged_weights_still_load(tmp_path):
    src = Path(__file__).resolve().parents[2] / "src" / "ftnav" / "data" / "drnn_default.npz"
    p = tmp_path / "w.npz"
    p.write_bytes(src.read_bytes())
    net = check_reader("drnn_weights", p)
    assert net is not None and np.all(np.isfinite(net.WI_))
