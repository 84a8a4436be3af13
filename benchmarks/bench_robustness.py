"""Hostile-input corpus through the CLI: every bad file must end in one clean error line.

Generates >= 300 hostile files over every reader (scenario YAML, ROS map yaml + pgm, MovingAI
.map / .scen, DRNN weights and data-set .npz, BARN files, robot logs CARMEN / BreezySLAM) and
classes of damage (truncated, huge headers, wrong types, NaN / inf / 1e308, negative sizes,
deep nesting, billion laughs, binary garbage, zip bombs, lying .npy headers, object arrays,
folders / FIFOs / devices where files are expected, paths outside the folder, ...). Each one
runs through ``python -m ftnav.cli`` in a subprocess with a 60 s timeout and an address-space
limit of 1 GB (``resource.setrlimit(RLIMIT_AS)``), and is classed as:

* ``clean``: exit 2 with exactly one line ``ftnav: error: ...`` on stderr, no traceback, and
  none of the file's secret marker echoed;
* ``traceback``: a traceback, any other exit status, or a kill by a signal (e.g. out of memory);
* ``hang``: still running after 60 s;
* ``accepted``: exit 0 (accepted nonsense: every corpus file is invalid by construction);
* ``echoed``: a clean-looking error that quotes the file's secret content;
* ``warned``: a case marked ``warn`` (what real logs have: a robot log whose last line lost its
  newline, scan time stamps stepping back by <= 5 s) exited 0 with a ``ftnav: warning: FILE: line N``
  line on stderr, as designed (exit 0 without that line is ``accepted``).

Target: 0 tracebacks, 0 hangs, 0 accepted, 0 echoed. ``--quick`` runs every 25th case, 13 cases
over every class (about a minute on an idle 2-core machine; CLI start-up dominates). Results:
``benchmarks/results/robustness[_quick].json``.
"""

from __future__ import annotations

import argparse
import contextlib
import gzip
import io
import json
import os
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR as RESULTS  # noqa: E402
from _common import machine_info, write_result  # noqa: E402

SECRET = "SECRET-CONTENT-7731"
TIMEOUT_S = 60.0
MEM_BYTES = 2**30
SHARED = next((p / "shared" / "data" for p in Path(__file__).resolve().parents if (p / "shared" / "data").is_dir()),
              Path("/nonexistent"))


@dataclass
class Case:
    cls: str  # reader class
    name: str  # what is wrong
    args: list[str]  # CLI arguments
    env: dict[str, str] = field(default_factory=dict)
    secret: bool = False  # the file holds SECRET; an error must not quote it
    valid: bool = False  # hostile in form but valid data: must be accepted (exit 0)
    warn: bool = False  # what real logs have (a cut last line): exit 0 with a warning naming the line


# ----------------------------------------------------------------------------- helpers


def _npy(arr: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=True)
    return buf.getvalue()


def _npy_header(shape, descr="<f8", version=1) -> bytes:
    d = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape!r}, }}"
    pad = 64 - (10 + len(d) + 1) % 64
    h = (d + " " * pad + "\n").encode()
    return b"\x93NUMPY" + bytes([version, 0]) + struct.pack("<H", len(h)) + h


