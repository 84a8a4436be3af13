"""Differential-drive kinematics (thesis 2.1-2.2).

Convention used everywhere in ftnav: ``b`` is the **full** distance between the wheels
(``wheel_base_m``). Forward kinematics ``v = (vR + vL)/2``, ``w = (vR - vL)/b``; inverse
``vR = v + w b/2``, ``vL = v - w b/2``; turning radius ``r = (b/2)(vR + vL)/(vR - vL) = v/w``.
The paper's eq. 4 writes ``r = L (vr+vl)/(vr-vl)`` with ``L`` the *half* wheel distance; it is
the same quantity.

Wheel speeds are linear speeds of the wheel rims (m/s), left first: ``(vL, vR)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.geometry import wrap_to_pi
from ftnav.robot.footprint import Footprint, jackal_footprint

__all__ = [
    "RobotParams",
    "PRESETS",
    "preset",
    "wheels_to_twist",
    "twist_to_wheels",
    "turning_radius",
    "integrate_arc",
    "arc_step",
]


@dataclass(frozen=True, slots=True)
class RobotParams:
    """Geometry and limits of a differential-drive robot with a circular or polygonal footprint.

    Attributes
    ----------
    name : str
    wheel_base_m : float
        Full distance between the two wheels ``b`` (m).
    wheel_radius_m : float
        Wheel radius (m), used by the encoders.
    radius_m : float
        Radius of the circular footprint ``R`` (m); for a polygon footprint its circumscribed
        radius (set from ``footprint``), so that circle-based code stays conservative.
    v_wheel_max_mps : float
        Largest wheel rim speed, either direction (m/s).
    a_wheel_max_mps2 : float
        Largest wheel acceleration (m/s^2); ``inf`` means none.
    footprint : Footprint or None
        The body in the base frame. None (the default) means the disc of ``radius_m``; after
        construction it is always set. ``with_overrides(radius_m=r)`` makes it the disc of ``r``.

    >>> preset("jackal").radius_m == preset("jackal").footprint.circumscribed_radius_m
    True
    >>> preset("jackal").with_overrides(radius_m=0.3).footprint
    Footprint.circle(0.3)
    """

    name: str = "custom"
    wheel_base_m: float = 0.3
    wheel_radius_m: float = 0.05
    radius_m: float = 0.175
    v_wheel_max_mps: float = 0.5
    a_wheel_max_mps2: float = 2.0
    footprint: Footprint | None = None

    def __post_init__(self) -> None:
        fp = self.footprint
        if fp is None or fp.is_circle:
            if fp is not None and fp.radius_m != self.radius_m:
                raise ValueError(f"RobotParams.radius_m ({self.radius_m}) differs from its circle's ({fp.radius_m})")
            object.__setattr__(self, "footprint", Footprint.circle(self.radius_m) if self.radius_m > 0 else None)
        else:
            object.__setattr__(self, "radius_m", fp.circumscribed_radius_m)
        for f in ("wheel_base_m", "wheel_radius_m", "radius_m", "v_wheel_max_mps", "a_wheel_max_mps2"):
            v = getattr(self, f)
            if not v > 0:
                raise ValueError(f"RobotParams.{f} must be > 0, got {v}")

    @property
    def diameter_m(self) -> float:
        return 2.0 * self.radius_m

    @property
    def w_max_radps(self) -> float:
        """Turn rate when the wheels run at +-max in opposite directions (rad/s)."""
        return 2.0 * self.v_wheel_max_mps / self.wheel_base_m

    def with_overrides(self, **kw: float | str | Footprint) -> RobotParams:
        """A copy with fields replaced; ``radius_m`` alone makes the footprint that disc, a
        polygon ``footprint`` sets ``radius_m`` to its circumscribed radius."""
        if "footprint" not in kw:
            kw["footprint"] = Footprint.circle(float(kw["radius_m"])) if "radius_m" in kw else self.footprint  # type: ignore[arg-type,assignment]
        fp = kw["footprint"]
        if isinstance(fp, Footprint) and "radius_m" not in kw:
            kw["radius_m"] = fp.radius_m
        return replace(self, **kw)  # type: ignore[arg-type]


PRESETS: dict[str, RobotParams] = {
    # The paper: cylindrical robot of 35 cm diameter (section 3). Wheel base and limits are not
    # given; we assume a 0.30 m base and 0.3 m/s wheels, enough for its ~0.03 m/s missions.
    "paper": RobotParams("paper", wheel_base_m=0.30, wheel_radius_m=0.05, radius_m=0.175,
                         v_wheel_max_mps=0.3, a_wheel_max_mps2=1.0),
    # The thesis: Quanser QBot 2 on a Kobuki base.
    "qbot2": RobotParams("qbot2", wheel_base_m=0.235, wheel_radius_m=0.035, radius_m=0.175,
                         v_wheel_max_mps=0.7, a_wheel_max_mps2=2.0),
    # BARN's Clearpath Jackal: its Gazebo collision geometry (chassis box and four wheels)
    # projected to the ground, 0.458 x 0.416 m (ftnav.robot.footprint.jackal_footprint);
    # radius_m becomes its circumscribed radius, 0.309 m.
    "jackal": RobotParams("jackal", wheel_base_m=0.37, wheel_radius_m=0.098, radius_m=0.309,
                          v_wheel_max_mps=2.0, a_wheel_max_mps2=4.0, footprint=jackal_footprint()),
}


def preset(name: str) -> RobotParams:
    """Robot parameters by preset name (``paper``, ``qbot2``, ``jackal``).

    >>> preset("qbot2").wheel_base_m
    0.235
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise KeyError(f"unknown robot preset {name!r}; choose one of {sorted(PRESETS)}") from None


