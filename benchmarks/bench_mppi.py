"""MPPI benchmark: control cycles per second on one core at Nav2's default sizes, ftnav against
pytorch-mppi in the same run.

    python benchmarks/bench_mppi.py [--quick] [--seed N]

The process pins itself to one CPU (``os.sched_setaffinity``, where the OS has it) and runs
numba and torch with one thread each (``NUMBA_NUM_THREADS=1`` is set before numba loads;
``torch.set_num_threads(1)``), so "cycles/s" means on one core.

Scenes (8 m x 8 m local cost map of 0.05 m cells, inflated as Nav2 does: inscribed radius of the
Jackal's polygon footprint, inflation radius 0.55 m, cost scaling 10; three predicted moving
obstacles over the horizon; the robot at 0.4 m/s):

* ``open``: 60 random discs, none within 0.8 m of the robot, a straight plan through them. The
  trajectories stay clear of inflated cells, so the cost critic never needs the footprint.
* ``corridor``: a straight corridor 0.6 m wide (walls at |y| >= 0.3 m, the Jackal is 0.416 m
  wide): every scored pose has a centre cost above the possible-collision cost, so the cost
  critic runs the exact polygon-on-grid test at every pose (the worst case for it).

* **ftnav**: :class:`ftnav.control.mppi.MPPIController` at Nav2's defaults (batch 2000 x 56 steps
  of 0.05 s, one iteration, temperature 0.3, gamma 0.015, std 0.2 / 0.4) with every critic on
  (constraint, cost with the footprint check, goal, goal angle, path align / follow / angle,
  prefer forward, predicted obstacles; the goal, goal-angle and path-angle critics are gated by
  Nav2's distance and angle thresholds, as in Nav2). One cycle = one ``compute()``: noise, rollout,
  scoring, softmax update, warm-start shift.
* **pytorch-mppi** (``pytorch_mppi.MPPI``, torch on CPU, on the ``open`` scene): the same batch,
  horizon, temperature and noise, the same diff-drive model and control box, and a running cost
  with the same ingredients vectorised in torch: centre-cell cost of the cost map (collision for
  lethal and inscribed), distance to the goal, distance to the nearest plan point, backward
  motion and overlap with the predicted discs (bounding circle). It has no footprint check and
  no acceleration limits, so it does less work per sample than ftnav.

Each configuration is timed in ``rounds`` rounds of ``repeat`` cycles (after ``warmup`` cycles),
the rounds of the configurations interleaved so that all see the same machine load. Per cycle
the wall time (``perf_counter``) and the process CPU time (``process_time``) are recorded; the
tables give medians over all cycles and the spread of the rounds' medians. On a shared machine
wall time includes waiting for the core; CPU time is what one cycle costs. Writes
benchmarks/results/mppi.json and prints markdown tables.
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ["NUMBA_NUM_THREADS"] = "1"  # before numba is imported (one core)

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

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


_RES_M, _N_CELLS, _ORIGIN = 0.05, 160, (-4.0, -4.0)


def _cell_centres() -> tuple[np.ndarray, np.ndarray]:
    iy, ix = np.mgrid[0:_N_CELLS, 0:_N_CELLS]
    return _ORIGIN[0] + (ix + 0.5) * _RES_M, _ORIGIN[1] + (iy + 0.5) * _RES_M


def _grid(lethal: np.ndarray) -> Grid:
    r_in, _ = footprint_radii(JACKAL)
    return Grid(inflation_costs(lethal, _RES_M, r_in, 0.55, 10.0), _RES_M, _ORIGIN)


def _obstacles() -> np.ndarray:
    """Three predicted discs ``(56, 3, 3)`` ``[x, y, r]`` over the horizon."""
    t = 0.05 * np.arange(1, 57)
    return np.stack([np.column_stack([1.5 + 0.0 * t, -1.5 + 0.5 * t, np.full(56, 0.3)]),
                     np.column_stack([2.5 - 0.4 * t, 1.0 + 0.0 * t, np.full(56, 0.25)]),
                     np.column_stack([0.5 + 0.3 * t, 2.0 - 0.3 * t, np.full(56, 0.2)])], axis=1)


def scene(seed: int) -> tuple[Grid, np.ndarray, np.ndarray]:
    """The ``open`` scene: cost map, plan ``(71, 2)``, predicted obstacles ``(56, 3, 3)``."""
    rng = np.random.default_rng(seed)
    xc, yc = _cell_centres()
    lethal = np.zeros((_N_CELLS, _N_CELLS), bool)
    for _ in range(60):
        cx, cy = rng.uniform(-4, 4, 2)
        if np.hypot(cx, cy) < 0.8:
            continue
        lethal |= np.hypot(xc - cx, yc - cy) <= rng.uniform(0.05, 0.2)
    path = np.column_stack([np.linspace(0, 3.5, 71), np.linspace(0, 1.0, 71)])
    return _grid(lethal), path, _obstacles()


def corridor_scene(half_width_m: float = 0.3) -> tuple[Grid, np.ndarray, np.ndarray]:
    """The ``corridor`` scene: walls at ``|y| >= half_width_m`` for ``x > -1`` m."""
    xc, yc = _cell_centres()
    lethal = (np.abs(yc) >= half_width_m) & (xc > -1.0)
    path = np.column_stack([np.linspace(0, 3.5, 71), np.zeros(71)])
    return _grid(lethal), path, _obstacles()


class _FtnavRunner:
    def __init__(self, grid: Grid, path: np.ndarray, obs: np.ndarray, seed: int) -> None:
        self.ctl = MPPIController(MPPIControllerConfig(), _Jackal())
        self.ctl.reset(np.random.default_rng(seed))
        self.ctl.set_plan(path)
        self.grid, self.obs = grid, obs
        self.pose, self.vel = np.zeros(3), np.array([0.4, 0.0])

    def cycle(self) -> None:
        self.ctl.compute(self.pose, self.vel, self.grid, self.obs)

    def extra(self) -> dict:
        return {"collide_fraction": self.ctl.info_["collide_fraction"]}


class _TorchRunner:
    def __init__(self, grid: Grid, path: np.ndarray, obs: np.ndarray, seed: int) -> None:
        import torch
        from pytorch_mppi import MPPI

        torch.set_num_threads(1)
        torch.manual_seed(seed)
        self.torch = torch
        dt = 0.05
        cm = torch.tensor(grid.data.astype(np.float32))
        H, W = cm.shape
        ox, oy = grid.origin_xy_m
        res = grid.resolution_m
        goal = torch.tensor(path[-1], dtype=torch.float32)
        p = torch.tensor(path, dtype=torch.float32)
        ob = torch.tensor(obs, dtype=torch.float32)
        r_circ = float(np.max(np.hypot(*JACKAL.T)))
        self.state_t = state_t = {"t": 0}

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

        self.ctl = MPPI(dynamics, running_cost, 3, torch.diag(torch.tensor([0.2**2, 0.4**2])),
                        num_samples=2000, horizon=56, lambda_=0.3, u_min=torch.tensor([-0.35, -1.9]),
                        u_max=torch.tensor([0.5, 1.9]), device="cpu")
        self.x0 = torch.zeros(3)

    def cycle(self) -> None:
        self.state_t["t"] = 0
        with self.torch.no_grad():
            self.ctl.command(self.x0)

    def extra(self) -> dict:
        return {"torch": self.torch.__version__}


def _time(runner, n: int) -> tuple[list[float], list[float]]:
    wall, cpu = [], []
    for _ in range(n):
        t0, c0 = time.perf_counter(), time.process_time()
        runner.cycle()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return wall, cpu


def _row(name: str, scene_name: str, wall: list[list[float]], cpu: list[list[float]], extra: dict) -> dict:
    all_w = [x for r in wall for x in r]
    all_c = [x for r in cpu for x in r]
    med_w, med_c = statistics.median(all_w), statistics.median(all_c)
    rw = [statistics.median(r) for r in wall]
    rc = [statistics.median(r) for r in cpu]
    return {"impl": name, "scene": scene_name, "threads": 1, "rounds": len(wall), "cycles": len(all_w),
            "median_cpu_s": med_c, "cycles_per_cpu_s": 1.0 / med_c,
            "median_wall_s": med_w, "cycles_per_s": 1.0 / med_w,
            "round_median_cpu_s": rc, "round_median_wall_s": rw,
            "min_wall_s": min(all_w), "p90_cpu_s": float(np.percentile(all_c, 90)), **extra}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 rounds of 10 cycles (torch: 2), < 1 min")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    rounds, warmup, repeat, t_repeat = (3, 2, 10, 2) if a.quick else (5, 5, 30, 6)
    pinned = None
    if hasattr(os, "sched_setaffinity"):
        cpu0 = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu0})
        pinned = cpu0
    import numba

    load_start = os.getloadavg()[0]
    scenes = {"open": scene(a.seed), "corridor": corridor_scene()}
    t0 = time.perf_counter()
    _FtnavRunner(*scenes["open"], a.seed).cycle()  # compile / load the numba cache
    compile_s = time.perf_counter() - t0
    runners: dict[tuple[str, str], object] = {
        ("ftnav", n): _FtnavRunner(*sc, a.seed) for n, sc in scenes.items()}
    torch_error = None
    try:
        runners[("pytorch-mppi", "open")] = _TorchRunner(*scenes["open"], a.seed)
    except ImportError as e:  # torch or pytorch-mppi missing
        torch_error = str(e)
    times: dict[tuple[str, str], tuple[list, list]] = {k: ([], []) for k in runners}
    for key, r in runners.items():
        _time(r, warmup if key[0] == "ftnav" else 1)
    for _ in range(rounds):
        for key, r in runners.items():
            w, c = _time(r, repeat if key[0] == "ftnav" else t_repeat)
            times[key][0].append(w)
            times[key][1].append(c)
    rows = [_row(k[0], k[1], *times[k], runners[k].extra()) for k in runners]
    by = {(r["impl"], r["scene"]): r for r in rows}
    ratios = {}
    if ("pytorch-mppi", "open") in by:
        f, t = by[("ftnav", "open")], by[("pytorch-mppi", "open")]
        ratios = {"ftnav_over_pytorch_mppi_wall": t["median_wall_s"] / f["median_wall_s"],
                  "ftnav_over_pytorch_mppi_cpu": t["median_cpu_s"] / f["median_cpu_s"]}
    payload = {"benchmark": "mppi", "quick": a.quick, "machine": machine_info(),
               "config": {"batch_size": 2000, "time_steps": 56, "model_dt_s": 0.05, "iteration_count": 1,
                          "critics": "all", "footprint": "jackal polygon (22 vertices)",
                          "costmap_cells": [_N_CELLS, _N_CELLS], "predicted_obstacles": 3,
                          "numba_threads": numba.get_num_threads(), "pinned_cpu": pinned,
                          "rounds": rounds, "warmup": warmup, "repeat": repeat, "torch_repeat": t_repeat},
               "first_call_s": compile_s, "rows": rows, "ratios": ratios, "torch_error": torch_error,
               "target_cycles_per_s_one_core": 50.0, "target_cycle_s": 0.010,
               "load_average_1min_start": load_start, "load_average_1min_end": os.getloadavg()[0]}
    path_out = write_result("mppi", payload)
    print(markdown_table([[r["impl"], r["scene"], r["median_cpu_s"] * 1e3, r["cycles_per_cpu_s"],
                           r["median_wall_s"] * 1e3, r["cycles_per_s"], r["min_wall_s"] * 1e3,
                           " / ".join(f"{x * 1e3:.3g}" for x in r["round_median_cpu_s"])] for r in rows],
                         ["implementation", "scene", "median CPU (ms)", "cycles per CPU-s", "median wall (ms)",
                          "cycles/s (wall)", "fastest wall (ms)", "round medians CPU (ms)"]))
    print(f"one core: cpu {pinned}, numba threads {numba.get_num_threads()}; load average "
          f"{load_start:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for k, v in ratios.items():
        print(f"{k}: {v:.3g}")
    if torch_error:
        print("pytorch-mppi not run:", torch_error)
    print("wrote", path_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
