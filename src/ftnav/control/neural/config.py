"""The neural navigator's configuration, :class:`NeuralConfig` (the wrapped gap navigator's
:class:`~ftnav.control.gap.GapConfig` nested in it)."""

from __future__ import annotations

from dataclasses import field
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field

from ftnav.config import ConfigError, Fraction, NonNegFloat, PosFloat, config_dataclass
from ftnav.control.gap import GapConfig
from ftnav.control.neural.network import KAPPA_MAX_1PM, N_SECTORS
from ftnav.control.neural.online import OnlineConfig
from ftnav.errors import InputError

__all__ = ["NeuralConfig"]

_PosOrInf = Annotated[float, Field(gt=0)]
"""A number > 0, ``inf`` included (off)."""
_AtLeastThree = Annotated[int, Field(ge=3)]


@config_dataclass
class NeuralConfig:
    """Parameters of the neural navigator.

    Attributes
    ----------
    weights_path : str or None
        DRNN weight file (``.npz``); None = the packaged default ``ftnav/data/drnn_default.npz``.
    online : bool
        Phase 2: update the weights while driving (eqs. 12-16, 28).
    online_fraction : float
        ``eta = online_fraction * min(eta_bound, online_eta_cap)``, in ``(0, 1]``.
    online_eta_cap : float
        Upper cap of the learning rate (see :class:`ftnav.control.drnn.OnlineConfig`).
    online_quadratic_guard : bool
        Also cap eta by the sign model's exact bound (off = the paper's eq. 28 only).
    online_sensitivity : {"arc", "arc_sign", "samples"}
        How ``J_x``, ``J_y`` of eqs. 13-15 are estimated (:data:`ftnav.control.drnn.
        SENSITIVITY_MODES`): ``"samples"`` is the paper's ``sign(Delta x / Delta kappa)`` from
        successive samples; the default ``"arc"`` is the derivative of the step's arc end point
        with respect to the curvature, divided by ``s^2/2`` (see docs/neural_navigator.md for
        why: on the random suite the sample signs lengthened the paths and made learning
        diverge over repeated episodes).
    online_output_step_max : float
        Cap (1/m) on how much one update changes this step's output to first order (a further
        cap of eta below eq. 28's bound); ``inf`` = off.
    carry_weights : bool
        Keep the (online-updated) weights across ``reset`` calls instead of reloading the file:
        repeated episodes then continue learning (the learning curve).
    shield : bool
        Clamp the network's curvature to the safe arcs (:func:`shield_curvature`).
    shield_lookahead_m : float or None
        Arc length checked by the shield (m); None = ``gap.r_safe_m``.
    shield_clearance_m : float
        Clearance an arc needs beyond the C-obstacle boundary to count as safe (m). The discs
        of one nearest point per 10 deg sector under-cover a real obstacle between the points,
        and the laser is noisy: with 0 the shield let an arc hug the disc boundary into a wall.
    shield_memory_s : float
        The shield also checks the obstacle points of the scans of the last ``shield_memory_s``
        seconds (kept in the odometry frame of the pose estimate and moved into the current
        robot frame), 0 = off. The laser sits at the front edge with a 200 deg field of view, so
        an obstacle beside the robot's centre is out of view; an output pushed against the
        shield turned into such obstacles without memory.
    shield_grid_n : int
        Curvatures on the shield's grid over ``+-kappa_max_1pm``.
    shield_points : {"beams", "sectors"}
        Obstacle points the shield checks arcs against: every valid laser return (``"beams"``,
        the default: a superset of the sector points, so an arc safe for it is safe for the
        geometric layer's C-obstacles too) or only the 20 sector points (``"sectors"``, one
        nearest return per 10 deg, which leaves the sides of an obstacle between the points
        uncovered: with it, outputs pushed against the shield drove into rectangles' corners).
    kappa_max_1pm : float
        Bound on ``|kappa|`` (1/m) for the network input and the shield grid.
    input_range_m : float or None
        The network reads the 20 sector distances at most this far (m); None = as measured.
        The training data come from the default 4 m laser, so a longer-range laser (BARN's 30 m)
        would feed it distances it never saw (a 30 m reading is 32 standard deviations out);
        beyond 4 m the network reads "free up to the range it knows". Within 4 m nothing
        changes (the paper's and the random suite's lasers reach 4 m). The geometric layer and
        the shield still use the measured ranges.
    gap : GapConfig or dict
        The wrapped geometric navigator (a dict is turned into a :class:`GapConfig`).
    """

    weights_path: str | Path | None = None
    online: bool = False
    online_fraction: Fraction = 0.5
    online_eta_cap: PosFloat = 0.05
    online_quadratic_guard: bool = False
    online_sensitivity: Literal["samples", "arc_sign", "arc"] = "arc"
    online_output_step_max: _PosOrInf = 0.5
    carry_weights: bool = False
    shield: bool = True
    shield_lookahead_m: PosFloat | None = None
    shield_clearance_m: NonNegFloat = 0.02
    shield_grid_n: _AtLeastThree = 161
    shield_points: Literal["beams", "sectors"] = "beams"
    shield_memory_s: NonNegFloat = 3.0
    kappa_max_1pm: PosFloat = KAPPA_MAX_1PM
    input_range_m: PosFloat | None = 4.0
    gap: GapConfig = field(default_factory=GapConfig)

    def __post_init__(self) -> None:  # a bound that joins two configs (the others are in the types)
        if self.gap.n_sectors not in (None, N_SECTORS):
            raise ConfigError("NeuralConfig", "gap.n_sectors", f"the network takes {N_SECTORS} sectors")

    @property
    def online_config(self) -> OnlineConfig:
        try:
            return OnlineConfig(self.online_fraction, self.online_eta_cap,
                                self.online_quadratic_guard, self.online_sensitivity,
                                self.online_output_step_max)
        except ValueError as exc:
            raise InputError("NeuralConfig", "online", str(exc)) from None
