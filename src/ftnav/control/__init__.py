"""ftnav.control: navigators (observation -> command), their registry and base types."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "Command": "ftnav.control.base",
    "Observation": "ftnav.control.base",
    "NavContext": "ftnav.control.base",
    "Navigator": "ftnav.control.base",
    "check_navigator": "ftnav.control.base",
    "MapHistory": "ftnav.control.base",
    "PlanHistory": "ftnav.control.base",
    "WaypointTarget": "ftnav.control.base",
    "goal_stop_tolerance": "ftnav.control.base",
    "register_navigator": "ftnav.control.registry",
    "make_navigator": "ftnav.control.registry",
    "navigator_names": "ftnav.control.registry",
    "navigator_spec": "ftnav.control.registry",
    "navigator_config": "ftnav.control.registry",
    "PathFollower": "ftnav.control.follower",
    "register_follower": "ftnav.control.follower",
    "follower_names": "ftnav.control.follower",
    "make_follower": "ftnav.control.follower",
    "GotoConfig": "ftnav.control.goto",
    "GotoNavigator": "ftnav.control.goto",
    "GapConfig": "ftnav.control.gap",
    "GapNavigator": "ftnav.control.gap",
    "NeuralConfig": "ftnav.control.neural",
    "NeuralNavigator": "ftnav.control.neural",
    "DWAConfig": "ftnav.control.dwa",
    "DWANavigator": "ftnav.control.dwa",
    "PlannedConfig": "ftnav.control.planned",
    "PlannedNavigator": "ftnav.control.planned",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
