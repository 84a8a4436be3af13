"""Trajectories as the field scores them: TUM files, ``evo`` APE / RPE, Kuemmerle relations.

TUM format: one line ``t x y z qx qy qz qw`` per pose (planar: ``z = 0``, the quaternion a yaw
rotation), ``t`` with 9 decimals. ftnav writes exactly one line per laser scan, in log order,
so two files of one log pair by line even where the log repeats or zeroes its timestamps.

Absolute and relative trajectory error come from ``evo`` (``pip install ftnav[logs]``); the
poses are paired by scan order (``evo`` gets the scan index as its time stamp) and the estimate
is aligned to the reference by ``evo``'s SE(3) Umeyama alignment (no scale) for the APE.

Relations metric (Kuemmerle et al., "On measuring the accuracy of SLAM algorithms", Autonomous
Robots 2009): each relation ``t1 t2 x y z roll pitch yaw`` is the pose at ``t2`` in the frame
of the pose at ``t1``; the error of relation ``i`` is ``delta_i = rel_est (-) rel_ref``; its
translational part ``|delta_xy|`` (m) and rotational ``|delta_yaw|`` (deg) are averaged (mean
+- std of the absolute and of the squared errors, as the paper's tables give).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path  # noqa: F401 - the doctests use it
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ftnav.errors import InputError
from ftnav.fileio import atomic_write_text
from ftnav.geometry import wrap_to_pi
from ftnav.io.robotlog import LogFormatError, iter_lines, relative

__all__ = [
    "write_tum",
    "read_tum",
    "trajectory_errors",
    "read_relations",
    "relations_error",
    "RelationsResult",
]


def write_tum(path: str | os.PathLike[str], t_s: NDArray[np.float64], poses: NDArray[np.float64]) -> None:
    """Write ``poses`` ``(N, 3)`` at times ``t_s`` ``(N,)`` as a TUM file (atomically).

    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.tum")
    >>> write_tum(p, np.array([1.5]), np.array([[1.0, 2.0, np.pi / 2]]))
    >>> Path(p).read_text().split()[:3], read_tum(p)[1].round(6).tolist()
    (['1.500000000', '1.000000000', '2.000000000'], [[1.0, 2.0, 1.570796]])
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    p = np.asarray(poses, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] != t.shape[0]:
        raise InputError(str(path), "poses", f"need (N, 3) poses and (N,) times, got {p.shape}, {t.shape}")
    half = 0.5 * p[:, 2]
    lines = [f"{ti:.9f} {x:.9f} {y:.9f} 0.000000000 0.000000000 0.000000000 {math.sin(h):.9f} {math.cos(h):.9f}"
             for ti, x, y, h in zip(t, p[:, 0], p[:, 1], half, strict=True)]
    atomic_write_text(path, "\n".join(lines) + ("\n" if lines else ""))


