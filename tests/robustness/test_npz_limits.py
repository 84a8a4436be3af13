"""``.npz`` / ``.npy`` inputs: headers read before allocating, sizes over the limit refused,
only the required members read, object arrays refused, one-line ``FILE: FIELD: REASON``."""

import io
import struct
import zipfile

import numpy as np
import pytest

from ftnav.errors import InputError, MapFormatError
from ftnav.fileio import read_npy, read_npz


def _npy_bytes(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


def _fake_header(shape, descr="<f8") -> bytes:
    """A version-1.0 .npy header claiming ``shape``, followed by no data."""
    d = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape!r}, }}"
    pad = 64 - (10 + len(d) + 1) % 64
    h = (d + " " * pad + "\n").encode()
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h


def _zip(path, members: dict[str, bytes], compression=zipfile.ZIP_DEFLATED):
    with zipfile.ZipFile(path, "w", compression) as zf:
        for name, data in members.items():
            zf.writestr(name + ".npy", data)
    return path


def test_round_trip_and_only_the_named_members(tmp_path):
    p = _zip(tmp_path / "a.npz", {"a": _npy_bytes(np.arange(6.0).reshape(2, 3)), "junk": b"not an npy at all"})
    out = read_npz(p, ["a"])
    assert list(out) == ["a"] and out["a"].tolist() == [[0, 1, 2], [3, 4, 5]]
    with pytest.raises(InputError, match="junk: not a valid .npy array header"):
        read_npz(p, ["a"], None)  # reading every member does read the bad one


def test_a_huge_extra_member_is_never_decompressed(tmp_path):
    # 64 MiB of zeros compress to ~64 kB; the reader must not touch them
    p = tmp_path / "bomb.npz"
    with zipfile.ZipFile(p, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("a.npy", _npy_bytes(np.ones(3)))
        with zf.open("extra.npy", "w", force_zip64=True) as f:
            f.write(_fake_header((64 * 2**20,), "|u1"))
            chunk = bytes(2**20)
            for _ in range(64):
                f.write(chunk)
    assert read_npz(p, ["a"])["a"].tolist() == [1, 1, 1]
    with pytest.raises(InputError, match="extra: shape .* more than the"):
        read_npz(p, ["a", "extra"], max_array_bytes=2**20)


@pytest.mark.parametrize(
    ("shape", "match"),
    [((10**12,), "more than the"), ((10**6, 10**6, 10**6), "more than the"), ((-5,), "negative size"),
     ((3,), "truncated")],
)
def test_headers_that_lie_are_refused_before_allocation(tmp_path, shape, match):
    p = _zip(tmp_path / "h.npz", {"x": _fake_header(shape)})
    with pytest.raises(InputError, match=f"x: .*{match}"):
        read_npz(p, ["x"])
    q = tmp_path / "h.npy"
    q.write_bytes(_fake_header(shape))
    with pytest.raises(InputError, match=match):
        read_npy(q, "file")


def test_object_and_record_arrays_are_refused(tmp_path):
    obj = np.array([{"a": 1}, None], dtype=object)
    rec = np.zeros(2, dtype=[("a", "<f8"), ("b", "<i4")])
    p = _zip(tmp_path / "o.npz", {"obj": _npy_bytes(obj), "rec": _npy_bytes(rec)})
    for name in ("obj", "rec"):
        with pytest.raises(InputError, match=f"{name}: dtype .* not accepted") as e:
            read_npz(p, [name])
        assert "\n" not in str(e.value) and str(e.value).startswith(str(p))


def test_not_a_zip_missing_member_folder_and_fifo(tmp_path):
    import os

    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 truncated garbage")
    with pytest.raises(InputError, match="not a readable .npz archive"):
        read_npz(bad, ["a"])
    with pytest.raises(InputError, match="is a folder"):
        read_npz(tmp_path, ["a"])
    fifo = tmp_path / "f.npz"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        read_npz(fifo, ["a"])
    with pytest.raises(InputError, match="file not found"):
        read_npz(tmp_path / "none.npz", ["a"])


def test_trailing_bytes_after_the_data_are_refused(tmp_path):
    q = tmp_path / "t.npy"
    q.write_bytes(_npy_bytes(np.zeros(2)) + b"extra")
    with pytest.raises(InputError, match="more bytes after"):
        read_npy(q)


def test_barn_path_file_uses_the_helper(tmp_path):
    from ftnav.world.barn import _read_path

    q = tmp_path / "path_0.npy"
    q.write_bytes(_fake_header((10**12, 2), "<i8"))
    with pytest.raises(MapFormatError, match="path_0.npy: file: .*more than the"):
        _read_path(q)
    np.save(q, np.array([[0, 0], [1, 1]]))
    assert _read_path(q).tolist() == [[0, 0], [1, 1]]


def test_run_log_and_weights_use_the_helper(tmp_path):
    from ftnav.control.drnn import DRNN
    from ftnav.sim.log import RunLog

    p = _zip(tmp_path / "log.npz", {"t_s": _fake_header((10**11,))})
    with pytest.raises(InputError, match="t_s: .*more than the"):
        RunLog.load(p)
    w = _zip(tmp_path / "w.npz", {"WI": _fake_header((10**11,)), "WD": b"", "bias": b"", "WO": b"",
                                  "metadata": _npy_bytes(np.array("{}"))})
    with pytest.raises(InputError, match="WI: .*more than the"):
        DRNN.load(w)
    log = RunLog({"t_s": np.arange(3.0), "x": np.zeros((3, 2))}, {"k": 1})
    log.save(tmp_path / "ok.npz")
    back = RunLog.load(tmp_path / "ok.npz")
    assert back.metadata == {"k": 1} and back.arrays["x"].shape == (3, 2)
