"""ROS ``map_server`` maps: ``.yaml`` + ``.pgm``/``.png`` read and written as Nav2 does.

The YAML fields are the ones Nav2's ``nav2_map_server`` (``map_io.cpp``) honours:

``image``
    Image file, relative to the YAML file unless absolute.
``resolution``
    Metres per pixel, > 0.
``origin``
    ``[x, y, yaw]``: pose of the lower-left pixel in the map frame (m, m, rad).
``negate``
    0/1 (or false/true). With 0, white is free: occupancy ``p = (255 - v) / 255`` for an
    8-bit grey value ``v``; with 1, ``p = v / 255``.
``occupied_thresh``, ``free_thresh``
    ``p >= occupied_thresh`` is occupied (100), ``p <= free_thresh`` is free (0).
``mode`` (optional, default ``trinary``)
    ``trinary``: everything else is unknown (-1). ``scale``: in-between values become
    ``round(100 (p - free_thresh) / (occupied_thresh - free_thresh))``. ``raw``: the grey value
    itself is the cell value, values above 100 are unknown; ``negate`` does not apply.
    In ``trinary`` and ``scale`` a pixel whose alpha is below 255 is unknown.

Images: PGM (binary ``P5`` and ASCII ``P2``, 8 or 16 bit) with the reader and writer in this
module; PNG and the other formats Pillow reads through Pillow (an optional dependency). A 16-bit
or non-255 ``maxval`` grey value is scaled to 8 bit first (as GraphicsMagick does for Nav2);
colour pixels become grey by the Rec.601 luma ``0.299 R + 0.587 G + 0.114 B``.

The grid is returned in ftnav's Nav2 convention (:class:`ftnav.world.grid.Grid`): ``int8`` with
-1 unknown / 0 free / 100 occupied (``scale`` and ``raw`` also give values in between), row 0 is
the *bottom* image row, ``origin_xy_m`` = the YAML ``origin`` x, y and ``origin_yaw_rad`` its yaw.

Unknown YAML keys are ignored, as Nav2 ignores them; their names are kept in
:attr:`RosMap.extra_keys`. Every malformed input raises :class:`ftnav.errors.MapFormatError`
naming the file, the field and the reason.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError, MapFormatError
from ftnav.fileio import atomic_write_bytes, load_yaml, read_input_bytes
from ftnav.world.grid import Grid

__all__ = [
    "MODES",
    "RosMap",
    "load_ros_map",
    "save_ros_map",
    "occupancy_lut",
    "read_pgm",
    "write_pgm",
]

MODES = ("trinary", "scale", "raw")
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PGM_WHITESPACE = b" \t\n\r\v\f"
_EOL = re.compile(rb"[\r\n]")

MIN_RESOLUTION_M = 1e-6
"""Finest map resolution accepted (m per cell)."""
MAX_RESOLUTION_M = 1000.0
"""Coarsest map resolution accepted (m per cell)."""
MAX_EXTENT_M = 1e7
"""Largest map extent and origin coordinate accepted (m): beyond it metres lose centimetres."""

_REQUIRED = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
_KNOWN = (*_REQUIRED, "mode")


@dataclass(frozen=True, slots=True)
class RosMap:
    """A map_server map: the grid plus the metadata it was read with (or written with).

    Attributes
    ----------
    grid : Grid
        ``int8`` data ``(H, W)``, -1 unknown / 0 free / 100 occupied, row 0 = bottom row.
    yaml_path : Path
        The YAML file.
    image_path : Path
        The image file, resolved against the YAML's folder.
    resolution_m : float
        Cell side (m).
    origin : (3,) tuple
        ``(x_m, y_m, yaw_rad)`` of the lower-left pixel in the map frame.
    negate : bool
        ``True`` if dark pixels mean free.
    occupied_thresh, free_thresh : float
        Occupancy-probability thresholds in [0, 1], ``free_thresh < occupied_thresh``.
    mode : str
        ``trinary``, ``scale`` or ``raw``.
    extra_keys : tuple of str
        YAML keys that Nav2 does not read (ignored).
    """

    grid: Grid
    yaml_path: Path
    image_path: Path
    resolution_m: float
    origin: tuple[float, float, float]
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str
    extra_keys: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# pixel value -> cell value


def occupancy_lut(mode: str, negate: bool, occupied_thresh: float, free_thresh: float) -> NDArray:
    """Cell value for each 8-bit grey value, as Nav2's ``map_io`` computes it.

    Returns a ``(256,)`` ``int8`` array ``lut`` so that ``cell = lut[grey]``. Occupancy
    ``p = (255 - v) / 255`` (``v / 255`` when negated) is compared in float64, so a threshold that
    is an exact multiple of 1/255 is honoured exactly.

    >>> lut = occupancy_lut("trinary", False, 0.65, 0.196)
    >>> int(lut[0]), int(lut[205]), int(lut[254])
    (100, -1, 0)
    >>> int(occupancy_lut("trinary", False, 0.65, 0.25)[205])  # depot.yaml: grey 205 is free
    0
    >>> occupancy_lut("scale", False, 1.0, 0.0)[[0, 128, 255]].tolist()
    [100, 50, 0]
    >>> occupancy_lut("raw", True, 0.65, 0.196)[[0, 100, 101]].tolist()
    [0, 100, -1]
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    v = np.arange(256, dtype=np.int64)
    if mode == "raw":
        return np.where(v <= 100, v, -1).astype(np.int8)
    p = v / 255.0 if negate else (255 - v) / 255.0
    out = np.full(256, -1, dtype=np.int64)
    if mode == "scale":
        between = (p > free_thresh) & (p < occupied_thresh)
        scaled = np.floor((p - free_thresh) / (occupied_thresh - free_thresh) * 100.0 + 0.5)
        out[between] = scaled[between].astype(np.int64)
    out[p >= occupied_thresh] = 100
    out[p <= free_thresh] = 0
    return out.astype(np.int8)