def read_tum(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Times ``(N,)`` and planar poses ``(N, 3)`` (yaw from the quaternion) of a TUM file."""
    src = iter_lines(path)
    t: list[float] = []
    out: list[tuple[float, float, float]] = []
    for i, line in enumerate(src, start=1):
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        if len(tok) != 8:
            raise LogFormatError(str(path), f"line {i}", f"TUM: expected 8 fields, got {len(tok)}")
        try:
            v = [float(x) for x in tok]
        except ValueError:
            raise LogFormatError(str(path), f"line {i}", "TUM: a field is not a number") from None
        if not all(math.isfinite(x) for x in v):
            raise LogFormatError(str(path), f"line {i}", "TUM: non-finite value")
        qx, qy, qz, qw = v[4:8]
        if abs(qx * qx + qy * qy + qz * qz + qw * qw - 1.0) > 1e-3:
            raise LogFormatError(str(path), f"line {i}", "TUM: quaternion is not unit length")
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        t.append(v[0])
        out.append((v[1], v[2], yaw))
    if not t:
        raise LogFormatError(str(path), "", "TUM: no pose")
    return np.asarray(t), np.asarray(out, dtype=float)


def _evo_traj(poses: NDArray[np.float64]):
    try:
        from evo.core.trajectory import PoseTrajectory3D
    except ImportError:  # pragma: no cover - optional extra
        from ftnav.io import MissingExtraError

        raise MissingExtraError("trajectory errors", "evo", "logs") from None
    n = poses.shape[0]
    xyz = np.column_stack([poses[:, 0], poses[:, 1], np.zeros(n)])
    h = 0.5 * poses[:, 2]
    quat = np.column_stack([np.cos(h), np.zeros(n), np.zeros(n), np.sin(h)])  # w x y z
    return PoseTrajectory3D(positions_xyz=xyz, orientations_quat_wxyz=quat,
                            timestamps=np.arange(n, dtype=float))


def trajectory_errors(est: NDArray[np.float64], ref: NDArray[np.float64], *, align: bool = True,
                      rpe_delta_m: float = 1.0) -> dict[str, Any]:
    """APE (translation, m; rotation, deg) and RPE over ``rpe_delta_m`` of travelled distance,
    computed by ``evo`` on poses ``(N, 3)`` paired by row. ``align``: SE(3) Umeyama alignment of
    the estimate to the reference first (``evo``'s ``align``, no scale).

    >>> ref = np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)])
    >>> e = trajectory_errors(ref + [0.0, 0.1, 0.0], ref, align=False)
    >>> round(e["ape_trans_rmse_m"], 6), round(e["rpe_trans_rmse_m"], 6)
    (0.1, 0.0)
    """
    from evo.core import metrics

    est = np.asarray(est, dtype=float)
    ref = np.asarray(ref, dtype=float)
    if est.shape != ref.shape or est.ndim != 2 or est.shape[1] != 3:
        raise InputError("trajectory_errors", "est", f"shape {est.shape} != reference {ref.shape}")
    ok = np.all(np.isfinite(est), axis=1) & np.all(np.isfinite(ref), axis=1)
    te, tr = _evo_traj(est[ok]), _evo_traj(ref[ok])
    if align and ok.sum() >= 3:
        te.align(tr, correct_scale=False)
    out: dict[str, Any] = {"n_poses": int(ok.sum()), "aligned": bool(align)}
    for rel, key, unit in ((metrics.PoseRelation.translation_part, "trans", "m"),
                           (metrics.PoseRelation.rotation_angle_deg, "rot", "deg")):
        ape = metrics.APE(rel)
        ape.process_data((tr, te))
        st = ape.get_all_statistics()
        for s in ("rmse", "mean", "median", "std", "max"):
            out[f"ape_{key}_{s}_{unit}"] = float(st[s])
    length = float(np.sum(np.hypot(*np.diff(ref[ok][:, :2], axis=0).T))) if ok.sum() > 1 else 0.0
    out["path_length_m"] = length
    if length > 2 * rpe_delta_m:
        for rel, key, unit in ((metrics.PoseRelation.translation_part, "trans", "m"),
                               (metrics.PoseRelation.rotation_angle_deg, "rot", "deg")):
            rpe = metrics.RPE(rel, delta=rpe_delta_m, delta_unit=metrics.Unit.meters, all_pairs=False)
            try:
                rpe.process_data((tr, te))
            except Exception:  # evo raises when no pair is that far apart
                continue
            st = rpe.get_all_statistics()
            out[f"rpe_{key}_rmse_{unit}"] = float(st["rmse"])
            out[f"rpe_{key}_mean_{unit}"] = float(st["mean"])
        out["rpe_delta_m"] = float(rpe_delta_m)
    return out


# ------------------------------------------------------------------------- relations metric


def read_relations(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """Relations ``(M, 5)`` ``[t1, t2, x, y, yaw]`` of a Kuemmerle relations file
    (``t1 t2 x y z roll pitch yaw`` per line; ``#`` comments)."""
    rows: list[tuple[float, float, float, float, float]] = []
    for i, line in enumerate(iter_lines(path), start=1):
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        if len(tok) < 8:
            raise LogFormatError(str(path), f"line {i}", f"relation: expected 8 fields, got {len(tok)}")
        try:
            v = [float(x) for x in tok[:8]]
        except ValueError:
            raise LogFormatError(str(path), f"line {i}", "relation: a field is not a number") from None
        if not all(math.isfinite(x) for x in v):
            raise LogFormatError(str(path), f"line {i}", "relation: non-finite value")
        rows.append((v[0], v[1], v[2], v[3], v[7]))
    if not rows:
        raise LogFormatError(str(path), "", "no relation")
    return np.asarray(rows, dtype=float)


@dataclass(frozen=True, slots=True)
class RelationsResult:
    """Kuemmerle 2009 errors over ``n`` relations (``n_missing`` had no pose at t1 or t2)."""

    n: int
    n_missing: int
    trans_abs_mean_m: float
    trans_abs_std_m: float
    trans_sq_mean_m2: float
    trans_sq_std_m2: float
    rot_abs_mean_deg: float
    rot_abs_std_deg: float
    rot_sq_mean_deg2: float
    rot_sq_std_deg2: float

    def as_dict(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in self.__slots__}  # type: ignore[attr-defined]


def relations_error(t_s: NDArray[np.float64], poses: NDArray[np.float64],
                    relations: NDArray[np.float64], tol_s: float = 1e-3) -> RelationsResult:
    """Errors of the relations ``(M, 5)`` (see :func:`read_relations`) for the trajectory
    ``poses`` ``(N, 3)`` at ``t_s`` ``(N,)``; the pose of a relation time is the one whose
    time stamp is within ``tol_s`` (the nearest).

    >>> t = np.array([0.0, 1.0, 2.0]); P = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    >>> r = relations_error(t, P, np.array([[0.0, 1.0, 1.1, 0.0, 0.0], [1.0, 2.0, 1.0, 0.0, 0.0]]))
    >>> r.n, round(r.trans_abs_mean_m, 6), round(r.trans_sq_mean_m2, 6)
    (2, 0.05, 0.005)
    """
    t = np.asarray(t_s, dtype=float)
    order = np.argsort(t, kind="stable")
    ts = t[order]

    def find(x: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        j = np.clip(np.searchsorted(ts, x), 1, max(ts.size - 1, 1))
        j0 = np.clip(j - 1, 0, ts.size - 1)
        j1 = np.clip(j, 0, ts.size - 1)
        pick = np.where(np.abs(ts[j0] - x) <= np.abs(ts[j1] - x), j0, j1)
        return order[pick], np.abs(ts[pick] - x) <= tol_s

    i1, ok1 = find(relations[:, 0])
    i2, ok2 = find(relations[:, 1])
    ok = ok1 & ok2
    est = relative(poses[i1[ok]], poses[i2[ok]])
    ref = relations[ok][:, 2:5]
    d = relative(ref, est)  # ref^-1 * est, the error of each relation
    et = np.hypot(d[:, 0], d[:, 1])
    er = np.rad2deg(np.abs(np.asarray(wrap_to_pi(d[:, 2]))))
    n = int(ok.sum())

    def ms(a: NDArray[np.float64]) -> tuple[float, float]:
        return (float(a.mean()), float(a.std())) if a.size else (math.nan, math.nan)

    return RelationsResult(n, int((~ok).sum()), *ms(et), *ms(et ** 2), *ms(er), *ms(er ** 2))
