"""MovingAI .map / .map.scen loader: layouts, CRLF, coordinates, malformed files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftnav.errors import MapFormatError
from ftnav.world.movingai import (
    cell_to_movingai,
    load_map,
    load_scen,
    movingai_to_cell,
    parse_map,
    parse_scen,
)

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "movingai"
MAP = "type octile\nheight 3\nwidth 4\nmap\n.@..\nT.GS\n..OW\n"


def test_parse_map_flips_rows_and_classifies_chars():
    g = parse_map(MAP)
    assert g.shape == (3, 4)
    assert g.resolution_m == 1.0
    # MovingAI row 0 (top) ".@.." is our bottom row iy = 2
    assert g.data[2].tolist() == [False, True, False, False]
    assert g.data[1].tolist() == [True, False, False, False]  # "T.GS": T blocked, G/S free
    assert g.data[0].tolist() == [False, False, True, True]  # "..OW"
    x, y = 1, 0  # the '@'
    ix, iy = movingai_to_cell(x, y, 3)
    assert g.data[iy, ix]
    assert tuple(int(v) for v in cell_to_movingai(ix, iy, 3)) == (x, y)


def test_crlf_equals_lf(tmp_path):
    p = tmp_path / "m.map"
    p.write_bytes(MAP.replace("\n", "\r\n").encode())
    assert np.array_equal(load_map(p).data, parse_map(MAP).data)


def test_scen_both_layouts_and_crlf():
    new = "version 1\r\n0\tmaps/x.map\t4\t3\t0\t0\t3\t2\t3.82842712\r\n"
    old = "version 1.0\n1 maps/x.map 4 3 0 0 3 2 3.83\n"
    a, b = parse_scen(new)[0], parse_scen(old)[0]
    assert a.start_xy == b.start_xy == (0, 0)
    assert a.goal_xy == b.goal_xy == (3, 2)
    assert a.optimal_length == pytest.approx(3.82842712)
    assert b.bucket == 1 and b.optimal_length == 3.83


@pytest.mark.parametrize(
    "text, field",
    [
        ("type tile\nheight 1\nwidth 1\nmap\n.\n", "type"),
        ("type octile\nheight x\nwidth 1\nmap\n.\n", "height"),
        ("type octile\nheight 1\nwidth -2\nmap\n.\n", "width"),
        ("type octile\nheight 1\nwidth 1\nmop\n.\n", "map"),
        ("type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "map"),  # truncated
        ("type octile\nheight 2\nwidth 2\nmap\n..\n.\n", "map"),  # short row
        ("type octile\nheight 1\nwidth 2\nmap\n.x\n", "map"),  # bad char
        ("type octile\nheight 1\n", "header"),
    ],
)
def test_malformed_map(text, field):
    with pytest.raises(MapFormatError) as e:
        parse_map(text, file="bad.map")
    assert e.value.file == "bad.map" and e.value.field == field


@pytest.mark.parametrize(
    "text, field",
    [
        ("version 2\n", "version"),
        ("version 1\n0\tm\t4\t3\t0\t0\t3\t2\t1.0\n0\tm\t4\t3\t0\t0\t3\n", "line 3"),
        ("version 1\n0\tm\t4\t3\t0\t0\t9\t2\t1.0\n", "line 2"),  # goal outside
        ("version 1\n0\tm\t4\t3\t0\t0\t3\t2\tabc\n", "line 2"),
        ("version 1.0\n0 m 4 3 0 0 3 2\n", "line 2"),
    ],
)
def test_malformed_scen(text, field):
    with pytest.raises(MapFormatError) as e:
        parse_scen(text, file="bad.scen")
    assert e.value.field == field
    assert str(e.value).startswith("bad.scen: " + field)


def test_missing_file_is_typed(tmp_path):
    with pytest.raises(MapFormatError):
        load_map(tmp_path / "nope.map")


@pytest.mark.skipif(not DATA.is_dir(), reason="shared MovingAI data not found at ../shared/data")
def test_shared_files_load():
    for m in sorted(DATA.glob("*.map")):
        g = load_map(m)
        sc = load_scen(str(m) + ".scen")
        assert len(sc) > 100
        H, W = g.shape
        assert all((s.width, s.height) == (W, H) for s in sc)
        s = sc[0]
        for xy in (s.start_xy, s.goal_xy):
            ix, iy = movingai_to_cell(*xy, H)
            assert not g.data[iy, ix], (m.name, xy)
