"""Trajectory and velocity figures in the style of the paper's Fig. 9b-d."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.world.shapes import Circle, Polygon, Wall
from ftnav.world.world import World

__all__ = ["draw_world", "plot_trajectory", "plot_velocities", "save_run_figures"]


def draw_world(ax: Any, world: World, t_s: float = 0.0, color: str = "0.25", dynamic_all: bool = True) -> list[Any]:
    """Draw the obstacles (static dark grey, dynamic orange) and a raster world; returns artists."""
    from matplotlib.patches import Circle as CircleP
    from matplotlib.patches import Polygon as PolygonP

    arts: list[Any] = []
    if world.raster is not None:
        g = world.raster
        x0, x1, y0, y1 = g.extent_m
        arts.append(ax.imshow(np.asarray(g.data, dtype=float), origin="lower", extent=(x0, x1, y0, y1),
                              cmap="Greys", vmin=0, vmax=1.5, interpolation="nearest"))

    def one(sh: Any, c: str, alpha: float) -> None:
        if isinstance(sh, Circle):
            arts.append(ax.add_patch(CircleP(sh.center_m, sh.radius_m, color=c, alpha=alpha)))
        elif isinstance(sh, Polygon):
            arts.append(ax.add_patch(PolygonP(sh.array, closed=True, color=c, alpha=alpha)))
        elif isinstance(sh, Wall):
            arts.extend(ax.plot([sh.start_m[0], sh.end_m[0]], [sh.start_m[1], sh.end_m[1]], color=c, lw=2))

    for sh in world.obstacles:
        one(sh, color, 0.9)
    for d in world.dynamic:
        if dynamic_all or d.active(t_s):
            one(d.shape_at(max(t_s, d.appear_s)), "tab:orange", 0.6)
    return arts


def view_extent(scenario: Any, xy: NDArray[np.float64] | None = None, margin_m: float = 0.5
                ) -> tuple[float, float, float, float] | None:
    """``(x0, x1, y0, y1)`` (m) worth showing of a scenario: its bounds, cropped on a raster
    world to the free region the robot starts in (a ROS map's arena, not the whole map's unknown
    surroundings), grown to include ``xy`` ``(N, 2)`` (the trajectory), start and goal, plus
    ``margin_m``; None when nothing bounds the world."""
    w = scenario.world
    pts = [np.asarray(scenario.start_pose[:2], dtype=float)[None, :], np.asarray(scenario.waypoints_xy_m, float)]
    if xy is not None and len(xy):
        pts.append(np.asarray(xy, dtype=float)[:, :2])
    p = np.concatenate(pts)
    box = [float(p[:, 0].min()), float(p[:, 0].max()), float(p[:, 1].min()), float(p[:, 1].max())]
    bounds = w.bounds_m
    if w.raster is not None:
        from scipy import ndimage

        g = w.raster
        free = ~np.asarray(g.data, dtype=bool)
        lab, _ = ndimage.label(free)
        x0, x1, y0, y1 = g.extent_m
        ix = int((scenario.start_pose[0] - x0) / g.resolution_m)
        iy = int((scenario.start_pose[1] - y0) / g.resolution_m)
        if 0 <= iy < lab.shape[0] and 0 <= ix < lab.shape[1] and lab[iy, ix] > 0:
            rows, cols = np.nonzero(lab == lab[iy, ix])
            res = g.resolution_m
            box = [min(box[0], x0 + cols.min() * res), max(box[1], x0 + (cols.max() + 1) * res),
                   min(box[2], y0 + rows.min() * res), max(box[3], y0 + (rows.max() + 1) * res)]
            bounds = None  # the arena replaces the map's full extent
    if bounds is not None:
        bx0, bx1, by0, by1 = bounds  # grown, side by side, only where something lies outside
        return (bx0 if box[0] >= bx0 else box[0] - margin_m, bx1 if box[1] <= bx1 else box[1] + margin_m,
                by0 if box[2] >= by0 else box[2] - margin_m, by1 if box[3] <= by1 else box[3] + margin_m)
    if w.raster is None and xy is None:
        return None
    return (box[0] - margin_m, box[1] + margin_m, box[2] - margin_m, box[3] + margin_m)


def plot_trajectory(ax: Any, result: Any, footprint_every: int = 1, title: str | None = None) -> list[Any]:
    """Paper Fig. 9b: the area the robot occupied at each control step (red circles, or its
    footprint polygons), the
    reference-point trajectory (blue), obstacles, start and goal."""
    from matplotlib.patches import Circle as CircleP

    sc = result.scenario
    log = result.log
    xy = log["pose_true"][:, :2]
    arts = draw_world(ax, sc.world, float(log["t_s"][-1]))
    r = sc.robot.radius_m
    fp = sc.robot.footprint
    if fp is not None and not fp.is_circle:  # the polygon at each pose
        from matplotlib.patches import Polygon as PolygonP

        for poly in fp.at(log["pose_true"][:: max(1, footprint_every), :3]):
            arts.append(ax.add_patch(PolygonP(poly, closed=True, fill=False, ec="tab:red", lw=0.5, alpha=0.5)))
    else:
        for p in xy[:: max(1, footprint_every)]:
            arts.append(ax.add_patch(CircleP(p, r, fill=False, ec="tab:red", lw=0.5, alpha=0.5)))
    arts.extend(ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1.5, label="trajectory"))
    if "pose_est" in log:
        est = log["pose_est"][:, :2]
        arts.extend(ax.plot(est[:, 0], est[:, 1], "--", color="tab:cyan", lw=0.8, label="estimate"))
    arts.extend(ax.plot(*sc.start_pose[:2], "ks", label="start"))
    g = sc.goal_xy_m
    arts.extend(ax.plot(g[0], g[1], "g*", ms=14, label="goal"))
    view = view_extent(sc, xy)
    if view is not None:
        ax.set_xlim(view[0], view[1])
        ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{sc.name}: {result.navigator_name}, {result.outcome}")
    ax.legend(loc="best", fontsize=7)
    return arts


def plot_velocities(axes: Any, result: Any) -> list[Any]:
    """Paper Fig. 9c-d: robot velocities (v, w) and wheel commands (vL, vR) over time.

    ``axes`` is a pair of Axes."""
    log = result.log
    t = log["t_s"]
    a0, a1 = axes
    arts = []
    arts += a0.step(t, log["cmd_v_mps"], where="post", label="v (m/s)")
    arts += a0.step(t, log["cmd_w_radps"], where="post", label="w (rad/s)")
    a0.set_ylabel("velocity")
    a0.legend(fontsize=7)
    a0.grid(alpha=0.3)
    arts += a1.step(t, log["wheel_sent_mps"][:, 0], where="post", label="vL command (m/s)")
    arts += a1.step(t, log["wheel_sent_mps"][:, 1], where="post", label="vR command (m/s)")
    arts += a1.plot(t, log["wheel_actual_mps"][:, 0], ":", label="vL actual")
    arts += a1.plot(t, log["wheel_actual_mps"][:, 1], ":", label="vR actual")
    a1.set_xlabel("time (s)")
    a1.set_ylabel("wheel speed (m/s)")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    return arts


def save_run_figures(result: Any, out_dir: str | Path, footprint_every: int | None = None) -> list[Path]:
    """Write ``trajectory.png`` and ``velocities.png`` into ``out_dir``; returns the paths."""
    from ftnav.viz import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n = result.log.n_steps
    every = footprint_every or max(1, n // 150)
    fig, ax = plt.subplots(figsize=(6, 6))
    plot_trajectory(ax, result, every)
    p1 = out / "trajectory.png"
    fig.savefig(p1, dpi=120, bbox_inches="tight")
    plt.close(fig)
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    plot_velocities(axes, result)
    p2 = out / "velocities.png"
    fig.savefig(p2, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return [p1, p2]
