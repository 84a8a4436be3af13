import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftnav.errors import InputError
from ftnav.experiments.batch import (
    make_jobs,
    parse_faults,
    parse_seeds,
    run_batch,
    run_job,
    summarize,
)
from ftnav.experiments.suites import suite_worlds


def _jobs(n_worlds=2, seeds="0:2"):
    return make_jobs(suite_worlds("random", n_worlds), ["goto", "dwa"], parse_seeds(seeds), parse_faults("none"))


def test_parse_errors():
    with pytest.raises(InputError):
        parse_seeds("a:b")
    with pytest.raises(InputError):
        parse_faults("middle:0.2@3")
    assert [f.label for f in parse_faults("left:0.1@30+acc,none")] == ["left:0.1@30+acc", "none"]


def test_batch_writes_tables_and_resumes_without_recomputing(tmp_path):
    jobs = _jobs()
    recs = run_batch(jobs, tmp_path, workers=1, progress=False)
    assert len(recs) == len(jobs) == 8
    assert all(r["outcome"] != "exception" for r in recs), [r.get("reason") for r in recs]
    rows = list(csv.DictReader((tmp_path / "results.csv").read_text().splitlines()))
    assert len(rows) == 8 and {"success", "path_length_m", "sm1_m", "tbe", "navigator", "seed"} <= set(rows[0])
    assert (tmp_path / "results.parquet").exists()
    mtimes = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*.json")}
    seen = []
    run_batch(jobs, tmp_path, workers=1, progress=False, on_record=seen.append)
    assert seen == []  # nothing recomputed
    assert mtimes == {p.name: p.stat().st_mtime_ns for p in (tmp_path / "runs").glob("*.json")}
    summ = summarize(recs)
    assert {r["navigator"] for r in summ} == {"goto", "dwa"}
    assert all(0 <= r["success"] <= 1 for r in summ)


def test_a_corrupt_record_is_recomputed(tmp_path):
    jobs = _jobs(1, "0:1")
    run_batch(jobs, tmp_path, progress=False)
    victim = sorted((tmp_path / "runs").glob("*.json"))[0]
    victim.write_text('{"key": "trunc')  # a torn write from some other tool
    seen = []
    recs = run_batch(jobs, tmp_path, progress=False, on_record=seen.append)
    assert len(seen) == 1 and len(recs) == len(jobs)
    json.loads(victim.read_text())


def test_run_job_records_exceptions_instead_of_raising():
    from ftnav.experiments.batch import FaultSpec, Job
    from ftnav.experiments.suites import WorldSpec

    rec = run_job(Job(WorldSpec("paper", "nope", "builtin", "no_such_scenario"), "gap", 0, FaultSpec()))
    assert rec["outcome"] == "exception" and "no_such_scenario" in rec["reason"]


def test_killed_batch_resumes_and_loses_nothing(tmp_path):
    out = tmp_path / "b"
    cmd = [
        sys.executable,
        "-m",
        "ftnav.cli",
        "batch",
        "random",
        "--limit",
        "4",
        "--navigators",
        "goto,dwa",
        "--seeds",
        "0:3",
        "--workers",
        "1",
        "--out",
        str(out),
        "--no-progress",
        "--no-batched",  # one record per run; the batched path writes per chunk (test below)
    ]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 120
    while (
        time.time() < deadline and len(list((out / "runs").glob("*.json"))) < 3
        if out.exists()
        else time.time() < deadline
    ):
        time.sleep(0.2)
        if p.poll() is not None:
            break
    p.send_signal(signal.SIGKILL)
    p.wait()
    before = {q.name: q.read_bytes() for q in (out / "runs").glob("*.json")}
    assert 0 < len(before) < 24
    for content in before.values():
        json.loads(content)  # every record on disk is complete
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    after = {q.name: q.read_bytes() for q in (out / "runs").glob("*.json")}
    assert len(after) == 24
    assert all(after[k] == v for k, v in before.items())  # finished runs untouched
    assert len(list(csv.DictReader((out / "results.csv").read_text().splitlines()))) == 24


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        recs = run_batch(_jobs(1, "0:1"), tmp_path, scheduler=cluster.scheduler_address, progress=False)
    assert len(recs) == 2 and all(r["outcome"] != "exception" for r in recs)
    assert Path(tmp_path / "summary.csv").exists()


