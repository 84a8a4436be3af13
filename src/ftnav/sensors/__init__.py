"""ftnav.sensors: laser and depth simulation and the paper's sectors."""

from ftnav.lazy import lazy_exports

_EXPORTS = {
    "LaserConfig": "ftnav.sensors.types",
    "LaserScan": "ftnav.sensors.types",
    "DepthConfig": "ftnav.sensors.types",
    "DepthRow": "ftnav.sensors.types",
    "SectorScan": "ftnav.sensors.types",
    "scan_laser": "ftnav.sensors.simulate",
    "scan_depth": "ftnav.sensors.simulate",
    "sectorize": "ftnav.sensors.sectors",
    "sector_edges": "ftnav.sensors.sectors",
    "check_scan": "ftnav.sensors.sectors",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
