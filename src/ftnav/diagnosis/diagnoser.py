"""The fault diagnoser: detection (thesis 3.1), estimation (3.2), accommodation (4.7).

:class:`FaultDiagnoser` holds the observer, threshold and estimator state between control
periods and delegates every computation to the pure functions of
:mod:`ftnav.diagnosis.observer` and :mod:`ftnav.diagnosis.estimator`. :class:`NullDiagnoser`
passes the commands through for runs without diagnosis.

Per ``step(t, X(k), u_nom(k))``:

1. propagate the observer, threshold and (once a fault is declared) estimator from the previous
   sample to ``X(k)`` with the command *sent* in the previous period (so the models see what the
   actuators got, accommodated or not); with a :class:`~ftnav.diagnosis.observer.MotorModel`
   the models use the wheel speeds that command produced (acceleration limit, lag), telemetry
   ``wheel_model_mps``;
2. declare a fault when any ``|X~_i| > V_i`` for ``n_consecutive`` samples in a row (latched);
   start the estimator at that sample with ``theta^ = 0``;
3. return ``u_nom(k)`` minus the estimated bias when accommodation is on and the estimator is
   running, else ``u_nom(k)``.

Hostile input never raises. A non-finite or wrongly shaped state, a time that does not
increase, a jump larger than ``max_jump_m`` / ``max_jump_rad``, a gap of more than
``max_gap_periods`` periods, or the same state repeated while moving (up to
``max_stale_samples`` times) is *held*: nothing is propagated, ``telemetry["hold_reason"]``
says why, and the observers re-start from the next good sample (alarm and estimate are kept).
A non-finite or wrongly shaped command is replaced by ``(0, 0)`` (stop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from ftnav.diagnosis.estimator import (
    Mode,
    accommodate,
    adaptation_gain,
    estimator_step,
    isolate,
    n_params,
    project,
    regressor,
    wheel_bias,
)
from ftnav.diagnosis.observer import (
    Hold,
    MotorModel,
    NoiseModel,
    eta_bar_from_noise,
    hold_noise_gain,
    measurement_noise_std,
    motor_period,
    nominal_rates,
    observer_step,
    residual,
    state_delta,
    threshold_update,
    velocity_noise_std,
)
from ftnav.errors import InputError

__all__ = [
    "DetectionConfig",
    "EstimationConfig",
    "DiagnoserConfig",
    "FaultDiagnoser",
    "NullDiagnoser",
]


@dataclass(frozen=True, slots=True)
class DetectionConfig:
    """Detection observer and threshold (thesis 3.1).

    Attributes
    ----------
    a_m_per_s : float
        Observer pole ``a_m`` (1/s). Larger reacts faster but lets more measurement noise in.
    hold : ``"foh"`` or ``"zoh"``
        How the measured state is held inside a period (see :mod:`ftnav.diagnosis.observer`).
    arc_phi : bool
        Average ``phi`` over the commanded arc (True) or hold the heading (thesis, False).
    noise : NoiseModel
        Assumed noise of the simulator; the threshold is derived from it.
    k_sigma : float
        Width of the threshold in standard deviations of the random part.
    threshold_method : ``"envelope"`` or ``"bound"``
        ``"envelope"`` (default): ``V = eq. 3.8 with the deterministic eta_bar`` plus
        ``k_sigma`` times the exact std of the filtered noise. ``"bound"`` (thesis-literal):
        ``eta_bar`` includes ``k_sigma`` times the per-period velocity noise, so eq. 3.8 alone
        bounds it (about ``sqrt(2/(a T))`` times wider), plus the measurement-noise envelope.
    eta_margin : (3,) tuple
        Slack added to ``eta_bar`` (m/s, m/s, rad/s) for unmodelled effects (rounding,
        actuator lag). Keeps a noise-free run from alarming on round-off.
    eta_bar : (3,) tuple or None
        When given, replaces the derived ``eta_bar`` (m/s, m/s, rad/s).
    n_consecutive : int
        Samples in a row above the threshold before a fault is declared.
    max_jump_m, max_jump_rad : float
        A measured step larger than this in one period is treated as a re-localisation, not
        motion: held, and the observer restarts.
    max_gap_periods : float
        A time step longer than this many control periods restarts the observer.
    max_stale_samples : int
        How many identical repeated states (while the sent command is non-zero) are held as
        stalled measurements; after that they are accepted (a wheel may truly be blocked).
    """

    a_m_per_s: float = 1.0
    hold: Hold = "foh"
    arc_phi: bool = True
    noise: NoiseModel = field(default_factory=NoiseModel)
    k_sigma: float = 5.0
    threshold_method: Literal["envelope", "bound"] = "envelope"
    eta_margin: tuple[float, float, float] = (0.002, 0.002, 0.01)
    eta_bar: tuple[float, float, float] | None = None
    n_consecutive: int = 3
    max_jump_m: float = 0.5
    max_jump_rad: float = 0.7
    max_gap_periods: float = 5.0
    max_stale_samples: int = 5

    def __post_init__(self) -> None:
        for f in ("a_m_per_s", "k_sigma", "max_jump_m", "max_jump_rad", "max_gap_periods"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"DetectionConfig.{f} must be finite and > 0, got {v}")
        if self.hold not in ("foh", "zoh"):
            raise ValueError(f"DetectionConfig.hold must be 'foh' or 'zoh', got {self.hold!r}")
        if self.threshold_method not in ("envelope", "bound"):
            raise ValueError("DetectionConfig.threshold_method must be 'envelope' or 'bound'")
        if self.n_consecutive < 1 or self.max_stale_samples < 0:
            raise ValueError("DetectionConfig.n_consecutive must be >= 1, max_stale_samples >= 0")
        if len(self.eta_margin) != 3 or (self.eta_bar is not None and len(self.eta_bar) != 3):
            raise ValueError("DetectionConfig.eta_margin and eta_bar must have 3 components")


@dataclass(frozen=True, slots=True)
class EstimationConfig:
    """Adaptive fault estimator (thesis 3.2) and isolation.

    Attributes
    ----------
    enabled : bool
        Start the estimator when a fault is declared.
    mode : ``"symmetric"``, ``"per_wheel"`` or ``"gain"``
        Thesis' single bias on both wheels, separate left/right biases, or left/right loss of
        effectiveness.
    lambda_per_s : float
        Estimator pole ``lambda`` (1/s).
    gamma : float
        Adaptation rate ``gamma`` (1/s^2 with the normalised gain). ``gamma = lambda^2/4``
        makes every parameter direction critically damped: the error decays like
        ``(1 + lambda t/2) e^{-lambda t/2}``, within 5 % after ``9.5/lambda`` s (thesis: about
        10 s).
    theta_max : float
        Projection bound on each parameter (m/s for biases, dimensionless for gains).
    isolation_level_mps : float
        Significance level: a wheel with ``|theta_i|`` at least this (m/s) is declared faulty;
        for ``"gain"`` the same number is compared with ``|k_i|`` (dimensionless).
    isolation_delay_s : float
        Time after the estimator starts before isolation is attempted.
    """

    enabled: bool = True
    mode: Mode = "per_wheel"
    lambda_per_s: float = 1.0
    gamma: float = 0.25
    theta_max: float = 0.5
    isolation_level_mps: float = 0.025
    isolation_delay_s: float = 5.0

    def __post_init__(self) -> None:
        if self.mode not in ("symmetric", "per_wheel", "gain"):
            raise ValueError(
                f"EstimationConfig.mode must be symmetric/per_wheel/gain, got {self.mode!r}")
        for f in ("lambda_per_s", "gamma", "theta_max", "isolation_level_mps"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"EstimationConfig.{f} must be finite and > 0, got {v}")
        if not (math.isfinite(self.isolation_delay_s) and self.isolation_delay_s >= 0):
            raise ValueError("EstimationConfig.isolation_delay_s must be >= 0")


@dataclass(frozen=True, slots=True)
class DiagnoserConfig:
    """Whole diagnoser: detection, estimation and whether to accommodate.

    Attributes
    ----------
    detection : DetectionConfig
    estimation : EstimationConfig
    accommodate : bool
        Subtract the estimate from the wheel commands (thesis 4.7).
    v_wheel_max_mps : float or None
        When given, sent commands are clipped to ``[-v, v]`` (m/s).
    motor : MotorModel or None
        The actuators' deterministic response (saturation, lag, acceleration limit). When
        given, the nominal dynamics ``phi`` and the regressors use the modelled mean wheel
        speeds over each period instead of the sent commands, so command steps that the
        motors cannot follow at once are not mistaken for faults. ``None``: the sent command
        is assumed to act at once (the thesis' model).
    """

    detection: DetectionConfig = field(default_factory=DetectionConfig)
    estimation: EstimationConfig = field(default_factory=EstimationConfig)
    accommodate: bool = True
    v_wheel_max_mps: float | None = None
    motor: MotorModel | None = None


def _as_state(x: Any) -> NDArray[np.float64] | None:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        return None
    return a.copy()


def _as_cmd(u: Any) -> NDArray[np.float64] | None:
    try:
        a = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        return None
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        return None
    return a.copy()


class FaultDiagnoser:
    """Detect, estimate and accommodate actuator faults (implements ``Diagnoser``).

    >>> d = FaultDiagnoser()
    >>> d.reset(0.0, np.zeros(3), 0.235, 0.1)
    >>> d.step(0.0, np.zeros(3), np.array([0.2, 0.2])).tolist()
    [0.2, 0.2]
    >>> bool(d.telemetry["alarm"])
    False
    """

    def __init__(self, config: DiagnoserConfig | None = None) -> None:
        self.config = config if config is not None else DiagnoserConfig()
        self.telemetry: dict[str, Any] = {}
        self.wheel_base_m_ = 0.0
        self.control_dt_s_ = 0.0
        self._clear()

    # ------------------------------------------------------------------ state
    def _clear(self) -> None:
        P = n_params(self.config.estimation.mode)
        self.t_prev_: float | None = None
        self.x_prev_: NDArray[np.float64] | None = None
        self.u_prev_: NDArray[np.float64] | None = None
        self.x_hat_ = np.zeros(3)
        self.v_eta_ = np.zeros(3)
        self.var_v_ = np.zeros(3)
        self.var_u_ = np.zeros(3)
        self.c_prev_ = 0.0
        self.residual_ = np.zeros(3)
        self.threshold_ = np.zeros(3)
        self.above_count_ = 0
        self.alarm_ = False
        self.detection_time_s_ = math.nan
        self.estimating_ = False
        self.est_start_s_ = math.nan
        self.eps_ = np.zeros(3)
        self.theta_ = np.zeros(P)
        self.isolated_ = "unknown"
        self.n_held_ = 0
        self.stale_count_ = 0
        self.resync_ = True
        self.motor_speed_ = np.zeros(2)
        self.u_last_: NDArray[np.float64] | None = None
        self.u_eff_ = np.zeros(2)

    def reset(self, t0_s: float, measured_state: NDArray[np.float64], wheel_base_m: float,
              control_dt_s: float) -> None:
        """Start a run. Raises :class:`ftnav.errors.InputError` for a non-positive wheel base
        or control period; a bad ``measured_state`` only delays the start to the first good
        sample."""
        for name, v in (("wheel_base_m", wheel_base_m), ("control_dt_s", control_dt_s)):
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
                raise InputError("FaultDiagnoser.reset", name, f"must be finite and > 0, got {v!r}")
        self.wheel_base_m_ = float(wheel_base_m)
        self.control_dt_s_ = float(control_dt_s)
        self._clear()
        det = self.config.detection
        b, T = self.wheel_base_m_, self.control_dt_s_
        if det.eta_bar is not None:
            self.eta_bar_ = np.asarray(det.eta_bar, dtype=float)
        else:
            self.eta_bar_ = eta_bar_from_noise(
                det.noise, b, T, det.a_m_per_s, det.k_sigma, det.hold, det.arc_phi,
                include_random=det.threshold_method == "bound", margin=det.eta_margin)
        self.sigma_v_ = (velocity_noise_std(det.noise, b) if det.threshold_method == "envelope"
                         else np.zeros(3))
        self.sigma_m_ = measurement_noise_std(det.noise)
        x0 = _as_state(measured_state)
        t0 = float(t0_s) if isinstance(t0_s, (int, float, np.floating)) else math.nan
        if x0 is not None and math.isfinite(t0):
            self._resync(t0, x0)
        self._telemetry(np.zeros(2), np.zeros(2), "" if x0 is not None else "bad_state")

    def _resync(self, t: float, x: NDArray[np.float64]) -> None:
        """(Re)start the observers at the measured state ``x``: ``X^ = X``, ``X~ = 0``."""
        self.t_prev_ = t
        self.x_prev_ = x.copy()
        self.u_prev_ = None
        self.x_hat_ = x.copy()
        self.v_eta_ = np.zeros(3)
        self.var_v_ = np.zeros(3)
        self.var_u_ = np.zeros(3)
        self.c_prev_ = 0.0
        self.residual_ = np.zeros(3)
        self.eps_ = np.zeros(3)
        self.above_count_ = 0
        self.resync_ = False

    # ------------------------------------------------------------------ step
    def step(self, t_s: float, measured_state: NDArray[np.float64],
             wheel_cmd_mps: NDArray[np.float64]) -> NDArray[np.float64]:
        """One control period; see the module docstring. Returns ``(2,)`` commands (m/s)."""
        u_nom = _as_cmd(wheel_cmd_mps)
        reason = ""
        if u_nom is None:
            u_nom = np.zeros(2)
            reason = "bad_command"
        try:
            t = float(t_s)
        except (TypeError, ValueError):
            t = math.nan
        x = _as_state(measured_state)
        motor = self.config.motor
        if motor is not None and self.u_last_ is not None and self.control_dt_s_ > 0:
            # what the wheels did over the period that just ended, under the command sent then
            self.motor_speed_, self.u_eff_ = motor_period(self.motor_speed_, self.u_last_, motor,
                                                          self.control_dt_s_)
        hold = self._update(t, x)
        if hold:
            self.n_held_ += 1
            reason = hold if not reason else f"{reason},{hold}"
        u_out = self._output(u_nom)
        if hold not in ("bad_state", "bad_time", "time_not_increasing"):
            self.u_prev_ = u_out.copy()
        self.u_last_ = u_out.copy()
        self._telemetry(u_nom, u_out, reason)
        return u_out

    def _update(self, t: float, x: NDArray[np.float64] | None) -> str:
        """Propagate to sample ``(t, x)``; returns a hold reason or ``""``."""
        det = self.config.detection
        T = self.control_dt_s_
        if T <= 0:
            return "not_reset"
        if x is None:
            self.resync_ = True
            return "bad_state"
        if not math.isfinite(t):
            self.resync_ = True
            return "bad_time"
        if self.resync_ or self.x_prev_ is None or self.t_prev_ is None:
            self._resync(t, x)
            return ""
        dt = t - self.t_prev_
        if dt <= 0.0:
            return "time_not_increasing"
        if dt > det.max_gap_periods * T:
            self._resync(t, x)
            return "time_gap"
        if self.u_prev_ is None:  # first period after (re)start: command applied is unknown
            self._resync(t, x)
            return ""
        delta = state_delta(x, self.x_prev_)
        if math.hypot(delta[0], delta[1]) > det.max_jump_m or abs(delta[2]) > det.max_jump_rad:
            self._resync(t, x)
            return "jump"
        moving = bool(np.any(self.u_prev_ != 0.0))
        if moving and np.array_equal(x, self.x_prev_):
            if self.stale_count_ < det.max_stale_samples:
                self.stale_count_ += 1
                self.resync_ = True
                return "stalled"
        elif not np.array_equal(x, self.x_prev_):
            self.stale_count_ = 0
        self._propagate(t, dt, x, delta)
        return ""

    def _propagate(self, t: float, dt: float, x: NDArray[np.float64],
                   delta: NDArray[np.float64]) -> None:
        det = self.config.detection
        est = self.config.estimation
        b = self.wheel_base_m_
        assert self.x_prev_ is not None and self.u_prev_ is not None
        x_prev = self.x_prev_
        u = self.u_eff_ if self.config.motor is not None else self.u_prev_
        phi = nominal_rates(float(x_prev[2]), float(u[0]), float(u[1]), b, dt, det.arc_phi)
        # detection observer and threshold
        self.x_hat_ = observer_step(self.x_hat_, x_prev, x, phi, det.a_m_per_s, dt, det.hold)
        self.residual_ = residual(x, self.x_hat_)
        c = hold_noise_gain(det.a_m_per_s, dt, det.hold)
        self.v_eta_, self.var_v_, self.var_u_, var_tot = threshold_update(
            self.v_eta_, self.var_v_, self.var_u_, self.c_prev_, self.eta_bar_, self.sigma_v_,
            self.sigma_m_, det.a_m_per_s, dt, c)
        self.c_prev_ = c
        self.threshold_ = self.v_eta_ + det.k_sigma * np.sqrt(var_tot)
        # estimator (runs from the sample after detection on)
        if self.estimating_:
            th = self.theta_
            w_model = phi[2]
            if est.mode == "per_wheel":
                w_model += (th[1] - th[0]) / b
            elif est.mode == "gain":
                w_model += (th[1] * u[1] - th[0] * u[0]) / b
            B = regressor(est.mode, float(x_prev[2]), u, b, dt, w_model, det.arc_phi)
            # nominal part bent along the same (estimated actual) arc as the fault's part
            phi_e = nominal_rates(float(x_prev[2]), float(u[0]), float(u[1]), b, dt,
                                  det.arc_phi, w_arc_radps=w_model)
            delta_gain = 1e-6 if est.mode != "gain" else 1e-3
            G = adaptation_gain(B, est.gamma, delta_gain)
            if det.hold == "foh":
                e, th = estimator_step(self.eps_, th, delta / dt - phi_e, B, G,
                                       est.lambda_per_s, dt)
            else:
                e, th = estimator_step(self.eps_, th, -phi_e, B, G, est.lambda_per_s, dt,
                                       jump=delta)
            self.eps_ = e
            self.theta_ = project(th, est.theta_max)
            if t - self.est_start_s_ >= est.isolation_delay_s - 1e-9:
                if est.mode == "gain":
                    self.isolated_ = isolate(self.theta_, est.isolation_level_mps)
                else:
                    self.isolated_ = isolate(wheel_bias(est.mode, self.theta_),
                                             est.isolation_level_mps)
        # decision
        if np.any(np.abs(self.residual_) > self.threshold_):
            self.above_count_ += 1
        else:
            self.above_count_ = 0
        if not self.alarm_ and self.above_count_ >= det.n_consecutive:
            self.alarm_ = True
            self.detection_time_s_ = t
            if est.enabled:
                self.estimating_ = True
                self.est_start_s_ = t
                self.eps_ = np.zeros(3)
                self.theta_ = np.zeros(n_params(est.mode))
        self.t_prev_ = t
        self.x_prev_ = x.copy()

    def _output(self, u_nom: NDArray[np.float64]) -> NDArray[np.float64]:
        cfg = self.config
        if cfg.accommodate and self.estimating_:
            u = accommodate(cfg.estimation.mode, u_nom, self.theta_)
        else:
            u = u_nom.copy()
        if cfg.v_wheel_max_mps is not None:
            u = np.clip(u, -cfg.v_wheel_max_mps, cfg.v_wheel_max_mps)
        return u

    def _telemetry(self, u_nom: NDArray[np.float64], u_out: NDArray[np.float64],
                   reason: str) -> None:
        mode = self.config.estimation.mode
        theta_lr = wheel_bias(mode, self.theta_)
        gain = self.theta_[:2].copy() if mode == "gain" else np.zeros(2)
        self.telemetry = {
            "residual": self.residual_.copy(),
            "threshold": self.threshold_.copy(),
            "alarm": bool(self.alarm_),
            "above_threshold": bool(self.above_count_ > 0),
            "detection_time_s": float(self.detection_time_s_),
            "estimating": bool(self.estimating_),
            "accommodating": bool(self.config.accommodate and self.estimating_),
            "theta_hat": theta_lr,
            "gain_hat": gain,
            "isolated": self.isolated_,
            "wheel_cmd_nominal": np.asarray(u_nom, dtype=float).copy(),
            "wheel_cmd_sent": np.asarray(u_out, dtype=float).copy(),
            "wheel_model_mps": self.u_eff_.copy(),
            "hold_reason": reason,
            "n_held": int(self.n_held_),
        }


class NullDiagnoser:
    """Passes the wheel commands through unchanged; ``telemetry`` stays empty.

    A non-finite or wrongly shaped command becomes ``(0, 0)``, as in :class:`FaultDiagnoser`.

    >>> d = NullDiagnoser()
    >>> d.reset(0.0, np.zeros(3), 0.3, 0.1)
    >>> d.step(0.0, np.zeros(3), np.array([0.1, 0.2])).tolist()
    [0.1, 0.2]
    """

    def __init__(self) -> None:
        self.telemetry: dict[str, Any] = {}

    def reset(self, t0_s: float, measured_state: NDArray[np.float64], wheel_base_m: float,
              control_dt_s: float) -> None:
        self.telemetry = {}

    def step(self, t_s: float, measured_state: NDArray[np.float64],
             wheel_cmd_mps: NDArray[np.float64]) -> NDArray[np.float64]:
        u = _as_cmd(wheel_cmd_mps)
        return np.zeros(2) if u is None else u
