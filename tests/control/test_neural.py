"""The neural navigator: shield safety, contract, packaged weights, closed loop, online learning,
data generation and the training CLI."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.base import NavContext, Observation, check_navigator
from ftnav.control.drnn import DRNN
from ftnav.control.drnn_data import DrnnDataset
from ftnav.control.gap import GapConfig, GapNavigator, arc_clearance, obstacle_points
from ftnav.control.neural import (
    NeuralConfig,
    NeuralNavigator,
    beam_points,
    default_weights_path,
    load_network,
    shield_curvature,
)
from ftnav.errors import InputError, ScenarioError
from ftnav.experiments.drnn_training import generate_dataset, online_phase, train_drnn_cli
from ftnav.experiments.random_worlds import random_world_dict
from ftnav.robot.diffdrive import preset
from ftnav.scenario import scenario_from_dict
from ftnav.sensors.sectors import sector_edges
from ftnav.sensors.types import LaserConfig, LaserScan, SectorScan
from ftnav.sim.factory import make_navigator
from ftnav.sim.loop import run

R = 0.175
LASER = LaserConfig(mount_x_m=R)
EDGES = sector_edges(20, np.deg2rad(200.0))
CENTRES = (EDGES[:-1] + EDGES[1:]) / 2


def _context(goal=(2.0, 0.5)) -> NavContext:
    return NavContext(preset("paper"), LASER, None, 0.1, np.array([goal], float), 0.1,
                      np.zeros(3), 0.3)


def _obs(ranges, pose=(0.0, 0.0, 0.0), t=0.0) -> Observation:
    a = LASER.angles_rad
    scan = LaserScan(np.asarray(ranges, float), a, np.zeros(a.size, bool), 0.02, 4.0, R)
    return Observation(t, np.asarray(pose, float), np.asarray(pose, float), np.zeros(2), pose[2],
                       scan)


def _oracle_clearance(kappa, sec, look, margin_m=0.0):
    """The gap navigator's own geometry: C-obstacle discs of the sector points, exact arcs."""
    offset = sec.mount_x_m
    pts, _ = obstacle_points(sec, look + 2 * R + abs(offset), offset)
    return float(arc_clearance([kappa], pts, R + margin_m, look)[0])


# ----------------------------------------------------------------------------- shield


@settings(max_examples=150, deadline=None)
@given(st.lists(st.floats(0.05, 4.0), min_size=20, max_size=20),
       st.lists(st.floats(-0.08, 0.08), min_size=20, max_size=20),
       st.lists(st.booleans(), min_size=20, max_size=20),
       st.floats(-20.0, 20.0), st.floats(0.1, 1.0), st.floats(0.0, 0.05))
def test_shield_never_enters_a_c_obstacle(d, jitter, valid, kappa, look, cmin):
    sec = SectorScan(np.array(d), CENTRES + np.array(jitter), np.array(valid), 4.0, R)
    res = shield_curvature(kappa, sec, R, GapConfig(), look, cmin)
    if not res.any_safe:
        assert math.isnan(res.kappa_1pm)
        return
    clear = _oracle_clearance(res.kappa_1pm, sec, look)
    assert clear > cmin
    assert res.clearance_m == pytest.approx(clear, abs=1e-12)
    if _oracle_clearance(kappa, sec, look) > cmin:
        assert not res.active and res.kappa_1pm == kappa  # a safe proposal is left alone
    else:
        assert res.active
    assert res.lo_1pm <= res.kappa_1pm <= res.hi_1pm


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.05, 4.0), min_size=LASER.n_beams, max_size=LASER.n_beams),
       st.floats(-20.0, 20.0))
def test_beam_shield_is_safe_for_every_return_and_the_sector_points(ranges, kappa):
    r = np.asarray(ranges)
    scan = LaserScan(r, LASER.angles_rad, r >= 4.0, 0.02, 4.0, R)
    beams = beam_points(scan)
    sec = GapNavigator()
    sec.reset(_context(), np.random.default_rng(0))
    sec.step(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(2), 0.0, scan))
    tel = sec.telemetry
    sectors = SectorScan(np.asarray(tel["sector_d_m"]), np.asarray(tel["sector_bearing_rad"]),
                         np.asarray(tel["sector_valid"]), 4.0, R)
    res = shield_curvature(kappa, beams, R, lookahead_m=0.5, clearance_min_m=0.02)
    if not res.any_safe:
        return
    # safe against every laser return, hence against the gap navigator's sector points
    assert _oracle_clearance(res.kappa_1pm, beams, 0.5) > 0.02 - 1e-12
    assert _oracle_clearance(res.kappa_1pm, sectors, 0.5) > 0.02 - 1e-12


