"""Fault detection (thesis 3.1): the series-parallel state observer and its threshold.

Continuous model (thesis eq. 3.2, extended to the heading as a third measured state)::

    dX^/dt = -a_m (X^ - X) + phi(X, u),   X = (x, y, psi),   X^(0) = X(0)
    phi    = (V_c cos psi, V_c sin psi, w_c),  V_c = (vR + vL)/2,  w_c = (vR - vL)/b
    X~     = X - X^                                                     (residual, eq. 3.3)

Discretisation, exact at the control period ``T`` (see ``docs/fault_diagnosis.md``). Over
``[t_k, t_k + T]`` the input (the wheel commands actually sent) is held constant (zero-order
hold, exactly what the actuators receive), so ``phi`` is the *average* of the nominal dynamics
over the period along the commanded arc (:func:`nominal_rates`). The measured state ``X(t)``
inside the period is either

- ``hold="foh"`` (default): linear between the samples ``X(k)`` and ``X(k+1)``. The update is
  computed when ``X(k+1)`` arrives, so it is causal. Then, with ``p = exp(-a T)`` and
  ``g = (1 - p)/a``::

      X^(k+1) = p X^(k) + (1 - p) X(k) + (1 - g/T) (X(k+1) - X(k)) + g phi(k)
      X~(k+1) = p X~(k) + g ((X(k+1) - X(k))/T - phi(k))

  i.e. the residual is driven by exactly the per-period velocity mismatch, which is what
  ``eta_bar`` bounds.
- ``hold="zoh"``: held at ``X(k)`` (the brief's formula)::

      X^(k+1) = p X^(k) + (1 - p) X(k) + g phi(k)

  which lags a moving robot by about ``V T / 2``; :func:`eta_bar_from_noise` then adds that lag
  to the bound.

Threshold (eq. 3.8): ``V(t) = int_0^t exp(-a (t - tau)) eta_bar dtau = eta_bar/a (1 - e^{-a t})``
for constant ``eta_bar``, exactly ``V(k+1) = p V(k) + g eta_bar``, plus a k-sigma envelope of the
random part of the residual propagated exactly through the same filter (:func:`threshold_update`).

Headings are compared with :func:`ftnav.geometry.angle_diff`, so a jump across +-pi is harmless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import angle_diff, wrap_to_pi

__all__ = [
    "Hold",
    "NoiseModel",
    "discrete_gains",
    "hold_noise_gain",
    "nominal_rates",
    "state_delta",
    "observer_step",
    "residual",
    "threshold_closed_form",
    "threshold_update",
    "velocity_noise_std",
    "measurement_noise_std",
    "eta_bar_from_noise",
    "MotorModel",
    "motor_period",
]

Hold = Literal["foh", "zoh"]


@dataclass(frozen=True, slots=True)
class NoiseModel:
    """The simulator's noise model as the diagnoser assumes it (all zero-mean Gaussian, white).

    Attributes
    ----------
    wheel_speed_std_mps : float
        Actuator noise: each wheel's actual rim speed is ``command + fault + N(0, s^2)``, drawn
        independently per wheel and held over one control period (m/s).
    encoder_speed_std_mps : float
        Noise of the measured wheel speeds used by odometry (m/s); it enters the measured pose
        increments like actuator noise.
    position_std_m : float
        White noise on the measured ``x`` and ``y`` of each sample (m).
    heading_std_rad : float
        White noise on the measured heading of each sample (rad).
    v_wheel_max_mps : float
        Largest chassis speed of a fault-free run (m/s; the wheel rim speed bounds it); bounds
        the deterministic model-mismatch terms that scale with the speed.
    heading_rate_std_radps : float
        Extra white turn-rate noise of the measured heading per period (rad/s), e.g. a heading
        sensor's drifting bias: a random walk of ``s_d`` rad/sqrt(s) gives ``s_d/sqrt(T)``.
    """

    wheel_speed_std_mps: float = 0.01
    encoder_speed_std_mps: float = 0.0
    position_std_m: float = 0.002
    heading_std_rad: float = 0.002
    v_wheel_max_mps: float = 0.7
    heading_rate_std_radps: float = 0.0

    def __post_init__(self) -> None:
        for f in ("wheel_speed_std_mps", "encoder_speed_std_mps", "position_std_m",
                  "heading_std_rad", "heading_rate_std_radps"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"NoiseModel.{f} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.v_wheel_max_mps) and self.v_wheel_max_mps > 0):
            raise ValueError(f"NoiseModel.v_wheel_max_mps must be > 0, got {self.v_wheel_max_mps}")


def discrete_gains(a_per_s: float, dt_s: float) -> tuple[float, float]:
    """``(p, g) = (exp(-a dt), (1 - exp(-a dt))/a)``: the exact first-order-lag gains.

    >>> p, g = discrete_gains(1.0, 0.1)
    >>> round(p, 6), round(g, 6)
    (0.904837, 0.095163)
    """
    p = math.exp(-a_per_s * dt_s)
    g = -math.expm1(-a_per_s * dt_s) / a_per_s
    return p, g


def hold_noise_gain(a_per_s: float, dt_s: float, hold: Hold) -> float:
    """Gain ``c`` with which a measurement-noise step ``n(k+1) - n(k)`` enters the residual.

    ``c = g/T`` for ``"foh"`` and ``c = 1`` for ``"zoh"``.

    >>> round(hold_noise_gain(1.0, 0.1, "foh"), 6)
    0.951626
    """
    if hold == "zoh":
        return 1.0
    return discrete_gains(a_per_s, dt_s)[1] / dt_s


def _sinc_half(x: float) -> float:
    """``sin(x/2)/(x/2)``, stable near 0."""
    h = 0.5 * x
    if abs(h) < 1e-6:
        return 1.0 - h * h / 6.0
    return math.sin(h) / h


def nominal_rates(psi_rad: float, v_left_mps: float, v_right_mps: float, wheel_base_m: float,
                  dt_s: float, arc: bool = True,
                  w_arc_radps: float | None = None) -> NDArray[np.float64]:
    """Nominal dynamics ``phi`` averaged over one period of constant wheel speeds, ``(3,)``.

    With ``arc=True`` this is the chord of the commanded arc divided by ``dt_s`` (the exact mean
    of ``(V cos psi(t), V sin psi(t), w)`` while ``psi`` turns at ``w``); with ``arc=False`` the
    heading is held at ``psi_rad`` (the thesis' literal ``phi``). ``w_arc_radps`` overrides the
    turn rate that bends the arc (the estimator passes the commanded rate plus the estimated
    fault's turn); the third component stays the commanded ``w``.

    >>> nominal_rates(0.0, 0.2, 0.2, 0.3, 0.1).round(12).tolist()
    [0.2, 0.0, 0.0]
    """
    v = 0.5 * (v_right_mps + v_left_mps)
    w = (v_right_mps - v_left_mps) / wheel_base_m
    if arc:
        wa = w if w_arc_radps is None else w_arc_radps
        s = _sinc_half(wa * dt_s)
        ang = psi_rad + 0.5 * wa * dt_s
    else:
        s, ang = 1.0, psi_rad
    return np.array([v * s * math.cos(ang), v * s * math.sin(ang), w])


def state_delta(x_to: ArrayLike, x_from: ArrayLike) -> NDArray[np.float64]:
    """``x_to - x_from`` for ``(3,)`` states ``[x, y, psi]`` with the heading wrapped.

    >>> state_delta([1.0, 0.0, -3.1], [0.0, 0.0, 3.1]).round(6).tolist()
    [1.0, 0.0, 0.083185]
    """
    a = np.asarray(x_to, dtype=float)
    b = np.asarray(x_from, dtype=float)
    d = a - b
    d[2] = angle_diff(a[2], b[2])
    return d


def residual(x_meas: ArrayLike, x_hat: ArrayLike) -> NDArray[np.float64]:
    """Residual ``X~ = X - X^`` (eq. 3.3), ``(3,)``, heading difference wrapped.

    >>> residual([1.0, 2.0, 0.1], [0.5, 2.0, 0.0]).round(12).tolist()
    [0.5, 0.0, 0.1]
    """
    return state_delta(x_meas, x_hat)


def observer_step(x_hat: ArrayLike, x_prev: ArrayLike, x_now: ArrayLike, phi: ArrayLike,
                  a_per_s: float, dt_s: float, hold: Hold = "foh") -> NDArray[np.float64]:
    """Exact one-period update of the detection observer (eq. 3.2), ``(3,)``.

    Parameters
    ----------
    x_hat : (3,) observer state at ``t_k``.
    x_prev, x_now : (3,) measured states at ``t_k`` and ``t_k + dt_s``.
    phi : (3,) nominal rates held over the period (:func:`nominal_rates`).
    a_per_s : float
        ``a_m`` (1/s).
    hold : ``"foh"`` (measured state linear inside the period) or ``"zoh"`` (held at
        ``x_prev``; ``x_now`` is then unused).

    >>> observer_step([0, 0, 0], [0, 0, 0], [0.1, 0, 0], [1.0, 0, 0], 1.0, 0.1).round(12).tolist()
    [0.1, 0.0, 0.0]
    """
    p, g = discrete_gains(a_per_s, dt_s)
    xp = np.asarray(x_prev, dtype=float)
    out = xp + p * state_delta(x_hat, xp) + g * np.asarray(phi, dtype=float)
    if hold == "foh":
        out = out + (1.0 - g / dt_s) * state_delta(x_now, xp)
    out[2] = wrap_to_pi(out[2])
    return out


def threshold_closed_form(t_s: ArrayLike, eta_bar: ArrayLike, a_per_s: float,
                          v0: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Eq. 3.8 for constant ``eta_bar``: ``eta_bar/a (1 - e^{-a t}) + v0 e^{-a t}``.

    ``t_s`` is ``(N,)``, ``eta_bar`` and ``v0`` broadcast against the last axis; returns
    ``(N, M)`` (``M`` = number of components, 1 for scalars).

    >>> threshold_closed_form([0.0, 1.0], 0.1, 1.0).round(6).tolist()
    [[0.0], [0.063212]]
    """
    t = np.asarray(t_s, dtype=float).reshape(-1, 1)
    eta = np.atleast_1d(np.asarray(eta_bar, dtype=float))[None, :]
    v0a = np.atleast_1d(np.asarray(v0, dtype=float))[None, :]
    e = np.exp(-a_per_s * t)
    return eta / a_per_s * (1.0 - e) + v0a * e


def threshold_update(v_eta: NDArray[np.float64], var_v: NDArray[np.float64],
                     var_u: NDArray[np.float64], c_prev: float, eta_bar: NDArray[np.float64],
                     sigma_v: NDArray[np.float64], sigma_m: NDArray[np.float64],
                     a_per_s: float, dt_s: float, c: float):
    """One exact period of the threshold state; all arrays ``(3,)``.

    - ``v_eta``: eq. 3.8 for the bounded uncertainty, ``v_eta <- p v_eta + g eta_bar``.
    - ``var_v``: variance of the residual's response to white velocity-level noise of std
      ``sigma_v`` per period, ``var_v <- p^2 var_v + g^2 sigma_v^2``.
    - ``var_u``: variance of the past-noise part of the residual's response to white measurement
      noise of std ``sigma_m`` (entering as ``c (n(k+1) - n(k))``); the total measurement part
      at the new sample is ``var_u + c^2 sigma_m^2``. ``c_prev`` is the previous period's ``c``
      (0 before the first period, because ``X^(0) = X(0)`` makes ``X~(0) = 0``).

    Returns ``(v_eta, var_v, var_u, var_total)`` with ``var_total = var_v + var_u +
    c^2 sigma_m^2``. The threshold is ``v_eta + k_sigma sqrt(var_total)``.

    >>> z = np.zeros(3)
    >>> v, *_ = threshold_update(z, z, z, 0.0, np.full(3, 0.1), z, z, 1.0, 0.1, 1.0)
    >>> round(float(v[0]), 6)
    0.009516
    """
    p, g = discrete_gains(a_per_s, dt_s)
    v_eta = p * v_eta + g * eta_bar
    var_v = p * p * var_v + (g * g) * sigma_v**2
    var_u = p * p * var_u + (p * c_prev - c) ** 2 * sigma_m**2
    var_total = var_v + var_u + (c * c) * sigma_m**2
    return v_eta, var_v, var_u, var_total


def velocity_noise_std(noise: NoiseModel, wheel_base_m: float) -> NDArray[np.float64]:
    """Std of the white per-period velocity mismatch ``(dX/T - phi)``, per component, ``(3,)``.

    ``x, y``: chassis-speed noise ``sqrt((s_w^2 + s_e^2)/2)`` (its projection on an axis is
    smaller) and the direction error of the modelled velocity from the heading noise,
    ``v_max s_psi``, in quadrature. ``psi``: turn-rate noise ``sqrt(2 (s_w^2 + s_e^2))/b`` and
    ``heading_rate_std_radps`` in quadrature.

    >>> velocity_noise_std(NoiseModel(0.01, 0.0, 0.0, 0.0), 0.2).round(6).tolist()
    [0.007071, 0.007071, 0.070711]
    """
    s2 = noise.wheel_speed_std_mps**2 + noise.encoder_speed_std_mps**2
    sxy = math.sqrt(s2 / 2.0 + (noise.v_wheel_max_mps * noise.heading_std_rad) ** 2)
    spsi = math.sqrt(2.0 * s2 / wheel_base_m**2 + noise.heading_rate_std_radps**2)
    return np.array([sxy, sxy, spsi])


def measurement_noise_std(noise: NoiseModel) -> NDArray[np.float64]:
    """Std of the white measurement noise of ``(x, y, psi)``, ``(3,)``.

    >>> measurement_noise_std(NoiseModel(position_std_m=0.01, heading_std_rad=0.02)).tolist()
    [0.01, 0.01, 0.02]
    """
    return np.array([noise.position_std_m, noise.position_std_m, noise.heading_std_rad])


def eta_bar_from_noise(noise: NoiseModel, wheel_base_m: float, control_dt_s: float,
                       a_per_s: float, k_sigma: float = 5.0, hold: Hold = "foh",
                       arc_phi: bool = True, include_random: bool = True,
                       margin: ArrayLike = (0.0, 0.0, 0.0)) -> NDArray[np.float64]:
    """Bound ``eta_bar`` ``(3,)`` on the per-period velocity mismatch ``|dX/T - phi|``.

    Units: m/s for ``x, y``, rad/s for ``psi``. Terms (``v`` = ``noise.v_wheel_max_mps``,
    ``b`` = wheel base, ``T`` = period, ``g = (1 - e^{-aT})/a``):

    - random, only when ``include_random``: ``k_sigma`` times :func:`velocity_noise_std`;
    - the arc bent by turn-rate noise inside a period: ``v k_sigma sqrt(2) s_w/b T/2`` (x, y);
    - ``arc_phi=False`` (heading held in ``phi``): ``v^2 T/(4 b)`` (x, y), the largest gap
      between a chord and its start tangent, ``V |w| T/2 <= v^2 T/(4b)``;
    - ``hold="zoh"``: the lag of a held measured state, ``(T/g - 1) v`` (x, y) and
      ``(T/g - 1) 2 v/b`` (psi);
    - ``margin``: extra slack added as is.

    Measurement noise is *not* a velocity bound; the threshold handles it separately
    (:func:`threshold_update`). Use ``include_random=True`` for the thesis-literal threshold
    (eq. 3.8 alone), ``False`` when the random part is covered by the k-sigma envelope.

    >>> eta_bar_from_noise(NoiseModel(0.01, 0.0, 0.0, 0.0, 0.5), 0.2, 0.1, 1.0).round(4).tolist()
    [0.0442, 0.0442, 0.3536]
    """
    v = noise.v_wheel_max_mps
    b = wheel_base_m
    T = control_dt_s
    _, g = discrete_gains(a_per_s, T)
    s2 = noise.wheel_speed_std_mps**2 + noise.encoder_speed_std_mps**2
    eta = np.asarray(margin, dtype=float).copy()
    if include_random:
        eta = eta + k_sigma * velocity_noise_std(noise, b)
    bend = v * k_sigma * math.sqrt(2.0 * s2) / b * T / 2.0
    eta[:2] += bend
    if not arc_phi:
        eta[:2] += v * v * T / (4.0 * b)
    if hold == "zoh":
        lag = T / g - 1.0
        eta[:2] += lag * v
        eta[2] += lag * 2.0 * v / b
    return eta


@dataclass(frozen=True, slots=True)
class MotorModel:
    """The actuators' deterministic response to the sent wheel commands, as the diagnoser
    predicts it (the same law as :class:`ftnav.robot.actuator.Actuators`, without fault and
    noise): per wheel, saturation to ``+-v_wheel_max_mps``, a first-order lag ``tau_s``
    (0 = none) integrated exactly over each sub-step, then the acceleration limit
    ``a_wheel_max_mps2`` (``inf`` = none). The control period is split into sub-steps of
    ``substep_s`` (the simulator's physics step; ``None`` = one sub-step per period).
    """

    v_wheel_max_mps: float = math.inf
    a_wheel_max_mps2: float = math.inf
    tau_s: float = 0.0
    substep_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.v_wheel_max_mps > 0 and self.a_wheel_max_mps2 > 0):
            raise ValueError("MotorModel: v_wheel_max_mps and a_wheel_max_mps2 must be > 0")
        if not (math.isfinite(self.tau_s) and self.tau_s >= 0):
            raise ValueError(f"MotorModel.tau_s must be finite and >= 0, got {self.tau_s}")
        sub = self.substep_s
        if sub is not None and not (math.isfinite(sub) and sub > 0):
            raise ValueError(f"MotorModel.substep_s must be finite and > 0, got {self.substep_s}")


def _n_sub(model: MotorModel, period_s: float) -> tuple[int, float]:
    if model.substep_s is None:
        return 1, period_s
    n = max(1, int(round(period_s / model.substep_s)))
    return n, period_s / n


def motor_period(speed_mps: ArrayLike, cmd_mps: ArrayLike, model: MotorModel,
                 period_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Motor speeds over one control period of constant commands ``cmd_mps`` ``(2,)`` (m/s),
    starting from ``speed_mps`` ``(2,)``.

    Returns ``(speed_end (2,), speed_mean (2,))``: the speeds at the end of the period and
    their mean over its sub-steps (what the wheels travel divided by the period, m/s).

    >>> m = MotorModel(v_wheel_max_mps=0.7, a_wheel_max_mps2=2.0, substep_s=0.01)
    >>> end, mean = motor_period([0.0, 0.0], [0.5, -0.1], m, 0.1)
    >>> end.round(6).tolist(), mean.round(6).tolist()
    ([0.2, -0.1], [0.11, -0.08])
    """
    n, h = _n_sub(model, period_s)
    lag = -math.expm1(-h / model.tau_s) if model.tau_s > 0 else 1.0
    dv = model.a_wheel_max_mps2 * h
    vmax = model.v_wheel_max_mps
    s0 = np.asarray(speed_mps, dtype=float)
    u0 = np.asarray(cmd_mps, dtype=float)
    end = [0.0, 0.0]
    mean = [0.0, 0.0]
    for i in range(2):
        s = float(s0[i])
        u = min(max(float(u0[i]), -vmax), vmax)
        acc = 0.0
        for _ in range(n):
            step = (u - s) * lag
            s += min(max(step, -dv), dv)
            acc += s
        end[i] = s
        mean[i] = acc / n
    return np.array(end), np.array(mean)


def motor_period_reference(speed_mps: ArrayLike, cmd_mps: ArrayLike, model: MotorModel,
                           period_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Reference for :func:`motor_period`: the simulator's own
    :class:`ftnav.robot.actuator.Actuators` (no fault, no noise) stepped over the period.

    >>> m = MotorModel(v_wheel_max_mps=0.7, a_wheel_max_mps2=2.0, substep_s=0.01)
    >>> end, mean = motor_period_reference([0.0, 0.0], [0.5, -0.1], m, 0.1)
    >>> end.round(6).tolist(), mean.round(6).tolist()
    ([0.2, -0.1], [0.11, -0.08])
    """
    from ftnav.robot.actuator import ActuatorConfig, Actuators
    from ftnav.robot.diffdrive import RobotParams

    n, h = _n_sub(model, period_s)
    robot = RobotParams(v_wheel_max_mps=model.v_wheel_max_mps,
                        a_wheel_max_mps2=model.a_wheel_max_mps2)
    act = Actuators(robot, ActuatorConfig(tau_s=model.tau_s), [], np.random.default_rng(0))
    act.speed_mps = np.asarray(speed_mps, dtype=float).copy()
    total = np.zeros(2)
    for _ in range(n):
        total += act.step(np.asarray(cmd_mps, dtype=float), 0.0, h)
    return act.speed_mps.copy(), total / n
