"""Batch evaluation: every (world, navigator, seed, fault) of a suite, resumable, on a
process pool or a Dask cluster.

Each finished run is written atomically to ``OUT/runs/<key>.json`` before anything else
happens, so a batch killed mid-way loses nothing already finished, and re-running the same
command skips those runs. The tidy table ``OUT/results.csv`` (and ``results.parquet`` when
pyarrow is installed) and ``OUT/summary.csv`` are rebuilt from the run records at the end,
atomically. A run that raises is recorded with outcome ``exception`` and its message: the
batch never dies because one run did, but such a record is retried by the next run of the
batch (unless ``keep_errors``), and the CLI exits with status 1 while any remains.

A record's key names the world, navigator, seed and fault, and for a world built from a data
folder (BARN) a fingerprint of the files the world was built from: fixing or replacing
``--data`` recomputes those runs. One batch at a time writes a results folder: a second one on
the same folder is refused (``OUT/.lock``, released when the first ends or dies).
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import math
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ftnav.errors import InputError
from ftnav.experiments.suites import WorldSpec
from ftnav.fileio import atomic_write_bytes, atomic_write_text
from ftnav.metrics import METRIC_KEYS

__all__ = [
    "FaultSpec",
    "Job",
    "parse_faults",
    "parse_seeds",
    "make_jobs",
    "run_job",
    "job_scenario",
    "variant_params",
    "variant_navigator",
    "run_jobs_batched",
    "split_batched",
    "run_batch",
    "summarize",
    "load_records",
]

RESULT_KEYS = METRIC_KEYS


@dataclass(frozen=True, slots=True)
class FaultSpec:
    """``wheel`` in ``none``, ``left``, ``right``, ``both``; ``bias_mps`` from ``onset_s``."""

    wheel: str = "none"
    bias_mps: float = 0.0
    onset_s: float = 0.0
    accommodate: bool = False

    @property
    def label(self) -> str:
        if self.wheel == "none":
            return "none"
        return f"{self.wheel}:{self.bias_mps:g}@{self.onset_s:g}" + ("+acc" if self.accommodate else "")


def parse_faults(text: str | None) -> list[FaultSpec]:
    """``none,both:0.2@60,left:0.1@30+acc`` -> fault specs (``+acc`` turns accommodation on).

    >>> [f.label for f in parse_faults("none,both:0.2@60+acc")]
    ['none', 'both:0.2@60+acc']
    """
    if not text:
        return [FaultSpec()]
    out = []
    for part in text.split(","):
        part = part.strip()
        if part == "none":
            out.append(FaultSpec())
            continue
        acc = part.endswith("+acc")
        body = part[:-4] if acc else part
        try:
            wheel, rest = body.split(":")
            mag, onset = rest.split("@")
            f = FaultSpec(wheel, float(mag), float(onset), acc)
        except ValueError:
            raise InputError("--faults", part, "expected WHEEL:BIAS@ONSET[+acc], e.g. both:0.2@60") from None
        if wheel not in ("left", "right", "both") or not (math.isfinite(f.bias_mps) and f.onset_s >= 0):
            raise InputError("--faults", part, "wheel must be left, right or both; onset >= 0")
        out.append(f)
    return out


def parse_seeds(text: str) -> list[int]:
    """``A:B`` (B exclusive) or a comma list.

    >>> parse_seeds("0:3"), parse_seeds("5,7")
    ([0, 1, 2], [5, 7])
    """
    try:
        if ":" in text:
            a, b = (int(x) for x in text.split(":"))
            seeds = list(range(a, b))
        else:
            seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise InputError("--seeds", text, "expected A:B or a comma-separated list of integers") from None
    if not seeds or min(seeds) < 0:
        raise InputError("--seeds", text, "needs at least one seed, all >= 0")
    return seeds


NAVIGATOR_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    # planner + controller, as Nav2 composes them
    "planned+mppi": ("planned", {"follower": "mppi"}),
}
"""Job navigator names that stand for a registered navigator with parameters."""

VARIANT_OWN_WORLD_PARAMS: dict[str, dict[str, Any]] = {
    # issue #16, session 8 (README): margins as costs, moving obstacles left to the follower
    # (kept out of the blocked-path check and of the plan), a quicker initial turn, no backing,
    # the follower's tracker with the mppi navigator's four options, the follower's yield rule;
    # session 8 (chosen on held-out seeds 9000+, README): only cells the tracker saw free are
    # left to the follower, the yield's side counts the turn and the yield goes on to its point
    "planned+mppi": {"planner": "costmap", "moving_obstacles_to_follower": True,
                     "moving_obstacles_out_of_plan": True, "moving_plan_seen_free_only": True,
                     "spin_w_radps": 1.0,
                     "follower_params": {"vx_min_mps": 0.0, "tracker_keep_cut_moving": True,
                                         "tracker_coast_unseen_s": 4.0, "tracker_reconfirm_s": 3.0,
                                         "tracker_associate_moving_only": True,
                                         "yield_time_s": 3.0, "yield_hold_s": 3.0,
                                         "yield_heading_aware": True, "yield_until_reached": True}},
}
"""A variant's further params in worlds without their own navigator params (random and the other
generated worlds; a BARN world keeps BARN's, :func:`job_scenario`)."""


