"""The DRNN weight files the neural navigator loads: the packaged default, the phase-1 file
beside it, :func:`load_network` (checked against the navigator's 23 inputs)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from ftnav.control.neural.network import DRNN, N_INPUTS
from ftnav.errors import InputError

__all__ = ["DEFAULT_WEIGHTS", "PHASE1_SUFFIX", "default_weights_path", "phase1_weights_path", "load_network"]

DEFAULT_WEIGHTS = "drnn_default.npz"
"""File name of the packaged default weights in ``ftnav/data``."""
PHASE1_SUFFIX = "_phase1"
"""``ftnav train drnn`` also writes the network before phase 2 as ``<stem>_phase1.npz``."""

def default_weights_path() -> Path:
    """Path of the packaged default weights (``ftnav/data/drnn_default.npz``).

    >>> default_weights_path().name
    'drnn_default.npz'
    """
    return Path(str(resources.files("ftnav") / "data" / DEFAULT_WEIGHTS))


def phase1_weights_path(weights_path: str | os.PathLike[str] | None = None) -> Path:
    """The phase-1 (offline only) weights written beside ``weights_path`` (default: the packaged
    weights), ``<stem>_phase1.npz``: the network before any online learning, from which the
    learning curves start (docs/neural_navigator.md).

    >>> phase1_weights_path().name
    'drnn_default_phase1.npz'
    """
    p = default_weights_path() if weights_path is None else Path(weights_path)
    return p.with_name(p.stem + PHASE1_SUFFIX + p.suffix)


def load_network(weights_path: str | os.PathLike[str] | None = None) -> DRNN:
    """Load a weight file, or the packaged default when ``weights_path`` is None.

    Raises :class:`ftnav.errors.InputError` when the file is missing or malformed, or when
    the network does not take the navigator's 23 inputs.

    >>> net = load_network()
    >>> net.config.n_inputs
    23
    """
    path = default_weights_path() if weights_path is None else Path(weights_path)
    if weights_path is None and not path.is_file():
        raise InputError(str(path), "", "packaged DRNN weights missing; make them with "
                         "`ftnav train drnn --seed 0 --out src/ftnav/data/drnn_default.npz`")
    net = DRNN.load(path)
    if net.config.n_inputs != N_INPUTS:
        raise InputError(str(path), "metadata.architecture.n_inputs",
                         f"the neural navigator needs {N_INPUTS} inputs, got {net.config.n_inputs}")
    return net
