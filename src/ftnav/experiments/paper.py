"""The paper's section 3: five built-in scenarios, our Table 1 beside the paper's, its figures.

``ftnav reproduce paper [--out DIR] [--quick]`` calls :func:`reproduce_paper`. Scenarios
``paper_exp1`` ... ``paper_exp5`` (``src/ftnav/scenarios``) follow the numbering of the paper's
*text* (experiment 4 = the blocked path that makes the robot reverse, Fig. 11; experiment 5 = the
dead end, Fig. 12). The paper's Table 1 lists those two rows the other way round (its row 4 has
the text's experiment-5 length and time, 5.4778 m and 169 s; its row 5 the text's
experiment-4 numbers, 7.4458 m and 227 s); :data:`TEXT_TO_TABLE_ROW` maps each of our scenarios
to the table row it is compared with. For experiment 3 we compare with the table's
``P_L = 2.7349 m``, not the text's 2.1349 m (see ``docs/paper_reproduction.md``).

The geometric navigator ``gap`` always runs; the neural navigator ``neural`` runs when it can be
built and its packaged weights exist, otherwise one line says why and the geometric rows are
still printed. Printing happens only in :func:`reproduce_paper` (the CLI hook); the numerics
are in :func:`run_paper_experiments`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ftnav.errors import FtnavError
from ftnav.experiments.suites import PAPER_SCENARIOS, gap_params
from ftnav.fileio import atomic_write_text
from ftnav.metrics import compute_metrics
from ftnav.report import to_jsonable
from ftnav.scenario import Scenario, load_scenario

__all__ = [
    "PAPER_SCENARIOS",
    "PAPER_TABLE1",
    "TEXT_TO_TABLE_ROW",
    "PAPER_TEXT",
    "PaperRuns",
    "paper_reference",
    "neural_available",
    "run_paper_suite",
    "run_paper_experiments",
    "format_table",
    "reproduce_paper",
]

PAPER_TABLE1: dict[int, dict[str, float]] = {
    1: {
        "sm1_m": 0.4688,
        "sm2_m": 0.1973,
        "path_length_m": 2.4157,
        "time_s": 82.0,
        "tbe": 2.3186e-02,
    },
    2: {
        "sm1_m": 0.4563,
        "sm2_m": 0.1588,
        "path_length_m": 2.3016,
        "time_s": 106.0,
        "tbe": 9.2964e-05,
    },
    3: {
        "sm1_m": 0.4439,
        "sm2_m": 0.1474,
        "path_length_m": 2.7349,
        "time_s": 90.0,
        "tbe": 6.8655e-02,
    },
    4: {
        "sm1_m": 0.4478,
        "sm2_m": 0.1890,
        "path_length_m": 5.4778,
        "time_s": 169.0,
        "tbe": 1.1589e-01,
    },
    5: {
        "sm1_m": 0.4727,
        "sm2_m": 0.2704,
        "path_length_m": 7.4458,
        "time_s": 227.0,
        "tbe": 2.4902e-02,
    },
}
"""The paper's Table 1 as printed, keyed by its row number (the neural navigator on the real
robot). Rows 4 and 5 are swapped against the text: see :data:`TEXT_TO_TABLE_ROW`."""

PAPER_TEXT: dict[int, dict[str, float]] = {
    1: {"path_length_m": 2.4157},
    2: {"path_length_m": 2.3016, "time_s": 106.0},
    3: {"path_length_m": 2.1349, "time_s": 90.0},
    4: {"path_length_m": 7.4457, "time_s": 227.0},
    5: {"path_length_m": 5.4778, "time_s": 169.0},
}
"""The values the paper's text states per experiment (text numbering)."""

TEXT_TO_TABLE_ROW = {1: 1, 2: 2, 3: 3, 4: 5, 5: 4}
"""Table 1 row of each experiment of the text, matched by the path length and time that both
state (the text's experiment 4 takes 7.4457 m and 227 s = table row 5; its experiment 5 takes
5.4778 m and 169 s = table row 4)."""


