"""MovingAI grid-pathfinding benchmark files: ``.map`` and ``.map.scen``.

Format (Sturtevant 2012, movingai.com/benchmarks)::

    type octile
    height H
    width W
    map
    <H lines of W characters>

Passable characters are ``.``, ``G`` and ``S``; blocked ones are ``@``, ``O``, ``T`` and ``W``.
LF and CRLF line endings are both accepted.

Coordinates
-----------
MovingAI addresses a cell as ``(x, y)`` = (column, row) with ``(0, 0)`` at the *upper-left*
character of the file. ftnav's :class:`~ftnav.world.grid.Grid` indexes ``data[iy, ix]`` with row 0
at the *bottom* (Nav2 convention), so the loader flips the rows once::

    ix = x
    iy = H - 1 - y

:func:`movingai_to_cell` and :func:`cell_to_movingai` do this conversion (it is its own
inverse). The grid has ``resolution_m = 1.0`` and origin ``(0, 0)`` unless given, so the centre
of MovingAI cell ``(x, y)`` is the world point ``(x + 0.5, H - 1 - y + 0.5)`` m. Path costs are
invariant under the flip (8-connected moves with the no-corner-cutting rule are symmetric).

Scenario files come in two layouts: the current ``version 1`` (9 tab-separated fields per line:
``bucket map width height start_x start_y goal_x goal_y optimal_length``) and the older
``version 1.0`` (the same 9 fields separated by spaces). Malformed files raise
:class:`~ftnav.errors.MapFormatError` naming the file, the field (with the line number for a
scenario line) and the reason.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import MapFormatError
from ftnav.fileio import read_input_bytes
from ftnav.world.grid import Grid

__all__ = [
    "PASSABLE",
    "BLOCKED",
    "Scenario",
    "parse_map",
    "load_map",
    "parse_scen",
    "load_scen",
    "movingai_to_cell",
    "cell_to_movingai",
]

MAX_MAP_BYTES = 256 * 2**20
"""Largest MovingAI file read (bytes): 16k x 16k cells."""

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")

# Lookup table byte -> 0 free, 1 blocked, 2 invalid.
_LUT = np.full(256, 2, dtype=np.uint8)
for _c in PASSABLE:
    _LUT[ord(_c)] = 0
for _c in BLOCKED:
    _LUT[ord(_c)] = 1


@dataclass(frozen=True, slots=True)
class Scenario:
    """One MovingAI query, in MovingAI coordinates (column ``x``, row ``y`` from the top).

    Attributes
    ----------
    index : int
        0-based position of the query in the file.
    bucket : int
        Difficulty bucket as listed.
    map_name : str
        The map path as listed (publishers' paths vary; pair files by name instead).
    width, height : int
        Map size as listed (cells).
    start_xy, goal_xy : tuple of int
        ``(x, y)`` MovingAI cell coordinates.
    optimal_length : float
        Listed optimal path length (cell units: cardinal 1, diagonal sqrt(2)).
    """

    index: int
    bucket: int
    map_name: str
    width: int
    height: int
    start_xy: tuple[int, int]
    goal_xy: tuple[int, int]
    optimal_length: float


def movingai_to_cell(x: ArrayLike, y: ArrayLike, height: int) -> tuple[NDArray, NDArray]:
    """MovingAI ``(x, y)`` (column, row from the top) to ftnav cell ``(ix, iy)`` (row 0 at bottom).

    >>> ix, iy = movingai_to_cell(3, 0, height=10)
    >>> int(ix), int(iy)
    (3, 9)
    """
    return np.asarray(x, dtype=np.int64), (height - 1) - np.asarray(y, dtype=np.int64)


def cell_to_movingai(ix: ArrayLike, iy: ArrayLike, height: int) -> tuple[NDArray, NDArray]:
    """ftnav cell ``(ix, iy)`` to MovingAI ``(x, y)``; the inverse of :func:`movingai_to_cell`.

    >>> x, y = cell_to_movingai(3, 9, height=10)
    >>> int(x), int(y)
    (3, 0)
    """
    return np.asarray(ix, dtype=np.int64), (height - 1) - np.asarray(iy, dtype=np.int64)


def _header_value(file: str, line: str, key: str) -> int:
    parts = line.split()
    if len(parts) != 2 or parts[0] != key:
        raise MapFormatError(file, key, f"expected '{key} <int>', got {line!r}")
    try:
        value = int(parts[1])
    except ValueError:
        raise MapFormatError(file, key, f"not an integer: {parts[1]!r}") from None
    if value <= 0:
        raise MapFormatError(file, key, f"must be > 0, got {value}")
    return value


def parse_map(
    text: str | bytes,
    file: str = "<string>",
    resolution_m: float = 1.0,
    origin_xy_m: tuple[float, float] = (0.0, 0.0),
) -> Grid:
    """Parse the text of a MovingAI ``.map`` into a boolean :class:`Grid` (True = blocked).

    Rows are flipped so that ``data[iy, ix]`` follows the ftnav convention (see the module
    docstring: ``iy = H - 1 - y``).

    >>> g = parse_map("type octile\\nheight 2\\nwidth 3\\nmap\\n.@.\\nT..\\n")
    >>> g.data.astype(int).tolist()  # bottom row first
    [[1, 0, 0], [0, 1, 0]]
    """
    raw = text.encode("latin-1") if isinstance(text, str) else bytes(text)
    lines = raw.replace(b"\r\n", b"\n").split(b"\n")
    try:
        head = [ln.decode("ascii").strip() for ln in lines[:4]]
    except UnicodeDecodeError:
        raise MapFormatError(file, "header", "non-ASCII bytes in the header") from None
    if len(head) < 4:
        raise MapFormatError(file, "header", "truncated: fewer than 4 header lines")
    if head[0] != "type octile":
        raise MapFormatError(file, "type", f"expected 'type octile', got {head[0]!r}")
    height = _header_value(file, head[1], "height")
    width = _header_value(file, head[2], "width")
    if head[3] != "map":
        raise MapFormatError(file, "map", f"expected the line 'map', got {head[3]!r}")
    body = lines[4 : 4 + height]
    rest = lines[4 + height :]
    if len(body) < height or (len(body) == height and body[-1] == b"" and not rest):
        n = sum(1 for b in body if b)
        raise MapFormatError(file, "map", f"truncated: {n} rows for height {height}")
    if any(r.strip() for r in rest):
        raise MapFormatError(file, "map", f"more than height={height} rows of map data")
    for i, row in enumerate(body):
        if len(row) != width:
            raise MapFormatError(
                file, "map", f"row {i} (file line {i + 5}) has {len(row)} chars, width is {width}"
            )
    arr = _LUT[np.frombuffer(b"".join(body), dtype=np.uint8)].reshape(height, width)
    bad = np.argwhere(arr == 2)
    if bad.size:
        y, x = (int(v) for v in bad[0])
        raise MapFormatError(
            file,
            "map",
            f"unknown character {chr(body[y][x])!r} at x={x}, y={y} (file line {y + 5})",
        )
    return Grid(
        data=np.ascontiguousarray(arr[::-1] == 1),
        resolution_m=float(resolution_m),
        origin_xy_m=(float(origin_xy_m[0]), float(origin_xy_m[1])),
    )


def load_map(
    path: str | os.PathLike[str],
    resolution_m: float = 1.0,
    origin_xy_m: tuple[float, float] = (0.0, 0.0),
) -> Grid:
    """Read a MovingAI ``.map`` file into a boolean :class:`Grid` (see :func:`parse_map`)."""
    p = Path(path)
    raw = read_input_bytes(p, "file", MAX_MAP_BYTES, MapFormatError, "map file")
    return parse_map(raw, file=str(p), resolution_m=resolution_m, origin_xy_m=origin_xy_m)


def parse_scen(text: str | bytes, file: str = "<string>") -> list[Scenario]:
    """Parse a MovingAI ``.map.scen`` (``version 1`` tab-separated or ``version 1.0`` spaces).

    >>> s = parse_scen("version 1\\n0\\tm.map\\t3\\t2\\t0\\t0\\t2\\t1\\t2.41421356\\n")
    >>> s[0].start_xy, s[0].goal_xy, s[0].optimal_length
    ((0, 0), (2, 1), 2.41421356)
    """
    raw = text.decode("latin-1") if isinstance(text, bytes) else text
    lines = raw.replace("\r\n", "\n").split("\n")
    header = lines[0].strip() if lines else ""
    if header == "version 1":
        sep: str | None = "\t"
    elif header == "version 1.0":
        sep = None  # any whitespace
    else:
        raise MapFormatError(
            file, "version", f"expected 'version 1' or 'version 1.0', got {header!r}"
        )
    out: list[Scenario] = []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.rstrip().split(sep)
        if len(fields) != 9:
            raise MapFormatError(
                file, f"line {lineno}", f"expected 9 fields, got {len(fields)}: {line.strip()!r}"
            )
        try:
            bucket, w, h, sx, sy, gx, gy = (int(fields[i]) for i in (0, 2, 3, 4, 5, 6, 7))
            opt = float(fields[8])
        except ValueError as exc:
            raise MapFormatError(file, f"line {lineno}", f"bad number: {exc}") from None
        if w <= 0 or h <= 0:
            raise MapFormatError(file, f"line {lineno}", f"bad map size {w}x{h}")
        for name, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < w and 0 <= y < h):
                raise MapFormatError(
                    file, f"line {lineno}", f"{name} ({x}, {y}) outside the {w}x{h} map"
                )
        if not (np.isfinite(opt) and opt >= 0):
            raise MapFormatError(file, f"line {lineno}", f"bad optimal length {fields[8]!r}")
        out.append(Scenario(len(out), bucket, fields[1], w, h, (sx, sy), (gx, gy), opt))
    return out


def load_scen(path: str | os.PathLike[str]) -> list[Scenario]:
    """Read a MovingAI ``.map.scen`` file (see :func:`parse_scen`)."""
    p = Path(path)
    raw = read_input_bytes(p, "file", MAX_MAP_BYTES, MapFormatError, "scenario file")
    return parse_scen(raw, file=str(p))
