"""Streaming overhead of ``--live`` at ``--rate 0``: control steps per second with and without it.

    python benchmarks/bench_live.py [--quick]

Per scenario (``default``: gap navigator, 200-beam laser; ``thesis_static_fault``: the planned
navigator with mapping, A* and the diagnoser) and in one process, interleaved: ``run()``
without a hook; with a :class:`ftnav.io.live.LiveStream` (``rate=0``) and no client (every
message is still built and CDR-encoded, the SDK drops it); and with one local client
subscribed to every channel and reading all of it (the small Python client of
``tests/io/test_live.py`` on a thread of this process, so it competes for the same cores and
the GIL, a pessimistic case). Correctness in the same run: the logs with and without streaming
are identical. Writes ``benchmarks/results/live.json`` and prints a markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "io"))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.io.live import LiveStream  # noqa: E402
from ftnav.scenario import load_scenario  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


def _same(a: Any, b: Any) -> bool:
    return a.log.arrays.keys() == b.log.arrays.keys() and all(
        np.array_equal(v, b.log.arrays[k], equal_nan=v.dtype.kind == "f") for k, v in a.log.arrays.items()
    )


def _timed(sc: Any, mode: str) -> tuple[float, int, Any, int]:
    stream = None
    reader = None
    if mode != "off":
        stream = LiveStream(port=0, rate=0.0, wait_for_client_s=0 if mode == "no client" else 30,
                            handle_sigint=False)
        stream.prepare(sc)
    if mode == "1 client":
        from test_live import FoxgloveSession

        sess = FoxgloveSession(stream.port)  # type: ignore[union-attr]

        def drain() -> None:
            try:
                sess.pump(lambda: False, timeout_s=600)
            except (ConnectionError, OSError, TimeoutError):
                pass

        reader = threading.Thread(target=drain, daemon=True)
        reader.start()
    t0 = time.perf_counter()
    res = run(sc, seed=0, on_step=stream)
    dt = time.perf_counter() - t0
    n_msgs = stream.n_messages if stream is not None else 0
    if stream is not None:
        stream.close()
    if reader is not None:
        reader.join(timeout=30)
    return dt, res.log.n_steps, res, n_msgs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, shortened runs (under a minute)")
    a = ap.parse_args()
    repeat = 1 if a.quick else 3
    scenarios = {"default": None, "thesis_static_fault": 30.0 if a.quick else None}
    modes = ["off", "no client", "1 client"]
    rows, out = [], {"machine": machine_info(), "quick": a.quick, "repeat": repeat, "scenarios": {}}
    for name, limit in scenarios.items():
        sc = load_scenario(name)
        if limit is not None:
            sc = sc.with_overrides(time_limit_s=limit)
        _timed(sc, "off")  # JIT / cache warm-up, not timed
        times: dict[str, list[float]] = {m: [] for m in modes}
        steps, ref, same, msgs = 0, None, True, 0
        for _ in range(repeat):
            for m in modes:
                dt, steps, res, n = _timed(sc, m)
                times[m].append(dt)
                msgs = max(msgs, n)
                if ref is None:
                    ref = res
                same = same and _same(ref, res)
        rate = {m: steps / statistics.median(v) for m, v in times.items()}
        out["scenarios"][name] = {"steps": steps, "messages_per_run": msgs, "identical_logs": same,
                                  "steps_per_s": rate, "times_s": times}
        rows.append([name, steps, msgs, rate["off"], rate["no client"], rate["1 client"],
                     rate["no client"] / rate["off"], rate["1 client"] / rate["off"], same])
    print(markdown_table(rows, ["scenario", "steps", "messages", "steps/s off", "steps/s live, no client",
                                "steps/s live, 1 client", "ratio no client", "ratio 1 client", "identical logs"]))
    print(f"wrote {write_result('live', out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