def _zip(path: Path, members: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        for k, v in members.items():
            zf.writestr(k if k.endswith(".npy") else k + ".npy", v)
    return path


def _special(root: Path, kind: str, suffix: str) -> Path:
    """A folder, a FIFO or a symlink to a device, named like a file."""
    p = root / f"special_{kind}{suffix}"
    if kind == "dir":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "devzero":
        p.symlink_to("/dev/zero")
    elif kind == "devnull":
        p.symlink_to("/dev/null")
    elif kind == "missing":
        pass
    return p


SPECIALS = ("dir", "fifo", "devzero", "devnull", "missing")


class Corpus:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.cases: list[Case] = []
        self.n = 0

    def path(self, suffix: str) -> Path:
        self.n += 1
        d = self.root / f"c{self.n:04d}"
        d.mkdir()
        return d / f"f{suffix}"

    def add(self, cls: str, name: str, args: list[str], **kw) -> None:
        self.cases.append(Case(cls, name, args, **kw))


# ----------------------------------------------------------------------------- scenario YAML

GOOD_SCENARIO = {
    "name": "hostile",
    "start": {"x_m": 0.0, "y_m": 0.0, "theta_deg": 0},
    "goal": {"x_m": 2.0, "y_m": 0.0},
    "world": {"bounds": [-1, 3, -1.5, 1.5], "walls_around": True,
              "obstacles": [{"type": "circle", "center": [1.0, 0.8], "radius": 0.2}]},
    "time_limit_s": 3.0,
    "navigator": {"name": "goto"},
}


def _set(d: dict, path: tuple, value) -> dict:
    d = json.loads(json.dumps(d))
    node = d
    for k in path[:-1]:
        node = node.setdefault(k, {}) if isinstance(k, str) else node[k]
    node[path[-1]] = value
    return d


def scenario_cases(c: Corpus) -> None:
    run = ["run", "--no-progress"]

    def add_text(name: str, text: str | bytes, secret: bool = False) -> None:
        p = c.path(".yaml")
        p.write_bytes(text.encode() if isinstance(text, str) else text)
        c.add("scenario", name, [*run, str(p)], secret=secret)

    good = yaml.safe_dump(GOOD_SCENARIO)
    for frac in (0.1, 0.3, 0.5, 0.7, 0.9):
        add_text(f"truncated at {frac:.0%}", good[: int(len(good) * frac)])
    bad_values = {
        ("time_limit_s",): ["nan", "inf", -1, 0, 1e308, "ten", [1], {"a": 1}, True],
        ("start", "x_m"): [float("nan"), float("inf"), 1e20, 1e308, "0", None],
        ("goal",): [[1, 2], "here", None, {"x_m": 1e308, "y_m": 0}],
        ("world", "obstacles", 0, "radius"): [-0.2, 0, 1e308, float("nan"), "big"],
        ("world", "obstacles", 0, "center"): [[1], [1, 2, 3], ["a", "b"], [float("inf"), 0]],
        ("world", "bounds"): [[3, -1, -1.5, 1.5], [0, 0, 0, 0], [-1e308, 1e308, -1, 1], "all"],
        ("physics_dt_s",): [0, -0.01, 1e-300, 0.03],
        ("control_dt_s",): [0, 1e308, 0.015],
        ("seed",): [-1, 10**5000 if False else int("9" * 400), "x", 2**64],
        ("sensors",): [{"laser": {"n_beams": -5}}, {"laser": {"n_beams": 10**9}},
                       {"laser": {"range_max_m": 1e308}}, {"laser": {"fov_deg": 0}},
                       {"depth": {"n_cols": 0}}, {"laser": {"noise_std_m": -1}}],
        ("robot",): [{"preset": "tank"}, {"preset": "paper", "radius_m": -1}],
        ("faults",): [[{"onset_s": 1, "bias_left_mps": 1e308}], [{"onset_s": -1}],
                      [{"onset_s": 2, "end_s": 1}], [{"kind": "frozen_laser", "onset_s": 1, "gain_left": 0.5}],
                      [{"kind": "stuck_encoder", "onset_s": 1, "wheel": "middle"}],
                      [{"kind": "invalid_depth_row", "onset_s": 1}], [{"kind": "lava", "onset_s": 1}],
                      [{"onset_s": 1}] * 2000],
        ("dynamic_obstacles",): [[{"radius": 0.1, "waypoints": [[0, 1], [1, 1]], "speed_mps": 1e308}],
                                 [{"radius": -1, "waypoints": [[0, 1]], "speed_mps": 0.1}], "many"],
        ("navigator",): [{"name": "teleport"}, {"name": "gap", "params": {"no_such_param": 1}},
                         {"name": "neural", "params": {"weights_path": "/dev/zero"}},
                         {"name": "neural", "params": {"weights_path": "/etc"}}],
        ("bogus_key",): [1],
    }
    for path, vals in bad_values.items():
        for v in vals:
            add_text(f"{'.'.join(map(str, path))} = {str(v)[:30]}", yaml.safe_dump(_set(GOOD_SCENARIO, path, v)))
    # geometry accepted silently before
    add_text("self-intersecting polygon", yaml.safe_dump(_set(GOOD_SCENARIO, ("world", "obstacles"), [
        {"type": "polygon", "points": [[0.5, 0.5], [1.5, 1.0], [1.5, 0.5], [0.5, 1.0]]}])))
    add_text("zero-area polygon", yaml.safe_dump(_set(GOOD_SCENARIO, ("world", "obstacles"), [
        {"type": "polygon", "points": [[0.5, 0.5], [1.0, 0.5], [1.5, 0.5]]}])))
    add_text("start outside the walls", yaml.safe_dump(_set(GOOD_SCENARIO, ("start", "x_m"), 50.0)))
    add_text("goal outside the walls", yaml.safe_dump(_set(GOOD_SCENARIO, ("goal", "y_m"), -40.0)))
    add_text("goal inside an obstacle", yaml.safe_dump(_set(GOOD_SCENARIO, ("goal",), {"x_m": 1.0, "y_m": 0.8})))
    add_text("duplicate goal key", good + "goal: {x_m: 1.0, y_m: 0.5}\n")
    add_text("duplicate nested key", good.replace("time_limit_s: 3.0", "time_limit_s: 3.0\ntime_limit_s: 4.0"))
    # syntax and structure
    add_text("deep list nesting 20k", "a: " + "[" * 20000 + "]" * 20000)
    add_text("deep map nesting 5k", "".join(f"{' ' * i}k{i}:\n" for i in range(5000)))
    add_text("deep flow map nesting", "a: " + "{b: " * 3000 + "1" + "}" * 3000)
    laughs = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8))
    add_text("billion laughs", laughs)
    add_text("one alias", good + "extra: &x 1\nother: *x\n")
    add_text("python object tag", good + "evil: !!python/object/apply:os.system ['true']\n")
    add_text("binary tag", good + "blob: !!binary aGVsbG8=\n")
    add_text("huge key count", "\n".join(f"k{i}: {i}" for i in range(200_000)))
    add_text("huge single line", "name: " + "x" * (20 * 2**20))
    add_text("a list, not a mapping", "- 1\n- 2\n")
    add_text("a scalar", "42\n")
    add_text("empty file", "")
    add_text("only a comment", "# nothing\n")
    add_text("two documents", good + "---\n" + good)
    add_text("tabs for indent", "start:\n\tx_m: 0\n")
    add_text("not UTF-8", b"name: \xff\xfe\xfa\n" + good.encode())
    add_text("UTF-16 BOM", "\ufeff".encode("utf-16") + good.encode("utf-16"))
    add_text("NUL bytes", good.replace("goal", "go\x00al"))
    add_text("5000-digit seed", good + "seed: " + "7" * 5000 + "\n")
    add_text("5000-digit float", good.replace("time_limit_s: 3.0", "time_limit_s: " + "9" * 5000 + ".0"))
    for i, blob in enumerate((os.urandom(64), os.urandom(4096), bytes(range(256)) * 40)):
        add_text(f"binary garbage {i}", blob)
    # map files the scenario points at
    secret = c.path(".txt")
    secret.write_text(f"root:x:0:0:{SECRET}:/root:/bin/bash\n")
    for target, what in ((str(secret), "a text file with a secret"), ("/dev/zero", "/dev/zero"),
                         ("/dev/urandom", "/dev/urandom"), ("/etc", "a folder"),
                         ("../../../../../../etc/passwd", "a path outside the folder"),
                         ("does_not_exist.yaml", "a missing file")):
        add_text(f"world.map.file = {what}", yaml.safe_dump(_set(GOOD_SCENARIO, ("world", "map"), {"file": target})),
                 secret=target == str(secret))
    fifo = c.path(".map")
    os.mkfifo(fifo)
    add_text("world.map.file = a FIFO", yaml.safe_dump(_set(GOOD_SCENARIO, ("world", "map"), {"file": str(fifo)})))
    for kind in SPECIALS:
        p = _special(c.path("").parent, kind, ".yaml")
        c.add("scenario", f"scenario path is {kind}", [*run, str(p)])


