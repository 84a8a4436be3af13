"""Fault estimation (thesis 3.2), isolation and accommodation (thesis 4.7).

Adaptive estimator (eq. 3.11, 3.12), on the three measured states ``X = (x, y, psi)``::

    dX^/dt     = -lambda (X^ - X) + phi(X, u) + B(psi, u) theta^
    dtheta^/dt = Gamma B^T eps,        eps = X - X^,   theta^ projected on [-theta_max, theta_max]

with ``Gamma = gamma (B^T B + delta I)^-1`` (a normalised gradient: ``B^T B = 1`` for the
thesis' ``b = (cos psi, sin psi)``, so ``Gamma = gamma`` there, and every parameter direction
converges at the same rate in the per-wheel case). Modes and their regressors ``B`` ``(3, P)``
(``c, s`` = cosine and sine of the mean heading over the period, times the arc's chord factor):

- ``"symmetric"`` (thesis): one bias ``theta`` on both wheels, ``B = [[c], [s], [0]]``.
- ``"per_wheel"``: ``theta = (theta_L, theta_R)``; the chassis speed gets
  ``(theta_L + theta_R)/2`` and the turn rate ``(theta_R - theta_L)/b``:
  ``B = [[c/2, c/2], [s/2, s/2], [-1/b, 1/b]]``.
- ``"gain"``: loss of effectiveness, actual wheel speed ``(1 + k_i) u_i``; ``B`` is the
  per-wheel regressor with column ``i`` multiplied by the commanded speed ``u_i``.

Over one period the pair ``(eps, theta^)`` obeys a linear ODE with constant coefficients (the
input and ``B`` held, the measured state linear in time for ``"foh"``), which
:func:`estimator_step` solves exactly with a matrix exponential.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "Mode",
    "n_params",
    "regressor",
    "adaptation_gain",
    "estimator_step",
    "project",
    "wheel_bias",
    "accommodate",
    "isolate",
    "expm_small",
]

Mode = Literal["symmetric", "per_wheel", "gain"]


def n_params(mode: Mode) -> int:
    """Number of estimated parameters of ``mode``.

    >>> n_params("symmetric"), n_params("per_wheel")
    (1, 2)
    """
    return 1 if mode == "symmetric" else 2


def regressor(mode: Mode, psi_rad: float, wheel_cmd_mps: ArrayLike, wheel_base_m: float,
              dt_s: float, w_model_radps: float = 0.0, arc: bool = True) -> NDArray[np.float64]:
    """Regressor ``B`` ``(3, P)`` of the fault parameters over one period.

    The direction of the chassis-speed fault is averaged over the period along an arc of turn
    rate ``w_model_radps`` (the commanded rate plus the current estimate of the fault's turn),
    which makes the estimate exact for arcs; ``arc=False`` uses ``psi_rad`` alone (the thesis).

    >>> regressor("per_wheel", 0.0, [0.1, 0.1], 0.25, 0.1).round(6).tolist()
    [[0.5, 0.5], [0.0, 0.0], [-4.0, 4.0]]
    """
    if arc:
        h = 0.5 * w_model_radps * dt_s
        k = 1.0 - h * h / 6.0 if abs(h) < 1e-6 else math.sin(h) / h
        ang = psi_rad + h
    else:
        k, ang = 1.0, psi_rad
    c, s = k * math.cos(ang), k * math.sin(ang)
    if mode == "symmetric":
        return np.array([[c], [s], [0.0]])
    inv_b = 1.0 / wheel_base_m
    B = np.array([[0.5 * c, 0.5 * c], [0.5 * s, 0.5 * s], [-inv_b, inv_b]])
    if mode == "gain":
        u = np.asarray(wheel_cmd_mps, dtype=float)
        B = B * u[None, :]
    return B


def adaptation_gain(B: NDArray[np.float64], gamma: float,
                    delta: float = 1e-6) -> NDArray[np.float64]:
    """Normalised adaptation gain ``Gamma = gamma (B^T B + delta I)^-1``, ``(P, P)``.

    >>> adaptation_gain(np.array([[1.0], [0.0], [0.0]]), 0.25).round(6).tolist()
    [[0.25]]
    """
    P = B.shape[1]
    return np.asarray(gamma * np.linalg.inv(B.T @ B + delta * np.eye(P)), dtype=np.float64)


def estimator_step(eps: ArrayLike, theta: ArrayLike, d: ArrayLike, B: NDArray[np.float64],
                   Gamma: NDArray[np.float64], lam_per_s: float, dt_s: float,
                   jump: ArrayLike | None = None):
    """Exact one-period update of ``(eps, theta^)`` (no projection; see :func:`project`).

    Solves ``d eps/dt = -lambda eps + d - B theta``, ``d theta/dt = Gamma B^T eps`` over
    ``dt_s`` with ``d`` ``(3,)`` constant (for ``"foh"``: ``dX/T - phi``; for ``"zoh"``:
    ``-phi``, then pass the measured step as ``jump``, added to ``eps`` at the end).

    Returns ``(eps, theta)``, ``(3,)`` and ``(P,)``.

    >>> B = np.array([[1.0], [0.0], [0.0]])
    >>> e, th = estimator_step(np.zeros(3), [0.0], [0.2, 0, 0], B, np.eye(1), 1.0, 0.1)
    >>> bool(e[0] > 0 and th[0] > 0)
    True
    """
    eps = np.asarray(eps, dtype=float)
    th = np.asarray(theta, dtype=float)
    P = th.shape[0]
    n = 3 + P + 1
    M = np.zeros((n, n))
    M[:3, :3] = -lam_per_s * np.eye(3)
    M[:3, 3:3 + P] = -B
    M[:3, -1] = np.asarray(d, dtype=float)
    M[3:3 + P, :3] = Gamma @ B.T
    z = np.concatenate([eps, th, [1.0]])
    z = expm_small(M * dt_s) @ z
    e_new = z[:3]
    if jump is not None:
        e_new = e_new + np.asarray(jump, dtype=float)
    return e_new, z[3:3 + P]


def project(theta: ArrayLike, bound: float) -> NDArray[np.float64]:
    """Projection of ``theta^`` on the box ``[-bound, bound]``.

    >>> project([0.7, -0.1], 0.5).tolist()
    [0.5, -0.1]
    """
    return np.clip(np.asarray(theta, dtype=float), -bound, bound)


def wheel_bias(mode: Mode, theta: ArrayLike) -> NDArray[np.float64]:
    """Estimated additive bias per wheel ``(vL, vR)`` (m/s), ``(2,)``; zeros for ``"gain"``.

    >>> wheel_bias("symmetric", [0.2]).tolist()
    [0.2, 0.2]
    """
    th = np.asarray(theta, dtype=float)
    if mode == "symmetric":
        return np.array([th[0], th[0]])
    if mode == "per_wheel":
        return th[:2].copy()
    return np.zeros(2)


def accommodate(mode: Mode, wheel_cmd_mps: ArrayLike, theta: ArrayLike,
                min_effectiveness: float = 0.2) -> NDArray[np.float64]:
    """Accommodated wheel commands ``(2,)`` (thesis 4.7): nominal minus the estimated bias.

    For ``"gain"`` the command is divided by the estimated effectiveness ``1 + k``, which is
    kept at least ``min_effectiveness``.

    >>> accommodate("per_wheel", [0.3, 0.3], [0.0, 0.1]).round(12).tolist()
    [0.3, 0.2]
    """
    u = np.asarray(wheel_cmd_mps, dtype=float)
    th = np.asarray(theta, dtype=float)
    if mode == "gain":
        return u / np.maximum(1.0 + th[:2], min_effectiveness)
    return u - wheel_bias(mode, th)


def isolate(theta_lr: ArrayLike, level_mps: float) -> str:
    """Which wheel is faulty: ``"none"``, ``"left"``, ``"right"`` or ``"both"``.

    A wheel is faulty when ``|theta_i| >= level_mps`` (the significance level).

    >>> isolate([0.01, 0.15], 0.03), isolate([0.2, 0.2], 0.03), isolate([0.0, 0.0], 0.03)
    ('right', 'both', 'none')
    """
    th = np.abs(np.asarray(theta_lr, dtype=float))
    left, right = bool(th[0] >= level_mps), bool(th[1] >= level_mps)
    if left and right:
        return "both"
    if left:
        return "left"
    if right:
        return "right"
    return "none"



@njit(cache=True)
def expm_small(A: NDArray[np.float64]) -> NDArray[np.float64]:  # pragma: no cover - numba
    """Matrix exponential of a small square matrix ``(n, n)``: scaling and squaring with a
    degree-18 Taylor polynomial (relative error near machine precision for the scaled
    ``||A||_1 <= 0.5``). Compiled, without BLAS threads, so it costs a few microseconds for
    the estimator's ``(6, 6)`` system; :func:`expm_small_reference` is the reference.

    >>> expm_small(np.array([[0.0, 1.0], [-1.0, 0.0]])).round(6).tolist()
    [[0.540302, 0.841471], [-0.841471, 0.540302]]
    """
    n = A.shape[0]
    norm = 0.0
    for j in range(n):
        c = 0.0
        for i in range(n):
            c += abs(A[i, j])
        norm = max(norm, c)
    s = 0
    while norm > 0.5 and s < 60:
        norm *= 0.5
        s += 1
    X = A / (2.0**s)
    E = np.eye(n)
    term = np.eye(n)
    for k in range(1, 19):
        term = (term @ X) / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def expm_small_reference(A: ArrayLike) -> NDArray[np.float64]:
    """Reference for :func:`expm_small`: :func:`scipy.linalg.expm`.

    >>> expm_small_reference([[0.0, 1.0], [-1.0, 0.0]]).round(6).tolist()
    [[0.540302, 0.841471], [-0.841471, 0.540302]]
    """
    from scipy.linalg import expm

    return np.asarray(expm(np.asarray(A, dtype=float)), dtype=np.float64)
