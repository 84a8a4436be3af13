"""ftnav.robot: diff-drive kinematics, actuators and proprioception."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "RobotParams": "ftnav.robot.diffdrive",
    "PRESETS": "ftnav.robot.diffdrive",
    "arc_step": "ftnav.robot.diffdrive",
    "wheels_to_twist": "ftnav.robot.diffdrive",
    "ActuatorConfig": "ftnav.robot.actuator",
    "Actuators": "ftnav.robot.actuator",
    "WheelFault": "ftnav.robot.actuator",
    "EncoderConfig": "ftnav.robot.proprio",
    "HeadingConfig": "ftnav.robot.proprio",
    "Odometry": "ftnav.robot.proprio",
    "HeadingSensor": "ftnav.robot.proprio",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
