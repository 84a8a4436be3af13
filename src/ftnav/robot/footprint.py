"""Robot footprints: a circle or a simple polygon in the base frame.

A :class:`Footprint` is the robot's body projected to the ground, in the base frame (metres,
``x`` forward, ``y`` left, origin at the rotation centre ``base_link``). A circle is centred on
the origin. A polygon's vertices ``points_m`` ``(K, 2)`` are stored counter-clockwise (a
clockwise input is reversed), without a repeated closing vertex.

Derived radii follow Nav2's ``calculateMinAndMaxDistances``: the **inscribed** radius is the
distance from the origin to the nearest edge (0 when the origin is not strictly inside), the
**circumscribed** radius the distance to the farthest vertex. For a circle both are the radius.

Planners and controllers that want a raw ``(K, 2)`` array use :attr:`Footprint.points_m`
(polygons) or :meth:`Footprint.as_polygon` (a circle as a circumscribing regular ``n``-gon, so
that the approximation is conservative).

Simple-polygon validation (no self-intersection) uses ``shapely`` and is done at the file
boundary only (:func:`footprint_problem`); the constructor checks the cheap things (shape,
finiteness, >= 3 vertices, non-zero area).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Footprint", "footprint_problem", "jackal_footprint", "polygon_area"]


def polygon_area(points: ArrayLike) -> float:
    """Signed area (m^2) of a polygon ``(K, 2)`` by the shoelace formula (positive when CCW).

    >>> polygon_area([[0, 0], [1, 0], [1, 1], [0, 1]])
    1.0
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _seg_point_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    d = b - a
    L2 = float(d @ d)
    t = 0.0 if L2 == 0.0 else min(1.0, max(0.0, float((p - a) @ d) / L2))
    return float(np.hypot(*(a + t * d - p)))


def _point_inside(p: NDArray[np.float64], poly: NDArray[np.float64]) -> bool:
    inside = False
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        if (a[1] > p[1]) != (b[1] > p[1]):
            if p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
                inside = not inside
    return inside


