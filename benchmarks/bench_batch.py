"""Batch evaluation speed-up from 1 to 2 worker processes on this machine.

The same CPU-bound jobs (seeded random worlds x gap and DWA navigators) run with a pool of one
worker process and with a pool of two, each into a fresh results folder (so nothing is skipped as
already done); both pools start their processes the same way (spawn, import, numba cache load),
so the ratio is the scaling of the pool. The in-process run (``--workers 1``, no pool: what
``ftnav batch`` does with one worker) is reported beside them. Reports runs/s and the speed-up;
>= 1.8x is expected on 2 idle cores.

The machine's own ceiling is measured in the same run, around the batch: the same pools (spawn,
1 and 2 processes) on a pure CPU loop with no I/O and equal chunks, the best a pool can do here.
On this project's shared 2-vCPU machine that ceiling itself varies between runs (1.3x to 1.85x
was seen), so the batch's speed-up is reported with it and as a share of it.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.experiments.batch import make_jobs, parse_faults, run_batch  # noqa: E402
from ftnav.experiments.suites import suite_worlds  # noqa: E402


def _spin(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i % 7
    return s


def pool_ceiling(repeats: int = 2, n: int = 8_000_000, chunks: int = 8) -> list[float]:
    """1 -> 2 process speed-ups of an ideal CPU-bound pool job (spawned pools, equal chunks)."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    out = []
    for _ in range(repeats):
        walls = []
        for procs in (1, 2):
            t0 = time.perf_counter()
            with ctx.Pool(procs) as pool:
                pool.map(_spin, [n] * chunks)
            walls.append(time.perf_counter() - t0)
        out.append(walls[0] / walls[1])
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    worlds = suite_worlds("random", 6 if args.quick else 16)
    jobs = make_jobs(worlds, ["gap", "dwa"], [0], parse_faults("none"))
    # warm the numba cache in this process's children once
    tmp0 = Path(tempfile.mkdtemp())
    run_batch(jobs[:2], tmp0, workers=1, progress=False)
    rows, res = [], {}
    ceiling = pool_ceiling()
    for label, workers, in_process in (("in process", 1, True), ("1", 1, False), ("2", 2, False)):
        out = Path(tempfile.mkdtemp())
        t0 = time.perf_counter()
        recs = run_batch(jobs, out, workers=workers, progress=False, in_process=in_process)
        wall = time.perf_counter() - t0
        res[label] = {"wall_s": wall, "runs": len(recs), "runs_per_s": len(recs) / wall, "pool": not in_process,
                      "exceptions": sum(r["outcome"] == "exception" for r in recs)}
        shutil.rmtree(out, ignore_errors=True)
    speedup = res["1"]["wall_s"] / res["2"]["wall_s"]
    ceiling += pool_ceiling()
    ceiling_median = statistics.median(ceiling)
    for label in ("in process", "1", "2"):
        rows.append([label, res[label]["runs"], res[label]["wall_s"], res[label]["runs_per_s"],
                     res["1"]["wall_s"] / res[label]["wall_s"]])
    table = markdown_table(rows, ["workers", "runs", "wall (s)", "runs/s", "speed-up vs 1 worker process"])
    table += (f"\n\nmachine ceiling in the same run (ideal CPU loop, same pools, 4 samples around the batch): "
              f"median {ceiling_median:.2f}x (min {min(ceiling):.2f}, max {max(ceiling):.2f}); the batch's "
              f"{speedup:.2f}x is {speedup / ceiling_median:.0%} of it")
    write_result("batch", {"benchmark": "batch speed-up, pool of 1 -> 2 worker processes (random worlds, gap + dwa)",
                           "machine": machine_info(), "results": res, "speedup": speedup,
                           "machine_ceiling_speedups": ceiling, "machine_ceiling_median": ceiling_median,
                           "speedup_share_of_ceiling": speedup / ceiling_median, "table": table})
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
