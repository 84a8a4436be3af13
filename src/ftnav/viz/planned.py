"""Figures of the planned navigator (thesis figs. 4.2, 4.3, 5.1, 5.7): the map as the robot
built it (0 black occupied / 100 grey unknown / 255 white free) with the inflated buffer, the
planned paths over time (one colour per plan), and the true and estimated trajectories.

Everything is read from a run log (``maps``/``maps_t_s`` and ``map_grid``, ``plans_t_s`` and
``plans/<i>``, ``pose_true``, ``tel/nav/pose_est_nav`` or ``pose_est``); nothing is recomputed
but the inflation of the drawn map.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.world.grid import Grid

__all__ = [
    "plot_robot_map",
    "plot_plans",
    "plot_trajectories",
    "plot_pose_error",
    "map_snapshots",
    "plan_list",
    "save_planned_figures",
]


def map_snapshots(log: Any) -> list[tuple[float, Grid]]:
    """The navigator's map snapshots ``[(t_s, Grid int8)]`` stored in a run log (may be empty)."""
    a = log.arrays if hasattr(log, "arrays") else log
    meta = getattr(log, "metadata", {}) or {}
    if "maps" not in a or "map_grid" not in meta:
        return []
    g = meta["map_grid"]
    return [(float(t), Grid(np.asarray(m, dtype=np.int8), float(g["resolution_m"]),
                            (float(g["origin_xy_m"][0]), float(g["origin_xy_m"][1]))))
            for t, m in zip(a["maps_t_s"], a["maps"], strict=True)]


def plan_list(log: Any) -> list[tuple[float, NDArray[np.float64]]]:
    """The plans ``[(t_s, way points (N, 2))]`` stored in a run log, in order."""
    a = log.arrays if hasattr(log, "arrays") else log
    if "plans_t_s" not in a:
        return []
    return [(float(t), np.asarray(a[f"plans/{i}"], dtype=float))
            for i, t in enumerate(np.asarray(a["plans_t_s"]).reshape(-1))]


def plot_robot_map(ax: Any, grid: Grid, inflation_radius_m: float = 0.0,
                   buffer_color: tuple[float, float, float, float] = (0.85, 0.2, 0.2, 0.35)
                   ) -> list[Any]:
    """Draw a ROS ``int8`` map as the thesis' picture, and the cells the inflation by
    ``inflation_radius_m`` adds around the occupied ones as a translucent overlay."""
    d = np.asarray(grid.data)
    img = np.where(d >= 65, 0, np.where(d < 0, 100, 255)).astype(float)
    ext = grid.extent_m
    arts = [ax.imshow(img, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=255,
                      interpolation="nearest")]
    if inflation_radius_m > 0:
        from ftnav.planning.costmap import inflate

        occ = d >= 65
        g = Grid(occ, grid.resolution_m, grid.origin_xy_m)
        buf = inflate(g, inflation_radius_m).data & ~occ
        rgba = np.zeros(d.shape + (4,))
        rgba[buf] = buffer_color
        arts.append(ax.imshow(rgba, origin="lower", extent=ext, interpolation="nearest"))
    return arts


def plot_plans(ax: Any, plans: list[tuple[float, NDArray[np.float64]]], cmap: str = "plasma",
               lw: float = 1.4, n_total: int | None = None) -> list[Any]:
    """Each plan's way points as a polyline, coloured by its order (first dark, last light);
    ``n_total`` fixes the colour scale when only the first plans of a longer list are drawn."""
    import matplotlib

    cm = matplotlib.colormaps[cmap]
    arts: list[Any] = []
    n = max(len(plans), n_total or 0)
    for i, (t, wp) in enumerate(plans):
        c = cm(0.0 if n == 1 else i / (n - 1) * 0.85)
        label = f"plan {i} (t={t:.1f} s)" if i == 0 else f"replan {i} (t={t:.1f} s)"
        arts.extend(ax.plot(wp[:, 0], wp[:, 1], "o-", color=c, lw=lw, ms=3, label=label))
    return arts


def plot_trajectories(ax: Any, log: Any) -> list[Any]:
    """True (solid) and estimated (dashed) trajectories."""
    a = log.arrays if hasattr(log, "arrays") else log
    arts = list(ax.plot(a["pose_true"][:, 0], a["pose_true"][:, 1], "-", color="tab:blue",
                        lw=1.5, label="true trajectory"))
    key = "tel/nav/pose_est_nav" if "tel/nav/pose_est_nav" in a else "pose_est"
    if key in a:
        e = np.asarray(a[key], dtype=float)
        arts.extend(ax.plot(e[:, 0], e[:, 1], "--", color="tab:orange", lw=1.0,
                            label="estimate" + (" (navigator)" if key != "pose_est" else "")))
    return arts