def test_shield_memory_keeps_an_obstacle_that_left_the_field_of_view():
    nav = NeuralNavigator(NeuralConfig(shield_memory_s=3.0))
    nav.reset(_context(), np.random.default_rng(0))
    # t = 0: a point 0.4 m ahead and 0.25 m to the right of the centre (seen by the laser)
    p_sensor = np.array([0.4 - R, -0.25])
    seen = SectorScan(np.array([np.hypot(*p_sensor)]), np.array([np.arctan2(p_sensor[1],
                      p_sensor[0])]), np.array([True]), 4.0, R)
    empty = SectorScan(np.array([4.0]), np.array([0.0]), np.array([False]), 4.0, R)
    nav._with_memory(seen, 0.0, np.zeros(3))
    # t = 2 s, 0.3 m further on: the point is beside the robot, outside the 200 deg view
    mem = nav._with_memory(empty, 2.0, np.array([0.3, 0.0, 0.0]))
    assert mem.distances_m.size == 2 and mem.valid[1]
    b = mem.bearings_rad[1]
    assert abs(b) > np.deg2rad(100)
    np.testing.assert_allclose(mem.mount_x_m + mem.distances_m[1] * np.cos(b), 0.1, atol=0.01)
    np.testing.assert_allclose(mem.distances_m[1] * np.sin(b), -0.25, atol=0.01)
    # a hard right turn would sweep through it: unsafe with the memory, "safe" without
    assert shield_curvature(-4.0, mem, R, lookahead_m=0.5, clearance_min_m=0.02).active
    assert not shield_curvature(-4.0, empty, R, lookahead_m=0.5, clearance_min_m=0.02).active
    # after shield_memory_s it is forgotten
    later = nav._with_memory(empty, 5.5, np.array([0.3, 0.0, 0.0]))
    assert later.distances_m.size == 1
    with pytest.raises(InputError, match="shield_memory_s"):
        NeuralConfig(shield_memory_s=-1.0)
    with pytest.raises(InputError, match="online_sensitivity"):
        NeuralConfig(online_sensitivity="finite")


def test_shield_no_safe_arc_and_bad_input():
    sec = SectorScan(np.full(20, 0.01), CENTRES, np.ones(20, bool), 4.0, R)  # boxed in
    res = shield_curvature(0.0, sec, R)
    assert not res.any_safe and math.isnan(res.kappa_1pm)
    with pytest.raises(InputError, match="kappa_1pm"):
        shield_curvature(float("nan"), sec, R)


# ----------------------------------------------------------------------------- navigator


def test_packaged_weights_load_and_run():
    assert default_weights_path().is_file()
    net = load_network()
    assert net.config.n_inputs == 23
    meta = net.metadata_
    assert meta["dataset"]["seed"] == 0 and meta["training"]["seed"] == 0
    assert meta["dataset"]["n_rows"] > 5000  # thousands of control steps
    k = net.forward(np.r_[np.full(20, 4.0), 3.0, 0.2, 0.1])
    assert math.isfinite(k)


def test_missing_weights_file_is_a_typed_error(tmp_path):
    nav = NeuralNavigator(NeuralConfig(weights_path=str(tmp_path / "none.npz")))
    with pytest.raises(InputError, match="none.npz"):
        nav.reset(_context(), np.random.default_rng(0))


@pytest.mark.parametrize("online", [False, True])
def test_check_navigator_contract(online):
    rng = np.random.default_rng(4)
    obs = []
    for i in range(25):
        r = rng.uniform(0.3, 4.0, LASER.n_beams)
        if i % 7 == 3:
            r[:] = 0.15  # blocked: escape
        obs.append(_obs(r, (0.03 * i, 0.01 * i, rng.uniform(-0.5, 0.5)), 0.1 * i))
    check_navigator(NeuralNavigator(NeuralConfig(online=online)), _context(), obs)


def test_escape_defers_to_the_gap_navigator():
    ctx = _context(goal=(-2.0, 0.1))  # goal behind: the gap navigator rotates in place
    nav, gap = NeuralNavigator(), GapNavigator()
    nav.reset(ctx, np.random.default_rng(0))
    gap.reset(ctx, np.random.default_rng(0))
    o = _obs(np.full(LASER.n_beams, 3.0))
    c_nav, c_gap = nav.step(o), gap.step(o)
    assert c_gap.mode == "escape"
    assert (c_nav.v_mps, c_nav.w_radps, c_nav.mode) == (c_gap.v_mps, c_gap.w_radps, c_gap.mode)
    assert nav.telemetry["nn_active"] is False