def variant_navigator(name: str, barn: bool = False) -> tuple[str, dict[str, Any]]:
    """The base navigator and params of the variant ``name`` outside BARN (``barn`` False: its
    :data:`NAVIGATOR_VARIANTS` params with :data:`VARIANT_OWN_WORLD_PARAMS`) or in a BARN world
    before the world's own params (``barn`` True: :data:`NAVIGATOR_VARIANTS` only).

    >>> variant_navigator("planned+mppi", barn=True)
    ('planned', {'follower': 'mppi'})
    >>> variant_navigator("planned+mppi")[1]["planner"]
    'costmap'
    """
    base, params = NAVIGATOR_VARIANTS[name]
    params = dict(params)
    if not barn:
        params.update(VARIANT_OWN_WORLD_PARAMS.get(name, {}))
    return base, params


@dataclass(frozen=True, slots=True)
class Job:
    world: WorldSpec
    navigator: str
    seed: int
    fault: FaultSpec
    barn_dir: str | None = None

    @property
    def key(self) -> str:
        raw = f"{self.world.suite}|{self.world.world_id}|{self.navigator}|{self.seed}|{self.fault.label}"
        data = world_data_fingerprint(self.world, self.barn_dir)
        if data:
            raw += f"|data:{data}"
        h = hashlib.sha1(raw.encode()).hexdigest()[:10]
        safe = (
            f"{self.world.world_id}__{self.navigator}__s{self.seed}__{self.fault.label}".replace(":", "-")
            .replace("@", "at")
            .replace("+", "p")
        )
        return f"{safe}__{h}"


def variant_params(base_params: dict[str, Any], variant: dict[str, Any]) -> dict[str, Any]:
    """A variant's navigator params over a world's own params for the base navigator (BARN's
    :data:`~ftnav.experiments.barn_suite.BARN_NAVIGATOR_PARAMS`): the variant's keys win, and a
    variant that names another ``follower`` drops the base's ``follower_params`` (they belong to
    the base's follower).

    >>> variant_params({"planner": "se2", "follower": "rpp", "follower_params": {"a": 1}}, {"follower": "mppi"})
    {'planner': 'se2', 'follower': 'mppi'}
    """
    out = dict(base_params)
    if "follower" in variant and variant["follower"] != out.get("follower") and "follower_params" not in variant:
        out.pop("follower_params", None)
    out.update(variant)
    return out


def job_scenario(job: Job) -> Any:
    """The scenario a job runs: its world with the job's navigator; a variant of
    :data:`NAVIGATOR_VARIANTS` is its base navigator with the variant's params (in a BARN world
    over that world's params for the base navigator, see :func:`variant_params`)."""
    if job.navigator in NAVIGATOR_VARIANTS:
        base, params = variant_navigator(job.navigator, barn=job.world.kind == "barn")
        sc = job.world.build(job.barn_dir, base)
        if job.world.kind == "barn":
            params = variant_params(dict(sc.model.navigator.params), params)
        return sc.with_navigator(base, params)
    sc = job.world.build(job.barn_dir, job.navigator)
    return sc if sc.model.navigator.name == job.navigator else sc.with_navigator(job.navigator)


