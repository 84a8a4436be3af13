"""Tests of the diagonal recurrent network, RTRL, training, online rule and files."""

from __future__ import annotations

import json
import math
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnav.control.drnn import (
    DRNN,
    INPUT_NAMES,
    N_INPUTS,
    DRNNConfig,
    Normalizer,
    OnlineConfig,
    OnlineLearner,
    arc_sensitivity,
    build_input,
    curvature_to_radius,
    learning_rate_bound,
    linearised_dv,
    online_step,
    quadratic_model_bound,
    radius_to_curvature,
    sequence_grad,
    sequence_grad_reference,
    sign_sensitivity,
)
from ftnav.control.drnn_data import DrnnDataset, save_npz_atomic
from ftnav.errors import InputError


def _net(n_in: int = 5, n_hidden: int = 4, seed: int = 0, normalised: bool = True) -> DRNN:
    """A network with non-trivial weights (strong self-loops) and non-trivial normalisers."""
    rng = np.random.default_rng(seed)
    net = DRNN(DRNNConfig(n_inputs=n_in, n_hidden=n_hidden)).initialize(rng)
    net.WD_ = rng.uniform(-0.95, 0.95, n_hidden)
    net.bias_ = rng.normal(0, 0.3, n_hidden)
    if normalised:
        net.input_norm_ = Normalizer(rng.normal(0, 1, n_in), rng.uniform(0.5, 2.0, n_in))
        net.output_norm_ = Normalizer(np.array([0.3]), np.array([1.7]))
    net.reset_state()
    return net


def _run(net: DRNN, U: np.ndarray) -> np.ndarray:
    net.reset_state()
    return np.array([net.forward(u) for u in U])


# -- inputs, shapes --------------------------------------------------------------------------


def test_forward_shapes_and_state():
    net = _net()
    H, N = 4, 5
    k = net.forward(np.ones(N))
    assert isinstance(k, float)
    assert net.X_.shape == (H,) and net.S_.shape == (H,)
    assert net.P_WI_.shape == (H, N) and net.P_WD_.shape == (H,) and net.P_b_.shape == (H,)
    assert net.gradient().shape == (net.config.n_params,) == (H * N + 3 * H,)
    parts = net.gradient_parts()
    assert {k: v.shape for k, v in parts.items()} == {"WI": (H, N), "WD": (H,), "bias": (H,),
                                                      "WO": (H,)}
    assert net.predict(np.ones((7, N))).shape == (7,)
    with pytest.raises(ValueError):
        net.forward(np.ones(N + 1))
    with pytest.raises(RuntimeError):
        DRNN().forward(np.ones(N_INPUTS))


def test_recurrence_carries_state_and_reset_clears_it():
    net = _net()
    u = np.full(5, 0.7)
    a = net.forward(u)
    b = net.forward(u)
    assert a != b  # the self-loop feeds X(k-1) back
    net.reset_state()
    assert net.forward(u) == a
    np.testing.assert_allclose(net.predict(np.stack([u, u])), [a, b], rtol=1e-13)


def test_build_input_and_curvature():
    d = np.linspace(0.2, 4.0, 20)
    u = build_input(d, 2.5, 3 * np.pi / 2, 100.0)
    assert u.shape == (N_INPUTS,) == (len(INPUT_NAMES),)
    assert np.array_equal(u[:20], d)
    assert u[20] == 2.5
    assert u[21] == pytest.approx(-np.pi / 2)
    assert u[22] == 20.0  # clamped
    for bad in (np.full(19, 1.0), np.r_[np.full(19, 1.0), np.nan], np.r_[np.full(19, 1.0), -1]):
        with pytest.raises(InputError) as ei:
            build_input(bad, 1.0, 0.0, 0.0)
        assert ei.value.field == "sector_distances_m"
    with pytest.raises(InputError):
        build_input(d, math.inf, 0.0, 0.0)
    assert radius_to_curvature(math.inf) == 0.0 == radius_to_curvature(-math.inf)
    assert radius_to_curvature(-0.5) == -2.0
    assert curvature_to_radius(radius_to_curvature(0.8)) == pytest.approx(0.8)
    # continuity through straight: large radii of either sign give nearby curvatures
    assert abs(radius_to_curvature(1e6) - radius_to_curvature(-1e6)) < 3e-6


# -- RTRL ------------------------------------------------------------------------------------