def test_a_process_pool_gives_the_in_process_records(tmp_path):
    """Two spawned worker processes compute what one in-process loop computes (same seeds)."""
    jobs = _jobs(1, "0:2")
    here = {r["key"]: r for r in run_batch(jobs, tmp_path / "a", workers=1, progress=False)}
    pool = {r["key"]: r for r in run_batch(jobs, tmp_path / "b", workers=2, progress=False, in_process=False)}
    assert here.keys() == pool.keys()
    for k, r in here.items():
        for m in ("outcome", "path_length_m", "time_s", "sm1_m"):
            assert pool[k][m] == r[m], (k, m)


def test_records_of_another_build_are_recomputed(tmp_path, capsys):
    jobs = _jobs(1, "0:1")
    run_batch(jobs, tmp_path, progress=False)
    files = sorted((tmp_path / "runs").glob("*.json"))
    assert all(json.loads(p.read_text())["build"] for p in files)
    victim = files[0]
    rec = json.loads(victim.read_text())
    rec["build"], rec["path_length_m"] = "0123456789ab", -1.0  # as if an older ftnav had made it
    victim.write_text(json.dumps(rec))
    seen = []
    run_batch(jobs, tmp_path, progress=False, accept_other_builds=True, on_record=seen.append)
    assert seen == []  # accepted as it is
    recs = run_batch(jobs, tmp_path, progress=False, on_record=seen.append)
    assert [r["key"] for r in seen] == [rec["key"]]
    assert "another ftnav build" in capsys.readouterr().err
    assert all(r["path_length_m"] != -1.0 for r in recs)


def _barn_copy(tmp_path, n=2):
    import os
    import shutil

    default = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "barn"
    src = Path(os.environ.get("FTNAV_BARN_DIR") or default)
    if not src.exists():
        pytest.skip("shared BARN data not found at ../shared/data/barn")
    dst = tmp_path / "barn"
    for sub in ("cylinders", "grids", "path_files"):
        (dst / sub).mkdir(parents=True)
    for i in range(n):
        for rel in (f"cylinders/world_{i}.csv", f"grids/grid_{i}.txt", f"path_files/path_{i}.npy"):
            shutil.copy(src / rel, dst / rel)
    for f in src.iterdir():
        if f.is_file():
            shutil.copy(f, dst / f.name)
    return dst


def test_error_records_are_retried_and_a_data_fix_recomputes(tmp_path):
    data = _barn_copy(tmp_path, 1)
    good = (data / "cylinders" / "world_0.csv").read_bytes()
    (data / "cylinders" / "world_0.csv").write_text("this is not a cylinder file\n")
    jobs = make_jobs(suite_worlds("barn", 1, str(data)), ["goto"], [0], parse_faults("none"), str(data))
    out = tmp_path / "out"
    recs = run_batch(jobs, out, progress=False)
    assert [r["outcome"] for r in recs] == ["exception"]
    seen = []
    run_batch(jobs, out, progress=False, on_record=seen.append, keep_errors=True)
    assert seen == []  # kept on request
    run_batch(jobs, out, progress=False, on_record=seen.append)
    assert len(seen) == 1 and seen[0]["outcome"] == "exception"  # retried by default
    broken_key = jobs[0].key
    # the data is fixed: the same command recomputes, because the key includes the data
    (data / "cylinders" / "world_0.csv").write_bytes(good)
    fixed = make_jobs(suite_worlds("barn", 1, str(data)), ["goto"], [0], parse_faults("none"), str(data))
    assert fixed[0].key != broken_key
    recs = run_batch(fixed, out, progress=False)
    assert recs[0]["outcome"] != "exception"