def plot_pose_error(ax: Any, log: Any) -> list[Any]:
    """Position error of the estimate against the truth over time."""
    from ftnav.perception.pose_error import ESTIMATE_KEYS, pose_error_series

    a = log.arrays if hasattr(log, "arrays") else log
    key = next((k for k in ESTIMATE_KEYS if k in a), None)
    if key is None:
        return []
    pos, _ = pose_error_series(a["pose_true"], a[key])
    t = np.asarray(a["t_s"], dtype=float)[: len(pos)]
    arts = list(ax.plot(t, pos * 100.0, color="tab:red", lw=1.0))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position error (cm)")
    ax.grid(alpha=0.3)
    return arts


def _inflation_radius(result: Any) -> float:
    from ftnav.control.planned import PlannedConfig

    params = dict(result.scenario.model.navigator.params or {})
    buffer = float(params.get("buffer_m", PlannedConfig().buffer_m))
    return float(result.scenario.robot.radius_m) + buffer


def save_planned_figures(result: Any, out_dir: str | Path) -> list[Path]:
    """Write ``planned_map.png`` (the final map with buffer, every plan and both
    trajectories), ``planned_plans.png`` (one panel per plan on the map of that moment) and
    ``planned_pose_error.png`` into ``out_dir``; returns the paths written."""
    from ftnav.viz import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    from ftnav.viz.trajectory import draw_world

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    log = result.log
    sc = result.scenario
    maps = map_snapshots(log)
    plans = plan_list(log)
    radius = _inflation_radius(result)
    bounds = sc.world.bounds_m
    paths: list[Path] = []

    def frame(ax: Any, title: str) -> None:
        if bounds is not None:
            ax.set_xlim(bounds[0] - 0.2, bounds[1] + 0.2)
            ax.set_ylim(bounds[2] - 0.2, bounds[3] + 0.2)
        ax.plot(*sc.start_pose[:2], "ks", ms=6, label="start")
        ax.plot(*sc.goal_xy_m, "g*", ms=13, label="goal")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(title, fontsize=9)

    fig, ax = plt.subplots(figsize=(7, 6))
    if maps:
        plot_robot_map(ax, maps[-1][1], radius)
    else:
        draw_world(ax, sc.world, float(log["t_s"][-1]))
    plot_plans(ax, plans)
    plot_trajectories(ax, log)
    frame(ax, f"{sc.name}: map built by the robot (t={maps[-1][0]:.0f} s), "
              f"{len(plans)} plan(s), {result.outcome}" if maps else f"{sc.name}: {result.outcome}")
    ax.legend(loc="upper left", fontsize=6)
    p = out / "planned_map.png"
    fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    paths.append(p)

    if plans:
        n = min(len(plans), 6)
        idx = np.unique(np.round(np.linspace(0, len(plans) - 1, n)).astype(int))
        fig, axes = plt.subplots(1, len(idx), figsize=(4.2 * len(idx), 4), squeeze=False)
        true_xy = np.asarray(log["pose_true"])[:, :2]
        t_log = np.asarray(log["t_s"], dtype=float)
        for ax, i in zip(axes[0], idx, strict=True):
            t, _ = plans[i]
            snap = [m for m in maps if m[0] <= t + 1e-9]
            if snap:
                plot_robot_map(ax, snap[-1][1], radius)
            plot_plans(ax, plans[: i + 1], n_total=len(plans))
            k = int(np.searchsorted(t_log, t, side="right"))
            ax.plot(true_xy[:k, 0], true_xy[:k, 1], "-", color="tab:blue", lw=1.2)
            frame(ax, f"{'plan' if i == 0 else 'replan'} {i} at t={t:.1f} s")
        p = out / "planned_plans.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)

    fig, ax = plt.subplots(figsize=(7, 2.6))
    plot_pose_error(ax, log)
    ax.set_title(f"{sc.name}: localization error", fontsize=9)
    p = out / "planned_pose_error.png"
    fig.savefig(p, dpi=120, bbox_inches="tight")
    plt.close(fig)
    paths.append(p)
    return paths