# --------------------------------------------------------------------------------------------
# PGM


def read_pgm(path: str | os.PathLike[str], data: bytes | None = None) -> tuple[NDArray, int]:
    """Read a PGM image (``P5`` binary or ``P2`` ASCII, maxval 1..65535).

    Parameters
    ----------
    path : path-like
        The file (named in errors; read unless ``data`` is given).
    data : bytes, optional
        The file's content.

    Returns
    -------
    pixels : (H, W) uint16 array
        Grey values as stored, first row = top of the image.
    maxval : int
        The header's maximum grey value.

    Examples
    --------
    >>> px, maxval = read_pgm("x.pgm", b"P2\\n# c\\n3 2\\n255\\n0 1 2\\n3 4 255\\n")
    >>> px.tolist(), maxval
    ([[0, 1, 2], [3, 4, 255]], 255)
    """
    fname = str(path)
    if data is None:
        data = _read_bytes(path, "image")
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise MapFormatError(fname, "magic", f"expected PGM magic P5 or P2, got {magic!r}")
    pos = 2
    values: list[int] = []
    names = ("width", "height", "maxval")
    for name in names:
        start = pos
        while True:  # whitespace and comments before a header token
            while pos < len(data) and data[pos] in _PGM_WHITESPACE:
                pos += 1
            if pos < len(data) and data[pos] == ord("#"):
                m = _EOL.search(data, pos)  # not byte by byte: a comment may be megabytes long
                pos = m.start() if m else len(data)
                continue
            break
        if pos >= len(data):
            raise MapFormatError(fname, name, "truncated: file ends in the header")
        if pos == start:
            raise MapFormatError(fname, "header", f"expected whitespace before {name}")
        tok_start = pos
        while pos < len(data) and data[pos] not in _PGM_WHITESPACE and data[pos] != ord("#"):
            pos += 1
            if pos - tok_start > 20:
                raise MapFormatError(fname, name, "expected a decimal integer of at most 20 digits")
        tok = data[tok_start:pos]
        if not tok:
            raise MapFormatError(fname, name, "truncated: file ends in the header")
        if not tok.isdigit():
            raise MapFormatError(fname, name, f"expected a decimal integer, got {tok[:20]!r}")
        values.append(int(tok))
    width, height, maxval = values
    if width < 1 or height < 1:
        raise MapFormatError(fname, "width" if width < 1 else "height", "must be >= 1")
    if not 1 <= maxval <= 65535:
        raise MapFormatError(fname, "maxval", f"must be in 1..65535, got {maxval}")
    if pos >= len(data) or data[pos] not in _PGM_WHITESPACE:
        raise MapFormatError(fname, "header", "expected one whitespace character after maxval")
    pos += 1
    n = width * height
    if magic == b"P5":
        itemsize = 1 if maxval < 256 else 2
        raster = data[pos:]
        if len(raster) < n * itemsize:
            raise MapFormatError(
                fname, "pixels",
                f"truncated: expected {n * itemsize} bytes of pixel data, found {len(raster)}",
            )
        tail = raster[n * itemsize:]
        if tail.strip(_PGM_WHITESPACE):
            raise MapFormatError(
                fname, "pixels", f"{len(tail)} bytes after the pixel data (multi-image PGM?)"
            )
        dtype = np.uint8 if itemsize == 1 else np.dtype(">u2")
        px = np.frombuffer(raster, dtype=dtype, count=n).astype(np.uint16)
    else:
        tokens = data[pos:].split()
        if len(tokens) != n:
            raise MapFormatError(
                fname, "pixels", f"expected {n} ASCII grey values, found {len(tokens)}"
            )
        bad = next((t for t in tokens if not t.isdigit()), None)
        if bad is not None:
            raise MapFormatError(fname, "pixels", f"not a decimal grey value: {bad[:20]!r}")
        big = np.array([int(t) for t in tokens], dtype=np.int64)
        if big.max() > 65535:
            raise MapFormatError(fname, "pixels", f"grey value {int(big.max())} exceeds maxval")
        px = big.astype(np.uint16)
    if int(px.max()) > maxval:
        raise MapFormatError(
            fname, "pixels", f"grey value {int(px.max())} exceeds maxval {maxval}"
        )
    return px.reshape(height, width), maxval