def test_cli_exits_nonzero_when_runs_raised(tmp_path, capsys):
    from ftnav.cli import main

    data = _barn_copy(tmp_path, 1)
    (data / "grids" / "grid_0.txt").write_text("garbage\n")
    code = main(["suite", "barn", "--data", str(data), "--limit", "1", "--navigators", "goto", "--workers", "1",
                 "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "1 of 1 runs raised" in err


def test_a_second_batch_on_the_same_folder_is_refused(tmp_path):
    from ftnav.experiments.batch import BatchLocked, _FolderLock

    out = tmp_path / "o"
    (out / "runs").mkdir(parents=True)
    with _FolderLock(out):
        # a second process (a real second writer, not this one's own lock)
        code = (
            "import sys; from ftnav.experiments.batch import run_batch, make_jobs, parse_faults, parse_seeds;"
            "from ftnav.experiments.suites import suite_worlds;"
            "from ftnav.errors import InputError\n"
            "try:\n"
            f"    run_batch(make_jobs(suite_worlds('random', 1), ['goto'], [0], parse_faults('none')), {str(out)!r},"
            " progress=False)\n"
            "except InputError as e:\n"
            "    print(e); sys.exit(3)\n"
        )
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert r.returncode == 3 and "another batch (pid" in r.stdout, (r.stdout, r.stderr)
        assert list((out / "runs").glob("*.json")) == []  # it computed nothing
    assert issubclass(BatchLocked, InputError)
    run_batch(make_jobs(suite_worlds("random", 1), ["goto"], [0], parse_faults("none")), out, progress=False)
    assert len(list((out / "runs").glob("*.json"))) == 1  # free again once the first ended


def test_out_under_a_file_fails_before_any_run(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises((InputError, OSError)):
        run_batch(_jobs(1, "0:1"), f / "sub", progress=False)
    with pytest.raises(InputError, match="is a file"):
        run_batch(_jobs(1, "0:1"), f, progress=False)


def test_suite_barn_summary_has_both_scores_on_two_worlds(tmp_path):
    """``ftnav suite barn`` writes summary.csv with both rules' scores, equal to the per-run
    records averaged over worlds, and the records' timer starts once the robot moved 0.1 m."""
    import csv
    import math

    from ftnav.cli import main
    from ftnav.world.barn import barn_score

    data = _barn_copy(tmp_path, 2)
    out = tmp_path / "o"
    code = main(["suite", "barn", "--data", str(data), "--worlds", "0:2", "--navigators", "dwa", "--workers", "1",
                 "--out", str(out), "--no-progress"])
    assert code == 0
    rows = list(csv.DictReader((out / "summary.csv").read_text().splitlines()))
    assert len(rows) == 1
    row = rows[0]
    for col in ("navigator", "runs", "success", "collision", "barn_score", "barn_score_2022"):
        assert col in row
    assert row["navigator"] == "dwa" and int(row["runs"]) == 2
    recs = list(csv.DictReader((out / "results.csv").read_text().splitlines()))
    assert sorted(r["world"] for r in recs) == ["barn-000", "barn-001"]
    s24, s22 = [], []
    for r in recs:
        ok, hit = r["success"] == "True", r["collided"] == "True"
        ot, t_run, t0 = float(r["barn_optimal_time_s"]), float(r["barn_time_s"]), float(r["barn_timer_start_s"])
        assert 0.0 < t0 < 1.0  # the Jackal needs a moment to move 0.1 m; the timer starts then
        assert math.isclose(t_run, float(r["time_s"]) - t0)
        assert math.isclose(float(r["barn_score"]), barn_score(ok, t_run, ot, collided=hit))
        assert math.isclose(float(r["barn_score_2022"]), barn_score(ok, t_run, ot, collided=hit, lower_clip_factor=4.0))
        s24.append(float(r["barn_score"]))
        s22.append(float(r["barn_score_2022"]))
    assert math.isclose(float(row["barn_score"]), sum(s24) / 2)
    assert math.isclose(float(row["barn_score_2022"]), sum(s22) / 2)
    assert float(row["success"]) == sum(r["success"] == "True" for r in recs) / 2
    assert float(row["barn_score_2022"]) <= float(row["barn_score"])


def test_barn_record_score_starts_the_timer_at_0p1_m_and_scores_both_rules(tmp_path):
    from types import SimpleNamespace

    import numpy as np

    from ftnav.experiments.barn_suite import barn_record_score
    from ftnav.world.barn import barn_world

    data = _barn_copy(tmp_path, 1)
    ot = barn_world(0, data).optimal_time_s
    t = np.arange(0.0, 10.05, 0.1)  # stands still for 2 s, then 1 m/s along y
    pose = np.zeros((t.size, 3))
    pose[:, 1] = np.maximum(t - 2.0, 0.0)
    res = SimpleNamespace(log={"t_s": t, "pose_true": pose})
    t_end = 2.0 + 2.5 * ot  # between 2 OT and 4 OT after the timer started
    m = {"success": True, "collided": False, "time_s": t_end}
    r = barn_record_score(0, m, data, result=res)
    assert r["barn_timer_start_s"] == pytest.approx(2.1)
    assert r["barn_time_s"] == pytest.approx(t_end - 2.1)
    assert r["barn_score"] == pytest.approx(ot / (t_end - 2.1))  # not clipped at 2 OT
    assert r["barn_score_2022"] == pytest.approx(0.25)  # clipped at 4 OT
    assert barn_record_score(0, m, data)["barn_timer_start_s"] == 0.0
    assert barn_record_score(0, dict(m, collided=True), data, result=res)["barn_score_2022"] == 0.0


def test_world_selection():
    from ftnav.errors import InputError
    from ftnav.experiments.suites import parse_world_selection

    assert parse_world_selection("public") == list(range(0, 300, 6))
    assert parse_world_selection("0:300:6") == parse_world_selection("test50")
    assert parse_world_selection("all") is None
    assert [w.world_id for w in suite_worlds("random", 2, select="1,3")] == ["random-001", "random-003"]
    for bad in ("x", "0:10:0", "-1", ""):
        with pytest.raises(InputError):
            parse_world_selection(bad)
    with pytest.raises(InputError, match="no world 5"):
        suite_worlds("paper", select="5")


def test_batched_path_in_chunks_gives_the_same_records():
    from ftnav.experiments.batch import FaultSpec, Job, _batched_in_chunks, run_jobs_batched
    from ftnav.experiments.suites import suite_worlds

    jobs = [Job(w, "goto", s, FaultSpec()) for w in suite_worlds("random", 3) for s in (0, 1)]
    strip = lambda recs: sorted(tuple(sorted((k, str(v)) for k, v in r.items() if k != "wall_time_s"))  # noqa: E731
                                 for r in recs)
    assert strip(_batched_in_chunks(jobs, size=4)) == strip(run_jobs_batched(jobs))


def test_a_variant_runs_its_base_navigator_with_the_world_s_params(tmp_path):
    """``planned+mppi`` in a BARN world is BARN's planned (se2 planner, laser map, ...) with the
    MPPI follower (not an unknown navigator name, not planned's thesis defaults); in a random
    world it is planned with ``follower: mppi``."""
    from ftnav.experiments.batch import job_scenario

    data = _barn_copy(tmp_path, 1)
    (barn,) = make_jobs(suite_worlds("barn", 1, str(data)), ["planned+mppi"], [0], parse_faults("none"), str(data))
    nav = job_scenario(barn).model.navigator
    assert nav.name == "planned"
    params = dict(nav.params)
    assert params["follower"] == "mppi" and params["planner"] == "se2" and params["mapping_sensor"] == "laser"
    assert "follower_params" not in params  # RPP's options do not go to MPPI
    (rnd,) = make_jobs(suite_worlds("random", 1), ["planned+mppi"], [0], parse_faults("none"))
    nav = job_scenario(rnd).model.navigator
    assert nav.name == "planned" and dict(nav.params)["follower"] == "mppi"
    assert dict(nav.params)["planner"] == "costmap"  # margins as costs outside BARN (README, session 9)
    assert dict(nav.params)["moving_obstacles_out_of_plan"] is True
    fp = dict(nav.params)["follower_params"]  # no backing into the unseen rear; cut moving clusters kept
    assert fp["vx_min_mps"] == 0.0 and fp["tracker_keep_cut_moving"] is True and fp["yield_time_s"] == 3.0
    (plain,) = make_jobs(suite_worlds("barn", 1, str(data)), ["planned"], [0], parse_faults("none"), str(data))
    assert dict(job_scenario(plain).model.navigator.params)["follower"] == "rpp"
