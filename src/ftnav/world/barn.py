"""BARN (Benchmark for Autonomous Robot Navigation): the 300 static worlds and the challenge score.

The package does not ship the data set. :func:`find_barn_dir` finds a BARN data folder laid out
as ``shared/data/barn`` (``cylinders/world_N.csv``, ``grids/grid_N.txt``,
``path_files/path_N.npy``): an explicit argument first, then the environment variable
``FTNAV_BARN_DIR``.

Frame
-----
Everything is in BARN's Gazebo world frame (metres, radians), unchanged. The robot starts at
``(-2.25, 3.0)`` facing +y (yaw 1.57, the challenge's value) inside a pen of containment-wall
cylinders, drives through the obstacle field ``x in [-4.5, 0.0], y in [5.1, 9.6]`` and must
reach ``(-2.25, 13.0)`` (start + (0, 10)); beyond ``y ~ 9.6`` the world is open.

The 30 x 30 BARN grid cell ``(r, c)`` (text line ``r``, character ``c``) holds a cylinder
centred at ``x = -4.425 + 0.15 r, y = 5.175 + 0.15 c``. As an ftnav :class:`Grid` (Nav2
convention ``data[iy, ix]``) it is ``data[c, r]`` (``ix = r`` along x, ``iy = c`` along y),
``resolution_m = 0.15`` and ``origin_xy_m = (-4.5, 5.1)``.

Rules (the challenge's ``run.py``): a run **succeeds** when the robot's centre comes within
1 m of the goal before 100 s of simulated time, with no collision (any contact); a collision
ends the run. The clock starts when the robot has moved 0.1 m from the start. Score per run:
``1[success] * OT / clip(T, 2 OT, 8 OT)`` with ``OT = path_length / 2 m/s`` and
``path_length`` the polyline start -> reference path -> goal in the scorer's cell mapping
``x = 0.15 r - 4.575, y = 0.15 c + 5.075``. The 2022-2023 protocol started at x = -2.0 and
clipped at ``4 OT``. The robot is a Clearpath Jackal (``ftnav.robot.diffdrive.preset('jackal')``).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.errors import InputError, MapFormatError, ScenarioError
from ftnav.fileio import read_input_bytes, read_npy
from ftnav.geometry import polyline_length
from ftnav.world.grid import Grid
from ftnav.world.shapes import Circle

__all__ = [
    "BARN_N_WORLDS",
    "BARN_CELL_SIZE_M",
    "BARN_CYLINDER_RADIUS_M",
    "BARN_CELL00_CENTER_XY_M",
    "BARN_PUBLIC_TEST50",
    "ENV_VAR",
    "BarnRules",
    "BarnWorld",
    "find_barn_dir",
    "barn_world",
    "barn_circles",
    "BARN_VIEW_BOUNDS_M",
    "barn_rules",
    "barn_path_xy",
    "barn_path_length",
    "barn_score",
    "barn_status",
    "parse_barn_ref",
    "rasterize_cylinders",
    "read_challenge_results",
]

BARN_N_WORLDS = 300
BARN_GRID_SIZE = 30
BARN_CELL_SIZE_M = 0.15
BARN_CYLINDER_RADIUS_M = 0.075
BARN_CELL00_CENTER_XY_M = (-4.425, 5.175)
#: Worlds of the public test protocol (world % 6 == 0), 10 runs each.
BARN_PUBLIC_TEST50 = tuple(range(0, BARN_N_WORLDS, 6))
ENV_VAR = "FTNAV_BARN_DIR"
#: ``(x_min, x_max, y_min, y_max)`` (m) covering the pen, the field and the goal region.
BARN_VIEW_BOUNDS_M = (-6.0, 1.5, -1.0, 15.0)


@dataclass(frozen=True, slots=True)
class BarnRules:
    """The challenge's start, goal, success rule and score parameters.

    Attributes
    ----------
    start_pose : (3,) tuple
        Spawn pose ``(x_m, y_m, yaw_rad)`` in the world frame.
    goal_offset_m : (2,) tuple
        Goal relative to the start position (m).
    goal_tolerance_m : float
        Success radius around the goal (robot centre, m).
    time_limit_s : float
        Simulated time allowed (s).
    timer_start_distance_m : float
        The clock starts once the robot is this far from the start (m).
    optimal_speed_mps : float
        Speed that defines the optimal time ``OT = path_length / optimal_speed_mps`` (m/s).
    lower_clip_factor, upper_clip_factor : float
        Traversal time is clipped to ``[lower * OT, upper * OT]``.
    """

    start_pose: tuple[float, float, float] = (-2.25, 3.0, 1.57)
    goal_offset_m: tuple[float, float] = (0.0, 10.0)
    goal_tolerance_m: float = 1.0
    time_limit_s: float = 100.0
    timer_start_distance_m: float = 0.1
    optimal_speed_mps: float = 2.0
    lower_clip_factor: float = 2.0
    upper_clip_factor: float = 8.0

    @property
    def goal_xy_m(self) -> tuple[float, float]:
        """Goal position in the world frame (m)."""
        (x, y, _), (dx, dy) = self.start_pose, self.goal_offset_m
        return (x + dx, y + dy)


_PROTOCOLS = {
    "current": BarnRules(),
    "2022": BarnRules(start_pose=(-2.0, 3.0, 1.57), lower_clip_factor=4.0),
}


def barn_rules(protocol: str = "current") -> BarnRules:
    """Rules of a challenge edition: ``current`` (since Feb 2024) or ``2022`` (2022-2023).

    >>> barn_rules().goal_xy_m
    (-2.25, 13.0)
    >>> barn_rules("2022").start_pose, barn_rules("2022").lower_clip_factor
    ((-2.0, 3.0, 1.57), 4.0)
    """
    try:
        return _PROTOCOLS[protocol]
    except KeyError:
        raise ValueError(
            f"unknown BARN protocol {protocol!r}; choose one of {sorted(_PROTOCOLS)}"
        ) from None


@dataclass(frozen=True, slots=True)
class BarnWorld:
    """One BARN world, in the Gazebo world frame (see the module docstring).

    Attributes
    ----------
    index : int
        World number 0..299.
    cylinders : (K, 3) float array
        ``[x_m, y_m, radius_m]`` of every cylinder (containment walls, field walls, obstacles).
    is_wall : (K,) bool array
        True for the blue wall cylinders (the pen and the field's side rows 0 and 29).
    grid : Grid
        The 30 x 30 field, ``bool`` (True = obstacle), ``data[c, r]``, 0.15 m cells, origin
        ``(-4.5, 5.1)``. Includes the inferred interior cells (see the data README).
    path_rc : (n, 2) int64 array
        The reference path as (row, col) cells.
    rules : BarnRules
        Start, goal, success rule and score parameters.
    path_length_m : float
        The scorer's reference length: start -> path -> goal.
    optimal_time_s : float
        ``path_length_m / rules.optimal_speed_mps``.
    source_dir : Path
        The data folder it was read from.
    """

    index: int
    cylinders: NDArray[np.float64]
    is_wall: NDArray[np.bool_]
    grid: Grid
    path_rc: NDArray[np.int64]
    rules: BarnRules
    path_length_m: float
    optimal_time_s: float
    source_dir: Path = field(default=Path("."))

    @property
    def start_pose(self) -> NDArray[np.float64]:
        """``(3,)`` spawn pose ``[x_m, y_m, yaw_rad]``."""
        return np.array(self.rules.start_pose, dtype=float)

    @property
    def goal_xy_m(self) -> NDArray[np.float64]:
        """``(2,)`` goal position (m)."""
        return np.array(self.rules.goal_xy_m, dtype=float)

    @property
    def path_xy_m(self) -> NDArray[np.float64]:
        """``(n, 2)`` reference path in metres, in the scorer's mapping."""
        return barn_path_xy(self.path_rc)


def find_barn_dir(explicit: str | os.PathLike[str] | None = None) -> Path:
    """The BARN data folder: ``explicit`` if given, else ``$FTNAV_BARN_DIR``.

    Raises
    ------
    InputError
        Neither is set, or the folder lacks ``cylinders/``, ``grids/`` or ``path_files/``.

    Examples
    --------
    >>> try:
    ...     find_barn_dir("/nonexistent/barn")
    ... except InputError as e:
    ...     print(e)
    /nonexistent/barn: data: not a directory
    """
    if explicit is not None:
        where, fld = Path(explicit), "data"
    else:
        env = os.environ.get(ENV_VAR, "").strip()
        if not env:
            raise InputError(
                "<BARN data>", ENV_VAR,
                "no BARN data folder given: pass --data DIR or set FTNAV_BARN_DIR "
                "(ftnav does not ship the data set)",
            )
        where, fld = Path(env), ENV_VAR
    if not where.is_dir():
        raise InputError(str(where), fld, "not a directory")
    for sub in ("cylinders", "grids", "path_files"):
        if not (where / sub).is_dir():
            raise InputError(str(where), fld, f"not a BARN data folder: no {sub}/ subfolder")
    return where


# --------------------------------------------------------------------------------------------
# file readers


def _read_text(path: Path) -> str:
    raw = read_input_bytes(path, "file", 64 * 2**20, MapFormatError)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise MapFormatError(str(path), "file", "not UTF-8 text") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as text mode reads


_MAX_COORD_M = 100.0
_MAX_ROWS = 10_000
_MAX_RADIUS_M = 10.0


def _read_cylinders(path: Path) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``x,y,radius,kind`` CSV -> ``(K, 3)`` [x, y, r] and ``(K,)`` is-wall."""
    fname = str(path)
    try:
        rows = list(csv.reader(io.StringIO(_read_text(path))))
    except csv.Error as exc:
        raise MapFormatError(fname, "file", f"not a CSV file ({exc})") from None
    if len(rows) > _MAX_ROWS:
        raise MapFormatError(fname, f"line {_MAX_ROWS + 1}", f"more than {_MAX_ROWS} cylinders (BARN has at most 900)")
    if not rows or [h.strip() for h in rows[0]] != ["x", "y", "radius", "kind"]:
        raise MapFormatError(fname, "line 1", "expected header 'x,y,radius,kind'")
    xyr: list[tuple[float, float, float]] = []
    wall: list[bool] = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != 4:
            raise MapFormatError(fname, f"line {lineno}", f"expected 4 fields, got {len(row)}")
        try:
            x, y, r = (float(v) for v in row[:3])
        except ValueError:
            raise MapFormatError(fname, f"line {lineno}", f"not a number in {str(row[:3])[:80]}") from None
        if not all(math.isfinite(v) for v in (x, y, r)):
            raise MapFormatError(fname, f"line {lineno}", "x, y and radius must be finite")
        if r <= 0:
            raise MapFormatError(fname, f"line {lineno}", f"radius must be > 0, got {r}")
        if max(abs(x), abs(y)) > _MAX_COORD_M or r > _MAX_RADIUS_M:
            raise MapFormatError(fname, f"line {lineno}", f"x, y within {_MAX_COORD_M:g} m and radius up to "
                                 f"{_MAX_RADIUS_M:g} m expected (BARN is 4.5 m x 15 m), got {x:g}, {y:g}, {r:g}")
        kind = row[3].strip()
        if kind not in ("wall", "obstacle"):
            raise MapFormatError(
                fname, f"line {lineno}", f"kind must be 'wall' or 'obstacle', got {kind!r}"
            )
        xyr.append((x, y, r))
        wall.append(kind == "wall")
    if not xyr:
        raise MapFormatError(fname, "line 2", "no cylinders")
    return np.array(xyr, dtype=np.float64), np.array(wall, dtype=bool)


def _read_grid(path: Path) -> NDArray[np.bool_]:
    """30 lines of 30 ``0``/``1`` characters -> ``(30, 30)`` bool indexed ``[r, c]``."""
    fname = str(path)
    lines = _read_text(path).replace("\r\n", "\n").split("\n")
    while lines and lines[-1] == "":
        lines.pop()
    n = BARN_GRID_SIZE
    if len(lines) != n:
        raise MapFormatError(
            fname, f"line {min(len(lines), n) + 1}", f"expected {n} lines, got {len(lines)}"
        )
    for lineno, line in enumerate(lines, start=1):
        if len(line) != n or set(line) - {"0", "1"}:
            raise MapFormatError(
                fname, f"line {lineno}", f"expected {n} characters 0 or 1, got {line[:40]!r}"
            )
    return np.array([[ch == "1" for ch in line] for line in lines], dtype=bool)


def _read_path(path: Path) -> NDArray[np.int64]:
    fname = str(path)
    arr = read_npy(path, "file", error=MapFormatError, max_file_bytes=2**20, max_array_bytes=2**20)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
        raise MapFormatError(fname, "shape", f"expected (n >= 2, 2), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise MapFormatError(fname, "dtype", f"expected integer (row, col) cells, got {arr.dtype}")
    if arr.min() < 0 or arr.max() >= BARN_GRID_SIZE:
        raise MapFormatError(fname, "cells", f"(row, col) outside 0..{BARN_GRID_SIZE - 1}")
    return arr.astype(np.int64)


# --------------------------------------------------------------------------------------------
# geometry and score


def barn_path_xy(path_rc: ArrayLike) -> NDArray[np.float64]:
    """Reference-path cells ``(n, 2)`` (row, col) to metres ``(n, 2)``, in the scorer's mapping.

    ``x = 0.15 r - 4.575, y = 0.15 c + 5.075`` (offset by (-0.15, -0.10) m from the cylinder
    centres; this is what the official scorer does).

    >>> barn_path_xy([[0, 0], [29, 29]]).round(6).tolist()
    [[-4.575, 5.075], [-0.225, 9.425]]
    """
    rc = np.atleast_2d(np.asarray(path_rc, dtype=float))
    d = 2 * BARN_CYLINDER_RADIUS_M
    return np.column_stack([rc[:, 0] * d - BARN_CYLINDER_RADIUS_M - BARN_GRID_SIZE * d,
                            rc[:, 1] * d + BARN_CYLINDER_RADIUS_M + 5.0])


def barn_path_length(path_rc: ArrayLike, rules: BarnRules | None = None) -> float:
    """Length (m) of the polyline start -> reference path -> goal, as the challenge scores it.

    >>> round(barn_path_length([[15, 0], [15, 29]]), 4)  # x = -2.325: 0.075 m off the start line
    10.0021
    """
    rules = rules or BarnRules()
    pts = np.vstack([rules.start_pose[:2], barn_path_xy(path_rc), rules.goal_xy_m])
    return polyline_length(pts)


def barn_score(
    success: bool,
    time_s: float,
    optimal_time_s: float,
    *,
    collided: bool = False,
    lower_clip_factor: float = 2.0,
    upper_clip_factor: float = 8.0,
) -> float:
    """The BARN challenge score of one run: ``1[success] * OT / clip(T, lower OT, upper OT)``.

    Parameters
    ----------
    success : bool
        Reached the goal within the time limit without collision.
    time_s : float
        Traversal time T (s); ignored when the run failed.
    optimal_time_s : float
        OT = reference path length / 2 m/s (s), > 0.
    collided : bool
        A collided run scores 0 whatever ``success`` says.
    lower_clip_factor, upper_clip_factor : float
        2 and 8 since 2024 (score in [0, 0.5]); the 2022-2023 lower factor was 4.

    Examples
    --------
    >>> barn_score(True, 20.0, 6.0)
    0.3
    >>> barn_score(True, 5.0, 6.0), barn_score(True, 100.0, 6.0)  # clipped at 2 OT and 8 OT
    (0.5, 0.125)
    >>> barn_score(False, 20.0, 6.0), barn_score(True, 20.0, 6.0, collided=True)
    (0.0, 0.0)
    """
    if not (optimal_time_s > 0 and math.isfinite(optimal_time_s)):
        raise ValueError(f"optimal_time_s must be a positive number, got {optimal_time_s}")
    if not 0 < lower_clip_factor <= upper_clip_factor:
        raise ValueError("need 0 < lower_clip_factor <= upper_clip_factor")
    if not success or collided:
        return 0.0
    if not (time_s >= 0 and math.isfinite(time_s)):
        raise ValueError(f"time_s of a successful run must be finite and >= 0, got {time_s}")
    t = min(max(time_s, lower_clip_factor * optimal_time_s), upper_clip_factor * optimal_time_s)
    return optimal_time_s / t


def barn_status(
    goal_distance_m: float, collided: bool, elapsed_s: float, rules: BarnRules | None = None
) -> str:
    """State of a run under the challenge's rule, checked in its order.

    Returns ``'collided'`` on any contact, else ``'timeout'`` once ``elapsed_s`` reaches the
    limit, else ``'success'`` within ``goal_tolerance_m`` of the goal, else ``'running'``
    (``run.py`` stops its loop on the first of goal, collision, time; a run that is both at
    the goal and out of time counts as a timeout there).

    >>> barn_status(0.8, False, 30.0), barn_status(0.8, True, 30.0), barn_status(3.0, False, 100.0)
    ('success', 'collided', 'timeout')
    >>> barn_status(1.5, False, 30.0)
    'running'
    """
    rules = rules or BarnRules()
    if collided:
        return "collided"
    if elapsed_s >= rules.time_limit_s:
        return "timeout"
    if goal_distance_m <= rules.goal_tolerance_m:
        return "success"
    return "running"


def parse_barn_ref(name: str) -> int:
    """World index from a scenario reference ``barn:N`` (N = 0..299).

    >>> parse_barn_ref("barn:42")
    42
    """
    prefix, _, num = str(name).partition(":")
    if prefix != "barn" or not num.isdigit():
        raise ScenarioError(str(name), "world", "expected 'barn:N' with N an integer 0..299")
    index = int(num)
    if not 0 <= index < BARN_N_WORLDS:
        raise ScenarioError(str(name), "world", f"BARN world index must be 0..299, got {index}")
    return index


def rasterize_cylinders(
    cylinders: ArrayLike,
    resolution_m: float,
    bounds_m: tuple[float, float, float, float] = BARN_VIEW_BOUNDS_M,
) -> Grid:
    """Occupancy ``Grid`` (``bool``) of discs: a cell is occupied if it overlaps any disc.

    Parameters
    ----------
    cylinders : (K, 3) array
        ``[x_m, y_m, radius_m]``.
    resolution_m : float
        Cell side (m).
    bounds_m : (4,) tuple
        ``(x_min, x_max, y_min, y_max)`` (m); the default covers a BARN world's pen, field and
        goal region.

    Examples
    --------
    >>> g = rasterize_cylinders([[0.5, 0.5, 0.1]], 0.25, (0.0, 1.0, 0.0, 1.0))
    >>> g.data.astype(int).tolist()
    [[0, 0, 0, 0], [0, 1, 1, 0], [0, 1, 1, 0], [0, 0, 0, 0]]
    """
    c = np.asarray(cylinders, dtype=float).reshape(-1, 3)
    x0, x1, y0, y1 = bounds_m
    w = int(math.ceil((x1 - x0) / resolution_m - 1e-9))
    h = int(math.ceil((y1 - y0) / resolution_m - 1e-9))
    if w < 1 or h < 1:
        raise ValueError(f"empty bounds {bounds_m}")
    occ = np.zeros((h, w), dtype=bool)
    for cx, cy, r in c:
        ix0 = max(int(math.floor((cx - r - x0) / resolution_m)), 0)
        ix1 = min(int(math.floor((cx + r - x0) / resolution_m)), w - 1)
        iy0 = max(int(math.floor((cy - r - y0) / resolution_m)), 0)
        iy1 = min(int(math.floor((cy + r - y0) / resolution_m)), h - 1)
        if ix0 > ix1 or iy0 > iy1:
            continue
        xs = x0 + np.arange(ix0, ix1 + 1) * resolution_m  # cell left edges
        ys = y0 + np.arange(iy0, iy1 + 1) * resolution_m
        dx = np.clip(cx, xs, xs + resolution_m) - cx  # nearest point of each cell
        dy = np.clip(cy, ys, ys + resolution_m) - cy
        occ[iy0:iy1 + 1, ix0:ix1 + 1] |= (dy[:, None] ** 2 + dx[None, :] ** 2) < r * r
    return Grid(occ, float(resolution_m), (float(x0), float(y0)))


def barn_circles(world: BarnWorld) -> list[Circle]:
    """The world's cylinders as :class:`ftnav.world.shapes.Circle` obstacles (exact geometry).

    >>> c = np.array([[-0.075, 0.075, 0.075]])
    >>> g = Grid(np.zeros((30, 30), bool), 0.15)
    >>> bw = BarnWorld(0, c, np.array([True]), g, np.zeros((2, 2), int), BarnRules(), 10.0, 5.0)
    >>> barn_circles(bw)
    [Circle(center_m=(-0.075, 0.075), radius_m=0.075)]
    """
    return [Circle((float(x), float(y)), float(r)) for x, y, r in world.cylinders]


def barn_world(
    index: int, data_dir: str | os.PathLike[str] | None = None, *, protocol: str = "current"
) -> BarnWorld:
    """Load BARN world ``index`` (0..299) from a BARN data folder.

    Parameters
    ----------
    index : int
        World number.
    data_dir : path-like, optional
        The data folder; default :func:`find_barn_dir` (``$FTNAV_BARN_DIR``).
    protocol : {'current', '2022'}
        Challenge edition, see :func:`barn_rules`.

    Raises
    ------
    InputError
        Bad index or no data folder.
    MapFormatError
        A malformed or missing world file (names the file and line or field).
    """
    if isinstance(index, bool) or not isinstance(index, int | np.integer):
        raise InputError("<BARN>", "index", f"expected an integer 0..299, got {index!r}")
    index = int(index)
    if not 0 <= index < BARN_N_WORLDS:
        raise InputError("<BARN>", "index", f"BARN world index must be 0..299, got {index}")
    root = find_barn_dir(data_dir)
    rules = barn_rules(protocol)
    cylinders, is_wall = _read_cylinders(root / "cylinders" / f"world_{index}.csv")
    grid_rc = _read_grid(root / "grids" / f"grid_{index}.txt")
    path_rc = _read_path(root / "path_files" / f"path_{index}.npy")
    x0 = BARN_CELL00_CENTER_XY_M[0] - BARN_CYLINDER_RADIUS_M
    y0 = BARN_CELL00_CENTER_XY_M[1] - BARN_CYLINDER_RADIUS_M
    grid = Grid(np.ascontiguousarray(grid_rc.T), BARN_CELL_SIZE_M, (x0, y0))
    length = barn_path_length(path_rc, rules)
    for a in (cylinders, is_wall, path_rc, grid.data):
        a.setflags(write=False)
    return BarnWorld(index, cylinders, is_wall, grid, path_rc, rules, length,
                     length / rules.optimal_speed_mps, root)


def read_challenge_results(path: str | os.PathLike[str]) -> dict[str, NDArray]:
    """Read a challenge results file: one run a line, ``world success collided timeout time ...``.

    Returns arrays ``world`` (int), ``success``, ``collided``, ``timeout`` (bool) and
    ``time_s`` (float), each ``(N,)``. Columns after the fifth (e.g. an old metric) are ignored.
    """
    fname = str(path)
    cols: list[tuple[int, bool, bool, bool, float]] = []
    for lineno, line in enumerate(_read_text(Path(path)).splitlines(), start=1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) < 5:
            raise MapFormatError(
                fname, f"line {lineno}", f"expected >= 5 columns, got {len(parts)}"
            )
        try:
            w = int(parts[0])
            flags = [int(p) for p in parts[1:4]]
            t = float(parts[4])
        except ValueError:
            raise MapFormatError(fname, f"line {lineno}", f"not a number in {parts[:5]}") from None
        bad_flag = any(f not in (0, 1) for f in flags)
        if not 0 <= w < BARN_N_WORLDS or bad_flag or not math.isfinite(t):
            raise MapFormatError(fname, f"line {lineno}", f"value out of range in {parts[:5]}")
        cols.append((w, bool(flags[0]), bool(flags[1]), bool(flags[2]), t))
    if not cols:
        raise MapFormatError(fname, "line 1", "no result lines")
    world, success, collided, timeout, time_s = zip(*cols, strict=True)
    return {
        "world": np.array(world, dtype=np.int64),
        "success": np.array(success, dtype=bool),
        "collided": np.array(collided, dtype=bool),
        "timeout": np.array(timeout, dtype=bool),
        "time_s": np.array(time_s, dtype=float),
    }