def write_pgm(pixels: NDArray, comment: str = "") -> bytes:
    """Encode ``(H, W)`` ``uint8`` grey values (first row = top) as binary PGM (``P5``).

    >>> b = write_pgm(np.array([[0, 255]], dtype=np.uint8))
    >>> b
    b'P5\\n2 1\\n255\\n\\x00\\xff'
    >>> read_pgm("t.pgm", b)[0].tolist()
    [[0, 255]]
    """
    px = np.asarray(pixels)
    if px.ndim != 2 or px.dtype != np.uint8 or px.size == 0:
        raise ValueError(f"write_pgm needs a non-empty 2-D uint8 array, got {px.dtype} {px.shape}")
    if any(c in comment for c in "\r\n"):
        raise ValueError("a PGM comment must be one line")
    head = "P5\n" + (f"# {comment}\n" if comment else "") + f"{px.shape[1]} {px.shape[0]}\n255\n"
    return head.encode("ascii") + np.ascontiguousarray(px).tobytes()


def _to_8bit(px: NDArray, maxval: int) -> NDArray[np.uint8]:
    """Scale grey values in 0..maxval to 0..255 (rounded half up)."""
    if maxval == 255:
        return px.astype(np.uint8)
    v = px.astype(np.int64)
    return ((v * 510 + maxval) // (2 * maxval)).astype(np.uint8)


# --------------------------------------------------------------------------------------------
# images


def _pil():
    try:
        from PIL import Image
    except ImportError:
        return None
    return Image


def _read_image(path: Path) -> tuple[NDArray[np.uint8], NDArray[np.uint8] | None]:
    """8-bit grey ``(H, W)`` (top row first) and alpha ``(H, W)`` or ``None``."""
    data = _read_bytes(path, "image")
    if path.suffix.lower() == ".pgm" or data[:1] == b"P" or not data:  # PGM: our strict reader
        px, maxval = read_pgm(path, data)
        return _to_8bit(px, maxval), None
    Image = _pil()
    if Image is None:
        kind = "PNG" if data.startswith(_PNG_SIGNATURE) else "a non-PGM image"
        raise MapFormatError(
            str(path), "image", f"reading {kind} needs Pillow (pip install pillow)"
        )
    try:
        with Image.open(io.BytesIO(data)) as im:
            im.load()
            return _pil_to_grey(im)
    except MapFormatError:
        raise
    except Exception as exc:  # Pillow raises many types for bad files
        msg = " ".join(str(exc).split()) or type(exc).__name__
        raise MapFormatError(str(path), "image", f"unreadable image: {msg}") from None


def _pil_to_grey(im) -> tuple[NDArray[np.uint8], NDArray[np.uint8] | None]:
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I"):
        v = np.asarray(im).astype(np.int64)
        if v.min() < 0 or v.max() > 65535:
            raise ValueError(f"{mode} values outside 0..65535")
        return _to_8bit(v, 65535), None
    if mode == "F":
        raise ValueError("floating-point images are not map images")
    has_alpha = "A" in im.getbands() or "transparency" in im.info
    if mode == "L" and not has_alpha:
        return np.asarray(im, dtype=np.uint8).copy(), None
    if mode in ("L", "LA") or mode == "1" and not has_alpha:
        la = np.asarray(im.convert("LA"), dtype=np.uint8)
        return la[..., 0].copy(), (la[..., 1].copy() if has_alpha else None)
    rgba = np.asarray(im.convert("RGBA" if has_alpha else "RGB"), dtype=np.int64)
    grey = (299 * rgba[..., 0] + 587 * rgba[..., 1] + 114 * rgba[..., 2] + 500) // 1000
    alpha = rgba[..., 3].astype(np.uint8) if has_alpha else None
    return grey.astype(np.uint8), alpha


# --------------------------------------------------------------------------------------------
# YAML


MAX_IMAGE_BYTES = 256 * 2**20
"""Largest map image read (bytes)."""
MAX_MAP_YAML_BYTES = 2**20
"""Largest map YAML read (bytes): it holds six fields."""


def _read_bytes(path: str | os.PathLike[str], field: str) -> bytes:
    limit = MAX_MAP_YAML_BYTES if field == "yaml" else MAX_IMAGE_BYTES
    return read_input_bytes(path, field, limit, MapFormatError)


def _number(doc: dict, key: str, fname: str) -> float:
    v = doc[key]
    if isinstance(v, bool) or not isinstance(v, int | float | str):
        raise MapFormatError(fname, key, f"expected a number, got {type(v).__name__} {str(v)[:40]!r}")
    try:
        x = float(v)  # yaml-cpp also reads '5e-2', which PyYAML's YAML 1.1 leaves a string
    except ValueError:
        raise MapFormatError(fname, key, f"expected a number, got {str(v)[:40]!r}") from None
    if not math.isfinite(x):
        raise MapFormatError(fname, key, f"must be finite, got {str(v)[:40]!r}")
    return x


def _parse_yaml(yaml_path: Path) -> tuple[dict, Path]:
    fname = str(yaml_path)
    raw = _read_bytes(yaml_path, "yaml")
    doc = load_yaml(raw, fname, "yaml", error=MapFormatError)
    if not isinstance(doc, dict):
        raise MapFormatError(
            fname, "yaml", f"expected a mapping of map fields, got {type(doc).__name__}"
        )
    missing = [k for k in _REQUIRED if k not in doc]
    if missing:
        raise MapFormatError(fname, missing[0], "required field is missing")
    image = doc["image"]
    if not isinstance(image, str) or not image.strip():
        raise MapFormatError(fname, "image", f"expected a non-empty file name, got {image!r}")
    image_path = Path(image) if os.path.isabs(image) else yaml_path.parent / image
    return doc, image_path


def _validate_thresholds(fname: str, occupied: float, free: float) -> None:
    for key, x in (("occupied_thresh", occupied), ("free_thresh", free)):
        if not 0.0 <= x <= 1.0:
            raise MapFormatError(fname, key, f"must be in [0, 1], got {x}")
    if not free < occupied:
        raise MapFormatError(
            fname, "free_thresh", f"must be < occupied_thresh ({occupied}), got {free}"
        )


def load_ros_map(yaml_path: str | os.PathLike[str]) -> RosMap:
    """Load a map_server map (``.yaml`` naming a ``.pgm``/``.png``) as Nav2 loads it.

    Parameters
    ----------
    yaml_path : path-like
        The map's YAML file.

    Returns
    -------
    RosMap
        ``grid.data`` is ``(H, W)`` ``int8``; ``grid.data[iy, ix]`` with ``iy = 0`` the bottom
        image row; cell ``(ix, iy)`` has its lower-left corner at
        ``origin + (ix, iy) * resolution`` (rotated by the origin yaw).

    Raises
    ------
    MapFormatError
        Missing file or field, wrong type, out-of-range value, malformed image.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "m.pgm").write_bytes(b"P2 2 2 255  0 205  254 254 ")
    >>> _ = (d / "m.yaml").write_text("image: m.pgm\\nresolution: 0.5\\norigin: [1, 2, 0]\\n"
    ...                             "negate: 0\\noccupied_thresh: 0.65\\nfree_thresh: 0.196\\n")
    >>> m = load_ros_map(d / "m.yaml")
    >>> m.grid.data.tolist()  # bottom row first
    [[0, 0], [100, -1]]
    >>> m.grid.origin_xy_m, m.mode
    ((1.0, 2.0), 'trinary')
    """
    ypath = Path(yaml_path)
    fname = str(ypath)
    doc, image_path = _parse_yaml(ypath)
    resolution = _number(doc, "resolution", fname)
    if resolution <= 0:
        raise MapFormatError(fname, "resolution", f"must be > 0, got {doc['resolution']!r}")
    if not MIN_RESOLUTION_M <= resolution <= MAX_RESOLUTION_M:
        raise MapFormatError(fname, "resolution", f"must be in [{MIN_RESOLUTION_M:g}, {MAX_RESOLUTION_M:g}] m "
                             f"per cell, got {resolution:g}")
    origin = doc["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise MapFormatError(fname, "origin", f"expected [x, y, yaw], got {str(origin)[:60]}")
    ox, oy, oyaw = (_number({"origin": o}, "origin", fname) for o in origin)
    if max(abs(ox), abs(oy)) > MAX_EXTENT_M or abs(oyaw) > 100.0:
        raise MapFormatError(fname, "origin", f"must be within {MAX_EXTENT_M:g} m (and a yaw within 100 rad), "
                             f"got [{ox:g}, {oy:g}, {oyaw:g}]")
    negate = doc["negate"]
    if negate not in (0, 1) or not isinstance(negate, int):  # bool is an int
        raise MapFormatError(fname, "negate", f"expected 0, 1, true or false, got {negate!r}")
    occupied = _number(doc, "occupied_thresh", fname)
    free = _number(doc, "free_thresh", fname)
    _validate_thresholds(fname, occupied, free)
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapFormatError(fname, "mode", f"expected one of {', '.join(MODES)}, got {mode!r}")

    grey, alpha = _read_image(image_path)
    lut = occupancy_lut(mode, bool(negate), occupied, free)
    cells = lut[grey]
    if alpha is not None and mode != "raw":
        cells[alpha < 255] = -1
    if max(cells.shape) * resolution > MAX_EXTENT_M:
        raise MapFormatError(fname, "resolution", f"{cells.shape[1]} x {cells.shape[0]} cells of {resolution:g} m "
                             f"span more than {MAX_EXTENT_M:g} m")
    grid = Grid(np.ascontiguousarray(cells[::-1]), resolution, (ox, oy), oyaw)
    extra = tuple(sorted(str(k) for k in doc if k not in _KNOWN))
    return RosMap(grid, ypath, image_path, resolution, (ox, oy, oyaw), bool(negate),
                  occupied, free, mode, extra)


# --------------------------------------------------------------------------------------------
# writing


def _cells_of(grid: Grid) -> NDArray[np.int8]:
    d = np.asarray(grid.data)
    if d.dtype == np.bool_:
        return np.where(d, 100, 0).astype(np.int8)
    if not np.issubdtype(d.dtype, np.integer):
        raise ValueError(
            f"save_ros_map needs bool or integer cells (-1, 0..100), got dtype {d.dtype}"
        )
    if d.size == 0:
        raise ValueError("save_ros_map needs a non-empty grid")
    bad = (d < -1) | (d > 100)
    if bad.any():
        raise ValueError(f"cell values must be -1 or 0..100, found {int(d[bad].flat[0])}")
    return d.astype(np.int8)


def _pixel_for_values(
    values: NDArray, mode: str, negate: bool, occupied: float, free: float
) -> NDArray[np.int64]:
    """For each cell value in ``values`` (``(K,)``), a grey value the loader maps back to it."""
    lut = occupancy_lut(mode, negate, occupied, free).astype(np.int64)
    out = np.empty(len(values), dtype=np.int64)
    for k, t in enumerate(values.tolist()):
        if mode == "raw":
            canonical = 255 if t < 0 else t
        elif mode == "trinary":
            canonical = {-1: 205, 0: 254}.get(t, 0)
            canonical = 255 - canonical if negate else canonical
        else:
            p = free + t / 100.0 * (occupied - free) if t >= 0 else 0.5
            canonical = round(255 * (p if negate else 1.0 - p))
        cand = np.flatnonzero(lut == t)
        if cand.size == 0:
            raise ValueError(
                f"mode {mode!r} with free_thresh={free}, occupied_thresh={occupied}, "
                f"negate={int(negate)} has no grey value that loads as {t}"
                + ("; use image_format='png' (alpha marks unknown)" if t == -1 else "")
            )
        out[k] = cand[np.argmin(np.abs(cand - canonical))]
    return out


def _yaml_float(x: float) -> str:
    s = repr(float(x))
    if "e" in s:
        mant, exp = s.split("e")
        s = (mant if "." in mant else mant + ".0") + "e" + exp  # PyYAML needs the dot
    return s


def save_ros_map(
    grid: Grid,
    yaml_path: str | os.PathLike[str],
    image_format: str = "pgm",
    mode: str = "trinary",
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    image_name: str | None = None,
) -> RosMap:
    """Write ``grid`` as a map_server map (YAML + image), each file atomically.

    Grey values are chosen so that :func:`load_ros_map` (and Nav2) gives the same cells back:
    in ``trinary`` mode 254 free / 0 occupied / 205 unknown (Nav2's ``map_saver`` values),
    flipped when ``negate``; in ``scale`` mode a grey level per value 0..100 (unknown needs
    ``image_format='png'``: a transparent pixel); in ``raw`` mode the value itself, 255 unknown.
    ``trinary`` keeps only -1, 0 and 100: other values are thresholded like Nav2's saver does
    (``<= round(100 free_thresh)`` free, ``>= round(100 occupied_thresh)`` occupied).

    Parameters
    ----------
    grid : Grid
        ``(H, W)`` ``bool`` (True = occupied) or integer cells in {-1} U [0, 100]; row 0 =
        bottom. Its origin and yaw go to ``origin``.
    yaml_path : path-like
        The YAML file to write; the image goes beside it.
    image_format : {'pgm', 'png'}
        ``png`` needs Pillow.
    mode : {'trinary', 'scale', 'raw'}
    negate : bool
    occupied_thresh, free_thresh : float
        Written to the YAML. The defaults (0.65, 0.196) are ROS's classic values; with
        ``free_thresh`` >= 0.197 grey 205 would load as free.
    image_name : str, optional
        Image file name (default: the YAML's stem plus the format's extension).

    Returns
    -------
    RosMap
        What was written (its grid is the one :func:`load_ros_map` returns).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> g = Grid(np.array([[0, 100], [-1, 0]], dtype=np.int8), 0.05, (-1.0, 2.0))
    >>> _ = save_ros_map(g, d / "out.yaml")
    >>> sorted(p.name for p in d.iterdir())
    ['out.pgm', 'out.yaml']
    >>> load_ros_map(d / "out.yaml").grid.data.tolist()
    [[0, 100], [-1, 0]]
    """
    ypath = Path(yaml_path)
    fname = str(ypath)
    fmt = image_format.lower()
    if fmt not in ("pgm", "png"):
        raise InputError(fname, "image_format", f"expected 'pgm' or 'png', got {image_format!r}")
    if mode not in MODES:
        raise InputError(fname, "mode", f"expected one of {', '.join(MODES)}, got {mode!r}")
    _validate_thresholds(fname, float(occupied_thresh), float(free_thresh))
    ox, oy = (float(v) for v in grid.origin_xy_m)
    yaw = float(grid.origin_yaw_rad)
    if not all(math.isfinite(v) for v in (ox, oy, yaw)):
        raise InputError(fname, "origin", f"must be finite, got {(ox, oy, yaw)}")
    name = image_name if image_name is not None else f"{ypath.stem}.{fmt}"
    if not name or "/" in name or "\\" in name:
        raise InputError(fname, "image", f"expected a plain file name, got {name!r}")
    Image = _pil() if fmt == "png" else None
    if fmt == "png" and Image is None:
        raise InputError(fname, "image_format", "writing PNG needs Pillow (pip install pillow)")

    cells = _cells_of(grid)
    occ_i, free_i = round(100 * occupied_thresh), round(100 * free_thresh)
    if mode == "trinary":  # Nav2 map_saver's rule for in-between values
        inner = (cells >= 0) & (cells <= 100)
        cells = np.where(inner & (cells <= free_i), 0,
                         np.where(inner & (cells >= occ_i), 100, -1)).astype(np.int8)
    transparent = None
    if mode == "scale" and fmt == "png" and (cells < 0).any():
        transparent = cells < 0
        cells = np.where(transparent, 0, cells).astype(np.int8)
    values = np.unique(cells)
    pix = _pixel_for_values(values, mode, bool(negate), occupied_thresh, free_thresh)
    lut = np.zeros(256, dtype=np.uint8)
    lut[values.astype(np.int64) + 1] = pix
    grey = lut[cells.astype(np.int64) + 1][::-1]  # image rows top-down
    if fmt == "pgm":
        payload = write_pgm(grey, comment="written by ftnav")
    else:
        assert Image is not None
        if transparent is not None:
            arr = np.stack([grey, np.where(transparent[::-1], 0, 255).astype(np.uint8)], axis=-1)
        else:
            arr = grey
        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(arr)).save(buf, format="PNG")
        payload = buf.getvalue()

    image_field = name if re.fullmatch(r"[A-Za-z0-9_.+-]+", name) else json.dumps(name)
    text = (
        f"image: {image_field}\n"
        f"mode: {mode}\n"
        f"resolution: {_yaml_float(grid.resolution_m)}\n"
        f"origin: [{_yaml_float(ox)}, {_yaml_float(oy)}, {_yaml_float(yaw)}]\n"
        f"negate: {int(bool(negate))}\n"
        f"occupied_thresh: {_yaml_float(occupied_thresh)}\n"
        f"free_thresh: {_yaml_float(free_thresh)}\n"
    )
    image_path = ypath.parent / name
    atomic_write_bytes(image_path, payload)  # image first: a YAML never names a missing image
    atomic_write_bytes(ypath, text.encode("utf-8"))
    out = occupancy_lut(mode, bool(negate), occupied_thresh, free_thresh)[grey[::-1]]
    if transparent is not None:
        out = np.where(transparent, -1, out).astype(np.int8)
    written = Grid(np.ascontiguousarray(out), float(grid.resolution_m), (ox, oy), yaw)
    return RosMap(written, ypath, image_path, float(grid.resolution_m), (ox, oy, yaw),
                  bool(negate), float(occupied_thresh), float(free_thresh), mode)