def test_factory_builds_neural_with_nested_gap_params():
    nav = make_navigator("neural", {"gap": {"v_mps": 0.1}, "online": True})
    assert isinstance(nav, NeuralNavigator) and nav.config.gap.v_mps == 0.1
    with pytest.raises(ScenarioError, match="shield_lookahed"):
        make_navigator("neural", {"shield_lookahed_m": 0.4})
    with pytest.raises(InputError, match="online_fraction"):
        NeuralConfig(online_fraction=1.5)


def _world(seed=1000, density=0.05, time_limit=100.0):
    d = random_world_dict(seed, density)
    d["time_limit_s"] = time_limit
    return scenario_from_dict(d, f"random:{seed}")


def test_closed_loop_reaches_goal_without_collision():
    nav = NeuralNavigator(NeuralConfig(gap=GapConfig(v_mps=0.1)))
    res = run(_world(), nav, seed=0, record_telemetry=False)
    assert res.outcome == "goal_reached", res.reason
    assert np.nanmin(res.log["min_clearance_m"]) > 0.0
    assert "neural" in set(res.log["mode"])  # the network drove, not only the gap navigator


def test_online_learning_updates_under_the_bound_and_dv_lin_nonpositive():
    nav = NeuralNavigator(NeuralConfig(online=True, gap=GapConfig(v_mps=0.1)))
    before = None

    class Spy:
        telemetry: dict = {}

        def reset(self, c, r):
            nonlocal before
            nav.reset(c, r)
            before = nav.net_.get_params()

        def step(self, o):
            cmd = nav.step(o)
            self.telemetry = nav.telemetry
            return cmd

    run(_world(time_limit=15.0), Spy(), seed=0, record_telemetry=False)
    recs = [r for r in nav.online_records if r.update_norm > 0]
    assert len(recs) >= 1
    for r in recs:
        assert r.eta <= r.eta_bound
        assert r.dV_lin <= 0.0
    assert not np.array_equal(before, nav.net_.get_params())


# ----------------------------------------------------------------------------- data, training


def test_generate_dataset_is_deterministic():
    a = generate_dataset(1, seed=3, time_limit_s=6.0)
    b = generate_dataset(1, seed=3, time_limit_s=6.0)
    assert a.inputs.shape[0] > 10 and a.inputs.shape[1] == 23
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.targets, b.targets)
    np.testing.assert_array_equal(a.world_seeds, b.world_seeds)
    assert a.params == b.params and a.seed == 3
    # the target is the geometric curvature, also given as the last input
    np.testing.assert_array_equal(a.inputs[:, 22], a.targets)
    assert generate_dataset(1, seed=4, time_limit_s=1.0).world_seeds[0] != a.world_seeds[0]


def test_train_cli_writes_weights_and_curve(tmp_path, capsys):
    ds = generate_dataset(3, seed=1, time_limit_s=6.0)
    ds_path = ds.save(tmp_path / "ds.npz")
    out = tmp_path / "w.npz"
    args = argparse.Namespace(seed=2, out=str(out), episodes=None, epochs=3,
                              dataset=str(ds_path), online_worlds=0)  # phase 2 has its own test
    assert train_drnn_cli(args) == 0
    text = capsys.readouterr().out
    assert "train_rmse_1pm" in text and text.count("\n") >= 6
    assert (tmp_path / "w_training.png").stat().st_size > 1000
    net = load_network(out)
    assert net.metadata_["dataset"]["seed"] == 1
    assert DrnnDataset.load(ds_path).n_episodes == 3


def test_online_phase_learns_and_is_deterministic():
    base = load_network()
    a, b = DRNN.load(default_weights_path()), DRNN.load(default_weights_path())
    ra = online_phase(a, 1, seed=7, time_limit_s=15.0)
    rb = online_phase(b, 1, seed=7, time_limit_s=15.0)
    assert ra == rb and ra.n_updates[0] > 0
    assert 2 * 10**6 <= ra.world_seeds[0] < 3 * 10**6  # disjoint from data set and evaluation
    np.testing.assert_array_equal(a.get_params(), b.get_params())
    assert not np.array_equal(a.get_params(), base.get_params())
    with pytest.raises(InputError, match="n_worlds"):
        online_phase(a, -1)