@functools.lru_cache(maxsize=4096)
def _files_fingerprint(stamped: tuple[tuple[str, int, int], ...]) -> str:
    # keyed on (path, size, mtime) so that a file changed in place is read again
    h = hashlib.sha1()
    for p, _, _ in stamped:
        try:
            h.update(Path(p).read_bytes())
        except OSError:
            h.update(b"<missing>")
    return h.hexdigest()[:10]


def _stamp(p: Path) -> tuple[str, int, int]:
    try:
        st = p.stat()
        return (str(p), st.st_size, st.st_mtime_ns)
    except OSError:
        return (str(p), -1, -1)


def world_data_fingerprint(world: WorldSpec, barn_dir: str | None) -> str:
    """A fingerprint of the data files a world is built from ("" for worlds built from the
    package alone, which the build id covers): for BARN world N, its cylinder, grid and path
    files in the data folder."""
    if world.kind != "barn":
        return ""
    import os

    root = Path(barn_dir or os.environ.get("FTNAV_BARN_DIR") or ".").resolve()
    n = int(world.arg)
    files = (root / "cylinders" / f"world_{n}.csv", root / "grids" / f"grid_{n}.txt",
             root / "path_files" / f"path_{n}.npy")
    return _files_fingerprint(tuple(_stamp(f) for f in files))


class BatchLocked(InputError):
    """Another batch is writing the same results folder."""


class _FolderLock:
    """An exclusive ``flock`` on ``OUT/.lock`` for the life of one batch (the kernel releases
    it when the process ends, also when it is killed)."""

    def __init__(self, out: Path) -> None:
        self.path = out / ".lock"
        self._f: Any = None

    def __enter__(self) -> _FolderLock:
        import fcntl
        import os

        self._f = open(self.path, "a+")  # noqa: SIM115 - held open for the batch's life
        try:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._f.seek(0)
            holder = self._f.read().strip() or "another process"
            self._f.close()
            raise BatchLocked(str(self.path.parent), "--out",
                              f"another batch ({holder}) is writing this folder; wait for it to end "
                              "or use another --out") from None
        self._f.seek(0)
        self._f.truncate()
        self._f.write(f"pid {os.getpid()}")
        self._f.flush()
        return self

    def __exit__(self, *exc: object) -> None:
        import fcntl

        if self._f is not None:
            self._f.truncate(0)
            fcntl.flock(self._f.fileno(), fcntl.LOCK_UN)
            self._f.close()


def make_jobs(
    worlds: list[WorldSpec],
    navigators: list[str],
    seeds: list[int],
    faults: list[FaultSpec],
    barn_dir: str | None = None,
) -> list[Job]:
    return [Job(w, n, s, f, barn_dir) for w in worlds for n in navigators for s in seeds for f in faults]


def _apply_fault(sc: Any, f: FaultSpec) -> Any:
    if f.wheel == "none":
        return sc
    bl = f.bias_mps if f.wheel in ("left", "both") else 0.0
    br = f.bias_mps if f.wheel in ("right", "both") else 0.0
    m = sc.model.model_dump()
    m["faults"] = [{"onset_s": f.onset_s, "bias_left_mps": bl, "bias_right_mps": br}]
    m["diagnosis"] = {"enabled": True, "accommodate": f.accommodate, "params": m.get("diagnosis", {}).get("params", {})}
    from ftnav.scenario import scenario_from_dict

    return scenario_from_dict(m, sc.source)


@functools.lru_cache(maxsize=1)
def build_id() -> str:
    """Fingerprint (12 hex digits) of the installed ftnav: a SHA-1 over the package's code,
    packaged weights and scenarios. Every run record carries it; a batch resumed with another
    build recomputes the records of the old one (their numbers could differ)."""
    import ftnav

    root = Path(ftnav.__file__).resolve().parent
    h = hashlib.sha1()
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.suffix in (".py", ".npz", ".yaml", ".yml", ".json") and "__pycache__" not in p.parts:
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:12]


