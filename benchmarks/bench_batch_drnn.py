"""``ftnav train drnn`` on the batched simulator: the two data-collecting phases timed against the
single-robot loop in the same process (issue #20 item 4).

``python benchmarks/bench_batch_drnn.py [--quick]``:

* **phase 1** (the gap navigator's data-set runs): :func:`generate_dataset` (loop) against
  :func:`generate_dataset_batched` (static worlds on the batched simulator with the batched gap
  kernel, the worlds with a moving obstacle, one in three, still on the loop); the data sets are
  checked equal.
* **phase 2** (online learning): :func:`online_phase` (sequential) against
  :func:`online_phase_batched` with rounds of ``B`` worlds (the physics, laser and guard batched;
  each robot's neural navigator and RTRL update stay in Python); outcomes are reported, not
  required equal (the averaged weights differ).

Worlds: the training worlds of seed 0, 24 for phase 1 and 12 for phase 2 with ``train drnn``'s
100 s runs (6 and 4 with 30 s runs with ``--quick``, where the worlds' generation, the same in
both modes, takes much of the time), B = 12 (4). Writes ``benchmarks/results/batch_drnn.json``
(``batch_drnn_quick.json``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.control.neural import load_network  # noqa: E402
from ftnav.experiments.drnn_batched import generate_dataset_batched, online_phase_batched  # noqa: E402
from ftnav.experiments.drnn_training import generate_dataset, online_phase  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="6 + 4 worlds, 30 s runs (about 1 min)")
    args = ap.parse_args()
    n1, n2, t_lim, b = (6, 4, 30.0, 4) if args.quick else (24, 12, 100.0, 12)
    generate_dataset_batched(2, seed=99, time_limit_s=1.0)  # compile / load the kernels
    online_phase_batched(load_network(), 2, seed=99, time_limit_s=1.0, round_size=2)
    t0 = time.perf_counter()
    a = generate_dataset(n1, seed=0, time_limit_s=t_lim)
    t_a = time.perf_counter() - t0
    t0 = time.perf_counter()
    c = generate_dataset_batched(n1, seed=0, time_limit_s=t_lim)
    t_c = time.perf_counter() - t0
    same = bool(np.array_equal(a.inputs, c.inputs) and np.array_equal(a.targets, c.targets)
                and a.params == c.params)
    seq, par = load_network(), load_network()
    t0 = time.perf_counter()
    rs = online_phase(seq, n2, seed=0, time_limit_s=t_lim)
    t_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    rp = online_phase_batched(par, n2, seed=0, time_limit_s=t_lim, round_size=b)
    t_p = time.perf_counter() - t0
    out = {
        "phase1": {"worlds": n1, "time_limit_s": t_lim, "loop_s": t_a, "batched_s": t_c, "speedup": t_a / t_c,
                   "rows": int(a.targets.shape[0]), "equal": same},
        "phase2": {"worlds": n2, "round_size": b, "time_limit_s": t_lim, "sequential_s": t_s, "batched_s": t_p,
                   "speedup": t_s / t_p, "outcomes_sequential": rs.outcomes, "outcomes_batched": rp.outcomes,
                   "updates_sequential": int(sum(rs.n_updates)), "updates_batched": int(sum(rp.n_updates)),
                   "max_weight_difference": float(np.max(np.abs(seq.get_params() - par.get_params())))},
    }
    rows = [["phase 1 (data set)", n1, f"{t_a:.1f}", f"{t_c:.1f}", f"{t_a / t_c:.2f}x", f"equal: {same}"],
            ["phase 2 (online)", n2, f"{t_s:.1f}", f"{t_p:.1f}", f"{t_s / t_p:.2f}x",
             f"goals {rs.outcomes.count('goal_reached')} / {rp.outcomes.count('goal_reached')}"]]
    print(markdown_table(rows, ["phase", "worlds", "loop s", "batched s", "speed-up", "check"]))
    path = write_result("batch_drnn_quick" if args.quick else "batch_drnn", {"machine": machine_info(), **out})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
