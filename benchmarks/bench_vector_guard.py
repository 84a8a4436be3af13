"""The vector env's sensor-fault guard (``NavigateVectorEnv(sensor_guard=True)``): its memory
against the batched simulator's, and its CPU cost per step.

* memory: the bytes of every array the guard (``BatchSensorGuard``) and the batched simulator
  (``BatchSimulator``) hold, for ``default`` with a 360-beam laser at 256 and 4096 robots;
* CPU: ``time.process_time`` per ``step`` of 256 envs on ``default`` (200 beams), guard off and
  on, the same seeded random actions, median of ``--repeat`` runs of 59 steps (after one
  warm-up step).

Writes ``benchmarks/results/vector_guard.json``. Run from the repository root::

    PYTHONPATH=$PWD/src python benchmarks/bench_vector_guard.py
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, write_result  # noqa: E402


def array_bytes(obj: Any) -> int:
    """Bytes of the numpy arrays among ``obj``'s attributes (and one level of their attributes)."""
    total = 0
    for v in vars(obj).values():
        if isinstance(v, np.ndarray):
            total += v.nbytes
        elif hasattr(v, "__dict__") and not isinstance(v, type):
            total += sum(a.nbytes for a in vars(v).values() if isinstance(a, np.ndarray))
    return total


def memory_rows(sizes: tuple[int, ...]) -> list[dict[str, Any]]:
    from ftnav.gym_vector import guard_history_bytes
    from ftnav.scenario import load_scenario, scenario_from_dict
    from ftnav.sim.batch import BatchSimulator
    from ftnav.sim.batch_guard import BatchSensorGuard

    m = load_scenario("default").model.model_dump()
    m["sensors"]["laser"]["n_beams"] = 360
    sc = scenario_from_dict(m, "default_360_beams")
    rows = []
    for n in sizes:
        guard = array_bytes(BatchSensorGuard([sc] * n))
        sim = array_bytes(BatchSimulator(sc, n=n))
        rows.append({"robots": n, "beams": 360, "guard_mb": round(guard / 1e6, 1), "simulator_mb": round(sim / 1e6, 1),
                     "guard_history_bytes_formula_mb": round(guard_history_bytes(n, 360) / 1e6, 1),
                     "guard_bytes_per_robot_beam": round(guard / (n * 360), 1)})
    return rows


def cpu_ms_per_step(n: int, repeat: int) -> dict[str, Any]:
    from ftnav.gym_vector import NavigateVectorEnv
    from ftnav.scenario import load_scenario

    sc = load_scenario("default").with_overrides(time_limit_s=2.5)
    res: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(repeat):
        for guard in (False, True):
            env = NavigateVectorEnv(n, sc, sensor_guard=guard, parallel=False)
            env.reset(seed=0)
            acts = np.random.default_rng(0).uniform(-1, 1, (60, n, 2)).astype(np.float32)
            acts[..., 0] = np.abs(acts[..., 0])
            env.step(acts[0])
            t0 = time.process_time()
            for a in acts[1:]:
                env.step(a)
            res[guard].append((time.process_time() - t0) / 59 * 1e3)
    return {"envs": n, "beams": sc.laser.n_beams, "repeat": repeat,
            "cpu_ms_per_step_off": [round(x, 3) for x in res[False]],
            "cpu_ms_per_step_on": [round(x, 3) for x in res[True]],
            "median_off_ms": round(float(np.median(res[False])), 3),
            "median_on_ms": round(float(np.median(res[True])), 3)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="memory at 256 robots only, one CPU run")
    args = ap.parse_args()
    sizes = (256,) if args.quick else (256, 4096)
    mem = memory_rows(sizes)
    cpu = cpu_ms_per_step(256, 1 if args.quick else args.repeat)
    for r in mem:
        print(f"{r['robots']} robots x {r['beams']} beams: guard {r['guard_mb']} MB, simulator {r['simulator_mb']} MB")
    print(f"256 envs x {cpu['beams']} beams, CPU per step: off {cpu['median_off_ms']} ms, on {cpu['median_on_ms']} ms")
    name = "vector_guard_quick" if args.quick else "vector_guard"
    write_result(name, {"benchmark": "vector env sensor guard: memory and CPU", "machine": machine_info(),
                        "command": " ".join(["benchmarks/bench_vector_guard.py", *sys.argv[1:]]),
                        "memory": mem, "cpu": cpu})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
