"""Particle filter: motion model, resampling, circular mean, scoring, closed-loop tracking."""

from __future__ import annotations

import numpy as np
import pytest

from ftnav.errors import InputError
from ftnav.geometry import angle_diff
from ftnav.perception.particle_filter import (
    ParticleFilter,
    ParticleFilterConfig,
    likelihood_field,
    low_variance_resample,
    sample_motion_model_odometry,
    score_particles,
    score_particles_reference,
)
from ftnav.robot.diffdrive import integrate_arc
from ftnav.sensors.raycast_grid import cast_rays_grid
from ftnav.world.grid import Grid

RES = 0.05


def _room() -> Grid:
    """A 6 m x 5 m room with three boxes (asymmetric, so the pose is observable)."""
    occ = np.zeros((100, 120), bool)
    occ[[0, -1], :] = True
    occ[:, [0, -1]] = True
    occ[10:22, 75:85] = True
    occ[60:70, 80:110] = True
    occ[70:90, 10:16] = True
    return Grid(occ, RES, (0.0, 0.0))


def test_motion_model_noise_free_and_backwards() -> None:
    p = np.array([[1.0, 2.0, 0.5]])
    rng = np.random.default_rng(0)
    # odometry frame rotated against the map frame: only the increment in the robot frame counts
    out = sample_motion_model_odometry(p, [5.0, 5.0, np.pi / 2], [5.0, 6.0, np.pi / 2],
                                       (0, 0, 0, 0), rng)
    np.testing.assert_allclose(out, [[1.0 + np.cos(0.5), 2.0 + np.sin(0.5), 0.5]], atol=1e-12)
    # driving backwards 1 m: rot1 = pi, but with a1 only the noise stays ~0 (AMCL's rule)
    many = np.zeros((2000, 3))
    out = sample_motion_model_odometry(many, [0, 0, 0], [-1.0, 0, 0], (1.0, 0, 0, 0), rng)
    np.testing.assert_allclose(out.mean(axis=0), [-1.0, 0.0, 0.0], atol=1e-9)


def test_motion_model_spread_matches_variance_form() -> None:
    rng = np.random.default_rng(1)
    out = sample_motion_model_odometry(np.zeros((40000, 3)), [0, 0, 0], [2.0, 0, 0],
                                       (0.0, 0.0, 0.01, 0.0), rng)
    # translation std = sqrt(a3 trans^2) = 0.2 m along x
    assert out[:, 0].std() == pytest.approx(0.2, rel=0.03)
    assert np.abs(out[:, 1]).max() < 1e-12


def test_low_variance_resampling_counts() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        n = int(rng.integers(1, 200))
        w = rng.random(n) ** 3
        w /= w.sum()
        counts = np.bincount(low_variance_resample(w, rng), minlength=n)
        assert counts.sum() == n
        assert np.all(counts >= np.floor(n * w - 1e-9)) and np.all(counts <= np.ceil(n * w + 1e-9))


def test_estimate_circular_mean_across_pi() -> None:
    pf = ParticleFilter(ParticleFilterConfig(n_particles=4), np.random.default_rng(0))
    pf.particles_ = np.array([[0.0, 0, np.pi - 0.1], [2.0, 0, -np.pi + 0.1],
                              [0.0, 2, np.pi - 0.2], [2.0, 2, -np.pi + 0.2]])
    est = pf.estimate()
    np.testing.assert_allclose(est[:2], [1.0, 1.0])
    assert abs(angle_diff(est[2], np.pi)) < 1e-12


def test_score_kernel_equals_reference() -> None:
    g = _room()
    field, far = likelihood_field(g.data, RES, 0.1, 0.9, 0.1, 8.0, 2.0)
    rng = np.random.default_rng(3)
    parts = np.column_stack([rng.uniform(-1, 7, 300), rng.uniform(-1, 6, 300),
                             rng.uniform(-np.pi, np.pi, 300)])
    r = rng.uniform(0.1, 5, 40)
    a = rng.uniform(-np.pi, np.pi, 40)
    got = score_particles(parts, r, a, 0.1, field, far, RES, (0.0, 0.0))
    ref = score_particles_reference(parts, r, a, 0.1, field, far, RES, (0.0, 0.0))
    np.testing.assert_allclose(got, ref, rtol=1e-6)


