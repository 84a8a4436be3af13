"""Proprioception: wheel encoders (odometry) and a heading sensor.

Encoders count quantised ticks of the *actual* wheel rotation with a multiplicative slip
noise, so odometry drifts as real odometry does (and sees actuator faults, which change the
actual wheel speeds). The heading sensor (compass / integrated gyro) reads the true heading
plus white noise and a slowly drifting bias (random walk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ftnav.geometry import wrap_to_pi
from ftnav.robot.diffdrive import RobotParams, arc_step

__all__ = ["EncoderConfig", "HeadingConfig", "Odometry", "HeadingSensor"]


@dataclass(frozen=True, slots=True)
class EncoderConfig:
    """``ticks_per_rev`` encoder resolution (the Kobuki's is about 2578); ``slip_std`` relative
    (per control period) noise on each wheel's travelled distance."""

    ticks_per_rev: int = 2578
    slip_std: float = 0.002


@dataclass(frozen=True, slots=True)
class HeadingConfig:
    """``noise_std_rad`` white noise; ``drift_std_radps`` random-walk rate of the bias
    (rad/sqrt(s)); 0 for a perfect compass."""

    noise_std_rad: float = 0.005
    drift_std_radps: float = 0.0


class Odometry:
    """Integrates encoder ticks into wheel speeds and an odometry pose ``(3,)``."""

    def __init__(self, robot: RobotParams, config: EncoderConfig, rng: np.random.Generator) -> None:
        self.robot = robot
        self.config = config
        self.rng = rng
        self.pose = np.zeros(3)
        self._dist = np.zeros(2)  # true wheel travel since last read (m)
        self._residual_ticks = np.zeros(2)

    def reset(self, pose: NDArray[np.float64]) -> None:
        self.pose = np.asarray(pose, dtype=float).copy()
        self._dist[:] = 0.0
        self._residual_ticks[:] = 0.0

    def accumulate(self, wheel_mps: NDArray[np.float64], dt_s: float) -> None:
        """Add the true travel of one physics step."""
        self._dist += np.asarray(wheel_mps) * dt_s

    def read(self, dt_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Read the encoders over the last control period of ``dt_s`` seconds.

        Returns ``(wheel_speeds_mps (2,), travel_m (2,))`` as measured (quantised, noisy) and
        advances the odometry pose by the arc they imply.
        """
        m_per_tick = 2 * np.pi * self.robot.wheel_radius_m / self.config.ticks_per_rev
        d0, d1 = float(self._dist[0]), float(self._dist[1])
        if self.config.slip_std > 0:
            slip = self.rng.normal(0.0, self.config.slip_std, 2)
            d0, d1 = d0 * (1.0 + float(slip[0])), d1 * (1.0 + float(slip[1]))
        # per wheel in scalar arithmetic (same operations as the array form, cheaper for two)
        travel_lr, resid = [], []
        for i, di in ((0, d0), (1, d1)):
            ticks = di / m_per_tick + float(self._residual_ticks[i])
            whole = math.floor(ticks)
            resid.append(ticks - whole)
            travel_lr.append(whole * m_per_tick)
        self._residual_ticks = np.array(resid)
        travel = np.array(travel_lr)
        self._dist = np.zeros(2)
        s0, s1 = travel_lr[0] / dt_s, travel_lr[1] / dt_s
        speeds = np.array([s0, s1])
        v = 0.5 * (s0 + s1)
        w = (s1 - s0) / self.robot.wheel_base_m
        self.pose = np.array(arc_step(self.pose[0], self.pose[1], self.pose[2], v, w, dt_s))
        return speeds, travel


class HeadingSensor:
    """Heading measurements (rad) of the true heading with noise and drift."""

    def __init__(self, config: HeadingConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.bias_rad = 0.0

    def reset(self) -> None:
        self.bias_rad = 0.0

    def read(self, true_heading_rad: float, dt_s: float) -> float:
        c = self.config
        if c.drift_std_radps > 0:
            self.bias_rad += self.rng.normal(0.0, c.drift_std_radps * np.sqrt(dt_s))
        noise = self.rng.normal(0.0, c.noise_std_rad) if c.noise_std_rad > 0 else 0.0
        return float(wrap_to_pi(true_heading_rad + self.bias_rad + noise))
