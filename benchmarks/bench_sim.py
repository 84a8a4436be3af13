"""Closed-loop simulation speed: steps per second of the whole loop.

One control step = physics (exact arcs), a 360-beam 360-degree laser (10 m), the gap
navigator, collision checking and logging. Worlds: 20 circular obstacles in a 10 x 10 m room,
and a 512 x 512 occupancy grid at 0.05 m. The peer (``irsim-x``, IR-SIM with its C++ LiDAR,
collision and kinematics, or the pure-Python ``ir-sim``) runs the same worlds with the same beam
count and step time, interleaved block by block with ftnav in this one process. The gap
navigator runs with its speed modulation on: at 0.5 m/s without it the robot cannot brake in time
(the actuators' acceleration limit) and the run ends in a collision after a few seconds, which
would time a short run instead of the whole block.

``irsim-x`` and ``ir-sim`` install the same ``irsim`` package, so they cannot share an
environment: ``make bench`` runs this script once in ``.venv`` (with irsim-x) and once in
``.venv-irsim`` (with ir-sim). Usage: ``python benchmarks/bench_sim.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.scenario import scenario_from_dict  # noqa: E402
from ftnav.sim.loop import run  # noqa: E402


def world_circles(seed: int = 7, n: int = 20) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        c = rng.uniform(1.5, 8.5, 2)
        if all(np.hypot(*(c - o[:2])) > 0.9 for o in out) and np.hypot(*(c - [1, 1])) > 1.0:
            out.append(np.array([c[0], c[1], 0.3]))
    return np.array(out)


def grid_world(seed: int = 3, n: int = 512) -> np.ndarray:
    """A 512 x 512 room-and-clutter grid (True = occupied), walls on the border."""
    rng = np.random.default_rng(seed)
    g = np.zeros((n, n), bool)
    g[:4, :] = g[-4:, :] = g[:, :4] = g[:, -4:] = True
    for _ in range(60):
        x, y = rng.integers(20, n - 40, 2)
        w, h = rng.integers(4, 30, 2)
        g[y:y + h, x:x + w] = True
    g[10:60, 10:60] = False  # start area
    return g


def ftnav_scenario(kind: str, circles: np.ndarray, grid_file: str | None) -> object:
    d = {
        "name": f"bench-{kind}",
        "robot": {"preset": "paper", "radius_m": 0.2, "v_wheel_max_mps": 1.0},
        "actuator": {"noise_std_mps": 0.0},
        "sensors": {"laser": {"fov_deg": 360, "n_beams": 360, "range_max_m": 10.0, "noise_std_m": 0.0,
                              "mount_x_m": 0.0, "n_sectors": 20}},
        "start": {"x_m": 1.0, "y_m": 1.0, "theta_deg": 45},
        "goal": {"x_m": 9.0, "y_m": 9.0},
        "time_limit_s": 1e5,
        "physics_dt_s": 0.1,
        "control_dt_s": 0.1,
        "v_max_mps": 0.5,
        "navigator": {"name": "gap", "params": {"speed_modulation": True}},
    }
    if kind == "circles":
        d["world"] = {"obstacles": [{"type": "circle", "center": [float(c[0]), float(c[1])], "radius": float(c[2])}
                                    for c in circles]}
    else:
        d["world"] = {"map": {"file": grid_file, "format": "movingai", "resolution_m": 0.05}}
        d["start"] = {"x_m": 1.5, "y_m": 1.5, "theta_deg": 45}
        d["goal"] = {"x_m": 24.0, "y_m": 24.0}
    return scenario_from_dict(d, "bench")


def write_movingai(grid: np.ndarray, path: str) -> None:
    h, w = grid.shape
    rows = ["".join("@" if v else "." for v in grid[h - 1 - r]) for r in range(h)]  # row 0 = top
    Path(path).write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")


def irsim_env(kind: str, circles: np.ndarray, grid_png: str | None, tmp: str):
    import irsim
    from loguru import logger

    logger.remove()
    if kind == "circles":
        obs = "\n".join(
            f"  - shape: {{name: 'circle', radius: {c[2]}}}\n    state: [{c[0]}, {c[1]}, 0]" for c in circles)
        world = "  height: 10\n  width: 10\n"
        start, goal = "[1, 1, 0.785]", "[9, 9, 0]"
        obstacle = f"obstacle:\n{obs}\n"
    else:
        world = f"  height: 25.6\n  width: 25.6\n  obstacle_map: '{grid_png}'\n"
        start, goal = "[1.5, 1.5, 0.785]", "[24, 24, 0]"
        obstacle = ""
    y = f"""world:
{world}  step_time: 0.1
  sample_time: 0.1
  offset: [0, 0]
  collision_mode: 'unobstructed'
  control_mode: 'auto'