def _fd_grad(net: DRNN, U: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of every step's output w.r.t. every weight: (T, n_params)."""
    theta = net.get_params()
    G = np.empty((U.shape[0], theta.size))
    for p in range(theta.size):
        tp, tm = theta.copy(), theta.copy()
        tp[p] += h
        tm[p] -= h
        net.set_params(tp)
        yp = _run(net, U)
        net.set_params(tm)
        ym = _run(net, U)
        G[:, p] = (yp - ym) / (2 * h)
    net.set_params(theta)
    return G


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rtrl_gradient_matches_finite_differences(seed):
    net = _net(seed=seed)
    U = np.random.default_rng(100 + seed).normal(0, 1.5, (12, 5))
    G_fd = _fd_grad(net, U)
    net.reset_state()
    for k in range(U.shape[0]):
        net.forward(U[k])
        g = net.gradient()
        rel = np.linalg.norm(g - G_fd[k]) / np.linalg.norm(G_fd[k])
        assert rel < 1e-5, (k, rel)
    # the recurrent weights matter after several steps (the test exercises the recursion)
    assert np.linalg.norm(net.gradient_parts()["WD"]) > 1e-3


def test_sequence_kernel_matches_reference_and_finite_differences():
    net = _net(n_in=4, n_hidden=3, seed=5, normalised=False)
    rng = np.random.default_rng(7)
    U, Y = rng.normal(0, 1, (20, 4)), rng.normal(0, 1, 20)
    args = (net.WI_, net.WD_, net.bias_, net.WO_, U, Y)
    loss_ref, g_ref, y_ref = sequence_grad_reference(*args)
    loss_nb, g_nb = sequence_grad(*args)
    assert loss_nb == pytest.approx(loss_ref, rel=1e-12)
    np.testing.assert_allclose(g_nb, g_ref, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(net.predict(U), y_ref, rtol=1e-12, atol=1e-14)
    theta, h = net.get_params(), 1e-6
    g_fd = np.empty_like(theta)
    for p in range(theta.size):
        tp, tm = theta.copy(), theta.copy()
        tp[p] += h
        tm[p] -= h
        net.set_params(tp)
        lp = sequence_grad_reference(net.WI_, net.WD_, net.bias_, net.WO_, U, Y)[0]
        net.set_params(tm)
        lm = sequence_grad_reference(net.WI_, net.WD_, net.bias_, net.WO_, U, Y)[0]
        g_fd[p] = (lp - lm) / (2 * h)
    assert np.linalg.norm(g_nb - g_fd) / np.linalg.norm(g_fd) < 1e-5


# -- online rule and the learning-rate bound -------------------------------------------------


def test_learning_rate_bound_hand_values():
    # e = (3, 4): e^2 = 25; J = (1, 1): e.J = 7; ||dr/dW||^2 = 0.5 -> 2*25 / (0.5*49)
    assert learning_rate_bound([3.0, 4.0], 1.0, 1.0, 0.5) == pytest.approx(50 / 24.5)
    assert learning_rate_bound([-2.0, 1.0], 1.0, 0.0, 4.0) == pytest.approx(2 * 5 / (4 * 4))
    assert learning_rate_bound([1.0, 1.0], -1.0, 1.0, 3.0) == math.inf  # e.J = 0
    assert learning_rate_bound([1.0, 1.0], 1.0, 1.0, 0.0) == math.inf  # zero gradient
    assert learning_rate_bound([0.0, 0.0], 1.0, 1.0, 3.0) == math.inf  # at the target
    # at eta == bound eq. 27 is exactly zero, and eq. 27 follows from eqs. 20 and 26
    e, jx, jy, gsq = np.array([3.0, 4.0]), 1.0, 1.0, 0.5
    eta = learning_rate_bound(e, jx, jy, gsq)
    assert linearised_dv(eta, e, jx, jy, gsq) == pytest.approx(0.0, abs=1e-12)
    A, en = gsq * 7.0**2, 5.0
    de = -0.3 / en * A  # eq. 26 with eta = 0.3
    assert linearised_dv(0.3, e, jx, jy, gsq) == pytest.approx(de * (en + 0.5 * de))  # eq. 20


def test_online_step_zero_denominator_guard():
    for jx, jy, grad in [(0.0, 0.0, [1.0, 2.0]), (1.0, 1.0, [0.0, 0.0]), (-1.0, 1.0, [1.0, 1.0])]:
        dW, rec = online_step([1.0, 1.0], jx, jy, grad, OnlineConfig(0.5, 0.1))
        assert np.all(np.isfinite(dW)) and np.all(dW == 0.0)
        assert rec.eta_bound == math.inf and rec.eta == pytest.approx(0.05)
        assert rec.dV_lin == 0.0 and rec.V == 1.0


def test_online_step_direction_and_cap():
    grad = np.array([0.5, -1.0, 2.0])
    dW, rec = online_step([2.0, -1.0], 1.0, -1.0, grad, OnlineConfig(fraction=0.5, eta_cap=1e9))
    drive = 2.0 * 1.0 + (-1.0) * (-1.0)
    assert rec.drive == drive
    assert rec.eta == pytest.approx(0.5 * 2 * 5 / (grad @ grad * drive**2))
    np.testing.assert_allclose(dW, rec.eta * drive * grad)  # dW = -eta dJ/dW, eq. 13
    _, capped = online_step([2.0, -1.0], 1.0, -1.0, grad, OnlineConfig(fraction=0.5, eta_cap=1e-4))
    assert capped.eta == pytest.approx(0.5e-4)


_J = st.one_of(st.sampled_from([-1.0, 0.0, 1.0]), st.floats(-2.0, 2.0))  # sign or arc sensitivity


@settings(max_examples=400, deadline=None)
@given(
    e=st.tuples(st.floats(-50, 50), st.floats(-50, 50)),
    jx=_J,
    jy=_J,
    grad=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=8),
    fraction=st.floats(1e-6, 1.0),
    cap_exp=st.floats(-8, 8),
    quad=st.booleans(),
    step_max=st.one_of(st.just(math.inf), st.floats(1e-3, 10.0)),
)
def test_linearised_dv_never_positive_under_bound(e, jx, jy, grad, fraction, cap_exp, quad,
                                                  step_max):
    cfg = OnlineConfig(fraction=fraction, eta_cap=10.0**cap_exp, quadratic_guard=quad,
                       output_step_max=step_max)
    _, rec = online_step(e, jx, jy, grad, cfg)
    assert rec.eta <= rec.eta_bound
    # the output-step cap: first-order change of this output eta |drive| ||grad||^2
    assert rec.eta * abs(rec.drive) * float(np.dot(grad, grad)) <= step_max * (1 + 1e-9)
    A = float(np.dot(grad, grad)) * rec.drive**2
    assert rec.dV_lin <= 1e-12 * max(1.0, rec.eta * A)  # exactly <= 0 up to rounding
    if fraction < 0.999 and rec.update_norm > 0 and rec.eta * A > 1e-200:
        assert rec.dV_lin < 0.0
    # the test could fail: above the bound eq. 27 turns positive
    gsq = float(np.dot(grad, grad))
    bound28 = learning_rate_bound(e, jx, jy, gsq)
    if math.isfinite(bound28) and A > 1e-100 and bound28 * A > 1e-100:
        assert linearised_dv(1.5 * bound28, e, jx, jy, gsq) > 0


def test_eq28_is_looser_than_the_vector_sign_model():
    # e = (1, 0), J = (1, 1), ||dr/dW||^2 = 1: eq. 28 gives 2, the vector model needs < 1.
    e, J, gsq = np.array([1.0, 0.0]), np.array([1.0, 1.0]), 1.0
    assert learning_rate_bound(e, *J, gsq) == pytest.approx(2.0)
    assert quadratic_model_bound(*J, gsq) == pytest.approx(1.0)
    eta = 0.9 * 2.0
    dr = eta * (e @ J) * gsq  # output change of the update
    e_new = e - J * dr
    assert 0.5 * e_new @ e_new > 0.5 * e @ e  # V rises although eta is under eq. 28
    assert linearised_dv(eta, e, *J, gsq) < 0  # while the linearisation says it falls
    _, rec = online_step(e, *J, [1.0], OnlineConfig(0.9, 1e9, quadratic_guard=True))
    dr = rec.eta * rec.drive
    e_new = e - J * dr
    assert 0.5 * e_new @ e_new < 0.5 * e @ e


def test_sign_sensitivity():
    assert sign_sensitivity(0.3, 0.1) == 1.0
    assert sign_sensitivity(0.3, -0.1) == -1.0
    assert sign_sensitivity(-0.3, -0.1) == 1.0
    assert sign_sensitivity(0.3, 0.0) == 0.0
    assert sign_sensitivity(0.0, 0.4) == 0.0


@pytest.mark.parametrize("theta", [0.0, 0.7, -2.0, 3.0])
@pytest.mark.parametrize("kappa", [0.0, 1e-7, 0.3, -4.0, 15.0])
@pytest.mark.parametrize("s", [0.01, 0.1, 0.5])
def test_arc_sensitivity_matches_finite_differences_of_the_arc(theta, kappa, s):
    def end(k: float) -> np.ndarray:
        u = np.linspace(0.0, s, 4001)  # the arc's end point by quadrature of its heading
        return np.array([np.trapezoid(np.cos(theta + k * u), u),
                         np.trapezoid(np.sin(theta + k * u), u)])

    h = 1e-4
    fd = (end(kappa + h) - end(kappa - h)) / (2 * h)
    np.testing.assert_allclose(arc_sensitivity(theta, kappa, s), fd, rtol=1e-5, atol=1e-9)
    assert arc_sensitivity(theta, kappa, 0.0) == (0.0, 0.0)


def test_online_learner_arc_sensitivity_turns_towards_the_target():
    """Heading +x, target ahead and to the left: the update must raise kappa (turn left)."""
    net = _net(n_in=3, n_hidden=4, seed=5, normalised=False)
    u = np.array([0.2, -0.4, 0.3])
    cfg = OnlineConfig(fraction=0.5, eta_cap=1.0, sensitivity="arc", output_step_max=0.2)
    learner = OnlineLearner(cfg)
    with pytest.raises(ValueError, match="heading_rad"):
        learner.step(net, [0.0, 0.0], [2.0, 1.0], 0.0, np.zeros(net.config.n_params))
    net.reset_state()
    k0 = net.forward(u)
    learner.step(net, [0.0, 0.0], [2.0, 1.0], k0, net.gradient(), 0.0)  # first sample: no update
    assert learner.records_[-1].update_norm == 0.0
    rec = learner.step(net, [0.1, 0.0], [2.0, 1.0], k0, net.gradient(), 0.0)
    # a nearly straight step: J ~ (-2 kappa s / 3, 1)
    assert rec.j_x == pytest.approx(-2 * k0 * 0.1 / 3, abs=1e-3) and rec.j_y == pytest.approx(1.0, abs=1e-3)
    assert rec.drive == pytest.approx(1.0, abs=0.05)  # about e_y * J_y: the lateral error
    net.reset_state()
    k1 = net.forward(u)
    assert k1 > k0
    assert k1 - k0 == pytest.approx(0.5 * 0.2, rel=0.1)  # fraction x output-step cap, 1st order
    # "samples" gives J = 0 here: kappa did not change between the samples
    samples = OnlineLearner(OnlineConfig(sensitivity="samples"))
    samples.step(net, [0.0, 0.0], [2.0, 1.0], k0, net.gradient())
    assert samples.step(net, [0.1, 0.0], [2.0, 1.0], k0, net.gradient()).drive == 0.0
    with pytest.raises(ValueError, match="sensitivity"):
        OnlineConfig(sensitivity="finite")


def test_online_learner_drives_a_toy_plant_to_the_target():
    """Plant: position = (2 kappa, 0.5 kappa); target (1, 0.25) is reached at kappa = 0.5."""
    net = _net(n_in=3, n_hidden=4, seed=3, normalised=False)
    learner = OnlineLearner(OnlineConfig(fraction=0.5, eta_cap=1.0))
    target = np.array([1.0, 0.25])
    u = np.array([0.5, -0.2, 0.1])
    V = []
    kappa0 = None
    for _ in range(60):
        net.reset_state()  # a static task: the same single step each time
        kappa = net.forward(u)
        kappa0 = kappa if kappa0 is None else kappa0
        if len(learner.records_) == 1:  # break the tie so the first difference is non-zero
            kappa += 1e-3
        pos = np.array([2.0, 0.5]) * kappa
        rec = learner.step(net, pos, target, kappa, net.gradient())
        V.append(rec.V)
    assert learner.records_[0].update_norm == 0.0  # no previous sample on the first step
    assert V[-1] < 1e-3 * V[0]
    assert all(r.eta <= r.eta_bound for r in learner.records_)
    learner.reset()
    assert learner.prev_xy_ is None and learner.records_ == []


# -- offline training ------------------------------------------------------------------------


def _synthetic_sequences(n_seq: int, T: int, n_in: int, seed: int):
    """Targets need memory: y(k) = 0.6 y(k-1) + 0.8 tanh(w.u(k)) (a low-pass of the input)."""
    rng = np.random.default_rng(seed)
    w = rng.normal(0, 1, n_in)
    seqs = []
    for _ in range(n_seq):
        U = rng.normal(0, 1, (T, n_in)) * 2.0 + 1.0
        y, Y = 0.0, np.empty(T)
        for k in range(T):
            y = 0.6 * y + 0.8 * np.tanh(w @ (U[k] - 1.0) / 2.0)
            Y[k] = y
        seqs.append((U, Y))
    return seqs


def test_offline_training_reduces_validation_loss_and_is_deterministic():
    seqs = _synthetic_sequences(8, 40, 4, seed=11)
    cfg = DRNNConfig(n_inputs=4, n_hidden=6)
    net = DRNN(cfg)
    h = net.fit(seqs, epochs=25, lr=2e-2, seed=3, val_fraction=0.25)
    assert h.train_mse.shape == h.val_mse.shape == (26,)
    assert len(h.val_episodes) == 2 and len(h.train_episodes) == 6
    assert set(h.val_episodes) | set(h.train_episodes) == set(range(8))
    assert h.val_mse[h.best_epoch] < 0.3 * h.val_mse[0]
    assert h.train_mse[h.best_epoch] < 0.3 * h.train_mse[0]
    # the kept weights are the best epoch's
    val = [seqs[i] for i in h.val_episodes]
    sq = sum(float(np.sum((net.predict(u) - t) ** 2)) for u, t in val)
    mse = sq / sum(len(t) for _, t in val)
    assert mse == pytest.approx(h.val_mse[h.best_epoch], rel=1e-12)
    net2 = DRNN(cfg)
    h2 = net2.fit(seqs, epochs=25, lr=2e-2, seed=3, val_fraction=0.25)
    assert np.array_equal(h.val_mse, h2.val_mse)
    assert np.array_equal(net.get_params(), net2.get_params())
    h3 = DRNN(cfg).fit(seqs, epochs=2, lr=2e-2, seed=4, val_fraction=0.25)
    assert not np.array_equal(h.val_mse[:3], h3.val_mse)


def test_fit_with_chunks_runs_and_learns():
    seqs = _synthetic_sequences(4, 60, 3, seed=2)
    net = DRNN(DRNNConfig(n_inputs=3, n_hidden=5))
    h = net.fit(seqs, epochs=8, lr=2e-2, seed=0, chunk_len=15, val_fraction=0.25)
    assert h.train_mse[h.best_epoch] < 0.5 * h.train_mse[0]
    with pytest.raises(ValueError):
        net.fit(seqs[:1], epochs=1)


# -- files -----------------------------------------------------------------------------------


def test_weights_save_load_round_trip_exact(tmp_path):
    seqs = _synthetic_sequences(4, 10, N_INPUTS, seed=1)
    net = DRNN(DRNNConfig(n_hidden=5))
    net.fit(seqs, epochs=2, lr=1e-2, seed=9, dataset_meta={"seed": 42, "n_worlds": 4})
    p = net.save(tmp_path / "w.npz")
    assert not list(tmp_path.glob("*.tmp"))
    back = DRNN.load(p)
    assert back.config == net.config
    assert np.array_equal(back.get_params(), net.get_params())
    for a, b in [(back.input_norm_, net.input_norm_), (back.output_norm_, net.output_norm_)]:
        assert np.array_equal(a.mean, b.mean) and np.array_equal(a.std, b.std)
    assert back.metadata_["dataset"] == {"seed": 42, "n_worlds": 4}
    assert back.metadata_["training"]["seed"] == 9
    U = seqs[0][0]
    assert np.array_equal(back.predict(U), net.predict(U))
    with np.load(p, allow_pickle=False) as z:
        meta = json.loads(str(z["metadata"]))
    assert meta["architecture"]["n_hidden"] == 5 and meta["ftnav_version"]


def _rewrite(src, dst, drop=None, replace=None, meta_edit=None):
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "metadata"}
        meta = json.loads(str(z["metadata"]))
    if drop:
        arrays.pop(drop)
    if replace:
        arrays.update(replace)
    if meta_edit:
        meta_edit(meta)
    save_npz_atomic(dst, arrays, meta)
    return dst


