"""Animations of a finished run: frame counts read back with Pillow, overlays, errors."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

PIL_Image = pytest.importorskip("PIL.Image")

from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.factory import make_navigator  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402
from ftnav.viz.animate import AnimationError, frame_indices, write_animation  # noqa: E402


@pytest.fixture(scope="module")
def short_run():
    sc = load_scenario("default").with_overrides(time_limit_s=1.2)
    return run(sc, make_navigator("goto"), seed=0)


def _frames(path: Path) -> list[np.ndarray]:
    with PIL_Image.open(path) as im:
        out = []
        for i in range(im.n_frames):
            im.seek(i)
            out.append(np.asarray(im.convert("RGB")))
    return out


def test_gif_has_one_frame_per_step(short_run, tmp_path: Path) -> None:
    p = tmp_path / "run.gif"
    n = write_animation(short_run, p, dpi=40)
    k = short_run.log.n_steps
    assert n == k == 13
    frames = _frames(p)
    assert len(frames) == k
    assert frames[0].shape == (240, 240, 3)
    assert not np.array_equal(frames[0], frames[-1])  # the robot moved
    assert [f.name for f in tmp_path.iterdir()] == ["run.gif"]  # no temp file left


def test_subsampled_to_max_frames(short_run, tmp_path: Path) -> None:
    p = tmp_path / "sub.gif"
    assert write_animation(short_run, p, max_frames=5, dpi=30) == 5
    assert len(_frames(p)) == 5


@given(st.integers(1, 5000), st.integers(1, 400))
def test_frame_indices_rule(n: int, m: int) -> None:
    idx = frame_indices(n, m)
    assert idx.size == min(n, m)
    assert np.all(np.diff(idx) > 0)
    assert idx[-1] == n - 1
    if m > 1 or n == 1:
        assert idx[0] == 0


def _red_pixels(img: np.ndarray) -> int:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.sum((r > 170) & (g < 90) & (b < 90)))


def test_overlays_from_telemetry_and_histories(short_run, tmp_path: Path) -> None:
    log = short_run.log
    k = log.n_steps
    arrays = dict(log.arrays)
    occ = np.zeros((k - 1, 20), bool)  # one row short, as telemetry without the final sample
    occ[:, 8:12] = True
    arrays["tel/nav/occupied"] = occ
    arrays["tel/nav/gamma_desired_rad"] = np.full(k - 1, 0.4)
    arrays["tel/nav/gamma_ref_rad"] = np.zeros(k - 1)
    gs = np.full((k - 1, 2), np.nan)
    ge = np.full((k - 1, 2), np.nan)
    gs[:, 0], ge[:, 0], gs[:, 1], ge[:, 1] = 0, 7, 12, 19
    arrays["tel/nav/gap_start"], arrays["tel/nav/gap_end"] = gs, ge
    arrays["tel/diag/alarm"] = np.arange(k) >= 6
    maps = np.full((2, 32, 40), -1, np.int8)
    maps[1, :, :] = 0
    arrays["maps_t_s"], arrays["maps"] = np.array([0.0, 0.5]), maps
    arrays["plans_t_s"], arrays["plans/0"] = (
        np.array([0.0]),
        np.array([[0.0, 0.0], [1.4, 1.0], [2.8, 0.0]]),
    )
    meta = dict(log.metadata, map_grid={"resolution_m": 0.1, "origin_xy_m": [-0.6, -1.6]})
    res = type(short_run)(
        type(log)(arrays, meta),
        short_run.outcome,
        short_run.reason,
        short_run.scenario,
        "synthetic",
        0,
    )
    p = tmp_path / "over.gif"
    assert write_animation(res, p, dpi=40) == k
    frames = _frames(p)
    # the FAULT ALARM banner (red) appears exactly from step 6 on
    band = slice(0, 60)
    before = max(_red_pixels(f[band]) for f in frames[:6])
    after = min(_red_pixels(f[band]) for f in frames[6:])
    assert after > before + 100
    # the plan (magenta) is drawn
    f = frames[2].astype(int)
    assert np.sum((f[..., 0] > 200) & (f[..., 1] < 80) & (f[..., 2] > 200)) > 20


def test_unknown_format_and_missing_ffmpeg(
    short_run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(AnimationError, match=r"\.avi"):
        write_animation(short_run, tmp_path / "x.avi")
    from matplotlib.animation import FFMpegWriter

    monkeypatch.setattr(FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(AnimationError, match="ffmpeg"):
        write_animation(short_run, tmp_path / "x.mp4")
    assert list(tmp_path.iterdir()) == []


def _has_ffmpeg() -> bool:
    from matplotlib.animation import FFMpegWriter

    if FFMpegWriter.isAvailable():
        return True
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _has_ffmpeg(), reason="no ffmpeg program and no imageio-ffmpeg package")
def test_mp4_is_written(short_run, tmp_path: Path) -> None:
    p = tmp_path / "run.mp4"
    assert write_animation(short_run, p, dpi=40) == short_run.log.n_steps
    head = p.read_bytes()[:12]
    assert head[4:8] == b"ftyp"  # an MP4 container