robot:
  - kinematics: {{name: 'diff'}}
    shape: {{name: 'circle', radius: 0.2}}
    state: {start}
    goal: {goal}
    behavior: {{name: 'dash'}}
    sensors:
      - type: 'lidar2d'
        range_min: 0
        range_max: 10
        angle_range: 6.283185307179586
        number: 360
        noise: False
{obstacle}"""
    p = Path(tmp) / f"irsim_{kind}.yaml"
    p.write_text(y)
    return irsim.make(str(p), display=False, save_ani=False)


def peer_name() -> str:
    try:
        from irsim.env import _cpp_sim

        return "irsim-x" if _cpp_sim.HAS_C_CORE else "ir-sim"
    except ImportError:
        try:
            import irsim  # noqa: F401

            return "ir-sim"
        except ImportError:
            return ""


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    steps = 100 if args.quick else 400
    blocks = 3 if args.quick else 7
    peer = peer_name()
    circles = world_circles()
    grid = grid_world()
    tmp = tempfile.mkdtemp()
    grid_file = os.path.join(tmp, "grid.map")
    write_movingai(grid, grid_file)
    grid_png = os.path.join(tmp, "grid.png")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    mpimg.imsave(grid_png, np.where(grid[::-1], 0, 255).astype(np.uint8), cmap="gray", vmin=0, vmax=255)

    results = {}
    rows = []
    for kind in ("circles", "grid"):
        base = ftnav_scenario(kind, circles, grid_file).with_overrides(time_limit_s=steps * 0.1)
        t0 = time.perf_counter()
        run(base)  # JIT warm-up (and numba cache load)
        warm_ftnav = time.perf_counter() - t0
        env = None
        warm_peer = None
        if peer:
            t0 = time.perf_counter()
            env = irsim_env(kind, circles, grid_png, tmp)
            for _ in range(5):
                env.step()
            warm_peer = time.perf_counter() - t0
        f_rates, p_rates = [], []
        for _ in range(blocks):
            t0 = time.perf_counter()
            res = run(base)
            f_rates.append(res.log.n_steps / (time.perf_counter() - t0))
            if env is not None:
                env.reset()
                t0 = time.perf_counter()
                for _ in range(steps):
                    env.step()
                p_rates.append(steps / (time.perf_counter() - t0))
        fm = statistics.median(f_rates)
        pm = statistics.median(p_rates) if p_rates else None
        results[kind] = {
            "ftnav_steps_per_s": f_rates, "peer_steps_per_s": p_rates, "ftnav_median": fm, "peer_median": pm,
            "speed_ratio_ftnav_over_peer": (fm / pm) if pm else None,
            "warmup_s": {"ftnav": warm_ftnav, "peer": warm_peer}, "steps_per_block": steps,
            "ftnav_outcome_last_block": res.outcome,
        }
        rows.append([kind, fm, min(f_rates), max(f_rates), peer or "-", pm,
                     (min(p_rates) if p_rates else None), (fm / pm) if pm else None])
    headers = ["world", "ftnav steps/s (median)", "min", "max", "peer", "peer steps/s (median)", "peer min",
               "speed-up ftnav/peer"]
    table = markdown_table(rows, headers)
    name = "sim" if peer != "ir-sim" else "sim_irsim"
    write_result(name, {"benchmark": "closed-loop simulation, 360 beams", "peer": peer, "machine": machine_info(),
                        "results": results, "table": table})
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