@pytest.fixture
def weight_file(tmp_path):
    return _net(n_in=N_INPUTS, n_hidden=3, normalised=False).save(tmp_path / "good.npz")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"drop": "WO"}, "WO"),
        ({"replace": {"WI": np.zeros((3, 5))}}, "WI"),
        ({"replace": {"WD": np.array([1.0, np.nan, 0.0])}}, "WD"),
        ({"replace": {"bias": np.zeros(3, dtype=np.int64)}}, "bias"),
        ({"meta_edit": lambda m: m["architecture"].pop("n_hidden")},
         "metadata.architecture.n_hidden"),
        ({"meta_edit": lambda m: m["architecture"].update(n_hidden="3")},
         "metadata.architecture.n_hidden"),
        ({"meta_edit": lambda m: m.pop("normalisation")}, "metadata.normalisation"),
        ({"meta_edit": lambda m: m["normalisation"]["inputs"].update(std=[0.0] * N_INPUTS)},
         "metadata.normalisation.inputs"),
        ({"meta_edit": lambda m: m["normalisation"]["output"].update(mean=[1.0, 2.0])},
         "metadata.normalisation.output"),
        ({"meta_edit": lambda m: m.update(format="something")}, "metadata.format"),
        ({"meta_edit": lambda m: m.update(format_version=99)}, "metadata.format_version"),
    ],
)
def test_malformed_weight_file_names_file_and_field(weight_file, tmp_path, kwargs, field):
    bad = _rewrite(weight_file, tmp_path / "bad.npz", **kwargs)
    with pytest.raises(InputError) as ei:
        DRNN.load(bad)
    assert ei.value.file == str(bad)
    assert ei.value.field == field


