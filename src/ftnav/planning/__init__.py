"""ftnav.planning: costmaps and optimal grid search (A*, jump point search)."""

from ftnav.planning.astar import (
    PlanResult,
    astar,
    astar_reference,
    line_of_sight,
    octile_distance,
    path_cost,
    plan_path,
    prune_line_of_sight,
    snap_to_free,
)
from ftnav.planning.costmap import (
    CostmapConfig,
    binarize,
    build_costmap,
    distance_to_obstacles,
    inflate,
    inflation_cost,
)

__all__ = [
    "PlanResult",
    "astar",
    "astar_reference",
    "line_of_sight",
    "octile_distance",
    "path_cost",
    "plan_path",
    "prune_line_of_sight",
    "snap_to_free",
    "CostmapConfig",
    "binarize",
    "build_costmap",
    "distance_to_obstacles",
    "inflate",
    "inflation_cost",
]
