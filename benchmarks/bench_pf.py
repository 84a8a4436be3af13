"""Particle-filter benchmark: likelihood-field update, 500 to 20,000 particles, 60 beams.

    python benchmarks/bench_pf.py [--quick]

Map: the 512x512 "rooms" map of bench_raycast (0.05 m); scans simulated with ftnav's grid ray
caster from a true pose, 360 beams of which the filter uses 60. Timed: ``ParticleFilter.update``
(beam selection, numba ``prange`` scoring, normalisation, N_eff, low-variance resampling when
due) and ``predict`` (odometry motion model), with the serial kernel (1 thread) and the ``prange``
kernel on 2 numba threads; JIT warm-up reported
separately. Correctness in the same run: the numba scores equal the numpy reference. No peer:
no pip-installable particle filter with a likelihood-field model was found to compare against
(AMCL is ROS C++, not on PyPI). Writes benchmarks/results/pf.json and prints a markdown table.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, time_call, write_result  # noqa: E402
from bench_raycast import make_map  # noqa: E402

from ftnav.perception.particle_filter import (  # noqa: E402
    ParticleFilter,
    ParticleFilterConfig,
    score_particles,
    score_particles_reference,
)
from ftnav.sensors.raycast_grid import GridRayCaster  # noqa: E402
from ftnav.world.grid import Grid  # noqa: E402

RES = 0.05


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    occ = make_map("rooms", rng)
    grid = Grid(occ, RES)
    ang = -np.pi + np.arange(360) * (2 * np.pi / 360)
    laser = GridRayCaster(grid, ang, 10.0)
    free = np.argwhere(~occ)
    c = free[len(free) // 3]
    true = np.array([(c[1] + 0.5) * RES, (c[0] + 0.5) * RES, 0.4])
    scan = laser.scan(true)
    repeat = 5 if a.quick else 20

    t0 = time.perf_counter()
    warm = ParticleFilter(ParticleFilterConfig(n_particles=10), np.random.default_rng(0))
    warm.set_map(grid)
    warm.reset(true, [0.1, 0.1, 0.1])
    warm.predict(true, true + 0.01)
    warm.update(scan, ang, 0.0, 10.0)
    warmup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm.set_map(grid)
    warm.update(scan, ang, 0.0, 10.0)
    set_map_s = time.perf_counter() - t0

    # correctness of the kernel
    pf = ParticleFilter(ParticleFilterConfig(n_particles=2000), np.random.default_rng(1))
    pf.set_map(grid)
    pf.reset(true, [0.3, 0.3, 0.2])
    r, aa = pf.select_beams(scan, ang, 10.0)
    field, far = pf._field_for(10.0)
    got = score_particles(pf.particles_, r, aa, 0.0, field, far, RES, (0.0, 0.0))
    ref = score_particles_reference(pf.particles_, r, aa, 0.0, field, far, RES, (0.0, 0.0))
    err = float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))

    sizes = [500, 1000, 2000, 5000, 10000, 20000]
    threads = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    rows, out = [], {}
    for n in sizes:
        out[n] = {}
        for nt in threads:
            numba.set_num_threads(nt)
            cfg = ParticleFilterConfig(n_particles=n, parallel=nt > 1)
            pf = ParticleFilter(cfg, np.random.default_rng(2))
            pf.set_map(grid)
            pf.reset(true, [0.3, 0.3, 0.2])
            pf.update(scan, ang, 0.0, 10.0)
            tu = np.array(time_call(lambda pf=pf: pf.update(scan, ang, 0.0, 10.0), repeat))
            tp = np.array(time_call(lambda pf=pf: pf.predict(true, true + [0.05, 0.0, 0.02]),
                                    repeat))
            ups = 1.0 / float(np.median(tu))
            out[n][nt] = {"update_ms_median": float(np.median(tu)) * 1e3,
                          "update_ms_minmax": [float(tu.min()) * 1e3, float(tu.max()) * 1e3],
                          "updates_per_s": ups,
                          "predict_ms_median": float(np.median(tp)) * 1e3}
            rows.append([n, nt, float(np.median(tu)) * 1e3, ups, float(np.median(tp)) * 1e3])
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    res = {"machine": machine_info(), "jit_warmup_s": warmup_s, "set_map_plus_update_s": set_map_s,
           "beams_used": 60, "map": "rooms 512x512 @ 0.05 m", "max_rel_err_vs_reference": err,
           "sizes": {str(k): {str(t): v for t, v in d.items()} for k, d in out.items()}}
    note = (f"JIT warm-up {warmup_s:.2f} s, set_map (EDT 512x512) + one update "
            f"{set_map_s * 1e3:.1f} ms (both excluded); scores vs numpy reference: max rel err "
            f"{err:.1e}; no peer")
    table = markdown_table(rows, ["particles", "threads", "update ms", "updates/s", "predict ms"])
    res["benchmark"] = "particle filter likelihood-field update, 60 beams. " + note
    res["table"] = table
    path = write_result("pf", res)
    print(note)
    print(table)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
