"""Figures of the neural navigator: offline training curve, online eta(k) and V(k), learning curve.

Plot functions take an ``Axes`` and data and return the artists; ``save_*`` helpers make a
figure with the Agg backend and write it atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ftnav.fileio import atomic_path

__all__ = [
    "plot_training_curve",
    "plot_online_eta",
    "plot_lyapunov",
    "plot_learning_curve",
    "save_training_curve",
    "save_online_figures",
    "save_learning_curve",
    "save_learning_curves",
]


def _figure(ncols: int = 1, size: tuple[float, float] = (6.0, 4.0)) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    axs = fig.subplots(1, ncols)
    return fig, axs


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(p) as tmp, open(tmp, "wb") as f:
        fig.savefig(f, format="png", dpi=100)
    return p


def plot_training_curve(ax: Any, train_mse: ArrayLike, val_mse: ArrayLike,
                        best_epoch: int | None = None) -> list[Any]:
    """Training and validation RMSE of the curvature (1/m) per epoch (log scale)."""
    tr = np.sqrt(np.asarray(train_mse, dtype=float))
    va = np.sqrt(np.asarray(val_mse, dtype=float))
    e = np.arange(tr.size)
    arts = [*ax.plot(e, tr, label="training"), *ax.plot(e, va, label="validation")]
    if best_epoch is not None:
        arts.append(ax.axvline(best_epoch, color="0.5", ls=":", label="kept weights"))
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("RMSE of curvature (1/m)")
    ax.legend()
    return arts


def plot_online_eta(ax: Any, t_s: ArrayLike, eta: ArrayLike, eta_bound: ArrayLike) -> list[Any]:
    """Online learning rate ``eta(k)`` against its eq. 28 bound (log scale; inf not drawn)."""
    t = np.asarray(t_s, dtype=float)
    b = np.asarray(eta_bound, dtype=float)
    b = np.where(np.isfinite(b), b, np.nan)
    arts = [*ax.plot(t, b, ".", ms=2, color="0.6", label="eq. 28 bound"),
            *ax.plot(t, np.asarray(eta, dtype=float), ".", ms=2, label="eta(k) used")]
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("learning rate")
    ax.legend()
    return arts


def plot_lyapunov(ax: Any, t_s: ArrayLike, V: ArrayLike) -> list[Any]:
    """``V(k) = e^2 / 2`` (m^2) along a run."""
    arts = ax.plot(np.asarray(t_s, dtype=float), np.asarray(V, dtype=float))
    ax.set_xlabel("t (s)")
    ax.set_ylabel("V = |e|^2 / 2 (m^2)")
    return list(arts)


def plot_learning_curve(ax: Any, episodes: ArrayLike, J: ArrayLike,
                        label: str = "J per episode") -> list[Any]:
    """Episode criterion against the episode index (online learning carried over)."""
    arts = ax.plot(np.asarray(episodes), np.asarray(J, dtype=float), "o-", label=label)
    ax.set_xlabel("episode")
    ax.set_ylabel("J")
    ax.legend()
    return list(arts)


def save_training_curve(history: Any, path: str | os.PathLike[str]) -> Path:
    """Write the offline training curve of a :class:`ftnav.control.drnn.TrainingHistory`."""
    fig, ax = _figure()
    plot_training_curve(ax, history.train_mse, history.val_mse, history.best_epoch)
    ax.set_title("DRNN offline training")
    fig.tight_layout()
    return _save(fig, path)


def save_online_figures(t_s: ArrayLike, eta: ArrayLike, eta_bound: ArrayLike, V: ArrayLike,
                        path: str | os.PathLike[str]) -> Path:
    """Write ``eta(k)`` against its bound and ``V(k)`` side by side."""
    fig, (a, b) = _figure(2, (11.0, 4.0))
    plot_online_eta(a, t_s, eta, eta_bound)
    plot_lyapunov(b, t_s, V)
    a.set_title("online learning rate")
    b.set_title("V(k)")
    fig.tight_layout()
    return _save(fig, path)


def save_learning_curve(episodes: ArrayLike, J: ArrayLike, path: str | os.PathLike[str],
                        ylabel: str = "J") -> Path:
    """Write the online learning curve."""
    fig, ax = _figure()
    plot_learning_curve(ax, episodes, J)
    ax.set_ylabel(ylabel)
    ax.set_title("online learning over repeated episodes")
    fig.tight_layout()
    return _save(fig, path)


def save_learning_curves(curves: dict[str, ArrayLike], path: str | os.PathLike[str],
                         ylabel: str = "J_int (m^2 s)", title: str | None = None) -> Path:
    """Write several learning curves, ``{label: J (n_worlds, n_episodes)}``: the mean over the
    worlds (thick) and the median (dashed) per label."""
    fig, ax = _figure(1, (7.0, 4.5))
    for label, J in curves.items():
        a = np.atleast_2d(np.asarray(J, dtype=float))
        e = np.arange(a.shape[1])
        (line,) = ax.plot(e, a.mean(axis=0), "o-", lw=2, label=f"{label}: mean of {a.shape[0]}")
        ax.plot(e, np.median(a, axis=0), "--", color=line.get_color(), label=f"{label}: median")
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel)
    ax.set_title(title or "online learning over repeated episodes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def save_relative_learning_curves(curves: dict[str, ArrayLike], path: str | os.PathLike[str],
                                  title: str | None = None) -> Path:
    """Write learning curves of different scales, ``{label: J (n_curves, n_episodes)}``, one
    panel per label (each with its own scale): every curve as the change of J from its own
    first episode in % (thin) and their median (thick)."""
    n = max(1, len(curves))
    fig, axes = _figure(n, (3.2 * n, 3.6))
    for ax, (label, J) in zip(np.atleast_1d(axes), curves.items(), strict=False):
        a = np.atleast_2d(np.asarray(J, dtype=float))
        rel = 100.0 * (a / a[:, :1] - 1.0)
        e = np.arange(a.shape[1])
        for r in rel:
            ax.plot(e, r, "-", lw=0.8, alpha=0.6, color="tab:blue")
        ax.plot(e, np.median(rel, axis=0), "o-", lw=2, ms=3, color="tab:red",
                label=f"median of {a.shape[0]}")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_title(label)
        ax.set_xlabel("episode")
        ax.legend(fontsize=7)
    np.atleast_1d(axes)[0].set_ylabel("J_int change from episode 0 (%)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)
