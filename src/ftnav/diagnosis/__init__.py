"""ftnav.diagnosis: actuator-fault detection, estimation and accommodation (thesis ch. 3, 4.7).

See ``docs/fault_diagnosis.md`` for the equations as implemented.
"""

from ftnav.diagnosis.base import Diagnoser, check_diagnoser
from ftnav.diagnosis.diagnoser import (
    DetectionConfig,
    DiagnoserConfig,
    EstimationConfig,
    FaultDiagnoser,
    NullDiagnoser,
)
from ftnav.diagnosis.observer import MotorModel, NoiseModel, eta_bar_from_noise

__all__ = [
    "Diagnoser",
    "check_diagnoser",
    "DetectionConfig",
    "DiagnoserConfig",
    "EstimationConfig",
    "FaultDiagnoser",
    "NullDiagnoser",
    "MotorModel",
    "NoiseModel",
    "eta_bar_from_noise",
]
