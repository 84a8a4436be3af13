"""Scale checks: every navigator over many generated and benchmark worlds, and a sensor-noise
sweep. Reports success, collision, timeout (and other) rates with their reasons; a run that
raises is counted and listed, never hidden.

* seeded random worlds: densities 0.05-0.20, with and without a dynamic obstacle;
* the 300 BARN worlds (when the data folder is found: ``--barn DIR``, ``FTNAV_BARN_DIR`` or
  ``../shared/data/barn``);
* laser and wheel noise at 1x, 2x, 4x and 8x the defaults on random worlds.

Runs go through :mod:`ftnav.experiments.batch` (resumable, results under
``benchmarks/results/scale_runs/``) on a process pool. ``--quick`` runs a small subset.
"""

from __future__ import annotations

import os

# one numba thread per worker process: the MPPI kernels' thread pool on a loaded 2-core machine
# cost ~25 ms of wall time per call whatever the batch (benchmarks/bench_mppi_scale.py)
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS_DIR, machine_info, markdown_table, write_result  # noqa: E402

from ftnav.experiments.batch import FaultSpec, Job, run_batch, summarize  # noqa: E402
from ftnav.experiments.suites import WorldSpec, suite_worlds  # noqa: E402

NAVIGATORS = ("goto", "gap", "neural", "dwa", "planned", "mppi", "planned+mppi")


def random_specs(n: int, densities=(0.05, 0.1, 0.15, 0.2)) -> list[WorldSpec]:
    out = []
    for i in range(n):
        d = densities[i % len(densities)]
        dyn = (i // len(densities)) % 2
        out.append(WorldSpec("random", f"rand-d{d:.2f}-dyn{dyn}-{i:03d}", "random", (5000 + i, d, dyn)))
    return out


def noise_jobs(n: int, navigators, factors=(1, 2, 4, 8)) -> list[Job]:
    jobs = []
    for f in factors:
        for i in range(n):
            w = WorldSpec("noise", f"noise-x{f}-{i:03d}", "random_noise", (7000 + i, 0.1, 0, f))
            jobs += [Job(w, nav, 0, FaultSpec()) for nav in navigators]
    return jobs


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--barn", default=None)
    ap.add_argument("--navigators", default=",".join(NAVIGATORS))
    ap.add_argument("--n-random", type=int, default=None,
                    help="random worlds (seeds 5000 + i; default 80, --quick 8); half of them with a moving obstacle")
    ap.add_argument("--n-noise", type=int, default=None, help="worlds per noise factor (default 20, --quick 3)")
    ap.add_argument("--barn-worlds", default=None,
                    help="BARN selection, e.g. 'public' or '0:300:30' (default all 300, --quick the first 10)")
    ap.add_argument("--out", default=None, help="records folder (default benchmarks/results/scale_runs[_quick])")
    ap.add_argument("--label", default="", help="result name suffix: scale[_quick][_LABEL].json")
    ap.add_argument("--report-only", action="store_true",
                    help="run nothing: the tables from the records already in --out for these jobs; the "
                         "jobs without a record are counted per suite and navigator in the result")
    ap.add_argument("--accept-other-builds", action="store_true",
                    help="keep run records made by another ftnav build (the builds are listed in the result)")
    args = ap.parse_args()
    navs = [n for n in args.navigators.split(",") if n]
    n_random = args.n_random if args.n_random is not None else (8 if args.quick else 80)
    n_noise = args.n_noise if args.n_noise is not None else (3 if args.quick else 20)
    barn = args.barn or os.environ.get("FTNAV_BARN_DIR")
    if barn is None:
        cand = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "barn"
        barn = str(cand) if cand.exists() else None
    jobs = [Job(w, nav, 0, FaultSpec()) for w in random_specs(n_random) for nav in navs]
    jobs += noise_jobs(n_noise, navs)
    barn_worlds = []
    if barn:
        if args.barn_worlds is not None:
            barn_worlds = suite_worlds("barn", None, barn, select=args.barn_worlds)
        else:
            barn_worlds = suite_worlds("barn", 10 if args.quick else None, barn)
        jobs += [Job(w, nav, 0, FaultSpec(), barn) for w in barn_worlds for nav in navs]
    out = Path(args.out) if args.out else RESULTS_DIR / ("scale_runs_quick" if args.quick else "scale_runs")
    from ftnav.experiments.batch import build_id, load_records

    keys = {j.key for j in jobs}
    already = len({r["key"] for r in load_records(out)
                   if args.accept_other_builds or r.get("build") == build_id()} & keys)
    t0 = time.perf_counter()
    missing: dict[str, int] = {}
    if args.report_only:
        by_key = {r["key"]: r for r in load_records(out)
                  if args.accept_other_builds or r.get("build") == build_id()}
        recs = [by_key[j.key] for j in jobs if j.key in by_key]
        for j in jobs:
            if j.key not in by_key:
                k = f"{j.world.suite}|{j.navigator}"
                missing[k] = missing.get(k, 0) + 1
    else:
        recs = run_batch(jobs, out, workers=args.workers, progress=sys.stderr.isatty(),
                         accept_other_builds=args.accept_other_builds)
    wall = time.perf_counter() - t0
    groups = {}
    for r in recs:
        suite = r["suite"]
        if suite == "noise":
            suite = "noise x" + r["world"].split("-x")[1].split("-")[0]
        elif suite == "random":
            suite = "random dyn" if "dyn1" in r["world"] else "random static"
        groups.setdefault(suite, []).append(r)
    rows = []
    for suite, rs in sorted(groups.items()):
        summ = summarize(rs)
        if suite == "barn":
            from ftnav.experiments.barn_suite import barn_summary

            summ = barn_summary(rs, summ)
        for s in summ:
            rows.append(
                [
                    suite,
                    s["navigator"],
                    s["runs"],
                    s["success"],
                    s["collision"],
                    s["timeout"],
                    s["other"],
                    s["path_length_m"],
                    s.get("barn_score"),
                    s["outcomes"],
                ]
            )
    exceptions = [{"key": r["key"], "reason": r.get("reason")} for r in recs if r["outcome"] == "exception"]
    table = markdown_table(
        rows,
        [
            "suite",
            "navigator",
            "runs",
            "success",
            "collision",
            "timeout",
            "other",
            "mean path (m, successes)",
            "BARN score",
            "outcomes",
        ],
    )
    write_result(
        ("scale_quick" if args.quick else "scale") + (f"_{args.label}" if args.label else ""),
        {
            "benchmark": "scale checks: navigators x worlds, outcome rates",
            "command": " ".join(sys.argv),
            "sizes": {"random_worlds": n_random, "noise_worlds_per_factor": n_noise,
                      "barn_worlds": [w.arg for w in barn_worlds]},
            "load_average_at_end": list(os.getloadavg()),
            "machine": machine_info(),
            "runs": len(recs),
            "wall_s": wall,
            "resumed_runs": already,
            "builds": dict(sorted(Counter(str(r.get("build")) for r in recs).items())),
            "build_of_this_run": build_id(),
            "exceptions": exceptions,
            "jobs": len(jobs),
            "missing_jobs": dict(sorted(missing.items())),
            "barn_dir_found": bool(barn),
            "table": table,
            "rows": rows,
        },
    )
    print(table)
    print(f"{len(recs)} runs ({already} resumed from earlier records) in {wall:.0f} s; {len(exceptions)} raised"
          + (f"; {sum(missing.values())} of {len(jobs)} jobs without a record" if missing else ""))
    return 0 if not exceptions else 1


if __name__ == "__main__":
    sys.exit(main())
