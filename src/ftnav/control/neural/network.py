"""The paper's Diagonal Recurrent Neural Network (sections 2.2-2.3): network, RTRL, offline training.

One hidden layer of ``n_hidden`` tanh neurons, each fed back only onto itself (Ku and Lee,
1995), and a linear output without output bias::

    S_j(k) = sum_i WI_ji I_i(k) + WD_j X_j(k-1) + b_j,   X_j(k) = tanh(S_j(k)),
    y(k)   = sum_j WO_j X_j(k).

``y`` is the normalised output; the physical output is the signed curvature
``kappa = out_mean + out_std * y`` (1/m, positive turns left, 0 is straight). Inputs are
normalised ``I = (u - in_mean) / in_std`` from the raw vector of :func:`build_input`.

Real-time recurrent learning (RTRL) gives the exact ``dkappa/dW`` at every step cheaply,
because ``X_j`` depends only on the weights of neuron ``j``:

    P^WI_ji(k) = f'(S_j) (I_i(k)   + WD_j P^WI_ji(k-1))
    P^WD_j(k)  = f'(S_j) (X_j(k-1) + WD_j P^WD_j(k-1))
    P^b_j(k)   = f'(S_j) (1        + WD_j P^b_j(k-1))
    dy/dWI_ji = WO_j P^WI_ji,  dy/dWD_j = WO_j P^WD_j,  dy/db_j = WO_j P^b_j,  dy/dWO_j = X_j.

Phase 1 (:meth:`DRNN.fit`) trains offline on episode sequences with these recursions and a
hand-written Adam; phase 2 (:class:`~ftnav.control.neural.online.OnlineLearner`, in
:mod:`ftnav.control.neural.online`) is the paper's online rule (eqs. 12-16) with the Lyapunov
learning-rate bound (eq. 28). See docs/neural_navigator.md.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

import ftnav
from ftnav.control.drnn_data import load_npz_checked, save_npz_atomic
from ftnav.errors import InputError
from ftnav.geometry import wrap_to_pi

__all__ = [
    "N_SECTORS",
    "N_INPUTS",
    "INPUT_NAMES",
    "KAPPA_MAX_1PM",
    "WEIGHTS_FORMAT",
    "DRNNConfig",
    "Normalizer",
    "TrainingHistory",
    "DRNN",
    "build_input",
    "radius_to_curvature",
    "curvature_to_radius",
    "drnn_step",
    "sequence_grad",
    "output_gradient",
]

N_SECTORS = 20
N_INPUTS = N_SECTORS + 3
INPUT_NAMES: tuple[str, ...] = (
    *(f"sector_{j:02d}_m" for j in range(N_SECTORS)),
    "goal_distance_m",
    "gamma_ref_rad",
    "kappa_geo_1pm",
)
KAPPA_MAX_1PM = 20.0
"""Default bound on |curvature| (1/m): turning radii below 5 cm are treated as 5 cm."""

WEIGHTS_FORMAT = "ftnav.drnn_weights"
_WEIGHTS_FORMAT_VERSION = 1


# ----------------------------------------------------------------------------------------------
# Inputs and the curvature representation
# ----------------------------------------------------------------------------------------------


def radius_to_curvature(radius_m: float, kappa_max_1pm: float = KAPPA_MAX_1PM) -> float:
    """Signed curvature ``1/r`` (1/m) of a signed turning radius, clamped to ``+-kappa_max``.

    ``r = +-inf`` (straight) gives 0; ``r = 0`` (turn in place) gives ``+kappa_max`` for ``+0.0``
    and ``-kappa_max`` for ``-0.0``. NaN raises ``ValueError``.

    >>> radius_to_curvature(2.0), radius_to_curvature(float("inf")), radius_to_curvature(-0.01)
    (0.5, 0.0, -20.0)
    """
    r = float(radius_m)
    if math.isnan(r):
        raise ValueError("radius_m is NaN")
    if r == 0.0:
        return math.copysign(kappa_max_1pm, r)
    return float(np.clip(1.0 / r, -kappa_max_1pm, kappa_max_1pm))


def curvature_to_radius(kappa_1pm: float) -> float:
    """Signed turning radius ``1/kappa`` (m); ``inf`` for ``kappa == 0`` (straight).

    >>> curvature_to_radius(0.5), curvature_to_radius(0.0), curvature_to_radius(-4.0)
    (2.0, inf, -0.25)
    """
    k = float(kappa_1pm)
    if math.isnan(k):
        raise ValueError("kappa_1pm is NaN")
    return math.inf if k == 0.0 else 1.0 / k


def build_input(
    sector_distances_m: ArrayLike,
    goal_distance_m: float,
    gamma_ref_rad: float,
    kappa_geo_1pm: float,
    kappa_max_1pm: float = KAPPA_MAX_1PM,
) -> NDArray[np.float64]:
    """The raw network input ``(23,)``: 20 sector distances, goal distance, gamma_ref, kappa_geo.

    ``gamma_ref_rad`` is wrapped to ``[-pi, pi)``; ``kappa_geo_1pm`` (the geometric navigator's
    proposed radius as signed curvature, see :func:`radius_to_curvature`) is clamped to
    ``+-kappa_max_1pm``. Non-finite or negative distances raise :class:`InputError`.

    >>> u = build_input(np.full(20, 4.0), 3.0, 0.25, 0.0)
    >>> u.shape, u[20:].tolist()
    ((23,), [3.0, 0.25, 0.0])
    """
    d = np.asarray(sector_distances_m, dtype=float)
    if d.shape != (N_SECTORS,):
        raise InputError("build_input", "sector_distances_m", f"shape {d.shape}, expected (20,)")
    if not np.all(np.isfinite(d)) or np.any(d < 0):
        raise InputError("build_input", "sector_distances_m", "must be finite and >= 0")
    g = float(goal_distance_m)
    if not math.isfinite(g) or g < 0:
        raise InputError("build_input", "goal_distance_m", f"must be finite and >= 0, got {g}")
    a = float(gamma_ref_rad)
    if not math.isfinite(a):
        raise InputError("build_input", "gamma_ref_rad", f"must be finite, got {a}")
    k = float(kappa_geo_1pm)
    if math.isnan(k):
        raise InputError("build_input", "kappa_geo_1pm", "is NaN")
    out = np.empty(N_INPUTS)
    out[:N_SECTORS] = d
    out[N_SECTORS] = g
    out[N_SECTORS + 1] = float(wrap_to_pi(a))
    out[N_SECTORS + 2] = float(np.clip(k, -kappa_max_1pm, kappa_max_1pm))
    return out


# ----------------------------------------------------------------------------------------------
# Config, normaliser
# ----------------------------------------------------------------------------------------------


MAX_WEIGHT = 1e6
"""Largest weight magnitude a weight file may hold (trained networks stay below 100)."""


@dataclass(frozen=True, slots=True)
class DRNNConfig:
    """Architecture and initialisation of a :class:`DRNN`.

    ``WI`` and ``WO`` start Gaussian with std ``init_scale / sqrt(fan_in)``, ``WD`` uniform in
    ``[-wd_init_max, wd_init_max]`` (``|WD| < 1`` keeps each neuron's own loop contracting),
    biases zero. The random numbers come from the generator passed to :meth:`DRNN.initialize`.
    """

    n_inputs: int = N_INPUTS
    n_hidden: int = 12
    activation: str = "tanh"
    init_scale: float = 1.0
    wd_init_max: float = 0.5

    def __post_init__(self) -> None:
        if self.n_inputs < 1 or self.n_hidden < 1:
            raise ValueError("DRNNConfig needs n_inputs >= 1 and n_hidden >= 1")
        if self.activation != "tanh":
            raise ValueError(f"DRNNConfig.activation must be 'tanh', got {self.activation!r}")
        if not (self.init_scale > 0 and 0 <= self.wd_init_max < 1):
            raise ValueError("DRNNConfig needs init_scale > 0 and 0 <= wd_init_max < 1")

    @property
    def n_params(self) -> int:
        return self.n_hidden * self.n_inputs + 3 * self.n_hidden


@dataclass(frozen=True, slots=True)
class Normalizer:
    """Affine z-score normalisation ``z = (x - mean) / std``; ``mean``, ``std`` are ``(n,)``.

    >>> nz = Normalizer.fit(np.array([[0.0, 5.0], [2.0, 5.0]]))
    >>> nz.mean.tolist(), nz.std.tolist(), nz.transform(np.array([2.0, 5.0])).tolist()
    ([1.0, 5.0], [1.0, 1.0], [1.0, 0.0])
    """

    mean: NDArray[np.float64]
    std: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.mean.ndim != 1 or self.mean.shape != self.std.shape:
            raise ValueError("Normalizer mean and std must be 1-D of equal shape")
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.std))):
            raise ValueError("Normalizer mean and std must be finite")
        if np.any(self.std <= 0):
            raise ValueError("Normalizer std must be > 0")

    @classmethod
    def identity(cls, n: int) -> Normalizer:
        return cls(np.zeros(n), np.ones(n))

    @classmethod
    def fit(cls, data: ArrayLike, min_std: float = 1e-8) -> Normalizer:
        """Mean and std per column of ``data`` ``(N, n)`` (or ``(N,)`` for one column).

        A column whose std is below ``min_std`` (constant) gets std 1, so it maps to 0.
        """
        x = np.asarray(data, dtype=float)
        if x.ndim == 1:
            x = x[:, None]
        if x.ndim != 2 or x.shape[0] < 1:
            raise ValueError("Normalizer.fit needs data of shape (N, n) with N >= 1")
        mean = x.mean(axis=0)
        std = x.std(axis=0)
        std = np.where(std < min_std, 1.0, std)
        return cls(mean, std)

    def transform(self, x: ArrayLike) -> NDArray[np.float64]:
        return (np.asarray(x, dtype=float) - self.mean) / self.std

    def inverse_transform(self, z: ArrayLike) -> NDArray[np.float64]:
        return np.asarray(z, dtype=float) * self.std + self.mean

    def to_dict(self) -> dict[str, list[float]]:
        return {"mean": [float(v) for v in self.mean], "std": [float(v) for v in self.std]}


# ----------------------------------------------------------------------------------------------
# Pure numerics: one RTRL step (reference) and the compiled sequence kernels
# ----------------------------------------------------------------------------------------------


def drnn_step(
    WI: NDArray[np.float64],
    WD: NDArray[np.float64],
    b: NDArray[np.float64],
    WO: NDArray[np.float64],
    I: NDArray[np.float64],
    X_prev: NDArray[np.float64],
    P_WI: NDArray[np.float64],
    P_WD: NDArray[np.float64],
    P_b: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
           NDArray[np.float64], NDArray[np.float64]]:
    """One recurrent step with the RTRL recursions (normalised units); nothing is modified.

    Parameters
    ----------
    WI : (H, N) ; WD, b, WO : (H,) -- weights.
    I : (N,) -- normalised input at step k.
    X_prev : (H,) -- hidden state at k-1.
    P_WI : (H, N) ; P_WD, P_b : (H,) -- sensitivities dX_j/dW of neuron j's own weights at k-1.

    Returns
    -------
    y, X, S, P_WI, P_WD, P_b : the output, the new state ``(H,)``, the pre-activation ``(H,)``
    and the new sensitivities.

    >>> H, N = 2, 3
    >>> z = np.zeros(H)
    >>> y, X, S, *_ = drnn_step(np.ones((H, N)), z, z, np.ones(H), np.zeros(N), z,
    ...                         np.zeros((H, N)), z, z)
    >>> y, X.tolist()
    (0.0, [0.0, 0.0])
    """
    S = WI @ I + WD * X_prev + b
    X = np.tanh(S)
    d = 1.0 - X * X
    P_WI_new = d[:, None] * (I[None, :] + WD[:, None] * P_WI)
    P_WD_new = d * (X_prev + WD * P_WD)
    P_b_new = d * (1.0 + WD * P_b)
    return float(WO @ X), X, S, P_WI_new, P_WD_new, P_b_new


def output_gradient(
    WO: NDArray[np.float64],
    X: NDArray[np.float64],
    P_WI: NDArray[np.float64],
    P_WD: NDArray[np.float64],
    P_b: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Flat ``dy/dW`` ``(H*N + 3H,)`` in parameter order ``[WI (row-major), WD, b, WO]``."""
    return np.concatenate([(WO[:, None] * P_WI).ravel(), WO * P_WD, WO * P_b, X])


def sequence_grad_reference(
    WI: NDArray[np.float64],
    WD: NDArray[np.float64],
    b: NDArray[np.float64],
    WO: NDArray[np.float64],
    U: NDArray[np.float64],
    Y: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Plain reference of the sequence kernel, from a zero state: ``(sse/2, grad, y_pred)``.

    ``U`` ``(T, N)`` normalised inputs, ``Y`` ``(T,)`` normalised targets; ``grad`` is the flat
    gradient of ``1/2 sum_k (y_k - Y_k)^2``; ``y_pred`` ``(T,)``.
    """
    H, N = WI.shape
    X = np.zeros(H)
    P_WI, P_WD, P_b = np.zeros((H, N)), np.zeros(H), np.zeros(H)
    grad = np.zeros(H * N + 3 * H)
    half_sse = 0.0
    y_pred = np.empty(U.shape[0])
    for k in range(U.shape[0]):
        y, X, _, P_WI, P_WD, P_b = drnn_step(WI, WD, b, WO, U[k], X, P_WI, P_WD, P_b)
        err = y - Y[k]
        half_sse += 0.5 * err * err
        grad += err * output_gradient(WO, X, P_WI, P_WD, P_b)
        y_pred[k] = y
    return half_sse, grad, y_pred


@njit(cache=True)
def _sequence_grad_nb(WI, WD, b, WO, U, Y, X, P_WI, P_WD, P_b, gWI, gWD, gb, gWO):
    """Compiled RTRL over a sequence: updates state/sensitivities in place, accumulates grads."""
    H, N = WI.shape
    half_sse = 0.0
    for k in range(U.shape[0]):
        y = 0.0
        for j in range(H):
            s = b[j] + WD[j] * X[j]
            for i in range(N):
                s += WI[j, i] * U[k, i]
            x = np.tanh(s)
            d = 1.0 - x * x
            wd = WD[j]
            for i in range(N):
                P_WI[j, i] = d * (U[k, i] + wd * P_WI[j, i])
            P_WD[j] = d * (X[j] + wd * P_WD[j])
            P_b[j] = d * (1.0 + wd * P_b[j])
            X[j] = x
            y += WO[j] * x
        err = y - Y[k]
        half_sse += 0.5 * err * err
        for j in range(H):
            ew = err * WO[j]
            for i in range(N):
                gWI[j, i] += ew * P_WI[j, i]
            gWD[j] += ew * P_WD[j]
            gb[j] += ew * P_b[j]
            gWO[j] += err * X[j]
    return half_sse


@njit(cache=True)
def _predict_nb(WI, WD, b, WO, U):
    """Compiled forward pass over a sequence from a zero state: ``y`` ``(T,)`` normalised."""
    H, N = WI.shape
    X = np.zeros(H)
    out = np.empty(U.shape[0])
    for k in range(U.shape[0]):
        y = 0.0
        for j in range(H):
            s = b[j] + WD[j] * X[j]
            for i in range(N):
                s += WI[j, i] * U[k, i]
            X[j] = np.tanh(s)
            y += WO[j] * X[j]
        out[k] = y
    return out


def sequence_grad(
    WI: NDArray[np.float64],
    WD: NDArray[np.float64],
    b: NDArray[np.float64],
    WO: NDArray[np.float64],
    U: NDArray[np.float64],
    Y: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64]]:
    """Compiled equivalent of :func:`sequence_grad_reference` (without ``y_pred``)."""
    H, N = WI.shape
    gWI, gWD, gb, gWO = np.zeros((H, N)), np.zeros(H), np.zeros(H), np.zeros(H)
    half_sse = _sequence_grad_nb(WI, WD, b, WO, np.ascontiguousarray(U, dtype=np.float64),
                                 np.ascontiguousarray(Y, dtype=np.float64), np.zeros(H),
                                 np.zeros((H, N)), np.zeros(H), np.zeros(H), gWI, gWD, gb, gWO)
    return float(half_sse), np.concatenate([gWI.ravel(), gWD, gb, gWO])


# ----------------------------------------------------------------------------------------------
# The network
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class TrainingHistory:
    """Per-epoch mean squared error of the physical output (curvature, 1/m^2).

    ``train_mse`` and ``val_mse`` are ``(epochs + 1,)``: entry 0 is before training, entry ``e``
    after epoch ``e``, each evaluated with the weights of that moment from a reset state over the
    whole split. ``best_epoch`` is the epoch whose weights were kept (``restore_best``).
    """

    train_mse: NDArray[np.float64]
    val_mse: NDArray[np.float64]
    train_episodes: NDArray[np.int64]
    val_episodes: NDArray[np.int64]
    best_epoch: int


class DRNN:
    """Diagonal recurrent network with RTRL sensitivities (see module docstring).

    The constructor stores the config only. :meth:`initialize` (or :meth:`fit`, or
    :meth:`load`) creates the learned state: ``WI_ (H, N)``, ``WD_ (H,)``, ``bias_ (H,)``,
    ``WO_ (H,)`` (no output bias: the output normaliser's mean is the fixed offset),
    ``input_norm_``, ``output_norm_``; the running state is ``X_ (H,)``, ``S_ (H,)``,
    ``P_WI_ (H, N)``, ``P_WD_ (H,)``, ``P_b_ (H,)`` and ``output_`` (last curvature, 1/m).

    >>> net = DRNN(DRNNConfig(n_inputs=3, n_hidden=4)).initialize(np.random.default_rng(0))
    >>> kappa = net.forward(np.array([0.1, -0.2, 0.3]))
    >>> net.gradient().shape == (net.config.n_params,)
    True
    """

    def __init__(self, config: DRNNConfig | None = None) -> None:
        self.config = config if config is not None else DRNNConfig()
        self.metadata_: dict[str, Any] = {}

    # -- state ---------------------------------------------------------------------------------

    def initialize(self, rng: np.random.Generator) -> DRNN:
        """Draw initial weights from ``rng``, set identity normalisers, reset the state."""
        c = self.config
        H, N = c.n_hidden, c.n_inputs
        self.WI_ = rng.normal(0.0, c.init_scale / math.sqrt(N), size=(H, N))
        self.WD_ = rng.uniform(-c.wd_init_max, c.wd_init_max, size=H)
        self.bias_ = np.zeros(H)
        self.WO_ = rng.normal(0.0, c.init_scale / math.sqrt(H), size=H)
        self.input_norm_ = Normalizer.identity(N)
        self.output_norm_ = Normalizer.identity(1)
        self.reset_state()
        return self

    def reset_state(self) -> None:
        """Zero the hidden state and the RTRL sensitivities (start of an episode)."""
        H, N = self.config.n_hidden, self.config.n_inputs
        self.X_ = np.zeros(H)
        self.S_ = np.zeros(H)
        self.P_WI_ = np.zeros((H, N))
        self.P_WD_ = np.zeros(H)
        self.P_b_ = np.zeros(H)
        self.output_ = float(self.output_norm_.mean[0]) if hasattr(self, "output_norm_") else 0.0

    def _check_fitted(self) -> None:
        if not hasattr(self, "WI_"):
            raise RuntimeError("DRNN has no weights: call initialize(rng), fit(...) or load(path)")

    # -- forward and gradient ------------------------------------------------------------------

    def forward(self, I: ArrayLike) -> float:
        """One recurrent step on a raw input ``(n_inputs,)``; returns the curvature (1/m).

        Updates ``X_``, ``S_`` and the RTRL sensitivities so that :meth:`gradient` gives
        ``dkappa(k)/dW`` for this step.
        """
        self._check_fitted()
        u = np.asarray(I, dtype=float)
        if u.shape != (self.config.n_inputs,):
            raise ValueError(f"forward needs input shape ({self.config.n_inputs},), got {u.shape}")
        z = self.input_norm_.transform(u)
        y, self.X_, self.S_, self.P_WI_, self.P_WD_, self.P_b_ = drnn_step(
            self.WI_, self.WD_, self.bias_, self.WO_, z, self.X_, self.P_WI_, self.P_WD_, self.P_b_
        )
        self.output_ = float(self.output_norm_.inverse_transform(np.array([y]))[0])
        return self.output_

    @property
    def output_scale(self) -> float:
        """``dkappa/dy``: the output normaliser's std (1/m per normalised unit)."""
        return float(self.output_norm_.std[0])

    def gradient(self) -> NDArray[np.float64]:
        """Exact ``dkappa/dW`` ``(n_params,)`` of the last :meth:`forward` (1/m per weight unit).

        Parameter order as :meth:`get_params`: ``[WI_ row-major, WD_, bias_, WO_]``.
        """
        self._check_fitted()
        return self.output_scale * output_gradient(self.WO_, self.X_, self.P_WI_, self.P_WD_,
                                                   self.P_b_)

    def gradient_parts(self) -> dict[str, NDArray[np.float64]]:
        """:meth:`gradient` split by weight.

        Keys and shapes: ``"WI" (H, N)``, ``"WD" (H,)``, ``"bias" (H,)``, ``"WO" (H,)``.
        """
        return self._unpack(self.gradient())

    # -- parameters ----------------------------------------------------------------------------

    def get_params(self) -> NDArray[np.float64]:
        """All weights as one flat copy ``(n_params,)``: ``[WI_ row-major, WD_, bias_, WO_]``."""
        self._check_fitted()
        return np.concatenate([self.WI_.ravel(), self.WD_, self.bias_, self.WO_])

    def set_params(self, theta: ArrayLike) -> None:
        """Set all weights from a flat vector (copied); the running state is kept."""
        t = np.asarray(theta, dtype=float)
        if t.shape != (self.config.n_params,):
            raise ValueError(f"set_params needs shape ({self.config.n_params},), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("set_params: parameters must be finite")
        p = self._unpack(t.copy())
        self.WI_, self.WD_, self.bias_, self.WO_ = p["WI"], p["WD"], p["bias"], p["WO"]

    def _unpack(self, t: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        H, N = self.config.n_hidden, self.config.n_inputs
        a = H * N
        return {"WI": t[:a].reshape(H, N), "WD": t[a:a + H], "bias": t[a + H:a + 2 * H],
                "WO": t[a + 2 * H:a + 3 * H]}

    # -- sequences -----------------------------------------------------------------------------

    def predict(self, inputs: ArrayLike) -> NDArray[np.float64]:
        """Curvature ``(T,)`` (1/m) over a raw input sequence ``(T, n_inputs)`` from a zero state.

        Does not touch the running state ``X_`` / sensitivities.
        """
        self._check_fitted()
        U = self.input_norm_.transform(np.asarray(inputs, dtype=float))
        if U.ndim != 2 or U.shape[1] != self.config.n_inputs:
            raise ValueError(f"predict needs shape (T, {self.config.n_inputs}), got {U.shape}")
        y = _predict_nb(self.WI_, self.WD_, self.bias_, self.WO_, np.ascontiguousarray(U))
        return self.output_norm_.inverse_transform(y)

    def _mse(self, seqs: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> float:
        if not seqs:
            return math.nan
        sq = sum(float(np.sum((self.predict(u) - t) ** 2)) for u, t in seqs)
        return sq / sum(t.shape[0] for _, t in seqs)

    def fit(
        self,
        sequences: list[tuple[ArrayLike, ArrayLike]],
        epochs: int = 50,
        lr: float = 1e-2,
        seed: int = 0,
        *,
        val_fraction: float = 0.2,
        chunk_len: int | None = None,
        clip_norm: float = 10.0,
        beta1: float = 0.9,
        beta2: float = 0.999,
        restore_best: bool = True,
        dataset_meta: dict[str, Any] | None = None,
    ) -> TrainingHistory:
        """Phase 1: supervised training through time on episode sequences (RTRL + Adam).

        Parameters
        ----------
        sequences : list of ``(inputs (T, n_inputs), targets (T,))``
            Raw inputs (see :func:`build_input`) and target curvature (1/m), one per episode.
        epochs, lr : number of passes and Adam step size.
        seed : seeds the episode split, the initial weights and the per-epoch shuffle.
        val_fraction : share of episodes (at least one) held out for validation.
        chunk_len : if set, Adam steps every ``chunk_len`` steps inside an episode while the state
            and sensitivities carry on (real-time RTRL); else one step per episode (exact
            gradient of the episode loss).
        clip_norm : clip of the global gradient norm (normalised units).
        restore_best : keep the weights of the epoch with the lowest validation MSE.
        dataset_meta : recorded in ``metadata_["dataset"]`` (e.g. the data set's seed and params).

        The loss of a chunk is ``1/2 mean_k (y_k - y*_k)^2`` on normalised targets; the
        normalisers are fitted on the training episodes only. Deterministic for a seed.
        """
        seqs = [(np.asarray(u, dtype=float), np.asarray(t, dtype=float)) for u, t in sequences]
        N = self.config.n_inputs
        for k, (u, t) in enumerate(seqs):
            if u.ndim != 2 or u.shape[1] != N or t.shape != (u.shape[0],) or u.shape[0] < 1:
                raise ValueError(f"sequence {k}: need inputs (T, {N}) and targets (T,), T >= 1")
            if not (np.all(np.isfinite(u)) and np.all(np.isfinite(t))):
                raise ValueError(f"sequence {k}: contains NaN or inf")
        if epochs < 0 or not lr > 0 or not 0 <= val_fraction < 1:
            raise ValueError("fit needs epochs >= 0, lr > 0, 0 <= val_fraction < 1")
        if chunk_len is not None and chunk_len < 1:
            raise ValueError("chunk_len must be >= 1")
        n_val = 0 if val_fraction == 0 else max(1, int(round(val_fraction * len(seqs))))
        if len(seqs) - n_val < 1:
            raise ValueError(f"fit needs at least {n_val + 1} sequences, got {len(seqs)}")

        ss_split, ss_init, ss_shuffle = np.random.SeedSequence(seed).spawn(3)
        order = np.random.default_rng(ss_split).permutation(len(seqs))
        val_idx, train_idx = np.sort(order[:n_val]), np.sort(order[n_val:])
        train = [seqs[i] for i in train_idx]
        val = [seqs[i] for i in val_idx]

        self.initialize(np.random.default_rng(ss_init))
        self.input_norm_ = Normalizer.fit(np.concatenate([u for u, _ in train]))
        self.output_norm_ = Normalizer.fit(np.concatenate([t for _, t in train]))
        train_n = [(self.input_norm_.transform(u), (t - self.output_norm_.mean[0])
                    / self.output_norm_.std[0]) for u, t in train]
        shuffle_rng = np.random.default_rng(ss_shuffle)

        H = self.config.n_hidden
        theta = self.get_params()
        m = np.zeros_like(theta)
        v = np.zeros_like(theta)
        step = 0
        train_mse = [self._mse(train)]
        val_mse = [self._mse(val)]
        best = (val_mse[0] if val else train_mse[0], 0, theta.copy())
        for epoch in range(1, epochs + 1):
            for e in shuffle_rng.permutation(len(train_n)):
                U, Y = train_n[e]
                T = U.shape[0]
                L = T if chunk_len is None else chunk_len
                X, P_WI, P_WD, P_b = np.zeros(H), np.zeros((H, N)), np.zeros(H), np.zeros(H)
                for a in range(0, T, L):
                    gWI, gWD, gb, gWO = np.zeros((H, N)), np.zeros(H), np.zeros(H), np.zeros(H)
                    Uc, Yc = np.ascontiguousarray(U[a:a + L]), np.ascontiguousarray(Y[a:a + L])
                    _sequence_grad_nb(self.WI_, self.WD_, self.bias_, self.WO_, Uc, Yc,
                                      X, P_WI, P_WD, P_b, gWI, gWD, gb, gWO)
                    g = np.concatenate([gWI.ravel(), gWD, gb, gWO]) / Uc.shape[0]
                    gn = float(np.linalg.norm(g))
                    if gn > clip_norm:
                        g *= clip_norm / gn
                    step += 1
                    m = beta1 * m + (1 - beta1) * g
                    v = beta2 * v + (1 - beta2) * g * g
                    mhat = m / (1 - beta1**step)
                    vhat = v / (1 - beta2**step)
                    theta = theta - lr * mhat / (np.sqrt(vhat) + 1e-8)
                    self.set_params(theta)
            train_mse.append(self._mse(train))
            val_mse.append(self._mse(val))
            score = val_mse[-1] if val else train_mse[-1]
            if score < best[0]:
                best = (score, epoch, theta.copy())
        best_epoch = epochs
        if restore_best:
            best_epoch = best[1]
            self.set_params(best[2])
        self.reset_state()
        self.metadata_ = {
            "dataset": dict(dataset_meta or {}),
            "training": {
                "method": "RTRL + Adam", "epochs": epochs, "lr": lr, "seed": seed,
                "val_fraction": val_fraction, "chunk_len": chunk_len, "clip_norm": clip_norm,
                "beta1": beta1, "beta2": beta2, "restore_best": restore_best,
                "best_epoch": best_epoch, "n_train_episodes": len(train),
                "n_val_episodes": len(val),
                "final_train_mse": train_mse[best_epoch],
                "final_val_mse": val_mse[best_epoch] if val else None,
            },
        }
        return TrainingHistory(np.array(train_mse), np.array(val_mse), train_idx.astype(np.int64),
                               val_idx.astype(np.int64), best_epoch)

    # -- files ---------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write weights, normalisers and metadata to an ``.npz`` (atomically, no pickle)."""
        self._check_fitted()
        c = self.config
        meta = {
            "format": WEIGHTS_FORMAT,
            "format_version": _WEIGHTS_FORMAT_VERSION,
            "ftnav_version": ftnav.__version__,
            "architecture": {"n_inputs": c.n_inputs, "n_hidden": c.n_hidden,
                             "activation": c.activation, "init_scale": c.init_scale,
                             "wd_init_max": c.wd_init_max, "output_bias": False,
                             "output": "signed curvature kappa_1pm",
                             "input_names": list(INPUT_NAMES) if c.n_inputs == N_INPUTS else None},
            "normalisation": {"inputs": self.input_norm_.to_dict(),
                              "output": self.output_norm_.to_dict()},
            "dataset": self.metadata_.get("dataset", {}),
            "training": self.metadata_.get("training", {}),
        }
        arrays = {"WI": self.WI_, "WD": self.WD_, "bias": self.bias_, "WO": self.WO_}
        return save_npz_atomic(path, arrays, meta, compressed=False)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> DRNN:
        """Read a weight file; a missing or malformed field raises ``InputError``."""
        fname = str(path)
        arrays, meta = load_npz_checked(path, ["WI", "WD", "bias", "WO"])
        if meta.get("format") != WEIGHTS_FORMAT:
            raise InputError(fname, "metadata.format", f"expected {WEIGHTS_FORMAT!r}")
        if meta.get("format_version") != _WEIGHTS_FORMAT_VERSION:
            raise InputError(fname, "metadata.format_version",
                             f"unsupported {meta.get('format_version')!r}")
        arch = _get(meta, "architecture", dict, fname)
        try:
            config = DRNNConfig(
                n_inputs=_get(arch, "n_inputs", int, fname, "architecture."),
                n_hidden=_get(arch, "n_hidden", int, fname, "architecture."),
                activation=_get(arch, "activation", str, fname, "architecture."),
                init_scale=float(_get(arch, "init_scale", (int, float), fname, "architecture.")),
                wd_init_max=float(_get(arch, "wd_init_max", (int, float), fname, "architecture.")),
            )
        except ValueError as exc:
            raise InputError(fname, "metadata.architecture", str(exc)) from None
        if arch.get("output_bias", False) is not False:
            raise InputError(fname, "metadata.architecture.output_bias", "must be false")
        H, N = config.n_hidden, config.n_inputs
        shapes = {"WI": (H, N), "WD": (H,), "bias": (H,), "WO": (H,)}
        w: dict[str, NDArray[np.float64]] = {}
        for name, shape in shapes.items():
            a = arrays[name]
            if a.dtype.kind != "f":
                raise InputError(fname, name, f"dtype {a.dtype}, expected float")
            if a.shape != shape:
                raise InputError(fname, name, f"shape {a.shape}, architecture needs {shape}")
            if not np.all(np.isfinite(a)):
                raise InputError(fname, name, "contains NaN or inf")
            if a.size and float(np.max(np.abs(a))) > MAX_WEIGHT:
                raise InputError(fname, name, f"a weight of magnitude over {MAX_WEIGHT:g} (the network would "
                                 "overflow at run time)")
            w[name] = np.array(a, dtype=np.float64)
        norm = _get(meta, "normalisation", dict, fname)
        norms = {}
        for key, n in (("inputs", N), ("output", 1)):
            d = _get(norm, key, dict, fname, "normalisation.")
            field_name = f"metadata.normalisation.{key}"
            try:
                mean = np.array(d["mean"], dtype=np.float64)
                std = np.array(d["std"], dtype=np.float64)
                if mean.shape != (n,):
                    raise ValueError(f"needs mean/std of length {n}, got shape {mean.shape}")
                norms[key] = Normalizer(mean, std)
            except (KeyError, TypeError, ValueError) as exc:
                raise InputError(fname, field_name, f"invalid ({exc!s})") from None
        net = cls(config)
        net.WI_, net.WD_, net.bias_, net.WO_ = w["WI"], w["WD"], w["bias"], w["WO"]
        net.input_norm_, net.output_norm_ = norms["inputs"], norms["output"]
        net.metadata_ = {"dataset": meta.get("dataset", {}), "training": meta.get("training", {}),
                         "ftnav_version": meta.get("ftnav_version")}
        net.reset_state()
        return net


def _get(d: dict[str, Any], key: str, typ: Any, fname: str, prefix: str = "") -> Any:
    field_name = f"metadata.{prefix}{key}"
    if key not in d:
        raise InputError(fname, field_name, "missing")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, typ):
        raise InputError(fname, field_name, f"wrong type {type(v).__name__}")
    return v