def test_train_cli_with_phase2_records_it(tmp_path, capsys):
    ds = generate_dataset(2, seed=1, time_limit_s=6.0)
    out = tmp_path / "w.npz"
    args = argparse.Namespace(seed=2, out=str(out), episodes=None, epochs=2, dataset=ds.save(
        tmp_path / "ds.npz"), online_worlds=1)
    assert train_drnn_cli(args) == 0
    assert "phase 2" in capsys.readouterr().out
    p2 = load_network(out).metadata_["training"]["phase2"]
    assert "phase2" not in load_network(tmp_path / "w_phase1.npz").metadata_["training"]
    assert p2["n_worlds"] == 1 and len(p2["outcomes"]) == 1 and p2["n_updates"][0] >= 0


# ----------------------------------------------------------------------------- evaluation


def test_quick_comparison_on_the_random_suite():
    from ftnav.experiments.neural_eval import compare_on_random_suite

    rows = compare_on_random_suite(2, (0,), quick=True)
    assert [r["navigator"] for r in rows] == ["gap", "neural", "neural_online"]
    for r in rows:
        assert r["runs"] == 2
        assert r["success"] + r["collisions"] <= 2
        assert r["path_length_m"] > 0 and math.isfinite(r["sm1_m"])


def test_quick_learning_curve_and_its_figures(tmp_path):
    from ftnav.experiments.neural_eval import learning_curve, save_neural_figures

    curve = learning_curve(None, 5, quick=True)
    assert [c["episode"] for c in curve] == [0, 1]
    for c in curve:
        assert c["n_updates"] > 0 and c["max_dV_lin"] <= 0.0
        assert math.isfinite(c["J_int"])
    paths = save_neural_figures(curve, tmp_path)
    assert all(p.stat().st_size > 1000 for p in paths)


def test_variants_and_multi_world_learning_curves(tmp_path):
    from ftnav.experiments.neural_eval import learning_curves, make_variant, save_neural_figures

    assert make_variant("neural_online_samples").config.online_sensitivity == "samples"
    assert make_variant("neural_online").config.online_sensitivity == "arc"
    assert make_variant("neural").config.online is False
    with pytest.raises(ValueError, match="unknown variant"):
        make_variant("neural_offline")
    c = learning_curves((0, 2), 2, time_limit_s=8.0)
    assert c["worlds"] == ["random-000", "random-002"] and c["episodes"] == 2
    for mode in ("arc", "samples"):
        assert c[mode]["J_int"].shape == (2, 2) and np.all(np.isfinite(c[mode]["J_int"]))
        assert c[mode]["goal"].dtype == bool
    curve = [{"episode": 0, "J_int": 1.0, "trace": {"t_s": np.arange(3.0), "eta": np.ones(3),
              "eta_bound": np.ones(3), "V": np.ones(3), "online_update": np.ones(3)}}]
    paths = save_neural_figures(curve, tmp_path, curves=c)
    assert (tmp_path / "neural_learning_curves.png").stat().st_size > 1000 and len(paths) == 3


def _run_neural(d, input_range_m):
    from ftnav.sim.loop import run

    nav = NeuralNavigator(NeuralConfig(input_range_m=input_range_m, gap={"v_mps": 0.1}))
    return run(scenario_from_dict(d, "test"), navigator=nav, seed=0).log


def test_input_range_changes_nothing_within_the_training_lasers_range():
    d = random_world_dict(1000, 0.1)
    d["time_limit_s"] = 15.0
    a, b = _run_neural(d, 4.0), _run_neural(d, None)
    assert a.arrays.keys() == b.arrays.keys()
    for k in a.arrays:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def test_a_long_range_laser_is_read_at_most_input_range_m_by_the_network():
    d = random_world_dict(1000, 0.05)
    d["time_limit_s"] = 15.0
    d["sensors"] = {"laser": {"range_max_m": 30.0}}
    clipped, raw = _run_neural(d, 4.0), _run_neural(d, None)
    assert np.nanmax(clipped["tel/nav/sector_d_m"]) > 4.0  # the geometric layer sees the far returns
    k1, k2 = clipped["tel/nav/kappa_nn_1pm"], raw["tel/nav/kappa_nn_1pm"]
    n = min(len(k1), len(k2))
    assert not np.allclose(k1[:n], k2[:n], equal_nan=True)  # the network's input differs
    with pytest.raises(InputError, match="input_range_m"):
        NeuralConfig(input_range_m=0.0)


# ----------------------------------------------------------------------------- paper-scenario evaluation


