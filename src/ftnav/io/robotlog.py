"""Real robot logs in one in-memory type: laser scans, odometry, wheel ticks, reference poses.

Readers (all streaming: a file is read line by line or message by message, never loaded whole):

* CARMEN text logs ``.clf`` / ``.log``, plain or ``.gz`` (:func:`read_carmen`): ``FLASER``,
  ``RLASER``, ``ROBOTLASER1``, ``ODOM``, ``TRUEPOS``, ``PARAM``; other messages are counted and
  ignored.
* BreezySLAM / CoreSLAM ``.dat`` rows (:func:`read_breezyslam`): timestamp (us), wheel encoder
  ticks, Hokuyo ranges (mm).
* ROS 2 bags, MCAP or sqlite3, through ``rosbags`` (:func:`read_rosbag`):
  ``sensor_msgs/msg/LaserScan``, ``nav_msgs/msg/Odometry``, ``tf2_msgs/msg/TFMessage`` (the
  ``odom -> base_link`` transform when there is no odometry topic), reference poses from
  ``geometry_msgs/msg/PoseStamped`` ``/ground_truth`` (what :mod:`ftnav.io.mcap_log` writes).

:func:`read_log` picks the reader by file name.

One row per laser scan, in log order. Frames: ``log_pose`` are the pose fields *as written*
(for CARMEN ``FLASER`` the laser pose fields; in the SLAM-corrected Radish logs these are the
corrected poses), ``odom_pose`` a continuous odometry trajectory composed of the measured
increments between consecutive scans (``odom_valid[k]`` says the increment ``k-1 -> k`` was
measured; where it was not, the increment is zero and the consumer must get motion elsewhere),
``ref_pose`` reference poses where the log has them (``TRUEPOS``, the ground truth of a bag, or
the corrected pose fields of a corrected CARMEN log). The laser sits at ``mount`` ``(x_m, y_m,
yaw_rad)`` in the robot frame; for CARMEN ``FLASER`` the robot frame is the one of the pose
fields (mount 0), for ``RLASER`` the mount yaw is pi.

CARMEN odometry. In a raw log the ``odom_*`` fields of each laser message are the odometry at
the scan (CARMEN interpolates them), so the increment is their difference. In the corrected
Radish logs the ``ODOM`` stream *restarts* from the corrected pose right after each scan (the
first ``ODOM`` after a scan repeats its pose); the reader detects this (most scans followed by
such a restart) and takes the increment of scan ``k`` as the last ``ODOM`` before scan ``k``
relative to the pose of scan ``k - 1``; a scan with no ``ODOM`` between the restart and itself
has no measured increment.

Errors: a malformed line raises :class:`LogFormatError` ``FILE: line N: REASON`` in strict mode;
``strict=False`` skips it and counts it in :attr:`RobotLog.n_bad_lines`. Malformed includes values
no real log has (text logs): a non-finite number, a range over :data:`MAX_RANGE_M` (or negative in
BreezySLAM), a pose coordinate over :data:`MAX_POSE_XY_M` or heading over
:data:`MAX_POSE_THETA_RAD`, a scan time stamp that is negative, over :data:`MAX_TIME_S`, or more
than :data:`MAX_TIME_BACKSTEP_S` earlier than an earlier scan's, encoder ticks over
:data:`MAX_TICKS`, an integer of more than 19 digits.

Warnings (:attr:`RobotLog.warnings`, printed by ``ftnav logs`` as ``ftnav: warning: FILE: line N:
...``), for what real logs do have: a last line without its newline (a logger killed
mid-write) is dropped, since it may be cut short; scan time stamps that step back by at most
:data:`MAX_TIME_BACKSTEP_S` are kept in file order (the Intel log has four, of up to 0.86 s).
"""

from __future__ import annotations

import gzip
import math
import os
import stat
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.geometry import wrap_to_pi

__all__ = [
    "LogFormatError",
    "LaserGeometry",
    "RobotLog",
    "read_log",
    "read_carmen",
    "read_breezyslam",
    "read_rosbag",
    "carmen_beam_angles",
    "compose",
    "relative",
    "BREEZY_ROBOT",
]


#: Limits of a plausible text log (a value beyond one is a bad line, see the module docstring).
MAX_RANGE_M = 1.0e4
MAX_POSE_XY_M = 1.0e6
MAX_POSE_THETA_RAD = 1.0e3
MAX_TIME_S = 1.0e10  # the year 2286 as a Unix time
MAX_TIME_BACKSTEP_S = 5.0
MAX_TICKS = 10**15
_MAX_INT_DIGITS = 19
_BREEZY_EXTRA_FIELDS = 16  # fields after the ranges a BreezySLAM row may have (the real ones: 1)


class LogFormatError(InputError):
    """A robot log file is malformed; prints ``FILE: line N: REASON``."""


@dataclass(frozen=True, slots=True)
class LaserGeometry:
    """A planar laser: beam bearings ``angles_rad`` ``(B,)`` in the laser frame, usable range,
    mount ``(x_m, y_m, yaw_rad)`` in the robot frame."""

    angles_rad: NDArray[np.float64]
    range_min_m: float
    range_max_m: float
    mount: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def n_beams(self) -> int:
        return int(self.angles_rad.shape[0])

    @property
    def fov_rad(self) -> float:
        a = self.angles_rad
        return float(a[-1] - a[0]) if a.size > 1 else 0.0

    def robot_angles_rad(self) -> NDArray[np.float64]:
        """Beam bearings ``(B,)`` in the robot frame (mount yaw added, wrapped)."""
        return np.asarray(wrap_to_pi(self.angles_rad + self.mount[2]), dtype=np.float64)


#: The CoreSLAM robot of the BreezySLAM ``.dat`` logs (Steux and El Hamzaoui 2010).
BREEZY_ROBOT: dict[str, float] = {
    "wheel_radius_m": 0.077,
    "wheel_base_m": 0.330,
    "ticks_per_rev": 2000.0,
    "laser_offset_m": 0.145,
    "fov_deg": 240.0,
    "n_beams": 682,
    "range_max_m": 5.6,  # URG-04LX (readings reach 5.56 m in these logs)
}


