"""Batched navigators: runs per second, single loop against the batched simulator (issue #20.3).

``python benchmarks/bench_batchnav.py [--quick]``: N seeded random worlds (density 0.12, 6 x 6 m,
``time_limit_s`` 25 s, 8 s with ``--quick``), one run each, for ``goto`` and ``dwa`` (``predict_obstacles: false``,
the part of DWA with a batched kernel):

* **single**: :func:`ftnav.sim.loop.run` one run after another (on the first ``n_single``
  worlds; runs/s over those);
* **batched physics**: :func:`ftnav.sim.batch.run_batch` with ``batched=False`` (the batched
  simulator, one Python navigator per robot; not with ``--quick``);
* **batched**: :func:`ftnav.sim.batch.run_batch` (the batched simulator and the batched
  navigator kernel, :mod:`ftnav.control.batched`).

Each mode's runs are checked against the single runs (outcome, final time, path length equal).
N = 256 (64 with ``--quick``), one serial core (``parallel=False``). Writes
``benchmarks/results/batchnav.json`` (``batchnav_quick.json`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.experiments.random_worlds import random_world_dict  # noqa: E402
from ftnav.metrics import compute_metrics  # noqa: E402
from ftnav.scenario import Scenario, scenario_from_dict  # noqa: E402
from ftnav.sim.batch import run_batch  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402

PARAMS = {"goto": {}, "dwa": {"predict_obstacles": False}}


def worlds(nav: str, n: int, time_limit_s: float) -> list[Scenario]:
    out = []
    for s in range(n):
        d = random_world_dict(1000 + s, 0.12, navigator=nav, time_limit_s=time_limit_s)
        d["navigator"]["params"] = dict(PARAMS[nav])
        out.append(scenario_from_dict(d))
    return out


def summary(res) -> tuple[str, float, float]:
    m = compute_metrics(res)
    return res.outcome, float(m["time_s"]), float(m["path_length_m"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="64 worlds, 8 s runs, 8 single runs, no batched-physics mode (< 1 min)")
    args = ap.parse_args()
    n, t_lim, n_single = (64, 8.0, 8) if args.quick else (256, 25.0, 32)
    seeds = list(range(n))
    rows, out = [], {}
    for nav in ("goto", "dwa"):
        scs = worlds(nav, n, t_lim)
        run_batch(scs[:2], seeds[:2], navigator=nav, parallel=False)  # compile / load the kernels
        run(scs[0], seed=0, record_telemetry=False)
        t0 = time.perf_counter()
        single = [run(sc, seed=s, record_telemetry=False) for sc, s in zip(scs[:n_single], seeds, strict=False)]
        t_single = time.perf_counter() - t0
        t0 = time.perf_counter()
        fast = run_batch(scs, seeds, navigator=nav, parallel=False)
        t_fast = time.perf_counter() - t0
        ref = [summary(r) for r in single]
        same = [summary(r) for r in fast[:n_single]] == ref
        t_phys = math.nan
        if not args.quick:
            run_batch(scs[:2], seeds[:2], navigator=nav, parallel=False, batched=False)
            t0 = time.perf_counter()
            phys = run_batch(scs, seeds, navigator=nav, parallel=False, batched=False)
            t_phys = time.perf_counter() - t0
            same = same and [summary(r) for r in fast] == [summary(r) for r in phys]
        outcomes: dict[str, int] = {}
        for r in fast:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        rs, rp, rf = n_single / t_single, n / t_phys, n / t_fast
        out[nav] = {"n": n, "n_single": n_single, "time_limit_s": t_lim, "single_runs_per_s": rs,
                    "batched_physics_runs_per_s": rp if math.isfinite(rp) else None, "batched_runs_per_s": rf,
                    "speedup_batched": rf / rs, "speedup_batched_physics": rp / rs if math.isfinite(rp) else None,
                    "equal_to_single": same, "outcomes": outcomes}
        rows.append([nav, n, f"{rs:.2f}", f"{rp:.2f}", f"{rf:.2f}", f"{rf / rs:.1f}x", same])
        print(f"{nav}: single {rs:.2f} runs/s ({n_single} runs, {t_single:.1f} s), batched physics {rp:.2f} runs/s, "
              f"batched {rf:.2f} runs/s ({n} runs, {t_fast:.1f} s), {rf / rs:.1f}x, equal: {same}, {outcomes}",
              flush=True)
    print(markdown_table(rows, ["navigator", "worlds", "single runs/s", "batched physics runs/s", "batched runs/s",
                                "speed-up", "equal"]))
    path = write_result("batchnav_quick" if args.quick else "batchnav", {"machine": machine_info(), **out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
