"""The paper's section-3 figures: trajectories with footprints (Fig. 9b-12b), velocities and
control (Fig. 9c-d), and the Fig. 8c-e snapshot panel.

The snapshot is drawn from a run log's navigator telemetry only (``tel/nav/sector_d_m``,
``sector_bearing_rad``, ``sector_valid``, ``L_m``, ``occupied``, ``gamma_ref_rad``,
``gamma_desired_rad``); nothing is recomputed here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.viz.trajectory import plot_trajectory, plot_velocities

__all__ = [
    "snapshot_index",
    "snapshot_points",
    "plot_snapshot",
    "save_paper_figures",
    "SNAPSHOT_TIMES_S",
]

SNAPSHOT_TIMES_S = (8.0, 29.0, 51.0)
"""The paper's Fig. 8c-e samples (s)."""


def snapshot_index(log: Any, t_s: float) -> int:
    """Index of the control step of ``log`` nearest to time ``t_s`` (s) that has telemetry."""
    t = np.asarray(log["t_s"], dtype=float)
    d = log.telemetry("nav", "sector_d_m")
    ok = np.ones(t.shape[0], bool) if d is None else np.isfinite(np.asarray(d, float)).any(axis=1)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        raise ValueError("the log has no navigator sector telemetry")
    return int(idx[np.argmin(np.abs(t[idx] - t_s))])


def snapshot_points(log: Any, k: int, view_m: float = 0.5) -> NDArray[np.float64]:
    """Obstacle points ``(m, 2)`` (m, robot reference frame: x forward, y left) seen at step
    ``k``: valid sector readings within ``view_m`` of the laser, placed at the laser's mount.

    Built from ``tel/nav/sector_d_m``, ``sector_bearing_rad`` and ``sector_valid``.
    """
    d = np.asarray(log.telemetry("nav", "sector_d_m")[k], dtype=float)
    b = np.asarray(log.telemetry("nav", "sector_bearing_rad")[k], dtype=float)
    v = log.telemetry("nav", "sector_valid")
    valid = np.isfinite(d) if v is None else (np.asarray(v[k]) > 0.5) & np.isfinite(d)
    mount = float((log.metadata.get("laser") or {}).get("mount_x_m", 0.0))
    sel = valid & (d <= view_m)
    return np.column_stack([mount + d[sel] * np.cos(b[sel]), d[sel] * np.sin(b[sel])])


def plot_snapshot(
    ax_xy: Any, ax_polar: Any, log: Any, k: int, view_m: float = 0.5, contour_gap_m: float = 0.25
) -> list[Any]:
    """Fig. 8c-e at step ``k``: obstacle points (black dots) with an approximate contour
    (yellow line joining neighbouring points closer than ``contour_gap_m``) and the robot disc
    in the robot frame on ``ax_xy``; on the polar ``ax_polar`` the sectors as bars of length
    ``min(L_i, 1 m)``, green free / grey occupied, ``gamma_ref`` as a solid red line and
    ``gamma_desired`` as a dashed green line."""
    from matplotlib.patches import Circle as CircleP

    arts: list[Any] = []
    pts = snapshot_points(log, k, view_m)
    radius = float(log.metadata.get("robot", {}).get("radius_m", 0.175))
    arts.append(ax_xy.add_patch(CircleP((0.0, 0.0), radius, fill=False, ec="tab:red")))
    arts.extend(ax_xy.plot([0, radius], [0, 0], "-", color="tab:red", lw=1))
    if pts.shape[0]:
        order = np.argsort(np.arctan2(pts[:, 1], pts[:, 0]))
        p = pts[order]
        start = 0
        for i in range(1, p.shape[0] + 1):
            if i == p.shape[0] or math.hypot(*(p[i] - p[i - 1])) > contour_gap_m:
                if i - start >= 2:
                    arts.extend(ax_xy.plot(p[start:i, 0], p[start:i, 1], "-", color="gold", lw=2))
                start = i
        arts.extend(ax_xy.plot(p[:, 0], p[:, 1], "k.", ms=6))
    lim = view_m + 0.3
    ax_xy.set_xlim(-0.3, lim)
    ax_xy.set_ylim(-lim, lim)
    ax_xy.set_aspect("equal")
    ax_xy.set_xlabel("x robot (m)")
    ax_xy.set_ylabel("y robot (m)")
    t = float(log["t_s"][k])
    ax_xy.set_title(f"obstacles seen, t = {t:.0f} s", fontsize=9)

    L = np.asarray(log.telemetry("nav", "L_m")[k], dtype=float)
    occ = np.asarray(log.telemetry("nav", "occupied")[k]) > 0.5
    n = L.shape[0]
    fov = float((log.metadata.get("laser") or {}).get("fov_rad", math.radians(200.0)))
    w = fov / n
    centres = -fov / 2 + (np.arange(n) + 0.5) * w
    height = np.minimum(np.where(np.isfinite(L), L, 0.0), 1.0)
    colors = np.where(occ, "0.55", "tab:green")
    arts.extend(ax_polar.bar(centres, height, width=w * 0.95, color=list(colors), alpha=0.8))
    g_ref = float(log.telemetry("nav", "gamma_ref_rad")[k])
    g_des = float(log.telemetry("nav", "gamma_desired_rad")[k])
    if math.isfinite(g_ref):
        arts.extend(
            ax_polar.plot([g_ref, g_ref], [0, 1.0], "-", color="red", lw=2, label="gamma_ref")
        )
    if math.isfinite(g_des):
        arts.extend(
            ax_polar.plot(
                [g_des, g_des], [0, 1.0], "--", color="green", lw=2, label="gamma_desired"
            )
        )
    ax_polar.set_thetamin(-100)
    ax_polar.set_thetamax(100)
    ax_polar.set_ylim(0, 1.0)
    ax_polar.set_title("sectors: green free, grey occupied", fontsize=9)
    ax_polar.legend(loc="lower left", fontsize=7)
    return arts


