"""The DRNN's offline data set and the ``.npz`` file helpers shared with the weight file.

A :class:`DrnnDataset` holds what the geometric navigator did over many seeded random worlds:
one row per control step, ``inputs`` ``(N, 23)`` built by :func:`ftnav.control.drnn.build_input`
and ``targets`` ``(N,)`` the geometric navigator's signed curvature (1/m). ``episode`` ``(N,)``
says which episode (world) each row belongs to; rows of one episode are contiguous and in time
order, so :meth:`DrnnDataset.sequences` gives the recurrent network its episode sequences.
``world_seeds`` ``(n_episodes,)`` are the seeds of the worlds, ``seed`` the generating seed and
``params`` (a JSON-serialisable dict) the generator's settings.

Files are compressed ``.npz`` written atomically (temporary file in the same directory, then
``os.replace``), read with ``allow_pickle=False``; metadata travels as one JSON string array.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.fileio import atomic_path, read_npz

__all__ = ["DrnnDataset", "save_npz_atomic", "load_npz_checked", "DATASET_FORMAT"]

DATASET_FORMAT = "ftnav.drnn_dataset"
_DATASET_FORMAT_VERSION = 1


def save_npz_atomic(
    path: str | os.PathLike[str],
    arrays: dict[str, NDArray[Any]],
    metadata: dict[str, Any],
    *,
    compressed: bool = True,
) -> Path:
    """Write ``arrays`` plus ``metadata`` (as JSON in array ``"metadata"``) to ``path`` atomically.

    The file is written to a temporary file in the same directory and moved into place with
    ``os.replace``, so a reader never sees a half-written file. Returns the path written.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> p = save_npz_atomic(d / "a.npz", {"x": np.arange(3.0)}, {"k": 1})
    >>> arrays, meta = load_npz_checked(p, ["x"])
    >>> arrays["x"].tolist(), meta
    ([0.0, 1.0, 2.0], {'k': 1})
    """
    path = Path(path)
    if "metadata" in arrays:
        raise ValueError("'metadata' is reserved for the JSON metadata string")
    for name, a in arrays.items():
        if np.asarray(a).dtype == object:
            raise ValueError(f"array {name!r} has dtype object; it cannot be stored without pickle")
    payload: dict[str, Any] = dict(arrays)
    payload["metadata"] = np.array(json.dumps(metadata, sort_keys=True, allow_nan=False))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        if compressed:
            np.savez_compressed(f, **payload)
        else:
            np.savez(f, **payload)
        f.flush()
        os.fsync(f.fileno())
    return path


def load_npz_checked(
    path: str | os.PathLike[str], required: list[str]
) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
    """Read an ``.npz`` written by :func:`save_npz_atomic`: ``(arrays, metadata)``.

    Raises :class:`ftnav.errors.InputError` naming the file and the field when the file is
    missing, not an ``.npz``, lacks a ``required`` array or the metadata, holds an object array
    (pickle is never allowed) or its metadata is not a JSON object.
    """
    fname = str(path)
    arrays = read_npz(path, [*required, "metadata"])
    raw = arrays.pop("metadata")
    if raw.ndim != 0 or raw.dtype.kind != "U":
        raise InputError(fname, "metadata", "must be a 0-d JSON string array")
    try:
        meta = json.loads(str(raw))
    except (json.JSONDecodeError, RecursionError) as exc:
        raise InputError(fname, "metadata", f"invalid JSON ({str(exc)[:80]})") from None
    if not isinstance(meta, dict):
        raise InputError(fname, "metadata", "must be a JSON object")
    return arrays, meta


@dataclass(frozen=True, slots=True)
class DrnnDataset:
    """Supervised data for the DRNN's phase-1 training (see module docstring).

    Attributes
    ----------
    inputs : (N, n_inputs) float64 array
        Raw (not normalised) network inputs, one row per control step.
    targets : (N,) float64 array
        Target signed curvature (1/m), positive turns left.
    episode : (N,) int64 array
        Episode index of each row in ``[0, n_episodes)``, non-decreasing.
    world_seeds : (n_episodes,) int64 array
        Seed of the random world of each episode.
    seed : int
        Seed that generated the whole data set.
    params : dict
        JSON-serialisable generator settings (world size, robot preset, ...).

    >>> ds = DrnnDataset(np.zeros((3, 2)), np.zeros(3), np.array([0, 0, 1]), np.array([7, 8]), 1)
    >>> [t.shape[0] for t, _ in ds.sequences()]
    [2, 1]
    """

    inputs: NDArray[np.float64]
    targets: NDArray[np.float64]
    episode: NDArray[np.int64]
    world_seeds: NDArray[np.int64]
    seed: int
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _validate_dataset(self.inputs, self.targets, self.episode, self.world_seeds, "<memory>")
        try:
            json.dumps(self.params, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise InputError("<memory>", "params", f"not JSON-serialisable ({exc})") from None

    @property
    def n_episodes(self) -> int:
        return int(self.world_seeds.shape[0])

    def sequences(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Per-episode ``(inputs (T, n_inputs), targets (T,))`` in episode order (empty skipped)."""
        bounds = np.searchsorted(self.episode, np.arange(self.n_episodes + 1))
        out = []
        for e in range(self.n_episodes):
            a, b = int(bounds[e]), int(bounds[e + 1])
            if b > a:
                out.append((self.inputs[a:b], self.targets[a:b]))
        return out

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the data set as a compressed ``.npz`` (atomically). Returns the path."""
        meta = {
            "format": DATASET_FORMAT,
            "format_version": _DATASET_FORMAT_VERSION,
            "seed": int(self.seed),
            "params": self.params,
            "n_rows": int(self.targets.shape[0]),
            "n_episodes": self.n_episodes,
        }
        arrays = {
            "inputs": self.inputs,
            "targets": self.targets,
            "episode": self.episode,
            "world_seeds": self.world_seeds,
        }
        return save_npz_atomic(path, arrays, meta, compressed=True)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> DrnnDataset:
        """Read and validate a data set file; raises ``InputError(file, field, reason)``."""
        fname = str(path)
        arrays, meta = load_npz_checked(path, ["inputs", "targets", "episode", "world_seeds"])
        if meta.get("format") != DATASET_FORMAT:
            raise InputError(fname, "metadata.format", f"expected {DATASET_FORMAT!r}")
        if meta.get("format_version") != _DATASET_FORMAT_VERSION:
            raise InputError(fname, "metadata.format_version",
                             f"unsupported {meta.get('format_version')!r}")
        seed = meta.get("seed")
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise InputError(fname, "metadata.seed", "missing or not an integer")
        params = meta.get("params", {})
        if not isinstance(params, dict):
            raise InputError(fname, "metadata.params", "must be a JSON object")
        inputs = _as_kind(arrays["inputs"], "f", np.float64, fname, "inputs")
        targets = _as_kind(arrays["targets"], "f", np.float64, fname, "targets")
        episode = _as_kind(arrays["episode"], "iu", np.int64, fname, "episode")
        world_seeds = _as_kind(arrays["world_seeds"], "iu", np.int64, fname, "world_seeds")
        _validate_dataset(inputs, targets, episode, world_seeds, fname)
        return cls(inputs, targets, episode, world_seeds, seed, params)


def _as_kind(a: NDArray[Any], kinds: str, dtype: type, fname: str, name: str) -> NDArray[Any]:
    if a.dtype.kind not in kinds:
        raise InputError(fname, name, f"dtype {a.dtype} not allowed (kinds {kinds!r})")
    return np.asarray(a, dtype=dtype)


def _validate_dataset(
    inputs: NDArray[Any],
    targets: NDArray[Any],
    episode: NDArray[Any],
    world_seeds: NDArray[Any],
    fname: str,
) -> None:
    if inputs.ndim != 2:
        raise InputError(fname, "inputs", f"must be 2-D (N, n_inputs), got shape {inputs.shape}")
    n = inputs.shape[0]
    if targets.shape != (n,):
        raise InputError(fname, "targets", f"shape {targets.shape}, expected ({n},)")
    if episode.shape != (n,):
        raise InputError(fname, "episode", f"shape {episode.shape}, expected ({n},)")
    if world_seeds.ndim != 1:
        raise InputError(fname, "world_seeds", f"must be 1-D, got shape {world_seeds.shape}")
    if not np.all(np.isfinite(inputs)):
        raise InputError(fname, "inputs", "contains NaN or inf")
    if not np.all(np.isfinite(targets)):
        raise InputError(fname, "targets", "contains NaN or inf")
    if n and (episode.min() < 0 or episode.max() >= world_seeds.shape[0]):
        raise InputError(fname, "episode", f"values must be in [0, {world_seeds.shape[0]})")
    if n > 1 and np.any(np.diff(episode) < 0):
        raise InputError(fname, "episode", "must be non-decreasing (episodes stored contiguously)")
