"""Animations of a finished run: a function over its log, never a flag inside an algorithm.

:func:`write_animation` draws one frame per selected control step ``k`` of ``result.log``:

* the world at ``t_s[k]`` (static obstacles grey, dynamic obstacles orange at their position),
  the start and the goal;
* the robot's true footprint (its polygon, or the circle of ``radius_m``) with a heading tick, and its trail;
* the laser rays from the laser origin (``mount_x_m`` ahead) to each return, faint where a
  beam saw nothing within ``range_max_m``;
* when the log has ``tel/nav/occupied`` ``(K, n_sectors)``: the sectors as wedges out to the
  sector distance (``tel/nav/sector_d_m``, else the nearest return of the logged scan), green
  free and red occupied; the gaps (``tel/nav/gap_start`` / ``gap_end``, inclusive sector
  indices, NaN padded) as blue arcs; the chosen direction ``tel/nav/gamma_desired_rad`` (or
  ``gamma_desired``) as a blue arrow and the goal direction ``gamma_ref_rad`` (or
  ``gamma_ref``) as a dashed green line, both relative to the heading;
* when the log has the robot's own map (``maps_t_s``, ``maps`` ``(M, H, W)`` int8 ROS values,
  ``metadata["map_grid"]``): the latest map with ``maps_t_s <= t_s[k]`` under everything
  (unknown light grey, free white, occupied dark); and the latest plan ``plans/<i>`` in magenta;
* when ``tel/diag/alarm`` is non-zero at ``k``: a red "FAULT ALARM" banner and a red footprint.

Frames: with ``K = log.n_steps`` steps, every step is a frame when ``K <= max_frames``; otherwise
``max_frames`` steps evenly spread over the run, always including the first and the last
(:func:`frame_indices`). ``.gif`` is written with Pillow (``PillowWriter``), ``.mp4`` with
ffmpeg (the ``ffmpeg`` program, or the one the ``imageio-ffmpeg`` package ships); a missing
ffmpeg is a clear error. The file appears atomically (temp file, then rename). Nothing here runs
during a simulation, so a run that does not ask for an animation pays nothing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import FtnavError, InputError
from ftnav.fileio import atomic_path
from ftnav.viz.trajectory import draw_world

__all__ = [
    "frame_indices",
    "write_animation",
    "render_state",
    "draw_robot",
    "draw_rays",
    "draw_sectors",
    "AnimationError",
]

FREE_COLOR = "tab:green"
OCC_COLOR = "tab:red"


class AnimationError(FtnavError):
    """The animation cannot be written (unknown format, no ffmpeg for .mp4)."""


def frame_indices(n_steps: int, max_frames: int) -> NDArray[np.intp]:
    """The control steps drawn as frames: all when ``n_steps <= max_frames``, else
    ``max_frames`` evenly spread ones including the first and the last.

    >>> frame_indices(5, 10).tolist()
    [0, 1, 2, 3, 4]
    >>> frame_indices(11, 3).tolist()
    [0, 5, 10]
    """
    if max_frames < 1:
        raise ValueError(f"max_frames must be >= 1, got {max_frames}")
    if n_steps <= max_frames:
        return np.arange(n_steps, dtype=np.intp)
    if max_frames == 1:
        return np.array([n_steps - 1], dtype=np.intp)
    return np.round(np.linspace(0, n_steps - 1, max_frames)).astype(np.intp)


# -- plot functions (Axes + data -> artists) ---------------------------------------------------
def draw_robot(
    ax: Any, pose: NDArray[np.float64], radius_m: float, color: str = "tab:blue", footprint: Any = None
) -> list[Any]:
    """The footprint at ``pose`` ``(3,)`` with a heading tick of ``radius_m``: the circle of
    ``radius_m``, or the polygon of ``footprint`` (a :class:`~ftnav.robot.footprint.Footprint`)
    when it is one."""
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as PolygonP

    x, y, th = (float(v) for v in pose[:3])
    if footprint is not None and not footprint.is_circle:
        poly = footprint.at(np.asarray(pose[:3], dtype=float))
        arts = [ax.add_patch(PolygonP(poly, closed=True, fill=False, ec=color, lw=1.8, zorder=5))]
    else:
        arts = [ax.add_patch(Circle((x, y), radius_m, fill=False, ec=color, lw=1.8, zorder=5))]
    arts += ax.plot(
        [x, x + radius_m * np.cos(th)],
        [y, y + radius_m * np.sin(th)],
        color=color,
        lw=1.8,
        zorder=5,
    )
    return arts


def _laser_origin(pose: NDArray[np.float64], mount_x_m: float) -> tuple[float, float]:
    return float(pose[0] + mount_x_m * np.cos(pose[2])), float(
        pose[1] + mount_x_m * np.sin(pose[2])
    )


def draw_rays(
    ax: Any,
    pose: NDArray[np.float64],
    ranges_m: NDArray[np.float64],
    angles_rad: NDArray[np.float64],
    mount_x_m: float,
    range_max_m: float,
) -> list[Any]:
    """Laser rays ``(n_beams,)`` from the laser origin: returns solid red-ish with a dot,
    no-return (``>= range_max_m`` or invalid) beams faint grey."""
    from matplotlib.collections import LineCollection

    ox, oy = _laser_origin(pose, mount_x_m)
    r = np.asarray(ranges_m, dtype=float)
    ok = np.isfinite(r) & (r > 0)
    hit = ok & (r < range_max_m)
    rr = np.where(ok, np.minimum(r, range_max_m), range_max_m)
    a = pose[2] + np.asarray(angles_rad, dtype=float)
    ex, ey = ox + rr * np.cos(a), oy + rr * np.sin(a)
    seg = np.stack(
        [np.column_stack([np.full_like(ex, ox), np.full_like(ey, oy)]), np.column_stack([ex, ey])],
        axis=1,
    )
    arts = []
    if (~hit).any():
        arts.append(
            ax.add_collection(
                LineCollection(seg[~hit], colors="0.6", linewidths=0.3, alpha=0.3, zorder=2)
            )
        )
    if hit.any():
        arts.append(
            ax.add_collection(
                LineCollection(seg[hit], colors="tab:red", linewidths=0.4, alpha=0.45, zorder=2)
            )
        )
        arts += ax.plot(ex[hit], ey[hit], ".", color="tab:red", ms=1.5, zorder=3)
    return arts


def draw_sectors(
    ax: Any,
    pose: NDArray[np.float64],
    distances_m: NDArray[np.float64],
    occupied: NDArray[np.bool_],
    fov_rad: float,
    mount_x_m: float,
) -> list[Any]:
    """Sector wedges ``(n_sectors,)`` (right to left over ``fov_rad``) out to ``distances_m``,
    green free, red occupied."""
    from matplotlib.patches import Wedge

    ox, oy = _laser_origin(pose, mount_x_m)
    n = len(occupied)
    edges = -fov_rad / 2 + np.arange(n + 1) * (fov_rad / n)
    arts = []
    for j in range(n):
        a0, a1 = np.degrees(pose[2] + edges[j]), np.degrees(pose[2] + edges[j + 1])
        c = OCC_COLOR if bool(occupied[j]) else FREE_COLOR
        arts.append(
            ax.add_patch(
                Wedge(
                    (ox, oy), float(distances_m[j]), a0, a1, fc=c, ec="none", alpha=0.18, zorder=1
                )
            )
        )
    return arts


def _draw_gaps(
    ax: Any,
    pose: Any,
    starts: Any,
    ends: Any,
    n: int,
    fov_rad: float,
    mount_x_m: float,
    radius_m: float,
) -> list[Any]:
    ox, oy = _laser_origin(pose, mount_x_m)
    w = fov_rad / n
    arts = []
    for s, e in zip(np.atleast_1d(starts), np.atleast_1d(ends), strict=False):
        if not (np.isfinite(s) and np.isfinite(e)):
            continue
        a = pose[2] - fov_rad / 2 + np.linspace(int(s) * w, (int(e) + 1) * w, 16)
        arts += ax.plot(
            ox + radius_m * np.cos(a),
            oy + radius_m * np.sin(a),
            color="tab:blue",
            lw=3,
            alpha=0.7,
            zorder=4,
        )
    return arts


def _draw_robot_map(ax: Any, data: NDArray[Any], res: float, origin: tuple[float, float]) -> Any:
    d = np.asarray(data, dtype=float)
    img = np.where(d < 0, 0.15, d / 100.0 * 0.85)  # unknown light grey, free white, occupied dark
    h, w = d.shape
    ext = (origin[0], origin[0] + w * res, origin[1], origin[1] + h * res)
    return ax.imshow(
        img,
        origin="lower",
        extent=ext,
        cmap="Greys",
        vmin=0,
        vmax=1,
        interpolation="nearest",
        alpha=0.6,
        zorder=0,
    )


# -- frames ------------------------------------------------------------------------------------
def _tel(log: Any, *names: str) -> NDArray[Any] | None:
    for n in names:
        a = log.arrays.get(f"tel/nav/{n}")
        if a is not None:
            return np.asarray(a)
    return None


def _row(a: NDArray[Any] | None, k: int) -> Any:
    """Row ``k`` of a per-step array that may be shorter than the log (None past its end)."""
    if a is None or k >= a.shape[0]:
        return None
    return a[k]


class _Scene:
    """A figure with the static world drawn once; :meth:`frame` redraws the moving parts."""

    def __init__(self, result: Any, dpi: int, size_in: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.result = result
        self.log = log = result.log
        sc = result.scenario
        self.sc = sc
        self.fig = Figure(figsize=(size_in, size_in), dpi=dpi)
        FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_axes((0.08, 0.07, 0.9, 0.86))
        self.dynamic = sc.world.has_dynamic()
        draw_world(ax, _static_world(sc.world) if self.dynamic else sc.world)
        ax.plot(*sc.start_pose[:2], "ks", ms=5)
        g = sc.goal_xy_m
        ax.plot(g[0], g[1], "g*", ms=14, zorder=6)
        xy = log["pose_true"][:, :2]
        if sc.world.bounds_m is not None:
            x0, x1, y0, y1 = sc.world.bounds_m
        else:
            pad = 1.0
            x0, x1 = float(min(xy[:, 0].min(), g[0])) - pad, float(max(xy[:, 0].max(), g[0])) + pad
            y0, y1 = float(min(xy[:, 1].min(), g[1])) - pad, float(max(xy[:, 1].max(), g[1])) + pad
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        self.meta = log.metadata
        self.laser = self.meta.get("laser")
        self.occupied = _tel(log, "occupied")
        self.sector_d = _tel(log, "sector_d_m")
        self.gap_start, self.gap_end = _tel(log, "gap_start"), _tel(log, "gap_end")
        self.gamma_des = _tel(log, "gamma_desired_rad", "gamma_desired")
        self.gamma_ref = _tel(log, "gamma_ref_rad", "gamma_ref")
        self.nav_mode = _tel(log, "mode")
        self.alarm = log.arrays.get("tel/diag/alarm")
        self.maps_t = (
            np.asarray(log["maps_t_s"], dtype=float)
            if "maps_t_s" in log and "maps" in log
            else None
        )
        self.plans_t = np.asarray(log["plans_t_s"], dtype=float) if "plans_t_s" in log else None
        if self.maps_t is not None and not self.meta.get("map_grid"):
            raise InputError("<run log>", "metadata.map_grid", "the log has maps but no map_grid")
        (self.trail,) = ax.plot([], [], "-", color="tab:blue", lw=1.0, alpha=0.7, zorder=4)
        self.title = ax.set_title("", fontsize=8)
        self.moving: list[Any] = []
        self._map_i = -1
        self._map_art: Any = None

    def _sector_distances(self, k: int) -> NDArray[np.float64] | None:
        d = _row(self.sector_d, k)
        if d is not None:
            return np.asarray(d, dtype=float)
        lz = self.laser
        if lz is None or "laser_ranges_m" not in self.log or self.occupied is None:
            return None
        from ftnav.sensors.sectors import sectorize
        from ftnav.sensors.types import LaserScan

        r = self.log["laser_ranges_m"][k]
        scan = LaserScan(
            r,
            np.asarray(lz["angles_rad"]),
            r >= lz["range_max_m"],
            lz["range_min_m"],
            lz["range_max_m"],
            lz["mount_x_m"],
        )
        return sectorize(scan, self.occupied.shape[1], lz["fov_rad"]).distances_m

    def frame(self, k: int) -> None:
        from matplotlib.patches import FancyArrow

        for a in self.moving:
            a.remove()
        self.moving = []
        ax, log, sc = self.ax, self.log, self.sc
        t = float(log["t_s"][k])
        pose = np.asarray(log["pose_true"][k], dtype=float)
        add = self.moving.extend
        if self.dynamic:
            add(_draw_dynamic(ax, sc.world, t))
        # robot's own map and plan (latest published at or before t)
        if self.maps_t is not None:
            i = int(np.searchsorted(self.maps_t, t + 1e-9, side="right")) - 1
            if i != self._map_i:
                if self._map_art is not None:
                    self._map_art.remove()
                    self._map_art = None
                if i >= 0:
                    mg = self.meta["map_grid"]
                    self._map_art = _draw_robot_map(
                        ax,
                        log["maps"][i],
                        float(mg["resolution_m"]),
                        (float(mg["origin_xy_m"][0]), float(mg["origin_xy_m"][1])),
                    )
                self._map_i = i
        if self.plans_t is not None:
            i = int(np.searchsorted(self.plans_t, t + 1e-9, side="right")) - 1
            if i >= 0 and f"plans/{i}" in log:
                p = np.asarray(log[f"plans/{i}"], dtype=float).reshape(-1, 2)
                add(ax.plot(p[:, 0], p[:, 1], "-", color="magenta", lw=1.5, alpha=0.8, zorder=4))
        lz = self.laser
        mount = float(lz["mount_x_m"]) if lz else 0.0
        occ = _row(self.occupied, k)
        if occ is not None and lz is not None:
            d = self._sector_distances(k)
            if d is not None:
                add(
                    draw_sectors(
                        ax,
                        pose,
                        np.minimum(d, lz["range_max_m"]),
                        np.asarray(occ) > 0.5,
                        float(lz["fov_rad"]),
                        mount,
                    )
                )
            gs, ge = _row(self.gap_start, k), _row(self.gap_end, k)
            if gs is not None and ge is not None:
                add(
                    _draw_gaps(
                        ax,
                        pose,
                        gs,
                        ge,
                        len(occ),
                        float(lz["fov_rad"]),
                        mount,
                        2.5 * sc.robot.radius_m,
                    )
                )
        if lz is not None and "laser_ranges_m" in log:
            add(
                draw_rays(
                    ax,
                    pose,
                    log["laser_ranges_m"][k],
                    np.asarray(lz["angles_rad"]),
                    mount,
                    float(lz["range_max_m"]),
                )
            )
        alarm = _row(self.alarm, k)
        alarmed = alarm is not None and float(alarm) > 0
        add(draw_robot(ax, pose, sc.robot.radius_m, "tab:red" if alarmed else "tab:blue", sc.robot.footprint))
        L = 3.0 * sc.robot.radius_m
        gd = _row(self.gamma_des, k)
        if gd is not None and np.isfinite(gd):
            a = pose[2] + float(gd)
            add(
                [
                    ax.add_patch(
                        FancyArrow(
                            pose[0],
                            pose[1],
                            L * np.cos(a),
                            L * np.sin(a),
                            width=0.012,
                            head_width=0.05,
                            color="tab:blue",
                            zorder=6,
                        )
                    )
                ]
            )
        gr = _row(self.gamma_ref, k)
        if gr is not None and np.isfinite(gr):
            a = pose[2] + float(gr)
            add(
                ax.plot(
                    [pose[0], pose[0] + L * np.cos(a)],
                    [pose[1], pose[1] + L * np.sin(a)],
                    "--",
                    color="tab:green",
                    lw=1.2,
                    zorder=6,
                )
            )
        self.trail.set_data(log["pose_true"][: k + 1, 0], log["pose_true"][: k + 1, 1])
        mode = _row(self.nav_mode, k)
        if mode is None and "mode" in log:
            mode = log["mode"][k]
        title = f"{sc.name} | {self.result.navigator_name} | t = {t:5.1f} s"
        if mode is not None:
            title += f" | {mode}"
        if k == log.n_steps - 1:
            title += f" | {self.result.outcome}"
        self.title.set_text(title)
        if alarmed:
            add(
                [
                    ax.text(
                        0.5,
                        0.97,
                        "FAULT ALARM",
                        transform=ax.transAxes,
                        ha="center",
                        va="top",
                        color="white",
                        fontsize=10,
                        weight="bold",
                        zorder=10,
                        bbox={"fc": "tab:red", "ec": "none", "pad": 3},
                    )
                ]
            )

    def close(self) -> None:
        self.fig.clf()


def _static_world(world: Any) -> Any:
    from ftnav.world.world import World

    return World(list(world.obstacles), [], world.raster, world.bounds_m)


def _draw_dynamic(ax: Any, world: Any, t_s: float) -> list[Any]:
    from ftnav.world.world import World

    shapes = [d.shape_at(t_s) for d in world.dynamic if d.active(t_s)]
    return draw_world(ax, World(shapes, [], None, None), t_s, color="tab:orange")


def _ffmpeg_writer(fps: int) -> Any:
    import matplotlib
    from matplotlib.animation import FFMpegWriter

    if not FFMpegWriter.isAvailable():
        try:
            import imageio_ffmpeg

            matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError):
            pass
    if not FFMpegWriter.isAvailable():
        raise AnimationError(
            "writing .mp4 needs ffmpeg: install the ffmpeg program (e.g. apt-get install "
            "ffmpeg) or pip install imageio-ffmpeg; or write a .gif"
        )
    return FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])


def write_animation(
    result: Any,
    path: str | Path,
    fps: int = 10,
    max_frames: int = 300,
    dpi: int = 80,
    size_in: float = 6.0,
    progress: bool = False,
) -> int:
    """Write an animation of a finished run (``.gif`` or ``.mp4``) at ``path``, atomically
    (``progress``: the frames rendered, on standard error).

    Parameters
    ----------
    result : RunResult
        A finished run (``.log``, ``.scenario``, ``.navigator_name``, ``.outcome``).
    path : str or Path
        Output file; the suffix chooses the format.
    fps : int
        Frames per second of the file.
    max_frames : int
        At most this many frames (see :func:`frame_indices`).
    dpi, size_in : int, float
        The frame is ``size_in * dpi`` pixels square (480 by default).

    Returns
    -------
    int
        The number of frames written.

    Examples
    --------
    >>> import tempfile, os
    >>> from ftnav.scenario import load_scenario
    >>> from ftnav.sim.factory import make_navigator
    >>> from ftnav.sim.loop import run
    >>> sc = load_scenario("default").with_overrides(time_limit_s=0.3)
    >>> res = run(sc, make_navigator("goto"), seed=0)
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_animation(res, os.path.join(d, "run.gif"), dpi=30) == res.log.n_steps
    True
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise AnimationError(f"{path}: unknown animation format {path.suffix!r}; use .gif or .mp4")
    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps}")
    if suffix == ".gif":
        from matplotlib.animation import PillowWriter

        writer: Any = PillowWriter(fps=fps)
    else:
        writer = _ffmpeg_writer(fps)
    idx = frame_indices(result.log.n_steps, max_frames)
    scene = _Scene(result, dpi, size_in)
    bar = None
    if progress:
        from ftnav.progress import Progress

        bar = Progress(int(idx.size), f"animation {Path(path).name}", unit="frame")
    try:
        with atomic_path(path, suffix=suffix) as tmp, writer.saving(scene.fig, str(tmp), dpi):
            for k in idx:
                scene.frame(int(k))
                writer.grab_frame()
                if bar is not None:
                    bar.update()
    finally:
        scene.close()
        if bar is not None:
            bar.close()
    return int(idx.size)


