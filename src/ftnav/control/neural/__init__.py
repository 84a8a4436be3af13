"""The paper's neural navigator (sections 2.2-2.3), navigator ``neural``.

The geometric gap navigator (:class:`ftnav.control.gap.GapNavigator`) runs every step and
provides the geometry: the 20 sector distances, ``gamma_ref``, the selected ``gamma_desired``
and its proposed turning radius ``r_c``. The diagonal recurrent network
(:class:`ftnav.control.drnn.DRNN`) maps those to a signed curvature ``kappa`` (1/m); a safety
shield clamps it into the set of arcs that stay clear of the C-obstacles the geometric layer
computed (:func:`shield_curvature`); the robot drives ``v`` from the gap navigator's speed rule
and ``w = v * kappa``. The network is used only in the gap navigator's arc modes (``gap``,
``straight_to_goal``); when it escapes (no free sector, goal behind), follows a boundary, turns
in place or has reached the goal, its command is used unchanged.

Phase 2 (optional, ``NeuralConfig.online``): every step, before the new forward pass, the
weights are updated with the previous step's output and the position now reached (the robot's
own pose estimate, never the ground truth) by the paper's eqs. 12-16 with the learning-rate
bound of eq. 28 (:class:`ftnav.control.drnn.OnlineLearner`). See docs/neural_navigator.md.

Package layout: :mod:`~ftnav.control.neural.network` (the DRNN: model, RTRL, offline training,
weight files), :mod:`~ftnav.control.neural.online` (phase 2, the online rule),
:mod:`~ftnav.control.neural.weights` (the packaged weights, :func:`load_network`),
:mod:`~ftnav.control.neural.shield` (the curvature shield), :mod:`~ftnav.control.neural.config`
(:class:`NeuralConfig`) and :mod:`~ftnav.control.neural.navigator` (:class:`NeuralNavigator`).
Every name of the former ``ftnav.control.neural`` is importable from here, and every name of
``ftnav.control.drnn`` from there (and from here).
"""

from __future__ import annotations

# the DRNN's names (also in ``ftnav.control.drnn``) stay importable from here, outside __all__
from ftnav.control.neural.config import (
    NeuralConfig,
)
from ftnav.control.neural.navigator import _ARC_MODES as _ARC_MODES
from ftnav.control.neural.navigator import _NAN as _NAN
from ftnav.control.neural.navigator import (
    NeuralNavigator,
)
from ftnav.control.neural.navigator import _nan_record as _nan_record
from ftnav.control.neural.network import DRNN as DRNN
from ftnav.control.neural.network import INPUT_NAMES as INPUT_NAMES
from ftnav.control.neural.network import KAPPA_MAX_1PM as KAPPA_MAX_1PM
from ftnav.control.neural.network import N_INPUTS as N_INPUTS
from ftnav.control.neural.network import N_SECTORS as N_SECTORS
from ftnav.control.neural.network import WEIGHTS_FORMAT as WEIGHTS_FORMAT
from ftnav.control.neural.network import DRNNConfig as DRNNConfig
from ftnav.control.neural.network import Normalizer as Normalizer
from ftnav.control.neural.network import TrainingHistory as TrainingHistory
from ftnav.control.neural.network import build_input as build_input
from ftnav.control.neural.network import curvature_to_radius as curvature_to_radius
from ftnav.control.neural.network import drnn_step as drnn_step
from ftnav.control.neural.network import output_gradient as output_gradient
from ftnav.control.neural.network import radius_to_curvature as radius_to_curvature
from ftnav.control.neural.network import sequence_grad as sequence_grad
from ftnav.control.neural.online import SENSITIVITY_MODES as SENSITIVITY_MODES
from ftnav.control.neural.online import OnlineConfig as OnlineConfig
from ftnav.control.neural.online import OnlineLearner as OnlineLearner
from ftnav.control.neural.online import OnlineRecord as OnlineRecord
from ftnav.control.neural.online import arc_sensitivity as arc_sensitivity
from ftnav.control.neural.online import learning_rate_bound as learning_rate_bound
from ftnav.control.neural.online import linearised_dv as linearised_dv
from ftnav.control.neural.online import online_step as online_step
from ftnav.control.neural.online import quadratic_model_bound as quadratic_model_bound
from ftnav.control.neural.online import sign_sensitivity as sign_sensitivity
from ftnav.control.neural.shield import (
    ShieldResult,
    beam_points,
    shield_curvature,
)
from ftnav.control.neural.weights import (
    DEFAULT_WEIGHTS,
    default_weights_path,
    load_network,
    phase1_weights_path,
)
from ftnav.control.neural.weights import PHASE1_SUFFIX as PHASE1_SUFFIX

__all__ = [
    "DEFAULT_WEIGHTS",
    "NeuralConfig",
    "NeuralNavigator",
    "ShieldResult",
    "beam_points",
    "default_weights_path",
    "phase1_weights_path",
    "load_network",
    "shield_curvature",
]