def test_phase1_weights_are_packaged_beside_the_default():
    from ftnav.control.neural import phase1_weights_path
    from ftnav.experiments.neural_eval import make_variant

    p1 = phase1_weights_path()
    assert p1.is_file() and p1.parent == default_weights_path().parent
    a, b = load_network(p1), load_network()
    assert "phase2" not in a.metadata_["training"] and "phase2" in b.metadata_["training"]
    assert not np.array_equal(a.get_params(), b.get_params())  # phase 2 moved the weights
    # same phase 1: same data set and normalisers
    assert a.metadata_["dataset"] == b.metadata_["dataset"]
    nav = make_variant("neural_phase1_online")
    assert nav.config.online and nav.config.weights_path == str(p1)
    assert make_variant("neural_phase1").config.online is False


def test_sign_test_and_curve_summary_on_hand_values():
    from ftnav.experiments.neural_eval import curve_summary, sign_test_p

    assert sign_test_p(5, 5) == pytest.approx(1.0)
    assert sign_test_p(10, 0) == pytest.approx(2 * 0.5**10)
    assert sign_test_p(0, 10) == sign_test_p(10, 0)
    s = curve_summary(np.array([[[10.0, 9.0, 8.0], [10.0, 10.2, 9.0]], [[5.0, 5.5, 6.0], [5.0, 5.0, 5.0]]]))
    assert s["median_change_pct"] == pytest.approx(-5.0)  # changes -20, -10, +20, 0 %
    assert {k: v for k, v in s.items() if k != "median_change_pct"} == {"curves": 4, "fell": 2, "rose": 1,
                                                                         "monotone": 2}


def test_summary_reports_shortest_path_excess_and_sign_test():
    from ftnav.experiments.neural_eval import summarize_comparison

    recs = []
    for w, (lg, ln) in enumerate([(5.0, 4.9), (5.0, 4.8), (5.0, 5.1)]):
        for nav, L in (("gap", lg), ("neural", ln)):
            recs.append(dict(world=w, seed=0, navigator=nav, success=True, collided=False, outcome="goal_reached",
                             path_length_m=L, sm1_m=0.4, sm2_m=0.2, tbe=1.0, time_s=1.0, straight_m=4.0,
                             shortest_m=4.5))
    common = dict(seed=0, collided=False, sm1_m=0.4, sm2_m=0.2, tbe=1.0, time_s=1.0, straight_m=4.0, shortest_m=4.5)
    recs += [dict(world=9, navigator="gap", success=False, outcome="timeout", path_length_m=9.0, **common),
             dict(world=9, navigator="neural", success=True, outcome="goal_reached", path_length_m=5.0, **common),
             dict(world=8, navigator="gap", success=True, outcome="goal_reached", path_length_m=5.0, **common),
             dict(world=8, navigator="neural", success=False, outcome="timeout", path_length_m=4.0, **common)]
    row = {r["navigator"]: r for r in summarize_comparison(recs)}["neural"]
    assert row["arrived_where_ref_timed_out_farther"] == 1  # world 9
    assert row["timed_out_farther_where_ref_arrived"] == 0  # world 8: it had driven less than gap's path
    assert (row["paired_shorter"], row["paired_longer"]) == (2, 1)
    assert row["paired_sign_p"] == pytest.approx(1.0)
    assert row["paired_median_excess_shortest_pct"] == pytest.approx(100 * (4.9 / 4.5 - 1))
    assert row["paired_median_excess_pct"] == pytest.approx(100 * (4.9 / 4.0 - 1))


def test_compare_on_paper_and_paper_learning_curves(tmp_path):
    from ftnav.experiments.neural_eval import compare_on_paper, paper_learning_curves, save_neural_figures

    rows = compare_on_paper((0,), ("gap", "neural_phase1_online"), scenarios=("paper_exp2",))
    assert [r["navigator"] for r in rows] == ["gap", "neural_phase1_online"]
    gap, nn = rows
    assert gap["success"] == 1 and gap["median_diff_pct"] == 0.0
    assert nn["pairs"] == nn["shorter"] + nn["longer"] or nn["pairs"] == 0
    assert nn["median_path_m"] > 2.0  # at least the straight line of 2.12 m minus the 0.1 m tolerance
    c = paper_learning_curves(2, (0,), scenarios=("paper_exp2",))
    assert c["J_int"].shape == (1, 1, 2) and np.all(np.isfinite(c["J_int"]))
    assert c["max_dV_lin"] <= 0.0 and c["summary"]["paper_exp2"]["curves"] == 1
    assert c["weights"].endswith("drnn_default_phase1.npz")
    paths = save_neural_figures(c["first_curve"], tmp_path, paper_curves=c)
    assert (tmp_path / "neural_learning_curves_paper.png").stat().st_size > 1000 and len(paths) == 3
