"""Simulated exteroceptive sensors: a planar laser and a depth-camera row, cast in the world.

Shapes are cast analytically (:mod:`ftnav.sensors.raycast_shapes`), an occupancy raster with
the exact grid traversal (:mod:`ftnav.sensors.raycast_grid`); the nearer hit wins.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ftnav.sensors.raster_cache import raster_cast_grid, raster_caster
from ftnav.sensors.raycast_shapes import cast_rays_grouped
from ftnav.sensors.types import DepthConfig, DepthRow, LaserConfig, LaserScan
from ftnav.world.world import World

__all__ = ["true_ranges", "scan_laser", "scan_depth"]


def true_ranges(
    world: World, origin_xy: NDArray[np.float64], angles_world_rad: NDArray[np.float64], range_max_m: float, t_s: float
) -> NDArray[np.float64]:
    """Noise-free ranges ``(M,)`` (m) from ``origin_xy`` ``(2,)`` along world angles ``(M,)``."""
    prim = world.primitives_at(t_s)
    r = np.full(np.shape(angles_world_rad), float(range_max_m))
    if prim.circles.shape[0] or prim.segments.shape[0]:
        r = cast_rays_grouped(
            float(origin_xy[0]), float(origin_xy[1]), np.asarray(angles_world_rad, dtype=float), prim.circles,
            prim.segments, prim.groups, prim.group_bounds, float(range_max_m),
        )
    cast_grid = raster_cast_grid(world)
    if world.raster is not None and cast_grid is not None:
        from ftnav.sensors.raycast_grid import cast_rays_grid

        g = world.raster
        rg = cast_rays_grid(
            cast_grid,
            g.resolution_m,
            g.origin_xy_m,
            np.asarray(origin_xy, dtype=float).reshape(1, 2),
            angles_world_rad,
            range_max_m,
        )
        r = np.minimum(r, np.asarray(rg).reshape(-1))
    return r


def _ranges_from_pose(
    world: World, pose: NDArray[np.float64], angles_rel: NDArray[np.float64], mount_x_m: float, range_max_m: float,
    t_s: float,
) -> NDArray[np.float64]:
    """Noise-free ranges along robot-frame bearings from a sensor ``mount_x_m`` ahead of
    ``pose``: shapes analytically, a raster through its prepared per-sensor caster."""
    if world.raster is None or raster_cast_grid(world) is None:
        return true_ranges(world, _mount(pose, mount_x_m), pose[2] + angles_rel, range_max_m, t_s)
    r = raster_caster(world, angles_rel, range_max_m, mount_x_m).scan(pose)
    prim = world.primitives_at(t_s)
    if prim.circles.shape[0] or prim.segments.shape[0]:
        o = _mount(pose, mount_x_m)
        r = np.minimum(r, cast_rays_grouped(float(o[0]), float(o[1]), pose[2] + angles_rel, prim.circles,
                                            prim.segments, prim.groups, prim.group_bounds, float(range_max_m)))
    return np.asarray(r, dtype=float).reshape(-1)


def _mount(pose: NDArray[np.float64], mount_x_m: float) -> NDArray[np.float64]:
    return np.array([pose[0] + mount_x_m * np.cos(pose[2]), pose[1] + mount_x_m * np.sin(pose[2])])


def scan_laser(
    world: World, pose: NDArray[np.float64], t_s: float, config: LaserConfig, rng: np.random.Generator | None
) -> LaserScan:
    """One laser scan from the true ``pose`` ``(3,)`` at time ``t_s``.

    Ranges get zero-mean Gaussian noise of ``noise_std_m`` and are clipped to
    ``[range_min_m, range_max_m]``; a beam with no hit reads ``range_max_m`` (``no_return``).
    """
    angles = config.angles_rad
    r = _ranges_from_pose(world, pose, angles, config.mount_x_m, config.range_max_m, t_s)
    no_ret = r >= config.range_max_m
    if config.noise_std_m > 0 and rng is not None:
        r = r + rng.normal(0.0, config.noise_std_m, r.shape)
    r = np.maximum(r, config.range_min_m)  # = np.clip, cheaper on one scan
    np.minimum(r, config.range_max_m, out=r)
    r[no_ret] = config.range_max_m
    return LaserScan(r, angles, no_ret, config.range_min_m, config.range_max_m, config.mount_x_m)


def scan_depth(
    world: World, pose: NDArray[np.float64], t_s: float, config: DepthConfig, rng: np.random.Generator | None
) -> DepthRow:
    """One depth row: depth along the optical axis (m), 0 where invalid (Kinect convention)."""
    alpha = config.angles_rad
    far = config.range_max_m / max(np.cos(config.fov_rad / 2), 1e-6) + 1.0
    r = _ranges_from_pose(world, pose, alpha, config.mount_x_m, far, t_s)
    depth = r * np.cos(alpha)
    if config.noise_std_m > 0 and rng is not None:
        depth = depth + rng.normal(0.0, config.noise_std_m, depth.shape)
    invalid = (r >= far) | (depth < config.range_min_m) | (depth > config.range_max_m)
    depth = np.where(invalid, 0.0, depth)
    return DepthRow(depth, alpha, config.range_min_m, config.range_max_m, config.mount_x_m)
