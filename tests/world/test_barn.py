"""BARN worlds: every world loads and agrees with the data README's facts; the challenge score."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import binary_dilation

from ftnav.errors import InputError, MapFormatError, ScenarioError
from ftnav.robot.diffdrive import preset
from ftnav.world.barn import (
    BARN_PUBLIC_TEST50,
    BarnRules,
    barn_circles,
    barn_path_length,
    barn_rules,
    barn_score,
    barn_status,
    barn_world,
    find_barn_dir,
    parse_barn_ref,
    rasterize_cylinders,
    read_challenge_results,
)
from ftnav.world.barn_cli import parse_world_selection
from ftnav.world.world import World

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "barn"
needs_data = pytest.mark.skipif(
    not (DATA / "cylinders" / "world_0.csv").is_file(), reason=f"BARN data not found at {DATA}"
)


def _csv(name: str) -> dict[int, dict[str, str]]:
    with open(DATA / name, newline="") as f:
        return {int(r["world"]): r for r in csv.DictReader(f)}


@pytest.fixture(scope="module")
def worlds():
    return [barn_world(i, DATA) for i in range(300)]


@pytest.fixture(scope="module")
def npz():
    with np.load(DATA / "barn_grids.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@needs_data
def test_all_worlds_load_with_readme_geometry(worlds, npz):
    report = _csv("extraction_report.csv")
    for w in worlds:
        rep = report[w.index]
        assert w.cylinders.shape == (int(rep["n_cylinders"]), 3)
        assert np.all(w.cylinders[:, 2] == 0.075)
        pen = w.cylinders[:, 1] < 5.1
        assert pen.sum() == 96 and np.all(w.is_wall[pen])
        # the pen: back wall at y = 0.075, side walls at x = -0.075 and x = -4.425
        back = np.isclose(w.cylinders[:, 1], 0.075)
        assert back.sum() == 30
        sides = pen & ~back
        assert set(np.round(w.cylinders[sides, 0], 6).tolist()) == {-0.075, -4.425}
        # every field cylinder sits on a grid cell centre and that cell is an obstacle
        f = w.cylinders[~pen]
        r = (f[:, 0] + 4.425) / 0.15
        c = (f[:, 1] - 5.175) / 0.15
        assert np.allclose(r, np.round(r), atol=1e-6) and np.allclose(c, np.round(c), atol=1e-6)
        r, c = np.round(r).astype(int), np.round(c).astype(int)
        placed = np.zeros((30, 30), dtype=bool)
        placed[r, c] = True
        assert np.array_equal(placed, npz["cylinders_placed"][w.index].astype(bool))
        grid_rc = w.grid.data.T  # data[c, r] -> [r, c]
        assert np.array_equal(grid_rc, npz["grid"][w.index].astype(bool))
        assert int(grid_rc.sum()) == int(rep["n_obstacle_cells"])
        assert np.all(grid_rc[0]) and np.all(grid_rc[29])  # side rows
        assert np.all(w.is_wall[~pen][np.isin(r, [0, 29])])
        assert not np.any(w.is_wall[~pen][~np.isin(r, [0, 29])])
        # cells without a cylinder are interior: all 8 neighbours are obstacles
        interior = grid_rc & ~placed
        assert int(interior.sum()) == int(rep["n_interior_inferred"])
        padded = np.pad(grid_rc, 1, constant_values=False)
        for rr, cc in zip(*np.nonzero(interior), strict=True):
            assert padded[rr:rr + 3, cc:cc + 3].all()


@needs_data
def test_grid_frame_matches_cylinder_centres(worlds):
    w = worlds[0]
    assert w.grid.shape == (30, 30) and w.grid.resolution_m == 0.15
    assert w.grid.origin_xy_m == pytest.approx((-4.5, 5.1))
    assert w.grid.extent_m == pytest.approx((-4.5, 0.0, 5.1, 9.6))
    f = w.cylinders[w.cylinders[:, 1] > 5.1]
    ix, iy, ok = w.grid.world_to_cell(f[:, :2])
    assert ok.all() and w.grid.data[iy, ix].all()


@needs_data
def test_reference_paths_and_scorer_lengths(worlds, npz):
    index = _csv("barn_world_index.csv")
    cspace = binary_dilation(npz["grid"].astype(bool), structure=np.ones((1, 5, 5), bool))
    assert np.array_equal(cspace, npz["cspace"].astype(bool))
    for w in worlds:
        p = w.path_rc
        off = npz["path_offsets"]
        assert np.array_equal(p, npz["paths_concat"][off[w.index]:off[w.index + 1]])
        assert p[0, 1] == 0 and p[-1, 1] == 29 and np.array_equal(p[0], p[1])
        assert not cspace[w.index][p[:, 0], p[:, 1]].any()
        row = index[w.index]
        assert len(p) == int(row["path_points"])
        assert w.path_length_m == pytest.approx(float(row["path_length_m_init_x_-2.25"]), abs=6e-5)
        assert w.optimal_time_s == pytest.approx(w.path_length_m / 2.0)
        old = barn_path_length(p, barn_rules("2022"))
        assert old == pytest.approx(float(row["path_length_m_init_x_-2.0"]), abs=6e-5)
    assert BARN_PUBLIC_TEST50 == tuple(i for i in index if index[i]["in_public_test50"] == "1")


@needs_data
def test_start_and_goal_are_clear_for_a_jackal(worlds):
    radius = preset("jackal").radius_m
    for w in worlds:
        assert w.start_pose.tolist() == [-2.25, 3.0, 1.57]
        assert w.goal_xy_m.tolist() == [-2.25, 13.0]
        for xy in (w.start_pose[:2], w.goal_xy_m):
            gap = np.hypot(*(w.cylinders[:, :2] - xy).T) - w.cylinders[:, 2]
            assert gap.min() > radius
        assert len(barn_circles(w)) == len(w.cylinders)
        # the Jackal's polygon at the start pose is clear of every cylinder
        assert World(barn_circles(w)).footprint_obstacle(preset("jackal").footprint.points_m, w.start_pose) is None
        assert w.rules.goal_tolerance_m == 1.0 and w.rules.time_limit_s == 100.0


@needs_data
def test_dwa_baseline_recomputes_readme_numbers():
    res = read_challenge_results(DATA / "baselines" / "dwa_out_challenge_main.txt")
    assert len(res["world"]) == 500 and set(res["world"].tolist()) == set(BARN_PUBLIC_TEST50)
    assert res["success"].mean() == pytest.approx(0.850)
    assert res["collided"].mean() == pytest.approx(0.056)
    assert res["timeout"].mean() == pytest.approx(0.094)
    # the README averages per world first, then over worlds (34.09 s; 33.15 s pooled)
    ok, t, world = res["success"], res["time_s"], res["world"]
    per_world_t = [t[ok & (world == i)].mean() for i in BARN_PUBLIC_TEST50
                   if (ok & (world == i)).any()]
    assert np.mean(per_world_t) == pytest.approx(34.09, abs=0.005)
    ot = {i: barn_world(i, DATA, protocol="2022").optimal_time_s for i in BARN_PUBLIC_TEST50}
    for lower, expected in ((4.0, 0.1580), (2.0, 0.1592)):
        per_run = [barn_score(bool(s), t, ot[int(w)], collided=bool(c), lower_clip_factor=lower)
                   for w, s, c, t in zip(res["world"], res["success"], res["collided"],
                                         res["time_s"], strict=True)]
        per_world = [np.mean([s for s, w in zip(per_run, res["world"], strict=True) if w == i])
                     for i in BARN_PUBLIC_TEST50]
        assert np.mean(per_world) == pytest.approx(expected, abs=5e-5)


def test_score_formula_hand_values():
    assert barn_score(True, 20.0, 5.0) == pytest.approx(0.25)
    assert barn_score(True, 1.0, 5.0) == pytest.approx(0.5)  # lower clip 2 OT
    assert barn_score(True, 1.0, 5.0, lower_clip_factor=4.0) == pytest.approx(0.25)
    assert barn_score(True, 99.0, 5.0) == pytest.approx(0.125)  # upper clip 8 OT
    assert barn_score(False, 20.0, 5.0) == 0.0
    assert barn_score(True, 20.0, 5.0, collided=True) == 0.0
    assert barn_score(False, float("nan"), 5.0) == 0.0
    with pytest.raises(ValueError):
        barn_score(True, 20.0, 0.0)
    with pytest.raises(ValueError):
        barn_score(True, float("inf"), 5.0)


def test_status_and_rules():
    r = BarnRules()
    assert barn_status(1.0, False, 10.0, r) == "success"
    assert barn_status(1.01, False, 10.0, r) == "running"
    assert barn_status(0.5, True, 10.0, r) == "collided"
    assert barn_status(0.5, False, 100.0, r) == "timeout"
    assert barn_rules("2022").goal_xy_m == (-2.0, 13.0)
    with pytest.raises(ValueError):
        barn_rules("2019")


def test_parse_barn_ref():
    assert parse_barn_ref("barn:0") == 0 and parse_barn_ref("barn:299") == 299
    for bad in ("barn:300", "barn:-1", "barn:", "barn", "moving:3", "barn:1.5"):
        with pytest.raises(ScenarioError):
            parse_barn_ref(bad)


def test_find_barn_dir(tmp_path, monkeypatch):
    monkeypatch.delenv("FTNAV_BARN_DIR", raising=False)
    with pytest.raises(InputError, match="FTNAV_BARN_DIR") as e:
        find_barn_dir()
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match="no cylinders/"):
        find_barn_dir(tmp_path)
    for sub in ("cylinders", "grids", "path_files"):
        (tmp_path / sub).mkdir()
    assert find_barn_dir(tmp_path) == tmp_path
    monkeypatch.setenv("FTNAV_BARN_DIR", str(tmp_path))
    assert find_barn_dir() == tmp_path
    with pytest.raises(InputError, match="not a directory"):
        find_barn_dir(tmp_path / "nope")
    with pytest.raises(InputError, match="index"):
        barn_world(300, tmp_path)
    with pytest.raises(InputError, match="index"):
        barn_world(True, tmp_path)


GOOD_CSV = "x,y,radius,kind\n-0.075,0.075,0.075,wall\n-1.0,6.0,0.075,obstacle\n"
GOOD_GRID = "\n".join(["1" * 30] + ["0" * 30] * 28 + ["1" * 30]) + "\n"


def _fake_dir(tmp_path: Path, csv_text=GOOD_CSV, grid_text=GOOD_GRID, path=None) -> Path:
    for sub in ("cylinders", "grids", "path_files"):
        (tmp_path / sub).mkdir(exist_ok=True)
    (tmp_path / "cylinders" / "world_3.csv").write_text(csv_text)
    (tmp_path / "grids" / "grid_3.txt").write_text(grid_text)
    p = np.array([[15, 0], [15, 0], [15, 29]]) if path is None else path
    if isinstance(p, bytes):
        (tmp_path / "path_files" / "path_3.npy").write_bytes(p)
    else:
        np.save(tmp_path / "path_files" / "path_3.npy", p)
    return tmp_path


def test_fake_world_loads(tmp_path):
    w = barn_world(3, _fake_dir(tmp_path))
    assert w.cylinders.shape == (2, 3) and w.is_wall.tolist() == [True, False]
    assert w.grid.data.dtype == bool and int(w.grid.data.sum()) == 60
    assert not w.cylinders.flags.writeable


@pytest.mark.parametrize(
    ("which", "kwargs", "field"),
    [
        ("cylinders", {"csv_text": "a,b,c,d\n"}, "line 1"),
        ("cylinders", {"csv_text": ""}, "line 1"),
        ("cylinders", {"csv_text": GOOD_CSV + "1,2,3\n"}, "line 4"),
        ("cylinders", {"csv_text": GOOD_CSV + "1,x,0.1,wall\n"}, "line 4"),
        ("cylinders", {"csv_text": GOOD_CSV + "1,2,-0.1,wall\n"}, "line 4"),
        ("cylinders", {"csv_text": GOOD_CSV + "1,inf,0.1,wall\n"}, "line 4"),
        ("cylinders", {"csv_text": GOOD_CSV + "1,2,0.1,tree\n"}, "line 4"),
        ("cylinders", {"csv_text": "x,y,radius,kind\n"}, "line 2"),
        ("grids", {"grid_text": GOOD_GRID[:-32]}, "line 30"),
        ("grids", {"grid_text": GOOD_GRID.replace("0" * 30, "0" * 29 + "2", 1)}, "line 2"),
        ("grids", {"grid_text": GOOD_GRID.replace("0" * 30, "0" * 29, 1)}, "line 2"),
        ("path_files", {"path": b"not an npy file"}, "file"),
        ("path_files", {"path": np.array([[1.5, 0.0], [2.0, 29.0]])}, "dtype"),
        ("path_files", {"path": np.array([1, 2, 3])}, "shape"),
        ("path_files", {"path": np.array([[0, 0], [30, 29]])}, "cells"),
    ],
)
def test_malformed_world_files_name_file_and_line(tmp_path, which, kwargs, field):
    _fake_dir(tmp_path, **kwargs)
    with pytest.raises(MapFormatError) as e:
        barn_world(3, tmp_path)
    assert Path(e.value.file).parent.name == which
    assert e.value.field == field
    assert "\n" not in str(e.value)


def test_malformed_results_file(tmp_path):
    f = tmp_path / "res.txt"
    f.write_text("0 1 0 0 20.0 1.0\n0 1 0 x 20.0\n")
    with pytest.raises(MapFormatError, match="line 2"):
        read_challenge_results(f)
    f.write_text("0 2 0 0 20.0\n")
    with pytest.raises(MapFormatError, match="line 1"):
        read_challenge_results(f)


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(-2.0, 2.0), cy=st.floats(-2.0, 2.0), r=st.floats(0.01, 0.8),
    res=st.sampled_from([0.05, 0.1, 0.25]),
    u=st.floats(0.0, 1.0), phi=st.floats(-np.pi, np.pi),
)
def test_rasterized_disc_covers_every_point_of_the_disc(cx, cy, r, res, u, phi):
    g = rasterize_cylinders([[cx, cy, r]], res, (-3.0, 3.0, -3.0, 3.0))
    rho = 0.999 * r * np.sqrt(u)
    p = np.array([[cx + rho * np.cos(phi), cy + rho * np.sin(phi)]])
    ix, iy, ok = g.world_to_cell(p)
    assert ok[0] and g.data[iy[0], ix[0]]
    # no occupied cell lies farther than r from the centre
    occ_iy, occ_ix = np.nonzero(g.data)
    x0 = -3.0 + occ_ix * res
    y0 = -3.0 + occ_iy * res
    dx = np.clip(cx, x0, x0 + res) - cx
    dy = np.clip(cy, y0, y0 + res) - cy
    assert np.all(np.hypot(dx, dy) <= r + 1e-9)


def test_world_selection():
    assert parse_world_selection("all") == tuple(range(300))
    assert parse_world_selection(" 5-7 , 1 ") == (1, 5, 6, 7)
    assert parse_world_selection("TEST50") == BARN_PUBLIC_TEST50
    for bad in ("", "7-3", "0-300", "a", "1,,2", "-4"):
        with pytest.raises(InputError, match="worlds"):
            parse_world_selection(bad)
