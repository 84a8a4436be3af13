"""``ftnav train drnn`` on the batched simulator: the phase-1 data set is the single loop's array
for array, phase 2 with rounds of one world is the sequential phase, and with larger rounds the
trained navigator still drives as the sequential one does (a tiny configuration)."""

import argparse

import numpy as np
import pytest

from ftnav.control.drnn import DRNN
from ftnav.control.neural import default_weights_path
from ftnav.errors import InputError
from ftnav.experiments.drnn_batched import generate_dataset_batched, online_phase_batched
from ftnav.experiments.drnn_training import generate_dataset, online_phase


def test_batched_data_set_equals_the_single_loops():
    # 5 worlds: 0, 1, 3, 4 static (batched, in chunks of 3), 2 with a moving obstacle (the loop)
    a = generate_dataset(5, seed=3, time_limit_s=8.0)
    b = generate_dataset_batched(5, seed=3, time_limit_s=8.0, chunk=3)
    assert a.inputs.shape[0] > 100
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.targets, b.targets)
    np.testing.assert_array_equal(a.episode, b.episode)
    np.testing.assert_array_equal(a.world_seeds, b.world_seeds)
    assert a.params == b.params
    with pytest.raises(InputError, match="n_worlds"):
        generate_dataset_batched(0)


def test_online_rounds_of_one_world_are_the_sequential_phase():
    a, b = DRNN.load(default_weights_path()), DRNN.load(default_weights_path())
    ra = online_phase(a, 3, seed=5, time_limit_s=8.0)
    rb = online_phase_batched(b, 3, seed=5, time_limit_s=8.0, round_size=1)
    assert ra == rb and sum(ra.n_updates) > 0
    np.testing.assert_array_equal(a.get_params(), b.get_params())
    with pytest.raises(InputError, match="round_size"):
        online_phase_batched(b, 1, round_size=0)


def test_batched_online_rounds_train_a_navigator_like_the_sequential_one(tmp_path):
    """Phase 2 in a round of 3 parallel worlds (weights averaged) against the sequential phase
    from the same phase-1 weights: different weights, the same kind of navigator (the same
    training outcomes, updates in every world, and the same outcome on the default scenario)."""
    from ftnav.scenario import load_scenario
    from ftnav.sim.loop import run

    seq, par = DRNN.load(default_weights_path()), DRNN.load(default_weights_path())
    rs = online_phase(seq, 3, seed=5, time_limit_s=20.0)
    rp = online_phase_batched(par, 3, seed=5, time_limit_s=20.0, round_size=3)
    assert rp.world_seeds == rs.world_seeds and rp.outcomes == rs.outcomes, (rs, rp)
    assert all(k > 0 for k in rp.n_updates)
    assert not np.array_equal(par.get_params(), seq.get_params())
    assert np.all(np.isfinite(par.get_params()))
    outs = []
    for name, net in (("seq", seq), ("par", par)):
        net.save(tmp_path / f"{name}.npz")
        sc = load_scenario("default").with_navigator("neural", {"weights_path": str(tmp_path / f"{name}.npz")})
        outs.append(run(sc, seed=0, record_telemetry=False).outcome)
    assert outs[0] == outs[1] == "goal_reached", outs


def test_train_cli_takes_the_batch_flags(tmp_path, capsys):
    out = tmp_path / "w.npz"
    args = argparse.Namespace(seed=2, out=str(out), episodes=2, epochs=1, dataset=str(tmp_path / "ds.npz"),
                              online_worlds=0, batched=True, online_batch=2)
    from ftnav.experiments.cli import cmd_train

    assert cmd_train(args) == 0  # phase 1 on the batched simulator (phase 2 is tested above)
    assert "data set" in capsys.readouterr().out
    from ftnav.control.drnn_data import DrnnDataset

    ds = DrnnDataset.load(tmp_path / "ds.npz")
    assert ds.n_episodes == 2 and ds.inputs.shape[0] > 0
    from ftnav.cli import build_parser

    ns = build_parser().parse_args(["train", "drnn", "--no-batched", "--online-batch", "4"])
    assert ns.batched is False and ns.online_batch == 4
    from ftnav.experiments.drnn_batched import training_hooks

    hooks = training_hooks(False, 4)
    assert hooks["make_dataset"] is None and hooks["online_meta"]["round_size"] == 4
    with pytest.raises(InputError, match="online-batch"):
        training_hooks(True, 0)