def run_job(job: Job, on_step: Any = None) -> dict[str, Any]:
    """Run one job and return its tidy record (never raises); ``on_step`` goes to ``run``."""
    t0 = time.perf_counter()
    rec: dict[str, Any] = {
        "build": build_id(),
        "suite": job.world.suite,
        "world": job.world.world_id,
        "navigator": job.navigator,
        "seed": job.seed,
        "fault": job.fault.label,
        "key": job.key,
    }
    try:
        from ftnav.metrics import compute_metrics
        from ftnav.sim.loop import run

        sc = _apply_fault(job_scenario(job), job.fault)
        res = run(sc, seed=job.seed, record_telemetry=job.fault.wheel != "none", on_step=on_step)
        m = compute_metrics(res)
        rec.update({k: m[k] for k in RESULT_KEYS})
        if job.fault.wheel != "none":
            det = res.log.telemetry("diag", "detection_time_s")
            dt = float(det[-1]) if det is not None and len(det) and math.isfinite(float(det[-1])) else math.nan
            rec["detection_delay_s"] = dt - job.fault.onset_s if math.isfinite(dt) else math.nan
        if job.world.kind == "barn":
            from ftnav.experiments.barn_suite import barn_record_score

            rec.update(barn_record_score(job.world.arg, m, job.barn_dir, result=res))
    except Exception as e:  # noqa: BLE001 - a batch records every failure and goes on
        rec.update(
            {
                "success": False,
                "collided": False,
                "outcome": "exception",
                "reason": f"{type(e).__name__}: {e}".splitlines()[0][:300],
                "traceback": traceback.format_exc(limit=6),
            }
        )
    rec["wall_time_s"] = time.perf_counter() - t0
    return rec


# -- the batched simulator's path -----------------------------------------------------------------
def split_batched(jobs: list[Job]) -> tuple[list[Job], list[Job]]:
    """Jobs :func:`run_jobs_batched` takes (a navigator with a batched form, no fault, so no
    diagnosis layer) and the others."""
    from ftnav.sim.batch import BATCHED_NAVIGATORS

    take = [j for j in jobs if j.navigator in BATCHED_NAVIGATORS and j.fault.wheel == "none"]
    ids = {id(j) for j in take}
    return take, [j for j in jobs if id(j) not in ids]


def run_jobs_batched(jobs: list[Job]) -> list[dict[str, Any]]:
    """The records :func:`run_job` makes for ``jobs``, computed on the batched simulator
    (:func:`ftnav.sim.batch.run_batch`, one call per navigator): its runs equal the single
    runs bit for bit, so the records are the same except ``wall_time_s`` (the batch's time shared
    equally). Jobs whose world the batched simulator cannot take (dynamic obstacles, a depth
    camera, diagnosis) or that fail to build run through :func:`run_job`."""
    from ftnav.metrics import compute_metrics
    from ftnav.sim.batch import BatchSimulator
    from ftnav.sim.batch import run_batch as sim_run_batch

    out: list[dict[str, Any]] = []
    by_nav: dict[str, list[tuple[Job, Any]]] = {}
    for j in jobs:
        try:
            sc = j.world.build(j.barn_dir, j.navigator)
            sc = sc.with_navigator(j.navigator) if sc.model.navigator.name != j.navigator else sc
            BatchSimulator(sc)  # raises for what it cannot simulate
        except Exception:  # noqa: BLE001 - run_job records the failure or runs it the usual way
            out.append(run_job(j))
            continue
        by_nav.setdefault(j.navigator, []).append((j, sc))
    for nav, pairs in by_nav.items():
        t0 = time.perf_counter()
        try:
            results = sim_run_batch([sc for _, sc in pairs], [j.seed for j, _ in pairs], navigator=nav)
        except InputError:
            out.extend(run_job(j) for j, _ in pairs)
            continue
        share = (time.perf_counter() - t0) / len(pairs)
        for (j, _), res in zip(pairs, results, strict=True):
            rec: dict[str, Any] = {"build": build_id(), "suite": j.world.suite, "world": j.world.world_id,
                                   "navigator": j.navigator, "seed": j.seed, "fault": j.fault.label, "key": j.key}
            m = compute_metrics(res)
            rec.update({k: m[k] for k in RESULT_KEYS})
            if j.world.kind == "barn":
                from ftnav.experiments.barn_suite import barn_record_score

                rec.update(barn_record_score(j.world.arg, m, j.barn_dir, result=res))
            rec["wall_time_s"] = share
            out.append(rec)
    return out


