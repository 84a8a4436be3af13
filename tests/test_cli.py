import json

from ftnav.cli import main


def test_run_writes_metrics_log_and_figures(tmp_path, capsys):
    assert main(["run", "default", "--out", str(tmp_path / "d"), "--no-progress"]) == 0
    m = json.loads((tmp_path / "d" / "metrics.json").read_text())
    assert m["success"] and not m["collided"] and m["outcome"] == "goal_reached"
    for f in ("log.npz", "trajectory.png", "velocities.png"):
        assert (tmp_path / "d" / f).stat().st_size > 0
    assert "goal_reached" in capsys.readouterr().out


def test_run_planned_writes_its_map_and_plan_figures(tmp_path):
    assert main(["run", "thesis_static", "--out", str(tmp_path / "p"), "--no-progress"]) == 0
    for f in ("planned_map.png", "planned_plans.png", "planned_pose_error.png"):
        assert (tmp_path / "p" / f).stat().st_size > 0


def test_scenarios_lists_the_builtins(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "default" in out and "paper_exp1" in out and "thesis_dynamic_accommodated" in out