def test_unreadable_weight_files(tmp_path, weight_file):
    with pytest.raises(InputError, match="file not found"):
        DRNN.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    with pytest.raises(InputError) as ei:
        DRNN.load(junk)
    assert ei.value.file == str(junk)
    # an object array needs pickle: refused, naming the array
    obj = tmp_path / "obj.npz"
    with np.load(weight_file, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["WO"] = np.array([{"a": 1}], dtype=object)
    np.savez(obj, **arrays)
    with pytest.raises(InputError) as ei:
        DRNN.load(obj)
    assert ei.value.field == "WO"
    # bad JSON metadata
    bad_json = tmp_path / "badjson.npz"
    arrays["WO"] = np.zeros(3)
    arrays["metadata"] = np.array("{not json")
    np.savez(bad_json, **arrays)
    with pytest.raises(InputError) as ei:
        DRNN.load(bad_json)
    assert ei.value.field == "metadata"
    assert zipfile.is_zipfile(bad_json)


def test_dataset_round_trip_and_validation(tmp_path):
    rng = np.random.default_rng(0)
    inputs, targets = rng.normal(size=(9, N_INPUTS)), rng.normal(size=9)
    episode = np.array([0, 0, 0, 1, 1, 2, 2, 2, 2])
    ds = DrnnDataset(inputs, targets, episode, np.array([10, 11, 12]), seed=5,
                     params={"n_worlds": 3, "robot": "paper"})
    p = ds.save(tmp_path / "ds.npz")
    back = DrnnDataset.load(p)
    assert back.seed == 5 and back.params == {"n_worlds": 3, "robot": "paper"}
    for name in ("inputs", "targets", "episode", "world_seeds"):
        assert np.array_equal(getattr(back, name), getattr(ds, name))
    assert [len(t) for _, t in back.sequences()] == [3, 2, 4]
    assert np.array_equal(back.sequences()[1][0], inputs[3:5])
    with pytest.raises(InputError) as ei:
        DrnnDataset(inputs, targets, episode[::-1].copy(), np.array([10, 11, 12]), seed=5)
    assert ei.value.field == "episode"
    bad = _rewrite(p, tmp_path / "bad.npz", replace={"targets": targets[:-1]})
    with pytest.raises(InputError) as ei:
        DrnnDataset.load(bad)
    assert (ei.value.file, ei.value.field) == (str(bad), "targets")
    bad = _rewrite(p, tmp_path / "bad2.npz", meta_edit=lambda m: m.pop("seed"))
    with pytest.raises(InputError) as ei:
        DrnnDataset.load(bad)
    assert ei.value.field == "metadata.seed"
    bad = _rewrite(p, tmp_path / "bad3.npz", drop="world_seeds")
    with pytest.raises(InputError) as ei:
        DrnnDataset.load(bad)
    assert ei.value.field == "world_seeds"
