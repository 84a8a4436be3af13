"""Figures of a log run: map with trajectories, error over the scans (matplotlib, at the edge)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ftnav.world.grid import Grid

__all__ = ["save_map_figure", "save_error_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_map_figure(path: str | Path, grid: Grid, trajectories: dict[str, NDArray[np.float64]],
                    title: str = "") -> None:
    """The ROS int8 ``grid`` (occupied black, free white, unknown grey) and the ``(N, 3)``
    trajectories over it."""
    plt = _plt()
    d = np.asarray(grid.data)
    img = np.where(d >= 50, 0, np.where(d == 0, 255, 180)).astype(np.uint8) if d.dtype != np.bool_ \
        else np.where(d, 0, 255).astype(np.uint8)
    x0, x1, y0, y1 = grid.extent_m
    fig, ax = plt.subplots(figsize=(8, 8 * (y1 - y0) / max(x1 - x0, 1e-9) + 0.5))
    ax.imshow(img, origin="lower", cmap="gray", vmin=0, vmax=255, extent=(x0, x1, y0, y1),
              interpolation="nearest")
    colors = ["tab:green", "tab:red", "tab:blue", "tab:orange", "tab:purple"]
    for i, (name, p) in enumerate(trajectories.items()):
        ax.plot(p[:, 0], p[:, 1], "-", lw=0.8, color=colors[i % len(colors)], label=name)
    if trajectories:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def save_error_figure(path: str | Path, errors: dict[str, NDArray[np.float64]], title: str = "") -> None:
    """Position error ``(N,)`` (m) per scan index, one line per estimate."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3))
    for name, e in errors.items():
        ax.plot(np.arange(e.shape[0]), e, lw=0.8, label=name)
    ax.set_xlabel("scan")
    ax.set_ylabel("position error [m]")
    ax.set_yscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
