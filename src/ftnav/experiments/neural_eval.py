"""Does the neural navigator shorten the path? Gap vs neural on the same worlds, and learning.

:func:`compare_on_random_suite` runs the geometric navigator ``gap``, the neural navigator
with its offline weights (``neural``) and with online learning on (``neural_online``) on the
same seeded random worlds (the ``random`` batch suite, :func:`ftnav.experiments.suites.
suite_worlds`) and the same noise seeds, and summarises mean path length, success, collisions,
SM1, SM2 and TB_E. Path lengths are compared on the runs that *both* navigators finished
(paired), since a run that stops early has a short path for the wrong reason.

:func:`learning_curve` repeats one world with online learning whose weights carry over from
episode to episode and records the episode criterion ``J`` (see the function) per episode;
:func:`learning_curves` does so over several worlds for each sensitivity mode. The variant
``neural_online_samples`` (not in the default set) learns online with the paper's sample signs
(eqs. 14-15) instead of the default arc sensitivities. Measured results: docs/neural_navigator.md.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftnav.control.base import Command, NavContext, Observation
from ftnav.control.gap import GapConfig, GapNavigator
from ftnav.control.neural import NeuralConfig, NeuralNavigator, phase1_weights_path
from ftnav.experiments.drnn_training import DATA_GAP_PARAMS

__all__ = [
    "NAVIGATOR_VARIANTS",
    "make_variant",
    "compare_runs",
    "summarize_comparison",
    "sign_test_p",
    "curve_summary",
    "compare_on_paper",
    "paper_learning_curves",
    "compare_on_random_suite",
    "learning_curve",
    "learning_curves",
    "save_neural_figures",
]

NAVIGATOR_VARIANTS = ("gap", "neural", "neural_online")
_NEURAL_VARIANTS = ("neural", "neural_online", "neural_online_samples", "neural_phase1",
                    "neural_phase1_online")
"""``neural_phase1*``: the phase-1 weights beside the chosen file (offline training only), as the
network is before any online learning; ``*_online``: learning online during the run."""

_TRACE_KEYS = ("eta", "eta_bound", "V", "dV_lin", "online_update", "shield_active", "nn_active")


class _Traced:
    """Wraps a navigator; keeps the chosen telemetry signals of every step."""

    def __init__(self, nav: Any, keys: tuple[str, ...] = _TRACE_KEYS) -> None:
        self.nav = nav
        self.keys = keys
        self.telemetry: dict[str, Any] = {}
        self.trace: dict[str, list[Any]] = {}
        self.last_mode = ""

    def reset(self, context: NavContext, rng: np.random.Generator) -> None:
        self.nav.reset(context, rng)
        self.trace = {"t_s": [], **{k: [] for k in self.keys}}

    def step(self, obs: Observation) -> Command:
        cmd = self.nav.step(obs)
        self.telemetry = self.nav.telemetry
        self.last_mode = cmd.mode
        self.trace["t_s"].append(float(obs.t_s))
        for k in self.keys:
            self.trace[k].append(self.telemetry.get(k, math.nan))
        return cmd

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, dtype=float) for k, v in self.trace.items()}


def make_variant(name: str, gap_params: dict[str, Any] | None = None,
                 weights_path: str | None = None, **neural_params: Any) -> Any:
    """A navigator of :data:`NAVIGATOR_VARIANTS` (or ``neural_online_samples``,
    ``neural_phase1``, ``neural_phase1_online``) around the same gap parameters.

    >>> type(make_variant("neural_online")).__name__
    'NeuralNavigator'
    """
    gcfg = GapConfig(**(DATA_GAP_PARAMS if gap_params is None else gap_params))
    if name == "gap":
        return GapNavigator(gcfg)
    if name in _NEURAL_VARIANTS:
        p = dict(neural_params)
        p.setdefault("online", name not in ("neural", "neural_phase1"))
        if name == "neural_online_samples":  # the paper's sample sensitivities (eqs. 14-15)
            p.setdefault("online_sensitivity", "samples")
        if name.startswith("neural_phase1"):  # the network before phase 2 (offline training only)
            weights_path = str(phase1_weights_path(weights_path))
        return NeuralNavigator(NeuralConfig(weights_path=weights_path, gap=gcfg, **p))
    raise ValueError(f"unknown variant {name!r}; choose one of {('gap', *_NEURAL_VARIANTS)}")


def compare_runs(
    n_worlds: int = 30,
    seeds: tuple[int, ...] | list[int] = (0,),
    *,
    variants: tuple[str, ...] = NAVIGATOR_VARIANTS,
    gap_params: dict[str, Any] | None = None,
    weights_path: str | None = None,
    time_limit_s: float | None = None,
    quick: bool = False,
) -> list[dict[str, Any]]:
    """One record per (world, seed, variant) with :func:`ftnav.metrics.compute_metrics` keys,
    ``world``, ``seed``, ``navigator``, ``dynamic`` (obstacles), ``last_mode`` (the last
    command's mode, e.g. what drove into a collision), the share of arc steps the shield changed,
    ``straight_m``, the straight-line distance from the start to the goal's tolerance circle
    (a lower bound on any path length) and ``shortest_m``, the length of a short collision-free
    path among the static obstacles to that circle
    (:func:`ftnav.planning.reference.reference_path_length`, an upper estimate of the shortest:
    what a navigator that knew the map could get).

    ``quick``: 2 worlds, 40 s time limit (for tests).
    """
    from ftnav.experiments.random_worlds import random_world_dict
    from ftnav.experiments.suites import suite_worlds
    from ftnav.metrics import compute_metrics
    from ftnav.planning.reference import reference_path_length
    from ftnav.scenario import scenario_from_dict
    from ftnav.sim.loop import run

    if quick:
        n_worlds, time_limit_s = min(n_worlds, 2), 40.0 if time_limit_s is None else time_limit_s
    out = []
    for spec in suite_worlds("random", n_worlds):
        wseed, dens, dyn = spec.arg
        d = random_world_dict(wseed, dens, dyn)
        if time_limit_s is not None:
            d["time_limit_s"] = float(time_limit_s)
        sc = scenario_from_dict(d, f"random:{wseed}")
        start_xy, goal_xy = (d["start"]["x_m"], d["start"]["y_m"]), (d["goal"]["x_m"], d["goal"]["y_m"])
        tol = sc.model.goal_tolerance_m
        straight = float(np.hypot(goal_xy[0] - start_xy[0], goal_xy[1] - start_xy[1]) - tol)
        shortest = reference_path_length(sc.world, start_xy, goal_xy, sc.robot.radius_m) - tol
        for s in seeds:
            for v in variants:
                nav = _Traced(make_variant(v, gap_params, weights_path))
                res = run(sc, nav, seed=int(s), record_telemetry=False)
                m = compute_metrics(res)
                tr = nav.arrays()
                nn = tr["nn_active"] == 1.0
                m.update({"world": spec.world_id, "seed": int(s), "navigator": v,
                          "last_mode": nav.last_mode, "dynamic": int(dyn), "straight_m": straight,
                          "shortest_m": shortest,
                          "shield_share": float(np.mean(tr["shield_active"][nn] == 1.0))
                          if nn.any() else math.nan})
                out.append(m)
    return out


def summarize_comparison(records: list[dict[str, Any]],
                         reference: str = "gap") -> list[dict[str, Any]]:
    """Per navigator: runs, success, collision and timeout counts, means of path length over
    all runs and over the runs that the navigator *and* ``reference`` both finished
    (``path_length_paired_m``, with ``paired_runs``), SM1, SM2, TB_E, time. On those pairs also
    the reference's mean (``ref_path_length_paired_m``), the median per-pair difference
    ``(L - L_ref) / L_ref`` in % (``paired_median_diff_pct``), the pairs where the navigator was
    shorter (``paired_shorter``) and, where records carry ``straight_m``, the median excess of the
    navigator's path over that lower bound in % (``paired_median_excess_pct``) and, with
    ``shortest_m``, over the map-aware reference path (``paired_median_excess_shortest_pct``).
    ``paired_longer`` counts the pairs where it was longer and ``paired_sign_p`` is the two-sided
    sign-test p-value of shorter against longer (:func:`sign_test_p`): small when one navigator
    is shorter on clearly more pairs than chance would give. Unpaired runs that still compare:
    ``arrived_where_ref_timed_out_farther`` counts the runs the navigator finished where the
    reference timed out after driving farther than the navigator's whole path (its path to the
    goal was certainly shorter), ``timed_out_farther_where_ref_arrived`` the converse.

    >>> recs = [dict(world="a", seed=0, navigator=n, success=True, collided=False,
    ...              outcome="goal_reached", path_length_m=L, sm1_m=0.4, sm2_m=0.2, tbe=1.0,
    ...              time_s=10.0, shield_share=0.0) for n, L in (("gap", 5.0), ("neural", 4.5))]
    >>> [(r["navigator"], r["path_length_paired_m"], r["paired_median_diff_pct"], r["paired_shorter"])
    ...  for r in summarize_comparison(recs)]
    [('gap', 5.0, 0.0, 0), ('neural', 4.5, -10.0, 1)]
    """
    by: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        by.setdefault(r["navigator"], []).append(r)
    ok_ref = {(r["world"], r["seed"]) for r in by.get(reference, []) if r["success"]}
    rows = []
    for nav, rs in by.items():
        paired = [r for r in rs if r["success"] and (r["world"], r["seed"]) in ok_ref]

        def mean(key: str, sel: list[dict[str, Any]]) -> float:
            vals = [float(r[key]) for r in sel if r.get(key) is not None
                    and math.isfinite(float(r[key]))]
            return float(np.mean(vals)) if vals else math.nan

        rows.append({
            "navigator": nav, "runs": len(rs),
            "success": sum(bool(r["success"]) for r in rs),
            "collisions": sum(bool(r["collided"]) for r in rs),
            "collisions_static": sum(bool(r["collided"]) and not r.get("dynamic") for r in rs),
            "timeouts": sum(r["outcome"] == "timeout" for r in rs),
            "path_length_m": mean("path_length_m", rs),
            "path_length_success_m": mean("path_length_m", [r for r in rs if r["success"]]),
            "paired_runs": len(paired),
            "path_length_paired_m": mean("path_length_m", paired),
            "sm1_m": mean("sm1_m", rs), "sm2_m": mean("sm2_m", rs), "tbe": mean("tbe", rs),
            "time_s": mean("time_s", rs), "shield_share": mean("shield_share", rs),
        })
    # paired with the reference's own runs on the same pairs
    ref_all = {(r["world"], r["seed"]): r for r in by.get(reference, [])}
    ref_by = {k: r for k, r in ref_all.items() if r["success"]}
    for row in rows:
        pairs = [(r, ref_by[(r["world"], r["seed"])]) for r in by[row["navigator"]]
                 if r["success"] and (r["world"], r["seed"]) in ref_by]
        ref_len = [float(q["path_length_m"]) for _, q in pairs]
        diff = [100.0 * (float(r["path_length_m"]) - float(q["path_length_m"])) / float(q["path_length_m"])
                for r, q in pairs]
        row["ref_path_length_paired_m"] = float(np.mean(ref_len)) if ref_len else math.nan
        row["paired_median_diff_pct"] = float(np.median(diff)) if diff else math.nan
        row["paired_shorter"] = sum(d < 0.0 for d in diff)
        row["paired_longer"] = sum(d > 0.0 for d in diff)
        row["paired_sign_p"] = sign_test_p(row["paired_shorter"], row["paired_longer"])
        # runs one navigator finished and the other timed out after driving farther than the
        # whole finished path: its path to the goal was certainly shorter
        mine = by[row["navigator"]]
        row["arrived_where_ref_timed_out_farther"] = sum(
            1 for r in mine if r["success"] and (q := ref_all.get((r["world"], r["seed"]))) is not None
            and q["outcome"] == "timeout" and float(q["path_length_m"]) > float(r["path_length_m"]))
        row["timed_out_farther_where_ref_arrived"] = sum(
            1 for r in mine if r["outcome"] == "timeout" and (q := ref_by.get((r["world"], r["seed"]))) is not None
            and float(r["path_length_m"]) > float(q["path_length_m"]))
        for key, bound in (("paired_median_excess_pct", "straight_m"),
                           ("paired_median_excess_shortest_pct", "shortest_m")):
            ex = [100.0 * (float(r["path_length_m"]) / float(r[bound]) - 1.0) for r, _ in pairs
                  if r.get(bound) and math.isfinite(float(r[bound]))]
            row[key] = float(np.median(ex)) if ex else math.nan
    return rows


def sign_test_p(n_less: int, n_greater: int) -> float:
    """Two-sided exact sign-test p-value for ``n_less`` pairs below and ``n_greater`` above
    (ties left out); 1.0 without pairs.

    >>> round(sign_test_p(14, 30), 4), sign_test_p(0, 0)
    (0.0226, 1.0)
    """
    n = int(n_less) + int(n_greater)
    if n == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(int(n_less), n, 0.5).pvalue)


def compare_on_random_suite(
    n_worlds: int = 30,
    seeds: tuple[int, ...] | list[int] = (0,),
    **kwargs: Any,
) -> list[dict[str, Any]]:
    """:func:`compare_runs` then :func:`summarize_comparison`: one row per navigator."""
    return summarize_comparison(compare_runs(n_worlds, seeds, **kwargs))


def learning_curve(
    scenario: Any = None,
    episodes: int = 8,
    *,
    seed: int = 0,
    gap_params: dict[str, Any] | None = None,
    weights_path: str | None = None,
    quick: bool = False,
    **neural_params: Any,
) -> list[dict[str, Any]]:
    """Repeat ``scenario`` ``episodes`` times with online learning, weights carried over.

    The default scenario is the random world of seed 1000 (density 0.05). Per episode: the
    outcome, path length, time, ``J_int = sum_k 1/2 |e(k)|^2 dt`` (m^2 s, the paper's eq. 12
    integrated over the episode, from the robot's own pose estimate), ``J_final`` (m^2), the
    number of online updates, the largest linearised ``dV`` of an update (eq. 27), the share of
    updates whose next ``V`` fell, and ``trace``: per-step arrays ``t_s``, ``eta``,
    ``eta_bound``, ``V``, ``dV_lin``, ``online_update``. ``quick``: 2 episodes of 20 s.
    """
    from ftnav.experiments.random_worlds import random_world_dict
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import scenario_from_dict
    from ftnav.sim.loop import run

    if scenario is None:
        d = random_world_dict(1000, 0.05)
        if quick:
            d["time_limit_s"] = 20.0
        scenario = scenario_from_dict(d, "random:1000")
    if quick:
        episodes = min(episodes, 2)
    p = dict(neural_params)
    p.update(online=True, carry_weights=True)
    inner = make_variant("neural", gap_params, weights_path, **p)
    nav = _Traced(inner)
    dt = scenario.model.control_dt_s
    goal = np.asarray(scenario.goal_xy_m, dtype=float)
    out = []
    for ep in range(episodes):
        res = run(scenario, nav, seed=seed, record_telemetry=False)
        m = compute_metrics(res)
        est = res.log["pose_est"][:, :2]
        J = 0.5 * np.sum((est - goal) ** 2, axis=1)
        tr = nav.arrays()
        upd = tr["online_update"] == 1.0
        V = tr["V"]
        fell = np.diff(V)[upd[:-1]] if V.size > 1 else np.zeros(0)
        fell = fell[np.isfinite(fell)]
        out.append({
            "episode": ep, "outcome": res.outcome, "path_length_m": m["path_length_m"],
            "time_s": m["time_s"], "J_int": float(np.sum(J) * dt), "J_final": float(J[-1]),
            "n_updates": int(upd.sum()),
            "max_dV_lin": float(np.max(tr["dV_lin"][upd])) if upd.any() else math.nan,
            "share_V_fell": float(np.mean(fell < 0)) if fell.size else math.nan,
            "trace": tr,
        })
    return out


def _curve_matrix(entries: Sequence[tuple[str, Any, dict[str, Any] | None]], episodes: int,
                  seeds: tuple[int, ...], weights_path: str | None, sensitivity: str) -> dict[str, Any]:
    """:func:`learning_curve` for every ``(id, scenario, gap_params)`` and noise seed, each curve
    from the same weights: ``J_int``, ``path_length_m``, ``goal`` ``(n_entries, n_seeds,
    episodes)``, the largest ``max_dV_lin`` and the first curve's records (for the figures)."""
    J, L, G, dv = [], [], [], [-math.inf]
    first: list[dict[str, Any]] = []
    for _, sc, gp in entries:
        Js, Ls, Gs = [], [], []
        for s in seeds:
            rs = learning_curve(sc, episodes, seed=int(s), gap_params=gp, weights_path=weights_path,
                                online_sensitivity=sensitivity)
            Js.append([r["J_int"] for r in rs])
            Ls.append([r["path_length_m"] for r in rs])
            Gs.append([r["outcome"] == "goal_reached" for r in rs])
            dv += [float(r["max_dV_lin"]) for r in rs if math.isfinite(float(r["max_dV_lin"]))]
            first = first or rs
        J.append(Js)
        L.append(Ls)
        G.append(Gs)
    return {"J_int": np.array(J), "path_length_m": np.array(L), "goal": np.array(G),
            "max_dV_lin": max(dv), "first_curve": first}


def curve_summary(J_int: ArrayLike) -> dict[str, Any]:
    """How the curves ``(..., episodes)`` moved from the first episode to the last: the number
    of curves, how many ended below their first episode (``fell``) and above it (``rose``),
    the median relative change in % (``median_change_pct``) and the number of curves that never
    rose from one episode to the next by more than 0.5 % (``monotone``).

    >>> curve_summary([[10.0, 9.0, 8.5], [10.0, 11.0, 10.5]])["fell"]
    1
    """
    J = np.asarray(J_int, dtype=float)
    J = J.reshape(-1, J.shape[-1])
    ch = 100.0 * (J[:, -1] / J[:, 0] - 1.0)
    step = J[:, 1:] / J[:, :-1] - 1.0
    return {"curves": int(J.shape[0]), "fell": int(np.sum(ch < 0)), "rose": int(np.sum(ch > 0)),
            "median_change_pct": float(np.median(ch)),
            "monotone": int(np.sum(np.all(step <= 0.005, axis=1)))}


def learning_curves(
    worlds: tuple[int, ...] | list[int] = tuple(range(0, 30, 2)),
    episodes: int = 8,
    *,
    sensitivities: tuple[str, ...] = ("arc", "samples"),
    seed: int = 0,
    weights_path: str | None = None,
    time_limit_s: float | None = None,
) -> dict[str, Any]:
    """:func:`learning_curve` on several worlds of the ``random`` suite, per sensitivity mode.

    ``worlds`` are suite indices (default the 15 static ones of the first 30, seeds 1000 + i);
    each world starts from the same weights. Returns ``{"worlds": [...], "episodes": n,
    <mode>: {"J_int": (n_worlds, episodes), "path_length_m": ..., "goal": ...}}``.
    """
    from ftnav.experiments.random_worlds import random_world_dict
    from ftnav.experiments.suites import suite_worlds
    from ftnav.scenario import scenario_from_dict

    specs = suite_worlds("random", max(worlds) + 1)
    entries = []
    for w in worlds:
        d = random_world_dict(*specs[w].arg)
        if time_limit_s is not None:
            d["time_limit_s"] = float(time_limit_s)
        entries.append((specs[w].world_id, scenario_from_dict(d, specs[w].world_id), None))
    out: dict[str, Any] = {"worlds": [e[0] for e in entries], "episodes": episodes}
    for mode in sensitivities:
        m = _curve_matrix(entries, episodes, (seed,), weights_path, mode)
        out[mode] = {k: m[k][:, 0] for k in ("J_int", "path_length_m", "goal")}
    return out


def paper_learning_curves(
    episodes: int = 15,
    seeds: tuple[int, ...] | list[int] = (0,),
    *,
    scenarios: tuple[str, ...] | None = None,
    weights_path: str | None = None,
    sensitivity: str = "arc",
) -> dict[str, Any]:
    """Online learning over repeated episodes of the paper's scenarios, from the network as
    offline training left it (the paper's order: phase 1, then learning while driving).

    Each scenario and noise seed is one curve: ``episodes`` runs of the scenario with online
    learning, the weights carried from one episode to the next, starting every curve from the
    phase-1 weights beside ``weights_path`` (default: the packaged ``drnn_default_phase1.npz``)
    with the scenario's own gap parameters. Returns ``{"scenarios", "seeds", "episodes",
    "J_int", "path_length_m", "goal" (n_scenarios, n_seeds, episodes), "max_dV_lin",
    "summary": {scenario: curve_summary(...)}, "first_curve"}`` (the records of the first
    scenario's first seed, for :func:`save_neural_figures`).
    """
    from ftnav.experiments.suites import PAPER_SCENARIOS, gap_params
    from ftnav.scenario import load_scenario

    names = tuple(PAPER_SCENARIOS if scenarios is None else scenarios)
    entries = []
    for n in names:
        sc = load_scenario(n)
        entries.append((n, sc, gap_params(sc)))
    w = str(phase1_weights_path(weights_path))
    m = _curve_matrix(entries, episodes, tuple(int(s) for s in seeds), w, sensitivity)
    m.update(scenarios=list(names), seeds=[int(s) for s in seeds], episodes=episodes, weights=w,
             summary={n: curve_summary(m["J_int"][i]) for i, n in enumerate(names)})
    return m


def compare_on_paper(
    seeds: tuple[int, ...] | list[int] = (0, 1, 2, 3, 4),
    variants: tuple[str, ...] = ("gap", "neural", "neural_online", "neural_phase1_online"),
    *,
    scenarios: tuple[str, ...] | None = None,
    weights_path: str | None = None,
) -> list[dict[str, Any]]:
    """Path lengths on the paper's scenarios over several noise seeds, each navigator against
    ``gap`` on the same scenario and seed. One row per scenario and navigator: ``runs``,
    ``success``, ``collisions``, ``median_path_m`` (of its successful runs), and on the seeds
    both finished ``pairs``, ``median_diff_pct`` (``(L - L_gap) / L_gap``), ``shorter`` and
    ``longer`` (pairs)."""
    from ftnav.experiments.suites import PAPER_SCENARIOS, gap_params
    from ftnav.metrics import compute_metrics
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    names = tuple(PAPER_SCENARIOS if scenarios is None else scenarios)
    rows = []
    for n in names:
        sc = load_scenario(n)
        gp = gap_params(sc)
        recs = []
        for v in variants:
            for s in seeds:
                m = compute_metrics(run(sc, make_variant(v, gp, weights_path), seed=int(s), record_telemetry=False))
                m.update(world=n, seed=int(s), navigator=v)
                recs.append(m)
        for r in summarize_comparison(recs):
            ok = [float(m["path_length_m"]) for m in recs if m["navigator"] == r["navigator"] and m["success"]]
            rows.append({"scenario": n, "navigator": r["navigator"], "runs": r["runs"], "success": r["success"],
                         "collisions": r["collisions"], "median_path_m": float(np.median(ok)) if ok else math.nan,
                         "pairs": r["paired_runs"], "median_diff_pct": r["paired_median_diff_pct"],
                         "shorter": r["paired_shorter"], "longer": r["paired_longer"]})
    return rows


def save_neural_figures(curve: list[dict[str, Any]], out_dir: str | os.PathLike[str],
                        history: Any = None, curves: dict[str, Any] | None = None,
                        paper_curves: dict[str, Any] | None = None) -> list[Path]:
    """Write the learning curve, ``eta(k)`` vs bound (steps with an update) and ``V(k)`` of the
    last episode (the offline training curve when ``history`` is given, the multi-world curves of
    :func:`learning_curves` when ``curves`` is given, those of :func:`paper_learning_curves`
    as changes from episode 0 when ``paper_curves`` is given) into ``out_dir``; returns the
    paths."""
    from ftnav.viz.neural import save_learning_curve, save_online_figures, save_training_curve

    d = Path(out_dir)
    paths = [save_learning_curve([r["episode"] for r in curve], [r["J_int"] for r in curve],
                                 d / "neural_learning_curve.png", "J_int (m^2 s)")]
    tr = curve[-1]["trace"]
    upd = tr["online_update"] == 1.0  # eta of steps that changed the weights
    paths.append(save_online_figures(tr["t_s"], np.where(upd, tr["eta"], np.nan),
                                     np.where(upd, tr["eta_bound"], np.nan), tr["V"],
                                     d / "neural_online_eta_V.png"))
    if history is not None:
        paths.append(save_training_curve(history, d / "neural_training_curve.png"))
    if curves is not None:
        from ftnav.viz.neural import save_learning_curves

        modes = {m: v["J_int"] for m, v in curves.items() if isinstance(v, dict)}
        paths.append(save_learning_curves(
            modes, d / "neural_learning_curves.png",
            title=f"online learning, {len(curves['worlds'])} static random worlds"))
    if paper_curves is not None:
        from ftnav.viz.neural import save_relative_learning_curves

        J = paper_curves["J_int"]
        paths.append(save_relative_learning_curves(
            {n.replace("paper_", ""): J[i] for i, n in enumerate(paper_curves["scenarios"])},
            d / "neural_learning_curves_paper.png",
            title=f"online learning from the phase-1 weights, noise seeds {paper_curves['seeds']}"))
    return paths
