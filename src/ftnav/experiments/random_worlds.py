"""Seeded random cluttered worlds, the suite that complements hand-made scenarios.

``random_world(seed, density)`` places circles and rotated rectangles in a walled
``size_m x size_m`` room until ``density`` of the free area is covered, keeping a clear disc
around the start and the goal, with optional dynamic obstacles that cross the straight line
from start to goal. Everything is drawn from ``numpy.random.default_rng(seed)``: the same seed
gives the same world.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["random_world_dict"]


def random_world_dict(
    seed: int,
    density: float = 0.1,
    dynamic: int = 0,
    size_m: float = 6.0,
    robot: str = "paper",
    navigator: str = "gap",
    v_max_mps: float = 0.2,
    control_dt_s: float = 0.1,
    time_limit_s: float = 150.0,
    clear_radius_m: float = 0.6,
    min_gap_m: float = 0.45,
) -> dict[str, Any]:
    """A scenario mapping (validated later by :func:`ftnav.scenario.scenario_from_dict`).

    Start at ``(0.5, size/2)`` facing +x, goal at ``(size - 0.5, size/2 + u)`` with ``u``
    random in ``[-size/4, size/4]``. Obstacles keep at least ``min_gap_m`` between each other
    so that most worlds are solvable (not all: that is measured, not assumed).

    >>> d = random_world_dict(3, 0.1)
    >>> d["name"], len(d["world"]["obstacles"]) > 0
    ('random-s3-d0.10', True)
    """
    if not 0.0 <= density < 0.6:
        raise ValueError(f"density must be in [0, 0.6), got {density}")
    rng = np.random.default_rng(seed)
    start = np.array([0.5, size_m / 2])
    goal = np.array([size_m - 0.5, size_m / 2 + rng.uniform(-size_m / 4, size_m / 4)])
    area = size_m * size_m
    covered = 0.0
    obstacles: list[dict[str, Any]] = []
    placed: list[tuple[float, float, float]] = []  # bounding circles
    tries = 0
    while covered < density * area and tries < 5000:
        tries += 1
        c = rng.uniform(0.3, size_m - 0.3, 2)
        if rng.random() < 0.5:
            r = float(rng.uniform(0.1, 0.35))
            bound = r
            shape = {"type": "circle", "center": [float(c[0]), float(c[1])], "radius": r}
            a = math.pi * r * r
        else:
            lx, ly = rng.uniform(0.15, 0.8), rng.uniform(0.1, 0.4)
            bound = 0.5 * math.hypot(lx, ly)
            shape = {
                "type": "rect",
                "center": [float(c[0]), float(c[1])],
                "size": [float(lx), float(ly)],
                "yaw_deg": float(rng.uniform(-90, 90)),
            }
            a = lx * ly
        if np.hypot(*(c - start)) < clear_radius_m + bound or np.hypot(*(c - goal)) < clear_radius_m + bound:
            continue
        if any(math.hypot(c[0] - x, c[1] - y) < bound + rb + min_gap_m for x, y, rb in placed):
            continue
        placed.append((float(c[0]), float(c[1]), bound))
        obstacles.append(shape)
        covered += a
    dyn = []
    for i in range(dynamic):
        f = rng.uniform(0.3, 0.7)
        p = start + f * (goal - start)
        n = np.array([-(goal - start)[1], (goal - start)[0]])
        n /= np.linalg.norm(n)
        a0, a1 = p + 1.5 * n, p - 1.5 * n
        dyn.append(
            {
                "shape": {"type": "circle", "center": [float(a0[0]), float(a0[1])], "radius": 0.15},
                "appear_s": float(rng.uniform(2.0, 10.0)),
                "path": [[float(a0[0]), float(a0[1])], [float(a1[0]), float(a1[1])]],
                "speed_mps": float(rng.uniform(0.05, 0.15)),
                "loop": True,
                "_i": i,
            }
        )
        dyn[-1].pop("_i")
    return {
        "name": f"random-s{seed}-d{density:.2f}" + (f"-dyn{dynamic}" if dynamic else ""),
        "description": f"Seeded random world: seed {seed}, density {density:.2f}, {dynamic} dynamic obstacles.",
        "robot": {"preset": robot},
        "world": {"bounds": [0.0, size_m, 0.0, size_m], "walls_around": True, "obstacles": obstacles},
        "dynamic_obstacles": dyn,
        "start": {"x_m": float(start[0]), "y_m": float(start[1]), "theta_deg": 0.0},
        "goal": {"x_m": float(goal[0]), "y_m": float(goal[1])},
        "goal_tolerance_m": 0.15,
        "time_limit_s": time_limit_s,
        "control_dt_s": control_dt_s,
        "physics_dt_s": 0.02 if control_dt_s >= 0.02 else control_dt_s,
        "v_max_mps": v_max_mps,
        "navigator": {"name": navigator},
        "seed": seed,
    }
