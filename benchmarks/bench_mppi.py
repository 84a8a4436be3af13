"""MPPI benchmark: control cycles per second at Nav2's default sizes, ftnav against pytorch-mppi.

    python benchmarks/bench_mppi.py [--quick]

One scene for both: an 8 m x 8 m local cost map (0.05 m cells) of 60 random discs inflated as
Nav2 does (inscribed radius of the footprint, inflation radius 0.55 m, cost scaling 10), the
Jackal's polygon footprint (issue 16), a straight plan through the clutter, three predicted
moving obstacles over the horizon, the robot at 0.4 m/s.

* **ftnav**: :class:`ftnav.control.mppi.MPPIController` at Nav2's defaults (batch 2000 x 56 steps
  of 0.05 s, one iteration, temperature 0.3, gamma 0.015, std 0.2 / 0.4) with every critic on
  (constraint, cost with the footprint check, goal, goal angle, path align / follow / angle,
  prefer forward, predicted obstacles); numba threads 1 and 2. One cycle = one ``compute()``
  (noise, rollout, scoring, softmax update, warm-start shift).
* **pytorch-mppi** (``pytorch_mppi.MPPI``, torch on CPU, torch threads 1 and 2): the same batch,
  horizon, temperature and noise, the same diff-drive model and control box, and a running cost
  with the same ingredients vectorised in torch: centre-cell cost of the cost map (collision for
  lethal and inscribed), distance to the goal, distance to the nearest plan point, backward
  motion and overlap with the predicted discs (bounding circle). It has no footprint check and
  no acceleration limits, so it does less work per sample than ftnav.

Each configuration runs ``warmup`` cycles, then ``repeat`` cycles timed one by one; the median
cycle time gives cycles/s; the median process CPU time per cycle and the fastest cycle are kept
too, since on a shared machine wall time includes waiting for a core. Writes
benchmarks/results/mppi.json and prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.control.mppi import MPPIController, MPPIControllerConfig  # noqa: E402
from ftnav.planning.layers import footprint_radii, inflation_costs  # noqa: E402
from ftnav.world.grid import Grid  # noqa: E402

JACKAL = np.array([
    [0.21, -0.155], [0.21, -0.1678], [0.229, -0.1678], [0.229, -0.2078], [0.033, -0.2078],
    [0.033, -0.155], [-0.033, -0.155], [-0.033, -0.2078], [-0.229, -0.2078], [-0.229, -0.1678],
    [-0.21, -0.1678], [-0.21, 0.1678], [-0.229, 0.1678], [-0.229, 0.2078], [-0.033, 0.2078],
    [-0.033, 0.155], [0.033, 0.155], [0.033, 0.2078], [0.229, 0.2078], [0.229, 0.1678],
    [0.21, 0.1678], [0.21, 0.155]])


class _Jackal:
    points_m = JACKAL
    wheel_base_m = 0.37
    v_wheel_max_mps = 2.0


def scene(seed: int):
    rng = np.random.default_rng(seed)
    res, n = 0.05, 160
    origin = (-4.0, -4.0)
    iy, ix = np.mgrid[0:n, 0:n]
    xc, yc = origin[0] + (ix + 0.5) * res, origin[1] + (iy + 0.5) * res
    lethal = np.zeros((n, n), bool)
    for _ in range(60):
        cx, cy = rng.uniform(-4, 4, 2)
        if np.hypot(cx, cy) < 0.8:
            continue
        lethal |= np.hypot(xc - cx, yc - cy) <= rng.uniform(0.05, 0.2)
    r_in, _ = footprint_radii(JACKAL)
    costs = inflation_costs(lethal, res, r_in, 0.55, 10.0)
    grid = Grid(costs, res, origin)
    path = np.column_stack([np.linspace(0, 3.5, 71), np.linspace(0, 1.0, 71)])
    t = 0.05 * np.arange(1, 57)
    obs = np.stack([np.column_stack([1.5 + 0.0 * t, -1.5 + 0.5 * t, np.full(56, 0.3)]),
                    np.column_stack([2.5 - 0.4 * t, 1.0 + 0.0 * t, np.full(56, 0.25)]),
                    np.column_stack([0.5 + 0.3 * t, 2.0 - 0.3 * t, np.full(56, 0.2)])], axis=1)
    return grid, path, obs


def bench_ftnav(threads: int, grid, path, obs, warmup: int, repeat: int, seed: int) -> dict:
    import numba

    numba.set_num_threads(threads)
    ctl = MPPIController(MPPIControllerConfig(), _Jackal())
    ctl.reset(np.random.default_rng(seed))
    ctl.set_plan(path)
    pose, vel = np.zeros(3), np.array([0.4, 0.0])
    times, cpu = [], []
    for i in range(warmup + repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        ctl.compute(pose, vel, grid, obs)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
        if i >= warmup:
            times.append(dt)
            cpu.append(dc)
    med = statistics.median(times)
    return {"impl": "ftnav", "threads": threads, "median_cycle_s": med, "cycles_per_s": 1.0 / med,
            "min_cycle_s": min(times), "median_cpu_s": statistics.median(cpu), "repeat": repeat,
            "collide_fraction": ctl.info_["collide_fraction"]}


def bench_torch(threads: int, grid, path, obs, warmup: int, repeat: int, seed: int) -> dict:
    import torch
    from pytorch_mppi import MPPI

    torch.set_num_threads(threads)
    torch.manual_seed(seed)
    dt = 0.05
    cm = torch.tensor(grid.data.astype(np.float32))
    H, W = cm.shape
    ox, oy = grid.origin_xy_m
    res = grid.resolution_m
    goal = torch.tensor(path[-1], dtype=torch.float32)
    p = torch.tensor(path, dtype=torch.float32)
    ob = torch.tensor(obs, dtype=torch.float32)
    r_circ = float(np.max(np.hypot(*JACKAL.T)))
    state_t = {"t": 0}

    def dynamics(s, u):
        v = torch.clamp(u[:, 0], -0.35, 0.5)
        w = torch.clamp(u[:, 1], -1.9, 1.9)
        th = s[:, 2]
        return torch.stack([s[:, 0] + v * torch.cos(th) * dt, s[:, 1] + v * torch.sin(th) * dt,
                            th + w * dt], dim=1)

    def running_cost(s, u):
        t = min(state_t["t"], ob.shape[0] - 1)
        state_t["t"] += 1
        ix = ((s[:, 0] - ox) / res).long().clamp(0, W - 1)
        iy = ((s[:, 1] - oy) / res).long().clamp(0, H - 1)
        c = cm[iy, ix]
        cost = 3.81 / 254 * c + 1e6 * (c >= 253).float()
        cost = cost + 5.0 * torch.linalg.norm(s[:, :2] - goal, dim=1) / 56
        cost = cost + 14.0 * torch.cdist(s[:, :2], p).min(dim=1).values / 56
        cost = cost + 5.0 * torch.clamp(-u[:, 0], min=0) * dt
        d = torch.cdist(s[:, :2], ob[t, :, :2]) - ob[t, :, 2] - r_circ
        return cost + 1e6 * (d.min(dim=1).values <= 0).float()

    ctl = MPPI(dynamics, running_cost, 3, torch.diag(torch.tensor([0.2**2, 0.4**2])), num_samples=2000,
               horizon=56, lambda_=0.3, u_min=torch.tensor([-0.35, -1.9]), u_max=torch.tensor([0.5, 1.9]),
               device="cpu")
    x0 = torch.zeros(3)
    times, cpu = [], []
    with torch.no_grad():
        for i in range(warmup + repeat):
            state_t["t"] = 0
            t0, c0 = time.perf_counter(), time.process_time()
            ctl.command(x0)
            el, dc = time.perf_counter() - t0, time.process_time() - c0
            if i >= warmup:
                times.append(el)
                cpu.append(dc)
    med = statistics.median(times)
    return {"impl": "pytorch-mppi", "threads": threads, "median_cycle_s": med, "cycles_per_s": 1.0 / med,
            "min_cycle_s": min(times), "median_cpu_s": statistics.median(cpu), "repeat": repeat,
            "torch": torch.__version__}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    warmup, repeat = (2, 8) if a.quick else (5, 30)
    grid, path, obs = scene(a.seed)
    rows = []
    t0 = time.perf_counter()
    bench_ftnav(1, grid, path, obs, 1, 1, a.seed)  # compile / load the numba cache
    compile_s = time.perf_counter() - t0
    torch_error = None
    for threads in (1, 2):
        rows.append(bench_ftnav(threads, grid, path, obs, warmup, repeat, a.seed))
        try:
            rows.append(bench_torch(threads, grid, path, obs, warmup, repeat, a.seed))
        except ImportError as e:  # torch or pytorch-mppi missing
            torch_error = str(e)
    by = {(r["impl"], r["threads"]): r for r in rows}
    ratios = {f"ftnav_over_pytorch_mppi_{t}_threads":
              by[("ftnav", t)]["cycles_per_s"] / by[("pytorch-mppi", t)]["cycles_per_s"]
              for t in (1, 2) if ("pytorch-mppi", t) in by}
    payload = {"benchmark": "mppi", "quick": a.quick, "machine": machine_info(),
               "config": {"batch_size": 2000, "time_steps": 56, "model_dt_s": 0.05, "iteration_count": 1,
                          "critics": "all", "footprint": "jackal polygon (22 vertices)", "costmap_cells": [160, 160],
                          "predicted_obstacles": 3},
               "first_call_s": compile_s, "rows": rows, "ratios": ratios, "torch_error": torch_error,
               "target_cycles_per_s_one_core": 50.0,
               "load_average_1min_end": os.getloadavg()[0]}
    path_out = write_result("mppi", payload)
    print(markdown_table([[r["impl"], r["threads"], r["median_cycle_s"] * 1e3, r["cycles_per_s"],
                           r["median_cpu_s"] * 1e3, r["min_cycle_s"] * 1e3] for r in rows],
                         ["implementation", "threads", "median cycle (ms)", "cycles/s", "median CPU (ms)",
                          "fastest cycle (ms)"]))
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for k, v in ratios.items():
        print(f"{k}: {v:.3g}")
    if torch_error:
        print("pytorch-mppi not run:", torch_error)
    print("wrote", path_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
