"""Prepared ray casters over a world's raster, cached per world and per sensor.

The world is ground truth and knows nothing of sensors; the sensor side prepares what grid ray
casting needs (:func:`~ftnav.sensors.raycast_grid.prepare_raycast_grid`, one
:class:`~ftnav.sensors.raycast_grid.GridRayCaster` per sensor geometry) on first use and keeps
it for as long as the world lives.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.world.grid import Grid
from ftnav.world.world import World

__all__ = ["raster_cast_grid", "raster_caster"]

_CACHE: dict[int, dict[str, Any]] = {}


def _entry(world: World) -> dict[str, Any]:
    key = id(world)
    entry = _CACHE.get(key)
    if entry is None or entry["ref"]() is not world:
        entry = {"ref": weakref.ref(world), "casters": {}, "last": None}
        _CACHE[key] = entry
        weakref.finalize(world, _CACHE.pop, key, None)
        occ = world.raster_occupancy
        if occ is not None and occ.any():
            from ftnav.sensors.raycast_grid import prepare_raycast_grid

            entry["grid"] = prepare_raycast_grid(occ)
        else:
            entry["grid"] = None
    return entry


def raster_cast_grid(world: World) -> Any:
    """The prepared grid for :func:`~ftnav.sensors.raycast_grid.cast_rays_grid` over the world's
    raster, or None (no raster, or nothing occupied)."""
    if world.raster is None:
        return None
    return _entry(world)["grid"]


def raster_caster(world: World, angles_rad: NDArray[np.float64], range_max_m: float, mount_x_m: float) -> Any:
    """A :class:`~ftnav.sensors.raycast_grid.GridRayCaster` over the world's raster for one sensor
    (robot-frame beam bearings ``(M,)``, range, mount offset), prepared once and reused."""
    entry = _entry(world)
    last = entry["last"]
    if last is not None and last[0] is angles_rad and last[1] == range_max_m and last[2] == mount_x_m:
        return last[3]  # the same sensor as the previous scan (its bearings are one cached array)
    cache: dict[Any, Any] = entry["casters"]
    key = (np.asarray(angles_rad, dtype=float).tobytes(), float(range_max_m), float(mount_x_m))
    if key not in cache:
        from ftnav.sensors.raycast_grid import GridRayCaster

        assert world.raster is not None and world.raster_occupancy is not None
        g = world.raster
        cache[key] = GridRayCaster(Grid(world.raster_occupancy, g.resolution_m, g.origin_xy_m), angles_rad,
                                   range_max_m, mount_x_m)
    if isinstance(angles_rad, np.ndarray) and not angles_rad.flags.writeable:
        entry["last"] = (angles_rad, range_max_m, mount_x_m, cache[key])
    return cache[key]
