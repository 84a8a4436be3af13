"""The thesis' chapter 5 figures from run logs: trajectories (Fig. 5.1, 5.3, 5.5, 5.7, 5.9,
5.11), residual against threshold (5.2, 5.4, 5.8, 5.10), fault estimate over time (5.6, 5.12)
and nominal against faulty motor command (5.13, 5.14).

Every plot function takes an ``Axes`` (or a sequence of them) and a :class:`~ftnav.sim.log.RunLog`
and returns the artists; the data come from the log only (``pose_true``, ``pose_est``,
``tel/diag/*``, the ``faults`` of its metadata). Matplotlib is imported lazily with the Agg
backend (:func:`ftnav.viz.use_agg`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "fault_bias_over_time",
    "plot_fault_trajectory",
    "plot_residual",
    "plot_estimate",
    "plot_motor_command",
    "save_thesis_figures",
    "FIGURES",
]

#: Thesis figure number -> (scenario, kind).
FIGURES = {
    "5.1": ("thesis_static_nofault", "trajectory"),
    "5.2": ("thesis_static_nofault", "residual"),
    "5.3": ("thesis_static_fault", "trajectory"),
    "5.4": ("thesis_static_fault", "residual"),
    "5.5": ("thesis_static_accommodated", "trajectory"),
    "5.6": ("thesis_static_accommodated", "estimate"),
    "5.7": ("thesis_dynamic_nofault", "trajectory"),
    "5.8": ("thesis_dynamic_nofault", "residual"),
    "5.9": ("thesis_dynamic_fault", "trajectory"),
    "5.10": ("thesis_dynamic_fault", "residual"),
    "5.11": ("thesis_dynamic_accommodated", "trajectory"),
    "5.12": ("thesis_dynamic_accommodated", "estimate"),
    "5.13": ("thesis_dynamic_fault", "motor"),
    "5.14": ("thesis_dynamic_accommodated", "motor"),
}

_COMPONENTS = ("x (m)", "y (m)", "heading (rad)")


def fault_bias_over_time(log: Any) -> NDArray[np.float64]:
    """The true additive wheel bias ``(K, 2)`` (m/s) at each logged step, from the log's
    ``faults`` metadata.

    >>> from ftnav.sim.log import RunLog
    >>> log = RunLog({"t_s": np.array([0.0, 1.0, 2.0])},
    ...              {"faults": [{"onset_s": 1.0, "bias_left_mps": 0.0, "bias_right_mps": 0.2}]})
    >>> fault_bias_over_time(log).tolist()
    [[0.0, 0.0], [0.0, 0.2], [0.0, 0.2]]
    """
    t = np.asarray(log["t_s"], dtype=float)
    out = np.zeros((t.shape[0], 2))
    for f in log.metadata.get("faults", []) or []:
        end = f.get("end_s")
        end = math.inf if end is None else float(end)
        on = (t >= float(f["onset_s"]) - 1e-9) & (t < end)
        out[on] += np.array([f.get("bias_left_mps", 0.0), f.get("bias_right_mps", 0.0)])
    return out


def _onset(log: Any) -> float | None:
    faults = log.metadata.get("faults", []) or []
    return min((float(f["onset_s"]) for f in faults), default=None)


def _detection(log: Any) -> float | None:
    d = log.arrays.get("tel/diag/detection_time_s")
    if d is None or len(d) == 0 or not math.isfinite(float(d[-1])):
        return None
    return float(d[-1])


def _event_lines(ax: Any, log: Any) -> list[Any]:
    arts = []
    on = _onset(log)
    if on is not None:
        arts.append(ax.axvline(on, color="tab:red", ls=":", lw=1, label=f"fault onset {on:g} s"))
    det = _detection(log)
    if det is not None:
        arts.append(ax.axvline(det, color="tab:orange", ls="--", lw=1,
                               label=f"detected {det:.1f} s"))
    return arts


def plot_fault_trajectory(ax: Any, log: Any, world: Any = None, title: str | None = None,
                          footprint_radius_m: float | None = None,
                          footprint_every: int = 50) -> list[Any]:
    """Trajectory figure (Fig. 5.1, 5.3, ...): true path, the robot's own estimate, start,
    target, where the fault began and where it was detected; obstacles when ``world`` is
    given (dynamic ones in orange)."""
    from matplotlib.patches import Circle as CircleP

    from ftnav.viz.trajectory import draw_world

    arts: list[Any] = []
    t = np.asarray(log["t_s"], dtype=float)
    xy = np.asarray(log["pose_true"], dtype=float)[:, :2]
    if world is not None:
        arts += draw_world(ax, world, float(t[-1]))
    r = footprint_radius_m or log.metadata.get("robot", {}).get("radius_m")
    if r:
        for p in xy[:: max(1, footprint_every)]:
            arts.append(ax.add_patch(CircleP(p, r, fill=False, ec="tab:red", lw=0.4, alpha=0.4)))
    arts += ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1.5, label="trajectory (true)")
    if "pose_est" in log:
        est = np.asarray(log["pose_est"], dtype=float)[:, :2]
        arts += ax.plot(est[:, 0], est[:, 1], "--", color="tab:cyan", lw=0.8,
                        label="odometry estimate")
    arts += ax.plot(xy[0, 0], xy[0, 1], "ks", label="start")
    goal = log.metadata.get("goal_xy_m")
    if goal is not None:
        arts += ax.plot(goal[0], goal[1], "g*", ms=14, label="target")
    for when, marker, color, lab in ((_onset(log), "x", "tab:red", "fault onset"),
                                     (_detection(log), "o", "tab:orange", "detection")):
        if when is not None and when <= t[-1]:
            i = min(int(np.searchsorted(t, when)), t.shape[0] - 1)
            arts += ax.plot(xy[i, 0], xy[i, 1], marker=marker, ls="none", ms=9, mfc="none",
                            color=color, label=f"{lab} ({when:.1f} s)")
    if world is not None and getattr(world, "bounds_m", None) is not None:
        x0, x1, y0, y1 = world.bounds_m
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or f"{log.metadata.get('scenario', '')}: {log.metadata.get('outcome', '')}")
    ax.legend(loc="best", fontsize=6)
    return arts


def plot_residual(axes: Any, log: Any, title: str | None = None) -> list[Any]:
    """Residual ``|X~_i|`` against the threshold ``V_i`` (Fig. 5.2, 5.4, 5.8, 5.10), one
    Axes per component (x, y, heading) for as many Axes as given (1 to 3)."""
    axes = list(np.atleast_1d(axes))
    t = np.asarray(log["t_s"], dtype=float)
    res = np.abs(np.asarray(log["tel/diag/residual"], dtype=float))
    thr = np.asarray(log["tel/diag/threshold"], dtype=float)
    tt = t[: res.shape[0]]
    arts: list[Any] = []
    for i, ax in enumerate(axes[:3]):
        arts += ax.plot(tt, res[:, i], color="tab:blue", lw=0.9, label="|residual|")
        arts += ax.plot(tt, thr[:, i], color="tab:red", lw=1.2, label="threshold")
        arts += _event_lines(ax, log)
        ax.set_ylabel(_COMPONENTS[i])
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6, loc="best")
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title or f"{log.metadata.get('scenario', '')}: residual and threshold")
    return arts


def plot_estimate(ax: Any, log: Any, band: float = 0.05, title: str | None = None) -> list[Any]:
    """Fault estimate per wheel against the true bias, with the ``band`` (5 %) settling band
    (Fig. 5.6, 5.12)."""
    t = np.asarray(log["t_s"], dtype=float)
    th = np.asarray(log["tel/diag/theta_hat"], dtype=float)
    tt = t[: th.shape[0]]
    true = fault_bias_over_time(log)[: th.shape[0]]
    scale = float(np.max(np.abs(true))) if true.size else 0.0
    arts: list[Any] = []
    for i, (name, c) in enumerate((("left", "tab:blue"), ("right", "tab:green"))):
        arts += ax.plot(tt, th[:, i], color=c, lw=1.4, label=f"estimate {name}")
        arts += ax.plot(tt, true[:, i], color=c, ls="--", lw=0.9, label=f"true {name}")
        if scale > 0:
            arts.append(ax.fill_between(tt, true[:, i] - band * scale, true[:, i] + band * scale,
                                        color=c, alpha=0.12, lw=0))
    arts += _event_lines(ax, log)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("bias estimate (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="best")
    ax.set_title(title or f"{log.metadata.get('scenario', '')}: fault magnitude estimate")
    return arts


def plot_motor_command(ax: Any, log: Any, wheel: int = 1, title: str | None = None) -> list[Any]:
    """Nominal wheel command ``V0`` against the command the wheel effectively receives ``Vf``
    = sent command (after accommodation) + fault, and the measured actual speed (Fig. 5.13,
    5.14); ``wheel`` 0 = left, 1 = right."""
    t = np.asarray(log["t_s"], dtype=float)
    nom = np.asarray(log["tel/diag/wheel_cmd_nominal"], dtype=float)
    sent = np.asarray(log["tel/diag/wheel_cmd_sent"], dtype=float)
    k = nom.shape[0]
    tt = t[:k]
    vf = sent[:, wheel] + fault_bias_over_time(log)[:k, wheel]
    arts: list[Any] = []
    arts += ax.step(tt, nom[:, wheel], where="post", color="k", lw=1.4, label="V0 nominal")
    arts += ax.step(tt, vf, where="post", color="tab:red", ls=":", lw=1.4, label="Vf sent + fault")
    if "wheel_actual_mps" in log:
        act = np.asarray(log["wheel_actual_mps"], dtype=float)[:k, wheel]
        arts += ax.plot(tt, act, color="tab:blue", lw=0.5, alpha=0.5,
                        label="actual (mean per period)")
    arts += _event_lines(ax, log)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{'left' if wheel == 0 else 'right'} wheel (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, loc="best")
    ax.set_title(title or f"{log.metadata.get('scenario', '')}: motor command")
    return arts


def save_thesis_figures(results: dict[str, Any], out_dir: str | Path,
                        variants: dict[str, Any] | None = None, quick: bool = False) -> list[Path]:
    """Write ``fig5_<n>.png`` for every thesis figure whose scenario is in ``results``
    (name -> :class:`~ftnav.sim.loop.RunResult`) and ``bias_variants.png`` from ``variants``;
    ``quick`` draws the trajectories only. Returns the paths."""
    from ftnav.viz import use_agg

    use_agg()
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for num, (name, kind) in FIGURES.items():
        res = results.get(name)
        if res is None or (quick and kind != "trajectory"):
            continue
        log = res.log
        if kind != "trajectory" and "tel/diag/residual" not in log:
            continue
        title = f"Fig. {num}: {name}"
        if kind == "residual":
            fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
            plot_residual(axes, log, title=title)
        else:
            fig, ax = plt.subplots(figsize=(7, 5) if kind != "trajectory" else (7, 5.5))
            if kind == "trajectory":
                plot_fault_trajectory(ax, log, res.scenario.world, title=f"{title} ({res.outcome})")
            elif kind == "estimate":
                plot_estimate(ax, log, title=title)
            else:
                plot_motor_command(ax, log, title=title)
        p = out / f"fig{num.replace('.', '_')}.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)
    if variants:
        n = len(variants)
        cols = 3
        rows = int(math.ceil(n / cols))
        fig, axes = plt.subplots(rows, cols, figsize=(5 * cols, 4.2 * rows), squeeze=False,
                                 constrained_layout=True)
        for ax, (name, res) in zip(axes.ravel(), variants.items(), strict=False):
            plot_fault_trajectory(ax, res.log, res.scenario.world, title=f"{name}\n{res.outcome}")
        for ax in axes.ravel()[n:]:
            ax.set_visible(False)
        p = out / "bias_variants.png"
        fig.savefig(p, dpi=90, bbox_inches="tight")
        plt.close(fig)
        paths.append(p)
    return paths
