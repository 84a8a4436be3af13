"""The DRNN, by its former path: every name now lives in :mod:`ftnav.control.neural.network`
(the model, RTRL, offline training, weight files) or :mod:`ftnav.control.neural.online` (phase 2,
the online rule); this module re-exports them all, so ``from ftnav.control.drnn import X``
keeps working."""

from __future__ import annotations

from ftnav.control.neural.network import _WEIGHTS_FORMAT_VERSION as _WEIGHTS_FORMAT_VERSION
from ftnav.control.neural.network import (
    DRNN,
    INPUT_NAMES,
    KAPPA_MAX_1PM,
    N_INPUTS,
    N_SECTORS,
    WEIGHTS_FORMAT,
    DRNNConfig,
    Normalizer,
    TrainingHistory,
    build_input,
    curvature_to_radius,
    drnn_step,
    output_gradient,
    radius_to_curvature,
    sequence_grad,
)
from ftnav.control.neural.network import MAX_WEIGHT as MAX_WEIGHT
from ftnav.control.neural.network import _get as _get
from ftnav.control.neural.network import _predict_nb as _predict_nb
from ftnav.control.neural.network import _sequence_grad_nb as _sequence_grad_nb
from ftnav.control.neural.network import sequence_grad_reference as sequence_grad_reference
from ftnav.control.neural.online import (
    SENSITIVITY_MODES,
    OnlineConfig,
    OnlineLearner,
    OnlineRecord,
    arc_sensitivity,
    learning_rate_bound,
    linearised_dv,
    online_step,
    quadratic_model_bound,
    sign_sensitivity,
)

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
    "OnlineConfig",
    "OnlineRecord",
    "OnlineLearner",
    "build_input",
    "radius_to_curvature",
    "curvature_to_radius",
    "drnn_step",
    "sign_sensitivity",
    "arc_sensitivity",
    "SENSITIVITY_MODES",
    "learning_rate_bound",
    "linearised_dv",
    "online_step",
    "quadratic_model_bound",
    "sequence_grad",
    "output_gradient",
]