def paper_reference(experiment: int) -> dict[str, float]:
    """The paper's Table 1 values for experiment ``experiment`` (1-5, text numbering).

    >>> paper_reference(4)["path_length_m"], paper_reference(5)["time_s"]
    (7.4458, 169.0)
    """
    if experiment not in TEXT_TO_TABLE_ROW:
        raise ValueError(f"experiment must be 1..5, got {experiment}")
    return dict(PAPER_TABLE1[TEXT_TO_TABLE_ROW[experiment]])


@dataclass
class PaperRuns:
    """Rows (one per scenario, navigator and seed; ``metrics.json`` keys plus ``scenario``,
    ``navigator``, ``seed``, ``experiment``), the matching run results, and the navigators that
    could not run with the reason."""

    rows: list[dict[str, Any]] = field(default_factory=list)
    results: list[Any] = field(default_factory=list)
    unavailable: dict[str, str] = field(default_factory=dict)


def _navigator_for(name: str, sc: Scenario) -> Any:
    from ftnav.sim.factory import make_navigator

    if name == "neural":
        # the neural navigator wraps the geometric one: give it the scenario's gap parameters
        return make_navigator("neural", {"gap": gap_params(sc)}, sc.source)
    if name == "gap":
        return make_navigator("gap", gap_params(sc), sc.source)
    return make_navigator(name, {}, sc.source)


def neural_available() -> tuple[bool, str]:
    """Whether the neural navigator can run here: it imports, builds, and its packaged
    weights exist. Returns ``(ok, reason)``."""
    try:
        from ftnav.control import neural

        _navigator_for("neural", load_scenario(PAPER_SCENARIOS[0]))
        path_fn = getattr(neural, "default_weights_path", None)
        if path_fn is not None and not Path(path_fn()).is_file():
            return (
                False,
                f"packaged weights missing ({path_fn()}); make them with "
                f"`ftnav train drnn --seed 0 --out {path_fn()}`",
            )
    except (ImportError, AttributeError, FtnavError, OSError, TypeError, ValueError) as e:
        return False, f"{type(e).__name__}: {e}"
    return True, ""


def run_paper_suite(
    navigators: tuple[str, ...] = ("gap", "neural"),
    seeds: tuple[int, ...] = (0,),
    scenarios: tuple[str, ...] = PAPER_SCENARIOS,
    progress: bool = False,
) -> PaperRuns:
    """Run every scenario with every available navigator and seed; see :class:`PaperRuns`.
    ``progress`` reports the runs done on standard error."""
    from ftnav.progress import Progress
    from ftnav.sim.loop import run

    out = PaperRuns()
    navs = []
    for n in navigators:
        if n == "neural":
            ok, why = neural_available()
            if not ok:
                out.unavailable[n] = why
                continue
        navs.append(n)
    bar = Progress(len(scenarios) * len(navs) * len(seeds), "paper scenarios", unit="run") if progress else None
    for name in scenarios:
        sc = load_scenario(name)
        exp = int(name[-1]) if name.startswith("paper_exp") and name[-1].isdigit() else 0
        for nav_name in navs:
            if nav_name in out.unavailable:
                continue
            for seed in seeds:
                try:
                    nav = _navigator_for(nav_name, sc)
                    res = run(sc, nav, seed=seed)
                except (ImportError, FtnavError, OSError) as e:
                    out.unavailable[nav_name] = f"{type(e).__name__}: {e}"
                    break
                res.navigator_name = nav_name
                row = compute_metrics(res)
                row.update(scenario=name, navigator=nav_name, seed=int(seed), experiment=exp)
                out.rows.append(row)
                out.results.append(res)
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    return out


def run_paper_experiments(
    navigators: tuple[str, ...] = ("gap", "neural"), seeds: tuple[int, ...] = (0,)
) -> list[dict[str, Any]]:
    """The rows of :func:`run_paper_suite` over the five paper scenarios (navigators that
    cannot run are left out)."""
    return run_paper_suite(navigators, seeds).rows


def _fmt(v: Any, spec: str) -> str:
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return format(v, spec)


