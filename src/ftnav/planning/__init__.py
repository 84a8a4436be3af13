"""ftnav.planning: costmaps (boolean and Nav2 layers), optimal grid search (A*, jump point
search, cost-aware A*), exact footprint checks and SE(2) hybrid-A*."""

from ftnav.planning.astar import (
    PlanResult,
    astar,
    astar_on_costmap,
    astar_reference,
    cost_to_go,
    costmap_cell_cost,
    line_of_sight,
    octile_distance,
    path_cost,
    plan_path,
    plan_path_on_costmap,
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
    "astar_on_costmap",
    "astar_reference",
    "cost_to_go",
    "costmap_cell_cost",
    "line_of_sight",
    "octile_distance",
    "path_cost",
    "plan_path",
    "plan_path_on_costmap",
    "prune_line_of_sight",
    "snap_to_free",
    "CostmapConfig",
    "binarize",
    "build_costmap",
    "distance_to_obstacles",
    "inflate",
    "inflation_cost",
]
