"""The readers the fuzz suite and the regression replay feed, by name; and the one rule they
share: a typed one-line error naming the file, or a valid result, never another exception.

Regression files live in ``tests/robustness/regressions/<reader>/``; a ROS map case is a folder
holding ``map.yaml`` (and the image it names). Exploring
(``FTNAV_HYPOTHESIS=explore``), a fuzz test that fails writes its input there
(:func:`keep_failing_input`); hypothesis replays the shrunk example last, so the file left is the
shrunk one. Commit it: ``test_regressions.py`` replays every file on every run.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ftnav.errors import FtnavError

REGRESSIONS = Path(__file__).resolve().parent / "regressions"


def _scenario(p: Path) -> Any:
    from ftnav.scenario import load_scenario

    return load_scenario(p)


def _movingai_map(p: Path) -> Any:
    from ftnav.world.movingai import load_map

    return load_map(p)


def _movingai_scen(p: Path) -> Any:
    from ftnav.world.movingai import load_scen

    return load_scen(p)


def _ros_map(p: Path) -> Any:
    from ftnav.world.rosmap import load_ros_map

    return load_ros_map(p / "map.yaml" if p.is_dir() else p)


def _drnn_weights(p: Path) -> Any:
    from ftnav.control.drnn import DRNN

    return DRNN.load(p)


def _npy(p: Path) -> Any:
    from ftnav.world.barn import _read_path

    return _read_path(p)


def _barn_cylinders(p: Path) -> Any:
    from ftnav.world.barn import _read_cylinders

    return _read_cylinders(p)


def _barn_grid(p: Path) -> Any:
    from ftnav.world.barn import _read_grid

    return _read_grid(p)


def _carmen(p: Path) -> Any:
    from ftnav.io.robotlog import read_carmen

    return read_carmen(p)


def _breezyslam(p: Path) -> Any:
    from ftnav.io.robotlog import read_breezyslam

    return read_breezyslam(p)


READERS: dict[str, Callable[[Path], Any]] = {
    "scenario": _scenario, "movingai_map": _movingai_map, "movingai_scen": _movingai_scen,
    "ros_map": _ros_map, "drnn_weights": _drnn_weights, "npy": _npy, "barn_cylinders": _barn_cylinders,
    "barn_grid": _barn_grid, "carmen": _carmen,
    "breezyslam": _breezyslam,
}


def check_reader(reader: str, path: Path) -> Any:
    """Run ``reader`` on ``path``: its result, or None after a clean typed error (one line that
    starts with a path inside the case). Anything else raises."""
    try:
        return READERS[reader](path)
    except FtnavError as e:
        msg = str(e)
        assert "\n" not in msg, msg
        root = str(path if path.is_dir() else path.parent)
        assert msg.startswith(root) or msg.startswith("/"), msg  # the case's file or the one it names
        return None


def keep_failing_input(reader: str, name: str, data: bytes) -> None:
    """Write ``data`` as regression ``regressions/<reader>/<name>`` while exploring."""
    if os.environ.get("FTNAV_HYPOTHESIS") != "explore":
        return
    d = REGRESSIONS / reader
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)
