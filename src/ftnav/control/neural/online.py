"""Phase 2 of the DRNN: the paper's online learning rule (eqs. 12-16) with the Lyapunov
learning-rate bound (eqs. 27, 28), on the RTRL gradient of :class:`~ftnav.control.neural.network.DRNN`.
See docs/neural_navigator.md."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.control.neural.network import DRNN, DRNNConfig  # noqa: F401 (DRNNConfig: the doctests)

__all__ = [
    "OnlineConfig",
    "OnlineRecord",
    "OnlineLearner",
    "sign_sensitivity",
    "arc_sensitivity",
    "SENSITIVITY_MODES",
    "learning_rate_bound",
    "linearised_dv",
    "online_step",
    "quadratic_model_bound",
]


def sign_sensitivity(d_pos: float, d_out: float) -> float:
    """``sign(d_pos / d_out)`` of eqs. 14-15 from successive samples; 0 when ``d_out == 0``.

    >>> sign_sensitivity(0.2, -0.1), sign_sensitivity(0.2, 0.0), sign_sensitivity(0.0, 1.0)
    (-1.0, 0.0, 0.0)
    """
    if d_out == 0.0:
        return 0.0
    return float(np.sign(d_pos) * np.sign(d_out))


SENSITIVITY_MODES = ("samples", "arc_sign", "arc")
"""How :class:`OnlineLearner` estimates ``J_x = dx/dkappa``, ``J_y = dy/dkappa`` (eqs. 14-15):

- ``"samples"``: the paper's ``sign(Delta x / Delta kappa)`` from successive samples;
- ``"arc_sign"``: the sign of the derivative of the step's arc end point with respect to the
  curvature (:func:`arc_sensitivity`), from the heading at the step's start and its length;
- ``"arc"``: that derivative divided by ``s^2 / 2`` (a continuous unit-gain sensitivity:
  ``(-sin theta, cos theta)`` for a straight step).
