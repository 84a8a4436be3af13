"""ftnav.world: shapes, dynamic obstacles, rasters and the map formats."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "World": "ftnav.world.world",
    "DynamicObstacle": "ftnav.world.world",
    "Circle": "ftnav.world.shapes",
    "Rect": "ftnav.world.shapes",
    "Polygon": "ftnav.world.shapes",
    "Wall": "ftnav.world.shapes",
    "Shape": "ftnav.world.shapes",
    "Grid": "ftnav.world.grid",
    "load_ros_map": "ftnav.world.rosmap",
    "load_map": "ftnav.world.movingai",
    "barn_scenario_dict": "ftnav.world.barn_scenario",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
