"""Actuators between the wheel commands and the wheels: lag, limits, noise and faults.

Per wheel, with ``u`` the commanded rim speed (m/s):

1. saturation to ``+-v_wheel_max``;
2. a first-order lag with time constant ``tau_s`` (0 = none), integrated exactly over the
   physics step, then the acceleration limit ``a_wheel_max``;
3. a **fault** from ``onset_s`` to ``end_s``: ``v = gain * v + bias`` (loss of effectiveness and
   bias; the thesis' fault is ``bias = 0.2`` m/s on both wheels from 60 s). The bias acts after
   the saturation: it is a disturbance the motor controller does not see;
4. zero-mean Gaussian noise ``noise_std_mps``, drawn once per control period and held, so the
   noise that the diagnosis observer sees does not shrink with the physics step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftnav.robot.diffdrive import RobotParams

__all__ = ["ActuatorConfig", "WheelFault", "Actuators"]


@dataclass(frozen=True, slots=True)
class ActuatorConfig:
    """``tau_s`` first-order lag (s, 0 = none); ``noise_std_mps`` wheel-speed noise (m/s)."""

    tau_s: float = 0.0
    noise_std_mps: float = 0.0

    def __post_init__(self) -> None:
        if self.tau_s < 0 or self.noise_std_mps < 0:
            raise ValueError("ActuatorConfig: tau_s and noise_std_mps must be >= 0")


@dataclass(frozen=True, slots=True)
class WheelFault:
    """An actuator fault active for ``onset_s <= t < end_s``: ``v -> gain * v + bias`` per wheel
    (left, right)."""

    onset_s: float
    bias_left_mps: float = 0.0
    bias_right_mps: float = 0.0
    gain_left: float = 1.0
    gain_right: float = 1.0
    end_s: float = float("inf")

    def active(self, t_s: float) -> bool:
        return self.onset_s <= t_s < self.end_s

    @property
    def bias(self) -> NDArray[np.float64]:
        return np.array([self.bias_left_mps, self.bias_right_mps])

    @property
    def gain(self) -> NDArray[np.float64]:
        return np.array([self.gain_left, self.gain_right])


class Actuators:
    """State of the two wheel actuators. ``rng`` draws the noise."""

    def __init__(
        self,
        robot: RobotParams,
        config: ActuatorConfig,
        faults: list[WheelFault],
        rng: np.random.Generator,
    ) -> None:
        self.robot = robot
        self.config = config
        self.faults = list(faults)
        self.rng = rng
        self.speed_mps = np.zeros(2)  # motor speed before fault and noise
        self._noise = np.zeros(2)

    def reset(self) -> None:
        self.speed_mps = np.zeros(2)
        self._noise = np.zeros(2)

    def new_period(self) -> None:
        """Draw the noise held over the next control period."""
        if self.config.noise_std_mps > 0:
            self._noise = self.rng.normal(0.0, self.config.noise_std_mps, 2)

    def step(self, cmd_mps: NDArray[np.float64], t_s: float, dt_s: float) -> NDArray[np.float64]:
        """Advance ``dt_s`` under command ``(vL, vR)``; returns the actual wheel speeds (m/s)."""
        # two wheels in scalar arithmetic (a control step's worth of tiny numpy calls cost more
        # than the physics); the operations are the element-wise ones of the array form
        r = self.robot
        vmax = r.v_wheel_max_mps
        dv_max = r.a_wheel_max_mps2 * dt_s
        tau = self.config.tau_s
        alpha = 1.0 - float(np.exp(-dt_s / tau)) if tau > 0 else 1.0
        new = []
        for i in (0, 1):
            u = float(cmd_mps[i])
            if not math.isfinite(u):
                u = 0.0
            u = min(max(u, -vmax), vmax)
            s = float(self.speed_mps[i])
            target = s + (u - s) * alpha if tau > 0 else u
            new.append(s + min(max(target - s, -dv_max), dv_max))
        self.speed_mps = np.array(new)
        v = self.speed_mps.copy()
        for f in self.faults:
            if f.active(t_s):
                v = f.gain * v + f.bias
        return v + self._noise
