"""Angular-sweep grid ray casting against the DDA and the brute-force reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ftnav.errors import InputError
from ftnav.sensors.raycast_grid import GridRayCaster, cast_rays_grid, cast_rays_grid_reference
from ftnav.sensors.raycast_sweep import prepare_sweep, sweep_scan, uniform_beams
from ftnav.world.grid import Grid


def _random_pose(rng: np.random.Generator, h: int, w: int, res: float, org: np.ndarray, outside: bool = False):
    lo, hi = (-0.3, 1.3) if outside else (0.0, 1.0)
    return np.array([org[0] + rng.uniform(lo, hi) * w * res, org[1] + rng.uniform(lo, hi) * h * res,
                     rng.uniform(-np.pi, np.pi)])


@pytest.mark.parametrize("density", [0.0, 0.005, 0.03, 0.2, 0.6])
@pytest.mark.parametrize("fov_deg, n", [(360.0, 360), (200.0, 181), (90.0, 7), (360.0, 5)])
def test_sweep_equals_reference_and_dda(density: float, fov_deg: float, n: int) -> None:
    rng = np.random.default_rng(int(density * 1000) + n)
    for _ in range(25):
        h, w = (int(v) for v in rng.integers(3, 90, 2))
        occ = rng.random((h, w)) < density
        if rng.random() < 0.5:  # blocks, so that interior cells exist
            y, x = rng.integers(0, h), rng.integers(0, w)
            occ[y:y + 8, x:x + 6] = True
        res = float(rng.uniform(0.05, 0.5))
        org = rng.uniform(-2, 2, 2)
        fov = np.deg2rad(fov_deg)
        ang = (-np.pi + np.arange(n) * (2 * np.pi / n)) if fov_deg == 360.0 else np.linspace(-fov / 2, fov / 2, n)
        rmax = float(rng.uniform(0.2, 1.2) * max(h, w) * res)
        idx = prepare_sweep(occ)
        for _ in range(4):
            pose = _random_pose(rng, h, w, res, org, outside=True)
            got = sweep_scan(idx, res, org, pose[:2], pose[2], ang, rmax)
            ref = cast_rays_grid_reference(occ, res, org, pose[None, :], ang, rmax)[0]
            dda = cast_rays_grid(occ, res, org, pose[None, :], ang, rmax)[0]
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9 * max(1.0, rmax))
            np.testing.assert_allclose(got, dda, rtol=0, atol=1e-9 * max(1.0, rmax))


@settings(max_examples=60, deadline=None)
@given(x=st.floats(0.01, 4.99), y=st.floats(0.01, 3.99), th=st.floats(-np.pi, np.pi), seed=st.integers(0, 2**16))
def test_property_sweep_equals_dda(x: float, y: float, th: float, seed: int) -> None:
    # On a cell edge, or along a beam through cell corners (a nice heading like 0 with a beam at
    # 45 deg from a cell centre), which cell is entered first is decided by rounding, differently
    # in each method (see test_raycast_grid): generic poses only.
    for v in (x, y):
        assume(abs(v / 0.2 - round(v / 0.2)) > 1e-6)
    assume(abs(th / np.deg2rad(5.0) - round(th / np.deg2rad(5.0))) > 1e-6)
    occ = np.random.default_rng(seed).random((20, 25)) < 0.05
    ang = -np.pi + np.arange(72) * (2 * np.pi / 72)
    got = sweep_scan(prepare_sweep(occ), 0.2, (0.0, 0.0), (x, y), th, ang, 3.0)
    dda = cast_rays_grid(occ, 0.2, (0.0, 0.0), np.array([[x, y, th]]), ang, 3.0)[0]
    np.testing.assert_allclose(got, dda, rtol=0, atol=1e-9)


def test_hand_cases() -> None:
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 7] = True  # wall x in [0.7, 0.8)
    idx = prepare_sweep(occ)
    ang = np.array([-np.pi / 2, 0.0, np.pi / 2, np.pi])
    r = sweep_scan(idx, 0.1, (0.0, 0.0), (0.25, 0.55), 0.0, ang, 5.0)
    np.testing.assert_allclose(r, [5.0, 0.45, 5.0, 5.0], atol=1e-12)  # leaves the map: no return
    r = sweep_scan(idx, 0.1, (0.0, 0.0), (0.25, 0.55), 0.0, ang, 0.3)
    np.testing.assert_allclose(r, [0.3, 0.3, 0.3, 0.3])  # the wall is beyond the range
    r = sweep_scan(idx, 0.1, (0.0, 0.0), (0.75, 0.5), 1.0, ang, 5.0)
    np.testing.assert_array_equal(r, np.zeros(4))  # inside an occupied cell
    # interior cells of a block are skipped, the block still stops the ray at its face
    occ = np.zeros((20, 20), dtype=bool)
    occ[5:15, 10:18] = True
    idx = prepare_sweep(occ)
    assert idx.cell_start[-1] == 0 and idx.seg_start[-1] == 6  # 4 sides, top and bottom split at x = 16
    r = sweep_scan(idx, 0.1, (0.0, 0.0), (0.5, 1.0), 0.0, [0.0, 0.1], 5.0)
    ref = cast_rays_grid_reference(occ, 0.1, (0.0, 0.0), np.array([[0.5, 1.0, 0.0]]), [0.0, 0.1], 5.0)[0]
    np.testing.assert_allclose(r, ref, atol=1e-12)
    assert r[0] == pytest.approx(0.5)


def test_uniform_beams_and_errors() -> None:
    assert uniform_beams(np.linspace(-1.0, 1.0, 11)) == (-1.0, 0.2, False)
    assert uniform_beams([0.0]) is None
    assert uniform_beams([0.3, 0.2, 0.1]) is None
    with pytest.raises(InputError, match="uniformly spaced"):
        sweep_scan(prepare_sweep(np.zeros((4, 4), bool)), 0.1, (0, 0), (0.2, 0.2), 0.0, [0.0, 0.1, 0.3], 1.0)
    with pytest.raises(InputError, match="bool"):
        prepare_sweep(np.zeros((4, 4), np.uint8))


@pytest.mark.parametrize("density", [0.002, 0.01, 0.2])
def test_caster_methods_agree(density: float) -> None:
    """GridRayCaster's auto choice, forced sweep and forced DDA give the same scans."""
    rng = np.random.default_rng(3)
    occ = rng.random((200, 240)) < density
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    g = Grid(occ, 0.05, (1.0, -2.0))
    ang = -np.pi + np.arange(360) * (2 * np.pi / 360)
    casters = {m: GridRayCaster(g, ang, 6.0, mount_x_m=0.1, method=m) for m in ("auto", "dda", "sweep")}
    for _ in range(30):
        pose = _random_pose(rng, 200, 240, 0.05, np.array([1.0, -2.0]))
        scans = {m: c.scan(pose) for m, c in casters.items()}
        np.testing.assert_allclose(scans["sweep"], scans["dda"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(scans["auto"], scans["dda"], rtol=0, atol=1e-9)
    with pytest.raises(InputError, match="method"):
        GridRayCaster(g, ang, 6.0, method="fast")
    with pytest.raises(InputError, match="uniformly"):
        GridRayCaster(g, [0.0, 0.1, 0.5], 6.0, method="sweep")


def test_auto_picks_sweep_in_sparse_clutter_and_dda_in_dense() -> None:
    ang = -np.pi + np.arange(360) * (2 * np.pi / 360)
    rng = np.random.default_rng(0)
    sparse = GridRayCaster(Grid(rng.random((256, 256)) < 0.005, 0.05), ang, 10.0)
    dense = GridRayCaster(Grid(rng.random((256, 256)) < 0.2, 0.05), ang, 10.0)
    poses = [(x, y, 0.3) for x in (1.0, 6.0, 11.0) for y in (1.0, 6.0, 11.0)]
    assert all(sparse.uses_sweep(p) for p in poses)
    assert not any(dense.uses_sweep(p) for p in poses)
    assert not GridRayCaster(Grid(np.zeros((8, 8), bool), 0.05), [0.0, 0.1, 0.5], 1.0).uses_sweep((0.1, 0.1, 0.0))


@pytest.mark.parametrize("method", ["auto", "sweep", "dda"])
@pytest.mark.parametrize("parallel", [False, True])
def test_scan_batch_rows_equal_single_scans(method: str, parallel: bool) -> None:
    rng = np.random.default_rng(5)
    occ = rng.random((120, 150)) < 0.01
    occ[40:60, 30:90] = True
    g = Grid(occ, 0.05, (-1.0, 0.5))
    ang = -np.pi + np.arange(180) * (2 * np.pi / 180)
    rc = GridRayCaster(g, ang, 4.0, mount_x_m=0.15, method=method)
    poses = np.array([_random_pose(rng, 120, 150, 0.05, np.array([-1.0, 0.5]), outside=True) for _ in range(40)])
    batch = rc.scan_batch(poses, parallel=parallel)
    for p, row in zip(poses, batch, strict=True):
        np.testing.assert_array_equal(rc.scan(p), row)
    with pytest.raises(InputError, match="poses"):
        rc.scan_batch([[0.0, np.nan, 0.0]])
