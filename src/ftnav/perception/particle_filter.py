"""Particle-filter localization (thesis 4.2; Monte Carlo localization as in Thrun et al.,
*Probabilistic Robotics*, ch. 5-6 and 8).

* Prediction: ``sample_motion_model_odometry`` (rotation-translation-rotation) with
  standard deviations ``sqrt(a1 rot^2 + a2 trans^2)`` for the rotations and
  ``sqrt(a3 trans^2 + a4 (rot1^2 + rot2^2))`` for the translation (the book's ``sample(b)``
  draws with variance ``b``). As in ROS AMCL, the rotation magnitudes entering the noise are
  the smaller of ``rot`` and ``rot - pi`` (driving backwards is not a half-turn), and the first
  rotation is taken as 0 when the translation is below ``min_trans_for_rot1_m``.
* Update: likelihood field. Each beam end point (sensor pose plus range along the beam) is
  scored ``log(z_hit N(d; 0, sigma_hit) + z_rand / range_max)`` with ``d`` the distance from the
  end point to the nearest occupied cell centre of the current map (a Euclidean distance
  transform, capped at ``max_dist_m``; outside the map ``d = max_dist_m``). Max-range and
  invalid readings are skipped; at most ``max_beams`` beams, evenly subsampled, are used.
  Log weights accumulate until the effective sample size ``1 / sum w^2`` falls below
  ``resample_threshold * N``; then low-variance (systematic) resampling resets them.
* Estimate: weighted mean of x and y, weighted circular mean of the heading.

The field is computed in :meth:`ParticleFilter.set_map` only; call it again when the map
changes (in the mapping mode, after each mapper update that should count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_edt

from ftnav.errors import InputError
from ftnav.geometry import angle_diff, circular_mean, wrap_to_pi
from ftnav.world.grid import Grid

__all__ = [
    "ParticleFilterConfig",
    "ParticleFilter",
    "sample_motion_model_odometry",
    "low_variance_resample",
    "likelihood_field",
    "score_particles",
    "pad_field",
]

_FILE = "ParticleFilterConfig"


@dataclass(frozen=True, slots=True)
class ParticleFilterConfig:
    """Particle filter parameters.

    Attributes
    ----------
    n_particles : int
    alphas : (4,) tuple
        Odometry noise ``(a1, a2, a3, a4)``: rotation from rotation, rotation from translation
        (rad^2/m^2), translation from translation, translation from rotation (m^2/rad^2).
    sigma_hit_m : float
        Standard deviation of the likelihood field (m).
    z_hit, z_rand : float
        Mixture weights of the field and of the uniform random-reading term.
    max_beams : int
        Beams used per update (evenly subsampled among the valid ones).
    max_dist_m : float
        Cap of the distance field (m), also the distance used outside the map.
    resample_threshold : float
        Resample when ``N_eff < resample_threshold * n_particles``.
    min_trans_for_rot1_m : float
        Below this translation the motion counts as a pure rotation (m).
    parallel : bool
        Score particles over all numba threads (``prange``); False keeps one thread (better on
        a machine whose cores are already busy, where a parallel region can stall).
    """

    n_particles: int = 2000
    alphas: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)
    sigma_hit_m: float = 0.1
    z_hit: float = 0.9
    z_rand: float = 0.1
    max_beams: int = 60
    max_dist_m: float = 2.0
    resample_threshold: float = 0.5
    min_trans_for_rot1_m: float = 1e-3
    parallel: bool = True

    def __post_init__(self) -> None:
        if self.n_particles < 1:
            raise InputError(_FILE, "n_particles", f"must be >= 1, got {self.n_particles}")
        if len(self.alphas) != 4 or any(not (a >= 0 and np.isfinite(a)) for a in self.alphas):
            raise InputError(_FILE, "alphas", f"must be 4 numbers >= 0, got {self.alphas}")
        if not self.sigma_hit_m > 0:
            raise InputError(_FILE, "sigma_hit_m", f"must be > 0, got {self.sigma_hit_m}")
        if self.z_hit < 0 or self.z_rand < 0 or self.z_hit + self.z_rand <= 0:
            raise InputError(_FILE, "z_hit", "z_hit, z_rand must be >= 0 with a positive sum")
        if self.z_rand <= 0:
            raise InputError(_FILE, "z_rand", "must be > 0 (keeps every log-likelihood finite)")
        if self.max_beams < 1:
            raise InputError(_FILE, "max_beams", f"must be >= 1, got {self.max_beams}")
        if not self.max_dist_m > 0:
            raise InputError(_FILE, "max_dist_m", f"must be > 0, got {self.max_dist_m}")
        if not (0.0 <= self.resample_threshold <= 1.0):
            raise InputError(_FILE, "resample_threshold", "must be in [0, 1]")


# ----------------------------------------------------------------------------- pure functions


def sample_motion_model_odometry(
    particles: NDArray[np.float64],
    odom_prev: ArrayLike,
    odom_now: ArrayLike,
    alphas: tuple[float, float, float, float],
    rng: np.random.Generator,
    min_trans_for_rot1_m: float = 1e-3,
) -> NDArray[np.float64]:
    """Propagate ``particles`` ``(N, 3)`` by the odometry increment ``odom_prev -> odom_now``
    (each ``(3,)``) with rotation-translation-rotation noise; returns a new ``(N, 3)`` array.

    >>> p = np.zeros((2, 3))
    >>> sample_motion_model_odometry(p, [0, 0, 0], [1.0, 0, np.pi / 2], (0, 0, 0, 0),
    ...                              np.random.default_rng(0)).round(12).tolist()
    [[1.0, 0.0, 1.570796326795], [1.0, 0.0, 1.570796326795]]
    """
    a = np.asarray(odom_prev, dtype=float).reshape(3)
    b = np.asarray(odom_now, dtype=float).reshape(3)
    dx, dy = b[0] - a[0], b[1] - a[1]
    trans = math.hypot(dx, dy)
    rot1 = float(angle_diff(math.atan2(dy, dx), a[2])) if trans >= min_trans_for_rot1_m else 0.0
    rot2 = float(angle_diff(float(angle_diff(b[2], a[2])), rot1))
    r1n = min(abs(rot1), abs(float(angle_diff(rot1, np.pi))))
    r2n = min(abs(rot2), abs(float(angle_diff(rot2, np.pi))))
    a1, a2, a3, a4 = alphas
    n = particles.shape[0]
    sd_r1 = math.sqrt(a1 * r1n * r1n + a2 * trans * trans)
    sd_t = math.sqrt(a3 * trans * trans + a4 * (r1n * r1n + r2n * r2n))
    sd_r2 = math.sqrt(a1 * r2n * r2n + a2 * trans * trans)
    noise = rng.standard_normal((n, 3))
    h1 = rot1 - sd_r1 * noise[:, 0]
    ht = trans - sd_t * noise[:, 1]
    h2 = rot2 - sd_r2 * noise[:, 2]
    out = np.empty_like(particles, dtype=float)
    th = particles[:, 2] + h1
    out[:, 0] = particles[:, 0] + ht * np.cos(th)
    out[:, 1] = particles[:, 1] + ht * np.sin(th)
    out[:, 2] = wrap_to_pi(th + h2)
    return out


def low_variance_resample(weights: ArrayLike, rng: np.random.Generator) -> NDArray[np.int64]:
    """Indices ``(N,)`` drawn by low-variance (systematic) resampling of normalised ``weights``.

    Particle ``i`` is drawn ``floor(N w_i)`` or ``ceil(N w_i)`` times.

    >>> low_variance_resample([0.5, 0.25, 0.25, 0.0], np.random.default_rng(1)).tolist()
    [0, 0, 1, 2]
    """
    w = np.asarray(weights, dtype=float)
    n = w.shape[0]
    c = np.cumsum(w)
    c /= c[-1]
    u = rng.uniform(0.0, 1.0 / n) + np.arange(n) / n
    idx = np.searchsorted(c, u, side="left")
    return np.minimum(idx, n - 1).astype(np.int64)


def likelihood_field(
    occupied: NDArray[np.bool_],
    resolution_m: float,
    sigma_hit_m: float,
    z_hit: float,
    z_rand: float,
    range_max_m: float,
    max_dist_m: float,
) -> tuple[NDArray[np.float32], float]:
    """Log-likelihood of a beam end point per cell ``(H, W)`` float32, and the value used
    outside the map. See the module docstring.

    >>> f, far = likelihood_field(np.array([[True, False, False]]), 1.0, 0.5, 1.0, 0.1, 10.0, 5.0)
    >>> bool(f[0, 0] > f[0, 1] > f[0, 2] > far)
    True
    """
    if occupied.any():
        d = distance_transform_edt(~occupied) * resolution_m
        d = np.minimum(d, max_dist_m)
    else:
        d = np.full(occupied.shape, max_dist_m)
    norm = 1.0 / (math.sqrt(2.0 * math.pi) * sigma_hit_m)

    def f(dist):
        hit = z_hit * norm * np.exp(-0.5 * (dist / sigma_hit_m) ** 2)
        return np.log(hit + z_rand / range_max_m)

    # the outside value rounded to float32 like the field, so padded and plain lookups agree
    return np.ascontiguousarray(f(d), dtype=np.float32), float(np.float32(f(max_dist_m)))


def _score_py(px, py, pc, ps, ex, ey, mount, padded, hp, wp, inv_res, x0, y0, out):
    """``padded`` is the ``(H + 2, W + 2)`` field flattened, its border holding the
    outside-the-map value: coordinates are shifted by one cell and clamped into it, so the
    inner loop has no branch and vectorises (``fastmath`` lets the sum be reassociated; the
    inputs are finite by construction: poses are checked at reset, beams filtered)."""
    n = px.shape[0]
    k = ex.shape[0]
    xmax = wp - 1.0
    ymax = hp - 1.0
    for p in prange(n):
        c = pc[p]
        s = ps[p]
        gx = (px[p] + mount * c - x0) * inv_res + 1.0
        gy = (py[p] + mount * s - y0) * inv_res + 1.0
        acc = 0.0
        for j in range(k):
            fx = min(max(gx + c * ex[j] - s * ey[j], 0.0), xmax)
            fy = min(max(gy + s * ex[j] + c * ey[j], 0.0), ymax)
            acc += padded[int(fy) * wp + int(fx)]
        out[p] = acc


_score_parallel = njit(cache=True, parallel=True, fastmath=True)(_score_py)
_score_serial = njit(cache=True, fastmath=True)(_score_py)


def _beam_endpoints(ranges_m: NDArray, angles_rad: NDArray, inv_res: float):
    return (np.ascontiguousarray(ranges_m * np.cos(angles_rad) * inv_res),
            np.ascontiguousarray(ranges_m * np.sin(angles_rad) * inv_res))


def score_particles(
    particles: NDArray[np.float64],
    ranges_m: NDArray[np.float64],
    angles_rad: NDArray[np.float64],
    mount_x_m: float,
    field: NDArray[np.float32],
    far: float,
    resolution_m: float,
    origin_xy_m: tuple[float, float],
    padded: NDArray[np.float32] | None = None,
    parallel: bool = True,
) -> NDArray[np.float64]:
    """Sum of beam log-likelihoods ``(N,)`` of ``particles`` ``(N, 3)`` for valid beams
    ``ranges_m``/``angles_rad`` ``(K,)`` (robot frame) on ``field`` from :func:`likelihood_field`
    (``padded``: a cached :func:`pad_field` of it; ``parallel``: ``prange`` over particles).
    """
    padded = pad_field(field, far) if padded is None else padded
    hp, wp = padded.shape
    inv_res = 1.0 / resolution_m
    ex, ey = _beam_endpoints(np.asarray(ranges_m, float), np.asarray(angles_rad, float), inv_res)
    out = np.empty(particles.shape[0])
    p = np.asarray(particles, dtype=float)
    kern = _score_parallel if parallel else _score_serial
    kern(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                  np.cos(p[:, 2]), np.sin(p[:, 2]), ex, ey, float(mount_x_m),
                  padded.reshape(-1), hp, wp, inv_res, float(origin_xy_m[0]),
                  float(origin_xy_m[1]), out)
    return out


def pad_field(field: NDArray[np.float32], far: float) -> NDArray[np.float32]:
    """``field`` ``(H, W)`` with a one-cell border of ``far`` ``(H + 2, W + 2)``."""
    return np.ascontiguousarray(np.pad(field, 1, constant_values=np.float32(far)))


def score_particles_reference(particles, ranges_m, angles_rad, mount_x_m, field, far,
                              resolution_m, origin_xy_m) -> NDArray[np.float64]:
    """Plain numpy reference of :func:`score_particles`."""
    p = np.asarray(particles, dtype=float)
    sx = p[:, 0] + mount_x_m * np.cos(p[:, 2])
    sy = p[:, 1] + mount_x_m * np.sin(p[:, 2])
    a = p[:, 2:3] + np.asarray(angles_rad)[None, :]
    x = sx[:, None] + np.asarray(ranges_m)[None, :] * np.cos(a)
    y = sy[:, None] + np.asarray(ranges_m)[None, :] * np.sin(a)
    ix = np.floor((x - origin_xy_m[0]) / resolution_m).astype(np.int64)
    iy = np.floor((y - origin_xy_m[1]) / resolution_m).astype(np.int64)
    h, w = field.shape
    ok = (ix >= 0) & (iy >= 0) & (ix < w) & (iy < h)
    vals = np.full(ix.shape, far, dtype=float)
    vals[ok] = field[iy[ok], ix[ok]]
    return vals.sum(axis=1)


# ------------------------------------------------------------------------------------- state


class ParticleFilter:
    """Monte Carlo localization on an occupancy grid (thin state around the functions above).

    Parameters
    ----------
    config : ParticleFilterConfig
    rng : numpy.random.Generator
        The only source of randomness.

    Attributes
    ----------
    particles_ : (N, 3) float64
        ``[x_m, y_m, theta_rad]`` rows.
    weights_ : (N,) float64
        Normalised weights.
    n_eff_ : float
        Effective sample size after the last update.
    n_resamples_ : int
        Resampling steps so far.

    Examples
    --------
    >>> occ = np.zeros((40, 40), bool); occ[[0, -1], :] = True; occ[:, [0, -1]] = True
    >>> pf = ParticleFilter(ParticleFilterConfig(n_particles=200), np.random.default_rng(0))
    >>> pf.set_map(Grid(occ, 0.1))
    >>> pf.reset([2.0, 2.0, 0.0], [0.05, 0.05, 0.05])
    >>> pf.predict([0.0, 0.0, 0.0], [0.1, 0.0, 0.0])
    >>> bool(np.abs(pf.estimate() - [2.1, 2.0, 0.0]).max() < 0.05)
    True
    """

    def __init__(self, config: ParticleFilterConfig, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise InputError("ParticleFilter", "rng", "must be a numpy.random.Generator")
        self.config = config
        self.rng = rng
        n = config.n_particles
        self.particles_ = np.zeros((n, 3))
        self.weights_ = np.full(n, 1.0 / n)
        self.n_eff_ = float(n)
        self.n_resamples_ = 0
        self._map: Grid | None = None
        self._occupied: NDArray[np.bool_] | None = None
        self._field: tuple[float, NDArray[np.float32], float, NDArray[np.float32]] | None = None

    # -- map
    def set_map(self, grid: Grid) -> None:
        """Use ``grid`` for the likelihood field: ``bool`` (True = occupied) or ROS ``int8``
        (100 occupied, 0 free, -1 unknown; >= 50 counts as occupied). Recomputes the distance
        transform once; call again whenever the map changes."""
        data = np.asarray(grid.data)
        if data.dtype == np.bool_:
            occ = data
            free = ~data
        elif np.issubdtype(data.dtype, np.integer):
            occ = data >= 50
            free = (data >= 0) & (data < 50)
        else:
            raise InputError("ParticleFilter", "grid.data",
                             f"must be bool or ROS int8 occupancy, got {data.dtype}")
        self._map = grid
        self._occupied = np.ascontiguousarray(occ)
        self._free = free
        self._field = None

    def _field_for(self, range_max_m: float) -> tuple[NDArray[np.float32], float]:
        if self._map is None or self._occupied is None:
            raise InputError("ParticleFilter", "map", "call set_map(grid) before update()")
        if self._field is None or self._field[0] != range_max_m:
            c = self.config
            f, far = likelihood_field(self._occupied, self._map.resolution_m, c.sigma_hit_m,
                                      c.z_hit, c.z_rand, range_max_m, c.max_dist_m)
            self._field = (range_max_m, f, far, pad_field(f, far))
        return self._field[1], self._field[2]

    # -- initialisation
    def reset(self, pose: ArrayLike, spread: ArrayLike,
              rng: np.random.Generator | None = None) -> None:
        """Gaussian cloud around ``pose`` ``(3,)`` with standard deviations ``spread`` ``(3,)``
        (m, m, rad); ``rng`` replaces the generator when given."""
        if rng is not None:
            self.rng = rng
        p = np.asarray(pose, dtype=float).reshape(3)
        s = np.asarray(spread, dtype=float).reshape(3)
        if not (np.all(np.isfinite(p)) and np.all(s >= 0)):
            raise InputError("ParticleFilter", "reset", "pose must be finite and spread >= 0")
        n = self.config.n_particles
        self.particles_ = p + s * self.rng.standard_normal((n, 3))
        self.particles_[:, 2] = wrap_to_pi(self.particles_[:, 2])
        self._reset_weights()

    def reset_global(self, rng: np.random.Generator | None = None) -> None:
        """Particles uniform over the free cells of the map, headings uniform."""
        if rng is not None:
            self.rng = rng
        if self._map is None:
            raise InputError("ParticleFilter", "map", "call set_map(grid) before reset_global()")
        iy, ix = np.nonzero(self._free)
        if ix.size == 0:
            raise InputError("ParticleFilter", "map", "has no free cell")
        n = self.config.n_particles
        k = self.rng.integers(0, ix.size, n)
        g = self._map
        u = self.rng.random((n, 3))
        self.particles_ = np.column_stack([
            g.origin_xy_m[0] + (ix[k] + u[:, 0]) * g.resolution_m,
            g.origin_xy_m[1] + (iy[k] + u[:, 1]) * g.resolution_m,
            -np.pi + 2 * np.pi * u[:, 2],
        ])
        self._reset_weights()

    def _reset_weights(self) -> None:
        n = self.particles_.shape[0]  # == config.n_particles unless a caller resized the set
        self.weights_ = np.full(n, 1.0 / n)
        self.n_eff_ = float(n)

    # -- filter steps
    def predict(self, odom_prev: ArrayLike, odom_now: ArrayLike) -> None:
        """Move every particle by the odometry increment (each pose ``(3,)``)."""
        self.particles_ = sample_motion_model_odometry(
            self.particles_, odom_prev, odom_now, self.config.alphas, self.rng,
            self.config.min_trans_for_rot1_m)

    def select_beams(self, ranges_m: ArrayLike, angles_rad: ArrayLike,
                     range_max_m: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Valid beams (finite, > 0, below ``range_max_m``) evenly subsampled to ``max_beams``."""
        r = np.asarray(ranges_m, dtype=float).reshape(-1)
        a = np.asarray(angles_rad, dtype=float).reshape(-1)
        if r.shape != a.shape:
            raise InputError("ParticleFilter", "ranges_m", f"shape {r.shape} != angles {a.shape}")
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(r) & np.isfinite(a) & (r > 0) & (r < range_max_m)
        r, a = r[ok], a[ok]
        m = self.config.max_beams
        if r.size > m:
            idx = np.unique(np.round(np.linspace(0, r.size - 1, m)).astype(np.int64))
            r, a = r[idx], a[idx]
        return r, a

    def update(self, ranges_m: ArrayLike, angles_rad: ArrayLike, mount_x_m: float = 0.0,
               range_max_m: float = 10.0) -> None:
        """Weight the particles by a scan (``ranges_m``, robot-frame ``angles_rad``, ``(M,)``)
        and resample when the effective sample size is low. A scan without a usable beam
        changes nothing."""
        if not (np.isfinite(range_max_m) and range_max_m > 0):
            raise InputError("ParticleFilter", "range_max_m", f"must be > 0, got {range_max_m}")
        field, far = self._field_for(float(range_max_m))
        r, a = self.select_beams(ranges_m, angles_rad, range_max_m)
        if r.size == 0:
            return
        assert self._map is not None
        assert self._field is not None
        score = score_particles(self.particles_, r, a, mount_x_m, field, far,
                                self._map.resolution_m, self._map.origin_xy_m, self._field[3],
                                self.config.parallel)
        with np.errstate(divide="ignore"):
            logw = np.log(self.weights_) + score
        logw -= logw.max()
        w = np.exp(logw)
        w /= w.sum()
        self.weights_ = w
        self.n_eff_ = float(1.0 / np.sum(w * w))
        if self.n_eff_ < self.config.resample_threshold * w.shape[0]:
            idx = low_variance_resample(w, self.rng)
            self.particles_ = self.particles_[idx]
            self._reset_weights()
            self.n_resamples_ += 1

    def estimate(self) -> NDArray[np.float64]:
        """Weighted mean pose ``(3,)`` (circular mean for the heading)."""
        w = self.weights_
        return np.array([float(np.dot(w, self.particles_[:, 0])),
                         float(np.dot(w, self.particles_[:, 1])),
                         circular_mean(self.particles_[:, 2], w)])

    def covariance(self) -> NDArray[np.float64]:
        """Weighted covariance ``(3, 3)`` of the particles (heading deviations wrapped)."""
        mu = self.estimate()
        d = self.particles_ - mu
        d[:, 2] = wrap_to_pi(d[:, 2])
        return (d * self.weights_[:, None]).T @ d