"""


def arc_sensitivity(theta0_rad: float, kappa_1pm: float, s_m: float) -> tuple[float, float]:
    """``(dx/dkappa, dy/dkappa)`` (m^2) of the end point of an arc of length ``s_m``.

    The arc starts at heading ``theta0_rad`` with curvature ``kappa_1pm`` (a differential
    drive robot driving ``v`` and ``w = v kappa`` over one control step):
    ``x(kappa) = int_0^s cos(theta0 + kappa u) du``, so ``dx/dkappa = -int_0^s u sin(theta0 +
    kappa u) du`` and ``dy/dkappa = int_0^s u cos(theta0 + kappa u) du``. For a straight step
    these are ``-s^2/2 sin theta0`` and ``s^2/2 cos theta0``; a series is used for
    ``|kappa s| < 1e-4``.

    >>> [round(v, 6) for v in arc_sensitivity(0.0, 0.0, 0.2)]
    [0.0, 0.02]
    >>> [round(v, 6) for v in arc_sensitivity(math.pi / 2, 0.0, 0.2)]
    [-0.02, 0.0]
    """
    th, k, s = float(theta0_rad), float(kappa_1pm), float(s_m)
    if s <= 0.0:
        return 0.0, 0.0
    c0, s0 = math.cos(th), math.sin(th)
    ks = k * s
    if abs(ks) < 1e-4:
        dx = -0.5 * s * s * s0 - k * s**3 / 3.0 * c0 + k * k * s**4 / 8.0 * s0
        dy = 0.5 * s * s * c0 - k * s**3 / 3.0 * s0 - k * k * s**4 / 8.0 * c0
        return dx, dy
    c1, s1 = math.cos(th + ks), math.sin(th + ks)
    dx = (s * k * c1 - s1 + s0) / (k * k)
    dy = (s * k * s1 + c1 - c0) / (k * k)
    return dx, dy


def learning_rate_bound(e_xy: ArrayLike, j_x: float, j_y: float, grad_sq_norm: float) -> float:
    """Eq. 28: ``eta_max = 2 e^2 / (||dr/dW||^2 (e_x J_x + e_y J_y)^2)``, ``e^2 = e_x^2 + e_y^2``.

    Returns ``inf`` when the denominator is 0 (then the update is 0 for any eta, and eq. 27
    gives ``dV = 0``: no rate can make it positive).

    >>> learning_rate_bound([3.0, 4.0], 1.0, -1.0, 2.0)  # 2*25 / (2 * (3-4)^2)
    25.0
    >>> learning_rate_bound([3.0, 4.0], 0.0, 0.0, 2.0)
    inf
    """
    ex, ey = (float(v) for v in np.asarray(e_xy, dtype=float).reshape(2))
    g = ex * j_x + ey * j_y
    den = grad_sq_norm * g * g
    if den == 0.0 or not math.isfinite(den):
        return math.inf if den == 0.0 else 0.0
    return 2.0 * (ex * ex + ey * ey) / den


def linearised_dv(eta: float, e_xy: ArrayLike, j_x: float, j_y: float,
                  grad_sq_norm: float) -> float:
    """Eq. 27: ``dV = eta A (-1 + eta A / (2 e^2))`` with ``A = ||dr/dW||^2 (e_x J_x + e_y J_y)^2``.

    >>> linearised_dv(1.0, [3.0, 4.0], 1.0, -1.0, 2.0)  # A = 2: 2 * (-1 + 2/50)
    -1.92
    """
    ex, ey = (float(v) for v in np.asarray(e_xy, dtype=float).reshape(2))
    g = ex * j_x + ey * j_y
    A = grad_sq_norm * g * g
    e2 = ex * ex + ey * ey
    if A == 0.0 or e2 == 0.0:  # no drive, or at the target (e^2 may underflow before A does)
        return 0.0
    return eta * A * (-1.0 + eta * A / (2.0 * e2))


def quadratic_model_bound(j_x: float, j_y: float, grad_sq_norm: float) -> float:
    """``2 / (||dr/dW||^2 (J_x^2 + J_y^2))``: the rate below which the *vector* sign model
    ``p(k+1) = p(k) + (J_x, J_y) dr`` lowers ``V = |e|^2 / 2`` exactly (not only to first order).

    Eq. 28 linearises the norm ``e = |e|`` and, by Cauchy-Schwarz, is never smaller than this
    bound; it is larger by ``e^2 |J|^2 / (e.J)^2``, so a step under eq. 28 can raise V of the
    sign model when ``e`` is not aligned with ``J``. ``inf`` when the denominator is 0.

    >>> quadratic_model_bound(1.0, 1.0, 1.0), quadratic_model_bound(0.0, 0.0, 1.0)
    (1.0, inf)
    """
    den = grad_sq_norm * (j_x * j_x + j_y * j_y)
    return math.inf if den == 0.0 else 2.0 / den


@dataclass(frozen=True, slots=True)
class OnlineConfig:
    """Phase-2 settings: ``eta = fraction * min(eta_bound, eta_cap)``.

    ``fraction`` in ``(0, 1]``: below 1 the linearised ``dV`` (eq. 27) is strictly negative
    whenever the update is not zero; at 1 it is 0 (up to rounding). ``eta_cap`` bounds the rate
    where eq. 28 allows huge steps (small ``e_x J_x + e_y J_y``).
    """

    fraction: float = 0.5
    eta_cap: float = 0.05
    quadratic_guard: bool = False
    """Also cap eta by :func:`quadratic_model_bound` (see docs/neural_navigator.md)."""
    sensitivity: str = "samples"
    """One of :data:`SENSITIVITY_MODES` (``"samples"`` = the paper's eqs. 14-15)."""
    output_step_max: float = math.inf
    """Cap on the change of this step's output the update makes to first order,
    ``eta |e_x J_x + e_y J_y| ||dkappa/dW||^2`` (1/m): a further cap of eta, so it never
    exceeds eq. 28's bound. ``inf`` = off."""

    def __post_init__(self) -> None:
        if not 0 < self.fraction <= 1:
            raise ValueError(f"OnlineConfig.fraction must be in (0, 1], got {self.fraction}")
        if not self.eta_cap > 0:
            raise ValueError(f"OnlineConfig.eta_cap must be > 0, got {self.eta_cap}")
        if self.sensitivity not in SENSITIVITY_MODES:
            raise ValueError(f"OnlineConfig.sensitivity must be one of {SENSITIVITY_MODES}, "
                             f"got {self.sensitivity!r}")
        if not self.output_step_max > 0:
            raise ValueError(f"OnlineConfig.output_step_max must be > 0, got "
                             f"{self.output_step_max}")


@dataclass(frozen=True, slots=True)
class OnlineRecord:
    """One online step's log: rate, its bound, ``V = e^2/2`` (m^2), eq. 27's ``dV_lin``."""

    eta: float
    eta_bound: float
    V: float
    dV_lin: float
    j_x: float
    j_y: float
    drive: float
    """``e_x J_x + e_y J_y`` (m): the factor of eq. 13."""
    grad_norm: float
    update_norm: float


def online_step(
    e_xy: ArrayLike,
    j_x: float,
    j_y: float,
    dr_dW: ArrayLike,
    config: OnlineConfig = OnlineConfig(),
) -> tuple[NDArray[np.float64], OnlineRecord]:
    """The paper's online update: ``(dW (n_params,), record)``; a pure function.

    ``dJ/dW = -(e_x J_x + e_y J_y) dr/dW`` (eq. 13), ``dW = -eta dJ/dW`` (eq. 16) with
    ``eta = fraction * min(eta_bound(eq. 28), eta_cap)``. ``e_xy`` ``(2,)`` is ``target -
    position`` (m); ``dr_dW`` ``(n_params,)`` the gradient of the *network output* (here the
    curvature, see docs/neural_navigator.md).

    >>> dW, rec = online_step([1.0, 0.0], 1.0, 0.0, [1.0, 0.0], OnlineConfig(0.5, 10.0))
    >>> dW.tolist(), rec.eta_bound, rec.eta, rec.dV_lin
    ([1.0, 0.0], 2.0, 1.0, -0.5)
    """
    e = np.asarray(e_xy, dtype=float).reshape(2)
    grad = np.asarray(dr_dW, dtype=float)
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(grad))):
        raise ValueError("online_step: e_xy and dr_dW must be finite")
    gsq = float(grad @ grad)
    drive = float(e[0] * j_x + e[1] * j_y)
    bound = learning_rate_bound(e, j_x, j_y, gsq)
    if config.quadratic_guard:
        bound = min(bound, quadratic_model_bound(j_x, j_y, gsq))
    cap = config.eta_cap
    if math.isfinite(config.output_step_max) and gsq * abs(drive) > 0.0:
        cap = min(cap, config.output_step_max / (gsq * abs(drive)))
    eta = config.fraction * min(bound, cap)
    dJ_dW = -drive * grad
    dW = -eta * dJ_dW
    rec = OnlineRecord(
        eta=eta, eta_bound=bound, V=0.5 * float(e @ e),
        dV_lin=linearised_dv(eta, e, j_x, j_y, gsq), j_x=float(j_x), j_y=float(j_y),
        drive=drive, grad_norm=math.sqrt(gsq), update_norm=float(np.linalg.norm(dW)),
    )
    return dW, rec


