"""Grid ray casting benchmark: 512x512 grid at 0.05 m, 360 beams, 10 m range.

    python benchmarks/bench_raycast.py [--quick]

Compared in one process, interleaved per query (one pose = one 360-beam scan): ftnav's
``GridRayCaster.scan`` (prepared once, as a simulator holds it) as the simulator uses it
(``method="auto"``: the angular sweep over face segments or the distance-skip DDA, chosen per
origin tile), forced to the sweep and forced to the skip DDA; the validating
``cast_rays_grid`` on a prepared grid (skip DDA) and on the raw bool grid (plain DDA);
and irsim-x's C++ LiDAR ray caster (``cpp._core.SimWorld.raycast_at``). irsim-x has no ray
caster over an occupancy raster: it turns a map into axis-aligned rectangles (greedy merge of
occupied cells, as ``irsim/env/_cpp_sim.py`` does for ``shape: map`` obstacles) and casts
against them through its spatial hash grid (``rebuild_lidar_grid``); we give it the same map that
way. Batched throughput (200 poses in one call, the particle filter's case) is measured with 1
and 2 numba threads, through ``GridRayCaster.scan_batch`` (each pose cast as ``scan`` casts it) and
through ``cast_rays_grid`` (skip DDA). Correctness in the same run: ftnav against the brute-force reference on a
subset of poses (difference must be float rounding), and irsim-x (float32) against ftnav.
Writes benchmarks/results/raycast.json and prints a markdown table.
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

from ftnav.sensors.raycast_grid import (  # noqa: E402
    GridRayCaster,
    cast_rays_grid,
    cast_rays_grid_reference,
    prepare_raycast_grid,
)
from ftnav.world.grid import Grid  # noqa: E402

RES = 0.05
N_BEAMS = 360
RANGE = 10.0


def make_map(kind: str, rng: np.random.Generator) -> np.ndarray:
    occ = np.zeros((512, 512), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    if kind == "rooms":  # 4 x 4 rooms with doorways, and boxes
        for k in range(1, 4):
            occ[k * 128 : k * 128 + 3, :] = True
            occ[:, k * 128 : k * 128 + 3] = True
            for j in range(4):
                d = j * 128 + int(rng.integers(20, 90))
                occ[k * 128 : k * 128 + 3, d : d + 20] = False
                occ[d : d + 20, k * 128 : k * 128 + 3] = False
        for _ in range(40):
            x, y = rng.integers(10, 490, 2)
            sx, sy = rng.integers(4, 20, 2)
            occ[y : y + sy, x : x + sx] = True
    elif kind == "boxes":  # one open hall with 40 boxes
        for _ in range(40):
            x, y = rng.integers(10, 500, 2)
            sx, sy = rng.integers(4, 30, 2)
            occ[y : y + sy, x : x + sx] = True
    elif kind == "clutter":  # 1 % random occupied cells
        occ |= rng.random(occ.shape) < 0.01
    else:
        raise ValueError(kind)
    return occ


def irsim_world(occ: np.ndarray):
    """irsim-x SimWorld holding the map as merged rectangles (irsim's own map conversion)."""
    import cpp._core as core

    w = core.SimWorld()
    h, wd = occ.shape
    seen = np.zeros_like(occ)
    n = 0
    for iy in range(h):
        row = occ[iy]
        ix = 0
        while ix < wd:
            if row[ix] and not seen[iy, ix]:
                ex = ix
                while ex + 1 < wd and row[ex + 1] and not seen[iy, ex + 1]:
                    ex += 1
                ey = iy
                while (ey + 1 < h and occ[ey + 1, ix : ex + 1].all()
                       and not seen[ey + 1, ix : ex + 1].any()):
                    ey += 1
                seen[iy : ey + 1, ix : ex + 1] = True
                w.add_obstacle({"type": "rect", "x": (ix + ex + 1) * RES / 2,
                                "y": (iy + ey + 1) * RES / 2, "half_w": (ex - ix + 1) * RES / 2,
                                "half_h": (ey - iy + 1) * RES / 2})
                n += 1
                ix = ex + 1
            else:
                ix += 1
    w.rebuild_lidar_grid()
    return w, n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    n_poses = 60 if a.quick else 200
    ang = -np.pi + np.arange(N_BEAMS) * (2 * np.pi / N_BEAMS)
    ang32 = ang.astype(np.float32)
    try:
        import cpp._core  # noqa: F401

        have_irsim = True
    except ImportError:
        have_irsim = False

    # JIT warm-up (reported separately, excluded below)
    tiny = np.zeros((4, 4), bool)
    t0 = time.perf_counter()
    cast_rays_grid(tiny, 1.0, (0, 0), [[1.0, 1.0, 0.0]], [0.0], 2.0, parallel=False)
    cast_rays_grid(prepare_raycast_grid(tiny), 1.0, (0, 0), [[1.0, 1.0, 0.0]], [0.0], 2.0,
                   parallel=False)
    cast_rays_grid(prepare_raycast_grid(tiny), 1.0, (0, 0), np.ones((2, 3)), [0.0], 2.0,
                   parallel=True)
    GridRayCaster(Grid(tiny, 1.0), ang, 2.0, method="sweep").scan([1.0, 1.0, 0.0])
    warmup_s = time.perf_counter() - t0

    results = {"machine": machine_info(), "jit_warmup_s": warmup_s, "n_beams": N_BEAMS,
               "range_max_m": RANGE, "resolution_m": RES, "grid": [512, 512], "maps": {}}
    rows = []
    for kind in ("rooms", "boxes", "clutter"):
        occ = make_map(kind, rng)
        t0 = time.perf_counter()
        prep = prepare_raycast_grid(occ)
        prep_s = time.perf_counter() - t0
        free = np.argwhere(~occ)
        sel = free[rng.choice(len(free), n_poses, replace=False)]
        poses = np.column_stack([(sel[:, 1] + rng.random(n_poses)) * RES,
                                 (sel[:, 0] + rng.random(n_poses)) * RES,
                                 rng.uniform(-np.pi, np.pi, n_poses)])
        iw, n_rect = irsim_world(occ) if have_irsim else (None, 0)

        # correctness: reference on a subset, irsim-x against ftnav on all poses
        fast_all = cast_rays_grid(prep, RES, (0, 0), poses, ang, RANGE)
        plain_all = cast_rays_grid(occ, RES, (0, 0), poses, ang, RANGE)
        sub = poses[:4]
        ref = cast_rays_grid_reference(occ, RES, (0, 0), sub, ang, RANGE)
        err_ref = float(max(np.abs(fast_all[:4] - ref).max(), np.abs(plain_all[:4] - ref).max()))
        err_plain = float(np.abs(fast_all - plain_all).max())
        err_irsim = None
        if have_irsim:
            ir = np.array([iw.raycast_at(float(p[0]), float(p[1]), float(p[2]), ang32, RANGE)
                           for p in poses])
            err_irsim = float(np.abs(ir - fast_all).max())

        # per-query (one scan), interleaved
        caster = GridRayCaster(Grid(occ, RES), ang, RANGE)
        sweeper = GridRayCaster(Grid(occ, RES), ang, RANGE, method="sweep")
        dda = GridRayCaster(Grid(occ, RES), ang, RANGE, method="dda")
        err_caster = float(max(np.abs(np.array([c.scan(p) for p in poses]) - fast_all).max()
                               for c in (caster, sweeper, dda)))
        err_ref = max(err_ref, float(np.abs(np.array([sweeper.scan(p) for p in sub]) - ref).max()))
        sweep_share = float(np.mean([caster.uses_sweep(p) for p in poses]))
        t_fast, t_sweep, t_dda, t_func, t_plain, t_ir = [], [], [], [], [], []
        for p in poses:
            pp = p[None, :]
            t_fast.append(min(time_call(lambda p=p, c=caster: c.scan(p), 3)))
            t_sweep.append(min(time_call(lambda p=p, c=sweeper: c.scan(p), 3)))
            t_dda.append(min(time_call(lambda p=p, c=dda: c.scan(p), 3)))
            t_func.append(min(time_call(lambda pp=pp, g=prep: cast_rays_grid(
                g, RES, (0, 0), pp, ang, RANGE, parallel=False), 3)))
            t_plain.append(min(time_call(lambda pp=pp, g=occ: cast_rays_grid(
                g, RES, (0, 0), pp, ang, RANGE, parallel=False), 3)))
            if have_irsim:
                x, y, th = float(p[0]), float(p[1]), float(p[2])
                t_ir.append(min(time_call(lambda x=x, y=y, th=th, w=iw: w.raycast_at(
                    x, y, th, ang32, RANGE), 3)))
        t_func, t_sweep, t_dda = np.array(t_func), np.array(t_sweep), np.array(t_dda)
        t_fast, t_plain = np.array(t_fast), np.array(t_plain)

        # batched, 1 and 2 threads
        batch, batch_dda = {}, {}
        err_caster = max(err_caster, float(np.abs(caster.scan_batch(poses, parallel=True) - fast_all).max()))
        for nt in (1, 2):
            if nt > numba.config.NUMBA_NUM_THREADS:
                continue
            numba.set_num_threads(nt)
            ts = time_call(lambda c=caster, pp=poses: c.scan_batch(pp, parallel=True), 7)
            batch[nt] = n_poses * N_BEAMS / float(np.median(ts))
            ts = time_call(lambda g=prep, pp=poses: cast_rays_grid(
                g, RES, (0, 0), pp, ang, RANGE, parallel=True), 7)
            batch_dda[nt] = n_poses * N_BEAMS / float(np.median(ts))
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

        def mrays(t: np.ndarray) -> float:
            return N_BEAMS / float(np.median(t)) / 1e6

        entry = {
            "prepare_s": prep_s,
            "mean_range_m": float(fast_all.mean()),
            "irsim_rects": n_rect,
            "max_abs_err_vs_reference_m": err_ref,
            "max_abs_diff_skip_vs_plain_m": err_plain,
            "max_abs_diff_caster_vs_function_m": err_caster,
            "share_of_scans_by_sweep": sweep_share,
            "max_abs_diff_irsim_vs_ftnav_m": err_irsim,
            "scan_us_median": {"ftnav_scan": float(np.median(t_fast)) * 1e6,
                               "ftnav_sweep": float(np.median(t_sweep)) * 1e6,
                               "ftnav_skip": float(np.median(t_dda)) * 1e6,
                               "ftnav_skip_function": float(np.median(t_func)) * 1e6,
                               "ftnav_plain": float(np.median(t_plain)) * 1e6},
            "scan_us_minmax": {"ftnav_scan": [float(t_fast.min()) * 1e6, float(t_fast.max()) * 1e6],
                               "ftnav_plain": [float(t_plain.min()) * 1e6,
                                               float(t_plain.max()) * 1e6]},
            "mrays_per_s_1core": {"ftnav_scan": mrays(t_fast), "ftnav_sweep": mrays(t_sweep),
                                  "ftnav_skip": mrays(t_dda),
                                  "ftnav_skip_function": mrays(t_func),
                                  "ftnav_plain": mrays(t_plain)},
            "batch_mrays_per_s": {str(k): v / 1e6 for k, v in batch.items()},
            "batch_skip_dda_function_mrays_per_s": {str(k): v / 1e6 for k, v in batch_dda.items()},
        }
        ratio = None
        if have_irsim:
            t_ir = np.array(t_ir)
            entry["scan_us_median"]["irsim_x"] = float(np.median(t_ir)) * 1e6
            entry["scan_us_minmax"]["irsim_x"] = [float(t_ir.min()) * 1e6, float(t_ir.max()) * 1e6]
            entry["mrays_per_s_1core"]["irsim_x"] = mrays(t_ir)
            ratio = float(np.median(t_fast / t_ir))
            entry["ratio_ftnav_scan_over_irsim_median"] = ratio
            entry["ratio_ftnav_skip_over_irsim_median"] = float(np.median(t_dda / t_ir))
            entry["ratio_ftnav_plain_over_irsim_median"] = float(np.median(t_plain / t_ir))
        results["maps"][kind] = entry
        rows.append([kind, entry["mean_range_m"], mrays(t_fast), sweep_share, mrays(t_sweep), mrays(t_dda),
                     mrays(t_func), mrays(t_plain), entry["mrays_per_s_1core"].get("irsim_x"), ratio,
                     entry["batch_mrays_per_s"].get("1"), entry["batch_mrays_per_s"].get("2"),
                     err_ref, err_irsim])
    note = (f"JIT warm-up {warmup_s:.2f} s (excluded); per-scan figures are medians over "
            f"{n_poses} poses, 360 beams each, ratio = median per-scan ftnav time / irsim-x time")
    table = markdown_table(rows, ["map", "mean range m", "ftnav Mrays/s", "share by sweep", "sweep Mrays/s",
                                  "skip DDA Mrays/s", "fn (skip) Mrays/s", "plain DDA Mrays/s", "irsim-x Mrays/s",
                                  "ratio (<1 = ftnav faster)", "batch 1 thr Mrays/s",
                                  "batch 2 thr Mrays/s", "err vs ref m", "|irsim-ftnav| m"])
    table += ("\n\nbatch = 200 poses in one `GridRayCaster.scan_batch` call (each pose as `scan` casts it), "
              "1 and 2 numba threads; the validating `cast_rays_grid` (skip DDA) on the same batch: "
              + "; ".join(f"{k} {v['batch_skip_dda_function_mrays_per_s'].get('1', 0):.3g} / "
                          f"{v['batch_skip_dda_function_mrays_per_s'].get('2', 0):.3g} M rays/s"
                          for k, v in results["maps"].items()))
    results["benchmark"] = ("grid ray casting, 512x512 @ 0.05 m, 360 beams, 10 m: ftnav exact (sweep / DDA) "
                            "vs irsim-x C++ (map as merged rectangles). " + note)
    results["table"] = table
    path = write_result("raycast", results)
    print(note)
    print(table)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