BATCH_CHUNK = 32
"""Jobs per batched-simulator call in ``ftnav batch``: each chunk's records are written when it
ends, so a killed batch keeps every finished chunk (a resume recomputes only the rest)."""


def _batched_in_chunks(jobs: list[Job], size: int = BATCH_CHUNK) -> Iterator[dict[str, Any]]:
    for i in range(0, len(jobs), size):
        yield from run_jobs_batched(jobs[i:i + size])


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def load_records(out: str | Path) -> list[dict[str, Any]]:
    """Every valid run record under ``OUT/runs`` (corrupt or partial files are ignored and will
    be recomputed)."""
    recs = []
    for p in sorted((Path(out) / "runs").glob("*.json")):
        try:
            r = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        if isinstance(r, dict) and "key" in r and "outcome" in r:
            recs.append(r)
    return recs


def run_batch(
    jobs: list[Job],
    out: str | Path,
    workers: int = 1,
    scheduler: str | None = None,
    progress: bool = True,
    on_record: Callable[[dict[str, Any]], None] | None = None,
    in_process: bool | None = None,
    accept_other_builds: bool = False,
    keep_errors: bool = False,
    on_step: Callable[[Any], Any] | None = None,
    batched: bool = True,
) -> list[dict[str, Any]]:
    """Run ``jobs`` not yet recorded under ``out``; returns every record of these jobs.

    A record counts as done only when it was made by this ftnav build (:func:`build_id`),
    unless ``accept_other_builds``, and when its run did not raise, unless ``keep_errors``.
    Without a scheduler the runs go to a pool of ``workers`` processes, or, when ``in_process``
    (default: ``workers <= 1``), in this process, one after another. Unless ``batched`` is False
    (``ftnav batch --no-batched``) or a scheduler or ``on_step`` is given, the jobs of a navigator
    with a batched form (no fault) run all at once in this process on the batched simulator
    (:func:`run_jobs_batched`, the same records but ``wall_time_s``), while the others go to the
    workers. Raises :class:`BatchLocked` when another batch holds ``out``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(str(out), "--out", "is a file, not a folder")
    (out / "runs").mkdir(parents=True, exist_ok=True)
    with _FolderLock(out):
        return _run_batch_locked(jobs, out, workers, scheduler, progress, on_record, in_process,
                                 accept_other_builds, keep_errors, on_step, batched)


def _run_batch_locked(jobs: list[Job], out: Path, workers: int, scheduler: str | None, progress: bool,
                      on_record: Callable[[dict[str, Any]], None] | None, in_process: bool | None,
                      accept_other_builds: bool, keep_errors: bool,
                      on_step: Callable[[Any], Any] | None, batched: bool = True) -> list[dict[str, Any]]:
    build = build_id()
    old = load_records(out)
    done = {r["key"] for r in old if (accept_other_builds or r.get("build") == build)
            and (keep_errors or r.get("outcome") != "exception")}
    retried = sum(1 for r in old if r.get("outcome") == "exception" and r["key"] not in done)
    if retried:
        print(f"batch: {retried} run(s) recorded as raising are retried (keep them with --keep-errors)",
              file=sys.stderr)
    keys = {j.key for j in jobs}
    stale = sum(1 for r in old if r["key"] in keys and r["key"] not in done and r.get("outcome") != "exception")
    if stale:
        print(f"batch: {stale} record(s) in {out} were made by another ftnav build and are recomputed "
              "(accept them with --accept-other-builds)", file=sys.stderr)
    todo = [j for j in jobs if j.key not in done]
    atomic_write_text(
        out / "batch.json",
        json.dumps(
            {"jobs": len(jobs), "todo_at_start": len(todo), "workers": workers, "scheduler": scheduler,
             "build": build}, indent=2
        ),
    )
    bar = None
    if progress:
        from ftnav.progress import Progress

        bar = Progress(len(jobs), "batch", initial=len(jobs) - len(todo), unit="run")

    def store(rec: dict[str, Any]) -> None:
        job_key = rec["key"]
        atomic_write_text(
            out / "runs" / f"{job_key}.json", json.dumps({k: _clean(v) for k, v in rec.items()}, indent=1)
        )
        if bar is not None:
            bar.update(1)
        if on_record is not None:
            on_record(rec)

    try:
        live = (None, True) if on_step is not None else (scheduler, workers <= 1 if in_process is None else in_process)
        # on_step (live view): here, one by one
        for rec in _execute(todo, workers, *live, on_step=on_step, batched=batched):
            store(rec)
    finally:
        if bar is not None:
            bar.close()
    records = [r for r in load_records(out) if r["key"] in keys]
    write_tables(records, out)
    return records


def _execute(
    todo: list[Job], workers: int, scheduler: str | None, in_process: bool, on_step: Any = None,
    batched: bool = True,
) -> Iterable[dict[str, Any]]:
    if not todo:
        return
    if scheduler:
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise InputError("--scheduler", scheduler, "needs dask.distributed: pip install 'ftnav[dask]'") from None
        with Client(scheduler) as client:
            futures = [client.submit(run_job, j, pure=False) for j in todo]
            for fut in as_completed(futures):
                yield fut.result()
        return
    if in_process:
        if on_step is not None:  # streamed live: every run here, one after another
            for j in todo:
                yield run_job(j, on_step)
            return
        take, rest = split_batched(todo) if batched else ([], todo)
        if take:
            yield from _batched_in_chunks(take)
        for j in rest:
            yield run_job(j)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures import as_completed as fut_done

    take, rest = split_batched(todo) if batched else ([], todo)
    if not rest:
        yield from _batched_in_chunks(take)
        return
    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx) as ex:
        futs = [ex.submit(run_job, j) for j in rest]
        if take:  # the batched jobs here while the workers run the others
            yield from _batched_in_chunks(take)
        for f in fut_done(futs):
            yield f.result()


def summarize(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (navigator, fault): counts and rates of outcomes, means of the metrics over
    the successful runs."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault((r["navigator"], r.get("fault", "none")), []).append(r)
    rows = []
    for (nav, fault), rs in sorted(groups.items()):
        n = len(rs)
        ok = [r for r in rs if r.get("success")]

        def mean(key: str, pool: list[dict[str, Any]] = ok) -> float:
            vals = [
                r[key]
                for r in pool
                if isinstance(r.get(key), (int, float)) and r.get(key) is not None and math.isfinite(r[key])
            ]
            return sum(vals) / len(vals) if vals else math.nan

        outcomes: dict[str, int] = {}
        for r in rs:
            outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
        rows.append(
            {
                "navigator": nav,
                "fault": fault,
                "runs": n,
                "success": len(ok) / n,
                "collision": outcomes.get("collision", 0) / n,
                "timeout": outcomes.get("timeout", 0) / n,
                "other": (n - len(ok) - outcomes.get("collision", 0) - outcomes.get("timeout", 0)) / n,
                "path_length_m": mean("path_length_m"),
                "sm1_m": mean("sm1_m"),
                "sm2_m": mean("sm2_m"),
                "tbe": mean("tbe"),
                "time_s": mean("time_s"),
                "outcomes": ";".join(f"{k}={v}" for k, v in sorted(outcomes.items())),
            }
        )
    return rows


def _csv_bytes(rows: list[dict[str, Any]]) -> bytes:
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys and k != "traceback":
                keys.append(k)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})
    return buf.getvalue().encode()


def write_tables(records: list[dict[str, Any]], out: Path) -> None:
    records = sorted(records, key=lambda r: (r["world"], r["navigator"], r["seed"], r.get("fault", "")))
    atomic_write_bytes(out / "results.csv", _csv_bytes(records))
    rows = summarize(records)
    if any(r.get("suite") == "barn" for r in records):
        from ftnav.experiments.barn_suite import barn_summary

        rows = barn_summary([r for r in records if r.get("suite") == "barn"], rows)
    atomic_write_bytes(out / "summary.csv", _csv_bytes(rows))
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    cols: dict[str, list[Any]] = {}
    keys = sorted({k for r in records for k in r if k != "traceback"})
    for k in keys:
        cols[k] = [r.get(k) for r in records]
    table = pa.table(
        {
            k: pa.array([None if v is None else (str(v) if k in ("reason",) else v) for v in vals])
            for k, vals in cols.items()
        }
    )
    buf = pa.BufferOutputStream()
    pq.write_table(table, buf)
    atomic_write_bytes(out / "results.parquet", buf.getvalue().to_pybytes())