@dataclass(slots=True)
class OnlineLearner:
    """Thin state for phase 2: remembers the previous ``(position, output)`` sample.

    Call :meth:`step` once per control step with the position reached after applying the
    output ``kappa`` whose gradient is ``dr_dW`` (take ``net.gradient()`` right after the
    ``net.forward`` that produced ``kappa``). The sensitivities ``J_x``, ``J_y`` come from the
    difference to the previous sample (eqs. 14-15); the first step after :meth:`reset` has no
    previous sample, so ``J = 0`` and no update is made.

    >>> net = DRNN(DRNNConfig(n_inputs=3, n_hidden=2)).initialize(np.random.default_rng(1))
    >>> learner = OnlineLearner(OnlineConfig())
    >>> k = net.forward(np.ones(3))
    >>> rec = learner.step(net, [0.0, 0.0], [2.0, 0.0], k, net.gradient())
    >>> rec.j_x, rec.eta_bound, rec.update_norm, rec.V
    (0.0, inf, 0.0, 2.0)
    """

    config: OnlineConfig = field(default_factory=OnlineConfig)
    prev_xy_: NDArray[np.float64] | None = None
    prev_out_: float | None = None
    prev_heading_: float | None = None
    records_: list[OnlineRecord] = field(default_factory=list)

    def reset(self) -> None:
        """Forget the previous sample and the log (start of an episode)."""
        self.forget()
        self.records_ = []

    def forget(self) -> None:
        """Forget the previous sample only (its motion was not caused by the network)."""
        self.prev_xy_ = None
        self.prev_out_ = None
        self.prev_heading_ = None

    def step(self, net: DRNN, position_xy_m: ArrayLike, target_xy_m: ArrayLike, kappa: float,
             dr_dW: ArrayLike, heading_rad: float | None = None) -> OnlineRecord:
        """Update ``net``'s weights in place by eqs. 12-16 / 28 and return the step's record.

        ``heading_rad`` (the heading at ``position_xy_m``) is needed by the ``"arc"`` and
        ``"arc_sign"`` sensitivities: the step from the previous sample started at the previous
        call's heading; its length is the distance between the two positions.
        """
        p = np.asarray(position_xy_m, dtype=float).reshape(2)
        e = np.asarray(target_xy_m, dtype=float).reshape(2) - p
        mode = self.config.sensitivity
        if mode != "samples" and heading_rad is None:
            raise ValueError(f"OnlineLearner.step: sensitivity {mode!r} needs heading_rad")
        if self.prev_xy_ is None or self.prev_out_ is None:
            j_x = j_y = 0.0
        elif mode == "samples":
            d_out = float(kappa) - self.prev_out_
            j_x = sign_sensitivity(float(p[0] - self.prev_xy_[0]), d_out)
            j_y = sign_sensitivity(float(p[1] - self.prev_xy_[1]), d_out)
        elif self.prev_heading_ is None:
            j_x = j_y = 0.0
        else:
            s = float(np.hypot(*(p - self.prev_xy_)))
            dx, dy = arc_sensitivity(self.prev_heading_, float(kappa), s)
            if mode == "arc_sign":
                j_x, j_y = float(np.sign(dx)), float(np.sign(dy))
            else:
                half = 0.5 * s * s
                j_x, j_y = (dx / half, dy / half) if half > 0.0 else (0.0, 0.0)
        dW, rec = online_step(e, j_x, j_y, dr_dW, self.config)
        if rec.update_norm > 0.0:
            net.set_params(net.get_params() + dW)
        self.prev_xy_ = p.copy()
        self.prev_out_ = float(kappa)
        self.prev_heading_ = None if heading_rad is None else float(heading_rad)
        self.records_.append(rec)
        return rec
