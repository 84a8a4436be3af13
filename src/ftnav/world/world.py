"""The simulated world: static shapes, an optional occupancy raster, dynamic obstacles.

The world is ground truth. Only the simulation loop queries it (for sensing and collision);
navigators never see it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ftnav.world.grid import Grid
from ftnav.world.shapes import Primitives, Shape, primitives_of, signed_distance

__all__ = ["DynamicObstacle", "World"]


@dataclass(frozen=True, slots=True)
class DynamicObstacle:
    """An obstacle that exists from ``appear_s`` until ``disappear_s`` (s) and moves along
    ``path_m`` ``(K, 2)`` at ``speed_mps``.

    ``shape`` is given at its position at appearance; ``path_m[0]`` is that reference position
    and the shape is translated by ``path(t) - path_m[0]``. With ``loop`` the path is driven
    back and forth; otherwise the obstacle stops at its end. An empty path means it stays put.
    """

    shape: Shape
    appear_s: float = 0.0
    disappear_s: float = float("inf")
    path_m: tuple[tuple[float, float], ...] = ()
    speed_mps: float = 0.0
    loop: bool = False

    def active(self, t_s: float) -> bool:
        return self.appear_s <= t_s < self.disappear_s

    def offset(self, t_s: float) -> tuple[float, float]:
        """Translation (m) of the shape at time ``t_s`` relative to its appearance position."""
        if len(self.path_m) < 2 or self.speed_mps <= 0:
            return (0.0, 0.0)
        p = np.asarray(self.path_m, dtype=float)
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        total = float(seg.sum())
        if total <= 0:
            return (0.0, 0.0)
        s = max(0.0, t_s - self.appear_s) * self.speed_mps
        if self.loop:
            s = s % (2 * total)
            if s > total:
                s = 2 * total - s
        s = min(s, total)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
        f = (s - cum[i]) / seg[i] if seg[i] > 0 else 0.0
        pos = p[i] + f * (p[i + 1] - p[i])
        return (float(pos[0] - p[0, 0]), float(pos[1] - p[0, 1]))

    def shape_at(self, t_s: float) -> Shape:
        dx, dy = self.offset(t_s)
        return self.shape.translated(dx, dy)


@dataclass(frozen=True)
class World:
    """Ground truth for one run.

    Attributes
    ----------
    obstacles : list of Shape
        Static obstacles (indexed from 0 in error messages, in file order).
    dynamic : list of DynamicObstacle
    raster : Grid or None
        Optional bool occupancy raster (True = occupied), e.g. a ROS or MovingAI map; sensed by
        grid ray casting.
    bounds_m : (4,) tuple or None
        ``(x_min, x_max, y_min, y_max)`` of the area shown in figures.
    """

    obstacles: list[Shape] = field(default_factory=list)
    dynamic: list[DynamicObstacle] = field(default_factory=list)
    raster: Grid | None = None
    bounds_m: tuple[float, float, float, float] | None = None
    exact_raster_within_m: float = 1.0
    """Raster clearance is exact (distance to the nearest occupied cell square) up to this
    distance; beyond it, a lower bound at most ``3 res / sqrt(2)`` below the truth (from the
    distance transform of cell centres)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_static", primitives_of(list(self.obstacles)))
        if self.raster is not None:
            from scipy.ndimage import distance_transform_edt

            occ = np.asarray(self.raster.data, dtype=bool)
            # distance (m) from each cell centre to the nearest occupied cell centre
            edt = distance_transform_edt(~occ) * self.raster.resolution_m if occ.any() else np.full(occ.shape, np.inf)
            object.__setattr__(self, "_raster_occ", np.ascontiguousarray(occ))
            object.__setattr__(self, "_raster_edt", edt)

    @property
    def raster_occupancy(self) -> NDArray[np.bool_] | None:
        """The raster as a C-contiguous bool array ``(H, W)`` (``grid[iy, ix]``), or None."""
        return self.__dict__.get("_raster_occ")

    @property
    def raster_edt(self) -> NDArray[np.float64] | None:
        """Distance (m) from each raster cell to the nearest occupied one ``(H, W)``, or None."""
        return self.__dict__.get("_raster_edt")

    @property
    def static_primitives(self) -> Primitives:
        return self._static  # type: ignore[attr-defined]

    def has_dynamic(self) -> bool:
        return bool(self.dynamic)

    def shapes_at(self, t_s: float) -> list[Shape]:
        """Every shape present at ``t_s`` (static first, then active dynamic obstacles)."""
        return list(self.obstacles) + [d.shape_at(t_s) for d in self.dynamic if d.active(t_s)]

    def primitives_at(self, t_s: float) -> Primitives:
        if not self.dynamic:
            return self._static  # type: ignore[attr-defined]
        return primitives_of(self.shapes_at(t_s))

    def clearance(self, xy: ArrayLike, t_s: float = 0.0) -> NDArray[np.float64]:
        """Signed distance ``(N,)`` (m) from points ``(N, 2)`` to the nearest obstacle at ``t_s``.

        For the raster it is the exact distance from the point to the nearest occupied cell
        square up to ``exact_raster_within_m`` (a close lower bound beyond), 0 inside
        an occupied cell.
        """
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        d = signed_distance(p, self.primitives_at(t_s))
        if self.raster is not None:
            d = np.minimum(d, self._raster_distance(p))
        return d

    def raster_distance(self, x: float, y: float) -> float:
        """Distance (m) from one point to the raster's nearest occupied cell (see ``clearance``)."""
        g = self.raster
        if g is None:
            return float("inf")
        return float(raster_point_distance_kernel(
            self._raster_occ, self._raster_edt, g.resolution_m,  # type: ignore[attr-defined]
            g.origin_xy_m[0], g.origin_xy_m[1], x, y, self.exact_raster_within_m,
        ))

    def _raster_distance(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        g = self.raster
        assert g is not None
        out = np.empty(p.shape[0])
        for n in range(p.shape[0]):
            out[n] = raster_point_distance_kernel(
                self._raster_occ, self._raster_edt, g.resolution_m,  # type: ignore[attr-defined]
                g.origin_xy_m[0], g.origin_xy_m[1], float(p[n, 0]), float(p[n, 1]), self.exact_raster_within_m,
            )
        return out

    def footprint_clearance(self, local_m: ArrayLike, pose: ArrayLike, t_s: float = 0.0) -> float:
        """Signed distance (m) between a polygon footprint ``local_m`` ``(K, 2)`` (base frame)
        at ``pose`` ``(3,)`` and the nearest obstacle at ``t_s`` (static, dynamic, raster);
        negative when they overlap (see :mod:`ftnav.world.collision`). The raster part is
        exact up to ``exact_raster_within_m``, a lower bound beyond, as for :meth:`clearance`.

        >>> from ftnav.world.shapes import Circle
        >>> w = World([Circle((1.0, 0.0), 0.25)])
        >>> sq = [[0.25, -0.25], [0.25, 0.25], [-0.25, 0.25], [-0.25, -0.25]]
        >>> round(w.footprint_clearance(sq, [0.0, 0.0, 0.0]), 12), round(w.footprint_clearance(sq, [0.6, 0.0, 0.0]), 12)
        (0.5, -0.1)
        """
        from ftnav.world.collision import footprint_raster_sd, footprint_world_sd

        local = np.ascontiguousarray(np.asarray(local_m, dtype=float).reshape(-1, 2))
        x, y, th = (float(v) for v in np.asarray(pose, dtype=float).reshape(3))
        prim = self.primitives_at(t_s)
        d = footprint_world_sd(local, x, y, th, prim.circles, prim.segments, prim.poly_ranges)
        g = self.raster
        if g is not None:
            d = min(d, footprint_raster_sd(
                local, x, y, th, self._raster_occ, self._raster_edt, g.resolution_m,  # type: ignore[attr-defined]
                g.origin_xy_m[0], g.origin_xy_m[1], self.exact_raster_within_m,
            ))
        return float(d)

    def footprint_obstacle(self, local_m: ArrayLike, pose: ArrayLike, margin_m: float = 0.0) -> int | None:
        """Index of the first static obstacle within ``margin_m`` of (touching or overlapping,
        for ``margin_m = 0``) the footprint ``local_m`` ``(K, 2)`` at ``pose`` ``(3,)``; -1 for
        the raster; None when it is free. Used for scenario validation messages."""
        from ftnav.world.collision import footprint_raster_sd, footprint_world_sd

        local = np.ascontiguousarray(np.asarray(local_m, dtype=float).reshape(-1, 2))
        x, y, th = (float(v) for v in np.asarray(pose, dtype=float).reshape(3))
        for i, sh in enumerate(self.obstacles):
            prim = primitives_of([sh])
            d = footprint_world_sd(local, x, y, th, prim.circles, prim.segments, prim.poly_ranges)
            if d <= margin_m:
                return i
        g = self.raster
        if g is not None:
            d = footprint_raster_sd(
                local, x, y, th, self._raster_occ, self._raster_edt, g.resolution_m,  # type: ignore[attr-defined]
                g.origin_xy_m[0], g.origin_xy_m[1], self.exact_raster_within_m,
            )
            if d <= margin_m:
                return -1
        return None

    def obstacle_containing(self, xy: ArrayLike, margin_m: float = 0.0, t_s: float = 0.0) -> int | None:
        """Index of the first static obstacle within ``margin_m`` of point ``xy`` (or None);
        -1 for the raster. Used for scenario validation messages."""
        p = np.atleast_2d(np.asarray(xy, dtype=float))
        for i, sh in enumerate(self.obstacles):
            if signed_distance(p, primitives_of([sh]))[0] <= margin_m:
                return i
        if self.raster is not None and self._raster_distance(p)[0] <= margin_m:
            return -1
        return None



@njit(cache=True)
def raster_point_distance_kernel(occ, edt, res, x0, y0, px, py, exact_within_m):  # pragma: no cover - numba
    h, w = occ.shape
    ix = int(np.floor((px - x0) / res))
    iy = int(np.floor((py - y0) / res))
    if 0 <= ix < w and 0 <= iy < h and occ[iy, ix]:
        return 0.0
    ixc = min(max(ix, 0), w - 1)
    iyc = min(max(iy, 0), h - 1)
    approx = edt[iyc, ixc]
    if not np.isfinite(approx):
        return np.inf
    # distance from the point to the clamped cell's centre, then to the nearest occupied centre
    cx = x0 + (ixc + 0.5) * res
    cy = y0 + (iyc + 0.5) * res
    off = np.sqrt((px - cx) ** 2 + (py - cy) ** 2)
    lower = approx - off - res * 0.7071067811865476  # square points lie within res/sqrt(2) of centres
    if lower > exact_within_m:
        return lower
    rad = int(np.ceil((approx + off) / res)) + 2
    best = np.inf
    for jy in range(max(0, iyc - rad), min(h, iyc + rad + 1)):
        for jx in range(max(0, ixc - rad), min(w, ixc + rad + 1)):
            if occ[jy, jx]:
                sx = x0 + jx * res
                sy = y0 + jy * res
                dx = max(sx - px, px - (sx + res), 0.0)
                dy = max(sy - py, py - (sy + res), 0.0)
                d = np.sqrt(dx * dx + dy * dy)
                if d < best:
                    best = d
    return best
