"""Batched simulation: thousands of robots per step, and the vector env against SyncVectorEnv.

Four parts, ratios in one run (``python benchmarks/bench_batchsim.py [--quick] [--only PART]``):

1. **lidar1000**: 1000 robots, a 64-beam 360-degree lidar (10 m), each robot in its own world of
   20 circles (10 x 10 m), one physics step per control step (0.1 s, IR-SIM's step). Wall and
   process CPU time of one :meth:`ftnav.sim.batch.BatchSimulator.step` (physics, actuators,
   encoders, heading, laser, collision, goal, stuck), medians: with sensor and actuator noise
   on 1 core (serial kernels) and on 2 (``prange`` kernels, 2 numba threads), and with the noise
   off (the peers' setting) on 1 core. Robots that end are reset between timed steps, so every
   timed step moves every robot.
2. **peers**: the same setup through **IR-SIM** (``ir-sim``, run as a subprocess with
   ``.venv-irsim/bin/python``; its release notes give 82.9 ms for 1000 robots on their machine)
   and **irsim-x** (in ``.venv``): robots with the same lidar among 20 circles in one world, at
   25 and 100 robots (5 with ``--quick``; pure-Python IR-SIM takes seconds per step at 50 robots,
   so two counts give its scaling), ftnav timed at the same counts; and irsim-x's batch mode
   (``batch_size=1000``, its C++ backend, obstacles shared by all robots) with 1000 robots.
3. **grid4096**: 4096 robots (1024 with ``--quick``) with a 360-beam laser (10 m) in one
   512 x 512 grid world at 0.05 m (rooms and clutter), steps per second on 1 and 2 cores.
4. **vector256**: ``NavigateVectorEnv`` (256 envs, scenario ``default``, random actions,
   autoreset) against Gymnasium's ``SyncVectorEnv`` over 256 ``NavigateEnv`` (same actions,
   same seeds), in 5 interleaved rounds (3 with ``--quick``): environment steps per second and
   the ratio, medians.

Writes ``benchmarks/results/batchsim.json`` (``batchsim_quick.json`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, markdown_table, write_result  # noqa: E402

from ftnav.scenario import load_scenario, scenario_from_dict  # noqa: E402
from ftnav.sim.batch import BatchSimulator  # noqa: E402
from ftnav.world.shapes import Circle  # noqa: E402
from ftnav.world.world import World  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
IRSIM_MS_REPORTED = 82.9


def circles_world(rng: np.random.Generator, n: int = 20) -> np.ndarray:
    """``n`` circles ``(n, 3)`` in a 10 x 10 m area, clear of the centre (the start)."""
    out: list[np.ndarray] = []
    while len(out) < n:
        c = rng.uniform(0.5, 9.5, 2)
        r = rng.uniform(0.15, 0.4)
        if np.hypot(c[0] - 5.0, c[1] - 5.0) > r + 0.6 and all(np.hypot(*(c - o[:2])) > r + o[2] + 0.1 for o in out):
            out.append(np.array([c[0], c[1], r]))
    return np.array(out)


def base_scenario(n_beams: int, grid_file: str | None = None, noise: bool = True):
    d = {
        "name": "bench-batch",
        "robot": {"preset": "paper", "radius_m": 0.2, "v_wheel_max_mps": 1.0},
        "actuator": {"noise_std_mps": 0.002 if noise else 0.0},
        "sensors": {"laser": {"fov_deg": 360, "n_beams": n_beams, "range_max_m": 10.0,
                              "noise_std_m": 0.01 if noise else 0.0, "mount_x_m": 0.0, "n_sectors": 20}},
        "start": {"x_m": 5.0, "y_m": 5.0, "theta_deg": 0},
        "goal": {"x_m": 9.5, "y_m": 9.5},
        "time_limit_s": 1e5,
        "physics_dt_s": 0.1,
        "control_dt_s": 0.1,
        "v_max_mps": 0.5,
        "navigator": {"name": "goto"},
    }
    if grid_file is not None:
        d["world"] = {"map": {"file": grid_file, "format": "movingai", "resolution_m": 0.05}}
        d["start"] = {"x_m": 1.5, "y_m": 1.5, "theta_deg": 45}
        d["goal"] = {"x_m": 24.0, "y_m": 24.0}
    return scenario_from_dict(d, "bench")


CPU_TIMES: list[float] = []  # process CPU time (s) of the steps of the last timed_steps call


def timed_steps(sim: BatchSimulator, steps: int, rng: np.random.Generator) -> list[float]:
    """Wall time (s) of each of ``steps`` steps (their process CPU times go to ``CPU_TIMES``: on
    a shared machine the wall time also counts the other processes' turns); robots that ended
    are reset between steps."""
    n = sim.n
    v = np.full(n, 0.3)
    w = rng.uniform(-0.8, 0.8, n)
    out = []
    CPU_TIMES.clear()
    for k in range(steps):
        c0 = time.process_time()
        t0 = time.perf_counter()
        sim.step(v, w)
        out.append(time.perf_counter() - t0)
        CPU_TIMES.append(time.process_time() - c0)
        ended = np.flatnonzero(sim.done)
        if ended.size:
            sim.reset(1000 + k * n + ended, ended)
    return out


# -- 1. lidar1000 -------------------------------------------------------------------------------
def lidar_worlds(n: int) -> list[World]:
    """``n`` worlds of 20 circles each (one per robot)."""
    rng = np.random.default_rng(1)
    return [World([Circle((float(a), float(b)), float(r)) for a, b, r in circles_world(rng)]) for _ in range(n)]


def ftnav_lidar1000(worlds: list[World], steps: int, noise: bool = True, cores: int = 1) -> dict:
    """Step times of ``len(worlds)`` robots, robot ``i`` alone in ``worlds[i]``, on ``cores``
    numba threads (serial kernels for 1, ``prange`` kernels for 2)."""
    import numba

    n = len(worlds)
    rng = np.random.default_rng(1)
    base = base_scenario(64, noise=noise)
    scs = [dataclasses.replace(base, world=w) for w in worlds]
    numba.set_num_threads(cores)
    sim = BatchSimulator(scs, parallel=cores > 1)
    sim.reset(np.arange(n))
    timed_steps(sim, 3, rng)  # JIT warm-up / cache load
    t = timed_steps(sim, steps, rng)
    numba.set_num_threads(1)
    return {"robots": n, "beams": 64, "circles_per_robot": 20, "noise": noise, "cores": cores, "steps": steps,
            "step_ms": [x * 1e3 for x in t], "step_ms_median": statistics.median(t) * 1e3,
            "step_ms_min": min(t) * 1e3, "step_cpu_ms": [x * 1e3 for x in CPU_TIMES],
            "step_cpu_ms_median": statistics.median(CPU_TIMES) * 1e3}


# The peer side: one world, 20 circles, ``n`` robots each with a 64-beam lidar. Run by the
# interpreter of the environment that has the peer; prints one JSON line.
PEER_SCRIPT = """
import json, sys, tempfile, time, statistics
from pathlib import Path
import numpy as np
n, steps = int(sys.argv[1]), int(sys.argv[2])
circles = json.loads(sys.argv[3])
import irsim
try:
    from loguru import logger
    logger.remove()
except ImportError:
    pass
rng = np.random.default_rng(0)
lines = ["world:", "  height: 10", "  width: 10", "  step_time: 0.1", "  sample_time: 0.1", "  offset: [0, 0]",
         "  collision_mode: 'unobstructed'", "  control_mode: 'auto'", "robot:"]
for i in range(n):
    x, y, gx, gy = rng.uniform(0.5, 9.5, 4)
    th = rng.uniform(-3.14, 3.14)
    lines += ["  - kinematics: {name: 'diff'}", "    shape: {name: 'circle', radius: 0.2}",
              f"    state: [{x}, {y}, {th}]", f"    goal: [{gx}, {gy}, 0]", "    behavior: {name: 'dash'}",
              "    sensors:", "      - type: 'lidar2d'", "        range_min: 0", "        range_max: 10",
              "        angle_range: 6.283185307179586", "        number: 64", "        noise: False"]
lines.append("obstacle:")
for c in circles:
    lines += [f"  - shape: {{name: 'circle', radius: {c[2]}}}", f"    state: [{c[0]}, {c[1]}, 0]"]
p = Path(tempfile.mkdtemp()) / "world.yaml"
p.write_text(chr(10).join(lines) + chr(10))
t0 = time.perf_counter()
env = irsim.make(str(p), display=False, save_ani=False)
build = time.perf_counter() - t0
env.step()
ts, cs = [], []
for _ in range(steps):
    c0 = time.process_time()
    t0 = time.perf_counter()
    env.step()
    ts.append(time.perf_counter() - t0)
    cs.append(time.process_time() - c0)
try:
    from irsim.env import _cpp_sim
    peer = "irsim-x" if _cpp_sim.HAS_C_CORE else "ir-sim"
except ImportError:
    peer = "ir-sim"
print(json.dumps({"peer": peer, "robots": n, "steps": steps, "build_s": build,
                  "step_ms": [t * 1e3 for t in ts], "step_ms_median": statistics.median(ts) * 1e3,
                  "step_cpu_ms_median": statistics.median(cs) * 1e3}))
"""


# irsim-x's batch mode (``irsim.make(world, batch_size=N)``: its C++ BatchSimWorld, one robot
# definition replicated N times, obstacles shared): one step = ``step(actions)`` plus the batched
# lidar scan ``get_lidar_scan()``.
PEER_BATCH_SCRIPT = """
import json, sys, tempfile, time, statistics
from pathlib import Path
import numpy as np
n, steps = int(sys.argv[1]), int(sys.argv[2])
circles = json.loads(sys.argv[3])
import irsim
lines = ["world:", "  height: 10", "  width: 10", "  step_time: 0.1", "robot:", "  kinematics: {name: 'diff'}",
         "  shape: {name: 'circle', radius: 0.2}", "  state: [5, 5, 0]", "  sensors:", "    - name: 'lidar2d'",
         "      number: 64", "      angle_range: 6.283185307179586", "      range_max: 10"]
p = Path(tempfile.mkdtemp()) / "world.yaml"
p.write_text(chr(10).join(lines) + chr(10))
t0 = time.perf_counter()
env = irsim.make(str(p), batch_size=n, share_obstacles=True, display=False)
for c in circles:
    env.add_obstacle({"type": "circle", "x": float(c[0]), "y": float(c[1]), "radius": float(c[2])})
rng = np.random.default_rng(0)
poses = np.column_stack([rng.uniform(0.5, 9.5, (n, 2)), rng.uniform(-3.14, 3.14, n)]).astype(np.float32)
env.set_poses(poses)
build = time.perf_counter() - t0
act = np.column_stack([np.full(n, 0.3), rng.uniform(-0.8, 0.8, n)]).astype(np.float32)
env.step(act)
scan = env.get_lidar_scan()
ts, cs = [], []
for _ in range(steps):
    c0 = time.process_time()
    t0 = time.perf_counter()
    env.step(act)
    scan = env.get_lidar_scan()
    ts.append(time.perf_counter() - t0)
    cs.append(time.process_time() - c0)
print(json.dumps({"peer": "irsim-x batch", "robots": n, "steps": steps, "build_s": build,
                  "scan_shape": list(scan.shape), "step_ms": [t * 1e3 for t in ts],
                  "step_ms_median": statistics.median(ts) * 1e3, "step_cpu_ms_median": statistics.median(cs) * 1e3}))
"""


def run_peer(python: str, n: int, steps: int, timeout_s: float, script: str = PEER_SCRIPT) -> dict:
    circles = circles_world(np.random.default_rng(5)).tolist()
    env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    try:
        out = subprocess.run([python, "-c", script, str(n), str(steps), json.dumps(circles)],
                             capture_output=True, text=True, timeout=timeout_s, env=env, cwd=tempfile.gettempdir())
    except subprocess.TimeoutExpired:
        return {"skipped": f"timed out after {timeout_s:g} s"}
    if out.returncode != 0:
        return {"skipped": "peer failed: " + (out.stderr.strip().splitlines() or ["?"])[-1][:300]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def peer_python(kind: str) -> str | None:
    """The interpreter with ``ir-sim`` (.venv-irsim) or with ``irsim-x`` (this one)."""
    if kind == "ir-sim":
        for root in (ROOT, Path.cwd()):
            py = root / ".venv-irsim" / "bin" / "python"
            if py.exists():
                return str(py)
        return None
    try:
        from irsim.env import _cpp_sim  # noqa: F401

        return sys.executable
    except ImportError:
        return None


# -- 2. grid4096 --------------------------------------------------------------------------------
def grid_world(seed: int = 3, n: int = 512) -> np.ndarray:
    """A 512 x 512 room-and-clutter grid (True = occupied), walls on the border."""
    rng = np.random.default_rng(seed)
    g = np.zeros((n, n), bool)
    g[:4, :] = g[-4:, :] = g[:, :4] = g[:, -4:] = True
    for _ in range(60):
        x, y = rng.integers(20, n - 40, 2)
        w, h = rng.integers(4, 30, 2)
        g[y:y + h, x:x + w] = True
    return g


def write_movingai(grid: np.ndarray, path: str) -> None:
    h, w = grid.shape
    rows = ["".join("@" if v else "." for v in grid[h - 1 - r]) for r in range(h)]  # row 0 = top
    Path(path).write_text(f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")


def ftnav_grid4096(n: int, steps: int) -> dict:
    import numba

    tmp = tempfile.mkdtemp()
    f = os.path.join(tmp, "grid.map")
    write_movingai(grid_world(), f)
    base = base_scenario(360, f)
    rng = np.random.default_rng(2)
    free = []
    while len(free) < n:  # random starts well clear of obstacles
        p = rng.uniform(0.5, 25.1, 2)
        if base.world.clearance(p)[0] > 0.5:
            free.append(p)
    scs = [dataclasses.replace(base, start_pose=np.array([p[0], p[1], rng.uniform(-np.pi, np.pi)])) for p in free]
    out: dict = {"robots": n, "beams": 360, "grid": [512, 512], "resolution_m": 0.05, "steps": steps}
    for cores in (1, 2):
        numba.set_num_threads(cores)
        sim = BatchSimulator(scs, parallel=cores > 1)
        sim.reset(np.arange(n))
        timed_steps(sim, 2, rng)
        t = timed_steps(sim, steps, rng)
        out[f"steps_per_s_{cores}core"] = 1.0 / statistics.median(t)
        out[f"robot_steps_per_s_{cores}core"] = n / statistics.median(t)
        out[f"step_ms_{cores}core"] = [x * 1e3 for x in t]
        out[f"step_cpu_ms_median_{cores}core"] = statistics.median(CPU_TIMES) * 1e3  # both threads' CPU
    numba.set_num_threads(1)
    return out


# -- 3. vector256 -------------------------------------------------------------------------------
def vector256(n: int, steps: int, repeats: int) -> dict:
    """``repeats`` rounds, each timing ``steps`` steps of ours then of ``SyncVectorEnv`` (same
    actions, seeds reset before each round): the ratio per round and its median."""
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    from ftnav.gym import NavigateEnv
    from ftnav.gym_vector import NavigateVectorEnv

    sc = load_scenario("default").with_overrides(time_limit_s=10.0)
    ours = NavigateVectorEnv(n, sc, parallel=False)
    sync = SyncVectorEnv([lambda: NavigateEnv(sc, record=False)] * n, autoreset_mode=AutoresetMode.NEXT_STEP)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (steps + 5, n, 2)).astype(np.float32)
    acts[..., 0] = np.abs(acts[..., 0])
    for env in (ours, sync):  # warm-up (JIT cache load, first resets)
        env.reset(seed=0)
        for k in range(5):
            env.step(acts[k])
    rates: dict[str, list[float]] = {"vector_env": [], "sync_vector_env": []}
    cpu_rates: dict[str, list[float]] = {"vector_env": [], "sync_vector_env": []}
    same = True
    for _ in range(repeats):
        last = {}
        for name, env in (("vector_env", ours), ("sync_vector_env", sync)):
            env.reset(seed=0)
            c0 = time.process_time()
            t0 = time.perf_counter()
            out = None
            for k in range(steps):
                out = env.step(acts[k])
            rates[name].append(steps * n / (time.perf_counter() - t0))
            cpu_rates[name].append(steps * n / max(time.process_time() - c0, 1e-9))
            last[name] = out
        a, b = last["vector_env"], last["sync_vector_env"]
        same = same and bool(np.array_equal(a[1], b[1]) and np.array_equal(a[0]["sectors"], b[0]["sectors"]))
    ratios = [v / s for v, s in zip(rates["vector_env"], rates["sync_vector_env"], strict=True)]
    cpu_ratios = [v / s for v, s in zip(cpu_rates["vector_env"], cpu_rates["sync_vector_env"], strict=True)]
    return {"envs": n, "steps": steps, "repeats": repeats, "env_steps_per_s": rates,
            "env_steps_per_cpu_s": cpu_rates, "ratio_vector_over_sync": ratios,
            "ratio_vector_over_sync_median": statistics.median(ratios),
            "ratio_cpu_median": statistics.median(cpu_ratios),
            "env_steps_per_s_median": {k: statistics.median(v) for k, v in rates.items()},
            "last_step_identical": same}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", choices=("lidar1000", "peers", "grid4096", "vector256"), action="append",
                    help="run only these parts (repeatable); the JSON then holds only them")
    a = ap.parse_args()
    q = a.quick
    parts = set(a.only or ("lidar1000", "peers", "grid4096", "vector256"))
    res: dict = {"machine": machine_info(), "quick": q, "load_average_at_start": list(os.getloadavg())}
    rows = []
    t_start = time.perf_counter()
    elapsed: dict[str, float] = {}
    res["elapsed_s"] = elapsed

    if parts & {"lidar1000", "peers"}:
        worlds = lidar_worlds(1000)
        steps = 10 if q else 60
        l1 = ftnav_lidar1000(worlds, steps)
        res["lidar1000"] = l1
        rows.append(["lidar1000: ftnav step, 1000 robots, noise on (1 core)", l1["step_ms_median"], "ms", None])
        rows.append(["lidar1000: ftnav step CPU time, noise on (1 core)", l1["step_cpu_ms_median"], "ms", None])
        quiet = ftnav_lidar1000(worlds, steps, noise=False)
        l1["noise_free"] = quiet
        rows.append(["lidar1000: ftnav step, noise off as the peers (1 core)", quiet["step_ms_median"], "ms", None])
        rows.append(["lidar1000: ftnav step CPU time, noise off (1 core)", quiet["step_cpu_ms_median"], "ms", None])
        if "lidar1000" in parts:
            two = ftnav_lidar1000(worlds, steps, cores=2)
            l1["two_cores"] = two
            rows.append(["lidar1000: ftnav step, noise on (2 cores, prange)", two["step_ms_median"], "ms",
                         l1["step_ms_median"] / two["step_ms_median"]])
            rows.append(["lidar1000: ftnav step CPU time of both threads (2 cores)", two["step_cpu_ms_median"], "ms",
                         None])
        rows.append(["lidar1000: IR-SIM's own figure, 1000 robots (their machine)", IRSIM_MS_REPORTED, "ms",
                     IRSIM_MS_REPORTED / quiet["step_ms_median"]])
        elapsed["lidar1000"] = time.perf_counter() - t_start
    if "peers" in parts:
        peers: dict = {}
        # pure-Python IR-SIM takes seconds per step at 50 robots: two smaller counts give its
        # scaling; ftnav (noise off, as the peers) is timed at the same counts for the ratio
        counts = (5,) if q else (25, 100)
        small = {c: ftnav_lidar1000(worlds[:c], 10 if q else 30, noise=False) for c in counts}
        l1["ftnav_at_peer_counts"] = {str(c): v for c, v in small.items()}
        for kind in ("ir-sim", "irsim-x"):
            py = peer_python(kind)
            for c in counts:
                key = f"{kind} {c}"
                if py is None:
                    peers[key] = {"skipped": f"{kind} not installed (make bench installs it)"}
                    continue
                p = run_peer(py, c, 2 if q else 3, 600 if q else 1500)
                if "step_ms_median" in p:
                    p["ratio_peer_over_ftnav_same_robots"] = p["step_ms_median"] / small[c]["step_ms_median"]
                    p["ms_per_robot"] = p["step_ms_median"] / c
                    rows.append([f"lidar1000: {p['peer']} step, {c} robots (ftnav {small[c]['step_ms_median']:.3g} ms)",
                                 p["step_ms_median"], "ms", p["ratio_peer_over_ftnav_same_robots"]])
                else:
                    rows.append([f"lidar1000: {kind}, {c} robots", None, p["skipped"], None])
                peers[key] = p
        py = peer_python("irsim-x")
        if py is None:
            peers["irsim-x batch"] = {"skipped": "irsim-x not installed (make bench installs it)"}
        else:
            bx = run_peer(py, 1000, 3 if q else 20, 300, PEER_BATCH_SCRIPT)
            if "step_ms_median" in bx:
                bx["ratio_peer_over_ftnav_1000"] = bx["step_ms_median"] / quiet["step_ms_median"]
                bx["cpu_ratio_peer_over_ftnav_1000"] = bx["step_cpu_ms_median"] / quiet["step_cpu_ms_median"]
                rows.append(["lidar1000: irsim-x batch mode step, 1000 robots (shared obstacles)", bx["step_ms_median"],
                             "ms", bx["ratio_peer_over_ftnav_1000"]])
                rows.append(["lidar1000: irsim-x batch mode step CPU time, 1000 robots", bx["step_cpu_ms_median"],
                             "ms", bx["cpu_ratio_peer_over_ftnav_1000"]])
            else:
                rows.append(["lidar1000: irsim-x batch mode", None, bx["skipped"], None])
            peers["irsim-x batch"] = bx
        l1["peers"] = peers
        l1["irsim_reported_ms"] = IRSIM_MS_REPORTED
        elapsed["peers"] = time.perf_counter() - t_start - sum(elapsed.values())

    if "grid4096" in parts:
        g = ftnav_grid4096(1024 if q else 4096, 2 if q else 20)
        res["grid4096"] = g
        rows.append([f"grid4096: steps/s of {g['robots']} robots, 1 core", g["steps_per_s_1core"], "steps/s", None])
        rows.append(["grid4096: CPU time per step, 1 core", g["step_cpu_ms_median_1core"], "ms", None])
        rows.append([f"grid4096: steps/s of {g['robots']} robots, 2 cores", g["steps_per_s_2core"], "steps/s",
                     g["steps_per_s_2core"] / g["steps_per_s_1core"]])
        rows.append(["grid4096: CPU time per step of both threads, 2 cores", g["step_cpu_ms_median_2core"], "ms",
                     None])
        elapsed["grid4096"] = time.perf_counter() - t_start - sum(elapsed.values())

    if "vector256" in parts:
        v = vector256(256, 4 if q else 20, 3 if q else 5)
        res["vector256"] = v
        med = v["env_steps_per_s_median"]
        rows.append([f"vector256: NavigateVectorEnv env-steps/s (median of {v['repeats']})", med["vector_env"],
                     "env-steps/s", v["ratio_vector_over_sync_median"]])
        rows.append([f"vector256: SyncVectorEnv(NavigateEnv) env-steps/s (median of {v['repeats']})",
                     med["sync_vector_env"], "env-steps/s", None])
        rows.append(["vector256: ratio of CPU-time rates (median)", v["ratio_cpu_median"], "x", None])
        elapsed["vector256"] = time.perf_counter() - t_start - sum(elapsed.values())
    res["load_average_at_end"] = list(os.getloadavg())
    table = markdown_table(rows, ["measurement", "value", "unit", "ratio (peer/ftnav, 1/2 cores, vec/sync)"])
    res["markdown"] = table
    name = "batchsim" if not a.only else "batchsim_" + "_".join(sorted(parts))
    path = write_result(name + ("_quick" if q else ""), res)
    print(table)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
