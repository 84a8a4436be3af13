"""ftnav.perception: occupancy mapping (log-odds), particle-filter localization, and laser
tracking of moving obstacles."""

from ftnav.perception.occupancy import (
    OccupancyConfig,
    OccupancyMapper,
    depth_row_rays,
    laser_scan_rays,
    logodds_to_ros,
    logodds_to_thesis_image,
    update_logodds,
)
from ftnav.perception.particle_filter import (
    ParticleFilter,
    ParticleFilterConfig,
    likelihood_field,
    low_variance_resample,
    sample_motion_model_odometry,
)
from ftnav.perception.tracking import Track, Tracker, TrackerConfig

__all__ = [
    "OccupancyConfig",
    "OccupancyMapper",
    "depth_row_rays",
    "laser_scan_rays",
    "logodds_to_ros",
    "logodds_to_thesis_image",
    "update_logodds",
    "ParticleFilter",
    "ParticleFilterConfig",
    "likelihood_field",
    "Track",
    "Tracker",
    "TrackerConfig",
    "low_variance_resample",
    "sample_motion_model_odometry",
]
