"""The BARN worlds as scenario mappings (validated by :func:`ftnav.scenario.scenario_from_dict`).

Each world becomes a scenario with the cylinders as circles, the ``jackal`` robot preset (its
collision geometry as a 0.458 x 0.416 m polygon; the simulator's collision test is exact for it,
navigators that plan with a disc use its circumscribed radius, 0.309 m), a 270-degree 720-beam laser with 30 m range
reduced to 20 sectors, the challenge's start and goal, goal tolerance and time limit, and the
Jackal's top speed, 2.0 m/s (``jackal_control/config/control.yaml``: ``linear.x.max_velocity``
2.0 m/s; its acceleration limits are the preset's, see :data:`ftnav.robot.diffdrive.PRESETS`). See
:mod:`ftnav.experiments.barn_suite` for the suite and its score.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["barn_scenario_dict", "BARN_V_MAX_MPS"]

BARN_V_MAX_MPS = 2.0
"""The Jackal's top speed (m/s), the BARN scenarios' ``v_max_mps``."""


def barn_scenario_dict(index: int, data_dir: Any = None, navigator: str = "gap") -> dict[str, Any]:
    from ftnav.world.barn import BARN_VIEW_BOUNDS_M, barn_world

    bw = barn_world(index, data_dir)
    x, y, yaw = bw.rules.start_pose
    gx, gy = bw.rules.goal_xy_m
    return {
        "name": f"barn-{index:03d}",
        "description": f"BARN world {index} (cylinders, the Jackal's polygon footprint).",
        "robot": {"preset": "jackal"},
        "sensors": {"laser": {"fov_deg": 270, "n_beams": 720, "range_max_m": 30.0, "noise_std_m": 0.01,
                              "mount_x_m": 0.12, "n_sectors": 20}},
        "world": {"bounds": list(BARN_VIEW_BOUNDS_M),
                  "obstacles": [{"type": "circle", "center": [float(c[0]), float(c[1])], "radius": float(c[2])}
                                for c in bw.cylinders]},
        "start": {"x_m": x, "y_m": y, "theta_deg": math.degrees(yaw)},
        "goal": {"x_m": gx, "y_m": gy},
        "goal_tolerance_m": bw.rules.goal_tolerance_m,
        "time_limit_s": bw.rules.time_limit_s,
        "control_dt_s": 0.1,
        "physics_dt_s": 0.02,
        "v_max_mps": BARN_V_MAX_MPS,
        "navigator": {"name": navigator},
        "seed": 0,
    }
