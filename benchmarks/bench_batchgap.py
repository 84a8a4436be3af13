"""The batched gap navigator: decisions and whole runs per second against the scalar loop (issue #20.3).

``python benchmarks/bench_batchgap.py [--quick]``, one serial core (``parallel=False``), seeded random
worlds (density 0.12, 6 x 6 m), for two gap configurations: ``default`` (the footprint shield,
``follow``, back-out over the trail: the BARN / scale setting) and ``paper`` (``v_mps`` 0.1,
``brake_to_stop`` off: the DRNN's data-generation setting, :data:`DATA_GAP_PARAMS`).

* **decide**: the decision alone on the same observations, N robots driven on the batched
  simulator: one :meth:`BatchGap.decide` call against N :meth:`GapNavigator.step` calls (the
  observations built beforehand, outside the timing); both give the same commands (checked).
* **runs**: whole runs, :func:`ftnav.sim.loop.run` one after another (on the first ``n_single``
  worlds) against :func:`ftnav.sim.batch.run_batch` with the batched gap kernel, and (not with
  ``--quick``) ``run_batch(..., batched=False)`` (batched physics, one Python navigator per
  robot). Each mode's runs are checked against the single runs (outcome, time, path length).

N = 128 (32 with ``--quick``), ``time_limit_s`` 25 s (8 s). Writes
``benchmarks/results/batchgap.json`` (``batchgap_quick.json``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.control.batched_gap import GAP_MODES, BatchGap  # noqa: E402
from ftnav.control.gap import GapConfig, GapNavigator  # noqa: E402
from ftnav.experiments.random_worlds import random_world_dict  # noqa: E402
from ftnav.metrics import compute_metrics  # noqa: E402
from ftnav.scenario import Scenario, scenario_from_dict  # noqa: E402
from ftnav.sim.batch import BatchSimulator, run_batch  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

CONFIGS = {"default": {}, "paper": {"v_mps": 0.1, "brake_to_stop": False}}


def worlds(params: dict, n: int, time_limit_s: float) -> list[Scenario]:
    out = []
    for s in range(n):
        d = random_world_dict(1000 + s, 0.12, navigator="gap", time_limit_s=time_limit_s)
        d["navigator"]["params"] = dict(params)
        out.append(scenario_from_dict(d))
    return out


def summary(res) -> tuple[str, float, float]:
    m = compute_metrics(res)
    return res.outcome, float(m["time_s"]), float(m["path_length_m"])


def bench_decide(scs: list[Scenario], params: dict, n_steps: int) -> dict:
    """Seconds per step of N decisions: the batched kernel and the scalar navigators."""
    n = len(scs)
    sim = BatchSimulator(scs, parallel=False)
    sim.reset(list(range(n)))
    ctxs = [sim.context(i) for i in range(n)]
    cfg = GapConfig(**params)
    batch = BatchGap(cfg)
    batch.reset(ctxs)
    navs = [GapNavigator(cfg) for _ in range(n)]
    for nav, ctx in zip(navs, ctxs, strict=True):
        nav.reset(ctx, np.random.default_rng(0))
    t_b = t_s = 0.0
    same = True
    steps = 0
    running = np.ones(n, dtype=bool)
    for _ in range(n_steps):
        idx = np.flatnonzero(running).tolist()
        obs = [sim.observation(i) for i in idx]
        t0 = time.perf_counter()
        v, w, mode = batch.decide(sim, running)
        t_b += time.perf_counter() - t0
        t0 = time.perf_counter()
        cmds = [navs[i].step(o) for i, o in zip(idx, obs, strict=True)]
        t_s += time.perf_counter() - t0
        same = same and all((v[i], w[i], GAP_MODES[mode[i]]) == (c.v_mps, c.w_radps, c.mode)
                            for i, c in zip(idx, cmds, strict=True))
        sim.step(v, w, running)
        running &= ~sim.done
        steps += 1
        if not running.any():
            break
    return {"robots": n, "steps": steps, "batched_ms_per_step": 1e3 * t_b / steps,
            "scalar_ms_per_step": 1e3 * t_s / steps, "speedup": t_s / t_b, "equal": bool(same)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="32 worlds, 8 s runs, 4 single runs, 40 decision steps, no batched-physics mode (< 1 min)")
    args = ap.parse_args()
    n, t_lim, n_single, n_dec = (32, 8.0, 4, 40) if args.quick else (128, 25.0, 16, 150)
    seeds = list(range(n))
    rows, out = [], {}
    for name, params in CONFIGS.items():
        scs = worlds(params, n, t_lim)
        run_batch(scs[:2], seeds[:2], navigator="gap", parallel=False)  # compile / load the kernels
        run(scs[0], seed=0, record_telemetry=False)
        dec = bench_decide(scs, params, n_dec)
        t0 = time.perf_counter()
        single = [run(sc, seed=s, record_telemetry=False) for sc, s in zip(scs[:n_single], seeds, strict=False)]
        t_single = time.perf_counter() - t0
        t0 = time.perf_counter()
        fast = run_batch(scs, seeds, navigator="gap", parallel=False)
        t_fast = time.perf_counter() - t0
        same = [summary(r) for r in fast[:n_single]] == [summary(r) for r in single]
        t_phys = math.nan
        if not args.quick:
            t0 = time.perf_counter()
            phys = run_batch(scs, seeds, navigator="gap", parallel=False, batched=False)
            t_phys = time.perf_counter() - t0
            same = same and [summary(r) for r in fast] == [summary(r) for r in phys]
        outcomes: dict[str, int] = {}
        for r in fast:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        rs, rp, rf = n_single / t_single, n / t_phys, n / t_fast
        out[name] = {"params": params, "n": n, "n_single": n_single, "time_limit_s": t_lim, "decide": dec,
                     "single_runs_per_s": rs, "batched_physics_runs_per_s": rp if math.isfinite(rp) else None,
                     "batched_runs_per_s": rf, "speedup_batched": rf / rs,
                     "speedup_batched_physics": rp / rs if math.isfinite(rp) else None, "equal_to_single": same,
                     "outcomes": outcomes}
        rows.append([name, n, f"{dec['scalar_ms_per_step']:.1f}", f"{dec['batched_ms_per_step']:.2f}",
                     f"{dec['speedup']:.1f}x", f"{rs:.2f}", f"{rp:.2f}", f"{rf:.2f}", f"{rf / rs:.1f}x",
                     same and dec["equal"]])
        print(f"{name}: decide {dec['scalar_ms_per_step']:.1f} ms scalar vs {dec['batched_ms_per_step']:.2f} ms "
              f"batched per step of {n} robots ({dec['speedup']:.1f}x, equal {dec['equal']}); runs: single {rs:.2f}/s, "
              f"batched physics {rp:.2f}/s, batched {rf:.2f}/s ({rf / rs:.1f}x), equal: {same}, {outcomes}",
              flush=True)
    print(markdown_table(rows, ["config", "robots", "scalar decide ms/step", "batched decide ms/step",
                                "decide speed-up", "single runs/s", "batched physics runs/s", "batched runs/s",
                                "run speed-up", "equal"]))
    path = write_result("batchgap_quick" if args.quick else "batchgap", {"machine": machine_info(), **out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
