"""Costmap layers as Nav2 has them: ``uint8`` costs with lethal, inscribed and decaying bands.

Cost values (Nav2's ``nav2_costmap_2d/cost_values.hpp``):

=====================  =====  ===========================================================
name                   value  meaning
=====================  =====  ===========================================================
``FREE``               0      no obstacle within ``inflation_radius``
``INSCRIBED``          253    an obstacle lies within the inscribed radius: the robot
                              collides there whatever its heading
``LETHAL``             254    the cell is an obstacle
``NO_INFORMATION``     255    unknown (only when an ``unknown`` mask is given)
=====================  =====  ===========================================================

The inflation layer (Nav2 ``InflationLayer::computeCost``, distances between cell centres)::

    d == 0                         -> 254
    0 < d <= inscribed_radius      -> 253
    inscribed < d <= inflation_r   -> floor(252 * exp(-cost_scaling_factor * (d - inscribed)))
    d > inflation_radius           -> 0

Distances are exact Euclidean distances between cell centres (the existing
:func:`ftnav.planning.costmap.distance_to_obstacles`). The cost at the footprint's
circumscribed radius is Nav2's "possible collision" threshold (:func:`circumscribed_cost`):
a pose whose centre cell costs less cannot have an obstacle inside its circumscribed circle,
so only poses at or above it need the exact footprint check
(:mod:`ftnav.planning.footprint_check`).

Differences from Nav2, on purpose: Nav2 inflates out to ``ceil(inflation_radius / resolution)``
cells (its ``cellDistance`` rounds up); here the cut is at ``inflation_radius`` itself (with
the relative ``1e-9`` slack of :mod:`ftnav.planning.costmap`), so the layer does not depend on
how the radius divides the resolution. Unknown cells stay 255 unless the inflation gives them
``>= INSCRIBED`` (Nav2's default ``inflate_unknown: false``); unknown cells are not obstacle
sources (``inflate_around_unknown: false``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ftnav.planning.costmap import _EPS, distance_to_obstacles

__all__ = [
    "FREE",
    "INSCRIBED",
    "LETHAL",
    "NO_INFORMATION",
    "MAX_NON_OBSTACLE",
    "InflationLayerConfig",
    "compute_cost",
    "inflation_costs",
    "footprint_radii",
    "circumscribed_cost",
    "inflation_layer",
]

FREE = 0
MAX_NON_OBSTACLE = 252
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255


@dataclass(frozen=True, slots=True)
class InflationLayerConfig:
    """Nav2 inflation layer parameters (defaults as in Nav2's documentation).

    Attributes
    ----------
    inflation_radius_m : float
        Radius (m) around lethal cells that gets a non-zero cost (Nav2 default 0.55).
    cost_scaling_factor : float
        Exponential decay rate (1/m) of the cost beyond the inscribed radius (Nav2 default 10.0).
    """

    inflation_radius_m: float = 0.55
    cost_scaling_factor: float = 10.0

    def __post_init__(self) -> None:
        for name in ("inflation_radius_m", "cost_scaling_factor"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"InflationLayerConfig.{name} must be finite and >= 0, got {v!r}")


def compute_cost(distance_m: float, inscribed_radius_m: float, cost_scaling_factor: float) -> int:
    """Nav2's ``computeCost`` for one distance (m) between cell centres, without the radius cut.

    >>> compute_cost(0.0, 0.2, 10.0), compute_cost(0.2, 0.2, 10.0), compute_cost(0.3, 0.2, 10.0)
    (254, 253, 92)
    """
    if distance_m == 0:
        return LETHAL
    if distance_m <= inscribed_radius_m:
        return INSCRIBED
    return int(MAX_NON_OBSTACLE * math.exp(-cost_scaling_factor * (distance_m - inscribed_radius_m)))


def _check_radii(resolution_m: float, inscribed_radius_m: float, inflation_radius_m: float,
                 cost_scaling_factor: float) -> None:
    for name, v in (("resolution_m", resolution_m), ("inscribed_radius_m", inscribed_radius_m),
                    ("inflation_radius_m", inflation_radius_m),
                    ("cost_scaling_factor", cost_scaling_factor)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be finite and >= 0, got {v}")
    if resolution_m <= 0:
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")


def inflation_costs(
    lethal: ArrayLike,
    resolution_m: float,
    inscribed_radius_m: float,
    inflation_radius_m: float,
    cost_scaling_factor: float,
    unknown: ArrayLike | None = None,
) -> NDArray[np.uint8]:
    """Nav2 inflation layer of a lethal mask.

    Parameters
    ----------
    lethal : (H, W) bool
        True = obstacle cell (cost 254), indexed ``[iy, ix]``.
    resolution_m : float
        Cell side (m).
    inscribed_radius_m : float
        Footprint's inscribed radius (m): cells within it of an obstacle cost 253.
    inflation_radius_m : float
        Cells farther than this (m) from every obstacle cost 0.
    cost_scaling_factor : float
        Decay rate (1/m).
    unknown : (H, W) bool, optional
        Unknown cells: 255 unless inflation gives them ``>= 253``; never obstacle sources.

    Returns
    -------
    (H, W) uint8

    Examples
    --------
    >>> occ = np.zeros((1, 6), bool); occ[0, 0] = True
    >>> inflation_costs(occ, 0.1, 0.15, 0.45, 10.0).tolist()
    [[254, 253, 152, 56, 20, 0]]
    """
    occ = np.asarray(lethal)
    if occ.ndim != 2 or occ.dtype != np.bool_:
        raise ValueError(f"lethal must be a 2-D bool array, got {occ.dtype} shape {occ.shape}")
    _check_radii(resolution_m, inscribed_radius_m, inflation_radius_m, cost_scaling_factor)
    reach = max(inflation_radius_m, inscribed_radius_m)
    d = distance_to_obstacles(occ, resolution_m, reach)  # inf beyond reach
    with np.errstate(over="ignore", invalid="ignore"):
        decay = MAX_NON_OBSTACLE * np.exp(-cost_scaling_factor * (d - inscribed_radius_m))
    out = np.zeros(occ.shape, dtype=np.uint8)
    band = np.isfinite(d) & (d <= inflation_radius_m * (1 + _EPS))
    out[band] = np.floor(decay[band]).astype(np.uint8)
    out[np.isfinite(d) & (d <= inscribed_radius_m * (1 + _EPS))] = INSCRIBED
    out[occ] = LETHAL
    if unknown is not None:
        unk = np.asarray(unknown, dtype=bool)
        if unk.shape != occ.shape:
            raise ValueError(f"unknown shape {unk.shape} != lethal shape {occ.shape}")
        out[unk & ~occ & (out < INSCRIBED)] = NO_INFORMATION
    return out


def inflation_costs_reference(
    lethal: ArrayLike,
    resolution_m: float,
    inscribed_radius_m: float,
    inflation_radius_m: float,
    cost_scaling_factor: float,
) -> NDArray[np.uint8]:
    """Brute-force :func:`inflation_costs` (no unknown mask): every cell against every obstacle
    through :func:`compute_cost`; for tests.

    >>> occ = np.zeros((1, 3), bool); occ[0, 2] = True
    >>> inflation_costs_reference(occ, 0.1, 0.15, 0.45, 10.0).tolist()
    [[152, 253, 254]]
    """
    occ = np.asarray(lethal, dtype=bool)
    H, W = occ.shape
    obs = np.argwhere(occ)
    out = np.zeros((H, W), dtype=np.uint8)
    if len(obs) == 0:
        return out
    for iy in range(H):
        for ix in range(W):
            d = float(np.min(np.hypot(obs[:, 0] - iy, obs[:, 1] - ix))) * resolution_m
            if d > max(inflation_radius_m, inscribed_radius_m) * (1 + _EPS):
                continue
            if 0 < d <= inscribed_radius_m * (1 + _EPS):
                out[iy, ix] = INSCRIBED
            else:
                out[iy, ix] = compute_cost(d, inscribed_radius_m, cost_scaling_factor)
    return out


def footprint_radii(footprint_xy: ArrayLike) -> tuple[float, float]:
    """``(inscribed_m, circumscribed_m)`` of a polygon footprint ``(K, 2)`` (m, base frame).

    As Nav2's ``calculateMinAndMaxDistances``: the inscribed radius is the smallest distance
    from the origin to an edge, the circumscribed radius the largest distance to a vertex.

    >>> footprint_radii([[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]])
    (0.1, 0.223606797749979)
    """
    p = np.asarray(footprint_xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ValueError(f"footprint must be (K >= 3, 2), got shape {p.shape}")
    q = np.roll(p, -1, axis=0)
    e = q - p
    L2 = np.einsum("ij,ij->i", e, e)
    t = np.clip(np.einsum("ij,ij->i", -p, e) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    closest = p + t[:, None] * e
    inscribed = float(np.min(np.hypot(closest[:, 0], closest[:, 1])))
    circumscribed = float(np.max(np.hypot(p[:, 0], p[:, 1])))
    return inscribed, circumscribed


def circumscribed_cost(
    circumscribed_radius_m: float, inscribed_radius_m: float, cost_scaling_factor: float
) -> int:
    """Cost at the circumscribed radius: Nav2's "possible collision" threshold.

    >>> circumscribed_cost(0.3, 0.2, 10.0)
    92
    """
    return compute_cost(circumscribed_radius_m, inscribed_radius_m, cost_scaling_factor)


def inflation_layer(
    lethal: ArrayLike,
    resolution_m: float,
    footprint_xy: ArrayLike,
    config: InflationLayerConfig | None = None,
    unknown: ArrayLike | None = None,
) -> NDArray[np.uint8]:
    """:func:`inflation_costs` with the inscribed radius taken from a footprint ``(K, 2)`` (m).

    >>> occ = np.zeros((1, 4), bool); occ[0, 0] = True
    >>> fp = [[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]]
    >>> inflation_layer(occ, 0.1, fp, InflationLayerConfig(0.3, 10.0)).tolist()
    [[254, 253, 92, 34]]
    """
    cfg = config or InflationLayerConfig()
    inscribed, _ = footprint_radii(footprint_xy)
    return inflation_costs(
        lethal, resolution_m, inscribed, cfg.inflation_radius_m, cfg.cost_scaling_factor, unknown
    )
