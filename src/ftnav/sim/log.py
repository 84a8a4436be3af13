"""The run log: what happened at every control step, saved as ``.npz`` + JSON metadata.

Arrays (``K`` control steps): ``t_s (K,)``, ``pose_true (K, 3)``, ``pose_odom (K, 3)``,
``pose_est (K, 3)``, ``cmd_v_mps (K,)``, ``cmd_w_radps (K,)``, ``wheel_cmd_mps (K, 2)`` (the
navigator's nominal wheel commands), ``wheel_sent_mps (K, 2)`` (after the diagnoser),
``wheel_actual_mps (K, 2)`` (mean actual speed over the period), ``wheel_meas_mps (K, 2)``
(encoders), ``min_clearance_m (K,)`` (true footprint clearance over the period),
``laser_ranges_m (K, n_beams)``, ``depth_m (K, n_cols)`` and one array per telemetry key
``tel/<source>/<key>`` (``source`` = ``nav`` or ``diag``). Each step's pose and command are
recorded together: the pose is the one at the *start* of the period the command drove.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.fileio import atomic_write_bytes, read_npz

__all__ = ["RunLog"]


@dataclass
class RunLog:
    """Per-control-step record of a run. ``arrays`` maps names to arrays with ``K`` rows."""

    arrays: dict[str, NDArray[Any]] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> NDArray[Any]:
        return self.arrays[key]

    def __contains__(self, key: str) -> bool:
        return key in self.arrays

    @property
    def n_steps(self) -> int:
        return int(self.arrays["t_s"].shape[0]) if "t_s" in self.arrays else 0

    def telemetry(self, source: str, key: str) -> NDArray[Any] | None:
        return self.arrays.get(f"tel/{source}/{key}")

    def save(self, path: str | Path) -> None:
        """Write ``path`` (``.npz``, compressed) with the metadata as JSON inside, atomically."""
        import io

        buf = io.BytesIO()
        payload = {k: np.asarray(v) for k, v in self.arrays.items()}
        payload["__metadata__"] = np.array(json.dumps(self.metadata, default=_json_default))
        np.savez_compressed(buf, **payload)  # type: ignore[arg-type]
        atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | Path) -> RunLog:
        arrays = read_npz(path, ["t_s"], None)
        raw = arrays.pop("__metadata__", None)
        meta: dict[str, Any] = {}
        if raw is not None:
            if raw.ndim != 0 or raw.dtype.kind != "U":
                raise InputError(str(path), "__metadata__", "must be a 0-d JSON string array")
            try:
                loaded = json.loads(str(raw))
            except (json.JSONDecodeError, RecursionError):
                raise InputError(str(path), "__metadata__", "invalid JSON") from None
            if not isinstance(loaded, dict):
                raise InputError(str(path), "__metadata__", "must be a JSON object")
            meta = loaded
        if "t_s" not in arrays:
            raise InputError(str(path), "t_s", "missing")
        return cls(arrays, meta)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)
