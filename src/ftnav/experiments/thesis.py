"""The thesis' chapter 5 in the closed loop: six built-in scenarios, fault metrics, variants.

``ftnav reproduce thesis [--out DIR] [--quick]`` runs the six built-ins
``thesis_{static,dynamic}_{nofault,fault,accommodated}`` (planned navigator, QBot 2, target
(2.6, 0); bias 0.2 m/s on both wheels from 60 s) and prints, per scenario: goal reached,
collision, final distance to the target, detection delay after the fault onset, the time for
the estimate to settle within 5 % of the true bias, and the false alarms before the onset.
It then runs the bias variants (equal 0.2/0.2 against unequal 0/0.2 on the right wheel, without
accommodation, with the thesis' symmetric accommodation and with per-wheel accommodation) and
prints what each does. ``--out DIR`` writes ``DIR/table.json`` (one object per scenario:
the ``metrics.json`` keys plus ``scenario``, ``fault_onset_s``, ``detection_delay_s``,
``settle_time_s``, ``theta_final``, ``false_alarms``, null where not applicable),
``DIR/variants.json`` and the thesis' figures (``fig5_1.png`` ... ``fig5_14.png`` and
``bias_variants.png``).

``quick=True`` (for tests): the six scenarios and the variants are *shortened* in the same way
(fault at 30 s instead of 60 s, initial turn twice as fast, dynamic obstacle at 12.5 s, time
limit 120 s), only the unequal variant without and with per-wheel accommodation is run, on the
static room, and only the trajectory figures are drawn.

Definitions (see ``docs/thesis_reproduction.md``):

- ``detection_delay_s``: the diagnoser's latched ``detection_time_s`` minus the onset;
- ``settle_time_s``: time after the onset from which on every wheel's estimate stays within
  ``5 %`` of the largest true bias of the true value (null if it never settles before the run
  ends);
- ``false_alarms``: alarm episodes before the onset (whole run when fault-free), counted from
  the residual and threshold telemetry as runs of at least ``n_consecutive`` samples in a row
  with some ``|X~_i| > V_i`` (the diagnoser latches its first alarm; this counts every episode).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.fileio import atomic_write_text
from ftnav.metrics import compute_metrics
from ftnav.scenario import Scenario, load_scenario, scenario_from_dict
from ftnav.sim.loop import RunResult, run

__all__ = [
    "THESIS_SCENARIOS",
    "FAULT_KEYS",
    "settle_time",
    "count_false_alarms",
    "fault_metrics",
    "thesis_row",
    "shorten",
    "bias_variant",
    "run_variants",
    "reproduce_thesis",
]

THESIS_SCENARIOS = tuple(f"thesis_{k}_{c}" for k in ("static", "dynamic")
                         for c in ("nofault", "fault", "accommodated"))
FAULT_KEYS = ("scenario", "fault_onset_s", "detection_delay_s", "settle_time_s", "theta_final",
              "false_alarms")
#: The bias variants: (label, (left, right) bias m/s, accommodate, estimation mode).
VARIANTS = (
    ("equal, no accommodation", (0.2, 0.2), False, "per_wheel"),
    ("equal, symmetric accommodation", (0.2, 0.2), True, "symmetric"),
    ("equal, per-wheel accommodation", (0.2, 0.2), True, "per_wheel"),
    ("unequal, no accommodation", (0.0, 0.2), False, "per_wheel"),
    ("unequal, symmetric accommodation", (0.0, 0.2), True, "symmetric"),
    ("unequal, per-wheel accommodation", (0.0, 0.2), True, "per_wheel"),
)


def settle_time(t_s: ArrayLike, theta_hat: ArrayLike, theta_true: ArrayLike, onset_s: float,
                band: float = 0.05) -> float | None:
    """Time after ``onset_s`` (s) from which every component of ``theta_hat`` ``(K, P)`` stays
    within ``band * max|theta_true|`` of ``theta_true`` ``(P,)`` to the end of the log; None if
    the last sample is outside the band or the true bias is zero.

    >>> t = np.arange(0.0, 20.0, 1.0)
    >>> th = np.minimum(0.02 * t, 0.2)[:, None] * np.ones((1, 2))
    >>> settle_time(t, th, [0.2, 0.2], 0.0)
    10.0
    """
    t = np.asarray(t_s, dtype=float)
    th = np.asarray(theta_hat, dtype=float).reshape(t.shape[0], -1)
    true = np.asarray(theta_true, dtype=float).reshape(1, -1)
    scale = float(np.max(np.abs(true)))
    if scale == 0.0 or t.shape[0] == 0:
        return None
    inside = np.all(np.abs(th - true) <= band * scale + 1e-12, axis=1) & (t >= onset_s)
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    first = int(outside[-1]) + 1 if outside.size else 0
    return float(t[first] - onset_s)


def count_false_alarms(t_s: ArrayLike, residual: ArrayLike, threshold: ArrayLike,
                       n_consecutive: int, before_s: float = math.inf) -> int:
    """Alarm episodes before ``before_s``: runs of at least ``n_consecutive`` samples in a row
    with some ``|residual_i| > threshold_i`` (``residual``, ``threshold`` ``(K, 3)``).

    >>> r = np.zeros((10, 3)); r[2:5, 0] = 1.0; r[7, 1] = 1.0
    >>> count_false_alarms(np.arange(10.0), r, np.full((10, 3), 0.5), 3)
    1
    """
    t = np.asarray(t_s, dtype=float)
    r = np.abs(np.asarray(residual, dtype=float)).reshape(t.shape[0], -1)
    v = np.asarray(threshold, dtype=float).reshape(t.shape[0], -1)
    above = np.any(r > v, axis=1) & (t < before_s)
    count, run_len = 0, 0
    for a in above:
        run_len = run_len + 1 if a else 0
        if run_len == n_consecutive:
            count += 1
    return count


def _true_bias(scenario: Scenario) -> tuple[float | None, NDArray[np.float64]]:
    if not scenario.faults:
        return None, np.zeros(2)
    f = min(scenario.faults, key=lambda x: x.onset_s)
    return float(f.onset_s), f.bias.astype(float)


def fault_metrics(result: RunResult, n_consecutive: int | None = None) -> dict[str, Any]:
    """The fault columns of one run: ``fault_onset_s``, ``detection_delay_s``,
    ``settle_time_s``, ``theta_final`` ([left, right] m/s), ``false_alarms``, plus
    ``detection_time_s``, ``theta_true``, ``isolated`` and ``distance_at_onset_m``; None where
    not applicable (no diagnoser, no fault, not detected, not settled)."""
    log = result.log
    sc = result.scenario
    onset, bias = _true_bias(sc)
    out: dict[str, Any] = {"fault_onset_s": onset, "detection_delay_s": None, "settle_time_s": None,
                           "theta_final": None, "false_alarms": None, "detection_time_s": None,
                           "theta_true": bias.tolist() if onset is not None else None,
                           "isolated": None, "distance_at_onset_m": None}
    t = log["t_s"]
    if onset is not None:
        i = min(int(np.searchsorted(t, onset)), t.shape[0] - 1)
        out["distance_at_onset_m"] = float(np.hypot(*log["pose_true"][i, :2]))
    res = log.telemetry("diag", "residual")
    if res is None:
        return out
    k = res.shape[0]
    thr = log["tel/diag/threshold"]
    if n_consecutive is None:
        from ftnav.diagnosis.config import diagnoser_config

        d = sc.model.diagnosis
        cfg = diagnoser_config(d.params, d.accommodate, sc, sc.source)
        n_consecutive = cfg.detection.n_consecutive
    out["false_alarms"] = count_false_alarms(t[:k], res, thr, n_consecutive,
                                             onset if onset is not None else math.inf)
    det = float(log["tel/diag/detection_time_s"][-1])
    if math.isfinite(det):
        out["detection_time_s"] = det
        if onset is not None and det >= onset:
            out["detection_delay_s"] = det - onset
    th = np.asarray(log.telemetry("diag", "theta_hat"), dtype=float).reshape(k, -1)
    if onset is not None:
        out["theta_final"] = [float(x) for x in th[-1]]
        out["settle_time_s"] = settle_time(t[:k], th, bias, onset)
        iso = log.telemetry("diag", "isolated")
        out["isolated"] = str(iso[-1]) if iso is not None else None
    return out


def thesis_row(name: str, result: RunResult) -> dict[str, Any]:
    """One row of ``table.json``: the ``metrics.json`` keys plus the fault columns."""
    row: dict[str, Any] = {"scenario": name}
    row.update(compute_metrics(result))
    row.update(fault_metrics(result))
    return {k: _clean(v) for k, v in row.items()}


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return v


def shorten(scenario: Scenario) -> Scenario:
    """The quick variant of a thesis scenario: faults at half their onset, initial turn twice
    as fast, dynamic obstacles appearing at half their time, time limit 120 s."""
    m = scenario.model.model_dump()
    for f in m["faults"]:
        f["onset_s"] = 0.5 * f["onset_s"]
    for d in m["dynamic_obstacles"]:
        d["appear_s"] = 0.5 * d["appear_s"]
    nav = m["navigator"]
    if nav["name"] == "planned":
        spin = 2.0 * nav["params"].get("spin_w_radps", 0.3)
        nav["params"] = {**nav["params"], "spin_w_radps": spin}
    m["time_limit_s"] = min(m["time_limit_s"], 120.0)
    return scenario_from_dict(m, scenario.source)


def bias_variant(base: Scenario, bias_lr: tuple[float, float], accommodate: bool,
                 mode: str) -> Scenario:
    """``base`` with its first fault's biases replaced by ``bias_lr`` (m/s), accommodation on or
    off and the estimation ``mode``."""
    m = base.model.model_dump()
    onset = m["faults"][0]["onset_s"] if m["faults"] else 60.0
    m["faults"] = [{"onset_s": onset, "bias_left_mps": bias_lr[0], "bias_right_mps": bias_lr[1]}]
    params = dict(m["diagnosis"]["params"])
    params["mode"] = mode
    m["diagnosis"] = {"enabled": True, "accommodate": accommodate, "params": params}
    how = f"acc_{mode}" if accommodate else "noacc"
    m["name"] = f"{base.name}_L{bias_lr[0]:g}_R{bias_lr[1]:g}_{how}"
    return scenario_from_dict(m, base.source)


def _turn_stats(result: RunResult) -> dict[str, Any]:
    """Total absolute heading change after the onset (rad) and the mean turn rate."""
    log = result.log
    onset, _ = _true_bias(result.scenario)
    t = log["t_s"]
    psi = np.unwrap(log["pose_true"][:, 2])
    sel = t >= (onset if onset is not None else 0.0)
    if sel.sum() < 2:
        return {"turned_after_onset_rad": 0.0}
    return {"turned_after_onset_rad": float(np.sum(np.abs(np.diff(psi[sel]))))}


#: The variants run with ``quick``.
QUICK_VARIANTS = (VARIANTS[3], VARIANTS[5])


def run_variants(base_names: tuple[str, ...], quick: bool = False, seed: int | None = None
                 ) -> tuple[list[dict[str, Any]], dict[str, RunResult]]:
    """Run :data:`VARIANTS` (``quick``: :data:`QUICK_VARIANTS` on shortened scenarios) on each
    base scenario; returns the rows and the results by scenario name."""
    rows: list[dict[str, Any]] = []
    results: dict[str, RunResult] = {}
    for base_name in base_names:
        base = load_scenario(base_name)
        if quick:
            base = shorten(base)
        for label, bias, acc, mode in (QUICK_VARIANTS if quick else VARIANTS):
            sc = bias_variant(base, bias, acc, mode)
            res = run(sc, seed=seed)
            row = thesis_row(sc.name, res)
            row.update({"base": base_name, "variant": label, "bias_left_mps": bias[0],
                        "bias_right_mps": bias[1], "accommodate": acc, "mode": mode})
            row.update(_turn_stats(res))
            rows.append(row)
            results[sc.name] = res
    return rows, results


def _fmt(v: Any, spec: str = ".2f") -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return format(v, spec)
    if isinstance(v, list):
        return "/".join(_fmt(x, ".3f") for x in v)
    return str(v)


def _print_rows(rows: list[dict[str, Any]], cols: list[tuple[str, str]]) -> None:
    from ftnav.report import print_table

    print_table([{h: _fmt(r.get(k)) for k, h in cols} for r in rows], [h for _, h in cols])


def reproduce_thesis(out: str | Path | None = None, quick: bool = False, progress: bool = False) -> int:
    """Run the six thesis scenarios and the bias variants, print the tables, write
    ``table.json``, ``variants.json`` and the figures into ``out`` (when given). Returns 0.
    ``quick`` shortens the scenarios and runs fewer variants; ``progress`` prints each stage on
    standard error.
    """
    from ftnav.progress import Progress, stage

    results: dict[str, RunResult] = {}
    rows = []
    bar = Progress(len(THESIS_SCENARIOS), "thesis scenarios", unit="run") if progress else None
    for name in THESIS_SCENARIOS:
        sc = load_scenario(name)
        if quick:
            sc = shorten(sc)
        res = run(sc)
        results[name] = res
        rows.append(thesis_row(name, res))
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    print("Thesis chapter 5" + (" (quick: shortened scenarios)" if quick else "") + ":")
    _print_rows(rows, [("scenario", "scenario"), ("success", "goal"), ("collided", "collision"),
                       ("goal_error_m", "final_dist_m"), ("time_s", "time_s"),
                       ("detection_delay_s", "detect_delay_s"), ("settle_time_s", "settle_5%_s"),
                       ("theta_final", "theta_final_LR"), ("false_alarms", "false_alarms")])
    bases = ("thesis_static_fault",) if quick else ("thesis_static_fault", "thesis_dynamic_fault")
    if progress:
        stage(f"bias variants on {', '.join(bases)}")
    vrows, vres = run_variants(bases, quick=quick)
    print("\nEqual vs unequal bias (onset as in the base scenario):")
    _print_rows(vrows, [("base", "base"), ("variant", "variant"), ("outcome", "outcome"),
                        ("goal_error_m", "final_dist_m"), ("time_s", "time_s"),
                        ("turned_after_onset_rad", "turned_rad"),
                        ("theta_final", "theta_final_LR"), ("isolated", "isolated"),
                        ("settle_time_s", "settle_5%_s")])
    if out is not None:
        outp = Path(out)
        outp.mkdir(parents=True, exist_ok=True)
        atomic_write_text(outp / "table.json", json.dumps(rows, indent=1) + "\n")
        atomic_write_text(outp / "variants.json", json.dumps(vrows, indent=1) + "\n")
        from ftnav.viz.thesis import save_thesis_figures

        if progress:
            stage(f"writing the figures into {outp}")
        paths = save_thesis_figures(results, outp, variants=vres, quick=quick)
        print(f"\nwrote {outp / 'table.json'}, {outp / 'variants.json'} and {len(paths)} figures in {outp}: "
              + ", ".join(sorted(Path(p).name for p in paths)))
    return 0