@dataclass(frozen=True, slots=True, eq=False)
class Footprint:
    """A circle (``radius_m``) or a polygon (``points_m`` ``(K, 2)``, CCW) in the base frame.

    Build one with :meth:`circle` or :meth:`polygon`. ``points_m`` is ``(0, 2)`` for a circle;
    ``radius_m`` is the circle's radius, or the circumscribed radius of a polygon.

    >>> fp = Footprint.polygon([[0.2, 0.1], [0.2, -0.1], [-0.2, -0.1], [-0.2, 0.1]])  # clockwise
    >>> fp.is_circle, round(fp.inscribed_radius_m, 3), round(fp.circumscribed_radius_m, 4)
    (False, 0.1, 0.2236)
    >>> fp.points_m[0].tolist()  # reversed: counter-clockwise
    [-0.2, 0.1]
    >>> Footprint.circle(0.3).at([1.0, 2.0, 0.0], n_circle=4).round(3).tolist()[0]
    [1.3, 2.3]
    """

    points_m: NDArray[np.float64]
    radius_m: float

    def __post_init__(self) -> None:
        p = np.array(self.points_m, dtype=float, copy=True)
        if p.size == 0:
            p = np.zeros((0, 2))
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"footprint points must be (K, 2), got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError("footprint points must be finite")
        if p.shape[0] == 0:
            r = float(self.radius_m)
            if not (math.isfinite(r) and r > 0):
                raise ValueError(f"footprint radius must be finite and > 0, got {self.radius_m}")
        else:
            if p.shape[0] >= 2 and np.array_equal(p[0], p[-1]):
                p = p[:-1]  # a repeated closing vertex
            if p.shape[0] < 3:
                raise ValueError(f"a footprint polygon needs at least 3 points, got {p.shape[0]}")
            a = polygon_area(p)
            if not abs(a) > 1e-12:
                raise ValueError("footprint polygon has zero area")
            if a < 0:
                p = p[::-1].copy()
            r = float(np.max(np.hypot(p[:, 0], p[:, 1])))
        p.setflags(write=False)
        object.__setattr__(self, "points_m", p)
        object.__setattr__(self, "radius_m", r)

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def circle(cls, radius_m: float) -> Footprint:
        """A disc of ``radius_m`` centred on the base origin."""
        return cls(np.zeros((0, 2)), float(radius_m))

    @classmethod
    def polygon(cls, points_m: ArrayLike) -> Footprint:
        """A polygon with vertices ``points_m`` ``(K, 2)`` (m, base frame, either orientation)."""
        return cls(np.asarray(points_m, dtype=float), math.nan)

    # -- derived -----------------------------------------------------------------------------
    @property
    def is_circle(self) -> bool:
        return self.points_m.shape[0] == 0

    @property
    def circumscribed_radius_m(self) -> float:
        """Distance (m) from the base origin to the farthest point of the footprint."""
        return self.radius_m

    @property
    def inscribed_radius_m(self) -> float:
        """Radius (m) of the largest origin-centred disc inside the footprint (0 when the
        origin is not strictly inside the polygon)."""
        if self.is_circle:
            return self.radius_m
        p = self.points_m
        o = np.zeros(2)
        if not _point_inside(o, p):
            return 0.0
        return min(_seg_point_distance(o, a, b) for a, b in zip(p, np.roll(p, -1, axis=0), strict=True))

    @property
    def area_m2(self) -> float:
        return math.pi * self.radius_m**2 if self.is_circle else polygon_area(self.points_m)

    @property
    def front_m(self) -> float:
        """Distance (m) from the origin to the footprint's boundary straight ahead (``+x``):
        the radius for a circle, the farthest crossing of the ``+x`` axis for a polygon.

        >>> round(jackal_footprint().front_m, 3)
        0.21
        """
        if self.is_circle:
            return self.radius_m
        best = 0.0
        p = self.points_m
        for (x1, y1), (x2, y2) in zip(p, np.roll(p, -1, axis=0), strict=True):
            if (y1 > 0.0) != (y2 > 0.0):
                x = x1 + (0.0 - y1) * (x2 - x1) / (y2 - y1)
                best = max(best, float(x))
            elif y1 == 0.0 and y2 == 0.0:
                best = max(best, float(x1), float(x2))
        return best

    def as_polygon(self, n: int = 16) -> NDArray[np.float64]:
        """Vertices ``(K, 2)`` (m, base frame, CCW): the polygon itself, or for a circle the
        regular ``n``-gon that circumscribes it (vertices at ``r / cos(pi / n)``), which
        contains the disc.

        >>> Footprint.circle(1.0).as_polygon(4).round(4).tolist()
        [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
        """
        if not self.is_circle:
            return np.array(self.points_m)
        if n < 3:
            raise ValueError(f"n must be >= 3, got {n}")
        a = (np.arange(n) + 0.5) * (2.0 * np.pi / n)
        R = self.radius_m / math.cos(math.pi / n)
        return np.stack([R * np.cos(a), R * np.sin(a)], axis=1)

    def at(self, pose: ArrayLike, n_circle: int = 32) -> NDArray[np.float64]:
        """World-frame vertices of :meth:`as_polygon` at ``pose``: ``(K, 2)`` for a pose
        ``(3,)``, ``(N, K, 2)`` for poses ``(N, 3)`` (``n_circle`` vertices for a circle)."""
        q = np.asarray(pose, dtype=float)
        single = q.ndim == 1
        q = np.atleast_2d(q)
        local = self.as_polygon(n_circle)
        c, s = np.cos(q[:, 2])[:, None], np.sin(q[:, 2])[:, None]
        out = np.empty((q.shape[0], local.shape[0], 2))
        out[:, :, 0] = q[:, 0:1] + c * local[None, :, 0] - s * local[None, :, 1]
        out[:, :, 1] = q[:, 1:2] + s * local[None, :, 0] + c * local[None, :, 1]
        return out[0] if single else out

    def to_dict(self) -> dict[str, object]:
        """JSON-able form (``{"radius_m": r}`` or ``{"footprint_m": [[x, y], ...]}``)."""
        if self.is_circle:
            return {"radius_m": self.radius_m}
        return {"footprint_m": self.points_m.tolist()}

    # -- value semantics ---------------------------------------------------------------------
    def _key(self) -> tuple[object, ...]:
        return (self.radius_m,) if self.is_circle else tuple(map(tuple, self.points_m.tolist()))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Footprint) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __reduce__(self) -> tuple[object, ...]:  # pickled through the constructor: read-only again
        return (Footprint, (np.array(self.points_m), self.radius_m))

    def __repr__(self) -> str:
        if self.is_circle:
            return f"Footprint.circle({self.radius_m!r})"
        return f"Footprint.polygon({self.points_m.tolist()!r})"