def save_paper_figures(
    results: list[Any],
    out_dir: str | Path,
    quick: bool = False,
    snapshot_times_s: tuple[float, ...] = SNAPSHOT_TIMES_S,
) -> list[Path]:
    """Write per run ``<scenario>_<navigator>_trajectory.png`` and (not ``quick``)
    ``..._velocities.png`` and ``..._snapshots.png``; always the snapshot panel of the first run
    and ``paper_trajectories.png`` (all trajectories side by side). Returns the paths."""
    from ftnav.viz import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def save(fig: Any, name: str) -> None:
        p = out / name
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)

    for i, res in enumerate(results):
        stem = f"{res.scenario.name}_{res.navigator_name}"
        every = max(1, res.log.n_steps // 120)
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        plot_trajectory(ax, res, every)
        save(fig, f"{stem}_trajectory.png")
        if not quick:
            fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
            plot_velocities(axes, res)
            axes[0].set_title(
                f"{stem}: velocities (Fig. 9c) and wheel commands (Fig. 9d)", fontsize=9
            )
            save(fig, f"{stem}_velocities.png")
        if (i == 0 or not quick) and res.log.telemetry("nav", "sector_d_m") is not None:
            ts = [t for t in snapshot_times_s if t <= float(res.log["t_s"][-1])] or [0.0]
            fig = plt.figure(figsize=(3.8 * len(ts), 7.4), layout="constrained")
            for j, t in enumerate(ts):
                k = snapshot_index(res.log, t)
                ax_xy = fig.add_subplot(2, len(ts), j + 1)
                ax_p = fig.add_subplot(2, len(ts), len(ts) + j + 1, projection="polar")
                plot_snapshot(ax_xy, ax_p, res.log, k)
            fig.suptitle(f"{stem}: snapshots (Fig. 8c-e style)", fontsize=10)
            save(fig, f"{stem}_snapshots.png")
    if results:
        # a grid of panels (ten in one row were 3672 x 449 px): gap and neural side by side
        ncols = min(len(results), 4)
        nrows = -(-len(results) // ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 4.4 * nrows), squeeze=False)
        for ax in axes.flat[len(results):]:
            ax.set_visible(False)
        for ax, res in zip(axes.flat, results, strict=False):
            plot_trajectory(
                ax,
                res,
                max(1, res.log.n_steps // 80),
                title=f"{res.scenario.name} {res.navigator_name}: {res.outcome}",
            )
        save(fig, "paper_trajectories.png")
    return paths