def wheels_to_twist(v_left: ArrayLike, v_right: ArrayLike, wheel_base_m: float):
    """Forward kinematics: wheel speeds (m/s) to ``(v_mps, w_radps)``.

    >>> wheels_to_twist(0.1, 0.3, 0.2)
    (0.2, 0.9999999999999999)
    """
    vl = np.asarray(v_left, dtype=float)
    vr = np.asarray(v_right, dtype=float)
    v = (vr + vl) / 2.0
    w = (vr - vl) / wheel_base_m
    if v.ndim == 0:
        return float(v), float(w)
    return v, w


def twist_to_wheels(v_mps: ArrayLike, w_radps: ArrayLike, wheel_base_m: float):
    """Inverse kinematics: ``(v, w)`` to wheel speeds ``(vL, vR)`` (m/s).

    >>> twist_to_wheels(0.2, 1.0, 0.2)
    (0.1, 0.30000000000000004)
    """
    v = np.asarray(v_mps, dtype=float)
    w = np.asarray(w_radps, dtype=float)
    vl = v - w * wheel_base_m / 2.0
    vr = v + w * wheel_base_m / 2.0
    if vl.ndim == 0:
        return float(vl), float(vr)
    return vl, vr


def turning_radius(v_left: float, v_right: float, wheel_base_m: float) -> float:
    """Signed turning radius ``r = (b/2)(vR+vL)/(vR-vL)`` (m), ``inf`` when driving straight.

    Positive radius turns left (centre on the robot's +y side).

    >>> round(turning_radius(0.1, 0.3, 0.2), 12)
    0.2
    """
    d = v_right - v_left
    if d == 0.0:
        return float("inf")
    return 0.5 * wheel_base_m * (v_right + v_left) / d


def integrate_arc(pose: ArrayLike, v_mps: ArrayLike, w_radps: ArrayLike, dt_s: float) -> NDArray[np.float64]:
    """Exact pose after ``dt_s`` at constant ``(v, w)``: a circular arc, a line as ``w -> 0``.

    ``pose`` is ``(3,)`` or ``(N, 3)``; ``v`` and ``w`` are scalars or ``(N,)``. Returns the same
    shape as ``pose`` with the heading wrapped to ``[-pi, pi)``.

    >>> integrate_arc([0.0, 0.0, 0.0], 1.0, np.pi / 2, 1.0).round(12).tolist()
    [0.636619772368, 0.636619772368, 1.570796326795]
    """
    p = np.asarray(pose, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    v = np.broadcast_to(np.asarray(v_mps, dtype=float), p.shape[:1])
    w = np.broadcast_to(np.asarray(w_radps, dtype=float), p.shape[:1])
    th = p[:, 2]
    dth = w * dt_s
    # sin(x)/x and (1-cos x)/x, stable for small x
    small = np.abs(dth) < 1e-6
    safe = np.where(small, 1.0, dth)
    s = np.where(small, 1.0 - dth**2 / 6.0, np.sin(safe) / safe)
    c = np.where(small, dth / 2.0 - dth**3 / 24.0, (1.0 - np.cos(safe)) / safe)
    d = v * dt_s
    dx_l = d * s
    dy_l = d * c
    out = np.empty_like(p)
    out[:, 0] = p[:, 0] + np.cos(th) * dx_l - np.sin(th) * dy_l
    out[:, 1] = p[:, 1] + np.sin(th) * dx_l + np.cos(th) * dy_l
    out[:, 2] = wrap_to_pi(th + dth)
    return out[0] if single else out


def arc_step(x: float, y: float, th: float, v: float, w: float, dt: float) -> tuple[float, float, float]:
    """Scalar fast path of :func:`integrate_arc` for one pose (the simulation loop's inner
    step); identical results up to float rounding.

    >>> [round(c, 9) for c in arc_step(0.0, 0.0, 0.0, 1.0, math.pi / 2, 1.0)]
    [0.636619772, 0.636619772, 1.570796327]
    """
    dth = w * dt
    if abs(dth) < 1e-6:
        s = 1.0 - dth * dth / 6.0
        c = dth / 2.0 - dth**3 / 24.0
    else:
        s = math.sin(dth) / dth
        c = (1.0 - math.cos(dth)) / dth
    d = v * dt
    ct, st = math.cos(th), math.sin(th)
    th1 = math.fmod(th + dth + math.pi, 2.0 * math.pi)
    if th1 < 0.0:
        th1 += 2.0 * math.pi
    return x + d * (ct * s - st * c), y + d * (st * s + ct * c), th1 - math.pi