def footprint_problem(points: ArrayLike) -> str | None:
    """Why ``points`` ``(K, 2)`` is not a valid footprint polygon, or None when it is one:
    fewer than 3 points, non-finite values, zero area, or not simple (self-intersecting),
    the last by ``shapely`` (used at the file boundary only).

    >>> footprint_problem([[0, 0], [1, 1], [1, 0], [0, 1]])
    'is not a simple polygon (Self-intersection[0.5 0.5])'
    >>> footprint_problem([[0, 0], [1, 0], [0, 1]]) is None
    True
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        return f"must be a list of [x, y] points, got shape {p.shape}"
    if not np.all(np.isfinite(p)):
        return "points must be finite"
    if p.shape[0] >= 2 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    if p.shape[0] < 3:
        return f"needs at least 3 points, got {p.shape[0]}"
    if len({(float(x), float(y)) for x, y in p}) < p.shape[0]:
        return "has repeated vertices"
    if np.linalg.matrix_rank(p - p.mean(axis=0), tol=1e-12) < 2:
        return "has zero area (all points on one line)"
    import shapely
    from shapely.validation import explain_validity

    poly = shapely.Polygon(p)
    if not poly.is_valid:
        return f"is not a simple polygon ({explain_validity(poly)})"
    if not abs(polygon_area(p)) > 1e-12:
        return "has zero area"
    return None


#: Clearpath Jackal collision geometry (its URDF as Gazebo loads it), metres, base frame.
JACKAL_CHASSIS_SIZE_M = (0.420, 0.310)
JACKAL_WHEEL_RADIUS_M = 0.098
JACKAL_WHEEL_WIDTH_M = 0.040
JACKAL_WHEEL_X_M = 0.131
JACKAL_WHEEL_Y_M = 0.1878


def jackal_footprint() -> Footprint:
    """The Jackal's collision geometry projected to the ground: the chassis box 0.420 x 0.310 m
    centred on ``base_link`` and four wheel cylinders (radius 0.098 m, width 0.040 m) at
    ``x = +-0.131``, ``y = +-0.1878`` m, i.e. four 0.196 x 0.040 m rectangles.

    The wheels stand 12.8 mm off the chassis' sides (the axles); the polygon of the union
    bridges that gap (a 0.196 x 0.0128 m strip per wheel, inside the outline) so that it is
    one simple polygon: 20 vertices, 0.458 m x 0.416 m overall.

    >>> fp = jackal_footprint()
    >>> fp.points_m.shape, np.ptp(fp.points_m, axis=0).round(4).tolist()
    ((20, 2), [0.458, 0.4156])
    """
    hx, hy = JACKAL_CHASSIS_SIZE_M[0] / 2, JACKAL_CHASSIS_SIZE_M[1] / 2
    wx0, wx1 = JACKAL_WHEEL_X_M - JACKAL_WHEEL_RADIUS_M, JACKAL_WHEEL_X_M + JACKAL_WHEEL_RADIUS_M
    wy = JACKAL_WHEEL_Y_M + JACKAL_WHEEL_WIDTH_M / 2
    # the right side (y < 0) from the rear wheel to the front-right chassis corner, then its
    # mirror image from the front-left corner back to the rear wheel (counter-clockwise)
    right = [(-wx1, -wy), (-wx0, -wy), (-wx0, -hy), (wx0, -hy), (wx0, -wy), (wx1, -wy), (wx1, -hy), (hx, -hy)]
    left = [(x, -y) for x, y in reversed(right)]
    pts = right + left + [(-wx1, hy), (-hx, hy), (-hx, -hy), (-wx1, -hy)]
    return Footprint.polygon(np.round(np.asarray(pts, dtype=float), 12))
