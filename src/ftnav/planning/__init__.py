"""ftnav.planning: costmaps (boolean and Nav2 layers), optimal grid search (A*, jump point
search, cost-aware A*), exact footprint checks and SE(2) hybrid-A*."""

from ftnav.planning.astar import (
    PlanResult,
    astar,
    astar_on_costmap,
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
from ftnav.planning.footprint_check import (
    footprint_cells,
    footprint_cost,
    poses_cost,
    trajectory_collides,
    trajectory_first_collision,
)
from ftnav.planning.hybrid_astar import HybridAStarConfig, SE2Plan, plan_se2, plan_se2_result
from ftnav.planning.layers import (
    InflationLayerConfig,
    circumscribed_cost,
    footprint_radii,
    inflation_costs,
    inflation_layer,
)

__all__ = [
    "PlanResult",
    "astar",
    "astar_on_costmap",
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
    "footprint_cells",
    "footprint_cost",
    "poses_cost",
    "trajectory_collides",
    "trajectory_first_collision",
    "HybridAStarConfig",
    "SE2Plan",
    "plan_se2",
    "plan_se2_result",
    "InflationLayerConfig",
    "circumscribed_cost",
    "footprint_radii",
    "inflation_costs",
    "inflation_layer",
]
