"""The paper's five section-3 scenarios in closed loop with the gap navigator, and the
``ftnav reproduce paper`` hook."""

import json
import math

import numpy as np
import pytest

from ftnav.experiments.paper import (
    PAPER_SCENARIOS,
    PAPER_TABLE1,
    TEXT_TO_TABLE_ROW,
    format_table,
    paper_reference,
    reproduce_paper,
)
from ftnav.metrics import METRIC_KEYS, compute_metrics
from ftnav.scenario import load_scenario
from ftnav.sim.loop import run


@pytest.fixture(scope="module")
def gap_runs():
    return {name: run(load_scenario(name), seed=0) for name in PAPER_SCENARIOS}


def _dist_to_goal(res):
    xy = res.log["pose_true"][:, :2]
    return np.hypot(*(xy - res.scenario.goal_xy_m).T)


def _regress_m(res):
    """Largest rise of the distance to the goal above its running minimum (m)."""
    d = _dist_to_goal(res)
    return float(np.max(d - np.minimum.accumulate(d)))


def _net_turn_rad(res):
    """Largest heading change from the start heading, unwrapped (rad)."""
    th = np.unwrap(res.log["pose_true"][:, 2])
    return float(np.max(np.abs(th - th[0])))


def test_paper_platform_and_timing():
    for name in PAPER_SCENARIOS:
        sc = load_scenario(name)
        m = sc.model
        assert m.control_dt_s == 1.0 and m.start.x_m == 0 and m.start.y_m == 0
        assert (m.goal.x_m, m.goal.y_m) == (1.5, -1.5)
        assert sc.robot.radius_m == pytest.approx(0.175)
        assert sc.laser.n_sectors == 20 and math.degrees(sc.laser.fov_rad) == pytest.approx(200)
        assert sc.laser.mount_x_m == pytest.approx(0.175)
        assert m.reproduces.startswith("Paper section 3")


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_scenario_succeeds_without_collision(gap_runs, name):
    res = gap_runs[name]
    m = compute_metrics(res)
    assert res.outcome == "goal_reached", res.reason
    assert not m["collided"] and m["min_clearance_m"] > 0
    # the paper's slow robot: average speed 0.015-0.035 m/s, so T_A is comparable
    assert 0.015 <= m["path_length_m"] / m["time_s"] <= 0.035


def test_exp1_detours_around_the_obstacle_on_the_direct_line(gap_runs):
    res = gap_runs["paper_exp1"]
    xy = res.log["pose_true"][:, :2]
    c = np.array([0.8, -0.8])  # the obstacle on the straight line start -> goal
    assert np.min(np.hypot(*(xy - c).T)) > 0.15 + 0.175
    # it left the straight line y = -x by more than the obstacle's radius
    assert np.max(np.abs(xy[:, 0] + xy[:, 1]) / math.sqrt(2)) > 0.15


def test_exp3_goes_through_the_reduced_gap(gap_runs):
    res = gap_runs["paper_exp3"]
    obs = res.scenario.world.obstacles
    c1, c2 = (np.asarray(o.center_m, float) for o in obs[:2])
    r = obs[0].radius_m
    xy = res.log["pose_true"][:, :2]
    # where the trajectory crosses the line through both centres: between the two surfaces
    u = (c2 - c1) / np.linalg.norm(c2 - c1)
    n = np.array([-u[1], u[0]])
    side = (xy - c1) @ n
    k = np.flatnonzero(np.sign(side[:-1]) != np.sign(side[1:]))
    assert k.size >= 1
    f = side[k[0]] / (side[k[0]] - side[k[0] + 1])
    p = xy[k[0]] + f * (xy[k[0] + 1] - xy[k[0]])
    s = float((p - c1) @ u)
    gap = float(np.linalg.norm(c2 - c1))
    assert r + 0.175 - 0.01 < s < gap - r - 0.175 + 0.01
    assert 0.6 < gap - 2 * r < 0.8  # the opening is "reduced": ~2 robot diameters


def test_exp4_and_exp5_reverse_while_exp1_to_3_do_not(gap_runs):
    for name in ("paper_exp4", "paper_exp5"):
        res = gap_runs[name]
        assert _regress_m(res) > 0.5, name  # moved away from the goal by more than 0.5 m
        assert _net_turn_rad(res) > math.radians(120), name
        assert "follow" in set(res.log["mode"].tolist())
    for name in ("paper_exp1", "paper_exp2", "paper_exp3"):
        assert _regress_m(gap_runs[name]) < 0.2, name


def test_table1_data_and_swap():
    assert set(TEXT_TO_TABLE_ROW.values()) == set(PAPER_TABLE1) == {1, 2, 3, 4, 5}
    assert paper_reference(4)["path_length_m"] == 7.4458 and paper_reference(4)["time_s"] == 227
    assert (
        paper_reference(5)["path_length_m"] == 5.4778
        and paper_reference(3)["path_length_m"] == 2.7349
    )
    with pytest.raises(ValueError):
        paper_reference(6)


def test_format_table_has_ours_and_papers_rows(gap_runs):
    rows = []
    for i, name in enumerate(PAPER_SCENARIOS, 1):
        r = compute_metrics(gap_runs[name])
        r.update(scenario=name, navigator="gap", experiment=i)
        rows.append(r)
    text = format_table(rows)
    assert text.count("paper table row") == 5 and "paper table row 5" in text.splitlines()[9]


def test_reproduce_paper_quick_writes_table_and_figures(tmp_path, capsys):
    # the table and figures of one scenario with the gap navigator; the neural comparison that
    # follows them has its own tests in tests/control/test_neural.py
    code = reproduce_paper(tmp_path, quick=True, scenarios=("paper_exp2",), navigators=("gap",), progress=True)
    cap = capsys.readouterr()
    out = cap.out
    assert code == 0
    assert "paper table row 2" in out
    assert "ftnav: Table 1: 1 paper scenarios x gap" in cap.err and "paper scenarios: 1/1 run done" in cap.err
    rows = json.loads((tmp_path / "table.json").read_text())
    assert [r["navigator"] for r in rows] == ["gap"]
    for r in rows:
        assert set(METRIC_KEYS) | {"scenario", "navigator"} <= set(r)
        assert r["scenario"] == "paper_exp2" and r["paper"]["table_row"] == 2
    pngs = list(tmp_path.glob("*.png"))
    assert any(p.name == "paper_exp2_gap_trajectory.png" for p in pngs)
    assert any(p.name.endswith("_snapshots.png") for p in pngs)
    assert "paper_exp2_gap_trajectory.png" in out  # the closing line names the files written


def test_dead_end_run_that_stopped_outside_the_tolerance_now_arrives():
    # noise seed 2: the gap navigator used to stop at 0.1 m by its pose estimate, 0.103 m from
    # the goal in truth, and stand there until the time limit
    sc = load_scenario("paper_exp5")
    res = run(sc, seed=2)
    assert res.outcome == "goal_reached", res.reason
    est = res.log["pose_est"][-1, :2]
    assert math.hypot(*(est - np.asarray(sc.goal_xy_m))) <= 0.1