def render_state(
    scenario: Any,
    pose: NDArray[np.float64],
    t_s: float,
    ranges_m: NDArray[np.float64] | None = None,
    dpi: int = 64,
    size_in: float = 6.0,
) -> NDArray[np.uint8]:
    """One RGB image ``(H, W, 3)`` uint8 of the world at ``t_s``, the robot at ``pose`` and
    its laser rays (used by the Gym env's ``render_mode="rgb_array"``).

    >>> from ftnav.scenario import load_scenario
    >>> sc = load_scenario("default")
    >>> render_state(sc, sc.start_pose, 0.0, dpi=20).shape
    (120, 120, 3)
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_in, size_in), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_axis_off()
    draw_world(ax, scenario.world, t_s, dynamic_all=False)
    g = scenario.goal_xy_m
    ax.plot(g[0], g[1], "g*", ms=12)
    lz = scenario.laser
    if ranges_m is not None and lz is not None:
        draw_rays(
            ax, np.asarray(pose, dtype=float), ranges_m, lz.angles_rad, lz.mount_x_m, lz.range_max_m
        )
    draw_robot(ax, np.asarray(pose, dtype=float), scenario.robot.radius_m, footprint=scenario.robot.footprint)
    if scenario.world.bounds_m is not None:
        x0, x1, y0, y1 = scenario.world.bounds_m
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    fig.clf()
    return img
