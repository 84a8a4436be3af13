"""Reporting at the edge: text tables, JSON conversion and the output files of one run.

Everything that turns results into something a person reads or a file holds lives here, so the
CLI and the experiments share one table printer and one JSON conversion.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["format_value", "print_table", "to_jsonable", "write_run_outputs"]


def format_value(v: Any) -> str:
    """A table cell: ``yes``/``no`` for bools, ``-`` for NaN, 4 significant digits.

    >>> [format_value(v) for v in (True, float("nan"), 0.123456, 123456.7, "x")]
    ['yes', '-', '0.1235', '123457', 'x']
    """
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def print_table(
    rows: Sequence[dict[str, Any]],
    keys: Sequence[str],
    file: Any = None,
    fmt: Callable[[Any], str] = format_value,
    min_widths: Sequence[int] | None = None,
    first_column_left: bool = False,
) -> None:
    """A plain aligned text table of ``rows`` over ``keys``, each column at least
    ``min_widths[i]`` characters wide. The header is left-aligned and the cells right-aligned;
    with ``first_column_left`` the first column is left-aligned and the others right-aligned
    throughout.

    >>> print_table([{"a": 1.5, "b": "x"}], ["a", "b"])
    a    b
    1.5  x
    >>> print_table([{"name": "gap", "n": 2}], ["name", "n"], min_widths=[6, 3], first_column_left=True)
    name      n
    gap       2
    """
    file = file or sys.stdout
    cells = [list(keys)] + [[fmt(r.get(k, "")) for k in keys] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    if min_widths is not None:
        widths = [max(w, m) for w, m in zip(widths, min_widths, strict=True)]
    for j, c in enumerate(cells):
        right = [(i > 0) if first_column_left else (j > 0) for i in range(len(c))]
        print("  ".join(x.rjust(w) if r else x.ljust(w) for x, w, r in zip(c, widths, right, strict=True)),
              file=file)


def to_jsonable(v: Any) -> Any:
    """``v`` with numpy values as Python ones and non-finite floats as None (JSON has no NaN).

    >>> to_jsonable({"a": np.float64(1.5), "b": [float("inf")], "c": np.arange(2)})
    {'a': 1.5, 'b': [None], 'c': [0, 1]}
    """
    if isinstance(v, dict):
        return {k: to_jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [to_jsonable(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.ndarray):
        return to_jsonable(v.tolist())
    if hasattr(v, "item"):
        return to_jsonable(v.item())
    return v


def write_run_outputs(result: Any, out: Path, figures: bool = True) -> dict[str, Any]:
    """Write ``metrics.json``, ``log.npz`` and the figures of one run into ``out``; returns the
    metrics."""
    from ftnav.fileio import atomic_write_text
    from ftnav.metrics import compute_metrics

    metrics = compute_metrics(result)
    out.mkdir(parents=True, exist_ok=True)
    result.log.save(out / "log.npz")
    atomic_write_text(out / "metrics.json", json.dumps(to_jsonable(metrics), indent=2) + "\n")
    if figures:
        from ftnav.viz.trajectory import save_run_figures

        save_run_figures(result, out)
        if "maps" in result.log:  # a navigator with the MapHistory capability
            from ftnav.viz.planned import save_planned_figures

            save_planned_figures(result, out)  # the robot's map, the plans, true vs estimated path
    return metrics