def format_table(rows: list[dict[str, Any]]) -> str:
    """Our Table 1 beside the paper's: one line per row, then the paper's line for it.

    >>> r = {"experiment": 2, "scenario": "paper_exp2", "navigator": "gap", "sm1_m": 0.49,
    ...      "sm2_m": 0.46, "path_length_m": 2.06, "time_s": 68.4, "tbe": 47.2, "success": True,
    ...      "collided": False}
    >>> print(format_table([r]).splitlines()[-1])
      paper table row 2   0.4563  0.1588    2.3016   106.0  9.2964e-05
    """
    head = (
        f"{'scenario':<12}{'navigator':<9}{'SM1 m':>7}{'SM2 m':>8}{'P_L m':>10}{'T_A s':>8}"
        f"{'TB_E':>12}{'success':>9}{'collision':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['scenario']:<12}{r['navigator']:<9}"
            f"{_fmt(r['sm1_m'], '7.4f')}{_fmt(r['sm2_m'], '8.4f')}"
            f"{_fmt(r['path_length_m'], '10.4f')}{_fmt(r['time_s'], '8.1f')}"
            f"{_fmt(r['tbe'], '12.4e')}"
            f"{('yes' if r['success'] else 'no'):>9}{('yes' if r['collided'] else 'no'):>10}"
        )
        exp = int(r.get("experiment", 0))
        if exp in TEXT_TO_TABLE_ROW:
            p = paper_reference(exp)
            lab = f"  paper table row {TEXT_TO_TABLE_ROW[exp]}"
            lines.append(
                f"{lab:<21}{p['sm1_m']:7.4f}{p['sm2_m']:8.4f}{p['path_length_m']:10.4f}"
                f"{p['time_s']:8.1f}{p['tbe']:12.4e}"
            )
    return "\n".join(lines)