def _drive(pf: ParticleFilter, g: Grid, rng: np.random.Generator, steps: int):
    """Drive a loop in the room; odometry increments carry 3 % scale and heading-drift error."""
    ang = np.linspace(-np.pi, np.pi, 180, endpoint=False)
    true = np.array([1.0, 1.0, 0.3])
    odom = true.copy()
    errs = []
    for k in range(steps):
        v, w = 0.4, (0.6 if (k // 25) % 2 else 0.15)
        new = np.asarray(integrate_arc(true, v, w, 0.2), dtype=float).reshape(3)
        # odometry: the same arc with biased speed and turn rate, integrated from the last odom
        o_new = np.asarray(integrate_arc(odom, v * 1.03, w * 0.97 + 0.02, 0.2), float).reshape(3)
        pf.predict(odom, o_new)
        odom, true = o_new, new
        r = cast_rays_grid(g.data, RES, g.origin_xy_m, true + [0.1 * np.cos(true[2]),
                           0.1 * np.sin(true[2]), 0.0], ang, 8.0)[0]
        r = r + rng.normal(0, 0.01, r.shape)
        pf.update(r, ang, mount_x_m=0.1, range_max_m=8.0)
        e = pf.estimate()
        errs.append([np.hypot(*(e[:2] - true[:2])), abs(angle_diff(e[2], true[2]))])
    return np.array(errs)


def test_converges_from_spread_cloud_and_tracks() -> None:
    g = _room()
    rng = np.random.default_rng(4)
    pf = ParticleFilter(ParticleFilterConfig(n_particles=1000), np.random.default_rng(5))
    pf.set_map(g)
    pf.reset([1.3, 0.7, 0.6], [0.3, 0.3, 0.3])  # 0.42 m and 0.3 rad off
    errs = _drive(pf, g, rng, 60)
    rmse = np.sqrt(np.mean(errs[10:] ** 2, axis=0))
    assert rmse[0] < 0.1, rmse  # stated error: < 0.1 m position RMSE after 10 updates
    assert rmse[1] < 0.05, rmse
    assert pf.n_resamples_ > 0


def test_seeded_runs_are_identical() -> None:
    g = _room()
    ests = []
    for _ in range(2):
        pf = ParticleFilter(ParticleFilterConfig(n_particles=200), np.random.default_rng(9))
        pf.set_map(g)
        pf.reset([1.0, 1.0, 0.3], [0.1, 0.1, 0.1])
        _drive(pf, g, np.random.default_rng(1), 5)
        ests.append(pf.particles_.copy())
    np.testing.assert_array_equal(ests[0], ests[1])


def test_global_init_over_free_cells_and_errors() -> None:
    g = _room()
    pf = ParticleFilter(ParticleFilterConfig(n_particles=500), np.random.default_rng(6))
    with pytest.raises(InputError, match="set_map"):
        pf.update(np.ones(5), np.zeros(5))
    pf.set_map(Grid(np.where(g.data, 100, 0).astype(np.int8), RES))
    pf.reset_global()
    ix = np.floor(pf.particles_[:, 0] / RES).astype(int)
    iy = np.floor(pf.particles_[:, 1] / RES).astype(int)
    assert not g.data[iy, ix].any()
    with pytest.raises(InputError, match="n_particles"):
        ParticleFilterConfig(n_particles=0)
    with pytest.raises(InputError, match="rng"):
        ParticleFilter(ParticleFilterConfig(), 3)  # type: ignore[arg-type]


def test_serial_and_parallel_scores_agree() -> None:
    g = _room()
    field, far = likelihood_field(g.data, RES, 0.1, 0.9, 0.1, 8.0, 2.0)
    rng = np.random.default_rng(12)
    parts = np.column_stack([rng.uniform(0, 6, 500), rng.uniform(0, 5, 500),
                             rng.uniform(-np.pi, np.pi, 500)])
    r, a = rng.uniform(0.1, 5, 30), rng.uniform(-np.pi, np.pi, 30)
    s1 = score_particles(parts, r, a, 0.0, field, far, RES, (0.0, 0.0), parallel=True)
    s2 = score_particles(parts, r, a, 0.0, field, far, RES, (0.0, 0.0), parallel=False)
    np.testing.assert_allclose(s1, s2, rtol=1e-12)