@dataclass(frozen=True, slots=True)
class RobotLog:
    """One log, one row per laser scan (``N`` scans, ``B`` beams).

    Attributes
    ----------
    path, format : str
    t_s : (N,) float64
        The scan's own timestamp as written (s); may repeat or be 0.
    ranges_m : (N, B) float32
        Ranges; NaN = invalid / no return (``no_return`` says which were "nothing hit").
    no_return : (N, B) bool
        The beam reported no return (>= the laser's maximum, 0 in BreezySLAM, inf in ROS).
    laser : LaserGeometry
    log_pose : (N, 3) float64 or None
        Pose fields as written (m, m, rad).
    odom_pose : (N, 3) float64 or None
        Continuous odometry trajectory at the scans (increments composed).
    odom_valid : (N,) bool
        The increment into scan ``k`` was measured (``odom_valid[0]`` is True).
    odom_source : str
    ticks : (N, 2) int64 or None
        Cumulative left, right wheel encoder ticks at each scan.
    ref_pose : (N, 3) float64 or None
        Reference poses (``ref_source`` says which).
    counts : dict
        Messages read per type.
    params : dict
        ``PARAM`` values / reader notes.
    n_bad_lines : int
        Lines skipped in lenient mode (``bad_examples`` keeps the first few reasons).
    warnings : tuple of str
        ``FILE: line N: REASON`` of what was read but is unusual (a dropped unterminated last
        line, time stamps stepping back a little); empty for a clean log.
    """

    path: str
    format: str
    t_s: NDArray[np.float64]
    ranges_m: NDArray[np.float32]
    no_return: NDArray[np.bool_]
    laser: LaserGeometry
    log_pose: NDArray[np.float64] | None
    odom_pose: NDArray[np.float64] | None
    odom_valid: NDArray[np.bool_]
    odom_source: str
    ticks: NDArray[np.int64] | None = None
    ref_pose: NDArray[np.float64] | None = None
    ref_source: str = ""
    counts: dict[str, int] = field(default_factory=dict)
    params: dict[str, str] = field(default_factory=dict)
    robot: dict[str, float] = field(default_factory=dict)
    n_bad_lines: int = 0
    bad_examples: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def n_scans(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Span of the timestamps (0 when they are all equal)."""
        if self.n_scans == 0:
            return 0.0
        t = self.t_s[np.isfinite(self.t_s)]
        return float(t.max() - t.min()) if t.size else 0.0

    def poses(self, which: str) -> NDArray[np.float64]:
        """``(N, 3)`` poses: ``"log"`` (as written), ``"odom"``, ``"ref"``."""
        p = {"log": self.log_pose, "odom": self.odom_pose, "ref": self.ref_pose}.get(which)
        if which not in ("log", "odom", "ref"):
            raise InputError(self.path, "poses", f"must be log, odom or ref, got {which!r}")
        if p is None:
            raise InputError(self.path, "poses", f"the log has no {which} poses")
        return p

    def scan_rays(self, k: int, max_range_m: float | None = None, clear_range_m: float | None = None
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
        """Robot-frame bearings, ranges and hit flags ``(K,)`` of the usable beams of scan ``k``
        for the occupancy mapper: returns below ``max_range_m`` (default the laser's maximum)
        are hits; with ``clear_range_m``, no-return beams and longer returns become clears to
        ``clear_range_m`` (else they are dropped)."""
        rmax = self.laser.range_max_m if max_range_m is None else float(max_range_m)
        r = self.ranges_m[k].astype(np.float64)
        nr = self.no_return[k]
        a = self.laser.robot_angles_rad()
        with np.errstate(invalid="ignore"):
            hit = np.isfinite(r) & (r >= self.laser.range_min_m) & (r < rmax) & ~nr
            clear = (nr | (np.isfinite(r) & (r >= rmax))) & (clear_range_m is not None)
        keep = hit | clear
        rc = rmax if clear_range_m is None else float(clear_range_m)
        return a[keep], np.where(hit, r, rc)[keep], hit[keep]

    def hit_points(self, k: int, max_range_m: float | None = None
                   ) -> NDArray[np.float64]:
        """Returns of scan ``k`` within range as ``(K, 2)`` points in the robot frame (m)."""
        a, r, hit = self.scan_rays(k, max_range_m)
        a, r = a[hit], r[hit]
        mx, my, _ = self.laser.mount
        return np.column_stack([mx + r * np.cos(a), my + r * np.sin(a)])

    def subset(self, idx: slice | NDArray[np.int64]) -> RobotLog:
        """The scans ``idx`` (odometry kept as composed; ``odom_valid[0]`` set)."""
        def cut(a):
            return None if a is None else a[idx]
        ov = self.odom_valid[idx].copy()
        if ov.size:
            ov[0] = True
        return RobotLog(self.path, self.format, self.t_s[idx], self.ranges_m[idx],
                        self.no_return[idx], self.laser, cut(self.log_pose), cut(self.odom_pose),
                        ov, self.odom_source, cut(self.ticks), cut(self.ref_pose),
                        self.ref_source, dict(self.counts), dict(self.params), dict(self.robot),
                        self.n_bad_lines, self.bad_examples, self.warnings)


# ------------------------------------------------------------------------------- pose algebra


def compose(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a (+) b``: pose ``b`` ``(..., 3)`` given in the frame of ``a`` ``(..., 3)``, in the world.

    >>> compose(np.array([1.0, 0.0, np.pi / 2]), np.array([1.0, 0.0, 0.0])).round(12).tolist()
    [1.0, 1.0, 1.570796326795]
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([a[..., 0] + c * b[..., 0] - s * b[..., 1],
                     a[..., 1] + s * b[..., 0] + c * b[..., 1],
                     wrap_to_pi(a[..., 2] + b[..., 2])], axis=-1)


def relative(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a (-) b``... the pose ``b`` ``(..., 3)`` in the frame of ``a`` ``(..., 3)``
    (``compose(a, relative(a, b)) == b``).

    >>> relative(np.array([1.0, 0.0, np.pi / 2]), np.array([1.0, 1.0, np.pi / 2])).round(12).tolist()
    [1.0, 0.0, 0.0]
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, wrap_to_pi(b[..., 2] - a[..., 2])],
                    axis=-1)


def _chain(start: NDArray[np.float64], inc: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses ``(N, 3)``: ``start`` then each increment ``inc[k]`` ``(N, 3)`` (``inc[0]`` ignored)."""
    out = np.empty_like(inc)
    out[0] = start
    for k in range(1, inc.shape[0]):
        out[k] = compose(out[k - 1], inc[k])
    return out


# ------------------------------------------------------------------------------ line sources


MAX_LINE_BYTES = 64 * 2**20
"""Longest line read from a log (bytes; a 100,000-beam scan line is about 1 MB)."""


class _Lines:
    """Numbered text lines of a plain or gzip file, read as a stream; decoding and truncation
    problems become :class:`LogFormatError` with the line number. With ``drop_cut_last``, a
    last line without its newline is not yielded: :attr:`cut_last_line` is its number (0: none)."""

    def __init__(self, path: str | os.PathLike[str], drop_cut_last: bool = False) -> None:
        self.path = str(path)
        self.lineno = 0
        self.drop_cut_last = drop_cut_last
        self.cut_last_line = 0

    def _open(self) -> tuple[IO[bytes], IO[bytes]]:
        try:
            if not stat.S_ISREG(os.stat(self.path).st_mode):  # a FIFO would block, a device never end
                raise LogFormatError(self.path, "", "is not a regular file (a folder, device, FIFO or socket)")
            raw = open(self.path, "rb")  # noqa: SIM115 - closed in __iter__
        except OSError as e:
            raise LogFormatError(self.path, "", f"cannot open: {e.strerror or e}") from None
        head = raw.read(2)
        raw.seek(0)
        if head == b"\x1f\x8b":
            return raw, gzip.GzipFile(fileobj=raw)  # type: ignore[return-value]
        return raw, raw

    def __iter__(self) -> Iterator[str]:
        raw, f = self._open()
        try:
            while True:
                try:
                    chunk = f.readline(MAX_LINE_BYTES + 1)  # bounded: a gzip bomb may be one huge line
                except (EOFError, OSError, zlib.error, gzip.BadGzipFile) as e:
                    raise LogFormatError(self.path, f"line {self.lineno + 1}",
                                         f"truncated or corrupt compressed data ({e})") from None
                if not chunk:
                    return
                if len(chunk) > MAX_LINE_BYTES:
                    raise LogFormatError(self.path, f"line {self.lineno + 1}",
                                         f"longer than {MAX_LINE_BYTES} bytes")
                self.lineno += 1
                if self.drop_cut_last and not chunk.endswith(b"\n"):  # only at the end of the file
                    if chunk.strip():
                        self.cut_last_line = self.lineno
                    return
                try:
                    text = chunk.decode("utf-8")
                except UnicodeDecodeError:
                    try:
                        text = chunk.decode("latin-1")
                    except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes anything
                        raise LogFormatError(self.path, f"line {self.lineno}", "not text") from None
                yield text
        finally:
            f.close()
            raw.close()


class _Errors:
    """Strict: raise; lenient: count and keep the first few reasons."""

    def __init__(self, path: str, strict: bool) -> None:
        self.path = path
        self.strict = strict
        self.n = 0
        self.examples: list[str] = []

    def bad(self, lineno: int, reason: str) -> None:
        err = LogFormatError(self.path, f"line {lineno}", reason)
        if self.strict:
            raise err
        self.n += 1
        if len(self.examples) < 5:
            self.examples.append(str(err))


def _floats(tok: list[str], lo: int, hi: int, what: str) -> list[float]:
    """Fields ``lo .. hi - 1`` as finite floats (a NaN, an inf or an overflow is a bad line)."""
    out = []
    for i in range(lo, hi):
        try:
            v = float(tok[i])
        except ValueError:
            raise ValueError(f"{what}: field {i}: cannot read {tok[i][:20]!r} as a number") from None
        if not math.isfinite(v):
            raise ValueError(f"{what}: field {i}: not a finite number ({tok[i][:20]!r}"
                             f"{'...' if len(tok[i]) > 20 else ''})")
        out.append(v)
    return out


def _ranges32(vals: list[float], what: str, field0: int) -> NDArray[np.float32]:
    """Ranges (fields ``field0 ..``) as float32; one over :data:`MAX_RANGE_M` is a bad line."""
    a = np.asarray(vals, dtype=np.float64)
    big = np.abs(a) > MAX_RANGE_M
    if big.any():
        j = int(np.argmax(big))
        raise ValueError(f"{what}: field {field0 + j}: range {a[j]:g} m is over {MAX_RANGE_M:g} m")
    return a.astype(np.float32)


def _pose(vals: list[float], what: str, field0: int, label: str) -> tuple[float, float, float]:
    """``(x_m, y_m, theta_rad)`` from fields ``field0 .. field0 + 2``, within the plausible limits."""
    x, y, th = vals[0], vals[1], vals[2]
    for j, (v, lim) in enumerate(((x, MAX_POSE_XY_M), (y, MAX_POSE_XY_M), (th, MAX_POSE_THETA_RAD))):
        if abs(v) > lim:
            unit = "rad" if j == 2 else "m"
            raise ValueError(f"{what}: field {field0 + j} ({label} {'xy'[j] if j < 2 else 'theta'}): "
                             f"{v:g} {unit} is beyond +-{lim:g} {unit}")
    return (x, y, th)


def _time(t: float, what: str, fld: int) -> float:
    if t < 0 or t > MAX_TIME_S:
        raise ValueError(f"{what}: field {fld} (time stamp): {t:g} s is outside 0 .. {MAX_TIME_S:g} s")
    return t


class _Clock:
    """Scan time stamps in file order: a step back of more than :data:`MAX_TIME_BACKSTEP_S`
    below the latest so far is a bad line; smaller ones are counted for one warning."""

    def __init__(self) -> None:
        self.latest = -math.inf
        self.n_back = 0
        self.max_back_s = 0.0
        self.first_back_line = 0

    def check(self, t: float, what: str, fld: int, lineno: int) -> None:
        back = self.latest - t
        if back > MAX_TIME_BACKSTEP_S:
            raise ValueError(f"{what}: field {fld} (time stamp): {t:.6g} s is {back:.6g} s before an "
                             f"earlier scan's {self.latest:.6g} s (time going backwards; "
                             f"more than {MAX_TIME_BACKSTEP_S:g} s)")
        if back > 0:
            self.n_back += 1
            self.max_back_s = max(self.max_back_s, back)
            self.first_back_line = self.first_back_line or lineno

    def commit(self, t: float) -> None:
        self.latest = max(self.latest, t)

    def warning(self, path: str) -> list[str]:
        if not self.n_back:
            return []
        return [f"{path}: line {self.first_back_line}: scan time stamps step back {self.n_back} "
                f"time(s), by at most {self.max_back_s:.6g} s (kept in file order)"]


def _cut_warning(src: _Lines) -> list[str]:
    if not src.cut_last_line:
        return []
    return [f"{src.path}: line {src.cut_last_line}: the last line has no newline (cut short, e.g. "
            "by a logger killed mid-write): dropped"]


def _int(tokv: str, what: str) -> int:
    """A decimal integer of at most 19 digits (a longer one is a bad line, never a big int)."""
    digits = tokv[1:] if tokv[:1] in "+-" else tokv
    if not digits.isdigit() or not digits.isascii():
        raise ValueError(f"{what}: cannot read {tokv[:20]!r} as an integer")
    if len(digits) > _MAX_INT_DIGITS:
        raise ValueError(f"{what}: an integer of {len(digits)} digits (at most {_MAX_INT_DIGITS})")
    return int(tokv)


def carmen_beam_angles(n: int, start_rad: float = -math.pi / 2,
                       fov_rad: float | None = None) -> NDArray[np.float64]:
    """Bearings ``(n,)`` of a CARMEN laser: ``FLASER`` / ``RLASER`` cover 180 deg from -90 deg,
    ``n`` odd: both ends included (181, 361 beams), ``n`` even: spacing ``180 deg / n``
    (180 beams at 1 deg from -90 to +89). ``ROBOTLASER1`` gives start and field of view.

    >>> np.rad2deg(carmen_beam_angles(181)[[0, 90, -1]]).round(9).tolist()
    [-90.0, 0.0, 90.0]
    >>> np.rad2deg(carmen_beam_angles(180)[[0, -1]]).round(9).tolist()
    [-90.0, 89.0]
    """
    fov = math.pi if fov_rad is None else float(fov_rad)
    if n <= 1:
        return np.full(max(n, 0), start_rad, dtype=np.float64)
    step = fov / (n - 1) if (n % 2 == 1 or fov_rad is not None) else fov / n
    return np.asarray(start_rad + step * np.arange(n), dtype=np.float64)


# ------------------------------------------------------------------------------------ CARMEN

_LASERS = ("FLASER", "RLASER", "ROBOTLASER1")


def read_carmen(path: str | os.PathLike[str], *, strict: bool = True, laser: str = "auto",
                max_range_m: float | None = None,
                progress: Callable[[int], None] | None = None) -> RobotLog:
    """Read a CARMEN log (``.clf``/``.log``, plain or gzip) as a stream.

    ``laser``: ``"FLASER"``, ``"RLASER"``, ``"ROBOTLASER1"`` or ``"auto"`` (the first laser
    message type met; ``FLASER`` wins over ``ROBOTLASER1`` when both appear early).
    ``max_range_m``: ranges at or beyond it are no-return (default: ``PARAM
    robot_front_laser_max`` if given, else the largest reading if it repeats or is >= 80 m,
    the SICK's no-return value, else nothing is a no-return).
    ``progress(n_bytes_or_lines)`` is called every 1000 lines.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "a.log")
    >>> _ = Path(p).write_text(
    ...     "FLASER 3 1.0 2.0 81.9 0 0 0 0 0 0 1.5 host 1.5\\n"
    ...     "FLASER 3 1.0 2.0 3.0 0.1 0 0 0.1 0 0 1.6 host 1.6\\n")
    >>> log = read_carmen(p)
    >>> log.n_scans, log.laser.n_beams, log.odom_source, log.t_s.tolist()
    (2, 3, 'laser odom fields', [1.5, 1.6])
    >>> bool(log.no_return[0, 2]), log.odom_pose[1].tolist()
    (True, [0.1, 0.0, 0.0])
    """
    p = str(path)
    src = _Lines(p, drop_cut_last=True)
    err = _Errors(p, strict)
    counts: dict[str, int] = {}
    params: dict[str, str] = {}
    kind: str | None = None if laser == "auto" else laser.upper()
    if kind is not None and kind not in _LASERS:
        raise InputError(p, "laser", f"must be auto, FLASER, RLASER or ROBOTLASER1, got {laser!r}")
    t_l: list[float] = []
    r_l: list[NDArray[np.float32]] = []
    pose_l: list[tuple[float, float, float]] = []
    odom_l: list[tuple[float, float, float]] = []
    before_l: list[tuple[float, float, float] | None] = []  # last ODOM before the scan
    after_l: list[tuple[float, float, float] | None] = []  # first ODOM after the previous scan
    ref_l: list[tuple[float, float, float] | None] = []
    geom: tuple[int, float, float] | None = None  # n, start, fov
    mount_l: tuple[float, float, float] | None = None
    first_odom: tuple[float, float, float] | None = None
    last_odom: tuple[float, float, float] | None = None
    last_true: tuple[float, float, float] | None = None
    n_since = 0
    rmax_seen = 0.0
    clock = _Clock()
    for line in src:
        if progress is not None and src.lineno % 1000 == 0:
            progress(src.lineno)
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        name = tok[0]
        try:
            if name == "ODOM":
                if len(tok) < 8:
                    raise ValueError(f"ODOM: expected >= 8 fields, got {len(tok)}")
                o = _pose(_floats(tok, 1, 4, "ODOM"), "ODOM", 1, "odometry")
                if n_since == 0:
                    first_odom = o
                last_odom = o
                n_since += 1
            elif name == "TRUEPOS":
                if len(tok) < 8:
                    raise ValueError(f"TRUEPOS: expected >= 8 fields, got {len(tok)}")
                last_true = _pose(_floats(tok, 1, 4, "TRUEPOS"), "TRUEPOS", 1, "true pose")
            elif name == "PARAM":
                if len(tok) >= 3:
                    params[tok[1]] = tok[2]
            elif name in _LASERS:
                if kind is None:
                    kind = name
                if name != kind:
                    counts[name] = counts.get(name, 0) + 1
                    continue
                msg = _carmen_laser(tok, name)
                rng, pose, odom, t, g, mnt, t_field = msg
                clock.check(t, name, t_field, src.lineno)
                if geom is None:
                    geom = g
                    mount_l = mnt
                elif g[0] != geom[0]:
                    raise ValueError(f"{name}: {g[0]} beams, earlier scans had {geom[0]}")
                fin = rng[np.isfinite(rng)]
                if fin.size:
                    rmax_seen = max(rmax_seen, float(fin.max()))
                clock.commit(t)
                t_l.append(t)
                r_l.append(rng)
                pose_l.append(pose)
                odom_l.append(odom)
                before_l.append(last_odom if n_since > 0 else None)
                after_l.append(first_odom if n_since > 0 else None)
                ref_l.append(last_true)
                n_since = 0
                first_odom = None
            else:
                counts[name] = counts.get(name, 0) + 1
                continue
        except ValueError as e:
            err.bad(src.lineno, str(e))
            continue
        counts[name] = counts.get(name, 0) + 1
    if not t_l:
        raise LogFormatError(p, "", "no laser scan (FLASER, RLASER or ROBOTLASER1) in the file"
                             + (f" (line {src.cut_last_line}, the last, has no newline: dropped as cut short)"
                                if src.cut_last_line else ""))
    assert geom is not None and mount_l is not None
    n_beams, start, fov = geom
    if max_range_m is None:
        pm = params.get("robot_front_laser_max") if kind != "RLASER" else params.get("robot_rear_laser_max")
        try:
            max_range_m = float(pm) if pm is not None else None
        except ValueError:
            max_range_m = None
    ranges = np.vstack(r_l).astype(np.float32)
    if max_range_m is None:  # the largest reading is the no-return value when it repeats
        at_max = int((ranges >= rmax_seen - 1e-3).sum())
        repeated = at_max > max(1, ranges.size // 1000)
        max_range_m = rmax_seen if (repeated or rmax_seen >= 80.0) else rmax_seen + 1e-3
        max_range_m = max(max_range_m, 1e-3)
    with np.errstate(invalid="ignore"):
        no_ret = ~np.isfinite(ranges) | (ranges >= np.float32(max_range_m) - 1e-4)
    ranges[no_ret | (ranges <= 0)] = np.nan
    angles = carmen_beam_angles(n_beams, start, fov)
    geometry = LaserGeometry(angles, 0.0, float(max_range_m), mount_l)
    poses = np.asarray(pose_l, dtype=float)
    odoms = np.asarray(odom_l, dtype=float)
    n = poses.shape[0]
    # corrected logs: the ODOM stream restarts on the scan's pose right after the scan
    restarts = 0
    for k in range(1, n):
        a = after_l[k]
        if a is not None and np.allclose(a, odoms[k - 1], atol=1e-9, rtol=0):
            b = before_l[k - 1]
            if b is None or not np.allclose(b, odoms[k - 1], atol=1e-6, rtol=0):
                restarts += 1
    inc = np.zeros((n, 3))
    valid = np.ones(n, dtype=bool)
    ref = None
    ref_source = ""
    if n > 1 and restarts >= 0.5 * (n - 1):
        source = "ODOM (restarts at each scan's pose)"
        for k in range(1, n):
            b = before_l[k]
            a = after_l[k]
            if b is None or (a is not None and b is a):  # only the restart line in between
                valid[k] = False
                continue
            inc[k] = relative(odoms[k - 1], np.asarray(b))
        start_pose = poses[0]
        ref = poses.copy()
        ref_source = "corrected pose fields"
    else:
        source = "laser odom fields"
        inc[1:] = relative(odoms[:-1], odoms[1:])
        start_pose = odoms[0]
    if any(r is not None for r in ref_l):
        first = next(r for r in ref_l if r is not None)
        ref = np.asarray([r if r is not None else first for r in ref_l], dtype=float)
        ref_source = "TRUEPOS"
    params["_laser_message"] = kind or ""
    return RobotLog(p, "carmen", np.asarray(t_l, dtype=float), ranges, no_ret, geometry, poses,
                    _chain(start_pose, inc), valid, source, None, ref, ref_source, counts,
                    params, {}, err.n, tuple(err.examples),
                    tuple(_cut_warning(src) + clock.warning(p)))


def _carmen_laser(tok: list[str], name: str):
    """(ranges (B,) float32, pose, odom, t, (n, start, fov), mount, field of t) of a laser line."""
    if name in ("FLASER", "RLASER"):
        if len(tok) < 2:
            raise ValueError(f"{name}: no beam count")
        try:
            nb = int(tok[1])
        except ValueError:
            raise ValueError(f"{name}: beam count {tok[1][:20]!r} is not an integer") from None
        if nb < 1 or nb > 100000:
            raise ValueError(f"{name}: beam count {nb} out of range")
        need = 2 + nb + 6 + 1 + 1  # ranges, pose, odom, timestamp, host (logger ts optional)
        if len(tok) < need:
            raise ValueError(f"{name}: expected {need + 1} fields for {nb} beams, got {len(tok)}")
        rng = _ranges32(_floats(tok, 2, 2 + nb, name), name, 2)
        f0 = 2 + nb
        v = _floats(tok, f0, f0 + 7, name)
        pose = _pose(v[0:3], name, f0, "pose")
        odom = _pose(v[3:6], name, f0 + 3, "odometry")
        yaw = math.pi if name == "RLASER" else 0.0
        return (rng, pose, odom, _time(v[6], name, f0 + 6),
                (nb, -math.pi / 2, None), (0.0, 0.0, yaw), f0 + 6)
    # ROBOTLASER1 type start fov res maxrange acc remission_mode n r... m rem... laser(3)
    # robot(3) tv rv fsafe ssafe turn ts host logger_ts
    if len(tok) < 10:
        raise ValueError(f"{name}: expected more fields, got {len(tok)}")
    hdr = _floats(tok, 2, 8, name)
    try:
        nb = int(tok[8])
    except ValueError:
        raise ValueError(f"{name}: beam count {tok[8][:20]!r} is not an integer") from None
    if nb < 1 or nb > 100000 or len(tok) < 10 + nb:
        raise ValueError(f"{name}: beam count {nb} does not fit the line ({len(tok)} fields)")
    rng = _ranges32(_floats(tok, 9, 9 + nb, name), name, 9)
    try:
        nrem = int(tok[9 + nb])
    except ValueError:
        raise ValueError(f"{name}: remission count {tok[9 + nb][:20]!r} is not an integer") from None
    base = 10 + nb + max(nrem, 0)
    if nrem < 0 or len(tok) < base + 13:
        raise ValueError(f"{name}: expected {base + 14} fields, got {len(tok)}")
    v = _floats(tok, base, base + 12, name)
    laser_pose = np.array(_pose(v[0:3], name, base, "laser pose"))
    robot_pose = np.array(_pose(v[3:6], name, base + 3, "robot pose"))
    _time(v[11], name, base + 11)
    m = relative(robot_pose, laser_pose)
    start, fov = hdr[0], hdr[1]
    if not (math.isfinite(start) and math.isfinite(fov) and 0 < fov <= 2 * math.pi + 1e-6):
        raise ValueError(f"{name}: bad start angle / field of view {start} {fov}")
    return (rng, (v[3], v[4], v[5]), (v[3], v[4], v[5]), v[11], (nb, start, fov),
            (float(m[0]), float(m[1]), float(m[2])), base + 11)


# -------------------------------------------------------------------------------- BreezySLAM


def read_breezyslam(path: str | os.PathLike[str], *, strict: bool = True,
                    robot: dict[str, float] | None = None,
                    progress: Callable[[int], None] | None = None) -> RobotLog:
    """Read a BreezySLAM / CoreSLAM ``.dat`` log: one scan per line, token 0 the timestamp (us),
    tokens 2, 3 the cumulative left, right encoder ticks, the last ``n_beams`` tokens before
    the final one... precisely tokens ``24 .. 24 + n_beams - 1`` the ranges (mm, 0 = no return).

    Odometry: differential drive from the ticks (``robot``, default :data:`BREEZY_ROBOT`),
    composed from the origin. Beams span ``fov_deg`` centred ahead, right to left.

    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "a.dat")
    >>> row = lambda t, l, r: " ".join(map(str, [t, 0, l, r] + [0] * 20 + [1000] * 682 + [0]))
    >>> _ = Path(p).write_text(row(0, 0, 0) + "\\n" + row(100000, 2000, 2000) + "\\n")
    >>> log = read_breezyslam(p)
    >>> log.n_scans, round(float(log.odom_pose[1, 0]), 4), round(float(log.ranges_m[0, 0]), 3)
    (2, 0.4838, 1.0)
    """
    p = str(path)
    rb = dict(BREEZY_ROBOT if robot is None else robot)
    nb = int(rb["n_beams"])
    src = _Lines(p, drop_cut_last=True)
    err = _Errors(p, strict)
    t_l: list[float] = []
    tick_l: list[tuple[int, int]] = []
    r_l: list[NDArray[np.float32]] = []
    clock = _Clock()
    max_mm = MAX_RANGE_M * 1000.0
    for line in src:
        if progress is not None and src.lineno % 200 == 0:
            progress(src.lineno)
        tok = line.split()
        if not tok:
            continue
        try:
            if not 24 + nb <= len(tok) <= 24 + nb + _BREEZY_EXTRA_FIELDS:
                raise ValueError(f"expected {24 + nb} to {24 + nb + _BREEZY_EXTRA_FIELDS} fields, got {len(tok)}")
            t_us = _int(tok[0], "field 0 (time stamp, us)")
            t = _time(t_us * 1e-6, "scan", 0)
            left = _int(tok[2], "field 2 (left encoder ticks)")
            right = _int(tok[3], "field 3 (right encoder ticks)")
            for j, v in ((2, left), (3, right)):
                if abs(v) > MAX_TICKS:
                    raise ValueError(f"field {j} ({'left' if j == 2 else 'right'} encoder ticks): {v} "
                                     f"is beyond +-{MAX_TICKS:.0e}")
            rr = np.asarray([_int(x, f"field {24 + j} (range, mm)") for j, x in enumerate(tok[24:24 + nb])],
                            dtype=np.float64)
            bad = (rr < 0) | (rr > max_mm)
            if bad.any():
                j = int(np.argmax(bad))
                raise ValueError(f"field {24 + j} (range, mm): {int(rr[j])} is outside 0 .. {max_mm:.0f} mm")
            clock.check(t, "scan", 0, src.lineno)
        except ValueError as e:
            err.bad(src.lineno, str(e))
            continue
        clock.commit(t)
        t_l.append(t_us * 1e-6)
        tick_l.append((left, right))
        r_l.append(rr.astype(np.float32) / 1000.0)
    if not t_l:
        raise LogFormatError(p, "", "no scan row in the file"
                             + (f" (line {src.cut_last_line}, the last, has no newline: dropped as cut short)"
                                if src.cut_last_line else ""))
    ticks = np.asarray(tick_l, dtype=np.int64)
    ranges = np.vstack(r_l).astype(np.float32)
    rmax = float(rb["range_max_m"])
    no_ret = ranges <= 0
    ranges[no_ret] = np.nan
    fov = math.radians(float(rb["fov_deg"]))
    angles = np.linspace(-fov / 2, fov / 2, nb)
    geom = LaserGeometry(angles, 0.02, rmax, (float(rb["laser_offset_m"]), 0.0, 0.0))
    odom = ticks_to_odometry(ticks, rb)
    return RobotLog(p, "breezyslam", np.asarray(t_l), ranges, no_ret, geom, None, odom,
                    np.ones(len(t_l), dtype=bool), "wheel encoders", ticks, None, "",
                    {"scan": len(t_l)}, {}, rb, err.n, tuple(err.examples),
                    tuple(_cut_warning(src) + clock.warning(p)))


def ticks_to_odometry(ticks: NDArray[np.int64] | NDArray[np.float64], robot: dict[str, float],
                      start: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Differential-drive odometry ``(N, 3)`` from cumulative ``ticks`` ``(N, 2)`` (left, right):
    each step moves ``(dl + dr) / 2`` along the mid-step heading and turns ``(dr - dl) / base``.

    >>> ticks_to_odometry(np.array([[0, 0], [1000, 1000]]), BREEZY_ROBOT)[1].round(4).tolist()
    [0.2419, 0.0, 0.0]
    """
    t = np.asarray(ticks, dtype=float)
    per_tick = 2 * math.pi * robot["wheel_radius_m"] / robot["ticks_per_rev"]
    d = np.diff(t, axis=0) * per_tick
    ds = 0.5 * (d[:, 0] + d[:, 1])
    dth = (d[:, 1] - d[:, 0]) / robot["wheel_base_m"]
    out = np.zeros((t.shape[0], 3))
    if start is not None:
        out[0] = start
    for k in range(1, t.shape[0]):
        th = out[k - 1, 2] + 0.5 * dth[k - 1]
        out[k, 0] = out[k - 1, 0] + ds[k - 1] * math.cos(th)
        out[k, 1] = out[k - 1, 1] + ds[k - 1] * math.sin(th)
        out[k, 2] = float(wrap_to_pi(out[k - 1, 2] + dth[k - 1]))
    return out


# ---------------------------------------------------------------------------------- ROS bags


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read_rosbag(path: str | os.PathLike[str], *, strict: bool = True, scan_topic: str | None = None,
                odom_topic: str | None = None, ref_topic: str | None = None,
                progress: Callable[[int], None] | None = None) -> RobotLog:
    """Read a ROS 2 bag (an ``.mcap`` file, or a rosbag2 directory / ``.db3`` file) with
    ``rosbags``: the ``sensor_msgs/msg/LaserScan`` topic (``scan_topic``, default the first),
    odometry from ``nav_msgs/msg/Odometry`` (else the ``odom -> base_link`` ``/tf``), reference
    from ``/ground_truth`` ``geometry_msgs/msg/PoseStamped`` (ftnav's MCAP logs) when present.
    Odometry and reference at a scan are the latest messages at or before its stamp. The laser
    mount is the ``base_link -> <scan frame>`` ``/tf_static`` transform when there is one.
    """
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:  # pragma: no cover - optional extra
        from ftnav.io import MissingExtraError

        raise MissingExtraError("reading ROS 2 bags", "dev") from None
    p = Path(path)
    bag = p.parent if p.suffix == ".db3" else p
    err = _Errors(str(p), strict)
    try:
        reader = AnyReader([bag])
        reader.open()
    except Exception as e:  # rosbags raises its own error types for every malformed bag
        raise LogFormatError(str(p), "", f"not a readable ROS 2 bag ({type(e).__name__}: {e})") from None
    counts: dict[str, int] = {}
    t_l: list[float] = []
    r_l: list[NDArray[np.float32]] = []
    geom: tuple[float, float, int, float, float, str] | None = None
    mount = (0.0, 0.0, 0.0)
    static: dict[tuple[str, str], tuple[float, float, float]] = {}
    try:
        cons = reader.connections
        types = {c.topic: c.msgtype for c in cons}
        scans = [c for c in cons if c.msgtype == "sensor_msgs/msg/LaserScan"]
        if scan_topic is not None:
            scans = [c for c in scans if c.topic == scan_topic]
        if not scans:
            raise LogFormatError(str(p), "", f"no sensor_msgs/msg/LaserScan topic (topics: {sorted(types)})")
        scan_t = scans[0].topic
        odoms = [c for c in cons if c.msgtype == "nav_msgs/msg/Odometry"
                 and (odom_topic is None or c.topic == odom_topic)]
        odo_t = odoms[0].topic if odoms else None
        refs = [c for c in cons if c.msgtype == "geometry_msgs/msg/PoseStamped"
                and c.topic == (ref_topic or "/ground_truth")]
        ref_t = refs[0].topic if refs else None
        want = [c for c in cons if c.topic in {scan_t, odo_t, ref_t, "/tf", "/tf_static"}]
        odo_s: list[tuple[float, tuple[float, float, float]]] = []
        ref_s: list[tuple[float, tuple[float, float, float]]] = []
        for i, (con, _ts, raw) in enumerate(reader.messages(connections=want)):
            if progress is not None and i % 1000 == 0:
                progress(i)
            try:
                msg = reader.deserialize(raw, con.msgtype)
            except Exception as e:  # corrupt CDR payload
                err.bad(i + 1, f"message {i + 1} on {con.topic}: cannot decode ({type(e).__name__})")
                continue
            counts[con.topic] = counts.get(con.topic, 0) + 1
            if con.topic == scan_t:
                r = np.asarray(msg.ranges, dtype=np.float32)
                g = (float(msg.angle_min), float(msg.angle_increment), int(r.shape[0]),
                     float(msg.range_min), float(msg.range_max), str(msg.header.frame_id))
                if geom is None:
                    geom = g
                elif g[2] != geom[2]:
                    err.bad(i + 1, f"scan with {g[2]} beams, earlier scans had {geom[2]}")
                    continue
                st = msg.header.stamp
                t_l.append(st.sec + st.nanosec * 1e-9)
                r_l.append(r)
            elif con.topic == odo_t:
                ps = msg.pose.pose
                st = msg.header.stamp
                odo_s.append((st.sec + st.nanosec * 1e-9,
                              (float(ps.position.x), float(ps.position.y), _yaw(ps.orientation))))
            elif con.topic == ref_t:
                ps = msg.pose
                st = msg.header.stamp
                ref_s.append((st.sec + st.nanosec * 1e-9,
                              (float(ps.position.x), float(ps.position.y), _yaw(ps.orientation))))
            else:
                for tr in msg.transforms:
                    a, b = str(tr.header.frame_id).lstrip("/"), str(tr.child_frame_id).lstrip("/")
                    v = tr.transform
                    pose = (float(v.translation.x), float(v.translation.y), _yaw(v.rotation))
                    if con.topic == "/tf_static":
                        static[(a, b)] = pose
                    elif a == "odom" and b == "base_link" and odo_t is None:
                        st = tr.header.stamp
                        odo_s.append((st.sec + st.nanosec * 1e-9, pose))
    except LogFormatError:
        raise
    except Exception as e:  # truncated chunk, bad index, ...
        raise LogFormatError(str(p), "", f"cannot read the bag ({type(e).__name__}: {e})") from None
    finally:
        reader.close()
    if not t_l or geom is None:
        raise LogFormatError(str(p), "", "no laser scan in the bag")
    a0, da, nb, rmin, rmax, frame = geom
    if ("base_link", frame.lstrip("/")) in static:
        mount = static[("base_link", frame.lstrip("/"))]
    ranges = np.vstack(r_l).astype(np.float32)
    with np.errstate(invalid="ignore"):
        no_ret = np.isposinf(ranges) | (ranges >= rmax)
        ranges[~np.isfinite(ranges) | (ranges < rmin) | no_ret] = np.nan
    angles = a0 + da * np.arange(nb)
    n = len(t_l)
    ts = np.asarray(t_l)

    def at_scans(seq: list[tuple[float, tuple[float, float, float]]]) -> list[tuple[float, float, float] | None]:
        # the latest message stamped at or before each scan (stamps, not arrival order)
        if not seq:
            return [None] * n
        seq = sorted(seq, key=lambda v: v[0])
        st = np.asarray([v[0] for v in seq])
        j = np.searchsorted(st, ts + 1e-9, side="right") - 1
        return [seq[i][1] if i >= 0 else None for i in j]

    odo_at = at_scans(odo_s)
    ref_at = at_scans(ref_s)
    have = [o for o in odo_at if o is not None]
    if have:
        o = np.asarray([x if x is not None else have[0] for x in odo_at], dtype=float)
        valid = np.asarray([x is not None for x in odo_at])
        source = odo_t or "/tf odom -> base_link"
    else:
        o = None
        valid = np.zeros(n, dtype=bool)
        source = "none"
    if valid.size:
        valid[0] = True
    ref = None
    if any(r is not None for r in ref_at):
        first = next(r for r in ref_at if r is not None)
        ref = np.asarray([r if r is not None else first for r in ref_at], dtype=float)
    return RobotLog(str(p), "rosbag", np.asarray(t_l), ranges, no_ret,
                    LaserGeometry(angles, rmin, rmax, mount), None, o, valid, source, None, ref,
                    ref_t or "", counts, {}, {}, err.n, tuple(err.examples))


# ------------------------------------------------------------------------------- dispatcher


def log_format(path: str | os.PathLike[str]) -> str:
    """``carmen``, ``breezyslam`` or ``rosbag`` from the file name (``.gz`` stripped).

    >>> log_format("intel.clf.gz"), log_format("exp1.dat"), log_format("run.mcap")
    ('carmen', 'breezyslam', 'rosbag')
    """
    p = Path(path)
    name = p.name.lower()
    if name.endswith(".gz"):
        name = name[:-3]
    if p.is_dir() or name.endswith((".mcap", ".db3")):
        return "rosbag"
    if name.endswith(".dat"):
        return "breezyslam"
    return "carmen"


def read_log(path: str | os.PathLike[str], *, strict: bool = True,
             progress: Callable[[int], None] | None = None, **kw: Any) -> RobotLog:
    """Read any supported log (format from the file name, see :func:`log_format`)."""
    fmt = log_format(path)
    if not Path(path).exists():
        raise LogFormatError(str(path), "", "no such file")
    if fmt == "rosbag":
        return read_rosbag(path, strict=strict, progress=progress, **kw)
    if fmt == "breezyslam":
        return read_breezyslam(path, strict=strict, progress=progress, **kw)
    return read_carmen(path, strict=strict, progress=progress, **kw)


def iter_lines(path: str | os.PathLike[str]) -> Iterable[str]:
    """The text lines of a plain or gzip file, streamed (errors as :class:`LogFormatError`)."""
    return _Lines(path)