def _json_row(r: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in r.items():
        out[k] = None if isinstance(v, float) and not math.isfinite(v) else v
    exp = int(r.get("experiment", 0))
    if exp in TEXT_TO_TABLE_ROW:
        out["paper"] = paper_reference(exp) | {"table_row": TEXT_TO_TABLE_ROW[exp]}
    return out


def reproduce_paper(
    out: str | Path | None,
    quick: bool = False,
    scenarios: tuple[str, ...] = PAPER_SCENARIOS,
    navigators: tuple[str, ...] = ("gap", "neural"),
    progress: bool = False,
) -> int:
    """CLI hook of ``ftnav reproduce paper``: run the five scenarios, print our Table 1 beside
    the paper's, and with ``out`` write ``out/table.json`` and the figures (``quick``: the
    geometric navigator's trajectories and one snapshot panel only, and the neural comparison
    on one scenario, one seed, two random worlds and two learning episodes). Returns the exit
    status (0 when every run reached the goal without collision, 1 otherwise). ``scenarios``
    and ``navigators`` narrow the run (tests); ``progress`` prints each stage on standard error."""
    from ftnav.progress import stage

    if progress:
        stage(f"Table 1: {len(scenarios)} paper scenarios x {', '.join(navigators)}")
    runs = run_paper_suite(navigators, scenarios=scenarios, progress=progress)
    for nav, why in runs.unavailable.items():
        print(f"navigator {nav!r} not available, its rows are left out: {why}")
    print("Table 1 (ours: simulator and our layouts; paper: real robot, neural navigator)")
    print(format_table(runs.rows))
    if out is not None:
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        atomic_write_text(
            d / "table.json", json.dumps([_json_row(r) for r in runs.rows], indent=2) + "\n"
        )
        from ftnav.viz.paper import save_paper_figures

        results = [r for r in runs.results if not quick or r.navigator_name == "gap"]
        if progress:
            stage(f"writing the Table 1 figures into {d}")
        paths = save_paper_figures(results, d, quick=quick)
        print(f"wrote {d / 'table.json'} and {len(paths)} figures in {d}: "
              + ", ".join(sorted(Path(p).name for p in paths)))
    if "neural" in navigators and "neural" not in runs.unavailable:
        _neural_comparison(out, quick, progress)
    ok = all(r["success"] and not r["collided"] for r in runs.rows)
    return 0 if ok else 1


def _print_table(rows: list[dict[str, Any]], keys: list[str]) -> None:
    from ftnav.report import print_table

    print_table(rows, keys, fmt=lambda v: f"{v:.4g}" if isinstance(v, float) else str(v),
                min_widths=[22] + [14] * (len(keys) - 1), first_column_left=True)


def _neural_comparison(out: str | Path | None, quick: bool, progress: bool = False) -> None:
    """The neural navigator against the geometric one: on the paper's scenarios over noise
    seeds 0-4, on the seeded random suite (mean path length, success, collisions, SM1, SM2,
    TB_E, paired path statistics), and its online learning curves on the paper's scenarios
    from the phase-1 weights (J per episode, eta(k) against the eq. 28 bound, V(k))."""
    from ftnav.experiments.neural_eval import (
        compare_on_paper,
        compare_runs,
        paper_learning_curves,
        summarize_comparison,
    )
    from ftnav.progress import stage

    scen = ("paper_exp2",) if quick else PAPER_SCENARIOS
    seeds = (0,) if quick else (0, 1, 2, 3, 4)
    if progress:
        stage(f"neural comparison 1/3: {len(scen)} paper scenario(s) x noise seeds {list(seeds)} x 3 navigators")
    print(f"\nPath length on the paper's scenarios over noise seeds {list(seeds)} (pairs = seeds both "
          "finished; neural_phase1_online = the offline network learning online during the run)")
    paper_rows = compare_on_paper(seeds, scenarios=scen)
    _print_table(paper_rows, ["scenario", "navigator", "success", "collisions", "median_path_m", "pairs",
                              "median_diff_pct", "shorter", "longer"])

    n_worlds = 30
    if progress:
        stage(f"neural comparison 2/3: {2 if quick else n_worlds} seeded random worlds x 3 navigators")
    print(f"\nGeometric against neural navigator on {2 if quick else n_worlds} seeded random worlds "
          "(same worlds, same noise seed; paired = worlds both finished)")
    recs = compare_runs(n_worlds, (0,), quick=quick)
    rows = summarize_comparison(recs)
    _print_table(rows, ["navigator", "runs", "success", "collisions", "timeouts", "paired_runs",
                        "path_length_paired_m", "paired_median_diff_pct", "paired_shorter", "paired_longer",
                        "paired_sign_p", "paired_median_excess_shortest_pct", "sm1_m", "sm2_m", "tbe"])

    episodes = 2 if quick else 15
    if progress:
        stage(f"neural comparison 3/3: online learning curves, {episodes} episodes x {len(scen)} scenario(s)")
    curves = paper_learning_curves(episodes, (0,), scenarios=scen)
    print(f"\nOnline learning from the phase-1 weights, {episodes} episodes of each paper scenario "
          "(noise seed 0), J_int per episode (m^2 s):")
    for i, n in enumerate(curves["scenarios"]):
        J = curves["J_int"][i, 0]
        print(f"  {n}: " + ", ".join(f"{x:.1f}" for x in J) + f"  ({100.0 * (J[-1] / J[0] - 1.0):+.1f} %)")
    print("largest linearised dV over updates (eq. 27, must be <= 0):", f"{curves['max_dV_lin']:.3g}")
    if out is not None:
        from ftnav.experiments.neural_eval import save_neural_figures

        d = Path(out)
        summary = {"paper": paper_rows, "random": rows,
                   "learning_curves": {k: curves[k] for k in ("scenarios", "seeds", "episodes", "J_int",
                                                              "path_length_m", "summary", "max_dV_lin")}}
        atomic_write_text(d / "neural_comparison.json",
                          json.dumps(to_jsonable(summary), indent=2, allow_nan=True) + "\n")
        paths = save_neural_figures(curves["first_curve"], d, paper_curves=curves)
        print(f"wrote {d / 'neural_comparison.json'} and {len(paths)} neural figures: "
              + ", ".join(sorted(Path(p).name for p in paths)))