# ----------------------------------------------------------------------------- ROS map


GOOD_ROS = {"image": "m.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196}


def ros_cases(c: Corpus) -> None:
    good_pgm = b"P5\n20 10\n255\n" + bytes([254] * 200)

    def add(name: str, doc: dict | str | bytes, pgm: bytes | None = good_pgm, secret: bool = False) -> None:
        y = c.path(".yaml")
        if pgm is not None:
            (y.parent / "m.pgm").write_bytes(pgm)
        y.write_bytes(yaml.safe_dump(doc).encode() if isinstance(doc, dict) else
                      (doc.encode() if isinstance(doc, str) else doc))
        c.add("ros_map", name, ["plan", str(y), "--start", "0.1,0.1", "--goal", "0.8,0.3"], secret=secret)

    for fld, vals in {"resolution": [0, -0.05, float("nan"), float("inf"), 1e308, 1e-300, "fine"],
                      "origin": [[0, 0], [float("nan"), 0, 0], [1e308, 0, 0], "here", [0, 0, "a"]],
                      "negate": [2, -1, "yes", 0.5], "occupied_thresh": [1.5, -0.1, float("nan")],
                      "free_thresh": [0.9, -1, "low"], "mode": ["rainbow", 3],
                      "image": [None, 5, "", "../../../../etc/passwd", "/dev/zero", "/etc", "nope.pgm"]}.items():
        for v in vals:
            add(f"{fld} = {str(v)[:30]}", dict(GOOD_ROS, **{fld: v}))
    add("missing image key", {k: v for k, v in GOOD_ROS.items() if k != "image"})
    # (an unknown key is not a corpus case: map_server ignores extra keys and so does the reader, which
    # lists them in RosMap.extra_keys)
    add("duplicate key", yaml.safe_dump(GOOD_ROS) + "resolution: 0.1\n")
    add("deep nesting", "image: " + "[" * 20000 + "]" * 20000)
    add("yaml is binary", os.urandom(512))
    for name, pgm in {
        "pgm truncated data": b"P5\n20 10\n255\n" + bytes(50),
        "pgm header only": b"P5\n20 10\n255\n",
        "pgm huge dims": b"P5\n100000 100000\n255\n" + bytes(100),
        "pgm 10^9 x 10^9": b"P5\n1000000000 1000000000\n255\n",
        "pgm negative dims": b"P5\n-20 10\n255\n" + bytes(200),
        "pgm zero dims": b"P5\n0 0\n255\n",
        "pgm maxval 0": b"P5\n20 10\n0\n" + bytes(200),
        "pgm maxval 70000": b"P5\n20 10\n70000\n" + bytes(400),
        "pgm bad magic": b"P9\n20 10\n255\n" + bytes(200),
        "pgm garbage": os.urandom(300),
        "pgm empty": b"",
        "pgm comment bomb": b"P5\n" + b"#" + b"x" * (4 * 2**20) + b"\n20 10\n255\n" + bytes(200),
        "pgm ascii P2 bad tokens": b"P2\n3 2\n255\n1 2 x 4 5 6\n",
        "png truncated": b"\x89PNG\r\n\x1a\n" + os.urandom(40),
    }.items():
        add(name, GOOD_ROS, pgm)
    for kind in SPECIALS:
        p = _special(c.path("").parent, kind, ".yaml")
        c.add("ros_map", f"map yaml is {kind}", ["plan", str(p), "--start", "0,0", "--goal", "1,1"])
    # the image is a special file
    for kind in ("dir", "fifo", "devzero"):
        y = c.path(".yaml")
        _special(y.parent, kind, ".pgm")
        y.write_text(yaml.safe_dump(dict(GOOD_ROS, image=f"special_{kind}.pgm")))
        c.add("ros_map", f"image is {kind}", ["plan", str(y), "--start", "0.1,0.1", "--goal", "0.8,0.3"])


# ----------------------------------------------------------------------------- MovingAI


def movingai_cases(c: Corpus) -> None:
    good_map = "type octile\nheight 4\nwidth 5\nmap\n.....\n.@@..\n.....\n.....\n"

    def add(name: str, text: str | bytes, scen: str | bytes | None = None) -> None:
        m = c.path(".map")
        m.write_bytes(text.encode() if isinstance(text, str) else text)
        if scen is None:
            c.add("movingai", name, ["plan", str(m), "--start", "0,0", "--goal", "4,3"])
        else:
            s = m.parent / "f.map.scen"
            s.write_bytes(scen.encode() if isinstance(scen, str) else scen)
            c.add("movingai", name, ["plan", str(m), "--scen", str(s)])

    for frac in (0.2, 0.5, 0.8, 0.95):
        add(f"map truncated {frac:.0%}", good_map[: int(len(good_map) * frac)])
    for name, text in {
        "height 10^9": "type octile\nheight 1000000000\nwidth 1000000000\nmap\n.\n",
        "height negative": "type octile\nheight -4\nwidth 5\nmap\n.....\n",
        "height zero": "type octile\nheight 0\nwidth 0\nmap\n",
        "height not a number": "type octile\nheight four\nwidth 5\nmap\n",
        "height 5000 digits": "type octile\nheight " + "9" * 5000 + "\nwidth 5\nmap\n",
        "width mismatch": "type octile\nheight 4\nwidth 7\nmap\n.....\n.....\n.....\n.....\n",
        "extra rows": good_map + ".....\n.....\n",
        "bad cell chars": good_map.replace(".@@..", ".#%$."),
        "no map line": "type octile\nheight 4\nwidth 5\n.....\n",
        "unknown type": good_map.replace("octile", "hexagonal"),
        "binary garbage": os.urandom(2000),
        "empty": "",
        "NUL bytes": good_map.replace(".@@..", ".\x00\x00.."),
        "huge line": "type octile\nheight 1\nwidth 5\nmap\n" + "." * (30 * 2**20),
    }.items():
        add(name, text)
    scen_head = "version 1\n"
    row = "0\tf.map\t5\t4\t0\t0\t4\t3\t7.0\n"
    for name, scen in {
        "scen NaN distance": scen_head + row.replace("7.0", "nan"),
        "scen inf distance": scen_head + row.replace("7.0", "inf"),
        "scen negative cell": scen_head + row.replace("\t0\t0\t", "\t-1\t0\t"),
        "scen cell outside map": scen_head + row.replace("\t4\t3\t7.0", "\t400\t3\t7.0"),
        "scen huge ints": scen_head + row.replace("\t4\t3\t", "\t" + "9" * 400 + "\t3\t"),
        "scen too few columns": scen_head + "0\tf.map\t5\t4\n",
        "scen wrong map size": scen_head + row.replace("\t5\t4\t", "\t50\t40\t"),
        "scen bad version": "version 99\n" + row,
        "scen text in numbers": scen_head + row.replace("\t0\t0\t", "\tx\ty\t"),
        "scen binary": os.urandom(800),
        "scen empty": "",
    }.items():
        add(name, good_map, scen)
    for kind in SPECIALS:
        p = _special(c.path("").parent, kind, ".map")
        c.add("movingai", f"map is {kind}", ["plan", str(p), "--start", "0,0", "--goal", "1,1"])
    for kind in ("dir", "fifo", "devzero"):
        m = c.path(".map")
        m.write_text(good_map)
        s = _special(m.parent, kind, ".scen")
        c.add("movingai", f"scen is {kind}", ["plan", str(m), "--scen", str(s)])
    for bad in ("1e308,0", "nan,0", "-1,-1", "0", "a,b", "9" * 400 + ",0"):
        m = c.path(".map")
        m.write_text(good_map)
        c.add("movingai", f"--start {bad[:20]}", ["plan", str(m), "--start", bad, "--goal", "4,3"])


# ----------------------------------------------------------------------------- DRNN weights / data


def _good_weights() -> dict[str, bytes]:
    src = Path(__file__).resolve().parents[1] / "src" / "ftnav" / "data" / "drnn_default.npz"
    with zipfile.ZipFile(src) as zf:
        return {n[:-4]: zf.read(n) for n in zf.namelist()}


def weights_cases(c: Corpus) -> None:
    good = _good_weights()
    meta = json.loads(str(np.load(io.BytesIO(good["metadata"]), allow_pickle=False)))
    wi = np.load(io.BytesIO(good["WI"]), allow_pickle=False)

    def scen_for(weights: Path) -> Path:
        p = weights.parent / "s.yaml"
        p.write_text(yaml.safe_dump(_set(GOOD_SCENARIO, ("navigator",),
                                         {"name": "neural", "params": {"weights_path": str(weights)}})))
        return p

    def add(name: str, members: dict[str, bytes] | bytes) -> None:
        w = c.path(".npz")
        if isinstance(members, bytes):
            w.write_bytes(members)
        else:
            _zip(w, members)
        c.add("drnn_weights", name, ["run", "--no-progress", str(scen_for(w))])

    def with_(k: str, v: bytes) -> dict[str, bytes]:
        return dict(good, **{k: v})

    add("random bytes", os.urandom(3000))
    add("empty file", b"")
    raw = (Path(__file__).resolve().parents[1] / "src" / "ftnav" / "data" / "drnn_default.npz").read_bytes()
    for frac in (0.1, 0.5, 0.9, 0.99):
        add(f"truncated zip {frac:.0%}", raw[: int(len(raw) * frac)])
    add("a .npy, not an archive", _npy(np.zeros(3)))
    add("WI header claims 10^12", with_("WI", _npy_header((10**6, 10**6))))
    add("WI header claims 10^18 bytes", with_("WI", _npy_header((10**9, 10**9))))
    add("WI negative shape", with_("WI", _npy_header((-3, 4))))
    add("WI truncated data", with_("WI", _npy(wi)[:-40]))
    add("WI object array", with_("WI", _npy(np.array([{"a": 1}, None], dtype=object))))
    add("WI record array", with_("WI", _npy(np.zeros(3, dtype=[("a", "<f8")]))))
    add("WI bytes array", with_("WI", _npy(np.array([b"abc"]))))
    add("WI complex", with_("WI", _npy(wi.astype(complex))))
    add("WI NaN", with_("WI", _npy(np.full_like(wi, np.nan))))
    add("WI inf", with_("WI", _npy(np.full_like(wi, np.inf))))
    add("WI 1e308", with_("WI", _npy(np.full_like(wi, 1e308))))
    add("WI wrong shape", with_("WI", _npy(wi.T.copy())))
    add("WI int dtype", with_("WI", _npy(wi.astype(np.int64))))
    add("WI header garbage", with_("WI", b"\x93NUMPY\x01\x00\x20\x00{'descr': lambda: 1, 'x'}" + b" " * 8))
    add("WI header 60 kB", with_("WI", b"\x93NUMPY\x02\x00" + struct.pack("<I", 60000) + b"{" + b" " * 59999))
    add("WI bad magic", with_("WI", b"NOTNUMPY" + good["WI"][8:]))
    add("npy version 9", with_("WI", b"\x93NUMPY\x09\x00" + good["WI"][8:]))
    add("missing WO", {k: v for k, v in good.items() if k != "WO"})
    add("missing metadata", {k: v for k, v in good.items() if k != "metadata"})
    add("metadata not JSON", with_("metadata", _npy(np.array("{not json"))))
    add("metadata a list", with_("metadata", _npy(np.array("[1, 2]"))))
    add("metadata deep JSON", with_("metadata", _npy(np.array("[" * 100000 + "]" * 100000))))
    add("metadata 2-d", with_("metadata", _npy(np.array([["{}"]]))))
    add("metadata wrong format", with_("metadata", _npy(np.array(json.dumps(dict(meta, format="pickle"))))))
    add("metadata n_hidden -1", with_("metadata", _npy(np.array(json.dumps(
        _set(meta, ("architecture", "n_hidden"), -1))))))
    add("metadata n_hidden 10^9", with_("metadata", _npy(np.array(json.dumps(
        _set(meta, ("architecture", "n_hidden"), 10**9))))))
    add("metadata NaN normaliser", with_("metadata", _npy(np.array(json.dumps(meta).replace(
        '"std": [', '"std": [NaN, ')))))
    add("metadata zero std", with_("metadata", _npy(np.array(json.dumps(_set(
        meta, ("normalisation", "output", "std"), [0.0]))))))
    bomb = io.BytesIO()
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as zf:
        for k, v in good.items():
            zf.writestr(k + ".npy", v)
        with zf.open("extra.npy", "w", force_zip64=True) as f:
            f.write(_npy_header((2**30,), "|u1"))
            chunk = bytes(2**20)
            for _ in range(1024):
                f.write(chunk)
    add("zip bomb extra member (1 GiB of zeros)", bomb.getvalue())
    c.cases[-1].valid = True  # the weights are fine; the extra member must simply never be read
    bomb2 = io.BytesIO()
    with zipfile.ZipFile(bomb2, "w", zipfile.ZIP_DEFLATED) as zf:
        for k, v in good.items():
            if k == "WI":
                with zf.open("WI.npy", "w", force_zip64=True) as f:
                    f.write(_npy_header((2**26, 2), "<f8"))
                    for _ in range(1024):
                        f.write(bytes(2**20))
            else:
                zf.writestr(k + ".npy", v)
    add("zip bomb in WI (1 GiB of zeros)", bomb2.getvalue())
    many = dict(good)
    for i in range(5000):
        many[f"x{i}"] = b""
    add("5000 members", many)
    for kind in SPECIALS:
        p = _special(c.path("").parent, kind, ".npz")
        c.add("drnn_weights", f"weights path is {kind}", ["run", "--no-progress", str(scen_for(p))])
    # the DRNN data set (ftnav train drnn --dataset FILE reads it when it exists)
    train = ["train", "drnn", "--episodes", "1", "--epochs", "1", "--online-worlds", "0"]
    for name, members in {
        "dataset random bytes": os.urandom(2000),
        "dataset header claims 10^12": {"inputs": _npy_header((10**6, 10**6)), "targets": _npy(np.zeros(3)),
                                        "episode": _npy(np.zeros(3, np.int64)),
                                        "world_seeds": _npy(np.zeros(1, np.int64)),
                                        "metadata": _npy(np.array("{}"))},
        "dataset object array": {"inputs": _npy(np.array([None], dtype=object)), "targets": _npy(np.zeros(3)),
                                 "episode": _npy(np.zeros(3, np.int64)), "world_seeds": _npy(np.zeros(1, np.int64)),
                                 "metadata": _npy(np.array("{}"))},
        "dataset NaN inputs": {"inputs": _npy(np.full((3, 24), np.nan)), "targets": _npy(np.zeros(3)),
                               "episode": _npy(np.zeros(3, np.int64)), "world_seeds": _npy(np.zeros(1, np.int64)),
                               "metadata": _npy(np.array(json.dumps({"format": "ftnav-drnn-dataset"})))},
        "dataset missing targets": {"inputs": _npy(np.zeros((3, 24))), "metadata": _npy(np.array("{}"))},
    }.items():
        d = c.path(".npz")
        if isinstance(members, bytes):
            d.write_bytes(members)
        else:
            _zip(d, members)
        c.add("drnn_dataset", name, [*train, "--dataset", str(d), "--out", str(d.parent / "w.npz")])
    for kind in ("dir", "fifo", "devzero"):
        p = _special(c.path("").parent, kind, ".npz")
        c.add("drnn_dataset", f"dataset is {kind}", [*train, "--dataset", str(p), "--out", str(p.parent / "w.npz")])


# ----------------------------------------------------------------------------- BARN


def barn_cases(c: Corpus) -> None:
    src = SHARED / "barn"
    if not src.exists():
        print(f"bench_robustness: no BARN data at {src}; BARN cases skipped", file=sys.stderr)
        return

    def world_dir() -> Path:
        d = c.path("").parent / "barn"
        for sub in ("cylinders", "grids", "path_files"):
            (d / sub).mkdir(parents=True)
        shutil.copy(src / "cylinders" / "world_0.csv", d / "cylinders" / "world_0.csv")
        shutil.copy(src / "grids" / "grid_0.txt", d / "grids" / "grid_0.txt")
        shutil.copy(src / "path_files" / "path_0.npy", d / "path_files" / "path_0.npy")
        for f in src.iterdir():
            if f.is_file() and f.suffix == ".csv":
                shutil.copy(f, d / f.name)
        return d

    def add(name: str, rel: str, data: bytes | str | None = None, special: str | None = None) -> None:
        d = world_dir()
        target = d / rel
        if special is not None:
            target.unlink()
            _special(target.parent, special, "")
            (target.parent / f"special_{special}").rename(target) if special != "missing" else None
        elif data is not None:
            target.write_bytes(data.encode() if isinstance(data, str) else data)
        c.add("barn", name, ["run", "--no-progress", "--navigator", "goto", "barn:0"], env={"FTNAV_BARN_DIR": str(d)})

    cyl = (src / "cylinders" / "world_0.csv").read_text()
    lines = cyl.splitlines()
    for name, text in {
        "csv truncated": cyl[: len(cyl) // 2].rsplit("\n", 1)[0] + "\n-0.3",
        "csv NaN radius": cyl.replace(lines[1], lines[1].replace("0.075000,wall", "nan,wall"), 1),
        "csv negative radius": cyl.replace(lines[1], lines[1].replace("0.075000,wall", "-0.075,wall"), 1),
        "csv 1e308 x": cyl.replace(lines[2], "1e308" + lines[2][lines[2].index(","):], 1),
        "csv inf y": cyl.replace(lines[3], lines[3].split(",")[0] + ",inf," + ",".join(lines[3].split(",")[2:]), 1),
        "csv text values": cyl.replace(lines[1], "a,b,c,wall", 1),
        "csv wrong header": cyl.replace("x,y,radius,kind", "u,v,w"),
        "csv 3 columns": "\n".join(ln.rsplit(",", 1)[0] for ln in lines) + "\n",
        "csv unknown kind": cyl.replace("wall", "lava", 1),
        "csv empty": "",
        "csv header only": lines[0] + "\n",
        "csv 10^6 rows": lines[0] + "\n" + (lines[1] + "\n") * 1_000_000,
        "csv binary": os.urandom(3000),
        "csv long line": lines[0] + "\n" + "1" * (20 * 2**20) + ",0,0.075,wall\n",
    }.items():
        add(name, "cylinders/world_0.csv", text)
    grid = (src / "grids" / "grid_0.txt").read_text()
    for name, text in {
        "grid truncated": grid[: len(grid) // 2],
        "grid bad chars": grid.replace("0", "x", 3),
        "grid extra line": grid + "0" * 30 + "\n",
        "grid long line": grid.replace("\n", "0" * 50 + "\n", 1),
        "grid binary": os.urandom(930),
        "grid empty": "",
    }.items():
        add(name, "grids/grid_0.txt", text)
    path = np.load(src / "path_files" / "path_0.npy", allow_pickle=False)
    for name, data in {
        "path random bytes": os.urandom(200),
        "path header claims 10^12": _npy_header((10**12, 2), "<i8"),
        "path negative shape": _npy_header((-4, 2), "<i8"),
        "path truncated": _npy(path)[:-8],
        "path object array": _npy(np.array([None, 1], dtype=object)),
        "path floats": _npy(path.astype(float) + 0.5),
        "path out of grid": _npy(path * 100),
        "path negative cells": _npy(-path),
        "path wrong shape": _npy(path.ravel()),
        "path one point": _npy(path[:1]),
        "path an npz": _zip(c.path(".npz"), {"a": _npy(path)}).read_bytes(),
        "path empty": b"",
    }.items():
        add(name, "path_files/path_0.npy", data)
    for kind in ("dir", "fifo", "devzero", "missing"):
        add(f"cylinders csv is {kind}", "cylinders/world_0.csv", special=kind)
        add(f"path npy is {kind}", "path_files/path_0.npy", special=kind)
    add("grid txt is a FIFO", "grids/grid_0.txt", special="fifo")
    c.add("barn", "data folder missing", ["run", "--no-progress", "barn:0"], env={"FTNAV_BARN_DIR": "/nonexistent"})
    c.add("barn", "world index 300", ["run", "--no-progress", "barn:300"], env={"FTNAV_BARN_DIR": str(src)})
    c.add("barn", "world index -1", ["run", "--no-progress", "barn:-1"], env={"FTNAV_BARN_DIR": str(src)})
    c.add("barn", "world index text", ["run", "--no-progress", "barn:abc"], env={"FTNAV_BARN_DIR": str(src)})


# ----------------------------------------------------------------------------- robot logs


def robotlog_cases(c: Corpus) -> None:
    carmen = ("FLASER 180 " + " ".join(["1.5"] * 180) + " 0.0 0.0 0.0 0.0 0.0 0.0 1.0 host 1.0\n"
              "ODOM 0.0 0.0 0.0 0.0 0.0 0.0 1.1 host 1.1\n") * 20
    breezy = ("1000 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 " + " ".join(["1500"] * 682) + "\n") * 20

    def add(name: str, text: str | bytes, suffix: str, **kw) -> None:
        p = c.path(suffix)
        p.write_bytes(text.encode() if isinstance(text, str) else text)
        c.add("robot_log", name, ["logs", "info", "--no-progress", str(p)], **kw)

    def backwards(good: str, step_s: float) -> str:  # each scan's time stamp step_s before the last
        out, k = [], 0
        for ln in good.splitlines(keepends=True):
            if ln.startswith("FLASER"):
                ln = ln.replace("1.0 host 1.0", f"{1000.0 - step_s * k} host 1.0")
                k += 1
            elif not ln.startswith("ODOM"):  # BreezySLAM: time stamp in us
                ln = f"{int(round((1000.0 - step_s * k) * 1e6))}" + ln[len("1000"):]
                k += 1
            out.append(ln)
        return "".join(out)

    for suffix, good, tag in ((".log", carmen, "carmen"), (".dat", breezy, "breezyslam")):
        for frac in (0.1, 0.5, 0.93):  # cut mid-line: the last line is dropped with a warning
            cut = int(len(good) * frac)
            cut += 7 if good[cut - 1] == "\n" else 0
            add(f"{tag} truncated {frac:.0%}", good[:cut], suffix, warn=True)
        add(f"{tag} truncated at a line boundary (a shorter log)", good[: len(good) // 2], suffix, valid=True)
        # small steps back (Intel has four of up to 0.86 s): kept, with a warning naming the line
        add(f"{tag} time stamps step back 0.25 s", backwards(good, 0.25), suffix, warn=True)
        for name, text in {
            "NaN ranges": good.replace("1.5 ", "nan ", 5).replace("1500 ", "nan ", 5),
            "inf ranges": good.replace("1.5 ", "inf ", 5).replace("1500 ", "inf ", 5),
            "1e308 values": good.replace("0.0 0.0", "1e308 1e308", 3).replace(" 0 0 ", " 1e308 1e308 ", 3),
            "negative count": good.replace("FLASER 180", "FLASER -180").replace("1000 0", "-1000 0"),
            "huge count": good.replace("FLASER 180", "FLASER 1000000000").replace(
                " 1500\n", " 1500" + " 1500" * 10**5 + "\n", 1),
            "5000-digit number": good.replace("1.5 ", "9" * 5000 + " ", 1).replace("1500 ", "9" * 5000 + " ", 1),
            "text tokens": good.replace("1.5 ", "abc ", 3).replace("1500 ", "abc ", 3),
            "binary garbage": os.urandom(5000),
            "empty": "",
            "one huge line": "FLASER " + "1.0 " * (5 * 2**20),
            "NUL bytes": good.replace("1.5", "\x00\x00\x00", 4).replace("1500", "\x00\x00\x00", 4),
            "no scans": "# comment only\n",
            "negative time": good.replace("1.0 host 1.0", "-5.0 host -5.0").replace("1000 0", "-1 0"),
            "time going backwards": backwards(good, 10.0),
            "time 1e300": good.replace("1.0 host 1.0", "1e300 host 1.0").replace("1000 0", "9" * 19 + " 0"),
            "huge range or encoder ticks": good.replace("FLASER 180 1.5", "FLASER 180 1e20").replace(
                "1000 0 0 0 ", "1000 0 1000000000000000000 0 "),
        }.items():
            add(f"{tag} {name}", text, suffix)
    add("gzip truncated", gzip.compress(carmen.encode())[:100], ".log.gz")
    add("gzip garbage", b"\x1f\x8b" + os.urandom(500), ".log.gz")
    buf = io.BytesIO()
    with gzip.GzipFile(fileobj=buf, mode="wb", compresslevel=1) as gz:
        gz.write(b"FLASER ")
        for _ in range(1024):
            gz.write(b"1" * 2**20)  # one 1 GiB line
    add("gzip bomb (one 1 GiB line)", buf.getvalue(), ".log.gz")
    add("gzip of binary", gzip.compress(os.urandom(5000)), ".log.gz")
    for kind in SPECIALS:
        p = _special(c.path("").parent, kind, ".log")
        c.add("robot_log", f"log is {kind}", ["logs", "info", "--no-progress", str(p)])


# ----------------------------------------------------------------------------- run


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEM_BYTES, MEM_BYTES))


def run_case(case: Case) -> dict:
    env = dict(os.environ, **case.env)
    t0 = time.perf_counter()
    try:
        r = subprocess.run([sys.executable, "-m", "ftnav.cli", *case.args], capture_output=True, text=True,
                           timeout=TIMEOUT_S, preexec_fn=_limit, env=env, stdin=subprocess.DEVNULL, errors="replace")
    except subprocess.TimeoutExpired:
        return {"class": case.cls, "case": case.name, "verdict": "hang", "wall_s": TIMEOUT_S, "stderr": ""}
    wall = time.perf_counter() - t0
    err = r.stderr.strip()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    errors = [ln for ln in err.splitlines() if ln.startswith("ftnav: error:")]
    warnings = [ln for ln in lines if ln.startswith("ftnav: warning:") and ": line " in ln]
    if case.valid:
        verdict = "clean" if r.returncode == 0 and "Traceback" not in err else "traceback"
    elif case.warn and r.returncode == 0:
        verdict = "warned" if warnings and "Traceback" not in err else "accepted"
    elif r.returncode == 0:
        verdict = "accepted"
    elif "Traceback" in err or r.returncode != 2 or len(errors) != 1 or len(lines) != 1:
        verdict = "traceback"
    elif case.secret and SECRET in err:
        verdict = "echoed"
    else:
        verdict = "clean"
    return {"class": case.cls, "case": case.name, "verdict": verdict, "rc": r.returncode, "wall_s": round(wall, 2),
            "stderr": ((errors[0] if errors else "") if verdict == "clean" else
                       (warnings[0] if verdict == "warned" else err[-600:]))}


def build_corpus(root: Path) -> list[Case]:
    c = Corpus(root)
    for gen in (scenario_cases, ros_cases, movingai_cases, weights_cases, barn_cases, robotlog_cases):
        gen(c)
    return c.cases


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="every 25th case (about a minute)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", default=None, help="comma list of classes to run")
    ap.add_argument("--keep", action="store_true", help="keep the corpus folder")
    ap.add_argument("--case", action="append", default=[],
                    help="only the cases whose name contains this text (repeatable)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="ftnav-hostile-"))
    t0 = time.perf_counter()
    try:
        cases = build_corpus(root)
        n_all = len(cases)
        if args.only:
            cases = [k for k in cases if k.cls in args.only.split(",")]
        if args.case:
            cases = [k for k in cases if any(t in k.name for t in args.case)]
        if args.quick:
            cases = cases[::25]
        print(f"corpus: {n_all} files in {root}; running {len(cases)}", file=sys.stderr)
        results: list[dict] = []
        run_fn: Callable[[Case], dict] = run_case
        # a partial run (--only / --case) never overwrites the full run's files
        suffix = ("_rerun" if args.case else "") + ("_only_" + args.only.replace(",", "_") if args.only else "")
        jsonl = RESULTS / (("robustness_cases_quick" if args.quick else "robustness_cases") + suffix + ".jsonl")
        jsonl.unlink(missing_ok=True)
        with ThreadPoolExecutor(args.workers) as ex, open(jsonl, "a") as f:
            for rec in ex.map(run_fn, cases):
                results.append(rec)
                f.write(json.dumps(rec) + "\n")
                f.flush()
                if rec["verdict"] not in ("clean", "warned"):
                    print(f"  {rec['verdict'].upper():9s} [{rec['class']}] {rec['case']}: {rec['stderr'][-300:]}",
                          file=sys.stderr, flush=True)
    finally:
        if not args.keep:
            with contextlib.suppress(OSError):
                shutil.rmtree(root)
    counts = Counter(r["verdict"] for r in results)
    per_class = {cls: dict(Counter(r["verdict"] for r in results if r["class"] == cls))
                 for cls in sorted({r["class"] for r in results})}
    summary = {"corpus_files": n_all, "tried": len(results), "clean": counts["clean"],
               "traceback": counts["traceback"], "hang": counts["hang"], "accepted_nonsense": counts["accepted"],
               "echoed_content": counts["echoed"],
               "accepted_with_warning": counts["warned"], "max_wall_s": max((r["wall_s"] for r in results), default=0)}
    print(f"tried {summary['tried']} / clean error {summary['clean']} / traceback {summary['traceback']} / "
          f"hang {summary['hang']} / accepted-nonsense {summary['accepted_nonsense']} / "
          f"echoed content {summary['echoed_content']} (and {summary['accepted_with_warning']} "
          "accepted with a warning naming the line, as designed: a cut last line, small time steps back)")
    for cls, v in per_class.items():
        print(f"  {cls:14s} {v}")
    write_result(("robustness_quick" if args.quick else "robustness") + suffix,
                 {"benchmark": "hostile input corpus through the CLI (60 s timeout, 1 GB RLIMIT_AS)",
                  "command": "python benchmarks/bench_robustness.py " + " ".join(sys.argv[1:]),
                  "machine": machine_info(), "wall_s": time.perf_counter() - t0, "summary": summary,
                  "per_class": per_class, "failures": [r for r in results if r["verdict"] not in ("clean", "warned")],
                  "cases": [{k: r[k] for k in ("class", "case", "verdict")} for r in results]})
    bad = summary["traceback"] + summary["hang"] + summary["accepted_nonsense"] + summary["echoed_content"]
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
